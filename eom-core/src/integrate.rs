//! Integrators: DOP853 and Dormand–Prince 5(4) with step-size control and dense output, and
//! fixed-step classical RK4.
//!
//! Samples land exactly on the requested times: the adaptive methods interpolate inside each
//! accepted step with their continuous extensions (order 7 for DOP853, Shampine's order-4 one
//! for DP5), RK4 splits its steps so that every sample is a step boundary. Profile knots are
//! breakpoints: no step ever crosses one, because the right-hand side has a kink there. The
//! system may project its state after each accepted step (the quaternion is renormalised). A step
//! budget and a cancellation flag are checked in the loop: exceeding the one or raising the other
//! ends the run with an error instead of a hang.
//!
//! Coefficients: Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.5 and the `dop853.f` code; the
//! DP5 dense output is Shampine (1986), as in SciPy's `RK45`.

use crate::scenario::{IntegratorOptions, Problems};
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};

/// Integration method.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Dormand–Prince 8(5,3), dense output of order 7 (the default).
    #[default]
    Dop853,
    /// Dormand–Prince 5(4), dense output of order 4.
    Dopri5,
    /// Classical fourth-order Runge–Kutta at a fixed step.
    Rk4,
}

impl Method {
    /// The method's name in documents.
    pub fn name(self) -> &'static str {
        match self {
            Method::Dop853 => "dop853",
            Method::Dopri5 => "dopri5",
            Method::Rk4 => "rk4",
        }
    }
}

/// Default tolerance of DOP853: meets the references to 1e-6 with margin.
pub const DEFAULT_TOLERANCE_DOP853: f64 = 1e-10;
/// Default tolerance of DP5(4): tighter, since it is only fifth order.
pub const DEFAULT_TOLERANCE_DOPRI5: f64 = 1e-11;
/// Default RK4 step (s).
pub const DEFAULT_RK4_STEP: f64 = 1e-3;
/// Default step budget.
pub const DEFAULT_MAX_STEPS: u64 = 5_000_000;

/// Resolved integration settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Method.
    pub method: Method,
    /// Relative tolerance (adaptive methods).
    pub rtol: f64,
    /// Absolute tolerance (adaptive methods).
    pub atol: f64,
    /// Fixed step (RK4) (s).
    pub step: f64,
    /// Step budget.
    pub max_steps: u64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings::for_method(Method::Dop853)
    }
}

impl Settings {
    /// The defaults of one method.
    pub fn for_method(method: Method) -> Settings {
        let tol = match method {
            Method::Dopri5 => DEFAULT_TOLERANCE_DOPRI5,
            _ => DEFAULT_TOLERANCE_DOP853,
        };
        Settings {
            method,
            rtol: tol,
            atol: tol,
            step: DEFAULT_RK4_STEP,
            max_steps: DEFAULT_MAX_STEPS,
        }
    }

    /// Resolves an `integrator` section, reporting bad fields under `prefix`.
    pub fn from_options(
        options: Option<&IntegratorOptions>,
        prefix: &str,
        p: &mut Problems,
    ) -> Settings {
        let Some(o) = options else {
            return Settings::default();
        };
        let mut s = Settings::for_method(o.method.unwrap_or_default());
        if let Some(rtol) = o.rtol {
            if rtol.is_finite() && (1e-14..=1e-1).contains(&rtol) {
                s.rtol = rtol;
            } else {
                p.push(format!("{prefix}/rtol"), "must be between 1e-14 and 0.1");
            }
        }
        if let Some(atol) = o.atol {
            if atol.is_finite() && (1e-16..=1.0).contains(&atol) {
                s.atol = atol;
            } else {
                p.push(format!("{prefix}/atol"), "must be between 1e-16 and 1");
            }
        }
        if let Some(step) = o.step {
            if step.is_finite() && (1e-6..=1.0).contains(&step) {
                s.step = step;
            } else {
                p.push(format!("{prefix}/step"), "must be between 1e-6 s and 1 s");
            }
        }
        if let Some(max) = o.max_steps {
            if max > 0 {
                s.max_steps = max;
            } else {
                p.push(format!("{prefix}/max_steps"), "must be at least 1");
            }
        }
        s
    }
}

/// Why an integration stopped early.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// More steps than the budget allows.
    #[error("step budget of {0} steps exhausted at t = {1} s")]
    StepBudget(u64, f64),
    /// The cancellation flag was raised (deadline or client gone).
    #[error("cancelled at t = {0} s")]
    Cancelled(f64),
    /// The step size fell below what the time resolution allows.
    #[error("step size underflow at t = {0} s: the motion is too violent for the tolerances")]
    StepSizeUnderflow(f64),
    /// The state became non-finite.
    #[error("the state became non-finite at t = {0} s")]
    NonFinite(f64),
    /// The right-hand side could not be evaluated.
    #[error("{0}")]
    Dynamics(String),
}

/// A first-order system `ẋ = f(t, x)` on `f64` slices.
pub trait OdeSystem {
    /// State dimension.
    fn dim(&self) -> usize;
    /// Writes `f(t, x)` into `dx`.
    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SolveError>;
    /// How many leading entries of the state are integrated and measured by the error norm; the
    /// rest are parameters of the coordinates (e.g. a pendulum's chart) whose derivative the
    /// system writes as zero, so they stay exactly constant over a step.
    fn dynamic_dim(&self) -> usize {
        self.dim()
    }
    /// Projects the state after an accepted step (e.g. renormalises a quaternion).
    fn project(&self, _x: &mut [f64]) {}
    /// After an accepted step (and [`OdeSystem::project`]), may express the state in new
    /// coordinates of the same physical state (e.g. re-centre a chart); returns `true` if it did,
    /// and the integrator then evaluates its first stage anew there.
    fn recentre(&mut self, _x: &mut [f64]) -> bool {
        false
    }
    /// At `t = 0` and at every breakpoint the integrator has stopped at, with the state there:
    /// a sampled controller reads it and changes what it holds. Returns `true` if the
    /// right-hand side changed, and the integrator then evaluates its first stage anew.
    fn sample(&mut self, _t: f64, _x: &[f64]) -> bool {
        false
    }
}

