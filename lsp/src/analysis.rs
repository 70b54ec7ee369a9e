//! The fast pass over one document: parse (with per-item recovery), check, and keep the
//! checker's symbol table, all from library calls (`slipc::syntax::parse_partial`,
//! `slipc::check::check_symbols`). Runs on every change, in milliseconds: it never solves a
//! gait.
//!
//! Owns what is at a byte offset (which node of the tree) and which items the slow pass runs
//! on. It must not judge a spec (the checker's diagnostics are passed on as they are),
//! resolve a name (the checker's table says what each name means), nor speak the protocol
//! (`server` does).

use slipc::check::symbols::{DefKind, Meaning, Symbols, Use};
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
    /// The checker's symbol table: definitions, what every name it read means, and scopes.
    pub symbols: Symbols,
}

impl Analysis {
    pub fn new(text: String) -> Self {
        let index = LineIndex::new(&text);
        let (ast, mut diagnostics) = slipc::syntax::parse_partial(&text);
        let parsed = diagnostics.is_empty();
        let (verdict, mut symbols) = check::check_symbols(&ast, &text);
        entry_targets(&ast, &mut symbols);
        let spec = match verdict {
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

    /// `d` and the declarations it stands on, as the checker resolved them: a problem's gait
    /// (or maneuver, then its gait), a gait's model.
    pub fn chain<'a>(&'a self, d: &'a Decl) -> Vec<&'a Decl> {
        let mut out = vec![d];
        let Some(mut cur) = self.symbols.def_with_span(&d.name.span) else {
            return out;
        };
        // problem → maneuver → gait → model: at most three links (the checker's item
        // references point to items declared before they are checked, never around a cycle).
        for _ in 0..3 {
            let Some(next) = self.symbols.base_of(cur) else {
                break;
            };
            let Some(decl) = self
                .symbols
                .defs
                .get(next)
                .and_then(|n| self.decl_at_name(&n.span))
            else {
                break;
            };
            if out.iter().any(|o| std::ptr::eq(*o, decl)) {
                break;
            }
            out.push(decl);
            cur = next;
        }
        out
    }

    /// The declaration whose name is written at `span`.
    pub fn decl_at_name(&self, span: &Span) -> Option<&Decl> {
        self.ast.items.iter().find_map(|i| match i {
            Item::Decl(d) if &d.name.span == span => Some(d),
            _ => None,
        })
    }

    /// The model a declaration sees: its own, its gait's, its maneuver's gait's.
    pub fn model_of<'a>(&'a self, d: &'a Decl) -> Option<&'a str> {
        let item = self.symbols.def_with_span(&d.name.span)?;
        let model = self.symbols.model_of(item)?;
        self.symbols.defs.get(model).map(|m| m.name.as_str())
    }

    /// Item names of one of `kinds` the checker recorded (the first of a name).
    pub fn item_names(&self, kinds: &[Keyword]) -> Vec<(&str, Keyword)> {
        self.symbols
            .defs
            .iter()
            .filter_map(|d| match d.kind {
                DefKind::Item(k) if kinds.contains(&k) && d.refused.is_none() => {
                    Some((d.name.as_str(), k))
                }
                _ => None,
            })
            .collect()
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

    /// The statement of a declared model that defines `def`: its word and its values.
    pub fn declared_stmt(&self, def: usize) -> Option<(&str, &[Expr])> {
        let sym = self.symbols.defs.get(def)?;
        let item = self.symbols.defs.get(sym.item?)?;
        let d = self.decl_at_name(&item.span)?;
        d.body.iter().find_map(|s| match s {
            Stmt::Field {
                word: Some(w),
                name,
                values,
                ..
            } if name.span == sym.span => Some((w.name.as_str(), values.as_slice())),
            _ => None,
        })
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

/// The words of entries whose name is a declared state (`accel z`, `der q`, `set zd`); a
/// `margin` entry names a margin instead.
pub const STATE_WORDS: [&str; 3] = ["accel", "der", "set"];

/// The names the entries of a declared model's blocks are about (`accel z = …`, `set fx =
/// …`), as uses of the declared names the checker defined in that model (its table records
/// the definitions and the names of every expression, not these), so that definition,
/// references, hover and rename reach them. A name the model does not declare stays
/// unresolved.
fn entry_targets(ast: &Ast, symbols: &mut Symbols) {
    let mut found: Vec<Use> = Vec::new();
    for item in &ast.items {
        let Item::Decl(d) = item else { continue };
        if d.keyword != Keyword::Model {
            continue;
        }
        let Some(model) = symbols.def_with_span(&d.name.span) else {
            continue;
        };
        for s in &d.body {
            let Stmt::Block {
                word: Some(_),
                entries,
                ..
            } = s
            else {
                continue;
            };
            for e in entries {
                let Some(w) = &e.word else { continue };
                if !STATE_WORDS.contains(&w.name.as_str()) {
                    continue;
                }
                let Some(Expr {
                    kind: ExprKind::Name(n),
                    span,
                }) = e.sides.first()
                else {
                    continue;
                };
                if symbols.use_at(span.start).is_some_and(|u| &u.span == span) {
                    continue;
                }
                if let Some(def) = symbols.declared_in(model, n) {
                    found.push(Use {
                        span: span.clone(),
                        name: n.clone(),
                        meaning: Meaning::Def(def),
                    });
                }
            }
        }
    }
    symbols.uses.extend(found);
}

/// What the cursor is on.
#[derive(Debug, Clone, Copy)]
pub enum Node<'a> {
    /// The word of a declared model's statement or entry (`position`, `phase`, `accel`).
    Word(&'a Ident),
    /// The name a declared model's field declares (`position z`, `margin height`), with
    /// its word.
    Declared {
        decl: &'a Decl,
        word: &'a Ident,
        name: &'a Ident,
    },
    /// The name of a declared model's `phase`, `event` or `section`, with its word.
    BlockName {
        decl: &'a Decl,
        word: &'a Ident,
        name: &'a Ident,
    },
    /// The setting an event's or section's entry starts with (`from`, `guard`, …): its
    /// name as written (an expression of the entry's first side).
    Setting(&'a Expr),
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
            Stmt::Field {
                word, name, values, ..
            } => {
                if let Some(w) = word {
                    if contains(&w.span, at) {
                        return Some(Node::Word(w));
                    }
                    if contains(&name.span, at) {
                        return Some(Node::Declared {
                            decl: d,
                            word: w,
                            name,
                        });
                    }
                }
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
            Stmt::Block {
                word,
                name,
                entries,
                ..
            } => {
                if let Some(w) = word {
                    if contains(&w.span, at) {
                        return Some(Node::Word(w));
                    }
                    if contains(&name.span, at) {
                        return Some(Node::BlockName {
                            decl: d,
                            word: w,
                            name,
                        });
                    }
                }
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
                        if let Some(w) = &e.word
                            && contains(&w.span, at)
                        {
                            return Some(Node::Word(w));
                        }
                        if word.is_some()
                            && e.word.is_none()
                            && e.sides.len() > 1
                            && let Some(first) = e.sides.first()
                            && matches!(first.kind, ExprKind::Name(_))
                            && contains(&first.span, at)
                        {
                            return Some(Node::Setting(first));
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
