//! Comparing model variants on one scenario: ablation (terms off), analogies (MSD against the
//! two pendulum alignments of an analogy-neutral mode) and formulations (multibody against the
//! integrated practice).
//!
//! A compare document (docs/model.md) holds a scenario and a list of variants. Each variant is the
//! scenario with its `model` section changed: a compile-time variant name and/or run-time term
//! switches (applied on top of the scenario's own), an analogy mapping, a formulation. The first
//! variant, or the one marked `"baseline": true`, is the baseline; every variant's result is
//! compared with it sample by sample, with the reference metric's error measures and floors:
//!
//! | signal | error at a sample | scale for `max_relative` | floor |
//! |---|---|---|---|
//! | rates | norm of the rate difference | baseline's peak rate norm | 0.01 rad/s |
//! | attitude | rotation angle between the attitudes | baseline's largest angle from its initial attitude | 0.1 rad |
//! | slosh displacement | norm of the (y, z) difference | baseline's peak displacement norm | 1 mm |
//! | slosh force | norm of the force difference | baseline's peak force norm | 1 N |
//! | slosh moment | norm of the moment difference (about the vehicle's centre of mass `c0`) | baseline's peak moment norm | 1 N·m |

use crate::document::parse::parse_document;
use crate::document::problems::{FieldError, InvalidDocument, Problems};
use crate::document::scenario::{AnalogyMap, Formulation, ModelOptions, Scenario};
use crate::model::system::System;
use crate::model::validate::NotBuilt;
use crate::solve::simulate::{SimulationError, SimulationResult, simulate};
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;

/// Most variants in one compare document.
pub const MAX_VARIANTS: usize = 32;

/// The compare document.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompareDocument {
    /// The scenario every variant runs.
    pub scenario: Scenario,
    /// The variants; the first (or the one marked `baseline`) is the baseline.
    #[cfg_attr(feature = "openapi", schema(min_items = 1, max_items = 32))]
    pub variants: Vec<CompareVariant>,
    /// What to put in the answer besides the differences.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub output: Option<CompareOutput>,
    /// The time window `[from, to]` (s) the differences and scores are taken over (default the
    /// whole run): over a long run the phase drift of two nearly equal models dominates a
    /// whole-run maximum, and the first second says more of how they differ.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 2))]
    pub window: Option<[f64; 2]>,
}

/// One variant of a compare document.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompareVariant {
    /// Its name in the answer (unique, non-empty).
    #[cfg_attr(feature = "openapi", schema(min_length = 1))]
    pub label: String,
    /// This variant is the baseline (at most one may say so).
    #[serde(default)]
    pub baseline: bool,
    /// Compile-time variant and/or term switches, on top of the scenario's `model`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelOptions>,
    /// How the scenario's analogy-neutral `mode` entries are mapped.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub analogy: Option<AnalogyMap>,
    /// `multibody` (default) or `integrated`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub formulation: Option<Formulation>,
}

/// The optional `output` section of a compare document.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompareOutput {
    /// Include each variant's result document (default true).
    #[serde(default = "yes")]
    pub results: bool,
    /// Down-sample the included results to this interval (s): a whole multiple of the
    /// scenario's `output_interval`. The differences always use every sample.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interval: Option<f64>,
}

fn yes() -> bool {
    true
}

/// One difference measure of a signal against the baseline.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Difference {
    /// Largest error over the samples.
    pub max: f64,
    /// Root mean square of the error over the samples.
    pub rms: f64,
    /// `max` over the baseline's peak of the signal (floored).
    pub max_relative: f64,
}

/// The signed difference of one component (variant minus baseline) over the samples.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SignedDifference {
    /// The difference of largest magnitude, with its sign.
    pub max: f64,
    /// The time of it (s).
    pub at: f64,
    /// The mean difference (the bias).
    pub mean: f64,
}

/// Per-mode signed component differences, in B.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SloshComponents {
    /// Lateral displacement `y`, `z` (m).
    pub displacement: [SignedDifference; 2],
    /// Force on the vehicle `x` (axial), `y`, `z` (lateral) (N).
    pub force: [SignedDifference; 3],
    /// Moment on the vehicle about its centre of mass `c0`: roll, pitch, yaw (N·m).
    pub moment: [SignedDifference; 3],
}

