//! The server's integration tests, one binary (each file a module): the CLI, the HTTP service
//! and its jobs, the page in a browser, the generated clients, the Python module, the FMU, and
//! the documentation's examples against what the tools answer.

mod browser;
mod budget;
mod cli;
mod clicks;
mod client;
mod common;
mod connections;
mod fmu;
mod guard;
mod http;
mod jobs;
mod python;
mod readme;
mod slurm;
mod socket;
mod tables;
mod tokens;
mod web;
