//! `slipc simulate` (and Python's `Problem.simulate`, `Problem.robustness`): the request's
//! limits and combinations, then one closed-loop run with the files it asks for (step CSV,
//! dense trajectory CSV, figures) or a robustness study; on a declared problem the same in
//! the model's coordinates (`run_declared`, `study_declared`). The run, the study and their
//! reports are `sim::command`'s (`sim::declared`, `sim::declared_robust` for declared ones).
//!
//! Owns what a request may ask (steps, runs and study size within [`super::limits`], a
//! disturbance within the run, `both` policies only for a study, per-run outputs not with a
//! study) and the failures of the command: a simulator that cannot be prepared is the spec's
//! (exit 2), a run that stops early is still a report (the caller's exit 1). It must not
//! render text or write files.

use std::path::{Path, PathBuf};

use serde_json::Value;

use super::files::FileOut;
use super::limits::{self, MAX_RUNS, MAX_STUDY_STEPS};
use super::spec::{self, Loaded};
use crate::commands::files::Figures;
use crate::deadbeat::law::Perturbation;
use crate::lower::TargetMap;
use crate::lower::declared::DeclaredMap;
use crate::report::Failure;
use crate::sim::command::{self, SimulateError, Simulated};
use crate::sim::declared::{
    self, DeclaredDisturbance, DeclaredRun, DeclaredRunConfig, DeclaredTrajectory,
};
use crate::sim::declared_figure::DeclaredFigure;
use crate::sim::declared_robust::{self, DeclaredStudyConfig, DeclaredStudyReport};
use crate::sim::report::StudyReport;
use crate::sim::robust::{Noise, StudyConfig, StudyTerrain};
use crate::sim::terrain::{self, RandomTerrain};
use crate::sim::{Disturbance, Policy, RunConfig, SimError, Simulator};
use serde::Serialize;

/// The policy asked for: one of the two, or both (a study compares them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolicyChoice {
    FirstStep,
    Schedule,
    Both,
}

impl PolicyChoice {
    /// `first-step`, `schedule` or `both`, as the CLI and Python spell them.
    pub fn parse(flag: &str, text: &str) -> Result<PolicyChoice, Failure> {
        match text {
            "first-step" => Ok(PolicyChoice::FirstStep),
            "schedule" => Ok(PolicyChoice::Schedule),
            "both" => Ok(PolicyChoice::Both),
            other => Err(Failure::argument(format!(
                "{flag} `{other}`: expected \"first-step\", \"schedule\" or \"both\""
            ))),
        }
    }

    /// The one policy named; `both` leaves the choice to `sim::command`.
    fn named(self) -> Option<Policy> {
        match self {
            PolicyChoice::FirstStep => Some(Policy::FirstStep),
            PolicyChoice::Schedule => Some(Policy::Schedule),
            PolicyChoice::Both => None,
        }
    }
}

/// A length as the spec language reads it (`-10cm`; bare numbers m).
fn length(text: &str) -> Result<f64, String> {
    crate::check::units::si_value(text, crate::check::units::Dim::LENGTH).map_err(|e| e.to_string())
}

/// The runs a request asks for.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRequest {
    pub steps: usize,
    pub policy: Option<PolicyChoice>,
    pub initial: Perturbation,
    pub disturbances: Vec<Disturbance>,
    /// The ground the run steps on (docs/terrain.md); `None`: the reference's flat ground.
    pub terrain: Option<TerrainRequest>,
}

/// Where a run's ground heights come from: a profile file (one height per step) or a seeded
/// random profile.
#[derive(Debug, Clone, PartialEq)]
pub enum TerrainRequest {
    File(PathBuf),
    Random(RandomTerrain),
}

