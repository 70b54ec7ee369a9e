//! Synergies fitted to data (the paper's Discussion: deadbeat controllers "can be described
//! by a parametrized family of control synergies and correction criteria, which can
//! themselves be directly fitted to data"): `slipc fit SPEC DATA`.
//!
//! Owns the inverse problem: observations (`data`), one law's predictions with their exact
//! parameter sensitivities (`predict`), the damped Gauss–Newton loop (`lm`), the fit report
//! and model comparison (`report`), synthetic data (`synth`). It must not render (the CLI
//! does) nor touch the stance integration: parameters enter only synergies and criteria,
//! through the lowered target map. Written once over [`FitMap`]: a problem on the built-in
//! SLIP and one on a declared model are fitted by the same code.

pub mod data;
pub mod lm;
pub mod map;
pub mod predict;
pub mod report;
pub mod synth;

pub use data::{Columns, DataError, Observation, Observations, Quantity};
pub use map::FitMap;
pub use report::{FitOptions, FitReport, fit};

use rayon::prelude::*;

/// Every initial section must lie in the gait's domain of sections: on the built-in SLIP a
/// flight apex above the ground, `z > 0`, from which some touchdown angle reaches the
/// ground (else the row is a data error, not an outcome of the fit); on a declared model
/// whatever its map refuses before any law is solved ([`FitMap::outside_domain`]). Whether
/// the law exists there is the fit's to report. Located at the coordinate's column.
pub fn check_domain<M: FitMap>(
    map: &M,
    obs: &Observations<M::Row>,
    file: &str,
) -> Result<(), DataError> {
    let bad: Vec<Option<(usize, String)>> = obs
        .rows
        .par_iter()
        .map(|r| map.outside_domain(&r.x0))
        .collect();
    match obs
        .rows
        .iter()
        .zip(bad)
        .find_map(|(r, b)| b.map(|b| (r, b)))
    {
        None => Ok(()),
        Some((r, (i, message))) => Err(DataError {
            file: file.to_string(),
            line: r.line,
            column: obs.start_columns.get(i).copied().unwrap_or(1),
            text: r
                .x0
                .as_ref()
                .get(i)
                .map_or(String::new(), |v| format!("{v}")),
            message,
        }),
    }
}
