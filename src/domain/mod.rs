//! Domain maps of deadbeat control laws on a two-dimensional slice of initial apex states
//! (paper §3.4, Figs. 7 and 9): which perturbations the law corrects, with which controls, how
//! close to one-step correction, and why it stops existing at the edge.
//!
//! Owns the slice and grid, the boundary classes, the generic [`Slice`] interface the explorer
//! works on (so it can be tested on analytic maps), the SLIP adapter [`SlipSlice`], the
//! resumable state file (checkpoints and shards) and the merge of shards. The exploration itself
//! is in `explore`, figures and tables in `output`. It must not change the model, the lowering or
//! the solver: it only calls them. No IO here except through the callers' bytes.

mod checkpoint;
pub mod declared;
pub mod explore;
mod names;
pub mod output;
pub mod slices;
pub mod solutions;

use std::collections::BTreeMap;

use nalgebra::DVector;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::deadbeat::Margin;
use crate::lower::TargetMap;
use crate::model::{Apex, Chart, DomainError as ModelError, Leave};
use crate::solve::{Linearised, ParametrisedMap};

pub use explore::{Halt, Node, Seed, State, Stats, explore};

/// The most worker threads a domain map or a synergy search gets (`--threads`, Python's
/// `threads=`): more than any machine this runs on has cores, and few enough that spawning
/// them costs milliseconds. Beyond it is a usage error.
pub const MAX_THREADS: usize = 256;

/// `threads` within `1..=MAX_THREADS` (`None`: every core), or why not.
pub fn check_threads(threads: Option<usize>) -> Result<(), String> {
    match threads {
        Some(n) if n == 0 || n > MAX_THREADS => Err(format!(
            "{n} threads: give 1 to {MAX_THREADS} (or leave it out for every core)"
        )),
        _ => Ok(()),
    }
}

/// Why a domain map could not be made.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DomainError {
    #[error("{0}")]
    Slice(String),
    #[error("the reference point cannot start the map: {0}")]
    Reference(String),
    #[error("state file: {0}")]
    State(String),
    #[error("merge: {0}")]
    Merge(String),
    /// An output (a figure, a checkpoint) could not be written: exit 1, code `io`.
    #[error("{0}")]
    Io(String),
}

/// Why continuation stopped at the edge of the domain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Boundary {
    /// The smallest singular value of `F_u` tends to zero: the branch folds back.
    Fold,
    /// Two events meet: the apex meets touchdown (middle flight → 0), an event grazes, or
    /// liftoff has no upward speed.
    EventCoincidence,
    /// The leg length tends to zero.
    LegCollapse,
    /// The body reaches the ground.
    BodyReachesGround,
    /// Another exit from the model's domain (foot out of reach, no bottom, no liftoff, ...).
    Domain,
    /// The integrator cannot meet its error bound there: not a solution, not an edge of
    /// the law either.
    Inaccurate,
    /// Newton failed without any of the above.
    NoConvergence,
}

impl Boundary {
    pub const ALL: [Boundary; 7] = [
        Boundary::Fold,
        Boundary::EventCoincidence,
        Boundary::LegCollapse,
        Boundary::BodyReachesGround,
        Boundary::Domain,
        Boundary::Inaccurate,
        Boundary::NoConvergence,
    ];

    pub fn code(self) -> &'static str {
        match self {
            Boundary::Fold => "fold",
            Boundary::EventCoincidence => "event_coincidence",
            Boundary::LegCollapse => "leg_collapse",
            Boundary::BodyReachesGround => "body_reaches_ground",
            Boundary::Domain => "domain",
            Boundary::Inaccurate => "inaccurate",
            Boundary::NoConvergence => "no_convergence",
        }
    }

    /// The class of a model exit.
    pub fn of_leave(leave: &Leave) -> Boundary {
        match leave {
            Leave::TouchdownUnreachable { .. }
            // Uneven ground: the apex meets the touchdown of a higher ground (docs/terrain.md).
            | Leave::GroundOutOfReach { .. }
            | Leave::ApexBelowGround { .. }
            | Leave::Grazing { .. }
            | Leave::NoApex { .. }
            | Leave::NotCompressing { .. }
            // An actuation's events meeting each other or liftoff (docs/actuation.md).
            | Leave::SwitchAfterLiftoff { .. }
            | Leave::SwitchOutOfOrder { .. }
            | Leave::SwitchUnreached { .. }
            | Leave::RestLength { .. } => Boundary::EventCoincidence,
            Leave::LegCollapse { .. } => Boundary::LegCollapse,
            Leave::BodyReachesGround { .. } => Boundary::BodyReachesGround,
            Leave::Inaccurate { .. } => Boundary::Inaccurate,
            _ => Boundary::Domain,
        }
    }
}

/// A direction from a solution that failed (or a seed that failed: no direction).
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    /// Index into [`explore::DIRECTIONS`].
    pub direction: Option<usize>,
    pub boundary: Boundary,
    /// What the solver or the model said.
    pub detail: String,
    /// How far towards the neighbour (fraction of a grid spacing) the continuation got.
    pub reached: f64,
}

/// One slice axis: an apex component and the range of its delta from the reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub name: String,
    /// Index among the slice's parameters (`x, xd, y, yd, z` for the SLIP).
    pub index: usize,
    pub from: f64,
    pub to: f64,
}

/// The grid of the slice, split into stripes of rows (each explored from its own seed).
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub axes: [Axis; 2],
    pub nx: usize,
    pub ny: usize,
    pub stripes: usize,
}

