//! The scenario document of docs/model.md, its validation, and the [`System`] it describes.
//!
//! Parsing is strict: an unknown field is an error naming it (a misspelt `"torqeu"` must not
//! silently mean "no torque"). Validation then collects *every* problem, each named by a JSON
//! pointer (`/slosh/1/length`) with its reason, and only a fully valid document becomes a
//! [`System`] in SI units and body-frame components.

use crate::eom::slosh::{Analogy, Term, TermSet, VARIANTS};
use crate::integrate::{Method, Settings};
use crate::profile::Profile;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;

/// Largest number of samples one result may hold.
pub const MAX_SAMPLES: usize = 2_000_000;
/// A run's notes name the fixed-stiffness MSDs when the axial acceleration changes by more than
/// this fraction over the run.
pub const FIXED_STIFFNESS_NOTE: f64 = 0.05;
/// Longest simulated duration (s).
pub const MAX_DURATION: f64 = 3_600.0;
/// Most slosh modes in one scenario.
pub const MAX_MODES: usize = 64;
/// A mode above this natural frequency (Hz) gets a note: propellant slosh in a lander's tanks is
/// well below it.
pub const SLOSH_FREQUENCY_NOTE: f64 = 20.0;
/// How far from 1 the norm of a document's attitude quaternion may be to be normalised silently;
/// beyond it the quaternion is refused (a norm of 3.8 is a mistake, not a rounding).
pub const ATTITUDE_NORM_TOLERANCE: f64 = 1e-3;

/// A scenario: one run of the lander with its slosh modes.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Free-form name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Gravity in N components (m/s²).
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub gravity: [f64; 3],
    /// The rigid part.
    pub vehicle: Vehicle,
    /// Thrust (absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thrust: Option<Thrust>,
    /// Body-frame torque profile (N·m; absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(value_type = Option<crate::profile::VectorProfile>))]
    pub torque: Option<Profile<[f64; 3]>>,
    /// The slosh modes, in output order.
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(max_items = 64))]
    pub slosh: Vec<SloshMode>,
    /// Tanks described by geometry and propellant (docs/tanks.md): their modes follow the `slosh`
    /// entries, with parameters that follow the fill and the acceleration.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    #[cfg_attr(feature = "openapi", schema(max_items = 16))]
    pub tanks: Vec<crate::tank::flight::TankEntry>,
    /// Initial state of the vehicle.
    pub initial: Initial,
    /// Simulated time (s).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub duration: f64,
    /// Sample spacing of the result (s).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub output_interval: f64,
    /// Which terms are on (absent: the full model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelOptions>,
    /// Integration method and tolerances (absent: DOP853 at the defaults).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub integrator: Option<IntegratorOptions>,
    /// Attitude control (docs/campaigns.md; absent: thrust direction and torque are open loop).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control: Option<crate::control::ControlSection>,
}

/// The rigid part: dry structure plus all non-sloshing propellant.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vehicle {
    /// `m0` (kg).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub mass: f64,
    /// `c0`: centre of mass relative to O, in B (m).
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub cg: [f64; 3],
    /// `J0`: inertia about its own centre of mass, B axes (kg·m²).
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub inertia: [[f64; 3]; 3],
}

/// Thrust along a body-fixed direction from a body-fixed point.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Thrust {
    /// Application point (the gimbal) in B (m); default the origin.
    #[serde(default = "zero3")]
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub point: [f64; 3],
    /// Direction in B, normalised on use; default `x_b`.
    #[serde(default = "x_axis")]
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub direction: [f64; 3],
    /// Magnitude `F(t) ≥ 0` (N).
    pub magnitude: Profile<f64>,
    /// Propellant consumption `ṁ(t) ≥ 0` (kg/s), drained from the `tanks` by their `outflow`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(value_type = Option<f64>))]
    pub mass_flow: Option<Profile<f64>>,
    /// Specific impulse (s), instead of `mass_flow`: `ṁ = F/(isp g₀)`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub isp: Option<f64>,
}

fn zero3() -> [f64; 3] {
    [0.0; 3]
}

fn x_axis() -> [f64; 3] {
    [1.0, 0.0, 0.0]
}

/// One slosh mode.
///
/// Read by hand ([`SloshMode`]'s `Deserialize`): serde's internally tagged enums lose the path
/// inside an entry, and a wrong `"mass"` must be named `/slosh/0/mass`, not `/slosh/0`.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum SloshMode {
    /// Lateral mass–spring–damper.
    Msd {
        /// `m` (kg).
        #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
        mass: f64,
        /// `r`: the mass's neutral position in B (m).
        #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
        position: [f64; 3],
        /// `k` (N/m), fixed; or give `frequency_parameter` instead.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
        stiffness: Option<f64>,
        /// `λ` (1/m): the frequency follows the proper acceleration, `ω² = λ k3(t)`, and the
        /// stiffness with it, `k = m λ k3(t)` (`k3` the nominal axial acceleration: thrust over
        /// the current total mass) — as a pendulum's frequency follows it through its length, and
        /// a tank's modes do. Instead of `stiffness`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
        frequency_parameter: Option<f64>,
        /// `c` (N·s/m).
        #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
        damping: f64,
        /// Initial lateral offset and rate (absent: at rest, centred).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        initial: Option<ModeInitial>,
    },
    /// Spherical pendulum.
    Pendulum {
        /// `m` (kg).
        #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
        mass: f64,
        /// `h`: the hinge in B (m).
        #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
        hinge: [f64; 3],
        /// `L` (m).
        #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
        length: f64,
        /// Hinge coefficient `c` (N·m·s/rad).
        #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
        damping: f64,
        /// Initial lateral offset of the bob from the hinge and its rate.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        initial: Option<ModeInitial>,
    },
    /// Analogy-neutral mode: what the tank analysis gives, before choosing an analogy. The
    /// scenario's `model.analogy` maps it (default `msd`): see [`AnalogyMap`].
    Mode {
        /// Slosh mass (kg).
        #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
        mass: f64,
        /// Natural frequency at the nominal axial acceleration (rad/s).
        #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
        frequency: f64,
        /// Linear damping ratio ζ.
        #[serde(default)]
        #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
        damping_ratio: f64,
        /// The MSD mass location in B (m).
        #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
        position: [f64; 3],
        /// Initial lateral offset (of the mass, from its neutral point) and its rate.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        initial: Option<ModeInitial>,
    },
}

