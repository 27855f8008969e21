use super::adaptive::Scheme;
use super::vern6::Vern6;
use super::*;

/// Harmonic oscillator ẍ = −x: exact solution cos t.
#[derive(Clone, Copy)]
struct Oscillator;
impl OdeSystem for Oscillator {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SolveError> {
        dx[0] = x[1];
        dx[1] = -x[0];
        Ok(())
    }
}

fn run(method: Method, tol: f64) -> f64 {
    let mut settings = Settings::for_method(method);
    settings.rtol = tol;
    settings.atol = tol;
    let mut worst: f64 = 0.0;
    solve(
        &mut Oscillator,
        &[1.0, 0.0],
        &Sampling {
            interval: 0.05,
            samples: 201,
            breakpoints: &[3.3],
        },
        &settings,
        Budget {
            max_steps: 1_000_000,
            cancel: None,
        },
        |_, t, x| {
            worst = worst
                .max((x[0] - t.cos()).abs())
                .max((x[1] + t.sin()).abs());
        },
    )
    .unwrap();
    worst
}

#[test]
fn every_method_tracks_the_harmonic_oscillator_at_every_sample() {
    // Samples come from the dense output between steps; they must be as good as the steps.
    assert!(
        run(Method::Dop853, 1e-12) < 1e-10,
        "{}",
        run(Method::Dop853, 1e-12)
    );
    assert!(
        run(Method::Dopri5, 1e-12) < 1e-9,
        "{}",
        run(Method::Dopri5, 1e-12)
    );
    assert!(
        run(Method::Vern6, 1e-12) < 1e-10,
        "{}",
        run(Method::Vern6, 1e-12)
    );
    assert!(run(Method::Rk4, 0.0) < 1e-10, "{}", run(Method::Rk4, 0.0));
}

/// A stable limit cycle, `ẋ = −y + x(1 − r²)`, `ẏ = x + y(1 − r²)`, from `(1/2, 0)`: in polar
/// form `ṙ = r(1 − r²)`, `θ̇ = 1`, so `r² = 1/(1 + 3e^{−2t})`, `θ = t`. Nonlinear, so every
/// elementary differential shows (a linear problem tests only the tall trees, and Verner's pair
/// is of order 7 on those), and no error grows along the orbit.
#[derive(Clone, Copy)]
struct Cycle;
impl OdeSystem for Cycle {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SolveError> {
        let q = 1.0 - x[0] * x[0] - x[1] * x[1];
        dx[0] = -x[1] + x[0] * q;
        dx[1] = x[0] + x[1] * q;
        Ok(())
    }
}

/// A test problem with its exact solution.
trait Exact: OdeSystem {
    fn exact(t: f64) -> [f64; 2];
}

impl Exact for Oscillator {
    fn exact(t: f64) -> [f64; 2] {
        [t.cos(), -t.sin()]
    }
}

impl Exact for Cycle {
    fn exact(t: f64) -> [f64; 2] {
        let r = (1.0 + 3.0 * (-2.0 * t).exp()).sqrt().recip();
        [r * t.cos(), r * t.sin()]
    }
}

/// The error at t = 4 of `system` integrated with fixed steps `h` of scheme `M` (every step
/// taken, whatever its error estimate).
fn fixed_step_error<M: Scheme, S: Exact>(mut system: S, h: f64) -> f64 {
    let mut scheme = M::new(2, 2);
    let (mut x, mut x_new, mut f0, mut f_new) = (
        S::exact(0.0).to_vec(),
        vec![0.0; 2],
        vec![0.0; 2],
        vec![0.0; 2],
    );
    system.rhs(0.0, &x, &mut f0).unwrap();
    let steps = (4.0 / h).round() as usize;
    let mut evaluations = 0;
    for i in 0..steps {
        let t = i as f64 * h;
        scheme
            .step(
                &mut system,
                t,
                h,
                &x,
                &f0,
                &mut x_new,
                &mut f_new,
                1.0,
                1.0,
                &mut evaluations,
            )
            .unwrap();
        std::mem::swap(&mut x, &mut x_new);
        std::mem::swap(&mut f0, &mut f_new);
    }
    let exact = S::exact(steps as f64 * h);
    (x[0] - exact[0]).hypot(x[1] - exact[1])
}

/// The observed order of accuracy, from halving the step: log₂(e(h) / e(h/2)).
fn observed_order<M: Scheme, S: Exact + Copy>(system: S, h: f64) -> f64 {
    (fixed_step_error::<M, S>(system, h) / fixed_step_error::<M, S>(system, h / 2.0)).log2()
}

