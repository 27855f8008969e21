//! The slosh danger zone: where a slosh mode destabilises attitude control through the gimbal,
//! analytically (Bauer's rule, its k3 extension, the pendulum-hinge form) and numerically from
//! the linearised full model.
//!
//! ## Convention
//!
//! Planar (pitch or yaw) motion of a vehicle of total mass `m_T` and inertia `I` about its
//! composite centre of mass (slosh masses at their neutral points), thrusting with axial
//! acceleration `k3 = F/m_T` through a gimbal `l_g` aft of the CG. **Stations are distances along
//! the thrust axis from the composite CG, forward (toward the nose, along `x_b`) positive**; the
//! gimbal is at `−l_g`. A mode is a spring-mass of mass `m_s` and frequency `ω_s` at station
//! `l_s` (its pendulum equivalent hangs from `l_h = l_s + L`, `L = k3/ω_s²`). Control is
//! attitude-only PD through the gimbal, `δ = −(K_p θ + K_d θ̇)`.
//!
//! ## Analytic bounds (one mode with the vehicle; `docs/literature.md` §2.3)
//!
//! ```text
//! centre of percussion   x_cp = I / (m_T l_g)
//! classical (Bauer)      0 < l_s < x_cp
//! k3-extended            −k3 (m_T − m_s)/(m_T ω_s²) < l_s < x_cp
//! pendulum hinge         μ L < l_h < L + x_cp,        μ = m_s/m_T
//! ```
//!
//! independent of the PD gains. Inside the zone the undamped mode is unstable; the required
//! damping ratio `ζ_req` is the smallest that makes every closed-loop root stable, and with an
//! amplitude-dependent damping `ζ(A) = ζ₀ + α A` the slosh settles on the limit cycle
//! `A* = (ζ_req − ζ₀)/α` (describing function; `(3π/4)(ζ_req − ζ₀)/α` for the instantaneous law
//! `c(x) = 2 m ω (ζ₀ + α |x|)`).
//!
//! ## Numerical verification
//!
//! The planar parameters become a 3-D [`crate::model::System`] (composite CG at O, modes on the thrust axis,
//! no gravity, thrust `m_T k3` at `(−l_g, 0, 0)`), and the *generated full model* is linearised
//! about steady thrusting flight with exact Jacobians: dual numbers through the generic
//! right-hand side, the gimbal angle being a dual function of the state. The state of the
//! linear model is `(θ, θ̇, z_j, ż_j …)`; the translation drops out exactly (no force depends on
//! the velocity). The sweep moves one mode's station, holding `m_T`, `I` and every other mode
//! fixed, and reports where the largest real part of the closed-loop eigenvalues is positive.

mod answer;
mod burn;
mod closed_loop;
mod document;
mod linear;
mod planar;
mod zone;

pub use answer::*;
pub use closed_loop::*;
pub use document::*;
pub use linear::*;
pub use planar::*;
pub use zone::{analyse, run};

use std::sync::atomic::AtomicBool;

/// Parses, validates and analyses a danger-zone document.
pub fn danger_zone_json(
    json: &str,
    cancel: Option<&AtomicBool>,
) -> Result<DangerZoneAnswer, DangerZoneError> {
    run(&DangerZoneDocument::from_json(json)?, cancel)
}
