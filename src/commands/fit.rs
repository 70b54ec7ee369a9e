//! `slipc fit` (and Python's `Problem.fit`, `Problem.synthesize`): a problem's parameters
//! fitted to observed maneuvers (docs/fitting.md), the comparison of candidate specs on the
//! same data, and synthetic observations from a spec's law.
//!
//! Owns the request's ranges (1 to 7 starts, 1 to 1000 iterations, at most 100000 synthetic
//! maneuvers), the reading of observation files (a located `data` failure for a bad file),
//! the synthetic request's names, which kind of problem a name picks ([`FitProblem`]: one on
//! the built-in SLIP or on a declared model, each fitted by the same `fit` over
//! [`FitMap`]), and the failures of the command. The fit is `fit`'s.

use std::path::Path;
use std::sync::Arc;

use super::spec::Loaded;
use crate::fit::report::{Comparison, FitError, compare};
use crate::fit::synth::{SynthSpec, all_controls_of, synthesize};
use crate::fit::{FitMap, FitOptions, FitReport, Observations, Quantity, check_domain, data, fit};
use crate::lower::TargetMap;
use crate::lower::declared::DeclaredMap;
use crate::report::Failure;

/// A problem to fit: on the built-in SLIP or on a declared model.
#[derive(Debug, Clone)]
pub enum FitProblem {
    Builtin(Arc<TargetMap>),
    Declared(Arc<DeclaredMap>),
}

/// The problem `name` (default: the first) of `l`, lowered: a problem on a declared model's
/// gait is lowered on it (its gait solved), any other on the built-in SLIP.
pub fn prepare(l: &Loaded, name: Option<&str>) -> Result<FitProblem, Failure> {
    if let Some(d) = super::declared::pick(l, name) {
        return Ok(FitProblem::Declared(Arc::new(super::declared::lower(
            l, d,
        )?)));
    }
    let p = super::spec::problem(l, name)?;
    Ok(FitProblem::Builtin(Arc::new(super::spec::lower(l, p)?)))
}

/// The data of one fit as the front ends hold it: the observations' `(name, text)` and the
/// optional standard deviations' `(name, text)`.
pub type DataText<'a> = (&'a str, &'a str, Option<(&'a str, &'a str)>);

impl FitProblem {
    /// [`observations`] and [`run`]: the fit of this problem to the data's text.
    pub fn fit(
        &self,
        l: &Loaded,
        data: DataText<'_>,
        options: &FitOptions,
    ) -> Result<FitReport, Failure> {
        fn go<M: FitMap>(
            l: &Loaded,
            m: &M,
            (name, text, sigma): DataText<'_>,
            options: &FitOptions,
        ) -> Result<FitReport, Failure> {
            let obs = observations(m, name, text, sigma)?;
            run(l, m, &obs, options)
        }
        match self {
            FitProblem::Builtin(m) => go(l, m.as_ref(), data, options),
            FitProblem::Declared(m) => go(l, m.as_ref(), data, options),
        }
    }

    /// [`start_count`].
    pub fn start_count(&self, options: &FitOptions) -> usize {
        match self {
            FitProblem::Builtin(m) => start_count(m.as_ref(), options),
            FitProblem::Declared(m) => start_count(m.as_ref(), options),
        }
    }

    /// [`run_start`] on the data's text, keyed by the fit's [`fingerprint`].
    pub fn run_start(
        &self,
        l: &Loaded,
        data: DataText<'_>,
        options: &FitOptions,
        index: usize,
    ) -> Result<String, Failure> {
        fn go<M: FitMap>(
            l: &Loaded,
            m: &M,
            (name, text, sigma): DataText<'_>,
            options: &FitOptions,
            index: usize,
        ) -> Result<String, Failure> {
            let obs = observations(m, name, text, sigma)?;
            let fp = fingerprint(l, m, text, sigma.map(|s| s.1), options);
            run_start(l, m, &obs, options, &fp, index)
        }
        match self {
            FitProblem::Builtin(m) => go(l, m.as_ref(), data, options, index),
            FitProblem::Declared(m) => go(l, m.as_ref(), data, options, index),
        }
    }

