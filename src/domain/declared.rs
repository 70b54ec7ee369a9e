//! The domain explorer's slice of a problem on a declared hybrid model (docs/models.md): a 2-D
//! slice of initial sections in the model's own coordinates (or of the ground heights of a
//! model that reads `ground`), explored by the same
//! [`explore`](super::explore()) as the SLIP's maps (continuation, folds followed, the global
//! search at the lattice, sheets named by the path back, edges where the model's margins run
//! out).
//!
//! Owns what the SLIP's adapter owns for its unknowns, for a declared model's: the search region
//! ([`REGION`]: every unknown within [`RADIUS`] of its reference value, in its scale) and the
//! seeded starts in it, the reference section's solutions that name the sheets, a solution's
//! sheet by its straight path back, and the declared margins as the quantities whose end names
//! an edge. It must not integrate (`hybrid`), build the map (`lower::declared`) or change how a
//! map is explored.

use std::sync::OnceLock;

use nalgebra::DVector;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardUniform};

use serde::Serialize;

use super::{Boundary, DomainError, Quantity, Record, Sheeted, Slice};
use crate::deadbeat::SolveFailure;
use crate::deadbeat::declared::{self as law, DeclaredSolution};
use crate::lower::declared::DeclaredMap;
use crate::model::{DeclaredExit, DomainError as ModelError, Leave};
use crate::solve::deflation::{self, DeflationConfig, DeflationStats, SolutionSpace};
use crate::solve::{Continuation, Linearised, ParametrisedMap, Segment};

/// How far from its reference value an unknown of the search may be, in its scale (the
/// reference value's magnitude for a control with a unit, so between 0 and twice it; radians
/// for an angle or another dimensionless control).
pub const RADIUS: f64 = 1.0;

/// The search region, in words.
pub const REGION: &str = "every free control within its reference value's magnitude of it (between 0 and twice a dimensional control's reference value; within 1 of a dimensionless one, radians for an angle)";

/// The seed of the starts: fixed, so the starts depend on the problem alone.
const SEED: u64 = 0x5eed_3001;

/// Seeded starts at the reference section, which name the sheets.
pub const REFERENCE_STARTS: usize = 32;

/// The search's evaluation budget per guess and start.
const EVALUATIONS_PER_GUESS: usize = 60;

/// Two solutions at the reference section closer than this (max-norm of the scaled unknowns)
/// are the same sheet.
const SAME_SHEET: f64 = 1e-6;

/// The declared unknowns as a [`SolutionSpace`]: the box [`RADIUS`] about the reference
/// unknowns, and the periods of the angles the model reads only through `sin`, `cos` and
/// `tan` ([`unknown_periods`]): the region is narrower than any period, but continuation
/// and fold following are not held to it, and a path that turns an azimuth by whole turns
/// must end at the solution it started from, not at a new one.
struct Region<'a> {
    reference: &'a DVector<f64>,
    periods: Vec<Option<f64>>,
}

impl<'a> Region<'a> {
    fn of(map: &'a DeclaredMap) -> Region<'a> {
        Region {
            reference: &map.reference_unknowns,
            periods: unknown_periods(map),
        }
    }
}

/// The period of each unknown in its scale (`Model::control_periods` over the unknown's
/// scale), where its control has one.
pub fn unknown_periods(map: &DeclaredMap) -> Vec<Option<f64>> {
    let periods = map.model().control_periods();
    map.unknowns
        .iter()
        .map(|u| periods.get(u.index).copied().flatten().map(|p| p / u.scale))
        .collect()
}

impl SolutionSpace for Region<'_> {
    fn periods(&self) -> Vec<Option<f64>> {
        self.periods.clone()
    }
    fn in_region(&self, u: &DVector<f64>) -> bool {
        u.iter()
            .zip(self.reference.iter())
            .all(|(a, r)| a.is_finite() && (a - r).abs() <= RADIUS)
    }
}

/// Draws per start: a draw where the map cannot be evaluated (the model leaves its domain at
/// parameters `p`) is drawn again, at most this many times.
const DRAWS: usize = 16;

