//! Turning an `Ink` into files people look at: SVG (single-line strokes for plotters and
//! vector editors), PNG previews, and the native JSON. The format follows the extension.

pub mod png;
pub mod svg;

use crate::error::{Error, Result, Setting};
use crate::geom::{Point, Rect};
use crate::ink::{Ink, Page};
use std::path::Path;

/// How to draw ink.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// Pen width in millimetres.
    pub pen_width: f64,
    /// PNG resolution, dots per inch.
    pub dpi: f64,
    /// Margin around the ink when it has no page of its own, mm.
    pub margin: f64,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            pen_width: 0.4,
            dpi: 150.0,
            margin: 5.0,
        }
    }
}

impl RenderOptions {
    /// The lowest and highest PNG resolution, dpi (under 10 a letter is a pixel; over
    /// 2400 an A4 page is a gigapixel image).
    pub const DPI: std::ops::RangeInclusive<f64> = 10.0..=2400.0;
    /// The thinnest and widest pen, mm.
    pub const PEN_WIDTH: std::ops::RangeInclusive<f64> = 0.01..=10.0;

    /// An [`Error::OutOfRange`] naming the setting when a value is out of its range (or
    /// not a number).
    pub fn validate(&self) -> Result<()> {
        if !Self::DPI.contains(&self.dpi) {
            return Err(Error::out_of_range(Setting::Dpi, self.dpi, &Self::DPI));
        }
        if !Self::PEN_WIDTH.contains(&self.pen_width) {
            return Err(Error::out_of_range(
                Setting::PenWidth,
                self.pen_width,
                &Self::PEN_WIDTH,
            ));
        }
        if !(self.margin.is_finite() && self.margin >= 0.0) {
            return Err(Error::Invalid(format!(
                "margin {}: must be 0 mm or more",
                self.margin
            )));
        }
        Ok(())
    }
}

/// The output formats, chosen by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Scalable vector graphics.
    Svg,
    /// Raster preview.
    Png,
    /// Native `autopen-ink` JSON.
    Json,
}

impl Format {
    /// The format a file name asks for (`None` for an unknown extension).
    pub fn from_path(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "svg" => Some(Format::Svg),
            "png" => Some(Format::Png),
            "json" => Some(Format::Json),
            _ => None,
        }
    }
}

/// The drawing area of an ink: its page when it has one, else its bounds plus a margin,
/// as `(origin, page)`, the origin being the page's top-left in ink coordinates.
pub fn canvas(ink: &Ink, margin: f64) -> (Point, Page) {
    match ink.page {
        Some(page) => (Point::ZERO, page),
        None => {
            let b: Rect = ink.bounds();
            if b.is_empty() {
                return (
                    Point::ZERO,
                    Page {
                        width: 2.0 * margin.max(1.0),
                        height: 2.0 * margin.max(1.0),
                    },
                );
            }
            let origin = b.min - Point::new(margin, margin);
            (
                origin,
                Page {
                    width: b.width() + 2.0 * margin,
                    height: b.height() + 2.0 * margin,
                },
            )
        }
    }
}

/// Encode the ink in the given format.
pub fn encode(ink: &Ink, format: Format, opts: &RenderOptions) -> Result<Vec<u8>> {
    opts.validate()?;
    match format {
        Format::Svg => Ok(svg::to_string(ink, opts).into_bytes()),
        Format::Png => png::to_png(ink, opts),
        Format::Json => Ok(crate::ink::json::to_string(ink).into_bytes()),
    }
}

/// The file of page `k` (0-based) of a text written to `out`: `out` itself for the first
/// page, `name-2.ext`, `name-3.ext`, … for the next (pages are written as they are laid
/// out, before their number is known).
pub fn page_path(out: &Path, k: usize) -> std::path::PathBuf {
    if k == 0 {
        return out.to_path_buf();
    }
    let stem = out.file_stem().and_then(|s| s.to_str()).unwrap_or("page");
    let name = match out.extension().and_then(|e| e.to_str()) {
        Some(ext) => format!("{stem}-{}.{ext}", k + 1),
        None => format!("{stem}-{}", k + 1),
    };
    out.with_file_name(name)
}

/// Write the ink to `path` in the format its extension names.
pub fn save(ink: &Ink, path: &Path, opts: &RenderOptions) -> Result<()> {
    let format = Format::from_path(path).ok_or_else(|| {
        Error::Invalid(format!(
            "{}: unknown output format (use .svg, .png or .json)",
            path.display()
        ))
    })?;
    crate::error::write_file(path, encode(ink, format, opts)?)
}
