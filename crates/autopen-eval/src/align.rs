//! Measuring the aligner against hand-made segmentations (issue 18): ink whose letters
//! were labelled (the kai words, ART writer08's words and lines) is stripped to its
//! transcript ([`strip`]), aligned ([`autopen::align::align_inks`]), and the letters found compared
//! with the true ones ([`compare`]): strokes given to the right letter, letter boundaries
//! near the true ones along the pen path, and letter ink precision and recall.

use autopen::ink::{Ink, PointRef, Range, SegmentKind, Span};
use std::collections::HashMap;

/// What a stripped ink's lines are made of.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    /// Every word span becomes a line of its own (the text of one word).
    Words,
    /// The ink's own lines (text segments), to be split into words as well.
    Lines,
}

/// The ink with its transcript only: strokes, the isolated characters (segments outside
/// words, kept as the writer's templates), and one line per unit with its text and its
/// place in the original's text, so that letters found keep the original's numbering.
pub fn strip(ink: &Ink, unit: Unit) -> Ink {
    let mut out = ink.clone();
    out.segments
        .retain(|s| s.word.is_none() && !in_units(ink, s, unit));
    out.words.clear();
    out.lines = match unit {
        Unit::Words => ink
            .words
            .iter()
            .map(|w| Span {
                line: None,
                ..w.clone()
            })
            .collect(),
        Unit::Lines => ink.lines.clone(),
    };
    out
}

/// Whether an isolated segment lies inside one of the units (it is then part of the text).
fn in_units(ink: &Ink, s: &autopen::ink::Segment, unit: Unit) -> bool {
    let spans = match unit {
        Unit::Words => &ink.words,
        Unit::Lines => &ink.lines,
    };
    let Some(first) = s.ranges.iter().map(|r| r.from).min() else {
        return false;
    };
    spans
        .iter()
        .any(|sp| sp.ranges.iter().any(|r| r.from <= first && first <= r.to))
}

/// Agreement of an alignment with the truth, as counts (add several with [`Scores::add`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scores {
    /// Strokes with a true letter.
    pub strokes: usize,
    /// Of those, given to that letter.
    pub strokes_right: usize,
    /// Letter boundaries inside words (between a letter and the next).
    pub boundaries: usize,
    /// Of those, placed within the tolerance or inside the true ligature.
    pub boundaries_right: usize,
    /// Points of true letters.
    pub truth_points: usize,
    /// Points given to a letter where the truth has a letter.
    pub found_points: usize,
    /// Points given to their true letter.
    pub right_points: usize,
    /// Words compared, and words the aligner kept.
    pub words: usize,
    /// Words kept (confident).
    pub kept: usize,
    /// Every boundary counted in [`Scores::boundaries`], for their errors.
    pub boundary_list: Vec<Boundary>,
}

impl Scores {
    /// Add another's counts.
    pub fn add(&mut self, o: &Scores) {
        self.strokes += o.strokes;
        self.strokes_right += o.strokes_right;
        self.boundaries += o.boundaries;
        self.boundaries_right += o.boundaries_right;
        self.truth_points += o.truth_points;
        self.found_points += o.found_points;
        self.right_points += o.right_points;
        self.words += o.words;
        self.kept += o.kept;
        self.boundary_list.extend(o.boundary_list.iter().cloned());
    }
    /// Share of strokes given to their letter.
    pub fn stroke_accuracy(&self) -> f64 {
        ratio(self.strokes_right, self.strokes)
    }
    /// Share of boundaries placed right.
    pub fn boundary_accuracy(&self) -> f64 {
        ratio(self.boundaries_right, self.boundaries)
    }
    /// Share of boundaries placed right or on the true joining stroke (between the turns
    /// of the stroke's height that bracket the annotated boundary): the placement along
    /// a join left to convention.
    pub fn join_accuracy(&self) -> f64 {
        let n = self
            .boundary_list
            .iter()
            .filter(|b| b.right || b.in_join)
            .count();
        ratio(n, self.boundary_list.len())
    }
    /// Letter ink precision.
    pub fn precision(&self) -> f64 {
        ratio(self.right_points, self.found_points)
    }
    /// Letter ink recall.
    pub fn recall(&self) -> f64 {
        ratio(self.right_points, self.truth_points)
    }
}

fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 { 0.0 } else { a as f64 / b as f64 }
}

/// Every point's letter (its position in the ink's text), from `Char` segments inside words.
fn point_labels(ink: &Ink) -> HashMap<PointRef, usize> {
    let mut out = HashMap::new();
    for s in &ink.segments {
        if s.kind != SegmentKind::Char || s.word.is_none() {
            continue;
        }
        for r in &s.ranges {
            for_points(ink, r, |p| {
                out.insert(p, s.index);
            });
        }
    }
    out
}

/// Every point of the ligature segments.
fn ligature_points(ink: &Ink) -> HashMap<PointRef, usize> {
    let mut out = HashMap::new();
    for s in &ink.segments {
        if s.kind == SegmentKind::Ligature {
            for r in &s.ranges {
                for_points(ink, r, |p| {
                    out.insert(p, s.index);
                });
            }
        }
    }
    out
}

fn for_points(ink: &Ink, r: &Range, mut f: impl FnMut(PointRef)) {
    for s in r.from.stroke..=r.to.stroke {
        let Some(st) = ink.strokes.get(s) else { break };
        let a = if s == r.from.stroke { r.from.point } else { 0 };
        let b = if s == r.to.stroke {
            r.to.point.min(st.points.len().saturating_sub(1))
        } else {
            st.points.len().saturating_sub(1)
        };
        for p in a..=b.min(st.points.len().saturating_sub(1)) {
            if !st.points.is_empty() {
                f(PointRef::new(s, p));
            }
        }
    }
}

/// Compare the letters `found` (an aligned copy of [`strip`]ped `truth`) with the true
/// ones, unit by unit. `tolerance` is the boundary tolerance in x-heights along the pen
/// path (each word's x-height: the median height of its x-height letters in the truth).
pub fn compare(truth: &Ink, found: &Ink, unit: Unit, tolerance: f64) -> Scores {
    let want = point_labels(truth);
    let got = point_labels(found);
    let lig = Ligatures {
        points: ligature_points(truth),
        lengths: ligature_lengths(truth),
    };
    let units = match unit {
        Unit::Words => &truth.words,
        Unit::Lines => &truth.lines,
    };
    let mut sc = Scores::default();
    for u in units {
        let strokes = autopen::align::line_strokes(truth, &u.ranges);
        stroke_scores(truth, &strokes, &want, &got, &mut sc);
        for p in strokes
            .iter()
            .flat_map(|&s| (0..truth.strokes[s].points.len()).map(move |i| PointRef::new(s, i)))
        {
            let Some(t) = want.get(&p) else { continue };
            sc.truth_points += 1;
            if let Some(g) = got.get(&p) {
                sc.found_points += 1;
                if g == t {
                    sc.right_points += 1;
                }
            }
        }
    }
    for w in &truth.words {
        if unit == Unit::Words || w.line.is_some() {
            boundary_scores(truth, found, w, &lig, tolerance, &mut sc);
        }
    }
    sc.words = found.words.len();
    let kept: std::collections::BTreeSet<usize> =
        found.segments.iter().filter_map(|s| s.word).collect();
    sc.kept = kept.len();
    sc
}

/// Strokes given to their true letter (each stroke's letter: most of its points').
fn stroke_scores(
    truth: &Ink,
    strokes: &[usize],
    want: &HashMap<PointRef, usize>,
    got: &HashMap<PointRef, usize>,
    sc: &mut Scores,
) {
    let majority = |labels: &HashMap<PointRef, usize>, s: usize| {
        let mut count: HashMap<usize, usize> = HashMap::new();
        for i in 0..truth.strokes[s].points.len() {
            if let Some(l) = labels.get(&PointRef::new(s, i)) {
                *count.entry(*l).or_default() += 1;
            }
        }
        count
            .into_iter()
            .max_by_key(|(l, c)| (*c, usize::MAX - l))
            .map(|x| x.0)
    };
    for &s in strokes {
        let Some(t) = majority(want, s) else { continue };
        sc.strokes += 1;
        if majority(got, s) == Some(t) {
            sc.strokes_right += 1;
        }
    }
}

