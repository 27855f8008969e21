//! Attitude control in a scenario (CAMPAIGNS.md): a commanded attitude, and PD control through the
//! engine gimbal.
//!
//! The attitude error is the small-rotation vector of `q_cmd⁻¹ ⊗ q`, `θ = 2 vec(q_err)` with the
//! scalar part made positive (B components). The engine turns by a pitch angle
//! `δ_p = −(k_p θ_y + k_d ω_y)` and a yaw angle `δ_y = −(k_p θ_z + k_d ω_z)`, and the thrust direction
//! in B is `(cos δ_p cos δ_y, −cos δ_p sin δ_y, sin δ_p)`, applied at the gimbal point. With the engine
//! aft of the centre of mass both angles restore their axis; roll is not controlled by the gimbal.
//! In the pitch plane this is exactly the law of the danger-zone analysis, `δ = −(K_p θ + K_d θ̇)`.
//!
//! This is the ideal law, evaluated at every stage of every step from that stage's state: no
//! angle or rate limit, no actuator lag, continuous. Those, reaction control and a sampled
//! controller are part of the contract that is not built yet; a document that asks for them is
//! refused at the field rather than run without them.

use crate::profile::{Lerp, Profile};
use crate::scenario::Problems;
use nalgebra::{RealField, Vector3, convert};
use serde::{Deserialize, Serialize};

/// The `control` section of a scenario.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlSection {
    /// What to point at (absent: hold the initial attitude).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub command: Option<Command>,
    /// PD control through the engine gimbal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gimbal: Option<GimbalLaw>,
    /// On/off reaction control (not built yet: refused).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rcs: Option<serde_json::Value>,
    /// Controller sample rate (Hz; absent or 0: continuous). Only continuous is built yet.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_rate: Option<f64>,
}

/// The commanded attitude.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Command {
    /// Quaternion profile `[w, x, y, z]`, body → inertial; shortest arc between knots.
    #[cfg_attr(feature = "openapi", schema(value_type = crate::profile::QuaternionProfile))]
    pub attitude: Profile<[f64; 4]>,
}

/// The gimbal's PD law and its actuator.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GimbalLaw {
    /// Proportional gain (rad of gimbal per rad of attitude error).
    pub kp: f64,
    /// Derivative gain (rad of gimbal per rad/s of rate).
    pub kd: f64,
    /// Angle limit (rad); not built yet: refused.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit: Option<f64>,
    /// Rate limit (rad/s); not built yet: refused.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_limit: Option<f64>,
    /// First-order actuator lag (s); not built yet: refused.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_constant: Option<f64>,
}

/// The validated control law of a system.
#[derive(Clone, Debug, PartialEq)]
pub struct Control {
    /// The commanded attitude (unit quaternions `[w, x, y, z]`).
    pub command: Profile<[f64; 4]>,
    /// `(k_p, k_d)` of the gimbal; `None`: the thrust keeps its open-loop direction.
    pub gimbal: Option<(f64, f64)>,
}

impl Lerp for [f64; 4] {
    /// Shortest-arc interpolation of two attitude quaternions (slerp), `s` from 0 to 1.
    fn lerp(a: [f64; 4], b: [f64; 4], s: f64) -> [f64; 4] {
        let qa = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            a[0], a[1], a[2], a[3],
        ));
        let mut qb = nalgebra::Quaternion::new(b[0], b[1], b[2], b[3]);
        if qa.coords.dot(&qb.coords) < 0.0 {
            qb = -qb;
        }
        let qb = nalgebra::UnitQuaternion::from_quaternion(qb);
        let q = qa.try_slerp(&qb, s, 1e-12).unwrap_or(qa);
        [q.w, q.i, q.j, q.k]
    }
}

impl Control {
    /// Validates a `control` section (pointers under `at`), holding `initial` when no command is
    /// given.
    pub fn from_section(
        section: &ControlSection,
        initial: [f64; 4],
        at: &dyn Fn(&str) -> String,
        p: &mut Problems,
    ) -> Option<Control> {
        let not_yet = |p: &mut Problems, field: &str| {
            p.push(
                at(field),
                "is not built yet: only the ideal, continuous gimbal law is (no limits, no lag, no reaction control)",
            );
        };
        if section.rcs.is_some() {
            not_yet(p, "/control/rcs");
        }
        if section.sample_rate.is_some_and(|r| r != 0.0) {
            not_yet(p, "/control/sample_rate");
        }
        let gimbal = section.gimbal.as_ref().and_then(|g| {
            for (field, v) in [
                ("limit", g.limit),
                ("rate_limit", g.rate_limit),
                ("time_constant", g.time_constant),
            ] {
                if v.is_some() {
                    not_yet(p, &format!("/control/gimbal/{field}"));
                }
            }
            let ok = p.non_negative(&at("/control/gimbal/kp"), g.kp)
                & p.non_negative(&at("/control/gimbal/kd"), g.kd);
            ok.then_some((g.kp, g.kd))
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
                        && (norm - 1.0).abs() <= crate::scenario::ATTITUDE_NORM_TOLERANCE)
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
        Some(Control { command, gimbal })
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

    /// The gimbal angles `[δ_pitch, δ_yaw]` (rad) at time `t`, attitude `q` and rates `ω` (B).
    #[inline]
    pub fn gimbal_angles<T: RealField + Copy>(
        &self,
        t: f64,
        q: &[T],
        omega: &Vector3<T>,
    ) -> Option<[T; 2]> {
        let (kp, kd) = self.gimbal?;
        let theta = self.attitude_error(t, q);
        let (kp, kd): (T, T) = (convert(kp), convert(kd));
        Some([
            -(kp * theta[1] + kd * omega[1]),
            -(kp * theta[2] + kd * omega[2]),
        ])
    }

    /// The thrust direction in B the gimbal gives, `(cos δ_p cos δ_y, −cos δ_p sin δ_y, sin δ_p)`.
    // Out of line: inlined into every right-hand side, its trigonometry slowed the open-loop
    // call measurably even where it never runs (the README's performance section).
    #[inline(never)]
    pub fn thrust_direction<T: RealField + Copy>(
        &self,
        t: f64,
        q: &[T],
        omega: &Vector3<T>,
    ) -> Option<Vector3<T>> {
        let [dp, dy] = self.gimbal_angles(t, q, omega)?;
        Some(Vector3::new(
            dp.cos() * dy.cos(),
            -(dp.cos() * dy.sin()),
            dp.sin(),
        ))
    }
}
