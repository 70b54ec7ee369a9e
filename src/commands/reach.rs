//! `slipc reach` (and Python's `Problem.reach`): the apexes one step can reach from the
//! reference apex plus a perturbation, sampled over every control of the problem's first
//! step (Appendix A), measured against the reference's next apex; with its figure and CSV.
//!
//! On a declared model ([`run_declared`]) the sections one step reaches from the reference
//! section plus a perturbation, measured against the reference's next section.
//!
//! Owns the request (samples within `reach::MAX_SAMPLES`, a seed, a declared model's control
//! ranges and figure axes) and its files; the sampling is `reach::reach`'s and
//! `reach::declared::reach`'s. It must not render text.

use std::path::Path;

use serde_json::Value;

use super::files::{FileOut, cannot_write};
use super::spec::Loaded;
use crate::commands::files::Figures;
use crate::deadbeat::law::Perturbation;
use crate::lower::TargetMap;
use crate::lower::declared::DeclaredMap;
use crate::reach::declared::{self, DeclaredReachReport};
use crate::reach::{ReachConfig, ReachReport, figure, reach};
use crate::report::Failure;

/// What `reach` is asked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachRequest {
    pub perturbation: Perturbation,
    pub samples: usize,
    pub seed: u64,
    /// The height of the ground the step is taken on (m; `ground[0]` of `--perturb`).
    pub ground: f64,
}

/// The one step's ground height from a perturbation's heights (`ground[0]`): a usage
/// failure where they name a later step, which one step never meets.
pub fn step_ground(flag: &str, ground: &[f64]) -> Result<f64, Failure> {
    if ground.len() > 1 {
        return Err(Failure::argument(format!(
            "{flag}: ground[{}]: `reach` takes one step, on ground[0]",
            ground.len() - 1
        )));
    }
    Ok(ground.first().copied().unwrap_or(0.0))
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
        ground: request.ground,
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

/// What `reach` is asked on a declared model.
#[derive(Debug, Clone, PartialEq)]
pub struct DeclaredReachRequest {
    /// Deltas of the section coordinates from the reference section (SI).
    pub perturbation: Vec<f64>,
    /// Control ranges given by name (SI); the others follow the default rule.
    pub ranges: Vec<(String, f64, f64)>,
    pub samples: usize,
    pub seed: u64,
    /// The figure's two section coordinates (default: the first two).
    pub axes: Option<[String; 2]>,
    /// The height of the ground the step is taken on (m), for a model that reads `ground`.
    pub ground: f64,
}

/// The reached set of a declared model with its document and files.
pub struct DeclaredReached {
    pub report: DeclaredReachReport,
    pub document: Value,
    pub files: Vec<FileOut>,
}

/// The figure's axes: the named section coordinates, or the first two (a model with one
/// coordinate draws it against itself).
pub fn figure_axes(map: &DeclaredMap, axes: Option<&[String; 2]>) -> Result<[usize; 2], Failure> {
    let names = map.coordinate_names();
    match axes {
        None => Ok([0, 1.min(names.len().saturating_sub(1))]),
        Some([a, b]) => {
            let index = |n: &str| {
                names.iter().position(|c| *c == n).ok_or_else(|| {
                    Failure::argument(format!(
                        "--axes: `{n}` is not a section coordinate of model `{}` ({})",
                        map.model().name,
                        names.join(", ")
                    ))
                })
            };
            let ab = [index(a)?, index(b)?];
            if ab[0] == ab[1] {
                return Err(Failure::argument(format!(
                    "--axes: `{a}` is given twice: give two different section coordinates"
                )));
            }
            Ok(ab)
        }
    }
}

/// Sample the controls of one step of `map`'s model (a problem of `l`) from the perturbed
/// reference section.
pub fn run_declared(
    l: &Loaded,
    map: &DeclaredMap,
    request: &DeclaredReachRequest,
    figures: &Figures<'_>,
    csv: Option<&Path>,
) -> Result<DeclaredReached, Failure> {
    let axes = figure_axes(map, request.axes.as_ref())?;
    let start: Vec<f64> = map.reference_sections[0]
        .iter()
        .zip(&request.perturbation)
        .map(|(x, d)| x + d)
        .collect();
    if request.ground != 0.0 && !map.model().reads_ground {
        return Err(Failure::argument(format!(
            "--perturb: {}",
            crate::lower::LowerError::GroundNotRead(map.model().name.clone())
        )));
    }
    let config = ReachConfig {
        samples: request.samples,
        seed: request.seed,
        ground: request.ground,
    };
    let err = |e: crate::reach::ReachError| Failure::argument(e.to_string());
    let ranges = declared::ranges(map, &request.ranges).map_err(err)?;
    let report =
        declared::reach(map, &start, &map.reference_sections[1], ranges, &config).map_err(err)?;
    let mut files = figures.render(&figure::DeclaredFigure {
        report: &report,
        axes,
    })?;
    if let Some(path) = csv {
        let bytes = report.csv_bytes().map_err(|e| cannot_write(path, &e))?;
        let what = format!("{} rows", report.reached.len());
        files.push(FileOut::new("--csv", path, bytes, what));
    }
    let document = l.document(&report);
    Ok(DeclaredReached {
        report,
        document,
        files,
    })
}
