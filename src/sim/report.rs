//! The documents of `slipc simulate`: a run's report (`--json`), its one-row-per-step CSV,
//! and a robustness study's report, built from the library's records.
//!
//! Owns the shape of these documents (their keys and CSV columns, docs/cli.md); `command`
//! assembles them and the CLI only picks one and prints it. It must not run anything: it reads a [`Run`], a study's results
//! and the dense [`Sample`]s it is handed.

use serde::Serialize;

use super::robust::PolicyStudy;
use super::trajectory::Sample;
use super::{Disturbance, Policy, Run, RunConfig, SimStep};
use crate::diag::ErrorObject;
use crate::lower::TargetMap;
use crate::model::Apex;

/// `name +delta, …` of the nonzero deltas, or `no perturbation`.
pub fn describe(d: &[f64; 5]) -> String {
    let parts: Vec<String> = Apex::<f64>::NAMES
        .iter()
        .zip(d)
        .filter(|(_, v)| **v != 0.0)
        .map(|(n, v)| format!("{n} {v:+}"))
        .collect();
    if parts.is_empty() {
        "no perturbation".into()
    } else {
        parts.join(", ")
    }
}

/// Event times of a step since its start apex (s).
#[derive(Debug, Serialize)]
pub struct Times {
    pub touchdown: f64,
    pub bottom: f64,
    pub liftoff: f64,
    pub apex: f64,
}

/// One step as documented: the step's record, its event times and foot.
#[derive(Debug, Serialize)]
pub struct StepView<'a> {
    #[serde(flatten)]
    pub step: &'a SimStep,
    /// Event times since the step's start apex.
    pub times: Times,
    pub foot: [f64; 2],
}

/// Where and why a run stopped: the step and the one error object of every command (the
/// caller tells the library's reason through `crate::report`, which sits above this module).
#[derive(Debug, Serialize)]
pub struct StopView {
    pub step: usize,
    pub error: ErrorObject,
}

/// The report of one closed-loop run.
#[derive(Debug, Serialize)]
pub struct Report<'a> {
    pub problem: &'a str,
    pub policy: Policy,
    pub steps_requested: usize,
    pub initial: Apex<f64>,
    pub disturbances: &'a [Disturbance],
    pub steps: Vec<StepView<'a>>,
    pub completed: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop: Option<StopView>,
    /// The dense samples, when asked for (`--trajectory`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trajectory: Option<&'a [Sample]>,
    /// The names of the problem's step controls: the chart's four, then the actuation's.
    #[serde(skip)]
    pub chart: Vec<&'static str>,
    /// The initial perturbation's deltas.
    #[serde(skip)]
    pub perturbation: [f64; 5],
}

impl<'a> Report<'a> {
    /// The report of `run`; `stop` is the reason it stopped early, as the error object of
    /// the failure contract (`crate::report::Failure::stop`).
    pub fn new(
        map: &'a TargetMap,
        run: &'a Run,
        config: &'a RunConfig,
        stop: Option<ErrorObject>,
        trajectory: Option<&'a [Sample]>,
    ) -> Report<'a> {
        let (reason, stop) = match (stop, &run.stopped) {
            (Some(error), Some(s)) => (
                Some(error.message.clone()),
                Some(StopView {
                    step: s.step,
                    error,
                }),
            ),
            _ => (None, None),
        };
        Report {
            problem: &map.problem.name,
            policy: run.policy,
            steps_requested: config.steps,
            initial: run.initial,
            disturbances: &config.disturbances,
            steps: run
                .steps
                .iter()
                .map(|s| StepView {
                    step: s,
                    times: Times {
                        touchdown: s.record.touchdown.t,
                        bottom: s.record.bottom.t,
                        liftoff: s.record.liftoff.t,
                        apex: s.record.apex_time,
                    },
                    foot: s.record.foot,
                })
                .collect(),
            completed: run.completed,
            reason,
            stop,
            trajectory,
            chart: map.control_names(),
            perturbation: config.initial.0,
        }
    }
}

