//! Protocol tests of the streamer against the simulated GRBL controller, in virtual time.

use autopen::device::grbl::MachineState;
use autopen::device::link::{LineReader, Link};
use autopen::device::sim::{Sim, SimConfig, SimLink};
use autopen::device::stream::{
    self, Control, Flow, OnError, Outcome, Progress, ProgressInfo, StreamOptions,
};
use autopen::gcode::parse::parse_program;
use std::path::Path;
use std::time::Duration;

/// Spirals of pen-down strokes with pen lifts, as simple G-code.
fn program(strokes: usize) -> String {
    spirals(strokes, 40, 0.1, 0.3)
}

/// `strokes` spirals of `steps` segments growing by `dr` mm and turning `da` radians a step.
fn spirals(strokes: usize, steps: usize, dr: f64, da: f64) -> String {
    let mut g = String::from("G21\nG90\nM5\nG4 P0.1\n");
    for k in 0..strokes {
        let x0 = 10.0 + (k % 10) as f64 * 12.0;
        let y0 = 10.0 + (k / 10) as f64 * 12.0;
        g.push_str(&format!("G0 X{x0:.3} Y{y0:.3}\nM3 S1000\nG4 P0.1\n"));
        for i in 1..=steps {
            let a = i as f64 * da;
            let r = dr * i as f64;
            g.push_str(&format!(
                "G1 X{:.3} Y{:.3} F3000\n",
                x0 + r * a.cos(),
                y0 + r * a.sin()
            ));
        }
        g.push_str("M5\nG4 P0.1\n");
    }
    g.push_str("G0 X0 Y0\n");
    g
}

fn run(
    sim: &mut Sim,
    text: &str,
    opts: &StreamOptions,
    progress: &mut dyn Progress,
) -> stream::StreamReport {
    let prog = parse_program(text, Path::new("t.gcode")).unwrap();
    let lines = stream::job_lines(&prog);
    let mut link = SimLink::new(sim);
    let mut reader = LineReader::new();
    stream::connect(&mut link, &mut reader, opts).unwrap();
    stream::stream(&mut link, &mut reader, &lines, opts, None, progress).unwrap()
}

#[test]
fn character_counting_never_exceeds_the_buffer_and_draws_everything() {
    let mut sim = Sim::new(SimConfig::default());
    let text = program(6);
    let r = run(
        &mut sim,
        &text,
        &StreamOptions::default(),
        &mut stream::Quiet,
    );
    assert_eq!(r.outcome, Outcome::Completed);
    assert!(r.max_unacked <= 128, "{}", r.max_unacked);
    assert!(
        r.max_unacked > 100,
        "the buffer was used: {}",
        r.max_unacked
    );
    assert_eq!(sim.stats().dropped_bytes, 0);
    let ink = sim.drawing();
    assert_eq!(ink.strokes.len(), 6);
    assert!(ink.strokes.iter().all(|s| s.points.len() == 41));
    assert_eq!(sim.stats().pen_lifts, 6);
    assert_eq!(sim.state(), MachineState::Idle);
}

/// Issues scripted requests at given link times.
struct Script {
    at: Vec<(f64, Control)>,
    seen_hold: bool,
}

impl Progress for Script {
    fn update(&mut self, info: &ProgressInfo) -> Option<Control> {
        if let Some(s) = &info.status
            && matches!(s.state, Some(MachineState::Hold(_)))
        {
            self.seen_hold = true;
        }
        if let Some(&(t, c)) = self.at.first()
            && info.elapsed >= t
        {
            self.at.remove(0);
            return Some(c);
        }
        None
    }
}

fn drawn_length(sim: &Sim) -> f64 {
    sim.drawing()
        .strokes
        .iter()
        .map(|s| autopen::geom::polyline::length(&s.points))
        .sum()
}

/// Every point of `a` lies on some stroke of `b` within `tol`.
fn covered(a: &autopen::ink::Ink, b: &autopen::ink::Ink, tol: f64) -> bool {
    a.strokes.iter().flat_map(|s| s.points.iter()).all(|&p| {
        b.strokes
            .iter()
            .any(|s| autopen::geom::polyline::point_polyline_distance(p, &s.points) < tol)
    })
}

#[test]
fn send_wait_is_slower_than_character_counting() {
    // handwriting-like: segments of about 0.2 mm
    let text = spirals(4, 200, 0.02, 0.05);
    let mut a = Sim::new(SimConfig::default());
    let cc = run(&mut a, &text, &StreamOptions::default(), &mut stream::Quiet);
    let mut b = Sim::new(SimConfig::default());
    let opts = StreamOptions {
        flow: Flow::SendWait,
        ..Default::default()
    };
    let sw = run(&mut b, &text, &opts, &mut stream::Quiet);
    assert_eq!(sw.outcome, Outcome::Completed);
    assert!(sw.max_unacked <= 40);
    assert!(
        sw.plot_time > cc.plot_time * 1.05,
        "send-wait {} vs counting {}",
        sw.plot_time,
        cc.plot_time
    );
    assert_eq!(a.drawing(), b.drawing());
}

