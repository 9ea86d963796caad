//! Streaming benchmark on the simulator at 115200 baud: a full page of real handwriting
//! (UNIPEN text lines stacked on the grbl-servo bed) streamed with character counting and
//! with send-wait; prints the simulated plot time of each, their ratio to the pure motion
//! time (the planner fed without any link), and the `--dry-run` estimate against the
//! simulator. Run with `cargo run --release --example bench_stream [-- OUT.gcode]`.

use autopen::device::profile;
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
