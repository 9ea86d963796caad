//! Keyboard control of a plot: space (feed hold / resume) and `q` / Ctrl-C (hold, soft
//! reset, pen up), through a key source, against the simulator in virtual time; and the
//! real `autopen plot --sim` with its stdin on a pseudo-terminal, typed at.

use autopen::device::grbl::MachineState;
use autopen::device::keys::{Key, KeyProgress, ScriptedKeys};
use autopen::device::sim::{Sim, SimConfig, SimLink};
use autopen::device::stream::{self, Control, Outcome, StreamOptions, StreamReport};
use autopen::gcode::parse::parse_program;
use std::path::Path;

/// Rows of zig-zag strokes with pen lifts: about `rows` × 16 s of plotting.
fn program(rows: usize) -> String {
    let mut g = String::from("G21\nG90\nM5\nG4 P0.1\nG1 F3000\n");
    for r in 0..rows {
        let y0 = 10.0 + r as f64 * 8.0;
        g.push_str(&format!("G0 X10 Y{y0}\nM3 S1000\nG4 P0.1\n"));
        for k in 1..=120 {
            let y = y0 + if k % 2 == 0 { 0.0 } else { 3.0 };
            g.push_str(&format!("G1 X{:.1} Y{y}\n", 10.0 + k as f64 * 1.5));
        }
        g.push_str("M5\nG4 P0.1\n");
    }
    g.push_str("G0 X0 Y0\n");
    g
}

fn plot(text: &str, keys: &[(f64, Key)]) -> (Sim, StreamReport, KeyProgress<ScriptedKeys>) {
    let mut sim = Sim::new(SimConfig::default());
    let prog = parse_program(text, Path::new("keys.gcode")).unwrap();
    let opts = StreamOptions::default();
    let mut progress = KeyProgress::new(ScriptedKeys::new(keys));
    let report = {
        let mut link = SimLink::new(&mut sim);
        stream::run_job(&mut link, &prog, &opts, None, &mut progress)
            .unwrap()
            .1
    };
    (sim, report, progress)
}

#[test]
fn space_holds_and_resumes_without_changing_the_drawing() {
    let text = program(3);
    let (plain, plain_report, _) = plot(&text, &[]);
    let (sim, report, keys) = plot(&text, &[(2.0, Key::Char(' ')), (5.0, Key::Char(' '))]);
    assert_eq!(report.outcome, Outcome::Completed);
    assert_eq!(keys.source.pending(), 0);
    let requests: Vec<Control> = keys.requests.iter().map(|r| r.1).collect();
    assert_eq!(requests, vec![Control::Hold, Control::Resume]);
    assert!(keys.messages.iter().any(|m| m == "feed hold"));
    assert!(keys.messages.iter().any(|m| m == "resumed"));
    // the controller held: the plot took about the three seconds longer
    let extra = report.plot_time - plain_report.plot_time;
    assert!(extra > 2.5 && extra < 3.5, "{extra} s longer");
    assert!(sim.events().iter().any(|e| e.ends_with(" hold")));
    assert!(sim.events().iter().any(|e| e.ends_with(" resume")));
    // and drew the same
    assert_eq!(sim.drawing(), plain.drawing());
    assert_eq!(sim.stats().alarms, 0);
}

#[test]
fn q_and_ctrl_c_stop_the_job_with_the_pen_up_and_say_where() {
    let text = program(3);
    for key in [Key::Char('q'), Key::CtrlC] {
        let (sim, report, keys) = plot(&text, &[(10.0, key)]);
        assert_eq!(report.outcome, Outcome::Aborted, "{key:?}");
        assert_eq!(keys.requests.len(), 1);
        assert_eq!(keys.requests[0].1, Control::Abort);
        // hold first (no ALARM:3: the reset comes once motion has stopped), then reset
        assert_eq!(sim.stats().alarms, 0, "{:?}", sim.events());
        assert_eq!(sim.stats().resets, 1);
        assert!(!sim.pen_is_down());
        assert_eq!(sim.state(), MachineState::Idle);
        // where it stopped: the report's last status is the head's position
        let p = report
            .last_status
            .as_ref()
            .and_then(|s| s.work_position([0.0; 3]))
            .expect("a position");
        let here = sim.position();
        assert!((p[0] - here[0]).abs() < 1e-3 && (p[1] - here[1]).abs() < 1e-3);
        // part of the page was drawn, not all of it
        let (full, _, _) = plot(&text, &[]);
        let len = |s: &Sim| s.stats().draw_mm;
        assert!(
            len(&sim) > 0.1 * len(&full) && len(&sim) < 0.9 * len(&full),
            "{} of {} mm in {} s",
            len(&sim),
            len(&full),
            report.plot_time
        );
    }
}

