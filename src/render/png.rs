//! PNG previews: the ink drawn with a round pen of the given width on white paper.

use super::{RenderOptions, canvas};
use crate::error::{Error, Result};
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
        return Err(Error::Invalid(format!(
            "a {w}×{h} pixel image is too large; lower --dpi"
        )));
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
    for s in &ink.strokes {
        let Some(first) = s.points.first() else {
            continue;
        };
        let mut pb = PathBuilder::new();
        let (x0, y0) = to_px(*first);
        pb.move_to(x0, y0);
        if s.points.len() == 1 {
            pb.line_to(x0 + 0.01, y0);
        }
        for p in &s.points[1..] {
            let (x, y) = to_px(*p);
            pb.line_to(x, y);
        }
        if let Some(path) = pb.finish() {
            pixmap.stroke_path(&path, &paint, &stroke, Transform::identity(), None);
        }
    }
    Ok(pixmap)
}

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
