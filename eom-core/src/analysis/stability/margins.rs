//! The loop's response on a grid and its crossings, each refined on the exact `L(jω)`.
//!
//! A gain crossing is where `|L| = 1`: its phase margin is `180° + ∠L`, wrapped to
//! (−180°, 180°]. A phase crossing is where the unwrapped `∠L` passes −180° (mod 360°): its gain
//! margin is `−20 log₁₀|L|`. Each crossing bracketed between two grid points is refined by
//! Brent's method in `log ω` until the bracket is 1e-13 of its frequency wide, so the margins do not
//! depend on the grid (python-control finds the same crossings as roots). Where the phase jumps
//! through −180° because an undamped pole sends `|L|` through infinity, there is no crossing to
//! have a margin at; those are dropped.

use super::answer::{GainMargin, PhaseMargin, Response};
use super::schur::C64;

/// Relative width a crossing's bracket is refined to.
const TOLERANCE: f64 = 1e-13;

/// Most steps for one crossing (bisection from a bracket of 12 decades reaches the tolerance
/// in about 70).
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
    let mut phase: Vec<f64> = Vec::with_capacity(values.len());
    let mut last = 0.0;
    for v in values {
        let p = degrees(*v);
        phase.push(match phase.last() {
            None => p,
            Some(q) => q + wrap(p - last),
        });
        last = p;
    }
    Response {
        frequency: grid.to_vec(),
        magnitude_db: values.iter().map(|v| 20.0 * v.norm().log10()).collect(),
        phase_deg: phase,
    }
}

/// The root of `f` on `[a, b]` (signs differ at the ends) by Brent's method in `log ω`
/// (Brent, *Algorithms for minimization without derivatives*, 1973, ch. 4): inverse quadratic
/// interpolation or the secant where they fall well inside the bracket, bisection where they
/// do not (so a kink or a jump of `f` only slows it to bisection's pace); on a smooth `f` it
/// converges superlinearly, in about eight evaluations from a grid bracket to [`TOLERANCE`]
/// where bisection takes forty.
fn root(a: f64, b: f64, f: impl Fn(f64) -> Option<f64>) -> Option<f64> {
    let g = |x: f64| f(x.exp());
    let (mut a, mut b) = (a.ln(), b.ln());
    let (mut fa, mut fb) = (g(a)?, g(b)?);
    let (mut c, mut fc) = (a, fa);
    let (mut d, mut e) = (b - a, b - a);
    // A zero counts as positive, as in bisection: where `f` is exactly 0 over a stretch (a
    // phase of exactly −180° beyond an undamped pole's jump) the bracket closes on the stretch's
    // end, not on any point of it.
    let positive = |v: f64| v >= 0.0;
    for _ in 0..MAX_BISECTIONS {
        if positive(fb) == positive(fc) {
            (c, fc) = (a, fa);
            (d, e) = (b - a, b - a);
        }
        if fc.abs() < fb.abs() {
            (a, b, c) = (b, c, b);
            (fa, fb, fc) = (fb, fc, fb);
        }
        // The bracket [b, c] in log ω: TOLERANCE of the frequency is TOLERANCE in its log.
        let tol = 0.5 * TOLERANCE;
        let m = 0.5 * (c - b);
        if m.abs() <= tol {
            break;
        }
        if e.abs() >= tol && fa.abs() > fb.abs() && fb != 0.0 {
            let s = fb / fa;
            let (mut p, mut q) = if a == c {
                (2.0 * m * s, 1.0 - s)
            } else {
                let (q, r) = (fa / fc, fb / fc);
                (
                    s * (2.0 * m * q * (q - r) - (b - a) * (r - 1.0)),
                    (q - 1.0) * (r - 1.0) * (s - 1.0),
                )
            };
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol * q).abs()).min((e * q).abs()) {
                (e, d) = (d, p / q);
            } else {
                (d, e) = (m, m);
            }
        } else {
            (d, e) = (m, m);
        }
        (a, fa) = (b, fb);
        b += if d.abs() > tol { d } else { tol.copysign(m) };
        fb = g(b)?;
    }
    Some(b.exp())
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
        // Gain crossings: log|L| (here in dB) changes sign.
        let (m0, m1) = (response.magnitude_db[i - 1], response.magnitude_db[i]);
        if m0.is_finite() && m1.is_finite() && (m0 < 0.0) != (m1 < 0.0) {
            let found = root(w0, w1, |w| l(w).map(|v| v.norm().ln()));
            if let Some(w) = found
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
            let found = root(w0, w1, |w| {
                l(w).map(|v| p0 + wrap(degrees(v) - degrees(start)) - target)
            });
            let Some(w) = found else { continue };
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