#[test]
fn an_overfilling_streamer_loses_bytes() {
    let mut sim = Sim::new(SimConfig::default());
    let text = program(3);
    {
        let mut link = SimLink::new(&mut sim);
        link.write(text.as_bytes()).unwrap();
        let mut buf = [0u8; 4096];
        while link.now() < 60.0 {
            link.read(&mut buf, Duration::from_secs(1)).unwrap();
        }
    }
    assert!(sim.stats().dropped_bytes > 1000, "{:?}", sim.stats());
    let full = {
        let mut s = Sim::new(SimConfig::default());
        run(&mut s, &text, &StreamOptions::default(), &mut stream::Quiet);
        drawn_length(&s)
    };
    assert!(drawn_length(&sim) < 0.8 * full);
}

#[test]
fn a_rejected_line_stops_the_job_with_its_line_and_the_pen_up() {
    let mut text = program(3);
    let at = text.match_indices('\n').nth(60).unwrap().0;
    text.insert_str(at + 1, "G1 X10 Q5\n");
    let bad_line = text[..at + 1].lines().count() + 1;
    let mut sim = Sim::new(SimConfig::default());
    let r = run(
        &mut sim,
        &text,
        &StreamOptions::default(),
        &mut stream::Quiet,
    );
    assert_eq!(
        r.outcome,
        Outcome::Rejected {
            line: bad_line,
            text: "G1X10Q5".into(),
            code: 20
        }
    );
    assert!(!sim.pen_is_down());
    assert!(sim.stats().alarms == 0, "stopped without ALARM:3");
    let mut skip = Sim::new(SimConfig::default());
    let opts = StreamOptions {
        on_error: OnError::Skip,
        ..Default::default()
    };
    let r = run(&mut skip, &text, &opts, &mut stream::Quiet);
    assert_eq!(r.outcome, Outcome::Completed);
    assert_eq!(r.skipped, vec![(bad_line, "G1X10Q5".to_string(), 20)]);
    assert_eq!(skip.drawing().strokes.len(), 3);
}

#[test]
fn grbl_error_codes_of_the_simulator() {
    let mut sim = Sim::new(SimConfig::default());
    let mut link = SimLink::new(&mut sim);
    let mut reader = LineReader::new();
    stream::connect(&mut link, &mut reader, &StreamOptions::default()).unwrap();
    let long = format!("G1 X1 Y1 F100 ({})", "x".repeat(10)) + &"X1".repeat(40);
    for (line, want) in [
        ("G1 X1 Y1", "error:22"),
        ("*X1", "error:1"),
        ("G1 X1.2.3 F100", "error:2"),
        ("G1 X1 X2 F100", "error:25"),
        ("G0 G1 X1", "error:21"),
        ("G5 X1", "error:20"),
        (long.as_str(), "error:11"),
        ("$Q", "error:3"),
        ("$H", "error:5"),
        ("G4 P0.5", "ok"),
        ("", "ok"),
    ] {
        link.write(format!("{line}\n").as_bytes()).unwrap();
        let got = reader
            .read_line(&mut link, Duration::from_secs(2))
            .unwrap()
            .unwrap();
        assert_eq!(got, want, "{line}");
    }
}

#[test]
fn soft_limits_raise_alarm_2_and_lock_until_reset_and_unlock() {
    let mut sim = Sim::new(SimConfig::default());
    let r = run(
        &mut sim,
        "G21\nG1 X10 Y10 F2000\nG1 X500 Y10\nG1 X20 Y20\n",
        &StreamOptions::default(),
        &mut stream::Quiet,
    );
    assert_eq!(r.outcome, Outcome::Alarm(2));
    assert_eq!(sim.state(), MachineState::Alarm);
    // a new connection sees the alarm and refuses without --unlock
    let mut link = SimLink::new(&mut sim);
    let mut reader = LineReader::new();
    let opts = StreamOptions {
        banner_timeout: 0.5,
        ..Default::default()
    };
    let e = stream::connect(&mut link, &mut reader, &opts).unwrap_err();
    assert!(e.to_string().contains("ALARM"), "{e}");
    assert!(e.to_string().contains("--unlock"), "{e}");
    let opts = StreamOptions {
        unlock: true,
        ..opts
    };
    let hello = stream::connect(&mut link, &mut reader, &opts).unwrap();
    assert_eq!(hello.status.unwrap().state, Some(MachineState::Idle));
}

