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
//! The planar parameters become a 3-D [`System`] (composite CG at O, modes on the thrust axis,
//! no gravity, thrust `m_T k3` at `(−l_g, 0, 0)`), and the *generated full model* is linearised
//! about steady thrusting flight with exact Jacobians: dual numbers through the generic
//! right-hand side, the gimbal angle being a dual function of the state. The state of the
//! linear model is `(θ, θ̇, z_j, ż_j …)`; the translation drops out exactly (no force depends on
//! the velocity). The sweep moves one mode's station, holding `m_T`, `I` and every other mode
//! fixed, and reports where the largest real part of the closed-loop eigenvalues is positive.

pub mod burn;

use crate::document::integrator::Settings;
use crate::document::parse::parse_document;
use crate::document::problems::{InvalidDocument, Problems};
use crate::document::profile::Profile;
use crate::document::scenario::{AnalogyMap, Scenario, SloshMode};
use crate::eom::slosh::{self, Analogy, VehicleInputs};
use crate::model::control::Control;
use crate::model::dynamics::{
    ModeScratch, accelerations_from, dynamic_len, mode_offset, normalise_attitude, rest_state,
    rotation, state_len, vehicle_inputs, write_derivative,
};
use crate::model::mode::{MassProperties, Mode};
use crate::model::system::System;
use crate::solve::integrate::{Budget, OdeSystem, Sampling, SolveError, solve};
use nalgebra::{DMatrix, Matrix3, RealField, UnitQuaternion, Vector3, convert};
use num_dual::{Dual64, DualNum};
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;

/// Most sweep points in one request.
pub const MAX_SWEEP_POINTS: usize = 20_000;
/// Most modes in a danger-zone document.
pub const MAX_MODES: usize = 16;
/// Growth rates below this (1/s) count as neutral, not unstable, in the sweep.
pub const NEUTRAL: f64 = 1e-9;

/// The danger-zone document (docs/model.md): direct planar parameters, or a scenario at a time.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DangerZoneDocument {
    /// Planar vehicle parameters (with `modes`), or absent when `scenario` is given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vehicle: Option<PlanarVehicle>,
    /// The slosh modes (with `vehicle`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modes: Option<Vec<PlanarMode>>,
    /// A scenario to take the parameters from (instead of `vehicle` and `modes`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scenario: Option<Scenario>,
    /// Time of the scenario's thrust and mass properties (s, default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<f64>,
    /// `pitch` (default) or `yaw`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plane: Option<Plane>,
    /// PD gains, or a bandwidth and damping to choose them from (default 1 rad/s, 0.7).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control: Option<ControlSpec>,
    /// The numerical sweep (default: mode 0 over the k3-extended zone widened by its width on
    /// each side, 401 points).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<SweepSpec>,
    /// With a scenario: the analysis at evenly spaced times over the burn (its tanks draining,
    /// its thrust changing).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub burn: Option<burn::BurnSpec>,
}

/// Planar vehicle parameters.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanarVehicle {
    /// Total mass `m_T`, slosh included (kg).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub mass: f64,
    /// Inertia about the composite CG in the plane, slosh masses at their stations (kg·m²).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub inertia: f64,
    /// Gimbal distance aft of the CG `l_g` (m, > 0).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub gimbal_distance: f64,
    /// Axial non-gravitational acceleration `k3` (m/s², > 0).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub axial_acceleration: f64,
    /// Vehicle length (m): when given, every station must lie on the vehicle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub length: Option<f64>,
    /// Height of the CG above the vehicle's aft end (m; default half the length).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cg_height: Option<f64>,
}

/// One slosh mode of a danger-zone document.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanarMode {
    /// Slosh mass `m_s` (kg).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub mass: f64,
    /// Frequency `ω_s` at `k3` (rad/s).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub frequency: f64,
    /// Station of the spring mass, forward of the composite CG (m).
    pub station: f64,
    /// Linear damping ratio `ζ₀`.
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub damping_ratio: f64,
    /// Damping slope `α` of `ζ(A) = ζ₀ + α A` (1/m), for the limit-cycle prediction.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub damping_slope: Option<f64>,
}

/// The control plane.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Plane {
    /// Rotation about `y_b`, lateral slosh along `z_b`.
    #[default]
    Pitch,
    /// Rotation about `z_b`, lateral slosh along `y_b`.
    Yaw,
}

/// PD gains, given or chosen.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlSpec {
    /// `K_p` (rad/rad).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub kp: Option<f64>,
    /// `K_d` (rad·s/rad).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub kd: Option<f64>,
    /// Rigid-body closed-loop bandwidth `ω_n` (rad/s) to choose the gains from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub bandwidth: Option<f64>,
    /// Rigid-body closed-loop damping ratio to choose the gains from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub damping: Option<f64>,
}

/// The numerical sweep.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// The mode whose station moves (default 0).
    #[serde(default, deserialize_with = "crate::document::parse::whole")]
    pub mode: usize,
    /// First station (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from: Option<f64>,
    /// Last station (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to: Option<f64>,
    /// Number of stations (≥ 2).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::document::parse::whole_opt"
    )]
    pub points: Option<usize>,
}

