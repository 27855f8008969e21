//! The bundled lunar-lander scenario: what `slosh simulate` runs when given no file.
//!
//! A braking burn: the lander descends at 25 m/s while still moving 60 m/s horizontally, thrust
//! axis tilted 60° from the vertical against its motion. At 4 s a bang-bang pitch slew
//! (±1.6 kN·m) brings the thrust axis upright by 12 s; at 14 s the engine throttles down from 32
//! to 24 kN, and a roll/yaw correction follows at 17 s. Three tanks slosh: two lateral
//! mass–spring–dampers either side of the centreline and a pendulum forward.

/// The scenario document (JSON, as MODEL.md defines it).
pub const LANDER_PITCHOVER: &str = include_str!("../scenarios/lander-pitchover.json");
