//! The sample sheet filled on a tablet (issue 18, item 4): pages of `autopen sheet` filled
//! with a real writer's shared ink, exported as a notes app would (the sheet's artwork
//! scaled to the app's pixel page, the pen strokes in a layer of their own under another
//! transform, styled by a CSS class) and as InkML (strokes only, page mm, time stamps),
//! then read back: every box gets its character, every line its text, no artwork becomes
//! ink, and training succeeds.

use autopen::align::{AlignOptions, align_inks};
use autopen::ink::read::{Loaded, ReadOptions};

/// Read as `autopen train` does: tablet-filled sample sheets are placed by the sheet.
fn read_paths(paths: &[std::path::PathBuf], opts: &ReadOptions) -> autopen::Result<Loaded> {
    autopen::scan::tablet::read_paths(paths, opts, None)
}
use autopen::ink::{Ink, SegmentKind};
use autopen::scan::layout::{CellKind, PageLayout, Paper, SheetLayout};
use autopen::scan::sheet::page_svg;
use autopen::scan::tablet::{SheetPage, place_ink_on, read_svg_on};
use autopen_eval::roundtrip::{RoundTripOptions, fill_form};
use std::fmt::Write as _;

/// Pixels per sheet mm of the app's page (an A4 page shown 1000 px wide, say).
const APP_PX_PER_MM: f64 = 1000.0 / 210.0;

/// A page as a notes app exports it: the sheet's own SVG artwork as a scaled group, and
/// the strokes as paths in an ink layer whose points are in a unit of their own
/// (0.1 mm, shifted), brought onto the page by the layer's transform.
fn notes_app_svg(page: &PageLayout, ink: &Ink) -> String {
    let (w, h) = page.size();
    let k = APP_PX_PER_MM;
    let art = page_svg(page);
    let inner: String = art
        .lines()
        .skip(1)
        .filter(|l| !l.starts_with("</svg"))
        .collect::<Vec<_>>()
        .join("\n");
    let mut s = String::new();
    let _ = writeln!(s, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{:.1}px" height="{:.1}px" viewBox="0 0 {:.1} {:.1}">"#,
        w * k,
        h * k,
        w * k,
        h * k
    );
    s.push_str(
        "<style>\n  .pen { fill: none; stroke: #1b2a4a; stroke-linecap: round }\n</style>\n",
    );
    let _ = writeln!(
        s,
        r#"<g id="background" transform="scale({k})">{inner}</g>"#
    );
    // Ink points in 0.1 mm from (5 mm, 5 mm): the layer maps them back onto the page.
    let _ = writeln!(
        s,
        r#"<g id="layer-ink" transform="scale({k}) translate(5 5)"><g transform="scale(0.1)">"#
    );
    for st in &ink.strokes {
        let mut d = String::new();
        for (i, p) in st.points.iter().enumerate() {
            let _ = write!(
                d,
                "{}{:.2} {:.2} ",
                if i == 0 { "M" } else { "L" },
                (p.x - 5.0) * 10.0,
                (p.y - 5.0) * 10.0
            );
        }
        let _ = writeln!(
            s,
            r#"<path class="pen" style="stroke-width:4" d="{}"/>"#,
            d.trim_end()
        );
    }
    s.push_str("</g></g>\n</svg>\n");
    s
}

/// The strokes of a page as InkML: page mm, time stamps of 10 ms a point.
fn inkml(ink: &Ink) -> String {
    let mut s = String::from(
        "<ink xmlns=\"http://www.w3.org/2003/InkML\">\n<traceFormat>\n<channel name=\"X\" type=\"decimal\" units=\"mm\"/>\n<channel name=\"Y\" type=\"decimal\" units=\"mm\"/>\n<channel name=\"T\" type=\"decimal\" units=\"ms\"/>\n</traceFormat>\n",
    );
    let mut t = 0.0;
    for st in &ink.strokes {
        let pts: Vec<String> = st
            .points
            .iter()
            .map(|p| {
                t += 10.0;
                format!("{:.3} {:.3} {t}", p.x, p.y)
            })
            .collect();
        let _ = writeln!(s, "<trace>{}</trace>", pts.join(", "));
        t += 200.0;
    }
    s.push_str("</ink>\n");
    s
}