impl TerrainRequest {
    /// `random:uniform:AMPLITUDE[:seed=N]`, `random:normal:SIGMA[:seed=N]`, or else the path
    /// of a profile file.
    pub fn parse(flag: &str, text: &str) -> Result<TerrainRequest, Failure> {
        match RandomTerrain::parse(text, &length) {
            Some(r) => r
                .map(TerrainRequest::Random)
                .map_err(|m| Failure::argument(format!("{flag}: {m}"))),
            None if text.trim().is_empty() => Err(Failure::argument(format!(
                "{flag}: give a profile file or `random:uniform:AMPLITUDE[:seed=N]`"
            ))),
            None => Ok(TerrainRequest::File(PathBuf::from(text))),
        }
    }

    /// The heights of a run of `steps` steps: the file read and parsed (a located `terrain`
    /// failure, exit 2), or the seeded draws.
    pub fn heights(&self, steps: usize) -> Result<Vec<f64>, Failure> {
        match self {
            TerrainRequest::Random(r) => Ok(r.heights(steps)),
            TerrainRequest::File(path) => {
                let bytes = super::files::read(path)?;
                let shown = path.display().to_string();
                let text = String::from_utf8(bytes).map_err(|e| {
                    Failure::coded("terrain", format!("{shown}: not UTF-8 text ({e})"), 2)
                })?;
                terrain::parse(&text, &length).map_err(|e| Failure::terrain(&shown, &e))
            }
        }
    }
}

/// A robustness study's draws.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StudyRequest {
    pub noise: Noise,
    pub runs: usize,
    pub seed: u64,
}

/// The files and extras of one run.
#[derive(Debug, Clone, Default)]
pub struct RunOutputs<'a> {
    /// One row per step.
    pub csv: Option<&'a Path>,
    /// The dense trajectory, one row per sample.
    pub trajectory_csv: Option<&'a Path>,
    /// The dense samples in the document (`trajectory`).
    pub trajectory: bool,
    /// Figures, each with its format (`files::figure_format`), and their options.
    pub figures: Figures<'a>,
    /// The figures' title (default: problem, policy and perturbation).
    pub title: Option<String>,
}

impl RunOutputs<'_> {
    fn any(&self) -> bool {
        self.csv.is_some()
            || self.trajectory_csv.is_some()
            || self.trajectory
            || !self.figures.is_empty()
    }
}

/// Refuse what the request cannot ask: steps, disturbances and the study beyond their limits,
/// `both` without a study, per-run outputs with one. `flags` names the arguments as the front
/// end calls them (`--steps` or `steps`, …).
pub fn validate(
    run: &RunRequest,
    study: Option<&StudyRequest>,
    outputs: &RunOutputs<'_>,
    flags: &Flags,
) -> Result<(), Failure> {
    limits::steps(flags.steps, run.steps)?;
    if let Some(d) = run.disturbances.iter().find(|d| d.step > run.steps) {
        return Err(Failure::argument(format!(
            "{} {}: a run of {} steps reaches apexes 1 to {}",
            flags.disturb, d.step, run.steps, run.steps
        )));
    }
    match study {
        Some(s) => {
            if s.runs == 0 || s.runs > MAX_RUNS {
                return Err(Failure::argument(format!(
                    "{} must be from 1 to {MAX_RUNS}, found {}",
                    flags.runs, s.runs
                )));
            }
            let policies = study_policies(run.policy).len();
            if s.runs.saturating_mul(run.steps).saturating_mul(policies) > MAX_STUDY_STEPS {
                return Err(Failure::argument(format!(
                    "{} {} x {} {} x {policies} polic{} is beyond the limit of {MAX_STUDY_STEPS} simulated steps per study",
                    flags.runs,
                    s.runs,
                    flags.steps,
                    run.steps,
                    if policies == 1 { "y" } else { "ies" }
                )));
            }
            if outputs.any() {
                return Err(Failure::argument(format!(
                    "{} describe one run: drop them or drop {}",
                    flags.outputs, flags.noise
                )));
            }
        }
        None if run.policy == Some(PolicyChoice::Both) => {
            return Err(Failure::argument(format!(
                "{} both is for robustness studies (with {})",
                flags.policy, flags.noise
            )));
        }
        None => {}
    }
    Ok(())
}

