//! The return map from Python: `slipc.map` (one evaluation of `r_N`, with its exact
//! Jacobians), `slipc.map_many` (a batch over rows, in parallel with the GIL released) and a
//! problem's target map `f(x0, U) - f*` with its Jacobians, all as numpy arrays.
//!
//! Owns the conversions between numpy arrays (or sequences) and apexes and controls, and the
//! shapes: apexes `(5,)`/`(n, 5)`, controls `(N, 4)` or `(4N,)` per evaluation, Jacobians
//! `(5, 5)` and `(5, 4N)` with columns step by step, as `slipc map --json` lists them. The
//! values are the library's, untouched: a test compares them bit for bit with the CLI.

use std::sync::{Arc, OnceLock};

use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use rayon::prelude::*;
use slipc::check::spec::Spring;
use slipc::lower::TargetMap;
use slipc::model::{Apex, Chart, Params, ReturnJacobian, Slip};
use slipc::solve::ParametrisedMap;

use crate::error::Raised;
use crate::interrupt::interruptible;
use crate::spec::{PyModel, accuracy};

/// The default model of `slipc map` without a spec: the linear sprinter.
fn sprinter() -> &'static Slip<Spring> {
    static SPRINTER: OnceLock<Slip<Spring>> = OnceLock::new();
    SPRINTER.get_or_init(|| {
        // The CLI's `map` defaults: the sprinter's parameters.
        Slip::new(Params::SPRINTER, Spring::Linear)
    })
}

/// An apex from a 1-D float array or a sequence of five numbers.
fn apex(x: &Bound<'_, PyAny>) -> PyResult<Apex<f64>> {
    let a: [f64; 5] = if let Ok(arr) = x.cast::<PyArray1<f64>>() {
        // SAFETY: the GIL is held from here to the copy below and no Python code runs in
        // between, so nothing writes the array meanwhile, and no exclusive Rust view of it
        // exists (this crate makes none of its inputs). The borrow checker's flags would cost
        // more than copying a few numbers on the hot path of `slipc.map`.
        let v = unsafe { arr.as_array() };
        if v.len() != 5 {
            return Err(Raised::usage(format!(
                "apex: expected 5 numbers (x, xd, y, yd, z), got {}",
                v.len()
            ))
            .into());
        }
        std::array::from_fn(|i| v[i])
    } else {
        let v: Vec<f64> = x.extract()?;
        v.try_into().map_err(|v: Vec<f64>| {
            Raised::usage(format!(
                "apex: expected 5 numbers (x, xd, y, yd, z), got {}",
                v.len()
            ))
        })?
    };
    if a.iter().any(|v| !v.is_finite()) {
        return Err(Raised::usage("apex: every component must be finite").into());
    }
    Ok(Apex::from_array(a))
}

/// Controls of `N` steps from an `(N, 4)` or `(4N,)` array or nested sequences.
fn controls(u: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 4]>> {
    let flat: Vec<f64> = if let Ok(arr) = u.cast::<PyArray2<f64>>() {
        // SAFETY: as for the apex: read and copied under the GIL, no Python code in between.
        let v = unsafe { arr.as_array() };
        if v.ncols() != 4 {
            return Err(Raised::usage(format!(
                "controls: expected rows of 4 (theta, phi, kc, kd), got shape {:?}",
                v.shape()
            ))
            .into());
        }
        v.iter().copied().collect()
    } else if let Ok(arr) = u.cast::<PyArray1<f64>>() {
        {
            // SAFETY: as for the apex.
            unsafe { arr.as_array() }.iter().copied().collect()
        }
    } else if let Ok(rows) = u.extract::<Vec<[f64; 4]>>() {
        rows.into_iter().flatten().collect()
    } else {
        u.extract()?
    };
    steps_of(&flat)
}

fn steps_of(flat: &[f64]) -> PyResult<Vec<[f64; 4]>> {
    if flat.is_empty() || !flat.len().is_multiple_of(4) {
        return Err(Raised::usage(format!(
            "controls: expected 4 numbers (theta, phi, kc, kd) per step, got {}",
            flat.len()
        ))
        .into());
    }
    if flat.iter().any(|v| !v.is_finite()) {
        return Err(Raised::usage("controls: every value must be finite").into());
    }
    Ok(flat
        .chunks_exact(4)
        .map(|c| [c[0], c[1], c[2], c[3]])
        .collect())
}