/// One true letter boundary (where a letter after a word's first starts) and where the
/// alignment put it, for the distribution of errors behind [`Scores::boundary_accuracy`].
#[derive(Clone, Debug, PartialEq)]
pub struct Boundary {
    /// Found start minus true start along the word's pen-down path, x-heights (`None`
    /// when the alignment found no such letter).
    pub error: Option<f64>,
    /// Whether the found start lies inside the true ligature before the letter.
    pub in_ligature: bool,
    /// Whether the letter starts a stroke in the truth (a pen lift before it), rather
    /// than inside the stroke the previous letter was written in (a join).
    pub at_lift: bool,
    /// Pen-down length of the true ligature before the letter, x-heights (0 without one).
    pub ligature: f64,
    /// For a join: the stretch of the stroke between the turns of its height (lowest and
    /// highest points) that bracket the true start, as (its length, where the true start
    /// lies along it as a share of that length); `None` at a pen lift. Where an annotator
    /// put a boundary along this joining stroke is a matter of convention.
    pub join: Option<(f64, f64)>,
    /// Whether the found start lies on that same stretch (the same joining stroke).
    pub in_join: bool,
    /// Counted right: inside the ligature, or within the tolerance.
    pub right: bool,
}

/// Cumulative pen-down length of every point of some strokes, in their order.
fn path_lengths(truth: &Ink, strokes: &[usize]) -> HashMap<PointRef, f64> {
    let mut along = HashMap::new();
    let mut s_acc = 0.0;
    for &s in strokes {
        let pts = &truth.strokes[s].points;
        for (i, p) in pts.iter().enumerate() {
            if i > 0 {
                s_acc += (*p - pts[i - 1]).norm();
            }
            along.insert(PointRef::new(s, i), s_acc);
        }
    }
    along
}

/// Where each letter of an ink whose first point is among `along`'s starts, by its place
/// in the text.
fn letter_starts(ink: &Ink, along: &HashMap<PointRef, f64>) -> HashMap<usize, PointRef> {
    ink.segments
        .iter()
        .filter(|s| s.kind == SegmentKind::Char)
        .filter(|s| s.ranges.iter().any(|r| along.contains_key(&r.from)))
        .filter_map(|s| Some((s.index, s.ranges.iter().map(|r| r.from).min()?)))
        .collect()
}

/// The true ligatures: the ligature of each point in one, and each one's pen-down length
/// (mm), by the place of the letter it leaves.
struct Ligatures {
    points: HashMap<PointRef, usize>,
    lengths: HashMap<usize, f64>,
}

/// Pen-down length of every ligature segment (mm), by the place of the letter it leaves.
fn ligature_lengths(truth: &Ink) -> HashMap<usize, f64> {
    let mut out = HashMap::new();
    for s in truth
        .segments
        .iter()
        .filter(|s| s.kind == SegmentKind::Ligature)
    {
        let len: f64 = truth
            .pieces(&s.ranges)
            .iter()
            .map(|p| autopen::geom::polyline::length(p))
            .sum();
        *out.entry(s.index).or_insert(0.0) += len;
    }
    out
}

