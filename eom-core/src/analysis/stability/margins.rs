//! The loop's response on a grid and its crossings, each refined on the exact `L(jω)`.
//!
//! A gain crossing is where `|L| = 1`: its phase margin is `180° + ∠L`, wrapped to
//! (−180°, 180°]. A phase crossing is where the unwrapped `∠L` passes −180° (mod 360°): its gain
//! margin is `−20 log₁₀|L|`. Each crossing bracketed between two grid points is refined by
//! bisection in `log ω` until the bracket is 1e-13 of its frequency wide, so the margins do not
//! depend on the grid (python-control finds the same crossings as roots). Where the phase jumps
//! through −180° because an undamped pole sends `|L|` through infinity, there is no crossing to
//! have a margin at; those are dropped.

use super::answer::{GainMargin, PhaseMargin, Response};
use super::hessenberg::C64;

/// Relative width a crossing's bracket is refined to.
const TOLERANCE: f64 = 1e-13;

/// Most bisection steps for one crossing (a bracket of 12 decades reaches the tolerance in
/// about 70).
const MAX_BISECTIONS: usize = 200;

/// `|L|` beyond which a phase crossing is an undamped pole's jump, not a crossing.
const POLE: f64 = 1e9;

/// The phase of `z` in degrees, in (−180°, 180°].
pub fn degrees(z: C64) -> f64 {
    let d = z.arg().to_degrees();
    if d <= -180.0 { d + 360.0 } else { d }
}

/// `x` wrapped to (−180°, 180°].
pub fn wrap(x: f64) -> f64 {
    let w = x - 360.0 * ((x + 180.0) / 360.0).floor();
    if w == -180.0 { 180.0 } else { w }
}

/// `L` on `grid`: the magnitudes (dB) and the phases unwrapped from the lowest frequency's.
pub fn response(grid: &[f64], values: &[C64]) -> Response {
    let mut phase = Vec::with_capacity(values.len());
    for (i, v) in values.iter().enumerate() {
        let p = degrees(*v);
        phase.push(match i {
            0 => p,
            _ => phase[i - 1] + wrap(p - degrees(values[i - 1])),
        });
    }
    Response {
        frequency: grid.to_vec(),
        magnitude_db: values.iter().map(|v| 20.0 * v.norm().log10()).collect(),
        phase_deg: phase,
    }
}

/// Bisection in `log ω` on `[a, b]` for the root of `f` (signs differ at the ends).
fn bisect(mut a: f64, mut b: f64, f: impl Fn(f64) -> Option<f64>) -> Option<f64> {
    let mut fa = f(a)?;
    for _ in 0..MAX_BISECTIONS {
        if (b - a) <= TOLERANCE * b {
            break;
        }
        let m = (a * b).sqrt();
        let fm = f(m)?;
        if (fa < 0.0) == (fm < 0.0) {
            (a, fa) = (m, fm);
        } else {
            b = m;
        }
    }
    Some((a * b).sqrt())
}