/// The fields of each kind of slosh entry, read with their paths (see [`SloshMode`]).
mod entry {
    use super::ModeInitial;
    use serde::Deserialize;

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Msd {
        pub mass: f64,
        pub position: [f64; 3],
        #[serde(default)]
        pub stiffness: Option<f64>,
        #[serde(default)]
        pub frequency_parameter: Option<f64>,
        pub damping: f64,
        #[serde(default)]
        pub initial: Option<ModeInitial>,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Pendulum {
        pub mass: f64,
        pub hinge: [f64; 3],
        pub length: f64,
        pub damping: f64,
        #[serde(default)]
        pub initial: Option<ModeInitial>,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Mode {
        pub mass: f64,
        pub frequency: f64,
        #[serde(default)]
        pub damping_ratio: f64,
        pub position: [f64; 3],
        #[serde(default)]
        pub initial: Option<ModeInitial>,
    }
}

impl<'de> Deserialize<'de> for SloshMode {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use crate::parse::{nested, read_nested};
        use serde::de::Error;
        let mut map = serde_json::Map::<String, serde_json::Value>::deserialize(d)?;
        let kind = match map.remove("type") {
            Some(serde_json::Value::String(kind)) => kind,
            Some(other) => {
                return Err(nested(
                    "/type",
                    format!("must be \"msd\", \"pendulum\" or \"mode\", found {other}"),
                ));
            }
            None => return Err(D::Error::missing_field("type")),
        };
        let fields = serde_json::Value::Object(map);
        Ok(match kind.as_str() {
            "msd" => {
                let e: entry::Msd = read_nested(fields)?;
                SloshMode::Msd {
                    mass: e.mass,
                    position: e.position,
                    stiffness: e.stiffness,
                    frequency_parameter: e.frequency_parameter,
                    damping: e.damping,
                    initial: e.initial,
                }
            }
            "pendulum" => {
                let e: entry::Pendulum = read_nested(fields)?;
                SloshMode::Pendulum {
                    mass: e.mass,
                    hinge: e.hinge,
                    length: e.length,
                    damping: e.damping,
                    initial: e.initial,
                }
            }
            "mode" => {
                let e: entry::Mode = read_nested(fields)?;
                SloshMode::Mode {
                    mass: e.mass,
                    frequency: e.frequency,
                    damping_ratio: e.damping_ratio,
                    position: e.position,
                    initial: e.initial,
                }
            }
            other => {
                return Err(nested(
                    "/type",
                    format!("unknown variant `{other}`, expected one of `msd`, `pendulum`, `mode`"),
                ));
            }
        })
    }
}

/// How an analogy-neutral [`SloshMode::Mode`] becomes a mechanical analogy. With `a` the nominal
/// axial acceleration (`model.axial_acceleration`, else thrust at t = 0 over the total mass),
/// `ω` the frequency, `ζ` the damping ratio and `p` the position:
///
/// | mapping | analogy | parameters |
/// |---|---|---|
/// | `msd` | MSD at `p` | `k = m ω²`, `c = 2 ζ m ω` |
/// | `pendulum-mass-aligned` | pendulum, bob at `p` (case (a)) | `L = a/ω²`, hinge `p + L x_b` |
/// | `pendulum-hinge-aligned` | pendulum, hinge at `p` (case (b)) | `L = a/ω²`, hinge `p` |
///
/// Damping: the pendulum's hinge torque `−c ω_rel` is the force `−(c/L²) v_rel` on the bob, so the
/// MSD's damper `2 ζ m ω` maps to the hinge coefficient `c = 2 ζ m ω L²` (N·m·s/rad): the same
/// linear damping ratio of the same frequency.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AnalogyMap {
    /// Mass–spring–damper at the mode's position.
    #[default]
    Msd,
    /// Pendulum whose bob sits at the mode's position (slides' case (a)).
    PendulumMassAligned,
    /// Pendulum whose hinge sits at the mode's position (slides' case (b)).
    PendulumHingeAligned,
}

impl AnalogyMap {
    /// The mechanical analogy of a mode of `mass` (kg), `frequency` ω (rad/s), `damping_ratio`
    /// ζ and MSD point `position` (B), at nominal axial acceleration `a` (m/s²), at rest: the
    /// table above.
    pub fn map(
        self,
        mass: f64,
        frequency: f64,
        damping_ratio: f64,
        position: Vector3<f64>,
        a: f64,
    ) -> Mode {
        let w = frequency;
        let c_msd = 2.0 * damping_ratio * mass * w;
        let (analogy, stiffness, damping, anchor, length) = match self {
            AnalogyMap::Msd => (Analogy::Msd, mass * w * w, c_msd, position, 0.0),
            AnalogyMap::PendulumMassAligned | AnalogyMap::PendulumHingeAligned => {
                let length = a / (w * w);
                let hinge = if self == AnalogyMap::PendulumMassAligned {
                    position + Vector3::x() * length
                } else {
                    position
                };
                (
                    Analogy::Pendulum,
                    0.0,
                    c_msd * length * length,
                    hinge,
                    length,
                )
            }
        };
        Mode {
            analogy,
            mass,
            stiffness,
            damping,
            anchor,
            length,
            // An MSD's frequency follows the proper acceleration as the pendulum's does through
            // its length: `ω² = (ω₀²/a) k3(t)`, `ω₀` at the nominal acceleration `a`.
            frequency_parameter: (analogy == Analogy::Msd && a > 0.0).then(|| w * w / a),
            displacement: [0.0; 2],
            velocity: [0.0; 2],
            rod: None,
        }
    }

    /// The document name.
    pub fn name(self) -> &'static str {
        match self {
            AnalogyMap::Msd => "msd",
            AnalogyMap::PendulumMassAligned => "pendulum-mass-aligned",
            AnalogyMap::PendulumHingeAligned => "pendulum-hinge-aligned",
        }
    }
}

/// How the vehicle and its slosh are put together.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Formulation {
    /// The true multibody system of docs/model.md (default).
    #[default]
    Multibody,
    /// The slides' "integrated dynamics" practice: every slosh mass lumped into the rigid vehicle
    /// at its neutral position, each mode driven by the vehicle's motion, and only the analog's
    /// lateral force (plus, with `offset_moment` on, the moment of the displaced mass's
    /// pseudo-weight) fed back at the attachment point. See [`crate::integrated`].
    Integrated,
}

/// Where the integrated formulation lumps a pendulum's mass into the rigid vehicle (an MSD's is
/// lumped at its neutral point either way).
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Lump {
    /// At the bob at rest, `h − L x_b` (default): where the pendulum's mass is.
    #[default]
    Bob,
    /// At the hinge `h`: with the hinge at the MSD mass (case (b)), the lumped body is the MSD
    /// model's, which is the slides' mitigation of the double-counted k3 moment.
    Hinge,
}

/// Initial lateral displacement `(y, z)` and velocity `(ẏ, ż)` of a mode, relative to B.
///
/// A pendulum's displacement may be anything up to the rod length (the rod then hangs in the lower
/// hemisphere, `x ≤ 0` from the hinge); `direction` instead gives the whole rod direction, so a
/// run can start with the bob above its hinge. The lateral rate `(ẏ, ż)` fixes the bob's
/// velocity with its axial part from the rod's length being constant; with the rod exactly
/// horizontal that part is free and taken as zero, so the lateral rate must then be along the
/// swing.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModeInitial {
    /// `(y, z)` (m).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 2))]
    pub displacement: [f64; 2],
    /// `(ẏ, ż)` (m/s).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 2))]
    pub velocity: [f64; 2],
    /// Pendulum only: the rod's direction from hinge to bob in B (normalised on use); then
    /// `displacement` is left out (or agrees with it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub direction: Option<[f64; 3]>,
}

