//! PNG previews: the ink drawn with a round pen of the given width on white paper.

use super::{RenderOptions, canvas};
use crate::error::{Error, Result, Setting};
use crate::ink::Ink;
use tiny_skia::{LineCap, LineJoin, Paint, PathBuilder, Pixmap, Stroke, Transform};

/// The ink's colour (a dark blue-black), drawn on white.
const INK: [u8; 3] = [20, 20, 40];

/// The largest image side we render, in pixels (a sanity limit against absurd `--dpi`).
pub const MAX_SIDE: u32 = 20_000;

/// Render the ink to an RGBA pixmap at `opts.dpi`.
pub fn to_pixmap(ink: &Ink, opts: &RenderOptions) -> Result<Pixmap> {
    let (origin, page) = canvas(ink, opts.margin);
    let px_per_mm = opts.dpi / 25.4;
    let w = (page.width * px_per_mm).ceil().max(1.0) as u32;
    let h = (page.height * px_per_mm).ceil().max(1.0) as u32;
    if w > MAX_SIDE || h > MAX_SIDE {
        return Err(Error::Setting {
            what: Setting::Dpi,
            message: format!(
                "a {w}×{h} pixel image is too large (at most {MAX_SIDE} pixels a side at {} dpi)",
                opts.dpi
            ),
        });
    }
    let mut pixmap =
        Pixmap::new(w, h).ok_or_else(|| Error::Invalid(format!("cannot make a {w}×{h} image")))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    let mut paint = Paint::default();
    paint.set_color_rgba8(INK[0], INK[1], INK[2], 255);
    paint.anti_alias = true;
    let stroke = Stroke {
        width: (opts.pen_width * px_per_mm).max(1.0) as f32,
        line_cap: LineCap::Round,
        line_join: LineJoin::Round,
        ..Stroke::default()
    };
    let to_px = |p: crate::geom::Point| {
        (
            ((p.x - origin.x) * px_per_mm) as f32,
            ((p.y - origin.y) * px_per_mm) as f32,
        )
    };
    // A point that moves the line by under a twentieth of a pixel changes no pixel's
    // coverage that the eye (or the 8-bit palette) could tell, and every segment costs the
    // anti-aliased line drawing its caps: a page shrunk to a contact sheet's thumbnail has
    // dozens of points per pixel.
    let tol_mm = SUBPIXEL / px_per_mm;
    for s in &ink.strokes {
        let Some(first) = s.points.first() else {
            continue;
        };
        let points = crate::geom::polyline::simplify(&s.points, tol_mm);
        let mut pb = PathBuilder::new();
        let (x0, y0) = to_px(*first);
        pb.move_to(x0, y0);
        if points.len() == 1 {
            pb.line_to(x0 + 0.01, y0);
        }
        for p in &points[1..] {
            let (x, y) = to_px(*p);
            pb.line_to(x, y);
        }
        if let Some(path) = pb.finish() {
            pixmap.stroke_path(&path, &paint, &stroke, Transform::identity(), None);
        }
    }
    Ok(pixmap)
}

/// Largest distance (pixels) a stroke's drawn line may move from its points when points
/// are left out for drawing.
const SUBPIXEL: f64 = 0.05;

/// Render the ink and encode it as PNG bytes (see [`encode_indexed`]).
pub fn to_png(ink: &Ink, opts: &RenderOptions) -> Result<Vec<u8>> {
    encode_indexed(&to_pixmap(ink, opts)?)
}