/// `count` starts drawn uniformly in the search region where the map can be evaluated at `p`
/// (seeded: the same draws for every section; which are kept depends on the section alone).
fn starts(map: &DeclaredMap, p: &DVector<f64>, count: usize) -> Vec<DVector<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let r = &map.reference_unknowns;
    let mut out = Vec::with_capacity(count);
    for _ in 0..count {
        for _ in 0..DRAWS {
            let u = DVector::from_iterator(
                r.len(),
                r.iter().map(|&v| {
                    let s: f64 = StandardUniform.sample(&mut rng);
                    v + RADIUS * (2.0 * s - 1.0)
                }),
            );
            if map.residual(p, &u).is_ok() {
                out.push(u);
                break;
            }
        }
    }
    out
}

/// The solution `u_from` at `p_from` continued along the straight path to `p_to`, by the
/// problem's own continuation (as `slipc solve`).
fn continued(
    map: &DeclaredMap,
    p_from: &DVector<f64>,
    u_from: &DVector<f64>,
    p_to: &DVector<f64>,
) -> Option<DVector<f64>> {
    let path = Segment {
        from: p_from.clone(),
        to: p_to.clone(),
    };
    Continuation::new(law::config(map))
        .run_from(map, &path, u_from, None)
        .ok()
        .map(|done| done.u)
}

/// The deflation's settings for `guesses` guesses and starts.
fn deflation_config(map: &DeclaredMap, guesses: usize) -> DeflationConfig {
    DeflationConfig {
        newton: law::config(map).newton,
        max_evaluations: EVALUATIONS_PER_GUESS * guesses,
        ..DeflationConfig::default()
    }
}

