//! The answers to editor requests, each computed from one document's [`Analysis`] (and the
//! slow pass's [`SlowReport`] when it has one): diagnostics, hover, definition, references,
//! rename, completion, document symbols, formatting and code lenses.
//!
//! Owns the translation from the library's data (spans in bytes, diagnostics, the kind
//! tables, the formatter) to `lsp_types`. It must not hold state or do IO (`server` does),
//! and it must not compute a spec's meaning itself: values come from the library.

use std::collections::HashMap;

use lsp_types as lsp;
use lsp_types::{
    CompletionItem, CompletionItemKind, DocumentSymbol, Hover, HoverContents, Location,
    MarkupContent, MarkupKind, Position, TextEdit, Url, WorkspaceEdit,
};
use slipc::check::resolve::{Binding, Controls, Lowerer, Place, Scope};
use slipc::check::units::{Dim, unit_value};
use slipc::check::{CRITERIA_PRESETS, Chart, GAIT_KINDS, MANEUVER_KINDS, Spec};
use slipc::diag::Span;
use slipc::expr::{Control, GaitConst, Reference, Slot};
use slipc::model::SpringLaw;
use slipc::syntax::ast::{Ast, Decl, Expr, ExprKind, Item, Keyword, Stmt};

use crate::analysis::{Analysis, Node, SymbolKind};
use crate::docs;
use crate::slow::SlowReport;

// ---------------------------------------------------------------------- diagnostics

/// The fast pass's diagnostics, then the slow pass's findings on each problem's name.
pub fn diagnostics(a: &Analysis, slow: Option<&SlowReport>) -> Vec<lsp::Diagnostic> {
    let mut out: Vec<lsp::Diagnostic> = a
        .diagnostics
        .iter()
        .map(|d| {
            let mut message = d.message.clone();
            if !d.label.is_empty() && d.label != d.message {
                message = format!("{message} ({})", d.label);
            }
            if let Some(h) = &d.hint {
                message = format!("{message}\nhint: {h}");
            }
            lsp::Diagnostic {
                range: a.index.range(&a.text, &d.span),
                severity: Some(lsp::DiagnosticSeverity::ERROR),
                code: Some(lsp::NumberOrString::String(d.code.as_str().to_string())),
                source: Some("slipc".into()),
                message,
                ..Default::default()
            }
        })
        .collect();
    if let Some(s) = slow {
        for p in &s.problems {
            out.push(lsp::Diagnostic {
                range: a.index.range(&a.text, &p.span),
                severity: Some(if p.holds {
                    lsp::DiagnosticSeverity::INFORMATION
                } else {
                    lsp::DiagnosticSeverity::WARNING
                }),
                code: Some(lsp::NumberOrString::String(
                    if p.holds {
                        "conditions"
                    } else {
                        "condition-fails"
                    }
                    .into(),
                )),
                source: Some("slipc check".into()),
                message: format!("{}\n{}", p.summary, p.details.join("\n")),
                ..Default::default()
            });
        }
    }
    out
}

/// One code lens per problem with its slow-pass summary (a label: no command to run).
pub fn code_lenses(a: &Analysis, slow: Option<&SlowReport>) -> Vec<lsp::CodeLens> {
    let mut out = Vec::new();
    for item in &a.ast.items {
        let Item::Decl(d) = item else { continue };
        if d.keyword != Keyword::Problem {
            continue;
        }
        let title = match slow.and_then(|s| s.problem(&d.name.name)) {
            Some(p) if p.holds => format!("✓ {}", p.summary),
            Some(p) => format!("✗ {}", p.summary),
            None => "conditions: pending (checked once this problem has no errors)".to_string(),
        };
        out.push(lsp::CodeLens {
            range: a.index.range(&a.text, &d.name.span),
            command: Some(lsp::Command {
                title,
                command: String::new(),
                arguments: None,
            }),
            data: None,
        });
    }
    out
}

// ---------------------------------------------------------------------- navigation

/// A declaration or binding; for `mass`, `leg` and `gravity` in an expression, the field of
/// the model in reach.
pub fn definition(a: &Analysis, uri: &Url, at: usize) -> Option<Location> {
    let span = match a.symbols.at(at) {
        Some(def) => a.symbols.defs.get(def)?.span.clone(),
        None => model_constant(a, at)?,
    };
    Some(Location::new(uri.clone(), a.index.range(&a.text, &span)))
}

