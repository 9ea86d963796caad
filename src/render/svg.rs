//! SVG output: one `<path>` per pen-down stroke, no fills, true millimetre page size,
//! strokes grouped per line of text, so that Inkscape, vpype and plotter tools read it as
//! single-line art.

use super::{RenderOptions, canvas};
use crate::ink::Ink;
use std::fmt::Write;
use svg::Document;
use svg::node::element::{Group, Path};

/// Number of decimals written for coordinates (1 µm).
const DECIMALS: usize = 3;

/// Format a coordinate compactly: fixed decimals, trailing zeros dropped.
fn num(v: f64) -> String {
    let s = format!("{v:.DECIMALS$}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

/// For each stroke, the line it belongs to (by the ink's line spans), if any.
pub fn stroke_lines(ink: &Ink) -> Vec<Option<usize>> {
    let mut out = vec![None; ink.strokes.len()];
    for (li, line) in ink.lines.iter().enumerate() {
        for r in &line.ranges {
            let end = (r.to.stroke + 1).min(out.len());
            for slot in out.iter_mut().take(end).skip(r.from.stroke) {
                if slot.is_none() {
                    *slot = Some(li);
                }
            }
        }
    }
    out
}

/// The SVG document for an ink.
pub fn to_string(ink: &Ink, opts: &RenderOptions) -> String {
    let (origin, page) = canvas(ink, opts.margin);
    let mut doc = Document::new()
        .set("width", format!("{}mm", num(page.width)))
        .set("height", format!("{}mm", num(page.height)))
        .set(
            "viewBox",
            format!("0 0 {} {}", num(page.width), num(page.height)),
        );
    let lines = stroke_lines(ink);
    let n_groups = ink.lines.len() + 1;
    let mut groups: Vec<Group> = (0..n_groups)
        .map(|g| {
            let id = if g < ink.lines.len() {
                format!("line-{}", g + 1)
            } else {
                "strokes".to_string()
            };
            Group::new()
                .set("id", id)
                .set("fill", "none")
                .set("stroke", "black")
                .set("stroke-width", num(opts.pen_width))
                .set("stroke-linecap", "round")
                .set("stroke-linejoin", "round")
        })
        .collect();
    for (i, stroke) in ink.strokes.iter().enumerate() {
        let Some(first) = stroke.points.first() else {
            continue;
        };
        let mut d = String::new();
        let _ = write!(
            d,
            "M{} {}",
            num(first.x - origin.x),
            num(first.y - origin.y)
        );
        if stroke.points.len() == 1 {
            // A dot: a zero-length segment, drawn as a round cap.
            d.push_str(" l0 0");
        }
        for p in &stroke.points[1..] {
            let _ = write!(d, " L{} {}", num(p.x - origin.x), num(p.y - origin.y));
        }
        let g = lines[i].unwrap_or(n_groups - 1);
        let group = std::mem::take(&mut groups[g]);
        groups[g] = group.add(Path::new().set("d", d));
    }
    for g in groups {
        if !g.get_children().is_empty() {
            doc = doc.add(g);
        }
    }
    doc.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Point;
    use crate::ink::{Page, Stroke};

    #[test]
    fn page_size_and_paths() {
        let mut ink = Ink::new();
        ink.page = Some(Page {
            width: 148.0,
            height: 105.0,
        });
        ink.strokes.push(Stroke::new(vec![
            Point::new(10.0, 20.0),
            Point::new(12.5, 20.25),
        ]));
        ink.strokes.push(Stroke::new(vec![Point::new(30.0, 40.0)]));
        let s = to_string(&ink, &RenderOptions::default());
        assert!(s.contains("width=\"148mm\""), "{s}");
        assert!(s.contains("viewBox=\"0 0 148 105\""), "{s}");
        assert!(s.contains("d=\"M10 20 L12.5 20.25\""), "{s}");
        assert!(s.contains("d=\"M30 40 l0 0\""), "{s}");
        assert!(!s.contains("fill=\"black\""));
        assert_eq!(s.matches("<path").count(), 2);
    }

    #[test]
    fn numbers_are_compact() {
        assert_eq!(num(1.0), "1");
        assert_eq!(num(-0.0001), "0");
        assert_eq!(num(2.1234), "2.123");
    }
}
