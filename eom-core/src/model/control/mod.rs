//! Attitude control in a scenario (docs/campaigns.md): a commanded attitude, PD control through the
//! engine gimbal with its actuator, and on/off reaction control.
//!
//! The attitude error is the small-rotation vector of `q_cmd⁻¹ ⊗ q`, `θ = 2 vec(q_err)` with the
//! scalar part made positive (B components). The engine turns by a pitch angle
//! `δ_p = −(k_p θ_y + k_d ω_y)` and a yaw angle `δ_y = −(k_p θ_z + k_d ω_z)`, and the thrust direction
//! in B is `(cos δ_p cos δ_y, −cos δ_p sin δ_y, sin δ_p)`, applied at the gimbal point. With the engine
//! aft of the centre of mass both angles restore their axis; roll is not controlled by the gimbal.
//! In the pitch plane this is exactly the law of the danger-zone analysis, `δ = −(K_p θ + K_d θ̇)`.
//!
//! **Continuous** (no `sample_rate`): the law is evaluated at every stage of every step from that
//! stage's state, the angle limit saturating each angle. **Sampled** (`sample_rate` in Hz): the
//! controller reads the state at `t_k = k/f`, the integrator stopping there as at a profile knot,
//! and holds its outputs until `t_{k+1}` ([`sampled`]). The actuator then follows the held,
//! angle-limited command as a first-order lag whose rate saturates at `rate_limit`, in closed
//! form between samples, and the reaction-control logic fires its jets on the sample grid. The
//! lag, the rate limit and reaction control need the sampled controller: a flight computer's
//! law is discrete, and a continuous actuator would add states to every model's state vector
//! for no analysis this project runs.

pub mod sampled;

pub use crate::document::control::{MAX_CONTROL_SAMPLES, MAX_SAMPLE_RATE};

use crate::document::control::{ControlSection, RcsSection};
use crate::document::problems::Problems;
use crate::document::profile::Profile;
use nalgebra::{RealField, Vector3, convert};

/// The validated control law of a system.
#[derive(Clone, Debug, PartialEq)]
pub struct Control {
    /// The commanded attitude (unit quaternions `[w, x, y, z]`).
    pub command: Profile<[f64; 4]>,
    /// The gimbal's law and actuator; `None`: the thrust keeps its open-loop direction.
    pub gimbal: Option<Gimbal>,
    /// Reaction control (only with a sampled controller).
    pub rcs: Option<Rcs>,
    /// The controller's sample period (s); `None`: continuous.
    pub period: Option<f64>,
}

/// The validated gimbal law and its actuator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gimbal {
    /// Proportional gain (rad/rad).
    pub kp: f64,
    /// Derivative gain (rad per rad/s).
    pub kd: f64,
    /// Angle limit (rad).
    pub limit: Option<f64>,
    /// Rate limit (rad/s; sampled controller only).
    pub rate_limit: Option<f64>,
    /// Actuator time constant (s; sampled controller only).
    pub time_constant: Option<f64>,
}

/// The validated reaction control.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rcs {
    /// Which of roll, pitch, yaw it controls.
    pub axes: [bool; 3],
    /// Torque of a firing (N·m).
    pub torque: f64,
    /// Attitude deadband (rad).
    pub deadband: f64,
    /// Rate deadband (rad/s); `None`: the switching line is `s = θ`.
    pub rate_deadband: Option<f64>,
    /// Minimum on-time (s).
    pub min_on_time: f64,
}

