//! Turning the interpreted UNIPEN files that annotate one ink file into one `Ink`: merging
//! their segments (each counted once), telling joining `\@` ligatures from delayed strokes,
//! grouping characters into words and words into lines, and building the text that every
//! segment's `index` counts into.

use super::stream::{Doc, RawSegment, SegType};
use super::{FxMap, FxSet};
use crate::ink::{Hand, Ink, PointRef, Range, Segment, SegmentKind, Span};

/// Letters whose delayed strokes (dots, bars, crosses) are written after the word; a
/// delayed `\@` stroke overlapping one of them goes to it.
pub(super) const DELAYED_LETTERS: &[&str] = &["i", "j", "t", "x", "f"];

/// The dataset credit the UNIPEN data carries.
pub(crate) const LICENSE: &str = "CC BY 4.0";

fn first(ranges: &[Range]) -> PointRef {
    ranges
        .iter()
        .map(|r| r.from)
        .min()
        .unwrap_or(PointRef::new(0, 0))
}

/// Split ranges at stroke boundaries: one range per stroke touched, clipped to the stroke.
pub(super) fn per_stroke(ink: &Ink, ranges: &[Range]) -> Vec<Range> {
    let mut out = Vec::new();
    for r in ranges {
        for s in r.from.stroke..=r.to.stroke {
            let Some(len) = ink.strokes.get(s).map(|st| st.points.len()) else {
                break;
            };
            if len == 0 {
                continue;
            }
            let a = if s == r.from.stroke { r.from.point } else { 0 };
            let b = if s == r.to.stroke {
                r.to.point.min(len - 1)
            } else {
                len - 1
            };
            if a <= b {
                out.push(Range::new(PointRef::new(s, a), PointRef::new(s, b)));
            }
        }
    }
    out
}

/// Horizontal extent (min x, max x) of some ranges of `ink`.
fn x_extent(ink: &Ink, ranges: &[Range]) -> Option<(f64, f64)> {
    let mut out: Option<(f64, f64)> = None;
    for piece in ink.pieces(ranges) {
        for p in piece {
            out = Some(match out {
                Some((lo, hi)) => (lo.min(p.x), hi.max(p.x)),
                None => (p.x, p.x),
            });
        }
    }
    out
}

/// A character segment while the ink is being built.
pub(super) struct Char {
    pub(super) text: String,
    pub(super) ranges: Vec<Range>,
    pub(super) word: Option<usize>,
    index: usize,
}

/// The parts of the merged segments, sorted in writing order: letters (with their word),
/// `\@` marks, words and lines.
struct Parts<'d> {
    chars: Vec<Char>,
    marks: Vec<&'d RawSegment>,
    words: Vec<&'d RawSegment>,
    lines: Vec<&'d RawSegment>,
}

/// What the `\@` marks turned out to be: joining strokes between two letters (`(from,
/// to, range)`), pieces to add to a letter, and delayed strokes still to be placed.
#[derive(Default)]
struct Marks {
    ligatures: Vec<(usize, usize, Range)>,
    additions: Vec<(usize, Vec<Range>)>,
    delayed: Vec<Vec<Range>>,
}

/// One piece of the ink's text, in writing order.
enum Unit {
    Word(usize),
    Char(usize),
    Line(usize),
}

/// Build one `Ink` from the documents that share an ink file (`docs` non-empty, in a
/// deterministic order). Returns the ink and its warnings.
pub(crate) fn build(docs: &[Doc]) -> (Ink, Vec<String>) {
    let mut warnings = Vec::new();
    let mut ink = new_ink(&docs[0]);
    let segs = merge_segments(docs, &ink, &mut warnings);
    let Parts {
        mut chars,
        marks,
        words,
        lines,
    } = sort_parts(segs);
    let mut found = classify_marks(&ink, &chars, marks);
    let letters_of = letters_by_word(&chars, words.len());
    let delayed = std::mem::take(&mut found.delayed);
    let dropped = place_delayed(&ink, &chars, &words, &letters_of, delayed, &mut found);
    for (i, rs) in std::mem::take(&mut found.additions) {
        chars[i].ranges.extend(rs);
        chars[i].ranges = merged(std::mem::take(&mut chars[i].ranges));
    }
    super::dots::reclaim_dots(&ink, &mut chars);
    if dropped > 0 {
        warnings.push(format!(
            "{}: dropped {dropped} `\\@` segment(s) that are neither a joining stroke nor overlap a letter of their word",
            ink.source.as_deref().unwrap_or("UNIPEN")
        ));
    }
    let units = text_units(&words, &chars, &lines);
    let (text, word_index, line_self_index) = compose_text(&units, &words, &mut chars, &lines);
    index_letters_in_words(&words, &letters_of, &word_index, &mut chars, &mut warnings);
    ink.words = word_spans(&words, &lines, &word_index);
    ink.lines = line_spans(&lines, &ink.words, &chars, &line_self_index);
    ink.segments = segments(&chars, found.ligatures);
    if !text.is_empty() {
        ink.text = Some(text);
    }
    (ink, warnings)
}

