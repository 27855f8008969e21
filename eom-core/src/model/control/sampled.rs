//! The sampled controller: what it reads at each sample instant, what it holds until the next,
//! and what the actuator and the jets do in between.
//!
//! **Sample instants** are `t_k = k·T`, `T = 1/sample_rate`; the integrator stops at each, as at a
//! profile knot ([`crate::solve::integrate::OdeSystem::sample`]), so the state read there is the state
//! at `t_k`, and the right-hand side is smooth inside every step.
//!
//! **The gimbal actuator** receives at `t_k` the law's command `c = sat(−(k_p θ + k_d ω))` (per
//! angle, saturated at `limit`) and follows it as a first-order lag whose rate saturates at
//! `rate_limit`, `δ̇ = sat_r((c − δ)/τ)`, from the angle `δ_k` it had at `t_k`. With `c` held the
//! response has a closed form: with gap `g = |c − δ|`, while `g > r τ` the angle moves at rate
//! `r` (a ramp), then `g` decays as `e^{−t/τ}`. Without a lag the ramp runs to `c`; with neither,
//! `δ = c` at once (zero-order hold). The angle is continuous across samples, never leaves
//! `±limit` (the command does not, and the response is a convex combination of `δ_k` and `c`),
//! and starts at 0: the engine on its axis.
//!
//! **Reaction control** per named axis: the switching function is
//! `s = θ + ω·(deadband/rate_deadband)` (`s = θ` without a rate deadband). At a sample, jets that
//! are off fire `−sign(s)·torque` when `|s| > deadband`; jets that are on stay on until both the
//! minimum on-time has passed and `s` is back inside the deadband on the side they fired from.
//! The torque is held between samples.

use super::Control;
use nalgebra::Vector3;

/// What the controller holds from one sample instant to the next.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Held {
    /// The sample instant (s).
    pub t: f64,
    /// The actuator's angles `[δ_p, δ_y]` at `t` (rad).
    pub start: [f64; 2],
    /// The angle-limited command `[c_p, c_y]` held from `t` (rad).
    pub command: [f64; 2],
    /// The reaction-control torque held from `t` (B, N·m).
    pub torque: [f64; 3],
}

impl Held {
    /// The gimbal angles at time `t ≥ self.t` (rad), the actuator following the held command.
    pub fn angles(&self, control: &Control, t: f64) -> [f64; 2] {
        let Some(g) = control.gimbal.as_ref() else {
            return [0.0; 2];
        };
        let dt = (t - self.t).max(0.0);
        [0, 1].map(|i| {
            actuator(
                self.start[i],
                self.command[i],
                dt,
                g.time_constant,
                g.rate_limit,
            )
        })
    }

    /// The instant inside this hold after `t` at which an angle's response changes form, the
    /// earliest of the two angles': where the rate limit lets go of the lag, or where a ramp
    /// without a lag arrives. The angle's rate is continuous at the first, its acceleration
    /// jumps; at the second the rate jumps. Either is a kink of the right-hand side that an
    /// integrator should stop at rather than step across. `None` past both, or without a
    /// rate limit (a pure lag is smooth).
    pub fn kink_after(&self, control: &Control, t: f64) -> Option<f64> {
        let g = control.gimbal.as_ref()?;
        let rate = g.rate_limit?;
        (0..2)
            .filter_map(|i| {
                let gap = (self.command[i] - self.start[i]).abs();
                let at = self.t + ramp_time(gap, g.time_constant, rate)?;
                (at > t + 1e-12 * t.abs().max(1.0)).then_some(at)
            })
            .reduce(f64::min)
    }

    /// The reaction-control torque (B, N·m).
    pub fn torque(&self) -> Vector3<f64> {
        Vector3::from(self.torque)
    }
}

/// How long the angle ramps at the rate limit `r` across a gap `gap` before the lag (or, without
/// one, the command) takes over: `(gap − r τ)/r`, or `gap/r`; `None` when it never ramps.
fn ramp_time(gap: f64, time_constant: Option<f64>, r: f64) -> Option<f64> {
    let ramp = (gap - r * time_constant.unwrap_or(0.0)) / r;
    (ramp > 0.0).then_some(ramp)
}

/// The angle at `dt` after a sample of an actuator that started at `start` and follows the
/// held `command` as `δ̇ = sat_r((c − δ)/τ)` (the module's closed form).
pub fn actuator(
    start: f64,
    command: f64,
    dt: f64,
    time_constant: Option<f64>,
    rate_limit: Option<f64>,
) -> f64 {
    let gap = command - start;
    let g0 = gap.abs();
    let remaining = match (time_constant, rate_limit) {
        (None, None) => 0.0,
        (None, Some(r)) => (g0 - r * dt).max(0.0),
        (Some(tau), None) => g0 * (-dt / tau).exp(),
        (Some(tau), Some(r)) => match ramp_time(g0, Some(tau), r) {
            // The lag's rate g/τ exceeds r until the gap has closed to r τ.
            None => g0 * (-dt / tau).exp(),
            Some(ramp) if dt <= ramp => g0 - r * dt,
            Some(ramp) => r * tau * (-(dt - ramp) / tau).exp(),
        },
    };
    command - gap.signum() * remaining
}

