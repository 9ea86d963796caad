//! Aligning the known text of a word or paragraph line to its traced ink: words are the
//! ink clusters between the widest horizontal gaps, characters split each word at thin ink
//! where each letter is about as wide as the writer makes it ([`LetterWidths`], from their
//! boxes; all cuts of a word chosen together by dynamic programming), and where one
//! pen-down runs from a letter into the next the ink around the cut is the ligature — unless
//! the line is printed, where that is two letters touching and the stroke is cut in two.
//! Along one pen-down the letters follow each other in text order (a loop that reaches over
//! a neighbour's column stays with its letter, and a stroke the tracer followed from its
//! right end is turned round), and a letter's pieces that touch are merged into the
//! pen-down the writer made ([`super::merge`]).

use crate::geom::Point;
use crate::geom::polyline::bounds;
use crate::ink::{Ink, PointRef, Range, SegmentKind};
use crate::style::samples::median_of;
use std::collections::BTreeMap;

/// A labelled piece of a line, before it is put into an `Ink`.
#[derive(Clone, Debug, PartialEq)]
pub struct LineSegment {
    /// Character or ligature.
    pub kind: SegmentKind,
    /// The character, or the two characters a ligature joins.
    pub text: String,
    /// Position in the line's text, in characters (a ligature: the character it leaves).
    pub index: usize,
    /// The word (index into [`AlignedLine::words`]).
    pub word: usize,
    /// Point ranges, stroke numbers relative to the line's first stroke.
    pub ranges: Vec<Range>,
}

/// A word of a line with its strokes.
#[derive(Clone, Debug, PartialEq)]
pub struct LineWord {
    /// The word.
    pub text: String,
    /// Position of its first character in the line's text.
    pub index: usize,
    /// The strokes (relative to the line's first stroke), whole.
    pub strokes: Vec<usize>,
}

/// The result of aligning a line: the strokes in their new (writing) order, words, segments.
#[derive(Clone, Debug, PartialEq)]
pub struct AlignedLine {
    /// The strokes, reordered word by word.
    pub strokes: Vec<Vec<Point>>,
    /// Words in order.
    pub words: Vec<LineWord>,
    /// Character and ligature segments in writing order.
    pub segments: Vec<LineSegment>,
}

/// How wide the writer makes each character, relative to their x-height, as measured in
/// the isolated boxes of their sheets: the letter cuts of a word are placed in proportion
/// to these widths (the writer's own, not typical ones: a narrow hand's `m` is not a wide
/// hand's). Characters not measured fall back to [`char_weight`] times the writer's `n`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LetterWidths {
    /// Median width over x-height per character.
    pub widths: BTreeMap<char, f64>,
}

/// Lower-case letters whose height is the x-height (the box x-height is their median).
const X_HEIGHT_LETTERS: &str = "acemnorsuvwxz";

impl LetterWidths {
    /// Measure the isolated characters (`Char` segments outside words) of `inks`: each
    /// character's median bounding-box width over the median height of the x-height
    /// letters. Empty when there are no x-height letters to scale by.
    pub fn measure(inks: &[Ink]) -> LetterWidths {
        let mut by_char: BTreeMap<char, Vec<f64>> = BTreeMap::new();
        let mut heights = Vec::new();
        for ink in inks {
            for seg in &ink.segments {
                let mut chars = seg.text.chars();
                let (Some(c), None) = (chars.next(), chars.next()) else {
                    continue;
                };
                if seg.kind != SegmentKind::Char || seg.word.is_some() {
                    continue;
                }
                let b = bounds(ink.pieces(&seg.ranges).into_iter().flatten());
                if b.is_empty() {
                    continue;
                }
                by_char.entry(c).or_default().push(b.width());
                if X_HEIGHT_LETTERS.contains(c) {
                    heights.push(b.height());
                }
            }
        }
        let xh = median_of(heights);
        if xh <= 0.0 {
            return LetterWidths::default();
        }
        LetterWidths {
            widths: by_char
                .into_iter()
                .map(|(c, v)| (c, median_of(v) / xh))
                .filter(|(_, w)| *w > 0.0)
                .collect(),
        }
    }

