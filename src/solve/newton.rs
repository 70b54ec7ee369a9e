//! Newton's method on `F(p, u) = 0` for fixed `p`, with typed failures.
//!
//! Owns the iteration, its termination and its failure classes. The convergence test is on
//! the residual's max-norm; the map's rows must therefore be scaled comparably (the lowering
//! stage does that). It must not damp or globalise: continuation owns robustness, so that
//! every answer stays on the branch it was continued along (the damped iteration of the gaits
//! is `damped`'s).

use nalgebra::DVector;
use thiserror::Error;

use super::{Linearised, ParametrisedMap, inverse_condition, singular_values};

/// Termination settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NewtonConfig {
    /// Converged when `max |F| <= tolerance`.
    pub tolerance: f64,
    /// Give up after this many iterations.
    pub max_iterations: usize,
    /// Diverged when the residual grows by more than this factor over the initial one.
    pub divergence: f64,
    /// Singular when `sigma_min / sigma_max` of `F_u` is below this.
    pub singular: f64,
}

impl Default for NewtonConfig {
    fn default() -> Self {
        NewtonConfig {
            tolerance: 1e-10,
            max_iterations: 20,
            divergence: 1e6,
            singular: 1e-13,
        }
    }
}

/// A converged Newton iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct NewtonSolution {
    pub u: DVector<f64>,
    /// `max |F|` at `u`.
    pub residual: f64,
    pub iterations: usize,
}

/// Why Newton stopped without converging.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum NewtonFailure<E: std::error::Error> {
    #[error(
        "singular Jacobian at iteration {iteration} (smallest singular value {sigma_min:.3e}, {inverse_condition:.3e} of the largest)"
    )]
    Singular {
        iteration: usize,
        sigma_min: f64,
        inverse_condition: f64,
    },
    #[error("diverged at iteration {iteration} (residual {residual:.3e})")]
    Diverged { iteration: usize, residual: f64 },
    #[error("left the domain at iteration {iteration}: {error}")]
    Domain { iteration: usize, error: E },
    #[error("no convergence in {iterations} iterations (residual {residual:.3e})")]
    NoConvergence { iterations: usize, residual: f64 },
    /// The map returned a NaN or infinite residual or Jacobian entry: no step can be taken.
    #[error("the {what} is not finite at iteration {iteration}")]
    NonFinite {
        iteration: usize,
        what: &'static str,
    },
}

impl<E: std::error::Error> NewtonFailure<E> {
    /// Evaluations of the map the failed iteration made (the last one included, even when it
    /// left the domain): one per iteration started.
    pub fn evaluations(&self) -> usize {
        match self {
            NewtonFailure::Singular { iteration, .. }
            | NewtonFailure::Diverged { iteration, .. }
            | NewtonFailure::Domain { iteration, .. }
            | NewtonFailure::NonFinite { iteration, .. } => iteration + 1,
            NewtonFailure::NoConvergence { iterations, .. } => iterations + 1,
        }
    }
}

/// Newton's method with a configuration.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Newton {
    pub config: NewtonConfig,
}

/// `max |v_i|`, infinite when any entry is NaN (so a NaN residual never counts as small).
pub fn max_norm(v: &DVector<f64>) -> f64 {
    v.iter().fold(0.0, |m, x| {
        if x.is_nan() {
            f64::INFINITY
        } else {
            m.max(x.abs())
        }
    })
}

impl Newton {
    pub fn new(config: NewtonConfig) -> Self {
        Newton { config }
    }

    /// Solve `F(p, u) = 0` from `u0`.
    pub fn solve<M: ParametrisedMap>(
        &self,
        map: &M,
        p: &DVector<f64>,
        u0: &DVector<f64>,
    ) -> Result<NewtonSolution, NewtonFailure<M::Error>> {
        self.solve_linearised(map, p, u0).map(|(sol, _)| sol)
    }

    /// [`Newton::solve`], handing back the linearisation at the answer too: the iteration
    /// computed it to test convergence, and a caller that needs `F_u` and `F_p` there (the
    /// next tangent of a continuation) would otherwise evaluate the map again at the same
    /// point, for the same bits. The iteration made `iterations + 1` evaluations.
    pub fn solve_linearised<M: ParametrisedMap>(
        &self,
        map: &M,
        p: &DVector<f64>,
        u0: &DVector<f64>,
    ) -> Result<(NewtonSolution, Linearised), NewtonFailure<M::Error>> {
        self.with_linearisation(map, p, u0, true, &mut 0)
    }

    /// [`Newton::solve`] for an answer whose Jacobian nobody reads (the end of a
    /// continuation): where quadratic convergence predicts that the next iterate meets the
    /// tolerance, it is tested on the residual alone, a third of a linearisation for the
    /// target maps; a wrong guess costs that residual and goes on as [`Newton::solve`]. The
    /// iterates, the answer and its residual are `solve`'s bit for bit (the map's `residual`
    /// is its `linearise`'s `f`); only the test that the answer's `F_u` is finite is not
    /// made. Counts every evaluation (values and linearisations) into `evaluations`.
    pub fn solve_answer_only<M: ParametrisedMap>(
        &self,
        map: &M,
        p: &DVector<f64>,
        u0: &DVector<f64>,
        evaluations: &mut usize,
    ) -> Result<NewtonSolution, NewtonFailure<M::Error>> {
        self.iterate(map, p, u0, false, evaluations)
            .map(|(sol, _)| sol)
    }

