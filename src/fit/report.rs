//! The weighted least-squares fit of a problem's `fit` parameters to observations and its
//! report, in the spirit of lmfit's: estimates with standard errors, correlations, reduced
//! chi-square, AIC and BIC, the singular values of the weighted sensitivity matrix with the
//! parameter combinations the data cannot see, per-observation residuals, and observations
//! whose maneuver leaves the law's domain (reported, never dropped silently). Also the
//! ranking of candidate specs fitted to the same data (`--compare`).
//!
//! Owns the statistics and the multi-start driver; observations run in parallel (rayon)
//! with each observation's result in its own slot, so the result never depends on the
//! thread count. It must not render.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::data::Observations;
use super::lm::{self, LmConfig, Stop};
use super::map::FitMap;
use super::predict::{Prediction, Warm, predict};
use crate::lower::LowerError;
use crate::solve::svd_right;

/// Below this ratio to the largest singular value of the (parameter-scaled) weighted
/// sensitivity matrix, a direction of the parameters is unidentifiable.
pub const IDENTIFIABLE: f64 = 1e-8;

/// Correlations at or below this magnitude are left out of the text report (lmfit's 0.1).
pub const SHOWN_CORRELATION: f64 = 0.1;

/// Settings of a fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FitOptions {
    /// How many starts: the declared one, then deterministic others inside the bounds.
    pub starts: usize,
    pub lm: LmConfig,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            starts: 3,
            lm: LmConfig::default(),
        }
    }
}

/// Why no fit could be made.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FitError {
    #[error(
        "problem `{0}` declares no parameters: add a `fit {{ a = 0 }}` block and use its names in synergies or criteria"
    )]
    NoParams(String),
    /// A parameter value at which the spec is wrong at its reference (a synergy that does
    /// not hold there for every value of its parameters).
    #[error("at {values}: {error}")]
    Lower {
        values: String,
        error: Box<LowerError>,
    },
    #[error(
        "every observation leaves the law's domain at every start (first: line {line}: {reason})"
    )]
    AllOutside { line: u64, reason: String },
    #[error("{0}")]
    Numerics(String),
}

/// One fitted parameter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Estimate {
    pub name: String,
    /// SI.
    pub value: f64,
    /// One standard error (SI); absent when the parameter is unidentifiable.
    pub stderr: Option<f64>,
    /// The SI dimension of the parameter, e.g. `dimensionless (a plain number or rad)`.
    pub dimension: String,
    pub start: f64,
    pub lower: Option<f64>,
    pub upper: Option<f64>,
    /// The estimate sits on a bound (its standard error then describes the interior).
    pub at_bound: bool,
    pub identifiable: bool,
}

/// A correlation between two identifiable parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Correlation {
    pub a: String,
    pub b: String,
    pub value: f64,
}

/// A combination of parameters the data do not constrain.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Unidentifiable {
    pub singular_value: f64,
    /// `(parameter, coefficient)` of the unit direction, in each parameter's scale
    /// ([`FitReport::scales`]); coefficients below 1e-3 left out.
    pub combination: Vec<(String, f64)>,
    /// The same, readable: `1 b`, `0.707 a - 0.707 b`.
    pub text: String,
}

/// One observation's residuals at the estimate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Residuals {
    /// Its line in the CSV.
    pub line: u64,
    /// Observed minus predicted, per quantity (SI, radians).
    pub residuals: Vec<f64>,
    /// The same over the standard deviations.
    pub normalized: Vec<f64>,
    /// Its contribution to chi-square.
    pub chi_square: f64,
}

/// An observation whose maneuver has no law at the parameters (left out of the sums).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Outside {
    pub line: u64,
    pub reason: String,
}

/// One start of the multi-start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartRun {
    pub start: Vec<f64>,
    /// Absent when no observation had a law at the start.
    pub end: Option<Vec<f64>>,
    pub chi_square: Option<f64>,
    pub iterations: usize,
    pub stop: Option<Stop>,
    /// Observations that left their law's domain during this run.
    pub outside: usize,
    /// Observations in the sums at its end.
    pub observations: usize,
    /// Whether it ran on an evenly spaced subsample of a large data set (the starts'
    /// exploration, or a refinement stage on 1000, 10,000, … before all), not on all
    /// observations.
    pub subsample: bool,
}

