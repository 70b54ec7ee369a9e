//! `slipc timelaw` (docs/terrain.md): the time-based law of a problem — the first step's
//! controls against the time since apex over a range of ground heights — computed, checked
//! (where the law exists, where two heights touch down at the same time), exported (the
//! document and a CSV of the table), run on seeded terrain it does not see beside
//! fixed-control leg placement, and its survival against the terrain's amplitude.
//!
//! Owns the request (the heights `FROM:TO:STEP` within `deadbeat::time_based::MAX_ROWS`, a
//! run's steps, the study's size within [`super::limits`], one table held every step only for
//! a one-step law without a maneuver), leg placement (the reference's controls, or a
//! maneuver's as planned on flat ground), the document and the exit status (0 the law exists and a run asked
//! for completed, 1 the law fails somewhere in the range or the time-based run fell, 2 the
//! spec or the arguments). The table is `deadbeat::time_based`'s, the runs `sim::blind`'s; it
//! must not render text.

use std::path::Path;

use serde::Serialize;
use serde_json::Value;

use super::files::{FileOut, cannot_write};
use super::limits::{self, MAX_STUDY_STEPS};
use super::simulate::TerrainRequest;
use super::spec::Loaded;
use crate::commands::files::Figures;
use crate::deadbeat::time_based::{self, MAX_ROWS, TimeLawError, TimeRow, TimeTable};
use crate::lower::TargetMap;
use crate::model::Apex;
use crate::report::Failure;
use crate::sim::Simulator;
use crate::sim::blind::{self, BlindRun, Controller, Fixed, Retabulated, Scheduled, SurvivalRow};

/// The heights of a table: `from`, `from + step`, … up to `to` (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GroundRange {
    pub from: f64,
    pub to: f64,
    pub step: f64,
}

/// A length as the spec language reads it (`-10cm`; bare numbers m).
fn length(text: &str) -> Result<f64, String> {
    crate::check::units::si_value(text, crate::check::units::Dim::LENGTH).map_err(|e| e.to_string())
}

impl GroundRange {
    /// Read `FROM:TO:STEP`, each a length (`-30cm:6cm:1cm`, bare numbers m).
    pub fn parse(flag: &str, text: &str) -> Result<GroundRange, Failure> {
        let parts: Vec<&str> = text.split(':').map(str::trim).collect();
        let [from, to, step] = parts.as_slice() else {
            return Err(Failure::argument(format!(
                "{flag} `{text}`: expected FROM:TO:STEP, three lengths such as `-30cm:6cm:1cm`"
            )));
        };
        let read = |what: &str, s: &str| {
            length(s).map_err(|e| Failure::argument(format!("{flag} `{text}`: {what} `{s}`: {e}")))
        };
        GroundRange {
            from: read("FROM", from)?,
            to: read("TO", to)?,
            step: read("STEP", step)?,
        }
        .checked(flag)
    }

    /// The range if it gives from 2 to `MAX_ROWS` heights within ±`limits::MAX_DELTA` m.
    pub fn checked(self, flag: &str) -> Result<GroundRange, Failure> {
        let GroundRange { from, to, step } = self;
        let within = |v: f64| v.abs() <= limits::MAX_DELTA;
        if !(within(from) && within(to) && from < to) {
            return Err(Failure::argument(format!(
                "{flag}: FROM ({from} m) must be below TO ({to} m), both within ±{} m",
                limits::MAX_DELTA
            )));
        }
        if !(step > 0.0) {
            return Err(Failure::argument(format!(
                "{flag}: STEP must be positive, found {step} m"
            )));
        }
        let count = ((to - from) / step + 1e-9).floor() + 1.0;
        if !(count <= MAX_ROWS as f64) {
            return Err(Failure::argument(format!(
                "{flag}: {from} m to {to} m by {step} m is {count} heights, beyond the {MAX_ROWS} a table may hold"
            )));
        }
        Ok(self)
    }

    /// The heights, from `from` by `step` while not above `to` (to a billionth of a step),
    /// each rounded to a picometre (far below any length the model resolves) so that
    /// `-30cm:6cm:1cm` holds 0.08 m and not 0.08000000000000002 m, and a range across 0 holds
    /// the reference's flat ground exactly.
    pub fn heights(&self) -> Vec<f64> {
        let n = ((self.to - self.from) / self.step + 1e-9).floor().max(0.0) as usize;
        (0..=n.min(MAX_ROWS - 1))
            .map(|k| {
                let h = ((self.from + self.step * k as f64) * 1e12).round() / 1e12;
                // `-0.0` rounds to itself: the flat ground is `0.0`.
                if h == 0.0 { 0.0 } else { h }
            })
            .collect()
    }
}

