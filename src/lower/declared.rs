//! Lowering a problem on a declared hybrid model (docs/models.md): its target map
//! `F(x_0, U) = S (f(x_0, U) - f*)`, `f = [h(r_N(x_0, u(U))); e(u(U))]` (eqs. 15, 16), with
//! `x` the model's section coordinates and `u` its declared controls, evaluable with its exact
//! Jacobians `F_U`, `F_x0` and `F_h`, `h` the ground heights of the horizon's steps (the
//! value of `ground` in the model's equations, docs/terrain.md; flat at the reference).
//!
//! Owns the bridge from a checked problem to numbers for declared models: the solved periodic
//! gait, the reference point (`x*_j` produced by the section map itself, `u*`, `f*`), the
//! unknowns (free controls step by step, each over its scale), and the row scales that make
//! rank decisions independent of units. The built-in SLIP's [`super::TargetMap`] is the same
//! construction in the apex chart; this one knows only `hybrid::Model`. It must not decide
//! conditions or solve for perturbations (`deadbeat::declared`).

use nalgebra::{DMatrix, DVector};
use num_dual::{Dual64, DualNum};
use serde::Serialize;

use super::reference::located;
use super::{Equation, LowerError, scaled_linearisation, set_row_scales};
use crate::check::spec::{DeclaredProblem, Spec};
use crate::diag::Code;
use crate::expr::{Expr, Slot};
use crate::gait::declared::{self, SolvedGait};
use crate::hybrid::Model;
use crate::model::{Accuracy, DomainError, Leave};
use crate::solve::{Linearised, ParametrisedMap};

/// One unknown: a free control of one step, and its scale.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeclaredUnknown {
    pub step: usize,
    /// Position among the model's controls.
    pub index: usize,
    /// `name[step]`.
    pub name: String,
    /// The unknown is `value / scale` internally: 1 for a dimensionless control (an angle),
    /// else the magnitude of its reference value (1 where that is zero).
    pub scale: f64,
    pub unit: String,
}

/// `f`, `df/dU` (scaled unknowns), `df/dx_0`, `df/dh` (the ground height of every step of
/// the horizon), unscaled rows, with the sections `x_0..x_N`.
#[derive(Debug, Clone, PartialEq)]
pub struct DeclaredJacobians {
    pub f: DVector<f64>,
    pub f_u: DMatrix<f64>,
    pub f_x: DMatrix<f64>,
    pub f_g: DMatrix<f64>,
    pub sections: Vec<Vec<f64>>,
}

/// A lowered problem on a declared model.
#[derive(Debug, Clone)]
pub struct DeclaredMap {
    pub problem: DeclaredProblem,
    /// The gait, solved: its model integrates every step.
    pub gait: SolvedGait,
    pub accuracy: Accuracy,
    pub horizon: usize,
    pub unknowns: Vec<DeclaredUnknown>,
    pub equations: Vec<Equation>,
    /// `x*_0, …, x*_N`, each step of the section map from the last.
    pub reference_sections: Vec<Vec<f64>>,
    /// `u*` at every step.
    pub reference_controls: Vec<Vec<f64>>,
    pub reference_unknowns: DVector<f64>,
    /// The values of the `fit` parameters the map was built with (their starts when lowered).
    params: Vec<f64>,
    /// The ground height of each of the horizon's steps (m, from the reference's flat ground
    /// at 0): the value of `ground` in step `j`'s equations. Flat when lowered; set by
    /// [`DeclaredMap::on_ground`]. The reference point is always on flat ground.
    ground: Vec<f64>,
    /// Whether a path on this map may move the ground (a map on heights other than 0, or a
    /// slice with a ground axis): only then is `F_h` computed where every height is 0. It is
    /// one more dual direction per step, the declared SLIP's 9 directions a pass of 12: a
    /// flat `solve` of E1 took 25 % more instructions with it, 3.5 % more than the model's
    /// text without `ground` once it is left out (callgrind, 28.7M against 29.7M).
    ground_moves: bool,
    /// The linearisation at the reference point, from the Jacobians the row scales came from.
    reference_linearisation: Linearised,
}

/// The model a declared problem names.
fn model_of<'a>(spec: &'a Spec, name: &str) -> Result<&'a Model, LowerError> {
    spec.hybrid(name)
        .ok_or_else(|| LowerError::Internal(format!("no declared model `{name}`")))
}

