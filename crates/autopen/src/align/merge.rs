//! Merging the pen-down pieces of a cut letter into the pen-downs a writer would have made.
//!
//! In word lines the tracer lifts the pen where a writer retraces (a long retrace there would
//! run over letters already written), so after the cut an in-word letter often lies in two
//! or three pieces: the stem of an `n` that ends at its top and the arch that leaves the stem
//! lower down, the up-stroke of an `i` and the down-stroke leaving from its foot. Such a
//! piece starts (or ends) on the body of another piece of the same letter. The trainer groups
//! a letter's samples by their number of pieces, so these break one letter's samples into
//! thin, inconsistent variants. Here the pieces are joined into one pen-down again with a
//! retrace along the letter's own ink (the stem drawn down, back up to where the arch leaves
//! it, then the arch), so that the retraced ink is the letter's and never a neighbour's.
//! Pieces that do not touch stay apart, and so do the second strokes a writer lifts the pen
//! for: dots (which do not touch on paper), and the bar of a `t` or `f`.

use crate::align::scan::AlignedLine;
use crate::geom::Point;
use crate::geom::polyline::{bounds, length, point_segment_distance};
use crate::ink::{PointRef, Range, SegmentKind};

/// How close (mm, sheet) a piece's end must come to another piece's body to count as drawn
/// from it: about a pen width (the junction where a branch leaves lies on both skeletons,
/// up to smoothing and resampling).
pub const TOUCH_MM: f64 = 0.5;

/// Pieces shorter than this (mm) are marks of their own (a dot, a flick), never merged.
const MARK_MM: f64 = 0.6;

/// Extra cost (mm of retrace) of reversing a piece: the tracer's direction is kept unless
/// reversing saves retrace.
const REVERSE: f64 = 0.5;

/// A loop splice redraws the body between the loop's two ends, smoothly: it costs this
/// share of that length, against the full length of a retrace that turns back.
const LOOP_SHARE: f64 = 0.1;

/// Seam points closer than this (mm) are one point.
const SEAM: f64 = 0.05;

/// Letters whose bar is a pen-down of its own (the UNIPEN reader's delayed letters with a
/// bar): a bar-shaped piece touching a stem-shaped one is not merged with it.
const BAR_LETTERS: &[char] = &['t', 'f'];

/// Letters with a dot: a piece wholly above the other (but for this overlap, mm) is the
/// dot, not merged with it.
const DOT_LETTERS: &[char] = &['i', 'j'];
const DOT_OVERLAP: f64 = 0.25;

/// Which way the merged pen-down runs.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Join {
    /// The touched piece first, back along its tail to the touch, then the touching piece.
    BodyFirst,
    /// The touching piece first, then back along the touched piece's head to its start,
    /// then the touched piece.
    TouchingFirst,
    /// The touching piece closes a loop on the touched piece (both its ends on the body, at
    /// `from` and `at`): the body up to `at`, the loop back to `from`, and on along the body
    /// from `from` again, so that the pen goes round the loop once and a little more without
    /// turning back (how an `o`, `a` or `d` joined into a word is written).
    Loop {
        /// Index (in the body's stroke) where the loop comes back.
        from: usize,
    },
}

/// One merge: which ranges of which segment, how they are oriented and joined.
#[derive(Clone, Copy, Debug)]
struct Plan {
    seg: usize,
    /// The range touched on its body, and the range whose end touches it.
    body: usize,
    touching: usize,
    reverse_body: bool,
    reverse_touching: bool,
    join: Join,
    /// Index (in the body's stroke, after orientation) of the touched point.
    at: usize,
    cost: f64,
}

/// Merge the pieces of every letter of word `word` of `line` wherever one piece's end lies
/// on another piece of the same letter (within `touch` mm), retracing inside the letter;
/// returns how many merges were made. Strokes, ranges and the words' stroke lists of the
/// whole line are renumbered.
pub fn merge_letter_pieces(line: &mut AlignedLine, word: usize, touch: f64) -> usize {
    let mut merges = 0;
    while let Some(plan) = best_merge(line, word, touch) {
        apply(line, &plan);
        merges += 1;
    }
    merges
}

