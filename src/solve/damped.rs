//! Damped Newton for small square systems `r(q) = 0` handed in with their Jacobians: steps
//! taken in scaled unknowns, backtracking on the residual's max-norm, and retreat from the
//! edges of the map's domain (a trial point the map cannot evaluate is halved towards the
//! iterate like one that does not reduce the residual).
//!
//! Owns this globalised iteration, its termination and its typed failures (each with the
//! iterate it stopped at, so the caller can tell how close it got). It knows nothing of what
//! the unknowns mean: the caller builds the residual, its scaling and its Jacobian (the gait
//! stage, with dual numbers). Continuation must not use it: `newton` must not damp, so that
//! every answer stays on the branch it was continued along.

use nalgebra::{DMatrix, DVector, SMatrix, SVector};
use thiserror::Error;

/// Converged when `max |r| <= TOLERANCE`.
pub const TOLERANCE: f64 = 1e-13;
/// Give up after this many iterations.
pub const MAX_ITERATIONS: usize = 60;

/// Why the damped iteration stopped without converging.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DampedStop<E: std::error::Error> {
    /// The map cannot be evaluated at the starting point.
    #[error("the starting point leaves the domain: {0}")]
    Start(E),
    /// The Jacobian at the iterate has no LU solution.
    #[error("the Jacobian is singular")]
    Singular,
    /// No halving of the Newton step reduced the residual within the domain.
    #[error("no step along the Newton direction reduces the residual")]
    NoDescent,
    #[error("no convergence in {MAX_ITERATIONS} iterations")]
    NoConvergence,
}

/// A damped iteration that did not converge: why, where and when it stopped.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{stop} (iteration {iterations})")]
pub struct DampedFailure<E: std::error::Error, const N: usize> {
    pub stop: DampedStop<E>,
    /// The iterate it stopped at (the starting point for [`DampedStop::Start`]).
    pub at: [f64; N],
    /// The iteration it stopped in (0 for [`DampedStop::Start`]).
    pub iterations: usize,
}

/// Solve `r(q) = 0` from `q0`. `eval` gives the residual (scaled by the caller so that its
/// max-norm is a fair test) and its Jacobian with respect to the scaled unknowns `q_c /
/// scale[c]`; steps are taken in those, so `scale` gives each unknown's natural size.
pub fn solve<const N: usize, E: std::error::Error>(
    q0: [f64; N],
    scale: [f64; N],
    eval: impl Fn(&[f64; N]) -> Result<(SVector<f64, N>, SMatrix<f64, N, N>), E>,
) -> Result<[f64; N], DampedFailure<E, N>> {
    let fail = |stop, at, iterations| DampedFailure {
        stop,
        at,
        iterations,
    };
    let mut q = q0;
    let (mut r, mut j) = eval(&q).map_err(|e| fail(DampedStop::Start(e), q, 0))?;
    for iteration in 1..=MAX_ITERATIONS {
        // nalgebra's `amax`, not `newton::max_norm`: the two differ on a NaN entry (`amax`
        // skips it unless every entry is NaN, `max_norm` counts it infinite), and the gaits
        // have always been solved with this test.
        let norm = r.amax();
        if norm <= TOLERANCE {
            return Ok(q);
        }
        // Dynamic storage: nalgebra's LU is not generic over a const dimension.
        let jd = DMatrix::from_iterator(N, N, j.iter().copied());
        let rd = DVector::from_iterator(N, r.iter().copied());
        let Some(step) = jd.lu().solve(&rd) else {
            return Err(fail(DampedStop::Singular, q, iteration));
        };
        // Backtrack until the scaled residual decreases and the step stays in the domain.
        let mut t = 1.0;
        let mut accepted = None;
        for _ in 0..40 {
            let trial: [f64; N] = std::array::from_fn(|i| q[i] - t * step[i] * scale[i]);
            if let Ok((rt, jt)) = eval(&trial)
                && (rt.amax() < norm || rt.amax() <= TOLERANCE)
            {
                accepted = Some((trial, rt, jt));
                break;
            }
            t /= 2.0;
        }
        match accepted {
            Some((qt, rt, jt)) => {
                // Converged to rounding: a full step no longer improves.
                let stalled = t == 1.0 && (0..N).all(|i| (qt[i] - q[i]).abs() <= 1e-15 * scale[i]);
                q = qt;
                r = rt;
                j = jt;
                if stalled && r.amax() <= 1e3 * TOLERANCE {
                    return Ok(q);
                }
            }
            None => {
                if norm <= 1e3 * TOLERANCE {
                    return Ok(q);
                }
                return Err(fail(DampedStop::NoDescent, q, iteration));
            }
        }
    }
    if r.amax() <= 1e3 * TOLERANCE {
        return Ok(q);
    }
    Err(fail(DampedStop::NoConvergence, q, MAX_ITERATIONS))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, PartialEq, Error)]
    #[error("outside")]
    struct Outside;

    /// `q² = 2` from near 0, where a full Newton step overshoots past `q = 3`, out of the
    /// domain: the iteration retreats and converges to `sqrt 2`.
    #[test]
    fn retreats_from_the_domain_edge() {
        let eval = |q: &[f64; 1]| {
            if q[0] <= 0.0 || q[0] >= 3.0 {
                return Err(Outside);
            }
            Ok((
                SVector::<f64, 1>::new(q[0] * q[0] - 2.0),
                SMatrix::<f64, 1, 1>::new(2.0 * q[0]),
            ))
        };
        let q = solve([0.01], [1.0], eval);
        assert!(
            matches!(q, Ok([v]) if (v - 2f64.sqrt()).abs() < 1e-12),
            "{q:?}"
        );
    }

    #[test]
    fn failures_are_typed_with_the_iterate() {
        let outside = solve([1.0], [1.0], |_: &[f64; 1]| {
            Err::<(SVector<f64, 1>, SMatrix<f64, 1, 1>), _>(Outside)
        });
        assert_eq!(
            outside,
            Err(DampedFailure {
                stop: DampedStop::Start(Outside),
                at: [1.0],
                iterations: 0
            })
        );
        let flat = solve([1.0], [1.0], |_: &[f64; 1]| {
            Ok::<_, Outside>((SVector::<f64, 1>::new(1.0), SMatrix::<f64, 1, 1>::new(0.0)))
        });
        assert!(
            matches!(&flat, Err(f) if f.stop == DampedStop::Singular && f.iterations == 1),
            "{flat:?}"
        );
    }
}
