//! Benchmark: layout defects of a page from every writer of the shared data (issue 25
//! item 3, issue 27 items 4–5). Each writer is trained from all of its files; its style
//! writes the card (`--paper a6-landscape --size 3.2`) and a page of the 22 legibility
//! sentences (A5, 3 mm) with seeds 1–3, and the JSON of every page is measured
//! ([`autopen_eval::layout::layout_defects`]): touching word pairs, word gaps that do not
//! stand out from the letter gaps beside them or are twice the usual, touching lines, words
//! out of order, and the pages the card takes. The built-in hands follow.
//! Run: `cargo run --release --example bench_layout [SEEDS]`.

use autopen::style::builtin;
use autopen::style::train::{TrainOptions, train};
use autopen_eval::layout::{TABLE_HEADER, style_defects, table_row, writers};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let data = autopen_eval::data::shared_data_dir()
        .ok_or("the shared data folder was not found (set AUTOPEN_DATA)")?;
    let n: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    let seeds: Vec<u64> = (1..=n).collect();
    let fallback = builtin::style()?;
    println!("{TABLE_HEADER}");
    let t0 = Instant::now();
    let mut clean = 0;
    let mut total = 0;
    for (writer, inks) in writers(&data)? {
        let style = match train(&inks, &TrainOptions::default()) {
            Ok(s) => s,
            Err(e) => {
                println!("| {writer} | does not train: {e} | | |");
                continue;
            }
        };
        let d = style_defects(&style, &fallback, &seeds)?;
        total += 1;
        if d.card.clean() && d.sentences.clean() && d.card_pages == 1 {
            clean += 1;
        }
        println!("{}", table_row(&writer, &d));
    }
    for (name, style) in builtin::all()? {
        let d = style_defects(&style, &fallback, &seeds)?;
        println!("{}", table_row(&format!("built-in `{name}`"), &d));
    }
    println!(
        "{clean} of {total} trained writers clean (seeds 1–{n}); {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