/// Loop controls: the step budget and an optional cancellation flag.
#[derive(Clone, Copy, Debug)]
pub struct Control<'a> {
    /// Step budget.
    pub max_steps: u64,
    /// Raised by another thread to stop the run.
    pub cancel: Option<&'a AtomicBool>,
}

/// What a run cost.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Stats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Right-hand-side evaluations.
    pub evaluations: u64,
}

/// The output grid and the breakpoints of a run.
#[derive(Clone, Copy, Debug)]
pub struct Sampling<'a> {
    /// Sample spacing: sample k is at `k · interval` (s).
    pub interval: f64,
    /// Number of samples, the first at t = 0.
    pub samples: usize,
    /// Times no step may cross (profile knots).
    pub breakpoints: &'a [f64],
}

/// Integrates from `t = 0` and calls `observe(k, t_k, x(t_k))` at every sample of `grid`,
/// stepping across no breakpoint.
pub fn solve<S: OdeSystem>(
    system: &mut S,
    x0: &[f64],
    grid: &Sampling<'_>,
    settings: &Settings,
    control: Control<'_>,
    mut observe: impl FnMut(usize, f64, &[f64]),
) -> Result<Stats, SolveError> {
    let Sampling {
        interval,
        samples,
        breakpoints,
    } = *grid;
    let sample_time = |k: usize| k as f64 * interval;
    let t_end = sample_time(samples - 1);
    run(
        system,
        x0,
        (0.0, t_end),
        &sample_time,
        samples,
        breakpoints,
        settings,
        control,
        &mut observe,
    )
}

/// Integrates from `(t0, x)` to `t1`, stepping across no breakpoint, and leaves the state at
/// `t1` in `x`: a host's step. The integrator starts afresh (its first step estimated again),
/// so a sequence of calls is not bit-identical to one [`solve`] over the same span, but within
/// the method's tolerance of it.
#[allow(clippy::too_many_arguments)]
pub fn advance<S: OdeSystem>(
    system: &mut S,
    x: &mut [f64],
    t0: f64,
    t1: f64,
    breakpoints: &[f64],
    settings: &Settings,
    control: Control<'_>,
) -> Result<Stats, SolveError> {
    let sample_time = |k: usize| if k == 0 { t0 } else { t1 };
    let start = x.to_vec();
    let stats = run(
        system,
        &start,
        (t0, t1),
        &sample_time,
        2,
        breakpoints,
        settings,
        control,
        &mut |k, _, state| {
            if k == 1 {
                x.copy_from_slice(state);
            }
        },
    )?;
    Ok(stats)
}

#[allow(clippy::too_many_arguments)]
fn run<S: OdeSystem>(
    system: &mut S,
    x0: &[f64],
    span: (f64, f64),
    sample_time: &dyn Fn(usize) -> f64,
    samples: usize,
    breakpoints: &[f64],
    settings: &Settings,
    control: Control<'_>,
    observe: &mut dyn FnMut(usize, f64, &[f64]),
) -> Result<Stats, SolveError> {
    match settings.method {
        Method::Rk4 => rk4(
            system,
            x0,
            span,
            sample_time,
            samples,
            breakpoints,
            settings,
            control,
            observe,
        ),
        Method::Dopri5 => adaptive::<S, Dopri5>(
            system,
            x0,
            span,
            sample_time,
            samples,
            breakpoints,
            settings,
            control,
            observe,
        ),
        Method::Dop853 => adaptive::<S, Dop853>(
            system,
            x0,
            span,
            sample_time,
            samples,
            breakpoints,
            settings,
            control,
            observe,
        ),
    }
}

fn check_control(control: &Control<'_>, stats: &Stats, t: f64) -> Result<(), SolveError> {
    if stats.steps + stats.rejected >= control.max_steps {
        return Err(SolveError::StepBudget(control.max_steps, t));
    }
    if let Some(flag) = control.cancel
        && flag.load(Ordering::Relaxed)
    {
        return Err(SolveError::Cancelled(t));
    }
    Ok(())
}

fn all_finite(x: &[f64]) -> bool {
    x.iter().all(|v| v.is_finite())
}

#[allow(clippy::too_many_arguments)]
fn rk4<S: OdeSystem>(
    system: &mut S,
    x0: &[f64],
    (t0, t_end): (f64, f64),
    sample_time: &dyn Fn(usize) -> f64,
    samples: usize,
    breakpoints: &[f64],
    settings: &Settings,
    control: Control<'_>,
    observe: &mut dyn FnMut(usize, f64, &[f64]),
) -> Result<Stats, SolveError> {
    let n = system.dim();
    let mut x = x0.to_vec();
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
    );
    let mut stats = Stats::default();
    system.sample(t0, &x);
    observe(0, t0, &x);
    let mut t = t0;
    let mut knots = breakpoints
        .iter()
        .copied()
        .filter(|&b| b > t0 && b < t_end)
        .peekable();
    for k in 1..samples {
        let t_sample = sample_time(k);
        // Sub-intervals up to the next sample, split at every knot on the way.
        loop {
            let stop = match knots.peek() {
                Some(&b) if b < t_sample - 1e-12 => {
                    knots.next();
                    b
                }
                Some(&b) if b <= t_sample + 1e-12 => {
                    knots.next();
                    t_sample
                }
                _ => t_sample,
            };
            let steps = ((stop - t) / settings.step - 1e-9).ceil().max(1.0) as usize;
            let h = (stop - t) / steps as f64;
            let start = t;
            for i in 0..steps {
                check_control(&control, &stats, t)?;
                let ti = start + i as f64 * h;
                system.rhs(ti, &x, &mut k1)?;
                for j in 0..n {
                    tmp[j] = x[j] + 0.5 * h * k1[j];
                }
                system.rhs(ti + 0.5 * h, &tmp, &mut k2)?;
                for j in 0..n {
                    tmp[j] = x[j] + 0.5 * h * k2[j];
                }
                system.rhs(ti + 0.5 * h, &tmp, &mut k3)?;
                for j in 0..n {
                    tmp[j] = x[j] + h * k3[j];
                }
                system.rhs(ti + h, &tmp, &mut k4)?;
                for j in 0..n {
                    x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
                }
                system.project(&mut x);
                system.recentre(&mut x);
                stats.steps += 1;
                stats.evaluations += 4;
                if !all_finite(&x) {
                    return Err(SolveError::NonFinite(ti + h));
                }
            }
            t = stop;
            system.sample(t, &x);
            if stop == t_sample {
                break;
            }
        }
        observe(k, t_sample, &x);
    }
    Ok(stats)
}

