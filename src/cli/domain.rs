//! `slipc domain`: the domain of a deadbeat control law on a 2-D slice (paper §3.4, Figs. 7
//! and 9), with checkpoints, resume, shards (`--shard i/n`) and `slipc domain merge`.
//!
//! Owns the arguments, the thread pool, the progress bar and the files; the exploration and
//! the rendering are `crate::domain`'s. It must not touch other commands.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use clap::{Args, Subcommand};

use super::load::{self, color};
use super::output::Failure;
use crate::domain::output::{self as out, Report};
use crate::domain::{
    self, Axis, DomainError, ExploreConfig, Grid, Halt, Identity, SlipSlice, State,
};
use crate::model::Apex;
use crate::plot::write_atomically;

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct DomainArgs {
    #[command(subcommand)]
    pub command: Option<DomainCommand>,
    /// The spec file.
    #[arg(required = true)]
    pub spec: Option<PathBuf>,
    /// Override a field of the spec, e.g. `running.contact_speed=7.5m/s`,
    /// `sprinter.mass=80kg` (repeatable; checked like the spec and echoed in the report).
    #[arg(long = "set", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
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
    /// The problem (default: the first in the file).
    #[arg(long)]
    pub problem: Option<String>,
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
    /// Write the bitmap as PNG.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Write the bitmap as SVG.
    #[arg(long)]
    pub svg: Option<PathBuf>,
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

fn dom(e: DomainError) -> Failure {
    // A wrong slice, or a state file that is damaged, of another map, or inconsistent with
    // the others, is a wrong argument; only the reference failing to start the map is not.
    let status = match e {
        DomainError::Slice(_) | DomainError::State(_) | DomainError::Merge(_) => 2,
        DomainError::Reference(_) => 1,
        DomainError::Io(m) => return Failure::coded("io", m, 1),
    };
    Failure::coded("domain", e.to_string(), status)
}

fn clash(e: crate::plot::OutputClash) -> Failure {
    Failure::argument(e.to_string())
}

/// The outputs of a domain command as `(flag, path)`, the state file first.
/// `--png` and `--svg` files must carry their format's extension: bytes of one format under
/// the other's name would mislead every viewer.
/// `--sheets 1,3,unnamed`: the sheets the figure draws.
fn parse_sheets(o: &Outputs) -> Result<Option<Vec<Option<usize>>>, Failure> {
    let Some(list) = &o.sheets else {
        return Ok(None);
    };
    list.split(',')
        .map(|t| match t.trim() {
            "unnamed" => Ok(None),
            t => match t.parse::<usize>() {
                Ok(k) if (1..=64).contains(&k) => Ok(Some(k)),
                _ => Err(Failure::argument(format!(
                    "--sheets: `{t}` is not a sheet: expected a number from 1 to 64 or `unnamed`, e.g. `--sheets 1,3`"
                ))),
            },
        })
        .collect::<Result<Vec<_>, _>>()
        .map(Some)
}

fn check_extensions(o: &Outputs) -> Result<(), Failure> {
    parse_sheets(o)?;
    for (flag, p, ext) in [("--png", &o.png, "png"), ("--svg", &o.svg, "svg")] {
        if let Some(p) = p
            && !p.extension().is_some_and(|e| e.eq_ignore_ascii_case(ext))
        {
            return Err(Failure::argument(format!(
                "{flag} {}: the file must end in .{ext} (use --png for .png, --svg for .svg)",
                p.display()
            )));
        }
    }
    Ok(())
}

fn outputs<'a>(state: Option<(&'a str, &'a Path)>, o: &'a Outputs) -> Vec<(&'a str, &'a Path)> {
    let mut v: Vec<(&str, &Path)> = state.into_iter().collect();
    for (flag, p) in [("--png", &o.png), ("--svg", &o.svg), ("--csv", &o.csv)] {
        if let Some(p) = p {
            v.push((flag, p.as_path()));
        }
    }
    v
}

/// An output that could not be written: exit 1.
fn io(path: &Path, e: std::io::Error) -> Failure {
    Failure::coded("io", format!("{}: {e}", path.display()), 1)
}

/// An input that could not be read (missing, a directory, unreadable): a wrong argument,
/// exit 2, as docs/cli.md says of a missing file.
fn unreadable(path: &Path, e: std::io::Error) -> Failure {
    Failure::coded("io", format!("cannot read {}: {e}", path.display()), 2)
}

