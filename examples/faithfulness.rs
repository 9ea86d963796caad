//! Faithfulness figures of `autopen write` (issue 3): per kai writer, train on the isolated
//! characters and half of the words, synthesize the other half's texts, and compare with the
//! real held-out words (chamfer distance, against a pasted-glyph baseline) and with every
//! writer's real held-out letters (writer-identity votes); and the realism of every shared
//! writer with words (kai, ART, Princeton, Imperial College). Prints the tables and the
//! time.
//! Run: `cargo run --release --example faithfulness [SEED] [--instance-weight W]` (W: the
//! realism table's trained styles keep W of their instances' shapes instead of
//! [`autopen::style::IMITATE_INSTANCE_WEIGHT`], to compare settings).

use autopen::align::{AlignOptions, align_inks};
use autopen::ink::read::{ReadOptions, read_paths};
use autopen::style::train::TrainOptions;
use autopen_eval::{KAI_WRITERS, evaluate};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// Shared writers with words besides the kai ones, in the realism table.
const OTHER_WRITERS: [&str; 4] = ["writer08", "writer01", "ostrowski", "0"];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let data = autopen_eval::data::shared_data_dir()
        .ok_or("the shared data folder was not found (set AUTOPEN_DATA)")?;
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seed: u64 = args
        .first()
        .filter(|a| !a.starts_with("--"))
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(2015);
    let weight: Option<f64> = args
        .iter()
        .position(|a| a == "--instance-weight")
        .and_then(|i| args.get(i + 1))
        .map(|w| w.parse())
        .transpose()?;
    let t0 = Instant::now();
    let loaded = read_paths(&[data.join("unipen/data")], &ReadOptions::default())?;
    let read = t0.elapsed().as_secs_f64();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let report = evaluate(
        &loaded.inks,
        &KAI_WRITERS,
        &TrainOptions::default(),
        &mut rng,
    )?;
    print!("{report}");
    println!();
    println!(
        "(c) realism: 5-fold cross-validated ROC AUC of a logistic regression telling synthesized in-word letters from the writer's held-out real ones (0.5: cannot tell); floor: the writer's training letters against the same held-out ones"
    );
    println!("{}", autopen_eval::realism::TABLE_HEADER);
    let t1 = Instant::now();
    // The other shared writers with words: the ART and Princeton writers wrote lines (cut
    // into letters by their data or the transcript aligner), ostrowski words labelled
    // only by their text; aligned as `autopen train` aligns them.
    let mut aligned: Vec<_> = loaded
        .inks
        .iter()
        .filter(|i| {
            i.writer
                .as_deref()
                .is_some_and(|w| OTHER_WRITERS.contains(&w))
        })
        .cloned()
        .collect();
    align_inks(&mut aligned, &AlignOptions::default());
    let writers = KAI_WRITERS
        .iter()
        .map(|w| (*w, &loaded.inks))
        .chain(OTHER_WRITERS.iter().map(|w| (*w, &aligned)));
    for (w, inks) in writers {
        let split = autopen_eval::split_writer(w, inks);
        if split.held_words == 0 {
            continue;
        }
        let mut style = autopen::style::train::train(&split.train, &TrainOptions::default())?;
        if weight.is_some() {
            style.instance_weight = weight;
        }
        println!(
            "{}",
            autopen_eval::realism::writer_realism(&split, &style, &mut rng)?
        );
    }
    println!("realism {:.2} s", t1.elapsed().as_secs_f64());
    println!(
        "read {:.2} s; whole evaluation with reading {:.2} s (seed {seed})",
        read,
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
