//! Resolve names and dimensions: syntax-tree expressions → expression IR. Resolves names in a
//! context, inlines `let` bindings, folds constants, converts units to SI and checks
//! dimensions.
//!
//! Named for what it decides (what each name means, in which unit), not for the step's shape:
//! the pipeline's lowering stage is `src/lower/` (`Spec` → `TargetMap`), which this file has
//! nothing to do with. Its [`Lowerer`] lowers in the compiler's general sense only (syntax to
//! IR, inside `check`).
//!
//! Owns the rules of what a name means where (a spring law sees `r` and `k`, a criterion the
//! final apex, a synergy the controls) and the dimension rules: a number without a unit is a
//! plain number that takes whatever dimension its use needs, so checking happens wherever
//! units or dimensioned variables meet. It must not know about items or fields (`check`).
//!
//! Every name it resolves is recorded with the meaning it gave it, and every expression with
//! the scope it was lowered in, in the symbol table (`symbols.rs`); a name it refuses is not.

use super::symbols::{Meaning, Symbols};
use super::units::{Dim, unit_value};
use crate::diag::{Code, Diagnostic, Span, did_you_mean};
use crate::expr::{
    ApexVar, Control, Expr, FUNCTION_NAMES, Func1, Func2, GaitConst, ParamName, Reference, Slot,
};
use crate::syntax::ast::{self, BinOp, ExprKind};

/// The dimension of a lowered expression: `None` for a plain number (dimension-flexible).
pub type DimOf = Option<Dim>;

/// A `let` binding, lowered where it was defined.
#[derive(Debug, Clone)]
pub struct Binding {
    pub name: String,
    /// Where the name is defined (its key in the symbol table, [`super::symbols`]).
    pub at: Span,
    pub expr: Expr,
    pub dim: DimOf,
}

/// What variables an expression may use.
#[derive(Debug, Clone, Copy)]
pub enum Place<'a> {
    /// Only constants: numbers, `let`s, model constants.
    Constant,
    /// A spring law: `r`, `k`.
    Spring,
    /// A correction criterion: the final apex, reference values, gait constants.
    Criterion { has_centre: bool },
    /// A synergy: controls (free ones, steps < horizon) and reference values.
    Synergy(Controls<'a>),
    /// A `let` in a problem: anything a criterion or synergy may use, checked at each use.
    ProblemLet {
        has_centre: bool,
        controls: Controls<'a>,
    },
    /// An equation of a declared hybrid model: its states, velocities, discrete states and
    /// controls (bound as locals), its parameters.
    Hybrid,
    /// A criterion or a synergy of a problem on a declared hybrid model: its section
    /// coordinates (criteria; bound as locals), its controls indexed by step and their
    /// reference values (`name[j]`, `name*`), its parameters.
    Declared(&'a DeclaredControls),
}

/// Which expression of a problem on a declared model is being resolved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeclaredUse {
    /// A criterion: the final section's coordinates and reference values.
    Criterion,
    /// A synergy: the controls by step and reference values.
    Synergy,
    /// A `let` of the problem: anything a criterion or a synergy may use, checked at each
    /// use (as the built-in's `Place::ProblemLet`).
    Let,
}

/// The controls a criterion or synergy of a problem on a declared model may name.
#[derive(Debug, Clone, PartialEq)]
pub struct DeclaredControls {
    /// What the expression is.
    pub using: DeclaredUse,
    /// The model's controls in order, with their dimensions.
    pub controls: Vec<(String, Dim)>,
    /// Where each control's name is declared (its key in the symbol table).
    pub defined: Vec<Span>,
    /// Positions (in `controls`) of the problem's free controls.
    pub free: Vec<usize>,
    pub horizon: usize,
    /// The model's name, for messages.
    pub model: String,
}

#[derive(Debug, Clone, Copy)]
pub struct Controls<'a> {
    pub horizon: usize,
    /// Every control of a step: the chart's four, then the actuation's.
    pub chart: &'a [Control],
    pub chart_name: &'a str,
    pub free: &'a [Control],
}

/// Where names are looked up: local lets, then top-level lets, then model constants.
pub struct Scope<'a> {
    pub locals: &'a [Binding],
    pub globals: &'a [Binding],
    /// `mass`, `leg`, `gravity` of the model in reach, SI.
    pub model: Option<[f64; 3]>,
    pub place: Place<'a>,
}

pub const MODEL_CONSTS: [(&str, Dim); 3] = [
    ("mass", Dim::MASS),
    ("leg", Dim::LENGTH),
    ("gravity", Dim::ACCELERATION),
];

