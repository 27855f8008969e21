//! The `slosh` binary's library: the command-line jobs (and the HTTP service) over `eom-core`.
//!
//! Everything here is transport — reading documents, writing answers, mapping errors to exit
//! codes — and nothing else: the physics and the analyses are `eom-core`'s. Its rooms, each
//! importing only those listed before it:
//!
//! - [`documents`]: the kinds of document and their bundled examples;
//! - [`render`]: answers written out — CSV, the SVG figures of every analysis;
//! - [`service`]: the HTTP service (state, problems, admission, routes, jobs, OpenAPI, the page);
//! - [`schema`]: each document's JSON Schema, from the service's OpenAPI components;
//! - [`cli`]: the commands, over all of the above.

pub mod cli;
pub mod documents;
pub mod render;
pub mod schema;
pub mod service;
