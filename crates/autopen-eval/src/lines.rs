//! What a writer's free lines add to their grid of isolated characters (issue 18, "What
//! the lines add"): the lines labelled only by their text are split alternately into a
//! training half and a held-back half; one style learns from the grid alone, one from the
//! grid and the training half, both the way `autopen train` learns ([`train_as_cli`]); both
//! write the held-back texts, and what they write is measured against the held-back lines
//! themselves: characters modelled, writer identity ([`identity_votes`]), legibility (with
//! [`super::legibility`]), word spacing and line angle ([`LayoutMeasure`]).
//! `examples/bench_att_lines.rs` drives it.

use super::Votes;
use autopen::align::{AlignOptions, AlignReport, align_inks, line_strokes};
use autopen::error::Result;
use autopen::geom::Point;
use autopen::ink::{Ink, SegmentKind};
use autopen::style::Style;
use autopen::style::letters::rests_on_baseline;
use autopen::style::samples::{extract, median_of, robust_line};
use autopen::style::train::{TrainOptions, train};
use rand::Rng;
use std::collections::BTreeMap;

/// Fewest baseline letters ([`rests_on_baseline`]) a line's angle is measured from.
pub const MIN_BASELINE_LETTERS: usize = 4;

/// The inks with only the lines `keep` accepts, lines numbered across the inks in order
/// (the reader's order). Their strokes stay: ink outside any line or letter is never
/// aligned and never trained on, so a left-out line teaches nothing.
pub fn keep_lines(inks: &[Ink], keep: impl Fn(usize) -> bool) -> Vec<Ink> {
    let mut k = 0;
    inks.iter()
        .map(|ink| {
            let mut ink = ink.clone();
            let lines = std::mem::take(&mut ink.lines);
            for line in lines {
                if keep(k) {
                    ink.lines.push(line);
                }
                k += 1;
            }
            ink
        })
        .collect()
}

/// Lines of the inks, in all.
pub fn line_count(inks: &[Ink]) -> usize {
    inks.iter().map(|i| i.lines.len()).sum()
}

/// A style learned as `autopen train` learns it: every line with a transcript aligned to
/// its text ([`align_inks`], default options: the words it trusts go in as letters), the
/// style trained with the default options, then completed with the built-in hands'
/// characters the writer never wrote ([`autopen::style::builtin::complete`]). The inks keep
/// the words and letters found; with the alignment's report.
pub fn train_as_cli(inks: &mut [Ink]) -> Result<(Style, AlignReport)> {
    let report = align_inks(inks, &AlignOptions::default());
    let mut style = train(inks, &TrainOptions::default())?;
    autopen::style::builtin::complete(&mut style)?;
    Ok((style, report))
}

/// Characters the style models from at least `min` of its writer's own instances
/// (borrowed characters do not count: they are another writer's).
pub fn chars_with_instances(style: &Style, min: usize) -> usize {
    style
        .chars
        .values()
        .filter(|m| m.borrowed.is_none() && m.count() >= min)
        .count()
}

/// The x-height a style writes at when nothing else is asked, mm: the writer's in words,
/// else in isolated characters (a style learned from a grid has no words).
pub fn style_x_height_mm(style: &Style) -> f64 {
    let l = &style.layout;
    if l.x_height_mm > 0.0 {
        l.x_height_mm
    } else {
        l.isolated_x_height_mm
    }
}

/// The angle of every line of `ink` with enough letters, degrees (positive rises to the
/// right, page y down): a Theil–Sen line through the lowest point of every letter that
/// rests on the baseline, so that descenders and a few misplaced letters do not tilt it.
/// Letters are the ink's character segments of words that belong to a line.
pub fn line_angles_deg(ink: &Ink) -> Vec<f64> {
    let mut bottoms: BTreeMap<usize, Vec<(f64, f64)>> = BTreeMap::new();
    for seg in &ink.segments {
        let mut text = seg.text.chars();
        let (Some(c), None) = (text.next(), text.next()) else {
            continue;
        };
        let line = seg.word.and_then(|w| ink.words.get(w)?.line);
        let (Some(line), true) = (line, seg.kind == SegmentKind::Char && rests_on_baseline(c))
        else {
            continue;
        };
        let lowest = ink
            .pieces(&seg.ranges)
            .into_iter()
            .flatten()
            .max_by(|a, b| a.y.total_cmp(&b.y))
            .copied();
        if let Some(p) = lowest {
            bottoms.entry(line).or_default().push((p.x, p.y));
        }
    }
    bottoms
        .values()
        .filter(|b| b.len() >= MIN_BASELINE_LETTERS)
        .filter_map(|b| robust_line(b))
        .map(|(k, _)| -k.atan().to_degrees())
        .collect()
}

