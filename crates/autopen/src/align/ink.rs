//! Transcript alignment for tablet ink: lines of pen strokes labelled only by their text
//! (UNIPEN `TEXT` segments, `autopen train --text`) are split into the transcript's words
//! at the widest gaps ([`super::core::word_groups`]) and every word into its letters along
//! the pen path ([`super::core::best_partition`] over cut candidates: every pen lift, and
//! points along each stroke for letters joined into one stroke), each letter scored by its
//! shape against the writer's own letters ([`Templates`]: their isolated characters, or the
//! built-in hands until the writer's own letters are found), then the templates are
//! re-estimated from the letters found and the lines aligned again (a few EM rounds).
//! Strokes that go back over ink already written (i dots, t crossings) are delayed
//! strokes: they are set aside from the path and given to the letter they lie over. Every
//! word gets a confidence; words below the threshold are not used.

use super::core::{
    Bound, WordGroup, best_partition_bounded, fitted_word_groups, ordered_word_groups, words_of,
};
use crate::geom::Point;
use crate::geom::polyline::{arc_lengths, bounds, length, resample_along, resample_into};
use crate::ink::{Ink, PointRef, Range, SegmentKind};
use crate::style::samples::median_of;
use std::cell::RefCell;
use std::collections::BTreeMap;

/// Points a letter's pen path is resampled to for comparing shapes.
const SHAPE_POINTS: usize = 24;
/// Largest spacing of the cut candidates inside a stroke, in x-heights along the pen path
/// (0.3 rather than 0.6 finds a joined writer's cut before the refinement's reach: scoh's
/// boundaries 66 -> 72 %).
const CANDIDATE_STEP: f64 = 0.3;
/// How far the refinement moves a cut, in x-heights along the pen path.
const REFINE_REACH: f64 = 0.4;
/// What cutting inside a stroke costs against cutting at a pen lift (printed letters
/// stand on their own strokes; a cut inside one is the exception a joined pair needs).
/// With denser candidates a cheaper inner cut too often beats the pen lift before an
/// ascender (kclee's "ll", "ld": 0.08 gives 88 %, 0.2 gives 94 % of boundaries).
const INNER_CUT_COST: f64 = 0.2;
/// Weight of a letter's ink length against its template's (squared log ratio).
const LENGTH_WEIGHT: f64 = 0.15;
/// Letters whose length is outside this share of their templates' are not tried.
const LENGTH_RANGE: (f64, f64) = (0.4, 2.2);
/// Lower-case letters whose height is the x-height.
const X_HEIGHT_LETTERS: &str = "acemnorsuvwxz";
/// Letters that take delayed strokes (dots, bars, crossings) first.
const DELAYED_LETTERS: &str = "ijtxfTFEJ!?;:";
/// The mean letter cost, in x-heights, at which a word's confidence is 1/e.
const COST_SCALE: f64 = 0.35;

/// One letter shape to compare with: its pen path (pen lifts joined by straight moves)
/// resampled to [`SHAPE_POINTS`] points about its centroid, in x-heights, and its pen-down
/// length in x-heights.
#[derive(Clone, Debug, PartialEq)]
pub struct Template {
    /// The resampled path.
    pub shape: Vec<Point>,
    /// Pen-down length, x-heights.
    pub length: f64,
}

impl Template {
    /// The template of some pen-down pieces in writing order, at x-height `xh` (their unit).
    pub fn of(pieces: &[&[Point]], xh: f64) -> Option<Template> {
        let path: Vec<Point> = pieces.iter().flat_map(|p| p.iter().copied()).collect();
        if path.len() < 2 || xh <= 0.0 {
            return None;
        }
        let len: f64 = pieces.iter().map(|p| length(p)).sum::<f64>() / xh;
        Some(Template {
            shape: normalised(&path, xh),
            length: len.max(0.05),
        })
    }

    /// How far this shape is from `other`: the mean distance between corresponding points
    /// plus the length term ([`LENGTH_WEIGHT`] times the squared log ratio), x-heights.
    pub fn distance(&self, other: &Template) -> f64 {
        let d: f64 = self
            .shape
            .iter()
            .zip(&other.shape)
            .map(|(a, b)| (*a - *b).norm())
            .sum::<f64>()
            / SHAPE_POINTS as f64;
        d + length_term(self.length, other)
    }

    /// The mean distance between corresponding points of this shape and `shape`
    /// (x-heights) plus `extra`, or `None` as soon as that is sure to be a cost `out` rules
    /// out (one that rules out every cost above any it rules out): the sum only grows, so a
    /// partial sum already ruled out rules the template out, and a template that is
    /// finished gives the same figure as summing all.
    fn cost_below(
        &self,
        shape: &[Point; SHAPE_POINTS],
        extra: f64,
        out: impl Fn(f64) -> bool,
    ) -> Option<f64> {
        const CHECK_EVERY: usize = 6;
        let mut sum = 0.0;
        for (k, (a, b)) in self.shape.iter().zip(shape).enumerate() {
            sum += (*a - *b).norm();
            if k % CHECK_EVERY == CHECK_EVERY - 1 && out(sum / SHAPE_POINTS as f64 + extra) {
                return None;
            }
        }
        Some(sum / SHAPE_POINTS as f64 + extra)
    }
}

