//! The section map's Jacobians `d x_{j+1} / d x_j` and `d x_{j+1} / d u_j` of a declared
//! model, from one pass of `DualSVec64<N>` numbers through the generic step (one direction
//! per section coordinate and per control; `N` the smallest supported size that holds them).
//!
//! Owns the choice of `N` and the unpacking; it must not integrate (`integrate.rs`).

use super::Model;
use crate::model::{Accuracy, Leave};
use nalgebra::DMatrix;
use num_dual::DualSVec64;
use serde::Serialize;

/// The most directions (section coordinates plus controls) a Jacobian pass carries.
pub const MAX_DIRECTIONS: usize = 32;

/// `r_1` with its Jacobians.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SectionJacobian {
    /// The next section coordinates.
    pub next: Vec<f64>,
    /// `d x_{j+1} / d x_j` (n × n).
    #[serde(skip)]
    pub d_coords: DMatrix<f64>,
    /// `d x_{j+1} / d u_j` (n × m).
    #[serde(skip)]
    pub d_controls: DMatrix<f64>,
}

impl Model {
    /// `r_1` at `coords` under `controls` with its exact Jacobians; `None` (never a panic)
    /// only when the model has more than [`MAX_DIRECTIONS`] coordinates and controls, which
    /// the checker refuses.
    pub fn jacobian(
        &self,
        coords: &[f64],
        controls: &[f64],
        accuracy: &Accuracy,
    ) -> Option<Result<SectionJacobian, Leave>> {
        let n = coords.len() + controls.len();
        Some(match n {
            0..=4 => jac::<4>(self, coords, controls, accuracy),
            5..=6 => jac::<6>(self, coords, controls, accuracy),
            7..=9 => jac::<9>(self, coords, controls, accuracy),
            10..=12 => jac::<12>(self, coords, controls, accuracy),
            13..=16 => jac::<16>(self, coords, controls, accuracy),
            17..=24 => jac::<24>(self, coords, controls, accuracy),
            25..=MAX_DIRECTIONS => jac::<MAX_DIRECTIONS>(self, coords, controls, accuracy),
            _ => return None,
        })
    }
}

fn jac<const N: usize>(
    m: &Model,
    coords: &[f64],
    controls: &[f64],
    accuracy: &Accuracy,
) -> Result<SectionJacobian, Leave> {
    type D<const N: usize> = DualSVec64<N>;
    let n = coords.len();
    let x: Vec<D<N>> = coords
        .iter()
        .enumerate()
        .map(|(i, &v)| D::<N>::from_re(v).derivative(i))
        .collect();
    let u: Vec<D<N>> = controls
        .iter()
        .enumerate()
        .map(|(i, &v)| D::<N>::from_re(v).derivative(n + i))
        .collect();
    let out = m.step(&x, &u, accuracy)?;
    let mut d_coords = DMatrix::zeros(out.len(), n);
    let mut d_controls = DMatrix::zeros(out.len(), controls.len());
    for (row, v) in out.iter().enumerate() {
        // A component that depends on no input carries no derivative vector.
        if let Some(eps) = &v.eps.0 {
            for col in 0..n {
                d_coords[(row, col)] = eps[col];
            }
            for col in 0..controls.len() {
                d_controls[(row, col)] = eps[n + col];
            }
        }
    }
    if d_coords
        .iter()
        .chain(d_controls.iter())
        .any(|v| !v.is_finite())
    {
        return Err(Leave::DerivativesNotFinite);
    }
    Ok(SectionJacobian {
        next: out.iter().map(|v| v.re).collect(),
        d_coords,
        d_controls,
    })
}