/// Word spacing and line angle of some lines, or as a style learned them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LayoutMeasure {
    /// Space between neighbouring words, mm (median over the gaps; the style's mean for a
    /// learned one); NaN without any.
    pub word_space_mm: f64,
    /// Angle of the lines, degrees, positive rising to the right (median over the lines;
    /// the style's mean); NaN without any.
    pub line_angle_deg: f64,
    /// Gaps measured (for a style: observations it learned from, 0 for a default).
    pub spaces: usize,
    /// Lines measured (for a style: lines it learned from, 0 for a default).
    pub lines: usize,
}

impl LayoutMeasure {
    /// Measured on lines of ink (page mm) whose words are known, word spaces along a
    /// slant of `slant_deg` (as the page spaces words: [`super::word_spaces_mm`]).
    pub fn of(inks: &[Ink], slant_deg: f64) -> LayoutMeasure {
        let spaces: Vec<f64> = inks
            .iter()
            .flat_map(|i| super::word_spaces_mm(i, slant_deg))
            .collect();
        let angles: Vec<f64> = inks.iter().flat_map(line_angles_deg).collect();
        LayoutMeasure {
            word_space_mm: median_or_nan(&spaces),
            line_angle_deg: median_or_nan(&angles),
            spaces: spaces.len(),
            lines: angles.len(),
        }
    }

    /// What a style learned: its mean word space (x-heights) at its own x-height
    /// ([`style_x_height_mm`]) and its mean line angle.
    pub fn learned(style: &Style) -> LayoutMeasure {
        let l = &style.layout;
        LayoutMeasure {
            word_space_mm: l.word_space.mean * style_x_height_mm(style),
            line_angle_deg: l.line_angle_deg.mean,
            spaces: l.word_space.n,
            lines: l.line_angle_deg.n,
        }
    }
}

/// The median of some values, NaN for none (a missing figure, not a zero).
fn median_or_nan(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        median_of(v.to_vec())
    }
}

/// One real line of writing: its text, its strokes (page mm) and its x-height (mm).
#[derive(Clone, Debug)]
pub struct RealLine {
    /// The transcript.
    pub text: String,
    /// The line's strokes, as written.
    pub strokes: Vec<Vec<Point>>,
    /// The median x-height of its aligned words, mm (the writer's over all lines when
    /// none of its words was measured).
    pub x_height_mm: f64,
}

/// Every line of `inks` with a transcript, with its strokes and x-height. The x-heights
/// come from the words alignment found ([`extract`]), so the inks should be aligned.
pub fn real_lines(inks: &[Ink]) -> Vec<RealLine> {
    let samples = extract(inks);
    let mut heights: BTreeMap<(usize, usize), Vec<f64>> = BTreeMap::new();
    for w in &samples.words {
        if let Some(p) = &w.place
            && w.x_height_mm > 0.0
        {
            heights
                .entry((p.ink, p.line))
                .or_default()
                .push(w.x_height_mm);
        }
    }
    let mut out = Vec::new();
    for (i, ink) in inks.iter().enumerate() {
        for (l, line) in ink.lines.iter().enumerate() {
            if line.text.trim().is_empty() {
                continue;
            }
            let strokes = line_strokes(ink, &line.ranges)
                .into_iter()
                .map(|s| ink.strokes[s].points.clone())
                .collect();
            let x_height_mm = heights
                .get(&(i, l))
                .map_or(samples.word_x_height_mm, |h| median_of(h.clone()));
            out.push(RealLine {
                text: line.text.clone(),
                strokes,
                x_height_mm,
            });
        }
    }
    out
}