/// The fit report (`slipc fit --json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitReport {
    pub schema: u32,
    pub problem: String,
    /// The observed quantities (column names) and their SI units.
    pub quantities: Vec<String>,
    pub units: Vec<String>,
    pub observations: usize,
    /// Observations in the sums (the others are in `outside`).
    pub used: usize,
    /// Residuals in the sums: used observations times quantities.
    pub points: usize,
    pub parameters: Vec<Estimate>,
    pub chi_square: f64,
    pub degrees_of_freedom: usize,
    /// chi-square per degree of freedom; absent with no degree of freedom.
    pub reduced_chi_square: Option<f64>,
    /// `n ln(chi2/n) + 2k` (lmfit's).
    pub aic: f64,
    /// `n ln(chi2/n) + k ln n`.
    pub bic: f64,
    /// Whether every quantity had a standard deviation; if not, the covariance is scaled by
    /// the reduced chi-square (lmfit's `scale_covar`).
    pub sigma_given: bool,
    /// Correlation matrix, parameters in order; `null` where a parameter is unidentifiable.
    pub correlation: Vec<Vec<Option<f64>>>,
    /// The pairs with |correlation| above 0.1.
    pub correlations: Vec<Correlation>,
    /// Each parameter's scale for the singular values: its bound interval, else
    /// max(|value|, 1) (SI).
    pub scales: Vec<f64>,
    /// Singular values of the weighted sensitivity matrix `dr/da` with columns in those
    /// scales, largest first.
    pub singular_values: Vec<f64>,
    pub unidentifiable: Vec<Unidentifiable>,
    pub iterations: usize,
    pub evaluations: usize,
    pub stop: Stop,
    pub stop_reason: &'static str,
    pub starts: Vec<StartRun>,
    pub residuals: Vec<Residuals>,
    pub outside: Vec<Outside>,
}

/// One prediction per observation, or why its law could not be solved.
type Predictions = Vec<Result<Prediction, String>>;

/// Everything the observations give at one parameter value.
struct Evaluation {
    predictions: Predictions,
}

/// Solve the law of every observation in `only` (all if `None`) at the parameters of `map`,
/// in parallel, each observation warm-started from its own last solution.
fn evaluate<M: FitMap>(
    map: &M,
    obs: &Observations<M::Row>,
    warm: &mut [Option<Warm>],
    only: Option<&[bool]>,
) -> Evaluation {
    let predictions = obs
        .rows
        .par_iter()
        .zip(warm.par_iter_mut())
        .enumerate()
        .map(|(i, (row, w))| {
            if only.is_some_and(|u| !u[i]) {
                return Err("left out at this start".to_string());
            }
            let x0 = M::start_of(&row.x0);
            match predict(map, &x0, &obs.quantities, w.as_ref()) {
                Ok((p, next)) => {
                    *w = Some(next);
                    Ok(p)
                }
                Err(e) => Err(e),
            }
        })
        .collect();
    Evaluation { predictions }
}

/// [`evaluate`] at the parameters `a` of `map`, taking each prediction `known` holds at the
/// same parameters (`known.0 == a`) instead of solving it again. Solving it again would be
/// Newton from its own last solution, which stops there at once, so the reuse changes no bit;
/// on a large data set it saves a pass over every observation.
fn evaluate_reusing<M: FitMap>(
    map: &M,
    obs: &Observations<M::Row>,
    warm: &mut [Option<Warm>],
    only: Option<&[bool]>,
    a: &[f64],
    known: Option<&(Vec<f64>, Predictions)>,
) -> Evaluation {
    let Some((_, known)) = known.filter(|(at, _)| at.as_slice() == a) else {
        return evaluate(map, obs, warm, only);
    };
    let wanted = |i: usize| only.is_none_or(|u| u[i]);
    let todo: Vec<bool> = known
        .iter()
        .enumerate()
        .map(|(i, k)| k.is_err() && wanted(i))
        .collect();
    let mut ev = evaluate(map, obs, warm, Some(&todo));
    for (i, (p, k)) in ev.predictions.iter_mut().zip(known).enumerate() {
        if k.is_ok() && wanted(i) {
            *p = k.clone();
        }
    }
    ev
}

/// Weighted residuals `(y - pred)/sigma` and their Jacobian over the `used` observations,
/// in row order; `None` if one of them failed.
fn stack<X>(
    obs: &Observations<X>,
    ev: &Evaluation,
    used: &[bool],
    np: usize,
) -> Option<(DVector<f64>, DMatrix<f64>)> {
    let nq = obs.quantities.len();
    let n = used.iter().filter(|u| **u).count() * nq;
    let mut r = DVector::zeros(n);
    let mut j = DMatrix::zeros(n, np);
    let mut k = 0;
    for ((row, p), _) in obs
        .rows
        .iter()
        .zip(&ev.predictions)
        .zip(used)
        .filter(|(_, u)| **u)
    {
        let p = p.as_ref().ok()?;
        for q in 0..nq {
            let s = row.sigmas[q];
            r[k] = (row.values[q] - p.values[q]) / s;
            for c in 0..np {
                j[(k, c)] = -p.d_params[(q, c)] / s;
            }
            k += 1;
        }
    }
    Some((r, j))
}

