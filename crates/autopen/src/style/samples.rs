//! From ink to normalized training samples: every labelled character becomes an
//! [`Instance`] in *style units* (baseline at y = 0, y down, the writer's in-word x-height = 1,
//! x relative to the instance's centre), and every word becomes a [`WordSample`] that records
//! which neighbours were joined, the joining trajectories, the gaps, and the baseline slope.
//!
//! Neither the kai words nor the kai isolated characters record a baseline (every box is
//! shifted to its lowest point), so it is estimated: in a word, from the bottoms of the
//! letters that rest on the baseline (a robust line fit) and the tops of x-height letters;
//! in an isolated box, from the letter's bottom and its depth below the baseline as measured
//! in the writer's words (or a typical depth when the letter never occurs in words).

use super::letters::{Vertical, default_depth, rests_on_baseline, vertical};
use crate::geom::polyline::bounds;
use crate::geom::{Point, Rect};
use crate::ink::{Hand, Ink, Segment, SegmentKind};
use std::collections::BTreeMap;

/// Where a training sample was written.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Context {
    /// Alone in a box, in a session of the given hand.
    Isolated(Option<Hand>),
    /// Inside a word.
    Word,
}

/// One character instance in style units.
#[derive(Clone, Debug)]
pub struct Instance {
    /// The character.
    pub ch: char,
    /// Where it was written.
    pub context: Context,
    /// Its pen-down components in writing order (style units).
    pub components: Vec<Vec<Point>>,
    /// For each component, whether it was written after later letters of the word (an i-dot
    /// or t-bar added at the end).
    pub delayed: Vec<bool>,
    /// Where the pen leaves the main body (end of the last component that is not delayed).
    pub finish: Point,
    /// Where the pen first touches.
    pub start: Point,
    /// Who wrote it and where it came from, for provenance.
    pub origin: String,
}

impl Instance {
    /// Number of pen-down components.
    pub fn topology(&self) -> usize {
        self.components.len()
    }

    /// Bounding box in style units.
    pub fn bounds(&self) -> Rect {
        bounds(self.components.iter().flatten())
    }
}

/// One word of training ink: its letters (indices into the instance list), joins, ligature
/// trajectories, gaps and slope.
#[derive(Clone, Debug)]
pub struct WordSample {
    /// The word's text.
    pub text: String,
    /// Instance index of each letter, in order (`None` for characters that could not be used).
    pub letters: Vec<Option<usize>>,
    /// For each adjacent pair, whether it was written without lifting the pen.
    pub joined: Vec<bool>,
    /// For each joined pair, the joining trajectory in style units, relative to the point where
    /// the first letter finishes; its last point is where the second letter starts.
    pub ligatures: Vec<Option<Vec<Point>>>,
    /// For each pair of letters adjacent in the text, the horizontal gap between their boxes
    /// (style units; negative where they overlap), joined pairs included.
    pub gaps: Vec<Option<f64>>,
    /// Baseline slope (radians, positive = rising to the right on the page).
    pub slope: f64,
    /// The word's x-height in millimetres.
    pub x_height_mm: f64,
    /// Width of the word in style units.
    pub width: f64,
    /// The word's ink in its own frame (style units: baseline y = 0, x-height 1, level).
    pub points: Vec<Vec<Point>>,
    /// Where the word sat in its line, when its ink has lines.
    pub place: Option<WordPlace>,
}

/// Where a word was written in a line of text (scanned sheets' word and paragraph lines,
/// UNIPEN texts), in page millimetres: what the page layout is measured from
/// ([`super::lines`]).
#[derive(Clone, Debug, PartialEq)]
pub struct WordPlace {
    /// The ink it was written in (index into the inks given to [`extract`]).
    pub ink: usize,
    /// Its line in that ink (index into `Ink::lines`).
    pub line: usize,
    /// The word in that ink (index into `Ink::words`, which are in text order): words
    /// next to each other in a line have consecutive numbers.
    pub word: usize,
    /// Leftmost point of its ink (letters, joins and late strokes), page mm.
    pub left_mm: f64,
    /// Rightmost point of its ink, page mm.
    pub right_mm: f64,
    /// Its baseline under the middle of the word, page mm (y down).
    pub centre_mm: Point,
    /// The convex hull of its ink, page mm: its extent along any slant
    /// ([`crate::geom::polyline::sheared_extent`]).
    pub hull_mm: Vec<Point>,
}

/// Everything extracted from the training ink.
#[derive(Clone, Debug, Default)]
pub struct Samples {
    /// Every usable character instance.
    pub instances: Vec<Instance>,
    /// Every word with at least one usable letter.
    pub words: Vec<WordSample>,
    /// Median x-height of isolated-character sessions, mm (0 when there were none).
    pub isolated_x_height_mm: f64,
    /// Median x-height inside words, mm (0 when there were none).
    pub word_x_height_mm: f64,
    /// Segments that were skipped, with the reason.
    pub skipped: Vec<String>,
}

