//! # Analyses: what an analyst asks of the model
//!
//! The top floor: [`compare`] (variants of one scenario: ablation, MSD against pendulum,
//! multibody against integrated), [`danger`] (the linear, planar danger zone of docs/model.md and
//! the burn sweep), [`campaign`] (closed-loop Monte Carlo of docs/campaigns.md) and [`tank`] (the
//! tank document's answer). Each runs the floors below and adds nothing to the model.

pub mod campaign;
pub mod compare;
pub mod danger;
pub mod stability;
pub mod tank;
