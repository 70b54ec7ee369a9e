//! `slipc reach`: the apexes one step can reach from a perturbed apex, sampled over every
//! control of the problem's first step (paper Appendix A), and how near they come to the
//! reference's next apex. The computation is `reach::reach`; this file parses and prints.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use super::load::{self, color};
use super::output::{Failure, pretty};
use crate::deadbeat::law::Perturbation;
use crate::model::Apex;
use crate::reach::{ReachConfig, ReachReport, figure, reach};

#[derive(Debug, Args)]
pub struct ReachArgs {
    /// The spec file.
    pub spec: PathBuf,
    /// Override a field of the spec (repeatable; checked like the spec).
    #[arg(long = "set", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Deltas of the start apex from the reference, e.g. `y=-0.1` (m, m/s): the target is
    /// the reference's next apex.
    #[arg(long, allow_hyphen_values = true, default_value = "")]
    pub perturb: String,
    /// The problem whose chart and actuation give the controls (default: the first).
    #[arg(long)]
    pub problem: Option<String>,
    /// Number of control samples.
    #[arg(long, default_value_t = 2000)]
    pub samples: usize,
    /// Seed of the samples (the same seed gives the same samples on every machine).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Draw the reached apexes (displacement against speed) to this PNG or SVG file.
    #[arg(long, value_name = "FILE")]
    pub figure: Option<PathBuf>,
    /// Write every reached apex with its controls to this CSV file (SI, radians).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Print the stable JSON document instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &ReachArgs, out: &mut dyn Write, err: &mut dyn Write) -> Result<i32, Failure> {
    let perturbation = Perturbation::parse(&a.perturb)
        .map_err(|m| Failure::argument(format!("--perturb: {m}")))?;
    super::limits::deltas("--perturb", &Apex::<f64>::NAMES, &perturbation.0)?;
    let mut outputs: Vec<(&str, &std::path::Path)> = Vec::new();
    if let Some(p) = &a.figure {
        if crate::plot::Format::of(p).is_none() {
            return Err(Failure::argument(format!(
                "--figure {}: a figure file must end in .png or .svg",
                p.display()
            )));
        }
        outputs.push(("--figure", p));
    }
    if let Some(p) = &a.csv {
        outputs.push(("--csv", p));
    }
    crate::plot::check_outputs(&[&a.spec], &outputs)
        .map_err(|e| Failure::argument(e.to_string()))?;
    let l = load::load(&a.spec, &a.set, color() && !a.json)?;
    let p = load::problem(&l, a.problem.as_deref())?;
    let map = load::lower(&l, p)?;
    let start = perturbation.apply(&map.reference_apexes[0]);
    let config = ReachConfig {
        samples: a.samples,
        seed: a.seed,
    };
    let r = reach(&map, &start, &map.reference_apexes[1], &config)
        .map_err(|e| Failure::argument(e.to_string()))?;
    if let Some(path) = &a.figure {
        figure::write(&r, path).map_err(|e| Failure::coded("io", e.to_string(), 1))?;
        if !a.json {
            let _ = writeln!(err, "wrote {}", path.display());
        }
    }
    if let Some(path) = &a.csv {
        let io = |e: &dyn std::fmt::Display| {
            Failure::coded("io", format!("cannot write {}: {e}", path.display()), 1)
        };
        let bytes = r.csv_bytes().map_err(|e| io(&e))?;
        crate::plot::write_atomically(path, &bytes).map_err(|e| io(&e))?;
        if !a.json {
            let _ = writeln!(err, "wrote {} ({} rows)", path.display(), r.reached.len());
        }
    }
    let text = if a.json {
        pretty(&l.document(&r)) + "\n"
    } else {
        l.echo() + &render(&r)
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
