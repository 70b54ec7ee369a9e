//! Every solution of a deadbeat law at one initial apex that the domain machinery reaches
//! (`slipc solve --all`). Equation (16) can have several solutions at an apex (Fig. 7's
//! second sheet); continuation along the straight path from the reference finds one. Here the
//! explorer of this module's parent walks small planes through the reference that contain the
//! target apex — spanned by the perturbation and a detour across it in each other apex
//! component — following folds to the other sheet, and every solution it reaches at the
//! target is polished by Newton there and re-checked at a finer integrator accuracy
//! (`deadbeat::law::finish`), so each printed solution meets the same bound as `solve`'s.
//!
//! Owns the choice of planes and the merging of what they find; it must not change how a
//! domain map is explored (it calls `explore` on a `SlipSlice` like `slipc domain` does).

use nalgebra::DVector;
use serde::Serialize;

use super::explore::{State, explore};
use super::{Axis, DomainError, ExploreConfig, Grid, Halt, Slice, SlipSlice};
use crate::deadbeat::law::{self, Solution, SolveFailure};
use crate::lower::TargetMap;
use crate::model::Apex;

/// How far the planes reach: both axes run from `-reach` to `reach` times the perturbation
/// (its size in the model's natural scales, `l` for positions and `sqrt(g l)` for speeds),
/// with `per_unit` grid points per perturbation, so that the target and the reference are grid
/// points. The other sheet of Fig. 7 is reached around its fold only through apexes a few
/// times further out than the target, hence the default reach of 4 (Fig. 7's slice is ±3.6
/// times the apex `x = 1, y = 0.5`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AllConfig {
    pub reach: usize,
    pub per_unit: usize,
}

impl Default for AllConfig {
    fn default() -> Self {
        AllConfig {
            reach: 4,
            per_unit: 4,
        }
    }
}

/// One solution at the target apex.
#[derive(Debug, Clone, Serialize)]
pub struct Found {
    /// Whether this is the solution `slipc solve` returns: the branch continued along the
    /// straight path from the reference.
    pub straight: bool,
    /// The paths that reached it (`straight`, `detour in yd`, ...).
    pub reached_by: Vec<String>,
    #[serde(flatten)]
    pub solution: Solution,
}

/// One plane explored.
#[derive(Debug, Clone, Serialize)]
pub struct PlaneReport {
    /// `detour in <component>`.
    pub path: String,
    /// Grid points of the plane in the law's domain, of all.
    pub in_domain: usize,
    pub points: usize,
    /// Solutions the plane has at the target.
    pub at_target: usize,
}

/// Every solution found at one apex.
#[derive(Debug, Clone, Serialize)]
pub struct AllSolutions {
    /// The straight branch first (when it solved), then the others by one-step distance.
    pub solutions: Vec<Found>,
    pub planes: Vec<PlaneReport>,
    /// Why the straight continuation failed, when it did (then no solution is `straight`);
    /// documents carry it as the error object of `crate::report`, which sits above this module.
    #[serde(skip)]
    pub straight_failure: Option<SolveFailure>,
}

/// Solutions whose scaled unknowns agree to this (with angles modulo whole turns) are one.
const SAME: f64 = 1e-6;