impl Grid {
    pub fn new(axes: [Axis; 2], nx: usize, ny: usize, stripes: usize) -> Result<Grid, DomainError> {
        if nx < 1 || ny < 1 || nx * ny > 100_000_000 {
            return Err(DomainError::Slice(format!(
                "the grid {nx}x{ny} must have at least one point per axis (and at most 1e8 points)"
            )));
        }
        if stripes < 1 || stripes > ny {
            return Err(DomainError::Slice(format!(
                "{stripes} stripes for {ny} rows: need 1 <= stripes <= rows"
            )));
        }
        for (a, n) in axes.iter().zip([nx, ny]) {
            if !(a.from.is_finite() && a.to.is_finite() && a.from <= a.to) {
                return Err(DomainError::Slice(format!(
                    "axis {}: the range {}:{} must be finite and increasing",
                    a.name, a.from, a.to
                )));
            }
            // An empty range holds one point: more grid points on it would all be that one.
            if a.from == a.to && n > 1 {
                return Err(DomainError::Slice(format!(
                    "axis {}: the range {}:{} is empty, yet the grid puts {n} points on it: give lo < hi, or one grid point along {}",
                    a.name, a.from, a.to, a.name
                )));
            }
        }
        if axes[0].index == axes[1].index {
            return Err(DomainError::Slice(format!(
                "the two slice axes are both `{}`",
                axes[0].name
            )));
        }
        Ok(Grid {
            axes,
            nx,
            ny,
            stripes,
        })
    }

    fn coordinate(a: &Axis, k: usize, n: usize) -> f64 {
        if n == 1 {
            // A lone point stands for the whole range: its middle, not an end.
            0.5 * (a.from + a.to)
        } else {
            // Snapped to 12 significant digits of the range, so that `-4:4` over 41 points
            // gives 2.1, not 2.0999999999999996 (the shortest decimal that rounds to it).
            let v = a.from + (a.to - a.from) * (k as f64 / (n - 1) as f64);
            let q = 1e-12 * a.from.abs().max(a.to.abs());
            if q > 0.0 && q.is_finite() {
                let snapped = (v / q).round() * q;
                format!("{snapped:.12e}").parse().unwrap_or(v)
            } else {
                v
            }
        }
    }

    /// The slice value (deltas from the reference) of grid point `(i, j)`.
    pub fn value(&self, i: usize, j: usize) -> [f64; 2] {
        [
            Grid::coordinate(&self.axes[0], i, self.nx),
            Grid::coordinate(&self.axes[1], j, self.ny),
        ]
    }

    /// The coordinates of every grid line along each axis: `value(i, j)` is
    /// `[coordinates()[0][i], coordinates()[1][j]]`, each snapped once (through a decimal
    /// string, which costs a microsecond) rather than at every look-up.
    pub fn coordinates(&self) -> [Vec<f64>; 2] {
        [
            (0..self.nx)
                .map(|i| Grid::coordinate(&self.axes[0], i, self.nx))
                .collect(),
            (0..self.ny)
                .map(|j| Grid::coordinate(&self.axes[1], j, self.ny))
                .collect(),
        ]
    }

    /// The spacing of each axis (0 for a single point).
    pub fn spacing(&self) -> [f64; 2] {
        let s = |a: &Axis, n: usize| {
            if n > 1 {
                (a.to - a.from) / (n - 1) as f64
            } else {
                0.0
            }
        };
        [s(&self.axes[0], self.nx), s(&self.axes[1], self.ny)]
    }

    /// The grid lines of the global search's lattice along an axis of `n` points: every
    /// `f`-th with `f = ceil((n - 1) / (most - 1))`, and the last, so at most `most + 1`
    /// (for `most >= 2`); every line for `n <= most`.
    pub fn search_lines(n: usize, most: usize) -> Vec<usize> {
        if n <= most.max(1) {
            return (0..n).collect();
        }
        let f = (n - 1).div_ceil(most.max(2) - 1);
        let mut lines: Vec<usize> = (0..n).step_by(f).collect();
        if lines.last() != Some(&(n - 1)) {
            lines.push(n - 1);
        }
        lines
    }

    /// The stripe of row `j`: contiguous bands of rows.
    pub fn stripe_of(&self, j: usize) -> usize {
        j * self.stripes / self.ny
    }

    pub fn neighbour(&self, i: usize, j: usize, di: i64, dj: i64) -> Option<(usize, usize)> {
        let (ti, tj) = (i as i64 + di, j as i64 + dj);
        (ti >= 0 && tj >= 0 && ti < self.nx as i64 && tj < self.ny as i64)
            .then_some((ti as usize, tj as usize))
    }

    /// The grid point of `stripe` nearest the reference (the slice origin); ties to the lower
    /// index.
    pub fn seed_point(&self, stripe: usize) -> (usize, usize) {
        let nearest = |n: usize, axis: usize, ok: &dyn Fn(usize) -> bool| {
            (0..n)
                .filter(|&k| ok(k))
                .map(|k| {
                    let v = if axis == 0 {
                        self.value(k, 0)[0]
                    } else {
                        self.value(0, k)[1]
                    };
                    (v.abs(), k)
                })
                .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
                .map(|(_, k)| k)
                .unwrap_or(0)
        };
        let i = nearest(self.nx, 0, &|_| true);
        let j = nearest(self.ny, 1, &|j| self.stripe_of(j) == stripe);
        (i, j)
    }
}

/// What is recorded at a solved point.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// The controls of every step, flat (`names().len()` per step).
    pub controls: Vec<f64>,
    /// `‖x_1 - x*_1‖`.
    pub one_step_distance: f64,
}

