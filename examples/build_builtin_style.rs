//! Rebuilds the built-in hands (`config/styles/*.json`, listed in
//! `autopen::style::builtin::HANDS`): each is `autopen train` on one writer of the shared
//! UNIPEN data, completed with the characters that writer never wrote, borrowed from the
//! printed hand (itself complete from its own writer but for `/` and `&`, which no writer
//! of the data wrote in segmented samples: they come from the glyphs drawn by hand in
//! `config/styles/drawn.json`), fitted to the receiving hand's slant and proportions.
//!
//! Run: `cargo run --release --example build_builtin_style` (the data are read from
//! `../shared/data` or `$AUTOPEN_DATA`).

use autopen::align::{AlignOptions, align_inks};
use autopen::ink::read::{ReadOptions, read_paths};
use autopen::style::Style;
use autopen::style::borrow::complete;
use autopen::style::builtin::{HANDS, Hand};
use autopen::style::drawn::DrawnGlyphs;
use autopen::style::model::ModelOptions;
use autopen::style::train::{TrainOptions, train};
use autopen_eval::legibility::required_chars;
use std::path::Path;

/// Train a hand on its writer's ink, as `autopen train` does: lines and words labelled
/// only by their text are cut into letters first (`ostrowski`'s words).
fn train_hand(unipen: &Path, hand: &Hand) -> Result<Style, Box<dyn std::error::Error>> {
    let mut ink = read_paths(
        &[unipen.to_path_buf()],
        &ReadOptions {
            writer: Some(hand.writer.into()),
            ..Default::default()
        },
    )?;
    let report = align_inks(&mut ink.inks, &AlignOptions::default());
    if report.labelled_words + report.lines > 0 {
        println!(
            "{}: aligned {} lines ({} of {} words kept) and {} labelled words ({} kept)",
            hand.name,
            report.lines,
            report.accepted,
            report.words,
            report.labelled_words,
            report.labelled_accepted
        );
    }
    let mut style = train(
        &ink.inks,
        &TrainOptions {
            name: Some(hand.name.into()),
            ..Default::default()
        },
    )?;
    // A built-in hand reads well rather than imitating its writer to the last accident:
    // the legible instance weight (see `Style::instance_weight`).
    style.instance_weight = None;
    Ok(style)
}

/// Every character a hand should have: the required set and whatever the donors write.
fn wanted(donors: &[&Style]) -> Vec<char> {
    let mut chars = required_chars();
    for d in donors {
        for k in d.chars.keys() {
            if let Some(c) = k.chars().next()
                && !chars.contains(&c)
            {
                chars.push(c);
            }
        }
    }
    chars
}

fn save(style: &Style, hand: &Hand, borrowed: &[char]) -> Result<(), Box<dyn std::error::Error>> {
    let out = Path::new(env!("CARGO_MANIFEST_DIR")).join(hand.file);
    style.save(&out)?;
    let missing: String = required_chars()
        .into_iter()
        .filter(|c| !style.has(*c))
        .collect();
    println!(
        "{}: writer {}, {} characters, borrowed {:?}{}; wrote {}",
        hand.name,
        style.writer,
        style.chars.len(),
        borrowed.iter().collect::<String>(),
        if missing.is_empty() {
            String::new()
        } else {
            format!(", MISSING {missing:?}")
        },
        hand.file
    );
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let data = autopen_eval::data::shared_data_dir()
        .ok_or("the shared data folder was not found (set AUTOPEN_DATA)")?;
    let unipen = data.join("unipen/data");
    let drawn =
        DrawnGlyphs::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("config/styles/drawn.json"))?
            .to_style(&ModelOptions::default());
    // The printed hand first: the others borrow from it.
    let print_hand = &HANDS[0];
    let mut print = train_hand(&unipen, print_hand)?;
    let borrowed = complete(&mut print, &[&drawn], &wanted(&[&drawn]));
    save(&print, print_hand, &borrowed)?;
    for hand in &HANDS[1..] {
        let mut style = train_hand(&unipen, hand)?;
        let donors = [&print, &drawn];
        let borrowed = complete(&mut style, &donors, &wanted(&donors));
        save(&style, hand, &borrowed)?;
    }
    Ok(())
}
