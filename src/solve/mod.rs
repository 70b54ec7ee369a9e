//! The implicit-function solver, generic: it sees a parametrised square map `F(p, u) = 0`
//! with its Jacobians and knows nothing of the SLIP (paper §2.3, §2.5).
//!
//! Owns Newton's method (`newton`), continuation along a path in the parameter space with the
//! paper's step rule and a branch-jump guard (`continuation`). It must not know what the
//! unknowns or parameters mean: the lowering stage adapts a target map to `ParametrisedMap`.

pub mod continuation;
pub mod newton;

use nalgebra::{DMatrix, DVector};

pub use continuation::{
    Continuation, ContinuationConfig, ContinuationFailure, ContinuationStats, Continued, Path,
    Segment, Stop,
};
pub use newton::{Newton, NewtonConfig, NewtonFailure, NewtonSolution};

/// A map with as many equations as unknowns, `F(p, u) = f(p, u) - f*`, parametrised by `p`
/// (for deadbeat control: the initial apex).
pub trait ParametrisedMap {
    /// Why an evaluation is impossible (e.g. the point left the map's domain).
    type Error: std::error::Error + Clone;

    /// Number of unknowns (= equations).
    fn unknowns(&self) -> usize;

    /// The residual `F(p, u)`.
    fn residual(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<DVector<f64>, Self::Error>;

    /// The residual with its Jacobians `F_u` (n×n) and `F_p` (n×m).
    fn linearise(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<Linearised, Self::Error>;
}

/// `F`, `F_u`, `F_p` at a point.
#[derive(Debug, Clone, PartialEq)]
pub struct Linearised {
    pub f: DVector<f64>,
    pub f_u: DMatrix<f64>,
    pub f_p: DMatrix<f64>,
}

/// Singular values of `m`, largest first.
pub fn singular_values(m: &DMatrix<f64>) -> Vec<f64> {
    let mut s: Vec<f64> = m
        .clone()
        .svd(false, false)
        .singular_values
        .iter()
        .copied()
        .collect();
    s.sort_by(|a, b| b.total_cmp(a));
    s
}

/// `sigma_min / sigma_max` of `m` (0 for a singular or empty matrix).
pub fn inverse_condition(m: &DMatrix<f64>) -> f64 {
    let s = singular_values(m);
    match (s.first(), s.last()) {
        (Some(&max), Some(&min)) if max > 0.0 => min / max,
        _ => 0.0,
    }
}
