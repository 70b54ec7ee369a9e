//! Synergy search (`slipc synergies`, issue 13): every candidate synergy set of a problem's
//! `family { … }` is lowered as if written in the spec, checked against the implicit function
//! theorem's three conditions (§2.3, with the failing block named), classified by the
//! properties of Appendix C (decided, then verified on the law: `properties.rs`), measured
//! (its domain on a slice by the domain explorer, Newton iterations, optionally robustness by
//! `simulate`'s study) and ranked.
//!
//! Owns the candidate reports, their ranking and the shard files of a search split over a
//! Slurm array. Candidates are evaluated in parallel (rayon) and gathered in candidate order,
//! every number of a candidate depends on it alone, so the report is the same whatever the
//! thread count or sharding. It must not print (the CLI does, with `output.rs`'s renderings)
//! nor reimplement a condition, a law solve or a domain map: those are `deadbeat`'s, `sim`'s
//! and `domain`'s.

pub mod declared;
pub mod output;
pub mod properties;

use std::cmp::Ordering;
use std::sync::atomic::{AtomicBool, Ordering as AtomicOrdering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::check::family::Family;
use crate::check::spec::Synergy;
use crate::deadbeat;
use crate::domain::{self, ExploreConfig, Grid, Identity, SlipSlice, State};
use crate::lower::TargetMap;
use crate::lower::declared::DeclaredMap;
use crate::sim::robust::{self, Noise, StudyConfig};
use crate::sim::{Policy, Simulator};

/// Why a search could not run (a candidate that fails is a row of the report, not this).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SearchError {
    #[error("the problem `{0}` declares no `family {{ … }}` of synergies to search")]
    NoFamily(String),
    #[error("shard {0}/{1}: need 1 <= i <= n")]
    Shard(usize, usize),
    #[error("{0}")]
    Merge(String),
    #[error("the search was stopped")]
    Stopped,
}

/// The problem a search runs on, lowered as written: one on the built-in SLIP, or one on a
/// declared hybrid model (`declared.rs` evaluates its candidates).
#[derive(Debug, Clone)]
pub enum Base {
    Slip(Box<TargetMap>),
    Declared(Box<DeclaredMap>),
}

impl Base {
    /// The problem's `family { … }`.
    pub fn family(&self) -> Option<&Family> {
        match self {
            Base::Slip(m) => m.problem.family.as_ref(),
            Base::Declared(m) => m.problem.family.as_ref(),
        }
    }

    /// The problem's name.
    pub fn name(&self) -> &str {
        match self {
            Base::Slip(m) => &m.problem.name,
            Base::Declared(m) => &m.problem.name,
        }
    }

    /// Candidate `k` of `family`, evaluated under `cfg`.
    fn evaluate(&self, family: &Family, k: usize, cfg: &SearchConfig) -> Candidate {
        match self {
            Base::Slip(m) => evaluate(m, family, k, cfg),
            Base::Declared(m) => declared::evaluate(m, family, k, cfg),
        }
    }
}

/// The domain part of a search: a slice and its grid, as `slipc domain` takes them.
#[derive(Debug, Clone)]
pub struct DomainSettings {
    pub grid: Grid,
}

/// The robustness part: `simulate`'s study under the first-step policy.
#[derive(Debug, Clone)]
pub struct RobustSettings {
    pub runs: usize,
    pub steps: usize,
    pub seed: u64,
    /// Standard deviations per coordinate (SI): the SLIP's five apex components, or a
    /// declared model's section coordinates.
    pub noise: Vec<f64>,
}

/// What to compute for each candidate.
#[derive(Debug, Clone)]
pub struct SearchConfig {
    pub domain: Option<DomainSettings>,
    pub robust: Option<RobustSettings>,
}

/// One of the three conditions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConditionOut {
    pub number: u8,
    pub holds: bool,
    pub message: String,
}

