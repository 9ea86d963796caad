//! Plot time of autopen's G-code against vpype's, on the simulator.
//!
//! The page: scoh's own words (the kai word sessions `scoh4` and `scoh5` of the shared
//! UNIPEN data, read with the UNIPEN reader) set on A5 at about 3 mm x-height. It is saved
//! as `page.json` and `page.svg`, converted with `autopen gcode` (the library call behind
//! the command, with `--offset 0,10` so the page lies in the bottom-left corner of the bed,
//! at the machine origin) and with vpype + vpype-gcode:
//!
//! ```text
//! pip install vpype vpype-gcode
//! vpype -c examples/bench_vpype.toml read OUT/page.svg linemerge linesort linesimplify \
//!     gwrite -p autopen OUT/vpype.gcode
//! ```
//!
//! (`examples/bench_vpype.toml` is the vpype-gcode profile: grbl-servo's pen commands,
//! dwells and feed). When `vpype` is on the `PATH` the bench runs that command itself;
//! otherwise pass the file it made with `--vpype FILE`. Both programs are streamed with
//! character counting at 115200 baud to the simulated GRBL with plotter-like limits
//! (6000 mm/min, 800 mm/s², junction deviation 0.01 mm: the grbl-servo profile), and the
//! bench prints for each: plot time (and how it splits into drawing, travel and the rest:
//! pen dwells and stops), pen lifts, drawn and travelled mm, whether the writing order is
//! kept, and the fidelity (every point of the captured drawing, sampled every 0.05 mm
//! along it, within 0.1 mm of the intended strokes, and every intended point within
//! 0.1 mm of the drawing). Finally the ratio of the two times (the target is ours ≤ 80%).
//!
//! Run: `cargo run --release --example bench_vpype [-- --out DIR] [--vpype FILE.gcode]`
//! (DIR defaults to `target/bench_vpype`).

#[path = "../tests/gcode_support/mod.rs"]
mod gcode_support;

use autopen::device::profile;
use autopen::device::sim::{Sim, SimLink};
use autopen::device::stream::{self, Flow, Outcome, StreamOptions};
use autopen::gcode::parse::parse_program;
use autopen::geom::Point;
use autopen::ink::{Ink, Page};
use autopen::machine::Machine;
use gcode_support::SegmentIndex;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Fidelity bound, mm.
const FIDELITY: f64 = 0.1;

/// Where the page's top-left corner lies on the bed (bed coordinates, mm): the A5 page in
/// the bottom-left corner of grbl-servo's 300 x 220 mm bed, as vpype-gcode's
/// `vertical_flip` places it.
const OFFSET: Point = Point { x: 0.0, y: 10.0 };

struct Plot {
    time: f64,
    pure: f64,
    draw_time: f64,
    motion_time: f64,
    lifts: u64,
    draw_mm: f64,
    travel_mm: f64,
    lines: usize,
    bytes: usize,
    max_unacked: usize,
    drawing: Vec<Vec<Point>>,
}

fn plot(m: &Machine, file: &Path) -> Plot {
    plot_at(m, file, None)
}

/// [`plot`], at `baud` instead of the profile's when given.
fn plot_at(m: &Machine, file: &Path, baud: Option<u32>) -> Plot {
    let text = std::fs::read_to_string(file).expect("read G-code");
    let prog = parse_program(&text, file).expect("parse G-code");
    let mut cfg = profile::sim_config(m);
    if let Some(b) = baud {
        cfg.baud = b;
    }
    let lines: Vec<String> = prog.iter().map(|l| l.text.clone()).collect();
    let pure = Sim::estimate(cfg.clone(), &lines).time;
    let mut sim = Sim::new(cfg);
    let opts = StreamOptions {
        flow: Flow::CharacterCounting,
        pen: profile::pen_commands(m),
        ..Default::default()
    };
    let report = {
        let mut link = SimLink::new(&mut sim);
        stream::run_job(&mut link, &prog, &opts, None, &mut stream::Quiet)
            .expect("stream")
            .1
    };
    assert_eq!(report.outcome, Outcome::Completed, "{}", file.display());
    let st = sim.stats().clone();
    assert_eq!(st.errors, 0, "{}: rejected lines", file.display());
    let drawing = sim
        .drawing()
        .strokes
        .iter()
        .map(|s| {
            s.points
                .iter()
                .map(|&p| m.machine_to_bed(p) - OFFSET)
                .collect()
        })
        .collect();
    Plot {
        time: report.plot_time,
        pure,
        draw_time: st.draw_time,
        motion_time: st.motion_time,
        lifts: st.pen_lifts,
        draw_mm: st.draw_mm,
        travel_mm: st.travel_mm,
        lines: prog.len(),
        bytes: text.len(),
        max_unacked: report.max_unacked,
        drawing,
    }
}

