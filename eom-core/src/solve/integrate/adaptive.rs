//! The adaptive loop shared by the embedded pairs: step-size control, breakpoints, samples
//! from the continuous extension, the starting step.

use super::{Job, OdeSystem, Settings, SolveError, Stats, all_finite, check_budget};

/// An embedded Runge–Kutta pair with a continuous extension.
pub(crate) trait Scheme {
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

/// Integrates `system` from `x0` over the job's span with the pair `M`: steps under the
/// step-size control, each segment between breakpoints (and the system's kinks) ended by a step
/// that lands on it, and every sample observed from the continuous extension.
pub(crate) fn adaptive<S: OdeSystem, M: Scheme>(
    system: &mut S,
    x0: &[f64],
    job: &Job<'_>,
    observe: &mut dyn FnMut(usize, f64, &[f64]),
) -> Result<Stats, SolveError> {
    let (t0, t_end) = job.span;
    let mut run = Run::<S, M>::start(system, x0, job, observe)?;
    let mut segment_ends: Vec<f64> = job
        .breakpoints
        .iter()
        .copied()
        .filter(|&b| b > t0 && b < t_end)
        .collect();
    segment_ends.push(t_end);
    // A kink of the right-hand side inside a segment (an actuator's rate limit letting go) ends
    // a step as a breakpoint does; the right-hand side is continuous there, so its last
    // evaluation carries over.
    let mut kink = run.system.next_kink(t0);
    for &end in &segment_ends {
        loop {
            let stop = match kink {
                Some(k) if k > run.t && k < end - 1e-13 * end.abs().max(1.0) => k,
                _ => end,
            };
            while stop - run.t > 1e-13 * stop.abs().max(1.0) {
                run.step_towards(stop)?;
            }
            run.t = stop;
            if stop == end {
                break;
            }
            kink = run.system.next_kink(run.t);
        }
        run.t = end;
        if run.system.sample(run.t, &run.x) {
            run.system.rhs(run.t, &run.x, &mut run.f0)?;
            run.stats.evaluations += 1;
        }
        kink = run.system.next_kink(run.t);
    }
    Ok(run.finish())
}

/// Step-size control: a step grows by at most this factor…
const MAX_FACTOR: f64 = 10.0;
/// …shrinks by at most this one on a rejection…
const MIN_FACTOR: f64 = 0.2;
/// …and aims at this fraction of the step the error estimate allows.
const SAFETY: f64 = 0.9;

/// One adaptive run between steps: the state, its derivative, the step to try next, and the
/// samples still to observe.
struct Run<'a, 'j, S, M> {
    system: &'a mut S,
    job: &'a Job<'j>,
    observe: &'a mut dyn FnMut(usize, f64, &[f64]),
    scheme: M,
    stats: Stats,
    /// `(t, x)` and `f0 = f(t, x)`.
    t: f64,
    x: Vec<f64>,
    f0: Vec<f64>,
    /// A trial step's end and its derivative.
    x_new: Vec<f64>,
    f_new: Vec<f64>,
    /// An interpolated sample.
    dense: Vec<f64>,
    /// The step to try next.
    h: f64,
    /// The next sample's index.
    next: usize,
    /// The step-size exponent, `−1/(q+1)`.
    exponent: f64,
}

impl<'a, 'j, S: OdeSystem, M: Scheme> Run<'a, 'j, S, M> {
    /// The run at the span's start: the first sample observed, the starting step chosen.
    fn start(
        system: &'a mut S,
        x0: &[f64],
        job: &'a Job<'j>,
        observe: &'a mut dyn FnMut(usize, f64, &[f64]),
    ) -> Result<Self, SolveError> {
        let (t0, t_end) = job.span;
        let n = system.dim();
        let scheme = M::new(n, system.dynamic_dim());
        let mut stats = Stats::default();
        let x = x0.to_vec();
        let mut f0 = vec![0.0; n];
        system.sample(t0, &x);
        system.rhs(t0, &x, &mut f0)?;
        stats.evaluations += 1;
        observe(0, t0, &x);
        let h = initial_step(
            system,
            t0,
            &x,
            &f0,
            M::ESTIMATOR_ORDER + 1.0,
            job.settings,
            t_end - t0,
            &mut stats,
        )?;
        Ok(Run {
            system,
            job,
            observe,
            scheme,
            stats,
            t: t0,
            x,
            f0,
            x_new: vec![0.0; n],
            f_new: vec![0.0; n],
            dense: vec![0.0; n],
            h,
            next: 1,
            exponent: -1.0 / (M::ESTIMATOR_ORDER + 1.0),
        })
    }

