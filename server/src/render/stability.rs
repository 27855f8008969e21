//! The frequency-domain sign-off picture of the slosh-coupled attitude loop (SVG): Bode
//! (magnitude and phase of `L(jω)` against frequency), Nichols (magnitude against phase, with
//! the critical points `0 dB, −180° + k·360°`), the margins marked where they are taken and
//! each slosh mode's peak labelled; with time slices, the margins against burn time below.

use super::history::COLORS;
use eom_core::analysis::stability::{PeakClass, SliceSummary, SloshPeak, StabilityAnswer};
use plotters::coord::Shift;
use plotters::prelude::*;

const GAIN_MARGIN: RGBColor = RGBColor(200, 0, 0);
const PHASE_MARGIN: RGBColor = RGBColor(0, 110, 0);

/// How far above and below the curve's range the magnitude axes reach (dB), and the most
/// they show: an undamped mode's peak is tens of dB on the grid and would flatten the rest.
const DB_PAD: f64 = 5.0;
const DB_LIMIT: f64 = 80.0;

/// Draws `answer` as an SVG document.
pub fn stability_svg(answer: &StabilityAnswer) -> Result<String, String> {
    let slices = answer.slices.as_deref().filter(|s| !s.is_empty());
    let mut svg = String::new();
    {
        let height = if slices.is_some() { 1500 } else { 1160 };
        let root = SVGBackend::with_string(&mut svg, (1000, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (bode, rest) = root.split_vertically(640);
        let (nichols, burn) = rest.split_vertically(520);
        draw_bode(&bode, answer).map_err(|e| e.to_string())?;
        draw_nichols(&nichols, answer).map_err(|e| e.to_string())?;
        if let Some(slices) = slices {
            draw_slices(&burn, slices).map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// The magnitude axis: the curve's range with a pad, within ±[`DB_LIMIT`], always with 0 dB.
fn db_range(magnitudes: &[f64]) -> (f64, f64) {
    let (lo, hi) = magnitudes
        .iter()
        .fold((0.0_f64, 0.0_f64), |(a, b), &v| (a.min(v), b.max(v)));
    (
        (lo - DB_PAD).max(-DB_LIMIT),
        (hi + DB_PAD).clamp(DB_PAD, DB_LIMIT),
    )
}

/// `v` held inside `[lo, hi]` (SVG lines are not clipped to the chart).
fn held(v: f64, (lo, hi): (f64, f64)) -> f64 {
    v.clamp(lo, hi)
}

/// The multiples of 360° plus `base` inside `[lo, hi]`.
fn copies(base: f64, lo: f64, hi: f64) -> impl Iterator<Item = f64> {
    let first = ((lo - base) / 360.0).ceil() as i64;
    let last = ((hi - base) / 360.0).floor() as i64;
    (first..=last).map(move |k| base + 360.0 * k as f64)
}

/// The unwrapped phase of the response at frequency `w` (interpolated in log frequency).
fn phase_at(answer: &StabilityAnswer, w: f64) -> Option<f64> {
    let r = &answer.response;
    let i = r.frequency.partition_point(|&f| f < w);
    match (i.checked_sub(1), r.frequency.get(i)) {
        (Some(j), Some(&f1)) => {
            let f0 = r.frequency[j];
            let s = (w.ln() - f0.ln()) / (f1.ln() - f0.ln()).max(f64::MIN_POSITIVE);
            Some(r.phase_deg[j] + s * (r.phase_deg[i] - r.phase_deg[j]))
        }
        (None, Some(_)) => r.phase_deg.first().copied(),
        (Some(_), None) => r.phase_deg.last().copied(),
        (None, None) => None,
    }
}

/// The phase axis: the curve, −180°, and every mark's phase (a margin's, a peak's), padded.
fn phase_range(a: &StabilityAnswer, pad: f64) -> (f64, f64) {
    let marks = a
        .margins
        .phase
        .iter()
        .map(|m| on_branch(a, m.frequency, m.margin_deg - 180.0));
    let peaks = a
        .slosh_peaks
        .iter()
        .map(|p| on_branch(a, p.frequency, p.phase_deg));
    let all = a
        .response
        .phase_deg
        .iter()
        .copied()
        .chain(marks)
        .chain(peaks);
    let (lo, hi) = all.fold((-180.0_f64, -180.0_f64), |(a, b), v| (a.min(v), b.max(v)));
    (lo - pad, hi + pad)
}

/// A phase known modulo 360° (a peak's, a crossing's), moved by whole turns to the unwrapped
/// curve's branch at frequency `w`: exact where the grid's interpolation is not (a lightly
/// damped mode turns the phase within one grid step).
fn on_branch(answer: &StabilityAnswer, w: f64, wrapped: f64) -> f64 {
    let on = phase_at(answer, w).unwrap_or(wrapped);
    wrapped + 360.0 * ((on - wrapped) / 360.0).round()
}

fn class_name(c: PeakClass) -> &'static str {
    match c {
        PeakClass::Gain => "gain-stabilised",
        PeakClass::Phase => "phase-stabilised",
        PeakClass::Unstable => "unstable",
    }
}

fn peak_color(c: PeakClass) -> RGBColor {
    match c {
        PeakClass::Gain => RGBColor(0, 110, 0),
        PeakClass::Phase => RGBColor(0, 70, 180),
        PeakClass::Unstable => RGBColor(200, 0, 0),
    }
}

fn peak_label(p: &SloshPeak) -> String {
    let gain = p
        .gain_db
        .map_or_else(|| "∞".to_string(), |g| format!("{g:+.1} dB"));
    format!(
        "{}: {gain} at {:.3} rad/s, {}",
        p.label,
        p.frequency,
        class_name(p.class)
    )
}

/// The pixel offset of the `k`-th label beside a dot: modes at one frequency (symmetric tanks)
/// stack their labels instead of printing over each other.
fn label_offset(k: usize, text: &str, right_half: bool) -> (i32, i32) {
    // Past the middle of the chart a label goes to the dot's left, to stay on the figure.
    let x = if right_half {
        -8 - 6 * text.chars().count() as i32
    } else {
        8
    };
    (x, 14 * (k % 4) as i32 - 18)
}

fn draw_bode<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    a: &StabilityAnswer,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let r = &a.response;
    let (Some(&w_lo), Some(&w_hi)) = (r.frequency.first(), r.frequency.last()) else {
        return Ok(());
    };
    let (top, bottom) = area.split_vertically(330);
    let db = db_range(&r.magnitude_db);
    let channel = match a.channel {
        eom_core::analysis::stability::Channel::Pitch => "pitch",
        eom_core::analysis::stability::Channel::Yaw => "yaw",
    };
    let mut mag = ChartBuilder::on(&top)
        .caption(
            format!(
                "Bode of L = K·P, the {channel} loop broken at its gimbal command, t = {} s \
                 (k_p = {}, k_d = {} s, k3 = {:.3} m/s²)",
                a.time, a.gains.kp, a.gains.kd, a.axial_acceleration
            ),
            ("sans-serif", 16),
        )
        .margin(12)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .build_cartesian_2d((w_lo..w_hi).log_scale(), db.0..db.1)?;
    mag.configure_mesh()
        .y_desc("|L| (dB)")
        .x_label_formatter(&|w| format!("{w}"))
        .draw()?;
    mag.draw_series(LineSeries::new([(w_lo, 0.0), (w_hi, 0.0)], BLACK))?;
    mag.draw_series(LineSeries::new(
        r.frequency
            .iter()
            .zip(&r.magnitude_db)
            .map(|(&w, &m)| (w, held(m, db))),
        COLORS[0].stroke_width(2),
    ))?;
    // A gain margin is the drop from |L| to 0 dB at a phase crossing.
    for g in &a.margins.gain {
        let at = held(-g.margin_db, db);
        mag.draw_series([PathElement::new(
            vec![(g.frequency, 0.0), (g.frequency, at)],
            GAIN_MARGIN.stroke_width(3),
        )])?;
    }
    for (k, p) in a.slosh_peaks.iter().enumerate() {
        let y = held(p.gain_db.unwrap_or(db.1), db);
        let color = peak_color(p.class);
        let right = p.frequency > (w_lo * w_hi).sqrt();
        let offset = label_offset(k, &p.label, right);
        mag.draw_series([EmptyElement::at((p.frequency, y))
            + Circle::new((0, 0), 5, color.filled())
            + Text::new(
                p.label.clone(),
                offset,
                ("sans-serif", 11).into_font().color(&color),
            )])?;
    }

    let (p_lo, p_hi) = phase_range(a, 10.0);
    let mut phase = ChartBuilder::on(&bottom)
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(60)
        .build_cartesian_2d((w_lo..w_hi).log_scale(), p_lo..p_hi)?;
    phase
        .configure_mesh()
        .x_desc("frequency ω (rad/s)")
        .y_desc("∠L (°)")
        .x_label_formatter(&|w| format!("{w}"))
        .draw()?;
    for c in copies(-180.0, p_lo, p_hi) {
        phase.draw_series(DashedLineSeries::new(
            [(w_lo, c), (w_hi, c)],
            6,
            4,
            BLACK.into(),
        ))?;
    }
    phase.draw_series(LineSeries::new(
        r.frequency.iter().copied().zip(r.phase_deg.iter().copied()),
        COLORS[1].stroke_width(2),
    ))?;
    // A phase margin is the rise from a −180° line to ∠L at a gain crossing.
    for m in &a.margins.phase {
        let on = on_branch(a, m.frequency, m.margin_deg - 180.0);
        phase.draw_series([PathElement::new(
            vec![(m.frequency, on - m.margin_deg), (m.frequency, on)],
            PHASE_MARGIN.stroke_width(3),
        )])?;
    }
    listed(&top, &margin_lines(a), (700, 40))?;
    Ok(())
}

fn draw_nichols<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    a: &StabilityAnswer,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let r = &a.response;
    if r.frequency.is_empty() {
        return Ok(());
    }
    let db = db_range(&r.magnitude_db);
    let (p_lo, p_hi) = phase_range(a, 20.0);
    let mut chart = ChartBuilder::on(area)
        .caption(
            "Nichols: |L| against ∠L, the critical point (0 dB, −180°) marked ✕",
            ("sans-serif", 15),
        )
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(60)
        .build_cartesian_2d(p_lo..p_hi, db.0..db.1)?;
    chart
        .configure_mesh()
        .x_desc("∠L (°)")
        .y_desc("|L| (dB)")
        .draw()?;
    chart.draw_series(LineSeries::new([(p_lo, 0.0), (p_hi, 0.0)], BLACK))?;
    chart.draw_series(LineSeries::new(
        r.phase_deg
            .iter()
            .zip(&r.magnitude_db)
            .map(|(&p, &m)| (p, held(m, db))),
        COLORS[0].stroke_width(2),
    ))?;
    for c in copies(-180.0, p_lo, p_hi) {
        chart.draw_series([Cross::new((c, 0.0), 8, BLACK.stroke_width(2))])?;
    }
    for g in &a.margins.gain {
        let on = on_branch(a, g.frequency, -180.0);
        let at = held(-g.margin_db, db);
        chart.draw_series([PathElement::new(
            vec![(on, 0.0), (on, at)],
            GAIN_MARGIN.stroke_width(3),
        )])?;
    }
    for m in &a.margins.phase {
        let on = on_branch(a, m.frequency, m.margin_deg - 180.0);
        chart.draw_series([PathElement::new(
            vec![(on - m.margin_deg, 0.0), (on, 0.0)],
            PHASE_MARGIN.stroke_width(2),
        )])?;
    }
    for (k, p) in a.slosh_peaks.iter().enumerate() {
        let at = (
            on_branch(a, p.frequency, p.phase_deg),
            held(p.gain_db.unwrap_or(db.1), db),
        );
        let color = peak_color(p.class);
        let label = peak_label(p);
        let offset = label_offset(k, &label, at.0 > 0.5 * (p_lo + p_hi));
        chart.draw_series([EmptyElement::at(at)
            + Circle::new((0, 0), 5, color.filled())
            + Text::new(label, offset, ("sans-serif", 11).into_font().color(&color))])?;
    }
    listed(area, &peak_lines(a), (80, 60))?;
    Ok(())
}

/// The margins, one a line, with their frequencies (the figure's key to its red and green marks).
fn margin_lines(a: &StabilityAnswer) -> Vec<(String, RGBColor)> {
    let mut lines = Vec::new();
    for g in &a.margins.gain {
        let text = format!(
            "gain margin {:+.2} dB at {:.4} rad/s",
            g.margin_db, g.frequency
        );
        lines.push((text, GAIN_MARGIN));
    }
    for m in &a.margins.phase {
        let text = format!(
            "phase margin {:+.2}° at {:.4} rad/s",
            m.margin_deg, m.frequency
        );
        lines.push((text, PHASE_MARGIN));
    }
    let delay = a.margins.delay_margin.map_or_else(
        || "delay margin: none (the closed loop is unstable)".to_string(),
        |d| format!("delay margin {:.4} s", d),
    );
    lines.push((delay, BLACK));
    lines
}

/// The slosh peaks, one a line, and the closed loop's least stable eigenvalue.
fn peak_lines(a: &StabilityAnswer) -> Vec<(String, RGBColor)> {
    let mut lines: Vec<_> = a
        .slosh_peaks
        .iter()
        .map(|p| (peak_label(p), peak_color(p.class)))
        .collect();
    if let Some(e) = a.eigenvalues.first() {
        let text = format!(
            "least stable closed-loop pole: {:+.5} ± {:.4}j ({})",
            e.re,
            e.im.abs(),
            e.mode
        );
        lines.push((text, if e.re > 0.0 { GAIN_MARGIN } else { BLACK }));
    }
    lines
}

/// `lines` written on `area` from pixel `at` down, on a white ground.
fn listed<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    lines: &[(String, RGBColor)],
    at: (i32, i32),
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let width = lines
        .iter()
        .map(|(t, _)| t.chars().count())
        .max()
        .unwrap_or(0) as i32
        * 6;
    let bottom = at.1 + 14 * lines.len() as i32 + 4;
    area.draw(&Rectangle::new(
        [(at.0 - 4, at.1 - 4), (at.0 + width, bottom)],
        WHITE.mix(0.85).filled(),
    ))?;
    for (k, (text, color)) in lines.iter().enumerate() {
        let font = ("sans-serif", 11).into_font().color(color);
        area.draw(&Text::new(
            text.as_str(),
            (at.0, at.1 + 14 * k as i32),
            font,
        ))?;
    }
    Ok(())
}

/// Over the burn: the smallest gain margin (dB, left) and phase margin (°, right) and each
/// mode's peak (dB, dashed) against time.
fn draw_slices<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    slices: &[SliceSummary],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let t_end = slices.last().map_or(1.0, |s| s.time).max(1e-9);
    let gains = slices.iter().flat_map(|s| {
        s.gain_margin_db
            .into_iter()
            .chain(s.slosh_peaks.iter().filter_map(|p| p.gain_db))
    });
    let db = db_range(&gains.collect::<Vec<_>>());
    let pm = slices.iter().filter_map(|s| s.phase_margin_deg);
    let (pm_lo, pm_hi) = pm.fold((0.0_f64, 0.0_f64), |(a, b), v| (a.min(v), b.max(v)));
    let (pm_lo, pm_hi) = (pm_lo - 10.0, pm_hi + 10.0);
    let mut chart = ChartBuilder::on(area)
        .caption(
            "over the burn: smallest gain margin (red, left), smallest phase margin (green, right), slosh peaks (dashed, left)",
            ("sans-serif", 14),
        )
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(60)
        .right_y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, db.0..db.1)?
        .set_secondary_coord(0.0..t_end, pm_lo..pm_hi);
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("dB")
        .draw()?;
    chart.configure_secondary_axes().y_desc("°").draw()?;
    chart.draw_series(LineSeries::new([(0.0, 0.0), (t_end, 0.0)], BLACK))?;
    chart.draw_series(LineSeries::new(
        slices
            .iter()
            .filter_map(|s| s.gain_margin_db.map(|g| (s.time, held(g, db)))),
        GAIN_MARGIN.stroke_width(2),
    ))?;
    chart.draw_secondary_series(LineSeries::new(
        slices
            .iter()
            .filter_map(|s| s.phase_margin_deg.map(|p| (s.time, p))),
        PHASE_MARGIN.stroke_width(2),
    ))?;
    let modes = slices
        .iter()
        .map(|s| s.slosh_peaks.len())
        .max()
        .unwrap_or(0);
    for j in 0..modes {
        let color = COLORS[j % COLORS.len()];
        let label = slices
            .iter()
            .find_map(|s| s.slosh_peaks.get(j).map(|p| p.label.clone()))
            .unwrap_or_default();
        chart
            .draw_series(DashedLineSeries::new(
                slices.iter().filter_map(|s| {
                    let p = s.slosh_peaks.get(j)?;
                    Some((s.time, held(p.gain_db?, db)))
                }),
                6,
                4,
                color.stroke_width(1),
            ))?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(SeriesLabelPosition::LowerLeft)
        .draw()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_critical_lines_are_every_turn_of_minus_180_inside_the_axis() {
        assert_eq!(
            copies(-180.0, -600.0, 200.0).collect::<Vec<_>>(),
            [-540.0, -180.0, 180.0]
        );
        assert_eq!(copies(-180.0, -179.0, 179.0).count(), 0);
        assert_eq!(copies(-180.0, -180.0, -180.0).collect::<Vec<_>>(), [-180.0]);
    }

    #[test]
    fn the_magnitude_axis_holds_0_db_and_stops_an_undamped_peak() {
        assert_eq!(db_range(&[-30.0, -10.0]), (-35.0, DB_PAD));
        assert_eq!(db_range(&[12.0, 20.0]), (-DB_PAD, 25.0));
        assert_eq!(db_range(&[-400.0, 310.0]), (-DB_LIMIT, DB_LIMIT));
        assert_eq!(held(310.0, (-DB_LIMIT, DB_LIMIT)), DB_LIMIT);
    }

    #[test]
    fn a_label_past_the_middle_goes_left_of_its_dot_and_labels_at_one_point_stack() {
        assert_eq!(label_offset(0, "abc", false), (8, -18));
        assert_eq!(label_offset(1, "abc", true), (-26, -4));
        assert_ne!(label_offset(0, "a", false).1, label_offset(1, "a", false).1);
    }
}