/// Validated planar parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Planar {
    /// `m_T` (kg).
    pub mass: f64,
    /// `I` about the composite CG (kg·m²).
    pub inertia: f64,
    /// `l_g` (m).
    pub gimbal_distance: f64,
    /// `k3` (m/s²).
    pub axial_acceleration: f64,
    /// The modes.
    pub modes: Vec<PlanarMode>,
    /// Each mode's name (a scenario's mode labels; `mode j` for planar parameters).
    pub labels: Vec<String>,
    /// The plane.
    pub plane: Plane,
}

/// PD gains, and where they came from.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// `K_p`.
    pub kp: f64,
    /// `K_d` (s).
    pub kd: f64,
    /// Where the gains came from.
    pub source: GainsSource,
}

/// Where a danger-zone analysis took its gains from.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GainsSource {
    /// The scenario's `control.gimbal` (the law its runs fly).
    Scenario,
    /// The document's `control.kp` and `control.kd`.
    Document,
    /// Chosen for the document's (or the default) rigid-body bandwidth and damping.
    Bandwidth,
}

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
}

/// Predicted slosh limit-cycle amplitudes (m).
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LimitCycle {
    /// For `ζ(A) = ζ₀ + α A`: `A* = (ζ_req − ζ₀)/α`.
    pub amplitude: f64,
    /// For the instantaneous law `c(x) = 2 m ω (ζ₀ + α |x|)`: `(3π/4) (ζ_req − ζ₀)/α`.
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
    pub burn: Option<Vec<burn::BurnPoint>>,
}

/// Why a danger-zone analysis failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DangerZoneError {
    /// The document is invalid.
    #[error("{0}")]
    Invalid(#[from] InvalidDocument),
    /// The linear model could not be built at some station, or its eigenvalues did not
    /// converge within [`MAX_SCHUR_ITERATIONS`].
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
}

impl crate::document::parse::Checked for DangerZoneDocument {
    fn problems(&self) -> Vec<crate::document::problems::FieldError> {
        self.validate().err().map(|e| e.errors).unwrap_or_default()
    }
}

impl DangerZoneDocument {
    /// What the answer should say about the document itself (call after [`Self::validate`]): a
    /// scenario read at a time when the axial acceleration is not what it was at t = 0 gives an
    /// MSD the frequency of its fixed stiffness, `√(k/m)`, while a pendulum's follows the
    /// acceleration, `√(a/L)`: the same tank written both ways then gets two different `ζ_req`.
    ///
    /// A scenario's control law enters as its gimbal gains; what the linear analysis leaves out of
    /// it (an actuator lag, limits, sampling, reaction control) is named.
    pub fn notes(&self) -> Vec<String> {
        let Some(s) = &self.scenario else {
            return Vec::new();
        };
        let Ok(system) = s.validate() else {
            return Vec::new();
        };
        let mut notes = law_notes(system.control.as_ref());
        let Some(t) = self.time else {
            return notes;
        };
        let total = system.total_mass();
        let (now, start) = (system.thrust.at(t) / total, system.thrust.at(0.0) / total);
        // A tank's MSD follows the acceleration; only a fixed `slosh` entry keeps its stiffness.
        let fixed = system
            .tanks
            .first()
            .map_or(system.modes.len(), |k| k.first_mode);
        let msd: Vec<String> = system
            .modes
            .iter()
            .take(fixed)
            .enumerate()
            .filter(|(_, m)| m.analogy == Analogy::Msd && m.frequency_parameter.is_none())
            .map(|(i, _)| i.to_string())
            .collect();
        if msd.is_empty() || (now - start).abs() <= 1e-9 * start.abs().max(now.abs()) {
            return notes;
        }
        notes.push(format!(
            "at t = {t} s the axial acceleration is {now:.6} m/s², {start:.6} at t = 0: MSD mode(s) {} keep the frequency of their fixed stiffness, while a pendulum's follows the acceleration, so the same tank described both ways gets different required damping; describe it in `tanks` to have its parameters follow the fill and the acceleration",
            msd.join(", ")
        ));
        notes
    }

    /// Parses a danger-zone document strictly.
    pub fn from_json(json: &str) -> Result<Self, InvalidDocument> {
        parse_document(json)
    }