/// The single character a segment labels, if it labels exactly one.
fn single_char(seg: &Segment) -> Option<char> {
    let mut it = seg.text.chars();
    let c = it.next()?;
    it.next().is_none().then_some(c)
}

/// A piece of a letter shorter than this (x-heights) that touches the letter's other ink is
/// a stub: a tracing fragment where strokes cross or a few points of the neighbour's stroke
/// left over by the cut, not a pen-down of its own (an i's dot floats apart from the stem).
const STUB_LENGTH: f64 = 0.15;

/// Which of a letter's pieces are stubs ([`STUB_LENGTH`]). A stub adds a piece that the
/// letter's other instances do not have, so the instance would be modelled apart from them.
fn stubs(pieces: &[Vec<Point>]) -> Vec<bool> {
    let long: Vec<bool> = pieces
        .iter()
        .map(|p| crate::geom::polyline::length(p) >= STUB_LENGTH)
        .collect();
    (0..pieces.len())
        .map(|k| {
            !long[k]
                && pieces.iter().enumerate().any(|(j, o)| {
                    j != k
                        && long[j]
                        && pieces[k].iter().any(|q| {
                            crate::geom::polyline::point_polyline_distance(*q, o) < STUB_LENGTH
                        })
                })
        })
        .collect()
}

/// A letter's pieces without their stubs ([`stubs`]), with the per-piece `flags` that go
/// with the pieces kept (missing flags are false).
fn without_stubs(pieces: Vec<Vec<Point>>, mut flags: Vec<bool>) -> (Vec<Vec<Point>>, Vec<bool>) {
    flags.resize(pieces.len(), false);
    let stub = stubs(&pieces);
    pieces
        .into_iter()
        .zip(flags)
        .zip(stub)
        .filter_map(|(kept, stub)| (!stub).then_some(kept))
        .unzip()
}

/// The least extent (the larger of width and height, x-heights) of a letter cut from a word:
/// less is a mis-cut that kept a sliver of the letter's ink (a scanned word cut where the
/// letter is narrow), and would teach its model a dot.
const MIN_LETTER_EXTENT: f64 = 0.3;

/// How many times larger or smaller than the writer's typical letter of the same character
/// (in words, by the larger side of the box) a letter cut from a word may be: beyond, it is a
/// mis-cut (a scanned word cut through a letter, or a cut that took in a neighbour) and
/// would teach its model a fragment or two letters at once.
const SIZE_OUTLIER: f64 = 2.0;

/// Fewest letters of a character in words from which its typical size is taken.
const MIN_SIZE_PEERS: usize = 5;

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// Median of a list (0 for an empty one).
pub fn median_of(mut v: Vec<f64>) -> f64 {
    median(&mut v).unwrap_or(0.0)
}

/// A char segment of a word, with its raw geometry.
struct RawLetter {
    seg: usize,
    ch: char,
    pieces: Vec<Vec<Point>>,
    /// Stroke index of the first point, and of the last point of each range.
    first_stroke: usize,
    range_end_strokes: Vec<usize>,
    bbox: Rect,
}

/// The baseline of a word: `y = y0 + slope_k · (x − x0)` in page mm.
#[derive(Clone, Copy, Debug)]
struct Baseline {
    x0: f64,
    y0: f64,
    /// dy/dx on the page (y down, so a rising line has negative k).
    k: f64,
}

impl Baseline {
    fn at(&self, x: f64) -> f64 {
        self.y0 + self.k * (x - self.x0)
    }
}

/// Theil–Sen line through points: median of pairwise slopes, median intercept.
pub fn robust_line(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    match points.len() {
        0 => None,
        1 => Some((0.0, points[0].1)),
        _ => {
            let mut slopes = Vec::new();
            for i in 0..points.len() {
                for j in i + 1..points.len() {
                    let dx = points[j].0 - points[i].0;
                    if dx.abs() > 1e-9 {
                        slopes.push((points[j].1 - points[i].1) / dx);
                    }
                }
            }
            let k = median(&mut slopes).unwrap_or(0.0);
            let mut icpt: Vec<f64> = points.iter().map(|(x, y)| y - k * x).collect();
            Some((k, median(&mut icpt).unwrap_or(0.0)))
        }
    }
}

/// Largest baseline slope we believe, as dy/dx (about 15°).
const MAX_SLOPE: f64 = 0.27;

/// A word of the training ink with its letters' raw geometry, its baseline and x-height in
/// page millimetres.
struct RawWord {
    ink: usize,
    text: String,
    letters: Vec<RawLetter>,
    baseline: Baseline,
    /// Whether the baseline was measured on letters that rest on it (else it is a guess
    /// through the letters' bottoms, until the word's line gives a better one).
    baseline_measured: bool,
    x_height: Option<f64>,
    ranges: Vec<crate::ink::Range>,
    /// Index of the word in its ink.
    word: usize,
}

