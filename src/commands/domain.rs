//! `slipc domain` (and Python's `Problem.domain`): the domain of a deadbeat control law on a
//! 2-D slice (§3.4, Figs. 7, 9). The request's slice, grid, shard and sheets read and checked
//! against the limits; the map's identity (the fingerprint its state files are keyed by);
//! the explorer's configuration; and what a finished map emits: its document, CSV and
//! figures, and its exit status.
//!
//! Owns these choices so that the CLI and Python make the same map with the same fingerprint
//! and the same bytes, and the one mapping of domain errors to failures ([`failure`]). The
//! exploration is `domain::explore`'s; threads, progress, checkpoints and Ctrl-C are the front
//! ends' (they run the exploration where they can watch it).

use std::path::Path;

use serde_json::Value;

use super::files::{Figures, FileOut};
use super::limits;
use super::spec::Loaded;
use super::values::Quantity;
use crate::domain::declared::DeclaredSlice;
use crate::domain::output::{self as out, Report};
use crate::domain::slices::AnySlice;
use crate::domain::{Axis, DomainError, ExploreConfig, Grid, Identity, SlipSlice, State};
use crate::lower::TargetMap;
use crate::lower::declared::DeclaredMap;
use crate::model::{Apex, Controls};

use crate::report::Failure;

/// Every domain error as a failure: a wrong slice, or a state file that is damaged, of another
/// map, or inconsistent with the others, is a wrong argument (exit 2); the reference failing
/// to start the map is exit 1; a file that cannot be written is `io`, exit 1.
pub fn failure(e: DomainError) -> Failure {
    let status = match e {
        DomainError::Slice(_) | DomainError::State(_) | DomainError::Merge(_) => 2,
        DomainError::Reference(_) => 1,
        DomainError::Io(m) => return Failure::coded("io", m, 1),
    };
    Failure::coded("domain", e.to_string(), status)
}

/// The slice parameter index of axis `name`: an apex component (`x, xd, y, yd, z`: 0 to 4)
/// or the ground height of step `j` (`ground[j]`: `5 + j`, docs/terrain.md).
fn axis_index(flag: &str, name: &str) -> Result<usize, Failure> {
    if let Some(j) = super::values::ground_step(name) {
        return j
            .map(|j| 5 + j)
            .map_err(|m| Failure::argument(format!("{flag}: {m}")));
    }
    Apex::<f64>::NAMES
        .iter()
        .position(|n| *n == name)
        .ok_or_else(|| {
            Failure::argument(format!(
                "{flag}: `{name}` is not an apex component (x, xd, y, yd, z) or a ground height (ground[j])"
            ))
        })
}

/// One slice axis: apex component or ground height `name` over the deltas `from..to` (a
/// ground height's from the reference's flat ground at 0), within the limits.
pub fn axis(flag: &str, name: &str, from: f64, to: f64) -> Result<Axis, Failure> {
    let index = axis_index(flag, name)?;
    limits::deltas(flag, &[name, name], &[from, to])?;
    Ok(Axis {
        name: name.to_string(),
        index,
        from,
        to,
    })
}

/// `x=-0.5:0.5,y=-0.5:0.5` (bounds with units as in `--perturb`) → two axes.
pub fn parse_slice(text: &str) -> Result<[Axis; 2], Failure> {
    let words = (
        "apex components",
        "x, xd, y, yd, z, ground[j]",
        "x=-0.5:0.5,y=-0.5:0.5",
    );
    parse_slice_with(text, words, &|name, from, to| {
        Some(axis_index("--slice", name).and_then(|index| {
            // A ground height (index 5 and on) is a length.
            let dim = crate::deadbeat::law::APEX_DIMS
                .get(index)
                .copied()
                .unwrap_or(crate::check::units::Dim::LENGTH);
            let num = |s: &str| {
                crate::check::units::si_value(s.trim(), dim)
                    .map_err(|e| Failure::argument(format!("--slice: {name}: {e}")))
            };
            axis("--slice", name, num(from)?, num(to)?)
        }))
    })
}

/// `v=-0.5:0.5,z=-1cm:1cm` on a declared model: two axes along its section coordinates, the
/// bounds in each coordinate's unit.
pub fn parse_declared_slice(map: &DeclaredMap, text: &str) -> Result<[Axis; 2], Failure> {
    let coords = map.coordinate_names();
    let mut names = coords.join(", ");
    if map.model().reads_ground {
        names += ", ground[j]";
    }
    let what = format!("section coordinates of model `{}`", map.model().name);
    let example = format!(
        "{}=-0.1:0.1,{}=-0.1:0.1",
        coords.first().copied().unwrap_or("a"),
        coords.get(1).copied().unwrap_or("b")
    );
    parse_slice_with(text, (&what, &names, &example), &|name, from, to| {
        let known =
            map.coordinate_names().contains(&name) || super::values::ground_step(name).is_some();
        if !known {
            return None;
        }
        Some(super::declared::axis(
            map,
            "--slice",
            name,
            &Quantity::Text(from.trim().to_string()),
            &Quantity::Text(to.trim().to_string()),
        ))
    })
}