    /// Validates the document into planar parameters, gains and the sweep; every problem named.
    pub fn validate(&self) -> Result<(Planar, Gains, SweepPlan), InvalidDocument> {
        let mut p = Problems::default();
        let plane = self.plane.unwrap_or_default();
        let mut law = None;
        let planar = match (&self.scenario, &self.vehicle, &self.modes) {
            (Some(s), None, None) => {
                planar_from_scenario(s, self.time.unwrap_or(0.0), plane, &mut p).map(|(pl, c)| {
                    law = c;
                    pl
                })
            }
            (None, Some(v), Some(m)) => {
                if self.time.is_some() {
                    p.push("/time", "only applies with a scenario");
                }
                planar_direct(v, m, plane, &mut p)
            }
            (None, Some(_), None) => {
                p.push("/modes", "is required with vehicle");
                None
            }
            (None, None, Some(_)) => {
                p.push("/vehicle", "is required with modes");
                None
            }
            (Some(_), _, _) => {
                p.push(
                    "/scenario",
                    "give either a scenario or vehicle and modes, not both",
                );
                None
            }
            (None, None, None) => {
                p.push("/vehicle", "is required (or give a scenario)");
                None
            }
        };
        let gains = planar
            .as_ref()
            .and_then(|pl| gains_of(self.control.as_ref(), law.as_ref(), pl, &mut p));
        let plan = planar
            .as_ref()
            .and_then(|pl| sweep_plan(self.sweep.as_ref(), pl, &mut p));
        self.burn_times(&mut p);
        p.into_result()?;
        match (planar, gains, plan) {
            (Some(a), Some(b), Some(c)) => Ok((a, b, c)),
            _ => Err(InvalidDocument::single("", "invalid document")),
        }
    }
}

/// Where the sweep goes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SweepPlan {
    /// The moving mode.
    pub mode: usize,
    /// First station.
    pub from: f64,
    /// Last station.
    pub to: f64,
    /// Number of stations.
    pub points: usize,
}

fn planar_direct(
    v: &PlanarVehicle,
    modes: &[PlanarMode],
    plane: Plane,
    p: &mut Problems,
) -> Option<Planar> {
    let before = p.0.len();
    p.positive("/vehicle/mass", v.mass);
    p.positive("/vehicle/inertia", v.inertia);
    if v.gimbal_distance == 0.0 {
        p.push(
            "/vehicle/gimbal_distance",
            "the gimbal must not be at the CG (the thrust would have no moment arm)",
        );
    } else {
        p.positive("/vehicle/gimbal_distance", v.gimbal_distance);
    }
    p.positive("/vehicle/axial_acceleration", v.axial_acceleration);
    let extent = match v.length {
        Some(len) if p.positive("/vehicle/length", len) => {
            let h = v.cg_height.unwrap_or(len / 2.0);
            if !(h.is_finite() && (0.0..=len).contains(&h)) {
                p.push(
                    "/vehicle/cg_height",
                    format!("must lie on the vehicle, in [0, {len}] m"),
                );
                None
            } else {
                if v.gimbal_distance > h {
                    p.push(
                        "/vehicle/gimbal_distance",
                        format!(
                            "the gimbal {} m aft of the CG is beyond the aft end ({h} m aft)",
                            v.gimbal_distance
                        ),
                    );
                }
                Some([-h, len - h])
            }
        }
        Some(_) => None,
        None => {
            if v.cg_height.is_some() {
                p.push("/vehicle/cg_height", "only applies with a length");
            }
            None
        }
    };
    if modes.is_empty() {
        p.push("/modes", "must list at least one mode");
    }
    if modes.len() > MAX_MODES {
        p.push(
            "/modes",
            format!("at most {MAX_MODES} modes, found {}", modes.len()),
        );
    }
    let mut slosh_mass = 0.0;
    for (i, m) in modes.iter().enumerate() {
        let at = |f: &str| format!("/modes/{i}/{f}");
        p.positive(&at("mass"), m.mass);
        if m.frequency == 0.0 {
            p.push(
                at("frequency"),
                "must not be zero (a mode without restoring force)",
            );
        } else {
            p.positive(&at("frequency"), m.frequency);
        }
        if p.finite(&at("station"), &[m.station])
            && let Some([aft, fwd]) = extent
            && !(aft..=fwd).contains(&m.station)
        {
            p.push(
                at("station"),
                format!(
                    "{} m is off the vehicle, which spans [{aft}, {fwd}] m from the CG",
                    m.station
                ),
            );
        }
        p.non_negative(&at("damping_ratio"), m.damping_ratio);
        if let Some(a) = m.damping_slope {
            p.non_negative(&at("damping_slope"), a);
        }
        slosh_mass += m.mass;
    }
    if p.0.len() > before {
        return None;
    }
    if slosh_mass >= v.mass {
        p.push(
            "/modes",
            format!(
                "the slosh masses ({} kg) must be less than the total mass ({} kg)",
                crate::document::problems::Number(slosh_mass),
                crate::document::problems::Number(v.mass)
            ),
        );
        return None;
    }
    let planar = Planar {
        mass: v.mass,
        inertia: v.inertia,
        gimbal_distance: v.gimbal_distance,
        axial_acceleration: v.axial_acceleration,
        modes: modes.to_vec(),
        labels: (0..modes.len()).map(|j| format!("mode {j}")).collect(),
        plane,
    };
    let rigid = planar.rigid_part().inertia[(0, 0)];
    if rigid <= 0.0 {
        p.push(
            "/vehicle/inertia",
            format!("{} kg·m² is less than the slosh masses alone give at their stations: the rigid part's inertia would be {rigid} kg·m²", v.inertia),
        );
        return None;
    }
    Some(planar)
}

