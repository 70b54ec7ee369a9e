//! Lowering: a checked problem becomes its target map
//! `F(x_0, U) = S (f(x_0, U) - f*)`, `f = [h(r_N(x_0, u(U))); e(u(U))]` (eqs. 15, 16, 23, 24),
//! evaluable with its exact Jacobians `F_U` and `F_x0`, and `F_h` for the ground heights of its
//! steps (docs/terrain.md): the solver's parameters are `p = (x_0, f*, h_0, …, h_{N-1})`.
//!
//! Owns the bridge from spec to numbers: the model's spring law and accuracy, the solved
//! reference gait, the reference point (`x*_j`, `u*_j`, `f*`), the unknowns in the spec's
//! control chart, and the scaling that makes rank decisions independent of units. The checker
//! already builds the later stages' own types (the chart, the gait's defining values, the
//! spring law), so nothing here converts between copies of them. It must not decide conditions
//! or solve for perturbations (that is `deadbeat` and `solve`): it only evaluates.

pub mod declared;
mod gait_report;
pub mod gait_sweep;
mod reference;

use nalgebra::{DMatrix, DVector};
use num_dual::{Dual64, DualNum, DualSVec64};
use serde::Serialize;
use thiserror::Error;

use crate::check::spec::{Condition1, ManeuverParams, Problem, Spec, Synergy};
use crate::diag::{Diagnostic, Span};
use crate::expr::Spring;
use crate::expr::{ApexVar, Control, Expr, GaitConst, Reference, Slot};
use crate::gait::{Gait, GaitError};
use crate::model::{Accuracy, Actuation, Apex, Chart, DomainError, Slip};
use crate::solve::{Linearised, ParametrisedMap};
pub use gait_report::{GaitReport, gait_report};
pub use gait_sweep::{GaitSweep, SweepArg, SweepError, gait_sweep};
use reference::outside;

/// Why a problem could not be lowered.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LowerError {
    #[error("no problem named `{0}` in the spec{1}")]
    NoProblem(String, String),
    #[error("the spec declares no problem")]
    NoProblems,
    #[error("gait `{gait}`: {error}")]
    Gait {
        gait: String,
        error: GaitError,
        /// The gait's declaration.
        span: Span,
    },
    /// The spec is wrong at its reference point (an impossible gait, a criterion or synergy
    /// not finite there, a synergy that does not hold there): a located diagnostic.
    #[error("{}", .0.message)]
    Spec(Box<Diagnostic>),
    #[error("{0}")]
    Internal(String),
    /// A ground height other than 0 for a declared model whose equations never read
    /// `ground`.
    #[error(
        "model `{0}` never reads `ground`, so its steps cannot feel a ground height: write `ground` where the model meets the ground, e.g. `guard = z - ground - leg * cos(theta)` (docs/models.md, \"The ground\")"
    )]
    GroundNotRead(String),
    #[error("{0}")]
    Accuracy(#[from] crate::model::stance::AccuracyError),
}

/// One unknown: a free control of one step, in the spec's chart, and its scale.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Unknown {
    pub step: usize,
    /// Index of the control in the chart's four (`theta, phi, kc, kd` or `fx, fy, kc, kd`).
    pub index: usize,
    pub name: String,
    /// The unknown is `value / scale` internally.
    pub scale: f64,
    pub unit: &'static str,
}

/// One row of `f`: a correction criterion or a synergy, with its target and scale.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Equation {
    /// `criterion` or `synergy`.
    pub kind: &'static str,
    /// As written in the spec.
    pub text: String,
    /// `f*_i`.
    pub target: f64,
    /// The same without the maneuver's shift: `h(x*_{j+N})` of the gait itself.
    pub gait_target: f64,
    /// Rows are multiplied by this: the inverse of the largest entry of the row of
    /// `df/dU` (scaled unknowns) at the reference.
    pub scale: f64,
}

/// `f`, `df/dU` (scaled unknowns), `df/dx_0`, `df/dh` (the ground height of every step),
/// unscaled rows, with the apexes `x_0..x_N`.
#[derive(Debug, Clone, PartialEq)]
pub struct Jacobians {
    pub f: DVector<f64>,
    pub f_u: DMatrix<f64>,
    pub f_x: DMatrix<f64>,
    pub f_g: DMatrix<f64>,
    pub apexes: Vec<Apex<f64>>,
}

