//! `slipc reach`: the apexes one step can reach from a perturbed apex, sampled over every
//! control of the problem's first step (paper Appendix A), and how near they come to the
//! reference's next apex. The computation is `reach::reach`; this file parses and prints.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use super::args::{FigureArg, JsonArg, ProblemArg, SpecArgs};
use super::output::{Failure, pretty};
use crate::commands::reach::ReachRequest;
use crate::commands::{self, spec as load};
use crate::model::Apex;
use crate::reach::ReachReport;

#[derive(Debug, Args)]
pub struct ReachArgs {
    #[command(flatten)]
    pub spec: SpecArgs,
    /// Deltas of the start apex from the reference, e.g. `y=-0.1` (m, m/s unless a unit is
    /// given): the target is the reference's next apex.
    #[arg(long, allow_hyphen_values = true, default_value = "")]
    pub perturb: String,
    /// The problem whose chart and actuation give the controls (default: the first).
    #[command(flatten)]
    pub problem: ProblemArg,
    /// Number of control samples.
    #[arg(long, default_value_t = 2000)]
    pub samples: usize,
    /// Seed of the samples (the same seed gives the same samples on every machine).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// A declared model's control ranges, e.g. `theta=10deg:40deg,k=10kN/m:40kN/m` (the
    /// others: within 60° of the reference for an angle, a quarter to four times the
    /// reference for a dimensional control; docs/models.md).
    #[arg(
        long,
        allow_hyphen_values = true,
        default_value = "",
        value_name = "NAME=LO:HI,…"
    )]
    pub control_range: String,
    /// A declared model's figure axes: two section coordinates (default: the first two).
    #[arg(long, value_name = "A,B")]
    pub axes: Option<String>,
    /// The reached apexes (displacement against speed); on a declared model, the reached
    /// sections in two coordinates (`--axes`).
    #[command(flatten)]
    pub figure: FigureArg,
    /// Write every reached apex with its controls to this CSV file (SI, radians).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    #[command(flatten)]
    pub json: JsonArg,
}

pub fn run(a: &ReachArgs, out: &mut dyn Write, err: &mut dyn Write) -> Result<i32, Failure> {
    let json = a.json.json;
    let figures = a.figure.formats()?;
    let mut outputs = a.figure.outputs();
    if let Some(p) = &a.csv {
        outputs.push(("--csv", p));
    }
    commands::files::check(&[a.spec.path()], &outputs)?;
    let l = a.spec.load(json)?;
    if let Some(p) = commands::declared::pick(&l, a.problem.problem.as_deref()) {
        return declared(a, &l, p, &figures, out, err);
    }
    if !a.control_range.trim().is_empty() || a.axes.is_some() {
        return Err(Failure::argument(
            "--control-range and --axes are for problems on declared models: the built-in SLIP's controls are drawn over the ranges the report lists (docs/cli.md)",
        ));
    }
    let (perturbation, ground) =
        commands::values::perturbation_on_ground_text("--perturb", &a.perturb)?;
    let p = load::problem(&l, a.problem.problem.as_deref())?;
    let map = load::lower(&l, p)?;
    let request = ReachRequest {
        perturbation,
        samples: a.samples,
        seed: a.seed,
        ground: commands::reach::step_ground("--perturb", &ground)?,
    };
    let r = commands::reach::run(&l, &map, &request, &figures, a.csv.as_deref())?;
    super::args::write_files(&r.files, json, err)?;
    let text = if json {
        pretty(&r.document) + "\n"
    } else {
        l.echo() + &render(&r.report)
    };
    let _ = out.write_all(text.as_bytes());
    Ok(0)
}

/// `reach` on a problem of a declared model: the sections one step reaches.
fn declared(
    a: &ReachArgs,
    l: &commands::spec::Loaded,
    p: &crate::check::spec::DeclaredProblem,
    figures: &commands::files::Figures<'_>,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<i32, Failure> {
    let json = a.json.json;
    let map = commands::declared::lower(l, p)?;
    let (perturbation, ground) =
        commands::declared::perturbation_on_ground_text(&map, "--perturb", &a.perturb)?;
    let ranges =
        commands::declared::control_ranges_text(&map, "--control-range", &a.control_range)?;
    let axes = match &a.axes {
        None => None,
        Some(t) => match t.split(',').map(str::trim).collect::<Vec<_>>().as_slice() {
            [x, y] => Some([x.to_string(), y.to_string()]),
            _ => {
                return Err(Failure::argument(format!(
                    "--axes: `{t}` is not two section coordinates `A,B` (model `{}`: {})",
                    map.model().name,
                    map.coordinate_names().join(", ")
                )));
            }
        },
    };
    let request = commands::reach::DeclaredReachRequest {
        perturbation,
        ranges,
        samples: a.samples,
        seed: a.seed,
        axes,
        ground: commands::reach::step_ground("--perturb", &ground)?,
    };
    let r = commands::reach::run_declared(l, &map, &request, figures, a.csv.as_deref())?;
    super::args::write_files(&r.files, json, err)?;
    let text = if json {
        pretty(&r.document) + "\n"
    } else {
        l.echo() + &render_declared(&r.report)
    };
    let _ = out.write_all(text.as_bytes());
    Ok(0)
}

