//! The GRBL family on the simulator: classic GRBL, grblHAL and FluidNC, each identified by
//! what it says (banner, `$I`, a board that does not reset when its port opens, an
//! ESP32's boot log), each plotting real handwriting to the end over a pseudo-terminal
//! with its own receive buffer, its messages shown during a job, a reset mid-job seen as
//! a reset, a stalled controller reported within 5 s of its last progress, and the job
//! resumed afterwards.

mod common;

use autopen::device::DeviceError;
use autopen::device::grbl::{Firmware, MachineState};
use autopen::device::journal::{Journal, path_for};
use autopen::device::link::LineReader;
use autopen::device::port::SerialLink;
use autopen::device::profile;
use autopen::device::sim::pty::PtySim;
use autopen::device::sim::{Faults, Sim, SimConfig, SimLink};
use autopen::device::stream::{self, Control, Outcome, Progress, ProgressInfo, StreamOptions};
use autopen::machine::Machine;
use std::path::{Path, PathBuf};

const KINDS: [Firmware; 3] = [Firmware::Grbl, Firmware::GrblHal, Firmware::FluidNc];

/// A G-code job of real handwriting for grbl-servo (see [`common::handwriting_job`]).
fn job(test: &str, dir: &Path, strokes: usize) -> Option<(Machine, PathBuf, String)> {
    common::handwriting_job(test, dir, strokes, "card.gcode")
}

fn config(m: &Machine, fw: Firmware) -> SimConfig {
    profile::sim_config(m).for_firmware(fw)
}

fn options(m: &Machine, path: &Path) -> StreamOptions {
    StreamOptions {
        pen: profile::pen_commands(m),
        journal: Some(path_for(path)),
        banner_timeout: 1.0,
        ..Default::default()
    }
}

/// Collects the messages a job shows; resumes a tool change when asked to.
#[derive(Default)]
struct Watch {
    messages: Vec<String>,
    resume_tool_change: bool,
    states: Vec<MachineState>,
}

impl Progress for Watch {
    fn update(&mut self, info: &ProgressInfo) -> Option<Control> {
        if let Some(st) = info.status.as_ref().and_then(|s| s.state)
            && self.states.last() != Some(&st)
        {
            self.states.push(st);
        }
        let tool = info
            .status
            .as_ref()
            .is_some_and(|s| s.state == Some(MachineState::Tool));
        (self.resume_tool_change && tool && info.holding).then_some(Control::Resume)
    }
    fn message(&mut self, text: &str) {
        self.messages.push(text.to_string());
    }
}

/// The job streamed from the start on `sim` in virtual time.
fn run(
    sim: &mut Sim,
    m: &Machine,
    path: &Path,
    text: &str,
    watch: &mut Watch,
) -> Result<(stream::Hello, stream::StreamReport), DeviceError> {
    let prog = autopen::gcode::parse::parse_program(text, path).unwrap();
    let mut link = SimLink::new(sim);
    stream::run_job(
        &mut link,
        &prog,
        &options(m, path),
        Some((path, text)),
        watch,
    )
}

#[test]
fn each_controller_is_known_by_what_it_says_on_a_pty() {
    let dir = tempfile::tempdir().unwrap();
    let Some((m, _, _)) = job("each_controller_is_known", dir.path(), 2) else {
        return;
    };
    // (firmware, resets on open, receive buffer the streamer will fill)
    for (fw, resets, rx) in [
        (Firmware::Grbl, true, 128),
        (Firmware::GrblHal, false, 1023),
        (Firmware::GrblHal, true, 1023),
        (Firmware::FluidNc, true, 127),
    ] {
        let mut cfg = config(&m, fw);
        cfg.resets_on_open = resets;
        let pty = PtySim::spawn(Sim::new(cfg), 4.0).unwrap();
        let hello = {
            let mut link = SerialLink::open(pty.path(), 115_200).unwrap();
            let mut reader = LineReader::new();
            let opts = StreamOptions {
                banner_timeout: 1.0,
                ..Default::default()
            };
            stream::connect(&mut link, &mut reader, &opts).unwrap()
        };
        let sim = pty.stop().unwrap();
        let id = &hello.identity;
        eprintln!(
            "{fw:?} resets={resets}: {} {:?}",
            id.describe(),
            hello.messages
        );
        assert_eq!(id.firmware, fw, "{fw:?}");
        assert_eq!(id.rx_buffer, Some(rx), "{fw:?}");
        assert_eq!(hello.tune(&StreamOptions::default()).rx_buffer, rx);
        // a board that does not reset is asked, not reset
        assert_eq!(sim.stats().resets, 0, "{fw:?}: reset on connect");
        match fw {
            Firmware::Grbl => assert_eq!(id.version, "1.1h"),
            Firmware::GrblHal => assert!(id.version.starts_with("1.1f")),
            Firmware::FluidNc => {
                assert_eq!(id.version, "3.9.5");
                // its boot messages are shown
                assert!(hello.messages.iter().any(|m| m.contains("FluidNC v3.9.5")));
                assert!(id.describe().contains("FluidNC 3.9.5"));
            }
        }
    }
}

