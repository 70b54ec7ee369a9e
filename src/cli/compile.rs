//! `slipc compile`: the lowered target map of a problem — unknowns, equations as written,
//! reference point, `f*`, residual and Jacobian at the reference with its singular values.

use std::io::Write;
use std::path::PathBuf;

use clap::{Args, ValueEnum};
use serde::Serialize;

use super::load::{self, color};
use super::output::{Failure, pretty};
use crate::lower::{Equation, TargetMap, Unknown};
use crate::model::{Apex, Controls};
use crate::solve::{ParametrisedMap, singular_values};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Emit {
    Text,
    Json,
}

#[derive(Debug, Args)]
pub struct CompileArgs {
    /// The spec file.
    pub spec: PathBuf,
    /// Override a field of the spec, e.g. `running.contact_speed=7.5m/s`,
    /// `sprinter.mass=80kg` (repeatable; checked like the spec and echoed in the report).
    #[arg(long = "set", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// The problem to compile (default: the first in the file).
    #[arg(long)]
    pub problem: Option<String>,
    /// Output form.
    #[arg(long, value_enum, default_value_t = Emit::Text)]
    pub emit: Emit,
    /// Same as `--emit json`.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct EquationOut<'a> {
    #[serde(flatten)]
    equation: &'a Equation,
    /// The lowered expression (`h_i` of the final apex, or the synergy residual `lhs - rhs`).
    expr: String,
}

#[derive(Serialize)]
struct Reference {
    apexes: Vec<Apex<f64>>,
    controls: Vec<Controls<f64>>,
    chart_controls: Vec<Vec<f64>>,
    unknowns: Vec<f64>,
}

#[derive(Serialize)]
struct Scaling {
    unknowns: String,
    rows: String,
}

#[derive(Serialize)]
struct CompileReport<'a> {
    problem: &'a str,
    gait: &'a str,
    maneuver: Option<&'a str>,
    horizon: usize,
    chart: crate::model::Chart,
    start: usize,
    unknowns: &'a [Unknown],
    equations: Vec<EquationOut<'a>>,
    reference: Reference,
    target: Vec<f64>,
    residual: Vec<f64>,
    jacobian: Vec<Vec<f64>>,
    singular_values: Vec<f64>,
    scaling: Scaling,
}

fn report(map: &TargetMap) -> Result<CompileReport<'_>, Failure> {
    let p0 = map.reference_parameters();
    let lin = map.linearise(&p0, &map.reference_unknowns).map_err(|e| {
        Failure::coded(
            format!("domain.{}", e.leave.code()),
            format!("the reference point leaves the domain: {e}"),
            1,
        )
    })?;
    let l = map.slip.params.leg();
    let equations = map
        .equations
        .iter()
        .enumerate()
        .map(|(i, e)| EquationOut {
            equation: e,
            expr: if i < map.problem.criteria.len() {
                map.problem.criteria[i].expr.to_string()
            } else {
                map.problem.synergies[i - map.problem.criteria.len()]
                    .residual
                    .to_string()
            },
        })
        .collect();
    let k = map
        .unknowns
        .iter()
        .find(|u| u.unit == "k*")
        .map(|u| u.scale)
        .unwrap_or(map.reference_controls[0][2]);
    Ok(CompileReport {
        problem: &map.problem.name,
        gait: &map.problem.gait,
        maneuver: map.problem.maneuver.as_deref(),
        horizon: map.horizon,
        chart: map.chart,
        start: map.start,
        unknowns: &map.unknowns,
        equations,
        reference: Reference {
            apexes: map.reference_apexes.clone(),
            controls: map
                .reference_controls
                .iter()
                .map(|c| Controls::from_array(map.chart.to_angles(c, l)))
                .collect(),
            chart_controls: map.reference_controls.clone(),
            unknowns: map.reference_unknowns.iter().copied().collect(),
        },
        target: map.equations.iter().map(|e| e.target).collect(),
        residual: lin.f.iter().copied().collect(),
        jacobian: (0..lin.f_u.nrows())
            .map(|r| lin.f_u.row(r).iter().copied().collect())
            .collect(),
        singular_values: singular_values(&lin.f_u)
            .map_err(|e| Failure::coded("internal", format!("df/dU at the reference: {e}"), 1))?,
        scaling: Scaling {
            unknowns: format!(
                "angles in rad, foot offsets in units of the leg (l = {l} m), stiffnesses in units of k* = {k:.6e} N/m"
            ),
            rows: "each equation divided by the largest entry of its row of df/dU at the reference"
                .into(),
        },
    })
}

