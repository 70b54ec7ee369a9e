//! The exploration of §3.4, generic over a [`Slice`]: breadth-first continuation over the grid
//! from a seed continued from the reference, in the four directions (±each axis) from every
//! solved point, until every direction from every solution has been followed to failure; then
//! the slice's global search ([`Slice::search`]) at a lattice of the grid, whose new solutions
//! are continued in turn; then every solution's sheet named ([`Slice::sheet`], by neighbours
//! along the path back to the reference where that is safe). A direction that fails other than
//! at a fold the singular value shows (Newton stops converging, or only a trial point past the
//! last solution left the model's domain) is followed by pseudo-arclength continuation to where
//! the branch ends: a fold where the arc turns back, else, where the arc's steps fall below
//! `arc_min`, on in shorter steps until one of the model's quantities ([`Slice::quantities`])
//! or the smallest singular value of `F_u` reaches its limit, which names the edge at the
//! place it does.
//!
//! Owns the neighbour step (tangent predictor, Newton, branch guard, halving), the level-by-level
//! schedule that makes results independent of thread scheduling, the matching of solutions
//! reached by different paths, the lattice, the naming of sheets, and the resumable state. It must not know the SLIP (the adapter in
//! `mod.rs` does) and does no IO: checkpoints leave through the `observe` callback.

use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{Boundary, DomainError, ExploreConfig, Failure, Grid, Slice};
use crate::solve::newton::max_norm;
use crate::solve::{Linearised, ParametrisedMap, sigma_min};

/// The four directions, in the order they are followed and reported.
pub const DIRECTIONS: [(i64, i64, &str); 4] =
    [(1, 0, "+a"), (-1, 0, "-a"), (0, 1, "+b"), (0, -1, "-b")];

/// One solution at one grid point: a node of the exploration.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    pub i: usize,
    pub j: usize,
    /// The stripe this point belongs to.
    pub stripe: usize,
    /// Scaled unknowns.
    pub u: Vec<f64>,
    /// `du/da` and `du/db` along the slice axes (tangent predictors to the neighbours).
    pub tangent: [Vec<f64>; 2],
    /// Smallest singular value of `F_u` here (fold test of failures from this node).
    pub sigma_min: f64,
    pub controls: Vec<f64>,
    pub one_step_distance: f64,
    /// Directions from this solution that failed, by index into [`DIRECTIONS`].
    pub failures: Vec<Failure>,
    /// The sheet ([`Slice::sheet`]): 1 for the reference's own, 2 and on the reference
    /// point's other solutions, `None` unnamed; set where the solution is known to continue
    /// from a reference solution along the straight path (the seed, the global search's
    /// continued guesses), else by `name_sheets` once the map is explored.
    pub sheet: Option<usize>,
}

/// Work counters (integers: identical on every schedule).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Stats {
    /// Continuations run from a solved point to a neighbour (or from the reference to a seed).
    pub continuations: u64,
    /// Neighbour steps settled by the tangent predictor alone (an existing solution within the
    /// guard of the prediction: the same branch, no evaluation needed).
    pub joined: u64,
    pub newton_iterations: u64,
    /// Linearisations (value and Jacobian) of the map.
    pub evaluations: u64,
    /// Residuals (values alone): Newton's answers tested where it predicted convergence.
    #[serde(default)]
    pub residuals: u64,
    /// Substeps accepted and rejected inside continuations.
    pub accepted: u64,
    pub rejected: u64,
    pub levels: u64,
    /// Folds followed around by pseudo-arclength, and the linearisations that took.
    pub folds_followed: u64,
    pub arc_evaluations: u64,
    /// Nodes of the global search's lattice searched, the map evaluations that took and the
    /// solutions it added.
    #[serde(default)]
    pub searched: u64,
    #[serde(default)]
    pub search_evaluations: u64,
    #[serde(default)]
    pub search_found: u64,
    /// Solutions whose sheet was named by following their own path back to the reference.
    #[serde(default)]
    pub sheets_followed: u64,
}

impl Stats {
    /// Add another run's counters (all but `levels`, which the schedule sets).
    pub(super) fn add(&mut self, o: &Stats) {
        self.continuations += o.continuations;
        self.joined += o.joined;
        self.newton_iterations += o.newton_iterations;
        self.evaluations += o.evaluations;
        self.residuals += o.residuals;
        self.accepted += o.accepted;
        self.rejected += o.rejected;
        self.folds_followed += o.folds_followed;
        self.arc_evaluations += o.arc_evaluations;
        self.searched += o.searched;
        self.search_evaluations += o.search_evaluations;
        self.sheets_followed += o.sheets_followed;
        self.search_found += o.search_found;
    }
}

/// How a stripe's seed went.
#[derive(Debug, Clone, PartialEq)]
pub enum Seed {
    /// Not yet computed.
    Pending,
    /// The seed grid point `(i, j)`, solved.
    Solved { i: usize, j: usize },
    /// The continuation from the reference to the seed point `(i, j)` failed.
    Failed {
        i: usize,
        j: usize,
        failure: Failure,
    },
}

/// The resumable state of an exploration: everything the rest of the run depends on.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    pub grid: Grid,
    /// Which stripes this run computes (all of them without sharding).
    pub stripes: Vec<usize>,
    pub seeds: BTreeMap<usize, Seed>,
    /// All nodes, in creation order.
    pub nodes: Vec<Node>,
    /// Nodes created by the last level, still to be explored.
    pub frontier: Vec<usize>,
    pub stats: Stats,
    /// Whether the global search has run (it runs once, when continuation has run out).
    pub searched: bool,
    pub done: bool,
}

impl State {
    pub fn new(grid: Grid, stripes: Vec<usize>) -> State {
        State {
            seeds: stripes.iter().map(|&s| (s, Seed::Pending)).collect(),
            grid,
            stripes,
            nodes: Vec::new(),
            frontier: Vec::new(),
            stats: Stats::default(),
            searched: false,
            done: false,
        }
    }
}

/// Why an exploration returned before the end.
#[derive(Debug)]
pub enum Halt {
    /// The test hook (`ExploreConfig::stop_after`) stopped the run at a level boundary.
    Stopped,
    Error(DomainError),
}

/// What every step of one exploration shares.
pub(crate) struct Ctx<'a, S: Slice> {
    pub slice: &'a S,
    pub grid: &'a Grid,
    pub cfg: &'a ExploreConfig,
    /// Smallest singular value of `F_u` at the reference: the scale of the fold test.
    pub ref_sigma: f64,
    /// Period of each unknown, if any.
    pub periods: Vec<Option<f64>>,
    /// The grid's coordinates along each axis, `grid.value` computed once (it snaps each
    /// through a decimal string).
    pub coordinates: [Vec<f64>; 2],
}

impl<S: Slice> Ctx<'_, S> {
    /// `grid.value(i, j)`, from the table.
    pub(super) fn value(&self, i: usize, j: usize) -> [f64; 2] {
        [self.coordinates[0][i], self.coordinates[1][j]]
    }
}

