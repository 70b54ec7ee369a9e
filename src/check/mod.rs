//! The checker: syntax tree → resolved [`Spec`]. Resolves item names (with "did you mean"),
//! rejects duplicates, unknown or missing fields, wrong dimensions, non-physical numbers,
//! indices beyond the horizon and spring laws that break §2.1; counts condition 1.
//!
//! Owns the meaning of each item's fields (the kind tables live in `spec`). It must not fit
//! gaits, integrate, or decide conditions 2 and 3: those need the model and belong to lowering
//! (`src/lower/`) and the solver. Condition 1 is counted here but is never a spec error.
//!
//! The stages, each a public function from one form to the next:
//! [`crate::syntax::source_from_bytes`] (bytes → text), [`crate::syntax::parse()`] (text →
//! [`Ast`]), [`check`] (tree → [`Spec`]); [`check_source`] and [`check_bytes`] chain them.
//! Errors are [`Diagnostics`], rendered with [`Diagnostics::render`] or as JSON with
//! [`Diagnostics::json_error`].
//!
//! The order of the checks. This file walks the items: `for` loops outside `synergies` are
//! refused; top-level `let`s are resolved in file order (constants only) and every item's name
//! is recorded (one defined twice refused); then the items by dependency, whatever their order
//! in the file: every model (`model_item.rs`; §2.1's requirements on a spring law in
//! `spring.rs`), every gait and every maneuver (`gait_item.rs`, through the kind tables in
//! `spec.rs`), every problem (`problem_item.rs`). A problem's fields are checked in this order:
//! `gait`, `horizon`, `chart`, `actuation` (`actuation.rs`), `free` or `hold`
//! (`free_hold.rs`), `fit` (`fit.rs`), its `let`s, `correct` and `synergies` (`equations.rs`,
//! which unrolls loops), `family` (`family.rs`), `solver` and `integrator`; then repeated
//! equations, and condition 1. An item that fails its checks is left out of the [`Spec`], and
//! items built on it are not checked against it (those errors would only follow from the first).
//!
//! Shared by every item: expressions are resolved by `resolve.rs` (names, `let`s, constants,
//! units and dimensions, with `units.rs`), and fields are read by `fields.rs` (a field's shape,
//! a constant's [`ValueRule`]). A file named `*_item.rs` checks one kind of item of the spec:
//! `model_item.rs` is the `model` item, not the `src/model/` stage. Diagnostics are collected
//! from all of them, then sorted by span and deduplicated.
//!
//! As it goes, the walk records a symbol table (`symbols.rs`, returned by [`check_symbols`]):
//! every item, `let`, `fit` parameter and loop variable where it is defined, every name at
//! the place `resolve.rs` (or `resolve_item` here, for item names) gave it its meaning, and
//! the scope of every expression lowered. Editors read it instead of rebuilding these rules.

mod actuation;
mod declared_problem;
mod equations;
pub mod family;
mod fields;
mod fit;
mod free_hold;
mod gait_item;
mod hybrid_item;
mod model_item;
mod problem_item;
pub mod resolve;
pub mod spec;
pub mod spring;
pub mod symbols;
pub mod units;

pub use fields::MIN_TURN;
pub use model_item::MODEL_FIELDS;
pub use problem_item::{INTEGRATOR_SETTINGS, PROBLEM_FIELDS, SOLVER_SETTINGS};
pub use spec::*;

use crate::diag::{Code, Diagnostic, Diagnostics, Span, did_you_mean, line_column};
use crate::syntax::ast::{self, Ast, Ident, Item, Keyword, Stmt};
use resolve::{Binding, Lowerer, Place, Scope};
use std::collections::HashMap;
use symbols::{DefKind, Meaning, Symbols};

/// Parse and check a spec's text.
pub fn check_source(source: &str) -> Result<Spec, Diagnostics> {
    let ast = crate::syntax::parse(source)?;
    check(&ast, source)
}

/// Parse and check a file's bytes (`E0104` if they are not text). Returns the text too, for
/// rendering diagnostics found later (e.g. by lowering) against it.
pub fn check_bytes(bytes: &[u8]) -> Result<(&str, Spec), Diagnostics> {
    let source = crate::syntax::source_from_bytes(bytes)?;
    check_source(source).map(|spec| (source, spec))
}

/// Check a parsed spec. `source` is only used to say where a duplicate was first defined.
pub fn check(ast: &Ast, source: &str) -> Result<Spec, Diagnostics> {
    check_symbols(ast, source).0
}

