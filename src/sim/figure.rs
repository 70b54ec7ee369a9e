//! Trajectory figures in the layout of paper Figs. 5, 8 and 9: the body path seen from above
//! (upper panel) and from the side (lower panel), flight in blue and stance in red, apexes as
//! circles, feet as asterisks, the reference dashed. Every panel shares the coordinate of
//! travel's range. Where the correction is small against the run (under a third of its
//! panel), a third panel shows it: the run's deviation from the reference at the same
//! coordinate of travel.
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
use crate::plot::{self, Accepts, Aspect, FAMILY, FLIGHT, REFERENCE, STANCE, Style};

/// Figure size in pixels (PNG) or user units (SVG, PDF points); with the deviation panel.
pub const SIZE: (u32, u32) = (1000, 800);
pub const SIZE_WITH_DEVIATION: (u32, u32) = (1000, 1100);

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
    /// Where each foot met the ground (its height: the step's ground).
    pub feet: Vec<[f64; 3]>,
}

impl Trajectory {
    /// Add one step on ground at `ground` m: its start apex, descent, stance, ascent and end
    /// apex.
    fn push(&mut self, r: &StepRecord, gravity: f64, ground: f64) {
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
        self.feet.push([r.foot[0], r.foot[1], ground]);
    }

    fn points(&self) -> impl Iterator<Item = [f64; 3]> + '_ {
        self.flight
            .iter()
            .chain(&self.stance)
            .flatten()
            .copied()
            .chain(self.apexes.iter().copied())
            .chain(self.feet.iter().copied())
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
    /// The ground of each step where it is not flat: from the step's start apex to its end
    /// apex (horizontal positions) at its height. Empty on flat ground.
    pub ground: Vec<Ground>,
    /// Another run over the same ground to compare with (its name, its path), drawn in one
    /// colour (leg placement beside the time-based law).
    pub compare: Option<(String, Trajectory)>,
}

/// The ground of one step: from `from` to `to` (x, y) at `height` m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ground {
    pub from: [f64; 2],
    pub to: [f64; 2],
    pub height: f64,
}

/// The compared run's colour (orange) and the ground's (brown).
const COMPARE: RGBColor = RGBColor(230, 140, 20);
const GROUND: RGBColor = RGBColor(130, 90, 50);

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
    fn size(&self, style: &Style) -> (u32, u32) {
        if self.layout(style).deviation.is_some() {
            SIZE_WITH_DEVIATION
        } else {
            SIZE
        }
    }
    fn accepts(&self) -> Accepts {
        Accepts {
            axes: ["x", "y", "z", DEVIATION]
                .into_iter()
                .map(String::from)
                .collect(),
            equal: Ok(()),
            colour: false,
        }
    }
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        style: &Style,
    ) -> Result<(), String> {
        self.draw_figure(root, style)
    }
}

/// The name `--range` gives the deviation panel's vertical axis.
pub const DEVIATION: &str = "deviation";

/// The axes a figure is drawn on: the coordinate of travel across every panel (one range for
/// all, so the panels line up), the top view's other horizontal coordinate, the side view's
/// height, and the deviation panel where the correction is small against the run.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// The coordinate across (0 = x, 1 = y) and its range.
    pub across: usize,
    pub across_range: (f64, f64),
    /// The top view's vertical coordinate and range.
    pub top: usize,
    pub top_range: (f64, f64),
    /// The side view's height range (z).
    pub side_range: (f64, f64),
    /// The deviation panel's range, when drawn.
    pub deviation: Option<(f64, f64)>,
}

/// One coordinate's deviation from the reference at the same coordinate of travel, by
/// segments of the run (`(phase is stance, [(across, deviation)])`).
type Deviation = Vec<(bool, Vec<(f64, f64)>)>;

