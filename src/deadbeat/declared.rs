//! The implicit function theorem's conditions (§2.3), the least horizon (§2.4) and the law at a
//! perturbed section (§2.5) for a problem on a declared hybrid model (docs/models.md): the
//! same questions `conditions` and `law` answer for the built-in SLIP, in the model's own
//! coordinates, controls and margins.
//!
//! Owns condition 2 for declared models (every declared margin, at every sample of the
//! reference trajectory where its phase is active, stays positive), condition 3's rank and
//! blame in the declared names, the least horizon, and the solve by continuation re-checked at
//! a finer accuracy. It must not integrate (`hybrid`) or build the map (`lower::declared`).

use std::borrow::Cow;

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::conditions::{
    CheckReport, ConditionReport, ILL_CONDITIONED, Margin, condition_2, condition_3, rank_of,
    warnings,
};
use super::gains::{GainsAt, GainsError, gain_matrix};
use super::law::{RowResidual, SolveFailure, row_residuals};
use crate::expr::Slot;
use crate::hybrid::{Model, Target};
use crate::lower::declared::DeclaredMap;
use crate::model::{Accuracy, Leave};
use crate::solve::{
    Continuation, ContinuationConfig, ContinuationStats, ParametrisedMap, Segment, singular_values,
};

/// The smallest value of every declared margin over one step from `coords` under `controls`
/// on a ground at height `ground`, each where its phase is active, with the largest (for the
/// margin's relative size).
fn step_margins(
    m: &Model,
    coords: &[f64],
    controls: &[f64],
    ground: f64,
    accuracy: &Accuracy,
) -> Result<Vec<(usize, f64, f64)>, Leave> {
    let mut samples: Vec<(f64, Vec<f64>)> = Vec::new();
    let (_, record) = m.step_recorded_on(coords, controls, ground, accuracy, &mut |_, t, s| {
        samples.push((t, s.to_vec()))
    })?;
    // The phase after each event, by time: a sample at an event's time is after its resets.
    let mut switches: Vec<(f64, Option<usize>)> = Vec::new();
    for e in &record.events {
        let to = m
            .events
            .iter()
            .find(|ev| ev.name == e.event)
            .map(|ev| match ev.to {
                Target::Phase(p) => Some(p),
                Target::Section => None,
            })
            .unwrap_or(None);
        switches.push((e.time, to));
    }
    let states = m.n_cont + m.n_disc;
    let mut out: Vec<(usize, f64, f64)> = Vec::new();
    for (t, s) in &samples {
        let phase = switches
            .iter()
            .rfind(|(te, _)| te <= t)
            .map_or(Some(m.start), |(_, p)| *p);
        let Some(phase) = phase else { continue };
        for &i in &m.phases[phase].margins {
            let v: f64 = m.margins[i].expr.eval(&|slot| match slot {
                Slot::Declared { index, .. } if index < states => s[index],
                Slot::Declared { index, .. } => {
                    controls.get(index - states).copied().unwrap_or(f64::NAN)
                }
                Slot::Ground => ground,
                _ => f64::NAN,
            });
            match out.iter_mut().find(|(j, _, _)| *j == i) {
                Some(e) => {
                    e.1 = e.1.min(v);
                    e.2 = e.2.max(v);
                }
                None => out.push((i, v, v)),
            }
        }
    }
    Ok(out)
}

/// The margins of the reference trajectory (condition 2): each declared margin's smallest
/// value over the horizon, the step where it is smallest, and that value over the largest the
/// margin takes (its `relative`: margins of different units compare as fractions of their own
/// range).
pub fn margins(map: &DeclaredMap) -> Result<Vec<Margin>, crate::model::DomainError> {
    margins_along(map, &map.reference_sections, &map.reference_controls)
}

/// [`margins`] along any trajectory of the map: the steps from `sections[j]` under
/// `controls[j]` on the map's ground (a solution's, for the domain explorer's edges).
pub fn margins_along(
    map: &DeclaredMap,
    sections: &[Vec<f64>],
    controls: &[Vec<f64>],
) -> Result<Vec<Margin>, crate::model::DomainError> {
    margins_on(map, sections, controls, map.ground())
}