/// Where each step's table is made: once at the reference apex, or afresh at every apex
/// reached (the controller knows its own apex, never the ground), over every height of the
/// range or over those the law reaches from that apex.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TableAt {
    Reference,
    Apex,
    /// At every apex reached, over the longest run of heights where the law exists there
    /// (`time_based::tabulate_reachable`).
    Reachable,
}

impl TableAt {
    /// `reference`, `apex` or `reachable`, as the CLI and Python spell them.
    pub fn parse(flag: &str, text: &str) -> Result<TableAt, Failure> {
        match text {
            "reference" => Ok(TableAt::Reference),
            "apex" => Ok(TableAt::Apex),
            "reachable" => Ok(TableAt::Reachable),
            other => Err(Failure::argument(format!(
                "{flag} `{other}`: expected \"apex\" (a table at every apex reached), \"reachable\" (a table at every apex reached, over the heights its law reaches) or \"reference\" (one table, at the reference apex)"
            ))),
        }
    }
}

/// A run on terrain the controller does not see.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRequest {
    pub terrain: TerrainRequest,
    /// The terrain as the front end gave it, echoed in the document.
    pub text: String,
    pub steps: usize,
}

/// Survival against amplitude: `seeds` terrains `random:uniform:A:seed=0…` per amplitude.
#[derive(Debug, Clone, PartialEq)]
pub struct SurvivalRequest {
    pub amplitudes: Vec<f64>,
    pub seeds: u64,
    pub steps: usize,
}

impl SurvivalRequest {
    /// The amplitudes of a study, each a length (`4cm`; bare numbers m).
    pub fn amplitudes<S: AsRef<str>>(flag: &str, texts: &[S]) -> Result<Vec<f64>, Failure> {
        texts
            .iter()
            .map(|t| {
                let t = t.as_ref();
                length(t.trim()).map_err(|e| Failure::argument(format!("{flag} `{t}`: {e}")))
            })
            .collect()
    }
}

/// What `timelaw` is asked.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeLawRequest {
    pub grounds: GroundRange,
    pub table_at: TableAt,
    /// A step meets its target within this criteria distance; default the table's
    /// a-posteriori bound.
    pub tolerance: Option<f64>,
    pub run: Option<RunRequest>,
    pub survival: Option<SurvivalRequest>,
    /// Overrides (`NAME=VALUE`, as `--set`) of the world's model only: the runs and the
    /// survival study take place in a model the controller does not know (its table, its
    /// targets and leg placement's controls are the spec's). Empty: the world is the spec.
    pub world_set: Vec<String>,
}

/// The most amplitudes of a survival study.
pub const MAX_AMPLITUDES: usize = 100;

/// Refuse what the request cannot ask (`flags` names the arguments as the front end does).
pub fn validate(r: &TimeLawRequest, flags: &Flags) -> Result<(), Failure> {
    if !r.world_set.is_empty() && r.run.is_none() && r.survival.is_none() {
        return Err(Failure::argument(format!(
            "{}: the world's model is where runs take place: ask for a run ({}) or a survival study ({})",
            flags.world_set, flags.terrain, flags.survival
        )));
    }
    if let Some(t) = r.tolerance
        && !(t > 0.0 && t.is_finite())
    {
        return Err(Failure::argument(format!(
            "{} must be a positive number, found {t}",
            flags.tolerance
        )));
    }
    if let Some(run) = &r.run {
        limits::steps(flags.steps, run.steps)?;
    }
    if let Some(s) = &r.survival {
        limits::steps(flags.steps, s.steps)?;
        if s.amplitudes.is_empty() || s.amplitudes.len() > MAX_AMPLITUDES {
            return Err(Failure::argument(format!(
                "{}: from 1 to {MAX_AMPLITUDES} amplitudes, found {}",
                flags.survival,
                s.amplitudes.len()
            )));
        }
        if let Some(a) = s
            .amplitudes
            .iter()
            .find(|a| !(**a >= 0.0 && **a <= limits::MAX_DELTA))
        {
            return Err(Failure::argument(format!(
                "{}: an amplitude must be from 0 to {} m, found {a}",
                flags.survival,
                limits::MAX_DELTA
            )));
        }
        let total = (s.seeds as u128) * (s.steps as u128) * (s.amplitudes.len() as u128) * 2;
        if s.seeds == 0 || total > MAX_STUDY_STEPS as u128 {
            return Err(Failure::argument(format!(
                "{} {} x {} {} x {} amplitudes x 2 policies must be from 1 to {MAX_STUDY_STEPS} simulated steps",
                flags.seeds,
                s.seeds,
                flags.steps,
                s.steps,
                s.amplitudes.len()
            )));
        }
    }
    Ok(())
}