/// A path resampled to [`SHAPE_POINTS`] about its centroid, scaled to x-heights.
fn normalised(path: &[Point], xh: f64) -> Vec<Point> {
    let mut out = [Point::ZERO; SHAPE_POINTS];
    resample_into(path, &mut Vec::new(), &mut out);
    centre(&mut out, xh);
    out.to_vec()
}

/// Points resampled from a path moved to be about their centroid and scaled from mm to
/// x-heights (`xh` mm), as [`normalised`] does.
fn centre(shape: &mut [Point; SHAPE_POINTS], xh: f64) {
    let c = shape.iter().fold(Point::new(0.0, 0.0), |a, p| a + *p) * (1.0 / SHAPE_POINTS as f64);
    for p in shape.iter_mut() {
        *p = (*p - c) * (1.0 / xh);
    }
}

/// The letter shapes alignment compares with, per character.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Templates {
    /// The shapes of each character.
    pub by_char: BTreeMap<char, Vec<Template>>,
}

impl Templates {
    /// The writer's isolated characters (`Char` segments outside words) in `inks`, each at
    /// the median height of its ink's x-height letters.
    pub fn isolated(inks: &[Ink]) -> Templates {
        let mut out = Templates::default();
        for ink in inks {
            let xh = isolated_x_height(ink);
            if xh <= 0.0 {
                continue;
            }
            for seg in &ink.segments {
                let Some(c) = single_char(&seg.text) else {
                    continue;
                };
                if seg.kind != SegmentKind::Char || seg.word.is_some() {
                    continue;
                }
                if let Some(t) = Template::of(&ink.pieces(&seg.ranges), xh) {
                    out.by_char.entry(c).or_default().push(t);
                }
            }
        }
        out
    }

    /// The mean shapes of a style's characters (style units are x-heights): the bootstrap
    /// when the writer gave no isolated characters.
    pub fn from_style(style: &crate::style::Style) -> Templates {
        let mut out = Templates::default();
        for (text, model) in &style.chars {
            let Some(c) = single_char(text) else {
                continue;
            };
            for v in &model.variants {
                let pieces: Vec<Vec<Point>> = v
                    .splines(&v.mean_control_points())
                    .iter()
                    .map(|s| s.sample(32))
                    .collect();
                let refs: Vec<&[Point]> = pieces.iter().map(Vec::as_slice).collect();
                if let Some(t) = Template::of(&refs, 1.0) {
                    out.by_char.entry(c).or_default().push(t);
                }
            }
        }
        out
    }

    /// Add another set's shapes of the characters this one lacks.
    pub fn fill_from(&mut self, other: &Templates) {
        for (c, ts) in &other.by_char {
            self.by_char.entry(*c).or_insert_with(|| ts.clone());
        }
    }

    /// Median pen-down length of `c`, x-heights (a typical one when there is no shape).
    fn expected_length(&self, c: char) -> f64 {
        match self.by_char.get(&c) {
            Some(ts) if !ts.is_empty() => median_of(ts.iter().map(|t| t.length).collect()),
            _ => 3.0 * crate::align::core::char_weight(c),
        }
    }

    /// Shortest and longest pen-down length worth trying for `c`, x-heights.
    fn length_bounds(&self, c: char) -> (f64, f64) {
        let (lo, hi) = match self.by_char.get(&c) {
            Some(ts) if !ts.is_empty() => ts.iter().fold((f64::INFINITY, 0.0f64), |(a, b), t| {
                (a.min(t.length), b.max(t.length))
            }),
            _ => {
                let e = self.expected_length(c);
                (e, e)
            }
        };
        (lo * LENGTH_RANGE.0, hi * LENGTH_RANGE.1 + 0.5)
    }
}

/// The single character of a label, if it is one.
fn single_char(text: &str) -> Option<char> {
    let mut it = text.chars();
    let c = it.next()?;
    it.next().is_none().then_some(c)
}

/// Median height of the isolated x-height letters of an ink, mm (0 without any).
fn isolated_x_height(ink: &Ink) -> f64 {
    let heights: Vec<f64> = ink
        .segments
        .iter()
        .filter(|s| s.kind == SegmentKind::Char && s.word.is_none())
        .filter(|s| single_char(&s.text).is_some_and(|c| X_HEIGHT_LETTERS.contains(c)))
        .map(|s| bounds(ink.pieces(&s.ranges).into_iter().flatten()).height())
        .filter(|h| *h > 0.0)
        .collect();
    median_of(heights)
}

