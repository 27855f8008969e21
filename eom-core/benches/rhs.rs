//! Right-hand-side and whole-scenario benchmarks (`cargo bench -p eom-core`).
//!
//! * `rhs/generated-full/N`, `rhs/generated-launch-vehicle/N`: the generated dynamics with the
//!   compile-time variants, N = 1, 2, 4, 8 modes (MSD and pendulum alternating);
//! * `rhs/generated-runtime-set/N`: the full term set chosen at run time (`TermSet`);
//! * `rhs/hand-dense-lu/N`: the first baseline — the same physics written by hand without the
//!   generator, assembled into the dense (6+2N)² mass matrix and solved with nalgebra's LU;
//! * `rhs/hand-schur-cholesky/N`: the second baseline, the plain hand-written form of the
//!   formulation the generated code implements (the mode blocks condensed into the vehicle rows): the same hand-written blocks, each
//!   mode eliminated into the vehicle's 6×6 block, nalgebra's Cholesky, back-substitution;
//! * `scenario/three-tanks-40s/{dop853,rk4}`: the 40 s three-tank reference end to end in
//!   process (integration, loads, invariants, summary), DOP853 at its default tolerance and RK4
//!   at 1 ms; `scenario/three-tanks-40s/{dopri5,vern6}` the same with the other adaptive
//!   methods at their defaults;
//! * `scenario/three-tanks-40s/closed-loop-50Hz/{dop853,dopri5,vern6}`: the same run under the
//!   contract's example controller sampled at 50 Hz (2000 stops), each method at its default
//!   tolerance; `vern6` is what a document naming no method gets;
//! * `scenario/integrate-only/{generated,hand-dense-lu,hand-schur-cholesky}`: the same DOP853
//!   integration alone (no per-sample outputs) with the generated right-hand side and with the
//!   baselines', so the whole-run figure has its baselines from the same run too.
//!
//! The baseline is measured in the same run, so the ratio is what to read.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use eom_core::document::integrator::{Method, Settings};
use eom_core::document::scenario::Scenario;
use eom_core::eom::slosh::{self, Analogy, TermSet};
use eom_core::model::dynamics::{
    Dynamics, dynamic_len, initial_state, mode_offset, modes_of, normalise_attitude, rotation,
    state_len,
};
use eom_core::model::system::System;
use eom_core::solve::integrate::{Budget, OdeSystem, Sampling, SolveError, Stats, solve};
use eom_core::solve::simulate::simulate;
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector, Vector3};
use std::hint::black_box;
use std::time::Duration;

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v[2], v[1], v[2], 0.0, -v[0], -v[1], v[0], 0.0)
}

/// One mode's blocks of the full model, by hand: `M_vv` (6×6), `M_vq` (6×2), `M_qv` (2×6),
/// `M_qq` (2×2), `f_v` (6) and `f_q` (2), for vehicle unknowns `(a_O, ω̇)` in B.
struct HandBlocks {
    m_vv: SMatrix<f64, 6, 6>,
    m_vq: SMatrix<f64, 6, 2>,
    m_qv: SMatrix<f64, 2, 6>,
    m_qq: SMatrix<f64, 2, 2>,
    f_v: SVector<f64, 6>,
    f_q: SVector<f64, 2>,
}

/// The vehicle's own blocks by hand.
fn hand_vehicle(
    sys: &System,
    t: f64,
    g: &Vector3<f64>,
    w: &Vector3<f64>,
) -> (SMatrix<f64, 6, 6>, SVector<f64, 6>) {
    let f_t = sys.thrust_direction * sys.thrust.at(t);
    let tau = Vector3::from(sys.torque.at(t));
    let (m0, c0, j0) = (sys.mass, sys.cg, sys.inertia);
    let sc = skew(&c0);
    let mut m = SMatrix::<f64, 6, 6>::zeros();
    m.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(Matrix3::identity() * m0));
    m.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-sc * m0));
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(&(sc * m0));
    m.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(j0 - sc * sc * m0));
    let ft = f_t + g * m0 - w.cross(&w.cross(&c0)) * m0;
    let fr = sys.thrust_point.cross(&f_t) + tau + c0.cross(g) * m0
        - w.cross(&(j0 * w))
        - c0.cross(&w.cross(&w.cross(&c0))) * m0;
    let mut f = SVector::<f64, 6>::zeros();
    f.fixed_rows_mut::<3>(0).copy_from(&ft);
    f.fixed_rows_mut::<3>(3).copy_from(&fr);
    (m, f)
}

