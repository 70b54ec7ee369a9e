//! `--set NAME=VALUE`: overrides of a spec's fields from the command line, for sweeps without
//! text templating (`--set running.contact_speed=7.5m/s`, `--set sprinter.mass=80kg`,
//! `--set e1.integrator.tolerance=1e-12m`, `--set NAME=…` for a top-level `let`).
//!
//! Owns the rewriting of the spec's text: the override's value replaces the field's value as
//! written (or is added to the item or block when the field is absent), on the same line, so
//! every line number of the spec stays valid; the rewritten text is then parsed and checked
//! like any spec, so an override is held to the spec's own rules (units, ranges, kinds). It
//! must not judge values (that is `check`): it only finds the place and splices, and refuses a
//! name that is not in the spec rather than guessing.

use thiserror::Error;

use super::ast::{Ast, Decl, ExprKind, Item, Stmt};
use crate::diag::Span;

/// One `NAME=VALUE` as given.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Override {
    /// `item.field`, `item.block.field` or a top-level `let` name.
    pub name: String,
    /// The value as written: an expression (or a comma-separated list, for fields that take
    /// several), with its unit.
    pub value: String,
}

/// Why an override could not be applied.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OverrideError {
    #[error("`{0}` is not `NAME=VALUE` (e.g. `running.contact_speed=7.5m/s`)")]
    NotAssignment(String),
    #[error("`{name}`: the value `{value}` is not an expression at column {column}: {message}")]
    Value {
        name: String,
        value: String,
        /// 1-based, in the value.
        column: usize,
        message: String,
    },
    #[error("`{name}` is set twice: give each field once")]
    Twice { name: String },
    #[error("`{name}`: the spec has no {what} named `{missing}`{known}")]
    Unknown {
        name: String,
        what: &'static str,
        missing: String,
        /// `; it has: a, b, c` or empty.
        known: String,
    },
    #[error("`{name}` names {what}, not a field: set one of its fields, e.g. `{example}`")]
    NotAField {
        name: String,
        what: String,
        example: String,
    },
    #[error("`{name}` is not `item.field`, `item.block.field` or a top-level `let` name")]
    Path { name: String },
    #[error(
        "`{name}`: the block `{block}` has no entry `{entry} = …` to replace (--set replaces an entry's value; it never adds an equation)"
    )]
    NoEntry {
        name: String,
        block: String,
        entry: String,
    },
}