/// A lowered deadbeat problem at a given start apex `j` of its gait (eq. 24: the targets
/// depend on `j` for maneuvers).
#[derive(Debug, Clone)]
pub struct TargetMap {
    pub problem: Problem,
    pub slip: Slip<Spring>,
    pub gait: Gait,
    pub maneuver: Option<ManeuverParams>,
    pub chart: Chart,
    pub horizon: usize,
    /// The apex index `j` of the gait this map starts at.
    pub start: usize,
    pub unknowns: Vec<Unknown>,
    pub equations: Vec<Equation>,
    /// `x*_j, …, x*_{j+N}` (with maneuver targets applied to the final apex only through
    /// `f*`: the states are the gait's).
    pub reference_apexes: Vec<Apex<f64>>,
    /// `u*_j, …` in the chart, each followed by the actuation's extra controls at their
    /// neutral values (every later stiffness `kd*`, no rest-length change).
    pub reference_controls: Vec<Vec<f64>>,
    /// The reference point's scaled unknowns.
    pub reference_unknowns: DVector<f64>,
    /// The apex whose criteria are the targets `h(x*_{j+N})` (maneuvers shift it).
    pub target_apex: Apex<f64>,
    /// Gait constants available to criteria (circle centre and radius).
    centre: [f64; 3],
    /// Reference values `theta*, phi*, fx*, fy*, kc*, kd*, k*` for synergies.
    references: [f64; 7],
    /// Values of the problem's `fit` parameters ([`Slot::Param`]); their declared starts
    /// unless [`TargetMap::with_params`] set others.
    params: Vec<f64>,
    /// The linearisation at the reference point, from the Jacobians the row scales came from,
    /// and the accuracy it was integrated at.
    reference_linearisation: (Linearised, Accuracy),
    /// The ground height of each of the horizon's steps (m, from the reference's flat ground
    /// at 0) that [`TargetMap::parameters`], [`TargetMap::values`] and
    /// [`TargetMap::jacobians`] evaluate on: flat after lowering, set by
    /// [`TargetMap::on_ground`]. The reference point is always on flat ground.
    ground: Vec<f64>,
}

/// The model of a checked spec as the solver's `Slip`.
pub fn slip_of(spec: &Spec, model: &str, accuracy: Accuracy) -> Result<Slip<Spring>, LowerError> {
    let m = spec.model(model).ok_or_else(|| {
        LowerError::Internal(format!("model `{model}` was checked but is missing"))
    })?;
    Ok(Slip::new(m.params, m.spring.clone()).with_accuracy(accuracy))
}

/// Solve a checked gait on its model.
pub fn solve_gait(spec: &Spec, name: &str) -> Result<(Slip<Spring>, Gait), LowerError> {
    let g = spec
        .gait(name)
        .ok_or_else(|| LowerError::Internal(format!("gait `{name}` was checked but is missing")))?;
    let slip = slip_of(spec, &g.model, Accuracy::default())?;
    let gait = Gait::solve(&slip, &g.params).map_err(|error| LowerError::Gait {
        gait: name.to_string(),
        error,
        span: g.span.clone(),
    })?;
    Ok((slip, gait))
}

/// Pick a problem: the named one, or the only/first one.
pub fn pick_problem<'a>(spec: &'a Spec, name: Option<&str>) -> Result<&'a Problem, LowerError> {
    match name {
        Some(n) => spec.problem(n).ok_or_else(|| {
            let names = spec.problem_names();
            LowerError::NoProblem(
                n.to_string(),
                if names.is_empty() {
                    String::new()
                } else {
                    format!(" (it has: {})", names.join(", "))
                },
            )
        }),
        None => spec.problems.first().ok_or(LowerError::NoProblems),
    }
}

const UNIT_ANGLE: &str = "rad";
const UNIT_LENGTH: &str = "m";
const UNIT_K: &str = "k*";

impl TargetMap {
    /// Lower `problem` of `spec` at the gait's first apex.
    pub fn lower(spec: &Spec, problem: &Problem) -> Result<TargetMap, LowerError> {
        let (mut slip, gait) = solve_gait(spec, &problem.gait)?;
        // The checker kept the tolerance within the integrator's range.
        slip.accuracy = Accuracy::new(problem.integrator.tolerance)?;
        let maneuver = problem
            .maneuver
            .as_ref()
            .and_then(|m| spec.maneuver(m))
            .map(|m| m.params.clone());
        let params = problem.params.iter().map(|p| p.start).collect();
        TargetMap::build(problem.clone(), slip, gait, maneuver, 0, params)
    }

