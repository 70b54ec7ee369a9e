//! `problem.synergies(...)`: the synergy search of `slipc synergies` from Python, with the GIL
//! released: the request checked, planned and emitted by `slipc::commands::synergies` (the
//! CLI's calls), so the document equals `slipc synergies --json` for the same spec, slice and
//! grid, key for key, and the same files are written.
//!
//! Owns the argument conversions only; every number is computed by `slipc::search`.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use slipc::commands::synergies as cmd;
use slipc::commands::values;
use slipc::search::{self, SearchConfig};

use crate::error::Raised;
use crate::interrupt::interruptible;
use crate::spec::{PyDeclaredProblem, PyProblem, figures, quantities, write, write_checked};

/// Every candidate of the problem's `family`, ranked: the JSON document of
/// `slipc synergies --json`.
#[pyfunction]
#[pyo3(signature = (problem, slice=None, grid=(41, 41), rank_by="domain", top=None, threads=None, runs=0, steps=10, noise=None, seed=1, figure=None, csv=None, shard=None, out=None, figure_style=None))]
#[allow(clippy::too_many_arguments)]
pub fn _synergies(
    py: Python<'_>,
    problem: &Bound<'_, PyProblem>,
    slice: Option<Bound<'_, PyDict>>,
    grid: (usize, usize),
    rank_by: &str,
    top: Option<usize>,
    threads: Option<usize>,
    runs: usize,
    steps: usize,
    noise: Option<Bound<'_, PyDict>>,
    seed: u64,
    figure: Option<Vec<PathBuf>>,
    csv: Option<PathBuf>,
    shard: Option<(usize, usize)>,
    out: Option<PathBuf>,
    figure_style: Option<&Bound<'_, PyDict>>,
) -> PyResult<String> {
    let by = request(shard.is_some() && out.is_none(), threads, rank_by)?;
    let p = problem.get();
    let (domain, robust) = settings(slice, grid, runs, steps, noise.as_ref(), seed)?;
    let figure = figure.unwrap_or_default();
    let figure_style = crate::spec::figure_style(figure_style)?;
    // Checked here, before the work: a wrong extension is told at once.
    figures(&figure, &figure_style)?;
    let loaded = p.loaded.clone();
    let name = p.map.problem.name.clone();
    // On its own thread, so Ctrl-C stops the wait within 50 ms (`interrupt`).
    let text = interruptible(py, move |stop| -> Result<String, Raised> {
        let plan = cmd::plan(&loaded, Some(&name), SearchConfig { domain, robust }, shard)?;
        let wanted = Wanted {
            threads,
            by,
            top,
            csv: csv.as_deref(),
            figure: &figure,
            style: &figure_style,
            out: out.as_deref(),
        };
        searched(&loaded, &plan, &wanted, stop)
    })??;
    Ok(text)
}

/// The checks every search request makes first: a shard has its file, the thread count is
/// one the pool can have, the ranking measure exists.
fn request(
    shard_without_out: bool,
    threads: Option<usize>,
    rank_by: &str,
) -> PyResult<search::RankBy> {
    if shard_without_out {
        return Err(Raised::usage(
            "shard needs out: the file of the shard's result, for `slipc.synergies_merge`",
        )
        .into());
    }
    slipc::domain::check_threads(threads).map_err(|m| Raised::usage(format!("threads: {m}")))?;
    Ok(cmd::rank_by("rank_by", rank_by).map_err(Raised::from)?)
}

/// What a search in this process is asked to give: its threads, ranking and outputs.
struct Wanted<'a> {
    threads: Option<usize>,
    by: search::RankBy,
    top: Option<usize>,
    csv: Option<&'a std::path::Path>,
    figure: &'a [PathBuf],
    style: &'a slipc::plot::Style,
    out: Option<&'a std::path::Path>,
}

/// The search `plan` run on its own thread pool until `stop`, ranked, its shard file and
/// outputs written and its `--json` document returned, as the CLI does.
fn searched(
    loaded: &slipc::commands::spec::Loaded,
    plan: &cmd::Plan,
    w: &Wanted<'_>,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<String, Raised> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(w.threads.unwrap_or(0))
        .build()
        .map_err(|e| Raised::usage(format!("threads: {e}")))?;
    let found = pool
        .install(|| search::search_until(&plan.base, &plan.candidates, &plan.config, &|| {}, stop));
    let r = cmd::report(plan, found, w.by)?;
    let view = cmd::View {
        top: w.top,
        csv: w.csv,
        figures: figures(w.figure, w.style)?,
    };
    if let Some(out) = w.out {
        write(loaded, &[cmd::shard_file(&r, out)])?;
    }
    let e = cmd::emit(&r, &view, &loaded.overrides)?;
    write(loaded, &e.files)?;
    Ok(e.document.to_string())
}

