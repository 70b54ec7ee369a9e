//! The commands on gaits and problems of declared hybrid models (docs/models.md): `check`,
//! `solve` and `gait`, as calls the CLI and the Python package share.
//!
//! Owns the choice between a built-in problem and a declared one (a name is looked up in
//! both; with no name, a spec whose problems are all declared picks its first), the
//! perturbation read in the model's own coordinates and units (and the ground heights
//! `ground[j]` of a model that reads `ground`), and the documents. It must not
//! render text.

use serde::Serialize;
use serde_json::Value;

use super::check::Checked;
use super::files::FileOut;
use super::gains::GainsWanted;
use super::spec::Loaded;
use super::values::Quantity;
use crate::check::spec::DeclaredProblem;
use crate::check::units::{Dim, si_value, unit_value};
use crate::deadbeat::CheckReport;
use crate::deadbeat::declared::{self, DeclaredGains, DeclaredSolution};
use crate::deadbeat::gains::{GainsAt, GainsError};
use crate::domain::declared::DeclaredAll;
use crate::gait::declared::SolvedGait;
use crate::lower::declared::{DeclaredMap, solve_declared_gait};
use crate::report::Failure;

/// The declared problem a command works on, if the name (or, with none, the spec) picks one.
pub fn pick<'a>(l: &'a Loaded, name: Option<&str>) -> Option<&'a DeclaredProblem> {
    match name {
        Some(n) => l.spec.declared_problem(n),
        None if l.spec.problems.is_empty() => l.spec.declared_problems.first(),
        None => None,
    }
}

/// Lower a declared problem; a gait that is not periodic, or a spec wrong at its reference
/// point, is a wrong spec (exit 2, located).
pub fn lower(l: &Loaded, p: &DeclaredProblem) -> Result<DeclaredMap, Failure> {
    DeclaredMap::lower(&l.spec, p).map_err(|e| super::spec::lower_failure(&e, l))
}

/// `check` of one declared problem: the document `check --problem NAME --json` prints, with
/// the gains at the reference when asked for.
pub fn check_map(l: &Loaded, map: &DeclaredMap, wanted: GainsWanted<'_>) -> Checked {
    let report: CheckReport = declared::check(map);
    let mut document = l.document(&report);
    if let Some(o) = document.as_object_mut() {
        o.insert("model".into(), serde_json::json!(map.model().name));
    }
    let gains = wanted.any().then(|| {
        declared::gains(
            map,
            &map.reference_sections[0],
            &map.reference_unknowns,
            GainsAt::Reference,
        )
    });
    if let Some(g) = &gains {
        super::gains::insert(&mut document, g);
    }
    Checked {
        report,
        gains: None,
        declared_gains: gains,
        document,
    }
}

/// The dimension of a unit as a declared model reports it (`m/s`, `N/m`; blank for none).
fn dim_of_unit(unit: &str) -> Dim {
    if unit.is_empty() || unit == "1" {
        return Dim::NONE;
    }
    crate::syntax::parse::parse_quantity(&format!("1 {unit}"))
        .ok()
        .and_then(|(_, u)| u)
        .and_then(|u| unit_value(&u.factors))
        .map_or(Dim::NONE, |(_, d)| d)
}

/// Section deltas and ground heights by name (the model's coordinates and `ground[j]`),
/// each a number (SI) or text with its unit: the deltas and the heights of steps `0..` up to
/// the last one named (a step not named is on the ground of the step before it, the first
/// ones before any height on the reference's flat ground at 0; none when no height is
/// named), as the built-in's `values::perturbation_on_ground`. A name given twice is refused.
pub fn perturbation_on_ground(
    map: &DeclaredMap,
    flag: &str,
    named: &[(String, Quantity)],
) -> Result<(Vec<f64>, Vec<f64>), Failure> {
    let (section, ground) = super::values::split_ground(flag, named)?;
    let d = perturbation(map, flag, &section)?;
    on_ground(map, flag, &ground)?;
    Ok((d, ground))
}

