//! The fast pass over one document: parse (with per-item recovery), check, and index the
//! names, all from library calls (`slipc::syntax::parse_partial`, `slipc::check::check`).
//! Runs on every change, in milliseconds: it never solves a gait.
//!
//! Owns the symbol index (declarations and `let` bindings, with every place they are
//! named) and what is at a byte offset. It must not judge a spec (the checker's diagnostics
//! are passed on as they are) nor speak the protocol (`server` does).

use slipc::check::{self, Spec};
use slipc::diag::{Code, Diagnostic, Span};
use slipc::syntax::ast::{Ast, Decl, Expr, ExprKind, Ident, Item, Keyword, Stmt};

use crate::text::LineIndex;

/// What the fast pass knows about a document.
#[derive(Debug)]
pub struct Analysis {
    pub text: String,
    pub index: LineIndex,
    /// The items that parse (a broken item is left out, the others stay usable).
    pub ast: Ast,
    /// Parse and check diagnostics, in source order.
    pub diagnostics: Vec<Diagnostic>,
    /// The checked spec, when the whole text parses and checks (what the slow pass needs).
    pub spec: Option<Spec>,
    pub symbols: Symbols,
}

impl Analysis {
    pub fn new(text: String) -> Self {
        let index = LineIndex::new(&text);
        let (ast, mut diagnostics) = slipc::syntax::parse_partial(&text);
        let parsed = diagnostics.is_empty();
        let spec = match check::check(&ast, &text) {
            Ok(spec) => parsed.then_some(spec),
            Err(found) => {
                // A broken item is left out, or kept with the broken part dropped: names
                // it declares look unknown and its own fields look missing. Those findings
                // would be wrong, so only the parse errors are shown for them.
                let broken: Vec<&Span> = ast
                    .items
                    .iter()
                    .map(|i| match i {
                        Item::Let(l) => &l.span,
                        Item::Decl(d) => &d.span,
                    })
                    .filter(|s| diagnostics.iter().any(|e| contains(s, e.span.start)))
                    .collect();
                let keep = |d: &Diagnostic| {
                    parsed
                        || (d.code != Code::UnknownName
                            && !broken.iter().any(|s| contains(s, d.span.start)))
                };
                let kept: Vec<Diagnostic> = found.0.into_iter().filter(keep).collect();
                diagnostics.extend(kept);
                None
            }
        };
        diagnostics.sort_by_key(|d| (d.span.start, d.span.end));
        let symbols = Symbols::of(&ast);
        Analysis {
            text,
            index,
            ast,
            diagnostics,
            spec,
            symbols,
        }
    }

    /// The declaration named `name`.
    pub fn decl_named(&self, name: &str) -> Option<&Decl> {
        self.ast.items.iter().find_map(|i| match i {
            Item::Decl(d) if d.name.name == name => Some(d),
            _ => None,
        })
    }

    /// `d` and the declarations it stands on: a problem's gait (or maneuver, then its
    /// gait), a gait's model.
    pub fn chain<'a>(&'a self, d: &'a Decl) -> Vec<&'a Decl> {
        let mut out = vec![d];
        // problem → maneuver → gait → model: at most four links (a cycle is cut off).
        for _ in 0..3 {
            let Some(cur) = out.last() else { break };
            let next = match cur.keyword {
                Keyword::Model => None,
                Keyword::Gait | Keyword::Maneuver => {
                    cur.header.as_ref().map(|(_, b)| b.name.as_str())
                }
                Keyword::Problem => cur.body.iter().find_map(|s| match s {
                    Stmt::Field { name, values, .. } if name.name == "gait" => {
                        match values.first().map(|v| &v.kind) {
                            Some(ExprKind::Name(g)) => Some(g.as_str()),
                            _ => None,
                        }
                    }
                    _ => None,
                }),
            };
            match next.and_then(|n| self.decl_named(n)) {
                Some(n) if !out.iter().any(|o| std::ptr::eq(*o, n)) => out.push(n),
                _ => break,
            }
        }
        out
    }