/// The planar parameters of a scenario at time `t` in `plane`, and the scenario's control law
/// (its gimbal gains are the analysis's when it has them).
fn planar_from_scenario(
    s: &Scenario,
    t: f64,
    plane: Plane,
    p: &mut Problems,
) -> Option<(Planar, Option<Control>)> {
    if !(t.is_finite() && t >= 0.0) {
        p.push("/time", "must be a finite number ≥ 0");
        return None;
    }
    if s.duration.is_finite() && t > s.duration {
        p.push(
            "/time",
            format!("is after the scenario's end ({} s)", s.duration),
        );
        return None;
    }
    let (system, labels) = match s.validate_at("/scenario") {
        // With tanks: their parameters and the rigid body as they are at `t`.
        Ok(sys) => sys.frozen_labelled(t),
        Err(e) => {
            p.0.extend(e.errors);
            return None;
        }
    };
    if system.modes.is_empty() {
        p.push("/scenario/slosh", "must list at least one mode");
        return None;
    }
    let composite = system.composite();
    let (total, cg) = (composite.mass, composite.cg);
    let axis = match plane {
        Plane::Pitch => 1,
        Plane::Yaw => 2,
    };
    let thrust = system.thrust.at(t);
    let k3 = thrust / total;
    if !(k3.is_finite() && k3 > 0.0) {
        p.push(
            "/scenario/thrust/magnitude",
            format!("the danger zone needs thrust: it is {thrust} N at t = {t} s"),
        );
        return None;
    }
    let l_g = cg[0] - system.thrust_point[0];
    if !(l_g.is_finite() && l_g > 0.0) {
        p.push(
            "/scenario/thrust/point",
            format!(
                "the gimbal must be aft of the composite CG (x = {:.6} m); it is {l_g} m aft",
                cg[0]
            ),
        );
        return None;
    }
    let modes = system
        .modes
        .iter()
        .map(|m| {
            let omega = m.natural_frequency(k3);
            let c_equiv = match m.analogy {
                Analogy::Msd => m.damping,
                Analogy::Pendulum => m.damping / (m.length * m.length),
            };
            PlanarMode {
                mass: m.mass,
                frequency: omega,
                station: m.neutral()[0] - cg[0],
                damping_ratio: if omega > 0.0 {
                    c_equiv / (2.0 * m.mass * omega)
                } else {
                    0.0
                },
                damping_slope: None,
            }
        })
        .collect::<Vec<_>>();
    for (i, m) in modes.iter().enumerate() {
        if !(m.frequency.is_finite() && m.frequency > 0.0) {
            let kind = match &s.slosh[i] {
                SloshMode::Msd { .. } => "stiffness",
                SloshMode::Pendulum { .. } => "length",
                SloshMode::Mode { .. } => "frequency",
            };
            p.push(
                format!("/scenario/slosh/{i}/{kind}"),
                "gives a zero slosh frequency",
            );
            return None;
        }
    }
    let planar = Planar {
        mass: total,
        inertia: composite.inertia[(axis, axis)],
        gimbal_distance: l_g,
        axial_acceleration: k3,
        modes,
        labels,
        plane,
    };
    Some((planar, system.control))
}

/// The gains of the analysis: the scenario's gimbal law when it has one (the law the run flies),
/// else the document's `control`, else chosen for a rigid-body bandwidth of 1 rad/s and damping
/// 0.7. Giving both the scenario's law and `control` is refused: the answer would be for gains
/// the scenario does not fly, or the document's would be ignored.
fn gains_of(
    spec: Option<&ControlSpec>,
    law: Option<&Control>,
    pl: &Planar,
    p: &mut Problems,
) -> Option<Gains> {
    let torque_per_rad = pl.mass * pl.axial_acceleration * pl.gimbal_distance;
    let from_bandwidth = |wn: f64, zeta: f64| Gains {
        kp: wn * wn * pl.inertia / torque_per_rad,
        kd: 2.0 * zeta * wn * pl.inertia / torque_per_rad,
        source: GainsSource::Bandwidth,
    };
    if let Some(g) = law.and_then(|c| c.gimbal) {
        if spec.is_some() {
            p.push(
                "/control",
                format!(
                    "the scenario's control.gimbal sets the gains (kp {}, kd {}): give them in one place",
                    g.kp, g.kd
                ),
            );
            return None;
        }
        return Some(Gains {
            kp: g.kp,
            kd: g.kd,
            source: GainsSource::Scenario,
        });
    }
    let Some(c) = spec else {
        return Some(from_bandwidth(1.0, 0.7));
    };
    match (c.kp, c.kd, c.bandwidth, c.damping) {
        (Some(kp), Some(kd), None, None) => {
            let ok = p.positive("/control/kp", kp) & p.positive("/control/kd", kd);
            ok.then_some(Gains {
                kp,
                kd,
                source: GainsSource::Document,
            })
        }
        (None, None, bw, d) => {
            let wn = bw.unwrap_or(1.0);
            let zeta = d.unwrap_or(0.7);
            let ok = p.positive("/control/bandwidth", wn) & p.positive("/control/damping", zeta);
            ok.then(|| from_bandwidth(wn, zeta))
        }
        _ => {
            p.push(
                "/control",
                "give both kp and kd, or a bandwidth and/or damping, not a mix",
            );
            None
        }
    }
}