fn model_constant(a: &Analysis, at: usize) -> Option<Span> {
    let Some(Node::Expr {
        decl: Some(d),
        expr,
        ..
    }) = a.node_at(at)
    else {
        return None;
    };
    let ExprKind::Name(n) = &expr.kind else {
        return None;
    };
    if !matches!(n.as_str(), "mass" | "leg" | "gravity") {
        return None;
    }
    let model = a.decl_named(a.model_of(d)?)?;
    model.body.iter().find_map(|s| match s {
        Stmt::Field { name, .. } if &name.name == n => Some(name.span.clone()),
        _ => None,
    })
}

pub fn references(a: &Analysis, uri: &Url, at: usize, declaration: bool) -> Vec<Location> {
    let Some(def) = a.symbols.at(at) else {
        return Vec::new();
    };
    a.symbols
        .occurrences(def)
        .into_iter()
        .skip(usize::from(!declaration))
        .map(|s| Location::new(uri.clone(), a.index.range(&a.text, &s)))
        .collect()
}

/// The range of the name a rename at `at` would change.
pub fn prepare_rename(a: &Analysis, at: usize) -> Option<lsp::Range> {
    let def = a.symbols.at(at)?;
    let span = a
        .symbols
        .occurrences(def)
        .into_iter()
        .find(|s| s.start <= at && at <= s.end)?;
    Some(a.index.range(&a.text, &span))
}

/// Why a rename is refused.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RenameError {
    #[error("nothing to rename here: put the cursor on a declaration or `let` name")]
    NoSymbol,
    #[error("`{0}` is not a name: use letters, digits and `_`, starting with a letter or `_`")]
    NotAName(String),
    #[error("`{0}` is a keyword")]
    Keyword(String),
    #[error("`{0}` is already defined here")]
    Taken(String),
}

pub fn rename(a: &Analysis, uri: &Url, at: usize, new: &str) -> Result<WorkspaceEdit, RenameError> {
    let def = a.symbols.at(at).ok_or(RenameError::NoSymbol)?;
    let is_ident = new
        .chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && new.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if !is_ident {
        return Err(RenameError::NotAName(new.to_string()));
    }
    if matches!(new, "model" | "gait" | "maneuver" | "problem" | "let") {
        return Err(RenameError::Keyword(new.to_string()));
    }
    let sym = a.symbols.defs.get(def).ok_or(RenameError::NoSymbol)?;
    let clash = a.symbols.defs.iter().any(|d| {
        d.name == new
            && match (sym.kind, d.kind) {
                (SymbolKind::Let, SymbolKind::Let) => d.scope == sym.scope || d.scope.is_none(),
                (SymbolKind::Let, _) | (_, SymbolKind::Let) => false,
                _ => true,
            }
    });
    if clash {
        return Err(RenameError::Taken(new.to_string()));
    }
    let edits = a
        .symbols
        .occurrences(def)
        .into_iter()
        .map(|s| TextEdit::new(a.index.range(&a.text, &s), new.to_string()))
        .collect();
    Ok(WorkspaceEdit {
        changes: Some(HashMap::from([(uri.clone(), edits)])),
        ..Default::default()
    })
}

// ---------------------------------------------------------------------- formatting

/// The whole document in `slipc fmt`'s layout, as one edit; `None` when it does not parse
/// (or is formatted already).
pub fn formatting(a: &Analysis) -> Option<Vec<TextEdit>> {
    let formatted = slipc::syntax::format_source(&a.text).ok()?;
    if formatted == a.text {
        return Some(Vec::new());
    }
    let all = a.index.range(&a.text, &(0..a.text.len()));
    Some(vec![TextEdit::new(all, formatted)])
}

// ---------------------------------------------------------------------- symbols

#[allow(deprecated)] // `DocumentSymbol::deprecated` must still be written.
fn symbol(
    a: &Analysis,
    name: &str,
    detail: Option<String>,
    kind: lsp::SymbolKind,
    full: &Span,
    sel: &Span,
    children: Vec<DocumentSymbol>,
) -> DocumentSymbol {
    DocumentSymbol {
        name: name.to_string(),
        detail,
        kind,
        tags: None,
        deprecated: None,
        range: a.index.range(&a.text, full),
        selection_range: a.index.range(&a.text, sel),
        children: (!children.is_empty()).then_some(children),
    }
}

