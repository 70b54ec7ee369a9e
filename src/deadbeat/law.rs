//! The deadbeat control law at one perturbed apex (§2.5): continuation from the reference
//! point along the segment to the perturbed apex (and, for maneuvers, from the gait's targets
//! to the maneuver's), then an independent re-check of the answer at a finer integrator
//! accuracy.

use nalgebra::DVector;
use serde::Serialize;
use thiserror::Error;

use crate::check::units::{Dim, si_value};
use crate::lower::TargetMap;
use crate::model::{Apex, Controls};
use crate::solve::{
    Continuation, ContinuationConfig, ContinuationFailure, ContinuationStats, Linearised,
    NewtonConfig, Segment,
};

/// A perturbation of the initial apex: deltas of `(x, xd, y, yd, z)` from the reference.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Perturbation(pub [f64; 5]);

/// The dimension of each apex component `(x, xd, y, yd, z)`: lengths and speeds.
pub const APEX_DIMS: [Dim; 5] = [
    Dim::LENGTH,
    Dim::SPEED,
    Dim::LENGTH,
    Dim::SPEED,
    Dim::LENGTH,
];

/// An apex component's delta read from `name=value`, with its unit (`5cm`, `-0.03m/s`; bare
/// numbers are m and m/s): the component's index and its SI value.
pub fn apex_delta(part: &str) -> Result<(usize, f64), String> {
    let (name, value) = part
        .split_once('=')
        .ok_or_else(|| format!("`{part}` is not `name=delta` (names: x, xd, y, yd, z)"))?;
    let i = Apex::<f64>::NAMES
        .iter()
        .position(|n| *n == name.trim())
        .ok_or_else(|| {
            let also = if name.trim().starts_with("ground[") {
                " (a ground height `ground[j]` is a perturbation of `solve` and a slice axis of `domain`; a run's ground is `simulate --terrain`)"
            } else {
                ""
            };
            format!(
                "`{}` is not an apex component (x, xd, y, yd, z){also}",
                name.trim()
            )
        })?;
    let v = si_value(value.trim(), APEX_DIMS[i]).map_err(|e| format!("{}: {e}", name.trim()))?;
    Ok((i, v))
}

impl Perturbation {
    /// Parse `name=delta,…` with names `x, xd, y, yd, z`, e.g. `y=5cm,xd=-0.03`. A component
    /// named twice is refused (neither value would be the user's whole intent).
    pub fn parse(text: &str) -> Result<Perturbation, String> {
        let mut d = [0.0; 5];
        let mut seen = [false; 5];
        for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let (i, v) = apex_delta(part)?;
            if seen[i] {
                return Err(format!(
                    "`{}` is given twice in `{text}`: give each component once",
                    Apex::<f64>::NAMES[i]
                ));
            }
            seen[i] = true;
            d[i] = v;
        }
        Ok(Perturbation(d))
    }

    /// The perturbed apex.
    pub fn apply(&self, x: &Apex<f64>) -> Apex<f64> {
        let a = x.to_array();
        Apex::from_array(std::array::from_fn(|i| a[i] + self.0[i]))
    }
}

/// The deadbeat controls for one initial apex.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Solution {
    /// Controls of every step in the paper's angles.
    pub controls: Vec<Controls<f64>>,
    /// The same in the problem's chart, each step followed by its extra actuation controls
    /// (`actuation { … }`: `k2`, …, `dl`).
    pub chart_controls: Vec<Vec<f64>>,
    /// `x_0, …, x_N`.
    pub apexes: Vec<Apex<f64>>,
    /// `max |f - f*|` (unscaled, SI), re-evaluated independently at a finer accuracy.
    pub residual: f64,
    /// The same at the problem's own accuracy, scaled as Newton saw it.
    pub scaled_residual: f64,
    /// Each row of equation (16), criteria then synergies: its residual in its own units and
    /// what the solver's tolerance bounds it by there.
    pub residuals: Vec<RowResidual>,
    /// `‖x_1 - x*_1‖`, the distance from one-step correction (Figs. 7, 9), over all five
    /// apex components (m and m/s mixed).
    pub one_step_distance: f64,
    /// `‖h(x_1) - h(x*_1)‖`, the same measured in the problem's criteria: 0 when the first
    /// step alone corrects what the problem corrects (a path problem ignores along-track
    /// drift, which the five-component distance counts).
    /// Absent where a criterion is not finite at `x_1` (far outside the reference).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub one_step_criteria_distance: Option<f64>,
    pub stats: ContinuationStats,
    #[serde(skip)]
    pub unknowns: DVector<f64>,
}

