//! Shared rendering: failures printed in text or JSON (the contract itself is
//! `crate::report`'s), pretty JSON, and number formatting for tables.

use std::io::Write;

use serde_json::Value;

pub use crate::report::{Failure, document};

/// Print a failure (JSON on `out` with `--json`, else text on `err`); return its status.
pub fn fail(f: &Failure, json: bool, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    if json {
        let _ = writeln!(out, "{}", pretty(&crate::report::error_document(f)));
    } else {
        let _ = writeln!(err, "{}", f.text());
    }
    f.status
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