#[test]
fn autopen_plot_draws_the_card_to_the_end_on_grblhal_and_fluidnc() {
    let dir = tempfile::tempdir().unwrap();
    let Some((m, path, text)) = job("plot_draws_the_card_on_every_kind", dir.path(), 30) else {
        return;
    };
    for fw in [Firmware::GrblHal, Firmware::FluidNc] {
        let _ = std::fs::remove_file(path_for(&path));
        let mut sim = Sim::new(config(&m, fw));
        sim.log_lines(true);
        let pty = PtySim::spawn(sim, 20.0).unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_autopen"))
            .args(["plot", path.to_str().unwrap(), "--port", pty.path()])
            .stdin(std::process::Stdio::null())
            .output()
            .unwrap();
        let sim = pty.stop().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{fw:?}: {err}");
        let sent: Vec<String> = autopen::gcode::parse::parse_program(&text, &path)
            .unwrap()
            .iter()
            .map(|l| l.text.clone())
            .collect();
        assert_eq!(sim.executed_lines().len(), sent.len(), "{fw:?}");
        assert!(Journal::read(&path_for(&path), &text).unwrap().complete);
        // grblHAL's 1 KiB buffer is used: more than classic GRBL's 128 bytes in flight
        if fw == Firmware::GrblHal {
            assert!(
                sim.stats().max_rx_fill > 128,
                "{fw:?}: {}",
                sim.stats().max_rx_fill
            );
        }
        assert_eq!(sim.stats().dropped_bytes, 0);
    }
}

#[test]
fn messages_during_a_job_are_shown_not_fatal() {
    let dir = tempfile::tempdir().unwrap();
    let Some((m, path, text)) = job("messages_during_a_job", dir.path(), 20) else {
        return;
    };
    for fw in KINDS {
        let mut sim = Sim::new(config(&m, fw));
        let line: &[u8] = match fw {
            // FluidNC logs in plain lines as well
            Firmware::FluidNc => b"[MSG:INFO: Probe pin low]\nHeap low: 2048 bytes free\n",
            _ => b"[MSG:Pgm End]\r\n",
        };
        sim.inject(Faults {
            noise: Some((30, line.to_vec())),
            ..Default::default()
        });
        let mut watch = Watch::default();
        let (_, report) = run(&mut sim, &m, &path, &text, &mut watch).unwrap();
        assert_eq!(report.outcome, Outcome::Completed, "{fw:?}");
        let shown = |s: &str| watch.messages.iter().any(|m| m.contains(s));
        match fw {
            Firmware::FluidNc => assert!(
                shown("Probe pin low") && shown("Heap low"),
                "{watch:?}",
                watch = watch.messages
            ),
            _ => assert!(shown("Pgm End"), "{fw:?}: {:?}", watch.messages),
        }
    }
}

#[test]
fn a_reset_mid_job_is_a_reset_on_every_firmware_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let Some((m, path, text)) = job("a_reset_mid_job", dir.path(), 30) else {
        return;
    };
    for fw in KINDS {
        let _ = std::fs::remove_file(path_for(&path));
        let mut sim = Sim::new(config(&m, fw));
        sim.inject(Faults {
            reset_after: Some(40),
            ..Default::default()
        });
        let (_, report) = run(&mut sim, &m, &path, &text, &mut Watch::default()).unwrap();
        assert!(
            matches!(report.outcome, Outcome::Reset | Outcome::Alarm(3)),
            "{fw:?}: {:?}",
            report.outcome
        );
        resume_to_the_end(&mut sim, &m, &path, &text, fw);
    }
}

