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
use slipc::domain::output as out;
use slipc::domain::{
    self, Axis, Boundary, DomainError, ExploreConfig, Grid, Halt, Identity, SlipSlice, State,
};
use slipc::model::{Apex, Controls};

use crate::error::Raised;
use crate::spec::{MAX_DELTA, PyProblem};

/// The CLI's limits on a domain grid (docs/cli.md).
const MAX_GRID_AXIS: usize = 10_001;
const MAX_GRID_POINTS: usize = 4_000_000;

fn dom(e: DomainError) -> Raised {
    let status = match e {
        DomainError::Reference(_) => 1,
        DomainError::Io(m) => return Raised::coded("io", m, 1, None),
        _ => 2,
    };
    Raised::coded("domain", e.to_string(), status, None)
}

/// The slice's two axes from `{"x": (lo, hi), "y": (lo, hi)}` (deltas, in order).
pub(crate) fn axes(slice: &Bound<'_, PyDict>) -> PyResult<[Axis; 2]> {
    let mut found = Vec::new();
    for (k, v) in slice.iter() {
        let name: String = k.extract()?;
        let (from, to): (f64, f64) = v.extract().map_err(|_| {
            Raised::usage(format!(
                "slice: `{name}` must map to a (from, to) pair of numbers"
            ))
        })?;
        let Some(index) = Apex::<f64>::NAMES.iter().position(|n| *n == name) else {
            return Err(Raised::usage(format!(
                "slice: `{name}` is not an apex component (x, xd, y, yd, z)"
            ))
            .into());
        };
        for v in [from, to] {
            if !(v.abs() <= MAX_DELTA) {
                return Err(Raised::usage(format!(
                    "slice: {name} = {v:e} is beyond the limit of ±{MAX_DELTA} (m or m/s)"
                ))
                .into());
            }
        }
        found.push(Axis {
            name,
            index,
            from,
            to,
        });
    }
    <[Axis; 2]>::try_from(found).map_err(|f| {
        Raised::usage(format!(
            "slice: name two apex components, e.g. {{\"x\": (-0.5, 0.5), \"y\": (-0.5, 0.5)}} (got {})",
            f.len()
        ))
        .into()
    })
}

/// What `slipc domain` keys its state files with: the spec's bytes, the problem, the slice,
/// the grid and the stripes (the same bytes, so the same fingerprint).
fn fingerprint(spec: &[u8], problem: &str, grid: &Grid) -> String {
    let mut key = spec.to_vec();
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
    domain::fnv(&key)
}

/// Why the worker stopped: the caller asked it to (Ctrl-C) — told apart from real errors.
const CANCELLED: &str = "cancelled from Python";

/// The domain map: `(json, arrays)` with the JSON document of `slipc domain --json` and
/// the arrays `(ny, nx)` (rows along the second axis, for `imshow(origin="lower")`).
pub fn run<'py>(
    problem: &PyProblem,
    py: Python<'py>,
    slice: &Bound<'py, PyDict>,
    grid: (usize, usize),
    stripes: usize,
    threads: Option<usize>,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let axes = axes(slice)?;
    let (nx, ny) = grid;
    if nx < 1 || ny < 1 || nx > MAX_GRID_AXIS || ny > MAX_GRID_AXIS || nx * ny > MAX_GRID_POINTS {
        return Err(Raised::usage(format!(
                "grid {nx}x{ny}: at least 1 and at most {MAX_GRID_AXIS} points per axis, {MAX_GRID_POINTS} in all"
            ))
            .into());
    }
    let grid = Grid::new(axes, nx, ny, stripes).map_err(dom)?;
    let map = problem.map.as_ref().clone();
    let identity = Identity {
        fingerprint: fingerprint(&problem.loaded.bytes, &map.problem.name, &grid),
        problem: map.problem.name.clone(),
        control_names: Controls::<f64>::NAMES
            .iter()
            .map(|s| s.to_string())
            .collect(),
        steps: map.horizon,
    };
    let cfg = ExploreConfig {
        tolerance: map.problem.solver.tolerance,
        ..ExploreConfig::default()
    };
    let slice = SlipSlice::new(map, [grid.axes[0].index, grid.axes[1].index]).map_err(dom)?;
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
    let mut state = State::new(grid.clone(), (0..grid.stripes).collect());
    let (cancel, solved) = (AtomicBool::new(false), AtomicUsize::new(0));
    let total = nx * ny;
    let mut interrupted: Option<PyErr> = None;
    let outcome = std::thread::scope(|s| {
        let worker = s.spawn(|| {
            let mut observe = |st: &State| -> Result<(), DomainError> {
                solved.store(st.nodes.len(), Ordering::Relaxed);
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
    if let Some(e) = interrupted {
        return Err(e);
    }
    match outcome {
        Ok(Ok(())) => {}
        Ok(Err(Halt::Error(e))) => return Err(dom(e).into()),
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
    let report = out::report(&identity, &state);
    // Serializing cannot fail: every map key is a string (non-finite numbers become null).
    let json = serde_json::to_string(&out::document(&report, None)).unwrap_or_default();
    Ok((json, arrays(py, &report, &identity)?))
}

/// The per-point arrays of a report, `(ny, nx)`: in-domain mask, one-step distance (the
/// smallest over the point's solutions, as the bitmap colours it; NaN outside), number of
/// solutions, whether one is on the reference's sheet (sheet 1), controls of the first
/// solution `(ny, nx, N, 4)` and the boundary class code
/// (index into `Boundary::ALL`, -1 for none).
fn arrays<'py>(py: Python<'py>, r: &out::Report, id: &Identity) -> PyResult<Bound<'py, PyDict>> {
    let [nx, ny] = r.grid;
    let steps = id.steps;
    let mut inside = Array2::from_elem((ny, nx), false);
    let mut distance = Array2::from_elem((ny, nx), f64::NAN);
    let mut count = Array2::<i32>::zeros((ny, nx));
    let mut reference_sheet = Array2::from_elem((ny, nx), false);
    let mut boundary = Array2::<i8>::from_elem((ny, nx), -1);
    let mut controls = Array4::from_elem((ny, nx, steps, 4), f64::NAN);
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
                for (k, name) in id.control_names.iter().enumerate().take(4) {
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