/// A solved point on the way: unknowns and, once computed, the linearisation there.
struct Point {
    p: DVector<f64>,
    u: DVector<f64>,
    lin: Option<Linearised>,
}

/// The result of one continuation between two parameter points.
struct Reached {
    u: DVector<f64>,
    lin: Linearised,
    /// What the slice kept from the linearisation for the record ([`Slice::record_kept`]).
    kept: Vec<f64>,
}

struct Stopped {
    reached: f64,
    boundary: Boundary,
    detail: String,
    /// Whether no model exit and no singular value named the edge: Newton merely stopped
    /// converging (what runs out there is read at the branch's end, `branch_end`).
    unexplained: bool,
    /// Whether the edge was named by a model exit that a trial point met, beyond the last
    /// solution: what lies past a step too long, not necessarily where the branch ends.
    trial: bool,
    /// With `trial`, the last solution `(p, u)` (at `reached`), where the arc that follows the
    /// branch to its end starts.
    last: Option<(DVector<f64>, DVector<f64>)>,
}

enum NewtonStop<E> {
    Domain(E),
    Singular,
    NoConvergence,
}

/// The residual quadratic convergence predicts after the last residual `last`, from the one
/// `before` it: `r_{k+1} = K r_k²` with `K = r_k / r_{k-1}²`; after the first iteration, with
/// no `before`, `K = 1`.
fn quadratic_guess(last: f64, before: Option<f64>) -> f64 {
    match before {
        Some(before) => last * (last / before) * (last / before),
        None => last * last,
    }
}

/// Newton at fixed `p` that hands back a linearisation for the next tangents, with what the
/// slice kept for the record. Where quadratic convergence predicts that the next iterate meets
/// the tolerance (`r_{k+1} ≈ r_k (r_k / r_{k-1})²`, as `Newton::solve_answer_only`), that
/// iterate is tested on its residual alone, a quarter of a linearisation, and the
/// linearisation handed back is the last iterate's, one Newton step before the answer: the
/// tangents and the fold test it makes are off by that step (about 1e-5 relative where the
/// guess is taken), which a predictor and a threshold do not feel. The iterates and the answer
/// are those of plain Newton bit for bit (the map's `residual` is its `linearise`'s `f`).
fn newton<S: Slice>(
    slice: &S,
    p: &DVector<f64>,
    u0: DVector<f64>,
    cfg: &ExploreConfig,
    stats: &mut Stats,
) -> Result<Reached, NewtonStop<<S::Map as ParametrisedMap>::Error>> {
    let mut u = u0;
    let mut first = None;
    let mut previous: Option<f64> = None;
    let mut iteration = 0;
    // The last iterate's linearisation and the residual before it, for the guess.
    let mut held: Option<(Linearised, Option<f64>)> = None;
    loop {
        if let Some((lin, before)) = held.take() {
            let last = max_norm(&lin.f);
            let predicted = quadratic_guess(last, before);
            if predicted <= cfg.tolerance {
                stats.residuals += 1;
                if let Ok((f, kept)) = slice.residual_keeping(p, &u)
                    && max_norm(&f) <= cfg.tolerance
                {
                    stats.newton_iterations += iteration as u64;
                    return Ok(Reached { u, lin, kept });
                }
                // Not converged after all (or outside the domain): on as without the guess.
            }
        }
        stats.evaluations += 1;
        let (lin, kept) = slice.linearise_keeping(p, &u).map_err(NewtonStop::Domain)?;
        let r = max_norm(&lin.f);
        if r <= cfg.tolerance {
            stats.newton_iterations += iteration as u64;
            return Ok(Reached { u, lin, kept });
        }
        let r0 = *first.get_or_insert(r);
        // From a tangent prediction Newton converges fast or not at all: a residual that
        // stops falling means a halved step will do better.
        let stalled = previous.is_some_and(|q| !(r < q));
        let before = previous.replace(r);
        if iteration >= cfg.max_iterations || stalled || !(r <= 1e6 * r0.max(cfg.tolerance)) {
            stats.newton_iterations += iteration as u64;
            return Err(NewtonStop::NoConvergence);
        }
        let step = match lin.f_u.clone().lu().solve(&lin.f) {
            Some(s) if s.iter().all(|v| v.is_finite()) => s,
            _ => {
                stats.newton_iterations += iteration as u64;
                return Err(NewtonStop::Singular);
            }
        };
        u -= step;
        iteration += 1;
        held = Some((lin, before));
    }
}

/// `du` for a parameter change `dp` at a linearisation: `F_u du = -F_p dp`.
fn tangent(lin: &Linearised, dp: &DVector<f64>) -> Option<DVector<f64>> {
    let rhs = -(&lin.f_p * dp);
    lin.f_u
        .clone()
        .lu()
        .solve(&rhs)
        .filter(|t| t.iter().all(|v| v.is_finite()))
}

