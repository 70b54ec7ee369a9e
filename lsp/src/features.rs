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
use slipc::check::resolve::MODEL_CONSTS;
use slipc::check::symbols::{DefKind, Meaning, NameKind, PlaceRecord, is_reserved};
use slipc::check::units::{Dim, unit_value};
use slipc::check::{CRITERIA_PRESETS, Chart, GAIT_KINDS, MANEUVER_KINDS, Spec};
use slipc::diag::Span;
use slipc::expr::{Control, GaitConst, Reference, Slot};
use slipc::model::SpringLaw;
use slipc::syntax::ast::{Ast, Decl, Expr, ExprKind, Item, Keyword, Stmt};

use crate::analysis::{Analysis, Node};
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
/// "pending" only while the slow pass of this text runs (`running`); a problem it did not
/// check (one with errors) says so.
pub fn code_lenses(a: &Analysis, slow: Option<&SlowReport>, running: bool) -> Vec<lsp::CodeLens> {
    let mut out = Vec::new();
    for item in &a.ast.items {
        let Item::Decl(d) = item else { continue };
        if d.keyword != Keyword::Problem {
            continue;
        }
        let title = match slow.and_then(|s| s.problem(&d.name.name)) {
            Some(p) if p.holds => format!("✓ {}", p.summary),
            Some(p) => format!("✗ {}", p.summary),
            None if running => {
                "conditions: pending (the gait and the conditions are being checked)".to_string()
            }
            None => "conditions: not checked (this problem, or what it stands on, has errors)"
                .to_string(),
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

/// What the checker resolved the name at `at` to: a declaration, binding, parameter or loop
/// variable; for `mass`, `leg` and `gravity`, the field of the model in reach. A name the
/// checker did not resolve (a forward reference, E0201) has no definition.
pub fn definition(a: &Analysis, uri: &Url, at: usize) -> Option<Location> {
    let span = match a.symbols.symbol_at(at) {
        Some(def) => a.symbols.defs.get(def)?.span.clone(),
        None => model_constant(a, at).or_else(|| phase_named_at(a, at))?,
    };
    Some(Location::new(uri.clone(), a.index.range(&a.text, &span)))
}

/// The phase block an event's `from = PHASE` or `to = PHASE` at `at` names.
fn phase_named_at(a: &Analysis, at: usize) -> Option<Span> {
    let Some(Node::Expr {
        decl: Some(d),
        block: Some(_),
        expr,
    }) = a.node_at(at)
    else {
        return None;
    };
    let ExprKind::Name(n) = &expr.kind else {
        return None;
    };
    d.body.iter().find_map(|s| match s {
        Stmt::Block {
            word: Some(w),
            name,
            ..
        } if w.name == "phase" && &name.name == n => Some(name.span.clone()),
        _ => None,
    })
}

/// The model field a `mass`, `leg` or `gravity` at `at` was resolved to.
fn model_constant(a: &Analysis, at: usize) -> Option<Span> {
    let u = a.symbols.use_at(at)?;
    let Meaning::ModelConstant(i) = u.meaning else {
        return None;
    };
    let field = MODEL_CONSTS.get(i)?.0;
    let item = a.symbols.item_at(u.span.start)?;
    let model = a.symbols.defs.get(a.symbols.model_of(item)?)?;
    let decl = a.decl_at_name(&model.span)?;
    decl.body.iter().find_map(|s| match s {
        Stmt::Field { name, .. } if name.name == field => Some(name.span.clone()),
        _ => None,
    })
}

pub fn references(a: &Analysis, uri: &Url, at: usize, declaration: bool) -> Vec<Location> {
    let Some(def) = a.symbols.symbol_at(at) else {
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
    let def = a.symbols.symbol_at(at)?;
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
    #[error(
        "nothing to rename here: put the cursor on a declaration, `let`, parameter or loop variable"
    )]
    NoSymbol,
    #[error("`{0}` is not a name: use letters, digits and `_`, starting with a letter or `_`")]
    NotAName(String),
    #[error("`{0}` is a keyword")]
    Keyword(String),
    #[error("`{new}` is a built-in name: `slipc check` would say {code}: {message}")]
    Reserved {
        new: String,
        code: String,
        message: String,
    },
    #[error("renaming to `{new}` would make `slipc check` say {code}: {message}")]
    Refused {
        new: String,
        code: String,
        message: String,
    },
    #[error("renaming to `{new}` would change what `{name}` at line {line} means")]
    Captured {
        new: String,
        name: String,
        line: usize,
    },
    #[error(
        "`{velocity}` is the velocity of position `{position}`, named after it: a new name for it ends in `{suffix}` too (`{position}` is renamed with it), not `{new}`"
    )]
    Velocity {
        new: String,
        velocity: String,
        position: String,
        suffix: String,
    },
    #[error(
        "`{name}` at line {line} was not read by the checker (the errors before it stop it): fix them, then rename"
    )]
    Unread { name: String, line: usize },
}

const KEYWORDS: [&str; 7] = ["model", "gait", "maneuver", "problem", "let", "for", "in"];