pub fn document_symbols(a: &Analysis) -> Vec<DocumentSymbol> {
    let mut out = Vec::new();
    for item in &a.ast.items {
        match item {
            Item::Let(l) => out.push(symbol(
                a,
                &l.name.name,
                Some("let".into()),
                lsp::SymbolKind::CONSTANT,
                &l.span,
                &l.name.span,
                Vec::new(),
            )),
            Item::Decl(d) => {
                let children = d
                    .body
                    .iter()
                    .map(|s| match s {
                        Stmt::Let(l) => symbol(
                            a,
                            &l.name.name,
                            Some("let".into()),
                            lsp::SymbolKind::VARIABLE,
                            &l.span,
                            &l.name.span,
                            Vec::new(),
                        ),
                        Stmt::Field { name, span, .. } | Stmt::Block { name, span, .. } => symbol(
                            a,
                            &name.name,
                            None,
                            lsp::SymbolKind::FIELD,
                            span,
                            &name.span,
                            Vec::new(),
                        ),
                    })
                    .collect();
                let (kind, detail) = match d.keyword {
                    Keyword::Model => (lsp::SymbolKind::CLASS, "model".to_string()),
                    Keyword::Gait => (lsp::SymbolKind::STRUCT, header(d, "gait")),
                    Keyword::Maneuver => (lsp::SymbolKind::EVENT, header(d, "maneuver")),
                    Keyword::Problem => (lsp::SymbolKind::FUNCTION, "problem".to_string()),
                };
                out.push(symbol(
                    a,
                    &d.name.name,
                    Some(detail),
                    kind,
                    &d.span,
                    &d.name.span,
                    children,
                ));
            }
        }
    }
    out
}

fn header(d: &Decl, word: &str) -> String {
    match &d.header {
        Some((k, b)) => format!("{word} = {} {}", k.name, b.name),
        None => word.to_string(),
    }
}

// ---------------------------------------------------------------------- hover

pub fn hover(a: &Analysis, slow: Option<&SlowReport>, at: usize) -> Option<Hover> {
    let (value, span) = hover_text(a, slow, at)?;
    Some(Hover {
        contents: HoverContents::Markup(MarkupContent {
            kind: MarkupKind::Markdown,
            value,
        }),
        range: Some(a.index.range(&a.text, &span)),
    })
}

/// The hover's markdown and the span it is about.
pub fn hover_text(a: &Analysis, slow: Option<&SlowReport>, at: usize) -> Option<(String, Span)> {
    let node = a.node_at(at)?;
    match node {
        Node::DeclName(d) => Some((decl_hover(a, slow, d), d.name.span.clone())),
        Node::HeaderKind(d, kind) => {
            let fields = docs::fields_of(d.keyword.as_str(), Some(&kind.name));
            let meaning = docs::kind_meaning(&kind.name)?;
            Some((
                format!(
                    "**{} kind `{}`**: {meaning}\n\nfields: {}",
                    d.keyword.as_str(),
                    kind.name,
                    fields.join(", ")
                ),
                kind.span.clone(),
            ))
        }
        Node::HeaderBase(_, base) => {
            let def = a.symbols.defs.get(a.symbols.at(base.span.start)?)?;
            let d = a.decl_named(&def.name)?;
            Some((decl_hover(a, slow, d), base.span.clone()))
        }
        Node::Field { decl, name } => {
            Some((field_hover(a, decl, &name.name, None), name.span.clone()))
        }
        Node::Label(l) => Some((
            format!(
                "criterion `{}`: its target is its value at the reference final apex",
                l.name
            ),
            l.span.clone(),
        )),
        Node::LetName(n) => {
            let def = a.symbols.at(n.span.start)?;
            Some((let_hover(a, def)?, n.span.clone()))
        }
        Node::Expr { decl, block, expr } => {
            expr_hover(a, slow, decl, block.map(|b| b.name.as_str()), expr)
                .map(|t| (t, expr.span.clone()))
        }
    }
}

/// A model checked on its own (with the top-level lets), so its values are known even when
/// another item of the spec has errors.
fn checked_model(a: &Analysis, name: &str) -> Option<slipc::check::Model> {
    if let Some(m) = a.spec.as_ref().and_then(|s| s.model(name)) {
        return Some(m.clone());
    }
    let items = a
        .ast
        .items
        .iter()
        .filter(|i| match i {
            Item::Let(_) => true,
            Item::Decl(d) => d.keyword == Keyword::Model && d.name.name == name,
        })
        .cloned()
        .collect();
    let spec: Spec = slipc::check::check(&Ast { items }, &a.text).ok()?;
    spec.model(name).cloned()
}

