//! The simulated controller on its own: status reports, planner stalls, G4 P0, alarms,
//! jogging, and the Marlin and Z-pen variants.

use autopen::device::grbl::{self, MachineState, Response};
use autopen::device::link::{LineReader, Link};
use autopen::device::profile;
use autopen::device::sim::{Sim, SimConfig, SimLink};
use autopen::device::stream::{self, Outcome, StreamOptions};
use autopen::gcode::parse::parse_program;
use autopen::machine::Machine;
use std::path::Path;
use std::time::Duration;

fn read_all(link: &mut SimLink, reader: &mut LineReader, secs: f64) -> Vec<String> {
    let end = link.now() + secs;
    let mut out = Vec::new();
    while let Some(l) = reader.read_until(link, end).unwrap() {
        out.push(l);
    }
    out
}

/// Send real-time bytes and read the one line they answer with (a status report).
fn ask(link: &mut SimLink, reader: &mut LineReader, bytes: &[u8]) -> String {
    link.write(bytes).unwrap();
    reader
        .read_line(link, Duration::from_secs(1))
        .unwrap()
        .unwrap()
}

#[test]
fn status_reports_in_grbl_format_through_run_hold_and_idle() {
    let mut sim = Sim::new(SimConfig::default());
    let mut link = SimLink::new(&mut sim);
    let mut r = LineReader::new();
    let banner = read_all(&mut link, &mut r, 0.1);
    assert_eq!(banner, vec!["Grbl 1.1h ['$' for help]".to_string()]);
    link.write(b"G1 X100 F3000\n").unwrap();
    read_all(&mut link, &mut r, 0.5);
    let l = ask(&mut link, &mut r, b"?");
    // e.g. <Run|MPos:24.013,0.000,0.000|FS:3000,0|WCO:0.000,0.000,0.000>
    assert!(l.starts_with("<Run|MPos:"), "{l}");
    assert!(l.contains("|FS:3000,0"), "{l}");
    let Response::Status(s) = grbl::parse_response(&l) else {
        panic!("{l}")
    };
    let x = s.mpos.unwrap()[0];
    assert!(x > 20.0 && x < 30.0, "{x}");
    let l = ask(&mut link, &mut r, b"!?");
    assert!(l.starts_with("<Hold:1|"), "{l}");
    read_all(&mut link, &mut r, 0.5);
    let l = ask(&mut link, &mut r, b"?");
    assert!(l.starts_with("<Hold:0|") && l.contains("|FS:0,0"), "{l}");
    link.write(b"~").unwrap();
    read_all(&mut link, &mut r, 3.0);
    let l = ask(&mut link, &mut r, b"?");
    assert!(l.starts_with("<Idle|MPos:100.000,0.000,0.000"), "{l}");
}

#[test]
fn oks_stall_while_the_planner_is_full_and_g4_p0_waits_for_motion() {
    let mut sim = Sim::new(SimConfig::default());
    let mut link = SimLink::new(&mut sim);
    let mut r = LineReader::new();
    read_all(&mut link, &mut r, 0.1);
    // 20 slow 10 mm moves, 12 bytes each: all fit in the 128-byte buffer at once... in two
    // halves so the receive buffer itself never overflows
    let moves: Vec<String> = (1..=20).map(|i| format!("G1X{}F600\n", i * 10)).collect();
    for m in &moves[..10] {
        link.write(m.as_bytes()).unwrap();
    }
    let oks = read_all(&mut link, &mut r, 0.2);
    assert_eq!(oks.len(), 10);
    for m in &moves[10..] {
        link.write(m.as_bytes()).unwrap();
    }
    let oks = read_all(&mut link, &mut r, 0.2);
    // the 15 blocks are full: five lines wait (each 10 mm move takes 1 s)
    assert_eq!(oks.len(), 5, "{oks:?}");
    let oks = read_all(&mut link, &mut r, 2.0);
    assert_eq!(oks.len(), 2, "{oks:?}");
    link.write(b"G4P0\n").unwrap();
    let t0 = link.now();
    let mut reader_done = None;
    while reader_done.is_none() {
        let l = r.read_line(&mut link, Duration::from_secs(60)).unwrap();
        if l.as_deref() == Some("ok") {
            let n = link.sim().stats().ok;
            if n == 21 {
                reader_done = Some(link.now());
            }
        }
    }
    let t = reader_done.unwrap() - t0;
    assert!(
        t > 10.0,
        "G4 P0 answered after {t} s, before motion finished"
    );
    assert_eq!(link.sim().state(), MachineState::Idle);
}