    /// The same problem with its `fit` parameters set to `values` (SI, in the block's
    /// order): targets, row scales and the checks at the reference redone, so a synergy that
    /// no longer holds at the reference for these values is the located spec error it would
    /// be if written with them.
    pub fn with_params(&self, values: &[f64]) -> Result<TargetMap, LowerError> {
        if values.len() != self.problem.params.len() {
            return Err(LowerError::Internal(format!(
                "{} parameter values for {} parameters",
                values.len(),
                self.problem.params.len()
            )));
        }
        TargetMap::build(
            self.problem.clone(),
            self.slip.clone(),
            self.gait.clone(),
            self.maneuver.clone(),
            self.start,
            values.to_vec(),
        )
    }

    /// The values of the `fit` parameters this map was built with.
    pub fn params(&self) -> &[f64] {
        &self.params
    }

    /// `d(f - f*)/da` (unscaled rows, one column per `fit` parameter) at a final apex `xn`
    /// and chart controls `cs`: the parameters enter only criteria and synergies, so one dual
    /// pass per parameter through their expressions gives it exactly. The targets move with
    /// the parameters too (`f* = h(x*_N; a)`), so their derivative is subtracted.
    pub fn param_jacobian(&self, xn: &Apex<f64>, cs: &[Vec<f64>]) -> DMatrix<f64> {
        let nc = self.problem.criteria.len();
        let ns = self.problem.synergies.len();
        let np = self.params.len();
        let mut out = DMatrix::zeros(nc + ns, np);
        let target = self.target_apex;
        let refs = self.reference_controls.clone();
        for j in 0..np {
            let slot = |s: Slot, apex: &Apex<f64>, c: &[Vec<f64>]| -> Dual64 {
                match s {
                    Slot::Param { index, .. } if index == j => Dual64::new(self.params[index], 1.0),
                    Slot::Apex(v) => Dual64::from(apex.to_array()[apex_index(v)]),
                    Slot::Control { var, step } => match self.control_index(var) {
                        Some(i) => Dual64::from(c[step][i]),
                        None => Dual64::from(f64::NAN),
                    },
                    other => Dual64::from(self.constant(other)),
                }
            };
            for (i, c) in self.problem.criteria.iter().enumerate() {
                let here = c.expr.eval(&|s| slot(s, xn, cs));
                let there = c.expr.eval(&|s| slot(s, &target, cs));
                out[(i, j)] = here.eps - there.eps;
            }
            for (i, y) in self.problem.synergies.iter().enumerate() {
                let here = y.residual.eval(&|s| slot(s, xn, cs));
                let there = y.residual.eval(&|s| slot(s, xn, &refs));
                out[(nc + i, j)] = here.eps - there.eps;
            }
        }
        out
    }

    /// The same problem with other synergies (a candidate of a synergy family, issue 13):
    /// lowered exactly as if they were written in the spec, on the gait already solved.
    pub fn with_synergies(&self, synergies: Vec<Synergy>) -> Result<TargetMap, LowerError> {
        let mut problem = self.problem.clone();
        let p = &problem;
        problem.condition_1 =
            Condition1::count(p.free.len(), p.horizon, p.criteria.len(), synergies.len());
        problem.synergies = synergies;
        problem.family = None;
        TargetMap::build(
            problem,
            self.slip.clone(),
            self.gait.clone(),
            self.maneuver.clone(),
            self.start,
            self.params.clone(),
        )
    }

    /// A synergy residual at the chart controls `c(step, index)` of every step, in any
    /// scalar (the reference values are the problem's, as lowering evaluates them).
    pub fn synergy_residual<D: DualNum<Primitive = f64> + Copy>(
        &self,
        e: &Expr,
        c: &dyn Fn(usize, usize) -> D,
    ) -> D {
        self.synergy(e, c)
    }

    /// The same problem started at apex `start` of the gait (eq. 24).
    pub fn at_step(&self, start: usize) -> Result<TargetMap, LowerError> {
        TargetMap::build(
            self.problem.clone(),
            self.slip.clone(),
            self.gait.clone(),
            self.maneuver.clone(),
            start,
            self.params.clone(),
        )
    }

