//! The gains `dU/dx0` a command adds to its document when asked (`check` at the reference,
//! `solve` at the solution; Python's `gains=True`): the JSON value beside the report, and the
//! CSV file of `--gains-csv`.
//!
//! Owns the place of the gains in a document (`gains`, or `null` with `gains_error` beside it)
//! and the failure of a CSV asked for gains that do not exist (code `gains`, exit 1). The
//! matrix itself is `deadbeat::gains`'s.

use std::path::Path;

use serde_json::Value;

use super::files::{FileOut, cannot_write};
use crate::deadbeat::gains::{Gains, GainsError};
use crate::report::Failure;

/// What a command is asked about the gains.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GainsWanted<'a> {
    /// Add them to the document (and the CLI's text).
    pub gains: bool,
    /// Also write them to this CSV file (SI units, angles in radians).
    pub csv: Option<&'a Path>,
}

impl GainsWanted<'_> {
    /// Whether the gains are computed at all.
    pub fn any(&self) -> bool {
        self.gains || self.csv.is_some()
    }
}

/// A gain matrix a command can write as CSV: the built-in SLIP's or a declared model's.
pub trait GainTable: serde::Serialize {
    fn csv_bytes(&self) -> Result<Vec<u8>, csv::Error>;
    fn row_count(&self) -> usize;
}

impl GainTable for Gains {
    fn csv_bytes(&self) -> Result<Vec<u8>, csv::Error> {
        Gains::csv_bytes(self)
    }
    fn row_count(&self) -> usize {
        self.rows.len()
    }
}

impl GainTable for crate::deadbeat::declared::DeclaredGains {
    fn csv_bytes(&self) -> Result<Vec<u8>, csv::Error> {
        crate::deadbeat::declared::DeclaredGains::csv_bytes(self)
    }
    fn row_count(&self) -> usize {
        self.rows.len()
    }
}

/// Put the gains (or `null` and why there are none) into a report's JSON document.
pub fn insert<G: GainTable>(doc: &mut Value, g: &Result<G, GainsError>) {
    let Some(obj) = doc.as_object_mut() else {
        return;
    };
    match g {
        Ok(g) => {
            obj.insert(
                "gains".into(),
                serde_json::to_value(g).unwrap_or(Value::Null),
            );
        }
        Err(e) => {
            obj.insert("gains".into(), Value::Null);
            if let Ok(v) = serde_json::to_value(failure(e).object()) {
                obj.insert("gains_error".into(), v);
            }
        }
    }
}

/// Why there are no gains, as the error object of every command.
pub fn failure(e: &GainsError) -> Failure {
    Failure::coded("gains", e.to_string(), 1).with_detail(serde_json::to_value(e).ok())
}

/// The CSV file of `path`; gains that do not exist fail the command (exit 1).
pub fn csv<G: GainTable>(path: &Path, g: &Result<G, GainsError>) -> Result<FileOut, Failure> {
    let g = g.as_ref().map_err(|e| {
        Failure::coded("gains", format!("--gains-csv {}: {e}", path.display()), 1)
            .with_detail(serde_json::to_value(e).ok())
    })?;
    let bytes = g.csv_bytes().map_err(|e| cannot_write(path, &e))?;
    Ok(FileOut::new(
        "--gains-csv",
        path,
        bytes,
        format!("{} rows", g.row_count()),
    ))
}