/// Every candidate of a declared problem's `family`, ranked: the JSON document of
/// `slipc synergies SPEC --problem NAME --json` on a declared model (the slice along its
/// section coordinates; no robustness study, which is the built-in SLIP's).
#[pyfunction]
#[pyo3(signature = (problem, slice=None, grid=(41, 41), rank_by="domain", top=None, threads=None, figure=None, csv=None, shard=None, out=None, figure_style=None, runs=0, steps=10, noise=None, seed=1))]
#[allow(clippy::too_many_arguments)]
pub fn _declared_synergies(
    py: Python<'_>,
    problem: &Bound<'_, PyDeclaredProblem>,
    slice: Option<Bound<'_, PyDict>>,
    grid: (usize, usize),
    rank_by: &str,
    top: Option<usize>,
    threads: Option<usize>,
    figure: Option<Vec<PathBuf>>,
    csv: Option<PathBuf>,
    shard: Option<(usize, usize)>,
    out: Option<PathBuf>,
    figure_style: Option<&Bound<'_, PyDict>>,
    runs: usize,
    steps: usize,
    noise: Option<Bound<'_, PyDict>>,
    seed: u64,
) -> PyResult<String> {
    let by = request(shard.is_some() && out.is_none(), threads, rank_by)?;
    let p = problem.get();
    let domain = declared_domain(p, slice, grid)?;
    let robust = declared_robust(p, runs, steps, noise.as_ref(), seed)?;
    let figure = figure.unwrap_or_default();
    let figure_style = crate::spec::figure_style(figure_style)?;
    figures(&figure, &figure_style)?;
    let loaded = p.loaded.clone();
    let map = p.map.as_ref().clone();
    let text = interruptible(py, move |stop| -> Result<String, Raised> {
        let config = SearchConfig { domain, robust };
        let plan = cmd::plan_declared(&loaded, map, config, shard)?;
        let wanted = Wanted {
            threads,
            by,
            top,
            csv: csv.as_deref(),
            figure: &figure,
            style: &figure_style,
            out: out.as_deref(),
        };
        searched(&loaded, &plan, &wanted, stop)
    })??;
    Ok(text)
}

/// The search's measures from the arguments: each law's domain on `slice` (a grid of
/// `grid` points), its robustness with `runs` and `noise`.
fn settings(
    slice: Option<Bound<'_, PyDict>>,
    grid: (usize, usize),
    runs: usize,
    steps: usize,
    noise: Option<&Bound<'_, PyDict>>,
    seed: u64,
) -> PyResult<(
    Option<search::DomainSettings>,
    Option<search::RobustSettings>,
)> {
    let domain = match slice {
        Some(s) => {
            Some(cmd::domain(crate::domain::axes(&s)?, grid.0, grid.1).map_err(Raised::from)?)
        }
        None => None,
    };
    let robust = if runs > 0 {
        let Some(n) = noise else {
            return Err(Raised::usage("runs needs noise: the sigmas of the draws").into());
        };
        let sigma = values::noise("noise", &quantities("noise", Some(n))?).map_err(Raised::from)?;
        Some(cmd::robust(runs, steps, seed, sigma.0.to_vec()).map_err(Raised::from)?)
    } else {
        None
    };
    Ok((domain, robust))
}

/// Shard `i/n` of the search evaluated in this process, its result returned as the bytes of
/// its shard file (checksummed, as `slipc synergies --shard i/n --out F` writes it), with no
/// file written: what an executor's worker sends back for [`_synergies_merge_bytes`].
#[pyfunction]
#[pyo3(signature = (problem, shard, slice=None, grid=(41, 41), threads=None, runs=0, steps=10, noise=None, seed=1))]
#[allow(clippy::too_many_arguments)]
pub fn _synergies_shard<'py>(
    py: Python<'py>,
    problem: &Bound<'py, PyProblem>,
    shard: (usize, usize),
    slice: Option<Bound<'py, PyDict>>,
    grid: (usize, usize),
    threads: Option<usize>,
    runs: usize,
    steps: usize,
    noise: Option<Bound<'py, PyDict>>,
    seed: u64,
) -> PyResult<Bound<'py, pyo3::types::PyBytes>> {
    let p = problem.get();
    slipc::domain::check_threads(threads).map_err(|m| Raised::usage(format!("threads: {m}")))?;
    let (domain, robust) = settings(slice, grid, runs, steps, noise.as_ref(), seed)?;
    let loaded = p.loaded.clone();
    let name = p.map.problem.name.clone();
    let bytes = interruptible(py, move |stop| -> Result<Vec<u8>, Raised> {
        let plan = cmd::plan(
            &loaded,
            Some(&name),
            SearchConfig { domain, robust },
            Some(shard),
        )?;
        shard_of(&plan, threads, stop)
    })??;
    Ok(pyo3::types::PyBytes::new(py, &bytes))
}

