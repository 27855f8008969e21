//! The picture of a campaign (SVG): per envelope signal the percentile band over time with the
//! median and a few runs overlaid, then per peak metric its histogram over the runs — the
//! figures an analyst puts beside GLASS's. With `analogies` each row has one column per analogy,
//! on one scale, so MSD and pendulum sit side by side.

use eom_core::analysis::campaign::{CampaignAnswer, Envelope, Histogram};
use plotters::prelude::*;

// Every colour is opaque: an element with an opacity is composited on its own surface by
// rasterisers (librsvg, browsers), which made a campaign's figure take tens of seconds to draw.
/// The band, a light blue (31, 119, 180 at a quarter over white).
const BAND: RGBColor = RGBColor(199, 221, 236);
const BAND_EDGE: RGBColor = RGBColor(31, 119, 180);
const MEDIAN: RGBColor = RGBColor(8, 48, 107);
/// Overlaid runs: darker when a few, lighter when many.
const RUNS: RGBColor = RGBColor(120, 120, 120);
const RUNS_MANY: RGBColor = RGBColor(165, 165, 165);
/// Histogram bars (214, 39, 40 at 0.6 over white).
const BARS: RGBColor = RGBColor(230, 125, 126);
/// The grid, as plotters' default bold lines look (black at 0.2 over white).
const GRID: RGBColor = RGBColor(204, 204, 204);
/// Height of one row of panels (px).
const ROW: u32 = 230;

/// The arms of an answer (the analogy prefixes of its envelopes and metrics; `""` for none),
/// in the order the campaign listed them.
fn arms(answer: &CampaignAnswer) -> Vec<String> {
    let mut arms: Vec<String> = Vec::new();
    let prefixed = |name: &str| {
        name.split_once('/')
            .filter(|(a, _)| a.starts_with("msd") || a.starts_with("pendulum"))
            .map(|(a, _)| a.to_string())
    };
    for name in answer
        .envelopes
        .iter()
        .map(|e| e.signal.as_str())
        .chain(answer.histograms.keys().map(String::as_str))
    {
        let arm = prefixed(name).unwrap_or_default();
        if !arms.contains(&arm) {
            arms.push(arm);
        }
    }
    if arms.is_empty() {
        arms.push(String::new());
    }
    arms
}

/// `name` without its arm's prefix.
fn unprefixed<'a>(name: &'a str, arm: &str) -> &'a str {
    if arm.is_empty() {
        name
    } else {
        name.strip_prefix(arm)
            .and_then(|r| r.strip_prefix('/'))
            .unwrap_or(name)
    }
}

/// The rows of the picture: envelope signals, then histogram metrics, each with its cell per
/// arm (`None` where an arm lacks it).
struct Rows<'a> {
    envelopes: Vec<(String, Vec<Option<&'a Envelope>>)>,
    histograms: Vec<(String, Vec<Option<&'a Histogram>>)>,
}

fn rows<'a>(answer: &'a CampaignAnswer, arms: &[String]) -> Rows<'a> {
    let mut envelopes: Vec<(String, Vec<Option<&Envelope>>)> = Vec::new();
    for (a, arm) in arms.iter().enumerate() {
        for e in answer
            .envelopes
            .iter()
            .filter(|e| arm.is_empty() || e.signal.starts_with(&format!("{arm}/")))
        {
            let name = unprefixed(&e.signal, arm).to_string();
            let at = match envelopes.iter().position(|(n, _)| *n == name) {
                Some(i) => i,
                None => {
                    envelopes.push((name, vec![None; arms.len()]));
                    envelopes.len() - 1
                }
            };
            envelopes[at].1[a] = Some(e);
        }
    }
    let mut histograms: Vec<(String, Vec<Option<&Histogram>>)> = Vec::new();
    for (a, arm) in arms.iter().enumerate() {
        for (key, h) in answer.histograms.iter().filter(|(k, _)| {
            (arm.is_empty() || k.starts_with(&format!("{arm}/")))
                && unprefixed(k, arm).starts_with("peak_")
        }) {
            let name = unprefixed(key, arm).to_string();
            let at = match histograms.iter().position(|(n, _)| *n == name) {
                Some(i) => i,
                None => {
                    histograms.push((name, vec![None; arms.len()]));
                    histograms.len() - 1
                }
            };
            histograms[at].1[a] = Some(h);
        }
    }
    Rows {
        envelopes,
        histograms,
    }
}

