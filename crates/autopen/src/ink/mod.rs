//! `Ink`: handwriting as pen-down strokes of points in millimetres, with labelled segments
//! (characters and ligatures) over point ranges, grouped into words and lines.
//!
//! Every source of handwriting (UNIPEN, UJI Pen Characters, InkML, the native JSON format, scanned
//! sheets, synthesis) produces an `Ink`; every consumer (training, rendering, G-code) reads
//! one. Coordinates are page millimetres with y pointing down.

pub mod inkml;
pub mod json;
pub mod read;
pub mod svg_in;
pub mod ujipen;
pub mod unipen;

use crate::geom::{Affine, Point, Rect};
use serde::{Deserialize, Serialize};

/// The largest coordinate magnitude, in millimetres, any reader accepts (10 m). Handwriting
/// lives within a page; a value beyond this is a corrupt number (`1e308`), and letting it
/// through overflows the geometry of training and synthesis into infinities and NaNs.
pub const MAX_COORD_MM: f64 = 1e4;

/// One pen-down trajectory.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Stroke {
    /// The points in writing order, millimetres.
    pub points: Vec<Point>,
    /// Time stamps in milliseconds, one per point, where the source recorded them.
    #[serde(default, skip_serializing_if = "Option::is_none", rename = "t")]
    pub times: Option<Vec<f64>>,
}

impl Stroke {
    /// A stroke without time stamps.
    pub fn new(points: Vec<Point>) -> Self {
        Stroke {
            points,
            times: None,
        }
    }
}

/// A position in an `Ink`: point `point` of stroke `stroke`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(from = "[usize; 2]", into = "[usize; 2]")]
pub struct PointRef {
    /// Stroke index.
    pub stroke: usize,
    /// Point index inside the stroke.
    pub point: usize,
}

impl PointRef {
    /// A position from its stroke and point index.
    pub const fn new(stroke: usize, point: usize) -> Self {
        PointRef { stroke, point }
    }
}

impl From<[usize; 2]> for PointRef {
    fn from(a: [usize; 2]) -> Self {
        PointRef::new(a[0], a[1])
    }
}

impl From<PointRef> for [usize; 2] {
    fn from(p: PointRef) -> Self {
        [p.stroke, p.point]
    }
}

/// An inclusive run of points from `from` to `to`, possibly across several strokes
/// (the rest of `from`'s stroke, every stroke in between, and `to`'s stroke up to `to`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(from = "[PointRef; 2]", into = "[PointRef; 2]")]
pub struct Range {
    /// First point, inclusive.
    pub from: PointRef,
    /// Last point, inclusive.
    pub to: PointRef,
}

impl Range {
    /// A range from its ends (inclusive).
    pub const fn new(from: PointRef, to: PointRef) -> Self {
        Range { from, to }
    }

    /// All of stroke `s`, given its length.
    pub fn whole_stroke(s: usize, len: usize) -> Self {
        Range::new(PointRef::new(s, 0), PointRef::new(s, len.saturating_sub(1)))
    }
}

impl From<[PointRef; 2]> for Range {
    fn from(a: [PointRef; 2]) -> Self {
        Range::new(a[0], a[1])
    }
}

impl From<Range> for [PointRef; 2] {
    fn from(r: Range) -> Self {
        [r.from, r.to]
    }
}

/// What a segment labels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SegmentKind {
    /// A character; `text` holds it.
    Char,
    /// The joining trajectory between two characters written without a pen lift.
    Ligature,
}

/// A labelled part of the ink: a character or a ligature.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// Character or ligature.
    pub kind: SegmentKind,
    /// The character (for a ligature: the two characters it joins, when known).
    pub text: String,
    /// Position of the character in the ink's text, counted in characters; for a ligature,
    /// the position of the character it leaves.
    pub index: usize,
    /// The points, in writing order; several ranges when a stroke was written later
    /// (an i-dot after the word).
    pub ranges: Vec<Range>,
    /// The word this segment belongs to (index into `Ink::words`), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub word: Option<usize>,
}

/// A word or a line: a text over a set of point ranges.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Span {
    /// The text of the word or line.
    pub text: String,
    /// Position of its first character in the ink's text.
    pub index: usize,
    /// The points it covers.
    pub ranges: Vec<Range>,
    /// The line this word belongs to (index into `Ink::lines`), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line: Option<usize>,
}

/// How a session was written, as the source declares it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Hand {
    /// Printed (separate) letter forms.
    Printed,
    /// Cursive letter forms.
    Cursive,
    /// Both, or unknown mixture.
    Mixed,
}

/// Page size in millimetres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Page {
    /// Width, mm.
    pub width: f64,
    /// Height, mm.
    pub height: f64,
}

/// Handwriting: strokes, their labels, and where they came from.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Ink {
    /// Who wrote it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub writer: Option<String>,
    /// Printed or cursive session, where the source says.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hand: Option<Hand>,
    /// Where the ink came from (file, dataset), for credit and debugging.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// The license of the source data.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub license: Option<String>,
    /// The page the ink is laid out on, when it is a page.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub page: Option<Page>,
    /// The text the segments' `index` fields count into.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub text: Option<String>,
    /// Pen-down strokes in writing order.
    pub strokes: Vec<Stroke>,
    /// Character and ligature segments.
    #[serde(default)]
    pub segments: Vec<Segment>,
    /// Words.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub words: Vec<Span>,
    /// Lines of text.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lines: Vec<Span>,
}

impl Ink {
    /// An empty ink.
    pub fn new() -> Self {
        Ink::default()
    }

    /// Total number of points.
    pub fn point_count(&self) -> usize {
        self.strokes.iter().map(|s| s.points.len()).sum()
    }