    /// The model a declaration sees: its own, its gait's, its maneuver's gait's.
    pub fn model_of<'a>(&'a self, d: &'a Decl) -> Option<&'a str> {
        self.chain(d)
            .last()
            .filter(|m| m.keyword == Keyword::Model)
            .map(|m| m.name.name.as_str())
    }

    /// What the slow pass runs on: the spec when it checks; otherwise every problem that
    /// checks together with the declarations it stands on (and the top-level `let`s), so a
    /// broken item elsewhere does not hide a problem's conditions.
    pub fn slow_specs(&self) -> Vec<Spec> {
        if let Some(spec) = &self.spec {
            return vec![spec.clone()];
        }
        let mut out = Vec::new();
        for item in &self.ast.items {
            let Item::Decl(p) = item else { continue };
            if p.keyword != Keyword::Problem {
                continue;
            }
            let chain = self.chain(p);
            let items = self
                .ast
                .items
                .iter()
                .filter(|i| match i {
                    Item::Let(_) => true,
                    Item::Decl(d) => chain.iter().any(|c| std::ptr::eq(*c, d)),
                })
                .cloned()
                .collect();
            if let Ok(spec) = check::check(&Ast { items }, &self.text) {
                out.push(spec);
            }
        }
        out
    }

    /// The declaration whose block contains `at`.
    pub fn decl_at(&self, at: usize) -> Option<(usize, &Decl)> {
        self.ast
            .items
            .iter()
            .enumerate()
            .find_map(|(i, item)| match item {
                Item::Decl(d) if contains(&d.span, at) => Some((i, d)),
                _ => None,
            })
    }

    /// The innermost node at `at`.
    pub fn node_at(&self, at: usize) -> Option<Node<'_>> {
        for item in &self.ast.items {
            match item {
                Item::Let(l) if contains(&l.span, at) => {
                    if contains(&l.name.span, at) {
                        return Some(Node::LetName(&l.name));
                    }
                    return expr_at(&l.value, at).map(|e| Node::Expr {
                        decl: None,
                        block: None,
                        expr: e,
                    });
                }
                Item::Decl(d) if contains(&d.span, at) => return decl_node(d, at),
                _ => {}
            }
        }
        None
    }
}

