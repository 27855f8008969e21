//! # The model: the lander and its slosh as equations
//!
//! The second floor: what a validated document means physically. [`validate`] turns a
//! [`crate::document::scenario::Scenario`] into a [`System`] (SI units, body frame); the tanks
//! ([`tank`]) give its modes from geometry, fill and acceleration; [`control`] is its attitude
//! law; [`dynamics`] is the right-hand side `ẋ = f(t, x; terms)` the generated equations of
//! [`crate::eom`] make of it, with the state's layout; [`integrated`] is the "integrated"
//! formulation compared against it; [`effector`] hands the slosh to a host's rigid body.
//! Nothing here integrates in time: that is [`crate::solve`].

pub mod control;
pub mod dynamics;
pub mod effector;
pub mod integrated;
pub mod mode;
pub mod system;
pub mod tank;
pub mod validate;

pub use mode::{MassProperties, Mode};
pub use system::System;