/// The domain bitmap of a candidate: the smallest one-step distance of the solutions at each
/// grid point, row-major from the first value of both axes, `None` outside the domain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bitmap {
    pub nx: usize,
    pub ny: usize,
    /// The slice's axes: name, from, to (deltas, SI).
    pub axes: [(String, f64, f64); 2],
    /// The axes' SI units (`m`, `m/s`, …; empty for none), for the figure's labels.
    #[serde(default)]
    pub units: [String; 2],
    pub distances: Vec<Option<f64>>,
}

/// One row of the search: a candidate and everything measured of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// Position in the family's enumeration (lexicographic in the pool), from 0.
    pub index: usize,
    /// Position in the ranking, from 1.
    pub rank: usize,
    /// The equations chosen from the pool, as text.
    pub synergies: Vec<String>,
    /// The problem's own synergies, common to every candidate.
    pub fixed: Vec<String>,
    /// A failure to lower the candidate (a synergy that does not hold at the reference).
    pub error: Option<String>,
    /// All three conditions hold: the law exists near the reference.
    pub conditions_hold: bool,
    pub conditions: Vec<ConditionOut>,
    /// The block of `df/dU` a failed condition 3 blames, in words.
    pub failing_block: Option<String>,
    pub blamed_rows: Vec<String>,
    pub blamed_columns: Vec<String>,
    /// Smallest over largest singular value of the scaled `df/dU` at the reference.
    pub singular_ratio: Option<f64>,
    /// Least horizon from linear controllability (§2.4): the problem's, whatever its
    /// synergies.
    pub least_horizon: Option<usize>,
    pub one_step_expressible: bool,
    pub greedy: bool,
    /// Energy corrected on the first step; `None` on a declared model, where the property
    /// (the SLIP's `kc[j] = kd[j]` after the first step) is not defined.
    pub energy_first_step: Option<bool>,
    pub properties: properties::Properties,
    /// A domain map was made (a slice was given and the law exists).
    pub domain_mapped: bool,
    /// Fraction of the slice's grid points where the law has a solution on the reference's
    /// sheet (sheet 1: continued from the reference controls along the straight path, the
    /// paper's bright tongue; 0 without a law or a map). The ranking's domain.
    pub domain_fraction: f64,
    /// Fraction of the grid points with a solution on another sheet (far maneuvers the global
    /// search finds, reported apart from the ranking's domain).
    #[serde(default)]
    pub other_sheets_fraction: f64,
    /// The same as an area of the slice (units of the two axes multiplied, SI).
    pub domain_area: f64,
    /// Grid points of the domain where another sheet solves too (the law is not unique).
    pub multiple: usize,
    /// Largest `‖x_1 − x*_1‖` over the domain, on sheet 1 (m, m/s).
    pub max_one_step_distance: Option<f64>,
    /// Mean Newton iterations per solution of the domain map.
    pub domain_newton_per_solution: Option<f64>,
    /// Median Newton iterations of the verification solves of the law.
    pub newton_median: Option<f64>,
    /// Fraction of robustness runs that stayed in the domain for all K steps.
    pub robustness: Option<f64>,
    /// Not in the `--json` document (the figure's data; shard files carry it).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub bitmap: Option<Bitmap>,
}

/// What the ranking orders by; laws that exist always rank above those that do not.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RankBy {
    /// Domain fraction, largest first.
    Domain,
    /// Domain area, largest first.
    Area,
    /// Points with several solutions, fewest first.
    Multiple,
    /// Largest one-step distance, smallest first.
    Distance,
    /// Median Newton iterations, fewest first.
    Newton,
    /// Robustness fraction, largest first.
    Robustness,
    /// Greedy first, then by domain.
    Greedy,
    /// One-step expressible first, then by domain.
    Expressible,
    /// Energy corrected on the first step first, then by domain.
    Energy,
    /// Family order.
    Index,
}

