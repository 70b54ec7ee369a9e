//! `slipc synergies`: the synergy search of a problem's `family { … }` (issue 13), ranked,
//! with shards (`--shard i/n --out FILE`) and `slipc synergies merge`.
//!
//! Owns the arguments, the thread pool, the progress bar and the files; the evaluation, the
//! ranking and the renderings are `crate::search`'s. It must not touch other commands.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};

use super::args::FigureArg;
use super::output::{Failure, pretty};
use crate::commands::domain::{parse_grid, parse_shard};
use crate::commands::synergies as cmd;
use crate::commands::{self, spec as load};
use crate::search::{self, Report};

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SynergiesArgs {
    #[command(subcommand)]
    pub command: Option<SynergiesCommand>,
    /// The spec file; its problem declares `family { … }`.
    #[arg(required = true)]
    pub spec: Option<PathBuf>,
    #[command(flatten)]
    pub set: super::args::SetArg,
    #[command(flatten)]
    pub problem: super::args::ProblemArg,
    /// Map each law's domain on this slice, e.g. `x=-4:4,y=-4:4` (as `slipc domain`).
    #[arg(long, allow_hyphen_values = true)]
    pub slice: Option<String>,
    /// Grid of the domain maps, e.g. `41x41`.
    #[arg(long, default_value = "41x41")]
    pub grid: String,
    /// Robustness: runs of the first-step policy under `--noise` per law (0: none).
    #[arg(long, default_value_t = 0)]
    pub runs: usize,
    /// Robustness: steps K a run must stay in the domain.
    #[arg(long, default_value_t = 10)]
    pub steps: usize,
    /// Robustness: sigma of the apex perturbation drawn at every apex, e.g. `y=1cm,xd=2cm/s`.
    #[arg(long, allow_hyphen_values = true)]
    pub noise: Option<String>,
    /// Robustness: the seed of the draws.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Compute only shard `i` of `n` (candidates i-1, i-1+n, …) into --out.
    #[arg(long)]
    pub shard: Option<String>,
    /// The shard's result file, for `slipc synergies merge`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    #[command(flatten)]
    pub view: View,
}

/// How the result is shown (also after a merge).
#[derive(Debug, Args)]
pub struct View {
    /// Rank by: domain, area, multiple, distance, newton, robustness, greedy, expressible,
    /// energy, index.
    #[arg(long, default_value = "domain")]
    pub rank_by: String,
    /// Show only the best N candidates (table, CSV, JSON; the figure shows at most 9).
    #[arg(long)]
    pub top: Option<usize>,
    /// Print the JSON document instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Write the ranked rows as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// The domain bitmaps of the best candidates as small multiples.
    #[command(flatten)]
    pub figure: FigureArg,
}

impl View {
    /// The view asked for, checked (measure, figure extensions) and the outputs clear of
    /// `inputs` and of each other.
    fn request(
        &self,
        inputs: &[&Path],
        extra: Option<(&str, &Path)>,
    ) -> Result<(search::RankBy, cmd::View<'_>), Failure> {
        let by = cmd::rank_by("--rank-by", &self.rank_by)?;
        let mut outs: Vec<(&str, &Path)> = extra.into_iter().collect();
        outs.extend(self.figure.outputs());
        if let Some(p) = &self.csv {
            outs.push(("--csv", p.as_path()));
        }
        commands::files::check(inputs, &outs)?;
        let view = cmd::View {
            top: self.top,
            csv: self.csv.as_deref(),
            figures: self.figure.formats()?,
        };
        Ok((by, view))
    }
}

#[derive(Debug, Subcommand)]
pub enum SynergiesCommand {
    /// Combine the shards' result files into the result of one run.
    Merge(MergeArgs),
}

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shards' result files.
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
    #[command(flatten)]
    pub view: View,
}