/// What the cursor is on.
#[derive(Debug, Clone, Copy)]
pub enum Node<'a> {
    /// A declaration's name.
    DeclName(&'a Decl),
    /// The kind in `= kind base`.
    HeaderKind(&'a Decl, &'a Ident),
    /// The base in `= kind base` (a model or a gait).
    HeaderBase(&'a Decl, &'a Ident),
    /// A field's or block's name.
    Field { decl: &'a Decl, name: &'a Ident },
    /// A criterion's `label:`.
    Label(&'a Ident),
    /// The name of a `let`.
    LetName(&'a Ident),
    /// A leaf expression: a name, number, reference, indexed control or call; `block` is
    /// the sub-block it is written in (`correct`, `synergies`, `solver`, ...).
    Expr {
        decl: Option<&'a Decl>,
        block: Option<&'a Ident>,
        expr: &'a Expr,
    },
}

fn contains(span: &Span, at: usize) -> bool {
    span.start <= at && at <= span.end
}

fn decl_node(d: &Decl, at: usize) -> Option<Node<'_>> {
    if contains(&d.name.span, at) {
        return Some(Node::DeclName(d));
    }
    if let Some((kind, base)) = &d.header {
        if contains(&kind.span, at) {
            return Some(Node::HeaderKind(d, kind));
        }
        if contains(&base.span, at) {
            return Some(Node::HeaderBase(d, base));
        }
    }
    for s in &d.body {
        if !contains(s.span(), at) {
            continue;
        }
        match s {
            Stmt::Let(l) => {
                if contains(&l.name.span, at) {
                    return Some(Node::LetName(&l.name));
                }
                return expr_at(&l.value, at).map(|expr| Node::Expr {
                    decl: Some(d),
                    block: None,
                    expr,
                });
            }
            Stmt::Field { name, values, .. } => {
                if contains(&name.span, at) {
                    return Some(Node::Field { decl: d, name });
                }
                return values
                    .iter()
                    .find_map(|e| expr_at(e, at))
                    .map(|expr| Node::Expr {
                        decl: Some(d),
                        block: None,
                        expr,
                    });
            }
            Stmt::Block { name, entries, .. } => {
                if contains(&name.span, at) {
                    return Some(Node::Field { decl: d, name });
                }
                return entries
                    .iter()
                    .filter(|e| contains(&e.span, at))
                    .find_map(|e| {
                        if let Some(l) = &e.label
                            && contains(&l.span, at)
                        {
                            return Some(Node::Label(l));
                        }
                        e.sides
                            .iter()
                            .find_map(|e| expr_at(e, at))
                            .map(|expr| Node::Expr {
                                decl: Some(d),
                                block: Some(name),
                                expr,
                            })
                    });
            }
        }
    }
    None
}

/// The innermost leaf expression of `e` at `at` (iterative: the parser bounds the depth, and
/// an explicit stack keeps even that off the call stack).
pub fn expr_at(e: &Expr, at: usize) -> Option<&Expr> {
    if !contains(&e.span, at) {
        return None;
    }
    let mut cur = e;
    // Each round descends one level; the tree is finite, so this ends.
    loop {
        let next = match &cur.kind {
            ExprKind::Neg(inner) => Some(inner.as_ref()),
            ExprKind::Binary { lhs, rhs, .. } => [lhs.as_ref(), rhs.as_ref()]
                .into_iter()
                .find(|x| contains(&x.span, at)),
            ExprKind::Call { func, args } => {
                if contains(&func.span, at) {
                    return Some(cur);
                }
                args.iter().find(|x| contains(&x.span, at))
            }
            _ => None,
        };
        match next {
            Some(n) => cur = n,
            None => return Some(cur),
        }
    }
}

/// Every leaf of an expression (names, numbers, ...), in no particular order.
pub fn leaves(e: &Expr) -> Vec<&Expr> {
    let mut out = Vec::new();
    let mut stack = vec![e];
    // Each node is pushed once: the loop ends after visiting the finite tree.
    while let Some(x) = stack.pop() {
        match &x.kind {
            ExprKind::Neg(inner) => stack.push(inner),
            ExprKind::Binary { lhs, rhs, .. } => {
                stack.push(lhs);
                stack.push(rhs);
            }
            ExprKind::Call { args, .. } => {
                out.push(x);
                stack.extend(args.iter());
            }
            _ => out.push(x),
        }
    }
    out
}

// ---------------------------------------------------------------------- symbols

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SymbolKind {
    Model,
    Gait,
    Maneuver,
    Problem,
    Let,
}

impl SymbolKind {
    pub fn of(k: Keyword) -> Self {
        match k {
            Keyword::Model => SymbolKind::Model,
            Keyword::Gait => SymbolKind::Gait,
            Keyword::Maneuver => SymbolKind::Maneuver,
            Keyword::Problem => SymbolKind::Problem,
        }
    }

    pub fn word(self) -> &'static str {
        match self {
            SymbolKind::Model => "model",
            SymbolKind::Gait => "gait",
            SymbolKind::Maneuver => "maneuver",
            SymbolKind::Problem => "problem",
            SymbolKind::Let => "let",
        }
    }
}

/// A declaration or a `let` binding.
#[derive(Debug, Clone)]
pub struct Symbol {
    pub name: String,
    pub kind: SymbolKind,
    /// Where its name is written.
    pub span: Span,
    /// The whole declaration or binding.
    pub full: Span,
    /// The item (index in `Ast::items`) a local `let` belongs to; `None` at top level.
    pub scope: Option<usize>,
}

