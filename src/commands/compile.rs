//! `slipc compile` (and Python's `Problem.compile`): the lowered target map of a problem as a
//! document: unknowns, equations as written, reference point, `f*`, residual and Jacobian at
//! the reference with its singular values, and the scaling.
//!
//! Owns the document's shape; the map is `lower`'s. It must not render text.

use serde::Serialize;

use crate::lower::{Equation, TargetMap, Unknown};
use crate::model::{Apex, Controls};
use crate::report::Failure;
use crate::solve::{ParametrisedMap, singular_values};

#[derive(Serialize)]
pub struct EquationOut<'a> {
    #[serde(flatten)]
    pub equation: &'a Equation,
    /// The lowered expression (`h_i` of the final apex, or the synergy residual `lhs - rhs`).
    pub expr: String,
}

#[derive(Serialize)]
pub struct Reference {
    pub apexes: Vec<Apex<f64>>,
    pub controls: Vec<Controls<f64>>,
    pub chart_controls: Vec<Vec<f64>>,
    pub unknowns: Vec<f64>,
}

#[derive(Serialize)]
pub struct Scaling {
    pub unknowns: String,
    pub rows: String,
}

#[derive(Serialize)]
pub struct CompileReport<'a> {
    pub problem: &'a str,
    pub gait: &'a str,
    pub maneuver: Option<&'a str>,
    pub horizon: usize,
    pub chart: crate::model::Chart,
    pub start: usize,
    pub unknowns: &'a [Unknown],
    pub equations: Vec<EquationOut<'a>>,
    pub reference: Reference,
    pub target: Vec<f64>,
    pub residual: Vec<f64>,
    pub jacobian: Vec<Vec<f64>>,
    pub singular_values: Vec<f64>,
    pub scaling: Scaling,
}

/// Each equation with its lowered expression: the criteria's `h_i`, then the synergies'
/// residuals `lhs - rhs` (the order lowering gives them, for either kind of problem).
fn lowered<'a>(
    equations: &'a [Equation],
    criteria: &[crate::check::spec::Criterion],
    synergies: &[crate::check::spec::Synergy],
) -> Vec<EquationOut<'a>> {
    equations
        .iter()
        .enumerate()
        .map(|(i, e)| EquationOut {
            equation: e,
            expr: match criteria.get(i) {
                Some(c) => c.expr.to_string(),
                None => synergies
                    .get(i - criteria.len())
                    .map(|s| s.residual.to_string())
                    .unwrap_or_default(),
            },
        })
        .collect()
}

pub fn report(map: &TargetMap) -> Result<CompileReport<'_>, Failure> {
    let p0 = map.reference_parameters();
    let lin = map.linearise(&p0, &map.reference_unknowns).map_err(|e| {
        Failure::coded(
            format!("domain.{}", e.leave.code()),
            format!("the reference point leaves the domain: {e}"),
            1,
        )
    })?;
    let l = map.slip.params.leg();
    let equations = lowered(
        &map.equations,
        &map.problem.criteria,
        &map.problem.synergies,
    );
    let k = map
        .unknowns
        .iter()
        .find(|u| u.unit == "k*")
        .map(|u| u.scale)
        .unwrap_or(map.reference_controls[0][2]);
    Ok(CompileReport {
        problem: &map.problem.name,
        gait: &map.problem.gait,
        maneuver: map.problem.maneuver.as_deref(),
        horizon: map.horizon,
        chart: map.chart,
        start: map.start,
        unknowns: &map.unknowns,
        equations,
        reference: Reference {
            apexes: map.reference_apexes.clone(),
            controls: map
                .reference_controls
                .iter()
                .map(|c| Controls::from_array(map.chart.to_angles(c, l)))
                .collect(),
            chart_controls: map.reference_controls.clone(),
            unknowns: map.reference_unknowns.iter().copied().collect(),
        },
        target: map.equations.iter().map(|e| e.target).collect(),
        residual: lin.f.iter().copied().collect(),
        jacobian: (0..lin.f_u.nrows())
            .map(|r| lin.f_u.row(r).iter().copied().collect())
            .collect(),
        singular_values: singular_values(&lin.f_u)
            .map_err(|e| Failure::coded("internal", format!("df/dU at the reference: {e}"), 1))?,
        scaling: Scaling {
            unknowns: format!(
                "angles in rad, foot offsets in units of the leg (l = {l} m), stiffnesses in units of k* = {k:.6e} N/m"
            ),
            rows: "each equation divided by the largest entry of its row of df/dU at the reference"
                .into(),
        },
    })
}

/// The reference point of a declared problem, in the model's coordinates and controls.
#[derive(Serialize)]
pub struct DeclaredReference {
    pub sections: Vec<Vec<f64>>,
    pub controls: Vec<Vec<f64>>,
    pub unknowns: Vec<f64>,
}

/// `slipc compile` of a problem on a declared model (docs/models.md): the same document in
/// the model's names (`docs/schema/compile_declared.json`).
#[derive(Serialize)]
pub struct DeclaredCompileReport<'a> {
    pub problem: &'a str,
    pub model: &'a str,
    pub gait: &'a str,
    pub horizon: usize,
    /// The section coordinates, the order of every section.
    pub coordinate_names: Vec<String>,
    /// Their units as declared.
    pub coordinate_units: Vec<String>,
    /// The controls, the order of every step's controls.
    pub control_names: Vec<String>,
    pub control_units: Vec<String>,
    pub unknowns: &'a [crate::lower::declared::DeclaredUnknown],
    pub equations: Vec<EquationOut<'a>>,
    pub reference: DeclaredReference,
    pub target: Vec<f64>,
    pub residual: Vec<f64>,
    pub jacobian: Vec<Vec<f64>>,
    pub singular_values: Vec<f64>,
    pub scaling: Scaling,
}

/// The compiled form of a declared problem: its map's unknowns and equations, and the scaled
/// linearisation lowering made at the reference (the one its row scales come from).
pub fn declared_report(
    map: &crate::lower::declared::DeclaredMap,
) -> Result<DeclaredCompileReport<'_>, Failure> {
    let m = map.model();
    let lin = map.reference_linearisation();
    let equations = lowered(
        &map.equations,
        &map.problem.criteria,
        &map.problem.synergies,
    );
    Ok(DeclaredCompileReport {
        problem: &map.problem.name,
        model: &m.name,
        gait: &map.problem.gait,
        horizon: map.horizon,
        coordinate_names: m.coord_names().iter().map(|s| s.to_string()).collect(),
        coordinate_units: m.coords.iter().map(|&i| m.vars[i].unit.clone()).collect(),
        control_names: m.control_names().iter().map(|s| s.to_string()).collect(),
        control_units: m.control_units(),
        unknowns: &map.unknowns,
        equations,
        reference: DeclaredReference {
            sections: map.reference_sections.clone(),
            controls: map.reference_controls.clone(),
            unknowns: map.reference_unknowns.iter().copied().collect(),
        },
        target: map.equations.iter().map(|e| e.target).collect(),
        residual: lin.f.iter().copied().collect(),
        jacobian: (0..lin.f_u.nrows())
            .map(|r| lin.f_u.row(r).iter().copied().collect())
            .collect(),
        singular_values: singular_values(&lin.f_u)
            .map_err(|e| Failure::coded("internal", format!("df/dU at the reference: {e}"), 1))?,
        scaling: Scaling {
            unknowns: "a control with a unit in units of the magnitude of its reference value (1 where that is zero), a dimensionless one (an angle) as it is".into(),
            rows: "each equation divided by the largest entry of its row of df/dU at the reference"
                .into(),
        },
    })
}
