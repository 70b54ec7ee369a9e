//! One-step reachable sets of a declared model (docs/models.md): the sections one step can
//! reach from a given section, sampled over every control of the model's step, and how near
//! they come to a target section. Appendix A's question for any template model: which
//! sections are within one step, so that a correction needs one step or more.
//!
//! Owns the default control ranges of a declared model (stated per control, overridable by
//! name), the sampling (seeded, in sample order whatever the thread count, as
//! [`super::reach`]) and the distances in the model's own section coordinates. It must not
//! solve anything: every sample is one step of the model ([`crate::hybrid::Model::step`]).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Uniform};
use rayon::prelude::*;
use serde::Serialize;

use super::{MAX_SAMPLES, ReachConfig, ReachError};
use crate::lower::declared::DeclaredMap;

/// How far a dimensionless control (an angle) is drawn from its reference value by default
/// (rad): 60°, as the built-in SLIP's leg elevation.
pub const ANGLE_SPAN: f64 = std::f64::consts::FRAC_PI_3;

/// How many times its reference value a dimensional control is drawn within by default
/// (log-uniform from a quarter to four times, as the built-in SLIP's stiffnesses).
pub const FACTOR: f64 = 4.0;

/// The largest magnitude a given control bound may have (SI): beyond it no step is finite.
pub const MAX_CONTROL: f64 = 1e12;

/// The range one control of a declared model is drawn from (SI, the control's unit).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeclaredRange {
    pub name: String,
    /// As declared (blank where dimensionless: radians for an angle).
    pub unit: String,
    pub from: f64,
    pub to: f64,
    /// Drawn uniformly in the logarithm of its magnitude, else uniformly.
    pub logarithmic: bool,
    /// Given by the request (`--control-range`), not the default rule.
    pub given: bool,
}

/// One reached section and the controls that reach it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeclaredReached {
    /// In the model's control order (SI).
    pub controls: Vec<f64>,
    /// The section reached, in the model's coordinate order (SI).
    pub section: Vec<f64>,
    /// Euclidean distance from the target over the section coordinates (SI units mixed, as
    /// the built-in's apex distance).
    pub distance: f64,
}

/// The sampled one-step reachable set of a section of a declared model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeclaredReachReport {
    pub problem: String,
    pub model: String,
    /// The section coordinates' names and units, in order.
    pub coordinates: Vec<String>,
    pub units: Vec<String>,
    pub start: Vec<f64>,
    pub target: Vec<f64>,
    /// Distance from the start to the target, as [`DeclaredReached::distance`].
    pub target_distance: f64,
    pub ranges: Vec<DeclaredRange>,
    pub samples: usize,
    pub seed: u64,
    /// The height of the ground the step is taken on (m; a model that reads `ground`).
    pub ground: f64,
    /// Samples whose step stayed in the model's domain (every margin positive, the section
    /// reached).
    pub in_domain: usize,
    /// The reached section nearest the target.
    pub nearest: Option<DeclaredReached>,
    /// Per section coordinate, the least and greatest value reached (`None` with no sample
    /// in the domain).
    pub spans: Option<Vec<[f64; 2]>>,
    /// Every reached section, in sample order (for figures and CSV; not in the document).
    #[serde(skip)]
    pub reached: Vec<DeclaredReached>,
}

/// Why a control's range cannot be drawn.
fn range_error(message: String) -> ReachError {
    ReachError::Range(message)
}

/// The ranges of the model's controls: each given one (name, from, to in SI) as given,
/// every other by the default rule — a dimensionless control (an angle) within
/// [`ANGLE_SPAN`] of its reference value, a dimensional one from `1/FACTOR` to `FACTOR`
/// times its reference value (log-uniform in magnitude). A dimensional control whose
/// reference value is zero has no default: its range must be given.
pub fn ranges(
    map: &DeclaredMap,
    given: &[(String, f64, f64)],
) -> Result<Vec<DeclaredRange>, ReachError> {
    let m = map.model();
    let names = m.control_names();
    let units = m.control_units();
    for (name, from, to) in given {
        if !names.iter().any(|n| n == name) {
            return Err(range_error(format!(
                "`{name}` is not a control of model `{}` ({})",
                m.name,
                names.join(", ")
            )));
        }
        if given.iter().filter(|g| &g.0 == name).count() > 1 {
            return Err(range_error(format!(
                "`{name}` is given twice: give each control's range once"
            )));
        }
        if !(from.is_finite()
            && to.is_finite()
            && from < to
            && from.abs().max(to.abs()) <= MAX_CONTROL)
        {
            return Err(range_error(format!(
                "the range of `{name}` must run from a lower to a higher value, each within ±{MAX_CONTROL:e} (SI), found {from} to {to}"
            )));
        }
    }
    names
        .iter()
        .zip(&units)
        .zip(&m.controls)
        .map(|((&name, unit), &reference)| {
            if let Some((_, from, to)) = given.iter().find(|g| g.0 == name) {
                return Ok(DeclaredRange {
                    name: name.to_string(),
                    unit: unit.clone(),
                    from: *from,
                    to: *to,
                    logarithmic: false,
                    given: true,
                });
            }
            let angle = matches!(unit.as_str(), "" | "1" | "rad");
            let (from, to, logarithmic) = if angle {
                (reference - ANGLE_SPAN, reference + ANGLE_SPAN, false)
            } else if reference > 0.0 {
                (reference / FACTOR, reference * FACTOR, true)
            } else if reference < 0.0 {
                (reference * FACTOR, reference / FACTOR, true)
            } else {
                return Err(range_error(format!(
                    "control `{name}` has the reference value 0 {unit}, so no default range: give one, e.g. `--control-range {name}=-1{unit}:1{unit}`"
                )));
            };
            Ok(DeclaredRange {
                name: name.to_string(),
                unit: unit.clone(),
                from,
                to,
                logarithmic,
                given: false,
            })
        })
        .collect()
}