/// An embedded Runge–Kutta pair with a continuous extension.
trait Scheme {
    /// Order of the error estimator (the step-size exponent is `−1/(q+1)`).
    const ESTIMATOR_ORDER: f64;
    /// Stage storage (rows of length n), the error norm taken over the first `m` entries.
    fn new(n: usize, m: usize) -> Self;
    /// One trial step from `(t, x)` with `f0 = f(t, x)`; writes `x_new` and `f_new = f(t+h, x_new)`,
    /// returns the scaled error norm (≤ 1 accepts).
    #[allow(clippy::too_many_arguments)]
    fn step<S: OdeSystem>(
        &mut self,
        system: &mut S,
        t: f64,
        h: f64,
        x: &[f64],
        f0: &[f64],
        x_new: &mut [f64],
        f_new: &mut [f64],
        rtol: f64,
        atol: f64,
        evaluations: &mut u64,
    ) -> Result<f64, SolveError>;
    /// Prepares interpolation over the last accepted step.
    #[allow(clippy::too_many_arguments)]
    fn prepare_dense<S: OdeSystem>(
        &mut self,
        system: &mut S,
        t: f64,
        h: f64,
        x: &[f64],
        x_new: &[f64],
        f0: &[f64],
        f_new: &[f64],
        evaluations: &mut u64,
    ) -> Result<(), SolveError>;
    /// The state at `t + θh` of the prepared step.
    fn interpolate(&self, theta: f64, x: &[f64], out: &mut [f64]);
}

#[allow(clippy::too_many_arguments)]
fn adaptive<S: OdeSystem, M: Scheme>(
    system: &mut S,
    x0: &[f64],
    (t0, t_end): (f64, f64),
    sample_time: &dyn Fn(usize) -> f64,
    samples: usize,
    breakpoints: &[f64],
    settings: &Settings,
    control: Control<'_>,
    observe: &mut dyn FnMut(usize, f64, &[f64]),
) -> Result<Stats, SolveError> {
    const SAFETY: f64 = 0.9;
    const MIN_FACTOR: f64 = 0.2;
    const MAX_FACTOR: f64 = 10.0;
    let n = system.dim();
    let mut scheme = M::new(n, system.dynamic_dim());
    let mut stats = Stats::default();
    let mut x = x0.to_vec();
    let mut f0 = vec![0.0; n];
    let mut x_new = vec![0.0; n];
    let mut f_new = vec![0.0; n];
    let mut dense = vec![0.0; n];
    system.sample(t0, &x);
    system.rhs(t0, &x, &mut f0)?;
    stats.evaluations += 1;
    observe(0, t0, &x);
    let mut next = 1;
    let exponent = -1.0 / (M::ESTIMATOR_ORDER + 1.0);
    let mut t = t0;
    let mut h = initial_step(
        system,
        t0,
        &x,
        &f0,
        M::ESTIMATOR_ORDER + 1.0,
        settings,
        t_end - t0,
        &mut stats,
    )?;
    let mut segment_ends: Vec<f64> = breakpoints
        .iter()
        .copied()
        .filter(|&b| b > t0 && b < t_end)
        .collect();
    segment_ends.push(t_end);
    for &end in &segment_ends {
        while end - t > 1e-13 * end.abs().max(1.0) {
            let mut rejected = false;
            loop {
                check_control(&control, &stats, t)?;
                let landing = t + h >= end - 1e-13 * end.abs().max(1.0);
                let step = if landing { end - t } else { h };
                let error = scheme.step(
                    system,
                    t,
                    step,
                    &x,
                    &f0,
                    &mut x_new,
                    &mut f_new,
                    settings.rtol,
                    settings.atol,
                    &mut stats.evaluations,
                );
                let error = match error {
                    Ok(e) if e.is_finite() => e,
                    // A trial step that left the valid region (non-finite, rod past horizontal):
                    // shrink and retry, as a rejected step.
                    _ if step > 1e-10 * end.abs().max(1.0) => {
                        stats.rejected += 1;
                        h = step * 0.25;
                        rejected = true;
                        continue;
                    }
                    Ok(_) => return Err(SolveError::NonFinite(t)),
                    Err(e) => return Err(e),
                };
                if error <= 1.0 {
                    let t_new = if landing { end } else { t + step };
                    let mut factor = if error == 0.0 {
                        MAX_FACTOR
                    } else {
                        (SAFETY * error.powf(exponent)).min(MAX_FACTOR)
                    };
                    if rejected {
                        factor = factor.min(1.0);
                    }
                    // Samples in (t, t_new]: interpolate inside, take x_new at the end.
                    let mut prepared = false;
                    while next < samples && sample_time(next) <= t_new + 1e-12 {
                        let ts = sample_time(next);
                        if (ts - t_new).abs() <= 1e-12 {
                            observe(next, ts, &x_new);
                        } else {
                            if !prepared {
                                scheme.prepare_dense(
                                    system,
                                    t,
                                    step,
                                    &x,
                                    &x_new,
                                    &f0,
                                    &f_new,
                                    &mut stats.evaluations,
                                )?;
                                prepared = true;
                            }
                            scheme.interpolate((ts - t) / step, &x, &mut dense);
                            system.project(&mut dense);
                            observe(next, ts, &dense);
                        }
                        next += 1;
                    }
                    std::mem::swap(&mut x, &mut x_new);
                    system.project(&mut x);
                    std::mem::swap(&mut f0, &mut f_new);
                    if system.recentre(&mut x) {
                        system.rhs(t_new, &x, &mut f0)?;
                        stats.evaluations += 1;
                    }
                    if !all_finite(&x) {
                        return Err(SolveError::NonFinite(t_new));
                    }
                    stats.steps += 1;
                    t = t_new;
                    if !landing || factor < 1.0 {
                        h = step * factor;
                    }
                    break;
                }
                stats.rejected += 1;
                rejected = true;
                h = step * (SAFETY * error.powf(exponent)).max(MIN_FACTOR);
                if h < 1e-13 * t.abs().max(1.0) {
                    return Err(SolveError::StepSizeUnderflow(t));
                }
            }
        }
        t = end;
        if system.sample(t, &x) {
            system.rhs(t, &x, &mut f0)?;
            stats.evaluations += 1;
        }
    }
    while next < samples {
        // Only reachable through rounding of the final time.
        let ts = sample_time(next);
        observe(next, ts, &x);
        next += 1;
    }
    Ok(stats)
}