/// Draws a campaign's answer as one SVG document; an error when it has neither envelopes nor
/// metrics.
pub fn campaign_svg(answer: &CampaignAnswer, title: &str) -> Result<String, String> {
    let arms = arms(answer);
    let rows = rows(answer, &arms);
    let count = rows.envelopes.len() + rows.histograms.len();
    if count == 0 {
        return Err("the campaign's answer has no envelopes or metrics to draw".into());
    }
    let width = 560 * arms.len().max(1) as u32 + 40;
    let height = 50 + ROW * count as u32;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        draw(&root, answer, &arms, &rows, title).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// A metric or signal name for a caption, a mode's index replaced by the mode's label:
/// `peak_displacement/2` → `peak_displacement of oxidiser mode 1`.
fn named(name: &str, labels: &[String]) -> String {
    let parts: Vec<&str> = name.split('/').collect();
    match parts.as_slice() {
        [
            base @ ("displacement" | "peak_displacement" | "settled_amplitude"),
            j,
            rest @ ..,
        ] if j.parse::<usize>().is_ok() => {
            let j: usize = j.parse().unwrap_or(0);
            let mode = labels
                .get(j)
                .filter(|l| !l.is_empty())
                .cloned()
                .unwrap_or_else(|| format!("mode {j}"));
            let mut out = format!("{base} of {mode}");
            for r in rest {
                out.push_str(&format!(" ({r})"));
            }
            out
        }
        _ => name.to_string(),
    }
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = 0.05 * (hi - lo).max(1e-12 + 1e-9 * hi.abs());
    (lo - pad, hi + pad)
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    answer: &CampaignAnswer,
    arms: &[String],
    rows: &Rows<'_>,
    title: &str,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let (head, body) = root.split_vertically(50);
    let runs = answer
        .statistics
        .values()
        .map(|s| s.count)
        .max()
        .unwrap_or(0);
    head.draw(&Text::new(
        format!("{title}: {runs} runs, {} failed", answer.failures),
        (12, 6),
        ("sans-serif", 18).into_font(),
    ))?;
    let bands = answer
        .envelopes
        .first()
        .map(|e| {
            let mut qs: Vec<&str> = e.percentiles.keys().map(String::as_str).collect();
            qs.sort_by(|a, b| {
                let v = |k: &str| k[1..].parse::<f64>().unwrap_or(0.0);
                v(a).total_cmp(&v(b))
            });
            match (qs.first(), qs.last()) {
                (Some(l), Some(h)) if l != h => format!(
                    "over time: the band {l} to {h} (light blue, its edges blue), p50 (dark blue), runs (grey); "
                ),
                _ => String::new(),
            }
        })
        .unwrap_or_default();
    head.draw(&Text::new(
        format!("{bands}histograms: runs per bin"),
        (12, 30),
        ("sans-serif", 13).into_font(),
    ))?;
    let count = rows.envelopes.len() + rows.histograms.len();
    let cells = body.split_evenly((count, arms.len()));
    let label = |arm: &str, name: &str| {
        let name = named(name, &answer.mode_labels);
        if arm.is_empty() {
            name
        } else {
            format!("{arm}: {name}")
        }
    };
    for (r, (name, row)) in rows.envelopes.iter().enumerate() {
        let (lo, hi) = range(row.iter().flatten().flat_map(|e| {
            e.percentiles
                .values()
                .flatten()
                .chain(e.runs.iter().flat_map(|r| &r.values))
                .copied()
        }));
        let t_end = row
            .iter()
            .flatten()
            .filter_map(|e| e.t.last().copied())
            .fold(1e-9, f64::max);
        for (a, cell) in row.iter().enumerate() {
            let Some(e) = cell else { continue };
            let area = &cells[r * arms.len() + a];
            // What the band and lines are is said once, in the figure's title: a legend box
            // would cover data.
            let overlaid = match e.runs.len() {
                0 => String::new(),
                n if n == e.count => ", every run drawn".into(),
                n => format!(", {n} drawn"),
            };
            let mut chart = ChartBuilder::on(area)
                .caption(
                    format!("{} ({} runs{overlaid})", label(&arms[a], name), e.count),
                    ("sans-serif", 13),
                )
                .margin(8)
                .x_label_area_size(34)
                .y_label_area_size(70)
                .build_cartesian_2d(0.0..t_end, lo..hi)?;
            chart
                .configure_mesh()
                .max_light_lines(0)
                .bold_line_style(GRID)
                .x_desc("t (s)")
                .y_desc(e.unit.as_str())
                .draw()?;
            // The band: the lowest to the highest requested percentile.
            let mut bands: Vec<(f64, &Vec<f64>)> = e
                .percentiles
                .iter()
                .filter_map(|(k, v)| Some((k.strip_prefix('p')?.parse::<f64>().ok()?, v)))
                .collect();
            bands.sort_by(|x, y| x.0.total_cmp(&y.0));
            // The band, the runs over it (lighter when there are many: a cloud), the median on
            // top.
            if let (Some(low), Some(high)) = (bands.first(), bands.last()) {
                let mut outline: Vec<(f64, f64)> =
                    e.t.iter().copied().zip(high.1.iter().copied()).collect();
                outline.extend(e.t.iter().copied().zip(low.1.iter().copied()).rev());
                chart.draw_series(std::iter::once(Polygon::new(outline, BAND.filled())))?;
            }
            let grey = if e.runs.len() > 20 { RUNS_MANY } else { RUNS };
            for run in &e.runs {
                chart.draw_series(LineSeries::new(
                    e.t.iter().copied().zip(run.values.iter().copied()),
                    grey.stroke_width(1),
                ))?;
            }
            // The band's edges over the runs, so that it shows through a cloud of them.
            for edge in [bands.first(), bands.last()].into_iter().flatten() {
                chart.draw_series(LineSeries::new(
                    e.t.iter().copied().zip(edge.1.iter().copied()),
                    BAND_EDGE.stroke_width(1),
                ))?;
            }
            if let Some((_, median)) = bands.iter().find(|(q, _)| *q == 50.0) {
                chart.draw_series(LineSeries::new(
                    e.t.iter().copied().zip(median.iter().copied()),
                    MEDIAN.stroke_width(2),
                ))?;
            }
        }
    }
    let offset = rows.envelopes.len();
    for (r, (name, row)) in rows.histograms.iter().enumerate() {
        let (lo, hi) = range(row.iter().flatten().flat_map(|h| h.edges.iter().copied()));
        let top = row
            .iter()
            .flatten()
            .flat_map(|h| h.counts.iter().copied())
            .max()
            .unwrap_or(1)
            .max(1);
        let unit = eom_core::analysis::campaign::signals::metric_unit(name);
        let x_desc = if unit.is_empty() {
            String::new()
        } else {
            format!("{} ({unit})", name.split('/').next().unwrap_or(name))
        };
        for (a, cell) in row.iter().enumerate() {
            let Some(h) = cell else { continue };
            let area = &cells[(offset + r) * arms.len() + a];
            let mut chart = ChartBuilder::on(area)
                .caption(
                    format!("{}: runs per bin", label(&arms[a], name)),
                    ("sans-serif", 14),
                )
                .margin(8)
                .x_label_area_size(34)
                .y_label_area_size(70)
                .build_cartesian_2d(lo..hi, 0.0..top as f64 * 1.1)?;
            // Counts are whole: at most ten labels, each on a whole number of runs.
            let step = top.div_ceil(10).max(1);
            chart
                .configure_mesh()
                .max_light_lines(0)
                .bold_line_style(GRID)
                .y_labels(top / step + 2)
                .y_label_formatter(&|v| {
                    let n = v.round();
                    if (v - n).abs() < 1e-9 && (n as usize).is_multiple_of(step) {
                        format!("{n:.0}")
                    } else {
                        String::new()
                    }
                })
                .x_desc(x_desc.as_str())
                .y_desc("runs")
                .draw()?;
            let width = (hi - lo) / 200.0;
            chart.draw_series(h.counts.iter().enumerate().map(|(i, &c)| {
                let (x0, x1) = (h.edges[i], h.edges[i + 1].max(h.edges[i] + width));
                Rectangle::new([(x0, 0.0), (x1, c as f64)], BARS.filled())
            }))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::named;

    #[test]
    fn mode_indices_are_named_by_their_labels() {
        let labels = vec!["slosh 0".to_string(), "oxidiser mode 1".to_string()];
        assert_eq!(
            named("peak_displacement/1", &labels),
            "peak_displacement of oxidiser mode 1"
        );
        assert_eq!(
            named("displacement/0/z", &labels),
            "displacement of slosh 0 (z)"
        );
        // A rate's index is an axis, not a mode.
        assert_eq!(named("rates/1", &labels), "rates/1");
        assert_eq!(named("peak_rate", &labels), "peak_rate");
        assert_eq!(named("displacement/5", &labels), "displacement of mode 5");
    }
}
