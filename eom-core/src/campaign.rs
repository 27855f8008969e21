//! Monte Carlo campaigns (CAMPAIGNS.md): one scenario, dispersions of any of its numbers by JSON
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
//! that stops — is counted with its reason, and the campaign goes on.
//!
//! Not built yet: sharding and merging, time-history envelopes, plots, the service's job API.

use crate::scenario::{FieldError, InvalidDocument, Problems, Scenario};
use crate::simulate::simulate;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;

/// Most runs in one campaign document.
pub const MAX_RUNS: usize = 1_000_000;

/// A campaign document.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignDocument {
    /// Any scenario (MODEL.md), with or without control.
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub scenario: Value,
    /// Number of runs (≥ 1).
    pub runs: usize,
    /// The seed: run `i` draws from it on stream `i`.
    pub seed: u64,
    /// What to disperse.
    #[serde(default)]
    pub dispersions: Vec<Dispersion>,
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
}

/// A normal distribution.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Normal {
    /// Mean.
    pub mean: f64,
    /// Standard deviation (≥ 0).
    pub sd: f64,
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
    pub sd: f64,
    /// Lower bound.
    pub low: f64,
    /// Upper bound (> low).
    pub high: f64,
}

/// The `output` section.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignOutput {
    /// Include the per-run list (default true).
    #[serde(default = "yes")]
    pub runs: bool,
}

fn yes() -> bool {
    true
}

/// One run of the answer.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunAnswer {
    /// Its index (its draws depend on the seed and this alone).
    pub index: usize,
    /// `ok` or `failed`.
    pub status: String,
    /// Why it failed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// The drawn value of each dispersed pointer.
    pub inputs: BTreeMap<String, f64>,
    /// Its scalar metrics (per-mode ones as `name/j`).
    pub metrics: BTreeMap<String, f64>,
}

/// Statistics of one metric over the runs that succeeded.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Statistics {
    /// Runs it was measured in.
    pub count: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1; 0 for one run).
    pub sd: f64,
    /// Smallest.
    pub min: f64,
    /// Largest.
    pub max: f64,
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// 99.865th percentile (one-sided 3σ).
    pub p99_865: f64,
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
    /// Each failure reason and how many runs it stopped.
    pub failure_reasons: BTreeMap<String, usize>,
}

impl crate::parse::Checked for CampaignDocument {
    fn problems(&self) -> Vec<FieldError> {
        self.validate().err().map(|e| e.errors).unwrap_or_default()
    }
}

impl CampaignDocument {
    /// Parses a campaign document strictly.
    pub fn from_json(json: &str) -> Result<Self, InvalidDocument> {
        crate::parse::parse_document(json)
    }

    /// Checks the document: the scenario as it stands, every pointer naming a number of it,
    /// each dispersion one well-formed distribution, the run count.
    pub fn validate(&self) -> Result<(), InvalidDocument> {
        let mut p = Problems::default();
        match serde_json::from_value::<Scenario>(self.scenario.clone()) {
            Ok(s) => {
                if let Err(e) = s.validate_at("/scenario") {
                    p.0.extend(e.errors);
                }
            }
            Err(e) => p.push("/scenario", format!("not a scenario: {e}")),
        }
        if !(1..=MAX_RUNS).contains(&self.runs) {
            p.push("/runs", format!("must be between 1 and {MAX_RUNS}"));
        }
        for (i, d) in self.dispersions.iter().enumerate() {
            let at = |f: &str| format!("/dispersions/{i}{f}");
            if !self
                .scenario
                .pointer(&d.pointer)
                .is_some_and(Value::is_number)
            {
                p.push(
                    at("/pointer"),
                    format!("`{}` names no number of the scenario", d.pointer),
                );
            }
            let given = [
                d.normal.is_some(),
                d.uniform.is_some(),
                d.truncated_normal.is_some(),
            ];
            if given.iter().filter(|g| **g).count() != 1 {
                p.push(
                    at(""),
                    "needs exactly one of `normal`, `uniform`, `truncated_normal`",
                );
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
                p.finite(&at("/truncated_normal/mean"), &[t.mean]);
                p.positive(&at("/truncated_normal/sd"), t.sd);
                if p.finite(&at("/truncated_normal"), &[t.low, t.high]) && t.low >= t.high {
                    p.push(at("/truncated_normal/high"), "must be above `low`");
                }
            }
        }
        p.into_result()
    }

