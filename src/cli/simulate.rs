//! `slipc simulate`: closed-loop steps of a deadbeat control law under the first-step or
//! schedule policy (§3.2), with disturbances, a table / `--json` / `--csv` report and a
//! trajectory figure (`--figure`, Figs. 5, 8, 9); with `--noise` a robustness study of R runs.
//!
//! Owns the arguments (their limits and combinations), the text rendering, the progress bar,
//! the files written and the exit codes of the command (0 the run completed, 1 it stopped
//! early — what was computed is still printed and written —, 2 spec or argument errors). The
//! run, the study, their reports, CSV bytes and figure are `sim::command`'s, and a declared
//! problem's run is `commands::simulate::run_declared` (the Python package calls the same);
//! this file must not compute anything `sim` does not offer.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;

use clap::{Args, ValueEnum};

use super::args::{FigureArg, JsonArg, ProblemArg, SpecArgs};
use super::output::{Failure, pretty};
use crate::commands::simulate::{
    self as cmd, Flags, PolicyChoice, RunOutputs, RunRequest, StudyRequest,
};
use crate::commands::{self, spec as load};
use crate::model::Controls;
use crate::sim::report::{Report, StudyReport, describe};
use crate::sim::robust::{self, StudyConfig};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PolicyArg {
    /// Plan at every apex, apply the first step.
    FirstStep,
    /// Apply a whole N-step schedule before planning again.
    Schedule,
    /// Both, one after the other (robustness studies only).
    Both,
}

impl PolicyArg {
    fn choice(self) -> PolicyChoice {
        match self {
            PolicyArg::FirstStep => PolicyChoice::FirstStep,
            PolicyArg::Schedule => PolicyChoice::Schedule,
            PolicyArg::Both => PolicyChoice::Both,
        }
    }
}

#[derive(Debug, Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub spec: SpecArgs,
    /// Deltas of the initial apex from the reference, e.g. `y=0.02,xd=-0.01` or `y=2cm` (m,
    /// m/s unless a unit is given).
    #[arg(long, allow_hyphen_values = true, default_value = "")]
    pub perturb: String,
    /// Number of steps to take.
    #[arg(long, default_value_t = 6)]
    pub steps: usize,
    /// When to plan (default: first-step; both policies for a robustness study).
    #[arg(long, value_enum)]
    pub policy: Option<PolicyArg>,
    /// A disturbance added to the apex reached at the end of step STEP, e.g. `1:y=0.02`
    /// (repeatable).
    #[arg(
        long = "disturb",
        value_name = "STEP:DELTAS",
        allow_hyphen_values = true
    )]
    pub disturb: Vec<String>,
    #[command(flatten)]
    pub problem: ProblemArg,
    #[command(flatten)]
    pub json: JsonArg,
    /// Also write one row per step to this CSV file.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Also write the dense trajectory (time, phase, body position and velocity, foot, leg
    /// length and force; one row per sample, units in the header) to this CSV file.
    #[arg(long, value_name = "FILE")]
    pub trajectory_csv: Option<PathBuf>,
    /// Add the dense trajectory's samples to the `--json` document (`trajectory`).
    #[arg(long)]
    pub trajectory: bool,
    /// The trajectory figure (x–y above, x–z below).
    #[command(flatten)]
    pub figure: FigureArg,
    /// The figure's title (default: problem, policy and perturbation).
    #[arg(long)]
    pub title: Option<String>,
    /// Robustness study: standard deviation of a Gaussian apex perturbation drawn at every
    /// apex, for all components (`0.005`) or per component (`y=0.01,xd=0.005`).
    #[arg(long, value_name = "SIGMA", allow_hyphen_values = true)]
    pub noise: Option<String>,
    /// Number of runs of the robustness study.
    #[arg(long, default_value_t = 100)]
    pub runs: usize,
    /// Seed of the robustness study (each run draws from its own stream of it).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The ground of the run, which the controller sees (docs/terrain.md): a file of one
    /// height per step (`-10cm`, m when bare; `#` comments), or a seeded random profile
    /// `random:uniform:AMPLITUDE[:seed=N]` or `random:normal:SIGMA[:seed=N]`.
    #[arg(long, value_name = "FILE|random:…", allow_hyphen_values = true)]
    pub terrain: Option<String>,
}

