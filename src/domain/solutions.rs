//! Every solution of a deadbeat law at one initial apex (`slipc solve --all`). Equation (16)
//! can have several solutions at an apex (Fig. 7's tongue over its annulus); continuation
//! along the straight path from the reference finds one. Here the others are found at the apex
//! itself: plain Newton from the straight path's answer, from the reference apex's own other
//! solutions ([`reference_solutions`]) continued to the apex (straight, and one apex component
//! at a time), from the reference controls and from any guesses the caller has (solutions at
//! neighbouring apexes); then deflation (`solve::deflation`, Farrell, Birkisson & Funke 2015)
//! beside each of those roots and from a fixed, seeded set of starts drawn inside the model's
//! domain ([`starts`]). Each root is polished by Newton at the apex and re-checked at a finer
//! integrator accuracy (`deadbeat::law::finish`), so each printed solution meets the same bound
//! as `solve`'s.
//!
//! What the search covers is stated, not implied: the region ([`REGION`]) and the starts
//! depend only on the problem and the apex (never on a window or a grid), so the same apex gets
//! the same answer in every study that asks. A solution the search does not lead to is not
//! found; "no solution" means "none found by this search", as docs/cli.md says.
//!
//! The same search, from fewer starts and with the explorer's solutions deflated, is the domain
//! explorer's global search at its lattice points ([`search_at`]), and both name solutions by
//! their sheet: the reference apex's solution the straight path back ends at
//! ([`reference_sheets`], [`sheet_of`]).
//!
//! Owns the search region and starts for the SLIP's unknowns, distinctness (angles modulo
//! whole turns, a leg direction `(theta, phi)` equal to `(-theta, phi + pi)`), the sheets and
//! each solution's sheet parity. It must not change how a domain map is explored: the explorer
//! calls it through `Slice::search` and `Slice::sheet`.

use nalgebra::DVector;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardUniform};
use serde::Serialize;

use crate::deadbeat::law::{self, Solution, SolveFailure};
use crate::lower::TargetMap;
use crate::model::{Apex, Chart};
use crate::solve::deflation::{self, DeflationConfig, DeflationStats, SolutionSpace};
use crate::solve::{ContinuationStats, ParametrisedMap};

/// The search region, in words (documents carry it): roots outside it are not reported.
pub const REGION: &str =
    "every touchdown leg below the horizontal (0 <= theta < 90 deg) and every stiffness positive";

/// The seed of the starts: fixed, so the starts depend on the problem alone.
const SEED: u64 = 0x5eed_2701;

/// The most seeded starts a search may draw (`--starts`).
pub const MAX_STARTS: usize = 10_000;

/// The search's evaluation budget per guess and start.
const EVALUATIONS_PER_GUESS: usize = 100;

/// How many starts, and the deflation's bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AllConfig {
    /// Deflated Newton runs from this many seeded starts (besides the straight path's answer
    /// and the reference controls).
    pub starts: usize,
    pub deflation: DeflationConfig,
}

impl Default for AllConfig {
    fn default() -> Self {
        AllConfig {
            starts: 64,
            deflation: DeflationConfig::default(),
        }
    }
}

/// One solution at the target apex.
#[derive(Debug, Clone, Serialize)]
pub struct Found {
    /// Whether this is the solution `slipc solve` returns: the branch continued along the
    /// straight path from the reference.
    pub straight: bool,
    /// The sign of `det(dF/dU)` relative to its sign at the reference: it changes wherever
    /// `dF/dU` is singular on the way, at a fold or where a branch passes through a singular
    /// point without turning (E1's own sheet 6.5 cm down a step), so `1` on the reference's
    /// sheet near the reference, `-1` on a sheet that meets it across a fold (Fig. 7's
    /// annulus at the reference), `0` where `dF/dU` is singular.
    pub parity: i8,
    /// What the search started from: `straight`, `reference`, `guess K` or `start K`.
    pub found_by: String,
    /// The sheet ([`sheet_of`]): 1 is the reference's own (the branch continued from the
    /// reference controls: Fig. 7's bright tongue), 2 and on the reference apex's other
    /// solutions by one-step distance; `None` where no path back to the reference apex ends
    /// on one of them.
    pub sheet: Option<usize>,
    #[serde(flatten)]
    pub solution: Solution,
}