/// Extract the training samples from a set of inks: the letters of words in their words'
/// frames (with the joins, ligatures and gaps between them), then the isolated characters
/// at the size and depth the words show.
pub fn extract(inks: &[Ink]) -> Samples {
    let mut out = Samples::default();
    let mut raw = raw_words(inks, &mut out.skipped);
    settle_on_lines(&mut raw, inks);
    let word_xh = median_of(raw.iter().filter_map(|w| w.x_height).collect());
    out.word_x_height_mm = word_xh;
    let sizes = TypicalSizes::of(&raw, word_xh);
    let mut depths: BTreeMap<char, Vec<f64>> = BTreeMap::new();
    for rw in &raw {
        normalize_word(rw, &inks[rw.ink], &sizes, &mut depths, &mut out);
    }
    let depth: BTreeMap<char, f64> = depths
        .into_iter()
        .filter(|(_, v)| v.len() >= 2)
        .map(|(c, v)| (c, median_of(v)))
        .collect();
    isolated_samples(inks, &depth, word_xh, &mut out);
    out
}

/// Every word's letters with their raw geometry, baseline and x-height.
fn raw_words(inks: &[Ink], skipped: &mut Vec<String>) -> Vec<RawWord> {
    let mut raw = Vec::new();
    for (ii, ink) in inks.iter().enumerate() {
        let mut by_word: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
        for (si, seg) in ink.segments.iter().enumerate() {
            if seg.kind == SegmentKind::Char
                && let Some(w) = seg.word
            {
                by_word.entry(w).or_default().push(si);
            }
        }
        for (w, mut segs) in by_word {
            segs.sort_by_key(|&s| ink.segments[s].index);
            let letters = raw_letters(ink, &segs, skipped);
            if letters.is_empty() {
                continue;
            }
            let (baseline, baseline_measured) = word_baseline(&letters);
            let x_height = word_x_height(&letters, &baseline);
            raw.push(RawWord {
                ink: ii,
                text: ink
                    .words
                    .get(w)
                    .map_or_else(String::new, |s| s.text.clone()),
                letters,
                baseline,
                baseline_measured,
                x_height,
                ranges: ink.words.get(w).map_or_else(Vec::new, |s| s.ranges.clone()),
                word: w,
            });
        }
    }
    raw
}

/// The char segments `segs` of a word (in text order) with their ink; segments that do not
/// label one character are reported and left out.
fn raw_letters(ink: &Ink, segs: &[usize], skipped: &mut Vec<String>) -> Vec<RawLetter> {
    let mut letters = Vec::new();
    for &s in segs {
        let seg = &ink.segments[s];
        let Some(ch) = single_char(seg) else {
            skipped.push(format!(
                "{}: segment \"{}\" is not one character",
                source(ink),
                seg.text
            ));
            continue;
        };
        let pieces: Vec<Vec<Point>> = ink
            .pieces(&seg.ranges)
            .into_iter()
            .map(<[Point]>::to_vec)
            .collect();
        if pieces.is_empty() {
            continue;
        }
        let bbox = bounds(pieces.iter().flatten());
        letters.push(RawLetter {
            seg: s,
            ch,
            first_stroke: seg.ranges.first().map_or(0, |r| r.from.stroke),
            range_end_strokes: seg.ranges.iter().map(|r| r.to.stroke).collect(),
            pieces,
            bbox,
        });
    }
    letters
}

/// A word's baseline from the bottoms of its letters that rest on it (a robust line fit),
/// and whether there were any: without, the median bottom of its letters stands in (a
/// word of punctuation only, "-", or of descenders only, "gy").
fn word_baseline(letters: &[RawLetter]) -> (Baseline, bool) {
    let base_pts: Vec<(f64, f64)> = letters
        .iter()
        .filter(|l| rests_on_baseline(l.ch))
        .filter_map(|l| {
            l.pieces
                .iter()
                .flatten()
                .max_by(|a, b| a.y.total_cmp(&b.y))
                .map(|p| (p.x, p.y))
        })
        .collect();
    let measured = !base_pts.is_empty();
    let (k, c) = robust_line(&base_pts).unwrap_or_else(|| {
        let mut b: Vec<f64> = letters.iter().map(|l| l.bbox.max.y).collect();
        (0.0, median(&mut b).unwrap_or(0.0))
    });
    // A slope steeper than any plausible baseline is a bad fit of two or three points:
    // write the word level, through the median bottom.
    let (k, c) = if k.abs() > MAX_SLOPE {
        let mut ys: Vec<f64> = base_pts.iter().map(|p| p.1).collect();
        (0.0, median(&mut ys).unwrap_or(c))
    } else {
        (k, c)
    };
    let x0 = letters
        .iter()
        .map(|l| l.bbox.min.x)
        .fold(f64::INFINITY, f64::min);
    (
        Baseline {
            x0,
            y0: c + k * x0,
            k,
        },
        measured,
    )
}