    fn build(
        problem: Problem,
        mut slip: Slip<Spring>,
        gait: Gait,
        maneuver: Option<ManeuverParams>,
        start: usize,
        params: Vec<f64>,
    ) -> Result<TargetMap, LowerError> {
        let n = problem.horizon;
        let chart = problem.chart;
        slip.actuation = problem.actuation.clone();
        let l = slip.params.leg();
        let (xs, us) = gait
            .reference(&slip, start + n)
            .map_err(|error| outside(&problem, &error))?;
        let reference_apexes = xs[start..=start + n].to_vec();
        let reference_controls: Vec<Vec<f64>> = us[start..start + n]
            .iter()
            .map(|u| {
                let mut c = chart.from_angles(u, l).to_vec();
                c.extend(slip.actuation.neutral(u.kd));
                c
            })
            .collect();
        let u0 = us.get(start).copied().unwrap_or(gait.controls[0]);
        let k_ref = 0.5 * (u0.kc + u0.kd);
        let foot0 = Chart::Foot.from_angles(&u0, l);
        let references = [u0.theta, u0.phi, foot0[0], foot0[1], u0.kc, u0.kd, k_ref];
        let centre = match gait.centre {
            Some(c) => {
                let a = &reference_apexes[0];
                [c[0], c[1], (a.x - c[0]).hypot(a.y - c[1])]
            }
            None => [f64::NAN; 3],
        };

        let mut unknowns = Vec::new();
        for step in 0..n {
            for var in &problem.free {
                let Some(index) = control_index(chart, &slip.actuation, *var) else {
                    return Err(LowerError::Internal(format!(
                        "control `{}` is not in the {:?} chart",
                        var.name(),
                        chart
                    )));
                };
                let (scale, unit) = match var {
                    Control::Theta | Control::Phi => (1.0, UNIT_ANGLE),
                    Control::Fx | Control::Fy | Control::RestLength => (l, UNIT_LENGTH),
                    _ => (k_ref, UNIT_K),
                };
                unknowns.push(Unknown {
                    step,
                    index,
                    name: format!("{}[{step}]", var.name()),
                    scale,
                    unit,
                });
            }
        }
        let reference_unknowns = DVector::from_iterator(
            unknowns.len(),
            unknowns
                .iter()
                .map(|u| reference_controls[u.step][u.index] / u.scale),
        );

        // Maneuver targets (eqs. 24–25): the final apex the criteria aim at.
        let mut target_apex = reference_apexes[n];
        if let Some(ManeuverParams::LaneChange { shift, from_step }) = &maneuver
            && start + n >= *from_step
        {
            // Shift perpendicular to the direction of travel at the final apex.
            let speed = target_apex.xd.hypot(target_apex.yd);
            let (nx, ny) = if speed > 0.0 {
                (-target_apex.yd / speed, target_apex.xd / speed)
            } else {
                (0.0, 1.0)
            };
            target_apex.x += shift * nx;
            target_apex.y += shift * ny;
        }

        let mut map = TargetMap {
            problem,
            slip,
            gait,
            maneuver,
            chart,
            horizon: n,
            start,
            unknowns,
            equations: Vec::new(),
            reference_apexes,
            reference_controls,
            reference_unknowns,
            target_apex,
            centre,
            references,
            params,
            // Set below, with the row scales, from the same Jacobians.
            reference_linearisation: (
                Linearised {
                    f: DVector::zeros(0),
                    f_u: DMatrix::zeros(0, 0),
                    f_p: DMatrix::zeros(0, 0),
                },
                Accuracy::default(),
            ),
            ground: vec![0.0; n],
        };
        let controls = map.reference_controls.clone();
        let mut equations: Vec<Equation> = map
            .problem
            .criteria
            .iter()
            .map(|c| Equation {
                kind: "criterion",
                text: c.name.clone(),
                target: map.criterion(&c.expr, &target_apex),
                gait_target: map.criterion(&c.expr, &map.reference_apexes[n]),
                scale: 1.0,
            })
            .collect();
        for c in &map.problem.criteria {
            map.criterion_finite(c, &map.reference_apexes[n])?;
            map.criterion_finite(c, &target_apex)?;
        }
        for s in &map.problem.synergies {
            map.synergy_holds(s, &controls)?;
        }
        equations.extend(map.problem.synergies.iter().map(|s| Equation {
            kind: "synergy",
            text: s.text.clone(),
            // Zero to rounding (checked above): the synergy holds at the reference as written.
            target: map.synergy::<f64>(&s.residual, &|step, i| controls[step][i]),
            gait_target: map.synergy::<f64>(&s.residual, &|step, i| controls[step][i]),
            scale: 1.0,
        }));
        map.equations = equations;
        // Row scales from the Jacobian at the reference.
        let at_reference = map
            .jacobians_on(
                &map.reference_apexes[0].clone(),
                &map.reference_unknowns.clone(),
                &[],
            )
            .map_err(|error| outside(&map.problem, &error))?;
        map.jacobian_finite(&at_reference.f_u, &at_reference.f_x)?;
        set_row_scales(&mut map.equations, &at_reference.f_u);
        // The reference's linearisation in these scales: a solve from the reference starts
        // from it (and condition 3 reads it) instead of evaluating the same point again.
        let p0 = map.reference_parameters();
        map.reference_linearisation = (map.scaled(&p0, at_reference).0, map.slip.accuracy);
        Ok(map)
    }