/// Solve the declared gait `name` of `spec` at `accuracy`.
pub fn solve_declared_gait(
    spec: &Spec,
    name: &str,
    accuracy: &Accuracy,
) -> Result<SolvedGait, LowerError> {
    let gait = spec
        .declared_gait(name)
        .ok_or_else(|| LowerError::Internal(format!("no declared gait `{name}`")))?;
    let model = model_of(spec, &gait.model)?;
    declared::solve(model, gait, accuracy).map_err(|e| {
        located(
            Code::ReferenceOutside,
            gait.span.clone(),
            format!("gait `{}`: {e}", gait.name),
            "no periodic gait",
            "start the gait nearer a periodic one (its values written over the model's), or vary other values in `free`".into(),
        )
    })
}

impl DeclaredMap {
    /// Lower `problem` of `spec`: solve its gait, build the reference and the scales.
    pub fn lower(spec: &Spec, problem: &DeclaredProblem) -> Result<DeclaredMap, LowerError> {
        let accuracy = Accuracy::new(problem.integrator.tolerance)?;
        let gait = solve_declared_gait(spec, &problem.gait, &accuracy)?;
        let m = &gait.solved;
        let n = problem.horizon;
        let outside = |step: usize, leave: Leave| {
            located(
                Code::ReferenceOutside,
                problem.gait_span.clone(),
                format!(
                    "the reference trajectory of gait `{}` leaves the model's domain: {}",
                    problem.gait,
                    DomainError { step, leave }
                ),
                "impossible gait",
                "the gait cannot be run for the problem's horizon by its model".into(),
            )
        };
        let mut sections = vec![gait.coordinates.clone()];
        for step in 0..n {
            let next = m
                .step(&sections[step], &gait.controls, &accuracy)
                .map_err(|l| outside(step, l))?;
            sections.push(next);
        }
        let states = m.n_cont + m.n_disc;
        let unknowns: Vec<DeclaredUnknown> = (0..n)
            .flat_map(|step| problem.free.iter().map(move |&index| (step, index)))
            .map(|(step, index)| {
                let var = &m.vars[states + index];
                let reference = gait.controls[index].abs();
                let scale = if var.unit.is_empty() || var.unit == "1" || reference == 0.0 {
                    1.0
                } else {
                    reference
                };
                DeclaredUnknown {
                    step,
                    index,
                    name: format!("{}[{step}]", var.name),
                    scale,
                    unit: var.unit.clone(),
                }
            })
            .collect();
        let reference_unknowns = DVector::from_iterator(
            unknowns.len(),
            unknowns.iter().map(|u| gait.controls[u.index] / u.scale),
        );
        let map = DeclaredMap {
            problem: problem.clone(),
            accuracy,
            horizon: n,
            unknowns,
            equations: Vec::new(),
            reference_sections: sections,
            reference_controls: vec![gait.controls.clone(); n],
            reference_unknowns,
            gait,
            params: problem.params.iter().map(|p| p.start).collect(),
            ground: vec![0.0; n],
            ground_moves: false,
            reference_linearisation: Linearised {
                f: DVector::zeros(0),
                f_u: DMatrix::zeros(0, 0),
                f_p: DMatrix::zeros(0, 0),
            },
        };
        map.equip()
    }

    /// The same problem with the synergies `synergies` in place of its own (a candidate of a
    /// `family`, `slipc synergies`): the gait and the reference are this map's, the equations,
    /// row scales and reference linearisation made again, with the same checks as a written
    /// spec's (a synergy off the reference is refused, located at its text).
    pub fn with_synergies(
        &self,
        synergies: Vec<crate::check::spec::Synergy>,
    ) -> Result<DeclaredMap, LowerError> {
        let mut map = self.clone();
        map.problem.condition_1 = crate::check::Condition1::count(
            map.problem.free.len(),
            map.horizon,
            map.problem.criteria.len(),
            synergies.len(),
        );
        map.problem.synergies = synergies;
        map.equip()
    }

