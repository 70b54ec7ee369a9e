//! `slipc check`: the implicit function theorem's conditions (§2.3) and the least horizon
//! (§2.4) for one problem.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use super::load::{self, color};
use super::output::{Failure, pretty};
use crate::deadbeat::{CheckReport, check};

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The spec file.
    pub spec: PathBuf,
    /// Override a field of the spec, e.g. `running.contact_speed=7.5m/s`,
    /// `sprinter.mass=80kg` (repeatable; checked like the spec and echoed in the report).
    #[arg(long = "set", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// The problem to check (default: the first in the file).
    #[arg(long)]
    pub problem: Option<String>,
    /// Print the stable JSON document instead of text.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub gains: super::gains::GainsArgs,
}

pub fn run(a: &CheckArgs, out: &mut dyn Write, err: &mut dyn Write) -> Result<i32, Failure> {
    crate::plot::check_outputs(&[&a.spec], &a.gains.outputs())
        .map_err(|e| Failure::argument(e.to_string()))?;
    let l = load::load(&a.spec, &a.set, color() && !a.json)?;
    // Without --problem every problem of the spec is checked, never silently the first alone.
    let problems: Vec<&crate::check::spec::Problem> = match a.problem.as_deref() {
        Some(n) => vec![load::problem(&l, Some(n))?],
        None if l.spec.problems.len() > 1 => l.spec.problems.iter().collect(),
        None => vec![load::problem(&l, None)?],
    };
    if problems.len() > 1 && a.gains.gains_csv.is_some() {
        return Err(Failure::argument(format!(
            "--gains-csv writes the gains of one problem, and {} has {}: pick one with --problem",
            l.path,
            problems.len()
        )));
    }
    let (mut docs, mut texts, mut holds) = (Vec::new(), Vec::new(), true);
    for p in &problems {
        let map = load::lower(&l, p)?;
        let report = check(&map);
        holds &= report.holds;
        let gains = a
            .gains
            .wanted()
            .then(|| crate::deadbeat::gains::at_reference(&map));
        if let Some(g) = &gains {
            super::gains::write(&a.gains, g, a.json, err)?;
        }
        let mut doc = l.document(&report);
        if let (Some(g), Some(obj)) = (&gains, doc.as_object_mut()) {
            let (value, error) = super::gains::to_json(g);
            obj.insert("gains".into(), value);
            if let Some(e) = error {
                obj.insert("gains_error".into(), e);
            }
        }
        docs.push(doc);
        let mut t = render(&report);
        if a.gains.gains
            && let Some(g) = &gains
        {
            t += &super::gains::render(g);
        }
        texts.push(t);
    }
    let text = if a.json {
        match docs.len() {
            1 => pretty(&docs[0]) + "\n",
            _ => {
                // One document per problem, each as `check --problem` would print it.
                for d in &mut docs {
                    if let Some(o) = d.as_object_mut() {
                        o.remove("schema");
                        o.remove("overrides");
                    }
                }
                let body = serde_json::json!({ "holds": holds, "problems": docs });
                pretty(&l.document(&body)) + "\n"
            }
        }
    } else {
        let mut t = l.echo();
        if texts.len() > 1 {
            t += &format!("{}: {} problems, each checked\n\n", l.path, texts.len());
        }
        t + &texts.join("\n")
    };
    let _ = out.write_all(text.as_bytes());
    Ok(if holds { 0 } else { 1 })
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
