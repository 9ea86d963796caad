//! Where the word-level figure of issue 3 (a) comes from: for every kai writer, the mean
//! chamfer distance of synthesized held-out words with parts of the synthesis switched off,
//! from the pasted baseline up to the full method. Each column removes or adds one thing:
//!
//! - `pasted`: the baseline (the isolated variant's mean glyph, the mean gap);
//! - `+gap noise`, `+padding`, `+bearings`: the same glyphs placed as the synthesis places
//!   them, step by step;
//! - `in-word mean`: the variants the synthesis picks inside words, at their mean, placed
//!   like the baseline;
//! - `+variation`: Eq. 6's variation;
//! - `+spacing`: gap noise, padding and bearings;
//! - `full`: with the writer's joins (Eq. 8 and ligatures), i.e. `autopen write`;
//! - `full, no var`: the same without Eq. 6's variation and the gap noise: the mean
//!   prediction of the full method, against which the variation's cost can be read;
//! - `oracle ours` and `oracle pasted`: `full, no var` and `pasted` with every word stretched
//!   in x to the real word's width: what is left when word width is known.
//!
//! Run: `cargo run --release --example faithfulness_ablation [SEED]`.

use autopen::geom::Point;
use autopen::geom::polyline::bounds;
use autopen::ink::read::{ReadOptions, read_paths};
use autopen::style::Style;
use autopen::style::joins::PairCount;
use autopen::style::model::Origin;
use autopen::style::train::{TrainOptions, train};
use autopen_eval::{
    KAI_WRITERS, chamfer, left_align, pasted_word, pooled, real_words, split_writer,
    synthesized_word, word_figures,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Mean chamfer of the style's synthesized words (and of the baseline) against the real ones.
fn figure(style: &Style, words: &[(String, Vec<Point>)], seed: u64) -> (f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let wf = word_figures(style, words, &mut rng);
    (wf.ours_mean(), wf.baseline_mean())
}

/// Mean chamfer of the style's synthesized words and of the pasted baseline when each word
/// is first stretched in x to the width of the real one.
fn oracle_figure(style: &Style, words: &[(String, Vec<Point>)], seed: u64) -> (f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let gap = style.layout.letter_gap.mean;
    let to_width = |pts: Vec<Point>, width: f64| -> Vec<Point> {
        let w = bounds(&pts).width();
        let f = if w > 1e-9 { width / w } else { 1.0 };
        pts.into_iter().map(|p| Point::new(p.x * f, p.y)).collect()
    };
    let (mut ours, mut base, mut n) = (0.0, 0.0, 0usize);
    for (text, real) in words {
        let (shape, _) = synthesized_word(style, text, &mut rng);
        let o = left_align(&pooled(&shape.strokes));
        let b = left_align(&pooled(&pasted_word(style, text, gap)));
        if o.is_empty() || b.is_empty() {
            continue;
        }
        let width = bounds(real).width();
        ours += chamfer(&to_width(o, width), real);
        base += chamfer(&to_width(b, width), real);
        n += 1;
    }
    (ours / n.max(1) as f64, base / n.max(1) as f64)
}

fn no_joins(s: &mut Style) {
    let none = |c: &mut PairCount| c.joined = 0;
    s.cursive.pairs.values_mut().for_each(none);
    s.cursive.groups.iter_mut().for_each(none);
    none(&mut s.cursive.overall);
}
fn no_variation(s: &mut Style) {
    for v in s.chars.values_mut().flat_map(|m| m.variants.iter_mut()) {
        v.variances.iter_mut().for_each(|x| *x = 0.0);
        v.coords.clear();
    }
}
/// Keep only the variant the baseline pastes (the first isolated one).
fn isolated_only(s: &mut Style) {
    for m in s.chars.values_mut() {
        let keep = m
            .variants
            .iter()
            .position(|v| v.origin != Origin::Word)
            .unwrap_or(0);
        m.variants = vec![m.variants[keep].clone()];
    }
}
fn no_bearings(s: &mut Style) {
    s.layout.bearings.left.clear();
    s.layout.bearings.right.clear();
}
fn no_padding(s: &mut Style) {
    for v in s.chars.values_mut().flat_map(|m| m.variants.iter_mut()) {
        v.padding = 0.0;
    }
}
fn no_gap_noise(s: &mut Style) {
    s.layout.letter_gap.sd = 0.0;
}

type Change = fn(&mut Style);

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let data = autopen_eval::data::shared_data_dir()
        .ok_or("the shared data folder was not found (set AUTOPEN_DATA)")?;
    let seed: u64 = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(2015);
    let loaded = read_paths(&[data.join("unipen/data")], &ReadOptions::default())?;
    let pasted: [Change; 6] = [
        isolated_only,
        no_variation,
        no_joins,
        no_padding,
        no_bearings,
        no_gap_noise,
    ];
    let steps: Vec<(&str, Vec<Change>)> = vec![
        ("+gap noise", pasted[..5].to_vec()),
        (
            "+padding",
            pasted[..3].iter().chain(&pasted[4..5]).copied().collect(),
        ),
        ("+bearings", pasted[..3].to_vec()),
        (
            "in-word mean",
            vec![
                no_variation,
                no_joins,
                no_padding,
                no_bearings,
                no_gap_noise,
            ],
        ),
        (
            "+variation",
            vec![no_joins, no_padding, no_bearings, no_gap_noise],
        ),
        ("+spacing", vec![no_joins]),
        ("full", vec![]),
        ("full, no var", vec![no_variation, no_gap_noise]),
    ];
    print!("{:8} {:>8}", "writer", "pasted");
    for (name, _) in &steps {
        print!(" {name:>12}");
    }
    print!(" {:>12} {:>13}", "oracle ours", "oracle pasted");
    println!("   (mean chamfer, x-heights, seed {seed})");
    for w in KAI_WRITERS {
        let split = split_writer(w, &loaded.inks);
        let style = train(&split.train, &TrainOptions::default())?;
        let words = real_words(&split.held);
        let (_, base) = figure(&style, &words, seed);
        print!("{w:8} {base:8.3}");
        for (_, changes) in &steps {
            let mut s = style.clone();
            changes.iter().for_each(|c| c(&mut s));
            print!(" {:12.3}", figure(&s, &words, seed).0);
        }
        let mut mean_only = style.clone();
        no_variation(&mut mean_only);
        no_gap_noise(&mut mean_only);
        let (ours, pasted) = oracle_figure(&mean_only, &words, seed);
        print!(" {ours:12.3} {pasted:13.3}");
        println!();
    }
    Ok(())
}