fn rms_scaled(v: &[f64], x: &[f64], settings: &Settings) -> f64 {
    let n = v.len() as f64;
    (v.iter()
        .zip(x)
        .map(|(a, b)| (a / (settings.atol + b.abs() * settings.rtol)).powi(2))
        .sum::<f64>()
        / n)
        .sqrt()
}

/// Hairer's starting step (as in `dop853.f` / SciPy's `select_initial_step`).
#[allow(clippy::too_many_arguments)]
fn initial_step<S: OdeSystem>(
    system: &mut S,
    t0: f64,
    x: &[f64],
    f0: &[f64],
    order: f64,
    settings: &Settings,
    span: f64,
    stats: &mut Stats,
) -> Result<f64, SolveError> {
    let m = system.dynamic_dim();
    let d0 = rms_scaled(&x[..m], x, settings);
    let d1 = rms_scaled(&f0[..m], x, settings);
    let h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    let h0 = h0.min(span);
    let x1: Vec<f64> = x.iter().zip(f0).map(|(a, b)| a + h0 * b).collect();
    let mut f1 = vec![0.0; x.len()];
    system.rhs(t0 + h0, &x1, &mut f1)?;
    stats.evaluations += 1;
    let diff: Vec<f64> = f1[..m].iter().zip(f0).map(|(a, b)| a - b).collect();
    let d2 = rms_scaled(&diff, x, settings) / h0;
    let h1 = if d1.max(d2) <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / d1.max(d2)).powf(1.0 / order)
    };
    Ok((100.0 * h0).min(h1).min(span))
}

/// Dormand–Prince 5(4), with the same flat row storage as [`Dop853`].
struct Dopri5 {
    n: usize,
    /// Entries in the error norm.
    m: usize,
    /// The 7 stage derivatives, row `i` at `k[i n..(i + 1) n]`.
    k: Vec<f64>,
    /// The stage argument, later the error estimate.
    tmp: Vec<f64>,
    /// The 4 rows of the continuous extension's coefficients.
    q: Vec<f64>,
    h: f64,
}

const DP5_C: [f64; 6] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0];
const DP5_A: [[f64; 5]; 6] = [
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
    ],
];
const DP5_B: [f64; 6] = [
    35.0 / 384.0,
    0.0,
    500.0 / 1113.0,
    125.0 / 192.0,
    -2187.0 / 6784.0,
    11.0 / 84.0,
];
const DP5_E: [f64; 7] = [
    -71.0 / 57600.0,
    0.0,
    71.0 / 16695.0,
    -71.0 / 1920.0,
    17253.0 / 339200.0,
    -22.0 / 525.0,
    1.0 / 40.0,
];
const DP5_P: [[f64; 4]; 7] = [
    [
        1.0,
        -8048581381.0 / 2820520608.0,
        8663915743.0 / 2820520608.0,
        -12715105075.0 / 11282082432.0,
    ],
    [0.0, 0.0, 0.0, 0.0],
    [
        0.0,
        131558114200.0 / 32700410799.0,
        -68118460800.0 / 10900136933.0,
        87487479700.0 / 32700410799.0,
    ],
    [
        0.0,
        -1754552775.0 / 470086768.0,
        14199869525.0 / 1410260304.0,
        -10690763975.0 / 1880347072.0,
    ],
    [
        0.0,
        127303824393.0 / 49829197408.0,
        -318862633887.0 / 49829197408.0,
        701980252875.0 / 199316789632.0,
    ],
    [
        0.0,
        -282668133.0 / 205662961.0,
        2019193451.0 / 616988883.0,
        -1453857185.0 / 822651844.0,
    ],
    [
        0.0,
        40617522.0 / 29380423.0,
        -110615467.0 / 29380423.0,
        69997945.0 / 29380423.0,
    ],
];

impl Scheme for Dopri5 {
    const ESTIMATOR_ORDER: f64 = 4.0;

    fn new(n: usize, m: usize) -> Self {
        Dopri5 {
            n,
            m,
            k: vec![0.0; 7 * n],
            tmp: vec![0.0; n],
            q: vec![0.0; 4 * n],
            h: 0.0,
        }
    }

