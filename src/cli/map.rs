//! `slipc map`: one evaluation of `r_N` at a given apex and controls, with its Jacobian and
//! the events of every step (docs/cli.md).

use std::io::Write;

use clap::Args;
use serde::Serialize;

use super::output::{Failure, document, num, pretty};
use crate::check::spec::Spring;
use crate::check::units::{Dim, si_value};
use crate::deadbeat::law::APEX_DIMS;

/// The dimensions of a step's controls `theta, phi, kc, kd`: angles, then stiffnesses.
const CONTROL_DIMS: [Dim; 4] = [Dim::NONE, Dim::NONE, Dim::STIFFNESS, Dim::STIFFNESS];
use crate::model::{Accuracy, Apex, Controls, Params, Slip};

#[derive(Debug, Args)]
pub struct MapArgs {
    /// A spec whose model (mass, leg, gravity, spring law) to use instead of the flags.
    pub spec: Option<std::path::PathBuf>,
    #[command(flatten)]
    pub set: super::args::SetArg,
    /// The model of the spec to use (default: its first).
    #[arg(long)]
    pub model: Option<String>,
    /// Initial apex `x,xd,y,yd,z` (m, m/s).
    #[arg(long, allow_hyphen_values = true)]
    pub apex: String,
    /// Controls of one step `theta,phi,kc,kd` (rad, or with a `deg` suffix; N/m). Repeat once
    /// per step: the horizon is the number of `--controls`.
    #[arg(long, required = true, allow_hyphen_values = true)]
    pub controls: Vec<String>,
    /// Body mass (kg, or with a unit), without a spec (default 72.7 kg, the sprinter).
    #[arg(long, allow_hyphen_values = true)]
    pub mass: Option<String>,
    /// Leg rest length (m, or with a unit), without a spec (default 0.97 m).
    #[arg(long, allow_hyphen_values = true)]
    pub leg: Option<String>,
    /// Gravity (m/s², or with a unit), without a spec (default 9.81 m/s^2).
    #[arg(long, allow_hyphen_values = true)]
    pub gravity: Option<String>,
    /// Bound on each step's apex position error (m), from 1e-13 to 1e-3.
    #[arg(long, default_value_t = Accuracy::default().tolerance)]
    pub tolerance: f64,
    #[command(flatten)]
    pub json: super::args::JsonArg,
}

/// Comma-separated quantities with the dimensions `dims` (bare numbers SI, radians for
/// angles; units as in a spec: `27deg`, `18.773kN/m`, `5cm`).
fn numbers(
    what: &str,
    text: &str,
    names: &[&str],
    dims: &[crate::check::units::Dim],
) -> Result<Vec<f64>, Failure> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != names.len() {
        return Err(Failure::argument(format!(
            "--{what} expects {} comma-separated numbers ({}), got {} in `{text}`",
            names.len(),
            names.join(","),
            parts.len()
        )));
    }
    parts
        .iter()
        .zip(names.iter().zip(dims))
        .map(|(p, (name, dim))| {
            crate::check::units::si_value(p, *dim)
                .map_err(|e| Failure::argument(format!("--{what}: component {name}: {e}")))
        })
        .collect()
}

#[derive(Serialize)]
struct StepEvents {
    touchdown: f64,
    bottom: f64,
    liftoff: f64,
    apex: f64,
    foot: [f64; 2],
}

#[derive(Serialize)]
struct Jacobian {
    apex: Vec<Vec<f64>>,
    controls: Vec<Vec<f64>>,
}

#[derive(Serialize)]
struct MapReport {
    model: Params,
    spring: String,
    accuracy: Accuracy,
    controls: Vec<Controls<f64>>,
    apexes: Vec<Apex<f64>>,
    jacobian: Jacobian,
    steps: Vec<StepEvents>,
}

fn rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|r| m.row(r).iter().copied().collect())
        .collect()
}