fn model_slip(
    model: Option<&Bound<'_, PyModel>>,
    tolerance: Option<f64>,
) -> PyResult<Slip<Spring>> {
    let base = match model {
        Some(m) => &m.get().slip,
        None => sprinter(),
    };
    let acc = accuracy(base, tolerance)?;
    Ok(base.clone().with_accuracy(acc))
}

/// Steps beyond which `slipc.map` runs on a thread Ctrl-C can interrupt (about a millisecond
/// of work; a shorter map keeps its microsecond overhead).
const LONG_MAP: usize = 16;

/// `x_N` after `N` steps from `apex` under `controls` (angles in radians, `kc, kd` in N/m);
/// with `jacobian=True` also `d x_N / d x_0` (5×5) and `d x_N / d u` (5×4N).
#[pyfunction]
#[pyo3(signature = (apex, controls, model=None, jacobian=true, tolerance=None))]
pub fn map<'py>(
    py: Python<'py>,
    apex: &Bound<'py, PyAny>,
    controls: &Bound<'py, PyAny>,
    model: Option<&Bound<'py, PyModel>>,
    jacobian: bool,
    tolerance: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let x0 = self::apex(apex)?;
    let cs = self::controls(controls)?;
    // The model is borrowed where possible: cloning a spring law allocates.
    let owned;
    let slip = match (model, tolerance) {
        (None, None) => sprinter(),
        (Some(m), None) => &m.get().slip,
        _ => {
            owned = model_slip(model, tolerance)?;
            &owned
        }
    };
    if cs.len() > LONG_MAP {
        // A long map takes long enough that Ctrl-C must reach it (`interrupt`).
        let (slip, x0c) = (slip.clone(), x0);
        if jacobian {
            let j = interruptible(py, move |_| slip.rn_jacobian_in(Chart::Angles, &x0c, &cs))?
                .map_err(|e| Raised::domain(&e))?;
            return jacobian_outputs(py, &j);
        }
        let n = cs.len();
        let xs = interruptible(py, move |_| slip.rn_in(Chart::Angles, &x0c, &cs))?
            .map_err(|e| Raised::domain(&e))?;
        return Ok(PyArray1::from_slice(py, &xs[n].to_array()).into_any());
    }
    if jacobian {
        let j = slip
            .rn_jacobian_in(Chart::Angles, &x0, &cs)
            .map_err(|e| Raised::domain(&e))?;
        jacobian_outputs(py, &j)
    } else {
        let xs = slip
            .rn_in(Chart::Angles, &x0, &cs)
            .map_err(|e| Raised::domain(&e))?;
        Ok(PyArray1::from_slice(py, &xs[cs.len()].to_array()).into_any())
    }
}

/// `(x_N, d x_N / d x_0, d x_N / d u)` as three new arrays.
fn jacobian_outputs<'py>(py: Python<'py>, j: &ReturnJacobian) -> PyResult<Bound<'py, PyAny>> {
    let n = j.apexes.len() - 1;
    Ok((
        PyArray1::from_slice(py, &j.apexes[n].to_array()),
        filled(py, 5, 5, |r, c| j.d_apex[(r, c)]),
        filled(py, 5, j.d_controls.ncols(), |r, c| j.d_controls[(r, c)]),
    )
        .into_pyobject(py)?
        .into_any())
}

/// What `slipc.map` costs beyond its Rust call: the same argument conversions and the same
/// outputs, built from a result computed once (at the first call's arguments) instead of
/// a new evaluation. `python/bench/bench_map.py` times it; no other use.
#[pyfunction]
#[pyo3(signature = (apex, controls, model=None, jacobian=true, tolerance=None))]
pub fn _map_overhead_probe<'py>(
    py: Python<'py>,
    apex: &Bound<'py, PyAny>,
    controls: &Bound<'py, PyAny>,
    model: Option<&Bound<'py, PyModel>>,
    jacobian: bool,
    tolerance: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    static FIRST: OnceLock<Option<ReturnJacobian>> = OnceLock::new();
    let x0 = self::apex(apex)?;
    let cs = self::controls(controls)?;
    let _ = (model, tolerance);
    let Some(j) = FIRST.get_or_init(|| sprinter().rn_jacobian_in(Chart::Angles, &x0, &cs).ok())
    else {
        return Err(Raised::usage("the probe's first arguments leave the domain").into());
    };
    if jacobian {
        jacobian_outputs(py, j)
    } else {
        Ok(PyArray1::from_slice(py, &j.apexes[j.apexes.len() - 1].to_array()).into_any())
    }
}

