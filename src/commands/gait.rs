//! `slipc gait` (and Python's `Spec.gait`, `Spec.gait_sweep`): the solved reference gaits of a
//! spec, or a family of gaits over one defining value (`lower::gait_sweep`) with its CSV.
//!
//! Owns the choice of gaits (the one named, else every gait of the file), the sweep's
//! argument checks (its gait must be the one `--gait` names; a field set by `--set` cannot
//! be swept) and the failures: a wrong name or sweep is a usage failure, an impossible gait
//! the spec's (exit 2). It must not render text.

use std::path::Path;

use serde::Serialize;

use super::files::FileOut;
use super::spec::{self, Loaded};
use crate::lower::gait_sweep::{self, GaitSweep};
use crate::lower::{GaitReport, SweepArg, SweepError};
use crate::report::Failure;

/// The document of `slipc gait --json`.
#[derive(Debug, Serialize)]
pub struct GaitsDoc {
    pub gaits: Vec<GaitReport>,
    /// Periodic gaits of declared models (docs/models.md).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub declared: Vec<super::declared::DeclaredGaitReport>,
}

/// The gait `name`, solved; a name the spec does not have is a usage failure listing those it
/// has.
pub fn gait(l: &Loaded, name: &str) -> Result<GaitReport, Failure> {
    if l.spec.gait(name).is_none() {
        let all: Vec<&str> = l
            .spec
            .gaits
            .iter()
            .map(|g| g.name.as_str())
            .chain(l.spec.declared_gaits.iter().map(|g| g.name.as_str()))
            .collect();
        return Err(Failure::argument(format!(
            "no gait named `{name}` in {} (it has: {})",
            l.path,
            all.join(", ")
        )));
    }
    crate::lower::gait_report(&l.spec, name).map_err(|e| spec::lower_failure(&e, l))
}

/// The gait named, else every gait of the spec, in the file's order.
pub fn gaits(l: &Loaded, name: Option<&str>) -> Result<GaitsDoc, Failure> {
    if let Some(n) = name
        && l.spec.declared_gait(n).is_some()
    {
        return Ok(GaitsDoc {
            gaits: Vec::new(),
            declared: vec![super::declared::gait(l, n)?],
        });
    }
    let names: Vec<&str> = match name {
        Some(n) => vec![n],
        None => l.spec.gaits.iter().map(|g| g.name.as_str()).collect(),
    };
    let gaits = names
        .into_iter()
        .map(|n| gait(l, n))
        .collect::<Result<Vec<_>, _>>()?;
    let declared = match name {
        Some(_) => Vec::new(),
        None => l
            .spec
            .declared_gaits
            .iter()
            .map(|g| super::declared::gait(l, &g.name))
            .collect::<Result<Vec<_>, _>>()?,
    };
    Ok(GaitsDoc { gaits, declared })
}

/// `NAME=FROM:TO:STEP`, read before the spec is (a malformed argument is told first).
pub fn sweep_arg(text: &str) -> Result<SweepArg, Failure> {
    SweepArg::parse(text).map_err(|e| Failure::argument(e.to_string()))
}

/// The family of gaits `arg` asks for, with its CSV when `csv` names a file. `gait`, when
/// given, must be the swept gait.
pub fn sweep(
    l: &Loaded,
    arg: &SweepArg,
    gait: Option<&str>,
    csv: Option<&Path>,
) -> Result<(GaitSweep, Vec<FileOut>), Failure> {
    if let Some(g) = gait
        && arg.name.split('.').next() != Some(g)
    {
        return Err(Failure::argument(format!(
            "--gait {g} and --sweep {} name different gaits: the sweep solves its own gait",
            arg.name
        )));
    }
    let fail = |e: SweepError| match e {
        SweepError::Lower(e) => spec::lower_failure(&e, l),
        e @ SweepError::Argument(_) => Failure::argument(e.to_string()),
    };
    let set: Vec<String> = l.overrides.iter().map(|o| o.name.clone()).collect();
    let plan = gait_sweep::plan(&l.spec, arg, &set).map_err(fail)?;
    let sweep = crate::lower::gait_sweep(&l.source, &l.spec, &plan).map_err(fail)?;
    let files = csv
        .map(|p| {
            FileOut::new(
                "--csv",
                p,
                sweep.csv().into_bytes(),
                format!("{} rows", sweep.rows.len()),
            )
        })
        .into_iter()
        .collect();
    Ok((sweep, files))
}
