//! Observations of maneuvers as CSV (docs/fitting.md): one row per maneuver with its initial
//! apex `x,xd,y,yd,z` (absolute, SI) and any subset of the observed controls
//! `theta0,phi0,kc0,kd0,theta1,…` (radians, N/m) and apexes after each step
//! `x1,xd1,y1,yd1,z1,x2,…`; standard deviations as `sigma_NAME` columns or in a second file
//! with the same names in its header and one row of values. A problem on a declared model
//! names its columns the same way in the model's own names ([`Columns`]): its section
//! coordinates for the initial section and the sections after each step, its controls by
//! step, in the model's SI units.
//!
//! Owns reading and validating the text: every error is located by line and column of the
//! CSV (1-based; the column counts fields). It must not solve anything: whether an initial
//! apex lies in the gait's domain is asked of the target map by `fit::mod`.

use serde::Serialize;
use thiserror::Error;

/// An observed quantity of a maneuver. `var` indexes the problem's [`Columns`]: on the
/// built-in SLIP the paper's controls and the apex components, on a declared model its
/// controls and section coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Quantity {
    /// Control `var` (0 theta, 1 phi, 2 kc, 3 kd: the paper's angles; a declared model's
    /// controls in its order) of step `step`.
    Control { var: usize, step: usize },
    /// Apex component `var` (0 x, 1 xd, 2 y, 3 yd, 4 z; a declared model's section
    /// coordinates in its order) after step `step` (1..=N).
    Apex { var: usize, step: usize },
}

pub const CONTROL_NAMES: [&str; 4] = ["theta", "phi", "kc", "kd"];
pub const APEX_NAMES: [&str; 5] = ["x", "xd", "y", "yd", "z"];

/// The names and SI units of a problem's columns: the section coordinates (the initial
/// section, and with a step index the sections after the steps) and the controls (with a
/// step index). The built-in SLIP's are [`Columns::builtin`]; a declared model's are its own.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Columns {
    /// `slip` for the built-in SLIP, else the declared model's name (for messages).
    pub model: String,
    pub coordinates: Vec<String>,
    pub coordinate_units: Vec<String>,
    pub controls: Vec<String>,
    pub control_units: Vec<String>,
}

impl Columns {
    /// The built-in SLIP's: the apex `x,xd,y,yd,z` and the paper's controls
    /// `theta,phi,kc,kd` (whatever the problem's chart).
    pub fn builtin() -> Columns {
        let own = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        Columns {
            model: BUILTIN.into(),
            coordinates: own(&APEX_NAMES),
            coordinate_units: own(&["m", "m/s", "m", "m/s", "m"]),
            controls: own(&CONTROL_NAMES),
            control_units: own(&["rad", "rad", "N/m", "N/m"]),
        }
    }

    /// Whether these are the built-in SLIP's columns.
    pub fn is_builtin(&self) -> bool {
        self.model == BUILTIN
    }

    /// The column name of `q`: `theta0`, `kd1`, `z2`.
    pub fn name(&self, q: Quantity) -> String {
        let (names, var, step) = match q {
            Quantity::Control { var, step } => (&self.controls, var, step),
            Quantity::Apex { var, step } => (&self.coordinates, var, step),
        };
        format!("{}{step}", names.get(var).map_or("?", String::as_str))
    }

    /// The SI unit of `q`.
    pub fn unit(&self, q: Quantity) -> String {
        let (units, var) = match q {
            Quantity::Control { var, .. } => (&self.control_units, var),
            Quantity::Apex { var, .. } => (&self.coordinate_units, var),
        };
        units.get(var).cloned().unwrap_or_default()
    }

    /// The kind of `q` without its step (`kc`, `z`): what `--noise` names.
    pub fn stem(&self, q: Quantity) -> &str {
        let (names, var) = match q {
            Quantity::Control { var, .. } => (&self.controls, var),
            Quantity::Apex { var, .. } => (&self.coordinates, var),
        };
        names.get(var).map_or("?", String::as_str)
    }

