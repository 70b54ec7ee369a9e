//! Reading a spec file for a command: IO, decoding, parsing and checking, with diagnostics
//! rendered for the terminal (colour only on one, never with `NO_COLOR`) or as JSON.

use std::path::Path;

use serde_json::json;

use super::output::Failure;
use crate::check::spec::{Problem, Spec};
use crate::lower::{LowerError, TargetMap, pick_problem};

/// A checked spec with its text.
pub struct Loaded {
    pub path: String,

    pub spec: Spec,
}

/// Read and check `path`; spec errors become a failure with exit status 2.
pub fn load(path: &Path, color: bool) -> Result<Loaded, Failure> {
    let shown = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| Failure {
        code: "io".into(),
        message: format!("cannot read {shown}: {e}"),
        line: None,
        column: None,
        status: 2,
        detail: None,
    })?;
    let source = match crate::syntax::source_from_bytes(&bytes) {
        Ok(s) => s.to_string(),
        Err(d) => return Err(diagnostics(&d, "", &shown, color)),
    };
    match crate::check::check_source(&source) {
        Ok(spec) => Ok(Loaded { path: shown, spec }),
        Err(d) => Err(diagnostics(&d, &source, &shown, color)),
    }
}

fn diagnostics(d: &crate::diag::Diagnostics, source: &str, path: &str, color: bool) -> Failure {
    let json = d.to_json(source);
    let first = json.first();
    Failure {
        code: first
            .map(|j| j.code.to_string())
            .unwrap_or_else(|| "spec".into()),
        message: d.render(source, path, color).trim_end().to_string(),
        line: first.map(|j| j.line),
        column: first.map(|j| j.column),
        status: 2,
        detail: Some(json!({ "diagnostics": json })),
    }
}

/// Whether diagnostics get colour: only on a terminal, never with `NO_COLOR`.
pub fn color() -> bool {
    crate::diag::use_color()
}

/// The problem a command works on.
pub fn problem<'a>(l: &'a Loaded, name: Option<&str>) -> Result<&'a Problem, Failure> {
    pick_problem(&l.spec, name).map_err(|e| lower_failure(&e))
}

/// Lower a problem; an impossible gait is a wrong spec (exit 2).
pub fn lower(l: &Loaded, p: &Problem) -> Result<TargetMap, Failure> {
    TargetMap::lower(&l.spec, p).map_err(|e| lower_failure(&e))
}

pub fn lower_failure(e: &LowerError) -> Failure {
    let (code, status) = match e {
        LowerError::NoProblem(..) | LowerError::NoProblems => ("usage.problem", 2),
        LowerError::Gait { .. } => ("gait", 2),
        LowerError::Reference { .. } => ("domain.reference", 1),
        LowerError::Internal(_) => ("internal", 2),
        LowerError::Accuracy(_) => ("usage.tolerance", 2),
    };
    Failure {
        code: code.into(),
        message: e.to_string(),
        line: None,
        column: None,
        status,
        detail: None,
    }
}
