//! Renderings of a synergy search: the ranked text table, the CSV rows, and the figure of
//! the best candidates' domain bitmaps as small multiples, each titled with its synergies.
//!
//! Owns layout only: every number comes from the [`Report`]. It must not compute a measure.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Candidate, Report};
use crate::domain::output::{colour_bar, equal_scale, equal_units, green};
use crate::plot::{Accepts, Aspect, FAMILY, Style};

fn yes(b: bool) -> &'static str {
    if b { "yes" } else { "no" }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".into(), |x| format!("{x:.digits$}"))
}

/// A verification verdict: `✓` agrees with the decision, `✗` disagrees, `-` not run.
fn check_mark(v: &Option<super::properties::Verified>) -> &'static str {
    match v {
        Some(v) if v.agrees => "✓",
        Some(_) => "✗",
        None => "-",
    }
}

/// Conditions as `123` with a failed one shown as `-` (e.g. `12-`).
fn conditions(c: &Candidate) -> String {
    if c.conditions.is_empty() {
        return "---".into();
    }
    c.conditions
        .iter()
        .map(|r| {
            if r.holds {
                char::from(b'0' + r.number)
            } else {
                '-'
            }
        })
        .collect()
}

/// The law's correction steps, general/sagittal (`2/1` for G), `-` without a law.
fn steps(p: &super::properties::Properties) -> String {
    let s = |v: Option<usize>| v.map_or_else(|| "-".to_string(), |k| k.to_string());
    match (p.correction_steps, p.sagittal_correction_steps) {
        (None, None) => "-".into(),
        (a, b) => format!("{}/{}", s(a), s(b)),
    }
}

/// The ranked table, `top` rows (all with `None`).
pub fn table(r: &Report, top: Option<usize>) -> String {
    let mut s = format!(
        "synergy search of problem {}: {} candidates (choose {} of {} equations), {} pass all three conditions; ranked by {}\n",
        r.problem,
        r.count,
        r.choose,
        r.pool.len(),
        r.conditions_hold,
        super::RankBy::ALL
            .iter()
            .find(|(b, _)| *b == r.rank_by)
            .map_or("domain", |(_, n)| *n)
    );
    s.push_str(&format!(
        "{:>4} {:>4}  {:<48} {:>4} {:>6} {:>6} {:>6} {:>5} {:>8} {:>6} {:>6} {:>8} {:>6} {:>6}\n",
        "rank",
        "#",
        "synergies",
        "IFT",
        "expr",
        "greedy",
        "energy",
        "steps",
        "domain",
        "other",
        "multi",
        "max d1",
        "newton",
        "robust"
    ));
    let rows = top.unwrap_or(r.candidates.len()).min(r.candidates.len());
    for c in &r.candidates[..rows] {
        let p = &c.properties;
        s.push_str(&format!(
            "{:>4} {:>4}  {:<48} {:>4} {:>4} {} {:>4} {} {:>4} {} {:>5} {:>8} {:>6} {:>6} {:>8} {:>6} {:>6}\n",
            c.rank,
            c.index,
            c.synergies.join(", "),
            conditions(c),
            yes(c.one_step_expressible),
            check_mark(&p.expressible_check),
            yes(c.greedy),
            check_mark(&p.greedy_check),
            c.energy_first_step.map_or("n/a", yes),
            check_mark(&p.energy_check),
            steps(p),
            if c.domain_mapped {
                format!("{:.4}", c.domain_fraction)
            } else {
                "-".into()
            },
            if c.domain_mapped {
                format!("{:.3}", c.other_sheets_fraction)
            } else {
                "-".into()
            },
            if c.domain_mapped {
                c.multiple.to_string()
            } else {
                "-".into()
            },
            opt(c.max_one_step_distance, 4),
            opt(c.newton_median, 1),
            opt(c.robustness, 3),
        ));
        if let Some(e) = &c.error {
            s.push_str(&format!("{:>11}{e}\n", ""));
        } else if let Some(b) = &c.failing_block {
            s.push_str(&format!("{:>11}condition 3: {b}\n", ""));
        } else if let Some(f) = c.conditions.iter().find(|x| !x.holds) {
            s.push_str(&format!("{:>11}{}\n", "", f.message));
        }
    }
    if rows < r.candidates.len() {
        s.push_str(&format!(
            "… {} more (--top {})\n",
            r.candidates.len() - rows,
            r.candidates.len()
        ));
    }
    s.push_str(
        "IFT: the conditions that hold (- fails); expr/greedy/energy: decided, then ✓ verified on the law (✗ not confirmed, - no law); \
         steps: the law's correction steps, general/sagittal; domain: fraction of the slice; max d1: largest one-step distance; newton: median iterations\n",
    );
    if r.candidates.iter().any(|c| c.energy_first_step.is_none()) {
        s.push_str(
            "energy n/a: the energy property is the SLIP's (kc[j] = kd[j] after the first step); a declared model has no such statement\n",
        );
    }
    s
}

