//! `Spec`, `Model` and `Problem`: a checked spec and what the command line does with it
//! (`check`, `compile`, `solve`, `gait`, `gait --sweep`, `simulate`, robustness studies), each
//! a call of the commands layer (`slipc::commands`) answered with the document its `--json`
//! prints.
//!
//! Owns the conversion of Python values into the commands' requests (apex deltas as numbers
//! or text with units, `(step, deltas)` disturbances, file paths) and nothing else: limits,
//! defaults and failures are the commands layer's, so Python and the CLI refuse the same
//! requests with the same words. Every long call runs with the GIL released.

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use slipc::check::spec::Spring;
use slipc::commands::gains::GainsWanted;
use slipc::commands::simulate::{self as sim, Flags, PolicyChoice, RunOutputs, RunRequest};
use slipc::commands::spec::Loaded;
use slipc::commands::values::{self, Quantity};
use slipc::commands::{self, files};
use slipc::deadbeat::law::Perturbation;
use slipc::lower::declared::DeclaredMap;
use slipc::lower::{SweepArg, TargetMap};
use slipc::model::{Accuracy, Apex, Params, Slip};
use slipc::sim::Disturbance;

use crate::error::Raised;

/// `(name, value)` pairs of a Python mapping whose values are numbers (SI) or text with a
/// unit (`"5cm"`); anything else is a usage error naming the key.
pub fn quantities(
    what: &str,
    d: Option<&Bound<'_, PyDict>>,
) -> Result<Vec<(String, Quantity)>, Raised> {
    let mut out = Vec::new();
    let Some(d) = d else {
        return Ok(out);
    };
    for (k, v) in d.iter() {
        let name: String = k.extract().map_err(|_| {
            Raised::usage(format!(
                "{what}: keys are apex component names (x, xd, y, yd, z)"
            ))
        })?;
        let q = if let Ok(t) = v.extract::<String>() {
            Quantity::Text(t)
        } else if let Ok(x) = v.extract::<f64>() {
            Quantity::Number(x)
        } else {
            return Err(Raised::usage(format!(
                "{what}: `{name}` must be a number (SI) or text with a unit such as \"5cm\""
            )));
        };
        out.push((name, q));
    }
    Ok(out)
}

/// Deltas of the initial apex by component name (`x, xd, y, yd, z`), numbers or text with
/// units, within the commands layer's limits.
pub fn perturbation(what: &str, d: Option<&Bound<'_, PyDict>>) -> Result<Perturbation, Raised> {
    Ok(values::perturbation(what, &quantities(what, d)?)?)
}

/// `[(step, deltas), …]` disturbances.
fn disturbances(d: Option<Vec<(usize, Bound<'_, PyDict>)>>) -> Result<Vec<Disturbance>, Raised> {
    d.unwrap_or_default()
        .iter()
        .map(|(step, deltas)| {
            Ok(Disturbance {
                step: *step,
                delta: perturbation("disturb", Some(deltas))?,
            })
        })
        .collect()
}

/// The policy, initial perturbation, disturbances and ground of a run or a study.
fn run_request(
    steps: usize,
    policy: Option<&str>,
    perturb: Option<&Bound<'_, PyDict>>,
    disturb: Option<Vec<(usize, Bound<'_, PyDict>)>>,
    terrain: Option<&str>,
) -> Result<RunRequest, Raised> {
    Ok(RunRequest {
        steps,
        policy: policy
            .map(|p| PolicyChoice::parse("policy", p))
            .transpose()?,
        initial: perturbation("perturb", perturb)?,
        disturbances: disturbances(disturb)?,
        terrain: terrain
            .map(|t| slipc::commands::simulate::TerrainRequest::parse("terrain", t))
            .transpose()?,
    })
}

/// Figure paths with their formats from the extensions (`files::figure_format`), and the
/// options of `figure_style` ([`figure_style`]).
pub fn figures<'a>(
    paths: &'a [PathBuf],
    style: &slipc::plot::Style,
) -> Result<files::Figures<'a>, Raised> {
    let files = paths
        .iter()
        .map(|p| Ok((p.as_path(), files::figure_format("figure", p)?)))
        .collect::<Result<Vec<_>, Raised>>()?;
    if files.is_empty() && *style != slipc::plot::Style::default() {
        return Err(Raised::usage(
            "figure_style shapes a figure: ask for one with figure=[FILE]",
        ));
    }
    Ok(files::Figures {
        files,
        style: style.clone(),
        flags: slipc::plot::style::PYTHON_FLAGS,
    })
}

