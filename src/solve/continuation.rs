//! Continuation of a solution of `F(p, u) = 0` along a path `p(s)`, `s ∈ [0, 1]` (paper §2.5):
//! halve the increment when Newton fails, grow it by 30% after convergence in fewer than 4
//! iterations, clamp the last step at the end of the path, give up below a minimum increment.
//!
//! Owns the step rule, the tangent predictor and the branch-jump guard. The paper's rule
//! starts with the whole path as its first increment, which can land Newton on a branch not
//! connected to the start (ARCHITECTURE.md, "Hazards already met"). Every step here is predicted along the
//! tangent `du/ds = -F_u⁻¹ F_p dp/ds` and a corrector that strays from the prediction by more
//! than a fraction of the step is rejected like a failed Newton, so every answer is connected
//! to the start. It must not know what `p` and `u` mean.

use nalgebra::DVector;
use serde::Serialize;

use super::newton::{Newton, NewtonConfig, NewtonFailure, NewtonSolution, max_norm};
use super::{Linearised, ParametrisedMap};

/// A path in parameter space.
pub trait Path {
    fn point(&self, s: f64) -> DVector<f64>;
    fn tangent(&self, s: f64) -> DVector<f64>;
}

/// The segment `J` from `from` to `to` (§2.5).
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    pub from: DVector<f64>,
    pub to: DVector<f64>,
}

impl Path for Segment {
    fn point(&self, s: f64) -> DVector<f64> {
        &self.from + (&self.to - &self.from) * s
    }
    fn tangent(&self, _s: f64) -> DVector<f64> {
        &self.to - &self.from
    }
}

/// Step rule and guard settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct ContinuationConfig {
    pub newton: NewtonConfig,
    /// First increment in `s` (the paper: 1, the whole segment).
    pub first: f64,
    /// Give up when the increment falls below this.
    pub min_increment: f64,
    /// Growth after a quick convergence (§2.5: 30%).
    pub growth: f64,
    /// "Quick" means fewer than this many Newton iterations (§2.5: 4).
    pub quick: usize,
    /// Reject a corrector further than this fraction of the predicted step from the
    /// prediction (plus `guard_floor` in absolute terms).
    pub guard: f64,
    pub guard_floor: f64,
    /// Safety cap on accepted and rejected steps together.
    pub max_steps: usize,
}

impl Default for ContinuationConfig {
    fn default() -> Self {
        ContinuationConfig {
            newton: NewtonConfig::default(),
            first: 1.0,
            min_increment: 1e-6,
            growth: 1.3,
            quick: 4,
            guard: 0.5,
            guard_floor: 1e-9,
            max_steps: 10_000,
        }
    }
}

/// Counters of one continuation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ContinuationStats {
    pub accepted: usize,
    pub rejected: usize,
    /// Rejections by the branch-jump guard (Newton converged, but elsewhere).
    pub guarded: usize,
    pub newton_iterations: usize,
    /// Evaluations of the map, Newton's included, failed ones too: linearisations, and the
    /// residuals on which answers were tested alone where Newton predicted convergence
    /// (`Newton::solve_answer_only`, `Newton::solve_linearised_near`).
    pub evaluations: usize,
}

/// Why the last attempted step failed.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Stop {
    /// `F_u` became singular: the solution branch folds back (IFT condition 3 fails).
    /// `sigma_min` is the smallest singular value of `F_u` at the last solution, `relative`
    /// the same divided by its value at the start of the path.
    Fold { sigma_min: f64, relative: f64 },
    /// The map's domain ends here (the message says how).
    Domain { message: String },
    /// Newton did not converge (or converged onto another branch).
    NoConvergence { message: String },
}

/// Continuation that stopped before the end of the path.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContinuationFailure {
    /// How far along the path the last accepted solution is.
    pub reached: f64,
    /// The last accepted solution, at `p(reached)`.
    pub u: Vec<f64>,
    pub stop: Stop,
    pub stats: ContinuationStats,
}