    /// The linearisation at the reference point (`reference_parameters`,
    /// `reference_unknowns`): `linearise` there, bit for bit. `None` where the integrator's
    /// accuracy was changed after the map was built (a map whose other fields change is
    /// built again: `with_params`, `at_step`, `with_synergies`).
    pub fn reference_linearisation(&self) -> Option<&Linearised> {
        let (lin, accuracy) = &self.reference_linearisation;
        (*accuracy == self.slip.accuracy).then_some(lin)
    }

    /// Number of unknowns.
    pub fn dim(&self) -> usize {
        self.unknowns.len()
    }

    /// The chart controls of every step for scaled unknowns `u`.
    pub fn step_controls(&self, u: &DVector<f64>) -> Vec<Vec<f64>> {
        let mut cs = self.reference_controls.clone();
        for (k, unk) in self.unknowns.iter().enumerate() {
            cs[unk.step][unk.index] = u[k] * unk.scale;
        }
        cs
    }

    /// A criterion's value at a final apex, in any scalar, on the map's ground.
    fn criterion<D: DualNum<Primitive = f64> + Copy>(&self, e: &Expr, x: &Apex<D>) -> D {
        self.criterion_on(e, x, D::from(self.last_ground()))
    }

    /// A criterion's value at a final apex left from a ground at height `ground` (the last
    /// step's, [`Slot::Ground`]), in any scalar.
    fn criterion_on<D: DualNum<Primitive = f64> + Copy>(
        &self,
        e: &Expr,
        x: &Apex<D>,
        ground: D,
    ) -> D {
        let xs = x.to_array();
        e.eval(&|s| match s {
            Slot::Apex(v) => xs[apex_index(v)],
            Slot::Ground => ground,
            other => D::from(self.constant(other)),
        })
    }

    /// The ground height of the horizon's last step on the map's ground.
    fn last_ground(&self) -> f64 {
        self.ground.last().copied().unwrap_or(0.0)
    }

    /// Criterion `i` at a final apex, in any scalar.
    pub fn criterion_value<D: DualNum<Primitive = f64> + Copy>(&self, i: usize, x: &Apex<D>) -> D {
        self.criterion(&self.problem.criteria[i].expr, x)
    }

    /// A synergy residual for controls `c(step, index)`.
    fn synergy<D: DualNum<Primitive = f64> + Copy>(
        &self,
        e: &Expr,
        c: &dyn Fn(usize, usize) -> D,
    ) -> D {
        e.eval(&|s| match s {
            Slot::Control { var, step } => match self.control_index(var) {
                Some(i) => c(step, i),
                None => D::from(f64::NAN),
            },
            other => D::from(self.constant(other)),
        })
    }

    /// Reference values (`k*`, `theta*`, ...) and gait constants (`centre_x`, ...) of the
    /// problem at its start; NaN for any other slot.
    pub fn constant(&self, s: Slot) -> f64 {
        match s {
            Slot::Reference(Reference::K) => self.references[6],
            Slot::Reference(Reference::Control(c)) => match c {
                Control::Theta => self.references[0],
                Control::Phi => self.references[1],
                Control::Fx => self.references[2],
                Control::Fy => self.references[3],
                Control::Kc => self.references[4],
                // A later stiffness of the schedule continues kd's at the reference.
                Control::Kd | Control::Switch(_) => self.references[5],
                Control::RestLength => 0.0,
            },
            Slot::Gait(GaitConst::CentreX) => self.centre[0],
            Slot::Gait(GaitConst::CentreY) => self.centre[1],
            Slot::Gait(GaitConst::Radius) => self.centre[2],
            Slot::LegLength => self.slip.params.leg(),
            Slot::Ground => self.last_ground(),
            Slot::Param { index, .. } => self.params.get(index).copied().unwrap_or(f64::NAN),
            _ => f64::NAN,
        }
    }

    /// `f*`.
    pub fn target(&self) -> DVector<f64> {
        DVector::from_iterator(
            self.equations.len(),
            self.equations.iter().map(|e| e.target),
        )
    }

    /// The ground heights of the horizon's steps this map evaluates on (m).
    pub fn ground(&self) -> &[f64] {
        &self.ground
    }

    /// The same map evaluated on the ground heights `ground` (m, one per step of the horizon
    /// from the first; past the last given, the last: `model::map::ground_at`): its [`TargetMap::parameters`] carry them, so a
    /// continuation from the reference moves the ground from flat to them along with the
    /// apex, and its values, Jacobians and re-checks are taken on them.
    pub fn on_ground(&self, ground: &[f64]) -> Result<TargetMap, LowerError> {
        if ground.len() > self.horizon {
            return Err(LowerError::Internal(format!(
                "{} ground heights for a horizon of {} steps",
                ground.len(),
                self.horizon
            )));
        }
        let mut map = self.clone();
        map.ground = (0..self.horizon)
            .map(|j| crate::model::map::ground_at(ground, j))
            .collect();
        Ok(map)
    }