#[test]
fn feed_hold_and_resume_change_timing_not_drawing() {
    let text = program(4);
    let mut plain = Sim::new(SimConfig::default());
    let p = run(
        &mut plain,
        &text,
        &StreamOptions::default(),
        &mut stream::Quiet,
    );
    let mut held = Sim::new(SimConfig::default());
    let mut script = Script {
        at: vec![(1.0, Control::Hold), (3.0, Control::Resume)],
        seen_hold: false,
    };
    let h = run(&mut held, &text, &StreamOptions::default(), &mut script);
    assert_eq!(h.outcome, Outcome::Completed);
    assert!(script.seen_hold);
    assert!(held.events().iter().any(|e| e.ends_with("hold")));
    assert!(held.events().iter().any(|e| e.ends_with("resume")));
    assert!(
        h.plot_time > p.plot_time + 1.5,
        "{} {}",
        h.plot_time,
        p.plot_time
    );
    assert_eq!(held.drawing().strokes.len(), plain.drawing().strokes.len());
    assert!((drawn_length(&held) - drawn_length(&plain)).abs() < 1e-6);
}

#[test]
fn abort_stops_without_alarm_and_leaves_the_pen_up() {
    let text = program(6);
    let mut sim = Sim::new(SimConfig::default());
    let mut script = Script {
        at: vec![(2.0, Control::Abort)],
        seen_hold: false,
    };
    let r = run(&mut sim, &text, &StreamOptions::default(), &mut script);
    assert_eq!(r.outcome, Outcome::Aborted);
    assert!(!sim.pen_is_down());
    assert_eq!(sim.stats().alarms, 0);
    assert_eq!(sim.state(), MachineState::Idle);
    assert!(r.acked < r.sent || r.acked < 200);
    assert!(r.last_status.is_some());
}

#[test]
fn a_disconnect_then_resume_draws_the_same_as_one_run() {
    let dir = tempfile::tempdir().unwrap();
    let gpath = dir.path().join("job.gcode");
    let text = program(5);
    std::fs::write(&gpath, &text).unwrap();
    let prog = parse_program(&text, &gpath).unwrap();
    let texts: Vec<String> = prog.iter().map(|l| l.text.clone()).collect();
    let mut whole = Sim::new(SimConfig::default());
    run(
        &mut whole,
        &text,
        &StreamOptions::default(),
        &mut stream::Quiet,
    );
    for cut in [1.3, 2.71, 4.05] {
        let jpath = autopen::device::journal::path_for(&gpath);
        let _ = std::fs::remove_file(&jpath);
        let opts = StreamOptions {
            journal: Some(jpath.clone()),
            banner_timeout: 0.5,
            ..Default::default()
        };
        let mut sim = Sim::new(SimConfig::default());
        {
            let mut link = SimLink::new(&mut sim).disconnect_at(cut);
            let mut reader = LineReader::new();
            stream::connect(&mut link, &mut reader, &opts).unwrap();
            let j = autopen::device::journal::Journal::new(&gpath, &text, prog.len());
            let r = stream::stream(
                &mut link,
                &mut reader,
                &stream::job_lines(&prog),
                &opts,
                Some(j),
                &mut stream::Quiet,
            )
            .unwrap();
            assert_eq!(r.outcome, Outcome::Disconnected);
        }
        sim.run_until_quiet(600.0);
        let journal = autopen::device::journal::Journal::read(&jpath, &text).unwrap();
        assert!(!journal.complete);
        {
            let mut link = SimLink::new(&mut sim);
            let mut reader = LineReader::new();
            let hello = stream::connect(&mut link, &mut reader, &opts).unwrap();
            // a controller that kept running sends no banner: it is asked ($I), not reset
            assert!(!hello.reset, "reset a controller that answered");
            let pos = hello
                .status
                .as_ref()
                .and_then(|s| s.work_position([0.0; 3]));
            let plan = stream::resume_plan(&texts, &journal, pos, &opts.pen, opts.dialect);
            assert!(plan.start > 0 && plan.start < prog.len());
            let lines = stream::resume_lines(&prog, &plan);
            let r = stream::stream(
                &mut link,
                &mut reader,
                &lines,
                &opts,
                Some(journal),
                &mut stream::Quiet,
            )
            .unwrap();
            assert_eq!(r.outcome, Outcome::Completed);
        }
        let a = whole.drawing();
        let b = sim.drawing();
        assert!(
            (drawn_length(&whole) - drawn_length(&sim)).abs() < 1e-6,
            "cut {cut}: {} vs {}",
            drawn_length(&whole),
            drawn_length(&sim)
        );
        assert!(covered(&a, &b, 1e-6) && covered(&b, &a, 1e-6), "cut {cut}");
        assert!(b.strokes.len() <= a.strokes.len() + 1);
        assert!(
            autopen::device::journal::Journal::read(&jpath, &text)
                .unwrap()
                .complete
        );
    }
}

