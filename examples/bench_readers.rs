//! Speed of the ink readers on the shared data, in release: `cargo run --release --example
//! bench_readers`. Prints the median of repeated reads for one kai writer's files (all
//! categories), the same writer picked from the whole UNIPEN folder by `writer`, the whole
//! UNIPEN folder, and the UJI excerpt.

use autopen::ink::read::{ReadOptions, read_paths};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// CPU time this thread has run, where Linux tells it (`/proc/thread-self/schedstat`):
/// on a loaded machine it is steadier than the wall clock.
fn cpu_time() -> Option<Duration> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = s.split_whitespace().next()?.parse().ok()?;
    Some(Duration::from_nanos(ns))
}

struct Figures {
    wall: Duration,
    /// Mean CPU time per run (the kernel counts it in ticks: only the mean over many runs
    /// is meaningful).
    cpu: Option<Duration>,
    inks: usize,
}

fn median(mut f: impl FnMut() -> usize, runs: usize) -> Figures {
    let mut walls = Vec::with_capacity(runs);
    let mut inks = 0;
    let c0 = cpu_time();
    for _ in 0..runs {
        let t = Instant::now();
        inks = f();
        walls.push(t.elapsed());
    }
    let cpu = c0.zip(cpu_time()).map(|(a, b)| (b - a) / runs as u32);
    walls.sort();
    Figures {
        wall: walls[runs / 2],
        cpu,
        inks,
    }
}

fn show(what: &str, f: Figures) {
    let cpu = f.cpu.map_or_else(
        || "n/a".to_string(),
        |c| format!("{:.2} ms", c.as_secs_f64() * 1e3),
    );
    println!(
        "{what:<48} median wall {:>7.2} ms, mean cpu {cpu:>9} ({} inks)",
        f.wall.as_secs_f64() * 1e3,
        f.inks
    );
}

fn files_of(dir: &std::path::Path, writer: &str, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            files_of(&p, writer, out);
        } else if p
            .file_stem()
            .and_then(|s| s.to_str())
            .is_some_and(|s| s.trim_end_matches(|c: char| c.is_ascii_digit()) == writer)
        {
            out.push(p);
        }
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let data =
        autopen_eval::data::shared_data_dir().ok_or("shared data not found (set AUTOPEN_DATA)")?;
    let unipen = data.join("unipen");
    let mut scoh = Vec::new();
    files_of(&unipen.join("data"), "scoh", &mut scoh);
    scoh.sort();
    let all = ReadOptions::default();
    let f = median(|| read_paths(&scoh, &all).map_or(0, |l| l.inks.len()), 51);
    show(
        &format!("kai writer scoh, its {} files listed:", scoh.len()),
        f,
    );
    let only = ReadOptions {
        writer: Some("scoh".into()),
        ..ReadOptions::default()
    };
    let root = [unipen.clone()];
    let f = median(|| read_paths(&root, &only).map_or(0, |l| l.inks.len()), 51);
    show("kai writer scoh, picked from the unipen folder:", f);
    let f = median(|| read_paths(&root, &all).map_or(0, |l| l.inks.len()), 21);
    show("whole unipen folder (200 files, 4.5 MB):", f);
    let uji = [data.join("ujipen/ujipenchars2-excerpt.txt")];
    let f = median(|| read_paths(&uji, &all).map_or(0, |l| l.inks.len()), 101);
    show("UJI excerpt (6 records):", f);
    Ok(())
}
