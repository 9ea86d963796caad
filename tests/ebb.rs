//! The EBB backend (AxiDraw, NextDraw) end to end against the simulated EiBotBoard: a card
//! written by the `autopen` binary in a built-in hand, for the `axidraw-v3` profile, is
//! read back from its G-code into pen paths, planned, and streamed — in virtual time
//! through [`EbbSimLink`], and in real time over a pseudo-terminal with the serial port
//! code a real board uses. The board follows the command reference: what it logs is
//! checked against the reference's ranges, and what it would have done wrong silently
//! (stalls, bent lines, moves too short to stream, moving before the pen settled) must
//! not happen.

use autopen::device::DeviceError;
use autopen::device::ebb::EbbError;
use autopen::device::ebb::driver::{Board, EbbJob, Outcome, PauseReason, Start};
use autopen::device::ebb::link::EbbSimLink;
use autopen::device::ebb::moves::TICK;
use autopen::device::ebb::plan::distance_to_segment;
use autopen::device::ebb::protocol::Version;
use autopen::device::ebb::pty::EbbPty;
use autopen::device::ebb::sim::{EbbSim, EbbSimConfig};
use autopen::device::port::SerialLink;
use autopen::device::stream::Quiet;
use autopen::geom::Point;
use autopen::job::{JobSettings, PlotJob};
use autopen::machine::Machine;
use std::path::{Path, PathBuf};
use std::process::Command;

const CARD: &str = "Dear Ada,\nthank you for the lovely letter!\nWith love, Grace (3:30?)";

