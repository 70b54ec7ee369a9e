//! `slipc domain`: the domain of a deadbeat control law on a 2-D slice (paper §3.4, Figs. 7
//! and 9), with checkpoints, resume, shards (`--shard i/n`) and `slipc domain merge`.
//!
//! Owns the arguments, the thread pool, the progress bar and the files; the exploration and
//! the rendering are `crate::domain`'s. It must not touch other commands.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use clap::{Args, Subcommand};

use super::args::{FigureArg, ProblemArg};
use super::output::Failure;
use crate::commands::domain::{self as cmd, failure as dom};
use crate::commands::files;
use crate::commands::spec as load;
use crate::domain::output as out;
use crate::domain::{self, DomainError, Halt, Identity, State};

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct DomainArgs {
    #[command(subcommand)]
    pub command: Option<DomainCommand>,
    /// The spec file (`-`: standard input).
    #[arg(required = true)]
    pub spec: Option<PathBuf>,
    #[command(flatten)]
    pub set: super::args::SetArg,
    /// The two slice axes with their delta ranges, e.g. `x=-0.5:0.5,y=-0.5:0.5`.
    #[arg(
        long,
        allow_hyphen_values = true,
        default_value = "x=-0.5:0.5,y=-0.5:0.5"
    )]
    pub slice: String,
    /// Grid points per axis, e.g. `201x201`.
    #[arg(long, default_value = "201x201")]
    pub grid: String,
    #[command(flatten)]
    pub problem: ProblemArg,
    /// Stripes of rows, each explored from its own seed: part of the map's definition (the
    /// unit of sharding).
    #[arg(long, default_value_t = 1)]
    pub stripes: usize,
    /// Compute only shard `i` of `n` (stripes i, i+n, …); its result goes to --checkpoint.
    #[arg(long)]
    pub shard: Option<String>,
    /// State file written as the run goes (atomically); with --shard, the shard's result.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Continue from --checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    #[command(flatten)]
    pub outputs: Outputs,
    /// Test hook: stop at the first level with at least this many solutions (as if killed).
    #[arg(long, hide = true)]
    pub stop_after: Option<usize>,
}

#[derive(Debug, Args)]
pub struct Outputs {
    /// The bitmap (Figs. 7 and 9).
    #[command(flatten)]
    pub figure: FigureArg,
    /// Write every point as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Print the JSON document (every point) instead of the summary.
    #[arg(long)]
    pub json: bool,
    /// The sheets the figure draws, e.g. `1,3` (Fig. 7: E1's tongue and annulus); `unnamed`
    /// for solutions on no named sheet. Default: every sheet.
    #[arg(long, value_name = "LIST")]
    pub sheets: Option<String>,
}

impl Outputs {
    /// The files asked for, checked (figure extensions, sheets) before anything is computed.
    fn request(&self) -> Result<cmd::Outputs<'_>, Failure> {
        Ok(cmd::Outputs {
            csv: self.csv.as_deref(),
            figures: self.figure.formats()?,
            sheets: self.sheets.as_deref().map(cmd::parse_sheets).transpose()?,
        })
    }

    /// `(flag, path)` of every output, `state` (the state file) first.
    fn files<'a>(&'a self, state: Option<(&'a str, &'a Path)>) -> Vec<(&'a str, &'a Path)> {
        let mut v: Vec<(&str, &Path)> = state.into_iter().collect();
        v.extend(self.figure.outputs());
        if let Some(p) = &self.csv {
            v.push(("--csv", p.as_path()));
        }
        v
    }
}

#[derive(Debug, Subcommand)]
pub enum DomainCommand {
    /// Combine the state files of every shard into the result of one run.
    Merge(MergeArgs),
}

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shards' state files.
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
    /// The merged state file.
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub outputs: Outputs,
}

