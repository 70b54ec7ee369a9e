//! Closed-loop runs of a declared model's deadbeat law (docs/models.md, "Corrected runs"):
//! the model stepped section to section under a policy that plans with the problem's N-step
//! law, with disturbances added to chosen sections, every step recorded (the section reached,
//! the controls applied, the events, the distance to the reference), and the run's dense
//! trajectory for data and figures.
//!
//! Owns the declared closed loop, as [`super::Simulator`] owns the built-in SLIP's: when to
//! plan ([`Policy`]: `first-step` plans at every section and applies the first step,
//! `schedule` applies a whole N-step schedule before planning again), where a run stops (the
//! law has no solution, or a step leaves the model's domain; what was computed is kept), and
//! the trajectory's samples, named by the model's own states and phases. A declared gait is
//! periodic, so every plan aims at the same targets `f* = h(x*_N)`. On a ground profile (a
//! model that reads `ground`, docs/terrain.md) each step is taken on its own height and each
//! plan made on the heights of the steps it plans, as the built-in simulator plans. It must
//! not solve (that is `deadbeat::declared`), integrate (the model's `step_recorded_on`) or
//! print.

use serde::Serialize;

use super::{Policy, SimError, StopReason, Stopped};
use crate::deadbeat::declared;
use crate::hybrid::EventRecord;
use crate::lower::declared::DeclaredMap;
use crate::model::DomainError;

/// A disturbance added to the section reached at the end of step `step` (1-based; step 0 is
/// the initial perturbation), in the model's coordinates (SI).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeclaredDisturbance {
    pub step: usize,
    pub delta: Vec<f64>,
}

/// What a run does: how many steps, under which policy, from which perturbation.
#[derive(Debug, Clone, PartialEq)]
pub struct DeclaredRunConfig {
    pub steps: usize,
    pub policy: Policy,
    /// The perturbation of the initial section from `x*_0` (one entry per coordinate).
    pub initial: Vec<f64>,
    pub disturbances: Vec<DeclaredDisturbance>,
    /// The ground height of each step from the first (m; past the last, the last:
    /// `model::map::ground_at`); empty: the reference's flat ground. Heights other than 0
    /// need a model that reads `ground`.
    pub ground: Vec<f64>,
}

/// One step of a closed-loop run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeclaredSimStep {
    /// 1-based: this step goes from section `step - 1` to section `step`.
    pub step: usize,
    /// Whether a new N-step schedule was planned at the start of this step.
    pub planned: bool,
    /// The section the step started from (after any disturbance of it).
    pub start: Vec<f64>,
    /// The section reached, before any disturbance added to it.
    pub section: Vec<f64>,
    /// The gait's own section there, `x*_step` (coordinates the gait advances move on).
    pub reference: Vec<f64>,
    /// `‖section - reference‖` over every coordinate (units mixed, as `solve`'s one-step
    /// distance).
    pub distance: f64,
    /// `‖h(section) - h(reference)‖` over the problem's criteria: what the law corrects, zero
    /// (to the tolerance) at step N of an undisturbed schedule. Absent where a criterion is
    /// not finite at either.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub criteria_distance: Option<f64>,
    /// The controls applied, in the model's order.
    pub controls: Vec<f64>,
    /// The height of the ground the step was taken on (m).
    pub ground: f64,
    /// Time of the start section since the start of the run (s).
    pub start_time: f64,
    /// The step's duration (s).
    pub duration: f64,
    /// The events the step passed, times since its start.
    pub events: Vec<EventRecord>,
    /// The disturbance added to the section reached, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub disturbance: Option<Vec<f64>>,
}

/// A closed-loop run of a declared law.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeclaredRun {
    pub policy: Policy,
    /// The model's section coordinates, the order of every section.
    pub coordinate_names: Vec<String>,
    /// The model's controls, the order of every step's controls.
    pub control_names: Vec<String>,
    /// Every continuous and discrete state of the model, the order of each event's `state`.
    pub state_names: Vec<String>,
    /// The reference section `x*_0` the run starts from (perturbed by `initial - reference`).
    pub reference: Vec<f64>,
    /// The perturbation asked for, `x_0 - x*_0` (SI, as given: not a difference of sums).
    pub perturbation: Vec<f64>,
    /// The perturbed initial section `x_0`.
    pub initial: Vec<f64>,
    /// The steps asked for (`steps` holds those taken).
    pub steps_requested: usize,
    pub steps: Vec<DeclaredSimStep>,
    pub completed: bool,
    /// Why the run stopped early (the document tells it as a failure: `stop`).
    #[serde(skip)]
    pub stopped: Option<Stopped>,
}

