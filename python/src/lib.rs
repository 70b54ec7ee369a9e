//! `slipc._slipc`, the compiled core of the Python package `slipc`: a thin shell of PyO3 and
//! rust-numpy over the `slipc` library. Reports cross as the JSON documents the command line
//! prints (the Python layer in `python/python/slipc/` wraps them in objects with attributes);
//! the return map and domain arrays cross as numpy arrays.
//!
//! Owns only conversions: every number is computed by the library. Long calls release the
//! GIL (`py.detach`); failures become `slipc` exceptions (`error`); no panic crosses into
//! Python (PyO3 turns one into `PanicException`, and the code here has no panicking path).

// Negated comparisons (`!(x <= limit)`) reject NaN along with the values out of range, as in
// the core crate.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// The commands layer fails with `report::Failure`, built once per call and turned into a
// Python exception at once; its size never matters on a hot path.
#![allow(clippy::result_large_err)]

mod domain;
mod error;
mod fit;
mod interrupt;
mod map;
mod reach;
mod spec;
mod synergies;
mod timelaw;

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::prelude::*;

use error::Raised;
use slipc::commands::spec::Source;
use spec::PySpec;

/// Read and check a spec file, with `set` overrides as `slipc --set NAME=VALUE` applies them.
#[pyfunction]
#[pyo3(signature = (path, set=None))]
fn load(py: Python<'_>, path: PathBuf, set: Option<Vec<String>>) -> PyResult<PySpec> {
    let set = set.unwrap_or_default();
    let loaded = py
        .detach(move || slipc::commands::spec::load_from(Source::Path(&path), &set, false))
        .map_err(Raised::from)?;
    Ok(PySpec {
        loaded: Arc::new(loaded),
    })
}

/// Check a spec given as text; `path` names it in diagnostics.
#[pyfunction]
#[pyo3(signature = (text, path="<string>", set=None))]
fn loads(text: &str, path: &str, set: Option<Vec<String>>) -> PyResult<PySpec> {
    let source = Source::Bytes {
        bytes: text.as_bytes(),
        name: path,
    };
    Ok(PySpec {
        loaded: Arc::new(
            slipc::commands::spec::load_from(source, &set.unwrap_or_default(), false)
                .map_err(Raised::from)?,
        ),
    })
}

/// `slipc fmt [--check] FILES… --json`: the document, and the exit status it would have.
#[pyfunction]
#[pyo3(signature = (paths, check=false))]
fn _fmt(py: Python<'_>, paths: Vec<PathBuf>, check: bool) -> (String, i32) {
    py.detach(move || {
        let (doc, status) = slipc::commands::fmt::document(&paths, check);
        (doc.to_string(), status)
    })
}

/// Write `text` to `path` atomically through the commands layer's one writer (code `io`,
/// exit 1, when it cannot be written).
#[pyfunction]
fn _write_text(py: Python<'_>, path: PathBuf, text: String) -> PyResult<()> {
    py.detach(move || slipc::commands::files::write_one(&path, text.as_bytes()))
        .map_err(Raised::from)?;
    Ok(())
}

#[pymodule]
fn _slipc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // numpy's C API is imported here, once: imported later, inside a call that a Ctrl-C
    // interrupted, the import would fail and rust-numpy would panic (`PanicException`).
    let _ = numpy::PyArray1::<f64>::from_slice(m.py(), &[0.0]);
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(loads, m)?)?;
    m.add_function(wrap_pyfunction!(_fmt, m)?)?;
    m.add_function(wrap_pyfunction!(_write_text, m)?)?;
    m.add_function(wrap_pyfunction!(map::map, m)?)?;
    m.add_function(wrap_pyfunction!(map::map_many, m)?)?;
    m.add_function(wrap_pyfunction!(map::_time_rust_map, m)?)?;
    m.add_function(wrap_pyfunction!(map::_map_overhead_probe, m)?)?;
    m.add_function(wrap_pyfunction!(map::_threads, m)?)?;
    m.add_function(wrap_pyfunction!(synergies::_synergies, m)?)?;
    m.add_function(wrap_pyfunction!(synergies::_declared_synergies, m)?)?;
    m.add_function(wrap_pyfunction!(synergies::_declared_synergies_shard, m)?)?;
    m.add_function(wrap_pyfunction!(
        synergies::_declared_synergies_merge_bytes,
        m
    )?)?;
    m.add_function(wrap_pyfunction!(synergies::_synergies_merge, m)?)?;
    m.add_function(wrap_pyfunction!(synergies::_synergies_shard, m)?)?;
    m.add_function(wrap_pyfunction!(synergies::_synergies_merge_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(domain::_domain_merge, m)?)?;
    m.add_function(wrap_pyfunction!(fit::_fit, m)?)?;
    m.add_function(wrap_pyfunction!(fit::_fit_read, m)?)?;
    m.add_function(wrap_pyfunction!(fit::_fit_start_count, m)?)?;
    m.add_function(wrap_pyfunction!(fit::_fit_start, m)?)?;
    m.add_function(wrap_pyfunction!(fit::_fit_from_starts, m)?)?;
    m.add_function(wrap_pyfunction!(fit::_synthesize, m)?)?;
    m.add_function(wrap_pyfunction!(reach::_reach, m)?)?;
    m.add_function(wrap_pyfunction!(reach::_declared_reach, m)?)?;
    m.add_function(wrap_pyfunction!(timelaw::_timelaw, m)?)?;
    m.add_class::<spec::PySpec>()?;
    m.add_class::<spec::PyModel>()?;
    m.add_class::<spec::PyProblem>()?;
    m.add_class::<spec::PyDeclaredProblem>()?;
    m.add_class::<map::PyTargetMap>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
