//! The checker: syntax tree → resolved [`Spec`]. Resolves item names (with "did you mean"),
//! rejects duplicates, unknown or missing fields, wrong dimensions, non-physical numbers,
//! indices beyond the horizon and spring laws that break §2.1; counts condition 1.
//!
//! Owns the meaning of each item's fields (the kind tables live in `spec`). It must not fit
//! gaits, integrate, or decide conditions 2 and 3: those need the model and belong to lowering
//! and the solver. Condition 1 is counted here but is never a spec error.
//!
//! The stages, each a public function from one form to the next:
//! [`crate::syntax::source_from_bytes`] (bytes → text), [`crate::syntax::parse()`] (text →
//! [`Ast`]), [`check`] (tree → [`Spec`]); [`check_source`] and [`check_bytes`] chain them.
//! Errors are [`Diagnostics`], rendered with [`Diagnostics::render`] or as JSON with
//! [`Diagnostics::json_error`].

mod actuation;
pub mod family;
mod fit;
pub mod resolve;
pub mod spec;
pub mod spring;
pub mod units;

pub use spec::*;

use crate::diag::{Code, Diagnostic, Diagnostics, Span, did_you_mean, line_column};
use crate::expr::{Control, Expr, ExprLaw, Func2, Slot};
use crate::model::Params;
use crate::syntax::ast::{self, Ast, Decl, ExprKind, Ident, Item, Keyword, Stmt};
use resolve::{Binding, Controls, DimOf, Lowerer, Place, Scope};
use std::collections::HashMap;
use units::Dim;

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
    let mut c = Checker {
        source,
        errors: Vec::new(),
        globals: Vec::new(),
        decls: HashMap::new(),
        models: Vec::new(),
        gaits: Vec::new(),
        maneuvers: Vec::new(),
        problems: Vec::new(),
    };
    c.run(ast);
    if c.errors.is_empty() {
        Ok(Spec {
            models: c.models.into_iter().map(|(m, _)| m).collect(),
            gaits: c.gaits.into_iter().map(|(g, _)| g).collect(),
            maneuvers: c.maneuvers,
            problems: c.problems,
        })
    } else {
        let mut errors = c.errors;
        errors.sort_by_key(|d| (d.span.start, d.span.end));
        errors.dedup();
        Err(Diagnostics(errors))
    }
}

struct Checker<'s> {
    source: &'s str,
    errors: Vec<Diagnostic>,
    globals: Vec<Binding>,
    /// Every declared item: its keyword and where its name is.
    decls: HashMap<String, (Keyword, Span)>,
    models: Vec<(Model, [f64; 3])>,
    gaits: Vec<(Gait, &'static GaitKindDef)>,
    maneuvers: Vec<Maneuver>,
    problems: Vec<Problem>,
}

/// Fields of a problem, for "did you mean" (and editor completion).
pub const PROBLEM_FIELDS: [&str; 13] = [
    "gait",
    "horizon",
    "chart",
    "correct",
    "free",
    "hold",
    "synergies",
    "solver",
    "integrator",
    "let",
    "family",
    "fit",
    "actuation",
];
/// Fields of a model.
pub const MODEL_FIELDS: [&str; 4] = ["mass", "leg", "gravity", "spring"];

/// The settings of a problem's `solver { ... }` block: name, rule, dimension.
pub const SOLVER_SETTINGS: [(&str, ValueRule, Dim); 4] = [
    ("tolerance", ValueRule::Positive, Dim::NONE),
    ("max_iterations", ValueRule::Iterations, Dim::NONE),
    ("min_increment", ValueRule::Fraction, Dim::NONE),
    ("initial_increment", ValueRule::Fraction, Dim::NONE),
];
/// The settings of a problem's `integrator { ... }` block: the bound on each step's apex
/// position error.
pub const INTEGRATOR_SETTINGS: [(&str, ValueRule, Dim); 1] =
    [("tolerance", ValueRule::Tolerance, Dim::LENGTH)];

/// Names a `let` may not take: they would hide a variable or constant.
const RESERVED: [&str; 17] = [
    "x", "xd", "y", "yd", "z", "r", "k", "theta", "phi", "fx", "fy", "kc", "kd", "mass", "leg",
    "gravity", "radius",
];

impl<'s> Checker<'s> {
    fn err(&mut self, d: Diagnostic) {
        self.errors.push(d);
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
        let (expr, dim) = Lowerer {
            errors: &mut self.errors,
        }
        .lower(&l.value, &scope)?;
        Some(Binding {
            name: name.clone(),
            expr,
            dim,
        })
    }

    fn no_header(&mut self, d: &Decl) {
        if let Some((kind, _)) = &d.header {
            self.err(
                Diagnostic::new(
                    Code::UnknownKind,
                    kind.span.clone(),
                    format!("a {} takes no `= kind base` header", d.keyword.as_str()),
                )
                .label("unexpected")
                .hint(format!(
                    "write `{} {} {{ ... }}`",
                    d.keyword.as_str(),
                    d.name.name
                )),
            );
        }
    }