/// [`margins_along`] with step `j` on a ground at height `ground[j]`
/// (`model::map::ground_at`).
pub fn margins_on(
    map: &DeclaredMap,
    sections: &[Vec<f64>],
    controls: &[Vec<f64>],
    ground: &[f64],
) -> Result<Vec<Margin>, crate::model::DomainError> {
    let m = map.model();
    let mut out: Vec<(usize, usize, f64, f64)> = Vec::new();
    for (step, (c, x)) in controls.iter().zip(sections).enumerate() {
        let h = crate::model::map::ground_at(ground, step);
        let ms = step_margins(m, x, c, h, &map.accuracy)
            .map_err(|leave| crate::model::DomainError { step, leave })?;
        for (i, lo, hi) in ms {
            match out.iter_mut().find(|(j, ..)| *j == i) {
                // Periodic gaits repeat a margin at every step up to rounding: the first
                // step where it is smallest is named.
                Some(e) => {
                    if lo < e.2 - 1e-9 * e.2.abs() {
                        e.1 = step;
                        e.2 = lo;
                    }
                    e.3 = e.3.max(hi);
                }
                None => out.push((i, step, lo, hi)),
            }
        }
    }
    Ok(out
        .into_iter()
        .map(|(i, step, lo, hi)| Margin {
            name: Cow::Owned(m.margins[i].name.clone()),
            step,
            value: lo,
            unit: Cow::Owned(unit_of_margin(m, i)),
            relative: if hi > 0.0 { lo / hi } else { lo },
        })
        .collect())
}

/// A margin's unit: its expression's, when it is a single variable; else blank.
fn unit_of_margin(m: &Model, i: usize) -> String {
    match &m.margins[i].expr {
        crate::expr::Expr::Slot(Slot::Declared { index, .. }) => m
            .vars
            .get(*index)
            .map(|v| v.unit.clone())
            .unwrap_or_default(),
        _ => String::new(),
    }
}

/// Least horizon `N` (up to `max`) at which the criteria of the final section, linearised
/// along the reference, are reachable by the free controls (§2.4), and the same where singular
/// values below [`ILL_CONDITIONED`] of the largest count as zero.
pub fn least_horizons(map: &DeclaredMap, max: usize) -> (Option<usize>, Option<usize>) {
    let n_c = map.problem.criteria.len();
    if n_c == 0 {
        return (Some(0), Some(0));
    }
    let m = map.model();
    let u = &map.gait.controls;
    let free: Vec<(usize, f64)> = map
        .unknowns
        .iter()
        .filter(|k| k.step == 0)
        .map(|k| (k.index, k.scale))
        .collect();
    let mut x = map.reference_sections[0].clone();
    // d x_n / d c_j for j < n, grown one step at a time.
    let mut dcs: Vec<DMatrix<f64>> = Vec::new();
    let mut exact = None;
    for n in 1..=max {
        let Some(Ok(j)) = m.jacobian(&x, u, &map.accuracy) else {
            return (exact, None);
        };
        for d in &mut dcs {
            *d = &j.d_coords * &*d;
        }
        dcs.push(j.d_controls);
        x = j.next;
        let h = map.criteria_gradient(&x);
        let mut b = DMatrix::zeros(x.len(), free.len() * n);
        for (step, d) in dcs.iter().enumerate() {
            for (k, &(i, scale)) in free.iter().enumerate() {
                b.set_column(step * free.len() + k, &(d.column(i) * scale));
            }
        }
        let mut hb = &h * &b;
        for mut row in hb.row_iter_mut() {
            let mx = row.amax();
            if mx > 0.0 {
                row /= mx;
            }
        }
        let sv = singular_values(&hb).unwrap_or_default();
        if exact.is_none() && rank_of(&sv) == n_c {
            exact = Some(n);
        }
        let top = sv.first().copied().unwrap_or(0.0);
        if sv.iter().filter(|&&s| s > ILL_CONDITIONED * top).count() == n_c {
            return (exact, Some(n));
        }
    }
    (exact, None)
}

