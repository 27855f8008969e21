//! Smooth-wall damping of the first slosh mode (docs/literature.md §1.4), from the liquid's
//! kinematic viscosity `ν`, the tank radius `R`, the depth `h` and the axial acceleration `a`.
//! All are laminar boundary-layer laws: `ζ ∝ Ga^{−1/2}` with the Galileo number
//! `Ga = R^{3/2} a^{1/2} / ν`. The ratio is applied to every mode of the tank (the correlations are
//! for the first; higher modes in smooth tanks are damped at least as much).
//!
//! - Mikishev & Dorozhkin (cylinder): `δ = 4.98 ν^{1/2} R^{−3/4} a^{−1/4} [1 + (0.318/sinh(1.84h/R))
//!   (1 + (1 − h/R)/cosh(1.84h/R))]`, `ζ = δ/2π`;
//! - Stephens, Leonard & Perry, TN D-1367 (cylinder): `ζ = (5.23/2π) ν^{1/2} R^{−3/4} a^{−1/4}
//!   tanh(1.84h/R)^{−1/4} [1 + 2(1 − h/R) csch(3.68h/R)]`;
//! - Mikishev (sphere): with `B = (10⁴/(2√2)) ν R^{−3/2} a^{−1/2}`, `ζ = 0.131 B^{0.359} (R/h)/2π`
//!   for `h ≤ R` and `0.131 B^{0.359} (1 + 0.46(2 − h/R))/(1.46(2 − h/R))/2π` above.
//!
//! There is no smooth-wall correlation for a capsule or a general profile: those take an explicit
//! ratio. The `damping` section itself is a document ([`crate::document::tank::Damping`]).
//!
//! # Ring baffles
//!
//! A flat ring of width `w` on the wall, `d` below the free surface, damps the first mode by
//! Miles' law (J. Appl. Mech. 25, 1958; Dodge 2000 and slosh_ml take its constant as a damping
//! ratio):
//!
//! ```text
//! ζ = 2.83 e^{−4.6 x d/R} β^{3/2} (η/R)^{1/2},      β = (w/R)(2 − w/R),
//! ```
//!
//! `β` the fraction of the cross-section the ring blocks, `η` the wave's height at the wall,
//! `x` Coogan's correction of the exponent (1 for Miles; Coogan & Green, AIAA 2019-4436, suggest
//! 1.55, Miles being non-conservative for deep rings). Several rings add (Bauer); a ring above
//! the surface adds nothing. `R` is the free surface's radius (the cylinder's, for which the law
//! was measured; in other shapes the local one, a ring wider than it blocking the whole
//! section). The law grows as the square root of the wave, so a baffled mode's damping is
//! `ζ₀ + κ √A` with `κ = miles · ((η/δ)/R)^{1/2}` and `η/δ` the tank solver's wave per
//! displacement ([`super::solver::FillModes::wave`]): [`crate::model::mode::LawPower::SquareRoot`].

use crate::document::tank::{Correlation, Damping, Shape};
use std::f64::consts::PI;

/// The damping ratio `damping` gives at depth `h` and acceleration `a` (it must be valid for
/// `shape`: [`Damping::check`]).
pub fn ratio(damping: &Damping, shape: &Shape, h: f64, a: f64) -> f64 {
    let (Some(c), Some(nu)) = (damping.correlation, damping.viscosity) else {
        return damping.ratio.unwrap_or(0.0);
    };
    match (c, shape) {
        (Correlation::Mikishev, Shape::Cylinder { radius, .. }) => {
            mikishev_cylinder(nu, *radius, h, a)
        }
        (Correlation::Stephens, Shape::Cylinder { radius, .. }) => {
            stephens_cylinder(nu, *radius, h, a)
        }
        (Correlation::Mikishev, Shape::Sphere { radius }) => mikishev_sphere(nu, *radius, h, a),
        _ => damping.ratio.unwrap_or(0.0),
    }
}

/// How the correlation's ratio scales with the acceleration, `ζ ∝ a^(−exponent)`: 1/4 for the
/// cylinder laws, 0.359/2 for the sphere's (0 for a fixed ratio).
pub(crate) fn acceleration_exponent(damping: &Damping, shape: &Shape) -> f64 {
    match (damping.correlation, shape) {
        (Some(_), Shape::Sphere { .. }) => 0.359 / 2.0,
        (Some(_), _) => 0.25,
        (None, _) => 0.0,
    }
}

/// Mikishev & Dorozhkin's cylinder law.
// 0.318 is the correlation's empirical constant as published, not 1/π.
#[allow(clippy::approx_constant)]
pub(crate) fn mikishev_cylinder(nu: f64, r: f64, h: f64, a: f64) -> f64 {
    let x = 1.84 * h / r;
    let depth = 1.0 + 0.318 / x.sinh() * (1.0 + (1.0 - h / r) / x.cosh());
    4.98 * nu.sqrt() * r.powf(-0.75) * a.powf(-0.25) * depth / (2.0 * PI)
}

