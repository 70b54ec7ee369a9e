//! Shared rendering: the JSON envelope (`"schema": 1`), failures in text and JSON with their
//! exit status, and number formatting for tables.

use std::io::Write;

use serde::Serialize;
use serde_json::{Value, json};

/// A failed command: what to print and which exit status to return.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    /// Stable machine-readable code (`usage`, `domain`, a diagnostic code, ...).
    pub code: String,
    pub message: String,
    pub line: Option<usize>,
    pub column: Option<usize>,
    /// 1 for a failed condition, solve or domain exit; 2 for a wrong spec or arguments.
    pub status: i32,
    /// Extra structured detail for the JSON document.
    pub detail: Option<Value>,
}

impl Failure {
    /// Malformed arguments (exit 2). Clap's own rendering starts with `error: `, which the
    /// text output adds itself.
    pub fn usage(message: &str) -> Self {
        let message = message.trim_end();
        Failure {
            code: "usage".into(),
            message: message
                .strip_prefix("error: ")
                .unwrap_or(message)
                .to_string(),
            line: None,
            column: None,
            status: 2,
            detail: None,
        }
    }

    /// A bad argument value we checked ourselves (exit 2).
    pub fn argument(message: impl Into<String>) -> Self {
        Failure {
            code: "usage".into(),
            message: message.into(),
            line: None,
            column: None,
            status: 2,
            detail: None,
        }
    }

    /// The map left its domain (exit 1). An exit whose numbers are not finite is a NaN in the
    /// model's integration that the model still reports under another class (e.g. "leg
    /// collapse to NaN m", until issue 10 types it): it is reported as `domain.non_finite`,
    /// without the non-finite numbers.
    pub fn domain(e: &crate::model::DomainError) -> Self {
        let detail = serde_json::to_value(e).ok();
        if let crate::model::Leave::InvalidParameter(p) = &e.leave
            && !p.value.is_finite()
        {
            return Failure {
                code: format!("domain.{}", e.leave.code()),
                message: format!(
                    "step {}: invalid {}: it is not finite (expected {})",
                    e.step, p.name, p.expected
                ),
                line: None,
                column: None,
                status: 1,
                detail: Some(json!({ "step": e.step, "leave": { "kind": e.leave.code() } })),
            };
        }
        if detail.as_ref().is_some_and(has_null) {
            return Failure {
                code: "domain.non_finite".into(),
                message: format!(
                    "step {}: the integration of the step stopped being finite (the model classed it as {})",
                    e.step,
                    e.leave.code()
                ),
                line: None,
                column: None,
                status: 1,
                detail: Some(json!({ "step": e.step, "leave": { "kind": e.leave.code() } })),
            };
        }
        Failure {
            code: format!("domain.{}", e.leave.code()),
            message: e.to_string(),
            line: None,
            column: None,
            status: 1,
            detail,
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

/// Print a failure (JSON on `out` with `--json`, else text on `err`); return its status.
pub fn fail(f: &Failure, json: bool, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    if json {
        let mut error = json!({
            "code": f.code,
            "message": f.message,
            "line": f.line,
            "column": f.column,
        });
        if let (Some(d), Some(obj)) = (&f.detail, error.as_object_mut()) {
            obj.insert("detail".into(), d.clone());
        }
        let _ = writeln!(out, "{}", pretty(&json!({"schema": 1, "error": error})));
    } else {
        // A spec diagnostic is already rendered with its own code and heading.
        let rendered = f.code.starts_with('E') && f.code[1..].chars().all(|c| c.is_ascii_digit());
        if rendered {
            let _ = writeln!(err, "{}", f.message);
        } else {
            let _ = writeln!(err, "error: {}", f.message);
        }
    }
    f.status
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

pub fn pretty(v: &Value) -> String {
    // Serializing a `Value` cannot fail: every map key is a string.
    serde_json::to_string_pretty(v).unwrap_or_default()
}

/// Fixed-width engineering number for tables.
pub fn num(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if (1e-3..1e5).contains(&v.abs()) {
        format!("{v:.9}")
    } else {
        format!("{v:.6e}")
    }
}