/// The estimate (`PlotJob::estimate`: the simulator's planner fed by the serial-line model)
/// against the plot time measured on the simulated GRBL 1.1 with the real streamer over its
/// modelled wire (bytes at the baud rate, 128-byte receive buffer, `ok` per planned line), at
/// several baud rates, and the ideal-link estimate the estimate used to be.
fn estimate_check(m: &Machine, file: &Path) {
    let text = std::fs::read_to_string(file).expect("read G-code");
    let prog = parse_program(&text, file).expect("parse G-code");
    let lines: Vec<String> = prog.iter().map(|l| l.text.clone()).collect();
    let mut ideal = profile::sim_config(m);
    ideal.baud = u32::MAX;
    ideal.latency = 0.0;
    let ideal = Sim::estimate(ideal, &lines).time;
    println!(
        "estimate against the streamed plot on the simulated GRBL 1.1 ({}):",
        file.display()
    );
    for baud in [115_200, 57_600, 38_400, 19_200] {
        let p = plot_at(m, file, Some(baud));
        println!(
            "  {baud:>6} baud: estimate {:.1} s, streamed {:.1} s: {:+.2}% (ideal-link estimate {ideal:.1} s: {:+.2}%)",
            p.pure,
            p.time,
            100.0 * (p.pure - p.time) / p.time,
            100.0 * (ideal - p.time) / p.time
        );
    }
}

/// Least time of a stop-to-stop straight move of `d` mm in direction `unit` under the
/// machine's per-axis limits and a speed cap of `cap` mm/s (GRBL's trapezoid).
fn move_time(m: &Machine, d: f64, unit: [f64; 3], cap: f64) -> f64 {
    use autopen::device::sim::planner::limit_by_axis;
    let rate = [m.motion.max_feed[0], m.motion.max_feed[1], f64::INFINITY];
    let acc = [
        m.motion.acceleration[0],
        m.motion.acceleration[1],
        f64::INFINITY,
    ];
    let v = (limit_by_axis(rate, unit) / 60.0).min(cap);
    let a = limit_by_axis(acc, unit);
    if d >= v * v / a {
        d / v + v / a
    } else {
        2.0 * (d / a).sqrt()
    }
}

/// A lower bound of the plot time of `paths` in their order, from the park point and back:
/// every travel a straight stop-to-stop rapid, every path drawn as if it were straight (at
/// the drawing feed, from rest to rest, at the acceleration along its start), and the pen
/// dwells. No G-code can plot these paths in this order faster on this machine.
fn lower_bound(m: &Machine, paths: &[Vec<Point>]) -> (f64, f64, f64) {
    let unit = |a: Point, b: Point| {
        let d = b - a;
        let l = d.norm().max(1e-12);
        [d.x / l, d.y / l, 0.0]
    };
    let to_machine = |p: Point| m.page_to_machine(OFFSET).apply(p);
    let mut pos = m.park_point();
    let (mut draw, mut travel) = (0.0, 0.0);
    for path in paths {
        let (a, b) = (to_machine(path[0]), to_machine(path[path.len() - 1]));
        travel += move_time(m, pos.dist(a), unit(pos, a), f64::INFINITY);
        let len = autopen::geom::polyline::length(path);
        let dir = unit(a, to_machine(path[1]));
        draw += move_time(m, len, dir, m.motion.draw_feed / 60.0);
        pos = b;
    }
    let park = m.park_point();
    travel += move_time(m, pos.dist(park), unit(pos, park), f64::INFINITY);
    let dwell = m.pen.up_dwell + paths.len() as f64 * (m.pen.down_dwell + m.pen.up_dwell);
    (draw, travel, dwell)
}