/// `max |f - f*|` over the rows `f - f*` of a solution (infinite where they could not be
/// evaluated), and each row with the bound the solver's tolerance gives it in its own units.
pub(crate) fn row_residuals(
    equations: &[crate::lower::Equation],
    rows: Option<&DVector<f64>>,
    tolerance: f64,
) -> (f64, Vec<RowResidual>) {
    let residual = rows.map_or(f64::INFINITY, |r| r.amax());
    let residuals = rows
        .map(|r| {
            equations
                .iter()
                .zip(r.iter())
                .map(|(e, v)| RowResidual {
                    kind: e.kind,
                    equation: e.text.clone(),
                    residual: *v,
                    bound: tolerance / e.scale,
                })
                .filter(|row| row.residual.is_finite() && row.bound.is_finite())
                .collect()
        })
        .unwrap_or_default();
    (residual, residuals)
}

/// One row of equation (16) at a solution.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RowResidual {
    /// `criterion` or `synergy`.
    pub kind: &'static str,
    /// The row as written in the spec.
    pub equation: String,
    /// `f_i - f*_i` in the row's own SI units, re-evaluated at the finer integrator accuracy.
    pub residual: f64,
    /// What the solver's tolerance on the scaled residual guarantees in the row's units:
    /// `tolerance / scale` (the scale is the inverse of the row's largest `df/dU` entry at the
    /// reference), e.g. 1.75e-9 m for the sprinter's `x` row at 1e-10.
    pub bound: f64,
}

/// The document of `slipc solve` (and of Python's `problem.solve`): the perturbation, the
/// initial apex, which branch the solution is, the solution and the reference apexes.
#[derive(Debug, Serialize)]
pub struct SolveDocument<'a> {
    pub problem: &'a str,
    pub perturbation: Apex<f64>,
    /// The ground height of every step of the horizon (m, from the reference's flat ground
    /// at 0) where the perturbation gives any (`ground[j]`, docs/terrain.md); absent on the
    /// reference's flat ground.
    #[serde(skip_serializing_if = "<[f64]>::is_empty")]
    pub ground: &'a [f64],
    pub initial: Apex<f64>,
    /// Which solution this is: `straight`, the branch continued along the straight path from
    /// the reference (`solve --all` lists the others).
    pub branch: &'static str,
    #[serde(flatten)]
    pub solution: &'a Solution,
    pub reference_apexes: &'a [Apex<f64>],
}

impl<'a> SolveDocument<'a> {
    /// The document of the straight branch's solution `solution` at `perturbation`.
    pub fn straight(
        map: &'a TargetMap,
        perturbation: &Perturbation,
        solution: &'a Solution,
    ) -> SolveDocument<'a> {
        let ground = map.ground();
        SolveDocument {
            problem: &map.problem.name,
            perturbation: Apex::from_array(perturbation.0),
            ground: if ground.iter().all(|h| *h == 0.0) {
                &[]
            } else {
                ground
            },
            initial: perturbation.apply(&map.reference_apexes[0]),
            branch: "straight",
            solution,
            reference_apexes: &map.reference_apexes,
        }
    }
}

/// Why no deadbeat controls were found.
#[derive(Debug, Clone, PartialEq, Error, Serialize)]
pub enum SolveFailure {
    #[error("{0}")]
    Continuation(ContinuationFailure),
    #[error(
        "the problem is not square ({equations} equations, {unknowns} unknowns): condition 1 fails"
    )]
    NotSquare { equations: usize, unknowns: usize },
}

/// The continuation settings of a problem's `solver` block.
pub fn config(map: &TargetMap) -> ContinuationConfig {
    continuation_config(&map.problem.solver)
}

/// The continuation settings of a `solver` block (a built-in or a declared model's problem).
pub(crate) fn continuation_config(s: &crate::check::spec::SolverSettings) -> ContinuationConfig {
    ContinuationConfig {
        newton: NewtonConfig {
            tolerance: s.tolerance,
            max_iterations: s.max_iterations,
            ..NewtonConfig::default()
        },
        first: s.initial_increment,
        min_increment: s.min_increment,
        ..ContinuationConfig::default()
    }
}

