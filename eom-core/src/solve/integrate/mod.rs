//! Integrators: DOP853, Dormand–Prince 5(4) and Verner's efficient 6(5) pair with step-size
//! control and dense output, and fixed-step classical RK4.
//!
//! Samples land exactly on the requested times: the adaptive methods interpolate inside each
//! accepted step with their continuous extensions (order 7 for DOP853, Shampine's order-4 one
//! for DP5, Verner's order-5 one), RK4 splits its steps so that every sample is a step boundary. Profile knots are
//! breakpoints: no step ever crosses one, because the right-hand side has a kink there. The
//! system may project its state after each accepted step (the quaternion is renormalised). A step
//! budget and a cancellation flag are checked in the loop: exceeding the one or raising the other
//! ends the run with an error instead of a hang.
//!
//! Coefficients: Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.5 and the `dop853.f` code; the
//! DP5 dense output is Shampine (1986), as in SciPy's `RK45`; Verner's pair and its interpolant
//! are his published "most efficient" 6(5) tableau (`vern6.rs`). Every tableau is held to Butcher's
//! order conditions by the tests.

mod adaptive;
mod dop853;
mod dopri5;
mod rk4;
mod rows;
#[cfg(test)]
mod tests;
mod vern6;

pub use crate::document::integrator::{Method, Settings};
use adaptive::adaptive;
use dop853::Dop853;
use dopri5::Dopri5;
use rk4::rk4;
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};
use vern6::Vern6;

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
    /// The state stayed finite, but a number recorded from it did not (an energy or momentum
    /// that overflows): the signal and the time.
    #[error(
        "the result's {signal} is not finite at t = {t} s: some input is out of any lander's range"
    )]
    NonFiniteOutput {
        /// The signal, as the result names it (`angular_momentum`, `slosh 0 force`, …).
        signal: String,
        /// When (s).
        t: f64,
    },
    /// A host asked for a step longer than any run may be: refused before it starts.
    #[error(
        "a step of {step} s is longer than any run may be ({most} s): refused before it starts"
    )]
    StepTooLong {
        /// The step asked for (s).
        step: f64,
        /// The longest run (s).
        most: f64,
    },
    /// A host asked for a step that is not a finite time > 0 (s).
    #[error("a step must be a finite time > 0 s, found {0}")]
    InvalidStep(f64),
    /// The model's right-hand side could not be evaluated at `t`.
    #[error("{error} at t = {t} s")]
    Dynamics {
        /// When (s).
        t: f64,
        /// What the model could not do.
        error: crate::model::dynamics::DynamicsError,
    },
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
    /// The first instant after `t` at which the right-hand side, smooth so far, changes form
    /// while staying continuous (a sampled actuator's rate limit letting go): the adaptive
    /// methods end a step there, as at a breakpoint, rather than step across a kink their error
    /// control would reject a step at a time. Asked at `t = 0`, after every stop and after
    /// every kink.
    fn next_kink(&self, _t: f64) -> Option<f64> {
        None
    }
}

/// What a run may spend: the step budget and an optional cancellation flag.
#[derive(Clone, Copy, Debug)]
pub struct Budget<'a> {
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
    budget: Budget<'_>,
    mut observe: impl FnMut(usize, f64, &[f64]),
) -> Result<Stats, SolveError> {
    let Sampling {
        interval,
        samples,
        breakpoints,
    } = *grid;
    let sample_time = |k: usize| k as f64 * interval;
    let job = Job {
        span: (0.0, sample_time(samples - 1)),
        sample_time: &sample_time,
        samples,
        breakpoints,
        settings,
        budget,
    };
    run(system, x0, &job, &mut observe)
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
    budget: Budget<'_>,
) -> Result<Stats, SolveError> {
    let sample_time = |k: usize| if k == 0 { t0 } else { t1 };
    let start = x.to_vec();
    let job = Job {
        span: (t0, t1),
        sample_time: &sample_time,
        samples: 2,
        breakpoints,
        settings,
        budget,
    };
    let stats = run(system, &start, &job, &mut |k, _, state| {
        if k == 1 {
            x.copy_from_slice(state);
        }
    })?;
    Ok(stats)
}

/// What one integration covers: its span, its sample instants, the breakpoints it may not step
/// across, its settings and loop controls.
#[derive(Clone, Copy)]
pub(crate) struct Job<'a> {
    /// From and to (s).
    pub span: (f64, f64),
    /// Sample `k`'s time.
    pub sample_time: &'a dyn Fn(usize) -> f64,
    /// Number of samples, the first at the span's start.
    pub samples: usize,
    /// Times no step may cross.
    pub breakpoints: &'a [f64],
    /// Method and tolerances.
    pub settings: &'a Settings,
    /// Step budget and cancellation.
    pub budget: Budget<'a>,
}

/// The shape every integrator has: from `x0` over `job`, calling `observe` at every sample.
type Integrator<S> =
    fn(&mut S, &[f64], &Job<'_>, &mut dyn FnMut(usize, f64, &[f64])) -> Result<Stats, SolveError>;

fn run<S: OdeSystem>(
    system: &mut S,
    x0: &[f64],
    job: &Job<'_>,
    observe: &mut dyn FnMut(usize, f64, &[f64]),
) -> Result<Stats, SolveError> {
    let integrate: Integrator<S> = match job.settings.method {
        Method::Rk4 => rk4::<S>,
        Method::Dopri5 => adaptive::<S, Dopri5>,
        Method::Vern6 => adaptive::<S, Vern6>,
        Method::Dop853 => adaptive::<S, Dop853>,
    };
    integrate(system, x0, job, observe)
}

pub(crate) fn check_budget(budget: &Budget<'_>, stats: &Stats, t: f64) -> Result<(), SolveError> {
    if stats.steps + stats.rejected >= budget.max_steps {
        return Err(SolveError::StepBudget(budget.max_steps, t));
    }
    if let Some(flag) = budget.cancel
        && flag.load(Ordering::Relaxed)
    {
        return Err(SolveError::Cancelled(t));
    }
    Ok(())
}

pub(crate) fn all_finite(x: &[f64]) -> bool {
    x.iter().all(|v| v.is_finite())
}