    /// The weight of `c` for placing cuts: its measured width, but not less than its
    /// [`char_weight`] scaled by the measured `n` (or that weight as is when nothing was
    /// measured). A printed hand's boxed l is a bar a tenth of an x-height wide, while the
    /// same writer's l inside a cursive word is a loop with its share of the joins: cut at
    /// the box width, the word left the l a sliver of its ink.
    pub fn weight(&self, c: char) -> f64 {
        let typical = super::core::char_weight(c) * self.widths.get(&'n').copied().unwrap_or(1.0);
        self.widths.get(&c).map_or(typical, |&w| w.max(typical))
    }
}

fn x_span(s: &[Point]) -> (f64, f64) {
    s.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.x), b.max(p.x))
        })
}

/// Align `text` to the traced strokes of its line (in page mm), cutting words into letters
/// in proportion to `widths` (the writer's, from their boxes; [`LetterWidths::default`]
/// for typical widths). Fails with a message when the ink cannot hold the text (fewer ink
/// clusters than words).
pub fn align_line(
    text: &str,
    strokes: Vec<Vec<Point>>,
    widths: &LetterWidths,
) -> Result<AlignedLine, String> {
    let words = super::core::words_of(text);
    if words.is_empty() {
        return Err("the line has no text".into());
    }
    let strokes: Vec<Vec<Point>> = strokes.into_iter().filter(|s| !s.is_empty()).collect();
    let spans: Vec<(f64, f64)> = strokes.iter().map(|s| x_span(s)).collect();
    let found = super::core::word_groups(&spans, words.len())?;
    let pieces: Vec<usize> = found.iter().map(|g| g.clusters).collect();
    let groups: Vec<Vec<usize>> = found.into_iter().map(|g| g.strokes).collect();
    // Does the writer print this line? Count the letter pairs that stand on separate ink
    // (gaps between a word's clusters) against all pairs of the line's words.
    let (mut pairs, mut separate) = (0usize, 0usize);
    for (&p, (_, word)) in pieces.iter().zip(&words) {
        let n = word.chars().count().saturating_sub(1);
        pairs += n;
        separate += p.saturating_sub(1).min(n);
    }
    let printed = separate as f64 >= PRINTED_SHARE * pairs as f64 && pairs > 0;
    let mut out = AlignedLine {
        strokes: Vec::new(),
        words: Vec::new(),
        segments: Vec::new(),
    };
    for (w, (((offset, word), group), &p)) in words.iter().zip(groups).zip(&pieces).enumerate() {
        // Writing order inside the word: long strokes left to right, then the small marks.
        let ordered = crate::geom::polyline::order_strokes(
            group.iter().map(|&k| strokes[k].clone()).collect(),
        );
        let first = out.strokes.len();
        out.strokes.extend(ordered);
        let ws: Vec<usize> = (first..out.strokes.len()).collect();
        out.words.push(LineWord {
            text: word.clone(),
            index: *offset,
            strokes: ws.clone(),
        });
        // A word of a printed line that is mostly joined was joined on purpose.
        let n = word.chars().count().saturating_sub(1);
        let word_printed = 2 * p.saturating_sub(1).min(n) > n;
        align_word(
            &mut out,
            w,
            *offset,
            word,
            &ws,
            printed && word_printed,
            widths,
        );
    }
    Ok(out)
}

/// Share of a line's letter pairs that must stand on separate ink for the line to count as
/// printed: then ink running from one letter into the next is letters touching, not a join.
/// Printing writers lift the pen between almost all letters (the kai printers join 2–18% of
/// their pairs, and a touch looks like a join on paper), cursive ones join almost all.
pub const PRINTED_SHARE: f64 = 0.4;