/// A new C-ordered `rows × cols` array with entries `f(r, c)`, written in place (no
/// intermediate ndarray, no owning capsule: the cheapest array numpy can make).
fn filled<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    f: impl Fn(usize, usize) -> f64,
) -> Bound<'py, PyArray2<f64>> {
    let a = PyArray2::<f64>::zeros(py, [rows, cols], false);
    // SAFETY: the array was created just above, C-contiguous (`false` = not Fortran order),
    // and no other reference to it exists yet, so this is its only view while we write.
    if let Ok(cells) = unsafe { a.as_slice_mut() } {
        for (k, cell) in cells.iter_mut().enumerate() {
            *cell = f(k / cols, k % cols);
        }
    }
    a
}

/// One row of a batch: `x_N` and, when asked, the Jacobians flattened row-major.
type Row = Result<([f64; 5], Vec<f64>, Vec<f64>), slipc::model::DomainError>;

/// `slipc.map` over the rows of `apexes` `(n, 5)` and `controls` `(n, 4N)`, in parallel (all
/// cores) with the GIL released. A row that leaves the domain raises `DomainError` naming
/// the row (`on_error="raise"`) or gives NaN (`on_error="nan"`).
#[pyfunction]
#[pyo3(signature = (apexes, controls, model=None, jacobian=false, tolerance=None, on_error="raise"))]
pub fn map_many<'py>(
    py: Python<'py>,
    apexes: PyReadonlyArray2<'py, f64>,
    controls: PyReadonlyArray2<'py, f64>,
    model: Option<&Bound<'py, PyModel>>,
    jacobian: bool,
    tolerance: Option<f64>,
    on_error: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let raise = match on_error {
        "raise" => true,
        "nan" => false,
        other => {
            return Err(Raised::usage(format!(
                "on_error `{other}`: expected \"raise\" or \"nan\""
            ))
            .into());
        }
    };
    let (x, u) = (apexes.as_array(), controls.as_array());
    if x.ncols() != 5 || u.nrows() != x.nrows() || u.ncols() == 0 || !u.ncols().is_multiple_of(4) {
        return Err(Raised::usage(format!(
            "map_many: expected apexes (n, 5) and controls (n, 4N), got {:?} and {:?}",
            x.shape(),
            u.shape()
        ))
        .into());
    }
    if x.iter().chain(u.iter()).any(|v| !v.is_finite()) {
        return Err(Raised::usage("map_many: every apex and control must be finite").into());
    }
    let (n, m) = (x.nrows(), u.ncols());
    let xs: Vec<Apex<f64>> = x
        .rows()
        .into_iter()
        .map(|r| Apex::from_array(std::array::from_fn(|i| r[i])))
        .collect();
    let us: Vec<Vec<[f64; 4]>> = u
        .rows()
        .into_iter()
        .map(|r| {
            let flat: Vec<f64> = r.iter().copied().collect();
            flat.chunks_exact(4)
                .map(|c| [c[0], c[1], c[2], c[3]])
                .collect()
        })
        .collect();
    let slip = model_slip(model, tolerance)?;
    // On its own thread, so Ctrl-C stops the call within 50 ms (`interrupt`); rows not yet
    // started are skipped once it has.
    let rows: Vec<Option<Row>> = interruptible(py, move |cancel| {
        xs.par_iter()
            .zip(us.par_iter())
            .map(|(x0, cs)| {
                if cancel.load(std::sync::atomic::Ordering::Relaxed) {
                    return None;
                }
                Some(if jacobian {
                    slip.rn_jacobian_in(Chart::Angles, x0, cs).map(|j| {
                        let da: Vec<f64> = (0..25).map(|k| j.d_apex[(k / 5, k % 5)]).collect();
                        let du: Vec<f64> =
                            (0..5 * m).map(|k| j.d_controls[(k / m, k % m)]).collect();
                        (j.apexes[cs.len()].to_array(), da, du)
                    })
                } else {
                    slip.rn_in(Chart::Angles, x0, cs)
                        .map(|a| (a[cs.len()].to_array(), Vec::new(), Vec::new()))
                })
            })
            .collect()
    })?;
    let mut next = Array2::from_elem((n, 5), f64::NAN);
    let mut d_apex = Array3::from_elem((if jacobian { n } else { 0 }, 5, 5), f64::NAN);
    let mut d_u = Array3::from_elem((if jacobian { n } else { 0 }, 5, m), f64::NAN);
    for (k, row) in rows.iter().enumerate() {
        // Rows are skipped only after an interrupt, which returned above.
        let Some(row) = row else {
            return Err(
                Raised::coded("internal", format!("row {k} was not computed"), 1, None).into(),
            );
        };
        match row {
            Ok((a, da, du)) => {
                next.row_mut(k)
                    .assign(&Array1::from_iter(a.iter().copied()));
                if jacobian {
                    for (c, v) in d_apex
                        .index_axis_mut(numpy::ndarray::Axis(0), k)
                        .iter_mut()
                        .zip(da)
                    {
                        *c = *v;
                    }
                    for (c, v) in d_u
                        .index_axis_mut(numpy::ndarray::Axis(0), k)
                        .iter_mut()
                        .zip(du)
                    {
                        *c = *v;
                    }
                }
            }
            Err(e) if raise => {
                let mut r = Raised::domain(e);
                r.0.message = format!("row {k}: {}", r.0.message);
                return Err(r.into());
            }
            Err(_) => {}
        }
    }
    if jacobian {
        Ok((
            next.into_pyarray(py),
            d_apex.into_pyarray(py),
            d_u.into_pyarray(py),
        )
            .into_pyobject(py)?
            .into_any())
    } else {
        Ok(next.into_pyarray(py).into_any())
    }
}

