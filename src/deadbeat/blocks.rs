//! The sagittal / mediolateral block structure of `df/dU` (paper Appendix B, eq. 26): why
//! one-step correction fails however the leg is actuated.
//!
//! On a gait whose reference steps are symmetric about the sagittal plane (`y = yd = 0`,
//! `phi = 0`), the sagittal apex components `x, xd, z` do not depend, to first order, on the
//! mediolateral controls (`phi`, `fy`), nor `y, yd` on the sagittal ones (`theta`, `fx`, the
//! stiffnesses, the rest-length change): `df/dU` is block diagonal. The mediolateral block of a
//! one-step trajectory correction then maps one control onto two rows and cannot have rank 2,
//! with any number of sagittal controls.
//!
//! Owns the classification of rows and columns and the measured size of the off-diagonal
//! blocks. It must not decide conditions (`conditions` does) nor evaluate the model: it reads
//! the scaled `df/dU` the caller already has.

use nalgebra::DMatrix;
use num_dual::DualSVec64;
use serde::Serialize;

use crate::expr::{Control, Slot};
use crate::lower::TargetMap;
use crate::model::Apex;
use crate::solve::singular_values;

use super::conditions::RANK_TOLERANCE;

/// Off-diagonal blocks below this fraction of `df/dU`'s largest entry are zero: the
/// Jacobian's accuracy is about 1e-10 relative.
pub const SYMMETRY_TOLERANCE: f64 = 1e-8;

/// The block structure of the scaled `df/dU` at the reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Blocks {
    /// Rows (criteria, synergies) of the sagittal plane: functions of `x, xd, z` or of
    /// sagittal controls only.
    pub sagittal_rows: Vec<String>,
    /// Rows of `y, yd` or of mediolateral controls only.
    pub mediolateral_rows: Vec<String>,
    pub sagittal_columns: Vec<String>,
    pub mediolateral_columns: Vec<String>,
    /// Largest entry of `J_ms` (mediolateral rows, sagittal columns) over `df/dU`'s largest.
    pub j_ms: f64,
    /// Largest entry of `J_sm` (sagittal rows, mediolateral columns) over `df/dU`'s largest.
    pub j_sm: f64,
    /// Both off-diagonal blocks are zero to the Jacobian's accuracy.
    pub block_diagonal: bool,
    /// Rank of the mediolateral block `J_mm`.
    pub mediolateral_rank: usize,
    /// Rank of the sagittal block `J_ss`.
    pub sagittal_rank: usize,
    pub message: String,
}

/// Which plane a row or a column belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Plane {
    Sagittal,
    Mediolateral,
    /// Depends on both (no block structure), or on nothing.
    Mixed,
}

fn control_plane(c: Control) -> Plane {
    match c {
        Control::Phi | Control::Fy => Plane::Mediolateral,
        _ => Plane::Sagittal,
    }
}

/// The plane of a set of dependences: all of one plane, else mixed.
fn plane_of(planes: impl IntoIterator<Item = Plane>) -> Plane {
    let mut out: Option<Plane> = None;
    for p in planes {
        match out {
            None => out = Some(p),
            Some(q) if q != p => return Plane::Mixed,
            _ => {}
        }
    }
    out.unwrap_or(Plane::Mixed)
}