/// Continue from `start` (with the tangent's predictor `first_du` for the whole step, when
/// known, and a sharper one `whole` for it, as [`leapfrog`]'s) to
/// `p_to`: §2.5's rule on a short path: halve on failure, grow after quick convergence, reject
/// a corrector that strays from the prediction (another branch).
fn continue_to<S: Slice>(
    ctx: &Ctx<S>,
    start: Point,
    start_sigma: f64,
    first_du: Option<&DVector<f64>>,
    whole: Option<&DVector<f64>>,
    p_to: &DVector<f64>,
    stats: &mut Stats,
) -> Result<Reached, Stopped> {
    let (slice, cfg) = (ctx.slice, ctx.cfg);
    let map = slice.map();
    stats.continuations += 1;
    let p_from = start.p.clone();
    let total = p_to - &p_from;
    let mut cur = start;
    // The smallest singular value at `cur`, for a failure's verdict only: known at the start,
    // taken from `cur.lin` (which every later `cur` carries) when a failure needs it.
    let mut cur_sigma = Some(start_sigma);
    let mut s = 0.0;
    let mut ds = 1.0;
    let mut last: Option<NewtonStop<<S::Map as ParametrisedMap>::Error>> = None;
    let mut at_start = true;
    let mut tries = 0;
    loop {
        tries += 1;
        if ds < cfg.min_fraction || tries > cfg.max_substeps {
            let cur_sigma = cur_sigma
                .or_else(|| cur.lin.as_ref().map(|l| sigma_min(&l.f_u)))
                .unwrap_or(0.0);
            let relative = cur_sigma / ctx.ref_sigma;
            let (boundary, detail, unexplained, trial) = match last {
                _ if relative < cfg.fold_drop => (
                    Boundary::Fold,
                    format!(
                        "smallest singular value of F_u {cur_sigma:.3e} ({relative:.2e} of the reference's)"
                    ),
                    false,
                    false,
                ),
                Some(NewtonStop::Domain(e)) => {
                    let (b, d) = slice.classify(&e);
                    (b, d, false, true)
                }
                Some(NewtonStop::Singular) => {
                    (Boundary::Fold, "singular F_u".to_string(), false, false)
                }
                // What runs out there is read at the end of the branch, which the arc in
                // `run_group` follows.
                _ => (
                    Boundary::NoConvergence,
                    "Newton did not converge".to_string(),
                    true,
                    false,
                ),
            };
            return Err(Stopped {
                reached: s,
                boundary,
                detail,
                unexplained,
                trial,
                last: trial.then(|| (cur.p.clone(), cur.u.clone())),
            });
        }
        let s_next = (s + ds).min(1.0);
        let h = s_next - s;
        let p_next = &p_from + &total * s_next;
        let du = match (at_start, whole, first_du) {
            (true, Some(w), _) if h == 1.0 => w.clone(),
            (true, _, Some(t)) => t * h,
            _ => {
                let lin = match cur.lin.take() {
                    Some(l) => l,
                    // The start came without its linearisation: compute it once.
                    None => {
                        stats.evaluations += 1;
                        match map.linearise(&cur.p, &cur.u) {
                            Ok(l) => l,
                            Err(e) => {
                                let (boundary, detail) = slice.classify(&e);
                                return Err(Stopped {
                                    reached: s,
                                    boundary,
                                    detail,
                                    unexplained: false,
                                    trial: false,
                                    last: None,
                                });
                            }
                        }
                    }
                };
                let t = tangent(&lin, &(&total * h));
                cur.lin = Some(lin);
                match t {
                    Some(t) => t,
                    None => {
                        return Err(Stopped {
                            reached: s,
                            boundary: Boundary::Fold,
                            detail: "singular F_u: no tangent".into(),
                            unexplained: false,
                            trial: false,
                            last: None,
                        });
                    }
                }
            }
        };
        let predicted = &cur.u + &du;
        match newton(slice, &p_next, predicted.clone(), cfg, stats) {
            Ok(r) => {
                let strayed = (&r.u - &predicted).norm();
                if strayed > cfg.guard * du.norm() + cfg.guard_floor {
                    stats.rejected += 1;
                    last = Some(NewtonStop::NoConvergence);
                    ds = h / 2.0;
                    continue;
                }
                stats.accepted += 1;
                s = s_next;
                if s >= 1.0 {
                    return Ok(r);
                }
                cur_sigma = None;
                cur = Point {
                    p: p_next,
                    u: r.u,
                    lin: Some(r.lin),
                };
                at_start = false;
                ds = h * cfg.growth;
                last = None;
            }
            Err(e) => {
                stats.rejected += 1;
                // A model exit met on the way keeps naming the edge when shorter steps then
                // merely fail to converge: it says what lies beyond (a collapsing leg at G's
                // retarded end), where "no convergence" says nothing.
                if !(matches!(e, NewtonStop::NoConvergence)
                    && matches!(last, Some(NewtonStop::Domain(_))))
                {
                    last = Some(e);
                }
                ds = h / 2.0;
            }
        }
    }
}

/// What reaches its limit first beyond the arc's last solutions `end` (oldest first): one of
/// the slice's model quantities ([`Slice::quantities`]) or the smallest singular value of
/// `F_u` (a fold: its limit is 0), each extrapolated along the secant through the last two
/// solutions ([`super::reaches`]) against the place `l` along the step. In `l` because the
/// quantities that end a branch are regular in the parameters where the unknowns are not (at
/// the apex meeting touchdown the flight height is linear in the apex, the controls move like
/// its square root). With the detail that names it, how much further in `l` it reaches its
/// limit, and how much further in arclength (the secant's, for the end phase's steps).
fn nearest_limit(end: &[ArcPoint], ref_sigma: f64, resolved: bool) -> Option<Limit> {
    let [.., a, b] = end else {
        return None;
    };
    let per_l = (b.arclength - a.arclength) / (b.l - a.l);
    if !(per_l > 0.0 && per_l.is_finite()) {
        return None;
    }
    let along = |value: &dyn Fn(&ArcPoint) -> Option<f64>, limit: f64| {
        let values: Vec<(f64, f64)> = [a, b]
            .iter()
            .map(|p| value(p).map(|v| (p.l, v)))
            .collect::<Option<_>>()?;
        super::reaches(&values, limit)
    };
    let fold = along(&|p| Some(p.sigma_min), 0.0).map(|beyond| Limit {
        boundary: Boundary::Fold,
        detail: format!(
            "the smallest singular value of F_u reaches 0 {beyond:.2e} of the step further ({:.3e} at the last solution, {:.2e} of the reference's)",
            b.sigma_min,
            b.sigma_min / ref_sigma
        ),
        beyond,
        arc: beyond * per_l,
    });
    let model = b.quantities.iter().filter_map(|q| {
        let value = |p: &ArcPoint| {
            p.quantities
                .iter()
                .find(|x| x.name == q.name)
                .map(|x| x.value)
        };
        // Within the model's resolution of its limit, it is there (`resolved`).
        let beyond = if resolved && q.value - q.limit <= q.resolution {
            0.0
        } else {
            along(&value, q.limit)?
        };
        Some(Limit {
            boundary: q.boundary,
            detail: format!(
                "the {} reaches {:.3e} {unit}, the model's limit, {beyond:.2e} of the step further ({:.4e} {unit} at the last solution, step {}; the model resolves {:.1e} {unit})",
                q.name,
                q.limit,
                q.value,
                q.step,
                q.resolution,
                unit = q.unit
            ),
            beyond,
            arc: beyond * per_l,
        })
    });
    fold.into_iter()
        .chain(model)
        .min_by(|x, y| x.beyond.total_cmp(&y.beyond))
}

/// A quantity's limit beyond the end of an arc ([`nearest_limit`]).
#[derive(Debug, Clone)]
struct Limit {
    boundary: Boundary,
    detail: String,
    /// How much further, in the place `l` along the step (fractions of the step).
    beyond: f64,
    /// The same in the arc's arclength.
    arc: f64,
}

/// What runs out where an arc that neither turned nor reached its target ends (`end`, its last
/// solutions before it gave up): [`nearest_limit`], when that reaches its limit within
/// [`END_REACHED`] of the step beyond the arc's last solution, with the place `l` along the
/// step where it does. `None` where nothing reaches its limit there.
fn branch_end(end: &[ArcPoint], ref_sigma: f64) -> Option<(Boundary, String, f64)> {
    let last = end.last()?;
    let c = nearest_limit(end, ref_sigma, true)?;
    let place = (last.l + c.beyond).min(1.0);
    if c.beyond <= END_REACHED {
        Some((c.boundary, c.detail, place))
    } else if c.beyond <= END_NEAR {
        Some((
            c.boundary,
            format!(
                "{}: extrapolated, Newton converges no closer to it than the arc's last solution",
                c.detail
            ),
            place,
        ))
    } else {
        None
    }
}

/// A quantity has reached its limit at the end of a branch when its extrapolation reaches it
/// within this fraction of the step (a grid spacing) beyond the arc's last solution.
const END_REACHED: f64 = 1e-5;