/// What the search did and where it looked.
#[derive(Debug, Clone, Serialize)]
pub struct SearchReport {
    /// `deflation`.
    pub method: &'static str,
    /// [`REGION`].
    pub region: &'static str,
    /// Seeded starts besides the straight answer, the reference and the guesses (those drawn
    /// inside the model's domain, of `cfg.starts`).
    pub starts: usize,
    /// The reference apex's other solutions continued to this apex (of those given).
    pub reference: usize,
    /// Guesses the caller gave.
    pub guesses: usize,
    #[serde(flatten)]
    pub stats: DeflationStats,
}

/// Every solution found at one apex.
#[derive(Debug, Clone, Serialize)]
pub struct AllSolutions {
    /// The straight branch first (when it solved), then the others by one-step distance.
    pub solutions: Vec<Found>,
    pub search: SearchReport,
    /// Why the straight continuation failed, when it did (then no solution is `straight`);
    /// documents carry it as the error object of `crate::report`, which sits above this module.
    #[serde(skip)]
    pub straight_failure: Option<SolveFailure>,
}

/// The SLIP's unknowns as a [`SolutionSpace`]: periods of the angles, the leg direction's
/// second writing, the region.
pub struct Unknowns<'a> {
    map: &'a TargetMap,
    /// Per step, the indices of its `theta` and `phi` unknowns where both are free.
    pairs: Vec<(usize, usize)>,
}

impl<'a> Unknowns<'a> {
    pub fn new(map: &'a TargetMap) -> Unknowns<'a> {
        let mut pairs = Vec::new();
        if map.chart == Chart::Angles {
            for step in 0..map.horizon {
                let at = |index| {
                    map.unknowns
                        .iter()
                        .position(|u| u.step == step && u.index == index)
                };
                if let (Some(t), Some(p)) = (at(0), at(1)) {
                    pairs.push((t, p));
                }
            }
        }
        Unknowns { map, pairs }
    }

    /// `u` with every free leg direction written with `theta` in `[0, pi]` (the writing the
    /// outputs use, and the one the sheet parity is measured in).
    pub fn canonical(&self, u: &DVector<f64>) -> DVector<f64> {
        let mut out = u.clone();
        for &(t, p) in &self.pairs {
            if angle_gap(u[t], 0.0) < 0.0 {
                out[t] = -u[t];
                out[p] = u[p] + std::f64::consts::PI;
            }
        }
        out
    }

    fn is_angle(&self, k: usize) -> bool {
        self.map.chart == Chart::Angles && self.map.unknowns[k].index < 2
    }
}

/// `a - b` wrapped to `(-pi, pi]`.
fn angle_gap(a: f64, b: f64) -> f64 {
    let d = a - b;
    d - std::f64::consts::TAU * (d / std::f64::consts::TAU).round()
}

impl SolutionSpace for Unknowns<'_> {
    fn periods(&self) -> Vec<Option<f64>> {
        (0..self.map.dim())
            .map(|k| {
                self.is_angle(k)
                    .then_some(std::f64::consts::TAU / self.map.unknowns[k].scale)
            })
            .collect()
    }

    fn nearest_image(&self, r: &DVector<f64>, u: &DVector<f64>) -> DVector<f64> {
        let mut out = r.clone();
        for &(t, p) in &self.pairs {
            // (theta, phi) and (-theta, phi + pi) place the foot at the same point.
            let same = angle_gap(u[t], r[t]).abs().max(angle_gap(u[p], r[p]).abs());
            let mirrored = angle_gap(u[t], -r[t])
                .abs()
                .max(angle_gap(u[p], r[p] + std::f64::consts::PI).abs());
            if mirrored < same {
                out[t] = -r[t];
                out[p] = r[p] + std::f64::consts::PI;
            }
        }
        out
    }

    fn in_region(&self, u: &DVector<f64>) -> bool {
        let l = self.map.slip.params.leg();
        self.map
            .step_controls(u)
            .iter()
            .all(|c| match self.map.chart.to_angles(c, l) {
                [theta, _, kc, kd] => {
                    theta < std::f64::consts::FRAC_PI_2
                        && kc > 0.0
                        && kd > 0.0
                        && c[4..].iter().all(|v| v.is_finite())
                }
            })
    }
}

/// Draws of one step's controls before a start is given up on.
const DRAWS: usize = 16;