    /// The same problem at the `fit` parameter values `values` (as many as the problem
    /// declares): the gait and the reference are this map's; the targets `f* = h(x*_N; a)`,
    /// the row scales and the reference linearisation are made again, with a written spec's
    /// checks (a synergy that does not hold at the reference for these values is refused,
    /// located at its text).
    pub fn with_params(&self, values: &[f64]) -> Result<DeclaredMap, LowerError> {
        if values.len() != self.problem.params.len() {
            return Err(LowerError::Internal(format!(
                "{} parameter values for {} parameters",
                values.len(),
                self.problem.params.len()
            )));
        }
        let mut map = self.clone();
        map.params = values.to_vec();
        map.equip()
    }

    /// The values of the `fit` parameters this map was built with.
    pub fn params(&self) -> &[f64] {
        &self.params
    }

    /// `d(f - f*)/da` (unscaled rows, one column per `fit` parameter) at a final section `xn`
    /// and controls `cs` (per step, the model's controls): the parameters enter only criteria
    /// and synergies, so one dual pass per parameter through their expressions gives it
    /// exactly; the targets move with the parameters (`f* = h(x*_N; a)`), so their
    /// derivative is subtracted. The built-in [`super::TargetMap::param_jacobian`]'s rule.
    pub fn param_jacobian(&self, xn: &[f64], cs: &[Vec<f64>]) -> DMatrix<f64> {
        let nc = self.problem.criteria.len();
        let ns = self.problem.synergies.len();
        let np = self.params.len();
        let coords = &self.model().coords;
        let target = &self.reference_sections[self.horizon];
        let mut out = DMatrix::zeros(nc + ns, np);
        for j in 0..np {
            let slot = |s: Slot, x: &[f64]| -> Dual64 {
                match s {
                    Slot::Param { index, .. } if index == j => Dual64::new(self.params[j], 1.0),
                    Slot::Declared { index, .. } => coords
                        .iter()
                        .position(|&c| c == index)
                        .map_or(Dual64::from(f64::NAN), |k| Dual64::from(x[k])),
                    Slot::DeclaredControl { index, step, .. } => cs
                        .get(step)
                        .and_then(|c| c.get(index))
                        .map_or(Dual64::from(f64::NAN), |&v| Dual64::from(v)),
                    other => Dual64::from(self.constant(other)),
                }
            };
            // The final section's ground is the map's; the target's, the reference's flat one.
            let on = |s: Slot, x: &[f64], ground: f64| match s {
                Slot::Ground => Dual64::from(ground),
                s => slot(s, x),
            };
            for (i, c) in self.problem.criteria.iter().enumerate() {
                let here = c.expr.eval(&|s| on(s, xn, self.last_ground()));
                let there = c.expr.eval(&|s| on(s, target, 0.0));
                out[(i, j)] = here.eps - there.eps;
            }
            for (i, y) in self.problem.synergies.iter().enumerate() {
                out[(nc + i, j)] = y.residual.eval(&|s| slot(s, xn)).eps;
            }
        }
        out
    }

