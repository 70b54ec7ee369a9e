//! A family of gaits (`slipc gait --sweep`, Python's `Spec.gait_sweep`): one defining value of
//! a gait swept from one value to another in equal steps, each gait continued from the previous
//! one (`gait::continuation`), until the family ends.
//!
//! Owns the sweep's argument (`NAME=FROM:TO:STEP`, the path and units of `--set`), its checks
//! (a gait's defining value, a step of the right sign, at most [`MAX_POINTS`] points), the rows
//! and where the family ends, and the CSV bytes of the rows. Each point is the spec with the
//! value spliced in by `syntax::overrides` and checked like any `--set`, so a swept value is
//! held to the spec's own rules. It must not render text or write files (the CLI does), nor
//! solve a gait any other way than `gait` does.

use serde::Serialize;
use thiserror::Error;

use super::{LowerError, gait_report::report_of, slip_of};
use crate::check::spec::{GAIT_KINDS, GaitParams, Spec};
use crate::check::units::{Dim, si_value};
use crate::gait::{Gait, continuation};
use crate::model::Accuracy;
use crate::syntax::overrides::{self, Override};

use super::GaitReport;

/// The most points one sweep may have (`5m/s:9m/s:0.1m/s` has 41).
pub const MAX_POINTS: usize = 10_001;

/// A sweep as given: `NAME=FROM:TO:STEP`, each a quantity as `--set` takes it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepArg {
    /// `gait.field`, as `--set` names it.
    pub name: String,
    pub from: String,
    pub to: String,
    pub step: String,
}

/// A sweep that cannot run as given (an argument error: exit 2).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SweepError {
    #[error("--sweep {0}")]
    Argument(String),
    #[error(transparent)]
    Lower(#[from] LowerError),
}

fn argument(m: impl Into<String>) -> SweepError {
    SweepError::Argument(m.into())
}

impl SweepArg {
    /// Split `NAME=FROM:TO:STEP`.
    pub fn parse(arg: &str) -> Result<SweepArg, SweepError> {
        let example = "e.g. `running.contact_speed=5m/s:9m/s:0.1m/s`";
        let (name, range) = arg
            .split_once('=')
            .ok_or_else(|| argument(format!("`{arg}` is not `NAME=FROM:TO:STEP` ({example})")))?;
        let parts: Vec<&str> = range.split(':').map(str::trim).collect();
        let [from, to, step] = parts.as_slice() else {
            return Err(argument(format!(
                "`{arg}`: the range `{range}` is not `FROM:TO:STEP` ({example})"
            )));
        };
        if name.trim().is_empty() || [from, to, step].iter().any(|p| p.is_empty()) {
            return Err(argument(format!(
                "`{arg}` is not `NAME=FROM:TO:STEP` ({example})"
            )));
        }
        Ok(SweepArg {
            name: name.trim().to_string(),
            from: from.to_string(),
            to: to.to_string(),
            step: step.to_string(),
        })
    }
}

/// What is swept, resolved against a spec: all SI.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepPlan {
    /// `gait.field`.
    pub name: String,
    pub gait: String,
    pub field: String,
    /// The value's SI unit (`m/s`; `rad` for angles).
    pub unit: &'static str,
    pub from: f64,
    pub to: f64,
    pub step: f64,
    pub points: usize,
}

/// The SI unit a value of dimension `dim` is written in (the dimensions of gait fields).
fn si_unit(dim: Dim) -> &'static str {
    match dim {
        Dim::LENGTH => "m",
        Dim::TIME => "s",
        Dim::SPEED => "m/s",
        Dim::STIFFNESS => "N/m",
        Dim::MASS => "kg",
        Dim::FORCE => "N",
        Dim::ACCELERATION => "m/s^2",
        _ => "rad",
    }
}

