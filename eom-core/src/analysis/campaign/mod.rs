//! Monte Carlo campaigns (docs/campaigns.md): one scenario, dispersions of any of its numbers by JSON
//! pointer, a seed and a number of runs; per run its draws and metrics, over the campaign each
//! metric's statistics.
//!
//! **Reproducible.** Run `i` draws from a ChaCha8 generator seeded with the campaign's `seed` on
//! stream `i`, so its draws depend on `(seed, i)` alone, and the runs are collected in index
//! order: the answer is the same, to the bit, on any number of threads.
//!
//! **Bounded.** The runs go to rayon's pool (every core); each keeps only its draws and scalar
//! metrics, never its samples, so memory grows with runs × metrics.
//!
//! **Statistics.** Per scalar metric over the runs that succeeded: mean, standard deviation
//! (n − 1), min, max and the percentiles p50, p99 and p99.865 (the one-sided 3σ point that GN&C
//! requirements quote), each by linear interpolation between order statistics (Hyndman & Fan's
//! type 7, as numpy's default). A run that fails — invalid after its draws, or an integration
//! that stops — keeps its reason, the answer groups the failed runs by the kind of failure
//! ([`RunFailure::kind`]: the fields named, how the integration stopped) with their indices, and
//! the campaign goes on. Each mode's *settled amplitude* over the run's final window is a metric
//! too: its distribution is that of the limit cycles the slosh settles into.
//!
//! **Envelopes.** `output.envelopes` names time-history signals ([`signals`]); each run keeps
//! each signal on a grid of at most `output.points` instants (default 200) spread over the
//! scenario's samples, and the answer gives per signal the percentile band at each instant
//! (default the 3σ band p0.135–p99.865 and the median) with the first few runs overlaid. Memory
//! is runs × (metrics + signals × points), never × samples; at most [`MAX_ENVELOPE_VALUES`]
//! numbers in all, checked before the campaign starts.
//!
//! **Analogies side by side.** With `analogies` (`msd`, `pendulum-mass-aligned`,
//! `pendulum-hinge-aligned`) every run's dispersed case is simulated once per analogy, its
//! scenario's `model.analogy` set to it (the scenario's tanks or analogy-neutral modes), and each
//! metric and signal is prefixed by the analogy (`msd/peak_rate`, `pendulum-mass-aligned/rate`).

pub mod histories;
pub mod shard;
pub mod signals;
pub mod stability;
pub mod statistics;
pub mod table;

pub use shard::{CampaignPart, MergeError, join, merge, merge_named};
pub use stability::StabilityMetrics;
pub use statistics::{Envelope, Histogram, Statistics};

use crate::document::problems::{FieldError, InvalidDocument, Problems};
use crate::document::scenario::{AnalogyMap, Scenario};
use crate::model::validate::NotBuilt;
use crate::solve::simulate::simulate;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;

/// Most runs in one campaign document.
pub const MAX_RUNS: usize = 1_000_000;
/// Most dispersions in one campaign document.
pub const MAX_DISPERSIONS: usize = 256;
/// What one named number of a run (a metric, a kept input) costs in memory, about: the map's
/// node share, the name and the value (bytes).
pub const BYTES_PER_NAMED_NUMBER: u128 = 96;
/// What one run costs in memory besides its named numbers (bytes).
pub const BYTES_PER_RUN: u128 = 160;
/// Most numbers the envelopes keep over a campaign (runs × analogies × signals × points; 2²⁴,
/// 128 MiB).
pub const MAX_ENVELOPE_VALUES: usize = 1 << 24;
/// Most instants of an envelope's grid.
pub const MAX_POINTS: usize = 2000;
/// Instants of an envelope's grid by default.
pub(crate) const DEFAULT_POINTS: usize = 200;
/// The envelope's percentiles by default (percent): the two-sided 3σ band and the median.
pub(crate) const DEFAULT_PERCENTILES: [f64; 3] = [0.135, 50.0, 99.865];
/// Runs overlaid on each envelope by default.
pub(crate) const DEFAULT_OVERLAY: usize = 5;
/// The final window of `settled_amplitude`, as a fraction of the duration, by default.
pub(crate) const DEFAULT_SETTLE_FRACTION: f64 = 0.2;

/// A campaign document.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignDocument {
    /// Any scenario (docs/model.md), with or without control.
    #[cfg_attr(feature = "openapi", schema(value_type = crate::document::scenario::Scenario))]
    pub scenario: Value,
    /// Number of runs (≥ 1).
    #[cfg_attr(feature = "openapi", schema(minimum = 1, maximum = 1_000_000))]
    #[serde(deserialize_with = "crate::document::parse::whole")]
    pub runs: usize,
    /// The seed: run `i` draws from it on stream `i`.
    #[serde(deserialize_with = "crate::document::parse::whole")]
    pub seed: u64,
    /// What to disperse.
    #[serde(default)]
    pub dispersions: Vec<Dispersion>,
    /// Run every dispersed case once per analogy (the scenario's `model.analogy`), side by side.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    #[cfg_attr(feature = "openapi", schema(max_items = 3))]
    pub analogies: Vec<AnalogyMap>,
    /// What the answer holds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub output: Option<CampaignOutput>,
}

/// One dispersed number of the scenario.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dispersion {
    /// JSON pointer of a number of the scenario (`/slosh/0/damping`).
    pub pointer: String,
    /// Normal draw.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal: Option<Normal>,
    /// Uniform draw.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uniform: Option<Uniform>,
    /// Normal draw truncated to `[low, high]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truncated_normal: Option<TruncatedNormal>,
    /// A random rotation composed on the attitude at `pointer` (`/initial/attitude`, or
    /// `/control/command/attitude`: a quaternion, or a profile whose every knot turns alike).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation: Option<RotationDraw>,
}