/// The world's model: `None` when it is the spec's, else the problem lowered from the spec with
/// `world_set` applied on top of its own overrides, and those overrides. A name or value the
/// spec refuses is a failure naming the flag.
fn world(
    l: &Loaded,
    map: &TargetMap,
    world_set: &[String],
    flags: &Flags,
) -> Result<Option<(TargetMap, Vec<crate::syntax::overrides::Override>)>, Failure> {
    if world_set.is_empty() {
        return Ok(None);
    }
    let source = super::spec::Source::Bytes {
        bytes: l.source.as_bytes(),
        name: &l.path,
    };
    // The loader says a value "was set by --set NAME=VALUE"; here it was set by the world's flag.
    let by = format!("set by {} ", flags.world_set);
    let says = |t: &str| t.replace("set by --set ", &by);
    let named = |mut f: Failure| {
        f.message = says(&f.message);
        f.hint = f.hint.as_deref().map(says);
        f.rendered = f.rendered.as_deref().map(says);
        f
    };
    let w = super::spec::load_from(source, world_set, false).map_err(named)?;
    let p = super::spec::problem(&w, Some(&map.problem.name)).map_err(named)?;
    let lowered = super::spec::lower(&w, p).map_err(named)?;
    Ok(Some((lowered, w.overrides.clone())))
}

/// The names a front end gives the arguments, for the failures' words.
#[derive(Debug, Clone, Copy)]
pub struct Flags {
    pub ground: &'static str,
    pub steps: &'static str,
    pub tolerance: &'static str,
    pub survival: &'static str,
    pub seeds: &'static str,
    pub figure: &'static str,
    pub terrain: &'static str,
    pub world_set: &'static str,
}

impl Flags {
    pub const CLI: Flags = Flags {
        ground: "--ground",
        steps: "--steps",
        tolerance: "--tolerance",
        survival: "--survival",
        seeds: "--seeds",
        figure: "--figure",
        terrain: "--terrain",
        world_set: "--world-set",
    };
    pub const PYTHON: Flags = Flags {
        ground: "ground",
        steps: "steps",
        tolerance: "tolerance",
        survival: "survival",
        seeds: "seeds",
        figure: "figure",
        terrain: "terrain",
        world_set: "world_set",
    };
}

/// One interval of heights on which the law was solved at every height of the range.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Interval {
    pub from: f64,
    pub to: f64,
}

/// A height of the range without a law, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NoLaw {
    pub ground: f64,
    pub code: &'static str,
    pub message: String,
}

/// Two heights the touchdown time cannot tell apart.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ambiguity {
    pub lower: f64,
    pub higher: f64,
    pub t_lower: f64,
    pub t_higher: f64,
    pub message: String,
}

/// The exported table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TableDoc {
    /// The names of each row's controls: the chart's four, then the actuation's.
    pub controls: Vec<&'static str>,
    pub rows: Vec<TimeRow>,
    /// Per control, the a-posteriori bound of the interpolation's error (same order).
    pub error_bound: Vec<f64>,
    /// The largest criteria distance of one blind step on an inner row's ground under the
    /// table without that row to what the law means it to reach (`x*_1`, or for a law of
    /// more than one step the row's next apex): the tolerance runs are measured against by
    /// default.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target_bound: Option<f64>,
    /// The touchdown times the table spans (s since apex): latest (lowest ground) first.
    pub times: [f64; 2],
}

/// Both policies on one terrain.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunDoc {
    /// The terrain as given (`random:uniform:5cm:seed=7` or the file's path).
    pub terrain: String,
    pub steps: usize,
    pub table_at: TableAt,
    pub tolerance: f64,
    /// The lateral position of the run's last target apex `x*_K` (m): a lane change's new lane.
    pub target_y: f64,
    pub time_based: BlindRun,
    /// Fixed-control leg placement: the reference's controls every step (along a maneuver,
    /// the controls of the maneuver as planned on flat ground).
    pub leg_placement: BlindRun,
}

