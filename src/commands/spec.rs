//! The spec a command works on: read from a file, standard input or text handed in (Python's
//! `slipc.loads`), decoded, the `--set` overrides spliced in, checked; then the problem picked
//! and lowered. Every failure is the one the CLI and Python both tell (`report::Failure`):
//! spec diagnostics with their line and column (coloured only when the caller asks), exit 2.
//!
//! Owns the reading of specs (the size limit before the parser's, the BOM), the overrides'
//! provenance in diagnostics, and the echo of the overrides in every report (text and JSON).
//! It must not render anything but failures.

use std::path::Path;

use serde_json::json;

use crate::check::spec::{Problem, Spec};
use crate::lower::{LowerError, TargetMap, pick_problem};
use crate::report::Failure;
use crate::syntax::overrides::Override;

/// A checked spec with its text.
pub struct Loaded {
    pub path: String,
    /// The spec's text (with the `--set` overrides spliced in), for diagnostics found after
    /// checking (at the reference point).
    pub source: String,
    /// Whether those diagnostics get colour.
    pub color: bool,
    pub spec: Spec,
    /// The `--set` overrides applied, echoed in every report.
    pub overrides: Vec<Override>,
}

impl Loaded {
    /// A report's JSON document: `"schema": 1` first, then the overrides applied (when there
    /// are any), then the report's keys.
    pub fn document<T: serde::Serialize>(&self, body: &T) -> serde_json::Value {
        let mut doc = crate::report::document(body);
        if !self.overrides.is_empty()
            && let Some(obj) = doc.as_object_mut()
        {
            let mut out = serde_json::Map::new();
            out.insert("schema".into(), json!(1));
            out.insert("overrides".into(), json!(self.overrides));
            for (k, v) in std::mem::take(obj) {
                if k != "schema" {
                    out.insert(k, v);
                }
            }
            *obj = out;
        }
        doc
    }

    /// The line a text report starts with when overrides were applied.
    pub fn echo(&self) -> String {
        if self.overrides.is_empty() {
            return String::new();
        }
        let list: Vec<String> = self
            .overrides
            .iter()
            .map(|o| format!("{} = {}", o.name, o.value))
            .collect();
        format!("with --set {}\n", list.join(", "))
    }
}

/// The path that means standard input.
pub const STDIN: &str = "-";

/// Where a spec comes from.
#[derive(Debug, Clone, Copy)]
pub enum Source<'a> {
    /// A file, or standard input for `-` ([`STDIN`]).
    Path(&'a Path),
    /// Bytes already read, named `name` in diagnostics (Python's `slipc.loads`).
    Bytes { bytes: &'a [u8], name: &'a str },
}

/// Read `path` (`-`: standard input), apply the `--set` overrides and check the result;
/// spec errors become a failure with exit status 2.
pub fn load(path: &Path, set: &[String], color: bool) -> Result<Loaded, Failure> {
    load_from(Source::Path(path), set, color)
}

/// [`load`] from any [`Source`].
pub fn load_from(source: Source<'_>, set: &[String], color: bool) -> Result<Loaded, Failure> {
    match source {
        Source::Path(path) => {
            let (bytes, shown) = read(path)?;
            from_bytes(&bytes, shown, set, color)
        }
        Source::Bytes { bytes, name } => from_bytes(bytes, name.to_string(), set, color),
    }
}

/// The bytes of `path` (`-`: standard input) and the name diagnostics give it. At most one
/// byte beyond the parser's limit is read: the parser refuses the rest (E0107), so a file or
/// pipe of gigabytes costs no memory. A file that cannot be read is a wrong argument (exit 2).
fn read(path: &Path) -> Result<(Vec<u8>, String), Failure> {
    let stdin = path.as_os_str() == STDIN;
    let shown = if stdin {
        "<stdin>".to_string()
    } else {
        path.display().to_string()
    };
    let limit = crate::syntax::parse::MAX_SOURCE_BYTES as u64 + 1;
    let read = if stdin {
        let mut b = Vec::new();
        std::io::Read::read_to_end(&mut std::io::Read::take(std::io::stdin(), limit), &mut b)
            .map(|_| b)
    } else {
        std::fs::File::open(path).and_then(|f| {
            let mut b = Vec::new();
            std::io::Read::read_to_end(&mut std::io::Read::take(f, limit), &mut b).map(|_| b)
        })
    };
    let bytes = read.map_err(|e| Failure::coded("io", format!("cannot read {shown}: {e}"), 2))?;
    Ok((bytes, shown))
}