/// Where the end phase cannot follow the branch that far (Newton stops converging: E1's far
/// sheets meet touchdown with flight heights of 1e-10 to 2e-9 m at the last solutions, where
/// the touchdown time's sensitivity to them grows as their inverse square root), the
/// quantity that extrapolates to its limit within this fraction of the step still names the
/// edge, at that place, and the detail says it was extrapolated.
const END_NEAR: f64 = 1e-2;

/// The least arc step of the end phase ([`turn_fold`] with `follow_end`), which follows a
/// branch past where the arc's own `arc_min` gave up, towards the limit a quantity is
/// approaching, and the most steps it takes.
const END_MIN: f64 = 1e-7;
const END_STEPS: usize = 30;

/// How many of an arc's last solutions before it turns are kept ([`ArcPoint`]): the secant
/// through the last two extrapolates what runs out there ([`super::reaches`]).
const END_POINTS: usize = 3;

/// A solution the arc reached before turning: its place `l` along the step, unknowns, the
/// arc's length to it, the smallest singular value of `F_u` there (one Newton step before, as
/// the tangent's linearisation), and the model's quantities there ([`Slice::quantities`],
/// taken once the arc follows the branch's end).
#[derive(Debug, Clone)]
struct ArcPoint {
    l: f64,
    u: DVector<f64>,
    arclength: f64,
    sigma_min: f64,
    quantities: Vec<super::Quantity>,
}

/// Pseudo-arclength continuation of `G(u, l) = F(p_s + l (p_t - p_s), u)` from the solution
/// `(u_s, 0)` with `l` increasing, around a fold, until `l` comes back to 0 (a solution on the
/// other sheet at the source: `Some((false, …))`) or reaches 1 (`Some((true, …))`). `None` when
/// it returns to the start's own solution or gets lost.
/// `turn` is set to the largest `l` the arc reached once it has turned back (the fold's place
/// along the step, as a fraction of it), whether or not a solution is found after; `end` to
/// the last solutions the arc reached before turning, oldest first (where the branch runs out
/// when the arc neither turns nor reaches `l = 1`). A corrector further from its prediction than
/// the arc step itself is another branch: the step is halved, as `continue_to` does. With
/// `follow_end`, an arc whose steps fall below `arc_min` before it turns goes on in the end
/// phase: steps down to [`END_MIN`], never past half the way to the limit [`nearest_limit`]
/// predicts, at most [`END_STEPS`] more, until that limit is within [`END_REACHED`].
#[allow(clippy::too_many_arguments)]
fn turn_fold<S: Slice>(
    ctx: &Ctx<S>,
    p_s: &DVector<f64>,
    u_s: &DVector<f64>,
    p_t: &DVector<f64>,
    stats: &mut Stats,
    turn: &mut Option<f64>,
    end: &mut Vec<ArcPoint>,
    follow_end: bool,
) -> Option<(bool, Reached)> {
    let (map, cfg) = (ctx.slice.map(), ctx.cfg);
    let n = u_s.len();
    let dp = p_t - p_s;
    let at = |l: f64| p_s + &dp * l;
    // The extended Jacobian [G_u G_l; t^T] and the tangent from it.
    let extended = |lin: &Linearised, t: &DVector<f64>| {
        let g_l = &lin.f_p * &dp;
        let mut m = DMatrix::zeros(n + 1, n + 1);
        m.view_mut((0, 0), (n, n)).copy_from(&lin.f_u);
        m.view_mut((0, n), (n, 1)).copy_from(&g_l);
        for k in 0..=n {
            m[(n, k)] = t[k];
        }
        m
    };
    let next_tangent = |lin: &Linearised, t: &DVector<f64>| {
        let mut rhs = DVector::zeros(n + 1);
        rhs[n] = 1.0;
        extended(lin, t)
            .lu()
            .solve(&rhs)
            .map(|v| v.normalize())
            .filter(|v| v.iter().all(|x| x.is_finite()))
    };
    stats.evaluations += 1;
    let lin0 = map.linearise(p_s, u_s).ok()?;
    let mut e = DVector::zeros(n + 1);
    e[n] = 1.0;
    let mut t = next_tangent(&lin0, &e)?;
    let mut w = u_s.clone().insert_row(n, 0.0);
    let mut ds = cfg.arc_first;
    let mut turned = false;
    let mut farthest = 0.0f64;
    let mut arclength = 0.0;
    // The end phase: the arc's steps fell below `arc_min` before it turned, and a quantity
    // approaches its limit; it follows the branch on in shorter steps until that quantity
    // reaches it (`END_REACHED`), never stepping past half the way to it.
    let mut ending = false;
    let mut steps = 0;
    loop {
        steps += 1;
        if steps > cfg.arc_steps + if ending { END_STEPS } else { 0 } {
            return None;
        }
        if ds < cfg.arc_min && !ending {
            if !follow_end || turned {
                return None;
            }
            ending = true;
            for a in end.iter_mut() {
                a.quantities = ctx.slice.quantities(&at(a.l), &a.u);
            }
        }
        if ending {
            match nearest_limit(end, ctx.ref_sigma, false) {
                Some(c) if c.beyond > END_REACHED && ds >= END_MIN => {
                    ds = ds.min(0.5 * c.arc).max(END_MIN);
                }
                _ => return None,
            }
        }
        let predicted = &w + &t * ds;
        // Corrector: Newton on [G; t·(w - predicted)] = 0. As in `newton`, the answer is
        // tested on its residual alone where quadratic convergence predicts it, and the next
        // tangent then comes from the corrector's last linearisation, one step before.
        let mut v = predicted.clone();
        let mut ok = None;
        let mut held: Option<(Linearised, Option<f64>)> = None;
        let mut before: Option<f64> = None;
        for _ in 0..cfg.max_iterations {
            let u = v.rows(0, n).into_owned();
            if let Some((lin, Some(b))) = held.take() {
                let last = max_norm(&lin.f);
                if quadratic_guess(last, Some(b)) <= cfg.tolerance {
                    stats.residuals += 1;
                    let arc = t.dot(&(&v - &predicted));
                    if let Ok(f) = map.residual(&at(v[n]), &u)
                        && max_norm(&f) <= cfg.tolerance
                        && arc.abs() <= cfg.tolerance
                    {
                        ok = Some(lin);
                        break;
                    }
                }
            }
            stats.evaluations += 1;
            let Ok(lin) = map.linearise(&at(v[n]), &u) else {
                break;
            };
            let r = max_norm(&lin.f);
            let mut h = lin.f.clone().insert_row(n, t.dot(&(&v - &predicted)));
            if r <= cfg.tolerance && h[n].abs() <= cfg.tolerance {
                ok = Some(lin);
                break;
            }
            stats.newton_iterations += 1;
            let Some(step) = extended(&lin, &t).lu().solve(&h) else {
                break;
            };
            h = step;
            v -= h;
            held = Some((lin, before.replace(r)));
        }
        let Some(lin) = ok else {
            ds /= 2.0;
            if ending && ds < END_MIN {
                return None;
            }
            continue;
        };
        if (&v - &predicted).norm() > ds + cfg.guard_floor {
            // Strayed further from the prediction than the step itself: another branch
            // (through a fold the step was too long to see).
            ds /= 2.0;
            if ending && ds < END_MIN {
                return None;
            }
            continue;
        }
        let t_new = next_tangent(&lin, &t)?;
        let l_new = v[n];
        farthest = farthest.max(l_new);
        if t_new[n] < 0.0 {
            turned = true;
            turn.get_or_insert(farthest);
        }
        arclength += (&v - &w).norm();
        if !turned {
            if end.len() == END_POINTS {
                end.remove(0);
            }
            let u = v.rows(0, n).into_owned();
            end.push(ArcPoint {
                l: l_new,
                quantities: if ending {
                    ctx.slice.quantities(&at(l_new), &u)
                } else {
                    Vec::new()
                },
                u,
                arclength,
                sigma_min: sigma_min(&lin.f_u),
            });
        }
        if l_new >= 1.0 || (turned && l_new <= 0.0) {
            // Land exactly on l = 1 or l = 0 by Newton from the chord's interpolation.
            let l_end = if l_new >= 1.0 { 1.0 } else { 0.0 };
            let f = (l_end - w[n]) / (l_new - w[n]);
            let guess = (w.rows(0, n) + (v.rows(0, n) - w.rows(0, n)) * f).into_owned();
            let r = newton(ctx.slice, &at(l_end), guess, cfg, stats).ok()?;
            let target = l_end == 1.0;
            if !target && close(r.u.as_slice(), u_s.as_slice(), cfg.same, &ctx.periods) {
                return None;
            }
            return Some((target, r));
        }
        w = v;
        t = t_new;
        ds = (ds * cfg.growth).min(cfg.arc_max);
    }
}

