//! Measuring faithfulness: how close synthesized handwriting is to a writer's real words,
//! and whether synthesized letters are recognizably that writer's (issue 3's figures).
//!
//! Everything is compared in style units (baseline y = 0, x-height 1), so that physical size
//! does not matter but letter sizes inside words and spacing do.

//!
//! This crate also holds what the tests and benchmarks share: where the real data is
//! ([`data`]), how transcript alignment is scored against hand segmentations ([`align`]),
//! synthetic scans ([`simulate`]) and the scan-versus-tablet round trip ([`roundtrip`]).
//! It is never a dependency of the core `autopen` crate.

pub mod align;
pub mod data;
pub mod layout;
pub mod legibility;
pub mod lines;
pub mod ocr;
pub mod realism;
pub mod roundtrip;
pub mod simulate;

use autopen::error::Result;
use autopen::geom::polyline::{bounds, resample_step};
use autopen::geom::{BSpline, Point};
use autopen::ink::{Ink, PointRef, Range, Span};
use autopen::style::Style;
use autopen::style::model::Origin;
use autopen::style::samples::{Context, extract, median_of};
use autopen::style::train::{TrainOptions, train};
use autopen::synth::word::{CursiveMode, Letter, WordShape, compose};
use rand::Rng;
use std::collections::BTreeMap;
use std::fmt;
use std::time::Instant;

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

pub use autopen::geom::polyline::chamfer;

/// Sum of nearest-point distances from `a` to `b`, stopping (with `None`) as soon as the
/// partial sum exceeds `limit`.
fn directed_sum_below(a: &[Point], b: &[Point], limit: f64) -> Option<f64> {
    let mut sum = 0.0;
    for p in a {
        sum += b
            .iter()
            .map(|q| p.dist2(*q))
            .fold(f64::INFINITY, f64::min)
            .sqrt();
        if sum > limit {
            return None;
        }
    }
    Some(sum)
}

/// [`chamfer`] when it is below `bound`, else `None`; stops early once the distance is
/// known to exceed the bound, which makes nearest-neighbour searches several times faster.
pub fn chamfer_below(a: &[Point], b: &[Point], bound: f64) -> Option<f64> {
    if a.is_empty() || b.is_empty() {
        return None;
    }
    let (na, nb) = (a.len() as f64, b.len() as f64);
    // 0.5 (sa / na + sb / nb) < bound
    let sa = directed_sum_below(a, b, 2.0 * bound * na)?;
    let rest = 2.0 * bound - sa / na;
    let sb = directed_sum_below(b, a, rest * nb)?;
    let d = 0.5 * (sa / na + sb / nb);
    (d < bound).then_some(d)
}

/// The fixed glyph the baseline pastes for `c`: the reference (mean) shape of the
/// character's most frequent isolated variant (its most frequent variant when it has no
/// isolated one), sampled at [`STEP`]; `None` when the style lacks `c`.
pub fn pasted_glyph(style: &Style, c: char) -> Option<Vec<Vec<Point>>> {
    let m = style.char_model(c)?;
    let v = m
        .variants
        .iter()
        .find(|v| v.origin != Origin::Word)
        .or_else(|| m.variants.first())?;
    let ctrl = v.mean_control_points();
    let curves: Vec<Vec<Point>> = v
        .splines(&ctrl)
        .iter()
        .map(|s: &BSpline| s.sample_step(STEP))
        .collect();
    (!bounds(curves.iter().flatten()).is_empty()).then_some(curves)
}

/// The letters of a pasted word ([`pasted_word`]), each placed in the word frame, with their
/// characters; characters the style lacks are skipped.
pub fn pasted_letters(style: &Style, text: &str, gap: f64) -> Vec<(char, Vec<Vec<Point>>)> {
    let mut out = Vec::new();
    let mut x = 0.0;
    for c in text.chars() {
        let Some(curves) = pasted_glyph(style, c) else {
            continue;
        };
        let b = bounds(curves.iter().flatten());
        let dx = x - b.min.x;
        out.push((
            c,
            curves
                .into_iter()
                .map(|c| {
                    c.into_iter()
                        .map(|p| Point::new(p.x + dx, p.y))
                        .collect::<Vec<_>>()
                })
                .collect(),
        ));
        x += b.width() + gap;
    }
    out
}