/// The three conditions of §2.3 and the least horizon for a problem on a declared model.
pub fn check(map: &DeclaredMap) -> CheckReport {
    let p = &map.problem;
    let c1 = &p.condition_1;
    let (c2, ms) = condition_2(margins(map).map_err(|e| e.to_string()));
    let rows: Vec<String> = map.equations.iter().map(|e| e.text.clone()).collect();
    let cols: Vec<String> = map.unknowns.iter().map(|u| u.name.clone()).collect();
    let c3 = condition_3(Ok(&map.reference_linearisation().f_u), &rows, &cols);
    let conditions = vec![
        ConditionReport {
            number: 1,
            holds: c1.holds,
            message: c1.message.clone(),
        },
        c2,
        c3.report.clone(),
    ];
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
        margins: ms,
        rank: c3.rank,
        singular_values: c3.singular,
        blame: c3.blame,
        blocks: None,
        least_horizon: least,
        warnings,
    }
}

/// The deadbeat controls for one initial section of a declared model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeclaredSolution {
    /// Every step's controls, in the model's order (`control_names`).
    pub controls: Vec<Vec<f64>>,
    /// `x_0, …, x_N`, in the model's coordinates.
    pub sections: Vec<Vec<f64>>,
    /// `max |f - f*|` (unscaled, SI), re-evaluated at a finer accuracy.
    pub residual: f64,
    /// The same at the problem's own accuracy, scaled as Newton saw it.
    pub scaled_residual: f64,
    pub residuals: Vec<RowResidual>,
    /// `‖x_1 - x*_1‖` over every coordinate (units mixed, as the built-in's).
    pub one_step_distance: f64,
    pub stats: ContinuationStats,
    #[serde(skip)]
    pub unknowns: DVector<f64>,
}

/// The continuation settings of a problem's `solver` block.
pub fn config(map: &DeclaredMap) -> ContinuationConfig {
    super::law::continuation_config(&map.problem.solver)
}

/// Solve equation (16) at the initial section `x0` by continuation from the reference point,
/// and re-check the answer at a finer accuracy.
pub fn solve(
    map: &DeclaredMap,
    x0: &[f64],
    config: &ContinuationConfig,
) -> Result<DeclaredSolution, SolveFailure> {
    if map.equations.len() != map.dim() {
        return Err(SolveFailure::NotSquare {
            equations: map.equations.len(),
            unknowns: map.dim(),
        });
    }
    let path = Segment {
        from: map.reference_parameters(),
        to: map.parameters(x0),
    };
    let done = Continuation::new(*config)
        .run_from(
            map,
            &path,
            &map.reference_unknowns,
            Some(map.reference_linearisation()),
        )
        .map_err(SolveFailure::Continuation)?;
    Ok(finish(map, x0, done.u, done.residual, done.stats))
}

/// The solution `u` at `x0` (from continuation, or any root of `F`: `scaled` is its scaled
/// residual at the problem's accuracy, `stats` the continuation's work) re-checked at a finer
/// accuracy, with its sections, controls and one-step distance.
pub fn finish(
    map: &DeclaredMap,
    x0: &[f64],
    u: DVector<f64>,
    scaled: f64,
    stats: ContinuationStats,
) -> DeclaredSolution {
    let fine = map.accuracy.fine();
    let (rows, sections) = match (
        map.values_at(&fine, x0, &u),
        map.values_at(&map.accuracy, x0, &u),
    ) {
        (Ok((f, _)), Ok((_, s))) | (Err(_), Ok((f, s))) => (Some(f - map.target()), s),
        _ => (None, vec![x0.to_vec()]),
    };
    let (residual, residuals) =
        row_residuals(&map.equations, rows.as_ref(), map.problem.solver.tolerance);
    let one_step_distance = sections
        .get(1)
        .map(|a| {
            a.iter()
                .zip(&map.reference_sections[1])
                .map(|(x, y)| (x - y) * (x - y))
                .sum::<f64>()
                .sqrt()
        })
        .unwrap_or(f64::INFINITY);
    DeclaredSolution {
        controls: map.step_controls(&u),
        sections,
        residual,
        scaled_residual: scaled,
        residuals,
        one_step_distance,
        stats,
        unknowns: u,
    }
}

