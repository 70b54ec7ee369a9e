//! The properties of Appendix C, each decided from the synergies alone and then verified on
//! the control law they determine: one-step expressibility, greediness, energy corrected on
//! the first step.
//!
//! A property of the synergies is an identity that must hold for every control schedule near
//! the reference satisfying them; it is decided on sample schedules (the reference plus seeded
//! random offsets of 1 % in the scaled unknowns, projected back onto the synergies by
//! Gauss–Newton), with the synergies evaluated exactly as lowering evaluates them. The
//! verifications solve the law (`deadbeat::law`) and simulate it (`sim`). Owns the samples,
//! the decisions and the verdicts; it must not print, and it never changes the map.

use nalgebra::{DMatrix, DVector};
use num_dual::{Dual64, DualNum};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::deadbeat::law::{self, Perturbation};
use crate::lower::TargetMap;
use crate::lower::declared::DeclaredMap;
use crate::model::Apex;
use crate::sim::{Policy, RunConfig, Simulator};

/// Offsets of the sample schedules from the reference, in scaled unknowns (radians, metres
/// over the leg, spring constants over `k*`): small enough to stay local (Appendix C's
/// conclusions are local), far above the projection's accuracy.
const SAMPLE_SIZE: f64 = 1e-2;
/// Sample schedules per decision.
const SAMPLES: usize = 6;
/// A synergy is satisfied where its residual is below this many scaled-unknown units (its
/// residual over the norm of its gradient: a distance from its surface). A failed identity
/// is off by about `SAMPLE_SIZE`.
const HOLDS: f64 = 1e-8;
/// Gauss–Newton projection: iterations and the distance at which it stops.
const PROJECT_ITERATIONS: usize = 40;
const PROJECTED: f64 = 1e-13;

/// A verification's verdict: what was measured, and whether it agrees with the decision.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verified {
    /// The measured quantity (see each property).
    pub measure: f64,
    /// The measure says the property holds.
    pub observed: bool,
    /// The observation agrees with the decision.
    pub agrees: bool,
}

/// The Appendix C properties of one candidate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Properties {
    /// The two-part test: whenever `(u_0, …, u_{N-1})` satisfies the synergies, so does
    /// `(u_1, …, u_{N-1}, u*)`.
    pub one_step_expressible: bool,
    /// Largest `‖x_N − x*_N‖` (m, m/s) reached by iterating the first-step policy over the
    /// perturbations tried, over the perturbation's size: 0 when the first-step policy is the
    /// schedule (`None` without a law).
    pub expressible_check: Option<Verified>,
    /// Appendix C's argument: `(u_0, u*, …, u*)` satisfies the synergies for every `u_0`,
    /// so a one-step correction, when one exists, is the law's choice.
    pub greedy: bool,
    /// Largest `‖x_1 − x*_1‖` over sagittal perturbations (where a one-step correction
    /// exists) over the perturbation's size: 0 when the law corrects in one step.
    pub greedy_check: Option<Verified>,
    /// Every step after the first conserves energy (`kc[j] = kd[j]` for `j ≥ 1` follows from
    /// the synergies) and the first need not: energy is corrected on the first step.
    /// `None` where the property is not defined: a declared model (it is the SLIP's spring
    /// constants' statement).
    pub energy_first_step: Option<bool>,
    /// `|E(x_1) − E*| / |E(x_0) − E*|` (energy per unit mass) over perturbations that change
    /// energy: 0 when the first step restores it.
    pub energy_check: Option<Verified>,
    /// The law's own least horizon: the most steps its maneuvers take to reach the reference
    /// (the first apex `x_j = x*_j`), over the general perturbations; `None` without a law.
    pub correction_steps: Option<usize>,
    /// The same over the sagittal perturbations: 1 for a greedy law (one-step corrections
    /// exist there, §3.4), the horizon for one that ignores them.
    pub sagittal_correction_steps: Option<usize>,
}

/// The first apex of a maneuver from a perturbation of size `size` that is at its reference
/// (to `ZERO` of the perturbation), counted in steps.
fn steps_to_reference(sol: &law::Solution, m: &TargetMap, size: f64) -> usize {
    (1..sol.apexes.len())
        .find(|&j| {
            m.reference_apexes
                .get(j)
                .is_some_and(|r| sol.apexes[j].distance(r) < ZERO * size)
        })
        .unwrap_or(m.horizon)
}

/// Offset of measured values that says "zero" relative to the perturbation (the law is solved
/// to 1e-10 and re-checked at a finer accuracy).
const ZERO: f64 = 1e-5;