fn values_text<M: FitMap>(map: &M, a: &[f64]) -> String {
    map.fit_params()
        .iter()
        .zip(a)
        .map(|(p, v)| format!("{} = {v}", p.name))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The deterministic starts: the declared one, then points at fixed fractions of each
/// bounded interval (or offsets of max(|start|, 1) for an unbounded parameter).
pub fn starts<M: FitMap>(map: &M, count: usize) -> Vec<Vec<f64>> {
    const FRACTIONS: [f64; 6] = [0.25, 0.75, 0.125, 0.875, 0.375, 0.625];
    let mut out = vec![map.fit_params().iter().map(|p| p.start).collect::<Vec<_>>()];
    for f in FRACTIONS.iter().take(count.saturating_sub(1)) {
        out.push(
            map.fit_params()
                .iter()
                .map(|p| match (p.lower, p.upper) {
                    (Some(l), Some(h)) => l + f * (h - l),
                    _ => p.start + (2.0 * f - 1.0) * p.start.abs().max(1.0),
                })
                .collect(),
        );
    }
    out
}

/// The law of `map` predicts, for the parameters `a`, the observations: solve all.
pub fn predictions_at<M: FitMap>(
    map: &M,
    obs: &Observations<M::Row>,
    a: &[f64],
) -> Result<Vec<Result<Prediction, String>>, FitError> {
    let m = map.at_params(a).map_err(|error| FitError::Lower {
        values: values_text(map, a),
        error: Box::new(error),
    })?;
    let mut warm = vec![None; obs.rows.len()];
    Ok(evaluate(&m, obs, &mut warm, None).predictions)
}

/// Above this many observations the starts explore on an evenly spaced subsample of
/// [`EXPLORE`] of them, and only the best start's end is refined: on ever
/// larger subsets, then on all.
pub const EXPLORE: usize = 100;

/// One Levenberg–Marquardt run over the observations in `candidates`.
struct Run {
    result: Option<lm::LmResult>,
    /// Observations in the sums at the end.
    used: Vec<bool>,
    /// Observations that left their law's domain during the run: line and reason.
    left: Vec<(u64, String)>,
    /// Each observation's last solution, to follow the law from.
    warm: Vec<Option<Warm>>,
    /// The evaluation with the least chi-square (the minimiser's answer when it equals
    /// `result.x`): its predictions, so the report need not solve every law once more.
    best: Option<(Vec<f64>, Predictions)>,
}

fn run_lm<M: FitMap>(
    map: &M,
    obs: &Observations<M::Row>,
    candidates: &[bool],
    start: &[f64],
    opts: &FitOptions,
) -> Result<Run, FitError> {
    run_lm_from(
        map,
        obs,
        candidates,
        start,
        opts,
        vec![None; obs.rows.len()],
        None,
    )
}

/// [`run_lm`] with each observation's last solution `warm` (from an earlier run of the same
/// fit): an observation solved before is followed from it, not continued from the reference
/// again. `known` holds predictions at some parameters (an earlier run's best evaluation):
/// the first evaluation takes them where it is at those parameters.
fn run_lm_from<M: FitMap>(
    map: &M,
    obs: &Observations<M::Row>,
    candidates: &[bool],
    start: &[f64],
    opts: &FitOptions,
    mut warm: Vec<Option<Warm>>,
    mut known: Option<(Vec<f64>, Predictions)>,
) -> Result<Run, FitError> {
    let np = map.fit_params().len();
    let bounds: Vec<(Option<f64>, Option<f64>)> = map
        .fit_params()
        .iter()
        .map(|p| (p.lower, p.upper))
        .collect();
    let mut lower_error: Option<FitError> = None;
    let mut used = candidates.to_vec();
    let mut left: Vec<(u64, String)> = Vec::new();
    let mut best: Option<(f64, Vec<f64>, Predictions)> = None;
    let result = lm::minimise(
        start,
        &bounds,
        &opts.lm,
        &mut |a: &[f64], may_drop: bool| {
            let m = match map.at_params(a) {
                Ok(m) => m,
                Err(error) => {
                    lower_error.get_or_insert(FitError::Lower {
                        values: values_text(map, a),
                        error: Box::new(error),
                    });
                    return None;
                }
            };
            if !regular_at_reference(&m) {
                // Condition 3 fails at the reference for these values: no observation has
                // a law here, and finding that out one continuation at a time is costly.
                return None;
            }
            let ev = evaluate_reusing(&m, obs, &mut warm, Some(&used), a, known.take().as_ref());
            let fails = ev
                .predictions
                .iter()
                .zip(&used)
                .any(|(p, u)| *u && p.is_err());
            if fails && !may_drop {
                return None;
            }
            let mut reset = false;
            for (i, p) in ev.predictions.iter().enumerate() {
                if let (true, Err(e)) = (used[i], p) {
                    used[i] = false;
                    reset = true;
                    left.push((obs.rows[i].line, format!("at {}: {e}", values_text(map, a))));
                }
            }
            if !used.iter().any(|x| *x) {
                return None;
            }
            let (r, j) = stack(obs, &ev, &used, np)?;
            let chi2 = r.norm_squared();
            if reset {
                // The sums changed their rows: earlier evaluations do not compare.
                best = None;
            }
            if best.as_ref().is_none_or(|(c, _, _)| chi2 < *c) {
                best = Some((chi2, a.to_vec(), ev.predictions));
            }
            Some(lm::Evaluated { r, j, reset })
        },
    );
    if let Some(e) = lower_error {
        return Err(e);
    }
    Ok(Run {
        result,
        used,
        left,
        warm,
        best: best.map(|(_, a, p)| (a, p)),
    })
}

/// Whether `dF/dU` (rows scaled) is regular at the reference: condition 3 of the implicit
/// function theorem, decided as `slipc check` decides it.
fn regular_at_reference<M: FitMap>(m: &M) -> bool {
    let Ok(j) = m.jacobians_at(&m.reference_start(), m.reference_u()) else {
        return false;
    };
    let s = m.scales();
    let mut f_u = M::f_u_of(&j).clone();
    for i in 0..f_u.nrows() {
        f_u.row_mut(i).scale_mut(s[i]);
    }
    crate::solve::inverse_condition(&f_u) > crate::deadbeat::conditions::RANK_TOLERANCE
}

fn start_run(start: &[f64], run: &Run, subsample: bool) -> StartRun {
    let r = run.result.as_ref();
    StartRun {
        start: start.to_vec(),
        end: r.map(|r| r.x.clone()),
        chi_square: r.map(|r| r.chi2),
        iterations: r.map_or(0, |r| r.iterations),
        stop: r.map(|r| r.stop),
        outside: run.left.len(),
        observations: run.used.iter().filter(|u| **u).count(),
        subsample,
    }
}

/// One start of the multi-start run on its own (`starts[index]` of [`starts`]): what
/// [`fit_from_starts`] needs of it to make the report [`fit`] makes, so the starts can run in
/// other processes (Python's executors) and come back in any order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartOutcome {
    pub index: usize,
    pub run: StartRun,
    /// Evaluations of the residuals it made (1 when the minimiser never started).
    pub evaluations: usize,
    /// The first observation that left its law's domain during the run: line and reason.
    pub first_left: Option<(u64, String)>,
}

