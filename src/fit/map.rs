//! What a fit needs of a lowered problem, as one trait both kinds of problem implement: the
//! built-in SLIP's [`TargetMap`] and a declared model's [`DeclaredMap`]. The fit itself
//! (`predict`, `report`, `synth`) is written once over [`FitMap`], so a declared model is
//! fitted by the same minimiser, statistics and multi-start as the built-in SLIP.
//!
//! Owns the bridge only: parameters set and read, the Jacobians at `U` and their rows, the
//! continuation from the reference, and the observed quantities of a solved law (controls
//! and the sections after each step, with their derivatives in the parameters by the chain
//! rule). Every number is the map's own: the built-in path is the code it was before the
//! trait, bit for bit (tests/fit.rs, docs/fitting.md).

use nalgebra::{DMatrix, DVector};
use num_dual::{DualNum, DualSVec64};

use super::data::{Columns, Quantity, Section};
use crate::check::spec::FitParam;
use crate::lower::declared::{DeclaredJacobians, DeclaredMap};
use crate::lower::{Jacobians, LowerError, TargetMap};
use crate::model::{Apex, Chart, DomainError};
use crate::solve::{ContinuationConfig, Linearised, ParametrisedMap};

/// A lowered problem the fit can move in its `fit` parameters and solve at observed
/// initial sections.
pub trait FitMap: ParametrisedMap<Error = DomainError> + Clone + Send + Sync + Sized {
    /// An initial section as a row of observations holds it.
    type Row: Section;
    /// An initial section as the map evaluates it.
    type Start: Sync;
    /// The map's Jacobians at `U`, with the sections `x_0..x_N`.
    type Jac;

    /// The map's form of a row's initial section.
    fn start_of(row: &Self::Row) -> Self::Start;
    /// The names and SI units of the observation columns.
    fn columns(&self) -> Columns;
    fn problem_name(&self) -> &str;
    /// The `fit { … }` block's parameters, in order.
    fn fit_params(&self) -> &[FitParam];
    fn horizon(&self) -> usize;
    /// The same problem at parameter values `values` (targets, row scales, checks redone).
    fn at_params(&self, values: &[f64]) -> Result<Self, LowerError>;
    /// The parameter values the map was built with.
    fn param_values(&self) -> &[f64];
    fn scales(&self) -> DVector<f64>;
    fn targets(&self) -> DVector<f64>;
    /// The unscaled Jacobians at `(x0, u)`.
    fn jacobians_at(&self, x0: &Self::Start, u: &DVector<f64>) -> Result<Self::Jac, DomainError>;
    /// `f` of the Jacobians.
    fn f_of(j: &Self::Jac) -> &DVector<f64>;
    /// `df/dU` (scaled unknowns) of the Jacobians.
    fn f_u_of(j: &Self::Jac) -> &DMatrix<f64>;
    /// The continuation settings of the problem's `solver` block.
    fn continuation(&self) -> ContinuationConfig;
    /// The solver parameters `p` of the reference point.
    fn reference_point(&self) -> DVector<f64>;
    /// The solver parameters `p` at an initial section.
    fn point_at(&self, x0: &Self::Start) -> DVector<f64>;
    fn reference_u(&self) -> &DVector<f64>;
    /// `linearise` at the reference point, where the map keeps it.
    fn reference_lin(&self) -> Option<&Linearised>;
    /// The reference's initial section, in the map's form and as values.
    fn reference_start(&self) -> Self::Start;
    fn reference_section(&self) -> Vec<f64>;
    /// Why a row's initial section lies outside the gait's domain of sections, with the
    /// coordinate whose column the error is located at; `None` if it does not.
    fn outside_domain(&self, x0: &Self::Row) -> Option<(usize, String)>;
    /// `d(f - f*)/da` at the Jacobians' final section and the controls of `u`.
    fn param_jacobian_at(&self, j: &Self::Jac, u: &DVector<f64>) -> DMatrix<f64>;
    /// The observed `quantities` of the law `u` (with its Jacobians `j` and `du_da`, the
    /// scaled unknowns' sensitivities) and their derivatives in the parameters
    /// (quantities × parameters).
    fn observe(
        &self,
        j: &Self::Jac,
        u: &DVector<f64>,
        du_da: &DMatrix<f64>,
        quantities: &[Quantity],
    ) -> Result<(Vec<f64>, DMatrix<f64>), String>;
}

