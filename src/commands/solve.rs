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
    /// The map on the perturbation's ground heights (the lowered map itself on flat ground).
    pub map: TargetMap,
    pub solution: Solution,
    pub gains: Option<Result<Gains, GainsError>>,
    /// The `--json` document.
    pub document: Value,
    pub files: Vec<FileOut>,
}

impl Solved {
    /// The typed document (for rendering).
    pub fn report(&self) -> SolveDocument<'_> {
        SolveDocument::straight(&self.map, &self.perturbation, &self.solution)
    }
}

/// `map` on the ground heights `ground` of its first steps (docs/terrain.md): a usage
/// failure where they name a step beyond the horizon.
pub fn on_ground(map: &TargetMap, flag: &str, ground: &[f64]) -> Result<TargetMap, Failure> {
    if ground.len() > map.horizon {
        return Err(super::values::beyond_horizon(
            flag,
            ground.len() - 1,
            &map.problem.name,
            map.horizon,
        ));
    }
    map.on_ground(ground)
        .map_err(|e| Failure::argument(format!("{flag}: {e}")))
}

/// Solve `map` (a problem of `l`) at the reference apex plus `perturbation` on the ground
/// heights `ground` of its first steps (within the limits already:
/// `values::perturbation_on_ground`; none: the reference's flat ground).
pub fn solve(
    l: &Loaded,
    map: &TargetMap,
    perturbation: Perturbation,
    ground: &[f64],
    wanted: GainsWanted<'_>,
) -> Result<Solved, Failure> {
    let map = &on_ground(map, "perturb", ground)?;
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
        map: map.clone(),
        solution,
        gains,
        document,
        files,
    })
}
