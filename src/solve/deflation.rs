//! Distinct solutions of `F(p, u) = 0` at a fixed `p` by deflation (Farrell, Birkisson &
//! Funke, *Deflation techniques for finding distinct solutions of nonlinear PDEs*, SIAM J. Sci.
//! Comput. 2015): once a root `r` is known, Newton runs on the deflated map
//! `G(u) = M(u) F(u)` with `M(u) = Π_r (‖u − r‖^-power + shift)`, which keeps every root of
//! `F` but the known ones (near a known root `G` grows like `‖u − r‖^(1-power)`), so the same
//! start can converge to another root; repeated from every start until a run finds nothing.
//!
//! Owns the deflated iteration, the distinctness test (modulo the periods and symmetries of
//! the unknowns, which the caller states through [`SolutionSpace`]) and the bounds on the work.
//! Like the rest of `solve`, it knows nothing of what the unknowns mean: the caller picks the
//! starts, the region the roots must lie in and the equivalences between unknowns. Every root
//! it returns has converged under plain, undeflated Newton (`Newton`), so its accuracy is
//! Newton's; deflation only chooses where that Newton starts.
//!
//! The deflated step costs nothing beyond Newton's: with `δ = −F_u⁻¹ F` and `g = ∇ log M`,
//! the Newton step of `G` is `δ / (1 − g·δ)` (Sherman–Morrison on `F_u M + F ∇Mᵀ`; Farrell et
//! al., §3).

use nalgebra::DVector;

use super::{Newton, NewtonConfig, ParametrisedMap, newton::max_norm};

/// The geometry of the unknowns: which are angles (and their period), which values are the
/// same solution written another way, and the region roots are looked for in.
pub trait SolutionSpace {
    /// The period of each unknown, `None` for unknowns that are not angles.
    fn periods(&self) -> Vec<Option<f64>>;
    /// The way of writing the solution `r` nearest to `u` (besides shifts by whole periods,
    /// which the periods take care of), e.g. a leg direction `(theta, phi)` written as
    /// `(−theta, phi + pi)` where that is nearer. Default: `r` itself.
    fn nearest_image(&self, r: &DVector<f64>, _u: &DVector<f64>) -> DVector<f64> {
        r.clone()
    }
    /// Whether a root belongs to the search region (roots outside it are not reported).
    fn in_region(&self, u: &DVector<f64>) -> bool;
}

/// Settings of the search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeflationConfig {
    /// Newton's settings for the plain iteration every root is polished by (its tolerance is
    /// also the deflated iteration's convergence test, on `max |F|`).
    pub newton: NewtonConfig,
    /// Iterations of one deflated run.
    pub max_iterations: usize,
    /// The deflation's power and shift (Farrell et al.'s `p` and `σ`).
    pub power: f64,
    pub shift: f64,
    /// The largest step of the deflated iteration, in the max-norm of the unknowns; longer
    /// steps are shortened to it (deflation can throw the iterate far away).
    pub max_step: f64,
    /// Halvings of a step whose trial point leaves the map's domain.
    pub max_halvings: usize,
    /// Two roots closer than this in the max-norm of the unknowns (modulo periods and
    /// images) are one.
    pub distinct: f64,
    /// The offset (max-norm of the unknowns) of the starts beside each root the known guesses
    /// gave, along the least singular direction of `F_u` there.
    pub null_step: f64,
    /// At most this many roots.
    pub max_roots: usize,
    /// At most this many evaluations of the map in all (residuals and linearisations).
    pub max_evaluations: usize,
}

impl Default for DeflationConfig {
    fn default() -> Self {
        DeflationConfig {
            newton: NewtonConfig::default(),
            max_iterations: 30,
            power: 2.0,
            shift: 1.0,
            max_step: 0.5,
            max_halvings: 6,
            distinct: 1e-6,
            null_step: 0.05,
            max_roots: 32,
            max_evaluations: 20_000,
        }
    }
}