/// A word's x-height: the median height of its x-height letters above the baseline, when
/// it has at least two.
fn word_x_height(letters: &[RawLetter], baseline: &Baseline) -> Option<f64> {
    let mut heights: Vec<f64> = letters
        .iter()
        .filter(|l| vertical(l.ch) == Vertical::XHeight)
        .map(|l| baseline.at(l.bbox.center().x) - l.bbox.min.y)
        .filter(|h| *h > 0.0)
        .collect();
    if heights.len() >= 2 {
        median(&mut heights)
    } else {
        None
    }
}

/// Words whose own letters do not show their baseline (a lone "-", a quotation mark, "gy")
/// take their line's: the robust line through the baselines of the other words of the
/// same line of text (level through one of them), and, when they have no x-height of their
/// own, the median of those words'. Without it a lone "-" would be read as resting on the
/// baseline and every dash written there.
fn settle_on_lines(raw: &mut [RawWord], inks: &[Ink]) {
    let line_of = |rw: &RawWord| {
        inks[rw.ink]
            .words
            .get(rw.word)
            .and_then(|s| s.line)
            .map(|l| (rw.ink, l))
    };
    let mut lines: BTreeMap<(usize, usize), Vec<usize>> = BTreeMap::new();
    for (i, rw) in raw.iter().enumerate() {
        if let Some(key) = line_of(rw) {
            lines.entry(key).or_default().push(i);
        }
    }
    for members in lines.values() {
        let known: Vec<usize> = members
            .iter()
            .copied()
            .filter(|&i| raw[i].baseline_measured)
            .collect();
        if known.is_empty() || known.len() == members.len() {
            continue;
        }
        let points: Vec<(f64, f64)> = known
            .iter()
            .map(|&i| {
                let cx = raw[i]
                    .letters
                    .iter()
                    .fold(Rect::EMPTY, |b, l| b.union(&l.bbox))
                    .center()
                    .x;
                (cx, raw[i].baseline.at(cx))
            })
            .collect();
        let Some((k, c)) = robust_line(&points) else {
            continue;
        };
        let k = if k.abs() > MAX_SLOPE { 0.0 } else { k };
        let line_xh = median(
            &mut known
                .iter()
                .filter_map(|&i| raw[i].x_height)
                .collect::<Vec<_>>(),
        );
        for &i in members {
            if raw[i].baseline_measured {
                continue;
            }
            let x0 = raw[i].baseline.x0;
            raw[i].baseline = Baseline {
                x0,
                y0: c + k * x0,
                k,
            };
            raw[i].baseline_measured = true;
            if raw[i].x_height.is_none() {
                raw[i].x_height = line_xh;
            }
        }
    }
}

/// The typical size of each character in words (the larger side of its box, in its word's
/// x-heights), for telling mis-cut letters from real ones.
struct TypicalSizes {
    word_xh: f64,
    of_char: BTreeMap<char, f64>,
}

impl TypicalSizes {
    fn of(raw: &[RawWord], word_xh: f64) -> TypicalSizes {
        let mut sizes: BTreeMap<char, Vec<f64>> = BTreeMap::new();
        let mut t = TypicalSizes {
            word_xh,
            of_char: BTreeMap::new(),
        };
        for rw in raw {
            for l in &rw.letters {
                sizes.entry(l.ch).or_default().push(t.rough(rw, l));
            }
        }
        t.of_char = sizes
            .into_iter()
            .filter(|(_, v)| v.len() >= MIN_SIZE_PEERS)
            .map(|(c, v)| (c, median_of(v)))
            .collect();
        t
    }

    /// A letter's rough size in its word's x-heights.
    fn rough(&self, rw: &RawWord, l: &RawLetter) -> f64 {
        let xh = rw.x_height.unwrap_or(self.word_xh);
        l.bbox.width().max(l.bbox.height()) / xh
    }

    /// Why a letter cut from a word is unfit for training (a sliver of ink, or far off its
    /// character's typical size), if it is.
    fn unfit(&self, rw: &RawWord, l: &RawLetter, extent: f64) -> Option<String> {
        if vertical(l.ch) != Vertical::Other && extent < MIN_LETTER_EXTENT {
            return Some(format!("has almost no ink ({extent:.2} x-heights across)"));
        }
        self.of_char
            .get(&l.ch)
            .map(|t| self.rough(rw, l) / t)
            .filter(|r| !(1.0 / SIZE_OUTLIER..=SIZE_OUTLIER).contains(r))
            .map(|r| {
                format!(
                    "is {r:.2} times the size of the writer's other '{}'s (a mis-cut)",
                    l.ch
                )
            })
    }
}