/// Build a node from a converged solution (tangents along both axes, measurements).
fn make_node<S: Slice>(
    ctx: &Ctx<S>,
    i: usize,
    j: usize,
    r: &Reached,
    sheet: Option<usize>,
) -> Result<Node, Failure> {
    let [ea, eb] = axis_directions(ctx.slice);
    // One factorisation for both tangents (the same bits as one each).
    let lu = r.lin.f_u.clone().lu();
    let along = |e: &DVector<f64>| {
        lu.solve(&-(&r.lin.f_p * e))
            .filter(|t| t.iter().all(|v| v.is_finite()))
    };
    let (Some(ta), Some(tb)) = (along(&ea), along(&eb)) else {
        return Err(Failure {
            direction: None,
            boundary: Boundary::Fold,
            detail: "singular F_u at the solution".into(),
            reached: 1.0,
        });
    };
    if !r.u.iter().all(|v| v.is_finite()) {
        return Err(Failure {
            direction: None,
            boundary: Boundary::NoConvergence,
            detail: "non-finite unknowns".into(),
            reached: 1.0,
        });
    }
    let record = ctx
        .slice
        .record_kept(ctx.value(i, j), &r.u, &r.kept)
        .map_err(|(boundary, detail)| Failure {
            direction: None,
            boundary,
            detail,
            reached: 1.0,
        })?;
    if !(record.one_step_distance.is_finite() && record.controls.iter().all(|v| v.is_finite())) {
        return Err(Failure {
            direction: None,
            boundary: Boundary::NoConvergence,
            detail: "non-finite controls or distance".into(),
            reached: 1.0,
        });
    }
    Ok(Node {
        i,
        j,
        stripe: ctx.grid.stripe_of(j),
        u: r.u.iter().copied().collect(),
        tangent: [ta.iter().copied().collect(), tb.iter().copied().collect()],
        sigma_min: sigma_min(&r.lin.f_u),
        controls: record.controls,
        one_step_distance: record.one_step_distance,
        failures: Vec::new(),
        sheet,
    })
}

/// `dp/da`, `dp/db`: the parameter change of a unit step along each slice axis.
fn axis_directions<S: Slice>(slice: &S) -> [DVector<f64>; 2] {
    let o = slice.parameters([0.0, 0.0]);
    [
        slice.parameters([1.0, 0.0]) - &o,
        slice.parameters([0.0, 1.0]) - &o,
    ]
}

/// The difference `a - b` of two unknowns, wrapped to the nearest period when it has one
/// (angles: `phi` and `phi + 2 pi` are the same control, and continuation around a hole in the
/// domain can come back with the other).
fn wrapped(a: f64, b: f64, period: Option<f64>) -> f64 {
    let d = a - b;
    match period {
        Some(p) if p > 0.0 => d - p * (d / p).round(),
        _ => d,
    }
}

/// Max-norm comparison of scaled unknowns, modulo their periods.
fn close(a: &[f64], b: &[f64], tol: f64, periods: &[Option<f64>]) -> bool {
    a.iter()
        .zip(b)
        .enumerate()
        .all(|(k, (x, y))| wrapped(*x, *y, periods.get(k).copied().flatten()).abs() <= tol)
}