fn model_consts(a: &Analysis, d: &Decl) -> Option<[f64; 3]> {
    let m = checked_model(a, a.model_of(d)?)?;
    Some([m.params.mass(), m.params.leg(), m.params.gravity()])
}

fn decl_hover(a: &Analysis, slow: Option<&SlowReport>, d: &Decl) -> String {
    let name = &d.name.name;
    let mut s = format!("**{} `{name}`**", d.keyword.as_str());
    if let Some((k, b)) = &d.header {
        s.push_str(&format!(" = `{}` on `{}`", k.name, b.name));
    }
    match d.keyword {
        Keyword::Model => {
            if let Some(m) = checked_model(a, name) {
                let p = m.params;
                s.push_str(&format!(
                    "\n\nmass {}, leg {}, gravity {}; spring {}",
                    docs::quantity(p.mass(), Dim::MASS),
                    docs::quantity(p.leg(), Dim::LENGTH),
                    docs::quantity(p.gravity(), Dim::ACCELERATION),
                    m.spring.describe()
                ));
            }
        }
        Keyword::Gait | Keyword::Maneuver => {
            if let Some(m) = d
                .header
                .as_ref()
                .and_then(|(k, _)| docs::kind_meaning(&k.name))
            {
                s.push_str(&format!("\n\n{m}"));
            }
            if d.keyword == Keyword::Gait {
                match slow.and_then(|r| r.gait(name)).map(|g| &g.solved) {
                    Some(Ok(g)) => s.push_str(&format!(
                        "\n\nsolved: theta* = {}, phi* = {}, kc* = {}, kd* = {}; apex height {}, speed {}",
                        docs::angle(g.theta),
                        docs::angle(g.phi),
                        docs::quantity(g.kc, Dim::STIFFNESS),
                        docs::quantity(g.kd, Dim::STIFFNESS),
                        docs::quantity(g.apex_height, Dim::LENGTH),
                        docs::quantity(g.speed, Dim::SPEED),
                    )),
                    Some(Err(e)) => s.push_str(&format!("\n\nnot solved: {e}")),
                    None => s.push_str("\n\n(solved values appear once the spec checks and the gait is solved)"),
                }
            }
        }
        Keyword::Problem => {
            // The slow pass repeats condition 1 among its findings.
            if let Some(p) = slow.and_then(|r| r.problem(name)) {
                s.push_str(&format!("\n\n{}", p.details.join("  \n")));
            } else if let Some(p) = a.spec.as_ref().and_then(|sp| sp.problem(name)) {
                s.push_str(&format!("\n\n{}", p.condition_1.message));
            }
        }
    }
    s
}

fn field_hover(a: &Analysis, d: &Decl, field: &str, block: Option<&str>) -> String {
    let kind = d.header.as_ref().map(|(k, _)| k.name.as_str());
    let mut s = match block {
        Some(b) => format!("**`{b}` setting `{field}`**"),
        None => format!("**{} field `{field}`**", d.keyword.as_str()),
    };
    if let Some(m) = docs::field_meaning(field) {
        s.push_str(&format!(": {m}"));
    }
    if let Some(f) = docs::field_def(d.keyword.as_str(), kind, field) {
        s.push_str(&format!(
            "\n\n{}, {}, {}",
            f.dim,
            docs::rule_text(f.rule),
            if f.required { "required" } else { "optional" }
        ));
    } else if d.keyword == Keyword::Model
        && let Some((_, _, dim)) = docs::VARIABLES.iter().find(|(n, _, _)| *n == field)
    {
        s.push_str(&format!("\n\n{dim}"));
        if let Some(c) = model_consts(a, d) {
            let v = match field {
                "mass" => c[0],
                "leg" => c[1],
                _ => c[2],
            };
            s.push_str(&format!(" = {}", docs::quantity(v, *dim)));
        }
    }
    s
}

