//! The danger zone of a planar problem: the analytic bounds of each mode, its margin and the damping
//! it needs, the limit cycle an amplitude-dependent damping settles on, and the numerical sweep of
//! the linearised full model.

use super::answer::*;
use super::burn;
use super::document::*;
use super::linear::*;
use super::planar::*;
use std::sync::atomic::AtomicBool;

/// Validates and runs a danger-zone document: the analysis, the document's notes, and the
/// sweep over the burn when asked.
pub fn run(
    doc: &DangerZoneDocument,
    cancel: Option<&AtomicBool>,
) -> Result<DangerZoneAnswer, DangerZoneError> {
    let (planar, gains, plan) = doc.validate_until(cancel)?;
    let notes = doc.notes_until(cancel)?;
    let mut answer = analyse(&planar, gains, plan, cancel)?;
    answer.notes.extend(notes);
    answer.burn = burn::burn(doc, cancel)?;
    Ok(crate::document::finite::checked(answer)?)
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
        let (limit_cycle, no_limit_cycle) = limit_cycle(m, inside, zeta_req);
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
            no_limit_cycle,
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

/// The limit cycle of mode `m` (inside the zone or not, needing `required`), or why it has none.
fn limit_cycle(
    m: &PlanarMode,
    inside: bool,
    required: Option<f64>,
) -> (Option<LimitCycle>, Option<NoLimitCycle>) {
    use crate::model::mode::{AmplitudeLaw, LawKind};
    let law = |kind| AmplitudeLaw {
        ratio: m.damping_ratio,
        slope: m.damping_slope.unwrap_or(0.0),
        kind,
        power: m.damping_power,
    };
    let why = match required {
        _ if !inside => NoLimitCycle::OutsideZone,
        None => NoLimitCycle::NotStabilisable,
        Some(req) if m.damping_ratio >= req => NoLimitCycle::DampedEnough,
        Some(_) if m.damping_slope.is_none_or(|a| a <= 0.0) => NoLimitCycle::LinearDamping,
        Some(req) => {
            let cycle = law(LawKind::Amplitude)
                .limit_cycle(req)
                .zip(law(LawKind::Instantaneous).limit_cycle(req));
            return match cycle {
                Some((amplitude, instantaneous)) => (
                    Some(LimitCycle {
                        amplitude,
                        amplitude_instantaneous_law: instantaneous,
                    }),
                    None,
                ),
                None => (None, Some(NoLimitCycle::LinearDamping)),
            };
        }
    };
    (None, Some(why))
}