/// A random rotation: a rotation vector in body axes whose components are normal, of mean 0
/// and these standard deviations, composed on the nominal attitude `q` as `q ⊗ exp(θ/2)` — so
/// that the dispersed attitude is a unit quaternion whatever the spread (dispersing a
/// quaternion's components one by one leaves the unit sphere).
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotationDraw {
    /// Standard deviations about roll (`x_b`), pitch (`y_b`) and yaw (`z_b`) (rad, ≥ 0).
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub sd: [f64; 3],
}

/// One dispersion's draw for a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Draw {
    /// The number put at the pointer.
    Value(f64),
    /// A rotation vector (rad; roll, pitch, yaw in body axes) composed on the attitude there.
    Rotation([f64; 3]),
}

/// The body axes of a rotation draw, as its inputs are named (`/initial/attitude/pitch`).
pub(crate) const ROTATION_AXES: [&str; 3] = ["roll", "pitch", "yaw"];

/// Whether a scenario value is an attitude a rotation draw can turn: a quaternion, or a
/// profile of them.
fn is_attitude(v: &Value) -> bool {
    let quaternion = |q: &Value| {
        q.as_array()
            .is_some_and(|a| a.len() == 4 && a.iter().all(Value::is_number))
    };
    quaternion(v)
        || v.get("value")
            .and_then(Value::as_array)
            .is_some_and(|qs| !qs.is_empty() && qs.iter().all(quaternion))
}

/// Composes the rotation vector `theta` (body axes) on the attitude(s) at `slot`: `q ⊗ exp(θ/2)`.
fn rotate(slot: &mut Value, theta: [f64; 3]) -> Result<(), String> {
    use nalgebra::{Quaternion, UnitQuaternion, Vector3};
    let turn = UnitQuaternion::from_scaled_axis(Vector3::from(theta));
    let one = |q: &mut Value| -> Result<(), String> {
        let c: Vec<f64> = q
            .as_array()
            .map(|a| a.iter().filter_map(Value::as_f64).collect())
            .unwrap_or_default();
        let [w, x, y, z] = c[..] else {
            return Err("not a quaternion".into());
        };
        let r = UnitQuaternion::new_normalize(Quaternion::new(w, x, y, z)) * turn;
        *q = serde_json::json!([r.w, r.i, r.j, r.k]);
        Ok(())
    };
    match slot.get_mut("value").and_then(Value::as_array_mut) {
        Some(knots) => knots.iter_mut().try_for_each(one),
        None => one(slot),
    }
}

/// A normal distribution.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Normal {
    /// Mean.
    pub mean: f64,
    /// Standard deviation (≥ 0).
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub sd: f64,
}

/// Least probability a truncated normal must hold inside its bounds: a draw tries 100 000 times
/// (at 1e-3 the chance that all miss is e^{−100}).
pub const MIN_TRUNCATED_MASS: f64 = 1e-3;

/// The standard normal's probability in `[a, b]`: Simpson's rule on its density over the part
/// within ±12 (outside it, less than 1e-32), 4000 intervals (error below 1e-13).
fn normal_mass(a: f64, b: f64) -> f64 {
    let (a, b) = (a.max(-12.0), b.min(12.0));
    if a >= b {
        return 0.0;
    }
    let n = 4000;
    let h = (b - a) / n as f64;
    let density = |x: f64| (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt();
    let sum: f64 = (0..=n)
        .map(|i| {
            let w = match i {
                0 => 1.0,
                i if i == n => 1.0,
                i if i % 2 == 1 => 4.0,
                _ => 2.0,
            };
            w * density(a + i as f64 * h)
        })
        .sum();
    sum * h / 3.0
}

/// A uniform distribution on `[low, high)`.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Uniform {
    /// Lower bound.
    pub low: f64,
    /// Upper bound (> low).
    pub high: f64,
}

/// A normal distribution truncated to `[low, high]`.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruncatedNormal {
    /// Mean of the untruncated normal.
    pub mean: f64,
    /// Its standard deviation (> 0).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub sd: f64,
    /// Lower bound.
    pub low: f64,
    /// Upper bound (> low).
    pub high: f64,
}

/// The `output` section.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignOutput {
    /// Include the per-run list (default true).
    #[serde(default = "yes")]
    pub runs: bool,
    /// Time-history signals to give the percentile band of (`rate`, `displacement/0`,
    /// `attitude_error/1`, `gimbal`, …: see [`signals`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub envelopes: Vec<String>,
    /// Instants of the envelopes' grid (2 to 2000; default 200, at most the samples).
    #[cfg_attr(feature = "openapi", schema(minimum = 2, maximum = 2000))]
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::document::parse::whole_opt"
    )]
    pub points: Option<usize>,
    /// The envelopes' percentiles, in percent (default `[0.135, 50, 99.865]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub percentiles: Option<Vec<f64>>,
    /// Runs drawn in full over each band (default 5, at most every run).
    #[cfg_attr(feature = "openapi", schema(maximum = 1_000_000))]
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::document::parse::whole_opt"
    )]
    pub overlay: Option<usize>,
    /// The final window of each run over which `settled_amplitude/j` is measured (s, > 0, at
    /// most the duration; default a fifth of the duration).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub settle_window: Option<f64>,
    /// Each run's smallest gain and phase margins and largest closed-loop real part at a time
    /// of its burn, as the metrics `stability/…` ([`stability`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stability: Option<StabilityMetrics>,
    /// Every run's signals every `interval` seconds, for a table of the runs' time histories
    /// ([`histories`]; the CLI's `--histories FILE.parquet`), not part of the answer.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub histories: Option<histories::HistoriesOutput>,
}

fn yes() -> bool {
    true
}