    /// The equations (criteria, then synergies) at the reference, their row scales and the
    /// reference linearisation: the part of lowering that depends on the criteria and
    /// synergies, not on the gait.
    fn equip(mut self) -> Result<DeclaredMap, LowerError> {
        let map = &mut self;
        let n = map.horizon;
        let outside = |step: usize, leave: Leave| {
            located(
                Code::ReferenceOutside,
                map.problem.gait_span.clone(),
                format!(
                    "the reference trajectory of gait `{}` leaves the model's domain: {}",
                    map.problem.gait,
                    DomainError { step, leave }
                ),
                "impossible gait",
                "the gait cannot be run for the problem's horizon by its model".into(),
            )
        };
        let xn = map.reference_sections[n].clone();
        let mut equations = Vec::new();
        for c in &map.problem.criteria {
            let v = map.criterion_on::<f64>(&c.expr, &xn, 0.0);
            if !v.is_finite() {
                return Err(located(
                    Code::NotFiniteAtReference,
                    c.span.clone(),
                    format!("the criterion `{}` is not finite at the reference", c.name),
                    "not finite at the reference",
                    "a criterion needs a finite value at the gait's final section".into(),
                ));
            }
            equations.push(Equation {
                kind: "criterion",
                text: c.name.clone(),
                target: v,
                gait_target: v,
                scale: 1.0,
            });
        }
        let cs = map.reference_controls.clone();
        for s in &map.problem.synergies {
            let v = map.synergy::<f64>(&s.residual, &|step, i| cs[step][i]);
            let size = map
                .synergy::<f64>(&s.lhs, &|step, i| cs[step][i])
                .abs()
                .max(map.synergy::<f64>(&s.rhs, &|step, i| cs[step][i]).abs())
                .max(1.0);
            if !v.is_finite() {
                return Err(located(
                    Code::NotFiniteAtReference,
                    s.span.clone(),
                    format!(
                        "the synergy `{}` is not finite at the reference controls",
                        s.text
                    ),
                    "not finite at the reference",
                    "a synergy needs a finite value at the reference controls".into(),
                ));
            }
            if v.abs() > 1e-9 * size {
                return Err(located(
                    Code::SynergyOffReference,
                    s.span.clone(),
                    format!(
                        "the synergy `{}` does not hold at the gait's controls (its two sides differ by {v:.6e})",
                        s.text
                    ),
                    "off the reference",
                    "a synergy is an equation the reference gait satisfies: write it through the reference values, e.g. `k[1] = k*`".into(),
                ));
            }
            equations.push(Equation {
                kind: "synergy",
                text: s.text.clone(),
                target: 0.0,
                gait_target: 0.0,
                scale: 1.0,
            });
        }
        map.equations = equations;
        let at_reference = map
            .reference_jacobians()
            .map_err(|e| outside(e.step, e.leave))?;
        if !at_reference
            .f_u
            .iter()
            .chain(at_reference.f_x.iter())
            .all(|v| v.is_finite())
        {
            return Err(located(
                Code::NotFiniteAtReference,
                map.problem.span.clone(),
                format!(
                    "the Jacobian of problem `{}` is not finite at the reference",
                    map.problem.name
                ),
                "not finite at the reference",
                "a criterion or the model's step has no finite derivative at the gait".into(),
            ));
        }
        set_row_scales(&mut map.equations, &at_reference.f_u);
        let p0 = map.reference_parameters();
        map.reference_linearisation = map.scaled(&p0, at_reference).0;
        Ok(self)
    }

    /// The same problem one section on along the gait: where this map starts at `x*_j`, the
    /// map at `x*_{j+1}` (every reference section one step on, the criteria's targets
    /// `h(x*_{j+1+N})`, the reference linearisation there). A coordinate the gait keeps
    /// periodic does not move; one it advances (a position along the way, a stance foot's
    /// place) moves on with it, so a closed loop plans each step against the gait's own
    /// section there, as the built-in SLIP's `TargetMap::at_step` does (eq. 24). The row
    /// scales stay this map's: the tolerance means the same at every step.
    pub fn next_step(&self) -> Result<DeclaredMap, LowerError> {
        let mut map = self.clone();
        let last = &self.reference_sections[self.horizon];
        let next = self
            .model()
            .step(last, &self.gait.controls, &self.accuracy)
            .map_err(|leave| {
                LowerError::Internal(format!(
                    "the reference gait `{}` leaves the model's domain one step on: {}",
                    self.problem.gait,
                    DomainError {
                        step: self.horizon,
                        leave
                    }
                ))
            })?;
        map.reference_sections.remove(0);
        map.reference_sections.push(next);
        map.ground = vec![0.0; map.horizon];
        map.ground_moves = false;
        let xn = map.reference_sections[map.horizon].clone();
        let targets: Vec<f64> = map
            .problem
            .criteria
            .iter()
            .map(|c| map.criterion_on::<f64>(&c.expr, &xn, 0.0))
            .collect();
        for (e, v) in map.equations.iter_mut().zip(targets) {
            e.target = v;
            e.gait_target = v;
        }
        let at_reference = map.reference_jacobians().map_err(|e| {
            LowerError::Internal(format!(
                "the reference of problem `{}` one step on leaves the model's domain: {e}",
                map.problem.name
            ))
        })?;
        let p0 = map.reference_parameters();
        map.reference_linearisation = map.scaled(&p0, at_reference).0;
        Ok(map)
    }

    /// Number of unknowns.
    pub fn dim(&self) -> usize {
        self.unknowns.len()
    }

    /// The model every step integrates (the gait's).
    pub fn model(&self) -> &Model {
        &self.gait.solved
    }

    /// Names of the section coordinates.
    pub fn coordinate_names(&self) -> Vec<&str> {
        self.model().coord_names()
    }

    /// The linearisation at the reference point (`reference_parameters`,
    /// `reference_unknowns`): `linearise` there, bit for bit.
    pub fn reference_linearisation(&self) -> &Linearised {
        &self.reference_linearisation
    }

