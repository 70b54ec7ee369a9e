//! `problem.fit(data)`: `slipc fit` (issue 14) from Python, with the GIL released. The
//! observations are the CSV text Python read (the package does its IO in Python); the
//! document is the library's `FitReport` serialized as `slipc fit --json` serializes it, and
//! failures are `slipc::report::Failure::data` / `fit`, so a bad file raises the same
//! located `data` error the CLI prints.
//!
//! Owns the argument conversions only; every number is computed by `slipc::fit`.

use pyo3::prelude::*;
use slipc::fit::lm::LmConfig;
use slipc::fit::{FitOptions, data, fit};
use slipc::report::Failure;

use crate::error::{Raised, document};
use crate::interrupt::interruptible;
use crate::spec::PyProblem;

/// The fit of the problem's `fit { … }` parameters to the observations `data` (CSV text
/// named `name` in messages; `sigma` the optional `(name, text)` of standard deviations):
/// the JSON document of `slipc fit --json`.
#[pyfunction]
#[pyo3(signature = (problem, name, data, sigma=None, starts=3, max_iterations=50))]
pub fn _fit(
    py: Python<'_>,
    problem: &Bound<'_, PyProblem>,
    name: String,
    data: String,
    sigma: Option<(String, String)>,
    starts: usize,
    max_iterations: usize,
) -> PyResult<String> {
    // The CLI's ranges (docs/cli.md): 1 to 7 starts, 1 to 1000 iterations.
    if !(1..=7).contains(&starts) || !(1..=1000).contains(&max_iterations) {
        return Err(Raised::usage(format!(
            "starts {starts}, max_iterations {max_iterations}: need 1 <= starts <= 7 and 1 <= max_iterations <= 1000"
        ))
        .into());
    }
    let p = problem.get();
    let (map, loaded) = (p.map.clone(), p.loaded.clone());
    // On its own thread, so Ctrl-C stops the wait within 50 ms (`interrupt`).
    let text = interruptible(py, move |_| -> Result<String, Raised> {
        let sigma = sigma.as_ref().map(|(n, t)| (n.as_str(), t.as_str()));
        let obs = data::parse(&name, &data, map.horizon, sigma)
            .map_err(|e| Raised(Box::new(Failure::data(&e))))?;
        slipc::fit::check_domain(&map, &obs, &name)
            .map_err(|e| Raised(Box::new(Failure::data(&e))))?;
        let opts = FitOptions {
            starts,
            lm: LmConfig {
                max_iterations,
                ..LmConfig::default()
            },
        };
        let report = fit(&map, &obs, &opts).map_err(|e| {
            Raised(Box::new(Failure::fit(
                &e,
                &loaded.source,
                &loaded.path,
                false,
            )))
        })?;
        Ok(document(&report))
    })??;
    Ok(text)
}