/// Euclidean distance of scaled unknowns, modulo their periods.
pub(super) fn distance(a: &[f64], b: &[f64], periods: &[Option<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .enumerate()
        .map(|(k, (x, y))| wrapped(*x, *y, periods.get(k).copied().flatten()).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// One attempted step from a solved node to a neighbour.
struct Attempt {
    source: usize,
    direction: usize,
}

/// What one target point's group of attempts produced.
struct GroupResult {
    nodes: Vec<Node>,
    /// `(source node, failure)`.
    failures: Vec<(usize, Failure)>,
    stats: Stats,
}

/// A stripe's seed, its node when solved, and the work it took.
type Seeded = (Seed, Option<Node>, Stats);

/// The seed of `stripe`: continuation from the reference to the stripe's grid point nearest it.
fn seed<S: Slice>(ctx: &Ctx<S>, stripe: usize) -> Seeded {
    let mut stats = Stats::default();
    let (i, j) = ctx.grid.seed_point(stripe);
    let (p0, u0) = ctx.slice.reference();
    let p_to = ctx.slice.parameters(ctx.value(i, j));
    let start = Point {
        p: p0.clone(),
        u: u0.clone(),
        lin: None,
    };
    let direct = continue_to(ctx, start, ctx.ref_sigma, None, None, &p_to, &mut stats);
    // A fold between the reference and the seed point: follow it around, and continue on the
    // other sheet (Fig. 7's dark sheet also solves the reference), so that a stripe away from
    // the tongue is still seeded.
    // Continued from the reference controls, the seed is on the reference's sheet; around a
    // fold, on the sheet its path back names.
    let mut turned = false;
    let reached = match direct {
        Err(st) if st.boundary == Boundary::Fold && ctx.cfg.turn_folds => {
            turned = true;
            match turn_fold(
                ctx,
                &p0,
                &u0,
                &p_to,
                &mut stats,
                &mut None,
                &mut Vec::new(),
                false,
            ) {
                Some((true, r)) => Ok(r),
                Some((false, r)) => {
                    let sigma = sigma_min(&r.lin.f_u);
                    let other = Point {
                        p: p0,
                        u: r.u,
                        lin: Some(r.lin),
                    };
                    continue_to(ctx, other, sigma, None, None, &p_to, &mut stats).map_err(|_| st)
                }
                None => Err(st),
            }
        }
        other => other,
    };
    let outcome = reached
        .map_err(|st| Failure {
            direction: None,
            boundary: st.boundary,
            detail: st.detail,
            reached: st.reached,
        })
        .and_then(|r| {
            // The straight path from the reference: sheet 1 by definition.
            let sheet = (!turned).then_some(1);
            make_node(ctx, i, j, &r, sheet)
        });
    match outcome {
        Ok(n) => (Seed::Solved { i, j }, Some(n), stats),
        Err(failure) => (Seed::Failed { i, j, failure }, None, stats),
    }
}

/// The subsampling of the coarse pass that seeds stripes: the largest of 8, 4, 2 that divides
/// both axes' intervals (so coarse points are fine grid points).
fn coarse_factor(g: &Grid) -> Option<usize> {
    [8, 4, 2].into_iter().find(|&f| {
        (g.nx - 1).is_multiple_of(f) && (g.ny - 1).is_multiple_of(f) && g.nx > f && g.ny > f
    })
}

/// Seeds of every stripe from a coarse map of the whole slice (one stripe, every `f`-th grid
/// point): each coarse solution in a stripe this run computes is re-solved at its fine grid
/// point and starts that stripe's exploration. Every shard computes the same coarse map, so
/// shards stay independent and their merge equals a single run, while a stripe is seeded on
/// every sheet the coarse map reached through the others. The coarse pass's work is counted
/// by the run that owns stripe 0, so that a merge counts it once.
fn coarse_seed<S: Slice>(ctx: &Ctx<S>, state: &mut State, f: usize) -> Result<(), Halt> {
    let g = ctx.grid;
    let cgrid = Grid::new(g.axes.clone(), (g.nx - 1) / f + 1, (g.ny - 1) / f + 1, 1)
        .map_err(Halt::Error)?;
    let mut coarse = State::new(cgrid, vec![0]);
    let cfg = ExploreConfig {
        stop_after: None,
        ..*ctx.cfg
    };
    explore(ctx.slice, &mut coarse, &cfg, &mut |_| Ok(()))?;
    if state.stripes.contains(&0) {
        state.stats.add(&coarse.stats);
    }
    let picked: Vec<(usize, usize, Vec<f64>, Option<usize>)> = coarse
        .nodes
        .iter()
        .map(|n| (n.i * f, n.j * f, n.u.clone(), n.sheet))
        .filter(|(_, j, _, _)| state.stripes.contains(&g.stripe_of(*j)))
        .collect();
    let solved: Vec<(Option<Node>, Stats)> = picked
        .par_iter()
        .map(|(i, j, u, sheet)| {
            let mut st = Stats::default();
            let p = ctx.slice.parameters(ctx.value(*i, *j));
            let node = newton(
                ctx.slice,
                &p,
                DVector::from_column_slice(u),
                ctx.cfg,
                &mut st,
            )
            .ok()
            .and_then(|r| make_node(ctx, *i, *j, &r, *sheet).ok());
            (node, st)
        })
        .collect();
    for (node, st) in solved {
        state.stats.add(&st);
        let Some(n) = node else { continue };
        let dup = state
            .nodes
            .iter()
            .any(|m| (m.i, m.j) == (n.i, n.j) && close(&m.u, &n.u, ctx.cfg.same, &ctx.periods));
        if !dup {
            state.frontier.push(state.nodes.len());
            state.nodes.push(n);
        }
    }
    for &k in &state.stripes {
        let first = state.nodes.iter().find(|n| n.stripe == k);
        let sd = match first {
            Some(n) => Seed::Solved { i: n.i, j: n.j },
            None => {
                let (i, j) = g.seed_point(k);
                Seed::Failed {
                    i,
                    j,
                    failure: Failure {
                        direction: None,
                        boundary: Boundary::NoConvergence,
                        detail: "the coarse map has no solution in this stripe".into(),
                        reached: 0.0,
                    },
                }
            }
        };
        state.seeds.insert(k, sd);
    }
    Ok(())
}

/// The smallest singular value of `F_u` at the reference point.
pub fn reference_sigma<S: Slice>(slice: &S) -> Result<f64, DomainError> {
    let (p, u) = slice.reference();
    let lin = slice
        .map()
        .linearise(&p, &u)
        .map_err(|e| DomainError::Reference(e.to_string()))?;
    let s = sigma_min(&lin.f_u);
    if s > 0.0 && s.is_finite() {
        Ok(s)
    } else {
        Err(DomainError::Reference(format!(
            "F_u is singular at the reference (smallest singular value {s:.3e})"
        )))
    }
}

/// Run (or resume) the exploration to the end. `observe` sees the state after every level
/// (checkpoints, progress); an error it returns aborts the run.
pub fn explore<S: Slice>(
    slice: &S,
    state: &mut State,
    cfg: &ExploreConfig,
    observe: &mut dyn FnMut(&State) -> Result<(), DomainError>,
) -> Result<(), Halt> {
    if state.done {
        return Ok(());
    }
    let grid = state.grid.clone();
    let ctx = Ctx {
        slice,
        grid: &grid,
        cfg,
        ref_sigma: reference_sigma(slice).map_err(Halt::Error)?,
        periods: slice.periods(),
        coordinates: grid.coordinates(),
    };
    // Level 0: the seeds, one per stripe, in parallel.
    let pending: Vec<usize> = state
        .seeds
        .iter()
        .filter(|(_, s)| matches!(s, Seed::Pending))
        .map(|(&k, _)| k)
        .collect();
    let coarse = coarse_factor(&grid).filter(|_| grid.stripes > 1 && cfg.coarse_seeds);
    if let (false, Some(f)) = (pending.is_empty(), coarse) {
        coarse_seed(&ctx, state, f)?;
        state.stats.levels += 1;
        observe(state).map_err(Halt::Error)?;
    } else if !pending.is_empty() {
        let seeds: Vec<(usize, Seeded)> = pending.par_iter().map(|&k| (k, seed(&ctx, k))).collect();
        for (k, (sd, node, st)) in seeds {
            state.seeds.insert(k, sd);
            state.stats.add(&st);
            if let Some(n) = node {
                state.frontier.push(state.nodes.len());
                state.nodes.push(n);
            }
        }
        state.stats.levels += 1;
        observe(state).map_err(Halt::Error)?;
    }
    // The solutions of every grid point, for matching.
    let mut at: BTreeMap<(usize, usize), Vec<usize>> = BTreeMap::new();
    for (k, n) in state.nodes.iter().enumerate() {
        at.entry((n.i, n.j)).or_default().push(k);
    }
    // Continuation to the end, then the global search once (its solutions are continued in
    // turn), then to the end again.
    loop {
        while !state.frontier.is_empty() {
            if let Some(limit) = cfg.stop_after
                && state.nodes.len() >= limit
            {
                return Err(Halt::Stopped);
            }
            // Attempts grouped by target point (row-major), sources in creation order.
            let mut groups: BTreeMap<(usize, usize), Vec<Attempt>> = BTreeMap::new();
            for &k in &state.frontier {
                let n = &state.nodes[k];
                for (d, &(di, dj, _)) in DIRECTIONS.iter().enumerate() {
                    let Some((ti, tj)) = grid.neighbour(n.i, n.j, di, dj) else {
                        continue;
                    };
                    if grid.stripe_of(tj) != n.stripe {
                        continue;
                    }
                    groups.entry((tj, ti)).or_default().push(Attempt {
                        source: k,
                        direction: d,
                    });
                }
            }
            let groups: Vec<((usize, usize), Vec<Attempt>)> = groups.into_iter().collect();
            let (nodes, at_ref) = (&state.nodes, &at);
            // Each group depends only on the state at the start of the level: the merge below
            // is in group order, so the result does not depend on the schedule.
            let results: Vec<GroupResult> = groups
                .par_iter()
                .map(|((tj, ti), attempts)| run_group(&ctx, nodes, at_ref, (*ti, *tj), attempts))
                .collect();
            let mut frontier = Vec::new();
            for r in results {
                state.stats.add(&r.stats);
                for (src, f) in r.failures {
                    let fs = &mut state.nodes[src].failures;
                    fs.push(f);
                    fs.sort_by_key(|f| f.direction);
                }
                for n in r.nodes {
                    // Folds turned in other groups may land on the same solution: the first wins.
                    let list = at.entry((n.i, n.j)).or_default();
                    if list
                        .iter()
                        .any(|&k| close(&state.nodes[k].u, &n.u, cfg.same, &ctx.periods))
                    {
                        continue;
                    }
                    let k = state.nodes.len();
                    list.push(k);
                    frontier.push(k);
                    state.nodes.push(n);
                }
            }
            state.frontier = frontier;
            state.stats.levels += 1;
            // Done only once the sheets are named, below.
            observe(state).map_err(Halt::Error)?;
        }
        if cfg.global_starts == 0 || state.searched {
            break;
        }
        global_search(&ctx, state, &mut at);
        state.searched = true;
        state.stats.levels += 1;
        observe(state).map_err(Halt::Error)?;
    }
    super::names::name_sheets(&ctx, state, &at);
    state.done = true;
    Ok(())
}

/// The global search ([`Slice::search`]) at the nodes of the search lattice in this run's
/// stripes ([`Grid::search_lines`] along each axis; a stripe with no lattice row is searched
/// on its seed's row). Every solution it adds is polished by the explorer's Newton, which
/// gives the tangents, and joins the frontier: continuation spreads it over its sheet. The
/// lattice depends on the grid alone and the search on the point alone, so what a sheet
/// covers does not hang on reaching it by continuation from the reference inside the window.
fn global_search<S: Slice>(
    ctx: &Ctx<S>,
    state: &mut State,
    at: &mut BTreeMap<(usize, usize), Vec<usize>>,
) {
    let g = ctx.grid;
    let cols = Grid::search_lines(g.nx, ctx.cfg.global_nodes);
    let mut rows: Vec<usize> = Grid::search_lines(g.ny, ctx.cfg.global_nodes)
        .into_iter()
        .filter(|&j| state.stripes.contains(&g.stripe_of(j)))
        .collect();
    for &k in &state.stripes {
        if !rows.iter().any(|&j| g.stripe_of(j) == k) {
            rows.push(g.seed_point(k).1);
        }
    }
    rows.sort_unstable();
    rows.dedup();
    let targets: Vec<(usize, usize)> = rows
        .iter()
        .flat_map(|&j| cols.iter().map(move |&i| (i, j)))
        .collect();
    let (nodes, known_at) = (&state.nodes, &*at);
    let results: Vec<(Vec<Node>, Stats)> = targets
        .par_iter()
        .map(|&(i, j)| {
            let mut st = Stats {
                searched: 1,
                ..Stats::default()
            };
            let value = ctx.value(i, j);
            let known: Vec<DVector<f64>> = known_at
                .get(&(i, j))
                .map(|v| {
                    v.iter()
                        .map(|&k| DVector::from_column_slice(&nodes[k].u))
                        .collect()
                })
                .unwrap_or_default();
            let p = ctx.slice.parameters(value);
            let (found, evaluations) = ctx.slice.search(value, &known, ctx.cfg.global_starts);
            st.search_evaluations += evaluations;
            let mut out = Vec::new();
            for super::Sheeted { u, sheet } in found {
                if let Ok(r) = newton(ctx.slice, &p, u, ctx.cfg, &mut st)
                    && let Ok(n) = make_node(ctx, i, j, &r, sheet)
                {
                    out.push(n);
                }
            }
            (out, st)
        })
        .collect();
    for (found, st) in results {
        state.stats.add(&st);
        for n in found {
            let list = at.entry((n.i, n.j)).or_default();
            if list
                .iter()
                .any(|&k| close(&state.nodes[k].u, &n.u, ctx.cfg.same, &ctx.periods))
            {
                continue;
            }
            state.stats.search_found += 1;
            let k = state.nodes.len();
            list.push(k);
            state.frontier.push(k);
            state.nodes.push(n);
        }
    }
}

/// The quadratic predictor of the whole step from `src` to `(ti, tj)` through the solution
/// behind `src` on the same line, where there is one on the same branch (within `reach` of
/// the tangent's backward prediction): `q(s) = u + u' s + c s²` through that solution, at
/// the target. Its error is third order in the spacing where the tangent's is second.
#[allow(clippy::too_many_arguments)]
fn leapfrog<S: Slice>(
    ctx: &Ctx<S>,
    nodes: &[Node],
    at: &BTreeMap<(usize, usize), Vec<usize>>,
    src: &Node,
    (ti, tj): (usize, usize),
    u_src: &DVector<f64>,
    du: &DVector<f64>,
    reach: f64,
) -> Option<DVector<f64>> {
    let (bi, bj) = ctx.grid.neighbour(
        src.i,
        src.j,
        src.i as i64 - ti as i64,
        src.j as i64 - tj as i64,
    )?;
    let [va, vb] = ctx.value(src.i, src.j);
    let [wa, wb] = ctx.value(ti, tj);
    let [ba, bb] = ctx.value(bi, bj);
    // Forward over backward spacing, on the axis the step follows.
    let rho = if ti != src.i {
        (wa - va) / (va - ba)
    } else {
        (wb - vb) / (vb - bb)
    };
    if !(rho.is_finite() && rho > 0.0) {
        return None;
    }
    let back_du = du / rho;
    let behind = u_src - &back_du;
    let reach = reach / rho;
    let back = at
        .get(&(bi, bj))?
        .iter()
        .map(|&k| &nodes[k])
        .filter(|n| n.stripe == src.stripe)
        .map(|n| (distance(&n.u, behind.as_slice(), &ctx.periods), n))
        .filter(|(d, _)| *d <= reach)
        .min_by(|a, b| a.0.total_cmp(&b.0))?
        .1;
    // `u_b - u_src`, modulo the unknowns' periods.
    let offset = DVector::from_iterator(
        u_src.len(),
        back.u
            .iter()
            .zip(u_src.iter())
            .enumerate()
            .map(|(k, (b, u))| wrapped(*b, *u, ctx.periods.get(k).copied().flatten())),
    );
    // q(Δf) - u = u' Δf + c Δf², with c Δb² = u_b - u + u' Δb.
    Some(du + (offset + back_du) * (rho * rho))
}

/// All attempts into one target point, in order: each either joins a known solution (the
/// tangent prediction lies within the guard of it: the branch is the same), or continues to
/// a new or known solution, or fails.
fn run_group<S: Slice>(
    ctx: &Ctx<S>,
    nodes: &[Node],
    at: &BTreeMap<(usize, usize), Vec<usize>>,
    (ti, tj): (usize, usize),
    attempts: &[Attempt],
) -> GroupResult {
    let cfg = ctx.cfg;
    let mut stats = Stats::default();
    let mut found: Vec<Node> = Vec::new();
    let mut failures = Vec::new();
    let known: Vec<&Node> = at
        .get(&(ti, tj))
        .map(|v| v.iter().map(|&k| &nodes[k]).collect())
        .unwrap_or_default();
    let [wa, wb] = ctx.value(ti, tj);
    let p_to = ctx.slice.parameters([wa, wb]);
    for a in attempts {
        let src = &nodes[a.source];
        let [va, vb] = ctx.value(src.i, src.j);
        let du = DVector::from_iterator(
            src.u.len(),
            src.tangent[0]
                .iter()
                .zip(&src.tangent[1])
                .map(|(x, y)| x * (wa - va) + y * (wb - vb)),
        );
        let u_src = DVector::from_column_slice(&src.u);
        let predicted = &u_src + &du;
        let reach = cfg.join * du.norm() + cfg.guard_floor;
        let joins = |u: &[f64]| distance(u, predicted.as_slice(), &ctx.periods) <= reach;
        if known.iter().any(|n| joins(&n.u)) || found.iter().any(|n| joins(&n.u)) {
            stats.joined += 1;
            continue;
        }
        let whole = leapfrog(ctx, nodes, at, src, (ti, tj), &u_src, &du, reach);
        let start = Point {
            p: ctx.slice.parameters([va, vb]),
            u: u_src,
            lin: None,
        };
        match continue_to(
            ctx,
            start,
            src.sigma_min,
            Some(&du),
            whole.as_ref(),
            &p_to,
            &mut stats,
        ) {
            Ok(r) => {
                let same = |n: &Node| close(&n.u, r.u.as_slice(), cfg.same, &ctx.periods);
                if known.iter().any(|n| same(n)) || found.iter().any(same) {
                    continue;
                }
                match make_node(ctx, ti, tj, &r, None) {
                    Ok(n) => found.push(n),
                    Err(mut f) => {
                        f.direction = Some(a.direction);
                        failures.push((a.source, f));
                    }
                }
            }
            Err(mut st) => {
                // A step that stopped without a model exit at a solution (Newton merely
                // failed, or only a trial point beyond the last solution
                // left the model's domain) may have met a fold that the singular value did
                // not reveal in time, or stopped short of where the branch ends: the arc
                // below follows the branch to its end, and says so when it turns back.
                let (trial, unexplained) = (st.trial, st.unexplained || st.trial);
                if (st.boundary == Boundary::Fold || unexplained) && cfg.turn_folds {
                    // The branch folds back before the neighbour: follow it around the fold
                    // to the other sheet (a second solution at the source, or one at the
                    // target).
                    // A fold's arc starts at the source (to reach the other sheet there); one
                    // after a trial's exit at the step's last solution, `s0` of the way, so
                    // that it does not follow the converged part again.
                    let (p_src, u_src, s0) = match st.last.take() {
                        Some((p, u)) => (p, u, st.reached),
                        None => (
                            ctx.slice.parameters([va, vb]),
                            DVector::from_column_slice(&src.u),
                            0.0,
                        ),
                    };
                    let along = |l: f64| s0 + l * (1.0 - s0);
                    let before = stats.evaluations;
                    let mut turn = None;
                    let mut end = Vec::new();
                    let turned = turn_fold(
                        ctx,
                        &p_src,
                        &u_src,
                        &p_to,
                        &mut stats,
                        &mut turn,
                        &mut end,
                        unexplained,
                    );
                    let turn = turn.map(along);
                    stats.folds_followed += 1;
                    stats.arc_evaluations += stats.evaluations - before;
                    if let (true, None, None, Some(last)) = (unexplained, turn, &turned, end.last())
                        && along(last.l) > st.reached
                        && let Some((boundary, detail, l_arc)) = branch_end(&end, ctx.ref_sigma)
                    {
                        // The arc neither turned nor reached the neighbour: the branch runs
                        // out where the arc ends, and what reaches its limit there names the
                        // edge, at the place it does.
                        let l = along(l_arc);
                        st.boundary = boundary;
                        st.reached = l;
                        st.detail = format!(
                            "the branch runs out at {l:.6} of the step (arclength continuation to {:.6}): {detail}; the step's own stop: {}",
                            along(last.l),
                            st.detail
                        );
                    }
                    if let (true, Some(l)) = (unexplained, turn) {
                        // The branch turns back there: a fold, whatever Newton's failure or
                        // a low margin suggested (kept in the detail).
                        st.boundary = Boundary::Fold;
                        st.reached = l;
                        st.detail = format!(
                            "the branch turns back at {l:.4} of the step (arclength continuation); the step's own stop: {}",
                            st.detail
                        );
                    }
                    // Only a fold's own arc adds the solution it reaches: one that follows
                    // a trial's exit places the edge and nothing else (such arcs reach
                    // solutions at the integrator's limit, e.g. E1's sheet 3 at (-1.5, ±1)
                    // with its middle apex 0.12 m high, residual 7e-10 at a finer accuracy).
                    if let (false, Some((at_target, r))) = (trial, turned) {
                        let (i, j) = if at_target { (ti, tj) } else { (src.i, src.j) };
                        let known_here =
                            |n: &&Node| close(&n.u, r.u.as_slice(), cfg.same, &ctx.periods);
                        let fresh = !(at_target
                            && (known.iter().any(known_here)
                                || found.iter().any(|n| known_here(&n))));
                        if fresh && let Ok(n) = make_node(ctx, i, j, &r, None) {
                            found.push(n);
                        }
                    }
                }
                failures.push((
                    a.source,
                    Failure {
                        direction: Some(a.direction),
                        boundary: st.boundary,
                        detail: st.detail,
                        reached: st.reached,
                    },
                ));
            }
        }
    }
    GroupResult {
        nodes: found,
        failures,
        stats,
    }
}