    /// [`run_from_starts`] on the data's text.
    pub fn run_from_starts(
        &self,
        l: &Loaded,
        data: DataText<'_>,
        options: &FitOptions,
        outcomes: &[&str],
    ) -> Result<FitReport, Failure> {
        fn go<M: FitMap>(
            l: &Loaded,
            m: &M,
            (name, text, sigma): DataText<'_>,
            options: &FitOptions,
            outcomes: &[&str],
        ) -> Result<FitReport, Failure> {
            let obs = observations(m, name, text, sigma)?;
            let fp = fingerprint(l, m, text, sigma.map(|s| s.1), options);
            run_from_starts(l, m, &obs, options, &fp, outcomes)
        }
        match self {
            FitProblem::Builtin(m) => go(l, m.as_ref(), data, options, outcomes),
            FitProblem::Declared(m) => go(l, m.as_ref(), data, options, outcomes),
        }
    }

    /// [`synthesize_csv`].
    pub fn synthesize_csv(&self, l: &Loaded, request: &SynthRequest) -> Result<String, Failure> {
        match self {
            FitProblem::Builtin(m) => synthesize_csv(l, m.as_ref(), request),
            FitProblem::Declared(m) => synthesize_csv(l, m.as_ref(), request),
        }
    }
}

/// The spread of synthetic initial apexes around the reference when none is given
/// (standard deviations, m and m/s).
pub const DEFAULT_SPREAD: &str = "xd=0.05,y=0.03,yd=0.05,z=0.01";

/// Synthetic maneuvers at most.
pub const MAX_SYNTHESIZE: usize = 100_000;

/// The minimiser's settings: starts (1 to 7) and iterations per start (1 to 1000).
pub fn options(starts: usize, max_iterations: usize) -> Result<FitOptions, Failure> {
    if !(1..=7).contains(&starts) {
        return Err(Failure::argument(format!(
            "starts {starts}: need 1 to 7 (the declared start, then deterministic others inside the bounds)"
        )));
    }
    if !(1..=1000).contains(&max_iterations) {
        return Err(Failure::argument(format!(
            "max_iterations {max_iterations}: need 1 to 1000"
        )));
    }
    Ok(FitOptions {
        starts,
        lm: crate::fit::lm::LmConfig {
            max_iterations,
            ..Default::default()
        },
    })
}

/// The text of an observations or sigma file (`-`: standard input), with the name messages
/// give it; a file that is not UTF-8 is a `data` failure (exit 2).
pub fn read_text(path: &Path) -> Result<(String, String), Failure> {
    let shown = path.display().to_string();
    let bytes = if path.as_os_str() == super::spec::STDIN {
        let mut b = Vec::new();
        std::io::Read::read_to_end(&mut std::io::stdin(), &mut b)
            .map(|_| b)
            .map_err(|e| super::files::cannot_read(path, &e))?
    } else {
        super::files::read(path)?
    };
    let text = String::from_utf8(bytes)
        .map_err(|e| Failure::coded("data", format!("{shown}: not UTF-8 text ({e})"), 2))?;
    Ok((shown, text))
}

/// The observations of `text` (named `name`) for `map`, every one inside the model's domain;
/// `sigma` the optional `(name, text)` of standard deviations.
pub fn observations<M: FitMap>(
    map: &M,
    name: &str,
    text: &str,
    sigma: Option<(&str, &str)>,
) -> Result<Observations<M::Row>, Failure> {
    let o = data::parse_with(&map.columns(), name, text, map.horizon(), sigma)
        .map_err(|e| Failure::data(&e))?;
    check_domain(map, &o, name).map_err(|e| Failure::data(&e))?;
    Ok(o)
}

fn fit_failure(e: &FitError, l: &Loaded) -> Failure {
    Failure::fit(e, &l.source, &l.path, l.color)
}

/// Fit `map` (a problem of `l`) to `obs`.
pub fn run<M: FitMap>(
    l: &Loaded,
    map: &M,
    obs: &Observations<M::Row>,
    options: &FitOptions,
) -> Result<FitReport, Failure> {
    fit(map, obs, options).map_err(|e| fit_failure(&e, l))
}

/// How many starts a fit of `map` under `options` runs (the unit an executor sends).
pub fn start_count<M: FitMap>(map: &M, options: &FitOptions) -> usize {
    crate::fit::report::start_count(map, options)
}

