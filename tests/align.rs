//! Transcript alignment of tablet ink (issue 18): the hand-segmented shared data stripped
//! to its transcript and aligned again must find the letters nearly where the annotators
//! put them; the AT&T writers' unsegmented lines must add letters to their grid; and
//! `autopen train --text` must learn from ink that has nothing but strokes and a
//! transcript. Floors sit a little below what examples/bench_align.rs measures.

use autopen::align::{AlignOptions, align_inks};
use autopen::ink::Ink;
use autopen::ink::read::{ReadOptions, read_paths};
use autopen_eval::align::{Scores, Unit, compare, strip};
use std::path::Path;

fn read(data: &Path, writer: &str) -> Vec<Ink> {
    let opts = ReadOptions {
        writer: Some(writer.into()),
        ..ReadOptions::default()
    };
    read_paths(&[data.join("unipen/data")], &opts).unwrap().inks
}

fn measure(inks: &[Ink], unit: Unit) -> Scores {
    let mut stripped: Vec<Ink> = inks.iter().map(|i| strip(i, unit)).collect();
    align_inks(&mut stripped, &AlignOptions::default());
    let mut all = Scores::default();
    for (truth, found) in inks.iter().zip(&stripped) {
        all.add(&compare(truth, found, unit, 0.2));
    }
    all
}

#[test]
fn the_printed_art_writer_is_aligned_stroke_by_stroke() {
    let Some(data) = autopen_eval::data::for_test("the_printed_art_writer_is_aligned") else {
        return;
    };
    let inks = read(&data, "writer08");
    let words = measure(&inks, Unit::Words);
    assert!(words.stroke_accuracy() >= 0.98, "{words:?}");
    // Whole lines: words are found as well (measured 98.4 %).
    let lines = measure(&inks, Unit::Lines);
    assert!(lines.stroke_accuracy() >= 0.97, "{lines:?}");
    assert!(
        lines.precision() >= 0.97 && lines.recall() >= 0.97,
        "{lines:?}"
    );
}

#[test]
fn kai_words_are_cut_near_the_annotated_boundaries() {
    let Some(data) = autopen_eval::data::for_test("kai_words_are_cut_near") else {
        return;
    };
    let mut total = Scores::default();
    for w in ["ktum", "yklyu", "yslee", "scoh", "jspark"] {
        let s = measure(&read(&data, w), Unit::Words);
        // Printing writers: almost every boundary (measured 98.7-99.5 %).
        if w != "scoh" {
            assert!(s.boundary_accuracy() >= 0.97, "{w}: {s:?}");
        }
        assert!(s.precision() >= 0.95 && s.recall() >= 0.95, "{w}: {s:?}");
        // The joining writer: most boundaries on the annotated joining stroke even where
        // the annotator's cut along it differs (measured 87.5 %).
        if w == "scoh" {
            assert!(s.join_accuracy() >= 0.84, "{w}: {}", s.join_accuracy());
        }
        total.add(&s);
    }
    assert!(total.boundary_accuracy() >= 0.9, "{total:?}");
}

#[test]
fn att_lines_add_letters_to_the_grid() {
    let Some(data) = autopen_eval::data::for_test("att_lines_add_letters") else {
        return;
    };
    let files = [
        data.join("unipen/data/2/aga/elsbthey.dat"),
        data.join("unipen/data/8/aga/elsbthey.dat"),
    ];
    let mut inks = read_paths(&files, &ReadOptions::default()).unwrap().inks;
    let grid = autopen::style::train::train(&inks, &Default::default()).unwrap();
    let report = align_inks(&mut inks, &AlignOptions::default());
    assert_eq!(report.lines, 48, "{report:?}");
    assert!(report.accepted >= 230, "{report:?}");
    assert!(report.letters >= 1300, "{report:?}");
    let style = autopen::style::train::train(&inks, &Default::default()).unwrap();
    let well = |s: &autopen::style::Style| s.chars.values().filter(|m| m.count() >= 3).count();
    assert!(
        well(&grid) < 55 && well(&style) >= 62,
        "{} {}",
        well(&grid),
        well(&style)
    );
    // The lines give the writer's spacing and angle (no default any more).
    assert!(style.layout.word_space.n > 100 && style.layout.line_angle_deg.n >= 40);
}

#[test]
fn train_learns_from_bare_strokes_and_a_transcript() {
    let Some(data) = autopen_eval::data::for_test("train_learns_from_bare_strokes") else {
        return;
    };
    // Four lines of an AT&T writer, as bare strokes in an autopen-ink file.
    let file = data.join("unipen/data/8/aga/nikkshmn.dat");
    let ink = read_paths(&[file], &ReadOptions::default())
        .unwrap()
        .inks
        .remove(0);
    let mut bare = Ink::new();
    let mut text = String::new();
    for line in &ink.lines[..4] {
        for s in autopen::align::line_strokes(&ink, &line.ranges) {
            bare.strokes.push(ink.strokes[s].clone());
        }
        text.push_str(&line.text);
        text.push('\n');
    }
    let dir = std::env::temp_dir().join(format!("autopen-align-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    autopen::ink::json::write(&bare, &dir.join("ink.json")).unwrap();
    std::fs::write(dir.join("lines.txt"), &text).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_autopen"))
        .arg("train")
        .arg(dir.join("ink.json"))
        .arg("--text")
        .arg(dir.join("lines.txt"))
        .arg("-o")
        .arg(dir.join("style.json"))
        .arg("--debug")
        .arg(dir.join("debug"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("aligned 4 lines to their text"), "{stdout}");
    assert!(stdout.contains("found in lines"), "{stdout}");
    assert!(dir.join("debug/align-ink1-line1.png").exists());
    // More transcript lines than the ink can hold: an error naming the transcript's line.
    let many: String = (0..500).map(|i| format!("line {i}\n")).collect();
    std::fs::write(dir.join("many.txt"), many).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_autopen"))
        .arg("train")
        .arg(dir.join("ink.json"))
        .arg("--text")
        .arg(dir.join("many.txt"))
        .arg("-o")
        .arg(dir.join("style2.json"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("many.txt:"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}
