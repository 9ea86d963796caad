//! The writer's page layout from lines of several words (Chen et al. 2015, §4.6): the space
//! between words and the angle of lines, measured where the samples have lines: the word
//! and paragraph lines of a scanned sample sheet, or UNIPEN texts. Words written one per box
//! (the kai sessions) have no lines and add nothing here.

use super::samples::{Samples, WordPlace, robust_line};
use crate::geom::polyline::sheared_extent;
use std::collections::BTreeMap;

/// Word spaces outside this range, in x-heights, are taken for segmentation errors (two
/// words read as one line out of order, a word cut in two) and left out.
const WORD_SPACE_RANGE: (f64, f64) = (-1.0, 8.0);
/// Shortest run of baseline, in x-heights, that a line's angle is measured over: two short
/// words side by side tell little about the line.
const MIN_LINE_LENGTH: f64 = 4.0;

/// What the lines of the samples show.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LineMeasures {
    /// Space between neighbouring words of a line, in x-heights (the mean x-height of the
    /// two words), as the page places words: from the right end of one word's ink to the
    /// left end of the next, seen along the writer's slant
    /// ([`crate::geom::polyline::sheared_extent`]).
    pub word_spaces: Vec<f64>,
    /// Angle of every line whose words' baselines run at least [`MIN_LINE_LENGTH`]
    /// x-heights, degrees (positive rises to the right): a robust line through the
    /// baselines under the middles of its words.
    pub line_angles: Vec<f64>,
    /// For each word of `Samples::words`, the angle of its line, when it was measured: a
    /// word's own slope is drawn around its line's, so it is measured against it.
    pub line_angle_of_word: Vec<Option<f64>>,
}

