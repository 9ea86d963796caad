//! Lines of text written on several rows: a transcript line (a UNIPEN `TEXT` segment, a
//! sentence a writer was asked to copy) that did not fit the tablet's width goes on
//! below, the pen carried back to the left margin. Split by x alone such a line is two
//! rows of words overlapping each other, and the words of the second row are cut from
//! ink of both (Princeton writer `0` wraps four of its five sentences: 21 of their 59
//! words were lost so). Here the rows are found in writing order (a stroke that starts
//! back near the left of the row, well below it) and laid one after the other on a single
//! row for the aligner, a wide space between them; the words are then written into the
//! ink on lines of their own, one per row, as the writer wrote them.

use crate::geom::Point;
use crate::style::samples::median_of;

/// How far below a row's middle (in x-heights) a stroke must start to begin a new row:
/// beyond a descender's reach (its middle about one x-height under the row's), short of
/// the next row (writer `0`'s rows lie 3–5 x-heights apart).
const ROW_DROP: f64 = 2.0;

/// A row must run at least this far (x-heights) before the text can wrap: a dot or a
/// descender written back under a short word is not a new row.
const MIN_ROW_WIDTH: f64 = 8.0;

/// A new row starts in the left part of the row before it: left of this share of its
/// width (the carriage return; a late stroke under the row's last word starts far right).
const RETURN_SHARE: f64 = 0.5;

/// The space (x-heights) laid between rows put side by side: wider than any word space,
/// so that a row's end is always a word's end.
const ROW_GAP: f64 = 6.0;

/// The row of every stroke (given in writing order, `xh` the line's x-height in mm): 0
/// for a line written on one row.
pub fn rows_of(strokes: &[&[Point]], xh: f64) -> Vec<usize> {
    let mut rows = Vec::with_capacity(strokes.len());
    let mut row = 0;
    let mut extent = (f64::INFINITY, f64::NEG_INFINITY);
    let mut middles: Vec<f64> = Vec::new();
    for s in strokes {
        let (left, right) = x_extent(s);
        let middle = y_middle(s);
        let width = extent.1 - extent.0;
        let wraps = !middles.is_empty()
            && width >= MIN_ROW_WIDTH * xh
            && left < extent.0 + RETURN_SHARE * width
            && middle > median_of(middles.clone()) + ROW_DROP * xh;
        if wraps {
            row += 1;
            extent = (f64::INFINITY, f64::NEG_INFINITY);
            middles.clear();
        }
        extent = (extent.0.min(left), extent.1.max(right));
        middles.push(middle);
        rows.push(row);
    }
    rows
}

/// The strokes with every row after the first moved to follow the one before it on its
/// level ([`ROW_GAP`] x-heights to its right, its middle at the first row's): one row to
/// split into words and letters. Every stroke keeps its points (only moved), so ranges
/// found on the copy hold for the strokes as written.
pub fn side_by_side(strokes: &[&[Point]], rows: &[usize], xh: f64) -> Vec<Vec<Point>> {
    let count = rows.iter().max().map_or(0, |r| r + 1);
    let mut shift = vec![Point::new(0.0, 0.0); count];
    let mut right = f64::NEG_INFINITY;
    let mut level = 0.0;
    for (r, s) in shift.iter_mut().enumerate() {
        let members: Vec<&[Point]> = strokes
            .iter()
            .zip(rows)
            .filter(|(_, row)| **row == r)
            .map(|(s, _)| *s)
            .collect();
        let left = members
            .iter()
            .map(|m| x_extent(m).0)
            .fold(f64::INFINITY, f64::min);
        let middle = median_of(members.iter().map(|m| y_middle(m)).collect());
        if r == 0 {
            level = middle;
        } else {
            *s = Point::new(right + ROW_GAP * xh - left, level - middle);
        }
        let row_right = members
            .iter()
            .map(|m| x_extent(m).1)
            .fold(f64::NEG_INFINITY, f64::max);
        right = row_right + s.x;
    }
    strokes
        .iter()
        .zip(rows)
        .map(|(s, &r)| s.iter().map(|&p| p + shift[r]).collect())
        .collect()
}

fn x_extent(s: &[Point]) -> (f64, f64) {
    s.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.x), b.max(p.x))
        })
}

/// The middle of a stroke's height (page y, down).
fn y_middle(s: &[Point]) -> f64 {
    let (lo, hi) = s
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.y), b.max(p.y))
        });
    if lo.is_finite() { (lo + hi) / 2.0 } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A word-like zigzag from x0 to x1 with its middle at y.
    fn word(x0: f64, x1: f64, y: f64) -> Vec<Point> {
        (0..=20)
            .map(|i| {
                let up = if i % 2 == 0 { -0.5 } else { 0.5 };
                Point::new(x0 + (x1 - x0) * i as f64 / 20.0, y + up)
            })
            .collect()
    }

    #[test]
    fn a_line_wrapped_onto_a_second_row_is_found_and_laid_beside_the_first() {
        // Row one: three words at y = 10; row two: two words at y = 14 back at the left;
        // an i dot above the second row's last word stays on its row.
        let strokes = [
            word(0.0, 4.0, 10.0),
            word(5.0, 9.0, 10.0),
            word(10.0, 14.0, 10.0),
            word(0.5, 4.0, 14.0),
            word(5.0, 8.0, 14.0),
            vec![Point::new(6.0, 13.0), Point::new(6.1, 13.0)],
        ];
        let refs: Vec<&[Point]> = strokes.iter().map(Vec::as_slice).collect();
        let rows = rows_of(&refs, 1.0);
        assert_eq!(rows, vec![0, 0, 0, 1, 1, 1]);
        let flat = side_by_side(&refs, &rows, 1.0);
        // The second row starts ROW_GAP x-heights right of the first row's end, level.
        let left = flat[3].iter().map(|p| p.x).fold(f64::INFINITY, f64::min);
        assert!((left - (14.0 + ROW_GAP)).abs() < 1e-9, "{left}");
        let mid = y_middle(&flat[4]);
        assert!((mid - 10.0).abs() < 1e-9, "{mid}");
        // The first row is as written.
        assert_eq!(flat[0], strokes[0]);
    }

    #[test]
    fn descenders_late_strokes_and_short_lines_stay_on_their_row() {
        // A long line with a descender stroke written late under its middle, and a late
        // stroke far below under a short line.
        let long = [
            word(0.0, 6.0, 10.0),
            word(7.0, 14.0, 10.0),
            word(9.0, 9.5, 11.2),
        ];
        let refs: Vec<&[Point]> = long.iter().map(Vec::as_slice).collect();
        assert_eq!(rows_of(&refs, 1.0), vec![0, 0, 0]);
        let short = [word(0.0, 3.0, 10.0), word(0.5, 2.0, 14.0)];
        let refs: Vec<&[Point]> = short.iter().map(Vec::as_slice).collect();
        assert_eq!(rows_of(&refs, 1.0), vec![0, 0]);
    }
}
