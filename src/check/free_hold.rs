//! `free = ...` or `hold = ...`: which of a step's controls (the chart's four, then the
//! actuation's) are the problem's unknowns, in chart order; the gait kind's default when
//! neither is given.
//!
//! Owns the checks of the control lists (a control of the other chart, an unknown name, one
//! listed twice, both fields given, none left free). It must not know the horizon or count the
//! unknowns (`problem_item.rs`).

use super::Checker;
use super::resolve;
use crate::diag::{Code, Diagnostic, did_you_mean};
use crate::expr::Control;
use crate::syntax::ast::{Decl, ExprKind, Ident, Stmt};

impl Checker<'_> {
    /// The free controls in chart order, from `free = ...` or `hold = ...` or the default.
    pub(super) fn free_controls(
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
}

fn names(chart: &[Control]) -> String {
    chart
        .iter()
        .map(|c| c.name())
        .collect::<Vec<_>>()
        .join(", ")
}
