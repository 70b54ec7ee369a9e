//! `family { … }` in a problem: a family of candidate synergy sets for `slipc synergies`
//! (issue 13). A family is a pool of synergy equations and a count `s`; every way of choosing
//! `s` equations of the pool, added to the problem's own `synergies`, is one candidate.
//!
//! Owns the family's checking (what the block may say, the pool it generates, the count and
//! its limit) and the enumeration of candidates. Every equation of the pool is a [`Synergy`]
//! exactly as the checker makes one from written text, so lowering, the conditions and the
//! domain explorer see a candidate as they see any spec. It must not lower or evaluate
//! anything (that is `src/lower/` and `src/search/`).

use super::Checker;
use super::resolve::Scope;
use super::spec::Synergy;
use crate::diag::{Code, Diagnostic, Span};
use crate::expr::{Control, Expr, Func2, Reference, Slot};
use crate::syntax::ast::{self, ExprKind, Ident, Stmt};
use serde::Serialize;

/// Candidates a family may have unless it says `limit: N`.
pub const DEFAULT_FAMILY_LIMIT: usize = 10_000;
/// The largest `limit` a family may state: a million candidates is a Slurm array's work.
pub const MAX_FAMILY_LIMIT: usize = 1_000_000;

/// A checked family: candidates are the `choose`-subsets of `pool`, in lexicographic order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Family {
    /// Equations each candidate takes from the pool (`choose: s`, else condition 1's count).
    pub choose: usize,
    /// The pool: `hold` equations, then `pairs`, then the written ones, in that order.
    pub pool: Vec<Synergy>,
    /// The stated (or default) limit on the number of candidates.
    pub limit: usize,
    /// The number of candidates, `C(pool, choose)` (at most `limit`).
    pub count: usize,
    /// The block's name, for reports about the whole family.
    #[serde(skip)]
    pub span: Span,
}

impl Family {
    /// Candidate `k` (0-based) as indices into the pool, increasing; `None` past the end.
    /// Unranking the lexicographic order lets a shard start anywhere without enumerating.
    pub fn candidate(&self, k: usize) -> Option<Vec<usize>> {
        if k >= self.count {
            return None;
        }
        let (n, s) = (self.pool.len(), self.choose);
        let mut out = Vec::with_capacity(s);
        let mut rest = k as u128;
        let mut next = 0;
        for slot in 0..s {
            // Candidates starting with `c` at this position: C(n - c - 1, s - slot - 1).
            let mut c = next;
            loop {
                let with_c = binomial(n - c - 1, s - slot - 1);
                if rest < with_c {
                    break;
                }
                rest -= with_c;
                c += 1;
                if c >= n {
                    return None;
                }
            }
            out.push(c);
            next = c + 1;
        }
        Some(out)
    }
}

/// `C(n, k)` saturating at `u128::MAX` (counts are compared with the limit before any
/// enumeration, so a huge family costs nothing).
pub fn binomial(n: usize, k: usize) -> u128 {
    if k > n {
        return 0;
    }
    let k = k.min(n - k);
    let mut r: u128 = 1;
    for i in 0..k {
        // r * (n - i) / (i + 1) is exact at every step (a binomial times an integer).
        match r.checked_mul((n - i) as u128) {
            Some(m) => r = m / (i as u128 + 1),
            None => return u128::MAX,
        }
    }
    r
}

/// Which slots may be equated by `pairs`: the two spring constants are one kind (both
/// stiffnesses), every other control is its own kind.
fn kind(c: Control) -> Control {
    match c {
        Control::Kd => Control::Kc,
        other => other,
    }
}

fn equation(lhs: Expr, rhs: Expr, span: &Span) -> Synergy {
    Synergy {
        text: format!("{lhs} = {rhs}"),
        residual: Expr::binary(Func2::Sub, lhs.clone(), rhs.clone()),
        span: span.clone(),
        lhs,
        rhs,
    }
}

/// What the checker knows of the problem when it reads the family.
pub(super) struct Context<'a> {
    /// The problem's unknowns, step-major: the built-in SLIP's `Slot::Control`s or a declared
    /// model's `Slot::DeclaredControl`s.
    pub unknowns: &'a [Slot],
    pub criteria: usize,
    pub fixed: usize,
    /// A declared model's control units, by its control index (empty for the built-in SLIP):
    /// `pairs` equates two declared controls of one unit.
    pub declared_units: &'a [String],
}

