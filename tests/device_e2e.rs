//! End to end: real handwriting (UNIPEN) → G-code from the emitter → streamed by autopen
//! through a real pseudo-terminal with the `serialport` crate into the simulator, which
//! draws what was intended, every line once and in order.

use autopen::device::link::LineReader;
use autopen::device::port::SerialLink;
use autopen::device::profile;
use autopen::device::sim::Sim;
use autopen::device::sim::pty::PtySim;
use autopen::device::stream::{self, Outcome, StreamOptions};
use autopen::gcode::parse::parse_program;
use autopen::geom::Point;
use autopen::geom::polyline::point_polyline_distance;
use autopen::machine::Machine;
use std::path::Path;

fn within(points: &[Point], strokes: &[Vec<Point>], tol: f64) -> f64 {
    points
        .iter()
        .map(|&p| {
            strokes
                .iter()
                .map(|s| point_polyline_distance(p, s))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
        .max(if points.is_empty() { tol * 2.0 } else { 0.0 })
}

#[test]
fn real_handwriting_through_a_pty_draws_what_was_intended() {
    let Some(data) = autopen_eval::data::for_test("real_handwriting_through_a_pty") else {
        return;
    };
    let file = data.join("unipen/data/8/ceb/Butsch.dat");
    let read = autopen::ink::unipen::read_file(&file, &Default::default()).unwrap();
    let mut ink = read.inks[0].clone();
    let b = ink.bounds();
    ink.transform(&autopen::geom::Affine::translate(Point::new(
        -b.min.x, -b.min.y,
    )));
    let machine = Machine::load("grbl-servo").unwrap();
    let opts = autopen::gcode::EmitOptions {
        offset: Point::new(30.0, 40.0),
        ..Default::default()
    };
    let program = autopen::gcode::emit(&ink, &machine, &opts).unwrap();
    let text = program.to_string();
    let prog = parse_program(&text, Path::new("Butsch.gcode")).unwrap();

    let mut sim = Sim::new(profile::sim_config(&machine));
    sim.log_lines(true);
    let served = PtySim::spawn(sim, 40.0).unwrap();
    let sopts = StreamOptions {
        pen: profile::pen_commands(&machine),
        banner_timeout: 1.0,
        ..Default::default()
    };
    let report = {
        let mut link = SerialLink::open(served.path(), machine.baud).unwrap();
        stream::run_job(&mut link, &prog, &sopts, None, &mut stream::Quiet)
            .unwrap()
            .1
    };
    let sim = served.stop().unwrap();
    assert_eq!(report.outcome, Outcome::Completed);
    assert!(report.max_unacked <= 128);
    // no line lost, duplicated or reordered
    let sent: Vec<String> = prog.iter().map(|l| l.text.clone()).collect();
    assert_eq!(sim.executed_lines(), &sent[..]);
    assert_eq!(sim.stats().errors, 0);
    assert_eq!(sim.stats().dropped_bytes, 0);
    // the drawing is the ink, placed on the machine, within the emitter's tolerance
    let to_machine = machine.page_to_machine(opts.offset);
    let intended: Vec<Vec<Point>> = ink
        .strokes
        .iter()
        .map(|s| s.points.iter().map(|&p| to_machine.apply(p)).collect())
        .collect();
    let drawn = sim.drawing();
    let drawn_strokes: Vec<Vec<Point>> = drawn.strokes.iter().map(|s| s.points.clone()).collect();
    let tol = machine.tolerance + machine.rounding_error() + 1e-6;
    let all_drawn: Vec<Point> = drawn_strokes.iter().flatten().copied().collect();
    let all_intended: Vec<Point> = intended.iter().flatten().copied().collect();
    let d1 = within(&all_drawn, &intended, tol);
    let d2 = within(&all_intended, &drawn_strokes, tol);
    assert!(d1 <= tol, "drawn strays {d1} mm from the ink");
    assert!(d2 <= tol, "ink missed by {d2} mm");
    assert_eq!(sim.stats().pen_lifts as usize, program.stats.pen_lifts);
    assert!((sim.stats().draw_mm - program.stats.draw_mm).abs() < 0.5);
}

#[test]
fn a_missing_port_gives_a_one_line_error() {
    let e = SerialLink::open("/dev/autopen-missing-port", 115_200)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.starts_with("/dev/autopen-missing-port: cannot open serial port"),
        "{e}"
    );
    assert_eq!(e.lines().count(), 1);
}

#[test]
fn a_silent_pty_is_not_a_controller() {
    // a pseudo-terminal that nobody answers on
    let pty = autopen::device::sim::pty::Pty::open().unwrap();
    let mut link = SerialLink::open(pty.path(), 115_200).unwrap();
    let opts = StreamOptions {
        banner_timeout: 0.3,
        ..Default::default()
    };
    let e = stream::connect(&mut link, &mut LineReader::new(), &opts)
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a plotter controller"), "{e}");
    assert!(e.contains("no 'Grbl 1.1' banner"), "{e}");
    assert_eq!(e.lines().count(), 1);
}