/// Initial state of the vehicle.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// Position of O, N components (m).
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub position: [f64; 3],
    /// Velocity of O, N components (m/s).
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub velocity: [f64; 3],
    /// Attitude quaternion `[w, x, y, z]`, body to inertial; normalised on use.
    #[cfg_attr(feature = "openapi", schema(min_items = 4, max_items = 4))]
    pub attitude: [f64; 4],
    /// Angular velocity in B (rad/s).
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub rates: [f64; 3],
}

/// The `model` section: a compile-time variant and/or run-time term switches.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelOptions {
    /// A named variant (`full`, `launch-vehicle`, …); default `full`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub variant: Option<String>,
    /// Per-term switches applied on top of the variant.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub terms: BTreeMap<String, bool>,
    /// How analogy-neutral `mode` entries become analogies (default `msd`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub analogy: Option<AnalogyMap>,
    /// Nominal axial acceleration for the pendulum mappings (m/s²); default thrust at t = 0
    /// over the total mass.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axial_acceleration: Option<f64>,
    /// `multibody` (default) or `integrated`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub formulation: Option<Formulation>,
    /// With the integrated formulation: where each pendulum's mass is lumped (`bob`, default,
    /// or `hinge`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lump: Option<Lump>,
}

/// The `integrator` section.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorOptions {
    /// `dop853`, `dopri5`, `vern6` or `rk4`; absent: `vern6` under a controller sampled at
    /// 40 Hz or faster, `dop853` otherwise ([`Method::default_for`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub method: Option<Method>,
    /// Relative tolerance of the adaptive methods.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rtol: Option<f64>,
    /// Absolute tolerance of the adaptive methods.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub atol: Option<f64>,
    /// Step of RK4 (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<f64>,
    /// Step budget: more steps than this is an error.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::parse::whole_opt"
    )]
    pub max_steps: Option<u64>,
}

/// One problem with a document: where (a JSON pointer) and why.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct FieldError {
    /// JSON pointer to the offending field, e.g. `/slosh/1/length` (`""` for the whole document).
    pub pointer: String,
    /// What is wrong with it.
    pub message: String,
}

/// Every problem found in a document.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub struct InvalidDocument {
    /// The problems, in document order.
    pub errors: Vec<FieldError>,
}

impl fmt::Display for InvalidDocument {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, e) in self.errors.iter().enumerate() {
            if i > 0 {
                write!(f, "; ")?;
            }
            let at = if e.pointer.is_empty() {
                "(document)"
            } else {
                e.pointer.as_str()
            };
            write!(f, "{at}: {}", e.message)?;
        }
        Ok(())
    }
}

impl InvalidDocument {
    /// A document with one problem.
    pub fn single(pointer: impl Into<String>, message: impl Into<String>) -> Self {
        InvalidDocument {
            errors: vec![FieldError {
                pointer: pointer.into(),
                message: message.into(),
            }],
        }
    }
}

pub use crate::parse::parse_document;

impl crate::parse::Checked for Scenario {
    fn problems(&self) -> Vec<FieldError> {
        self.validate().err().map(|e| e.errors).unwrap_or_default()
    }
}

/// Accumulates field errors during validation.
#[derive(Default)]
pub struct Problems(pub Vec<FieldError>);

impl Problems {
    /// Records a problem at `pointer`.
    pub fn push(&mut self, pointer: impl Into<String>, message: impl Into<String>) {
        self.0.push(FieldError {
            pointer: pointer.into(),
            message: message.into(),
        });
    }

    /// Every component finite.
    pub fn finite(&mut self, pointer: &str, values: &[f64]) -> bool {
        if values.iter().all(|v| v.is_finite()) {
            true
        } else {
            self.push(pointer, "must be finite");
            false
        }
    }

    /// Finite and > 0.
    pub fn positive(&mut self, pointer: &str, v: f64) -> bool {
        if v.is_finite() && v > 0.0 {
            true
        } else {
            let v = crate::parse::Number(v);
            self.push(pointer, format!("must be a finite number > 0, found {v}"));
            false
        }
    }

    /// Finite and ≥ 0.
    pub fn non_negative(&mut self, pointer: &str, v: f64) -> bool {
        if v.is_finite() && v >= 0.0 {
            true
        } else {
            let v = crate::parse::Number(v);
            self.push(pointer, format!("must be a finite number ≥ 0, found {v}"));
            false
        }
    }

    /// Ok when no problem was recorded.
    pub fn into_result(self) -> Result<(), InvalidDocument> {
        if self.0.is_empty() {
            Ok(())
        } else {
            Err(InvalidDocument { errors: self.0 })
        }
    }
}

/// Records every problem of a profile; true when it has none (then [`Profile::at`] is defined).
fn check_profile<V: Copy>(
    p: &mut Problems,
    pointer: &str,
    profile: &Profile<V>,
    flatten: impl Fn(&V) -> Vec<f64>,
    non_negative: bool,
) -> bool {
    let before = p.0.len();
    let check_value = |p: &mut Problems, at: String, v: &V| {
        let values = flatten(v);
        if !values.iter().all(|x| x.is_finite()) {
            p.push(at, "must be finite");
        } else if non_negative && values.iter().any(|&x| x < 0.0) {
            p.push(at, "must be ≥ 0");
        }
    };
    match profile {
        Profile::Constant(v) => check_value(p, pointer.to_string(), v),
        Profile::Table(table) => {
            if table.t.is_empty() {
                p.push(format!("{pointer}/t"), "needs at least one knot");
            }
            if table.t.len() != table.value.len() {
                p.push(
                    format!("{pointer}/value"),
                    format!(
                        "has {} values for {} knots",
                        table.value.len(),
                        table.t.len()
                    ),
                );
            }
            for (i, &t) in table.t.iter().enumerate() {
                if !t.is_finite() {
                    p.push(format!("{pointer}/t/{i}"), "must be finite");
                } else if i > 0 && t <= table.t[i - 1] {
                    p.push(
                        format!("{pointer}/t/{i}"),
                        "knot times must be strictly increasing",
                    );
                }
            }
            for (i, v) in table.value.iter().enumerate() {
                check_value(p, format!("{pointer}/value/{i}"), v);
            }
        }
    }
    p.0.len() == before
}

