//! The survival figure of `slipc timelaw --survival`: at each terrain amplitude, the fraction
//! of the seeded terrains on which each policy took every step: the time-based law (and those
//! of its runs with every step on target) beside fixed-control leg placement, the comparison of
//! Wu & Geyer's (2013) robustness figure.
//!
//! Owns the drawing of survival rows ([`SurvivalRow`], computed by `blind::survival`);
//! the bytes come from [`crate::plot::render`] and are written by the commands layer.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::blind::SurvivalRow;
use crate::plot::{self, Accepts, FAMILY, FLIGHT, REFERENCE, STANCE, Style};

/// A drawn count: its legend, colour and the row's count.
type Series = (&'static str, RGBColor, fn(&SurvivalRow) -> usize);

/// The time-based law's runs with every step on target: the law's blue, lighter.
const ON_TARGET: RGBColor = RGBColor(130, 170, 235);

/// Figure size in pixels (PNG) or user units (SVG).
pub const SIZE: (u32, u32) = (900, 560);

/// The survival study of one problem, for [`crate::plot::render`].
pub struct Figure<'a> {
    pub problem: &'a str,
    pub rows: &'a [SurvivalRow],
    /// Terrains per amplitude, and steps per run.
    pub seeds: u64,
    pub steps: usize,
}

impl plot::Drawing for Figure<'_> {
    fn size(&self, _: &Style) -> (u32, u32) {
        SIZE
    }
    fn accepts(&self) -> Accepts {
        Accepts {
            axes: vec!["amplitude".into(), "fraction".into()],
            equal: Err("the amplitude is in cm, the fraction has no unit".into()),
            colour: false,
        }
    }
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        style: &Style,
    ) -> Result<(), String> {
        draw(self, root, style)
    }
}

fn draw<DB: DrawingBackend>(
    f: &Figure,
    root: &DrawingArea<DB, Shift>,
    style: &Style,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let fonts = style.fonts(14.0);
    root.fill(&WHITE).map_err(err)?;
    // Amplitudes in cm, from 0 to a little past the largest.
    let top = f
        .rows
        .iter()
        .map(|r| 100.0 * r.amplitude)
        .fold(0.0, f64::max)
        .max(1e-3);
    let seeds = f.seeds.max(1) as f64;
    let title = format!(
        "{}: runs of {} steps that take every step, {} terrains per amplitude",
        f.problem, f.steps, f.seeds
    );
    let xr = style.range_or("amplitude", (0.0, 1.05 * top));
    let yr = style.range_or("fraction", (0.0, 1.05));
    let inside = |p: &(f64, f64)| (xr.0..=xr.1).contains(&p.0) && (yr.0..=yr.1).contains(&p.1);
    let mut chart = ChartBuilder::on(root)
        .caption(&title, (FAMILY, fonts.title(18.0, &title, SIZE.0)))
        .margin(16)
        .x_label_area_size(fonts.area(48))
        .y_label_area_size(fonts.area(64))
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("ground height amplitude A, heights uniform on [-A, A] [cm]")
        .y_desc("fraction of terrains survived")
        .label_style((FAMILY, fonts.px(14.0)))
        .axis_desc_style((FAMILY, fonts.px(14.0)))
        .draw()
        .map_err(err)?;
    // The on-target runs first, so the law's own line lies over them where they agree.
    let series: [Series; 3] = [
        ("time-based law, every step on target", ON_TARGET, |r| {
            r.time_based_on_target
        }),
        ("time-based law", FLIGHT, |r| r.time_based),
        ("leg placement (reference controls)", STANCE, |r| {
            r.leg_placement
        }),
    ];
    for (label, colour, count) in series {
        let points: Vec<(f64, f64)> = f
            .rows
            .iter()
            .map(|r| (100.0 * r.amplitude, count(r) as f64 / seeds))
            .collect();
        chart
            .draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))
            .map_err(err)?
            .label(label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], colour.stroke_width(2)));
        chart
            .draw_series(
                points
                    .into_iter()
                    .filter(inside)
                    .map(|p| Circle::new(p, 4, colour.filled())),
            )
            .map_err(err)?;
    }
    chart
        .configure_series_labels()
        .label_font((FAMILY, fonts.px(14.0)))
        .background_style(WHITE.mix(0.9))
        .border_style(REFERENCE)
        .position(SeriesLabelPosition::LowerLeft)
        .draw()
        .map_err(err)?;
    Ok(())
}
