//! Closed-loop runs of a deadbeat control law (paper §3.2): step the SLIP apex to apex under a
//! policy that plans with the N-step law, with disturbances added to chosen apexes, and record
//! every step (apex reached, controls applied, events, foot, distance to the reference).
//!
//! Owns the closed loop: when to plan (`first-step` plans at every apex and applies the first
//! step, `schedule` applies a whole N-step schedule before planning again), which gait apex a
//! plan targets (`TargetMap::at_step`, eq. 24), and where a run stops (a step leaves the domain
//! or the law has no solution; what was computed before is kept), and the ground it runs on
//! (`terrain`: one height per step, which the controller sees: it plans the next N steps on
//! their heights, docs/terrain.md); runs on ground the controller does not see (the
//! time-based law) are [`blind`]'s. Robustness studies
//! ([`robust`]) and trajectory figures ([`figure`]) build on the records of a run; `slipc
//! simulate` is [`command`]'s calls, for the CLI and the Python package alike. It must not
//! solve (that is `deadbeat::law`), integrate (that is `model`) or print: the core does no IO
//! except the figure writer, which only ever replaces a whole file.

pub mod blind;
pub mod command;
pub mod declared;
pub mod declared_figure;
pub mod declared_robust;
pub mod figure;
pub mod report;
pub mod robust;
pub mod survival_figure;
pub mod terrain;
pub mod trajectory;

use serde::Serialize;
use thiserror::Error;

use crate::deadbeat::law::{self, Perturbation, SolveFailure};
use crate::lower::{LowerError, TargetMap};
use crate::model::{Apex, Controls, DomainError, StepRecord};

/// When the controller plans (§3.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Policy {
    /// Plan an N-step schedule at every apex and apply only its first step (iterating the
    /// first-step policy).
    FirstStep,
    /// Plan an N-step schedule and apply all of it before planning again.
    Schedule,
}

impl Policy {
    pub fn name(self) -> &'static str {
        match self {
            Policy::FirstStep => "first-step",
            Policy::Schedule => "schedule",
        }
    }
}

/// A disturbance added to the apex reached at the end of step `step` (1-based: step 1 ends at
/// apex 1; the initial perturbation is the apex-0 disturbance).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Disturbance {
    pub step: usize,
    /// Serialized as an apex object of deltas (docs/cli.md: apex states are objects).
    #[serde(serialize_with = "deltas_as_apex")]
    pub delta: Perturbation,
}

fn deltas_as_apex<S: serde::Serializer>(p: &Perturbation, s: S) -> Result<S::Ok, S::Error> {
    Apex::from_array(p.0).serialize(s)
}

impl Disturbance {
    /// Parse `STEP:name=delta,…`, e.g. `1:y=0.02,xd=-0.01`.
    pub fn parse(text: &str) -> Result<Disturbance, String> {
        let (step, deltas) = text
            .split_once(':')
            .ok_or_else(|| format!("`{text}` is not `STEP:name=delta,…` (e.g. `1:y=0.02`)"))?;
        let step = step
            .trim()
            .parse::<usize>()
            .map_err(|_| format!("`{}` is not a step number (0, 1, 2, …)", step.trim()))?;
        Ok(Disturbance {
            step,
            delta: Perturbation::parse(deltas)?,
        })
    }
}

/// What a run does: how many steps, under which policy, from which perturbation.
#[derive(Debug, Clone, PartialEq)]
pub struct RunConfig {
    pub steps: usize,
    pub policy: Policy,
    /// The perturbation of the initial apex from `x*_0`.
    pub initial: Perturbation,
    pub disturbances: Vec<Disturbance>,
}

