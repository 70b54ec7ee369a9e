//! `slipc fmt` on files: each formatted in place in the canonical layout
//! (`syntax::format_source`), atomically through the one writer, or with `check` only
//! reported; what happened to each file, and the exit status of the worst.
//!
//! Owns the files' IO and the outcome per file; the layout is `syntax::format`'s.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::diag::{Diagnostics, use_color};
use crate::syntax::format_source;

/// What `fmt` did with one file.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum FmtOutcome {
    /// Already in the canonical layout.
    Unchanged,
    /// Rewritten in place.
    Formatted,
    /// `--check`: it is not formatted (nothing written).
    WouldChange,
    /// It could not be read, parsed or written: the error object of every command (the first
    /// diagnostic's code, sentence and place, all of them in `detail`), and the whole message
    /// as rendered for a terminal (`rendered`).
    Error {
        error: crate::diag::ErrorObject,
        #[serde(skip)]
        rendered: String,
    },
}

impl FmtOutcome {
    /// The exit status this outcome asks for: 0 fine, 1 `--check` found work, 2 an error.
    pub fn status(&self) -> i32 {
        match self {
            FmtOutcome::Unchanged | FmtOutcome::Formatted => 0,
            FmtOutcome::WouldChange => 1,
            FmtOutcome::Error { .. } => 2,
        }
    }
}

/// `slipc fmt [--check] FILE…`: formats each file in place (atomically: temp file + rename),
/// or with `check` only reports the files that are not formatted. Returns the exit status:
/// 0 all formatted (or now formatted), 1 `--check` found unformatted files, 2 a file could not
/// be read, parsed or written (diagnostics go to `err`).
pub fn run_fmt(paths: &[PathBuf], check: bool, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let mut status = 0;
    for path in paths {
        let o = fmt_file(path, check, use_color());
        match &o {
            // Writes to the caller's streams are best effort: nothing sensible to do if the
            // terminal is gone.
            FmtOutcome::WouldChange => {
                let _ = writeln!(out, "would reformat {}", path.display());
            }
            FmtOutcome::Error { rendered, .. } => {
                let _ = write!(err, "{rendered}");
            }
            _ => {}
        }
        status = status.max(o.status());
    }
    status
}

/// Format (or with `check` only inspect) one file.
pub fn fmt_file(path: &Path, check: bool, color: bool) -> FmtOutcome {
    let name = path.display().to_string();
    let failed = |code: &str, message: String| FmtOutcome::Error {
        rendered: format!("error: {message}\n"),
        error: crate::diag::ErrorObject {
            code: code.into(),
            message,
            line: None,
            column: None,
            hint: None,
            detail: None,
        },
    };
    let diagnosed = |d: &Diagnostics, source: &str| {
        let all = d.to_json(source);
        let first = all.first();
        FmtOutcome::Error {
            error: crate::diag::ErrorObject {
                code: first.map_or("spec".into(), |x| x.code.to_string()),
                message: first.map_or(String::new(), |x| x.message.clone()),
                line: first.map(|x| x.line),
                column: first.map(|x| x.column),
                hint: first.and_then(|x| x.hint.clone()),
                detail: serde_json::to_value(&all)
                    .ok()
                    .map(|a| serde_json::json!({ "diagnostics": a })),
            },
            rendered: d.render(source, &name, color),
        }
    };
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) => return failed("io", format!("cannot read {name}: {e}")),
    };
    let source = match crate::syntax::source_from_bytes(&bytes) {
        Ok(s) => s,
        Err(d) => return diagnosed(&d, ""),
    };
    let formatted = match format_source(source) {
        Ok(f) => f,
        Err(d) => return diagnosed(&d, source),
    };
    if formatted == source {
        return FmtOutcome::Unchanged;
    }
    if check {
        return FmtOutcome::WouldChange;
    }
    match super::files::write_atomically(path, formatted.as_bytes()) {
        Ok(()) => FmtOutcome::Formatted,
        Err(e) => failed("io", format!("cannot write {name}: {e}")),
    }
}

/// `slipc fmt --json`: `{schema, check, files: [{path, status, …}]}`, and the exit status of
/// the worst file.
pub fn document(paths: &[PathBuf], check: bool) -> (serde_json::Value, i32) {
    let mut status = 0;
    let files: Vec<serde_json::Value> = paths
        .iter()
        .map(|p| {
            let o = fmt_file(p, check, false);
            status = status.max(o.status());
            let mut v = serde_json::to_value(&o).unwrap_or_default();
            if let Some(obj) = v.as_object_mut() {
                obj.insert("path".into(), serde_json::json!(p.display().to_string()));
            }
            v
        })
        .collect();
    let doc = crate::report::document(&serde_json::json!({ "check": check, "files": files }));
    (doc, status)
}