/// The mean time of `repeat` Rust calls of what `slipc.map` computes (no Python in the loop):
/// the baseline that `python/bench/bench_map.py` measures the binding's overhead against.
#[pyfunction]
#[pyo3(signature = (apex, controls, jacobian=true, repeat=10000))]
pub fn _time_rust_map(
    py: Python<'_>,
    apex: &Bound<'_, PyAny>,
    controls: &Bound<'_, PyAny>,
    jacobian: bool,
    repeat: usize,
) -> PyResult<f64> {
    let x0 = self::apex(apex)?;
    let cs = self::controls(controls)?;
    let slip = sprinter();
    let seconds = py.detach(|| {
        let start = std::time::Instant::now();
        for _ in 0..repeat.max(1) {
            if jacobian {
                std::hint::black_box(slip.rn_jacobian_in(Chart::Angles, &x0, &cs).ok());
            } else {
                std::hint::black_box(slip.rn_in(Chart::Angles, &x0, &cs).ok());
            }
        }
        start.elapsed().as_secs_f64()
    });
    Ok(seconds / repeat.max(1) as f64)
}

/// The number of threads `map_many` (and a domain map without `threads=`) spreads over:
/// rayon's global pool, one per core unless `RAYON_NUM_THREADS` says otherwise.
#[pyfunction]
pub fn _threads() -> usize {
    rayon::current_num_threads()
}

/// A problem's target map: `residual(x0, U) = f(x0, U) - f*` and its Jacobians, with `U` the
/// free controls in SI units (or, with `scaled=True`, exactly what Newton sees:
/// `F = S (f - f*)` over the scaled unknowns, as `slipc compile --json` prints it).
#[pyclass(frozen, module = "slipc._slipc", name = "TargetMap")]
pub struct PyTargetMap {
    pub map: Arc<TargetMap>,
}

impl PyTargetMap {
    fn unknowns_of(
        &self,
        u: PyReadonlyArray1<'_, f64>,
        scaled: bool,
    ) -> PyResult<nalgebra::DVector<f64>> {
        let v = u.as_array();
        if v.len() != self.map.dim() {
            return Err(Raised::usage(format!(
                "U: expected {} unknowns ({}), got {}",
                self.map.dim(),
                self.names().join(", "),
                v.len()
            ))
            .into());
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(Raised::usage("U: every unknown must be finite").into());
        }
        Ok(nalgebra::DVector::from_iterator(
            v.len(),
            v.iter()
                .zip(&self.map.unknowns)
                .map(|(x, k)| if scaled { *x } else { *x / k.scale }),
        ))
    }