/// One word found in a line.
#[derive(Clone, Debug, PartialEq)]
pub struct AlignedWord {
    /// The word.
    pub text: String,
    /// Position of its first character in the line's text.
    pub offset: usize,
    /// Its strokes (indices into the strokes given), in writing order.
    pub strokes: Vec<usize>,
    /// Each letter's point ranges (stroke numbers as given), in writing order.
    pub letters: Vec<Vec<Range>>,
    /// Each letter's own cost (shape distance from its nearest template plus its length
    /// term), x-heights: what tells a mis-cut letter in an otherwise good word.
    pub letter_costs: Vec<f64>,
    /// Mean cost per letter, x-heights of shape distance.
    pub cost: f64,
    /// Why the word is not to be trusted though confident, when it is not (a letter unlike
    /// both the writer's isolated ones and its other instances, found once every line is
    /// aligned).
    pub doubt: Option<String>,
    /// How sure the alignment is, 0..1 (`exp(-cost / COST_SCALE)`).
    pub confidence: f64,
    /// The row of its line it was written on: 0 but in a line the writer wrapped onto
    /// further rows ([`super::rows`]).
    pub row: usize,
}

/// A line aligned to its text, or why it could not be.
pub type LineResult = std::result::Result<Vec<AlignedWord>, String>;

/// Align `text` to the strokes of its line (`strokes[i]` the points of stroke `ids[i]`, in
/// writing order), with letter shapes from `templates`. A line written on several rows
/// ([`super::rows`]) is aligned with its rows laid side by side, and every word says
/// which row it is on.
pub fn align_line(
    text: &str,
    strokes: &[&[Point]],
    ids: &[usize],
    templates: &Templates,
) -> LineResult {
    let xh = line_x_height(text, strokes, templates);
    let rows = super::rows::rows_of(strokes, xh);
    if rows.last().is_none_or(|&r| r == 0) {
        return align_row(text, strokes, ids, xh, templates);
    }
    let flat = super::rows::side_by_side(strokes, &rows, xh);
    let refs: Vec<&[Point]> = flat.iter().map(Vec::as_slice).collect();
    let mut words = align_row(text, &refs, ids, xh, templates)?;
    for w in &mut words {
        let first = w
            .strokes
            .iter()
            .filter_map(|s| ids.iter().position(|i| i == s));
        w.row = first.map(|k| rows[k]).min().unwrap_or(0);
    }
    Ok(words)
}

/// Align `text` to the strokes of one row at x-height `xh`: the words split at the gaps
/// between clusters of strokes or between strokes in writing order, whichever cuts the
/// letters better.
fn align_row(
    text: &str,
    strokes: &[&[Point]],
    ids: &[usize],
    xh: f64,
    templates: &Templates,
) -> LineResult {
    let words = words_of(text);
    let spans: Vec<(f64, f64)> = strokes.iter().map(|s| x_extent(s)).collect();
    let expected: Vec<f64> = words
        .iter()
        .map(|(_, w)| w.chars().map(crate::align::core::char_weight).sum())
        .collect();
    let by_gaps = fitted_word_groups(&spans, &expected)
        .map(|g| align_groups(&words, g, strokes, ids, xh, templates));
    let by_order = ordered_word_groups(&spans, &expected)
        .map(|g| align_groups(&words, g, strokes, ids, xh, templates));
    match (by_gaps, by_order) {
        (Ok(a), Ok(b)) => Ok(if line_cost(&b) < line_cost(&a) { b } else { a }),
        (Ok(a), Err(_)) | (Err(_), Ok(a)) => Ok(a),
        (Err(why), Err(_)) => Err(why),
    }
}

/// What a line's words cost together, to choose between two ways of splitting it: every
/// word's mean letter cost (a word whose ink cannot hold its letters as much as a very
/// bad one) times its letters.
fn line_cost(words: &[AlignedWord]) -> f64 {
    words
        .iter()
        .map(|w| w.cost.min(3.0) * w.letters.len() as f64)
        .sum()
}

/// Cut every word of a line, its strokes given by `groups`, into its letters.
fn align_groups(
    words: &[(usize, String)],
    groups: Vec<WordGroup>,
    strokes: &[&[Point]],
    ids: &[usize],
    xh: f64,
    templates: &Templates,
) -> Vec<AlignedWord> {
    let mut out = Vec::with_capacity(words.len());
    for ((offset, word), group) in words.iter().cloned().zip(groups) {
        let mut members = group.strokes;
        members.sort_unstable(); // writing order
        let pieces: Vec<&[Point]> = members.iter().map(|&k| strokes[k]).collect();
        let chars: Vec<char> = word.chars().collect();
        let found = align_word(&chars, &pieces, xh, templates);
        let map = |r: Range| {
            Range::new(
                PointRef::new(ids[members[r.from.stroke]], r.from.point),
                PointRef::new(ids[members[r.to.stroke]], r.to.point),
            )
        };
        out.push(AlignedWord {
            text: word,
            offset,
            strokes: members.iter().map(|&k| ids[k]).collect(),
            letters: found
                .letters
                .into_iter()
                .map(|rs| rs.into_iter().map(map).collect())
                .collect(),
            letter_costs: found.letter_costs,
            cost: found.cost,
            confidence: (-found.cost / COST_SCALE).exp(),
            doubt: None,
            row: 0,
        });
    }
    out
}

