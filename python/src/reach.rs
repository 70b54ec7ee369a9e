//! `problem.reach(...)`: the one-step reachable set of `slipc reach` (paper Appendix A) from
//! Python, with the GIL released. The document is the library's `ReachReport` serialized as
//! `slipc reach --json` serializes it; the reached apexes cross as one numpy array.
//!
//! Owns the argument conversions only; every number is computed by `slipc::reach`.

use std::collections::BTreeMap;

use numpy::IntoPyArray;
use numpy::ndarray::Array2;
use pyo3::prelude::*;
use slipc::reach::{MAX_SAMPLES, ReachConfig, reach};

use crate::error::{Raised, document};
use crate::interrupt::interruptible;
use crate::spec::{PyProblem, perturbation};

/// The one-step reachable set from the reference apex plus `perturb`: the JSON document of
/// `slipc reach --json`, and every reached apex as rows of the step's controls (the
/// problem's chart, then its actuation), `x, xd, y, yd, z`, displacement, speed, distance.
#[pyfunction]
#[pyo3(signature = (problem, perturb=None, samples=2000, seed=1))]
pub fn _reach<'py>(
    py: Python<'py>,
    problem: &Bound<'py, PyProblem>,
    perturb: Option<BTreeMap<String, f64>>,
    samples: usize,
    seed: u64,
) -> PyResult<(String, Bound<'py, numpy::PyArray2<f64>>)> {
    if !(1..=MAX_SAMPLES).contains(&samples) {
        return Err(Raised::usage(format!(
            "samples {samples}: need 1 <= samples <= {MAX_SAMPLES}"
        ))
        .into());
    }
    let p = perturbation("perturb", perturb)?;
    let map = problem.get().map.clone();
    // On its own thread, so Ctrl-C stops the wait within 50 ms (`interrupt`).
    let (text, rows, width) = interruptible(py, move |_| -> Result<_, Raised> {
        let start = p.apply(&map.reference_apexes[0]);
        let r = reach(
            &map,
            &start,
            &map.reference_apexes[1],
            &ReachConfig { samples, seed },
        )
        .map_err(|e| Raised::usage(e.to_string()))?;
        let width = map.slip.controls_per_step() + 8;
        let rows: Vec<f64> = r
            .reached
            .iter()
            .flat_map(|q| {
                let mut row = q.controls.clone();
                row.extend(q.apex.to_array());
                row.extend([q.displacement, q.speed, q.distance]);
                row
            })
            .collect();
        Ok((document(&r), rows, width))
    })??;
    let n = rows.len() / width;
    let array = Array2::from_shape_vec((n, width), rows)
        .map_err(|e| Raised::usage(format!("reached apexes: {e}")))?;
    Ok((text, array.into_pyarray(py)))
}