    /// Reports duplicate fields and returns the statements by field name (first wins).
    fn fields<'a>(&mut self, d: &'a Decl) -> Vec<(&'a Ident, &'a Stmt)> {
        let mut out: Vec<(&Ident, &Stmt)> = Vec::new();
        for s in &d.body {
            let name = match s {
                Stmt::Let(_) => continue,
                Stmt::Field { name, .. } | Stmt::Block { name, .. } => name,
            };
            if let Some((first, _)) = out.iter().find(|(n, _)| n.name == name.name) {
                let hint = format!("first given at {}", self.where_(&first.span));
                self.err(
                    Diagnostic::new(
                        Code::Duplicate,
                        name.span.clone(),
                        format!("`{}` is given twice", name.name),
                    )
                    .label("given again")
                    .hint(hint),
                );
                continue;
            }
            out.push((name, s));
        }
        out
    }

    /// The single expression of a `name = value` field, or a diagnostic.
    fn single<'a>(&mut self, name: &Ident, s: &'a Stmt) -> Option<&'a ast::Expr> {
        match s {
            Stmt::Field { values, span, .. } => {
                if values.len() != 1 {
                    self.err(
                        Diagnostic::new(
                            Code::Syntax,
                            span.clone(),
                            format!("`{}` takes one value, found {}", name.name, values.len()),
                        )
                        .label("one value"),
                    );
                    return None;
                }
                values.first()
            }
            Stmt::Block { span, .. } => {
                self.err(
                    Diagnostic::new(
                        Code::UnknownField,
                        span.clone(),
                        format!("`{}` is a field, not a block", name.name),
                    )
                    .label("block")
                    .hint(format!("write `{} = ...`", name.name)),
                );
                None
            }
            Stmt::Let(_) => None,
        }
    }

    /// A constant field value in SI with the expected dimension, obeying `rule`.
    fn constant(
        &mut self,
        e: &ast::Expr,
        name: &str,
        dim: Dim,
        rule: ValueRule,
        scope: &Scope,
    ) -> Option<f64> {
        let (expr, d) = Lowerer {
            errors: &mut self.errors,
        }
        .lower(e, scope)?;
        self.value(expr, d, e.span.clone(), name, dim, rule)
    }

    fn value(
        &mut self,
        expr: Expr,
        d: DimOf,
        span: Span,
        name: &str,
        dim: Dim,
        rule: ValueRule,
    ) -> Option<f64> {
        if let Some(d) = d
            && d != dim
        {
            let hint = match dim {
                Dim::NONE => "angles take `rad` or `deg`; counts take no unit".to_string(),
                _ => format!("give {name} as {dim}"),
            };
            self.err(
                Diagnostic::new(
                    Code::Dimension,
                    span,
                    format!("`{name}` must be {dim}, found {d}"),
                )
                .label("wrong dimension")
                .hint(hint),
            );
            return None;
        }
        let Some(v) = expr.constant() else {
            self.err(
                Diagnostic::new(
                    Code::NotConstant,
                    span,
                    format!(
                        "`{name}` must be a constant, but this depends on `{}`",
                        expr.slots()
                            .first()
                            .map(|s| s.to_string())
                            .unwrap_or_default()
                    ),
                )
                .label("not constant"),
            );
            return None;
        };
        if !v.is_finite() {
            self.err(
                Diagnostic::new(
                    Code::NotFinite,
                    span,
                    format!("`{name}` is {}", spring::non_finite(v)),
                )
                .label("not finite")
                .hint("check for a division by zero or the log of a non-positive number"),
            );
            return None;
        }
        let shown = num(v);
        let bad = match rule {
            ValueRule::Positive | ValueRule::Physical if v <= 0.0 => Some((
                Code::NonPhysical,
                format!("`{name}` must be positive, found {shown}"),
            )),
            ValueRule::Physical if !(MIN_PHYSICAL..=MAX_PHYSICAL).contains(&v) => Some((
                Code::NonPhysical,
                format!(
                    "`{name}` must be from {MIN_PHYSICAL:e} to {MAX_PHYSICAL:e} in SI units, found {shown}"
                ),
            )),
            ValueRule::Finite if v.abs() > MAX_PHYSICAL => Some((
                Code::NonPhysical,
                format!("`{name}` must be within ±{MAX_PHYSICAL:e} in SI units, found {shown}"),
            )),
            ValueRule::TouchdownAngle if v.abs() >= std::f64::consts::FRAC_PI_2 => Some((
                Code::NonPhysical,
                format!("`{name}` must lie strictly between -90 deg and 90 deg, found {shown} rad"),
            )),
            ValueRule::TurnAngle if v.abs() < MIN_TURN || v.abs() >= std::f64::consts::PI => {
                Some((
                    Code::NonPhysical,
                    format!(
                        "`{name}` must be a turn of at least {MIN_TURN} rad and below 180 deg (either sign), found {shown} rad"
                    ),
                ))
            }
            ValueRule::Index if v < 0.0 || v.fract() != 0.0 || v > 1e6 => Some((
                Code::NotInteger,
                format!("`{name}` must be a whole number >= 0, found {shown}"),
            )),
            ValueRule::Count if v < 1.0 || v.fract() != 0.0 || v > 1e6 => Some((
                Code::NotInteger,
                format!("`{name}` must be a whole number >= 1, found {shown}"),
            )),
            ValueRule::Iterations if v < 1.0 || v.fract() != 0.0 || v > MAX_ITERATIONS as f64 => {
                Some((
                    Code::NotInteger,
                    format!(
                        "`{name}` must be a whole number from 1 to {MAX_ITERATIONS}, found {shown}"
                    ),
                ))
            }
            ValueRule::Fraction if !(v > 0.0 && v <= 1.0) => Some((
                Code::NonPhysical,
                format!("`{name}` must be a fraction of the segment in (0, 1], found {shown}"),
            )),
            ValueRule::Tolerance
                if !(crate::model::stance::MIN_TOLERANCE..=crate::model::stance::MAX_TOLERANCE)
                    .contains(&v) =>
            {
                Some((
                    Code::NonPhysical,
                    format!(
                        "`{name}` must lie in [{:e}, {:e}] m, found {shown} m",
                        crate::model::stance::MIN_TOLERANCE,
                        crate::model::stance::MAX_TOLERANCE
                    ),
                ))
            }
            _ => None,
        };
        if let Some((code, msg)) = bad {
            self.err(Diagnostic::new(code, span, msg).label("out of range"));
            return None;
        }
        Some(v)
    }

    fn unknown_field(&mut self, name: &Ident, what: &str, known: &[&str]) {
        let hint = did_you_mean(&name.name, known.iter().copied())
            .or_else(|| Some(format!("{what} takes: {}", known.join(", "))));
        self.err(
            Diagnostic::new(
                Code::UnknownField,
                name.span.clone(),
                format!("{what} has no field `{}`", name.name),
            )
            .label("unknown field")
            .maybe_hint(hint),
        );
    }

    fn missing(&mut self, d: &Decl, field: &str, what: &str) {
        self.err(
            Diagnostic::new(
                Code::MissingField,
                d.name.span.clone(),
                format!("{what} `{}` needs `{field}`", d.name.name),
            )
            .label(format!("no `{field}`"))
            .hint(format!("add `{field} = ...` to the block")),
        );
    }

    // ------------------------------------------------------------------ model

    fn model(&mut self, d: &Decl) {
        self.no_header(d);
        let fields = self.fields(d);
        let globals = std::mem::take(&mut self.globals);
        let mut consts = [f64::NAN; 3];
        let mut ok = true;
        let consts_scope = Scope {
            locals: &[],
            globals: &globals,
            model: None,
            place: Place::Constant,
        };
        for (i, (fname, dim)) in [
            ("mass", Dim::MASS),
            ("leg", Dim::LENGTH),
            ("gravity", Dim::ACCELERATION),
        ]
        .into_iter()
        .enumerate()
        {
            match fields.iter().find(|(n, _)| n.name == fname) {
                Some((n, s)) => match self
                    .single(n, s)
                    .and_then(|e| self.constant(e, fname, dim, ValueRule::Physical, &consts_scope))
                {
                    Some(v) => consts[i] = v,
                    None => ok = false,
                },
                None => {
                    self.missing(d, fname, "model");
                    ok = false;
                }
            }
        }
        for (n, _) in &fields {
            if !MODEL_FIELDS.contains(&n.name.as_str()) {
                self.unknown_field(n, "a model", &MODEL_FIELDS);
            }
        }
        let params = match Params::new(consts[0], consts[1], consts[2]) {
            Ok(p) => Some(p),
            Err(e) => {
                if ok {
                    self.err(Diagnostic::new(
                        Code::NonPhysical,
                        d.name.span.clone(),
                        e.to_string(),
                    ));
                }
                None
            }
        };
        let model_consts = params.map(|_| consts);
        // Model lets and the spring law see r, k and the model constants.
        let mut locals = Vec::new();
        let mut spring = Some(Spring::Linear);
        for s in &d.body {
            match s {
                Stmt::Let(l) => {
                    if let Some(b) = self.binding(l, &locals, &globals, model_consts, Place::Spring)
                    {
                        locals.push(b);
                    }
                }
                Stmt::Field { name, .. }
                    if name.name == "spring"
                        && fields
                            .iter()
                            .any(|(n, st)| n.name == "spring" && std::ptr::eq(*st, s)) =>
                {
                    spring = self
                        .single(name, s)
                        .and_then(|e| self.spring(e, &locals, &globals, model_consts, params));
                }
                _ => {}
            }
        }
        self.globals = globals;
        if let (Some(params), Some(spring)) = (params, spring) {
            self.models.push((
                Model {
                    name: d.name.name.clone(),
                    params,
                    spring,
                },
                consts,
            ));
        }
    }

    fn spring(
        &mut self,
        e: &ast::Expr,
        locals: &[Binding],
        globals: &[Binding],
        model: Option<[f64; 3]>,
        params: Option<Params>,
    ) -> Option<Spring> {
        if let ExprKind::Name(n) = &e.kind
            && !locals.iter().chain(globals).any(|b| &b.name == n)
        {
            match n.as_str() {
                "linear" => return Some(Spring::Linear),
                "air" => return Some(Spring::Air),
                _ => {}
            }
        }
        let scope = Scope {
            locals,
            globals,
            model,
            place: Place::Spring,
        };
        let (expr, d) = Lowerer {
            errors: &mut self.errors,
        }
        .lower(e, &scope)?;
        if let Some(d) = d
            && d != Dim::FORCE
        {
            self.err(
                Diagnostic::new(
                    Code::Dimension,
                    e.span.clone(),
                    format!("a spring law must be a force (N), found {d}"),
                )
                .label("not a force")
                .hint("with r in m and k in N/m, `k * (leg - r)` is a force"),
            );
            return None;
        }
        let law = ExprLaw { expr };
        let params = params?;
        if let Err((code, msg)) = spring::check_law(&law, &params) {
            self.err(Diagnostic::new(code, e.span.clone(), msg).label("this law").hint("paper §2.1: f must be positive on (0, leg), decreasing in r, increasing in k, and 0 at r = leg"));
            return None;
        }
        Some(Spring::Expr(law))
    }

    // ------------------------------------------------------------------ gaits and maneuvers

    /// The item named `base` if it is of sort `want`.
    fn resolve_item(&mut self, base: &Ident, want: Keyword, also: Option<Keyword>) -> bool {
        match self.decls.get(&base.name) {
            Some((kw, _)) if *kw == want || Some(*kw) == also => true,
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

    /// Reads a kind's fields into SI values; `None` if any is wrong.
    fn kind_fields(
        &mut self,
        d: &Decl,
        table: &'static [FieldDef],
        exactly: Option<usize>,
        what: &str,
        model: Option<[f64; 3]>,
    ) -> Option<Vec<(&'static str, f64)>> {
        let fields = self.fields(d);
        let globals = std::mem::take(&mut self.globals);
        let mut locals = Vec::new();
        for s in &d.body {
            if let Stmt::Let(l) = s
                && let Some(b) = self.binding(l, &locals, &globals, model, Place::Constant)
            {
                locals.push(b);
            }
        }
        let scope = Scope {
            locals: &locals,
            globals: &globals,
            model,
            place: Place::Constant,
        };
        let mut values = Vec::new();
        let mut ok = true;
        for (n, s) in &fields {
            let Some(def) = table.iter().find(|f| f.name == n.name) else {
                let names: Vec<&str> = table.iter().map(|f| f.name).collect();
                self.unknown_field(n, what, &names);
                ok = false;
                continue;
            };
            match self
                .single(n, s)
                .and_then(|e| self.constant(e, def.name, def.dim, def.rule, &scope))
            {
                Some(v) => values.push((def.name, v)),
                None => ok = false,
            }
        }
        self.globals = globals;
        for def in table.iter().filter(|f| f.required) {
            if !fields.iter().any(|(n, _)| n.name == def.name) {
                self.missing(d, def.name, what);
                ok = false;
            }
        }
        if let Some(n) = exactly
            && ok
            && values.len() != n
        {
            let names: Vec<&str> = table.iter().map(|f| f.name).collect();
            self.err(
                Diagnostic::new(
                    Code::MissingField,
                    d.name.span.clone(),
                    format!(
                        "{what} `{}` needs exactly {n} of {}, found {}",
                        d.name.name,
                        names.join(", "),
                        values.len()
                    ),
                )
                .label("wrong number of fields")
                .hint("periodicity is one equation: the gait stage solves for the value left out"),
            );
            ok = false;
        }
        ok.then_some(values)
    }

    fn gait(&mut self, d: &Decl) {
        let Some((kind, base)) = &d.header else {
            let kinds: Vec<&str> = GAIT_KINDS.iter().map(|k| k.keyword).collect();
            self.err(
                Diagnostic::new(
                    Code::MissingField,
                    d.name.span.clone(),
                    format!("gait `{}` needs a kind and a model", d.name.name),
                )
                .label("no `= kind model`")
                .hint(format!(
                    "write `gait {} = KIND MODEL {{ ... }}` with KIND one of {}",
                    d.name.name,
                    kinds.join(", ")
                )),
            );
            return;
        };
        let Some(def) = GAIT_KINDS.iter().find(|k| k.keyword == kind.name) else {
            let kinds: Vec<&str> = GAIT_KINDS.iter().map(|k| k.keyword).collect();
            let hint = did_you_mean(&kind.name, kinds.iter().copied())
                .or_else(|| Some(format!("gait kinds: {}", kinds.join(", "))));
            self.err(
                Diagnostic::new(
                    Code::UnknownKind,
                    kind.span.clone(),
                    format!("unknown gait kind `{}`", kind.name),
                )
                .label("not a gait kind")
                .maybe_hint(hint),
            );
            return;
        };
        if !self.resolve_item(base, Keyword::Model, None) {
            return;
        }
        // A model that failed its own checks has been reported already; checking the gait
        // against it would only add errors that follow from those.
        let Some(model) = self
            .models
            .iter()
            .find(|(m, _)| m.name == base.name)
            .map(|(_, c)| *c)
        else {
            return;
        };
        let what = format!("a {} gait", def.keyword);
        let Some(values) = self.kind_fields(d, def.fields, def.exactly, &what, Some(model)) else {
            return;
        };
        let params = (def.build)(&Values(&values));
        self.gaits.push((
            Gait {
                name: d.name.name.clone(),
                span: d.name.span.clone(),
                model: base.name.clone(),
                kind: def.kind,
                params,
            },
            def,
        ));
    }

    fn maneuver(&mut self, d: &Decl) {
        let kinds: Vec<&str> = MANEUVER_KINDS.iter().map(|k| k.keyword).collect();
        let Some((kind, base)) = &d.header else {
            self.err(
                Diagnostic::new(
                    Code::MissingField,
                    d.name.span.clone(),
                    format!("maneuver `{}` needs a kind and a gait", d.name.name),
                )
                .label("no `= kind gait`")
                .hint(format!(
                    "write `maneuver {} = KIND GAIT {{ ... }}` with KIND one of {}",
                    d.name.name,
                    kinds.join(", ")
                )),
            );
            return;
        };
        let Some(def) = MANEUVER_KINDS.iter().find(|k| k.keyword == kind.name) else {
            let hint = did_you_mean(&kind.name, kinds.iter().copied())
                .or_else(|| Some(format!("maneuver kinds: {}", kinds.join(", "))));
            self.err(
                Diagnostic::new(
                    Code::UnknownKind,
                    kind.span.clone(),
                    format!("unknown maneuver kind `{}`", kind.name),
                )
                .label("not a maneuver kind")
                .maybe_hint(hint),
            );
            return;
        };
        if !self.resolve_item(base, Keyword::Gait, None) {
            return;
        }
        // A gait that failed its own checks has been reported already.
        let Some(model) = self
            .gaits
            .iter()
            .find(|(g, _)| g.name == base.name)
            .and_then(|(g, _)| self.models.iter().find(|(m, _)| m.name == g.model))
            .map(|(_, c)| *c)
        else {
            return;
        };
        let what = format!("a {} maneuver", def.keyword);
        let Some(values) = self.kind_fields(d, def.fields, None, &what, Some(model)) else {
            return;
        };
        let params = (def.build)(&Values(&values));
        self.maneuvers.push(Maneuver {
            name: d.name.name.clone(),
            gait: base.name.clone(),
            kind: def.kind,
            params,
        });
    }

    // ------------------------------------------------------------------ problems

    fn problem(&mut self, d: &Decl) {
        self.no_header(d);
        let fields = self.fields(d);
        let get = |name: &str| fields.iter().find(|(n, _)| n.name == name).copied();
        for (n, _) in &fields {
            if !PROBLEM_FIELDS.contains(&n.name.as_str()) {
                self.unknown_field(n, "a problem", &PROBLEM_FIELDS);
            }
        }
        let errors_before = self.errors.len();

        // gait = GAIT | MANEUVER
        let mut gait_name = None;
        let mut maneuver = None;
        let gait_span = get("gait").map_or(d.name.span.clone(), |(_, s)| s.span().clone());
        match get("gait") {
            None => self.missing(d, "gait", "problem"),
            Some((n, s)) => {
                if let Some(e) = self.single(n, s) {
                    match &e.kind {
                        ExprKind::Name(g) => {
                            let id = Ident {
                                name: g.clone(),
                                span: e.span.clone(),
                            };
                            if self.resolve_item(&id, Keyword::Gait, Some(Keyword::Maneuver)) {
                                if let Some(m) = self.maneuvers.iter().find(|m| &m.name == g) {
                                    maneuver = Some(m.name.clone());
                                    gait_name = Some(m.gait.clone());
                                } else {
                                    gait_name = Some(g.clone());
                                }
                            }
                        }
                        _ => self.err(
                            Diagnostic::new(
                                Code::WrongSort,
                                e.span.clone(),
                                "`gait` must name a gait or a maneuver",
                            )
                            .label("not a name"),
                        ),
                    }
                }
            }
        }
        let gait = gait_name
            .as_ref()
            .and_then(|g| self.gaits.iter().find(|(x, _)| &x.name == g))
            .map(|(g, def)| (g.clone(), *def));
        // The gait (or maneuver) exists but failed its own checks: those errors say it all.
        let named = get("gait").and_then(|(n, s)| match s {
            Stmt::Field { values, .. } => match values.first().map(|v| &v.kind) {
                Some(ExprKind::Name(g)) => Some((n, g.clone())),
                _ => None,
            },
            _ => None,
        });
        if let Some((_, g)) = &named
            && gait.is_none()
            && self
                .decls
                .get(g)
                .is_some_and(|(k, _)| matches!(k, Keyword::Gait | Keyword::Maneuver))
        {
            return;
        }
        let model = gait
            .as_ref()
            .and_then(|(g, _)| self.models.iter().find(|(m, _)| m.name == g.model))
            .map(|(m, c)| (m.name.clone(), *c));
        let model_consts = model.as_ref().map(|(_, c)| *c);
        let globals = std::mem::take(&mut self.globals);
        let cscope = Scope {
            locals: &[],
            globals: &globals,
            model: model_consts,
            place: Place::Constant,
        };

        // horizon
        let horizon = match get("horizon") {
            None => {
                self.missing(d, "horizon", "problem");
                None
            }
            Some((n, s)) => self
                .single(n, s)
                .and_then(|e| self.constant(e, "horizon", Dim::NONE, ValueRule::Count, &cscope))
                .and_then(|v| {
                    if (1.0..=MAX_HORIZON as f64).contains(&v) {
                        // Whole and within 1..=MAX_HORIZON (checked): the cast is exact.
                        Some(v as usize)
                    } else {
                        self.err(
                            Diagnostic::new(
                                Code::NotInteger,
                                s.span().clone(),
                                format!(
                                    "`horizon` must be from 1 to {MAX_HORIZON} steps, found {v}"
                                ),
                            )
                            .label("out of range"),
                        );
                        None
                    }
                }),
        };

        // chart
        let chart = match get("chart") {
            None => Some(
                gait.as_ref()
                    .map_or(Chart::Angles, |(_, def)| def.default_chart),
            ),
            Some((n, s)) => self
                .single(n, s)
                .and_then(|e| self.option(e, "chart", &Chart::ALL)),
        };
        let chart_v = chart.unwrap_or(Chart::Angles);
        let chart_name = Chart::ALL
            .iter()
            .find(|(c, _)| *c == chart_v)
            .map_or("angles", |(_, n)| *n);
        // actuation { … }: controls beyond the chart's four (Appendix B)
        let (actuation, extra_controls) = self.actuation(get("actuation"), &cscope);
        let step_controls: Vec<Control> = chart_v
            .controls()
            .into_iter()
            .chain(extra_controls)
            .collect();

        // free / hold
        let free = self.free_controls(
            d,
            get("free"),
            get("hold"),
            &step_controls,
            chart_name,
            gait.as_ref().and_then(|(_, def)| def.default_free),
        );

        if let (Some(h), Some((n, s))) = (horizon, get("horizon"))
            && h.saturating_mul(free.len()) > MAX_UNKNOWNS
        {
            self.err(
                Diagnostic::new(
                    Code::TooLarge,
                    s.span().clone(),
                    format!(
                        "{h} steps of {} free control{} make {} unknowns: at most {MAX_UNKNOWNS} are allowed",
                        free.len(),
                        if free.len() == 1 { "" } else { "s" },
                        h * free.len()
                    ),
                )
                .label("too many unknowns")
                .hint(format!(
                    "`{}` may have at most {} steps with these free controls; hold some controls or shorten the horizon",
                    n.name,
                    MAX_UNKNOWNS / free.len().max(1)
                )),
            );
        }
        let has_centre = gait.as_ref().is_some_and(|(_, def)| def.has_centre);
        // An invalid horizon was reported; do not add index errors measured against a guess.
        let horizon_v = horizon.unwrap_or(usize::MAX);
        let controls = Controls {
            horizon: horizon_v,
            chart: &step_controls,
            chart_name,
            free: &free,
        };

        // fit { a = … }: parameters visible to the lets, criteria and synergies below.
        let (params, mut locals) = self.fit_params(get("fit"), &cscope);
        // problem lets, in order
        for s in &d.body {
            if let Stmt::Let(l) = s
                && let Some(b) = self.binding(
                    l,
                    &locals,
                    &globals,
                    model_consts,
                    Place::ProblemLet {
                        has_centre,
                        controls,
                    },
                )
            {
                locals.push(b);
            }
        }

        // correct = PRESET | correct { criteria }
        let mut preset = None;
        let mut criteria = Vec::new();
        match get("correct") {
            None => self.missing(d, "correct", "problem"),
            Some((n, Stmt::Block { entries, .. })) => {
                let _ = n;
                let scope = Scope {
                    locals: &locals,
                    globals: &globals,
                    model: model_consts,
                    place: Place::Criterion { has_centre },
                };
                for e in entries {
                    if let Some(c) = self.criterion(e, &scope) {
                        criteria.push(c);
                    }
                }
                if entries.is_empty() {
                    self.err(
                        Diagnostic::new(
                            Code::MissingField,
                            n.span.clone(),
                            "`correct` lists no criteria",
                        )
                        .label("empty")
                        .hint("write a preset (`correct = path`) or expressions of the final apex"),
                    );
                }
            }
            Some((n, s)) => {
                let names: Vec<(CriteriaPreset, &str)> =
                    CRITERIA_PRESETS.iter().map(|(p, n, _)| (*p, *n)).collect();
                if let Some(p) = self
                    .single(n, s)
                    .and_then(|e| self.option(e, "correct", &names))
                {
                    preset = Some(p);
                    if let Some((_, _, comps)) = CRITERIA_PRESETS.iter().find(|(q, _, _)| *q == p) {
                        criteria = comps
                            .iter()
                            .map(|a| Criterion {
                                name: a.name().to_string(),
                                expr: Expr::Slot(Slot::Apex(*a)),
                                span: s.span().clone(),
                            })
                            .collect();
                    }
                }
            }
        }

        // synergies { lhs = rhs ... }
        let mut synergies = Vec::new();
        if let Some((n, s)) = get("synergies") {
            match s {
                Stmt::Block { entries, .. } => {
                    let scope = Scope {
                        locals: &locals,
                        globals: &globals,
                        model: model_consts,
                        place: Place::Synergy(controls),
                    };
                    let mut k = 0;
                    while k < entries.len() {
                        let e = &entries[k];
                        let Some(r) = &e.repeat else {
                            synergies.extend(self.synergy(e, &scope));
                            k += 1;
                            continue;
                        };
                        // The entries of one loop, unrolled step by step: for every j, all of
                        // its entries in order, as they would be written out.
                        let group = entries[k..]
                            .iter()
                            .take_while(|x| x.repeat.as_ref().is_some_and(|q| q.span == r.span))
                            .count();
                        let before = self.errors.len();
                        for x in self.unroll(&entries[k..k + group], r, horizon) {
                            synergies.extend(self.synergy(&x, &scope));
                            // One report per mistake, not one per step.
                            if self.errors.len() > before {
                                break;
                            }
                        }
                        k += group;
                    }
                }
                _ => self.block_expected(n, "synergies"),
            }
        }

        // family { ... }: candidate synergy sets for `slipc synergies` (family.rs)
        let unknown_slots: Vec<Slot> = (0..horizon.unwrap_or(0))
            .flat_map(|step| free.iter().map(move |&var| Slot::Control { var, step }))
            .collect();
        let family = get("family").and_then(|(n, s)| {
            let scope = Scope {
                locals: &locals,
                globals: &globals,
                model: model_consts,
                place: Place::Synergy(controls),
            };
            let cx = family::Context {
                unknowns: &unknown_slots,
                criteria: criteria.len(),
                fixed: synergies.len(),
            };
            self.family(n, s, &scope, &cx)
        });

        // solver { ... } and integrator { ... }
        let mut solver = SolverSettings::default();
        if let Some((n, s)) = get("solver") {
            for (k, v) in self.settings(n, s, &SOLVER_SETTINGS, &cscope) {
                match k {
                    "tolerance" => solver.tolerance = v,
                    // Whole, from 1 to MAX_ITERATIONS (checked): the cast is exact.
                    "max_iterations" => solver.max_iterations = v as usize,
                    "min_increment" => solver.min_increment = v,
                    _ => solver.initial_increment = v,
                }
            }
        }
        let mut integrator = IntegratorSettings::default();
        if let Some((n, s)) = get("integrator") {
            for (_, v) in self.settings(n, s, &INTEGRATOR_SETTINGS, &cscope) {
                integrator.tolerance = v;
            }
        }
        self.globals = globals;

        self.repeated(
            &criteria,
            |c| (c.expr.to_string(), c.span.clone()),
            "criterion",
        );
        self.repeated(
            &synergies,
            |y| (y.residual.to_string(), y.span.clone()),
            "synergy",
        );
        if self.errors.len() > errors_before {
            return;
        }
        let (Some((gait, _)), Some((model, _)), Some(horizon), Some(chart)) =
            (gait, model, horizon, chart)
        else {
            return;
        };
        let held: Vec<Control> = step_controls
            .iter()
            .copied()
            .filter(|c| !free.contains(c))
            .collect();
        let unknowns = (0..horizon)
            .flat_map(|step| free.iter().map(move |&var| Slot::Control { var, step }))
            .collect();
        let condition_1 = Condition1::count(free.len(), horizon, criteria.len(), synergies.len());
        self.problems.push(Problem {
            name: d.name.name.clone(),
            span: d.name.span.clone(),
            gait: gait.name,
            gait_span,
            maneuver,
            model,
            horizon,
            chart,
            free,
            held,
            unknowns,
            preset,
            criteria,
            synergies,
            solver,
            integrator,
            condition_1,
            family,
            params,
            actuation,
        });
    }

    /// A repeated criterion or synergy adds an equation but no information: the Jacobian
    /// would be singular by construction.
    fn repeated<T>(&mut self, items: &[T], key: impl Fn(&T) -> (String, Span), what: &str) {
        let keys: Vec<(String, Span)> = items.iter().map(key).collect();
        for (i, (k, span)) in keys.iter().enumerate() {
            if let Some((_, first)) = keys[..i].iter().find(|(j, _)| j == k) {
                let hint = format!("the same {what} is at {}", self.where_(first));
                self.err(
                    Diagnostic::new(
                        Code::Duplicate,
                        span.clone(),
                        format!("this {what} repeats an earlier one"),
                    )
                    .label("repeated")
                    .hint(hint),
                );
            }
        }
    }

    fn block_expected(&mut self, n: &Ident, what: &str) {
        self.err(
            Diagnostic::new(
                Code::UnknownField,
                n.span.clone(),
                format!("`{what}` is a block, not a field"),
            )
            .label("field")
            .hint(format!("write `{what} {{ ... }}`")),
        );
    }

    /// A bare word that must be one of `options`.
    fn option<T: Copy>(&mut self, e: &ast::Expr, field: &str, options: &[(T, &str)]) -> Option<T> {
        let names: Vec<&str> = options.iter().map(|(_, n)| *n).collect();
        let word = match &e.kind {
            ExprKind::Name(w) => w.as_str(),
            _ => "",
        };
        if let Some((v, _)) = options.iter().find(|(_, n)| *n == word) {
            return Some(*v);
        }
        let hint = did_you_mean(word, names.iter().copied())
            .or_else(|| Some(format!("`{field}` is one of: {}", names.join(", "))));
        self.err(
            Diagnostic::new(
                Code::InvalidOption,
                e.span.clone(),
                format!("`{field}` must be one of {}", names.join(", ")),
            )
            .label("not an option")
            .maybe_hint(hint),
        );
        None
    }

    /// The free controls in chart order, from `free = ...` or `hold = ...` or the default.
    fn free_controls(
        &mut self,
        d: &Decl,
        free: Option<(&Ident, &Stmt)>,
        hold: Option<(&Ident, &Stmt)>,
        chart: &[Control],
        chart_name: &str,
        default: Option<&[Control]>,
    ) -> Vec<Control> {
        if let (Some(_), Some((h, _))) = (free, hold) {
            self.err(
                Diagnostic::new(
                    Code::FreeAndHold,
                    h.span.clone(),
                    "both `free` and `hold` are given",
                )
                .label("say one")
                .hint("`hold` lists what `free` leaves out; keep one of them"),
            );
            return chart.to_vec();
        }
        let listed = |this: &mut Self, (n, s): (&Ident, &Stmt)| -> Vec<Control> {
            let values = match s {
                Stmt::Field { values, .. } => values.as_slice(),
                _ => {
                    this.err(
                        Diagnostic::new(
                            Code::UnknownField,
                            n.span.clone(),
                            format!("`{}` is a list, not a block", n.name),
                        )
                        .label("block")
                        .hint(format!("write `{} = kc, kd`", n.name)),
                    );
                    return Vec::new();
                }
            };
            let mut out = Vec::new();
            for v in values {
                let ExprKind::Name(w) = &v.kind else {
                    this.err(
                        Diagnostic::new(
                            Code::InvalidOption,
                            v.span.clone(),
                            "expected a control name",
                        )
                        .label("not a control")
                        .hint(format!(
                            "the {chart_name} chart's controls are {}",
                            names(chart)
                        )),
                    );
                    continue;
                };
                match resolve::control_by_name(w) {
                    Some(c) if chart.contains(&c) => {
                        if out.contains(&c) {
                            this.err(
                                Diagnostic::new(
                                    Code::Duplicate,
                                    v.span.clone(),
                                    format!("`{w}` is listed twice"),
                                )
                                .label("again"),
                            );
                        } else {
                            out.push(c);
                        }
                    }
                    Some(_) => {
                        let other = if chart_name == "angles" {
                            "foot"
                        } else {
                            "angles"
                        };
                        this.err(
                            Diagnostic::new(
                                Code::OutOfContext,
                                v.span.clone(),
                                format!(
                                    "control `{w}` is not in the {chart_name} chart ({})",
                                    names(chart)
                                ),
                            )
                            .label("other chart")
                            .hint(format!("write `chart = {other}` to use it")),
                        );
                    }
                    None => {
                        let hint = did_you_mean(w, chart.iter().map(|c| c.name())).or_else(|| {
                            Some(format!(
                                "the {chart_name} chart's controls are {}",
                                names(chart)
                            ))
                        });
                        this.err(
                            Diagnostic::new(
                                Code::UnknownName,
                                v.span.clone(),
                                format!("`{w}` is not a control"),
                            )
                            .label("not a control")
                            .maybe_hint(hint),
                        );
                    }
                }
            }
            out
        };
        let chosen: Vec<Control> = match (free, hold) {
            (Some(f), _) => listed(self, f),
            (None, Some(h)) => {
                let held = listed(self, h);
                chart
                    .iter()
                    .copied()
                    .filter(|c| !held.contains(c))
                    .collect()
            }
            (None, None) => match default {
                Some(dflt) if dflt.iter().all(|c| chart.contains(c)) => dflt.to_vec(),
                _ => chart.to_vec(),
            },
        };
        let ordered: Vec<Control> = chart
            .iter()
            .copied()
            .filter(|c| chosen.contains(c))
            .collect();
        if ordered.is_empty() && (free.is_some() || hold.is_some()) {
            let span = free
                .or(hold)
                .map_or(d.name.span.clone(), |(n, _)| n.span.clone());
            self.err(
                Diagnostic::new(Code::NoUnknowns, span, "no control is left free")
                    .label("no unknowns")
                    .hint("a deadbeat problem needs at least one free control"),
            );
        }
        ordered
    }

    fn criterion(&mut self, e: &ast::Entry, scope: &Scope) -> Option<Criterion> {
        if e.sides.len() != 1 {
            self.err(
                Diagnostic::new(
                    Code::InvalidOption,
                    e.span.clone(),
                    "a criterion is an expression, not an equation",
                )
                .label("equation")
                .hint("its target is its value at the reference apex: write just the expression"),
            );
            return None;
        }
        let side = &e.sides[0];
        let (expr, _) = Lowerer {
            errors: &mut self.errors,
        }
        .lower(side, scope)?;
        if !expr.slots().iter().any(|s| matches!(s, Slot::Apex(_))) {
            self.err(
                Diagnostic::new(
                    Code::SynergyConstant,
                    side.span.clone(),
                    "this criterion does not depend on the final apex",
                )
                .label("constant")
                .hint("use x, xd, y, yd or z"),
            );
            return None;
        }
        let name = e
            .label
            .as_ref()
            .map_or_else(|| expr.to_string(), |l| l.name.clone());
        Some(Criterion {
            name,
            expr,
            span: e.span.clone(),
        })
    }

    /// The value of a loop bound: a whole number, or `horizon` shifted by one.
    fn bound(&mut self, b: &ast::Bound, horizon: Option<usize>) -> Option<i64> {
        match b {
            ast::Bound::Int { value, .. } => i64::try_from(*value).ok(),
            ast::Bound::Name { name, offset, .. } if name.name == "horizon" => horizon
                .and_then(|h| i64::try_from(h).ok())
                .map(|h| h + offset),
            ast::Bound::Name { name, .. } => {
                self.err(
                    Diagnostic::new(
                        Code::UnknownName,
                        name.span.clone(),
                        format!("`{}` cannot bound a loop", name.name),
                    )
                    .label("not a bound")
                    .hint("a loop bound is a whole number or `horizon`, optionally `horizon - n`"),
                );
                None
            }
        }
    }

    /// The entries of `for var in from..to { body }`, step by step, with the loop variable's
    /// indices replaced by the step (spans stay on the loop's text).
    fn unroll(
        &mut self,
        body: &[ast::Entry],
        r: &ast::Repeat,
        horizon: Option<usize>,
    ) -> Vec<ast::Entry> {
        // An invalid horizon was reported already.
        let (Some(from), Some(to)) = (self.bound(&r.from, horizon), self.bound(&r.to, horizon))
        else {
            return Vec::new();
        };
        if from >= to || from < 0 {
            self.err(
                Diagnostic::new(
                    Code::IndexRange,
                    r.header.clone(),
                    format!(
                        "the loop runs no step: `{}` goes from {from} up to, not including, {to}",
                        r.var.name
                    ),
                )
                .label("empty or negative range")
                .hint("steps are 0 to horizon - 1: e.g. `for j in 1..horizon` for every step but the first"),
            );
            return Vec::new();
        }
        let mut out = Vec::new();
        for j in from..to {
            for e in body {
                let mut x = e.clone();
                x.repeat = None;
                let mut bad = None;
                for side in &mut x.sides {
                    substitute(side, &r.var.name, j, &mut bad);
                }
                if let Some((span, step)) = bad {
                    self.err(
                        Diagnostic::new(
                            Code::IndexRange,
                            span,
                            format!(
                                "at {} = {j} this is step {step}, before the first",
                                r.var.name
                            ),
                        )
                        .label("negative step")
                        .hint("start the loop later, e.g. `for j in 1..horizon` with `kc[j-1]`"),
                    );
                    return out;
                }
                out.push(x);
            }
        }
        out
    }

    fn synergy(&mut self, e: &ast::Entry, scope: &Scope) -> Vec<Synergy> {
        if e.sides.len() < 2 {
            self.err(
                Diagnostic::new(
                    Code::InvalidOption,
                    e.span.clone(),
                    "a synergy is an equation",
                )
                .label("no `=`")
                .hint("write `lhs = rhs`, e.g. `kc[0] = k*`"),
            );
            return Vec::new();
        }
        let mut sides = Vec::new();
        for s in &e.sides {
            match (Lowerer {
                errors: &mut self.errors,
            })
            .lower(s, scope)
            {
                Some(l) => sides.push((l, s.span.clone())),
                None => return Vec::new(),
            }
        }
        let Some(((last, last_dim), last_span)) = sides.pop() else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for ((side, dim), span) in sides {
            if !(Lowerer {
                errors: &mut self.errors,
            })
            .equation_dims(dim, last_dim, span.start..last_span.end)
            {
                continue;
            }
            let text = format!("{side} = {last}");
            let side_copy = side.clone();
            let residual = Expr::binary(Func2::Sub, side, last.clone());
            if !residual
                .slots()
                .iter()
                .any(|s| matches!(s, Slot::Control { .. }))
            {
                self.err(
                    Diagnostic::new(
                        Code::SynergyConstant,
                        span.start..last_span.end,
                        "this synergy involves no control",
                    )
                    .label("constant equation")
                    .hint("a synergy constrains the unknown controls, e.g. `kd[1] = k*`"),
                );
                continue;
            }
            out.push(Synergy {
                text,
                residual,
                span: span.start..last_span.end,
                lhs: side_copy,
                rhs: last.clone(),
            });
        }
        out
    }

    /// `name { key = value ... }` settings, each a constant checked by `rule`.
    fn settings(
        &mut self,
        n: &Ident,
        s: &Stmt,
        table: &[(&'static str, ValueRule, Dim)],
        scope: &Scope,
    ) -> Vec<(&'static str, f64)> {
        let Stmt::Block { entries, .. } = s else {
            self.block_expected(n, &n.name);
            return Vec::new();
        };
        let names: Vec<&str> = table.iter().map(|(k, _, _)| *k).collect();
        let mut out: Vec<(&'static str, f64)> = Vec::new();
        for e in entries {
            let key = match (e.sides.as_slice(), &e.label) {
                ([k, _], None) => match &k.kind {
                    ExprKind::Name(w) => Some((w.clone(), k.span.clone())),
                    _ => None,
                },
                _ => None,
            };
            let Some((key, kspan)) = key else {
                self.err(
                    Diagnostic::new(
                        Code::InvalidOption,
                        e.span.clone(),
                        format!("`{}` settings are `name = value`", n.name),
                    )
                    .label("not a setting")
                    .hint(format!("settings: {}", names.join(", "))),
                );
                continue;
            };
            let Some((k, rule, dim)) = table.iter().find(|(k, _, _)| *k == key) else {
                let id = Ident {
                    name: key,
                    span: kspan,
                };
                self.unknown_field(&id, &format!("`{}`", n.name), &names);
                continue;
            };
            if out.iter().any(|(x, _)| x == k) {
                self.err(
                    Diagnostic::new(Code::Duplicate, kspan, format!("`{k}` is given twice"))
                        .label("again"),
                );
                continue;
            }
            if let Some(v) = self.constant(&e.sides[1], k, *dim, *rule, scope) {
                out.push((k, v));
            }
        }
        out
    }
}

/// The smallest turn per step of a circle gait (rad): below it the circle's centre is too far
/// away to be computed from the step (a radius of about 10^4 step lengths).
pub const MIN_TURN: f64 = 1e-4;

/// A number for a message: plain, or in exponent form when tiny or huge.
fn num(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e9).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

fn names(chart: &[Control]) -> String {
    chart
        .iter()
        .map(|c| c.name())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Replace `name[var + offset]` by `name[j + offset]` throughout `e`; a negative step is
/// left for the caller to report (`bad`).
fn substitute(e: &mut ast::Expr, var: &str, j: i64, bad: &mut Option<(Span, i64)>) {
    match &mut e.kind {
        ExprKind::LoopIndex {
            name,
            var: v,
            offset,
        } if v.name == var => {
            let step = j + *offset;
            match usize::try_from(step) {
                Ok(index) => {
                    e.kind = ExprKind::Index {
                        name: name.clone(),
                        index,
                    }
                }
                Err(_) => *bad = Some((e.span.clone(), step)),
            }
        }
        ExprKind::Neg(a) => substitute(a, var, j, bad),
        ExprKind::Binary { lhs, rhs, .. } => {
            substitute(lhs, var, j, bad);
            substitute(rhs, var, j, bad);
        }
        ExprKind::Call { args, .. } => {
            for a in args {
                substitute(a, var, j, bad);
            }
        }
        _ => {}
    }
}
