//! The failure contract of every command: one [`Failure`] (an exit status, the text a
//! terminal shows, and the one [`ErrorObject`] of `--json`) made from whichever typed error
//! the pipeline returned — spec diagnostics, a lowering error, a model domain exit, a failed
//! solve, a simulation's stop — and the `"schema": 1` envelope of every JSON document.
//!
//! Owns how each library error is told in words and which stable code it gets
//! (`docs/cli.md`, "Errors"); the CLI and the Python package both tell failures through here,
//! so a Python exception carries exactly what `slipc … --json` prints. Computes nothing and
//! does no IO: it only retells errors the stages below it produced.

use serde::Serialize;
use serde_json::{Value, json};

use crate::deadbeat::{Perturbation, SolveFailure};
use crate::diag::{Diagnostic, Diagnostics, ErrorObject};
use crate::fit::DataError;
use crate::fit::report::FitError;
use crate::lower::LowerError;
use crate::model::{Apex, DomainError, Leave};
use crate::sim::StopReason;
use crate::solve::Stop;

/// A failed command: its error object, how a terminal shows it, and its exit status.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    /// Stable machine-readable code (`usage`, `domain.<class>`, `solve.fold`, a diagnostic's
    /// `E…` code, ...).
    pub code: String,
    /// One plain sentence.
    pub message: String,
    pub line: Option<usize>,
    pub column: Option<usize>,
    pub hint: Option<String>,
    /// 1 for a failed condition, solve or domain exit; 2 for a wrong spec or arguments.
    pub status: i32,
    /// Structured detail for the JSON document.
    pub detail: Option<Value>,
    /// The text a terminal shows instead of `error: {message}` (spec diagnostics with their
    /// source excerpt and underline).
    pub rendered: Option<String>,
}

impl Failure {
    /// A failure with a code of its own, no location and no detail.
    pub fn coded(code: impl Into<String>, message: impl Into<String>, status: i32) -> Self {
        Failure {
            code: code.into(),
            message: message.into(),
            line: None,
            column: None,
            hint: None,
            status,
            detail: None,
            rendered: None,
        }
    }

    pub fn with_detail(mut self, detail: Option<Value>) -> Self {
        self.detail = detail;
        self
    }

    /// Malformed arguments (exit 2). Clap's own rendering starts with `error: `, which the
    /// text output adds itself.
    pub fn usage(message: &str) -> Self {
        let message = message.trim_end();
        Failure::coded(
            "usage",
            message.strip_prefix("error: ").unwrap_or(message),
            2,
        )
    }

    /// A bad argument value we checked ourselves (exit 2).
    pub fn argument(message: impl Into<String>) -> Self {
        Failure::coded("usage", message, 2)
    }

    /// An input or output file that cannot be read or written (exit 1 for outputs, as for
    /// every command; the caller says which).
    pub fn io(message: impl Into<String>, status: i32) -> Self {
        Failure::coded("io", message, status)
    }

    /// The JSON form: the same keys for every failure.
    pub fn object(&self) -> ErrorObject {
        ErrorObject {
            code: self.code.clone(),
            message: self.message.clone(),
            line: self.line,
            column: self.column,
            hint: self.hint.clone(),
            detail: self.detail.clone(),
        }
    }

    /// The text a terminal shows (without a trailing newline).
    pub fn text(&self) -> String {
        match &self.rendered {
            Some(r) => r.clone(),
            None => format!("error: {}", self.message),
        }
    }

    /// Spec diagnostics: the first one's code, sentence, location and hint; all of them in
    /// `detail.diagnostics`; the rendered excerpts for a terminal (exit 2).
    pub fn diagnostics(d: &Diagnostics, source: &str, path: &str, color: bool) -> Self {
        let all = d.to_json(source);
        let first = all.first();
        Failure {
            code: first.map_or_else(|| "spec".into(), |j| j.code.to_string()),
            message: first.map_or_else(|| d.to_string(), |j| j.message.clone()),
            line: first.map(|j| j.line),
            column: first.map(|j| j.column),
            hint: first.and_then(|j| j.hint.clone()),
            status: 2,
            detail: Some(json!({ "diagnostics": all })),
            rendered: Some(d.render(source, path, color).trim_end().to_string()),
        }
    }

    /// One diagnostic found after checking, told like the checker's.
    pub fn located(d: Diagnostic, source: &str, path: &str, color: bool) -> Self {
        Failure::diagnostics(&Diagnostics::single(d), source, path, color)
    }

    /// Every lowering failure is the spec's (exit 2); those found at the reference point are
    /// the checker's diagnostics, with their line and column; a gait that cannot be solved is
    /// located at its declaration.
    pub fn lower(e: &LowerError, source: &str, path: &str, color: bool) -> Self {
        let (code, span) = match e {
            LowerError::Spec(d) => return Failure::located((**d).clone(), source, path, color),
            LowerError::NoProblem(..) | LowerError::NoProblems => ("usage.problem", None),
            LowerError::Gait { span, .. } => ("gait", Some(span)),
            LowerError::Internal(_) => ("internal", None),
            LowerError::GroundNotRead(_) => ("usage.ground", None),
            LowerError::Accuracy(_) => ("usage.tolerance", None),
        };
        let at = span.map(|s| crate::diag::line_column(source, s.start));
        let mut f = Failure::coded(code, e.to_string(), 2);
        if let Some((line, column)) = at {
            f.line = Some(line);
            f.column = Some(column);
            f.rendered = Some(format!("error: {path}:{line}:{column}: {e}"));
        }
        f
    }

