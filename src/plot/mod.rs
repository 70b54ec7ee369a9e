//! Shared ground for every figure: the embedded font (no system font lookup, so figures render
//! the same on any machine), the paper's colours, and writing a finished figure atomically.
//!
//! Owns styling and output only; each figure (trajectories, domain maps) lives with the
//! command that draws it. It must not compute trajectories or solve anything.

use std::path::Path;
use std::sync::Once;
use std::sync::atomic::{AtomicUsize, Ordering};

use plotters::style::{FontStyle, RGBColor};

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
            _ => None,
        }
    }
}

/// Write `bytes` to `path` atomically: a temporary file in the same folder, then a rename, so
/// a reader never sees half a file and a failure leaves any previous file intact.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Encode an RGB buffer of `size` pixels as PNG bytes with plotters' own encoder. It can only
/// write to a file, so it renders to a private file beside `near` (the eventual target) and
/// hands the bytes back for [`write_atomically`]; the private file is always removed.
pub fn png_bytes(near: &Path, rgb: &[u8], size: (u32, u32)) -> std::io::Result<Vec<u8>> {
    use plotters::prelude::{BitMapBackend, DrawingBackend};
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let dir = near
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let tmp = dir.join(format!(
        ".slipc-render.{}.{}.png",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let drawn = (|| {
        let mut backend = BitMapBackend::new(&tmp, size);
        backend
            .blit_bitmap((0, 0), size, rgb)
            .and_then(|()| backend.present())
            .map_err(|e| std::io::Error::other(e.to_string()))?;
        drop(backend);
        std::fs::read(&tmp)
    })();
    let _ = std::fs::remove_file(&tmp);
    drawn
}