/// Perturbations of the verifications (m, m/s): small enough for the paper's laws to reach
/// (E1's law folds 5 cm/s from the reference in `xd`), large enough that a property that
/// fails shows at 1e-2 of the perturbation, far above the law's accuracy.
const GENERAL: [[f64; 5]; 3] = [
    [0.01, 0.0, 0.01, 0.0, 0.0],
    [0.0, -0.005, 0.0, 0.005, 0.0],
    [-0.005, 0.0, -0.005, 0.0, 0.002],
];
/// Sagittal perturbations (`y = yd = 0`): one-step corrections exist (§3.4).
const SAGITTAL: [[f64; 5]; 3] = [
    [0.01, 0.0, 0.0, 0.0, 0.0],
    [0.0, -0.005, 0.0, 0.0, 0.0],
    [-0.005, 0.003, 0.0, 0.0, 0.002],
];
/// Perturbations that change the energy.
const ENERGETIC: [[f64; 5]; 2] = [[0.0, 0.005, 0.0, 0.0, 0.0], [0.0, 0.0, 0.005, 0.0, -0.002]];

fn size(d: &[f64; 5]) -> f64 {
    d.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// What the decisions read of a lowered problem: its control schedule at the reference, its
/// unknowns (which slot of which step, over which scale) and its synergies' residuals. The
/// built-in SLIP's [`TargetMap`] and a declared model's [`DeclaredMap`] are both such a
/// problem: expressibility and greediness are properties of the synergies alone.
pub trait Schedules {
    fn horizon(&self) -> usize;
    /// `u*` of every step.
    fn reference_schedule(&self) -> &[Vec<f64>];
    fn reference_point(&self) -> &DVector<f64>;
    /// Every unknown: its step, its position in that step's controls, its scale.
    fn unknown_slots(&self) -> Vec<(usize, usize, f64)>;
    fn synergy_count(&self) -> usize;
    /// The synergies' residuals at a schedule of controls, in any scalar.
    fn synergy_residuals<D: DualNum<Primitive = f64> + Copy>(&self, cs: &[Vec<D>]) -> Vec<D>;
}

/// Both lowered maps keep their schedule, unknowns and synergies under the same names.
macro_rules! schedules {
    ($map:ty) => {
        impl Schedules for $map {
            fn horizon(&self) -> usize {
                self.horizon
            }
            fn reference_schedule(&self) -> &[Vec<f64>] {
                &self.reference_controls
            }
            fn reference_point(&self) -> &DVector<f64> {
                &self.reference_unknowns
            }
            fn unknown_slots(&self) -> Vec<(usize, usize, f64)> {
                self.unknowns
                    .iter()
                    .map(|u| (u.step, u.index, u.scale))
                    .collect()
            }
            fn synergy_count(&self) -> usize {
                self.problem.synergies.len()
            }
            fn synergy_residuals<D: DualNum<Primitive = f64> + Copy>(
                &self,
                cs: &[Vec<D>],
            ) -> Vec<D> {
                self.problem
                    .synergies
                    .iter()
                    .map(|s| self.synergy_residual(&s.residual, &|step, i| cs[step][i]))
                    .collect()
            }
        }
    };
}

schedules!(TargetMap);
schedules!(DeclaredMap);

/// The controls of every step for scaled unknowns `u`, in any scalar.
fn controls<M: Schedules, D: DualNum<Primitive = f64> + Copy>(m: &M, u: &[D]) -> Vec<Vec<D>> {
    let mut cs: Vec<Vec<D>> = m
        .reference_schedule()
        .iter()
        .map(|c| c.iter().copied().map(D::from).collect())
        .collect();
    for (k, (step, index, scale)) in m.unknown_slots().into_iter().enumerate() {
        cs[step][index] = u[k] * scale;
    }
    cs
}

/// Synergy residuals at a schedule of controls.
fn residuals<M: Schedules, D: DualNum<Primitive = f64> + Copy>(m: &M, cs: &[Vec<D>]) -> Vec<D> {
    m.synergy_residuals(cs)
}

/// Residuals and their Jacobian in the scaled unknowns (one dual pass per unknown).
fn linearise<M: Schedules>(m: &M, u: &[f64]) -> (DVector<f64>, DMatrix<f64>) {
    let n = u.len();
    let s = m.synergy_count();
    let f = DVector::from_iterator(s, residuals(m, &controls::<_, f64>(m, u)));
    let mut j = DMatrix::zeros(s, n);
    for k in 0..n {
        let ud: Vec<Dual64> = u
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                if i == k {
                    Dual64::from_re(v).derivative()
                } else {
                    Dual64::from_re(v)
                }
            })
            .collect();
        for (i, r) in residuals(m, &controls(m, &ud)).iter().enumerate() {
            j[(i, k)] = r.eps;
        }
    }
    (f, j)
}