/// The names a front end gives the arguments, for the failures' words.
#[derive(Debug, Clone, Copy)]
pub struct Flags {
    pub steps: &'static str,
    pub disturb: &'static str,
    pub runs: &'static str,
    pub noise: &'static str,
    pub policy: &'static str,
    pub outputs: &'static str,
    pub terrain: &'static str,
}

impl Flags {
    pub const CLI: Flags = Flags {
        steps: "--steps",
        disturb: "--disturb",
        runs: "--runs",
        noise: "--noise",
        policy: "--policy",
        outputs: "--csv, --trajectory-csv, --trajectory and --figure",
        terrain: "--terrain",
    };
    pub const PYTHON: Flags = Flags {
        steps: "steps",
        disturb: "disturb at step",
        runs: "runs",
        noise: "noise",
        policy: "policy",
        outputs: "csv, trajectory_csv, trajectory and figure",
        terrain: "terrain",
    };
}

/// The policies a study compares: the one named, else both.
pub fn study_policies(choice: Option<PolicyChoice>) -> Vec<Policy> {
    command::study_policies(choice.and_then(PolicyChoice::named))
}

/// The simulator of `map` for `steps` steps; a problem it cannot run is the spec's failure.
pub fn simulator(l: &Loaded, map: &TargetMap, steps: usize) -> Result<Simulator, Failure> {
    Simulator::new(map, steps).map_err(|e| sim_failure(&e, l))
}

/// A failure of the simulator, as every command tells it.
pub fn sim_failure(e: &SimError, l: &Loaded) -> Failure {
    match e {
        SimError::Lower(e) => spec::lower_failure(e, l),
        other => Failure::argument(other.to_string()),
    }
}

/// One run with its document and files.
pub struct RunOutput<'m> {
    pub simulated: Simulated<'m>,
    /// The `--json` document.
    pub document: Value,
    pub files: Vec<FileOut>,
    /// Whether every step was taken (exit 0, else 1).
    pub completed: bool,
}

/// One closed-loop run of a validated request on `map` (a problem of `l`).
pub fn run<'m>(
    l: &Loaded,
    map: &'m TargetMap,
    request: &RunRequest,
    outputs: &RunOutputs<'_>,
) -> Result<RunOutput<'m>, Failure> {
    let mut sim = simulator(l, map, request.steps)?;
    if let Some(t) = &request.terrain {
        sim = sim.with_terrain(t.heights(request.steps)?);
    }
    let config = RunConfig {
        steps: request.steps,
        policy: command::run_policy(request.policy.and_then(PolicyChoice::named)),
        initial: request.initial,
        disturbances: request.disturbances.clone(),
    };
    let dense = outputs.trajectory || outputs.trajectory_csv.is_some();
    let s = command::simulate(map, sim, config, dense).map_err(|e| match e {
        SimulateError::Sim(e) => sim_failure(&e, l),
        e @ SimulateError::Trajectory(_) => Failure::coded("figure", e.to_string(), 1),
    })?;
    let mut files = Vec::new();
    if let Some(path) = outputs.csv {
        let bytes = s
            .steps_csv()
            .map_err(|e| super::files::cannot_write(path, &e))?;
        let n = s.run.steps.len();
        let what = format!("{n} step{}", if n == 1 { "" } else { "s" });
        files.push(FileOut::new("--csv", path, bytes, what));
    }
    if let Some(path) = outputs.trajectory_csv {
        let bytes = s
            .trajectory_csv()
            .map_err(|e| super::files::cannot_write(path, &e))?;
        let what = format!("{} samples", s.samples.len());
        files.push(FileOut::new("--trajectory-csv", path, bytes, what));
    }
    if !outputs.figures.is_empty() {
        let title = outputs.title.clone().unwrap_or_else(|| s.title());
        let figure = s
            .figure(&title)
            .map_err(|e| Failure::coded("figure", e.to_string(), 1))?;
        files.extend(outputs.figures.render(&figure)?);
    }
    let stop = s
        .run
        .stopped
        .as_ref()
        .map(|st| Failure::stop(&st.reason).object());
    let document = l.document(&s.report(stop, outputs.trajectory));
    let completed = s.run.completed;
    Ok(RunOutput {
        simulated: s,
        document,
        files,
        completed,
    })
}