/// The runs that failed in one way.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FailureGroup {
    /// How many runs failed so.
    pub count: usize,
    /// Their indices, in order (at most [`MAX_LISTED_FAILURES`]).
    pub runs: Vec<usize>,
}

/// Most run indices a failure group lists.
pub const MAX_LISTED_FAILURES: usize = 1000;

/// Why a run failed, by kind: the answer groups its failed runs by [`RunFailure::kind`], and each
/// run keeps the whole message.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RunFailure {
    /// A draw could not be made (a truncated normal with no mass inside its bounds).
    #[error("{0}")]
    Draw(String),
    /// The scenario with its draws put in is invalid.
    #[error("invalid after its draws: {0}")]
    Invalid(#[from] InvalidDocument),
    /// The simulation stopped.
    #[error("simulation failed: {0}")]
    Simulation(#[from] crate::solve::simulate::SimulationError),
    /// The run's loop could not be analysed (`output.stability`).
    #[error("stability: {0}")]
    Stability(crate::analysis::stability::StabilityError),
    /// The campaign was cancelled before the run.
    #[error("cancelled")]
    Cancelled,
}

impl RunFailure {
    /// The kind of failure, without the numbers of the run: the fields an invalid scenario
    /// names, or how the integration stopped.
    pub fn kind(&self) -> String {
        use crate::solve::integrate::SolveError;
        use crate::solve::simulate::SimulationError;
        match self {
            RunFailure::Draw(_) => "no draw".into(),
            RunFailure::Invalid(e) => {
                let mut fields: Vec<&str> = e.errors.iter().map(|f| f.pointer.as_str()).collect();
                fields.dedup();
                format!("invalid after its draws at {}", fields.join(", "))
            }
            RunFailure::Simulation(SimulationError::Invalid(e)) => {
                RunFailure::Invalid(e.clone()).kind()
            }
            RunFailure::Simulation(SimulationError::Solve(e)) => match e {
                SolveError::StepBudget(..) => "step budget exhausted".into(),
                SolveError::Cancelled(_) => "cancelled".into(),
                SolveError::StepSizeUnderflow(_) => "step size underflow".into(),
                SolveError::NonFinite(_) => "the state became non-finite".into(),
                other => format!("simulation failed: {other}"),
            },
            RunFailure::Stability(e) => match e {
                crate::analysis::stability::StabilityError::Singular { .. } => {
                    "stability: the model cannot be linearised".into()
                }
                crate::analysis::stability::StabilityError::Eigenvalues(_) => {
                    "stability: the eigenvalues did not converge".into()
                }
                other => format!("stability: {other}"),
            },
            RunFailure::Cancelled => "cancelled".into(),
        }
    }
}

/// One run of the answer.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunAnswer {
    /// Its index (its draws depend on the seed and this alone).
    pub index: usize,
    /// `ok` or `failed`.
    pub status: String,
    /// Why it failed (the whole message).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// The kind of its failure ([`RunFailure::kind`], per analogy): what `failure_reasons` groups.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
    /// The drawn value of each dispersed pointer.
    pub inputs: BTreeMap<String, f64>,
    /// Its scalar metrics (per-mode ones as `name/j`).
    pub metrics: BTreeMap<String, f64>,
    /// Its envelope signals on the grid (kept in a shard's part for the merge; not in an
    /// answer's run list).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub series: BTreeMap<String, Vec<f64>>,
    /// Its time histories (`output.histories`) on [`CampaignDocument::history_times`], per
    /// signal (and analogy): handed to the history table and dropped, never serialised.
    #[serde(skip)]
    #[cfg_attr(feature = "openapi", schema(ignore))]
    pub histories: BTreeMap<String, Vec<f64>>,
}

/// The answer of a campaign.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CampaignAnswer {
    /// Every run, in index order (absent with `output.runs: false`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub runs: Vec<RunAnswer>,
    /// Per metric.
    pub statistics: BTreeMap<String, Statistics>,
    /// Runs that failed.
    pub failures: usize,
    /// The failed runs grouped by the kind of failure ([`RunAnswer::failure`]): how many, and
    /// which (the first [`MAX_LISTED_FAILURES`] indices of each kind).
    pub failure_reasons: BTreeMap<String, FailureGroup>,
    /// Per metric, its histogram over the runs.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub histograms: BTreeMap<String, Histogram>,
    /// Per requested signal (and analogy), its band over time.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub envelopes: Vec<Envelope>,
    /// The name of each mode `j` of the per-mode metrics and signals (`fuel-left mode 1`,
    /// `slosh 0 (msd)`: [`crate::model::system::System::mode_labels`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mode_labels: Vec<String>,
}

impl crate::document::parse::Checked for CampaignDocument {
    fn problems(&self) -> Vec<FieldError> {
        self.validate().err().map(|e| e.errors).unwrap_or_default()
    }
}

impl CampaignDocument {
    /// Parses a campaign document strictly.
    pub fn from_json(json: &str) -> Result<Self, InvalidDocument> {
        crate::document::parse::parse_document(json)
    }

    /// Checks the document: the scenario as it stands, every pointer naming a number of it,
    /// each dispersion one well-formed distribution, the run count.
    pub fn validate(&self) -> Result<(), InvalidDocument> {
        NotBuilt::without_flag(self.validate_until(None))
    }