pub fn run(a: &CompileArgs, out: &mut dyn Write) -> Result<i32, Failure> {
    let json = a.json || a.emit == Emit::Json;
    let l = load::load(&a.spec, &a.set, color() && !json)?;
    let p = load::problem(&l, a.problem.as_deref())?;
    let map = load::lower(&l, p)?;
    let r = report(&map)?;
    let text = if json {
        pretty(&l.document(&r)) + "\n"
    } else {
        l.echo() + &render(&r)
    };
    let _ = out.write_all(text.as_bytes());
    Ok(0)
}

fn e(v: f64) -> String {
    format!("{:.6e}", clean(v, 1e-12))
}

/// Printed noise would make reports differ between machines: entries below `floor` are zeros.
fn clean(v: f64, floor: f64) -> f64 {
    if v.abs() < floor { 0.0 } else { v }
}

fn render(r: &CompileReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "problem {}: gait {}{}, horizon {}, chart {}",
        r.problem,
        r.gait,
        r.maneuver
            .map(|m| format!(" (maneuver {m})"))
            .unwrap_or_default(),
        r.horizon,
        r.chart
    );
    let _ = writeln!(s, "\nunknowns U ({}):", r.unknowns.len());
    for (k, u) in r.unknowns.iter().enumerate() {
        let _ = writeln!(
            s,
            "  U[{k}] = {:<10} / {} {}   reference {}",
            u.name,
            e(u.scale),
            u.unit,
            e(r.reference.unknowns[k])
        );
    }
    let _ = writeln!(s, "\nequations f(x_0, U) = f* ({}):", r.equations.len());
    for (i, q) in r.equations.iter().enumerate() {
        let _ = writeln!(
            s,
            "  f[{i}] {:<9} {:<28} = {:<28} f* = {}  row scale {}",
            q.equation.kind,
            q.equation.text,
            q.expr,
            e(q.equation.target),
            e(q.equation.scale)
        );
    }
    let _ = writeln!(s, "\nreference point:");
    for (j, a) in r.reference.apexes.iter().enumerate() {
        let _ = writeln!(
            s,
            "  x*_{j} = (x {}, xd {}, y {}, yd {}, z {})",
            e(a.x),
            e(a.xd),
            e(a.y),
            e(a.yd),
            e(a.z)
        );
    }
    for (j, u) in r.reference.controls.iter().enumerate() {
        let _ = writeln!(
            s,
            "  u*_{j} = (theta {} rad, phi {} rad, kc {} N/m, kd {} N/m)",
            e(u.theta),
            e(u.phi),
            e(u.kc),
            e(u.kd)
        );
    }
    let _ = writeln!(
        s,
        "\nresidual S (f - f*) at the reference: {}",
        r.residual
            .iter()
            .map(|v| format!("{:.1e}", clean(*v, 1e-12)))
            .collect::<Vec<_>>()
            .join(" ")
    );
    let _ = writeln!(
        s,
        "\nJacobian S df/dU at the reference (rows equations, columns unknowns):"
    );
    for row in &r.jacobian {
        let _ = writeln!(
            s,
            "  {}",
            row.iter()
                .map(|v| format!("{:>11.4e}", clean(*v, 1e-10)))
                .collect::<Vec<_>>()
                .join(" ")
        );
    }
    let _ = writeln!(
        s,
        "singular values: {}",
        r.singular_values
            .iter()
            .map(|v| format!("{v:.4e}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    let _ = writeln!(
        s,
        "\nscaling: unknowns: {}; rows: {}",
        r.scaling.unknowns, r.scaling.rows
    );
    s
}