    /// The unscaled `f(x_0, U)` and the apexes `x_0..x_N`, on the map's ground.
    pub fn values(
        &self,
        x0: &Apex<f64>,
        u: &DVector<f64>,
    ) -> Result<(DVector<f64>, Vec<Apex<f64>>), DomainError> {
        self.values_on(&self.slip.accuracy, x0, u, &self.ground)
    }

    /// [`TargetMap::values`] with the stance integrated at `accuracy` (re-checks of an answer
    /// at a finer accuracy, without a copy of the whole map).
    pub fn values_at(
        &self,
        accuracy: &Accuracy,
        x0: &Apex<f64>,
        u: &DVector<f64>,
    ) -> Result<(DVector<f64>, Vec<Apex<f64>>), DomainError> {
        self.values_on(accuracy, x0, u, &self.ground)
    }

    /// [`TargetMap::values_at`] on the ground heights `ground` (m, per step, `model::map::ground_at`).
    pub fn values_on(
        &self,
        accuracy: &Accuracy,
        x0: &Apex<f64>,
        u: &DVector<f64>,
        ground: &[f64],
    ) -> Result<(DVector<f64>, Vec<Apex<f64>>), DomainError> {
        let cs = self.step_controls(u);
        let apexes = if *accuracy == self.slip.accuracy {
            self.slip.rn_on(self.chart, x0, &cs, ground)?
        } else {
            let mut slip = self.slip.clone();
            slip.accuracy = *accuracy;
            slip.rn_on(self.chart, x0, &cs, ground)?
        };
        let xn = apexes[self.horizon];
        let last = crate::model::map::ground_at(ground, self.horizon.saturating_sub(1));
        let mut f: Vec<f64> = self
            .problem
            .criteria
            .iter()
            .map(|c| self.criterion_on(&c.expr, &xn, last))
            .collect();
        f.extend(
            self.problem
                .synergies
                .iter()
                .map(|s| self.synergy::<f64>(&s.residual, &|step, i| cs[step][i])),
        );
        Ok((DVector::from_vec(f), apexes))
    }

    /// The unscaled Jacobians `df/dU` (scaled unknowns), `df/dx_0` and `df/dh`, with `f`, on
    /// the map's ground.
    pub fn jacobians(&self, x0: &Apex<f64>, u: &DVector<f64>) -> Result<Jacobians, DomainError> {
        self.jacobians_on(x0, u, &self.ground)
    }

    /// [`TargetMap::jacobians`] on the ground heights `ground` (m, per step, `model::map::ground_at`).
    pub fn jacobians_on(
        &self,
        x0: &Apex<f64>,
        u: &DVector<f64>,
        ground: &[f64],
    ) -> Result<Jacobians, DomainError> {
        let cs = self.step_controls(u);
        let rj = self.slip.rn_jacobian_on(self.chart, x0, &cs, ground)?;
        let xn = rj.apexes[self.horizon];
        let nc = self.problem.criteria.len();
        let ns = self.problem.synergies.len();
        let m = self.dim();
        let mut f = DVector::zeros(nc + ns);
        let mut f_u = DMatrix::zeros(nc + ns, m);
        let mut f_x = DMatrix::zeros(nc + ns, 5);
        let mut f_g = DMatrix::zeros(nc + ns, self.horizon);
        // d x_N / d U: the free columns of d x_N / d c, times the unknowns' scales.
        let per_step = self.slip.controls_per_step();
        let mut dxn_du = DMatrix::zeros(5, m);
        for (k, unk) in self.unknowns.iter().enumerate() {
            let col = rj.d_controls.column(per_step * unk.step + unk.index) * unk.scale;
            dxn_du.set_column(k, &col);
        }
        let dxn_dx0 = DMatrix::from_iterator(5, 5, rj.d_apex.iter().copied());
        let dxn_dg = rj
            .d_ground
            .columns(0, self.horizon.min(rj.d_ground.ncols()));
        // Directions: the final apex's five components, then the last step's ground height
        // (`ground` in a criterion reads it directly).
        type D6 = DualSVec64<6>;
        let xa = xn.to_array();
        let xd: Apex<D6> =
            Apex::from_array(std::array::from_fn(|i| D6::from_re(xa[i]).derivative(i)));
        let last = self.horizon.saturating_sub(1);
        let gd = D6::from_re(crate::model::map::ground_at(ground, last)).derivative(5);
        for (i, c) in self.problem.criteria.iter().enumerate() {
            let v = self.criterion_on(&c.expr, &xd, gd);
            f[i] = v.re;
            if let Some(eps) = &v.eps.0 {
                let grad = nalgebra::RowDVector::from_iterator(5, eps.iter().take(5).copied());
                f_u.set_row(i, &(&grad * &dxn_du));
                f_x.set_row(i, &(&grad * &dxn_dx0));
                let g = &grad * dxn_dg;
                f_g.view_mut((i, 0), (1, g.ncols())).copy_from(&g);
                if self.horizon > 0 {
                    f_g[(i, last)] += eps[5];
                }
            }
        }
        // Synergies depend on the controls only: one forward pass per unknown they read.
        for (i, s) in self.problem.synergies.iter().enumerate() {
            f[nc + i] = self.synergy::<f64>(&s.residual, &|step, idx| cs[step][idx]);
            for slot in s.residual.slots() {
                let Slot::Control { var, step } = slot else {
                    continue;
                };
                let Some(idx) = self.control_index(var) else {
                    continue;
                };
                let Some(k) = self
                    .unknowns
                    .iter()
                    .position(|q| q.step == step && q.index == idx)
                else {
                    continue;
                };
                let d = self.synergy::<Dual64>(&s.residual, &|st, ix| {
                    if st == step && ix == idx {
                        Dual64::new(cs[st][ix], self.unknowns[k].scale)
                    } else {
                        Dual64::from(cs[st][ix])
                    }
                });
                f_u[(nc + i, k)] = d.eps;
            }
        }
        Ok(Jacobians {
            f,
            f_u,
            f_x,
            f_g,
            apexes: rj.apexes,
        })
    }

