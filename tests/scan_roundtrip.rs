//! Round trip on real handwriting: isolated characters of a KAIST (UNIPEN) writer are
//! written into the boxes of a sample sheet, the sheet is "scanned" (300 dpi, 0.5 mm pen,
//! rotation, perspective, blur, noise, uneven light, tinted paper), read back, and each
//! recovered character is compared with the true pen trajectory.

use autopen::geom::Point;
use autopen::geom::polyline::point_polyline_distance;
use autopen::ink::{Ink, SegmentKind, Stroke};
use autopen::scan::layout::{CellKind, Paper, SheetLayout};
use autopen::scan::read::{ScanOptions, read_page};
use autopen::scan::simulate::{ScanSim, scan_page};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;
use std::path::Path;

/// The isolated characters of a kai character file, via the crate's UNIPEN reader:
/// (label, strokes in mm, y down).
fn kai_characters(dat: &Path) -> Vec<(String, Vec<Vec<Point>>)> {
    let read = autopen::ink::unipen::read_file(dat, &Default::default()).unwrap();
    let mut out = Vec::new();
    for ink in &read.inks {
        for seg in ink.segments.iter().filter(|s| s.kind == SegmentKind::Char) {
            if seg.text.chars().count() == 1 {
                let strokes: Vec<Vec<Point>> = ink
                    .pieces(&seg.ranges)
                    .into_iter()
                    .map(|p| p.to_vec())
                    .collect();
                out.push((seg.text.clone(), strokes));
            }
        }
    }
    out
}

/// Place a character's strokes (mm, y down) in a box: scaled at a common size, centred,
/// standing on the baseline (descenders below it).
fn place(
    strokes: &[Vec<Point>],
    c: char,
    rect: autopen::geom::Rect,
    baseline: f64,
) -> Vec<Vec<Point>> {
    let all: Vec<Point> = strokes.iter().flatten().copied().collect();
    let b = autopen::geom::polyline::bounds(&all);
    let mut s = 2.6; // kai x-height ~1.5 mm (see the data README) → ~4 mm
    let (w, h) = (b.width() * s, b.height() * s);
    let fit = ((rect.width() - 2.0) / w)
        .min((rect.height() - 2.5) / h)
        .min(1.0);
    s *= fit;
    let drop = if "gjpqy".contains(c) {
        0.35 * b.height() * s
    } else {
        0.0
    };
    let bottom = (baseline + drop).min(rect.max.y - 1.0);
    let cx = rect.center().x;
    strokes
        .iter()
        .map(|st| {
            st.iter()
                .map(|p| Point::new(cx + (p.x - b.center().x) * s, bottom - (b.max.y - p.y) * s))
                .collect()
        })
        .collect()
}