/// Where to cut a word into its letters: the cuts (one fewer than letters) that together
/// best balance thin ink (few points per column bin of `hist`) against each letter's width
/// deviating from its expected width (`wc`, in proportion, scaled to the word's width),
/// with every letter at least a quarter of its expected width; found by dynamic
/// programming over pairs of bins (each letter scored by its own two cuts, so that one
/// wide letter does not push every later cut off its expected place).
fn cut_positions(wc: &[f64], hist: &[usize], x0: f64, width: f64, bin: f64) -> Vec<f64> {
    let n = wc.len();
    let nb = hist.len();
    if n < 2 {
        return Vec::new();
    }
    let total: f64 = wc.iter().sum::<f64>().max(1e-9);
    let unit = width / total; // mm per unit of letter weight
    let x_of = |b: usize| x0 + (b as f64 + 0.5) * bin;
    // Smoothed, normalized ink density.
    let dens: Vec<f64> = (0..nb)
        .map(|b| {
            let lo = b.saturating_sub(1);
            let hi = (b + 1).min(nb - 1);
            hist[lo..=hi].iter().sum::<usize>() as f64 / (hi - lo + 1) as f64
        })
        .collect();
    let peak = dens.iter().cloned().fold(1e-9, f64::max);
    let at = |b: usize| dens[b] / peak;
    // Deviation of letter k's width (from x = a to x = b) from its expected width.
    let letter = |k: usize, a: f64, b: f64| {
        let e = wc[k] * unit;
        let d = (b - a - e) / e.max(1e-9);
        if b - a < 0.25 * e {
            f64::INFINITY
        } else {
            d * d
        }
    };
    // Positions: 0 is the word's left end, 1..=nb the bins, nb + 1 its right end.
    let x_at = |p: usize| match p {
        0 => x0,
        p if p > nb => x0 + width,
        p => x_of(p - 1),
    };
    let found = super::core::best_partition(
        n,
        nb + 1,
        |k, a, b| letter(k, x_at(a), x_at(b)),
        |p| at(p - 1),
        |_, b| 0..b,
    );
    match found {
        Some((cuts, _)) => cuts.into_iter().map(x_at).collect(),
        None => {
            // Too narrow for the letters: proportional cuts.
            let mut acc = 0.0;
            wc[..n - 1]
                .iter()
                .map(|w| {
                    acc += w;
                    x0 + acc * unit
                })
                .collect()
        }
    }
}

/// Cut the word's strokes (`ws`, the last strokes of `out`, and their deslanted copies)
/// wherever the letter (`char_at` of the deslanted x) changes along a long stroke, so that
/// each piece lies over one letter; returns the new stroke numbers and deslanted pieces.
fn split_touching(
    out: &mut AlignedLine,
    ws: &[usize],
    sheared: Vec<Vec<Point>>,
    char_at: &dyn Fn(f64) -> usize,
) -> (Vec<usize>, Vec<Vec<Point>>) {
    let Some(&first) = ws.first() else {
        return (Vec::new(), sheared);
    };
    let avg_len = sheared
        .iter()
        .map(|s| crate::geom::polyline::length(s))
        .fold(0.0, f64::max);
    let raw: Vec<Vec<Point>> = out.strokes.drain(first..).collect();
    let mut new_sheared = Vec::new();
    for (r, s) in raw.into_iter().zip(sheared) {
        // Short marks keep their single label whatever they cross.
        if s.len() < 2 || crate::geom::polyline::length(&s) < 0.1 * avg_len {
            out.strokes.push(r);
            new_sheared.push(s);
            continue;
        }
        let mut from = 0;
        for i in 1..=s.len() {
            if i == s.len() || char_at(s[i].x) != char_at(s[i - 1].x) {
                // A piece of one point is kept with its neighbour (no dots from a cut).
                if i - from >= 2 || i == s.len() {
                    out.strokes.push(r[from..i].to_vec());
                    new_sheared.push(s[from..i].to_vec());
                    from = i;
                }
            }
        }
    }
    ((first..out.strokes.len()).collect(), new_sheared)
}