/// The `--json` document: `"schema": 1`, then the report with the best `top` candidates and
/// without the bitmaps (those go to shard files and figures).
pub fn document(r: &Report, top: Option<usize>) -> serde_json::Value {
    let mut shown = r.clone();
    if let Some(t) = top {
        shown.candidates.truncate(t);
    }
    for c in &mut shown.candidates {
        c.bitmap = None;
    }
    let mut doc = serde_json::Map::new();
    doc.insert("schema".into(), serde_json::json!(1));
    if let Ok(serde_json::Value::Object(fields)) = serde_json::to_value(&shown) {
        doc.extend(fields);
    }
    serde_json::Value::Object(doc)
}

/// CSV of the ranked candidates, `top` rows.
pub fn csv_bytes(r: &Report, top: Option<usize>) -> Result<Vec<u8>, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "rank",
        "index",
        "synergies",
        "conditions_hold",
        "condition_1",
        "condition_2",
        "condition_3",
        "failing_block",
        "one_step_expressible",
        "expressible_verified",
        "greedy",
        "greedy_verified",
        "energy_first_step",
        "energy_verified",
        "least_horizon",
        "correction_steps",
        "sagittal_correction_steps",
        "domain_fraction",
        "other_sheets_fraction",
        "domain_area",
        "multiple",
        "max_one_step_distance",
        "newton_median",
        "robustness",
    ])?;
    let rows = top.unwrap_or(r.candidates.len()).min(r.candidates.len());
    let o = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
    let v = |x: &Option<super::properties::Verified>| {
        x.as_ref().map(|x| x.agrees.to_string()).unwrap_or_default()
    };
    for c in &r.candidates[..rows] {
        let cond = |n: u8| {
            c.conditions
                .iter()
                .find(|x| x.number == n)
                .map(|x| x.holds.to_string())
                .unwrap_or_default()
        };
        let p = &c.properties;
        w.write_record([
            c.rank.to_string(),
            c.index.to_string(),
            c.synergies.join("; "),
            c.conditions_hold.to_string(),
            cond(1),
            cond(2),
            cond(3),
            c.failing_block.clone().unwrap_or_default(),
            c.one_step_expressible.to_string(),
            v(&p.expressible_check),
            c.greedy.to_string(),
            v(&p.greedy_check),
            c.energy_first_step
                .map(|b| b.to_string())
                .unwrap_or_default(),
            v(&p.energy_check),
            c.least_horizon.map(|h| h.to_string()).unwrap_or_default(),
            p.correction_steps
                .map(|h| h.to_string())
                .unwrap_or_default(),
            p.sagittal_correction_steps
                .map(|h| h.to_string())
                .unwrap_or_default(),
            c.domain_fraction.to_string(),
            c.other_sheets_fraction.to_string(),
            c.domain_area.to_string(),
            c.multiple.to_string(),
            o(c.max_one_step_distance),
            o(c.newton_median),
            o(c.robustness),
        ])?;
    }
    w.into_inner().map_err(|e| csv::Error::from(e.into_error()))
}

/// Panels per row of the figure, and a panel's size in pixels.
const COLUMNS: usize = 3;
const PANEL: (u32, u32) = (340, 330);