/// Definitions and the places that name them.
#[derive(Debug, Default)]
pub struct Symbols {
    pub defs: Vec<Symbol>,
    /// `(where, definition index)`.
    pub refs: Vec<(Span, usize)>,
}

impl Symbols {
    pub fn of(ast: &Ast) -> Self {
        let mut s = Symbols::default();
        for (i, item) in ast.items.iter().enumerate() {
            match item {
                Item::Let(l) => s.defs.push(Symbol {
                    name: l.name.name.clone(),
                    kind: SymbolKind::Let,
                    span: l.name.span.clone(),
                    full: l.span.clone(),
                    scope: None,
                }),
                Item::Decl(d) => {
                    s.defs.push(Symbol {
                        name: d.name.name.clone(),
                        kind: SymbolKind::of(d.keyword),
                        span: d.name.span.clone(),
                        full: d.span.clone(),
                        scope: None,
                    });
                    for st in &d.body {
                        if let Stmt::Let(l) = st {
                            s.defs.push(Symbol {
                                name: l.name.name.clone(),
                                kind: SymbolKind::Let,
                                span: l.name.span.clone(),
                                full: l.span.clone(),
                                scope: Some(i),
                            });
                        }
                    }
                }
            }
        }
        for (i, item) in ast.items.iter().enumerate() {
            match item {
                Item::Let(l) => s.expr_refs(&l.value, None),
                Item::Decl(d) => {
                    if let Some((_, base)) = &d.header
                        && let Some(def) = s.decl(&base.name)
                    {
                        s.refs.push((base.span.clone(), def));
                    }
                    for st in &d.body {
                        match st {
                            Stmt::Let(l) => s.expr_refs(&l.value, Some(i)),
                            Stmt::Field { values, .. } => {
                                for v in values {
                                    s.expr_refs(v, Some(i));
                                }
                            }
                            Stmt::Block { entries, .. } => {
                                for e in entries {
                                    for side in &e.sides {
                                        s.expr_refs(side, Some(i));
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        s
    }

    fn expr_refs(&mut self, e: &Expr, scope: Option<usize>) {
        for leaf in leaves(e) {
            if let ExprKind::Name(n) = &leaf.kind
                && let Some(def) = self.resolve(n, scope)
            {
                self.refs.push((leaf.span.clone(), def));
            }
        }
    }

    /// A name used in `scope`: a local `let`, else a top-level one, else a declaration.
    pub fn resolve(&self, name: &str, scope: Option<usize>) -> Option<usize> {
        let find = |want: Option<usize>| {
            self.defs
                .iter()
                .position(|d| d.kind == SymbolKind::Let && d.scope == want && d.name == name)
        };
        scope
            .and_then(|i| find(Some(i)))
            .or_else(|| find(None))
            .or_else(|| self.decl(name))
    }

    fn decl(&self, name: &str) -> Option<usize> {
        self.defs
            .iter()
            .position(|d| d.kind != SymbolKind::Let && d.name == name)
    }

    /// The symbol defined or named at `at`.
    pub fn at(&self, at: usize) -> Option<usize> {
        self.defs
            .iter()
            .position(|d| contains(&d.span, at))
            .or_else(|| {
                self.refs
                    .iter()
                    .find(|(s, _)| contains(s, at))
                    .map(|(_, d)| *d)
            })
    }

    /// Every place `def` is named, its definition first.
    pub fn occurrences(&self, def: usize) -> Vec<Span> {
        let mut out: Vec<Span> = self
            .defs
            .get(def)
            .map(|d| d.span.clone())
            .into_iter()
            .collect();
        out.extend(
            self.refs
                .iter()
                .filter(|(_, d)| *d == def)
                .map(|(s, _)| s.clone()),
        );
        out
    }
}