/// Survival against amplitude.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SurvivalDoc {
    pub steps: usize,
    pub seeds: u64,
    pub table_at: TableAt,
    pub tolerance: f64,
    pub rows: Vec<SurvivalRow>,
    /// The largest amplitude at which every run of each policy took every step (absent when
    /// none did).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_based_survives_to: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub leg_placement_survives_to: Option<f64>,
}

/// The report of `timelaw`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimeLawReport {
    pub problem: String,
    /// The apex the table is made at (the reference's `x*_0`).
    pub apex: Apex<f64>,
    /// The law's steps: a law of more than one step is re-planned at every apex, and its
    /// steps are judged against its plan's next apex for the ground met.
    pub horizon: usize,
    /// Whether the gait carries a maneuver (leg placement then follows the maneuver as
    /// planned on flat ground).
    pub maneuver: bool,
    pub ground: GroundRange,
    /// Whether the law exists at every height of the range and the touchdown time tells
    /// them apart.
    pub exists: bool,
    /// The intervals of the range where the law was solved at every height.
    pub law_exists: Vec<Interval>,
    /// Heights without a law.
    pub no_law: Vec<NoLaw>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ambiguous: Option<Ambiguity>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub table: Option<TableDoc>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub run: Option<RunDoc>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub survival: Option<SurvivalDoc>,
    /// The world's overrides (`--world-set`): the model the runs took place in differs from
    /// the controller's by these. Absent when the world is the spec.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub world_set: Vec<crate::syntax::overrides::Override>,
}

/// The report with its document, files and exit status.
pub struct TimeLawOutput {
    pub report: TimeLawReport,
    pub document: Value,
    pub files: Vec<FileOut>,
    /// 0: the law exists (and a run asked for completed under it); 1 otherwise.
    pub status: i32,
}

/// The failure words of a height without a law.
fn no_law(ground: f64, e: &TimeLawError) -> NoLaw {
    let code = match e {
        TimeLawError::Law { .. } => "law",
        TimeLawError::Domain { .. } => "domain",
        TimeLawError::Lower { .. } => "lower",
        TimeLawError::Heights { .. } => "heights",
        TimeLawError::Ambiguous { .. } => "ambiguous",
    };
    NoLaw {
        ground,
        code,
        message: e.to_string(),
    }
}

/// One CSV row per height of the table: ground (m), touchdown time (s), each control in SI
/// (angles in radians).
fn table_csv(t: &TableDoc) -> Result<Vec<u8>, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["ground_m".to_string(), "touchdown_time_s".to_string()];
    header.extend(t.controls.iter().map(|c| c.to_string()));
    w.write_record(&header)?;
    for r in &t.rows {
        let mut rec = vec![r.ground.to_string(), r.touchdown_time.to_string()];
        rec.extend(r.controls.iter().map(|c| c.to_string()));
        w.write_record(&rec)?;
    }
    w.into_inner().map_err(|e| e.into_error().into())
}

