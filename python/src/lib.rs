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

mod domain;
mod error;
mod fit;
mod interrupt;
mod map;
mod reach;
mod spec;
mod synergies;

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::prelude::*;

use error::Raised;
use spec::{Loaded, PySpec};

/// Read and check a spec file.
#[pyfunction]
fn load(py: Python<'_>, path: PathBuf) -> PyResult<PySpec> {
    let shown = path.display().to_string();
    let loaded = py.detach(move || -> Result<Loaded, Raised> {
        let bytes = std::fs::read(&path)
            .map_err(|e| Raised::coded("io", format!("cannot read {shown}: {e}"), 2, None))?;
        Loaded::from_bytes(bytes, shown)
    })?;
    Ok(PySpec {
        loaded: Arc::new(loaded),
    })
}

/// Check a spec given as text; `path` names it in diagnostics.
#[pyfunction]
#[pyo3(signature = (text, path="<string>"))]
fn loads(text: &str, path: &str) -> PyResult<PySpec> {
    Ok(PySpec {
        loaded: Arc::new(Loaded::from_bytes(
            text.as_bytes().to_vec(),
            path.to_string(),
        )?),
    })
}

#[pymodule]
fn _slipc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // numpy's C API is imported here, once: imported later, inside a call that a Ctrl-C
    // interrupted, the import would fail and rust-numpy would panic (`PanicException`).
    let _ = numpy::PyArray1::<f64>::from_slice(m.py(), &[0.0]);
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(loads, m)?)?;
    m.add_function(wrap_pyfunction!(map::map, m)?)?;
    m.add_function(wrap_pyfunction!(map::map_many, m)?)?;
    m.add_function(wrap_pyfunction!(map::_time_rust_map, m)?)?;
    m.add_function(wrap_pyfunction!(map::_map_overhead_probe, m)?)?;
    m.add_function(wrap_pyfunction!(map::_threads, m)?)?;
    m.add_function(wrap_pyfunction!(synergies::_synergies, m)?)?;
    m.add_function(wrap_pyfunction!(fit::_fit, m)?)?;
    m.add_function(wrap_pyfunction!(reach::_reach, m)?)?;
    m.add_class::<spec::PySpec>()?;
    m.add_class::<spec::PyModel>()?;
    m.add_class::<spec::PyProblem>()?;
    m.add_class::<map::PyTargetMap>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
