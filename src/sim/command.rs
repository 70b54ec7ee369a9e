//! `slipc simulate` as library calls, so that the command line and the Python package run the
//! same code: one closed-loop run with what its outputs are made of ([`simulate`]: the run, its
//! dense samples, its step CSV, its figure and its report), or a robustness study under the
//! policies asked for ([`study`]: the study's report).
//!
//! Owns the choices the command makes between the parts of `sim` (the policy of a run or of a
//! study when none is named, the figure's default title, the actuation columns of the CSV) and
//! the assembly of the reports. It must not parse arguments, print, write files (the caller
//! writes the bytes and figures it is handed) or tell failures: the reason a run stopped
//! becomes the failure contract's error object in `crate::report`, above this module, and the
//! caller hands it in.

use thiserror::Error;

use super::figure::{Figure, FigureError};
use super::report::{self, Report, StudyReport, describe};
use super::robust::{self, StudyConfig};
use super::trajectory::{self, Sample};
use super::{Policy, Run, RunConfig, SimError, Simulator};
use crate::diag::ErrorObject;
use crate::lower::TargetMap;
use crate::model::{Apex, DomainError};

/// The policy of one run: the one named, else first-step.
pub fn run_policy(named: Option<Policy>) -> Policy {
    match named {
        Some(Policy::Schedule) => Policy::Schedule,
        _ => Policy::FirstStep,
    }
}

/// The policies a robustness study compares, in order: the one named, else both.
pub fn study_policies(named: Option<Policy>) -> Vec<Policy> {
    match named {
        Some(p) => vec![p],
        None => vec![Policy::FirstStep, Policy::Schedule],
    }
}

/// Why [`simulate`] has nothing to show.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimulateError {
    /// The simulator could not be prepared or the run was asked for what it cannot do.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A step of the run, re-sampled densely for the trajectory, left the domain.
    #[error("re-sampling a step for the trajectory left the domain: {0}")]
    Trajectory(DomainError),
}

/// One closed-loop run on a problem's map, with what its outputs are made of.
#[derive(Debug, Clone)]
pub struct Simulated<'m> {
    pub map: &'m TargetMap,
    pub sim: Simulator,
    pub config: RunConfig,
    pub run: Run,
    /// The dense trajectory's samples when asked for, else none.
    pub samples: Vec<Sample>,
}

/// Run `config` on `sim`, prepared on `map` for at least `config.steps` steps; with `dense`,
/// also re-sample the run's steps densely (for the trajectory CSV and the `trajectory` of the
/// report).
pub fn simulate(
    map: &TargetMap,
    sim: Simulator,
    config: RunConfig,
    dense: bool,
) -> Result<Simulated<'_>, SimulateError> {
    let run = sim.run(&config)?;
    let samples = if dense {
        trajectory::samples(&sim, &run).map_err(SimulateError::Trajectory)?
    } else {
        Vec::new()
    };
    Ok(Simulated {
        map,
        sim,
        config,
        run,
        samples,
    })
}

impl<'m> Simulated<'m> {
    /// One CSV row per step, the actuation's controls (if any) as last columns.
    pub fn steps_csv(&self) -> Result<Vec<u8>, csv::Error> {
        let names = self.map.control_names();
        report::steps_csv(&self.run, &names[4..])
    }

    /// The dense samples as CSV, one row per sample.
    pub fn trajectory_csv(&self) -> Result<Vec<u8>, csv::Error> {
        trajectory::csv_bytes(&self.samples)
    }

    /// The figure's default title: problem, policy and initial perturbation.
    pub fn title(&self) -> String {
        format!(
            "{}: {} policy, {}",
            self.map.problem.name,
            self.config.policy.name(),
            describe(&self.config.initial.0)
        )
    }

    /// The run's trajectory figure under `title`, for the caller to write.
    pub fn figure(&self, title: &str) -> Result<Figure, FigureError> {
        Figure::of_run(&self.sim, &self.run, title)
    }

    /// The run's report; `stop` is the reason it stopped early as the failure contract's error
    /// object (`crate::report::Failure::stop`), `trajectory` adds the dense samples.
    pub fn report(&self, stop: Option<ErrorObject>, trajectory: bool) -> Report<'_> {
        Report::new(
            self.map,
            &self.run,
            &self.config,
            stop,
            trajectory.then_some(&self.samples[..]),
        )
    }
}

/// A robustness study of `config` on `sim` (prepared on `map`) under each of `policies` in
/// turn; `policy` is told each policy as its runs start, `progress` once per finished run.
pub fn study<'a>(
    map: &'a TargetMap,
    sim: &Simulator,
    config: &'a StudyConfig,
    policies: &[Policy],
    policy: &mut dyn FnMut(Policy),
    progress: &(dyn Fn() + Sync),
) -> Result<StudyReport<'a>, SimError> {
    let mut results = Vec::new();
    for &p in policies {
        policy(p);
        results.push(robust::study(sim, config, p, progress)?);
    }
    Ok(StudyReport {
        problem: &map.problem.name,
        steps: config.steps,
        runs: config.runs,
        seed: config.seed,
        noise: robust::as_apex(&config.noise),
        initial: Apex::from_array(config.initial.0),
        disturbances: &config.disturbances,
        terrain: config.terrain.as_ref(),
        policies: results,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run plans at every apex unless told otherwise; a study compares both policies, on the
    /// same draws, unless one is named.
    #[test]
    fn the_policies_when_none_is_named() {
        assert_eq!(run_policy(None), Policy::FirstStep);
        assert_eq!(run_policy(Some(Policy::Schedule)), Policy::Schedule);
        assert_eq!(
            study_policies(None),
            vec![Policy::FirstStep, Policy::Schedule]
        );
        assert_eq!(
            study_policies(Some(Policy::Schedule)),
            vec![Policy::Schedule]
        );
    }
}
