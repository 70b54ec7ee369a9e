//! One-step reachable sets (paper Appendix A): the apexes one step can reach from a given
//! apex, sampled over every control of the step, and how near they come to a target.
//!
//! Appendix A's argument: the foot cannot move during stance and the leg only pushes, so a
//! body at rest at apex falls straight down, is pushed away from its foot throughout stance,
//! and leaves with horizontal speed unless the foot was straight below it. An apex at rest
//! one step later is therefore never beside the one it started from, whatever the spring
//! schedule or the leg's rest length do: a lane change from rest needs two steps. This module
//! measures that on samples; `slipc reach` prints it and draws it (`figure.rs`).
//!
//! Owns the sampling (seeded, in parallel, in sample order, so the thread count never changes
//! the report) and the distances. It must not solve anything: every sample is one evaluation
//! of the model through the problem's lowered map (its chart and actuation).

pub mod declared;
pub mod figure;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Uniform};
use rayon::prelude::*;
use serde::Serialize;
use thiserror::Error;

use crate::lower::TargetMap;
use crate::model::{Apex, Chart};

/// The most samples one call draws.
pub const MAX_SAMPLES: usize = 1_000_000;

/// What to sample.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReachConfig {
    pub samples: usize,
    pub seed: u64,
    /// The height of the ground the step is taken on (m, from the reference's flat ground at
    /// 0; docs/terrain.md).
    pub ground: f64,
}

impl Default for ReachConfig {
    fn default() -> Self {
        ReachConfig {
            samples: 2000,
            seed: 1,
            ground: 0.0,
        }
    }
}

/// Why no reachable set was sampled.
#[derive(Debug, Clone, PartialEq, Error, Serialize)]
pub enum ReachError {
    #[error("--samples must be from 1 to {MAX_SAMPLES}, found {0}")]
    Samples(usize),
    /// A control's range (declared models: `--control-range`).
    #[error("--control-range: {0}")]
    Range(String),
}

/// The range one control is drawn from, in the problem's chart (SI).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControlRange {
    pub name: &'static str,
    pub from: f64,
    pub to: f64,
    /// Drawn uniformly in the logarithm (stiffnesses), else uniformly.
    pub logarithmic: bool,
}

/// One reached apex and the controls that reach it (the problem's chart, then the
/// actuation's).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Reached {
    pub controls: Vec<f64>,
    pub apex: Apex<f64>,
    /// Horizontal displacement from the start apex (m).
    pub displacement: f64,
    /// Horizontal speed at the reached apex (m/s).
    pub speed: f64,
    /// Distance from the target in the five apex components (m and m/s mixed, as Fig. 7).
    pub distance: f64,
}

/// The sampled one-step reachable set of an apex.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReachReport {
    pub problem: String,
    pub start: Apex<f64>,
    pub target: Apex<f64>,
    /// Horizontal distance from the start to the target (m).
    pub target_offset: f64,
    pub ranges: Vec<ControlRange>,
    pub samples: usize,
    pub seed: u64,
    /// The height of the ground the step is taken on (m).
    pub ground: f64,
    /// Samples whose step stayed in the model's domain.
    pub in_domain: usize,
    /// The reached apex nearest the target.
    pub nearest: Option<Reached>,
    /// Among the samples displaced by at least half the target's offset, the least
    /// horizontal speed at apex (m/s): at rest there would be a one-step lane change.
    pub least_speed_when_displaced: Option<f64>,
    /// Every reached apex, in sample order (for figures and CSV; not in the JSON document).
    #[serde(skip)]
    pub reached: Vec<Reached>,
}

/// The ranges of every control of a step of `map`: the leg's direction within 60° of the
/// vertical (foot offsets within a quarter of the leg), stiffnesses from a quarter to four times the reference's, rest-length changes
/// up to a fifth of the leg.
pub fn ranges(map: &TargetMap) -> Vec<ControlRange> {
    let l = map.slip.params.leg();
    let k = map.reference_controls[0][2].max(map.reference_controls[0][3]);
    let names = map.control_names();
    let act = &map.slip.actuation;
    let mut out = Vec::with_capacity(names.len());
    for (i, name) in names.into_iter().enumerate() {
        let (from, to, logarithmic) = match (map.chart, i) {
            (Chart::Angles, 0) => (0.0, 60f64.to_radians(), false),
            (Chart::Angles, 1) => (-std::f64::consts::PI, std::f64::consts::PI, false),
            (Chart::Foot, 0 | 1) => (-0.25 * l, 0.25 * l, false),
            _ if i >= 4 && act.rest_length_index() == Some(i - 4) => (-0.2 * l, 0.2 * l, false),
            _ => (0.25 * k, 4.0 * k, true),
        };
        out.push(ControlRange {
            name,
            from,
            to,
            logarithmic,
        });
    }
    out
}