/// The points of a single-stroke range.
fn range_points<'a>(line: &'a AlignedLine, r: &Range) -> &'a [Point] {
    &line.strokes[r.from.stroke][r.from.point..=r.to.point]
}

/// Nearest point of `body` to `q`: the index of the nearer end of the closest segment, and
/// the distance to that segment.
fn nearest(body: &[Point], q: Point) -> (usize, f64) {
    if body.len() < 2 {
        return (0, body.first().map_or(f64::INFINITY, |p| p.dist(q)));
    }
    let mut best = (0, f64::INFINITY);
    for (i, w) in body.windows(2).enumerate() {
        let d = point_segment_distance(q, w[0], w[1]);
        if d < best.1 {
            let k = if q.dist(w[0]) <= q.dist(w[1]) {
                i
            } else {
                i + 1
            };
            best = (k, d);
        }
    }
    best
}

/// A piece is bar-shaped when it is clearly wider than tall.
fn bar_shaped(p: &[Point]) -> bool {
    let b = bounds(p);
    b.width() >= 1.5 * b.height()
}

/// May these two pieces of letter `c` be merged at all?
fn mergeable(c: char, a: &[Point], b: &[Point]) -> bool {
    if length(a) < MARK_MM || length(b) < MARK_MM {
        return false;
    }
    if BAR_LETTERS.contains(&c) && bar_shaped(a) != bar_shaped(b) {
        return false;
    }
    if DOT_LETTERS.contains(&c) {
        let (ba, bb) = (bounds(a), bounds(b));
        let (la, lb) = (length(a), length(b));
        if (la < lb && ba.max.y < bb.min.y + DOT_OVERLAP)
            || (lb < la && bb.max.y < ba.min.y + DOT_OVERLAP)
        {
            return false;
        }
    }
    true
}

/// Where the tracer would start: the end point with the least `x + y` (top left).
fn key(p: Point) -> f64 {
    p.x + p.y
}

/// The cheapest merge among the letters of `word`: least retrace, plus a cost for each
/// piece reversed and for starting the merged pen-down farther from the top left than the
/// pieces' top-left end (where the tracer starts).
fn best_merge(line: &AlignedLine, word: usize, touch: f64) -> Option<Plan> {
    let mut best: Option<Plan> = None;
    for (si, seg) in line.segments.iter().enumerate() {
        if seg.kind != SegmentKind::Char || seg.word != word || seg.ranges.len() < 2 {
            continue;
        }
        if seg.ranges.iter().any(|r| r.from.stroke != r.to.stroke) {
            continue;
        }
        let c = seg.text.chars().next().unwrap_or(' ');
        for (ia, ra) in seg.ranges.iter().enumerate() {
            for (ib, rb) in seg.ranges.iter().enumerate() {
                if ia == ib || ra.from.stroke == rb.from.stroke {
                    continue;
                }
                let pair = PiecePair::new(line, si, (ia, ra), (ib, rb));
                if !mergeable(c, pair.pa, pair.pb) {
                    continue;
                }
                if pair.whole_b {
                    loop_merge(&pair, touch, &mut best);
                }
                end_merges(&pair, touch, &mut best);
            }
        }
    }
    best
}

/// Two single-stroke pieces of one letter, the body (`a`) and the piece that may touch it
/// (`b`), with what the merges of them need to know.
struct PiecePair<'a> {
    seg: usize,
    ia: usize,
    ib: usize,
    ra: &'a Range,
    rb: &'a Range,
    pa: &'a [Point],
    pb: &'a [Point],
    /// Whether each piece is its whole stroke (only a whole stroke may be reversed).
    whole_a: bool,
    whole_b: bool,
    /// Whether each piece reaches its stroke's last point.
    a_to_end: bool,
    b_to_end: bool,
    /// The least [`key`] of the four ends: where the tracer starts.
    top_left: f64,
}

