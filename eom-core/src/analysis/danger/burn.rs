//! The danger zone over a burn: as the tanks drain and the engine throttles, each mode's mass,
//! frequency and station move, and so do the zone and the damping it takes to be stable. For a
//! scenario, the analysis at evenly spaced times from 0 to the end of the run — each reading the
//! scenario at that time ([`crate::model::system::System::frozen_at`]: the tanks' fill and the
//! acceleration then) — gives per mode its margin to the k3-extended zone and `ζ_req`, and the
//! linearised full model's growth rate with every mode at its station.

use super::answer::{BurnMode, BurnPoint, DangerZoneError};
use super::document::{DangerZoneDocument, gains_of, planar_from_scenario};
use super::linear::{max_real_part, required_damping_ratio};
use crate::document::problems::Problems;
use std::sync::atomic::AtomicBool;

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
        let planar = planar_from_scenario(scenario, t, plane, cancel, &mut p)?;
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