/// How far on either side of a cut between joined letters the ink goes to the ligature, as
/// a share of the word's mean letter width. The rest of the connecting stroke stays with
/// the letters, as a tablet's labels keep it: a wider carve takes the entry and exit strokes
/// off the letters and hands them to the ligature samples. Measured on the kai writers'
/// sheets (examples/bench_scan_style.rs): 0.10 and 0.05 write closest to the tablet styles,
/// 0.15 a little further, 0 further still.
const LIGATURE_REACH: f64 = 0.10;

/// Largest slant the cuts follow, as dx/dy (about 35°).
const MAX_LEAN: f64 = 0.7;

/// How far a word's steep strokes lean to the right, as dx per unit of height (positive:
/// the tops are to the right of the bottoms): the length-weighted median of dx/dy over the
/// pieces of pen path steeper than 45°. Letters are cut along this slant, not vertically,
/// so that the ascender of a slanted l is not given to its right neighbour.
pub fn lean(strokes: &[&[Point]]) -> f64 {
    let mut v: Vec<(f64, f64)> = Vec::new();
    for s in strokes {
        for pair in s.windows(2) {
            let d = pair[1] - pair[0];
            if d.y.abs() > d.x.abs() && d.y.abs() > 1e-9 {
                v.push((-d.x / d.y, d.norm()));
            }
        }
    }
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let half = v.iter().map(|e| e.1).sum::<f64>() / 2.0;
    let mut acc = 0.0;
    for (k, w) in &v {
        acc += w;
        if acc >= half {
            return k.clamp(-MAX_LEAN, MAX_LEAN);
        }
    }
    0.0
}

/// The letter of every point of a long stroke (deslanted x), such that the letters follow
/// one another along the pen path: one pen-down writes its letters in order, each once,
/// so a letter's ink is one run of the stroke even where a loop or an exit stroke reaches
/// over into the neighbour's column. Chosen by dynamic programming to put the fewest
/// millimetres outside their letter's column (`bounds[l]..bounds[l + 1]`), the letters
/// running left to right or (a stroke traced from its right end) right to left, whichever
/// fits better.
fn monotone_labels(s: &[Point], bounds: &[f64]) -> (Vec<usize>, bool) {
    let n = bounds.len().saturating_sub(1).max(1);
    // Distance to letter l's column, half-open as `char_at` has it (the end columns run on).
    let outside = |x: f64, l: usize| {
        if l > 0 && x < bounds[l] {
            bounds[l] - x
        } else if l + 1 < n && x >= bounds[l + 1] {
            x - bounds[l + 1] + 1e-9
        } else {
            0.0
        }
    };
    // Labels non-decreasing along `xs`, and their cost.
    let rising = |xs: &mut dyn Iterator<Item = f64>| -> (f64, Vec<usize>) {
        let mut cost = vec![0.0; n];
        let mut back: Vec<Vec<usize>> = Vec::new();
        for (i, x) in xs.enumerate() {
            let mut from = vec![0usize; n];
            let mut next = vec![0.0; n];
            // Best predecessor among labels up to l (a prefix minimum).
            let (mut best, mut arg) = (f64::INFINITY, 0usize);
            for l in 0..n {
                if cost[l] < best {
                    best = cost[l];
                    arg = l;
                }
                from[l] = arg;
                next[l] = if i == 0 { 0.0 } else { best } + outside(x, l);
            }
            cost = next;
            back.push(from);
        }
        let (mut l, total) = cost
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .map_or((0, 0.0), |(l, c)| (l, *c));
        let mut labels = vec![0usize; back.len()];
        for i in (0..back.len()).rev() {
            labels[i] = l;
            if i > 0 {
                l = back[i][l];
            }
        }
        (total, labels)
    };
    let (forward, labels) = rising(&mut s.iter().map(|p| p.x));
    let (backward, mut reversed) = rising(&mut s.iter().rev().map(|p| p.x));
    if backward < forward {
        reversed.reverse();
        (reversed, true)
    } else {
        (labels, false)
    }
}