impl RankBy {
    pub const ALL: [(RankBy, &'static str); 10] = [
        (RankBy::Domain, "domain"),
        (RankBy::Area, "area"),
        (RankBy::Multiple, "multiple"),
        (RankBy::Distance, "distance"),
        (RankBy::Newton, "newton"),
        (RankBy::Robustness, "robustness"),
        (RankBy::Greedy, "greedy"),
        (RankBy::Expressible, "expressible"),
        (RankBy::Energy, "energy"),
        (RankBy::Index, "index"),
    ];

    pub fn parse(text: &str) -> Option<RankBy> {
        RankBy::ALL
            .iter()
            .find(|(_, n)| *n == text)
            .map(|(r, _)| *r)
    }
}

/// The whole search (the `--json` document without `schema`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub problem: String,
    /// FNV-1a of what decides every number: spec text, problem, slice, grid, robustness.
    pub fingerprint: String,
    /// The pool's equations, and how many each candidate takes.
    pub pool: Vec<String>,
    pub choose: usize,
    /// Candidates in the family.
    pub count: usize,
    /// `[i, n]` for a shard's file; absent for a whole search.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub shard: Option<[usize; 2]>,
    pub rank_by: RankBy,
    /// Candidates whose three conditions hold.
    pub conditions_hold: usize,
    pub candidates: Vec<Candidate>,
}

/// FNV-1a of everything that decides a search's numbers: the checked spec text (overrides
/// spliced in), the problem, and the slice, grid and robustness settings as numbers (so `4`
/// and `4m` on the command line, or a slice given from Python, key the same search).
pub fn fingerprint(source: &str, problem: &str, cfg: &SearchConfig) -> String {
    let mut key = source.as_bytes().to_vec();
    key.extend_from_slice(format!("\0{problem}\0").as_bytes());
    if let Some(d) = &cfg.domain {
        let g = &d.grid;
        for a in &g.axes {
            key.extend_from_slice(
                format!("{}:{:x}:{:x}\0", a.name, a.from.to_bits(), a.to.to_bits()).as_bytes(),
            );
        }
        key.extend_from_slice(format!("{}x{}\0", g.nx, g.ny).as_bytes());
    }
    if let Some(r) = &cfg.robust {
        key.extend_from_slice(format!("{}:{}:{}", r.runs, r.steps, r.seed).as_bytes());
        for s in &r.noise {
            key.extend_from_slice(format!(":{:x}", s.to_bits()).as_bytes());
        }
    }
    domain::fnv(&key)
}

/// Candidate `k` of the family: its chosen equations.
fn chosen(family: &Family, k: usize) -> Vec<Synergy> {
    family
        .candidate(k)
        .unwrap_or_default()
        .into_iter()
        .filter_map(|i| family.pool.get(i).cloned())
        .collect()
}

fn median(v: &mut [usize]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_unstable();
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2] as f64
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2]) as f64
    })
}

/// The domain of `map`'s law on the slice, by the explorer `slipc domain` runs, with the
/// same settings (the problem's tolerance, one stripe): its report.
pub fn domain_report(
    map: &TargetMap,
    grid: &Grid,
) -> Result<domain::output::Report, domain::DomainError> {
    let cfg = ExploreConfig {
        tolerance: map.problem.solver.tolerance,
        ..ExploreConfig::default()
    };
    let identity = Identity {
        fingerprint: String::new(),
        problem: map.problem.name.clone(),
        control_names: crate::model::Controls::<f64>::NAMES
            .iter()
            .map(|s| s.to_string())
            .collect(),
        steps: map.horizon,
        axis_units: Vec::new(),
        control_units: Vec::new(),
    };
    let slice = SlipSlice::new(map.clone(), [grid.axes[0].index, grid.axes[1].index])?;
    explored(&slice, grid, &cfg, &identity)
}

/// The report of `slice`'s map on `grid`, explored as `slipc domain` explores it.
fn explored<S: domain::Slice>(
    slice: &S,
    grid: &Grid,
    cfg: &ExploreConfig,
    identity: &Identity,
) -> Result<domain::output::Report, domain::DomainError> {
    let mut state = State::new(grid.clone(), (0..grid.stripes).collect());
    match domain::explore(slice, &mut state, cfg, &mut |_| Ok(())) {
        Ok(()) => {}
        Err(domain::Halt::Error(e)) => return Err(e),
        // Only the test hook stops a run, and it is not set here.
        Err(domain::Halt::Stopped) => {}
    }
    Ok(domain::output::report(identity, &state))
}

