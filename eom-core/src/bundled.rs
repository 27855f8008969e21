//! The bundled lunar-lander scenario: what `slosh simulate` runs when given no file.
//!
//! A braking burn: the lander descends at 25 m/s while still moving 60 m/s horizontally, thrust
//! axis tilted 60° from the vertical against its motion. At 4 s a bang-bang pitch slew
//! (±1.6 kN·m) brings the thrust axis upright by 12 s; at 14 s the engine throttles down from 32
//! to 24 kN, and a roll/yaw correction follows at 17 s. Three tanks slosh: two lateral
//! mass–spring–dampers either side of the centreline and a pendulum forward.

/// The bundled lander with its propellant described by tanks (docs/tanks.md): what `slosh simulate`
/// runs when given no file. The same braking burn, pitch-over and throttle-down as
/// [`LANDER_PITCHOVER`], with a 9000 kg dry vehicle and three tanks — two spheres of fuel
/// either side of the centreline (MSD, Mikishev damping) and a capsule of oxidiser on the axis
/// (two pendulum modes) — drained by the engine at isp 310 s in the shares 0.2, 0.2 and 0.6.
pub const LANDER_TANKS: &str = include_str!("../scenarios/lander-tanks.json");

/// The scenario document (JSON, as docs/model.md defines it).
pub const LANDER_PITCHOVER: &str = include_str!("../scenarios/lander-pitchover.json");

/// The bundled tank document: what `slosh tank` runs when given no file. docs/tanks.md's sphere
/// (radius 1.2 m, liquid oxygen at 1140 kg/m³, lunar-hover acceleration 1.625 m/s²) at fills
/// from 5 % to 95 %, three modes, smooth-wall damping (Mikishev, ν = 1.7e-7 m²/s).
pub const TANK_SPHERE: &str = include_str!("../scenarios/tank-sphere.json");

/// The bundled lander flown closed loop: [`LANDER_TANKS`]' tanks and burn, its open-loop torques
/// replaced by docs/campaigns.md's control — a commanded pitch-over (thrust axis from 60° off the
/// vertical to upright between 4 and 12 s), PD control through a gimbal limited to 0.12 rad and
/// 0.3 rad/s with a 50 ms lag, roll jets of 400 N·m, all sampled at 50 Hz.
pub const LANDER_CLOSED_LOOP: &str = include_str!("../scenarios/lander-closed-loop.json");

/// The bundled campaign (docs/campaigns.md): [`LANDER_CLOSED_LOOP`] dispersed 200 times (specific
/// impulse, lateral CG, proportional gain, oxidiser load, initial pitch rate), every case flown
/// with its tanks as MSDs and as hinge-aligned pendulums, with the bands of the oxidiser's and a
/// fuel tank's slosh, the pitch error and the pitch gimbal angle.
pub const CAMPAIGN_CLOSED_LOOP: &str = include_str!("../scenarios/campaign-closed-loop.json");
