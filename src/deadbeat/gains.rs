//! The linearised control law: the gain matrix `dU/dx0 = -(dF/dU)^-1 dF/dx0` at a solution
//! of the target equation (16) (or at the reference point), by the implicit function
//! theorem (§2.3). It is what an experimentalist compares with measured feedback gains.
//!
//! Owns the gains and their units (one row per unknown, one column per apex component, SI:
//! rad, m or N/m per m or m/s). The Jacobians come from the target map, exact (dual
//! numbers); the row scales `S` cancel. It must not render (the CLI does) nor solve.

use nalgebra::DMatrix;
use serde::Serialize;
use thiserror::Error;

use crate::lower::TargetMap;
use crate::model::{Apex, Chart, DomainError};

/// Below this ratio of its smallest to largest singular value the scaled `dF/dU` is taken
/// as singular (the rank decision of condition 3, `conditions::RANK_TOLERANCE`): there are
/// no gains, the law is not a function of the apex there.
const SINGULAR: f64 = super::conditions::RANK_TOLERANCE;

/// Where the gains are taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GainsAt {
    /// The reference point `(x*_0, U*)`.
    Reference,
    /// A solution `(x_0, U)` of the perturbed problem.
    Solution,
}

/// One row of the gain matrix: how an unknown moves with the initial apex.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GainRow {
    /// The unknown, e.g. `theta[0]`, `kd[1]`.
    pub unknown: String,
    /// Its SI unit: `rad`, `m` (foot chart) or `N/m`.
    pub unit: &'static str,
    /// `d unknown / d (x, xd, y, yd, z)`, in `unit` per m or per m/s.
    pub gains: [f64; 5],
    /// The unit of each entry, e.g. `rad/m`, `rad s/m`.
    pub units: [String; 5],
    /// `d unknown / d ground[j]`, the ground height of each step of the horizon (docs/terrain.md),
    /// in `unit` per m: how the law answers a step up or down it is told of.
    pub ground: Vec<f64>,
}

/// The gain matrix at one point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Gains {
    pub at: GainsAt,
    /// The initial apex the gains are taken at.
    pub apex: Apex<f64>,
    /// The columns: `x, xd, y, yd, z`.
    pub components: [&'static str; 5],
    pub rows: Vec<GainRow>,
    /// The columns of each row's `ground`: `ground[0]`, …, one per step of the horizon.
    pub ground_components: Vec<String>,
    /// Smallest over largest singular value of the scaled `dF/dU` (how far from a fold).
    pub conditioning: f64,
}

/// Why there are no gains at a point.
#[derive(Debug, Clone, PartialEq, Error, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum GainsError {
    #[error(
        "the problem is not square ({equations} equations, {unknowns} unknowns): condition 1 fails, so dU/dx0 is not defined"
    )]
    NotSquare { equations: usize, unknowns: usize },
    #[error(
        "df/dU is singular here (smallest singular value {ratio:.3e} of the largest): the law is not a function of the apex, so dU/dx0 is not defined"
    )]
    Singular { ratio: f64 },
    #[error("{error}")]
    Domain { error: DomainError },
    #[error("{message}")]
    Numeric { message: String },
}

/// The SI unit of unknown `index` of a chart.
fn unit_of(chart: Chart, index: usize) -> &'static str {
    match (chart, index) {
        (Chart::Angles, 0 | 1) => "rad",
        (Chart::Foot, 0 | 1) => "m",
        _ => "N/m",
    }
}

/// `unit` per m and per m/s, written as a physicist would.
fn per(unit: &str) -> [String; 2] {
    match unit {
        "m" => ["1".into(), "s".into()],
        "N/m" => ["N/m^2".into(), "N s/m^2".into()],
        u => [format!("{u}/m"), format!("{u} s/m")],
    }
}

/// `dU/dx0 = -(S F_U)^-1 (S F_x0)` in scaled unknowns, from the unscaled Jacobians and the
/// row scales `s`, with the smallest over largest singular value of `S F_U`: the rows scaled
/// as for condition 3, so the singularity test does not depend on units; the scales cancel in
/// the gains themselves. The built-in SLIP's and a declared model's gains alike.
pub(crate) fn gain_matrix(
    f_u: &DMatrix<f64>,
    f_x: &DMatrix<f64>,
    s: &nalgebra::DVector<f64>,
) -> Result<(DMatrix<f64>, f64), GainsError> {
    let mut f_u = f_u.clone();
    let mut f_x = f_x.clone();
    for i in 0..s.len() {
        f_u.row_mut(i).scale_mut(s[i]);
        f_x.row_mut(i).scale_mut(s[i]);
    }
    let sv = crate::solve::svd(&f_u, false)
        .map_err(|e| GainsError::Numeric {
            message: e.to_string(),
        })?
        .singular_values;
    let (largest, smallest) = (
        sv.first().copied().unwrap_or(0.0),
        sv.last().copied().unwrap_or(0.0),
    );
    let ratio = if largest > 0.0 {
        smallest / largest
    } else {
        0.0
    };
    if !(ratio > SINGULAR) {
        return Err(GainsError::Singular { ratio });
    }
    let du: DMatrix<f64> = f_u
        .lu()
        .solve(&(-f_x))
        .ok_or(GainsError::Singular { ratio })?;
    if du.iter().any(|g| !g.is_finite()) {
        return Err(GainsError::Numeric {
            message: "the gains are not finite".into(),
        });
    }
    Ok((du, ratio))
}