/// Rename the definition at `at` and every use the checker resolved to it, if the checker
/// agrees: the renamed text must not gain a diagnostic, and every name must keep its meaning
/// (no use captured by another binding, no unresolved name captured by this one).
pub fn rename(a: &Analysis, uri: &Url, at: usize, new: &str) -> Result<WorkspaceEdit, RenameError> {
    let def = a.symbols.symbol_at(at).ok_or(RenameError::NoSymbol)?;
    let is_ident = new
        .chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && new.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if !is_ident {
        return Err(RenameError::NotAName(new.to_string()));
    }
    if KEYWORDS.contains(&new) {
        return Err(RenameError::Keyword(new.to_string()));
    }
    let old = a.symbols.defs.get(def).ok_or(RenameError::NoSymbol)?;
    let line = |at: usize| a.index.position(&a.text, at).line as usize + 1;
    if let Some(span) = unread(a, def) {
        return Err(RenameError::Unread {
            name: old.name.clone(),
            line: line(span.start),
        });
    }
    // A position's velocity is named after it (`z`, `zd`): renaming either renames both, so
    // a rename at a velocity keeps its suffix.
    let at_name = a
        .symbols
        .use_at(at)
        .filter(|u| u.meaning == Meaning::Def(def))
        .map_or(old.name.as_str(), |u| u.name.as_str());
    let base = match at_name.strip_prefix(old.name.as_str()) {
        Some("") | None => new.to_string(),
        Some(suffix) => match new.strip_suffix(suffix) {
            Some(b) if !b.is_empty() => b.to_string(),
            _ => {
                return Err(RenameError::Velocity {
                    new: new.to_string(),
                    velocity: at_name.to_string(),
                    position: old.name.clone(),
                    suffix: suffix.to_string(),
                });
            }
        },
    };
    let mut spans = a.symbols.occurrences(def);
    spans.sort_by_key(|s| s.start);
    // Each occurrence as written, its name part renamed.
    let texts: Vec<String> = spans
        .iter()
        .map(|s| {
            let written = a.text.get(s.clone()).unwrap_or("");
            let rest = written.strip_prefix(old.name.as_str()).unwrap_or("");
            format!("{base}{rest}")
        })
        .collect();
    let renamed = splice(&a.text, &spans, &texts);
    let new = base.as_str();
    let shift = |p: usize| {
        let before = spans.iter().filter(|s| s.end <= p).count() as isize;
        let delta = new.len() as isize - old.name.len() as isize;
        (p as isize + before * delta) as usize
    };
    let b = Analysis::new(renamed);
    // The checker's verdict: no code may be reported more often than before.
    let count = |ds: &[slipc::diag::Diagnostic], code: slipc::diag::Code| {
        ds.iter().filter(|d| d.code == code).count()
    };
    if let Some(d) = b
        .diagnostics
        .iter()
        .find(|d| count(&b.diagnostics, d.code) > count(&a.diagnostics, d.code))
    {
        let (code, message) = (d.code.as_str().to_string(), d.message.clone());
        return Err(
            if d.code == slipc::diag::Code::Duplicate && is_reserved(new) {
                RenameError::Reserved {
                    new: new.to_string(),
                    code,
                    message,
                }
            } else {
                RenameError::Refused {
                    new: new.to_string(),
                    code,
                    message,
                }
            },
        );
    }
    // Every name keeps its meaning: the same uses, resolved to the same definitions.
    let meaning = |s: &slipc::check::symbols::Symbols, m: Meaning| match m {
        Meaning::Def(d) => s.defs.get(d).map(|d| (d.span.start, 0)),
        Meaning::ModelConstant(i) => Some((i, 1)),
        _ => Some((0, 2)),
    };
    for u in &a.symbols.uses {
        let was = meaning(&a.symbols, u.meaning)
            .map(|(p, k)| if k == 0 { (shift(p), k) } else { (p, k) });
        let now = b
            .symbols
            .use_at(shift(u.span.start))
            .and_then(|v| meaning(&b.symbols, v.meaning));
        if was != now {
            return Err(RenameError::Captured {
                new: new.to_string(),
                name: u.name.clone(),
                line: line(u.span.start),
            });
        }
    }
    if let Some(u) =
        b.symbols.uses.iter().find(|v| {
            texts.contains(&v.name) && !spans.iter().any(|s| shift(s.start) == v.span.start)
        })
    {
        return Err(RenameError::Captured {
            new: new.to_string(),
            name: new.to_string(),
            line: b.index.position(&b.text, u.span.start).line as usize + 1,
        });
    }
    let edits = spans
        .iter()
        .zip(&texts)
        .map(|(s, t)| TextEdit::new(a.index.range(&a.text, s), t.clone()))
        .collect();
    Ok(WorkspaceEdit {
        changes: Some(HashMap::from([(uri.clone(), edits)])),
        ..Default::default()
    })
}

