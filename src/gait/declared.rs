//! Periodic gaits of a declared hybrid model (docs/models.md): the start whose free values
//! (section coordinates, controls) make the listed coordinates repeat after one step,
//! `x_1[p] = x_0[p]` for every `p` in `periodic`.
//!
//! Owns those conditions and their solution: Gauss–Newton on the model's exact Jacobians
//! (`hybrid::jacobian`), least squares where more coordinates repeat than values vary (a
//! conserved quantity makes some conditions follow from the others), each step halved until
//! the step stays in the model's domain and the residual falls; bounded iterations. It must not
//! know about problems (criteria, synergies) or specs beyond the type the checker builds.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use thiserror::Error;

use crate::hybrid::Model;
use crate::model::{Accuracy, Leave};
use crate::solve::least_squares;

/// An unknown of a declared gait: a section coordinate's start value or a control.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GaitUnknown {
    /// Position in the model's section coordinates.
    Coordinate(usize),
    /// Position in the model's controls.
    Control(usize),
}

/// `gait NAME = periodic MODEL { free = …; periodic = …; NAME = VALUE … }`: a periodic gait of
/// a declared hybrid model, as the checker builds it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeclaredGait {
    pub name: String,
    #[serde(skip)]
    pub span: crate::diag::Span,
    pub model: String,
    /// Every state (continuous, then discrete) the solve starts from: the model's declared
    /// values with the gait's written over them.
    pub state: Vec<f64>,
    /// The controls the solve starts from, likewise.
    pub controls: Vec<f64>,
    /// What the solve varies.
    pub free: Vec<GaitUnknown>,
    /// Positions (in the section coordinates) of the coordinates that repeat after one step.
    pub periodic: Vec<usize>,
}

/// Gauss–Newton iterations before the gait is declared unsolved.
pub const MAX_ITERATIONS: usize = 60;
/// Halvings of one Gauss–Newton step.
const MAX_HALVINGS: usize = 40;
/// A coordinate repeats when it comes back to within this of `1 + |value|` (in SI).
pub const TOLERANCE: f64 = 1e-11;

/// A solved periodic gait.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SolvedGait {
    pub name: String,
    pub model: String,
    /// The model with the gait's start as its declared state and the gait's controls as its
    /// reference controls: what problems on the gait integrate.
    #[serde(skip)]
    pub solved: Model,
    /// `x*_0`, the section coordinates.
    pub coordinates: Vec<f64>,
    /// `x*_1`: one step later (the coordinates not listed as periodic may drift: a walker's
    /// foot advances by its step length).
    pub next: Vec<f64>,
    /// `u*`.
    pub controls: Vec<f64>,
    /// Largest `|x_1[p] - x_0[p]| / (1 + |x_0[p]|)` over the periodic coordinates.
    pub residual: f64,
    pub iterations: usize,
}

/// Why a periodic gait was not found.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DeclaredGaitError {
    #[error("the step from the gait's start leaves the model's domain: {0}")]
    Leave(Leave),
    #[error(
        "no periodic gait near the start: after {iterations} Gauss-Newton steps the listed coordinates still change by {residual:.3e} (relative) in a step"
    )]
    NotConverged { iterations: usize, residual: f64 },
    #[error("the periodicity conditions do not depend on the free values (their Jacobian is zero)")]
    Singular,
    #[error("the model has more section coordinates and controls than a Jacobian pass carries")]
    TooLarge,
}

/// The residual `x_1[p] - x_0[p]`, each over `1 + |x_0[p]|`.
fn residual(gait: &DeclaredGait, x0: &[f64], x1: &[f64]) -> DVector<f64> {
    DVector::from_iterator(
        gait.periodic.len(),
        gait.periodic
            .iter()
            .map(|&p| (x1[p] - x0[p]) / (1.0 + x0[p].abs())),
    )
}

/// Solve `gait` on `model` (the model the gait names) at `accuracy`.
pub fn solve(
    model: &Model,
    gait: &DeclaredGait,
    accuracy: &Accuracy,
) -> Result<SolvedGait, DeclaredGaitError> {
    let mut m = model.clone();
    m.reference = gait.state.clone();
    m.controls = gait.controls.clone();
    let mut x = m.reference_coords();
    let mut u = m.controls.clone();
    // The free values, each over `1 + |start|` so that their units do not decide the rank.
    let scales: Vec<f64> = gait
        .free
        .iter()
        .map(|f| {
            1.0 + match *f {
                GaitUnknown::Coordinate(i) => x[i].abs(),
                GaitUnknown::Control(i) => u[i].abs(),
            }
        })
        .collect();
    let eval = |m: &Model, x: &[f64], u: &[f64]| -> Result<(DVector<f64>, Vec<f64>), Leave> {
        let x1 = m.step(x, u, accuracy)?;
        Ok((residual(gait, x, &x1), x1))
    };
    let (mut r, mut next) = eval(&m, &x, &u).map_err(DeclaredGaitError::Leave)?;
    let mut iterations = 0;
    while r.amax() > TOLERANCE && !gait.free.is_empty() {
        if iterations == MAX_ITERATIONS {
            return Err(DeclaredGaitError::NotConverged {
                iterations,
                residual: r.amax(),
            });
        }
        iterations += 1;
        let j = m
            .jacobian(&x, &u, accuracy)
            .ok_or(DeclaredGaitError::TooLarge)?
            .map_err(DeclaredGaitError::Leave)?;
        let mut jr = DMatrix::zeros(gait.periodic.len(), gait.free.len());
        for (row, &p) in gait.periodic.iter().enumerate() {
            let w = 1.0 / (1.0 + x[p].abs());
            for (col, f) in gait.free.iter().enumerate() {
                let d = match *f {
                    GaitUnknown::Coordinate(i) => {
                        j.d_coords[(p, i)] - if i == p { 1.0 } else { 0.0 }
                    }
                    GaitUnknown::Control(i) => j.d_controls[(p, i)],
                };
                jr[(row, col)] = d * w * scales[col];
            }
        }
        if jr.amax() == 0.0 {
            return Err(DeclaredGaitError::Singular);
        }
        let step = least_squares(&jr, &(-&r), 1e-12).map_err(|_| DeclaredGaitError::Singular)?;
        let mut t = 1.0;
        let mut accepted = None;
        for _ in 0..MAX_HALVINGS {
            let (mut xt, mut ut) = (x.clone(), u.clone());
            for (col, f) in gait.free.iter().enumerate() {
                let d = t * step[col] * scales[col];
                match *f {
                    GaitUnknown::Coordinate(i) => xt[i] += d,
                    GaitUnknown::Control(i) => ut[i] += d,
                }
            }
            if let Ok((rt, nt)) = eval(&m, &xt, &ut)
                && rt.norm() < r.norm()
            {
                accepted = Some((xt, ut, rt, nt));
                break;
            }
            t *= 0.5;
        }
        let Some((xt, ut, rt, nt)) = accepted else {
            return Err(DeclaredGaitError::NotConverged {
                iterations,
                residual: r.amax(),
            });
        };
        (x, u, r, next) = (xt, ut, rt, nt);
    }
    if r.amax() > TOLERANCE {
        return Err(DeclaredGaitError::NotConverged {
            iterations,
            residual: r.amax(),
        });
    }
    for (k, &i) in m.coords.iter().enumerate() {
        m.reference[i] = x[k];
    }
    m.controls = u.clone();
    Ok(SolvedGait {
        name: gait.name.clone(),
        model: m.name.clone(),
        solved: m,
        coordinates: x,
        next,
        controls: u,
        residual: r.amax(),
        iterations,
    })
}