/// A link that answers like a modem, not a plotter.
struct NotGrbl {
    t: f64,
    out: Vec<u8>,
}

impl Link for NotGrbl {
    fn write(&mut self, _data: &[u8]) -> Result<(), autopen::device::DeviceError> {
        self.out.extend_from_slice(b"AT OK\r\n");
        Ok(())
    }
    fn read(
        &mut self,
        buf: &mut [u8],
        timeout: Duration,
    ) -> Result<usize, autopen::device::DeviceError> {
        if self.out.is_empty() {
            self.t += timeout.as_secs_f64();
            return Ok(0);
        }
        let n = self.out.len().min(buf.len());
        buf[..n].copy_from_slice(&self.out[..n]);
        self.out.drain(..n);
        Ok(n)
    }
    fn now(&self) -> f64 {
        self.t
    }
    fn name(&self) -> String {
        "/dev/ttyFAKE".into()
    }
}

#[test]
fn a_port_that_is_not_grbl_gives_a_one_line_error() {
    let mut link = NotGrbl {
        t: 0.0,
        out: Vec::new(),
    };
    let e = stream::connect(&mut link, &mut LineReader::new(), &StreamOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("/dev/ttyFAKE: not a plotter controller: no 'Grbl 1.1' banner"),
        "{e}"
    );
    assert!(e.contains("AT OK"), "{e}");
    assert!(!e.contains('\n'));
}

#[test]
fn resume_without_a_known_position_starts_after_the_last_executed_line() {
    let text = program(2);
    let prog = parse_program(&text, Path::new("t.gcode")).unwrap();
    let texts: Vec<String> = prog.iter().map(|l| l.text.clone()).collect();
    let mut j = autopen::device::journal::Journal::new(Path::new("t.gcode"), &text, prog.len());
    j.done = Some(30);
    j.acked = Some(40);
    j.sent = Some(45);
    let pen = stream::PenCommands::default();
    // power loss: position unknown (or not on the path) → after the last line known executed
    let p = stream::resume_plan(&texts, &j, None, &pen, autopen::device::sim::Dialect::Grbl);
    assert_eq!(p.start, 31);
    assert!(p.how.contains("unknown"), "{}", p.how);
    let p = stream::resume_plan(
        &texts,
        &j,
        Some([999.0, 999.0, 0.0]),
        &pen,
        autopen::device::sim::Dialect::Grbl,
    );
    assert_eq!(p.start, 31);
    // the preamble lifts the pen, restores units and mode, travels there, lowers the pen
    // (line 30 is inside a pen-down stroke) and restores the feed
    assert_eq!(p.preamble[0], "M5");
    assert!(p.preamble.contains(&"G21".to_string()));
    let travel = p
        .preamble
        .iter()
        .position(|l| l.starts_with("G0 X"))
        .unwrap();
    let down = p.preamble.iter().position(|l| l.starts_with("M3")).unwrap();
    assert!(travel < down);
    assert_eq!(p.preamble.last().unwrap(), "G1 F3000");
}

#[test]
fn a_job_that_ends_with_the_pen_down_is_left_with_the_pen_up() {
    // What `autopen plot --force` lets through: the last pen command lowers the pen.
    let mut sim = Sim::new(SimConfig::default());
    let pen = StreamOptions::default().pen;
    let mut text = String::from("G21\nG90\n");
    for l in &pen.down {
        text.push_str(l);
        text.push('\n');
    }
    text.push_str("G1 X10 Y5 F1000\n");
    let r = run(
        &mut sim,
        &text,
        &StreamOptions::default(),
        &mut stream::Quiet,
    );
    assert_eq!(r.outcome, Outcome::Completed);
    assert!(!sim.pen_is_down(), "the pen was left on the paper");
    assert!(
        r.messages.iter().any(|m| m.contains("lifted")),
        "{:?}",
        r.messages
    );
    // A job that ends with the pen up is not touched.
    let mut sim = Sim::new(SimConfig::default());
    let r = run(
        &mut sim,
        &program(2),
        &StreamOptions::default(),
        &mut stream::Quiet,
    );
    assert!(!r.messages.iter().any(|m| m.contains("lifted")));
    assert_eq!(sim.stats().pen_lifts, 2);
}