    fn step<S: OdeSystem>(
        &mut self,
        system: &mut S,
        t: f64,
        h: f64,
        x: &[f64],
        f0: &[f64],
        x_new: &mut [f64],
        f_new: &mut [f64],
        rtol: f64,
        atol: f64,
        evaluations: &mut u64,
    ) -> Result<f64, SolveError> {
        let (n, m) = (self.n, self.m);
        self.k[..n].copy_from_slice(f0);
        // The parameters past the dynamic part stay as they are over the step.
        self.tmp[m..].copy_from_slice(&x[m..]);
        x_new[m..].copy_from_slice(&x[m..]);
        for s in 1..6 {
            // tmp = x + h Σ a_si K_i, the sum taken first (in the tableau's order), as the
            // published scheme does.
            let (done, rest) = self.k.split_at_mut(s * n);
            let terms: Terms = DP5_A[s][..s]
                .iter()
                .enumerate()
                .map(|(i, &a)| (a, i))
                .collect();
            combine(&mut self.tmp[..m], None, terms.as_slice(), done, n);
            for (tj, xj) in self.tmp[..m].iter_mut().zip(x) {
                *tj = xj + h * *tj;
            }
            system.rhs(t + DP5_C[s] * h, &self.tmp, &mut rest[..n])?;
        }
        let weights: Terms = DP5_B.iter().enumerate().map(|(i, &b)| (b, i)).collect();
        combine(&mut self.tmp[..m], None, weights.as_slice(), &self.k, n);
        for ((xn, xj), acc) in x_new[..m].iter_mut().zip(x).zip(&self.tmp) {
            *xn = xj + h * acc;
        }
        system.rhs(t + h, x_new, f_new)?;
        *evaluations += 6;
        self.k[6 * n..].copy_from_slice(f_new);
        let mut e = std::mem::take(&mut self.tmp);
        let terms: Terms = DP5_E.iter().enumerate().map(|(i, &c)| (c, i)).collect();
        combine(&mut e[..m], None, terms.as_slice(), &self.k, n);
        let mut sum = 0.0;
        for j in 0..m {
            let scale = atol + x[j].abs().max(x_new[j].abs()) * rtol;
            sum += (h * e[j] / scale).powi(2);
        }
        self.tmp = e;
        Ok((sum / self.m as f64).sqrt())
    }

    fn prepare_dense<S: OdeSystem>(
        &mut self,
        _system: &mut S,
        _t: f64,
        h: f64,
        _x: &[f64],
        _x_new: &[f64],
        _f0: &[f64],
        _f_new: &[f64],
        _evaluations: &mut u64,
    ) -> Result<(), SolveError> {
        self.h = h;
        let (n, m) = (self.n, self.m);
        let mut q = std::mem::take(&mut self.q);
        for (c, qc) in q.chunks_exact_mut(n).enumerate() {
            let terms: Terms = DP5_P.iter().enumerate().map(|(i, p)| (p[c], i)).collect();
            combine(&mut qc[..m], None, terms.as_slice(), &self.k, n);
        }
        self.q = q;
        Ok(())
    }

    fn interpolate(&self, theta: f64, x: &[f64], out: &mut [f64]) {
        let n = self.n;
        let p = [theta, theta * theta, theta.powi(3), theta.powi(4)];
        let q = |c| row(&self.q, n, c);
        let (q0, q1, q2, q3) = (q(0), q(1), q(2), q(3));
        let m = self.m;
        for j in 0..m {
            out[j] = x[j] + self.h * (q0[j] * p[0] + q1[j] * p[1] + q2[j] * p[2] + q3[j] * p[3]);
        }
        out[m..n].copy_from_slice(&x[m..n]);
    }
}

/// DOP853: Dormand–Prince 8(5,3).
///
/// Rows are stored flat (row `i` of `k` is `k[i n..(i + 1) n]`) and every combination of rows is
/// one pass of [`combine`] over the components. Each state component still sums its terms in the
/// tableau's order, so results are bit-identical to the component-by-component form.
struct Dop853 {
    n: usize,
    /// Entries in the error norm.
    m: usize,
    /// The 16 stage derivatives.
    k: Vec<f64>,
    /// The stage argument, later the fifth-order error.
    tmp: Vec<f64>,
    /// The third-order error.
    err3: Vec<f64>,
    /// The 7 rows of the continuous extension's coefficients.
    f: Vec<f64>,
}

