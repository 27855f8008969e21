//! The `slosh` binary's library: the command-line jobs (and the HTTP service) over `eom-core`.
//!
//! Everything here is transport — reading documents, writing answers, mapping errors to exit
//! codes — and nothing else: the physics and the analyses are `eom-core`'s.

pub mod campaign_plot;
pub mod cli;
pub mod documents;
pub mod fmu;
pub mod formats;
pub mod history;
pub mod jobs;
pub mod openapi;
pub mod plot;
pub mod render;
pub mod service;
pub mod tank_plot;
pub mod web;
