//! `problem.timelaw(...)`: the time-based law of `slipc timelaw` (docs/terrain.md) from
//! Python, with the GIL released: `slipc::commands::timelaw::run`, the CLI's call, so the
//! document is the CLI's `--json` document.
//!
//! Owns the argument conversions only; every number is computed by `slipc::deadbeat` and
//! `slipc::sim::blind`.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use slipc::commands::simulate::TerrainRequest;
use slipc::commands::timelaw::{
    self as cmd, Flags, GroundRange, RunRequest, SurvivalRequest, TableAt, TimeLawRequest,
};

use crate::error::Raised;
use crate::interrupt::interruptible;
use crate::spec::{PyProblem, figures, write};

/// The time-based law over `ground` (`FROM:TO:STEP`), with a run on `terrain` and a
/// survival study over `survival` (amplitudes) if given: the JSON document of `slipc timelaw
/// --json` and the CLI's exit status (0 the law exists and a run completed, 1 not).
#[pyfunction]
#[pyo3(signature = (problem, ground, table_at="apex".to_string(), tolerance=None, terrain=None, steps=20, survival=None, seeds=20, csv=None, figure=None, figure_style=None, world_set=None))]
#[allow(clippy::too_many_arguments)]
pub fn _timelaw(
    py: Python<'_>,
    problem: &Bound<'_, PyProblem>,
    ground: String,
    table_at: String,
    tolerance: Option<f64>,
    terrain: Option<String>,
    steps: usize,
    survival: Option<Vec<String>>,
    seeds: u64,
    csv: Option<PathBuf>,
    figure: Option<Vec<PathBuf>>,
    figure_style: Option<&Bound<'_, PyDict>>,
    world_set: Option<Vec<String>>,
) -> PyResult<(String, i32)> {
    let flags = Flags::PYTHON;
    let request = TimeLawRequest {
        grounds: GroundRange::parse(flags.ground, &ground).map_err(Raised::from)?,
        table_at: TableAt::parse("table_at", &table_at).map_err(Raised::from)?,
        tolerance,
        run: match terrain {
            Some(t) => Some(RunRequest {
                terrain: TerrainRequest::parse("terrain", &t).map_err(Raised::from)?,
                text: t,
                steps,
            }),
            None => None,
        },
        survival: match survival {
            Some(a) => Some(SurvivalRequest {
                amplitudes: SurvivalRequest::amplitudes(flags.survival, &a)
                    .map_err(Raised::from)?,
                seeds,
                steps,
            }),
            None => None,
        },
        world_set: world_set.unwrap_or_default(),
    };
    cmd::validate(&request, &flags).map_err(Raised::from)?;
    let figure = figure.unwrap_or_default();
    let figure_style = crate::spec::figure_style(figure_style)?;
    // Checked here, before the work: a wrong extension is told at once.
    figures(&figure, &figure_style)?;
    let (map, loaded) = (problem.get().map.clone(), problem.get().loaded.clone());
    // On its own thread, so Ctrl-C stops the wait within 50 ms (`interrupt`).
    let (text, status) = interruptible(py, move |_| -> Result<_, Raised> {
        let figs = figures(&figure, &figure_style)?;
        let r = cmd::run(&loaded, &map, &request, csv.as_deref(), &figs, &flags)?;
        write(&loaded, &r.files)?;
        Ok((r.document.to_string(), r.status))
    })??;
    Ok((text, status))
}