    /// Read a column name (without the `sigma_` prefix): a name followed by its step (a
    /// control from step 0, a section coordinate from step 1); `None` if it names no
    /// quantity. A name that ends in digits itself (`q1`) is tried at every split of the
    /// trailing digits; only a single reading is taken.
    pub fn parse(&self, name: &str) -> Option<Quantity> {
        if self.is_builtin() {
            return Quantity::parse(name);
        }
        let digits = name.len() - name.trim_end_matches(|c: char| c.is_ascii_digit()).len();
        let mut found = None;
        // At most three digits of step, as the built-in reads them.
        for d in 1..=digits.min(3) {
            let (stem, num) = name.split_at(name.len() - d);
            let Ok(step) = num.parse::<usize>() else {
                continue;
            };
            let control = self
                .controls
                .iter()
                .position(|n| n == stem)
                .map(|var| Quantity::Control { var, step });
            let coordinate = self
                .coordinates
                .iter()
                .position(|n| n == stem)
                .filter(|_| step >= 1)
                .map(|var| Quantity::Apex { var, step });
            for q in [control, coordinate].into_iter().flatten() {
                if found.is_some() {
                    return None;
                }
                found = Some(q);
            }
        }
        found
    }

    /// The list of valid names for a message: `x,xd,y,yd,z; theta0,phi0,kc0,kd0,…; x1,…`.
    fn listing(&self) -> String {
        format!(
            "{}; {},…; {},…",
            self.coordinates.join(","),
            self.controls
                .iter()
                .map(|c| format!("{c}0"))
                .collect::<Vec<_>>()
                .join(","),
            self.coordinates
                .iter()
                .map(|c| format!("{c}1"))
                .collect::<Vec<_>>()
                .join(",")
        )
    }
}

/// [`Columns::model`] of the built-in SLIP.
const BUILTIN: &str = "slip";

/// An initial section as a row of observations holds it: the built-in SLIP's apex
/// `[f64; 5]`, a declared model's coordinates `Vec<f64>`.
pub trait Section: AsRef<[f64]> + Clone + std::fmt::Debug + PartialEq + Send + Sync {
    /// From the values in column order; the parser gives exactly as many as the columns
    /// have coordinates.
    fn from_values(v: &[f64]) -> Self;
}

impl Section for [f64; 5] {
    fn from_values(v: &[f64]) -> Self {
        // The built-in's columns have five coordinates, so `v` has five values.
        std::array::from_fn(|i| v.get(i).copied().unwrap_or(0.0))
    }
}

impl Section for Vec<f64> {
    fn from_values(v: &[f64]) -> Self {
        v.to_vec()
    }
}

impl Quantity {
    /// The column name: `theta0`, `kd1`, `z2`.
    pub fn name(self) -> String {
        match self {
            Quantity::Control { var, step } => format!("{}{step}", CONTROL_NAMES[var]),
            Quantity::Apex { var, step } => format!("{}{step}", APEX_NAMES[var]),
        }
    }

    /// Its SI unit.
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Control { var: 0 | 1, .. } => "rad",
            Quantity::Control { .. } => "N/m",
            Quantity::Apex { var: 1 | 3, .. } => "m/s",
            Quantity::Apex { .. } => "m",
        }
    }

    /// Read a column name (without the `sigma_` prefix); `None` if it names no quantity.
    pub fn parse(name: &str) -> Option<Quantity> {
        let digits = name.len() - name.trim_end_matches(|c: char| c.is_ascii_digit()).len();
        if digits == 0 || digits > 3 {
            return None;
        }
        let (stem, num) = name.split_at(name.len() - digits);
        let step: usize = num.parse().ok()?;
        if let Some(var) = CONTROL_NAMES.iter().position(|n| *n == stem) {
            return Some(Quantity::Control { var, step });
        }
        APEX_NAMES
            .iter()
            .position(|n| *n == stem)
            .filter(|_| step >= 1)
            .map(|var| Quantity::Apex { var, step })
    }
}

/// One observed maneuver.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Observation<X = [f64; 5]> {
    /// Its line in the CSV (1-based, the header is line 1).
    pub line: u64,
    /// The initial apex `(x, xd, y, yd, z)`, absolute (m, m/s); on a declared model its
    /// section coordinates in order (SI).
    pub x0: X,
    /// One value per [`Observations::quantities`] entry (SI).
    pub values: Vec<f64>,
    /// Its standard deviation (SI), 1 where none was given.
    pub sigmas: Vec<f64>,
}

