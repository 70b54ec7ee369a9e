//! `slipc synergies` (and Python's `Problem.synergies`): the synergy search of a problem's
//! `family { … }`: the request's domain slice, robustness study, shard and ranking checked;
//! the search's configuration and fingerprint; what a finished (or merged) search emits.
//!
//! Owns these choices and the failures of the command (a problem without a family, a shard
//! or measure that does not exist: usage, exit 2; no candidate whose law exists: exit 1). The
//! search itself is `search`'s; threads and progress are the front ends'.

use std::path::Path;

use serde_json::Value;

use super::files::{FileOut, cannot_write};
use super::limits::{self, MAX_RUNS, MAX_STUDY_STEPS};
use super::spec::{self, Loaded};
use crate::commands::files::Figures;
use crate::domain::{Axis, Grid};
use crate::lower::declared::DeclaredMap;
use crate::report::Failure;
use crate::search::{self, Base, DomainSettings, RankBy, Report, RobustSettings, SearchConfig};

/// Panels of the figure at most.
pub const FIGURE_PANELS: usize = 9;

/// The measure named `text`.
pub fn rank_by(flag: &str, text: &str) -> Result<RankBy, Failure> {
    RankBy::parse(text).ok_or_else(|| {
        let names: Vec<&str> = RankBy::ALL.iter().map(|(_, n)| *n).collect();
        Failure::argument(format!(
            "{flag} {text}: not a measure (one of {})",
            names.join(", ")
        ))
    })
}

/// Each law's domain map on a slice.
pub fn domain(axes: [Axis; 2], nx: usize, ny: usize) -> Result<DomainSettings, Failure> {
    limits::grid("--grid", nx, ny)?;
    let grid =
        Grid::new(axes, nx, ny, 1).map_err(|e| Failure::argument(format!("--slice: {e}")))?;
    Ok(DomainSettings { grid })
}

/// The robustness study of each law: `runs` first-step runs of `steps` steps under `noise`.
pub fn robust(
    runs: usize,
    steps: usize,
    seed: u64,
    noise: Vec<f64>,
) -> Result<RobustSettings, Failure> {
    limits::steps("--steps", steps)?;
    if runs == 0 || runs > MAX_RUNS {
        return Err(Failure::argument(format!(
            "--runs must be from 1 to {MAX_RUNS}, found {runs}"
        )));
    }
    if runs.saturating_mul(steps) > MAX_STUDY_STEPS {
        return Err(Failure::argument(format!(
            "--runs {runs} x --steps {steps} is beyond the limit of {MAX_STUDY_STEPS} simulated steps per law"
        )));
    }
    Ok(RobustSettings {
        runs,
        steps,
        seed,
        noise,
    })
}

/// A search ready to run: the problem lowered as written, its candidates and fingerprint.
pub struct Plan {
    pub base: Base,
    /// The candidates this run evaluates (all, or a shard's).
    pub candidates: Vec<usize>,
    pub config: SearchConfig,
    pub fingerprint: String,
    pub shard: Option<(usize, usize)>,
}

/// The search of problem `problem` of `l` under `config`, or of shard `i/n` of its
/// candidates.
pub fn plan(
    l: &Loaded,
    problem: Option<&str>,
    config: SearchConfig,
    shard: Option<(usize, usize)>,
) -> Result<Plan, Failure> {
    let p = spec::problem(l, problem)?;
    let Some(family) = &p.family else {
        return Err(Failure::argument(format!(
            "problem `{}` declares no `family {{ … }}` of candidate synergies (docs/language.md, \"Synergy families\")",
            p.name
        )));
    };
    let count = family.count;
    let base = Base::Slip(Box::new(spec::lower(l, p)?));
    planned(l, base, count, config, shard)
}

/// The search of the declared problem lowered as `map` (of `l`) under `config`: as [`plan`],
/// its slice along the model's section coordinates, its robustness noise in them.
pub fn plan_declared(
    l: &Loaded,
    map: DeclaredMap,
    config: SearchConfig,
    shard: Option<(usize, usize)>,
) -> Result<Plan, Failure> {
    let Some(family) = &map.problem.family else {
        return Err(Failure::argument(format!(
            "problem `{}` declares no `family {{ … }}` of candidate synergies (docs/language.md, \"Synergy families\")",
            map.problem.name
        )));
    };
    if let Some(r) = &config.robust
        && r.noise.len() != map.model().dim()
    {
        return Err(Failure::argument(format!(
            "--noise has {} standard deviations for the {} section coordinates of model `{}` ({})",
            r.noise.len(),
            map.model().dim(),
            map.problem.model,
            map.coordinate_names().join(", ")
        )));
    }
    let count = family.count;
    planned(l, Base::Declared(Box::new(map)), count, config, shard)
}

/// A robustness study asked by text (`--runs R --steps K --seed S --noise SIGMAS`), its noise
/// read in the names of the problem once it is known.
#[derive(Debug, Clone, Copy)]
pub struct RobustText<'a> {
    pub runs: usize,
    pub steps: usize,
    pub seed: u64,
    pub noise: &'a str,
}

