//! The Appendix A figure: every sampled one-step apex as a point of (horizontal displacement
//! from the start, horizontal speed at apex), the target and the start marked. A one-step
//! lane change ending at rest would put a point on the target, on the horizontal axis.
//!
//! A declared model's reach draws its reached sections in two of its coordinates
//! ([`DeclaredFigure`]).
//!
//! Owns the drawing of a [`ReachReport`] and a [`DeclaredReachReport`]; the bytes come from [`crate::plot::render`] and
//! are written by the commands layer.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::ReachReport;
use super::declared::DeclaredReachReport;
use crate::plot::{self, Accepts, FAMILY, FLIGHT, STANCE, Style};

/// Figure size in pixels (PNG) or user units (SVG).
pub const SIZE: (u32, u32) = (900, 700);

/// The figure of a reach report, for [`crate::plot::render`].
pub struct Figure<'a>(pub &'a ReachReport);

impl plot::Drawing for Figure<'_> {
    fn size(&self, _: &Style) -> (u32, u32) {
        SIZE
    }
    fn accepts(&self) -> Accepts {
        Accepts {
            axes: vec!["displacement".into(), "speed".into()],
            equal: Err("displacement is in m, speed in m/s".into()),
            colour: false,
        }
    }
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        style: &Style,
    ) -> Result<(), String> {
        draw(self.0, root, style)
    }
}

fn draw<DB: DrawingBackend>(
    r: &ReachReport,
    root: &DrawingArea<DB, Shift>,
    style: &Style,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let f = style.fonts(14.0);
    root.fill(&WHITE).map_err(err)?;
    // A window around the target: three times its offset across (all of the set when the
    // target is the start itself), the speeds reached there up.
    let x_max = if r.target_offset > 0.0 {
        3.0 * r.target_offset
    } else {
        r.reached
            .iter()
            .map(|p| p.displacement)
            .fold(1e-3, f64::max)
    };
    let xr = style.range_or("displacement", (0.0, 1.05 * x_max));
    let in_x = |p: &&super::Reached| (xr.0..=xr.1).contains(&p.displacement);
    let y_max = r
        .reached
        .iter()
        .filter(in_x)
        .map(|p| p.speed)
        .fold(1e-3, f64::max);
    let yr = style.range_or("speed", (0.0, 1.05 * y_max));
    let shown: Vec<_> = r
        .reached
        .iter()
        .filter(in_x)
        .filter(|p| (yr.0..=yr.1).contains(&p.speed))
        .collect();
    let title = format!(
        "one step from {}: {} of {} samples in the domain, {} shown",
        r.problem,
        r.in_domain,
        r.samples,
        shown.len()
    );
    let mut chart = ChartBuilder::on(root)
        .caption(&title, (FAMILY, f.title(18.0, &title, SIZE.0)))
        .margin(16)
        .x_label_area_size(f.area(48))
        .y_label_area_size(f.area(64))
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("horizontal displacement from the start apex [m]")
        .y_desc("horizontal speed at the apex reached [m/s]")
        .label_style((FAMILY, f.px(14.0)))
        .axis_desc_style((FAMILY, f.px(14.0)))
        .draw()
        .map_err(err)?;
    chart
        .draw_series(
            shown
                .iter()
                .map(|p| Circle::new((p.displacement, p.speed), 2, FLIGHT.mix(0.5).filled())),
        )
        .map_err(err)?
        .label("reached in one step")
        .legend(|(x, y)| Circle::new((x, y), 3, FLIGHT.filled()));
    let t = (r.target_offset, 0.0);
    let target = ((xr.0..=xr.1).contains(&t.0) && (yr.0..=yr.1).contains(&t.1)).then_some(t);
    chart
        .draw_series(target.map(|t| Cross::new(t, 9, STANCE.stroke_width(3))))
        .map_err(err)?
        .label("the target at rest")
        .legend(|(x, y)| Cross::new((x, y), 6, STANCE.stroke_width(3)));
    chart
        .configure_series_labels()
        .label_font((FAMILY, f.px(14.0)))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(err)?;
    Ok(())
}

/// The figure of a declared model's reach report: every reached section in two of its
/// coordinates (`axes`, indices into the report's coordinates), the start and the target
/// marked.
pub struct DeclaredFigure<'a> {
    pub report: &'a DeclaredReachReport,
    pub axes: [usize; 2],
}