    /// [`Newton::solve_answer_only`], handing back the last linearisation the iteration
    /// computed: at the answer, or, where the answer was tested on its residual alone, at the
    /// iterate one Newton step before it. For a continuation's next tangent predictor, which a
    /// linearisation that close serves as well as the answer's (it is off by the last step,
    /// the square root of the tolerance or less where the guess is taken), at a quarter of
    /// the cost. The iterates and the answer are `solve`'s bit for bit.
    pub fn solve_linearised_near<M: ParametrisedMap>(
        &self,
        map: &M,
        p: &DVector<f64>,
        u0: &DVector<f64>,
        evaluations: &mut usize,
    ) -> Result<(NewtonSolution, Linearised), NewtonFailure<M::Error>> {
        self.with_linearisation(map, p, u0, false, evaluations)
    }

    /// The iteration with the linearisation it hands back.
    fn with_linearisation<M: ParametrisedMap>(
        &self,
        map: &M,
        p: &DVector<f64>,
        u0: &DVector<f64>,
        answer_jacobian: bool,
        evaluations: &mut usize,
    ) -> Result<(NewtonSolution, Linearised), NewtonFailure<M::Error>> {
        match self.iterate(map, p, u0, answer_jacobian, evaluations)? {
            (sol, Some(lin)) => Ok((sol, lin)),
            // Every return carries one (with the answer's Jacobian asked for, every
            // evaluation is a linearisation; the guess needs two residuals, hence two
            // linearisations before it): this arm only keeps the types total.
            (sol, None) => {
                let iteration = sol.iterations;
                *evaluations += 1;
                map.linearise(p, &sol.u)
                    .map(|lin| (sol, lin))
                    .map_err(|error| NewtonFailure::Domain { iteration, error })
            }
        }
    }

    /// The iteration; the answer's linearisation comes back when `answer_jacobian` (then
    /// every evaluation is a linearisation), else the last one computed (at the answer, or
    /// one Newton step before it where the answer was tested on its residual alone).
    fn iterate<M: ParametrisedMap>(
        &self,
        map: &M,
        p: &DVector<f64>,
        u0: &DVector<f64>,
        answer_jacobian: bool,
        evaluations: &mut usize,
    ) -> Result<(NewtonSolution, Option<Linearised>), NewtonFailure<M::Error>> {
        let c = &self.config;
        let mut u = u0.clone();
        let mut initial = None;
        let mut iteration = 0;
        // The last two residuals, for the guess that the next iterate converges.
        let mut history: (Option<f64>, Option<f64>) = (None, None);
        let mut last_lin: Option<Linearised> = None;
        loop {
            if let (false, (Some(before), Some(last))) = (answer_jacobian, history) {
                // Quadratic convergence: r_{k+1} ≈ r_k (r_k / r_{k-1})².
                let predicted = last * (last / before) * (last / before);
                if predicted <= c.tolerance {
                    *evaluations += 1;
                    if let Ok(f) = map.residual(p, &u) {
                        let residual = max_norm(&f);
                        if residual <= c.tolerance {
                            return Ok((
                                NewtonSolution {
                                    u,
                                    residual,
                                    iterations: iteration,
                                },
                                last_lin,
                            ));
                        }
                    }
                    // Not converged after all (or outside the domain): on as without the guess.
                }
            }
            *evaluations += 1;
            let lin = map
                .linearise(p, &u)
                .map_err(|error| NewtonFailure::Domain { iteration, error })?;
            let residual = max_norm(&lin.f);
            if !residual.is_finite() {
                return Err(NewtonFailure::NonFinite {
                    iteration,
                    what: "residual",
                });
            }
            if !lin.f_u.iter().all(|v| v.is_finite()) {
                return Err(NewtonFailure::NonFinite {
                    iteration,
                    what: "Jacobian",
                });
            }
            if residual <= c.tolerance {
                return Ok((
                    NewtonSolution {
                        u,
                        residual,
                        iterations: iteration,
                    },
                    Some(lin),
                ));
            }
            history = (history.1, Some(residual));
            let r0 = *initial.get_or_insert(residual);
            if !(residual <= c.divergence * r0.max(c.tolerance)) {
                return Err(NewtonFailure::Diverged {
                    iteration,
                    residual,
                });
            }
            if iteration == c.max_iterations {
                return Err(NewtonFailure::NoConvergence {
                    iterations: iteration,
                    residual,
                });
            }
            let singular = |lin: &Linearised| {
                // The Jacobian was checked finite above: its decomposition is bounded.
                let s = singular_values(&lin.f_u).unwrap_or_default();
                let (max, min) = (
                    s.first().copied().unwrap_or(0.0),
                    s.last().copied().unwrap_or(0.0),
                );
                NewtonFailure::Singular {
                    iteration,
                    sigma_min: min,
                    inverse_condition: if max > 0.0 { min / max } else { 0.0 },
                }
            };
            let step = lin
                .f_u
                .clone()
                .lu()
                .solve(&lin.f)
                .ok_or_else(|| singular(&lin))?;
            if !step.iter().all(|v| v.is_finite()) {
                return Err(singular(&lin));
            }
            // Near-singular systems solve "successfully" into garbage: test the condition
            // only when the step is suspiciously large, to keep the common path cheap.
            if step.norm() > 1e3 * (1.0 + u.norm()) && inverse_condition(&lin.f_u) < c.singular {
                return Err(singular(&lin));
            }
            u -= step;
            iteration += 1;
            last_lin = Some(lin);
        }
    }
}