/// [`perturbation_on_ground`] from the CLI's `name=delta,…` text (`ground[0]=-10cm,z=1cm`).
pub fn perturbation_on_ground_text(
    map: &DeclaredMap,
    flag: &str,
    text: &str,
) -> Result<(Vec<f64>, Vec<f64>), Failure> {
    perturbation_on_ground(map, flag, &named_text(map, flag, text)?)
}

/// `map` on the ground heights `ground` of its first steps (docs/terrain.md): a usage
/// failure where they name a step beyond the horizon, or a height for a model that never
/// reads `ground`.
pub fn on_ground(map: &DeclaredMap, flag: &str, ground: &[f64]) -> Result<DeclaredMap, Failure> {
    if ground.len() > map.horizon {
        return Err(super::values::beyond_horizon(
            flag,
            ground.len() - 1,
            &map.problem.name,
            map.horizon,
        ));
    }
    map.on_ground(ground)
        .map_err(|e| Failure::argument(format!("{flag}: {e}")))
}

/// `name=delta,…` as named quantities, each value as text.
fn named_text(
    map: &DeclaredMap,
    flag: &str,
    text: &str,
) -> Result<Vec<(String, Quantity)>, Failure> {
    let mut named = Vec::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (name, value) = part.split_once('=').ok_or_else(|| {
            Failure::argument(format!(
                "{flag}: `{part}` is not `name=delta` (the section coordinates of model `{}`: {})",
                map.model().name,
                map.coordinate_names().join(", ")
            ))
        })?;
        named.push((
            name.trim().to_string(),
            Quantity::Text(value.trim().to_string()),
        ));
    }
    Ok(named)
}

/// `name=delta,…` (the CLI's `--perturb`) as named quantities for [`perturbation`].
pub fn perturbation_text(map: &DeclaredMap, flag: &str, text: &str) -> Result<Vec<f64>, Failure> {
    perturbation(map, flag, &named_text(map, flag, text)?)
}

/// Deltas of the model's section coordinates by name: each a number (SI) or text with a unit
/// of the coordinate's dimension (`5cm`, `-0.03m/s`), within the request limits. A coordinate
/// named twice is refused.
pub fn perturbation(
    map: &DeclaredMap,
    flag: &str,
    named: &[(String, Quantity)],
) -> Result<Vec<f64>, Failure> {
    let names = map.coordinate_names();
    let m = map.model();
    let mut d = vec![0.0; names.len()];
    let mut seen = vec![false; names.len()];
    for (name, q) in named {
        let i = names.iter().position(|n| n == name).ok_or_else(|| {
            let also = if super::values::ground_step(name).is_some() {
                " (a ground height `ground[j]` is a perturbation of `solve` and a slice axis of `domain`; a run's ground is `simulate --terrain`)"
            } else {
                ""
            };
            Failure::argument(format!(
                "{flag}: `{name}` is not a section coordinate of model `{}` ({}){also}",
                m.name,
                names.join(", ")
            ))
        })?;
        if seen[i] {
            return Err(Failure::argument(format!(
                "{flag}: `{name}` is given twice: give each coordinate once"
            )));
        }
        seen[i] = true;
        d[i] = match q {
            Quantity::Number(v) => *v,
            Quantity::Text(t) => si_value(t, dim_of_unit(&m.vars[m.coords[i]].unit))
                .map_err(|e| Failure::argument(format!("{flag}: {name}: {e}")))?,
        };
    }
    let unit = |i: usize| m.vars[m.coords[i]].unit.clone();
    super::limits::deltas_in(flag, &names, &unit, &d)?;
    Ok(d)
}

