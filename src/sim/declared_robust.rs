//! Robustness of a declared model's deadbeat law under perturbations that keep coming (the
//! declared form of [`super::robust`]): R closed-loop runs of [`super::declared::run`], each
//! with a Gaussian perturbation of every section coordinate drawn at every section, summarised
//! per policy as the built-in study is (the fraction of runs that took every step, the
//! distances to the gait's own sections and in the criteria).
//!
//! Owns the draws: run `r` has its own ChaCha8 stream of the seed ([`super::robust::rng`]),
//! drawing the sections in order and the coordinates in the model's order, so the numbers are
//! the same for a seed whatever the thread count, and the policies are compared on the same
//! draws. On terrain (a model that reads `ground`) every run has the study's ground: one
//! profile, or run `r` on stream `r` of a random profile's seed, as the built-in study's
//! ([`robust::StudyTerrain`]). It must not plan or step (that is `declared::run`) nor print.

use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::Serialize;

use super::declared::{self, DeclaredDisturbance, DeclaredRunConfig};
use super::robust::{self, PolicyStudy, RunOutcome};
use super::{Policy, SimError};
use crate::lower::declared::DeclaredMap;

/// A robustness study of a declared law.
#[derive(Debug, Clone, PartialEq)]
pub struct DeclaredStudyConfig {
    pub steps: usize,
    pub runs: usize,
    pub seed: u64,
    /// Standard deviations per section coordinate (SI, the model's order).
    pub noise: Vec<f64>,
    /// Deterministic perturbations added on top of the noise.
    pub initial: Vec<f64>,
    pub disturbances: Vec<DeclaredDisturbance>,
    /// The runs' ground; `None`: the reference's flat ground.
    pub terrain: Option<robust::StudyTerrain>,
}

/// The study's document: its request and one result per policy.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeclaredStudyReport {
    pub problem: String,
    pub model: String,
    /// The section coordinates, the order of `noise` and `initial`.
    pub coordinate_names: Vec<String>,
    pub steps: usize,
    pub runs: usize,
    pub seed: u64,
    pub noise: Vec<f64>,
    pub initial: Vec<f64>,
    pub disturbances: Vec<DeclaredDisturbance>,
    /// The runs' ground, absent on flat ground.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub terrain: Option<robust::StudyTerrain>,
    pub policies: Vec<PolicyStudy>,
}

/// The run `r` of the study: the initial perturbation and every disturbance with the noise
/// of its section added (sections `0..=steps`, each coordinate in order).
fn run_config(config: &DeclaredStudyConfig, policy: Policy, r: usize) -> DeclaredRunConfig {
    let mut g = robust::rng(config.seed, r);
    let mut draw = || -> Vec<f64> {
        config
            .noise
            .iter()
            .map(|s| {
                let e: f64 = StandardNormal.sample(&mut g);
                s * e
            })
            .collect()
    };
    let initial = config
        .initial
        .iter()
        .zip(draw())
        .map(|(a, b)| a + b)
        .collect();
    let mut disturbances = config.disturbances.clone();
    disturbances.extend((1..=config.steps).map(|step| DeclaredDisturbance {
        step,
        delta: draw(),
    }));
    DeclaredRunConfig {
        steps: config.steps,
        policy,
        initial,
        disturbances,
        ground: match &config.terrain {
            None => Vec::new(),
            Some(robust::StudyTerrain::Profile { heights }) => heights.clone(),
            // Independent of the noise's draws: the terrain's own seed, stream `r`.
            Some(robust::StudyTerrain::Drawn { terrain }) => {
                terrain.heights_of_run(config.steps, r)
            }
        },
    }
}

/// R runs of `policy` in parallel (rayon, in the current thread pool); `progress` is called
/// once per finished run.
pub fn study(
    map: &DeclaredMap,
    config: &DeclaredStudyConfig,
    policy: Policy,
    progress: &(dyn Fn() + Sync),
) -> Result<PolicyStudy, SimError> {
    let outcomes = (0..config.runs)
        .into_par_iter()
        .map(|r| {
            let run = declared::run(map, &run_config(config, policy, r))?;
            progress();
            Ok(RunOutcome {
                steps: run.steps.len(),
                completed: run.completed,
                code: run.stopped.as_ref().map(|s| s.reason.code()),
                distances: run.steps.iter().map(|s| s.distance).collect(),
                criteria_distances: run
                    .steps
                    .iter()
                    .filter_map(|s| s.criteria_distance)
                    .collect(),
            })
        })
        .collect::<Result<Vec<_>, SimError>>()?;
    Ok(robust::summarise(policy, outcomes))
}

/// The study of `config` on `map` under each of `policies` in turn; `policy` is told each
/// policy as its runs start, `progress` once per finished run.
pub fn studies(
    map: &DeclaredMap,
    config: &DeclaredStudyConfig,
    policies: &[Policy],
    policy: &mut dyn FnMut(Policy),
    progress: &(dyn Fn() + Sync),
) -> Result<DeclaredStudyReport, SimError> {
    let mut results = Vec::new();
    for &p in policies {
        policy(p);
        results.push(study(map, config, p, progress)?);
    }
    Ok(DeclaredStudyReport {
        problem: map.problem.name.clone(),
        model: map.model().name.clone(),
        coordinate_names: map
            .coordinate_names()
            .iter()
            .map(|s| s.to_string())
            .collect(),
        steps: config.steps,
        runs: config.runs,
        seed: config.seed,
        noise: config.noise.clone(),
        initial: config.initial.clone(),
        disturbances: config.disturbances.clone(),
        terrain: config.terrain.clone(),
        policies: results,
    })
}
