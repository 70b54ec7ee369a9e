//! `slipc check` (and Python's `Problem.check`): the implicit function theorem's conditions
//! (§2.3), the margins, the least horizon (§2.4) and, when asked, the gains at the reference;
//! one problem, or every problem of a spec when none is named (never silently the first).
//!
//! Owns the choice of problems, the document of several (`{holds, problems: [...]}`, each as
//! `check --problem` prints it) and the files asked for. It must not render text.

use serde_json::Value;

use super::files::FileOut;
use super::gains::{self, GainsWanted};
use super::spec::{self, Loaded};
use crate::deadbeat::gains::{Gains, GainsError};
use crate::deadbeat::{CheckReport, check};
use crate::lower::TargetMap;
use crate::report::Failure;

/// One problem checked.
#[derive(Debug)]
pub struct Checked {
    pub report: CheckReport,
    /// The gains at the reference, when asked for.
    pub gains: Option<Result<Gains, GainsError>>,
    /// The same for a problem on a declared model.
    pub declared_gains: Option<Result<crate::deadbeat::declared::DeclaredGains, GainsError>>,
    /// `check --problem NAME --json`'s document.
    pub document: Value,
}

/// What `check` found.
#[derive(Debug)]
pub struct CheckOutput {
    pub problems: Vec<Checked>,
    /// Whether every problem's conditions hold (exit 0, else 1).
    pub holds: bool,
    /// The `--json` document.
    pub document: Value,
    /// The gains CSV, when asked for.
    pub files: Vec<FileOut>,
    /// The report of every declared model of the spec (docs/models.md).
    pub models: Vec<super::model::ModelReport>,
}

/// Check one lowered problem of `l`.
pub fn check_map(l: &Loaded, map: &TargetMap, wanted: GainsWanted<'_>) -> Checked {
    let report = check(map);
    let gains = wanted
        .any()
        .then(|| crate::deadbeat::gains::at_reference(map));
    let mut document = l.document(&report);
    if let Some(g) = &gains {
        gains::insert(&mut document, g);
    }
    Checked {
        report,
        gains,
        declared_gains: None,
        document,
    }
}

/// `check`: the problem named, else every problem of the spec.
pub fn run(
    l: &Loaded,
    problem: Option<&str>,
    wanted: GainsWanted<'_>,
) -> Result<CheckOutput, Failure> {
    let models = l
        .spec
        .hybrids
        .iter()
        .map(|m| {
            super::model::report(m)
                .map_err(|leave| Failure::domain(&crate::model::DomainError { step: 0, leave }))
        })
        .collect::<Result<Vec<_>, _>>()?;
    // A spec of declared models alone: their reports are the check.
    if problem.is_none()
        && l.spec.problems.is_empty()
        && l.spec.declared_problems.is_empty()
        && !models.is_empty()
    {
        let document = l.document(&serde_json::json!({ "holds": true, "models": models }));
        return Ok(CheckOutput {
            problems: Vec::new(),
            holds: true,
            document,
            files: Vec::new(),
            models,
        });
    }
    /// A problem on the built-in SLIP or on a declared model.
    enum Which<'a> {
        Builtin(&'a crate::check::spec::Problem),
        Declared(&'a crate::check::spec::DeclaredProblem),
    }
    let problems: Vec<Which> = match problem {
        Some(n) => match l.spec.declared_problem(n) {
            Some(d) => vec![Which::Declared(d)],
            None => vec![Which::Builtin(spec::problem(l, Some(n))?)],
        },
        None => {
            let all: Vec<Which> = l
                .spec
                .problems
                .iter()
                .map(Which::Builtin)
                .chain(l.spec.declared_problems.iter().map(Which::Declared))
                .collect();
            if all.is_empty() {
                vec![Which::Builtin(spec::problem(l, None)?)]
            } else {
                all
            }
        }
    };
    if problems.len() > 1 && wanted.csv.is_some() {
        return Err(Failure::argument(format!(
            "--gains-csv writes the gains of one problem, and {} has {}: pick one with --problem",
            l.path,
            problems.len()
        )));
    }
    let mut out = Vec::new();
    let mut files = Vec::new();
    for p in problems {
        let c = match p {
            Which::Builtin(p) => {
                let map = spec::lower(l, p)?;
                check_map(l, &map, wanted)
            }
            Which::Declared(p) => {
                let map = super::declared::lower(l, p)?;
                super::declared::check_map(l, &map, wanted)
            }
        };
        if let (Some(path), Some(g)) = (wanted.csv, &c.gains) {
            files.push(gains::csv(path, g)?);
        }
        if let (Some(path), Some(g)) = (wanted.csv, &c.declared_gains) {
            files.push(gains::csv(path, g)?);
        }
        out.push(c);
    }
    let holds = out.iter().all(|c| c.report.holds);
    // One problem named: its document. Else every problem's, each as `check --problem`
    // would print it, and with declared models their reports beside them.
    let models = if problem.is_some() {
        Vec::new()
    } else {
        models
    };
    let document = match out.as_slice() {
        [one] if models.is_empty() => one.document.clone(),
        all => {
            let docs: Vec<Value> = all
                .iter()
                .map(|c| {
                    let mut d = c.document.clone();
                    if let Some(o) = d.as_object_mut() {
                        o.remove("schema");
                        o.remove("overrides");
                    }
                    d
                })
                .collect();
            let mut body = serde_json::json!({ "holds": holds, "problems": docs });
            if !models.is_empty()
                && let Some(o) = body.as_object_mut()
            {
                o.insert("models".into(), serde_json::json!(models));
            }
            l.document(&body)
        }
    };
    Ok(CheckOutput {
        problems: out,
        holds,
        document,
        files,
        models,
    })
}