/// `NAME=LO:HI,…` (the CLI's `--control-range`) as named bounds for [`control_ranges`].
pub fn control_ranges_text(
    map: &DeclaredMap,
    flag: &str,
    text: &str,
) -> Result<Vec<(String, f64, f64)>, Failure> {
    let mut named = Vec::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let bad = || {
            Failure::argument(format!(
                "{flag}: `{part}` is not `name=lo:hi` (the controls of model `{}`: {})",
                map.model().name,
                map.model().control_names().join(", ")
            ))
        };
        let (name, bounds) = part.split_once('=').ok_or_else(bad)?;
        let (from, to) = bounds.split_once(':').ok_or_else(bad)?;
        named.push((
            name.trim().to_string(),
            Quantity::Text(from.trim().to_string()),
            Quantity::Text(to.trim().to_string()),
        ));
    }
    control_ranges(map, flag, &named)
}

/// Ranges of the model's controls by name, their bounds numbers (SI) or text with a unit of
/// the control's dimension (`10deg`, `15kN/m`); whether each range can be drawn is
/// `reach::declared::ranges`' to say.
pub fn control_ranges(
    map: &DeclaredMap,
    flag: &str,
    named: &[(String, Quantity, Quantity)],
) -> Result<Vec<(String, f64, f64)>, Failure> {
    let m = map.model();
    let names = m.control_names();
    let units = m.control_units();
    named
        .iter()
        .map(|(name, from, to)| {
            let i = names.iter().position(|n| n == name).ok_or_else(|| {
                Failure::argument(format!(
                    "{flag}: `{name}` is not a control of model `{}` ({})",
                    m.name,
                    names.join(", ")
                ))
            })?;
            let value = |q: &Quantity| match q {
                Quantity::Number(v) => Ok(*v),
                Quantity::Text(t) => si_value(t, dim_of_unit(&units[i]))
                    .map_err(|e| Failure::argument(format!("{flag}: {name}: {e}"))),
            };
            Ok((name.clone(), value(from)?, value(to)?))
        })
        .collect()
}

/// One slice axis along the section coordinate `name` or the ground height `ground[j]` of a
/// model that reads `ground` (index `n + j`, docs/terrain.md), its bounds (deltas; a ground
/// height's from the reference's flat ground at 0) numbers (SI) or text with a unit of the
/// axis's dimension, within the request limits.
pub fn axis(
    map: &DeclaredMap,
    flag: &str,
    name: &str,
    from: &Quantity,
    to: &Quantity,
) -> Result<crate::domain::Axis, Failure> {
    let names = map.coordinate_names();
    let m = map.model();
    if let Some(j) = super::values::ground_step(name) {
        let j = j.map_err(|e| Failure::argument(format!("{flag}: {e}")))?;
        // The horizon and whether the model reads `ground`, said as `solve` says them.
        on_ground(map, flag, &vec![0.0; j + 1])?;
        if !m.reads_ground {
            return Err(Failure::argument(format!(
                "{flag}: {}",
                crate::lower::LowerError::GroundNotRead(m.name.clone())
            )));
        }
        let (from, to) = (
            super::values::ground_value(flag, name, from)?,
            super::values::ground_value(flag, name, to)?,
        );
        return Ok(crate::domain::Axis {
            name: name.to_string(),
            index: names.len() + j,
            from,
            to,
        });
    }
    let index = names.iter().position(|n| *n == name).ok_or_else(|| {
        Failure::argument(format!(
            "{flag}: `{name}` is not a section coordinate of model `{}` ({})",
            m.name,
            names.join(", ")
        ))
    })?;
    let value = |q: &Quantity| match q {
        Quantity::Number(v) => Ok(*v),
        Quantity::Text(t) => si_value(t, dim_of_unit(&m.vars[m.coords[index]].unit))
            .map_err(|e| Failure::argument(format!("{flag}: {name}: {e}"))),
    };
    let (from, to) = (value(from)?, value(to)?);
    let unit = |_| m.vars[m.coords[index]].unit.clone();
    super::limits::deltas_in(flag, &[name, name], &unit, &[from, to])?;
    Ok(crate::domain::Axis {
        name: name.to_string(),
        index,
        from,
        to,
    })
}