/// One mode's blocks by hand (MSD or exact pendulum).
fn hand_mode(
    mode: &eom_core::model::mode::Mode,
    x: &[f64],
    j: usize,
    g: &Vector3<f64>,
    w: &Vector3<f64>,
) -> HandBlocks {
    let o = mode_offset(j);
    let (y, z, yd, zd) = (x[o], x[o + 1], x[o + 2], x[o + 3]);
    let (rho, jac, rho_dot, jdqd, force) = match mode.analogy {
        Analogy::Msd => (
            mode.anchor + Vector3::new(0.0, y, z),
            SMatrix::<f64, 3, 2>::new(0.0, 0.0, 1.0, 0.0, 0.0, 1.0),
            Vector3::new(0.0, yd, zd),
            Vector3::zeros(),
            -Vector3::new(0.0, y, z) * mode.stiffness - Vector3::new(0.0, yd, zd) * mode.damping,
        ),
        Analogy::Pendulum => {
            let s = (mode.length * mode.length - y * y - z * z).sqrt();
            let p = y * yd + z * zd;
            let v = Vector3::new(p / s, yd, zd);
            (
                mode.anchor + Vector3::new(-s, y, z),
                SMatrix::<f64, 3, 2>::new(y / s, z / s, 1.0, 0.0, 0.0, 1.0),
                v,
                Vector3::new((yd * yd + zd * zd) / s + p * p / (s * s * s), 0.0, 0.0),
                -v * (mode.damping / (mode.length * mode.length)),
            )
        }
    };
    let mm = mode.mass;
    let sr = skew(&rho);
    let mut m_vv = SMatrix::<f64, 6, 6>::zeros();
    m_vv.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(Matrix3::identity() * mm));
    m_vv.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-sr * mm));
    m_vv.fixed_view_mut::<3, 3>(3, 0).copy_from(&(sr * mm));
    m_vv.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(-sr * sr * mm));
    let mut m_vq = SMatrix::<f64, 6, 2>::zeros();
    m_vq.fixed_view_mut::<3, 2>(0, 0).copy_from(&(jac * mm));
    m_vq.fixed_view_mut::<3, 2>(3, 0)
        .copy_from(&(sr * jac * mm));
    let mut m_qv = SMatrix::<f64, 2, 6>::zeros();
    m_qv.fixed_view_mut::<2, 3>(0, 0)
        .copy_from(&(jac.transpose() * mm));
    m_qv.fixed_view_mut::<2, 3>(0, 3)
        .copy_from(&(-(jac.transpose() * sr) * mm));
    let free = (g - w.cross(&w.cross(&rho)) - w.cross(&rho_dot) * 2.0 - jdqd) * mm;
    let mut f_v = SVector::<f64, 6>::zeros();
    f_v.fixed_rows_mut::<3>(0).copy_from(&free);
    f_v.fixed_rows_mut::<3>(3).copy_from(&rho.cross(&free));
    HandBlocks {
        m_vv,
        m_vq,
        m_qv,
        m_qq: jac.transpose() * jac * mm,
        f_v,
        f_q: jac.transpose() * (free + force),
    }
}

/// `ẋ` from the solved accelerations (the kinematics both baselines share).
fn hand_derivative(x: &[f64], r: &Matrix3<f64>, u: &[f64], dx: &mut [f64]) {
    let n = modes_of(x.len());
    let w = Vector3::new(x[10], x[11], x[12]);
    let a_n = r * Vector3::new(u[0], u[1], u[2]);
    let (qw, qx, qy, qz) = (x[6], x[7], x[8], x[9]);
    dx[0..3].copy_from_slice(&x[3..6]);
    dx[3..6].copy_from_slice(a_n.as_slice());
    dx[6] = -0.5 * (qx * w[0] + qy * w[1] + qz * w[2]);
    dx[7] = 0.5 * (qw * w[0] + qy * w[2] - qz * w[1]);
    dx[8] = 0.5 * (qw * w[1] + qz * w[0] - qx * w[2]);
    dx[9] = 0.5 * (qw * w[2] + qx * w[1] - qy * w[0]);
    dx[10..13].copy_from_slice(&u[3..6]);
    for j in 0..n {
        let o = mode_offset(j);
        dx[o] = x[o + 2];
        dx[o + 1] = x[o + 3];
        dx[o + 2] = u[6 + 2 * j];
        dx[o + 3] = u[7 + 2 * j];
    }
    // The charts (identity here: these baselines are written on the lateral offsets).
    dx[dynamic_len(n)..].fill(0.0);
}

