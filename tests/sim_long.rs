//! Long programs driven straight into the simulator from library code (no streamer, no
//! CLI): a whole page of real handwriting as G-code, faired, simplified and with arcs, sent
//! with character counting and with send-wait by a minimal host loop around
//! `Sim::advance_to`. Every line must be acknowledged, the clock must keep moving, and the
//! drawing must come out whole.

mod gcode_support;

use autopen::device::link::LineReader;
use autopen::device::profile;
use autopen::device::sim::Sim;
use autopen::gcode::emit::{EmitOptions, emit};
use autopen::geom::Point;
use autopen::ink::Page;
use autopen::machine::Machine;
use std::collections::VecDeque;

const A5: Page = Page {
    width: 148.0,
    height: 210.0,
};

/// Send `lines` to `sim` with character counting (`window` bytes, 128 for GRBL) or one at
/// a time (`window` 0), reading answers with `advance_to(…, true)`. Returns the virtual
/// time when the last line was acknowledged. Panics, with the simulator's state, when the
/// clock stops moving while lines are outstanding (the stall this test guards against).
fn drive(sim: &mut Sim, lines: &[String], window: usize) -> f64 {
    let mut reader = LineReader::new();
    // the banner
    let end = sim.now() + 2.0;
    while sim.now() < end {
        sim.advance_to(end, true);
        reader.push(&sim.host_read());
        if reader.next_line().is_some_and(|l| l.starts_with("Grbl")) {
            break;
        }
    }
    let mut inflight: VecDeque<usize> = VecDeque::new();
    let (mut used, mut next, mut acked) = (0usize, 0usize, 0usize);
    let mut calls_without_progress = 0u32;
    while acked < lines.len() {
        while next < lines.len() {
            let len = lines[next].len() + 1;
            let fits = inflight.is_empty() || (window > 0 && used + len <= window);
            if !fits {
                break;
            }
            sim.host_write(format!("{}\n", lines[next]).as_bytes());
            inflight.push_back(len);
            used += len;
            next += 1;
        }
        let before = (sim.now(), acked);
        let target = sim.now() + 0.5;
        sim.advance_to(target, true);
        reader.push(&sim.host_read());
        while let Some(l) = reader.next_line() {
            if l == "ok" || l.starts_with("error:") {
                assert!(l == "ok", "line {}: {l}", acked + 1);
                used -= inflight.pop_front().expect("an answer for a line sent");
                acked += 1;
            }
        }
        if (sim.now(), acked) == before {
            calls_without_progress += 1;
            assert!(
                calls_without_progress < 1000,
                "stalled at t = {} s: {acked} of {} lines acknowledged, {} sent, state {:?}, rx {} bytes, quiet {}",
                sim.now(),
                lines.len(),
                next,
                sim.state(),
                sim.rx_fill(),
                sim.is_quiet()
            );
        } else {
            calls_without_progress = 0;
        }
    }
    sim.now()
}

#[test]
fn a_page_of_gcode_driven_straight_into_the_simulator_completes() {
    let Some(data) = autopen_eval::data::for_test("sim_long") else {
        return;
    };
    let ink = gcode_support::page_of_writer(&data, A5, 2.0);
    let m = Machine::load("grbl-servo").unwrap();
    let variants = [
        ("faired", true, false),
        ("simplified", false, false),
        ("arcs", false, true),
    ];
    for (name, fair, arcs) in variants {
        let opts = EmitOptions {
            offset: Point::new(0.0, 10.0),
            fair,
            arcs,
            ..Default::default()
        };
        let prog = emit(&ink, &m, &opts).unwrap();
        if arcs {
            assert!(prog.stats.arcs > 100, "{}", prog.stats);
        }
        let pure = Sim::estimate(profile::sim_config(&m), &prog.lines).time;
        for window in [128, 0] {
            let mut sim = Sim::new(profile::sim_config(&m));
            let t = drive(&mut sim, &prog.lines, window);
            sim.run_until_quiet(60.0);
            assert!(sim.is_quiet(), "{name}: not idle at the end");
            let st = sim.stats();
            assert_eq!(st.errors, 0);
            assert_eq!(st.dropped_bytes, 0);
            assert_eq!(st.ok as usize, prog.lines.len());
            assert_eq!(st.pen_lifts as usize, prog.stats.pen_lifts, "{name}");
            assert!(
                (st.draw_mm - prog.stats.draw_mm).abs() < 1e-3 * prog.stats.draw_mm,
                "{name}: drew {} of {} mm",
                st.draw_mm,
                prog.stats.draw_mm
            );
            // motion ends after the last acknowledgement; character counting keeps the
            // planner fed, close to the pure motion time
            let end = st.last_motion_end;
            assert!(
                end >= t && end >= 0.999 * pure,
                "{name}: {end} s, {t} s, {pure} s"
            );
            if window > 0 {
                assert!(end < 1.02 * pure, "{name}: {end} s against {pure} s");
            }
            eprintln!("{name}, window {window}: {end:.1} s (pure motion {pure:.1} s)");
        }
    }
}

