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
    /// The reached apexes (displacement against speed).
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
    let perturbation = commands::values::perturbation_text("--perturb", &a.perturb)?;
    let figures = a.figure.formats()?;
    let mut outputs = a.figure.outputs();
    if let Some(p) = &a.csv {
        outputs.push(("--csv", p));
    }
    commands::files::check(&[a.spec.path()], &outputs)?;
    let l = a.spec.load(json)?;
    let p = load::problem(&l, a.problem.problem.as_deref())?;
    let map = load::lower(&l, p)?;
    let request = ReachRequest {
        perturbation,
        samples: a.samples,
        seed: a.seed,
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