impl std::fmt::Display for ContinuationFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let pct = 100.0 * self.reached;
        match &self.stop {
            Stop::Fold {
                sigma_min,
                relative,
            } if self.reached == 0.0 && *relative == 0.0 => write!(
                f,
                "df/du is singular at the start of the path (smallest singular value {sigma_min:.2e}): condition 3 of the implicit function theorem fails there"
            ),
            Stop::Fold {
                sigma_min,
                relative,
            } => write!(
                f,
                "the solution branch folds {pct:.4}% of the way along the path (smallest singular value of df/du {sigma_min:.2e}, {relative:.2e} of its value at the start): the perturbation lies beyond a fold"
            ),
            Stop::Domain { message } => write!(
                f,
                "continuation stopped {pct:.4}% of the way along the path: {message}"
            ),
            Stop::NoConvergence { message } => write!(
                f,
                "continuation stopped {pct:.4}% of the way along the path: {message}"
            ),
        }
    }
}

impl std::error::Error for ContinuationFailure {}

/// The continued solution at the end of the path.
#[derive(Debug, Clone, PartialEq)]
pub struct Continued {
    pub u: DVector<f64>,
    pub residual: f64,
    pub stats: ContinuationStats,
}

/// Continuation with a configuration.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Continuation {
    pub config: ContinuationConfig,
}

impl Continuation {
    pub fn new(config: ContinuationConfig) -> Self {
        Continuation { config }
    }

    /// Continue the solution `u0` of `F(path(0), u) = 0` to `path(1)`.
    pub fn run<M: ParametrisedMap, P: Path>(
        &self,
        map: &M,
        path: &P,
        u0: &DVector<f64>,
    ) -> Result<Continued, ContinuationFailure> {
        self.run_from(map, path, u0, None)
    }