/// `dU/dx0` at `(x0, u)` (`u` the map's scaled unknowns), in SI units.
pub fn gains(
    map: &TargetMap,
    x0: &Apex<f64>,
    u: &nalgebra::DVector<f64>,
    at: GainsAt,
) -> Result<Gains, GainsError> {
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
    // `dU/dx0` and `dU/dh` in one solve: the columns of `dF/dx0`, then those of `dF/dh`.
    let (f_x, f_g) = (&j.f_x, &j.f_g);
    let f_p = DMatrix::from_fn(f_x.nrows(), f_x.ncols() + f_g.ncols(), |r, c| {
        if c < f_x.ncols() {
            f_x[(r, c)]
        } else {
            f_g[(r, c - f_x.ncols())]
        }
    });
    let (dp, ratio) = gain_matrix(&j.f_u, &f_p, &map.row_scales())?;
    let du = dp.columns(0, f_x.ncols());
    let dh = dp.columns(f_x.ncols(), f_g.ncols());
    let rows = map
        .unknowns
        .iter()
        .enumerate()
        .map(|(k, unk)| {
            let unit = unit_of(map.chart, unk.index);
            let [per_m, per_speed] = per(unit);
            let gains: [f64; 5] = std::array::from_fn(|c| du[(k, c)] * unk.scale);
            GainRow {
                unknown: unk.name.clone(),
                unit,
                gains,
                units: std::array::from_fn(|c| {
                    if c == 1 || c == 3 {
                        per_speed.clone()
                    } else {
                        per_m.clone()
                    }
                }),
                ground: (0..dh.ncols()).map(|c| dh[(k, c)] * unk.scale).collect(),
            }
        })
        .collect::<Vec<_>>();
    let finite = rows
        .iter()
        .all(|r| r.gains.iter().chain(&r.ground).all(|g| g.is_finite()));
    if !finite {
        return Err(GainsError::Numeric {
            message: "the gains are not finite".into(),
        });
    }
    Ok(Gains {
        at,
        apex: *x0,
        components: Apex::<f64>::NAMES,
        rows,
        ground_components: (0..dh.ncols()).map(|j| format!("ground[{j}]")).collect(),
        conditioning: ratio,
    })
}

/// The gains at the reference point.
pub fn at_reference(map: &TargetMap) -> Result<Gains, GainsError> {
    gains(
        map,
        &map.reference_apexes[0],
        &map.reference_unknowns,
        GainsAt::Reference,
    )
}

impl Gains {
    /// The matrix as CSV, one row per unknown, SI units (angles in radians): `unknown, unit`,
    /// then `x [unit/m], xd [unit s/m], y [unit/m], yd [unit s/m], z [unit/m]`, then
    /// `ground[j] [unit/m]` for each step of the horizon.
    pub fn csv_bytes(&self) -> Result<Vec<u8>, csv::Error> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut header: Vec<String> = ["unknown", "unit"].map(String::from).to_vec();
        for (c, name) in self.components.iter().enumerate() {
            let per = if c == 1 || c == 3 {
                "unit s/m"
            } else {
                "unit/m"
            };
            header.push(format!("{name} [{per}]"));
        }
        header.extend(
            self.ground_components
                .iter()
                .map(|g| format!("{g} [unit/m]")),
        );
        w.write_record(&header)?;
        for r in &self.rows {
            let mut record = vec![r.unknown.clone(), r.unit.to_string()];
            record.extend(r.gains.iter().chain(&r.ground).map(|g| g.to_string()));
            w.write_record(&record)?;
        }
        w.into_inner()
            .map_err(|e| csv::Error::from(std::io::Error::other(e.to_string())))
    }
}

/// The gains with respect to the ground heights of the horizon's steps, `dU/dh =
/// -(dF/dU)^-1 dF/dh` at `(x0, u)` on the map's ground (docs/terrain.md): one row per unknown
/// (SI: rad, m or N/m per m), one column per step's height; the rows' `ground` of [`gains`].
pub fn ground_gains(
    map: &TargetMap,
    x0: &Apex<f64>,
    u: &nalgebra::DVector<f64>,
) -> Result<DMatrix<f64>, GainsError> {
    let g = gains(map, x0, u, GainsAt::Solution)?;
    let steps = g.ground_components.len();
    Ok(DMatrix::from_fn(g.rows.len(), steps, |k, c| {
        g.rows[k].ground[c]
    }))
}