    /// As [`CampaignDocument::validate`], stopping when `cancel` is raised (between the
    /// scenario's tank tables).
    pub fn validate_until(&self, cancel: Option<&AtomicBool>) -> Result<(), NotBuilt> {
        let mut p = Problems::default();
        let mut system = None;
        for arm in self.arms() {
            let doc = self.arm_scenario(self.scenario.clone(), arm);
            match serde_json::from_value::<Scenario>(doc) {
                Ok(s) => match s.validate_until("/scenario", cancel) {
                    Ok(sys) => system = system.or(Some(sys)),
                    Err(NotBuilt::Invalid(e)) => p.0.extend(e.errors),
                    Err(NotBuilt::Cancelled) => return Err(NotBuilt::Cancelled),
                },
                Err(e) => p.push("/scenario", format!("not a scenario: {e}")),
            }
        }
        if self.analogies.len() > 3 {
            p.push("/analogies", "names at most the three analogies");
        }
        for (i, a) in self.analogies.iter().enumerate() {
            if self.analogies[..i].contains(a) {
                p.push(format!("/analogies/{i}"), "names an analogy twice");
            }
        }
        self.check_output(system.as_ref(), &mut p);
        if !(1..=MAX_RUNS).contains(&self.runs) {
            p.push("/runs", format!("must be between 1 and {MAX_RUNS}"));
        }
        if self.dispersions.len() > MAX_DISPERSIONS {
            p.push(
                "/dispersions",
                format!(
                    "has {} dispersions, more than {MAX_DISPERSIONS}",
                    self.dispersions.len()
                ),
            );
            return Ok(p.into_result()?);
        }
        for (i, d) in self.dispersions.iter().enumerate() {
            let at = |f: &str| format!("/dispersions/{i}{f}");
            let target = self.scenario.pointer(&d.pointer);
            if d.rotation.is_some() {
                if !target.is_some_and(is_attitude) {
                    p.push(
                        at("/pointer"),
                        format!(
                            "`{}` names no attitude of the scenario (a quaternion, or a profile of them) for a rotation",
                            d.pointer
                        ),
                    );
                }
            } else if !target.is_some_and(Value::is_number) {
                p.push(
                    at("/pointer"),
                    format!("`{}` names no number of the scenario", d.pointer),
                );
            }
            if self.dispersions[..i].iter().any(|e| e.pointer == d.pointer) {
                p.push(
                    at("/pointer"),
                    format!(
                        "`{}` is dispersed twice: the second draw would overwrite the first",
                        d.pointer
                    ),
                );
            }
            let given = [
                d.normal.is_some(),
                d.uniform.is_some(),
                d.truncated_normal.is_some(),
                d.rotation.is_some(),
            ];
            if given.iter().filter(|g| **g).count() != 1 {
                p.push(
                    at(""),
                    "needs exactly one of `normal`, `uniform`, `truncated_normal`, `rotation`",
                );
            }
            if let Some(r) = d.rotation
                && p.finite(&at("/rotation/sd"), &r.sd)
            {
                for (k, sd) in r.sd.iter().enumerate() {
                    p.non_negative(&at(&format!("/rotation/sd/{k}")), *sd);
                }
            }
            if let Some(n) = d.normal {
                p.finite(&at("/normal/mean"), &[n.mean]);
                p.non_negative(&at("/normal/sd"), n.sd);
            }
            if let Some(u) = d.uniform
                && p.finite(&at("/uniform"), &[u.low, u.high])
                && u.low >= u.high
            {
                p.push(at("/uniform/high"), "must be above `low`");
            }
            if let Some(t) = d.truncated_normal {
                let ok = p.finite(&at("/truncated_normal/mean"), &[t.mean])
                    & p.positive(&at("/truncated_normal/sd"), t.sd);
                if p.finite(&at("/truncated_normal"), &[t.low, t.high]) && t.low >= t.high {
                    p.push(at("/truncated_normal/high"), "must be above `low`");
                } else if ok {
                    let mass = normal_mass((t.low - t.mean) / t.sd, (t.high - t.mean) / t.sd);
                    if mass < MIN_TRUNCATED_MASS {
                        p.push(
                            at("/truncated_normal"),
                            format!(
                                "[{}, {}] holds {mass:.1e} of the normal's probability, less than {MIN_TRUNCATED_MASS:e}: no run could draw from it (bring the bounds towards the mean or widen sd)",
                                t.low, t.high
                            ),
                        );
                    }
                }
            }
        }
        Ok(p.into_result()?)
    }

    /// The `output` section's envelope settings: every signal known and available in the
    /// scenario, the grid, the percentiles, and the memory they take within
    /// [`MAX_ENVELOPE_VALUES`].
    fn check_output(&self, system: Option<&crate::model::system::System>, p: &mut Problems) {
        let Some(o) = self.output.as_ref() else {
            return;
        };
        for (i, name) in o.envelopes.iter().enumerate() {
            let at = format!("/output/envelopes/{i}");
            match signals::Signal::parse(name) {
                Err(e) => p.push(at, e),
                Ok(signal) => {
                    if let Some(m) = system.and_then(|s| signal.missing_in(s)) {
                        p.push(at, m);
                    }
                }
            }
        }
        if let Some(h) = &o.histories {
            h.check(system, p);
        }
        let points = o.points.unwrap_or(DEFAULT_POINTS);
        if !(2..=MAX_POINTS).contains(&points) {
            p.push(
                "/output/points",
                format!("must be between 2 and {MAX_POINTS}"),
            );
        }
        if let Some(qs) = &o.percentiles {
            if qs.is_empty() || qs.len() > 9 {
                p.push("/output/percentiles", "needs 1 to 9 percentiles");
            }
            for (i, q) in qs.iter().enumerate() {
                if !(q.is_finite() && (0.0..=100.0).contains(q)) {
                    p.push(
                        format!("/output/percentiles/{i}"),
                        format!("must be a percentage in [0, 100], found {q}"),
                    );
                }
            }
        }
        if o.overlay.is_some_and(|n| n > self.runs) {
            p.push(
                "/output/overlay",
                format!("must be at most the campaign's {} runs", self.runs),
            );
        }
        if let (Some(w), Some(system)) = (o.settle_window, system)
            && !(w.is_finite() && w > 0.0 && w <= system.duration)
        {
            p.push(
                "/output/settle_window",
                format!(
                    "must be a time in (0, {}] s (the scenario's duration), found {w}",
                    system.duration
                ),
            );
        }
        if let Some(st) = &o.stability {
            st.check(system, p);
        }
        let values = self.envelope_values();
        if values > MAX_ENVELOPE_VALUES as u128 {
            p.push(
                "/output/envelopes",
                format!(
                    "would keep {values} numbers (runs × analogies × signals × points); at most {MAX_ENVELOPE_VALUES}: fewer points, signals or runs (or shard the campaign and ask each part for its own envelopes)"
                ),
            );
        }
    }