    /// The controls of every step for scaled unknowns `u`.
    pub fn step_controls(&self, u: &DVector<f64>) -> Vec<Vec<f64>> {
        let mut cs = self.reference_controls.clone();
        for (k, unk) in self.unknowns.iter().enumerate() {
            cs[unk.step][unk.index] = u[k] * unk.scale;
        }
        cs
    }

    /// A value that is neither a coordinate nor a control: the reference controls.
    fn constant(&self, s: Slot) -> f64 {
        match s {
            Slot::DeclaredReference { index, .. } => {
                self.gait.controls.get(index).copied().unwrap_or(f64::NAN)
            }
            Slot::Param { index, .. } => self.params.get(index).copied().unwrap_or(f64::NAN),
            _ => f64::NAN,
        }
    }

    /// A criterion's value at a final section, in any scalar, on the map's ground.
    fn criterion<D: DualNum<Primitive = f64> + Copy>(&self, e: &Expr, x: &[D]) -> D {
        self.criterion_on(e, x, D::from(self.last_ground()))
    }

    /// A criterion's value at a final section left from a ground at height `ground` (the
    /// value of `ground` in a criterion), in any scalar.
    fn criterion_on<D: DualNum<Primitive = f64> + Copy>(&self, e: &Expr, x: &[D], ground: D) -> D {
        let coords = &self.model().coords;
        e.eval(&|s| match s {
            Slot::Declared { index, .. } => coords
                .iter()
                .position(|&c| c == index)
                .map_or(D::from(f64::NAN), |k| x[k]),
            Slot::Ground => ground,
            other => D::from(self.constant(other)),
        })
    }

    /// The ground height of the horizon's last step on the map's ground.
    fn last_ground(&self) -> f64 {
        self.ground.last().copied().unwrap_or(0.0)
    }

    /// The ground heights of the horizon's steps this map evaluates on (m).
    pub fn ground(&self) -> &[f64] {
        &self.ground
    }

    /// The same map evaluated on the ground heights `ground` (m, one per step of the horizon
    /// from the first; past the last given, the last: `model::map::ground_at`): its
    /// [`DeclaredMap::parameters`] carry them, so a continuation from the reference moves
    /// the ground from flat to them along with the section, and its values, Jacobians and
    /// re-checks are taken on them. A model that never reads `ground` is refused a height
    /// other than 0: its steps could not feel it.
    pub fn on_ground(&self, ground: &[f64]) -> Result<DeclaredMap, LowerError> {
        if ground.len() > self.horizon {
            return Err(LowerError::Internal(format!(
                "{} ground heights for a horizon of {} steps",
                ground.len(),
                self.horizon
            )));
        }
        if !self.model().reads_ground && ground.iter().any(|&h| h != 0.0) {
            return Err(LowerError::GroundNotRead(self.model().name.clone()));
        }
        let mut map = self.clone();
        map.ground = (0..self.horizon)
            .map(|j| crate::model::map::ground_at(ground, j))
            .collect();
        if map.ground.iter().any(|&h| h != 0.0) {
            map = map.with_moving_ground()?;
        }
        Ok(map)
    }

    /// The same map where paths move the ground from wherever they start (a slice with a
    /// ground axis): `F_h` is computed at every point, flat ones included, and the reference
    /// linearisation (a path's first predictor) is taken again with it.
    pub fn with_moving_ground(mut self) -> Result<DeclaredMap, LowerError> {
        if self.ground_moves || !self.model().reads_ground {
            return Ok(self);
        }
        self.ground_moves = true;
        let at_reference = self.reference_jacobians().map_err(|e| {
            LowerError::Internal(format!(
                "the reference of problem `{}` leaves the model's domain: {e}",
                self.problem.name
            ))
        })?;
        let p0 = self.reference_parameters();
        self.reference_linearisation = self.scaled(&p0, at_reference).0;
        Ok(self)
    }

    /// Criterion `i` at a final section, on the map's ground.
    pub fn criterion_value(&self, i: usize, x: &[f64]) -> f64 {
        self.criterion(&self.problem.criteria[i].expr, x)
    }