/// What the linear analysis leaves out of a scenario's control law, for the answer's notes: it
/// is the continuous PD law `δ = −(K_p θ + K_d θ̇)`, unsaturated.
fn law_notes(law: Option<&Control>) -> Vec<String> {
    let Some(c) = law else {
        return Vec::new();
    };
    let mut left_out = Vec::new();
    if let Some(g) = c.gimbal {
        if let Some(tau) = g.time_constant {
            left_out.push(format!("the actuator lag ({tau} s)"));
        }
        if let Some(r) = g.rate_limit {
            left_out.push(format!("the rate limit ({r} rad/s)"));
        }
        if let Some(l) = g.limit {
            left_out.push(format!("the angle limit ({l} rad)"));
        }
    }
    if let Some(t) = c.period {
        left_out.push(format!(
            "the sampling at {} Hz (a zero-order hold lags the loop by ωT/2)",
            1.0 / t
        ));
    }
    if c.rcs.is_some() {
        left_out.push("reaction control".to_string());
    }
    if left_out.is_empty() {
        return Vec::new();
    }
    vec![format!(
        "the analysis uses the scenario's gimbal gains as the continuous, unsaturated PD law; it leaves out {}",
        left_out.join(", ")
    )]
}

fn sweep_plan(spec: Option<&SweepSpec>, pl: &Planar, p: &mut Problems) -> Option<SweepPlan> {
    let mode = spec.map(|s| s.mode).unwrap_or(0);
    if mode >= pl.modes.len() {
        p.push(
            "/sweep/mode",
            format!(
                "there are {} modes; the index must be below that",
                pl.modes.len()
            ),
        );
        return None;
    }
    let [aft, fwd] = pl.k3_extended(mode);
    let width = fwd - aft;
    let from = spec.and_then(|s| s.from).unwrap_or(aft - width);
    let to = spec.and_then(|s| s.to).unwrap_or(fwd + width);
    let points = spec.and_then(|s| s.points).unwrap_or(401);
    let ok = p.finite("/sweep/from", &[from]) & p.finite("/sweep/to", &[to]);
    if ok && to <= from {
        p.push("/sweep/to", "must be greater than from");
    }
    if !(2..=MAX_SWEEP_POINTS).contains(&points) {
        p.push(
            "/sweep/points",
            format!("must be between 2 and {MAX_SWEEP_POINTS}, found {points}"),
        );
    }
    Some(SweepPlan {
        mode,
        from,
        to,
        points,
    })
}

impl Planar {
    /// `x_cp = I/(m_T l_g)`.
    pub fn centre_of_percussion(&self) -> f64 {
        self.inertia / (self.mass * self.gimbal_distance)
    }

    /// The k3-extended zone of mode `j`.
    pub fn k3_extended(&self, j: usize) -> [f64; 2] {
        let m = &self.modes[j];
        let w2 = m.frequency * m.frequency;
        [
            -self.axial_acceleration * (self.mass - m.mass) / (self.mass * w2),
            self.centre_of_percussion(),
        ]
    }

    /// The rigid part (every slosh mass removed): its mass `m_r`, its CG station `c0` (so that the
    /// composite CG stays at 0) and its own pitch inertia `I − Σ m l² − m_r c0²`.
    pub fn rigid_part(&self) -> MassProperties {
        let slosh: f64 = self.modes.iter().map(|m| m.mass).sum();
        let m_r = self.mass - slosh;
        let c0 = -self.modes.iter().map(|m| m.mass * m.station).sum::<f64>() / m_r;
        let j = self.inertia
            - self
                .modes
                .iter()
                .map(|m| m.mass * m.station * m.station)
                .sum::<f64>()
            - m_r * c0 * c0;
        MassProperties {
            mass: m_r,
            cg: Vector3::new(c0, 0.0, 0.0),
            inertia: Matrix3::from_diagonal_element(j),
        }
    }

    /// The 3-D system of these parameters: composite CG at O, modes on the thrust axis, no
    /// gravity, thrust `m_T k3` from the gimbal at `(−l_g, 0, 0)`; MSD modes, or their pendulum
    /// equivalents (hinge at `l + L`, `c = 2 ζ m ω L²`).
    pub fn system(&self, analogy: Analogy) -> System {
        let rigid = self.rigid_part();
        let mapping = match analogy {
            Analogy::Msd => AnalogyMap::Msd,
            Analogy::Pendulum => AnalogyMap::PendulumMassAligned,
        };
        let modes = self
            .modes
            .iter()
            .map(|m| {
                Mode::mapped(
                    mapping,
                    m.mass,
                    m.frequency,
                    m.damping_ratio,
                    Vector3::new(m.station, 0.0, 0.0),
                    self.axial_acceleration,
                )
            })
            .collect();
        System {
            gravity: Vector3::zeros(),
            mass: rigid.mass,
            cg: rigid.cg,
            inertia: rigid.inertia,
            thrust_point: Vector3::new(-self.gimbal_distance, 0.0, 0.0),
            thrust_direction: Vector3::x(),
            thrust: Profile::Constant(self.mass * self.axial_acceleration),
            torque: Profile::Constant([0.0; 3]),
            modes,
            position: Vector3::zeros(),
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            rates: Vector3::zeros(),
            duration: 1.0,
            output_interval: 1.0,
            terms: slosh::TermSet::ALL,
            variant: "full",
            formulation: crate::document::scenario::Formulation::Multibody,
            lump: crate::document::scenario::Lump::Bob,
            settings: Settings::default(),
            control: None,
            tanks: Vec::new(),
            flow: crate::model::tank::flight::Flow::None,
            dry: rigid,
            tank_times: None,
        }
    }