#[test]
fn kai_characters_survive_a_degraded_scan() {
    let Some(data) = autopen::data::for_test("kai_characters_survive_a_degraded_scan") else {
        return;
    };
    let unipen = data.join("unipen");
    let mut inks = Vec::new();
    for d in 0..4 {
        let f = unipen.join(format!("data/2/kai/kai0/jhkim{d}.dat"));
        if f.exists() {
            inks.extend(
                autopen::ink::unipen::read_file(&f, &Default::default())
                    .unwrap()
                    .inks,
            );
        }
    }
    let sheet = SheetLayout::new(Paper::A4);
    let page = &sheet.pages[0];
    // kai x-height is ~1.5 mm (see the data README): write at ~4 mm.
    let truth = autopen::scan::simulate::fill_page(page, &inks, 2.6);
    let truth_of_box: Vec<Option<Vec<Vec<Point>>>> = (0..page.cells.len())
        .map(|i| {
            truth.segments.iter().find(|s| s.index == i).map(|s| {
                truth
                    .pieces(&s.ranges)
                    .into_iter()
                    .map(|p| p.to_vec())
                    .collect()
            })
        })
        .collect();
    let sim = ScanSim::default();
    let mut rng = ChaCha8Rng::seed_from_u64(2015);
    let img = scan_page(page, Some(&truth), &sim, &mut rng).unwrap();
    let (ink, warnings) =
        read_page(&img, Path::new("kai-scan.png"), &ScanOptions::default()).unwrap();
    // Boxes without a sample (digits: kai has none) are reported empty, by character.
    let empty = truth_of_box.iter().filter(|t| t.is_none()).count();
    assert_eq!(
        warnings.iter().filter(|w| w.contains("is empty")).count(),
        empty,
        "{warnings:?}"
    );
    assert!(
        warnings.iter().any(|w| w.contains("box '0' (#1) is empty")),
        "{warnings:?}"
    );
    let text = ink.text.clone().unwrap();
    let chars: Vec<char> = text.chars().collect();
    let mut good = 0;
    let mut filled = 0;
    let mut means = Vec::new();
    let mut coverage = Vec::new();
    let by_index: HashMap<usize, &autopen::ink::Segment> = ink
        .segments
        .iter()
        .filter(|s| s.kind == SegmentKind::Char)
        .map(|s| (s.index, s))
        .collect();
    let mut index = 0;
    for (cell, t) in page.cells.iter().zip(&truth_of_box) {
        let here = index;
        index += cell.text.chars().count() + 1;
        let Some(t) = t else { continue };
        filled += 1;
        let Some(seg) = by_index.get(&here) else {
            means.push(f64::INFINITY);
            continue;
        };
        assert_eq!(seg.text, cell.text);
        assert_eq!(chars[here].to_string(), cell.text);
        let got: Vec<Point> = ink
            .pieces(&seg.ranges)
            .into_iter()
            .flatten()
            .copied()
            .collect();
        let dist = |p: &Point, lines: &[Vec<Point>]| {
            lines
                .iter()
                .map(|l| point_polyline_distance(*p, l))
                .fold(f64::INFINITY, f64::min)
        };
        let mean = got.iter().map(|p| dist(p, t)).sum::<f64>() / got.len().max(1) as f64;
        let got_lines: Vec<Vec<Point>> = ink
            .pieces(&seg.ranges)
            .into_iter()
            .map(|s| s.to_vec())
            .collect();
        let truth_pts: Vec<Point> = t.iter().flatten().copied().collect();
        let back = truth_pts.iter().map(|p| dist(p, &got_lines)).sum::<f64>()
            / truth_pts.len().max(1) as f64;
        means.push(mean);
        coverage.push(back);
        if mean < 0.3 {
            good += 1;
        }
    }
    let mut sorted = means.clone();
    sorted.sort_by(f64::total_cmp);
    let mut cov = coverage.clone();
    cov.sort_by(f64::total_cmp);
    println!(
        "round trip: {good}/{filled} boxes under 0.3 mm; recovered→true mean distance median {:.3} mm, 90th pct {:.3} mm, max {:.3} mm; true→recovered median {:.3} mm, 90th pct {:.3} mm",
        sorted[sorted.len() / 2],
        sorted[sorted.len() * 9 / 10],
        sorted[sorted.len() - 1],
        cov[cov.len() / 2],
        cov[cov.len() * 9 / 10],
    );
    assert!(filled >= 80, "{filled} boxes filled");
    assert!(
        good * 10 >= filled * 9,
        "{good}/{filled} boxes under 0.3 mm"
    );
}

/// A character's position in its line's text, the character, and its true x extent (mm).
type Extent = (usize, char, f64, f64);

