//! Robustness under perturbations that keep coming: R closed-loop runs, each with a Gaussian
//! apex perturbation drawn at every apex, summarised per policy by the fraction of runs that
//! stay inside the law's domain for all K steps and the distribution of the distance to the
//! reference.
//!
//! Owns the random draws and the statistics. Each run has its own ChaCha8 stream, seeded from
//! `(seed, run index)`, and results are gathered in run order, so the numbers are the same
//! for a given seed whatever the thread count. The draws of apex `j` of run `r` do not depend
//! on the policy (common random numbers: policies are compared on the same disturbances). It
//! must not print or draw progress itself: callers pass an observer. On a random terrain
//! (`StudyTerrain::Drawn`) each run also has its own profile, stream `r` of the terrain's
//! seed, so the same runs meet the same grounds under every policy.

use std::collections::BTreeMap;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::Serialize;

use super::terrain::RandomTerrain;
use super::{Disturbance, Policy, SimError, Simulator};
use crate::deadbeat::law::Perturbation;
use crate::model::Apex;

/// Standard deviations of the apex perturbation drawn at every apex, per component
/// `(x, xd, y, yd, z)` in m and m/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Noise(pub [f64; 5]);

impl Noise {
    /// `SIGMA` for all five components, or `name=sigma,…` (others 0), e.g. `y=0.01,xd=0.005`.
    pub fn parse(text: &str) -> Result<Noise, String> {
        // One bare number is every component's sigma (m and m/s alike, so no unit).
        let sigma = match text.trim().parse::<f64>() {
            Ok(s) => [s; 5],
            Err(_) => Perturbation::parse(text)?.0,
        };
        if sigma.iter().any(|s| !(s.is_finite() && *s >= 0.0)) {
            return Err(format!(
                "`{text}`: standard deviations must be finite and >= 0"
            ));
        }
        Ok(Noise(sigma))
    }
}

/// A robustness study.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyConfig {
    pub steps: usize,
    pub runs: usize,
    pub seed: u64,
    pub noise: Noise,
    /// Deterministic perturbations added on top of the noise.
    pub initial: Perturbation,
    pub disturbances: Vec<Disturbance>,
    /// The ground of the runs (docs/terrain.md); `None`: the simulator's own.
    pub terrain: Option<StudyTerrain>,
}

/// The ground a study's runs step on, which the controller sees as in one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StudyTerrain {
    /// Every run on the same profile (one height per step, past its end its last).
    Profile { heights: Vec<f64> },
    /// Each run on its own draw of the random profile: run `r` on stream `r` of its seed
    /// ([`RandomTerrain::heights_of_run`]), independent of the noise's draws.
    Drawn {
        #[serde(flatten)]
        terrain: RandomTerrain,
    },
}

/// Mean and quantiles (nearest rank) of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Summary {
    pub count: usize,
    pub mean: f64,
    pub q50: f64,
    pub q90: f64,
    pub q99: f64,
    pub max: f64,
}

impl Summary {
    /// `None` for an empty sample. Non-finite values are not expected (distances of apexes
    /// that were reached) and are left out.
    pub fn of(values: &[f64]) -> Option<Summary> {
        let mut v: Vec<f64> = values.iter().copied().filter(|d| d.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let q = |p: f64| v[((p * n as f64).ceil() as usize).clamp(1, n) - 1];
        Some(Summary {
            count: n,
            mean: v.iter().sum::<f64>() / n as f64,
            q50: q(0.5),
            q90: q(0.9),
            q99: q(0.99),
            max: v[n - 1],
        })
    }
}

/// One run of a study, reduced to what the statistics need.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunOutcome {
    /// Steps taken before the run ended.
    pub steps: usize,
    pub completed: bool,
    /// The stop code when it ended early.
    pub code: Option<String>,
    /// The distance of every apex reached to its reference.
    pub distances: Vec<f64>,
    /// The same in the problem's criteria.
    pub criteria_distances: Vec<f64>,
}