/// The boundaries of one true word: where each letter after the first starts, along the
/// word's pen-down path, against where the alignment starts it.
fn boundary_scores(
    truth: &Ink,
    found: &Ink,
    w: &Span,
    lig: &Ligatures,
    tolerance: f64,
    sc: &mut Scores,
) {
    let (lig, lig_len) = (&lig.points, &lig.lengths);
    let strokes = autopen::align::line_strokes(truth, &w.ranges);
    let along = path_lengths(truth, &strokes);
    let t_start = letter_starts(truth, &along);
    let f_start = letter_starts(found, &along);
    let xh = word_x_height(truth, w);
    if xh <= 0.0 {
        return;
    }
    let n = w.text.chars().count();
    for k in 1..n {
        let i = w.index + k;
        let Some(tp) = t_start.get(&i) else { continue };
        let Some(t) = along.get(tp) else { continue };
        let fp = f_start.get(&i).filter(|p| along.contains_key(p));
        let in_ligature = fp.is_some_and(|p| lig.get(p) == Some(&(i - 1)));
        let error = fp.and_then(|p| along.get(p)).map(|f| (f - t) / xh);
        let right = in_ligature || error.is_some_and(|e| e.abs() <= tolerance);
        let stretch = joining_stretch(truth, *tp, xh);
        let in_join = stretch.is_some_and(|(a, b)| {
            fp.is_some_and(|p| p.stroke == tp.stroke && (a..=b).contains(&p.point))
        });
        sc.boundaries += 1;
        sc.boundaries_right += usize::from(right);
        sc.boundary_list.push(Boundary {
            error,
            in_ligature,
            at_lift: tp.point == 0,
            ligature: lig_len.get(&(i - 1)).copied().unwrap_or(0.0) / xh,
            join: stretch.map(|(a, b)| {
                let at = |k: usize| along[&PointRef::new(tp.stroke, k)];
                let len = at(b) - at(a);
                (len / xh, if len > 0.0 { (t - at(a)) / len } else { 0.0 })
            }),
            in_join,
            right,
        });
    }
}

/// The points (first, last) of the stretch of a stroke between the turns of its height
/// that bracket point `p` (a letter starting inside the stroke: a join), or `None` when
/// the letter starts the stroke.
fn joining_stretch(truth: &Ink, p: PointRef, xh: f64) -> Option<(usize, usize)> {
    let pts = &truth.strokes.get(p.stroke)?.points;
    if p.point == 0 || pts.is_empty() {
        return None;
    }
    let turns = autopen::align::ink::height_turns(pts, 0.05 * xh);
    let a = turns
        .iter()
        .copied()
        .filter(|&k| k <= p.point)
        .max()
        .unwrap_or(0);
    let b = turns
        .iter()
        .copied()
        .find(|&k| k > p.point)
        .unwrap_or(pts.len() - 1);
    Some((a, b))
}

/// Median height of a true word's x-height letters, mm (0 without any).
fn word_x_height(truth: &Ink, w: &Span) -> f64 {
    let end = w.index + w.text.chars().count();
    let hs: Vec<f64> = truth
        .segments
        .iter()
        .filter(|s| s.kind == SegmentKind::Char && (w.index..end).contains(&s.index))
        .filter(|s| s.text.len() == 1 && "acemnorsuvwxz".contains(s.text.as_str()))
        .map(|s| {
            autopen::geom::polyline::bounds(truth.pieces(&s.ranges).into_iter().flatten()).height()
        })
        .collect();
    autopen::style::samples::median_of(hs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use autopen::geom::Point;
    use autopen::ink::Stroke;

    #[test]
    fn a_join_is_bracketed_by_the_turns_of_its_height() {
        // Down to the baseline (y down), up to the top, down again: a letter, its exit
        // upstroke, the next letter.
        let ys = [0.0, 0.5, 1.0, 0.5, 0.0, 0.5, 1.0];
        let pts: Vec<Point> = ys
            .iter()
            .enumerate()
            .map(|(i, &y)| Point::new(i as f64 * 0.2, y))
            .collect();
        let mut ink = Ink::default();
        ink.strokes.push(Stroke::new(pts));
        assert_eq!(
            joining_stretch(&ink, PointRef::new(0, 3), 1.0),
            Some((2, 4))
        );
        assert_eq!(joining_stretch(&ink, PointRef::new(0, 0), 1.0), None);
    }
}