/// Write `text` on a line as the writer's isolated letters side by side (the first word's
/// letters joined by connecting strokes, as a cursive writer would), and return the ink
/// and each character's true x extent.
fn write_line(
    pool: &HashMap<String, Vec<Vec<Vec<Point>>>>,
    text: &str,
    x0: f64,
    baseline: f64,
) -> (Vec<Vec<Point>>, Vec<Extent>) {
    let mut strokes: Vec<Vec<Point>> = Vec::new();
    let mut extents = Vec::new();
    let mut x = x0;
    let mut offset = 0;
    for (w, word) in text.split_whitespace().enumerate() {
        let mut prev_end: Option<usize> = None;
        while text.chars().nth(offset).is_some_and(char::is_whitespace) {
            offset += 1;
        }
        for c in word.chars() {
            offset += 1;
            let Some(sample) = pool.get(&c.to_string()).and_then(|v| v.first()) else {
                x += 2.0;
                continue;
            };
            let rect = autopen::geom::Rect {
                min: Point::new(x, baseline - 9.0),
                max: Point::new(x + 30.0, baseline + 5.0),
            };
            let mut placed = place(sample, c, rect, baseline);
            let b = autopen::geom::polyline::bounds(placed.iter().flatten());
            let shift = Point::new(x - b.min.x, 0.0);
            for s in &mut placed {
                for p in s.iter_mut() {
                    *p += shift;
                }
            }
            extents.push((offset - 1, c, x, x + b.width()));
            x += b.width() + 0.6;
            if w == 0
                && let Some(k) = prev_end
            {
                // Join: the previous letter's last stroke runs into this letter's first.
                let first = placed.remove(0);
                strokes[k].extend(first);
            }
            strokes.extend(placed);
            prev_end = strokes.len().checked_sub(1);
        }
        x += 6.0;
    }
    (strokes, extents)
}

#[test]
fn word_line_is_aligned_to_its_text() {
    let Some(data) = autopen::data::for_test("word_line_is_aligned_to_its_text") else {
        return;
    };
    let unipen = data.join("unipen");
    let mut pool: HashMap<String, Vec<Vec<Vec<Point>>>> = HashMap::new();
    for d in 0..2 {
        let f = unipen.join(format!("data/2/kai/kai0/jhkim{d}.dat"));
        for (l, s) in kai_characters(&f) {
            if !s.is_empty() {
                pool.entry(l).or_default().push(s);
            }
        }
    }
    let sheet = SheetLayout::new(Paper::A4);
    let page = &sheet.pages[1];
    let cell = page
        .cells
        .iter()
        .find(|c| c.kind == CellKind::Words)
        .unwrap();
    let (strokes, extents) = write_line(&pool, &cell.text, cell.rect.min.x + 2.0, cell.baseline);
    let mut truth = Ink::new();
    truth.strokes = strokes.into_iter().map(Stroke::new).collect();
    let sim = ScanSim::default();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let img = scan_page(page, Some(&truth), &sim, &mut rng).unwrap();
    let (ink, warnings) = read_page(&img, Path::new("line.png"), &ScanOptions::default()).unwrap();
    assert!(
        !warnings.iter().any(|w| w.contains(&cell.text)),
        "{warnings:?}"
    );
    let line = ink.lines.iter().position(|l| l.text == cell.text).unwrap();
    let words: Vec<&str> = ink
        .words
        .iter()
        .filter(|w| w.line == Some(line))
        .map(|w| w.text.as_str())
        .collect();
    assert_eq!(words, cell.text.split_whitespace().collect::<Vec<_>>());
    // Each character's recovered ink lies over the true letter.
    let first_word = ink.words.iter().position(|w| w.line == Some(line)).unwrap();
    let line_index = ink.lines[line].index;
    let mut inside = 0;
    for (offset, c, a, b) in &extents {
        let Some(seg) = ink
            .segments
            .iter()
            .find(|s| s.kind == SegmentKind::Char && s.index == line_index + offset)
        else {
            continue;
        };
        assert_eq!(seg.text, c.to_string());
        let mut xs: Vec<f64> = ink
            .pieces(&seg.ranges)
            .into_iter()
            .flatten()
            .map(|p| p.x)
            .collect();
        xs.sort_by(f64::total_cmp);
        let mid = xs[xs.len() / 2];
        if mid > *a && mid < *b {
            inside += 1;
        }
    }
    // Joined letters of the first word give ligatures.
    let ligatures = ink
        .segments
        .iter()
        .filter(|s| s.kind == SegmentKind::Ligature && s.word == Some(first_word))
        .count();
    println!(
        "line alignment: {inside}/{} characters over their true letter, {ligatures} ligatures in \"{}\"",
        extents.len(),
        words[0]
    );
    assert!(
        inside * 10 >= extents.len() * 8,
        "{inside}/{}",
        extents.len()
    );
    assert!(ligatures >= 3, "{ligatures} ligatures");
}