/// A slice of a parametrised map that the explorer can walk: the map, the parameters of a
/// slice value, the reference solution, and what to record at a solution.
pub trait Slice: Sync {
    type Map: ParametrisedMap + Sync;
    fn map(&self) -> &Self::Map;
    /// Solver parameters at slice value `[a, b]` (deltas from the reference); affine in it.
    fn parameters(&self, value: [f64; 2]) -> DVector<f64>;
    /// The reference point: its parameters and unknowns.
    fn reference(&self) -> (DVector<f64>, DVector<f64>);
    /// The controls and one-step distance of a solution.
    fn record(&self, value: [f64; 2], u: &DVector<f64>) -> Result<Record, (Boundary, String)>;
    /// The linearisation the explorer's Newton takes, with what [`Slice::record_kept`] can
    /// use at the same point (flat numbers; the SLIP keeps the first apex, which the dual
    /// pass integrated anyway). It must equal `map().linearise(p, u)` bit for bit. Default:
    /// that, keeping nothing.
    fn linearise_keeping(
        &self,
        p: &DVector<f64>,
        u: &DVector<f64>,
    ) -> Result<(Linearised, Vec<f64>), <Self::Map as ParametrisedMap>::Error> {
        self.map().linearise(p, u).map(|l| (l, Vec::new()))
    }
    /// The residual at `(p, u)` with what [`Slice::record_kept`] can use there, as
    /// [`Slice::linearise_keeping`]. It must equal `map().residual(p, u)` bit for bit (which
    /// is `linearise`'s `f`). Default: that, keeping nothing.
    fn residual_keeping(
        &self,
        p: &DVector<f64>,
        u: &DVector<f64>,
    ) -> Result<(DVector<f64>, Vec<f64>), MapError<Self>> {
        self.map().residual(p, u).map(|f| (f, Vec::new()))
    }
    /// [`Slice::record`] at the point of a [`Slice::linearise_keeping`] that kept `kept`: the
    /// same record, without evaluating the map again where `kept` has what it needs.
    /// Default: `record`.
    fn record_kept(
        &self,
        value: [f64; 2],
        u: &DVector<f64>,
        _kept: &[f64],
    ) -> Result<Record, (Boundary, String)> {
        self.record(value, u)
    }
    /// The boundary class and a detail of an evaluation failure.
    fn classify(&self, e: &<Self::Map as ParametrisedMap>::Error) -> (Boundary, String);
    /// The period of each unknown (angles), if any: solutions that differ by whole periods are
    /// the same. Default: none.
    fn periods(&self) -> Vec<Option<f64>> {
        Vec::new()
    }
    /// The quantities of the model at the solution `(p, u)` that must stay above a limit of
    /// the model's own for a solution to exist there (a flight height or an event rate above 0,
    /// a leg length above the model's collapse, a stiffness above 0): what the explorer follows
    /// to the end of a branch, where one of them reaches its limit and names the edge.
    /// Default: none.
    fn quantities(&self, _p: &DVector<f64>, _u: &DVector<f64>) -> Vec<Quantity> {
        Vec::new()
    }
    /// The global search at slice value `value`: solutions there besides `known` (the
    /// explorer's, which it must not return again), each with its sheet, from at most `starts`
    /// seeded starts, and the map evaluations that took. It must depend on the slice value and
    /// `known` alone (never on a window or a grid). Default: none, so the explorer only
    /// continues.
    fn search(
        &self,
        _value: [f64; 2],
        _known: &[DVector<f64>],
        _starts: usize,
    ) -> (Vec<Sheeted>, u64) {
        (Vec::new(), 0)
    }
    /// The sheet of the solution `u` at slice value `value`: 1 for the reference's own, 2 and
    /// on for the reference point's other solutions, `None` when it cannot be named. Default:
    /// `None`.
    fn sheet(&self, _value: [f64; 2], _u: &DVector<f64>) -> Option<usize> {
        None
    }
}

/// A quantity of the model at a solution that must stay above `limit` (the model's own) for
/// solutions to exist: where it reaches the limit, the branch ends, with class `boundary`.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantity {
    pub name: std::borrow::Cow<'static, str>,
    pub boundary: Boundary,
    pub value: f64,
    pub limit: f64,
    pub unit: std::borrow::Cow<'static, str>,
    /// The step (0-based) where it is least.
    pub step: usize,
    /// The model's resolution of it: a value within this of `limit` cannot be told from the
    /// limit by the model (the integrator's error bound, in the quantity's unit).
    pub resolution: f64,
}

/// Where the quantity with `values` (arclength, value) at the last solutions of a branch
/// reaches `limit` from above, beyond the last: the secant through the last two, extrapolated
/// (`Some(0)` at or past the limit already); `None` where it does not approach it there.
pub fn reaches(values: &[(f64, f64)], limit: f64) -> Option<f64> {
    let [.., (s0, v0), (s1, v1)] = values else {
        return None;
    };
    let gap = v1 - limit;
    if !gap.is_finite() {
        return None;
    }
    if gap <= 0.0 {
        return Some(0.0);
    }
    let rate = (v0 - v1) / (s1 - s0);
    (rate > 0.0 && rate.is_finite()).then(|| gap / rate)
}

