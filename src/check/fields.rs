//! Reading an item's fields: the statements by field name (one given twice refused), the one
//! value of a `name = value` field, a constant in SI checked against its [`ValueRule`], a bare
//! word from a list of options, a `name { key = value ... }` block of settings; and the
//! diagnostics every item shares (an unknown field with "did you mean", a missing field, a block
//! where a field was expected, a `= kind base` header on an item that takes none).
//!
//! Owns how each value rule is decided and worded (the rules, and most of their bounds, are
//! declared in `spec.rs`). It must not know which item it reads or what a field means: that is
//! the item's file (`model_item.rs`, `gait_item.rs`, `problem_item.rs`).

use super::resolve::{DimOf, Scope};
use super::units::Dim;
use super::{Checker, MAX_ITERATIONS, MAX_PHYSICAL, MIN_PHYSICAL, ValueRule, spring};
use crate::diag::{Code, Diagnostic, Span, did_you_mean};
use crate::expr::Expr;
use crate::syntax::ast::{self, Decl, ExprKind, Ident, Stmt};

/// The smallest turn per step of a circle gait (rad): below it the circle's centre is too far
/// away to be computed from the step (a radius of about 10^4 step lengths).
pub const MIN_TURN: f64 = 1e-4;

impl Checker<'_> {
    pub(super) fn no_header(&mut self, d: &Decl) {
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
    pub(super) fn fields<'a>(&mut self, d: &'a Decl) -> Vec<(&'a Ident, &'a Stmt)> {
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
    pub(super) fn single<'a>(&mut self, name: &Ident, s: &'a Stmt) -> Option<&'a ast::Expr> {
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
    pub(super) fn constant(
        &mut self,
        e: &ast::Expr,
        name: &str,
        dim: Dim,
        rule: ValueRule,
        scope: &Scope,
    ) -> Option<f64> {
        let (expr, d) = self.lowerer().lower(e, scope)?;
        self.value(expr, d, e.span.clone(), name, dim, rule)
    }

    pub(super) fn value(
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

    pub(super) fn unknown_field(&mut self, name: &Ident, what: &str, known: &[&str]) {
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

    pub(super) fn missing(&mut self, d: &Decl, field: &str, what: &str) {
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

    pub(super) fn block_expected(&mut self, n: &Ident, what: &str) {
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
    pub(super) fn option<T: Copy>(
        &mut self,
        e: &ast::Expr,
        field: &str,
        options: &[(T, &str)],
    ) -> Option<T> {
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

    /// `name { key = value ... }` settings, each a constant checked by `rule`.
    pub(super) fn settings(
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

/// A number for a message: plain, or in exponent form when tiny or huge.
fn num(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e9).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}
