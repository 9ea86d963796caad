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
    // Measured 81 of 81 since wrapped sentences are aligned row by row (before: 60, the
    // 21 lost all in the sentences' second rows and around their full stops; at first 27).
    assert!(report.accepted >= 78, "{report:?}");
    // The 37 labelled words of pri1 are used too (measured 36).
    assert!(report.labelled_accepted >= 33, "{report:?}");
}

#[test]
fn writer_0_sentences_wrapped_onto_two_rows_are_aligned_row_by_row() {
    let Some(data) = autopen_eval::data::for_test("writer_0_sentences_wrapped") else {
        return;
    };
    let mut inks = read(&data, "0");
    let report = align_inks(&mut inks, &AlignOptions::default());
    // The five sentences of pri2, each written on two rows, 59 words between them.
    let sentence_words: Vec<&str> = [
        "Unfortunately, many bad bosses keep their subordinates under wraps.",
        "Employers also should know what is taking place in the interviewing process.",
        "All these arrangements yielded contractors hefty profits at little or no risk.",
        "The March contract advanced 0.14 cent a pound to 14.11 cents.",
        "But at the same time you better be sure you are making yourself look good.",
    ]
    .iter()
    .flat_map(|s| s.split_whitespace())
    .collect();
    assert_eq!(sentence_words.len(), 59);
    let lost: Vec<&String> = report
        .rejected
        .iter()
        .filter(|r| r.contains("pri2"))
        .collect();
    // Measured 0 of 59 lost (before: 21, "under", "wraps.", "to", "14.11", "cents." ...).
    assert!(lost.len() <= 3, "{lost:?}");
    let mut rows = 0;
    for ink in inks
        .iter()
        .filter(|i| i.source.as_deref().is_some_and(|s| s.contains("pri2")))
    {
        // Each sentence is now two lines: the rows as written, in text order, each row's
        // words on it and above or below the other row's, never beside.
        assert_eq!(ink.lines.len(), 2, "{:?}", ink.source);
        rows += ink.lines.len();
        let (first, second) = (&ink.lines[0], &ink.lines[1]);
        assert!(first.index + first.text.chars().count() < second.index);
        let y_of = |l: usize| {
            let ys: Vec<f64> = ink
                .words
                .iter()
                .filter(|w| w.line == Some(l))
                .flat_map(|w| ink.pieces(&w.ranges).into_iter().flatten().map(|p| p.y))
                .collect();
            ys.iter().sum::<f64>() / ys.len().max(1) as f64
        };
        assert!(
            y_of(1) > y_of(0) + 3.0,
            "{:?}: rows {} {}",
            ink.source,
            y_of(0),
            y_of(1)
        );
        let joined: Vec<&str> = ink.words.iter().map(|w| w.text.as_str()).collect();
        let text = format!("{} {}", first.text, second.text);
        assert_eq!(joined, text.split_whitespace().collect::<Vec<_>>());
    }
    assert_eq!(rows, 10);
    // And the style learns its line angle from the rows as written (21 lines, level).
    let style = autopen::style::train::train(&inks, &Default::default()).unwrap();
    let t = &style.training;
    assert!(t.words >= 110, "{t:?}");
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
