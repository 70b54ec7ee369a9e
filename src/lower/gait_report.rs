//! The solved reference gait as `slipc gait` reports it (and Python's `Spec.gait`): its
//! controls, apex, the measured summary of its reference step, its turn.
//!
//! Owns the report's shape and the one failure particular to it, a solved gait whose reference
//! step leaves the model's domain (a located spec error at the gait's declaration). It must not
//! render or print: the CLI and the Python package serialize the same struct.

use serde::Serialize;

use super::{LowerError, solve_gait};
use crate::check::spec::{GaitKind, Spec, Spring};
use crate::diag::{Code, Diagnostic};
use crate::gait::{Gait, GaitSummary};
use crate::model::{Apex, Controls, Slip};

/// One solved gait.
#[derive(Debug, Clone, Serialize)]
pub struct GaitReport {
    pub name: String,
    pub model: String,
    pub kind: GaitKind,
    /// The controls `u*_j` of the gait's steps.
    pub controls: Vec<Controls<f64>>,
    /// The apex `x*_0`.
    pub apex: Apex<f64>,
    #[serde(flatten)]
    pub summary: GaitSummary,
    /// Heading change per step (rad).
    pub turn: f64,
    /// Centre of the circle a turning gait runs (m).
    pub centre: Option<[f64; 2]>,
}

/// Solve gait `name` of a checked spec and measure its reference step.
pub fn gait_report(spec: &Spec, name: &str) -> Result<GaitReport, LowerError> {
    let (slip, gait) = solve_gait(spec, name)?;
    report_of(spec, name, &slip, &gait)
}

/// The report of gait `name` of `spec`, solved as `gait` on its model `slip`.
pub(super) fn report_of(
    spec: &Spec,
    name: &str,
    slip: &Slip<Spring>,
    gait: &Gait,
) -> Result<GaitReport, LowerError> {
    let decl = spec
        .gait(name)
        .ok_or_else(|| LowerError::Internal(format!("gait `{name}` was checked but is missing")))?;
    // The reference step of a solved gait leaving the domain means the gait is impossible
    // for its model: a spec error at the gait's declaration.
    let summary = gait.summary(slip).map_err(|e| {
        LowerError::Spec(Box::new(
            Diagnostic::new(
                Code::ReferenceOutside,
                decl.span.clone(),
                format!("the reference trajectory of gait `{name}` leaves the model's domain: {e}"),
            )
            .label("impossible gait")
            .hint("the gait's numbers cannot be run by its model: change them (e.g. an apex high enough for the leg to touch down)"),
        ))
    })?;
    Ok(GaitReport {
        name: name.to_string(),
        model: decl.model.clone(),
        kind: decl.kind,
        controls: gait.controls.clone(),
        apex: gait.apex,
        summary,
        turn: gait.turn,
        centre: gait.centre,
    })
}
