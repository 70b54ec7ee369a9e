//! Runs on ground the controller does not see (issue 31, item 3; docs/terrain.md): the leg
//! holds, at every time since apex, the controls a [`TimePolicy`] gives for that time; the
//! world (this module) finds when the foot so held first meets the true ground, and the model
//! integrates the step on that ground with the controls held at that moment. The time-based
//! law (`deadbeat::time_based::TimeLaw`) and fixed-control leg placement ([`Fixed`], the
//! reference controls every step; [`Scheduled`] along a maneuver) are both such policies, run
//! on the same seeded terrain. A law of more than one step is re-planned at every apex
//! ([`Retabulated`]), and its steps are judged against its plan's next apex ([`Aim`]).
//!
//! Owns the touchdown search under time-varying controls, the blind closed loop (each step
//! measured against its target or its controller's aim to a stated tolerance, a fall told as
//! a typed [`Fall`]), the a-posteriori tolerance of a table ([`miss_bound`]) and the survival
//! study against the terrain's amplitude. A policy sees only the time since apex:
//! [`TimePolicy::controls_at`] takes nothing else, and the heights stay in this module (a
//! controller's aim is asked by the world after the step). It solves only through the
//! controllers' tables and aims (`deadbeat::time_based`) and must not print.

use rayon::prelude::*;
use serde::Serialize;
use thiserror::Error;

use super::Simulator;
use super::terrain::{Draw, RandomTerrain};
use crate::deadbeat::law;
use crate::deadbeat::time_based::{TimeLaw, TimeTable};
use crate::lower::TargetMap;
use crate::model::{Apex, DomainError, StepRecord};

/// A controller that knows only the time since the last apex: the controls the leg holds at
/// that time (the problem's chart, then the actuation's). No argument carries the ground, the
/// apex or the state, so a policy cannot adapt to the terrain except through the moment the
/// foot meets it.
pub trait TimePolicy: Sync {
    /// The controls held `since_apex` s after the apex.
    fn controls_at(&self, since_apex: f64) -> Vec<f64>;
    /// The times at which the controls change their formula (any order): the touchdown
    /// search brackets between them, where the held controls are smooth.
    fn breaks(&self) -> &[f64];
    /// Whether `since_apex` lies where the policy was designed (a time-based law's table);
    /// a touchdown outside it is reported, not refused.
    fn covers(&self, since_apex: f64) -> bool;
}

impl TimePolicy for TimeLaw {
    fn controls_at(&self, since_apex: f64) -> Vec<f64> {
        TimeLaw::controls_at(self, since_apex)
    }
    fn breaks(&self) -> &[f64] {
        self.times()
    }
    fn covers(&self, since_apex: f64) -> bool {
        TimeLaw::covers(self, since_apex)
    }
}

/// Fixed-control leg placement: the same controls every step, whatever the time.
#[derive(Debug, Clone, PartialEq)]
pub struct Fixed(pub Vec<f64>);

impl TimePolicy for Fixed {
    fn controls_at(&self, _since_apex: f64) -> Vec<f64> {
        self.0.clone()
    }
    fn breaks(&self) -> &[f64] {
        &[]
    }
    fn covers(&self, _since_apex: f64) -> bool {
        true
    }
}

impl<T: TimePolicy + ?Sized> TimePolicy for &T {
    fn controls_at(&self, since_apex: f64) -> Vec<f64> {
        (**self).controls_at(since_apex)
    }
    fn breaks(&self) -> &[f64] {
        (**self).breaks()
    }
    fn covers(&self, since_apex: f64) -> bool {
        (**self).covers(since_apex)
    }
}

/// A controller that at every apex knows its own state and nothing of the ground: from the
/// apex reached it makes the [`TimePolicy`] the leg holds until the next touchdown.
pub trait Controller: Sync {
    /// The policy of the step from apex `step` (0-based) at `apex`, or why there is none (told
    /// as [`Fall::NoPolicy`]). The step's index is the controller's clock (a maneuver's
    /// targets move with it), not a sight of the ground.
    fn plan(&self, step: usize, apex: &Apex<f64>) -> Result<Box<dyn TimePolicy + '_>, String>;
    /// What the step from apex `step` at `apex` is judged against once it has landed on
    /// `ground`: asked by the world after the step, never by a policy, so it may know the
    /// ground. By default the run's target `x*_{step+1}`.
    fn aim(&self, _step: usize, _apex: &Apex<f64>, _ground: f64) -> Aim {
        Aim::Target
    }
}