/// The sampled controller's state over a run: every sample's [`Held`] in time order (the
/// current one last) and the jets' firing state.
#[derive(Clone, Debug, Default)]
pub struct Sampler {
    history: Vec<Held>,
    /// Index of the next sample instant.
    next: usize,
    /// Per axis: when the current firing began (`None`: off).
    on_since: [Option<f64>; 3],
}

impl Sampler {
    /// A sampler for a system whose control is sampled; `None` for continuous control.
    pub fn for_control(control: Option<&Control>) -> Option<Sampler> {
        control.and_then(|c| c.period).map(|_| Sampler::default())
    }

    /// At a stop of the integrator at `(t, x)`: when `t` is the next sample instant, reads the
    /// state and holds the new outputs (the run restarting at `t = 0` clears the history).
    /// Returns whether the right-hand side at `t` changed: a jet switched, or a gimbal without
    /// lag or rate limit jumped to its new command (an actuator with either keeps its angle
    /// continuous across the sample, and only its rate changes).
    pub fn sample(&mut self, control: &Control, t: f64, x: &[f64]) -> bool {
        let Some(period) = control.period else {
            return false;
        };
        if t == 0.0 {
            *self = Sampler::default();
        }
        let t_k = self.next as f64 * period;
        if (t - t_k).abs() > 1e-9 * t_k.max(1.0) {
            return false;
        }
        self.next += 1;
        let start = self
            .history
            .last()
            .map_or([0.0; 2], |h| h.angles(control, t));
        let q = &x[6..10];
        let omega = Vector3::new(x[10], x[11], x[12]);
        let command = control.gimbal_angles(t, q, &omega).unwrap_or([0.0; 2]);
        let mut torque = self.history.last().map_or([0.0; 3], |h| h.torque);
        if let Some(rcs) = control.rcs.as_ref() {
            let theta = control.attitude_error(t, q);
            let slope = rcs.rate_deadband.map_or(0.0, |r| rcs.deadband / r);
            for a in (0..3).filter(|&a| rcs.axes[a]) {
                let s = theta[a] + omega[a] * slope;
                match self.on_since[a] {
                    Some(since) => {
                        // Fired with torque sign −sign(s): on while s stays out on that side.
                        let outside = -torque[a].signum() * s > rcs.deadband;
                        let young = t - since < rcs.min_on_time - 1e-9 * period;
                        if !(outside || young) {
                            self.on_since[a] = None;
                            torque[a] = 0.0;
                        }
                    }
                    None if s.abs() > rcs.deadband => {
                        self.on_since[a] = Some(t);
                        torque[a] = -s.signum() * rcs.torque;
                    }
                    None => {}
                }
            }
        }
        let jumps = match (self.history.last(), control.gimbal.as_ref()) {
            (None, _) => true,
            (Some(h), g) => {
                h.torque != torque
                    || g.is_some_and(|g| {
                        g.time_constant.is_none() && g.rate_limit.is_none() && start != command
                    })
            }
        };
        self.history.push(Held {
            t,
            start,
            command,
            torque,
        });
        jumps
    }

    /// The outputs held now (the last sample's).
    #[inline]
    pub fn current(&self) -> Option<&Held> {
        self.history.last()
    }

    /// The outputs held at time `t` of the run so far (the last sample at or before `t`).
    pub fn at(&self, t: f64) -> Option<&Held> {
        let i = self.history.partition_point(|h| h.t <= t + 1e-12);
        self.history.get(i.checked_sub(1)?)
    }

    /// Every sample of the run so far, in time order.
    pub fn history(&self) -> &[Held] {
        &self.history
    }
}

/// Reaction-control totals of a run, per axis `[roll, pitch, yaw]`.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RcsTotals {
    /// Firings (off → on, or a reversal).
    pub firings: [u64; 3],
    /// Time the jets were on (s).
    pub on_time: [f64; 3],
    /// Angular impulse `∫|torque| dt` (N·m·s).
    pub impulse: [f64; 3],
}

impl RcsTotals {
    /// The totals of a run's controller history up to `end` (s).
    pub fn of(history: &[Held], end: f64) -> RcsTotals {
        let mut totals = RcsTotals {
            firings: [0; 3],
            on_time: [0.0; 3],
            impulse: [0.0; 3],
        };
        let mut before = [0.0; 3];
        for (k, h) in history.iter().enumerate() {
            let until = history.get(k + 1).map_or(end, |n| n.t).min(end);
            let span = (until - h.t).max(0.0);
            for (a, &torque) in h.torque.iter().enumerate() {
                let reversed = (torque > 0.0) != (before[a] > 0.0);
                if torque != 0.0 && (before[a] == 0.0 || reversed) {
                    totals.firings[a] += 1;
                }
                if torque != 0.0 {
                    totals.on_time[a] += span;
                    totals.impulse[a] += torque.abs() * span;
                }
                before[a] = torque;
            }
        }
        totals
    }
}