    /// Run `index`'s draws, one per dispersion, from `(seed, index)` alone; `Err` if a truncated
    /// normal found no value in its interval (after 100 000 tries).
    pub fn draws(&self, index: usize) -> Result<Vec<f64>, String> {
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
                    Ok(n.mean + n.sd * gauss(&mut unit))
                } else if let Some(u) = d.uniform {
                    Ok(u.low + (u.high - u.low) * unit())
                } else if let Some(t) = d.truncated_normal {
                    (0..100_000)
                        .map(|_| t.mean + t.sd * gauss(&mut unit))
                        .find(|v| (t.low..=t.high).contains(v))
                        .ok_or_else(|| {
                            format!(
                                "no draw of the truncated normal of {} in [{}, {}]",
                                d.pointer, t.low, t.high
                            )
                        })
                } else {
                    Err("no distribution".into())
                }
            })
            .collect()
    }

    /// Runs the campaign on rayon's pool (validate first).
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
        range
            .into_par_iter()
            .map(|i| {
                let run = self.run_one(i);
                done();
                run
            })
            .collect()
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

    /// The answer of the campaign from its runs, in index order.
    pub fn answer(&self, runs: Vec<RunAnswer>) -> CampaignAnswer {
        let mut values: BTreeMap<String, Vec<f64>> = BTreeMap::new();
        let mut failure_reasons: BTreeMap<String, usize> = BTreeMap::new();
        for r in &runs {
            match &r.reason {
                Some(reason) => *failure_reasons.entry(reason.clone()).or_default() += 1,
                None => {
                    for (k, v) in &r.metrics {
                        values.entry(k.clone()).or_default().push(*v);
                    }
                }
            }
        }
        let statistics = values
            .into_iter()
            .map(|(k, v)| (k, statistics(v)))
            .collect();
        let keep = self.output.is_none_or(|o| o.runs);
        CampaignAnswer {
            failures: runs.iter().filter(|r| r.reason.is_some()).count(),
            runs: if keep { runs } else { Vec::new() },
            statistics,
            failure_reasons,
        }
    }

    /// Run `index`: its scenario with the draws put in, simulated; its metrics.
    fn run_one(&self, index: usize) -> RunAnswer {
        let mut answer = RunAnswer {
            index,
            status: "ok".into(),
            reason: None,
            inputs: BTreeMap::new(),
            metrics: BTreeMap::new(),
        };
        let outcome = self.draws(index).and_then(|draws| {
            let mut doc = self.scenario.clone();
            for (d, v) in self.dispersions.iter().zip(&draws) {
                answer.inputs.insert(d.pointer.clone(), *v);
                if let Some(slot) = doc.pointer_mut(&d.pointer) {
                    *slot = serde_json::Number::from_f64(*v)
                        .map(Value::Number)
                        .ok_or("a draw is not a finite number")?;
                }
            }
            let scenario: Scenario =
                serde_json::from_value(doc).map_err(|e| format!("invalid after its draws: {e}"))?;
            let system = scenario
                .validate()
                .map_err(|e| format!("invalid after its draws: {e}"))?;
            simulate(&system, None).map_err(|e| format!("simulation failed: {e}"))
        });
        match outcome {
            Ok(result) => {
                if let Some(summary) = &result.summary {
                    answer.metrics.insert("peak_rate".into(), summary.peak_rate);
                    for (j, p) in summary.peak_displacement.iter().enumerate() {
                        answer.metrics.insert(format!("peak_displacement/{j}"), *p);
                    }
                }
                let peak = |xs: &mut dyn Iterator<Item = f64>| xs.fold(0.0, f64::max);
                if !result.attitude_error.is_empty() {
                    let norms = &mut result
                        .attitude_error
                        .iter()
                        .map(|e| (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt());
                    answer
                        .metrics
                        .insert("peak_attitude_error".into(), peak(norms));
                }
                if !result.gimbal.is_empty() {
                    let angles = &mut result.gimbal.iter().map(|g| g[0].hypot(g[1]));
                    answer.metrics.insert("peak_gimbal".into(), peak(angles));
                }
            }
            Err(reason) => {
                answer.status = "failed".into();
                answer.reason = Some(reason);
            }
        }
        answer
    }
}

