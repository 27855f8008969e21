//! Per-run time histories (`output.histories`): each run's signals ([`signals`](super::signals))
//! every `interval` seconds, for a table of every run's trajectory rather than a band over
//! them. They are not part of the answer: a campaign of 10 000 runs × 2000 instants × dozens of
//! signals is more than memory holds, so the CLI writes them to a Parquet file a row group at a
//! time, as runs finish, and drops them ([`super::RunAnswer::histories`]).
//!
//! Each instant is on a sample of the scenario: `interval` at least the scenario's
//! `output_interval`, the `k`-th instant the sample nearest to `k · interval`, and the table's
//! `time` that sample's time.

use super::signals::Signal;
use crate::document::problems::Problems;
use crate::model::system::System;
use serde::{Deserialize, Serialize};

/// The `output.histories` section.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HistoriesOutput {
    /// The signals to keep of every run (`rate`, `displacement/0`, `gimbal/1`, …), per analogy
    /// with `analogies`.
    #[cfg_attr(feature = "openapi", schema(min_items = 1, max_items = 64))]
    pub signals: Vec<String>,
    /// Seconds between instants (at least the scenario's `output_interval`).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub interval: f64,
}

/// Most signals a history keeps.
pub const MAX_HISTORY_SIGNALS: usize = 64;

impl HistoriesOutput {
    /// Every signal known and available in the system, and the interval.
    pub(crate) fn check(&self, system: Option<&System>, p: &mut Problems) {
        if self.signals.is_empty() || self.signals.len() > MAX_HISTORY_SIGNALS {
            p.push(
                "/output/histories/signals",
                format!("needs 1 to {MAX_HISTORY_SIGNALS} signals"),
            );
        }
        for (i, name) in self.signals.iter().enumerate() {
            let at = format!("/output/histories/signals/{i}");
            match Signal::parse(name) {
                Err(e) => p.push(&at, e),
                Ok(signal) => {
                    if let Some(m) = system.and_then(|s| signal.missing_in(s)) {
                        p.push(&at, m);
                    }
                }
            }
            if self.signals[..i].contains(name) {
                p.push(at, format!("`{name}` is named twice"));
            }
        }
        if let Some(s) = system
            && !(self.interval.is_finite()
                && self.interval >= s.output_interval * (1.0 - 1e-9)
                && self.interval <= s.duration)
        {
            p.push(
                "/output/histories/interval",
                format!(
                    "must be a time between the scenario's output_interval ({} s) and its duration ({} s), found {}",
                    s.output_interval, s.duration, self.interval
                ),
            );
        }
    }

    /// The instants of every run's history in `system`, each on a sample (s).
    pub fn times(&self, system: &System) -> Vec<f64> {
        let last = system.sample_count() - 1;
        let per = self.interval / system.output_interval;
        let count = (last as f64 / per + 1e-9).floor() as usize + 1;
        (0..count)
            .map(|k| ((k as f64 * per).round() as usize).min(last))
            .map(|i| (i as f64 * system.output_interval * 1e12).round() / 1e12)
            .collect()
    }

    /// The signals, parsed (each checked by [`HistoriesOutput::check`]).
    pub(crate) fn parsed(&self) -> Vec<(String, Signal)> {
        (self.signals.iter())
            .filter_map(|n| Some((n.clone(), Signal::parse(n).ok()?)))
            .collect()
    }
}
