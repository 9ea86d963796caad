//! `--resume` after a disconnect (the controller keeps its state and goes on with what it
//! received) and after a power loss (the controller forgets everything; the machine is
//! homed back to the same origin), on the simulator, with a page of real handwriting.

mod gcode_support;

use autopen::device::journal::{Journal, path_for};
use autopen::device::link::LineReader;
use autopen::device::profile;
use autopen::device::sim::{Sim, SimLink};
use autopen::device::stream::{self, Outcome, StreamOptions};
use autopen::gcode::emit::{EmitOptions, emit};
use autopen::gcode::parse::{ProgramLine, parse_program};
use autopen::geom::Point;
use autopen::ink::{Ink, Page};
use autopen::machine::Machine;
use gcode_support::SegmentIndex;
use std::path::Path;

/// The first lines of a page of scoh's words (about a minute of plotting).
fn job(m: &Machine) -> Option<String> {
    let data = autopen_eval::data::for_test("device_resume")?;
    let mut ink = gcode_support::page_of_writer(
        &data,
        Page {
            width: 148.0,
            height: 210.0,
        },
        2.0,
    );
    ink.strokes.truncate(40);
    let opts = EmitOptions {
        offset: Point::new(0.0, 10.0),
        ..Default::default()
    };
    Some(emit(&ink, m, &opts).unwrap().to_string())
}

fn options(m: &Machine, journal: &Path) -> StreamOptions {
    StreamOptions {
        pen: profile::pen_commands(m),
        journal: Some(journal.to_path_buf()),
        banner_timeout: 0.5,
        ..Default::default()
    }
}

/// Stream the whole job to `sim`, cutting the cable at `cut` seconds when given.
fn first_run(
    sim: &mut Sim,
    prog: &[ProgramLine],
    text: &str,
    gpath: &Path,
    opts: &StreamOptions,
    cut: Option<f64>,
) -> Outcome {
    let mut link = SimLink::new(sim);
    if let Some(t) = cut {
        link = link.disconnect_at(t);
    }
    let mut reader = LineReader::new();
    stream::connect(&mut link, &mut reader, opts).unwrap();
    let j = Journal::new(gpath, text, prog.len());
    let r = stream::stream(
        &mut link,
        &mut reader,
        &stream::job_lines(prog),
        opts,
        Some(j),
        &mut stream::Quiet,
    )
    .unwrap();
    r.outcome
}

/// Resume the job on `sim` with `autopen plot --resume`'s library call.
fn resume(
    sim: &mut Sim,
    prog: &[ProgramLine],
    text: &str,
    gpath: &Path,
    opts: &StreamOptions,
) -> stream::ResumePlan {
    let mut link = SimLink::new(sim);
    let (plan, r) =
        stream::resume_job(&mut link, prog, opts, (gpath, text), &mut stream::Quiet).unwrap();
    assert_eq!(r.outcome, Outcome::Completed, "{}", plan.how);
    plan
}

fn length(ink: &Ink) -> f64 {
    ink.strokes
        .iter()
        .map(|s| autopen::geom::polyline::length(&s.points))
        .sum()
}

/// Every point of `a`, sampled every 0.05 mm, within `tol` of `b`.
fn covered(a: &[&Ink], b: &[&Ink], tol: f64) -> bool {
    let lines: Vec<Vec<Point>> = b
        .iter()
        .flat_map(|i| i.strokes.iter().map(|s| s.points.clone()))
        .collect();
    let idx = SegmentIndex::new(&lines, 1.0);
    a.iter().flat_map(|i| i.strokes.iter()).all(|s| {
        s.points.windows(2).all(|w| {
            let n = (w[0].dist(w[1]) / 0.05).ceil().max(1.0) as usize;
            (0..=n).all(|k| idx.distance(w[0].lerp(w[1], k as f64 / n as f64)) <= tol)
        })
    })
}

/// A page job on grbl-servo, saved in a temporary folder, and its uninterrupted run.
struct Setup {
    m: Machine,
    text: String,
    _dir: tempfile::TempDir,
    gpath: std::path::PathBuf,
    prog: Vec<ProgramLine>,
    jpath: std::path::PathBuf,
    opts: StreamOptions,
    whole: Sim,
}

