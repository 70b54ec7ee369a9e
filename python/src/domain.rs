//! `problem.domain(...)`: the domain map of §3.4 (Figs. 7, 9) from Python, with the GIL
//! released, Ctrl-C honoured between levels of the exploration, and progress reported only to
//! a callback that asks for it.
//!
//! Owns the threads of a call: the exploration runs on a scoped worker thread (in a pool of
//! `threads` if given) while the calling thread, the one Python delivers signals to, waits
//! with the GIL released and wakes every 50 ms to check for Ctrl-C and to report progress. The
//! map itself, its fingerprint and its JSON report are those of `slipc domain` (same key,
//! same bytes); the arrays for `imshow` are read off that report.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

use numpy::IntoPyArray;
use numpy::ndarray::{Array2, Array4};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use slipc::commands::domain::{self as cmd, failure as dom};
use slipc::commands::values::{Quantity, component_value};
use slipc::domain::{self, Axis, Boundary, DomainError, Halt, Identity, State};

use crate::error::Raised;
use crate::spec::{PyDeclaredProblem, PyProblem};
use slipc::lower::declared::DeclaredMap;

/// One bound of a slice axis: a number (SI) or text with a unit.
fn bound(name: &str, v: &Bound<'_, PyAny>) -> Result<Quantity, Raised> {
    if let Ok(t) = v.extract::<String>() {
        Ok(Quantity::Text(t))
    } else if let Ok(x) = v.extract::<f64>() {
        Ok(Quantity::Number(x))
    } else {
        Err(Raised::usage(format!(
            "slice: `{name}` must map to a (from, to) pair of numbers or quantities such as \"-5cm\""
        )))
    }
}

/// The slice's two axes from `{"x": (lo, hi), "y": (lo, hi)}` (deltas, in order; numbers in
/// SI or text with units), within the commands layer's limits.
pub(crate) fn axes(slice: &Bound<'_, PyDict>) -> PyResult<[Axis; 2]> {
    let mut found = Vec::new();
    for (k, v) in slice.iter() {
        let name: String = k.extract()?;
        let pair: (Bound<'_, PyAny>, Bound<'_, PyAny>) = v.extract().map_err(|_| {
            Raised::usage(format!(
                "slice: `{name}` must map to a (from, to) pair of numbers"
            ))
        })?;
        let (_, from) =
            component_value("slice", &name, &bound(&name, &pair.0)?).map_err(Raised::from)?;
        let (_, to) =
            component_value("slice", &name, &bound(&name, &pair.1)?).map_err(Raised::from)?;
        found.push(cmd::axis("slice", &name, from, to).map_err(Raised::from)?);
    }
    <[Axis; 2]>::try_from(found).map_err(|f| {
        Raised::usage(format!(
            "slice: name two apex components, e.g. {{\"x\": (-0.5, 0.5), \"y\": (-0.5, 0.5)}} (got {})",
            f.len()
        ))
        .into()
    })
}

/// The slice's two axes along a declared model's section coordinates, from `{"v": (lo, hi),
/// …}` (deltas in the coordinates' units, numbers in SI or text with units).
pub(crate) fn declared_axes(map: &DeclaredMap, slice: &Bound<'_, PyDict>) -> PyResult<[Axis; 2]> {
    let mut found = Vec::new();
    for (k, v) in slice.iter() {
        let name: String = k.extract()?;
        let pair: (Bound<'_, PyAny>, Bound<'_, PyAny>) = v.extract().map_err(|_| {
            Raised::usage(format!(
                "slice: `{name}` must map to a (from, to) pair of numbers"
            ))
        })?;
        let (from, to) = (bound(&name, &pair.0)?, bound(&name, &pair.1)?);
        found.push(
            slipc::commands::declared::axis(map, "slice", &name, &from, &to)
                .map_err(Raised::from)?,
        );
    }
    <[Axis; 2]>::try_from(found).map_err(|f| {
        Raised::usage(format!(
            "slice: name two section coordinates of model `{}` ({}) (got {})",
            map.model().name,
            map.coordinate_names().join(", "),
            f.len()
        ))
        .into()
    })
}

/// The problem a map is made on: a built-in one or one on a declared model.
#[derive(Clone, Copy)]
pub enum Source<'a> {
    Slip(&'a PyProblem),
    Declared(&'a PyDeclaredProblem),
}

impl Source<'_> {
    fn loaded(&self) -> &slipc::commands::spec::Loaded {
        match self {
            Source::Slip(p) => &p.loaded,
            Source::Declared(p) => &p.loaded,
        }
    }

    /// The commands layer's plan of the map `slice`, `grid`, `stripes` define.
    fn plan(
        &self,
        slice: &Bound<'_, PyDict>,
        grid: (usize, usize),
        stripes: usize,
    ) -> PyResult<cmd::Plan> {
        let plan = match self {
            Source::Slip(p) => {
                let request = cmd::Request {
                    axes: axes(slice)?,
                    grid,
                    stripes,
                };
                cmd::plan(&p.loaded, p.map.as_ref().clone(), &request)
            }
            Source::Declared(p) => {
                let request = cmd::Request {
                    axes: declared_axes(&p.map, slice)?,
                    grid,
                    stripes,
                };
                cmd::plan_declared(&p.loaded, p.map.as_ref().clone(), &request)
            }
        };
        Ok(plan.map_err(Raised::from)?)
    }
}