/// A word in its own frame: page → word frame rotates about the baseline's origin so that
/// the baseline is level, then scales by the x-height.
struct WordFrame {
    origin: Point,
    angle: f64,
    xh: f64,
}

impl WordFrame {
    fn to_word(&self, p: Point) -> Point {
        (p - self.origin).rotate(-self.angle) / self.xh
    }
}

/// One word's letters as instances in its frame, and the word as a [`WordSample`]: joins,
/// ligatures and gaps between neighbours, its slope, width, ink and place in its line.
/// Letters unfit for training are reported and left out; each letter's depth below the
/// baseline is recorded in `depths`.
fn normalize_word(
    rw: &RawWord,
    ink: &Ink,
    sizes: &TypicalSizes,
    depths: &mut BTreeMap<char, Vec<f64>>,
    out: &mut Samples,
) {
    let xh = rw.x_height.unwrap_or(sizes.word_xh);
    if xh <= 0.0 {
        return;
    }
    let frame = WordFrame {
        origin: Point::new(rw.baseline.x0, rw.baseline.y0),
        angle: rw.baseline.k.atan(),
        xh,
    };
    let mut letters = Vec::with_capacity(rw.letters.len());
    let mut frames = Vec::with_capacity(rw.letters.len());
    let mut word_points: Vec<Vec<Point>> = Vec::new();
    for (li, l) in rw.letters.iter().enumerate() {
        let all: Vec<Vec<Point>> = l
            .pieces
            .iter()
            .map(|pc| pc.iter().map(|&p| frame.to_word(p)).collect())
            .collect();
        if rw.ranges.is_empty() {
            word_points.extend(all.iter().cloned());
        }
        let next_start = rw.letters.get(li + 1).map(|n| n.first_stroke);
        let delayed = delayed_pieces(ink, l, next_start);
        let (comps, delayed) = without_stubs(all, delayed);
        let wb = bounds(comps.iter().flatten());
        frames.push((Point::new(wb.center().x, 0.0), wb));
        if let Some(why) = sizes.unfit(rw, l, wb.width().max(wb.height())) {
            out.skipped.push(format!(
                "{}: letter '{}' of \"{}\" {why}; not used",
                source(ink),
                l.ch,
                rw.text
            ));
            letters.push(None);
            continue;
        }
        depths.entry(l.ch).or_default().push(wb.max.y);
        letters.push(Some(out.instances.len()));
        out.instances
            .push(word_instance(l.ch, comps, delayed, wb, source(ink)));
    }
    // The whole word (ligatures and strokes no letter claims included), when it is a span.
    for pc in ink.pieces(&rw.ranges) {
        word_points.push(pc.iter().map(|&p| frame.to_word(p)).collect());
    }
    let (joined, ligatures, gaps) = neighbours(rw, ink, &frame, &letters, &frames, out);
    let width = frames
        .iter()
        .map(|f| f.1.max.x)
        .fold(f64::NEG_INFINITY, f64::max)
        - frames
            .iter()
            .map(|f| f.1.min.x)
            .fold(f64::INFINITY, f64::min);
    out.words.push(WordSample {
        place: word_place(rw, ink),
        text: rw.text.clone(),
        letters,
        joined,
        ligatures,
        gaps,
        slope: -frame.angle,
        x_height_mm: xh,
        width,
        points: word_points,
    });
}

/// For each piece of a letter, whether it was written after the next letter started (an
/// i-dot or t-bar added later).
fn delayed_pieces(ink: &Ink, l: &RawLetter, next_start: Option<usize>) -> Vec<bool> {
    let seg = &ink.segments[l.seg];
    let mut delayed = Vec::new();
    for r in &seg.ranges {
        let is_delayed = next_start.is_some_and(|ns| r.from.stroke > ns);
        for _ in ink.range_pieces(r) {
            delayed.push(is_delayed);
        }
    }
    delayed
}

/// A letter of a word as a training instance: its components (in the word frame) centred
/// on its box, where the pen starts and where it leaves the main body.
fn word_instance(
    ch: char,
    comps: Vec<Vec<Point>>,
    delayed: Vec<bool>,
    wb: Rect,
    origin: String,
) -> Instance {
    let shift = Point::new(wb.center().x, 0.0);
    let local: Vec<Vec<Point>> = comps
        .iter()
        .map(|c| c.iter().map(|&p| p - shift).collect())
        .collect();
    let main_last = (0..local.len())
        .rev()
        .find(|&i| !delayed[i])
        .unwrap_or(local.len() - 1);
    Instance {
        ch,
        context: Context::Word,
        finish: *local[main_last].last().unwrap_or(&Point::ZERO),
        start: *local[0].first().unwrap_or(&Point::ZERO),
        components: local,
        delayed,
        origin,
    }
}