/// Every solution of `map`'s law at the initial apex `x0` that continuation reaches from the
/// reference: along the straight path, and across planes through the reference and `x0`.
pub fn all_solutions(
    map: &TargetMap,
    x0: &Apex<f64>,
    cfg: &AllConfig,
) -> Result<AllSolutions, DomainError> {
    let config = law::config(map);
    let mut found: Vec<Found> = Vec::new();
    let straight = law::solve(map, x0, &config);
    let straight_failure = match straight {
        Ok(s) => {
            found.push(Found {
                straight: true,
                reached_by: vec!["straight".into()],
                solution: s,
            });
            None
        }
        Err(e) => Some(e),
    };
    let reference = map.reference_apexes[0].to_array();
    let delta: Vec<f64> = x0
        .to_array()
        .iter()
        .zip(reference)
        .map(|(a, b)| a - b)
        .collect();
    let (l, g) = (map.slip.params.leg(), map.slip.params.gravity());
    let scales = [l, (g * l).sqrt(), l, (g * l).sqrt(), l];
    let size = delta
        .iter()
        .zip(scales)
        .map(|(d, s)| (d / s).powi(2))
        .sum::<f64>()
        .sqrt();
    let mut planes = Vec::new();
    if size > 0.0 && size.is_finite() {
        let names = Apex::<f64>::NAMES;
        let along: [f64; 5] = [delta[0], delta[1], delta[2], delta[3], delta[4]];
        let slice_probe = SlipSlice::new(map.clone(), [0, 1])?;
        let periods = slice_probe.periods();
        for b in 0..5 {
            // A detour along the perturbation itself spans no plane.
            let off: f64 = (0..5)
                .filter(|&k| k != b)
                .map(|k| (delta[k] / scales[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            if off == 0.0 {
                continue;
            }
            let mut across = [0.0; 5];
            across[b] = scales[b] * size;
            let path = format!("detour in {}", names[b]);
            let slice = SlipSlice::along(map.clone(), [along, across])?;
            let (r, k_) = (cfg.reach.max(1), cfg.per_unit.max(1));
            let (reach, points) = (r as f64, 2 * r * k_ + 1);
            let grid = Grid::new(
                [
                    Axis {
                        name: "s".into(),
                        index: 0,
                        from: -reach,
                        to: reach,
                    },
                    Axis {
                        name: "t".into(),
                        index: 1,
                        from: -reach,
                        to: reach,
                    },
                ],
                points,
                points,
                1,
            )?;
            let mut state = State::new(grid, vec![0]);
            let ecfg = ExploreConfig {
                tolerance: map.problem.solver.tolerance,
                ..ExploreConfig::default()
            };
            match explore(&slice, &mut state, &ecfg, &mut |_| Ok(())) {
                Ok(()) => {}
                // The reference cannot start the plane: nothing beyond the straight path.
                Err(Halt::Error(DomainError::Reference(_))) | Err(Halt::Stopped) => continue,
                Err(Halt::Error(e)) => return Err(e),
            }
            let mut in_domain: Vec<(usize, usize)> =
                state.nodes.iter().map(|k| (k.i, k.j)).collect();
            in_domain.sort_unstable();
            in_domain.dedup();
            let mut at_target = 0;
            for node in state
                .nodes
                .iter()
                .filter(|k| k.i == (r + 1) * k_ && k.j == r * k_)
            {
                at_target += 1;
                let u = DVector::from_vec(node.u.clone());
                if let Some(f) = found
                    .iter_mut()
                    .find(|f| same(&f.solution.unknowns, &u, &periods))
                {
                    if !f.reached_by.contains(&path) {
                        f.reached_by.push(path.clone());
                    }
                    continue;
                }
                // Polished by Newton at the target and re-checked like `solve`'s answer.
                let p = map.parameters(x0);
                if let Ok(s) = law::solve_from(map, &p, &u, x0, &config)
                    && !found
                        .iter()
                        .any(|f| same(&f.solution.unknowns, &s.unknowns, &periods))
                {
                    found.push(Found {
                        straight: false,
                        reached_by: vec![path.clone()],
                        solution: s,
                    });
                }
            }
            planes.push(PlaneReport {
                path,
                in_domain: in_domain.len(),
                points: state.grid.nx * state.grid.ny,
                at_target,
            });
        }
    }
    found.sort_by(|a, b| {
        b.straight.cmp(&a.straight).then(
            a.solution
                .one_step_distance
                .total_cmp(&b.solution.one_step_distance),
        )
    });
    Ok(AllSolutions {
        solutions: found,
        planes,
        straight_failure,
    })
}

/// Whether two solutions are the same (scaled unknowns; angles modulo their period).
fn same(a: &DVector<f64>, b: &DVector<f64>, periods: &[Option<f64>]) -> bool {
    a.len() == b.len()
        && a.iter().zip(b.iter()).enumerate().all(|(k, (x, y))| {
            let d = x - y;
            let d = match periods.get(k).copied().flatten() {
                Some(p) => d - p * (d / p).round(),
                None => d,
            };
            d.abs() <= SAME * (1.0 + x.abs().max(y.abs()))
        })
}
