//! `--gains` and `--gains-csv` of `check` (at the reference) and `solve` (at the solution):
//! the arguments, the text table (angles in degrees) and the CSV file (SI, radians).
//!
//! Owns only the presentation; the matrix is `deadbeat::gains`.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use serde_json::Value;

use super::output::Failure;
use crate::deadbeat::gains::{Gains, GainsAt, GainsError};

#[derive(Debug, Args)]
pub struct GainsArgs {
    /// Also print the gain matrix dU/dx0 of the linearised law (text table; `gains` in the
    /// JSON document).
    #[arg(long)]
    pub gains: bool,
    /// Also write the gain matrix to this CSV file (SI units, angles in radians).
    #[arg(long, value_name = "FILE")]
    pub gains_csv: Option<PathBuf>,
}

impl GainsArgs {
    pub fn wanted(&self) -> bool {
        self.gains || self.gains_csv.is_some()
    }

    /// The output file, for the command's clash check.
    pub fn outputs(&self) -> Vec<(&'static str, &std::path::Path)> {
        self.gains_csv
            .iter()
            .map(|p| ("--gains-csv", p.as_path()))
            .collect()
    }
}

/// Write the CSV file if asked; the gains themselves or why there are none.
pub fn write(
    a: &GainsArgs,
    g: &Result<Gains, GainsError>,
    json: bool,
    err: &mut dyn Write,
) -> Result<(), Failure> {
    let Some(path) = &a.gains_csv else {
        return Ok(());
    };
    let g = g.as_ref().map_err(|e| {
        Failure::coded("gains", format!("--gains-csv {}: {e}", path.display()), 1)
            .with_detail(serde_json::to_value(e).ok())
    })?;
    let io = |e: &dyn std::fmt::Display| {
        Failure::coded("io", format!("cannot write {}: {e}", path.display()), 1)
    };
    let bytes = g.csv_bytes().map_err(|e| io(&e))?;
    crate::plot::write_atomically(path, &bytes).map_err(|e| io(&e))?;
    if !json {
        let _ = writeln!(err, "wrote {} ({} rows)", path.display(), g.rows.len());
    }
    Ok(())
}

/// The JSON value of `gains` (null with `gains_error` beside it when there are none).
pub fn to_json(g: &Result<Gains, GainsError>) -> (Value, Option<Value>) {
    match g {
        Ok(g) => (serde_json::to_value(g).unwrap_or(Value::Null), None),
        Err(e) => (
            Value::Null,
            serde_json::to_value(
                Failure::coded("gains", e.to_string(), 1)
                    .with_detail(serde_json::to_value(e).ok())
                    .object(),
            )
            .ok(),
        ),
    }
}

/// The text table: one row per unknown, angles in degrees.
pub fn render(g: &Result<Gains, GainsError>) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let g = match g {
        Ok(g) => g,
        Err(e) => {
            let _ = writeln!(s, "\ngains dU/dx0: not defined: {e}");
            return s;
        }
    };
    let _ = writeln!(
        s,
        "\ngains dU/dx0 of the linearised law at the {} (how each unknown moves per unit of the initial apex):",
        match g.at {
            GainsAt::Reference => "reference point",
            GainsAt::Solution => "solution",
        }
    );
    let _ = writeln!(
        s,
        "{:<16} {:>14} {:>14} {:>14} {:>14} {:>14}",
        "unknown [unit]", "per x [m]", "per xd [m/s]", "per y [m]", "per yd [m/s]", "per z [m]"
    );
    for r in &g.rows {
        let (unit, scale) = if r.unit == "rad" {
            ("deg", 180.0 / std::f64::consts::PI)
        } else {
            (r.unit, 1.0)
        };
        let _ = write!(s, "{:<16}", format!("{} [{unit}]", r.unknown));
        let largest = r.gains.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for v in r.gains {
            let _ = write!(s, " {:>14}", entry(v * scale, largest * scale));
        }
        s.push('\n');
    }
    let _ = writeln!(
        s,
        "  text in degrees; JSON and CSV in SI (rad); smallest/largest singular value of the scaled df/dU {:.3e}",
        g.conditioning
    );
    s
}

/// A gain for the table: entries below 1e-9 of their row's largest are the rounding of
/// exact zeros (e.g. a stiffness's dependence on x, zero by translation invariance).
fn entry(v: f64, largest: f64) -> String {
    if v.abs() <= 1e-9 * largest || v == 0.0 {
        "0".into()
    } else if (1e-3..1e5).contains(&v.abs()) {
        format!("{v:.6}")
    } else {
        format!("{v:.5e}")
    }
}