/// Settings of the exploration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExploreConfig {
    /// Newton's tolerance on the scaled residual (the problem's).
    pub tolerance: f64,
    /// Newton iterations per attempt (short: a neighbour step starts close).
    pub max_iterations: usize,
    /// Reject a corrector further than this fraction of the predicted step from the prediction.
    pub guard: f64,
    pub guard_floor: f64,
    /// An existing solution within this fraction of the predicted step from the prediction is
    /// the same branch: no continuation is run.
    pub join: f64,
    /// Growth of the sub-step after an accepted one.
    pub growth: f64,
    /// Give up below this fraction of a grid spacing, or after this many sub-steps.
    pub min_fraction: f64,
    pub max_substeps: usize,
    /// A failure where the smallest singular value fell below this fraction of the reference's
    /// is a fold.
    pub fold_drop: f64,
    /// Two solutions at a point are the same when their scaled unknowns agree to this.
    pub same: f64,
    /// Follow a fold around to the other sheet of the branch (pseudo-arclength), so that the
    /// second solution beyond the fold is explored too.
    pub turn_folds: bool,
    /// Pseudo-arclength steps (in the norm of scaled unknowns and the fraction of a grid
    /// spacing): first, smallest, largest, and their number. An arc around a fold is smooth;
    /// one whose steps fall below a thousandth of the spacing runs into an edge of the map's
    /// domain and is given up (with 1e-7, such arcs took 45% of the arcs' linearisations on
    /// the Fig. 7 41×41 map, a seventh of all its linearisations, and no map of Figs. 7 and 9
    /// gained a solution from them).
    pub arc_first: f64,
    pub arc_min: f64,
    pub arc_max: f64,
    pub arc_steps: usize,
    /// With more than one stripe, seed every stripe from a coarse map of the whole slice
    /// (rather than by continuation from the reference alone).
    pub coarse_seeds: bool,
    /// The global search ([`Slice::search`]) once continuation has run out: seeded starts per
    /// node of the search lattice (0: no global search, continuation alone).
    pub global_starts: usize,
    /// The search lattice: at most this many nodes along each axis, every `f`-th grid line
    /// and the last ([`Grid::search_lines`]).
    pub global_nodes: usize,
    /// Test hook: stop at the first level boundary with at least this many solutions.
    pub stop_after: Option<usize>,
}

impl Default for ExploreConfig {
    fn default() -> Self {
        ExploreConfig {
            tolerance: 1e-10,
            max_iterations: 8,
            guard: 0.5,
            guard_floor: 1e-9,
            join: 0.25,
            growth: 1.3,
            min_fraction: 1.0 / 64.0,
            max_substeps: 40,
            fold_drop: 0.05,
            same: 1e-5,
            turn_folds: true,
            arc_first: 0.2,
            arc_min: 1e-3,
            arc_max: 1.0,
            arc_steps: 100,
            coarse_seeds: true,
            global_starts: 8,
            global_nodes: 5,
            stop_after: None,
        }
    }
}

pub use solutions::Sheeted;

/// A deadbeat problem's target map on a slice of initial apexes.
pub struct SlipSlice {
    pub map: TargetMap,
    /// The sheets' names (`solutions::reference_sheets`), found when first needed: the
    /// reference apex's own search takes a tenth of a second.
    sheets: std::sync::OnceLock<Vec<DVector<f64>>>,
    /// The apex deltas (`x, xd, y, yd, z`) of a unit step along each axis: unit vectors of
    /// two apex components for a map (`new`), any two directions for `along`; zero along a
    /// ground axis.
    dirs: [[f64; 5]; 2],
    /// The step `j` of each axis that is a ground height `ground[j]` (docs/terrain.md).
    ground_axes: [Option<usize>; 2],
}

impl SlipSlice {
    /// The slice of two parameters: apex components `0..5` (`x, xd, y, yd, z`) or the ground
    /// height of step `j` of the horizon, `5 + j`.
    pub fn new(map: TargetMap, axes: [usize; 2]) -> Result<SlipSlice, DomainError> {
        if axes[0] == axes[1] {
            return Err(DomainError::Slice(
                "the slice needs two different apex components or ground heights".into(),
            ));
        }
        if let Some(&a) = axes.iter().find(|&&a| a >= 5 + map.horizon) {
            return Err(DomainError::Slice(format!(
                "ground[{}]: the problem `{}` has a horizon of {} step{}, ground[0] to ground[{}]",
                a - 5,
                map.problem.name,
                map.horizon,
                if map.horizon == 1 { "" } else { "s" },
                map.horizon.saturating_sub(1)
            )));
        }
        if map.equations.len() != map.dim() {
            return Err(DomainError::Slice(format!(
                "the problem is not square ({} equations, {} unknowns): condition 1 fails",
                map.equations.len(),
                map.dim()
            )));
        }
        let mut dirs = [[0.0; 5]; 2];
        let mut ground_axes = [None; 2];
        for k in 0..2 {
            match axes[k].checked_sub(5) {
                Some(j) => ground_axes[k] = Some(j),
                None => dirs[k][axes[k]] = 1.0,
            }
        }
        Ok(SlipSlice {
            map,
            dirs,
            ground_axes,
            sheets: std::sync::OnceLock::new(),
        })
    }

    /// The ground heights at slice value `value`: each ground axis sets its step's height,
    /// and a later step keeps the height of the step before it (the steps before the first
    /// on flat ground); empty without a ground axis.
    fn ground(&self, value: [f64; 2]) -> Vec<f64> {
        if self.ground_axes.iter().all(Option::is_none) {
            return Vec::new();
        }
        let mut named = vec![None; self.map.horizon];
        for (k, j) in self.ground_axes.iter().enumerate() {
            if let Some(slot) = j.and_then(|j| named.get_mut(j)) {
                *slot = Some(value[k]);
            }
        }
        crate::model::map::held(named)
    }

    /// The map on the ground at `value` (the map itself without a ground axis).
    fn map_at(&self, value: [f64; 2]) -> std::borrow::Cow<'_, TargetMap> {
        let g = self.ground(value);
        match self.map.on_ground(&g) {
            Ok(m) if !g.is_empty() => std::borrow::Cow::Owned(m),
            _ => std::borrow::Cow::Borrowed(&self.map),
        }
    }

    /// The plane through the reference apex spanned by two apex deltas (`solve --all`: the
    /// perturbation itself and a detour across it).
    pub fn along(map: TargetMap, dirs: [[f64; 5]; 2]) -> Result<SlipSlice, DomainError> {
        let mut s = SlipSlice::new(map, [0, 1])?;
        if dirs.iter().flatten().any(|v| !v.is_finite()) {
            return Err(DomainError::Slice("a slice direction is not finite".into()));
        }
        s.dirs = dirs;
        Ok(s)
    }

    /// The reference apex's solutions that name the sheets (`solutions::reference_sheets`).
    pub fn sheets(&self) -> &[DVector<f64>] {
        self.sheets
            .get_or_init(|| solutions::reference_sheets(&self.map))
    }

    fn apex(&self, value: [f64; 2]) -> Apex<f64> {
        let mut a = self.map.reference_apexes[0].to_array();
        for (k, v) in a.iter_mut().enumerate() {
            *v += value[0] * self.dirs[0][k] + value[1] * self.dirs[1][k];
        }
        Apex::from_array(a)
    }
}