/// A word written with one fixed glyph per character pasted side by side ([`pasted_glyph`]),
/// no variation, no joins, a fixed gap. The baseline the synthesis has to beat.
pub fn pasted_word(style: &Style, text: &str, gap: f64) -> Vec<Vec<Point>> {
    pasted_letters(style, text, gap)
        .into_iter()
        .flat_map(|(_, strokes)| strokes)
        .collect()
}

/// A word synthesized in the style (style units), with the characters it was composed of
/// (those of `text` the style has, in order: `shape.chars` runs parallel to them).
pub fn synthesized_word<R: Rng + ?Sized>(
    style: &Style,
    text: &str,
    rng: &mut R,
) -> (WordShape, Vec<char>) {
    let chars: Vec<char> = text.chars().filter(|c| style.has(*c)).collect();
    let letters: Vec<Letter> = chars
        .iter()
        .map(|&ch| Letter {
            ch,
            style,
            own: true,
        })
        .collect();
    (compose(&letters, CursiveMode::Auto, rng), chars)
}

/// The letters of a synthesized word, each as centred pooled points, with their characters;
/// `chars` are the characters the word was composed of (see [`synthesized_word`]). Letters
/// that produced no ink are skipped.
pub fn word_letters(shape: &WordShape, chars: &[char]) -> Vec<(char, Vec<Point>)> {
    chars
        .iter()
        .zip(&shape.chars)
        .filter(|(_, pieces)| !pieces.is_empty())
        .map(|(&c, pieces)| {
            let strokes: Vec<Vec<Point>> = pieces
                .iter()
                .filter_map(|&(s, a, b)| shape.strokes.get(s)?.get(a..=b).map(<[Point]>::to_vec))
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
            (Some(u), Some(v)) => autopen::synth::join::angle_diff(v.angle(), u.angle())
                .abs()
                .to_degrees(),
            _ => 0.0,
        };
        out.push((turn(a_end), turn(b.1)));
    }
    out
}

/// Split an ink by word: the second ink holds the words for which `held(word index)` is
/// true, with their letter and ligature segments; the first holds every other word and
/// every segment outside words (isolated characters). Each half keeps only the strokes its
/// words and segments use (stroke indices are remapped, and so are word indices); lines are
/// kept only in a half that has all their strokes. `text` and the metadata are copied, so
/// segment and span `index` fields still count into the original text.
///
/// This is how held-out words are kept out of training: nothing of a held word (strokes,
/// letters, ligatures, delayed strokes) remains in the first ink.
pub fn split_words(ink: &Ink, held: impl Fn(usize) -> bool) -> (Ink, Ink) {
    let is_held: Vec<bool> = (0..ink.words.len()).map(held).collect();
    (subset(ink, &is_held, false), subset(ink, &is_held, true))
}

/// The part of `ink` made of the words with `is_held[w] == side` (and, on the `false` side,
/// the segments outside words).
fn subset(ink: &Ink, is_held: &[bool], side: bool) -> Ink {
    let word_map = word_map(is_held, side);
    let kept = |w: usize| word_map.get(w).copied().flatten();
    let segments: Vec<_> = ink
        .segments
        .iter()
        .filter(|s| s.word.map_or(!side, |w| kept(w).is_some()))
        .cloned()
        .collect();
    let words: Vec<&Span> = ink
        .words
        .iter()
        .enumerate()
        .filter(|(w, _)| kept(*w).is_some())
        .map(|(_, s)| s)
        .collect();
    let used = used_strokes(
        ink.strokes.len(),
        segments
            .iter()
            .map(|s| &s.ranges[..])
            .chain(words.iter().map(|w| &w.ranges[..])),
    );
    let (strokes, stroke_map) = keep_strokes(ink, &used);
    let (lines, line_map) = whole_lines(ink, &stroke_map);
    let words = words
        .into_iter()
        .map(|w| Span {
            ranges: remap(&stroke_map, &w.ranges).unwrap_or_default(),
            line: w.line.and_then(|l| line_map.get(l).copied().flatten()),
            ..w.clone()
        })
        .collect();
    let segments = segments
        .into_iter()
        .map(|s| autopen::ink::Segment {
            ranges: remap(&stroke_map, &s.ranges).unwrap_or_default(),
            word: s.word.and_then(kept),
            ..s
        })
        .collect();
    Ink {
        strokes,
        segments,
        words,
        lines,
        writer: ink.writer.clone(),
        hand: ink.hand,
        source: ink.source.clone(),
        license: ink.license.clone(),
        page: ink.page,
        text: ink.text.clone(),
    }
}

