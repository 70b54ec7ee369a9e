//! `slipc compile`: the lowered target map of a problem — unknowns, equations as written,
//! reference point, `f*`, residual and Jacobian at the reference with its singular values.

use std::io::Write;

use clap::{Args, ValueEnum};

use super::args::SpecArgs;
use super::output::{Failure, pretty};
use crate::commands::compile::{CompileReport, report};
use crate::commands::spec as load;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Emit {
    Text,
    Json,
}

#[derive(Debug, Args)]
pub struct CompileArgs {
    #[command(flatten)]
    pub spec: SpecArgs,
    #[command(flatten)]
    pub problem: super::args::ProblemArg,
    /// Output form.
    #[arg(long, value_enum, default_value_t = Emit::Text)]
    pub emit: Emit,
    /// Same as `--emit json`.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &CompileArgs, out: &mut dyn Write) -> Result<i32, Failure> {
    let json = a.json || a.emit == Emit::Json;
    let l = a.spec.load(json)?;
    if let Some(p) = crate::commands::declared::pick(&l, a.problem.problem.as_deref()) {
        let map = crate::commands::declared::lower(&l, p)?;
        let r = crate::commands::compile::declared_report(&map)?;
        let text = if json {
            pretty(&l.document(&r)) + "\n"
        } else {
            l.echo() + &render_declared(&r)
        };
        let _ = out.write_all(text.as_bytes());
        return Ok(0);
    }
    let p = load::problem(&l, a.problem.problem.as_deref())?;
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
    s += &equations(&r.equations);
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
    s + &numbers(&r.residual, &r.jacobian, &r.singular_values, &r.scaling)
}

/// `name [unit]`, or the name alone where it has no unit.
fn named(name: &str, unit: &str) -> String {
    if unit.is_empty() || unit == "1" {
        name.to_string()
    } else {
        format!("{name} [{unit}]")
    }
}

/// The text of a declared problem's compiled form: as the built-in's, in the model's names.
fn render_declared(r: &crate::commands::compile::DeclaredCompileReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "problem {}: declared model {}, gait {}, horizon {}",
        r.problem, r.model, r.gait, r.horizon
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
    s += &equations(&r.equations);
    let _ = writeln!(s, "\nreference point:");
    let list = |names: &[String], units: &[String], values: &[f64]| -> String {
        names
            .iter()
            .zip(units)
            .zip(values)
            .map(|((n, u), v)| format!("{} {}", named(n, u), e(*v)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    for (j, x) in r.reference.sections.iter().enumerate() {
        let _ = writeln!(
            s,
            "  x*_{j} = ({})",
            list(&r.coordinate_names, &r.coordinate_units, x)
        );
    }
    for (j, u) in r.reference.controls.iter().enumerate() {
        let _ = writeln!(
            s,
            "  u*_{j} = ({})",
            list(&r.control_names, &r.control_units, u)
        );
    }
    s + &numbers(&r.residual, &r.jacobian, &r.singular_values, &r.scaling)
}

/// The equations as written, lowered, with their targets and row scales (either kind of
/// problem).
fn equations(eqs: &[crate::commands::compile::EquationOut]) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "\nequations f(x_0, U) = f* ({}):", eqs.len());
    for (i, q) in eqs.iter().enumerate() {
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
    s
}

/// The residual and the scaled Jacobian at the reference, its singular values and the
/// scaling (either kind of problem).
fn numbers(
    residual: &[f64],
    jacobian: &[Vec<f64>],
    singular_values: &[f64],
    scaling: &crate::commands::compile::Scaling,
) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\nresidual S (f - f*) at the reference: {}",
        residual
            .iter()
            .map(|v| format!("{:.1e}", clean(*v, 1e-12)))
            .collect::<Vec<_>>()
            .join(" ")
    );
    let _ = writeln!(
        s,
        "\nJacobian S df/dU at the reference (rows equations, columns unknowns):"
    );
    for row in jacobian {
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
        singular_values
            .iter()
            .map(|v| format!("{v:.4e}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    let _ = writeln!(
        s,
        "\nscaling: unknowns: {}; rows: {}",
        scaling.unknowns, scaling.rows
    );
    s
}
