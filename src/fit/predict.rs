//! What a control law predicts for one observed maneuver, with its exact sensitivities to
//! the `fit` parameters by the implicit function theorem (§2.3):
//! `dU/da = -(dF/dU)^-1 dF/da`, where `dF/dU` is the lowered target map's exact Jacobian and
//! `dF/da` one dual pass through the synergy and criteria expressions (the parameters never
//! enter the stance integration). The apexes after each step follow by the chain rule
//! through the step Jacobians, `dx_{j+1}/da = A_j dx_j/da + B_j du_j/da`.
//!
//! Owns one observation's prediction; it must not weight, sum or decide anything about the
//! fit (that is `fit::mod` and `fit::lm`).

use nalgebra::{DMatrix, DVector};
use num_dual::{DualNum, DualSVec64};

use super::data::Quantity;
use crate::deadbeat::law;
use crate::lower::Jacobians;
use crate::lower::TargetMap;
use crate::model::{Apex, Chart};
use crate::solve::{Continuation, Segment};

/// The scaled residual a fitted law is solved to: tighter than a `solve`'s default, since
/// the fit differences predictions at the level of the data's noise (Newton converges
/// quadratically, so this costs at most one more iteration).
pub const FIT_TOLERANCE: f64 = 1e-12;

/// A solved law at one parameter value, kept to warm-start the next (first-order
/// predictor `U + dU/da Δa`, then Newton).
#[derive(Debug, Clone)]
pub struct Warm {
    params: Vec<f64>,
    u: DVector<f64>,
    du_da: DMatrix<f64>,
}

/// One observation's predicted quantities and their derivatives.
#[derive(Debug, Clone)]
pub struct Prediction {
    /// One per observed quantity (SI, angles in radians).
    pub values: Vec<f64>,
    /// `d values / d a` (quantities × parameters).
    pub d_params: DMatrix<f64>,
    /// `dU/da` of the scaled unknowns (unknowns × parameters), the implicit sensitivities.
    pub du_da: DMatrix<f64>,
    /// The law's scaled unknowns.
    pub unknowns: DVector<f64>,
}

/// A Newton answer further than this (max-norm, scaled unknowns) from its warm guess is not
/// trusted to lie on the law's branch: the law is then continued from the reference.
const TRUST: f64 = 0.05;

/// Newton from `guess` to the fit's tolerance, returning the Jacobians at the answer (the
/// last linearisation is the one the sensitivities need, so none is computed twice).
fn newton(
    map: &TargetMap,
    x0: &Apex<f64>,
    guess: &DVector<f64>,
) -> Option<(DVector<f64>, Jacobians)> {
    newton_from(map, x0, guess).filter(|(u, _)| (u - guess).amax() <= TRUST)
}

/// Newton from `guess` to the fit's tolerance, with the Jacobians at the answer.
fn newton_from(
    map: &TargetMap,
    x0: &Apex<f64>,
    guess: &DVector<f64>,
) -> Option<(DVector<f64>, Jacobians)> {
    let s = map.row_scales();
    let target = map.target();
    let mut u = guess.clone();
    for _ in 0..8 {
        let j = map.jacobians(x0, &u).ok()?;
        let f = (&j.f - &target).component_mul(&s);
        if !f.iter().all(|v| v.is_finite()) {
            return None;
        }
        if f.amax() <= FIT_TOLERANCE {
            return Some((u, j));
        }
        let mut a = j.f_u.clone();
        for i in 0..a.nrows() {
            a.row_mut(i).scale_mut(s[i]);
        }
        let step = a.lu().solve(&f)?;
        if !step.iter().all(|v| v.is_finite()) {
            return None;
        }
        u -= step;
    }
    None
}

/// Solve the law of `map` (at its parameter values) at `x0`: the first time by
/// continuation from the reference like `slipc solve` (so the law and its domain are
/// `solve`'s), then by Newton from the last solution moved by `dU/da Δa` (a continuation in
/// the parameters), falling back to the continuation from the reference.
fn solve_law(
    map: &TargetMap,
    x0: &Apex<f64>,
    warm: Option<&Warm>,
) -> Result<(DVector<f64>, Jacobians), String> {
    if let Some(w) = warm {
        let da = DVector::from_iterator(
            w.params.len(),
            map.params().iter().zip(&w.params).map(|(a, b)| a - b),
        );
        let guess = &w.u + &w.du_da * da;
        if let Some(done) = newton(map, x0, &guess) {
            return Ok(done);
        }
    }
    let cfg = law::config(map);
    let path = Segment {
        from: map.reference_parameters(),
        to: map.parameters(x0),
    };
    // From the reference's own linearisation, as `slipc solve` continues (bit for bit).
    let c = Continuation::new(cfg)
        .run_from(
            map,
            &path,
            &map.reference_unknowns,
            map.reference_linearisation(),
        )
        .map_err(|e| e.to_string())?;
    // Polish to the fit's tolerance (the continuation's answer is the branch).
    let (u, j) = newton_from(map, x0, &c.u).ok_or_else(|| {
        format!(
            "the law's answer cannot be refined to {FIT_TOLERANCE:e} (continued to {:.1e})",
            c.residual
        )
    })?;
    Ok((u, j))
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

/// Predict `quantities` for the maneuver from `x0` under the law of `map`.
pub fn predict(
    map: &TargetMap,
    x0: &Apex<f64>,
    quantities: &[Quantity],
    warm: Option<&Warm>,
) -> Result<(Prediction, Warm), String> {
    let (u, jac) = solve_law(map, x0, warm)?;
    let cs = map.step_controls(&u);
    let n = map.horizon;
    let np = map.params().len();
    let fa = map.param_jacobian(&jac.apexes[n], &cs);
    // Rows scaled as Newton sees them; the scales cancel in dU/da.
    let s = map.row_scales();
    let mut a = jac.f_u.clone();
    let mut b = fa;
    for i in 0..a.nrows() {
        a.row_mut(i).scale_mut(s[i]);
        b.row_mut(i).scale_mut(-s[i]);
    }
    let du_da = a
        .lu()
        .solve(&b)
        .filter(|m| m.iter().all(|v| v.is_finite()))
        .ok_or_else(|| "dF/dU is singular at the law's solution: the law folds here".to_string())?;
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
    if !values.iter().all(|v| v.is_finite()) {
        return Err("the prediction is not finite".into());
    }
    let warm = Warm {
        params: map.params().to_vec(),
        u: u.clone(),
        du_da: du_da.clone(),
    };
    Ok((
        Prediction {
            values,
            d_params,
            du_da,
            unknowns: u,
        },
        warm,
    ))
}