impl Figure {
    /// Dense samples of `run` and of the reference gait for as many steps.
    pub fn of_run(sim: &Simulator, run: &Run, title: &str) -> Result<Figure, FigureError> {
        let g = sim.map().slip.params.gravity();
        let mut traj = Trajectory::default();
        let mut ground = Vec::new();
        for (rec, s) in super::trajectory::dense_records(sim, run)?
            .iter()
            .zip(&run.steps)
        {
            traj.push(rec, g, s.ground);
            ground.push(Ground {
                from: [s.start.x, s.start.y],
                to: [rec.apex.x, rec.apex.y],
                height: s.ground,
            });
        }
        if ground.iter().all(|g| g.height == 0.0) {
            ground.clear();
        }
        Self::with_reference(sim, traj, ground, None, run.steps.len(), title)
    }

    /// A run on ground the controller does not see ([`super::blind::BlindRun`]: the
    /// time-based law of `slipc timelaw --terrain`), re-sampled step by step on its ground,
    /// with `compare` (leg placement on the same terrain) beside it.
    pub fn of_blind_run(
        sim: &Simulator,
        run: &super::blind::BlindRun,
        compare: Option<(&str, &super::blind::BlindRun)>,
        title: &str,
    ) -> Result<Figure, FigureError> {
        let (traj, ground) = blind_path(sim, run)?;
        let compare = match compare {
            Some((name, other)) => Some((name.to_string(), blind_path(sim, other)?.0)),
            None => None,
        };
        let steps = run
            .steps
            .len()
            .max(compare.as_ref().map_or(0, |(_, t)| t.feet.len()));
        Self::with_reference(sim, traj, ground, compare, steps, title)
    }

    /// The figure of `run` with the reference gait over `steps` steps and its targets.
    fn with_reference(
        sim: &Simulator,
        run: Trajectory,
        ground: Vec<Ground>,
        compare: Option<(String, Trajectory)>,
        steps: usize,
        title: &str,
    ) -> Result<Figure, FigureError> {
        let map = sim.map();
        let dense = super::trajectory::dense_slip(&map.slip);
        let g = map.slip.params.gravity();
        let mut reference = Trajectory::default();
        let k = steps.max(1);
        let (xs, us) = map.gait.reference(&dense, k)?;
        for rec in dense.records(&xs[0], &us)? {
            reference.push(&rec, g, 0.0);
        }
        let targets = sim
            .references()
            .iter()
            .take(k + 1)
            .map(|a| [a.x, a.y, a.z])
            .collect();
        Ok(Figure {
            title: title.to_string(),
            run,
            reference,
            targets,
            ground,
            compare,
        })
    }

    /// The colours' pixel counts of the figure drawn as PNG (what tests and the CLI's
    /// `wrote` line check: a figure with no flight or stance pixels shows nothing).
    pub fn stats(&self, style: &Style) -> Result<FigureStats, String> {
        let rgb = plot::pixels(self, style)?;
        let (w, h) = plot::Drawing::size(self, style);
        Ok(stats(&rgb, w, h))
    }

