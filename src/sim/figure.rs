//! Trajectory figures in the layout of paper Figs. 5, 8 and 9: the body path seen from above
//! (upper panel) and from the side (lower panel), flight in blue and stance in red, apexes as
//! circles, feet as asterisks, the reference dashed.
//!
//! Owns the drawing of a run. Samples come from [`super::trajectory::dense_records`] (the
//! model's own integrator at a finer accuracy), flight from the analytic parabola of the
//! [`StepRecord`]. It must not solve or decide anything about the run; its bytes come from
//! [`crate::plot::render`] and the commands layer writes them.

use plotters::coord::Shift;
use plotters::prelude::*;
use thiserror::Error;

use super::trajectory::FLIGHT_SAMPLES;
use super::{Run, Simulator};
use crate::model::{DomainError, StepRecord};
use crate::plot::{self, FAMILY, FLIGHT, REFERENCE, STANCE};

/// Figure size in pixels (PNG) or user units (SVG).
pub const SIZE: (u32, u32) = (1000, 800);

/// Why a figure could not be made.
#[derive(Debug, Error)]
pub enum FigureError {
    #[error("re-sampling a step for the figure left the domain: {0}")]
    Domain(#[from] DomainError),
    #[error("drawing the figure failed: {0}")]
    Draw(String),
}

/// Dense samples of a sequence of steps, in inertial coordinates `(x, y, z)`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trajectory {
    pub flight: Vec<Vec<[f64; 3]>>,
    pub stance: Vec<Vec<[f64; 3]>>,
    pub apexes: Vec<[f64; 3]>,
    pub feet: Vec<[f64; 2]>,
}

impl Trajectory {
    /// Add one step: its start apex, descent, stance, ascent and end apex.
    fn push(&mut self, r: &StepRecord, gravity: f64) {
        let arc = |t0: f64, t1: f64| -> Vec<[f64; 3]> {
            (0..=FLIGHT_SAMPLES)
                .filter_map(|i| {
                    let t = t0 + (t1 - t0) * i as f64 / FLIGHT_SAMPLES as f64;
                    r.flight_at(t, gravity).map(|s| s.pos)
                })
                .collect()
        };
        let a = [r.initial.x, r.initial.y, r.initial.z];
        // The previous step's end apex, unless a disturbance moved the body off it (the
        // dense re-sample itself differs from the run's apex by the integrator's error).
        let near = |p: &[f64; 3]| p.iter().zip(a).all(|(u, v)| (u - v).abs() < 1e-7);
        if !self.apexes.last().is_some_and(near) {
            self.apexes.push(a);
        }
        self.flight.push(arc(0.0, r.touchdown.t));
        let mut stance = vec![r.touchdown.pos];
        stance.extend(r.stance.iter().map(|s| s.pos));
        stance.push(r.liftoff.pos);
        self.stance.push(stance);
        self.flight.push(arc(r.liftoff.t, r.apex_time));
        self.apexes.push([r.apex.x, r.apex.y, r.apex.z]);
        self.feet.push(r.foot);
    }

    fn points(&self) -> impl Iterator<Item = [f64; 3]> + '_ {
        self.flight
            .iter()
            .chain(&self.stance)
            .flatten()
            .copied()
            .chain(self.apexes.iter().copied())
            .chain(self.feet.iter().map(|f| [f[0], f[1], 0.0]))
    }
}

/// A trajectory figure: the run, the reference gait over the same steps, the target apexes.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    pub title: String,
    pub run: Trajectory,
    pub reference: Trajectory,
    /// The apexes the controller aims at (maneuvers shift them off the gait).
    pub targets: Vec<[f64; 3]>,
}

/// Pixel counts of a drawn figure, for tests and sanity checks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FigureStats {
    pub width: u32,
    pub height: u32,
    /// Pixels in the flight, stance and reference colours.
    pub flight: usize,
    pub stance: usize,
    pub reference: usize,
    /// Pixels that are not white.
    pub ink: usize,
}

impl plot::Drawing for Figure {
    fn size(&self) -> (u32, u32) {
        SIZE
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        self.draw_figure(root)
    }
}