    /// Bounding box of all points.
    pub fn bounds(&self) -> Rect {
        crate::geom::polyline::bounds(self.strokes.iter().flat_map(|s| &s.points))
    }

    /// Apply an affine map to every point.
    pub fn transform(&mut self, m: &Affine) {
        for s in &mut self.strokes {
            for p in &mut s.points {
                *p = m.apply(*p);
            }
        }
    }

    /// The points of a range, one slice per stroke it touches, in order. Out-of-range
    /// references are clipped (use [`Ink::check`] to reject them).
    pub fn range_pieces(&self, r: &Range) -> Vec<&[Point]> {
        let mut out = Vec::new();
        let last_stroke = r.to.stroke.min(self.strokes.len().saturating_sub(1));
        for s in r.from.stroke..=last_stroke {
            let Some(stroke) = self.strokes.get(s) else {
                break;
            };
            let n = stroke.points.len();
            if n == 0 {
                continue;
            }
            let a = if s == r.from.stroke { r.from.point } else { 0 };
            let b = if s == r.to.stroke {
                r.to.point.min(n - 1)
            } else {
                n - 1
            };
            if a <= b && a < n {
                out.push(&stroke.points[a..=b]);
            }
        }
        out
    }

    /// The pen-down pieces of a segment or span (all its ranges), in writing order.
    pub fn pieces(&self, ranges: &[Range]) -> Vec<&[Point]> {
        ranges.iter().flat_map(|r| self.range_pieces(r)).collect()
    }

    /// Check that every range refers to existing points and runs forwards.
    pub fn check(&self) -> Result<(), String> {
        let check_ranges = |what: &str, i: usize, ranges: &[Range]| -> Result<(), String> {
            for r in ranges {
                for p in [r.from, r.to] {
                    let ok = self
                        .strokes
                        .get(p.stroke)
                        .is_some_and(|s| p.point < s.points.len());
                    if !ok {
                        return Err(format!(
                            "{what}[{i}]: point [{}, {}] does not exist ({} strokes)",
                            p.stroke,
                            p.point,
                            self.strokes.len()
                        ));
                    }
                }
                if r.to < r.from {
                    return Err(format!("{what}[{i}]: range runs backwards"));
                }
            }
            Ok(())
        };
        for (i, s) in self.segments.iter().enumerate() {
            check_ranges("segments", i, &s.ranges)?;
            if let Some(w) = s.word
                && w >= self.words.len()
            {
                return Err(format!("segments[{i}]: word {w} does not exist"));
            }
        }
        for (i, w) in self.words.iter().enumerate() {
            check_ranges("words", i, &w.ranges)?;
            if let Some(l) = w.line
                && l >= self.lines.len()
            {
                return Err(format!("words[{i}]: line {l} does not exist"));
            }
        }
        for (i, l) in self.lines.iter().enumerate() {
            check_ranges("lines", i, &l.ranges)?;
        }
        for (i, s) in self.strokes.iter().enumerate() {
            if let Some(t) = &s.times
                && t.len() != s.points.len()
            {
                return Err(format!(
                    "strokes[{i}]: {} time stamps for {} points",
                    t.len(),
                    s.points.len()
                ));
            }
            if let Some(p) = s.points.iter().find(|p| !p.is_finite()) {
                return Err(format!("strokes[{i}]: point {p:?} is not a finite number"));
            }
            if let Some(p) = s
                .points
                .iter()
                .find(|p| p.x.abs() > MAX_COORD_MM || p.y.abs() > MAX_COORD_MM)
            {
                return Err(format!(
                    "strokes[{i}]: point ({}, {}) mm is absurdly far out (beyond {MAX_COORD_MM} mm)",
                    crate::error::show_number(p.x),
                    crate::error::show_number(p.y)
                ));
            }
            if let Some(t) = s
                .times
                .as_ref()
                .and_then(|t| t.iter().find(|t| !t.is_finite()))
            {
                return Err(format!(
                    "strokes[{i}]: time stamp {t} is not a finite number"
                ));
            }
        }
        if let Some(p) = &self.page
            && !(p.width.is_finite() && p.height.is_finite() && p.width > 0.0 && p.height > 0.0)
        {
            return Err(format!(
                "page: {} x {} mm is not a positive finite size",
                p.width, p.height
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Ink {
        let mut ink = Ink::new();
        ink.strokes.push(Stroke::new(vec![
            Point::new(0.0, 0.0),
            Point::new(1.0, 0.0),
            Point::new(2.0, 0.0),
        ]));
        ink.strokes.push(Stroke::new(vec![
            Point::new(0.0, 1.0),
            Point::new(1.0, 1.0),
        ]));
        ink
    }

    #[test]
    fn pieces_across_strokes() {
        let ink = sample();
        let r = Range::new(PointRef::new(0, 1), PointRef::new(1, 0));
        let pieces = ink.range_pieces(&r);
        assert_eq!(pieces.len(), 2);
        assert_eq!(pieces[0].len(), 2);
        assert_eq!(pieces[1], &[Point::new(0.0, 1.0)]);
    }

    #[test]
    fn check_rejects_bad_references() {
        let mut ink = sample();
        ink.segments.push(Segment {
            kind: SegmentKind::Char,
            text: "a".into(),
            index: 0,
            ranges: vec![Range::new(PointRef::new(0, 0), PointRef::new(2, 0))],
            word: None,
        });
        assert!(ink.check().unwrap_err().contains("segments[0]"));
        ink.segments[0].ranges[0].to = PointRef::new(1, 1);
        assert!(ink.check().is_ok());
    }
}