pub fn apex_dim(a: ApexVar) -> Dim {
    match a {
        ApexVar::X | ApexVar::Y | ApexVar::Z => Dim::LENGTH,
        ApexVar::Xd | ApexVar::Yd => Dim::SPEED,
    }
}

pub fn control_dim(c: Control) -> Dim {
    match c {
        Control::Theta | Control::Phi => Dim::NONE,
        Control::Fx | Control::Fy => Dim::LENGTH,
        Control::Kc | Control::Kd | Control::Switch(_) => Dim::STIFFNESS,
        Control::RestLength => Dim::LENGTH,
    }
}

pub fn control_by_name(name: &str) -> Option<Control> {
    Control::ALL.into_iter().find(|c| c.name() == name)
}

fn apex_by_name(name: &str) -> Option<ApexVar> {
    ApexVar::ALL.into_iter().find(|a| a.name() == name)
}

fn gait_const_by_name(name: &str) -> Option<GaitConst> {
    [GaitConst::CentreX, GaitConst::CentreY, GaitConst::Radius]
        .into_iter()
        .find(|g| g.name() == name)
}

fn reference_by_name(name: &str) -> Option<Reference> {
    if name == "k" {
        return Some(Reference::K);
    }
    control_by_name(name).map(Reference::Control)
}

const REFERENCE_NAMES: [&str; 7] = ["theta", "phi", "fx", "fy", "kc", "kd", "k"];

fn reference_dim(r: Reference) -> Dim {
    match r {
        Reference::Control(c) => control_dim(c),
        Reference::K => Dim::STIFFNESS,
    }
}

type Lowered = Option<(Expr, DimOf)>;

/// The most operations (IR nodes) an expression may have after inlining `let` bindings.
pub const MAX_NODES: usize = 10_000;

/// Whether `e` has more than `limit` nodes; stops counting past the limit, so the cost is
/// bounded by the limit whatever the size of `e`.
fn nodes_beyond(e: &Expr, limit: usize) -> bool {
    let mut stack = vec![e];
    let mut count = 0usize;
    while let Some(x) = stack.pop() {
        count += 1;
        if count > limit {
            return true;
        }
        match x {
            Expr::Const(_) | Expr::Slot(_) => {}
            Expr::Unary(_, a) | Expr::Powi(a, _) | Expr::Powf(a, _) => stack.push(a),
            Expr::Binary(_, a, b) => {
                stack.push(a);
                stack.push(b);
            }
        }
    }
    false
}

/// Lowers expressions, collecting diagnostics and recording every name it resolves and the
/// scope of every expression it is given in the symbol table.
pub struct Lowerer<'e> {
    pub errors: &'e mut Vec<Diagnostic>,
    pub symbols: &'e mut Symbols,
}