/// The seeded starts at the initial apex `x0`, drawn step by step inside the model's domain:
/// each step's free leg direction has an elevation between the least that reaches the ground
/// from that step's apex and 85°, and an azimuth within 90° of the apex's heading (the body
/// must move towards the foot at touchdown); stiffnesses and other actuation controls start at
/// the reference's. A step whose draw leaves the model's domain is drawn again, up to
/// `DRAWS` (16) times; a start whose step cannot be drawn is dropped. The draws depend on the
/// problem and `x0` alone.
pub fn starts(map: &TargetMap, x0: &Apex<f64>, count: usize) -> Vec<DVector<f64>> {
    use std::f64::consts::{FRAC_PI_2, PI};
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let l = map.slip.params.leg();
    let mut out = Vec::with_capacity(count);
    for k in 0..count {
        let mut cs = map.reference_controls.clone();
        let mut apex = *x0;
        let mut whole = true;
        for (step, slot) in cs.iter_mut().enumerate().take(map.horizon) {
            let free = |index| {
                map.unknowns
                    .iter()
                    .any(|u| u.step == step && u.index == index)
            };
            let (free_theta, free_phi) = (free(0), free(1));
            let mut next = None;
            for _ in 0..DRAWS {
                let (s, t): (f64, f64) = (
                    StandardUniform.sample(&mut rng),
                    StandardUniform.sample(&mut rng),
                );
                let mut c = slot.clone();
                let [theta, phi, _, _] = map.chart.to_angles(&c, l);
                let lowest = (apex.z / l).clamp(-1.0, 1.0).acos();
                // The first step's elevation is stratified over the starts (it tells the
                // sheets of a two-step law apart: the tongue's ~27°, the far ones' 55-70°).
                let s = if step == 0 {
                    (k as f64 + s) / count as f64
                } else {
                    s
                };
                let theta = if free_theta {
                    lowest + (85f64.to_radians() - lowest).max(0.0) * s
                } else {
                    theta
                };
                // The first step's foot ahead of the body (within 90° of its heading: it runs at
                // the gait's speed); later ones anywhere (a far sheet's step may begin nearly
                // at rest).
                let width = if step == 0 { FRAC_PI_2 } else { PI };
                let phi = if free_phi {
                    apex.yd.atan2(apex.xd) + width * (2.0 * t - 1.0)
                } else {
                    phi
                };
                if !(free_theta || free_phi) {
                    // Nothing of the leg's direction is free: the step is the reference's.
                } else if map.chart == crate::model::Chart::Angles {
                    c[0] = theta;
                    c[1] = phi;
                } else {
                    let foot = map.chart.from_angles(
                        &crate::model::Controls::from_array([
                            theta.min(FRAC_PI_2),
                            phi,
                            c[2],
                            c[3],
                        ]),
                        l,
                    );
                    if free_theta {
                        c[0] = foot[0];
                    }
                    if free_phi {
                        c[1] = foot[1];
                    }
                }
                if let Ok(a) = map.slip.rn_in(map.chart, &apex, std::slice::from_ref(&c)) {
                    next = Some((c, a[1]));
                    break;
                }
            }
            let Some((c, a)) = next else {
                whole = false;
                break;
            };
            *slot = c;
            apex = a;
        }
        if whole {
            out.push(DVector::from_iterator(
                map.dim(),
                map.unknowns
                    .iter()
                    .map(|unk| cs[unk.step][unk.index] / unk.scale),
            ));
        }
    }
    out
}

/// The distinct solutions at the reference apex itself besides the reference controls (Fig.
/// 7's annulus under the tongue, and others): deflation from the seeded starts there, with
/// [`REFERENCE_STARTS`] times as many starts as `cfg` says. They depend on the problem alone;
/// continued along the straight path to any apex, they are the first guesses of
/// [`all_solutions`] there.
pub fn reference_solutions(map: &TargetMap, cfg: &AllConfig) -> Vec<DVector<f64>> {
    let x0 = map.reference_apexes[0];
    let space = Unknowns::new(map);
    let p = map.reference_parameters();
    let known = [map.reference_unknowns.clone()];
    let seeded = starts(map, &x0, REFERENCE_STARTS * cfg.starts);
    let deflation = DeflationConfig {
        newton: law::config(map).newton,
        max_evaluations: EVALUATIONS_PER_GUESS * (known.len() + seeded.len()),
        ..cfg.deflation
    };
    let (roots, _) = deflation::deflated_roots(map, &space, &p, &known, &seeded, &deflation);
    roots
        .into_iter()
        .filter(|r| r.found_from != 0 || r.deflated)
        .map(|r| r.u)
        .collect()
}

/// How many times more starts the reference apex's search draws: its solutions seed every
/// other apex's search.
pub const REFERENCE_STARTS: usize = 4;