fn x_extent(s: &[Point]) -> (f64, f64) {
    s.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.x), b.max(p.x))
        })
}

/// The x-height of a line, mm: its ink's pen-down length over the lengths its letters
/// take in the templates (a scale that needs no baseline and no letter found yet).
pub fn line_x_height(text: &str, strokes: &[&[Point]], templates: &Templates) -> f64 {
    let ink: f64 = strokes.iter().map(|s| length(s)).sum();
    let expected: f64 = text
        .chars()
        .filter(|c| !c.is_whitespace())
        .map(|c| templates.expected_length(c))
        .sum();
    if expected > 0.0 && ink > 0.0 {
        ink / expected
    } else {
        1.0
    }
}

/// A word cut into letters (stroke numbers relative to the word's strokes).
struct WordCut {
    letters: Vec<Vec<Range>>,
    letter_costs: Vec<f64>,
    cost: f64,
}

/// One point of a word's pen path (delayed strokes left out).
#[derive(Clone, Copy)]
struct PathPoint {
    p: Point,
    stroke: usize,
    point: usize,
    /// Pen-down length from the word's start, mm.
    s: f64,
}

/// Which of a word's strokes (in writing order) are delayed: short strokes that lie left
/// of ink already written by more than a third of an x-height (an i dot, a t bar added
/// after the letters to its right), and bars ([`is_bar`]) drawn back over ink already
/// written: a t crossing over "th" is as long as two letters, and the bar of a word's last
/// `t` ends where the word does. The first stroke never is.
fn delayed_strokes(pieces: &[&[Point]], xh: f64) -> Vec<bool> {
    let mut right = f64::NEG_INFINITY;
    pieces
        .iter()
        .map(|s| {
            let (lo, hi) = x_extent(s);
            let short = hi < right - xh / 3.0 && length(s) < 1.5 * xh;
            let bar = is_bar(s, xh) && lo < right - xh / 2.0 && hi < right + xh / 4.0;
            let late = right.is_finite() && (short || bar);
            if !late {
                right = right.max(hi);
            }
            late
        })
        .collect()
}

/// Longest bar a writer crosses letters with, in x-heights (ostrowski's over "th": 3).
const BAR_LENGTH: f64 = 4.0;
/// How much longer than its chord a bar may be: ostrowski's bars end in a hook (1.1 to
/// 1.25 times their chord); an arc of 140° is 1.3 times its chord.
const BAR_STRAIGHTNESS: f64 = 1.3;

/// Whether a stroke is a bar: nearly straight (its length within [`BAR_STRAIGHTNESS`] of
/// its chord), at least twice as wide as it is high, and no longer than [`BAR_LENGTH`].
fn is_bar(s: &[Point], xh: f64) -> bool {
    let (Some(a), Some(b)) = (s.first(), s.last()) else {
        return false;
    };
    let (dx, dy) = ((b.x - a.x).abs(), (b.y - a.y).abs());
    let chord = dx.hypot(dy);
    let len = length(s);
    chord > 0.0 && len < BAR_STRAIGHTNESS * chord && dx > 2.0 * dy && len < BAR_LENGTH * xh
}

/// Cut a word's strokes (writing order) into the letters of `chars`.
fn align_word(chars: &[char], pieces: &[&[Point]], xh: f64, templates: &Templates) -> WordCut {
    let delayed = delayed_strokes(pieces, xh);
    let (path, cands) = pen_path(pieces, &delayed, xh);
    let marks: Vec<(usize, (f64, f64))> = (0..pieces.len())
        .filter(|&k| delayed[k])
        .map(|k| (k, x_extent(pieces[k])))
        .collect();
    let n = chars.len();
    let points: Vec<Point> = path.iter().map(|q| q.p).collect();
    let scorer = Scorer {
        path: &path,
        points: &points,
        cands: &cands,
        pieces,
        marks: &marks,
        xh,
        templates,
        scratch: RefCell::default(),
    };
    let Some(cuts) = best_cuts(chars, &scorer) else {
        // The ink cannot hold the letters: the whole word to its first letter, no trust.
        return WordCut {
            letters: vec![Vec::new(); n],
            letter_costs: vec![f64::INFINITY; n],
            cost: f64::INFINITY,
        };
    };
    let mut bounds = vec![0];
    bounds.extend(cuts.into_iter().map(|c| cands[c]));
    bounds.push(path.len());
    refine_cuts(chars, &mut bounds, &scorer);
    let letter_costs: Vec<f64> = (0..n)
        .map(|k| scorer.letter(chars[k], bounds[k], bounds[k + 1]))
        .collect();
    let cost = letter_costs.iter().sum::<f64>()
        + bounds[1..n]
            .iter()
            .map(|&i| scorer.cut_cost(i))
            .sum::<f64>();
    let mut letters: Vec<Vec<Range>> = (0..n)
        .map(|k| scorer.ranges(bounds[k], bounds[k + 1]))
        .collect();
    assign_marks(chars, &mut letters, &marks, pieces, xh);
    WordCut {
        letters,
        letter_costs,
        cost: cost / n as f64,
    }
}

