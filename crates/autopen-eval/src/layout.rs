//! Layout defects of written pages (issue 25 item 3, issue 27 items 4–5), measured on the
//! ink alone, as a reader of the JSON output would: the words and lines are the ink of the
//! `words` and `lines` ranges, the letters the ink of the `char` segments.
//!
//! - two neighbouring words of a line **touch** when any of their ink comes closer than the
//!   pen's width;
//! - a word gap **fails to stand out** when it is not clearly wider than the widest gap
//!   between letters of the two words beside it ([`STAND_OUT`] times), or narrower than
//!   [`MIN_GAP_X`] x-heights;
//! - a word gap is **too wide** when it is at least twice the page's median word gap;
//! - two consecutive lines of a page **touch** when any ink of one comes closer than the
//!   pen's width to any ink of the other;
//! - a word is **out of order** when it is not after the previous word in the text, or
//!   (in the same line) not to the right of it, or (first of its line) its line is not
//!   below the previous line.
//!
//! A gap is the shortest distance between the two inks, as an eye sees the space between
//! a slanted word's strokes (not between boxes); letter gaps are those between neighbouring
//! letters and digits of a word (the room before a mark is punctuation's).

use autopen::error::Result;
use autopen::geom::Point;
use autopen::ink::json;
use autopen::ink::read::{ReadOptions, read_paths};
use autopen::ink::{Ink, SegmentKind};
use autopen::style::Style;
use autopen::synth::WriteOptions;
use autopen::synth::page::{MissingPolicy, PageOptions};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// A word gap stands out when it is at least this many times the widest gap between
/// letters of the words on either side.
pub const STAND_OUT: f64 = 1.2;
/// A word gap narrower than this, in x-heights, does not read as one whatever the letters.
pub const MIN_GAP_X: f64 = 0.35;
/// A word gap at least this many times the page's median is a hole in the line.
pub const TOO_WIDE: f64 = 2.0;
/// Gaps are looked for up to this far, x-heights (a wider gap counts as this wide).
const GAP_REACH_X: f64 = 6.0;

/// How to measure.
#[derive(Clone, Copy, Debug)]
pub struct DefectOptions {
    /// The x-height the text was written at, mm.
    pub x_height_mm: f64,
    /// Ink closer than this touches, mm (the pen's width: 0.5 mm for a fine plotter pen).
    pub touch_mm: f64,
}

impl DefectOptions {
    /// Writing at `x_height_mm` with a 0.5 mm pen.
    pub fn at(x_height_mm: f64) -> DefectOptions {
        DefectOptions {
            x_height_mm,
            touch_mm: 0.5,
        }
    }
}

/// What was found, summed over the pages measured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Defects {
    /// Pages.
    pub pages: usize,
    /// Neighbouring word pairs inside lines.
    pub word_pairs: usize,
    /// Pairs whose ink touches.
    pub touching_words: usize,
    /// Pairs whose gap does not stand out from the gaps between their letters.
    pub flat_gaps: usize,
    /// Pairs whose gap is at least twice the page's median.
    pub wide_gaps: usize,
    /// Consecutive line pairs on a page.
    pub line_pairs: usize,
    /// Line pairs whose ink touches.
    pub touching_lines: usize,
    /// Words out of text or reading order.
    pub out_of_order: usize,
    /// Narrowest distance between the ink of consecutive lines, mm (infinite with no pairs).
    pub min_line_clearance_mm: f64,
    /// Smallest ratio of a word gap to the widest letter gap beside it (infinite with none).
    pub min_stand_out: f64,
}

impl Defects {
    /// Nothing measured yet.
    pub fn none() -> Defects {
        Defects {
            min_line_clearance_mm: f64::INFINITY,
            min_stand_out: f64::INFINITY,
            ..Defects::default()
        }
    }

    /// The sum of two measurements.
    pub fn add(&mut self, o: &Defects) {
        self.pages += o.pages;
        self.word_pairs += o.word_pairs;
        self.touching_words += o.touching_words;
        self.flat_gaps += o.flat_gaps;
        self.wide_gaps += o.wide_gaps;
        self.line_pairs += o.line_pairs;
        self.touching_lines += o.touching_lines;
        self.out_of_order += o.out_of_order;
        self.min_line_clearance_mm = self.min_line_clearance_mm.min(o.min_line_clearance_mm);
        self.min_stand_out = self.min_stand_out.min(o.min_stand_out);
    }