/// Candidate `k`'s row before anything is measured, and its synergies (the problem's own
/// `fixed` ones, then the chosen ones).
fn blank(fixed: &[Synergy], family: &Family, k: usize) -> (Candidate, Vec<Synergy>) {
    let picked = chosen(family, k);
    let mut all = fixed.to_vec();
    all.extend(picked.iter().cloned());
    let c = Candidate {
        index: k,
        rank: 0,
        synergies: picked.iter().map(|s| s.text.clone()).collect(),
        fixed: fixed.iter().map(|s| s.text.clone()).collect(),
        error: None,
        conditions_hold: false,
        conditions: Vec::new(),
        failing_block: None,
        blamed_rows: Vec::new(),
        blamed_columns: Vec::new(),
        singular_ratio: None,
        least_horizon: None,
        one_step_expressible: false,
        greedy: false,
        energy_first_step: Some(false),
        properties: properties::Properties {
            one_step_expressible: false,
            expressible_check: None,
            greedy: false,
            greedy_check: None,
            energy_first_step: Some(false),
            energy_check: None,
            correction_steps: None,
            sagittal_correction_steps: None,
        },
        domain_mapped: false,
        domain_fraction: 0.0,
        other_sheets_fraction: 0.0,
        domain_area: 0.0,
        multiple: 0,
        max_one_step_distance: None,
        domain_newton_per_solution: None,
        newton_median: None,
        robustness: None,
        bitmap: None,
    };
    (c, all)
}

/// The conditions' part of a candidate's row, from its check report.
fn conditions(c: &mut Candidate, check: &deadbeat::conditions::CheckReport) {
    c.conditions_hold = check.holds;
    c.conditions = check
        .conditions
        .iter()
        .map(|r| ConditionOut {
            number: r.number,
            holds: r.holds,
            message: r.message.clone(),
        })
        .collect();
    if let Some(b) = &check.blame {
        c.failing_block = Some(b.message.clone());
        c.blamed_rows = b.rows.clone();
        c.blamed_columns = b.columns.clone();
    }
    c.singular_ratio = match (check.singular_values.first(), check.singular_values.last()) {
        (Some(a), Some(b)) if *a > 0.0 => Some(b / a),
        _ => None,
    };
    c.least_horizon = check.least_horizon;
}

/// Evaluate candidate `k` of `base`'s family.
pub fn evaluate(base: &TargetMap, family: &Family, k: usize, cfg: &SearchConfig) -> Candidate {
    let (mut c, all) = blank(&base.problem.synergies, family, k);
    let map = match base.with_synergies(all) {
        Ok(m) => m,
        Err(e) => {
            c.error = Some(e.to_string());
            return c;
        }
    };
    let check = deadbeat::check(&map);
    conditions(&mut c, &check);
    let (props, mut iterations) = properties::properties(&map, check.holds);
    c.one_step_expressible = props.one_step_expressible;
    c.greedy = props.greedy;
    c.energy_first_step = props.energy_first_step;
    c.properties = props;
    c.newton_median = median(&mut iterations);
    if !check.holds {
        return c;
    }
    if let Some(d) = &cfg.domain
        && let Ok(r) = domain_report(&map, &d.grid)
    {
        measure_domain(&mut c, &r, &d.grid);
    }
    // The settings of a search on the SLIP have its five apex components
    // (`commands::synergies::plan`).
    if let Some(rs) = &cfg.robust
        && let Ok(sigma) = <[f64; 5]>::try_from(rs.noise.as_slice())
        && let Ok(sim) = Simulator::new(&map, rs.steps)
    {
        let study = StudyConfig {
            steps: rs.steps,
            runs: rs.runs,
            seed: rs.seed,
            noise: Noise(sigma),
            initial: Default::default(),
            disturbances: Vec::new(),
            terrain: None,
        };
        if let Ok(st) = robust::study(&sim, &study, Policy::FirstStep, &|| {}) {
            c.robustness = Some(st.fraction_completed);
        }
    }
    c
}

