//! The danger zone over a burn: as the tanks drain and the engine throttles, each mode's mass,
//! frequency and station move, and so do the zone and the damping it takes to be stable. For a
//! scenario, the analysis at evenly spaced times from 0 to the end of the run — each reading the
//! scenario at that time ([`crate::model::system::System::frozen_at`]: the tanks' fill and the
//! acceleration then) — gives per mode its margin to the k3-extended zone and `ζ_req`, and the
//! linearised full model's growth rate with every mode at its station.

use super::{
    DangerZoneDocument, DangerZoneError, gains_of, max_real_part, planar_from_scenario,
    required_damping_ratio,
};
use crate::document::problems::Problems;
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;

/// Most times in a burn sweep.
pub const MAX_BURN_POINTS: usize = 201;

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

/// The analysis at every time of the burn (the document must be valid).
pub fn burn(
    doc: &DangerZoneDocument,
    cancel: Option<&AtomicBool>,
) -> Result<Option<Vec<BurnPoint>>, DangerZoneError> {
    let mut p = Problems::default();
    let (Some(times), Some(scenario)) = (doc.burn_times(&mut p), &doc.scenario) else {
        p.into_result()?;
        return Ok(None);
    };
    let plane = doc.plane.unwrap_or_default();
    let mut out = Vec::with_capacity(times.len());
    for t in times {
        if cancel.is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed)) {
            return Err(DangerZoneError::Cancelled);
        }
        let mut p = Problems::default();
        let planar = planar_from_scenario(scenario, t, plane, &mut p);
        let gains = planar
            .as_ref()
            .and_then(|(pl, law)| gains_of(doc.control.as_ref(), law.as_ref(), pl, &mut p));
        p.into_result()?;
        let (Some((planar, _)), Some(gains)) = (planar, gains) else {
            continue;
        };
        let modes = planar
            .modes
            .iter()
            .enumerate()
            .map(|(j, m)| {
                let zone = planar.k3_extended(j);
                BurnMode {
                    mass: m.mass,
                    frequency: m.frequency,
                    station: m.station,
                    margin: (m.station - zone[0]).min(zone[1] - m.station),
                    inside: m.station > zone[0] && m.station < zone[1],
                    required_damping_ratio: required_damping_ratio(&planar, gains, j),
                }
            })
            .collect();
        let growth = max_real_part(&planar, gains).ok_or(DangerZoneError::Singular {
            station: planar.modes.first().map_or(0.0, |m| m.station),
        })?;
        out.push(BurnPoint {
            time: t,
            axial_acceleration: planar.axial_acceleration,
            max_real_part: growth,
            modes,
        });
    }
    Ok(Some(out))
}