fn expr_hover(
    a: &Analysis,
    slow: Option<&SlowReport>,
    decl: Option<&Decl>,
    block: Option<&str>,
    e: &Expr,
) -> Option<String> {
    let problem = decl
        .filter(|d| d.keyword == Keyword::Problem)
        .and_then(|d| slow.and_then(|s| s.problem(&d.name.name)));
    match &e.kind {
        ExprKind::Number { value, unit } => Some(match unit {
            Some(u) => match unit_value(&u.factors) {
                Some((scale, dim)) => {
                    let si = value * scale;
                    let shown = if dim == Dim::NONE && u.text.contains("deg") {
                        docs::angle(si)
                    } else if dim == Dim::NONE {
                        format!("{} rad", docs::number(si))
                    } else {
                        docs::quantity(si, dim)
                    };
                    format!("`{} {}` = {shown}: {dim}", docs::number(*value), u.text)
                }
                None => format!("unit `{}` is not valid", u.text),
            },
            None => format!(
                "plain number {}: it takes the dimension its use needs",
                docs::number(*value)
            ),
        }),
        ExprKind::Name(n) => {
            if let (Some(b @ ("solver" | "integrator")), Some(d)) = (block, decl)
                && docs::settings_of(b).contains(&n.as_str())
            {
                return Some(field_hover(a, d, n, Some(b)));
            }
            if let Some(def) = a.symbols.at(e.span.start) {
                let sym = a.symbols.defs.get(def)?;
                return match sym.kind {
                    SymbolKind::Let => let_hover(a, def),
                    _ => a.decl_named(&sym.name).map(|d| decl_hover(a, slow, d)),
                };
            }
            if let Some((_, name, comps)) = CRITERIA_PRESETS.iter().find(|(_, w, _)| w == n) {
                let names: Vec<&str> = comps.iter().map(|c| c.name()).collect();
                return Some(format!(
                    "criteria preset `{name}`: the final apex's {} equal the reference's",
                    names.join(", ")
                ));
            }
            if let Some((field, word, m)) = docs::OPTIONS.iter().find(|(_, w, _)| w == n) {
                return Some(format!("`{field} = {word}`: {m}"));
            }
            if let Some((c, meaning, dim)) = docs::CONTROLS.iter().find(|(c, _, _)| c == n) {
                return Some(format!(
                    "control `{c}`: {meaning}, {dim} (`{c}[step]` in synergies, `{c}*` its reference value)"
                ));
            }
            let (name, meaning, dim) = docs::VARIABLES.iter().find(|(v, _, _)| v == n)?;
            let mut s = format!("`{name}`: {meaning}, {dim}");
            let value = match *name {
                "mass" | "leg" | "gravity" => {
                    decl.and_then(|d| model_consts(a, d)).map(|c| match *name {
                        "mass" => c[0],
                        "leg" => c[1],
                        _ => c[2],
                    })
                }
                "centre_x" => problem.and_then(|p| p.constant(Slot::Gait(GaitConst::CentreX))),
                "centre_y" => problem.and_then(|p| p.constant(Slot::Gait(GaitConst::CentreY))),
                "radius" => problem.and_then(|p| p.constant(Slot::Gait(GaitConst::Radius))),
                _ => None,
            };
            if let Some(v) = value {
                s.push_str(&format!(" = {}", docs::quantity(v, *dim)));
            }
            Some(s)
        }
        ExprKind::Reference(n) => {
            let slot = if n == "k" {
                Slot::Reference(Reference::K)
            } else {
                Slot::Reference(Reference::Control(control(n)?))
            };
            let (meaning, dim) = if n == "k" {
                (
                    "the spring parameter (the mean of kc* and kd*)",
                    Dim::STIFFNESS,
                )
            } else {
                docs::CONTROLS
                    .iter()
                    .find(|(c, _, _)| c == n)
                    .map(|(_, m, d)| (*m, *d))?
            };
            let mut s = format!("`{n}*`: reference value of {meaning}, {dim}");
            match problem.and_then(|p| p.constant(slot)) {
                Some(v) if dim == Dim::NONE => s.push_str(&format!(" = {}", docs::angle(v))),
                Some(v) => s.push_str(&format!(" = {}", docs::quantity(v, dim))),
                None => s.push_str(" (its value appears once the gait is solved)"),
            }
            Some(s)
        }
        ExprKind::Index { name, index } => {
            let (_, meaning, dim) = docs::CONTROLS.iter().find(|(c, _, _)| *c == name.name)?;
            Some(format!(
                "`{}[{index}]`: {meaning} at step {index} (step {} of the horizon), {dim}",
                name.name,
                index + 1
            ))
        }
        ExprKind::LoopIndex { name, var, offset } => {
            let (_, meaning, dim) = docs::CONTROLS.iter().find(|(c, _, _)| *c == name.name)?;
            let shift = match offset.cmp(&0) {
                std::cmp::Ordering::Equal => String::new(),
                std::cmp::Ordering::Greater => format!(" + {offset}"),
                std::cmp::Ordering::Less => format!(" - {}", -offset),
            };
            Some(format!(
                "`{}[{}{shift}]`: {meaning} at step {}{shift} of every pass of the loop over `{}`, {dim}",
                name.name, var.name, var.name, var.name
            ))
        }
        ExprKind::Call { func, .. } => docs::FUNCTIONS
            .iter()
            .find(|(f, _)| *f == func.name)
            .map(|(_, d)| format!("function {d}")),
        ExprKind::Neg(_) | ExprKind::Binary { .. } => None,
    }
}