/// The first baseline: the full model by hand, dense (6+2N)² assembly, nalgebra LU. Writes ẋ.
fn hand_dense_lu(sys: &System, t: f64, x: &[f64], dx: &mut [f64]) {
    let n = sys.modes.len();
    let dim = 6 + 2 * n;
    let r = rotation(&x[6..10]);
    let g = r.transpose() * sys.gravity;
    let w = Vector3::new(x[10], x[11], x[12]);
    let mut m = DMatrix::<f64>::zeros(dim, dim);
    let mut f = DVector::<f64>::zeros(dim);
    let (m0, f0) = hand_vehicle(sys, t, &g, &w);
    m.view_mut((0, 0), (6, 6)).copy_from(&m0);
    f.rows_mut(0, 6).copy_from(&f0);
    for (j, mode) in sys.modes.iter().enumerate() {
        let b = hand_mode(mode, x, j, &g, &w);
        let q = 6 + 2 * j;
        let mut vv = m.view_mut((0, 0), (6, 6));
        vv += b.m_vv;
        m.view_mut((0, q), (6, 2)).copy_from(&b.m_vq);
        m.view_mut((q, 0), (2, 6)).copy_from(&b.m_qv);
        m.view_mut((q, q), (2, 2)).copy_from(&b.m_qq);
        let mut fv = f.rows_mut(0, 6);
        fv += b.f_v;
        f.rows_mut(q, 2).copy_from(&b.f_q);
    }
    let u = m.lu().solve(&f).expect("regular mass matrix");
    hand_derivative(x, &r, u.as_slice(), dx);
}

/// The second baseline, the plain hand-written form of the formulation: the same blocks,
/// each mode eliminated into the vehicle's 6×6 block (Schur complement, nalgebra's 2×2 inverse),
/// the 6×6 system solved by nalgebra's Cholesky, each mode back-substituted. Writes ẋ.
fn hand_schur_cholesky(sys: &System, t: f64, x: &[f64], dx: &mut [f64], u: &mut Vec<f64>) {
    let r = rotation(&x[6..10]);
    let g = r.transpose() * sys.gravity;
    let w = Vector3::new(x[10], x[11], x[12]);
    let (mut s, mut f) = hand_vehicle(sys, t, &g, &w);
    let mut kept: [(SMatrix<f64, 2, 6>, SVector<f64, 2>); 8] =
        [(SMatrix::zeros(), SVector::zeros()); 8];
    for (j, mode) in sys.modes.iter().enumerate() {
        let b = hand_mode(mode, x, j, &g, &w);
        let inv = b.m_qq.try_inverse().expect("regular M_qq");
        let gain = inv * b.m_qv;
        let free = inv * b.f_q;
        s += b.m_vv - b.m_vq * gain;
        f += b.f_v - b.m_vq * free;
        kept[j] = (gain, free);
    }
    let uv = s
        .cholesky()
        .expect("positive-definite condensed matrix")
        .solve(&f);
    u.clear();
    u.extend_from_slice(uv.as_slice());
    for (gain, free) in kept.iter().take(sys.modes.len()) {
        let qdd = free - gain * uv;
        u.extend_from_slice(qdd.as_slice());
    }
    hand_derivative(x, &r, u, dx);
}

/// A lander with `n` modes (MSD and pendulum alternating), in a generic moving state.
fn system_with(n: usize) -> (System, Vec<f64>) {
    let mut slosh = Vec::new();
    for j in 0..n {
        let side = if j % 2 == 0 { 1.0 } else { -1.0 };
        let station = 0.4 + 0.15 * j as f64;
        if j % 2 == 0 {
            slosh.push(serde_json::json!({"type": "msd", "mass": 400 + 30 * j, "position": [station, side * 1.1, 0.2], "stiffness": 2000, "damping": 10,
                "initial": {"displacement": [0.03, -0.02], "velocity": [0.05, 0.01]}}));
        } else {
            slosh.push(serde_json::json!({"type": "pendulum", "mass": 350 + 20 * j, "hinge": [station + 0.6, side * 1.1, -0.2], "length": 0.5, "damping": 3,
                "initial": {"displacement": [0.04, 0.02], "velocity": [-0.03, 0.02]}}));
        }
    }
    let doc = serde_json::json!({
        "gravity": [0, 0, -1.625],
        "vehicle": {"mass": 9000, "cg": [0.05, 0.02, -0.01], "inertia": [[12000, 100, 0], [100, 15000, 50], [0, 50, 14000]]},
        "thrust": {"point": [-2, 0, 0], "magnitude": 30000},
        "torque": [100, 2000, -300],
        "slosh": slosh,
        "initial": {"position": [0, 0, 1500], "velocity": [10, 0, -30], "attitude": [0.7026398585198939, 0.10037712264569913, -0.7026398585198939, 0.050188561322849566], "rates": [0.1, 0.2, -0.05]},
        "duration": 1.0, "output_interval": 0.1
    });
    let sys = Scenario::from_json(&doc.to_string())
        .unwrap()
        .validate()
        .unwrap();
    let x = initial_state(&sys);
    (sys, x)
}

