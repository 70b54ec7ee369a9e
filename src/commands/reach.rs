//! `slipc reach` (and Python's `Problem.reach`): the apexes one step can reach from the
//! reference apex plus a perturbation, sampled over every control of the problem's first
//! step (Appendix A), measured against the reference's next apex; with its figure and CSV.
//!
//! Owns the request (samples within `reach::MAX_SAMPLES`, a seed) and its files; the sampling
//! is `reach::reach`'s. It must not render text.

use std::path::Path;

use serde_json::Value;

use super::files::{FileOut, cannot_write};
use super::spec::Loaded;
use crate::commands::files::Figures;
use crate::deadbeat::law::Perturbation;
use crate::lower::TargetMap;
use crate::reach::{ReachConfig, ReachReport, figure, reach};
use crate::report::Failure;

/// What `reach` is asked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachRequest {
    pub perturbation: Perturbation,
    pub samples: usize,
    pub seed: u64,
}

/// The reached set with its document and files.
pub struct Reached {
    pub report: ReachReport,
    pub document: Value,
    pub files: Vec<FileOut>,
}

/// Sample the first step's controls of `map` (a problem of `l`) from the perturbed apex.
pub fn run(
    l: &Loaded,
    map: &TargetMap,
    request: &ReachRequest,
    figures: &Figures<'_>,
    csv: Option<&Path>,
) -> Result<Reached, Failure> {
    let start = request.perturbation.apply(&map.reference_apexes[0]);
    let config = ReachConfig {
        samples: request.samples,
        seed: request.seed,
    };
    let report = reach(map, &start, &map.reference_apexes[1], &config)
        .map_err(|e| Failure::argument(e.to_string()))?;
    let mut files = figures.render(&figure::Figure(&report))?;
    if let Some(path) = csv {
        let bytes = report.csv_bytes().map_err(|e| cannot_write(path, &e))?;
        let what = format!("{} rows", report.reached.len());
        files.push(FileOut::new("--csv", path, bytes, what));
    }
    let document = l.document(&report);
    Ok(Reached {
        report,
        document,
        files,
    })
}
