//! Streaming benchmark on the simulator at 115200 baud: a full page of real handwriting
//! (UNIPEN text lines stacked on the grbl-servo bed) streamed with character counting and
//! with send-wait; prints the simulated plot time of each, their ratio to the pure motion
//! time (the planner fed without any link), and the `--dry-run` estimate against the
//! simulator. Then the cost of streaming in real time: the same G-code on the same
//! simulated GRBL served on a pseudo-terminal at a fixed speed-up
//! (`AUTOPEN_BENCH_SPEEDUP`, default 8), plotted by our streamer as `autopen plot` does
//! (journal, status polls), by our streamer without a journal, and by a minimal
//! character-counting sender written here, in turn (`AUTOPEN_BENCH_RUNS` each, default
//! 3); prints each one's plot time on the host's clock and the simulator's own motion
//! span (first motion to last, which no sender's end-of-job polling blurs), our waits
//! for the journal, and the medians' ratios (target: ours within 1 %). Run with
//! `cargo run --release --example bench_stream [-- OUT.gcode]`.

use autopen::device::link::{LineReader, Link};
use autopen::device::port::SerialLink;
use autopen::device::profile;
use autopen::device::sim::pty::PtySim;
use autopen::device::sim::{Sim, SimLink};
use autopen::device::stream::{self, Flow, Outcome, StreamOptions};
use autopen::gcode::parse::parse_program;
use autopen::geom::{Affine, Point};
use autopen::ink::Ink;
use autopen::machine::Machine;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn page(data: &Path, width: f64, height: f64) -> Ink {
    let mut files: Vec<PathBuf> = Vec::new();
    for sub in ["art", "ceb", "bbd/dsfr"] {
        let dir = data.join("unipen/data/8").join(sub);
        if let Ok(rd) = std::fs::read_dir(&dir) {
            let mut v: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
            v.sort();
            files.extend(
                v.into_iter()
                    .filter(|p| p.extension().is_some_and(|e| e == "dat")),
            );
        }
    }
    let mut lines: Vec<Ink> = Vec::new();
    for f in files {
        if let Ok(r) = autopen::ink::unipen::read_file(&f, &Default::default()) {
            // one ink per text line (the tablet files overlay their lines)
            for ink in r.inks {
                let parts: Vec<Ink> = if ink.lines.is_empty() {
                    vec![ink]
                } else {
                    ink.lines
                        .iter()
                        .map(|span| {
                            let mut l = Ink::new();
                            l.strokes = ink
                                .pieces(&span.ranges)
                                .into_iter()
                                .filter(|p| p.len() >= 2)
                                .map(|p| autopen::ink::Stroke::new(p.to_vec()))
                                .collect();
                            l
                        })
                        .collect()
                };
                lines.extend(parts.into_iter().filter(|i| {
                    let b = i.bounds();
                    !b.is_empty() && b.width() <= width && b.height() < 25.0
                }));
            }
        }
    }
    assert!(
        !lines.is_empty(),
        "no text lines found under {}",
        data.display()
    );
    let mut out = Ink::new();
    let mut y = 0.0;
    let mut k = 0;
    while y < height - 20.0 {
        let mut l = lines[k % lines.len()].clone();
        k += 1;
        let b = l.bounds();
        l.transform(&Affine::translate(Point::new(-b.min.x, y - b.min.y)));
        y += b.height() + 4.0;
        if y > height {
            break;
        }
        out.strokes.extend(l.strokes);
    }
    out
}

/// Stream `prog` on a simulator; with `journal` (the G-code file and its text) the job
/// journal is kept as `autopen plot` keeps it, so its cost shows in the wall time.
fn stream_time(
    m: &Machine,
    prog: &[autopen::gcode::parse::ProgramLine],
    flow: Flow,
    journal: Option<(&Path, &str)>,
) -> (f64, usize, f64) {
    let mut sim = Sim::new(profile::sim_config(m));
    let opts = StreamOptions {
        flow,
        pen: profile::pen_commands(m),
        ..Default::default()
    };
    let wall = Instant::now();
    let mut link = SimLink::new(&mut sim);
    let r = stream::run_job(&mut link, prog, &opts, journal, &mut stream::Quiet)
        .expect("stream")
        .1;
    assert_eq!(r.outcome, Outcome::Completed);
    (r.plot_time, r.max_unacked, wall.elapsed().as_secs_f64())
}

/// The simulator's own plot time: virtual seconds from its first motion to its last, so
/// that how soon a sender notices the end (its status polls) does not count.
fn motion_span(sim: &Sim) -> f64 {
    let st = sim.stats();
    st.last_motion_end - st.first_motion_start.unwrap_or(0.0)
}

