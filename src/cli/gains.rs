//! `--gains` and `--gains-csv` of `check` (at the reference) and `solve` (at the solution):
//! the arguments, the text table (angles in degrees) and the CSV file (SI, radians).
//!
//! Owns only the flags and the text; the matrix is `deadbeat::gains`, its place in the
//! document and its CSV file `commands::gains`.

use std::path::PathBuf;

use clap::Args;

use crate::commands::gains::GainsWanted;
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
    /// What the command is asked about the gains.
    pub fn wanted(&self) -> GainsWanted<'_> {
        GainsWanted {
            gains: self.gains,
            csv: self.gains_csv.as_deref(),
        }
    }

    /// The output file, for the command's clash check.
    pub fn outputs(&self) -> Vec<(&'static str, &std::path::Path)> {
        self.gains_csv
            .iter()
            .map(|p| ("--gains-csv", p.as_path()))
            .collect()
    }
}

/// The text table of a declared problem's gains: one row per unknown, a column per section
/// coordinate, SI as the model declares its units.
pub fn render_declared(g: &Result<crate::deadbeat::declared::DeclaredGains, GainsError>) -> String {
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
        "\ngains dU/dx0 of the linearised law at the {} (how each unknown moves per unit of the initial section, SI):",
        match g.at {
            GainsAt::Reference => "reference point",
            GainsAt::Solution => "solution",
        }
    );
    let _ = write!(s, "{:<16}", "unknown [unit]");
    for (n, u) in g.coordinate_names.iter().zip(&g.coordinate_units) {
        let head = if u.is_empty() {
            format!("per {n}")
        } else {
            format!("per {n} [{u}]")
        };
        let _ = write!(s, " {head:>16}");
    }
    s.push('\n');
    for r in &g.rows {
        let head = if r.unit.is_empty() {
            r.unknown.clone()
        } else {
            format!("{} [{}]", r.unknown, r.unit)
        };
        let _ = write!(s, "{head:<16}");
        let largest = r.gains.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for &v in &r.gains {
            let _ = write!(s, " {:>16}", entry(v, largest));
        }
        s.push('\n');
    }
    let _ = writeln!(
        s,
        "  smallest/largest singular value of the scaled df/dU {:.3e}",
        g.conditioning
    );
    s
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
    let _ = write!(
        s,
        "{:<16} {:>14} {:>14} {:>14} {:>14} {:>14}",
        "unknown [unit]", "per x [m]", "per xd [m/s]", "per y [m]", "per yd [m/s]", "per z [m]"
    );
    for name in &g.ground_components {
        let _ = write!(s, " {:>18}", format!("per {name} [m]"));
    }
    s.push('\n');
    for r in &g.rows {
        let (unit, scale) = if r.unit == "rad" {
            ("deg", 180.0 / std::f64::consts::PI)
        } else {
            (r.unit, 1.0)
        };
        let _ = write!(s, "{:<16}", format!("{} [{unit}]", r.unknown));
        // Apex and ground columns share a unit per m (or m/s): one scale for the zeros.
        let largest = r
            .gains
            .iter()
            .chain(&r.ground)
            .fold(0.0f64, |m, v| m.max(v.abs()));
        for v in r.gains {
            let _ = write!(s, " {:>14}", entry(v * scale, largest * scale));
        }
        for v in &r.ground {
            let _ = write!(s, " {:>18}", entry(v * scale, largest * scale));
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