/// What a step is judged against ([`Controller::aim`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Aim {
    /// The run's target apex `x*_{j+1}` (a one-step law brings every step there).
    Target,
    /// The apex the controller's law means the step to reach on the ground it met: a law of
    /// more than one step re-planned at every apex does not bring the next apex to a target,
    /// but to its plan's next apex for that ground.
    Apex(Apex<f64>),
    /// The controller's law has no plan on that ground from that apex: the step cannot be on
    /// target, whatever it reached.
    NoLaw(String),
}

impl Controller for Fixed {
    fn plan(&self, _step: usize, _apex: &Apex<f64>) -> Result<Box<dyn TimePolicy + '_>, String> {
        Ok(Box::new(self))
    }
}

/// Leg placement along a maneuver: the controls of the maneuver run on flat ground, step by
/// step (past the last, the last), whatever the apex or the time, judged against that flat run's
/// apexes.
#[derive(Debug, Clone, PartialEq)]
pub struct Scheduled {
    /// Step `j`'s controls (the chart's, then the actuation's).
    pub controls: Vec<Vec<f64>>,
    /// The apex step `j` reaches on flat ground.
    pub apexes: Vec<Apex<f64>>,
}

impl Scheduled {
    /// The maneuver of `sim` as planned on flat ground: its first-step policy run over every
    /// prepared step from the reference apex, or where that stops.
    pub fn planned(sim: &Simulator) -> Result<Scheduled, super::Stopped> {
        let flat = sim.run_with(super::Policy::FirstStep, sim.steps(), &mut |_| [0.0; 5]);
        if let Some(stop) = flat.stopped {
            return Err(stop);
        }
        Ok(Scheduled {
            controls: flat
                .steps
                .iter()
                .map(|s| s.chart_controls.clone())
                .collect(),
            apexes: flat.steps.iter().map(|s| s.apex).collect(),
        })
    }
}

impl Controller for Scheduled {
    fn plan(&self, step: usize, _apex: &Apex<f64>) -> Result<Box<dyn TimePolicy + '_>, String> {
        let at = step.min(self.controls.len().saturating_sub(1));
        let c = self
            .controls
            .get(at)
            .ok_or("leg placement has no controls")?;
        Ok(Box::new(Fixed(c.clone())))
    }
    fn aim(&self, step: usize, _apex: &Apex<f64>, _ground: f64) -> Aim {
        match self.apexes.get(step) {
            Some(a) => Aim::Apex(*a),
            None => Aim::Target,
        }
    }
}

/// The time-based law of one table (tabulated at the reference apex), held every step
/// whatever the apex: the leg's controls a function of the time since apex alone.
impl Controller for TimeLaw {
    fn plan(&self, _step: usize, _apex: &Apex<f64>) -> Result<Box<dyn TimePolicy + '_>, String> {
        Ok(Box::new(self))
    }
}

/// The time-based law tabulated afresh at every apex reached, over the same heights: the
/// controller knows its own apex and the step it is at (so a step's miss is not carried into
/// the next, and a maneuver's targets move on), but never the ground. The table of step `j`
/// is the law of `plans.map_at(j)`, the problem re-targeted at that apex; with a horizon of
/// `N > 1` it is the first step of an `N`-step law for a ground that stays at the height met,
/// re-planned at the next apex (a receding horizon), and a step is judged against that plan's
/// next apex on the ground it met ([`Aim::Apex`]).
#[derive(Debug, Clone)]
pub struct Retabulated<'m> {
    /// The controller's problem at every apex of the run (its model, not the world's).
    pub plans: &'m Simulator,
    /// The heights each table is made over (m).
    pub grounds: Vec<f64>,
    /// Each table over the heights the law reaches from the apex
    /// (`time_based::tabulate_reachable`), not all of them: an apex from which the law folds
    /// at an end of the range keeps a policy over the rest.
    pub reachable: bool,
}

impl Controller for Retabulated<'_> {
    fn plan(&self, step: usize, apex: &Apex<f64>) -> Result<Box<dyn TimePolicy + '_>, String> {
        let map = self.plans.map_at(step).ok_or_else(|| beyond(step))?;
        let table = if self.reachable {
            crate::deadbeat::time_based::tabulate_reachable(map, apex, &self.grounds)
        } else {
            crate::deadbeat::time_based::tabulate(map, apex, &self.grounds)
        }
        .map_err(|e| e.to_string())?;
        Ok(Box::new(table.law()))
    }
    fn aim(&self, step: usize, apex: &Apex<f64>, ground: f64) -> Aim {
        let Some(map) = self.plans.map_at(step) else {
            return Aim::NoLaw(beyond(step));
        };
        if map.horizon == 1 {
            return Aim::Target;
        }
        match crate::deadbeat::time_based::row(map, apex, ground) {
            Ok(row) => Aim::Apex(row.apex),
            Err(e) => Aim::NoLaw(e.to_string()),
        }
    }
}