/// The small multiples of the best `n` candidates, for [`crate::plot::render`].
pub struct Multiples<'a> {
    shown: Vec<&'a Candidate>,
}

impl<'a> Multiples<'a> {
    pub fn new(r: &'a Report, n: usize) -> Multiples<'a> {
        Multiples { shown: best(r, n) }
    }
}

impl crate::plot::Drawing for Multiples<'_> {
    fn size(&self, style: &Style) -> (u32, u32) {
        size(self.shown.len(), style)
    }
    fn accepts(&self) -> Accepts {
        let (names, units) = match self.shown.iter().find_map(|c| c.bitmap.as_ref()) {
            Some(b) => ([b.axes[0].0.clone(), b.axes[1].0.clone()], b.units.clone()),
            None => Default::default(),
        };
        Accepts {
            equal: equal_units((&names[0], &units[0]), (&names[1], &units[1])),
            axes: names.into_iter().filter(|n| !n.is_empty()).collect(),
            colour: true,
        }
    }
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        style: &Style,
    ) -> Result<(), String> {
        draw(root, &self.shown, style)
    }
}

/// The default tick labels' size of a panel.
const TICK: f64 = 10.0;

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    shown: &[&Candidate],
    style: &Style,
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let f = style.fonts(TICK);
    root.fill(&WHITE).map_err(e)?;
    let (w, _) = root.dim_in_pixel();
    let (grid, bar) = root.split_horizontally(w - f.area(BAR));
    let rows = shown.len().div_ceil(COLUMNS).max(1);
    let panels = grid.split_evenly((rows, COLUMNS));
    // One colour scale for all panels, so that their greens compare.
    let max = shown
        .iter()
        .filter_map(|c| c.max_one_step_distance)
        .fold(0.0f64, f64::max);
    let scale = style.colours(max);
    for (c, area) in shown.iter().zip(panels.iter()) {
        let Some(b) = &c.bitmap else { continue };
        let [(na, a0, a1), (nb, b0, b1)] = &b.axes;
        let half = |from: f64, to: f64, n: usize| {
            if n > 1 {
                0.5 * (to - from) / (n - 1) as f64
            } else {
                1e-3
            }
        };
        let (hx, hy) = (half(*a0, *a1, b.nx), half(*b0, *b1, b.ny));
        let mut title = c.synergies.join(", ");
        if title.chars().count() > 56 {
            title = title.chars().take(55).collect::<String>() + "…";
        }
        let (margin, x_labels, y_labels) = (6, f.area(28), f.area(40));
        let caption = f.title(12.0, &format!("#{} {title}", c.rank), area.dim_in_pixel().0);
        let mut xr = style.range_or(na, (a0 - hx, a1 + hx));
        let mut yr = style.range_or(nb, (b0 - hy, b1 + hy));
        if style.equal(Aspect::Auto) {
            let (pw, ph) = area.dim_in_pixel();
            let plot = (
                f64::from(pw.saturating_sub(2 * margin + y_labels).max(1)),
                f64::from(ph.saturating_sub(2 * margin + x_labels).max(1)) - 1.5 * caption,
            );
            let fixed = (style.range(na).is_some(), style.range(nb).is_some());
            (xr, yr) = equal_scale(xr, yr, plot, fixed);
        }
        let mut chart = ChartBuilder::on(area)
            .caption(format!("#{} {title}", c.rank), (FAMILY, caption))
            .margin(margin)
            .x_label_area_size(x_labels)
            .y_label_area_size(y_labels)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(e)?;
        let label = |name: &str, unit: &str| {
            if unit.is_empty() {
                format!("Δ{name}")
            } else {
                format!("Δ{name} [{unit}]")
            }
        };
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(5)
            .y_labels(5)
            .x_desc(label(na, &b.units[0]))
            .y_desc(label(nb, &b.units[1]))
            .label_style((FAMILY, f.px(10.0)))
            .axis_desc_style((FAMILY, f.px(11.0)))
            .draw()
            .map_err(e)?;
        let step = |from: f64, to: f64, n: usize, k: usize| {
            if n > 1 {
                from + (to - from) * k as f64 / (n - 1) as f64
            } else {
                0.5 * (from + to)
            }
        };
        // Cells wholly outside the ranges are not drawn; those across an edge are cut to it.
        let clip = |(c0, c1): (f64, f64), (r0, r1): (f64, f64)| {
            let (lo, hi) = (c0.max(r0), c1.min(r1));
            (lo < hi).then_some((lo, hi))
        };
        chart
            .draw_series(b.distances.iter().enumerate().filter_map(|(k, d)| {
                let d = (*d)?;
                let (i, j) = (k % b.nx.max(1), k / b.nx.max(1));
                let (x, y) = (step(*a0, *a1, b.nx, i), step(*b0, *b1, b.ny, j));
                let (x0, x1) = clip((x - hx, x + hx), xr)?;
                let (y0, y1) = clip((y - hy, y + hy), yr)?;
                Some(Rectangle::new(
                    [(x0, y0), (x1, y1)],
                    green(d, scale).filled(),
                ))
            }))
            .map_err(e)?;
    }
    colour_bar(&bar, scale, style.fonts(12.0))
}