/// Solve the target equation (16) at the initial apex `x0` by continuation from the
/// reference point, and re-check the answer independently.
pub fn solve(
    map: &TargetMap,
    x0: &Apex<f64>,
    config: &ContinuationConfig,
) -> Result<Solution, SolveFailure> {
    continue_to(
        map,
        &map.reference_parameters(),
        &map.reference_unknowns,
        map.reference_linearisation(),
        x0,
        config,
    )
}

/// Continue from a known solution `u_start` at parameters `p_start` to `x0`.
pub fn solve_from(
    map: &TargetMap,
    p_start: &DVector<f64>,
    u_start: &DVector<f64>,
    x0: &Apex<f64>,
    config: &ContinuationConfig,
) -> Result<Solution, SolveFailure> {
    continue_to(map, p_start, u_start, None, x0, config)
}

/// [`solve_from`] with the start's linearisation, when known.
fn continue_to(
    map: &TargetMap,
    p_start: &DVector<f64>,
    u_start: &DVector<f64>,
    start: Option<&Linearised>,
    x0: &Apex<f64>,
    config: &ContinuationConfig,
) -> Result<Solution, SolveFailure> {
    if map.equations.len() != map.dim() {
        return Err(SolveFailure::NotSquare {
            equations: map.equations.len(),
            unknowns: map.dim(),
        });
    }
    let path = Segment {
        from: p_start.clone(),
        to: map.parameters(x0),
    };
    let done = Continuation::new(*config)
        .run_from(map, &path, u_start, start)
        .map_err(SolveFailure::Continuation)?;
    Ok(finish(map, x0, done.u, done.residual, done.stats))
}

/// Package a converged solution, re-checking its residual with a finer integrator.
pub fn finish(
    map: &TargetMap,
    x0: &Apex<f64>,
    u: DVector<f64>,
    scaled: f64,
    stats: ContinuationStats,
) -> Solution {
    let cs = map.step_controls(&u);
    let l = map.slip.params.leg();
    let fine = map.slip.accuracy.fine();
    let (rows, apexes) = match (map.values_at(&fine, x0, &u), map.values(x0, &u)) {
        (Ok((f, _)), Ok((_, apexes))) => (Some(f - map.target()), apexes),
        (Err(_), Ok((f, apexes))) => (Some(f - map.target()), apexes),
        _ => (None, vec![*x0]),
    };
    let (residual, residuals) =
        row_residuals(&map.equations, rows.as_ref(), map.problem.solver.tolerance);
    let one_step_distance = apexes
        .get(1)
        .map(|a| a.distance(&map.reference_apexes[1]))
        .unwrap_or(f64::INFINITY);
    let one_step_criteria_distance = apexes
        .get(1)
        .and_then(|a| criteria_distance(map, a, &map.reference_apexes[1]));
    Solution {
        controls: cs
            .iter()
            .map(|c| Controls::from_array(map.chart.to_angles(c, l)))
            .collect(),
        chart_controls: cs,
        apexes,
        residual,
        scaled_residual: scaled,
        residuals,
        one_step_distance,
        one_step_criteria_distance,
        stats,
        unknowns: u,
    }
}

/// `‖h(a) - h(b)‖` over the problem's criteria (SI units, mixed as the criteria are): how far
/// apex `a` is from `b` in what the problem corrects. `None` where a criterion is not finite
/// at either apex; the norm is scaled by its largest term, so large finite differences do not
/// overflow.
pub fn criteria_distance(map: &TargetMap, a: &Apex<f64>, b: &Apex<f64>) -> Option<f64> {
    let d: Vec<f64> = (0..map.problem.criteria.len())
        .map(|i| map.criterion_value(i, a) - map.criterion_value(i, b))
        .collect();
    if !d.iter().all(|v| v.is_finite()) {
        return None;
    }
    let m = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if m == 0.0 {
        return Some(0.0);
    }
    let n = m * d.iter().map(|v| (v / m) * (v / m)).sum::<f64>().sqrt();
    n.is_finite().then_some(n)
}