#[test]
fn a_hold_after_the_last_line_is_sent_still_holds_and_resumes() {
    // a short program: every line is acknowledged long before motion ends
    let text = program(1);
    let (plain, plain_report, _) = plot(&text, &[]);
    let t = plain_report.plot_time;
    let (sim, report, keys) = plot(
        &text,
        &[(t - 1.0, Key::Char(' ')), (t + 1.0, Key::Char(' '))],
    );
    assert_eq!(report.outcome, Outcome::Completed);
    assert_eq!(keys.requests.len(), 2, "{:?}", keys.requests);
    assert!(
        report.plot_time > t + 1.5,
        "{} s against {t} s",
        report.plot_time
    );
    assert_eq!(sim.drawing(), plain.drawing());
}

#[cfg(unix)]
#[test]
fn the_plot_command_takes_keys_from_its_terminal() {
    use serialport::{SerialPort, TTYPort};
    use std::io::Write;
    use std::process::{Command, Stdio};
    use std::time::{Duration, Instant};

    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("keys.gcode");
    std::fs::write(&file, program(1)).unwrap();
    // `keys` typed at given wall times into the command's terminal; its exit and output
    let run = |speed: &str, keys: &[(f64, &[u8])]| {
        let (mut master, slave) = TTYPort::pair().expect("a pseudo-terminal");
        let tty = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(slave.name().expect("its name"))
            .unwrap();
        let child = Command::new(env!("CARGO_BIN_EXE_autopen"))
            .arg("plot")
            .arg(&file)
            .args(["--sim", "--sim-speed", speed])
            .stdin(Stdio::from(tty))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let start = Instant::now();
        for (t, bytes) in keys {
            let wait = Duration::from_secs_f64(*t).saturating_sub(start.elapsed());
            std::thread::sleep(wait);
            master.write_all(bytes).unwrap();
            master.flush().unwrap();
        }
        let out = child.wait_with_output().unwrap();
        drop(slave);
        (
            out.status.success(),
            String::from_utf8_lossy(&out.stdout).to_string(),
            String::from_utf8_lossy(&out.stderr).to_string(),
        )
    };
    let plot_time = |out: &str| -> f64 {
        let rest = out.split("plot time ").nth(1).expect("a plot time");
        let word: String = rest.chars().take_while(|c| !c.is_whitespace()).collect();
        match word.split_once('m') {
            Some((m, s)) => {
                m.parse::<f64>().unwrap() * 60.0 + s.trim_end_matches('s').parse::<f64>().unwrap()
            }
            None => word.trim_end_matches('s').parse().unwrap(),
        }
    };
    let (ok, plain, err) = run("1000", &[]);
    assert!(ok, "{err}");
    let t_plain = plot_time(&plain);
    // about 16 s of plotting, played at ten times real time: hold after 0.4 s of wall
    // time, resume at 0.9 s (some 5 s of simulated time held)
    let (ok, held, err) = run("10", &[(0.4, b" "), (0.9, b" ")]);
    assert!(ok, "{err}");
    let extra = plot_time(&held) - t_plain;
    assert!(extra > 2.0, "held for {extra} s of simulated time: {held}");
    // q stops it: an error that says so, with the pen up and where the head is
    let (ok, _, err) = run("10", &[(0.5, b"q")]);
    assert!(!ok);
    assert!(err.contains("stopped on request, pen up"), "{err}");
    assert!(err.contains("head at X"), "{err}");
    // so does Ctrl-C, typed as a key in raw mode
    let (ok, _, err) = run("10", &[(0.5, b"\x03")]);
    assert!(!ok);
    assert!(err.contains("stopped on request"), "{err}");
}