/// A data set: the observed quantities (columns) and the maneuvers (rows).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Observations<X = [f64; 5]> {
    /// The names and units of the problem's columns.
    pub columns: Columns,
    pub quantities: Vec<Quantity>,
    /// Whether every quantity has a standard deviation (a column or the sigma file); else
    /// the fit scales its covariance by the reduced chi-square, as lmfit does.
    pub sigma_given: bool,
    pub rows: Vec<Observation<X>>,
    /// The CSV column (1-based) of each initial-apex component, for located errors.
    pub start_columns: Vec<usize>,
}

/// A located problem with an observations file: exit 2.
#[derive(Debug, Clone, PartialEq, Error, Serialize)]
#[error("{file}: line {line}, column {column}: {message}")]
pub struct DataError {
    pub file: String,
    pub line: u64,
    pub column: usize,
    /// The offending field as written (empty when the problem is a missing one).
    pub text: String,
    pub message: String,
}

/// What a header column holds.
enum Role {
    Start(usize),
    Value(usize),
    Sigma(usize),
}

fn located(file: &str, line: u64, column: usize, text: &str, message: String) -> DataError {
    DataError {
        file: file.to_string(),
        line,
        column,
        text: text.to_string(),
        message,
    }
}

/// Largest magnitude of an observed value or an initial apex component (SI): the model's
/// own bound on magnitudes (docs/cli.md, "Limits"), so every residual and sum stays finite.
pub const MAX_VALUE: f64 = 1e9;
/// Smallest standard deviation (SI): a smaller one would weigh a residual by more than
/// 1e24 and overflow the sums (1e-320 is a positive number, but not a usable weight).
pub const MIN_SIGMA: f64 = 1e-12;
/// Most observations (rows) in one file.
pub const MAX_ROWS: usize = 100_000;

/// Why a standard deviation `v` of `what` is refused.
fn sigma_rule(what: &str, v: f64) -> String {
    if v <= 0.0 {
        format!("{what} must be positive")
    } else {
        format!(
            "{what} must be positive and at least {MIN_SIGMA:e}: {v:e} would weigh a residual beyond what the sums can hold"
        )
    }
}

/// A finite number within `±MAX_VALUE`, or a located error.
fn number(file: &str, line: u64, column: usize, name: &str, text: &str) -> Result<f64, DataError> {
    let t = text.trim();
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() && v.abs() <= MAX_VALUE => Ok(v),
        Ok(v) if v.is_finite() => Err(located(
            file,
            line,
            column,
            text,
            format!("`{name}` is `{t}`, beyond the limit of ±{MAX_VALUE:e} (SI units)"),
        )),
        Ok(_) => Err(located(
            file,
            line,
            column,
            text,
            format!("`{name}` is `{t}`: every value must be a finite number"),
        )),
        Err(_) => Err(located(
            file,
            line,
            column,
            text,
            if t.is_empty() {
                format!("`{name}` is empty: every row gives every column")
            } else {
                format!("`{name}` is `{t}`, not a number (SI units, angles in radians)")
            },
        )),
    }
}

/// A CSV's header and its records with their line numbers.
type Records = (Vec<String>, Vec<(u64, Vec<String>)>);

fn records(file: &str, text: &str) -> Result<Records, DataError> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let bad = |e: csv::Error| {
        let line = e.position().map_or(1, |p| p.line());
        located(file, line, 1, "", format!("not CSV: {e}"))
    };
    let header: Vec<String> = reader
        .headers()
        .map_err(bad)?
        .iter()
        .map(str::to_string)
        .collect();
    let mut rows = Vec::new();
    for r in reader.records() {
        let r = r.map_err(bad)?;
        let line = r.position().map_or(0, |p| p.line());
        if rows.len() >= MAX_ROWS {
            return Err(located(
                file,
                line,
                1,
                "",
                format!("more than {MAX_ROWS} observations (rows): the limit of one fit"),
            ));
        }
        rows.push((line, r.iter().map(str::to_string).collect()));
    }
    Ok((header, rows))
}

/// Parse observations for a problem of `horizon` steps on the built-in SLIP. `sigma` is the
/// optional second file `(name, text)`: a header of column names and one row of standard
/// deviations.
pub fn parse(
    file: &str,
    text: &str,
    horizon: usize,
    sigma: Option<(&str, &str)>,
) -> Result<Observations, DataError> {
    parse_with(&Columns::builtin(), file, text, horizon, sigma)
}