/// The new index of every word on `side`, in order; `None` for the others.
fn word_map(is_held: &[bool], side: bool) -> Vec<Option<usize>> {
    let mut next = 0;
    is_held
        .iter()
        .map(|&h| {
            (h == side).then(|| {
                next += 1;
                next - 1
            })
        })
        .collect()
}

/// Which of `n` strokes the ranges touch (every stroke from a range's first to its last).
fn used_strokes<'a>(n: usize, ranges: impl Iterator<Item = &'a [Range]>) -> Vec<bool> {
    let mut used = vec![false; n];
    for r in ranges.flatten() {
        let to = r.to.stroke.min(n.saturating_sub(1));
        if let Some(run) = used.get_mut(r.from.stroke..=to) {
            run.fill(true);
        }
    }
    used
}

/// The used strokes, and each old stroke's new index.
fn keep_strokes(ink: &Ink, used: &[bool]) -> (Vec<autopen::ink::Stroke>, Vec<Option<usize>>) {
    let mut stroke_map = vec![None; ink.strokes.len()];
    let mut strokes = Vec::new();
    for (i, s) in ink.strokes.iter().enumerate() {
        if used[i] {
            stroke_map[i] = Some(strokes.len());
            strokes.push(s.clone());
        }
    }
    (strokes, stroke_map)
}

/// Ranges on the kept strokes; `None` when an end lies on a dropped stroke (a range's ends
/// are on used strokes by construction; strokes it skips over are dropped).
fn remap(stroke_map: &[Option<usize>], ranges: &[Range]) -> Option<Vec<Range>> {
    let point = |p: PointRef| {
        stroke_map
            .get(p.stroke)
            .copied()
            .flatten()
            .map(|s| PointRef::new(s, p.point))
    };
    ranges
        .iter()
        .map(|r| Some(Range::new(point(r.from)?, point(r.to)?)))
        .collect()
}

/// The lines all of whose strokes are kept, remapped, and each old line's new index.
fn whole_lines(ink: &Ink, stroke_map: &[Option<usize>]) -> (Vec<Span>, Vec<Option<usize>>) {
    let mut line_map = vec![None; ink.lines.len()];
    let mut lines = Vec::new();
    for (i, l) in ink.lines.iter().enumerate() {
        let whole = l.ranges.iter().all(|r| {
            (r.from.stroke..=r.to.stroke).all(|s| stroke_map.get(s).copied().flatten().is_some())
        });
        if whole && let Some(ranges) = remap(stroke_map, &l.ranges) {
            line_map[i] = Some(lines.len());
            lines.push(Span {
                ranges,
                ..l.clone()
            });
        }
    }
    (lines, line_map)
}

/// The UNIPEN kai writers with words segmented letter by letter (issue 3): the first eight
/// also have isolated-character sessions, `jspark` and `kclee` have words only.
pub const KAI_WRITERS: [&str; 10] = [
    "hykim", "jhjung", "jhkim", "ktum", "scoh", "yklyu", "ykryu", "yslee", "jspark", "kclee",
];

/// Letters of synthesized text each writer's identity is judged on (at least).
pub const IDENTITY_LETTERS: usize = 200;

/// One writer's ink split into training and held-out parts.
#[derive(Clone, Debug)]
pub struct WriterSplit {
    /// The writer id.
    pub writer: String,
    /// Isolated-character inks and the training half of the word inks.
    pub train: Vec<Ink>,
    /// The held-out half of the word inks (words and their segments only).
    pub held: Vec<Ink>,
    /// Words kept for training.
    pub train_words: usize,
    /// Words held out.
    pub held_words: usize,
}

