//! What a campaign measures of each run: its scalar metrics (the summary's peaks, with control
//! the peak attitude error and gimbal angle, and each mode's settled amplitude over the run's
//! final window), and the time-history signals whose bands an envelope draws.
//!
//! Signals, each a number per sample of a result:
//!
//! | signal | value | unit |
//! |---|---|---|
//! | `rate` | `‖ω‖` | rad/s |
//! | `rates/i` | `ω_i` (p, q, r) | rad/s |
//! | `displacement/j` | `‖(y, z)‖` of mode `j` | m |
//! | `displacement/j/y`, `displacement/j/z` | one component | m |
//! | `attitude_error` | `‖θ‖` | rad |
//! | `attitude_error/i` | `θ_i` (roll, pitch, yaw) | rad |
//! | `gimbal` | `‖(δ_p, δ_y)‖` | rad |
//! | `gimbal/0`, `gimbal/1` | `δ_p`, `δ_y` | rad |

use crate::solve::simulate::SimulationResult;
use std::collections::BTreeMap;

/// A time-history signal of a result.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signal {
    /// `‖ω‖`.
    Rate,
    /// One body rate.
    RateComponent(usize),
    /// `‖(y, z)‖` of a mode.
    Displacement(usize),
    /// One component (`0`: y, `1`: z) of a mode's displacement.
    DisplacementComponent(usize, usize),
    /// `‖θ‖`.
    AttitudeError,
    /// One component of `θ`.
    AttitudeErrorComponent(usize),
    /// `‖δ‖`.
    Gimbal,
    /// One gimbal angle.
    GimbalComponent(usize),
}

/// What a signal needs of the run's system.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Needs {
    /// Nothing.
    Nothing,
    /// At least `n` slosh modes.
    Modes(usize),
    /// A `control` section.
    Control,
    /// A gimbal law.
    Gimbal,
}

impl Signal {
    /// Reads a signal's name, or says what names there are.
    pub fn parse(name: &str) -> Result<Signal, String> {
        let parts: Vec<&str> = name.split('/').collect();
        let index = |s: &str, below: usize| s.parse::<usize>().ok().filter(|&i| i < below);
        let signal = match parts[..] {
            ["rate"] => Some(Signal::Rate),
            ["rates", i] => index(i, 3).map(Signal::RateComponent),
            ["displacement", j] => j.parse().ok().map(Signal::Displacement),
            ["displacement", j, c] => j
                .parse()
                .ok()
                .zip(match c {
                    "y" => Some(0),
                    "z" => Some(1),
                    _ => None,
                })
                .map(|(j, c)| Signal::DisplacementComponent(j, c)),
            ["attitude_error"] => Some(Signal::AttitudeError),
            ["attitude_error", i] => index(i, 3).map(Signal::AttitudeErrorComponent),
            ["gimbal"] => Some(Signal::Gimbal),
            ["gimbal", i] => index(i, 2).map(Signal::GimbalComponent),
            _ => None,
        };
        signal.ok_or_else(|| {
            format!("`{name}` is not a signal: rate, rates/i, displacement/j, displacement/j/y, displacement/j/z, attitude_error, attitude_error/i, gimbal, gimbal/i")
        })
    }

    /// What the signal needs of the system.
    pub fn needs(self) -> Needs {
        match self {
            Signal::Rate | Signal::RateComponent(_) => Needs::Nothing,
            Signal::Displacement(j) | Signal::DisplacementComponent(j, _) => Needs::Modes(j + 1),
            Signal::AttitudeError | Signal::AttitudeErrorComponent(_) => Needs::Control,
            Signal::Gimbal | Signal::GimbalComponent(_) => Needs::Gimbal,
        }
    }

    /// Why the system cannot give the signal (what it lacks), or `None` when it can.
    pub fn missing_in(self, system: &crate::model::system::System) -> Option<String> {
        match self.needs() {
            Needs::Nothing => None,
            Needs::Modes(n) if system.modes.len() < n => Some(format!(
                "needs mode {} and the scenario has {} modes",
                n - 1,
                system.modes.len()
            )),
            Needs::Control if system.control.is_none() => {
                Some("needs the scenario's `control`".into())
            }
            Needs::Gimbal if system.control.as_ref().is_none_or(|c| c.gimbal.is_none()) => {
                Some("needs the scenario's `control.gimbal`".into())
            }
            _ => None,
        }
    }