/// Resolve `arg` against `spec`: a defining value of one of its gaits (a field of the gait's
/// kind, given in the spec: for a `neutral` gait not the value it solves), with its range in SI.
/// `set` are the `--set` names already applied: the swept one may not be among them.
pub fn plan(spec: &Spec, arg: &SweepArg, set: &[String]) -> Result<SweepPlan, SweepError> {
    let name = &arg.name;
    let (item, field) = name.split_once('.').ok_or_else(|| {
        argument(format!(
            "`{name}` is not `gait.field`: a sweep runs over a gait's defining value, e.g. `running.contact_speed`"
        ))
    })?;
    let Some(g) = spec.gait(item) else {
        let what = if spec.model(item).is_some() {
            format!("`{item}` is a model")
        } else if spec.problem(item).is_some() {
            format!("`{item}` is a problem")
        } else if spec.maneuver(item).is_some() {
            format!("`{item}` is a maneuver")
        } else {
            format!("the spec has no gait named `{item}`")
        };
        let gaits: Vec<String> = spec.gaits.iter().map(|g| format!("`{}`", g.name)).collect();
        return Err(argument(format!(
            "`{name}`: {what}; a sweep runs over a gait's defining value (the spec's gaits: {})",
            if gaits.is_empty() {
                "none".to_string()
            } else {
                gaits.join(", ")
            }
        )));
    };
    let kind = GAIT_KINDS
        .iter()
        .find(|d| d.kind == g.kind)
        .ok_or_else(|| LowerError::Internal(format!("gait kind {} has no table row", g.kind)))?;
    let solved_by_neutral = |f: &str| match &g.params {
        GaitParams::Neutral {
            theta,
            k,
            apex_height,
            speed,
        } => match f {
            "theta" => theta.is_none(),
            "k" => k.is_none(),
            "apex_height" => apex_height.is_none(),
            "speed" => speed.is_none(),
            _ => false,
        },
        _ => false,
    };
    let defining: Vec<&str> = kind
        .fields
        .iter()
        .map(|f| f.name)
        .filter(|f| !solved_by_neutral(f))
        .collect();
    let Some(def) = kind
        .fields
        .iter()
        .find(|f| f.name == field && !solved_by_neutral(f.name))
    else {
        let why = if solved_by_neutral(field) {
            format!("`{field}` is the value gait `{item}` solves, not one it is given")
        } else {
            format!(
                "`{field}` is not a defining value of gait `{item}` ({})",
                g.kind
            )
        };
        return Err(argument(format!(
            "`{name}`: {why}; its defining values: {}",
            defining.join(", ")
        )));
    };
    if set.iter().any(|s| s == name) {
        return Err(argument(format!(
            "`{name}` is also given by --set: give it once, as the sweep"
        )));
    }
    let q = |text: &str, what: &str| {
        si_value(text, def.dim).map_err(|e| argument(format!("`{name}` {what}: {e}")))
    };
    let (from, to, step) = (
        q(&arg.from, "from")?,
        q(&arg.to, "to")?,
        q(&arg.step, "step")?,
    );
    if step == 0.0 {
        return Err(argument(format!(
            "`{name}`: the step `{}` is zero",
            arg.step
        )));
    }
    if (to - from) * step < 0.0 {
        return Err(argument(format!(
            "`{name}`: the step `{}` goes away from `{}`: from `{}` it must be {}",
            arg.step,
            arg.to,
            arg.from,
            if to > from { "positive" } else { "negative" }
        )));
    }
    // Points from, from + step, …, up to `to` (within a millionth of a step, so that
    // `5:9:0.1` ends at 9 despite the rounding of 0.1).
    let intervals = ((to - from) / step + 1e-6).floor();
    if !(intervals.is_finite() && intervals < MAX_POINTS as f64) {
        return Err(argument(format!(
            "`{name}`: {}:{}:{} has more than {MAX_POINTS} points: take a larger step or a shorter range",
            arg.from, arg.to, arg.step
        )));
    }
    // Proven finite, at least 0 and below MAX_POINTS above: the cast is exact.
    let points = intervals as usize + 1;
    Ok(SweepPlan {
        name: name.clone(),
        gait: item.to_string(),
        field: field.to_string(),
        unit: si_unit(def.dim),
        from,
        to,
        step,
        points,
    })
}

impl SweepPlan {
    /// The `i`-th value (SI); the last is `to` itself when the range ends on it.
    pub fn value(&self, i: usize) -> f64 {
        let v = self.from + i as f64 * self.step;
        if i + 1 == self.points && (v - self.to).abs() <= 1e-6 * self.step.abs() {
            self.to
        } else {
            v
        }
    }
}

/// One point of the sweep: the swept value and its gait, or why there is none.
#[derive(Debug, Clone, Serialize)]
pub struct SweepRow {
    /// The swept value (SI, the plan's unit).
    pub value: f64,
    pub solved: bool,
    /// The gait's report, as `slipc gait --json` lists it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gait: Option<GaitReport>,
    /// Why there is no gait at this value.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
}

/// Where the family ends: the last value solved and the failure of the next.
#[derive(Debug, Clone, Serialize)]
pub struct SweepEnd {
    /// The last value whose gait was solved (none if no value of the sweep solved).
    pub last_solved: Option<f64>,
    /// The value that could not be solved after it.
    pub value: f64,
    pub reason: String,
    /// Values of the sweep not tried past the end.
    pub not_tried: usize,
}

/// A swept family of gaits.
#[derive(Debug, Clone, Serialize)]
pub struct GaitSweep {
    pub sweep: SweepPlan,
    pub rows: Vec<SweepRow>,
    /// `None` when every value was solved.
    pub end: Option<SweepEnd>,
}

