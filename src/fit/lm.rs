//! Levenberg–Marquardt on nalgebra's SVD, written here because the `levenberg-marquardt`
//! crate and argmin build on nalgebra 0.34, not the crate's 0.35 (ARCHITECTURE.md).
//!
//! Minimises `chi2(a) = |r(a)|^2` given `r` and `J = dr/da`: each iteration solves the
//! damped least-squares problem `min |J δ + r|^2 + λ |D δ|^2` (Marquardt's scaling `D` from
//! the columns of `J`) through `solve::least_squares`, projects onto the box bounds, and
//! accepts the step only if `chi2` falls. Every loop is bounded. It owns the iteration and
//! its stopping rule; it knows nothing of control laws.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use crate::solve::least_squares;

/// Why the iteration stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// The last accepted step was below `xtol` relative to the parameters.
    SmallStep,
    /// `chi2` fell by less than `ftol` of itself.
    SmallDecrease,
    /// `J^T r` vanished: a stationary point.
    Gradient,
    /// The residuals vanished (to rounding): the data are fitted exactly.
    ZeroResidual,
    /// No damping found a lower `chi2`: a minimum to the precision of the predictions.
    NoDecrease,
    /// The iteration bound was reached.
    MaxIterations,
}

impl Stop {
    pub fn describe(self) -> &'static str {
        match self {
            Stop::SmallStep => "the step fell below the parameter tolerance",
            Stop::SmallDecrease => {
                "chi-square stopped decreasing (relative change below tolerance)"
            }
            Stop::Gradient => "the gradient of chi-square vanished",
            Stop::ZeroResidual => "the residuals vanished: the data are fitted exactly",
            Stop::NoDecrease => "no damped step lowers chi-square further",
            Stop::MaxIterations => "the iteration limit was reached",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LmConfig {
    pub max_iterations: usize,
    /// Relative step tolerance.
    pub xtol: f64,
    /// Relative chi-square decrease tolerance.
    pub ftol: f64,
}

impl Default for LmConfig {
    fn default() -> Self {
        LmConfig {
            max_iterations: 50,
            xtol: 1e-10,
            ftol: 1e-12,
        }
    }
}

/// The end of one minimisation.
#[derive(Debug, Clone, PartialEq)]
pub struct LmResult {
    pub x: Vec<f64>,
    pub chi2: f64,
    pub iterations: usize,
    /// Evaluations of the residuals (each one law solve per observation).
    pub evaluations: usize,
    pub stop: Stop,
}

/// Residuals at a point.
pub struct Evaluated {
    pub r: DVector<f64>,
    /// `dr/da`.
    pub j: DMatrix<f64>,
    /// The set of residuals changed at this point (an observation left its law's domain
    /// and is out from now on): chi-square values from before do not compare.
    pub reset: bool,
}

/// Residuals and their Jacobian at a point, or `None` where they cannot be evaluated. The
/// flag allows the evaluator to shrink its set of residuals (leave out observations whose
/// law fails here): the loop allows it only for a step already damped [`DROP_AFTER`] times,
/// or after [`DROP_AFTER`] iterations in a row whose full step it refused, so a wild trial
/// step never costs an observation.
pub type Evaluator<'a> = dyn FnMut(&[f64], bool) -> Option<Evaluated> + 'a;

/// Refused trial steps within one iteration before observations may be left out; also the
/// iterations in a row whose first trial the evaluator refused (`None`) while a damped one
/// was accepted. Such an iterate creeps towards a point where the residuals cannot be
/// evaluated (an observation's law ends there), each iteration paying two evaluations for a
/// fraction of the step; from then on the first trial may leave that observation out.
pub const DROP_AFTER: usize = 3;

/// Bounds on each parameter.
pub type Bounds = [(Option<f64>, Option<f64>)];

fn project(x: &mut [f64], bounds: &Bounds) {
    for (v, (lo, hi)) in x.iter_mut().zip(bounds) {
        if let Some(l) = lo {
            *v = v.max(*l);
        }
        if let Some(h) = hi {
            *v = v.min(*h);
        }
    }
}

/// Minimise from `start`. `eval` returns `(r, J)` or `None` where the residuals cannot be
/// evaluated: such a step is refused like one that raises `chi2`. A trial point that
/// changes the set of residuals (`reset`) is compared after re-evaluating the current point
/// on the new set. `None` at the start is returned as `None`.
pub fn minimise(
    start: &[f64],
    bounds: &Bounds,
    config: &LmConfig,
    eval: &mut Evaluator,
) -> Option<LmResult> {
    let mut x = start.to_vec();
    project(&mut x, bounds);
    let first = eval(&x, true)?;
    let (mut r, mut j) = (first.r, first.j);
    let mut evaluations = 1;
    let mut chi2 = r.norm_squared();
    let mut lambda: f64 = 1e-3;
    let np = x.len();
    let tiny = f64::MIN_POSITIVE.sqrt();
    let mut refused_in_a_row = 0;
    for iteration in 0..config.max_iterations {
        if chi2 <= tiny * r.len() as f64 {
            return Some(LmResult {
                x,
                chi2,
                iterations: iteration,
                evaluations,
                stop: Stop::ZeroResidual,
            });
        }
        let g = j.transpose() * &r;
        let gscale = j.column_iter().map(|c| c.norm()).fold(0.0f64, f64::max) * r.norm();
        if g.amax() <= 1e-15 * gscale || gscale == 0.0 {
            return Some(LmResult {
                x,
                chi2,
                iterations: iteration,
                evaluations,
                stop: Stop::Gradient,
            });
        }
        // Marquardt's scaling: the column norms of J (a zero column keeps the unit scale,
        // so a parameter the data cannot see is held, not thrown).
        let d: Vec<f64> = j
            .column_iter()
            .map(|c| {
                let n = c.norm();
                if n > 0.0 { n } else { 1.0 }
            })
            .collect();
        let mut accepted = None;
        let mut refused_first = false;
        for attempt in 0..16 {
            let mut a = DMatrix::zeros(r.len() + np, np);
            a.view_mut((0, 0), (r.len(), np)).copy_from(&j);
            let mut b = DVector::zeros(r.len() + np);
            b.rows_mut(0, r.len()).copy_from(&(-&r));
            for k in 0..np {
                a[(r.len() + k, k)] = lambda.sqrt() * d[k];
            }
            let Ok(delta) = least_squares(&a, &b, 1e-14) else {
                lambda *= 10.0;
                continue;
            };
            let mut trial: Vec<f64> = x.iter().zip(delta.iter()).map(|(v, s)| v + s).collect();
            project(&mut trial, bounds);
            let step: Vec<f64> = trial.iter().zip(&x).map(|(t, v)| t - v).collect();
            if step.iter().all(|s| *s == 0.0) {
                break;
            }
            // The decrease the linear model predicts, `|r|^2 - |r + J step|^2` (written
            // without the cancellation). Once a trial has been refused, a damped one whose
            // predicted decrease is below the decrease tolerance is not evaluated: it could
            // not pass the test of a small decrease, at the precision of the predictions its
            // chi-square is noise, and damping more only shrinks it (on a large data set each
            // such trial is a pass over every observation).
            if attempt > 0 {
                let jd = &j * DVector::from_column_slice(&step);
                let predicted = -(2.0 * r.dot(&jd) + jd.norm_squared());
                if predicted <= config.ftol * chi2 {
                    break;
                }
            }
            evaluations += 1;
            let may_drop = attempt >= DROP_AFTER || refused_in_a_row >= DROP_AFTER;
            let evaluated = eval(&trial, may_drop);
            if attempt == 0 && evaluated.is_none() {
                refused_first = true;
            }
            match evaluated {
                Some(e) if e.reset => {
                    // The current point on the smaller set of residuals, then the same
                    // comparison.
                    evaluations += 1;
                    let Some(now) = eval(&x, true) else { break };
                    r = now.r;
                    j = now.j;
                    chi2 = r.norm_squared();
                    if e.r.norm_squared() < chi2 && e.r.len() == r.len() {
                        accepted = Some((trial, step, e.r, e.j));
                        break;
                    }
                    lambda *= 10.0;
                }
                Some(e) if e.r.norm_squared() < chi2 => {
                    accepted = Some((trial, step, e.r, e.j));
                    break;
                }
                _ => lambda *= 10.0,
            }
        }
        let Some((trial, step, rt, jt)) = accepted else {
            return Some(LmResult {
                x,
                chi2,
                iterations: iteration,
                evaluations,
                stop: Stop::NoDecrease,
            });
        };
        refused_in_a_row = if refused_first {
            refused_in_a_row + 1
        } else {
            0
        };
        let chi2_new = rt.norm_squared();
        let small_step = step
            .iter()
            .zip(&trial)
            .all(|(s, v)| s.abs() <= config.xtol * (v.abs() + config.xtol));
        let small_decrease = chi2 - chi2_new <= config.ftol * chi2_new;
        x = trial;
        r = rt;
        j = jt;
        chi2 = chi2_new;
        lambda = (lambda / 10.0).max(1e-12);
        if small_step {
            return Some(LmResult {
                x,
                chi2,
                iterations: iteration + 1,
                evaluations,
                stop: Stop::SmallStep,
            });
        }
        if small_decrease {
            return Some(LmResult {
                x,
                chi2,
                iterations: iteration + 1,
                evaluations,
                stop: Stop::SmallDecrease,
            });
        }
    }
    Some(LmResult {
        x,
        chi2,
        iterations: config.max_iterations,
        evaluations,
        stop: Stop::MaxIterations,
    })
}