/// `x=-0.5:0.5,y=-0.5:0.5` → two axes over the apex components.
pub(super) fn parse_slice(text: &str) -> Result<[Axis; 2], Failure> {
    let parts: Vec<&str> = text
        .split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .collect();
    if parts.len() != 2 {
        return Err(Failure::argument(format!(
            "--slice: `{text}` must name two apex components, e.g. x=-0.5:0.5,y=-0.5:0.5"
        )));
    }
    let axis = |p: &str| -> Result<Axis, Failure> {
        let bad = || {
            Failure::argument(format!(
                "--slice: `{p}` is not `name=from:to` (names: x, xd, y, yd, z)"
            ))
        };
        let (name, range) = p.split_once('=').ok_or_else(bad)?;
        let name = name.trim();
        let index = Apex::<f64>::NAMES
            .iter()
            .position(|n| *n == name)
            .ok_or_else(bad)?;
        // The separator is the first `:` after the first character (a sign may lead).
        let cut = range
            .char_indices()
            .skip(1)
            .find(|&(_, c)| c == ':')
            .map(|(k, _)| k)
            .ok_or_else(bad)?;
        let dim = crate::deadbeat::law::APEX_DIMS[index];
        let num = |s: &str| {
            crate::check::units::si_value(s.trim(), dim)
                .map_err(|e| Failure::argument(format!("--slice: {name}: {e}")))
        };
        let (from, to) = (num(&range[..cut])?, num(&range[cut + 1..])?);
        super::limits::deltas("--slice", &[name, name], &[from, to])?;
        Ok(Axis {
            name: name.to_string(),
            index,
            from,
            to,
        })
    };
    Ok([axis(parts[0])?, axis(parts[1])?])
}

pub(super) fn parse_grid(text: &str) -> Result<(usize, usize), Failure> {
    let bad = || Failure::argument(format!("--grid: `{text}` is not `NXxNY`, e.g. 201x201"));
    let (a, b) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let n = |s: &str| s.trim().parse::<usize>().ok().filter(|&v| v >= 1);
    let (nx, ny) = (n(a).ok_or_else(bad)?, n(b).ok_or_else(bad)?);
    use super::limits::{MAX_GRID_AXIS, MAX_GRID_POINTS};
    if nx > MAX_GRID_AXIS || ny > MAX_GRID_AXIS || nx * ny > MAX_GRID_POINTS {
        return Err(Failure::argument(format!(
            "--grid {nx}x{ny}: at most {MAX_GRID_AXIS} points per axis and {MAX_GRID_POINTS} in all"
        )));
    }
    Ok((nx, ny))
}