/// Measure word spaces and line angles from the words of `samples` that sat in lines, the
/// spaces along the writer's slant (`slant_deg`, positive leaning right).
pub fn measure(samples: &Samples, slant_deg: f64) -> LineMeasures {
    let mut out = LineMeasures {
        line_angle_of_word: vec![None; samples.words.len()],
        ..Default::default()
    };
    let mut lines: BTreeMap<(usize, usize), Vec<(usize, &WordPlace)>> = BTreeMap::new();
    for (i, w) in samples.words.iter().enumerate() {
        if let Some(p) = &w.place {
            lines.entry((p.ink, p.line)).or_default().push((i, p));
        }
    }
    let t = slant_deg.to_radians().tan();
    // A word's extent along the slant; its box when it has no hull.
    let extent = |p: &WordPlace| {
        if p.hull_mm.is_empty() {
            (p.left_mm, p.right_mm)
        } else {
            sheared_extent(&p.hull_mm, t)
        }
    };
    let xh = |i: usize| samples.words[i].x_height_mm;
    for words in lines.values_mut() {
        words.sort_by_key(|(_, p)| p.word);
        for pair in words.windows(2) {
            let ((a, pa), (b, pb)) = (pair[0], pair[1]);
            // Only neighbours: a word left out of the samples (no usable letter) between
            // two others would make their space look wider.
            let x_height = 0.5 * (xh(a) + xh(b));
            if pb.word != pa.word + 1 || x_height <= 0.0 || pb.left_mm <= pa.left_mm {
                continue;
            }
            let space = (extent(pb).0 - extent(pa).1) / x_height;
            if (WORD_SPACE_RANGE.0..=WORD_SPACE_RANGE.1).contains(&space) {
                out.word_spaces.push(space);
            }
        }
        let centres: Vec<(f64, f64)> = words
            .iter()
            .map(|(_, p)| (p.centre_mm.x, p.centre_mm.y))
            .collect();
        let x_height = words.iter().map(|&(i, _)| xh(i)).sum::<f64>() / words.len() as f64;
        let span = centres
            .iter()
            .map(|c| c.0)
            .fold(f64::NEG_INFINITY, f64::max)
            - centres.iter().map(|c| c.0).fold(f64::INFINITY, f64::min);
        if words.len() < 2 || x_height <= 0.0 || span < MIN_LINE_LENGTH * x_height {
            continue;
        }
        // Theil–Sen: a word whose baseline was guessed from descenders ("gy") does not
        // tilt the line.
        let Some((k, _)) = robust_line(&centres) else {
            continue;
        };
        // Page y grows downwards: a rising line has a negative dy/dx.
        let angle = -k.atan().to_degrees();
        out.line_angles.push(angle);
        for &(i, _) in words.iter() {
            out.line_angle_of_word[i] = Some(angle);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Point;
    use crate::style::samples::{WordPlace, WordSample};

    /// Word `n` of an ink, in line `line`: its box ends and the height of its baseline,
    /// page mm.
    fn word(line: usize, n: usize, left: f64, right: f64, y: f64, slope_deg: f64) -> WordSample {
        WordSample {
            text: "ab".into(),
            letters: Vec::new(),
            joined: Vec::new(),
            ligatures: Vec::new(),
            gaps: Vec::new(),
            slope: slope_deg.to_radians(),
            x_height_mm: 2.0,
            width: (right - left) / 2.0,
            points: Vec::new(),
            place: Some(WordPlace {
                ink: 0,
                line,
                word: n,
                left_mm: left,
                right_mm: right,
                centre_mm: Point::new(0.5 * (left + right), y),
                hull_mm: Vec::new(),
            }),
        }
    }

    #[test]
    fn spaces_and_angles_of_lines_are_measured_in_text_order() {
        // Line 0 rises 2° to the right (page y down); its words are listed out of order.
        let rise = 2f64.to_radians().tan();
        let y = |x: f64| 50.0 - rise * x;
        let mut words = vec![
            word(0, 2, 30.0, 40.0, y(35.0), 3.0),
            word(0, 0, 0.0, 10.0, y(5.0), 1.0),
            word(0, 1, 14.0, 26.0, y(20.0), 2.0),
            // Line 1: level, one space of 3 x-heights.
            word(1, 3, 0.0, 10.0, 70.0, 0.0),
            word(1, 4, 16.0, 30.0, 70.0, 0.0),
        ];
        // A word with no line counts for nothing.
        let mut alone = word(0, 0, 0.0, 1.0, 0.0, 0.0);
        alone.place = None;
        words.push(alone);
        let samples = Samples {
            words,
            ..Default::default()
        };
        let m = measure(&samples, 0.0);
        let mut spaces = m.word_spaces.clone();
        spaces.sort_by(f64::total_cmp);
        // (14 − 10) / 2, (30 − 26) / 2, (16 − 10) / 2.
        assert_eq!(spaces.len(), 3);
        for (got, want) in spaces.iter().zip([2.0, 2.0, 3.0]) {
            assert!((got - want).abs() < 1e-9, "{spaces:?}");
        }
        assert_eq!(m.line_angles.len(), 2);
        assert!((m.line_angles[0] - 2.0).abs() < 1e-9, "{:?}", m.line_angles);
        assert!(m.line_angles[1].abs() < 1e-9);
        assert_eq!(m.line_angle_of_word[1], Some(m.line_angles[0]));
        assert_eq!(m.line_angle_of_word[5], None);
    }

    #[test]
    fn spaces_are_seen_along_the_writers_slant() {
        // Two words of a hand leaning 45°: the first ends in a tall stroke leaning over the
        // space (its top 2 mm further right than its foot), the next starts with one.
        let t = 45f64.to_radians().tan();
        let mut a = word(0, 0, 0.0, 12.0, 50.0, 0.0);
        let mut b = word(0, 1, 14.0, 26.0, 50.0, 0.0);
        let stem = |x: f64| vec![Point::new(x, 50.0), Point::new(x + 2.0 * t, 48.0)];
        if let Some(p) = a.place.as_mut() {
            p.hull_mm = [vec![Point::new(0.0, 50.0)], stem(10.0)].concat();
        }
        if let Some(p) = b.place.as_mut() {
            p.hull_mm = [stem(14.0), vec![Point::new(26.0, 50.0)]].concat();
        }
        let samples = Samples {
            words: vec![a, b],
            ..Default::default()
        };
        // Upright boxes: 14 − 12 = 2 mm; along the slant the stems stand 4 mm apart.
        let upright = measure(&samples, 0.0).word_spaces;
        let slanted = measure(&samples, 45.0).word_spaces;
        assert!((upright[0] - 1.0).abs() < 1e-9, "{upright:?}");
        assert!((slanted[0] - 2.0).abs() < 1e-9, "{slanted:?}");
    }

    #[test]
    fn short_lines_and_broken_spaces_are_left_out() {
        let samples = Samples {
            words: vec![
                // Two short words: a space, but too little line for an angle.
                word(0, 0, 0.0, 2.0, 50.0, 0.0),
                word(0, 1, 4.0, 6.0, 49.0, 0.0),
                // A space of 20 x-heights: a misread line, not a word space.
                word(1, 2, 0.0, 10.0, 70.0, 0.0),
                word(1, 3, 50.0, 60.0, 70.0, 0.0),
                // Words 4 and 6 of a line whose word 5 was left out: not neighbours.
                word(2, 4, 0.0, 10.0, 90.0, 0.0),
                word(2, 6, 14.0, 20.0, 90.0, 0.0),
            ],
            ..Default::default()
        };
        let m = measure(&samples, 0.0);
        assert_eq!(m.word_spaces, vec![1.0]);
        assert_eq!(m.line_angles.len(), 2, "{:?}", m.line_angles);
    }
}
