//! The conditions that define a gait as a small square system, with Jacobians from one
//! `DualSVec64<N>` evaluation per iterate, solved by the damped Newton of `solve::damped`.
//!
//! Owns what is about gaits in that solve: the conditions (name, unit, target), the scaling of
//! their residuals by the targets' sizes, the dual Jacobian, and the report of a gait that
//! cannot be solved: which condition could not be met and how close it got. The iteration
//! itself (backtracking, retreat from the model's domain edges) is `solve::damped`'s; deadbeat
//! solves use `solve::Newton` instead, which must not damp (continuation keeps them on their
//! branch).

use nalgebra::{SMatrix, SVector};
use num_dual::DualSVec64;
use serde::Serialize;
use thiserror::Error;

use crate::model::Leave;
use crate::solve::damped::{self, DampedStop};

/// One defining condition of a gait: `value(q) = target`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Condition {
    pub name: &'static str,
    pub unit: &'static str,
    pub target: f64,
}

impl Condition {
    pub fn new(name: &'static str, unit: &'static str, target: f64) -> Self {
        Condition { name, unit, target }
    }
}

/// A gait whose conditions could not all be met.
#[derive(Debug, Clone, PartialEq, Error, Serialize)]
#[error("{}", self.describe())]
pub struct Unsolved {
    /// Each condition with its residual at the best point reached.
    pub residuals: Vec<(Condition, f64)>,
    pub iterations: usize,
    /// Why the iteration stopped.
    pub reason: String,
    /// The same, typed.
    pub stop: Stop,
}

/// Why the damped Newton of a gait stopped short.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Stop {
    /// The model cannot run the starting guess: why (the model's `Leave`, told).
    Start { leave: String },
    /// The conditions' Jacobian is singular at the iterate.
    Singular,
    /// No step along the Newton direction brings the conditions closer.
    NoDescent,
    /// The iteration used its budget.
    NoConvergence,
    /// A continuation used its budget of solves (`continuation::MAX_SOLVES`).
    Budget,
}

impl Unsolved {
    /// The condition furthest from its target (residuals relative to the targets' sizes) and
    /// its residual, if the best point reached could be evaluated.
    pub fn worst(&self) -> Option<(&Condition, f64)> {
        self.residuals
            .iter()
            .max_by(|a, b| {
                (a.1 / scale(&a.0))
                    .abs()
                    .total_cmp(&(b.1 / scale(&b.0)).abs())
            })
            .map(|(c, r)| (c, *r))
    }

    fn describe(&self) -> String {
        let mut s = format!("the gait could not be solved ({})", self.reason);
        if let Some((c, r)) = self.worst() {
            s += &format!(
                "; the {} condition could not be met: it stays {:.4e} {} from its target {}",
                c.name,
                r.abs(),
                c.unit,
                c.target
            );
        }
        s
    }
}

fn scale(c: &Condition) -> f64 {
    c.target.abs().max(1e-3)
}

/// Solve `f(q) = targets` from `q0` by `solve::damped`. `scale` gives each unknown's natural
/// size (steps are taken in scaled unknowns); residuals are scaled by the targets' sizes.
pub fn solve<const N: usize>(
    conditions: &[Condition; N],
    q0: [f64; N],
    scale: [f64; N],
    f: impl Fn(&[DualSVec64<N>; N]) -> Result<[DualSVec64<N>; N], Leave>,
) -> Result<[f64; N], Unsolved> {
    let weights: [f64; N] = std::array::from_fn(|i| 1.0 / self::scale(&conditions[i]));
    let eval = |q: &[f64; N]| -> Result<(SVector<f64, N>, SMatrix<f64, N, N>), Leave> {
        let d: [DualSVec64<N>; N] =
            std::array::from_fn(|i| DualSVec64::from_re(q[i]).derivative(i));
        let out = f(&d)?;
        let mut r = SVector::<f64, N>::zeros();
        let mut j = SMatrix::<f64, N, N>::zeros();
        for i in 0..N {
            r[i] = (out[i].re - conditions[i].target) * weights[i];
            if let Some(eps) = &out[i].eps.0 {
                for c in 0..N {
                    j[(i, c)] = eps[c] * weights[i] * scale[c];
                }
            }
        }
        Ok((r, j))
    };
    let report = |q: &[f64; N], iterations: usize, reason: String, stop: Stop| {
        let residuals = match eval(q) {
            Ok((r, _)) => (0..N)
                .map(|i| (conditions[i].clone(), r[i] / weights[i]))
                .collect(),
            Err(_) => Vec::new(),
        };
        Unsolved {
            residuals,
            iterations,
            reason,
            stop,
        }
    };
    damped::solve(q0, scale, eval).map_err(|f| {
        let (reason, stop) = match &f.stop {
            DampedStop::Start(e) => (
                format!("the starting guess leaves the model's domain: {e}"),
                Stop::Start {
                    leave: e.to_string(),
                },
            ),
            DampedStop::Singular => (
                "the conditions' Jacobian is singular".into(),
                Stop::Singular,
            ),
            DampedStop::NoDescent => (
                "no step along the Newton direction reduces the residual".into(),
                Stop::NoDescent,
            ),
            DampedStop::NoConvergence => (
                format!("no convergence in {} iterations", damped::MAX_ITERATIONS),
                Stop::NoConvergence,
            ),
        };
        report(&f.at, f.iterations, reason, stop)
    })
}