impl Figure {
    /// Dense samples of `run` and of the reference gait for as many steps.
    pub fn of_run(sim: &Simulator, run: &Run, title: &str) -> Result<Figure, FigureError> {
        let map = sim.map();
        let dense = super::trajectory::dense_slip(&map.slip);
        let g = map.slip.params.gravity();
        let mut traj = Trajectory::default();
        for rec in &super::trajectory::dense_records(sim, run)? {
            traj.push(rec, g);
        }
        let mut reference = Trajectory::default();
        let k = run.steps.len().max(1);
        let (xs, us) = map.gait.reference(&dense, k)?;
        for rec in dense.records(&xs[0], &us)? {
            reference.push(&rec, g);
        }
        let targets = sim
            .references()
            .iter()
            .take(k + 1)
            .map(|a| [a.x, a.y, a.z])
            .collect();
        Ok(Figure {
            title: title.to_string(),
            run: traj,
            reference,
            targets,
        })
    }

    /// The colours' pixel counts of the figure drawn as PNG (what tests and the CLI's
    /// `wrote` line check: a figure with no flight or stance pixels shows nothing).
    pub fn stats(&self) -> Result<FigureStats, String> {
        let rgb = plot::pixels(self)?;
        Ok(stats(&rgb, SIZE.0, SIZE.1))
    }

    fn draw_figure<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(&self.title, (FAMILY, 22)).map_err(err)?;
        let (upper, lower) = root.split_vertically(SIZE.1 as f64 * 0.47);
        // The axis of travel goes across both panels: x for running, y for a sideways
        // maneuver in place (Fig. 5).
        let (lo, hi) = extent(self.all(), |p| p[0]);
        let (lo_y, hi_y) = extent(self.all(), |p| p[1]);
        let along_x = hi - lo >= hi_y - lo_y;
        let (h, v) = if along_x { (0, 1) } else { (1, 0) };
        let names = ["x [m]", "y [m]", "z [m]"];
        self.panel(&upper, h, v, names[h], names[v]).map_err(err)?;
        self.panel(&lower, h, 2, names[h], names[2]).map_err(err)?;
        Ok(())
    }

    fn all(&self) -> impl Iterator<Item = [f64; 3]> + '_ {
        self.run
            .points()
            .chain(self.reference.points())
            .chain(self.targets.iter().copied())
    }

    /// One panel: coordinate `h` across, `v` up.
    fn panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        h: usize,
        v: usize,
        h_name: &str,
        v_name: &str,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let xr = padded(extent(self.all(), |p| p[h]));
        let yr = if v == 2 {
            let (_, top) = extent(self.all(), |p| p[2]);
            (0.0, top * 1.08)
        } else {
            padded(extent(self.all(), |p| p[v]))
        };
        let (w, ht) = area.dim_in_pixel();
        let plot = (
            f64::from(w.saturating_sub(2 * MARGIN + Y_LABELS).max(1)),
            f64::from(ht.saturating_sub(2 * MARGIN + X_LABELS).max(1)),
        );
        let (xr, yr) = equal_scale(xr, yr, plot, v == 2);
        let mut chart = ChartBuilder::on(area)
            .margin(MARGIN)
            .x_label_area_size(X_LABELS)
            .y_label_area_size(Y_LABELS)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(h_name)
            .y_desc(v_name)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .label_style((FAMILY, 14))
            .axis_desc_style((FAMILY, 16))
            .draw()?;
        let pt = |p: &[f64; 3]| (p[h], p[v]);
        let reference = ShapeStyle::from(&REFERENCE).stroke_width(2);
        for seg in self.reference.flight.iter().chain(&self.reference.stance) {
            chart.draw_series(DashedLineSeries::new(seg.iter().map(pt), 8, 6, reference))?;
        }
        chart.draw_series(
            self.targets
                .iter()
                .map(|p| Circle::new(pt(p), 5, ShapeStyle::from(&REFERENCE).stroke_width(1))),
        )?;
        for seg in &self.run.flight {
            chart.draw_series(LineSeries::new(
                seg.iter().map(pt),
                ShapeStyle::from(&FLIGHT).stroke_width(2),
            ))?;
        }
        for seg in &self.run.stance {
            chart.draw_series(LineSeries::new(
                seg.iter().map(pt),
                ShapeStyle::from(&STANCE).stroke_width(2),
            ))?;
        }
        chart.draw_series(
            self.run
                .apexes
                .iter()
                .map(|p| Circle::new(pt(p), 5, ShapeStyle::from(&FLIGHT).stroke_width(2))),
        )?;
        // Asterisks: three strokes through each foot, in pixels.
        let strokes = [(6, 0), (3, 5), (-3, 5)];
        let foot = ShapeStyle::from(&STANCE).stroke_width(2);
        chart.draw_series(self.run.feet.iter().flat_map(|f| {
            let c = pt(&[f[0], f[1], 0.0]);
            strokes.iter().map(move |&(dx, dy)| {
                EmptyElement::at(c) + PathElement::new(vec![(-dx, -dy), (dx, dy)], foot)
            })
        }))?;
        Ok(())
    }
}