impl SlipSlice {
    /// The record of a solution `u` whose first apex is `first`.
    fn record_at(
        &self,
        u: &DVector<f64>,
        first: Option<&Apex<f64>>,
    ) -> Result<Record, (Boundary, String)> {
        let l = self.map.slip.params.leg();
        let controls = self
            .map
            .step_controls(u)
            .iter()
            .flat_map(|c| {
                // In their normal form: continuation may have wound them by whole turns.
                self.map.chart.to_angles(c, l)
            })
            .collect();
        let d = first
            .map(|a| a.distance(&self.map.reference_apexes[1]))
            .filter(|d| d.is_finite())
            .ok_or((Boundary::Domain, "no first apex".to_string()))?;
        Ok(Record {
            controls,
            one_step_distance: d,
        })
    }
}

/// The error of a slice's map.
pub type MapError<S> = <<S as Slice>::Map as ParametrisedMap>::Error;

/// What the SLIP slice keeps from an evaluation at `p` that integrated `apexes`: the start
/// apex, then the first. The record may use the first only for the very start apex it was
/// integrated from (a continuation's last point `p_from + (p_to - p_from)` can differ from the
/// grid point's `p_to` in the last bit).
fn kept_apexes(p: &DVector<f64>, apexes: &[Apex<f64>]) -> Vec<f64> {
    let x0 = Apex::from_array([p[0], p[1], p[2], p[3], p[4]]);
    match apexes.get(1) {
        Some(a) => x0.to_array().into_iter().chain(a.to_array()).collect(),
        None => Vec::new(),
    }
}

impl Slice for SlipSlice {
    type Map = TargetMap;
    fn map(&self) -> &TargetMap {
        &self.map
    }
    fn parameters(&self, value: [f64; 2]) -> DVector<f64> {
        self.map
            .parameters_on(&self.apex(value), &self.ground(value))
    }
    fn reference(&self) -> (DVector<f64>, DVector<f64>) {
        (
            self.map.reference_parameters(),
            self.map.reference_unknowns.clone(),
        )
    }
    fn record(&self, value: [f64; 2], u: &DVector<f64>) -> Result<Record, (Boundary, String)> {
        let x0 = self.apex(value);
        let (_, apexes) = self
            .map
            .values_on(&self.map.slip.accuracy, &x0, u, &self.ground(value))
            .map_err(|e| self.classify(&e))?;
        self.record_at(u, apexes.get(1))
    }
    fn linearise_keeping(
        &self,
        p: &DVector<f64>,
        u: &DVector<f64>,
    ) -> Result<(Linearised, Vec<f64>), ModelError> {
        let (lin, apexes) = self.map.linearise_with_apexes(p, u)?;
        Ok((lin, kept_apexes(p, &apexes)))
    }
    fn residual_keeping(
        &self,
        p: &DVector<f64>,
        u: &DVector<f64>,
    ) -> Result<(DVector<f64>, Vec<f64>), ModelError> {
        let (f, apexes) = self.map.residual_with_apexes(p, u)?;
        Ok((f, kept_apexes(p, &apexes)))
    }
    fn record_kept(
        &self,
        value: [f64; 2],
        u: &DVector<f64>,
        kept: &[f64],
    ) -> Result<Record, (Boundary, String)> {
        // The real parts of the dual pass are the `f64` evaluation bit for bit (the model's
        // invariant), so the kept first apex is the one `record` would integrate again.
        let x0 = self.apex(value).to_array();
        let same_start = kept.len() == 10
            && kept[..5]
                .iter()
                .zip(&x0)
                .all(|(a, b)| a.to_bits() == b.to_bits());
        match <[f64; 5]>::try_from(&kept[kept.len().min(5)..]) {
            Ok(a) if same_start => self.record_at(u, Some(&Apex::from_array(a))),
            _ => self.record(value, u),
        }
    }
    fn periods(&self) -> Vec<Option<f64>> {
        let angles = self.map.chart == Chart::Angles;
        self.map
            .unknowns
            .iter()
            .map(|k| (angles && k.index < 2).then_some(std::f64::consts::TAU / k.scale))
            .collect()
    }
    fn classify(&self, e: &ModelError) -> (Boundary, String) {
        (
            Boundary::of_leave(&e.leave),
            format!("{} at step {}: {}", e.leave.code(), e.step, e.leave),
        )
    }
    fn search(
        &self,
        value: [f64; 2],
        known: &[DVector<f64>],
        starts: usize,
    ) -> (Vec<Sheeted>, u64) {
        let (found, evaluations) = solutions::search_at(
            &self.map_at(value),
            self.sheets(),
            &self.apex(value),
            known,
            starts,
        );
        if self.ground(value).is_empty() {
            return (found, evaluations as u64);
        }
        // On uneven ground a sheet is named by the straight path back to the reference on
        // flat ground (the search's own names take the path back at this ground).
        let found = found
            .into_iter()
            .map(|s| Sheeted {
                sheet: self.sheet(value, &s.u),
                u: s.u,
            })
            .collect();
        (found, evaluations as u64)
    }
    fn sheet(&self, value: [f64; 2], u: &DVector<f64>) -> Option<usize> {
        let apex = self.apex(value);
        if self.ground(value).is_empty() {
            return solutions::sheet_of(&self.map, self.sheets(), &apex, u);
        }
        // The straight path back in apex and ground together, to the reference apex on
        // flat ground, where the solution reached is named.
        let x_ref = self.map.reference_apexes[0];
        let p = self.parameters(value);
        let back = crate::deadbeat::law::solve_from(
            &self.map,
            &p,
            u,
            &x_ref,
            &crate::deadbeat::law::config(&self.map),
        )
        .ok()?;
        solutions::sheet_of(&self.map, self.sheets(), &x_ref, &back.unknowns)
    }
    fn quantities(&self, p: &DVector<f64>, u: &DVector<f64>) -> Vec<Quantity> {
        let slip = &self.map.slip;
        let (m, l, g) = (slip.params.mass(), slip.params.leg(), slip.params.gravity());
        let x0 = Apex::from_array([p[0], p[1], p[2], p[3], p[4]]);
        // At a solution the records can be taken; where not, there is nothing to read.
        let ground = &p.as_slice()[(5 + self.map.equations.len()).min(p.len())..];
        let Ok(records) = slip.records_on(self.map.chart, &x0, &self.map.step_controls(u), ground)
        else {
            return Vec::new();
        };
        let mut margins = crate::deadbeat::conditions::margins(&records, &slip.law, m, l, g);
        margins.extend(crate::deadbeat::conditions::stiffnesses(&records, m, l, g));
        // The integrator's bound on a step's positions, its speeds that over `sqrt(l / g)`
        // (`model::Accuracy`), its times those over `sqrt(g l)`; controls are exact.
        let tol = slip.accuracy.tolerance;
        let resolution = |unit: &str| match unit {
            "m" => tol,
            "m/s" => tol / (l / g).sqrt(),
            "s" => tol / (g * l).sqrt(),
            "m²/s²" => tol * g,
            _ => 0.0,
        };
        margins
            .into_iter()
            .map(|q: Margin| {
                let (boundary, limit) = limit_of(&q.name, l, g);
                Quantity {
                    resolution: resolution(&q.unit),
                    name: q.name,
                    boundary,
                    value: q.value,
                    limit,
                    unit: q.unit,
                    step: q.step,
                }
            })
            .collect()
    }
}