/// Compute, check and export the time-based law of `map` (a problem of `l`); run it on the
/// terrain and study its survival if asked.
pub fn run(
    l: &Loaded,
    map: &TargetMap,
    request: &TimeLawRequest,
    csv: Option<&Path>,
    figures: &Figures<'_>,
    flags: &Flags,
) -> Result<TimeLawOutput, Failure> {
    if !figures.is_empty() {
        match (&request.run, &request.survival) {
            (None, None) => {
                return Err(Failure::argument(format!(
                    "{}: the figure draws a run over rough ground ({}) or the survival study against amplitude ({}): ask for one of them",
                    flags.figure, flags.terrain, flags.survival
                )));
            }
            (Some(_), Some(_)) => {
                return Err(Failure::argument(format!(
                    "{}: the figure draws one study: the run over rough ground ({}) or the survival study ({}), not both; ask for them in two calls",
                    flags.figure, flags.terrain, flags.survival
                )));
            }
            _ => {}
        }
    }
    let wants_runs = request.run.is_some() || request.survival.is_some();
    let steers = map.horizon != 1 || map.maneuver.is_some();
    if wants_runs && steers && request.table_at == TableAt::Reference {
        return Err(Failure::argument(format!(
            "problem `{}`: one table held every step (tables at the reference apex) cannot follow a law of {} steps{}: the controls of a step then depend on the apex and the step reached; make the tables at the apex reached (the default) or over the heights its law reaches",
            map.problem.name,
            map.horizon,
            if map.maneuver.is_some() {
                " along a maneuver"
            } else {
                ""
            }
        )));
    }
    let apex = map.reference_apexes[0];
    let heights = request.grounds.heights();
    let scan = time_based::scan(map, &apex, &heights)
        .map_err(|e| Failure::argument(format!("{}: {e}", flags.ground)))?;
    let mut law_exists: Vec<Interval> = Vec::new();
    let mut missing = Vec::new();
    let mut rows = Vec::with_capacity(scan.len());
    let mut open = false;
    for (h, r) in scan {
        match r {
            Ok(row) => {
                match law_exists.last_mut() {
                    Some(i) if open => i.to = h,
                    _ => law_exists.push(Interval { from: h, to: h }),
                }
                open = true;
                rows.push(row);
            }
            Err(e) => {
                open = false;
                missing.push(no_law(h, &e));
            }
        }
    }
    let mut ambiguous = None;
    let mut table: Option<TimeTable> = None;
    if missing.is_empty() {
        match time_based::table(apex, rows) {
            Ok(t) => table = Some(t),
            Err(TimeLawError::Ambiguous {
                lower,
                higher,
                t_lower,
                t_higher,
            }) => {
                let message = TimeLawError::Ambiguous {
                    lower,
                    higher,
                    t_lower,
                    t_higher,
                }
                .to_string();
                ambiguous = Some(Ambiguity {
                    lower,
                    higher,
                    t_lower,
                    t_higher,
                    message,
                });
            }
            Err(e) => return Err(Failure::argument(format!("{}: {e}", flags.ground))),
        }
    }
    let steps = request_steps(request).max(1);
    let nominal = match &table {
        Some(_) => {
            Some(Simulator::new(map, steps).map_err(|e| super::simulate::sim_failure(&e, l))?)
        }
        None => None,
    };
    // The world the runs take place in: the spec's model, or the spec's with the world's
    // overrides, aiming at the spec's targets (the controller's).
    let world_map = world(l, map, &request.world_set, flags)?;
    let sim = match (&nominal, &world_map) {
        (Some(n), Some((w, _))) => Some(
            Simulator::new(w, steps)
                .map_err(|e| super::simulate::sim_failure(&e, l))?
                .with_references(n.references().to_vec()),
        ),
        (n, _) => n.clone(),
    };
    let mut status = 0;
    let mut table_doc = None;
    let mut run_doc = None;
    let mut survival_doc = None;
    if let (Some(t), Some(sim), Some(nominal)) = (&table, &sim, &nominal) {
        // The table's own bound, in the controller's model.
        let target_bound = blind::miss_bound(nominal, t);
        let tolerance = request.tolerance.or(target_bound).unwrap_or(1e-3);
        let mut controls: Vec<&'static str> = map.chart.names().to_vec();
        controls.extend(map.slip.actuation.names());
        let (first, last) = (&t.rows[0], &t.rows[t.rows.len() - 1]);
        table_doc = Some(TableDoc {
            controls,
            rows: t.rows.clone(),
            error_bound: t.error_bound.clone(),
            target_bound,
            times: [first.touchdown_time, last.touchdown_time],
        });
        let one = t.law();
        let each = Retabulated {
            plans: nominal,
            grounds: heights.clone(),
            reachable: request.table_at == TableAt::Reachable,
        };
        let controller: &dyn Controller = match request.table_at {
            TableAt::Reference => &one,
            TableAt::Apex | TableAt::Reachable => &each,
        };
        let fixed = leg_placement(map, nominal)?;
        let fixed: &dyn Controller = match &fixed {
            LegPlacement::Fixed(f) => f,
            LegPlacement::Scheduled(s) => s,
        };
        if let Some(r) = &request.run {
            let terrain = r.terrain.heights(r.steps)?;
            let time_based = sim.run_blind(controller, &terrain, r.steps, tolerance);
            let leg_placement = sim.run_blind(fixed, &terrain, r.steps, tolerance);
            if !time_based.completed {
                status = 1;
            }
            run_doc = Some(RunDoc {
                terrain: r.text.clone(),
                steps: r.steps,
                table_at: request.table_at,
                tolerance,
                target_y: sim.references().get(r.steps).map_or(0.0, |a| a.y),
                time_based,
                leg_placement,
            });
        }
        if let Some(s) = &request.survival {
            let rows = blind::survival(
                sim,
                controller,
                fixed,
                &s.amplitudes,
                s.seeds,
                s.steps,
                tolerance,
            );
            let all = s.seeds as usize;
            let survives_to = |pick: fn(&SurvivalRow) -> usize| {
                rows.iter()
                    .filter(|r| pick(r) == all)
                    .map(|r| r.amplitude)
                    .fold(None, |m: Option<f64>, a| Some(m.map_or(a, |m| m.max(a))))
            };
            survival_doc = Some(SurvivalDoc {
                steps: s.steps,
                seeds: s.seeds,
                table_at: request.table_at,
                tolerance,
                time_based_survives_to: survives_to(|r| r.time_based),
                leg_placement_survives_to: survives_to(|r| r.leg_placement),
                rows,
            });
        }
    } else {
        status = 1;
    }
    let mut files = Vec::new();
    if let (Some(r), Some(sim), false) = (&run_doc, &sim, figures.is_empty()) {
        // The time-based law's run over the terrain, leg placement on the same terrain beside it.
        let title = format!(
            "{}: time-based law on {} ({} of {} steps)",
            map.problem.name,
            r.terrain,
            r.time_based.steps.len(),
            r.steps
        );
        let figure = crate::sim::figure::Figure::of_blind_run(
            sim,
            &r.time_based,
            Some((
                if map.maneuver.is_some() {
                    "leg placement (the maneuver's flat-ground controls)"
                } else {
                    "leg placement (reference controls)"
                },
                &r.leg_placement,
            )),
            &title,
        )
        .map_err(|e| Failure::coded("figure", e.to_string(), 1))?;
        files.extend(figures.render(&figure)?);
    }
    if let Some(sv) = &survival_doc {
        let figure = crate::sim::survival_figure::Figure {
            problem: &map.problem.name,
            rows: &sv.rows,
            seeds: sv.seeds,
            steps: sv.steps,
        };
        files.extend(figures.render(&figure)?);
    }
    if let Some(path) = csv {
        let Some(t) = &table_doc else {
            return Err(Failure::coded(
                "timelaw",
                format!(
                    "--csv {}: there is no table to write: the law does not exist over the whole range (run without --csv to see where)",
                    path.display()
                ),
                1,
            ));
        };
        let bytes = table_csv(t).map_err(|e| cannot_write(path, &e))?;
        files.push(FileOut::new(
            "--csv",
            path,
            bytes,
            format!("{} rows", t.rows.len()),
        ));
    }
    let report = TimeLawReport {
        problem: map.problem.name.clone(),
        apex,
        horizon: map.horizon,
        maneuver: map.maneuver.is_some(),
        ground: request.grounds,
        exists: table_doc.is_some(),
        law_exists,
        no_law: missing,
        ambiguous,
        table: table_doc,
        run: run_doc,
        survival: survival_doc,
        world_set: world_map.map(|(_, o)| o).unwrap_or_default(),
    };
    let document = l.document(&report);
    Ok(TimeLawOutput {
        report,
        document,
        files,
        status,
    })
}