    /// The axes the figure is drawn on with `style`.
    ///
    /// The coordinate of travel is x for running, y for a sideways maneuver in place (Fig. 5).
    /// At [`Aspect::Auto`] (the default) each vertical axis spans what its panel shows: the
    /// side view the body's height, not the ground, so a few centimetres of correction are
    /// not a hairline. At [`Aspect::Equal`] a metre is as long across as up in both panels
    /// and the side view stands on the ground (z = 0). A range the style gives is kept.
    pub fn layout(&self, style: &Style) -> Layout {
        let names = ["x", "y", "z"];
        let (lo, hi) = extent(self.all(), |p| p[0]);
        let (lo_y, hi_y) = extent(self.all(), |p| p[1]);
        let across = if hi - lo >= hi_y - lo_y { 0 } else { 1 };
        let top = 1 - across;
        let equal = style.equal(Aspect::Auto);
        let mut across_range = padded(extent(self.all(), |p| p[across]));
        let mut top_range = padded(extent(self.all(), |p| p[top]));
        let mut side_range = if equal {
            (0.0, extent(self.all(), |p| p[2]).1 * 1.08)
        } else {
            padded(extent(self.body(), |p| p[2]))
        };
        // Over uneven ground the run differs from the flat-ground reference by design: the
        // ground, not a deviation panel, is what the side view shows.
        let deviation = if equal || !self.ground.is_empty() {
            None
        } else {
            let devs = self.deviations(across, top);
            let ext = |d: &Deviation| extent_2d(d.iter().flat_map(|(_, s)| s.iter()));
            let (e_top, e_side) = (ext(&devs[0]), ext(&devs[1]));
            let span = |r: (f64, f64)| r.1 - r.0;
            let small = |e: (f64, f64), r: (f64, f64)| span(e) < span(r) / 3.0;
            let moved = span(e_top).max(span(e_side)) > 1e-3;
            let shown = moved
                && small(e_top, style.range_or(names[top], top_range))
                && small(e_side, style.range_or("z", side_range));
            shown.then(|| {
                let lo = e_top.0.min(e_side.0).min(0.0);
                let hi = e_top.1.max(e_side.1).max(0.0);
                style.range_or(DEVIATION, padded_by((lo, hi), 0.005))
            })
        };
        if equal {
            // One length per pixel for every panel: the largest any range needs.
            let (w, heights) = self.plot_areas(style, false);
            let fixed = |n: &str| style.range(n).is_some();
            let per_px = [
                (across_range, w),
                (top_range, heights[0]),
                (side_range, heights[1]),
            ]
            .iter()
            .map(|(r, px)| (r.1 - r.0) / px)
            .fold(0.0, f64::max);
            if per_px > 0.0 && per_px.is_finite() {
                if !fixed(names[across]) {
                    across_range = widened(across_range, per_px * w, false);
                }
                if !fixed(names[top]) {
                    top_range = widened(top_range, per_px * heights[0], false);
                }
                if !fixed("z") {
                    side_range = widened(side_range, per_px * heights[1], true);
                }
            }
        }
        Layout {
            across,
            across_range: style.range_or(names[across], across_range),
            top,
            top_range: style.range_or(names[top], top_range),
            side_range: style.range_or("z", side_range),
            deviation,
        }
    }

    /// The plotting areas' width and the top and side panels' heights in pixels.
    fn plot_areas(&self, style: &Style, deviation: bool) -> (f64, [f64; 2]) {
        let f = style.fonts(TICK);
        let (w, h) = if deviation { SIZE_WITH_DEVIATION } else { SIZE };
        let title = f64::from(f.area(TITLE_AREA));
        let panels = if deviation { 3.0 } else { 2.0 };
        let panel_h = (f64::from(h) - title) / panels;
        let plot_w = f64::from(w) - f64::from(2 * MARGIN + f.area(Y_LABELS));
        let plot_h = panel_h - f64::from(2 * MARGIN + f.area(X_LABELS));
        (plot_w.max(1.0), [plot_h.max(1.0); 2])
    }