/// Joins, ligature trajectories and gaps of every pair of neighbouring letters of a word.
/// `letters` are the instance indices (None for letters left out), `frames` each letter's
/// centring shift and box in the word frame.
#[allow(clippy::type_complexity)]
fn neighbours(
    rw: &RawWord,
    ink: &Ink,
    frame: &WordFrame,
    letters: &[Option<usize>],
    frames: &[(Point, Rect)],
    out: &Samples,
) -> (Vec<bool>, Vec<Option<Vec<Point>>>, Vec<Option<f64>>) {
    let n = rw.letters.len();
    let mut joined = Vec::with_capacity(n.saturating_sub(1));
    let mut ligatures = Vec::with_capacity(n.saturating_sub(1));
    let mut gaps = Vec::with_capacity(n.saturating_sub(1));
    for li in 0..n.saturating_sub(1) {
        let (a, b) = (&rw.letters[li], &rw.letters[li + 1]);
        let adjacent = ink.segments[b.seg].index == ink.segments[a.seg].index + 1;
        // The stroke where a's main body ends: the last range that ends before b starts.
        let a_end = a
            .range_end_strokes
            .iter()
            .copied()
            .filter(|&s| s <= b.first_stroke)
            .max()
            .unwrap_or(a.range_end_strokes[0]);
        let is_joined = adjacent && a_end == b.first_stroke;
        joined.push(is_joined);
        let (Some(ia), Some(ib)) = (letters[li], letters[li + 1]) else {
            // A letter left out: nothing to measure between it and its neighbour.
            ligatures.push(None);
            gaps.push(None);
            continue;
        };
        let a_finish = out.instances[ia].finish + frames[li].0;
        let b_start = out.instances[ib].start + frames[li + 1].0;
        ligatures.push(is_joined.then(|| {
            let lig_seg = ink.segments.iter().find(|s| {
                s.kind == SegmentKind::Ligature
                    && s.word == ink.segments[a.seg].word
                    && s.index == ink.segments[a.seg].index
            });
            let mut path = vec![Point::ZERO];
            if let Some(ls) = lig_seg {
                for pc in ink.pieces(&ls.ranges) {
                    path.extend(pc.iter().map(|&p| frame.to_word(p) - a_finish));
                }
            }
            path.push(b_start - a_finish);
            path
        }));
        gaps.push(adjacent.then(|| frames[li + 1].1.min.x - frames[li].1.max.x));
    }
    (joined, ligatures, gaps)
}

/// Where a word sat in its line (when its ink has lines): the box of all its ink, as the
/// page places words by theirs (the letters' when the word's own ranges hold no points),
/// and its baseline under its middle.
fn word_place(rw: &RawWord, ink: &Ink) -> Option<WordPlace> {
    let line = ink.words.get(rw.word).and_then(|span| span.line)?;
    let ink_box = bounds(ink.pieces(&rw.ranges).into_iter().flatten());
    let (b, hull_mm) = if ink_box.is_empty() {
        let letters = rw.letters.iter().flat_map(|l| l.pieces.iter().flatten());
        (
            rw.letters.iter().fold(Rect::EMPTY, |b, l| b.union(&l.bbox)),
            crate::geom::polyline::convex_hull(letters),
        )
    } else {
        (
            ink_box,
            crate::geom::polyline::convex_hull(ink.pieces(&rw.ranges).into_iter().flatten()),
        )
    };
    let cx = b.center().x;
    Some(WordPlace {
        ink: rw.ink,
        line,
        word: rw.word,
        left_mm: b.min.x,
        right_mm: b.max.x,
        centre_mm: Point::new(cx, rw.baseline.at(cx)),
        hull_mm,
    })
}

/// One session of isolated characters: each character's ink and box, and the session's
/// x-height (the median height of its x-height letters; 0 when it has none).
type Session<'a> = (&'a Ink, Vec<(char, Vec<Vec<Point>>, Rect)>, f64);

/// The isolated characters of one ink (segments outside words), with their ink.
fn session(ink: &Ink) -> Option<Session<'_>> {
    let geo: Vec<(char, Vec<Vec<Point>>, Rect)> = ink
        .segments
        .iter()
        .filter(|s| s.kind == SegmentKind::Char && s.word.is_none())
        .filter_map(|s| {
            let c = single_char(s)?;
            let pieces: Vec<Vec<Point>> = ink
                .pieces(&s.ranges)
                .into_iter()
                .map(<[Point]>::to_vec)
                .collect();
            if pieces.is_empty() {
                return None;
            }
            let b = bounds(pieces.iter().flatten());
            Some((c, pieces, b))
        })
        .collect();
    if geo.is_empty() {
        return None;
    }
    let xh = median_of(
        geo.iter()
            .filter(|(c, _, _)| vertical(*c) == Vertical::XHeight)
            .map(|(_, _, b)| b.height())
            .filter(|h| *h > 0.0)
            .collect(),
    );
    Some((ink, geo, xh))
}