impl Lowerer<'_> {
    fn err(&mut self, d: Diagnostic) -> Lowered {
        self.errors.push(d);
        None
    }

    /// Lower an expression in `scope` (recorded as the expression's scope).
    pub fn lower(&mut self, e: &ast::Expr, scope: &Scope) -> Lowered {
        self.symbols.scope(&e.span, scope);
        self.lower_part(e, scope)
    }

    /// Lower an expression or a part of one.
    fn lower_part(&mut self, e: &ast::Expr, scope: &Scope) -> Lowered {
        let span = e.span.clone();
        let lowered = self.lower_unbounded(e, scope)?;
        // Inlining `let`s copies their expressions: bindings that each use the previous one
        // twice double at every step. Bound the result where it is built, before it grows.
        if nodes_beyond(&lowered.0, MAX_NODES) {
            return self.err(
                Diagnostic::new(
                    Code::ExpansionTooLarge,
                    span,
                    format!(
                        "this expression has more than {MAX_NODES} operations once its `let` bindings are inlined"
                    ),
                )
                .label("too large when expanded")
                .hint("bindings that each use the previous one several times grow exponentially: use fewer nested uses"),
            );
        }
        // A constant part of a criterion or synergy that folds to NaN or infinity (`1 / 0`)
        // would only be found at the reference; say where it is now.
        if let Expr::Const(c) = lowered.0
            && !c.is_finite()
            && matches!(
                scope.place,
                Place::Criterion { .. } | Place::Synergy(_) | Place::ProblemLet { .. }
            )
        {
            return self.err(
                Diagnostic::new(
                    Code::NotFinite,
                    span,
                    format!(
                        "this constant is {}",
                        super::spring::non_finite(c)
                    ),
                )
                .label("not finite")
                .hint("check for a division by zero, the square root or log of a negative number, or an overflow"),
            );
        }
        Some(lowered)
    }

    fn lower_unbounded(&mut self, e: &ast::Expr, scope: &Scope) -> Lowered {
        let span = e.span.clone();
        match &e.kind {
            ExprKind::Number { value, unit } => match unit {
                None => Some((Expr::Const(*value), None)),
                Some(u) => match unit_value(&u.factors) {
                    Some((scale, dim)) => Some((Expr::Const(value * scale), Some(dim))),
                    None => self.err(
                        Diagnostic::new(
                            Code::BadUnit,
                            u.span.clone(),
                            format!("unit `{}` is out of range", u.text),
                        )
                        .label("unit")
                        .hint("unit powers are whole numbers from -9 to 9"),
                    ),
                },
            },
            ExprKind::Name(n) => self.name(n, span, scope),
            ExprKind::Reference(n) => self.reference(n, span, scope),
            ExprKind::Index { name, index } => self.index(name, *index, span, scope),
            // Loops are unrolled before resolving: a loop index left over names no loop.
            ExprKind::LoopIndex { var, .. } => self.err(
                Diagnostic::new(
                    Code::UnknownName,
                    var.span.clone(),
                    format!("`{}` is not the variable of an enclosing `for`", var.name),
                )
                .label("no loop defines it")
                .hint("write the step as a number (`kd[1]`), or inside `for j in 0..horizon { … }` use its variable"),
            ),
            ExprKind::Call { func, args } => self.call(func, args, span, scope),
            ExprKind::Neg(a) => {
                let (a, d) = self.lower_part(a, scope)?;
                Some((Expr::unary(Func1::Neg, a), d))
            }
            ExprKind::Binary { op, lhs, rhs } => {
                let l = self.lower_part(lhs, scope);
                let r = self.lower_part(rhs, scope);
                let ((a, da), (b, db)) = (l?, r?);
                self.binary(*op, a, da, b, db, span, &rhs.span)
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn binary(
        &mut self,
        op: BinOp,
        a: Expr,
        da: DimOf,
        b: Expr,
        db: DimOf,
        span: Span,
        rspan: &Span,
    ) -> Lowered {
        match op {
            BinOp::Add | BinOp::Sub => {
                let d = self.same(
                    da,
                    db,
                    span,
                    if op == BinOp::Add { "add" } else { "subtract" },
                )?;
                let f = if op == BinOp::Add {
                    Func2::Add
                } else {
                    Func2::Sub
                };
                Some((Expr::binary(f, a, b), d))
            }
            BinOp::Mul | BinOp::Div => {
                let d = match (da, db) {
                    (Some(x), Some(y)) => {
                        let d = if op == BinOp::Mul {
                            x.times(y)
                        } else {
                            x.per(y)
                        };
                        match d {
                            Some(d) => Some(d),
                            None => {
                                return self.err(Diagnostic::new(
                                    Code::DimensionPower,
                                    span,
                                    "dimension exponents out of range",
                                ));
                            }
                        }
                    }
                    // A plain number times anything: the number may carry any dimension.
                    _ => None,
                };
                let f = if op == BinOp::Mul {
                    Func2::Mul
                } else {
                    Func2::Div
                };
                Some((Expr::binary(f, a, b), d))
            }
            BinOp::Pow => {
                if let Some(d) = db
                    && !d.is_none()
                {
                    return self.err(
                        Diagnostic::new(
                            Code::DimensionPower,
                            rspan.clone(),
                            format!("an exponent must be dimensionless, found {d}"),
                        )
                        .label("exponent"),
                    );
                }
                let d = match da {
                    Some(d) if !d.is_none() => match b.constant().and_then(|p| d.pow(p)) {
                        Some(d) => Some(d),
                        None => {
                            return self.err(
                                Diagnostic::new(
                                    Code::DimensionPower,
                                    span,
                                    format!("cannot raise {d} to this power"),
                                )
                                .label("power of a dimensioned quantity")
                                .hint("the power of a dimensioned quantity must be a constant that keeps whole exponents (e.g. ^2, or ^0.5 of an area)"),
                            );
                        }
                    },
                    d => d,
                };
                Some((Expr::binary(Func2::Pow, a, b), d))
            }
        }
    }

    /// The common dimension of two operands that must agree.
    fn same(&mut self, a: DimOf, b: DimOf, span: Span, verb: &str) -> Option<DimOf> {
        match (a, b) {
            (Some(x), Some(y)) if x != y => {
                self.errors.push(
                    Diagnostic::new(Code::Dimension, span, format!("cannot {verb} {x} and {y}"))
                        .label("dimensions differ")
                        .hint("both sides must have the same dimension; check the units"),
                );
                None
            }
            (Some(x), _) | (_, Some(x)) => Some(Some(x)),
            _ => Some(None),
        }
    }

    /// Check that both sides of an equation have the same dimension.
    pub fn equation_dims(&mut self, a: DimOf, b: DimOf, span: Span) -> bool {
        match (a, b) {
            (Some(x), Some(y)) if x != y => {
                self.errors.push(
                    Diagnostic::new(
                        Code::Dimension,
                        span,
                        format!("the two sides of this equation differ: {x} = {y}"),
                    )
                    .label("dimensions differ")
                    .hint("both sides must have the same dimension; check the units"),
                );
                false
            }
            _ => true,
        }
    }

    fn name(&mut self, n: &str, span: Span, scope: &Scope) -> Lowered {
        if let Some(b) = scope
            .locals
            .iter()
            .rev()
            .chain(scope.globals.iter().rev())
            .find(|b| b.name == n)
        {
            self.symbols.resolved_binding(&span, b);
            self.check_binding(b, &span, scope)?;
            return Some((b.expr.clone(), b.dim));
        }
        let place = scope.place;
        if let Place::Declared(dc) = place
            && dc.controls.iter().any(|(c, _)| c == n)
        {
            let hint = if dc.using == DeclaredUse::Criterion {
                "criteria are functions of the final section's coordinates; controls appear in synergies".to_string()
            } else {
                format!(
                    "controls are indexed by step: write `{n}[0]`, or `{n}*` for the reference value"
                )
            };
            return self.err(
                Diagnostic::new(
                    Code::OutOfContext,
                    span,
                    format!("control `{n}` of model `{}` needs a step index", dc.model),
                )
                .label("not defined here")
                .hint(hint),
            );
        }
        // In a declared model's equations `ground` is the height of the step's ground; in a
        // criterion (or a let) of a problem on one, the height of the ground the final section
        // left, as in the built-in SLIP's criteria.
        let declared_ground = match place {
            Place::Hybrid => true,
            Place::Declared(dc) => dc.using != DeclaredUse::Synergy,
            _ => false,
        };
        if declared_ground && n == "ground" {
            self.symbols.resolved(&span, n, Meaning::Ground);
            return Some((Expr::Slot(Slot::Ground), Some(Dim::LENGTH)));
        }
        let criterion_like = match place {
            Place::Criterion { has_centre } | Place::ProblemLet { has_centre, .. } => {
                Some(has_centre)
            }
            _ => None,
        };
        if let Some(has_centre) = criterion_like {
            if n == "ground" {
                self.symbols.resolved(&span, n, Meaning::Ground);
                return Some((Expr::Slot(Slot::Ground), Some(Dim::LENGTH)));
            }
            if let Some(a) = apex_by_name(n) {
                self.symbols.resolved(&span, n, Meaning::Apex(a));
                return Some((Expr::Slot(Slot::Apex(a)), Some(apex_dim(a))));
            }
            if let Some(g) = gait_const_by_name(n) {
                if !has_centre {
                    return self.err(
                        Diagnostic::new(
                            Code::NoCentre,
                            span,
                            format!("`{n}` is defined only for circle gaits"),
                        )
                        .label("no centre")
                        .hint("use a `circle` gait, or express the criterion in x, xd, y, yd, z"),
                    );
                }
                self.symbols.resolved(&span, n, Meaning::Gait(g));
                return Some((Expr::Slot(Slot::Gait(g)), Some(Dim::LENGTH)));
            }
        }
        if let Place::Spring = place {
            match n {
                "r" => {
                    self.symbols.resolved(&span, n, Meaning::LegLength);
                    return Some((Expr::Slot(Slot::LegLength), Some(Dim::LENGTH)));
                }
                "k" => {
                    self.symbols.resolved(&span, n, Meaning::Modulation);
                    return Some((Expr::Slot(Slot::Modulation), Some(Dim::STIFFNESS)));
                }
                _ => {}
            }
        }
        if let Some(m) = scope.model
            && let Some(i) = MODEL_CONSTS.iter().position(|(c, _)| *c == n)
        {
            self.symbols.resolved(&span, n, Meaning::ModelConstant(i));
            return Some((Expr::Const(m[i]), Some(MODEL_CONSTS[i].1)));
        }
        // Not found: explain the names that exist elsewhere, or suggest a near one.
        let (msg, hint) = self.misplaced(n, scope);
        let code = if msg.is_some() {
            Code::OutOfContext
        } else {
            Code::UnknownName
        };
        let message = msg.unwrap_or_else(|| format!("unknown name `{n}`"));
        // A misspelt unit reads as a name after `/`: say so before guessing a near name.
        let hint = hint
            .or_else(|| super::units::unit_mistake(n))
            .or_else(|| super::units::foreign_unit(n))
            .or_else(|| did_you_mean(n, visible_names(scope).iter().map(String::as_str)));
        self.err(
            Diagnostic::new(code, span, message)
                .label("not defined here")
                .maybe_hint(hint),
        )
    }

    /// For a name that exists but not here: the message and hint.
    fn misplaced(&self, n: &str, scope: &Scope) -> (Option<String>, Option<String>) {
        let place = scope.place;
        if apex_by_name(n).is_some() {
            return (
                Some(format!(
                    "`{n}` is a component of the final apex, which only criteria can use"
                )),
                None,
            );
        }
        if n == "ground" {
            return (
                Some(
                    "`ground` is the ground height of the last step, which only criteria can use"
                        .to_string(),
                ),
                None,
            );
        }
        if control_by_name(n).is_some() {
            let h = match place {
                Place::Synergy(_) | Place::ProblemLet { .. } => Some(format!(
                    "controls are indexed by step: write `{n}[0]`, or `{n}*` for the reference value"
                )),
                _ => Some("controls appear only in synergies".to_string()),
            };
            return (Some(format!("control `{n}` needs a step index")), h);
        }
        if (n == "r" || n == "k") && !matches!(place, Place::Spring) {
            let hint = if n == "k" {
                Some("the reference spring constant is `k*`".to_string())
            } else {
                None
            };
            return (
                Some(format!("`{n}` is a variable of the spring law only")),
                hint,
            );
        }
        if FUNCTION_NAMES.contains(&n) {
            return (
                Some(format!("`{n}` is a function: call it as `{n}(...)`")),
                None,
            );
        }
        if MODEL_CONSTS.iter().any(|(c, _)| *c == n) && scope.model.is_none() {
            return (
                Some(format!("no model constant `{n}` in reach here")),
                Some("model constants can be used in models, gaits and problems".into()),
            );
        }
        (None, None)
    }

    /// A `let` used at `span`: every slot it reads must be allowed here.
    fn check_binding(&mut self, b: &Binding, span: &Span, scope: &Scope) -> Option<()> {
        for s in b.expr.slots() {
            if let Err((code, msg, hint)) = slot_allowed(s, scope.place) {
                self.errors.push(
                    Diagnostic::new(
                        code,
                        span.clone(),
                        format!("`{}` uses `{s}`: {msg}", b.name),
                    )
                    .label("used here")
                    .maybe_hint(hint),
                );
                return None;
            }
        }
        Some(())
    }

    fn reference(&mut self, n: &str, span: Span, scope: &Scope) -> Lowered {
        if let Place::Declared(dc) = scope.place {
            return self.declared_reference(dc, n, span);
        }
        let Some(r) = reference_by_name(n) else {
            let starred = REFERENCE_NAMES.map(|r| format!("{r}*"));
            let hint = did_you_mean(&format!("{n}*"), starred.iter().map(String::as_str)).or(Some(
                "reference values are theta*, phi*, fx*, fy*, kc*, kd* and k*".into(),
            ));
            return self.err(
                Diagnostic::new(
                    Code::UnknownName,
                    span,
                    format!("unknown reference value `{n}*`"),
                )
                .label("not a reference value")
                .maybe_hint(hint),
            );
        };
        let slot = Slot::Reference(r);
        if let Err((code, msg, hint)) = slot_allowed(slot, scope.place) {
            return self.err(
                Diagnostic::new(code, span, msg)
                    .label("not here")
                    .maybe_hint(hint),
            );
        }
        Some((Expr::Slot(slot), Some(reference_dim(r))))
    }

    /// `name*` of a declared model's control.
    fn declared_reference(&mut self, dc: &DeclaredControls, n: &str, span: Span) -> Lowered {
        let Some(i) = dc.controls.iter().position(|(c, _)| c == n) else {
            let starred: Vec<String> = dc.controls.iter().map(|(c, _)| format!("{c}*")).collect();
            let hint = did_you_mean(&format!("{n}*"), starred.iter().map(String::as_str)).or(Some(
                format!(
                    "the reference values of model `{}` are {}",
                    dc.model,
                    starred.join(", ")
                ),
            ));
            return self.err(
                Diagnostic::new(
                    Code::UnknownName,
                    span,
                    format!("unknown reference value `{n}*`"),
                )
                .label("not a control of the model")
                .maybe_hint(hint),
            );
        };
        let name = ParamName::new(n)?;
        if let Some(at) = dc.defined.get(i) {
            // The name without its `*`, so that a rename keeps the star.
            let named = span.start..span.end.saturating_sub(1).max(span.start);
            self.symbols.resolved_at(&named, n, at);
        }
        Some((
            Expr::Slot(Slot::DeclaredReference { index: i, name }),
            Some(dc.controls[i].1),
        ))
    }

    /// `name[j]` of a declared model's control.
    fn declared_index(
        &mut self,
        dc: &DeclaredControls,
        id: &ast::Ident,
        step: usize,
        span: Span,
    ) -> Lowered {
        let Some(i) = dc.controls.iter().position(|(c, _)| *c == id.name) else {
            let hint = did_you_mean(&id.name, dc.controls.iter().map(|(c, _)| c.as_str())).or(
                Some(format!(
                    "only controls are indexed; the controls of model `{}` are {}",
                    dc.model,
                    dc.controls
                        .iter()
                        .map(|(c, _)| c.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )),
            );
            return self.err(
                Diagnostic::new(
                    Code::UnknownName,
                    id.span.clone(),
                    format!("`{}` is not a control of model `{}`", id.name, dc.model),
                )
                .label("not a control")
                .maybe_hint(hint),
            );
        };
        let name = ParamName::new(&id.name)?;
        if let Some(at) = dc.defined.get(i) {
            self.symbols.resolved_at(&id.span, &id.name, at);
        }
        let slot = Slot::DeclaredControl {
            index: i,
            step,
            name,
        };
        if let Err((code, msg, hint)) = slot_allowed(slot, Place::Declared(dc)) {
            return self.err(
                Diagnostic::new(code, span, msg)
                    .label("not here")
                    .maybe_hint(hint),
            );
        }
        Some((Expr::Slot(slot), Some(dc.controls[i].1)))
    }

    fn index(&mut self, name: &ast::Ident, index: usize, span: Span, scope: &Scope) -> Lowered {
        if let Place::Declared(dc) = scope.place {
            return self.declared_index(dc, name, index, span);
        }
        let Some(c) = control_by_name(&name.name) else {
            let hint = did_you_mean(&name.name, Control::ALL.iter().map(|c| c.name())).or(Some(
                "only controls are indexed: theta, phi, fx, fy, kc, kd".into(),
            ));
            return self.err(
                Diagnostic::new(
                    Code::UnknownName,
                    name.span.clone(),
                    format!("`{}` is not a control", name.name),
                )
                .label("not a control")
                .maybe_hint(hint),
            );
        };
        let slot = Slot::Control {
            var: c,
            step: index,
        };
        if let Err((code, msg, hint)) = slot_allowed(slot, scope.place) {
            return self.err(
                Diagnostic::new(code, span, msg)
                    .label("not here")
                    .maybe_hint(hint),
            );
        }
        Some((Expr::Slot(slot), Some(control_dim(c))))
    }

    fn call(
        &mut self,
        func: &ast::Ident,
        args: &[ast::Expr],
        span: Span,
        scope: &Scope,
    ) -> Lowered {
        let name = func.name.as_str();
        let arity = if Func1::by_name(name).is_some() {
            1
        } else if Func2::by_name(name).is_some() {
            2
        } else {
            let hint = did_you_mean(name, FUNCTION_NAMES)
                .or(Some(format!("functions: {}", FUNCTION_NAMES.join(", "))));
            return self.err(
                Diagnostic::new(
                    Code::UnknownFunction,
                    func.span.clone(),
                    format!("unknown function `{name}`"),
                )
                .label("not a function")
                .maybe_hint(hint),
            );
        };
        if args.len() != arity {
            return self.err(
                Diagnostic::new(
                    Code::UnknownFunction,
                    span,
                    format!(
                        "`{name}` takes {arity} argument{}, found {}",
                        if arity == 1 { "" } else { "s" },
                        args.len()
                    ),
                )
                .label("wrong number of arguments"),
            );
        }
        let lowered: Vec<Lowered> = args.iter().map(|a| self.lower_part(a, scope)).collect();
        let mut vals = Vec::with_capacity(2);
        for l in lowered {
            vals.push(l?);
        }
        if let Some(f) = Func1::by_name(name) {
            let (a, d) = vals.pop()?;
            let d = match (f, d) {
                (Func1::Abs, d) => d,
                (Func1::Sqrt, Some(d)) => match d.pow(0.5) {
                    Some(h) => Some(h),
                    None => {
                        return self.err(
                            Diagnostic::new(
                                Code::DimensionPower,
                                span,
                                format!("cannot take the square root of {d}"),
                            )
                            .label("odd dimension"),
                        );
                    }
                },
                (Func1::Sqrt, None) => None,
                (_, Some(d)) if !d.is_none() => {
                    return self.err(
                        Diagnostic::new(
                            Code::DimensionArgument,
                            args[0].span.clone(),
                            format!("`{name}` needs a dimensionless argument, found {d}"),
                        )
                        .label("dimensioned")
                        .hint("divide by a reference quantity, e.g. `r / leg`"),
                    );
                }
                (_, d) => d,
            };
            return Some((Expr::unary(f, a), d));
        }
        let f = Func2::by_name(name)?;
        let (b, db) = vals.pop()?;
        let (a, da) = vals.pop()?;
        let d = self.same(da, db, span, &format!("combine in `{name}`"))?;
        let d = if f == Func2::Atan2 {
            d.map(|_| Dim::NONE)
        } else {
            d
        };
        Some((Expr::binary(f, a, b), d))
    }
}

type Refusal = (Code, String, Option<String>);

/// Whether `slot` may appear at `place`.
pub fn slot_allowed(slot: Slot, place: Place) -> Result<(), Refusal> {
    let controls = match place {
        Place::Synergy(c) => Some((c, true)),
        Place::ProblemLet { controls, .. } => Some((controls, false)),
        _ => None,
    };
    match slot {
        Slot::DeclaredControl { index, step, name } => match place {
            Place::Declared(dc) if dc.using == DeclaredUse::Criterion => Err((
                Code::OutOfContext,
                format!("control `{slot}` can only be used in synergies"),
                Some("criteria are functions of the final section's coordinates".into()),
            )),
            Place::Declared(dc) if step >= dc.horizon => Err((
                Code::IndexRange,
                format!(
                    "step {step} is beyond the horizon of {} step{}",
                    dc.horizon,
                    if dc.horizon == 1 { "" } else { "s" }
                ),
                Some(format!(
                    "steps are numbered 0 to {}",
                    dc.horizon.saturating_sub(1)
                )),
            )),
            Place::Declared(dc) if !dc.free.contains(&index) => Err((
                Code::HeldControl,
                format!(
                    "control `{}` is held at its reference value, so it is not an unknown",
                    name.as_str()
                ),
                Some(format!(
                    "add `{}` to `free`, or remove it from the synergy",
                    name.as_str()
                )),
            )),
            Place::Declared(_) => Ok(()),
            _ => Err((
                Code::OutOfContext,
                format!(
                    "`{slot}` is a control of a declared model, usable only in synergies of a problem on it"
                ),
                None,
            )),
        },
        Slot::DeclaredReference { .. } => match place {
            Place::Declared(_) => Ok(()),
            _ => Err((
                Code::OutOfContext,
                format!(
                    "`{slot}` is a reference value of a declared model, usable only in a problem on it"
                ),
                None,
            )),
        },
        Slot::Declared { .. } => match place {
            Place::Hybrid => Ok(()),
            Place::Declared(dc) if dc.using != DeclaredUse::Synergy => Ok(()),
            Place::Declared(_) => Err((
                Code::OutOfContext,
                format!(
                    "`{slot}` is a coordinate of the final section, which only criteria can use"
                ),
                Some("synergies are relations between the controls of the steps".into()),
            )),
            _ => Err((
                Code::OutOfContext,
                format!("`{slot}` is a variable of a declared model, usable only in its equations"),
                None,
            )),
        },
        Slot::Apex(a) => match place {
            Place::Criterion { .. } | Place::ProblemLet { .. } => Ok(()),
            _ => Err((
                Code::OutOfContext,
                format!(
                    "`{}` is a component of the final apex, which only criteria can use",
                    a.name()
                ),
                None,
            )),
        },
        Slot::Ground => match place {
            Place::Criterion { .. } | Place::ProblemLet { .. } | Place::Hybrid => Ok(()),
            Place::Declared(dc) if dc.using != DeclaredUse::Synergy => Ok(()),
            Place::Declared(_) => Err((
                Code::OutOfContext,
                "`ground` (the ground height of the last step) can only be used in criteria"
                    .to_string(),
                Some("synergies are relations between the controls of the steps".into()),
            )),
            _ => Err((
                Code::OutOfContext,
                "`ground` (the ground height of the last step) can only be used in criteria"
                    .to_string(),
                None,
            )),
        },
        Slot::Gait(_) => match place {
            Place::Criterion { .. } | Place::ProblemLet { .. } => Ok(()),
            _ => Err((
                Code::OutOfContext,
                format!("`{slot}` can only be used in criteria"),
                None,
            )),
        },
        Slot::Reference(_) => match place {
            Place::Constant | Place::Spring => Err((
                Code::OutOfContext,
                format!("reference value `{slot}` is known only in problems"),
                None,
            )),
            _ => Ok(()),
        },
        Slot::Param { .. } => match place {
            Place::Synergy(_)
            | Place::Criterion { .. }
            | Place::ProblemLet { .. }
            | Place::Declared(_) => Ok(()),
            _ => Err((
                Code::OutOfContext,
                format!("fitted parameter `{slot}` can only be used in synergies and criteria"),
                None,
            )),
        },
        Slot::LegLength | Slot::Modulation => match place {
            Place::Spring => Ok(()),
            _ => Err((
                Code::OutOfContext,
                format!("`{slot}` is a variable of the spring law only"),
                None,
            )),
        },
        Slot::Control { var, step } => {
            let Some((c, strict)) = controls else {
                return Err((
                    Code::OutOfContext,
                    format!("control `{slot}` can only be used in synergies"),
                    Some("criteria are functions of the final apex x, xd, y, yd, z".into()),
                ));
            };
            if var.is_actuation() && !c.chart.contains(&var) {
                return Err((
                    Code::OutOfContext,
                    format!(
                        "control `{}` is not declared: the problem's leg has no such actuation",
                        var.name()
                    ),
                    Some(format!(
                        "declare it in the problem's `actuation {{ … }}`, e.g. `{}`",
                        if var == Control::RestLength {
                            "dl = rest_length".to_string()
                        } else {
                            format!("{} = extension(0.5)", var.name())
                        }
                    )),
                ));
            }
            if !c.chart.contains(&var) {
                let names: Vec<&str> = c.chart.iter().map(|c| c.name()).collect();
                let other = if c.chart_name == "angles" {
                    "foot"
                } else {
                    "angles"
                };
                return Err((
                    Code::OutOfContext,
                    format!(
                        "control `{}` is not in the {} chart ({})",
                        var.name(),
                        c.chart_name,
                        names.join(", ")
                    ),
                    Some(format!("write `chart = {other}` to use it")),
                ));
            }
            if step >= c.horizon {
                return Err((
                    Code::IndexRange,
                    format!(
                        "step {step} is beyond the horizon of {} step{}",
                        c.horizon,
                        if c.horizon == 1 { "" } else { "s" }
                    ),
                    Some(format!(
                        "steps are numbered 0 to {}",
                        c.horizon.saturating_sub(1)
                    )),
                ));
            }
            if strict && !c.free.contains(&var) {
                return Err((
                    Code::HeldControl,
                    format!(
                        "control `{}` is held at its reference value, so it is not an unknown",
                        var.name()
                    ),
                    Some(format!(
                        "add `{}` to `free`, or remove it from the synergy",
                        var.name()
                    )),
                ));
            }
            Ok(())
        }
    }
}

fn visible_names(scope: &Scope) -> Vec<String> {
    let mut out: Vec<String> = scope
        .locals
        .iter()
        .chain(scope.globals)
        .map(|b| b.name.clone())
        .collect();
    if scope.model.is_some() {
        out.extend(MODEL_CONSTS.iter().map(|(c, _)| c.to_string()));
    }
    match scope.place {
        Place::Spring => out.extend(["r".to_string(), "k".to_string()]),
        Place::Hybrid => out.push("ground".to_string()),
        Place::Declared(dc) if dc.using != DeclaredUse::Synergy => out.push("ground".to_string()),
        Place::Criterion { has_centre } | Place::ProblemLet { has_centre, .. } => {
            out.extend(ApexVar::ALL.iter().map(|a| a.name().to_string()));
            out.push("ground".to_string());
            if has_centre {
                out.extend(["centre_x", "centre_y", "radius"].map(String::from));
            }
        }
        _ => {}
    }
    out.extend(FUNCTION_NAMES.iter().map(|f| f.to_string()));
    out
}
