//! PNG previews: the ink drawn with a round pen of the given width on white paper.

use super::{RenderOptions, canvas};
use crate::error::{Error, Result};
use crate::ink::Ink;
use tiny_skia::{LineCap, LineJoin, Paint, PathBuilder, Pixmap, Stroke, Transform};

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
    paint.set_color_rgba8(20, 20, 40, 255);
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

/// Render the ink and encode it as PNG bytes.
pub fn to_png(ink: &Ink, opts: &RenderOptions) -> Result<Vec<u8>> {
    to_pixmap(ink, opts)?
        .encode_png()
        .map_err(|e| Error::Invalid(format!("PNG encoding failed: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Point;
    use crate::ink::{Page, Stroke};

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
