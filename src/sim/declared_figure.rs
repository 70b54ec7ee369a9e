//! The figure of a declared model's corrected run (`slipc simulate --figure` on a declared
//! problem): one panel per section coordinate of the model against time since the run's
//! start, the run in one colour per phase, the reference gait over as many steps dashed, and
//! the section reached at the end of each step as a circle. A declared model has no fixed geometry (its coordinates may be angles, heights or
//! speeds), so time series of its own coordinates are what every model shares.
//!
//! Owns the drawing. Samples come from [`super::declared::trajectory`] (the model's own
//! integrator on a finer grid); it must not solve or decide anything about the run. Its bytes
//! come from [`crate::plot::render`] and the commands layer writes them.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::declared::{DeclaredRun, DeclaredTrajectory};
use crate::lower::declared::DeclaredMap;
use crate::model::DomainError;
use crate::plot::{Accepts, FAMILY, FLIGHT, REFERENCE, STANCE, Style};

/// The name `--range` gives the time axis.
pub const TIME: &str = "t";

/// Figure width in pixels; each panel adds [`PANEL_HEIGHT`].
pub const WIDTH: u32 = 1000;
/// The height of one coordinate's panel.
pub const PANEL_HEIGHT: u32 = 220;
/// The most panels one figure holds (the first coordinates of a larger section).
pub const MAX_PANELS: usize = 8;

/// The phases' colours, in the model's order of phases (cycled): the paper's flight blue and
/// stance red first.
const PHASE_COLOURS: [RGBColor; 6] = [
    FLIGHT,
    STANCE,
    RGBColor(230, 140, 20),
    RGBColor(40, 150, 60),
    RGBColor(140, 60, 170),
    RGBColor(20, 150, 160),
];

/// One panel's data: a coordinate's name and unit, its run samples by phase segments, the
/// reference's samples, the sections reached.
#[derive(Debug, Clone, PartialEq)]
struct Panel {
    /// The coordinate's name (what `--range` names), and its label with the unit.
    name: String,
    label: String,
    /// `(phase index, [(t, value)])`, one entry per stretch of one phase.
    run: Vec<(usize, Vec<(f64, f64)>)>,
    reference: Vec<(f64, f64)>,
    sections: Vec<(f64, f64)>,
}

/// A declared run's figure.
#[derive(Debug, Clone, PartialEq)]
pub struct DeclaredFigure {
    title: String,
    panels: Vec<Panel>,
    /// Phase names, for the legend.
    phases: Vec<String>,
}

impl DeclaredFigure {
    /// The figure of `run` (of `map`'s law) and `trajectory` (its dense samples), with the
    /// reference gait integrated for as many steps.
    pub fn of_run(
        map: &DeclaredMap,
        run: &DeclaredRun,
        trajectory: &DeclaredTrajectory,
        title: &str,
    ) -> Result<DeclaredFigure, DomainError> {
        let m = map.model();
        let steps = run.steps.len().max(1);
        let reference_run = DeclaredRun {
            steps: reference_steps(map, steps)?,
            ..run.clone()
        };
        let reference = super::declared::trajectory(map, &reference_run)?;
        let phase_names: Vec<String> = m.phases.iter().map(|p| p.name.clone()).collect();
        let index_of = |name: &str| phase_names.iter().position(|p| p == name).unwrap_or(0);
        let mut panels = Vec::new();
        let mut constant = Vec::new();
        for (k, &var) in m.coords.iter().enumerate() {
            if panels.len() == MAX_PANELS {
                break;
            }
            let v = &m.vars[var];
            let Some(col) = trajectory.names.iter().position(|n| *n == v.name) else {
                continue;
            };
            let mut segments: Vec<(usize, Vec<(f64, f64)>)> = Vec::new();
            for s in &trajectory.samples {
                let p = index_of(&s.phase);
                let point = (s.time, s.state[col]);
                match segments.last_mut() {
                    Some((q, pts)) if *q == p => pts.push(point),
                    _ => {
                        // Each stretch starts where the last ended, so the line is unbroken.
                        let mut pts = Vec::new();
                        if let Some((_, last)) = segments.last()
                            && let Some(&end) = last.last()
                        {
                            pts.push(end);
                        }
                        pts.push(point);
                        segments.push((p, pts));
                    }
                }
            }
            let unit = if v.unit.is_empty() || v.unit == "1" {
                String::new()
            } else {
                format!(" [{}]", v.unit)
            };
            // A coordinate neither the run nor the gait moves (a lateral state of a
            // sagittal run) gets no panel of its own: it is named in the caption.
            let first = trajectory.samples.first().map(|s| s.state[col]);
            let flat = trajectory
                .samples
                .iter()
                .map(|s| s.state[col])
                .chain(reference.samples.iter().map(|s| s.state[col]))
                .all(|v| Some(v) == first);
            if flat {
                constant.push(v.name.clone());
                continue;
            }
            panels.push(Panel {
                name: v.name.clone(),
                label: format!("{}{unit}", v.name),
                run: segments,
                reference: reference
                    .samples
                    .iter()
                    .map(|s| (s.time, s.state[col]))
                    .collect(),
                sections: run
                    .steps
                    .iter()
                    .map(|s| (s.start_time + s.duration, s.section[k]))
                    .chain(std::iter::once((0.0, run.initial[k])))
                    .collect(),
            });
        }
        let title = if constant.is_empty() {
            title.to_string()
        } else {
            format!("{title}   ({} constant)", constant.join(", "))
        };
        Ok(DeclaredFigure {
            title,
            panels,
            phases: phase_names,
        })
    }