    /// Whether nothing touches, every gap reads and every word is in order.
    pub fn clean(&self) -> bool {
        self.touching_words == 0
            && self.flat_gaps == 0
            && self.wide_gaps == 0
            && self.touching_lines == 0
            && self.out_of_order == 0
    }
}

/// The layout defects of the pages of one text.
pub fn layout_defects(pages: &[Ink], opts: &DefectOptions) -> Defects {
    let mut d = Defects::none();
    for ink in pages {
        d.add(&page_defects(ink, opts));
    }
    d
}

/// The ink of some ranges, resampled so that no two consecutive points are further apart
/// than `step` (a touch between two long straight segments is not missed).
fn dense(pieces: &[&[Point]], step: f64) -> Vec<Point> {
    let mut out = Vec::new();
    for piece in pieces {
        for (k, p) in piece.iter().enumerate() {
            if let Some(q) = k.checked_sub(1).map(|j| piece[j]) {
                let n = ((p.dist(q) / step).ceil() as usize).max(1);
                for i in 1..n {
                    let t = i as f64 / n as f64;
                    out.push(Point::new(q.x + t * (p.x - q.x), q.y + t * (p.y - q.y)));
                }
            }
            out.push(*p);
        }
    }
    out
}

/// The smallest distance between two point sets, when it is under `reach` (a grid of
/// `reach`-sized cells: only neighbouring cells are compared).
fn closest_within(a: &[Point], b: &[Point], reach: f64) -> Option<f64> {
    let cell = |p: &Point| ((p.x / reach).floor() as i64, (p.y / reach).floor() as i64);
    let mut grid: HashMap<(i64, i64), Vec<Point>> = HashMap::new();
    for p in a {
        grid.entry(cell(p)).or_default().push(*p);
    }
    let mut best: Option<f64> = None;
    for q in b {
        let (cx, cy) = cell(q);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for p in grid.get(&(cx + dx, cy + dy)).into_iter().flatten() {
                    let d = p.dist(*q);
                    if d < reach && best.is_none_or(|b| d < b) {
                        best = Some(d);
                    }
                }
            }
        }
    }
    best
}

/// The gap between two inks: the shortest distance between them (the space a reader sees
/// between a slanted word's strokes, not between boxes), looked for up to `reach` beyond
/// where either ends; `None` when they are further apart than that.
pub fn gap(left: &[Point], right: &[Point], reach: f64) -> Option<f64> {
    let (lx, rx) = (
        left.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max),
        right.iter().map(|p| p.x).fold(f64::INFINITY, f64::min),
    );
    let near_l: Vec<Point> = left.iter().filter(|p| p.x >= rx - reach).copied().collect();
    let near_r: Vec<Point> = right
        .iter()
        .filter(|p| p.x <= lx + reach)
        .copied()
        .collect();
    closest_within(&near_l, &near_r, reach)
}

/// One word of a page: its ink, its line, its text position, and the widest gap between
/// neighbouring letters and digits in it (mm; `None` with fewer than two). Marks are left
/// out (the room before a full stop is punctuation's, not a letter gap), and so are joined
/// pairs (a ligature segment: a stroke, not a gap, between them).
struct WordInk {
    ink: Vec<Point>,
    line: Option<usize>,
    index: usize,
    widest_letter_gap: Option<f64>,
}

/// The words of a page with the widest gap between each one's neighbouring letters.
fn words_of(ink: &Ink, step: f64, reach: f64) -> Vec<WordInk> {
    let mut letters: Vec<Vec<(usize, Vec<Point>)>> = vec![Vec::new(); ink.words.len()];
    // Joined pairs, by their first letter's text position: no gap, a stroke between them.
    let joined: std::collections::HashSet<usize> = ink
        .segments
        .iter()
        .filter(|s| s.kind == SegmentKind::Ligature)
        .map(|s| s.index)
        .collect();
    for s in &ink.segments {
        let alnum = s.text.chars().all(char::is_alphanumeric) && !s.text.is_empty();
        if let (SegmentKind::Char, Some(w), true) = (s.kind, s.word, alnum)
            && let Some(list) = letters.get_mut(w)
        {
            list.push((s.index, dense(&ink.pieces(&s.ranges), step)));
        }
    }
    ink.words
        .iter()
        .zip(letters)
        .map(|(w, mut ls)| {
            ls.sort_by_key(|(i, _)| *i);
            let widest_letter_gap = ls
                .windows(2)
                .filter(|p| p[1].0 == p[0].0 + 1 && !joined.contains(&p[0].0))
                .map(|p| gap(&p[0].1, &p[1].1, reach).unwrap_or(reach))
                .fold(None, |m: Option<f64>, g| Some(m.map_or(g, |m| m.max(g))));
            WordInk {
                ink: dense(&ink.pieces(&w.ranges), step),
                line: w.line,
                index: w.index,
                widest_letter_gap,
            }
        })
        .collect()
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied()
}