/// The candidates (indices into `scorer.cands`) the dynamic program cuts a word's letters
/// at, or `None` when the ink cannot hold them. Every span's ink is shaped once
/// ([`SpanCache`]) however many letters are tried on it, and none is shaped or compared
/// further than the program's bound needs (letter costs are never negative).
fn best_cuts(chars: &[char], scorer: &Scorer) -> Option<Vec<usize>> {
    let cands = scorer.cands;
    if scorer.path.is_empty() || cands.len() < chars.len() + 1 {
        return None;
    }
    let bounds: Vec<(f64, f64)> = chars
        .iter()
        .map(|&c| scorer.templates.length_bounds(c))
        .collect();
    let mut cache = SpanCache::new(cands.len());
    best_partition_bounded(
        chars.len(),
        cands.len() - 1,
        |k, a, b, bound| {
            if bound.rules_out(0.0) {
                return f64::INFINITY;
            }
            cache.score(a, b, chars[k], bound, scorer)
        },
        |p| scorer.cut_cost(cands[p]),
        |k, b| scorer.starts(bounds[k], b),
    )
    .map(|(cuts, _)| cuts)
}

/// What a span of a word's pen path brings to every letter tried on it (its ink does not
/// depend on the letter).
struct SpanInk {
    /// How much ink there is.
    what: SpanKind,
    /// Its shape ([`normalised`], delayed strokes over it included) once a letter needs it.
    shape: Option<[Point; SHAPE_POINTS]>,
}

/// How much ink a span holds.
#[derive(Clone, Copy)]
enum SpanKind {
    /// No points: no letter fits.
    Empty,
    /// A single point and no delayed stroke: no shape to compare.
    Dot,
    /// Points enough for a shape, of this pen-down length, x-heights (at least 0.05).
    Ink(f64),
}

impl SpanInk {
    /// A span holding `what`, not shaped yet.
    fn of(what: SpanKind) -> SpanInk {
        SpanInk { what, shape: None }
    }
}

/// The inks of the spans between a word's cut candidates, each worked out once when first
/// asked for (the dynamic program tries every span for several letters), and the arc
/// lengths of the pen path from each candidate on, which all spans starting there share.
struct SpanCache {
    /// Candidates in the word.
    cands: usize,
    /// Where span `a..b`'s ink is in `inks` (at `a * cands + b`), `u32::MAX` until asked.
    slot: Vec<u32>,
    inks: Vec<SpanInk>,
    /// Arc lengths of the path's points from candidate `a` on, as far as asked for.
    from: Vec<Vec<f64>>,
}

impl SpanCache {
    fn new(cands: usize) -> SpanCache {
        SpanCache {
            cands,
            slot: vec![u32::MAX; cands * cands],
            inks: Vec::new(),
            from: vec![Vec::new(); cands],
        }
    }

    /// The cost of letter `c` over the span from candidate `a` to candidate `b`
    /// ([`Scorer::score`]), its ink measured the first time and shaped the first time a
    /// letter needs its shape.
    fn score(&mut self, a: usize, b: usize, c: char, bound: Bound, scorer: &Scorer) -> f64 {
        let (i, j) = (scorer.cands[a], scorer.cands[b]);
        let at = a * self.cands + b;
        if self.slot[at] == u32::MAX {
            self.slot[at] = self.inks.len() as u32;
            self.inks.push(scorer.span_ink(i, j));
        }
        let SpanCache { inks, from, .. } = self;
        let ink = &mut inks[self.slot[at] as usize];
        scorer.score(c, ink, bound, || {
            scorer.shape(i, j, extend_arc_lengths(&mut from[a], &scorer.points[i..j]))
        })
    }
}

/// The [`arc_lengths`] of `points`, `cum` holding those of some first of them already
/// (extended as far as needed, the sums taken in the same order).
fn extend_arc_lengths<'c>(cum: &'c mut Vec<f64>, points: &[Point]) -> &'c [f64] {
    if cum.is_empty() && !points.is_empty() {
        cum.push(0.0);
    }
    while cum.len() < points.len() {
        let t = cum.len();
        cum.push(cum[t - 1] + points[t].dist(points[t - 1]));
    }
    &cum[..points.len()]
}