pub fn run(a: &DomainArgs, stdout: &mut dyn Write, stderr: &mut dyn Write) -> Result<i32, Failure> {
    if let Some(DomainCommand::Merge(m)) = &a.command {
        return merge(m, stdout, stderr);
    }
    let Some(spec_path) = &a.spec else {
        return Err(Failure::argument("domain: a spec file is needed"));
    };
    crate::domain::check_threads(a.threads)
        .map_err(|m| Failure::argument(format!("--threads: {m}")))?;
    // The checkpoint is read and rewritten by design; nothing else may overwrite the spec,
    // the checkpoint, or another output.
    let checkpoint_out = a.checkpoint.as_deref().map(|p| ("--checkpoint", p));
    files::check(&[spec_path], &a.outputs.files(checkpoint_out))?;
    let wanted = a.outputs.request()?;
    if let Some(cp) = &a.checkpoint {
        files::check(&[cp], &a.outputs.files(None))?;
    }
    let (nx, ny) = cmd::parse_grid(&a.grid)?;
    // The grid's own checks (an empty range, stripes) before the spec is read, where the
    // slice names apex components; a declared model's coordinates are known once it is.
    if let Ok(axes) = cmd::parse_slice(&a.slice) {
        domain::Grid::new(axes, nx, ny, a.stripes).map_err(dom)?;
    }
    if a.resume && a.checkpoint.is_none() {
        return Err(Failure::argument("--resume needs --checkpoint FILE"));
    }
    if a.shard.is_some() && a.checkpoint.is_none() {
        return Err(Failure::argument(
            "--shard needs --checkpoint FILE: the shard's result, for `slipc domain merge`",
        ));
    }
    let shard = a.shard.as_deref().map(cmd::parse_shard).transpose()?;
    let stripes = cmd::stripes(a.stripes, shard)?;
    let l = load::load(
        spec_path,
        &a.set.set,
        crate::diag::use_color() && !a.outputs.json,
    )?;
    let mut plan = cmd::plan_named(
        &l,
        a.problem.problem.as_deref(),
        &a.slice,
        (nx, ny),
        a.stripes,
    )?;
    plan.config.stop_after = a.stop_after;
    cmd::check_figures(&plan, &wanted)?;
    let identity = plan.identity.clone();
    let (slice, cfg) = (&plan.slice, &plan.config);

    let resume = a.checkpoint.as_deref().filter(|_| a.resume);
    let mut state = cmd::start_state(&plan, stripes, resume)?;

    let total = (nx * ny) as u64;
    let bar = if a.outputs.json || !std::io::stderr().is_terminal() {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(total);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40.green}] {pos}/{len} solutions, {per_sec}, about {eta} left",
        ) {
            b.set_style(style.progress_chars("=> "));
        }
        b
    };
    bar.set_position(state.nodes.len() as u64);
    let mut last = Instant::now();
    let checkpoint = a.checkpoint.clone();
    let save = |s: &State| -> Result<(), Failure> {
        match &checkpoint {
            Some(cp) => cmd::save(cp, &identity, s),
            None => Ok(()),
        }
    };
    let mut observe = |s: &State| -> Result<(), DomainError> {
        bar.set_position(s.nodes.len() as u64);
        if last.elapsed() >= Duration::from_secs(2) {
            save(s).map_err(|f| DomainError::Io(f.message))?;
            last = Instant::now();
        }
        Ok(())
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()
        .map_err(|e| Failure::argument(format!("--threads: {e}")))?;
    let outcome = pool.install(|| domain::explore(slice, &mut state, cfg, &mut observe));
    bar.finish_and_clear();
    save(&state)?;
    match outcome {
        Ok(()) => {}
        Err(Halt::Stopped) => {
            let _ = writeln!(
                stdout,
                "stopped after {} solutions (test hook); resume with --resume",
                state.nodes.len()
            );
            return Ok(3);
        }
        Err(Halt::Error(e)) => return Err(dom(e)),
    }
    let status = emit(
        &identity,
        &state,
        &wanted,
        &l.overrides,
        a.outputs.json,
        stdout,
        stderr,
    )?;
    if let (Some(shard), true) = (&a.shard, status != 0) {
        // A shard whose stripes all lie outside the domain is a finished shard all the same:
        // its result is the state file, for `slipc domain merge`.
        let _ = writeln!(
            stderr,
            "shard {shard}: finished; no point of its stripes is inside the law's domain (merge it with the others)"
        );
        return Ok(0);
    }
    if status != 0 {
        let _ = writeln!(
            stderr,
            "error: no point of the slice is inside the law's domain (the seeds failed and the global search found no solution: see the report)"
        );
    }
    Ok(status)
}

fn emit(
    identity: &Identity,
    state: &State,
    wanted: &cmd::Outputs<'_>,
    overrides: &[crate::syntax::overrides::Override],
    json: bool,
    stdout: &mut dyn Write,
    stderr: &mut dyn Write,
) -> Result<i32, Failure> {
    let e = cmd::emit(identity, state, wanted, overrides)?;
    super::args::write_files(&e.files, json, stderr)?;
    let text = if json {
        super::output::pretty(&e.document) + "\n"
    } else {
        let list: Vec<String> = overrides
            .iter()
            .map(|o| format!("{} = {}", o.name, o.value))
            .collect();
        let echo = if list.is_empty() {
            String::new()
        } else {
            format!("with --set {}\n", list.join(", "))
        };
        echo + &out::summary_text(&e.report)
    };
    let _ = stdout.write_all(text.as_bytes());
    Ok(e.status)
}

fn merge(m: &MergeArgs, stdout: &mut dyn Write, stderr: &mut dyn Write) -> Result<i32, Failure> {
    let inputs: Vec<&Path> = m.shards.iter().map(PathBuf::as_path).collect();
    files::check(&inputs, &m.outputs.files(Some(("--out", &m.out))))?;
    let wanted = m.outputs.request()?;
    let (identity, state) = cmd::merge(&inputs)?;
    cmd::save(&m.out, &identity, &state)?;
    let status = emit(
        &identity,
        &state,
        &wanted,
        &[],
        m.outputs.json,
        stdout,
        stderr,
    )?;
    if status != 0 {
        let _ = writeln!(
            stderr,
            "error: no point of the slice is inside the law's domain (the seeds failed and the global search found no solution: see the report)"
        );
    }
    Ok(status)
}
