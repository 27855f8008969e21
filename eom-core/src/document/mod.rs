//! # Documents: what a client writes
//!
//! The first floor of the crate, along the data flow: the JSON documents of docs/model.md,
//! docs/tanks.md and docs/campaigns.md as plain serde data, how they are read ([`parse`]: every
//! problem at once), and the accumulator their checks report into ([`problems`]). Nothing here
//! knows the model, the solver or an analysis; the floors above turn these documents into
//! them ([`crate::model::validate`] makes a scenario a [`crate::model::System`]).

pub mod control;
pub mod damping;
pub mod finite;
pub mod integrator;
pub mod parse;
pub mod problems;
pub mod profile;
pub mod read;
pub mod scenario;
pub mod tank;
