//! What a finished (or merged) domain map shows: the per-point report (JSON contract of
//! docs/domain.md), the CSV table, the text summary, and the bitmaps of Figs. 7 and 9 (white outside
//! the domain, green by one-step distance with the brightest for one-step correction, a colour
//! bar, the reference marked).
//!
//! Owns rendering only: it reads a [`State`] and never explores or solves. Files are produced as
//! bytes (the figure through [`crate::plot::render`]); the commands layer writes them.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use plotters::coord::Shift;
use plotters::prelude::*;
use serde::Serialize;
use serde_json::{Map, Value};

use super::explore::DIRECTIONS;
use super::{Boundary, DomainError, Failure, Identity, Seed, State, Stats};
use crate::plot::{Accepts, Aspect, FAMILY, Style};

#[derive(Debug, Clone, Serialize)]
pub struct AxisOut {
    pub name: String,
    /// Its unit (the model's; not in the document, whose readers know their model).
    #[serde(skip)]
    pub unit: String,
    pub from: f64,
    pub to: f64,
    pub points: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct FailureOut {
    pub direction: String,
    pub boundary: &'static str,
    pub detail: String,
    /// Fraction of the grid spacing towards the neighbour the continuation reached.
    pub reached: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct SolutionOut {
    /// The sheet: 1 the reference's own (continued from the reference controls), 2 and on
    /// the reference apex's other solutions by one-step distance, `null` where no path back to
    /// the reference apex names one (`domain::solutions::sheet_of`).
    pub sheet: Option<usize>,
    /// Per step, `{"theta","phi","kc","kd"}` (SI, radians) for the SLIP.
    pub controls: Vec<Map<String, Value>>,
    pub one_step_distance: f64,
    pub failures: Vec<FailureOut>,
}

#[derive(Debug, Clone, Serialize)]
pub struct PointOut {
    pub i: usize,
    pub j: usize,
    pub value: [f64; 2],
    pub solutions: Vec<SolutionOut>,
    /// The failure class at an edge: the first failed direction (solutions in order, then
    /// `+a, -a, +b, -b`) towards a point with no solution on the same sheet (the edge of that
    /// sheet's law, whether or not another sheet covers the neighbour).
    pub boundary: Option<&'static str>,
    pub boundary_detail: Option<String>,
    pub multiple: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct SeedOut {
    pub stripe: usize,
    pub i: usize,
    pub j: usize,
    pub solved: bool,
    pub failure: Option<FailureOut>,
}

#[derive(Debug, Clone, Serialize)]
pub struct SummaryOut {
    pub points: usize,
    pub in_domain: usize,
    pub solutions: usize,
    pub multiple: usize,
    pub max_one_step_distance: f64,
    /// Per sheet (1 the reference's own; `null` unnamed), the points with a solution on it
    /// and its solutions, by sheet.
    pub sheets: Vec<SheetOut>,
    /// Edge points by class.
    pub boundaries: BTreeMap<&'static str, usize>,
    /// Failed directions of every solution by class (also those towards points that another
    /// sheet covers: the edges of the sheets).
    pub failed_directions: BTreeMap<&'static str, usize>,
    pub newton_iterations_per_solution: f64,
    pub stats: Stats,
}

/// One sheet's extent on the map.
#[derive(Debug, Clone, Serialize)]
pub struct SheetOut {
    pub sheet: Option<usize>,
    pub points: usize,
    pub solutions: usize,
}

/// The whole map (the `--json` document without `schema`).
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub problem: String,
    pub fingerprint: String,
    pub axes: [AxisOut; 2],
    pub grid: [usize; 2],
    pub stripes: usize,
    pub seeds: Vec<SeedOut>,
    pub summary: SummaryOut,
    pub points: Vec<PointOut>,
}

fn failure_out(f: &Failure, axes: &[String; 2]) -> FailureOut {
    // Directions are validated when a state file is read; one out of range is still never
    // an index panic here.
    let direction = match f.direction.and_then(|d| DIRECTIONS.get(d)) {
        Some(&(di, dj, _)) => {
            let sign = if di + dj > 0 { "+" } else { "-" };
            format!("{sign}{}", axes[if di != 0 { 0 } else { 1 }])
        }
        None => "seed".into(),
    };
    FailureOut {
        direction,
        boundary: f.boundary.code(),
        detail: f.detail.clone(),
        reached: f.reached,
    }
}

/// The report of a state.
pub fn report(identity: &Identity, state: &State) -> Report {
    let g = &state.grid;
    let names = [g.axes[0].name.clone(), g.axes[1].name.clone()];
    let mut at: BTreeMap<(usize, usize), Vec<usize>> = BTreeMap::new();
    for (k, n) in state.nodes.iter().enumerate() {
        at.entry((n.j, n.i)).or_default().push(k);
    }
    let seed_failure: BTreeMap<(usize, usize), &Failure> = state
        .seeds
        .values()
        .filter_map(|s| match s {
            Seed::Failed { i, j, failure } => Some(((*j, *i), failure)),
            _ => None,
        })
        .collect();
    let per = identity.control_names.len().max(1);
    let mut points = Vec::with_capacity(g.nx * g.ny);
    let mut boundaries: BTreeMap<&'static str, usize> =
        Boundary::ALL.iter().map(|b| (b.code(), 0)).collect();
    let mut max_d: f64 = 0.0;
    let [ca, cb] = g.coordinates();
    let mut sheets: BTreeMap<usize, (usize, usize)> = BTreeMap::new();
    for (j, &vb) in cb.iter().enumerate() {
        for (i, &va) in ca.iter().enumerate() {
            // A point's solutions by sheet (unnamed last), then one-step distance: the same
            // order in every map that holds the point.
            let mut ks: Vec<usize> = at.get(&(j, i)).cloned().unwrap_or_default();
            let order = |k: &usize| {
                let n = &state.nodes[*k];
                (n.sheet.unwrap_or(usize::MAX), n.one_step_distance)
            };
            ks.sort_by(|a, b| {
                let (x, y) = (order(a), order(b));
                x.0.cmp(&y.0).then(x.1.total_cmp(&y.1))
            });
            let mut seen: Vec<usize> = Vec::new();
            for &k in &ks {
                let key = state.nodes[k].sheet.unwrap_or(usize::MAX);
                let e = sheets.entry(key).or_default();
                e.1 += 1;
                if !seen.contains(&key) {
                    seen.push(key);
                    e.0 += 1;
                }
            }
            let ks = ks.as_slice();
            let mut solutions = Vec::with_capacity(ks.len());
            let mut boundary = None;
            for &k in ks {
                let n = &state.nodes[k];
                max_d = max_d.max(n.one_step_distance);
                for f in &n.failures {
                    if boundary.is_some() {
                        break;
                    }
                    let outside = f
                        .direction
                        .and_then(|d| DIRECTIONS.get(d))
                        .and_then(|&(di, dj, _)| g.neighbour(i, j, di, dj));
                    // An edge of this solution's sheet: the neighbour has no solution on it
                    // (other sheets may cover it: each sheet's law ends where it ends).
                    if let Some((ti, tj)) = outside
                        && !at
                            .get(&(tj, ti))
                            .is_some_and(|v| v.iter().any(|&m| state.nodes[m].sheet == n.sheet))
                    {
                        boundary = Some(f);
                    }
                }
                solutions.push(SolutionOut {
                    sheet: n.sheet,
                    controls: n
                        .controls
                        .chunks(per)
                        .map(|c| {
                            identity
                                .control_names
                                .iter()
                                .zip(c)
                                .map(|(name, v)| (name.clone(), Value::from(*v)))
                                .collect()
                        })
                        .collect(),
                    one_step_distance: n.one_step_distance,
                    failures: n.failures.iter().map(|f| failure_out(f, &names)).collect(),
                });
            }
            if boundary.is_none() && ks.is_empty() {
                boundary = seed_failure.get(&(j, i)).copied();
            }
            if let Some(b) = boundary {
                *boundaries.entry(b.boundary.code()).or_default() += 1;
            }
            points.push(PointOut {
                i,
                j,
                value: [va, vb],
                multiple: solutions.len() > 1,
                solutions,
                boundary: boundary.map(|b| b.boundary.code()),
                boundary_detail: boundary.map(|b| b.detail.clone()),
            });
        }
    }
    let solutions = state.nodes.len();
    let mut failed_directions: BTreeMap<&'static str, usize> =
        Boundary::ALL.iter().map(|b| (b.code(), 0)).collect();
    for f in state.nodes.iter().flat_map(|n| &n.failures) {
        *failed_directions.entry(f.boundary.code()).or_default() += 1;
    }
    let summary = SummaryOut {
        failed_directions,
        points: points.len(),
        in_domain: points.iter().filter(|p| !p.solutions.is_empty()).count(),
        solutions,
        multiple: points.iter().filter(|p| p.multiple).count(),
        max_one_step_distance: max_d,
        sheets: sheets
            .into_iter()
            .map(|(k, (points, solutions))| SheetOut {
                sheet: (k != usize::MAX).then_some(k),
                points,
                solutions,
            })
            .collect(),
        boundaries,
        newton_iterations_per_solution: if solutions > 0 {
            state.stats.newton_iterations as f64 / solutions as f64
        } else {
            0.0
        },
        stats: state.stats,
    };
    Report {
        problem: identity.problem.clone(),
        fingerprint: identity.fingerprint.clone(),
        axes: [0, 1].map(|k| AxisOut {
            name: g.axes[k].name.clone(),
            unit: axis_unit(identity, g, k),
            from: g.axes[k].from,
            to: g.axes[k].to,
            points: if k == 0 { g.nx } else { g.ny },
        }),
        grid: [g.nx, g.ny],
        stripes: g.stripes,
        seeds: state
            .seeds
            .iter()
            .map(|(&stripe, s)| match s {
                Seed::Solved { i, j } => SeedOut {
                    stripe,
                    i: *i,
                    j: *j,
                    solved: true,
                    failure: None,
                },
                Seed::Failed { i, j, failure } => SeedOut {
                    stripe,
                    i: *i,
                    j: *j,
                    solved: false,
                    failure: Some(failure_out(failure, &names)),
                },
                Seed::Pending => SeedOut {
                    stripe,
                    i: 0,
                    j: 0,
                    solved: false,
                    failure: None,
                },
            })
            .collect(),
        summary,
        points,
    }
}

/// The SI unit of axis `k`: the one the identity records (declared models), else the
/// SLIP's.
fn axis_unit(identity: &Identity, g: &super::Grid, k: usize) -> String {
    identity
        .axis_units
        .get(k)
        .cloned()
        .unwrap_or_else(|| unit(&g.axes[k].name).to_string())
}

/// What the figure of a map of `identity` on `g` honours, known before it is explored.
pub fn planned_accepts(identity: &Identity, g: &super::Grid) -> Accepts {
    let axis = |k: usize| AxisOut {
        name: g.axes[k].name.clone(),
        unit: axis_unit(identity, g, k),
        from: g.axes[k].from,
        to: g.axes[k].to,
        points: if k == 0 { g.nx } else { g.ny },
    };
    accepts(&[axis(0), axis(1)])
}

fn unit(name: &str) -> &'static str {
    match name {
        "x" | "y" | "z" => "m",
        g if g.starts_with("ground[") => "m",
        "xd" | "yd" => "m/s",
        _ => "",
    }
}

/// A CSV header with its unit, `name [unit]` (bare where it has none).
fn with_unit(name: &str, unit: &str) -> String {
    if unit.is_empty() {
        name.to_string()
    } else {
        format!("{name} [{unit}]")
    }
}

/// The text summary (deterministic: no timings).
pub fn summary_text(r: &Report) -> String {
    let mut s = String::new();
    let axis = |a: &AxisOut| {
        let u = a.unit.as_str();
        let u = if u.is_empty() {
            String::new()
        } else {
            format!(" {u}")
        };
        format!(
            "{} in [{}, {}]{u} ({})",
            a.name,
            a.from,
            a.to,
            points(a.points)
        )
    };
    let _ = writeln!(
        s,
        "domain of problem {} on the slice {} x {}, {} stripe{}",
        r.problem,
        axis(&r.axes[0]),
        axis(&r.axes[1]),
        r.stripes,
        if r.stripes == 1 { "" } else { "s" }
    );
    let m = &r.summary;
    let pct = if m.points > 0 {
        100.0 * m.in_domain as f64 / m.points as f64
    } else {
        0.0
    };
    let _ = writeln!(
        s,
        "  in the domain:           {} of {} ({pct:.1}%)",
        m.in_domain,
        points(m.points)
    );
    let _ = writeln!(
        s,
        "  more than one solution:  {} ({} in all)",
        points(m.multiple),
        plural(m.solutions, "solution")
    );
    let _ = writeln!(
        s,
        "  one-step distance:       up to {:.4e}",
        m.max_one_step_distance
    );
    let sh: Vec<String> = m
        .sheets
        .iter()
        .map(|x| {
            let name = match x.sheet {
                Some(1) => "1 (the reference's)".to_string(),
                Some(k) => k.to_string(),
                None => "unnamed".to_string(),
            };
            format!("{name} {}", points(x.points))
        })
        .collect();
    if !sh.is_empty() {
        let _ = writeln!(s, "  points by sheet:         {}", sh.join(", "));
    }
    let b: Vec<String> = m
        .boundaries
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    let _ = writeln!(s, "  edge points by class:    {}", b.join(", "));
    let f: Vec<String> = m
        .failed_directions
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    let _ = writeln!(s, "  failed directions:       {}", f.join(", "));
    for sd in &r.seeds {
        match &sd.failure {
            None if sd.solved => {
                let _ = writeln!(s, "  stripe {} seeded at ({}, {})", sd.stripe, sd.i, sd.j);
            }
            Some(f) => {
                let _ = writeln!(
                    s,
                    "  stripe {} not seeded: the continuation from the reference to ({}, {}) stopped: {} ({})",
                    sd.stripe, sd.i, sd.j, f.boundary, f.detail
                );
            }
            None => {
                let _ = writeln!(s, "  stripe {} pending", sd.stripe);
            }
        }
    }
    let st = &m.stats;
    let _ = writeln!(
        s,
        "  work: {} continuations, {} neighbour steps joined by the predictor, {} Newton iterations ({:.2} per solution), {} linearisations and {} residuals, {} levels",
        st.continuations,
        st.joined,
        st.newton_iterations,
        m.newton_iterations_per_solution,
        st.evaluations,
        st.residuals,
        st.levels
    );
    if st.searched > 0 {
        let _ = writeln!(
            s,
            "  global search: {} lattice points, {} solutions added ({} evaluations)",
            st.searched, st.search_found, st.search_evaluations
        );
    }
    s
}

/// The CSV table: one row per solution, one row with empty solution fields per point outside.
pub fn csv_bytes(
    r: &Report,
    control_names: &[String],
    control_units: &[String],
    steps: usize,
) -> Result<Vec<u8>, DomainError> {
    let err = |e: csv::Error| DomainError::State(format!("csv: {e}"));
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut head = vec![
        "i".to_string(),
        "j".into(),
        with_unit(&r.axes[0].name, &r.axes[0].unit),
        with_unit(&r.axes[1].name, &r.axes[1].unit),
        "solution".into(),
        "solutions".into(),
        "sheet".into(),
        "one_step_distance".into(),
    ];
    for k in 0..steps {
        head.extend(control_names.iter().enumerate().map(|(c, n)| {
            let u = match (control_units.get(c), n.as_str()) {
                (Some(u), _) => u.as_str(),
                (None, "theta" | "phi") => "rad",
                (None, "kc" | "kd") => "N/m",
                _ => "",
            };
            with_unit(&format!("{n}{k}"), u)
        }));
    }
    head.extend(["boundary".to_string(), "boundary_detail".into()]);
    w.write_record(&head).map_err(err)?;
    let width = steps * control_names.len();
    for p in &r.points {
        let base = [
            p.i.to_string(),
            p.j.to_string(),
            format!("{:?}", p.value[0]),
            format!("{:?}", p.value[1]),
        ];
        let tail = [
            p.boundary.unwrap_or("").to_string(),
            p.boundary_detail.clone().unwrap_or_default(),
        ];
        if p.solutions.is_empty() {
            let mut row: Vec<String> = base.to_vec();
            row.extend(["".into(), "0".into(), "".into(), "".into()]);
            row.extend(std::iter::repeat_n(String::new(), width));
            row.extend(tail.iter().cloned());
            w.write_record(&row).map_err(err)?;
        }
        for (k, s) in p.solutions.iter().enumerate() {
            let mut row: Vec<String> = base.to_vec();
            row.extend([
                k.to_string(),
                p.solutions.len().to_string(),
                s.sheet.map(|k| k.to_string()).unwrap_or_default(),
                format!("{:?}", s.one_step_distance),
            ]);
            let mut vals: Vec<String> = s
                .controls
                .iter()
                .flat_map(|c| c.values().map(|v| v.to_string()))
                .collect();
            vals.resize(width, String::new());
            row.extend(vals);
            row.extend(tail.iter().cloned());
            w.write_record(&row).map_err(err)?;
        }
    }
    w.into_inner()
        .map_err(|e| DomainError::State(format!("csv: {e}")))
}

/// The JSON document (`schema: 1`): the report's fields, then the `--set` overrides the map
/// was made with where there are any. Serialized straight from the report: through a
/// `serde_json::Value` tree first, a 201×201 map's document took a tenth of the map's time.
#[derive(Serialize)]
pub struct Document<'a> {
    schema: u32,
    #[serde(flatten)]
    report: &'a Report,
    #[serde(skip_serializing_if = "Option::is_none")]
    overrides: Option<Value>,
}

