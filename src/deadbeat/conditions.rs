//! The implicit function theorem's conditions at the reference point (§2.3) and the least
//! horizon from linear controllability (§2.4).

use nalgebra::DMatrix;
use num_dual::DualSVec64;
use serde::Serialize;

use crate::lower::TargetMap;
use crate::model::{Apex, SpringLaw, StepRecord};
use crate::solve::{ParametrisedMap, singular_values, svd};

/// Singular values below this fraction of the largest count as zero: well above the
/// Jacobian's accuracy (about 1e-10 relative) and far below any physical sensitivity.
pub const RANK_TOLERANCE: f64 = 1e-8;

/// Below this ratio `sigma_min / sigma_max` of the scaled `df/dU` at the reference, `check`
/// warns: condition 3 holds in exact arithmetic, but an error of that relative size in the
/// Jacobian or the data (a model parameter, a measured gait value) makes `df/dU` singular, and
/// solutions near the reference move by the residual over `sigma_min`.
pub const ILL_CONDITIONED: f64 = 1e-6;

/// One condition's verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConditionReport {
    pub number: u8,
    pub holds: bool,
    pub message: String,
}

/// One interior margin of the reference point (condition 2): positive inside the domain.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Margin {
    /// The margin's name: the built-in SLIP's, or a declared model's own.
    pub name: std::borrow::Cow<'static, str>,
    /// The step (0-based) where the margin is smallest.
    pub step: usize,
    pub value: f64,
    pub unit: std::borrow::Cow<'static, str>,
    /// `value` in the model's natural units (lengths over `l`, speeds over `sqrt(g l)`,
    /// times over `sqrt(l / g)`), so margins of different kinds compare.
    pub relative: f64,
}

impl std::fmt::Display for Margin {
    /// `name value unit (step j)`, as reports print it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} {:.4e} {} (step {})",
            self.name, self.value, self.unit, self.step
        )
    }
}

/// The margin closest to running out, in the model's natural units.
pub fn smallest(margins: &[Margin]) -> Option<&Margin> {
    margins
        .iter()
        .filter(|m| m.relative.is_finite())
        .min_by(|a, b| a.relative.total_cmp(&b.relative))
}

/// Everything `slipc check` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckReport {
    pub problem: String,
    pub holds: bool,
    pub conditions: Vec<ConditionReport>,
    pub unknowns: usize,
    pub criteria: usize,
    pub synergies: usize,
    pub margins: Vec<Margin>,
    /// Rank of the scaled `df/dU` at the reference (`None` when condition 1 fails and the
    /// matrix is not square).
    pub rank: Option<usize>,
    pub singular_values: Vec<f64>,
    /// Rows and columns to blame when condition 3 fails.
    pub blame: Option<Blame>,
    /// The sagittal / mediolateral block structure of the scaled `df/dU` (Appendix B,
    /// eq. 26) where every row and column belongs to one plane: given when condition 3 fails
    /// for want of rank, and for every problem with extra leg actuation.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub blocks: Option<super::blocks::Blocks>,
    /// Least `N` for which the linearised apex map can reach every criterion (§2.4).
    pub least_horizon: Option<usize>,
    /// What holds but only just: condition 3 at `sigma_min / sigma_max` below
    /// [`ILL_CONDITIONED`], a least horizon that singular values of that size decide.
    pub warnings: Vec<String>,
}

/// The part of `df/dU` responsible for a rank failure.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Blame {
    pub rows: Vec<String>,
    pub columns: Vec<String>,
    pub message: String,
}

