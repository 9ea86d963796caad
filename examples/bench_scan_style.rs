//! Issue 5's last figure: for every kai writer with isolated characters and words, a style
//! trained from scanned sample sheets (the writer's training ink written onto a form,
//! scanned at 300 dpi with a 0.5 mm pen, blur, noise, rotation, perspective and uneven
//! light, then read back by the sheet reader) against the style trained from the same
//! tablet ink; both write the held-out words (every odd word of the writer) and are scored
//! by the chamfer distance to the real words. Prints, per writer, the mean chamfer of both
//! styles, the ratio scan/tablet (target at most 1.25) and both pasted baselines.
//! Run: `cargo run --release --example bench_scan_style [SEED] [WRITER...]`.

use autopen::ink::read::{ReadOptions, read_paths};
use autopen::style::model::Origin;
use autopen_eval::KAI_WRITERS;
use autopen_eval::roundtrip::{RoundTripOptions, compare_writer};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let Some(data) = autopen_eval::data::shared_data_dir() else {
        println!("the shared handwriting data is missing; set AUTOPEN_DATA");
        return Ok(());
    };
    let mut args = std::env::args().skip(1);
    let seed: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(2015);
    let chosen: Vec<String> = args.collect();
    let writers: Vec<&str> = if chosen.is_empty() {
        KAI_WRITERS[..8].to_vec()
    } else {
        chosen.iter().map(String::as_str).collect()
    };
    let t0 = Instant::now();
    let loaded = read_paths(&[data.join("unipen/data")], &ReadOptions::default())?;
    println!(
        "read the shared ink in {:.2} s (seed {seed})",
        t0.elapsed().as_secs_f64()
    );
    println!(
        "{:<8} {:>5} {:>5} {:>9} {:>9} | {:>8} {:>8} {:>6} | {:>8} {:>8} | {:>5} {:>6}",
        "writer",
        "pages",
        "held",
        "boxes",
        "words",
        "tablet",
        "scan",
        "ratio",
        "base tab",
        "base scn",
        "warn",
        "time s"
    );
    let opts = RoundTripOptions {
        score_rounds: std::env::var("AUTOPEN_ROUNDS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(1),
        ..RoundTripOptions::default()
    };
    let mut ratios = Vec::new();
    for w in writers {
        let t = Instant::now();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let c = compare_writer(&loaded.inks, w, &opts, &mut rng)?;
        let ratio = c.ratio();
        ratios.push(ratio);
        println!(
            "{:<8} {:>5} {:>5} {:>4}/{:<4} {:>4}/{:<4} | {:>8.3} {:>8.3} {:>6.3} | {:>8.3} {:>8.3} | {:>5} {:>6.1}{}",
            c.writer,
            c.pages,
            c.scan.ours.len(),
            c.boxes.1,
            c.boxes.0,
            c.words.1,
            c.words.0,
            c.tablet.ours_mean(),
            c.scan.ours_mean(),
            ratio,
            c.tablet.baseline_mean(),
            c.scan.baseline_mean(),
            c.warnings.len(),
            t.elapsed().as_secs_f64(),
            if ratio <= 1.25 { "" } else { "  ABOVE 1.25" }
        );
        let r = &c.reading;
        println!(
            "    words read: {} words, {} letters; cut overlap {:.2}, width read/true {:.2}; joins true {}, read {}, both {}; pieces per letter true {:.2}, read {:.2}; started where written {:.2}; ink precision {:.2}, recall {:.2}",
            r.words,
            r.letters,
            r.cut_overlap,
            r.width_ratio,
            r.true_joins,
            r.read_joins,
            r.both_joins,
            r.pieces.0,
            r.pieces.1,
            r.same_start,
            r.ink_precision,
            r.ink_recall
        );
        if std::env::var_os("AUTOPEN_HYBRID").is_some() {
            let split = autopen_eval::split_writer(w, &loaded.inks);
            let held = autopen_eval::real_words(&split.held);
            let (t, sc) = (&c.tablet_style, &c.scan_style);
            let mut variants: Vec<(&str, autopen::style::Style)> = Vec::new();
            let mut v = sc.clone();
            v.layout = t.layout.clone();
            variants.push(("layout", v));
            let mut v = sc.clone();
            v.cursive = t.cursive.clone();
            variants.push(("cursive", v));
            let mut v = sc.clone();
            v.joins = t.joins.clone();
            variants.push(("joins", v));
            // Join samples name the variants of the letter models they were learned with;
            // once the models are swapped or pruned those numbers mean other forms, so the
            // joins keep their trajectories but forget their forms (and their β).
            let forget_forms = |v: &mut autopen::style::Style| {
                for s in v.joins.values_mut().flatten() {
                    s.variant = usize::MAX;
                    s.next_variant = None;
                }
            };
            let mut v = sc.clone();
            v.chars = t.chars.clone();
            forget_forms(&mut v);
            variants.push(("chars", v));
            let mut v = t.clone();
            v.chars = sc.chars.clone();
            forget_forms(&mut v);
            variants.push(("tab+scanchars", v));
            // In-word letters written from the isolated (box) variants instead of the ones
            // cut from the words, where a letter has both.
            let boxes_only = |st: &autopen::style::Style| {
                let mut v = st.clone();
                for m in v.chars.values_mut() {
                    if m.variants.iter().any(|x| x.origin != Origin::Word) {
                        m.variants.retain(|x| x.origin != Origin::Word);
                    }
                }
                forget_forms(&mut v);
                v
            };
            variants.push(("scan boxes-only", boxes_only(sc)));
            variants.push(("tablet boxes-only", boxes_only(t)));
            let mut line = String::from("    scan style with the tablet's:");
            for (name, st) in &variants {
                let mut m = 0.0;
                for r in 0..4u64 {
                    let f = autopen_eval::word_figures(
                        st,
                        &held,
                        &mut ChaCha8Rng::seed_from_u64(100 + r),
                    );
                    m += f.ours_mean() / 4.0;
                }
                line += &format!(" {name} {:.3}", m / c.tablet.ours_mean());
            }
            println!("{line}");
        }
        if std::env::var_os("AUTOPEN_VERBOSE").is_some() {
            for w in &c.warnings {
                println!("    {w}");
            }
            println!(
                "    timing: train {:.2} s, render {:.2} s, read {:.2} s, score {:.2} s; {} words shrunk",
                c.timing[0], c.timing[1], c.timing[2], c.timing[3], c.shrunk_words
            );
        }
    }
    let worst = ratios.iter().cloned().fold(0.0, f64::max);
    println!(
        "worst ratio {worst:.3} (target at most 1.25); total {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