impl Context<'_> {
    /// `slot = its reference value`, for `hold`.
    fn held(&self, slot: Slot) -> Option<Expr> {
        match slot {
            Slot::Control { var, .. } => Some(Expr::Slot(Slot::Reference(Reference::Control(var)))),
            Slot::DeclaredControl { index, name, .. } => {
                Some(Expr::Slot(Slot::DeclaredReference { index, name }))
            }
            _ => None,
        }
    }

    /// `a` and `b` are slots of one kind, for `pairs`: the same control at two steps, the
    /// SLIP's two spring constants, or two declared controls of one unit that is not a pure
    /// number (an angle and a gain are dimensionless, and not one kind).
    fn one_kind(&self, a: Slot, b: Slot) -> bool {
        match (a, b) {
            (Slot::Control { var: va, .. }, Slot::Control { var: vb, .. }) => kind(va) == kind(vb),
            (Slot::DeclaredControl { index: ia, .. }, Slot::DeclaredControl { index: ib, .. }) => {
                ia == ib
                    || self.declared_units.get(ia).is_some_and(|u| {
                        !u.is_empty() && u != "1" && self.declared_units.get(ib) == Some(u)
                    })
            }
            _ => false,
        }
    }
}

impl Checker<'_> {
    /// `family { hold  pairs  choose: s  limit: n  lhs = rhs … }`.
    pub(super) fn family(
        &mut self,
        n: &Ident,
        s: &Stmt,
        scope: &Scope,
        cx: &Context,
    ) -> Option<Family> {
        let Stmt::Block { entries, .. } = s else {
            self.block_expected(n, "family");
            return None;
        };
        let before = self.errors.len();
        let mut hold = false;
        let mut pairs = false;
        let mut choose: Option<(usize, Span)> = None;
        let mut limit: Option<usize> = None;
        let mut written = Vec::new();
        for e in entries {
            match (&e.label, e.sides.as_slice()) {
                (None, [one]) => match &one.kind {
                    ExprKind::Name(w) if w == "hold" => hold = true,
                    ExprKind::Name(w) if w == "pairs" => pairs = true,
                    _ => self.err(
                        Diagnostic::new(
                            Code::InvalidOption,
                            e.span.clone(),
                            "a family lists `hold`, `pairs`, `choose: s`, `limit: n` or synergy equations",
                        )
                        .label("not a family entry")
                        .hint("e.g. `hold` (every slot at its reference value), `pairs` (every equation of two slots of one kind), `kc[0] = kd[0]`"),
                    ),
                },
                (Some(l), [v]) if l.name == "choose" || l.name == "limit" => {
                    let Some(k) = self.whole(v, &l.name) else {
                        continue;
                    };
                    if l.name == "choose" {
                        choose = Some((k, v.span.clone()));
                    } else if !(1..=MAX_FAMILY_LIMIT).contains(&k) {
                        self.err(
                            Diagnostic::new(
                                Code::NotInteger,
                                v.span.clone(),
                                format!("`limit` must be from 1 to {MAX_FAMILY_LIMIT}, found {k}"),
                            )
                            .label("out of range")
                            .hint("split a larger search into several problems"),
                        );
                    } else {
                        limit = Some(k);
                    }
                }
                (Some(l), _) => self.err(
                    Diagnostic::new(
                        Code::InvalidOption,
                        l.span.clone(),
                        format!("`{}:` is not a family setting", l.name),
                    )
                    .label("unknown label")
                    .hint("a family takes `choose: s` and `limit: n`; equations are written without a label"),
                ),
                (None, _) => written.extend(self.synergy(e, scope)),
            }
        }
        if self.errors.len() > before {
            return None;
        }
        let mut pool = Vec::new();
        if hold {
            for slot in cx.unknowns {
                if let Some(reference) = cx.held(*slot) {
                    pool.push(equation(Expr::Slot(*slot), reference, &n.span));
                }
            }
        }
        if pairs {
            for (i, a) in cx.unknowns.iter().enumerate() {
                for b in &cx.unknowns[i + 1..] {
                    if cx.one_kind(*a, *b) {
                        pool.push(equation(Expr::Slot(*a), Expr::Slot(*b), &n.span));
                    }
                }
            }
        }
        pool.extend(written);
        // One equation twice in the pool would make candidates whose Jacobian is singular by
        // construction: the same rule as for `synergies`.
        self.repeated(
            &pool,
            |y| (y.residual.to_string(), y.span.clone()),
            "synergy",
        );
        if self.errors.len() > before {
            return None;
        }
        let needed = cx.unknowns.len() as i64 - cx.criteria as i64 - cx.fixed as i64;
        let (k, k_span) = match choose {
            Some((k, sp)) => (k, sp),
            None => {
                if needed < 1 {
                    self.err(
                        Diagnostic::new(
                            Code::FamilyEmpty,
                            n.span.clone(),
                            format!(
                                "the family is empty: {} unknowns - {} criteria - {} fixed synergies leave {needed} to choose",
                                cx.unknowns.len(),
                                cx.criteria,
                                cx.fixed
                            ),
                        )
                        .label("no candidate")
                        .hint("condition 1 needs no more synergies; drop the family or some fixed synergies"),
                    );
                    return None;
                }
                (needed as usize, n.span.clone())
            }
        };
        let limit = limit.unwrap_or(DEFAULT_FAMILY_LIMIT);
        let count = binomial(pool.len(), k);
        if k == 0 || count == 0 {
            self.err(
                Diagnostic::new(
                    Code::FamilyEmpty,
                    k_span,
                    format!(
                        "the family is empty: choosing {k} of {} equations gives no candidate",
                        pool.len()
                    ),
                )
                .label("no candidate")
                .hint(if pool.is_empty() {
                    "add `hold`, `pairs` or equations to the family".to_string()
                } else {
                    format!("choose from 1 to {} equations", pool.len())
                }),
            );
            return None;
        }
        if count > limit as u128 {
            let shown = if count == u128::MAX {
                "more than 10^38".to_string()
            } else {
                count.to_string()
            };
            self.err(
                Diagnostic::new(
                    Code::FamilyTooLarge,
                    n.span.clone(),
                    format!(
                        "the family has {shown} candidates (choose {k} of {}), more than its limit {limit}",
                        pool.len()
                    ),
                )
                .label("too many candidates")
                .hint(format!(
                    "state a larger `limit: n` (at most {MAX_FAMILY_LIMIT}), choose fewer, or shrink the pool"
                )),
            );
            return None;
        }
        Some(Family {
            choose: k,
            pool,
            limit,
            // At most `limit` <= MAX_FAMILY_LIMIT (checked just above): the cast is exact.
            count: count as usize,
            span: n.span.clone(),
        })
    }

    /// A whole number written as a bare integer (`choose: 3`).
    fn whole(&mut self, v: &ast::Expr, what: &str) -> Option<usize> {
        match &v.kind {
            ExprKind::Number { value, unit: None }
                if value.fract() == 0.0 && *value >= 0.0 && *value <= 1e15 =>
            {
                // Whole and below 2^53 (checked): the cast is exact.
                Some(*value as usize)
            }
            _ => {
                self.err(
                    Diagnostic::new(
                        Code::NotInteger,
                        v.span.clone(),
                        format!("`{what}` needs a whole number"),
                    )
                    .label("not a whole number")
                    .hint(format!("e.g. `{what}: 3`")),
                );
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binomials_and_unranking_agree_with_enumeration() {
        assert_eq!(binomial(8, 3), 56);
        assert_eq!(binomial(60, 30), 118_264_581_564_861_424);
        assert_eq!(binomial(1000, 500), u128::MAX);
        let f = Family {
            choose: 3,
            pool: vec![
                equation(
                    Expr::Slot(Slot::Control {
                        var: Control::Kc,
                        step: 0
                    }),
                    Expr::Slot(Slot::Reference(Reference::K)),
                    &(0..0)
                );
                6
            ],
            limit: 100,
            count: 20,
            span: 0..0,
        };
        let mut all = Vec::new();
        for a in 0..6 {
            for b in a + 1..6 {
                for c in b + 1..6 {
                    all.push(vec![a, b, c]);
                }
            }
        }
        let got: Vec<Vec<usize>> = (0..20).filter_map(|k| f.candidate(k)).collect();
        assert_eq!(got, all);
        assert_eq!(f.candidate(20), None);
    }
}