pub fn run(
    a: &SynergiesArgs,
    stdout: &mut dyn Write,
    stderr: &mut dyn Write,
) -> Result<i32, Failure> {
    if let Some(SynergiesCommand::Merge(m)) = &a.command {
        return merge(m, stdout, stderr);
    }
    let Some(spec_path) = &a.spec else {
        return Err(Failure::argument("synergies: a spec file is needed"));
    };
    crate::domain::check_threads(a.threads)
        .map_err(|m| Failure::argument(format!("--threads: {m}")))?;
    let (by, view) = a
        .view
        .request(&[spec_path], a.out.as_deref().map(|p| ("--out", p)))?;
    let shard = match &a.shard {
        Some(s) => {
            if a.out.is_none() {
                return Err(Failure::argument(
                    "--shard needs --out FILE: the shard's result, for `slipc synergies merge`",
                ));
            }
            Some(parse_shard(s)?)
        }
        None => None,
    };
    // The slice's names are the problem's (the SLIP's apex, or a declared model's section
    // coordinates): read once the spec is loaded; the grid is checked at once.
    let slice = match &a.slice {
        Some(s) => Some((s.as_str(), parse_grid(&a.grid)?)),
        None => None,
    };
    // The noise's names are the problem's too: read once the spec is loaded.
    let robust = if a.runs > 0 {
        let Some(n) = &a.noise else {
            return Err(Failure::argument("--runs needs --noise SIGMAS"));
        };
        Some(cmd::RobustText {
            runs: a.runs,
            steps: a.steps,
            seed: a.seed,
            noise: n,
        })
    } else {
        None
    };
    let l = load::load(
        spec_path,
        &a.set.set,
        crate::diag::use_color() && !a.view.json,
    )?;
    let plan = cmd::plan_named(&l, a.problem.problem.as_deref(), slice, robust, shard)?;

    let bar = if a.view.json || !std::io::stderr().is_terminal() {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(plan.candidates.len() as u64);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40.green}] {pos}/{len} candidates, about {eta} left",
        ) {
            b.set_style(style.progress_chars("=> "));
        }
        b
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()
        .map_err(|e| Failure::argument(format!("--threads: {e}")))?;
    let found =
        pool.install(|| search::search(&plan.base, &plan.candidates, &plan.config, &|| bar.inc(1)));
    bar.finish_and_clear();
    let r = cmd::report(&plan, found, by)?;
    if let (Some(out), Some(_)) = (&a.out, shard) {
        commands::files::write(&[cmd::shard_file(&r, out)])?;
        let _ = writeln!(
            stderr,
            "shard {}: {} candidates written to {} (merge with `slipc synergies merge`)",
            a.shard.as_deref().unwrap_or(""),
            r.candidates.len(),
            out.display()
        );
        // A finished shard is exit 0 whatever its candidates; `--json` still prints its
        // document, as it does without `--shard`.
        if a.view.json {
            emit(
                &r,
                &view,
                a.view.json,
                &l.overrides,
                &l.echo(),
                stdout,
                stderr,
            )?;
        }
        return Ok(0);
    }
    if let Some(out) = &a.out {
        commands::files::write(&[cmd::shard_file(&r, out)])?;
    }
    emit(
        &r,
        &view,
        a.view.json,
        &l.overrides,
        &l.echo(),
        stdout,
        stderr,
    )
}

fn emit(
    r: &Report,
    view: &cmd::View<'_>,
    json: bool,
    overrides: &[crate::syntax::overrides::Override],
    echo: &str,
    stdout: &mut dyn Write,
    stderr: &mut dyn Write,
) -> Result<i32, Failure> {
    let e = cmd::emit(r, view, overrides)?;
    super::args::write_files(&e.files, json, stderr)?;
    if json {
        let _ = writeln!(stdout, "{}", pretty(&e.document));
    } else {
        let _ = write!(stdout, "{echo}{}", search::output::table(r, view.top));
    }
    Ok(e.status)
}

fn merge(m: &MergeArgs, stdout: &mut dyn Write, stderr: &mut dyn Write) -> Result<i32, Failure> {
    let inputs: Vec<&Path> = m.shards.iter().map(PathBuf::as_path).collect();
    let (by, view) = m.view.request(&inputs, None)?;
    let r = cmd::merge(&inputs, by)?;
    emit(&r, &view, m.view.json, &[], "", stdout, stderr)
}
