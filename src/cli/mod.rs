//! The command line: clap definitions and one function per command, each writing its report
//! (text or `--json`) and returning the exit status.
//!
//! Owns argument parsing, rendering and exit codes (0 success, 1 a condition or a solve
//! failed or the map left its domain, 2 the spec or the arguments are wrong). It must not
//! compute anything the library does not already offer: commands call the pipeline and
//! print what comes back.

// A failure is built once per run and printed: its size does not matter.
#![allow(clippy::result_large_err)]

mod args;
mod check;
mod compile;
mod domain;
mod fit;
mod gains;
mod gait;
mod lsp;
mod map;
mod output;
mod reach;
mod simulate;
mod solve;
mod synergies;
mod timelaw;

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
    /// Parse, resolve, fit the gait, test the three conditions of the implicit function
    /// theorem and find the least horizon.
    Check(check::CheckArgs),
    /// Print the lowered target map: unknowns, equations, reference, f*, Jacobian.
    Compile(compile::CompileArgs),
    /// The solved reference gait: controls, apex state, contact and flight times.
    Gait(gait::GaitArgs),
    /// One evaluation of the N-step return map r_N at an apex, with its exact Jacobian.
    Map(map::MapArgs),
    /// The deadbeat controls for a perturbation of the reference apex.
    Solve(solve::SolveArgs),
    /// Closed-loop steps under a policy (first-step or schedule), with disturbances, figures
    /// and robustness studies under random perturbations.
    Simulate(simulate::SimulateArgs),
    /// The domain of a control law on a 2-D slice of initial apexes (Figs. 7, 9); `merge`
    /// combines shards.
    Domain(Box<domain::DomainArgs>),
    /// Format spec files in the canonical layout (comments kept).
    Fmt(FmtArgs),
    /// Search a problem's family of candidate synergy sets: conditions, Appendix C
    /// properties, domains, ranked; `merge` combines shards.
    Synergies(Box<synergies::SynergiesArgs>),
    /// The language server for editors, over stdio (runs the `slipc-lsp` binary).
    Lsp(lsp::LspArgs),
    /// Fit the parameters of a problem's synergies and criteria to observed maneuvers
    /// (docs/fitting.md), compare candidate specs, or synthesize observations.
    Fit(Box<fit::FitArgs>),
    /// The apexes one step can reach from a perturbed apex, sampled over every control
    /// (Appendix A: a lane change from rest needs two steps).
    Reach(Box<reach::ReachArgs>),
    /// The time-based law (Wu & Geyer 2013): the first step's controls against the time since
    /// apex over a range of ground heights, checked and exported; run on terrain it does not
    /// see, against fixed-control leg placement (docs/terrain.md).
    Timelaw(Box<timelaw::TimeLawArgs>),
}

#[derive(Debug, clap::Args)]
pub struct FmtArgs {
    /// Spec files to format in place.
    #[arg(required = true)]
    pub files: Vec<std::path::PathBuf>,
    /// Only check: exit 1 if a file is not formatted, change nothing.
    #[arg(long)]
    pub check: bool,
    /// Print the stable JSON document instead of text: what happened to every file.
    #[arg(long)]
    pub json: bool,
}

/// [`main_with`] for the process's own arguments, which need not be UTF-8: one that is not is
/// a usage error (exit 2) naming it, never a panic.
pub fn main_with_os(
    args: Vec<std::ffi::OsString>,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> i32 {
    let mut text = Vec::with_capacity(args.len());
    for (k, a) in args.into_iter().enumerate() {
        match a.into_string() {
            Ok(s) => text.push(s),
            Err(raw) => {
                let json = wants_json(&text);
                let failure = Failure::argument(format!(
                    "argument {k} is not valid UTF-8: `{}` (slipc takes file names and values as UTF-8 text)",
                    raw.to_string_lossy()
                ));
                return output::fail(&failure, json, out, err);
            }
        }
    }
    main_with(text, out, err)
}

/// Whether a failure is told as a JSON document: `--json`, or `compile --emit json`, whose
/// output is JSON (decided on the raw words, since a failure may come before clap parses them).
fn wants_json(args: &[String]) -> bool {
    args.iter().any(|a| a == "--json" || a == "--emit=json")
        || args.windows(2).any(|w| w[0] == "--emit" && w[1] == "json")
}

/// Parse `args` (the program name first) and run the command. Output goes to `out`,
/// diagnostics to `err`; the return value is the process exit status.
pub fn main_with(args: Vec<String>, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let json = wants_json(&args);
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
        Command::Check(a) => check::run(a, out, err),
        Command::Compile(a) => compile::run(a, out),
        Command::Gait(a) => gait::run(a, out, err),
        Command::Map(a) => map::run(a, out).map(|()| 0),
        Command::Solve(a) => solve::run(a, out, err),
        Command::Simulate(a) => simulate::run(a, out, err),
        Command::Domain(a) => domain::run(a, out, err),
        Command::Fmt(a) if a.json => Ok(fmt_json(a, out)),
        Command::Fmt(a) => Ok(crate::commands::fmt::run_fmt(&a.files, a.check, out, err)),
        Command::Lsp(a) => lsp::run(a),
        Command::Synergies(a) => synergies::run(a, out, err),
        Command::Fit(a) => fit::run(a, out, err),
        Command::Reach(a) => reach::run(a, out, err),
        Command::Timelaw(a) => timelaw::run(a, out, err),
    };
    match result {
        Ok(status) => status,
        Err(failure) => output::fail(&failure, json, out, err),
    }
}

/// `slipc fmt --json`: the document of `commands::fmt::document`, the status of the worst
/// file.
fn fmt_json(a: &FmtArgs, out: &mut dyn Write) -> i32 {
    let (doc, status) = crate::commands::fmt::document(&a.files, a.check);
    let _ = writeln!(out, "{}", output::pretty(&doc));
    status
}