    fn draw_figure<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        style: &Style,
    ) -> Result<(), String> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let f = style.fonts(TICK);
        root.fill(&WHITE).map_err(err)?;
        let (_, height) = root.dim_in_pixel();
        let (title, body) = root.split_vertically(f.area(TITLE_AREA));
        let size = f.title(22.0, &self.title, title.dim_in_pixel().0);
        title.titled(&self.title, (FAMILY, size)).map_err(err)?;
        let layout = self.layout(style);
        let names = ["x [m]", "y [m]", "z [m]"];
        let panels = if layout.deviation.is_some() { 3 } else { 2 };
        let panel_h = (height - f.area(TITLE_AREA)) / panels;
        let (upper, rest) = body.split_vertically(panel_h);
        let (lower, last) = rest.split_vertically(panel_h);
        let (h, v) = (layout.across, layout.top);
        let top = Axes {
            h,
            v,
            h_range: layout.across_range,
            v_range: layout.top_range,
            h_name: names[h],
            v_name: names[v],
        };
        self.panel(&upper, &top, style).map_err(err)?;
        let side = Axes {
            v: 2,
            v_range: layout.side_range,
            v_name: names[2],
            ..top
        };
        self.panel(&lower, &side, style).map_err(err)?;
        if let Some(range) = layout.deviation {
            self.deviation_panel(&last, &layout, range, style)
                .map_err(err)?;
        }
        Ok(())
    }

    fn all(&self) -> impl Iterator<Item = [f64; 3]> + '_ {
        self.run
            .points()
            .chain(self.reference.points())
            .chain(self.targets.iter().copied())
            .chain(self.compare.iter().flat_map(|(_, t)| t.points()))
            .chain(self.ground_points())
    }

    /// The ground segments' ends at their heights.
    fn ground_points(&self) -> impl Iterator<Item = [f64; 3]> + '_ {
        self.ground.iter().flat_map(|g| {
            [
                [g.from[0], g.from[1], g.height],
                [g.to[0], g.to[1], g.height],
            ]
        })
    }

    /// The body's points (no feet): what the side view spans at auto aspect.
    fn body(&self) -> impl Iterator<Item = [f64; 3]> + '_ {
        let paths = |t: &'_ Trajectory| {
            t.flight
                .iter()
                .chain(&t.stance)
                .flatten()
                .copied()
                .chain(t.apexes.iter().copied())
                .collect::<Vec<_>>()
        };
        paths(&self.run)
            .into_iter()
            .chain(paths(&self.reference))
            .chain(self.targets.iter().copied())
            .chain(self.compare.iter().flat_map(move |(_, t)| paths(t)))
            // Uneven ground is part of what the side view shows.
            .chain(self.ground_points())
    }

    /// The run's deviation from the reference at the same coordinate of travel, in the top
    /// view's coordinate and in height: `[top, z]`. Empty where the reference does not travel
    /// (a maneuver in place has no reference to compare with at one place).
    fn deviations(&self, across: usize, top: usize) -> [Deviation; 2] {
        let mut reference: Vec<[f64; 3]> = self
            .reference
            .flight
            .iter()
            .chain(&self.reference.stance)
            .flatten()
            .copied()
            .filter(|p| p.iter().all(|v| v.is_finite()))
            .collect();
        reference.sort_by(|a, b| a[across].total_cmp(&b[across]));
        let travels = match (reference.first(), reference.last()) {
            (Some(a), Some(b)) => b[across] - a[across] > 0.1,
            _ => false,
        };
        if !travels {
            return [vec![], vec![]];
        }
        // The reference's coordinate `c` at travel `s`, linear between its dense samples.
        let at = |s: f64, c: usize| -> Option<f64> {
            let k = reference.partition_point(|p| p[across] < s);
            let (a, b) = (reference.get(k.checked_sub(1)?)?, reference.get(k)?);
            let span = b[across] - a[across];
            let t = if span > 0.0 {
                (s - a[across]) / span
            } else {
                0.0
            };
            Some(a[c] + t * (b[c] - a[c]))
        };
        let of = |c: usize| -> Deviation {
            let segments = self
                .run
                .flight
                .iter()
                .map(|s| (false, s))
                .chain(self.run.stance.iter().map(|s| (true, s)));
            segments
                .map(|(stance, seg)| {
                    let pts = seg
                        .iter()
                        .filter_map(|p| Some((p[across], p[c] - at(p[across], c)?)))
                        .collect();
                    (stance, pts)
                })
                .collect()
        };
        [of(top), of(2)]
    }

    /// One panel of the run: coordinate `axes.h` across, `axes.v` up.
    fn panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        axes: &Axes,
        style: &Style,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let f = style.fonts(TICK);
        let (xr, yr) = (axes.h_range, axes.v_range);
        let mut chart = chart(area, (xr, yr), (axes.h_name, axes.v_name), style)?;
        let (h, v) = (axes.h, axes.v);
        let pt = |p: &[f64; 3]| (p[h], p[v]);
        let inside = |p: &(f64, f64)| (xr.0..=xr.1).contains(&p.0) && (yr.0..=yr.1).contains(&p.1);
        if v == 2 {
            // Each step's ground under the side view, from the apex before it to the next.
            let line = ShapeStyle::from(&GROUND).stroke_width(2);
            for g in &self.ground {
                let ends = [(g.from[h], g.height), (g.to[h], g.height)];
                chart.draw_series(LineSeries::new(ends, line))?;
            }
        }
        let reference = ShapeStyle::from(&REFERENCE).stroke_width(2);
        for seg in self.reference.flight.iter().chain(&self.reference.stance) {
            chart.draw_series(DashedLineSeries::new(seg.iter().map(pt), 8, 6, reference))?;
        }
        if let Some((name, other)) = &self.compare {
            let line = ShapeStyle::from(&COMPARE).stroke_width(2);
            for (k, seg) in other.flight.iter().chain(&other.stance).enumerate() {
                let s = chart.draw_series(LineSeries::new(seg.iter().map(pt), line))?;
                if k == 0 && v != 2 {
                    s.label(name.as_str()).legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 18, y)], COMPARE.stroke_width(2))
                    });
                }
            }
        }
        chart.draw_series(
            self.targets
                .iter()
                .map(pt)
                .filter(inside)
                .map(|p| Circle::new(p, 5, ShapeStyle::from(&REFERENCE).stroke_width(1))),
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
                .map(pt)
                .filter(inside)
                .map(|p| Circle::new(p, 5, ShapeStyle::from(&FLIGHT).stroke_width(2))),
        )?;
        // Asterisks: three strokes through each foot, in pixels; a side view that does not
        // reach the ground shows none.
        let strokes = [(6, 0), (3, 5), (-3, 5)];
        let foot = ShapeStyle::from(&STANCE).stroke_width(2);
        chart.draw_series(self.run.feet.iter().map(pt).filter(inside).flat_map(|c| {
            strokes.iter().map(move |&(dx, dy)| {
                EmptyElement::at(c) + PathElement::new(vec![(-dx, -dy), (dx, dy)], foot)
            })
        }))?;
        if self.compare.is_some() && v != 2 {
            chart
                .configure_series_labels()
                .label_font((FAMILY, f.px(14.0)))
                .background_style(WHITE.mix(0.9))
                .border_style(REFERENCE)
                .position(SeriesLabelPosition::UpperRight)
                .draw()?;
        }
        Ok(())
    }

    /// The deviation panel: the run minus the reference at the same coordinate of travel,
    /// the top view's coordinate solid and the height dashed, by phase colour.
    fn deviation_panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        layout: &Layout,
        range: (f64, f64),
        style: &Style,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let f = style.fonts(TICK);
        let names = ["x", "y"];
        let (across, top) = (names[layout.across], names[layout.top]);
        let xr = layout.across_range;
        let (h_name, v_name) = (
            format!("{across} [m]"),
            format!("deviation at the same {across} [m]"),
        );
        let mut chart = chart(area, (xr, range), (&h_name, &v_name), style)?;
        chart.draw_series(LineSeries::new(
            [(xr.0, 0.0), (xr.1, 0.0)],
            ShapeStyle::from(&REFERENCE).stroke_width(1),
        ))?;
        let colour = |stance: bool| if stance { STANCE } else { FLIGHT };
        let [dev_top, dev_z] = self.deviations(layout.across, layout.top);
        for (k, (stance, seg)) in dev_top.iter().enumerate() {
            let s = chart.draw_series(LineSeries::new(
                seg.iter().copied(),
                ShapeStyle::from(&colour(*stance)).stroke_width(2),
            ))?;
            if k == 0 {
                s.label(format!("{top} - {top} of the reference"))
                    .legend(|(x, y)| {
                        PathElement::new([(x, y), (x + 18, y)], FLIGHT.stroke_width(2))
                    });
            }
        }
        for (k, (stance, seg)) in dev_z.iter().enumerate() {
            let s = chart.draw_series(DashedLineSeries::new(
                seg.iter().copied(),
                6,
                4,
                ShapeStyle::from(&colour(*stance)).stroke_width(2),
            ))?;
            if k == 0 {
                s.label("z - z of the reference (dashed)").legend(|(x, y)| {
                    EmptyElement::at((x, y))
                        + PathElement::new([(0, 0), (6, 0)], FLIGHT.stroke_width(2))
                        + PathElement::new([(10, 0), (16, 0)], FLIGHT.stroke_width(2))
                });
            }
        }
        chart
            .configure_series_labels()
            .label_font((FAMILY, f.px(14.0)))
            .background_style(WHITE.mix(0.9))
            .border_style(REFERENCE)
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
        Ok(())
    }
}