/// The word's pen path without its delayed strokes, and the cut candidates: indices into
/// the path where a letter may start (the first point, every pen lift, the turning points
/// of each stroke's height, where joined letters usually meet, and points every
/// [`CANDIDATE_STEP`] x-heights between them), ending with the path's length. The cuts
/// chosen among them are then moved point by point ([`refine_cuts`]).
fn pen_path(pieces: &[&[Point]], delayed: &[bool], xh: f64) -> (Vec<PathPoint>, Vec<usize>) {
    let mut path = Vec::new();
    let mut cands = Vec::new();
    let mut s = 0.0;
    for (k, piece) in pieces.iter().enumerate() {
        if delayed[k] || piece.is_empty() {
            continue;
        }
        let base = path.len();
        cands.push(base);
        let turns = height_turns(piece, 0.05 * xh);
        let mut last_cut = s;
        for (i, p) in piece.iter().enumerate() {
            if i > 0 {
                s += (*p - piece[i - 1]).norm();
            }
            let inner = i >= 2 && i + 2 < piece.len();
            if inner && (turns.contains(&i) || s - last_cut >= CANDIDATE_STEP * xh) {
                cands.push(base + i);
                last_cut = s;
            }
            path.push(PathPoint {
                p: *p,
                stroke: k,
                point: i,
                s,
            });
        }
    }
    cands.push(path.len());
    (path, cands)
}

/// The points of a stroke where its height turns (lowest and highest points between
/// rises and falls of more than `hysteresis`), in order.
pub fn height_turns(piece: &[Point], hysteresis: f64) -> Vec<usize> {
    let mut out = Vec::new();
    let mut extreme = 0;
    let mut rising: Option<bool> = None;
    for (i, p) in piece.iter().enumerate().skip(1) {
        let e = piece[extreme].y;
        match rising {
            None => {
                if (p.y - e).abs() > hysteresis {
                    rising = Some(p.y > e);
                    extreme = i;
                }
            }
            Some(up) => {
                if (up && p.y >= e) || (!up && p.y <= e) {
                    extreme = i;
                } else if (p.y - e).abs() > hysteresis {
                    out.push(extreme);
                    rising = Some(!up);
                    extreme = i;
                }
            }
        }
    }
    out
}

/// Move every inner cut of a word point by point along its stroke, up to
/// [`REFINE_REACH`] x-heights either way, to where its two letters cost least together
/// (the candidates are sparse; the letters' shapes place the cut finely).
fn refine_cuts(chars: &[char], bounds: &mut [usize], scorer: &Scorer) {
    let reach = REFINE_REACH * scorer.xh;
    for k in 1..chars.len() {
        let (lo, at, hi) = (bounds[k - 1], bounds[k], bounds[k + 1]);
        let here = |i: usize| {
            scorer.letter(chars[k - 1], lo, i) + scorer.letter(chars[k], i, hi) + scorer.cut_cost(i)
        };
        let (mut best, mut arg) = (here(at), at);
        let same_stroke =
            |i: usize| i > lo + 1 && i + 1 < hi && scorer.path[i].stroke == scorer.path[at].stroke;
        for i in (lo + 2..hi.saturating_sub(1)).filter(|&i| i != at) {
            if !same_stroke(i) || (scorer.path[i].s - scorer.path[at].s).abs() > reach {
                continue;
            }
            let c = here(i);
            if c < best {
                best = c;
                arg = i;
            }
        }
        bounds[k] = arg;
    }
}

/// Scores letters over spans of a word's pen path.
struct Scorer<'a> {
    path: &'a [PathPoint],
    /// The points of `path`.
    points: &'a [Point],
    cands: &'a [usize],
    pieces: &'a [&'a [Point]],
    marks: &'a [(usize, (f64, f64))],
    xh: f64,
    templates: &'a Templates,
    /// Buffers for shaping a span, reused from span to span.
    scratch: RefCell<Scratch>,
}

/// The buffers [`Scorer::span_ink`] shapes a span with delayed strokes in.
#[derive(Default)]
struct Scratch {
    /// The span's points, the delayed strokes over it appended.
    points: Vec<Point>,
    /// Their arc lengths.
    cum: Vec<f64>,
}