    /// One accepted step towards `stop`, landing on it if the step reaches it, after as many
    /// rejected trials as the error estimate asks.
    fn step_towards(&mut self, stop: f64) -> Result<(), SolveError> {
        let settings = self.job.settings;
        let mut rejected = false;
        loop {
            check_budget(&self.job.budget, &self.stats, self.t)?;
            let landing = self.t + self.h >= stop - 1e-13 * stop.abs().max(1.0);
            let step = if landing { stop - self.t } else { self.h };
            let error = self.scheme.step(
                self.system,
                self.t,
                step,
                &self.x,
                &self.f0,
                &mut self.x_new,
                &mut self.f_new,
                settings.rtol,
                settings.atol,
                &mut self.stats.evaluations,
            );
            let error = match error {
                Ok(e) if e.is_finite() => e,
                // A trial step that left the valid region (non-finite, rod past horizontal):
                // shrink and retry, as a rejected step.
                _ if step > 1e-10 * stop.abs().max(1.0) => {
                    self.stats.rejected += 1;
                    self.h = step * 0.25;
                    rejected = true;
                    continue;
                }
                Ok(_) => return Err(SolveError::NonFinite(self.t)),
                Err(e) => return Err(e),
            };
            if error <= 1.0 {
                return self.accept(stop, step, landing, error, rejected);
            }
            self.stats.rejected += 1;
            rejected = true;
            self.h = step * (SAFETY * error.powf(self.exponent)).max(MIN_FACTOR);
            if self.h < 1e-13 * self.t.abs().max(1.0) {
                return Err(SolveError::StepSizeUnderflow(self.t));
            }
        }
    }

    /// Takes the trial step of size `step` (its error norm `error` ≤ 1): the samples it covers
    /// observed, the state advanced, the next step chosen (never larger after a rejection).
    fn accept(
        &mut self,
        stop: f64,
        step: f64,
        landing: bool,
        error: f64,
        rejected: bool,
    ) -> Result<(), SolveError> {
        let t_new = if landing { stop } else { self.t + step };
        let mut factor = if error == 0.0 {
            MAX_FACTOR
        } else {
            (SAFETY * error.powf(self.exponent)).min(MAX_FACTOR)
        };
        if rejected {
            factor = factor.min(1.0);
        }
        self.observe_samples(t_new, step)?;
        std::mem::swap(&mut self.x, &mut self.x_new);
        self.system.project(&mut self.x);
        std::mem::swap(&mut self.f0, &mut self.f_new);
        if self.system.recentre(&mut self.x) {
            self.system.rhs(t_new, &self.x, &mut self.f0)?;
            self.stats.evaluations += 1;
        }
        if !all_finite(&self.x) {
            return Err(SolveError::NonFinite(t_new));
        }
        self.stats.steps += 1;
        self.t = t_new;
        if !landing || factor < 1.0 {
            self.h = step * factor;
        }
        Ok(())
    }

    /// The samples in `(t, t_new]` of the step just accepted: interpolated inside it (the
    /// continuous extension prepared once, on the first), `x_new` at its end.
    fn observe_samples(&mut self, t_new: f64, step: f64) -> Result<(), SolveError> {
        let (samples, sample_time) = (self.job.samples, self.job.sample_time);
        let mut prepared = false;
        while self.next < samples && sample_time(self.next) <= t_new + 1e-12 {
            let ts = sample_time(self.next);
            if (ts - t_new).abs() <= 1e-12 {
                (self.observe)(self.next, ts, &self.x_new);
            } else {
                if !prepared {
                    self.scheme.prepare_dense(
                        self.system,
                        self.t,
                        step,
                        &self.x,
                        &self.x_new,
                        &self.f0,
                        &self.f_new,
                        &mut self.stats.evaluations,
                    )?;
                    prepared = true;
                }
                self.scheme
                    .interpolate((ts - self.t) / step, &self.x, &mut self.dense);
                self.system.project(&mut self.dense);
                (self.observe)(self.next, ts, &self.dense);
            }
            self.next += 1;
        }
        Ok(())
    }

    /// The run's statistics, once every sample left (only through rounding of the final time)
    /// is observed at the final state.
    fn finish(mut self) -> Stats {
        while self.next < self.job.samples {
            let ts = (self.job.sample_time)(self.next);
            (self.observe)(self.next, ts, &self.x);
            self.next += 1;
        }
        self.stats
    }
}

/// The root mean square of `factor · e_j / (atol + rtol · max(|x_j|, |x_new_j|))` over the
/// entries of `e`: a pair's error norm, ≤ 1 accepts.
pub(crate) fn error_norm(
    e: &[f64],
    factor: f64,
    (x, x_new): (&[f64], &[f64]),
    rtol: f64,
    atol: f64,
) -> f64 {
    let mut sum = 0.0;
    for (j, ej) in e.iter().enumerate() {
        let scale = atol + x[j].abs().max(x_new[j].abs()) * rtol;
        sum += (factor * ej / scale).powi(2);
    }
    (sum / e.len() as f64).sqrt()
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
