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
use autopen::style::builtin::HANDS;
use autopen::style::drawn::DrawnGlyphs;
use autopen::style::model::{ModelOptions, Variant};
use autopen::style::train::{TrainOptions, train};
use autopen_eval::legibility::required_chars;
use std::path::Path;

/// Train a hand on its writer's ink, as `autopen train` does: lines and words labelled
/// only by their text are cut into letters first (`ostrowski`'s words).
fn train_hand(
    unipen: &Path,
    name: &str,
    writer: &str,
) -> Result<Style, Box<dyn std::error::Error>> {
    let mut ink = read_paths(
        &[unipen.to_path_buf()],
        &ReadOptions {
            writer: Some(writer.into()),
            ..Default::default()
        },
    )?;
    let report = align_inks(&mut ink.inks, &AlignOptions::default());
    if report.labelled_words + report.lines > 0 {
        println!(
            "{name}: aligned {} lines ({} of {} words kept) and {} labelled words ({} kept)",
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
            name: Some(name.into()),
            ..Default::default()
        },
    )?;
    // A built-in hand reads well rather than imitating its writer to the last accident:
    // the legible instance weight (see `Style::instance_weight`).
    style.instance_weight = None;
    Ok(style)
}

/// A joined built-in hand's letters stand apart, at least this far (x-heights) between
/// the boxes of joined letters (the writer's mean when wider): jhkim joins at 0.21 ± 0.21,
/// and his letters run into each other and read as others (`a` as `o`, `n` as `m`).
/// Measured with bench_legibility (see the README's *How legible*).
const LEGIBLE_JOIN_GAP: f64 = 0.35;
/// The same between unjoined letters of a joined hand (jhkim: 0.19 ± 0.21).
const LEGIBLE_LETTER_GAP: f64 = 0.3;
/// The largest deviation of either gap: the writer's varies by as much as its mean, so
/// that one pair in six touches.
const LEGIBLE_GAP_SD: f64 = 0.1;
/// How much of its length an i or j dot keeps: jhkim dots with a tick two thirds of an
/// x-height long, which reads as an accent (`ì`) or is lost.
const DOT_SCALE: f64 = 0.3;

/// Whether a hand joins most of its letters (what [`legible`] is for).
fn joined(style: &Style) -> bool {
    2 * style.training.joined_pairs > style.training.adjacent_pairs
}

/// The share of the writer's variation (the standard deviation of Eq. 6's δ) a joined
/// built-in hand keeps: jhkim's letters vary as much as his tablet's jitter.
const VARIATION_SCALE: f64 = 0.5;

/// Make a joined built-in hand read well while staying its writer's: letters spaced
/// apart ([`LEGIBLE_JOIN_GAP`], [`LEGIBLE_LETTER_GAP`]), varying less
/// ([`VARIATION_SCALE`]), dots drawn as dots ([`compact_dots`]) and the writer's dotless
/// `i` (a mis-cut or a forgotten dot) written only where a join asks for that form. Its
/// letter shapes, joins and slant stay his.
fn legible(style: &mut Style) {
    for v in style.chars.values_mut().flat_map(|m| m.variants.iter_mut()) {
        for lambda in &mut v.variances {
            *lambda *= VARIATION_SCALE * VARIATION_SCALE;
        }
    }
    let l = &mut style.layout;
    for (gap, floor) in [
        (&mut l.join_gap, LEGIBLE_JOIN_GAP),
        (&mut l.letter_gap, LEGIBLE_LETTER_GAP),
    ] {
        gap.mean = gap.mean.max(floor);
        gap.sd = gap.sd.min(LEGIBLE_GAP_SD);
    }
    for c in ["i", "j"] {
        let Some(m) = style.chars.get_mut(c) else {
            continue;
        };
        let dotted = m.variants.iter().any(|v| v.ctrl_counts.len() > 1);
        for v in &mut m.variants {
            compact_dots(v);
            if dotted && v.ctrl_counts.len() == 1 {
                // Below `MIN_VARIANT_COUNT`: chosen only when nothing else suits.
                v.count = v.count.min(1);
            }
        }
    }
}

/// Shrink a variant's dot (a last component wholly above 0.8 x-height: the body of an i or
/// j reaches the x-height, jhkim's j dot sits just above it) about its centre
/// to [`DOT_SCALE`] of its size, in its mean shape and its modes alike; false when the
/// variant has no dot.
fn compact_dots(v: &mut Variant) -> bool {
    let Some(last) = v.ctrl_counts.len().checked_sub(1).filter(|&c| c > 0) else {
        return false;
    };
    let range = v.component_range(last);
    let mean = v.mean_control_points();
    let dot = &mean[range.clone()];
    if dot.iter().any(|p| p.y > -0.8) {
        return false;
    }
    let n = dot.len() as f64;
    let (cx, cy) = (
        dot.iter().map(|p| p.x).sum::<f64>() / n,
        dot.iter().map(|p| p.y).sum::<f64>() / n,
    );
    for i in range {
        let (p, r) = (mean[i], v.reference[i]);
        v.mean[2 * i] = cx + DOT_SCALE * (p.x - cx) - r.x;
        v.mean[2 * i + 1] = cy + DOT_SCALE * (p.y - cy) - r.y;
        for mode in &mut v.modes {
            mode[2 * i] *= DOT_SCALE;
            mode[2 * i + 1] *= DOT_SCALE;
        }
    }
    true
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

fn save(style: &Style, file: &str, borrowed: &[char]) -> Result<(), Box<dyn std::error::Error>> {
    let out = Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
    style.save(&out)?;
    let missing: String = required_chars()
        .into_iter()
        .filter(|c| !style.has(*c))
        .collect();
    println!(
        "{}: writer {}, {} characters, borrowed {:?}{}; wrote {file}",
        style.name,
        style.writer,
        style.chars.len(),
        borrowed.iter().collect::<String>(),
        if missing.is_empty() {
            String::new()
        } else {
            format!(", MISSING {missing:?}")
        }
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
    let mut print = train_hand(&unipen, print_hand.name, print_hand.writer)?;
    let borrowed = complete(&mut print, &[&drawn], &wanted(&[&drawn]));
    // `--writer W --out FILE`: one trial hand from any writer, as a built-in is built.
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |k: &str| {
        args.iter()
            .position(|a| a == k)
            .and_then(|i| args.get(i + 1))
    };
    if let (Some(w), Some(out)) = (arg("--writer"), arg("--out")) {
        let mut style = train_hand(&unipen, w, w)?;
        if joined(&style) && !args.iter().any(|a| a == "--as-trained") {
            legible(&mut style);
        }
        let donors = [&print, &drawn];
        let borrowed = complete(&mut style, &donors, &wanted(&donors));
        println!(
            "{w}: {} of {} adjacent pairs joined",
            style.training.joined_pairs, style.training.adjacent_pairs
        );
        return save(&style, out, &borrowed);
    }
    save(&print, print_hand.file, &borrowed)?;
    for hand in &HANDS[1..] {
        let mut style = train_hand(&unipen, hand.name, hand.writer)?;
        if joined(&style) {
            legible(&mut style);
        }
        let donors = [&print, &drawn];
        let borrowed = complete(&mut style, &donors, &wanted(&donors));
        save(&style, hand.file, &borrowed)?;
    }
    Ok(())
}