/// The observations the starts explore on: all, or an evenly spaced subsample of a large
/// data set; and whether it is a subsample.
fn explore_set(n: usize) -> (Vec<bool>, bool) {
    if n > 2 * EXPLORE {
        (spaced(n, EXPLORE), true)
    } else {
        (vec![true; n], false)
    }
}

/// `m` of `n` observations, evenly spaced (`m <= n`; `n` is at most
/// `data::MAX_ROWS`, so `i * m` cannot overflow).
fn spaced(n: usize, m: usize) -> Vec<bool> {
    (0..n).map(|i| i * m % n < m).collect()
}

/// Each refinement stage after the exploration takes this many times the observations of
/// the last.
pub const LADDER: usize = 10;

/// The sizes of the refinement stages of `n` observations after a subsample's exploration:
/// `EXPLORE` times powers of [`LADDER`] while at most half of `n`, then `n` itself.
fn ladder(n: usize) -> Vec<usize> {
    let mut sizes = Vec::new();
    let mut m = EXPLORE * LADDER;
    while 2 * m <= n {
        sizes.push(m);
        m *= LADDER;
    }
    sizes.push(n);
    sizes
}

fn outcome(index: usize, start: &[f64], run: &Run, subsample: bool) -> StartOutcome {
    StartOutcome {
        index,
        run: start_run(start, run, subsample),
        evaluations: run.result.as_ref().map_or(1, |r| r.evaluations),
        first_left: run.left.first().cloned(),
    }
}

