//! Issue 25, the training side: words labelled only by their text (Imperial College
//! `ostrowski`: 200 `.SEGMENT WORD … "came"` with no letter cuts) and lines of a joined
//! writer whose words run close (Princeton writer `0`) are cut into letters on real data;
//! a word label its ink cannot hold is reported and left out, never fatal.

use autopen::align::{AlignOptions, align_inks};
use autopen::ink::Ink;
use autopen::ink::read::{ReadOptions, read_paths};
use std::path::Path;

fn read(data: &Path, writer: &str) -> Vec<Ink> {
    let opts = ReadOptions {
        writer: Some(writer.into()),
        ..ReadOptions::default()
    };
    read_paths(&[data.join("unipen/data")], &opts).unwrap().inks
}

#[test]
fn ostrowski_words_are_cut_and_his_joins_learned() {
    let Some(data) = autopen_eval::data::for_test("ostrowski_words_are_cut") else {
        return;
    };
    let mut inks = read(&data, "ostrowski");
    let report = align_inks(&mut inks, &AlignOptions::default());
    assert_eq!(report.labelled_words, 200, "{report:?}");
    // Measured 191 of 200 (9 left out below the confidence threshold).
    assert!(report.labelled_accepted >= 180, "{report:?}");
    let style = autopen::style::train::train(&inks, &Default::default()).unwrap();
    let t = &style.training;
    assert!(t.words >= 180, "{t:?}");
    // His ink joins nearly every pair (measured 411 of 433).
    assert!(2 * t.joined_pairs >= t.adjacent_pairs, "{t:?}");
    assert!(t.adjacent_pairs >= 350, "{t:?}");
    // The cut letters model his in-word forms: `u`, which he never wrote alone, is his.
    assert!(style.chars.get("u").is_some_and(|m| m.borrowed.is_none()));
}

#[test]
fn writer_0_lines_are_aligned_though_words_run_close() {
    let Some(data) = autopen_eval::data::for_test("writer_0_lines_are_aligned") else {
        return;
    };
    let mut inks = read(&data, "0");
    let report = align_inks(&mut inks, &AlignOptions::default());
    // Every line, also the three whose words overlap in x (measured 16 lines, 81 words).
    assert!(report.failed_lines.is_empty(), "{:?}", report.failed_lines);
    assert_eq!(report.lines, 16, "{report:?}");
    assert_eq!(report.words, 81, "{report:?}");
    // Measured 59 of 81 (before: 27 of the 42 words of the 13 lines aligned at all).
    assert!(report.accepted >= 55, "{report:?}");
    // The 37 labelled words of pri1 are used too (measured 36).
    assert!(report.labelled_accepted >= 33, "{report:?}");
}

#[test]
fn a_word_label_its_ink_cannot_hold_is_reported_not_fatal() {
    let Some(data) = autopen_eval::data::for_test("a_word_label_its_ink_cannot_hold") else {
        return;
    };
    let mut inks = read(&data, "ostrowski");
    // The one-stroke word "a" labelled as a long word, and "an" as a wrong one.
    let (k, w) = inks
        .iter()
        .enumerate()
        .find_map(|(k, ink)| ink.words.iter().position(|w| w.text == "a").map(|w| (k, w)))
        .expect("ostrowski writes \"a\"");
    inks[k].words[w].text = "internationalization".into();
    let report = align_inks(&mut inks, &AlignOptions::default());
    assert!(
        report
            .rejected
            .iter()
            .any(|r| r.contains("\"internationalization\"")),
        "{:?}",
        report.rejected
    );
    assert!(report.labelled_accepted >= 180, "{report:?}");
    assert!(autopen::style::train::train(&inks, &Default::default()).is_ok());
}

/// Share of the `t`s cut from ostrowski's words that keep a crossing (a second pen-down
/// component), and of the `i`s that keep their dot.
fn crossed_and_dotted(inks: &[Ink]) -> (f64, f64) {
    let s = autopen::style::samples::extract(inks);
    let share = |c: char| {
        let of: Vec<_> = s
            .instances
            .iter()
            .filter(|i| i.ch == c && i.context == autopen::style::samples::Context::Word)
            .collect();
        of.iter().filter(|i| i.components.len() >= 2).count() as f64 / of.len().max(1) as f64
    };
    (share('t'), share('i'))
}

#[test]
fn ostrowski_keeps_his_t_crossings_and_i_dots() {
    let Some(data) = autopen_eval::data::for_test("ostrowski_keeps_his_t_crossings") else {
        return;
    };
    let mut inks = read(&data, "ostrowski");
    align_inks(&mut inks, &AlignOptions::default());
    // His crossing over "th" is as long as both letters and the bar of a last `t` ends
    // where the word does: before, 12 of his 49 `t`s had none (the bar was dropped or
    // given to a neighbour); measured 53 of 54, and 33 of 34 i with a dot.
    let (t, i) = crossed_and_dotted(&inks);
    assert!(t >= 0.9, "{:.0}% of his t keep a crossing", 100.0 * t);
    assert!(i >= 0.85, "{:.0}% of his i keep a dot", 100.0 * i);
}