pub fn run(a: &SimulateArgs, out: &mut dyn Write, err: &mut dyn Write) -> Result<i32, Failure> {
    let json = a.json.json;
    // The built-in SLIP's apex names are read before the spec (a malformed argument is told
    // first); a declared model's coordinates only once the spec says what they are.
    let initial = commands::values::perturbation_text("--perturb", &a.perturb);
    let disturbances = a
        .disturb
        .iter()
        .map(|d| commands::values::disturbance_text("--disturb", d))
        .collect::<Result<Vec<_>, _>>();
    let terrain = a
        .terrain
        .as_deref()
        .map(|t| cmd::TerrainRequest::parse("--terrain", t))
        .transpose()?;
    let outputs = RunOutputs {
        csv: a.csv.as_deref(),
        trajectory_csv: a.trajectory_csv.as_deref(),
        trajectory: a.trajectory,
        figures: a.figure.formats()?,
        title: a.title.clone(),
    };
    if a.trajectory && !json {
        return Err(Failure::argument(
            "--trajectory adds the samples to the --json document: add --json, or write them with --trajectory-csv FILE",
        ));
    }
    let mut files: Vec<(&str, &std::path::Path)> = Vec::new();
    if let Some(p) = &a.csv {
        files.push(("--csv", p));
    }
    files.extend(a.figure.outputs());
    if let Some(p) = &a.trajectory_csv {
        files.push(("--trajectory-csv", p));
    }
    commands::files::check(&[a.spec.path()], &files)?;
    let l = match a.spec.load(json) {
        Ok(l) => l,
        Err(e) => {
            initial?;
            disturbances?;
            return Err(e);
        }
    };
    if let Some(p) = commands::declared::pick(&l, a.problem.problem.as_deref()) {
        return declared(a, &l, p, terrain, &outputs, out, err);
    }
    let request = RunRequest {
        steps: a.steps,
        policy: a.policy.map(PolicyArg::choice),
        initial: initial?,
        disturbances: disturbances?,
        terrain,
    };
    let study = match &a.noise {
        Some(n) => Some(StudyRequest {
            noise: commands::values::noise_text("--noise", n)?,
            runs: a.runs,
            seed: a.seed,
        }),
        None => None,
    };
    cmd::validate(&request, study.as_ref(), &outputs, &Flags::CLI)?;
    let p = load::problem(&l, a.problem.problem.as_deref())?;
    let map = load::lower(&l, p)?;

    if let Some(st) = study {
        let config = cmd::study_config(&request, &st)?;
        return run_study(a, &l, &map, &config, request.policy, out);
    }

    let r = cmd::run(&l, &map, &request, &outputs)?;
    // Files first, so a failure to write is reported before the report claims success.
    super::args::write_files(&r.files, json, err)?;
    let text = if json {
        pretty(&r.document) + "\n"
    } else {
        let stop = r
            .simulated
            .run
            .stopped
            .as_ref()
            .map(|st| Failure::stop(&st.reason).object());
        l.echo() + &render(&r.simulated.report(stop, false))
    };
    let _ = out.write_all(text.as_bytes());
    Ok(if r.completed { 0 } else { 1 })
}

/// `n thing(s)`.
fn count(n: usize, thing: &str) -> String {
    if n == 1 {
        format!("1 {thing}")
    } else {
        format!("{n} {thing}s")
    }
}

/// Distances this small are exact correction up to the integrator and solver tolerances;
/// printing their digits would only show rounding noise.
const EXACT: f64 = 1e-9;

fn distance(d: f64) -> String {
    if d < EXACT {
        format!("<{EXACT:.0e}")
    } else {
        format!("{d:.3e}")
    }
}

/// `v` with `p` decimals, without the sign of a value that rounds to zero.
fn fixed(v: f64, p: usize) -> String {
    let t = format!("{v:.p$}");
    if t.starts_with('-') && t[1..].chars().all(|c| c == '0' || c == '.') {
        t[1..].to_string()
    } else {
        t
    }
}