fn control(name: &str) -> Option<Control> {
    slipc::check::resolve::control_by_name(name)
}

/// A `let` binding: as written, its dimension and (when constant) its SI value.
fn let_hover(a: &Analysis, def: usize) -> Option<String> {
    let sym = a.symbols.defs.get(def)?;
    let written = a.text.get(sym.full.clone())?.trim();
    let first_line = written.lines().next().unwrap_or(written);
    let mut s = format!("```slip\n{first_line}\n```");
    if let Some((expr, dim)) = lowered_let(a, def) {
        let dim_text = dim.map_or("a plain number".to_string(), |d| d.to_string());
        match expr.constant() {
            Some(v) => s.push_str(&format!(
                "\n\n{dim_text} = {}",
                docs::quantity(v, dim.unwrap_or(Dim::NONE))
            )),
            None => s.push_str(&format!("\n\n{dim_text}: `{expr}`")),
        }
    }
    Some(s)
}

/// A `let` lowered by the checker's own lowering in the scope it is written in.
fn lowered_let(
    a: &Analysis,
    def: usize,
) -> Option<(slipc::expr::Expr, slipc::check::resolve::DimOf)> {
    let sym = a.symbols.defs.get(def)?;
    let mut ignored = Vec::new();
    let mut globals: Vec<Binding> = Vec::new();
    let lower = |errors: &mut Vec<_>, e: &Expr, scope: &Scope| Lowerer { errors }.lower(e, scope);
    for item in &a.ast.items {
        let Item::Let(l) = item else { continue };
        let scope = Scope {
            locals: &[],
            globals: &globals,
            model: None,
            place: Place::Constant,
        };
        let lowered = lower(&mut ignored, &l.value, &scope);
        if sym.scope.is_none() && l.name.span == sym.span {
            return lowered;
        }
        if let Some((expr, dim)) = lowered {
            globals.push(Binding {
                name: l.name.name.clone(),
                expr,
                dim,
            });
        }
    }
    let Some(Item::Decl(d)) = a.ast.items.get(sym.scope?) else {
        return None;
    };
    let model = model_consts(a, d);
    let chart = Chart::Angles.controls();
    let controls = Controls {
        horizon: 1000,
        chart: &chart,
        chart_name: "angles",
        free: &chart,
    };
    let place = match d.keyword {
        Keyword::Model => Place::Spring,
        Keyword::Problem => Place::ProblemLet {
            has_centre: true,
            controls,
        },
        _ => Place::Constant,
    };
    let mut locals: Vec<Binding> = Vec::new();
    for st in &d.body {
        let Stmt::Let(l) = st else { continue };
        let scope = Scope {
            locals: &locals,
            globals: &globals,
            model,
            place,
        };
        let lowered = lower(&mut ignored, &l.value, &scope);
        if l.name.span == sym.span {
            return lowered;
        }
        if let Some((expr, dim)) = lowered {
            locals.push(Binding {
                name: l.name.name.clone(),
                expr,
                dim,
            });
        }
    }
    None
}

// ---------------------------------------------------------------------- completion

/// Where the cursor is, read from the text itself (the item being typed rarely parses).
#[derive(Debug, PartialEq)]
struct Context {
    /// The headers of the open blocks, outermost first: `gait running = fit sprinter`,
    /// `correct`.
    open: Vec<String>,
    /// The current line up to the cursor.
    line: String,
}