#[test]
fn reset_during_motion_is_alarm_3_and_locks_gcode() {
    let mut sim = Sim::new(SimConfig::default());
    let mut link = SimLink::new(&mut sim);
    let mut r = LineReader::new();
    read_all(&mut link, &mut r, 0.1);
    link.write(b"M3S1000\nG1X50F1000\n").unwrap();
    read_all(&mut link, &mut r, 0.5);
    link.write(&[grbl::SOFT_RESET]).unwrap();
    let lines = read_all(&mut link, &mut r, 0.2);
    assert_eq!(lines[0], "ALARM:3");
    assert!(lines.iter().any(|l| l.starts_with("Grbl 1.1h")));
    assert!(lines.iter().any(|l| l == "[MSG:'$H'|'$X' to unlock]"));
    assert!(
        !link.sim().pen_is_down(),
        "reset turns the spindle (pen) off"
    );
    link.write(b"G1X10F1000\n").unwrap();
    assert_eq!(
        read_all(&mut link, &mut r, 0.1),
        vec!["error:9".to_string()]
    );
    link.write(b"$X\n").unwrap();
    assert_eq!(
        read_all(&mut link, &mut r, 0.1),
        vec!["[MSG:Caution: Unlocked]".to_string(), "ok".to_string()]
    );
    // partial stroke up to the reset was captured
    let ink = link.sim().drawing();
    assert_eq!(ink.strokes.len(), 1);
    let end = *ink.strokes[0].points.last().unwrap();
    assert!(end.x > 1.0 && end.x < 50.0, "{end:?}");
}

#[test]
fn jogging_with_limits_and_cancel() {
    let mut sim = Sim::new(SimConfig::default());
    let mut link = SimLink::new(&mut sim);
    let mut r = LineReader::new();
    read_all(&mut link, &mut r, 0.1);
    link.write(b"$J=G91X1000F1000\n").unwrap();
    assert_eq!(
        read_all(&mut link, &mut r, 0.1),
        vec!["error:15".to_string()]
    );
    link.write(b"$J=G91X100F1000\n").unwrap();
    assert_eq!(read_all(&mut link, &mut r, 0.5), vec!["ok".to_string()]);
    let l = ask(&mut link, &mut r, b"?");
    assert!(l.starts_with("<Jog|"), "{l}");
    link.write(b"G1X1F100\n").unwrap();
    assert_eq!(
        read_all(&mut link, &mut r, 0.1),
        vec!["error:9".to_string()]
    );
    link.write(&[grbl::JOG_CANCEL]).unwrap();
    read_all(&mut link, &mut r, 1.0);
    assert_eq!(link.sim().state(), MachineState::Idle);
    let x = link.sim().position()[0];
    assert!(x > 5.0 && x < 20.0, "stopped early at {x}");
    link.write(b"$J=G91X100\n").unwrap();
    assert_eq!(
        read_all(&mut link, &mut r, 0.1),
        vec!["error:22".to_string()]
    );
    link.write(b"$J=G91M3X1F100\n").unwrap();
    assert_eq!(
        read_all(&mut link, &mut r, 0.1),
        vec!["error:16".to_string()]
    );
}

fn plot_on(machine: &str, gcode: &str) -> (Sim, stream::StreamReport) {
    let m = Machine::load(machine).unwrap();
    let mut sim = Sim::new(profile::sim_config(&m));
    let prog = parse_program(gcode, Path::new("t.gcode")).unwrap();
    let opts = StreamOptions {
        dialect: profile::dialect(&m),
        pen: profile::pen_commands(&m),
        ..Default::default()
    };
    let r = {
        let mut link = SimLink::new(&mut sim);
        if m.homing && opts.dialect == autopen::device::sim::Dialect::Grbl {
            // a machine with homing starts locked: home it first, as `autopen home` does
            let mut reader = LineReader::new();
            let e = stream::connect(&mut link, &mut reader, &opts).unwrap_err();
            assert!(e.to_string().contains("ALARM"), "{e}");
            stream::send_commands(&mut link, &mut reader, &["$H".to_string()], 60.0).unwrap();
        }
        stream::run_job(&mut link, &prog, &opts, None, &mut stream::Quiet)
            .unwrap()
            .1
    };
    (sim, r)
}

