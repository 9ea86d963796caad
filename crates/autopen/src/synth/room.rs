//! The room between pieces of ink, for the page layout's guarantees: the gap between two
//! words (the shortest distance between their ink, as a reader sees the space between a
//! slanted word's strokes), the widest gap between the letters of a word (a word gap must
//! stand out from it), and how far a line must move down so that none of its ink comes
//! near the line above (column by column, so that a long descender may hang into the next
//! line wherever that line has no ink under it).

use super::word::{Piece, WordShape};
use crate::geom::Point;
use crate::geom::polyline::point_segment_distance;

/// Whether segments `a0 a1` and `b0 b1` cross.
fn crosses(a0: Point, a1: Point, b0: Point, b1: Point) -> bool {
    let side = |p: Point, q: Point, r: Point| (q - p).cross(r - p);
    let (d1, d2) = (side(b0, b1, a0), side(b0, b1, a1));
    let (d3, d4) = (side(a0, a1, b0), side(a0, a1, b1));
    d1 * d2 < 0.0 && d3 * d4 < 0.0
}

/// The distance between segments `a0 a1` and `b0 b1`.
fn segment_distance(a0: Point, a1: Point, b0: Point, b1: Point) -> f64 {
    if crosses(a0, a1, b0, b1) {
        return 0.0;
    }
    point_segment_distance(a0, b0, b1)
        .min(point_segment_distance(a1, b0, b1))
        .min(point_segment_distance(b0, a0, a1))
        .min(point_segment_distance(b1, a0, a1))
}

/// The segments of some polylines (a lone point as a segment of no length) that reach
/// into the band `lo..hi` of x.
fn segments_in(lines: &[&[Point]], lo: f64, hi: f64) -> Vec<(Point, Point)> {
    let mut out = Vec::new();
    for line in lines {
        if line.len() == 1 {
            out.push((line[0], line[0]));
        }
        for w in line.windows(2) {
            if w[0].x.max(w[1].x) >= lo && w[0].x.min(w[1].x) <= hi {
                out.push((w[0], w[1]));
            }
        }
    }
    out
}

/// The shortest distance between two inks (polylines), looked for up to `reach` beyond
/// where the other ends: `reach` when they are further apart than that.
pub fn ink_gap(a: &[&[Point]], b: &[&[Point]], reach: f64) -> f64 {
    let max_x = |l: &[&[Point]]| {
        l.iter()
            .flat_map(|s| s.iter())
            .map(|p| p.x)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let min_x = |l: &[&[Point]]| {
        l.iter()
            .flat_map(|s| s.iter())
            .map(|p| p.x)
            .fold(f64::INFINITY, f64::min)
    };
    let (a_right, b_left) = (max_x(a), min_x(b));
    let sa = segments_in(a, b_left - reach, f64::INFINITY);
    let sb = segments_in(b, f64::NEG_INFINITY, a_right + reach);
    let mut best = reach;
    for &(a0, a1) in &sa {
        for &(b0, b1) in &sb {
            // Boxes further apart than the best so far cannot come closer.
            if a0.x.min(a1.x) - b0.x.max(b1.x) > best
                || b0.x.min(b1.x) - a0.x.max(a1.x) > best
                || a0.y.min(a1.y) - b0.y.max(b1.y) > best
                || b0.y.min(b1.y) - a0.y.max(a1.y) > best
            {
                continue;
            }
            best = best.min(segment_distance(a0, a1, b0, b1));
        }
    }
    best
}

/// The points of a character's pieces in a word.
fn piece_points<'a>(shape: &'a WordShape, pieces: &[Piece]) -> Vec<&'a [Point]> {
    pieces
        .iter()
        .filter_map(|&(s, a, b)| shape.strokes.get(s)?.get(a..=b))
        .collect()
}

/// The widest gap between neighbouring letters or digits of a composed word, in its own
/// units (x-heights): what the gap after it must stand out from. Marks are left out (the
/// room before a full stop is punctuation's), and so are joined pairs (their gap is the
/// joining stroke). 0 for a word of fewer than two letters.
pub fn widest_letter_gap(shape: &WordShape, chars: &[char]) -> f64 {
    let mut widest: f64 = 0.0;
    for k in 1..shape.chars.len() {
        let letters = chars
            .get(k - 1..=k)
            .is_some_and(|p| p.iter().all(|c| c.is_alphanumeric()));
        if !letters || shape.joined.get(k - 1).copied().unwrap_or(false) {
            continue;
        }
        let (a, b) = (
            piece_points(shape, &shape.chars[k - 1]),
            piece_points(shape, &shape.chars[k]),
        );
        if !a.is_empty() && !b.is_empty() {
            widest = widest.max(ink_gap(&a, &b, 4.0));
        }
    }
    widest
}

/// The lowest (`bottom`) or highest (`top`) ink in columns of x, page mm (y down).
#[derive(Clone, Debug)]
pub struct Profile {
    /// Left edge of the first column.
    origin: f64,
    /// Column width.
    bin: f64,
    /// Per column, the extreme y (NaN where there is no ink).
    values: Vec<f64>,
}