/// The fingerprint of a fit: the checked spec text (overrides spliced in), the problem, the
/// observations' and standard deviations' text and the minimiser's settings. A start's
/// outcome carries it, so an outcome of another fit is never combined into this one.
pub fn fingerprint<M: FitMap>(
    l: &Loaded,
    map: &M,
    data: &str,
    sigma: Option<&str>,
    options: &FitOptions,
) -> String {
    let mut key = l.source.as_bytes().to_vec();
    key.extend_from_slice(
        format!(
            "\0{}\0{}\0{}\0{}:{}:{:?}",
            map.problem_name(),
            data,
            sigma.unwrap_or("\u{1}"),
            options.starts,
            options.lm.max_iterations,
            options.lm
        )
        .as_bytes(),
    );
    crate::domain::fnv(&key)
}

/// One start's outcome with the fingerprint of its fit, as it travels.
#[derive(serde::Serialize, serde::Deserialize)]
struct Keyed {
    fingerprint: String,
    outcome: crate::fit::report::StartOutcome,
}

/// Start `index` of the multi-start of [`run`], on its own: its outcome as JSON text (floats
/// round-trip exactly) keyed by the fit's `fingerprint`, for [`run_from_starts`] in another
/// process.
pub fn run_start<M: FitMap>(
    l: &Loaded,
    map: &M,
    obs: &Observations<M::Row>,
    options: &FitOptions,
    fingerprint: &str,
    index: usize,
) -> Result<String, Failure> {
    let outcome =
        crate::fit::report::fit_start(map, obs, options, index).map_err(|e| fit_failure(&e, l))?;
    serde_json::to_string(&Keyed {
        fingerprint: fingerprint.to_string(),
        outcome,
    })
    .map_err(|e| Failure::coded("internal", format!("a start's outcome: {e}"), 1))
}

/// The report [`run`] makes, from its starts' outcomes ([`run_start`]'s texts, in any order),
/// bit for bit; an outcome that is damaged or of another fit (another `fingerprint`: spec,
/// problem, data or settings), a start missing or given twice is refused, never combined.
pub fn run_from_starts<M: FitMap>(
    l: &Loaded,
    map: &M,
    obs: &Observations<M::Row>,
    options: &FitOptions,
    fingerprint: &str,
    outcomes: &[&str],
) -> Result<FitReport, Failure> {
    let mut parsed = Vec::new();
    for (k, t) in outcomes.iter().enumerate() {
        let o: Keyed = serde_json::from_str(t).map_err(|e| {
            Failure::argument(format!(
                "start outcome {}: not the outcome of a fit's start ({e})",
                k + 1
            ))
        })?;
        if o.fingerprint != fingerprint {
            return Err(Failure::argument(format!(
                "start outcome {} is of another fit (fingerprint {}; this fit's is {fingerprint}): another spec, problem, data or settings",
                k + 1,
                o.fingerprint
            )));
        }
        parsed.push(o.outcome);
    }
    let mut seen: Vec<usize> = parsed.iter().map(|o| o.index).collect();
    seen.sort_unstable();
    let want = start_count(map, options);
    if seen != (0..want).collect::<Vec<_>>() {
        return Err(Failure::argument(format!(
            "the outcomes are of starts {:?}: need each of the fit's {want} starts (0 to {}) once",
            seen,
            want.saturating_sub(1)
        )));
    }
    crate::fit::report::fit_from_starts(map, obs, options, parsed).map_err(|e| fit_failure(&e, l))
}

/// The fits of several specs to the same data, ranked by AIC and BIC.
pub fn comparison(fits: Vec<(String, FitReport)>) -> Comparison {
    compare(fits)
}

/// What a synthetic data set is asked: parameters by name (default: their starts), the
/// observed quantities (default: every control), noise per kind of quantity, the spread of
/// the initial sections (standard deviations by coordinate; `None`: [`default_spread`]) and
/// the seed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SynthRequest {
    pub count: usize,
    pub truth: Vec<(String, f64)>,
    pub observe: Vec<String>,
    pub noise: Vec<(String, f64)>,
    pub spread: Option<Vec<(String, f64)>>,
    pub seed: u64,
}

/// The spread of synthetic initial sections when none is given: [`DEFAULT_SPREAD`] on the
/// built-in SLIP; on a declared model the same on its coordinates of those names (the
/// declared SLIP's are the built-in's), none on the others.
pub fn default_spread<M: FitMap>(map: &M) -> Result<Vec<(String, f64)>, Failure> {
    let columns = map.columns();
    Ok(pairs("--spread", DEFAULT_SPREAD)?
        .into_iter()
        .filter(|(k, _)| columns.coordinates.iter().any(|c| c == k))
        .collect())
}

