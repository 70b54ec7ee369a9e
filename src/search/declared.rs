//! The synergy search on a problem of a declared hybrid model (docs/models.md,
//! docs/synergies.md): each candidate of the problem's `family { … }` over the model's
//! controls lowered as if written in `synergies` (the gait and reference are the problem's,
//! solved once), checked against the three conditions with the blame in the declared names,
//! its one-step expressibility and greediness decided from the synergies alone
//! (`properties::decide_schedules`, the same test as for the SLIP), and its law's domain mapped
//! on a slice of the model's section coordinates by the explorer `slipc domain` runs.
//!
//! Owns what differs from the built-in SLIP's candidate: the energy property is not defined
//! (it is the SLIP's `kc[j] = kd[j]` after the first step), and the verifications of
//! Appendix C on the law are not made (they are solves at the SLIP's apex perturbations);
//! both are reported as absent, never as "no". The robustness of a law is the declared
//! study's (`sim::declared_robust`, first-step policy), its noise in the model's section
//! coordinates. It must not rank, print or merge (`super`).

use super::{Candidate, SearchConfig, blank, conditions, explored, measure_domain, properties};
use crate::check::family::Family;
use crate::deadbeat;
use crate::domain::declared::DeclaredSlice;
use crate::domain::{self, ExploreConfig, Grid, Identity};
use crate::lower::declared::DeclaredMap;
use crate::sim::Policy;
use crate::sim::declared_robust::{self, DeclaredStudyConfig};

/// Evaluate candidate `k` of `base`'s family.
pub fn evaluate(base: &DeclaredMap, family: &Family, k: usize, cfg: &SearchConfig) -> Candidate {
    let (mut c, all) = blank(&base.problem.synergies, family, k);
    c.energy_first_step = None;
    c.properties.energy_first_step = None;
    let map = match base.with_synergies(all) {
        Ok(m) => m,
        Err(e) => {
            c.error = Some(e.to_string());
            return c;
        }
    };
    let check = deadbeat::declared::check(&map);
    conditions(&mut c, &check);
    let (expressible, greedy, _) = properties::decide_schedules(&map);
    c.one_step_expressible = expressible;
    c.greedy = greedy;
    c.properties.one_step_expressible = expressible;
    c.properties.greedy = greedy;
    if !check.holds {
        return c;
    }
    if let Some(d) = &cfg.domain
        && let Ok(r) = domain_report(&map, &d.grid)
    {
        measure_domain(&mut c, &r, &d.grid);
        // The law's Newton work is the map's: no verification solves are made here.
        c.newton_median = c.domain_newton_per_solution;
    }
    if let Some(rs) = &cfg.robust {
        let study = DeclaredStudyConfig {
            steps: rs.steps,
            runs: rs.runs,
            seed: rs.seed,
            noise: rs.noise.clone(),
            initial: vec![0.0; map.model().dim()],
            disturbances: Vec::new(),
            terrain: None,
        };
        if let Ok(st) = declared_robust::study(&map, &study, Policy::FirstStep, &|| {}) {
            c.robustness = Some(st.fraction_completed);
        }
    }
    c
}

/// The domain of `map`'s law on the slice, by the explorer `slipc domain` runs on a declared
/// problem, with the same settings (the problem's tolerance, one stripe): its report.
pub fn domain_report(
    map: &DeclaredMap,
    grid: &Grid,
) -> Result<domain::output::Report, domain::DomainError> {
    let cfg = ExploreConfig {
        tolerance: map.problem.solver.tolerance,
        ..ExploreConfig::default()
    };
    let m = map.model();
    let identity = Identity {
        fingerprint: String::new(),
        problem: map.problem.name.clone(),
        control_names: m.control_names().iter().map(|s| s.to_string()).collect(),
        steps: map.horizon,
        axis_units: grid
            .axes
            .iter()
            .map(|a| m.vars[m.coords[a.index]].unit.clone())
            .collect(),
        control_units: m.control_units(),
    };
    let slice = DeclaredSlice::new(map.clone(), [grid.axes[0].index, grid.axes[1].index])?;
    explored(&slice, grid, &cfg, &identity)
}