/// A study's ground from a request's terrain, for runs of `steps` steps: a file is every run's
/// profile (read here, a located `terrain` failure), a random profile drawn for each run.
fn study_terrain(
    terrain: Option<&TerrainRequest>,
    steps: usize,
) -> Result<Option<StudyTerrain>, Failure> {
    Ok(match terrain {
        None => None,
        Some(TerrainRequest::Random(terrain)) => Some(StudyTerrain::Drawn { terrain: *terrain }),
        Some(t @ TerrainRequest::File(_)) => Some(StudyTerrain::Profile {
            heights: t.heights(steps)?,
        }),
    })
}

/// The study a validated request asks for: its runs, draws and ground. A terrain file is every
/// run's ground (read here, a located `terrain` failure); a random profile is drawn afresh for
/// each run (run `r` on stream `r` of its seed: `random:uniform:2cm:seed=0` is then the
/// distribution of a survival study, not one ground).
pub fn study_config(request: &RunRequest, study: &StudyRequest) -> Result<StudyConfig, Failure> {
    let terrain = study_terrain(request.terrain.as_ref(), request.steps)?;
    Ok(StudyConfig {
        steps: request.steps,
        runs: study.runs,
        seed: study.seed,
        noise: study.noise,
        initial: request.initial,
        disturbances: request.disturbances.clone(),
        terrain,
    })
}

/// A robustness study of a validated request ([`study_config`]); `policy` is told each policy
/// as its runs start, `progress` once per finished run.
pub fn study<'a>(
    l: &Loaded,
    map: &'a TargetMap,
    config: &'a StudyConfig,
    choice: Option<PolicyChoice>,
    policy: &mut dyn FnMut(Policy),
    progress: &(dyn Fn() + Sync),
) -> Result<StudyReport<'a>, Failure> {
    let sim = simulator(l, map, config.steps)?;
    command::study(map, &sim, config, &study_policies(choice), policy, progress)
        .map_err(|e| sim_failure(&e, l))
}

/// A closed-loop run asked of a declared problem: the built-in request's steps and policy,
/// with the perturbation and disturbances in the model's own coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct DeclaredRunRequest {
    pub steps: usize,
    pub policy: Option<PolicyChoice>,
    pub initial: Vec<f64>,
    pub disturbances: Vec<DeclaredDisturbance>,
    /// The ground the run steps on, for a model that reads `ground` (docs/models.md, "The
    /// ground"); `None`: the reference's flat ground.
    pub terrain: Option<TerrainRequest>,
}

/// `STEP:name=delta,…` in the model's coordinates (`1:xd=-0.02`).
pub fn declared_disturbance(
    map: &DeclaredMap,
    flag: &str,
    text: &str,
) -> Result<DeclaredDisturbance, Failure> {
    let (step, deltas) = text.split_once(':').ok_or_else(|| {
        Failure::argument(format!(
            "{flag} `{text}` is not `STEP:name=delta,…` (e.g. `1:{}=0.02`)",
            map.coordinate_names().first().copied().unwrap_or("x")
        ))
    })?;
    let step = step.trim().parse::<usize>().map_err(|_| {
        Failure::argument(format!(
            "{flag} `{text}`: `{}` is not a step number (0, 1, 2, …)",
            step.trim()
        ))
    })?;
    Ok(DeclaredDisturbance {
        step,
        delta: super::declared::perturbation_text(map, flag, deltas)?,
    })
}

/// A robustness study asked of a declared problem: the noise per section coordinate (SI),
/// the runs and the seed.
#[derive(Debug, Clone, PartialEq)]
pub struct DeclaredStudyRequest {
    pub noise: Vec<f64>,
    pub runs: usize,
    pub seed: u64,
}