impl Profile {
    /// The profile of some polylines, columns `bin` wide from `origin` to `end`; each
    /// segment is followed in steps of half a column so that none is missed.
    pub fn of(lines: &[&[Point]], origin: f64, end: f64, bin: f64, bottom: bool) -> Profile {
        let n = (((end - origin) / bin).ceil().max(0.0) as usize) + 1;
        let mut p = Profile {
            origin,
            bin,
            values: vec![f64::NAN; n],
        };
        for line in lines {
            for (k, &q) in line.iter().enumerate() {
                let prev = if k > 0 { line[k - 1] } else { q };
                let steps = ((prev.dist(q) / (0.5 * bin)).ceil() as usize).max(1);
                for i in 0..=steps {
                    p.include(prev.lerp(q, i as f64 / steps as f64), bottom);
                }
            }
        }
        p
    }

    fn include(&mut self, q: Point, bottom: bool) {
        let i = ((q.x - self.origin) / self.bin).floor();
        if i < 0.0 || i >= self.values.len() as f64 {
            return;
        }
        let v = &mut self.values[i as usize];
        let further = if bottom { q.y > *v } else { q.y < *v };
        if v.is_nan() || further {
            *v = q.y;
        }
    }

    /// How far down the ink whose `top` profile this is must move so that none of it comes
    /// within `clearance` of the ink whose `self` is the bottom profile (0 when it is clear
    /// already). Columns are compared with their neighbours within the clearance, at the
    /// vertical distance that leaves `clearance` between them on the slant.
    pub fn push_below(&self, top: &Profile, clearance: f64) -> f64 {
        let reach = (clearance / self.bin).ceil() as isize + 1;
        let mut push: f64 = 0.0;
        for (i, &t) in top.values.iter().enumerate() {
            if t.is_nan() {
                continue;
            }
            let x = top.origin + (i as f64 + 0.5) * top.bin;
            let centre = ((x - self.origin) / self.bin).floor() as isize;
            for j in centre - reach..=centre + reach {
                let Some(&b) = usize::try_from(j).ok().and_then(|j| self.values.get(j)) else {
                    continue;
                };
                if b.is_nan() {
                    continue;
                }
                // Columns' centres this far apart; a column's ink may sit anywhere in it.
                let dx = ((j - centre).unsigned_abs() as f64 - 1.0).max(0.0) * self.bin;
                if dx >= clearance {
                    continue;
                }
                let need = (clearance * clearance - dx * dx).sqrt();
                push = push.max(b + need - t);
            }
        }
        push
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_are_the_shortest_distance_between_inks() {
        let a: Vec<Point> = vec![Point::new(0.0, 0.0), Point::new(0.0, 3.0)];
        let b: Vec<Point> = vec![Point::new(2.0, -1.0), Point::new(2.0, 1.0)];
        assert!((ink_gap(&[&a], &[&b], 5.0) - 2.0).abs() < 1e-12);
        // Crossing strokes have no gap; far ones are `reach` apart.
        let c: Vec<Point> = vec![Point::new(-1.0, 1.0), Point::new(1.0, 1.0)];
        assert_eq!(ink_gap(&[&a], &[&c], 5.0), 0.0);
        assert_eq!(ink_gap(&[&a], &[&b], 1.0), 1.0);
        // A slanted pair: 1 apart across the page, 1/√2 square to the strokes.
        let s: Vec<Point> = vec![Point::new(0.0, 3.0), Point::new(3.0, 0.0)];
        let t: Vec<Point> = vec![Point::new(1.0, 3.0), Point::new(4.0, 0.0)];
        assert!((ink_gap(&[&s], &[&t], 5.0) - 0.5f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn a_line_is_pushed_just_clear_of_the_one_above_and_may_nest_beside_a_descender() {
        // The line above: ink down to y = 10, and a descender down to 14 at x = 5.
        let above: Vec<Point> = vec![Point::new(0.0, 10.0), Point::new(10.0, 10.0)];
        let tail: Vec<Point> = vec![Point::new(5.0, 10.0), Point::new(5.0, 14.0)];
        let bottom = Profile::of(&[&above, &tail], 0.0, 30.0, 0.1, true);
        // The line below reaches up to y = 12 at x = 2 (2 mm under the line above, 3 mm
        // beside the descender) and at x = 20, under no ink: neither moves it.
        let below: Vec<Point> = vec![Point::new(2.0, 12.0), Point::new(2.0, 15.0)];
        let far: Vec<Point> = vec![Point::new(20.0, 12.0), Point::new(20.0, 15.0)];
        let top = Profile::of(&[&below], 0.0, 30.0, 0.1, false);
        assert_eq!(bottom.push_below(&top, 0.5), 0.0);
        let top = Profile::of(&[&below, &far], 0.0, 30.0, 0.1, false);
        assert_eq!(bottom.push_below(&top, 0.5), 0.0);
        // Under the descender it must clear the descender's foot.
        let under: Vec<Point> = vec![Point::new(5.2, 12.0), Point::new(5.2, 15.0)];
        let top = Profile::of(&[&under], 0.0, 30.0, 0.1, false);
        let push = bottom.push_below(&top, 0.5);
        assert!(push > 2.0 && push < 2.6, "{push}");
        // Pushed, it is clear.
        let moved: Vec<Point> = under.iter().map(|p| Point::new(p.x, p.y + push)).collect();
        assert!(ink_gap(&[&tail], &[&moved], 5.0) >= 0.5 - 1e-9);
    }
}
