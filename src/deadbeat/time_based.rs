//! The start of a time-based law (Wu & Geyer 2013; issue 31, item 3): the first step's
//! controls as functions of the time since apex, tabulated from the deadbeat law over a range
//! of ground heights. If the foot meets a ground at height `h`, touchdown comes at the time
//! `t(h)` the law on that ground touches down; a leg that at every time `t` since apex holds the
//! controls the law chose for the height touched at `t` therefore applies, whatever the height,
//! the law's controls for it, without the controller knowing the height.
//!
//! Owns the table (heights, touchdown times, first-step controls), the check that the
//! touchdown time is a function the controller can invert (strictly decreasing in the height:
//! two heights that touch down at the same time cannot be told apart), the interpolation of
//! the controls in time, and an a-posteriori bound of its error (the rows left out of a table of
//! every other row, interpolated from their neighbours). It solves only through `law::solve`
//! and integrates only through the model; it must not simulate (a policy run on unseen terrain
//! is for `sim`).

use serde::Serialize;
use thiserror::Error;

use super::law::{self, SolveFailure};
use crate::lower::{LowerError, TargetMap};
use crate::model::{Apex, DomainError};

/// The most heights a table may hold.
pub const MAX_ROWS: usize = 1_000;

/// One height of the table: the law on that ground and the time its first step touches down.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimeRow {
    /// The ground height of every step (m, from the reference's flat ground at 0).
    pub ground: f64,
    /// Time from the apex to touchdown of the first step (s).
    pub touchdown_time: f64,
    /// The first step's controls in the problem's chart, then the actuation's.
    pub controls: Vec<f64>,
}

/// The tabulated time-based law at one apex.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimeTable {
    /// The apex the law starts every step from.
    pub apex: Apex<f64>,
    /// Rows by increasing ground height, so by decreasing touchdown time.
    pub rows: Vec<TimeRow>,
    /// Per control, the largest difference between a row and its interpolation from the rows
    /// beside it (the error of a table of half the rows: an a-posteriori bound of this one's
    /// interpolation error, which is about a quarter of it for a smooth law). Empty with
    /// fewer than three rows.
    pub error_bound: Vec<f64>,
}

/// Why there is no table.
#[derive(Debug, Clone, PartialEq, Error, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TimeLawError {
    #[error(
        "a time-based table needs from 2 to {MAX_ROWS} distinct finite ground heights, got {got}"
    )]
    Heights { got: usize },
    #[error("no deadbeat law on a ground at {ground} m: {failure}")]
    Law { ground: f64, failure: SolveFailure },
    #[error("the law's first step on a ground at {ground} m cannot be recorded: {error}")]
    Domain { ground: f64, error: DomainError },
    #[error("{message}")]
    Lower { message: String },
    #[error(
        "grounds at {lower} m and {higher} m touch down at {t_lower:.9} s and {t_higher:.9} s after apex: the higher ground is not met first, so between them two heights touch down at the same time and the time since apex cannot tell them apart"
    )]
    Ambiguous {
        lower: f64,
        higher: f64,
        t_lower: f64,
        t_higher: f64,
    },
}

impl From<LowerError> for TimeLawError {
    fn from(e: LowerError) -> Self {
        TimeLawError::Lower {
            message: e.to_string(),
        }
    }
}

/// Tabulate the law of `map` at `apex` over the ground heights `grounds` (every step of the
/// horizon on each height: a step that stays), and check that the touchdown time decreases
/// strictly with the height.
pub fn tabulate(
    map: &TargetMap,
    apex: &Apex<f64>,
    grounds: &[f64],
) -> Result<TimeTable, TimeLawError> {
    let mut heights: Vec<f64> = grounds.to_vec();
    heights.sort_by(f64::total_cmp);
    heights.dedup();
    if heights.len() < 2 || heights.len() > MAX_ROWS || heights.iter().any(|h| !h.is_finite()) {
        return Err(TimeLawError::Heights { got: heights.len() });
    }
    let mut rows = Vec::with_capacity(heights.len());
    for &ground in &heights {
        let on = map.on_ground(&[ground])?;
        let sol = law::solve(&on, apex, &law::config(&on))
            .map_err(|failure| TimeLawError::Law { ground, failure })?;
        let first = sol
            .chart_controls
            .first()
            .cloned()
            .ok_or_else(|| TimeLawError::Lower {
                message: "the law returned no controls".into(),
            })?;
        let record = on
            .slip
            .records_on(on.chart, apex, std::slice::from_ref(&first), &[ground])
            .map_err(|error| TimeLawError::Domain { ground, error })?;
        let touchdown_time =
            record
                .first()
                .map(|r| r.touchdown.t)
                .ok_or_else(|| TimeLawError::Lower {
                    message: "the model returned no step".into(),
                })?;
        rows.push(TimeRow {
            ground,
            touchdown_time,
            controls: first,
        });
    }
    for w in rows.windows(2) {
        if !(w[1].touchdown_time < w[0].touchdown_time) {
            return Err(TimeLawError::Ambiguous {
                lower: w[0].ground,
                higher: w[1].ground,
                t_lower: w[0].touchdown_time,
                t_higher: w[1].touchdown_time,
            });
        }
    }
    let error_bound = error_bound(&rows);
    Ok(TimeTable {
        apex: *apex,
        rows,
        error_bound,
    })
}

/// Per control, the largest miss of a row interpolated from its two neighbours.
fn error_bound(rows: &[TimeRow]) -> Vec<f64> {
    let m = rows.first().map_or(0, |r| r.controls.len());
    if rows.len() < 3 {
        return Vec::new();
    }
    (0..m)
        .map(|c| {
            rows.windows(3)
                .map(|w| {
                    let at = interpolate(&w[0], &w[2], w[1].touchdown_time, c);
                    (at - w[1].controls[c]).abs()
                })
                .fold(0.0, f64::max)
        })
        .collect()
}

/// Control `c` at time `t` on the straight line through rows `a` and `b`.
fn interpolate(a: &TimeRow, b: &TimeRow, t: f64, c: usize) -> f64 {
    let s = (t - a.touchdown_time) / (b.touchdown_time - a.touchdown_time);
    a.controls[c] + s * (b.controls[c] - a.controls[c])
}

impl TimeTable {
    /// The policy's controls at time `t` since apex (the chart's, then the actuation's):
    /// linear in time between the rows around `t`, `None` outside the table's times (a
    /// ground outside its heights).
    pub fn controls_at(&self, t: f64) -> Option<Vec<f64>> {
        let (first, last) = (self.rows.first()?, self.rows.last()?);
        if !(t <= first.touchdown_time && t >= last.touchdown_time) {
            return None;
        }
        // Rows by decreasing time: the first pair whose later row's time is at most t.
        let k = self
            .rows
            .windows(2)
            .position(|w| t >= w[1].touchdown_time)?;
        let (a, b) = (&self.rows[k], &self.rows[k + 1]);
        Some(
            (0..a.controls.len())
                .map(|c| interpolate(a, b, t, c))
                .collect(),
        )
    }
}
