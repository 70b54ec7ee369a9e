//! A problem's equations: the criteria of `correct`, a preset or expressions of the final apex
//! (the components of `x*_{j+N}` the deadbeat equation, paper eq. 13, asks for), and the
//! synergies of `synergies`, equations of the controls (eq. 14), with `for` loops unrolled step
//! by step, the loop index substituted before the entries are resolved.
//!
//! Owns what makes an entry a criterion (one expression that depends on the final apex) or a
//! synergy (an equation that involves a control), and the loops' bounds and unrolling. It must
//! not evaluate the equations or decide whether they determine the controls (conditions 2 and
//! 3: lowering and `src/deadbeat/`); a repeated equation is refused by `problem_item.rs`.

use super::resolve::Scope;
use super::symbols::{DefKind, Meaning};
use super::{CRITERIA_PRESETS, Checker, CriteriaPreset, Criterion, Synergy};
use crate::diag::{Code, Diagnostic, Span};
use crate::expr::{Expr, Func2, Slot};
use crate::syntax::ast::{self, Decl, ExprKind, Ident, Stmt};

impl Checker<'_> {
    /// `correct = PRESET` or `correct { criteria }`: the preset if one is named, and the
    /// criteria either way.
    pub(super) fn correct(
        &mut self,
        d: &Decl,
        field: Option<(&Ident, &Stmt)>,
        scope: &Scope,
    ) -> (Option<CriteriaPreset>, Vec<Criterion>) {
        let mut preset = None;
        let mut criteria = Vec::new();
        match field {
            None => self.missing(d, "correct", "problem"),
            Some((n, Stmt::Block { entries, .. })) => {
                for e in entries {
                    if let Some(c) = self.criterion(e, scope) {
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
        (preset, criteria)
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
        let (expr, _) = self.lowerer().lower(side, scope)?;
        if !expr
            .slots()
            .iter()
            .any(|s| matches!(s, Slot::Apex(_) | Slot::Declared { .. }))
        {
            let (what, hint) = match scope.place {
                super::resolve::Place::Declared(dc) => (
                    "the final section's coordinates".to_string(),
                    format!("use the coordinates of model `{}`", dc.model),
                ),
                _ => (
                    "the final apex".to_string(),
                    "use x, xd, y, yd or z".to_string(),
                ),
            };
            self.err(
                Diagnostic::new(
                    Code::SynergyConstant,
                    side.span.clone(),
                    format!("this criterion does not depend on {what}"),
                )
                .label("constant")
                .hint(hint),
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

    /// `synergies { lhs = rhs ... }`: every equation, `for` loops unrolled step by step.
    pub(super) fn synergies(
        &mut self,
        field: Option<(&Ident, &Stmt)>,
        scope: &Scope,
        horizon: Option<usize>,
    ) -> Vec<Synergy> {
        let mut synergies = Vec::new();
        if let Some((n, s)) = field {
            match s {
                Stmt::Block { entries, .. } => {
                    let mut k = 0;
                    while k < entries.len() {
                        let e = &entries[k];
                        let Some(r) = &e.repeat else {
                            synergies.extend(self.synergy(e, scope));
                            k += 1;
                            continue;
                        };
                        // The entries of one loop, unrolled step by step: for every j, all of
                        // its entries in order, as they would be written out.
                        let group = entries[k..]
                            .iter()
                            .take_while(|x| x.repeat.as_ref().is_some_and(|q| q.span == r.span))
                            .count();
                        self.record_loop(&entries[k..k + group], r);
                        let before = self.errors.len();
                        for x in self.unroll(&entries[k..k + group], r, horizon) {
                            synergies.extend(self.synergy(&x, scope));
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
        synergies
    }

    /// Record a loop's variable and its uses in the symbol table: the indices `substitute`
    /// replaces, by the same rule (the variable's name in the loop's own entries).
    fn record_loop(&mut self, body: &[ast::Entry], r: &ast::Repeat) {
        let id = self
            .symbols
            .define(&r.var.name, DefKind::LoopVar, &r.var.span, &r.span, None);
        for e in body {
            for side in &e.sides {
                for leaf in side.leaves() {
                    if let ExprKind::LoopIndex { var, .. } = &leaf.kind
                        && var.name == r.var.name
                    {
                        self.symbols
                            .resolved(&var.span, &var.name, Meaning::Def(id));
                    }
                }
            }
        }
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

    pub(super) fn synergy(&mut self, e: &ast::Entry, scope: &Scope) -> Vec<Synergy> {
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
            match self.lowerer().lower(s, scope) {
                Some(l) => sides.push((l, s.span.clone())),
                None => return Vec::new(),
            }
        }
        let Some(((last, last_dim), last_span)) = sides.pop() else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for ((side, dim), span) in sides {
            if !self
                .lowerer()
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
                .any(|s| matches!(s, Slot::Control { .. } | Slot::DeclaredControl { .. }))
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