#[test]
fn each_scheme_converges_at_its_order() {
    // The oscillator is linear: it tests the tall trees only, enough for DOP853 and DP5(4).
    let dop853 = observed_order::<Dop853, _>(Oscillator, 0.4);
    assert!(
        (dop853 - 8.0).abs() < 0.3,
        "DOP853: observed order {dop853}"
    );
    let dopri5 = observed_order::<Dopri5, _>(Oscillator, 0.1);
    assert!(
        (dopri5 - 5.0).abs() < 0.2,
        "DP5(4): observed order {dopri5}"
    );
    // Verner's pair is of order 7 on the tall trees: the nonlinear cycle. Its principal error
    // terms are small by design, so at usable steps it converges faster than its order
    // (7.7 from h = 0.4, 7.4 from 0.2 in 40-digit arithmetic, tending to 6); a stage wired to
    // the wrong row drops it to 2 or less.
    let dop853 = observed_order::<Dop853, _>(Cycle, 0.4);
    assert!((dop853 - 8.0).abs() < 0.3, "DOP853 on the cycle: {dop853}");
    let vern6 = observed_order::<Vern6, _>(Cycle, 0.4);
    assert!(
        (6.0..8.0).contains(&vern6),
        "Verner 6(5): observed order {vern6}"
    );
}

#[test]
fn dense_output_is_as_accurate_as_the_steps() {
    // Tightening the tolerance 100× must shrink the worst sample error (interpolated between
    // steps) in proportion: the dense output is not the accuracy floor.
    for method in [Method::Dop853, Method::Vern6] {
        let coarse = run(method, 1e-6);
        let fine = run(method, 1e-8);
        assert!(
            fine < coarse / 30.0,
            "{method:?}: coarse {coarse}, fine {fine}"
        );
    }
}

#[test]
fn the_step_budget_and_the_cancellation_flag_stop_the_loop() {
    let settings = Settings::for_method(Method::Dop853);
    let budget = solve(
        &mut Oscillator,
        &[1.0, 0.0],
        &Sampling {
            interval: 0.05,
            samples: 2001,
            breakpoints: &[],
        },
        &settings,
        Budget {
            max_steps: 10,
            cancel: None,
        },
        |_, _, _| {},
    );
    assert!(
        matches!(budget, Err(SolveError::StepBudget(10, _))),
        "{budget:?}"
    );
    let flag = AtomicBool::new(true);
    let cancelled = solve(
        &mut Oscillator,
        &[1.0, 0.0],
        &Sampling {
            interval: 0.05,
            samples: 2001,
            breakpoints: &[],
        },
        &settings,
        Budget {
            max_steps: 1000,
            cancel: Some(&flag),
        },
        |_, _, _| {},
    );
    assert!(
        matches!(cancelled, Err(SolveError::Cancelled(_))),
        "{cancelled:?}"
    );
}

/// `ẋ = t` before a kink at `T_KINK`, `2T − t` after — continuous, its slope jumping, as at a
/// profile knot: the right-hand side the integrators must never step across, recording the time
/// of every evaluation (trial stages of rejected steps too).
struct Kink {
    times: Vec<f64>,
}
const T_KINK: f64 = 1.2345;
impl OdeSystem for Kink {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, t: f64, _x: &[f64], dx: &mut [f64]) -> Result<(), SolveError> {
        self.times.push(t);
        dx[0] = if t < T_KINK { t } else { 2.0 * T_KINK - t };
        Ok(())
    }
}

/// The exact solution from `x(0) = 0`: `t²/2`, then `T²/2 + 2T(t − T) − (t² − T²)/2`.
fn kink_exact(t: f64) -> f64 {
    if t <= T_KINK {
        0.5 * t * t
    } else {
        0.5 * T_KINK * T_KINK + 2.0 * T_KINK * (t - T_KINK) - 0.5 * (t * t - T_KINK * T_KINK)
    }
}

/// Runs the kink with or without it as a breakpoint; the evaluation times and the worst error
/// against the exact solution over the samples.
fn run_kink(method: Method, breakpoints: &[f64]) -> (Vec<f64>, f64) {
    let mut system = Kink { times: Vec::new() };
    let mut worst: f64 = 0.0;
    solve(
        &mut system,
        &[0.0],
        &Sampling {
            interval: 0.1,
            samples: 31,
            breakpoints,
        },
        &Settings::for_method(method),
        Budget {
            max_steps: 100_000,
            cancel: None,
        },
        |_, t, x| worst = worst.max((x[0] - kink_exact(t)).abs()),
    )
    .unwrap();
    (system.times, worst)
}