/// Transcribed digit for digit from the published tables, hence the excess precision.
#[allow(clippy::excessive_precision, clippy::unreadable_literal)]
mod dop853_tableau {
    pub const C: [f64; 16] = [
        0.0,
        0.526001519587677318785587544488e-01,
        0.789002279381515978178381316732e-01,
        0.118350341907227396726757197510,
        0.281649658092772603273242802490,
        0.333333333333333333333333333333,
        0.25,
        0.307692307692307692307692307692,
        0.651282051282051282051282051282,
        0.6,
        0.857142857142857142857142857142,
        1.0,
        1.0,
        0.1,
        0.2,
        0.777777777777777777777777777778,
    ];
    /// Sparse lower-triangular A: (row, col, value).
    pub const A: &[(usize, usize, f64)] = &[
        (1, 0, 5.26001519587677318785587544488e-2),
        (2, 0, 1.97250569845378994544595329183e-2),
        (2, 1, 5.91751709536136983633785987549e-2),
        (3, 0, 2.95875854768068491816892993775e-2),
        (3, 2, 8.87627564304205475450678981324e-2),
        (4, 0, 2.41365134159266685502369798665e-1),
        (4, 2, -8.84549479328286085344864962717e-1),
        (4, 3, 9.24834003261792003115737966543e-1),
        (5, 0, 3.7037037037037037037037037037e-2),
        (5, 3, 1.70828608729473871279604482173e-1),
        (5, 4, 1.25467687566822425016691814123e-1),
        (6, 0, 3.7109375e-2),
        (6, 3, 1.70252211019544039314978060272e-1),
        (6, 4, 6.02165389804559606850219397283e-2),
        (6, 5, -1.7578125e-2),
        (7, 0, 3.70920001185047927108779319836e-2),
        (7, 3, 1.70383925712239993810214054705e-1),
        (7, 4, 1.07262030446373284651809199168e-1),
        (7, 5, -1.53194377486244017527936158236e-2),
        (7, 6, 8.27378916381402288758473766002e-3),
        (8, 0, 6.24110958716075717114429577812e-1),
        (8, 3, -3.36089262944694129406857109825),
        (8, 4, -8.68219346841726006818189891453e-1),
        (8, 5, 2.75920996994467083049415600797e1),
        (8, 6, 2.01540675504778934086186788979e1),
        (8, 7, -4.34898841810699588477366255144e1),
        (9, 0, 4.77662536438264365890433908527e-1),
        (9, 3, -2.48811461997166764192642586468),
        (9, 4, -5.90290826836842996371446475743e-1),
        (9, 5, 2.12300514481811942347288949897e1),
        (9, 6, 1.52792336328824235832596922938e1),
        (9, 7, -3.32882109689848629194453265587e1),
        (9, 8, -2.03312017085086261358222928593e-2),
        (10, 0, -9.3714243008598732571704021658e-1),
        (10, 3, 5.18637242884406370830023853209),
        (10, 4, 1.09143734899672957818500254654),
        (10, 5, -8.14978701074692612513997267357),
        (10, 6, -1.85200656599969598641566180701e1),
        (10, 7, 2.27394870993505042818970056734e1),
        (10, 8, 2.49360555267965238987089396762),
        (10, 9, -3.0467644718982195003823669022),
        (11, 0, 2.27331014751653820792359768449),
        (11, 3, -1.05344954667372501984066689879e1),
        (11, 4, -2.00087205822486249909675718444),
        (11, 5, -1.79589318631187989172765950534e1),
        (11, 6, 2.79488845294199600508499808837e1),
        (11, 7, -2.85899827713502369474065508674),
        (11, 8, -8.87285693353062954433549289258),
        (11, 9, 1.23605671757943030647266201528e1),
        (11, 10, 6.43392746015763530355970484046e-1),
        (12, 0, 5.42937341165687622380535766363e-2),
        (12, 5, 4.45031289275240888144113950566),
        (12, 6, 1.89151789931450038304281599044),
        (12, 7, -5.8012039600105847814672114227),
        (12, 8, 3.1116436695781989440891606237e-1),
        (12, 9, -1.52160949662516078556178806805e-1),
        (12, 10, 2.01365400804030348374776537501e-1),
        (12, 11, 4.47106157277725905176885569043e-2),
        (13, 0, 5.61675022830479523392909219681e-2),
        (13, 6, 2.53500210216624811088794765333e-1),
        (13, 7, -2.46239037470802489917441475441e-1),
        (13, 8, -1.24191423263816360469010140626e-1),
        (13, 9, 1.5329179827876569731206322685e-1),
        (13, 10, 8.20105229563468988491666602057e-3),
        (13, 11, 7.56789766054569976138603589584e-3),
        (13, 12, -8.298e-3),
        (14, 0, 3.18346481635021405060768473261e-2),
        (14, 5, 2.83009096723667755288322961402e-2),
        (14, 6, 5.35419883074385676223797384372e-2),
        (14, 7, -5.49237485713909884646569340306e-2),
        (14, 10, -1.08347328697249322858509316994e-4),
        (14, 11, 3.82571090835658412954920192323e-4),
        (14, 12, -3.40465008687404560802977114492e-4),
        (14, 13, 1.41312443674632500278074618366e-1),
        (15, 0, -4.28896301583791923408573538692e-1),
        (15, 5, -4.69762141536116384314449447206),
        (15, 6, 7.68342119606259904184240953878),
        (15, 7, 4.06898981839711007970213554331),
        (15, 8, 3.56727187455281109270669543021e-1),
        (15, 12, -1.39902416515901462129418009734e-3),
        (15, 13, 2.9475147891527723389556272149),
        (15, 14, -9.15095847217987001081870187138),
    ];
    /// The weights B are row 12 of A.
    pub const E5: [(usize, f64); 8] = [
        (0, 0.1312004499419488073250102996e-1),
        (5, -0.1225156446376204440720569753e1),
        (6, -0.4957589496572501915214079952),
        (7, 0.1664377182454986536961530415e1),
        (8, -0.3503288487499736816886487290),
        (9, 0.3341791187130174790297318841),
        (10, 0.8192320648511571246570742613e-1),
        (11, -0.2235530786388629525884427845e-1),
    ];
    /// E3 = B minus these.
    pub const E3_SHIFT: [(usize, f64); 3] = [
        (0, 0.244094488188976377952755905512),
        (8, 0.733846688281611857341361741547),
        (11, 0.220588235294117647058823529412e-1),
    ];
    pub const D: [[(usize, f64); 12]; 4] = [
        [
            (0, -0.84289382761090128651353491142e1),
            (5, 0.56671495351937776962531783590),
            (6, -0.30689499459498916912797304727e1),
            (7, 0.23846676565120698287728149680e1),
            (8, 0.21170345824450282767155149946e1),
            (9, -0.87139158377797299206789907490),
            (10, 0.22404374302607882758541771650e1),
            (11, 0.63157877876946881815570249290),
            (12, -0.88990336451333310820698117400e-1),
            (13, 0.18148505520854727256656404962e2),
            (14, -0.91946323924783554000451984436e1),
            (15, -0.44360363875948939664310572000e1),
        ],
        [
            (0, 0.10427508642579134603413151009e2),
            (5, 0.24228349177525818288430175319e3),
            (6, 0.16520045171727028198505394887e3),
            (7, -0.37454675472269020279518312152e3),
            (8, -0.22113666853125306036270938578e2),
            (9, 0.77334326684722638389603898808e1),
            (10, -0.30674084731089398182061213626e2),
            (11, -0.93321305264302278729567221706e1),
            (12, 0.15697238121770843886131091075e2),
            (13, -0.31139403219565177677282850411e2),
            (14, -0.93529243588444783865713862664e1),
            (15, 0.35816841486394083752465898540e2),
        ],
        [
            (0, 0.19985053242002433820987653617e2),
            (5, -0.38703730874935176555105901742e3),
            (6, -0.18917813819516756882830838328e3),
            (7, 0.52780815920542364900561016686e3),
            (8, -0.11573902539959630126141871134e2),
            (9, 0.68812326946963000169666922661e1),
            (10, -0.10006050966910838403183860980e1),
            (11, 0.77771377980534432092869265740),
            (12, -0.27782057523535084065932004339e1),
            (13, -0.60196695231264120758267380846e2),
            (14, 0.84320405506677161018159903784e2),
            (15, 0.11992291136182789328035130030e2),
        ],
        [
            (0, -0.25693933462703749003312586129e2),
            (5, -0.15418974869023643374053993627e3),
            (6, -0.23152937917604549567536039109e3),
            (7, 0.35763911791061412378285349910e3),
            (8, 0.93405324183624310003907691704e2),
            (9, -0.37458323136451633156875139351e2),
            (10, 0.10409964950896230045147246184e3),
            (11, 0.29840293426660503123344363579e2),
            (12, -0.43533456590011143754432175058e2),
            (13, 0.96324553959188282948394950600e2),
            (14, -0.39177261675615439165231486172e2),
            (15, -0.14972683625798562581422125276e3),
        ],
    ];
}