fn render(r: &Report) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "problem {}: closed loop, {} policy, {}",
        r.problem,
        r.policy.name(),
        count(r.steps_requested, "step")
    );
    let _ = writeln!(s, "  initial perturbation: {}", describe(&r.perturbation));
    for d in r.disturbances {
        let _ = writeln!(
            s,
            "  disturbance after step {}: {}",
            d.step,
            describe(&d.delta.0)
        );
    }
    let _ = writeln!(
        s,
        "\n{:>4} {:>4} {:>11} {:>11} {:>10} {:>10} {:>11} {:>10} {:>11} {:>10} {:>10} {:>10} {:>10}",
        "step",
        "plan",
        "theta [deg]",
        "phi [deg]",
        "kc [N/m]",
        "kd [N/m]",
        "x",
        "xd",
        "y",
        "yd",
        "z",
        "distance",
        "criteria"
    );
    for v in &r.steps {
        let st = v.step;
        let u: &Controls<f64> = &st.controls;
        let a = &st.apex;
        let _ = writeln!(
            s,
            "{:>4} {:>4} {:>11} {:>11} {:>10} {:>10} {:>11} {:>10} {:>11} {:>10} {:>10} {:>10} {:>10}",
            st.step,
            if st.planned { "*" } else { "" },
            fixed(u.theta.to_degrees(), 5),
            fixed(u.phi.to_degrees(), 5),
            fixed(u.kc, 2),
            fixed(u.kd, 2),
            fixed(a.x, 6),
            fixed(a.xd, 6),
            fixed(a.y, 6),
            fixed(a.yd, 6),
            fixed(a.z, 6),
            distance(st.distance),
            st.criteria_distance
                .map(distance)
                .unwrap_or_else(|| "-".into())
        );
    }
    let _ = writeln!(
        s,
        "\n{:>4} {:>10} {:>10} {:>10} {:>10} {:>11} {:>11}  disturbance",
        "step", "touchdown", "bottom", "liftoff", "apex", "foot x", "foot y"
    );
    for v in &r.steps {
        let _ = writeln!(
            s,
            "{:>4} {:>10} {:>10} {:>10} {:>10} {:>11} {:>11}  {}",
            v.step.step,
            fixed(v.times.touchdown, 6),
            fixed(v.times.bottom, 6),
            fixed(v.times.liftoff, 6),
            fixed(v.times.apex, 6),
            fixed(v.foot[0], 6),
            fixed(v.foot[1], 6),
            v.step
                .disturbance
                .map(|d| describe(&d.to_array()))
                .unwrap_or_default()
        );
        // Trailing blanks of rows without a disturbance would only trouble snapshots.
        while s.ends_with(" \n") {
            s.truncate(s.len() - 2);
            s.push('\n');
        }
    }
    let _ = writeln!(
        s,
        "\n  plan *: a new schedule was planned at the step's start apex; times [s] since it; \
         distance |x_j - x*_j| (m, m/s), criteria |h(x_j) - h(x*_j)|"
    );
    if r.chart.len() > 4 {
        let steps: Vec<(usize, &[f64])> = r
            .steps
            .iter()
            .map(|v| (v.step.step, v.step.chart_controls.as_slice()))
            .collect();
        s += &super::solve::actuation_table(&r.chart[4..], &steps);
    }
    if r.chart[0] != "theta" {
        let _ = writeln!(s, "  controls in the {} chart:", r.chart[..4].join(", "));
        for v in &r.steps {
            let c = &v.step.chart_controls;
            let _ = writeln!(
                s,
                "{:>4} {:>11} {:>11} {:>10} {:>10}",
                v.step.step,
                fixed(c[0], 6),
                fixed(c[1], 6),
                fixed(c[2], 2),
                fixed(c[3], 2)
            );
        }
    }
    match (&r.reason, &r.stop) {
        (Some(reason), Some(stop)) => {
            let _ = writeln!(
                s,
                "\nstopped at step {} of {} ({}): {reason}",
                stop.step, r.steps_requested, stop.error.code
            );
        }
        _ => {
            let _ = writeln!(s, "\ncompleted {}", count(r.steps.len(), "step"));
        }
    }
    s
}