/// A breakpoint is never stepped over, by any method: no stage of any step, accepted or
/// rejected, is evaluated past it before every evaluation short of it is done. Then the
/// solution, quadratic on each side, is integrated to rounding (every scheme is exact for it).
/// Without the breakpoint the same run does evaluate across the kink (so the check can fail).
#[test]
fn no_method_steps_over_a_breakpoint() {
    for method in [Method::Dop853, Method::Dopri5, Method::Vern6, Method::Rk4] {
        let (times, worst) = run_kink(method, &[T_KINK]);
        let first_after = times
            .iter()
            .position(|&t| t > T_KINK)
            .expect("the run goes on");
        assert!(
            times[first_after..].iter().all(|&t| t >= T_KINK),
            "{method:?}: an evaluation short of the breakpoint after one past it"
        );
        // Rounding only: the sums of some hundred steps on values up to 4.6.
        assert!(
            worst < 1e-11,
            "{method:?}: {worst:e} from the exact solution"
        );
        if method != Method::Rk4 {
            // The adaptive methods' free steps, without the breakpoint, straddle the kink (RK4's
            // fixed grid may put a stage on it: left out of this control).
            let (times, worst) = run_kink(method, &[]);
            let first_after = times.iter().position(|&t| t > T_KINK).unwrap();
            assert!(
                times[first_after..].iter().any(|&t| t < T_KINK) || worst > 1e-9,
                "{method:?}: without the breakpoint the kink went unnoticed"
            );
        }
    }
}

/// A rooted tree, its subtrees in canonical (sorted) order: the elementary differentials that
/// the order conditions of a Runge–Kutta method are indexed by (Butcher).
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct Tree(Vec<Tree>);

impl Tree {
    fn order(&self) -> usize {
        1 + self.0.iter().map(Tree::order).sum::<usize>()
    }

    /// γ(t) = |t| Π γ(subtrees): the exact solution's weight is 1/γ.
    fn density(&self) -> f64 {
        self.order() as f64 * self.0.iter().map(Tree::density).product::<f64>()
    }

    /// Every tree with one more node: a leaf added under each node in turn.
    fn grown(&self) -> Vec<Tree> {
        let mut out = vec![{
            let mut t = self.clone();
            t.0.push(Tree(Vec::new()));
            t.0.sort();
            t
        }];
        for (i, child) in self.0.iter().enumerate() {
            for g in child.grown() {
                let mut t = self.clone();
                t.0[i] = g;
                t.0.sort();
                out.push(t);
            }
        }
        out
    }

    /// The stage weights `Φ_i(t)`: 1 for the single node, else Π over subtrees of `Σ_j a_ij Φ_j`.
    fn weights(&self, a: &[Vec<f64>]) -> Vec<f64> {
        let mut phi = vec![1.0; a.len()];
        for child in &self.0 {
            let inner = child.weights(a);
            for (p, row) in phi.iter_mut().zip(a) {
                *p *= row.iter().zip(&inner).map(|(x, y)| x * y).sum::<f64>();
            }
        }
        phi
    }
}

/// All rooted trees of orders 1 to `max`, each order's once.
fn trees(max: usize) -> Vec<Tree> {
    let mut by_order = vec![vec![Tree(Vec::new())]];
    while by_order.len() < max {
        let mut next: Vec<Tree> = by_order
            .last()
            .unwrap()
            .iter()
            .flat_map(Tree::grown)
            .collect();
        next.sort();
        next.dedup();
        by_order.push(next);
    }
    by_order.concat()
}

/// The worst residual `|Σ b_i Φ_i(t) − θ^|t| / γ(t)|` over the trees of order `order`, relative
/// to the same sum taken over absolute values: the size f64 rounding leaves, about 1e-16 of it,
/// whatever the size of the coefficients (Verner's reach 2.3e4 and cancel). `size_b` bounds the
/// weights' own rounding: `|b|`, or for a continuous extension its terms' absolute values.
fn residual(a: &[Vec<f64>], (b, size_b): (&[f64], &[f64]), theta: f64, order: usize) -> f64 {
    let abs_a: Vec<Vec<f64>> = a
        .iter()
        .map(|r| r.iter().map(|x| x.abs()).collect())
        .collect();
    trees(order)
        .iter()
        .filter(|t| t.order() == order)
        .map(|t| {
            let (phi, scale) = (t.weights(a), t.weights(&abs_a));
            let sum: f64 = b.iter().zip(&phi).map(|(x, y)| x * y).sum();
            let size: f64 = size_b.iter().zip(&scale).map(|(x, y)| x * y).sum();
            (sum - theta.powi(order as i32) / t.density()).abs() / size
        })
        .fold(0.0, f64::max)
}