/// One CSV row per step (flat: the csv crate does not nest); headers carry their units,
/// angles in radians. `distance` mixes m and m/s as in Figs. 7 and 9.
#[derive(Serialize)]
struct CsvRow {
    step: usize,
    planned: bool,
    #[serde(rename = "start_time [s]")]
    start_time: f64,
    #[serde(rename = "theta [rad]")]
    theta: f64,
    #[serde(rename = "phi [rad]")]
    phi: f64,
    #[serde(rename = "kc [N/m]")]
    kc: f64,
    #[serde(rename = "kd [N/m]")]
    kd: f64,
    #[serde(rename = "x [m]")]
    x: f64,
    #[serde(rename = "xd [m/s]")]
    xd: f64,
    #[serde(rename = "y [m]")]
    y: f64,
    #[serde(rename = "yd [m/s]")]
    yd: f64,
    #[serde(rename = "z [m]")]
    z: f64,
    #[serde(rename = "ref_x [m]")]
    ref_x: f64,
    #[serde(rename = "ref_xd [m/s]")]
    ref_xd: f64,
    #[serde(rename = "ref_y [m]")]
    ref_y: f64,
    #[serde(rename = "ref_yd [m/s]")]
    ref_yd: f64,
    #[serde(rename = "ref_z [m]")]
    ref_z: f64,
    distance: f64,
    #[serde(rename = "touchdown [s]")]
    touchdown: f64,
    #[serde(rename = "bottom [s]")]
    bottom: f64,
    #[serde(rename = "liftoff [s]")]
    liftoff: f64,
    #[serde(rename = "apex_time [s]")]
    apex_time: f64,
    #[serde(rename = "foot_x [m]")]
    foot_x: f64,
    #[serde(rename = "foot_y [m]")]
    foot_y: f64,
    disturbed: bool,
}

/// One CSV row per step of `run`; an `actuation` block's controls (named `extra`: `k2…` in
/// N/m, `dl` in m) follow as last columns.
pub fn steps_csv(run: &Run, extra: &[&str]) -> Result<Vec<u8>, csv::Error> {
    let bytes = paper_steps_csv(run)?;
    if extra.is_empty() {
        return Ok(bytes);
    }
    // The paper's columns as they are, the extra ones appended: one reader, one writer.
    let mut r = csv::Reader::from_reader(bytes.as_slice());
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut head = r.headers()?.clone();
    for n in extra {
        head.push_field(&format!("{n} [{}]", if *n == "dl" { "m" } else { "N/m" }));
    }
    w.write_record(&head)?;
    for (rec, s) in r.records().zip(&run.steps) {
        let mut rec = rec?;
        for v in s.chart_controls.iter().skip(4) {
            rec.push_field(&v.to_string());
        }
        w.write_record(&rec)?;
    }
    w.into_inner()
        .map_err(|e| csv::Error::from(std::io::Error::other(e.to_string())))
}

fn paper_steps_csv(run: &Run) -> Result<Vec<u8>, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for s in &run.steps {
        let r = &s.record;
        w.serialize(CsvRow {
            step: s.step,
            planned: s.planned,
            start_time: s.start_time,
            theta: s.controls.theta,
            phi: s.controls.phi,
            kc: s.controls.kc,
            kd: s.controls.kd,
            x: s.apex.x,
            xd: s.apex.xd,
            y: s.apex.y,
            yd: s.apex.yd,
            z: s.apex.z,
            ref_x: s.reference.x,
            ref_xd: s.reference.xd,
            ref_y: s.reference.y,
            ref_yd: s.reference.yd,
            ref_z: s.reference.z,
            distance: s.distance,
            touchdown: r.touchdown.t,
            bottom: r.bottom.t,
            liftoff: r.liftoff.t,
            apex_time: r.apex_time,
            foot_x: r.foot[0],
            foot_y: r.foot[1],
            disturbed: s.disturbance.is_some(),
        })?;
    }
    w.into_inner()
        .map_err(|e| csv::Error::from(std::io::Error::other(e.to_string())))
}

/// The report of a robustness study.
#[derive(Debug, Serialize)]
pub struct StudyReport<'a> {
    pub problem: &'a str,
    pub steps: usize,
    pub runs: usize,
    pub seed: u64,
    pub noise: Apex<f64>,
    pub initial: Apex<f64>,
    pub disturbances: &'a [Disturbance],
    /// The runs' ground; absent on the reference's flat ground.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub terrain: Option<&'a super::robust::StudyTerrain>,
    pub policies: Vec<PolicyStudy>,
}