fn run_study(
    a: &SimulateArgs,
    l: &load::Loaded,
    map: &crate::lower::TargetMap,
    config: &StudyConfig,
    policy: Option<PolicyChoice>,
    out: &mut dyn Write,
) -> Result<i32, Failure> {
    let json = a.json.json;
    let bar = study_bar(
        json,
        (config.runs * cmd::study_policies(policy).len()) as u64,
    );
    let report = cmd::study(
        l,
        map,
        config,
        policy,
        &mut |p| bar.set_message(p.name()),
        &|| bar.inc(1),
    )?;
    bar.finish_and_clear();
    let text = if json {
        pretty(&l.document(&report)) + "\n"
    } else {
        l.echo() + &render_study(&report)
    };
    let _ = out.write_all(text.as_bytes());
    Ok(0)
}

/// The progress bar of a study's `total` runs, hidden for JSON and off a terminal.
fn study_bar(json: bool, total: u64) -> indicatif::ProgressBar {
    if json || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(total);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} runs ({eta} left)")
    {
        b.set_style(style.progress_chars("=> "));
    }
    b
}

/// The text of a declared study: its request in the model's coordinates, then the policies'
/// rows as the built-in study's.
fn render_declared_study(r: &crate::sim::declared_robust::DeclaredStudyReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "problem {} (declared model {}): robustness, {} of {}, seed {}",
        r.problem,
        r.model,
        count(r.runs, "run"),
        count(r.steps, "step"),
        r.seed
    );
    let _ = writeln!(
        s,
        "  noise at every section: standard deviation {}",
        crate::sim::declared::describe(&r.coordinate_names, &r.noise).replace('+', "")
    );
    if r.initial.iter().any(|v| *v != 0.0) {
        let _ = writeln!(
            s,
            "  initial perturbation: {}",
            crate::sim::declared::describe(&r.coordinate_names, &r.initial)
        );
    }
    s += &terrain_line(r.terrain.as_ref());
    s + &policy_rows(&r.policies, "section")
}

fn render_study(r: &StudyReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "problem {}: robustness, {} of {}, seed {}",
        r.problem,
        count(r.runs, "run"),
        count(r.steps, "step"),
        r.seed
    );
    let _ = writeln!(
        s,
        "  noise at every apex: standard deviation {}",
        describe(&r.noise.to_array()).replace('+', "")
    );
    if r.initial.to_array().iter().any(|v| *v != 0.0) {
        let _ = writeln!(
            s,
            "  initial perturbation: {}",
            describe(&r.initial.to_array())
        );
    }
    s += &terrain_line(r.terrain);
    s + &policy_rows(&r.policies, "apex")
}

/// The line a study's text gives its ground (none on flat ground).
fn terrain_line(terrain: Option<&robust::StudyTerrain>) -> String {
    match terrain {
        None => String::new(),
        Some(robust::StudyTerrain::Profile { heights }) => format!(
            "  terrain: every run on the profile of {} (m), the last held after it\n",
            count(heights.len(), "height")
        ),
        Some(robust::StudyTerrain::Drawn { terrain }) => {
            let draw = match terrain.draw {
                crate::sim::terrain::Draw::Uniform { amplitude } => {
                    format!("uniform on ±{amplitude} m")
                }
                crate::sim::terrain::Draw::Normal { sigma } => {
                    format!("normal with standard deviation {sigma} m")
                }
            };
            format!(
                "  terrain: each run on its own draw, every step's height {draw} (run r: stream r of seed {})\n",
                terrain.seed
            )
        }
    }
}