/// The dense path of a blind run, each step re-integrated from the apex it started at with
/// the controls it held on its ground, and that ground.
fn blind_path(
    sim: &Simulator,
    run: &super::blind::BlindRun,
) -> Result<(Trajectory, Vec<Ground>), FigureError> {
    let map = sim.map();
    let dense = super::trajectory::dense_slip(&map.slip);
    let g = map.slip.params.gravity();
    let mut traj = Trajectory::default();
    let mut ground = Vec::new();
    let mut start = map.reference_apexes[0];
    for s in &run.steps {
        let records = dense.records_on(
            map.chart,
            &start,
            std::slice::from_ref(&s.controls),
            &[s.ground],
        )?;
        for rec in &records {
            traj.push(rec, g, s.ground);
            ground.push(Ground {
                from: [start.x, start.y],
                to: [rec.apex.x, rec.apex.y],
                height: s.ground,
            });
        }
        // The next step starts where the run's own step ended (the dense re-sample agrees to
        // the integrator's error).
        start = s.apex;
    }
    Ok((traj, ground))
}

/// A panel's chart: metres across and up.
type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A panel's axes on `area`: `ranges` across and up, named, ticks in the figure's style.
fn chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    (xr, yr): ((f64, f64), (f64, f64)),
    (h_name, v_name): (&str, &str),
    style: &Style,
) -> Result<Chart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    let f = style.fonts(TICK);
    let mut chart = ChartBuilder::on(area)
        .margin(MARGIN)
        .x_label_area_size(f.area(X_LABELS))
        .y_label_area_size(f.area(Y_LABELS))
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(h_name)
        .y_desc(v_name)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style((FAMILY, f.px(14.0)))
        .axis_desc_style((FAMILY, f.px(16.0)))
        .draw()?;
    Ok(chart)
}