/// The domain part of a candidate's row, from the domain map of its law on the slice `g`.
fn measure_domain(c: &mut Candidate, r: &domain::output::Report, g: &Grid) {
    let s = &r.summary;
    c.domain_mapped = true;
    let on_one = |p: &domain::output::PointOut| p.solutions.iter().any(|x| x.sheet == Some(1));
    let domain = r.points.iter().filter(|p| on_one(p)).count();
    let points = s.points.max(1) as f64;
    c.domain_fraction = domain as f64 / points;
    c.other_sheets_fraction = r
        .points
        .iter()
        .filter(|p| p.solutions.iter().any(|x| x.sheet != Some(1)))
        .count() as f64
        / points;
    c.domain_area = c.domain_fraction
        * (g.axes[0].to - g.axes[0].from).abs()
        * (g.axes[1].to - g.axes[1].from).abs();
    c.multiple = r
        .points
        .iter()
        .filter(|p| on_one(p) && p.solutions.len() > 1)
        .count();
    c.max_one_step_distance = r
        .points
        .iter()
        .flat_map(|p| p.solutions.iter().filter(|x| x.sheet == Some(1)))
        .map(|x| x.one_step_distance)
        .reduce(f64::max);
    c.domain_newton_per_solution = (s.solutions > 0).then_some(s.newton_iterations_per_solution);
    let mut distances = vec![None; g.nx * g.ny];
    for p in &r.points {
        let best = p
            .solutions
            .iter()
            .filter(|x| x.sheet == Some(1))
            .map(|x| x.one_step_distance)
            .filter(|v| v.is_finite())
            .reduce(f64::min);
        if let Some(slot) = distances.get_mut(p.j * g.nx + p.i) {
            *slot = best;
        }
    }
    c.bitmap = Some(Bitmap {
        nx: g.nx,
        ny: g.ny,
        axes: [
            (g.axes[0].name.clone(), g.axes[0].from, g.axes[0].to),
            (g.axes[1].name.clone(), g.axes[1].from, g.axes[1].to),
        ],
        units: [r.axes[0].unit.clone(), r.axes[1].unit.clone()],
        distances,
    });
}

/// The candidates of shard `i` of `n` (1-based, like the domain maps): `i-1, i-1+n, …`.
pub fn shard_candidates(
    count: usize,
    shard: Option<(usize, usize)>,
) -> Result<Vec<usize>, SearchError> {
    match shard {
        None => Ok((0..count).collect()),
        Some((i, n)) if n >= 1 && (1..=n).contains(&i) => Ok((i - 1..count).step_by(n).collect()),
        Some((i, n)) => Err(SearchError::Shard(i, n)),
    }
}

/// Evaluate the candidates `ks` in parallel in the current rayon pool, in order;
/// `progress` is called once per finished candidate.
pub fn search(
    base: &Base,
    ks: &[usize],
    cfg: &SearchConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<Candidate>, SearchError> {
    search_until(base, ks, cfg, progress, &AtomicBool::new(false))
}

/// [`search`], stopped once `stop` is set: the candidates not yet started are skipped and
/// the answer is [`SearchError::Stopped`] (Python's Ctrl-C).
pub fn search_until(
    base: &Base,
    ks: &[usize],
    cfg: &SearchConfig,
    progress: &(dyn Fn() + Sync),
    stop: &AtomicBool,
) -> Result<Vec<Candidate>, SearchError> {
    let family = base
        .family()
        .ok_or_else(|| SearchError::NoFamily(base.name().to_string()))?;
    let out: Vec<Option<Candidate>> = ks
        .par_iter()
        .map(|&k| {
            if stop.load(AtomicOrdering::Relaxed) {
                return None;
            }
            let c = base.evaluate(family, k, cfg);
            progress();
            Some(c)
        })
        .collect();
    out.into_iter()
        .collect::<Option<Vec<_>>>()
        .ok_or(SearchError::Stopped)
}

fn key(c: &Candidate, by: RankBy) -> Option<f64> {
    let flag = |b: bool| Some(if b { 1.0 } else { 0.0 });
    match by {
        RankBy::Domain => Some(c.domain_fraction),
        RankBy::Area => Some(c.domain_area),
        RankBy::Multiple => Some(-(c.multiple as f64)),
        RankBy::Distance => c.max_one_step_distance.map(|v| -v),
        RankBy::Newton => c.newton_median.map(|v| -v),
        RankBy::Robustness => c.robustness,
        RankBy::Greedy => flag(c.greedy),
        RankBy::Expressible => flag(c.one_step_expressible),
        RankBy::Energy => c.energy_first_step.and_then(flag),
        RankBy::Index => Some(-(c.index as f64)),
    }
}

/// Order candidates: laws that exist first, then by `by` (best first, missing values last),
/// then by domain fraction, then by family order; ranks are set from 1.
pub fn rank(cands: &mut [Candidate], by: RankBy) {
    let larger_first = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(x), Some(y)) => y.total_cmp(&x),
        (Some(_), None) => Ordering::Less,
        (None, Some(_)) => Ordering::Greater,
        (None, None) => Ordering::Equal,
    };
    cands.sort_by(|a, b| {
        b.conditions_hold
            .cmp(&a.conditions_hold)
            .then_with(|| larger_first(key(a, by), key(b, by)))
            .then_with(|| b.domain_fraction.total_cmp(&a.domain_fraction))
            .then_with(|| a.index.cmp(&b.index))
    });
    for (r, c) in cands.iter_mut().enumerate() {
        c.rank = r + 1;
    }
}