fn centre(points: &[Point]) -> Option<Point> {
    let n = points.len();
    (n > 0).then(|| {
        let s = points.iter().fold(Point::new(0.0, 0.0), |a, p| {
            Point::new(a.x + p.x, a.y + p.y)
        });
        Point::new(s.x / n as f64, s.y / n as f64)
    })
}

/// The defects of one page.
fn page_defects(ink: &Ink, opts: &DefectOptions) -> Defects {
    let touch = opts.touch_mm;
    let step = 0.25 * touch;
    let reach = GAP_REACH_X * opts.x_height_mm;
    let words = words_of(ink, step, reach);
    let mut d = Defects::none();
    d.pages = 1;
    word_pair_defects(&words, opts, reach, &mut d);
    d.out_of_order = out_of_order(&words);
    let lines: Vec<Vec<Point>> = ink
        .lines
        .iter()
        .map(|l| dense(&ink.pieces(&l.ranges), step))
        .collect();
    for pair in lines.windows(2) {
        d.line_pairs += 1;
        if let Some(c) = closest_within(&pair[0], &pair[1], 4.0 * touch) {
            d.min_line_clearance_mm = d.min_line_clearance_mm.min(c);
            if c < touch {
                d.touching_lines += 1;
            }
        }
    }
    d
}

/// Touching, flat and too wide gaps between neighbouring words of each line.
fn word_pair_defects(words: &[WordInk], opts: &DefectOptions, reach: f64, d: &mut Defects) {
    let mut gaps = Vec::new();
    for pair in words.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        if a.line.is_none() || a.line != b.line {
            continue;
        }
        d.word_pairs += 1;
        if closest_within(&a.ink, &b.ink, opts.touch_mm).is_some() {
            d.touching_words += 1;
        }
        let gap = gap(&a.ink, &b.ink, reach).unwrap_or(reach);
        gaps.push(gap);
        let letters = a
            .widest_letter_gap
            .unwrap_or(0.0)
            .max(b.widest_letter_gap.unwrap_or(0.0));
        if letters > 0.0 {
            d.min_stand_out = d.min_stand_out.min(gap / letters);
        }
        if gap < MIN_GAP_X * opts.x_height_mm || gap < STAND_OUT * letters {
            d.flat_gaps += 1;
        }
    }
    if let Some(m) = median(gaps.clone()) {
        d.wide_gaps = gaps.iter().filter(|g| **g >= TOO_WIDE * m).count();
    }
}

/// Words not after the previous word in the text or on the page.
fn out_of_order(words: &[WordInk]) -> usize {
    let mut bad = 0;
    for pair in words.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        let (Some(ca), Some(cb)) = (centre(&a.ink), centre(&b.ink)) else {
            continue;
        };
        let placed_after = if a.line == b.line {
            cb.x > ca.x
        } else {
            cb.y > ca.y
        };
        if b.index <= a.index || !placed_after {
            bad += 1;
        }
    }
    bad
}

/// The card of issue 25, written on A6 landscape at a 3.2 mm x-height: it must fit one page.
pub const CARD: &str = "Dear Ada, thank you for the lovely letter and the photographs of the garden. The roses are out here too! Come by on Sunday at 3:30? With love, Grace";
/// The card's x-height, mm.
pub const CARD_SIZE_MM: f64 = 3.2;
/// The x-height of the page of sentences, mm (the command line's default).
pub const PAGE_SIZE_MM: f64 = 3.0;

/// The layout of a text as the command line writes it: `paper`, its default margins,
/// `size_mm`, missing characters from the built-in hand (`--missing fallback`).
pub fn page_options(paper: &str, size_mm: f64) -> Result<PageOptions> {
    Ok(PageOptions {
        paper: autopen::machine::paper::parse(paper)?,
        size_mm,
        missing: MissingPolicy::Fallback,
        ..PageOptions::default()
    })
}