/// The search of problem `problem` of `l` (a declared one or a built-in one,
/// `commands::declared::pick`), its slice text (`x=-4:4,y=-4:4`, with its grid) and its
/// robustness noise read in that problem's names: what the CLI asks for.
pub fn plan_named(
    l: &Loaded,
    problem: Option<&str>,
    slice: Option<(&str, (usize, usize))>,
    robust: Option<RobustText<'_>>,
    shard: Option<(usize, usize)>,
) -> Result<Plan, Failure> {
    if let Some(p) = super::declared::pick(l, problem) {
        let map = super::declared::lower(l, p)?;
        let robust = match robust {
            Some(r) => Some(self::robust(
                r.runs,
                r.steps,
                r.seed,
                super::simulate::declared_noise_text(&map, "--noise", r.noise)?,
            )?),
            None => None,
        };
        let domain = match slice {
            Some((text, (nx, ny))) => Some(domain(
                super::domain::parse_declared_slice(&map, text)?,
                nx,
                ny,
            )?),
            None => None,
        };
        return plan_declared(l, map, SearchConfig { domain, robust }, shard);
    }
    let domain = match slice {
        Some((text, (nx, ny))) => Some(domain(super::domain::parse_slice(text)?, nx, ny)?),
        None => None,
    };
    let robust = match robust {
        Some(r) => Some(self::robust(
            r.runs,
            r.steps,
            r.seed,
            super::values::noise_text("--noise", r.noise)?.0.to_vec(),
        )?),
        None => None,
    };
    plan(l, problem, SearchConfig { domain, robust }, shard)
}

fn planned(
    l: &Loaded,
    base: Base,
    count: usize,
    config: SearchConfig,
    shard: Option<(usize, usize)>,
) -> Result<Plan, Failure> {
    let candidates = search::shard_candidates(count, shard)
        .map_err(|e| Failure::argument(format!("--shard: {e}")))?;
    let fingerprint = search::fingerprint(&l.source, base.name(), &config);
    Ok(Plan {
        base,
        candidates,
        config,
        fingerprint,
        shard,
    })
}

/// The candidates evaluated: a search failure is the request's (exit 2).
pub fn report(
    plan: &Plan,
    found: Result<Vec<search::Candidate>, search::SearchError>,
    by: RankBy,
) -> Result<Report, Failure> {
    let cands = found.map_err(|e| Failure::argument(e.to_string()))?;
    Ok(search::report(
        &plan.base,
        plan.fingerprint.clone(),
        plan.shard.map(|(i, n)| [i, n]),
        cands,
        by,
    ))
}

/// How a result is shown.
#[derive(Debug, Clone, Default)]
pub struct View<'a> {
    /// Only the best N candidates (table, CSV, JSON; the figure at most [`FIGURE_PANELS`]).
    pub top: Option<usize>,
    pub csv: Option<&'a Path>,
    pub figures: Figures<'a>,
}

/// What a finished search emits.
pub struct Emitted {
    /// The `--json` document (overrides right after `schema`).
    pub document: Value,
    pub files: Vec<FileOut>,
    /// 0 when some candidate's law exists, else 1 (as `check`).
    pub status: i32,
}

/// The document and files of a finished (or merged) search.
pub fn emit(
    r: &Report,
    view: &View<'_>,
    overrides: &[crate::syntax::overrides::Override],
) -> Result<Emitted, Failure> {
    let mut files = Vec::new();
    if let Some(p) = view.csv {
        let bytes = search::output::csv_bytes(r, view.top).map_err(|e| cannot_write(p, &e))?;
        files.push(FileOut::new("--csv", p, bytes, ""));
    }
    let panels = view.top.unwrap_or(FIGURE_PANELS).min(FIGURE_PANELS);
    files.extend(
        view.figures
            .render(&search::output::Multiples::new(r, panels))?,
    );
    let mut document = search::output::document(r, view.top);
    if !overrides.is_empty()
        && let Some(obj) = document.as_object_mut()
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
    Ok(Emitted {
        document,
        files,
        status: if r.conditions_hold > 0 { 0 } else { 1 },
    })
}

/// A shard's result file.
pub fn shard_file(r: &Report, path: &Path) -> FileOut {
    FileOut::new(
        "--out",
        path,
        search::output::shard_bytes(r),
        format!("{} candidates", r.candidates.len()),
    )
}

/// The merged result of shards' files (each read, checked and parsed).
pub fn merge(shards: &[&Path], by: RankBy) -> Result<Report, Failure> {
    let mut parts = Vec::new();
    for f in shards {
        parts.push((f.display().to_string(), super::files::read(f)?));
    }
    let parts: Vec<(&str, &[u8])> = parts
        .iter()
        .map(|(n, b)| (n.as_str(), b.as_slice()))
        .collect();
    merge_bytes(None, &parts, by)
}

/// The merged result of shards' files given as bytes, each named for messages (what
/// [`merge`] does with files, for front ends that receive the shards from elsewhere: Python's
/// executors). With `expected`, the fingerprint of the search asked for, a shard of any other
/// search (spec, problem, slice, grid or robustness settings) is refused naming both
/// fingerprints, never merged.
pub fn merge_bytes(
    expected: Option<&str>,
    shards: &[(&str, &[u8])],
    by: RankBy,
) -> Result<Report, Failure> {
    let mut parts = Vec::new();
    for &(name, bytes) in shards {
        let r: Report = search::output::shard_from_bytes(bytes)
            .map_err(|e| Failure::argument(format!("{name}: {e}")))?;
        if let Some(want) = expected
            && r.fingerprint != want
        {
            return Err(Failure::argument(format!(
                "{name} is a shard of another search (fingerprint {}; this search's is {want}): another spec, problem, slice, grid or robustness settings",
                r.fingerprint
            )));
        }
        parts.push(r);
    }
    search::merge(parts, by).map_err(|e| Failure::argument(e.to_string()))
}