/// One root found.
#[derive(Debug, Clone, PartialEq)]
pub struct Root {
    pub u: DVector<f64>,
    /// `max |F|` at `u` after the plain Newton polish.
    pub residual: f64,
    /// Which guess reached it: an index into the `known` guesses, then into the `starts`
    /// (`known.len() + k` for start `k`); a deflated run from a known guess counts as that
    /// guess.
    pub found_from: usize,
    /// Whether a deflated run found it (else plain Newton from a known guess).
    pub deflated: bool,
}

/// What the search did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct DeflationStats {
    /// Deflated runs started.
    pub runs: usize,
    /// Evaluations of the map (residuals and linearisations).
    pub evaluations: usize,
    /// Whether the evaluation or the root budget ran out before every start was used up.
    pub exhausted: bool,
}

/// The distance between the solutions `a` and `b` in the max-norm, modulo the periods and the
/// ways of writing a solution.
pub fn distance<S: SolutionSpace + ?Sized>(
    space: &S,
    periods: &[Option<f64>],
    a: &DVector<f64>,
    b: &DVector<f64>,
) -> f64 {
    wrapped_difference(a, &space.nearest_image(b, a), periods).amax()
}

/// `a − b` with each angle's difference wrapped to half a period.
fn wrapped_difference(a: &DVector<f64>, b: &DVector<f64>, periods: &[Option<f64>]) -> DVector<f64> {
    DVector::from_iterator(
        a.len(),
        a.iter().zip(b.iter()).enumerate().map(|(k, (x, y))| {
            let d = x - y;
            match periods.get(k).copied().flatten() {
                Some(p) => d - p * (d / p).round(),
                None => d,
            }
        }),
    )
}

/// The deflation's `log M(u)` gradient over the known roots (each in its way of writing
/// nearest to `u`), and the distance to the nearest of them.
fn deflation_gradient<S: SolutionSpace + ?Sized>(
    u: &DVector<f64>,
    deflated: &[DVector<f64>],
    space: &S,
    periods: &[Option<f64>],
    cfg: &DeflationConfig,
) -> (DVector<f64>, f64) {
    let mut g = DVector::zeros(u.len());
    let mut nearest = f64::INFINITY;
    for r in deflated {
        let d = wrapped_difference(u, &space.nearest_image(r, u), periods);
        let n2 = d.norm_squared();
        let n = n2.sqrt();
        nearest = nearest.min(d.amax());
        if n == 0.0 {
            continue;
        }
        // ∇ log(n^-p + σ) = −p n^(−p−2) d / (n^−p + σ).
        let np = n.powf(-cfg.power);
        let w = -cfg.power * np / (n2 * (np + cfg.shift));
        if w.is_finite() {
            g.axpy(w, &d, 1.0);
        }
    }
    (g, nearest)
}