/// A name spelled like `def` where the checker could have read it but did not: it neither
/// resolved it nor reported anything there (the expression was never lowered, e.g. in a
/// problem whose gait has errors). A rename would leave it behind.
fn unread(a: &Analysis, def: usize) -> Option<Span> {
    let d = a.symbols.defs.get(def)?;
    let region = match d.item {
        Some(item) => a.symbols.defs.get(item)?.full.clone(),
        None => 0..a.text.len(),
    };
    let reported = |s: &Span| {
        a.diagnostics
            .iter()
            .any(|x| x.span.start <= s.start && s.end <= x.span.end)
    };
    names_in_tree(a)
        .into_iter()
        .find(|(n, s)| {
            n == &d.name
                && region.start <= s.start
                && s.end <= region.end
                && a.symbols.use_at(s.start).is_none_or(|u| u.span != *s)
                && a.symbols.def_with_span(s).is_none()
                && !reported(s)
        })
        .map(|(_, s)| s)
}

/// Every name written in an expression (or as a loop index) of the tree, with its span.
fn names_in_tree(a: &Analysis) -> Vec<(String, Span)> {
    let mut exprs: Vec<&Expr> = Vec::new();
    for item in &a.ast.items {
        match item {
            Item::Let(l) => exprs.push(&l.value),
            Item::Decl(d) => {
                for st in &d.body {
                    match st {
                        Stmt::Let(l) => exprs.push(&l.value),
                        // Every value, bare words included (`correct = path`): a binding
                        // spelled like one is never read there, so a rename of it is
                        // refused rather than guessed.
                        Stmt::Field { values, .. } => exprs.extend(values.iter()),
                        Stmt::Block { entries, .. } => {
                            exprs.extend(entries.iter().flat_map(|e| e.sides.iter()));
                        }
                    }
                }
            }
        }
    }
    let mut out = Vec::new();
    for e in exprs {
        for leaf in e.leaves() {
            match &leaf.kind {
                ExprKind::Name(n) => out.push((n.clone(), leaf.span.clone())),
                ExprKind::LoopIndex { var, .. } => out.push((var.name.clone(), var.span.clone())),
                _ => {}
            }
        }
    }
    out
}