/// The ink of the first document with its metadata (writer, hand, source, license).
fn new_ink(head: &Doc) -> Ink {
    let mut ink = Ink::new();
    ink.writer = head.writer.clone();
    ink.hand = head.style.as_deref().and_then(|s| match s {
        "PRINTED" => Some(Hand::Printed),
        "CURSIVE" => Some(Hand::Cursive),
        "MIXED" => Some(Hand::Mixed),
        _ => None,
    });
    ink.source = Some(format!("UNIPEN {}", head.rel));
    ink.license = Some(LICENSE.to_string());
    ink.strokes = head.ink.strokes();
    ink
}

/// Every distinct (type, delineation, label) of the documents once; a document whose ink
/// has another number of strokes is ignored with a warning.
fn merge_segments<'d>(
    docs: &'d [Doc],
    ink: &Ink,
    warnings: &mut Vec<String>,
) -> Vec<&'d RawSegment> {
    let mut seen = FxSet::default();
    let mut segs: Vec<&RawSegment> = Vec::new();
    for d in docs {
        if d.ink.stroke_count() != ink.strokes.len() {
            warnings.push(format!(
                "{}: {} strokes where other files including the same ink found {} (its segments are ignored)",
                d.segments
                    .first()
                    .map_or_else(|| d.rel.clone(), |s| s.file.display().to_string()),
                d.ink.stroke_count(),
                ink.strokes.len()
            ));
            continue;
        }
        for s in &d.segments {
            let key = (&s.kind, &s.ranges, &s.label.text, s.label.marks);
            if seen.insert(key) {
                segs.push(s);
            }
        }
    }
    segs
}

/// Sort the segments into letters, marks, words and lines, each in writing order, and
/// give every letter the word it starts in.
fn sort_parts(segs: Vec<&RawSegment>) -> Parts<'_> {
    let mut p = Parts {
        chars: Vec::new(),
        marks: Vec::new(),
        words: Vec::new(),
        lines: Vec::new(),
    };
    for s in segs {
        match s.kind {
            SegType::Character if s.label.is_mark() => p.marks.push(s),
            SegType::Character => p.chars.push(Char {
                text: s.label.text.clone(),
                ranges: s.ranges.clone(),
                word: None,
                index: 0,
            }),
            SegType::Word => p.words.push(s),
            SegType::Text => p.lines.push(s),
            SegType::Other => {}
        }
    }
    p.chars.sort_by_key(|c| first(&c.ranges));
    p.words.sort_by_key(|w| first(&w.ranges));
    p.lines.sort_by_key(|l| first(&l.ranges));
    let word_spans: Vec<&[Range]> = p.words.iter().map(|w| w.ranges.as_slice()).collect();
    let char_firsts: Vec<PointRef> = p.chars.iter().map(|c| first(&c.ranges)).collect();
    for (c, w) in p
        .chars
        .iter_mut()
        .zip(first_containing(&word_spans, &char_firsts))
    {
        c.word = w;
    }
    p
}

