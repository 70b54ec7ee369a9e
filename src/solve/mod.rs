//! The implicit-function solver, generic: it sees a parametrised square map `F(p, u) = 0`
//! with its Jacobians and knows nothing of the SLIP (paper §2.3, §2.5).
//!
//! Owns Newton's method (`newton`), continuation along a path in the parameter space with the
//! paper's step rule and a branch-jump guard (`continuation`), and the crate's one damped
//! Newton, for small systems given with their Jacobians (`damped`: the reference gaits). It
//! must not know what the unknowns or parameters mean: the lowering stage adapts a target map
//! to `ParametrisedMap`, the gait stage builds its conditions' residuals for `damped`.
//! Deflation (`deflation`) finds the distinct roots of `F(p, ·)` at one `p` from a set of
//! starts (`slipc solve --all`).
//! Also owns the one singular value decomposition of the crate ([`svd`]): bounded, and refusing
//! non-finite input, so no caller can hang on a NaN Jacobian.

pub mod continuation;
pub mod damped;
pub mod deflation;
pub mod newton;

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

pub use continuation::{
    Continuation, ContinuationConfig, ContinuationFailure, ContinuationStats, Continued, Path,
    Segment, Stop,
};
pub use newton::{Newton, NewtonConfig, NewtonFailure, NewtonSolution};

/// The most unknowns (free controls × horizon) a problem may have: the rank of `df/dU` is still
/// decided reliably at this size (its smallest singular values fall with the number of
/// unknowns; with 800 of them a full rank was reported as 798), and `slipc check` answers in
/// about a second.
pub const MAX_UNKNOWNS: usize = 200;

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

/// Why a singular value decomposition was refused or gave up.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum SvdError {
    /// An entry is NaN or infinite: the iteration would never converge on it.
    #[error(
        "the matrix has {} entry at row {row}, column {column}",
        if value.is_nan() { "an undefined (not a number)" } else { "an infinite" }
    )]
    NonFinite {
        row: usize,
        column: usize,
        value: f64,
    },
    /// The iteration did not converge within its bound.
    #[error("the singular value decomposition did not converge in {iterations} iterations")]
    NoConvergence { iterations: usize },
}

/// A singular value decomposition, singular values sorted largest first, with the left
/// singular vectors in the same order when asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct Svd {
    pub singular_values: Vec<f64>,
    /// Column `k` is the left singular vector of `singular_values[k]`.
    pub u: Option<DMatrix<f64>>,
}

/// The bound on the SVD's iterations for an `n × m` matrix: far above what a finite matrix
/// needs (a few sweeps per singular value), so that it is only ever reached on garbage.
fn svd_iterations(n: usize, m: usize) -> usize {
    100 * (n + m) + 100
}

/// The singular value decomposition every part of the crate uses: refuses non-finite input
/// (nalgebra's iteration does not terminate on it) and bounds the iteration.
pub fn svd(m: &DMatrix<f64>, left_vectors: bool) -> Result<Svd, SvdError> {
    for (column, col) in m.column_iter().enumerate() {
        for (row, &value) in col.iter().enumerate() {
            if !value.is_finite() {
                return Err(SvdError::NonFinite { row, column, value });
            }
        }
    }
    if m.is_empty() {
        return Ok(Svd {
            singular_values: Vec::new(),
            u: left_vectors.then(|| DMatrix::identity(m.nrows(), m.nrows())),
        });
    }
    let iterations = svd_iterations(m.nrows(), m.ncols());
    let d = nalgebra::SVD::try_new(m.clone(), left_vectors, false, f64::EPSILON, iterations)
        .ok_or(SvdError::NoConvergence { iterations })?;
    let mut order: Vec<usize> = (0..d.singular_values.len()).collect();
    order.sort_by(|&a, &b| d.singular_values[b].total_cmp(&d.singular_values[a]));
    let singular_values: Vec<f64> = order.iter().map(|&k| d.singular_values[k]).collect();
    if !singular_values.iter().all(|v| v.is_finite()) {
        return Err(SvdError::NoConvergence { iterations });
    }
    let u = d.u.map(|u| {
        let mut sorted = DMatrix::zeros(u.nrows(), order.len());
        for (to, &from) in order.iter().enumerate() {
            sorted.set_column(to, &u.column(from));
        }
        sorted
    });
    Ok(Svd { singular_values, u })
}