/// `text` with every span (sorted, disjoint) replaced by its text of `new`.
fn splice(text: &str, spans: &[Span], new: &[String]) -> String {
    let mut out = String::with_capacity(text.len());
    let mut at = 0;
    for (s, n) in spans.iter().zip(new) {
        out.push_str(text.get(at..s.start).unwrap_or(""));
        out.push_str(n);
        at = s.end;
    }
    out.push_str(text.get(at..).unwrap_or(""));
    out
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
                        Stmt::Field {
                            word, name, span, ..
                        }
                        | Stmt::Block {
                            word, name, span, ..
                        } => symbol(
                            a,
                            &name.name,
                            word.as_ref().map(|w| w.name.clone()),
                            word.as_ref()
                                .map_or(lsp::SymbolKind::FIELD, |w| word_symbol(&w.name)),
                            span,
                            &name.span,
                            Vec::new(),
                        ),
                    })
                    .collect();
                let (kind, detail) = match d.keyword {
                    Keyword::Model if declared_model(d) => {
                        (lsp::SymbolKind::CLASS, "declared model".to_string())
                    }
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

/// The outline's kind of a declared model's statement, by its word: phases, events and the
/// section stand out from the names.
fn word_symbol(word: &str) -> lsp::SymbolKind {
    match word {
        "phase" => lsp::SymbolKind::NAMESPACE,
        "event" | "section" => lsp::SymbolKind::EVENT,
        "parameter" => lsp::SymbolKind::CONSTANT,
        "control" => lsp::SymbolKind::TYPE_PARAMETER,
        "margin" => lsp::SymbolKind::PROPERTY,
        _ => lsp::SymbolKind::VARIABLE,
    }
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
            let def = a.symbols.defs.get(a.symbols.symbol_at(base.span.start)?)?;
            let d = a.decl_at_name(&def.span)?;
            Some((decl_hover(a, slow, d), base.span.clone()))
        }
        Node::Field { decl, name } => {
            Some((field_hover(a, decl, &name.name, None), name.span.clone()))
        }
        Node::Word(w) => Some((
            format!("**`{}`**: {}", w.name, docs::word_meaning(&w.name)?),
            w.span.clone(),
        )),
        Node::Declared { decl, word, name } => {
            let text = match a.symbols.def_with_span(&name.span) {
                Some(def) => declared_hover(a, def, &name.name)?,
                // A margin is a name of the model's report, not of its expressions.
                None if word.name == "margin" => format!(
                    "margin `{}` of `{}`: {}",
                    name.name,
                    decl.name.name,
                    docs::word_meaning("margin")?
                ),
                None => format!(
                    "{} `{}` (not declared: see the errors)",
                    word.name, name.name
                ),
            };
            Some((text, name.span.clone()))
        }
        Node::BlockName { decl, word, name } => {
            let mut text = format!(
                "{} `{}` of `{}`: {}",
                word.name,
                name.name,
                decl.name.name,
                docs::word_meaning(&word.name)?
            );
            if word.name == "phase" {
                let into = events_into(decl, &name.name);
                if !into.is_empty() {
                    text.push_str(&format!("\n\nentered by {}", into.join(", ")));
                }
            }
            Some((text, name.span.clone()))
        }
        Node::Setting(e) => {
            let ExprKind::Name(n) = &e.kind else {
                return None;
            };
            Some((
                format!("**`{n}`**: {}", docs::setting_meaning(n)?),
                e.span.clone(),
            ))
        }
        Node::Label(l) => Some((
            format!(
                "criterion `{}`: its target is its value at the reference final apex",
                l.name
            ),
            l.span.clone(),
        )),
        Node::LetName(n) => {
            let def = a.symbols.def_with_span(&n.span)?;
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
        Keyword::Model if declared_model(d) => {
            s.push_str(" (declared)");
            if let Some(m) = checked_hybrid(a, name) {
                let names = |kinds: &[slipc::hybrid::VarKind]| -> String {
                    let v: Vec<String> = m
                        .vars
                        .iter()
                        .filter(|v| kinds.contains(&v.kind))
                        .map(|v| format!("`{}`", v.name))
                        .collect();
                    if v.is_empty() {
                        "none".into()
                    } else {
                        v.join(", ")
                    }
                };
                use slipc::hybrid::VarKind as K;
                let coords: Vec<String> = m
                    .coords
                    .iter()
                    .filter_map(|&i| m.vars.get(i))
                    .map(|v| format!("`{}`", v.name))
                    .collect();
                let phases: Vec<String> =
                    m.phases.iter().map(|p| format!("`{}`", p.name)).collect();
                let section = m
                    .events
                    .iter()
                    .find(|e| e.to == slipc::hybrid::Target::Section)
                    .map_or(String::new(), |e| format!("`{}`", e.name));
                s.push_str(&format!(
                    "\n\nstates {}; discrete {}; controls {}\n\nphases {}; section {section}, coordinates {}",
                    names(&[K::Position, K::Velocity, K::State]),
                    names(&[K::Discrete]),
                    names(&[K::Control]),
                    phases.join(", "),
                    coords.join(", "),
                ));
            } else {
                s.push_str("\n\n(its summary appears once the model checks)");
            }
        }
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
        && MODEL_CONSTS.iter().any(|(n, _)| *n == field)
        && let Some(dim) = docs::dim_of(field)
    {
        s.push_str(&format!("\n\n{dim}"));
        if let Some(c) = model_consts(a, d) {
            let v = match field {
                "mass" => c[0],
                "leg" => c[1],
                _ => c[2],
            };
            s.push_str(&format!(" = {}", docs::quantity(v, dim)));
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
            // What the checker resolved this name to; a name it did not resolve here (a
            // forward reference, a name out of its place) is described by the docs only.
            let used = a.symbols.use_at(e.span.start).filter(|u| u.span == e.span);
            if let Some(Meaning::Def(def)) = used.map(|u| u.meaning) {
                let sym = a.symbols.defs.get(def)?;
                return match sym.kind {
                    DefKind::Item(_) => a.decl_at_name(&sym.span).map(|d| decl_hover(a, slow, d)),
                    DefKind::Declared => declared_hover(a, def, n),
                    _ => let_hover(a, def),
                };
            }
            if used.is_none()
                && a.symbols
                    .defs
                    .iter()
                    .any(|d| &d.name == n && !matches!(d.kind, DefKind::Item(_)))
                && a.diagnostics.iter().any(|d| d.span == e.span)
            {
                // Defined in the text, but not where the checker looked (E0201).
                return None;
            }
            // `ground` in a declared model's equations: the step's ground height.
            if let Some(d) = decl
                && declared_model(d)
                && used.is_some_and(|u| u.meaning == Meaning::Ground)
            {
                return Some(format!(
                    "`ground` of `{}`: the height of this step's ground (m, from the reference's flat ground at 0), constant over the step and 0 on the gait; a perturbation `ground[j]=…`, a slice axis `ground[j]` or `simulate --terrain` sets it (docs/models.md, \"The ground\")",
                    d.name.name
                ));
            }
            // `direction = down`, `from = flight` in a declared model's event.
            if let Some(d) = decl
                && declared_model(d)
            {
                if let Some(m) = docs::DIRECTIONS
                    .contains(&n.as_str())
                    .then(|| docs::setting_meaning(n))
                    .flatten()
                {
                    return Some(format!("direction `{n}`: {m}"));
                }
                // `margin NAME = …` in a phase: the margin it declares.
                let margin = d.body.iter().any(|s| match s {
                    Stmt::Block { entries, .. } => entries.iter().any(|x| {
                        x.word.as_ref().is_some_and(|w| w.name == "margin")
                            && x.sides.first().is_some_and(|l| l.span == e.span)
                    }),
                    _ => false,
                });
                if margin {
                    return Some(format!(
                        "margin `{n}` of phase `{}`: {}",
                        block.unwrap_or(""),
                        docs::word_meaning("margin")?
                    ));
                }
                if let Some(Stmt::Block { word: Some(w), .. }) = d.body.iter().find(|s| {
                    matches!(s, Stmt::Block { word: Some(w), name, .. } if w.name == "phase" && &name.name == n)
                }) {
                    let into = events_into(d, n);
                    return Some(format!(
                        "{} `{n}` of `{}`{}",
                        w.name,
                        d.name.name,
                        if into.is_empty() {
                            String::new()
                        } else {
                            format!(", entered by {}", into.join(", "))
                        }
                    ));
                }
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
            if let (Some(meaning), Some(dim)) = (docs::control_meaning(n), docs::dim_of(n)) {
                return Some(format!(
                    "control `{n}`: {meaning}, {dim} (`{n}[step]` in synergies, `{n}*` its reference value)"
                ));
            }
            let meaning = docs::variable_meaning(n)?;
            let dim = docs::dim_of(n)?;
            let name = n.as_str();
            let mut s = format!("`{name}`: {meaning}, {dim}");
            let value = match name {
                "mass" | "leg" | "gravity" => {
                    decl.and_then(|d| model_consts(a, d)).map(|c| match name {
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
                s.push_str(&format!(" = {}", docs::quantity(v, dim)));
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
                (docs::control_meaning(n)?, docs::dim_of(n)?)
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
            let (meaning, dim) = (
                docs::control_meaning(&name.name)?,
                docs::dim_of(&name.name)?,
            );
            Some(format!(
                "`{}[{index}]`: {meaning} at step {index} (step {} of the horizon), {dim}",
                name.name,
                index + 1
            ))
        }
        ExprKind::LoopIndex { name, var, offset } => {
            let (meaning, dim) = (
                docs::control_meaning(&name.name)?,
                docs::dim_of(&name.name)?,
            );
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

/// Whether a model declares its dynamics: any statement has a word (the parser keeps the
/// words; the checker reads such a model as a declared one).
pub fn declared_model(d: &Decl) -> bool {
    d.keyword == Keyword::Model
        && d.body.iter().any(|s| match s {
            Stmt::Field { word, .. } | Stmt::Block { word, .. } => word.is_some(),
            Stmt::Let(_) => false,
        })
}

/// The events (and the section) of a declared model whose `to` is the phase `phase`, as
/// written.
fn events_into(d: &Decl, phase: &str) -> Vec<String> {
    let mut out = Vec::new();
    for s in &d.body {
        let Stmt::Block {
            word: Some(w),
            name,
            entries,
            ..
        } = s
        else {
            continue;
        };
        if w.name == "phase" {
            continue;
        }
        let to = entries.iter().any(|e| {
            e.word.is_none()
                && matches!(e.sides.as_slice(), [k, v]
                    if matches!(&k.kind, ExprKind::Name(k) if k == "to")
                    && matches!(&v.kind, ExprKind::Name(v) if v == phase))
        });
        if to {
            out.push(format!("{} `{}`", w.name, name.name));
        }
    }
    out
}

/// The compiled declared model named `name`: the spec's, or the model checked on its own
/// (with the top-level lets) when another item has errors.
fn checked_hybrid(a: &Analysis, name: &str) -> Option<slipc::hybrid::Model> {
    if let Some(m) = a.spec.as_ref().and_then(|s| s.hybrid(name)) {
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
    spec.hybrid(name).cloned()
}

/// What a name of a declared model's statement is, the name `as_name` (a position's own or
/// its velocity's): its word, unit and declared (or reference) value, from the checker's
/// bindings and the compiled model.
fn declared_hover(a: &Analysis, def: usize, as_name: &str) -> Option<String> {
    let sym = a.symbols.defs.get(def)?;
    let (word, values) = a.declared_stmt(def)?;
    let bindings = a.symbols.bindings_of(def);
    let dim = bindings
        .iter()
        .find(|b| b.name == as_name)
        .and_then(|b| b.value.1)
        .or_else(|| sym.value.as_ref().and_then(|v| v.1));
    let angle = values
        .first()
        .and_then(|v| a.text.get(v.span.clone()))
        .is_some_and(|t| t.contains("rad") || t.contains("deg"));
    let unit = dim.map(|d| match docs::si_unit(d) {
        u if u.is_empty() && angle => "rad".to_string(),
        u if u.is_empty() => "a plain number".to_string(),
        u => u,
    });
    let in_unit = unit.map(|u| format!(" ({u})")).unwrap_or_default();
    let model = sym
        .item
        .and_then(|i| a.symbols.defs.get(i))
        .and_then(|m| checked_hybrid(a, &m.name));
    // The value the compiled model holds for a state or control.
    let compiled = model.as_ref().and_then(|m| {
        let i = m.vars.iter().position(|v| v.name == as_name)?;
        let n = m.n_cont + m.n_disc;
        if i < n {
            m.reference.get(i).copied()
        } else {
            m.controls.get(i - n).copied()
        }
    });
    let shown = |v: f64| match dim {
        Some(d) if d == Dim::NONE && angle => docs::angle(v),
        Some(d) => docs::quantity(v, d),
        None => docs::number(v),
    };
    let value = |prefix: &str| {
        compiled
            .map(|v| format!(", {prefix} {}", shown(v)))
            .unwrap_or_default()
    };
    let name = &sym.name;
    let mut s = match word {
        "parameter" => {
            let v = sym.value.as_ref().and_then(|(e, _)| e.constant());
            match v {
                Some(v) => format!("parameter `{name}` = {}", shown(v)),
                None => format!("parameter `{name}`{in_unit}"),
            }
        }
        "position" if as_name != name => {
            format!(
                "velocity `{as_name}` of position `{name}`{in_unit}{}",
                value("declared")
            )
        }
        "position" => {
            let mut s = format!("position `{name}`{in_unit}{}", value("declared"));
            if let Some(v) = bindings.iter().find(|b| b.name != *name) {
                s.push_str(&format!("; its velocity is `{}`", v.name));
            }
            s
        }
        "state" => format!("state `{name}`{in_unit}{}", value("declared")),
        "discrete" => format!("discrete state `{name}`{in_unit}{}", value("declared")),
        "control" => format!("control `{name}`{in_unit}{}", value("reference")),
        other => format!("{other} `{name}`{in_unit}"),
    };
    let velocity = word == "position" && as_name != name;
    match docs::word_meaning(word) {
        Some(_) if velocity => {
            s.push_str(&format!("\n\nits rate is the `accel {name}` of each phase"))
        }
        Some(m) => s.push_str(&format!("\n\n{word}: {m}")),
        None => {}
    }
    if let Some(code) = sym.refused {
        s.push_str(&format!(
            "\n\nnot bound: the checker refuses this name ({})",
            code.as_str()
        ));
    }
    Some(s)
}

/// A `let` binding (or `fit` parameter, or loop variable): as written, and the value the
/// checker bound it to (its dimension, and its SI value when constant).
fn let_hover(a: &Analysis, def: usize) -> Option<String> {
    let sym = a.symbols.defs.get(def)?;
    let written = a.text.get(sym.full.clone())?.trim();
    let first_line = written.lines().next().unwrap_or(written);
    let mut s = format!("```slip\n{first_line}\n```");
    match sym.kind {
        DefKind::LoopVar => {
            s.push_str(&format!(
                "\n\nthe loop's step: `{}` runs over the steps of the range",
                sym.name
            ));
        }
        DefKind::Param => s.push_str("\n\na parameter fitted by `slipc fit`"),
        _ => {}
    }
    if let Some(code) = sym.refused {
        s.push_str(&format!(
            "\n\nnot bound: the checker refuses this name ({})",
            code.as_str()
        ));
    }
    if let Some((expr, dim)) = &sym.value
        && sym.kind != DefKind::Param
    {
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

fn names_of(a: &Analysis, kinds: &[Keyword]) -> Vec<CompletionItem> {
    a.item_names(kinds)
        .into_iter()
        .map(|(name, k)| item(name, CompletionItemKind::REFERENCE, Some(k.as_str().into())))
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
                (Some("gait"), 3, true) => out = names_of(a, &[Keyword::Model]),
                (Some("maneuver"), 3, true) => out = names_of(a, &[Keyword::Gait]),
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
            // A block of a declared model is headed by its word and its name.
            let worded = inner.filter(|b| b.split_whitespace().count() == 2);
            match inner {
                None if keyword == "model" && !has_eq && done.is_empty() => {
                    out = model_statements(a, at);
                }
                // `position ` and the like: a new name is being written.
                None if keyword == "model" && !has_eq => {}
                Some(_) if worded.is_some() && !has_eq && done.is_empty() => {
                    out = block_entries(a, at);
                }
                Some(_) if worded.is_some() && !has_eq && done.len() == 1 => {
                    out = entry_targets(a, at);
                }
                Some(_) if worded.is_some() && matches!(done.first(), Some(&("from" | "to"))) => {
                    out = phases_at(a, at);
                }
                Some(_) if worded.is_some() && done.first() == Some(&"direction") => {
                    for d in docs::DIRECTIONS {
                        out.push(item(
                            d,
                            CompletionItemKind::ENUM_MEMBER,
                            docs::setting_meaning(d).map(str::to_string),
                        ));
                    }
                }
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
                Some(_) => out = expressions(a, at),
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
        ("problem", "gait") => out = names_of(a, &[Keyword::Gait, Keyword::Maneuver]),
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
                words(
                    &mut out,
                    &[(
                        c.name(),
                        docs::control_meaning(c.name()).map(str::to_string),
                    )],
                );
            }
        }
        _ => out = expressions(a, at),
    }
    out
}

/// The chart of the problem at `at`, as the checker resolved it (angles if unknown).
fn problem_chart(a: &Analysis, at: usize) -> Chart {
    a.decl_at(at)
        .and_then(|(_, d)| a.spec.as_ref()?.problem(&d.name.name))
        .map_or(Chart::Angles, |p| p.chart)
}

/// Names an expression at `at` may use: what the checker accepts in the scope it lowers an
/// expression there in ([`slipc::check::symbols::Symbols::names_in`]). The line being typed
/// rarely parses, so the checker is asked about the text with that line replaced by a probe
/// (`… = 0`, or a whole entry `0 = 0` in a block, `0` in `correct`); where it lowers no
/// expression (an item that fails before its expressions), only the functions are offered.
fn expressions(a: &Analysis, at: usize) -> Vec<CompletionItem> {
    let functions = || {
        slipc::expr::FUNCTION_NAMES
            .iter()
            .filter_map(|f| docs::FUNCTIONS.iter().find(|(n, _)| n == f))
            .map(|(f, d)| item(f, CompletionItemKind::FUNCTION, Some(d.to_string())))
            .collect()
    };
    let Some((text, start)) = probe(&a.text, at) else {
        return functions();
    };
    names_at(text, start).unwrap_or_else(functions)
}

/// The names the checker accepts in the expression starting at `start` of `text`, with
/// what each is; `None` where it lowered no expression there.
fn names_at(text: String, start: usize) -> Option<Vec<CompletionItem>> {
    let b = Analysis::new(text);
    let scope = b.symbols.scope_starting_at(start)?;
    let defs = &b.symbols.defs;
    let mut out = Vec::new();
    for n in b.symbols.names_in(scope) {
        let dim = n.dim.map(|d| format!(", {d}")).unwrap_or_default();
        let (kind, detail) = match n.kind {
            NameKind::Binding(id) => (
                CompletionItemKind::VARIABLE,
                match defs.get(id).map(|d| d.kind) {
                    Some(DefKind::Param) => format!("fitted parameter{dim}"),
                    Some(DefKind::Declared) => match b.declared_stmt(id) {
                        Some(("position", _)) if defs.get(id).is_some_and(|d| d.name != n.text) => {
                            format!("velocity{dim}")
                        }
                        Some((word, _)) => format!("{word}{dim}"),
                        None => format!("declared{dim}"),
                    },
                    _ => format!("let{dim}"),
                },
            ),
            NameKind::ModelConstant
            | NameKind::Apex
            | NameKind::GaitConstant
            | NameKind::SpringVariable => (
                CompletionItemKind::VARIABLE,
                format!("{}{dim}", docs::variable_meaning(&n.text).unwrap_or("")),
            ),
            NameKind::Control(c) => {
                // Offered as the control's name, written with its first step.
                let detail = format!(
                    "{} at a step{dim}",
                    docs::control_meaning(c.name()).unwrap_or("")
                );
                let mut it = item(c.name(), CompletionItemKind::VARIABLE, Some(detail));
                it.insert_text = Some(n.text.clone());
                out.push(it);
                continue;
            }
            NameKind::Ground => (
                CompletionItemKind::VARIABLE,
                format!(
                    "the ground height (in a model's equations this step's, in a criterion the last step's){dim}"
                ),
            ),
            NameKind::Reference => (
                CompletionItemKind::CONSTANT,
                match n.text.trim_end_matches('*') {
                    "k" => "reference spring parameter".to_string(),
                    c => format!("reference {}", docs::control_meaning(c).unwrap_or(c)),
                },
            ),
            NameKind::Function => (
                CompletionItemKind::FUNCTION,
                docs::FUNCTIONS
                    .iter()
                    .find(|(f, _)| *f == n.text)
                    .map_or(String::new(), |(_, d)| d.to_string()),
            ),
        };
        out.push(item(&n.text, kind, Some(detail)));
    }
    Some(out)
}

/// `text` with the line at `at` replaced by `line`, the blocks still open at the end closed
/// (so that the item parses), and the offset where `line` starts.
fn replace_line(text: &str, at: usize, line: &str) -> (String, usize) {
    let at = floor(text, at.min(text.len()));
    let start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let end = text[at..].find('\n').map_or(text.len(), |i| at + i);
    let mut out = String::with_capacity(text.len() + line.len() + 8);
    out.push_str(&text[..start]);
    out.push_str(line);
    out.push_str(&text[end..]);
    for _ in 0..context(&out, out.len()).open.len() {
        out.push_str("\n}");
    }
    (out, start)
}

/// A name no spec uses, for probes.
const PROBE: &str = "__probe";

/// Whether the checker takes `line` (starting with the word or name being offered) in
/// place of the line at `at`: it parses, and neither the parser nor the checker refuses
/// its first word there (a word out of place, an unknown field or setting).
fn accepts(a: &Analysis, at: usize, line: &str) -> bool {
    let indent: String = {
        let at = floor(&a.text, at.min(a.text.len()));
        let start = a.text[..at].rfind('\n').map_or(0, |i| i + 1);
        a.text[start..]
            .chars()
            .take_while(|c| *c == ' ' || *c == '\t')
            .collect()
    };
    let (text, start) = replace_line(&a.text, at, &format!("{indent}{line}"));
    let head =
        start + indent.len()..start + indent.len() + line.split(' ').next().map_or(0, str::len);
    let end = start + indent.len() + line.len();
    let (_, parse) = slipc::syntax::parse_partial(&text);
    if parse
        .iter()
        .any(|d| d.span.start >= start && d.span.start <= end)
    {
        return false;
    }
    let b = Analysis::new(text);
    !b.diagnostics.iter().any(|d| {
        head.contains(&d.span.start)
            && matches!(
                d.code,
                slipc::diag::Code::Syntax
                    | slipc::diag::Code::UnknownField
                    | slipc::diag::Code::OutOfContext
            )
    })
}

/// The statements a model takes at `at`, as the checker accepts them there: the words of a
/// declared model (each in the form of a field or of a block), its fields, the built-in
/// model's fields, and `let`.
fn model_statements(a: &Analysis, at: usize) -> Vec<CompletionItem> {
    let mut out = Vec::new();
    for (w, m) in docs::WORDS {
        let forms = [format!("{w} {PROBE} = 0"), format!("{w} {PROBE} {{ }}")];
        if forms.iter().any(|f| accepts(a, at, f)) {
            out.push(item(w, CompletionItemKind::KEYWORD, Some(m.to_string())));
        }
    }
    for f in docs::fields_of("model", None)
        .into_iter()
        .chain(docs::DECLARED_FIELDS)
    {
        if accepts(a, at, &format!("{f} = 0")) {
            out.push(item(
                f,
                CompletionItemKind::FIELD,
                docs::field_meaning(f).map(str::to_string),
            ));
        }
    }
    out.push(item("let", CompletionItemKind::KEYWORD, None));
    out
}

/// The entries a declared model's block takes at `at`, as the checker accepts them there:
/// its words (`accel`, `der`, `margin` in a phase; `set` in an event) and the event's
/// settings.
fn block_entries(a: &Analysis, at: usize) -> Vec<CompletionItem> {
    let mut out = Vec::new();
    for (w, m) in docs::WORDS {
        if accepts(a, at, &format!("{w} {PROBE} = 0")) {
            out.push(item(w, CompletionItemKind::KEYWORD, Some(m.to_string())));
        }
    }
    for (k, m) in docs::SETTINGS {
        if !docs::DIRECTIONS.contains(k) && accepts(a, at, &format!("{k} = 0")) {
            out.push(item(k, CompletionItemKind::PROPERTY, Some(m.to_string())));
        }
    }
    out
}

/// After an entry's word (`accel `, `set `): the declared states and velocities of the
/// model, as the checker binds them in its equations (the names of the scope of an
/// expression it lowered in the model, with the line being typed left out); the checker
/// decides which of them the word may name.
fn entry_targets(a: &Analysis, at: usize) -> Vec<CompletionItem> {
    let (text, at) = replace_line(&a.text, at, "");
    let b = Analysis::new(text);
    let Some((_, d)) = b.decl_at(at) else {
        return Vec::new();
    };
    let Some(scope) = b.symbols.scopes.iter().find(|s| {
        s.place == PlaceRecord::Hybrid && d.span.start <= s.span.start && s.span.end <= d.span.end
    }) else {
        return Vec::new();
    };
    let start = scope.span.start;
    names_at(b.text.clone(), start)
        .unwrap_or_default()
        .into_iter()
        .filter(|i| {
            i.detail.as_deref().is_some_and(|d| {
                ["position", "velocity", "state", "discrete"]
                    .iter()
                    .any(|w| d.starts_with(w))
            })
        })
        .collect()
}

/// The phases of the declared model at `at`, for `from =` and `to =`.
fn phases_at(a: &Analysis, at: usize) -> Vec<CompletionItem> {
    let (text, at) = replace_line(&a.text, at, "");
    let (ast, _) = slipc::syntax::parse_partial(&text);
    let mut out = Vec::new();
    for i in &ast.items {
        let Item::Decl(d) = i else { continue };
        if !(d.span.start <= at && at <= d.span.end) {
            continue;
        }
        for s in &d.body {
            if let Stmt::Block {
                word: Some(w),
                name,
                ..
            } = s
                && w.name == "phase"
            {
                out.push(item(
                    &name.name,
                    CompletionItemKind::ENUM_MEMBER,
                    Some("phase".into()),
                ));
            }
        }
    }
    out
}

/// The text with the line at `at` replaced by a probe expression the checker will lower in
/// that line's scope, and the byte offset where the probe's expression starts.
fn probe(text: &str, at: usize) -> Option<(String, usize)> {
    let at = floor(text, at.min(text.len()));
    let start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let end = text[at..].find('\n').map_or(text.len(), |i| at + i);
    let line = &text[start..end];
    let cx = context(text, at);
    let indent: String = line.chars().take_while(|c| c.is_whitespace()).collect();
    let written = &text[start..at];
    let (line, offset) = if let Some(eq) = written.rfind('=') {
        let head = &written[..=eq];
        (format!("{head} 0"), head.len() + 1)
    } else if cx.open.len() >= 2 {
        let block = cx.open.get(1).map(|s| s.trim()).unwrap_or("");
        if block == "correct" {
            (format!("{indent}0"), indent.len())
        } else {
            (format!("{indent}0 = 0"), indent.len())
        }
    } else {
        return None;
    };
    let mut out = String::with_capacity(text.len() + 8);
    out.push_str(&text[..start]);
    out.push_str(&line);
    out.push_str(&text[end..]);
    // Blocks still open at the end (typing at the end of the file): close them, so the item
    // parses.
    for _ in 0..context(&out, out.len()).open.len() {
        out.push_str("\n}");
    }
    Some((out, start + offset))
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