/// The sheets of a law, named by the reference apex's solutions: the reference controls
/// first (sheet 1, the branch `slipc solve` continues: Fig. 7's bright tongue), then the
/// reference apex's other solutions ([`reference_solutions`] with the default starts, so the
/// numbering never depends on a request's `--starts`) by one-step distance. A solution's sheet
/// is the one it continues to on the way back to the reference apex ([`sheet_of`]).
pub fn reference_sheets(map: &TargetMap) -> Vec<DVector<f64>> {
    let x0 = map.reference_apexes[0];
    let others: Vec<(f64, DVector<f64>)> = reference_solutions(map, &AllConfig::default())
        .into_iter()
        .map(|u| {
            let d = map
                .values(&x0, &u)
                .ok()
                .and_then(|(_, a)| a.get(1).map(|a| a.distance(&map.reference_apexes[1])))
                .filter(|d| d.is_finite())
                .unwrap_or(f64::INFINITY);
            (d, u)
        })
        .collect();
    named_sheets(&map.reference_unknowns, others)
}

/// The sheets: `reference` (sheet 1), then the `others` (one-step distance, unknowns) by
/// distance, then by the unknowns: a total order on what a search found, so the numbering
/// never depends on the order the search found them in.
pub(crate) fn named_sheets(
    reference: &DVector<f64>,
    mut others: Vec<(f64, DVector<f64>)>,
) -> Vec<DVector<f64>> {
    others.sort_by(|a, b| {
        a.0.total_cmp(&b.0).then_with(|| {
            a.1.iter()
                .zip(b.1.iter())
                .map(|(x, y)| x.total_cmp(y))
                .find(|o| o.is_ne())
                .unwrap_or(std::cmp::Ordering::Equal)
        })
    });
    std::iter::once(reference.clone())
        .chain(others.into_iter().map(|(_, u)| u))
        .collect()
}

/// The sheet (1-based, into `sheets` from [`reference_sheets`]) of the solution `u` at the
/// initial apex `x0`: the reference apex's solution that `u` continues to along the straight
/// path back to the reference apex. So sheet `k` is star-shaped about the reference: it is
/// where reference solution `k` continues to along the straight path, as `slipc solve`
/// continues sheet 1 (the paper's bright tongue is sheet 1). `None` when the path back folds,
/// leaves the model's domain or ends at a solution the reference's search did not find. On a
/// map on uneven ground (`TargetMap::on_ground`) the path back runs in apex and heights
/// together, to the reference apex on its flat ground, where the sheets are named (the way
/// `solve` continues out from the reference).
pub fn sheet_of(
    map: &TargetMap,
    sheets: &[DVector<f64>],
    x0: &Apex<f64>,
    u: &DVector<f64>,
) -> Option<usize> {
    let x_ref = map.reference_apexes[0];
    let p = map.parameters(x0);
    let space = Unknowns::new(map);
    let periods = space.periods();
    // The law's own continuation (the problem's `solver` block), as `slipc solve` and the
    // paths out from the reference apex's solutions run: the same rule both ways, so a
    // solution continued out from reference solution `k` is named `k` on its way back. A
    // coarser floor on the increment gave up on paths those runs follow (E1 at (-1.5, 1):
    // sheet 3's middle apex 3e-5 m above touchdown, whose path back needs increments of 1e-4).
    let config = law::config(map);
    let name = |v: &DVector<f64>| {
        sheets
            .iter()
            .position(|r| deflation::distance(&space, &periods, v, r) <= SAME_SHEET)
            .map(|k| k + 1)
    };
    let flat = map.ground().iter().all(|h| *h == 0.0);
    if *x0 == x_ref && flat {
        return name(u);
    }
    // The flat map's parameters at the reference apex end the path on flat ground; the map
    // reads the heights from the parameters, so it is the same map along the way.
    let on_flat;
    let back = if flat {
        map
    } else {
        on_flat = map.on_ground(&[]).ok()?;
        &on_flat
    };
    law::solve_from(back, &p, u, &x_ref, &config)
        .ok()
        .and_then(|s| name(&s.unknowns))
}

/// Two solutions at the reference apex closer than this (max-norm of the scaled unknowns,
/// modulo periods and images) are the same sheet: Newton meets its tolerance far inside it.
const SAME_SHEET: f64 = 1e-6;

