//! The danger-zone document (planar parameters, or a scenario at a time and plane), its checks,
//! and the planar problem, gains and sweep it asks for.

use super::answer::DangerZoneError;
use super::planar::*;
use crate::document::parse::parse_document;
use crate::document::problems::{InvalidDocument, Problems};
use crate::document::scenario::{Scenario, SloshMode};
use crate::eom::slosh::Analogy;
use crate::model::control::Control;
use crate::model::validate::NotBuilt;
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;

/// Most sweep points in one request.
pub const MAX_SWEEP_POINTS: usize = 20_000;

/// Most modes in a danger-zone document.
pub const MAX_MODES: usize = 16;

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
    pub burn: Option<BurnSpec>,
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
        self.notes_until(None).unwrap_or_default()
    }

    /// As [`DangerZoneDocument::notes`], stopping with [`DangerZoneError::Cancelled`] when
    /// `cancel` is raised.
    pub fn notes_until(&self, cancel: Option<&AtomicBool>) -> Result<Vec<String>, DangerZoneError> {
        let Some(s) = &self.scenario else {
            return Ok(Vec::new());
        };
        let system = match s.validate_until("", cancel) {
            Ok(system) => system,
            Err(NotBuilt::Invalid(_)) => return Ok(Vec::new()),
            Err(NotBuilt::Cancelled) => return Err(DangerZoneError::Cancelled),
        };
        let mut notes = law_notes(system.control.as_ref());
        let Some(t) = self.time else {
            return Ok(notes);
        };
        // The one nominal acceleration: the thrust over the mass then, the tanks' drained.
        let (now, start) = (
            system.nominal_acceleration(t),
            system.nominal_acceleration(0.0),
        );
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
            return Ok(notes);
        }
        notes.push(format!(
            "at t = {t} s the axial acceleration is {now:.6} m/s², {start:.6} at t = 0: MSD mode(s) {} keep the frequency of their fixed stiffness, while a pendulum's follows the acceleration, so the same tank described both ways gets different required damping; describe it in `tanks` to have its parameters follow the fill and the acceleration",
            msd.join(", ")
        ));
        Ok(notes)
    }

    /// Parses a danger-zone document strictly.
    pub fn from_json(json: &str) -> Result<Self, InvalidDocument> {
        parse_document(json)
    }

    /// Validates the document into planar parameters, gains and the sweep; every problem named.
    pub fn validate(&self) -> Result<(Planar, Gains, SweepPlan), InvalidDocument> {
        match self.validate_until(None) {
            Ok(v) => Ok(v),
            Err(DangerZoneError::Invalid(e)) => Err(e),
            Err(_) => unreachable!("validation fails only as invalid, or cancelled by a flag"),
        }
    }

    /// As [`DangerZoneDocument::validate`], stopping with [`DangerZoneError::Cancelled`] when
    /// `cancel` is raised (between the scenario's tank tables).
    pub fn validate_until(
        &self,
        cancel: Option<&AtomicBool>,
    ) -> Result<(Planar, Gains, SweepPlan), DangerZoneError> {
        let mut p = Problems::default();
        let plane = self.plane.unwrap_or_default();
        let mut law = None;
        let planar = match (&self.scenario, &self.vehicle, &self.modes) {
            (Some(s), None, None) => {
                planar_from_scenario(s, self.time.unwrap_or(0.0), plane, cancel, &mut p)?.map(
                    |(pl, c)| {
                        law = c;
                        pl
                    },
                )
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
            _ => Err(InvalidDocument::single("", "invalid document").into()),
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

pub(super) fn planar_direct(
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
///
/// Only [`DangerZoneError::Cancelled`] is an error (`cancel` raised while the tanks' tables are
/// built); every problem of the scenario goes to `p`.
pub(super) fn planar_from_scenario(
    s: &Scenario,
    t: f64,
    plane: Plane,
    cancel: Option<&AtomicBool>,
    p: &mut Problems,
) -> Result<Option<(Planar, Option<Control>)>, DangerZoneError> {
    if !(t.is_finite() && t >= 0.0) {
        p.push("/time", "must be a finite number ≥ 0");
        return Ok(None);
    }
    if s.duration.is_finite() && t > s.duration {
        p.push(
            "/time",
            format!("is after the scenario's end ({} s)", s.duration),
        );
        return Ok(None);
    }
    let (system, labels) = match s.validate_until("/scenario", cancel) {
        // With tanks: their parameters and the rigid body as they are at `t`.
        Ok(sys) => sys.frozen_labelled(t),
        Err(NotBuilt::Invalid(e)) => {
            p.0.extend(e.errors);
            return Ok(None);
        }
        Err(NotBuilt::Cancelled) => return Err(DangerZoneError::Cancelled),
    };
    if system.modes.is_empty() {
        p.push("/scenario/slosh", "must list at least one mode");
        return Ok(None);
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
        return Ok(None);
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
        return Ok(None);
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
                // A damping law's slope: the zone's limit cycle of the mode (its linear part is
                // the ratio above).
                damping_slope: m.law.map(|law| law.slope),
                damping_power: m.law.map(|law| law.power).unwrap_or_default(),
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
            return Ok(None);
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
    Ok(Some((planar, system.control)))
}

/// The gains of the analysis: the scenario's gimbal law when it has one (the law the run flies),
/// else the document's `control`, else chosen for a rigid-body bandwidth of 1 rad/s and damping
/// 0.7. Giving both the scenario's law and `control` is refused: the answer would be for gains
/// the scenario does not fly, or the document's would be ignored.
pub(super) fn gains_of(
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
pub(super) fn law_notes(law: Option<&Control>) -> Vec<String> {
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

pub(super) fn sweep_plan(
    spec: Option<&SweepSpec>,
    pl: &Planar,
    p: &mut Problems,
) -> Option<SweepPlan> {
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

/// Most times in a burn sweep.
pub(crate) const MAX_BURN_POINTS: usize = 201;

/// The sweep over the burn (with a `scenario`).
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BurnSpec {
    /// Times from 0 to the end of the scenario, evenly spaced (2–201).
    #[cfg_attr(feature = "openapi", schema(minimum = 2, maximum = 201))]
    #[serde(deserialize_with = "crate::document::parse::whole")]
    pub points: usize,
}

impl DangerZoneDocument {
    /// The burn sweep's times, checked (`None` without `burn`).
    pub(crate) fn burn_times(&self, p: &mut Problems) -> Option<Vec<f64>> {
        let spec = self.burn?;
        let Some(s) = &self.scenario else {
            p.push("/burn", "needs a scenario (the burn is the scenario's)");
            return None;
        };
        if !(2..=MAX_BURN_POINTS).contains(&spec.points) {
            p.push(
                "/burn/points",
                format!("must be 2 to {MAX_BURN_POINTS}, found {}", spec.points),
            );
            return None;
        }
        let end = s.duration;
        (end.is_finite() && end > 0.0).then(|| {
            (0..spec.points)
                .map(|k| end * k as f64 / (spec.points - 1) as f64)
                .collect()
        })
    }
}