/// [`parse`] for a problem whose columns are `columns` (a declared model's names).
pub fn parse_with<X: Section>(
    columns: &Columns,
    file: &str,
    text: &str,
    horizon: usize,
    sigma: Option<(&str, &str)>,
) -> Result<Observations<X>, DataError> {
    let (header, rows) = records(file, text)?;
    let nx = columns.coordinates.len();
    let mut roles = Vec::new();
    let mut quantities: Vec<Quantity> = Vec::new();
    let mut starts: Vec<Option<usize>> = vec![None; nx];
    let mut sigma_cols: Vec<Option<usize>> = Vec::new();
    let mut sigma_names: Vec<(String, usize)> = Vec::new();
    for (c, name) in header.iter().enumerate() {
        let column = c + 1;
        let dup = || {
            located(
                file,
                1,
                column,
                name,
                format!("column `{name}` is given twice"),
            )
        };
        if let Some(i) = columns.coordinates.iter().position(|n| n == name) {
            if starts[i].is_some() {
                return Err(dup());
            }
            starts[i] = Some(c);
            roles.push(Role::Start(i));
            continue;
        }
        let (is_sigma, base) = match name.strip_prefix("sigma_") {
            Some(b) => (true, b),
            None => (false, name.as_str()),
        };
        let Some(q) = columns.parse(base) else {
            let of = if columns.is_builtin() {
                String::new()
            } else {
                format!(" of model `{}`", columns.model)
            };
            return Err(located(
                file,
                1,
                column,
                name,
                format!(
                    "`{name}` is not a column of observations{of} ({}; sigma_ before any of the observed)",
                    columns.listing()
                ),
            ));
        };
        let step_ok = match q {
            Quantity::Control { step, .. } => step < horizon,
            Quantity::Apex { step, .. } => step <= horizon,
        };
        if !step_ok {
            return Err(located(
                file,
                1,
                column,
                name,
                format!(
                    "`{name}` is beyond the problem's horizon of {horizon} steps (controls 0..{}, {} 1..{horizon})",
                    horizon.saturating_sub(1),
                    if columns.is_builtin() {
                        "apexes"
                    } else {
                        "sections"
                    }
                ),
            ));
        }
        if is_sigma {
            if sigma_names.iter().any(|(n, _)| n == base) {
                return Err(dup());
            }
            sigma_names.push((base.to_string(), c));
            roles.push(Role::Sigma(0));
        } else {
            if quantities.contains(&q) {
                return Err(dup());
            }
            quantities.push(q);
            sigma_cols.push(None);
            roles.push(Role::Value(quantities.len() - 1));
        }
    }
    for (i, s) in starts.iter().enumerate() {
        if s.is_none() {
            return Err(located(
                file,
                1,
                header.len() + 1,
                "",
                if columns.is_builtin() {
                    format!(
                        "column `{}` of the initial apex is missing (the header needs x,xd,y,yd,z)",
                        columns.coordinates[i]
                    )
                } else {
                    format!(
                        "column `{}` of the initial section is missing (the header needs {}, the section coordinates of model `{}`)",
                        columns.coordinates[i],
                        columns.coordinates.join(","),
                        columns.model
                    )
                },
            ));
        }
    }
    if quantities.is_empty() {
        return Err(located(
            file,
            1,
            header.len() + 1,
            "",
            if columns.is_builtin() {
                "no observed quantity: add controls (theta0, kc0, …) or apexes after a step (x1, z2, …)".into()
            } else {
                format!(
                    "no observed quantity: add controls ({}) or sections after a step ({})",
                    columns
                        .controls
                        .iter()
                        .map(|c| format!("{c}0"))
                        .collect::<Vec<_>>()
                        .join(", "),
                    columns
                        .coordinates
                        .iter()
                        .map(|c| format!("{c}1"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            },
        ));
    }
    for (base, c) in &sigma_names {
        let Some(k) = quantities.iter().position(|q| columns.name(*q) == *base) else {
            return Err(located(
                file,
                1,
                c + 1,
                &header[*c],
                format!("`sigma_{base}` has no column `{base}` to belong to"),
            ));
        };
        sigma_cols[k] = Some(*c);
        roles[*c] = Role::Sigma(k);
    }
    // The second file: one standard deviation per named column.
    let mut fixed: Vec<Option<f64>> = vec![None; quantities.len()];
    if let Some((sfile, stext)) = sigma {
        // Two sources of weights would leave one silently unused: refuse.
        if let Some((base, c)) = sigma_names.first() {
            return Err(located(
                file,
                1,
                c + 1,
                &header[*c],
                format!(
                    "`sigma_{base}` gives standard deviations in the data and {sfile} gives them too: give them in one place"
                ),
            ));
        }
        let (sh, srows) = records(sfile, stext)?;
        let Some((line, vals)) = srows.first() else {
            return Err(located(
                sfile,
                2,
                1,
                "",
                "no row of standard deviations".into(),
            ));
        };
        if srows.len() > 1 {
            return Err(located(
                sfile,
                srows[1].0,
                1,
                "",
                "one row of standard deviations, found more".into(),
            ));
        }
        for (c, name) in sh.iter().enumerate() {
            let Some(k) = quantities.iter().position(|q| columns.name(*q) == *name) else {
                return Err(located(
                    sfile,
                    1,
                    c + 1,
                    name,
                    format!("`{name}` is not an observed column of {file}"),
                ));
            };
            if fixed[k].is_some() {
                return Err(located(
                    sfile,
                    1,
                    c + 1,
                    name,
                    format!("column `{name}` is given twice"),
                ));
            }
            let t = vals.get(c).map_or("", String::as_str);
            let v = number(sfile, *line, c + 1, name, t)?;
            if !(v >= MIN_SIGMA) {
                return Err(located(
                    sfile,
                    *line,
                    c + 1,
                    t,
                    sigma_rule(&format!("the standard deviation of `{name}`"), v),
                ));
            }
            fixed[k] = Some(v);
        }
    }
    let sigma_given = (0..quantities.len()).all(|k| fixed[k].is_some() || sigma_cols[k].is_some());
    let mut out = Vec::with_capacity(rows.len());
    for (line, fields) in rows {
        if fields.len() != header.len() {
            return Err(located(
                file,
                line,
                fields.len().min(header.len()) + 1,
                "",
                format!(
                    "{} fields where the header has {}",
                    fields.len(),
                    header.len()
                ),
            ));
        }
        let mut x0 = vec![0.0; nx];
        let mut values = vec![0.0; quantities.len()];
        let mut sigmas: Vec<f64> = fixed.iter().map(|s| s.unwrap_or(1.0)).collect();
        for (c, (t, role)) in fields.iter().zip(&roles).enumerate() {
            let v = number(file, line, c + 1, &header[c], t)?;
            match role {
                Role::Start(i) => x0[*i] = v,
                Role::Value(k) => values[*k] = v,
                Role::Sigma(k) => {
                    if !(v >= MIN_SIGMA) {
                        return Err(located(
                            file,
                            line,
                            c + 1,
                            t,
                            sigma_rule(&format!("`{}`", header[c]), v),
                        ));
                    }
                    sigmas[*k] = v;
                }
            }
        }
        out.push(Observation {
            line,
            x0: X::from_values(&x0),
            values,
            sigmas,
        });
    }
    if out.is_empty() {
        return Err(located(
            file,
            2,
            1,
            "",
            "no observations: the file has a header only".into(),
        ));
    }
    Ok(Observations {
        columns: columns.clone(),
        quantities,
        sigma_given,
        rows: out,
        // Every start column was found above.
        start_columns: starts.iter().map(|s| s.map_or(0, |c| c + 1)).collect(),
    })
}

/// The CSV text of observations, as [`parse`] reads it (with `sigma_` columns when the
/// standard deviations are given).
pub fn write<X: Section>(obs: &Observations<X>) -> String {
    let mut s = obs.columns.coordinates.join(",");
    for q in &obs.quantities {
        s.push(',');
        s.push_str(&obs.columns.name(*q));
    }
    for q in obs.quantities.iter().filter(|_| obs.sigma_given) {
        s.push_str(",sigma_");
        s.push_str(&obs.columns.name(*q));
    }
    s.push('\n');
    for r in &obs.rows {
        let mut fields: Vec<String> = r.x0.as_ref().iter().map(|v| format!("{v:e}")).collect();
        fields.extend(r.values.iter().map(|v| format!("{v:e}")));
        if obs.sigma_given {
            fields.extend(r.sigmas.iter().map(|v| format!("{v:e}")));
        }
        s.push_str(&fields.join(","));
        s.push('\n');
    }
    s
}