    /// With mode `j` moved to `station` (everything else held).
    pub fn with_station(&self, j: usize, station: f64) -> Planar {
        let mut out = self.clone();
        out.modes[j].station = station;
        out
    }

    /// With only mode `j`.
    pub fn alone(&self, j: usize) -> Planar {
        let mut out = self.clone();
        out.modes = vec![self.modes[j]];
        out.labels = self.labels.get(j).cloned().into_iter().collect();
        out
    }

    /// With mode `j`'s damping ratio set.
    pub fn with_damping(&self, j: usize, zeta: f64) -> Planar {
        let mut out = self.clone();
        out.modes[j].damping_ratio = zeta;
        out
    }
}

/// The vehicle inputs of a planar system at state `x` under PD control through the gimbal: the
/// thrust turns by `δ = −(K_p θ + K_d θ̇)` in the pitch plane (torque `+T l_g sin δ` about `y_b`).
fn controlled_inputs<T: RealField + Copy>(
    system: &System,
    gains: Gains,
    x: &[T],
    theta: T,
) -> VehicleInputs<T> {
    let mut v = vehicle_inputs(system, 0.0, x, &rotation(&x[6..10]), None);
    let delta = crate::model::control::pd(gains.kp, gains.kd, theta, v.omega[1]);
    let thrust: T = convert(system.thrust.at(0.0));
    v.thrust = Vector3::new(delta.cos(), T::zero(), delta.sin()) * thrust;
    v
}

/// The state matrix `A` of the closed loop linearised about steady thrusting flight, in the
/// state `(θ, θ̇, z_1, ż_1, …)`, with exact derivatives (dual numbers through the generated
/// full model).
pub fn state_matrix(system: &System, gains: Gains) -> Option<DMatrix<f64>> {
    let n = system.modes.len();
    let dim = 2 + 2 * n;
    let mut a = DMatrix::<f64>::zeros(dim, dim);
    let mut scratch = vec![ModeScratch::<Dual64>::default(); n];
    for col in 0..dim {
        let s: Vec<Dual64> = (0..dim)
            .map(|i| {
                if i == col {
                    Dual64::from_re(0.0).derivative()
                } else {
                    Dual64::from_re(0.0)
                }
            })
            .collect();
        let half = Dual64::from_re(0.5);
        let theta = s[0];
        let mut x = rest_state::<Dual64>(n);
        x[6] = (theta * half).cos();
        x[8] = (theta * half).sin();
        x[11] = s[1];
        for j in 0..n {
            let o = mode_offset(j);
            x[o + 1] = s[2 + 2 * j];
            x[o + 3] = s[3 + 2 * j];
        }
        let v = controlled_inputs(system, gains, &x, theta);
        let u = accelerations_from(system, slosh::Full::default(), &v, &x, &mut scratch).ok()?;
        let mut ds = vec![Dual64::from_re(0.0); dim];
        ds[0] = s[1];
        ds[1] = u[4];
        for j in 0..n {
            ds[2 + 2 * j] = s[3 + 2 * j];
            ds[3 + 2 * j] = scratch[j].qdd[1];
        }
        for (row, d) in ds.iter().enumerate() {
            a[(row, col)] = d.eps;
        }
    }
    Some(a)
}

/// Most QR sweeps the Schur decomposition may take (nalgebra's own default, 0, is unbounded).
/// A state matrix of a few dozen rows converges in tens; one that does not is refused.
pub const MAX_SCHUR_ITERATIONS: usize = 10_000;

/// Closed-loop eigenvalues `(re, im)` of a planar system with MSD or pendulum modes; `None` when
/// the linear model cannot be built (a vanishing pivot, a rigid part with no inertia left) or its
/// Schur decomposition does not converge within [`MAX_SCHUR_ITERATIONS`].
pub fn eigenvalues(planar: &Planar, gains: Gains, analogy: Analogy) -> Option<Vec<(f64, f64)>> {
    if planar.rigid_part().inertia[(0, 0)] <= 0.0 {
        return None;
    }
    let a = state_matrix(&planar.system(analogy), gains)?;
    let schur = nalgebra::linalg::Schur::try_new(a, f64::EPSILON, MAX_SCHUR_ITERATIONS)?;
    Some(
        schur
            .complex_eigenvalues()
            .iter()
            .map(|c| (c.re, c.im))
            .collect(),
    )
}