fn square(m: &Machine) -> String {
    let p = profile::pen_commands(m);
    let mut g = String::from("G21\nG90\n");
    for l in &p.up {
        g.push_str(l);
        g.push('\n');
    }
    let to = m.bed_to_machine();
    let at = |x: f64, y: f64| {
        let p = to.apply(autopen::geom::Point::new(x, y));
        format!("X{:.3} Y{:.3}", p.x, p.y)
    };
    g.push_str(&format!("G0 {}\n", at(10.0, 10.0)));
    for l in &p.down {
        g.push_str(l);
        g.push('\n');
    }
    g.push_str(&format!(
        "G1 {} F2000\nG1 {}\nG1 {}\nG1 {}\n",
        at(30.0, 10.0),
        at(30.0, 30.0),
        at(10.0, 30.0),
        at(10.0, 10.0)
    ));
    for l in &p.up {
        g.push_str(l);
        g.push('\n');
    }
    g.push_str(&format!("G0 {}\n", at(0.0, 0.0)));
    g
}

#[test]
fn marlin_and_z_pen_machines_draw_the_square() {
    for name in ["marlin-servo", "grbl-z", "grbl-servo"] {
        let m = Machine::load(name).unwrap();
        let g = square(&m);
        let longest = g
            .lines()
            .map(|l| l.replace(' ', "").len() + 1)
            .max()
            .unwrap();
        let (sim, r) = plot_on(name, &g);
        assert_eq!(r.outcome, Outcome::Completed, "{name}");
        let ink = sim.drawing();
        assert_eq!(ink.strokes.len(), 1, "{name}: {:?}", ink.strokes);
        assert_eq!(ink.strokes[0].points.len(), 5, "{name}");
        assert!((sim.stats().draw_mm - 80.0).abs() < 1e-6, "{name}");
        assert_eq!(sim.stats().pen_lifts, 1, "{name}");
        if name == "marlin-servo" {
            assert!(
                r.max_unacked <= longest,
                "Marlin is streamed one line at a time"
            );
            // Marlin's G4 P is milliseconds: two 0.2/0.15 s dwells, not minutes
            assert!(r.plot_time < 10.0, "{}", r.plot_time);
        }
    }
}

#[test]
fn arcs_inches_and_offsets() {
    let g = "G21 G90\nG10 L20 P1 X0 Y0\nG0 X50 Y50\nG92 X0 Y0\nM3 S1000\n\
             G2 X20 Y0 I10 J0 F1200\nG3 X0 Y0 I-10 J0\nM5\nG20\nG0 X1 Y1\n";
    let (sim, r) = plot_on("grbl-servo", g);
    assert_eq!(r.outcome, Outcome::Completed);
    let ink = sim.drawing();
    assert_eq!(ink.strokes.len(), 1);
    let pts = &ink.strokes[0].points;
    assert!(
        pts.len() > 50,
        "arcs are split into short segments: {}",
        pts.len()
    );
    // a full circle of radius 10 around machine (60, 50)
    for p in pts {
        let d = ((p.x - 60.0).powi(2) + (p.y - 50.0).powi(2)).sqrt();
        assert!((d - 10.0).abs() < 0.01, "{p:?} is {d} from the centre");
    }
    // clockwise from the leftmost point goes over the top first (machine y up)
    assert!(pts[pts.len() / 4].y > 59.0, "{:?}", pts[pts.len() / 4]);
    assert!((sim.stats().draw_mm - 2.0 * std::f64::consts::PI * 10.0).abs() < 0.05);
    // G20: 1 inch from the G92 origin
    let p = sim.position();
    assert!(
        (p[0] - 75.4).abs() < 1e-6 && (p[1] - 75.4).abs() < 1e-6,
        "{p:?}"
    );
}