/// Signed component differences beside the magnitudes: which way a variant differs.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Components {
    /// Rates `p`, `q`, `r` (rad/s).
    pub rates: [SignedDifference; 3],
    /// Per mode, in scenario order.
    pub slosh: Vec<SloshComponents>,
}

/// Per-mode differences.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SloshDifference {
    /// Of the lateral displacement (m).
    pub displacement: Difference,
    /// Of the slosh force on the vehicle (N).
    pub force: Difference,
    /// Of the slosh moment on the vehicle about its centre of mass `c0` (N·m).
    pub moment: Difference,
}

/// Every difference of a variant from the baseline.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Differences {
    /// Angular rates (rad/s).
    pub rates: Difference,
    /// Attitude angle (rad).
    pub attitude: Difference,
    /// Per mode, in scenario order.
    pub slosh: Vec<SloshDifference>,
    /// The signed difference of each component.
    pub components: Components,
}

/// A variant's own peaks.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Peaks {
    /// Largest rate norm (rad/s).
    pub rate: f64,
    /// Largest lateral slosh displacement per mode (m).
    pub slosh_displacement: Vec<f64>,
    /// Largest slosh moment norm on the vehicle, about its centre of mass `c0`, per mode (N·m).
    pub slosh_moment: Vec<f64>,
}

/// One variant of the answer.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VariantAnswer {
    /// The variant's label.
    pub label: String,
    /// Whether it is the baseline.
    pub baseline: bool,
    /// The compile-time variant its term set started from.
    pub model: String,
    /// The enabled terms.
    pub terms: Vec<String>,
    /// The formulation.
    pub formulation: Formulation,
    /// Differences from the baseline (zero for the baseline).
    pub differences: Differences,
    /// `max_relative` of its largest-differing signal: what the ranking sorts by.
    pub score: f64,
    /// Its peaks.
    pub peaks: Peaks,
    /// Its result (absent when `output.results` is false).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub result: Option<SimulationResult>,
}

/// The answer to a compare document.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CompareAnswer {
    /// The baseline's label.
    pub baseline: String,
    /// The variants, in document order.
    pub variants: Vec<VariantAnswer>,
    /// Labels of the non-baseline variants, largest `score` first.
    pub ranking: Vec<String>,
    /// What the answer should say about the document (the variants' scenario notes, each
    /// once; see [`crate::model::system::System::notes`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