    /// Criterion `i` at a final section left from a ground at height `ground` (the value of
    /// `ground` in the criterion).
    pub fn criterion_value_on(&self, i: usize, x: &[f64], ground: f64) -> f64 {
        self.criterion_on(&self.problem.criteria[i].expr, x, ground)
    }

    /// The gradient of every criterion at a final section (criteria × coordinates), on the
    /// map's ground.
    pub fn criteria_gradient(&self, x: &[f64]) -> DMatrix<f64> {
        self.criteria_gradients(x, self.last_ground()).0
    }

    /// The gradient of every criterion at a final section left from a ground at `ground`
    /// (criteria × coordinates), and each criterion's derivative with respect to that
    /// ground height.
    fn criteria_gradients(&self, x: &[f64], ground: f64) -> (DMatrix<f64>, DVector<f64>) {
        let n = x.len();
        let nc = self.problem.criteria.len();
        let mut h = DMatrix::zeros(nc, n);
        let mut g = DVector::zeros(nc);
        for (i, c) in self.problem.criteria.iter().enumerate() {
            for k in 0..=n {
                let xd: Vec<Dual64> = x
                    .iter()
                    .enumerate()
                    .map(|(j, &v)| Dual64::new(v, if j == k { 1.0 } else { 0.0 }))
                    .collect();
                let gd = Dual64::new(ground, if k == n { 1.0 } else { 0.0 });
                let d = self.criterion_on(&c.expr, &xd, gd).eps;
                if k < n {
                    h[(i, k)] = d;
                } else {
                    g[i] = d;
                }
            }
        }
        (h, g)
    }

    /// A synergy's expression at the controls `c(step, index)` of every step, in any scalar
    /// (the reference values are the model's, as lowering evaluates them).
    pub fn synergy_residual<D: DualNum<Primitive = f64> + Copy>(
        &self,
        e: &Expr,
        c: &dyn Fn(usize, usize) -> D,
    ) -> D {
        self.synergy(e, c)
    }

    fn synergy<D: DualNum<Primitive = f64> + Copy>(
        &self,
        e: &Expr,
        c: &dyn Fn(usize, usize) -> D,
    ) -> D {
        e.eval(&|s| match s {
            Slot::DeclaredControl { index, step, .. } => c(step, index),
            other => D::from(self.constant(other)),
        })
    }

    /// `f*`.
    pub fn target(&self) -> DVector<f64> {
        DVector::from_iterator(
            self.equations.len(),
            self.equations.iter().map(|e| e.target),
        )
    }

    /// The sections `x_0..x_N` under the controls of every step, at `accuracy`, on the
    /// map's ground.
    pub fn sections_at(
        &self,
        accuracy: &Accuracy,
        x0: &[f64],
        cs: &[Vec<f64>],
    ) -> Result<Vec<Vec<f64>>, DomainError> {
        self.sections_on(accuracy, x0, cs, &self.ground)
    }

    /// [`DeclaredMap::sections_at`] on the ground heights `ground` (m, per step,
    /// `model::map::ground_at`).
    pub fn sections_on(
        &self,
        accuracy: &Accuracy,
        x0: &[f64],
        cs: &[Vec<f64>],
        ground: &[f64],
    ) -> Result<Vec<Vec<f64>>, DomainError> {
        let mut out = vec![x0.to_vec()];
        for (step, c) in cs.iter().enumerate() {
            let h = crate::model::map::ground_at(ground, step);
            let next = self
                .model()
                .step_on(&out[step], c, h, accuracy)
                .map_err(|leave| DomainError { step, leave })?;
            out.push(next);
        }
        Ok(out)
    }

    /// The unscaled `f(x_0, U)` at `accuracy` and the sections `x_0..x_N`, on the map's
    /// ground.
    pub fn values_at(
        &self,
        accuracy: &Accuracy,
        x0: &[f64],
        u: &DVector<f64>,
    ) -> Result<(DVector<f64>, Vec<Vec<f64>>), DomainError> {
        self.values_on(accuracy, x0, u, &self.ground)
    }

