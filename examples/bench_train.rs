//! Benchmark: time to train one writer's style from all of its files (release build).
//! Reads the writer's UNIPEN files, aligns the lines and words labelled only by their text
//! (as `autopen train` does) and trains, several times, and prints the medians. Writers
//! whose files are not named after them (`ostrowski`'s imp*.dat, Princeton `0`'s 000.*.dat)
//! are read from the whole UNIPEN folder.
//! Run: `cargo run --release --example bench_train [WRITER] [RUNS]`.

use autopen::align::{AlignOptions, align_inks};
use autopen::ink::read::{ReadOptions, read_paths};
use autopen::style::train::{TrainOptions, train};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let data = autopen_eval::data::shared_data_dir()
        .ok_or("the shared data folder was not found (set AUTOPEN_DATA)")?;
    let writer = std::env::args().nth(1).unwrap_or_else(|| "scoh".into());
    let runs: usize = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(9);
    // The writer's own files (the file name stem starts with the writer id).
    let files: Vec<std::path::PathBuf> = walk(&data.join("unipen/data"))
        .into_iter()
        .filter(|p| {
            p.file_stem().and_then(|s| s.to_str()).is_some_and(|s| {
                s.strip_prefix(writer.as_str())
                    .is_some_and(|rest| rest.chars().all(|c| c.is_ascii_digit()))
            })
        })
        .collect();
    let files = if files.is_empty() {
        vec![data.join("unipen/data")]
    } else {
        files
    };
    let opts = ReadOptions {
        writer: Some(writer.clone()),
        ..Default::default()
    };
    let mut read_times = Vec::new();
    let mut align_times = Vec::new();
    let mut train_times = Vec::new();
    let mut total = Vec::new();
    for _ in 0..runs {
        let t0 = Instant::now();
        let mut loaded = read_paths(&files, &opts)?;
        let t1 = Instant::now();
        align_inks(&mut loaded.inks, &AlignOptions::default());
        let ta = Instant::now();
        let style = train(&loaded.inks, &TrainOptions::default())?;
        let t2 = Instant::now();
        std::hint::black_box(style);
        read_times.push((t1 - t0).as_secs_f64());
        align_times.push((ta - t1).as_secs_f64());
        train_times.push((t2 - ta).as_secs_f64());
        total.push((t2 - t0).as_secs_f64());
    }
    let med = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "writer {writer}: {} files; median over {runs} runs: read {:.1} ms, align {:.1} ms, train {:.1} ms, total {:.1} ms (target < 2000 ms; paper: 360 s)",
        files.len(),
        1e3 * med(read_times),
        1e3 * med(align_times),
        1e3 * med(train_times),
        1e3 * med(total)
    );
    Ok(())
}

fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "dat") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}
