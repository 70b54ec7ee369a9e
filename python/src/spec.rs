//! `Spec`, `Model` and `Problem`: a checked spec and what the command line does with it
//! (`check`, `solve`, `gait`, `gait_sweep`, `simulate`), each answered with the document its `--json` prints.
//!
//! Owns the argument checks of the Python calls (names of apex components, finite values, the
//! CLI's limits) and the gait report's shape, which mirrors `src/cli/gait.rs` field for field
//! (a test compares them with the CLI's output); a simulated run is `sim::command`'s, as for
//! the CLI. Every long call runs with the GIL released.

use std::collections::BTreeMap;
use std::sync::Arc;

use pyo3::prelude::*;
use slipc::check::spec::{Spec, Spring};
use slipc::deadbeat::law::{self, Perturbation, SolveFailure};
use slipc::lower::{SweepArg, SweepError, TargetMap, pick_problem};
use slipc::model::{Accuracy, Apex, Params, Slip};
use slipc::sim::{Disturbance, Policy, RunConfig, Simulator, command};

use crate::error::{self, Raised, document};
use slipc::report::Failure;

/// The CLI's limit on apex deltas, disturbances and slice bounds (m or m/s; docs/cli.md).
pub const MAX_DELTA: f64 = 100.0;
/// The CLI's limit on the steps of one simulated run.
pub const MAX_STEPS: usize = 10_000;

/// A spec as read: its bytes (the domain map's fingerprint), text, and the checked spec.
pub struct Loaded {
    pub path: String,
    pub bytes: Vec<u8>,
    pub source: String,
    pub spec: Spec,
}

impl Loaded {
    pub fn from_bytes(bytes: Vec<u8>, path: String) -> Result<Loaded, Raised> {
        let source = match slipc::syntax::source_from_bytes(&bytes) {
            Ok(s) => s.to_string(),
            Err(d) => return Err(error::diagnostics(&d, "", &path)),
        };
        match slipc::check::check_source(&source) {
            Ok(spec) => Ok(Loaded {
                path,
                bytes,
                source,
                spec,
            }),
            Err(d) => Err(error::diagnostics(&d, &source, &path)),
        }
    }
}

/// Deltas of the initial apex by component name (`x, xd, y, yd, z`), within the CLI's limits.
pub fn perturbation(
    what: &str,
    deltas: Option<BTreeMap<String, f64>>,
) -> Result<Perturbation, Raised> {
    let mut d = [0.0; 5];
    for (name, v) in deltas.unwrap_or_default() {
        let Some(i) = Apex::<f64>::NAMES.iter().position(|n| *n == name) else {
            return Err(Raised::usage(format!(
                "{what}: `{name}` is not an apex component (x, xd, y, yd, z)"
            )));
        };
        if !(v.abs() <= MAX_DELTA) {
            return Err(Raised::usage(format!(
                "{what}: {name} = {v:e} is beyond the limit of ±{MAX_DELTA} (m or m/s)"
            )));
        }
        d[i] = v;
    }
    Ok(Perturbation(d))
}

/// A checked spec: `slipc.load(path)` or `slipc.loads(text)`.
#[pyclass(frozen, module = "slipc._slipc", name = "Spec")]
pub struct PySpec {
    pub loaded: Arc<Loaded>,
}

#[pymethods]
impl PySpec {
    /// The file name diagnostics are reported against.
    #[getter]
    fn path(&self) -> &str {
        &self.loaded.path
    }

    /// The spec's text.
    #[getter]
    fn source(&self) -> &str {
        &self.loaded.source
    }

    /// The problems' names, in the file's order.
    #[getter]
    fn problems(&self) -> Vec<String> {
        self.loaded
            .spec
            .problems
            .iter()
            .map(|p| p.name.clone())
            .collect()
    }

    /// The models' names.
    #[getter]
    fn models(&self) -> Vec<String> {
        self.loaded
            .spec
            .models
            .iter()
            .map(|m| m.name.clone())
            .collect()
    }

    /// The gaits' names.
    #[getter]
    fn gaits(&self) -> Vec<String> {
        self.loaded
            .spec
            .gaits
            .iter()
            .map(|g| g.name.clone())
            .collect()
    }