/// The boxes (character, strokes) and lines (text) an ink holds.
fn contents(ink: &Ink) -> (Vec<(String, usize)>, Vec<String>) {
    let boxes = ink
        .segments
        .iter()
        .filter(|s| s.kind == SegmentKind::Char && s.word.is_none())
        .map(|s| (s.text.clone(), ink.pieces(&s.ranges).len()))
        .collect();
    let lines = ink.lines.iter().map(|l| l.text.clone()).collect();
    (boxes, lines)
}

#[test]
fn a_filled_sheet_exported_by_a_notes_app_reads_back_and_trains() {
    let Some(data) = autopen_eval::data::for_test("a_filled_sheet_exported_by_a_notes_app") else {
        return;
    };
    let loaded = read_paths(
        &[data.join("unipen/data")],
        &ReadOptions {
            writer: Some("ktum".into()),
            ..ReadOptions::default()
        },
    )
    .unwrap();
    let form = fill_form(&loaded.inks, &RoundTripOptions::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut read = Vec::new();
    for (layout, truth) in form.sheet.pages.iter().zip(&form.pages) {
        let path = dir.path().join(format!("page-{}.svg", layout.number));
        std::fs::write(&path, notes_app_svg(layout, truth)).unwrap();
        let (ink, warnings) = read_svg_on(&path, Some(&form.sheet)).unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        // No artwork became ink: exactly the writer's strokes and points came back.
        assert_eq!(
            ink.strokes.len(),
            truth.strokes.len(),
            "page {}",
            layout.number
        );
        assert_eq!(
            ink.point_count(),
            truth.point_count(),
            "page {}",
            layout.number
        );
        let (boxes, lines) = contents(&ink);
        let (true_boxes, _) = contents(truth);
        assert_eq!(
            boxes, true_boxes,
            "page {}: every box its character",
            layout.number
        );
        let true_lines: Vec<String> = layout
            .cells
            .iter()
            .filter(|c| c.kind != CellKind::Char)
            .filter(|c| {
                truth
                    .strokes
                    .iter()
                    .any(|s| s.points.iter().any(|p| c.cut().contains(*p, 0.0)))
            })
            .map(|c| c.text.clone())
            .collect();
        assert_eq!(
            lines, true_lines,
            "page {}: every line its text",
            layout.number
        );
        // The same page as InkML of strokes only, placed with the page named.
        let ipath = dir.path().join(format!("page-{}.inkml", layout.number));
        std::fs::write(&ipath, inkml(truth)).unwrap();
        let strokes = autopen::ink::inkml::read(&ipath).unwrap();
        let (from_inkml, _) = place_ink_on(strokes, layout, &ipath).unwrap();
        assert_eq!(contents(&from_inkml), contents(&ink), "InkML as SVG");
        assert!(
            from_inkml.strokes.iter().all(|s| s.times.is_some()),
            "timing kept"
        );
        read.push(ink);
    }
    let boxes: usize = read.iter().map(|i| contents(i).0.len()).sum();
    let lines: usize = read.iter().map(|i| i.lines.len()).sum();
    eprintln!(
        "read {boxes} boxes and {lines} lines from {} pages",
        read.len()
    );
    let report = align_inks(&mut read, &AlignOptions::default());
    eprintln!(
        "aligned {} lines: {} words, {} kept, {} letters",
        report.lines, report.words, report.accepted, report.letters
    );
    assert_eq!(report.lines, lines);
    assert!(
        report.accepted * 10 >= report.words * 7,
        "{} of {} words kept",
        report.accepted,
        report.words
    );
    let style = autopen::style::train::train(&read, &Default::default()).unwrap();
    assert!(style.chars.len() >= 40, "{} characters", style.chars.len());
}

/// The default sheet's first page filled with the writer's own isolated characters: each
/// box gets a sample of its character, each line its printed text written letter by
/// letter from the samples.
fn fill_default_page(inks: &[Ink], page: &PageLayout) -> Ink {
    use autopen::geom::{Point, polyline::bounds};
    let mut samples: std::collections::HashMap<String, Vec<Vec<Point>>> = Default::default();
    for ink in inks {
        for s in ink
            .segments
            .iter()
            .filter(|s| s.kind == SegmentKind::Char && s.word.is_none())
        {
            samples
                .entry(s.text.clone())
                .or_insert_with(|| ink.pieces(&s.ranges).iter().map(|p| p.to_vec()).collect());
        }
    }
    let mut out = Ink::new();
    // Place a sample with its bottom-left at `at`, `height` mm tall; returns its width.
    let mut put = |ch: &str, at: Point, height: f64| -> f64 {
        let Some(pieces) = samples.get(ch) else {
            return height * 0.5;
        };
        let b = bounds(pieces.iter().flatten());
        let k = height / b.height().max(1e-3);
        for p in pieces {
            let pts = p
                .iter()
                .map(|q| Point::new(at.x + (q.x - b.min.x) * k, at.y - (b.max.y - q.y) * k))
                .collect();
            out.strokes.push(autopen::ink::Stroke::new(pts));
        }
        b.width() * k
    };
    for cell in &page.cells {
        match cell.kind {
            CellKind::Char => {
                put(
                    &cell.text,
                    Point::new(cell.rect.min.x + 3.0, cell.baseline),
                    7.0,
                );
            }
            _ => {
                let mut x = cell.rect.min.x + 2.0;
                for ch in cell.text.chars() {
                    if ch == ' ' {
                        x += 2.5;
                        continue;
                    }
                    let h = if ch.is_ascii_lowercase() && !"bdfhklt".contains(ch) {
                        3.5
                    } else {
                        6.0
                    };
                    x += put(&ch.to_string(), Point::new(x, cell.baseline), h) + 0.8;
                }
            }
        }
    }
    out
}

#[test]
fn train_and_import_take_a_filled_sheet_in_one_command() {
    let Some(data) = autopen_eval::data::for_test("train_and_import_take_a_filled_sheet") else {
        return;
    };
    let loaded = read_paths(
        &[data.join("unipen/data")],
        &ReadOptions {
            writer: Some("ktum".into()),
            ..ReadOptions::default()
        },
    )
    .unwrap();
    let sheet = SheetLayout::new(Paper::A4);
    // The first page with writing lines (the boxes fill the pages before it).
    let page = sheet
        .pages
        .iter()
        .find(|p| p.cells.iter().any(|c| c.kind != CellKind::Char))
        .unwrap();
    let truth = fill_default_page(&loaded.inks, page);
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("filled.svg");
    std::fs::write(&svg, notes_app_svg(page, &truth)).unwrap();
    let inkml_path = dir.path().join("filled.inkml");
    std::fs::write(&inkml_path, inkml(&truth)).unwrap();
    let exe = env!("CARGO_BIN_EXE_autopen");
    let style = dir.path().join("me.json");
    let out = std::process::Command::new(exe)
        .args([
            "train".as_ref(),
            svg.as_os_str(),
            "-o".as_ref(),
            style.as_os_str(),
        ])
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{text}");
    assert!(style.exists() && text.contains("aligned"), "{text}");
    eprintln!("{text}");
    let out = std::process::Command::new(exe)
        .args([
            "import".as_ref(),
            inkml_path.as_os_str(),
            "--sheet".as_ref(),
            "a4:1".as_ref(),
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("filled on a tablet"), "{text}");
}

#[test]
fn malformed_and_foreign_files_say_where() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.svg");
    std::fs::write(
        &bad,
        "<svg xmlns=\"http://www.w3.org/2000/svg\">\n<g>\n<path d=\"M 0 0 L\"/>\n</g></svg>",
    )
    .unwrap();
    let e = read_paths(std::slice::from_ref(&bad), &ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad.svg:3:"), "{e}");
    let unclosed = dir.path().join("unclosed.svg");
    std::fs::write(
        &unclosed,
        "<svg xmlns=\"http://www.w3.org/2000/svg\">\n<g>\n</svg>",
    )
    .unwrap();
    let e = read_paths(&[unclosed], &ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("unclosed.svg:3:"), "{e}");
    // A drawing that is no sheet is read as plain strokes.
    let plain = dir.path().join("plain.svg");
    std::fs::write(&plain, "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"50mm\" height=\"50mm\" viewBox=\"0 0 50 50\"><rect width=\"8\" height=\"8\"/><polyline points=\"1 1 20 20\" style=\"fill:none;stroke:black\"/></svg>").unwrap();
    let l = read_paths(&[plain], &ReadOptions::default()).unwrap();
    assert_eq!(l.inks[0].strokes.len(), 1);
    assert!("a4:0".parse::<SheetPage>().is_err() && "legal:1".parse::<SheetPage>().is_err());
    assert_eq!(
        "letter:2".parse::<SheetPage>(),
        Ok(SheetPage {
            paper: Paper::Letter,
            page: 2
        })
    );
}

#[test]
fn notes_app_svg_strokes_train_with_a_transcript() {
    let Some(data) = autopen_eval::data::for_test("notes_app_svg_strokes_train_with_a_transcript")
    else {
        return;
    };
    // Four lines of an AT&T writer, drawn as a notes app saves them: a px page, the ink in
    // nested groups (a layer shifted and scaled), one polyline per stroke, in pt.
    let file = data.join("unipen/data/8/aga/nikkshmn.dat");
    let ink = read_paths(&[file], &ReadOptions::default())
        .unwrap()
        .inks
        .remove(0);
    let pt = 72.0 / 25.4;
    let mut svg = String::from(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"794px\" height=\"1123px\" viewBox=\"0 0 595 842\">\n<style>polyline { fill: none; stroke: black }</style>\n<g id=\"page\"><g id=\"layer-1\" transform=\"translate(20 30)\">\n",
    );
    let mut text = String::new();
    let mut strokes = 0;
    let b = ink.bounds();
    for line in &ink.lines[..4] {
        for s in autopen::align::line_strokes(&ink, &line.ranges) {
            let pts: Vec<String> = ink.strokes[s]
                .points
                .iter()
                .map(|p| format!("{:.2},{:.2}", (p.x - b.min.x) * pt, (p.y - b.min.y) * pt))
                .collect();
            let _ = writeln!(svg, "<polyline points=\"{}\"/>", pts.join(" "));
            strokes += 1;
        }
        text.push_str(&line.text);
        text.push('\n');
    }
    svg.push_str("</g></g>\n<rect width=\"10\" height=\"10\" style=\"display:none\"/></svg>\n");
    let dir = tempfile::tempdir().unwrap();
    let (svg_path, txt) = (dir.path().join("notes.svg"), dir.path().join("lines.txt"));
    std::fs::write(&svg_path, svg).unwrap();
    std::fs::write(&txt, &text).unwrap();
    let read = read_paths(std::slice::from_ref(&svg_path), &ReadOptions::default()).unwrap();
    assert_eq!(read.inks[0].strokes.len(), strokes);
    // Sizes survive the pt/px/viewBox round: the ink keeps its width in mm.
    let w = read.inks[0].bounds().width();
    let true_w: f64 = {
        let mut only = Ink::new();
        for line in &ink.lines[..4] {
            for s in autopen::align::line_strokes(&ink, &line.ranges) {
                only.strokes.push(ink.strokes[s].clone());
            }
        }
        only.bounds().width()
    };
    assert!((w - true_w).abs() < 0.05, "{w} mm, not {true_w}");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_autopen"))
        .arg("train")
        .arg(&svg_path)
        .arg("--text")
        .arg(&txt)
        .arg("-o")
        .arg(dir.path().join("style.json"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("aligned 4 lines to their text"), "{stdout}");
}

#[test]
fn a_blank_sheet_in_a_folder_is_passed_over() {
    let dir = tempfile::tempdir().unwrap();
    let page = &SheetLayout::new(Paper::A4).pages[0];
    std::fs::write(dir.path().join("blank.svg"), page_svg(page)).unwrap();
    std::fs::write(
        dir.path().join("notes.svg"),
        "<svg xmlns=\"http://www.w3.org/2000/svg\"><path d=\"M1 1 C 5 0 9 4 9 9\" fill=\"none\" stroke=\"black\"/></svg>",
    )
    .unwrap();
    let l = read_paths(&[dir.path().to_path_buf()], &ReadOptions::default()).unwrap();
    assert_eq!(l.inks.len(), 1);
    assert!(
        l.warnings
            .iter()
            .any(|w| w.contains("blank.svg") && w.contains("nothing written")),
        "{:?}",
        l.warnings
    );
    let e = read_paths(&[dir.path().join("blank.svg")], &ReadOptions::default()).unwrap_err();
    assert!(e.to_string().contains("nothing written"), "{e}");
}