/// Cut one word's strokes into its characters and ligatures; in a `printed` line, a stroke
/// that runs from one letter into the next is cut there into two pen-downs (touching
/// letters, not joined ones).
fn align_word(
    out: &mut AlignedLine,
    w: usize,
    offset: usize,
    word: &str,
    ws: &[usize],
    printed: bool,
    widths: &LetterWidths,
) {
    let wc: Vec<char> = word.chars().collect();
    let sheared = deslant(out, ws);
    let (bounds, avg) = letter_bounds(&wc, &sheared, widths);
    let char_at = |x: f64| column_of(&bounds, x);
    let (ws, sheared) = if printed {
        split_touching(out, ws, sheared, &char_at)
    } else {
        (ws.to_vec(), sheared)
    };
    if let Some(lw) = out.words.get_mut(w) {
        lw.strokes = ws.clone();
    }
    let lig = LIGATURE_REACH * avg;
    let mut char_ranges: Vec<Vec<Range>> = vec![Vec::new(); wc.len()];
    let mut ligatures: Vec<(usize, Range)> = Vec::new();
    for (&k, s) in ws.iter().zip(sheared) {
        let (s, labels) = stroke_labels(out, k, s, &bounds, avg);
        let (trimmed, carved) = carve_ligatures(&s, &label_runs(&labels), &bounds, lig, k);
        ligatures.extend(carved);
        for (l, a, b) in trimmed {
            if a <= b {
                char_ranges[l].push(Range::new(PointRef::new(k, a), PointRef::new(k, b)));
            }
        }
    }
    push_word_segments(out, w, offset, &wc, char_ranges, ligatures);
    super::merge::merge_letter_pieces(out, w, super::merge::TOUCH_MM);
    out.segments
        .sort_by_key(|s| (s.word, s.ranges.first().map(|r| r.from)));
}

/// The word's strokes (`ws` of `out`) in deslanted x, x + lean · (y − y_mid), so that
/// slanted letters stand upright and are cut along their slant.
fn deslant(out: &AlignedLine, ws: &[usize]) -> Vec<Vec<Point>> {
    let k_lean = lean(
        &ws.iter()
            .map(|&k| out.strokes[k].as_slice())
            .collect::<Vec<_>>(),
    );
    let (ylo, yhi) = ws
        .iter()
        .flat_map(|&k| out.strokes[k].iter())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.y), b.max(p.y))
        });
    let y_mid = if ylo.is_finite() {
        (ylo + yhi) / 2.0
    } else {
        0.0
    };
    ws.iter()
        .map(|&k| {
            out.strokes[k]
                .iter()
                .map(|p| Point::new(p.x + k_lean * (p.y - y_mid), p.y))
                .collect()
        })
        .collect()
}

/// Column bin width for the ink density the cuts snap to (mm).
const DENSITY_BIN: f64 = 0.2;

/// The letters' column boundaries across the deslanted word (one more than letters: the
/// outer two lie a millimetre beyond the ink), cut at thin ink in proportion to the
/// writer's letter widths; and the word's mean letter width.
fn letter_bounds(wc: &[char], sheared: &[Vec<Point>], widths: &LetterWidths) -> (Vec<f64>, f64) {
    let (x0, x1) = sheared
        .iter()
        .map(|s| x_span(s))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (c, d)| {
            (a.min(c), b.max(d))
        });
    let width = (x1 - x0).max(1e-6);
    let avg = width / wc.len() as f64;
    let nb = ((width / DENSITY_BIN).ceil() as usize).max(1) + 1;
    let mut hist = vec![0usize; nb];
    for p in sheared.iter().flatten() {
        hist[(((p.x - x0) / DENSITY_BIN) as usize).min(nb - 1)] += 1;
    }
    let weights: Vec<f64> = wc.iter().map(|&c| widths.weight(c)).collect();
    let mut bounds = vec![x0 - 1.0];
    bounds.extend(cut_positions(&weights, &hist, x0, width, DENSITY_BIN));
    bounds.push(x1 + 1.0);
    (bounds, avg)
}

