//! # Solving: the model in time
//!
//! The third floor: the integrators ([`integrate`]: DOP853, DP5(4), Verner 6(5), RK4, generic
//! over an [`integrate::OdeSystem`]), the adapter that makes the model's right-hand sides
//! such a system ([`plant`]), a whole run with its samples and result ([`simulate`]), a
//! host's step-by-step driver ([`stepper`]), and the FMU a host steps, as data ([`fmu`]).

pub mod fmu;
pub mod integrate;
pub mod plant;
pub mod simulate;
pub mod stepper;
