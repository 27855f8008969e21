//! What a campaign says about its runs: per scalar metric the moments, extremes and
//! percentiles; per time-history signal the percentile band at each instant of a fixed grid; per
//! metric a histogram.
//!
//! Percentiles are type 7 (Hyndman & Fan; numpy's default): linear interpolation between the
//! order statistics, `h = (n − 1) q`. Every value is computed from the runs in index order, so a
//! campaign's answer does not depend on how its runs were scheduled.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Statistics of one metric over the runs that measured it.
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
    #[serde(rename = "p99.865")]
    pub p99_865: f64,
}

/// The type-7 percentile `q` (0..1) of sorted values (at least one).
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * q;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// The statistics of a metric's values (at least one).
pub fn statistics(mut v: Vec<f64>) -> Statistics {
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

/// Bins of a metric's histogram.
pub const HISTOGRAM_BINS: usize = 20;

/// A metric's histogram over the runs: [`HISTOGRAM_BINS`] equal bins from its min to its max
/// (one bin of zero width when every run gave the same value).
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Histogram {
    /// Bin edges (one more than the counts).
    pub edges: Vec<f64>,
    /// Runs per bin (the last bin closed on the right).
    pub counts: Vec<usize>,
}

/// The histogram of values (at least one).
pub fn histogram(values: &[f64]) -> Histogram {
    let (lo, hi) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if hi <= lo {
        return Histogram {
            edges: vec![lo, hi],
            counts: vec![values.len()],
        };
    }
    let width = (hi - lo) / HISTOGRAM_BINS as f64;
    let mut counts = vec![0; HISTOGRAM_BINS];
    for &v in values {
        let bin = (((v - lo) / width) as usize).min(HISTOGRAM_BINS - 1);
        counts[bin] += 1;
    }
    Histogram {
        edges: (0..=HISTOGRAM_BINS)
            .map(|i| {
                if i == HISTOGRAM_BINS {
                    hi
                } else {
                    lo + i as f64 * width
                }
            })
            .collect(),
        counts,
    }
}

/// One signal's band over the runs, at each instant of the campaign's grid.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Envelope {
    /// The signal (`displacement/0`, `rate`, `attitude_error/1`, …; with `analogies`, prefixed
    /// by the analogy: `msd/displacement/0`).
    pub signal: String,
    /// Its unit.
    pub unit: String,
    /// The grid's instants (s).
    pub t: Vec<f64>,
    /// Runs that succeeded and make the band.
    pub count: usize,
    /// Per requested percentile (its name `p0.135`, `p50`, …): the value at each instant.
    pub percentiles: BTreeMap<String, Vec<f64>>,
    /// The first few successful runs in full (`output.overlay`), by index.
    pub runs: Vec<OverlaidRun>,
}

/// A run drawn over a band.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OverlaidRun {
    /// The run's index.
    pub index: usize,
    /// Its signal at each instant of the grid.
    pub values: Vec<f64>,
}

/// The name of percentile `q` (in percent) in an envelope: `p50`, `p0.135`, `p99.865`.
pub(crate) fn percentile_name(q: f64) -> String {
    format!("p{q}")
}

/// The envelope of `series` (one per successful run, in index order, each on the grid `t`) at
/// the percentiles `qs` (percent), with the first `overlay` runs kept.
pub fn envelope(
    signal: &str,
    unit: &str,
    t: &[f64],
    series: &[(usize, &[f64])],
    qs: &[f64],
    overlay: usize,
) -> Envelope {
    let mut bands: Vec<Vec<f64>> = vec![Vec::with_capacity(t.len()); qs.len()];
    let mut column = Vec::with_capacity(series.len());
    for g in 0..t.len() {
        column.clear();
        column.extend(series.iter().map(|(_, s)| s[g]));
        column.sort_by(f64::total_cmp);
        for (band, q) in bands.iter_mut().zip(qs) {
            band.push(if column.is_empty() {
                f64::NAN
            } else {
                percentile(&column, q / 100.0)
            });
        }
    }
    Envelope {
        signal: signal.to_string(),
        unit: unit.to_string(),
        t: t.to_vec(),
        count: series.len(),
        percentiles: qs.iter().map(|&q| percentile_name(q)).zip(bands).collect(),
        runs: series
            .iter()
            .take(overlay)
            .map(|(index, s)| OverlaidRun {
                index: *index,
                values: s.to_vec(),
            })
            .collect(),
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

    /// 0..=99 in 20 bins of 4.95: five values a bin; a constant metric is one bin.
    #[test]
    fn histograms_of_known_samples() {
        let values: Vec<f64> = (0..100).map(f64::from).collect();
        let h = histogram(&values);
        assert_eq!(h.counts, vec![5; 20]);
        assert_eq!((h.edges[0], h.edges[20]), (0.0, 99.0));
        assert_eq!(histogram(&[3.0, 3.0]).counts, vec![2]);
    }

    /// At each instant the band is the percentile of the runs' values there.
    #[test]
    fn an_envelope_is_the_percentile_at_each_instant() {
        let runs: Vec<Vec<f64>> = (0..11).map(|i| vec![i as f64, -(i as f64)]).collect();
        let series: Vec<(usize, &[f64])> =
            runs.iter().enumerate().map(|(i, r)| (i, &r[..])).collect();
        let e = envelope("rate", "rad/s", &[0.0, 1.0], &series, &[10.0, 50.0], 2);
        assert_eq!(e.percentiles["p10"], vec![1.0, -9.0]);
        assert_eq!(e.percentiles["p50"], vec![5.0, -5.0]);
        assert_eq!(e.runs.len(), 2);
        assert_eq!(e.runs[1].values, vec![1.0, -1.0]);
    }
}