/// Whether start `o` ends better than the best so far, `best`: it keeps more observations,
/// or as many with a lower chi-square (the earlier start wins a tie).
fn better(o: &StartOutcome, best: Option<&StartOutcome>) -> bool {
    let Some(chi2) = o.run.chi_square else {
        return false;
    };
    let key = (o.run.observations, -chi2);
    best.is_none_or(|b| {
        let bk = (
            b.run.observations,
            -b.run.chi_square.unwrap_or(f64::INFINITY),
        );
        key.0 > bk.0 || (key.0 == bk.0 && key.1 > bk.1)
    })
}

/// How many starts a fit under `opts` runs.
pub fn start_count<M: FitMap>(map: &M, opts: &FitOptions) -> usize {
    starts(map, opts.starts.max(1)).len()
}

/// Start `index` of the multi-start of [`fit`], run on its own.
pub fn fit_start<M: FitMap>(
    map: &M,
    obs: &Observations<M::Row>,
    opts: &FitOptions,
    index: usize,
) -> Result<StartOutcome, FitError> {
    if map.fit_params().is_empty() {
        return Err(FitError::NoParams(map.problem_name().to_string()));
    }
    let all = starts(map, opts.starts.max(1));
    let Some(start) = all.get(index) else {
        return Err(FitError::Numerics(format!(
            "start {index} of a multi-start of {}: no such start",
            all.len()
        )));
    };
    let (explore, subsample) = explore_set(obs.rows.len());
    let run = run_lm(map, obs, &explore, start, opts)?;
    Ok(outcome(index, start, &run, subsample))
}

/// The report of [`fit`] from its starts' outcomes ([`fit_start`], in any order): the same
/// report bit for bit. The best start is run once more here (deterministically, so to the
/// same end) for what its refinement continues from. Outcomes that are not exactly the
/// starts `0..start_count` once each are refused.
pub fn fit_from_starts<M: FitMap>(
    map: &M,
    obs: &Observations<M::Row>,
    opts: &FitOptions,
    mut outcomes: Vec<StartOutcome>,
) -> Result<FitReport, FitError> {
    if map.fit_params().is_empty() {
        return Err(FitError::NoParams(map.problem_name().to_string()));
    }
    outcomes.sort_by_key(|o| o.index);
    let want = start_count(map, opts);
    let got: Vec<usize> = outcomes.iter().map(|o| o.index).collect();
    if got != (0..want).collect::<Vec<_>>() {
        return Err(FitError::Numerics(format!(
            "the starts' outcomes are starts {got:?}, not each of the {want} starts once"
        )));
    }
    let all = starts(map, opts.starts.max(1));
    for o in &outcomes {
        if o.run.start != all[o.index] {
            return Err(FitError::Numerics(format!(
                "start {} was run from {:?}, not from this fit's start {:?} (another spec, problem or data)",
                o.index, o.run.start, all[o.index]
            )));
        }
    }
    finish(map, obs, opts, outcomes, None)
}

/// Fit the `fit` parameters of `map`'s problem to `obs`.
pub fn fit<M: FitMap>(
    map: &M,
    obs: &Observations<M::Row>,
    opts: &FitOptions,
) -> Result<FitReport, FitError> {
    if map.fit_params().is_empty() {
        return Err(FitError::NoParams(map.problem_name().to_string()));
    }
    let (explore, subsample) = explore_set(obs.rows.len());
    let mut outcomes: Vec<StartOutcome> = Vec::new();
    let mut best: Option<(usize, Run)> = None;
    for (k, start) in starts(map, opts.starts.max(1)).into_iter().enumerate() {
        let run = run_lm(map, obs, &explore, &start, opts)?;
        let o = outcome(k, &start, &run, subsample);
        let so_far = best.as_ref().map(|(b, _)| &outcomes[*b]);
        if better(&o, so_far) {
            best = Some((k, run));
        }
        outcomes.push(o);
    }
    finish(map, obs, opts, outcomes, best)
}