impl Control {
    /// Validates a `control` section (pointers under `at`) of a run of `duration` seconds,
    /// holding `initial` when no command is given.
    pub fn from_section(
        section: &ControlSection,
        initial: [f64; 4],
        duration: f64,
        at: &dyn Fn(&str) -> String,
        p: &mut Problems,
    ) -> Option<Control> {
        let period = Self::period_of(section.sample_rate, duration, at, p);
        let needs_sampling = |p: &mut Problems, field: &str, what: &str| {
            if period.is_none() {
                p.push(
                    at(field),
                    format!("{what} needs a sampled controller: give /control/sample_rate (Hz)"),
                );
            }
        };
        let gimbal = section.gimbal.as_ref().and_then(|g| {
            let mut ok = p.non_negative(&at("/control/gimbal/kp"), g.kp)
                & p.non_negative(&at("/control/gimbal/kd"), g.kd);
            for (field, v) in [
                ("limit", g.limit),
                ("rate_limit", g.rate_limit),
                ("time_constant", g.time_constant),
            ] {
                if let Some(v) = v {
                    ok &= p.positive(&at(&format!("/control/gimbal/{field}")), v);
                }
            }
            // A gimbal turns the thrust by less than a right angle (3.2 rad was accepted).
            if let Some(limit) = g.limit
                && limit > std::f64::consts::FRAC_PI_2
            {
                p.push(
                    at("/control/gimbal/limit"),
                    format!("must be at most π/2 (1.5708) rad, found {limit}"),
                );
                ok = false;
            }
            if g.rate_limit.is_some() {
                needs_sampling(p, "/control/gimbal/rate_limit", "a rate limit");
            }
            if g.time_constant.is_some() {
                needs_sampling(p, "/control/gimbal/time_constant", "an actuator lag");
            }
            ok.then_some(Gimbal {
                kp: g.kp,
                kd: g.kd,
                limit: g.limit,
                rate_limit: g.rate_limit,
                time_constant: g.time_constant,
            })
        });
        let rcs = section.rcs.as_ref().and_then(|r| {
            needs_sampling(p, "/control/rcs", "reaction control");
            Self::rcs_of(r, at, p)
        });
        let command = match section.command.as_ref() {
            None => Profile::Constant(initial),
            Some(c) => {
                let pointer = at("/control/command/attitude");
                let values: Vec<[f64; 4]> = match &c.attitude {
                    Profile::Constant(q) => vec![*q],
                    Profile::Table(t) => {
                        if t.t.is_empty()
                            || t.t.len() != t.value.len()
                            || t.t.windows(2).any(|w| {
                                w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater)
                            })
                            || !t.t.iter().all(|v| v.is_finite())
                        {
                            p.push(
                                pointer.clone(),
                                "needs strictly increasing, finite knots `t`, one quaternion each",
                            );
                        }
                        t.value.clone()
                    }
                };
                for (i, q) in values.iter().enumerate() {
                    let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
                    if !(norm.is_finite()
                        && (norm - 1.0).abs() <= crate::document::scenario::ATTITUDE_NORM_TOLERANCE)
                    {
                        p.push(
                            format!("{pointer}/{i}"),
                            format!("must be a unit quaternion, its norm is {norm}"),
                        );
                    }
                }
                c.attitude.clone()
            }
        };
        Some(Control {
            command,
            gimbal,
            rcs,
            period,
        })
    }

    /// The sample period of `sample_rate` (absent or 0: continuous), bounded so that a run has
    /// at most [`MAX_CONTROL_SAMPLES`] controller samples.
    fn period_of(
        rate: Option<f64>,
        duration: f64,
        at: &dyn Fn(&str) -> String,
        p: &mut Problems,
    ) -> Option<f64> {
        let rate = rate.filter(|&r| r != 0.0)?;
        let pointer = at("/control/sample_rate");
        if !(rate.is_finite() && rate > 0.0 && rate <= MAX_SAMPLE_RATE) {
            p.push(
                pointer,
                format!(
                    "must be 0 (continuous) or a rate in (0, {MAX_SAMPLE_RATE}] Hz, found {rate}"
                ),
            );
            return None;
        }
        if duration.is_finite() && duration * rate > MAX_CONTROL_SAMPLES {
            p.push(
                pointer,
                format!(
                    "gives {:.0} controller samples over the duration; at most {MAX_CONTROL_SAMPLES:.0}",
                    duration * rate
                ),
            );
            return None;
        }
        Some(1.0 / rate)
    }

    /// Validates the reaction control section.
    fn rcs_of(r: &RcsSection, at: &dyn Fn(&str) -> String, p: &mut Problems) -> Option<Rcs> {
        let mut axes = [false; 3];
        let mut ok = true;
        if r.axes.is_empty() {
            p.push(
                at("/control/rcs/axes"),
                "must name at least one of roll, pitch, yaw",
            );
            ok = false;
        }
        for (i, axis) in r.axes.iter().enumerate() {
            let k = *axis as usize;
            if axes[k] {
                p.push(at(&format!("/control/rcs/axes/{i}")), "names an axis twice");
                ok = false;
            }
            axes[k] = true;
        }
        ok &= p.positive(&at("/control/rcs/torque"), r.torque)
            & p.positive(&at("/control/rcs/deadband"), r.deadband);
        if let Some(v) = r.rate_deadband {
            ok &= p.positive(&at("/control/rcs/rate_deadband"), v);
        }
        if let Some(v) = r.min_on_time {
            ok &= p.non_negative(&at("/control/rcs/min_on_time"), v);
        }
        ok.then_some(Rcs {
            axes,
            torque: r.torque,
            deadband: r.deadband,
            rate_deadband: r.rate_deadband,
            min_on_time: r.min_on_time.unwrap_or(0.0),
        })
    }

    /// The attitude error `θ` (B) at time `t` of attitude `q` (`[w, x, y, z]`, any scalar type).
    #[inline]
    pub fn attitude_error<T: RealField + Copy>(&self, t: f64, q: &[T]) -> Vector3<T> {
        let c = self.command.at(t);
        let (cw, cx, cy, cz): (T, T, T, T) = (
            convert(c[0]),
            convert(-c[1]),
            convert(-c[2]),
            convert(-c[3]),
        );
        let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
        // q_err = conj(q_cmd) ⊗ q, Hamilton product.
        let ew = cw * w - cx * x - cy * y - cz * z;
        let ex = cw * x + cx * w + cy * z - cz * y;
        let ey = cw * y - cx * z + cy * w + cz * x;
        let ez = cw * z + cx * y - cy * x + cz * w;
        let two: T = convert(2.0);
        let sign = if ew < T::zero() { -two } else { two };
        Vector3::new(ex * sign, ey * sign, ez * sign)
    }

    /// The continuous law's gimbal angles `[δ_pitch, δ_yaw]` (rad) at time `t`, attitude `q` and
    /// rates `ω` (B), each saturated at the angle limit. For a sampled controller this is its
    /// command at a sample instant.
    #[inline]
    pub fn gimbal_angles<T: RealField + Copy>(
        &self,
        t: f64,
        q: &[T],
        omega: &Vector3<T>,
    ) -> Option<[T; 2]> {
        let g = self.gimbal.as_ref()?;
        let theta = self.attitude_error(t, q);
        let angles = [
            pd(g.kp, g.kd, theta[1], omega[1]),
            pd(g.kp, g.kd, theta[2], omega[2]),
        ];
        Some(match g.limit {
            None => angles,
            Some(limit) => {
                let limit: T = convert(limit);
                angles.map(|a| a.clamp(-limit, limit))
            }
        })
    }

    /// The thrust direction in B the gimbal gives, `(cos δ_p cos δ_y, −cos δ_p sin δ_y, sin δ_p)`.
    // Out of line: inlined into every right-hand side, its trigonometry slowed the open-loop
    // call measurably even where it never runs (docs/performance.md).
    #[inline(never)]
    pub fn thrust_direction<T: RealField + Copy>(
        &self,
        t: f64,
        q: &[T],
        omega: &Vector3<T>,
    ) -> Option<Vector3<T>> {
        self.gimbal_angles(t, q, omega).map(direction)
    }
}

/// The gimbal's PD law on one axis: the angle `δ = −(k_p θ + k_d ω)` (rad) for the attitude error
/// `θ` (rad) and the rate `ω` (rad/s) about it. The one law of the project: the attitude control
/// of a run and the danger zone's linearised loop both call it.
#[inline]
pub(crate) fn pd<T: RealField + Copy>(kp: f64, kd: f64, theta: T, omega: T) -> T {
    -(theta * convert(kp) + omega * convert(kd))
}

/// The thrust direction in B of gimbal angles `[δ_p, δ_y]`,
/// `(cos δ_p cos δ_y, −cos δ_p sin δ_y, sin δ_p)`.
#[inline]
pub fn direction<T: RealField + Copy>([dp, dy]: [T; 2]) -> Vector3<T> {
    Vector3::new(dp.cos() * dy.cos(), -(dp.cos() * dy.sin()), dp.sin())
}
