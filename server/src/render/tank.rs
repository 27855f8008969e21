//! The tank chart a WINSLOSH user expects (SVG): against the fill (volume fraction), the slosh
//! frequencies, the mass fractions (each mode's and the fixed part's), and the heights (spring
//! masses, hinges, fixed mass, liquid centre of mass, free surface).

use eom_core::analysis::tank::TankAnswer;
use plotters::prelude::*;

const COLORS: [RGBColor; 7] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(127, 127, 127),
];

struct Line {
    label: String,
    color: RGBColor,
    dashed: bool,
    points: Vec<(f64, f64)>,
}

/// Draws `answer` (its fills in the document's order, sorted here by fill) as an SVG document.
pub fn tank_svg(answer: &TankAnswer, title: &str) -> Result<String, String> {
    let mut fills: Vec<_> = answer.fills.iter().collect();
    fills.sort_by(|a, b| a.volume_fraction.total_cmp(&b.volume_fraction));
    let modes = fills.iter().map(|f| f.modes.len()).max().unwrap_or(0);
    let series = |f: &dyn Fn(&eom_core::model::tank::Analog) -> Option<f64>| -> Vec<(f64, f64)> {
        fills
            .iter()
            .filter_map(|a| f(a).map(|v| (a.volume_fraction, v)))
            .collect()
    };
    let mode_lines = |what: &str,
                      f: &dyn Fn(&eom_core::model::tank::AnalogMode) -> Option<f64>,
                      dashed: bool| {
        (0..modes)
            .map(|n| Line {
                label: format!("{what} {}", n + 1),
                color: COLORS[n % COLORS.len()],
                dashed,
                points: series(&|a| a.modes.get(n).and_then(f)),
            })
            .collect::<Vec<_>>()
    };
    let frequency = mode_lines("mode", &|m| Some(m.frequency), false);
    let mut mass = mode_lines("mode", &|m| Some(m.mass), false);
    for (line, n) in mass.iter_mut().zip(0..) {
        line.points = series(&|a| a.modes.get(n).map(|m| m.mass / a.liquid_mass));
    }
    mass.push(Line {
        label: "fixed".into(),
        color: COLORS[6],
        dashed: false,
        points: series(&|a| Some(a.fixed.mass / a.liquid_mass)),
    });
    let mut heights = mode_lines("spring", &|m| m.spring_height, false);
    heights.extend(mode_lines("hinge", &|m| m.hinge_height, true));
    heights.push(Line {
        label: "fixed mass".into(),
        color: COLORS[6],
        dashed: false,
        points: series(&|a| Some(a.fixed.height)),
    });
    heights.push(Line {
        label: "free surface".into(),
        color: BLACK,
        dashed: true,
        points: series(&|a| Some(a.height)),
    });
    let panels = [
        ("slosh frequency ω_n (rad/s)", frequency),
        ("mass fraction m_n / m_liquid", mass),
        ("height above the tank bottom (m)", heights),
    ];
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 900)).into_drawing_area();
        draw(&root, title, &panels).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    panels: &[(&str, Vec<Line>)],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let (head, body) = root.split_vertically(36);
    head.draw(&Text::new(
        title.to_string(),
        (12, 10),
        ("sans-serif", 18).into_font(),
    ))?;
    for (area, (caption, lines)) in body.split_evenly((panels.len(), 1)).iter().zip(panels) {
        let values = lines.iter().flat_map(|l| l.points.iter().map(|p| p.1));
        let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        let (lo, hi) = if lo.is_finite() {
            (lo.min(0.0), hi)
        } else {
            (0.0, 1.0)
        };
        let pad = 0.05 * (hi - lo).max(1e-9);
        let mut chart = ChartBuilder::on(area)
            .caption(*caption, ("sans-serif", 14))
            .margin(8)
            .x_label_area_size(34)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..1.0, lo..(hi + pad))?;
        chart
            .configure_mesh()
            .x_desc("fill (volume fraction)")
            .draw()?;
        for line in lines {
            let style = line.color.stroke_width(2);
            let points = line.points.clone();
            let series = if line.dashed {
                chart.draw_series(DashedLineSeries::new(points, 6, 4, style))?
            } else {
                chart.draw_series(LineSeries::new(points, style))?
            };
            let color = line.color;
            series.label(&line.label).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
            });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
    }
    Ok(())
}