/// The margins of the reference trajectory: how far inside the domain each step is.
pub fn margins<L: SpringLaw>(
    records: &[StepRecord],
    law: &L,
    mass: f64,
    leg: f64,
    g: f64,
) -> Vec<Margin> {
    let mut out: Vec<Margin> = Vec::new();
    let natural = |unit: &str| match unit {
        "m" => leg,
        "m/s" => (g * leg).sqrt(),
        "s" => (leg / g).sqrt(),
        _ => g * leg,
    };
    let mut push = |name: &'static str, unit: &'static str, step: usize, value: f64| {
        let relative = value / natural(unit);
        match out.iter_mut().find(|m| m.name == name) {
            // Periodic gaits repeat a margin at every step up to rounding: the first step
            // where it is smallest is named, not whichever the last digits favour.
            Some(m) if value < m.value - 1e-9 * m.value.abs() => {
                m.value = value;
                m.step = step;
                m.relative = relative;
            }
            Some(_) => {}
            None => out.push(Margin {
                name: name.into(),
                step,
                value,
                unit: unit.into(),
                relative,
            }),
        }
    };
    for (j, r) in records.iter().enumerate() {
        let foot_frame = |p: &[f64; 3]| [p[0] - r.foot[0], p[1] - r.foot[1], p[2]];
        let touchdown_height = r.touchdown.pos[2];
        push(
            "flight height above touchdown",
            "m",
            j,
            r.initial.z - touchdown_height,
        );
        push("touchdown descent speed", "m/s", j, -r.touchdown.vel[2]);
        let rt = foot_frame(&r.touchdown.pos);
        let v = r.touchdown.vel;
        push(
            "compression rate at touchdown",
            "m/s",
            j,
            -(rt[0] * v[0] + rt[1] * v[1] + rt[2] * v[2]) / leg,
        );
        let rb = foot_frame(&r.bottom.pos);
        let len = (rb[0] * rb[0] + rb[1] * rb[1] + rb[2] * rb[2]).sqrt();
        push("leg length left at bottom", "m", j, len);
        push("body height at bottom", "m", j, rb[2]);
        // Bottom transversality: d(r·v)/dt = |v|² + r·a, with a from eq. (6) under kc.
        let vb = r.bottom.vel;
        let c = law.force(len, r.controls.kc, leg) / (mass * len);
        let ra = c * len * len - g * rb[2];
        push(
            "bottom rate d(r·v)/dt",
            "m²/s²",
            j,
            vb.iter().map(|x| x * x).sum::<f64>() + ra,
        );
        let rl = foot_frame(&r.liftoff.pos);
        let vl = r.liftoff.vel;
        push(
            "extension rate at liftoff",
            "m/s",
            j,
            (rl[0] * vl[0] + rl[1] * vl[1] + rl[2] * vl[2]) / leg,
        );
        push("upward speed at liftoff", "m/s", j, vl[2]);
        if let Some(next) = records.get(j + 1) {
            push(
                "middle flight duration",
                "s",
                j,
                (r.apex_time - r.liftoff.t) + next.touchdown.t,
            );
        }
    }
    out
}

/// The leg stiffnesses `kc` and `kd` (a schedule's later ones are not counted), each least
/// over the steps, as [`Margin`]s: the model requires them positive, so they
/// are where a law runs out when it drives a stiffness to zero.
pub fn stiffnesses(records: &[StepRecord], mass: f64, leg: f64, g: f64) -> Vec<Margin> {
    // In N/m over the natural `m g / l`.
    let natural = mass * g / leg;
    let mut out: Vec<Margin> = Vec::new();
    for (j, r) in records.iter().enumerate() {
        for (name, value) in [
            ("stiffness kc", r.controls.kc),
            ("stiffness kd", r.controls.kd),
        ] {
            match out.iter_mut().find(|m| m.name == name) {
                Some(m) if value < m.value => {
                    m.value = value;
                    m.step = j;
                    m.relative = value / natural;
                }
                Some(_) => {}
                None => out.push(Margin {
                    name: name.to_string().into(),
                    step: j,
                    value,
                    unit: "N/m".into(),
                    relative: value / natural,
                }),
            }
        }
    }
    out
}

