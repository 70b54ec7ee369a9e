//! `slipc check`: the implicit function theorem's conditions (§2.3) and the least horizon
//! (§2.4) for one problem.

use std::io::Write;

use clap::Args;

use super::args::{JsonArg, SpecArgs};
use super::output::{Failure, pretty};
use crate::commands;
use crate::deadbeat::CheckReport;

#[derive(Debug, Args)]
pub struct CheckArgs {
    #[command(flatten)]
    pub spec: SpecArgs,
    /// The problem to check (default: every problem of the file).
    #[arg(long)]
    pub problem: Option<String>,
    #[command(flatten)]
    pub json: JsonArg,
    #[command(flatten)]
    pub gains: super::gains::GainsArgs,
}

pub fn run(a: &CheckArgs, out: &mut dyn Write, err: &mut dyn Write) -> Result<i32, Failure> {
    let json = a.json.json;
    commands::files::check(&[a.spec.path()], &a.gains.outputs())?;
    let l = a.spec.load(json)?;
    let c = commands::check::run(&l, a.problem.as_deref(), a.gains.wanted())?;
    super::args::write_files(&c.files, json, err)?;
    let text = if json {
        pretty(&c.document) + "\n"
    } else {
        let mut t = l.echo();
        if c.problems.len() > 1 {
            t += &format!(
                "{}: {} problems, each checked\n\n",
                l.path,
                c.problems.len()
            );
        }
        let texts: Vec<String> = c
            .problems
            .iter()
            .map(|p| {
                let mut t = render(&p.report);
                if a.gains.gains
                    && let Some(g) = &p.gains
                {
                    t += &super::gains::render(g);
                }
                if a.gains.gains
                    && let Some(g) = &p.declared_gains
                {
                    t += &super::gains::render_declared(g);
                }
                t
            })
            .collect();
        let models: Vec<String> = c.models.iter().map(render_model).collect();
        let sep = if texts.is_empty() || models.is_empty() {
            ""
        } else {
            "\n"
        };
        t + &texts.join("\n") + sep + &models.join("\n")
    };
    let _ = out.write_all(text.as_bytes());
    Ok(if c.holds { 0 } else { 1 })
}

/// A declared model's report: what it declares and its step from the declared state.
pub fn render_model(r: &commands::model::ModelReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let q = |v: &commands::model::NamedVar| {
        if v.unit.is_empty() {
            format!("{} {:.10}", v.name, v.value)
        } else {
            format!("{} {:.10} {}", v.name, v.value, v.unit)
        }
    };
    let _ = writeln!(
        s,
        "declared model {}: checks, and a step from its declared state reaches the section `{}`",
        r.model, r.section
    );
    let _ = writeln!(
        s,
        "  parameters  {}",
        r.parameters.iter().map(q).collect::<Vec<_>>().join(", ")
    );
    let _ = writeln!(
        s,
        "  states      {}",
        r.states.iter().map(q).collect::<Vec<_>>().join(", ")
    );
    let _ = writeln!(
        s,
        "  controls    {}",
        r.controls.iter().map(q).collect::<Vec<_>>().join(", ")
    );
    let _ = writeln!(s, "  phases      {}", r.phases.join(", "));
    for e in &r.events {
        let _ = writeln!(
            s,
            "  event       {}: {} -> {} (guard crossing {})",
            e.event, e.from, e.to, e.direction
        );
    }
    let _ = writeln!(s, "  coordinates {}", r.coordinates.join(", "));
    let step = &r.reference_step;
    let _ = writeln!(
        s,
        "\nthe step from the declared state at the reference controls ({:.10} s):",
        step.duration
    );
    for (e, t) in &step.events {
        let _ = writeln!(s, "  {e:<14} at {t:.10} s");
    }
    let _ = writeln!(
        s,
        "  {:<12} {:>18} {:>18} {:>18}",
        "coordinate", "start", "after one step", "change"
    );
    for (k, name) in r.coordinates.iter().enumerate() {
        let _ = writeln!(
            s,
            "  {:<12} {:>18.10} {:>18.10} {:>18.3e}",
            name, step.start[k], step.end[k], step.change[k]
        );
    }
    s
}

/// Up to 8 names, then how many there are (the JSON report lists them all).
fn listed(names: &[String]) -> String {
    if names.len() <= 8 {
        names.join(", ")
    } else {
        format!("{}, … ({} in all)", names[..8].join(", "), names.len())
    }
}

pub fn render(r: &CheckReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "problem {}: a deadbeat control law {}",
        r.problem,
        if r.holds {
            "exists near the reference (all three conditions hold)"
        } else {
            "is not guaranteed: a condition of the implicit function theorem fails"
        }
    );
    for c in &r.conditions {
        let _ = writeln!(
            s,
            "  [{}] {}",
            if c.holds { "ok" } else { "FAIL" },
            c.message
        );
    }
    if !r.margins.is_empty() {
        let _ = writeln!(
            s,
            "\nmargins of the reference point (condition 2, smallest over the steps):"
        );
        for m in &r.margins {
            let _ = writeln!(
                s,
                "  {:<34} {:>12.4e} {:<6} (step {})",
                m.name, m.value, m.unit, m.step
            );
        }
    }
    if !r.singular_values.is_empty() {
        let _ = writeln!(
            s,
            "\nsingular values of the scaled df/dU (condition 3): {}",
            r.singular_values
                .iter()
                .map(|v| format!("{v:.4e}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
    }
    if let Some(k) = &r.blocks {
        let _ = writeln!(s, "block structure (Appendix B): {}", k.message);
    }
    if let Some(b) = &r.blame {
        if b.columns.is_empty() {
            let _ = writeln!(
                s,
                "to blame: rows {} (they depend on no unknown)",
                listed(&b.rows)
            );
        } else {
            let _ = writeln!(
                s,
                "to blame: rows {}; columns {}",
                listed(&b.rows),
                listed(&b.columns)
            );
        }
    }
    match r.least_horizon {
        Some(n) => {
            let _ = writeln!(
                s,
                "least horizon for these criteria (linear controllability, §2.4): {n} step{}",
                if n == 1 { "" } else { "s" }
            );
        }
        None => {
            let _ = writeln!(
                s,
                "least horizon: the criteria are not reachable within 6 steps of the linearised map"
            );
        }
    }
    for w in &r.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    s
}