/// The isolated characters of every ink, session by session, in style units: sized by
/// their session's x-height (or, for a session without x-height letters, the writer's other
/// sessions' or the words'), resting at the depth below the baseline their character shows
/// in the writer's words (`depth`); those with a neighbour's stray stroke, or far off their
/// character's other instances, are left out ([`super::clean`]).
fn isolated_samples(inks: &[Ink], depth: &BTreeMap<char, f64>, word_xh: f64, out: &mut Samples) {
    let first_isolated = out.instances.len();
    let sessions: Vec<Session> = inks.iter().filter_map(session).collect();
    let known: Vec<f64> = sessions.iter().map(|s| s.2).filter(|x| *x > 0.0).collect();
    let session_default = if known.is_empty() {
        word_xh
    } else {
        median_of(known)
    };
    let mut iso_xh = Vec::new();
    for (ink, geo, own_xh) in sessions {
        let xh = if own_xh > 0.0 {
            own_xh
        } else {
            session_default
        };
        if xh <= 0.0 {
            out.skipped.push(format!(
                "{}: no x-height letters (a c e m n o r s u v w x z) to size the isolated characters by",
                source(ink)
            ));
            continue;
        }
        if own_xh > 0.0 {
            iso_xh.push(xh);
        }
        for (c, pieces, b) in geo {
            let d = depth
                .get(&c)
                .copied()
                .map_or_else(|| default_depth(c), |d| d.max(0.0));
            let centre = Point::new(b.center().x, b.max.y - d * xh);
            let all: Vec<Vec<Point>> = pieces
                .iter()
                .map(|pc| pc.iter().map(|&p| (p - centre) / xh).collect())
                .collect();
            let (comps, _) = without_stubs(all, Vec::new());
            out.instances.push(Instance {
                ch: c,
                context: Context::Isolated(ink.hand),
                delayed: vec![false; comps.len()],
                finish: *comps.last().and_then(|c| c.last()).unwrap_or(&Point::ZERO),
                start: *comps[0].first().unwrap_or(&Point::ZERO),
                components: comps,
                origin: source(ink),
            });
        }
    }
    out.isolated_x_height_mm = median_of(iso_xh);
    super::clean::clean_isolated(&mut out.instances, first_isolated, &mut out.skipped);
}