/// Decode, splice the overrides into and check a spec's bytes.
fn from_bytes(bytes: &[u8], shown: String, set: &[String], color: bool) -> Result<Loaded, Failure> {
    let source = match crate::syntax::source_from_bytes(bytes) {
        Ok(s) => s.to_string(),
        Err(d) => return Err(diagnostics(&d, "", &shown, color)),
    };
    let overrides = set
        .iter()
        .map(|a| Override::parse(a))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| Failure::argument(format!("--set {e}")))?;
    let (source, spans) = if overrides.is_empty() {
        (source, Vec::new())
    } else {
        let ast =
            crate::syntax::parse(&source).map_err(|d| diagnostics(&d, &source, &shown, color))?;
        let applied = crate::syntax::overrides::apply(&source, &ast, &overrides)
            .map_err(|e| Failure::argument(format!("--set {e}")))?;
        (applied.source, applied.spans)
    };
    match crate::check::check_source(&source) {
        Ok(spec) => Ok(Loaded {
            path: shown,
            source,
            color,
            spec,
            overrides,
        }),
        Err(mut d) => {
            // A finding in an override's text says where that text came from.
            for x in &mut d.0 {
                if let Some((_, k)) = spans.iter().find(|(s, _)| {
                    s.start < x.span.end.max(x.span.start + 1) && x.span.start < s.end
                }) {
                    let o = &overrides[*k];
                    let from = format!("this value was set by --set {}={}", o.name, o.value);
                    x.hint = Some(match x.hint.take() {
                        Some(h) => format!("{h}; {from}"),
                        None => from,
                    });
                }
            }
            Err(diagnostics(&d, &source, &shown, color))
        }
    }
}

fn diagnostics(d: &crate::diag::Diagnostics, source: &str, path: &str, color: bool) -> Failure {
    Failure::diagnostics(d, source, path, color)
}

/// The model `name` (default: the first) of the spec: what `slipc map SPEC --model NAME` and
/// Python's `Spec.model` evaluate.
pub fn model<'a>(
    l: &'a Loaded,
    name: Option<&str>,
) -> Result<&'a crate::check::spec::Model, Failure> {
    match name {
        Some(n) => l.spec.model(n),
        None => l.spec.models.first(),
    }
    .ok_or_else(|| {
        Failure::coded(
            "usage.model",
            format!(
                "{} has no model{}",
                l.path,
                name.map(|n| format!(" named `{n}`")).unwrap_or_default()
            ),
            2,
        )
    })
}

/// The problem a command works on.
pub fn problem<'a>(l: &'a Loaded, name: Option<&str>) -> Result<&'a Problem, Failure> {
    // A problem on a declared model reaches only the commands that take one (`check`,
    // `compile`, `solve`, `gait`, `domain`, `simulate`, `synergies`, `reach`, `fit`:
    // `super::declared`, `super::domain::plan_named`, `super::compile::declared_report`,
    // `super::simulate::run_declared`, `super::synergies::plan_declared`,
    // `super::reach::run_declared`, `super::fit::prepare`); the others say so rather than
    // "no problem".
    if let Some(d) = super::declared::pick(l, name) {
        return Err(Failure::argument(format!(
            "problem `{}` is on the declared model `{}`: this command takes problems on the built-in SLIP only for now (`slipc check`, `compile`, `solve`, `gait`, `domain`, `simulate`, `synergies`, `reach` and `fit` take it; docs/models.md)",
            d.name, d.model
        )));
    }
    pick_problem(&l.spec, name).map_err(|e| lower_failure(&e, l))
}

/// Lower a problem; an impossible gait, or a spec wrong at its reference point, is a wrong
/// spec (exit 2, located).
pub fn lower(l: &Loaded, p: &Problem) -> Result<TargetMap, Failure> {
    TargetMap::lower(&l.spec, p).map_err(|e| lower_failure(&e, l))
}

/// Every lowering failure is the spec's (exit 2); those found at the reference point are
/// rendered like the checker's diagnostics, with their line and column.
pub fn lower_failure(e: &LowerError, l: &Loaded) -> Failure {
    Failure::lower(e, &l.source, &l.path, l.color)
}