impl plot::Drawing for DeclaredFigure<'_> {
    fn size(&self, _: &Style) -> (u32, u32) {
        SIZE
    }
    fn accepts(&self) -> Accepts {
        let r = self.report;
        let [a, b] = self.axes;
        Accepts {
            axes: vec![r.coordinates[a].clone(), r.coordinates[b].clone()],
            equal: if r.units[a] == r.units[b] {
                Ok(())
            } else {
                Err(format!(
                    "{} is in {}, {} in {}",
                    r.coordinates[a],
                    unit_or_one(&r.units[a]),
                    r.coordinates[b],
                    unit_or_one(&r.units[b])
                ))
            },
            colour: false,
        }
    }
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        style: &Style,
    ) -> Result<(), String> {
        draw_declared(self.report, self.axes, root, style)
    }
}

fn unit_or_one(u: &str) -> &str {
    if u.is_empty() { "1" } else { u }
}

/// `(lo, hi)` padded by 5 % (by 1e-3 where the values do not spread).
fn padded(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
        (l.min(v), h.max(v))
    });
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    let pad = (0.05 * (hi - lo)).max(1e-3);
    (lo - pad, hi + pad)
}

fn draw_declared<DB: DrawingBackend>(
    r: &DeclaredReachReport,
    [a, b]: [usize; 2],
    root: &DrawingArea<DB, Shift>,
    style: &Style,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let f = style.fonts(14.0);
    root.fill(&WHITE).map_err(err)?;
    let marks = [&r.start, &r.target];
    let along = |k: usize| {
        r.reached
            .iter()
            .map(move |p| p.section[k])
            .chain(marks.into_iter().map(move |m| m[k]))
    };
    let (na, nb) = (&r.coordinates[a], &r.coordinates[b]);
    let xr = style.range_or(na, padded(along(a)));
    let yr = style.range_or(nb, padded(along(b)));
    let inside = |x: f64, y: f64| (xr.0..=xr.1).contains(&x) && (yr.0..=yr.1).contains(&y);
    let shown: Vec<(f64, f64)> = r
        .reached
        .iter()
        .map(|p| (p.section[a], p.section[b]))
        .filter(|&(x, y)| inside(x, y))
        .collect();
    let title = format!(
        "one step from {} ({}): {} of {} samples in the domain, {} shown",
        r.problem,
        r.model,
        r.in_domain,
        r.samples,
        shown.len()
    );
    let desc = |n: &str, u: &str| {
        if u.is_empty() {
            format!("{n} at the section reached")
        } else {
            format!("{n} at the section reached [{u}]")
        }
    };
    let mut chart = ChartBuilder::on(root)
        .caption(&title, (FAMILY, f.title(18.0, &title, SIZE.0)))
        .margin(16)
        .x_label_area_size(f.area(48))
        .y_label_area_size(f.area(64))
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(desc(na, &r.units[a]))
        .y_desc(desc(nb, &r.units[b]))
        .label_style((FAMILY, f.px(14.0)))
        .axis_desc_style((FAMILY, f.px(14.0)))
        .draw()
        .map_err(err)?;
    chart
        .draw_series(
            shown
                .iter()
                .map(|&p| Circle::new(p, 2, FLIGHT.mix(0.5).filled())),
        )
        .map_err(err)?
        .label("reached in one step")
        .legend(|(x, y)| Circle::new((x, y), 3, FLIGHT.filled()));
    let at = |m: &[f64]| Some((m[a], m[b])).filter(|&(x, y)| inside(x, y));
    chart
        .draw_series(at(&r.target).map(|t| Cross::new(t, 9, STANCE.stroke_width(3))))
        .map_err(err)?
        .label("the target")
        .legend(|(x, y)| Cross::new((x, y), 6, STANCE.stroke_width(3)));
    chart
        .draw_series(at(&r.start).map(|t| TriangleMarker::new(t, 8, BLACK.filled())))
        .map_err(err)?
        .label("the start")
        .legend(|(x, y)| TriangleMarker::new((x, y), 6, BLACK.filled()));
    chart
        .configure_series_labels()
        .label_font((FAMILY, f.px(14.0)))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(err)?;
    Ok(())
}