    /// [`DeclaredMap::values_at`] on the ground heights `ground` (m, per step,
    /// `model::map::ground_at`).
    pub fn values_on(
        &self,
        accuracy: &Accuracy,
        x0: &[f64],
        u: &DVector<f64>,
        ground: &[f64],
    ) -> Result<(DVector<f64>, Vec<Vec<f64>>), DomainError> {
        let cs = self.step_controls(u);
        let sections = self.sections_on(accuracy, x0, &cs, ground)?;
        let xn = &sections[self.horizon];
        let last = crate::model::map::ground_at(ground, self.horizon.saturating_sub(1));
        let mut f: Vec<f64> = self
            .problem
            .criteria
            .iter()
            .map(|c| self.criterion_on(&c.expr, xn, last))
            .collect();
        f.extend(
            self.problem
                .synergies
                .iter()
                .map(|s| self.synergy::<f64>(&s.residual, &|step, i| cs[step][i])),
        );
        Ok((DVector::from_vec(f), sections))
    }

    /// The unscaled Jacobians `df/dU` (scaled unknowns), `df/dx_0` and `df/dh`, with `f`, on
    /// the map's ground: the chain rule over the steps' exact Jacobians.
    pub fn jacobians(
        &self,
        x0: &[f64],
        u: &DVector<f64>,
    ) -> Result<DeclaredJacobians, DomainError> {
        self.jacobians_on(x0, u, &self.ground)
    }

    /// The Jacobians at the reference point: its section and controls, on flat ground.
    fn reference_jacobians(&self) -> Result<DeclaredJacobians, DomainError> {
        self.jacobians_on(&self.reference_sections[0], &self.reference_unknowns, &[])
    }

    /// [`DeclaredMap::jacobians`] on the ground heights `ground` (m, per step,
    /// `model::map::ground_at`).
    pub fn jacobians_on(
        &self,
        x0: &[f64],
        u: &DVector<f64>,
        ground: &[f64],
    ) -> Result<DeclaredJacobians, DomainError> {
        let cs = self.step_controls(u);
        let n = x0.len();
        let m = self.model();
        let mut sections = vec![x0.to_vec()];
        // d x_j / d x_0, d x_j / d c_i and d x_j / d h_i for every earlier step i.
        let mut dx0 = DMatrix::<f64>::identity(n, n);
        let mut dcs: Vec<DMatrix<f64>> = Vec::with_capacity(self.horizon);
        let mut dgs: Vec<DVector<f64>> = Vec::with_capacity(self.horizon);
        // `F_h` where a path may move the ground; on flat ground otherwise its columns are 0
        // and not computed (a pass one direction smaller).
        let with_ground = self.ground_moves || ground.iter().any(|&h| h != 0.0);
        for (step, c) in cs.iter().enumerate() {
            let h = crate::model::map::ground_at(ground, step);
            let j = if with_ground {
                m.jacobian_on(&sections[step], c, h, &self.accuracy)
            } else {
                m.jacobian(&sections[step], c, &self.accuracy)
            };
            let j = j
                // `None` only beyond `MAX_DIRECTIONS` coordinates and controls, which the
                // checker refuses (E0406): told as the dimensions a pass can carry.
                .ok_or_else(|| DomainError {
                    step,
                    leave: Leave::Declared(Box::new(crate::model::DeclaredExit::Dimensions {
                        coords: n,
                        controls: c.len(),
                        want_coords: n.min(crate::hybrid::MAX_DIRECTIONS),
                        want_controls: crate::hybrid::MAX_DIRECTIONS.saturating_sub(n),
                    })),
                })?
                .map_err(|leave| DomainError { step, leave })?;
            dx0 = &j.d_coords * &dx0;
            for d in &mut dcs {
                *d = &j.d_coords * &*d;
            }
            for d in &mut dgs {
                *d = &j.d_coords * &*d;
            }
            dcs.push(j.d_controls);
            dgs.push(j.d_ground);
            sections.push(j.next);
        }
        let xn = &sections[self.horizon];
        let nc = self.problem.criteria.len();
        let ns = self.problem.synergies.len();
        let k = self.dim();
        let mut f = DVector::zeros(nc + ns);
        let mut f_u = DMatrix::zeros(nc + ns, k);
        let mut f_x = DMatrix::zeros(nc + ns, n);
        let mut f_g = DMatrix::zeros(nc + ns, self.horizon);
        let mut dxn_du = DMatrix::zeros(n, k);
        for (col, unk) in self.unknowns.iter().enumerate() {
            dxn_du.set_column(col, &(dcs[unk.step].column(unk.index) * unk.scale));
        }
        let mut dxn_dg = DMatrix::zeros(n, self.horizon);
        for (col, d) in dgs.iter().enumerate() {
            dxn_dg.set_column(col, d);
        }
        let last = crate::model::map::ground_at(ground, self.horizon.saturating_sub(1));
        let (h, h_ground) = self.criteria_gradients(xn, last);
        for (i, c) in self.problem.criteria.iter().enumerate() {
            f[i] = self.criterion_on(&c.expr, xn, last);
        }
        if nc > 0 {
            f_u.rows_mut(0, nc).copy_from(&(&h * &dxn_du));
            f_x.rows_mut(0, nc).copy_from(&(&h * &dx0));
            f_g.rows_mut(0, nc).copy_from(&(&h * &dxn_dg));
            // `ground` in a criterion reads the last step's height directly.
            if self.horizon > 0 {
                for i in 0..nc {
                    f_g[(i, self.horizon - 1)] += h_ground[i];
                }
            }
        }
        for (i, s) in self.problem.synergies.iter().enumerate() {
            f[nc + i] = self.synergy::<f64>(&s.residual, &|step, idx| cs[step][idx]);
            for (col, unk) in self.unknowns.iter().enumerate() {
                let d = self.synergy::<Dual64>(&s.residual, &|st, ix| {
                    if st == unk.step && ix == unk.index {
                        Dual64::new(cs[st][ix], unk.scale)
                    } else {
                        Dual64::from(cs[st][ix])
                    }
                });
                f_u[(nc + i, col)] = d.eps;
            }
        }
        Ok(DeclaredJacobians {
            f,
            f_u,
            f_x,
            f_g,
            sections,
        })
    }