/// Check a parsed spec, and return with the verdict the symbol table the checker built on the
/// way ([`symbols`]: what every name it resolved means, and every scope), whether or not the
/// spec checks.
pub fn check_symbols(ast: &Ast, source: &str) -> (Result<Spec, Diagnostics>, Symbols) {
    let mut c = Checker {
        source,
        errors: Vec::new(),
        symbols: Symbols::default(),
        globals: Vec::new(),
        decls: HashMap::new(),
        models: Vec::new(),
        gaits: Vec::new(),
        maneuvers: Vec::new(),
        problems: Vec::new(),
        hybrids: Vec::new(),
        declared_gaits: Vec::new(),
        declared_problems: Vec::new(),
        hybrid_scopes: Vec::new(),
    };
    c.run(ast);
    let symbols = std::mem::take(&mut c.symbols);
    let verdict = if c.errors.is_empty() {
        Ok(Spec {
            models: c.models.into_iter().map(|(m, _)| m).collect(),
            gaits: c.gaits.into_iter().map(|(g, _)| g).collect(),
            maneuvers: c.maneuvers,
            problems: c.problems,
            hybrids: c.hybrids,
            declared_gaits: c.declared_gaits,
            declared_problems: c.declared_problems,
        })
    } else {
        let mut errors = c.errors;
        errors.sort_by_key(|d| (d.span.start, d.span.end));
        errors.dedup();
        Err(Diagnostics(errors))
    };
    (verdict, symbols)
}

/// The state of one walk over a spec: the errors so far, the top-level `let`s, every item's
/// name, and the items checked so far (each model with its SI `mass`, `leg`, `gravity`, the
/// constants its gaits and problems see; each gait with its kind).
struct Checker<'s> {
    source: &'s str,
    errors: Vec<Diagnostic>,
    /// What every name resolved to, recorded as the checks go.
    symbols: Symbols,
    globals: Vec<Binding>,
    /// Every declared item: its keyword and where its name is.
    decls: HashMap<String, (Keyword, Span)>,
    models: Vec<(Model, [f64; 3])>,
    gaits: Vec<(Gait, &'static GaitKindDef)>,
    maneuvers: Vec<Maneuver>,
    problems: Vec<Problem>,
    /// Declared hybrid models (`hybrid_item.rs`).
    hybrids: Vec<crate::hybrid::Model>,
    /// Gaits and problems on declared models (`declared_problem.rs`).
    declared_gaits: Vec<DeclaredGait>,
    declared_problems: Vec<DeclaredProblem>,
    /// Each checked declared model's parameters and variables as its equations saw them.
    hybrid_scopes: Vec<declared_problem::HybridScope>,
}

/// Names a `let` (or a `fit` parameter) may not take: they would hide a variable or constant
/// (every one the resolver knows: `tests/check_symbols.rs` checks that the list is complete).
pub const RESERVED: [&str; 25] = [
    "x", "xd", "y", "yd", "z", "r", "k", "theta", "phi", "fx", "fy", "kc", "kd", "k2", "k3", "k4",
    "k5", "dl", "mass", "leg", "gravity", "centre_x", "centre_y", "radius", "ground",
];

impl<'s> Checker<'s> {
    fn err(&mut self, d: Diagnostic) {
        self.errors.push(d);
    }