/// One step of a closed-loop run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimStep {
    /// 1-based: this step goes from apex `step - 1` to apex `step`.
    pub step: usize,
    /// Whether a new N-step schedule was planned at the start of this step.
    pub planned: bool,
    /// The apex the step started from (after any disturbance of it).
    pub start: Apex<f64>,
    /// The apex reached, before any disturbance added to it.
    pub apex: Apex<f64>,
    /// The apex the controller aims at here: `x*_step` of the gait (maneuvers shift it).
    pub reference: Apex<f64>,
    /// `‖apex - reference‖` (m and m/s mixed, as in Fig. 7).
    pub distance: f64,
    /// The same in the problem's criteria, `‖h(apex) - h(reference)‖` (a path problem does
    /// not count along-track drift).
    /// Absent where a criterion is not finite at the apex reached.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub criteria_distance: Option<f64>,
    /// The controls applied, in the paper's angles.
    pub controls: Controls<f64>,
    /// The same in the problem's chart, followed by the extra actuation controls.
    pub chart_controls: Vec<f64>,
    /// Time of the start apex since the start of the run.
    pub start_time: f64,
    /// The disturbance added to the apex reached, if any (deltas `x, xd, y, yd, z`).
    pub disturbance: Option<Apex<f64>>,
    /// The height of the ground this step touched down on (m, from the reference's flat
    /// ground at 0); absent on flat ground.
    #[serde(skip_serializing_if = "is_flat")]
    pub ground: f64,
    /// Events, foot and stance samples of the step (times since its start apex).
    #[serde(skip)]
    pub record: StepRecord,
}

fn is_flat(h: &f64) -> bool {
    *h == 0.0
}

/// Why a run ended before its last step.
#[derive(Debug, Clone, PartialEq, Error, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StopReason {
    /// The control law has no solution at the apex the step starts from.
    #[error("the control law cannot be solved at apex {apex}: {failure}")]
    Law { apex: usize, failure: SolveFailure },
    /// The step left the domain of the return map (a stale schedule on a disturbed apex).
    #[error("the step left the domain: {}", .error.leave)]
    Domain { error: DomainError },
    /// A broken invariant of the pipeline (a law without controls): a bug, not a domain edge.
    #[error("internal error: {message}")]
    Internal { message: String },
}

impl StopReason {
    /// A stable machine-readable code.
    pub fn code(&self) -> String {
        match self {
            StopReason::Law { failure, .. } => match failure {
                SolveFailure::Continuation(c) => match &c.stop {
                    crate::solve::Stop::Fold { .. } => "solve.fold".into(),
                    crate::solve::Stop::Domain { .. } => "solve.domain".into(),
                    crate::solve::Stop::NoConvergence { .. } => "solve.no_convergence".into(),
                },
                SolveFailure::NotSquare { .. } => "condition.1".into(),
            },
            StopReason::Domain { error } => format!("domain.{}", error.leave.code()),
            StopReason::Internal { .. } => "internal".into(),
        }
    }
}

/// Where and why a run stopped early.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stopped {
    /// The 1-based step that could not be taken.
    pub step: usize,
    pub reason: StopReason,
}

/// A closed-loop run: the steps taken, and why it ended early if it did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Run {
    pub policy: Policy,
    /// The perturbed initial apex `x_0`.
    pub initial: Apex<f64>,
    pub steps: Vec<SimStep>,
    pub completed: bool,
    pub stopped: Option<Stopped>,
}

/// Why a simulation could not be set up.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    #[error("--steps must be at least 1")]
    NoSteps,
    #[error("a run of {steps} steps on a simulator prepared for {prepared}")]
    TooManySteps { steps: usize, prepared: usize },
    #[error("disturbance at step {step}: a run of {steps} steps reaches apexes 1 to {steps}")]
    DisturbanceOutOfRange { step: usize, steps: usize },
    #[error("{0}")]
    Lower(#[from] LowerError),
}