/// The largest real part of the closed-loop eigenvalues (1/s).
pub fn max_real_part(planar: &Planar, gains: Gains) -> Option<f64> {
    eigenvalues(planar, gains, Analogy::Msd)
        .map(|ev| ev.iter().map(|e| e.0).fold(f64::NEG_INFINITY, f64::max))
}

/// Smallest damping ratio of mode `j` (with the vehicle alone) that makes every root stable,
/// by bisection to 1e-7; 0 if it is stable undamped, `None` if ζ = 1 does not suffice.
pub fn required_damping_ratio(planar: &Planar, gains: Gains, j: usize) -> Option<f64> {
    let single = planar.alone(j);
    let unstable =
        |zeta: f64| max_real_part(&single.with_damping(0, zeta), gains).is_none_or(|r| r > NEUTRAL);
    if !unstable(0.0) {
        return Some(0.0);
    }
    if unstable(1.0) {
        return None;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while hi - lo > 1e-7 {
        let mid = 0.5 * (lo + hi);
        if unstable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(hi)
}

/// Validates and runs a danger-zone document: the analysis, the document's notes, and the
/// sweep over the burn when asked.
pub fn run(
    doc: &DangerZoneDocument,
    cancel: Option<&AtomicBool>,
) -> Result<DangerZoneAnswer, DangerZoneError> {
    let (planar, gains, plan) = doc.validate()?;
    let notes = doc.notes();
    let mut answer = analyse(&planar, gains, plan, cancel)?;
    answer.notes.extend(notes);
    answer.burn = burn::burn(doc, cancel)?;
    Ok(answer)
}

/// Runs the danger-zone analysis of a validated document.
pub fn analyse(
    planar: &Planar,
    gains: Gains,
    plan: SweepPlan,
    cancel: Option<&AtomicBool>,
) -> Result<DangerZoneAnswer, DangerZoneError> {
    let cancelled = || cancel.is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed));
    let cp = planar.centre_of_percussion();
    let mut modes = Vec::with_capacity(planar.modes.len());
    for (j, m) in planar.modes.iter().enumerate() {
        if cancelled() {
            return Err(DangerZoneError::Cancelled);
        }
        let w2 = m.frequency * m.frequency;
        let length = planar.axial_acceleration / w2;
        let mu = m.mass / planar.mass;
        let k3_extended = planar.k3_extended(j);
        let inside = m.station > k3_extended[0] && m.station < k3_extended[1];
        let margin = (m.station - k3_extended[0]).min(k3_extended[1] - m.station);
        let zeta_req = required_damping_ratio(planar, gains, j);
        let limit_cycle = match (zeta_req, m.damping_slope) {
            (Some(req), Some(alpha)) if inside && alpha > 0.0 && m.damping_ratio < req => {
                let a = (req - m.damping_ratio) / alpha;
                Some(LimitCycle {
                    amplitude: a,
                    amplitude_instantaneous_law: 0.75 * std::f64::consts::PI * a,
                })
            }
            _ => None,
        };
        modes.push(ModeZone {
            label: planar
                .labels
                .get(j)
                .cloned()
                .unwrap_or_else(|| format!("mode {j}")),
            station: m.station,
            pendulum_length: length,
            hinge_station: m.station + length,
            classical: [0.0, cp],
            k3_extended,
            pendulum_hinge: [mu * length, length + cp],
            inside,
            margin,
            required_damping_ratio: zeta_req,
            limit_cycle,
        });
    }
    let here = max_real_part(planar, gains).ok_or(DangerZoneError::Singular {
        station: planar.modes[plan.mode].station,
    })?;
    let growth = |station: f64| {
        max_real_part(&planar.with_station(plan.mode, station), gains)
            .ok_or(DangerZoneError::Singular { station })
    };
    // Stations where moving the mode would leave the rigid vehicle no inertia of its own (the
    // total inertia is held) have no physical model: they are skipped, and the answer says so.
    let physical =
        |station: f64| planar.with_station(plan.mode, station).rigid_part().inertia[(0, 0)] > 0.0;
    let mut curve = Vec::with_capacity(plan.points);
    let mut skipped: Vec<f64> = Vec::new();
    for i in 0..plan.points {
        if cancelled() {
            return Err(DangerZoneError::Cancelled);
        }
        let station = plan.from + (plan.to - plan.from) * i as f64 / (plan.points - 1) as f64;
        if !physical(station) {
            skipped.push(station);
            continue;
        }
        curve.push([station, growth(station)?]);
    }
    // Unstable runs of the sweep, their ends refined by bisection on the sign.
    let refine = |mut stable: f64, mut unstable: f64| -> Result<f64, DangerZoneError> {
        while (stable - unstable).abs() > 1e-7 {
            if cancelled() {
                return Err(DangerZoneError::Cancelled);
            }
            let mid = 0.5 * (stable + unstable);
            if !physical(mid) {
                break; // across a skipped stretch: the bound is as close as the sweep got
            }
            if growth(mid)? > NEUTRAL {
                unstable = mid;
            } else {
                stable = mid;
            }
        }
        Ok(0.5 * (stable + unstable))
    };
    let mut intervals = Vec::new();
    let mut start: Option<f64> = None;
    for i in 0..curve.len() {
        let [s, g] = curve[i];
        let bad = g > NEUTRAL;
        match (bad, start) {
            (true, None) => {
                start = Some(if i == 0 {
                    s
                } else {
                    refine(curve[i - 1][0], s)?
                });
            }
            (false, Some(a)) => {
                intervals.push([a, refine(s, curve[i - 1][0])?]);
                start = None;
            }
            _ => {}
        }
    }
    if let Some(a) = start {
        intervals.push([a, plan.to]);
    }
    let widest = intervals
        .iter()
        .copied()
        .max_by(|a, b| (a[1] - a[0]).total_cmp(&(b[1] - b[0])));
    let mut notes = Vec::new();
    if let (Some(first), Some(last)) = (skipped.first(), skipped.last()) {
        notes.push(format!(
            "{} sweep stations between {first} m and {last} m skipped: with the mode there the rigid vehicle would have no pitch inertia left (the total inertia is held)",
            skipped.len()
        ));
    }
    if planar.modes.len() > 1 {
        notes.push(format!(
            "{} modes: the analytic bounds and required damping treat each mode alone with the vehicle; only the numerical sweep (mode {} moving, the others held) accounts for their coupling",
            planar.modes.len(),
            plan.mode
        ));
    }
    Ok(DangerZoneAnswer {
        plane: planar.plane,
        mass: planar.mass,
        inertia: planar.inertia,
        gimbal_distance: planar.gimbal_distance,
        axial_acceleration: planar.axial_acceleration,
        control: gains,
        centre_of_percussion: cp,
        modes,
        max_real_part: here,
        stable: here <= NEUTRAL,
        sweep: SweepAnswer {
            mode: plan.mode,
            unstable_interval: widest,
            unstable_intervals: intervals,
            max_real_part: curve,
        },
        notes,
        burn: None,
    })
}

