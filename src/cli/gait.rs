//! `slipc gait`: the solved reference gait — controls, apex state, contact and flight times,
//! step length, leg compression, peak leg force in body weights; with `--sweep`, a family of
//! gaits over one defining value (`lower::gait_sweep`), as a table, JSON or CSV.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use super::args::{JsonArg, SpecArgs};
use super::output::{Failure, pretty};
use crate::commands;
use crate::commands::gait::GaitsDoc;
use crate::lower::gait_sweep::GaitSweep;

#[derive(Debug, Args)]
pub struct GaitArgs {
    #[command(flatten)]
    pub spec: SpecArgs,
    /// The gait to solve (default: every gait in the file).
    #[arg(long)]
    pub gait: Option<String>,
    #[command(flatten)]
    pub json: JsonArg,
    /// Sweep one defining value of a gait, each gait continued from the previous one, e.g.
    /// `running.contact_speed=5m/s:9m/s:0.1m/s` (FROM:TO:STEP, units as for --set; at most
    /// 10001 points).
    #[arg(long, value_name = "NAME=FROM:TO:STEP", allow_hyphen_values = true)]
    pub sweep: Option<String>,
    /// With --sweep: also write the family's rows as CSV (a header with units).
    #[arg(long, value_name = "FILE", requires = "sweep")]
    pub csv: Option<PathBuf>,
}

pub fn run(a: &GaitArgs, out: &mut dyn Write, err: &mut dyn Write) -> Result<i32, Failure> {
    let json = a.json.json;
    // The sweep's own syntax first: a malformed argument is told before the spec is read.
    let sweep = a
        .sweep
        .as_deref()
        .map(commands::gait::sweep_arg)
        .transpose()?;
    if let Some(csv) = &a.csv {
        commands::files::check(&[a.spec.path()], &[("--csv", csv)])?;
    }
    let l = a.spec.load(json)?;
    if let Some(arg) = sweep {
        let (sweep, files) = commands::gait::sweep(&l, &arg, a.gait.as_deref(), a.csv.as_deref())?;
        // Files first, so a failure to write is reported before the report claims success.
        super::args::write_files(&files, json, err)?;
        let text = if json {
            pretty(&l.document(&sweep)) + "\n"
        } else {
            l.echo() + &render_sweep(&sweep)
        };
        let _ = out.write_all(text.as_bytes());
        return Ok(0);
    }
    let doc = commands::gait::gaits(&l, a.gait.as_deref())?;
    let text = if json {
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
    for g in &d.declared {
        let _ = writeln!(
            s,
            "gait {} (periodic, declared model {}): solved in {} Gauss-Newton step{}, periodic to {:.2e}",
            g.name,
            g.model,
            g.gait.iterations,
            if g.gait.iterations == 1 { "" } else { "s" },
            g.gait.residual
        );
        let u: Vec<String> = g
            .control_names
            .iter()
            .zip(&g.gait.controls)
            .map(|(n, v)| format!("{n} {v:.10}"))
            .collect();
        let _ = writeln!(s, "  controls u*: {}", u.join(", "));
        let _ = writeln!(s, "  {:<12} {:>18} {:>18}", "coordinate", "x*_0", "x*_1");
        for (k, n) in g.coordinate_names.iter().enumerate() {
            let _ = writeln!(
                s,
                "  {n:<12} {:>18.12} {:>18.12}",
                g.gait.coordinates[k], g.gait.next[k]
            );
        }
        let ev: Vec<String> = g
            .events
            .iter()
            .map(|(e, t)| format!("{e} at {t:.6} s"))
            .collect();
        let _ = writeln!(s, "  step {:.6} s: {}", g.duration, ev.join(", "));
    }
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

fn render_sweep(w: &GaitSweep) -> String {
    use std::fmt::Write as _;
    let p = &w.sweep;
    let mut s = format!(
        "gait {} swept over {} from {} to {} {} in steps of {} ({} points), each continued from the previous:\n",
        p.gait, p.field, p.from, p.to, p.unit, p.step, p.points
    );
    let _ = writeln!(
        s,
        "{:>14} {:>10} {:>10} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8}",
        format!("{} ({})", p.field, p.unit),
        "theta(°)",
        "k(kN/m)",
        "apex z(m)",
        "xd(m/s)",
        "contact(s)",
        "flight(s)",
        "vc(m/s)",
        "compr(m)",
        "flight h(m)",
        "peak(BW)"
    );
    for r in &w.rows {
        match &r.gait {
            Some(g) => {
                let u = g.controls[0];
                let m = &g.summary;
                let _ = writeln!(
                    s,
                    "{:>14.6} {:>10.4} {:>10.4} {:>9.5} {:>9.5} {:>9.5} {:>9.5} {:>9.5} {:>9.5} {:>9.5} {:>8.4}",
                    r.value,
                    u.theta.to_degrees(),
                    u.kc / 1e3,
                    g.apex.z,
                    g.apex.xd,
                    m.contact_time,
                    m.flight_time,
                    m.contact_speed,
                    m.leg_compression,
                    m.flight_height,
                    m.peak_force
                );
            }
            None => {
                let _ = writeln!(s, "{:>14.6} no gait", r.value);
            }
        }
    }
    match &w.end {
        None => {
            let _ = writeln!(s, "every value of the sweep has its gait");
        }
        Some(e) => {
            match e.last_solved {
                Some(v) => {
                    let _ = write!(
                        s,
                        "the family ends after {} = {v} {}: at {} {}",
                        p.field, p.unit, e.value, p.unit
                    );
                }
                None => {
                    let _ = write!(
                        s,
                        "no value of the sweep has a gait; at the last, {} {}",
                        e.value, p.unit
                    );
                }
            }
            let _ = writeln!(s, ": {}", e.reason);
            if e.not_tried > 0 {
                let _ = writeln!(s, "({} values past it not tried)", e.not_tried);
            }
        }
    }
    s
}