/// The rest of a fit once every start has run: the best start's run (`best`, or run again
/// here from its start), refined on all observations after a subsample's exploration and once
/// more with the observations that have a law at the estimate, and the report.
fn finish<M: FitMap>(
    map: &M,
    obs: &Observations<M::Row>,
    opts: &FitOptions,
    outcomes: Vec<StartOutcome>,
    best: Option<(usize, Run)>,
) -> Result<FitReport, FitError> {
    let np = map.fit_params().len();
    let n = obs.rows.len();
    let all = vec![true; n];
    let (explore, subsample) = explore_set(n);
    let mut runs: Vec<StartRun> = outcomes.iter().map(|o| o.run.clone()).collect();
    let mut evaluations: usize = outcomes.iter().map(|o| o.evaluations).sum();
    let mut chosen: Option<usize> = None;
    for (k, o) in outcomes.iter().enumerate() {
        if better(o, chosen.map(|b| &outcomes[b])) {
            chosen = Some(k);
        }
    }
    let Some(chosen) = chosen else {
        let (line, reason) = outcomes
            .iter()
            .find_map(|o| o.first_left.clone())
            .unwrap_or((0, "no observation has a law".into()));
        return Err(FitError::AllOutside { line, reason });
    };
    let mut run = match best {
        Some((k, run)) if k == chosen => run,
        _ => run_lm(map, obs, &explore, &outcomes[chosen].run.start, opts)?,
    };
    let final_eval = |x: &[f64], run: &Run| -> Result<(Evaluation, Vec<Option<Warm>>), FitError> {
        // Every observation at the estimate: those of the run followed from their last
        // solution (on the branch continued from the reference), the others solved afresh
        // like `slipc solve`. Where the run's best evaluation is at the estimate, its
        // predictions are the ones of the observations it solved (one pass less over a
        // large data set).
        let m = map.at_params(x).map_err(|error| FitError::Lower {
            values: values_text(map, x),
            error: Box::new(error),
        })?;
        let mut warm = run.warm.to_vec();
        let ev = evaluate_reusing(&m, obs, &mut warm, None, x, run.best.as_ref());
        Ok((ev, warm))
    };
    let x_of = |run: &Run| run.result.as_ref().map(|r| r.x.clone()).unwrap_or_default();
    // After a subsample's exploration, refine on ever larger evenly spaced subsets, then on
    // all observations. Each stage starts where the last ended and follows every observation
    // already solved from its last solution, so the whole set gets only the last few
    // iterations (each a linear pass) and each observation is continued from the reference
    // once in the whole fit. The estimate is the full set's minimum, as before: only the
    // path to it is shorter.
    if subsample {
        for size in ladder(n) {
            let full = size == n;
            let set = if full { all.clone() } else { spaced(n, size) };
            let x = x_of(&run);
            let next = run_lm_from(map, obs, &set, &x, opts, run.warm.clone(), run.best.clone())?;
            runs.push(start_run(&x, &next, !full));
            evaluations += next.result.as_ref().map_or(1, |r| r.evaluations);
            if next.result.is_some() {
                run = next;
            }
        }
    }
    let (mut ev, warm) = final_eval(&x_of(&run), &run)?;
    // Observations that left a law's domain during the run but have one at the estimate:
    // once more with them, from the predictions just made at the estimate.
    let ok: Vec<bool> = ev.predictions.iter().map(|p| p.is_ok()).collect();
    if ok.iter().zip(&run.used).any(|(o, u)| *o && !*u) {
        let x = x_of(&run);
        let known = (x.clone(), ev.predictions.clone());
        let next = run_lm_from(map, obs, &ok, &x, opts, warm, Some(known))?;
        runs.push(start_run(&x, &next, false));
        evaluations += next.result.as_ref().map_or(1, |r| r.evaluations);
        if next.result.is_some() {
            let mut left = run.left.clone();
            left.extend(next.left.iter().cloned());
            run = Run { left, ..next };
            ev = final_eval(&x_of(&run), &run)?.0;
        }
    }
    let Some(res) = run.result.clone() else {
        return Err(FitError::Numerics("the refinement found no law".into()));
    };
    let used: Vec<bool> = run
        .used
        .iter()
        .zip(&ev.predictions)
        .map(|(u, p)| *u && p.is_ok())
        .collect();
    let (r, j) = stack(obs, &ev, &used, np)
        .ok_or_else(|| FitError::Numerics("the estimate's laws could not be re-solved".into()))?;
    // The data are bounded (`data::MAX_VALUE`, `data::MIN_SIGMA`), so this holds; a report
    // is never built on a non-finite sum all the same.
    let finite = r.iter().all(|v| v.is_finite())
        && j.iter().all(|v| v.is_finite())
        && r.norm_squared().is_finite();
    if !finite {
        return Err(FitError::Numerics(
            "the weighted residuals or their sensitivities are not finite at the estimate".into(),
        ));
    }
    Ok(build_report(
        map,
        obs,
        &res,
        (&used, &run.left),
        &ev,
        (r, j),
        runs,
        evaluations,
    ))
}