/// Parses, validates and analyses a danger-zone document.
pub fn danger_zone_json(
    json: &str,
    cancel: Option<&AtomicBool>,
) -> Result<DangerZoneAnswer, DangerZoneError> {
    let doc = DangerZoneDocument::from_json(json)?;
    let (planar, gains, plan) = doc.validate()?;
    let mut answer = analyse(&planar, gains, plan, cancel)?;
    answer.notes.extend(doc.notes());
    answer.burn = burn::burn(&doc, cancel)?;
    Ok(answer)
}

/// The nonlinear closed loop: the full model with the PD gimbal law, for checking the linear
/// prediction in the time domain.
pub struct ClosedLoop<'a> {
    system: &'a System,
    gains: Gains,
    scratch: Vec<ModeScratch<f64>>,
}

impl<'a> ClosedLoop<'a> {
    /// The closed loop of a planar system (from [`Planar::system`]).
    pub fn new(system: &'a System, gains: Gains) -> Self {
        ClosedLoop {
            system,
            gains,
            scratch: vec![ModeScratch::default(); system.modes.len()],
        }
    }
}

/// Pitch angle of a quaternion of pure pitch (rotation about `y_b`).
fn pitch(x: &[f64]) -> f64 {
    2.0 * x[8].atan2(x[6])
}

impl OdeSystem for ClosedLoop<'_> {
    fn dim(&self) -> usize {
        state_len(self.system.modes.len())
    }

    fn dynamic_dim(&self) -> usize {
        dynamic_len(self.system.modes.len())
    }

    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SolveError> {
        let v = controlled_inputs(self.system, self.gains, x, pitch(x));
        let u = accelerations_from(
            self.system,
            slosh::Full::default(),
            &v,
            x,
            &mut self.scratch,
        )
        .map_err(|error| SolveError::Dynamics { t, error })?;
        let r = rotation(&x[6..10]);
        write_derivative(x, &r, &u, self.scratch.iter().map(|s| s.qdd), dx);
        Ok(())
    }

    fn project(&self, x: &mut [f64]) {
        normalise_attitude(x);
    }
}

/// Simulates the nonlinear closed loop of `planar` (MSD modes) for `duration` seconds from an
/// initial lateral displacement `z0` of every mode; returns `(t, z of every mode)` every
/// `interval` seconds.
pub fn closed_loop_response(
    planar: &Planar,
    gains: Gains,
    z0: f64,
    duration: f64,
    interval: f64,
) -> Result<Vec<(f64, Vec<f64>)>, SolveError> {
    let system = planar.system(Analogy::Msd);
    let n = system.modes.len();
    let mut x0 = rest_state::<f64>(n);
    for j in 0..n {
        x0[mode_offset(j) + 1] = z0;
    }
    let mut ode = ClosedLoop::new(&system, gains);
    let samples = crate::model::system::sample_count(duration, interval);
    let mut out = Vec::with_capacity(samples);
    solve(
        &mut ode,
        &x0,
        &Sampling {
            interval,
            samples,
            breakpoints: &[],
        },
        &Settings::default(),
        Budget {
            max_steps: 5_000_000,
            cancel: None,
        },
        |_, t, x| {
            out.push((t, (0..n).map(|j| x[mode_offset(j) + 1]).collect()));
        },
    )?;
    Ok(out)
}