    /// The problem `name` (default: the first), lowered: its gait is solved here.
    #[pyo3(signature = (name=None))]
    fn problem(&self, py: Python<'_>, name: Option<String>) -> PyResult<PyProblem> {
        let loaded = self.loaded.clone();
        let map = py.detach(move || {
            let l = &loaded;
            let p = pick_problem(&l.spec, name.as_deref())
                .map_err(|e| error::lower(&e, &l.source, &l.path))?;
            TargetMap::lower(&l.spec, p).map_err(|e| error::lower(&e, &l.source, &l.path))
        })?;
        Ok(PyProblem {
            loaded: self.loaded.clone(),
            map: Arc::new(map),
        })
    }

    /// The model `name` (default: the first) for `slipc.map`.
    #[pyo3(signature = (name=None))]
    fn model(&self, name: Option<&str>) -> PyResult<PyModel> {
        let spec = &self.loaded.spec;
        let m = match name {
            Some(n) => spec.model(n),
            None => spec.models.first(),
        }
        .ok_or_else(|| {
            Raised::coded(
                "usage.model",
                format!(
                    "{} has no model{}",
                    self.loaded.path,
                    name.map(|n| format!(" named `{n}`")).unwrap_or_default()
                ),
                2,
                None,
            )
        })?;
        Ok(PyModel::of(m.name.clone(), m.params, m.spring.clone()))
    }

    /// The solved gait `name` as the JSON object `slipc gait --gait NAME --json` lists.
    fn _gait(&self, py: Python<'_>, name: String) -> PyResult<String> {
        let loaded = self.loaded.clone();
        Ok(py.detach(move || gait(&loaded, &name))?)
    }

    /// The family of gaits `slipc gait --sweep NAME=FROM:TO:STEP --json` prints.
    fn _gait_sweep(
        &self,
        py: Python<'_>,
        name: String,
        from: String,
        to: String,
        step: String,
    ) -> PyResult<String> {
        let loaded = self.loaded.clone();
        let arg = SweepArg {
            name,
            from,
            to,
            step,
        };
        Ok(py.detach(move || gait_sweep(&loaded, &arg))?)
    }
}

/// A sweep as the CLI runs it (`lower::gait_sweep`): its argument errors are usage errors,
/// its lowering errors the spec's.
fn gait_sweep(l: &Loaded, arg: &SweepArg) -> Result<String, Raised> {
    let fail = |e: SweepError| match e {
        SweepError::Lower(e) => error::lower(&e, &l.source, &l.path),
        e @ SweepError::Argument(_) => Raised::usage(e.to_string()),
    };
    let plan = slipc::lower::gait_sweep::plan(&l.spec, arg, &[]).map_err(fail)?;
    let sweep = slipc::lower::gait_sweep(&l.source, &l.spec, &plan).map_err(fail)?;
    Ok(document(&sweep))
}

fn gait(l: &Loaded, name: &str) -> Result<String, Raised> {
    if l.spec.gait(name).is_none() {
        let all: Vec<&str> = l.spec.gaits.iter().map(|g| g.name.as_str()).collect();
        return Err(Raised::usage(format!(
            "no gait named `{name}` in {} (it has: {})",
            l.path,
            all.join(", ")
        )));
    }
    let report = slipc::lower::gait_report(&l.spec, name)
        .map_err(|e| error::lower(&e, &l.source, &l.path))?;
    Ok(serde_json::to_value(&report)
        .map(|v| v.to_string())
        .unwrap_or_default())
}

/// A model of the SLIP (parameters and spring law) for `slipc.map`.
#[pyclass(frozen, module = "slipc._slipc", name = "Model")]
pub struct PyModel {
    pub name: String,
    pub slip: Slip<Spring>,
}

impl PyModel {
    pub fn of(name: String, params: Params, spring: Spring) -> PyModel {
        PyModel {
            name,
            slip: Slip::new(params, spring),
        }
    }
}

#[pymethods]
impl PyModel {
    /// A linear-spring model (the sprinter by default: 72.7 kg, 0.97 m, 9.81 m/s²).
    #[new]
    #[pyo3(signature = (mass=72.7, leg=0.97, gravity=9.81))]
    fn new(mass: f64, leg: f64, gravity: f64) -> PyResult<PyModel> {
        let params = Params::new(mass, leg, gravity).map_err(|e| Raised::usage(e.to_string()))?;
        Ok(PyModel::of("linear".into(), params, Spring::Linear))
    }