impl Scorer<'_> {
    /// Pen-down length of path points `i..j`, mm.
    fn span_length(&self, i: usize, j: usize) -> f64 {
        self.path[j - 1].s - self.path[i].s
    }

    /// What cutting before path point `i` costs.
    fn cut_cost(&self, i: usize) -> f64 {
        if i == 0 || self.path[i].stroke != self.path[i - 1].stroke {
            0.0
        } else {
            INNER_CUT_COST
        }
    }

    /// The candidates a letter ending at candidate `b` may start at: those whose span
    /// length is within the letter's `bounds` ([`Templates::length_bounds`]).
    fn starts(&self, bounds: (f64, f64), b: usize) -> std::ops::Range<usize> {
        let (lo, hi) = (bounds.0 * self.xh, bounds.1 * self.xh);
        let end = self.path[self.cands[b] - 1].s;
        // Candidates' start lengths rise with their index.
        let first = self.cands[..b].partition_point(|&i| end - self.path[i].s > hi);
        let last = self.cands[..b].partition_point(|&i| end - self.path[i].s >= lo);
        first..last.max(first)
    }

    /// The cost of letter `c` over path points `i..j`: its shape's distance from the
    /// nearest template, plus its length against that template's.
    fn letter(&self, c: char, i: usize, j: usize) -> f64 {
        let mut ink = self.span_ink(i, j);
        self.score(c, &mut ink, Bound::NONE, || {
            self.shape(i, j, &arc_lengths(&self.points[i..j]))
        })
    }

    /// What path points `i..j` bring to any letter scored on them, but for their shape
    /// ([`Scorer::shape`]): whether there is any ink, and its pen-down length with the
    /// delayed strokes over it.
    fn span_ink(&self, i: usize, j: usize) -> SpanInk {
        if j <= i {
            return SpanInk::of(SpanKind::Empty);
        }
        let span = &self.points[i..j];
        let mut len = self.span_length(i, j);
        let mut points = span.len();
        for k in self.marks_over(span) {
            len += length(self.pieces[k]);
            points += self.pieces[k].len();
        }
        if points < 2 {
            return SpanInk::of(SpanKind::Dot);
        }
        SpanInk::of(SpanKind::Ink((len / self.xh).max(0.05)))
    }

    /// The shape of path points `i..j` (at least two, delayed strokes over them
    /// included): [`normalised`], `cum` the [`arc_lengths`] of the points.
    fn shape(&self, i: usize, j: usize, cum: &[f64]) -> [Point; SHAPE_POINTS] {
        let span = &self.points[i..j];
        let mut shape = [Point::ZERO; SHAPE_POINTS];
        let over = self.marks_over(span);
        if over.clone().next().is_none() {
            resample_along(span, cum, &mut shape);
        } else {
            let mut scratch = self.scratch.borrow_mut();
            let Scratch { points, cum } = &mut *scratch;
            points.clear();
            points.extend_from_slice(span);
            for k in over {
                points.extend_from_slice(self.pieces[k]);
            }
            resample_into(points, cum, &mut shape);
        }
        centre(&mut shape, self.xh);
        shape
    }

    /// The delayed strokes (word stroke numbers) whose middle lies over some points, in
    /// order: within a fifth of an x-height of their horizontal extent.
    fn marks_over(&self, span: &[Point]) -> impl Iterator<Item = usize> + Clone + '_ {
        let (lo, hi) = if self.marks.is_empty() {
            (0.0, 0.0)
        } else {
            x_extent(span)
        };
        self.marks.iter().filter_map(move |(k, (mlo, mhi))| {
            let mid = (mlo + mhi) / 2.0;
            (mid >= lo - 0.2 * self.xh && mid <= hi + 0.2 * self.xh).then_some(*k)
        })
    }

    /// The cost of letter `c` over a span's ink: the shape's distance from the nearest
    /// template plus its length against that template's ([`nearest_template`]; infinity
    /// instead when the `bound` rules it out). The shape is made by `shape` (and kept in
    /// `ink`) only when a template is to be compared: not when the length terms alone
    /// already rule every template out.
    fn score(
        &self,
        c: char,
        ink: &mut SpanInk,
        bound: Bound,
        shape: impl FnOnce() -> [Point; SHAPE_POINTS],
    ) -> f64 {
        let len = match ink.what {
            SpanKind::Empty => return f64::INFINITY,
            SpanKind::Dot => return 1.0 + LENGTH_WEIGHT,
            SpanKind::Ink(len) => len,
        };
        let Some(ts) = self.templates.by_char.get(&c).filter(|t| !t.is_empty()) else {
            let r = (len / self.templates.expected_length(c)).ln();
            return 0.5 + LENGTH_WEIGHT * r * r;
        };
        if ts.iter().all(|t| bound.rules_out(length_term(len, t))) {
            return f64::INFINITY;
        }
        nearest_template(ts, ink.shape.get_or_insert_with(shape), len, bound)
    }

    /// The point ranges (word stroke numbers) of path points `i..j`.
    fn ranges(&self, i: usize, j: usize) -> Vec<Range> {
        let mut out: Vec<Range> = Vec::new();
        for q in &self.path[i..j] {
            match out.last_mut() {
                Some(r) if r.to.stroke == q.stroke => r.to.point = q.point,
                _ => out.push(Range::new(
                    PointRef::new(q.stroke, q.point),
                    PointRef::new(q.stroke, q.point),
                )),
            }
        }
        out
    }
}

/// The least of `distance + LENGTH_WEIGHT · ln(len / length)²` over the templates, or a
/// value the `bound` rules out when it rules that least out too. A template whose length
/// term alone reaches the best so far or the bound is not compared, and one whose distance
/// grows past either is left off midway ([`Template::cost_below`]); both terms are never
/// negative, so a template left off can never have been the least one the bound lets in.
fn nearest_template(ts: &[Template], shape: &[Point; SHAPE_POINTS], len: f64, bound: Bound) -> f64 {
    let mut best = f64::INFINITY;
    for t in ts {
        let extra = length_term(len, t);
        let out = |c: f64| c >= best || bound.rules_out(c);
        if out(extra) {
            continue;
        }
        if let Some(c) = t.cost_below(shape, extra, out) {
            best = best.min(c);
        }
    }
    best
}