/// Split a writer's ink (the inks of `inks` whose `writer` is `writer`): every word is
/// numbered in ink order (the reader's order, by file), then in word order inside its ink;
/// words with an odd number are held out, the rest and all isolated characters are for
/// training. Deterministic, so every run scores the same words.
pub fn split_writer(writer: &str, inks: &[Ink]) -> WriterSplit {
    let mut out = WriterSplit {
        writer: writer.to_string(),
        train: Vec::new(),
        held: Vec::new(),
        train_words: 0,
        held_words: 0,
    };
    let mut counter = 0usize;
    for ink in inks.iter().filter(|i| i.writer.as_deref() == Some(writer)) {
        if ink.words.is_empty() {
            out.train.push(ink.clone());
            continue;
        }
        let first = counter;
        counter += ink.words.len();
        let (train, held) = split_words(ink, |w| (first + w) % 2 == 1);
        out.train_words += train.words.len();
        out.held_words += held.words.len();
        out.train.push(train);
        if !held.words.is_empty() {
            out.held.push(held);
        }
    }
    out
}

/// Real letters cut from words, by character, each as centred pooled points in style units
/// (the same normalization as [`word_letters`]).
pub fn real_letters(inks: &[Ink]) -> BTreeMap<char, Vec<Vec<Point>>> {
    let mut out: BTreeMap<char, Vec<Vec<Point>>> = BTreeMap::new();
    for inst in extract(inks).instances {
        if inst.context != Context::Word {
            continue;
        }
        let pts = centre_x(&pooled(&inst.components));
        if !pts.is_empty() {
            out.entry(inst.ch).or_default().push(pts);
        }
    }
    out
}

/// The spaces between consecutive words of each line of a written page, in page mm: from
/// the right end of one word's ink to the left end of the next, seen along a slant of
/// `slant_deg` (the measure the page layout spaces words by: the style's slant). Words
/// without ink are passed over.
pub fn word_spaces_mm(ink: &Ink, slant_deg: f64) -> Vec<f64> {
    let t = slant_deg.to_radians().tan();
    let words: Vec<_> = ink
        .words
        .iter()
        .filter_map(|w| {
            let pieces = ink.pieces(&w.ranges);
            let (lo, hi) = autopen::geom::polyline::sheared_extent(pieces.into_iter().flatten(), t);
            (lo.is_finite() && hi.is_finite()).then_some((w.line, lo, hi))
        })
        .collect();
    words
        .windows(2)
        .filter(|p| p[0].0.is_some() && p[0].0 == p[1].0)
        .map(|p| p[1].1 - p[0].2)
        .collect()
}

/// Real words: their text and their left-aligned pooled points in style units.
pub fn real_words(inks: &[Ink]) -> Vec<(String, Vec<Point>)> {
    extract(inks)
        .words
        .into_iter()
        .filter(|w| !w.text.is_empty())
        .map(|w| {
            let pts = left_align(&pooled(&w.points));
            (w.text, pts)
        })
        .filter(|(_, p)| !p.is_empty())
        .collect()
}

/// Mean of a list (NaN for an empty one).
fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Word-level distances of one writer: one entry per held-out word that both methods could
/// write, in x-heights.
#[derive(Clone, Debug, Default)]
pub struct WordFigures {
    /// Chamfer distance of our synthesized word to the real one.
    pub ours: Vec<f64>,
    /// Chamfer distance of the pasted baseline word to the real one.
    pub baseline: Vec<f64>,
    /// Words synthesized more than [`TOO_WIDE`] times as wide as the real word (a sign of
    /// misplaced strokes or overlong ligatures rather than of the writer's variation).
    pub ours_too_wide: usize,
}

/// Width ratio to the real word above which a synthesized word counts as too wide.
pub const TOO_WIDE: f64 = 1.5;

