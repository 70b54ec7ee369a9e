//! Synergies fitted to data (the paper's Discussion: deadbeat controllers "can be described
//! by a parametrized family of control synergies and correction criteria, which can
//! themselves be directly fitted to data"): `slipc fit SPEC DATA`.
//!
//! Owns the inverse problem: observations (`data`), one law's predictions with their exact
//! parameter sensitivities (`predict`), the damped Gauss–Newton loop (`lm`), the fit report
//! and model comparison (`report`), synthetic data (`synth`). It must not render (the CLI
//! does) nor touch the stance integration: parameters enter only synergies and criteria,
//! through the lowered target map.

pub mod data;
pub mod lm;
pub mod predict;
pub mod report;
pub mod synth;

pub use data::{DataError, Observation, Observations, Quantity};
pub use report::{FitOptions, FitReport, fit};

use rayon::prelude::*;

use crate::lower::TargetMap;
use crate::model::Apex;

/// Every initial apex must lie in the gait's domain of apexes: a flight apex above the
/// ground, `z > 0`, from which some touchdown angle reaches the ground (else the row is a
/// data error, not an outcome of the fit). Whether the law exists there is the
/// fit's to report. Located at the row's `z` column.
pub fn check_domain(_map: &TargetMap, obs: &Observations, file: &str) -> Result<(), DataError> {
    let bad: Vec<Option<String>> = obs
        .rows
        .par_iter()
        .map(|r| {
            let x = Apex::from_array(r.x0);
            if !(x.z > 0.0) {
                Some("an apex must lie above the ground (z > 0)".to_string())
            } else {
                None
            }
        })
        .collect();
    match obs
        .rows
        .iter()
        .zip(bad)
        .find_map(|(r, b)| b.map(|b| (r, b)))
    {
        None => Ok(()),
        Some((r, reason)) => Err(DataError {
            file: file.to_string(),
            line: r.line,
            column: obs.start_columns[4],
            text: format!("{}", r.x0[4]),
            message: format!(
                "the initial apex (x, xd, y, yd, z) = ({}, {}, {}, {}, {}) is outside the gait's domain: {reason}",
                r.x0[0], r.x0[1], r.x0[2], r.x0[3], r.x0[4]
            ),
        }),
    }
}