    /// A lowerer that reports into this walk's errors and symbol table.
    fn lowerer(&mut self) -> Lowerer<'_> {
        Lowerer {
            errors: &mut self.errors,
            symbols: &mut self.symbols,
        }
    }

    fn where_(&self, span: &Span) -> String {
        let (line, col) = line_column(self.source, span.start);
        format!("line {line}, column {col}")
    }

    fn run(&mut self, ast: &Ast) {
        // Loops repeat synergies over steps; nothing else is indexed by step.
        for item in &ast.items {
            let Item::Decl(d) = item else { continue };
            for st in &d.body {
                let Stmt::Block { name, entries, .. } = st else {
                    continue;
                };
                if name.name == "synergies" {
                    continue;
                }
                let mut seen: Vec<Span> = Vec::new();
                for r in entries.iter().filter_map(|e| e.repeat.as_ref()) {
                    if !seen.contains(&r.span) {
                        seen.push(r.span.clone());
                        self.err(
                            Diagnostic::new(
                                Code::InvalidOption,
                                r.header.clone(),
                                format!("a `for` loop cannot be used in `{}`", name.name),
                            )
                            .label("loop")
                            .hint("loops repeat synergies over steps: use them inside `synergies { … }`"),
                        );
                    }
                }
            }
        }
        // Top-level lets first, in order (constants only); then declarations by dependency:
        // models, gaits, maneuvers, problems, whatever their order in the file.
        for item in &ast.items {
            match item {
                Item::Let(l) => {
                    let globals = std::mem::take(&mut self.globals);
                    let b = self.binding(l, &[], &globals, None, Place::Constant);
                    self.globals = globals;
                    if let Some(b) = b {
                        self.globals.push(b);
                    }
                }
                Item::Decl(d) => {
                    let twice = self.decls.contains_key(&d.name.name);
                    self.symbols.define(
                        &d.name.name,
                        DefKind::Item(d.keyword),
                        &d.name.span,
                        &d.span,
                        twice.then_some(Code::Duplicate),
                    );
                    if let Some((_, first)) = self.decls.get(&d.name.name) {
                        let hint = format!("first defined at {}", self.where_(first));
                        self.err(
                            Diagnostic::new(
                                Code::Duplicate,
                                d.name.span.clone(),
                                format!("`{}` is defined twice", d.name.name),
                            )
                            .label("defined again")
                            .hint(hint),
                        );
                    } else {
                        self.decls
                            .insert(d.name.name.clone(), (d.keyword, d.name.span.clone()));
                    }
                }
            }
        }
        for kw in [
            Keyword::Model,
            Keyword::Gait,
            Keyword::Maneuver,
            Keyword::Problem,
        ] {
            for item in &ast.items {
                if let Item::Decl(d) = item
                    && d.keyword == kw
                {
                    match kw {
                        Keyword::Model if hybrid_item::is_declared(d) => self.hybrid(d),
                        Keyword::Model => self.model(d),
                        Keyword::Gait => self.gait(d),
                        Keyword::Maneuver => self.maneuver(d),
                        Keyword::Problem => self.problem(d),
                    }
                }
            }
        }
    }

    /// Lower a `let` binding, refusing names that would hide a variable.
    fn binding(
        &mut self,
        l: &ast::Let,
        locals: &[Binding],
        globals: &[Binding],
        model: Option<[f64; 3]>,
        place: Place,
    ) -> Option<Binding> {
        let name = &l.name.name;
        let refused = (RESERVED.contains(&name.as_str()) || locals.iter().any(|b| &b.name == name))
            .then_some(Code::Duplicate);
        let id = self
            .symbols
            .define(name, DefKind::Let, &l.name.span, &l.span, refused);
        if RESERVED.contains(&name.as_str()) {
            self.err(
                Diagnostic::new(
                    Code::Duplicate,
                    l.name.span.clone(),
                    format!("`let {name}` would hide the built-in `{name}`"),
                )
                .label("reserved name")
                .hint("choose another name"),
            );
            return None;
        }
        if locals.iter().any(|b| &b.name == name) {
            self.err(
                Diagnostic::new(
                    Code::Duplicate,
                    l.name.span.clone(),
                    format!("`{name}` is bound twice"),
                )
                .label("bound again"),
            );
            return None;
        }
        let scope = Scope {
            locals,
            globals,
            model,
            place,
        };
        let (expr, dim) = self.lowerer().lower(&l.value, &scope)?;
        self.symbols.bind(id, (expr.clone(), dim));
        Some(Binding {
            name: name.clone(),
            at: l.name.span.clone(),
            expr,
            dim,
        })
    }

    /// The item named `base` if it is of sort `want`.
    fn resolve_item(&mut self, base: &Ident, want: Keyword, also: Option<Keyword>) -> bool {
        match self.decls.get(&base.name) {
            Some((kw, at)) if *kw == want || Some(*kw) == also => {
                if let Some(id) = self.symbols.def_with_span(at) {
                    self.symbols
                        .resolved(&base.span, &base.name, Meaning::Def(id));
                }
                true
            }
            Some((kw, _)) => {
                let kw = kw.as_str();
                let wanted = match also {
                    Some(a) => format!("a {} or a {}", want.as_str(), a.as_str()),
                    None => format!("a {}", want.as_str()),
                };
                self.err(
                    Diagnostic::new(
                        Code::WrongSort,
                        base.span.clone(),
                        format!("`{}` is a {kw}, but {wanted} is needed here", base.name),
                    )
                    .label(format!("a {kw}")),
                );
                false
            }
            None => {
                let candidates: Vec<&str> = self
                    .decls
                    .iter()
                    .filter(|(_, (k, _))| *k == want || Some(*k) == also)
                    .map(|(n, _)| n.as_str())
                    .collect();
                let mut sorted = candidates.clone();
                sorted.sort();
                let hint = did_you_mean(&base.name, sorted.iter().copied());
                self.err(
                    Diagnostic::new(
                        Code::UnknownName,
                        base.span.clone(),
                        format!("no {} named `{}`", want.as_str(), base.name),
                    )
                    .label("not defined")
                    .maybe_hint(hint),
                );
                false
            }
        }
    }
}