/// Why a comparison failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CompareError {
    /// The document is invalid.
    #[error("{0}")]
    Invalid(#[from] InvalidDocument),
    /// The caller's cancellation flag was raised while the variants' tanks were built.
    #[error("cancelled")]
    Cancelled,
    /// A number of the answer is not finite (the simulations' are checked as they end).
    #[error(transparent)]
    NonFinite(#[from] crate::document::finite::NonFinite),
    /// A variant's simulation failed.
    #[error("variant `{label}`: {error}")]
    Simulation {
        /// The variant.
        label: String,
        /// What went wrong.
        error: SimulationError,
    },
}

impl From<NotBuilt> for CompareError {
    fn from(e: NotBuilt) -> Self {
        match e {
            NotBuilt::Invalid(e) => CompareError::Invalid(e),
            NotBuilt::Cancelled => CompareError::Cancelled,
        }
    }
}

impl CompareDocument {
    /// Parses a compare document strictly.
    pub fn from_json(json: &str) -> Result<Self, InvalidDocument> {
        parse_document(json)
    }

    /// The scenario of variant `i`: the document's scenario with the variant's model changes.
    pub fn variant_scenario(&self, i: usize) -> Scenario {
        let v = &self.variants[i];
        let mut scenario = self.scenario.clone();
        let mut model = scenario.model.take().unwrap_or_default();
        if let Some(m) = &v.model {
            if m.variant.is_some() {
                model.variant = m.variant.clone();
            }
            model
                .terms
                .extend(m.terms.iter().map(|(k, v)| (k.clone(), *v)));
            if m.analogy.is_some() {
                model.analogy = m.analogy;
            }
            if m.axial_acceleration.is_some() {
                model.axial_acceleration = m.axial_acceleration;
            }
            if m.formulation.is_some() {
                model.formulation = m.formulation;
            }
            if m.lump.is_some() {
                model.lump = m.lump;
            }
        }
        if v.analogy.is_some() {
            model.analogy = v.analogy;
        }
        if v.formulation.is_some() {
            model.formulation = v.formulation;
        }
        scenario.model = Some(model);
        scenario
    }

    /// Whether the answer returns results, and every how many samples it keeps.
    pub fn output_choice(&self) -> (bool, usize) {
        match &self.output {
            Some(out) => (
                out.results,
                out.interval
                    .map(|i| (i / self.scenario.output_interval).round().max(1.0) as usize)
                    .unwrap_or(1),
            ),
            None => (true, 1),
        }
    }

    /// The results the work holds at most at once, in whole results: the baseline and the
    /// variant being compared, plus the down-sampled results the answer returns.
    pub fn results_held(&self) -> f64 {
        let (results, every) = self.output_choice();
        let returned = if results {
            self.variants.len() as f64 / every as f64
        } else {
            0.0
        };
        2.0 + returned
    }

    /// Checks the document; every problem is reported, each with its pointer.
    pub fn validate(&self) -> Result<(), InvalidDocument> {
        NotBuilt::without_flag(self.validate_until(None))
    }

    /// As [`CompareDocument::validate`], stopping when `cancel` is raised (between the tanks'
    /// tables of its scenario and variants).
    pub fn validate_until(&self, cancel: Option<&AtomicBool>) -> Result<(), NotBuilt> {
        let mut p = Problems::default();
        match self.scenario.validate_until("/scenario", cancel) {
            Ok(_) => {}
            Err(NotBuilt::Invalid(e)) => p.0.extend(e.errors),
            Err(NotBuilt::Cancelled) => return Err(NotBuilt::Cancelled),
        }
        if self.variants.is_empty() {
            p.push("/variants", "must list at least one variant");
        }
        if self.variants.len() > MAX_VARIANTS {
            p.push(
                "/variants",
                format!(
                    "at most {MAX_VARIANTS} variants, found {}",
                    self.variants.len()
                ),
            );
        }
        let mut seen = std::collections::BTreeSet::new();
        for (i, v) in self.variants.iter().enumerate() {
            // A variant's analogy and formulation have one place each: its own field, or its
            // `model` section; both would leave one silently unused.
            let model = v.model.as_ref();
            if v.analogy.is_some() && model.is_some_and(|m| m.analogy.is_some()) {
                p.push(
                    format!("/variants/{i}/analogy"),
                    "given twice: here and in model.analogy; give it once",
                );
            }
            if v.formulation.is_some() && model.is_some_and(|m| m.formulation.is_some()) {
                p.push(
                    format!("/variants/{i}/formulation"),
                    "given twice: here and in model.formulation; give it once",
                );
            }
            if v.label.trim().is_empty() {
                p.push(format!("/variants/{i}/label"), "must not be empty");
            } else if !seen.insert(v.label.as_str()) {
                p.push(
                    format!("/variants/{i}/label"),
                    format!("duplicate label `{}`", v.label),
                );
            }
        }
        if self.variants.iter().filter(|v| v.baseline).count() > 1 {
            p.push("/variants", "at most one variant may be the baseline");
        }
        if p.0.is_empty() {
            // Only the variant's own changes can be wrong now: name them under the variant.
            for i in 0..self.variants.len() {
                match self.variant_scenario(i).validate_until("", cancel) {
                    Ok(_) => {}
                    Err(NotBuilt::Invalid(e)) => {
                        p.0.extend(e.errors.into_iter().map(|f| FieldError {
                            pointer: variant_pointer(i, &f.pointer),
                            message: f.message,
                        }))
                    }
                    Err(NotBuilt::Cancelled) => return Err(NotBuilt::Cancelled),
                }
            }
        }
        if let Some([from, to]) = self.window {
            let end = self.scenario.duration;
            if !(from.is_finite() && to.is_finite() && from >= 0.0 && from < to && to <= end) {
                p.push(
                    "/window",
                    format!("must be [from, to] with 0 ≤ from < to ≤ the duration ({end} s), found [{from}, {to}]"),
                );
            } else {
                // Samples at k·dt: the first at or after `from`, the last at or before `to`.
                let dt = self.scenario.output_interval;
                if dt.is_finite()
                    && dt > 0.0
                    && ((from - 1e-9) / dt).ceil() > ((to + 1e-9) / dt).floor()
                {
                    p.push(
                        "/window",
                        format!("holds no sample of the run (every {dt} s)"),
                    );
                }
            }
        }
        if let Some(out) = &self.output
            && let Some(interval) = out.interval
        {
            let dt = self.scenario.output_interval;
            let k = (interval / dt).round();
            if !(interval.is_finite() && interval > 0.0) {
                p.push("/output/interval", "must be a finite number > 0");
            } else if k < 1.0 || (k * dt - interval).abs() > 1e-9 * interval.max(1.0) {
                p.push(
                    "/output/interval",
                    format!("must be a whole multiple of the scenario's output_interval ({dt} s)"),
                );
            }
        }
        Ok(p.into_result()?)
    }

    /// Index of the baseline variant.
    pub fn baseline(&self) -> usize {
        self.variants.iter().position(|v| v.baseline).unwrap_or(0)
    }
}

/// Where a problem found in a variant's merged scenario lives in the compare document.
fn variant_pointer(i: usize, pointer: &str) -> String {
    match pointer {
        "/model/analogy" => format!("/variants/{i}/analogy"),
        "/model/formulation" => format!("/variants/{i}/formulation"),
        p if p.starts_with("/model") => format!("/variants/{i}{p}"),
        p => format!("/scenario{p}"),
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn diff_norm(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// Rotation angle between two attitude quaternions, sign-blind, robust near 0 and π.
pub fn rotation_angle(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    // For unit quaternions half an angle φ apart (a·b = cos φ, b taken in a's hemisphere: q and
    // −q are one attitude), |a − b| = 2 sin(φ/2) and |a + b| = 2 cos(φ/2), so the rotation angle
    // 2φ is 4 atan2(|a − b|, |a + b|): accurate at every angle, and exactly 0 for a = b (the
    // product a* ⊗ b leaves a rounding residue in its vector part).
    let sign = if a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>() < 0.0 {
        -1.0
    } else {
        1.0
    };
    let norm = |s: f64| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x + s * sign * y).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    4.0 * norm(-1.0).atan2(norm(1.0))
}

fn difference(errors: impl Iterator<Item = f64>, scale: f64, floor: f64) -> Difference {
    let (mut max, mut sum, mut n) = (0.0_f64, 0.0, 0usize);
    for e in errors {
        max = max.max(e);
        sum += e * e;
        n += 1;
    }
    Difference {
        max,
        rms: if n == 0 { 0.0 } else { (sum / n as f64).sqrt() },
        max_relative: max / scale.max(floor),
    }
}

fn peak<const N: usize>(xs: &[[f64; N]]) -> f64 {
    xs.iter().map(|x| norm(x)).fold(0.0, f64::max)
}

/// A slosh moment (about O, as the result carries it) taken about the point `c0` instead:
/// `M − c0 × F`. About the vehicle's centre of mass it is a physical quantity, the same wherever
/// O is put.
fn about(c0: &[f64; 3], force: &[f64; 3], moment: &[f64; 3]) -> [f64; 3] {
    let [cx, cy, cz] = *c0;
    let [fx, fy, fz] = *force;
    [
        moment[0] - (cy * fz - cz * fy),
        moment[1] - (cz * fx - cx * fz),
        moment[2] - (cx * fy - cy * fx),
    ]
}

/// The slosh moments of one track about `c0`.
fn moments_about(c0: &[f64; 3], track: &crate::solve::simulate::SloshTrack) -> Vec<[f64; 3]> {
    track
        .force
        .iter()
        .zip(&track.moment)
        .map(|(f, m)| about(c0, f, m))
        .collect()
}

/// The signed differences `a − b` of each component of two series of rows.
fn signed<const N: usize>(a: &[[f64; N]], b: &[[f64; N]], t: &[f64]) -> [SignedDifference; N] {
    std::array::from_fn(|c| {
        let mut out = SignedDifference::default();
        let mut sum = 0.0;
        for ((x, y), &tk) in a.iter().zip(b).zip(t) {
            let d = x[c] - y[c];
            sum += d;
            if d.abs() > out.max.abs() {
                out.max = d;
                out.at = tk;
            }
        }
        out.mean = if t.is_empty() {
            0.0
        } else {
            sum / t.len() as f64
        };
        out
    })
}

/// The samples of a result inside `[from, to]` (s): the window of [`differences`].
pub(crate) fn window_range(t: &[f64], window: Option<[f64; 2]>) -> std::ops::Range<usize> {
    let Some([from, to]) = window else {
        return 0..t.len();
    };
    let first = t.partition_point(|&tk| tk < from - 1e-9);
    let last = t.partition_point(|&tk| tk <= to + 1e-9);
    first..last.max(first)
}

/// The differences of `result` from `baseline` (same grid) over the samples in `window` (all
/// of them with `None`), slosh moments taken about the vehicle's centre of mass `c0` (B). The
/// scales of `max_relative` are the baseline's peaks over the window.
pub fn differences(
    result: &SimulationResult,
    baseline: &SimulationResult,
    c0: &[f64; 3],
    window: Option<[f64; 2]>,
) -> Differences {
    let k = window_range(&baseline.t, window);
    let t = &baseline.t[k.clone()];
    let (result_rates, base_rates) = (&result.rates[k.clone()], &baseline.rates[k.clone()]);
    let rates = difference(
        result_rates
            .iter()
            .zip(base_rates)
            .map(|(a, b)| diff_norm(a, b)),
        peak(base_rates),
        0.01,
    );
    let start = baseline.attitude[0];
    let attitude = difference(
        result.attitude[k.clone()]
            .iter()
            .zip(&baseline.attitude[k.clone()])
            .map(|(a, b)| rotation_angle(a, b)),
        baseline.attitude[k.clone()]
            .iter()
            .map(|q| rotation_angle(q, &start))
            .fold(0.0, f64::max),
        0.1,
    );
    let windowed = |s: &crate::solve::simulate::SloshTrack| crate::solve::simulate::SloshTrack {
        label: s.label.clone(),
        displacement: s.displacement[k.clone()].to_vec(),
        velocity: s.velocity[k.clone()].to_vec(),
        force: s.force[k.clone()].to_vec(),
        moment: s.moment[k.clone()].to_vec(),
        point: s
            .point
            .get(k.clone())
            .map(<[_]>::to_vec)
            .unwrap_or_default(),
    };
    let tracks: Vec<_> = result
        .slosh
        .iter()
        .zip(&baseline.slosh)
        .map(|(r, b)| (windowed(r), windowed(b)))
        .collect();
    let components = Components {
        rates: signed(result_rates, base_rates, t),
        slosh: tracks
            .iter()
            .map(|(r, b)| SloshComponents {
                displacement: signed(&r.displacement, &b.displacement, t),
                force: signed(&r.force, &b.force, t),
                moment: signed(&moments_about(c0, r), &moments_about(c0, b), t),
            })
            .collect(),
    };
    let slosh = tracks
        .iter()
        .map(|(r, b)| SloshDifference {
            displacement: difference(
                r.displacement
                    .iter()
                    .zip(&b.displacement)
                    .map(|(x, y)| diff_norm(x, y)),
                peak(&b.displacement),
                1e-3,
            ),
            force: difference(
                r.force.iter().zip(&b.force).map(|(x, y)| diff_norm(x, y)),
                peak(&b.force),
                1.0,
            ),
            moment: {
                let (rm, bm) = (moments_about(c0, r), moments_about(c0, b));
                difference(
                    rm.iter().zip(&bm).map(|(x, y)| diff_norm(x, y)),
                    peak(&bm),
                    1.0,
                )
            },
        })
        .collect();
    Differences {
        rates,
        attitude,
        slosh,
        components,
    }
}

impl Differences {
    /// The largest `max_relative` of rates, attitude and slosh displacement.
    pub fn score(&self) -> f64 {
        self.slosh
            .iter()
            .map(|s| s.displacement.max_relative)
            .chain([self.rates.max_relative, self.attitude.max_relative])
            .fold(0.0, f64::max)
    }
}

/// Keeps every `k`-th sample of a result.
fn downsample(result: &mut SimulationResult, k: usize) {
    fn keep<T: Clone>(v: &mut Vec<T>, k: usize) {
        *v = v.iter().step_by(k).cloned().collect();
    }
    keep(&mut result.t, k);
    keep(&mut result.position, k);
    keep(&mut result.velocity, k);
    keep(&mut result.attitude, k);
    keep(&mut result.rates, k);
    keep(&mut result.energy, k);
    keep(&mut result.angular_momentum, k);
    keep(&mut result.linear_momentum, k);
    keep(&mut result.damping_power, k);
    for s in &mut result.slosh {
        keep(&mut s.displacement, k);
        keep(&mut s.velocity, k);
        keep(&mut s.force, k);
        keep(&mut s.moment, k);
        keep(&mut s.point, k);
    }
}

impl crate::document::parse::Checked for CompareDocument {
    fn problems(&self) -> Vec<FieldError> {
        self.validate().err().map(|e| e.errors).unwrap_or_default()
    }
}

/// Runs every variant and compares it with the baseline.
///
/// The baseline runs first; every other variant is compared with it as soon as it has run, and
/// its result is kept only if the answer returns results (down-sampled at once): at any time
/// the work holds the baseline, one full result and the results it will return
/// ([`CompareDocument::results_held`]).
pub fn compare(
    doc: &CompareDocument,
    cancel: Option<&AtomicBool>,
) -> Result<CompareAnswer, CompareError> {
    doc.validate_until(cancel)?;
    let base = doc.baseline();
    let (results, every) = doc.output_choice();
    // Each variant's notes, gathered in the variants' order once all have run.
    let mut notes_of: Vec<Vec<String>> = vec![Vec::new(); doc.variants.len()];
    let mut run = |i: usize| -> Result<(System, SimulationResult), CompareError> {
        let system = doc.variant_scenario(i).validate_until("", cancel)?;
        notes_of[i] = system.notes();
        let result = simulate(&system, cancel).map_err(|error| CompareError::Simulation {
            label: doc.variants[i].label.clone(),
            error,
        })?;
        Ok((system, result))
    };
    let answer = |i: usize, system: &System, result: &SimulationResult, baseline| {
        let c0 = system.cg.into();
        let differences = differences(result, baseline, &c0, doc.window);
        let peaks = Peaks {
            rate: peak(&result.rates),
            slosh_displacement: result.slosh.iter().map(|s| peak(&s.displacement)).collect(),
            slosh_moment: result
                .slosh
                .iter()
                .map(|s| peak(&moments_about(&c0, s)))
                .collect(),
        };
        VariantAnswer {
            label: doc.variants[i].label.clone(),
            baseline: i == base,
            model: system.variant.to_string(),
            terms: system.terms.iter().map(|t| t.name().to_string()).collect(),
            formulation: system.formulation,
            score: differences.score(),
            differences,
            peaks,
            result: None,
        }
    };
    let kept = |mut result: SimulationResult| {
        results.then(|| {
            if every > 1 {
                downsample(&mut result, every);
            }
            result.name = doc.scenario.name.clone();
            result
        })
    };
    let (base_system, baseline) = run(base)?;
    let mut slots: Vec<Option<VariantAnswer>> = (0..doc.variants.len()).map(|_| None).collect();
    for i in (0..doc.variants.len()).filter(|&i| i != base) {
        let (system, result) = run(i)?;
        let mut a = answer(i, &system, &result, &baseline);
        a.result = kept(result);
        slots[i] = Some(a);
    }
    let mut a = answer(base, &base_system, &baseline, &baseline);
    a.result = kept(baseline);
    slots[base] = Some(a);
    let variants: Vec<VariantAnswer> = slots.into_iter().flatten().collect();
    let mut ranking: Vec<&VariantAnswer> = variants.iter().filter(|v| !v.baseline).collect();
    ranking.sort_by(|a, b| b.score.total_cmp(&a.score));
    let ranking = ranking.iter().map(|v| v.label.clone()).collect();
    let mut notes: Vec<String> = Vec::new();
    for note in notes_of.into_iter().flatten() {
        if !notes.contains(&note) {
            notes.push(note);
        }
    }
    Ok(crate::document::finite::checked(CompareAnswer {
        baseline: doc.variants[base].label.clone(),
        variants,
        ranking,
        notes,
    })?)
}

/// Parses, validates and runs a compare document.
///
/// The bundled pitch-over with the Coriolis term switched off against the full model: the
/// baseline scores zero against itself, the term matters on a fast manoeuvre, and the variant's
/// term list says which one is off.
///
/// ```
/// let doc = format!(
///     r#"{{"scenario": {}, "variants": [{{"label": "full"}},
///         {{"label": "no coriolis", "model": {{"terms": {{"coriolis": false}}}}}}],
///         "output": {{"results": false}}}}"#,
///     eom_core::bundled::LANDER_PITCHOVER
/// );
/// let answer = eom_core::compare_json(&doc, None)?;
/// assert_eq!(answer.baseline, "full");
/// assert_eq!(answer.ranking, ["no coriolis"]);
/// let (full, ablated) = (&answer.variants[0], &answer.variants[1]);
/// assert_eq!(full.score, 0.0);
/// assert!(ablated.score > 1e-6, "{}", ablated.score);
/// assert!(full.terms.iter().any(|t| t == "coriolis"));
/// assert!(!ablated.terms.iter().any(|t| t == "coriolis"));
/// # Ok::<(), eom_core::analysis::compare::CompareError>(())
/// ```
pub fn compare_json(
    json: &str,
    cancel: Option<&AtomicBool>,
) -> Result<CompareAnswer, CompareError> {
    compare(&CompareDocument::from_json(json)?, cancel)
}

/// The ablation of a scenario: the full model, then every fidelity term switched off alone —
/// all but the structural `relative` (the mass's own inertia) and `slosh_reaction` (which takes
/// the slosh masses out of the vehicle altogether). A rotating-frame term is switched off in the
/// slosh equations (`no euler`, the launch-vehicle practice) and, in a second row, everywhere
/// (`no euler anywhere`: its reaction in the vehicle equations too). Returns the compare document
/// (results left out).
pub fn ablation(scenario: &Scenario) -> CompareDocument {
    use crate::eom::slosh::Term;
    let variant = |label: String, off: &[&str]| CompareVariant {
        label,
        baseline: false,
        model: Some(ModelOptions {
            variant: Some("full".into()),
            terms: off.iter().map(|t| (t.to_string(), false)).collect(),
            ..ModelOptions::default()
        }),
        analogy: None,
        formulation: None,
    };
    let mut variants = vec![CompareVariant {
        baseline: true,
        ..variant("full".into(), &[])
    }];
    for term in Term::ALL {
        if matches!(term, Term::Relative | Term::SloshReaction) {
            continue;
        }
        variants.push(match term.info().part_of {
            Some(base) => variant(format!("no {base} anywhere"), &[base, term.name()]),
            None => variant(format!("no {}", term.name()), &[term.name()]),
        });
    }
    CompareDocument {
        scenario: scenario.clone(),
        variants,
        output: Some(CompareOutput {
            results: false,
            interval: None,
        }),
        window: None,
    }
}

#[cfg(test)]
mod tests {
    use super::rotation_angle;

    /// A rotation by `angle` about the unit axis `n`.
    fn about(n: [f64; 3], angle: f64) -> [f64; 4] {
        let (s, c) = (angle / 2.0).sin_cos();
        [c, s * n[0], s * n[1], s * n[2]]
    }

    /// The angle between two attitudes is the rotation taking one to the other: exactly zero
    /// for one attitude (the baseline of a comparison against itself), the rotation's own angle
    /// at every size up to π, and blind to the sign of a quaternion.
    #[test]
    fn the_angle_between_attitudes_is_the_rotation_between_them() {
        let a = about([0.36, 0.48, 0.8], 1.1);
        assert_eq!(rotation_angle(&a, &a), 0.0);
        assert_eq!(rotation_angle(&a, &a.map(|x| -x)), 0.0);
        let identity = [1.0, 0.0, 0.0, 0.0];
        for angle in [1e-9, 1e-3, 0.3, 2.0, 3.1] {
            let b = about([0.0, 0.6, -0.8], angle);
            let got = rotation_angle(&identity, &b);
            assert!(
                (got - angle).abs() <= 4e-16 * angle.max(1.0),
                "{angle}: {got}"
            );
            assert_eq!(got, rotation_angle(&b, &identity));
        }
        // Past π the shorter way round.
        let got = rotation_angle(&identity, &about([1.0, 0.0, 0.0], 4.0));
        assert!((got - (std::f64::consts::TAU - 4.0)).abs() < 1e-15, "{got}");
    }
}