    fn names(&self) -> Vec<String> {
        self.map.unknowns.iter().map(|k| k.name.clone()).collect()
    }
}

/// Two matrices: `d/dU` and `d/dx0`.
type Pair<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

fn column<'py>(py: Python<'py>, v: &nalgebra::DVector<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v.as_slice())
}

fn matrix<'py>(py: Python<'py>, m: &nalgebra::DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(r, c)| m[(r, c)]).into_pyarray(py)
}

#[pymethods]
impl PyTargetMap {
    /// The unknowns' names, e.g. `theta[0]` (a free control and its step).
    #[getter]
    fn unknowns(&self) -> Vec<String> {
        self.names()
    }

    /// The unknowns' scales: a scaled unknown is the control divided by its scale.
    #[getter]
    fn scales<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_iter(py, self.map.unknowns.iter().map(|k| k.scale))
    }

    /// The row scales `S` of `F = S (f - f*)`.
    #[getter]
    fn row_scales<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        column(py, &self.map.row_scales())
    }

    /// The equations as written in the spec (criteria, then synergies).
    #[getter]
    fn equations(&self) -> Vec<String> {
        self.map.equations.iter().map(|e| e.text.clone()).collect()
    }

    /// The targets `f*`.
    #[getter]
    fn target<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        column(py, &self.map.target())
    }

    /// The reference apex `x*_0`.
    #[getter]
    fn reference_apex<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.map.reference_apexes[0].to_array())
    }

    /// The reference unknowns `U*` (SI; `scaled=True`: as Newton sees them).
    #[pyo3(signature = (scaled=false))]
    fn reference_unknowns<'py>(&self, py: Python<'py>, scaled: bool) -> Bound<'py, PyArray1<f64>> {
        let u = &self.map.reference_unknowns;
        PyArray1::from_iter(
            py,
            u.iter()
                .zip(&self.map.unknowns)
                .map(|(x, k)| if scaled { *x } else { *x * k.scale }),
        )
    }

    /// `f(x0, U) - f*` (SI), or `S (f(x0, U) - f*)` over scaled unknowns with `scaled=True`.
    #[pyo3(signature = (x0, u, scaled=false))]
    fn residual<'py>(
        &self,
        py: Python<'py>,
        x0: &Bound<'py, PyAny>,
        u: PyReadonlyArray1<'py, f64>,
        scaled: bool,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x0 = apex(x0)?;
        let u = self.unknowns_of(u, scaled)?;
        let map = &self.map;
        let r = py
            .detach(|| {
                if scaled {
                    map.residual(&map.parameters(&x0), &u)
                } else {
                    map.values(&x0, &u).map(|(f, _)| f - map.target())
                }
            })
            .map_err(|e| Raised::domain(&e))?;
        Ok(column(py, &r))
    }

    /// `(d/dU, d/dx0)` of [`residual`]: `(m, dim U)` and `(m, 5)`, exact (dual numbers).
    #[pyo3(signature = (x0, u, scaled=false))]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        x0: &Bound<'py, PyAny>,
        u: PyReadonlyArray1<'py, f64>,
        scaled: bool,
    ) -> PyResult<Pair<'py>> {
        let x0 = apex(x0)?;
        let u = self.unknowns_of(u, scaled)?;
        let map = &self.map;
        let (f_u, f_x) = py
            .detach(|| {
                if scaled {
                    map.linearise(&map.parameters(&x0), &u)
                        .map(|l| (l.f_u, l.f_p.columns(0, 5).into_owned()))
                } else {
                    map.jacobians(&x0, &u).map(|j| {
                        let mut f_u = j.f_u;
                        for (k, mut col) in f_u.column_iter_mut().enumerate() {
                            col /= map.unknowns[k].scale;
                        }
                        (f_u, j.f_x)
                    })
                }
            })
            .map_err(|e| Raised::domain(&e))?;
        Ok((matrix(py, &f_u), matrix(py, &f_x)))
    }

    fn __repr__(&self) -> String {
        format!(
            "TargetMap(problem={:?}, unknowns=[{}], equations={})",
            self.map.problem.name,
            self.names().join(", "),
            self.map.equations.len()
        )
    }
}
