//! `slipc synergies`: the synergy search of a problem's `family { … }` (issue 13), ranked,
//! with shards (`--shard i/n --out FILE`) and `slipc synergies merge`.
//!
//! Owns the arguments, the thread pool, the progress bar and the files; the evaluation, the
//! ranking and the renderings are `crate::search`'s. It must not touch other commands.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};

use super::domain::{parse_grid, parse_shard, parse_slice};
use super::limits::{MAX_RUNS, MAX_STEPS, MAX_STUDY_STEPS, deltas};
use super::load::{self, color};
use super::output::{Failure, pretty};
use crate::domain::Grid;
use crate::plot::write_atomically;
use crate::search::{self, DomainSettings, RankBy, Report, RobustSettings, SearchConfig};
use crate::sim::robust::Noise;

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SynergiesArgs {
    #[command(subcommand)]
    pub command: Option<SynergiesCommand>,
    /// The spec file; its problem declares `family { … }`.
    #[arg(required = true)]
    pub spec: Option<PathBuf>,
    /// Override a field of the spec (repeatable), as for the other commands.
    #[arg(long = "set", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// The problem (default: the first in the file).
    #[arg(long)]
    pub problem: Option<String>,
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
    /// The domain bitmaps of the best candidates as small multiples (PNG).
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// The same as SVG.
    #[arg(long)]
    pub svg: Option<PathBuf>,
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

/// Panels of the figure.
const FIGURE_PANELS: usize = 9;

fn io(path: &Path, e: impl std::fmt::Display) -> Failure {
    Failure::io(format!("{}: {e}", path.display()), 1)
}

fn rank_by(v: &View) -> Result<RankBy, Failure> {
    RankBy::parse(&v.rank_by).ok_or_else(|| {
        let names: Vec<&str> = RankBy::ALL.iter().map(|(_, n)| *n).collect();
        Failure::argument(format!(
            "--rank-by {}: not a measure (one of {})",
            v.rank_by,
            names.join(", ")
        ))
    })
}

fn check_views(inputs: &[&Path], v: &View, extra: Option<(&str, &Path)>) -> Result<(), Failure> {
    let mut outs: Vec<(&str, &Path)> = extra.into_iter().collect();
    for (flag, p) in [("--png", &v.png), ("--svg", &v.svg), ("--csv", &v.csv)] {
        if let Some(p) = p {
            outs.push((flag, p.as_path()));
        }
    }
    crate::plot::check_outputs(inputs, &outs).map_err(|e| Failure::argument(e.to_string()))?;
    for (flag, p, ext) in [("--png", &v.png, "png"), ("--svg", &v.svg, "svg")] {
        if let Some(p) = p
            && !p.extension().is_some_and(|e| e.eq_ignore_ascii_case(ext))
        {
            return Err(Failure::argument(format!(
                "{flag} {}: the file must end in .{ext}",
                p.display()
            )));
        }
    }
    Ok(())
}

pub fn run(
    a: &SynergiesArgs,
    stdout: &mut dyn Write,
    stderr: &mut dyn Write,
) -> Result<i32, Failure> {
    if let Some(SynergiesCommand::Merge(m)) = &a.command {
        return merge(m, stdout);
    }
    let Some(spec_path) = &a.spec else {
        return Err(Failure::argument("synergies: a spec file is needed"));
    };
    crate::domain::check_threads(a.threads)
        .map_err(|m| Failure::argument(format!("--threads: {m}")))?;
    let by = rank_by(&a.view)?;
    check_views(
        &[spec_path],
        &a.view,
        a.out.as_deref().map(|p| ("--out", p)),
    )?;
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
    let domain = match &a.slice {
        Some(s) => {
            let axes = parse_slice(s)?;
            let (nx, ny) = parse_grid(&a.grid)?;
            let grid = Grid::new(axes, nx, ny, 1)
                .map_err(|e| Failure::argument(format!("--slice: {e}")))?;
            Some(DomainSettings { grid })
        }
        None => None,
    };
    let robust = if a.runs > 0 {
        let Some(n) = &a.noise else {
            return Err(Failure::argument("--runs needs --noise SIGMAS"));
        };
        let noise = Noise::parse(n).map_err(|m| Failure::argument(format!("--noise: {m}")))?;
        deltas("--noise", &crate::model::Apex::<f64>::NAMES, &noise.0)?;
        if a.steps == 0 || a.steps > MAX_STEPS || a.runs > MAX_RUNS {
            return Err(Failure::argument(format!(
                "--steps must be from 1 to {MAX_STEPS} and --runs at most {MAX_RUNS}"
            )));
        }
        if a.runs.saturating_mul(a.steps) > MAX_STUDY_STEPS {
            return Err(Failure::argument(format!(
                "--runs {} x --steps {} is beyond the limit of {MAX_STUDY_STEPS} simulated steps per law",
                a.runs, a.steps
            )));
        }
        Some(RobustSettings {
            runs: a.runs,
            steps: a.steps,
            seed: a.seed,
            noise,
        })
    } else {
        None
    };
    let l = load::load(spec_path, &a.set, color() && !a.view.json)?;
    let p = load::problem(&l, a.problem.as_deref())?;
    let Some(family) = &p.family else {
        return Err(Failure::argument(format!(
            "problem `{}` declares no `family {{ … }}` of candidate synergies (docs/language.md, \"Synergy families\")",
            p.name
        )));
    };
    let count = family.count;
    let base = load::lower(&l, p)?;
    let ks = search::shard_candidates(count, shard)
        .map_err(|e| Failure::argument(format!("--shard: {e}")))?;
    let cfg = SearchConfig { domain, robust };
    let fingerprint = search::fingerprint(&l.source, &p.name, &cfg);

    let bar = if a.view.json || !std::io::stderr().is_terminal() {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(ks.len() as u64);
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
    let cands = pool
        .install(|| search::search(&base, &ks, &cfg, &|| bar.inc(1)))
        .map_err(|e| Failure::argument(e.to_string()))?;
    bar.finish_and_clear();
    let shard_field = shard.map(|(i, n)| [i, n]);
    let r = search::report(&base, fingerprint, shard_field, cands, by);
    if let (Some(out), Some(_)) = (&a.out, shard) {
        write_atomically(out, &search::output::shard_bytes(&r)).map_err(|e| io(out, e))?;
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
            emit(&r, &a.view, &l.overrides, &l.echo(), stdout)?;
        }
        return Ok(0);
    }
    if let Some(out) = &a.out {
        write_atomically(out, &search::output::shard_bytes(&r)).map_err(|e| io(out, e))?;
    }
    emit(&r, &a.view, &l.overrides, &l.echo(), stdout)
}

fn emit(
    r: &Report,
    v: &View,
    overrides: &[crate::syntax::overrides::Override],
    echo: &str,
    stdout: &mut dyn Write,
) -> Result<i32, Failure> {
    if let Some(p) = &v.csv {
        let bytes = search::output::csv_bytes(r, v.top).map_err(|e| io(p, e))?;
        write_atomically(p, &bytes).map_err(|e| io(p, e))?;
    }
    let panels = v.top.unwrap_or(FIGURE_PANELS).min(FIGURE_PANELS);
    if let Some(p) = &v.png {
        search::output::write_png(r, panels, p).map_err(|e| io(p, e))?;
    }
    if let Some(p) = &v.svg {
        search::output::write_svg(r, panels, p).map_err(|e| io(p, e))?;
    }
    if v.json {
        let mut doc = search::output::document(r, v.top);
        // The overrides right after `schema`, as every command's document has them.
        if !overrides.is_empty()
            && let Some(obj) = doc.as_object_mut()
        {
            let mut out = serde_json::Map::new();
            for (k, x) in std::mem::take(obj) {
                out.insert(k.clone(), x);
                if k == "schema" {
                    out.insert("overrides".into(), serde_json::json!(overrides));
                }
            }
            *obj = out;
        }
        let _ = writeln!(stdout, "{}", pretty(&doc));
    } else {
        let _ = write!(stdout, "{echo}{}", search::output::table(r, v.top));
    }
    // A search where no candidate's law exists has found nothing: exit 1, as `check` does.
    Ok(if r.conditions_hold > 0 { 0 } else { 1 })
}

fn merge(m: &MergeArgs, stdout: &mut dyn Write) -> Result<i32, Failure> {
    let by = rank_by(&m.view)?;
    let inputs: Vec<&Path> = m.shards.iter().map(PathBuf::as_path).collect();
    check_views(&inputs, &m.view, None)?;
    let mut parts = Vec::new();
    for f in &m.shards {
        // A missing or unreadable input is a wrong argument (exit 2), as for every command.
        let bytes = std::fs::read(f)
            .map_err(|e| Failure::io(format!("cannot read {}: {e}", f.display()), 2))?;
        let r: Report = search::output::shard_from_bytes(&bytes)
            .map_err(|e| Failure::argument(format!("{}: {e}", f.display())))?;
        parts.push(r);
    }
    let r = search::merge(parts, by).map_err(|e| Failure::argument(e.to_string()))?;
    emit(&r, &m.view, &[], "", stdout)
}