/// Write the card for `machine` into `dir` with the binary; its G-code file.
fn write_card(dir: &Path, machine: &str, text: &str) -> PathBuf {
    let out = dir.join("card.gcode");
    let o = Command::new(env!("CARGO_BIN_EXE_autopen"))
        .arg("write")
        .arg(text)
        .args(["--style", "print", "--seed", "7", "--paper", "a6-landscape"])
        .args(["--machine", machine, "-o"])
        .arg(&out)
        .output()
        .expect("the autopen binary runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

fn axidraw() -> Machine {
    Machine::load("axidraw-v3").expect("built-in profile")
}

/// The card's pen paths, read back from its G-code.
fn card_paths(file: &Path, m: &Machine) -> Vec<Vec<Point>> {
    let job = PlotJob::load(file, m, &JobSettings::default()).expect("the card plans");
    job.pen_paths().expect("the card plays")
}

fn board(m: &Machine) -> EbbSim {
    EbbSim::new(EbbSimConfig::for_machine(
        m.ebb.as_ref().expect("an EBB profile"),
        Version(3, 0, 2),
    ))
}

/// Every input point lies within a step (1/80 mm on the AxiDraw) of what was drawn (in one
/// piece or, after a pause or a disconnect, in two), and every drawn point within 1.25
/// steps of its input path: the board steps a motor when its accumulator passes a whole
/// step, so between two steps each motor lags its ideal position by up to a step, on top
/// of the half step of rounding each move's end (measured on the card: 1.16 steps at worst).
fn assert_drawn_within_a_step(sim: &EbbSim, paths: &[Vec<Point>], resolution: f64) {
    let step = resolution;
    let drawn_step = 1.25 * resolution;
    let mut worst_drawn: f64 = 0.0;
    let drawn: Vec<Vec<Point>> = sim
        .drawing()
        .strokes
        .into_iter()
        .map(|s| s.points)
        .collect();
    let near = |p: Point, line: &[Point]| {
        line.windows(2)
            .map(|w| distance_to_segment(p, w[0], w[1]))
            .fold(f64::MAX, f64::min)
    };
    let inputs: Vec<&Vec<Point>> = paths.iter().filter(|p| p.len() >= 2).collect();
    let mut worst: f64 = 0.0;
    for (k, d) in drawn.iter().enumerate() {
        let best = inputs
            .iter()
            .map(|p| d.iter().map(|&q| near(q, p)).fold(0.0, f64::max))
            .fold(f64::MAX, f64::min);
        assert!(
            best <= drawn_step,
            "drawn stroke {k} strays {best:.4} mm from every input path"
        );
        worst_drawn = worst_drawn.max(best);
    }
    // an input path may be drawn in pieces (a pause or a disconnect splits a stroke)
    let boxes: Vec<(Point, Point)> = drawn
        .iter()
        .map(|d| {
            d.iter().fold((d[0], d[0]), |(lo, hi), q| {
                (
                    Point::new(lo.x.min(q.x), lo.y.min(q.y)),
                    Point::new(hi.x.max(q.x), hi.y.max(q.y)),
                )
            })
        })
        .collect();
    for (k, p) in inputs.iter().enumerate() {
        let best = p
            .iter()
            .map(|&q| {
                drawn
                    .iter()
                    .zip(&boxes)
                    .filter(|(d, (lo, hi))| {
                        d.len() >= 2
                            && q.x >= lo.x - step
                            && q.x <= hi.x + step
                            && q.y >= lo.y - step
                            && q.y <= hi.y + step
                    })
                    .map(|(d, _)| near(q, d))
                    .fold(f64::MAX, f64::min)
            })
            .fold(0.0, f64::max);
        assert!(best <= step, "input path {k} is drawn {best:.4} mm off");
        worst = worst.max(best);
    }
    println!(
        "input within {worst:.4} mm of the drawing ({:.2} steps), drawing within \
         {worst_drawn:.4} mm of the input ({:.2} steps)",
        worst / resolution,
        worst_drawn / resolution
    );
}

/// The command log against the reference: the board answered no command with an error,
/// every LM lasts the profile's shortest move, and the final position is the sum of the
/// moves (no drift) — the origin, where the job parks.
fn assert_stream_follows_the_reference(sim: &EbbSim, min_move: f64) {
    assert!(
        sim.violations().is_empty(),
        "{:#?}",
        &sim.violations()[..sim.violations().len().min(5)]
    );
    let mut sum = [0i64; 2];
    let mut moves = 0;
    for line in sim.log() {
        let f: Vec<&str> = line.split(',').collect();
        if f[0] != "LM" {
            continue;
        }
        moves += 1;
        let n: Vec<i64> = f[1..].iter().map(|v| v.parse().expect("integer")).collect();
        assert_eq!(n.len(), 7, "{line}");
        for k in 0..2 {
            let (rate, steps, accel) = (n[3 * k], n[3 * k + 1], n[3 * k + 2]);
            assert!((0..1 << 31).contains(&rate), "{line}: rate");
            if steps != 0 {
                // the move's time from the quadratic the reference gives
                let s = steps.unsigned_abs() as f64 * 2_147_483_648.0;
                let (r, a) = (rate as f64, accel as f64);
                let t = if a.abs() < 1e-9 {
                    s / r
                } else {
                    ((r * r + 2.0 * a * s).max(0.0).sqrt() - r) / a
                };
                assert!(
                    t * TICK >= min_move - 2.0 * TICK,
                    "{line}: {:.2} ms",
                    t * TICK * 1e3
                );
            }
            sum[k] += steps;
        }
    }
    assert!(moves > 100, "only {moves} moves");
    assert_eq!(
        sum,
        sim.position(),
        "the board is not where the sum of the moves says"
    );
    assert_eq!(sim.position(), [0, 0], "the job parks at the origin");
    assert!(sim.pen_up());
}

#[test]
fn identification_checks_the_firmware_and_refuses_what_is_not_an_ebb() {
    let m = axidraw();
    let ebb = m.ebb.clone().expect("EBB profile");
    let mut sim = board(&m);
    let mut link = EbbSimLink::new(&mut sim);
    let b = Board::connect(&mut link, &ebb).expect("a 3.0.2 board connects");
    assert_eq!(b.firmware, Version(3, 0, 2));
    let mut old = EbbSim::new(EbbSimConfig::for_machine(&ebb, Version(2, 5, 3)));
    let mut link = EbbSimLink::new(&mut old);
    let e = Board::connect(&mut link, &ebb)
        .err()
        .expect("2.5.3 has no LM");
    assert!(
        matches!(e, DeviceError::Ebb(EbbError::Firmware { .. })),
        "{e}"
    );
    assert!(e.to_string().contains("2.5.3 is older than 2.7.0"), "{e}");
    // a GRBL controller answers V with an error, not a version
    let mut grbl = autopen::device::sim::Sim::new(autopen::device::sim::SimConfig::default());
    let mut link = autopen::device::sim::SimLink::new(&mut grbl);
    let e = Board::connect(&mut link, &ebb)
        .err()
        .expect("GRBL is not an EBB");
    assert!(e.to_string().contains("not an EiBotBoard"), "{e}");
}

#[test]
fn a_card_plots_to_the_end_as_the_reference_allows_and_matches_its_paths() {
    let dir = tempfile::tempdir().unwrap();
    let m = axidraw();
    let file = write_card(dir.path(), "axidraw-v3", CARD);
    let paths = card_paths(&file, &m);
    assert!(paths.len() > 20, "{} paths", paths.len());
    let job = EbbJob::new(paths.clone(), &m, Some(&file)).unwrap();
    let estimate = job.estimate();
    let mut sim = board(&m);
    let report = {
        let mut link = EbbSimLink::new(&mut sim);
        job.run(&mut link, Start::Fresh, &mut Quiet).unwrap()
    };
    assert_eq!(report.outcome, Outcome::Completed);
    assert_eq!(report.sent, report.total);
    let ebb = m.ebb.as_ref().unwrap();
    assert_stream_follows_the_reference(&sim, ebb.min_move);
    assert_drawn_within_a_step(&sim, &paths, 1.0 / ebb.steps_per_mm);
    // the estimate against the board's own time from its moves, and against the job's
    let err = (estimate.time - sim.last_motion_end()).abs() / sim.last_motion_end();
    println!(
        "card: estimate {:.2} s, board motion {:.2} s, job {:.2} s, {} commands",
        estimate.time,
        sim.motion_time(),
        report.plot_time,
        report.total
    );
    assert!(
        err < 0.02,
        "estimate {:.2} s vs simulated {:.2} s",
        estimate.time,
        sim.last_motion_end()
    );
    let idle = sim.last_motion_end() - sim.motion_time();
    assert!(
        idle < 0.01 * sim.last_motion_end(),
        "the queue ran dry for {idle:.2} s"
    );
    let j = std::fs::read_to_string(autopen::device::journal::path_for(&file)).unwrap();
    assert!(j.contains("\"complete\": true"), "{j}");
}

/// Plot the card, interrupted by `interrupt`, then resume it on the same board; the
/// drawing must be the uninterrupted one (nothing skipped, nothing drawn twice beyond a
/// pen dot where it stopped).
fn interrupted_then_resumed(button_after: Option<u64>, cut_at: Option<f64>) -> (Outcome, EbbSim) {
    let dir = tempfile::tempdir().unwrap();
    let m = axidraw();
    let file = write_card(dir.path(), "axidraw-v3", CARD);
    let paths = card_paths(&file, &m);
    let job = EbbJob::new(paths.clone(), &m, Some(&file)).unwrap();
    let mut cfg = EbbSimConfig::for_machine(m.ebb.as_ref().unwrap(), Version(3, 0, 2));
    cfg.button_after = button_after;
    let mut sim = EbbSim::new(cfg);
    let first = {
        let mut link = EbbSimLink::new(&mut sim);
        if let Some(t) = cut_at {
            link = link.disconnect_at(t);
        }
        job.run(&mut link, Start::Fresh, &mut Quiet).unwrap()
    };
    assert!(first.sent < first.total / 2 + first.total / 4, "{first:?}");
    // the board finishes what it received; the carriage stays where it stopped
    sim.advance_to(sim.now() + 5.0, false);
    assert!(sim.idle());
    let again = {
        let mut link = EbbSimLink::new(&mut sim);
        job.run(&mut link, Start::Resume, &mut Quiet).unwrap()
    };
    assert_eq!(again.outcome, Outcome::Completed, "{again:?}");
    assert!(
        again
            .resumed_at
            .is_some_and(|k| k > 0 && k <= first.sent + 1),
        "{again:?} after {first:?}"
    );
    let ebb = m.ebb.as_ref().unwrap();
    assert_stream_follows_the_reference(&sim, ebb.min_move);
    assert_drawn_within_a_step(&sim, &paths, 1.0 / ebb.steps_per_mm);
    // nothing drawn twice: the drawn length is the uninterrupted one's
    let mut whole = board(&m);
    {
        let mut link = EbbSimLink::new(&mut whole);
        let job = EbbJob::new(paths, &m, None).unwrap();
        job.run(&mut link, Start::Fresh, &mut Quiet).unwrap();
    }
    let len = |s: &EbbSim| -> f64 {
        s.drawing()
            .strokes
            .iter()
            .map(|k| autopen::geom::polyline::length(&k.points))
            .sum()
    };
    assert!(
        (len(&sim) - len(&whole)).abs() < 0.05,
        "{} vs {} mm",
        len(&sim),
        len(&whole)
    );
    (first.outcome, sim)
}

#[test]
fn the_button_pauses_with_the_pen_up_and_resume_finishes_on_the_same_paper() {
    let (outcome, _) = interrupted_then_resumed(Some(300), None);
    assert_eq!(outcome, Outcome::Paused(PauseReason::Button));
}

#[test]
fn a_disconnect_mid_stroke_resumes_where_the_board_stopped() {
    let (outcome, _) = interrupted_then_resumed(None, Some(20.0));
    assert_eq!(outcome, Outcome::Disconnected);
}

#[test]
fn resume_refuses_a_board_that_lost_its_position() {
    let dir = tempfile::tempdir().unwrap();
    let m = axidraw();
    let file = write_card(dir.path(), "axidraw-v3", "Ada");
    let job = EbbJob::new(card_paths(&file, &m), &m, Some(&file)).unwrap();
    let mut sim = board(&m);
    {
        let mut link = EbbSimLink::new(&mut sim).disconnect_at(1.5);
        let r = job.run(&mut link, Start::Fresh, &mut Quiet).unwrap();
        assert_eq!(r.outcome, Outcome::Disconnected);
    }
    // switched off and on: a fresh board at 0,0
    let mut fresh = board(&m);
    let mut link = EbbSimLink::new(&mut fresh);
    let e = job.run(&mut link, Start::Resume, &mut Quiet).unwrap_err();
    assert!(
        e.to_string().contains("where this job never stopped"),
        "{e}"
    );
}

#[test]
fn over_a_pty_a_short_job_plots_pauses_on_the_button_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let m = axidraw();
    let file = write_card(dir.path(), "axidraw-v3", "Ada and Grace");
    let paths = card_paths(&file, &m);
    let job = EbbJob::new(paths.clone(), &m, Some(&file)).unwrap();
    let mut cfg = EbbSimConfig::for_machine(m.ebb.as_ref().unwrap(), Version(2, 8, 1));
    cfg.button_after = Some(60);
    let pty = EbbPty::spawn(EbbSim::new(cfg), 4.0).unwrap();
    let first = {
        let mut link = SerialLink::open(pty.path(), 9600).unwrap();
        job.run(&mut link, Start::Fresh, &mut Quiet).unwrap()
    };
    assert_eq!(first.outcome, Outcome::Paused(PauseReason::Button));
    assert_eq!(first.firmware, Version(2, 8, 1));
    let again = {
        let mut link = SerialLink::open(pty.path(), 9600).unwrap();
        job.run(&mut link, Start::Resume, &mut Quiet).unwrap()
    };
    assert_eq!(again.outcome, Outcome::Completed);
    let sim = pty.sim();
    let sim = sim.lock().unwrap();
    let ebb = m.ebb.as_ref().unwrap();
    // firmware 2.8: directions in the signs of the rates, steps positive
    assert!(sim.log().iter().filter(|l| l.starts_with("LM")).all(|l| {
        let f: Vec<i64> = l.split(',').skip(1).map(|v| v.parse().unwrap()).collect();
        f[1] >= 0 && f[4] >= 0
    }));
    assert!(sim.violations().is_empty(), "{:?}", sim.violations());
    assert_eq!(sim.position(), [0, 0]);
    assert_drawn_within_a_step(&sim, &paths, 1.0 / ebb.steps_per_mm);
}

#[test]
fn the_cli_lists_the_profiles_and_estimates_and_simulates_an_ebb_plot() {
    let bin = env!("CARGO_BIN_EXE_autopen");
    let o = Command::new(bin)
        .args(["machine", "list"])
        .output()
        .unwrap();
    let list = String::from_utf8_lossy(&o.stdout);
    for name in ["axidraw-v3", "axidraw-se-a3", "nextdraw-8511", "grbl-servo"] {
        assert!(list.contains(name), "{list}");
    }
    assert!(
        list.lines().any(|l| l.starts_with("axidraw-se-a3")
            && l.contains("EBB")
            && l.contains("430 x 297")),
        "{list}"
    );
    let o = Command::new(bin)
        .args(["machine", "show", "nextdraw-8511"])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&o.stdout).contains("[ebb]"));
    let dir = tempfile::tempdir().unwrap();
    let file = write_card(dir.path(), "axidraw-v3", CARD);
    let o = Command::new(bin)
        .arg("plot")
        .arg(&file)
        .args(["--machine", "axidraw-v3", "--dry-run"])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && out.contains("EBB commands") && out.contains("estimated plot time"),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let svg = dir.path().join("drawn.svg");
    let o = Command::new(bin)
        .arg("plot")
        .arg(&file)
        .args(["--machine", "axidraw-v3", "--sim", "--capture"])
        .arg(&svg)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && out.contains("plotted"),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        String::from_utf8_lossy(&o.stderr).is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(svg.is_file());
}

