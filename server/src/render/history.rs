//! Time-history pictures of results (SVG): rates, attitude, with control the attitude error and
//! the gimbal angles, and each mode's slosh displacement, force and moment, on panels stacked
//! over one time axis.
//!
//! One result: every component of each quantity (`p`, `q`, `r`; `y`, `z`; …). Several (the
//! variants of a compare): one line per variant and quantity — the magnitude, so that the
//! variants can be told apart, or with [`Style::Components`] each signed component on its own
//! panel — with a legend. The attitude is the rotation angle from the
//! initial attitude, in degrees.

use eom_core::analysis::compare::CompareAnswer;
use eom_core::solve::simulate::SimulationResult;
use plotters::prelude::*;

/// One line of a panel.
struct Line {
    label: String,
    color: RGBColor,
    points: Vec<(f64, f64)>,
}

/// One panel: a title with its unit, and its lines.
struct Panel {
    title: String,
    lines: Vec<Line>,
}

/// Colours of components (or variants), in order.
pub(crate) const COLORS: [RGBColor; 12] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
    RGBColor(127, 127, 127),
    RGBColor(0, 0, 0),
    RGBColor(174, 199, 232),
];

/// Most points drawn of one line.
const MAX_POINTS: usize = 1000;

/// Variants per row of the shared legend of a multi-result picture.
const LEGEND_COLUMNS: usize = 4;

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Rotation angle (degrees) between two attitude quaternions.
fn angle_deg(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    eom_core::analysis::compare::rotation_angle(a, b).to_degrees()
}

/// How several results are drawn: each vector field's magnitude (one panel a field), or each
/// of its signed components (one panel a component; one result always shows its components).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Style {
    /// Magnitudes: the variants told apart at a glance.
    #[default]
    Magnitudes,
    /// Signed components: which way each variant differs (a lateral slosh force hidden under
    /// the axial weight of the mass in `|F|`).
    Components,
}

/// A panel title's name for mode `j` of `r`: its label, or `slosh j`.
fn mode_name(r: &SimulationResult, j: usize) -> String {
    match r.slosh[j].label.as_str() {
        "" => format!("slosh {j}"),
        label => label.to_string(),
    }
}

/// The panels of one or more results, labelled by `labels`.
fn panels(results: &[(&str, &SimulationResult)], style: Style) -> Vec<Panel> {
    let single = results.len() == 1;
    let split = !single && style == Style::Components;
    let mut out = Vec::new();
    // A panel of a per-sample vector field, titled `quantity (unit)`: components for one
    // result, magnitudes for several (or one panel a component, with `Style::Components`).
    let which = if single || split { "" } else { " (magnitude)" };
    let mut vector_panel = |quantity: String,
                            unit: &str,
                            get: &dyn Fn(&SimulationResult, usize) -> Vec<f64>,
                            components: &[&str]| {
        if split {
            for (c, name) in components.iter().enumerate() {
                let lines = results
                    .iter()
                    .enumerate()
                    .map(|(v, (label, r))| Line {
                        label: label.to_string(),
                        color: COLORS[v % COLORS.len()],
                        points: (0..r.t.len()).map(|k| (r.t[k], get(r, k)[c])).collect(),
                    })
                    .collect();
                let title = if components.len() > 1 {
                    format!("{quantity}, {name} ({unit})")
                } else {
                    format!("{quantity} ({unit})")
                };
                out.push(Panel { title, lines });
            }
            return;
        }
        let mut lines = Vec::new();
        for (v, (label, r)) in results.iter().enumerate() {
            if single {
                for (c, name) in components.iter().enumerate() {
                    lines.push(Line {
                        label: name.to_string(),
                        color: COLORS[c % COLORS.len()],
                        points: (0..r.t.len()).map(|k| (r.t[k], get(r, k)[c])).collect(),
                    });
                }
            } else {
                lines.push(Line {
                    label: label.to_string(),
                    color: COLORS[v % COLORS.len()],
                    points: (0..r.t.len()).map(|k| (r.t[k], norm(&get(r, k)))).collect(),
                });
            }
        }
        // A one-component field is its own magnitude.
        let which = if components.len() > 1 { which } else { "" };
        out.push(Panel {
            title: format!("{quantity}{which} ({unit})"),
            lines,
        });
    };
    vector_panel(
        "rates".into(),
        "rad/s",
        &|r, k| r.rates[k].to_vec(),
        &["p", "q", "r"],
    );
    vector_panel(
        "attitude: rotation from the initial attitude".into(),
        "deg",
        &|r, k| vec![angle_deg(&r.attitude[0], &r.attitude[k])],
        &["angle"],
    );
    // Closed loop: what the controller sees and does.
    if results
        .iter()
        .all(|(_, r)| r.attitude_error.len() == r.t.len())
    {
        vector_panel(
            "attitude error θ".into(),
            "rad",
            &|r, k| r.attitude_error[k].to_vec(),
            &["roll", "pitch", "yaw"],
        );
    }
    if results.iter().all(|(_, r)| r.gimbal.len() == r.t.len()) {
        vector_panel(
            "gimbal angle".into(),
            "rad",
            &|r, k| r.gimbal[k].to_vec(),
            &["pitch", "yaw"],
        );
    }
    let modes = results
        .iter()
        .map(|(_, r)| r.slosh.len())
        .min()
        .unwrap_or(0);
    for j in 0..modes {
        let mode = mode_name(results[0].1, j);
        vector_panel(
            format!("{mode}: displacement"),
            "m",
            &|r, k| r.slosh[j].displacement[k].to_vec(),
            &["y", "z"],
        );
        if results.iter().all(|(_, r)| !r.slosh[j].force.is_empty()) {
            vector_panel(
                format!("{mode}: force on the vehicle"),
                "N",
                &|r, k| r.slosh[j].force[k].to_vec(),
                &["x", "y", "z"],
            );
            vector_panel(
                format!("{mode}: moment on the vehicle about O"),
                "N·m",
                &|r, k| r.slosh[j].moment[k].to_vec(),
                &["x", "y", "z"],
            );
        }
    }
    out
}