/// Each synergy's residual as a distance in scaled unknowns (residual over gradient norm at
/// the reference), largest over the synergies.
fn distance(f: &[f64], norms: &[f64]) -> f64 {
    f.iter()
        .zip(norms)
        .map(|(v, n)| if *n > 0.0 { v.abs() / n } else { v.abs() })
        .fold(0.0, f64::max)
}

/// Sample schedules on the synergies' surface near the reference (scaled unknowns), with the
/// gradient norms that measure residuals. Samples whose projection does not converge are
/// left out (they cannot arise for linear synergies).
pub fn samples<M: Schedules>(m: &M) -> (Vec<Vec<f64>>, Vec<f64>) {
    let u0: Vec<f64> = m.reference_point().iter().copied().collect();
    let (_, j0) = linearise(m, &u0);
    let norms: Vec<f64> = j0.row_iter().map(|r| r.norm()).collect();
    let mut g = ChaCha8Rng::seed_from_u64(13);
    let mut out = Vec::new();
    for _ in 0..SAMPLES {
        let mut u: Vec<f64> = u0
            .iter()
            .map(|v| {
                let e: f64 = StandardNormal.sample(&mut g);
                v + SAMPLE_SIZE * e
            })
            .collect();
        for _ in 0..PROJECT_ITERATIONS {
            let (f, j) = linearise(m, &u);
            if distance(f.as_slice(), &norms) < PROJECTED {
                out.push(u.clone());
                break;
            }
            // Minimum-norm Gauss–Newton step, regularised so that dependent synergies (a
            // rank-deficient J, which condition 3 reports) still project.
            let jjt = &j * j.transpose();
            let eps = 1e-14 * jjt.trace().max(f64::MIN_POSITIVE);
            let reg = jjt + DMatrix::identity(f.len(), f.len()) * eps;
            let Some(y) = reg.lu().solve(&f) else { break };
            let step = j.transpose() * y;
            if !step.iter().all(|v| v.is_finite()) {
                break;
            }
            for (a, b) in u.iter_mut().zip(step.iter()) {
                *a -= b;
            }
        }
    }
    (out, norms)
}

/// A map from one control schedule (chart controls per step) to another.
type Schedule<'a> = dyn Fn(&[Vec<f64>]) -> Vec<Vec<f64>> + 'a;

/// The largest distance from the synergies of `schedule(u)` over the samples `us`; `None`
/// without samples.
fn worst<M: Schedules>(m: &M, us: &[Vec<f64>], norms: &[f64], schedule: &Schedule) -> Option<f64> {
    us.iter()
        .map(|u| {
            let cs = schedule(&controls::<_, f64>(m, u));
            distance(&residuals(m, &cs), norms)
        })
        .reduce(f64::max)
}

/// Decide one-step expressibility and greediness of `m`'s synergies (any model), with the
/// sample schedules they were decided on.
pub fn decide_schedules<M: Schedules>(m: &M) -> (bool, bool, Vec<Vec<f64>>) {
    let (us, norms) = samples(m);
    let n = m.horizon();
    let last = m.reference_schedule()[n - 1].clone();
    // (u_1, …, u_{N-1}, u*)
    let shifted = worst(m, &us, &norms, &|cs| {
        let mut out: Vec<Vec<f64>> = cs[1..].to_vec();
        out.push(last.clone());
        out
    });
    // (u_0, u*, …, u*) for any u_0: the samples' first steps are arbitrary offsets (the
    // projection moves them, but only within the 1 % ball).
    let greedy_samples: Vec<Vec<f64>> = {
        let u0: Vec<f64> = m.reference_point().iter().copied().collect();
        let slots = m.unknown_slots();
        let mut g = ChaCha8Rng::seed_from_u64(27);
        (0..SAMPLES)
            .map(|_| {
                u0.iter()
                    .zip(&slots)
                    .map(|(v, &(step, _, _))| {
                        let e: f64 = StandardNormal.sample(&mut g);
                        if step == 0 { v + SAMPLE_SIZE * e } else { *v }
                    })
                    .collect()
            })
            .collect()
    };
    let greedy = worst(m, &greedy_samples, &norms, &|cs| cs.to_vec());
    let expressible = shifted.is_some_and(|d| d < HOLDS);
    let greedy = greedy.is_some_and(|d| d < HOLDS);
    (expressible, greedy, us)
}