/// The CSV of `request.count` synthetic maneuvers from `map`'s law.
pub fn synthesize_csv<M: FitMap>(
    l: &Loaded,
    map: &M,
    request: &SynthRequest,
) -> Result<String, Failure> {
    if !(1..=MAX_SYNTHESIZE).contains(&request.count) {
        return Err(Failure::argument(format!(
            "--synthesize {}: need 1 to {MAX_SYNTHESIZE} maneuvers",
            request.count
        )));
    }
    let finite = |flag: &str, k: &str, v: f64| {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(Failure::argument(format!(
                "{flag}: `{k}` = {v} is not a finite number"
            )))
        }
    };
    let columns = map.columns();
    let names: Vec<&str> = map.fit_params().iter().map(|p| p.name.as_str()).collect();
    let mut params: Vec<f64> = map.fit_params().iter().map(|p| p.start).collect();
    for (k, v) in &request.truth {
        let i = names.iter().position(|x| x == k).ok_or_else(|| {
            Failure::argument(format!(
                "--truth: `{k}` is not a parameter of the problem (it has: {})",
                names.join(", ")
            ))
        })?;
        params[i] = finite("--truth", k, *v)?;
    }
    let horizon = map.horizon();
    let quantities: Vec<Quantity> = if request.observe.is_empty() {
        all_controls_of(&columns, horizon)
    } else {
        request
            .observe
            .iter()
            .map(|q| {
                let q = q.trim();
                columns
                    .parse(q)
                    .filter(|x| match x {
                        Quantity::Control { step, .. } => *step < horizon,
                        Quantity::Apex { step, .. } => *step <= horizon,
                    })
                    .ok_or_else(|| {
                        let names = if columns.is_builtin() {
                            String::new()
                        } else {
                            format!(
                                " on model `{}` (controls {} from step 0, coordinates {} from step 1)",
                                columns.model,
                                columns.controls.join(", "),
                                columns.coordinates.join(", ")
                            )
                        };
                        Failure::argument(format!(
                            "--observe: `{q}` is not an observable of this {horizon}-step problem{names}"
                        ))
                    })
            })
            .collect::<Result<_, _>>()?
    };
    let mut noise = vec![0.0; quantities.len()];
    for (k, v) in &request.noise {
        let v = finite("--noise", k, *v)?;
        if v < 0.0 {
            return Err(Failure::argument(format!("--noise: `{k}` must be >= 0")));
        }
        let mut hit = false;
        for (q, sd) in quantities.iter().zip(noise.iter_mut()) {
            if columns.stem(*q) == k {
                *sd = v;
                hit = true;
            }
        }
        if !hit {
            return Err(Failure::argument(format!(
                "--noise: no observed quantity of kind `{k}`"
            )));
        }
    }
    let mut spread = vec![0.0; columns.coordinates.len()];
    let given = match &request.spread {
        Some(s) => s.clone(),
        None => default_spread(map)?,
    };
    for (k, v) in &given {
        let i = columns
            .coordinates
            .iter()
            .position(|x| x == k)
            .ok_or_else(|| {
                Failure::argument(if columns.is_builtin() {
                    format!("--spread: `{k}` is not an apex component (x, xd, y, yd, z)")
                } else {
                    format!(
                        "--spread: `{k}` is not a section coordinate of model `{}` ({})",
                        columns.model,
                        columns.coordinates.join(", ")
                    )
                })
            })?;
        spread[i] = finite("--spread", k, *v)?.abs();
    }
    let s = SynthSpec {
        count: request.count,
        params,
        spread,
        quantities,
        noise,
        seed: request.seed,
    };
    let obs = synthesize(map, &s).map_err(|e| fit_failure(&e, l))?;
    Ok(data::write(&obs))
}

/// `name=value,…` pairs of finite numbers, as the CLI takes them.
pub fn pairs(flag: &str, text: &str) -> Result<Vec<(String, f64)>, Failure> {
    text.split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(|p| {
            let (n, v) = p
                .split_once('=')
                .ok_or_else(|| Failure::argument(format!("{flag}: `{p}` is not `name=value`")))?;
            let v: f64 = v
                .trim()
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| {
                    Failure::argument(format!("{flag}: `{}` is not a finite number", v.trim()))
                })?;
            Ok((n.trim().to_string(), v))
        })
        .collect()
}