/// The report of evaluated candidates (any order), ranked.
pub fn report(
    base: &Base,
    fingerprint: String,
    shard: Option<[usize; 2]>,
    mut candidates: Vec<Candidate>,
    by: RankBy,
) -> Report {
    let family = base.family();
    rank(&mut candidates, by);
    Report {
        problem: base.name().to_string(),
        fingerprint,
        pool: family
            .map(|f| f.pool.iter().map(|s| s.text.clone()).collect())
            .unwrap_or_default(),
        choose: family.map_or(0, |f| f.choose),
        count: family.map_or(0, |f| f.count),
        shard,
        rank_by: by,
        conditions_hold: candidates.iter().filter(|c| c.conditions_hold).count(),
        candidates,
    }
}

/// Combine the shards' reports into the report of one run: the same fingerprint, every shard
/// of the same `n` exactly once, every candidate exactly once.
pub fn merge(parts: Vec<Report>, by: RankBy) -> Result<Report, SearchError> {
    let Some(first) = parts.first() else {
        return Err(SearchError::Merge("no shard files to merge".into()));
    };
    let (fp, count) = (first.fingerprint.clone(), first.count);
    let n = match first.shard {
        Some([_, n]) => n,
        None => return Err(SearchError::Merge("the first file is not a shard's".into())),
    };
    let mut seen = vec![false; n];
    let mut all = Vec::new();
    let mut head = first.clone();
    for p in parts {
        if p.fingerprint != fp {
            return Err(SearchError::Merge(format!(
                "shards of different searches (fingerprints {fp} and {})",
                p.fingerprint
            )));
        }
        let Some([i, m]) = p.shard else {
            return Err(SearchError::Merge("a file is not a shard's".into()));
        };
        if m != n || i == 0 || i > n {
            return Err(SearchError::Merge(format!(
                "shard {i}/{m} does not belong with {n} shards"
            )));
        }
        if std::mem::replace(&mut seen[i - 1], true) {
            return Err(SearchError::Merge(format!("shard {i}/{n} is given twice")));
        }
        let want: Vec<usize> = (i - 1..count).step_by(n).collect();
        let mut got: Vec<usize> = p.candidates.iter().map(|c| c.index).collect();
        got.sort_unstable();
        if got != want {
            return Err(SearchError::Merge(format!(
                "shard {i}/{n} does not hold exactly its candidates"
            )));
        }
        all.extend(p.candidates);
    }
    if let Some(missing) = seen.iter().position(|s| !s) {
        return Err(SearchError::Merge(format!(
            "shard {}/{n} is missing",
            missing + 1
        )));
    }
    rank(&mut all, by);
    head.shard = None;
    head.rank_by = by;
    head.conditions_hold = all.iter().filter(|c| c.conditions_hold).count();
    head.candidates = all;
    Ok(head)
}