/// Ligatures: a mark inside one stroke, right between the end of one letter and the start
/// of the next. A mark touching one letter only is part of it; everything else is a
/// delayed stroke or noise.
fn classify_marks(ink: &Ink, chars: &[Char], marks: Vec<&RawSegment>) -> Marks {
    let mut ends: FxMap<PointRef, usize> = FxMap::default();
    let mut starts: FxMap<PointRef, usize> = FxMap::default();
    for (i, c) in chars.iter().enumerate() {
        for r in &c.ranges {
            ends.entry(r.to).or_insert(i);
            starts.entry(r.from).or_insert(i);
        }
    }
    let mut out = Marks::default();
    for m in marks {
        // A mark may run over several strokes (`12:194-14:4`: the tail of a letter, an i-dot
        // and a t-bar written after the word): judge each stroke's piece on its own.
        for range in per_stroke(ink, &m.ranges) {
            let prev = range
                .from
                .point
                .checked_sub(1)
                .and_then(|p| ends.get(&PointRef::new(range.from.stroke, p)).copied());
            let next = starts
                .get(&PointRef::new(range.to.stroke, range.to.point + 1))
                .copied();
            match (prev, next) {
                // Between two letters in one stroke: the joining stroke.
                (Some(p), Some(n)) => out.ligatures.push((p, n, range)),
                // The tail of a letter before a pen lift, or the lead-in of one after it:
                // part of that letter's stroke.
                (Some(c), None) | (None, Some(c)) => out.additions.push((c, vec![range])),
                (None, None) => out.delayed.push(vec![range]),
            }
        }
    }
    out
}

/// Give each delayed stroke to the letter of its word (or, without words, of the run of
/// letters before it) it overlaps most horizontally, preferring letters that take
/// delayed strokes (i, j, t, x, f), as an addition in `found`. Returns how many
/// overlap no letter and are dropped.
fn place_delayed(
    ink: &Ink,
    chars: &[Char],
    words: &[&RawSegment],
    letters_of: &[Vec<usize>],
    delayed: Vec<Vec<Range>>,
    found: &mut Marks,
) -> usize {
    let mut dropped = 0;
    let extents: Vec<Option<(f64, f64)>> = chars.iter().map(|c| x_extent(ink, &c.ranges)).collect();
    // Which letter and which word each delayed stroke starts in, found for all at once
    // (a file of many marks and many letters must not cost their product).
    let mark_firsts: Vec<PointRef> = delayed.iter().map(|m| first(m)).collect();
    let char_spans: Vec<&[Range]> = chars.iter().map(|c| c.ranges.as_slice()).collect();
    let word_spans: Vec<&[Range]> = words.iter().map(|w| w.ranges.as_slice()).collect();
    let in_char = first_containing(&char_spans, &mark_firsts);
    let in_word = first_containing(&word_spans, &mark_firsts);
    for (k, m) in delayed.into_iter().enumerate() {
        if in_char[k].is_some() {
            continue; // already part of a letter: nothing to add, nothing to count twice
        }
        let candidates: Vec<usize> = if words.is_empty() {
            preceding_run(chars, &extents, mark_firsts[k])
        } else {
            in_word[k].map_or_else(Vec::new, |w| letters_of[w].clone())
        };
        let target = x_extent(ink, &m)
            .and_then(|(lo, hi)| most_overlapped(chars, &extents, &candidates, lo, hi));
        match target {
            Some(i) => found.additions.push((i, m)),
            None => dropped += 1,
        }
    }
    dropped
}

/// Of the `candidates`, the letter whose horizontal extent overlaps `lo..=hi` most (the
/// first of equals), among the letters that take delayed strokes if any overlaps.
fn most_overlapped(
    chars: &[Char],
    extents: &[Option<(f64, f64)>],
    candidates: &[usize],
    lo: f64,
    hi: f64,
) -> Option<usize> {
    let overlapping: Vec<(usize, f64)> = candidates
        .iter()
        .filter_map(|&i| {
            let (clo, chi) = extents[i]?;
            (clo <= hi && lo <= chi).then(|| (i, hi.min(chi) - lo.max(clo)))
        })
        .collect();
    let preferred: Vec<(usize, f64)> = overlapping
        .iter()
        .copied()
        .filter(|(i, _)| DELAYED_LETTERS.contains(&chars[*i].text.as_str()))
        .collect();
    let pool = if preferred.is_empty() {
        overlapping
    } else {
        preferred
    };
    pool.into_iter()
        .fold(None, |best: Option<(usize, f64)>, (i, o)| match best {
            Some((_, bo)) if bo >= o => best,
            _ => Some((i, o)),
        })
        .map(|(i, _)| i)
}

