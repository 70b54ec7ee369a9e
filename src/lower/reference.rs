//! What lowering verifies at the reference point before it hands a target map on: every
//! criterion and synergy has finite values and derivatives there, every synergy holds there as
//! written, and the return map's Jacobian is finite. A failure is a located spec diagnostic
//! (exit 2) naming the smallest sub-expression that is not finite, or the synergy's two sides.
//!
//! Owns these checks and their messages only. It must not change a target, a synergy or a
//! criterion to make a check pass: a synergy that does not hold at the reference is an error,
//! never rewritten through the reference.

use nalgebra::DMatrix;
use num_dual::{Dual64, DualNum, DualSVec64};

use super::{LowerError, TargetMap};
use crate::check::spec::{Criterion, Problem, Synergy};
use crate::diag::{Code, Diagnostic, Span};
use crate::expr::{ApexVar, Expr, Reference, Slot};
use crate::model::{Apex, DomainError};

/// A synergy holds at the reference when its two sides agree to this fraction of their size
/// (and of what a relative change of this size in its unknowns would move it): rounding only.
const HOLDS: f64 = 1e-9;

pub(super) fn located(
    code: Code,
    span: Span,
    message: String,
    label: &str,
    hint: String,
) -> LowerError {
    LowerError::Spec(Box::new(
        Diagnostic::new(code, span, message).label(label).hint(hint),
    ))
}

/// The reference trajectory of the problem's gait left the model's domain.
pub(super) fn outside(problem: &Problem, error: &DomainError) -> LowerError {
    located(
        Code::ReferenceOutside,
        problem.gait_span.clone(),
        format!(
            "the reference trajectory of gait `{}` leaves the model's domain: {error}",
            problem.gait
        ),
        "impossible gait",
        "the gait's numbers cannot be run by its model: change them (e.g. an apex high enough for the leg to touch down)"
            .into(),
    )
}

/// The deepest sub-expression of `e` whose value fails `ok` while all of its operands pass,
/// with that value: the part of an expression to blame for a NaN or an infinity.
fn culprit<D, F>(e: &Expr, slot: &F, ok: &dyn Fn(&D) -> bool) -> Option<(String, D)>
where
    D: DualNum<Primitive = f64> + Copy,
    F: Fn(Slot) -> D,
{
    let found = match e {
        Expr::Const(_) | Expr::Slot(_) => None,
        Expr::Unary(_, a) | Expr::Powi(a, _) | Expr::Powf(a, _) => culprit(a, slot, ok),
        Expr::Binary(_, a, b) => culprit(a, slot, ok).or_else(|| culprit(b, slot, ok)),
    };
    found.or_else(|| {
        let v: D = e.eval(slot);
        (!ok(&v)).then(|| (e.to_string(), v))
    })
}

/// "is infinite", "is undefined (0/0)", or which derivative is not finite. Messages never
/// print a NaN or an infinity as a number.
fn what(value: f64, derivative: Option<(String, f64)>) -> String {
    if value.is_nan() {
        "is undefined (0/0 or alike: not a number)".into()
    } else if value.is_infinite() {
        "is infinite".into()
    } else if let Some((by, d)) = derivative {
        let kind = if d.is_nan() {
            "undefined (0/0 or alike)"
        } else {
            "infinite"
        };
        format!("has an {kind} derivative with respect to {by}")
    } else {
        "is not finite".into()
    }
}

/// `x*`-style reference form of an expression: every control replaced by its reference value.
fn through_reference(e: &Expr) -> Expr {
    match e {
        Expr::Slot(Slot::Control { var, .. }) => {
            Expr::Slot(Slot::Reference(Reference::Control(*var)))
        }
        Expr::Const(_) | Expr::Slot(_) => e.clone(),
        Expr::Unary(f, a) => Expr::Unary(*f, Box::new(through_reference(a))),
        Expr::Powi(a, n) => Expr::Powi(Box::new(through_reference(a)), *n),
        Expr::Powf(a, p) => Expr::Powf(Box::new(through_reference(a)), *p),
        Expr::Binary(f, a, b) => Expr::Binary(
            *f,
            Box::new(through_reference(a)),
            Box::new(through_reference(b)),
        ),
    }
}

fn has_control(e: &Expr) -> bool {
    e.slots().iter().any(|s| matches!(s, Slot::Control { .. }))
}

