//! The `fit { … }` block of a problem: unknown parameters of synergies and criteria, fitted
//! to observations by `slipc fit` (src/fit). Each entry is `name = start` or
//! `name = bounded(start, lower, upper)`; the start's unit gives the parameter its dimension
//! (a bare number: dimensionless), and the bounds must share it.
//!
//! Owns the block's checking only: the parameters become `let`-like bindings over
//! [`Slot::Param`] so that synergies and criteria resolve, unit-check and print them like any
//! other name. It must not evaluate or fit anything.

use super::resolve::{Binding, Scope};
use super::spec::FitParam;
use super::symbols::DefKind;
use super::units::Dim;
use super::{Checker, RESERVED, ValueRule};
use crate::diag::{Code, Diagnostic};
use crate::expr::{Expr, ParamName, Slot};
use crate::syntax::ast::{self, ExprKind, Ident, Stmt};

/// At most this many parameters per problem (each costs one dual direction per evaluation).
pub const MAX_PARAMS: usize = 16;

impl Checker<'_> {
    /// The parameters of a problem's `fit` block, with the bindings that make their names
    /// visible to the problem's synergies, criteria and lets.
    pub(super) fn fit_params(
        &mut self,
        field: Option<(&Ident, &Stmt)>,
        scope: &Scope,
    ) -> (Vec<FitParam>, Vec<Binding>) {
        let mut params: Vec<FitParam> = Vec::new();
        let mut bindings = Vec::new();
        let Some((n, s)) = field else {
            return (params, bindings);
        };
        let Stmt::Block { entries, .. } = s else {
            self.block_expected(n, "fit");
            return (params, bindings);
        };
        for e in entries {
            let (name, value) = match (e.sides.as_slice(), &e.label) {
                ([k, v], None) => match &k.kind {
                    ExprKind::Name(w) => (
                        Ident {
                            name: w.clone(),
                            span: k.span.clone(),
                        },
                        v,
                    ),
                    _ => {
                        self.fit_entry_error(e);
                        continue;
                    }
                },
                _ => {
                    self.fit_entry_error(e);
                    continue;
                }
            };
            if RESERVED.contains(&name.name.as_str()) {
                self.err(
                    Diagnostic::new(
                        Code::Duplicate,
                        name.span.clone(),
                        format!(
                            "parameter `{}` would hide the built-in `{}`",
                            name.name, name.name
                        ),
                    )
                    .label("reserved name")
                    .hint("choose another name"),
                );
                continue;
            }
            if params.iter().any(|p| p.name == name.name) {
                self.err(
                    Diagnostic::new(
                        Code::Duplicate,
                        name.span.clone(),
                        format!("parameter `{}` is declared twice", name.name),
                    )
                    .label("again"),
                );
                continue;
            }
            let Some(short) = ParamName::new(&name.name) else {
                self.err(
                    Diagnostic::new(
                        Code::InvalidOption,
                        name.span.clone(),
                        format!("parameter names have at most {} characters", ParamName::MAX),
                    )
                    .label("too long"),
                );
                continue;
            };
            if params.len() == MAX_PARAMS {
                self.err(
                    Diagnostic::new(
                        Code::TooLarge,
                        name.span.clone(),
                        format!("a problem fits at most {MAX_PARAMS} parameters"),
                    )
                    .label("one too many"),
                );
                break;
            }
            let Some((start, lower, upper, dim)) = self.fit_value(&name.name, value, scope) else {
                continue;
            };
            let expr = Expr::Slot(Slot::Param {
                index: params.len(),
                name: short,
            });
            let id = self
                .symbols
                .define(&name.name, DefKind::Param, &name.span, &e.span, None);
            self.symbols.bind(id, (expr.clone(), Some(dim)));
            bindings.push(Binding {
                name: name.name.clone(),
                at: name.span.clone(),
                expr,
                dim: Some(dim),
            });
            params.push(FitParam {
                name: name.name.clone(),
                start,
                lower,
                upper,
                dim,
                span: e.span.clone(),
            });
        }
        (params, bindings)
    }

    fn fit_entry_error(&mut self, e: &ast::Entry) {
        self.err(
            Diagnostic::new(
                Code::InvalidOption,
                e.span.clone(),
                "`fit` entries are `name = start` or `name = bounded(start, lower, upper)`",
            )
            .label("not a parameter")
            .hint("e.g. `a = bounded(0, -2, 2)`"),
        );
    }

    /// `start` or `bounded(start, lower, upper)`: the SI values and the dimension.
    fn fit_value(
        &mut self,
        name: &str,
        value: &ast::Expr,
        scope: &Scope,
    ) -> Option<(f64, Option<f64>, Option<f64>, Dim)> {
        let parts: Vec<&ast::Expr> = match &value.kind {
            ExprKind::Call { func, args } if func.name == "bounded" => {
                if args.len() != 3 {
                    self.err(
                        Diagnostic::new(
                            Code::UnknownFunction,
                            value.span.clone(),
                            format!("`bounded` takes 3 arguments, found {}", args.len()),
                        )
                        .label("start, lower, upper")
                        .hint("write `bounded(start, lower, upper)`"),
                    );
                    return None;
                }
                args.iter().collect()
            }
            _ => vec![value],
        };
        let (e0, d0) = self.lowerer().lower(parts[0], scope)?;
        let dim = d0.unwrap_or(Dim::NONE);
        let start = self.value(e0, d0, parts[0].span.clone(), name, dim, ValueRule::Finite)?;
        if parts.len() == 1 {
            return Some((start, None, None, dim));
        }
        let lo = self.constant(
            parts[1],
            &format!("{name}'s lower bound"),
            dim,
            ValueRule::Finite,
            scope,
        )?;
        let hi = self.constant(
            parts[2],
            &format!("{name}'s upper bound"),
            dim,
            ValueRule::Finite,
            scope,
        )?;
        if !(lo < hi && (lo..=hi).contains(&start)) {
            self.err(
                Diagnostic::new(
                    Code::NonPhysical,
                    value.span.clone(),
                    format!(
                        "`{name}` needs lower < upper with the start between them, found start {start}, bounds {lo}..{hi}"
                    ),
                )
                .label("empty or missed interval"),
            );
            return None;
        }
        Some((start, Some(lo), Some(hi), dim))
    }
}