/// The paper's angles of chart controls, with `d angles / d chart` (4×4).
fn angles_of(chart: Chart, c: &[f64], l: f64) -> ([f64; 4], nalgebra::Matrix4<f64>) {
    match chart {
        Chart::Angles => ([c[0], c[1], c[2], c[3]], nalgebra::Matrix4::identity()),
        Chart::Foot => {
            type D2 = DualSVec64<2>;
            let fx = D2::from_re(c[0]).derivative(0);
            let fy = D2::from_re(c[1]).derivative(1);
            let rho = (fx * fx + fy * fy).sqrt();
            let theta = (rho * (1.0 / l)).asin();
            let phi = fy.atan2(fx);
            let mut j = nalgebra::Matrix4::identity();
            for (row, v) in [(0, theta), (1, phi)] {
                j[(row, 0)] = 0.0;
                j[(row, 1)] = 0.0;
                if let Some(e) = &v.eps.0 {
                    j[(row, 0)] = e[0];
                    j[(row, 1)] = e[1];
                }
            }
            let a = chart.to_angles(c, l);
            (a, j)
        }
    }
}

impl FitMap for TargetMap {
    type Row = [f64; 5];
    type Start = Apex<f64>;
    type Jac = Jacobians;

    fn start_of(row: &[f64; 5]) -> Apex<f64> {
        Apex::from_array(*row)
    }

    fn columns(&self) -> Columns {
        Columns::builtin()
    }

    fn problem_name(&self) -> &str {
        &self.problem.name
    }

    fn fit_params(&self) -> &[FitParam] {
        &self.problem.params
    }

    fn horizon(&self) -> usize {
        self.horizon
    }

    fn at_params(&self, values: &[f64]) -> Result<Self, LowerError> {
        TargetMap::with_params(self, values)
    }

    fn param_values(&self) -> &[f64] {
        TargetMap::params(self)
    }

    fn scales(&self) -> DVector<f64> {
        TargetMap::row_scales(self)
    }

    fn targets(&self) -> DVector<f64> {
        TargetMap::target(self)
    }

    fn jacobians_at(&self, x0: &Apex<f64>, u: &DVector<f64>) -> Result<Jacobians, DomainError> {
        TargetMap::jacobians(self, x0, u)
    }

    fn f_of(j: &Jacobians) -> &DVector<f64> {
        &j.f
    }

    fn f_u_of(j: &Jacobians) -> &DMatrix<f64> {
        &j.f_u
    }

    fn continuation(&self) -> ContinuationConfig {
        crate::deadbeat::law::config(self)
    }

    fn reference_point(&self) -> DVector<f64> {
        TargetMap::reference_parameters(self)
    }

    fn point_at(&self, x0: &Apex<f64>) -> DVector<f64> {
        TargetMap::parameters(self, x0)
    }

    fn reference_u(&self) -> &DVector<f64> {
        &self.reference_unknowns
    }

    fn reference_lin(&self) -> Option<&Linearised> {
        TargetMap::reference_linearisation(self)
    }

    fn reference_start(&self) -> Apex<f64> {
        self.reference_apexes[0]
    }

    fn reference_section(&self) -> Vec<f64> {
        self.reference_apexes[0].to_array().to_vec()
    }

    /// A flight apex above the ground, `z > 0` (located at `z`).
    fn outside_domain(&self, x0: &[f64; 5]) -> Option<(usize, String)> {
        let x = Apex::from_array(*x0);
        (!(x.z > 0.0)).then(|| {
            (
                4,
                format!(
                    "the initial apex (x, xd, y, yd, z) = ({}, {}, {}, {}, {}) is outside the gait's domain: an apex must lie above the ground (z > 0)",
                    x0[0], x0[1], x0[2], x0[3], x0[4]
                ),
            )
        })
    }

    fn param_jacobian_at(&self, j: &Jacobians, u: &DVector<f64>) -> DMatrix<f64> {
        let cs = self.step_controls(u);
        self.param_jacobian(&j.apexes[self.horizon], &cs)
    }

