//! A clean page from any style (issue 25 item 3, issue 27 items 4–5): for every writer of
//! the shared data, trained from all of its files, the card (A6 landscape, 3.2 mm) and a
//! page of the 22 legibility sentences (A5, 3 mm), seeds 1–3, measured from the JSON of
//! every page: no touching word pairs, no word gap that fails to stand out or is twice the
//! usual, no touching lines, no word out of order, the card on one page. The built-in hands
//! likewise. `cargo run --release --example bench_layout` prints the table.

use autopen::style::builtin;
use autopen::style::train::{TrainOptions, train};
use autopen_eval::layout::{StyleDefects, style_defects, table_row, writers};

const SEEDS: [u64; 3] = [1, 2, 3];

/// Writers whose card does not fit one A6 page at 3.2 mm with no lines touching. The CEDAR
/// writer's letters as measured are 2.5 x-heights tall above and 2.25 below the baseline
/// (ascenders and descenders of every line reach the next), so the card takes two pages
/// at any clean line spacing. ART writer01's card takes two pages too (its last line or
/// two spill over; not yet looked into: open). Their other figures are held like everyone's.
/// The built-in `cursive-ostrowski` hand's card takes two pages too (15 lines at A6; its
/// descenders are long): open, like writer01's.
const CARD_TOO_TALL: [&str; 3] = ["sb1210", "writer01", "built-in cursive-ostrowski"];

/// Known open defects, held at their measured figure so that any other defect (or more of
/// these) fails: AT&T crlmtchl's sentences have one word gap of 407 that is twice the usual
/// (over three seeds): the gap before the lone digit of "bought 2" (seed 1: 7.75 mm against
/// the page's median of 3.53 mm; the next widest, 6.8 mm, is not flagged), so the digit's
/// placement as a word of its own, not the word spacing learned, is the cause. Open.
const KNOWN_WIDE_GAPS: [(&str, usize); 1] = [("crlmtchl", 1)];

fn check(name: &str, d: &StyleDefects, failures: &mut Vec<String>) {
    let row = table_row(name, d);
    println!("{row}");
    let card_fits = d.card_pages == 1 || CARD_TOO_TALL.contains(&name);
    let allowed_wide = KNOWN_WIDE_GAPS
        .iter()
        .find(|(w, _)| *w == name)
        .map_or(0, |(_, n)| *n);
    let mut sentences = d.sentences;
    if sentences.wide_gaps <= allowed_wide {
        sentences.wide_gaps = 0;
    }
    if !(d.card.clean() && sentences.clean() && card_fits) {
        failures.push(row);
    }
}

#[test]
fn every_writer_and_every_hand_writes_a_clean_page() {
    let Some(data) = autopen_eval::data::for_test("every_writer_writes_a_clean_page") else {
        return;
    };
    let fallback = builtin::style().expect("the default hand");
    let mut failures = Vec::new();
    let mut trained = 0;
    for (writer, inks) in writers(&data).expect("the shared data reads") {
        // A writer with no labelled characters (BBN's lines of text) trains nothing; `train`
        // says so, and that is its own test's business.
        let Ok(style) = train(&inks, &TrainOptions::default()) else {
            continue;
        };
        trained += 1;
        let d = style_defects(&style, &fallback, &SEEDS).expect("the style writes");
        check(&writer, &d, &mut failures);
    }
    assert!(trained >= 20, "only {trained} writers trained");
    for (name, style) in builtin::all().expect("the built-in hands") {
        let d = style_defects(&style, &fallback, &SEEDS).expect("the hand writes");
        check(&format!("built-in {name}"), &d, &mut failures);
    }
    assert!(
        failures.is_empty(),
        "layout defects:\n{}",
        failures.join("\n")
    );
}