    /// Whether the answer lists every run (`output.runs`, default true): only then does a run
    /// keep its inputs.
    fn keeps_runs(&self) -> bool {
        self.output.as_ref().is_none_or(|o| o.runs)
    }

    /// The same campaign, its runs keeping their inputs whatever `output.runs` says: for a
    /// per-run table, whose rows want the draws though the answer lists no runs. Its runs give
    /// this campaign's answer ([`CampaignDocument::answer`] of the original drops the list).
    pub fn with_inputs_kept(&self) -> CampaignDocument {
        let mut doc = self.clone();
        if let Some(o) = doc.output.as_mut() {
            o.runs = true;
        }
        doc
    }

    /// What the campaign holds in memory until its answer, estimated from the document before
    /// any run (bytes): per run its metrics (per analogy: the peak rate, two per mode, two with
    /// control, three with `output.stability`) and, when the runs are listed, its inputs, at [`BYTES_PER_NAMED_NUMBER`] each,
    /// and [`BYTES_PER_RUN`]; and the envelopes' numbers at 8 bytes.
    pub fn memory_estimate(&self) -> u128 {
        let scenario = &self.scenario;
        let entries = |key: &str| scenario[key].as_array().map_or(0, Vec::len) as u128;
        let tank_modes: u128 = (scenario["tanks"].as_array().into_iter().flatten())
            .map(|t| t["modes"].as_u64().unwrap_or(1) as u128)
            .sum();
        let modes = entries("slosh") + tank_modes;
        let control = if scenario.get("control").is_some() {
            2
        } else {
            0
        };
        let stability = match self.output.as_ref().and_then(|o| o.stability) {
            Some(_) => stability::METRICS.len() as u128,
            None => 0,
        };
        let metrics = self.arms().len() as u128 * (1 + 2 * modes + control + stability);
        let inputs: u128 = if self.keeps_runs() {
            (self.dispersions.iter())
                .map(|d| if d.rotation.is_some() { 3 } else { 1 })
                .sum()
        } else {
            0
        };
        let per_run = BYTES_PER_RUN + (metrics + inputs) * BYTES_PER_NAMED_NUMBER;
        self.runs as u128 * per_run + 8 * self.envelope_values()
    }

    /// The numbers the envelopes keep over the campaign: runs × analogies × signals × points.
    pub fn envelope_values(&self) -> u128 {
        self.output.as_ref().map_or(0, |o| {
            self.runs as u128
                * self.arms().len() as u128
                * o.envelopes.len() as u128
                * o.points.unwrap_or(DEFAULT_POINTS) as u128
        })
    }

    /// The arms every case runs in: one per analogy, or the scenario as it is.
    fn arms(&self) -> Vec<Option<AnalogyMap>> {
        if self.analogies.is_empty() {
            vec![None]
        } else {
            self.analogies.iter().copied().map(Some).collect()
        }
    }

    /// The scenario of an arm: `model.analogy` set to its analogy.
    fn arm_scenario(&self, mut doc: Value, arm: Option<AnalogyMap>) -> Value {
        if let (Some(a), Some(obj)) = (arm, doc.as_object_mut()) {
            let model = obj
                .entry("model")
                .or_insert_with(|| Value::Object(Default::default()));
            if let Some(model) = model.as_object_mut() {
                model.insert(
                    "analogy".into(),
                    serde_json::to_value(a).expect("an analogy serialises"),
                );
            }
        }
        doc
    }

    /// The prefix of an arm's metrics and signals (`msd/`; none without `analogies`).
    fn prefix(arm: Option<AnalogyMap>) -> String {
        arm.map_or(String::new(), |a| {
            format!(
                "{}/",
                serde_json::to_value(a)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_default()
            )
        })
    }

    /// The envelopes' grid: at most `points` instants spread evenly over the scenario's
    /// samples, each on a sample (empty without envelopes or a valid scenario).
    pub fn grid(&self) -> Vec<f64> {
        let Some(o) = self.output.as_ref().filter(|o| !o.envelopes.is_empty()) else {
            return Vec::new();
        };
        let Ok(system) = serde_json::from_value::<Scenario>(self.scenario.clone())
            .map_err(|_| ())
            .and_then(|s| s.validate().map_err(|_| ()))
        else {
            return Vec::new();
        };
        let samples = system.sample_count();
        let points = o.points.unwrap_or(DEFAULT_POINTS).min(samples).max(1);
        let index = |g: usize| {
            if points == 1 {
                0
            } else {
                ((g * (samples - 1)) as f64 / (points - 1) as f64).round() as usize
            }
        };
        (0..points)
            .map(|g| (index(g) as f64 * system.output_interval * 1e12).round() / 1e12)
            .collect()
    }

    /// The instants of every run's time history (`output.histories`; empty without it or a
    /// valid scenario).
    pub fn history_times(&self) -> Vec<f64> {
        let Some(h) = self.output.as_ref().and_then(|o| o.histories.as_ref()) else {
            return Vec::new();
        };
        serde_json::from_value::<Scenario>(self.scenario.clone())
            .ok()
            .and_then(|s| s.validate().ok())
            .map_or(Vec::new(), |system| h.times(&system))
    }