pub fn run(a: &MapArgs, out: &mut dyn Write) -> Result<(), Failure> {
    let given = [
        ("--mass", &a.mass),
        ("--leg", &a.leg),
        ("--gravity", &a.gravity),
    ];
    if a.spec.is_none() && !a.set.set.is_empty() {
        return Err(Failure::argument(
            "--set overrides a field of a spec: give the spec, or use --mass, --leg, --gravity",
        ));
    }
    let mut loaded = None;
    let (params, law) = match &a.spec {
        Some(path) => {
            if let Some((flag, _)) = given.iter().find(|(_, v)| v.is_some()) {
                return Err(Failure::argument(format!(
                    "{flag} describes the model without a spec, but {} gives its own model: drop {flag}, or the spec",
                    path.display()
                )));
            }
            let l = crate::commands::spec::load(
                path,
                &a.set.set,
                crate::diag::use_color() && !a.json.json,
            )?;
            let m = crate::commands::spec::model(&l, a.model.as_deref())?;
            let model = (m.params, m.spring.clone());
            loaded = Some(l);
            model
        }
        None => {
            let value = |flag: &str, v: &Option<String>, default: f64, dim: Dim| match v {
                Some(t) => si_value(t, dim).map_err(|e| Failure::argument(format!("{flag}: {e}"))),
                None => Ok(default),
            };
            let sprinter = Params::SPRINTER;
            let mass = value("--mass", &a.mass, sprinter.mass(), Dim::MASS)?;
            let leg = value("--leg", &a.leg, sprinter.leg(), Dim::LENGTH)?;
            let gravity = value(
                "--gravity",
                &a.gravity,
                sprinter.gravity(),
                Dim::ACCELERATION,
            )?;
            (
                Params::new(mass, leg, gravity).map_err(|e| Failure::argument(e.to_string()))?,
                Spring::Linear,
            )
        }
    };
    let x = numbers("apex", &a.apex, &Apex::<f64>::NAMES, &APEX_DIMS)?;
    let x0 = Apex::from_array([x[0], x[1], x[2], x[3], x[4]]);
    let us = a
        .controls
        .iter()
        .map(|c| {
            numbers("controls", c, &Controls::<f64>::NAMES, &CONTROL_DIMS)
                .map(|u| Controls::from_array([u[0], u[1], u[2], u[3]]))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let accuracy = Accuracy::new(a.tolerance).map_err(|e| Failure::argument(e.to_string()))?;
    let slip = Slip::new(params, law).with_accuracy(accuracy);
    let jac = slip
        .rn_jacobian(&x0, &us)
        .map_err(|e| Failure::domain(&e))?;
    let records = slip.records(&x0, &us).map_err(|e| Failure::domain(&e))?;
    let report = MapReport {
        model: params,
        spring: crate::model::SpringLaw::describe(&slip.law),
        accuracy: slip.accuracy,
        controls: us.clone(),
        apexes: jac.apexes.clone(),
        jacobian: Jacobian {
            apex: rows(&nalgebra::DMatrix::from_iterator(
                5,
                5,
                jac.d_apex.iter().copied(),
            )),
            controls: rows(&jac.d_controls),
        },
        steps: records
            .iter()
            .map(|r| StepEvents {
                touchdown: r.touchdown.t,
                bottom: r.bottom.t,
                liftoff: r.liftoff.t,
                apex: r.apex_time,
                foot: r.foot,
            })
            .collect(),
    };
    let text = if a.json.json {
        match &loaded {
            Some(l) => pretty(&l.document(&report)) + "\n",
            None => pretty(&document(&report)) + "\n",
        }
    } else {
        loaded.as_ref().map(|l| l.echo()).unwrap_or_default() + &render(&report)
    };
    // A closed pipe is not an error of the computation.
    let _ = out.write_all(text.as_bytes());
    Ok(())
}

fn render(r: &MapReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let n = r.controls.len();
    let _ = writeln!(
        s,
        "r_{n}: m = {} kg, l = {} m, g = {} m/s², spring {}, integrator tolerance {:e} m per step\n",
        r.model.mass(),
        r.model.leg(),
        r.model.gravity(),
        r.spring,
        r.accuracy.tolerance
    );
    let _ = writeln!(
        s,
        "{:>5} {:>18} {:>18} {:>18} {:>18} {:>18}",
        "apex", "x", "xd", "y", "yd", "z"
    );
    for (j, a) in r.apexes.iter().enumerate() {
        let _ = writeln!(
            s,
            "{j:>5} {:>18} {:>18} {:>18} {:>18} {:>18}",
            num(a.x),
            num(a.xd),
            num(a.y),
            num(a.yd),
            num(a.z)
        );
    }
    let _ = writeln!(
        s,
        "\n{:>5} {:>14} {:>14} {:>14} {:>14} {:>14} {:>14}   (times since the step's first apex, s; foot in m)",
        "step", "touchdown", "bottom", "liftoff", "apex", "foot x", "foot y"
    );
    for (j, e) in r.steps.iter().enumerate() {
        let _ = writeln!(
            s,
            "{j:>5} {:>14.9} {:>14.9} {:>14.9} {:>14.9} {:>14.9} {:>14.9}",
            e.touchdown, e.bottom, e.liftoff, e.apex, e.foot[0], e.foot[1]
        );
    }
    let _ = writeln!(s, "\nd x_{n} / d x_0:");
    let _ = writeln!(
        s,
        "{:>5} {}",
        "",
        ["x", "xd", "y", "yd", "z"]
            .map(|c| format!("{c:>16}"))
            .join("")
    );
    for (i, row) in r.jacobian.apex.iter().enumerate() {
        let _ = writeln!(s, "{:>5} {}", Apex::<f64>::NAMES[i], cells(row));
    }
    let _ = writeln!(s, "\nd x_{n} / d u (columns step by step):");
    let header: String = (0..n)
        .flat_map(|j| Controls::<f64>::NAMES.map(|c| format!("{:>16}", format!("{c}[{j}]"))))
        .collect();
    let _ = writeln!(s, "{:>5} {header}", "");
    for (i, row) in r.jacobian.controls.iter().enumerate() {
        let _ = writeln!(s, "{:>5} {}", Apex::<f64>::NAMES[i], cells(row));
    }
    s
}

/// One matrix row as right-aligned cells.
fn cells(row: &[f64]) -> String {
    row.iter()
        .map(|v| format!("{:>16}", format!("{v:.6e}")))
        .collect()
}
