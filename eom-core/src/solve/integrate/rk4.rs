//! Classical fourth-order Runge–Kutta at a fixed step, split so that every sample and every
//! breakpoint is a step boundary.

use super::{Job, OdeSystem, SolveError, Stats, all_finite, check_budget};

pub(crate) fn rk4<S: OdeSystem>(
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
                check_budget(&budget, &stats, t)?;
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