/// The shards' result bytes `[(name, bytes), …]` checked against the search these arguments
/// define on `problem` (a shard of another spec, problem, slice, grid or robustness settings
/// is refused, naming both fingerprints), merged and ranked as `slipc synergies merge` does,
/// and emitted as one search emits (overrides echoed): its `--json` document, byte for byte.
#[pyfunction]
#[pyo3(signature = (problem, shards, slice=None, grid=(41, 41), runs=0, steps=10, noise=None, seed=1, rank_by="domain", top=None, figure=None, csv=None, figure_style=None))]
#[allow(clippy::too_many_arguments)]
pub fn _synergies_merge_bytes(
    py: Python<'_>,
    problem: &Bound<'_, PyProblem>,
    shards: Vec<(String, pyo3::pybacked::PyBackedBytes)>,
    slice: Option<Bound<'_, PyDict>>,
    grid: (usize, usize),
    runs: usize,
    steps: usize,
    noise: Option<Bound<'_, PyDict>>,
    seed: u64,
    rank_by: &str,
    top: Option<usize>,
    figure: Option<Vec<PathBuf>>,
    csv: Option<PathBuf>,
    figure_style: Option<&Bound<'_, PyDict>>,
) -> PyResult<String> {
    let p = problem.get();
    let by = cmd::rank_by("rank_by", rank_by).map_err(Raised::from)?;
    let (domain, robust) = settings(slice, grid, runs, steps, noise.as_ref(), seed)?;
    let config = SearchConfig { domain, robust };
    let want = search::fingerprint(&p.loaded.source, &p.map.problem.name, &config);
    let outputs = Outputs {
        top,
        csv,
        figure: figure.unwrap_or_default(),
        style: crate::spec::figure_style(figure_style)?,
    };
    merged(py, &p.loaded, &want, &shards, by, &outputs)
}

/// `slipc synergies merge SHARDS --json`: the shards' results merged and ranked.
#[pyfunction]
#[pyo3(signature = (shards, rank_by="domain", top=None, figure=None, csv=None, figure_style=None))]
pub fn _synergies_merge(
    py: Python<'_>,
    shards: Vec<PathBuf>,
    rank_by: &str,
    top: Option<usize>,
    figure: Option<Vec<PathBuf>>,
    csv: Option<PathBuf>,
    figure_style: Option<&Bound<'_, PyDict>>,
) -> PyResult<String> {
    let by = cmd::rank_by("rank_by", rank_by).map_err(Raised::from)?;
    let figure = figure.unwrap_or_default();
    let figure_style = crate::spec::figure_style(figure_style)?;
    let inputs: Vec<&std::path::Path> = shards.iter().map(|p| p.as_path()).collect();
    let view = cmd::View {
        top,
        csv: csv.as_deref(),
        figures: figures(&figure, &figure_style)?,
    };
    let text = py.detach(|| -> Result<String, Raised> {
        let r = cmd::merge(&inputs, by)?;
        let e = cmd::emit(&r, &view, &[])?;
        write_checked(&inputs, &e.files)?;
        Ok(e.document.to_string())
    })?;
    Ok(text)
}

/// The slice of a declared problem's search (its section coordinates' names) as the domain
/// settings.
fn declared_domain(
    p: &PyDeclaredProblem,
    slice: Option<Bound<'_, PyDict>>,
    grid: (usize, usize),
) -> PyResult<Option<search::DomainSettings>> {
    Ok(match slice {
        Some(s) => Some(
            cmd::domain(crate::domain::declared_axes(&p.map, &s)?, grid.0, grid.1)
                .map_err(Raised::from)?,
        ),
        None => None,
    })
}

/// The robustness part of a declared problem's search: `runs` first-step runs of `steps`
/// steps under `noise` (sigmas by section coordinate), none when `runs` is 0.
fn declared_robust(
    p: &PyDeclaredProblem,
    runs: usize,
    steps: usize,
    noise: Option<&Bound<'_, PyDict>>,
    seed: u64,
) -> PyResult<Option<search::RobustSettings>> {
    if runs == 0 {
        return Ok(None);
    }
    let Some(n) = noise else {
        return Err(Raised::usage("runs needs noise: the sigmas of the draws").into());
    };
    let sigma =
        slipc::commands::simulate::declared_noise(&p.map, "noise", &quantities("noise", Some(n))?)
            .map_err(Raised::from)?;
    Ok(Some(
        cmd::robust(runs, steps, seed, sigma).map_err(Raised::from)?,
    ))
}