/// A call's `figure_style`: a dict of `range` (axis name to `(lo, hi)`), `aspect` (`"equal"`
/// or `"auto"`), `color_range` (`(lo, hi)`) and `font_size` (pixels), checked as the CLI's
/// `--range`, `--aspect`, `--color-range` and `--font-size` are.
pub fn figure_style(d: Option<&Bound<'_, PyDict>>) -> Result<slipc::plot::Style, Raised> {
    use slipc::plot::style as st;
    let flags = st::PYTHON_FLAGS;
    let mut style = slipc::plot::Style::default();
    let Some(d) = d else {
        return Ok(style);
    };
    let pair = |v: &Bound<'_, PyAny>, flag: &str| -> Result<(f64, f64), Raised> {
        let (lo, hi): (f64, f64) = v
            .extract()
            .map_err(|_| Raised::usage(format!("{flag}: expected a pair (lo, hi) of numbers")))?;
        st::check_interval(lo, hi, flag).map_err(Raised::usage)
    };
    for (key, value) in d.iter() {
        let key: String = key
            .extract()
            .map_err(|_| Raised::usage("figure_style: keys are strings"))?;
        match key.as_str() {
            "range" => {
                let ranges = value.cast::<PyDict>().map_err(|_| {
                    Raised::usage(format!(
                        "{}: expected a dict of axis name to (lo, hi)",
                        flags.range
                    ))
                })?;
                for (name, r) in ranges.iter() {
                    let name: String = name.extract().map_err(|_| {
                        Raised::usage(format!("{}: axis names are strings", flags.range))
                    })?;
                    style.ranges.push((name, pair(&r, flags.range)?));
                }
            }
            "aspect" => {
                let a: String = value.extract().map_err(|_| {
                    Raised::usage(format!("{}: expected \"equal\" or \"auto\"", flags.aspect))
                })?;
                style.aspect = Some(st::parse_aspect(&a, flags.aspect).map_err(Raised::usage)?);
            }
            "color_range" => {
                let (lo, hi) = pair(&value, flags.color_range)?;
                style.color_range =
                    Some(st::check_color_range(lo, hi, flags.color_range).map_err(Raised::usage)?);
            }
            "font_size" => {
                let size: f64 = value.extract().map_err(|_| {
                    Raised::usage(format!("{}: expected a number of pixels", flags.font_size))
                })?;
                style.font_size =
                    Some(st::check_font_size(size, flags.font_size).map_err(Raised::usage)?);
            }
            other => {
                return Err(Raised::usage(format!(
                    "figure_style: unknown key {other:?}; the keys are range, aspect, color_range and font_size"
                )));
            }
        }
    }
    Ok(style)
}

/// Write a command's files through the one writer, after the clash check against the spec.
pub fn write(loaded: &Loaded, out: &[files::FileOut]) -> Result<(), Raised> {
    write_checked(&[std::path::Path::new(&loaded.path)], out)
}

/// Write files through the one writer, none of them onto one of `inputs` or onto another.
pub fn write_checked(inputs: &[&std::path::Path], out: &[files::FileOut]) -> Result<(), Raised> {
    let outputs: Vec<(&str, &std::path::Path)> = out
        .iter()
        .map(|f| (f.flag.as_str(), f.path.as_path()))
        .collect();
    files::check(inputs, &outputs)?;
    Ok(files::write(out)?)
}