    #[getter]
    fn name(&self) -> &str {
        &self.name
    }
    #[getter]
    fn mass(&self) -> f64 {
        self.slip.params.mass()
    }
    #[getter]
    fn leg(&self) -> f64 {
        self.slip.params.leg()
    }
    #[getter]
    fn gravity(&self) -> f64 {
        self.slip.params.gravity()
    }
    /// The spring law, as `slipc map` prints it.
    #[getter]
    fn spring(&self) -> String {
        slipc::model::SpringLaw::describe(&self.slip.law)
    }

    fn __repr__(&self) -> String {
        format!(
            "Model(name={:?}, mass={}, leg={}, gravity={}, spring={:?})",
            self.name,
            self.mass(),
            self.leg(),
            self.gravity(),
            self.spring()
        )
    }
}

/// A lowered problem of a spec: `spec.problem(name)`.
#[pyclass(frozen, module = "slipc._slipc", name = "Problem")]
pub struct PyProblem {
    pub loaded: Arc<Loaded>,
    pub map: Arc<TargetMap>,
}

/// A failed solve, as `slipc solve` reports it (exit 1).
fn solve_failure(e: &SolveFailure, perturbation: &Perturbation) -> Raised {
    Raised(Box::new(Failure::law(e, Some(perturbation))))
}

#[pymethods]
impl PyProblem {
    #[getter]
    fn name(&self) -> &str {
        &self.map.problem.name
    }

    /// Steps of the law `N`.
    #[getter]
    fn horizon(&self) -> usize {
        self.map.horizon
    }