/// A new solution found by [`search_at`], with its sheet.
#[derive(Debug, Clone, PartialEq)]
pub struct Sheeted {
    /// Scaled unknowns, in the canonical writing ([`Unknowns::canonical`]).
    pub u: DVector<f64>,
    /// 1-based into the sheets of [`reference_sheets`]; `None`: no path back reaches one.
    pub sheet: Option<usize>,
}

/// The domain explorer's global search at the initial apex `x0`: the solutions there besides
/// the `known` ones (the explorer's, by continuation), from each sheet's reference solution
/// continued along the straight path to `x0` and from deflated Newton at `starts` seeded
/// starts ([`starts`]), the known ones deflated. The same apex gets the same answer in every
/// map that searches there: the guesses depend on the problem and the apex alone, besides the
/// known solutions, which only deflate. Also the deflation's evaluations of the map.
pub fn search_at(
    map: &TargetMap,
    sheets: &[DVector<f64>],
    x0: &Apex<f64>,
    known: &[DVector<f64>],
    starts_count: usize,
) -> (Vec<Sheeted>, usize) {
    let config = law::config(map);
    let space = Unknowns::new(map);
    let p = map.parameters(x0);
    let p_ref = map.reference_parameters();
    let mut guesses: Vec<DVector<f64>> = known.to_vec();
    let mut guess_sheet: Vec<Option<usize>> = vec![None; known.len()];
    for (k, r) in sheets.iter().enumerate() {
        if let Ok(s) = law::solve_from(map, &p_ref, r, x0, &config) {
            guesses.push(s.unknowns);
            guess_sheet.push(Some(k + 1));
        }
    }
    let seeded = starts(map, x0, starts_count);
    let deflation = DeflationConfig {
        newton: config.newton,
        max_evaluations: EVALUATIONS_PER_GUESS * (guesses.len() + seeded.len()),
        ..DeflationConfig::default()
    };
    let (roots, stats) = deflation::deflated_roots(map, &space, &p, &guesses, &seeded, &deflation);
    let found = roots
        .into_iter()
        .filter(|r| r.found_from >= known.len() || r.deflated)
        .map(|r| {
            let u = space.canonical(&r.u);
            let sheet = match guess_sheet.get(r.found_from) {
                Some(Some(k)) if !r.deflated => Some(*k),
                _ => sheet_of(map, sheets, x0, &u),
            };
            Sheeted { u, sheet }
        })
        .collect();
    (found, stats.evaluations)
}