impl WordFigures {
    /// Mean distance of ours.
    pub fn ours_mean(&self) -> f64 {
        mean(&self.ours)
    }
    /// Median distance of ours.
    pub fn ours_median(&self) -> f64 {
        median_of(self.ours.clone())
    }
    /// Mean distance of the baseline.
    pub fn baseline_mean(&self) -> f64 {
        mean(&self.baseline)
    }
    /// Median distance of the baseline.
    pub fn baseline_median(&self) -> f64 {
        median_of(self.baseline.clone())
    }
    /// Share of words where ours is closer than the baseline.
    pub fn ours_closer_share(&self) -> f64 {
        let n = self
            .ours
            .iter()
            .zip(&self.baseline)
            .filter(|(a, b)| a < b)
            .count();
        n as f64 / self.ours.len().max(1) as f64
    }
}

/// Writer-identity votes of one style's letters: `votes[v]` letters were nearest to a real
/// letter of writer `v` (indices into [`Report::writers`]).
#[derive(Clone, Debug, Default)]
pub struct Votes {
    /// Votes per writer.
    pub votes: Vec<usize>,
}

impl Votes {
    /// Letters that voted.
    pub fn total(&self) -> usize {
        self.votes.iter().sum()
    }
    /// The writer with most votes (the first of equals); `None` without votes.
    pub fn winner(&self) -> Option<usize> {
        let best = *self.votes.iter().max()?;
        (best > 0).then(|| self.votes.iter().position(|&v| v == best))?
    }
    /// Share of the votes that went to writer `i`.
    pub fn share(&self, i: usize) -> f64 {
        self.votes.get(i).copied().unwrap_or(0) as f64 / self.total().max(1) as f64
    }
}

/// All figures of one writer.
#[derive(Clone, Debug)]
pub struct WriterFigures {
    /// The writer id.
    pub writer: String,
    /// Words trained on.
    pub train_words: usize,
    /// Words held out.
    pub held_words: usize,
    /// Word-level distances.
    pub words: WordFigures,
    /// Identity votes of our synthesized letters.
    pub ours: Votes,
    /// Identity votes of the baseline's letters.
    pub baseline: Votes,
}

/// Where the evaluation's time went, in seconds.
#[derive(Clone, Copy, Debug, Default)]
pub struct Timing {
    /// Splitting and training every style.
    pub train: f64,
    /// Extracting the real held-out words and letters.
    pub real: f64,
    /// Synthesizing and scoring words (a).
    pub words: f64,
    /// Synthesizing and voting letters (b).
    pub identity: f64,
}

/// The faithfulness figures of every writer.
#[derive(Clone, Debug)]
pub struct Report {
    /// The writers, in the order votes are indexed.
    pub writers: Vec<String>,
    /// Per-writer figures, same order.
    pub figures: Vec<WriterFigures>,
    /// Time spent.
    pub timing: Timing,
}

/// The writer of `candidates` whose nearest real letter of character `c` is nearest to
/// `pts` (chamfer distance); `None` when no writer has a real `c`.
pub(crate) fn nearest_writer(
    pts: &[Point],
    c: char,
    candidates: &[BTreeMap<char, Vec<Vec<Point>>>],
) -> Option<usize> {
    let mut best: Option<usize> = None;
    let mut bound = f64::INFINITY;
    for (w, letters) in candidates.iter().enumerate() {
        for real in letters.get(&c).into_iter().flatten() {
            if let Some(d) = chamfer_below(pts, real, bound) {
                best = Some(w);
                bound = d;
            }
        }
    }
    best
}

/// Word-level figures (a) of one `style` against `words` (real words as from
/// [`real_words`]): each word's text is synthesized by `style` and written by the pasted
/// baseline ([`pasted_word`]), and both are scored by their chamfer distance to the real word.
/// Words that either method cannot write are left out. Any style can be scored this way,
/// whatever ink it was trained from (tablet or scanned sheets).
pub fn word_figures<R: Rng + ?Sized>(
    style: &Style,
    words: &[(String, Vec<Point>)],
    rng: &mut R,
) -> WordFigures {
    let gap = style.layout.letter_gap.mean;
    let mut wf = WordFigures::default();
    for (text, real) in words {
        let (shape, _) = synthesized_word(style, text, rng);
        let ours = left_align(&pooled(&shape.strokes));
        let base = left_align(&pooled(&pasted_word(style, text, gap)));
        if ours.is_empty() || base.is_empty() {
            continue;
        }
        if bounds(&ours).width() > TOO_WIDE * bounds(real).width() {
            wf.ours_too_wide += 1;
        }
        wf.ours.push(chamfer(&ours, real));
        wf.baseline.push(chamfer(&base, real));
    }
    wf
}

