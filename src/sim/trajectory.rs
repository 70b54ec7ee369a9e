//! Dense trajectories of a closed-loop run as data (`simulate --trajectory-csv`, and
//! `trajectory` in `--json` with `--trajectory`): one row per sample with the time since the
//! run's start, the phase, the body's position and velocity, and in stance the foot, the leg
//! length and the leg force.
//!
//! Owns the dense re-sampling of a run (shared with the figures of [`super::figure`]) and the
//! sample rows. Every step is recorded again from the run's own start apex and controls with
//! a finer [`Accuracy`](crate::model::Accuracy) (more grid states of the same scheme, so the
//! samples lie on the run's path to the integrator's tolerance); flight comes from the
//! analytic parabola of eq. (1). It must not solve, decide or print anything: the CLI renders
//! the rows.

use serde::Serialize;

use super::{Run, Simulator};
use crate::expr::Spring;
use crate::model::{DomainError, Slip, SpringLaw, StepRecord};

/// How many times finer than the problem's tolerance asks the dense samples' grid is.
pub const DENSE: u32 = 8;
/// Samples per flight arc (descent or ascent), its two ends included.
pub const FLIGHT_SAMPLES: usize = 32;

/// What the body is doing at a sample. Touchdown opens compression and liftoff closes
/// decompression; the bottom event is sampled twice, closing compression and opening
/// decompression (the leg force jumps there from `kc`'s law to `kd`'s).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    Flight,
    /// Stance before the bottom event (leg stiffness modulated by `kc`).
    Compression,
    /// Stance after it (by `kd`).
    Decompression,
}

impl Phase {
    pub fn name(self) -> &'static str {
        match self {
            Phase::Flight => "flight",
            Phase::Compression => "compression",
            Phase::Decompression => "decompression",
        }
    }
}

/// One sample of a run, SI units (s, m, m/s, N).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    /// The 1-based step the sample belongs to. A step's samples run from its start apex to
    /// its end apex, so the apex between two steps is in both (it differs when a
    /// disturbance was added to it).
    pub step: usize,
    /// Time since the run's first apex.
    pub time: f64,
    pub phase: Phase,
    /// Body position `(x, y, z)`.
    pub position: [f64; 3],
    /// Body velocity `(xd, yd, zd)`.
    pub velocity: [f64; 3],
    /// The foot on the ground `(x^f, y^f)` (eqs. 2–3); `None` in flight.
    pub foot: Option<[f64; 2]>,
    /// Distance from the foot to the body; `None` in flight (the massless leg carries no
    /// length of its own there).
    pub leg_length: Option<f64>,
    /// The spring law's force along the leg, `f_k(r)` with `k = kc` in compression and `kd`
    /// in decompression (eq. 6); 0 in flight.
    pub leg_force: f64,
}

/// Every step of `run` recorded again from its start apex and controls at the dense
/// accuracy.
pub fn dense_records(sim: &Simulator, run: &Run) -> Result<Vec<StepRecord>, DomainError> {
    let map = sim.map();
    let dense = dense_slip(&map.slip);
    let mut out = Vec::with_capacity(run.steps.len());
    for s in &run.steps {
        out.extend(dense.records_on(
            map.chart,
            &s.start,
            std::slice::from_ref(&s.chart_controls),
            &[s.ground],
        )?);
    }
    Ok(out)
}

/// The model at the dense accuracy (the problem's own when it is already too fine to refine).
pub fn dense_slip(slip: &Slip<Spring>) -> Slip<Spring> {
    let accuracy = slip.accuracy.refined(DENSE).unwrap_or(slip.accuracy);
    slip.clone().with_accuracy(accuracy)
}

/// The samples of `run`, time ordered within each step.
pub fn samples(sim: &Simulator, run: &Run) -> Result<Vec<Sample>, DomainError> {
    let records = dense_records(sim, run)?;
    let slip = &sim.map().slip;
    let mut out = Vec::new();
    for (s, r) in run.steps.iter().zip(&records) {
        step_samples(s.step, s.start_time, r, slip, &mut out);
    }
    Ok(out)
}