    /// How many coordinate panels the figure has.
    pub fn panel_count(&self) -> usize {
        self.panels.len()
    }
}

/// The reference gait's steps from `x*` under `u*`, as run steps (for the dashed reference).
fn reference_steps(
    map: &DeclaredMap,
    steps: usize,
) -> Result<Vec<super::declared::DeclaredSimStep>, DomainError> {
    let m = map.model();
    let controls = &map.reference_controls[0];
    let mut x = map.reference_sections[0].clone();
    let mut time = 0.0;
    let mut out = Vec::with_capacity(steps);
    for j in 0..steps {
        let (next, record) = m
            .step_recorded(&x, controls, &map.accuracy, &mut |_, _, _| {})
            .map_err(|leave| DomainError { step: j, leave })?;
        out.push(super::declared::DeclaredSimStep {
            step: j + 1,
            planned: false,
            start: x.clone(),
            section: next.clone(),
            reference: next.clone(),
            distance: 0.0,
            criteria_distance: None,
            controls: controls.clone(),
            // The gait runs on the reference's flat ground.
            ground: 0.0,
            start_time: time,
            duration: record.duration,
            events: record.events,
            disturbance: None,
        });
        time += record.duration;
        x = next;
    }
    Ok(out)
}

/// The range of `values`, padded by 5% (a flat line gets ±1 around it, or ±5% of itself).
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !(lo <= hi) {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.05 * span
    } else if lo != 0.0 {
        0.05 * lo.abs()
    } else {
        1.0
    };
    (lo - pad, hi + pad)
}

impl crate::plot::Drawing for DeclaredFigure {
    fn size(&self, _: &Style) -> (u32, u32) {
        (WIDTH, 60 + PANEL_HEIGHT * self.panels.len().max(1) as u32)
    }

    fn accepts(&self) -> Accepts {
        Accepts {
            axes: std::iter::once(TIME.to_string())
                .chain(self.panels.iter().map(|p| p.name.clone()))
                .collect(),
            equal: Err("every panel is a coordinate against time".into()),
            colour: false,
        }
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        style: &Style,
    ) -> Result<(), String> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let f = style.fonts(13.0);
        root.fill(&WHITE).map_err(err)?;
        let size = f.title(22.0, &self.title, WIDTH);
        let root = root.titled(&self.title, (FAMILY, size)).map_err(err)?;
        let areas = root.split_evenly((self.panels.len().max(1), 1));
        let (t_lo, t_hi) = range(
            self.panels
                .iter()
                .flat_map(|p| p.run.iter().flat_map(|(_, s)| s.iter().map(|q| q.0))),
        );
        let (t_lo, t_hi) = style.range_or(TIME, (t_lo.max(0.0), t_hi));
        for (i, (panel, area)) in self.panels.iter().zip(&areas).enumerate() {
            let values = panel
                .run
                .iter()
                .flat_map(|(_, s)| s.iter().map(|q| q.1))
                .chain(panel.reference.iter().map(|q| q.1));
            let (lo, hi) = style.range_or(&panel.name, range(values));
            let last = i + 1 == self.panels.len();
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .x_label_area_size(f.area(if last { 40 } else { 20 }))
                .y_label_area_size(f.area(80))
                .build_cartesian_2d(t_lo..t_hi, lo..hi)
                .map_err(err)?;
            let mut mesh = chart.configure_mesh();
            mesh.disable_mesh()
                .y_desc(panel.label.as_str())
                .label_style((FAMILY, f.px(13.0)))
                .axis_desc_style((FAMILY, f.px(15.0)));
            if last {
                mesh.x_desc("time since the run's start [s]");
            }
            mesh.draw().map_err(err)?;
            chart
                .draw_series(DashedLineSeries::new(
                    panel.reference.iter().copied(),
                    6,
                    4,
                    REFERENCE.stroke_width(1),
                ))
                .map_err(err)?;
            for (phase, points) in &panel.run {
                let colour = PHASE_COLOURS[phase % PHASE_COLOURS.len()];
                let series = chart
                    .draw_series(LineSeries::new(
                        points.iter().copied(),
                        colour.stroke_width(2),
                    ))
                    .map_err(err)?;
                // One legend entry per phase, on the first panel only.
                if i == 0
                    && panel.run.iter().position(|(p, _)| p == phase)
                        == panel.run.iter().position(|s| std::ptr::eq(&s.1, points))
                {
                    let name = self.phases.get(*phase).cloned().unwrap_or_default();
                    series.label(name).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                    });
                }
            }
            chart
                .draw_series(
                    panel
                        .sections
                        .iter()
                        .filter(|&&(t, v)| (t_lo..=t_hi).contains(&t) && (lo..=hi).contains(&v))
                        .map(|&(t, v)| Circle::new((t, v), 4, BLACK.filled())),
                )
                .map_err(err)?;
            if i == 0 {
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::UpperRight)
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK.mix(0.3))
                    .label_font((FAMILY, f.px(13.0)))
                    .draw()
                    .map_err(err)?;
            }
        }
        Ok(())
    }
}
