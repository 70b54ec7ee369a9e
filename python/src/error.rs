//! Failures of library calls as Python exceptions. Every failure is first the CLI's error
//! object (`slipc::report::Failure`: `code`, `message`, `line`, `column`, `hint`, `detail`), so a Python
//! exception carries exactly what `slipc … --json` would print; `slipc._errors.from_failure`
//! turns that object into the matching exception class (`SpecError`, `SolveError`, …).
//!
//! Owns the mapping of the library's typed errors (spec diagnostics, lowering errors, model
//! domain exits, argument checks) to failures. Nothing here panics: a failure that cannot be
//! turned into its exception becomes the Python error that prevented it.

use pyo3::prelude::*;
use serde_json::Value;
use slipc::report::Failure;

/// A failure on its way to Python (a typed Rust error until it crosses the boundary).
#[derive(Debug, Clone, thiserror::Error)]
#[error("{}: {}", .0.code, .0.message)]
pub struct Raised(pub Box<Failure>);

impl Raised {
    /// A wrong argument value (exit 2 on the command line): `slipc.UsageError`.
    pub fn usage(message: impl Into<String>) -> Raised {
        Raised(Box::new(Failure::argument(message)))
    }

    /// A failure with a code of its own and no location.
    pub fn coded(
        code: &str,
        message: impl Into<String>,
        status: i32,
        detail: Option<Value>,
    ) -> Raised {
        Raised(Box::new(
            Failure::coded(code, message, status).with_detail(detail),
        ))
    }

    /// The map left its domain (`domain.<class>`, told as the CLI tells it).
    pub fn domain(e: &slipc::model::DomainError) -> Raised {
        Raised(Box::new(Failure::domain(e)))
    }

    /// The CLI's `error` object.
    pub fn to_json(&self) -> Value {
        serde_json::to_value(self.0.object()).unwrap_or_default()
    }
}

impl From<Failure> for Raised {
    fn from(f: Failure) -> Raised {
        Raised(Box::new(f))
    }
}

impl From<Raised> for PyErr {
    fn from(r: Raised) -> PyErr {
        let text = r.to_json().to_string();
        let rendered = r.0.rendered.clone();
        Python::attach(|py| {
            match py
                .import("slipc._errors")
                .and_then(|m| m.call_method1("from_failure", (text, rendered)))
            {
                Ok(exception) => PyErr::from_value(exception),
                Err(e) => e,
            }
        })
    }
}