/// Sample the one-step reachable set of `start` under `map`'s first step on a ground at
/// height `config.ground` and measure it against `target`.
pub fn reach(
    map: &TargetMap,
    start: &Apex<f64>,
    target: &Apex<f64>,
    config: &ReachConfig,
) -> Result<ReachReport, ReachError> {
    if !(1..=MAX_SAMPLES).contains(&config.samples) {
        return Err(ReachError::Samples(config.samples));
    }
    let ranges = ranges(map);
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
                        (r.from.ln() + u * (r.to.ln() - r.from.ln())).exp()
                    } else {
                        r.from + u * (r.to - r.from)
                    }
                })
                .collect()
        })
        .collect();
    let horizontal = |a: &Apex<f64>, b: &Apex<f64>| (a.x - b.x).hypot(a.y - b.y);
    // In sample order whatever the thread count: collect keeps the order of the draws.
    let reached: Vec<Reached> = draws
        .into_par_iter()
        .filter_map(|c| {
            let apex = map
                .slip
                .rn_on(map.chart, start, std::slice::from_ref(&c), &[config.ground])
                .ok()?
                .get(1)
                .copied()?;
            let a = apex.to_array();
            a.iter().all(|v| v.is_finite()).then(|| Reached {
                displacement: horizontal(&apex, start),
                speed: apex.xd.hypot(apex.yd),
                distance: apex.distance(target),
                controls: c,
                apex,
            })
        })
        .collect();
    let target_offset = horizontal(target, start);
    let nearest = reached
        .iter()
        .min_by(|a, b| a.distance.total_cmp(&b.distance))
        .cloned();
    let least_speed_when_displaced = reached
        .iter()
        .filter(|r| r.displacement >= 0.5 * target_offset && target_offset > 0.0)
        .map(|r| r.speed)
        .min_by(f64::total_cmp);
    Ok(ReachReport {
        problem: map.problem.name.clone(),
        start: *start,
        target: *target,
        target_offset,
        ranges,
        samples: config.samples,
        seed: config.seed,
        ground: config.ground,
        in_domain: reached.len(),
        nearest,
        least_speed_when_displaced,
        reached,
    })
}

impl Reached {
    /// The one row layout of a reached apex (the CSV's and Python's array): the step's
    /// controls (the chart's, then the actuation's), `x, xd, y, yd, z`, displacement, speed,
    /// distance.
    pub fn row(&self) -> Vec<f64> {
        let mut row = self.controls.clone();
        row.extend(self.apex.to_array());
        row.extend([self.displacement, self.speed, self.distance]);
        row
    }
}

impl ReachReport {
    /// The reached apexes as CSV (SI, radians): controls, apex, displacement, speed,
    /// distance.
    pub fn csv_bytes(&self) -> Result<Vec<u8>, csv::Error> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut head: Vec<String> = self
            .ranges
            .iter()
            .map(|r| {
                let unit = match r.name {
                    "theta" | "phi" => "rad",
                    "fx" | "fy" | "dl" => "m",
                    _ => "N/m",
                };
                format!("{} [{unit}]", r.name)
            })
            .collect();
        head.extend(
            [
                "x [m]",
                "xd [m/s]",
                "y [m]",
                "yd [m/s]",
                "z [m]",
                "displacement [m]",
                "speed [m/s]",
                "distance",
            ]
            .map(String::from),
        );
        w.write_record(&head)?;
        for r in &self.reached {
            w.write_record(r.row().iter().map(|v| format!("{v:e}")))?;
        }
        w.into_inner().map_err(|e| csv::Error::from(e.into_error()))
    }

    /// Numbers per row of [`Reached::row`]: the step's controls, then eight.
    pub fn row_width(&self) -> usize {
        self.ranges.len() + 8
    }
}