/// The rows and columns to blame for a rank-deficient `j` (rows, columns named): the support
/// of the left null vectors, and the columns those rows depend on (a block with more rows
/// than columns can never have full row rank, e.g. Appendix B's 2×1 mediolateral block).
pub(crate) fn blame(j: &DMatrix<f64>, rank: usize, rows: &[String], cols: &[String]) -> Blame {
    let (n, m) = (j.nrows(), j.ncols());
    let mut blamed_rows = vec![false; n];
    // The caller decomposed the same matrix already; a failure here only loses the blame.
    if let Ok(d) = svd(j, true)
        && let Some(u) = &d.u
    {
        // Columns of `u` are sorted like the singular values, largest first: the ones past
        // the rank span the left null space (with the rows beyond the columns, if any).
        for k in rank..u.ncols() {
            let col = u.column(k);
            let max = col.amax();
            for i in 0..n {
                if col[i].abs() > 1e-6 * max {
                    blamed_rows[i] = true;
                }
            }
        }
    }
    let row_max = j.amax();
    let mut used_cols = vec![false; m];
    for i in (0..n).filter(|&i| blamed_rows[i]) {
        for c in 0..m {
            if j[(i, c)].abs() > 1e-10 * row_max {
                used_cols[c] = true;
            }
        }
    }
    let r: Vec<String> = (0..n)
        .filter(|&i| blamed_rows[i])
        .map(|i| rows[i].clone())
        .collect();
    let c: Vec<String> = (0..m)
        .filter(|&i| used_cols[i])
        .map(|i| cols[i].clone())
        .collect();
    let message = if c.is_empty() {
        if r.len() == 1 {
            format!(
                "the row {} does not depend on any unknown at the reference (its derivatives are zero)",
                listed(&r)
            )
        } else {
            format!(
                "the rows {} do not depend on any unknown at the reference (their derivatives are zero)",
                listed(&r)
            )
        }
    } else if c.len() < r.len() {
        format!(
            "the rows {} depend on the columns {} alone: a {}×{} block cannot have rank {}",
            listed(&r),
            listed(&c),
            r.len(),
            c.len(),
            r.len()
        )
    } else {
        format!(
            "the rows {} are linearly dependent through the columns {}",
            listed(&r),
            listed(&c)
        )
    };
    Blame {
        rows: r,
        columns: c,
        message,
    }
}

/// Names for a message: all of them up to 8, else the first 8 and how many there are, so a
/// long horizon does not make a message of kilobytes (the report lists them all).
fn listed(names: &[String]) -> String {
    const SHOWN: usize = 8;
    if names.len() <= SHOWN {
        names.join(", ")
    } else {
        format!("{}, … ({} in all)", names[..SHOWN].join(", "), names.len())
    }
}

pub(crate) fn rank_of(sv: &[f64]) -> usize {
    let max = sv.first().copied().unwrap_or(0.0);
    sv.iter().filter(|&&s| s > RANK_TOLERANCE * max).count()
}

/// Least horizon `N` (up to `max`) for which the criteria of the final apex, linearised along
/// the reference trajectory, are reachable by the free controls: `rank H [A^{N-1}B_0, …, B_{N-1}]
/// = number of criteria` (§2.4; for a neutral gait this is `rank H [B, AB, …, A^{N-1}B]`).
pub fn least_horizon(map: &TargetMap, max: usize) -> Option<usize> {
    least_horizons(map, max).0
}

/// [`least_horizon`], and the same where singular values below [`ILL_CONDITIONED`] of the
/// largest count as zero (what noise of that relative size would leave of the rank).
pub fn least_horizons(map: &TargetMap, max: usize) -> (Option<usize>, Option<usize>) {
    let slip = &map.slip;
    let n_c = map.problem.criteria.len();
    if n_c == 0 {
        return (Some(0), Some(0));
    }
    let mut exact = None;
    let free: Vec<usize> = {
        let mut f: Vec<usize> = map
            .unknowns
            .iter()
            .filter(|u| u.step == 0)
            .map(|u| u.index)
            .collect();
        f.dedup();
        f
    };
    let Ok((xs, us)) = map.gait.reference(slip, map.start + max) else {
        return (None, None);
    };
    let l = slip.params.leg();
    for n in 1..=max {
        let cs: Vec<Vec<f64>> = us[map.start..map.start + n]
            .iter()
            .map(|u| {
                let mut c = map.chart.from_angles(u, l).to_vec();
                c.extend(slip.actuation.neutral(u.kd));
                c
            })
            .collect();
        let per_step = slip.controls_per_step();
        let Ok(rj) = slip.rn_jacobian_in(map.chart, &xs[map.start], &cs) else {
            return (exact, None);
        };
        // H: gradient of each criterion at the reference final apex.
        let xn = rj.apexes[n];
        let h = criteria_gradient(map, &xn);
        let mut b = DMatrix::zeros(5, free.len() * n);
        for (step, c) in cs.iter().enumerate() {
            for (k, &i) in free.iter().enumerate() {
                let scale = if i >= 2 { c[i].abs().max(1.0) } else { 1.0 };
                b.set_column(
                    step * free.len() + k,
                    &(rj.d_controls.column(per_step * step + i) * scale),
                );
            }
        }
        let hb = &h * &b;
        // Equilibrate rows so units do not decide the rank.
        let mut hb = hb;
        for mut row in hb.row_iter_mut() {
            let m = row.amax();
            if m > 0.0 {
                row /= m;
            }
        }
        let sv = singular_values(&hb).unwrap_or_default();
        if exact.is_none() && rank_of(&sv) == n_c {
            exact = Some(n);
        }
        let max = sv.first().copied().unwrap_or(0.0);
        if sv.iter().filter(|&&s| s > ILL_CONDITIONED * max).count() == n_c {
            return (exact, Some(n));
        }
    }
    (exact, None)
}