/// Decide the three properties of `m`'s synergies.
pub fn decide(m: &TargetMap) -> (bool, bool, bool) {
    let (expressible, greedy, us) = decide_schedules(m);
    // kc[j] = kd[j] for j >= 1 on the surface, and not for j = 0.
    let k = m.constant(crate::expr::Slot::Reference(crate::expr::Reference::K));
    let k = if k.is_finite() && k != 0.0 {
        k.abs()
    } else {
        1.0
    };
    let mut later = 0.0f64;
    let mut first = 0.0f64;
    for u in &us {
        let cs = controls::<_, f64>(m, u);
        for (j, c) in cs.iter().enumerate() {
            let d = (c[2] - c[3]).abs() / k;
            if j == 0 {
                first = first.max(d);
            } else {
                later = later.max(d);
            }
        }
    }
    let energy = !us.is_empty() && later < HOLDS && first > 100.0 * HOLDS;
    (expressible, greedy, energy)
}

/// Energy per unit mass at an apex: `g z + |v|² / 2`.
fn energy(a: &Apex<f64>, g: f64) -> f64 {
    g * a.z + 0.5 * (a.xd * a.xd + a.yd * a.yd)
}

/// Newton iterations of every law solve made by the verifications.
pub type Iterations = Vec<usize>;

/// Decide the properties, and verify them on the law when it exists (`law_exists`: the three
/// conditions hold). Also returns the Newton iterations of the law solves.
pub fn properties(m: &TargetMap, law_exists: bool) -> (Properties, Iterations) {
    let (expressible, greedy, energy_first) = decide(m);
    let mut p = Properties {
        one_step_expressible: expressible,
        expressible_check: None,
        greedy,
        greedy_check: None,
        energy_first_step: Some(energy_first),
        energy_check: None,
        correction_steps: None,
        sagittal_correction_steps: None,
    };
    let mut iterations = Vec::new();
    if !law_exists {
        return (p, iterations);
    }
    let cfg = law::config(m);
    let x0 = m.reference_apexes[0];
    let verdict = |measure: Option<f64>, decided: bool| {
        measure.map(|v| {
            let observed = v < ZERO;
            Verified {
                measure: v,
                observed,
                agrees: observed == decided,
            }
        })
    };

    // Expressible: iterate the first-step policy for N steps; it reaches x*_N exactly when
    // it is the schedule.
    let n = m.horizon;
    let worst_first = Simulator::new(m, n).ok().and_then(|sim| {
        let mut worst: Option<f64> = None;
        for d in &GENERAL {
            let run = sim
                .run(&RunConfig {
                    steps: n,
                    policy: Policy::FirstStep,
                    initial: Perturbation(*d),
                    disturbances: Vec::new(),
                })
                .ok()?;
            let last = run.steps.last().filter(|_| run.completed)?;
            worst = Some(worst.unwrap_or(0.0).max(last.distance / size(d)));
        }
        worst
    });
    p.expressible_check = verdict(worst_first, expressible);

    // The law's least horizon: the steps its maneuvers take from the general perturbations.
    let mut most: Option<usize> = Some(0);
    for d in &GENERAL {
        match law::solve(m, &Perturbation(*d).apply(&x0), &cfg) {
            Ok(sol) => {
                iterations.push(sol.stats.newton_iterations);
                most = most.map(|k| k.max(steps_to_reference(&sol, m, size(d))));
            }
            Err(_) => most = None,
        }
    }
    p.correction_steps = most;

    // Greedy: on sagittal perturbations the law's first step reaches x*_1.
    let mut worst_one: Option<f64> = Some(0.0);
    let mut most: Option<usize> = Some(0);
    for d in &SAGITTAL {
        match law::solve(m, &Perturbation(*d).apply(&x0), &cfg) {
            Ok(sol) => {
                iterations.push(sol.stats.newton_iterations);
                worst_one = worst_one.map(|w| w.max(sol.one_step_distance / size(d)));
                most = most.map(|k| k.max(steps_to_reference(&sol, m, size(d))));
            }
            Err(_) => {
                worst_one = None;
                most = None;
            }
        }
    }
    p.greedy_check = verdict(worst_one, greedy);
    p.sagittal_correction_steps = most;

    // Energy: the first step restores the reference energy.
    let g = m.slip.params.gravity();
    let e_ref = energy(&m.reference_apexes[1], g);
    let mut worst_e: Option<f64> = Some(0.0);
    for d in &ENERGETIC {
        let x = Perturbation(*d).apply(&x0);
        match law::solve(m, &x, &cfg) {
            Ok(sol) if sol.apexes.len() > 1 => {
                iterations.push(sol.stats.newton_iterations);
                let change = (energy(&x, g) - e_ref).abs();
                let left = (energy(&sol.apexes[1], g) - e_ref).abs();
                worst_e = worst_e.map(|w| w.max(left / change));
            }
            _ => worst_e = None,
        }
    }
    p.energy_check = verdict(worst_e, energy_first);
    (p, iterations)
}