/// The pieces of the text in writing order: words, characters outside words, and lines
/// holding neither.
fn text_units(
    words: &[&RawSegment],
    chars: &[Char],
    lines: &[&RawSegment],
) -> Vec<(PointRef, Unit)> {
    let mut units: Vec<(PointRef, Unit)> = Vec::new();
    for (i, w) in words.iter().enumerate() {
        units.push((first(&w.ranges), Unit::Word(i)));
    }
    for (i, c) in chars.iter().enumerate() {
        if c.word.is_none() {
            units.push((first(&c.ranges), Unit::Char(i)));
        }
    }
    let mut held: Vec<PointRef> = words
        .iter()
        .map(|w| first(&w.ranges))
        .chain(chars.iter().map(|c| first(&c.ranges)))
        .collect();
    held.sort_unstable();
    for (i, l) in lines.iter().enumerate() {
        let holds = l.ranges.iter().any(|r| {
            let at = held.partition_point(|p| *p < r.from);
            held.get(at).is_some_and(|p| *p <= r.to)
        });
        if !holds {
            units.push((first(&l.ranges), Unit::Line(i)));
        }
    }
    units.sort_by_key(|u| u.0);
    units
}

/// The text: the units joined by single spaces. Sets the index of characters outside
/// words; returns the text, each word's index and the index of each line that is a unit.
fn compose_text(
    units: &[(PointRef, Unit)],
    words: &[&RawSegment],
    chars: &mut [Char],
    lines: &[&RawSegment],
) -> (String, Vec<usize>, Vec<Option<usize>>) {
    let mut text = String::new();
    let mut pos = 0usize;
    let mut word_index = vec![0usize; words.len()];
    let mut line_self_index = vec![None; lines.len()];
    for (_, u) in units {
        if !text.is_empty() {
            text.push(' ');
            pos += 1;
        }
        let t = match u {
            Unit::Word(i) => {
                word_index[*i] = pos;
                &words[*i].label.text
            }
            Unit::Char(i) => {
                chars[*i].index = pos;
                &chars[*i].text
            }
            Unit::Line(i) => {
                line_self_index[*i] = Some(pos);
                &lines[*i].label.text
            }
        };
        text.push_str(t);
        pos += t.chars().count();
    }
    (text, word_index, line_self_index)
}

/// Letters inside words: their place in the word's spelling (a warning when the letters
/// do not spell the word).
fn index_letters_in_words(
    words: &[&RawSegment],
    letters_of: &[Vec<usize>],
    word_index: &[usize],
    chars: &mut [Char],
    warnings: &mut Vec<String>,
) {
    for (w, word) in words.iter().enumerate() {
        let spelled: Vec<char> = word.label.text.chars().collect();
        let mut cursor = 0;
        let mut mismatch = false;
        for &i in &letters_of[w] {
            let c = &mut chars[i];
            let ct: Vec<char> = c.text.chars().collect();
            let found =
                (cursor..spelled.len()).find(|&p| !ct.is_empty() && spelled[p..].starts_with(&ct));
            match found {
                Some(p) => {
                    if p != cursor {
                        mismatch = true;
                    }
                    c.index = word_index[w] + p;
                    cursor = p + ct.len();
                }
                None => {
                    mismatch = true;
                    c.index = word_index[w] + cursor.min(spelled.len().saturating_sub(1));
                }
            }
        }
        if mismatch {
            warnings.push(format!(
                "{}:{}: the letter segments of word \"{}\" do not spell it",
                word.file.display(),
                word.line,
                word.label.text
            ));
        }
    }
}

/// The word spans, each with its index and the line it starts in.
fn word_spans(words: &[&RawSegment], lines: &[&RawSegment], word_index: &[usize]) -> Vec<Span> {
    let line_spans: Vec<&[Range]> = lines.iter().map(|l| l.ranges.as_slice()).collect();
    let word_firsts: Vec<PointRef> = words.iter().map(|w| first(&w.ranges)).collect();
    let line_of_word = first_containing(&line_spans, &word_firsts);
    words
        .iter()
        .enumerate()
        .map(|(i, w)| Span {
            text: w.label.text.clone(),
            index: word_index[i],
            ranges: w.ranges.clone(),
            line: line_of_word[i],
        })
        .collect()
}

