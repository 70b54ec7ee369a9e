//! `slipc gait`: the solved reference gait — controls, apex state, contact and flight times,
//! step length, leg compression, peak leg force in body weights.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use serde::Serialize;

use super::load::{self, color};
use super::output::{Failure, pretty};
use crate::lower::GaitReport;

#[derive(Debug, Args)]
pub struct GaitArgs {
    /// The spec file.
    pub spec: PathBuf,
    /// Override a field of the spec, e.g. `running.contact_speed=7.5m/s`,
    /// `sprinter.mass=80kg` (repeatable; checked like the spec and echoed in the report).
    #[arg(long = "set", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// The gait to solve (default: every gait in the file).
    #[arg(long)]
    pub gait: Option<String>,
    /// Print the stable JSON document instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct GaitsDoc {
    gaits: Vec<GaitReport>,
}

pub fn run(a: &GaitArgs, out: &mut dyn Write) -> Result<i32, Failure> {
    let l = load::load(&a.spec, &a.set, color() && !a.json)?;
    let names: Vec<String> = match &a.gait {
        Some(n) => {
            if l.spec.gait(n).is_none() {
                let all: Vec<&str> = l.spec.gaits.iter().map(|g| g.name.as_str()).collect();
                return Err(Failure::argument(format!(
                    "no gait named `{n}` in {} (it has: {})",
                    l.path,
                    all.join(", ")
                )));
            }
            vec![n.clone()]
        }
        None => l.spec.gaits.iter().map(|g| g.name.clone()).collect(),
    };
    let mut reports = Vec::new();
    for name in names {
        reports.push(
            crate::lower::gait_report(&l.spec, &name).map_err(|e| load::lower_failure(&e, &l))?,
        );
    }
    let doc = GaitsDoc { gaits: reports };
    let text = if a.json {
        pretty(&l.document(&doc)) + "\n"
    } else {
        l.echo() + &render(&doc)
    };
    let _ = out.write_all(text.as_bytes());
    Ok(0)
}

fn render(d: &GaitsDoc) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    for g in &d.gaits {
        let _ = writeln!(s, "gait {} (kind {}, model {}):", g.name, g.kind, g.model);
        for (j, u) in g.controls.iter().enumerate() {
            let _ = writeln!(
                s,
                "  controls u*_{j}: theta {:.10}° ({:.10} rad), phi {:.10}°, kc {:.10} N/m, kd {:.10} N/m",
                u.theta.to_degrees(),
                u.theta,
                u.phi.to_degrees(),
                u.kc,
                u.kd
            );
        }
        let a = &g.apex;
        let _ = writeln!(
            s,
            "  apex x*_0: x {:.10} m, xd {:.10} m/s, y {:.10} m, yd {:.10} m/s, z {:.10} m",
            a.x, a.xd, a.y, a.yd, a.z
        );
        let m = &g.summary;
        let _ = writeln!(s, "  contact time      {:.10} s", m.contact_time);
        let _ = writeln!(s, "  flight time       {:.10} s", m.flight_time);
        let _ = writeln!(s, "  contact speed     {:.10} m/s", m.contact_speed);
        let _ = writeln!(s, "  step length       {:.10} m", m.step_length);
        let _ = writeln!(s, "  leg compression   {:.10} m", m.leg_compression);
        let _ = writeln!(s, "  peak leg force    {:.10} body weights", m.peak_force);
        let _ = writeln!(
            s,
            "  flight height     {:.10} m above touchdown (l cos theta = {:.10} m)",
            m.flight_height, m.touchdown_height
        );
        if let Some(c) = g.centre {
            let _ = writeln!(
                s,
                "  turn {:.10}° per step about the centre ({:.10}, {:.10}) m",
                g.turn.to_degrees(),
                c[0],
                c[1]
            );
        }
    }
    s
}
