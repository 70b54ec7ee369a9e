//! Failures of library calls as Python exceptions. Every failure is first the CLI's error
//! object (`slipc::cli::Failure`: `code`, `message`, `line`, `column`, `detail`), so a Python
//! exception carries exactly what `slipc … --json` would print; `slipc._errors.from_failure`
//! turns that object into the matching exception class (`SpecError`, `SolveError`, …).
//!
//! Owns the mapping of the library's typed errors (spec diagnostics, lowering errors, model
//! domain exits, argument checks) to failures. Nothing here panics: a failure that cannot be
//! turned into its exception becomes the Python error that prevented it.

use pyo3::prelude::*;
use serde_json::{Value, json};
use slipc::cli::Failure;
use slipc::diag::Diagnostics;
use slipc::lower::LowerError;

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
        Raised(Box::new(Failure {
            code: code.into(),
            message: message.into(),
            line: None,
            column: None,
            status,
            detail,
        }))
    }

    /// The map left its domain (`domain.<class>`, told as the CLI tells it).
    pub fn domain(e: &slipc::model::DomainError) -> Raised {
        Raised(Box::new(Failure::domain(e)))
    }

    /// The CLI's `error` object.
    pub fn to_json(&self) -> Value {
        let f = &self.0;
        let mut error = json!({
            "code": f.code,
            "message": f.message,
            "line": f.line,
            "column": f.column,
        });
        if let (Some(d), Some(obj)) = (&f.detail, error.as_object_mut()) {
            obj.insert("detail".into(), d.clone());
        }
        error
    }
}

impl From<Raised> for PyErr {
    fn from(r: Raised) -> PyErr {
        let text = r.to_json().to_string();
        Python::attach(|py| {
            match py
                .import("slipc._errors")
                .and_then(|m| m.call_method1("from_failure", (text,)))
            {
                Ok(exception) => PyErr::from_value(exception),
                Err(e) => e,
            }
        })
    }
}

/// Spec diagnostics as the CLI reports them: the first one's code and location, the rendered
/// text (never coloured: it is a Python string) as the message, all of them in `detail`.
pub fn diagnostics(d: &Diagnostics, source: &str, path: &str) -> Raised {
    let all = d.to_json(source);
    let first = all.first();
    Raised(Box::new(Failure {
        code: first
            .map(|j| j.code.to_string())
            .unwrap_or_else(|| "spec".into()),
        message: d.render(source, path, false).trim_end().to_string(),
        line: first.map(|j| j.line),
        column: first.map(|j| j.column),
        status: 2,
        detail: Some(json!({ "diagnostics": all })),
    }))
}

/// A lowering failure, as `slipc check` reports it: spec errors found at the reference point
/// are rendered diagnostics; a gait that cannot be solved is located at its declaration.
pub fn lower(e: &LowerError, source: &str, path: &str) -> Raised {
    let (code, span) = match e {
        LowerError::Spec(d) => {
            return diagnostics(&Diagnostics::single((**d).clone()), source, path);
        }
        LowerError::NoProblem(..) | LowerError::NoProblems => ("usage.problem", None),
        LowerError::Gait { span, .. } => ("gait", Some(span)),
        LowerError::Internal(_) => ("internal", None),
        LowerError::Accuracy(_) => ("usage.tolerance", None),
    };
    let at = span.map(|s| slipc::diag::line_column(source, s.start));
    Raised(Box::new(Failure {
        code: code.into(),
        message: match at {
            Some((line, column)) => format!("{path}:{line}:{column}: {e}"),
            None => e.to_string(),
        },
        line: at.map(|a| a.0),
        column: at.map(|a| a.1),
        status: 2,
        detail: None,
    }))
}

/// Serialize a report with `"schema": 1` first, as every `--json` document.
pub fn document<T: serde::Serialize>(body: &T) -> String {
    let mut doc = serde_json::Map::new();
    doc.insert("schema".into(), json!(1));
    if let Ok(Value::Object(fields)) = serde_json::to_value(body) {
        doc.extend(fields);
    }
    Value::Object(doc).to_string()
}