/// A declared model's step: the next coordinates and the Jacobians' rows.
type DeclaredStep = (Vec<f64>, Vec<Vec<f64>>, Vec<Vec<f64>>);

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

    /// The declared hybrid models' names (docs/models.md).
    #[getter]
    fn declared_models(&self) -> Vec<String> {
        self.loaded
            .spec
            .hybrids
            .iter()
            .map(|m| m.name.clone())
            .collect()
    }

    /// `slipc check SPEC --json`: every problem checked and every declared model reported.
    fn _check_all(&self, py: Python<'_>) -> PyResult<String> {
        let loaded = self.loaded.clone();
        let text = py.detach(move || -> Result<String, Raised> {
            let c = commands::check::run(
                &loaded,
                None,
                GainsWanted {
                    gains: false,
                    csv: None,
                },
            )?;
            Ok(c.document.to_string())
        })?;
        Ok(text)
    }

    /// One step of the declared model `name` from section coordinates `coords` under
    /// `controls`, with its Jacobians: `(next, d_coords, d_controls)` as lists (the
    /// integrator at the default accuracy).
    fn _declared_step(
        &self,
        py: Python<'_>,
        name: String,
        coords: Vec<f64>,
        controls: Vec<f64>,
    ) -> PyResult<DeclaredStep> {
        let loaded = self.loaded.clone();
        let out = py.detach(move || -> Result<_, Raised> {
            let m = loaded.spec.hybrid(&name).ok_or_else(|| {
                slipc::report::Failure::argument(format!("no declared model named `{name}` in {}", loaded.path))
            })?;
            if coords.len() != m.dim() || controls.len() != m.n_ctrl {
                return Err(slipc::report::Failure::argument(format!(
                    "declared model `{name}` takes {} coordinates ({}) and {} controls ({}), given {} and {}",
                    m.dim(),
                    m.coord_names().join(", "),
                    m.n_ctrl,
                    m.control_names().join(", "),
                    coords.len(),
                    controls.len()
                ))
                .into());
            }
            let j = m
                .jacobian(&coords, &controls, &slipc::model::Accuracy::default())
                .ok_or_else(|| slipc::report::Failure::argument("too many directions"))?
                .map_err(|leave| slipc::report::Failure::domain(&slipc::model::DomainError { step: 0, leave }))?;
            let rows = |a: &nalgebra::DMatrix<f64>| -> Vec<Vec<f64>> {
                (0..a.nrows()).map(|r| (0..a.ncols()).map(|c| a[(r, c)]).collect()).collect()
            };
            Ok((j.next.clone(), rows(&j.d_coords), rows(&j.d_controls)))
        })?;
        Ok(out)
    }

    /// The problems on declared models' gaits (docs/models.md).
    #[getter]
    fn declared_problems(&self) -> Vec<String> {
        self.loaded
            .spec
            .declared_problems
            .iter()
            .map(|p| p.name.clone())
            .collect()
    }

    /// The periodic gaits of declared models.
    #[getter]
    fn declared_gaits(&self) -> Vec<String> {
        self.loaded
            .spec
            .declared_gaits
            .iter()
            .map(|g| g.name.clone())
            .collect()
    }

    /// The declared gait `name`, solved, as the JSON object `slipc gait --gait NAME --json`
    /// lists under `declared`.
    fn _declared_gait(&self, py: Python<'_>, name: String) -> PyResult<String> {
        let loaded = self.loaded.clone();
        let report = py
            .detach(move || commands::declared::gait(&loaded, &name))
            .map_err(Raised::from)?;
        Ok(serde_json::to_value(&report)
            .map(|v| v.to_string())
            .unwrap_or_default())
    }

    /// The problem `name` on a declared model, lowered: its gait is solved here.
    fn declared_problem(&self, py: Python<'_>, name: String) -> PyResult<PyDeclaredProblem> {
        let loaded = self.loaded.clone();
        let map = py.detach(move || -> Result<DeclaredMap, Raised> {
            let p = loaded.spec.declared_problem(&name).ok_or_else(|| {
                slipc::report::Failure::argument(format!(
                    "no problem on a declared model named `{name}` in {} (it has: {})",
                    loaded.path,
                    loaded
                        .spec
                        .declared_problems
                        .iter()
                        .map(|p| p.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })?;
            Ok(commands::declared::lower(&loaded, p)?)
        })?;
        Ok(PyDeclaredProblem {
            loaded: self.loaded.clone(),
            map: Arc::new(map),
        })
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
        let map = py.detach(move || -> Result<TargetMap, Raised> {
            let p = commands::spec::problem(&loaded, name.as_deref())?;
            Ok(commands::spec::lower(&loaded, p)?)
        })?;
        Ok(PyProblem {
            loaded: self.loaded.clone(),
            map: Arc::new(map),
        })
    }

    /// The model `name` (default: the first) for `slipc.map`.
    #[pyo3(signature = (name=None))]
    fn model(&self, name: Option<&str>) -> PyResult<PyModel> {
        let m = commands::spec::model(&self.loaded, name).map_err(Raised::from)?;
        Ok(PyModel::of(m.name.clone(), m.params, m.spring.clone()))
    }

    /// The solved gait `name` as the JSON object `slipc gait --gait NAME --json` lists.
    fn _gait(&self, py: Python<'_>, name: String) -> PyResult<String> {
        let loaded = self.loaded.clone();
        let report = py
            .detach(move || commands::gait::gait(&loaded, &name))
            .map_err(Raised::from)?;
        Ok(serde_json::to_value(&report)
            .map(|v| v.to_string())
            .unwrap_or_default())
    }

    /// The family of gaits `slipc gait --sweep NAME=FROM:TO:STEP [--csv FILE] --json` prints.
    #[pyo3(signature = (name, from, to, step, csv=None))]
    fn _gait_sweep(
        &self,
        py: Python<'_>,
        name: String,
        from: String,
        to: String,
        step: String,
        csv: Option<PathBuf>,
    ) -> PyResult<String> {
        let loaded = self.loaded.clone();
        let arg = SweepArg {
            name,
            from,
            to,
            step,
        };
        let text = py.detach(move || -> Result<String, Raised> {
            let (sweep, out) = commands::gait::sweep(&loaded, &arg, None, csv.as_deref())?;
            write(&loaded, &out)?;
            Ok(loaded.document(&sweep).to_string())
        })?;
        Ok(text)
    }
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
    /// A linear-spring model; each parameter left out is the sprinter's (`Params::SPRINTER`).
    /// A parameter is a number in SI or text with its unit (`"80 kg"`), as `slipc map --mass`
    /// takes it.
    #[new]
    #[pyo3(signature = (mass=None, leg=None, gravity=None))]
    fn new(
        mass: Option<Bound<'_, PyAny>>,
        leg: Option<Bound<'_, PyAny>>,
        gravity: Option<Bound<'_, PyAny>>,
    ) -> PyResult<PyModel> {
        use slipc::check::units::{Dim, si_value};
        let s = Params::SPRINTER;
        let value = |name: &str, v: Option<Bound<'_, PyAny>>, default: f64, dim: Dim| {
            let Some(v) = v else {
                return Ok(default);
            };
            if let Ok(t) = v.extract::<String>() {
                return si_value(&t, dim).map_err(|e| Raised::usage(format!("{name}: {e}")));
            }
            v.extract::<f64>().map_err(|_| {
                Raised::usage(format!(
                    "{name}: a number (SI) or a quantity such as \"80 kg\""
                ))
            })
        };
        let params = Params::new(
            value("mass", mass, s.mass(), Dim::MASS)?,
            value("leg", leg, s.leg(), Dim::LENGTH)?,
            value("gravity", gravity, s.gravity(), Dim::ACCELERATION)?,
        )
        .map_err(|e| Raised::usage(e.to_string()))?;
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
    /// document of `slipc check --problem NAME --json [--gains] [--gains-csv FILE]`.
    #[pyo3(signature = (gains=false, gains_csv=None))]
    fn _check(&self, py: Python<'_>, gains: bool, gains_csv: Option<PathBuf>) -> PyResult<String> {
        let (map, loaded) = (self.map.clone(), self.loaded.clone());
        let text = py.detach(move || -> Result<String, Raised> {
            let wanted = GainsWanted {
                gains,
                csv: gains_csv.as_deref(),
            };
            let c = commands::check::check_map(&loaded, &map, wanted);
            if let (Some(path), Some(g)) = (wanted.csv, &c.gains) {
                write(&loaded, &[commands::gains::csv(path, g)?])?;
            }
            Ok(c.document.to_string())
        })?;
        Ok(text)
    }

    /// The lowered target map as `slipc compile --emit json` prints it.
    fn _compile(&self, py: Python<'_>) -> PyResult<String> {
        let (map, loaded) = (self.map.clone(), self.loaded.clone());
        let text = py.detach(move || -> Result<String, Raised> {
            let r = commands::compile::report(&map)?;
            Ok(loaded.document(&r).to_string())
        })?;
        Ok(text)
    }

    /// The deadbeat controls for a perturbed apex: the JSON document of `slipc solve --json
    /// [--gains] [--gains-csv FILE]`.
    #[pyo3(signature = (perturb=None, gains=false, gains_csv=None))]
    fn _solve(
        &self,
        py: Python<'_>,
        perturb: Option<Bound<'_, PyDict>>,
        gains: bool,
        gains_csv: Option<PathBuf>,
    ) -> PyResult<String> {
        let (p, ground) =
            values::perturbation_on_ground("perturb", &quantities("perturb", perturb.as_ref())?)
                .map_err(Raised::from)?;
        let (map, loaded) = (self.map.clone(), self.loaded.clone());
        let text = py.detach(move || -> Result<String, Raised> {
            let wanted = GainsWanted {
                gains,
                csv: gains_csv.as_deref(),
            };
            let solved = commands::solve::solve(&loaded, &map, p, &ground, wanted)?;
            write(&loaded, &solved.files)?;
            Ok(solved.document.to_string())
        })?;
        Ok(text)
    }

    /// Every solution found at a perturbed apex: the JSON document of `slipc solve --all
    /// --json` (`commands::solve_all`, the CLI's own call).
    #[pyo3(signature = (perturb=None, starts=None))]
    fn _solve_all(
        &self,
        py: Python<'_>,
        perturb: Option<Bound<'_, PyDict>>,
        starts: Option<usize>,
    ) -> PyResult<String> {
        let (perturbation, ground) =
            values::perturbation_on_ground("perturb", &quantities("perturb", perturb.as_ref())?)
                .map_err(Raised::from)?;
        let request = slipc::commands::solve_all::AllRequest {
            perturbation,
            ground,
            starts,
        };
        let (map, loaded) = (self.map.clone(), self.loaded.clone());
        let text = py.detach(move || -> Result<String, Raised> {
            let r = slipc::commands::solve_all::solve_all(&map, &request)?;
            Ok(loaded.document(&r).to_string())
        })?;
        Ok(text)
    }

    /// Closed-loop steps: the JSON document of `slipc simulate --json`, with the files asked
    /// for written as the CLI writes them.
    #[pyo3(signature = (perturb=None, steps=6, policy=None, disturb=None, trajectory=false, csv=None, trajectory_csv=None, figure=None, title=None, terrain=None, figure_style=None))]
    #[allow(clippy::too_many_arguments)]
    fn _simulate(
        &self,
        py: Python<'_>,
        perturb: Option<Bound<'_, PyDict>>,
        steps: usize,
        policy: Option<String>,
        disturb: Option<Vec<(usize, Bound<'_, PyDict>)>>,
        trajectory: bool,
        csv: Option<PathBuf>,
        trajectory_csv: Option<PathBuf>,
        figure: Option<Vec<PathBuf>>,
        title: Option<String>,
        terrain: Option<String>,
        figure_style: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<String> {
        let request = run_request(
            steps,
            policy.as_deref(),
            perturb.as_ref(),
            disturb,
            terrain.as_deref(),
        )?;
        let figure = figure.unwrap_or_default();
        let figure_style = crate::spec::figure_style(figure_style)?;
        let outputs = RunOutputs {
            csv: csv.as_deref(),
            trajectory_csv: trajectory_csv.as_deref(),
            trajectory,
            figures: figures(&figure, &figure_style)?,
            title,
        };
        sim::validate(&request, None, &outputs, &Flags::PYTHON).map_err(Raised::from)?;
        let (map, loaded) = (self.map.clone(), self.loaded.clone());
        let text = py.detach(move || -> Result<String, Raised> {
            let r = sim::run(&loaded, &map, &request, &outputs)?;
            write(&loaded, &r.files)?;
            Ok(r.document.to_string())
        })?;
        Ok(text)
    }

    /// A robustness study: the JSON document of `slipc simulate --noise SIGMA --json`.
    #[pyo3(signature = (noise, runs=100, seed=0, steps=6, policy=None, perturb=None, disturb=None, terrain=None))]
    #[allow(clippy::too_many_arguments)]
    fn _robustness(
        &self,
        py: Python<'_>,
        noise: Bound<'_, PyAny>,
        runs: usize,
        seed: u64,
        steps: usize,
        policy: Option<String>,
        perturb: Option<Bound<'_, PyDict>>,
        disturb: Option<Vec<(usize, Bound<'_, PyDict>)>>,
        terrain: Option<String>,
    ) -> PyResult<String> {
        let noise = if let Ok(d) = noise.cast::<PyDict>() {
            values::noise("noise", &quantities("noise", Some(d))?).map_err(Raised::from)?
        } else if let Ok(sigma) = noise.extract::<f64>() {
            values::noise_all("noise", sigma).map_err(Raised::from)?
        } else {
            return Err(Raised::usage(
                "noise: one standard deviation for every component, or a mapping such as {\"y\": 0.01, \"xd\": \"5 cm/s\"}",
            )
            .into());
        };
        let request = run_request(
            steps,
            policy.as_deref(),
            perturb.as_ref(),
            disturb,
            terrain.as_deref(),
        )?;
        let study = commands::simulate::StudyRequest { noise, runs, seed };
        sim::validate(
            &request,
            Some(&study),
            &RunOutputs::default(),
            &Flags::PYTHON,
        )
        .map_err(Raised::from)?;
        let (map, loaded) = (self.map.clone(), self.loaded.clone());
        let text = crate::interrupt::interruptible(py, move |_| -> Result<String, Raised> {
            let config = sim::study_config(&request, &study)?;
            let r = sim::study(&loaded, &map, &config, request.policy, &mut |_| {}, &|| {})?;
            Ok(loaded.document(&r).to_string())
        })??;
        Ok(text)
    }

    /// The domain map on a slice: `(json, arrays)` (see `crate::domain::run`).
    #[pyo3(signature = (slice, grid, stripes=1, threads=None, progress=None, figure=None, csv=None, sheets=None, shard=None, checkpoint=None, resume=false, figure_style=None))]
    #[allow(clippy::too_many_arguments)]
    fn _domain<'py>(
        &self,
        py: Python<'py>,
        slice: &Bound<'py, pyo3::types::PyDict>,
        grid: (usize, usize),
        stripes: usize,
        threads: Option<usize>,
        progress: Option<Bound<'py, PyAny>>,
        figure: Option<Vec<PathBuf>>,
        csv: Option<PathBuf>,
        sheets: Option<String>,
        shard: Option<(usize, usize)>,
        checkpoint: Option<PathBuf>,
        resume: bool,
        figure_style: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<(String, Bound<'py, pyo3::types::PyDict>)> {
        let figure = figure.unwrap_or_default();
        let figure_style = crate::spec::figure_style(figure_style)?;
        let outputs =
            crate::domain::outputs(&figure, &figure_style, csv.as_deref(), sheets.as_deref())?;
        let persist = crate::domain::Persist {
            shard,
            checkpoint,
            resume,
        };
        crate::domain::run(
            crate::domain::Source::Slip(self),
            py,
            slice,
            grid,
            stripes,
            threads,
            progress,
            &outputs,
            &persist,
        )
    }

    /// One shard `(i, n)` of the map's stripes explored in this process, its finished state
    /// returned as the bytes of its state file (no file written): an executor's task (see
    /// `crate::domain::shard_bytes`).
    #[pyo3(signature = (slice, grid, stripes, shard, threads=None))]
    fn _domain_shard<'py>(
        &self,
        py: Python<'py>,
        slice: &Bound<'py, pyo3::types::PyDict>,
        grid: (usize, usize),
        stripes: usize,
        shard: (usize, usize),
        threads: Option<usize>,
    ) -> PyResult<Bound<'py, pyo3::types::PyBytes>> {
        let bytes = crate::domain::shard_bytes(
            crate::domain::Source::Slip(self),
            py,
            slice,
            grid,
            stripes,
            shard,
            threads,
        )?;
        Ok(pyo3::types::PyBytes::new(py, &bytes))
    }

    /// The shards' state bytes `[(name, bytes), …]` checked against this map and merged into
    /// the single run's `(json, arrays)` (see `crate::domain::merge_bytes`).
    #[pyo3(signature = (slice, grid, stripes, shards, figure=None, csv=None, sheets=None, figure_style=None))]
    #[allow(clippy::too_many_arguments)]
    fn _domain_merge_bytes<'py>(
        &self,
        py: Python<'py>,
        slice: &Bound<'py, pyo3::types::PyDict>,
        grid: (usize, usize),
        stripes: usize,
        shards: Vec<(String, pyo3::pybacked::PyBackedBytes)>,
        figure: Option<Vec<PathBuf>>,
        csv: Option<PathBuf>,
        sheets: Option<String>,
        figure_style: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<(String, Bound<'py, pyo3::types::PyDict>)> {
        let figure = figure.unwrap_or_default();
        let figure_style = crate::spec::figure_style(figure_style)?;
        let outputs =
            crate::domain::outputs(&figure, &figure_style, csv.as_deref(), sheets.as_deref())?;
        crate::domain::merge_bytes(
            crate::domain::Source::Slip(self),
            py,
            slice,
            grid,
            stripes,
            shards,
            &outputs,
        )
    }

    /// The number of candidates of the problem's `family { … }` (None without one): what an
    /// executor splits a synergy search by.
    #[getter]
    fn _family_count(&self) -> Option<usize> {
        self.map.problem.family.as_ref().map(|f| f.count)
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

/// A lowered problem on a declared model: `spec.declared_problem(name)`.
#[pyclass(frozen, module = "slipc._slipc", name = "DeclaredProblem")]
pub struct PyDeclaredProblem {
    pub loaded: Arc<Loaded>,
    pub map: Arc<DeclaredMap>,
}

#[pymethods]
impl PyDeclaredProblem {
    /// The number of candidates of the problem's `family { … }` (None without one): what an
    /// executor splits a synergy search by.
    #[getter]
    fn _family_count(&self) -> Option<usize> {
        self.map.problem.family.as_ref().map(|f| f.count)
    }

    /// The domain map on a slice: `(json, arrays)` (see `crate::domain::run`).
    #[pyo3(signature = (slice, grid, stripes=1, threads=None, progress=None, figure=None, csv=None, sheets=None, shard=None, checkpoint=None, resume=false, figure_style=None))]
    #[allow(clippy::too_many_arguments)]
    fn _domain<'py>(
        &self,
        py: Python<'py>,
        slice: &Bound<'py, pyo3::types::PyDict>,
        grid: (usize, usize),
        stripes: usize,
        threads: Option<usize>,
        progress: Option<Bound<'py, PyAny>>,
        figure: Option<Vec<PathBuf>>,
        csv: Option<PathBuf>,
        sheets: Option<String>,
        shard: Option<(usize, usize)>,
        checkpoint: Option<PathBuf>,
        resume: bool,
        figure_style: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<(String, Bound<'py, pyo3::types::PyDict>)> {
        let figure = figure.unwrap_or_default();
        let figure_style = crate::spec::figure_style(figure_style)?;
        let outputs =
            crate::domain::outputs(&figure, &figure_style, csv.as_deref(), sheets.as_deref())?;
        let persist = crate::domain::Persist {
            shard,
            checkpoint,
            resume,
        };
        crate::domain::run(
            crate::domain::Source::Declared(self),
            py,
            slice,
            grid,
            stripes,
            threads,
            progress,
            &outputs,
            &persist,
        )
    }

    /// One shard `(i, n)` of the map's stripes explored in this process, its finished state
    /// returned as the bytes of its state file (no file written): an executor's task (see
    /// `crate::domain::shard_bytes`).
    #[pyo3(signature = (slice, grid, stripes, shard, threads=None))]
    fn _domain_shard<'py>(
        &self,
        py: Python<'py>,
        slice: &Bound<'py, pyo3::types::PyDict>,
        grid: (usize, usize),
        stripes: usize,
        shard: (usize, usize),
        threads: Option<usize>,
    ) -> PyResult<Bound<'py, pyo3::types::PyBytes>> {
        let bytes = crate::domain::shard_bytes(
            crate::domain::Source::Declared(self),
            py,
            slice,
            grid,
            stripes,
            shard,
            threads,
        )?;
        Ok(pyo3::types::PyBytes::new(py, &bytes))
    }

    /// The shards' state bytes `[(name, bytes), …]` checked against this map and merged into
    /// the single run's `(json, arrays)` (see `crate::domain::merge_bytes`).
    #[pyo3(signature = (slice, grid, stripes, shards, figure=None, csv=None, sheets=None, figure_style=None))]
    #[allow(clippy::too_many_arguments)]
    fn _domain_merge_bytes<'py>(
        &self,
        py: Python<'py>,
        slice: &Bound<'py, pyo3::types::PyDict>,
        grid: (usize, usize),
        stripes: usize,
        shards: Vec<(String, pyo3::pybacked::PyBackedBytes)>,
        figure: Option<Vec<PathBuf>>,
        csv: Option<PathBuf>,
        sheets: Option<String>,
        figure_style: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<(String, Bound<'py, pyo3::types::PyDict>)> {
        let figure = figure.unwrap_or_default();
        let figure_style = crate::spec::figure_style(figure_style)?;
        let outputs =
            crate::domain::outputs(&figure, &figure_style, csv.as_deref(), sheets.as_deref())?;
        crate::domain::merge_bytes(
            crate::domain::Source::Declared(self),
            py,
            slice,
            grid,
            stripes,
            shards,
            &outputs,
        )
    }

    #[getter]
    fn name(&self) -> &str {
        &self.map.problem.name
    }

    #[getter]
    fn model(&self) -> String {
        self.map.model().name.clone()
    }

    #[getter]
    fn horizon(&self) -> usize {
        self.map.horizon
    }

    /// The section coordinates' names.
    #[getter]
    fn coordinates(&self) -> Vec<String> {
        self.map
            .coordinate_names()
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    /// The controls' names.
    #[getter]
    fn control_names(&self) -> Vec<String> {
        self.map
            .model()
            .control_names()
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    /// The reference sections `x*_0 … x*_N`.
    #[getter]
    fn _reference_sections(&self) -> Vec<Vec<f64>> {
        self.map.reference_sections.clone()
    }

    /// The JSON document of `slipc check --problem NAME --json [--gains] [--gains-csv FILE]`.
    #[pyo3(signature = (gains=false, gains_csv=None))]
    fn _check(&self, py: Python<'_>, gains: bool, gains_csv: Option<PathBuf>) -> PyResult<String> {
        let (map, loaded) = (self.map.clone(), self.loaded.clone());
        let text = py.detach(move || -> Result<String, Raised> {
            let wanted = GainsWanted {
                gains,
                csv: gains_csv.as_deref(),
            };
            let c = commands::declared::check_map(&loaded, &map, wanted);
            if let (Some(path), Some(g)) = (wanted.csv, &c.declared_gains) {
                write(&loaded, &[commands::gains::csv(path, g)?])?;
            }
            Ok(c.document.to_string())
        })?;
        Ok(text)
    }

    /// Every solution found at a perturbed section: the JSON document of `slipc solve
    /// --problem NAME --all --json` (`commands::declared::solve_all`, the CLI's own call).
    #[pyo3(signature = (perturb=None, starts=None))]
    fn _solve_all(
        &self,
        py: Python<'_>,
        perturb: Option<Bound<'_, PyDict>>,
        starts: Option<usize>,
    ) -> PyResult<String> {
        let named = quantities("perturb", perturb.as_ref())?;
        let (map, loaded) = (self.map.clone(), self.loaded.clone());
        let text = py.detach(move || -> Result<String, Raised> {
            let (delta, ground) =
                commands::declared::perturbation_on_ground(&map, "perturb", &named)?;
            let map = commands::declared::on_ground(&map, "perturb", &ground)?;
            let r = commands::declared::solve_all(&loaded, &map, &delta, starts)?;
            Ok(r.document.to_string())
        })?;
        Ok(text)
    }

    /// The compiled form: the JSON document of `slipc compile --problem NAME --json` on a
    /// declared problem (`commands::compile::declared_report`).
    fn _compile(&self, py: Python<'_>) -> PyResult<String> {
        let (map, loaded) = (self.map.clone(), self.loaded.clone());
        let text = py.detach(move || -> Result<String, Raised> {
            let r = commands::compile::declared_report(&map)?;
            Ok(loaded.document(&r).to_string())
        })?;
        Ok(text)
    }

    /// One corrected run: the JSON document of `slipc simulate --problem NAME --json` on a
    /// declared problem (`commands::simulate::run_declared`, the CLI's own call), with the
    /// files asked for written as the CLI writes them.
    #[pyo3(signature = (perturb=None, steps=6, policy=None, disturb=None, trajectory=false, csv=None, trajectory_csv=None, figure=None, title=None, terrain=None, figure_style=None))]
    #[allow(clippy::too_many_arguments)]
    fn _simulate(
        &self,
        py: Python<'_>,
        perturb: Option<Bound<'_, PyDict>>,
        steps: usize,
        policy: Option<String>,
        disturb: Option<Vec<(usize, Bound<'_, PyDict>)>>,
        trajectory: bool,
        csv: Option<PathBuf>,
        trajectory_csv: Option<PathBuf>,
        figure: Option<Vec<PathBuf>>,
        title: Option<String>,
        terrain: Option<String>,
        figure_style: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<String> {
        let terrain = terrain
            .as_deref()
            .map(|t| sim::TerrainRequest::parse("terrain", t))
            .transpose()
            .map_err(Raised::from)?;
        let named = quantities("perturb", perturb.as_ref())?;
        let mut disturbances = Vec::new();
        for (step, d) in disturb.unwrap_or_default() {
            disturbances.push((step, quantities("disturb", Some(&d))?));
        }
        let policy = policy
            .as_deref()
            .map(|p| PolicyChoice::parse("policy", p))
            .transpose()
            .map_err(Raised::from)?;
        let figure = figure.unwrap_or_default();
        let figure_style = crate::spec::figure_style(figure_style)?;
        let outputs = RunOutputs {
            csv: csv.as_deref(),
            trajectory_csv: trajectory_csv.as_deref(),
            trajectory,
            figures: figures(&figure, &figure_style)?,
            title,
        };
        let (map, loaded) = (self.map.clone(), self.loaded.clone());
        let text = py.detach(move || -> Result<String, Raised> {
            let mut request = declared_run_request(&map, steps, policy, &named, disturbances)?;
            request.terrain = terrain;
            sim::validate_declared(&map, &request, None, &outputs, &Flags::PYTHON)?;
            let r = sim::run_declared(&loaded, &map, &request, &outputs)?;
            write(&loaded, &r.files)?;
            Ok(r.document.to_string())
        })?;
        Ok(text)
    }

    /// A robustness study of the declared law: the JSON document of `slipc simulate
    /// --problem NAME --noise … --runs R --seed S --json` (`commands::simulate::study_declared`,
    /// the CLI's call). `noise` is one standard deviation for every section coordinate or a
    /// mapping by name.
    #[pyo3(signature = (noise, runs=100, seed=0, steps=6, policy=None, perturb=None, disturb=None, terrain=None))]
    #[allow(clippy::too_many_arguments)] // one per keyword of the Python call
    fn _robustness(
        &self,
        py: Python<'_>,
        noise: Bound<'_, PyAny>,
        runs: usize,
        seed: u64,
        steps: usize,
        policy: Option<String>,
        perturb: Option<Bound<'_, PyDict>>,
        disturb: Option<Vec<(usize, Bound<'_, PyDict>)>>,
        terrain: Option<String>,
    ) -> PyResult<String> {
        let terrain = terrain
            .as_deref()
            .map(|t| sim::TerrainRequest::parse("terrain", t))
            .transpose()
            .map_err(Raised::from)?;
        let map = self.map.clone();
        let noise = if let Ok(d) = noise.cast::<PyDict>() {
            sim::declared_noise(&map, "noise", &quantities("noise", Some(d))?)
                .map_err(Raised::from)?
        } else if let Ok(sigma) = noise.extract::<f64>() {
            sim::declared_noise_text(&map, "noise", &format!("{sigma:e}")).map_err(Raised::from)?
        } else {
            return Err(Raised::usage(
                "noise: one standard deviation for every section coordinate, or a mapping such as {\"xd\": \"5cm/s\"}",
            )
            .into());
        };
        let named = quantities("perturb", perturb.as_ref())?;
        let mut disturbances = Vec::new();
        for (step, d) in disturb.unwrap_or_default() {
            disturbances.push((step, quantities("disturb", Some(&d))?));
        }
        let policy = policy
            .as_deref()
            .map(|p| PolicyChoice::parse("policy", p))
            .transpose()
            .map_err(Raised::from)?;
        let loaded = self.loaded.clone();
        let text = crate::interrupt::interruptible(py, move |_| -> Result<String, Raised> {
            let mut request = declared_run_request(&map, steps, policy, &named, disturbances)?;
            request.terrain = terrain;
            let study = sim::DeclaredStudyRequest { noise, runs, seed };
            sim::validate_declared(
                &map,
                &request,
                Some(&study),
                &RunOutputs::default(),
                &Flags::PYTHON,
            )?;
            let r = sim::study_declared(&loaded, &map, &request, &study, &mut |_| {}, &|| {})?;
            Ok(loaded.document(&r).to_string())
        })??;
        Ok(text)
    }

    /// The JSON document of `slipc solve --problem NAME --perturb … --json [--gains]
    /// [--gains-csv FILE]`.
    #[pyo3(signature = (perturb=None, gains=false, gains_csv=None))]
    fn _solve(
        &self,
        py: Python<'_>,
        perturb: Option<Bound<'_, PyDict>>,
        gains: bool,
        gains_csv: Option<PathBuf>,
    ) -> PyResult<String> {
        let named = quantities("perturb", perturb.as_ref())?;
        let (map, loaded) = (self.map.clone(), self.loaded.clone());
        let text = py.detach(move || -> Result<String, Raised> {
            let wanted = GainsWanted {
                gains,
                csv: gains_csv.as_deref(),
            };
            let (delta, ground) =
                commands::declared::perturbation_on_ground(&map, "perturb", &named)?;
            let solved = commands::declared::solve(&loaded, &map, delta, &ground, wanted)?;
            write(&loaded, &solved.files)?;
            Ok(solved.document.to_string())
        })?;
        Ok(text)
    }
}

/// A declared run's request from Python's arguments, read in the model's coordinates.
fn declared_run_request(
    map: &DeclaredMap,
    steps: usize,
    policy: Option<PolicyChoice>,
    named: &[(String, Quantity)],
    disturbances: Vec<(usize, Vec<(String, Quantity)>)>,
) -> Result<sim::DeclaredRunRequest, Raised> {
    Ok(sim::DeclaredRunRequest {
        steps,
        policy,
        initial: commands::declared::perturbation(map, "perturb", named)?,
        disturbances: disturbances
            .into_iter()
            .map(|(step, d)| {
                Ok(slipc::sim::declared::DeclaredDisturbance {
                    step,
                    delta: commands::declared::perturbation(
                        map,
                        &format!("disturb at step {step}"),
                        &d,
                    )?,
                })
            })
            .collect::<Result<Vec<_>, Raised>>()?,
        terrain: None,
    })
}