/// A tick label: shortest form, without the sign of a zero that rounding left behind.
fn tick(v: &f64) -> String {
    let r = (v * 1e9).round() / 1e9 + 0.0;
    format!("{r}")
}

/// Count pixels of the figure's colours in an RGB buffer.
fn stats(rgb: &[u8], width: u32, height: u32) -> FigureStats {
    let mut st = FigureStats {
        width,
        height,
        flight: 0,
        stance: 0,
        reference: 0,
        ink: 0,
    };
    for p in rgb.chunks_exact(3) {
        let c = (p[0], p[1], p[2]);
        if c == (FLIGHT.0, FLIGHT.1, FLIGHT.2) {
            st.flight += 1;
        } else if c == (STANCE.0, STANCE.1, STANCE.2) {
            st.stance += 1;
        } else if c == (REFERENCE.0, REFERENCE.1, REFERENCE.2) {
            st.reference += 1;
        }
        if c != (255, 255, 255) {
            st.ink += 1;
        }
    }
    st
}

/// Smallest and largest of a coordinate (0, 0 for no points).
fn extent(points: impl Iterator<Item = [f64; 3]>, c: impl Fn(&[f64; 3]) -> f64) -> (f64, f64) {
    let (lo, hi) = points
        .map(|p| c(&p))
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if lo <= hi { (lo, hi) } else { (0.0, 0.0) }
}

/// Panel margins and label areas, in pixels.
const MARGIN: u32 = 12;
const X_LABELS: u32 = 40;
const Y_LABELS: u32 = 64;

/// Widen one of two ranges so that a metre is as long across as up on a plotting area of
/// `(w, h)` pixels (a circle drawn as a circle); `floor` keeps the vertical range's bottom
/// (the ground, z = 0) and widens it upwards only.
fn equal_scale(
    x: (f64, f64),
    y: (f64, f64),
    (w, h): (f64, f64),
    floor: bool,
) -> ((f64, f64), (f64, f64)) {
    let per_px = ((x.1 - x.0) / w).max((y.1 - y.0) / h);
    if !(per_px > 0.0 && per_px.is_finite()) {
        return (x, y);
    }
    let mid = 0.5 * (x.0 + x.1);
    let x = (mid - 0.5 * per_px * w, mid + 0.5 * per_px * w);
    let y = if floor {
        (y.0, y.0 + per_px * h)
    } else {
        let mid = 0.5 * (y.0 + y.1);
        (mid - 0.5 * per_px * h, mid + 0.5 * per_px * h)
    };
    (x, y)
}

/// A range with 6% padding and at least 10 cm across.
fn padded((lo, hi): (f64, f64)) -> (f64, f64) {
    let mid = 0.5 * (lo + hi);
    let half = (0.53 * (hi - lo)).max(0.05);
    (mid - half, mid + half)
}

#[cfg(test)]
mod tests {
    use super::equal_scale;

    /// A metre is as many pixels across as up, and each data range stays inside its axis.
    #[test]
    fn equal_scale_gives_both_axes_the_same_metres_per_pixel() {
        let (w, h) = (900.0, 300.0);
        for (x, y, floor) in [
            ((0.0, 12.0), (-0.1, 0.1), false),
            ((0.0, 0.2), (0.0, 1.0), true),
            ((-1.0, 1.0), (-1.0, 1.0), false),
        ] {
            let (xs, ys) = equal_scale(x, y, (w, h), floor);
            let (sx, sy) = ((xs.1 - xs.0) / w, (ys.1 - ys.0) / h);
            assert!((sx - sy).abs() <= 1e-12 * sx, "{sx} {sy}");
            assert!(xs.0 <= x.0 && x.1 <= xs.1 && ys.0 <= y.0 && y.1 <= ys.1);
            if floor {
                assert_eq!(ys.0, y.0);
            }
        }
    }
}