/// The class of an edge where the quantity `name` (a margin of condition 2, or a stiffness:
/// `deadbeat::conditions::margins`, `stiffnesses`) runs out, and the model's own limit for
/// it: the leg's collapse and an event's grazing rate as `model::stance` defines them, 0 for
/// the rest (a flight height or duration, an event rate the model requires positive, a
/// stiffness).
fn limit_of(name: &str, leg: f64, g: f64) -> (Boundary, f64) {
    use crate::model::stance::{COLLAPSE, GRAZING};
    match name {
        "leg length left at bottom" => (Boundary::LegCollapse, COLLAPSE * leg),
        "body height at bottom" => (Boundary::BodyReachesGround, 0.0),
        // The touchdown event's rate (`g t_td`, `model::step`).
        "touchdown descent speed" => (Boundary::EventCoincidence, GRAZING * (g * leg).sqrt()),
        n if n.starts_with("stiffness") => (Boundary::Domain, 0.0),
        _ => (Boundary::EventCoincidence, 0.0),
    }
}

// ---------------------------------------------------------------------------------------------
// The state file: checkpoints, shard results. Floats are stored as their bits so that a resumed
// or merged run continues from exactly the numbers it stopped at (JSON decimal round trips are
// not guaranteed bit-exact by serde_json without `float_roundtrip`).

/// What identifies a map: everything the result depends on except sharding and threads.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Identity {
    /// FNV-1a of the spec text, the problem, the slice, the grid and the stripes.
    pub fingerprint: String,
    pub problem: String,
    pub control_names: Vec<String>,
    /// Steps of controls per solution.
    pub steps: usize,
    /// The units of the two slice axes and of the controls where the model declares them (a
    /// declared model's); empty for the SLIP, whose names say their units.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub axis_units: Vec<String>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub control_units: Vec<String>,
}

#[derive(Serialize, Deserialize)]
struct AxisFile {
    name: String,
    index: usize,
    from: u64,
    to: u64,
}

#[derive(Serialize, Deserialize)]
struct FailureFile {
    direction: Option<usize>,
    boundary: Boundary,
    detail: String,
    reached: u64,
}

#[derive(Serialize, Deserialize)]
struct NodeFile {
    i: usize,
    j: usize,
    stripe: usize,
    u: Vec<u64>,
    tangent: [Vec<u64>; 2],
    sigma_min: u64,
    controls: Vec<u64>,
    one_step_distance: u64,
    failures: Vec<FailureFile>,
    sheet: Option<usize>,
}

#[derive(Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
enum SeedFile {
    Pending,
    Solved {
        i: usize,
        j: usize,
    },
    Failed {
        i: usize,
        j: usize,
        failure: FailureFile,
    },
}

#[derive(Serialize, Deserialize)]
struct StateFile {
    schema: u32,
    kind: String,
    identity: Identity,
    axes: [AxisFile; 2],
    nx: usize,
    ny: usize,
    stripes: usize,
    computed: Vec<usize>,
    seeds: BTreeMap<usize, SeedFile>,
    nodes: Vec<NodeFile>,
    frontier: Vec<usize>,
    stats: Stats,
    searched: bool,
    done: bool,
    /// CRC-32 of the rest (`checkpoint`), so a damaged file is refused.
    checksum: String,
}