/// The defects of a style's card (`--paper a6-landscape --size 3.2`) and of its page of the
/// 22 legibility sentences (A5, 3 mm), over `seeds`, each page measured from its JSON.
#[derive(Clone, Copy, Debug)]
pub struct StyleDefects {
    /// The card, summed over the seeds.
    pub card: Defects,
    /// Most pages the card took with any seed.
    pub card_pages: usize,
    /// The sentences, summed over the seeds.
    pub sentences: Defects,
}

/// Write a text and measure its pages as read back from the JSON written.
fn written_defects(
    text: &str,
    style: &Style,
    fallback: &Style,
    page: &PageOptions,
    seed: u64,
) -> Result<Defects> {
    let opts = WriteOptions {
        seed,
        page: page.clone(),
    };
    let pages = autopen::synth::write(text, style, Some(fallback), &opts)?;
    let read: Vec<Ink> = pages
        .iter()
        .map(|p| json::from_str(&json::to_string(p), Path::new("page.json")))
        .collect::<Result<_>>()?;
    Ok(layout_defects(&read, &DefectOptions::at(page.size_mm)))
}

/// [`StyleDefects`] of a style over `seeds`; `fallback` lends what the style lacks.
pub fn style_defects(style: &Style, fallback: &Style, seeds: &[u64]) -> Result<StyleDefects> {
    let card_page = page_options("a6-landscape", CARD_SIZE_MM)?;
    let a5 = page_options("a5", PAGE_SIZE_MM)?;
    let sentences = crate::legibility::SENTENCES.join(" ");
    let mut out = StyleDefects {
        card: Defects::none(),
        card_pages: 0,
        sentences: Defects::none(),
    };
    for &seed in seeds {
        let card = written_defects(CARD, style, fallback, &card_page, seed)?;
        out.card_pages = out.card_pages.max(card.pages);
        out.card.add(&card);
        out.sentences
            .add(&written_defects(&sentences, style, fallback, &a5, seed)?);
    }
    Ok(out)
}

/// Every writer of the shared data with all of their ink, read once (`data` is the shared
/// data folder): the UNIPEN writers by their `.WRITER_ID`, in name order.
pub fn writers(data: &Path) -> Result<Vec<(String, Vec<Ink>)>> {
    let loaded = read_paths(&[data.join("unipen/data")], &ReadOptions::default())?;
    let mut by: BTreeMap<String, Vec<Ink>> = BTreeMap::new();
    for ink in loaded.inks {
        if let Some(w) = ink.writer.clone() {
            by.entry(w).or_default().push(ink);
        }
    }
    Ok(by.into_iter().collect())
}

/// One row of the per-writer table: the style's name, then the defects of card and page.
pub fn table_row(name: &str, d: &StyleDefects) -> String {
    let cell = |x: &Defects| {
        format!(
            "{} / {} / {} / {} / {} of {} pairs, {} lines; {:.2} mm, ×{:.2}",
            x.touching_words,
            x.flat_gaps,
            x.wide_gaps,
            x.touching_lines,
            x.out_of_order,
            x.word_pairs,
            x.line_pairs,
            x.min_line_clearance_mm,
            x.min_stand_out
        )
    };
    format!(
        "| {name} | {} | {} | {} |",
        cell(&d.card),
        d.card_pages,
        cell(&d.sentences)
    )
}

/// The table's header: each cell counts touching words / flat gaps / wide gaps / touching
/// lines / words out of order, then the narrowest line clearance and word gap ratio.
pub const TABLE_HEADER: &str = "| writer | card: touch / flat / wide / lines / order; clearance, gap ratio | card pages | sentences: touch / flat / wide / lines / order; clearance, gap ratio |\n| --- | --- | --- | --- |";

#[cfg(test)]
mod tests {
    use super::*;
    use autopen::ink::{PointRef, Range, Segment, Span, Stroke};