/// The one-step distance `‖x_1 − x*_1‖` of the sections (units mixed, as in the paper).
fn one_step_distance(map: &DeclaredMap, first: &[f64]) -> f64 {
    first
        .iter()
        .zip(&map.reference_sections[1])
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// The sheets of a declared law: the reference controls first (sheet 1, the branch `slipc
/// solve` continues), then the reference section's other solutions in the region, from
/// deflation at [`REFERENCE_STARTS`] seeded starts, by one-step distance.
pub fn reference_sheets(map: &DeclaredMap) -> Vec<DVector<f64>> {
    let space = Region::of(map);
    let p = map.reference_parameters();
    let known = [map.reference_unknowns.clone()];
    let seeded = starts(map, &p, REFERENCE_STARTS);
    let cfg = deflation_config(map, known.len() + seeded.len());
    let (roots, _) = deflation::deflated_roots(map, &space, &p, &known, &seeded, &cfg);
    let x0 = &map.reference_sections[0];
    let others: Vec<(f64, DVector<f64>)> = roots
        .into_iter()
        .filter(|r| r.found_from != 0 || r.deflated)
        .map(|r| {
            let d = map
                .values_at(&map.accuracy, x0, &r.u)
                .ok()
                .and_then(|(_, s)| s.get(1).map(|a| one_step_distance(map, a)))
                .filter(|d| d.is_finite())
                .unwrap_or(f64::INFINITY);
            (d, r.u)
        })
        .collect();
    super::solutions::named_sheets(&map.reference_unknowns, others)
}

/// The sheet (1-based into `sheets`) of the solution `u` at parameters `p`: the reference
/// section's solution it continues to along the straight path back; `None` where the path
/// folds, leaves the model's domain or ends at none of them.
pub fn sheet_of(
    map: &DeclaredMap,
    sheets: &[DVector<f64>],
    p: &DVector<f64>,
    u: &DVector<f64>,
) -> Option<usize> {
    let p_ref = map.reference_parameters();
    let space = Region::of(map);
    let name = |v: &DVector<f64>| {
        sheets
            .iter()
            .position(|r| deflation::distance(&space, &[], v, r) <= SAME_SHEET)
            .map(|k| k + 1)
    };
    if *p == p_ref {
        return name(u);
    }
    continued(map, p, u, &p_ref).and_then(|v| name(&v))
}

/// Seeded starts of `solve --all` on a declared problem (`--starts`).
pub const ALL_STARTS: usize = 32;

/// One solution at the section `solve --all` asked for.
#[derive(Debug, Clone, Serialize)]
pub struct DeclaredFound {
    /// Whether this is the solution `slipc solve` returns: the branch continued along the
    /// straight path from the reference.
    pub straight: bool,
    /// What the search started from: `straight`, `sheet K` (the reference section's solution
    /// `K` continued here) or `start K`.
    pub found_by: String,
    /// The sheet ([`sheet_of`]); `None` where no path back ends on a reference solution.
    pub sheet: Option<usize>,
    #[serde(flatten)]
    pub solution: DeclaredSolution,
}

/// What the search did and where it looked.
#[derive(Debug, Clone, Serialize)]
pub struct DeclaredSearch {
    /// `deflation`.
    pub method: &'static str,
    /// [`REGION`].
    pub region: &'static str,
    /// Seeded starts drawn where the model takes the step (of those asked for).
    pub starts: usize,
    /// The reference section's solutions (the sheets) continued here.
    pub reference: usize,
    #[serde(flatten)]
    pub stats: DeflationStats,
}

/// Every solution found at one section.
#[derive(Debug, Clone, Serialize)]
pub struct DeclaredAll {
    /// The straight branch first (when it solved), then the others by one-step distance.
    pub solutions: Vec<DeclaredFound>,
    pub search: DeclaredSearch,
    /// Why the straight continuation failed, when it did.
    #[serde(skip)]
    pub straight_failure: Option<SolveFailure>,
}

/// Every solution of the declared law at the initial section `x0` that the search finds: the
/// straight path's (`slipc solve`'s), the reference section's other solutions (`sheets`, from
/// [`reference_sheets`]) continued along the same straight path, then deflation (Farrell,
/// Birkisson & Funke 2015) from `count` seeded starts in the region ([`REGION`]), the others
/// deflated. Each root is polished by Newton, re-checked at a finer accuracy
/// (`deadbeat::declared::finish`) and named by its sheet; two roots closer than 1e-6 in the
/// max-norm of the scaled unknowns are one.
pub fn all_solutions(
    map: &DeclaredMap,
    x0: &[f64],
    sheets: &[DVector<f64>],
    count: usize,
) -> DeclaredAll {
    let config = law::config(map);
    let p = map.parameters(x0);
    let p_ref = map.reference_parameters();
    let space = Region::of(map);
    let mut guesses = Vec::new();
    let mut labels: Vec<(String, Option<usize>)> = Vec::new();
    let straight = law::solve(map, x0, &config);
    let straight_failure = match &straight {
        Ok(s) => {
            guesses.push(s.unknowns.clone());
            labels.push(("straight".into(), Some(1)));
            None
        }
        Err(e) => Some(e.clone()),
    };
    for (k, r) in sheets.iter().enumerate().skip(1) {
        if let Some(u) = continued(map, &p_ref, r, &p) {
            guesses.push(u);
            labels.push((format!("sheet {}", k + 1), Some(k + 1)));
        }
    }
    let reference = guesses.len() - usize::from(straight_failure.is_none());
    let seeded = starts(map, &p, count);
    let cfg = deflation_config(map, guesses.len() + seeded.len());
    let (roots, stats) = deflation::deflated_roots(map, &space, &p, &guesses, &seeded, &cfg);
    let mut solutions: Vec<DeclaredFound> = roots
        .into_iter()
        .map(|r| {
            let (found_by, sheet) = match labels.get(r.found_from) {
                Some((label, sheet)) if !r.deflated => (label.clone(), *sheet),
                Some((label, _)) => (label.clone(), sheet_of(map, sheets, &p, &r.u)),
                None => (
                    format!("start {}", r.found_from - guesses.len() + 1),
                    sheet_of(map, sheets, &p, &r.u),
                ),
            };
            let straight = found_by == "straight" && !r.deflated;
            let solution = law::finish(map, x0, r.u, r.residual, Default::default());
            DeclaredFound {
                straight,
                found_by,
                sheet,
                solution,
            }
        })
        .collect();
    // The straight branch keeps its continuation's record: `slipc solve`'s answer, bit for bit.
    if let (Ok(s), Some(f)) = (straight, solutions.iter_mut().find(|f| f.straight)) {
        f.solution = s;
    }
    solutions.sort_by(|a, b| {
        b.straight.cmp(&a.straight).then(
            a.solution
                .one_step_distance
                .total_cmp(&b.solution.one_step_distance),
        )
    });
    DeclaredAll {
        solutions,
        search: DeclaredSearch {
            method: "deflation",
            region: REGION,
            starts: seeded.len(),
            reference,
            stats,
        },
        straight_failure,
    }
}

/// A declared problem's target map on a slice of initial sections and ground heights.
pub struct DeclaredSlice {
    pub map: DeclaredMap,
    /// The two axes: a section coordinate (its index among the model's coordinates) or the
    /// ground height of step `j` of the horizon (`n + j`, `n` the coordinates' number).
    axes: [usize; 2],
    sheets: OnceLock<Vec<DVector<f64>>>,
}

impl DeclaredSlice {
    /// The slice along `axes`: section coordinates `0..n` (indices into the model's
    /// coordinates) or the ground height of step `j` of the horizon, `n + j`, for a model
    /// that reads `ground`.
    pub fn new(map: DeclaredMap, axes: [usize; 2]) -> Result<DeclaredSlice, DomainError> {
        let n = map.reference_sections[0].len();
        if axes[0] == axes[1] {
            return Err(DomainError::Slice(
                "the slice needs two different section coordinates or ground heights".into(),
            ));
        }
        if let Some(&a) = axes.iter().find(|&&a| a >= n + map.horizon) {
            return Err(DomainError::Slice(format!(
                "ground[{}]: the problem `{}` has a horizon of {} step{}, ground[0] to ground[{}]",
                a - n,
                map.problem.name,
                map.horizon,
                if map.horizon == 1 { "" } else { "s" },
                map.horizon.saturating_sub(1)
            )));
        }
        let ground_axis = axes.iter().any(|&a| a >= n);
        if ground_axis && !map.model().reads_ground {
            return Err(DomainError::Slice(
                crate::lower::LowerError::GroundNotRead(map.model().name.clone()).to_string(),
            ));
        }
        // Paths across the slice move the ground from 0: `F_h` everywhere.
        let map = if ground_axis {
            map.with_moving_ground()
                .map_err(|e| DomainError::Slice(e.to_string()))?
        } else {
            map
        };
        if map.equations.len() != map.dim() {
            return Err(DomainError::Slice(format!(
                "the problem is not square ({} equations, {} unknowns): condition 1 fails",
                map.equations.len(),
                map.dim()
            )));
        }
        Ok(DeclaredSlice {
            map,
            axes,
            sheets: OnceLock::new(),
        })
    }

    /// The reference section's solutions that name the sheets ([`reference_sheets`]).
    pub fn sheets(&self) -> &[DVector<f64>] {
        self.sheets.get_or_init(|| reference_sheets(&self.map))
    }

    /// The initial section at slice value `value` (deltas from the reference's; a ground
    /// axis moves none of its coordinates).
    pub fn section(&self, value: [f64; 2]) -> Vec<f64> {
        let mut x = self.map.reference_sections[0].clone();
        for (k, &a) in self.axes.iter().enumerate() {
            if let Some(c) = x.get_mut(a) {
                *c += value[k];
            }
        }
        x
    }

    /// The ground heights at slice value `value`: each ground axis sets its step's height,
    /// and a later step keeps the height of the step before it (the steps before the first
    /// on flat ground); the map's own without a ground axis.
    pub fn ground(&self, value: [f64; 2]) -> Vec<f64> {
        let n = self.map.reference_sections[0].len();
        if self.axes.iter().all(|&a| a < n) {
            return self.map.ground().to_vec();
        }
        let mut named = vec![None; self.map.horizon];
        for (k, &a) in self.axes.iter().enumerate() {
            if let Some(slot) = a.checked_sub(n).and_then(|j| named.get_mut(j)) {
                *slot = Some(value[k]);
            }
        }
        crate::model::map::held(named)
    }
}

impl Slice for DeclaredSlice {
    type Map = DeclaredMap;
    fn map(&self) -> &DeclaredMap {
        &self.map
    }
    fn periods(&self) -> Vec<Option<f64>> {
        unknown_periods(&self.map)
    }
    fn parameters(&self, value: [f64; 2]) -> DVector<f64> {
        self.map
            .parameters_on(&self.section(value), &self.ground(value))
    }
    fn reference(&self) -> (DVector<f64>, DVector<f64>) {
        (
            self.map.reference_parameters(),
            self.map.reference_unknowns.clone(),
        )
    }
    fn record(&self, value: [f64; 2], u: &DVector<f64>) -> Result<Record, (Boundary, String)> {
        let x0 = self.section(value);
        let (_, sections) = self
            .map
            .values_on(&self.map.accuracy, &x0, u, &self.ground(value))
            .map_err(|e| self.classify(&e))?;
        let d = sections
            .get(1)
            .map(|a| one_step_distance(&self.map, a))
            .filter(|d| d.is_finite())
            .ok_or((Boundary::Domain, "no first section".to_string()))?;
        Ok(Record {
            controls: self.map.step_controls(u).concat(),
            one_step_distance: d,
        })
    }
    fn linearise_keeping(
        &self,
        p: &DVector<f64>,
        u: &DVector<f64>,
    ) -> Result<(Linearised, Vec<f64>), ModelError> {
        self.map.linearise(p, u).map(|l| (l, Vec::new()))
    }
    fn classify(&self, e: &ModelError) -> (Boundary, String) {
        let boundary = match &e.leave {
            Leave::Declared(d) => match **d {
                DeclaredExit::EventsCoincide { .. } | DeclaredExit::Grazing { .. } => {
                    Boundary::EventCoincidence
                }
                DeclaredExit::Inaccurate { .. } => Boundary::Inaccurate,
                _ => Boundary::Domain,
            },
            other => Boundary::of_leave(other),
        };
        (
            boundary,
            format!("{} at step {}: {}", e.leave.code(), e.step, e.leave),
        )
    }
    fn quantities(&self, p: &DVector<f64>, u: &DVector<f64>) -> Vec<Quantity> {
        let n = self.map.reference_sections[0].len();
        let x0 = &p.as_slice()[..n.min(p.len())];
        // `p = (x_0, f*, h)`: the heights after the targets.
        let ground = &p.as_slice()[(n + self.map.equations.len()).min(p.len())..];
        let cs = self.map.step_controls(u);
        let Ok(sections) = self.map.sections_on(&self.map.accuracy, x0, &cs, ground) else {
            return Vec::new();
        };
        let Ok(margins) = law::margins_on(&self.map, &sections, &cs, ground) else {
            return Vec::new();
        };
        // A margin is the model's own quantity that must stay positive: its end is an exit
        // from the model's domain, named by the margin. Positions are resolved to the
        // integrator's tolerance; other units are not claimed.
        let tol = self.map.accuracy.tolerance;
        margins
            .into_iter()
            .map(|q| Quantity {
                resolution: if q.unit == "m" { tol } else { 0.0 },
                name: q.name,
                boundary: Boundary::Domain,
                value: q.value,
                limit: 0.0,
                unit: q.unit,
                step: q.step,
            })
            .collect()
    }
    fn search(&self, value: [f64; 2], known: &[DVector<f64>], count: usize) -> (Vec<Sheeted>, u64) {
        let map = &self.map;
        let space = Region::of(map);
        let p = self.parameters(value);
        let p_ref = map.reference_parameters();
        let mut guesses: Vec<DVector<f64>> = known.to_vec();
        let mut guess_sheet: Vec<Option<usize>> = vec![None; known.len()];
        for (k, r) in self.sheets().iter().enumerate() {
            if let Some(u) = continued(map, &p_ref, r, &p) {
                guesses.push(u);
                guess_sheet.push(Some(k + 1));
            }
        }
        let seeded = starts(map, &p, count);
        let cfg = deflation_config(map, guesses.len() + seeded.len());
        let (roots, stats) = deflation::deflated_roots(map, &space, &p, &guesses, &seeded, &cfg);
        let found = roots
            .into_iter()
            .filter(|r| r.found_from >= known.len() || r.deflated)
            .map(|r| {
                let sheet = match guess_sheet.get(r.found_from) {
                    Some(Some(k)) if !r.deflated => Some(*k),
                    _ => sheet_of(map, self.sheets(), &p, &r.u),
                };
                Sheeted { u: r.u, sheet }
            })
            .collect();
        (found, stats.evaluations as u64)
    }
    fn sheet(&self, value: [f64; 2], u: &DVector<f64>) -> Option<usize> {
        sheet_of(&self.map, self.sheets(), &self.parameters(value), u)
    }
}