/// The problem re-targeted at every apex of a run: `maps[j]` is `TargetMap::at_step(j)`,
/// built once and shared by every run (robustness studies run thousands; a study on random
/// terrain clones the simulator per run for its ground, which shares the maps).
#[derive(Debug, Clone)]
pub struct Simulator {
    maps: std::sync::Arc<[TargetMap]>,
    /// `x*_j` the controller aims at, for apexes `0..=steps`.
    references: Vec<Apex<f64>>,
    /// The ground height of every step (index `j`: the step from apex `j`), past its end
    /// its last height; empty: the reference's flat ground.
    terrain: Vec<f64>,
}

impl Simulator {
    /// Prepare runs of up to `steps` steps of `map`'s problem.
    pub fn new(map: &TargetMap, steps: usize) -> Result<Simulator, SimError> {
        if steps == 0 {
            return Err(SimError::NoSteps);
        }
        let maps = (0..steps)
            .map(|j| {
                if j == map.start {
                    Ok(map.clone())
                } else {
                    map.at_step(j)
                }
            })
            .collect::<Result<Vec<_>, _>>()?;
        let n = map.horizon;
        // Apex k is the final apex of the plan made at k - N, whose target carries the
        // maneuver's shift; earlier apexes are the gait's own.
        let references = (0..=steps)
            .map(|k| {
                if k >= n {
                    maps[k - n].target_apex
                } else {
                    maps[0].reference_apexes[k]
                }
            })
            .collect();
        Ok(Simulator {
            maps: maps.into(),
            references,
            terrain: Vec::new(),
        })
    }

    /// The same simulator on the ground heights `terrain` (m; index `j` is the step from
    /// apex `j`, past the end the last height): the controller knows them and plans each
    /// N-step schedule on the heights of those steps.
    pub fn with_terrain(mut self, terrain: Vec<f64>) -> Simulator {
        self.terrain = terrain;
        self
    }

    /// The same simulator aiming at `references` (`x*_j` for apexes `0..=steps`): a world whose
    /// model differs from the controller's is judged by the controller's targets.
    pub fn with_references(mut self, references: Vec<Apex<f64>>) -> Simulator {
        self.references = references;
        self
    }

    /// The ground heights of the run's steps (empty: flat).
    pub fn terrain(&self) -> &[f64] {
        &self.terrain
    }

    /// The ground height of the step from apex `j`.
    pub fn ground(&self, j: usize) -> f64 {
        crate::model::map::ground_at(&self.terrain, j)
    }

    /// The most steps a run may take.
    pub fn steps(&self) -> usize {
        self.maps.len()
    }

    /// The problem at apex 0.
    pub fn map(&self) -> &TargetMap {
        &self.maps[0]
    }

    /// The problem re-targeted at apex `j` (`TargetMap::at_step`), for `j` below
    /// [`Simulator::steps`].
    pub fn map_at(&self, j: usize) -> Option<&TargetMap> {
        self.maps.get(j)
    }

    /// The reference apexes `x*_0..x*_K` the run is measured against.
    pub fn references(&self) -> &[Apex<f64>] {
        &self.references
    }

    /// Run the closed loop with the configured disturbances.
    pub fn run(&self, config: &RunConfig) -> Result<Run, SimError> {
        let deltas = self.deltas(config.steps, &config.initial, &config.disturbances)?;
        Ok(self.run_with(config.policy, config.steps, &mut |j| deltas[j]))
    }

    /// The deterministic delta of every apex `0..=steps` (initial perturbation and
    /// disturbances summed), after checking that the run fits this simulator.
    pub fn deltas(
        &self,
        steps: usize,
        initial: &Perturbation,
        disturbances: &[Disturbance],
    ) -> Result<Vec<[f64; 5]>, SimError> {
        if steps == 0 {
            return Err(SimError::NoSteps);
        }
        if steps > self.steps() {
            return Err(SimError::TooManySteps {
                steps,
                prepared: self.steps(),
            });
        }
        let mut deltas = vec![[0.0; 5]; steps + 1];
        deltas[0] = initial.0;
        for d in disturbances {
            let Some(at) = deltas.get_mut(d.step) else {
                return Err(SimError::DisturbanceOutOfRange {
                    step: d.step,
                    steps,
                });
            };
            for (a, b) in at.iter_mut().zip(d.delta.0) {
                *a += b;
            }
        }
        Ok(deltas)
    }