/// The document of `slipc solve` on a declared problem.
#[derive(Debug, Serialize)]
pub struct DeclaredSolveDocument<'a> {
    pub problem: &'a str,
    pub model: &'a str,
    /// The section coordinates' names, the order of every section below.
    pub coordinate_names: Vec<&'a str>,
    /// The controls' names, the order of every step's controls.
    pub control_names: Vec<&'a str>,
    pub perturbation: &'a [f64],
    /// The ground height of each of the horizon's steps (m; all 0 on the reference's flat
    /// ground).
    pub ground: &'a [f64],
    pub initial: Vec<f64>,
    pub branch: &'static str,
    #[serde(flatten)]
    pub solution: &'a DeclaredSolution,
    pub reference_sections: &'a [Vec<f64>],
}

/// The document of `slipc solve --all` on a declared problem.
#[derive(Debug, Serialize)]
pub struct DeclaredAllDocument<'a> {
    pub problem: &'a str,
    pub model: &'a str,
    pub coordinate_names: Vec<&'a str>,
    pub control_names: Vec<&'a str>,
    pub perturbation: &'a [f64],
    /// The ground height of each of the horizon's steps (m).
    pub ground: &'a [f64],
    pub initial: &'a [f64],
    #[serde(flatten)]
    pub all: &'a DeclaredAll,
    /// Why the straight path failed, when it did, as the error object of every command.
    pub straight_error: Option<crate::diag::ErrorObject>,
    pub reference_sections: &'a [Vec<f64>],
}

/// What `solve --all` found on a declared problem: the search and its `--json` document.
#[derive(Debug)]
pub struct DeclaredAllSolved {
    pub all: DeclaredAll,
    pub document: Value,
}

/// Every solution found at the reference section plus `delta` on `map`'s ground
/// ([`on_ground`]) (`slipc solve --all`): the
/// straight path's, the reference section's others continued there, deflation from `starts`
/// seeded starts in the search region (`domain::declared::REGION`; at most
/// `domain::solutions::MAX_STARTS`). No solution at all is the straight path's failure (exit
/// 1).
pub fn solve_all(
    l: &Loaded,
    map: &DeclaredMap,
    delta: &[f64],
    starts: Option<usize>,
) -> Result<DeclaredAllSolved, Failure> {
    let starts = starts.unwrap_or(crate::domain::declared::ALL_STARTS);
    let most = crate::domain::solutions::MAX_STARTS;
    if starts > most {
        return Err(Failure::argument(format!(
            "--starts {starts} is beyond the limit of {most}"
        )));
    }
    let x0: Vec<f64> = map.reference_sections[0]
        .iter()
        .zip(delta)
        .map(|(a, b)| a + b)
        .collect();
    let sheets = crate::domain::declared::reference_sheets(map);
    let all = crate::domain::declared::all_solutions(map, &x0, &sheets, starts);
    if all.solutions.is_empty() {
        return Err(all.straight_failure.as_ref().map_or_else(
            || {
                Failure::coded(
                    "solve.no_convergence",
                    "no solution was found at this section",
                    1,
                )
            },
            |e| Failure::law(e, None),
        ));
    }
    let document = l.document(&DeclaredAllDocument {
        problem: &map.problem.name,
        model: &map.model().name,
        coordinate_names: map.coordinate_names(),
        control_names: map.model().control_names(),
        perturbation: delta,
        ground: map.ground(),
        initial: &x0,
        all: &all,
        straight_error: all
            .straight_failure
            .as_ref()
            .map(|e| Failure::law(e, None).object()),
        reference_sections: &map.reference_sections,
    });
    Ok(DeclaredAllSolved { all, document })
}

/// What `solve` found on a declared problem.
#[derive(Debug)]
pub struct DeclaredSolved {
    pub perturbation: Vec<f64>,
    /// The map on the perturbation's ground heights (the lowered map itself on flat ground).
    pub map: DeclaredMap,
    pub solution: DeclaredSolution,
    /// The gains at the solution, when asked for.
    pub gains: Option<Result<DeclaredGains, GainsError>>,
    /// The gains CSV, when asked for.
    pub files: Vec<FileOut>,
    /// The `--json` document.
    pub document: Value,
}