/// What a letter of pen-down length `len` (x-heights) costs for its length against
/// template `t`'s: `LENGTH_WEIGHT · ln(len / t.length)²`.
fn length_term(len: f64, t: &Template) -> f64 {
    let r = (len / t.length).ln();
    LENGTH_WEIGHT * r * r
}

/// Letters crossed by a bar ([`is_bar`]) among [`DELAYED_LETTERS`].
const BAR_LETTERS: &str = "tfxTFEJ";

/// Give each delayed stroke to the letter it lies over: of the letters whose ink overlaps
/// its middle (or, for a bar, any of it), one that takes delayed strokes
/// ([`DELAYED_LETTERS`]; [`BAR_LETTERS`] for a bar, so that the i of "with" keeps its dot
/// and the t its crossing) first, else the one it overlaps most, else the nearest.
fn assign_marks(
    chars: &[char],
    letters: &mut [Vec<Range>],
    marks: &[(usize, (f64, f64))],
    pieces: &[&[Point]],
    xh: f64,
) {
    let extents: Vec<Option<(f64, f64)>> = letters
        .iter()
        .map(|rs| {
            let pts: Vec<Point> = rs
                .iter()
                .flat_map(|r| {
                    pieces[r.from.stroke][r.from.point..=r.to.point]
                        .iter()
                        .copied()
                })
                .collect();
            (!pts.is_empty()).then(|| x_extent(&pts))
        })
        .collect();
    for &(k, (lo, hi)) in marks {
        let mid = (lo + hi) / 2.0;
        let bar = is_bar(pieces[k], xh) && hi - lo > xh / 2.0;
        let overlap = |e: &(f64, f64)| hi.min(e.1) - lo.max(e.0);
        let near = |e: &(f64, f64)| {
            (mid >= e.0 - 0.2 * xh && mid <= e.1 + 0.2 * xh) || (bar && overlap(e) > 0.0)
        };
        let takes = |c: char| DELAYED_LETTERS.contains(c) && (!bar || BAR_LETTERS.contains(c));
        let dist = |e: &(f64, f64)| (mid - (e.0 + e.1) / 2.0).abs();
        let pick = (0..letters.len())
            .filter(|&l| extents[l].as_ref().is_some_and(near) && takes(chars[l]))
            .min_by(|&a, &b| {
                dist(extents[a].as_ref().unwrap_or(&(0.0, 0.0)))
                    .total_cmp(&dist(extents[b].as_ref().unwrap_or(&(0.0, 0.0))))
            })
            .or_else(|| {
                (0..letters.len())
                    .filter(|&l| extents[l].is_some())
                    .max_by(|&a, &b| {
                        let (ea, eb) = (
                            extents[a].unwrap_or_default(),
                            extents[b].unwrap_or_default(),
                        );
                        (overlap(&ea) - dist(&ea) * 1e-3)
                            .total_cmp(&(overlap(&eb) - dist(&eb) * 1e-3))
                    })
            });
        if let Some(l) = pick {
            letters[l].push(Range::whole_stroke(k, pieces[k].len()));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stroke(pts: &[(f64, f64)]) -> Vec<Point> {
        pts.iter().map(|&(x, y)| Point::new(x, y)).collect()
    }

    #[test]
    fn a_long_t_crossing_and_a_last_t_bar_are_delayed_a_next_letter_is_not() {
        // "then": the word in one stroke, then a bar over "th", 2.7 x-heights long.
        let word = stroke(&[(0.0, 0.0), (0.3, -1.8), (0.6, 0.0), (1.5, -1.8), (4.3, 0.0)]);
        let bar = stroke(&[(-0.1, -1.0), (1.2, -1.05), (2.6, -1.1)]);
        assert_eq!(delayed_strokes(&[&word, &bar], 1.0), vec![false, true]);
        // The same ending in a hook (1.2 times its chord).
        let hooked = stroke(&[(-0.1, -1.0), (1.2, -1.05), (2.6, -1.1), (2.4, -0.8)]);
        assert_eq!(delayed_strokes(&[&word, &hooked], 1.0), vec![false, true]);
        // "to": the bar ends where the o does.
        let to = stroke(&[(0.0, -1.5), (0.2, 0.0), (1.0, -0.9), (1.6, -0.5)]);
        let bar = stroke(&[(0.1, -1.0), (1.6, -1.1)]);
        assert_eq!(delayed_strokes(&[&to, &bar], 1.0), vec![false, true]);
        // A straight stroke going on to the right is the next letter's, not a bar.
        let next = stroke(&[(1.2, -0.5), (2.8, -0.5)]);
        assert_eq!(delayed_strokes(&[&to, &next], 1.0), vec![false, false]);
        // A bent stroke back over the word is not a bar.
        let hook = stroke(&[(0.1, -1.0), (0.8, -2.0), (1.5, -1.0)]);
        assert!(!is_bar(&hook, 1.0));
    }
}