/// One panel's coordinates, ranges and axis names.
#[derive(Debug, Clone, Copy)]
struct Axes<'a> {
    h: usize,
    v: usize,
    h_range: (f64, f64),
    v_range: (f64, f64),
    h_name: &'a str,
    v_name: &'a str,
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

/// The default tick labels' size (what `--font-size` scales from), and the title's area.
const TICK: f64 = 14.0;
const TITLE_AREA: u32 = 36;

/// `range` widened about its middle to `span` (`floor`: upwards only, keeping its bottom,
/// the ground).
fn widened(range: (f64, f64), span: f64, floor: bool) -> (f64, f64) {
    if floor {
        (range.0, range.0 + span)
    } else {
        let mid = 0.5 * (range.0 + range.1);
        (mid - 0.5 * span, mid + 0.5 * span)
    }
}

/// A range with 6% padding and at least 10 cm across.
fn padded(range: (f64, f64)) -> (f64, f64) {
    padded_by(range, 0.05)
}

/// A range with 6% padding and at least `2 half` across.
fn padded_by((lo, hi): (f64, f64), half: f64) -> (f64, f64) {
    let mid = 0.5 * (lo + hi);
    let half = (0.53 * (hi - lo)).max(half);
    (mid - half, mid + half)
}

/// Smallest and largest second member of pairs (0, 0 for none).
fn extent_2d<'a>(points: impl Iterator<Item = &'a (f64, f64)>) -> (f64, f64) {
    extent(points.map(|p| [p.1, 0.0, 0.0]), |p| p[0])
}

#[cfg(test)]
mod tests {
    use super::widened;

    /// Widening keeps the data inside and the ground at the bottom.
    #[test]
    fn widening_keeps_the_range_inside_and_the_floor_down() {
        let r = widened((0.2, 0.4), 1.0, false);
        assert!(
            (r.0 - -0.2).abs() < 1e-15 && (r.1 - 0.8).abs() < 1e-15,
            "{r:?}"
        );
        assert_eq!(widened((0.0, 0.4), 1.0, true), (0.0, 1.0));
    }
}