/// The words of a step past the controller's prepared problems.
fn beyond(step: usize) -> String {
    format!(
        "the controller has no problem prepared for step {}",
        step + 1
    )
}

/// Why a blind run fell: the step that could not be taken and what the world saw.
#[derive(Debug, Clone, PartialEq, Error, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Fall {
    /// The apex is at or below the ground of the next step.
    #[error("the apex at {apex_height} m is not above the ground at {ground} m")]
    ApexBelowGround { apex_height: f64, ground: f64 },
    /// The foot the leg holds at the apex is already under the ground: it cannot swing in.
    #[error(
        "the foot held at the apex is {depth:.6e} m under the ground at {ground} m: the leg cannot meet it"
    )]
    FootInGround { ground: f64, depth: f64 },
    /// The held controls are not a leg (a foot chart offset longer than the leg).
    #[error("the controls held at {time} s since apex are not a leg: {message}")]
    Controls { time: f64, message: String },
    /// The step left the model's domain (no apex, a collapsed leg, …).
    #[error("the step left the domain: {}", .error.leave)]
    Domain { error: DomainError },
    /// The controller has no policy at the apex reached (no law there over its heights).
    #[error("the controller has no policy at this apex: {message}")]
    NoPolicy { message: String },
    /// A broken invariant (the model's touchdown away from the world's): a bug.
    #[error("internal error: {message}")]
    Internal { message: String },
}

impl Fall {
    /// A stable machine-readable code.
    pub fn code(&self) -> String {
        match self {
            Fall::ApexBelowGround { .. } => "apex_below_ground".into(),
            Fall::FootInGround { .. } => "foot_in_ground".into(),
            Fall::Controls { .. } => "controls".into(),
            Fall::NoPolicy { .. } => "no_policy".into(),
            Fall::Domain { error } => format!("domain.{}", error.leave.code()),
            Fall::Internal { .. } => "internal".into(),
        }
    }
}

/// One step of a blind run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BlindStep {
    /// 1-based: from apex `step - 1` to apex `step`.
    pub step: usize,
    /// The true ground of the step (m; the world's, never the policy's).
    pub ground: f64,
    /// When the foot met it (s since the start apex).
    pub touchdown_time: f64,
    /// Whether that time lies within the policy's design (the table's times).
    pub in_law: bool,
    /// The controls held at touchdown (the chart's, then the actuation's).
    pub controls: Vec<f64>,
    /// The apex reached.
    pub apex: Apex<f64>,
    /// `‖h(apex) - h(x*)‖` in the problem's criteria; absent where not finite.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub criteria_distance: Option<f64>,
    /// The same distance to the apex the controller meant the step to reach on the ground it
    /// met ([`Aim::Apex`]: a law of more than one step, leg placement along a maneuver);
    /// absent where the step is judged against `x*` ([`Aim::Target`]) or there was no plan.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub aim_distance: Option<f64>,
    /// Whether the step is within the run's tolerance of what it is judged against: `x*`, or
    /// the controller's aim (never where the controller's law has no plan on that ground).
    pub met: bool,
    #[serde(skip)]
    pub record: StepRecord,
}

/// Where a blind run fell.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fell {
    /// The 1-based step that could not be taken.
    pub step: usize,
    pub code: String,
    pub message: String,
    /// The fall itself (its words and code are `message` and `code`).
    #[serde(skip)]
    pub fall: Fall,
}

/// A blind run: its steps, and where it fell if it did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BlindRun {
    pub steps: Vec<BlindStep>,
    pub completed: bool,
    /// Steps whose criteria distance is within the tolerance.
    pub met: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fell: Option<Fell>,
}

/// The most subintervals of one interval between a policy's breaks that the touchdown search
/// samples, so a foot that dips under the ground and out again between breaks is not missed.
const SAMPLES_PER_INTERVAL: usize = 8;
/// The most bisection steps of one touchdown: far more than the 53 that halve any bracket of
/// doubles down to one ulp.
const MAX_BISECTIONS: usize = 200;