fn rhs(c: &mut Criterion) {
    let mut group = c.benchmark_group("rhs");
    group
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    for n in [1usize, 2, 4, 8] {
        let (sys, x) = system_with(n);
        let mut dx = vec![0.0; x.len()];
        // The baseline computes the same derivative as the generated code.
        let mut check = vec![0.0; x.len()];
        hand_dense_lu(&sys, 0.3, &x, &mut check);
        Dynamics::new(&sys, slosh::Full::default())
            .eval(0.3, &x, &mut dx)
            .unwrap();
        for (a, b) in dx.iter().zip(&check) {
            assert!(
                (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
                "baseline disagrees: {a} vs {b}"
            );
        }
        let mut u = Vec::with_capacity(6 + 2 * n);
        hand_schur_cholesky(&sys, 0.3, &x, &mut check, &mut u);
        for (a, b) in dx.iter().zip(&check) {
            assert!(
                (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
                "Schur baseline disagrees: {a} vs {b}"
            );
        }
        let mut full = Dynamics::new(&sys, slosh::Full::default());
        group.bench_with_input(BenchmarkId::new("generated-full", n), &n, |b, _| {
            b.iter(|| full.eval(black_box(0.3), black_box(&x), &mut dx).unwrap())
        });
        let mut lv = Dynamics::new(&sys, slosh::LaunchVehicle::default());
        group.bench_with_input(
            BenchmarkId::new("generated-launch-vehicle", n),
            &n,
            |b, _| b.iter(|| lv.eval(black_box(0.3), black_box(&x), &mut dx).unwrap()),
        );
        let mut runtime = Dynamics::new(&sys, black_box(TermSet::ALL));
        group.bench_with_input(BenchmarkId::new("generated-runtime-set", n), &n, |b, _| {
            b.iter(|| {
                runtime
                    .eval(black_box(0.3), black_box(&x), &mut dx)
                    .unwrap()
            })
        });
        // A set no named variant has: the generic run-time path, every term behind its mask.
        let mut unnamed = Dynamics::new(
            &sys,
            black_box(TermSet::ALL.without(slosh::Term::Gyroscopic)),
        );
        group.bench_with_input(
            BenchmarkId::new("generated-runtime-unnamed", n),
            &n,
            |b, _| {
                b.iter(|| {
                    unnamed
                        .eval(black_box(0.3), black_box(&x), &mut dx)
                        .unwrap()
                })
            },
        );
        // Every mode's damping an amplitude law (its coefficient computed from the state at
        // every evaluation): against `generated-full`, what a law costs.
        let mut lawful = sys.clone();
        for mode in &mut lawful.modes {
            mode.law = Some(eom_core::model::mode::AmplitudeLaw::linear(
                0.002,
                0.1,
                eom_core::model::mode::LawKind::Amplitude,
            ));
        }
        let mut law = Dynamics::new(&lawful, slosh::Full::default());
        group.bench_with_input(
            BenchmarkId::new("generated-full-damping-law", n),
            &n,
            |b, _| b.iter(|| law.eval(black_box(0.3), black_box(&x), &mut dx).unwrap()),
        );
        group.bench_with_input(BenchmarkId::new("hand-dense-lu", n), &n, |b, _| {
            b.iter(|| hand_dense_lu(&sys, black_box(0.3), black_box(&x), &mut dx))
        });
        group.bench_with_input(BenchmarkId::new("hand-schur-cholesky", n), &n, |b, _| {
            b.iter(|| hand_schur_cholesky(&sys, black_box(0.3), black_box(&x), &mut dx, &mut u))
        });
    }
    group.finish();
}

fn scenario(c: &mut Criterion) {
    let text = include_str!("../../tests/reference/scenarios/pub-three-tanks-mixed.json");
    let base = Scenario::from_json(text).unwrap().validate().unwrap();
    let mut group = c.benchmark_group("scenario");
    group
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for method in [Method::Dop853, Method::Rk4] {
        let mut sys = base.clone();
        sys.settings = Settings::for_method(method);
        group.bench_function(format!("three-tanks-40s/{}", method.name()), |b| {
            b.iter(|| simulate(black_box(&sys), None).unwrap())
        });
    }
    // The same run closed-loop: the contract's example controller (gimbal with its limits and
    // lag, roll jets) sampled at 50 Hz, so 2000 stops of the integrator.
    let mut doc: serde_json::Value = serde_json::from_str(text).unwrap();
    doc["control"] = serde_json::json!({
        "gimbal": {"kp": 0.8205, "kd": 1.1487, "limit": 0.12, "rate_limit": 0.3, "time_constant": 0.05},
        "rcs": {"axes": ["roll"], "torque": 400.0, "deadband": 0.005, "rate_deadband": 0.002, "min_on_time": 0.02},
        "sample_rate": 50
    });
    let closed = Scenario::from_json(&doc.to_string())
        .unwrap()
        .validate()
        .unwrap();
    // Left to its default, the sampled run takes Verner's pair (`Method::default_for`).
    assert_eq!(closed.settings.method, Method::Vern6);
    for method in [Method::Dop853, Method::Dopri5, Method::Vern6] {
        let (mut open, mut closed) = (base.clone(), closed.clone());
        open.settings = Settings::for_method(method);
        closed.settings = Settings::for_method(method);
        if method != Method::Dop853 {
            group.bench_function(format!("three-tanks-40s/{}", method.name()), |b| {
                b.iter(|| simulate(black_box(&open), None).unwrap())
            });
        }
        group.bench_function(
            format!("three-tanks-40s/closed-loop-50Hz/{}", method.name()),
            |b| b.iter(|| simulate(black_box(&closed), None).unwrap()),
        );
    }
    let (breakpoints, x0) = (base.breakpoints(), initial_state(&base));
    let sampling = Sampling {
        interval: base.output_interval,
        samples: base.sample_count(),
        breakpoints: &breakpoints,
    };
    let control = Budget {
        max_steps: base.settings.max_steps,
        cancel: None,
    };
    let run = (&x0[..], &sampling, &base.settings, control);
    group.bench_function("integrate-only/generated", |b| {
        b.iter(|| integrate(&mut Dynamics::new(&base, slosh::Full::default()), run))
    });
    group.bench_function("integrate-only/hand-dense-lu", |b| {
        b.iter(|| integrate(&mut HandDenseLu(&base), run))
    });
    group.bench_function("integrate-only/hand-schur-cholesky", |b| {
        b.iter(|| integrate(&mut HandSchur(&base, Vec::with_capacity(12)), run))
    });
    group.finish();
}

/// The whole integration with a given right-hand side, its samples only looked at.
fn integrate<O: OdeSystem>(
    ode: &mut O,
    (x0, sampling, settings, control): (&[f64], &Sampling<'_>, &Settings, Budget<'_>),
) -> Stats {
    solve(ode, x0, sampling, settings, control, |_, _, x| {
        black_box(x);
    })
    .unwrap()
}

/// The baseline right-hand side as an ODE system.
struct HandDenseLu<'a>(&'a System);

impl OdeSystem for HandDenseLu<'_> {
    fn dim(&self) -> usize {
        state_len(self.0.modes.len())
    }

    fn dynamic_dim(&self) -> usize {
        dynamic_len(self.0.modes.len())
    }

    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SolveError> {
        hand_dense_lu(self.0, t, x, dx);
        Ok(())
    }

    fn project(&self, x: &mut [f64]) {
        normalise_attitude(x);
    }
}

/// The Schur baseline's right-hand side as an ODE system (with its buffer for `u̇`).
struct HandSchur<'a>(&'a System, Vec<f64>);

impl OdeSystem for HandSchur<'_> {
    fn dim(&self) -> usize {
        state_len(self.0.modes.len())
    }

    fn dynamic_dim(&self) -> usize {
        dynamic_len(self.0.modes.len())
    }

    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SolveError> {
        hand_schur_cholesky(self.0, t, x, dx, &mut self.1);
        Ok(())
    }

    fn project(&self, x: &mut [f64]) {
        normalise_attitude(x);
    }
}

criterion_group!(benches, rhs, scenario);
criterion_main!(benches);