/// What makes an axis of a name and its bounds' text: `None` where the name is not the
/// slice's.
type AxisOf<'a> = dyn Fn(&str, &str, &str) -> Option<Result<Axis, Failure>> + 'a;

/// Two `name=from:to` parts, each made an axis by `axis(name, from, to)` (`None`: not a
/// name of the slice's); messages say `what` the names are, list them (`names`) and give an
/// `example`.
fn parse_slice_with(
    text: &str,
    (what, names, example): (&str, &str, &str),
    axis: &AxisOf<'_>,
) -> Result<[Axis; 2], Failure> {
    let parts: Vec<&str> = text
        .split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .collect();
    if parts.len() != 2 {
        return Err(Failure::argument(format!(
            "--slice: `{text}` must name two {what}, e.g. {example}"
        )));
    }
    let one = |p: &str| -> Result<Axis, Failure> {
        let bad = || {
            Failure::argument(format!(
                "--slice: `{p}` is not `name=from:to` (names: {names})"
            ))
        };
        let (name, range) = p.split_once('=').ok_or_else(bad)?;
        let name = name.trim();
        // The separator is the first `:` after the first character (a sign may lead).
        let cut = range
            .char_indices()
            .skip(1)
            .find(|&(_, c)| c == ':')
            .map(|(k, _)| k)
            .ok_or_else(bad)?;
        axis(name, &range[..cut], &range[cut + 1..]).ok_or_else(bad)?
    };
    Ok([one(parts[0])?, one(parts[1])?])
}

/// `201x201` → points per axis, within the limits.
pub fn parse_grid(text: &str) -> Result<(usize, usize), Failure> {
    let bad = || Failure::argument(format!("--grid: `{text}` is not `NXxNY`, e.g. 201x201"));
    let (a, b) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let n = |s: &str| s.trim().parse::<usize>().ok().filter(|&v| v >= 1);
    let (nx, ny) = (n(a).ok_or_else(bad)?, n(b).ok_or_else(bad)?);
    limits::grid("--grid", nx, ny)?;
    Ok((nx, ny))
}

/// `i/n` → the shard.
pub fn parse_shard(text: &str) -> Result<(usize, usize), Failure> {
    let bad = || Failure::argument(format!("--shard: `{text}` is not `i/n`, e.g. 2/4"));
    let (a, b) = text.split_once('/').ok_or_else(bad)?;
    Ok((
        a.trim().parse().map_err(|_| bad())?,
        b.trim().parse().map_err(|_| bad())?,
    ))
}

/// `1,3,unnamed` → the sheets a figure draws (`None` in the list: solutions on no named
/// sheet).
pub fn parse_sheets(text: &str) -> Result<Vec<Option<usize>>, Failure> {
    text.split(',')
        .map(|t| match t.trim() {
            "unnamed" => Ok(None),
            t => match t.parse::<usize>() {
                Ok(k) if (1..=64).contains(&k) => Ok(Some(k)),
                _ => Err(Failure::argument(format!(
                    "--sheets: `{t}` is not a sheet: expected a number from 1 to 64 or `unnamed`, e.g. `--sheets 1,3`"
                ))),
            },
        })
        .collect()
}

/// A map's definition: its grid (slice, points, stripes) on a problem.
#[derive(Debug, Clone)]
pub struct Request {
    pub axes: [Axis; 2],
    pub grid: (usize, usize),
    pub stripes: usize,
}

/// A map ready to explore: its grid, identity, configuration and slice.
pub struct Plan {
    pub grid: Grid,
    pub identity: Identity,
    pub config: ExploreConfig,
    pub slice: AnySlice,
}

/// The map `request` defines on `map` (a problem of `l`). Its identity is the checked text,
/// overrides included (a checkpoint made with other `--set` values is another map's), the
/// problem, the slice, the grid and the stripes.
pub fn plan(l: &Loaded, map: TargetMap, request: &Request) -> Result<Plan, Failure> {
    let (nx, ny) = request.grid;
    limits::grid("--grid", nx, ny)?;
    let grid = Grid::new(request.axes.clone(), nx, ny, request.stripes).map_err(failure)?;
    let identity = Identity {
        fingerprint: fingerprint(l, &map.problem.name, &grid),
        problem: map.problem.name.clone(),
        control_names: Controls::<f64>::NAMES
            .iter()
            .map(|s| s.to_string())
            .collect(),
        steps: map.horizon,
        axis_units: Vec::new(),
        control_units: Vec::new(),
    };
    let config = ExploreConfig {
        tolerance: map.problem.solver.tolerance,
        ..ExploreConfig::default()
    };
    let slice = SlipSlice::new(map, [grid.axes[0].index, grid.axes[1].index]).map_err(failure)?;
    Ok(Plan {
        grid,
        identity,
        config,
        slice: AnySlice::Slip(Box::new(slice)),
    })
}

