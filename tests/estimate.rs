//! The plot-time estimate against the plot measured on the simulated GRBL 1.1: a page of
//! scoh's handwriting (shared UNIPEN data) emitted for grbl-servo, streamed by the real
//! streamer (character counting) over the simulator's modelled wire (10 bits a byte at the
//! baud rate, half the latency each way, the 128-byte receive buffer, `ok` once a line is
//! planned in the 15-block planner). The estimate (`Sim::estimate`, behind
//! `PlotJob::estimate`) models the same serial line, so it stays within 2 % of the
//! measured time even at a baud rate where the wire starves the planner and an estimate
//! of an ideal link is far off.

#[path = "gcode_support/mod.rs"]
mod gcode_support;

use autopen::device::profile;
use autopen::device::sim::{Sim, SimLink};
use autopen::device::stream::{self, Flow, Outcome, StreamOptions};
use autopen::gcode::emit::{EmitOptions, emit};
use autopen::gcode::parse::parse_program;
use autopen::geom::Point;
use autopen::ink::Page;
use autopen::machine::Machine;

/// Seconds the real streamer takes to plot `text` on the simulator at `baud`.
fn streamed(m: &Machine, text: &str, baud: u32) -> f64 {
    let prog = parse_program(text, std::path::Path::new("page.gcode")).unwrap();
    let mut cfg = profile::sim_config(m);
    cfg.baud = baud;
    let mut sim = Sim::new(cfg);
    let opts = StreamOptions {
        flow: Flow::CharacterCounting,
        pen: profile::pen_commands(m),
        ..Default::default()
    };
    let report = {
        let mut link = SimLink::new(&mut sim);
        stream::run_job(&mut link, &prog, &opts, None, &mut stream::Quiet)
            .unwrap()
            .1
    };
    assert_eq!(report.outcome, Outcome::Completed);
    assert_eq!(sim.stats().errors, 0);
    report.plot_time
}

#[test]
fn the_estimate_is_within_two_percent_of_the_streamed_plot_at_any_baud_rate() {
    let Some(data) = autopen_eval::data::for_test("estimate") else {
        return;
    };
    let page = Page {
        width: 105.0,
        height: 74.0,
    };
    let ink = gcode_support::page_of_writer(&data, page, 2.0);
    let m = Machine::load("grbl-servo").unwrap();
    let opts = EmitOptions {
        offset: Point::new(0.0, 10.0),
        ..Default::default()
    };
    let prog = emit(&ink, &m, &opts).unwrap();
    assert!(prog.lines.len() > 2000, "{} lines", prog.lines.len());
    let text: String = prog.lines.iter().map(|l| format!("{l}\n")).collect();
    for baud in [115_200, 19_200] {
        let mut cfg = profile::sim_config(&m);
        cfg.baud = baud;
        // the emitter's lines, as `autopen batch` estimates them (with their spaces: the
        // estimate counts the bytes the streamer sends, without them)
        let estimate = Sim::estimate(cfg.clone(), &prog.lines).time;
        let measured = streamed(&m, &text, baud);
        let off = (estimate - measured) / measured;
        eprintln!(
            "{baud} baud: estimate {estimate:.2} s, streamed {measured:.2} s ({:+.2}%)",
            100.0 * off
        );
        assert!(
            off.abs() <= 0.02,
            "{baud} baud: {estimate} s against {measured} s"
        );
        if baud == 19_200 {
            // the wire starves the planner here: an ideal link's estimate is far off
            cfg.baud = u32::MAX;
            cfg.latency = 0.0;
            let ideal = Sim::estimate(cfg, &prog.lines).time;
            assert!(
                ideal < 0.9 * measured,
                "ideal {ideal} s, streamed {measured} s"
            );
        }
    }
}
