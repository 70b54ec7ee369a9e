//! The command line: clap definitions and one function per command, each writing its report
//! (text or `--json`) and returning the exit status.
//!
//! Owns argument parsing, rendering and exit codes (0 success, 1 a condition or a solve
//! failed or the map left its domain, 2 the spec or the arguments are wrong). It must not
//! compute anything the library does not already offer: commands call the pipeline and
//! print what comes back.

// A failure is built once per run and printed: its size does not matter.
#![allow(clippy::result_large_err)]

mod map;
mod output;

use std::io::Write;

use clap::{Parser, Subcommand};

pub use output::Failure;

/// slipc: deadbeat control problems of running, for the spatial spring-loaded inverted pendulum.
#[derive(Debug, Parser)]
#[command(name = "slipc", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// One evaluation of the N-step return map r_N at an apex, with its exact Jacobian.
    Map(map::MapArgs),
}

/// Parse `args` (the program name first) and run the command. Output goes to `out`,
/// diagnostics to `err`; the return value is the process exit status.
pub fn main_with(args: Vec<String>, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let json = args.iter().any(|a| a == "--json");
    let cli = match Cli::try_parse_from(&args) {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                let _ = write!(out, "{e}");
                return 0;
            }
            let failure = Failure::usage(&e.render().to_string());
            return output::fail(&failure, json, out, err);
        }
    };
    let result = match &cli.command {
        Command::Map(a) => map::run(a, out),
    };
    match result {
        Ok(()) => 0,
        Err(failure) => output::fail(&failure, json, out, err),
    }
}