    /// [`Continuation::run`] with the start's linearisation `start` when the caller has it
    /// (`map.linearise(path(0), u0)`, bit for bit, e.g. the reference's, which lowering
    /// computed): a start it shows solved is not evaluated again.
    pub fn run_from<M: ParametrisedMap, P: Path>(
        &self,
        map: &M,
        path: &P,
        u0: &DVector<f64>,
        start: Option<&Linearised>,
    ) -> Result<Continued, ContinuationFailure> {
        let c = &self.config;
        let newton = Newton::new(c.newton);
        let mut stats = ContinuationStats::default();
        let fail =
            |s: f64, u: &DVector<f64>, stop: Stop, stats: ContinuationStats| ContinuationFailure {
                reached: s,
                u: u.iter().copied().collect(),
                stop,
                stats,
            };

        // The start must itself be a solution: refine it (and learn its tangent from the
        // linearisation Newton's last iteration made there).
        let p0 = path.point(0.0);
        let known = start.filter(|lin| {
            let r = max_norm(&lin.f);
            r <= c.newton.tolerance && lin.f_u.iter().all(|v| v.is_finite())
        });
        let (start, mut lin) = match known {
            Some(lin) => (
                NewtonSolution {
                    u: u0.clone(),
                    residual: max_norm(&lin.f),
                    iterations: 0,
                },
                lin.clone(),
            ),
            None => match newton.solve_linearised(map, &p0, u0) {
                Ok(done) => {
                    stats.evaluations += done.0.iterations + 1;
                    done
                }
                Err(e) => {
                    stats.evaluations += e.evaluations();
                    return Err(fail(0.0, u0, classify(&e, f64::NAN), stats));
                }
            },
        };
        stats.newton_iterations += start.iterations;
        let mut u = start.u;
        let mut residual = start.residual;
        let mut s = 0.0;
        let mut ds = c.first.clamp(c.min_increment, 1.0);
        // The start's smallest singular value only scales the verdict of a failure: its SVD
        // is taken when one needs it, from the start's own `F_u`.
        let start_f_u = lin.f_u.clone();
        let start_sigma_cell = std::cell::OnceCell::new();
        let start_sigma = || *start_sigma_cell.get_or_init(|| sigma_min(&start_f_u));
        let mut last_stop = None;

        while s < 1.0 {
            // An increment within a few rounding units of `s` makes no progress, however small
            // the spec's `min_increment` (a fold approached in ever shorter steps; halving
            // one unit rounds back up to it).
            let stalled = ds <= 4.0 * f64::EPSILON * s;
            if stats.accepted + stats.rejected >= c.max_steps || ds < c.min_increment || stalled {
                let stop = last_stop.unwrap_or(Stop::NoConvergence {
                    message: "the step limit was reached".into(),
                });
                return Err(fail(s, &u, refine_fold(stop, &lin, start_sigma()), stats));
            }
            let s_next = (s + ds).min(1.0);
            let h = s_next - s;
            // Tangent predictor: F_u du = -F_p dp.
            let dp = path.tangent(s) * h;
            let predicted = match lin.f_u.clone().lu().solve(&(&lin.f_p * &dp)) {
                Some(du) if du.iter().all(|v| v.is_finite()) => &u - du,
                _ => {
                    let sigma = sigma_min(&lin.f_u);
                    let start_sigma = start_sigma();
                    let stop = if relative(sigma, start_sigma) < FOLD_DROP {
                        Stop::Fold {
                            sigma_min: sigma,
                            relative: relative(sigma, start_sigma),
                        }
                    } else {
                        Stop::NoConvergence {
                            message: format!(
                                "the tangent predictor is not finite while df/du is regular (smallest singular value {sigma:.2e}): the perturbation is out of the map's range"
                            ),
                        }
                    };
                    return Err(fail(s, &u, stop, stats));
                }
            };
            let p_next = path.point(s_next);
            // The last step's answer needs no Jacobian: nothing continues from it.
            let last = s_next >= 1.0;
            let solved = if last {
                let mut evaluations = 0;
                let r = newton.solve_answer_only(map, &p_next, &predicted, &mut evaluations);
                stats.evaluations += evaluations;
                r.map(|sol| (sol, None))
            } else {
                let mut evaluations = 0;
                let r = newton.solve_linearised_near(map, &p_next, &predicted, &mut evaluations);
                stats.evaluations += evaluations;
                r.map(|(sol, lin)| (sol, Some(lin)))
            };
            match solved {
                Ok((sol, at_sol)) => {
                    stats.newton_iterations += sol.iterations;
                    let strayed = (&sol.u - &predicted).norm();
                    let stepped = (&predicted - &u).norm();
                    if strayed > c.guard * stepped + c.guard_floor * (1.0 + u.norm()) {
                        stats.rejected += 1;
                        stats.guarded += 1;
                        last_stop = Some(Stop::NoConvergence {
                            message: format!(
                                "Newton converged {strayed:.3e} away from the tangent prediction (step {stepped:.3e}): another branch"
                            ),
                        });
                        ds = h / 2.0;
                        continue;
                    }
                    // The next tangent's linearisation: Newton's last, at this point or
                    // one Newton step before it (a predictor needs no more). The last
                    // step's answer is not linearised: the loop ends with it.
                    if let Some(at_sol) = at_sol {
                        lin = at_sol;
                    }
                    stats.accepted += 1;
                    s = s_next;
                    u = sol.u;
                    residual = sol.residual;
                    ds = if sol.iterations < c.quick {
                        h * c.growth
                    } else {
                        h
                    };
                    last_stop = None;
                }
                Err(e) => {
                    stats.rejected += 1;
                    last_stop = Some(classify(&e, start_sigma()));
                    ds = h / 2.0;
                }
            }
        }
        Ok(Continued { u, residual, stats })
    }
}