/// The delta of every section `0..=steps` (initial perturbation and disturbances summed),
/// after checking the request against the map.
fn deltas(map: &DeclaredMap, config: &DeclaredRunConfig) -> Result<Vec<Vec<f64>>, SimError> {
    let n = map.model().dim();
    if config.steps == 0 {
        return Err(SimError::NoSteps);
    }
    let wrong = |what: &str, got: usize| {
        SimError::Lower(crate::lower::LowerError::Internal(format!(
            "{what} has {got} entries for the {n} coordinates of model `{}`",
            map.model().name
        )))
    };
    if config.initial.len() != n {
        return Err(wrong("the initial perturbation", config.initial.len()));
    }
    if !map.model().reads_ground && config.ground.iter().any(|&h| h != 0.0) {
        return Err(SimError::Lower(crate::lower::LowerError::GroundNotRead(
            map.model().name.clone(),
        )));
    }
    let mut out = vec![vec![0.0; n]; config.steps + 1];
    out[0].clone_from(&config.initial);
    for d in &config.disturbances {
        if d.delta.len() != n {
            return Err(wrong("a disturbance", d.delta.len()));
        }
        let Some(at) = out.get_mut(d.step) else {
            return Err(SimError::DisturbanceOutOfRange {
                step: d.step,
                steps: config.steps,
            });
        };
        for (a, b) in at.iter_mut().zip(&d.delta) {
            *a += b;
        }
    }
    Ok(out)
}

/// `xd +0.02, z -0.01`: the nonzero deltas by name, to six significant digits; `none`.
pub fn describe(names: &[String], deltas: &[f64]) -> String {
    let moved: Vec<String> = names
        .iter()
        .zip(deltas)
        .filter(|(_, d)| **d != 0.0)
        .map(|(n, d)| format!("{n} {}", signed(*d)))
        .collect();
    if moved.is_empty() {
        "none".into()
    } else {
        moved.join(", ")
    }
}

/// `v` with its sign, to six significant digits, without trailing zeros.
fn signed(v: f64) -> String {
    let t = format!("{v:+.5e}");
    // Back to plain digits where that is shorter (`+0.02`, not `+2.00000e-2`).
    match t.parse::<f64>() {
        Ok(r) if (1e-4..1e6).contains(&r.abs()) => {
            let digits = (5 - r.abs().log10().floor() as i32).max(0) as usize;
            let p = format!("{r:+.digits$}");
            if p.contains('.') {
                p.trim_end_matches('0').trim_end_matches('.').to_string()
            } else {
                p
            }
        }
        _ => t,
    }
}

fn add(x: &[f64], d: &[f64]) -> Vec<f64> {
    x.iter().zip(d).map(|(a, b)| a + b).collect()
}