/// The map `request` defines on a declared problem (`map`, of `l`): as [`plan`], along the
/// model's section coordinates, its controls recorded by their declared names.
pub fn plan_declared(l: &Loaded, map: DeclaredMap, request: &Request) -> Result<Plan, Failure> {
    let (nx, ny) = request.grid;
    limits::grid("--grid", nx, ny)?;
    let grid = Grid::new(request.axes.clone(), nx, ny, request.stripes).map_err(failure)?;
    let identity = Identity {
        fingerprint: fingerprint(l, &map.problem.name, &grid),
        problem: map.problem.name.clone(),
        control_names: map
            .model()
            .control_names()
            .iter()
            .map(|s| s.to_string())
            .collect(),
        steps: map.horizon,
        axis_units: grid
            .axes
            .iter()
            .map(|a| {
                // A ground axis (after the coordinates) is a height.
                map.model()
                    .coords
                    .get(a.index)
                    .map_or_else(|| "m".to_string(), |&c| map.model().vars[c].unit.clone())
            })
            .collect(),
        control_units: map.model().control_units(),
    };
    let config = ExploreConfig {
        tolerance: map.problem.solver.tolerance,
        ..ExploreConfig::default()
    };
    let slice =
        DeclaredSlice::new(map, [grid.axes[0].index, grid.axes[1].index]).map_err(failure)?;
    Ok(Plan {
        grid,
        identity,
        config,
        slice: AnySlice::Declared(Box::new(slice)),
    })
}

/// The map `request` makes of the problem `name` picks in `l` (a declared one or a built-in
/// one, `commands::declared::pick`), its slice text read in that problem's names: what the
/// CLI asks for.
pub fn plan_named(
    l: &Loaded,
    name: Option<&str>,
    slice: &str,
    grid: (usize, usize),
    stripes: usize,
) -> Result<Plan, Failure> {
    if let Some(p) = super::declared::pick(l, name) {
        let map = super::declared::lower(l, p)?;
        let axes = parse_declared_slice(&map, slice)?;
        return plan_declared(
            l,
            map,
            &Request {
                axes,
                grid,
                stripes,
            },
        );
    }
    let axes = parse_slice(slice)?;
    let p = super::spec::problem(l, name)?;
    let map = super::spec::lower(l, p)?;
    plan(
        l,
        map,
        &Request {
            axes,
            grid,
            stripes,
        },
    )
}

/// The fingerprint of the map of `problem` on `grid`: FNV-1a of the checked text (overrides
/// included), the problem, the slice, the grid and the stripes.
fn fingerprint(l: &Loaded, problem: &str, grid: &Grid) -> String {
    let mut key = l.source.as_bytes().to_vec();
    key.extend_from_slice(
        format!(
            "\0{}\0{}:{:x}:{:x}\0{}:{:x}:{:x}\0{}x{}\0{}",
            problem,
            grid.axes[0].name,
            grid.axes[0].from.to_bits(),
            grid.axes[0].to.to_bits(),
            grid.axes[1].name,
            grid.axes[1].from.to_bits(),
            grid.axes[1].to.to_bits(),
            grid.nx,
            grid.ny,
            grid.stripes
        )
        .as_bytes(),
    );
    crate::domain::fnv(&key)
}

/// The stripes a run computes: those of shard `i/n` (stripes i, i+n, …), else all.
pub fn stripes(total: usize, shard: Option<(usize, usize)>) -> Result<Vec<usize>, Failure> {
    match shard {
        Some((i, n)) => crate::domain::shard_stripes(total, i, n).map_err(failure),
        None => Ok((0..total).collect()),
    }
}

/// The state a run starts from: the checkpoint `resume` names when it exists and is this
/// map's (the same identity, grid and stripes; another map's is refused, exit 2), else empty.
pub fn start_state(
    plan: &Plan,
    stripes: Vec<usize>,
    resume: Option<&Path>,
) -> Result<State, Failure> {
    if let Some(cp) = resume
        && cp.exists()
    {
        let bytes = super::files::read(cp)?;
        let (id, s) = crate::domain::state_from_bytes(&bytes).map_err(failure)?;
        if id != plan.identity || s.grid != plan.grid || s.stripes != stripes {
            return Err(failure(DomainError::State(format!(
                "{} is the checkpoint of another map (spec, problem, slice, grid, stripes or shard differ)",
                cp.display()
            ))));
        }
        return Ok(s);
    }
    Ok(State::new(plan.grid.clone(), stripes))
}