    /// The columns of the time histories, in order: each signal of `output.histories` per
    /// analogy (`msd/rate`, …; the names alone without `analogies`).
    pub fn history_signals(&self) -> Vec<String> {
        let Some(h) = self.output.as_ref().and_then(|o| o.histories.as_ref()) else {
            return Vec::new();
        };
        (self.arms().into_iter())
            .flat_map(|arm| {
                h.signals
                    .iter()
                    .map(move |s| format!("{}{s}", Self::prefix(arm)))
            })
            .collect()
    }

    /// Run `index`'s draws, one per dispersion, from `(seed, index)` alone; `Err` if a truncated
    /// normal found no value in its interval (after 100 000 tries).
    pub fn draws(&self, index: usize) -> Result<Vec<Draw>, RunFailure> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(index as u64);
        // Uniform on [0, 1) from the top 53 bits.
        let mut unit = move || (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        let gauss = move |unit: &mut dyn FnMut() -> f64| {
            // Box–Muller, the first of the pair (each draw takes two uniforms, so a run's
            // draws do not depend on how many of them are normal).
            let (u1, u2) = (1.0 - unit(), unit());
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        };
        self.dispersions
            .iter()
            .map(|d| {
                if let Some(n) = d.normal {
                    Ok(Draw::Value(n.mean + n.sd * gauss(&mut unit)))
                } else if let Some(u) = d.uniform {
                    Ok(Draw::Value(u.low + (u.high - u.low) * unit()))
                } else if let Some(r) = d.rotation {
                    Ok(Draw::Rotation(r.sd.map(|sd| sd * gauss(&mut unit))))
                } else if let Some(t) = d.truncated_normal {
                    (0..100_000)
                        .map(|_| t.mean + t.sd * gauss(&mut unit))
                        .find(|v| (t.low..=t.high).contains(v))
                        .map(Draw::Value)
                        .ok_or_else(|| {
                            RunFailure::Draw(format!(
                                "no draw of the truncated normal of {} in [{}, {}]",
                                d.pointer, t.low, t.high
                            ))
                        })
                } else {
                    Err(RunFailure::Draw(format!("{}: no distribution", d.pointer)))
                }
            })
            .collect()
    }

