//! The Appendix A figure: every sampled one-step apex as a point of (horizontal displacement
//! from the start, horizontal speed at apex), the target and the start marked. A one-step
//! lane change ending at rest would put a point on the target, on the horizontal axis.
//!
//! Owns the drawing of a [`ReachReport`]; the bytes come from [`crate::plot::render`] and
//! are written by the commands layer.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::ReachReport;
use crate::plot::{self, FAMILY, FLIGHT, STANCE};

/// Figure size in pixels (PNG) or user units (SVG).
pub const SIZE: (u32, u32) = (900, 700);

/// The figure of a reach report, for [`crate::plot::render`].
pub struct Figure<'a>(pub &'a ReachReport);

impl plot::Drawing for Figure<'_> {
    fn size(&self) -> (u32, u32) {
        SIZE
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        draw(self.0, root)
    }
}

fn draw<DB: DrawingBackend>(r: &ReachReport, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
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
    let shown: Vec<_> = r
        .reached
        .iter()
        .filter(|p| p.displacement <= x_max)
        .collect();
    let y_max = shown.iter().map(|p| p.speed).fold(1e-3, f64::max);
    let title = format!(
        "one step from {}: {} of {} samples in the domain, {} shown",
        r.problem,
        r.in_domain,
        r.samples,
        shown.len()
    );
    let mut chart = ChartBuilder::on(root)
        .caption(title, (FAMILY, 18))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..1.05 * x_max, 0.0..1.05 * y_max)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("horizontal displacement from the start apex [m]")
        .y_desc("horizontal speed at the apex reached [m/s]")
        .label_style((FAMILY, 14))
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
    chart
        .draw_series([Cross::new(t, 9, STANCE.stroke_width(3))])
        .map_err(err)?
        .label("the target at rest")
        .legend(|(x, y)| Cross::new((x, y), 6, STANCE.stroke_width(3)));
    chart
        .configure_series_labels()
        .label_font((FAMILY, 14))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(err)?;
    Ok(())
}