    /// The map left its domain (exit 1). An exit whose numbers are not finite is told as
    /// `domain.non_finite`, without the non-finite numbers (serde_json would write them as
    /// null).
    pub fn domain(e: &DomainError) -> Self {
        let detail = serde_json::to_value(e).ok();
        let bare = Some(json!({ "step": e.step, "leave": { "kind": e.leave.code() } }));
        if let Leave::InvalidParameter(p) = &e.leave
            && !p.value.is_finite()
        {
            return Failure::coded(
                format!("domain.{}", e.leave.code()),
                format!(
                    "step {}: invalid {}: it is not finite (expected {})",
                    e.step, p.name, p.expected
                ),
                1,
            )
            .with_detail(bare);
        }
        if detail.as_ref().is_some_and(has_null) {
            return Failure::coded(
                "domain.non_finite",
                format!(
                    "step {}: the integration of the step stopped being finite (the model classed it as {})",
                    e.step,
                    e.leave.code()
                ),
                1,
            )
            .with_detail(bare);
        }
        Failure::coded(format!("domain.{}", e.leave.code()), e.to_string(), 1).with_detail(detail)
    }

    /// No deadbeat controls (exit 1). With the perturbation, the sentence says where along it
    /// the law ended, in the user's own terms.
    pub fn law(e: &SolveFailure, perturbation: Option<&Perturbation>) -> Self {
        let (code, detail) = match e {
            SolveFailure::Continuation(c) => (
                match &c.stop {
                    Stop::Fold { .. } => "solve.fold",
                    Stop::Domain { .. } => "solve.domain",
                    Stop::NoConvergence { .. } => "solve.no_convergence",
                },
                serde_json::to_value(c).ok(),
            ),
            SolveFailure::NotSquare { .. } => ("condition.1", None),
        };
        let message = match (e, perturbation) {
            (SolveFailure::Continuation(c), Some(p)) => {
                let at: Vec<String> = Apex::<f64>::NAMES
                    .iter()
                    .zip(p.0)
                    .filter(|(_, d)| *d != 0.0)
                    .map(|(n, d)| format!("{n} {:+.6}", d * c.reached))
                    .collect();
                if at.is_empty() {
                    e.to_string()
                } else {
                    format!("{e}; the law was continued up to {}", at.join(", "))
                }
            }
            _ => e.to_string(),
        };
        Failure::coded(code, message, 1).with_detail(detail)
    }

    /// A bad terrain profile (`simulate --terrain FILE`): exit 2, at its line and column.
    pub fn terrain(path: &str, e: &crate::sim::terrain::TerrainError) -> Self {
        Failure {
            line: Some(e.line),
            column: Some(e.column),
            ..Failure::coded("terrain", format!("{path}: {e}"), 2)
                .with_detail(serde_json::to_value(e).ok())
        }
    }

    /// A bad observations file (`slipc fit`): exit 2, at its line and column of the CSV.
    pub fn data(e: &DataError) -> Self {
        Failure {
            line: usize::try_from(e.line).ok(),
            column: Some(e.column),
            ..Failure::coded("data", e.to_string(), 2).with_detail(serde_json::to_value(e).ok())
        }
    }

    /// No fit: a problem without parameters is a wrong argument (exit 2); a parameter value
    /// at which the spec is wrong at its reference is the spec's located error, naming the
    /// value; no law for any observation is exit 1 (`fit`).
    pub fn fit(e: &FitError, source: &str, path: &str, color: bool) -> Self {
        match e {
            FitError::NoParams(_) => Failure::argument(e.to_string()),
            FitError::Lower { values, error } => {
                let mut f = Failure::lower(error, source, path, color);
                f.message = format!("with {values}: {}", f.message);
                f
            }
            _ => Failure::coded("fit", e.to_string(), 1),
        }
    }

    /// Why a closed-loop run stopped: a law failure is told as `solve` tells it (its apex in
    /// `detail.apex`), a domain exit as [`Failure::domain`].
    pub fn stop(r: &StopReason) -> Self {
        match r {
            StopReason::Law { apex, failure } => {
                let mut f = Failure::law(failure, None);
                f.message = format!(
                    "the control law cannot be solved at apex {apex}: {}",
                    f.message
                );
                let mut detail = f.detail.take().unwrap_or_else(|| json!({}));
                if let Some(o) = detail.as_object_mut() {
                    o.insert("apex".into(), json!(apex));
                }
                f.with_detail(Some(detail))
            }
            StopReason::Domain { error } => {
                let mut f = Failure::domain(error);
                f.message = format!("the step left the domain: {}", f.message);
                f
            }
            StopReason::Internal { .. } => Failure::coded("internal", r.to_string(), 1),
        }
    }
}

/// Whether a serialized value holds a null (serde_json writes NaN and infinities as null).
fn has_null(v: &Value) -> bool {
    match v {
        Value::Null => true,
        Value::Array(a) => a.iter().any(has_null),
        Value::Object(o) => o.values().any(has_null),
        _ => false,
    }
}

/// The JSON document of a failure: `{"schema": 1, "error": {...}}`.
pub fn error_document(f: &Failure) -> Value {
    json!({ "schema": 1, "error": f.object() })
}

/// Serialize a report with `"schema": 1` first.
pub fn document<T: Serialize>(body: &T) -> Value {
    let mut doc = serde_json::Map::new();
    doc.insert("schema".into(), json!(1));
    if let Ok(Value::Object(fields)) = serde_json::to_value(body) {
        doc.extend(fields);
    }
    Value::Object(doc)
}
