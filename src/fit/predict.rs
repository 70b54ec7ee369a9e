//! What a control law predicts for one observed maneuver, with its exact sensitivities to
//! the `fit` parameters by the implicit function theorem (§2.3):
//! `dU/da = -(dF/dU)^-1 dF/da`, where `dF/dU` is the lowered target map's exact Jacobian and
//! `dF/da` one dual pass through the synergy and criteria expressions (the parameters never
//! enter the stance integration). The apexes after each step follow by the chain rule
//! through the step Jacobians, `dx_{j+1}/da = A_j dx_j/da + B_j du_j/da`.
//!
//! Written over [`FitMap`], so the built-in SLIP's target map and a declared model's give
//! their predictions by the same steps (each map observes its own quantities).
//!
//! Owns one observation's prediction; it must not weight, sum or decide anything about the
//! fit (that is `fit::mod` and `fit::lm`).

use nalgebra::{DMatrix, DVector};

use super::data::Quantity;
use super::map::FitMap;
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
fn newton<M: FitMap>(
    map: &M,
    x0: &M::Start,
    guess: &DVector<f64>,
) -> Option<(DVector<f64>, M::Jac)> {
    newton_from(map, x0, guess).filter(|(u, _)| (u - guess).amax() <= TRUST)
}

/// Newton from `guess` to the fit's tolerance, with the Jacobians at the answer.
fn newton_from<M: FitMap>(
    map: &M,
    x0: &M::Start,
    guess: &DVector<f64>,
) -> Option<(DVector<f64>, M::Jac)> {
    let s = map.scales();
    let target = map.targets();
    let mut u = guess.clone();
    for _ in 0..8 {
        let j = map.jacobians_at(x0, &u).ok()?;
        let f = (M::f_of(&j) - &target).component_mul(&s);
        if !f.iter().all(|v| v.is_finite()) {
            return None;
        }
        if f.amax() <= FIT_TOLERANCE {
            return Some((u, j));
        }
        let mut a = M::f_u_of(&j).clone();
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
fn solve_law<M: FitMap>(
    map: &M,
    x0: &M::Start,
    warm: Option<&Warm>,
) -> Result<(DVector<f64>, M::Jac), String> {
    if let Some(w) = warm {
        let da = DVector::from_iterator(
            w.params.len(),
            map.param_values().iter().zip(&w.params).map(|(a, b)| a - b),
        );
        let guess = &w.u + &w.du_da * da;
        if let Some(done) = newton(map, x0, &guess) {
            return Ok(done);
        }
    }
    let cfg = map.continuation();
    let path = Segment {
        from: map.reference_point(),
        to: map.point_at(x0),
    };
    // From the reference's own linearisation, as `slipc solve` continues (bit for bit).
    let c = Continuation::new(cfg)
        .run_from(map, &path, map.reference_u(), map.reference_lin())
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

/// Predict `quantities` for the maneuver from `x0` under the law of `map`.
pub fn predict<M: FitMap>(
    map: &M,
    x0: &M::Start,
    quantities: &[Quantity],
    warm: Option<&Warm>,
) -> Result<(Prediction, Warm), String> {
    let (u, jac) = solve_law(map, x0, warm)?;
    let fa = map.param_jacobian_at(&jac, &u);
    // Rows scaled as Newton sees them; the scales cancel in dU/da.
    let s = map.scales();
    let mut a = M::f_u_of(&jac).clone();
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
    let (values, d_params) = map.observe(&jac, &u, &du_da, quantities)?;
    if !values.iter().all(|v| v.is_finite()) {
        return Err("the prediction is not finite".into());
    }
    let warm = Warm {
        params: map.param_values().to_vec(),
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