/// The policies' rows of a study: completion, the distances to the reference at every
/// `point` reached (apex or section), the final ones, the criteria's, how runs stopped.
fn policy_rows(policies: &[robust::PolicyStudy], point: &str) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n{:43}distance to the reference, every {point} reached",
        ""
    );
    let _ = writeln!(
        s,
        "{:<11} {:>9} {:>9} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "policy", "completed", "fraction", "mean steps", "mean", "q50", "q90", "q99", "max"
    );
    for p in policies {
        let d = |f: fn(&robust::Summary) -> f64| {
            p.distance
                .as_ref()
                .map(|x| format!("{:.3e}", f(x)))
                .unwrap_or_else(|| "-".into())
        };
        let _ = writeln!(
            s,
            "{:<11} {:>9} {:>9.3} {:>10.2} {:>10} {:>10} {:>10} {:>10} {:>10}",
            p.policy.name(),
            format!("{}/{}", p.completed, p.runs),
            p.fraction_completed,
            p.mean_steps,
            d(|x| x.mean),
            d(|x| x.q50),
            d(|x| x.q90),
            d(|x| x.q99),
            d(|x| x.max)
        );
    }
    for p in policies {
        if let Some(f) = &p.final_distance {
            let _ = writeln!(
                s,
                "  {}: final {point} of completed runs: mean {:.3e}, q50 {:.3e}, q90 {:.3e}, max {:.3e}",
                p.policy.name(),
                f.mean,
                f.q50,
                f.q90,
                f.max
            );
        }
        if let (Some(a), Some(f)) = (&p.criteria_distance, &p.final_criteria_distance) {
            let _ = writeln!(
                s,
                "  {}: in the criteria |h(x_j) - h(x*_j)|: every {point} mean {:.3e}, q90 {:.3e}, max {:.3e}; final {point} mean {:.3e}, max {:.3e}",
                p.policy.name(),
                a.mean,
                a.q90,
                a.max,
                f.mean,
                f.max
            );
        }
        if !p.failures.is_empty() {
            let list: Vec<String> = p.failures.iter().map(|(c, n)| format!("{c} {n}")).collect();
            let _ = writeln!(
                s,
                "  {}: stopped early: {}",
                p.policy.name(),
                list.join(", ")
            );
        }
    }
    s
}

/// `simulate` on a problem of a declared model: one corrected run in the model's own
/// coordinates (docs/models.md, "Corrected runs").
fn declared(
    a: &SimulateArgs,
    l: &commands::spec::Loaded,
    p: &crate::check::spec::DeclaredProblem,
    terrain: Option<cmd::TerrainRequest>,
    outputs: &RunOutputs<'_>,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<i32, Failure> {
    let json = a.json.json;
    let map = commands::declared::lower(l, p)?;
    let request = cmd::DeclaredRunRequest {
        steps: a.steps,
        policy: a.policy.map(PolicyArg::choice),
        initial: commands::declared::perturbation_text(&map, "--perturb", &a.perturb)?,
        disturbances: a
            .disturb
            .iter()
            .map(|d| cmd::declared_disturbance(&map, "--disturb", d))
            .collect::<Result<Vec<_>, _>>()?,
        terrain,
    };
    let study = match &a.noise {
        Some(n) => Some(cmd::DeclaredStudyRequest {
            noise: cmd::declared_noise_text(&map, "--noise", n)?,
            runs: a.runs,
            seed: a.seed,
        }),
        None => None,
    };
    cmd::validate_declared(&map, &request, study.as_ref(), outputs, &Flags::CLI)?;
    if let Some(st) = study {
        let total = (st.runs * cmd::study_policies(request.policy).len()) as u64;
        let bar = study_bar(json, total);
        let report = cmd::study_declared(
            l,
            &map,
            &request,
            &st,
            &mut |p| bar.set_message(p.name()),
            &|| bar.inc(1),
        )?;
        bar.finish_and_clear();
        let text = if json {
            pretty(&l.document(&report)) + "\n"
        } else {
            l.echo() + &render_declared_study(&report)
        };
        let _ = out.write_all(text.as_bytes());
        return Ok(0);
    }
    let r = cmd::run_declared(l, &map, &request, outputs)?;
    super::args::write_files(&r.files, json, err)?;
    let text = if json {
        pretty(&r.document) + "\n"
    } else {
        l.echo() + &render_declared(&map, &r.run)
    };
    let _ = out.write_all(text.as_bytes());
    Ok(if r.completed { 0 } else { 1 })
}