fn norm_between(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// `‖h(x) - h(reference)‖` over the criteria, `None` where one is not finite: `x` left from
/// a ground at `ground`, the gait's section from the reference's flat ground (a criterion
/// that reads `ground` sees each one's).
fn criteria_distance(map: &DeclaredMap, x: &[f64], ground: f64, reference: &[f64]) -> Option<f64> {
    let d: Vec<f64> = (0..map.problem.criteria.len())
        .map(|i| map.criterion_value_on(i, x, ground) - map.criterion_value_on(i, reference, 0.0))
        .collect();
    d.iter()
        .all(|v| v.is_finite())
        .then(|| d.iter().map(|v| v * v).sum::<f64>().sqrt())
}

/// Run the closed loop of `map`'s law under `config`. A request that does not fit the map is
/// an error; a run that stops early (no law, or a step out of the model's domain) is a run
/// with the steps taken and `stopped` saying why.
pub fn run(map: &DeclaredMap, config: &DeclaredRunConfig) -> Result<DeclaredRun, SimError> {
    let deltas = deltas(map, config)?;
    let m = map.model();
    let reference = map.reference_sections[0].clone();
    let initial = add(&reference, &deltas[0]);
    let mut run = DeclaredRun {
        policy: config.policy,
        coordinate_names: m.coord_names().iter().map(|s| s.to_string()).collect(),
        control_names: m.control_names().iter().map(|s| s.to_string()).collect(),
        state_names: m.vars[..m.n_cont + m.n_disc]
            .iter()
            .map(|v| v.name.clone())
            .collect(),
        reference: reference.clone(),
        perturbation: deltas[0].clone(),
        initial: initial.clone(),
        steps_requested: config.steps,
        steps: Vec::with_capacity(config.steps),
        completed: false,
        stopped: None,
    };
    let solver = declared::config(map);
    let mut x = initial;
    let mut time = 0.0;
    // The schedule being followed, next step first.
    let mut plan: std::collections::VecDeque<Vec<f64>> = Default::default();
    // The problem at the gait's section `x*_j` (eq. 24): each step's plan aims at the gait's
    // own sections from there.
    let mut at = std::borrow::Cow::Borrowed(map);
    for j in 0..config.steps {
        if j > 0 {
            match at.next_step() {
                Ok(next) => at = std::borrow::Cow::Owned(next),
                Err(e) => {
                    run.stopped = Some(Stopped {
                        step: j + 1,
                        reason: StopReason::Internal {
                            message: e.to_string(),
                        },
                    });
                    return Ok(run);
                }
            }
        }
        let planned = config.policy == Policy::FirstStep || plan.is_empty();
        if planned {
            // The plan sees the heights of the steps it plans (a runner that sees the ground).
            let window: Vec<f64> = (j..j + map.horizon)
                .map(|k| crate::model::map::ground_at(&config.ground, k))
                .collect();
            let on = if config.ground.is_empty() {
                Ok(std::borrow::Cow::Borrowed(at.as_ref()))
            } else {
                at.on_ground(&window).map(std::borrow::Cow::Owned)
            };
            // Refused before the run where the model cannot read the heights (`deltas`).
            let on = on?;
            match declared::solve(&on, &x, &solver) {
                Ok(sol) => plan = sol.controls.into_iter().collect(),
                Err(failure) => {
                    run.stopped = Some(Stopped {
                        step: j + 1,
                        reason: StopReason::Law { apex: j, failure },
                    });
                    return Ok(run);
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
            return Ok(run);
        };
        let h = crate::model::map::ground_at(&config.ground, j);
        let (reached, record) =
            match m.step_recorded_on(&x, &c, h, &map.accuracy, &mut |_, _, _| {}) {
                Ok(done) => done,
                Err(leave) => {
                    run.stopped = Some(Stopped {
                        step: j + 1,
                        reason: StopReason::Domain {
                            error: DomainError { step: j, leave },
                        },
                    });
                    return Ok(run);
                }
            };
        let d = &deltas[j + 1];
        let disturbance = d.iter().any(|v| *v != 0.0).then(|| d.clone());
        let target = at.reference_sections[1].clone();
        run.steps.push(DeclaredSimStep {
            step: j + 1,
            planned,
            start: x.clone(),
            distance: norm_between(&reached, &target),
            criteria_distance: criteria_distance(map, &reached, h, &target),
            reference: target,
            section: reached.clone(),
            controls: c,
            ground: h,
            start_time: time,
            duration: record.duration,
            events: record.events,
            disturbance,
        });
        time += record.duration;
        x = add(&reached, d);
    }
    run.completed = true;
    Ok(run)
}

/// How many times finer than the problem's grid the trajectory's integration is: about as
/// many times more accepted steps of the same scheme (each asks `DENSE^8` less local error),
/// so the samples lie on the run's path to the integrator's tolerance and close enough for a
/// figure.
pub const DENSE: u32 = 4;

/// One sample of a run's trajectory.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeclaredSample {
    /// The 1-based step the sample belongs to.
    pub step: usize,
    /// Time since the run's first section (s).
    pub time: f64,
    /// The model's phase.
    pub phase: String,
    /// Every continuous and discrete state of the model ([`DeclaredTrajectory::names`]).
    pub state: Vec<f64>,
}

/// A run's dense trajectory.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeclaredTrajectory {
    /// The states' names (continuous, then discrete), the order of every sample's `state`.
    pub names: Vec<String>,
    /// Their units as declared.
    pub units: Vec<String>,
    pub samples: Vec<DeclaredSample>,
}

/// The dense trajectory of `run`: every step integrated again from its start section with
/// its controls on its ground, [`DENSE`] times finer, sampled at every accepted integration
/// step.
pub fn trajectory(map: &DeclaredMap, run: &DeclaredRun) -> Result<DeclaredTrajectory, DomainError> {
    let m = map.model();
    let states = m.n_cont + m.n_disc;
    // `DENSE` lies within `MAX_REFINE` (checked where both are known: a test below), so
    // the setting is the problem's own on the finer grid.
    let accuracy = map.accuracy.refined(DENSE).unwrap_or(map.accuracy);
    let mut samples = Vec::new();
    for s in &run.steps {
        let t0 = s.start_time;
        m.step_recorded_on(
            &s.start,
            &s.controls,
            s.ground,
            &accuracy,
            &mut |phase, t, state| {
                samples.push(DeclaredSample {
                    step: s.step,
                    time: t0 + t,
                    phase: m.phases[phase].name.clone(),
                    state: state[..states.min(state.len())].to_vec(),
                })
            },
        )
        .map_err(|leave| DomainError {
            step: s.step - 1,
            leave,
        })?;
    }
    Ok(DeclaredTrajectory {
        names: m.vars[..states].iter().map(|v| v.name.clone()).collect(),
        units: m.vars[..states].iter().map(|v| v.unit.clone()).collect(),
        samples,
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn deltas_are_told_to_six_digits() {
        let names = ["xd".to_string(), "z".into(), "y".into()];
        assert_eq!(
            super::describe(&names, &[0.020000000000000018, -0.01, 0.0]),
            "xd +0.02, z -0.01"
        );
        assert_eq!(
            super::describe(&names, &[1.5e-7, 0.0, 0.0]),
            "xd +1.50000e-7"
        );
        assert_eq!(super::describe(&names, &[0.0; 3]), "none");
    }

    #[test]
    fn the_dense_grid_is_a_refinement_the_integrator_takes() {
        let a = crate::model::Accuracy::default();
        assert_eq!(a.refined(super::DENSE).map(|r| r.refine), Ok(super::DENSE));
    }
}