/// One slosh mode in SI units, body frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mode {
    /// MSD or pendulum.
    pub analogy: Analogy,
    /// `m` (kg).
    pub mass: f64,
    /// `k` (N/m); 0 for a pendulum. With a frequency parameter, the value at the time the
    /// system was last brought to ([`System::tanks_at`]).
    pub stiffness: f64,
    /// An MSD's `λ` (1/m) when its stiffness follows the nominal axial acceleration,
    /// `k = m λ k3(t)`; `None`: the stiffness is fixed (or the mode is a tank's, whose tables
    /// carry it).
    pub frequency_parameter: Option<f64>,
    /// `c`: N·s/m for the MSD, the hinge's N·m·s/rad for a pendulum.
    pub damping: f64,
    /// MSD: `r`; pendulum: the hinge `h` (m, B).
    pub anchor: Vector3<f64>,
    /// Pendulum rod length `L` (m); 0 for an MSD.
    pub length: f64,
    /// Initial `(y, z)`.
    pub displacement: [f64; 2],
    /// Initial `(ẏ, ż)`.
    pub velocity: [f64; 2],
    /// A pendulum's initial rod direction (unit, B) when its chart must be centred on it: the rod
    /// starts beyond [`crate::dynamics::RECENTRE_AT`] or its direction was given. `None`: the
    /// identity chart, with `displacement` as its coordinates.
    pub rod: Option<Vector3<f64>>,
}

/// A validated scenario, ready to simulate.
#[derive(Clone, Debug, PartialEq)]
pub struct System {
    /// Gravity in N (m/s²).
    pub gravity: Vector3<f64>,
    /// `m0` (kg).
    pub mass: f64,
    /// `c0` (m, B).
    pub cg: Vector3<f64>,
    /// `J0` (kg·m², about c0, B axes).
    pub inertia: Matrix3<f64>,
    /// Gimbal point (m, B).
    pub thrust_point: Vector3<f64>,
    /// Unit thrust direction in B.
    pub thrust_direction: Vector3<f64>,
    /// Thrust magnitude (N).
    pub thrust: Profile<f64>,
    /// Torque in B (N·m).
    pub torque: Profile<[f64; 3]>,
    /// The slosh modes.
    pub modes: Vec<Mode>,
    /// Initial position of O (N).
    pub position: Vector3<f64>,
    /// Initial velocity of O (N).
    pub velocity: Vector3<f64>,
    /// Initial attitude (normalised).
    pub attitude: UnitQuaternion<f64>,
    /// Initial rates (B).
    pub rates: Vector3<f64>,
    /// Simulated time (s).
    pub duration: f64,
    /// Sample spacing (s).
    pub output_interval: f64,
    /// The enabled terms.
    pub terms: TermSet,
    /// The named variant the term set started from.
    pub variant: &'static str,
    /// Multibody (default) or integrated.
    pub formulation: Formulation,
    /// Where the integrated formulation lumps each pendulum's mass.
    pub lump: Lump,
    /// Integration settings.
    pub settings: Settings,
    /// The attitude control law (`None`: open loop).
    pub control: Option<crate::control::Control>,
    /// The tanks (their modes are `modes[first_mode..]`; empty: every mode is fixed).
    pub tanks: Vec<crate::tank::flight::TankModel>,
    /// The engine's propellant consumption.
    pub flow: crate::tank::flight::Flow,
    /// The vehicle without its tanks' liquid (with tanks, `mass`, `cg` and `inertia` are the
    /// rigid body at t = 0: this plus the fixed liquid).
    pub dry: MassProperties,
    /// With tanks: what the right-hand side reads of them, against time (shared: the live
    /// copies a run makes of the system do not copy it).
    pub tank_times: Option<std::sync::Arc<crate::tank::time_table::TimeTable>>,
}

impl Mode {
    /// The bob's initial velocity relative to B (pendulum with a `rod`): the lateral rate, and
    /// the axial part that keeps the rod's length (zero at the horizontal).
    pub fn initial_rod_velocity(&self) -> Vector3<f64> {
        let n = self.rod.unwrap_or(-Vector3::x());
        let [vy, vz] = self.velocity;
        let vx = if n.x.abs() > 1e-9 {
            -(n.y * vy + n.z * vz) / n.x
        } else {
            0.0
        };
        Vector3::new(vx, vy, vz)
    }

    /// The mass's neutral point in B (the MSD's `position`, a pendulum's `h − L x_b`): the
    /// generated kinematics at `q = 0`.
    pub fn neutral(&self) -> Vector3<f64> {
        let md = crate::eom::slosh::ModeInputs {
            m: self.mass,
            k: self.stiffness,
            c: self.damping,
            anchor: self.anchor,
            length: self.length,
            chart: Matrix3::identity(),
            y: 0.0,
            z: 0.0,
            y_dot: 0.0,
            z_dot: 0.0,
        };
        crate::eom::slosh::kinematics(self.analogy, &md).position
    }
}

/// Mass properties of a body: mass, centre of mass and inertia about it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassProperties {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in B (m).
    pub cg: Vector3<f64>,
    /// Inertia about the centre of mass, B axes (kg·m²).
    pub inertia: Matrix3<f64>,
}