/// Where each row of the sparse `A` starts (the table is sorted by row).
const DOP853_ROW_START: [usize; 17] = {
    let a = dop853_tableau::A;
    let mut starts = [a.len(); 17];
    let mut i = a.len();
    while i > 0 {
        i -= 1;
        starts[a[i].0] = i;
    }
    // Row 0 (the first stage, f(t, x)) has no entries and is never asked for; every other row
    // has at least one, so each start is followed by the next row's.
    starts
};

/// The nonzero entries `(row, column, a)` of row `s` of the DOP853 `A`.
fn dop853_row(s: usize) -> &'static [(usize, usize, f64)] {
    &dop853_tableau::A[DOP853_ROW_START[s]..DOP853_ROW_START[s + 1]]
}

/// Row `i` of rows of length `n` stored flat.
fn row(rows: &[f64], n: usize, i: usize) -> &[f64] {
    &rows[i * n..(i + 1) * n]
}

/// Most terms one DOP853 combination has (a stage row, the weights, an error estimate).
const MAX_TERMS: usize = 16;

/// Coefficient and row index of each term of one combination of the rows of K.
struct Terms {
    list: [(f64, usize); MAX_TERMS],
    len: usize,
}

impl Terms {
    fn new() -> Self {
        Terms {
            list: [(0.0, 0); MAX_TERMS],
            len: 0,
        }
    }

    fn push(&mut self, c: f64, row: usize) {
        self.list[self.len] = (c, row);
        self.len += 1;
    }

    fn as_slice(&self) -> &[(f64, usize)] {
        &self.list[..self.len]
    }
}

impl FromIterator<(f64, usize)> for Terms {
    fn from_iter<I: IntoIterator<Item = (f64, usize)>>(iter: I) -> Self {
        let mut terms = Terms::new();
        for (c, row) in iter {
            terms.push(c, row);
        }
        terms
    }
}

/// `out[j] = init[j] + Σ c · rows[i][j]` over `terms` in order (`init` zero when `None`), for
/// every component `j < out.len()`, the rows stored flat with `stride` entries each (a state's
/// parameters past its dynamic part are left out: their derivative is zero).
///
/// The same sums in the same order as one AXPY per term, so bit-identical to them, but each
/// component of `out` is loaded and stored once instead of once per term, and the rows are read
/// four components at a time, which the compiler turns into vector operations.
#[inline(always)]
fn combine(
    out: &mut [f64],
    init: Option<&[f64]>,
    terms: &[(f64, usize)],
    rows: &[f64],
    stride: usize,
) {
    let (n, w) = (out.len(), stride);
    let mut j = 0;
    while j + 4 <= n {
        let mut acc = match init {
            Some(x) => [x[j], x[j + 1], x[j + 2], x[j + 3]],
            None => [0.0; 4],
        };
        for &(c, i) in terms {
            let k = &rows[i * w + j..i * w + j + 4];
            for (a, k) in acc.iter_mut().zip(k) {
                *a += c * k;
            }
        }
        out[j..j + 4].copy_from_slice(&acc);
        j += 4;
    }
    for (j, o) in out.iter_mut().enumerate().skip(j) {
        let mut a = init.map_or(0.0, |x| x[j]);
        for &(c, i) in terms {
            a += c * rows[i * w + j];
        }
        *o = a;
    }
}

impl Dop853 {
    /// Stage `s` from rows `0..s` of K: `tmp = x + h Σ a_si K_i`, then `K_s = f(t + c_s h, tmp)`.
    fn stage<S: OdeSystem>(
        &mut self,
        system: &mut S,
        s: usize,
        t: f64,
        h: f64,
        x: &[f64],
    ) -> Result<(), SolveError> {
        let (n, m) = (self.n, self.m);
        let (done, rest) = self.k.split_at_mut(s * n);
        let terms: Terms = dop853_row(s)
            .iter()
            .map(|&(_, col, a)| (h * a, col))
            .collect();
        combine(&mut self.tmp[..m], Some(x), terms.as_slice(), done, n);
        system.rhs(t + dop853_tableau::C[s] * h, &self.tmp, &mut rest[..n])
    }
}

impl Scheme for Dop853 {
    const ESTIMATOR_ORDER: f64 = 7.0;

    fn new(n: usize, m: usize) -> Self {
        Dop853 {
            n,
            m,
            k: vec![0.0; 16 * n],
            tmp: vec![0.0; n],
            err3: vec![0.0; n],
            f: vec![0.0; 7 * n],
        }
    }

