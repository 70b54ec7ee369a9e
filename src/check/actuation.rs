//! The `actuation { … }` block of a problem (paper Appendices A and B): more leg actuation
//! than the paper's four controls. Entries, in order:
//!
//! - `k2 = extension(0.5)`: a further decompression phase, of stiffness `k2`, from when the
//!   leg has re-extended half its bottom compression;
//! - `k3 = after(20 ms)`: one from 20 ms after bottom;
//! - `dl = rest_length`: the leg's rest length changes by `dl` at bottom.
//!
//! Owns the block's checking only: the model's [`Actuation`] and the extra controls it adds to
//! every step, in the model's order (`k2`, `k3`, …, then `dl`). It must not integrate anything.

use super::Checker;
use super::ValueRule;
use super::resolve::Scope;
use super::units::Dim;
use crate::diag::{Code, Diagnostic};
use crate::expr::Control;
use crate::model::actuation::{MAX_SWITCHES, SWITCH_NAMES};
use crate::model::{Actuation, Switch};
use crate::syntax::ast::{self, ExprKind, Ident, Stmt};

const FORMS: &str = "`k2 = extension(0.5)`, `k2 = after(20 ms)` or `dl = rest_length`";

impl Checker<'_> {
    /// The actuation of a problem's `actuation` block and the controls it adds to each step.
    pub(super) fn actuation(
        &mut self,
        field: Option<(&Ident, &Stmt)>,
        scope: &Scope,
    ) -> (Actuation, Vec<Control>) {
        let none = (Actuation::default(), Vec::new());
        let Some((n, s)) = field else {
            return none;
        };
        let Stmt::Block { entries, .. } = s else {
            self.block_expected(n, "actuation");
            return none;
        };
        let before = self.errors.len();
        let mut switches: Vec<Switch> = Vec::new();
        let mut rest: Option<&ast::Entry> = None;
        let mut named = 0;
        for e in entries {
            let ([k, v], None) = (e.sides.as_slice(), &e.label) else {
                self.actuation_error(e.span.clone(), "not an actuation entry", None);
                continue;
            };
            let ExprKind::Name(name) = &k.kind else {
                self.actuation_error(k.span.clone(), "expected a control name", None);
                continue;
            };
            if name == "dl" {
                if rest.is_some() {
                    self.err(
                        Diagnostic::new(Code::Duplicate, k.span.clone(), "`dl` is declared twice")
                            .label("again"),
                    );
                } else if matches!(&v.kind, ExprKind::Name(w) if w == "rest_length") {
                    rest = Some(e);
                } else {
                    self.actuation_error(
                        v.span.clone(),
                        "`dl` is the rest-length change: write `dl = rest_length`",
                        Some("expected `rest_length`"),
                    );
                }
                continue;
            }
            let Some(i) = SWITCH_NAMES.iter().position(|w| w == name) else {
                let hint = if name.starts_with('k') {
                    format!("the schedule's stiffnesses are k2 to k{}", MAX_SWITCHES + 1)
                } else {
                    format!("entries are {FORMS}")
                };
                self.err(
                    Diagnostic::new(
                        Code::Actuation,
                        k.span.clone(),
                        format!("`{name}` is not an actuation control"),
                    )
                    .label("unknown")
                    .hint(hint),
                );
                continue;
            };
            if i != named {
                let want = SWITCH_NAMES.get(named).copied().unwrap_or("none");
                self.err(
                    Diagnostic::new(
                        Code::Actuation,
                        k.span.clone(),
                        format!(
                            "the schedule's stiffnesses are named in order: expected `{want}` here, found `{name}`"
                        ),
                    )
                    .label("out of order")
                    .hint("the phase after the n-th switch has stiffness k(n+1): k2, k3, …"),
                );
                continue;
            }
            // A bad value is reported once; the next name is still checked against its place.
            named += 1;
            if let Some(sw) = self.switch(v, scope) {
                switches.push(sw);
            }
        }
        if self.errors.len() > before {
            return none;
        }
        // Within MAX_SWITCHES (names) and each switch checked: the model accepts it.
        let Ok(act) = Actuation::new(switches, rest.is_some()) else {
            self.actuation_error(n.span.clone(), "the schedule cannot be integrated", None);
            return none;
        };
        let mut controls: Vec<Control> = (0..act.switches().len())
            .map(|i| Control::Switch(i as u8))
            .collect();
        if act.rest_length() {
            controls.push(Control::RestLength);
        }
        (act, controls)
    }

    /// `extension(fraction)` or `after(time)`.
    fn switch(&mut self, v: &ast::Expr, scope: &Scope) -> Option<Switch> {
        let ExprKind::Call { func, args } = &v.kind else {
            self.actuation_error(
                v.span.clone(),
                "a schedule switch is `extension(fraction)` or `after(time)`",
                Some("expected a switch"),
            );
            return None;
        };
        let [arg] = args.as_slice() else {
            self.actuation_error(
                v.span.clone(),
                &format!("`{}` takes one argument", func.name),
                Some("one argument"),
            );
            return None;
        };
        match func.name.as_str() {
            "extension" => {
                let f = self.constant(arg, "extension", Dim::NONE, ValueRule::Finite, scope)?;
                if !(f > 0.0 && f < 1.0) {
                    self.err(
                        Diagnostic::new(
                            Code::Actuation,
                            arg.span.clone(),
                            format!(
                                "the re-extension fraction must lie strictly between 0 and 1, found {f}"
                            ),
                        )
                        .label("out of range")
                        .hint("0.5: when the leg has re-extended half its bottom compression"),
                    );
                    return None;
                }
                Some(Switch::Extension { fraction: f })
            }
            "after" => {
                let t = self.constant(arg, "after", Dim::TIME, ValueRule::Positive, scope)?;
                Some(Switch::After { time: t })
            }
            other => {
                self.actuation_error(
                    func.span.clone(),
                    &format!("`{other}` is not a schedule switch"),
                    Some("expected `extension` or `after`"),
                );
                None
            }
        }
    }

    fn actuation_error(&mut self, span: crate::diag::Span, message: &str, label: Option<&str>) {
        self.err(
            Diagnostic::new(Code::Actuation, span, message.to_string())
                .label(label.unwrap_or("not an actuation entry"))
                .hint(format!("actuation entries are {FORMS}")),
        );
    }
}