impl System {
    /// The whole vehicle with every slosh mass frozen at its neutral point (parallel-axis sum).
    pub fn composite(&self) -> MassProperties {
        let mass = self.total_mass();
        let mut cg = self.cg * self.mass;
        for m in &self.modes {
            cg += m.neutral() * m.mass;
        }
        cg /= mass;
        let parallel = |m: f64, d: Vector3<f64>| {
            (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * m
        };
        let mut inertia = self.inertia + parallel(self.mass, self.cg - cg);
        for m in &self.modes {
            inertia += parallel(m.mass, m.neutral() - cg);
        }
        MassProperties { mass, cg, inertia }
    }

    /// What a result should say about this valid system: a mode whose natural frequency is
    /// above [`SLOSH_FREQUENCY_NOTE`] is no propellant slosh and sets the integrator's step for
    /// the whole run.
    pub fn notes(&self) -> Vec<String> {
        let a = self.thrust.at(0.0) / self.total_mass();
        let mut notes = self.untouched_by_terms_off();
        notes.extend(self.fixed_stiffness_note());
        let fast = self
            .modes
            .iter()
            .enumerate()
            .filter_map(|(j, m)| {
                let omega = match m.analogy {
                    Analogy::Msd => (m.stiffness / m.mass).sqrt(),
                    Analogy::Pendulum => (a.max(0.0) / m.length).sqrt(),
                };
                let hz = omega / std::f64::consts::TAU;
                (hz > SLOSH_FREQUENCY_NOTE).then(|| {
                    format!("mode {j}: its natural frequency is {hz:.1} Hz, far above any propellant slosh (≤ {SLOSH_FREQUENCY_NOTE} Hz); it sets the step size of the whole run")
                })
            });
        notes.extend(fast);
        notes
    }

    /// Each mode's name, in the order of [`System::modes`]: `slosh j` for the scenario's `slosh`
    /// entry `j`, `TANK mode n` for mode `n` (from 1) of the tank named TANK.
    pub fn mode_labels(&self) -> Vec<String> {
        let first_tank = self
            .tanks
            .first()
            .map_or(self.modes.len(), |k| k.first_mode);
        let mut labels: Vec<String> = (0..first_tank).map(|j| format!("slosh {j}")).collect();
        for tank in &self.tanks {
            labels.extend((1..=tank.modes).map(|n| format!("{} mode {n}", tank.name)));
        }
        labels.resize_with(self.modes.len(), String::new);
        labels
    }

    /// When the nominal axial acceleration changes by more than [`FIXED_STIFFNESS_NOTE`] over
    /// the run, the `slosh` MSDs of fixed stiffness: their frequency stays `√(k/m)` while a
    /// pendulum's, a tank's and a frequency parameter's follow the acceleration, so the same
    /// mode described two ways differs by bookkeeping, not physics.
    fn fixed_stiffness_note(&self) -> Option<String> {
        let first_tank = self
            .tanks
            .first()
            .map_or(self.modes.len(), |k| k.first_mode);
        let fixed: Vec<String> = (self.modes[..first_tank].iter().enumerate())
            .filter(|(_, m)| m.analogy == Analogy::Msd && m.frequency_parameter.is_none())
            .map(|(j, _)| j.to_string())
            .collect();
        if fixed.is_empty() || !(self.duration.is_finite() && self.duration > 0.0) {
            return None;
        }
        let times = (0..=16).map(|k| self.duration * k as f64 / 16.0).chain(
            self.thrust
                .knots()
                .iter()
                .copied()
                .filter(|&t| t > 0.0 && t < self.duration),
        );
        let (lo, hi) = times
            .map(|t| self.nominal_acceleration(t))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), a| {
                (lo.min(a), hi.max(a))
            });
        (hi.is_finite() && hi > 0.0 && hi > (1.0 + FIXED_STIFFNESS_NOTE) * lo).then(|| {
            format!(
                "the axial acceleration goes from {lo:.4} to {hi:.4} m/s² over the run, but MSD mode(s) {} keep the frequency of their fixed stiffness, while a pendulum's follows the acceleration (by about {:.0} % here); give `frequency_parameter` (1/m) instead of `stiffness` to have it follow",
                fixed.join(", "),
                100.0 * ((hi / lo.max(f64::MIN_POSITIVE)).sqrt() - 1.0)
            )
        })
    }

    /// For each switched-off term that acts on some analogies only (`offset_moment`: MSD modes),
    /// the modes of this run it leaves untouched.
    fn untouched_by_terms_off(&self) -> Vec<String> {
        Term::ALL
            .into_iter()
            .filter(|t| !self.terms.contains(*t) && !t.info().analogies.is_empty())
            .filter_map(|t| {
                let acts_on = t.info().analogies;
                let untouched: Vec<String> = self
                    .modes
                    .iter()
                    .enumerate()
                    .filter(|(_, m)| !acts_on.contains(&m.analogy.name()))
                    .map(|(j, m)| format!("{j} ({})", m.analogy.name()))
                    .collect();
                (!untouched.is_empty()).then(|| {
                    format!(
                        "`{}` is off, but it acts on {} modes only: mode(s) {} are untouched by it{}",
                        t.name(),
                        acts_on.join(" and "),
                        untouched.join(", "),
                        if t == Term::OffsetMoment {
                            " (a pendulum carries the k3 effect in its rod's force at the hinge)"
                        } else {
                            ""
                        }
                    )
                })
            })
            .collect()
    }

    /// Total mass `m0 + Σ m` (kg).
    pub fn total_mass(&self) -> f64 {
        self.mass + self.modes.iter().map(|m| m.mass).sum::<f64>()
    }

    /// Every profile knot strictly inside `(0, duration)`, and the tanks' own breakpoints
    /// ([`System::tank_breakpoints`]), sorted: integration breakpoints.
    pub fn breakpoints(&self) -> Vec<f64> {
        let command = self.control.as_ref().map_or(&[][..], |c| c.command.knots());
        let mut knots: Vec<f64> = self
            .torque
            .knots()
            .iter()
            .chain(command)
            .copied()
            .filter(|&t| t > 0.0 && t < self.duration)
            .chain(self.tank_breakpoints())
            .collect();
        knots.sort_by(f64::total_cmp);
        knots.dedup();
        knots
    }

    /// The sampled controller's instants `k·T` strictly inside `(0, duration)`: stops of the
    /// integrator besides [`System::breakpoints`] (empty for continuous or no control).
    pub fn control_samples(&self) -> Vec<f64> {
        let Some(period) = self.control.as_ref().and_then(|c| c.period) else {
            return Vec::new();
        };
        (1..)
            .map(|k| k as f64 * period)
            .take_while(|&t| t < self.duration - 1e-9 * self.duration.max(1.0))
            .collect()
    }

    /// Every stop of the integrator: the profile knots and the controller's sample instants,
    /// sorted.
    pub fn stops(&self) -> Vec<f64> {
        let mut stops = self.breakpoints();
        stops.extend(self.control_samples());
        stops.sort_by(f64::total_cmp);
        stops.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * a.abs().max(1.0));
        stops
    }

    /// Number of samples in the result: `k · output_interval ≤ duration` (to 1e-9 s).
    pub fn sample_count(&self) -> usize {
        sample_count(self.duration, self.output_interval)
    }
}

/// Number of samples `t_k = k·dt ≤ duration + 1e-9`.
pub fn sample_count(duration: f64, dt: f64) -> usize {
    ((duration + 1e-9) / dt).floor() as usize + 1
}