/// The JSON document of a report.
pub fn document(r: &Report, overrides: Option<Value>) -> Document<'_> {
    Document {
        schema: 1,
        report: r,
        overrides,
    }
}

/// The JSON document as pretty-printed text.
pub fn json_text(doc: &Document) -> String {
    // Serializing cannot fail: every map key is a string (non-finite numbers become null).
    serde_json::to_string_pretty(doc).unwrap_or_default()
}

/// Green by one-step distance on the scale `(lo, hi)`: brightest at `lo` (at 0: one-step
/// correction), darkest at `hi` and beyond.
pub fn green(d: f64, (lo, hi): (f64, f64)) -> RGBColor {
    let t = if hi > lo {
        ((d - lo) / (hi - lo)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let lerp = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
    RGBColor(lerp(70.0, 0.0), lerp(255.0, 55.0), lerp(70.0, 0.0))
}

/// The colour bar of the one-step distance on `scale`, in `area`, its text at `fonts`.
pub fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scale: (f64, f64),
    fonts: crate::plot::style::Fonts,
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let (lo, hi) = scale;
    // Two significant decimals of the span (20 → "20.0", 1 → "1.00").
    let decimals = (2.0 - (hi - lo).log10().floor()).clamp(0.0, 6.0) as usize;
    let mut cb = ChartBuilder::on(area)
        .margin_top(fonts.area(48) + fonts.px(13.0).round() as u32)
        .margin_bottom(fonts.area(62))
        .margin_left(8)
        .margin_right(8)
        .y_label_area_size(fonts.area(62))
        .caption("one-step distance", (FAMILY, fonts.px(13.0)))
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(e)?;
    // The distance is ‖x_1 − x*_1‖ over the section's coordinates in SI units (m and m/s
    // mixed, as in the paper).
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(6)
        .y_desc("‖x₁ − x*₁‖, SI units")
        .y_label_formatter(&|v| format!("{v:.decimals$}"))
        .label_style((FAMILY, fonts.px(12.0)))
        .axis_desc_style((FAMILY, fonts.px(12.0)))
        .draw()
        .map_err(e)?;
    let n = 120;
    cb.draw_series((0..n).map(|k| {
        let a = lo + (hi - lo) * k as f64 / n as f64;
        let b = lo + (hi - lo) * (k + 1) as f64 / n as f64;
        Rectangle::new([(0.0, a), (1.0, b)], green(a, scale).filled())
    }))
    .map_err(e)?;
    Ok(())
}

/// Whether two axes can be drawn at equal scale: only in one unit.
pub fn equal_units(a: (&str, &str), b: (&str, &str)) -> Result<(), String> {
    if a.1 == b.1 {
        Ok(())
    } else {
        let unit = |u: &str| {
            if u.is_empty() {
                "no unit".to_string()
            } else {
                u.to_string()
            }
        };
        Err(format!(
            "Δ{} is in {}, Δ{} in {}",
            a.0,
            unit(a.1),
            b.0,
            unit(b.1)
        ))
    }
}

/// Ranges `x`, `y` widened about their middles so that one unit is as many pixels across as
/// up on a plotting area of `(w, h)` pixels; a range in `fixed` is kept.
pub fn equal_scale(
    x: (f64, f64),
    y: (f64, f64),
    (w, h): (f64, f64),
    fixed: (bool, bool),
) -> ((f64, f64), (f64, f64)) {
    let per_px = ((x.1 - x.0) / w).max((y.1 - y.0) / h);
    if !(per_px > 0.0 && per_px.is_finite()) {
        return (x, y);
    }
    let widen = |r: (f64, f64), px: f64, keep: bool| {
        if keep {
            r
        } else {
            let mid = 0.5 * (r.0 + r.1);
            (mid - 0.5 * per_px * px, mid + 0.5 * per_px * px)
        }
    };
    (widen(x, w, fixed.0), widen(y, h, fixed.1))
}

/// Figure size in pixels.
pub const FIGURE: (u32, u32) = (860, 700);

/// The sheets a figure draws: `None` every one, else those listed (`None` in the list: the
/// unnamed).
pub type Sheets<'a> = Option<&'a [Option<usize>]>;

/// The bitmap of Figs. 7 and 9 for [`crate::plot::render`]: the report's points on the
/// sheets listed.
pub struct Figure<'a> {
    pub report: &'a Report,
    pub sheets: Sheets<'a>,
}

