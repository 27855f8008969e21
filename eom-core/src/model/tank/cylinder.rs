//! The flat-bottomed upright cylinder in closed form (docs/literature.md §1.1): the one tank whose
//! modes are known exactly, what the spectral-element solver is held to.
//!
//! With the free surface of radius `R` at depth `h`, mode `n` has `λ_n = ω_n²/a = (ξ_n/R)
//! tanh(ξ_n h/R)`, slosh volume `m_n/ρ = π R² · 2R tanh(ξ_n h/R) / (ξ_n (ξ_n² − 1))` and spring
//! height `z_n = h − (2R/ξ_n) tanh(ξ_n h/(2R))`, `ξ_n` the roots of `J₁′`; its wave at the wall
//! per displacement of the slosh mass is `η_n/δ_n = 2ξ_n tanh(ξ_n h/R)/(ξ_n² − 1)`.

use std::f64::consts::PI;

/// `ξ_n`, the first three roots of `J₁′`.
pub(crate) const XI: [f64; 3] = [
    1.841_183_781_340_659,
    5.331_442_773_525_033,
    8.536_316_366_346_285,
];

/// Mode `n` (0-based, at most 2) of a cylinder of radius `r` filled to `h`: `(λ_n, m_n/ρ, z_n)`
/// in 1/m, m³ and m.
pub fn cylinder_mode(r: f64, h: f64, n: usize) -> (f64, f64, f64) {
    let k = XI[n] / r;
    let t = (k * h).tanh();
    let mass = PI * r * r * 2.0 * r * t / (XI[n] * (XI[n] * XI[n] - 1.0));
    (k * t, mass, h - 2.0 / k * (k * h / 2.0).tanh())
}

/// The wave height at the wall per displacement of mode `n`'s slosh mass, `η_n/δ_n =
/// 2ξ_n tanh(ξ_n h/R)/(ξ_n² − 1)`: with `ψ = J₁(ξ_n r/R)/J₁(ξ_n)` (1 at the wall), `P_n = πR³/ξ_n²`
/// (`J₂(ξ_n) = J₁(ξ_n)/ξ_n` where `J₁′` vanishes) and `N_n = πR²(1 − 1/ξ_n²)/2`, so
/// `λ_n P_n/N_n` is this. The same follows from the potential energy, `½ρa∫η² = ½ m_n ω_n² δ²`.
pub fn cylinder_wave(r: f64, h: f64, n: usize) -> f64 {
    let xi = XI[n];
    2.0 * xi * (xi * h / r).tanh() / (xi * xi - 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The worked example of docs/literature.md §1.2 (R = 1 m, h = 1.5 m, a = 1.625 m/s²), its
    /// table to its six digits: ω_n, m_n/m_F (m_F = π R² h ρ), L_n = 1/λ_n and the hinge height
    /// z_n + L_n of the three modes.
    #[test]
    fn the_literatures_worked_cylinder() {
        let table = [
            (1.722827, 0.300597, 0.547482, 1.090326),
            (2.943398, 0.009119, 0.187567, 1.312686),
            (3.724448, 0.002173, 0.117147, 1.382855),
        ];
        for (n, (omega, mass, length, hinge)) in table.into_iter().enumerate() {
            let (lambda, m, z) = cylinder_mode(1.0, 1.5, n);
            let close = |got: f64, want: f64| (got - want).abs() <= 5e-7 * want.max(1.0);
            assert!(close((lambda * 1.625).sqrt(), omega), "mode {n}: ω");
            assert!(
                close(m / (PI * 1.5), mass),
                "mode {n}: m {}",
                m / (PI * 1.5)
            );
            assert!(close(1.0 / lambda, length), "mode {n}: L");
            assert!(
                close(z + 1.0 / lambda, hinge),
                "mode {n}: hinge {}",
                z + 1.0 / lambda
            );
        }
    }
}