    fn step<S: OdeSystem>(
        &mut self,
        system: &mut S,
        t: f64,
        h: f64,
        x: &[f64],
        f0: &[f64],
        x_new: &mut [f64],
        f_new: &mut [f64],
        rtol: f64,
        atol: f64,
        evaluations: &mut u64,
    ) -> Result<f64, SolveError> {
        use dop853_tableau::{E3_SHIFT, E5};
        let (n, m) = (self.n, self.m);
        self.k[..n].copy_from_slice(f0);
        // The parameters past the dynamic part stay as they are over the step.
        self.tmp[m..].copy_from_slice(&x[m..]);
        x_new[m..].copy_from_slice(&x[m..]);
        for s in 1..12 {
            self.stage(system, s, t, h, x)?;
        }
        // x_new = x + h Σ b_i K_i with b = row 12 of A.
        let weights: Terms = dop853_row(12)
            .iter()
            .map(|&(_, col, b)| (h * b, col))
            .collect();
        combine(&mut x_new[..m], Some(x), weights.as_slice(), &self.k, n);
        system.rhs(t + h, x_new, f_new)?;
        *evaluations += 12;
        self.k[12 * n..13 * n].copy_from_slice(f_new);
        // The fifth- and third-order error estimates, component by component.
        let (mut e5, mut e3) = (
            std::mem::take(&mut self.tmp),
            std::mem::take(&mut self.err3),
        );
        let terms5: Terms = E5.iter().map(|&(i, c)| (c, i)).collect();
        combine(&mut e5[..m], None, terms5.as_slice(), &self.k, n);
        let terms3: Terms = dop853_row(12)
            .iter()
            .map(|&(_, col, b)| (b, col))
            .chain(E3_SHIFT.iter().map(|&(i, c)| (-c, i)))
            .collect();
        combine(&mut e3[..m], None, terms3.as_slice(), &self.k, n);
        let (mut err5, mut err3) = (0.0, 0.0);
        for j in 0..m {
            let scale = atol + x[j].abs().max(x_new[j].abs()) * rtol;
            err5 += (e5[j] / scale).powi(2);
            err3 += (e3[j] / scale).powi(2);
        }
        (self.tmp, self.err3) = (e5, e3);
        if err5 == 0.0 && err3 == 0.0 {
            return Ok(0.0);
        }
        let denominator = err5 + 0.01 * err3;
        Ok(h.abs() * err5 / (denominator * self.m as f64).sqrt())
    }

    fn prepare_dense<S: OdeSystem>(
        &mut self,
        system: &mut S,
        t: f64,
        h: f64,
        x: &[f64],
        x_new: &[f64],
        f0: &[f64],
        f_new: &[f64],
        evaluations: &mut u64,
    ) -> Result<(), SolveError> {
        use dop853_tableau::D;
        // K[12] holds f_new already; the three extra stages use it.
        for s in 13..16 {
            self.stage(system, s, t, h, x)?;
        }
        *evaluations += 3;
        let (n, m) = (self.n, self.m);
        let mut f = std::mem::take(&mut self.f);
        let (head, tail) = f.split_at_mut(3 * n);
        for j in 0..m {
            let dy = x_new[j] - x[j];
            head[j] = dy;
            head[n + j] = h * f0[j] - dy;
            head[2 * n + j] = 2.0 * dy - h * (f_new[j] + f0[j]);
        }
        for (r, coefficients) in D.iter().enumerate() {
            let acc = &mut tail[r * n..r * n + m];
            let terms: Terms = coefficients.iter().map(|&(i, d)| (d, i)).collect();
            combine(acc, None, terms.as_slice(), &self.k, n);
            for a in acc.iter_mut() {
                *a *= h;
            }
        }
        self.f = f;
        Ok(())
    }

    fn interpolate(&self, theta: f64, x: &[f64], out: &mut [f64]) {
        let n = self.n;
        let s = 1.0 - theta;
        let f = |i| row(&self.f, n, i);
        let (f0, f1, f2, f3, f4, f5, f6) = (f(0), f(1), f(2), f(3), f(4), f(5), f(6));
        let m = self.m;
        for j in 0..m {
            // Horner form of Hairer's contd8: alternating factors θ and 1 − θ.
            let mut y = 0.0;
            y += f6[j];
            y *= theta;
            y += f5[j];
            y *= s;
            y += f4[j];
            y *= theta;
            y += f3[j];
            y *= s;
            y += f2[j];
            y *= theta;
            y += f1[j];
            y *= s;
            y += f0[j];
            y *= theta;
            out[j] = x[j] + y;
        }
        out[m..n].copy_from_slice(&x[m..n]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Harmonic oscillator ẍ = −x: exact solution cos t.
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
            Control {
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
        assert!(run(Method::Rk4, 0.0) < 1e-10, "{}", run(Method::Rk4, 0.0));
    }

    /// The error at t = 8 of the oscillator integrated with fixed steps `h` of scheme `M`
    /// (every step taken, whatever its error estimate).
    fn fixed_step_error<M: Scheme>(h: f64) -> f64 {
        let mut system = Oscillator;
        let mut scheme = M::new(2, 2);
        let (mut x, mut x_new, mut f0, mut f_new) =
            (vec![1.0, 0.0], vec![0.0; 2], vec![0.0; 2], vec![0.0; 2]);
        system.rhs(0.0, &x, &mut f0).unwrap();
        let steps = (8.0 / h).round() as usize;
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
        let t = steps as f64 * h;
        (x[0] - t.cos()).hypot(x[1] + t.sin())
    }

    /// The observed order of accuracy, from halving the step: log₂(e(h) / e(h/2)).
    fn observed_order<M: Scheme>(h: f64) -> f64 {
        (fixed_step_error::<M>(h) / fixed_step_error::<M>(h / 2.0)).log2()
    }

    #[test]
    fn each_scheme_converges_at_its_order() {
        let dop853 = observed_order::<Dop853>(0.4);
        assert!(
            (dop853 - 8.0).abs() < 0.3,
            "DOP853: observed order {dop853}"
        );
        let dopri5 = observed_order::<Dopri5>(0.1);
        assert!(
            (dopri5 - 5.0).abs() < 0.2,
            "DP5(4): observed order {dopri5}"
        );
    }

    #[test]
    fn dense_output_is_as_accurate_as_the_steps() {
        // Tightening the tolerance 100× must shrink the worst sample error (interpolated between
        // steps) in proportion: the dense output is not the accuracy floor.
        let coarse = run(Method::Dop853, 1e-6);
        let fine = run(Method::Dop853, 1e-8);
        assert!(fine < coarse / 30.0, "coarse {coarse}, fine {fine}");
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
            Control {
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
            Control {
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
}
