//! `problem.reach(...)`: the one-step reachable set of `slipc reach` (paper Appendix A) from
//! Python, with the GIL released: `slipc::commands::reach::run`, the CLI's call. The reached
//! apexes cross as one numpy array in the row layout of the CSV (`Reached::row`).
//!
//! A declared model's reach (`_declared_reach`) is `slipc::commands::reach::run_declared`.
//!
//! Owns the argument conversions only; every number is computed by `slipc::reach`.

use std::path::PathBuf;

use numpy::IntoPyArray;
use numpy::ndarray::Array2;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use slipc::commands::reach::{DeclaredReachRequest, ReachRequest};
use slipc::commands::values::Quantity;

use crate::error::Raised;
use crate::interrupt::interruptible;
use crate::spec::{PyDeclaredProblem, PyProblem, figures, quantities, write};

/// The one-step reachable set from the reference apex plus `perturb`: the JSON document of
/// `slipc reach --json`, and every reached apex as rows of the step's controls (the
/// problem's chart, then its actuation), `x, xd, y, yd, z`, displacement, speed, distance.
#[pyfunction]
#[allow(clippy::too_many_arguments)] // one per keyword of the Python call
#[pyo3(signature = (problem, perturb=None, samples=2000, seed=1, figure=None, csv=None, figure_style=None))]
pub fn _reach<'py>(
    py: Python<'py>,
    problem: &Bound<'py, PyProblem>,
    perturb: Option<Bound<'py, PyDict>>,
    samples: usize,
    seed: u64,
    figure: Option<Vec<PathBuf>>,
    csv: Option<PathBuf>,
    figure_style: Option<&Bound<'_, PyDict>>,
) -> PyResult<(String, Bound<'py, numpy::PyArray2<f64>>)> {
    let (p, ground) = slipc::commands::values::perturbation_on_ground(
        "perturb",
        &quantities("perturb", perturb.as_ref())?,
    )
    .map_err(Raised::from)?;
    let request = ReachRequest {
        perturbation: p,
        samples,
        seed,
        ground: slipc::commands::reach::step_ground("perturb", &ground).map_err(Raised::from)?,
    };
    let figure = figure.unwrap_or_default();
    let figure_style = crate::spec::figure_style(figure_style)?;
    // Checked here, before the work: a wrong extension is told at once.
    figures(&figure, &figure_style)?;
    let (map, loaded) = (problem.get().map.clone(), problem.get().loaded.clone());
    // On its own thread, so Ctrl-C stops the wait within 50 ms (`interrupt`).
    let (text, rows, width) = interruptible(py, move |_| -> Result<_, Raised> {
        let figs = figures(&figure, &figure_style)?;
        let r = slipc::commands::reach::run(&loaded, &map, &request, &figs, csv.as_deref())?;
        write(&loaded, &r.files)?;
        let rows: Vec<f64> = r.report.reached.iter().flat_map(|q| q.row()).collect();
        Ok((r.document.to_string(), rows, r.report.row_width()))
    })??;
    let n = rows.len().checked_div(width).unwrap_or(0);
    let array = Array2::from_shape_vec((n, width), rows)
        .map_err(|e| Raised::usage(format!("reached apexes: {e}")))?;
    Ok((text, array.into_pyarray(py)))
}

/// A declared model's one-step reachable set from the reference section plus `perturb`:
/// the JSON document of `slipc reach --problem NAME --json`, and every reached section as
/// rows of the step's controls, the section's coordinates and the distance
/// (`DeclaredReached::row`). `control_range` maps a control's name to `(lo, hi)`, numbers (SI) or
/// text with a unit, as `--control-range`; `axes` the figure's two coordinates.
#[pyfunction]
#[allow(clippy::too_many_arguments)] // one per keyword of the Python call
#[pyo3(signature = (problem, perturb=None, control_range=None, samples=2000, seed=1, axes=None, figure=None, csv=None, figure_style=None))]
pub fn _declared_reach<'py>(
    py: Python<'py>,
    problem: &Bound<'py, PyDeclaredProblem>,
    perturb: Option<Bound<'py, PyDict>>,
    control_range: Option<Bound<'py, PyDict>>,
    samples: usize,
    seed: u64,
    axes: Option<(String, String)>,
    figure: Option<Vec<PathBuf>>,
    csv: Option<PathBuf>,
    figure_style: Option<&Bound<'_, PyDict>>,
) -> PyResult<(String, Bound<'py, numpy::PyArray2<f64>>)> {
    let named = quantities("perturb", perturb.as_ref())?;
    let bounds = control_bounds(control_range.as_ref())?;
    let figure = figure.unwrap_or_default();
    let figure_style = crate::spec::figure_style(figure_style)?;
    figures(&figure, &figure_style)?;
    let (map, loaded) = (problem.get().map.clone(), problem.get().loaded.clone());
    let (text, rows, width) = interruptible(py, move |_| -> Result<_, Raised> {
        let (perturbation, ground) =
            slipc::commands::declared::perturbation_on_ground(&map, "perturb", &named)?;
        let request = DeclaredReachRequest {
            perturbation,
            ranges: slipc::commands::declared::control_ranges(&map, "control_range", &bounds)?,
            samples,
            seed,
            axes: axes.map(|(a, b)| [a, b]),
            ground: slipc::commands::reach::step_ground("perturb", &ground)?,
        };
        let figs = figures(&figure, &figure_style)?;
        let r =
            slipc::commands::reach::run_declared(&loaded, &map, &request, &figs, csv.as_deref())?;
        write(&loaded, &r.files)?;
        let rows: Vec<f64> = r.report.reached.iter().flat_map(|q| q.row()).collect();
        Ok((r.document.to_string(), rows, r.report.row_width()))
    })??;
    let n = rows.len().checked_div(width).unwrap_or(0);
    let array = Array2::from_shape_vec((n, width), rows)
        .map_err(|e| Raised::usage(format!("reached sections: {e}")))?;
    Ok((text, array.into_pyarray(py)))
}

/// `{name: (lo, hi)}`, each bound a number (SI) or text with a unit.
fn control_bounds(
    d: Option<&Bound<'_, PyDict>>,
) -> Result<Vec<(String, Quantity, Quantity)>, Raised> {
    let mut out = Vec::new();
    let Some(d) = d else {
        return Ok(out);
    };
    let bound = |name: &str, v: &Bound<'_, PyAny>| -> Result<Quantity, Raised> {
        if let Ok(t) = v.extract::<String>() {
            Ok(Quantity::Text(t))
        } else if let Ok(x) = v.extract::<f64>() {
            Ok(Quantity::Number(x))
        } else {
            Err(Raised::usage(format!(
                "control_range: `{name}`: each bound must be a number (SI) or text with a unit such as \"10deg\""
            )))
        }
    };
    for (k, v) in d.iter() {
        let name: String = k
            .extract()
            .map_err(|_| Raised::usage("control_range: keys are the model's control names"))?;
        let (lo, hi): (Bound<'_, PyAny>, Bound<'_, PyAny>) = v.extract().map_err(|_| {
            Raised::usage(format!("control_range: `{name}` must be a pair (lo, hi)"))
        })?;
        out.push((name.clone(), bound(&name, &lo)?, bound(&name, &hi)?));
    }
    Ok(out)
}