/// Singular values of `m`, largest first (see [`svd`] for when there are none).
pub fn singular_values(m: &DMatrix<f64>) -> Result<Vec<f64>, SvdError> {
    svd(m, false).map(|d| d.singular_values)
}

/// The smallest singular value of `m`; 0 when it has none, is not finite or the
/// decomposition fails (a matrix that cannot be decomposed is treated as singular).
pub fn sigma_min(m: &DMatrix<f64>) -> f64 {
    singular_values(m)
        .ok()
        .and_then(|s| s.last().copied())
        .unwrap_or(0.0)
}

/// `sigma_min / sigma_max` of `m` (0 for a singular, empty or non-finite matrix).
pub fn inverse_condition(m: &DMatrix<f64>) -> f64 {
    match singular_values(m).as_deref() {
        Ok([max, .., min]) if *max > 0.0 => min / max,
        Ok([only]) if *only > 0.0 => 1.0,
        _ => 0.0,
    }
}

/// A singular value decomposition with the right singular vectors: `m = U diag(s) Vᵀ`,
/// singular values largest first and column `k` of `v` the right singular vector of `s[k]`
/// (for the fit's identifiability: a vanishing singular value names the parameter
/// combination `v[:, k]` that the data cannot see).
pub fn svd_right(m: &DMatrix<f64>) -> Result<(Vec<f64>, DMatrix<f64>), SvdError> {
    let d = decompose(m, false, true)?;
    let order = order_of(&d.singular_values);
    let s: Vec<f64> = order.iter().map(|&k| d.singular_values[k]).collect();
    let vt = d.v_t.ok_or(SvdError::NoConvergence {
        iterations: svd_iterations(m.nrows(), m.ncols()),
    })?;
    let mut v = DMatrix::zeros(m.ncols(), order.len());
    for (to, &from) in order.iter().enumerate() {
        v.set_column(to, &vt.row(from).transpose());
    }
    Ok((s, v))
}

/// The least-squares solution of `m x = b` of smallest norm, singular values below
/// `rcond` times the largest treated as zero (the Levenberg–Marquardt step of the fit).
pub fn least_squares(
    m: &DMatrix<f64>,
    b: &DVector<f64>,
    rcond: f64,
) -> Result<DVector<f64>, SvdError> {
    if m.is_empty() {
        return Ok(DVector::zeros(m.ncols()));
    }
    for (row, &value) in b.iter().enumerate() {
        if !value.is_finite() {
            return Err(SvdError::NonFinite {
                row,
                column: m.ncols(),
                value,
            });
        }
    }
    let d = decompose(m, true, true)?;
    let max = d.singular_values.iter().fold(0.0f64, |a, &s| a.max(s));
    let iterations = svd_iterations(m.nrows(), m.ncols());
    let x = d
        .solve(b, rcond * max)
        .map_err(|_| SvdError::NoConvergence { iterations })?;
    if !x.iter().all(|v| v.is_finite()) {
        return Err(SvdError::NoConvergence { iterations });
    }
    Ok(x)
}

/// nalgebra's SVD behind the same refusal of non-finite input and the same bound.
fn decompose(
    m: &DMatrix<f64>,
    u: bool,
    v: bool,
) -> Result<nalgebra::SVD<f64, nalgebra::Dyn, nalgebra::Dyn>, SvdError> {
    for (column, col) in m.column_iter().enumerate() {
        for (row, &value) in col.iter().enumerate() {
            if !value.is_finite() {
                return Err(SvdError::NonFinite { row, column, value });
            }
        }
    }
    let iterations = svd_iterations(m.nrows(), m.ncols());
    let d = nalgebra::SVD::try_new(m.clone(), u, v, f64::EPSILON, iterations)
        .ok_or(SvdError::NoConvergence { iterations })?;
    if !d.singular_values.iter().all(|s| s.is_finite()) {
        return Err(SvdError::NoConvergence { iterations });
    }
    Ok(d)
}

fn order_of(s: &DVector<f64>) -> Vec<usize> {
    let mut order: Vec<usize> = (0..s.len()).collect();
    order.sort_by(|&a, &b| s[b].total_cmp(&s[a]));
    order
}
