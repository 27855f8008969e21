//! The workspace's integration tests, one binary (each file a module): the references, the
//! conservation laws, the analytic cases, the analyses against their hand derivations, and the
//! layout of the house. One binary instead of one per file: each would link the whole of
//! eom-core again.

mod ablation;
mod baffles;
mod campaign;
mod compare;
mod control;
mod damping;
mod danger;
mod effector;
mod layout;
mod physics;
mod references;
mod stability;
mod stepper;
mod tank;
mod toggles;
mod validation;