/// The line spans, each indexed at the first character position inside it: of its words,
/// of the letters that start inside it (a range minimum over the letters in writing
/// order), or its own place in the text.
fn line_spans(
    lines: &[&RawSegment],
    words: &[Span],
    chars: &[Char],
    line_self_index: &[Option<usize>],
) -> Vec<Span> {
    let mut first_word_index = vec![None; lines.len()];
    for w in words {
        if let Some(slot) = w.line.and_then(|l| first_word_index.get_mut(l)) {
            *slot = Some(slot.map_or(w.index, |x: usize| x.min(w.index)));
        }
    }
    let mut letters: Vec<(PointRef, usize)> =
        chars.iter().map(|c| (first(&c.ranges), c.index)).collect();
    letters.sort_unstable();
    let letter_min = RangeMin::new(letters.iter().map(|l| l.1).collect());
    lines
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let in_letters = l.ranges.iter().filter_map(|r| {
                let a = letters.partition_point(|x| x.0 < r.from);
                let b = letters.partition_point(|x| x.0 <= r.to);
                letter_min.min(a, b)
            });
            let inner = first_word_index[i]
                .into_iter()
                .chain(in_letters)
                .chain(line_self_index[i])
                .min()
                .unwrap_or(0);
            Span {
                text: l.label.text.clone(),
                index: inner,
                ranges: l.ranges.clone(),
                line: None,
            }
        })
        .collect()
}

/// The character and ligature segments in writing order.
fn segments(chars: &[Char], ligatures: Vec<(usize, usize, Range)>) -> Vec<Segment> {
    let mut segments: Vec<Segment> = chars
        .iter()
        .map(|c| Segment {
            kind: SegmentKind::Char,
            text: c.text.clone(),
            index: c.index,
            ranges: c.ranges.clone(),
            word: c.word,
        })
        .collect();
    for (p, n, r) in ligatures {
        segments.push(Segment {
            kind: SegmentKind::Ligature,
            text: format!("{}{}", chars[p].text, chars[n].text),
            index: chars[p].index,
            ranges: vec![r],
            word: chars[p].word,
        });
    }
    segments.sort_by_key(|s| first(&s.ranges));
    segments
}

/// For each query point, the index of the first span (in `spans` order) one of whose ranges
/// contains it, as `spans.iter().position(|s| contains(s, q))` would find, in
/// O((spans + queries) log) instead of their product: a sweep over the points in order
/// with the open ranges in a heap by span index, ranges ended before the point dropped as
/// they reach its top.
pub(super) fn first_containing(spans: &[&[Range]], queries: &[PointRef]) -> Vec<Option<usize>> {
    use std::cmp::Reverse;
    let mut starts: Vec<(PointRef, PointRef, usize)> = spans
        .iter()
        .enumerate()
        .flat_map(|(i, rs)| rs.iter().map(move |r| (r.from, r.to, i)))
        .collect();
    starts.sort_unstable_by_key(|s| s.0);
    let mut order: Vec<usize> = (0..queries.len()).collect();
    order.sort_unstable_by_key(|&q| queries[q]);
    let mut open = std::collections::BinaryHeap::new();
    let mut next = 0;
    let mut out = vec![None; queries.len()];
    for q in order {
        let p = queries[q];
        while let Some(&(from, to, i)) = starts.get(next)
            && from <= p
        {
            open.push(Reverse((i, to)));
            next += 1;
        }
        while open.peek().is_some_and(|Reverse((_, to))| *to < p) {
            open.pop();
        }
        out[q] = open.peek().map(|Reverse((i, _))| *i);
    }
    out
}

/// Minimum of any slice of a list in constant time (a sparse table: the minimum of every
/// run of 2^k values).
struct RangeMin {
    levels: Vec<Vec<usize>>,
}

impl RangeMin {
    fn new(values: Vec<usize>) -> RangeMin {
        let mut levels = vec![values];
        let mut width = 1;
        while 2 * width <= levels[0].len() {
            let prev = &levels[levels.len() - 1];
            let next: Vec<usize> = (0..prev.len() - width)
                .map(|i| prev[i].min(prev[i + width]))
                .collect();
            levels.push(next);
            width *= 2;
        }
        RangeMin { levels }
    }

    /// The minimum of values `a..b`, `None` when the slice is empty.
    fn min(&self, a: usize, b: usize) -> Option<usize> {
        if a >= b || b > self.levels[0].len() {
            return None;
        }
        let k = (usize::BITS - 1 - (b - a).leading_zeros()) as usize;
        let level = &self.levels[k];
        Some(level[a].min(level[b - (1 << k)]))
    }
}

