//! Faithfulness figures of `autopen write` (issue 3): per kai writer, train on the isolated
//! characters and half of the words, synthesize the other half's texts, and compare with the
//! real held-out words (chamfer distance, against a pasted-glyph baseline) and with every
//! writer's real held-out letters (writer-identity votes). Prints the tables and the time.
//! Run: `cargo run --release --example faithfulness [SEED]`.

use autopen::ink::read::{ReadOptions, read_paths};
use autopen::style::train::TrainOptions;
use autopen_eval::{KAI_WRITERS, evaluate};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let data = autopen_eval::data::shared_data_dir()
        .ok_or("the shared data folder was not found (set AUTOPEN_DATA)")?;
    let seed: u64 = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(2015);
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
    for w in KAI_WRITERS {
        let split = autopen_eval::split_writer(w, &loaded.inks);
        let style = autopen::style::train::train(&split.train, &TrainOptions::default())?;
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