/// Draws the time histories of `results` (label, result) as one SVG document.
pub fn history_svg(results: &[(&str, &SimulationResult)], style: Style) -> Result<String, String> {
    if results.is_empty() || results.iter().any(|(_, r)| r.t.is_empty()) {
        return Err("no samples to draw".into());
    }
    let panels = panels(results, style);
    let height = 40 + legend_height(results.len()) + 170 * panels.len() as u32;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1000, height)).into_drawing_area();
        draw(&root, results, &panels).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// Draws a compare answer's variants overlaid, one legend entry a variant. The answer must carry
/// its results (`"output": {"results": true}`); the error says so otherwise.
pub fn compare_svg(answer: &CompareAnswer, style: Style) -> Result<String, String> {
    let results: Vec<(&str, &SimulationResult)> = answer
        .variants
        .iter()
        .filter_map(|v| v.result.as_ref().map(|r| (v.label.as_str(), r)))
        .collect();
    if results.is_empty() {
        return Err(
            "the compare answer carries no results: run it with \"output\": {\"results\": true}"
                .into(),
        );
    }
    history_svg(&results, style)
}

/// Height of the shared legend (several results only: one result's panels carry their own).
fn legend_height(results: usize) -> u32 {
    if results > 1 {
        (22 * results.div_ceil(LEGEND_COLUMNS)) as u32 + 8
    } else {
        0
    }
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    results: &[(&str, &SimulationResult)],
    panels: &[Panel],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let name = results[0].1.name.as_deref().unwrap_or("result");
    let (title, rest) = root.split_vertically(40);
    title.draw(&Text::new(
        format!("{name}: time histories"),
        (12, 12),
        ("sans-serif", 18).into_font(),
    ))?;
    // Several results: one legend for all panels, a colour per variant.
    let (legend, body) = rest.split_vertically(legend_height(results.len()));
    if results.len() > 1 {
        for (v, (label, _)) in results.iter().enumerate() {
            let (col, row) = ((v % LEGEND_COLUMNS) as i32, (v / LEGEND_COLUMNS) as i32);
            let (x, y) = (90 + 230 * col, 10 + 22 * row);
            let color = COLORS[v % COLORS.len()];
            legend.draw(&PathElement::new(
                vec![(x, y), (x + 24, y)],
                color.stroke_width(3),
            ))?;
            legend.draw(&Text::new(
                label.to_string(),
                (x + 30, y - 7),
                ("sans-serif", 13).into_font(),
            ))?;
        }
    }
    let t_end = results
        .iter()
        .map(|(_, r)| *r.t.last().unwrap_or(&0.0))
        .fold(0.0, f64::max)
        .max(1e-9);
    let areas = body.split_evenly((panels.len(), 1));
    for (area, panel) in areas.iter().zip(panels) {
        let (lo, hi) = panel
            .lines
            .iter()
            .flat_map(|l| l.points.iter().map(|p| p.1))
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
        let pad = 0.05 * (hi - lo).max(1e-12 + 1e-9 * hi.abs());
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 14))
            .margin(8)
            .x_label_area_size(34)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))?;
        chart.configure_mesh().x_desc("t (s)").draw()?;
        for line in &panel.lines {
            let color = line.color;
            // At most ~MAX_POINTS points a line: the picture stays small, and a 1000-px-wide
            // panel shows no more.
            let stride = line.points.len().div_ceil(MAX_POINTS).max(1);
            let last = line.points.len().saturating_sub(1);
            let points = line
                .points
                .iter()
                .enumerate()
                .filter(move |(k, _)| k % stride == 0 || *k == last)
                .map(|(_, p)| *p);
            chart
                .draw_series(LineSeries::new(points, color.stroke_width(1)))?
                .label(&line.label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
                });
        }
        if results.len() == 1 {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()?;
        }
    }
    Ok(())
}