/// Solve `map` at the reference section plus `delta` on the ground heights `ground` of its
/// first steps (none: the reference's flat ground) on the straight path from the reference,
/// with the gains at the solution when asked for.
pub fn solve(
    l: &Loaded,
    map: &DeclaredMap,
    delta: Vec<f64>,
    ground: &[f64],
    wanted: GainsWanted<'_>,
) -> Result<DeclaredSolved, Failure> {
    let on = on_ground(map, "perturb", ground)?;
    let map = &on;
    let x0: Vec<f64> = map.reference_sections[0]
        .iter()
        .zip(&delta)
        .map(|(a, b)| a + b)
        .collect();
    let solution = declared::solve(map, &x0, &declared::config(map)).map_err(|e| {
        let mut f = Failure::law(&e, None);
        if let crate::deadbeat::SolveFailure::Continuation(c) = &e {
            let names = map.coordinate_names();
            let mut at: Vec<String> = names
                .iter()
                .zip(&delta)
                .filter(|(_, d)| **d != 0.0)
                .map(|(n, d)| format!("{n} {:+.6}", d * c.reached))
                .collect();
            at.extend(
                map.ground()
                    .iter()
                    .enumerate()
                    .filter(|(_, h)| **h != 0.0)
                    .map(|(j, h)| format!("ground[{j}] {:+.6}", h * c.reached)),
            );
            if !at.is_empty() {
                f.message = format!(
                    "{}; the law was continued up to {}",
                    f.message,
                    at.join(", ")
                );
            }
        }
        f
    })?;
    let gains = wanted
        .any()
        .then(|| declared::gains(map, &x0, &solution.unknowns, GainsAt::Solution));
    let mut document = l.document(&DeclaredSolveDocument {
        problem: &map.problem.name,
        model: &map.model().name,
        coordinate_names: map.coordinate_names(),
        control_names: map.model().control_names(),
        perturbation: &delta,
        ground: map.ground(),
        initial: x0.clone(),
        branch: "straight",
        solution: &solution,
        reference_sections: &map.reference_sections,
    });
    let mut files = Vec::new();
    if let Some(g) = &gains {
        super::gains::insert(&mut document, g);
        if let Some(path) = wanted.csv {
            files.push(super::gains::csv(path, g)?);
        }
    }
    Ok(DeclaredSolved {
        perturbation: delta,
        map: on.clone(),
        solution,
        gains,
        files,
        document,
    })
}

/// The report of a declared gait (`slipc gait`).
#[derive(Debug, Clone, Serialize)]
pub struct DeclaredGaitReport {
    pub name: String,
    pub model: String,
    /// The section coordinates' names, the order of `coordinates` and `next`.
    pub coordinate_names: Vec<String>,
    pub control_names: Vec<String>,
    #[serde(flatten)]
    pub gait: SolvedGait,
    /// The step's duration (s) and its events, from the gait's start.
    pub duration: f64,
    pub events: Vec<(String, f64)>,
}

/// The declared gait `name`, solved at the default integrator accuracy.
pub fn gait(l: &Loaded, name: &str) -> Result<DeclaredGaitReport, Failure> {
    let accuracy = crate::model::Accuracy::default();
    let g = solve_declared_gait(&l.spec, name, &accuracy)
        .map_err(|e| super::spec::lower_failure(&e, l))?;
    let m = &g.solved;
    let (_, record) = m
        .step_recorded(&g.coordinates, &g.controls, &accuracy, &mut |_, _, _| {})
        .map_err(|leave| Failure::domain(&crate::model::DomainError { step: 0, leave }))?;
    Ok(DeclaredGaitReport {
        name: g.name.clone(),
        model: g.model.clone(),
        coordinate_names: m.coord_names().iter().map(|s| s.to_string()).collect(),
        control_names: m.control_names().iter().map(|s| s.to_string()).collect(),
        duration: record.duration,
        events: record
            .events
            .iter()
            .map(|e| (e.event.clone(), e.time))
            .collect(),
        gait: g,
    })
}