/// The block structure of `f_u` (scaled rows and unknowns of `map`, at the reference), or
/// `None` where some row or column mixes the two planes, so that no such split exists.
///
/// The planes are those of the reference final apex's heading `psi` (the x axis where it is
/// at rest): criteria rows are taken in the frame `(a, ad, c, cd, z)` of the along-track and
/// cross-track position and speed. Five criteria whose gradient `H` at the reference is
/// invertible (the whole apex in any coordinates) are replaced by the rows
/// `T H^-1 df/dU` of the apex in that frame, which have the same rank; fewer criteria are
/// classified one by one by their gradient in that frame. Rows are equilibrated (largest
/// entry 1) before the off-diagonal blocks are measured.
pub fn blocks(map: &TargetMap, f_u: &DMatrix<f64>) -> Option<Blocks> {
    let nc = map.problem.criteria.len();
    let n = map.horizon;
    let x_n = map.reference_apexes[n];
    let speed = x_n.xd.hypot(x_n.yd);
    let (sn, cs_) = if speed > 0.0 {
        (x_n.yd / speed, x_n.xd / speed)
    } else {
        (0.0, 1.0)
    };
    // World apex (x, xd, y, yd, z) to the heading frame (a, ad, c, cd, z).
    #[rustfmt::skip]
    let t = DMatrix::from_row_slice(5, 5, &[
        cs_, 0.0, sn, 0.0, 0.0,
        0.0, cs_, 0.0, sn, 0.0,
        -sn, 0.0, cs_, 0.0, 0.0,
        0.0, -sn, 0.0, cs_, 0.0,
        0.0, 0.0, 0.0, 0.0, 1.0,
    ]);
    let frame_plane = |k: usize| match k {
        2 | 3 => Plane::Mediolateral,
        _ => Plane::Sagittal,
    };
    type D5 = DualSVec64<5>;
    let xa = x_n.to_array();
    let xd: Apex<D5> = Apex::from_array(std::array::from_fn(|i| D5::from_re(xa[i]).derivative(i)));
    let mut h = DMatrix::zeros(nc, 5);
    for i in 0..nc {
        if let Some(e) = &map.criterion_value(i, &xd).eps.0 {
            for k in 0..5 {
                h[(i, k)] = e[k];
            }
        }
    }
    let scales = map.row_scales();
    // The criteria rows of df/dU, unscaled.
    let jc = DMatrix::from_fn(nc, f_u.ncols(), |i, k| f_u[(i, k)] / scales[i]);
    let turned = speed > 0.0 && sn != 0.0;
    let frame_names = if turned {
        ["along", "along_speed", "cross", "cross_speed", "z"]
    } else {
        ["x", "xd", "y", "yd", "z"]
    };
    let mut rows: Vec<Plane> = Vec::new();
    let mut row_names: Vec<String> = Vec::new();
    let mut matrix_rows: Vec<Vec<f64>> = Vec::new();
    let whole = nc == 5 && h.clone().lu().try_inverse().is_some();
    if whole {
        let hinv = h.clone().lu().try_inverse()?;
        let a = &t * hinv * &jc;
        for (k, name) in frame_names.iter().enumerate() {
            rows.push(frame_plane(k));
            row_names.push(name.to_string());
            matrix_rows.push(a.row(k).iter().copied().collect());
        }
    } else {
        let g = &h * t.transpose();
        for i in 0..nc {
            let max = g.row(i).amax();
            let planes = (0..5)
                .filter(|&k| g[(i, k)].abs() > 1e-12 * max)
                .map(frame_plane);
            rows.push(plane_of(planes));
            row_names.push(map.equations[i].text.clone());
            matrix_rows.push(jc.row(i).iter().copied().collect());
        }
    }
    for (k, s) in map.problem.synergies.iter().enumerate() {
        let planes = s.residual.slots().into_iter().filter_map(|sl| match sl {
            Slot::Control { var, .. } => Some(control_plane(var)),
            _ => None,
        });
        rows.push(plane_of(planes));
        row_names.push(map.equations[nc + k].text.clone());
        matrix_rows.push(f_u.row(nc + k).iter().copied().collect());
    }
    let cols: Vec<Plane> = map
        .unknowns
        .iter()
        .map(|u| {
            map.problem
                .free
                .iter()
                .find(|c| map.control_index(**c) == Some(u.index))
                .map_or(Plane::Mixed, |c| control_plane(*c))
        })
        .collect();
    if rows.len() != f_u.nrows()
        || cols.len() != f_u.ncols()
        || rows.iter().chain(&cols).any(|p| *p == Plane::Mixed)
    {
        return None;
    }
    // Equilibrated rows: units and row scales do not decide what is small.
    let f_u = DMatrix::from_fn(rows.len(), cols.len(), |i, k| {
        let max = matrix_rows[i].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if max > 0.0 {
            matrix_rows[i][k] / max
        } else {
            0.0
        }
    });
    let f_u = &f_u;
    let col_names: Vec<String> = map.unknowns.iter().map(|u| u.name.clone()).collect();
    let pick = |planes: &[Plane], names: &[String], p: Plane| -> (Vec<usize>, Vec<String>) {
        let idx: Vec<usize> = (0..planes.len()).filter(|&i| planes[i] == p).collect();
        let named = idx.iter().map(|&i| names[i].clone()).collect();
        (idx, named)
    };
    let (rs, sagittal_rows) = pick(&rows, &row_names, Plane::Sagittal);
    let (rm, mediolateral_rows) = pick(&rows, &row_names, Plane::Mediolateral);
    let (cs, sagittal_columns) = pick(&cols, &col_names, Plane::Sagittal);
    let (cm, mediolateral_columns) = pick(&cols, &col_names, Plane::Mediolateral);
    let scale = f_u.amax();
    let block = |r: &[usize], c: &[usize]| -> DMatrix<f64> {
        DMatrix::from_fn(r.len(), c.len(), |i, j| f_u[(r[i], c[j])])
    };
    let size = |m: &DMatrix<f64>| {
        if scale > 0.0 && !m.is_empty() {
            m.amax() / scale
        } else {
            0.0
        }
    };
    let rank = |m: &DMatrix<f64>| -> usize {
        if m.is_empty() {
            return 0;
        }
        let sv = singular_values(m).unwrap_or_default();
        let top = sv.first().copied().unwrap_or(0.0);
        // Relative to the whole matrix, as condition 3 decides.
        sv.iter()
            .filter(|&&s| s > RANK_TOLERANCE * top.max(scale))
            .count()
    };
    let j_ms = size(&block(&rm, &cs));
    let j_sm = size(&block(&rs, &cm));
    let block_diagonal = j_ms <= SYMMETRY_TOLERANCE && j_sm <= SYMMETRY_TOLERANCE;
    let mm = block(&rm, &cm);
    let mediolateral_rank = rank(&mm);
    let sagittal_rank = rank(&block(&rs, &cs));
    let listed = |v: &[String]| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join(", ")
        }
    };
    let message = if block_diagonal {
        let why = if rm.len() > cm.len() {
            format!(
                ": a {}×{} block cannot have rank {} (Appendix B)",
                rm.len(),
                cm.len(),
                rm.len()
            )
        } else {
            String::new()
        };
        format!(
            "df/dU is block diagonal (eq. 26; |J_ms| = {j_ms:.1e}, |J_sm| = {j_sm:.1e} of its largest entry): the mediolateral rows {} against the mediolateral controls {}, {}×{} of rank {mediolateral_rank}{why}; the sagittal block is {}×{} of rank {sagittal_rank}",
            listed(&mediolateral_rows),
            listed(&mediolateral_columns),
            rm.len(),
            cm.len(),
            rs.len(),
            cs.len(),
        )
    } else {
        format!(
            "df/dU is not block diagonal: the off-diagonal blocks are |J_ms| = {j_ms:.1e}, |J_sm| = {j_sm:.1e} of its largest entry (no sagittal symmetry)"
        )
    };
    Some(Blocks {
        sagittal_rows,
        mediolateral_rows,
        sagittal_columns,
        mediolateral_columns,
        j_ms,
        j_sm,
        block_diagonal,
        mediolateral_rank,
        sagittal_rank,
        message,
    })
}