fn classify<E: std::error::Error>(e: &NewtonFailure<E>, start_sigma: f64) -> Stop {
    match e {
        // A Newton step that failed although df/du kept most of its smallest singular value
        // is not a fold (e.g. a residual too large to be represented): only a collapse is.
        NewtonFailure::Singular { sigma_min, .. }
            if relative(*sigma_min, start_sigma) < FOLD_DROP || !start_sigma.is_finite() =>
        {
            Stop::Fold {
                sigma_min: *sigma_min,
                relative: relative(*sigma_min, start_sigma),
            }
        }
        NewtonFailure::Domain { error, .. } => Stop::Domain {
            message: error.to_string(),
        },
        other => Stop::NoConvergence {
            message: other.to_string(),
        },
    }
}

use super::sigma_min;

/// `sigma / start`, or 0 when the start's own value is not a positive number (a Jacobian
/// singular at the start of the path): never NaN.
fn relative(sigma: f64, start: f64) -> f64 {
    if start > 0.0 && start.is_finite() && sigma.is_finite() {
        sigma / start
    } else {
        0.0
    }
}

/// Below the minimum increment, an `F_u` whose smallest singular value fell far below its
/// value at the start means the branch folds there (`sigma_min ~ sqrt(s_fold - s)`), whatever
/// the last Newton failure looked like; a domain boundary stays a domain boundary.
fn refine_fold(stop: Stop, lin: &Linearised, start_sigma: f64) -> Stop {
    let sigma = sigma_min(&lin.f_u);
    match stop {
        Stop::Domain { .. } => stop,
        _ if sigma < FOLD_DROP * start_sigma => Stop::Fold {
            sigma_min: sigma,
            relative: relative(sigma, start_sigma),
        },
        other => other,
    }
}

/// A stalled continuation whose smallest singular value fell below this fraction of its
/// value at the start has met a fold.
const FOLD_DROP: f64 = 0.05;

#[cfg(test)]
mod tests {
    use std::cell::RefCell;

    use nalgebra::{DMatrix, DVector, dvector};

    use super::*;

    #[derive(Debug, Clone, thiserror::Error)]
    #[error("outside")]
    struct Outside;

    /// `F(p, u) = (u0³ + u0 - p0, u1 - sin u0 - p1)`, recording the bits of every point it is
    /// linearised at, and counting its residual-only evaluations.
    #[derive(Default)]
    struct Counting {
        seen: RefCell<Vec<Vec<u64>>>,
        values: RefCell<usize>,
    }

    fn f(p: &DVector<f64>, u: &DVector<f64>) -> DVector<f64> {
        dvector![u[0].powi(3) + u[0] - p[0], u[1] - u[0].sin() - p[1]]
    }

    impl ParametrisedMap for Counting {
        type Error = Outside;
        fn unknowns(&self) -> usize {
            2
        }
        fn residual(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<DVector<f64>, Outside> {
            *self.values.borrow_mut() += 1;
            Ok(f(p, u))
        }
        fn linearise(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<Linearised, Outside> {
            let key = p.iter().chain(u.iter()).map(|v| v.to_bits()).collect();
            self.seen.borrow_mut().push(key);
            Ok(Linearised {
                f: f(p, u),
                f_u: DMatrix::from_row_slice(
                    2,
                    2,
                    &[3.0 * u[0] * u[0] + 1.0, 0.0, -u[0].cos(), 1.0],
                ),
                f_p: DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, -1.0]),
            })
        }
    }

