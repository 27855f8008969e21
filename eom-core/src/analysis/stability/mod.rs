//! # Frequency-domain stability of the slosh-coupled attitude loop
//!
//! GN&C engineers sign off slosh stability in the frequency domain: the loop broken at the
//! actuator, its Bode and Nichols plots, the gain and phase margins at every crossing, and each
//! slosh mode classified as *gain stabilised* (its peak in the loop stays below 0 dB, so no phase
//! can make it unstable) or *phase stabilised* (its peak rises above 0 dB, and only its phase
//! keeps it from the critical point `L = −1`). The danger zone (`super::danger`) says where a
//! tank may sit; this says by how much a design clears it.
//!
//! **The loop.** The scenario frozen at `t` ([`linearize`]: the tanks' modes then, the thrust
//! then, the vehicle at its commanded attitude, the gimbal trimmed through the centre of mass)
//! is linearised exactly, in 3-D, both gimbal channels, every term. The law is
//! `δ = −K(s) θ`, `K(s) = k_p + k_d s` on each channel. Broken at the pitch command with the yaw
//! loop closed, the loop transfer is `L(s) = K(s) P(s)`, `P` the plant from `δ_p` to `θ_y`
//! (an off-centreline tank couples it to yaw and roll; the closed yaw loop is inside `P`), and
//! the closed loop is `1/(1 + L)`. Because `θ̇ = ω` in the linear model, `K P` is the output
//! `k_p θ_y + k_d ω_y` of the plant: proper, a state-space model of its own, which the answer
//! gives (`loop_model`) for python-control or MATLAB. A sampled controller adds its zero-order
//! hold `(1 − e^{−sT})/(sT)` to `L`; an actuator's lag is a state.
//!
//! **The numbers.** One real Schur form of the loop ([`schur`]) gives its poles and `L(jω)` on
//! the grid by a back substitution a frequency; the crossings are refined on the exact `L`
//! ([`margins`]); the closed loop's eigenvalues come from its own Schur form, each attributed
//! by its participation factors ([`mod@slice`]). The largest real
//! part in the pitch plane is the danger-zone sweep's at the same station.

pub mod answer;
pub mod document;
pub mod linearize;
pub mod margins;
pub mod schur;
pub mod slice;

pub use answer::*;
pub use document::*;

use crate::model::validate::NotBuilt;
use std::sync::atomic::{AtomicBool, Ordering};

/// Parses, validates and runs a stability document.
pub fn stability_json(
    json: &str,
    cancel: Option<&AtomicBool>,
) -> Result<StabilityAnswer, StabilityError> {
    run(&StabilityDocument::from_json(json)?, cancel)
}

/// Validates and runs a stability document: the analysis at its time, and at each slice.
pub fn run(
    doc: &StabilityDocument,
    cancel: Option<&AtomicBool>,
) -> Result<StabilityAnswer, StabilityError> {
    let request = doc.validate_until(cancel).map_err(|e| match e {
        NotBuilt::Invalid(e) => StabilityError::Invalid(e),
        NotBuilt::Cancelled => StabilityError::Cancelled,
    })?;
    let cancelled = || cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    let mut answer = slice::analyse_at(
        &request.system,
        request.time,
        request.channel,
        &request.frequencies,
    )?;
    if let Some(times) = &request.slices {
        let mut out = Vec::with_capacity(times.len());
        for &t in times {
            if cancelled() {
                return Err(StabilityError::Cancelled);
            }
            out.push(summary_at(
                &request.system,
                t,
                request.channel,
                &request.frequencies,
            )?);
        }
        answer.slices = Some(out);
    }
    Ok(crate::document::finite::checked(answer)?)
}

/// The loop's margins, growth and slosh peaks at `time`, with the fills and thrust then: one
/// slice of the burn, or one run's stability metrics in a campaign.
pub fn summary_at(
    system: &crate::model::system::System,
    time: f64,
    channel: Channel,
    frequencies: &[f64],
) -> Result<SliceSummary, StabilityError> {
    let a = slice::analyse_at(system, time, channel, frequencies)?;
    Ok(summary(system, &a))
}

/// The slice's summary: its margins, growth and peaks, with the fills and thrust then.
fn summary(system: &crate::model::system::System, a: &StabilityAnswer) -> SliceSummary {
    let smallest = |v: &mut dyn Iterator<Item = f64>| v.min_by(|x, y| x.abs().total_cmp(&y.abs()));
    let burnt = system.drain.burnt.at(a.time);
    SliceSummary {
        time: a.time,
        thrust: system.thrust.at(a.time),
        axial_acceleration: a.axial_acceleration,
        fills: system
            .tanks
            .iter()
            .map(|t| t.volume(burnt) * t.density)
            .collect(),
        gain_margin_db: smallest(&mut a.margins.gain.iter().map(|g| g.margin_db)),
        phase_margin_deg: smallest(&mut a.margins.phase.iter().map(|p| p.margin_deg)),
        max_real_part: a
            .eigenvalues
            .iter()
            .map(|e| e.re)
            .fold(f64::NEG_INFINITY, f64::max),
        slosh_peaks: a.slosh_peaks.clone(),
    }
}