impl<'a> PiecePair<'a> {
    fn new(
        line: &'a AlignedLine,
        seg: usize,
        (ia, ra): (usize, &'a Range),
        (ib, rb): (usize, &'a Range),
    ) -> PiecePair<'a> {
        let (pa, pb) = (range_points(line, ra), range_points(line, rb));
        let top_left = [pa[0], pa[pa.len() - 1], pb[0], pb[pb.len() - 1]]
            .into_iter()
            .map(key)
            .fold(f64::INFINITY, f64::min);
        let to_end = |r: &Range| r.to.point == line.strokes[r.from.stroke].len() - 1;
        let (a_to_end, b_to_end) = (to_end(ra), to_end(rb));
        PiecePair {
            seg,
            ia,
            ib,
            ra,
            rb,
            pa,
            pb,
            whole_a: ra.from.point == 0 && a_to_end,
            whole_b: rb.from.point == 0 && b_to_end,
            a_to_end,
            b_to_end,
            top_left,
        }
    }

    /// A plan merging the pair as oriented, joined by `join` at index `at` of the body.
    fn plan(&self, rev_a: bool, rev_b: bool, join: Join, at: usize, cost: f64) -> Plan {
        Plan {
            seg: self.seg,
            body: self.ia,
            touching: self.ib,
            reverse_body: rev_a,
            reverse_touching: rev_b,
            join,
            at,
            cost,
        }
    }
}

/// Both ends of the whole piece `b` lie on the body: go round from the later touch back to
/// the earlier one (a loop closed on the body).
fn loop_merge(pair: &PiecePair, touch: f64, best: &mut Option<Plan>) {
    let (pa, pb) = (pair.pa, pair.pb);
    let (i, di) = nearest(pa, pb[0]);
    let (j, dj) = nearest(pa, pb[pb.len() - 1]);
    if di > touch || dj > touch {
        return;
    }
    let (lo, hi) = (i.min(j), i.max(j));
    let join = Join::Loop {
        from: pair.ra.from.point + lo,
    };
    let cost = LOOP_SHARE * length(&pa[lo..=hi]);
    consider(
        best,
        pair.plan(false, i < j, join, pair.ra.from.point + hi, cost),
    );
}

/// Merges where one end of `b` (either piece turned round, when it is whole) lies on the
/// body: `b` starting on the body's tail, or ending on its head.
fn end_merges(pair: &PiecePair, touch: f64, best: &mut Option<Plan>) {
    let (pa, pb) = (pair.pa, pair.pb);
    for rev_a in [false, true] {
        if rev_a && !pair.whole_a {
            continue;
        }
        let a_pts: Vec<Point> = if rev_a {
            pa.iter().rev().copied().collect()
        } else {
            pa.to_vec()
        };
        let a_start_open = pair.ra.from.point == 0 || rev_a;
        let a_end_open = pair.a_to_end || rev_a;
        for rev_b in [false, true] {
            if rev_b && !pair.whole_b {
                continue;
            }
            let (b_first, b_last) = if rev_b {
                (pb[pb.len() - 1], pb[0])
            } else {
                (pb[0], pb[pb.len() - 1])
            };
            let b_start_open = pair.rb.from.point == 0 || rev_b;
            let b_end_open = pair.b_to_end || rev_b;
            let extra = f64::from(u8::from(rev_a) + u8::from(rev_b)) * REVERSE;
            let offset = if rev_a { 0 } else { pair.ra.from.point };
            // The touching piece starts on the body: body first, then back along the
            // body's tail to the touch.
            if a_end_open && b_start_open {
                let (m, d) = nearest(&a_pts, b_first);
                if d <= touch {
                    let cost = length(&a_pts[m..]) + extra + key(a_pts[0]) - pair.top_left;
                    consider(
                        best,
                        pair.plan(rev_a, rev_b, Join::BodyFirst, offset + m, cost),
                    );
                }
            }
            // The touching piece ends on the body: it first, then back along the body's
            // head to its start.
            if a_start_open && b_end_open {
                let (m, d) = nearest(&a_pts, b_last);
                if d <= touch {
                    let cost = length(&a_pts[..=m]) + extra + key(b_first) - pair.top_left;
                    let join = Join::TouchingFirst;
                    consider(best, pair.plan(rev_a, rev_b, join, offset + m, cost));
                }
            }
        }
    }
}

/// Keep `p` if it is the cheapest merge so far.
fn consider(best: &mut Option<Plan>, p: Plan) {
    if best.as_ref().is_none_or(|b| p.cost < b.cost) {
        *best = Some(p);
    }
}

/// Reverse stroke `s` and every range on it.
fn reverse_stroke(line: &mut AlignedLine, s: usize) {
    let n = line.strokes[s].len();
    line.strokes[s].reverse();
    for seg in &mut line.segments {
        for r in &mut seg.ranges {
            if r.from.stroke == s && r.to.stroke == s {
                let (f, t) = (n - 1 - r.to.point, n - 1 - r.from.point);
                r.from.point = f;
                r.to.point = t;
            }
        }
    }
}

/// Join stroke `head`, the `retrace` points and stroke `tail` into one stroke, at the place
/// of the earlier of the two; every range and word of the line is renumbered.
fn concat(line: &mut AlignedLine, head: usize, mut retrace: Vec<Point>, tail: usize) {
    let tail_pts = std::mem::take(&mut line.strokes[tail]);
    if let (Some(l), Some(f)) = (retrace.last(), tail_pts.first())
        && l.dist(*f) < SEAM
    {
        retrace.pop();
    }
    if let (Some(f), Some(l)) = (retrace.first(), line.strokes[head].last())
        && f.dist(*l) < SEAM
    {
        retrace.remove(0);
    }
    let off = line.strokes[head].len() + retrace.len();
    let mut pts = std::mem::take(&mut line.strokes[head]);
    pts.extend(retrace);
    pts.extend(tail_pts);
    let (keep, gone) = (head.min(tail), head.max(tail));
    line.strokes[keep] = pts;
    line.strokes.remove(gone);
    let map = |p: PointRef| -> PointRef {
        if p.stroke == head {
            PointRef::new(keep, p.point)
        } else if p.stroke == tail {
            PointRef::new(keep, p.point + off)
        } else if p.stroke > gone {
            PointRef::new(p.stroke - 1, p.point)
        } else {
            p
        }
    };
    for seg in &mut line.segments {
        for r in &mut seg.ranges {
            *r = Range::new(map(r.from), map(r.to));
        }
    }
    let stroke_map = |s: usize| map(PointRef::new(s, 0)).stroke;
    for w in &mut line.words {
        let mut v: Vec<usize> = w.strokes.iter().map(|&s| stroke_map(s)).collect();
        v.dedup();
        w.strokes = v;
    }
}

fn apply(line: &mut AlignedLine, plan: &Plan) {
    let (body_s, touch_s) = {
        let seg = &line.segments[plan.seg];
        (
            seg.ranges[plan.body].from.stroke,
            seg.ranges[plan.touching].from.stroke,
        )
    };
    if plan.reverse_body {
        reverse_stroke(line, body_s);
    }
    if plan.reverse_touching {
        reverse_stroke(line, touch_s);
    }
    if let Join::Loop { from } = plan.join {
        splice_loop(line, plan, from);
        return;
    }
    let seg = &line.segments[plan.seg];
    let (ra, rb) = (seg.ranges[plan.body], seg.ranges[plan.touching]);
    let stroke = &line.strokes[body_s];
    let (head, tail, retrace, first, last) = match plan.join {
        Join::BodyFirst => {
            // Back from the body's end to the touch.
            let retrace: Vec<Point> = stroke[plan.at..ra.to.point].iter().rev().copied().collect();
            (body_s, touch_s, retrace, ra.from, rb.to)
        }
        Join::TouchingFirst => {
            // From the touch back to the body's start (its first point follows).
            let retrace: Vec<Point> = stroke[1..=plan.at].iter().rev().copied().collect();
            (touch_s, body_s, retrace, rb.from, ra.to)
        }
        Join::Loop { .. } => return,
    };
    // Mark both ends so they can be found after renumbering.
    let (lo, hi) = (plan.body.min(plan.touching), plan.body.max(plan.touching));
    line.segments[plan.seg].ranges[lo] = Range::new(first, first);
    line.segments[plan.seg].ranges[hi] = Range::new(last, last);
    concat(line, head, retrace, tail);
    let seg = &mut line.segments[plan.seg];
    let (f, l) = (seg.ranges[lo].from, seg.ranges[hi].to);
    seg.ranges.remove(hi);
    seg.ranges[lo] = Range::new(f, l);
    seg.ranges.sort_by_key(|r| r.from);
}

/// Splice the loop (the touching range, a whole stroke already oriented from the body's
/// point `plan.at` back to `from`) into the body's stroke: body up to `at`, the loop, the
/// body again from `from`; the loop's stroke is removed and everything renumbered.
fn splice_loop(line: &mut AlignedLine, plan: &Plan, from: usize) {
    let seg = &line.segments[plan.seg];
    let (ra, rb) = (seg.ranges[plan.body], seg.ranges[plan.touching]);
    let (x, y) = (ra.from.stroke, rb.from.stroke);
    let at = plan.at;
    let lp = std::mem::take(&mut line.strokes[y]);
    let old = std::mem::take(&mut line.strokes[x]);
    let shift = lp.len() + (at + 1 - from);
    let mut pts = old[..=at].to_vec();
    pts.extend(lp);
    pts.extend_from_slice(&old[from..]);
    line.strokes[x] = pts;
    line.strokes.remove(y);
    let map = |p: PointRef| -> PointRef {
        let s = if p.stroke > y { p.stroke - 1 } else { p.stroke };
        if p.stroke == x && p.point > at {
            PointRef::new(s, p.point + shift)
        } else {
            PointRef::new(s, p.point)
        }
    };
    let seg = &mut line.segments[plan.seg];
    seg.ranges.remove(plan.touching);
    for seg in &mut line.segments {
        for r in &mut seg.ranges {
            *r = Range::new(map(r.from), map(r.to));
        }
    }
    for w in &mut line.words {
        let mut v: Vec<usize> = w
            .strokes
            .iter()
            .filter(|&&s| s != y)
            .map(|&s| if s > y { s - 1 } else { s })
            .collect();
        v.dedup();
        w.strokes = v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::align::scan::{LineSegment, LineWord};

    fn path(pts: &[(f64, f64)], step: f64) -> Vec<Point> {
        let mut out = vec![Point::new(pts[0].0, pts[0].1)];
        for w in pts.windows(2) {
            let (a, b) = (Point::new(w[0].0, w[0].1), Point::new(w[1].0, w[1].1));
            let n = (a.dist(b) / step).ceil().max(1.0) as usize;
            for i in 1..=n {
                out.push(a.lerp(b, i as f64 / n as f64));
            }
        }
        out
    }

    fn letter(text: &str, strokes: Vec<Vec<Point>>) -> AlignedLine {
        let ranges = strokes
            .iter()
            .enumerate()
            .map(|(k, s)| Range::whole_stroke(k, s.len()))
            .collect();
        AlignedLine {
            words: vec![LineWord {
                text: text.into(),
                index: 0,
                strokes: (0..strokes.len()).collect(),
            }],
            segments: vec![LineSegment {
                kind: SegmentKind::Char,
                text: text.into(),
                index: 0,
                word: 0,
                ranges,
            }],
            strokes,
        }
    }

    #[test]
    fn a_stem_and_its_arch_become_one_pen_down() {
        // An n as the word tracer leaves it: the stem drawn top to bottom, and the arch
        // starting on the stem 1 mm below its top, over and down the right leg.
        let stem = path(&[(0.0, 0.0), (0.0, 4.0)], 0.25);
        let arch = path(&[(0.0, 1.0), (1.5, 0.0), (3.0, 1.0), (3.0, 4.0)], 0.25);
        let mut line = letter("n", vec![stem.clone(), arch.clone()]);
        assert_eq!(merge_letter_pieces(&mut line, 0, TOUCH_MM), 1);
        assert_eq!(line.strokes.len(), 1);
        assert_eq!(line.words[0].strokes, vec![0]);
        let seg = &line.segments[0];
        assert_eq!(seg.ranges.len(), 1);
        let s = &line.strokes[0];
        assert_eq!(
            (seg.ranges[0].from.point, seg.ranges[0].to.point),
            (0, s.len() - 1)
        );
        // Down the stem, back up to where the arch leaves it, then the arch.
        assert_eq!(s[0], stem[0]);
        assert_eq!(s[stem.len() - 1], stem[stem.len() - 1]);
        assert_eq!(*s.last().unwrap(), *arch.last().unwrap());
        let retraced = s.len() - stem.len() - arch.len();
        assert_eq!(
            retraced, 11,
            "back up the stem every 0.25 mm to the arch's first point"
        );
        let back_at = s[stem.len() + retraced - 1];
        assert!(back_at.dist(Point::new(0.0, 1.0)) < 0.3, "{back_at:?}");
        // All of it stays on the letter's own ink.
        for p in s {
            let d = crate::geom::polyline::point_polyline_distance(*p, &stem)
                .min(crate::geom::polyline::point_polyline_distance(*p, &arch));
            assert!(d < 1e-9);
        }
    }

    #[test]
    fn a_loop_closed_on_the_body_is_gone_round_without_turning_back() {
        // A joined o as the word tracer leaves it: the entry runs over the loop's top from
        // (1, 0) to (2, 0) and on out; the rest of the loop is a piece of its own.
        let body = path(&[(0.0, 1.0), (1.0, 0.0), (2.0, 0.0), (3.0, 1.0)], 0.25);
        let rest = path(
            &[(1.0, 0.0), (0.5, 1.5), (1.5, 2.0), (2.5, 1.5), (2.0, 0.0)],
            0.25,
        );
        let mut line = letter("o", vec![body.clone(), rest.clone()]);
        assert_eq!(merge_letter_pieces(&mut line, 0, TOUCH_MM), 1);
        assert_eq!(line.strokes.len(), 1);
        let s = &line.strokes[0];
        assert_eq!(
            s.len(),
            body.len() + rest.len() + 5,
            "the loop's top drawn twice"
        );
        // The pen never turns back: no two successive steps point against each other.
        for w in s.windows(3) {
            let (a, b) = (w[1] - w[0], w[2] - w[1]);
            assert!(a.dot(b) > -1e-9, "{w:?}");
        }
        assert_eq!(s[0], body[0]);
        assert_eq!(*s.last().unwrap(), *body.last().unwrap());
    }

    #[test]
    fn an_i_keeps_its_dot_and_a_t_its_bar() {
        let stem = path(&[(0.0, 0.0), (0.0, 4.0)], 0.25);
        // A dot (a short flick) above the stem, touching it.
        let dot = path(&[(0.0, -0.9), (0.1, -0.3)], 0.25);
        let mut line = letter("i", vec![stem.clone(), dot]);
        assert_eq!(merge_letter_pieces(&mut line, 0, TOUCH_MM), 0);
        assert_eq!(line.segments[0].ranges.len(), 2);
        // A t-bar that leaves the stem to the right: a bar, not a branch.
        let bar = path(&[(0.0, 1.0), (2.0, 1.0)], 0.25);
        let mut line = letter("t", vec![stem.clone(), bar.clone()]);
        assert_eq!(merge_letter_pieces(&mut line, 0, TOUCH_MM), 0);
        // The same shape in an h-like letter is a branch.
        let mut line = letter("r", vec![stem.clone(), bar]);
        assert_eq!(merge_letter_pieces(&mut line, 0, TOUCH_MM), 1);
        // Pieces that do not touch stay apart.
        let far = path(&[(1.5, 0.0), (1.5, 4.0)], 0.25);
        let mut line = letter("u", vec![stem, far]);
        assert_eq!(merge_letter_pieces(&mut line, 0, TOUCH_MM), 0);
    }
}