/// The foot's height above `ground` at `t` s since `apex` when the leg holds `c`: the body's
/// ballistic fall from the apex (no control acts in flight) less the leg's reach.
fn clearance(
    map: &TargetMap,
    apex: &Apex<f64>,
    ground: f64,
    t: f64,
    c: &[f64],
) -> Result<f64, Fall> {
    if c.len() < 4 {
        return Err(Fall::Internal {
            message: format!("a policy held {} controls, not the chart's four", c.len()),
        });
    }
    let p = &map.slip.params;
    let leg = map
        .chart
        .leg(&c[..4], p.leg())
        .map_err(|e| Fall::Controls {
            time: t,
            message: e.to_string(),
        })?;
    Ok(apex.z - 0.5 * p.gravity() * t * t - leg.reach - ground)
}

/// The first time the foot held by `policy` meets `ground` after `apex`, and the controls held
/// then. The foot's clearance is positive at the apex (else a [`Fall`]) and negative when the
/// body itself would reach the ground, so a first crossing lies between; it is bracketed on
/// the policy's breaks, each interval sampled 8 times (so a dip under the ground between breaks is seen), and
/// bisected.
pub fn touchdown(
    map: &TargetMap,
    policy: &dyn TimePolicy,
    apex: &Apex<f64>,
    ground: f64,
) -> Result<(f64, Vec<f64>), Fall> {
    if !(apex.z > ground) {
        return Err(Fall::ApexBelowGround {
            apex_height: apex.z,
            ground,
        });
    }
    let at = |t: f64| clearance(map, apex, ground, t, &policy.controls_at(t));
    let c0 = at(0.0)?;
    if !(c0 > 0.0) {
        return Err(Fall::FootInGround { ground, depth: -c0 });
    }
    let end = (2.0 * (apex.z - ground) / map.slip.params.gravity()).sqrt();
    let mut knots: Vec<f64> = policy
        .breaks()
        .iter()
        .copied()
        .filter(|t| *t > 0.0 && *t < end)
        .collect();
    knots.push(0.0);
    knots.push(end);
    knots.sort_by(f64::total_cmp);
    knots.dedup();
    let mut lo = 0.0;
    for w in knots.windows(2) {
        for i in 1..=SAMPLES_PER_INTERVAL {
            let t = w[0] + (w[1] - w[0]) * i as f64 / SAMPLES_PER_INTERVAL as f64;
            if at(t)? <= 0.0 {
                let mut hi = t;
                for _ in 0..MAX_BISECTIONS {
                    let mid = 0.5 * (lo + hi);
                    if !(mid > lo && mid < hi) {
                        break;
                    }
                    if at(mid)? > 0.0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                return Ok((hi, policy.controls_at(hi)));
            }
            lo = t;
        }
    }
    // At `end` the clearance is minus the leg's reach, so a positive leg crossed before it.
    Err(Fall::FootInGround { ground, depth: 0.0 })
}

/// How far the model's own touchdown (of the held controls, fixed) may be from the world's:
/// the bisection ends within an ulp of the crossing, and the model computes the same
/// crossing in closed form.
const TOUCHDOWN_AGREEMENT: f64 = 1e-9;

impl Simulator {
    /// Run `steps` steps of `controller` on `terrain` (index `j`: the ground of the step from apex
    /// `j`, past the end its last height), from the reference apex: each step's touchdown is
    /// where the foot the policy holds meets the true ground, and the step is integrated on
    /// that ground with the controls held then. A step meets its target when the criteria
    /// distance to `x*_{j+1}` is at most `tolerance`. A fall ends the run, keeping its steps.
    pub fn run_blind(
        &self,
        controller: &dyn Controller,
        terrain: &[f64],
        steps: usize,
        tolerance: f64,
    ) -> BlindRun {
        let steps = steps.min(self.steps());
        let base = self.map();
        let mut run = BlindRun {
            steps: Vec::with_capacity(steps),
            completed: false,
            met: 0,
            fell: None,
        };
        let mut x = base.reference_apexes[0];
        for j in 0..steps {
            let ground = crate::model::map::ground_at(terrain, j);
            let fell = |fall: Fall| Fell {
                step: j + 1,
                code: fall.code(),
                message: fall.to_string(),
                fall,
            };
            let policy = match controller.plan(j, &x) {
                Ok(p) => p,
                Err(message) => {
                    run.fell = Some(fell(Fall::NoPolicy { message }));
                    return run;
                }
            };
            let (t, c) = match touchdown(base, &*policy, &x, ground) {
                Ok(tc) => tc,
                Err(f) => {
                    run.fell = Some(fell(f));
                    return run;
                }
            };
            let record =
                match base
                    .slip
                    .records_on(base.chart, &x, std::slice::from_ref(&c), &[ground])
                {
                    Ok(mut r) if !r.is_empty() => r.remove(0),
                    Ok(_) => {
                        run.fell = Some(fell(Fall::Internal {
                            message: "the model returned no step".into(),
                        }));
                        return run;
                    }
                    Err(mut error) => {
                        error.step = j;
                        run.fell = Some(fell(Fall::Domain { error }));
                        return run;
                    }
                };
            if !((record.touchdown.t - t).abs() <= TOUCHDOWN_AGREEMENT) {
                run.fell = Some(fell(Fall::Internal {
                    message: format!(
                        "the model touches down at {} s, the foot met the ground at {t} s",
                        record.touchdown.t
                    ),
                }));
                return run;
            }
            let reference = self.references()[j + 1];
            let d = law::criteria_distance(base, &record.apex, &reference);
            let (aim_distance, met) = match controller.aim(j, &x, ground) {
                Aim::Target => (None, d.is_some_and(|d| d <= tolerance)),
                Aim::Apex(a) => {
                    let e = law::criteria_distance(base, &record.apex, &a);
                    (e, e.is_some_and(|e| e <= tolerance))
                }
                Aim::NoLaw(_) => (None, false),
            };
            run.met += usize::from(met);
            run.steps.push(BlindStep {
                step: j + 1,
                ground,
                touchdown_time: t,
                in_law: policy.covers(t),
                controls: c,
                apex: record.apex,
                criteria_distance: d,
                aim_distance,
                met,
                record,
            });
            x = run.steps[j].apex;
        }
        run.completed = true;
        run
    }
}

/// The a-posteriori tolerance of a time-based table: for every inner row, the criteria
/// distance of one blind step on that row's ground under the table without the row (a table
/// of half the density there) to what the law means that step to reach: `x*_1` for a one-step
/// law, the row's own next apex for a longer one. The largest, the miss of a coarser law,
/// bounds the full table's (for a smooth law about a quarter of it). `None` with fewer than
/// three rows or where a step falls.
pub fn miss_bound(sim: &Simulator, table: &TimeTable) -> Option<f64> {
    if table.rows.len() < 3 {
        return None;
    }
    let one_step = sim.map().horizon == 1;
    let mut worst = 0.0f64;
    for k in 1..table.rows.len() - 1 {
        let law = table.without(k).law();
        let run = sim.run_blind(&law, &[table.rows[k].ground], 1, f64::INFINITY);
        let step = run.steps.first()?;
        let miss = if one_step {
            step.criteria_distance?
        } else {
            law::criteria_distance(sim.map(), &step.apex, &table.rows[k].apex)?
        };
        worst = worst.max(miss);
    }
    Some(worst)
}

/// Survival at one amplitude: how many of the seeded terrains each policy runs to the end.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SurvivalRow {
    /// Every step's height is uniform on `[-amplitude, amplitude]` (m).
    pub amplitude: f64,
    /// Runs of the time-based law that took every step.
    pub time_based: usize,
    /// Runs of leg placement (the reference controls) that took every step.
    pub leg_placement: usize,
    /// Runs of the time-based law in which every step met its target.
    pub time_based_on_target: usize,
}

