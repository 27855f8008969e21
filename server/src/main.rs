//! `slosh`: the command-line entry point. Parses the command line and hands over to
//! [`server::cli::run`]; prints a failure as one line on stderr with its exit code.

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = server::cli::Cli::parse();
    match server::cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            eprintln!("slosh: {}", failure.message.replace('\n', " "));
            ExitCode::from(failure.code)
        }
    }
}