    /// Run `steps` steps under `policy`; `delta(j)` is added to apex `j` once it is reached
    /// (apex 0: to `x*_0`). Stops early, keeping the steps taken, when the law or a step
    /// fails.
    pub fn run_with(
        &self,
        policy: Policy,
        steps: usize,
        delta: &mut dyn FnMut(usize) -> [f64; 5],
    ) -> Run {
        let steps = steps.min(self.steps());
        let base = &self.maps[0];
        let initial = Perturbation(delta(0)).apply(&base.reference_apexes[0]);
        let mut run = Run {
            policy,
            initial,
            steps: Vec::with_capacity(steps),
            completed: false,
            stopped: None,
        };
        let mut x = initial;
        let mut time = 0.0;
        // The schedule being followed, next step first.
        let mut plan: std::collections::VecDeque<Vec<f64>> = Default::default();
        for j in 0..steps {
            let planned = policy == Policy::FirstStep || plan.is_empty();
            if planned {
                let map = &self.maps[j];
                let window: Vec<f64> = (j..j + map.horizon).map(|k| self.ground(k)).collect();
                let on;
                // On flat ground the map itself (its bits are the same, tests/terrain.rs).
                let map = if window.iter().all(|h| *h == 0.0) {
                    map
                } else {
                    match map.on_ground(&window) {
                        Ok(m) => {
                            on = m;
                            &on
                        }
                        Err(e) => {
                            run.stopped = Some(Stopped {
                                step: j + 1,
                                reason: StopReason::Internal {
                                    message: e.to_string(),
                                },
                            });
                            return run;
                        }
                    }
                };
                match law::solve(map, &x, &law::config(map)) {
                    Ok(sol) => plan = sol.chart_controls.into_iter().collect(),
                    Err(failure) => {
                        run.stopped = Some(Stopped {
                            step: j + 1,
                            reason: StopReason::Law { apex: j, failure },
                        });
                        return run;
                    }
                }
            }
            let Some(c) = plan.pop_front() else {
                // A solved law has N >= 1 steps; an empty one is a broken problem.
                run.stopped = Some(Stopped {
                    step: j + 1,
                    reason: StopReason::Internal {
                        message: "the control law returned no controls".into(),
                    },
                });
                return run;
            };
            let ground = self.ground(j);
            let record =
                match base
                    .slip
                    .records_on(base.chart, &x, std::slice::from_ref(&c), &[ground])
                {
                    Ok(mut r) if !r.is_empty() => r.remove(0),
                    Ok(_) => {
                        run.stopped = Some(Stopped {
                            step: j + 1,
                            reason: StopReason::Internal {
                                message: "the model returned no step".into(),
                            },
                        });
                        return run;
                    }
                    Err(mut error) => {
                        error.step = j;
                        run.stopped = Some(Stopped {
                            step: j + 1,
                            reason: StopReason::Domain { error },
                        });
                        return run;
                    }
                };
            let reached = record.apex;
            let reference = self.references[j + 1];
            let d = delta(j + 1);
            let disturbance = d.iter().any(|v| *v != 0.0).then(|| Apex::from_array(d));
            let duration = record.apex_time;
            run.steps.push(SimStep {
                step: j + 1,
                planned,
                start: x,
                apex: reached,
                reference,
                distance: reached.distance(&reference),
                criteria_distance: law::criteria_distance(base, &reached, &reference),
                controls: record.controls,
                chart_controls: c,
                start_time: time,
                disturbance,
                ground,
                record,
            });
            time += duration;
            x = Perturbation(d).apply(&reached);
        }
        run.completed = true;
        run
    }
}