/// Stephens, Leonard & Perry's cylinder law.
pub(crate) fn stephens_cylinder(nu: f64, r: f64, h: f64, a: f64) -> f64 {
    let depth =
        (1.84 * h / r).tanh().powf(-0.25) * (1.0 + 2.0 * (1.0 - h / r) / (3.68 * h / r).sinh());
    5.23 / (2.0 * PI) * nu.sqrt() * r.powf(-0.75) * a.powf(-0.25) * depth
}

/// Mikishev's sphere law.
pub(crate) fn mikishev_sphere(nu: f64, r: f64, h: f64, a: f64) -> f64 {
    let b = 1e4 / (2.0 * 2f64.sqrt()) * nu * r.powf(-1.5) * a.powf(-0.5);
    let k = 0.131 * b.powf(0.359) / (2.0 * PI);
    let f = h / r;
    if f <= 1.0 {
        k / f
    } else {
        k * (1.0 + 0.46 * (2.0 - f)) / (1.46 * (2.0 - f))
    }
}

/// Miles' ring-baffle damping per square root of the wave, `ζ/(η/R)^{1/2} = Σ 2.83 e^{−4.6 x
/// d/R} β^{3/2}` (what slosh_ml reports), over `rings` given as (depth below the surface, width),
/// for the surface radius `radius` and Coogan's `factor` (1: Miles').
pub fn miles(rings: impl IntoIterator<Item = (f64, f64)>, radius: f64, factor: f64) -> f64 {
    rings
        .into_iter()
        .filter(|&(depth, _)| depth >= 0.0)
        .map(|(depth, width)| {
            let w = (width / radius).min(1.0);
            let blocked = w * (2.0 - w);
            2.83 * (-4.6 * factor * depth / radius).exp() * blocked * blocked.sqrt()
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// docs/literature.md §1.4's worked numbers: d/R = 0.2, w/R = 0.1, η/R = 0.1 give 0.0295;
    /// d/R = 0.1, w/R = 0.15, η/R = 0.05 give 0.0584. Rings add; one above the surface does
    /// not; Coogan's factor is the exponent's.
    #[test]
    fn miles_gives_the_literature_numbers() {
        let one = miles([(0.2, 0.1)], 1.0, 1.0) * 0.1f64.sqrt();
        let two = miles([(0.1, 0.15)], 1.0, 1.0) * 0.05f64.sqrt();
        assert!((one - 0.0295).abs() < 5e-5, "{one}");
        assert!((two - 0.0584).abs() < 5e-5, "{two}");
        // Scale-free: a tank twice the size with rings twice as deep and wide.
        assert!(
            (miles([(0.4, 0.2)], 2.0, 1.0) / miles([(0.2, 0.1)], 1.0, 1.0) - 1.0).abs() < 1e-14
        );
        let both = miles([(0.2, 0.1), (0.1, 0.15), (-0.05, 0.3)], 1.0, 1.0);
        assert!(
            (both - miles([(0.2, 0.1)], 1.0, 1.0) - miles([(0.1, 0.15)], 1.0, 1.0)).abs() < 1e-15
        );
        let coogan = miles([(0.2, 0.1)], 1.0, 1.55) / miles([(0.2, 0.1)], 1.0, 1.0);
        assert!((coogan - (-4.6 * 0.55 * 0.2f64).exp()).abs() < 1e-14);
    }

    /// docs/literature.md §1.4's worked numbers (R = 1, h = 1.5, a = 1.625).
    #[test]
    fn correlations_give_the_literature_numbers() {
        for (nu, mikishev, stephens) in [
            (1.0e-6, 7.2858e-4, 7.3280e-4),
            (1.7e-7, 3.0040e-4, 3.0214e-4),
            (1.9e-7, 3.1758e-4, 3.1942e-4),
        ] {
            let m = mikishev_cylinder(nu, 1.0, 1.5, 1.625);
            let s = stephens_cylinder(nu, 1.0, 1.5, 1.625);
            assert!((m / mikishev - 1.0).abs() < 1e-4, "Mikishev {m} for ν {nu}");
            assert!((s / stephens - 1.0).abs() < 1e-4, "Stephens {s} for ν {nu}");
        }
        // The depth bracket at h/R = 1.5 is 1.0378677, and the law goes as a^(−1/4).
        let ga = 1.0 / (1e-6f64 / 1.625f64.sqrt()).sqrt();
        let bracket = mikishev_cylinder(1e-6, 1.0, 1.5, 1.625) / (4.98 / (2.0 * PI) / ga);
        assert!((bracket - 1.037_867_7).abs() < 1e-6, "{bracket}");
        let ratio = mikishev_cylinder(1e-6, 1.0, 1.5, 16.0 * 1.625)
            / mikishev_cylinder(1e-6, 1.0, 1.5, 1.625);
        assert!((ratio - 0.5).abs() < 1e-12);
    }

    #[test]
    fn the_sphere_law_is_continuous_at_half_full() {
        let below = mikishev_sphere(1e-6, 1.0, 1.0 - 1e-9, 1.625);
        let above = mikishev_sphere(1e-6, 1.0, 1.0 + 1e-9, 1.625);
        assert!((below / above - 1.0).abs() < 1e-8);
    }
}
