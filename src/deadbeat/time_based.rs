//! The time-based law (Wu & Geyer 2013; issue 31, item 3; docs/terrain.md): the first step's
//! controls as functions of the time since apex, tabulated from the deadbeat law over a range
//! of ground heights. If the foot meets a ground at height `h`, touchdown comes at the time
//! `t(h)` the law on that ground touches down; a leg that at every time `t` since apex holds the
//! controls the law chose for the height touched at `t` therefore applies, whatever the height,
//! the law's controls for it, without the controller knowing the height.
//!
//! Owns the table (heights, touchdown times, first-step controls), the scan of a range of
//! heights (where the law exists, [`scan`]; a table over the heights it reaches,
//! [`tabulate_reachable`]), the check that the touchdown time is a function
//! the controller can invert (strictly decreasing in the height: two heights that touch down
//! at the same time cannot be told apart), the interpolation of the controls in time, an
//! a-posteriori bound of its error (the rows left out of a table of every other row,
//! interpolated from their neighbours), and the controller's own copy of the law, [`TimeLaw`],
//! which holds times and controls and no height. It solves only through `law::solve` and
//! integrates only through the model; it must not simulate (a policy run on unseen terrain is
//! `sim::blind`'s).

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
    /// The apex the law's first step reaches on this ground: `x*_1` (to the solver's
    /// tolerance) for a one-step law, the plan's next apex for a longer one (where a step of
    /// the law is judged, `sim::blind`).
    pub apex: Apex<f64>,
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

/// The distinct heights of `grounds`, sorted, or why they cannot make a table.
fn heights_of(grounds: &[f64]) -> Result<Vec<f64>, TimeLawError> {
    let mut heights: Vec<f64> = grounds.to_vec();
    heights.sort_by(f64::total_cmp);
    heights.dedup();
    if heights.len() < 2 || heights.len() > MAX_ROWS || heights.iter().any(|h| !h.is_finite()) {
        return Err(TimeLawError::Heights { got: heights.len() });
    }
    Ok(heights)
}

/// One height's row: the law of `map` at `apex` on a ground at `ground` (every step of the
/// horizon on it), its first step's touchdown time and the apex that step reaches.
pub fn row(map: &TargetMap, apex: &Apex<f64>, ground: f64) -> Result<TimeRow, TimeLawError> {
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
    let step = record.first().ok_or_else(|| TimeLawError::Lower {
        message: "the model returned no step".into(),
    })?;
    Ok(TimeRow {
        ground,
        touchdown_time: step.touchdown.t,
        controls: first,
        apex: step.apex,
    })
}

/// One height of a scan with its row, or why the law has none there.
pub type Scanned = (f64, Result<TimeRow, TimeLawError>);

/// Every height of `grounds` (sorted, distinct) with its row or why the law has none there:
/// where the law exists over a range, which [`tabulate`] needs everywhere.
pub fn scan(
    map: &TargetMap,
    apex: &Apex<f64>,
    grounds: &[f64],
) -> Result<Vec<Scanned>, TimeLawError> {
    Ok(heights_of(grounds)?
        .into_iter()
        .map(|h| (h, row(map, apex, h)))
        .collect())
}

/// Tabulate the law of `map` at `apex` over the ground heights `grounds` (every step of the
/// horizon on each height: a step that stays), and check that the touchdown time decreases
/// strictly with the height.
pub fn tabulate(
    map: &TargetMap,
    apex: &Apex<f64>,
    grounds: &[f64],
) -> Result<TimeTable, TimeLawError> {
    let heights = heights_of(grounds)?;
    let rows = heights
        .into_iter()
        .map(|h| row(map, apex, h))
        .collect::<Result<Vec<_>, _>>()?;
    table(*apex, rows)
}