/// A number for a message, with up to 9 significant digits.
fn num(v: f64) -> String {
    if v != 0.0 && !(1e-4..1e9).contains(&v.abs()) {
        format!("{v:.6e}")
    } else {
        let s = format!("{v:.9}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}

impl TargetMap {
    /// A criterion's value and its derivatives by the final apex are finite at `x`.
    pub(super) fn criterion_finite(&self, c: &Criterion, x: &Apex<f64>) -> Result<(), LowerError> {
        type D5 = DualSVec64<5>;
        let xa = x.to_array();
        let xd: [D5; 5] = std::array::from_fn(|i| D5::from_re(xa[i]).derivative(i));
        let slot = |s: Slot| match s {
            Slot::Apex(v) => xd[v.index()],
            other => D5::from(self.constant(other)),
        };
        // Name a derivative by a component the expression reads (0/0 spreads to all five).
        let read: Vec<usize> = c
            .expr
            .slots()
            .iter()
            .filter_map(|s| match s {
                Slot::Apex(v) => Some(v.index()),
                _ => None,
            })
            .collect();
        let bad_eps = |v: &D5| {
            v.eps.0.as_ref().and_then(|e| {
                let bad = |k: &usize| !e[*k].is_finite();
                read.iter()
                    .copied()
                    .find(bad)
                    .or_else(|| (0..5).find(bad))
                    .map(|k| (k, e[k]))
            })
        };
        let ok = |v: &D5| v.re.is_finite() && bad_eps(v).is_none();
        let v = c.expr.eval(&slot);
        if ok(&v) {
            return Ok(());
        }
        let (text, bad) = culprit(&c.expr, &slot, &ok).unwrap_or((c.expr.to_string(), v));
        let derivative = bad_eps(&bad).map(|(k, d)| (ApexVar::ALL[k].name().to_string(), d));
        Err(located(
            Code::NotFiniteAtReference,
            c.span.clone(),
            format!(
                "`{text}` {} at the reference final apex",
                what(bad.re, derivative)
            ),
            "not finite at the reference",
            format!(
                "a criterion needs a finite value and finite derivatives at the reference final apex (x, xd, y, yd, z) = ({}, {}, {}, {}, {})",
                num(x.x),
                num(x.xd),
                num(x.y),
                num(x.yd),
                num(x.z)
            ),
        ))
    }

    /// A synergy is finite, with finite derivatives, and holds as written at the reference
    /// controls `controls` (chart values per step).
    pub(super) fn synergy_holds(
        &self,
        s: &Synergy,
        controls: &[Vec<f64>],
    ) -> Result<(), LowerError> {
        let value = |st: usize, i: usize| controls[st][i];
        let f64_slot = |sl: Slot| match sl {
            Slot::Control { var, step } => {
                self.control_index(var).map_or(f64::NAN, |i| value(step, i))
            }
            other => self.constant(other),
        };
        let finite = |v: &f64| v.is_finite();
        let not_finite = |text: String, message: String| {
            located(
                Code::NotFiniteAtReference,
                s.span.clone(),
                format!("`{text}` {message} at the reference controls"),
                "not finite at the reference",
                "a synergy needs a finite value and finite derivatives at the reference controls"
                    .into(),
            )
        };
        let residual: f64 = s.residual.eval(&f64_slot);
        if !residual.is_finite() {
            let (text, bad) =
                culprit(&s.residual, &f64_slot, &finite).unwrap_or((s.text.clone(), residual));
            return Err(not_finite(text, what(bad, None)));
        }
        // Derivatives, one control at a time, and the size a change of 1e-9 in each scaled
        // unknown would make.
        let mut sensitivity = 0.0;
        for sl in s.residual.slots() {
            let Slot::Control { var, step } = sl else {
                continue;
            };
            let Some(idx) = self.control_index(var) else {
                continue;
            };
            let seeded = |q: Slot| match q {
                Slot::Control { var: v, step: st } => match self.control_index(v) {
                    Some(i) if st == step && i == idx => Dual64::new(value(st, i), 1.0),
                    Some(i) => Dual64::from(value(st, i)),
                    None => Dual64::from(f64::NAN),
                },
                other => Dual64::from(self.constant(other)),
            };
            let ok = |v: &Dual64| v.re.is_finite() && v.eps.is_finite();
            let d = s.residual.eval(&seeded);
            if !ok(&d) {
                let (text, bad) = culprit(&s.residual, &seeded, &ok).unwrap_or((s.text.clone(), d));
                return Err(not_finite(
                    text,
                    what(bad.re, Some((sl.to_string(), bad.eps))),
                ));
            }
            let scale = self
                .unknowns
                .iter()
                .find(|u| u.step == step && u.index == idx)
                .map_or(1.0, |u| u.scale);
            sensitivity += (d.eps * scale).abs();
        }
        let (l, r): (f64, f64) = (s.lhs.eval(&f64_slot), s.rhs.eval(&f64_slot));
        if (l - r).abs() <= HOLDS * (l.abs() + r.abs() + sensitivity) {
            return Ok(());
        }
        let at: Vec<String> = s
            .residual
            .slots()
            .into_iter()
            .filter_map(|sl| match sl {
                Slot::Control { var, step } => {
                    let i = self.control_index(var)?;
                    let v = value(step, i);
                    Some(if i < 2 && self.chart == crate::model::Chart::Angles {
                        format!("{sl} = {} rad ({} deg)", num(v), num(v.to_degrees()))
                    } else if i < 2 {
                        format!("{sl} = {} m", num(v))
                    } else {
                        format!("{sl} = {} N/m", num(v))
                    })
                }
                _ => None,
            })
            .collect();
        // The same equation through the reference, when that form holds at the reference.
        let (lhs_ref, rhs_ref) = (through_reference(&s.lhs), through_reference(&s.rhs));
        let ref_value = |e: &Expr| -> f64 { e.eval(&|q: Slot| self.constant(q)) };
        let (form, a, b) = match (has_control(&s.lhs), has_control(&s.rhs)) {
            (true, false) => (format!("{} = {lhs_ref}", s.lhs), l, ref_value(&lhs_ref)),
            (false, true) => (format!("{rhs_ref} = {}", s.rhs), ref_value(&rhs_ref), r),
            _ => (
                format!("{} - ({}) = {lhs_ref} - ({rhs_ref})", s.lhs, s.rhs),
                l - r,
                ref_value(&lhs_ref) - ref_value(&rhs_ref),
            ),
        };
        let holds_through_reference = (a - b).abs() <= HOLDS * (l.abs() + r.abs() + sensitivity);
        let hint = if holds_through_reference {
            format!(
                "a synergy must hold at the reference gait; to constrain the controls through their reference values write `{form}`"
            )
        } else {
            "a synergy must hold at the reference gait (at the controls above); slipc never moves its target to make it hold".into()
        };
        Err(located(
            Code::SynergyOffReference,
            s.span.clone(),
            format!(
                "the synergy `{}` does not hold at the reference: its left side is {} and its right side {} there ({})",
                s.text,
                num(l),
                num(r),
                at.join(", ")
            ),
            "does not hold at the reference",
            hint,
        ))
    }

    /// The return map's Jacobians at the reference are finite.
    pub(super) fn jacobian_finite(
        &self,
        f_u: &DMatrix<f64>,
        f_x: &DMatrix<f64>,
    ) -> Result<(), LowerError> {
        let row_name = |i: usize| {
            self.equations
                .get(i)
                .map_or_else(|| format!("row {i}"), |e| format!("`{}`", e.text))
        };
        let span_of = |i: usize| {
            let nc = self.problem.criteria.len();
            if i < nc {
                self.problem.criteria[i].span.clone()
            } else {
                self.problem
                    .synergies
                    .get(i - nc)
                    .map_or(self.problem.span.clone(), |s| s.span.clone())
            }
        };
        let bad = |m: &DMatrix<f64>| {
            (0..m.nrows())
                .flat_map(|i| (0..m.ncols()).map(move |k| (i, k)))
                .find(|&(i, k)| !m[(i, k)].is_finite())
        };
        let found = bad(f_u)
            .map(|(i, k)| {
                let by = self
                    .unknowns
                    .get(k)
                    .map_or_else(|| format!("unknown {k}"), |u| u.name.clone());
                (i, by, f_u[(i, k)])
            })
            .or_else(|| {
                bad(f_x).map(|(i, k)| {
                    let by = format!("the initial {}", ApexVar::ALL[k % 5].name());
                    (i, by, f_x[(i, k)])
                })
            });
        match found {
            None => Ok(()),
            Some((i, by, v)) => Err(located(
                Code::NotFiniteAtReference,
                span_of(i),
                format!(
                    "the derivative of {} with respect to {by} is {} at the reference",
                    row_name(i),
                    if v.is_nan() { "undefined (0/0 or alike)" } else { "infinite" }
                ),
                "not differentiable at the reference",
                "the return map must be differentiable at the reference point: check the spring law and the gait's numbers".into(),
            )),
        }
    }
}