/// Points along a polyline every `step` mm (its vertices included).
fn densify(path: &[Point], step: f64) -> Vec<Point> {
    let mut out = Vec::new();
    for w in path.windows(2) {
        let n = (w[0].dist(w[1]) / step).ceil().max(1.0) as usize;
        for k in 0..n {
            out.push(w[0] + (w[1] - w[0]) * (k as f64 / n as f64));
        }
    }
    out.extend(path.last());
    out
}

struct Fidelity {
    /// Largest distance of a drawn point from the intended strokes, mm.
    drawn_off: f64,
    /// Drawn points further than the bound.
    drawn_over: usize,
    /// Largest distance of an intended point from the drawing, mm.
    missed: f64,
    /// Intended points further than the bound.
    missed_over: usize,
}

fn fidelity(intended: &[Vec<Point>], drawn: &[Vec<Point>]) -> Fidelity {
    let ii = SegmentIndex::new(intended, 1.0);
    let di = SegmentIndex::new(drawn, 1.0);
    let mut f = Fidelity {
        drawn_off: 0.0,
        drawn_over: 0,
        missed: 0.0,
        missed_over: 0,
    };
    for p in drawn.iter().flat_map(|s| densify(s, 0.05)) {
        let d = ii.distance(p);
        f.drawn_off = f.drawn_off.max(d);
        f.drawn_over += usize::from(d > FIDELITY);
    }
    // single-point strokes (dots) are drawn by lowering the pen without a move
    for p in intended.iter().filter(|s| s.len() >= 2).flatten() {
        let d = di.distance(*p);
        f.missed = f.missed.max(d);
        f.missed_over += usize::from(d > FIDELITY);
    }
    f
}

/// How many drawn paths do not start where the next intended strokes (in writing order)
/// start: 0 when the writing order is kept.
fn order_breaks(intended: &[Vec<Point>], drawn: &[Vec<Point>]) -> usize {
    let mut k = 0;
    let mut breaks = 0;
    for s in drawn {
        let start = s[0];
        match (k..intended.len()).find(|&j| intended[j][0].dist(start) <= FIDELITY) {
            Some(j) => k = j + 1,
            None => breaks += 1,
        }
    }
    breaks
}

/// Run vpype with `linesimplify` at `tolerance` (its default when `None`), writing `target`.
fn run_vpype(svg: &Path, tolerance: Option<&str>, target: &Path) -> bool {
    let profile = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/bench_vpype.toml");
    let mut cmd = Command::new("vpype");
    cmd.arg("-c").arg(&profile).arg("read").arg(svg);
    cmd.args(["linemerge", "linesort", "linesimplify"]);
    if let Some(t) = tolerance {
        cmd.args(["-t", t]);
    }
    cmd.args(["gwrite", "-p", "autopen"]).arg(target);
    match cmd.status() {
        Ok(s) if s.success() => true,
        Ok(s) => {
            eprintln!("bench_vpype: vpype failed ({s})");
            std::process::exit(1);
        }
        Err(_) => {
            eprintln!(
                "bench_vpype: vpype is not on the PATH. Install it (pip install vpype vpype-gcode) or run\n  \
                 vpype -c {} read {} linemerge linesort linesimplify gwrite -p autopen {}\n\
                 and pass the result with --vpype FILE",
                profile.display(),
                svg.display(),
                target.display()
            );
            false
        }
    }
}

fn print(name: &str, p: &Plot, f: &Fidelity, breaks: usize) {
    println!(
        "{name:<6} {:>8.1} s  (estimate {:.1} s; drawing {:.1} s, travel {:.1} s, dwells/stops {:.1} s)",
        p.time,
        p.pure,
        p.draw_time,
        p.motion_time - p.draw_time,
        p.time - p.motion_time
    );
    println!(
        "       {} lines, {} bytes (up to {} in flight); {} pen lifts; drawn {:.1} mm at {:.1} mm/s on average, travel {:.1} mm",
        p.lines,
        p.bytes,
        p.max_unacked,
        p.lifts,
        p.draw_mm,
        p.draw_mm / p.draw_time.max(1e-9),
        p.travel_mm
    );
    println!(
        "       writing order {}; fidelity: drawn points within {:.3} mm of the ink ({} over {FIDELITY}), ink within {:.3} mm of the drawing ({} over)",
        if breaks == 0 {
            "kept".to_string()
        } else {
            format!("not kept ({breaks} paths out of order)")
        },
        f.drawn_off,
        f.drawn_over,
        f.missed,
        f.missed_over
    );
}