/// The [`Setup`] of both tests (None when the shared data is absent).
fn setup() -> Option<Setup> {
    let m = Machine::load("grbl-servo").unwrap();
    let text = job(&m)?;
    let dir = tempfile::tempdir().unwrap();
    let gpath = dir.path().join("page.gcode");
    std::fs::write(&gpath, &text).unwrap();
    let prog = parse_program(&text, &gpath).unwrap();
    let jpath = path_for(&gpath);
    let opts = options(&m, &jpath);
    let mut whole = Sim::new(profile::sim_config(&m));
    assert_eq!(
        first_run(&mut whole, &prog, &text, &gpath, &opts, None),
        Outcome::Completed
    );
    Some(Setup {
        m,
        text,
        _dir: dir,
        gpath,
        prog,
        jpath,
        opts,
        whole,
    })
}

#[test]
fn a_disconnect_while_moving_then_resume_draws_exactly_the_same() {
    let Some(Setup {
        m,
        text,
        _dir,
        gpath,
        prog,
        jpath,
        opts,
        whole,
    }) = setup()
    else {
        return;
    };
    for cut in [7.3, 21.05, 40.6] {
        let _ = std::fs::remove_file(&jpath);
        let mut sim = Sim::new(profile::sim_config(&m));
        assert_eq!(
            first_run(&mut sim, &prog, &text, &gpath, &opts, Some(cut)),
            Outcome::Disconnected
        );
        // reconnect at once: the controller is still working through what it received
        assert!(!sim.is_quiet(), "cut {cut}: already idle");
        let plan = resume(&mut sim, &prog, &text, &gpath, &opts);
        assert!(
            plan.how.contains("stands at its end point"),
            "cut {cut}: {}",
            plan.how
        );
        assert_eq!(sim.stats().alarms, 0, "cut {cut}: {:?}", sim.events());
        // the same strokes, each drawn once
        let (a, b) = (whole.drawing(), sim.drawing());
        assert!(
            (length(&a) - length(&b)).abs() < 1e-6,
            "cut {cut}: {} vs {}",
            length(&a),
            length(&b)
        );
        assert!(
            covered(&[&a], &[&b], 1e-6) && covered(&[&b], &[&a], 1e-6),
            "cut {cut}"
        );
        assert!(Journal::read(&jpath, &text).unwrap().complete);
    }
}

#[test]
fn after_a_power_loss_resume_skips_nothing_and_redraws_only_the_last_moments() {
    let Some(Setup {
        m,
        text,
        _dir,
        gpath,
        prog,
        jpath,
        opts,
        whole,
    }) = setup()
    else {
        return;
    };
    let full = whole.drawing();
    let mut worst: f64 = 0.0;
    for cut in [7.3, 21.05, 33.3, 40.6] {
        let _ = std::fs::remove_file(&jpath);
        // the controller dies at the cut: what it drew until then stays on the paper
        let mut before = Sim::new(profile::sim_config(&m));
        assert_eq!(
            first_run(&mut before, &prog, &text, &gpath, &opts, Some(cut)),
            Outcome::Disconnected
        );
        let drawn_before = before.drawing();
        // power comes back; the machine is homed to the same origin; resume
        let mut after = Sim::new(profile::sim_config(&m));
        let plan = resume(&mut after, &prog, &text, &gpath, &opts);
        assert!(
            plan.how.contains("last status report"),
            "cut {cut}: {}",
            plan.how
        );
        let drawn_after = after.drawing();
        // nothing skipped: the page is covered
        assert!(
            covered(&[&full], &[&drawn_before, &drawn_after], 1e-3),
            "cut {cut}: something was skipped"
        );
        // nothing drawn that should not be
        assert!(
            covered(&[&drawn_before, &drawn_after], &[&full], 1e-3),
            "cut {cut}"
        );
        // drawn twice: only what moved after the last status report (0.2 s apart, at most
        // 50 mm/s) and the block under way when the power went
        let twice = length(&drawn_before) + length(&drawn_after) - length(&full);
        assert!(
            twice > -1e-6 && twice < 12.0,
            "cut {cut}: {twice} mm drawn twice"
        );
        worst = worst.max(twice);
    }
    eprintln!("drawn twice after a power loss: at most {worst:.2} mm");
}