/// Resolves a `model` section into a term set: the variant's, then the switches. Errors name the
/// field under `prefix` (e.g. `/model`).
pub fn resolve_terms(
    model: Option<&ModelOptions>,
    prefix: &str,
    p: &mut Problems,
) -> (TermSet, &'static str) {
    let Some(model) = model else {
        return (TermSet::ALL, "full");
    };
    let mut terms = TermSet::ALL;
    let mut variant = "full";
    if let Some(name) = &model.variant {
        match VARIANTS.iter().find(|v| v.name == name) {
            Some(v) => {
                terms = TermSet::from_bits(v.bits);
                variant = v.name;
            }
            None => p.push(
                format!("{prefix}/variant"),
                format!(
                    "unknown variant `{name}`; the variants are: {}",
                    VARIANTS
                        .iter()
                        .map(|v| v.name)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ),
        }
    }
    for (name, &on) in &model.terms {
        match Term::from_name(name) {
            Some(term) => {
                terms = if on {
                    terms.with(term)
                } else {
                    terms.without(term)
                }
            }
            None => p.push(
                format!("{prefix}/terms/{name}"),
                format!(
                    "unknown term `{name}`; the terms are: {}",
                    Term::ALL
                        .iter()
                        .map(|t| t.name())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ),
        }
    }
    if !terms.contains(Term::Relative) {
        p.push(
            format!("{prefix}/terms/relative"),
            "the relative acceleration ρ̈ carries the slosh mass's own inertia; without it the mode equations are singular",
        );
    }
    (terms, variant)
}

/// A pendulum's initial rod direction when its chart must be centred on it (see [`Mode::rod`]),
/// or `None` for the identity chart; problems reported under `base/initial`.
fn initial_rod(
    p: &mut Problems,
    base: &str,
    length: f64,
    displacement: [f64; 2],
    velocity: [f64; 2],
    direction: Option<[f64; 3]>,
) -> Option<Vector3<f64>> {
    let at = |f: &str| format!("{base}/initial/{f}");
    let r = displacement[0].hypot(displacement[1]);
    let rod = match direction {
        None if r > length * (1.0 + 1e-12) => {
            p.push(
                at("displacement"),
                format!("lateral displacement {r} m is longer than the rod ({length} m); give `direction` for a rod above its hinge"),
            );
            return None;
        }
        None if r <= crate::dynamics::RECENTRE_AT * length => return None,
        None => {
            let axial = (length * length - r * r).max(0.0).sqrt();
            Vector3::new(-axial, displacement[0], displacement[1]) / length
        }
        Some(d) => {
            if !p.finite(&at("direction"), &d) {
                return None;
            }
            let v = Vector3::from(d);
            if v.norm() < 1e-12 {
                p.push(at("direction"), "must be a non-zero vector");
                return None;
            }
            let n = v.normalize();
            let lateral = [n.y * length, n.z * length];
            if r > 0.0
                && (lateral[0] - displacement[0]).hypot(lateral[1] - displacement[1])
                    > 1e-9 * length
            {
                p.push(
                    at("displacement"),
                    format!("disagrees with `direction`, whose lateral offset is [{}, {}] m: leave it out", lateral[0], lateral[1]),
                );
                return None;
            }
            n
        }
    };
    let speed = velocity[0].hypot(velocity[1]);
    if rod.x.abs() <= 1e-9 && (rod.y * velocity[0] + rod.z * velocity[1]).abs() > 1e-9 * speed {
        p.push(
            at("velocity"),
            "with the rod horizontal the lateral rate must be along the swing (perpendicular to the rod)",
        );
    }
    Some(rod)
}

fn check_inertia(p: &mut Problems, pointer: &str, j: &[[f64; 3]; 3]) -> bool {
    if !p.finite(pointer, &j.concat()) {
        return false;
    }
    let m = Matrix3::from_fn(|r, c| j[r][c]);
    let scale = m.abs().max().max(f64::MIN_POSITIVE);
    if (m - m.transpose()).abs().max() > 1e-9 * scale {
        p.push(pointer, "must be symmetric");
        return false;
    }
    let eig = m.symmetric_eigen().eigenvalues;
    if eig.iter().any(|&e| e <= 0.0) || m.cholesky().is_none() {
        p.push(
            pointer,
            format!(
                "must be positive-definite; principal moments {:.6e}, {:.6e}, {:.6e}",
                eig[0], eig[1], eig[2]
            ),
        );
        return false;
    }
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    let tol = 1e-9 * scale;
    if a + b < c - tol || a + c < b - tol || b + c < a - tol {
        p.push(pointer, format!("is not physically realisable: principal moments {a:.6e}, {b:.6e}, {c:.6e} break the triangle inequality"));
        return false;
    }
    true
}

impl Scenario {
    /// The nominal axial acceleration used by the pendulum mappings of analogy-neutral modes:
    /// `model.axial_acceleration`, else thrust at t = 0 over the total mass (`thrust_ok`: the
    /// thrust profile passed validation). `None` (with a problem recorded) when a pendulum
    /// mapping needs it and it is not positive.
    fn nominal_axial_acceleration(
        &self,
        at: &dyn Fn(&str) -> String,
        thrust_ok: bool,
        p: &mut Problems,
    ) -> Option<f64> {
        let model = self.model.as_ref();
        let needed = matches!(
            model.and_then(|m| m.analogy),
            Some(AnalogyMap::PendulumMassAligned | AnalogyMap::PendulumHingeAligned)
        ) && self
            .slosh
            .iter()
            .any(|m| matches!(m, SloshMode::Mode { .. }));
        if let Some(a) = model.and_then(|m| m.axial_acceleration) {
            return p.positive(&at("/model/axial_acceleration"), a).then_some(a);
        }
        // An MSD's frequency parameter (given, or an analogy-neutral mode mapped to an MSD)
        // is its stiffness at this acceleration: wanted, but not needed (no thrust at t = 0:
        // a mapped MSD keeps `k = m ω²`, a given one starts without a spring).
        let wanted = self.slosh.iter().any(|m| {
            matches!(m, SloshMode::Mode { .. })
                || matches!(
                    m,
                    SloshMode::Msd {
                        frequency_parameter: Some(_),
                        ..
                    }
                )
        });
        if !needed && !wanted {
            return None;
        }
        let total: f64 = self.vehicle.mass
            + self
                .slosh
                .iter()
                .map(|m| match m {
                    SloshMode::Msd { mass, .. }
                    | SloshMode::Pendulum { mass, .. }
                    | SloshMode::Mode { mass, .. } => *mass,
                })
                .sum::<f64>();
        let thrust = self
            .thrust
            .as_ref()
            .map(|t| {
                if thrust_ok {
                    t.magnitude.at(0.0)
                } else {
                    f64::NAN
                }
            })
            .unwrap_or(0.0);
        let a = thrust / total;
        if a.is_finite() && a > 0.0 {
            Some(a)
        } else if !needed {
            None
        } else {
            p.push(
                at("/model/analogy"),
                format!("a pendulum mapping needs a positive nominal axial acceleration; thrust at t = 0 over the total mass is {a} m/s²: give /model/axial_acceleration"),
            );
            None
        }
    }

    /// Parses a scenario document strictly (unknown fields are errors).
    pub fn from_json(json: &str) -> Result<Scenario, InvalidDocument> {
        parse_document(json)
    }

    /// Validates the scenario and builds its [`System`]; every problem is reported.
    pub fn validate(&self) -> Result<System, InvalidDocument> {
        self.validate_at("")
    }

    /// As [`Scenario::validate`], with every pointer under `prefix` (e.g. `/scenario`).
    pub fn validate_at(&self, prefix: &str) -> Result<System, InvalidDocument> {
        let mut p = Problems::default();
        let at = |s: &str| format!("{prefix}{s}");
        p.finite(&at("/gravity"), &self.gravity);
        p.positive(&at("/vehicle/mass"), self.vehicle.mass);
        p.finite(&at("/vehicle/cg"), &self.vehicle.cg);
        check_inertia(&mut p, &at("/vehicle/inertia"), &self.vehicle.inertia);

        let mut direction = Vector3::x();
        let mut thrust_ok = true;
        if let Some(thrust) = &self.thrust {
            p.finite(&at("/thrust/point"), &thrust.point);
            let d = Vector3::from(thrust.direction);
            if p.finite(&at("/thrust/direction"), &thrust.direction) {
                if d.norm() > 1e-12 {
                    direction = d.normalize();
                } else {
                    p.push(at("/thrust/direction"), "must be a non-zero vector");
                }
            }
            thrust_ok = check_profile(
                &mut p,
                &at("/thrust/magnitude"),
                &thrust.magnitude,
                |v| vec![*v],
                true,
            );
        }
        if let Some(torque) = &self.torque {
            check_profile(&mut p, &at("/torque"), torque, |v| v.to_vec(), false);
        }
        if self.slosh.len() > MAX_MODES {
            p.push(
                at("/slosh"),
                format!("at most {MAX_MODES} modes, found {}", self.slosh.len()),
            );
        }
        let mapping = self
            .model
            .as_ref()
            .and_then(|m| m.analogy)
            .unwrap_or_default();
        if self.model.as_ref().is_some_and(|m| m.analogy.is_some())
            && self.tanks.is_empty()
            && !self
                .slosh
                .iter()
                .any(|m| matches!(m, SloshMode::Mode { .. }))
        {
            p.push(
                at("/model/analogy"),
                "maps analogy-neutral `mode` entries, and the scenario has none: its msd and pendulum entries are analogies already (leave `analogy` out, or write the tanks as `mode` entries)",
            );
        }
        let nominal = self.nominal_axial_acceleration(&at, thrust_ok, &mut p);
        let mut modes = Vec::new();
        for (i, mode) in self.slosh.iter().enumerate() {
            let base = at(&format!("/slosh/{i}"));
            let (analogy, mass, anchor, stiffness, damping, length, initial, lambda) = match mode {
                SloshMode::Msd {
                    mass,
                    position,
                    stiffness,
                    frequency_parameter,
                    damping,
                    initial,
                } => {
                    p.finite(&format!("{base}/position"), position);
                    let k = match (stiffness, frequency_parameter) {
                        (Some(k), None) => {
                            p.non_negative(&format!("{base}/stiffness"), *k);
                            *k
                        }
                        (None, Some(lambda)) => {
                            p.positive(&format!("{base}/frequency_parameter"), *lambda);
                            // At t = 0; the run follows the acceleration from there.
                            *lambda * *mass * nominal.unwrap_or(0.0)
                        }
                        (Some(_), Some(_)) => {
                            p.push(
                                format!("{base}/frequency_parameter"),
                                "give `stiffness` (N/m, fixed) or `frequency_parameter` (1/m, following the acceleration), not both",
                            );
                            0.0
                        }
                        (None, None) => {
                            p.push(
                                format!("{base}/stiffness"),
                                "is required (N/m; or give `frequency_parameter` in 1/m)",
                            );
                            0.0
                        }
                    };
                    let lambda = stiffness
                        .is_none()
                        .then_some(*frequency_parameter)
                        .flatten();
                    (
                        Analogy::Msd,
                        *mass,
                        *position,
                        k,
                        *damping,
                        0.0,
                        initial,
                        lambda,
                    )
                }
                SloshMode::Pendulum {
                    mass,
                    hinge,
                    length,
                    damping,
                    initial,
                } => {
                    p.finite(&format!("{base}/hinge"), hinge);
                    p.positive(&format!("{base}/length"), *length);
                    (
                        Analogy::Pendulum,
                        *mass,
                        *hinge,
                        0.0,
                        *damping,
                        *length,
                        initial,
                        None,
                    )
                }
                SloshMode::Mode {
                    mass,
                    frequency,
                    damping_ratio,
                    position,
                    initial,
                } => {
                    p.finite(&format!("{base}/position"), position);
                    let w_ok = p.positive(&format!("{base}/frequency"), *frequency);
                    p.non_negative(&format!("{base}/damping_ratio"), *damping_ratio);
                    // A pendulum mapping without a nominal acceleration has its problem
                    // recorded already; any positive stand-in keeps the rest checkable.
                    let a = nominal.filter(|_| w_ok).unwrap_or(*frequency * *frequency);
                    let mut m =
                        mapping.map(*mass, *frequency, *damping_ratio, (*position).into(), a);
                    if nominal.is_none() {
                        // No acceleration to refer the frequency to: a fixed stiffness.
                        m.frequency_parameter = None;
                    }
                    (
                        m.analogy,
                        m.mass,
                        m.anchor.into(),
                        m.stiffness,
                        m.damping,
                        m.length,
                        initial,
                        m.frequency_parameter,
                    )
                }
            };
            p.positive(&format!("{base}/mass"), mass);
            // An analogy-neutral mode's damping is derived from its damping ratio, checked
            // above: only a field the user wrote is reported.
            if !matches!(mode, SloshMode::Mode { .. }) {
                p.non_negative(&format!("{base}/damping"), damping);
            }
            let (displacement, velocity, direction) = initial
                .as_ref()
                .map(|i| (i.displacement, i.velocity, i.direction))
                .unwrap_or(([0.0; 2], [0.0; 2], None));
            let d_ok = p.finite(&format!("{base}/initial/displacement"), &displacement);
            let v_ok = p.finite(&format!("{base}/initial/velocity"), &velocity);
            let mut rod = None;
            if analogy != Analogy::Pendulum {
                if direction.is_some() {
                    p.push(
                        format!("{base}/initial/direction"),
                        "only a pendulum has a rod direction",
                    );
                }
            } else if d_ok && v_ok && length.is_finite() && length > 0.0 {
                rod = initial_rod(&mut p, &base, length, displacement, velocity, direction);
            }
            modes.push(Mode {
                analogy,
                mass,
                stiffness,
                damping,
                anchor: Vector3::from(anchor),
                length,
                frequency_parameter: lambda,
                displacement,
                velocity,
                rod,
            });
        }

        let flow = self.flow(&at, thrust_ok, &mut p);
        let thrust_profile = self
            .thrust
            .as_ref()
            .map(|t| t.magnitude.clone())
            .unwrap_or(Profile::Constant(0.0));
        let burnt_at_end = if self.duration.is_finite() && self.duration > 0.0 {
            flow.burnt(self.duration.min(MAX_DURATION), &thrust_profile)
        } else {
            0.0
        };
        let tank_mass: f64 = self
            .tanks
            .iter()
            .map(|t| t.liquid_mass)
            .filter(|m| m.is_finite())
            .sum();
        let reference = {
            let total = self.vehicle.mass + tank_mass + modes.iter().map(|m| m.mass).sum::<f64>();
            // An invalid profile (named above) is never evaluated: a table may lack its values.
            let a = if thrust_ok {
                thrust_profile.at(0.0) / total
            } else {
                0.0
            };
            if a.is_finite() { a } else { 0.0 }
        };
        let first_tank_mode = modes.len();
        let tank_analogy = self.model.as_ref().and_then(|m| m.analogy);
        let run = crate::tank::flight::TankRun {
            analogy: tank_analogy,
            flow: &flow,
            burnt_at_end,
            nominal_acceleration: reference,
            first_mode: first_tank_mode,
        };
        let tanks = crate::tank::flight::build_tanks(&self.tanks, &run, &at, &mut p);
        if modes.len() + tanks.iter().map(|(_, m)| m.len()).sum::<usize>() > MAX_MODES {
            p.push(
                at("/tanks"),
                format!("the slosh entries and the tanks' modes are more than {MAX_MODES}"),
            );
        }
        if !self.tanks.is_empty()
            && self.model.as_ref().and_then(|m| m.formulation) == Some(Formulation::Integrated)
        {
            p.push(
                at("/model/formulation"),
                "the integrated formulation with tanks is not built yet: its lumped body would need the draining mass too",
            );
        }
        if let Some(m) = self.model.as_ref()
            && m.lump.is_some()
            && m.formulation != Some(Formulation::Integrated)
        {
            p.push(
                at("/model/lump"),
                "applies to the integrated formulation only (`\"formulation\": \"integrated\"`)",
            );
        }
        let mut tank_models = Vec::with_capacity(tanks.len());
        for (model, tank_modes) in tanks {
            modes.extend(tank_modes);
            tank_models.push(model);
        }

        p.finite(&at("/initial/position"), &self.initial.position);
        p.finite(&at("/initial/velocity"), &self.initial.velocity);
        p.finite(&at("/initial/rates"), &self.initial.rates);
        let mut attitude = UnitQuaternion::identity();
        if p.finite(&at("/initial/attitude"), &self.initial.attitude) {
            let [w, x, y, z] = self.initial.attitude;
            let q = Quaternion::new(w, x, y, z);
            if q.norm() <= 1e-12 {
                p.push(at("/initial/attitude"), "must be a non-zero quaternion");
            } else if (q.norm() - 1.0).abs() > ATTITUDE_NORM_TOLERANCE {
                p.push(
                    at("/initial/attitude"),
                    format!(
                        "must be a unit quaternion: its norm is {}, and only within {ATTITUDE_NORM_TOLERANCE} of 1 is it normalised",
                        q.norm()
                    ),
                );
            } else {
                attitude = UnitQuaternion::from_quaternion(q);
            }
        }
        let duration_ok = p.positive(&at("/duration"), self.duration);
        let interval_ok = p.positive(&at("/output_interval"), self.output_interval);
        if duration_ok && self.duration > MAX_DURATION {
            p.push(at("/duration"), format!("must be at most {MAX_DURATION} s"));
        }
        if duration_ok && interval_ok {
            if self.output_interval > self.duration {
                p.push(at("/output_interval"), "must not exceed the duration");
            } else if (self.duration / self.output_interval) > MAX_SAMPLES as f64 {
                p.push(
                    at("/output_interval"),
                    format!("gives more than {MAX_SAMPLES} samples over the duration"),
                );
            }
        }
        let initial_attitude = attitude.quaternion();
        let control = self.control.as_ref().and_then(|c| {
            crate::control::Control::from_section(
                c,
                [
                    initial_attitude.w,
                    initial_attitude.i,
                    initial_attitude.j,
                    initial_attitude.k,
                ],
                self.duration,
                &at,
                &mut p,
            )
        });
        if control.as_ref().is_some_and(|c| c.gimbal.is_some())
            && (direction - Vector3::x()).norm() > 1e-12
        {
            p.push(
                at("/thrust/direction"),
                "with control.gimbal the thrust axis is x_b, [1, 0, 0]: the gimbal turns the engine from it",
            );
        }
        let (terms, variant) = resolve_terms(self.model.as_ref(), &at("/model"), &mut p);
        let settings = Settings::from_options(
            self.integrator.as_ref(),
            Method::default_for(control.as_ref().and_then(|c| c.period)),
            &at("/integrator"),
            &mut p,
        );
        if settings.method == Method::Rk4
            && interval_ok
            && self.integrator.as_ref().and_then(|i| i.step).is_some()
            && settings.step > self.output_interval
        {
            p.push(
                at("/integrator/step"),
                format!(
                    "must not exceed the output interval ({} s): RK4 steps land on every sample, so a longer step would silently become the interval",
                    self.output_interval
                ),
            );
        }
        p.into_result()?;

        let thrust = self.thrust.as_ref();
        let dry = MassProperties {
            mass: self.vehicle.mass,
            cg: Vector3::from(self.vehicle.cg),
            inertia: Matrix3::from_fn(|r, c| self.vehicle.inertia[r][c]),
        };
        let burnt = crate::tank::flight::Burnt::new(
            &flow,
            &thrust.map_or(Profile::Constant(0.0), |t| t.magnitude.clone()),
        );
        let base_mass = dry.mass + modes[..first_tank_mode].iter().map(|m| m.mass).sum::<f64>();
        for tank in &mut tank_models {
            tank.dry_sum = crate::tank::flight::RigidSum::of(&dry);
            tank.base_mass = base_mass;
            tank.burnt = burnt.clone();
        }
        let mut system = System {
            gravity: Vector3::from(self.gravity),
            mass: self.vehicle.mass,
            cg: Vector3::from(self.vehicle.cg),
            inertia: Matrix3::from_fn(|r, c| self.vehicle.inertia[r][c]),
            thrust_point: Vector3::from(thrust.map(|t| t.point).unwrap_or([0.0; 3])),
            thrust_direction: direction,
            thrust: thrust
                .map(|t| t.magnitude.clone())
                .unwrap_or(Profile::Constant(0.0)),
            torque: self.torque.clone().unwrap_or(Profile::Constant([0.0; 3])),
            modes,
            position: Vector3::from(self.initial.position),
            velocity: Vector3::from(self.initial.velocity),
            attitude,
            rates: Vector3::from(self.initial.rates),
            duration: self.duration,
            output_interval: self.output_interval,
            terms,
            variant,
            formulation: self
                .model
                .as_ref()
                .and_then(|m| m.formulation)
                .unwrap_or_default(),
            lump: self.model.as_ref().and_then(|m| m.lump).unwrap_or_default(),
            settings,
            control,
            tanks: tank_models,
            flow,
            dry,
            tank_times: None,
        };
        if !system.tanks.is_empty() {
            let mut live = system.clone();
            system.tanks_at(0.0, &mut live);
            system.modes = live.modes;
            system.mass = live.mass;
            system.cg = live.cg;
            system.inertia = live.inertia;
            system.tank_times =
                crate::tank::time_table::TimeTable::build(&system).map(std::sync::Arc::new);
        }
        Ok(system)
    }

    /// The engine's flow: `thrust.mass_flow`, or `thrust.isp`, checked.
    fn flow(
        &self,
        at: &dyn Fn(&str) -> String,
        thrust_ok: bool,
        p: &mut Problems,
    ) -> crate::tank::flight::Flow {
        use crate::tank::flight::Flow;
        let Some(thrust) = &self.thrust else {
            return Flow::None;
        };
        let flow = match (&thrust.mass_flow, thrust.isp) {
            (Some(_), Some(_)) => {
                p.push(at("/thrust/isp"), "give either mass_flow or isp, not both");
                Flow::None
            }
            (Some(rate), None) => {
                if check_profile(p, &at("/thrust/mass_flow"), rate, |v| vec![*v], true) {
                    Flow::Rate(rate.clone())
                } else {
                    Flow::None
                }
            }
            (None, Some(isp)) => {
                if p.positive(&at("/thrust/isp"), isp) && thrust_ok {
                    Flow::Isp(isp)
                } else {
                    Flow::None
                }
            }
            (None, None) => Flow::None,
        };
        if !matches!(flow, Flow::None) && self.tanks.is_empty() {
            let field = if thrust.isp.is_some() {
                "/thrust/isp"
            } else {
                "/thrust/mass_flow"
            };
            p.push(
                at(field),
                "drains the tanks, and the scenario has none: give `tanks`, or leave it out",
            );
        }
        flow
    }
}