/// The files a map writes besides its state, from a call's `figure`, `csv` and `sheets`.
pub fn outputs<'a>(
    figure: &'a [std::path::PathBuf],
    style: &slipc::plot::Style,
    csv: Option<&'a std::path::Path>,
    sheets: Option<&str>,
) -> PyResult<cmd::Outputs<'a>> {
    Ok(cmd::Outputs {
        csv,
        figures: crate::spec::figures(figure, style)?,
        sheets: sheets
            .map(cmd::parse_sheets)
            .transpose()
            .map_err(Raised::from)?,
    })
}

/// The state files of a call: a shard `(i, n)` of the stripes, the checkpoint written as the
/// map goes (with a shard: its result), and whether to resume from it.
#[derive(Debug, Clone, Default)]
pub struct Persist {
    pub shard: Option<(usize, usize)>,
    pub checkpoint: Option<std::path::PathBuf>,
    pub resume: bool,
}

/// Why the worker stopped: the caller asked it to (Ctrl-C) — told apart from real errors.
const CANCELLED: &str = "cancelled from Python";

/// The domain map: `(json, arrays)` with the JSON document of `slipc domain --json` and
/// the arrays `(ny, nx)` (rows along the second axis, for `imshow(origin="lower")`).
#[allow(clippy::too_many_arguments)]
pub fn run<'py>(
    problem: Source<'_>,
    py: Python<'py>,
    slice: &Bound<'py, PyDict>,
    grid: (usize, usize),
    stripes: usize,
    threads: Option<usize>,
    progress: Option<Bound<'py, PyAny>>,
    outputs: &cmd::Outputs<'_>,
    persist: &Persist,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    if persist.shard.is_some() && persist.checkpoint.is_none() {
        return Err(Raised::usage(
            "shard needs checkpoint: the file of the shard's result, for `slipc.domain_merge`",
        )
        .into());
    }
    let (identity, state) = explore(
        problem, py, slice, grid, stripes, threads, progress, persist,
    )?;
    let e =
        cmd::emit(&identity, &state, outputs, &problem.loaded().overrides).map_err(Raised::from)?;
    crate::spec::write(problem.loaded(), &e.files)?;
    Ok((e.document.to_string(), arrays(py, &e.report, &identity)?))
}

/// One shard `(i, n)` of the map's stripes explored, its finished state returned as the bytes
/// of its state file (checksummed, as `slipc domain --shard i/n --checkpoint F` writes them),
/// with no file written: what an executor's worker sends back for [`merge_bytes`].
#[allow(clippy::too_many_arguments)]
pub fn shard_bytes(
    problem: Source<'_>,
    py: Python<'_>,
    slice: &Bound<'_, PyDict>,
    grid: (usize, usize),
    stripes: usize,
    shard: (usize, usize),
    threads: Option<usize>,
) -> PyResult<Vec<u8>> {
    let persist = Persist {
        shard: Some(shard),
        ..Persist::default()
    };
    let (identity, state) = explore(problem, py, slice, grid, stripes, threads, None, &persist)?;
    Ok(slipc::domain::state_to_bytes(&identity, &state))
}

/// The shards' state bytes (each named for messages) checked against the map this request
/// defines on `problem` (a shard of another spec, problem, slice, grid or stripes is refused,
/// naming both fingerprints), merged as `slipc domain merge` merges files, and emitted as
/// [`run`] emits one run (overrides echoed): `(json, arrays)`, byte for byte the single run's.
#[allow(clippy::too_many_arguments)]
pub fn merge_bytes<'py>(
    problem: Source<'_>,
    py: Python<'py>,
    slice: &Bound<'py, PyDict>,
    grid: (usize, usize),
    stripes: usize,
    shards: Vec<(String, pyo3::pybacked::PyBackedBytes)>,
    outputs: &cmd::Outputs<'_>,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let plan = problem.plan(slice, grid, stripes)?;
    let (want, want_grid) = (plan.identity, plan.grid);
    let parts: Vec<(&str, &[u8])> = shards.iter().map(|(n, b)| (n.as_str(), &b[..])).collect();
    let (identity, state) = py
        .detach(|| cmd::merge_bytes(Some((&want, &want_grid)), &parts))
        .map_err(Raised::from)?;
    let e =
        cmd::emit(&identity, &state, outputs, &problem.loaded().overrides).map_err(Raised::from)?;
    crate::spec::write(problem.loaded(), &e.files)?;
    Ok((e.document.to_string(), arrays(py, &e.report, &identity)?))
}