/// Schema 2 added the checksum; 3 the sheets and the global search (a map of schema 2 was
/// explored by continuation alone: another map).
const STATE_SCHEMA: u32 = 3;
const STATE_KIND: &str = "slipc-domain-state";

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}
fn floats(v: &[u64]) -> Vec<f64> {
    v.iter().map(|&b| f64::from_bits(b)).collect()
}
fn failure_file(f: &Failure) -> FailureFile {
    FailureFile {
        direction: f.direction,
        boundary: f.boundary,
        detail: f.detail.clone(),
        reached: f.reached.to_bits(),
    }
}
fn failure_of(f: FailureFile) -> Failure {
    Failure {
        direction: f.direction,
        boundary: f.boundary,
        detail: f.detail,
        reached: f64::from_bits(f.reached),
    }
}

/// Serialize a state with its identity (bit-exact floats).
pub fn state_to_bytes(identity: &Identity, s: &State) -> Vec<u8> {
    let axis = |a: &Axis| AxisFile {
        name: a.name.clone(),
        index: a.index,
        from: a.from.to_bits(),
        to: a.to.to_bits(),
    };
    let mut file = StateFile {
        schema: STATE_SCHEMA,
        kind: STATE_KIND.into(),
        identity: identity.clone(),
        axes: [axis(&s.grid.axes[0]), axis(&s.grid.axes[1])],
        nx: s.grid.nx,
        ny: s.grid.ny,
        stripes: s.grid.stripes,
        computed: s.stripes.clone(),
        seeds: s
            .seeds
            .iter()
            .map(|(&k, sd)| {
                (
                    k,
                    match sd {
                        Seed::Pending => SeedFile::Pending,
                        Seed::Solved { i, j } => SeedFile::Solved { i: *i, j: *j },
                        Seed::Failed { i, j, failure } => SeedFile::Failed {
                            i: *i,
                            j: *j,
                            failure: failure_file(failure),
                        },
                    },
                )
            })
            .collect(),
        nodes: s
            .nodes
            .iter()
            .map(|n| NodeFile {
                i: n.i,
                j: n.j,
                stripe: n.stripe,
                u: bits(&n.u),
                tangent: [bits(&n.tangent[0]), bits(&n.tangent[1])],
                sigma_min: n.sigma_min.to_bits(),
                controls: bits(&n.controls),
                one_step_distance: n.one_step_distance.to_bits(),
                failures: n.failures.iter().map(failure_file).collect(),
                sheet: n.sheet,
            })
            .collect(),
        frontier: s.frontier.clone(),
        stats: s.stats,
        searched: s.searched,
        done: s.done,
        checksum: String::new(),
    };
    checkpoint::seal(&mut file);
    // Serializing plain structs of numbers and strings cannot fail.
    serde_json::to_vec(&file).unwrap_or_default()
}

/// Read a state file back.
pub fn state_from_bytes(bytes: &[u8]) -> Result<(Identity, State), DomainError> {
    let mut f: StateFile = serde_json::from_slice(bytes)
        .map_err(|e| DomainError::State(format!("not a slipc domain state file: {e}")))?;
    if f.schema != STATE_SCHEMA || f.kind != STATE_KIND {
        return Err(DomainError::State(format!(
            "unsupported state file (kind `{}`, schema {}; this slipc reads schema {STATE_SCHEMA})",
            f.kind, f.schema
        )));
    }
    checkpoint::verify(&mut f)?;
    let [a, b] = f.axes;
    let axis = |a: AxisFile| Axis {
        name: a.name,
        index: a.index,
        from: f64::from_bits(a.from),
        to: f64::from_bits(a.to),
    };
    let grid = Grid::new([axis(a), axis(b)], f.nx, f.ny, f.stripes)?;
    let n_nodes = f.nodes.len();
    let nodes: Vec<Node> = f
        .nodes
        .into_iter()
        .map(|n| Node {
            i: n.i,
            j: n.j,
            stripe: n.stripe,
            u: floats(&n.u),
            tangent: [floats(&n.tangent[0]), floats(&n.tangent[1])],
            sigma_min: f64::from_bits(n.sigma_min),
            controls: floats(&n.controls),
            one_step_distance: f64::from_bits(n.one_step_distance),
            failures: n.failures.into_iter().map(failure_of).collect(),
            sheet: n.sheet,
        })
        .collect();
    if nodes.iter().any(|n| n.i >= grid.nx || n.j >= grid.ny)
        || f.frontier.iter().any(|&k| k >= n_nodes)
    {
        return Err(DomainError::State("a point lies outside the grid".into()));
    }
    let seeds = f
        .seeds
        .into_iter()
        .map(|(k, s)| {
            (
                k,
                match s {
                    SeedFile::Pending => Seed::Pending,
                    SeedFile::Solved { i, j } => Seed::Solved { i, j },
                    SeedFile::Failed { i, j, failure } => Seed::Failed {
                        i,
                        j,
                        failure: failure_of(failure),
                    },
                },
            )
        })
        .collect();
    let state = State {
        grid,
        stripes: f.computed,
        seeds,
        nodes,
        frontier: f.frontier,
        stats: f.stats,
        searched: f.searched,
        done: f.done,
    };
    checkpoint::validate(&f.identity, &state)?;
    Ok((f.identity, state))
}

/// The stripes shard `i` of `n` computes: `i, i + n, i + 2n, …` (1-based `i`).
pub fn shard_stripes(stripes: usize, i: usize, n: usize) -> Result<Vec<usize>, DomainError> {
    if n < 1 || i < 1 || i > n {
        return Err(DomainError::Slice(format!(
            "shard {i}/{n}: need 1 <= i <= n"
        )));
    }
    if n > stripes {
        return Err(DomainError::Slice(format!(
            "{n} shards but only {stripes} stripes: use --stripes {n} (or more)"
        )));
    }
    Ok((i - 1..stripes).step_by(n).collect())
}

