//! The danger zone's answer: per mode its zones, margin, required damping and limit cycle; the
//! sweep; and why a document gave none.

use super::planar::*;
use crate::document::problems::InvalidDocument;
use serde::{Deserialize, Serialize};

/// The analytic zone of one mode, and what it means for it.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModeZone {
    /// The mode's name (`fuel-left mode 1`, `slosh 0`; `mode j` for planar parameters).
    pub label: String,
    /// The mode's station (m, forward of the CG).
    pub station: f64,
    /// The pendulum equivalent's length `L = k3/ω²` (m) and hinge station `l_s + L` (m).
    pub pendulum_length: f64,
    /// Hinge station of the pendulum equivalent (m).
    pub hinge_station: f64,
    /// Bauer's zone `[0, x_cp]` (m).
    pub classical: [f64; 2],
    /// The k3-extended zone `[−k3 (m_T − m_s)/(m_T ω²), x_cp]` (m).
    pub k3_extended: [f64; 2],
    /// The zone for the hinge station, `[μ L, L + x_cp]` (m).
    pub pendulum_hinge: [f64; 2],
    /// Whether the station lies strictly inside the k3-extended zone.
    pub inside: bool,
    /// Distance to the nearest bound of the k3-extended zone (m), positive inside.
    pub margin: f64,
    /// Smallest damping ratio that makes the vehicle with this mode alone stable (0 outside the
    /// zone); `null` if even ζ = 1 does not.
    pub required_damping_ratio: Option<f64>,
    /// Predicted limit cycle where the mode is inside and under-damped and a slope is given.
    pub limit_cycle: Option<LimitCycle>,
    /// Why there is no limit cycle, when there is none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub no_limit_cycle: Option<NoLimitCycle>,
}

/// Why a mode settles on no limit cycle.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoLimitCycle {
    /// The station is outside the k3-extended zone: the slosh decays whatever its damping.
    OutsideZone,
    /// Inside, but the linear ratio `ζ₀` is already at least `ζ_req`: the slosh decays.
    DampedEnough,
    /// Inside and under-damped with a constant ratio: the slosh grows without bound (in the
    /// linear analysis).
    LinearDamping,
    /// Inside, and no damping ratio up to 1 stabilises the loop: no cycle to settle on.
    NotStabilisable,
}

/// Predicted slosh limit-cycle amplitudes (m), for the law `ζ₀ + α A^p` (`p = 1`; `½` for a
/// tank's ring baffles).
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LimitCycle {
    /// For the amplitude law: `A* = ((ζ_req − ζ₀)/α)^{1/p}`.
    pub amplitude: f64,
    /// For the instantaneous law `c(x) = 2 m ω (ζ₀ + α |x|^p)`: `((ζ_req − ζ₀)/(c_p α))^{1/p}`,
    /// `c_1 = 4/(3π)` ([`crate::model::mode::LawPower::describing_factor`]).
    pub amplitude_instantaneous_law: f64,
}

/// The numerical sweep's answer.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepAnswer {
    /// The mode whose station moved.
    pub mode: usize,
    /// The widest unstable interval `[aft, forward]` (m), `null` where none is found.
    pub unstable_interval: Option<[f64; 2]>,
    /// Every unstable interval found, bounds refined by bisection to 1e-7 m; a bound at a sweep
    /// end means the instability continues beyond it.
    pub unstable_intervals: Vec<[f64; 2]>,
    /// The sweep: `[station, largest real part of the closed-loop eigenvalues]`.
    pub max_real_part: Vec<[f64; 2]>,
}

/// The answer to a danger-zone document.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DangerZoneAnswer {
    /// The plane.
    pub plane: Plane,
    /// `m_T` (kg).
    pub mass: f64,
    /// `I` about the composite CG (kg·m²).
    pub inertia: f64,
    /// `l_g` (m).
    pub gimbal_distance: f64,
    /// `k3` (m/s²).
    pub axial_acceleration: f64,
    /// The gains used.
    pub control: Gains,
    /// `x_cp = I/(m_T l_g)` (m).
    pub centre_of_percussion: f64,
    /// Per mode, in document order.
    pub modes: Vec<ModeZone>,
    /// Largest real part of the closed-loop eigenvalues at the given stations (1/s).
    pub max_real_part: f64,
    /// Whether the vehicle with every mode is stable at the given stations.
    pub stable: bool,
    /// The numerical sweep from the linearised full model.
    pub sweep: SweepAnswer,
    /// Notes on what applies (e.g. with several modes only the sweep accounts for coupling).
    pub notes: Vec<String>,
    /// With `burn`: margins, required damping and the growth rate at each time of the burn.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub burn: Option<Vec<BurnPoint>>,
}

/// Why a danger-zone analysis failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DangerZoneError {
    /// The document is invalid.
    #[error("{0}")]
    Invalid(#[from] InvalidDocument),
    /// The linear model could not be built at some station, or its eigenvalues did not
    /// converge within [`super::linear::MAX_SCHUR_ITERATIONS`].
    #[error(
        "the linearised model at station {station} m is singular, or its eigenvalues did not converge"
    )]
    Singular {
        /// The station.
        station: f64,
    },
    /// The run was cancelled.
    #[error("cancelled")]
    Cancelled,
    /// A number of the answer is not finite.
    #[error(transparent)]
    NonFinite(#[from] crate::document::finite::NonFinite),
}

/// One mode at one time of the burn.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BurnMode {
    /// Slosh mass (kg).
    pub mass: f64,
    /// Natural frequency (rad/s).
    pub frequency: f64,
    /// Station forward of the composite CG (m).
    pub station: f64,
    /// Distance to the nearest bound of the k3-extended zone (m), positive inside.
    pub margin: f64,
    /// Inside the k3-extended zone.
    pub inside: bool,
    /// Smallest damping ratio that makes the vehicle with this mode alone stable.
    pub required_damping_ratio: Option<f64>,
}

/// The analysis at one time of the burn.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BurnPoint {
    /// Time (s).
    pub time: f64,
    /// Axial acceleration `k3` (m/s²).
    pub axial_acceleration: f64,
    /// Largest real part of the closed-loop eigenvalues with every mode at its station (1/s).
    pub max_real_part: f64,
    /// Per mode, in the scenario's order (a dry tank's modes are gone).
    pub modes: Vec<BurnMode>,
}