/// One shard's runs (`slosh monte-carlo --shard K/N`), with the campaign it is part of, for
/// [`merge`].
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CampaignPart {
    /// The whole campaign document.
    pub campaign: CampaignDocument,
    /// `[K, N]`: the K-th of N parts.
    pub shard: [usize; 2],
    /// The part's runs, in index order.
    pub runs: Vec<RunAnswer>,
}

/// The answer of a whole campaign from all of its parts, in any order: the same, to the bit,
/// as the campaign run on one machine. Parts of different campaigns, a part given twice or one
/// missing are refused.
pub fn merge(mut parts: Vec<CampaignPart>) -> Result<CampaignAnswer, String> {
    let Some(first) = parts.first() else {
        return Err("no parts to merge".into());
    };
    let (campaign, n) = (first.campaign.clone(), first.shard[1]);
    for (i, p) in parts.iter().enumerate() {
        if p.campaign != campaign {
            return Err(format!(
                "part {i} (shard {}/{}) is of another campaign than part 0",
                p.shard[0], p.shard[1]
            ));
        }
        if p.shard[1] != n {
            return Err(format!(
                "part {i} is shard {}/{}, the others are of {n} parts",
                p.shard[0], p.shard[1]
            ));
        }
    }
    parts.sort_by_key(|p| p.shard[0]);
    let shards: Vec<usize> = parts.iter().map(|p| p.shard[0]).collect();
    if shards != (0..n).collect::<Vec<_>>() {
        return Err(format!(
            "the parts are shards {shards:?} of {n}: each of 0..{n} once is needed"
        ));
    }
    let runs: Vec<RunAnswer> = parts.into_iter().flat_map(|p| p.runs).collect();
    if runs.iter().enumerate().any(|(i, r)| r.index != i) || runs.len() != campaign.runs {
        return Err("the parts' runs do not cover the campaign's runs once each".into());
    }
    Ok(campaign.answer(runs))
}

/// The type-7 percentile `q` (0..1) of sorted values.
fn percentile(sorted: &[f64], q: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * q;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// The statistics of a metric's values (at least one).
fn statistics(mut v: Vec<f64>) -> Statistics {
    let n = v.len();
    v.sort_by(f64::total_cmp);
    let mean = v.iter().sum::<f64>() / n as f64;
    let sd = if n > 1 {
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    Statistics {
        count: n,
        mean,
        sd,
        min: v[0],
        max: v[n - 1],
        p50: percentile(&v, 0.5),
        p99: percentile(&v, 0.99),
        p99_865: percentile(&v, 0.99865),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The percentiles of 1..=101 are the values themselves at their ranks (type 7), and the
    /// statistics of a hand-checked sample are exact.
    #[test]
    fn statistics_of_known_samples() {
        let s = statistics((1..=101).map(f64::from).collect());
        assert_eq!((s.min, s.max, s.p50, s.p99), (1.0, 101.0, 51.0, 100.0));
        assert!((s.p99_865 - 100.865).abs() < 1e-12);
        let s = statistics(vec![2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert_eq!(s.mean, 5.0);
        assert!((s.sd - (32.0f64 / 7.0).sqrt()).abs() < 1e-15);
        assert_eq!(s.p50, 4.5);
    }
}