/// The exploration of a request (all stripes, or a shard's), on a worker thread while this
/// one watches for Ctrl-C and reports progress; the checkpoint written as it goes and at the
/// end, interrupted or not. The finished state and the map's identity.
#[allow(clippy::too_many_arguments)]
fn explore<'py>(
    problem: Source<'_>,
    py: Python<'py>,
    slice: &Bound<'py, PyDict>,
    grid: (usize, usize),
    stripes: usize,
    threads: Option<usize>,
    progress: Option<Bound<'py, PyAny>>,
    persist: &Persist,
) -> PyResult<(Identity, State)> {
    if persist.resume && persist.checkpoint.is_none() {
        return Err(Raised::usage("resume needs checkpoint: the file to resume from").into());
    }
    let (nx, ny) = grid;
    let plan = problem.plan(slice, grid, stripes)?;
    let (grid, identity, cfg, slice) = (plan.grid, plan.identity, plan.config, plan.slice);
    slipc::domain::check_threads(threads).map_err(|m| Raised::usage(format!("threads: {m}")))?;
    let pool = match threads {
        Some(n) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| Raised::usage(format!("threads: {e}")))?,
        ),
        None => None,
    };
    let stripes = cmd::stripes(grid.stripes, persist.shard).map_err(Raised::from)?;
    let resume = persist.checkpoint.as_deref().filter(|_| persist.resume);
    let plan_view = cmd::Plan {
        grid,
        identity,
        config: cfg,
        slice,
    };
    let mut state = cmd::start_state(&plan_view, stripes, resume).map_err(Raised::from)?;
    let cmd::Plan {
        identity,
        config: cfg,
        slice,
        ..
    } = plan_view;
    let checkpoint = persist.checkpoint.clone();
    let mut last = std::time::Instant::now();
    let (cancel, solved) = (AtomicBool::new(false), AtomicUsize::new(0));
    let total = nx * ny;
    let mut interrupted: Option<PyErr> = None;
    let outcome = std::thread::scope(|s| {
        let worker = s.spawn(|| {
            let mut observe = |st: &State| -> Result<(), DomainError> {
                solved.store(st.nodes.len(), Ordering::Relaxed);
                // The checkpoint is rewritten every 2 s, as the CLI does.
                if let Some(cp) = &checkpoint
                    && last.elapsed() >= Duration::from_secs(2)
                {
                    cmd::save(cp, &identity, st).map_err(|f| DomainError::Io(f.message))?;
                    last = std::time::Instant::now();
                }
                if cancel.load(Ordering::Relaxed) {
                    Err(DomainError::State(CANCELLED.into()))
                } else {
                    Ok(())
                }
            };
            match &pool {
                Some(p) => p.install(|| domain::explore(&slice, &mut state, &cfg, &mut observe)),
                None => domain::explore(&slice, &mut state, &cfg, &mut observe),
            }
        });
        let mut shown = usize::MAX;
        while !worker.is_finished() {
            py.detach(|| std::thread::sleep(Duration::from_millis(50)));
            if interrupted.is_none()
                && let Err(e) = py.check_signals()
            {
                cancel.store(true, Ordering::Relaxed);
                interrupted = Some(e);
            }
            let now = solved.load(Ordering::Relaxed);
            if interrupted.is_none()
                && now != shown
                && let Some(cb) = &progress
            {
                shown = now;
                if let Err(e) = cb.call1((now, total)) {
                    cancel.store(true, Ordering::Relaxed);
                    interrupted = Some(e);
                }
            }
        }
        worker.join()
    });
    // What was computed is kept, interrupted or not: a resume continues from it.
    if let Some(cp) = &persist.checkpoint {
        cmd::save(cp, &identity, &state).map_err(Raised::from)?;
    }
    if let Some(e) = interrupted {
        return Err(e);
    }
    match outcome {
        Ok(Ok(())) => {}
        Ok(Err(Halt::Error(e))) => return Err(Raised::from(dom(e)).into()),
        Ok(Err(Halt::Stopped)) => {
            return Err(Raised::coded("internal", "the exploration stopped early", 1, None).into());
        }
        Err(_) => {
            return Err(Raised::coded(
                "internal",
                "the exploration panicked (a bug: please report it)",
                1,
                None,
            )
            .into());
        }
    }
    if let Some(cb) = &progress {
        cb.call1((state.nodes.len(), total))?;
    }
    Ok((identity, state))
}