/// `SIGMA` for every section coordinate of the declared model (a bare number, SI in each
/// coordinate's unit) or `name=sigma,…` (others 0; numbers or text with a unit), each finite
/// and at least 0, within the request limits.
pub fn declared_noise_text(map: &DeclaredMap, flag: &str, text: &str) -> Result<Vec<f64>, Failure> {
    let n = map.coordinate_names().len();
    let sigma = match text.trim().parse::<f64>() {
        Ok(s) => vec![s; n],
        Err(_) => super::declared::perturbation_text(map, flag, text)?,
    };
    declared_sigmas(map, flag, sigma)
}

/// [`declared_noise_text`] from sigmas by name (Python's `noise={…}`).
pub fn declared_noise(
    map: &DeclaredMap,
    flag: &str,
    named: &[(String, super::values::Quantity)],
) -> Result<Vec<f64>, Failure> {
    let sigma = super::declared::perturbation(map, flag, named)?;
    declared_sigmas(map, flag, sigma)
}

fn declared_sigmas(map: &DeclaredMap, flag: &str, sigma: Vec<f64>) -> Result<Vec<f64>, Failure> {
    let names = map.coordinate_names();
    if let Some((k, s)) = sigma
        .iter()
        .enumerate()
        .find(|(_, s)| !(s.is_finite() && **s >= 0.0))
    {
        return Err(Failure::argument(format!(
            "{flag}: {} = {s}: a standard deviation must be finite and at least 0",
            names[k]
        )));
    }
    let m = map.model();
    let unit = |i: usize| m.vars[m.coords[i]].unit.clone();
    limits::deltas_in(flag, &names, &unit, &sigma)?;
    Ok(sigma)
}

/// What a declared run cannot ask, and the request's limits: a ground for a model that never
/// reads `ground` (refused in words, never ignored); a
/// study's runs and simulated steps are bounded as the built-in's, and its runs write no
/// files; `both` is for studies.
pub fn validate_declared(
    map: &DeclaredMap,
    request: &DeclaredRunRequest,
    study: Option<&DeclaredStudyRequest>,
    outputs: &RunOutputs<'_>,
    flags: &Flags,
) -> Result<(), Failure> {
    limits::steps(flags.steps, request.steps)?;
    if request.terrain.is_some() && !map.model().reads_ground {
        return Err(Failure::argument(format!(
            "{}: {}",
            flags.terrain,
            crate::lower::LowerError::GroundNotRead(map.model().name.clone())
        )));
    }
    match study {
        Some(s) => {
            if s.runs == 0 || s.runs > MAX_RUNS {
                return Err(Failure::argument(format!(
                    "{} must be from 1 to {MAX_RUNS}, found {}",
                    flags.runs, s.runs
                )));
            }
            let policies = study_policies(request.policy).len();
            if s.runs
                .saturating_mul(request.steps)
                .saturating_mul(policies)
                > MAX_STUDY_STEPS
            {
                return Err(Failure::argument(format!(
                    "{} {} x {} {} x {policies} polic{} is beyond the limit of {MAX_STUDY_STEPS} simulated steps per study",
                    flags.runs,
                    s.runs,
                    flags.steps,
                    request.steps,
                    if policies == 1 { "y" } else { "ies" }
                )));
            }
            if outputs.any() {
                return Err(Failure::argument(format!(
                    "{} describe one run: drop them or drop {}",
                    flags.outputs, flags.noise
                )));
            }
        }
        None if request.policy == Some(PolicyChoice::Both) => {
            return Err(Failure::argument(format!(
                "{} both is for robustness studies (with {})",
                flags.policy, flags.noise
            )));
        }
        None => {}
    }
    if let Some(d) = request.disturbances.iter().find(|d| d.step > request.steps) {
        return Err(Failure::argument(format!(
            "{} {}: a run of {} steps reaches sections 1 to {}",
            flags.disturb, d.step, request.steps, request.steps
        )));
    }
    Ok(())
}

