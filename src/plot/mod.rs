//! Shared ground for every figure: the embedded font (no system font lookup, so figures render
//! the same on any machine), the paper's colours, the format from a file's extension, the
//! options every figure takes ([`style`]), and the one renderer ([`render`]) that turns any
//! [`Drawing`] into PNG, SVG or PDF bytes (PDF: the SVG converted by `svg2pdf`, text kept as
//! text in the embedded font).
//!
//! Owns styling and rendering only; each figure (trajectories, domain maps, reach sets, small
//! multiples) lives with the stage that computes what it shows, and the bytes are written by
//! the commands layer's one writer (`crate::commands::files`). It does no IO and must not
//! compute trajectories or solve anything.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::{BitMapBackend, DrawingArea, DrawingBackend, IntoDrawingArea, SVGBackend};
use plotters::style::{FontStyle, RGBColor, WHITE};

pub mod style;

pub use style::{Accepts, Aspect, Style};

/// DejaVu Sans (Bitstream Vera licence, `assets/DejaVuSans.LICENSE`).
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// The family name figures use in their text styles.
pub const FAMILY: &str = "sans-serif";

/// Flight segments of a trajectory (Figs. 5, 7, 8, 9: blue).
pub const FLIGHT: RGBColor = RGBColor(31, 90, 200);
/// Stance segments (red).
pub const STANCE: RGBColor = RGBColor(210, 30, 30);
/// The reference trajectory (dashed grey).
pub const REFERENCE: RGBColor = RGBColor(120, 120, 120);

/// Register the embedded font once per process (idempotent, thread-safe).
pub fn init() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is compiled in and valid; a failure here would only lose the labels.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// The output format of a figure, from its file name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Png,
    Svg,
    Pdf,
}

impl Format {
    pub fn of(path: &Path) -> Option<Format> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("png") => Some(Format::Png),
            Some("svg") => Some(Format::Svg),
            Some("pdf") => Some(Format::Pdf),
            _ => None,
        }
    }
}

/// A figure that can be drawn on any plotters backend, so one writer makes every format.
pub trait Drawing {
    /// The figure's size in pixels (the SVG's view box, the PDF's page in points).
    fn size(&self, style: &Style) -> (u32, u32);
    /// What the figure can honour of a [`Style`] (checked before it is drawn).
    fn accepts(&self) -> Accepts;
    /// Draw the whole figure on `root` (it is white and the caller presents it).
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        style: &Style,
    ) -> Result<(), String>;
}

/// The bytes of `figure` in `format`: SVG text, PNG drawn into an RGB buffer and encoded in
/// memory, or PDF converted from the SVG. Drawing never touches the file system; the caller
/// writes the bytes. The style is the caller's to check ([`Style::check`]).
pub fn render<D: Drawing>(figure: &D, format: Format, style: &Style) -> Result<Vec<u8>, String> {
    init();
    match format {
        Format::Svg => Ok(svg_text(figure, style)?.into_bytes()),
        Format::Pdf => pdf_bytes(&svg_text(figure, style)?),
        Format::Png => png_bytes(&pixels(figure, style)?, figure.size(style)),
    }
}

fn svg_text<D: Drawing>(figure: &D, style: &Style) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, figure.size(style)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        figure.draw(&root, style)?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// The family the embedded font declares itself as (what `usvg` matches `sans-serif` to).
const FONT_NAME: &str = "DejaVu Sans";

/// A PDF page of the SVG's size, its text in the embedded font (subset into the file), the
/// same bytes on every run (no dates are written).
fn pdf_bytes(svg: &str) -> Result<Vec<u8>, String> {
    use svg2pdf::usvg;
    let mut fonts = usvg::fontdb::Database::new();
    fonts.load_font_data(FONT.to_vec());
    fonts.set_sans_serif_family(FONT_NAME);
    let options = usvg::Options {
        font_family: FONT_NAME.to_string(),
        fontdb: std::sync::Arc::new(fonts),
        ..usvg::Options::default()
    };
    let tree = usvg::Tree::from_str(svg, &options).map_err(|e| format!("pdf: {e}"))?;
    svg2pdf::to_pdf(
        &tree,
        svg2pdf::ConversionOptions::default(),
        svg2pdf::PageOptions::default(),
    )
    .map_err(|e| format!("pdf: {e}"))
}

/// `figure` drawn into an RGB buffer (`3 × width × height` bytes, row by row).
pub fn pixels<D: Drawing>(figure: &D, style: &Style) -> Result<Vec<u8>, String> {
    init();
    let (w, h) = figure.size(style);
    let mut rgb = vec![255u8; 3 * w as usize * h as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        figure.draw(&root, style)?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(rgb)
}

/// Encode an RGB buffer of `size` pixels as PNG bytes, in memory (the `image` crate plotters
/// itself encodes with).
pub fn png_bytes(rgb: &[u8], size: (u32, u32)) -> Result<Vec<u8>, String> {
    use image::ImageEncoder;
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(rgb, size.0, size.1, image::ColorType::Rgb8)
        .map_err(|e| format!("png: {e}"))?;
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Square;

    impl Drawing for Square {
        fn size(&self, _: &Style) -> (u32, u32) {
            (40, 30)
        }
        fn accepts(&self) -> Accepts {
            Accepts {
                axes: vec![],
                equal: Ok(()),
                colour: false,
            }
        }
        fn draw<DB: DrawingBackend>(
            &self,
            root: &DrawingArea<DB, Shift>,
            _: &Style,
        ) -> Result<(), String> {
            use plotters::prelude::*;
            root.draw(&Rectangle::new([(10, 10), (20, 20)], RED.filled()))
                .map_err(|e| e.to_string())
        }
    }

    #[test]
    fn one_figure_renders_to_png_svg_and_pdf() {
        let style = Style::default();
        let png = render(&Square, Format::Png, &style).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let decoded = image::load_from_memory(&png).unwrap().to_rgb8();
        assert_eq!(decoded.dimensions(), (40, 30));
        assert_eq!(decoded.get_pixel(15, 15).0, [255, 0, 0]);
        assert_eq!(decoded.get_pixel(2, 2).0, [255, 255, 255]);
        let svg = String::from_utf8(render(&Square, Format::Svg, &style).unwrap()).unwrap();
        assert!(
            svg.contains("<svg") && svg.contains("width=\"40\""),
            "{svg}"
        );
        // A one-page PDF of the figure's size in points, the same bytes on every run.
        let pdf = render(&Square, Format::Pdf, &style).unwrap();
        assert!(pdf.starts_with(b"%PDF-"), "{:?}", &pdf[..8]);
        let text = String::from_utf8_lossy(&pdf);
        assert!(text.contains("/MediaBox [0 0 40 30]"), "{text}");
        assert_eq!(pdf, render(&Square, Format::Pdf, &style).unwrap());
        assert_eq!(Format::of(Path::new("f.PDF")), Some(Format::Pdf));
    }
}