// The pieces of one fit, passed once from `fit`.
#[allow(clippy::too_many_arguments)]
fn build_report<M: FitMap>(
    map: &M,
    obs: &Observations<M::Row>,
    run: &lm::LmResult,
    (used, left): (&[bool], &[(u64, String)]),
    ev: &Evaluation,
    (r, j): (DVector<f64>, DMatrix<f64>),
    starts: Vec<StartRun>,
    evaluations: usize,
) -> FitReport {
    let params = map.fit_params();
    let np = params.len();
    let n = r.len();
    let chi2 = r.norm_squared();
    let dof = n.saturating_sub(np);
    let reduced = (dof > 0).then(|| chi2 / dof as f64);
    // ln(chi2/n) with chi2 = 0 (noise-free data fitted exactly) kept finite.
    let ln_mean = (chi2.max(f64::MIN_POSITIVE) / n.max(1) as f64).ln();
    let nf = n as f64;
    let aic = nf * ln_mean + 2.0 * np as f64;
    let bic = nf * ln_mean + np as f64 * nf.max(1.0).ln();
    let scales: Vec<f64> = params
        .iter()
        .zip(&run.x)
        .map(|(p, v)| match (p.lower, p.upper) {
            (Some(l), Some(h)) => h - l,
            _ => v.abs().max(1.0),
        })
        .collect();
    let mut js = j.clone();
    for (c, s) in scales.iter().enumerate() {
        js.column_mut(c).scale_mut(*s);
    }
    let (sv, v) = svd_right(&js).unwrap_or_else(|_| (vec![0.0; np], DMatrix::identity(np, np)));
    let smax = sv.first().copied().unwrap_or(0.0);
    let null: Vec<usize> = (0..sv.len())
        .filter(|&k| !(sv[k] > IDENTIFIABLE * smax))
        .chain(sv.len()..np)
        .collect();
    let mut identifiable = vec![true; np];
    let mut unidentifiable = Vec::new();
    for &k in &null {
        let col: Vec<f64> = (0..np)
            .map(|i| {
                if k < v.ncols() {
                    v[(i, k)]
                } else {
                    f64::from(u8::from(i == k))
                }
            })
            .collect();
        // Sign: the largest coefficient positive, so the text is stable.
        let big = col
            .iter()
            .copied()
            .fold(0.0f64, |m, c| if c.abs() > m.abs() { c } else { m });
        let sign = if big < 0.0 { -1.0 } else { 1.0 };
        let mut combination = Vec::new();
        for (i, c) in col.iter().enumerate() {
            if c.abs() > 1e-3 {
                identifiable[i] = false;
                combination.push((params[i].name.clone(), sign * c));
            }
        }
        let text = combination
            .iter()
            .enumerate()
            .map(|(t, (name, c))| {
                let mag = format!("{:.3}", c.abs());
                match (t, *c < 0.0) {
                    (0, false) => format!("{mag} {name}"),
                    (0, true) => format!("-{mag} {name}"),
                    (_, false) => format!(" + {mag} {name}"),
                    (_, true) => format!(" - {mag} {name}"),
                }
            })
            .collect::<String>();
        unidentifiable.push(Unidentifiable {
            singular_value: sv.get(k).copied().unwrap_or(0.0),
            combination,
            text,
        });
    }
    // Covariance over the identifiable directions, back in SI.
    let mut cov = DMatrix::zeros(np, np);
    for (k, s) in sv.iter().enumerate().take(v.ncols()) {
        if null.contains(&k) {
            continue;
        }
        let vk = v.column(k);
        cov += (vk * vk.transpose()) / (s * s);
    }
    for a in 0..np {
        for b in 0..np {
            cov[(a, b)] *= scales[a] * scales[b];
        }
    }
    if !obs.sigma_given
        && let Some(rc) = reduced
    {
        cov *= rc;
    }
    let stderr: Vec<Option<f64>> = (0..np)
        .map(|i| {
            let s = cov[(i, i)].max(0.0).sqrt();
            (identifiable[i] && s.is_finite()).then_some(s)
        })
        .collect();
    let mut correlation = vec![vec![None; np]; np];
    let mut correlations = Vec::new();
    for a in 0..np {
        for b in 0..np {
            if let (Some(sa), Some(sb)) = (stderr[a], stderr[b]) {
                let c = if a == b {
                    1.0
                } else if sa > 0.0 && sb > 0.0 {
                    (cov[(a, b)] / (sa * sb)).clamp(-1.0, 1.0)
                } else {
                    0.0
                };
                correlation[a][b] = Some(c);
                if b > a && c.abs() > SHOWN_CORRELATION {
                    correlations.push(Correlation {
                        a: params[a].name.clone(),
                        b: params[b].name.clone(),
                        value: c,
                    });
                }
            }
        }
    }
    let parameters = params
        .iter()
        .enumerate()
        .map(|(i, p)| Estimate {
            name: p.name.clone(),
            value: run.x[i],
            stderr: stderr[i],
            dimension: p.dim.to_string(),
            start: p.start,
            lower: p.lower,
            upper: p.upper,
            at_bound: p.lower == Some(run.x[i]) || p.upper == Some(run.x[i]),
            identifiable: identifiable[i],
        })
        .collect();
    let nq = obs.quantities.len();
    let mut residuals = Vec::new();
    let mut outside = Vec::new();
    for ((row, p), u) in obs.rows.iter().zip(&ev.predictions).zip(used) {
        match p {
            Ok(p) if *u => {
                let res: Vec<f64> = (0..nq).map(|q| row.values[q] - p.values[q]).collect();
                let nrm: Vec<f64> = res.iter().zip(&row.sigmas).map(|(r, s)| r / s).collect();
                residuals.push(Residuals {
                    line: row.line,
                    chi_square: nrm.iter().map(|x| x * x).sum(),
                    residuals: res,
                    normalized: nrm,
                });
            }
            Ok(_) => outside.push(Outside {
                line: row.line,
                reason: left.iter().find(|(l, _)| *l == row.line).map_or(
                    "left out during the fit".into(),
                    |(_, r)| {
                        format!("{r} (it has a law at the estimate, but was left out of the fit)")
                    },
                ),
            }),
            Err(e) => outside.push(Outside {
                line: row.line,
                reason: e.clone(),
            }),
        }
    }
    FitReport {
        schema: 1,
        problem: map.problem_name().to_string(),
        quantities: obs
            .quantities
            .iter()
            .map(|q| obs.columns.name(*q))
            .collect(),
        units: obs
            .quantities
            .iter()
            .map(|q| obs.columns.unit(*q))
            .collect(),
        observations: obs.rows.len(),
        used: residuals.len(),
        points: n,
        parameters,
        chi_square: chi2,
        degrees_of_freedom: dof,
        reduced_chi_square: reduced,
        aic,
        bic,
        sigma_given: obs.sigma_given,
        correlation,
        correlations,
        scales,
        singular_values: sv,
        unidentifiable,
        iterations: run.iterations,
        evaluations,
        stop: run.stop,
        stop_reason: run.stop.describe(),
        starts,
        residuals,
        outside,
    }
}