/// Every distinct root of `map` at `p` reached from the guesses: each `known` guess (a point
/// near a root, such as a continued solution) by plain Newton; then deflated Newton from
/// beside each root so found (a step of `cfg.null_step` each way along the least singular
/// direction of `F_u`) and from each of the `starts`, repeated from the same start while it
/// finds new roots. Roots outside `space`'s region are deflated but not reported. The work is bounded by `cfg` (`stats.exhausted` says when a
/// bound cut the search short).
pub fn deflated_roots<M: ParametrisedMap, S: SolutionSpace + ?Sized>(
    map: &M,
    space: &S,
    p: &DVector<f64>,
    known: &[DVector<f64>],
    starts: &[DVector<f64>],
    cfg: &DeflationConfig,
) -> (Vec<Root>, DeflationStats) {
    let periods = space.periods();
    let mut roots: Vec<Root> = Vec::new();
    // The roots' unknowns: what is deflated, and what a new root must differ from.
    let mut deflated: Vec<DVector<f64>> = Vec::new();
    let mut stats = DeflationStats::default();
    let newton = Newton::new(cfg.newton);
    // A converged point is new (reported and deflated), outside the region (deflated only, so
    // the run that found it can look on), or a root known already.
    let add = |u: DVector<f64>,
               residual: f64,
               from: usize,
               by_deflation: bool,
               roots: &mut Vec<Root>,
               deflated: &mut Vec<DVector<f64>>|
     -> bool {
        let fresh = u.iter().all(|v| v.is_finite())
            && deflated
                .iter()
                .all(|r| distance(space, &periods, &u, r) > cfg.distinct)
            // Bounded: at most as many roots outside the region as inside.
            && deflated.len() < 2 * cfg.max_roots;
        if fresh {
            deflated.push(u.clone());
            if space.in_region(&u) {
                roots.push(Root {
                    u,
                    residual,
                    found_from: from,
                    deflated: by_deflation,
                });
            }
        }
        fresh
    };
    for (k, guess) in known.iter().enumerate() {
        if roots.len() >= cfg.max_roots || stats.evaluations >= cfg.max_evaluations {
            stats.exhausted = true;
            break;
        }
        let mut evaluations = 0;
        let polished = newton.solve_answer_only(map, p, guess, &mut evaluations);
        stats.evaluations += evaluations;
        if let Ok(s) = polished {
            add(s.u, s.residual, k, false, &mut roots, &mut deflated);
        }
    }
    // Deflated runs from beside each root the known guesses gave, a step along the least
    // singular direction of `F_u` each way (a root near a fold has its partner on the other
    // sheet that way, where the starts rarely lead), then from the starts.
    let mut beside: Vec<(usize, DVector<f64>)> = Vec::new();
    for r in &roots {
        stats.evaluations += 1;
        let Ok(lin) = map.linearise(p, &r.u) else {
            continue;
        };
        let Ok((_, v)) = super::svd_right(&lin.f_u) else {
            continue;
        };
        let Some(dir) = v.column_iter().next_back().map(|c| c.into_owned()) else {
            continue;
        };
        let size = dir.amax();
        if size > 0.0 {
            for sign in [1.0, -1.0] {
                beside.push((r.found_from, &r.u + &dir * (sign * cfg.null_step / size)));
            }
        }
    }
    'starts: for (k, start) in beside
        .iter()
        .map(|(from, u)| (*from, u))
        .chain(starts.iter().enumerate().map(|(k, u)| (known.len() + k, u)))
    {
        // Bounded: every pass either adds a root (at most `max_roots`) or ends this start.
        loop {
            if roots.len() >= cfg.max_roots || stats.evaluations >= cfg.max_evaluations {
                stats.exhausted = true;
                break 'starts;
            }
            stats.runs += 1;
            let Some(u) = deflated_run(map, space, p, start, &deflated, &periods, cfg, &mut stats)
            else {
                break;
            };
            let mut evaluations = 0;
            let polished = newton.solve_answer_only(map, p, &u, &mut evaluations);
            stats.evaluations += evaluations;
            let Ok(s) = polished else { break };
            if !add(s.u, s.residual, k, true, &mut roots, &mut deflated) {
                // The polish fell onto a known root: this start has nothing more to give.
                break;
            }
        }
    }
    (roots, stats)
}