    fn observe(
        &self,
        jac: &Jacobians,
        u: &DVector<f64>,
        du_da: &DMatrix<f64>,
        quantities: &[Quantity],
    ) -> Result<(Vec<f64>, DMatrix<f64>), String> {
        let map = self;
        let cs = map.step_controls(u);
        let n = map.horizon;
        let np = map.params().len();
        // d chart controls / d a, step by step (held controls do not move).
        let per_step = map.slip.controls_per_step();
        let mut dc: Vec<DMatrix<f64>> = vec![DMatrix::zeros(per_step, np); n];
        for (k, unk) in map.unknowns.iter().enumerate() {
            let row = du_da.row(k) * unk.scale;
            dc[unk.step].set_row(unk.index, &row);
        }
        let l = map.slip.params.leg();
        let needs_apex = quantities
            .iter()
            .any(|q| matches!(q, Quantity::Apex { .. }));
        let mut dx: Vec<DMatrix<f64>> = vec![DMatrix::zeros(5, np)];
        if needs_apex {
            for j in 0..n {
                let sj = map
                    .slip
                    .r1_jacobian_in(map.chart, &jac.apexes[j], &cs[j])
                    .map_err(|e| e.to_string())?;
                let a_j = DMatrix::from_iterator(5, 5, sj.d_apex.iter().copied());
                let b_j = sj.d_controls;
                let next = &a_j * &dx[j] + &b_j * &dc[j];
                dx.push(next);
            }
        }
        let mut values = Vec::with_capacity(quantities.len());
        let mut d_params = DMatrix::zeros(quantities.len(), np);
        for (r, q) in quantities.iter().enumerate() {
            match *q {
                Quantity::Control { var, step } => {
                    let (ang, jm) = angles_of(map.chart, &cs[step], l);
                    values.push(ang[var]);
                    let row = jm.row(var).clone_owned();
                    let row = DMatrix::from_row_slice(1, 4, row.as_slice()) * dc[step].rows(0, 4);
                    d_params.set_row(r, &row.row(0));
                }
                Quantity::Apex { var, step } => {
                    values.push(jac.apexes[step].to_array()[var]);
                    if needs_apex {
                        d_params.set_row(r, &dx[step].row(var));
                    }
                }
            }
        }
        Ok((values, d_params))
    }
}

impl FitMap for DeclaredMap {
    type Row = Vec<f64>;
    type Start = Vec<f64>;
    type Jac = DeclaredJacobians;

    fn start_of(row: &Vec<f64>) -> Vec<f64> {
        row.clone()
    }

    /// The model's section coordinates and controls, with the SI units it declares them in
    /// (`1` for a dimensionless one, an angle in radians).
    fn columns(&self) -> Columns {
        let m = self.model();
        let unit = |u: &str| {
            if u.is_empty() {
                "1".to_string()
            } else {
                u.to_string()
            }
        };
        let first = m.n_cont + m.n_disc;
        Columns {
            model: m.name.clone(),
            coordinates: m.coord_names().iter().map(|s| s.to_string()).collect(),
            coordinate_units: m.coords.iter().map(|&i| unit(&m.vars[i].unit)).collect(),
            controls: m.control_names().iter().map(|s| s.to_string()).collect(),
            control_units: m.vars[first..].iter().map(|v| unit(&v.unit)).collect(),
        }
    }

    fn problem_name(&self) -> &str {
        &self.problem.name
    }

    fn fit_params(&self) -> &[FitParam] {
        &self.problem.params
    }

    fn horizon(&self) -> usize {
        self.horizon
    }

    fn at_params(&self, values: &[f64]) -> Result<Self, LowerError> {
        DeclaredMap::with_params(self, values)
    }

    fn param_values(&self) -> &[f64] {
        DeclaredMap::params(self)
    }

    fn scales(&self) -> DVector<f64> {
        DeclaredMap::row_scales(self)
    }

    fn targets(&self) -> DVector<f64> {
        DeclaredMap::target(self)
    }