/// Our streamer on a simulator served on a pseudo-terminal at `speedup`, with the
/// journal beside `gcode` as `autopen plot` keeps it (or none, without `text`): plot
/// seconds on the host's clock (from the first line sent to Idle seen, scaled to the
/// simulator's) and the simulator's motion span.
fn ours_on_pty(
    m: &Machine,
    prog: &[autopen::gcode::parse::ProgramLine],
    gcode: &Path,
    text: Option<&str>,
    speedup: f64,
) -> (f64, f64) {
    let _ = std::fs::remove_file(autopen::device::journal::path_for(gcode));
    let pty = PtySim::spawn(Sim::new(profile::sim_config(m)), speedup).expect("pty");
    let opts = StreamOptions {
        pen: profile::pen_commands(m),
        banner_timeout: 1.0,
        ..Default::default()
    };
    let r = {
        let mut link = SerialLink::open(pty.path(), m.baud).expect("open pty");
        let journal = text.map(|t| (gcode, t));
        stream::run_job(&mut link, prog, &opts, journal, &mut stream::Quiet)
            .expect("stream")
            .1
    };
    let sim = pty.stop().expect("simulator");
    assert_eq!(r.outcome, Outcome::Completed);
    if text.is_some() {
        let (n, t) = r.journal_waits;
        println!("    (ours: {n} waits for the journal, {t:.3} s of wall time)");
    }
    (r.plot_time * speedup, motion_span(&sim))
}

/// A minimal character-counting sender, as simple GRBL senders are: wait for the banner,
/// keep at most `rx` bytes unacknowledged, read `ok`s, and at the end poll `?` (every
/// 0.2 s, as ours does) until Idle. Plot seconds from the first line to Idle (scaled to
/// the simulator's clock) and the simulator's motion span.
fn plain_on_pty(m: &Machine, lines: &[String], rx: usize, speedup: f64) -> (f64, f64) {
    let pty = PtySim::spawn(Sim::new(profile::sim_config(m)), speedup).expect("pty");
    let t = {
        let mut link = SerialLink::open(pty.path(), m.baud).expect("open pty");
        let mut reader = LineReader::new();
        let banner_by = link.now() + 1.0;
        while let Some(l) = reader.read_until(&mut link, banner_by).expect("read") {
            if l.starts_with("Grbl") {
                break;
            }
        }
        let t0 = link.now();
        let mut inflight = std::collections::VecDeque::new();
        let mut used = 0;
        let next_ok = |link: &mut SerialLink, reader: &mut LineReader| loop {
            let l = reader
                .read_line(link, std::time::Duration::from_secs(30))
                .expect("read")
                .expect("an answer");
            if l == "ok" || l.starts_with("error:") {
                return;
            }
        };
        for l in lines {
            let len = l.len() + 1;
            while !inflight.is_empty() && used + len > rx {
                next_ok(&mut link, &mut reader);
                used -= inflight.pop_front().unwrap_or(0);
            }
            link.write(format!("{l}\n").as_bytes()).expect("write");
            inflight.push_back(len);
            used += len;
        }
        while inflight.pop_front().is_some() {
            next_ok(&mut link, &mut reader);
        }
        loop {
            link.write(b"?").expect("write");
            let by = link.now() + 0.2;
            let mut idle = false;
            while let Some(l) = reader.read_until(&mut link, by).expect("read") {
                idle |= l.starts_with("<Idle");
            }
            if idle {
                break;
            }
        }
        link.now() - t0
    };
    let sim = pty.stop().expect("simulator");
    (t * speedup, motion_span(&sim))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let Some(data) = autopen_eval::data::shared_data_dir() else {
        eprintln!("bench_stream: the shared data folder is missing (set AUTOPEN_DATA)");
        std::process::exit(1);
    };
    let m = Machine::load("grbl-servo").expect("grbl-servo profile");
    let ink = page(&data, 280.0, 200.0);
    let opts = autopen::gcode::EmitOptions {
        offset: Point::new(10.0, 10.0),
        ..Default::default()
    };
    let program = autopen::gcode::emit(&ink, &m, &opts).expect("emit");
    let text = program.to_string();
    if let Some(out) = std::env::args().nth(1) {
        std::fs::write(&out, &text).expect("write G-code");
        println!("wrote {out}");
    }
    let prog = parse_program(&text, Path::new("page.gcode")).expect("parse");
    println!(
        "page: {} strokes, {} points; program: {}",
        ink.strokes.len(),
        ink.point_count(),
        program.stats
    );
    let lines: Vec<String> = prog.iter().map(|l| l.text.clone()).collect();
    let mut est_wall = Vec::new();
    let mut est = None;
    for _ in 0..3 {
        let t = Instant::now();
        est = Some(Sim::estimate(profile::sim_config(&m), &lines));
        est_wall.push(t.elapsed().as_secs_f64());
    }
    let est = est.expect("estimate");
    let pure = est.time;
    println!(
        "pure motion time (dry-run estimate): {pure:.1} s  [computed in {:.3} s median]",
        median(est_wall)
    );
    let mut cc_wall = Vec::new();
    let mut cc = (0.0, 0, 0.0);
    for _ in 0..3 {
        cc = stream_time(&m, &prog, Flow::CharacterCounting, None);
        cc_wall.push(cc.2);
    }
    let (sw_t, sw_max, sw_wall) = stream_time(&m, &prog, Flow::SendWait, None);
    // the same stream keeping the job journal (written durably, as `autopen plot` does)
    let dir = tempfile::tempdir().expect("temporary folder");
    let gpath = dir.path().join("page.gcode");
    std::fs::write(&gpath, &text).expect("write G-code");
    let mut jr_wall = Vec::new();
    let mut jr = (0.0, 0, 0.0);
    for _ in 0..3 {
        jr = stream_time(
            &m,
            &prog,
            Flow::CharacterCounting,
            Some((gpath.as_path(), text.as_str())),
        );
        jr_wall.push(jr.2);
    }
    println!(
        "character counting: {:.1} s simulated, {:.4}x pure motion, max {} bytes in flight  [simulated in {:.3} s wall, median of 3]",
        cc.0,
        cc.0 / pure,
        cc.1,
        median(cc_wall.clone())
    );
    println!(
        "send-wait:          {:.1} s simulated, {:.4}x pure motion, max {} bytes in flight  [simulated in {:.3} s wall]",
        sw_t,
        sw_t / pure,
        sw_max,
        sw_wall
    );
    println!(
        "with the journal:   {:.1} s simulated, {:.4}x pure motion  [simulated in {:.3} s wall, median of 3]",
        jr.0,
        jr.0 / pure,
        median(jr_wall.clone())
    );
    // on a device the journal's writes take wall time from a plot that lasts its
    // simulated time: their share of it is what journaling could slow streaming by
    let cost = (median(jr_wall) - median(cc_wall)).max(0.0);
    println!(
        "journal cost: {:.3} s for the job, {:.3}% of its plot time",
        cost,
        100.0 * cost / jr.0
    );
    pty_comparison(&m, &prog, &gpath, &text);
    let dev = (pure - cc.0).abs() / cc.0;
    println!(
        "dry-run estimate vs simulator (character counting): {:.2}% apart (target: within 5%)",
        dev * 100.0
    );
    println!(
        "character counting within 2% of pure motion: {}",
        if cc.0 / pure <= 1.02 { "yes" } else { "NO" }
    );
}