pub(super) fn parse_shard(text: &str) -> Result<(usize, usize), Failure> {
    let bad = || Failure::argument(format!("--shard: `{text}` is not `i/n`, e.g. 2/4"));
    let (a, b) = text.split_once('/').ok_or_else(bad)?;
    Ok((
        a.trim().parse().map_err(|_| bad())?,
        b.trim().parse().map_err(|_| bad())?,
    ))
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
    crate::plot::check_outputs(&[spec_path], &outputs(checkpoint_out, &a.outputs))
        .map_err(clash)?;
    check_extensions(&a.outputs)?;
    if let Some(cp) = &a.checkpoint {
        crate::plot::check_outputs(&[cp], &outputs(None, &a.outputs)).map_err(clash)?;
    }
    let axes = parse_slice(&a.slice)?;
    let (nx, ny) = parse_grid(&a.grid)?;
    let grid = Grid::new(axes, nx, ny, a.stripes).map_err(dom)?;
    if a.resume && a.checkpoint.is_none() {
        return Err(Failure::argument("--resume needs --checkpoint FILE"));
    }
    let stripes = match &a.shard {
        Some(s) => {
            if a.checkpoint.is_none() {
                return Err(Failure::argument(
                    "--shard needs --checkpoint FILE: the shard's result, for `slipc domain merge`",
                ));
            }
            let (i, n) = parse_shard(s)?;
            domain::shard_stripes(a.stripes, i, n).map_err(dom)?
        }
        None => (0..a.stripes).collect(),
    };
    let l = load::load(spec_path, &a.set, color() && !a.outputs.json)?;
    // The map's identity is the checked text, overrides included: a checkpoint made with
    // other `--set` values is another map's.
    let text = l.source.as_bytes().to_vec();
    let p = load::problem(&l, a.problem.as_deref())?;
    let map = load::lower(&l, p)?;
    let mut cfg = ExploreConfig {
        tolerance: map.problem.solver.tolerance,
        ..ExploreConfig::default()
    };
    cfg.stop_after = a.stop_after;
    let control_names: Vec<String> = crate::model::Controls::<f64>::NAMES
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut key = text.clone();
    key.extend_from_slice(
        format!(
            "\0{}\0{}:{:x}:{:x}\0{}:{:x}:{:x}\0{nx}x{ny}\0{}",
            map.problem.name,
            grid.axes[0].name,
            grid.axes[0].from.to_bits(),
            grid.axes[0].to.to_bits(),
            grid.axes[1].name,
            grid.axes[1].from.to_bits(),
            grid.axes[1].to.to_bits(),
            grid.stripes
        )
        .as_bytes(),
    );
    let identity = Identity {
        fingerprint: domain::fnv(&key),
        problem: map.problem.name.clone(),
        control_names,
        steps: map.horizon,
    };
    let slice = SlipSlice::new(map, [grid.axes[0].index, grid.axes[1].index]).map_err(dom)?;

    let mut state = State::new(grid.clone(), stripes.clone());
    if a.resume
        && let Some(cp) = &a.checkpoint
        && cp.exists()
    {
        let bytes = std::fs::read(cp).map_err(|e| unreadable(cp, e))?;
        let (id, s) = domain::state_from_bytes(&bytes).map_err(dom)?;
        if id != identity || s.grid != grid || s.stripes != stripes {
            return Err(dom(DomainError::State(format!(
                "{} is the checkpoint of another map (spec, problem, slice, grid, stripes or shard differ)",
                cp.display()
            ))));
        }
        state = s;
    }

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
    let save = |s: &State| -> Result<(), DomainError> {
        match &checkpoint {
            Some(cp) => write_atomically(cp, &domain::state_to_bytes(&identity, s))
                .map_err(|e| DomainError::Io(format!("cannot write {}: {e}", cp.display()))),
            None => Ok(()),
        }
    };
    let mut observe = |s: &State| -> Result<(), DomainError> {
        bar.set_position(s.nodes.len() as u64);
        if last.elapsed() >= Duration::from_secs(2) {
            save(s)?;
            last = Instant::now();
        }
        Ok(())
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()
        .map_err(|e| Failure::argument(format!("--threads: {e}")))?;
    let outcome = pool.install(|| domain::explore(&slice, &mut state, &cfg, &mut observe));
    bar.finish_and_clear();
    save(&state).map_err(dom)?;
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
    let r = out::report(&identity, &state);
    let status = emit(&r, &identity, &a.outputs, &l.overrides, stdout)?;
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
    r: &Report,
    identity: &Identity,
    o: &Outputs,
    overrides: &[crate::syntax::overrides::Override],
    stdout: &mut dyn Write,
) -> Result<i32, Failure> {
    if let Some(p) = &o.csv {
        let bytes = out::csv_bytes(r, &identity.control_names, identity.steps).map_err(dom)?;
        write_atomically(p, &bytes).map_err(|e| io(p, e))?;
    }
    let sheets = parse_sheets(o)?;
    if let Some(p) = &o.png {
        out::write_png(r, sheets.as_deref(), p).map_err(dom)?;
    }
    if let Some(p) = &o.svg {
        out::write_svg(r, sheets.as_deref(), p).map_err(dom)?;
    }
    let text = if o.json {
        let set = (!overrides.is_empty()).then(|| serde_json::json!(overrides));
        out::json_text(&out::document(r, set)) + "\n"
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
        echo + &out::summary_text(r)
    };
    let _ = stdout.write_all(text.as_bytes());
    Ok(if r.summary.in_domain > 0 { 0 } else { 1 })
}

fn merge(m: &MergeArgs, stdout: &mut dyn Write, stderr: &mut dyn Write) -> Result<i32, Failure> {
    let inputs: Vec<&Path> = m.shards.iter().map(PathBuf::as_path).collect();
    crate::plot::check_outputs(&inputs, &outputs(Some(("--out", &m.out)), &m.outputs))
        .map_err(clash)?;
    check_extensions(&m.outputs)?;
    let mut parts = Vec::new();
    for f in &m.shards {
        let bytes = std::fs::read(f).map_err(|e| unreadable(f, e))?;
        parts.push(domain::state_from_bytes(&bytes).map_err(dom)?);
    }
    let (identity, state) = domain::merge(parts).map_err(dom)?;
    write_atomically(&m.out, &domain::state_to_bytes(&identity, &state))
        .map_err(|e| io(&m.out, e))?;
    let r = out::report(&identity, &state);
    let status = emit(&r, &identity, &m.outputs, &[], stdout)?;
    if status != 0 {
        let _ = writeln!(
            stderr,
            "error: no point of the slice is inside the law's domain (the seeds failed and the global search found no solution: see the report)"
        );
    }
    Ok(status)
}