/// The text of a declared run: a row per step with the section reached, the distances and
/// the controls applied, then the events' times, then why it stopped if it did.
fn render_declared(
    map: &crate::lower::declared::DeclaredMap,
    run: &crate::sim::declared::DeclaredRun,
) -> String {
    use std::fmt::Write as _;
    let m = map.model();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "problem {} (declared model {}): closed loop, {} policy, {}",
        map.problem.name,
        m.name,
        run.policy.name(),
        count(run.steps_requested, "step")
    );
    let _ = writeln!(
        s,
        "  initial perturbation: {}",
        crate::sim::declared::describe(&run.coordinate_names, &run.perturbation)
    );
    for d in run
        .steps
        .iter()
        .filter_map(|st| st.disturbance.as_ref().map(|d| (st.step, d)))
    {
        let _ = writeln!(
            s,
            "  disturbance after step {}: {}",
            d.0,
            crate::sim::declared::describe(&run.coordinate_names, d.1)
        );
    }
    let head = |name: &str, unit: &str| -> String {
        if unit.is_empty() || unit == "1" {
            name.to_string()
        } else {
            format!("{name} [{unit}]")
        }
    };
    let coords: Vec<String> = m
        .coords
        .iter()
        .map(|&i| head(&m.vars[i].name, &m.vars[i].unit))
        .collect();
    let controls: Vec<String> = m
        .control_names()
        .iter()
        .zip(m.control_units())
        .map(|(n, u)| head(n, &u))
        .collect();
    let w = |t: &str| t.len().max(12);
    let _ = write!(s, "\n{:>4} {:>4}", "step", "plan");
    for c in coords.iter().chain(&controls) {
        let _ = write!(s, " {:>width$}", c, width = w(c));
    }
    let _ = writeln!(s, " {:>10} {:>10}", "distance", "criteria");
    for st in &run.steps {
        let _ = write!(s, "{:>4} {:>4}", st.step, if st.planned { "*" } else { "" });
        for (v, c) in st.section.iter().zip(&coords) {
            let _ = write!(s, " {:>width$}", format!("{v:.6}"), width = w(c));
        }
        for (v, c) in st.controls.iter().zip(&controls) {
            let _ = write!(s, " {:>width$}", format!("{v:.6}"), width = w(c));
        }
        let _ = writeln!(
            s,
            " {:>10} {:>10}",
            distance(st.distance),
            st.criteria_distance
                .map(distance)
                .unwrap_or_else(|| "-".into())
        );
    }
    let _ = writeln!(
        s,
        "\n{:>4} {:>10}  events (time since the step's start [s])",
        "step", "duration"
    );
    for st in &run.steps {
        let events: Vec<String> = st
            .events
            .iter()
            .map(|e| format!("{} {:.6}", e.event, e.time))
            .collect();
        let _ = writeln!(
            s,
            "{:>4} {:>10}  {}",
            st.step,
            fixed(st.duration, 6),
            events.join(", ")
        );
    }
    let _ = writeln!(
        s,
        "\nthe gait's section x*_0 (the run is measured against x*_step, each step of the gait on): {}",
        run.coordinate_names
            .iter()
            .zip(&run.reference)
            .map(|(n, v)| format!("{n} {v:.6}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if run.steps.iter().any(|st| st.ground != 0.0) {
        let h: Vec<String> = run
            .steps
            .iter()
            .map(|st| format!("{:+}", st.ground))
            .collect();
        let _ = writeln!(
            s,
            "ground of each step (m, the plans see it): {}",
            h.join(", ")
        );
    }
    match &run.stopped {
        Some(st) => {
            let _ = writeln!(s, "stopped at step {}: {}", st.step, st.reason);
        }
        None => {
            let _ = writeln!(
                s,
                "completed; criteria = |h(section) - h(x*)| over the problem's criteria, zero to the tolerance at the end of an undisturbed {}-step schedule",
                map.horizon
            );
        }
    }
    s
}
