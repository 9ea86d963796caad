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

const AGA: [&str; 9] = [
    "amywldrp", "crlmtchl", "dawnmrsh", "drdvlllb", "elsbthey", "jamesmor", "lzbthwht", "nikkshmn",
    "shrncrtr",
];

/// The ink with only the lines `keep` chooses (by their number).
fn with_lines(inks: &[Ink], keep: impl Fn(usize) -> bool) -> Vec<Ink> {
    inks.iter()
        .map(|i| {
            let mut i = i.clone();
            let lines = std::mem::take(&mut i.lines);
            i.lines = lines
                .into_iter()
                .enumerate()
                .filter(|(k, _)| keep(*k))
                .map(|x| x.1)
                .collect();
            i
        })
        .collect()
}

/// Align whatever lines the inks have and train; the style and the seconds it took.
fn train(mut inks: Vec<Ink>) -> autopen::Result<(autopen::style::Style, f64)> {
    let t = Instant::now();
    align_inks(&mut inks, &AlignOptions::default());
    let style = autopen::style::train::train(&inks, &Default::default())?;
    Ok((style, t.elapsed().as_secs_f64()))
}

/// Characters modelled from at least three instances.
fn well_modelled(s: &autopen::style::Style) -> usize {
    s.chars.values().filter(|m| m.count() >= 3).count()
}

/// What the lines add to each AT&T writer's grid (issue 18).
fn lines_add(data: &Path) -> autopen::Result<()> {
    println!(
        "\nAT&T writers: grid only / grid + even lines; word space and line angle learned from the even lines vs measured on the odd ones; time to align and train grid + all lines"
    );
    for w in AGA {
        let file = data.join(format!("unipen/data/2/aga/{w}.dat"));
        let lines_file = data.join(format!("unipen/data/8/aga/{w}.dat"));
        let inks = read_paths(&[file, lines_file], &ReadOptions::default())?.inks;
        let (grid, _) = train(with_lines(&inks, |_| false))?;
        let (half, _) = train(with_lines(&inks, |k| k % 2 == 0))?;
        let (held, _) = train(with_lines(&inks, |k| k % 2 == 1))?;
        let (_, secs) = train(inks.clone())?;
        let lines = inks.iter().map(|i| i.lines.len()).sum::<usize>();
        let (lh, lk) = (&half.layout, &held.layout);
        println!(
            "{w:<9} {lines} lines  ≥3 instances: {} -> {} chars  word space {:.2} vs {:.2} x-heights  line angle {:.2}° vs {:.2}°  {:.2} s",
            well_modelled(&grid),
            well_modelled(&half),
            lh.word_space.mean,
            lk.word_space.mean,
            lh.line_angle_deg.mean,
            lk.line_angle_deg.mean,
            secs
        );
    }
    Ok(())
}

fn main() -> autopen::Result<()> {
    let Some(data) = autopen::data::shared_data_dir() else {
        println!("the shared handwriting data is missing; set AUTOPEN_DATA");
        return Ok(());
    };
    let art = read(&data, "writer08")?;
    for (unit, name) in [
        (Unit::Words, "writer08 words"),
        (Unit::Lines, "writer08 lines"),
    ] {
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
    lines_add(&data)
}