/// Resume the interrupted job on `sim` (which keeps its state) to the end.
fn resume_to_the_end(sim: &mut Sim, m: &Machine, path: &Path, text: &str, fw: Firmware) {
    let prog = autopen::gcode::parse::parse_program(text, path).unwrap();
    let mut opts = options(m, path);
    opts.unlock = true;
    let mut link = SimLink::new(sim);
    let (_, report) =
        stream::resume_job(&mut link, &prog, &opts, (path, text), &mut Watch::default())
            .unwrap_or_else(|e| panic!("{fw:?}: resume: {e}"));
    assert_eq!(report.outcome, Outcome::Completed, "{fw:?}");
    assert!(Journal::read(&path_for(path), text).unwrap().complete);
}

#[test]
fn a_stalled_controller_is_reported_within_5_s_and_the_job_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let Some((m, path, text)) = job("a_stalled_controller", dir.path(), 30) else {
        return;
    };
    for fw in KINDS {
        for (name, faults) in [
            (
                "lines held while Idle",
                Faults {
                    stall_after: Some(40),
                    ..Default::default()
                },
            ),
            (
                "Run without movement",
                Faults {
                    freeze_after: Some(40),
                    ..Default::default()
                },
            ),
        ] {
            let _ = std::fs::remove_file(path_for(&path));
            let mut sim = Sim::new(config(&m, fw));
            sim.inject(faults);
            let r = run(&mut sim, &m, &path, &text, &mut Watch::default());
            let Err(DeviceError::Stalled { seen, held, .. }) = &r else {
                panic!("{fw:?} {name}: {r:?}");
            };
            // from the last progress: the fault (the last answer) or the end of motion
            let fault = sim.fault_time().unwrap();
            let last = fault.max(sim.stats().last_motion_end);
            let took = sim.now() - last;
            let msg = r.as_ref().unwrap_err().to_string();
            eprintln!("{fw:?} {name}: after {took:.2} s: {msg}");
            assert!(took < 5.0, "{fw:?} {name}: {took:.2} s");
            let want = if name.starts_with("Run") {
                "Run"
            } else {
                "Idle"
            };
            assert!(seen.starts_with(want), "{fw:?} {name}: {seen}");
            assert!(*held > 0 || want == "Run", "{fw:?} {name}");
            resume_to_the_end(&mut sim, &m, &path, &text, fw);
        }
    }
}

#[test]
fn a_tool_change_pauses_the_job_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let Some((m, path, text)) = job("a_tool_change_pauses", dir.path(), 10) else {
        return;
    };
    let mut lines: Vec<&str> = text.lines().collect();
    let mid = lines.len() / 2;
    lines.insert(mid, "M6 T2");
    let text = lines.join("\n") + "\n";
    let mut sim = Sim::new(config(&m, Firmware::GrblHal));
    let mut watch = Watch {
        resume_tool_change: true,
        ..Default::default()
    };
    let (_, report) = run(&mut sim, &m, &path, &text, &mut watch).unwrap();
    assert_eq!(report.outcome, Outcome::Completed);
    assert!(
        watch.states.contains(&MachineState::Tool),
        "{:?}",
        watch.states
    );
    assert!(
        watch.messages.iter().any(|m| m.contains("tool change")),
        "{:?}",
        watch.messages
    );
    assert!(sim.events().iter().any(|e| e.ends_with("tool change done")));
}

/// `autopen plot` (with `resume`'s arguments) on a pseudo-terminal served at `SPEEDUP`: stdout and
/// stderr, whether it succeeded, and the wall seconds from its start to its exit.
fn plot_on_pty(path: &Path, port: &str, resume: &[&str]) -> (bool, String, f64) {
    let start = std::time::Instant::now();
    let out = common::plot(path, port, false)
        .args(resume)
        .output()
        .unwrap();
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.success(), said, start.elapsed().as_secs_f64())
}

