//! Fault injection: a misbehaving controller (noise, a garbled `ok`, an overlong line,
//! silence, NaN positions, an alarm, a rejected line, a reset) is reported promptly, on
//! the simulator in virtual time and over a real pseudo-terminal with `autopen plot` as a
//! child process; and the sender killed (SIGKILL) at seeded random moments, then resumed
//! with `--resume`, draws exactly what an uninterrupted run draws.

mod common;
mod gcode_support;

use autopen::device::journal::{Journal, path_for};
use autopen::device::profile;
use autopen::device::sim::pty::PtySim;
use autopen::device::sim::{Faults, Sim, SimLink};
use autopen::device::stream::{self, Outcome, StreamOptions};
use autopen::geom::Point;
use autopen::ink::Ink;
use autopen::machine::Machine;
use common::plot;
use gcode_support::SegmentIndex;
use rand::{RngExt, SeedableRng};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The simulator's speed-up over the wall clock on the pseudo-terminal.
const SPEEDUP: f64 = 8.0;

/// How many times the sender is killed in one job: 8 in the suite; set
/// `AUTOPEN_TEST_KILLS` for more (the 20: `AUTOPEN_TEST_KILLS=20`; the simulator
/// then runs slower, so that the job outlasts the kills).
fn kills_wanted() -> usize {
    std::env::var("AUTOPEN_TEST_KILLS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(8)
        .clamp(1, 100)
}

/// A G-code job of real handwriting for grbl-servo (see [`common::handwriting_job`]).
fn job(test: &str, dir: &Path, strokes: usize) -> Option<(Machine, PathBuf, String)> {
    common::handwriting_job(test, dir, strokes, "job.gcode")
}

fn length(ink: &Ink) -> f64 {
    ink.strokes
        .iter()
        .map(|s| autopen::geom::polyline::length(&s.points))
        .sum()
}

/// Length of `a` (sampled every 0.02 mm) farther than `tol` from `b`, mm.
fn uncovered(a: &Ink, b: &Ink, tol: f64) -> f64 {
    let lines: Vec<Vec<Point>> = b.strokes.iter().map(|s| s.points.clone()).collect();
    let idx = SegmentIndex::new(&lines, 1.0);
    let mut out = 0.0;
    for s in &a.strokes {
        for w in s.points.windows(2) {
            let n = (w[0].dist(w[1]) / 0.02).ceil().max(1.0) as usize;
            let step = w[0].dist(w[1]) / n as f64;
            for k in 0..n {
                let p = w[0].lerp(w[1], (k as f64 + 0.5) / n as f64);
                if idx.distance(p) > tol {
                    out += step;
                }
            }
        }
    }
    out
}

/// The job streamed on `sim` in virtual time: its outcome or error, and the virtual
/// seconds from the injected fault to the end of the run.
fn run_virtual(sim: &mut Sim, text: &str, path: &Path) -> (Result<Outcome, String>, f64) {
    let prog = autopen::gcode::parse::parse_program(text, path).unwrap();
    let m = Machine::load("grbl-servo").unwrap();
    let opts = StreamOptions {
        pen: profile::pen_commands(&m),
        journal: Some(path_for(path)),
        ..Default::default()
    };
    let r = {
        let mut link = SimLink::new(sim);
        stream::run_job(
            &mut link,
            &prog,
            &opts,
            Some((path, text)),
            &mut stream::Quiet,
        )
    };
    let took = sim.now() - sim.fault_time().unwrap_or(f64::NAN);
    (r.map(|(_, r)| r.outcome).map_err(|e| e.to_string()), took)
}

/// Every fault, injected after 40 answered lines (line 40 for the rejected one), and
/// what the streamer must say within how many seconds of it.
fn cases() -> Vec<(&'static str, Faults, &'static str, f64)> {
    let at = 40;
    vec![
        (
            "noise",
            Faults {
                noise: Some((at, (0..65_536u32).map(|i| (i * 7919 % 251) as u8).collect())),
                ..Default::default()
            },
            "the controller sent",
            2.0,
        ),
        (
            "garbled ok",
            Faults {
                garbled_ok: Some((at, b"o\xffk\r\n".to_vec())),
                ..Default::default()
            },
            "not text",
            2.0,
        ),
        (
            "overlong line",
            Faults {
                overlong: Some((at, 65_536)),
                ..Default::default()
            },
            "longer than 256 bytes",
            2.0,
        ),
        (
            "silence",
            Faults {
                silent_after: Some(at),
                ..Default::default()
            },
            "stopped answering",
            5.0,
        ),
        (
            "NaN status",
            Faults {
                nan_status_after: Some(at),
                ..Default::default()
            },
            "NaN",
            2.0,
        ),
        (
            "alarm",
            Faults {
                alarm_after: Some((at, 1)),
                ..Default::default()
            },
            "ALARM:1",
            2.0,
        ),
        (
            "error:N",
            Faults {
                error_on: Some((at, 20)),
                ..Default::default()
            },
            "error:20",
            2.0,
        ),
    ]
}

#[test]
fn every_fault_is_reported_within_its_bound_in_virtual_time() {
    let dir = tempfile::tempdir().unwrap();
    let Some((m, path, text)) = job("device_faults_virtual", dir.path(), 30) else {
        return;
    };
    for (name, faults, _, bound) in cases() {
        let mut sim = Sim::new(profile::sim_config(&m));
        sim.inject(faults);
        let (r, took) = run_virtual(&mut sim, &text, &path);
        let said = match &r {
            Ok(Outcome::Alarm(c)) => format!("ALARM:{c}"),
            Ok(Outcome::Rejected { code, .. }) => format!("error:{code}"),
            Ok(o) => format!("{o:?}"),
            Err(e) => e.clone(),
        };
        eprintln!("{name}: {said} after {took:.2} s");
        assert!(!matches!(r, Ok(Outcome::Completed)), "{name}: completed");
        assert!(took <= bound, "{name}: {took:.2} s > {bound} s ({said})");
        // positions that are not numbers never reach the journal
        let j = Journal::read(&path_for(&path), &text).unwrap();
        assert!(
            j.seen.is_none_or(|p| p.iter().all(|v| v.is_finite())),
            "{name}"
        );
    }
    // a reset in the middle of the job ends it as a reset
    let mut sim = Sim::new(profile::sim_config(&m));
    sim.inject(Faults {
        reset_after: Some(40),
        ..Default::default()
    });
    // (with ALARM:3 first when it was moving)
    let r = run_virtual(&mut sim, &text, &path).0;
    assert!(matches!(r, Ok(Outcome::Reset | Outcome::Alarm(3))), "{r:?}");
    // without faults: a long dwell is not silence (`?` still answers)
    let dwell = format!("G4 P30\n{text}");
    let dpath = dir.path().join("dwell.gcode");
    std::fs::write(&dpath, &dwell).unwrap();
    let mut sim = Sim::new(profile::sim_config(&m));
    assert_eq!(
        run_virtual(&mut sim, &dwell, &dpath).0,
        Ok(Outcome::Completed)
    );
}

#[test]
fn over_a_pty_every_fault_gives_its_error_within_the_bound() {
    let dir = tempfile::tempdir().unwrap();
    let Some((m, path, _)) = job("device_faults_pty", dir.path(), 30) else {
        return;
    };
    for (name, faults, expect, bound) in cases() {
        let _ = std::fs::remove_file(path_for(&path));
        let mut sim = Sim::new(profile::sim_config(&m));
        sim.inject(faults);
        let start = Instant::now();
        let pty = PtySim::spawn(sim, SPEEDUP).unwrap();
        let out = plot(&path, pty.path(), false).output().unwrap();
        let end = start.elapsed().as_secs_f64();
        let sim = pty.stop().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{name}: plot succeeded");
        assert!(err.contains(expect), "{name}: {err}");
        let fault = sim.fault_time().expect("the fault fired") / SPEEDUP;
        let took = end - fault;
        eprintln!(
            "{name}: reported {took:.2} s after the fault: {}",
            err.trim()
        );
        assert!(took <= bound, "{name}: {took:.2} s > {bound} s");
        assert!(
            !err.contains('\u{fffd}') && err.lines().count() <= 2,
            "{err}"
        );
    }
}

#[test]
fn a_sender_killed_at_random_moments_resumes_drawing_nothing_twice_and_missing_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let kills_wanted = kills_wanted();
    let Some((m, path, text)) = job("device_faults_kill", dir.path(), 120) else {
        return;
    };
    // the uninterrupted run, in virtual time
    let mut whole = Sim::new(profile::sim_config(&m));
    assert_eq!(
        run_virtual(&mut whole, &text, &dir.path().join("whole.gcode")).0,
        Ok(Outcome::Completed)
    );
    let full = whole.drawing();
    let _ = std::fs::remove_file(path_for(&path));
    let journal = path_for(&path);
    let speedup = if kills_wanted > 8 {
        SPEEDUP * 6.0 / kills_wanted as f64
    } else {
        SPEEDUP
    };
    let pty = PtySim::spawn(Sim::new(profile::sim_config(&m)), speedup).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(16);
    let mut kills = 0;
    let started = Instant::now();
    loop {
        let budget = Duration::from_secs(12 * kills_wanted as u64);
        assert!(started.elapsed() < budget, "took too long");
        let resume = journal.exists();
        let mut child = plot(&path, pty.path(), resume).spawn().unwrap();
        // a resume first waits 2.5 s for a banner, then resets the (idle) controller: most
        // kills land in the streaming after that, some in the connection
        let connect = if resume { 2.6 } else { 0.0 };
        let at = Duration::from_secs_f64((connect + rng.random_range(-0.3..2.0f64)).max(0.02));
        let t = Instant::now();
        let mut status = None;
        while t.elapsed() < at || kills >= kills_wanted {
            if let Some(s) = child.try_wait().unwrap() {
                status = Some(s);
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let Some(status) = status else {
            // SIGKILL: no chance to write anything on the way out
            child.kill().unwrap();
            child.wait().unwrap();
            kills += 1;
            let acked = Journal::read(&journal, &text).ok().and_then(|j| j.acked);
            eprintln!("kill {kills} after {at:.2?}: journal at line {acked:?}");
            continue;
        };
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(status.success(), "after {kills} kills: {err}");
        break;
    }
    assert!(Journal::read(&journal, &text).unwrap().complete);
    let sim = pty.stop().unwrap();
    let drawn = sim.drawing();
    let twice = length(&drawn) - length(&full);
    let missed = uncovered(&full, &drawn, 0.05);
    let extra = uncovered(&drawn, &full, 0.05);
    eprintln!(
        "{kills} kills: drawn {:.3} mm vs {:.3} mm uninterrupted; {twice:.3} mm drawn twice, {missed:.3} mm missed, {extra:.3} mm astray",
        length(&drawn),
        length(&full)
    );
    assert_eq!(kills, kills_wanted);
    assert!(twice.abs() < 0.05, "{twice} mm drawn twice");
    assert!(
        missed < 0.05 && extra < 0.05,
        "{missed} mm missed, {extra} astray"
    );
}
