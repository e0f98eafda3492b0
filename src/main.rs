//! The `lidartrack` command line: a thin layer over the library. Exit codes: 0 success,
//! 1 error (the message names the file and what was wrong), 2 usage error.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("lidartrack: error: {e:#}");
            ExitCode::from(1)
        }
    }
}
