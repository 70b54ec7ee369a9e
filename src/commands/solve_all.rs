//! `slipc solve --all` (and Python's `Problem.solve_all`): the request's limit on the starts
//! and its ground heights (the map put on them, a height beyond the horizon refused), the search
//! of `domain::solutions` and its document, with the straight path's failure as the error
//! object every command uses.

use serde::Serialize;

use crate::deadbeat::law::Perturbation;
use crate::diag::ErrorObject;
use crate::domain::solutions::{
    AllConfig, AllSolutions, MAX_STARTS, all_solutions, reference_sheets,
};
use crate::lower::TargetMap;
use crate::model::Apex;
use crate::report::Failure;

/// What `solve --all` is asked.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AllRequest {
    pub perturbation: Perturbation,
    /// The ground heights of the horizon's first steps (`ground[j]`, docs/terrain.md; within
    /// the limits already: `values::perturbation_on_ground`); empty: the reference's flat
    /// ground.
    pub ground: Vec<f64>,
    /// Seeded starts of the search (`--starts`); the default's where `None`.
    pub starts: Option<usize>,
}

/// The document of `solve --all --json`.
#[derive(Debug, Serialize)]
pub struct AllReport {
    pub problem: String,
    pub perturbation: Apex<f64>,
    /// The ground height of every step of the horizon (m) where the request gives any, as in
    /// `solve`'s document; absent on the reference's flat ground.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub ground: Vec<f64>,
    pub initial: Apex<f64>,
    #[serde(flatten)]
    pub all: AllSolutions,
    /// Why the straight path failed, when it did, as the error object of every command.
    pub straight_error: Option<ErrorObject>,
    pub reference_apexes: Vec<Apex<f64>>,
}

/// Every solution found at the reference apex plus the request's perturbation (its deltas
/// already within the limits: `values::perturbation`), on its ground heights: the search runs
/// on the map on that ground (its paths from the reference's solutions in apex and heights
/// together) and names each solution by its path back to the reference on flat ground. Starts
/// beyond [`MAX_STARTS`] and a height beyond the horizon are usage failures (exit 2); no
/// solution at all is the straight path's failure (exit 1).
pub fn solve_all(map: &TargetMap, request: &AllRequest) -> Result<AllReport, Failure> {
    let on;
    let map = if request.ground.is_empty() {
        map
    } else {
        on = super::solve::on_ground(map, "--perturb", &request.ground)?;
        &on
    };
    let mut cfg = AllConfig::default();
    if let Some(n) = request.starts {
        if n > MAX_STARTS {
            return Err(Failure::argument(format!(
                "--starts {n} is beyond the limit of {MAX_STARTS}"
            )));
        }
        cfg.starts = n;
    }
    let p = &request.perturbation;
    let x0 = p.apply(&map.reference_apexes[0]);
    let sheets = reference_sheets(map);
    let found = all_solutions(map, &x0, &sheets, &[], &cfg);
    if found.solutions.is_empty() {
        return Err(found.straight_failure.as_ref().map_or_else(
            || {
                Failure::coded(
                    "solve.no_convergence",
                    "no solution was found at this apex",
                    1,
                )
            },
            |e| Failure::law(e, Some(p)),
        ));
    }
    Ok(AllReport {
        problem: map.problem.name.clone(),
        perturbation: Apex::from_array(p.0),
        ground: if request.ground.is_empty() {
            Vec::new()
        } else {
            map.ground().to_vec()
        },
        initial: x0,
        straight_error: found
            .straight_failure
            .as_ref()
            .map(|e| Failure::law(e, Some(p)).object()),
        all: found,
        reference_apexes: map.reference_apexes.clone(),
    })
}