/// One candidate of `--compare`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    /// The spec file (as given).
    pub spec: String,
    pub problem: String,
    pub parameters: usize,
    pub points: usize,
    pub chi_square: f64,
    pub aic: f64,
    pub bic: f64,
    /// AIC minus the best AIC (0 for the best).
    pub delta_aic: f64,
    pub delta_bic: f64,
    /// Akaike weight `exp(-ΔAIC/2)` normalised over the candidates.
    pub aic_weight: f64,
}

/// Candidates ranked by AIC (best first).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    pub schema: u32,
    pub candidates: Vec<Candidate>,
    /// Whether every candidate used the same observations (else AIC and BIC do not
    /// compare, and this says so).
    pub same_data: bool,
    pub fits: Vec<FitReport>,
}

/// Rank fits of several specs to the same data.
pub fn compare(fits: Vec<(String, FitReport)>) -> Comparison {
    let best_aic = fits
        .iter()
        .map(|(_, f)| f.aic)
        .fold(f64::INFINITY, f64::min);
    let best_bic = fits
        .iter()
        .map(|(_, f)| f.bic)
        .fold(f64::INFINITY, f64::min);
    let total: f64 = fits
        .iter()
        .map(|(_, f)| (-(f.aic - best_aic) / 2.0).exp())
        .sum();
    let same_data = fits.windows(2).all(|w| {
        w[0].1.points == w[1].1.points
            && w[0]
                .1
                .residuals
                .iter()
                .map(|r| r.line)
                .eq(w[1].1.residuals.iter().map(|r| r.line))
    });
    let mut candidates: Vec<Candidate> = fits
        .iter()
        .map(|(spec, f)| Candidate {
            spec: spec.clone(),
            problem: f.problem.clone(),
            parameters: f.parameters.len(),
            points: f.points,
            chi_square: f.chi_square,
            aic: f.aic,
            bic: f.bic,
            delta_aic: f.aic - best_aic,
            delta_bic: f.bic - best_bic,
            aic_weight: (-(f.aic - best_aic) / 2.0).exp() / total,
        })
        .collect();
    candidates.sort_by(|a, b| a.aic.total_cmp(&b.aic));
    Comparison {
        schema: 1,
        candidates,
        same_data,
        fits: fits.into_iter().map(|(_, f)| f).collect(),
    }
}
