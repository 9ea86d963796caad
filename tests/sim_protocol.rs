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

/// A square spiral of pen-down strokes with pen lifts, as simple G-code.
fn program(strokes: usize) -> String {
    let mut g = String::from("G21\nG90\nM5\nG4 P0.1\n");
    for k in 0..strokes {
        let x0 = 10.0 + (k % 10) as f64 * 12.0;
        let y0 = 10.0 + (k / 10) as f64 * 12.0;
        g.push_str(&format!("G0 X{x0:.3} Y{y0:.3}\nM3 S1000\nG4 P0.1\n"));
        for i in 1..=40 {
            let a = i as f64 * 0.3;
            let r = 0.1 * i as f64;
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
