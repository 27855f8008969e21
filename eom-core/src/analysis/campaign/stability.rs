//! A campaign's stability metrics (`"output": {"stability": {"time": t, "loop": "pitch"}}`):
//! each run's scenario, its draws put in, frozen at `t` and its loop broken at the gimbal
//! command (`crate::analysis::stability`), gives the run's smallest gain and phase margins and
//! its closed loop's largest real part, as metrics beside the simulation's.
//!
//! A margin is the smallest in absolute value over the loop's crossings (the slices' own
//! definition, [`crate::analysis::stability::SliceSummary`]); a run whose loop has no phase
//! crossing has no gain margin metric (the statistics are over the runs that measured it), and
//! likewise for the phase margin.

use crate::analysis::stability::{
    self, Channel, FrequencyGrid, StabilityError, check_grid, check_time,
};
use crate::document::problems::Problems;
use crate::model::system::System;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The stability metrics asked of every run.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StabilityMetrics {
    /// The time each run's scenario is frozen at (s, from 0 to its end).
    pub time: f64,
    /// The gimbal command the loop is broken at (default `pitch`).
    #[serde(default, rename = "loop", skip_serializing_if = "Option::is_none")]
    pub channel: Option<Channel>,
    /// The frequency grid the crossings are found on (default 0.01 to 100 rad/s, 600 points).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequencies: Option<FrequencyGrid>,
}

/// The metrics' names, after the arm's prefix: the smallest gain margin (dB), the smallest
/// phase margin (°), the closed loop's largest real part (1/s).
pub const METRICS: [&str; 3] = [
    "stability/gain_margin_db",
    "stability/phase_margin_deg",
    "stability/max_real_part",
];

impl StabilityMetrics {
    /// The checks at `/output/stability` against the scenario's system (when it is valid).
    pub(crate) fn check(&self, system: Option<&System>, p: &mut Problems) {
        let at = "/output/stability";
        check_time(
            p,
            &format!("{at}/time"),
            self.time,
            system.map_or(f64::INFINITY, |s| s.duration),
        );
        if let Some(g) = &self.frequencies {
            check_grid(p, &format!("{at}/frequencies"), g);
        }
        if let Some(system) = system {
            match system.control.as_ref().and_then(|c| c.gimbal) {
                None => p.push(
                    at,
                    "needs the scenario's `control.gimbal`: the loop is the gimbal's",
                ),
                Some(g) if g.kp == 0.0 && g.kd == 0.0 => p.push(
                    at,
                    "needs a loop to break: the scenario's gimbal has kp = kd = 0",
                ),
                Some(_) => {}
            }
        }
    }

    /// The frequencies of the grid.
    pub fn frequencies(&self) -> Vec<f64> {
        self.frequencies.unwrap_or_default().frequencies()
    }

    /// Measures one run's `system` into `metrics`, each name after `prefix`.
    pub(crate) fn measure(
        &self,
        system: &System,
        frequencies: &[f64],
        prefix: &str,
        metrics: &mut BTreeMap<String, f64>,
    ) -> Result<(), StabilityError> {
        let channel = self.channel.unwrap_or_default();
        let s = stability::summary_at(system, self.time, channel, frequencies)?;
        let values = [s.gain_margin_db, s.phase_margin_deg, Some(s.max_real_part)];
        for (name, value) in METRICS.iter().zip(values) {
            if let Some(v) = value.filter(|v| v.is_finite()) {
                metrics.insert(format!("{prefix}{name}"), v);
            }
        }
        Ok(())
    }
}