/// [`_synergies_shard`] on a declared problem: shard `i/n` of its family's search evaluated
/// in this process, the bytes of its shard file returned.
#[pyfunction]
#[pyo3(signature = (problem, shard, slice=None, grid=(41, 41), threads=None, runs=0, steps=10, noise=None, seed=1))]
#[allow(clippy::too_many_arguments)]
pub fn _declared_synergies_shard<'py>(
    py: Python<'py>,
    problem: &Bound<'py, PyDeclaredProblem>,
    shard: (usize, usize),
    slice: Option<Bound<'py, PyDict>>,
    grid: (usize, usize),
    threads: Option<usize>,
    runs: usize,
    steps: usize,
    noise: Option<Bound<'py, PyDict>>,
    seed: u64,
) -> PyResult<Bound<'py, pyo3::types::PyBytes>> {
    let p = problem.get();
    slipc::domain::check_threads(threads).map_err(|m| Raised::usage(format!("threads: {m}")))?;
    let domain = declared_domain(p, slice, grid)?;
    let robust = declared_robust(p, runs, steps, noise.as_ref(), seed)?;
    let loaded = p.loaded.clone();
    let map = p.map.as_ref().clone();
    let bytes = interruptible(py, move |stop| -> Result<Vec<u8>, Raised> {
        let config = SearchConfig { domain, robust };
        let plan = cmd::plan_declared(&loaded, map, config, Some(shard))?;
        shard_of(&plan, threads, stop)
    })??;
    Ok(pyo3::types::PyBytes::new(py, &bytes))
}

/// [`_synergies_merge_bytes`] on a declared problem: the shards checked against its search
/// (fingerprint), merged, ranked and emitted as one search emits.
#[pyfunction]
#[pyo3(signature = (problem, shards, slice=None, grid=(41, 41), rank_by="domain", top=None, figure=None, csv=None, figure_style=None, runs=0, steps=10, noise=None, seed=1))]
#[allow(clippy::too_many_arguments)]
pub fn _declared_synergies_merge_bytes(
    py: Python<'_>,
    problem: &Bound<'_, PyDeclaredProblem>,
    shards: Vec<(String, pyo3::pybacked::PyBackedBytes)>,
    slice: Option<Bound<'_, PyDict>>,
    grid: (usize, usize),
    rank_by: &str,
    top: Option<usize>,
    figure: Option<Vec<PathBuf>>,
    csv: Option<PathBuf>,
    figure_style: Option<&Bound<'_, PyDict>>,
    runs: usize,
    steps: usize,
    noise: Option<Bound<'_, PyDict>>,
    seed: u64,
) -> PyResult<String> {
    let p = problem.get();
    let by = cmd::rank_by("rank_by", rank_by).map_err(Raised::from)?;
    let config = SearchConfig {
        domain: declared_domain(p, slice, grid)?,
        robust: declared_robust(p, runs, steps, noise.as_ref(), seed)?,
    };
    let want = search::fingerprint(&p.loaded.source, &p.map.problem.name, &config);
    let outputs = Outputs {
        top,
        csv,
        figure: figure.unwrap_or_default(),
        style: crate::spec::figure_style(figure_style)?,
    };
    merged(py, &p.loaded, &want, &shards, by, &outputs)
}

/// Shard `plan` searched on its own pool of `threads` until `stop`: its shard file's bytes.
fn shard_of(
    plan: &cmd::Plan,
    threads: Option<usize>,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<Vec<u8>, Raised> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| Raised::usage(format!("threads: {e}")))?;
    let found = pool
        .install(|| search::search_until(&plan.base, &plan.candidates, &plan.config, &|| {}, stop));
    // The ranking of a shard's file does not matter: the merge ranks again.
    let r = cmd::report(plan, found, search::RankBy::Domain)?;
    Ok(search::output::shard_bytes(&r))
}

/// The outputs a merge writes.
struct Outputs {
    top: Option<usize>,
    csv: Option<PathBuf>,
    figure: Vec<PathBuf>,
    style: slipc::plot::Style,
}

/// The shards' bytes checked against the fingerprint `want`, merged, ranked by `by` and
/// emitted as one search emits (overrides echoed): the `--json` document.
fn merged(
    py: Python<'_>,
    loaded: &std::sync::Arc<slipc::commands::spec::Loaded>,
    want: &str,
    shards: &[(String, pyo3::pybacked::PyBackedBytes)],
    by: search::RankBy,
    o: &Outputs,
) -> PyResult<String> {
    let view = cmd::View {
        top: o.top,
        csv: o.csv.as_deref(),
        figures: figures(&o.figure, &o.style)?,
    };
    let parts: Vec<(&str, &[u8])> = shards.iter().map(|(n, b)| (n.as_str(), &b[..])).collect();
    let text = py.detach(|| -> Result<String, Raised> {
        let r = cmd::merge_bytes(Some(want), &parts, by)?;
        let e = cmd::emit(&r, &view, &loaded.overrides)?;
        write(loaded, &e.files)?;
        Ok(e.document.to_string())
    })?;
    Ok(text)
}