/// The check that `solve` converged where it says: `F` at the solution (for tests and
/// reports).
pub fn scaled_residual(map: &DeclaredMap, x0: &[f64], u: &DVector<f64>) -> Option<f64> {
    map.residual(&map.parameters(x0), u).ok().map(|r| r.amax())
}

/// One row of a declared problem's gain matrix: how an unknown moves with the initial section.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeclaredGainRow {
    /// The unknown, e.g. `theta[0]`.
    pub unknown: String,
    /// Its SI unit, as the model declares it.
    pub unit: String,
    /// `d unknown / d x_0[c]` for every section coordinate `c`, SI.
    pub gains: Vec<f64>,
}

/// The gain matrix `dU/dx0 = -(dF/dU)^-1 dF/dx0` of a declared problem at one point (§2.3).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeclaredGains {
    pub at: GainsAt,
    /// The initial section the gains are taken at.
    pub section: Vec<f64>,
    /// The columns: the section coordinates, with their units.
    pub coordinate_names: Vec<String>,
    pub coordinate_units: Vec<String>,
    pub rows: Vec<DeclaredGainRow>,
    /// Smallest over largest singular value of the scaled `dF/dU` (how far from a fold).
    pub conditioning: f64,
}

/// `dU/dx0` of a declared problem at `(x0, u)` (`u` the map's scaled unknowns), SI.
pub fn gains(
    map: &DeclaredMap,
    x0: &[f64],
    u: &DVector<f64>,
    at: GainsAt,
) -> Result<DeclaredGains, GainsError> {
    let (n, m) = (map.equations.len(), map.dim());
    if n != m {
        return Err(GainsError::NotSquare {
            equations: n,
            unknowns: m,
        });
    }
    let j = map
        .jacobians(x0, u)
        .map_err(|error| GainsError::Domain { error })?;
    let (du, ratio) = gain_matrix(&j.f_u, &j.f_x, &map.row_scales())?;
    let model = map.model();
    let rows = map
        .unknowns
        .iter()
        .enumerate()
        .map(|(k, unk)| DeclaredGainRow {
            unknown: unk.name.clone(),
            unit: unk.unit.clone(),
            gains: (0..x0.len()).map(|c| du[(k, c)] * unk.scale).collect(),
        })
        .collect();
    Ok(DeclaredGains {
        at,
        section: x0.to_vec(),
        coordinate_names: model.coord_names().iter().map(|s| s.to_string()).collect(),
        coordinate_units: model
            .coords
            .iter()
            .map(|&i| model.vars[i].unit.clone())
            .collect(),
        rows,
        conditioning: ratio,
    })
}

impl DeclaredGains {
    /// The matrix as CSV: one row per unknown, a column per coordinate (SI).
    pub fn csv_bytes(&self) -> Result<Vec<u8>, csv::Error> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut head = vec!["unknown".to_string(), "unit".to_string()];
        head.extend(
            self.coordinate_names
                .iter()
                .zip(&self.coordinate_units)
                .map(|(n, u)| match u.as_str() {
                    "" => format!("{n} [unit]"),
                    u => format!("{n} [unit per {u}]"),
                }),
        );
        w.write_record(&head)?;
        for r in &self.rows {
            let mut rec = vec![r.unknown.clone(), r.unit.clone()];
            rec.extend(r.gains.iter().map(|g| format!("{g:e}")));
            w.write_record(&rec)?;
        }
        w.into_inner()
            .map_err(|e| csv::Error::from(std::io::Error::other(e.to_string())))
    }
}