/// Every solution of `map`'s law at the initial apex `x0` that the search finds: the straight
/// path's, the reference apex's other solutions (`sheets` after the first, from
/// [`reference_sheets`]) continued along the same straight path, the reference controls, the
/// `guesses` (unknowns near solutions, e.g. at neighbouring apexes), then deflation from the
/// seeded starts. Each is named by its sheet.
pub fn all_solutions(
    map: &TargetMap,
    x0: &Apex<f64>,
    sheets: &[DVector<f64>],
    guesses: &[DVector<f64>],
    cfg: &AllConfig,
) -> AllSolutions {
    let reference = sheets.get(1..).unwrap_or(&[]);
    let config = law::config(map);
    let straight = law::solve(map, x0, &config);
    let space = Unknowns::new(map);
    let p = map.parameters(x0);
    let mut known = Vec::new();
    let mut labels = Vec::new();
    let (straight_solution, straight_failure) = match straight {
        Ok(s) => {
            known.push(s.unknowns.clone());
            labels.push("straight".to_string());
            (Some(s), None)
        }
        Err(e) => (None, Some(e)),
    };
    let p_ref = map.reference_parameters();
    let corners = corner_paths(&map.reference_apexes[0], x0);
    for (k, r) in reference.iter().enumerate() {
        if let Ok(s) = law::solve_from(map, &p_ref, r, x0, &config) {
            known.push(s.unknowns);
            labels.push(format!("reference solution {} continued", k + 2));
        }
    }
    // Every reference solution (the reference controls first) along the two paths that change
    // one apex component at a time: around a hole or a fold that the straight path meets.
    for (k, r) in std::iter::once(&map.reference_unknowns)
        .chain(reference)
        .enumerate()
    {
        for (c, path) in corners.iter().enumerate() {
            if let Some(u) = continue_through(map, &p_ref, r, path, x0) {
                known.push(u);
                labels.push(format!(
                    "reference solution {} continued {}",
                    k + 1,
                    [
                        "one component at a time",
                        "one component at a time, in reverse"
                    ][c]
                ));
            }
        }
    }
    known.push(map.reference_unknowns.clone());
    labels.push("reference".to_string());
    for (k, g) in guesses.iter().enumerate() {
        known.push(g.clone());
        labels.push(format!("guess {k}"));
    }
    let seeded = starts(map, x0, cfg.starts);
    // The budget grows with the starts: about three full deflated runs per guess.
    let deflation = DeflationConfig {
        newton: config.newton,
        max_evaluations: EVALUATIONS_PER_GUESS * (known.len() + seeded.len()),
        ..cfg.deflation
    };
    let (roots, stats) = deflation::deflated_roots(map, &space, &p, &known, &seeded, &deflation);
    let reference_sign = map
        .reference_linearisation()
        .map(|lin| det_sign(&lin.f_u))
        .unwrap_or_else(|| {
            map.linearise(&map.reference_parameters(), &map.reference_unknowns)
                .map_or(0, |lin| det_sign(&lin.f_u))
        });
    let mut found: Vec<Found> = roots
        .into_iter()
        .map(|root| {
            let from = root.found_from;
            let is_straight = straight_solution.is_some() && from == 0 && !root.deflated;
            let solution = match (&straight_solution, is_straight) {
                (Some(s), true) => s.clone(),
                _ => law::finish(
                    map,
                    x0,
                    root.u.clone(),
                    root.residual,
                    ContinuationStats::default(),
                ),
            };
            // In the canonical writing (theta >= 0): mirroring a leg direction flips the sign
            // of its theta column, and so the determinant's.
            let parity = map
                .linearise(&p, &space.canonical(&root.u))
                .map_or(0, |lin| det_sign(&lin.f_u) * reference_sign);
            let sheet = if is_straight {
                // Continued from the reference controls along the straight path: sheet 1 by
                // construction (the path back is the same path).
                Some(1)
            } else {
                sheet_of(map, sheets, x0, &space.canonical(&root.u))
            };
            Found {
                straight: is_straight,
                parity,
                sheet,
                found_by: match (labels.get(from), root.deflated) {
                    (Some(l), false) => l.clone(),
                    (Some(l), true) => format!("deflation from {l}"),
                    (None, _) => format!("start {}", from - labels.len()),
                },
                solution,
            }
        })
        .collect();
    found.sort_by(|a, b| {
        b.straight.cmp(&a.straight).then(
            a.solution
                .one_step_distance
                .total_cmp(&b.solution.one_step_distance),
        )
    });
    AllSolutions {
        solutions: found,
        search: SearchReport {
            method: "deflation",
            region: REGION,
            starts: seeded.len(),
            reference: reference.len(),
            guesses: guesses.len(),
            stats,
        },
        straight_failure,
    }
}

/// The two paths from `from` to `to` that change one apex component at a time, in the
/// order `x, xd, y, yd, z` and in reverse, as their corners (`to` last); none where at most one
/// component differs (both would be the straight path).
fn corner_paths(from: &Apex<f64>, to: &Apex<f64>) -> Vec<Vec<Apex<f64>>> {
    let (a, b) = (from.to_array(), to.to_array());
    let changed: Vec<usize> = (0..5).filter(|&k| a[k] != b[k]).collect();
    if changed.len() < 2 {
        return Vec::new();
    }
    let path = |order: &mut dyn Iterator<Item = usize>| {
        let mut at = a;
        order
            .map(|k| {
                at[k] = b[k];
                Apex::from_array(at)
            })
            .collect::<Vec<_>>()
    };
    vec![
        path(&mut changed.iter().copied()),
        path(&mut changed.iter().rev().copied()),
    ]
}

/// `u` at `p` continued through the apexes of `path` in turn, or `None` where a leg fails.
fn continue_through(
    map: &TargetMap,
    p: &DVector<f64>,
    u: &DVector<f64>,
    path: &[Apex<f64>],
    x0: &Apex<f64>,
) -> Option<DVector<f64>> {
    let config = law::config(map);
    let (mut p, mut u) = (p.clone(), u.clone());
    for corner in path {
        let s = law::solve_from(map, &p, &u, corner, &config).ok()?;
        p = map.parameters(corner);
        u = s.unknowns;
    }
    // The last corner is `x0`.
    debug_assert!(path.last().is_some_and(|c| c == x0));
    Some(u)
}

/// The sign of a square matrix's determinant: `0` where LU finds it singular or not finite.
fn det_sign(m: &nalgebra::DMatrix<f64>) -> i8 {
    let d = m.clone().lu().determinant();
    if d > 0.0 {
        1
    } else if d < 0.0 {
        -1
    } else {
        0
    }
}