/// Combine finished shard states into the state of one run over all stripes.
pub fn merge(parts: Vec<(Identity, State)>) -> Result<(Identity, State), DomainError> {
    let mut it = parts.into_iter();
    let Some((identity, first)) = it.next() else {
        return Err(DomainError::Merge("no shard files".into()));
    };
    let grid = first.grid.clone();
    let mut all = vec![(identity.clone(), first)];
    all.extend(it);
    let mut seeds = BTreeMap::new();
    let mut nodes = Vec::new();
    let mut stats = Stats::default();
    for (k, (id, s)) in all.into_iter().enumerate() {
        if id != identity || s.grid != grid {
            return Err(DomainError::Merge(format!(
                "shard file {} is of another map (fingerprint {} vs {})",
                k + 1,
                id.fingerprint,
                identity.fingerprint
            )));
        }
        if !s.done {
            return Err(DomainError::Merge(format!(
                "shard file {} is not finished: run it again with --resume",
                k + 1
            )));
        }
        for (stripe, sd) in s.seeds {
            if seeds.insert(stripe, sd).is_some() {
                return Err(DomainError::Merge(format!(
                    "stripe {stripe} appears in more than one shard file"
                )));
            }
        }
        nodes.extend(s.nodes);
        stats.add(&s.stats);
        stats.levels = stats.levels.max(s.stats.levels);
    }
    let missing: Vec<String> = (0..grid.stripes)
        .filter(|k| !seeds.contains_key(k))
        .map(|k| k.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(DomainError::Merge(format!(
            "stripes {} are missing: merge every shard of the run",
            missing.join(", ")
        )));
    }
    // Within a point every solution comes from one stripe's exploration, in its order: a
    // stable sort by stripe reproduces the order of a single run's output.
    nodes.sort_by_key(|n| n.stripe);
    Ok((
        identity,
        State {
            stripes: (0..grid.stripes).collect(),
            grid,
            seeds,
            nodes,
            frontier: Vec::new(),
            stats,
            searched: true,
            done: true,
        },
    ))
}

/// FNV-1a, 64 bits, of some bytes, in hex: a stable fingerprint without a dependency.
pub fn fnv(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lower::pick_problem;

    fn slice(text: &str) -> SlipSlice {
        let spec = crate::check::check_source(text).expect("the spec checks");
        let problem = pick_problem(&spec, None).expect("a problem");
        let map = TargetMap::lower(&spec, problem).expect("it lowers");
        SlipSlice::new(map, [0, 2]).expect("x and y are apex components")
    }

    fn bits(m: &[f64]) -> Vec<u64> {
        m.iter().map(|v| v.to_bits()).collect()
    }

    /// The explorer's linearisation (which keeps the first apex for the record) is the target
    /// map's own, bit for bit, and so is the record made from what it kept: the domain maps
    /// may not depend on which of the two computed them. The target map's residual is its
    /// linearisation's `f`, bit for bit, too (the end of a solve is tested on it alone), and
    /// the kept residual keeps the same apexes.
    #[test]
    fn the_kept_linearisation_and_record_are_the_target_maps_bit_for_bit() {
        for text in [
            include_str!("../../specs/e1.slip"),
            include_str!("../../specs/g.slip"),
        ] {
            let s = slice(text);
            let (_, u_ref) = s.reference();
            let mut compared = 0;
            for (k, value) in [
                [0.0, 0.0],
                [0.3, -0.2],
                [-1.7, 0.9],
                [2.5, 2.5],
                [-4.0, 0.1],
            ]
            .into_iter()
            .enumerate()
            {
                let p = s.parameters(value);
                // Unknowns off the reference too, so every Jacobian entry is exercised.
                let u = u_ref.map(|v| v * (1.0 + 1e-3 * k as f64));
                let (Ok(lin), Ok((kept_lin, kept))) =
                    (s.map.linearise(&p, &u), s.linearise_keeping(&p, &u))
                else {
                    continue;
                };
                assert_eq!(bits(lin.f.as_slice()), bits(kept_lin.f.as_slice()));
                // The solver tests a continuation's last answer on `residual` alone.
                let f = s
                    .map
                    .residual(&p, &u)
                    .expect("the residual where the linearisation is");
                assert_eq!(bits(lin.f.as_slice()), bits(f.as_slice()));
                // The explorer's Newton tests an answer it predicts on the kept residual.
                let (kept_f, kept_by_value) = s
                    .residual_keeping(&p, &u)
                    .expect("the residual where the linearisation is");
                assert_eq!(bits(f.as_slice()), bits(kept_f.as_slice()));
                assert_eq!(bits(&kept), bits(&kept_by_value));
                assert_eq!(bits(lin.f_u.as_slice()), bits(kept_lin.f_u.as_slice()));
                assert_eq!(bits(lin.f_p.as_slice()), bits(kept_lin.f_p.as_slice()));
                assert_eq!(kept.len(), 10);
                let (a, b) = (s.record(value, &u), s.record_kept(value, &u, &kept));
                let (Ok(a), Ok(b)) = (a, b) else {
                    panic!("both records fail or neither");
                };
                assert_eq!(bits(&a.controls), bits(&b.controls));
                assert_eq!(a.one_step_distance.to_bits(), b.one_step_distance.to_bits());
                // What was kept at another start apex is not used for this one.
                let other = s.record_kept([value[0] + 0.25, value[1]], &u, &kept);
                let direct = s.record([value[0] + 0.25, value[1]], &u);
                assert_eq!(
                    other.map(|r| r.one_step_distance.to_bits()).ok(),
                    direct.map(|r| r.one_step_distance.to_bits()).ok()
                );
                compared += 1;
            }
            assert!(compared >= 3, "only {compared} points in the domain");
        }
    }
}
