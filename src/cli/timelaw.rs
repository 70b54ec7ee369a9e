//! `slipc timelaw`: the time-based law (Wu & Geyer 2013; docs/terrain.md) of a one-step
//! problem over a range of ground heights — where it exists, whether the touchdown time tells
//! the heights apart, the table and its error bound — and, with `--terrain`, a run on ground
//! the controller does not see beside fixed-control leg placement; with `--survival`, the
//! runs that survive against the terrain's amplitude. The computation is
//! `commands::timelaw`'s; this file parses and prints.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use super::args::{FigureArg, JsonArg, ProblemArg, SpecArgs};
use super::output::{Failure, pretty};
use crate::commands::simulate::TerrainRequest;
use crate::commands::timelaw::{
    self as cmd, Flags, GroundRange, RunRequest, SurvivalRequest, TableAt, TimeLawReport,
    TimeLawRequest,
};
use crate::commands::{self, spec as load};
use crate::sim::blind::BlindRun;

#[derive(Debug, Args)]
pub struct TimeLawArgs {
    #[command(flatten)]
    pub spec: SpecArgs,
    /// The ground heights of the table, FROM:TO:STEP (lengths, bare numbers m), e.g.
    /// `-30cm:6cm:1cm`.
    #[arg(long, value_name = "FROM:TO:STEP", allow_hyphen_values = true)]
    pub ground: String,
    #[command(flatten)]
    pub problem: ProblemArg,
    /// Where a run's tables are made: `apex` (afresh at every apex reached: the controller
    /// knows its own apex, never the ground), `reachable` (the same, over the heights of
    /// `--ground` its law reaches from that apex) or `reference` (one table, held every step).
    #[arg(long, value_name = "apex|reachable|reference", default_value = "apex")]
    pub table_at: String,
    /// A step meets its target within this distance in the problem's criteria (m and m/s
    /// mixed; default: the table's a-posteriori bound, `target_bound`).
    #[arg(long)]
    pub tolerance: Option<f64>,
    /// Run the law on this ground, which it does not see, beside fixed-control leg
    /// placement: a file of one height per step or `random:uniform:AMPLITUDE[:seed=N]`.
    #[arg(long, value_name = "FILE|random:…", allow_hyphen_values = true)]
    pub terrain: Option<String>,
    /// Steps of a run or of each run of the survival study.
    #[arg(long, default_value_t = 20)]
    pub steps: usize,
    /// Survival against amplitude: comma-separated amplitudes (`2cm,4cm,6cm`), each run on
    /// `--seeds` terrains `random:uniform:A:seed=0…` by both policies.
    #[arg(long, value_name = "A,…")]
    pub survival: Option<String>,
    /// Terrains per amplitude of the survival study.
    #[arg(long, default_value_t = 20)]
    pub seeds: u64,
    /// The world's model differs from the controller's by NAME=VALUE (as `--set`, repeatable,
    /// e.g. `--world-set human.mass=88kg`): runs and survival take place in it, while the
    /// table, the targets and leg placement's controls are the spec's.
    #[arg(long = "world-set", value_name = "NAME=VALUE")]
    pub world_set: Vec<String>,
    /// Write the table (ground, touchdown time, controls in SI) to this CSV file.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// With --terrain: the run over the ground; with --survival: survival against amplitude.
    #[command(flatten)]
    pub figure: FigureArg,
    #[command(flatten)]
    pub json: JsonArg,
}

pub fn run(a: &TimeLawArgs, out: &mut dyn Write, err: &mut dyn Write) -> Result<i32, Failure> {
    let json = a.json.json;
    let flags = Flags::CLI;
    let grounds = GroundRange::parse(flags.ground, &a.ground)?;
    let table_at = TableAt::parse("--table-at", &a.table_at)?;
    let run = match &a.terrain {
        Some(t) => Some(RunRequest {
            terrain: TerrainRequest::parse("--terrain", t)?,
            text: t.clone(),
            steps: a.steps,
        }),
        None => None,
    };
    let survival = match &a.survival {
        Some(s) => Some(SurvivalRequest {
            amplitudes: SurvivalRequest::amplitudes(
                flags.survival,
                &s.split(',').collect::<Vec<_>>(),
            )?,
            seeds: a.seeds,
            steps: a.steps,
        }),
        None => None,
    };
    let request = TimeLawRequest {
        grounds,
        table_at,
        tolerance: a.tolerance,
        run,
        survival,
        world_set: a.world_set.clone(),
    };
    cmd::validate(&request, &flags)?;
    let figures = a.figure.formats()?;
    let mut outputs: Vec<(&str, &std::path::Path)> = a.figure.outputs();
    if let Some(p) = &a.csv {
        outputs.push(("--csv", p));
    }
    commands::files::check(&[a.spec.path()], &outputs)?;
    let l = a.spec.load(json)?;
    let p = load::problem(&l, a.problem.problem.as_deref())?;
    let map = load::lower(&l, p)?;
    let r = cmd::run(&l, &map, &request, a.csv.as_deref(), &figures, &flags)?;
    super::args::write_files(&r.files, json, err)?;
    let text = if json {
        pretty(&r.document) + "\n"
    } else {
        l.echo() + &render(&r.report)
    };
    let _ = out.write_all(text.as_bytes());
    Ok(r.status)
}

fn cm(v: f64) -> String {
    format!("{:.1} cm", v * 100.0)
}