/// The spec `source` (the text `spec` was checked from) with the plan's `i`-th value spliced in,
/// checked, and its gait's defining values.
fn point(source: &str, plan: &SweepPlan, i: usize) -> Result<(Spec, f64), String> {
    let v = plan.value(i);
    let text = if plan.unit == "rad" {
        format!("{v:?}")
    } else {
        format!("{v:?} {}", plan.unit)
    };
    let o = Override {
        name: plan.name.clone(),
        value: text,
    };
    let ast = crate::syntax::parse(source).map_err(|d| first(&d))?;
    let applied = overrides::apply(source, &ast, &[o]).map_err(|e| e.to_string())?;
    let spec = crate::check::check_source(&applied.source).map_err(|d| first(&d))?;
    Ok((spec, v))
}

fn first(d: &crate::diag::Diagnostics) -> String {
    d.0.first()
        .map(|x| format!("the spec refuses this value: {}", x.message))
        .unwrap_or_else(|| "the spec refuses this value".into())
}

/// Run the sweep `plan` over the spec `source` (`spec` is its checked form): each gait
/// continued from the previous row's, a row with no previous gait solved as `slipc gait`
/// solves it; the family ends at the first failure after a solved row.
pub fn gait_sweep(source: &str, spec: &Spec, plan: &SweepPlan) -> Result<GaitSweep, SweepError> {
    let decl = spec
        .gait(&plan.gait)
        .ok_or_else(|| LowerError::Internal(format!("gait `{}` is missing", plan.gait)))?;
    let slip = slip_of(spec, &decl.model, Accuracy::default())?;
    let mut rows = Vec::new();
    let mut previous: Option<(f64, Gait)> = None;
    let mut failed: Option<(f64, String)> = None;
    for i in 0..plan.points {
        let (spec_i, v) = match point(source, plan, i) {
            Ok(p) => p,
            Err(reason) => {
                let v = plan.value(i);
                rows.push(failure_row(v, &reason));
                failed = Some((v, reason));
                if previous.is_some() {
                    break;
                }
                continue;
            }
        };
        let decl_i = spec_i
            .gait(&plan.gait)
            .ok_or_else(|| LowerError::Internal(format!("gait `{}` is missing", plan.gait)))?;
        let target = &decl_i.params;
        let solved = match &previous {
            Some((_, g)) => {
                continuation::continue_to(&slip, g, target, 1.0, continuation::Origin::Previous)
            }
            None => Gait::solve(&slip, target),
        };
        let report = solved
            .map_err(|error| LowerError::Gait {
                gait: plan.gait.clone(),
                error,
                span: decl_i.span.clone(),
            })
            .and_then(|g| report_of(&spec_i, &plan.gait, &slip, &g).map(|r| (g, r)));
        match report {
            Ok((g, r)) => {
                rows.push(SweepRow {
                    value: v,
                    solved: true,
                    gait: Some(r),
                    failure: None,
                });
                previous = Some((v, g));
                failed = None;
            }
            Err(e) => {
                let reason = e.to_string();
                rows.push(failure_row(v, &reason));
                failed = Some((v, reason));
                if previous.is_some() {
                    break;
                }
            }
        }
    }
    let end = failed.map(|(value, reason)| SweepEnd {
        last_solved: previous.as_ref().map(|p| p.0),
        value,
        reason,
        not_tried: plan.points - rows.len(),
    });
    Ok(GaitSweep {
        sweep: plan.clone(),
        rows,
        end,
    })
}

fn failure_row(value: f64, reason: &str) -> SweepRow {
    SweepRow {
        value,
        solved: false,
        gait: None,
        failure: Some(reason.to_string()),
    }
}

impl GaitSweep {
    /// The rows as CSV: a header with units as the other commands' CSVs carry them (SI,
    /// angles in radians), one line per value, empty cells where there is no gait. Names are
    /// identifiers and cells numbers, so nothing needs quoting.
    pub fn csv(&self) -> String {
        use std::fmt::Write as _;
        let mut s = format!(
            "{} [{}],solved,theta [rad],k [N/m],apex_height [m],apex_speed [m/s],contact_time [s],flight_time [s],contact_speed [m/s],step_length [m],leg_compression [m],peak_force [body weights],flight_height [m]\n",
            self.sweep.name, self.sweep.unit
        );
        for r in &self.rows {
            let _ = write!(s, "{},{}", r.value, r.solved);
            match &r.gait {
                Some(g) => {
                    let u = g.controls[0];
                    let m = &g.summary;
                    for x in [
                        u.theta,
                        u.kc,
                        g.apex.z,
                        g.apex.xd,
                        m.contact_time,
                        m.flight_time,
                        m.contact_speed,
                        m.step_length,
                        m.leg_compression,
                        m.peak_force,
                        m.flight_height,
                    ] {
                        let _ = write!(s, ",{x}");
                    }
                }
                None => s.push_str(&",".repeat(11)),
            }
            s.push('\n');
        }
        s
    }
}
