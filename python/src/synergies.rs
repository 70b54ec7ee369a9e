//! `problem.synergies(...)`: the synergy search of `slipc synergies` (issue 13) from Python,
//! with the GIL released. The document is the library's (`slipc::search::output::document`),
//! so it equals `slipc synergies --json` for the same spec, slice and grid, key for key.
//!
//! Owns the argument conversions only; every number is computed by `slipc::search`.

use pyo3::prelude::*;
use pyo3::types::PyDict;
use slipc::domain::Grid;
use slipc::search::{self, DomainSettings, RankBy, SearchConfig};

use crate::error::Raised;
use crate::interrupt::interruptible;
use crate::spec::PyProblem;

/// The CLI's limit on a domain grid (docs/cli.md).
const MAX_GRID_POINTS: usize = 4_000_000;

/// Every candidate of the problem's `family`, ranked: the JSON document of
/// `slipc synergies --json`.
#[pyfunction]
#[pyo3(signature = (problem, slice=None, grid=(41, 41), rank_by="domain", top=None, threads=None))]
pub fn _synergies(
    py: Python<'_>,
    problem: &Bound<'_, PyProblem>,
    slice: Option<Bound<'_, PyDict>>,
    grid: (usize, usize),
    rank_by: &str,
    top: Option<usize>,
    threads: Option<usize>,
) -> PyResult<String> {
    let p = problem.get();
    slipc::domain::check_threads(threads).map_err(|m| Raised::usage(format!("threads: {m}")))?;
    let by = RankBy::parse(rank_by).ok_or_else(|| {
        let names: Vec<&str> = RankBy::ALL.iter().map(|(_, n)| *n).collect();
        Raised::usage(format!("rank_by `{rank_by}`: one of {}", names.join(", ")))
    })?;
    let domain = match slice {
        Some(s) => {
            let axes = crate::domain::axes(&s)?;
            let (nx, ny) = grid;
            if nx == 0 || ny == 0 || nx.saturating_mul(ny) > MAX_GRID_POINTS {
                return Err(Raised::usage(format!(
                    "grid {nx}x{ny}: at least one point per axis and at most {MAX_GRID_POINTS} in all"
                ))
                .into());
            }
            let grid =
                Grid::new(axes, nx, ny, 1).map_err(|e| Raised::usage(format!("slice: {e}")))?;
            Some(DomainSettings { grid })
        }
        None => None,
    };
    let map = p.map.clone();
    let Some(family) = &map.problem.family else {
        return Err(Raised::usage(format!(
            "problem `{}` declares no `family {{ … }}` of candidate synergies",
            map.problem.name
        ))
        .into());
    };
    let count = family.count;
    let source = p.loaded.source.clone();
    let cfg = SearchConfig {
        domain,
        robust: None,
    };
    // On its own thread, so Ctrl-C stops the wait within 50 ms (`interrupt`).
    let text = interruptible(py, move |stop| -> Result<String, Raised> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.unwrap_or(0))
            .build()
            .map_err(|e| Raised::usage(format!("threads: {e}")))?;
        let ks: Vec<usize> = (0..count).collect();
        let cands = pool
            .install(|| search::search_until(&map, &ks, &cfg, &|| {}, stop))
            .map_err(|e| Raised::usage(e.to_string()))?;
        let fp = search::fingerprint(&source, &map.problem.name, &cfg);
        let r = search::report(&map, fp, None, cands, by);
        Ok(serde_json::to_string(&search::output::document(&r, top)).unwrap_or_default())
    })??;
    Ok(text)
}