    /// The names of a step's controls: the chart's four (`theta, phi, kc, kd` or `fx, fy, kc,
    /// kd`), then those of an `actuation` block (`k2`, …, `dl`).
    #[getter]
    fn chart(&self) -> Vec<&'static str> {
        self.map.control_names()
    }

    /// The reference apexes `x*_0 … x*_N`, one row `(x, xd, y, yd, z)` each.
    #[getter]
    fn _reference_apexes(&self) -> Vec<[f64; 5]> {
        self.map
            .reference_apexes
            .iter()
            .map(Apex::to_array)
            .collect()
    }

    /// The IFT conditions, margins, singular values, blame and least horizon: the JSON
    /// document of `slipc check --json`.
    fn _check(&self, py: Python<'_>) -> String {
        let map = self.map.clone();
        py.detach(move || document(&slipc::deadbeat::check(&map)))
    }

    /// The deadbeat controls for a perturbed apex: the JSON document of `slipc solve --json`.
    #[pyo3(signature = (perturb=None))]
    fn _solve(&self, py: Python<'_>, perturb: Option<BTreeMap<String, f64>>) -> PyResult<String> {
        let p = perturbation("perturb", perturb)?;
        let map = self.map.clone();
        let text = py.detach(move || {
            let x0 = p.apply(&map.reference_apexes[0]);
            match law::solve(&map, &x0, &law::config(&map)) {
                Ok(sol) => Ok(document(&law::SolveDocument::straight(&map, &p, &sol))),
                Err(e) => Err(solve_failure(&e, &p)),
            }
        })?;
        Ok(text)
    }

    /// Every solution found at a perturbed apex: the JSON document of `slipc solve --all
    /// --json` (`commands::solve_all`, the CLI's own call).
    #[pyo3(signature = (perturb=None, starts=None))]
    fn _solve_all(
        &self,
        py: Python<'_>,
        perturb: Option<BTreeMap<String, f64>>,
        starts: Option<usize>,
    ) -> PyResult<String> {
        let request = slipc::commands::solve_all::AllRequest {
            perturbation: perturbation("perturb", perturb)?,
            starts,
        };
        let map = self.map.clone();
        let text = py.detach(move || {
            slipc::commands::solve_all::solve_all(&map, &request)
                .map(|r| document(&r))
                .map_err(|f| Raised(Box::new(f)))
        })?;
        Ok(text)
    }

    /// Closed-loop steps: the JSON document of `slipc simulate --json`.
    #[pyo3(signature = (perturb=None, steps=6, policy="first-step", disturb=None))]
    fn _simulate(
        &self,
        py: Python<'_>,
        perturb: Option<BTreeMap<String, f64>>,
        steps: usize,
        policy: &str,
        disturb: Option<Vec<(usize, BTreeMap<String, f64>)>>,
    ) -> PyResult<String> {
        let initial = perturbation("perturb", perturb)?;
        let policy = match policy {
            "first-step" => Policy::FirstStep,
            "schedule" => Policy::Schedule,
            other => {
                return Err(Raised::usage(format!(
                    "policy `{other}`: expected \"first-step\" or \"schedule\""
                ))
                .into());
            }
        };
        if steps == 0 || steps > MAX_STEPS {
            return Err(Raised::usage(format!(
                "steps must be from 1 to {MAX_STEPS}, found {steps}"
            ))
            .into());
        }
        let mut disturbances = Vec::new();
        for (step, d) in disturb.unwrap_or_default() {
            if step > steps {
                return Err(Raised::usage(format!(
                    "disturb at step {step}: a run of {steps} steps reaches apexes 1 to {steps}"
                ))
                .into());
            }
            disturbances.push(Disturbance {
                step,
                delta: perturbation("disturb", Some(d))?,
            });
        }
        let map = self.map.clone();
        let loaded = self.loaded.clone();
        let text = py.detach(move || -> Result<String, Raised> {
            let lower = |e: &slipc::sim::SimError| match e {
                slipc::sim::SimError::Lower(l) => error::lower(l, &loaded.source, &loaded.path),
                other => Raised::usage(other.to_string()),
            };
            let sim = Simulator::new(&map, steps).map_err(|e| lower(&e))?;
            let config = RunConfig {
                steps,
                policy,
                initial,
                disturbances,
            };
            // The command line's run, without the dense samples (no trajectory is asked for).
            let s = command::simulate(&map, sim, config, false).map_err(|e| match e {
                command::SimulateError::Sim(e) => lower(&e),
                // Only with dense samples; told as the command line tells it.
                e @ command::SimulateError::Trajectory(_) => {
                    Raised::coded("figure", e.to_string(), 1, None)
                }
            })?;
            let stop = s
                .run
                .stopped
                .as_ref()
                .map(|st| Failure::stop(&st.reason).object());
            Ok(document(&s.report(stop, false)))
        })?;
        Ok(text)
    }

    /// The domain map on a slice: `(json, arrays)` (see `crate::domain::run`).
    #[pyo3(signature = (slice, grid, stripes=1, threads=None, progress=None))]
    fn _domain<'py>(
        &self,
        py: Python<'py>,
        slice: &Bound<'py, pyo3::types::PyDict>,
        grid: (usize, usize),
        stripes: usize,
        threads: Option<usize>,
        progress: Option<Bound<'py, PyAny>>,
    ) -> PyResult<(String, Bound<'py, pyo3::types::PyDict>)> {
        crate::domain::run(self, py, slice, grid, stripes, threads, progress)
    }

    /// The lowered target map `f(x0, U) - f*` with its Jacobians.
    fn target_map(&self) -> crate::map::PyTargetMap {
        crate::map::PyTargetMap {
            map: self.map.clone(),
        }
    }

    /// The model the problem runs on (for `slipc.map`), at the problem's integrator accuracy.
    fn model(&self) -> PyModel {
        let gait = self.loaded.spec.gait(&self.map.problem.gait);
        PyModel {
            name: gait.map(|g| g.model.clone()).unwrap_or_default(),
            slip: self.map.slip.clone(),
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "Problem(name={:?}, horizon={}, unknowns={}, equations={})",
            self.map.problem.name,
            self.map.horizon,
            self.map.dim(),
            self.map.equations.len()
        )
    }
}

/// The integrator accuracy of a call: the model's, or the given tolerance (1e-13 to 1e-3 m).
pub fn accuracy(slip: &Slip<Spring>, tolerance: Option<f64>) -> Result<Accuracy, Raised> {
    match tolerance {
        None => Ok(slip.accuracy),
        Some(t) => {
            Accuracy::new(t).map_err(|e| Raised::coded("usage.tolerance", e.to_string(), 2, None))
        }
    }
}