/// The letters of each word (indices into `chars`, in order).
pub(super) fn letters_by_word(chars: &[Char], words: usize) -> Vec<Vec<usize>> {
    let mut out = vec![Vec::new(); words];
    for (i, c) in chars.iter().enumerate() {
        if let Some(w) = c.word.and_then(|w| out.get_mut(w)) {
            w.push(i);
        }
    }
    out
}

/// Ranges sorted, with ranges that touch or overlap inside one stroke joined (a letter's
/// tail appended to it stays one piece of ink).
pub(super) fn merged(mut ranges: Vec<Range>) -> Vec<Range> {
    ranges.sort_by_key(|r| (r.from, r.to));
    let mut out: Vec<Range> = Vec::with_capacity(ranges.len());
    for r in ranges {
        if let Some(last) = out.last_mut()
            && last.to.stroke == r.from.stroke
            && r.from.point <= last.to.point + 1
        {
            last.to = last.to.max(r.to);
            continue;
        }
        out.push(r);
    }
    out
}

/// Without word segments: the characters written just before point `p` that run left to
/// right up to it (one word or line of writing), as candidates for a delayed stroke.
fn preceding_run(chars: &[Char], extents: &[Option<(f64, f64)>], p: PointRef) -> Vec<usize> {
    let Some(last) = chars.iter().rposition(|c| first(&c.ranges) < p) else {
        return Vec::new();
    };
    let mut run = vec![last];
    let mut k = last;
    while k > 0 {
        let (Some((lo, hi)), Some((plo, _))) = (extents[k], extents[k - 1]) else {
            break;
        };
        if plo > lo + 0.5 * (hi - lo) {
            break;
        }
        k -= 1;
        run.push(k);
    }
    run
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(s0: usize, p0: usize, s1: usize, p1: usize) -> Range {
        Range::new(PointRef::new(s0, p0), PointRef::new(s1, p1))
    }

    #[test]
    fn touching_ranges_merge() {
        assert_eq!(
            merged(vec![
                r(3, 0, 3, 5),
                r(1, 0, 1, 9),
                r(3, 6, 3, 8),
                r(4, 0, 4, 2)
            ]),
            [r(1, 0, 1, 9), r(3, 0, 3, 8), r(4, 0, 4, 2)]
        );
        assert_eq!(merged(vec![r(0, 0, 1, 4), r(1, 5, 1, 7)]), [r(0, 0, 1, 7)]);
        assert_eq!(
            merged(vec![r(0, 0, 0, 4), r(0, 6, 0, 7)]),
            [r(0, 0, 0, 4), r(0, 6, 0, 7)]
        );
    }

    fn contains(ranges: &[Range], p: PointRef) -> bool {
        ranges.iter().any(|r| r.from <= p && p <= r.to)
    }

    #[test]
    fn first_containing_matches_the_linear_search() {
        // Overlapping, nested, backwards and multi-range spans, queries in any order.
        let spans: Vec<Vec<Range>> = vec![
            vec![r(0, 5, 0, 9)],
            vec![r(0, 0, 2, 3), r(4, 0, 4, 1)],
            vec![r(1, 0, 1, 2)],
            vec![r(3, 5, 3, 1)],
            vec![r(0, 7, 0, 7), r(3, 0, 5, 0)],
        ];
        let refs: Vec<&[Range]> = spans.iter().map(Vec::as_slice).collect();
        let mut queries = Vec::new();
        for s in 0..6 {
            for p in (0..11).rev() {
                queries.push(PointRef::new(s, p));
            }
        }
        let fast = first_containing(&refs, &queries);
        for (q, got) in queries.iter().zip(&fast) {
            let want = spans.iter().position(|s| contains(s, *q));
            assert_eq!(*got, want, "{q:?}");
        }
    }

    #[test]
    fn range_minimum_matches_the_slice_minimum() {
        let values = vec![5, 3, 8, 1, 9, 2, 7, 7, 4, 6, 0];
        let rm = RangeMin::new(values.clone());
        for a in 0..=values.len() {
            for b in a..=values.len() {
                assert_eq!(rm.min(a, b), values[a..b].iter().min().copied(), "{a}..{b}");
            }
        }
    }
}