/// The Euclidean distance of two sections (SI units mixed).
fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// Sample the one-step reachable set of the section `start` of `map`'s model over `ranges`
/// and measure it against `target`.
pub fn reach(
    map: &DeclaredMap,
    start: &[f64],
    target: &[f64],
    ranges: Vec<DeclaredRange>,
    config: &ReachConfig,
) -> Result<DeclaredReachReport, ReachError> {
    if !(1..=MAX_SAMPLES).contains(&config.samples) {
        return Err(ReachError::Samples(config.samples));
    }
    let m = map.model();
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    // [0, 1): the bounds are constants, so this cannot fail.
    let unit = Uniform::new(0.0f64, 1.0).map_err(|_| ReachError::Samples(config.samples))?;
    let draws: Vec<Vec<f64>> = (0..config.samples)
        .map(|_| {
            ranges
                .iter()
                .map(|r| {
                    let u = unit.sample(&mut rng);
                    if r.logarithmic {
                        // Both bounds have one sign (the default rule's).
                        let (a, b) = (r.from.abs().ln(), r.to.abs().ln());
                        r.from.signum() * (a + u * (b - a)).exp()
                    } else {
                        r.from + u * (r.to - r.from)
                    }
                })
                .collect()
        })
        .collect();
    // In sample order whatever the thread count: collect keeps the order of the draws.
    let reached: Vec<DeclaredReached> = draws
        .into_par_iter()
        .filter_map(|c| {
            let section = m.step_on(start, &c, config.ground, &map.accuracy).ok()?;
            section
                .iter()
                .all(|v| v.is_finite())
                .then(|| DeclaredReached {
                    distance: distance(&section, target),
                    controls: c,
                    section,
                })
        })
        .collect();
    let nearest = reached
        .iter()
        .min_by(|a, b| a.distance.total_cmp(&b.distance))
        .cloned();
    let spans = (!reached.is_empty()).then(|| {
        (0..m.dim())
            .map(|i| {
                reached
                    .iter()
                    .fold([f64::INFINITY, f64::NEG_INFINITY], |s, r| {
                        [s[0].min(r.section[i]), s[1].max(r.section[i])]
                    })
            })
            .collect()
    });
    Ok(DeclaredReachReport {
        problem: map.problem.name.clone(),
        model: m.name.clone(),
        coordinates: m.coord_names().iter().map(|s| s.to_string()).collect(),
        units: m.coords.iter().map(|&i| m.vars[i].unit.clone()).collect(),
        start: start.to_vec(),
        target: target.to_vec(),
        target_distance: distance(start, target),
        ranges,
        samples: config.samples,
        seed: config.seed,
        ground: config.ground,
        in_domain: reached.len(),
        nearest,
        spans,
        reached,
    })
}

impl DeclaredReached {
    /// The one row layout of a reached section (the CSV's and Python's array): the step's
    /// controls, the section's coordinates, the distance.
    pub fn row(&self) -> Vec<f64> {
        let mut row = self.controls.clone();
        row.extend(&self.section);
        row.push(self.distance);
        row
    }
}

impl DeclaredReachReport {
    /// The column names of [`DeclaredReached::row`], with units (SI; blank: dimensionless).
    pub fn columns(&self) -> Vec<String> {
        let with = |name: &str, unit: &str| {
            if unit.is_empty() {
                name.to_string()
            } else {
                format!("{name} [{unit}]")
            }
        };
        self.ranges
            .iter()
            .map(|r| with(&r.name, &r.unit))
            .chain(
                self.coordinates
                    .iter()
                    .zip(&self.units)
                    .map(|(n, u)| with(n, u)),
            )
            .chain(std::iter::once("distance".to_string()))
            .collect()
    }

    /// The reached sections as CSV (SI, radians): controls, section, distance.
    pub fn csv_bytes(&self) -> Result<Vec<u8>, csv::Error> {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(self.columns())?;
        for r in &self.reached {
            w.write_record(r.row().iter().map(|v| format!("{v:e}")))?;
        }
        w.into_inner().map_err(|e| csv::Error::from(e.into_error()))
    }

    /// Numbers per row of [`DeclaredReached::row`].
    pub fn row_width(&self) -> usize {
        self.ranges.len() + self.coordinates.len() + 1
    }
}