fn criteria_gradient(map: &TargetMap, x: &Apex<f64>) -> DMatrix<f64> {
    type D5 = DualSVec64<5>;
    let xa = x.to_array();
    let xd: Apex<D5> = Apex::from_array(std::array::from_fn(|i| D5::from_re(xa[i]).derivative(i)));
    let n_c = map.problem.criteria.len();
    let mut h = DMatrix::zeros(n_c, 5);
    for i in 0..n_c {
        let v = map.criterion_value(i, &xd);
        if let Some(eps) = &v.eps.0 {
            for c in 0..5 {
                h[(i, c)] = eps[c];
            }
        }
    }
    h
}

/// Condition 2 from the margins of the reference trajectory (or why it leaves the domain),
/// with the margins reported.
pub(crate) fn condition_2(margins: Result<Vec<Margin>, String>) -> (ConditionReport, Vec<Margin>) {
    match margins {
        Ok(ms) => {
            let worst = smallest(&ms)
                .map(|m| format!("; smallest margin: {m}"))
                .unwrap_or_default();
            let inside = ms.iter().all(|m| m.value > 0.0);
            (
                ConditionReport {
                    number: 2,
                    holds: inside,
                    message: if inside {
                        format!(
                            "condition 2 holds: the reference point lies inside the domain{worst}"
                        )
                    } else {
                        format!(
                            "condition 2 fails: the reference point is on the domain's boundary{worst}"
                        )
                    },
                },
                ms,
            )
        }
        Err(e) => (
            ConditionReport {
                number: 2,
                holds: false,
                message: format!(
                    "condition 2 fails: the reference trajectory leaves the domain: {e}"
                ),
            },
            Vec::new(),
        ),
    }
}

/// Condition 3 at the reference: the rank of the scaled `df/dU` and its singular values, and
/// the rows and columns to blame where it fails.
pub(crate) struct Condition3 {
    pub rank: Option<usize>,
    pub singular: Vec<f64>,
    pub blame: Option<Blame>,
    pub report: ConditionReport,
}

/// [`Condition3`] for the scaled `df/dU` at the reference (or why it is not known), its rows
/// and columns named.
pub(crate) fn condition_3(
    f_u: Result<&DMatrix<f64>, String>,
    rows: &[String],
    cols: &[String],
) -> Condition3 {
    let decomposed = f_u.and_then(|m| {
        singular_values(m)
            .map(|sv| (m, sv))
            .map_err(|e| format!("df/dU at the reference: {e}"))
    });
    let (m_, sv) = match decomposed {
        Ok(x) => x,
        Err(e) => {
            return Condition3 {
                rank: None,
                singular: Vec::new(),
                blame: None,
                report: ConditionReport {
                    number: 3,
                    holds: false,
                    message: format!("condition 3 cannot be tested: {e}"),
                },
            };
        }
    };
    let rank = rank_of(&sv);
    let (n, m) = (m_.nrows(), m_.ncols());
    let full = n.min(m);
    let smallest = sv.last().copied().unwrap_or(0.0);
    let ratio = smallest / sv.first().copied().unwrap_or(1.0);
    let (blame_, holds, message) = if rank == full && n == m {
        (
            None,
            true,
            format!(
                "condition 3 holds: df/dU has full rank {rank} (smallest singular value {smallest:.4e}, {ratio:.2e} of the largest)"
            ),
        )
    } else if n != m {
        (
            None,
            false,
            format!(
                "condition 3 cannot hold: df/dU is {n}×{m}, not square (see condition 1); its rank is {rank}"
            ),
        )
    } else {
        let b = blame(m_, rank, rows, cols);
        let msg = format!(
            "condition 3 fails: df/dU has rank {rank} < {full} (smallest singular value {smallest:.2e}): {}",
            b.message
        );
        (Some(b), false, msg)
    };
    Condition3 {
        rank: Some(rank),
        singular: sv,
        blame: blame_,
        report: ConditionReport {
            number: 3,
            holds,
            message,
        },
    }
}