fn context(text: &str, at: usize) -> Context {
    let at = floor(text, at.min(text.len()));
    let before = &text[..at];
    let mut open: Vec<String> = Vec::new();
    let mut segment = String::new();
    let mut comment = false;
    // One pass over the text before the cursor.
    for c in before.chars() {
        match c {
            '\n' => {
                comment = false;
                segment.clear();
            }
            _ if comment => {}
            '#' => comment = true,
            '{' => {
                open.push(segment.trim().to_string());
                segment.clear();
            }
            '}' => {
                open.pop();
                segment.clear();
            }
            ';' => segment.clear(),
            c => segment.push(c),
        }
    }
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line = before[line_start..].to_string();
    Context { open, line }
}

fn floor(s: &str, mut at: usize) -> usize {
    // At most 3 steps back: a UTF-8 character is at most 4 bytes.
    while at > 0 && !s.is_char_boundary(at) {
        at -= 1;
    }
    at
}

fn item(label: &str, kind: CompletionItemKind, detail: Option<String>) -> CompletionItem {
    CompletionItem {
        label: label.to_string(),
        kind: Some(kind),
        detail,
        ..Default::default()
    }
}

fn names_of(a: &Analysis, kinds: &[SymbolKind]) -> Vec<CompletionItem> {
    a.symbols
        .defs
        .iter()
        .filter(|d| kinds.contains(&d.kind) && d.scope.is_none())
        .map(|d| {
            item(
                &d.name,
                CompletionItemKind::REFERENCE,
                Some(d.kind.word().into()),
            )
        })
        .collect()
}

/// Completion at `at`: field names per declaration kind, gait and maneuver kinds, criteria
/// presets, charts, controls, names of declarations and bindings, functions.
pub fn completion(a: &Analysis, at: usize) -> Vec<CompletionItem> {
    let cx = context(&a.text, at);
    let line = cx.line.trim_start();
    let words: Vec<&str> = line
        .split(|c: char| c.is_whitespace() || c == '=')
        .filter(|w| !w.is_empty())
        .collect();
    let typing = !line.ends_with(|c: char| c.is_whitespace() || c == '=');
    // The words before the one being typed.
    let done = if typing && !words.is_empty() {
        &words[..words.len() - 1]
    } else {
        &words[..]
    };
    let has_eq = line.contains('=');
    let mut out = Vec::new();
    match cx.open.len() {
        0 => {
            let kw = done.first().copied();
            match (kw, done.len(), has_eq) {
                (Some("gait"), 2, true) => {
                    for d in GAIT_KINDS {
                        out.push(item(
                            d.keyword,
                            CompletionItemKind::ENUM_MEMBER,
                            docs::kind_meaning(d.keyword).map(str::to_string),
                        ));
                    }
                }
                (Some("maneuver"), 2, true) => {
                    for d in MANEUVER_KINDS {
                        out.push(item(
                            d.keyword,
                            CompletionItemKind::ENUM_MEMBER,
                            docs::kind_meaning(d.keyword).map(str::to_string),
                        ));
                    }
                }
                (Some("gait"), 3, true) => out = names_of(a, &[SymbolKind::Model]),
                (Some("maneuver"), 3, true) => out = names_of(a, &[SymbolKind::Gait]),
                (None, _, false) => {
                    for k in ["model", "gait", "maneuver", "problem", "let"] {
                        out.push(item(k, CompletionItemKind::KEYWORD, None));
                    }
                }
                _ => {}
            }
        }
        _ => {
            let head: Vec<&str> = cx
                .open
                .first()
                .map_or("", String::as_str)
                .split(|c: char| c.is_whitespace() || c == '=')
                .filter(|w| !w.is_empty())
                .collect();
            let keyword = head.first().copied().unwrap_or("");
            let kind = head.get(2).copied();
            let inner = cx.open.get(1).map(|s| s.trim());
            match inner {
                None if !has_eq && done.is_empty() => {
                    for f in docs::fields_of(keyword, kind) {
                        out.push(item(
                            f,
                            CompletionItemKind::FIELD,
                            docs::field_meaning(f).map(str::to_string),
                        ));
                    }
                    if keyword != "problem" {
                        out.push(item("let", CompletionItemKind::KEYWORD, None));
                    }
                }
                None => {
                    let field = done.first().copied().unwrap_or("");
                    out = values(a, keyword, field, at);
                }
                Some(b @ ("solver" | "integrator")) if !has_eq => {
                    for s in docs::settings_of(b) {
                        out.push(item(
                            s,
                            CompletionItemKind::PROPERTY,
                            docs::field_meaning(s).map(str::to_string),
                        ));
                    }
                }
                Some(b) => out = expressions(a, at, b == "synergies"),
            }
        }
    }
    out
}

