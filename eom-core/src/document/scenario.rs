//! The scenario document of docs/model.md, as written: one run of the lander with its slosh
//! modes, tanks, control and integrator.
//!
//! Parsing is strict: an unknown field is an error naming it (a misspelt `"torqeu"` must not
//! silently mean "no torque"). Validation ([`crate::model::validate`]) then collects *every*
//! problem, each named by a JSON pointer (`/slosh/1/length`) with its reason, and only a fully
//! valid document becomes a [`crate::model::System`] in SI units and body-frame components.

use crate::document::damping::ModeDamping;
use crate::document::integrator::IntegratorOptions;
use crate::document::problems::InvalidDocument;
use crate::document::profile::Profile;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Largest number of samples one result may hold.
pub const MAX_SAMPLES: usize = 2_000_000;
/// A run's notes name the fixed-stiffness MSDs when the axial acceleration changes by more than
/// this fraction over the run.
pub(crate) const FIXED_STIFFNESS_NOTE: f64 = 0.05;
/// Longest simulated duration (s).
pub const MAX_DURATION: f64 = 3_600.0;
/// Most slosh modes in one scenario.
pub const MAX_MODES: usize = 64;
/// A mode above this natural frequency (Hz) gets a note: propellant slosh in a lander's tanks is
/// well below it.
pub const SLOSH_FREQUENCY_NOTE: f64 = 20.0;
/// How far from 1 the norm of a document's attitude quaternion may be to be normalised silently;
/// beyond it the quaternion is refused (a norm of 3.8 is a mistake, not a rounding).
pub(crate) const ATTITUDE_NORM_TOLERANCE: f64 = 1e-3;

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
    #[cfg_attr(feature = "openapi", schema(value_type = Option<crate::document::profile::VectorProfile>))]
    pub torque: Option<Profile<[f64; 3]>>,
    /// The slosh modes, in output order.
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(max_items = 64))]
    pub slosh: Vec<SloshMode>,
    /// Tanks described by geometry and propellant (docs/tanks.md): their modes follow the `slosh`
    /// entries, with parameters that follow the fill and the acceleration.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    #[cfg_attr(feature = "openapi", schema(max_items = 16))]
    pub tanks: Vec<crate::document::tank::TankEntry>,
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
    pub control: Option<crate::document::control::ControlSection>,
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
        /// `c` (N·s/m), or a law of the amplitude (see [`ModeDamping`]).
        damping: ModeDamping,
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
        /// Hinge coefficient `c` (N·m·s/rad), or a law of the amplitude (see [`ModeDamping`]).
        damping: ModeDamping,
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
        /// Damping ratio ζ, or a law of the amplitude (see [`ModeDamping`]).
        #[serde(default)]
        damping_ratio: ModeDamping,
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
    use crate::document::damping::ModeDamping;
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
        pub damping: ModeDamping,
        #[serde(default)]
        pub initial: Option<ModeInitial>,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Pendulum {
        pub mass: f64,
        pub hinge: [f64; 3],
        pub length: f64,
        pub damping: ModeDamping,
        #[serde(default)]
        pub initial: Option<ModeInitial>,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Mode {
        pub mass: f64,
        pub frequency: f64,
        #[serde(default)]
        pub damping_ratio: ModeDamping,
        pub position: [f64; 3],
        #[serde(default)]
        pub initial: Option<ModeInitial>,
    }
}

impl<'de> Deserialize<'de> for SloshMode {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use crate::document::read::{ReadError, nested, read_nested};
        use serde::de::Error;
        let mut map = serde_json::Map::<String, serde_json::Value>::deserialize(d)?;
        let kind = match map.remove("type") {
            Some(serde_json::Value::String(kind)) => kind,
            Some(other) => {
                return Err(nested(
                    "/type",
                    ReadError::Custom(format!(
                        "must be \"msd\", \"pendulum\" or \"mode\", found {other}"
                    )),
                ));
            }
            None => return Err(D::Error::missing_field("type")),
        };
        let fields = serde_json::Value::Object(map);
        Ok(match kind.as_str() {
            "msd" => {
                let e: entry::Msd = read_nested(&fields)?;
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
                let e: entry::Pendulum = read_nested(&fields)?;
                SloshMode::Pendulum {
                    mass: e.mass,
                    hinge: e.hinge,
                    length: e.length,
                    damping: e.damping,
                    initial: e.initial,
                }
            }
            "mode" => {
                let e: entry::Mode = read_nested(&fields)?;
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
                    ReadError::UnknownVariant {
                        variant: other.to_string(),
                        expected: vec!["msd".into(), "pendulum".into(), "mode".into()],
                    },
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
    /// pseudo-weight) fed back at the attachment point. See [`crate::model::integrated`].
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
    /// `false`: every slosh mode's damping law at its linear part `ζ₀` (the ablation of the
    /// nonlinearity: see [`ModeDamping`]). Default `true`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nonlinear_damping: Option<bool>,
}

impl Scenario {
    /// Parses a scenario document strictly (unknown fields are errors), then checks it: every
    /// problem at once ([`crate::document::parse`]; the checks are the model's validation).
    pub fn from_json(json: &str) -> Result<Scenario, InvalidDocument> {
        crate::document::parse::parse_document(json)
    }
}