/// Leg placement, the time-based law's comparison: the reference's controls every step, or
/// along a maneuver the controls of the maneuver run on flat ground.
enum LegPlacement {
    Fixed(Fixed),
    Scheduled(Scheduled),
}

/// The leg placement of `map`'s runs, planned by `nominal` (the controller's problems): on a
/// gait without a maneuver the reference's controls; along a maneuver, the controls of the
/// first-step policy on flat ground (the maneuver as planned), or why it has none.
fn leg_placement(map: &TargetMap, nominal: &Simulator) -> Result<LegPlacement, Failure> {
    if map.maneuver.is_none() {
        return Ok(LegPlacement::Fixed(Fixed(
            map.reference_controls[0].clone(),
        )));
    }
    Scheduled::planned(nominal)
        .map(LegPlacement::Scheduled)
        .map_err(|stop| {
            Failure::coded(
                "timelaw",
                format!(
                    "problem `{}`: leg placement follows the maneuver as planned on flat ground, and the maneuver has no plan there: step {}: {}",
                    map.problem.name, stop.step, stop.reason
                ),
                1,
            )
        })
}

/// The longest run the request makes (the simulator is prepared for it).
fn request_steps(r: &TimeLawRequest) -> usize {
    let run = r.run.as_ref().map_or(0, |r| r.steps);
    let study = r.survival.as_ref().map_or(0, |s| s.steps);
    run.max(study).max(1)
}