impl crate::plot::Drawing for Figure<'_> {
    fn size(&self, _: &Style) -> (u32, u32) {
        FIGURE
    }
    fn accepts(&self) -> Accepts {
        accepts(&self.report.axes)
    }
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        style: &Style,
    ) -> Result<(), String> {
        draw(root, self.report, self.sheets, style)
    }
}

/// What a map's figure honours: its two axes by name, equal scale where they share a unit,
/// a colour range.
pub fn accepts(axes: &[AxisOut; 2]) -> Accepts {
    let [a, b] = axes;
    Accepts {
        axes: vec![a.name.clone(), b.name.clone()],
        equal: equal_units((&a.name, &a.unit), (&b.name, &b.unit)),
        colour: true,
    }
}

/// The default tick labels' size of a map.
const TICK: f64 = 14.0;

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    r: &Report,
    sheets: Sheets,
    style: &Style,
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let f = style.fonts(TICK);
    root.fill(&WHITE).map_err(e)?;
    let (main, bar) = root.split_horizontally(FIGURE.0 - f.area(140));
    let [ax, ay] = &r.axes;
    let half = |a: &AxisOut| {
        if a.points > 1 {
            0.5 * (a.to - a.from) / (a.points - 1) as f64
        } else {
            0.5e-3_f64.max(a.from.abs() * 1e-3)
        }
    };
    let (hx, hy) = (half(ax), half(ay));
    let label = |a: &AxisOut| {
        let u = a.unit.as_str();
        if u.is_empty() {
            format!("Δ{}", a.name)
        } else {
            format!("Δ{} [{u}]", a.name)
        }
    };
    let drawn = match sheets {
        None => String::new(),
        Some(k) => {
            let names: Vec<String> = k
                .iter()
                .map(|s| s.map_or("unnamed".into(), |n| n.to_string()))
                .collect();
            format!("; sheets {}", names.join(", "))
        }
    };
    let (margin, x_labels, y_labels) = (14, f.area(48), f.area(70));
    let title = format!(
        "domain of the deadbeat control law {} (\u{d7} the reference{drawn})",
        r.problem,
    );
    let caption = f.title(20.0, &title, main.dim_in_pixel().0);
    let mut xr = style.range_or(&ax.name, (ax.from - hx, ax.to + hx));
    let mut yr = style.range_or(&ay.name, (ay.from - hy, ay.to + hy));
    if style.equal(Aspect::Auto) {
        let (w, h) = main.dim_in_pixel();
        let plot = (
            f64::from(w.saturating_sub(2 * margin + y_labels).max(1)),
            f64::from(h.saturating_sub(2 * margin + x_labels).max(1)) - 1.5 * caption,
        );
        let fixed = (
            style.range(&ax.name).is_some(),
            style.range(&ay.name).is_some(),
        );
        (xr, yr) = equal_scale(xr, yr, plot, fixed);
    }
    let mut chart = ChartBuilder::on(&main)
        // The cross is named in the caption: a label in the plot would cover the data (the
        // tongue of Fig. 7 runs through the reference).
        .caption(title, (FAMILY, caption))
        .margin(margin)
        .x_label_area_size(x_labels)
        .y_label_area_size(y_labels)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(e)?;
    // Enough decimals for the span, and no "-0.0".
    let decimals = |r: (f64, f64)| {
        let span = (r.1 - r.0).abs().max(1e-9);
        (1.0 - span.log10().floor()).clamp(0.0, 8.0) as usize
    };
    let (dx, dy) = (decimals(xr), decimals(yr));
    let tick = |v: f64, d: usize| {
        let s = format!("{v:.d$}");
        if s.trim_start_matches('-')
            .chars()
            .all(|c| c == '0' || c == '.')
        {
            s.trim_start_matches('-').to_string()
        } else {
            s
        }
    };
    let fx = |v: &f64| tick(*v, dx);
    let fy = |v: &f64| tick(*v, dy);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .x_desc(label(ax))
        .y_desc(label(ay))
        .label_style((FAMILY, f.px(14.0)))
        .axis_desc_style((FAMILY, f.px(16.0)))
        .draw()
        .map_err(e)?;
    // The sheets drawn (every one by default; Fig. 7 is the tongue and the annulus, sheets 1
    // and 3 of E1), green by one-step distance on the scale of those drawn.
    let greens = |s: &&SolutionOut| sheets.is_none_or(|k| k.contains(&s.sheet));
    let max = r
        .points
        .iter()
        .flat_map(|p| p.solutions.iter().filter(greens))
        .map(|s| s.one_step_distance)
        .fold(0.0, f64::max);
    let scale = style.colours(max);
    // Cells that lie wholly outside the ranges asked for are not drawn (plotters would draw
    // them over the axes); those across an edge are cut to it.
    let clip = |(a0, a1): (f64, f64), (r0, r1): (f64, f64)| {
        let (lo, hi) = (a0.max(r0), a1.min(r1));
        (lo < hi).then_some((lo, hi))
    };
    chart
        .draw_series(r.points.iter().filter_map(|p| {
            // Where several solutions exist, the one closest to one-step correction is shown
            // (the bright tongue over the dark annulus of Fig. 7).
            let nearest = |it: &mut dyn Iterator<Item = &SolutionOut>| {
                it.map(|s| s.one_step_distance)
                    .min_by(|a, b| a.total_cmp(b))
            };
            let d = nearest(&mut p.solutions.iter().filter(greens))?;
            let [a, b] = p.value;
            let (a0, a1) = clip((a - hx, a + hx), xr)?;
            let (b0, b1) = clip((b - hy, b + hy), yr)?;
            Some(Rectangle::new(
                [(a0, b0), (a1, b1)],
                green(d, scale).filled(),
            ))
        }))
        .map_err(e)?;
    let inside = |v: f64, r: (f64, f64)| r.0 <= v && v <= r.1;
    if inside(0.0, xr) && inside(0.0, yr) {
        chart
            .draw_series([Cross::new((0.0, 0.0), 7, BLACK.stroke_width(2))])
            .map_err(e)?;
    }
    colour_bar(&bar, scale, f)
}

/// `n point(s)`.
fn points(n: usize) -> String {
    plural(n, "point")
}

fn plural(n: usize, what: &str) -> String {
    if n == 1 {
        format!("1 {what}")
    } else {
        format!("{n} {what}s")
    }
}