/// The samples of one step, `t0` the time of its start apex.
pub fn step_samples(
    step: usize,
    t0: f64,
    r: &StepRecord,
    slip: &Slip<Spring>,
    out: &mut Vec<Sample>,
) {
    let g = slip.params.gravity();
    let l = slip.params.leg();
    let flight = |t: f64, out: &mut Vec<Sample>| {
        if let Some(b) = r.flight_at(t, g) {
            out.push(Sample {
                step,
                time: t0 + b.t,
                phase: Phase::Flight,
                position: b.pos,
                velocity: b.vel,
                foot: None,
                leg_length: None,
                leg_force: 0.0,
            });
        }
    };
    let arc = |from: f64, to: f64, ends: (bool, bool), out: &mut Vec<Sample>| {
        for i in 0..=FLIGHT_SAMPLES {
            if (i == 0 && !ends.0) || (i == FLIGHT_SAMPLES && !ends.1) {
                continue;
            }
            flight(from + (to - from) * i as f64 / FLIGHT_SAMPLES as f64, out);
        }
    };
    // Descent: the touchdown state itself opens compression below.
    arc(0.0, r.touchdown.t, (true, false), out);
    let foot = r.foot;
    // The stance grid holds the bottom state twice, as compression's last state and as
    // decompression's first: both are kept, since the force jumps there from `kc` to `kd`.
    let mut compressing = true;
    for b in &r.stance {
        let (phase, k) = if compressing {
            (Phase::Compression, r.controls.kc)
        } else {
            (Phase::Decompression, r.controls.kd)
        };
        if b.t >= r.bottom.t {
            compressing = false;
        }
        let d = [b.pos[0] - foot[0], b.pos[1] - foot[1], b.pos[2]];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        out.push(Sample {
            step,
            time: t0 + b.t,
            phase,
            position: b.pos,
            velocity: b.vel,
            foot: Some(foot),
            leg_length: Some(len),
            leg_force: slip.law.force(len, k, l),
        });
    }
    // Ascent: liftoff itself closed decompression above.
    arc(r.liftoff.t, r.apex_time, (false, true), out);
}

/// One CSV row: flat, with units in the column names.
#[derive(Serialize)]
struct Row {
    step: usize,
    #[serde(rename = "time [s]")]
    time: f64,
    phase: &'static str,
    #[serde(rename = "x [m]")]
    x: f64,
    #[serde(rename = "y [m]")]
    y: f64,
    #[serde(rename = "z [m]")]
    z: f64,
    #[serde(rename = "xd [m/s]")]
    xd: f64,
    #[serde(rename = "yd [m/s]")]
    yd: f64,
    #[serde(rename = "zd [m/s]")]
    zd: f64,
    #[serde(rename = "foot_x [m]")]
    foot_x: Option<f64>,
    #[serde(rename = "foot_y [m]")]
    foot_y: Option<f64>,
    #[serde(rename = "leg_length [m]")]
    leg_length: Option<f64>,
    #[serde(rename = "leg_force [N]")]
    leg_force: f64,
}

/// The samples as CSV: a header with units, then one row per sample (flight rows leave the
/// foot and leg length empty).
pub fn csv_bytes(samples: &[Sample]) -> Result<Vec<u8>, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for s in samples {
        w.serialize(Row {
            step: s.step,
            time: s.time,
            phase: s.phase.name(),
            x: s.position[0],
            y: s.position[1],
            z: s.position[2],
            xd: s.velocity[0],
            yd: s.velocity[1],
            zd: s.velocity[2],
            foot_x: s.foot.map(|f| f[0]),
            foot_y: s.foot.map(|f| f[1]),
            leg_length: s.leg_length,
            leg_force: s.leg_force,
        })?;
    }
    w.into_inner()
        .map_err(|e| csv::Error::from(std::io::Error::other(e.to_string())))
}