    /// Row scales `S`.
    pub fn row_scales(&self) -> DVector<f64> {
        DVector::from_iterator(self.equations.len(), self.equations.iter().map(|e| e.scale))
    }

    /// The solver parameters `p = (x_0, f*, h)` for an initial section and this map's
    /// targets and ground heights.
    pub fn parameters(&self, x0: &[f64]) -> DVector<f64> {
        self.parameters_on(x0, &self.ground)
    }

    /// The solver parameters for an initial section and the ground heights `ground` (per
    /// step, `model::map::ground_at`).
    pub fn parameters_on(&self, x0: &[f64], ground: &[f64]) -> DVector<f64> {
        let mut p = x0.to_vec();
        p.extend(self.equations.iter().map(|e| e.target));
        p.extend((0..self.horizon).map(|j| crate::model::map::ground_at(ground, j)));
        DVector::from_vec(p)
    }

    /// The parameters of the reference point, on the reference's flat ground.
    pub fn reference_parameters(&self) -> DVector<f64> {
        self.parameters_on(&self.reference_sections[0], &[])
    }

    /// `p` as its section, targets and ground heights.
    fn split<'a>(&self, p: &'a DVector<f64>) -> (&'a [f64], DVector<f64>, &'a [f64]) {
        let n = self.reference_sections[0].len();
        let t = self.equations.len();
        let p = p.as_slice();
        let t_end = (n + t).min(p.len());
        (
            &p[..n.min(p.len())],
            DVector::from_column_slice(&p[n.min(p.len())..t_end]),
            &p[t_end..],
        )
    }

    /// The linearisation at `p` in the rows' scales from the unscaled Jacobians there.
    fn scaled(&self, p: &DVector<f64>, j: DeclaredJacobians) -> (Linearised, Vec<Vec<f64>>) {
        let DeclaredJacobians {
            f,
            f_u,
            f_x,
            f_g,
            sections,
        } = j;
        (
            scaled_linearisation(&self.row_scales(), f, f_u, &f_x, &f_g, p),
            sections,
        )
    }
}

/// `F(p, U) = S (f(x_0, U) - f*)` with `p = (x_0, f*, h)`.
impl ParametrisedMap for DeclaredMap {
    type Error = DomainError;

    fn unknowns(&self) -> usize {
        self.dim()
    }

    fn residual(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<DVector<f64>, DomainError> {
        let (x0, target, ground) = self.split(p);
        let (f, _) = self.values_on(&self.accuracy, x0, u, ground)?;
        Ok((f - target).component_mul(&self.row_scales()))
    }

    fn linearise(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<Linearised, DomainError> {
        let (x0, _, ground) = self.split(p);
        Ok(self.scaled(p, self.jacobians_on(x0, u, ground)?).0)
    }
}