/// Ours (with and without the journal) against the plain sender on the
/// pseudo-terminal, in turn, `AUTOPEN_BENCH_RUNS` runs each (default 3): medians of the
/// host's plot time and of the simulator's motion span, and their ratios.
fn pty_comparison(
    m: &Machine,
    prog: &[autopen::gcode::parse::ProgramLine],
    gpath: &Path,
    text: &str,
) {
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    let speedup = env("AUTOPEN_BENCH_SPEEDUP")
        .filter(|s| *s > 0.0)
        .unwrap_or(8.0);
    let runs = env("AUTOPEN_BENCH_RUNS").map_or(3, |n| n.clamp(1.0, 25.0) as usize);
    let lines: Vec<String> = prog.iter().map(|l| l.text.clone()).collect();
    let (mut ours, mut bare, mut plain) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..runs {
        plain.push(plain_on_pty(m, &lines, 128, speedup));
        ours.push(ours_on_pty(m, prog, gpath, Some(text), speedup));
        bare.push(ours_on_pty(m, prog, gpath, None, speedup));
    }
    let host = |v: &[(f64, f64)]| median(v.iter().map(|r| r.0).collect());
    let span = |v: &[(f64, f64)]| median(v.iter().map(|r| r.1).collect());
    let all = |v: &[(f64, f64)]| {
        v.iter()
            .map(|r| format!("{:.2}/{:.2}", r.0, r.1))
            .collect::<Vec<_>>()
    };
    println!("pty at {speedup}x, {runs} runs each (host plot time / simulator motion span, s):");
    println!("  plain character-counting sender: {:?}", all(&plain));
    println!("  ours with the journal:           {:?}", all(&ours));
    println!("  ours without a journal:          {:?}", all(&bare));
    for (name, v) in [
        ("ours (journal, status polls)", &ours),
        ("ours without a journal", &bare),
    ] {
        println!(
            "  {name}: host {:.2} s vs plain {:.2} s = {:.4} ({:+.2}%); motion span {:.2} s vs {:.2} s = {:.4} ({:+.2}%; target within 1%)",
            host(v),
            host(&plain),
            host(v) / host(&plain),
            100.0 * (host(v) / host(&plain) - 1.0),
            span(v),
            span(&plain),
            span(v) / span(&plain),
            100.0 * (span(v) / span(&plain) - 1.0)
        );
    }
}
