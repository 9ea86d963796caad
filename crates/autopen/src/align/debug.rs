//! Pictures of an alignment for `--debug`: every aligned line drawn with each letter's ink
//! in its own colour (neighbours never share one) and the ink of words left out in light
//! grey, so that a wrong cut or a rejected word shows at a glance.

use crate::error::{Error, Result};
use crate::geom::Point;
use crate::ink::{Ink, PointRef, SegmentKind};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use tiny_skia::{LineCap, LineJoin, Paint, PathBuilder, Pixmap, Stroke, Transform};

/// Letter colours, cycled in text order.
const COLOURS: [(u8, u8, u8); 6] = [
    (214, 39, 40),
    (31, 119, 180),
    (44, 160, 44),
    (148, 103, 189),
    (255, 127, 14),
    (23, 190, 207),
];
/// Pixels per millimetre of the pictures.
const SCALE: f32 = 8.0;

/// Draw every line of `ink` that has aligned words into `dir` as
/// `align-<name>-line<k>.png`; returns the files written.
pub fn write_line_pictures(ink: &Ink, name: &str, dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let colour = point_colours(ink);
    let mut out = Vec::new();
    for (l, line) in ink.lines.iter().enumerate() {
        if !ink.words.iter().any(|w| w.line == Some(l)) {
            continue;
        }
        let strokes = super::line_strokes(ink, &line.ranges);
        let png = draw(ink, &strokes, &colour)?;
        let path = dir.join(format!("align-{name}-line{}.png", l + 1));
        std::fs::write(&path, png).map_err(|e| Error::io(&path, e))?;
        out.push(path);
    }
    Ok(out)
}

/// The colour of every point of a letter inside a word.
fn point_colours(ink: &Ink) -> HashMap<PointRef, (u8, u8, u8)> {
    let mut out = HashMap::new();
    for s in &ink.segments {
        if s.kind != SegmentKind::Char || s.word.is_none() {
            continue;
        }
        let c = COLOURS[s.index % COLOURS.len()];
        for r in &s.ranges {
            for st in r.from.stroke..=r.to.stroke {
                let n = ink.strokes.get(st).map_or(0, |x| x.points.len());
                let a = if st == r.from.stroke { r.from.point } else { 0 };
                let b = if st == r.to.stroke { r.to.point + 1 } else { n };
                for p in a..b.min(n) {
                    out.insert(PointRef::new(st, p), c);
                }
            }
        }
    }
    out
}

/// One line's strokes as PNG bytes, segment by segment in its points' colours.
fn draw(ink: &Ink, strokes: &[usize], colour: &HashMap<PointRef, (u8, u8, u8)>) -> Result<Vec<u8>> {
    let b = crate::geom::polyline::bounds(strokes.iter().flat_map(|&s| &ink.strokes[s].points));
    let margin = 2.0;
    let w = (((b.width() + 2.0 * margin) as f32) * SCALE)
        .ceil()
        .clamp(1.0, 8000.0) as u32;
    let h = (((b.height() + 2.0 * margin) as f32) * SCALE)
        .ceil()
        .clamp(1.0, 8000.0) as u32;
    let mut pixmap =
        Pixmap::new(w, h).ok_or_else(|| Error::Invalid(format!("cannot make a {w}×{h} image")))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    let pen = Stroke {
        width: 2.0,
        line_cap: LineCap::Round,
        line_join: LineJoin::Round,
        ..Stroke::default()
    };
    let to_px = |p: Point| {
        (
            ((p.x - b.min.x + margin) as f32) * SCALE,
            ((p.y - b.min.y + margin) as f32) * SCALE,
        )
    };
    for &s in strokes {
        let pts = &ink.strokes[s].points;
        for i in 0..pts.len() {
            let (r, g, bl) = colour
                .get(&PointRef::new(s, i))
                .copied()
                .unwrap_or((190, 190, 190));
            let mut paint = Paint::default();
            paint.set_color_rgba8(r, g, bl, 255);
            paint.anti_alias = true;
            let (x0, y0) = to_px(pts[i]);
            let (x1, y1) = to_px(pts[(i + 1).min(pts.len() - 1)]);
            let mut pb = PathBuilder::new();
            pb.move_to(x0, y0);
            pb.line_to(x1 + 0.01, y1);
            if let Some(path) = pb.finish() {
                pixmap.stroke_path(&path, &paint, &pen, Transform::identity(), None);
            }
        }
    }
    pixmap
        .encode_png()
        .map_err(|e| Error::Invalid(format!("PNG encoding failed: {e}")))
}
