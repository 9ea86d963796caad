//! Bench of the G-code emitter on a page of real handwriting (A5, kai words at ~3 mm
//! x-height from the shared UNIPEN data): program size (lines, bytes), drawing moves and
//! emit time (median of repeated runs) faired for speed (the default), without
//! simplification, with simplification, and with arc fitting, at two tolerances; then the
//! fairing time of one long path of 2,000, 20,000 and 300,000 segments (`--long N`: that size
//! only, without the page, to measure its peak memory with `/usr/bin/time -v`). Run with `cargo run --release --example bench_gcode`.

#[path = "../tests/gcode_support/mod.rs"]
mod gcode_support;

use autopen::gcode::emit::{EmitOptions, emit};
use autopen::ink::Page;
use autopen::machine::Machine;
use std::time::Instant;

fn main() -> autopen::Result<()> {
    if std::env::args().any(|a| a == "--long") {
        return long_paths(&Machine::load("grbl-servo")?);
    }
    let Some(data) = autopen_eval::data::shared_data_dir() else {
        eprintln!("bench_gcode: the shared data folder is missing (set AUTOPEN_DATA)");
        std::process::exit(2);
    };
    let page = Page {
        width: 148.0,
        height: 210.0,
    };
    let ink = gcode_support::page_of_handwriting(&data, page, 2.0);
    let machine = Machine::load("grbl-servo")?;
    println!(
        "page: A5, {} strokes, {} points, machine {}",
        ink.strokes.len(),
        ink.point_count(),
        machine.name
    );
    println!(
        "{:<28} {:>7} {:>8} {:>9} {:>6} {:>6} {:>10}",
        "setting", "lines", "bytes", "segments", "arcs", "lifts", "emit ms"
    );
    // (name, simplify, arcs, smoothing share, tolerance, fair)
    let configs = [
        ("fair (default) tol 0.05", true, false, 0.0, 0.05, true),
        ("fair tol 0.1", true, false, 0.0, 0.1, true),
        ("raw (no simplification)", false, false, 0.0, 0.05, false),
        ("simplify tol 0.05", true, false, 0.0, 0.05, false),
        ("simplify+arcs tol 0.05", true, true, 0.0, 0.05, false),
        ("smooth+simplify tol 0.05", true, false, 0.5, 0.05, false),
        ("smooth+arcs tol 0.05", true, true, 0.5, 0.05, false),
        ("simplify tol 0.1", true, false, 0.0, 0.1, false),
        ("simplify+arcs tol 0.1", true, true, 0.0, 0.1, false),
        ("smooth+arcs tol 0.1", true, true, 0.5, 0.1, false),
    ];
    for (name, simplify, arcs, smooth, tol, fair) in configs {
        let opts = EmitOptions {
            tolerance: Some(tol),
            simplify,
            arcs,
            smooth,
            fair,
            ..Default::default()
        };
        let mut times = Vec::new();
        let mut prog = emit(&ink, &machine, &opts)?;
        for _ in 0..15 {
            let t = Instant::now();
            prog = emit(&ink, &machine, &opts)?;
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        times.sort_by(f64::total_cmp);
        let s = &prog.stats;
        println!(
            "{:<28} {:>7} {:>8} {:>9} {:>6} {:>6} {:>10.2}",
            name,
            s.lines,
            s.bytes,
            s.segments,
            s.arcs,
            s.pen_lifts,
            times[times.len() / 2]
        );
    }
    long_paths(&machine)?;
    Ok(())
}

/// Fairing time of one long path of 2,000 / 20,000 / 300,000 segments between
/// pseudo-random points of the work area (the shape of a hostile SVG: every segment long,
/// so a dense fairing would sample kilometres), median of a few runs. Peak memory is the
/// process's: run the example under `/usr/bin/time -v` with `--long N` to see one size.
fn long_paths(machine: &Machine) -> autopen::Result<()> {
    let only: Option<usize> = std::env::args()
        .skip_while(|a| a != "--long")
        .nth(1)
        .and_then(|v| v.parse().ok());
    println!(
        "{:<28} {:>9} {:>10}",
        "long path (fair, default)", "segments", "emit ms"
    );
    for n in [2_000usize, 20_000, 300_000] {
        if only.is_some_and(|o| o != n) {
            continue;
        }
        let mut seed: u64 = 7;
        let mut next = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let pts: Vec<autopen::geom::Point> = (0..=n)
            .map(|_| autopen::geom::Point::new(10.0 + 280.0 * next(), 10.0 + 200.0 * next()))
            .collect();
        let mut ink = autopen::ink::Ink::new();
        ink.strokes.push(autopen::ink::Stroke::new(pts));
        let runs = if n > 100_000 { 3 } else { 5 };
        let mut times = Vec::new();
        for _ in 0..runs {
            let t = Instant::now();
            emit(&ink, machine, &EmitOptions::default())?;
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        times.sort_by(f64::total_cmp);
        println!("{:<28} {:>9} {:>10.1}", "", n, times[times.len() / 2]);
    }
    Ok(())
}