/// A short name for where an ink came from.
fn source(ink: &Ink) -> String {
    match (&ink.writer, &ink.source) {
        (Some(w), Some(s)) => format!("{w} ({s})"),
        (Some(w), None) => w.clone(),
        (None, Some(s)) => s.clone(),
        (None, None) => "unnamed ink".to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ink::{PointRef, Range, Span, Stroke};

    /// A word "an" written on a baseline at y = 10 rising 5°, x-height 2 mm, with 'a' and 'n'
    /// joined in one stroke, followed by an isolated 'o' in the same ink.
    fn word_ink() -> Ink {
        let slope = 5f64.to_radians();
        let on_line = |x: f64, h: f64| Point::new(x, 10.0 - x * slope.tan() - h);
        let mut pts = Vec::new();
        // 'a': a loop from x=0..2, height 2
        for i in 0..=20 {
            let t = i as f64 / 20.0 * std::f64::consts::TAU;
            pts.push(on_line(1.0 + t.cos(), 1.0 + t.sin()));
        }
        let a_end = pts.len() - 1;
        // 'n': x=3..5
        for i in 0..=20 {
            let t = i as f64 / 20.0;
            pts.push(on_line(
                3.0 + 2.0 * t,
                2.0 * (t * std::f64::consts::PI).sin(),
            ));
        }
        let mut ink = Ink::new();
        ink.strokes.push(Stroke::new(pts.clone()));
        let n = pts.len();
        ink.words.push(Span {
            text: "an".into(),
            index: 0,
            ranges: vec![Range::whole_stroke(0, n)],
            line: None,
        });
        ink.segments.push(Segment {
            kind: SegmentKind::Char,
            text: "a".into(),
            index: 0,
            ranges: vec![Range::new(PointRef::new(0, 0), PointRef::new(0, a_end))],
            word: Some(0),
        });
        ink.segments.push(Segment {
            kind: SegmentKind::Char,
            text: "n".into(),
            index: 1,
            ranges: vec![Range::new(
                PointRef::new(0, a_end + 1),
                PointRef::new(0, n - 1),
            )],
            word: Some(0),
        });
        ink
    }

    #[test]
    fn word_baseline_slope_and_join_are_found() {
        let s = extract(&[word_ink()]);
        assert_eq!(s.words.len(), 1);
        let w = &s.words[0];
        assert_eq!(w.joined, vec![true]);
        assert!(
            (w.slope - 5f64.to_radians()).abs() < 0.02,
            "slope {}",
            w.slope.to_degrees()
        );
        assert!((w.x_height_mm - 2.0).abs() < 0.1, "xh {}", w.x_height_mm);
        // Letters are in style units: bottom near 0, top near -1.
        let a = &s.instances[0];
        let b = a.bounds();
        assert!(
            b.max.y.abs() < 0.05 && (b.min.y + 1.0).abs() < 0.05,
            "{b:?}"
        );
        // The ligature runs from a's finish (x = 2 mm, mid-height) to n's start (x = 3 mm, on
        // the baseline): half an x-height right and half down, in style units.
        let lig = w.ligatures[0].as_ref().unwrap();
        let end = *lig.last().unwrap();
        assert!((end - Point::new(0.5, 0.5)).norm() < 0.06, "{end:?}");
    }

    #[test]
    fn a_word_in_a_line_keeps_its_place_on_the_page() {
        let s = extract(&[word_ink()]);
        assert_eq!(s.words[0].place, None, "a word with no line has no place");
        let mut ink = word_ink();
        ink.lines.push(Span {
            text: "an".into(),
            index: 0,
            ranges: ink.words[0].ranges.clone(),
            line: None,
        });
        ink.words[0].line = Some(0);
        let s = extract(&[ink]);
        let p = s.words[0].place.clone().expect("the word is in line 0");
        assert_eq!((p.ink, p.line, p.word), (0, 0, 0));
        // The letters span x = 0..5 mm; the baseline under x = 2.5 is 10 − 2.5 · tan 5°.
        assert!(
            p.left_mm.abs() < 0.01 && (p.right_mm - 5.0).abs() < 0.01,
            "{p:?}"
        );
        let y = 10.0 - 2.5 * 5f64.to_radians().tan();
        assert!((p.centre_mm - Point::new(2.5, y)).norm() < 0.05, "{p:?}");
    }

    #[test]
    fn stubs_touching_a_letter_are_dropped_and_dots_kept() {
        let stem: Vec<Point> = (0..=10).map(|i| Point::new(0.0, -0.1 * i as f64)).collect();
        // A few points against the stem (a tracing fragment), a dot above it (an i's dot).
        let stub = vec![Point::new(0.05, -0.5), Point::new(0.1, -0.52)];
        let dot = vec![Point::new(0.0, -1.6), Point::new(0.02, -1.62)];
        assert_eq!(
            stubs(&[stem.clone(), stub.clone(), dot.clone()]),
            vec![false, true, false]
        );
        // Two short pieces with nothing long to touch are both kept (a colon).
        assert_eq!(stubs(&[stub, dot]), vec![false, false]);
        assert_eq!(stubs(&[stem]), vec![false]);
    }

    #[test]
    fn a_letter_cut_down_to_a_sliver_is_left_out_and_reported() {
        // The same word, its n cut down to two of its points (as a mis-cut scan leaves it).
        let mut ink = word_ink();
        let from = ink.segments[1].ranges[0].from;
        ink.segments[1].ranges = vec![Range::new(from, PointRef::new(0, from.point + 1))];
        let s = extract(&[ink]);
        assert_eq!(s.words.len(), 1);
        let w = &s.words[0];
        assert!(w.letters[0].is_some());
        assert_eq!(w.letters[1], None);
        assert!(s.instances.iter().all(|i| i.ch == 'a'));
        // Nothing is measured between the a and the missing n.
        assert_eq!(w.ligatures, vec![None]);
        assert_eq!(w.gaps, vec![None]);
        assert!(
            s.skipped
                .iter()
                .any(|m| m.contains("letter 'n'") && m.contains("\"an\"")),
            "{:?}",
            s.skipped
        );
        // Untouched, both letters are used.
        assert_eq!(extract(&[word_ink()]).instances.len(), 2);
    }

    #[test]
    fn a_letter_far_smaller_than_its_peers_is_left_out_and_reported() {
        // Six copies of the word; in one, the n is cut down to its first three points: not a
        // sliver, but a fraction of the size of every other n.
        let mut inks: Vec<Ink> = (0..6).map(|_| word_ink()).collect();
        let from = inks[0].segments[1].ranges[0].from;
        inks[0].segments[1].ranges = vec![Range::new(from, PointRef::new(0, from.point + 2))];
        let s = extract(&inks);
        assert_eq!(s.words.len(), 6);
        assert_eq!(s.words[0].letters[1], None);
        assert!(
            s.words[1..]
                .iter()
                .all(|w| w.letters.iter().all(Option::is_some))
        );
        assert!(
            s.skipped
                .iter()
                .any(|m| m.contains("letter 'n'") && m.contains("times the size")),
            "{:?}",
            s.skipped
        );
        // With fewer peers than it takes to know a typical size, the letter is kept.
        let s = extract(&inks[..MIN_SIZE_PEERS - 1]);
        assert!(s.words[0].letters[1].is_some(), "{:?}", s.skipped);
    }
}