/// Let each synthesized letter (character and centred pooled points in style units, as
/// from [`super::word_letters`]) vote for the writer of `candidates` (real letters by
/// character, as from [`super::real_letters`]) whose nearest real letter of the same
/// character is nearest.
pub fn vote(
    letters: &[(char, Vec<Point>)],
    candidates: &[BTreeMap<char, Vec<Vec<Point>>>],
    votes: &mut Votes,
) {
    if votes.votes.len() < candidates.len() {
        votes.votes.resize(candidates.len(), 0);
    }
    for (c, pts) in letters {
        if let Some(w) = super::nearest_writer(pts, *c, candidates) {
            votes.votes[w] += 1;
        }
    }
}

/// Writer identity (b) of issue 3 for a style: the words of `texts` synthesized one by one,
/// cycled until at least `min_letters` letters voted ([`vote`]) or a whole pass adds none.
pub fn identity_votes<R: Rng + ?Sized>(
    style: &Style,
    texts: &[String],
    candidates: &[BTreeMap<char, Vec<Vec<Point>>>],
    min_letters: usize,
    rng: &mut R,
) -> Votes {
    let mut votes = Votes {
        votes: vec![0; candidates.len()],
    };
    let words: Vec<&str> = texts.iter().flat_map(|t| t.split_whitespace()).collect();
    loop {
        let before = votes.total();
        for w in &words {
            if votes.total() >= min_letters {
                return votes;
            }
            let (shape, chars) = super::synthesized_word(style, w, rng);
            vote(&super::word_letters(&shape, &chars), candidates, &mut votes);
        }
        if votes.total() == before {
            return votes;
        }
    }
}

/// One writer's case: the two styles and the held-back lines, aligned.
#[derive(Clone, Debug)]
pub struct WriterCase {
    /// The writer id.
    pub writer: String,
    /// Lines trained on (the even ones).
    pub train_lines: usize,
    /// Lines held back (the odd ones).
    pub held_lines: usize,
    /// The style learned from the grid alone.
    pub grid: Style,
    /// The style learned from the grid and the training lines.
    pub lines: Style,
    /// Aligning the training lines.
    pub train_report: AlignReport,
    /// The grid with the held-back lines, aligned the same way: their words (every word a
    /// span, confident ones with letters) are what is measured against.
    pub held: Vec<Ink>,
    /// Seconds spent aligning and training the grid + lines style.
    pub train_secs: f64,
}

/// Split a writer's inks (grid and lines) alternately, learn both styles and align the
/// held-back lines ([`WriterCase`]).
pub fn prepare(writer: &str, inks: &[Ink]) -> Result<WriterCase> {
    let mut grid_inks = keep_lines(inks, |_| false);
    let (grid, _) = train_as_cli(&mut grid_inks)?;
    let mut train_inks = keep_lines(inks, |k| k % 2 == 0);
    let t = std::time::Instant::now();
    let (lines, train_report) = train_as_cli(&mut train_inks)?;
    let train_secs = t.elapsed().as_secs_f64();
    let mut held = keep_lines(inks, |k| k % 2 == 1);
    align_inks(&mut held, &AlignOptions::default());
    Ok(WriterCase {
        writer: writer.to_string(),
        train_lines: line_count(&train_inks),
        held_lines: line_count(&held),
        grid,
        lines,
        train_report,
        held,
        train_secs,
    })
}