/// The page's faired program (the longest: about 40,000 lines).
fn faired_page(m: &Machine) -> Option<Vec<String>> {
    let data = autopen_eval::data::for_test("sim_long")?;
    let ink = gcode_support::page_of_writer(&data, A5, 2.0);
    let opts = EmitOptions {
        offset: Point::new(0.0, 10.0),
        ..Default::default()
    };
    Some(emit(&ink, m, &opts).unwrap().lines)
}

#[test]
fn a_whole_program_put_on_the_wire_at_once_runs_to_the_end() {
    // A host with no flow control against a controller with a buffer big enough for the
    // whole program: the wire holds hundreds of kilobytes at first, and each planner
    // event must not scan them all.
    let m = Machine::load("grbl-servo").unwrap();
    let Some(lines) = faired_page(&m) else { return };
    let mut cfg = profile::sim_config(&m);
    cfg.rx_buffer = 1 << 24;
    let pure = Sim::estimate(cfg.clone(), &lines).time;
    let mut sim = Sim::new(cfg);
    let text: String = lines.iter().map(|l| format!("{l}\n")).collect();
    sim.host_write(text.as_bytes());
    sim.run_until_quiet(2.0 * pure);
    assert!(sim.is_quiet());
    assert_eq!(sim.stats().ok as usize, lines.len());
    assert_eq!(sim.stats().dropped_bytes, 0);
    let end = sim.stats().last_motion_end;
    assert!(
        end >= pure * 0.999 && end < pure * 1.01,
        "{end} s, {pure} s"
    );
}

#[test]
fn the_clock_moves_on_when_the_host_does_not_read() {
    let m = Machine::load("grbl-servo").unwrap();
    let mut sim = Sim::new(profile::sim_config(&m));
    // the banner is waiting, unread: stopping on output must not mean stopping at once
    sim.advance_to(0.5, false);
    assert!(sim.next_host_byte().is_some_and(|t| t <= sim.now()));
    sim.host_write(b"G21\nG90\nG0 X50 Y50\n");
    // each call stops at the next new byte (there are a few hundred to come) or after
    // 0.1 s; before, every call returned at once because of the unread banner
    let mut t = sim.now();
    let mut calls = 0;
    while t < 5.0 && calls < 10_000 {
        t = sim.advance_to(t + 0.1, true);
        calls += 1;
    }
    assert!(t >= 5.0, "the clock stalled at {t} s");
    assert_eq!(sim.position()[..2], [50.0, 50.0]);
    assert!(sim.stats().ok >= 3);
    // a time that is not a number runs nothing (it used to spin forever)
    assert_eq!(sim.advance_to(f64::NAN, true), t);
    sim.host_write(b"?");
    sim.advance_to(t + 0.1, false);
    let text = String::from_utf8(sim.host_read()).unwrap();
    assert!(text.starts_with("\r\nGrbl 1.1h"), "{text:?}");
    assert_eq!(text.matches("ok").count(), 3, "{text:?}");
    assert!(text.contains("<Idle|MPos:50.000,50.000"), "{text:?}");
}
