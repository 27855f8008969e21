//! The `control` section of a scenario (docs/campaigns.md): the commanded attitude, the gimbal's
//! PD law and its actuator, reaction control and the controller's sample rate, as written. The
//! law they make is [`crate::model::control`].

use crate::document::profile::Profile;
use serde::{Deserialize, Serialize};

/// Highest controller sample rate (Hz).
pub const MAX_SAMPLE_RATE: f64 = 10_000.0;
/// Most controller samples in one run (`duration × sample_rate`): each is a stop of the
/// integrator and an entry of the controller's history.
pub const MAX_CONTROL_SAMPLES: f64 = 1_000_000.0;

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
    /// On/off reaction control (needs `sample_rate`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rcs: Option<RcsSection>,
    /// Controller sample rate (Hz; absent or 0: continuous). Outputs are held between samples.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 10000.0))]
    pub sample_rate: Option<f64>,
}

/// A body axis of reaction control.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// About x_b.
    Roll,
    /// About y_b.
    Pitch,
    /// About z_b.
    Yaw,
}

/// On/off reaction control: per named axis a jet pair of torque `±torque` switched on the line
/// `s = θ + ω·(deadband/rate_deadband)`.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RcsSection {
    /// The controlled axes (each at most once).
    #[cfg_attr(feature = "openapi", schema(min_items = 1, max_items = 3))]
    pub axes: Vec<Axis>,
    /// Torque of a firing (N·m, > 0).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub torque: f64,
    /// Attitude deadband (rad, > 0): the jets fire when `|s|` exceeds it.
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub deadband: f64,
    /// Rate deadband (rad/s, > 0): sets the slope of the switching line (absent: `s = θ`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub rate_deadband: Option<f64>,
    /// Minimum on-time of a firing (s, ≥ 0; absent: one sample).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub min_on_time: Option<f64>,
}

/// The commanded attitude.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Command {
    /// Quaternion profile `[w, x, y, z]`, body → inertial; shortest arc between knots.
    #[cfg_attr(feature = "openapi", schema(value_type = crate::document::profile::QuaternionProfile))]
    pub attitude: Profile<[f64; 4]>,
}

/// The gimbal's PD law and its actuator.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GimbalLaw {
    /// Proportional gain (rad of gimbal per rad of attitude error).
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub kp: f64,
    /// Derivative gain (rad of gimbal per rad/s of rate).
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub kd: f64,
    /// Angle limit of each of the two angles (rad, > 0; absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub limit: Option<f64>,
    /// Rate limit of each angle (rad/s, > 0; absent: none). Needs `sample_rate`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub rate_limit: Option<f64>,
    /// Time constant of the first-order actuator lag (s, > 0; absent: none). Needs `sample_rate`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub time_constant: Option<f64>,
}