/// The robustness study `study` of a declared request validated with it
/// ([`validate_declared`]) on `map` (a problem of `l`): R runs under each policy of the
/// request (both when none is named), on the same draws, from its perturbation and
/// disturbances.
pub fn study_declared(
    l: &Loaded,
    map: &DeclaredMap,
    request: &DeclaredRunRequest,
    study: &DeclaredStudyRequest,
    policy: &mut dyn FnMut(Policy),
    progress: &(dyn Fn() + Sync),
) -> Result<DeclaredStudyReport, Failure> {
    let config = DeclaredStudyConfig {
        steps: request.steps,
        runs: study.runs,
        seed: study.seed,
        noise: study.noise.clone(),
        initial: request.initial.clone(),
        disturbances: request.disturbances.clone(),
        terrain: study_terrain(request.terrain.as_ref(), request.steps)?,
    };
    let policies = study_policies(request.policy);
    declared_robust::studies(map, &config, &policies, policy, progress)
        .map_err(|e| sim_failure(&e, l))
}

/// The document of a declared run (`simulate --json` on a declared problem;
/// docs/schema/simulate_declared.json).
#[derive(Debug, Serialize)]
pub struct DeclaredRunDocument<'a> {
    pub problem: &'a str,
    pub model: &'a str,
    pub horizon: usize,
    #[serde(flatten)]
    pub run: &'a DeclaredRun,
    /// Where and why the run stopped early, as every failure is told (absent when it
    /// completed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop: Option<DeclaredStop>,
    /// The dense samples, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trajectory: Option<&'a DeclaredTrajectory>,
}

/// The step a declared run could not take, and the failure.
#[derive(Debug, Serialize)]
pub struct DeclaredStop {
    pub step: usize,
    pub error: crate::diag::ErrorObject,
}

/// One run of a declared problem with its document and files.
pub struct DeclaredRunOutput {
    pub run: DeclaredRun,
    pub trajectory: Option<DeclaredTrajectory>,
    pub document: Value,
    pub files: Vec<FileOut>,
    /// Whether every step was taken (exit 0, else 1).
    pub completed: bool,
}

/// `name [unit]`, or the name alone for a dimensionless quantity.
fn header(name: &str, unit: &str) -> String {
    if unit.is_empty() || unit == "1" {
        name.to_string()
    } else {
        format!("{name} [{unit}]")
    }
}

/// One row per step: times, the section reached, the distances, the controls applied.
fn declared_steps_csv(map: &DeclaredMap, run: &DeclaredRun) -> Result<Vec<u8>, csv::Error> {
    let m = map.model();
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut head = vec![
        "step".to_string(),
        "planned".into(),
        "start_time [s]".into(),
        "duration [s]".into(),
    ];
    head.extend(
        m.coords
            .iter()
            .map(|&i| header(&m.vars[i].name, &m.vars[i].unit)),
    );
    head.push("distance".into());
    head.push("criteria_distance".into());
    head.extend(
        m.control_names()
            .iter()
            .zip(m.control_units())
            .map(|(n, u)| header(n, &u)),
    );
    // A run on uneven ground says each step's height; a flat run keeps its columns.
    let uneven = run.steps.iter().any(|s| s.ground != 0.0);
    if uneven {
        head.push("ground [m]".into());
    }
    w.write_record(&head)?;
    for s in &run.steps {
        let mut row = vec![
            s.step.to_string(),
            s.planned.to_string(),
            format!("{:e}", s.start_time),
            format!("{:e}", s.duration),
        ];
        row.extend(s.section.iter().map(|v| format!("{v:e}")));
        row.push(format!("{:e}", s.distance));
        row.push(
            s.criteria_distance
                .map(|v| format!("{v:e}"))
                .unwrap_or_default(),
        );
        row.extend(s.controls.iter().map(|v| format!("{v:e}")));
        if uneven {
            row.push(format!("{:e}", s.ground));
        }
        w.write_record(&row)?;
    }
    w.into_inner().map_err(|e| e.into_error().into())
}

