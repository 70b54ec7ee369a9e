//! The section map's Jacobians `d x_{j+1} / d x_j`, `d x_{j+1} / d u_j` and
//! `d x_{j+1} / d h_j` of a declared model, from one pass of `DualSVec64<N>` numbers through
//! the generic step (one direction per section coordinate, per control and, when the model
//! reads it, for the ground height; `N` the smallest supported size that holds them).
//!
//! Owns the choice of `N` and the unpacking; it must not integrate (`integrate.rs`).

use super::Model;
use crate::model::{Accuracy, Leave};
use nalgebra::{DMatrix, DVector};
use num_dual::DualSVec64;
use serde::Serialize;

/// The most directions (section coordinates, controls and the ground height a model reads)
/// a Jacobian pass carries.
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
    /// `d x_{j+1} / d h_j` (n): zero for a model that never reads `ground`.
    #[serde(skip)]
    pub d_ground: DVector<f64>,
}

impl Model {
    /// `r_1` at `coords` under `controls` with its exact Jacobians, on the flat ground,
    /// without the ground's direction (`d_ground` is zero, not computed: a pass one direction
    /// smaller; [`Model::jacobian_on`] gives it). `None` (never a panic) only when the model
    /// has more than [`MAX_DIRECTIONS`] directions ([`Model::directions`]), which the checker
    /// refuses.
    pub fn jacobian(
        &self,
        coords: &[f64],
        controls: &[f64],
        accuracy: &Accuracy,
    ) -> Option<Result<SectionJacobian, Leave>> {
        self.pass(coords, controls, 0.0, false, accuracy)
    }

    /// [`Model::jacobian`] on a ground at height `ground` (m), with `d x_{j+1} / d h_j` (zero
    /// for a model that never reads `ground`).
    pub fn jacobian_on(
        &self,
        coords: &[f64],
        controls: &[f64],
        ground: f64,
        accuracy: &Accuracy,
    ) -> Option<Result<SectionJacobian, Leave>> {
        self.pass(coords, controls, ground, self.reads_ground, accuracy)
    }

    fn pass(
        &self,
        coords: &[f64],
        controls: &[f64],
        ground: f64,
        with_ground: bool,
        accuracy: &Accuracy,
    ) -> Option<Result<SectionJacobian, Leave>> {
        let n = coords.len() + controls.len() + usize::from(with_ground);
        let g = (self, coords, controls, (ground, with_ground), accuracy);
        Some(match n {
            0..=4 => jac::<4>(g),
            5..=6 => jac::<6>(g),
            7..=9 => jac::<9>(g),
            10..=12 => jac::<12>(g),
            13..=16 => jac::<16>(g),
            17..=24 => jac::<24>(g),
            25..=MAX_DIRECTIONS => jac::<MAX_DIRECTIONS>(g),
            _ => return None,
        })
    }
}

type Pass<'a> = (&'a Model, &'a [f64], &'a [f64], (f64, bool), &'a Accuracy);

fn jac<const N: usize>(
    (m, coords, controls, (ground, with_ground), accuracy): Pass<'_>,
) -> Result<SectionJacobian, Leave> {
    type D<const N: usize> = DualSVec64<N>;
    let n = coords.len();
    let nu = controls.len();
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
    // The ground's direction only where it is asked for: a pass on flat ground keeps its
    // size.
    let h = if with_ground {
        D::<N>::from_re(ground).derivative(n + nu)
    } else {
        D::<N>::from_re(ground)
    };
    let out = m.step_on(&x, &u, h, accuracy)?;
    let mut d_coords = DMatrix::zeros(out.len(), n);
    let mut d_controls = DMatrix::zeros(out.len(), nu);
    let mut d_ground = DVector::zeros(out.len());
    for (row, v) in out.iter().enumerate() {
        // A component that depends on no input carries no derivative vector.
        if let Some(eps) = &v.eps.0 {
            for col in 0..n {
                d_coords[(row, col)] = eps[col];
            }
            for col in 0..nu {
                d_controls[(row, col)] = eps[n + col];
            }
            if with_ground {
                d_ground[row] = eps[n + nu];
            }
        }
    }
    if d_coords
        .iter()
        .chain(d_controls.iter())
        .chain(d_ground.iter())
        .any(|v| !v.is_finite())
    {
        return Err(Leave::DerivativesNotFinite);
    }
    Ok(SectionJacobian {
        next: out.iter().map(|v| v.re).collect(),
        d_coords,
        d_controls,
        d_ground,
    })
}