    /// Runs the campaign on rayon's pool (validate first).
    ///
    /// The bundled closed-loop campaign cut to four runs: every run measures every metric, and a
    /// run's draws depend only on the seed and its index, so running it again gives the same
    /// answer.
    ///
    /// ```
    /// let mut doc: serde_json::Value =
    ///     serde_json::from_str(eom_core::bundled::CAMPAIGN_CLOSED_LOOP)?;
    /// doc["runs"] = 4.into();
    /// doc["output"]["overlay"] = 4.into(); // at most the runs
    /// let campaign = eom_core::CampaignDocument::from_json(&doc.to_string())?;
    /// campaign.validate()?;
    /// let answer = campaign.run();
    /// assert_eq!(answer.failures, 0);
    /// // The dispersions spread the runs, …
    /// assert!(answer.statistics.values().all(|s| s.count == 4));
    /// assert!(answer.statistics.values().any(|s| s.max > s.min));
    /// // … the same way every time.
    /// assert_eq!(campaign.run().statistics, answer.statistics);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn run(&self) -> CampaignAnswer {
        self.answer(self.run_range(0..self.runs, &|| {}))
    }

    /// The runs of `range`, in index order, on rayon's pool; `done` is called as each run
    /// finishes (from the worker threads: a progress bar's tick).
    pub fn run_range(
        &self,
        range: std::ops::Range<usize>,
        done: &(dyn Fn() + Sync),
    ) -> Vec<RunAnswer> {
        self.run_range_until(range, done, None)
    }

    /// As [`CampaignDocument::run_range`], stopping when `cancel` is raised: the runs not yet
    /// started are not, those running stop at their next step (the answer is then not the
    /// campaign's: discard it).
    pub fn run_range_until(
        &self,
        range: std::ops::Range<usize>,
        done: &(dyn Fn() + Sync),
        cancel: Option<&AtomicBool>,
    ) -> Vec<RunAnswer> {
        self.run_par(range, done, cancel, false)
    }

    /// As [`CampaignDocument::run_range`], each run also keeping its time histories
    /// (`output.histories`, [`RunAnswer::histories`]) for a table that writes and drops them:
    /// only the runs of a range at a time should be asked for so (the CLI's row groups).
    pub fn run_range_with_histories(
        &self,
        range: std::ops::Range<usize>,
        done: &(dyn Fn() + Sync),
    ) -> Vec<RunAnswer> {
        self.run_par(range, done, None, true)
    }

    /// The runs of `range` on rayon's pool, in index order.
    fn run_par(
        &self,
        range: std::ops::Range<usize>,
        done: &(dyn Fn() + Sync),
        cancel: Option<&AtomicBool>,
        histories: bool,
    ) -> Vec<RunAnswer> {
        let grid = self.grid();
        range
            .into_par_iter()
            .map(|i| {
                let run = self.run_one(i, &grid, cancel, histories);
                done();
                run
            })
            .collect()
    }

    /// Refuses `output.histories` where nothing writes them (the service, Python): `why` says
    /// what to do instead.
    pub fn refuse_histories(&self, why: &str) -> Result<(), InvalidDocument> {
        match self.output.as_ref().and_then(|o| o.histories.as_ref()) {
            Some(_) => Err(InvalidDocument::single("/output/histories", why)),
            None => Ok(()),
        }
    }

    /// The index range of shard `k` of `n` (`k < n`): the `k`-th of `n` contiguous, disjoint
    /// ranges of run indices that cover the campaign.
    pub fn shard_range(&self, k: usize, n: usize) -> std::ops::Range<usize> {
        let bounds = |k: usize| k * self.runs / n;
        bounds(k)..bounds(k + 1)
    }

    /// The runs of shard `k` of `n`, as a part for [`merge`].
    pub fn shard(&self, k: usize, n: usize, done: &(dyn Fn() + Sync)) -> CampaignPart {
        CampaignPart {
            campaign: self.clone(),
            shard: [k, n],
            runs: self.run_range(self.shard_range(k, n), done),
        }
    }

    /// The answer of the campaign from its runs, in index order: statistics and histograms of
    /// every metric over the runs that measured it, failures by reason, and the envelopes.
    pub fn answer(&self, mut runs: Vec<RunAnswer>) -> CampaignAnswer {
        let mut values: BTreeMap<String, Vec<f64>> = BTreeMap::new();
        let mut failure_reasons: BTreeMap<String, FailureGroup> = BTreeMap::new();
        for r in &runs {
            if let Some(reason) = &r.reason {
                let kind = r.failure.clone().unwrap_or_else(|| reason.clone());
                let group = failure_reasons.entry(kind).or_default();
                group.count += 1;
                if group.runs.len() < MAX_LISTED_FAILURES {
                    group.runs.push(r.index);
                }
            }
            for (k, v) in &r.metrics {
                values.entry(k.clone()).or_default().push(*v);
            }
        }
        let histograms = values
            .iter()
            .map(|(k, v)| (k.clone(), statistics::histogram(v)))
            .collect();
        let statistics = values
            .into_iter()
            .map(|(k, v)| (k, statistics::statistics(v)))
            .collect();
        let envelopes = self.envelopes(&runs);
        for r in &mut runs {
            r.series.clear();
        }
        let keep = self.keeps_runs();
        let mode_labels = serde_json::from_value::<Scenario>(self.scenario.clone())
            .ok()
            .and_then(|s| s.validate().ok())
            .map(|system| system.mode_labels())
            .unwrap_or_default();
        CampaignAnswer {
            mode_labels,
            failures: runs.iter().filter(|r| r.reason.is_some()).count(),
            runs: if keep { runs } else { Vec::new() },
            statistics,
            failure_reasons,
            histograms,
            envelopes,
        }
    }

    /// Per arm and requested signal, the band over the runs that gave it, in index order.
    fn envelopes(&self, runs: &[RunAnswer]) -> Vec<Envelope> {
        let Some(o) = self.output.as_ref() else {
            return Vec::new();
        };
        let grid = self.grid();
        let qs = o
            .percentiles
            .clone()
            .unwrap_or(DEFAULT_PERCENTILES.to_vec());
        let overlay = o.overlay.unwrap_or(DEFAULT_OVERLAY);
        let mut out = Vec::new();
        for arm in self.arms() {
            for name in &o.envelopes {
                let Ok(signal) = signals::Signal::parse(name) else {
                    continue;
                };
                let key = format!("{}{name}", Self::prefix(arm));
                let series: Vec<(usize, &[f64])> = runs
                    .iter()
                    .filter_map(|r| Some((r.index, &r.series.get(&key)?[..])))
                    .filter(|(_, s)| s.len() == grid.len())
                    .collect();
                out.push(statistics::envelope(
                    &key,
                    signal.unit(),
                    &grid,
                    &series,
                    &qs,
                    overlay,
                ));
            }
        }
        out
    }

    /// Run `index`: its scenario with the draws put in, simulated once per arm; its metrics
    /// and envelope signals on `grid`.
    fn run_one(
        &self,
        index: usize,
        grid: &[f64],
        cancel: Option<&AtomicBool>,
        histories: bool,
    ) -> RunAnswer {
        let mut answer = self.run_drawn(index, grid, cancel, histories);
        if !self.keeps_runs() {
            // Not returned: not held ([`CampaignDocument::memory_estimate`]).
            answer.inputs = BTreeMap::new();
        }
        answer
    }

    /// [`CampaignDocument::run_one`], its inputs kept.
    fn run_drawn(
        &self,
        index: usize,
        grid: &[f64],
        cancel: Option<&AtomicBool>,
        keep_histories: bool,
    ) -> RunAnswer {
        let mut answer = RunAnswer {
            index,
            status: "ok".into(),
            reason: None,
            failure: None,
            inputs: BTreeMap::new(),
            metrics: BTreeMap::new(),
            series: BTreeMap::new(),
            histories: BTreeMap::new(),
        };
        let failed = |mut answer: RunAnswer, failures: &[(String, RunFailure)]| {
            let joined = |f: &dyn Fn(&RunFailure) -> String| {
                let parts: Vec<String> = failures
                    .iter()
                    .map(|(p, e)| format!("{p}{}", f(e)))
                    .collect();
                parts.join("; ")
            };
            answer.status = "failed".into();
            answer.reason = Some(joined(&|e| e.to_string()));
            answer.failure = Some(joined(&RunFailure::kind));
            answer
        };
        if cancel.is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed)) {
            return failed(answer, &[(String::new(), RunFailure::Cancelled)]);
        }
        let doc = self.draws(index).and_then(|draws| {
            let mut doc = self.scenario.clone();
            for (d, draw) in self.dispersions.iter().zip(&draws) {
                let Some(slot) = doc.pointer_mut(&d.pointer) else {
                    continue;
                };
                match *draw {
                    Draw::Value(v) => {
                        answer.inputs.insert(d.pointer.clone(), v);
                        *slot = serde_json::Number::from_f64(v)
                            .map(Value::Number)
                            .ok_or_else(|| {
                                RunFailure::Draw(format!(
                                    "the draw of {} is not a finite number",
                                    d.pointer
                                ))
                            })?;
                    }
                    Draw::Rotation(theta) => {
                        for (axis, v) in ROTATION_AXES.iter().zip(theta) {
                            answer.inputs.insert(format!("{}/{axis}", d.pointer), v);
                        }
                        rotate(slot, theta)
                            .map_err(|e| RunFailure::Draw(format!("{}: {e}", d.pointer)))?;
                    }
                }
            }
            Ok(doc)
        });
        let doc = match doc {
            Ok(doc) => doc,
            Err(failure) => return failed(answer, &[(String::new(), failure)]),
        };
        let signals: Vec<(String, signals::Signal)> = self
            .output
            .iter()
            .flat_map(|o| &o.envelopes)
            .filter_map(|n| Some((n.clone(), signals::Signal::parse(n).ok()?)))
            .collect();
        let histories = (self.output.as_ref())
            .and_then(|o| o.histories.as_ref())
            .filter(|_| keep_histories);
        let history = histories.map_or(Vec::new(), |h| h.parsed());
        let mut failures = Vec::new();
        for arm in self.arms() {
            let prefix = Self::prefix(arm);
            let outcome = (|| -> Result<_, RunFailure> {
                let scenario: Scenario =
                    serde_json::from_value(self.arm_scenario(doc.clone(), arm)).map_err(|e| {
                        InvalidDocument::single("/scenario", format!("not a scenario: {e}"))
                    })?;
                let system = match scenario.validate_until("", cancel) {
                    Ok(system) => system,
                    Err(NotBuilt::Invalid(e)) => return Err(e.into()),
                    Err(NotBuilt::Cancelled) => return Err(RunFailure::Cancelled),
                };
                let result = simulate(&system, cancel)?;
                if let Some(st) = self.output.as_ref().and_then(|o| o.stability) {
                    st.measure(&system, &st.frequencies(), &prefix, &mut answer.metrics)
                        .map_err(RunFailure::Stability)?;
                }
                let times = histories.map_or(Vec::new(), |h| h.times(&system));
                Ok((system.duration, result, times))
            })();
            match outcome {
                Ok((duration, result, times)) => {
                    let window = self
                        .output
                        .as_ref()
                        .and_then(|o| o.settle_window)
                        .unwrap_or(DEFAULT_SETTLE_FRACTION * duration);
                    signals::metrics(&result, &prefix, duration - window, &mut answer.metrics);
                    for (name, signal) in &signals {
                        answer
                            .series
                            .insert(format!("{prefix}{name}"), signal.on_grid(&result, grid));
                    }
                    for (name, signal) in &history {
                        answer
                            .histories
                            .insert(format!("{prefix}{name}"), signal.on_grid(&result, &times));
                    }
                }
                Err(failure) => failures.push((prefix, failure)),
            }
        }
        if failures.is_empty() {
            answer
        } else {
            failed(answer, &failures)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{is_attitude, normal_mass, rotate};

    /// The normal's mass against its tables: Φ(1) − Φ(−1), Φ(1.96), and the far tail
    /// `Φ(11) − Φ(10) ≈ Q(10) = 7.62e-24`.
    #[test]
    fn the_normal_mass_is_the_tables() {
        assert!((normal_mass(-1.0, 1.0) - 0.682_689_492_137_086).abs() < 1e-12);
        assert!((normal_mass(-40.0, 1.96) - 0.975_002_104_851_780).abs() < 1e-12);
        let tail = normal_mass(10.0, 11.0);
        assert!((tail / 7.619_853e-24 - 1.0).abs() < 1e-4, "{tail:e}");
        assert_eq!(normal_mass(13.0, 14.0), 0.0);
    }

    use nalgebra::{Quaternion, UnitQuaternion, Vector3};
    use serde_json::json;

    /// A rotation turns a quaternion, or every knot of a profile, by `q ⊗ exp(θ/2)`: about the
    /// body's own axes, after the nominal attitude.
    #[test]
    fn a_rotation_turns_a_quaternion_and_every_knot_of_a_profile() {
        let theta = [0.01, -0.02, 0.03];
        let turn = UnitQuaternion::from_scaled_axis(Vector3::from(theta));
        let q0 = UnitQuaternion::from_scaled_axis(Vector3::new(0.0, -0.7, 0.1));
        let as_json = |q: UnitQuaternion<f64>| json!([q.w, q.i, q.j, q.k]);
        let read = |v: &serde_json::Value| {
            let c: Vec<f64> = v
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            UnitQuaternion::new_normalize(Quaternion::new(c[0], c[1], c[2], c[3]))
        };
        let mut one = as_json(q0);
        rotate(&mut one, theta).unwrap();
        assert!(read(&one).angle_to(&(q0 * turn)) < 1e-15);
        // Body axes: a pure pitch draw on a pitched attitude adds to its pitch.
        let mut pitched = as_json(UnitQuaternion::from_scaled_axis(Vector3::new(
            0.0, 0.5, 0.0,
        )));
        rotate(&mut pitched, [0.0, 0.1, 0.0]).unwrap();
        assert!((pitched[2].as_f64().unwrap() - (0.3f64).sin()).abs() < 1e-15);
        let q1 = UnitQuaternion::identity();
        let mut profile = json!({"t": [0, 10], "value": [as_json(q0), as_json(q1)]});
        assert!(is_attitude(&profile) && is_attitude(&one) && !is_attitude(&json!(3.0)));
        rotate(&mut profile, theta).unwrap();
        for (k, q) in [q0, q1].into_iter().enumerate() {
            let got = read(&profile["value"][k]);
            assert!(got.angle_to(&(q * turn)) < 1e-15, "knot {k}");
        }
        assert_eq!(profile["t"], json!([0, 10]));
    }
}