/// One row per sample: step, time, phase, every state.
fn declared_trajectory_csv(t: &DeclaredTrajectory) -> Result<Vec<u8>, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut head = vec!["step".to_string(), "time [s]".into(), "phase".into()];
    head.extend(t.names.iter().zip(&t.units).map(|(n, u)| header(n, u)));
    w.write_record(&head)?;
    for s in &t.samples {
        let mut row = vec![s.step.to_string(), format!("{:e}", s.time), s.phase.clone()];
        row.extend(s.state.iter().map(|v| format!("{v:e}")));
        w.write_record(&row)?;
    }
    w.into_inner().map_err(|e| e.into_error().into())
}

/// The default title of a declared run's figure: problem, model, policy and perturbation.
fn declared_title(map: &DeclaredMap, run: &DeclaredRun) -> String {
    let moved = declared::describe(&run.coordinate_names, &run.perturbation);
    format!(
        "{} on {} ({}){}",
        map.problem.name,
        map.model().name,
        run.policy.name(),
        if moved == "none" {
            String::new()
        } else {
            format!(": {moved}")
        }
    )
}

/// One closed-loop run of a validated request on the declared problem `map` of `l`.
pub fn run_declared(
    l: &Loaded,
    map: &DeclaredMap,
    request: &DeclaredRunRequest,
    outputs: &RunOutputs<'_>,
) -> Result<DeclaredRunOutput, Failure> {
    let ground = match &request.terrain {
        Some(t) => t.heights(request.steps)?,
        None => Vec::new(),
    };
    let config = DeclaredRunConfig {
        steps: request.steps,
        policy: command::run_policy(request.policy.and_then(PolicyChoice::named)),
        initial: request.initial.clone(),
        disturbances: request.disturbances.clone(),
        ground,
    };
    let run = declared::run(map, &config).map_err(|e| sim_failure(&e, l))?;
    let dense =
        outputs.trajectory || outputs.trajectory_csv.is_some() || !outputs.figures.is_empty();
    let trajectory = if dense {
        Some(declared::trajectory(map, &run).map_err(|e| {
            Failure::coded(
                "figure",
                format!("re-sampling a step left the domain: {e}"),
                1,
            )
        })?)
    } else {
        None
    };
    let mut files = Vec::new();
    if let Some(path) = outputs.csv {
        let bytes =
            declared_steps_csv(map, &run).map_err(|e| super::files::cannot_write(path, &e))?;
        let n = run.steps.len();
        let what = format!("{n} step{}", if n == 1 { "" } else { "s" });
        files.push(FileOut::new("--csv", path, bytes, what));
    }
    if let (Some(path), Some(t)) = (outputs.trajectory_csv, &trajectory) {
        let bytes = declared_trajectory_csv(t).map_err(|e| super::files::cannot_write(path, &e))?;
        let what = format!("{} samples", t.samples.len());
        files.push(FileOut::new("--trajectory-csv", path, bytes, what));
    }
    if let (false, Some(t)) = (outputs.figures.is_empty(), &trajectory) {
        let title = outputs
            .title
            .clone()
            .unwrap_or_else(|| declared_title(map, &run));
        let figure = DeclaredFigure::of_run(map, &run, t, &title).map_err(|e| {
            Failure::coded(
                "figure",
                format!("re-sampling the reference left the domain: {e}"),
                1,
            )
        })?;
        files.extend(outputs.figures.render(&figure)?);
    }
    let stop = run.stopped.as_ref().map(|st| DeclaredStop {
        step: st.step,
        error: Failure::stop(&st.reason).object(),
    });
    let document = l.document(&DeclaredRunDocument {
        problem: &map.problem.name,
        model: &map.model().name,
        horizon: map.horizon,
        run: &run,
        stop,
        trajectory: trajectory.as_ref().filter(|_| outputs.trajectory),
    });
    let completed = run.completed;
    Ok(DeclaredRunOutput {
        run,
        trajectory,
        document,
        files,
        completed,
    })
}