/// The best `n` candidates that have a domain bitmap, in rank order.
fn best(r: &Report, n: usize) -> Vec<&Candidate> {
    r.candidates
        .iter()
        .filter(|c| c.bitmap.is_some())
        .take(n)
        .collect()
}

/// The colour bar's width beside the panels.
const BAR: u32 = 130;

fn size(k: usize, style: &Style) -> (u32, u32) {
    let rows = k.div_ceil(COLUMNS).max(1) as u32;
    let f = style.fonts(TICK);
    (PANEL.0 * COLUMNS as u32 + f.area(BAR), PANEL.1 * rows)
}

/// The prefix of a shard file's checksum, as domain state files write theirs.
const CRC: &str = "crc32:";

/// The CRC-32 of a shard document's pretty JSON with an empty `checksum`.
fn shard_checksum(doc: &mut serde_json::Map<String, serde_json::Value>) -> String {
    doc.insert("checksum".into(), serde_json::json!(""));
    // Serializing a `Value` cannot fail: every map key is a string.
    let text = serde_json::to_string_pretty(doc).unwrap_or_default();
    format!("{CRC}{:08x}", crc32fast::hash(text.as_bytes()))
}

/// A shard file's bytes: the report's whole document (with `shard` and every candidate's
/// bitmap) and a `checksum` of it, so that an edited or damaged shard is refused by
/// [`shard_from_bytes`] instead of merged.
pub fn shard_bytes(r: &Report) -> Vec<u8> {
    let mut doc = match crate::report::document(r) {
        serde_json::Value::Object(m) => m,
        _ => serde_json::Map::new(),
    };
    let sum = shard_checksum(&mut doc);
    doc.insert("checksum".into(), serde_json::json!(sum));
    let mut text = serde_json::to_string_pretty(&doc).unwrap_or_default();
    text.push('\n');
    text.into_bytes()
}

/// Read a shard file written by [`shard_bytes`]: its checksum must match its content.
pub fn shard_from_bytes(bytes: &[u8]) -> Result<Report, String> {
    let v: serde_json::Value = serde_json::from_slice(bytes)
        .map_err(|e| format!("not a shard file of `slipc synergies --shard` ({e})"))?;
    let serde_json::Value::Object(mut doc) = v else {
        return Err("not a shard file of `slipc synergies --shard` (not a JSON object)".into());
    };
    let stored = match doc.get("checksum").and_then(|c| c.as_str()) {
        Some(s) if s.starts_with(CRC) => s.to_string(),
        _ => {
            return Err(
                "no checksum: the file is damaged or was not written by `slipc synergies --shard`"
                    .into(),
            );
        }
    };
    let expected = shard_checksum(&mut doc);
    if expected != stored {
        return Err(format!(
            "the content does not match its checksum ({stored} stored, {expected} computed): the file is damaged or was edited; run the shard again"
        ));
    }
    doc.remove("checksum");
    serde_json::from_value(serde_json::Value::Object(doc))
        .map_err(|e| format!("not a shard file of `slipc synergies --shard` ({e})"))
}