/// The study's result for one policy.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PolicyStudy {
    pub policy: Policy,
    pub runs: usize,
    /// Runs that stayed inside the law's domain for all K steps.
    pub completed: usize,
    pub fraction_completed: f64,
    /// Mean number of steps taken.
    pub mean_steps: f64,
    /// Distances of every apex reached, over all runs.
    pub distance: Option<Summary>,
    /// Distances of the last apex of the runs that completed.
    pub final_distance: Option<Summary>,
    /// Distances of every apex reached in the problem's criteria, `‖h(x_j) - h(x*_j)‖`.
    pub criteria_distance: Option<Summary>,
    /// The same for the last apex of the runs that completed.
    pub final_criteria_distance: Option<Summary>,
    /// How the other runs ended: stop code → count.
    pub failures: BTreeMap<String, usize>,
    #[serde(skip)]
    pub outcomes: Vec<RunOutcome>,
}

/// The generator of run `run`: its own stream of the seed, independent of scheduling.
pub fn rng(seed: u64, run: usize) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(run as u64);
    r
}

/// R runs of `policy` in parallel (rayon, in the current thread pool); `progress` is called
/// once per finished run.
pub fn study(
    sim: &Simulator,
    config: &StudyConfig,
    policy: Policy,
    progress: &(dyn Fn() + Sync),
) -> Result<PolicyStudy, SimError> {
    let k = config.steps;
    let fixed = sim.deltas(k, &config.initial, &config.disturbances)?;
    let sigma = config.noise.0;
    let outcomes: Vec<RunOutcome> = (0..config.runs)
        .into_par_iter()
        .map(|r| {
            let on_ground;
            let sim = match &config.terrain {
                None => sim,
                Some(t) => {
                    let heights = match t {
                        StudyTerrain::Profile { heights } => heights.clone(),
                        StudyTerrain::Drawn { terrain } => terrain.heights_of_run(k, r),
                    };
                    on_ground = sim.clone().with_terrain(heights);
                    &on_ground
                }
            };
            let mut g = rng(config.seed, r);
            let mut delta = |j: usize| -> [f64; 5] {
                std::array::from_fn(|i| {
                    let e: f64 = StandardNormal.sample(&mut g);
                    fixed[j][i] + sigma[i] * e
                })
            };
            let run = sim.run_with(policy, k, &mut delta);
            progress();
            RunOutcome {
                steps: run.steps.len(),
                completed: run.completed,
                code: run.stopped.as_ref().map(|s| s.reason.code()),
                distances: run.steps.iter().map(|s| s.distance).collect(),
                // An apex where a criterion is not finite has no criteria distance.
                criteria_distances: run
                    .steps
                    .iter()
                    .filter_map(|s| s.criteria_distance)
                    .collect(),
            }
        })
        .collect();
    Ok(summarise(policy, outcomes))
}

pub(super) fn summarise(policy: Policy, outcomes: Vec<RunOutcome>) -> PolicyStudy {
    let runs = outcomes.len();
    let completed = outcomes.iter().filter(|o| o.completed).count();
    let all = |d: fn(&RunOutcome) -> &Vec<f64>| -> Vec<f64> {
        outcomes.iter().flat_map(|o| d(o).iter().copied()).collect()
    };
    let last = |d: fn(&RunOutcome) -> &Vec<f64>| -> Vec<f64> {
        outcomes
            .iter()
            .filter(|o| o.completed)
            .filter_map(|o| d(o).last().copied())
            .collect()
    };
    let mut failures = BTreeMap::new();
    for code in outcomes.iter().filter_map(|o| o.code.clone()) {
        *failures.entry(code).or_insert(0) += 1;
    }
    let per = |v: f64| if runs == 0 { 0.0 } else { v / runs as f64 };
    PolicyStudy {
        policy,
        runs,
        completed,
        fraction_completed: per(completed as f64),
        mean_steps: per(outcomes.iter().map(|o| o.steps as f64).sum()),
        distance: Summary::of(&all(|o| &o.distances)),
        final_distance: Summary::of(&last(|o| &o.distances)),
        criteria_distance: Summary::of(&all(|o| &o.criteria_distances)),
        final_criteria_distance: Summary::of(&last(|o| &o.criteria_distances)),
        failures,
        outcomes,
    }
}

/// Deltas as an apex, for reports.
pub fn as_apex(sigma: &Noise) -> Apex<f64> {
    Apex::from_array(sigma.0)
}
