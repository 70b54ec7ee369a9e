//! `problem.fit(data)` and `problem.synthesize(n)`: `slipc fit` from Python, with the GIL
//! released. The observations are read by `slipc::commands::fit` as the CLI reads them (a bad
//! file raises the same located `data` error); the documents are `slipc fit --json`'s, the
//! comparison `slipc fit --compare`'s.
//!
//! A problem on the built-in SLIP (`Problem`) and one on a declared model
//! (`DeclaredProblem`) are both taken ([`AnyProblem`]): the commands layer's
//! [`cmd::FitProblem`] fits either.
//!
//! Owns the argument conversions only; every number is computed by `slipc::fit`.

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::prelude::*;
use slipc::commands::fit::{self as cmd, FitProblem, SynthRequest};
use slipc::commands::spec::Loaded;

use crate::error::Raised;
use crate::interrupt::interruptible;
use crate::spec::{PyDeclaredProblem, PyProblem};

/// A problem of either kind, as the fit's functions take it.
#[derive(FromPyObject)]
pub enum AnyProblem<'py> {
    Slip(Bound<'py, PyProblem>),
    Declared(Bound<'py, PyDeclaredProblem>),
}

impl AnyProblem<'_> {
    /// Its spec and its map, shared (no copy).
    fn parts(&self) -> (Arc<Loaded>, FitProblem) {
        match self {
            AnyProblem::Slip(p) => {
                let p = p.get();
                (p.loaded.clone(), FitProblem::Builtin(p.map.clone()))
            }
            AnyProblem::Declared(p) => {
                let p = p.get();
                (p.loaded.clone(), FitProblem::Declared(p.map.clone()))
            }
        }
    }
}

/// The fit of the problem's `fit { … }` parameters to the observations file `data`
/// (`sigma`: the optional file of standard deviations): the JSON document of
/// `slipc fit --json`; with `compare`, the problems fitted to the same data beside it and
/// the document of `slipc fit --compare`.
#[pyfunction]
#[pyo3(signature = (problem, data, sigma=None, starts=3, max_iterations=50, compare=None))]
pub fn _fit(
    py: Python<'_>,
    problem: AnyProblem<'_>,
    data: PathBuf,
    sigma: Option<PathBuf>,
    starts: usize,
    max_iterations: usize,
    compare: Option<Vec<AnyProblem<'_>>>,
) -> PyResult<String> {
    let options = cmd::options(starts, max_iterations).map_err(Raised::from)?;
    let others: Vec<_> = compare
        .unwrap_or_default()
        .iter()
        .map(AnyProblem::parts)
        .collect();
    let (loaded, map) = problem.parts();
    // On its own thread, so Ctrl-C stops the wait within 50 ms (`interrupt`).
    let text = interruptible(py, move |_| -> Result<String, Raised> {
        let (name, text) = cmd::read_text(&data)?;
        let sigma = sigma.as_deref().map(cmd::read_text).transpose()?;
        let sig = sigma.as_ref().map(|(n, t)| (n.as_str(), t.as_str()));
        let report = map.fit(&loaded, (&name, &text, sig), &options)?;
        if others.is_empty() {
            return Ok(loaded.document(&report).to_string());
        }
        let mut fits = vec![(loaded.path.clone(), report)];
        for (l, m) in &others {
            fits.push((l.path.clone(), m.fit(l, (&name, &text, sig), &options)?));
        }
        Ok(loaded.document(&cmd::comparison(fits)).to_string())
    })??;
    Ok(text)
}

/// An observations (or sigma) file read as `slipc fit` reads it: `(name, text)`; a file that
/// is not UTF-8 is the same `data` error. What the caller of an executor sends its tasks, so
/// that they need no shared file system.
#[pyfunction]
pub fn _fit_read(py: Python<'_>, path: PathBuf) -> PyResult<(String, String)> {
    Ok(py
        .detach(move || cmd::read_text(&path))
        .map_err(Raised::from)?)
}

/// How many starts a fit with `starts` and `max_iterations` runs.
#[pyfunction]
pub fn _fit_start_count(
    problem: AnyProblem<'_>,
    starts: usize,
    max_iterations: usize,
) -> PyResult<usize> {
    let options = cmd::options(starts, max_iterations).map_err(Raised::from)?;
    Ok(problem.parts().1.start_count(&options))
}

/// Start `index` of the fit's multi-start run here, from the observations' text: its outcome
/// as JSON text, for [`_fit_from_starts`].
#[pyfunction]
#[pyo3(signature = (problem, data, sigma, starts, max_iterations, index))]
pub fn _fit_start(
    py: Python<'_>,
    problem: AnyProblem<'_>,
    data: (String, String),
    sigma: Option<(String, String)>,
    starts: usize,
    max_iterations: usize,
    index: usize,
) -> PyResult<String> {
    let options = cmd::options(starts, max_iterations).map_err(Raised::from)?;
    let (loaded, map) = problem.parts();
    let text = interruptible(py, move |_| -> Result<String, Raised> {
        let sig = sigma.as_ref().map(|(n, t)| (n.as_str(), t.as_str()));
        Ok(map.run_start(&loaded, (&data.0, &data.1, sig), &options, index)?)
    })??;
    Ok(text)
}

/// The fit's report from its starts' outcomes (`_fit_start`'s texts, any order): the JSON
/// document of `slipc fit --json`, bit for bit.
#[pyfunction]
#[pyo3(signature = (problem, data, sigma, starts, max_iterations, outcomes))]
pub fn _fit_from_starts(
    py: Python<'_>,
    problem: AnyProblem<'_>,
    data: (String, String),
    sigma: Option<(String, String)>,
    starts: usize,
    max_iterations: usize,
    outcomes: Vec<String>,
) -> PyResult<String> {
    let options = cmd::options(starts, max_iterations).map_err(Raised::from)?;
    let (loaded, map) = problem.parts();
    let text = interruptible(py, move |_| -> Result<String, Raised> {
        let sig = sigma.as_ref().map(|(n, t)| (n.as_str(), t.as_str()));
        let texts: Vec<&str> = outcomes.iter().map(String::as_str).collect();
        let report = map.run_from_starts(&loaded, (&data.0, &data.1, sig), &options, &texts)?;
        Ok(loaded.document(&report).to_string())
    })??;
    Ok(text)
}

/// `slipc fit --synthesize N`: the CSV text of `count` synthetic maneuvers from the
/// problem's law.
#[pyfunction]
#[pyo3(signature = (problem, count, truth=None, observe=None, noise=None, spread=None, seed=1))]
#[allow(clippy::too_many_arguments)]
pub fn _synthesize(
    py: Python<'_>,
    problem: AnyProblem<'_>,
    count: usize,
    truth: Option<Vec<(String, f64)>>,
    observe: Option<Vec<String>>,
    noise: Option<Vec<(String, f64)>>,
    spread: Option<Vec<(String, f64)>>,
    seed: u64,
) -> PyResult<String> {
    let request = SynthRequest {
        count,
        truth: truth.unwrap_or_default(),
        observe: observe.unwrap_or_default(),
        noise: noise.unwrap_or_default(),
        // `None`: the CLI's default spread of the initial sections.
        spread,
        seed,
    };
    let (loaded, map) = problem.parts();
    let text = interruptible(py, move |_| -> Result<String, Raised> {
        Ok(map.synthesize_csv(&loaded, &request)?)
    })??;
    Ok(text)
}