/// The gain and phase margins of `l` (`L(jω)`, `None` at a pole) from its values on `grid`.
pub fn margins(
    grid: &[f64],
    values: &[C64],
    l: &impl Fn(f64) -> Option<C64>,
) -> (Vec<GainMargin>, Vec<PhaseMargin>) {
    let response = response(grid, values);
    let (mut gain, mut phase) = (Vec::new(), Vec::new());
    for i in 1..grid.len() {
        let (w0, w1) = (grid[i - 1], grid[i]);
        // Gain crossings: log|L| changes sign.
        let (m0, m1) = (values[i - 1].norm().ln(), values[i].norm().ln());
        if m0.is_finite() && m1.is_finite() && (m0 < 0.0) != (m1 < 0.0) {
            let root = bisect(w0, w1, |w| l(w).map(|v| v.norm().ln()));
            if let Some(w) = root
                && let Some(v) = l(w)
            {
                phase.push(PhaseMargin {
                    frequency: w,
                    margin_deg: wrap(180.0 + degrees(v)),
                });
            }
        }
        // Phase crossings: the unwrapped phase passes −180° + 360° k.
        let (p0, p1) = (response.phase_deg[i - 1], response.phase_deg[i]);
        let (lo, hi) = (p0.min(p1), p0.max(p1));
        let first = ((lo + 180.0) / 360.0).ceil() as i64;
        let last = ((hi + 180.0) / 360.0).floor() as i64;
        for k in first..=last {
            let target = -180.0 + 360.0 * k as f64;
            if (p0 >= target) == (p1 >= target) {
                continue; // touched, not crossed (a phase that stays at −180°)
            }
            let start = values[i - 1];
            let root = bisect(w0, w1, |w| {
                l(w).map(|v| p0 + wrap(degrees(v) - degrees(start)) - target)
            });
            let Some(w) = root else { continue };
            let Some(v) = l(w) else { continue };
            let near = values[i - 1].norm().max(values[i].norm());
            if !(v.norm().is_finite() && v.norm() < POLE * near.max(1.0)) {
                continue; // an undamped pole's jump
            }
            gain.push(GainMargin {
                frequency: w,
                margin_db: -20.0 * v.norm().log10(),
            });
        }
    }
    (gain, phase)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `L(s) = K/(s (s + 1)²)`: the phase crosses −180° at ω = 1 where `|L| = K/2`, so the
    /// gain margin is `20 log₁₀(2/K)`; the gain crossing solves `ω (1 + ω²) = K`. Found to
    /// 1e-12 from a coarse grid of 30 points.
    #[test]
    fn margins_of_a_third_order_loop() {
        let k = 0.5;
        let l = |w: f64| {
            let s = C64::new(0.0, w);
            Some(C64::new(k, 0.0) / (s * (s + 1.0) * (s + 1.0)))
        };
        let grid: Vec<f64> = (0..30)
            .map(|i| 10f64.powf(-2.0 + 4.0 * i as f64 / 29.0))
            .collect();
        let values: Vec<C64> = grid.iter().map(|w| l(*w).unwrap()).collect();
        let (gain, phase) = margins(&grid, &values, &l);
        assert_eq!(gain.len(), 1);
        assert!((gain[0].frequency - 1.0).abs() < 1e-12, "{:?}", gain[0]);
        assert!((gain[0].margin_db - 20.0 * (2.0 / k).log10()).abs() < 1e-10);
        assert_eq!(phase.len(), 1);
        let w = phase[0].frequency;
        assert!((w * (1.0 + w * w) - k).abs() < 1e-12, "{w}");
        let expected = 180.0 - 90.0 - 2.0 * w.atan().to_degrees();
        assert!((phase[0].margin_deg - expected).abs() < 1e-9);
    }

    /// An undamped pole's jump of the phase through −180° is not a margin: `L = 1/(s² + 1)`
    /// jumps from 0° to −180° at ω = 1 with `|L|` infinite there.
    #[test]
    fn an_undamped_poles_jump_is_no_crossing() {
        let l = |w: f64| {
            let s = C64::new(0.0, w);
            let d = s * s + 1.0;
            (d.norm() > 0.0).then(|| C64::new(0.5, 0.0) / d)
        };
        let grid: Vec<f64> = (0..41)
            .map(|i| 10f64.powf(-1.0 + 2.0 * i as f64 / 40.5))
            .collect();
        let values: Vec<C64> = grid.iter().map(|w| l(*w).unwrap()).collect();
        let (gain, _) = margins(&grid, &values, &l);
        assert!(gain.is_empty(), "{gain:?}");
    }

    #[test]
    fn wrapping() {
        assert_eq!(wrap(-180.0), 180.0);
        assert_eq!(wrap(190.0), -170.0);
        assert_eq!(wrap(-540.0), 180.0);
        assert!((wrap(-179.5) + 179.5).abs() < 1e-12);
    }
}