/// A name as the grammar writes one: a letter or `_`, then letters, digits or `_`.
fn is_name(s: &str) -> bool {
    let mut cs = s.chars();
    cs.next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && cs.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Text without whitespace, to compare an entry's left side as written with a `--set` path.
fn squeezed(s: &str) -> String {
    s.chars().filter(|c| !c.is_whitespace()).collect()
}

impl Override {
    /// Split `NAME=VALUE` at its first `=`.
    pub fn parse(arg: &str) -> Result<Override, OverrideError> {
        let (name, value) = arg
            .split_once('=')
            .ok_or_else(|| OverrideError::NotAssignment(arg.to_string()))?;
        let (name, value) = (name.trim(), value.trim());
        if name.is_empty() || value.is_empty() {
            return Err(OverrideError::NotAssignment(arg.to_string()));
        }
        Ok(Override {
            name: name.to_string(),
            value: value.to_string(),
        })
    }
}

/// A spec with its overrides applied.
#[derive(Debug, Clone, PartialEq)]
pub struct Applied {
    pub source: String,
    /// Where each override's text now sits in `source`, with its index in the overrides.
    pub spans: Vec<(Span, usize)>,
}

/// One edit of the original text: replace `range` by `text`.
struct Edit {
    range: Span,
    text: String,
    index: usize,
}

fn known(names: impl Iterator<Item = String>) -> String {
    let v: Vec<String> = names.collect();
    if v.is_empty() {
        String::new()
    } else {
        format!("; it has: {}", v.join(", "))
    }
}

/// The position just inside a declaration's or block's closing `}` (the span ends after it).
fn before_close(source: &str, span: &Span) -> usize {
    source[..span.end]
        .rfind('}')
        .unwrap_or(span.end.saturating_sub(1))
}

/// Apply `overrides` to `source` (whose syntax tree is `ast`).
pub fn apply(source: &str, ast: &Ast, overrides: &[Override]) -> Result<Applied, OverrideError> {
    let mut edits: Vec<Edit> = Vec::new();
    for (index, o) in overrides.iter().enumerate() {
        if overrides[..index].iter().any(|p| p.name == o.name) {
            return Err(OverrideError::Twice {
                name: o.name.clone(),
            });
        }
        super::parse::parse_values(&o.value).map_err(|d| OverrideError::Value {
            name: o.name.clone(),
            value: o.value.clone(),
            column: o.value[..d.span.start.min(o.value.len())].chars().count() + 1,
            message: d.message.clone(),
        })?;
        let (range, text) = locate(source, ast, o)?;
        edits.push(Edit { range, text, index });
    }
    // Apply from the end so earlier ranges stay valid.
    edits.sort_by_key(|e| std::cmp::Reverse(e.range.start));
    let mut out = source.to_string();
    let mut spans = Vec::new();
    for e in &edits {
        out.replace_range(e.range.clone(), &e.text);
        let shift = e.text.len() as isize - (e.range.end - e.range.start) as isize;
        for (s, _) in &mut spans {
            let s: &mut Span = s;
            s.start = (s.start as isize + shift) as usize;
            s.end = (s.end as isize + shift) as usize;
        }
        spans.push((e.range.start..e.range.start + e.text.len(), e.index));
    }
    spans.sort_by_key(|(s, _)| s.start);
    Ok(Applied { source: out, spans })
}

/// The range to replace and the text to put there for one override.
fn locate(source: &str, ast: &Ast, o: &Override) -> Result<(Span, String), OverrideError> {
    let parts: Vec<&str> = o.name.split('.').map(str::trim).collect();
    let unknown = |what, missing: &str, known: String| OverrideError::Unknown {
        name: o.name.clone(),
        what,
        missing: missing.to_string(),
        known,
    };
    let decls = || {
        ast.items.iter().filter_map(|i| match i {
            Item::Decl(d) => Some(d),
            Item::Let(_) => None,
        })
    };
    // Every part but a block entry's is a name (`running..contact_speed` is not a path, and
    // splicing it would make a syntax error the user did not write).
    let names = match parts.len() {
        3 => &parts[..2],
        _ => &parts[..],
    };
    if !names.iter().all(|p| is_name(p)) || parts.last().is_some_and(|p| p.is_empty()) {
        return Err(OverrideError::Path {
            name: o.name.clone(),
        });
    }
    match parts.as_slice() {
        [name] => {
            let l = ast
                .items
                .iter()
                .find_map(|i| match i {
                    Item::Let(l) if l.name.name == *name => Some(l),
                    _ => None,
                })
                .ok_or_else(|| {
                    let lets = ast.items.iter().filter_map(|i| match i {
                        Item::Let(l) => Some(l.name.name.clone()),
                        Item::Decl(_) => None,
                    });
                    match decls().find(|d| d.name.name == *name) {
                        Some(d) => OverrideError::NotAField {
                            name: o.name.clone(),
                            what: format!("the {} `{name}`", d.keyword.as_str()),
                            example: format!("{name}.{}", first_field(d)),
                        },
                        None => unknown("top-level `let`", name, known(lets)),
                    }
                })?;
            Ok((l.value.span.clone(), o.value.clone()))
        }
        [item, field] | [item, field, _] => {
            let d = decls().find(|d| d.name.name == *item).ok_or_else(|| {
                unknown(
                    "model, gait, maneuver or problem",
                    item,
                    known(decls().map(|d| d.name.name.clone())),
                )
            })?;
            if parts.len() == 2 {
                decl_field(source, d, field, o)
            } else {
                block_field(source, d, field, parts[2], o)
            }
        }
        _ => Err(OverrideError::Path {
            name: o.name.clone(),
        }),
    }
}

fn first_field(d: &Decl) -> String {
    d.body
        .iter()
        .find_map(|s| match s {
            Stmt::Field { name, .. } => Some(name.name.clone()),
            _ => None,
        })
        .unwrap_or_else(|| "field".into())
}

/// `item.field`: the field's values, or a new field before the item's closing brace.
fn decl_field(
    source: &str,
    d: &Decl,
    field: &str,
    o: &Override,
) -> Result<(Span, String), OverrideError> {
    for s in &d.body {
        match s {
            Stmt::Field { name, values, .. } if name.name == field => {
                let (Some(first), Some(last)) = (values.first(), values.last()) else {
                    continue;
                };
                return Ok((first.span.start..last.span.end, o.value.clone()));
            }
            Stmt::Let(l) if l.name.name == field => {
                return Ok((l.value.span.clone(), o.value.clone()));
            }
            Stmt::Block { name, entries, .. } if name.name == field => {
                let example = entries
                    .iter()
                    .find_map(|e| match e.sides.first().map(|x| &x.kind) {
                        Some(ExprKind::Name(n)) if e.sides.len() == 2 => Some(n.clone()),
                        _ => None,
                    })
                    .unwrap_or_else(|| "field".into());
                return Err(OverrideError::NotAField {
                    name: o.name.clone(),
                    what: format!("the block `{field}`"),
                    example: format!("{}.{field}.{example}", d.name.name),
                });
            }
            _ => {}
        }
    }
    // Absent: added to the item, on the line of its closing brace, for the checker to judge
    // (an unknown field is its located error).
    let at = before_close(source, &d.span);
    Ok((at..at, format!(" {field} = {} ", o.value)))
}

/// `item.block.field`: an entry `field = value` of the block, or a new one.
fn block_field(
    source: &str,
    d: &Decl,
    block: &str,
    field: &str,
    o: &Override,
) -> Result<(Span, String), OverrideError> {
    for s in &d.body {
        if let Stmt::Block {
            name,
            entries,
            span,
            ..
        } = s
            && name.name == block
        {
            // An entry is named by its left side as written (`tolerance`, `kc[0]`).
            let want = squeezed(field);
            for e in entries {
                if let [lhs, rhs] = e.sides.as_slice()
                    && (matches!(&lhs.kind, ExprKind::Name(n) if n == field)
                        || squeezed(&source[lhs.span.clone()]) == want)
                {
                    return Ok((rhs.span.clone(), o.value.clone()));
                }
            }
            // A new entry only for a name (a setting); an equation's side is never added.
            if !is_name(field) {
                return Err(OverrideError::NoEntry {
                    name: o.name.clone(),
                    block: block.to_string(),
                    entry: field.to_string(),
                });
            }
            let at = before_close(source, span);
            return Ok((at..at, format!(" {field} = {} ", o.value)));
        }
    }
    if !is_name(field) {
        return Err(OverrideError::NoEntry {
            name: o.name.clone(),
            block: block.to_string(),
            entry: field.to_string(),
        });
    }
    let at = before_close(source, &d.span);
    Ok((at..at, format!(" {block} {{ {field} = {} }} ", o.value)))
}