/// Write a map's state file (checkpoint, shard result or merged state) atomically.
pub fn save(path: &Path, identity: &Identity, state: &State) -> Result<(), Failure> {
    super::files::write_one(path, &crate::domain::state_to_bytes(identity, state))
}

/// The shards' state files read, checked and merged into the result of one run.
pub fn merge(shards: &[&Path]) -> Result<(Identity, State), Failure> {
    let mut parts = Vec::new();
    for f in shards {
        parts.push((f.display().to_string(), super::files::read(f)?));
    }
    let parts: Vec<(&str, &[u8])> = parts
        .iter()
        .map(|(n, b)| (n.as_str(), b.as_slice()))
        .collect();
    merge_bytes(None, &parts)
}

/// The shards' state files as bytes, each named for messages, checked and merged into the
/// result of one run (what [`merge`] does with files, for front ends that receive the shards
/// from elsewhere: Python's executors). With `expected`, every shard must be of that map (its
/// identity and grid), else it is refused naming both fingerprints: a shard of another spec,
/// problem, slice, grid or stripes is never merged.
pub fn merge_bytes(
    expected: Option<(&Identity, &Grid)>,
    shards: &[(&str, &[u8])],
) -> Result<(Identity, State), Failure> {
    let mut parts = Vec::new();
    for &(name, bytes) in shards {
        let (id, s) =
            crate::domain::state_from_bytes(bytes).map_err(|e| failure(prefixed(name, e)))?;
        if let Some((want, grid)) = expected
            && (id != *want || s.grid != *grid)
        {
            return Err(failure(DomainError::Merge(format!(
                "{name} is a shard of another map (fingerprint {}; this map's is {}): another spec, problem, slice, grid or stripes",
                id.fingerprint, want.fingerprint
            ))));
        }
        parts.push((id, s));
    }
    crate::domain::merge(parts).map_err(failure)
}

/// A state error told with the name of the shard it is about.
fn prefixed(name: &str, e: DomainError) -> DomainError {
    match e {
        DomainError::State(m) => DomainError::State(format!("{name}: {m}")),
        DomainError::Merge(m) => DomainError::Merge(format!("{name}: {m}")),
        other => other,
    }
}

/// Refuse, before the map is explored, figure options its figure cannot honour (a range on
/// an axis the slice does not have, equal scale across units).
pub fn check_figures(plan: &Plan, outputs: &Outputs<'_>) -> Result<(), Failure> {
    outputs
        .figures
        .check(&out::planned_accepts(&plan.identity, &plan.grid))
}

/// The files a finished map writes besides its state.
#[derive(Debug, Clone, Default)]
pub struct Outputs<'a> {
    pub csv: Option<&'a Path>,
    pub figures: Figures<'a>,
    /// The sheets the figures draw (`None`: every one).
    pub sheets: Option<Vec<Option<usize>>>,
}

/// What a finished map emits.
pub struct Emitted {
    pub report: Report,
    /// The `--json` document (overrides echoed).
    pub document: Value,
    pub files: Vec<FileOut>,
    /// 0 when some point is inside the domain, else 1.
    pub status: i32,
}

/// The report, document and files of a finished (or merged) map.
pub fn emit(
    identity: &Identity,
    state: &State,
    outputs: &Outputs<'_>,
    overrides: &[crate::syntax::overrides::Override],
) -> Result<Emitted, Failure> {
    let report = out::report(identity, state);
    let mut files = Vec::new();
    if let Some(p) = outputs.csv {
        let bytes = out::csv_bytes(
            &report,
            &identity.control_names,
            &identity.control_units,
            identity.steps,
        )
        .map_err(failure)?;
        files.push(FileOut::new(
            "--csv",
            p,
            bytes,
            format!("{} points", report.points.len()),
        ));
    }
    let figure = out::Figure {
        report: &report,
        sheets: outputs.sheets.as_deref(),
    };
    files.extend(outputs.figures.render(&figure)?);
    let set = (!overrides.is_empty()).then(|| serde_json::json!(overrides));
    let document = serde_json::to_value(out::document(&report, set)).unwrap_or(Value::Null);
    let status = if report.summary.in_domain > 0 { 0 } else { 1 };
    Ok(Emitted {
        report,
        document,
        files,
        status,
    })
}