    fn jacobians_at(
        &self,
        x0: &Vec<f64>,
        u: &DVector<f64>,
    ) -> Result<DeclaredJacobians, DomainError> {
        DeclaredMap::jacobians(self, x0, u)
    }

    fn f_of(j: &DeclaredJacobians) -> &DVector<f64> {
        &j.f
    }

    fn f_u_of(j: &DeclaredJacobians) -> &DMatrix<f64> {
        &j.f_u
    }

    fn continuation(&self) -> ContinuationConfig {
        crate::deadbeat::declared::config(self)
    }

    fn reference_point(&self) -> DVector<f64> {
        DeclaredMap::reference_parameters(self)
    }

    fn point_at(&self, x0: &Vec<f64>) -> DVector<f64> {
        DeclaredMap::parameters(self, x0)
    }

    fn reference_u(&self) -> &DVector<f64> {
        &self.reference_unknowns
    }

    fn reference_lin(&self) -> Option<&Linearised> {
        Some(DeclaredMap::reference_linearisation(self))
    }

    fn reference_start(&self) -> Vec<f64> {
        self.reference_sections[0].clone()
    }

    fn reference_section(&self) -> Vec<f64> {
        self.reference_sections[0].clone()
    }

    /// A declared model's domain is its margins along the step: whether a section starts a
    /// step is its law's to say (an observation outside it is reported by the fit).
    fn outside_domain(&self, _x0: &Vec<f64>) -> Option<(usize, String)> {
        None
    }

    fn param_jacobian_at(&self, j: &DeclaredJacobians, u: &DVector<f64>) -> DMatrix<f64> {
        let cs = self.step_controls(u);
        self.param_jacobian(&j.sections[self.horizon], &cs)
    }

    fn observe(
        &self,
        jac: &DeclaredJacobians,
        u: &DVector<f64>,
        du_da: &DMatrix<f64>,
        quantities: &[Quantity],
    ) -> Result<(Vec<f64>, DMatrix<f64>), String> {
        let cs = self.step_controls(u);
        let n = self.horizon;
        let np = self.params().len();
        let model = self.model();
        let nx = model.coords.len();
        // d controls / d a, step by step (held controls do not move).
        let mut dc: Vec<DMatrix<f64>> = vec![DMatrix::zeros(model.n_ctrl, np); n];
        for (k, unk) in self.unknowns.iter().enumerate() {
            let row = du_da.row(k) * unk.scale;
            dc[unk.step].set_row(unk.index, &row);
        }
        // d x_{j+1}/da = A_j dx_j/da + B_j du_j/da, from the steps' exact Jacobians (x_0 is
        // observed, so it does not move).
        let needs_section = quantities
            .iter()
            .any(|q| matches!(q, Quantity::Apex { .. }));
        let mut dx: Vec<DMatrix<f64>> = vec![DMatrix::zeros(nx, np)];
        if needs_section {
            for j in 0..n {
                let sj = model
                    .jacobian(&jac.sections[j], &cs[j], &self.accuracy)
                    .ok_or_else(|| {
                        format!(
                            "model `{}` has more coordinates and controls than a Jacobian pass carries",
                            model.name
                        )
                    })?
                    .map_err(|leave| DomainError { step: j, leave }.to_string())?;
                let next = &sj.d_coords * &dx[j] + &sj.d_controls * &dc[j];
                dx.push(next);
            }
        }
        let mut values = Vec::with_capacity(quantities.len());
        let mut d_params = DMatrix::zeros(quantities.len(), np);
        for (r, q) in quantities.iter().enumerate() {
            match *q {
                Quantity::Control { var, step } => {
                    let v = cs.get(step).and_then(|c| c.get(var)).copied();
                    values.push(v.ok_or_else(|| format!("no control {var} at step {step}"))?);
                    d_params.set_row(r, &dc[step].row(var));
                }
                Quantity::Apex { var, step } => {
                    let v = jac.sections.get(step).and_then(|x| x.get(var)).copied();
                    values.push(v.ok_or_else(|| format!("no coordinate {var} at step {step}"))?);
                    if needs_section {
                        d_params.set_row(r, &dx[step].row(var));
                    }
                }
            }
        }
        Ok((values, d_params))
    }
}
