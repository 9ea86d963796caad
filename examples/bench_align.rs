//! How well transcript alignment finds the letters of tablet ink (issue 18): the shared
//! data whose letters were segmented by hand (ART writer08's words and lines, the kai
//! writers' words) is stripped to its transcript, aligned, and compared with the true
//! segments, per writer. Run with `cargo run --release --example bench_align`.

use autopen::align::eval::{Scores, Unit, compare, strip};
use autopen::align::{AlignOptions, align_inks};
use autopen::ink::Ink;
use autopen::ink::read::{ReadOptions, read_paths};
use std::path::Path;
use std::time::Instant;

const KAI: [&str; 10] = [
    "hykim", "jhjung", "jhkim", "ktum", "scoh", "yklyu", "ykryu", "yslee", "jspark", "kclee",
];

fn read(data: &Path, writer: &str) -> autopen::Result<Vec<Ink>> {
    let opts = ReadOptions {
        writer: Some(writer.into()),
        ..ReadOptions::default()
    };
    Ok(read_paths(&[data.join("unipen/data")], &opts)?.inks)
}

/// Align the stripped inks (every word kept, to measure all of them) and compare.
fn measure(inks: &[Ink], unit: Unit) -> (Scores, f64) {
    let mut stripped: Vec<Ink> = inks.iter().map(|i| strip(i, unit)).collect();
    let opts = AlignOptions::default();
    let t = Instant::now();
    align_inks(&mut stripped, &opts);
    let secs = t.elapsed().as_secs_f64();
    let mut all = Scores::default();
    for (truth, found) in inks.iter().zip(&stripped) {
        all.add(&compare(truth, found, unit, 0.2));
    }
    (all, secs)
}

fn print(name: &str, s: &Scores, secs: f64) {
    println!(
        "{name:<18} strokes right {:5.1}% ({}/{})  boundaries {:5.1}% ({}/{})  precision {:.3} recall {:.3}  kept {}/{} words  {:.2} s",
        100.0 * s.stroke_accuracy(),
        s.strokes_right,
        s.strokes,
        100.0 * s.boundary_accuracy(),
        s.boundaries_right,
        s.boundaries,
        s.precision(),
        s.recall(),
        s.kept,
        s.words,
        secs
    );
}

fn main() -> autopen::Result<()> {
    let Some(data) = autopen::data::shared_data_dir() else {
        println!("the shared handwriting data is missing; set AUTOPEN_DATA");
        return Ok(());
    };
    let art = read(&data, "writer08")?;
    for (unit, name) in [(Unit::Words, "writer08 words"), (Unit::Lines, "writer08 lines")] {
        let (s, t) = measure(&art, unit);
        print(name, &s, t);
    }
    let mut total = Scores::default();
    for w in KAI {
        let inks = read(&data, w)?;
        let (s, t) = measure(&inks, Unit::Words);
        print(w, &s, t);
        total.add(&s);
    }
    print("kai (all)", &total, 0.0);
    Ok(())
}