/// Encode a pixmap drawn by [`to_pixmap`] as an 8-bit palette PNG. One ink colour drawn
/// over white (source-over, anti-aliased) leaves every pixel on the blend `white (1 − a) +
/// ink a`, so a palette of 256 coverages `a` holds every colour within two levels (the renderer rounds each channel on its own), and
/// a quarter of the RGBA data goes through the compressor (a contact sheet of 48 pages
/// encodes several times faster, and the file is smaller).
fn encode_indexed(pm: &Pixmap) -> Result<Vec<u8>> {
    let blend = |c: u8, a: f64| (255.0 + (f64::from(c) - 255.0) * a).round() as u8;
    let palette: Vec<u8> = (0..256)
        .flat_map(|k| {
            let a = f64::from(k) / 255.0;
            INK.map(|c| blend(c, a))
        })
        .collect();
    // the coverage from the red channel, which runs from 255 (paper) to INK[0] (ink)
    let span = f64::from(255 - INK[0]);
    let indices: Vec<u8> = pm
        .pixels()
        .iter()
        .map(|p| (f64::from(255 - p.red()) / span * 255.0).round().min(255.0) as u8)
        .collect();
    let fail = |e: String| Error::Invalid(format!("PNG encoding failed: {e}"));
    let mut out = Vec::new();
    {
        let mut enc = ::png::Encoder::new(&mut out, pm.width(), pm.height());
        enc.set_color(::png::ColorType::Indexed);
        enc.set_depth(::png::BitDepth::Eight);
        enc.set_palette(palette);
        enc.set_compression(::png::Compression::Fast);
        let mut w = enc.write_header().map_err(|e| fail(e.to_string()))?;
        w.write_image_data(&indices)
            .map_err(|e| fail(e.to_string()))?;
        w.finish().map_err(|e| fail(e.to_string()))?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Point;
    use crate::ink::{Page, Stroke};

    /// The ink's darkness: the sum of every pixel's coverage.
    fn darkness(pm: &Pixmap) -> f64 {
        pm.pixels()
            .iter()
            .map(|p| 255.0 - f64::from(p.demultiply().green()))
            .sum()
    }

    #[test]
    fn points_are_left_out_only_where_no_pixel_could_tell() {
        let opts = RenderOptions {
            dpi: 254.0, // 10 px per mm
            pen_width: 0.1,
            margin: 0.0,
        };
        let page = Page {
            width: 22.0,
            height: 4.0,
        };
        let line = |f: &dyn Fn(f64) -> f64, step: f64| {
            let mut ink = Ink::new();
            ink.page = Some(page);
            let n = (20.0 / step) as usize;
            let pts = (0..=n)
                .map(|k| {
                    let x = 1.0 + k as f64 * step;
                    Point::new(x, 2.0 + f(x))
                })
                .collect();
            ink.strokes.push(Stroke::new(pts));
            to_pixmap(&ink, &opts).unwrap()
        };
        // a zigzag of half a pixel either way, every pixel: drawn, not straightened
        let zig = |x: f64| {
            if ((x * 10.0).round() as i64) % 2 == 0 {
                0.05
            } else {
                -0.05
            }
        };
        let straight = darkness(&line(&|_| 0.0, 0.1));
        let zigzag = darkness(&line(&zig, 0.1));
        assert!(
            (zigzag - straight).abs() > 0.05 * straight,
            "{zigzag} {straight}"
        );
        // a straight line in ten thousand points draws as the line in a few
        let dense = darkness(&line(&|_| 0.0, 0.002));
        assert!(
            (dense - straight).abs() < 0.01 * straight,
            "{dense} {straight}"
        );
    }

    #[test]
    fn the_palette_png_decodes_to_the_drawn_colours_within_two_levels() {
        let mut ink = Ink::new();
        ink.page = Some(Page {
            width: 30.0,
            height: 20.0,
        });
        for k in 0..6 {
            let y = 3.0 + 2.7 * f64::from(k);
            ink.strokes.push(Stroke::new(vec![
                Point::new(2.0, y),
                Point::new(28.0, y + 3.1),
                Point::new(15.0, 1.0),
            ]));
        }
        let opts = RenderOptions {
            dpi: 300.0,
            pen_width: 0.4,
            margin: 0.0,
        };
        let pm = to_pixmap(&ink, &opts).unwrap();
        let png = to_png(&ink, &opts).unwrap();
        let back = image::load_from_memory(&png).unwrap().to_rgba8();
        assert_eq!((back.width(), back.height()), (pm.width(), pm.height()));
        let mut worst = 0;
        let mut inked = 0;
        for (p, q) in pm.pixels().iter().zip(back.pixels()) {
            let want = [p.red(), p.green(), p.blue()];
            for (w, got) in want.iter().zip(&q.0) {
                worst = worst.max(w.abs_diff(*got));
            }
            inked += usize::from(p.red() < 128);
        }
        assert!(inked > 500, "{inked} dark pixels");
        assert!(worst <= 2, "a colour is {worst} levels off");
    }

    #[test]
    fn draws_dark_pixels_where_the_ink_is() {
        let mut ink = Ink::new();
        ink.page = Some(Page {
            width: 20.0,
            height: 10.0,
        });
        ink.strokes.push(Stroke::new(vec![
            Point::new(2.0, 5.0),
            Point::new(18.0, 5.0),
        ]));
        let opts = RenderOptions {
            dpi: 254.0,
            pen_width: 0.5,
            margin: 0.0,
        };
        let pm = to_pixmap(&ink, &opts).unwrap();
        assert_eq!((pm.width(), pm.height()), (200, 100));
        let at = |x: u32, y: u32| pm.pixel(x, y).unwrap().red();
        assert!(at(100, 50) < 100, "line pixel should be dark");
        assert_eq!(at(100, 10), 255, "paper pixel should be white");
    }
}