/// What holds but only just: condition 3 ill-conditioned, a least horizon that noise of
/// [`ILL_CONDITIONED`] would change (`least`, `noisy` from [`least_horizons`]).
pub(crate) fn warnings(c3: &Condition3, least: Option<usize>, noisy: Option<usize>) -> Vec<String> {
    let mut warnings = Vec::new();
    if let (true, Some(&max), Some(&min)) = (
        c3.rank.is_some() && c3.report.holds,
        c3.singular.first(),
        c3.singular.last(),
    ) && min < ILL_CONDITIONED * max
    {
        warnings.push(format!(
            "df/dU is ill-conditioned at the reference: its smallest singular value is {:.2e} of the largest (below {ILL_CONDITIONED:.0e}). Condition 3 holds, but a relative error of that size in the model or the gait makes df/dU singular, and a solve's residual is amplified {:.1e} times in the controls",
            min / max,
            max / min
        ));
    }
    if least != noisy {
        let say =
            |n: Option<usize>| n.map_or("more than the steps tried".to_string(), |n| n.to_string());
        warnings.push(format!(
            "the least horizon is {} at rank tolerance {RANK_TOLERANCE:.0e} but {} where singular values below {ILL_CONDITIONED:.0e} of the largest count as zero: noise of that size would change it",
            say(least),
            say(noisy)
        ));
    }
    warnings
}

/// The three conditions of §2.3 and the least horizon for a lowered problem.
pub fn check(map: &TargetMap) -> CheckReport {
    let p = &map.problem;
    let c1 = &p.condition_1;
    let mut conditions = vec![ConditionReport {
        number: 1,
        holds: c1.holds,
        message: c1.message.clone(),
    }];

    // Condition 2: the reference trajectory and its margins.
    let records = map
        .slip
        .records_in(map.chart, &map.reference_apexes[0], &map.reference_controls);
    let (c2, margins) = condition_2(
        records
            .map(|recs| {
                let params = &map.slip.params;
                margins(
                    &recs,
                    &map.slip.law,
                    params.mass(),
                    params.leg(),
                    params.gravity(),
                )
            })
            .map_err(|e| e.to_string()),
    );
    conditions.push(c2);

    // Condition 3: full rank of the scaled df/dU at the reference.
    let p0 = map.reference_parameters();
    let linearised = match map.reference_linearisation() {
        Some(lin) => Ok(lin.clone()),
        None => map
            .linearise(&p0, &map.reference_unknowns)
            .map_err(|e| e.to_string()),
    };
    let rows: Vec<String> = map.equations.iter().map(|e| e.text.clone()).collect();
    let cols: Vec<String> = map.unknowns.iter().map(|u| u.name.clone()).collect();
    let c3 = condition_3(
        linearised.as_ref().map(|l| &l.f_u).map_err(Clone::clone),
        &rows,
        &cols,
    );
    let mut blocks = None;
    if let Ok(lin) = &linearised {
        let deficient = c3
            .rank
            .is_some_and(|r| r < lin.f_u.nrows().min(lin.f_u.ncols()));
        if c3.rank.is_some() && lin.f_u.is_square() && (deficient || !map.slip.actuation.is_none())
        {
            blocks = super::blocks::blocks(map, &lin.f_u);
        }
    }
    conditions.push(c3.report.clone());
    let holds = conditions.iter().all(|c| c.holds);
    let (least, noisy) = least_horizons(map, 6.max(map.horizon + 2));
    let warnings = warnings(&c3, least, noisy);
    CheckReport {
        problem: p.name.clone(),
        holds,
        conditions,
        unknowns: c1.unknowns,
        criteria: c1.criteria,
        synergies: c1.synergies,
        margins,
        rank: c3.rank,
        singular_values: c3.singular,
        blame: c3.blame,
        blocks,
        least_horizon: least,
        warnings,
    }
}