/// Plot seconds per wall second on the pseudo-terminal.
const SPEEDUP: f64 = 10.0;

/// Every kind of the GRBL family, each on a pseudo-terminal with `autopen plot` as a
/// child process, as a user runs it: its messages during a job are shown (not fatal);
/// a reset mid-job stops it as a reset and `--resume` finishes it; a stalled controller
/// is reported within 5 s of its last progress and `--resume` finishes it. Each finished
/// job executed every line of the program.
#[test]
fn over_a_pty_each_kind_shows_messages_survives_a_reset_and_a_stall_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let Some((m, path, text)) = job("over_a_pty_each_kind", dir.path(), 30) else {
        return;
    };
    let lines = autopen::gcode::parse::parse_program(&text, &path)
        .unwrap()
        .len();
    for fw in KINDS {
        let message: &[u8] = match fw {
            Firmware::FluidNc => b"[MSG:INFO: Probe pin low]\nHeap low: 2048 bytes free\n",
            _ => b"[MSG:Pgm End]\r\n",
        };
        let cases = [
            (
                "messages",
                Faults {
                    noise: Some((30, message.to_vec())),
                    ..Default::default()
                },
            ),
            (
                "reset",
                Faults {
                    reset_after: Some(40),
                    ..Default::default()
                },
            ),
            (
                "stall",
                Faults {
                    stall_after: Some(40),
                    ..Default::default()
                },
            ),
        ];
        for (name, faults) in cases {
            let _ = std::fs::remove_file(path_for(&path));
            let mut sim = Sim::new(config(&m, fw));
            sim.log_lines(true);
            sim.inject(faults);
            let pty = PtySim::spawn(sim, SPEEDUP).unwrap();
            let (ok, said, took) = plot_on_pty(&path, pty.path(), &[]);
            eprintln!("{fw:?} {name}: {} ({took:.2} s)", said.trim());
            match name {
                "messages" => {
                    assert!(ok, "{fw:?} {name}: {said}");
                    for shown in ["Pgm End", "Probe pin low", "Heap low"] {
                        let sent = String::from_utf8_lossy(message).contains(shown);
                        assert_eq!(said.contains(shown), sent, "{fw:?}: {shown}: {said}");
                    }
                }
                "reset" => {
                    assert!(!ok, "{fw:?} {name}: {said}");
                    // a reset while moving is ALARM:3 first, on every firmware
                    assert!(
                        said.to_lowercase().contains("reset"),
                        "{fw:?} {name}: {said}"
                    );
                    assert!(said.contains("--resume"), "{fw:?} {name}: {said}");
                }
                _ => {
                    assert!(!ok, "{fw:?} {name}: {said}");
                    assert!(said.contains("makes no progress"), "{fw:?} {name}: {said}");
                    // from the last progress: the fault, or the end of the motion planned
                    let last = {
                        let sim = pty.sim();
                        let sim = sim.lock().unwrap();
                        sim.fault_time().unwrap().max(sim.stats().last_motion_end)
                    };
                    let after = took - last / SPEEDUP;
                    assert!(
                        after < 5.0 + 1.0,
                        "{fw:?}: reported {after:.2} s after the stall"
                    );
                }
            }
            if !ok {
                // as the error's help says: clear the alarm a reset left, and go on
                let resume: &[&str] = match name {
                    "reset" => &["--resume", "--unlock"],
                    _ => &["--resume"],
                };
                let (ok, again, _) = plot_on_pty(&path, pty.path(), resume);
                assert!(ok, "{fw:?} {name}: resume: {again}");
            }
            let sim = pty.stop().unwrap();
            assert!(Journal::read(&path_for(&path), &text).unwrap().complete);
            // every line executed once, in order, over the interruption and the resume
            // (the resume's preamble and the lines before the stop aside)
            let executed = sim.executed_lines().len();
            assert!(
                executed >= lines,
                "{fw:?} {name}: {executed} of {lines} lines"
            );
            // (a stuck controller's full buffer loses what the resume asks before it
            // resets it)
            if name != "stall" {
                assert_eq!(sim.stats().dropped_bytes, 0, "{fw:?} {name}");
            }
        }
    }
}
