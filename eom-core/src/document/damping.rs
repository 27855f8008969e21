//! A slosh mode's damping as a client writes it: a constant, or a law of the mode's amplitude.
//!
//! Measured slosh damping grows with the slosh amplitude (Ottander, Hall & Powers, AIAA
//! 2018-2097), which is what bounds a mode inside the danger zone on a limit cycle instead of
//! letting it grow (docs/model.md, "ModeDamping that grows with amplitude"). A law gives the damping
//! ratio `ζ = ζ₀ + α A`:
//!
//! - `"law": "amplitude"`: `A = √(|δ|² + |δ̇|²/ω²)`, the envelope of the lateral motion, so a free
//!   oscillation at amplitude `A` has the equivalent linear damping `ζ₀ + αA` exactly;
//! - `"law": "instantaneous"`: `A = |δ|`, the damper following the displacement within each
//!   cycle, whose first harmonic is `ζ₀ + (4/(3π)) α A` for planar motion.
//!
//! `δ` is the mode's lateral displacement (the MSD mass's; a pendulum bob's offset across the
//! thrust axis) and `ω` its natural frequency at the current proper acceleration.

use serde::{Deserialize, Serialize};

/// A damping coefficient or ratio held constant, or a law of the amplitude.
///
/// JSON: a number (an explicit mode's `c`, an analogy-neutral mode's ζ), or
/// `{"ratio": ζ₀, "slope": α, "law": "amplitude" | "instantaneous"}`.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ModeDamping {
    /// The constant: `c` (N·s/m; a pendulum's hinge N·m·s/rad), or an analogy-neutral mode's ζ.
    Constant(f64),
    /// A damping ratio that grows with the amplitude.
    Law(DampingLaw),
}

impl Default for ModeDamping {
    fn default() -> Self {
        ModeDamping::Constant(0.0)
    }
}

impl From<f64> for ModeDamping {
    fn from(value: f64) -> Self {
        ModeDamping::Constant(value)
    }
}

/// What a damping field expects, in a reading error's words.
pub const DAMPING_EXPECTED: &str =
    "a number, or {\"ratio\": ζ₀, \"slope\": α, \"law\": \"amplitude\" or \"instantaneous\"}";

/// An object is a law, anything else a constant ([`crate::document::read::object_or`]).
impl<'de> Deserialize<'de> for ModeDamping {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(
            match crate::document::read::object_or(d, DAMPING_EXPECTED)? {
                Ok(law) => ModeDamping::Law(law),
                Err(constant) => ModeDamping::Constant(constant),
            },
        )
    }
}

/// `ζ = ζ₀ + α A`, `A` as `law` says.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DampingLaw {
    /// `ζ₀`, the damping ratio at vanishing amplitude (dimensionless, ≥ 0).
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub ratio: f64,
    /// `α`, the ratio's growth per metre of amplitude (1/m, ≥ 0).
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub slope: f64,
    /// What the amplitude `A` is.
    pub law: LawKind,
}

/// What a damping law's amplitude is.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LawKind {
    /// The envelope `√(|δ|² + |δ̇|²/ω²)`.
    Amplitude,
    /// The displacement `|δ|`.
    Instantaneous,
}
