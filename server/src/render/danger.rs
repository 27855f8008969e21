//! The danger-zone picture: the vehicle axis with the CG, the centre of percussion, the gimbal,
//! each mode's zones and station, and the numerical sweep's growth rate below it (SVG).

use eom_core::analysis::danger::DangerZoneAnswer;
use plotters::prelude::*;

/// Draws `answer` as an SVG document.
pub fn danger_zone_svg(answer: &DangerZoneAnswer) -> Result<String, String> {
    let mut svg = String::new();
    {
        let height = if answer.burn.is_some() { 960 } else { 620 };
        let root = SVGBackend::with_string(&mut svg, (900, height)).into_drawing_area();
        let (zone, burn) = root.split_vertically(620);
        draw(&zone, answer).map_err(|e| e.to_string())?;
        if let Some(points) = &answer.burn {
            let labels: Vec<&str> = answer.modes.iter().map(|m| m.label.as_str()).collect();
            draw_burn(&burn, points, &labels).map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    a: &DangerZoneAnswer,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let (top, bottom) = root.split_vertically(360);
    // Station range: everything of interest, with a margin.
    let mut xs = vec![-a.gimbal_distance, 0.0, a.centre_of_percussion];
    for m in &a.modes {
        xs.extend([
            m.station,
            m.hinge_station,
            m.k3_extended[0],
            m.k3_extended[1],
            m.pendulum_hinge[0],
            m.pendulum_hinge[1],
        ]);
    }
    xs.extend(a.sweep.max_real_part.iter().map(|p| p[0]));
    let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let pad = 0.05 * (hi - lo).max(1e-3);
    let (lo, hi) = (lo - pad, hi + pad);
    let rows = a.modes.len() as f64;

    let mut chart = ChartBuilder::on(&top)
        .caption(
            format!(
                "slosh danger zone ({:?} plane): m_T = {:.0} kg, I = {:.0} kg m², l_g = {:.2} m, k3 = {:.3} m/s²",
                a.plane, a.mass, a.inertia, a.gimbal_distance, a.axial_acceleration
            ),
            ("sans-serif", 16),
        )
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(70)
        .build_cartesian_2d(lo..hi, -1.0..rows + 0.6)?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(0)
        .x_desc("station: distance forward of the composite CG along the thrust axis (m)")
        .draw()?;
    // The vehicle axis with CG, centre of percussion and gimbal.
    chart.draw_series(LineSeries::new(
        [(lo, -0.5), (hi, -0.5)],
        BLACK.stroke_width(2),
    ))?;
    let marker = |x: f64, label: &str, color: RGBColor| {
        (
            PathElement::new(vec![(x, -0.9), (x, rows + 0.4)], color.stroke_width(1)),
            Text::new(
                label.to_string(),
                (x, -0.85),
                ("sans-serif", 13).into_font().color(&color),
            ),
        )
    };
    for (x, label, color) in [
        (0.0, "CG", BLACK),
        (
            a.centre_of_percussion,
            "centre of percussion",
            RGBColor(160, 0, 0),
        ),
        (-a.gimbal_distance, "gimbal", RGBColor(0, 0, 160)),
    ] {
        let (line, text) = marker(x, label, color);
        chart.draw_series([line])?;
        chart.draw_series([text])?;
    }
    for (j, m) in a.modes.iter().enumerate() {
        let y = j as f64 + 0.5;
        let band = |r: [f64; 2], centre: f64, dy: f64, color: RGBAColor| {
            Rectangle::new(
                [(r[0], y + centre - dy), (r[1], y + centre + dy)],
                color.filled(),
            )
        };
        // Two lanes a mode: the spring mass's zones above, the pendulum equivalent's hinge zone
        // below, so that neither covers the other.
        let (mass_lane, hinge_lane) = (y + 0.12, y - 0.25);
        chart.draw_series([
            band(
                m.k3_extended,
                mass_lane - y,
                0.16,
                RGBAColor(230, 120, 0, 0.25),
            ),
            band(m.classical, mass_lane - y, 0.1, RGBAColor(200, 0, 0, 0.35)),
            band(
                m.pendulum_hinge,
                hinge_lane - y,
                0.1,
                RGBAColor(0, 90, 200, 0.25),
            ),
        ])?;
        // The pendulum equivalent's hinge (hollow) in its lane, then the spring mass (filled).
        chart.draw_series([Circle::new(
            (m.hinge_station, hinge_lane),
            5,
            BLACK.stroke_width(1),
        )])?;
        let color = if m.inside { RED } else { RGBColor(0, 130, 0) };
        chart.draw_series([Circle::new((m.station, mass_lane), 6, color.filled())])?;
        chart.draw_series([Text::new(
            format!(
                "{}: {} (margin {:+.3} m, ζ_req {})",
                m.label,
                if m.inside { "inside" } else { "outside" },
                m.margin,
                m.required_damping_ratio
                    .map(|z| format!("{z:.5}"))
                    .unwrap_or_else(|| "—".into())
            ),
            (m.station, y + 0.32),
            ("sans-serif", 12),
        )])?;
    }

    for (k, line) in [
        "upper lane: classical zone (dark: CG to centre of percussion), k3-extended zone (light), \
         slosh mass (dot: red inside, green outside)",
        "lower lane: the pendulum equivalent's hinge (ring) and its zone (blue)",
    ]
    .into_iter()
    .enumerate()
    {
        chart.draw_series([Text::new(
            line,
            (lo + 0.01 * (hi - lo), rows + 0.42 - 0.22 * k as f64),
            ("sans-serif", 11),
        )])?;
    }

    // The sweep: the largest real part of the closed-loop roots against the moving station.
    let curve = &a.sweep.max_real_part;
    let (rmin, rmax) = curve
        .iter()
        .fold((0.0_f64, 0.0_f64), |(a, b), p| (a.min(p[1]), b.max(p[1])));
    let span = (rmax - rmin).max(1e-9);
    let mut lower = ChartBuilder::on(&bottom)
        .caption(
            format!(
                "linearised full model, mode {} moving: largest real part of the closed-loop roots",
                a.sweep.mode
            ),
            ("sans-serif", 14),
        )
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(70)
        .build_cartesian_2d(lo..hi, (rmin - 0.05 * span)..(rmax + 0.05 * span))?;
    lower
        .configure_mesh()
        .x_desc("station (m)")
        .y_desc("max Re(s) (1/s)")
        .y_label_formatter(&|v| tick(*v, span))
        .draw()?;
    lower.draw_series(LineSeries::new(
        [(lo, 0.0), (hi, 0.0)],
        BLACK.stroke_width(1),
    ))?;
    for iv in &a.sweep.unstable_intervals {
        lower.draw_series([Rectangle::new(
            [(iv[0], rmin - 0.05 * span), (iv[1], rmax + 0.05 * span)],
            RGBAColor(200, 0, 0, 0.12).filled(),
        )])?;
    }
    lower.draw_series(LineSeries::new(
        curve.iter().map(|p| (p[0], p[1])),
        BLUE.stroke_width(2),
    ))?;
    Ok(())
}

/// Over the burn: each mode's required damping ratio (solid) and its margin to the k3-extended
/// zone (dashed, right axis) against time.
fn draw_burn<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    points: &[eom_core::analysis::danger::BurnPoint],
    labels: &[&str],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    const COLORS: [RGBColor; 4] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
    ];
    let t_end = points.last().map_or(1.0, |p| p.time).max(1e-9);
    let modes = points.iter().map(|p| p.modes.len()).max().unwrap_or(0);
    let zeta = |p: &eom_core::analysis::danger::BurnPoint, j: usize| {
        p.modes.get(j).and_then(|m| m.required_damping_ratio)
    };
    let z_max = points
        .iter()
        .flat_map(|p| (0..modes).filter_map(move |j| zeta(p, j)))
        .fold(1e-6, f64::max);
    let margins = points.iter().flat_map(|p| p.modes.iter().map(|m| m.margin));
    let (m_lo, m_hi) = margins.fold((0.0f64, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let pad = 0.05 * (m_hi - m_lo).max(1e-6);
    let mut chart = ChartBuilder::on(area)
        .caption(
            "over the burn: required damping ratio ζ_req (solid) and margin to the k3-extended zone (dashed, right)",
            ("sans-serif", 14),
        )
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(70)
        .right_y_label_area_size(70)
        .build_cartesian_2d(0.0..t_end, 0.0..z_max * 1.1)?
        .set_secondary_coord(0.0..t_end, (m_lo - pad)..(m_hi + pad));
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("ζ_req")
        .draw()?;
    chart
        .configure_secondary_axes()
        .y_desc("margin (m)")
        .draw()?;
    for j in 0..modes {
        let color = COLORS[j % COLORS.len()];
        chart
            .draw_series(LineSeries::new(
                points
                    .iter()
                    .filter_map(|p| zeta(p, j).map(|z| (p.time, z))),
                color.stroke_width(2),
            ))?
            .label(
                labels
                    .get(j)
                    .map_or_else(|| format!("mode {j}"), |l| l.to_string()),
            )
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
            });
        chart.draw_secondary_series(DashedLineSeries::new(
            points
                .iter()
                .filter_map(|p| p.modes.get(j).map(|m| (p.time, m.margin))),
            6,
            4,
            color.stroke_width(1),
        ))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    Ok(())
}

/// A tick label with the decimals that ticks a tenth of the axis's `span` apart need, and an
/// exact `0` where the value is zero to that precision (never `−0.0`).
fn tick(v: f64, span: f64) -> String {
    let decimals = (-(span.abs().max(1e-300) / 10.0).log10().floor()).clamp(0.0, 12.0) as usize;
    let scale = 10f64.powi(decimals as i32);
    if (v * scale).round() == 0.0 {
        return "0".into();
    }
    format!("{v:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::tick;

    #[test]
    fn ticks_have_the_axis_precision_and_no_negative_zero() {
        assert_eq!(tick(-1e-12, 0.02), "0");
        assert_eq!(tick(-0.00004, 0.02), "0");
        assert_eq!(tick(0.0, 0.02), "0");
        assert_eq!(tick(-0.005, 0.02), "-0.005");
        assert_eq!(tick(0.0125, 0.05), "0.013");
        assert_eq!(tick(150.0, 400.0), "150");
        assert_eq!(tick(0.009, 0.0095), "0.0090");
    }
}