    #[test]
    fn continuation_linearises_each_point_once_and_counts_every_evaluation() {
        let map = Counting::default();
        let path = Segment {
            from: dvector![0.0, 0.0],
            to: dvector![30.0, 1.0],
        };
        // A first increment of a tenth: several accepted steps, each one's tangent taken from
        // the last linearisation Newton made (at its answer or one step before it).
        let config = ContinuationConfig {
            first: 0.1,
            ..ContinuationConfig::default()
        };
        let done = Continuation::new(config)
            .run(&map, &path, &dvector![0.0, 0.0])
            .expect("the smooth branch reaches the end");
        let seen = map.seen.borrow();
        let values = *map.values.borrow();
        assert!(done.stats.accepted >= 3, "{:?}", done.stats);
        assert_eq!(
            done.stats.evaluations,
            seen.len() + values,
            "{:?}",
            done.stats
        );
        // The last step's answer was tested on its residual alone, not linearised.
        assert!(values >= 1, "{values} residual-only evaluations");
        let mut unique = seen.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), seen.len(), "a point was linearised twice");
        // u0³ + u0 = 30 at u0 = 3; u1 = sin 3 + 1.
        assert!((done.u[0] - 3.0).abs() < 1e-12, "{}", done.u[0]);
        assert!(
            (done.u[1] - (3.0f64.sin() + 1.0)).abs() < 1e-12,
            "{}",
            done.u[1]
        );
    }

    /// The end of a continuation tests its answer on the residual alone: the same iterates,
    /// answer and residual as Newton with linearisations throughout, bit for bit.
    #[test]
    fn newton_for_an_answer_only_is_newton_bit_for_bit() {
        let newton = Newton::default();
        for (p, u0) in [
            (dvector![30.0, 1.0], dvector![2.5, 0.0]),
            (dvector![2.0, -1.0], dvector![0.0, 0.0]),
            (dvector![-7.0, 0.5], dvector![-1.0, 3.0]),
        ] {
            let full = Counting::default();
            let lean = Counting::default();
            let a = newton.solve(&full, &p, &u0).expect("converges");
            let mut evaluations = 0;
            let b = newton
                .solve_answer_only(&lean, &p, &u0, &mut evaluations)
                .expect("converges");
            let bits = |v: &DVector<f64>| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&a.u), bits(&b.u));
            assert_eq!(a.residual.to_bits(), b.residual.to_bits());
            assert_eq!(a.iterations, b.iterations);
            let (lin_a, lin_b) = (full.seen.borrow().len(), lean.seen.borrow().len());
            assert_eq!(evaluations, lin_b + *lean.values.borrow());
            assert!(lin_b < lin_a || a.iterations < 2, "{lin_b} vs {lin_a}");
        }
    }
    /// A continuation's inner steps: the answer is Newton's bit for bit, and the linearisation
    /// handed back for the next tangent is the last one made, at the answer or one Newton
    /// step before it, never a point further off.
    #[test]
    fn an_inner_step_hands_back_its_last_linearisation() {
        let newton = Newton::default();
        let mut guessed = 0;
        for (p, u0) in [
            (dvector![30.0, 1.0], dvector![2.5, 0.0]),
            (dvector![2.0, -1.0], dvector![0.0, 0.0]),
            (dvector![-7.0, 0.5], dvector![-1.0, 3.0]),
        ] {
            let full = Counting::default();
            let near = Counting::default();
            let a = newton.solve(&full, &p, &u0).expect("converges");
            let mut evaluations = 0;
            let (b, lin) = newton
                .solve_linearised_near(&near, &p, &u0, &mut evaluations)
                .expect("converges");
            let bits = |v: &DVector<f64>| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&a.u), bits(&b.u));
            assert_eq!(a.residual.to_bits(), b.residual.to_bits());
            let seen = near.seen.borrow();
            assert_eq!(evaluations, seen.len() + *near.values.borrow());
            // The handed-back linearisation is the last point's, whose Jacobian it carries.
            let last = seen.last().expect("linearised at least once");
            let at: Vec<f64> = last[2..].iter().map(|b| f64::from_bits(*b)).collect();
            let fresh = Counting::default()
                .linearise(&p, &DVector::from_vec(at.clone()))
                .expect("inside");
            assert_eq!(bits(&lin.f), bits(&fresh.f));
            let off = (DVector::from_vec(at) - &b.u).norm();
            if off > 0.0 {
                guessed += 1;
                // One Newton step from an iterate whose residual predicted convergence.
                assert!(off < 1e-3, "{off}");
            }
        }
        assert!(guessed >= 1, "no answer was tested on its residual alone");
    }
}