/// Run the evaluation of issue 3 on `inks` (every writer's ink, as read) for `writers`:
/// split each writer ([`split_writer`]), train a style on the training part, then
/// (a) synthesize each held-out word's text and measure its chamfer distance to the real
/// word, against the pasted baseline ([`pasted_word`]); (b) synthesize the held-out word
/// texts, cycled until at least [`IDENTITY_LETTERS`] letters voted, and let every letter
/// vote for the writer with the nearest real held-out letter of the same character, among
/// all `writers`; the same for the baseline's letters. `rng` drives all synthesis.
pub fn evaluate<R: Rng + ?Sized>(
    inks: &[Ink],
    writers: &[&str],
    opts: &TrainOptions,
    rng: &mut R,
) -> Result<Report> {
    let mut timing = Timing::default();
    let t = Instant::now();
    let mut splits = Vec::with_capacity(writers.len());
    let mut styles = Vec::with_capacity(writers.len());
    for &w in writers {
        let split = split_writer(w, inks);
        if split.train.is_empty() || split.held.is_empty() {
            return Err(autopen::Error::Invalid(format!(
                "writer {w}: no words to hold out ({} training inks, {} held-out words)",
                split.train.len(),
                split.held_words
            )));
        }
        styles.push(train(&split.train, opts)?);
        splits.push(split);
    }
    timing.train = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let letters: Vec<_> = splits.iter().map(|s| real_letters(&s.held)).collect();
    let words: Vec<_> = splits.iter().map(|s| real_words(&s.held)).collect();
    timing.real = t.elapsed().as_secs_f64();

    let mut figures = Vec::with_capacity(writers.len());
    for (wi, style) in styles.iter().enumerate() {
        let gap = style.layout.letter_gap.mean;
        // (a) Word level.
        let t = Instant::now();
        let wf = word_figures(style, &words[wi], rng);
        timing.words += t.elapsed().as_secs_f64();
        // (b) Writer identity.
        let t = Instant::now();
        let mut ours = Votes {
            votes: vec![0; writers.len()],
        };
        let mut baseline = ours.clone();
        'cycle: loop {
            let before = ours.total();
            for (text, _) in &words[wi] {
                if ours.total() >= IDENTITY_LETTERS {
                    break 'cycle;
                }
                let (shape, chars) = synthesized_word(style, text, rng);
                for (c, pts) in word_letters(&shape, &chars) {
                    if let Some(v) = nearest_writer(&pts, c, &letters) {
                        ours.votes[v] += 1;
                    }
                }
                for (c, strokes) in pasted_letters(style, text, gap) {
                    let pts = centre_x(&pooled(&strokes));
                    if let Some(v) = nearest_writer(&pts, c, &letters) {
                        baseline.votes[v] += 1;
                    }
                }
            }
            if ours.total() == before {
                break;
            }
        }
        timing.identity += t.elapsed().as_secs_f64();
        figures.push(WriterFigures {
            writer: splits[wi].writer.clone(),
            train_words: splits[wi].train_words,
            held_words: splits[wi].held_words,
            words: wf,
            ours,
            baseline,
        });
    }
    Ok(Report {
        writers: writers.iter().map(|w| w.to_string()).collect(),
        figures,
        timing,
    })
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "(a) word chamfer distance to the real held-out word, x-heights (lower is closer)"
        )?;
        writeln!(
            f,
            "{:<8} {:>5} {:>5} {:>5} | {:>9} {:>9} | {:>9} {:>9} | {:>7} | {:>8}",
            "writer",
            "train",
            "held",
            "words",
            "ours mean",
            "ours med",
            "base mean",
            "base med",
            "ours<bl",
            "too wide"
        )?;
        for w in &self.figures {
            writeln!(
                f,
                "{:<8} {:>5} {:>5} {:>5} | {:>9.3} {:>9.3} | {:>9.3} {:>9.3} | {:>6.0}% | {:>8}",
                w.writer,
                w.train_words,
                w.held_words,
                w.words.ours.len(),
                w.words.ours_mean(),
                w.words.ours_median(),
                w.words.baseline_mean(),
                w.words.baseline_median(),
                100.0 * w.words.ours_closer_share(),
                w.words.ours_too_wide
            )?;
        }
        writeln!(f)?;
        writeln!(
            f,
            "(b) writer identity: votes of each style's letters for the writer of the nearest real held-out letter"
        )?;
        let short: Vec<String> = self
            .writers
            .iter()
            .map(|w| w.chars().take(6).collect())
            .collect();
        write!(f, "{:<8} {:<4}", "style", "by")?;
        for s in &short {
            write!(f, " {s:>6}")?;
        }
        writeln!(f, " | {:>7} {:>6}", "winner", "share")?;
        for (i, w) in self.figures.iter().enumerate() {
            for (label, votes) in [("ours", &w.ours), ("base", &w.baseline)] {
                write!(f, "{:<8} {:<4}", w.writer, label)?;
                for v in &votes.votes {
                    write!(f, " {v:>6}")?;
                }
                let winner = votes.winner().map_or("-".to_string(), |x| short[x].clone());
                writeln!(
                    f,
                    " | {:>7} {:>5.0}%{}",
                    winner,
                    100.0 * votes.share(i),
                    if votes.winner() == Some(i) {
                        ""
                    } else {
                        "  WRONG"
                    }
                )?;
            }
        }
        writeln!(f)?;
        let t = &self.timing;
        writeln!(
            f,
            "time: train {:.2} s, real ink {:.2} s, words (a) {:.2} s, identity (b) {:.2} s, total {:.2} s",
            t.train,
            t.real,
            t.words,
            t.identity,
            t.train + t.real + t.words + t.identity
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use autopen::ink::{Segment, SegmentKind, Stroke};

    /// Three words of two one-stroke letters each (strokes 2w and 2w + 1, the second
    /// letter's stroke starting with a ligature), then an isolated letter (stroke 6).
    fn three_words() -> Ink {
        let mut ink = Ink::new();
        ink.writer = Some("w".into());
        for w in 0..3 {
            let x = 10.0 * w as f64;
            let a = ink.strokes.len();
            ink.strokes.push(Stroke::new(vec![
                Point::new(x, 0.0),
                Point::new(x + 1.0, 0.0),
            ]));
            ink.strokes.push(Stroke::new(vec![
                Point::new(x + 2.0, 0.0),
                Point::new(x + 2.5, 0.0),
                Point::new(x + 3.0, 0.0),
            ]));
            ink.words.push(Span {
                text: format!("a{w}"),
                index: 3 * w,
                ranges: vec![Range::new(PointRef::new(a, 0), PointRef::new(a + 1, 2))],
                line: None,
            });
            ink.segments.push(Segment {
                kind: SegmentKind::Char,
                text: "a".into(),
                index: 3 * w,
                ranges: vec![Range::whole_stroke(a, 2)],
                word: Some(w),
            });
            ink.segments.push(Segment {
                kind: SegmentKind::Ligature,
                text: String::new(),
                index: 3 * w,
                ranges: vec![Range::new(PointRef::new(a + 1, 0), PointRef::new(a + 1, 0))],
                word: Some(w),
            });
            ink.segments.push(Segment {
                kind: SegmentKind::Char,
                text: format!("{w}"),
                index: 3 * w + 1,
                ranges: vec![Range::new(PointRef::new(a + 1, 1), PointRef::new(a + 1, 2))],
                word: Some(w),
            });
        }
        ink.strokes.push(Stroke::new(vec![
            Point::new(50.0, 0.0),
            Point::new(51.0, 1.0),
        ]));
        ink.segments.push(Segment {
            kind: SegmentKind::Char,
            text: "x".into(),
            index: 9,
            ranges: vec![Range::whole_stroke(6, 2)],
            word: None,
        });
        ink
    }

    #[test]
    fn split_words_keeps_held_words_out_of_the_rest() {
        let ink = three_words();
        let (rest, held) = split_words(&ink, |w| w == 1);
        assert_eq!(rest.check(), Ok(()));
        assert_eq!(held.check(), Ok(()));
        let texts = |i: &Ink| i.words.iter().map(|w| w.text.clone()).collect::<Vec<_>>();
        assert_eq!(texts(&rest), ["a0", "a2"]);
        assert_eq!(texts(&held), ["a1"]);
        // The rest: words 0 and 2 (4 strokes) and the isolated letter (1 stroke).
        assert_eq!(rest.strokes.len(), 5);
        assert_eq!(held.strokes.len(), 2);
        assert!(
            held.strokes
                .iter()
                .all(|s| s.points[0].x >= 10.0 && s.points[0].x < 20.0)
        );
        assert!(
            rest.strokes
                .iter()
                .all(|s| !(10.0..20.0).contains(&s.points[0].x))
        );
        // Segments follow their words with remapped word indices; the isolated one stays.
        let seg_words = |i: &Ink| {
            i.segments
                .iter()
                .map(|s| (s.text.clone(), s.word))
                .collect::<Vec<_>>()
        };
        assert_eq!(
            seg_words(&held),
            [
                ("a".into(), Some(0)),
                (String::new(), Some(0)),
                ("1".into(), Some(0))
            ]
        );
        let rest_segs = seg_words(&rest);
        assert_eq!(rest_segs.len(), 7);
        assert!(rest_segs.contains(&("2".into(), Some(1))));
        assert!(rest_segs.contains(&("x".into(), None)));
        // Ranges point at the same points as before.
        let two = rest.segments.iter().find(|s| s.text == "2").unwrap();
        assert_eq!(rest.pieces(&two.ranges)[0][0], Point::new(22.5, 0.0));
        let x = rest.segments.iter().find(|s| s.text == "x").unwrap();
        assert_eq!(rest.pieces(&x.ranges)[0][0], Point::new(50.0, 0.0));
    }

    #[test]
    fn split_writer_holds_out_odd_words_across_inks() {
        let mut a = three_words();
        a.segments.retain(|s| s.word.is_some());
        let b = three_words();
        let s = split_writer("w", &[a, b.clone(), Ink::new()]);
        // Words numbered 0..6 over both inks: 1, 3 and 5 are held, i.e. a1, then a0 and a2.
        assert_eq!((s.train_words, s.held_words), (3, 3));
        let held: Vec<String> = s
            .held
            .iter()
            .flat_map(|i| i.words.iter().map(|w| w.text.clone()))
            .collect();
        assert_eq!(held, ["a1", "a0", "a2"]);
        assert_eq!(s.train.len(), 2);
        assert!(split_writer("other", &[b]).train.is_empty());
    }

    #[test]
    fn votes_winner_and_share() {
        let v = Votes {
            votes: vec![1, 5, 5, 0],
        };
        assert_eq!(v.winner(), Some(1));
        assert!((v.share(2) - 5.0 / 11.0).abs() < 1e-12);
        assert_eq!(Votes { votes: vec![0, 0] }.winner(), None);
    }

    #[test]
    fn chamfer_is_zero_for_equal_sets_and_grows_with_offset() {
        let a: Vec<Point> = (0..20).map(|i| Point::new(i as f64 * 0.1, 0.0)).collect();
        assert_eq!(chamfer(&a, &a), 0.0);
        let b: Vec<Point> = a.iter().map(|p| *p + Point::new(0.0, 0.3)).collect();
        assert!((chamfer(&a, &b) - 0.3).abs() < 1e-12);
    }

    #[test]
    fn chamfer_below_agrees_with_chamfer_under_the_bound() {
        let a: Vec<Point> = (0..30).map(|i| Point::new(i as f64 * 0.1, 0.0)).collect();
        let b: Vec<Point> = (0..20)
            .map(|i| Point::new(i as f64 * 0.12, 0.05 * i as f64))
            .collect();
        let d = chamfer(&a, &b);
        let below = chamfer_below(&a, &b, d + 1e-9).unwrap();
        assert!((below - d).abs() < 1e-12);
        assert_eq!(chamfer_below(&a, &b, d - 1e-9), None);
        assert_eq!(chamfer_below(&a, &[], 10.0), None);
    }
}
