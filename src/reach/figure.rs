//! The Appendix A figure: every sampled one-step apex as a point of (horizontal displacement
//! from the start, horizontal speed at apex), the target and the start marked. A one-step
//! lane change ending at rest would put a point on the target, on the horizontal axis.
//!
//! Owns the drawing of a [`ReachReport`]; it writes only through
//! [`crate::plot::write_atomically`], so a reader never sees half a file.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use thiserror::Error;

use super::ReachReport;
use crate::plot::{self, FAMILY, FLIGHT, Format, STANCE};

/// Figure size in pixels (PNG) or user units (SVG).
pub const SIZE: (u32, u32) = (900, 700);

/// Why the figure could not be made.
#[derive(Debug, Error)]
pub enum ReachFigureError {
    #[error("{0}: a figure file must end in .png or .svg")]
    Format(String),
    #[error("drawing the figure failed: {0}")]
    Draw(String),
    #[error("cannot write {path}: {error}")]
    Io { path: String, error: std::io::Error },
}

/// Draw `r` to `path` (PNG or SVG by extension), replacing it atomically.
pub fn write(r: &ReachReport, path: &Path) -> Result<(), ReachFigureError> {
    let shown = path.display().to_string();
    let format = Format::of(path).ok_or_else(|| ReachFigureError::Format(shown.clone()))?;
    plot::init();
    let io = |error| ReachFigureError::Io {
        path: shown.clone(),
        error,
    };
    let bytes = match format {
        Format::Svg => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
                draw(r, &root)?;
                root.present()
                    .map_err(|e| ReachFigureError::Draw(e.to_string()))?;
            }
            svg.into_bytes()
        }
        Format::Png => {
            let (w, h) = SIZE;
            let mut rgb = vec![255u8; (w * h * 3) as usize];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
                draw(r, &root)?;
                root.present()
                    .map_err(|e| ReachFigureError::Draw(e.to_string()))?;
            }
            plot::png_bytes(path, &rgb, SIZE).map_err(io)?
        }
    };
    plot::write_atomically(path, &bytes).map_err(io)
}

fn draw<DB: DrawingBackend>(
    r: &ReachReport,
    root: &DrawingArea<DB, Shift>,
) -> Result<(), ReachFigureError> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| ReachFigureError::Draw(e.to_string());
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
