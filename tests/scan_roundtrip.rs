//! Round trip on real handwriting: isolated characters of a KAIST (UNIPEN) writer are
//! written into the boxes of a sample sheet, the sheet is "scanned" (300 dpi, 0.5 mm pen,
//! rotation, perspective, blur, noise, uneven light, tinted paper), read back, and each
//! recovered character is compared with the true pen trajectory.

use autopen::geom::Point;
use autopen::geom::polyline::point_polyline_distance;
use autopen::ink::{Ink, SegmentKind, Stroke};
use autopen::scan::layout::{CellKind, PageLayout, Paper, SheetLayout};
use autopen::scan::read::{ScanOptions, read_page};
use autopen_eval::simulate::{ScanSim, scan_page};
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
    scale: f64,
) -> Vec<Vec<Point>> {
    let all: Vec<Point> = strokes.iter().flatten().copied().collect();
    let b = autopen::geom::polyline::bounds(&all);
    let mut s = scale;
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

/// The kai writer's isolated-character sessions, read with the crate's UNIPEN reader.
fn jhkim(unipen: &Path, sessions: std::ops::Range<usize>) -> Vec<Ink> {
    let mut inks = Vec::new();
    for d in sessions {
        let f = unipen.join(format!("data/2/kai/kai0/jhkim{d}.dat"));
        if f.exists() {
            inks.extend(
                autopen::ink::unipen::read_file(&f, &Default::default())
                    .unwrap()
                    .inks,
            );
        }
    }
    inks
}

/// Per filled box: the mean distance of the recovered points to the true trajectory and of
/// the true points to the recovered one (mm); `None` for a box read as nothing.
fn box_errors(page: &PageLayout, truth: &Ink, ink: &Ink) -> Vec<Option<(f64, f64)>> {
    let dist = |p: &Point, lines: &[Vec<Point>]| {
        lines
            .iter()
            .map(|l| point_polyline_distance(*p, l))
            .fold(f64::INFINITY, f64::min)
    };
    let text: Vec<char> = ink.text.clone().unwrap().chars().collect();
    let mut out = Vec::new();
    let mut index = 0;
    for (i, cell) in page.cells.iter().enumerate() {
        let here = index;
        index += cell.text.chars().count() + 1;
        let Some(t) = truth.segments.iter().find(|s| s.index == i) else {
            continue;
        };
        let t: Vec<Vec<Point>> = truth
            .pieces(&t.ranges)
            .into_iter()
            .map(|p| p.to_vec())
            .collect();
        let Some(seg) = ink
            .segments
            .iter()
            .find(|s| s.kind == SegmentKind::Char && s.index == here)
        else {
            out.push(None);
            continue;
        };
        assert_eq!(seg.text, cell.text);
        assert_eq!(text[here].to_string(), cell.text);
        let got: Vec<Vec<Point>> = ink
            .pieces(&seg.ranges)
            .into_iter()
            .map(|p| p.to_vec())
            .collect();
        let gp: Vec<Point> = got.iter().flatten().copied().collect();
        let tp: Vec<Point> = t.iter().flatten().copied().collect();
        let fwd = gp.iter().map(|p| dist(p, &t)).sum::<f64>() / gp.len().max(1) as f64;
        let back = tp.iter().map(|p| dist(p, &got)).sum::<f64>() / tp.len().max(1) as f64;
        out.push(Some((fwd, back)));
    }
    out
}

/// Summarize, print and check the box errors: at least 90% of boxes under 0.3 mm.
fn check_errors(what: &str, errors: &[Option<(f64, f64)>]) {
    let filled = errors.len();
    let mut fwd: Vec<f64> = errors
        .iter()
        .map(|e| e.map_or(f64::INFINITY, |e| e.0))
        .collect();
    let mut back: Vec<f64> = errors
        .iter()
        .map(|e| e.map_or(f64::INFINITY, |e| e.1))
        .collect();
    fwd.sort_by(f64::total_cmp);
    back.sort_by(f64::total_cmp);
    let good = fwd.iter().filter(|&&d| d < 0.3).count();
    println!(
        "{what}: {good}/{filled} boxes under 0.3 mm; recovered→true mean distance median {:.3} mm, 90th pct {:.3} mm, max {:.3} mm; true→recovered median {:.3} mm, 90th pct {:.3} mm",
        fwd[filled / 2],
        fwd[filled * 9 / 10],
        fwd[filled - 1],
        back[filled / 2],
        back[filled * 9 / 10],
    );
    assert!(filled >= 60, "{filled} boxes filled");
    assert!(
        good * 10 >= filled * 9,
        "{what}: {good}/{filled} boxes under 0.3 mm"
    );
}

#[test]
fn kai_characters_survive_a_degraded_scan() {
    let Some(data) = autopen_eval::data::for_test("kai_characters_survive_a_degraded_scan") else {
        return;
    };
    let inks = jhkim(&data.join("unipen"), 0..4);
    let sheet = SheetLayout::new(Paper::A4);
    let page = &sheet.pages[0];
    // kai x-height is ~1.5 mm (see the data README): write at ~4 mm.
    let truth = autopen_eval::simulate::fill_page(page, &inks, 2.6);
    let sim = ScanSim::default();
    let mut rng = ChaCha8Rng::seed_from_u64(2015);
    let img = scan_page(page, Some(&truth), &sim, &mut rng).unwrap();
    let (ink, warnings) =
        read_page(&img, Path::new("kai-scan.png"), &ScanOptions::default()).unwrap();
    // Boxes without a sample (digits: kai has none) are reported empty, by character.
    let filled = truth.segments.len();
    assert_eq!(
        warnings.iter().filter(|w| w.contains("is empty")).count(),
        page.cells.len() - filled,
        "{warnings:?}"
    );
    assert!(
        warnings.iter().any(|w| w.contains("box '0' (#1) is empty")),
        "{warnings:?}"
    );
    assert!(filled >= 80, "{filled} boxes filled");
    check_errors("A4 scan, 300 dpi", &box_errors(page, &truth, &ink));
}

#[test]
fn photo_of_a_letter_page_as_jpeg() {
    let Some(data) = autopen_eval::data::for_test("photo_of_a_letter_page_as_jpeg") else {
        return;
    };
    let inks = jhkim(&data.join("unipen"), 0..4);
    let sheet = SheetLayout::new(Paper::Letter);
    let page = &sheet.pages[0];
    let truth = autopen_eval::simulate::fill_page(page, &inks, 2.6);
    // A harsher photo: more rotation the other way, stronger perspective and light fall-off,
    // greyer paper, then JPEG compression.
    let sim = ScanSim {
        rotation: -4.0,
        perspective: 0.025,
        lighting: 0.5,
        paper: 0.85,
        blur: 1.2,
        noise: 8.0,
        ..ScanSim::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let img = scan_page(page, Some(&truth), &sim, &mut rng).unwrap();
    let dir = std::env::temp_dir().join(format!("autopen-scan-jpeg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("photo.jpg");
    let mut bytes = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 85)
        .encode(
            &img.data,
            img.width as u32,
            img.height as u32,
            image::ExtendedColorType::L8,
        )
        .unwrap();
    std::fs::write(&path, bytes).unwrap();
    let report =
        autopen::scan::read_scans(std::slice::from_ref(&path), &ScanOptions::default()).unwrap();
    assert_eq!(report.inks.len(), 1);
    assert!(report.warnings.iter().all(|w| w.contains("photo.jpg")));
    check_errors(
        "Letter photo, JPEG q85",
        &box_errors(page, &truth, &report.inks[0]),
    );
    let _ = std::fs::remove_dir_all(&dir);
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
    scale: f64,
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
            let mut placed = place(sample, c, rect, baseline, scale);
            let b = autopen::geom::polyline::bounds(placed.iter().flatten());
            let shift = Point::new(x - b.min.x, 0.0);
            for s in &mut placed {
                for p in s.iter_mut() {
                    *p += shift;
                }
            }
            extents.push((offset - 1, c, x, x + b.width()));
            x += b.width() + 0.23 * scale;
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
        x += 2.3 * scale;
    }
    (strokes, extents)
}

#[test]
fn word_line_is_aligned_to_its_text() {
    let Some(data) = autopen_eval::data::for_test("word_line_is_aligned_to_its_text") else {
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
    // Every word and paragraph line of page 2, the first word of each written joined.
    let lines: Vec<&autopen::scan::layout::Cell> = page
        .cells
        .iter()
        .filter(|c| c.kind != CellKind::Char)
        .collect();
    assert!(lines.len() >= 6);
    let mut truth = Ink::new();
    let mut extents_of = Vec::new();
    for cell in &lines {
        // kai x-height is ~1.5 mm: write at ~4 mm, smaller where the line would overflow.
        let x0 = cell.rect.min.x + 2.0;
        let mut scale = 2.6;
        let (mut strokes, mut extents) = write_line(&pool, &cell.text, x0, cell.baseline, scale);
        let end = extents.last().map_or(x0, |e| e.3);
        if end > cell.rect.max.x - 2.0 {
            scale *= (cell.rect.max.x - 2.0 - x0) / (end - x0);
            (strokes, extents) = write_line(&pool, &cell.text, x0, cell.baseline, scale);
        }
        truth.strokes.extend(strokes.into_iter().map(Stroke::new));
        extents_of.push(extents);
    }
    let sim = ScanSim::default();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let img = scan_page(page, Some(&truth), &sim, &mut rng).unwrap();
    let (ink, warnings) = read_page(&img, Path::new("lines.png"), &ScanOptions::default()).unwrap();
    assert!(
        !warnings
            .iter()
            .any(|w| w.contains(": line \"") && w.contains("skipped")),
        "{warnings:?}"
    );
    let (mut inside, mut total, mut ligatures, mut joins) = (0, 0, 0, 0);
    for (cell, extents) in lines.iter().zip(&extents_of) {
        let line = ink.lines.iter().position(|l| l.text == cell.text).unwrap();
        let words: Vec<&str> = ink
            .words
            .iter()
            .filter(|w| w.line == Some(line))
            .map(|w| w.text.as_str())
            .collect();
        assert_eq!(words, cell.text.split_whitespace().collect::<Vec<_>>());
        // Each letter's recovered ink lies over the true letter.
        let first_word = ink.words.iter().position(|w| w.line == Some(line)).unwrap();
        let line_index = ink.lines[line].index;
        for (offset, c, a, b) in extents {
            total += 1;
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
        ligatures += ink
            .segments
            .iter()
            .filter(|s| s.kind == SegmentKind::Ligature && s.word == Some(first_word))
            .count();
        joins += words[0]
            .chars()
            .filter(|c| c.is_alphabetic())
            .count()
            .saturating_sub(1);
    }
    println!(
        "line alignment on {} lines: {inside}/{total} letters over their true letter; {ligatures} ligatures for {joins} joins",
        lines.len()
    );
    assert!(inside * 10 >= total * 8, "{inside}/{total}");
    assert!(
        ligatures * 10 >= joins * 7,
        "{ligatures} ligatures for {joins} joins"
    );
}