/// The letter whose column holds deslanted `x` (the end columns run on beyond the ink).
fn column_of(bounds: &[f64], x: f64) -> usize {
    let last = bounds.len().saturating_sub(2);
    (1..bounds.len())
        .find(|&k| x < bounds[k])
        .map_or(last, |k| k - 1)
}

/// The letter of every point of stroke `k` (deslanted `s`): a short mark belongs whole to
/// the letter under its middle, a long stroke's letters follow its pen path in text order
/// ([`monotone_labels`]); a stroke traced from its right end is turned round, in `out` as
/// well. Returns the (possibly turned) deslanted stroke and its labels.
fn stroke_labels(
    out: &mut AlignedLine,
    k: usize,
    mut s: Vec<Point>,
    bounds: &[f64],
    avg: f64,
) -> (Vec<Point>, Vec<usize>) {
    if crate::geom::polyline::length(&s) < 0.6 * avg {
        let (a, b) = x_span(&s);
        let l = column_of(bounds, (a + b) / 2.0);
        let n = s.len();
        return (s, vec![l; n]);
    }
    let (labels, backwards) = monotone_labels(&s, bounds);
    if !backwards {
        return (s, labels);
    }
    // Traced from its right end: a pen-down writes its letters in text order.
    s.reverse();
    out.strokes[k].reverse();
    (s, labels.into_iter().rev().collect())
}

/// A run of one letter's label along a stroke: (label, first point, last point).
type Run = (usize, usize, usize);

/// Runs of one label along a stroke.
fn label_runs(labels: &[usize]) -> Vec<Run> {
    let mut runs: Vec<Run> = Vec::new();
    for (i, &l) in labels.iter().enumerate() {
        match runs.last_mut() {
            Some(r) if r.0 == l => r.2 = i,
            _ => runs.push((l, i, i)),
        }
    }
    runs
}

/// Carve a ligature out of stroke `k` (deslanted `s`) wherever a run of one letter hands
/// over to the next letter: the points within `lig` of the cut, but never more than half
/// of either letter's run (a narrow letter, a cursive l between its neighbours' columns,
/// would otherwise be carved down to a single point). Returns the letters' runs as trimmed
/// and the ligatures (the letter they leave, their range).
fn carve_ligatures(
    s: &[Point],
    runs: &[Run],
    bounds: &[f64],
    lig: f64,
    k: usize,
) -> (Vec<Run>, Vec<(usize, Range)>) {
    let mut trimmed = runs.to_vec();
    let mut ligatures = Vec::new();
    for r in 1..runs.len() {
        let (ra, rb) = (runs[r - 1], runs[r]);
        if rb.0 != ra.0 + 1 {
            continue;
        }
        let cut = bounds[rb.0];
        let a_min = ra.2 - (ra.2 - ra.1) / 2;
        let b_max = rb.1 + (rb.2 - rb.1) / 2;
        let mut a = trimmed[r - 1].2;
        while a > trimmed[r - 1].1.max(a_min) && (s[a].x - cut).abs() < lig {
            a -= 1;
        }
        let mut b = trimmed[r].1;
        while b < trimmed[r].2.min(b_max) && (s[b].x - cut).abs() < lig {
            b += 1;
        }
        if a + 1 < b {
            ligatures.push((
                ra.0,
                Range::new(PointRef::new(k, a + 1), PointRef::new(k, b - 1)),
            ));
            trimmed[r - 1].2 = a;
            trimmed[r].1 = b;
        }
    }
    (trimmed, ligatures)
}