/// Each text written by `style` as one line at its own x-height ([`style_x_height_mm`]),
/// characters it lacks from `fallback`: the pages of every text, in order.
pub fn write_texts(
    style: &Style,
    fallback: Option<&Style>,
    texts: &[String],
    seed: u64,
) -> Result<Vec<Vec<Ink>>> {
    let size = style_x_height_mm(style);
    let size = if size > 0.0 { size } else { 3.0 };
    texts
        .iter()
        .enumerate()
        .map(|(k, t)| super::legibility::written_pages(t, style, fallback, seed + k as u64, size))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use autopen::ink::{PointRef, Range, Segment, Span, Stroke};

    /// An ink with one line per angle: per line five letters "xaxgx" of one stroke each (a
    /// small box standing on the line), the 'g' hanging a whole x-height below it; every
    /// letter its own one-letter word.
    fn tilted_lines(angles_deg: &[f64]) -> Ink {
        let mut ink = Ink::new();
        for (l, a) in angles_deg.iter().enumerate() {
            let k = -a.to_radians().tan();
            let y0 = 30.0 * l as f64;
            ink.lines.push(Span {
                text: "x a x g x".into(),
                index: 0,
                ranges: Vec::new(),
                line: None,
            });
            for (n, c) in "xaxgx".chars().enumerate() {
                let x = 5.0 * n as f64;
                let base = y0 + k * x + if c == 'g' { 3.0 } else { 0.0 };
                let s = ink.strokes.len();
                ink.strokes.push(Stroke::new(vec![
                    Point::new(x, base - 3.0),
                    Point::new(x, base),
                    Point::new(x + 2.0, base),
                    Point::new(x + 2.0, base - 3.0),
                ]));
                let range = Range::new(PointRef::new(s, 0), PointRef::new(s, 3));
                ink.words.push(Span {
                    text: c.to_string(),
                    index: n,
                    ranges: vec![range],
                    line: Some(l),
                });
                ink.segments.push(Segment {
                    kind: SegmentKind::Char,
                    text: c.to_string(),
                    index: n,
                    ranges: vec![range],
                    word: Some(ink.words.len() - 1),
                });
            }
        }
        ink
    }

    #[test]
    fn line_angles_follow_the_baseline_not_the_descenders() {
        let ink = tilted_lines(&[3.0, -2.0, 0.0]);
        let a = line_angles_deg(&ink);
        assert_eq!(a.len(), 3, "{a:?}");
        for (got, want) in a.iter().zip([3.0, -2.0, 0.0]) {
            assert!((got - want).abs() < 1e-6, "{got} for {want}");
        }
    }

    #[test]
    fn a_line_with_too_few_baseline_letters_has_no_angle() {
        let mut ink = tilted_lines(&[3.0]);
        // Only x a x stay on the line's words: three baseline letters.
        ink.segments.truncate(3);
        assert!(line_angles_deg(&ink).is_empty());
    }

    #[test]
    fn layout_measure_takes_medians_of_gaps_and_lines() {
        let ink = tilted_lines(&[1.0, 2.0, 6.0]);
        let m = LayoutMeasure::of(&[ink], 0.0);
        assert!((m.line_angle_deg - 2.0).abs() < 1e-6, "{m:?}");
        // Boxes 2 mm wide every 5 mm: gaps of 3 mm, four per line.
        assert_eq!((m.spaces, m.lines), (12, 3));
        assert!((m.word_space_mm - 3.0).abs() < 1e-9, "{m:?}");
        let none = LayoutMeasure::of(&[Ink::new()], 0.0);
        assert!(none.word_space_mm.is_nan() && none.line_angle_deg.is_nan());
    }

    #[test]
    fn keep_lines_numbers_lines_across_inks() {
        let a = tilted_lines(&[0.0, 0.0, 0.0]);
        let b = tilted_lines(&[0.0, 0.0]);
        let even = keep_lines(&[a.clone(), b.clone()], |k| k % 2 == 0);
        let odd = keep_lines(&[a, b], |k| k % 2 == 1);
        // Lines 0 1 2 | 3 4: even keeps 0 2 | 4, odd keeps 1 | 3.
        assert_eq!(
            even.iter().map(|i| i.lines.len()).collect::<Vec<_>>(),
            [2, 1]
        );
        assert_eq!(
            odd.iter().map(|i| i.lines.len()).collect::<Vec<_>>(),
            [1, 1]
        );
        assert_eq!(line_count(&even) + line_count(&odd), 5);
        // Strokes stay where they were.
        assert_eq!(even[0].strokes.len(), 15);
    }

    #[test]
    fn letters_vote_for_the_writer_with_the_nearest_real_letter() {
        let line = |dy: f64| -> Vec<Point> {
            (0..10)
                .map(|i| Point::new(0.1 * i as f64, dy + 0.05 * i as f64))
                .collect()
        };
        let mut w0 = BTreeMap::new();
        w0.insert('a', vec![line(0.0)]);
        let mut w1 = BTreeMap::new();
        w1.insert('a', vec![line(0.5)]);
        w1.insert('b', vec![line(0.0)]);
        let mut votes = Votes::default();
        let letters = vec![
            ('a', line(0.1)),
            ('a', line(0.45)),
            ('b', line(3.0)),
            ('c', line(0.0)),
        ];
        vote(&letters, &[w0, w1], &mut votes);
        // One 'a' each; the 'b' only writer 1 wrote; nobody wrote 'c'.
        assert_eq!(votes.votes, [1, 2]);
    }
}