    /// Its unit.
    pub fn unit(self) -> &'static str {
        match self {
            Signal::Rate | Signal::RateComponent(_) => "rad/s",
            Signal::Displacement(_) | Signal::DisplacementComponent(..) => "m",
            _ => "rad",
        }
    }

    /// Its value at sample `k` of a result (which has what [`Signal::needs`] asks).
    pub fn at(self, r: &SimulationResult, k: usize) -> f64 {
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        match self {
            Signal::Rate => norm(&r.rates[k]),
            Signal::RateComponent(i) => r.rates[k][i],
            Signal::Displacement(j) => norm(&r.slosh[j].displacement[k]),
            Signal::DisplacementComponent(j, c) => r.slosh[j].displacement[k][c],
            Signal::AttitudeError => norm(&r.attitude_error[k]),
            Signal::AttitudeErrorComponent(i) => r.attitude_error[k][i],
            Signal::Gimbal => norm(&r.gimbal[k]),
            Signal::GimbalComponent(i) => r.gimbal[k][i],
        }
    }

    /// The signal on the grid `t`: at each instant, the result's sample nearest to it.
    pub fn on_grid(self, r: &SimulationResult, t: &[f64]) -> Vec<f64> {
        let last = r.t.len() - 1;
        let dt = if last > 0 {
            r.t[last] / last as f64
        } else {
            1.0
        };
        t.iter()
            .map(|&tg| self.at(r, ((tg / dt).round() as usize).min(last)))
            .collect()
    }
}

/// The scalar metrics of a result, per-mode ones as `name/j`, each key prefixed by `prefix`:
/// the summary's peaks, with control the peak attitude error and gimbal angle, and per mode its
/// *settled amplitude*, the largest lateral displacement `‖(y, z)‖` from `settle_from` (s) to
/// the end: the size of the limit cycle a mode has settled on (0 for a mode that decays).
pub fn metrics(
    result: &SimulationResult,
    prefix: &str,
    settle_from: f64,
    out: &mut BTreeMap<String, f64>,
) {
    if let Some(summary) = &result.summary {
        out.insert(format!("{prefix}peak_rate"), summary.peak_rate);
        for (j, p) in summary.peak_displacement.iter().enumerate() {
            out.insert(format!("{prefix}peak_displacement/{j}"), *p);
        }
    }
    let first = result.t.partition_point(|&t| t < settle_from - 1e-9);
    for (j, track) in result.slosh.iter().enumerate() {
        let settled = track.displacement[first.min(track.displacement.len())..]
            .iter()
            .map(|d| d[0].hypot(d[1]))
            .fold(0.0, f64::max);
        out.insert(format!("{prefix}settled_amplitude/{j}"), settled);
    }
    let peak = |xs: &mut dyn Iterator<Item = f64>| xs.fold(0.0, f64::max);
    if !result.attitude_error.is_empty() {
        let norms = &mut (0..result.t.len()).map(|k| Signal::AttitudeError.at(result, k));
        out.insert(format!("{prefix}peak_attitude_error"), peak(norms));
    }
    if !result.gimbal.is_empty() {
        let angles = &mut (0..result.t.len()).map(|k| Signal::Gimbal.at(result, k));
        out.insert(format!("{prefix}peak_gimbal"), peak(angles));
    }
}

/// The unit of a metric (its name without an analogy prefix or mode index), for figures.
pub fn metric_unit(name: &str) -> &'static str {
    let base = name
        .rsplit('/')
        .find(|p| p.parse::<usize>().is_err())
        .unwrap_or(name);
    match base {
        "peak_rate" => "rad/s",
        "peak_displacement" | "settled_amplitude" => "m",
        "peak_attitude_error" | "peak_gimbal" => "rad",
        _ => "",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metric_units_read_through_prefixes_and_indices() {
        assert_eq!(metric_unit("peak_rate"), "rad/s");
        assert_eq!(metric_unit("msd/peak_displacement/3"), "m");
        assert_eq!(
            metric_unit("pendulum-hinge-aligned/settled_amplitude/0"),
            "m"
        );
        assert_eq!(metric_unit("peak_gimbal"), "rad");
        assert_eq!(metric_unit("something"), "");
    }

    #[test]
    fn signal_names_read_back_and_bad_ones_are_refused() {
        assert_eq!(Signal::parse("rate"), Ok(Signal::Rate));
        assert_eq!(Signal::parse("rates/2"), Ok(Signal::RateComponent(2)));
        assert_eq!(
            Signal::parse("displacement/1/z"),
            Ok(Signal::DisplacementComponent(1, 1))
        );
        assert_eq!(Signal::parse("gimbal/1"), Ok(Signal::GimbalComponent(1)));
        for bad in [
            "rates/3",
            "gimbal/2",
            "displacement/x",
            "speed",
            "displacement/0/x",
            "",
        ] {
            assert!(Signal::parse(bad).is_err(), "{bad}");
        }
    }
}