/// Values of a field: names of the right sort, option words, or expressions.
fn values(a: &Analysis, keyword: &str, field: &str, at: usize) -> Vec<CompletionItem> {
    let words = |list: &mut Vec<CompletionItem>, ws: &[(&str, Option<String>)]| {
        for (w, d) in ws {
            list.push(item(w, CompletionItemKind::ENUM_MEMBER, d.clone()));
        }
    };
    let mut out = Vec::new();
    match (keyword, field) {
        ("problem", "gait") => out = names_of(a, &[SymbolKind::Gait, SymbolKind::Maneuver]),
        ("problem", "correct") => {
            for (_, name, comps) in CRITERIA_PRESETS {
                let c: Vec<&str> = comps.iter().map(|c| c.name()).collect();
                words(
                    &mut out,
                    &[(name, Some(format!("preset: {}", c.join(", "))))],
                );
            }
        }
        ("problem", "chart") | ("model", "spring") => {
            for (f, w, m) in docs::OPTIONS {
                if *f == field {
                    words(&mut out, &[(w, Some(m.to_string()))]);
                }
            }
        }
        ("problem", "free" | "hold") => {
            let chart = problem_chart(a, at);
            for c in chart.controls() {
                let meaning = docs::CONTROLS.iter().find(|(n, _, _)| *n == c.name());
                words(
                    &mut out,
                    &[(c.name(), meaning.map(|(_, m, _)| m.to_string()))],
                );
            }
        }
        _ => out = expressions(a, at, false),
    }
    out
}

/// The chart of the problem at `at`, as the checker resolved it (angles if unknown).
fn problem_chart(a: &Analysis, at: usize) -> Chart {
    a.decl_at(at)
        .and_then(|(_, d)| a.spec.as_ref()?.problem(&d.name.name))
        .map_or(Chart::Angles, |p| p.chart)
}

/// Names an expression may use: bindings in reach, model constants, the final apex,
/// controls (with `[` for synergies) and reference values, functions.
fn expressions(a: &Analysis, at: usize, synergy: bool) -> Vec<CompletionItem> {
    let scope = a.decl_at(at).map(|(i, _)| i);
    let mut out: Vec<CompletionItem> = a
        .symbols
        .defs
        .iter()
        .filter(|d| d.kind == SymbolKind::Let && (d.scope.is_none() || d.scope == scope))
        .map(|d| item(&d.name, CompletionItemKind::VARIABLE, Some("let".into())))
        .collect();
    for (n, m, d) in docs::VARIABLES {
        out.push(item(
            n,
            CompletionItemKind::VARIABLE,
            Some(format!("{m}, {d}")),
        ));
    }
    for (n, m, d) in docs::CONTROLS {
        if synergy {
            let mut it = item(
                n,
                CompletionItemKind::VARIABLE,
                Some(format!("{m} at a step, {d}")),
            );
            it.insert_text = Some(format!("{n}[0]"));
            out.push(it);
        }
        out.push(item(
            &format!("{n}*"),
            CompletionItemKind::CONSTANT,
            Some(format!("reference {m}")),
        ));
    }
    out.push(item(
        "k*",
        CompletionItemKind::CONSTANT,
        Some("reference spring parameter".into()),
    ));
    for (f, d) in docs::FUNCTIONS {
        out.push(item(f, CompletionItemKind::FUNCTION, Some(d.to_string())));
    }
    out
}

/// The byte offset of a position in the analysed text.
pub fn offset(a: &Analysis, p: Position) -> usize {
    a.index.offset(&a.text, p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn context_reads_open_blocks_and_skips_comments() {
        let t = "gait g = fit m { # {\n  contact_time = 1 s\n}\nproblem p {\n  correct {\n    z";
        let cx = context(t, t.len());
        assert_eq!(
            cx.open,
            vec!["problem p".to_string(), "correct".to_string()]
        );
        assert_eq!(cx.line, "    z");
    }
}
