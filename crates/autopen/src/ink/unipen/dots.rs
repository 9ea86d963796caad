//! Giving i- and j-dots back to their letters. The kai word files sometimes label a dot with
//! a neighbouring letter: `.SEGMENT CHARACTER 4:0-5:21 "s"` takes in the dot (stroke 4) that
//! belongs to the `i` before it, written between the two. Taken literally, the `i` learns a
//! dotless shape and its neighbour a stray mark, and both models are the worse for it.

use super::build::{Char, DELAYED_LETTERS, merged, per_stroke};
use crate::geom::Rect;
use crate::geom::polyline::bounds;
use crate::ink::{Ink, Range};

/// Largest dot, as a share of the i's body height (diagonal of its box).
const DOT_SIZE: f64 = 0.45;
/// How far below the top of the body the dot's lowest point may reach, share of the height.
const DOT_DEPTH: f64 = 0.35;
/// How far left or right of the body the dot may lie, share of the height.
const DOT_REACH: f64 = 0.9;

/// Box of some ranges of `ink`.
fn box_of(ink: &Ink, ranges: &[Range]) -> Rect {
    bounds(ink.pieces(ranges).into_iter().flatten())
}

/// Whether the piece `r` of `ink` is a whole stroke.
fn whole_stroke(ink: &Ink, r: &Range) -> bool {
    let len = ink.strokes.get(r.from.stroke).map_or(0, |s| s.points.len());
    r.from.stroke == r.to.stroke && r.from.point == 0 && r.to.point + 1 == len
}

/// Pieces a letter of text `text` needs of its own: the letters with delayed strokes (an i
/// its dot, a t its bar) two, others one; a donor keeps at least these.
fn own_pieces(text: &str) -> usize {
    if DELAYED_LETTERS.contains(&text) {
        2
    } else {
        1
    }
}

/// For every i or j of a word that is a single piece of ink, find a dot among the other
/// letters of its word (a whole stroke, small, just above the body, within reach
/// horizontally) and move it to the i; the nearest dot wins. Returns how many dots moved.
pub(super) fn reclaim_dots(ink: &Ink, chars: &mut [Char]) -> usize {
    let mut moved = 0;
    // Donors are looked for among the letters of the i's own word only.
    let words = chars
        .iter()
        .filter_map(|c| c.word)
        .max()
        .map_or(0, |w| w + 1);
    let letters_of = super::build::letters_by_word(chars, words);
    for k in 0..chars.len() {
        if !matches!(chars[k].text.as_str(), "i" | "j") || chars[k].word.is_none() {
            continue;
        }
        if per_stroke(ink, &chars[k].ranges).len() != 1 {
            continue;
        }
        let body = box_of(ink, &chars[k].ranges);
        let h = body.height();
        if body.is_empty() || h <= 0.0 {
            continue;
        }
        let centre = body.center().x;
        let mut best: Option<(usize, Range, f64)> = None;
        let same_word = chars[k].word.and_then(|w| letters_of.get(w));
        for &d in same_word.into_iter().flatten() {
            let donor = &chars[d];
            if d == k {
                continue;
            }
            let pieces = per_stroke(ink, &donor.ranges);
            if pieces.len() <= own_pieces(&donor.text) {
                continue;
            }
            for r in pieces {
                let b = box_of(ink, std::slice::from_ref(&r));
                let dot = whole_stroke(ink, &r)
                    && b.min.dist(b.max) <= DOT_SIZE * h
                    && b.max.y <= body.min.y + DOT_DEPTH * h
                    && b.center().x >= body.min.x - DOT_REACH * h
                    && b.center().x <= body.max.x + DOT_REACH * h;
                let off = (b.center().x - centre).abs();
                if dot && best.as_ref().is_none_or(|(_, _, o)| off < *o) {
                    best = Some((d, r, off));
                }
            }
        }
        if let Some((d, r, _)) = best {
            let rest: Vec<Range> = per_stroke(ink, &chars[d].ranges)
                .into_iter()
                .filter(|p| *p != r)
                .collect();
            chars[d].ranges = merged(rest);
            chars[k].ranges.push(r);
            chars[k].ranges = merged(std::mem::take(&mut chars[k].ranges));
            moved += 1;
        }
    }
    moved
}
