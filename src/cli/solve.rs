//! `slipc solve`: the deadbeat controls for a perturbation of the reference apex (§2.5).

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use serde::Serialize;

use super::load::{self, color};
use super::output::{Failure, pretty};
use crate::deadbeat::gains::GainsAt;
use crate::deadbeat::law::{self, Perturbation, Solution, SolveFailure};
use crate::model::Apex;

#[derive(Debug, Args)]
pub struct SolveArgs {
    /// The spec file.
    pub spec: PathBuf,
    /// Override a field of the spec, e.g. `running.contact_speed=7.5m/s`,
    /// `sprinter.mass=80kg` (repeatable; checked like the spec and echoed in the report).
    #[arg(long = "set", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Deltas from the reference apex, e.g. `y=0.05,xd=-0.03` (m, m/s).
    #[arg(long, allow_hyphen_values = true, default_value = "")]
    pub perturb: String,
    /// The problem to solve (default: the first in the file).
    #[arg(long)]
    pub problem: Option<String>,
    /// Print the stable JSON document instead of text.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub gains: super::gains::GainsArgs,
}

#[derive(Serialize)]
struct SolveReport<'a> {
    problem: &'a str,
    perturbation: Apex<f64>,
    initial: Apex<f64>,
    #[serde(flatten)]
    solution: &'a Solution,
    reference_apexes: &'a [Apex<f64>],
}

pub fn run(a: &SolveArgs, out: &mut dyn Write, err: &mut dyn Write) -> Result<i32, Failure> {
    let perturbation = Perturbation::parse(&a.perturb)
        .map_err(|m| Failure::argument(format!("--perturb: {m}")))?;
    super::limits::deltas("--perturb", &Apex::<f64>::NAMES, &perturbation.0)?;
    crate::plot::check_outputs(&[&a.spec], &a.gains.outputs())
        .map_err(|e| Failure::argument(e.to_string()))?;
    let l = load::load(&a.spec, &a.set, color() && !a.json)?;
    let p = load::problem(&l, a.problem.as_deref())?;
    let map = load::lower(&l, p)?;
    let x0 = perturbation.apply(&map.reference_apexes[0]);
    match law::solve(&map, &x0, &law::config(&map)) {
        Ok(sol) => {
            let r = SolveReport {
                problem: &map.problem.name,
                perturbation: Apex::from_array(perturbation.0),
                initial: x0,
                solution: &sol,
                reference_apexes: &map.reference_apexes,
            };
            let gains = a.gains.wanted().then(|| {
                crate::deadbeat::gains::gains(&map, &x0, &sol.unknowns, GainsAt::Solution)
            });
            if let Some(g) = &gains {
                super::gains::write(&a.gains, g, a.json, err)?;
            }
            let text = if a.json {
                let mut doc = l.document(&r);
                if let (Some(g), Some(obj)) = (&gains, doc.as_object_mut()) {
                    let (value, error) = super::gains::to_json(g);
                    obj.insert("gains".into(), value);
                    if let Some(e) = error {
                        obj.insert("gains_error".into(), e);
                    }
                }
                pretty(&doc) + "\n"
            } else {
                let mut t = l.echo() + &render(&r, &map.chart.names(), map.slip.params.leg());
                if a.gains.gains
                    && let Some(g) = &gains
                {
                    t += &super::gains::render(g);
                }
                t
            };
            let _ = out.write_all(text.as_bytes());
            Ok(0)
        }
        Err(e) => Err(failure(&e, &perturbation)),
    }
}

fn failure(e: &SolveFailure, perturbation: &Perturbation) -> Failure {
    Failure::law(e, Some(perturbation))
}

fn render(r: &SolveReport, names: &[&str; 4], _leg: f64) -> String {
    use std::fmt::Write as _;
    let s_ = r.solution;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "problem {}: deadbeat controls for the perturbation",
        r.problem
    );
    let p = r.perturbation.to_array();
    let d: Vec<String> = Apex::<f64>::NAMES
        .iter()
        .zip(p)
        .filter(|(_, v)| *v != 0.0)
        .map(|(n, v)| format!("{n} {v:+}"))
        .collect();
    let _ = writeln!(
        s,
        "  perturbation: {}",
        if d.is_empty() {
            "none".to_string()
        } else {
            d.join(", ")
        }
    );
    let _ = writeln!(
        s,
        "\n{:>5} {:>14} {:>14} {:>14} {:>14}",
        "step", "theta [deg]", "phi [deg]", "kc [N/m]", "kd [N/m]"
    );
    for (j, u) in s_.controls.iter().enumerate() {
        let _ = writeln!(
            s,
            "{j:>5} {:>14.6} {:>14.6} {:>14.3} {:>14.3}",
            u.theta.to_degrees(),
            u.phi.to_degrees(),
            u.kc,
            u.kd
        );
    }
    if names[0] != "theta" {
        let _ = writeln!(s, "  in the {} chart:", names.join(", "));
        for (j, c) in s_.chart_controls.iter().enumerate() {
            let _ = writeln!(
                s,
                "{j:>5} {:>14.6} {:>14.6} {:>14.3} {:>14.3}",
                c[0], c[1], c[2], c[3]
            );
        }
    }
    let _ = writeln!(
        s,
        "\n{:>5} {:>14} {:>14} {:>14} {:>14} {:>14}",
        "apex", "x", "xd", "y", "yd", "z"
    );
    for (j, a) in s_.apexes.iter().enumerate() {
        let _ = writeln!(
            s,
            "{j:>5} {:>14.9} {:>14.9} {:>14.9} {:>14.9} {:>14.9}",
            clean(a.x),
            clean(a.xd),
            clean(a.y),
            clean(a.yd),
            clean(a.z)
        );
    }
    let _ = writeln!(
        s,
        "\nresidual max |f - f*| = {:.2e} (re-checked at a finer integrator accuracy)",
        s_.residual
    );
    let _ = writeln!(
        s,
        "one-step distance |x_1 - x*_1| = {:.6e} (all five apex components); in the criteria |h(x_1) - h(x*_1)| = {}",
        s_.one_step_distance,
        s_.one_step_criteria_distance
            .map(|d| format!("{d:.6e}"))
            .unwrap_or_else(|| "not finite (a criterion is not finite at x_1)".into())
    );
    let st = &s_.stats;
    let _ = writeln!(
        s,
        "continuation: accepted steps {}, rejected {} ({} by the branch guard), Newton iterations {}",
        st.accepted, st.rejected, st.guarded, st.newton_iterations
    );
    s
}

/// Below the printed precision a value is zero, whatever its sign (no `-0.000000000`).
fn clean(v: f64) -> f64 {
    if v.abs() < 5e-10 { 0.0 } else { v }
}