/// Survival against amplitude: at each amplitude, `seeds` terrains
/// `random:uniform:A:seed=s` (`s` = 0, 1, …), each run `steps` steps by the time-based
/// `law` and by leg placement `fixed` (the reference's controls, or a maneuver's
/// [`Scheduled`]). Runs are independent and collected in order, so the thread count never
/// changes the rows.
pub fn survival(
    sim: &Simulator,
    law: &dyn Controller,
    fixed: &dyn Controller,
    amplitudes: &[f64],
    seeds: u64,
    steps: usize,
    tolerance: f64,
) -> Vec<SurvivalRow> {
    amplitudes
        .iter()
        .map(|&amplitude| {
            let outcomes: Vec<(bool, bool, bool)> = (0..seeds)
                .into_par_iter()
                .map(|seed| {
                    let terrain = RandomTerrain {
                        draw: Draw::Uniform { amplitude },
                        seed,
                    }
                    .heights(steps);
                    let t = sim.run_blind(law, &terrain, steps, tolerance);
                    let f = sim.run_blind(fixed, &terrain, steps, tolerance);
                    (t.completed, f.completed, t.completed && t.met == steps)
                })
                .collect();
            SurvivalRow {
                amplitude,
                time_based: outcomes.iter().filter(|o| o.0).count(),
                leg_placement: outcomes.iter().filter(|o| o.1).count(),
                time_based_on_target: outcomes.iter().filter(|o| o.2).count(),
            }
        })
        .collect()
}
