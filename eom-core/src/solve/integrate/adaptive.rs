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

pub(crate) fn adaptive<S: OdeSystem, M: Scheme>(
    system: &mut S,
    x0: &[f64],
    job: &Job<'_>,
    observe: &mut dyn FnMut(usize, f64, &[f64]),
) -> Result<Stats, SolveError> {
    let Job {
        span: (t0, t_end),
        sample_time,
        samples,
        breakpoints,
        settings,
        budget,
    } = *job;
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
    // A kink of the right-hand side inside a segment (an actuator's rate limit letting go) ends
    // a step as a breakpoint does; the right-hand side is continuous there, so its last
    // evaluation carries over.
    let mut kink = system.next_kink(t0);
    for &end in &segment_ends {
        loop {
            let stop = match kink {
                Some(k) if k > t && k < end - 1e-13 * end.abs().max(1.0) => k,
                _ => end,
            };
            while stop - t > 1e-13 * stop.abs().max(1.0) {
                let mut rejected = false;
                loop {
                    check_budget(&budget, &stats, t)?;
                    let landing = t + h >= stop - 1e-13 * stop.abs().max(1.0);
                    let step = if landing { stop - t } else { h };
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
                        _ if step > 1e-10 * stop.abs().max(1.0) => {
                            stats.rejected += 1;
                            h = step * 0.25;
                            rejected = true;
                            continue;
                        }
                        Ok(_) => return Err(SolveError::NonFinite(t)),
                        Err(e) => return Err(e),
                    };
                    if error <= 1.0 {
                        let t_new = if landing { stop } else { t + step };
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
            t = stop;
            if stop == end {
                break;
            }
            kink = system.next_kink(t);
        }
        t = end;
        if system.sample(t, &x) {
            system.rhs(t, &x, &mut f0)?;
            stats.evaluations += 1;
        }
        kink = system.next_kink(t);
    }
    while next < samples {
        // Only reachable through rounding of the final time.
        let ts = sample_time(next);
        observe(next, ts, &x);
        next += 1;
    }
    Ok(stats)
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
