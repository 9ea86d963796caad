//! Measuring faithfulness: how close synthesized handwriting is to a writer's real words,
//! and whether synthesized letters are recognizably that writer's (issue 3's figures).
//!
//! Everything is compared in style units (baseline y = 0, x-height 1), so that physical size
//! does not matter but letter sizes inside words and spacing do.

use crate::geom::polyline::{bounds, resample_step};
use crate::geom::{BSpline, Point};
use crate::style::Style;
use crate::style::model::Origin;
use crate::synth::word::{CursiveMode, Letter, WordShape, compose};
use rand::Rng;

/// Arc-length spacing of the compared points, in x-heights.
pub const STEP: f64 = 0.05;

/// Resample every stroke at [`STEP`] and pool the points.
pub fn pooled(strokes: &[Vec<Point>]) -> Vec<Point> {
    strokes
        .iter()
        .flat_map(|s| resample_step(s, STEP))
        .collect()
}

/// Shift points so that their leftmost point is at x = 0 (the baseline stays at y = 0).
pub fn left_align(points: &[Point]) -> Vec<Point> {
    let b = bounds(points);
    if b.is_empty() {
        return Vec::new();
    }
    points
        .iter()
        .map(|p| Point::new(p.x - b.min.x, p.y))
        .collect()
}

/// Shift points so that their box is centred on x = 0.
pub fn centre_x(points: &[Point]) -> Vec<Point> {
    let b = bounds(points);
    if b.is_empty() {
        return Vec::new();
    }
    let cx = b.center().x;
    points.iter().map(|p| Point::new(p.x - cx, p.y)).collect()
}

/// Mean distance from each point of `a` to its nearest point of `b`.
fn directed(a: &[Point], b: &[Point]) -> f64 {
    if a.is_empty() || b.is_empty() {
        return f64::INFINITY;
    }
    a.iter()
        .map(|p| {
            b.iter()
                .map(|q| p.dist2(*q))
                .fold(f64::INFINITY, f64::min)
                .sqrt()
        })
        .sum::<f64>()
        / a.len() as f64
}

/// Symmetric mean nearest-point (chamfer) distance.
pub fn chamfer(a: &[Point], b: &[Point]) -> f64 {
    0.5 * (directed(a, b) + directed(b, a))
}

/// A word written with one fixed glyph per character pasted side by side: the reference
/// shape of the character's most frequent isolated variant (its most frequent variant when it
/// has no isolated one), no variation, no joins, a fixed gap. The baseline the synthesis has
/// to beat.
pub fn pasted_word(style: &Style, text: &str, gap: f64) -> Vec<Vec<Point>> {
    let mut out = Vec::new();
    let mut x = 0.0;
    for c in text.chars() {
        let Some(m) = style.char_model(c) else {
            continue;
        };
        let Some(v) = m
            .variants
            .iter()
            .find(|v| v.origin != Origin::Word)
            .or_else(|| m.variants.first())
        else {
            continue;
        };
        let ctrl = v.control_points(&vec![0.0; v.modes.len()]);
        let curves: Vec<Vec<Point>> = v
            .splines(&ctrl)
            .iter()
            .map(|s: &BSpline| s.sample_step(STEP))
            .collect();
        let b = bounds(curves.iter().flatten());
        if b.is_empty() {
            continue;
        }
        let dx = x - b.min.x;
        out.extend(curves.into_iter().map(|c| {
            c.into_iter()
                .map(|p| Point::new(p.x + dx, p.y))
                .collect::<Vec<_>>()
        }));
        x += b.width() + gap;
    }
    out
}

/// A word synthesized in the style (style units).
pub fn synthesized_word<R: Rng + ?Sized>(style: &Style, text: &str, rng: &mut R) -> WordShape {
    let letters: Vec<Letter> = text
        .chars()
        .filter(|c| style.has(*c))
        .map(|ch| Letter {
            ch,
            style,
            own: true,
        })
        .collect();
    compose(&letters, CursiveMode::Auto, rng)
}

/// The letters of a synthesized word, each as centred pooled points, with their characters.
pub fn word_letters(shape: &WordShape, text: &str) -> Vec<(char, Vec<Point>)> {
    text.chars()
        .zip(&shape.chars)
        .filter(|(_, pieces)| !pieces.is_empty())
        .map(|(c, pieces)| {
            let strokes: Vec<Vec<Point>> = pieces
                .iter()
                .map(|&(s, a, b)| shape.strokes[s][a..=b].to_vec())
                .collect();
            (c, centre_x(&pooled(&strokes)))
        })
        .collect()
}

/// Arc length over which the direction before and after a junction is measured, x-heights.
pub const JUNCTION_WINDOW: f64 = 0.12;

/// The direction of travel of `stroke` arriving at point `i` (over the preceding
/// [`JUNCTION_WINDOW`] of arc length) or leaving it (over the following).
fn direction(stroke: &[Point], i: usize, arriving: bool) -> Option<Point> {
    let mut len = 0.0;
    let mut j = i;
    loop {
        let next = if arriving { j.checked_sub(1)? } else { j + 1 };
        let q = *stroke.get(next)?;
        len += q.dist(stroke[j]);
        j = next;
        if len >= JUNCTION_WINDOW {
            break;
        }
    }
    let d = if arriving {
        stroke[i] - stroke[j]
    } else {
        stroke[j] - stroke[i]
    };
    (d.norm() > 1e-9).then_some(d)
}

/// For every joined pair of a word, the largest turn of the pen path (degrees) at the two
/// junctions: where the first letter hands over to the ligature, and where the ligature (or
/// the first letter) hands over to the second letter.
pub fn junction_turns(shape: &WordShape) -> Vec<f64> {
    junction_turns_split(shape)
        .into_iter()
        .map(|(a, b)| a.max(b))
        .collect()
}

/// The turns at the two junctions of every joined pair, separately: (leaving the first
/// letter, entering the second).
pub fn junction_turns_split(shape: &WordShape) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for (p, joined) in shape.joined.iter().enumerate() {
        if !joined {
            continue;
        }
        let Some(b) = shape.chars[p + 1].first() else {
            continue;
        };
        // The first letter's piece on the stroke the second letter starts on.
        let Some(&(s, _, a_end)) = shape.chars[p].iter().find(|piece| piece.0 == b.0) else {
            continue;
        };
        let stroke = &shape.strokes[s];
        let turn = |i: usize| match (direction(stroke, i, true), direction(stroke, i, false)) {
            (Some(u), Some(v)) => crate::synth::join::angle_diff(v.angle(), u.angle())
                .abs()
                .to_degrees(),
            _ => 0.0,
        };
        out.push((turn(a_end), turn(b.1)));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chamfer_is_zero_for_equal_sets_and_grows_with_offset() {
        let a: Vec<Point> = (0..20).map(|i| Point::new(i as f64 * 0.1, 0.0)).collect();
        assert_eq!(chamfer(&a, &a), 0.0);
        let b: Vec<Point> = a.iter().map(|p| *p + Point::new(0.0, 0.3)).collect();
        assert!((chamfer(&a, &b) - 0.3).abs() < 1e-12);
    }
}