fn main() -> autopen::Result<()> {
    let mut out = PathBuf::from("target/bench_vpype");
    let mut given = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = args.next().map(PathBuf::from).unwrap_or(out),
            "--vpype" => given = args.next().map(PathBuf::from),
            _ => {
                eprintln!("usage: bench_vpype [--out DIR] [--vpype FILE.gcode]");
                std::process::exit(2);
            }
        }
    }
    let Some(data) = autopen_eval::data::shared_data_dir() else {
        eprintln!("bench_vpype: the shared data folder is missing (set AUTOPEN_DATA)");
        std::process::exit(2);
    };
    std::fs::create_dir_all(&out).map_err(|e| autopen::Error::io(&out, e))?;
    let page = Page {
        width: 148.0,
        height: 210.0,
    };
    let ink: Ink = gcode_support::page_of_writer(&data, page, 2.0);
    let json = out.join("page.json");
    let svg = out.join("page.svg");
    autopen::render::save(&ink, &json, &Default::default())?;
    autopen::render::save(&ink, &svg, &Default::default())?;
    let m = Machine::load("grbl-servo")?;
    println!(
        "page: scoh's words on A5, {} strokes, {} points; machine {} (max {} mm/min, {} mm/s², junction deviation {} mm)",
        ink.strokes.len(),
        ink.point_count(),
        m.name,
        m.motion.max_feed[0],
        m.motion.acceleration[0],
        m.motion.junction_deviation
    );
    let intended: Vec<Vec<Point>> = ink.strokes.iter().map(|s| s.points.clone()).collect();
    // ours: `autopen gcode page.json -o ours.gcode --offset 0,10`, at the profile's
    // tolerance and at the fidelity bound of the comparison
    let mut ours = Vec::new();
    let mut out_paths = Vec::new();
    for (name, tol) in [("ours", None), ("ours-0.1", Some(0.099))] {
        let file = out.join(format!("{name}.gcode"));
        autopen_cli::cli::gcode::run(&autopen_cli::cli::gcode::GcodeArgs {
            input: json.clone(),
            output: file.clone(),
            machine: "grbl-servo".into(),
            offset: Some(OFFSET),
            tolerance: tol,
            arcs: false,
            no_simplify: false,
            no_fair: false,
            smooth: 0.0,
        })?;
        let p = plot(&m, &file);
        let f = fidelity(&intended, &p.drawing);
        print(name, &p, &f, order_breaks(&intended, &p.drawing));
        ours.push((name, p.time));
        out_paths.push(p.drawing);
    }
    // vpype: the given file, or vpype's default simplification and one at the fidelity bound
    let mut theirs = Vec::new();
    match given {
        Some(f) => theirs.push(("vpype", f)),
        None => {
            for (name, tol) in [("vpype", None), ("vpype-0.1", Some("0.1mm"))] {
                let file = out.join(format!("{name}.gcode"));
                if run_vpype(&svg, tol, &file) {
                    theirs.push((name, file));
                }
            }
        }
    }
    if theirs.is_empty() {
        std::process::exit(2);
    }
    let mut vpype = Vec::new();
    for (name, file) in &theirs {
        let p = plot(&m, file);
        let f = fidelity(&intended, &p.drawing);
        print(name, &p, &f, order_breaks(&intended, &p.drawing));
        vpype.push((name, p.time));
    }
    // the writing order's floor: ours' drawn paths, in order, at the machine's limits
    if let Some(first) = out_paths.first() {
        let (draw, travel, dwell) = lower_bound(&m, first);
        let floor = draw + travel + dwell;
        println!(
            "lower bound for the page in writing order: {floor:.1} s (drawing {draw:.1} s as if every path were straight, \
             travel {travel:.1} s, dwells {dwell:.1} s)"
        );
        for (vname, vtime) in &vpype {
            println!("  = {:.1}% of {vname}'s plot time", 100.0 * floor / vtime);
        }
    }
    estimate_check(&m, &out.join("ours.gcode"));
    for (name, t) in &ours {
        for (vname, vtime) in &vpype {
            println!(
                "{name} / {vname}: {t:.1} s / {vtime:.1} s = {:.1}% (target: at most 80%)",
                100.0 * t / vtime
            );
        }
    }
    Ok(())
}