/// The text of a declared model's reach report.
fn render_declared(r: &crate::reach::declared::DeclaredReachReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let section = |x: &[f64]| {
        r.coordinates
            .iter()
            .zip(&r.units)
            .zip(x)
            .map(|((n, u), v)| {
                if u.is_empty() {
                    format!("{n} {v:.6}")
                } else {
                    format!("{n} {v:.6} {u}")
                }
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let _ = writeln!(
        s,
        "problem {} (declared model {}): the sections one step reaches, {} control samples (seed {})",
        r.problem, r.model, r.samples, r.seed
    );
    let _ = writeln!(s, "  start  {}", section(&r.start));
    if r.ground != 0.0 {
        let _ = writeln!(s, "  ground of the step {:+} m", r.ground);
    }
    let _ = writeln!(
        s,
        "  target {} (distance {:.6e} from the start, SI units mixed)",
        section(&r.target),
        r.target_distance
    );
    let _ = writeln!(s, "  controls drawn:");
    for c in &r.ranges {
        let how = match (c.given, c.logarithmic) {
            (true, _) => ", as given",
            (false, true) => ", log-uniform",
            (false, false) => "",
        };
        let (from, to, unit) = if c.unit.is_empty() {
            (c.from.to_degrees(), c.to.to_degrees(), "deg")
        } else {
            (c.from, c.to, c.unit.as_str())
        };
        let _ = writeln!(s, "    {:<8} {from:.6} to {to:.6} {unit}{how}", c.name);
    }
    let _ = writeln!(
        s,
        "  in the domain: {} of {} samples",
        r.in_domain, r.samples
    );
    match (&r.nearest, &r.spans) {
        (Some(n), Some(spans)) => {
            let _ = writeln!(
                s,
                "  nearest to the target: distance {:.6e} (SI units mixed), at {}",
                n.distance,
                section(&n.section)
            );
            let _ = writeln!(s, "  reached, per coordinate:");
            for ((name, unit), [lo, hi]) in r.coordinates.iter().zip(&r.units).zip(spans) {
                let _ = writeln!(s, "    {name:<8} {lo:.6} to {hi:.6} {unit}");
            }
        }
        _ => {
            let _ = writeln!(s, "  no sample stayed in the domain");
        }
    }
    s
}

fn render(r: &ReachReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let a = |x: &Apex<f64>| {
        format!(
            "x {:.6} m, xd {:.6} m/s, y {:.6} m, yd {:.6} m/s, z {:.6} m",
            x.x, x.xd, x.y, x.yd, x.z
        )
    };
    let _ = writeln!(
        s,
        "problem {}: the apexes one step reaches, {} control samples (seed {})",
        r.problem, r.samples, r.seed
    );
    let _ = writeln!(s, "  start  {}", a(&r.start));
    if r.ground != 0.0 {
        let _ = writeln!(s, "  ground of the step {:+} m", r.ground);
    }
    let _ = writeln!(
        s,
        "  target {} ({:.6} m from the start)",
        a(&r.target),
        r.target_offset
    );
    let _ = writeln!(s, "  controls drawn:");
    for c in &r.ranges {
        let (from, to, unit) = match c.name {
            "theta" | "phi" => (c.from.to_degrees(), c.to.to_degrees(), "deg"),
            "fx" | "fy" | "dl" => (c.from, c.to, "m"),
            _ => (c.from, c.to, "N/m"),
        };
        let how = if c.logarithmic { ", log-uniform" } else { "" };
        let _ = writeln!(s, "    {:<6} {from:.6} to {to:.6} {unit}{how}", c.name);
    }
    let _ = writeln!(
        s,
        "  in the domain: {} of {} samples",
        r.in_domain, r.samples
    );
    match &r.nearest {
        Some(n) => {
            let _ = writeln!(
                s,
                "  nearest to the target: distance {:.6e} (m, m/s), at {}",
                n.distance,
                a(&n.apex)
            );
        }
        None => {
            let _ = writeln!(s, "  no sample stayed in the domain");
        }
    }
    match r.least_speed_when_displaced {
        Some(v) => {
            let _ = writeln!(
                s,
                "  least horizontal speed at apex among samples displaced by half the offset or more: {v:.6e} m/s (0 would be a one-step lane change ending at rest)"
            );
        }
        None if r.target_offset > 0.0 => {
            let _ = writeln!(
                s,
                "  no sample moved the body by half the offset to the target"
            );
        }
        None => {}
    }
    s
}
