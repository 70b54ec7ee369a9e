//! `slipc solve` (and Python's `Problem.solve`): the deadbeat controls for a perturbation of
//! the reference apex (§2.5) on the straight path from the reference, with the gains
//! `dU/dx0` at the solution when asked. `solve --all` is [`super::solve_all`].
//!
//! Owns the document (`SolveDocument` with `gains` beside it) and the failure of a solve that
//! does not converge (the law's, exit 1). It must not render text.

use serde_json::Value;

use super::files::FileOut;
use super::gains::{self, GainsWanted};
use super::spec::Loaded;
use crate::deadbeat::gains::{Gains, GainsAt, GainsError};
use crate::deadbeat::law::{self, Perturbation, Solution, SolveDocument};
use crate::lower::TargetMap;
use crate::report::Failure;

/// What `solve` found.
#[derive(Debug)]
pub struct Solved {
    pub perturbation: Perturbation,
    pub solution: Solution,
    pub gains: Option<Result<Gains, GainsError>>,
    /// The `--json` document.
    pub document: Value,
    pub files: Vec<FileOut>,
}

impl Solved {
    /// The typed document (for rendering), borrowing the map.
    pub fn report<'a>(&'a self, map: &'a TargetMap) -> SolveDocument<'a> {
        SolveDocument::straight(map, &self.perturbation, &self.solution)
    }
}

/// Solve `map` (a problem of `l`) at the reference apex plus `perturbation` (within the
/// limits already: `values::perturbation`).
pub fn solve(
    l: &Loaded,
    map: &TargetMap,
    perturbation: Perturbation,
    wanted: GainsWanted<'_>,
) -> Result<Solved, Failure> {
    let x0 = perturbation.apply(&map.reference_apexes[0]);
    let solution = law::solve(map, &x0, &law::config(map))
        .map_err(|e| Failure::law(&e, Some(&perturbation)))?;
    let gains = wanted
        .any()
        .then(|| crate::deadbeat::gains::gains(map, &x0, &solution.unknowns, GainsAt::Solution));
    let mut document = l.document(&SolveDocument::straight(map, &perturbation, &solution));
    let mut files = Vec::new();
    if let Some(g) = &gains {
        gains::insert(&mut document, g);
        if let Some(path) = wanted.csv {
            files.push(gains::csv(path, g)?);
        }
    }
    Ok(Solved {
        perturbation,
        solution,
        gains,
        document,
        files,
    })
}