    /// Row scales `S`.
    pub fn row_scales(&self) -> DVector<f64> {
        DVector::from_iterator(self.equations.len(), self.equations.iter().map(|e| e.scale))
    }
}

fn apex_index(v: ApexVar) -> usize {
    v.index()
}

/// Position of a spec control in a step's controls: the chart's four, then the actuation's.
fn control_index(chart: Chart, act: &Actuation, var: Control) -> Option<usize> {
    match (chart, var) {
        (Chart::Angles, Control::Theta) | (Chart::Foot, Control::Fx) => Some(0),
        (Chart::Angles, Control::Phi) | (Chart::Foot, Control::Fy) => Some(1),
        (_, Control::Kc) => Some(2),
        (_, Control::Kd) => Some(3),
        (_, Control::Switch(n)) => {
            let n = usize::from(n);
            (n < act.switches().len()).then_some(4 + n)
        }
        (_, Control::RestLength) => act.rest_length_index().map(|i| 4 + i),
        _ => None,
    }
}

impl TargetMap {
    /// Position of a spec control in this problem's step controls.
    pub fn control_index(&self, var: Control) -> Option<usize> {
        control_index(self.chart, &self.slip.actuation, var)
    }

    /// The names of a step's controls, in order: the chart's four, then the actuation's.
    pub fn control_names(&self) -> Vec<&'static str> {
        let mut out = self.chart.names().to_vec();
        out.extend(self.slip.actuation.names());
        out
    }
}

/// `F(p, U) = S (f(x_0, U) - f*)` for the generic solver. The parameters are the initial apex
/// and the targets, `p = (x_0, f*)`, so that continuation can also move the targets (from the
/// gait's to a maneuver's) along with the apex.
impl ParametrisedMap for TargetMap {
    type Error = DomainError;

    fn unknowns(&self) -> usize {
        self.dim()
    }

    fn residual(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<DVector<f64>, DomainError> {
        self.residual_with_apexes(p, u).map(|(f, _)| f)
    }

    fn linearise(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<Linearised, DomainError> {
        self.linearise_with_apexes(p, u).map(|(l, _)| l)
    }
}

impl TargetMap {
    /// [`ParametrisedMap::residual`] with the apexes `x_0..x_N` the evaluation integrated, as
    /// [`TargetMap::linearise_with_apexes`].
    pub fn residual_with_apexes(
        &self,
        p: &DVector<f64>,
        u: &DVector<f64>,
    ) -> Result<(DVector<f64>, Vec<Apex<f64>>), DomainError> {
        let x0 = Apex::from_array([p[0], p[1], p[2], p[3], p[4]]);
        let (f, apexes) = self.values_on(&self.slip.accuracy, &x0, u, self.ground_of(p))?;
        let target = p.rows(5, self.equations.len());
        Ok(((f - target).component_mul(&self.row_scales()), apexes))
    }

    /// [`ParametrisedMap::linearise`] with the apexes `x_0..x_N` the evaluation integrated
    /// (the domain explorer keeps the first for its record instead of integrating again).
    pub fn linearise_with_apexes(
        &self,
        p: &DVector<f64>,
        u: &DVector<f64>,
    ) -> Result<(Linearised, Vec<Apex<f64>>), DomainError> {
        let x0 = Apex::from_array([p[0], p[1], p[2], p[3], p[4]]);
        Ok(self.scaled(p, self.jacobians_on(&x0, u, self.ground_of(p))?))
    }

    /// The ground heights of parameters `p = (x_0, f*, h)`.
    fn ground_of<'a>(&self, p: &'a DVector<f64>) -> &'a [f64] {
        let from = (5 + self.equations.len()).min(p.len());
        &p.as_slice()[from..]
    }