#[test]
fn a_profile_with_impossible_ebb_settings_is_refused_with_its_key() {
    let text = Machine::builtin_text("axidraw-v3").unwrap();
    let file = Path::new("my-axidraw.toml");
    for (from, to, key) in [
        (
            "microstepping = 16",
            "microstepping = 3",
            "ebb.microstepping",
        ),
        ("travel_speed = 200.0", "travel_speed = 400.0", "25000"),
        ("min_move = 0.008", "min_move = 0.0001", "ebb.min_move"),
        (
            "min_firmware = \"2.7.0\"",
            "min_firmware = \"new\"",
            "ebb.min_firmware",
        ),
        ("servo_max = 27831", "servo_max = 70000", "ebb.servo_max"),
    ] {
        assert!(text.contains(from), "{from}");
        let e = Machine::from_toml(&text.replace(from, to), file)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(key) && e.contains("my-axidraw.toml"),
            "{to}: {e}"
        );
    }
    let e = Machine::from_toml(
        &text.replace("cornering = 0.127", "cornering = 0.127\nspeed = 3"),
        file,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("speed"), "{e}");
}

/// A board whose motion engine stops taking moves from its queue (it answers, `QG` says
/// the FIFO is full) is reported stalled within 5 s of the end of its last move, in
/// virtual time and over a pseudo-terminal; once it runs again (it finishes what it
/// held), `--resume` finishes the card on the same paper, drawing nothing twice.
#[test]
fn a_stalled_board_is_reported_within_5_s_and_the_job_resumes_once_it_runs() {
    let dir = tempfile::tempdir().unwrap();
    let m = axidraw();
    let ebb = m.ebb.clone().unwrap();
    let file = write_card(dir.path(), "axidraw-v3", "Ada and Grace");
    let paths = card_paths(&file, &m);
    let whole_mm = {
        let mut whole = board(&m);
        let mut link = EbbSimLink::new(&mut whole);
        EbbJob::new(paths.clone(), &m, None)
            .unwrap()
            .run(&mut link, Start::Fresh, &mut Quiet)
            .unwrap();
        drawn_mm(&whole)
    };
    // in virtual time
    let job = EbbJob::new(paths.clone(), &m, Some(&file)).unwrap();
    let mut cfg = EbbSimConfig::for_machine(&ebb, Version(3, 0, 2));
    cfg.freeze_after = Some(80);
    let mut sim = EbbSim::new(cfg.clone());
    let e = {
        let mut link = EbbSimLink::new(&mut sim);
        job.run(&mut link, Start::Fresh, &mut Quiet).unwrap_err()
    };
    let took = sim.now() - sim.last_motion_end();
    eprintln!("virtual: after {took:.2} s: {e}");
    assert!(matches!(e, DeviceError::Stalled { .. }), "{e}");
    assert!(took < 5.0, "reported {took:.2} s after the last move");
    assert!(e.to_string().contains("motion queue full"), "{e}");
    sim.thaw();
    sim.advance_to(sim.now() + 5.0, false);
    let again = {
        let mut link = EbbSimLink::new(&mut sim);
        job.run(&mut link, Start::Resume, &mut Quiet).unwrap()
    };
    assert_eq!(again.outcome, Outcome::Completed, "{again:?}");
    assert_stream_follows_the_reference(&sim, ebb.min_move);
    assert_drawn_within_a_step(&sim, &paths, 1.0 / ebb.steps_per_mm);
    assert!((drawn_mm(&sim) - whole_mm).abs() < 0.05, "drawn twice");
    // over a pseudo-terminal, in (scaled) real time
    let _ = std::fs::remove_file(autopen::device::journal::path_for(&file));
    let speedup = 4.0;
    let pty = EbbPty::spawn(EbbSim::new(cfg), speedup).unwrap();
    let start = std::time::Instant::now();
    let e = {
        let mut link = SerialLink::open(pty.path(), 9600).unwrap();
        job.run(&mut link, Start::Fresh, &mut Quiet).unwrap_err()
    };
    let wall = start.elapsed().as_secs_f64();
    let board = pty.sim();
    let last = board.lock().unwrap().last_motion_end() / speedup;
    eprintln!("pty: after {:.2} s: {e}", wall - last);
    assert!(matches!(e, DeviceError::Stalled { .. }), "{e}");
    assert!(
        wall - last < 5.0,
        "reported {:.2} s after the last move",
        wall - last
    );
    board.lock().unwrap().thaw();
    std::thread::sleep(std::time::Duration::from_secs(2));
    let again = {
        let mut link = SerialLink::open(pty.path(), 9600).unwrap();
        job.run(&mut link, Start::Resume, &mut Quiet).unwrap()
    };
    assert_eq!(again.outcome, Outcome::Completed, "{again:?}");
    let b = board.lock().unwrap();
    assert!(b.violations().is_empty(), "{:?}", b.violations());
    assert!((drawn_mm(&b) - whole_mm).abs() < 0.05, "drawn twice");
}

/// Pen-down length a board drew, mm.
fn drawn_mm(s: &EbbSim) -> f64 {
    s.drawing()
        .strokes
        .iter()
        .map(|k| autopen::geom::polyline::length(&k.points))
        .sum()
}