fn render(r: &TimeLawReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let g = &r.ground;
    let _ = writeln!(
        s,
        "problem {}: the time-based law over grounds from {} to {} by {}",
        r.problem,
        cm(g.from),
        cm(g.to),
        cm(g.step)
    );
    let spans: Vec<String> = r
        .law_exists
        .iter()
        .map(|i| format!("{} to {}", cm(i.from), cm(i.to)))
        .collect();
    let _ = writeln!(
        s,
        "  the law exists on: {}",
        if spans.is_empty() {
            "no height of the range".to_string()
        } else {
            spans.join(", ")
        }
    );
    for n in &r.no_law {
        let _ = writeln!(s, "  no law at {}: {}", cm(n.ground), n.message);
    }
    if let Some(a) = &r.ambiguous {
        let _ = writeln!(s, "  refused: {}", a.message);
    }
    if let Some(t) = &r.table {
        let _ = writeln!(
            s,
            "  table: {} heights, touchdown {:.6} s (lowest ground) to {:.6} s (highest) after apex",
            t.rows.len(),
            t.times[0],
            t.times[1]
        );
        let bounds: Vec<String> = t
            .controls
            .iter()
            .zip(&t.error_bound)
            .map(|(n, b)| format!("{n} {b:.3e}"))
            .collect();
        let _ = writeln!(s, "  interpolation error bound: {}", bounds.join(", "));
        if let Some(b) = t.target_bound {
            let _ = writeln!(
                s,
                "  a-posteriori miss of one step (criteria distance, half-density table): {b:.3e}"
            );
        }
    }
    if !r.world_set.is_empty() {
        let set: Vec<String> = r
            .world_set
            .iter()
            .map(|o| format!("{} = {}", o.name, o.value))
            .collect();
        let _ = writeln!(
            s,
            "world: {} (the runs take place in this model; the table, the targets and leg placement are the spec's)",
            set.join(", ")
        );
    }
    if let Some(run) = &r.run {
        let _ = writeln!(
            s,
            "run on {} ({} steps, tables at the {}, tolerance {:.3e}), the controller never sees the ground:",
            run.terrain,
            run.steps,
            match run.table_at {
                TableAt::Apex => "apex reached",
                TableAt::Reachable => "apex reached, over the heights its law reaches",
                TableAt::Reference => "reference apex",
            },
            run.tolerance
        );
        let _ = writeln!(
            s,
            " step   ground (m)   time-based: touchdown (s) distance  met | leg placement: distance  met"
        );
        let n = run
            .time_based
            .steps
            .len()
            .max(run.leg_placement.steps.len());
        for k in 0..n {
            let (t, f) = (run.time_based.steps.get(k), run.leg_placement.steps.get(k));
            let ground = t.or(f).map_or(0.0, |x| x.ground);
            let show = |b: Option<&crate::sim::blind::BlindStep>| match b {
                Some(b) => (
                    format!("{:.6}", b.touchdown_time),
                    b.aim_distance
                        .or(b.criteria_distance)
                        .map_or("-".into(), |d| format!("{d:.3e}")),
                    if b.met { "yes" } else { "no" },
                ),
                None => ("fell".into(), "-".into(), "-"),
            };
            let (tt, td, tm) = show(t);
            let (_, fd, fm) = show(f);
            let _ = writeln!(
                s,
                " {:>4} {:>12.6} {:>26} {:>9} {:>4} | {:>23} {:>4}",
                k + 1,
                ground,
                tt,
                td,
                tm,
                fd,
                fm
            );
        }
        if r.horizon > 1 || r.maneuver {
            let _ = writeln!(
                s,
                "  distance: the time-based law's to the apex its {}-step plan for the ground met reaches next (re-planned at every apex){}",
                r.horizon,
                if r.maneuver {
                    "; leg placement's to the maneuver's apex on flat ground"
                } else {
                    ""
                }
            );
            let last = |b: &BlindRun| match b.steps.last() {
                Some(x) if b.completed => format!("y {:.4} m, yd {:.4} m/s", x.apex.y, x.apex.yd),
                _ => "-".into(),
            };
            let _ = writeln!(
                s,
                "  last apex, sideways (target y {:.4} m): time-based {}; leg placement {}",
                run.target_y,
                last(&run.time_based),
                last(&run.leg_placement)
            );
        }
        let outcome = |name: &str, b: &BlindRun| match &b.fell {
            Some(f) => format!("{name}: fell at step {}: {}", f.step, f.message),
            None => format!(
                "{name}: all {} steps taken, {} on target",
                b.steps.len(),
                b.met
            ),
        };
        let _ = writeln!(s, "  {}", outcome("time-based", &run.time_based));
        let _ = writeln!(s, "  {}", outcome("leg placement", &run.leg_placement));
    }
    if let Some(sv) = &r.survival {
        let _ = writeln!(
            s,
            "survival: {} terrains random:uniform:A:seed=0…{} per amplitude, {} steps each",
            sv.seeds,
            sv.seeds.saturating_sub(1),
            sv.steps
        );
        let _ = writeln!(
            s,
            "  amplitude   time-based survived (all steps on target)   leg placement survived"
        );
        for row in &sv.rows {
            let _ = writeln!(
                s,
                "  {:>9}   {:>19} ({:>3})                      {:>10}",
                cm(row.amplitude),
                row.time_based,
                row.time_based_on_target,
                row.leg_placement
            );
        }
        let to = |v: Option<f64>| v.map_or("no amplitude".into(), cm);
        let _ = writeln!(
            s,
            "  every run survives up to: time-based {}, leg placement {}",
            to(sv.time_based_survives_to),
            to(sv.leg_placement_survives_to)
        );
    }
    s
}