fn absolute(v: &[f64]) -> Vec<f64> {
    v.iter().map(|x| x.abs()).collect()
}

#[test]
fn the_tree_count_is_butchers() {
    // 1, 1, 2, 4, 9, 20, 48, 115 trees of orders 1 to 8 (OEIS A000081).
    let all = trees(8);
    let counts: Vec<usize> = (1..=8)
        .map(|p| all.iter().filter(|t| t.order() == p).count())
        .collect();
    assert_eq!(counts, [1, 1, 2, 4, 9, 20, 48, 115]);
}

#[test]
fn verner_6_5_meets_its_order_conditions() {
    use super::vern6::tableau::{A, B, C, E, P};
    // Ten stages: the step's nine and the extension's.
    let a: Vec<Vec<f64>> = A
        .iter()
        .map(|r| r.iter().copied().chain([0.0]).collect())
        .collect();
    for (s, row) in a.iter().enumerate() {
        assert!((row.iter().sum::<f64>() - C[s]).abs() < 1e-13, "row {s}");
    }
    assert_eq!(A[8], B, "first same as last");
    let b: Vec<f64> = B.iter().copied().chain([0.0]).collect();
    let low: Vec<f64> = b
        .iter()
        .zip(E.iter().chain(&[0.0]))
        .map(|(x, e)| x + e)
        .collect();
    let (abs_b, abs_low) = (absolute(&b), absolute(&low));
    for p in 1..=6 {
        assert!(residual(&a, (&b, &abs_b), 1.0, p) < 1e-14, "order {p}");
    }
    assert!(
        residual(&a, (&b, &abs_b), 1.0, 7) > 1e-9,
        "it is not of order 7"
    );
    for p in 1..=5 {
        assert!(
            residual(&a, (&low, &abs_low), 1.0, p) < 1e-14,
            "embedded, order {p}"
        );
    }
    assert!(
        residual(&a, (&low, &abs_low), 1.0, 6) > 1e-9,
        "the embedded pair is of order 5 only"
    );
    for theta in [0.3_f64, 0.7, 1.0] {
        let powers: Vec<f64> = (1..=6).map(|k| theta.powi(k)).collect();
        let dot =
            |p: &[f64; 6], f: fn(f64) -> f64| p.iter().zip(&powers).map(|(c, t)| f(*c) * t).sum();
        let w: Vec<f64> = P.iter().map(|p| dot(p, |c| c)).collect();
        let size_w: Vec<f64> = P.iter().map(|p| dot(p, f64::abs)).collect();
        for p in 1..=5 {
            assert!(
                residual(&a, (&w, &size_w), theta, p) < 1e-14,
                "θ = {theta}, order {p}"
            );
        }
        if theta == 1.0 {
            for ((wi, bi), size) in w.iter().zip(&b).zip(&size_w) {
                assert!(
                    (wi - bi).abs() <= 1e-15 * size,
                    "the extension ends on the step"
                );
            }
        }
    }
}

#[test]
fn dop853_and_dp5_meet_their_order_conditions() {
    use super::dop853::dop853_tableau::{A as A853, C as C853};
    let mut a = vec![vec![0.0; 12]; 13];
    for &(r, c, v) in A853.iter().filter(|e| e.0 <= 12) {
        a[r][c] = v;
    }
    let b = a.pop().unwrap();
    for (s, row) in a.iter().enumerate() {
        assert!((row.iter().sum::<f64>() - C853[s]).abs() < 1e-14, "row {s}");
    }
    for p in 1..=8 {
        assert!(
            residual(&a, (&b, &absolute(&b)), 1.0, p) < 1e-14,
            "DOP853, order {p}"
        );
    }
    use super::dopri5::{DP5_A, DP5_B};
    let a: Vec<Vec<f64>> = DP5_A
        .iter()
        .map(|r| r.iter().copied().chain([0.0]).collect())
        .collect();
    for p in 1..=5 {
        assert!(
            residual(&a, (&DP5_B, &absolute(&DP5_B)), 1.0, p) < 1e-14,
            "DP5, order {p}"
        );
    }
}