    /// A page of lines `pitch` mm apart; each line's words start at the given x, each word
    /// two letters (vertical bars 3 mm tall, 1 mm apart).
    fn page(lines: &[&[f64]], pitch: f64) -> Ink {
        let mut ink = Ink::default();
        for (l, starts) in lines.iter().enumerate() {
            let y = 10.0 + pitch * l as f64;
            let first = ink.strokes.len();
            for &x0 in starts.iter() {
                let w = ink.words.len();
                let base = ink.strokes.len();
                for k in 0..2 {
                    let x = x0 + k as f64;
                    ink.strokes
                        .push(Stroke::new(vec![Point::new(x, y - 3.0), Point::new(x, y)]));
                    ink.segments.push(Segment {
                        kind: SegmentKind::Char,
                        text: "l".into(),
                        index: 3 * w + k,
                        ranges: vec![Range::whole_stroke(base + k, 2)],
                        word: Some(w),
                    });
                }
                ink.words.push(Span {
                    text: "ll".into(),
                    index: 3 * w,
                    ranges: vec![Range::new(
                        PointRef::new(base, 0),
                        PointRef::new(base + 1, 1),
                    )],
                    line: Some(l),
                });
            }
            ink.lines.push(Span {
                text: String::new(),
                index: 0,
                ranges: vec![Range::new(
                    PointRef::new(first, 0),
                    PointRef::new(ink.strokes.len() - 1, 1),
                )],
                line: None,
            });
        }
        ink
    }

    /// Two lines of two words, `space` mm between words, `pitch` mm between lines.
    fn square(space: f64, pitch: f64) -> Ink {
        let w = [10.0, 11.0 + space];
        page(&[&w, &w], pitch)
    }

    #[test]
    fn clean_pages_are_clean_and_each_defect_is_counted() {
        let opts = DefectOptions::at(1.0);
        let ok = layout_defects(&[square(2.0, 4.5)], &opts);
        assert!(ok.clean(), "{ok:?}");
        assert_eq!((ok.word_pairs, ok.line_pairs), (2, 1));
        assert!((ok.min_line_clearance_mm - 1.5).abs() < 1e-9, "{ok:?}");
        assert!((ok.min_stand_out - 2.0).abs() < 1e-9, "{ok:?}");
        // Words 0.3 mm apart touch with a 0.5 mm pen; 1.1 mm apart they do not touch but
        // do not stand out from the 1 mm between letters.
        let touching = layout_defects(&[square(0.3, 5.0)], &opts);
        assert_eq!((touching.touching_words, touching.flat_gaps), (2, 2));
        let flat = layout_defects(&[square(1.1, 5.0)], &opts);
        assert_eq!((flat.touching_words, flat.flat_gaps), (0, 2));
        // Lines whose bars end 0.2 mm apart touch.
        let lines = layout_defects(&[square(2.0, 3.2)], &opts);
        assert_eq!(lines.touching_lines, 1, "{lines:?}");
        // A word moved before its neighbour is out of order; so is a line above the last.
        let back = layout_defects(&[page(&[&[20.0, 10.0]], 5.0)], &opts);
        assert_eq!(back.out_of_order, 1);
        let mut up = square(2.0, 5.0);
        for s in &mut up.strokes[4..] {
            for p in &mut s.points {
                p.y -= 10.0;
            }
        }
        assert_eq!(layout_defects(&[up], &opts).out_of_order, 1);
    }

    #[test]
    fn a_gap_twice_the_usual_is_a_hole() {
        let opts = DefectOptions::at(1.0);
        let even = layout_defects(&[page(&[&[0.0, 3.0, 6.0, 9.0]], 5.0)], &opts);
        assert_eq!((even.word_pairs, even.wide_gaps), (3, 0), "{even:?}");
        // Gaps of 2, 2 and 4 mm: the last is twice the median.
        let holed = layout_defects(&[page(&[&[0.0, 3.0, 6.0, 11.0]], 5.0)], &opts);
        assert_eq!(holed.wide_gaps, 1, "{holed:?}");
    }

    #[test]
    fn gaps_are_the_space_between_slanted_strokes() {
        // Two strokes leaning 45°, 1 mm apart horizontally (0.71 mm square to them).
        let a = dense(&[&[Point::new(0.0, 3.0), Point::new(3.0, 0.0)]], 0.05);
        let b = dense(&[&[Point::new(1.0, 3.0), Point::new(4.0, 0.0)]], 0.05);
        let g = gap(&a, &b, 3.0).expect("a gap");
        assert!((g - 0.5f64.sqrt()).abs() < 0.03, "{g}");
        assert_eq!(gap(&a, &b, 0.5), None);
    }
}