/// One deflated Newton run from `start`: the point where `max |F|` meets the tolerance away
/// from every deflated root, or `None`.
#[allow(clippy::too_many_arguments)]
fn deflated_run<M: ParametrisedMap, S: SolutionSpace + ?Sized>(
    map: &M,
    space: &S,
    p: &DVector<f64>,
    start: &DVector<f64>,
    deflated: &[DVector<f64>],
    periods: &[Option<f64>],
    cfg: &DeflationConfig,
    stats: &mut DeflationStats,
) -> Option<DVector<f64>> {
    let mut u = start.clone();
    stats.evaluations += 1;
    let mut lin = map.linearise(p, &u).ok()?;
    for _ in 0..cfg.max_iterations {
        let residual = max_norm(&lin.f);
        if !residual.is_finite() || !lin.f_u.iter().all(|v| v.is_finite()) {
            return None;
        }
        let (g, nearest) = deflation_gradient(&u, deflated, space, periods, cfg);
        if residual <= cfg.newton.tolerance {
            // Converged onto a deflated root after all (the factor only repels): no new one.
            return (nearest > cfg.distinct).then_some(u);
        }
        let newton_step = -lin.f_u.clone().lu().solve(&lin.f)?;
        let tau = 1.0 / (1.0 - g.dot(&newton_step));
        let mut step = newton_step * tau;
        let size = step.amax();
        if !size.is_finite() || size == 0.0 {
            return None;
        }
        if size > cfg.max_step {
            step *= cfg.max_step / size;
        }
        // Halve the step until the trial point is inside the map's domain.
        let mut next = None;
        for _ in 0..=cfg.max_halvings {
            if stats.evaluations >= cfg.max_evaluations {
                return None;
            }
            let trial = &u + &step;
            stats.evaluations += 1;
            if let Ok(l) = map.linearise(p, &trial) {
                next = Some((trial, l));
                break;
            }
            step *= 0.5;
        }
        let (trial, l) = next?;
        u = trial;
        lin = l;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::Linearised;
    use nalgebra::DMatrix;

    /// `F(u) = (u0² + u1² − 4, u0 u1 − 1)` (scaled by `p[0] = 1`): four real roots
    /// `(±a, ±1/a)` with the same signs and `(±1/a, ±a)`, `a = sqrt(2 + sqrt 3)`.
    struct Circle;
    #[derive(Debug, Clone, thiserror::Error)]
    #[error("never")]
    struct Never;
    impl ParametrisedMap for Circle {
        type Error = Never;
        fn unknowns(&self) -> usize {
            2
        }
        fn residual(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<DVector<f64>, Never> {
            Ok(self.linearise(p, u)?.f)
        }
        fn linearise(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<Linearised, Never> {
            let (a, b) = (u[0], u[1]);
            Ok(Linearised {
                f: DVector::from_vec(vec![a * a + b * b - 4.0 * p[0], a * b - p[0]]),
                f_u: DMatrix::from_row_slice(2, 2, &[2.0 * a, 2.0 * b, b, a]),
                f_p: DMatrix::from_row_slice(2, 1, &[-4.0, -1.0]),
            })
        }
    }
    struct Plane;
    impl SolutionSpace for Plane {
        fn periods(&self) -> Vec<Option<f64>> {
            vec![None, None]
        }
        fn in_region(&self, _: &DVector<f64>) -> bool {
            true
        }
    }

    #[test]
    fn deflation_finds_every_root_of_a_polynomial_system_from_one_start() {
        let a = (2.0 + 3f64.sqrt()).sqrt();
        let p = DVector::from_vec(vec![1.0]);
        let start = DVector::from_vec(vec![0.3, 0.1]);
        let mut cfg = DeflationConfig::default();
        cfg.newton.tolerance = 1e-13;
        let (roots, stats) = deflated_roots(&Circle, &Plane, &p, &[], &[start], &cfg);
        assert_eq!(roots.len(), 4, "{roots:?} {stats:?}");
        let mut expected = vec![(a, 1.0 / a), (1.0 / a, a), (-a, -1.0 / a), (-1.0 / a, -a)];
        for r in &roots {
            let k = expected
                .iter()
                .position(|(x, y)| (r.u[0] - x).abs() < 1e-12 && (r.u[1] - y).abs() < 1e-12)
                .unwrap_or_else(|| panic!("{r:?} is not a root"));
            expected.remove(k);
            assert!(r.residual <= 1e-10);
        }
        assert!(!stats.exhausted);
    }

    /// The same system in polar form `u = (rho, angle)` with the angle's period: a root and
    /// the same root a whole turn on are one, and a known root is found once, not again by
    /// the starts.
    struct Polar;
    impl ParametrisedMap for Polar {
        type Error = Never;
        fn unknowns(&self) -> usize {
            2
        }
        fn residual(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<DVector<f64>, Never> {
            Ok(self.linearise(p, u)?.f)
        }
        fn linearise(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<Linearised, Never> {
            // rho² = 4, rho² sin(t) cos(t) = 1: sin 2t = 1/2, four angles a turn.
            let (r, t) = (u[0], u[1]);
            Ok(Linearised {
                f: DVector::from_vec(vec![r * r - 4.0 * p[0], r * r * t.sin() * t.cos() - p[0]]),
                f_u: DMatrix::from_row_slice(
                    2,
                    2,
                    &[
                        2.0 * r,
                        0.0,
                        r * t.sin() * t.cos() * 2.0,
                        r * r * (2.0 * t).cos(),
                    ],
                ),
                f_p: DMatrix::from_row_slice(2, 1, &[-4.0, -1.0]),
            })
        }
    }
    struct Angle;
    impl SolutionSpace for Angle {
        fn periods(&self) -> Vec<Option<f64>> {
            vec![None, Some(std::f64::consts::TAU)]
        }
        // (rho, t) and (-rho, t + pi) are the same point of the plane.
        fn nearest_image(&self, r: &DVector<f64>, u: &DVector<f64>) -> DVector<f64> {
            let other = DVector::from_vec(vec![-r[0], r[1] + std::f64::consts::PI]);
            let periods = self.periods();
            if wrapped_difference(u, &other, &periods).amax()
                < wrapped_difference(u, r, &periods).amax()
            {
                other
            } else {
                r.clone()
            }
        }
        fn in_region(&self, u: &DVector<f64>) -> bool {
            u[0] != 0.0
        }
    }

    #[test]
    fn roots_a_period_apart_or_images_of_each_other_are_one() {
        use std::f64::consts::PI;
        let p = DVector::from_vec(vec![1.0]);
        let known = [DVector::from_vec(vec![2.0, PI / 12.0 + 0.01])];
        // Starts near the known root a whole turn on, and near its image.
        let starts = [
            DVector::from_vec(vec![2.1, PI / 12.0 + 2.0 * PI]),
            DVector::from_vec(vec![-2.0, PI / 12.0 + PI]),
            DVector::from_vec(vec![1.5, 1.0]),
        ];
        let (roots, _) = deflated_roots(
            &Polar,
            &Angle,
            &p,
            &known,
            &starts,
            &DeflationConfig::default(),
        );
        // sin 2t = 1/2: t = pi/12, 5pi/12, 13pi/12, 17pi/12 (mod 2pi), written with rho > 0.
        let mut angles: Vec<f64> = roots
            .iter()
            .map(|r| {
                let t = if r.u[0] < 0.0 { r.u[1] + PI } else { r.u[1] };
                t.rem_euclid(2.0 * PI) / PI * 12.0
            })
            .collect();
        angles.sort_by(f64::total_cmp);
        assert_eq!(angles.len(), 4, "{roots:?}");
        for (a, e) in angles.iter().zip([1.0, 5.0, 13.0, 17.0]) {
            assert!((a - e).abs() < 1e-9, "{angles:?}");
        }
        assert_eq!(roots[0].found_from, 0, "the known guess is polished first");
        assert!(roots.iter().all(|r| (r.u[0].abs() - 2.0).abs() < 1e-12));
    }

    #[test]
    fn the_budget_bounds_the_search() {
        let p = DVector::from_vec(vec![1.0]);
        let cfg = DeflationConfig {
            max_evaluations: 5,
            ..DeflationConfig::default()
        };
        let starts = vec![DVector::from_vec(vec![0.3, 0.1]); 10];
        let (roots, stats) = deflated_roots(&Circle, &Plane, &p, &[], &starts, &cfg);
        assert!(stats.exhausted);
        assert!(
            stats.evaluations <= 5 + cfg.newton.max_iterations + 2,
            "{stats:?}"
        );
        assert!(roots.len() <= 1);
    }
}
