//! `problem.fit(data)` and `problem.synthesize(n)`: `slipc fit` from Python, with the GIL
//! released. The observations are read by `slipc::commands::fit` as the CLI reads them (a bad
//! file raises the same located `data` error); the documents are `slipc fit --json`'s, the
//! comparison `slipc fit --compare`'s.
//!
//! Owns the argument conversions only; every number is computed by `slipc::fit`.

use std::path::PathBuf;

use pyo3::prelude::*;
use slipc::commands::fit::{self as cmd, SynthRequest};

use crate::error::Raised;
use crate::interrupt::interruptible;
use crate::spec::PyProblem;

/// The fit of the problem's `fit { … }` parameters to the observations file `data`
/// (`sigma`: the optional file of standard deviations): the JSON document of
/// `slipc fit --json`; with `compare`, the problems fitted to the same data beside it and
/// the document of `slipc fit --compare`.
#[pyfunction]
#[pyo3(signature = (problem, data, sigma=None, starts=3, max_iterations=50, compare=None))]
pub fn _fit(
    py: Python<'_>,
    problem: &Bound<'_, PyProblem>,
    data: PathBuf,
    sigma: Option<PathBuf>,
    starts: usize,
    max_iterations: usize,
    compare: Option<Vec<Bound<'_, PyProblem>>>,
) -> PyResult<String> {
    let options = cmd::options(starts, max_iterations).map_err(Raised::from)?;
    let p = problem.get();
    let others: Vec<_> = compare
        .unwrap_or_default()
        .iter()
        .map(|q| (q.get().loaded.clone(), q.get().map.clone()))
        .collect();
    let (map, loaded) = (p.map.clone(), p.loaded.clone());
    // On its own thread, so Ctrl-C stops the wait within 50 ms (`interrupt`).
    let text = interruptible(py, move |_| -> Result<String, Raised> {
        let (name, text) = cmd::read_text(&data)?;
        let sigma = sigma.as_deref().map(cmd::read_text).transpose()?;
        let sig = sigma.as_ref().map(|(n, t)| (n.as_str(), t.as_str()));
        let obs = cmd::observations(&map, &name, &text, sig)?;
        let report = cmd::run(&loaded, &map, &obs, &options)?;
        if others.is_empty() {
            return Ok(loaded.document(&report).to_string());
        }
        let mut fits = vec![(loaded.path.clone(), report)];
        for (l, m) in &others {
            let o = cmd::observations(m, &name, &text, sig)?;
            fits.push((l.path.clone(), cmd::run(l, m, &o, &options)?));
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
    problem: &Bound<'_, PyProblem>,
    starts: usize,
    max_iterations: usize,
) -> PyResult<usize> {
    let options = cmd::options(starts, max_iterations).map_err(Raised::from)?;
    Ok(cmd::start_count(&problem.get().map, &options))
}

/// Start `index` of the fit's multi-start run here, from the observations' text: its outcome
/// as JSON text, for [`_fit_from_starts`].
#[pyfunction]
#[pyo3(signature = (problem, data, sigma, starts, max_iterations, index))]
pub fn _fit_start(
    py: Python<'_>,
    problem: &Bound<'_, PyProblem>,
    data: (String, String),
    sigma: Option<(String, String)>,
    starts: usize,
    max_iterations: usize,
    index: usize,
) -> PyResult<String> {
    let options = cmd::options(starts, max_iterations).map_err(Raised::from)?;
    let (map, loaded) = (problem.get().map.clone(), problem.get().loaded.clone());
    let text = interruptible(py, move |_| -> Result<String, Raised> {
        let sig = sigma.as_ref().map(|(n, t)| (n.as_str(), t.as_str()));
        let obs = cmd::observations(&map, &data.0, &data.1, sig)?;
        let fp = cmd::fingerprint(&loaded, &map, &data.1, sig.map(|s| s.1), &options);
        Ok(cmd::run_start(&loaded, &map, &obs, &options, &fp, index)?)
    })??;
    Ok(text)
}

/// The fit's report from its starts' outcomes (`_fit_start`'s texts, any order): the JSON
/// document of `slipc fit --json`, bit for bit.
#[pyfunction]
#[pyo3(signature = (problem, data, sigma, starts, max_iterations, outcomes))]
pub fn _fit_from_starts(
    py: Python<'_>,
    problem: &Bound<'_, PyProblem>,
    data: (String, String),
    sigma: Option<(String, String)>,
    starts: usize,
    max_iterations: usize,
    outcomes: Vec<String>,
) -> PyResult<String> {
    let options = cmd::options(starts, max_iterations).map_err(Raised::from)?;
    let (map, loaded) = (problem.get().map.clone(), problem.get().loaded.clone());
    let text = interruptible(py, move |_| -> Result<String, Raised> {
        let sig = sigma.as_ref().map(|(n, t)| (n.as_str(), t.as_str()));
        let obs = cmd::observations(&map, &data.0, &data.1, sig)?;
        let texts: Vec<&str> = outcomes.iter().map(String::as_str).collect();
        let fp = cmd::fingerprint(&loaded, &map, &data.1, sig.map(|s| s.1), &options);
        let report = cmd::run_from_starts(&loaded, &map, &obs, &options, &fp, &texts)?;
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
    problem: &Bound<'_, PyProblem>,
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
        // The CLI's default spread of the initial apexes.
        spread: match spread {
            Some(s) => s,
            None => cmd::pairs("--spread", cmd::DEFAULT_SPREAD).map_err(Raised::from)?,
        },
        seed,
    };
    let (map, loaded) = (problem.get().map.clone(), problem.get().loaded.clone());
    let text = interruptible(py, move |_| -> Result<String, Raised> {
        Ok(cmd::synthesize_csv(&loaded, &map, &request)?)
    })??;
    Ok(text)
}