/// The per-point arrays of a report, `(ny, nx)`: in-domain mask, one-step distance (the
/// smallest over the point's solutions, as the bitmap colours it; NaN outside), number of
/// solutions, whether one is on the reference's sheet (sheet 1), controls of the first
/// solution `(ny, nx, N, 4)` and the boundary class code
/// (index into `Boundary::ALL`, -1 for none).
fn arrays<'py>(
    py: Python<'py>,
    r: &slipc::domain::output::Report,
    id: &Identity,
) -> PyResult<Bound<'py, PyDict>> {
    let [nx, ny] = r.grid;
    let steps = id.steps;
    let mut inside = Array2::from_elem((ny, nx), false);
    let mut distance = Array2::from_elem((ny, nx), f64::NAN);
    let mut count = Array2::<i32>::zeros((ny, nx));
    let mut reference_sheet = Array2::from_elem((ny, nx), false);
    let mut boundary = Array2::<i8>::from_elem((ny, nx), -1);
    let width = id.control_names.len();
    let mut controls = Array4::from_elem((ny, nx, steps, width), f64::NAN);
    for p in &r.points {
        let (i, j) = (p.i, p.j);
        if i >= nx || j >= ny {
            continue;
        }
        inside[(j, i)] = !p.solutions.is_empty();
        count[(j, i)] = p.solutions.len() as i32;
        reference_sheet[(j, i)] = p.solutions.iter().any(|s| s.sheet == Some(1));
        distance[(j, i)] = p
            .solutions
            .iter()
            .map(|s| s.one_step_distance)
            .min_by(|a, b| a.total_cmp(b))
            .unwrap_or(f64::NAN);
        if let Some(b) = p.boundary {
            boundary[(j, i)] = Boundary::ALL
                .iter()
                .position(|c| c.code() == b)
                .map_or(-1, |k| k as i8);
        }
        if let Some(first) = p.solutions.first() {
            for (step, c) in first.controls.iter().enumerate().take(steps) {
                for (k, name) in id.control_names.iter().enumerate() {
                    if let Some(v) = c.get(name).and_then(|v| v.as_f64()) {
                        controls[(j, i, step, k)] = v;
                    }
                }
            }
        }
    }
    let d = PyDict::new(py);
    d.set_item("in_domain", inside.into_pyarray(py))?;
    d.set_item("distance", distance.into_pyarray(py))?;
    d.set_item("solutions", count.into_pyarray(py))?;
    d.set_item("reference_sheet", reference_sheet.into_pyarray(py))?;
    d.set_item("boundary", boundary.into_pyarray(py))?;
    d.set_item("controls", controls.into_pyarray(py))?;
    d.set_item(
        "boundary_classes",
        Boundary::ALL.iter().map(|b| b.code()).collect::<Vec<_>>(),
    )?;
    Ok(d)
}

/// `slipc domain merge SHARDS --out FILE`: the shards' state files merged into the result of
/// one run, written to `out`; `(json, arrays)` as [`run`] returns them.
#[pyfunction]
#[pyo3(signature = (shards, out, figure=None, csv=None, sheets=None, figure_style=None))]
pub fn _domain_merge<'py>(
    py: Python<'py>,
    shards: Vec<std::path::PathBuf>,
    out: std::path::PathBuf,
    figure: Option<Vec<std::path::PathBuf>>,
    csv: Option<std::path::PathBuf>,
    sheets: Option<String>,
    figure_style: Option<&Bound<'_, PyDict>>,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let inputs: Vec<&std::path::Path> = shards.iter().map(|p| p.as_path()).collect();
    let figure = figure.unwrap_or_default();
    let figure_style = crate::spec::figure_style(figure_style)?;
    let mut outs: Vec<(&str, &std::path::Path)> = vec![("out", out.as_path())];
    outs.extend(figure.iter().map(|p| ("figure", p.as_path())));
    outs.extend(csv.iter().map(|p| ("csv", p.as_path())));
    // Every output, the merged state included, checked against the shards before any is written.
    slipc::commands::files::check(&inputs, &outs).map_err(Raised::from)?;
    let outputs = cmd::Outputs {
        csv: csv.as_deref(),
        figures: crate::spec::figures(&figure, &figure_style)?,
        sheets: sheets
            .as_deref()
            .map(cmd::parse_sheets)
            .transpose()
            .map_err(Raised::from)?,
    };
    let e = py
        .detach(|| -> Result<_, slipc::report::Failure> {
            let (identity, state) = cmd::merge(&inputs)?;
            cmd::save(&out, &identity, &state)?;
            let e = cmd::emit(&identity, &state, &outputs, &[])?;
            slipc::commands::files::write(&e.files)?;
            Ok((e, identity))
        })
        .map_err(Raised::from)?;
    let (e, identity) = e;
    Ok((e.document.to_string(), arrays(py, &e.report, &identity)?))
}
