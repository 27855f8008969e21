//! The stability answer: the loop's response and margins, each slosh mode's peak, the closed
//! loop's eigenvalues, and the linear model for other tools.

use super::document::Channel;
use serde::{Deserialize, Serialize};

/// The stability answer.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StabilityAnswer {
    /// The time the scenario is frozen at (s).
    pub time: f64,
    /// The loop broken.
    #[serde(rename = "loop")]
    pub channel: Channel,
    /// The proper (axial) acceleration `k3 = T/m` at the operating point (m/s²).
    pub axial_acceleration: f64,
    /// The gimbal's gains `k_p` (rad/rad) and `k_d` (rad·s/rad).
    pub gains: Gains,
    /// The gimbal angles `[δ_p, δ_y]` that put the thrust through the centre of mass (rad).
    pub trim: [f64; 2],
    /// The gain, phase and delay margins.
    pub margins: Margins,
    /// Per slosh mode, its peak in the loop.
    pub slosh_peaks: Vec<SloshPeak>,
    /// The closed loop's eigenvalues (every loop closed), the exactly-zero ones of the body
    /// velocity and the uncontrolled roll left out, largest real part first.
    pub eigenvalues: Vec<Eigenvalue>,
    /// `L(jω)` on the grid.
    pub response: Response,
    /// The plant at the operating point, every loop open: `ẋ = A x + B u`, `y = C x + D u`.
    pub model: StateSpace,
    /// The loop `L` itself as a state-space model, the other loop closed (input: the broken
    /// command; output: `k_p θ + k_d ω` about the loop's axis; no hold): python-control's
    /// `ss(A, B, C, D)` of it gives the margins above (without `sample_rate`).
    pub loop_model: StateSpace,
    /// Time slices through the burn (with `times`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slices: Option<Vec<SliceSummary>>,
    /// What the analysis assumed or left out.
    pub notes: Vec<String>,
}

/// The gimbal law's gains.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// `k_p` (rad/rad).
    pub kp: f64,
    /// `k_d` (rad·s/rad).
    pub kd: f64,
}

/// The margins of the loop.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Margins {
    /// At every phase crossing of −180° (mod 360°): `−20 log₁₀|L|` (dB; negative where
    /// `|L| > 1`), in order of frequency.
    pub gain: Vec<GainMargin>,
    /// At every gain crossing (`|L| = 1`): `180° + ∠L` wrapped to (−180°, 180°].
    pub phase: Vec<PhaseMargin>,
    /// The smallest delay that destabilises the loop (s): the least phase margin over its
    /// frequency, over the gain crossings; `null` when the closed loop is not stable.
    pub delay_margin: Option<f64>,
}

/// A gain margin.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GainMargin {
    /// The phase crossing's frequency (rad/s).
    pub frequency: f64,
    /// The margin (dB).
    pub margin_db: f64,
}

/// A phase margin.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhaseMargin {
    /// The gain crossing's frequency (rad/s).
    pub frequency: f64,
    /// The margin (degrees).
    pub margin_deg: f64,
}

/// How a slosh mode is stabilised in the loop.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PeakClass {
    /// Its peak is below 0 dB: stable whatever its phase.
    Gain,
    /// Its peak is above 0 dB: stable by its phase.
    Phase,
    /// Its closed-loop pole has a positive real part.
    Unstable,
}

/// A slosh mode's peak in the loop.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SloshPeak {
    /// The mode's index.
    pub mode: usize,
    /// The mode's label (`tank 0 mode 1`, or the slosh entry's index).
    pub label: String,
    /// The peak's frequency (rad/s): the local maximum of `|L|` near the mode's pole, or the
    /// pole's frequency where there is none.
    pub frequency: f64,
    /// `|L|` there (dB); `null` for an undamped mode (an infinite peak).
    pub gain_db: Option<f64>,
    /// `∠L` there (degrees, wrapped to (−180°, 180°]).
    pub phase_deg: f64,
    /// How it is stabilised.
    pub class: PeakClass,
}

/// A closed-loop eigenvalue and what it belongs to.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Eigenvalue {
    /// Real part (1/s).
    pub re: f64,
    /// Imaginary part (rad/s).
    pub im: f64,
    /// What it belongs to, by participation: `slosh j`, `pitch`, `yaw`, `roll`, `actuator`.
    pub mode: String,
}

/// `L(jω)` on a grid.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Response {
    /// Frequencies (rad/s).
    pub frequency: Vec<f64>,
    /// `20 log₁₀|L|` (dB).
    pub magnitude_db: Vec<f64>,
    /// `∠L` (degrees), unwrapped from its value at the lowest frequency.
    pub phase_deg: Vec<f64>,
}

/// A state-space model with its names.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StateSpace {
    /// The states' names.
    pub states: Vec<String>,
    /// The inputs' names.
    pub inputs: Vec<String>,
    /// The outputs' names.
    pub outputs: Vec<String>,
    /// `A`, by rows.
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    /// `B`, by rows.
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    /// `C`, by rows.
    #[serde(rename = "C")]
    pub c: Vec<Vec<f64>>,
    /// `D`, by rows.
    #[serde(rename = "D")]
    pub d: Vec<Vec<f64>>,
}

/// The margins at one time of the burn.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SliceSummary {
    /// The time (s).
    pub time: f64,
    /// The thrust then (N).
    pub thrust: f64,
    /// `k3` then (m/s²).
    pub axial_acceleration: f64,
    /// Each tank's fill then (liquid mass, kg), in the scenario's order.
    pub fills: Vec<f64>,
    /// The smallest gain margin in absolute value (dB), if any.
    pub gain_margin_db: Option<f64>,
    /// The smallest phase margin in absolute value (degrees), if any.
    pub phase_margin_deg: Option<f64>,
    /// The closed loop's largest real part (1/s).
    pub max_real_part: f64,
    /// Per slosh mode, its peak.
    pub slosh_peaks: Vec<SloshPeak>,
}

/// Why a stability analysis failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StabilityError {
    /// The document is invalid.
    #[error("{0}")]
    Invalid(#[from] crate::document::problems::InvalidDocument),
    /// The model cannot be evaluated at the operating point.
    #[error("at t = {time} s the model cannot be linearised: {error}")]
    Singular {
        /// The time (s).
        time: f64,
        /// Why.
        error: crate::model::dynamics::DynamicsError,
    },
    /// The eigenvalues did not converge.
    #[error("at t = {0} s the closed loop's eigenvalues did not converge")]
    Eigenvalues(f64),
    /// The run was cancelled.
    #[error("cancelled")]
    Cancelled,
    /// A number of the answer is not finite.
    #[error(transparent)]
    NonFinite(#[from] crate::document::finite::NonFinite),
}