    /// The linearisation at `p` in the rows' scales from the unscaled Jacobians there.
    fn scaled(&self, p: &DVector<f64>, jacobians: Jacobians) -> (Linearised, Vec<Apex<f64>>) {
        let Jacobians {
            f,
            f_u,
            f_x,
            f_g,
            apexes,
        } = jacobians;
        (
            scaled_linearisation(&self.row_scales(), f, f_u, &f_x, &f_g, p),
            apexes,
        )
    }
}

/// `F = S (f - f*)`, `F_U = S f_U` and `F_p = S [f_x0, -I, f_h]` for `p = (x_0, f*, h)`:
/// the linearisation in the rows' scales `s` from the unscaled Jacobians (the built-in SLIP's
/// and a declared model's maps alike; a declared model has no ground heights, `f_h` has no
/// columns).
pub(crate) fn scaled_linearisation(
    s: &DVector<f64>,
    f: DVector<f64>,
    f_u: DMatrix<f64>,
    f_x: &DMatrix<f64>,
    f_g: &DMatrix<f64>,
    p: &DVector<f64>,
) -> Linearised {
    let n = s.len();
    let d = f_x.ncols();
    let h = f_g.ncols();
    let mut f_p = DMatrix::zeros(n, d + n + h);
    for i in 0..n {
        for c in 0..d {
            f_p[(i, c)] = s[i] * f_x[(i, c)];
        }
        f_p[(i, d + i)] = -s[i];
        for c in 0..h {
            f_p[(i, d + n + c)] = s[i] * f_g[(i, c)];
        }
    }
    let mut f_u = f_u;
    for (i, mut row) in f_u.row_iter_mut().enumerate() {
        row *= s[i];
    }
    let target = p.rows(d, n);
    Linearised {
        f: (f - target).component_mul(s),
        f_u,
        f_p,
    }
}

/// Each row's scale: the inverse of the largest entry of its row of `df/dU` at the reference.
pub(crate) fn set_row_scales(equations: &mut [Equation], f_u: &DMatrix<f64>) {
    for (i, e) in equations.iter_mut().enumerate() {
        let m = f_u.row(i).amax();
        // A row whose largest entry is subnormal would get an infinite scale: it is zero
        // for every purpose (condition 3 names it), so it keeps the unit scale.
        e.scale = if m > 0.0 && (1.0 / m).is_finite() {
            1.0 / m
        } else {
            1.0
        };
    }
}

impl TargetMap {
    /// The solver parameters `p = (x_0, f*, h)` for an initial apex, this map's targets and
    /// its ground heights.
    pub fn parameters(&self, x0: &Apex<f64>) -> DVector<f64> {
        self.parameters_on(x0, &self.ground)
    }

    /// The solver parameters for an initial apex and the ground heights `ground` (per step,
    /// `model::map::ground_at`).
    pub fn parameters_on(&self, x0: &Apex<f64>, ground: &[f64]) -> DVector<f64> {
        let mut p: Vec<f64> = x0.to_array().to_vec();
        p.extend(self.equations.iter().map(|e| e.target));
        p.extend((0..self.horizon).map(|j| crate::model::map::ground_at(ground, j)));
        DVector::from_vec(p)
    }

    /// The parameters of the reference point: the gait's own apex and targets (for a
    /// maneuver these differ from [`TargetMap::parameters`], which aims at the shifted ones)
    /// on the reference's flat ground.
    pub fn reference_parameters(&self) -> DVector<f64> {
        let mut p: Vec<f64> = self.reference_apexes[0].to_array().to_vec();
        p.extend(self.equations.iter().map(|e| e.gait_target));
        p.extend(std::iter::repeat_n(0.0, self.horizon));
        DVector::from_vec(p)
    }
}
