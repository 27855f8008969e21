//! The picture of a campaign (SVG): per envelope signal the percentile band over time with the
//! median and a few runs overlaid, then per peak metric its histogram over the runs — the
//! figures an analyst puts beside GLASS's. With `analogies` each row has one column per analogy,
//! on one scale, so MSD and pendulum sit side by side.

use eom_core::campaign::{CampaignAnswer, Envelope, Histogram};
use plotters::prelude::*;

const BAND: RGBColor = RGBColor(31, 119, 180);
const MEDIAN: RGBColor = RGBColor(8, 48, 107);
const RUNS: RGBColor = RGBColor(120, 120, 120);
const BARS: RGBColor = RGBColor(214, 39, 40);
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
        (12, 12),
        ("sans-serif", 18).into_font(),
    ))?;
    let count = rows.envelopes.len() + rows.histograms.len();
    let cells = body.split_evenly((count, arms.len()));
    let label = |arm: &str, name: &str| {
        if arm.is_empty() {
            name.to_string()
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
            let mut chart = ChartBuilder::on(area)
                .caption(
                    format!("{} ({}), {} runs", label(&arms[a], name), e.unit, e.count),
                    ("sans-serif", 14),
                )
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(70)
                .build_cartesian_2d(0.0..t_end, lo..hi)?;
            chart.configure_mesh().x_desc("t (s)").draw()?;
            // The band: the lowest to the highest requested percentile.
            let mut bands: Vec<(f64, &Vec<f64>)> = e
                .percentiles
                .iter()
                .filter_map(|(k, v)| Some((k.strip_prefix('p')?.parse::<f64>().ok()?, v)))
                .collect();
            bands.sort_by(|x, y| x.0.total_cmp(&y.0));
            if let (Some(low), Some(high)) = (bands.first(), bands.last()) {
                let mut outline: Vec<(f64, f64)> =
                    e.t.iter().copied().zip(high.1.iter().copied()).collect();
                outline.extend(e.t.iter().copied().zip(low.1.iter().copied()).rev());
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        outline,
                        BAND.mix(0.25).filled(),
                    )))?
                    .label(format!("p{}–p{}", low.0, high.0))
                    .legend(|(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 16, y + 5)], BAND.mix(0.25).filled())
                    });
            }
            for run in &e.runs {
                chart.draw_series(LineSeries::new(
                    e.t.iter().copied().zip(run.values.iter().copied()),
                    RUNS.mix(0.7).stroke_width(1),
                ))?;
            }
            if let Some((q, median)) = bands.iter().find(|(q, _)| *q == 50.0) {
                chart
                    .draw_series(LineSeries::new(
                        e.t.iter().copied().zip(median.iter().copied()),
                        MEDIAN.stroke_width(2),
                    ))?
                    .label(format!("p{q}"))
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 16, y)], MEDIAN.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()?;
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
            .unwrap_or(1) as f64;
        for (a, cell) in row.iter().enumerate() {
            let Some(h) = cell else { continue };
            let area = &cells[(offset + r) * arms.len() + a];
            let mut chart = ChartBuilder::on(area)
                .caption(
                    format!("{}: runs per bin", label(&arms[a], name)),
                    ("sans-serif", 14),
                )
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(70)
                .build_cartesian_2d(lo..hi, 0.0..top * 1.1)?;
            chart.configure_mesh().draw()?;
            let width = (hi - lo) / 200.0;
            chart.draw_series(h.counts.iter().enumerate().map(|(i, &c)| {
                let (x0, x1) = (h.edges[i], h.edges[i + 1].max(h.edges[i] + width));
                Rectangle::new([(x0, 0.0), (x1, c as f64)], BARS.mix(0.6).filled())
            }))?;
        }
    }
    Ok(())
}
