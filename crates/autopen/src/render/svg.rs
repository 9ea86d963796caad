//! SVG output: one `<path>` per pen-down stroke, no fills, true millimetre page size,
//! strokes grouped per line of text, so that Inkscape, vpype and plotter tools read it as
//! single-line art.

use super::{RenderOptions, canvas};
use crate::ink::Ink;

/// Number of decimals written for coordinates (1 µm).
const DECIMALS: usize = 3;

/// Format a coordinate compactly: fixed decimals, trailing zeros dropped.
fn num(v: f64) -> String {
    let mut s = String::new();
    push_num(&mut s, v);
    s
}

/// Append a coordinate to `out` with at most [`DECIMALS`] decimals, trailing zeros (and
/// a trailing point) dropped, `-0` written as `0`. Integer arithmetic, not `format!` with
/// a precision: that went through exact decimal expansion and took half the time of
/// writing a long text as SVG.
fn push_num(out: &mut String, v: f64) {
    const SCALE: f64 = 1000.0;
    const _: () = assert!(DECIMALS == 3, "SCALE must be 10^DECIMALS");
    let scaled = (v * SCALE).round();
    if !scaled.is_finite() || scaled.abs() >= 1e15 {
        // Out of integer range (or not a number): the slow, general way.
        let s = format!("{v:.DECIMALS$}");
        out.push_str(s.trim_end_matches('0').trim_end_matches('.'));
        return;
    }
    crate::decimal::push_fixed(out, scaled as i64, DECIMALS as u32);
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

/// The SVG document for an ink, written directly: the document is a fixed frame around
/// one path per stroke, and a tree of elements built and then printed took as long as the
/// synthesis of the text it showed.
pub fn to_string(ink: &Ink, opts: &RenderOptions) -> String {
    let (origin, page) = canvas(ink, opts.margin);
    let lines = stroke_lines(ink);
    let n_groups = ink.lines.len() + 1;
    // The paths of each group (a line of text, then strokes outside any line).
    let mut groups: Vec<String> = vec![String::new(); n_groups];
    for (i, stroke) in ink.strokes.iter().enumerate() {
        let Some(first) = stroke.points.first() else {
            continue;
        };
        let d = &mut groups[lines[i].unwrap_or(n_groups - 1)];
        d.reserve(16 * stroke.points.len() + 16);
        d.push_str("<path d=\"M");
        push_num(d, first.x - origin.x);
        d.push(' ');
        push_num(d, first.y - origin.y);
        if stroke.points.len() == 1 {
            // A dot: a zero-length segment, drawn as a round cap.
            d.push_str(" l0 0");
        }
        for p in &stroke.points[1..] {
            d.push_str(" L");
            push_num(d, p.x - origin.x);
            d.push(' ');
            push_num(d, p.y - origin.y);
        }
        d.push_str("\"/>\n");
    }
    let mut out = String::with_capacity(groups.iter().map(String::len).sum::<usize>() + 512);
    let (w, h) = (num(page.width), num(page.height));
    out.push_str(&format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}mm\" height=\"{h}mm\" viewBox=\"0 0 {w} {h}\">\n"
    ));
    for (g, paths) in groups.iter().enumerate() {
        if paths.is_empty() {
            continue;
        }
        let id = if g < ink.lines.len() {
            format!("line-{}", g + 1)
        } else {
            "strokes".to_string()
        };
        out.push_str(&format!(
            "<g id=\"{id}\" fill=\"none\" stroke=\"black\" stroke-width=\"{}\" stroke-linecap=\"round\" stroke-linejoin=\"round\">\n",
            num(opts.pen_width)
        ));
        out.push_str(paths);
        out.push_str("</g>\n");
    }
    out.push_str("</svg>\n");
    out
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
        assert_eq!(num(-12.5), "-12.5");
        assert_eq!(num(0.05), "0.05");
        assert_eq!(num(-0.007), "-0.007");
        assert_eq!(num(100.0), "100");
        assert_eq!(num(1e300), format!("{:.0}", 1e300));
    }

    #[test]
    fn numbers_match_fixed_precision_formatting() {
        // Away from exact ties, the integer formatter writes what `{:.3}` does.
        let mut x = -250.0;
        while x < 250.0 {
            let v: f64 = x + 0.000_123;
            let slow = format!("{v:.3}");
            let slow = slow.trim_end_matches('0').trim_end_matches('.');
            let slow = if slow == "-0" { "0" } else { slow };
            assert_eq!(num(v), slow, "{v}");
            x += 0.0173;
        }
    }
}