/// Tabulate the law of `map` at `apex` over the heights of `grounds` it reaches: the longest
/// run of consecutive heights (sorted, distinct) where the law exists at this apex (of equal
/// runs, the one with the height nearest the reference's flat ground), so that an apex from
/// which the law folds at the top or the bottom of the range still has a policy over the
/// rest; a ground outside the run is met outside the table (the leg holds its nearest row,
/// [`TimeLaw::controls_at`]). Without two such heights in a row, the first height's failure.
pub fn tabulate_reachable(
    map: &TargetMap,
    apex: &Apex<f64>,
    grounds: &[f64],
) -> Result<TimeTable, TimeLawError> {
    let scanned = scan(map, apex, grounds)?;
    // Runs of consecutive rows: (start, length) into `scanned`.
    let mut best: Option<(usize, usize)> = None;
    let nearest = |start: usize, len: usize| {
        scanned[start..start + len]
            .iter()
            .map(|(h, _)| h.abs())
            .fold(f64::INFINITY, f64::min)
    };
    let mut k = 0;
    while k < scanned.len() {
        if scanned[k].1.is_err() {
            k += 1;
            continue;
        }
        let len = scanned[k..].iter().take_while(|(_, r)| r.is_ok()).count();
        let better = match best {
            None => true,
            Some((s, l)) => len > l || (len == l && nearest(k, len) < nearest(s, l)),
        };
        if better {
            best = Some((k, len));
        }
        k += len;
    }
    match best {
        Some((start, len)) if len >= 2 => {
            let rows: Vec<TimeRow> = scanned
                .into_iter()
                .skip(start)
                .take(len)
                .filter_map(|(_, r)| r.ok())
                .collect();
            table(*apex, rows)
        }
        _ => Err(scanned
            .into_iter()
            .find_map(|(_, r)| r.err())
            .unwrap_or(TimeLawError::Heights { got: 0 })),
    }
}

/// The table of `rows` (by increasing height), refused where the touchdown time does not
/// decrease strictly.
pub fn table(apex: Apex<f64>, rows: Vec<TimeRow>) -> Result<TimeTable, TimeLawError> {
    if rows.len() < 2 {
        return Err(TimeLawError::Heights { got: rows.len() });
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
        apex,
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

    /// The controller's copy of the law: the rows' times and controls, without their heights.
    pub fn law(&self) -> TimeLaw {
        TimeLaw {
            times: self.rows.iter().map(|r| r.touchdown_time).collect(),
            controls: self.rows.iter().map(|r| r.controls.clone()).collect(),
        }
    }

    /// The same table without row `k` (the a-posteriori bounds leave each row out in turn).
    pub fn without(&self, k: usize) -> TimeTable {
        let mut t = self.clone();
        if k < t.rows.len() {
            t.rows.remove(k);
        }
        t.error_bound = error_bound(&t.rows);
        t
    }
}

/// The time-based law as the leg's controller holds it: controls as functions of the time
/// since apex and nothing else. It has no field for a height, so a policy built on it cannot
/// read the ground it runs on (`sim::blind`, `tests/time_based.rs`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimeLaw {
    /// Touchdown times of the table's rows, decreasing (s since apex).
    times: Vec<f64>,
    /// The controls of each time (the chart's, then the actuation's).
    controls: Vec<Vec<f64>>,
}

impl TimeLaw {
    /// The times the law was tabulated at, decreasing (the breaks of its interpolation).
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Whether `t` lies within the tabulated times (else the leg holds the nearest row's
    /// controls, and the step is outside the law).
    pub fn covers(&self, t: f64) -> bool {
        match (self.times.first(), self.times.last()) {
            (Some(&hi), Some(&lo)) => t <= hi && t >= lo,
            _ => false,
        }
    }

    /// The controls held at `t` s since apex: linear in time between the rows around `t`,
    /// and before the first row's time (a ground higher than the table's) or after the last
    /// (a lower one) the nearest row's. Empty for a law without rows, which
    /// [`TimeTable::law`] never makes (a table has at least two).
    pub fn controls_at(&self, t: f64) -> Vec<f64> {
        let n = self.times.len();
        if n == 0 {
            return Vec::new();
        }
        if !(t < self.times[0]) {
            return self.controls[0].clone();
        }
        if !(t > self.times[n - 1]) {
            return self.controls[n - 1].clone();
        }
        // Times decrease: the first pair whose later time is at most t brackets it.
        let k = self
            .times
            .windows(2)
            .position(|w| t >= w[1])
            .unwrap_or(n - 2);
        let s = (t - self.times[k]) / (self.times[k + 1] - self.times[k]);
        self.controls[k]
            .iter()
            .zip(&self.controls[k + 1])
            .map(|(a, b)| a + s * (b - a))
            .collect()
    }
}