/// Put word `w`'s letters (those that got ink) and ligatures into `out.segments`.
fn push_word_segments(
    out: &mut AlignedLine,
    w: usize,
    offset: usize,
    wc: &[char],
    char_ranges: Vec<Vec<Range>>,
    ligatures: Vec<(usize, Range)>,
) {
    for (c, ranges) in char_ranges.into_iter().enumerate() {
        if !ranges.is_empty() {
            out.segments.push(LineSegment {
                kind: SegmentKind::Char,
                text: wc[c].to_string(),
                index: offset + c,
                word: w,
                ranges,
            });
        }
    }
    for (c, r) in ligatures {
        out.segments.push(LineSegment {
            kind: SegmentKind::Ligature,
            text: format!("{}{}", wc[c], wc[(c + 1).min(wc.len() - 1)]),
            index: offset + c,
            word: w,
            ranges: vec![r],
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(x0: f64, x1: f64, y: f64) -> Vec<Point> {
        (0..=20)
            .map(|i| Point::new(x0 + (x1 - x0) * i as f64 / 20.0, y))
            .collect()
    }

    #[test]
    fn lean_of_slanted_strokes() {
        // Strokes leaning 20° to the right: the tops are to the right of the bottoms.
        let k = 20f64.to_radians().tan();
        let up: Vec<Point> = (0..=10)
            .map(|i| Point::new(k * i as f64, -(i as f64)))
            .collect();
        let down: Vec<Point> = up.iter().rev().map(|p| *p + Point::new(3.0, 0.0)).collect();
        let flat = line(0.0, 20.0, 0.0);
        let l = lean(&[&up, &down, &flat]);
        assert!((l - k).abs() < 1e-9, "{l}");
        let mirrored: Vec<Point> = up.iter().map(|p| Point::new(-p.x, p.y)).collect();
        assert!((lean(&[&mirrored]) + k).abs() < 1e-9);
        assert_eq!(lean(&[&flat]), 0.0);
    }

    #[test]
    fn labels_follow_the_pen_path_in_text_order() {
        // Three letter columns; the stroke runs left to right but pokes into the second
        // column and comes back (a loop reaching over), then goes on.
        let bounds = [-1.0, 10.0, 20.0, 31.0];
        let xs = [
            0.0, 3.0, 6.0, 9.0, 11.0, 12.0, 8.0, 12.0, 15.0, 18.0, 22.0, 26.0, 30.0,
        ];
        let stroke: Vec<Point> = xs.iter().map(|&x| Point::new(x, 0.0)).collect();
        let (labels, backwards) = monotone_labels(&stroke, &bounds);
        assert!(!backwards);
        assert!(labels.windows(2).all(|w| w[0] <= w[1]), "{labels:?}");
        assert_eq!((labels[0], labels[labels.len() - 1]), (0, 2));
        // Column by column, the excursion would hand the ink back and forth.
        let by_column: Vec<usize> = xs
            .iter()
            .map(|&x| (1..bounds.len()).find(|&k| x < bounds[k]).unwrap() - 1)
            .collect();
        assert!(by_column.windows(2).any(|w| w[0] > w[1]));
        // Traced from the right end: the same letters, found running backwards.
        let reversed: Vec<Point> = stroke.iter().rev().copied().collect();
        let (back, backwards) = monotone_labels(&reversed, &bounds);
        assert!(backwards);
        assert_eq!(back.iter().rev().copied().collect::<Vec<_>>(), labels);
    }

    #[test]
    fn two_words_joined_letters_get_a_ligature() {
        // "ab": one stroke 0..10 mm; "c": a separate stroke at 20..25 mm.
        let strokes = vec![line(20.0, 25.0, 5.0), line(0.0, 10.0, 5.0)];
        let a = align_line("ab c", strokes, &LetterWidths::default()).unwrap();
        assert_eq!(a.words.len(), 2);
        assert_eq!(a.words[0].text, "ab");
        let kinds: Vec<(SegmentKind, &str)> = a
            .segments
            .iter()
            .map(|s| (s.kind, s.text.as_str()))
            .collect();
        assert_eq!(
            kinds,
            vec![
                (SegmentKind::Char, "a"),
                (SegmentKind::Ligature, "ab"),
                (SegmentKind::Char, "b"),
                (SegmentKind::Char, "c")
            ]
        );
        // The word's stroke comes first after reordering.
        assert!(a.strokes[0][0].x < 1.0);
        assert!(align_line("a b c d e", a.strokes.clone(), &LetterWidths::default()).is_err());
    }

    #[test]
    fn a_joined_word_traced_from_its_right_end_is_turned_round() {
        // "ab" as one stroke drawn from x = 10 back to 0 (the tracer started at the end).
        let a = align_line("ab", vec![line(10.0, 0.0, 5.0)], &LetterWidths::default()).unwrap();
        let stroke = &a.strokes[0];
        assert!(stroke[0].x < stroke[stroke.len() - 1].x);
        let texts: Vec<&str> = a.segments.iter().map(|s| s.text.as_str()).collect();
        assert_eq!(texts, vec!["a", "ab", "b"]);
        // The a is the ink at the left, the b at the right.
        let x_of = |i: usize| stroke[a.segments[i].ranges[0].from.point].x;
        assert!(x_of(0) < 1.0 && x_of(2) > 4.0, "{:?}", a.segments);
    }

    #[test]
    fn touching_letters_of_a_printed_word_are_cut_apart() {
        // "abcd": a and b stand alone, c and d are one stroke; most pairs are separate, so
        // the word is printed and c-d is a touch: two pen-downs, no ligature.
        let strokes = vec![
            line(0.0, 2.0, 5.0),
            line(4.0, 6.0, 5.0),
            line(8.0, 14.0, 5.0),
        ];
        let a = align_line("abcd", strokes.clone(), &LetterWidths::default()).unwrap();
        assert!(
            a.segments.iter().all(|s| s.kind == SegmentKind::Char),
            "{:?} {:?}",
            a.segments,
            a.strokes
        );
        let stroke_of = |c: &str| {
            a.segments
                .iter()
                .find(|s| s.text == c)
                .map(|s| s.ranges[0].from.stroke)
                .unwrap()
        };
        assert_ne!(stroke_of("c"), stroke_of("d"));
        assert_eq!(a.strokes.len(), 4);
        assert_eq!(a.words[0].strokes, vec![0, 1, 2, 3]);
        // Written as one joined run ("abcd" in one stroke), the pairs are joined.
        let joined =
            align_line("abcd", vec![line(0.0, 14.0, 5.0)], &LetterWidths::default()).unwrap();
        let ligatures = joined
            .segments
            .iter()
            .filter(|s| s.kind == SegmentKind::Ligature)
            .count();
        assert_eq!(ligatures, 3);
    }

    #[test]
    fn letter_widths_are_measured_over_the_box_x_height() {
        let mut ink = Ink::new();
        let mut add = |c: &str, w: f64, h: f64| {
            let k = ink.strokes.len();
            let pts = vec![Point::new(0.0, 0.0), Point::new(w, h)];
            ink.strokes.push(crate::ink::Stroke::new(pts));
            ink.segments.push(crate::ink::Segment {
                kind: SegmentKind::Char,
                text: c.into(),
                index: k,
                ranges: vec![Range::whole_stroke(k, 2)],
                word: None,
            });
        };
        add("n", 4.0, 4.0);
        add("n", 6.0, 4.0);
        add("m", 9.0, 4.0);
        add("l", 1.0, 8.0);
        let w = LetterWidths::measure(&[ink]);
        assert!((w.weight('n') - 1.25).abs() < 1e-9, "{:?}", w);
        assert!((w.weight('m') - 2.25).abs() < 1e-9);
        // A boxed l narrower than a typical one (a printed bar) is cut as wide as a typical
        // l of this writer's n: inside words it is a loop with its share of the joins.
        assert!((w.widths[&'l'] - 0.25).abs() < 1e-9);
        assert!((w.weight('l') - 0.45 * 1.25).abs() < 1e-9);
        // Not measured: the typical weight, scaled by the writer's n.
        assert!((w.weight('t') - 0.65 * 1.25).abs() < 1e-9);
        assert_eq!(LetterWidths::default().weight('t'), 0.65);
    }
}
