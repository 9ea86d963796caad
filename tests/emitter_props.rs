//! Property tests of the G-code emitter's safety invariants, over random strokes (inside
//! the page, exactly on its edges, a hair inside them, and beyond them), random tolerances
//! within what the profile allows, all three built-in profiles, arcs on or off, fairing on
//! or off: every move stays in the work area, the pen is up at the start and at the end,
//! travel happens only with the pen up, strokes further apart than the join gap are never
//! joined with the pen down, no command is redundant; and ink beyond the work area is an
//! error naming the stroke.

mod gcode_support;

use autopen::gcode::emit::{EmitOptions, Program, emit};
use autopen::geom::Point;
use autopen::ink::{Ink, Stroke};
use autopen::machine::{MAX_JOIN_GAP, MAX_TOLERANCE, Machine};
use gcode_support::replay;
use proptest::prelude::*;

const PROFILES: [&str; 3] = ["grbl-servo", "grbl-z", "marlin-servo"];

/// A coordinate along an axis of length `len`: anywhere, on either edge, within a tenth
/// of a millimetre inside an edge, or (when `beyond`) up to a millimetre outside.
fn coord(len: f64, beyond: bool) -> BoxedStrategy<f64> {
    let mut options = vec![
        (6, (0.0..len).boxed()),
        (2, prop_oneof![Just(0.0), Just(len)].boxed()),
        (
            2,
            (0.0..0.1f64)
                .prop_flat_map(move |d| prop_oneof![Just(d), Just(len - d)])
                .boxed(),
        ),
    ];
    if beyond {
        options.push((
            1,
            (0.001..1.0f64)
                .prop_flat_map(move |d| prop_oneof![Just(-d), Just(len + d)])
                .boxed(),
        ));
    }
    proptest::strategy::Union::new_weighted(options).boxed()
}

/// Strokes of 1 to 25 points, each a random walk (steps up to 3 mm) from a random start,
/// kept on the page unless `beyond`; some points are pushed onto the edges.
fn strokes(w: f64, h: f64, beyond: bool) -> impl Strategy<Value = Vec<Vec<Point>>> {
    let start = (coord(w, beyond), coord(h, beyond));
    let steps = prop::collection::vec((-3.0..3.0f64, -3.0..3.0f64, 0..8u8), 0..25);
    let stroke = (start, steps).prop_map(move |((x, y), steps)| {
        let mut p = Point::new(x, y);
        let mut out = vec![p];
        for (dx, dy, edge) in steps {
            p = Point::new(p.x + dx, p.y + dy);
            if !beyond {
                p = Point::new(p.x.clamp(0.0, w), p.y.clamp(0.0, h));
            }
            // now and then a point exactly on an edge
            match edge {
                0 => p.x = 0.0,
                1 => p.y = h,
                _ => {}
            }
            out.push(p);
        }
        out
    });
    prop::collection::vec(stroke, 1..6)
}

fn machine(i: usize) -> Machine {
    Machine::builtin(PROFILES[i])
        .expect("profile exists")
        .expect("profile is valid")
}

/// The number of pen-down paths the emitter must draw: one per stroke, less the strokes
/// that start within the join gap of where the previous one ended.
fn expected_paths(ink: &Ink, m: &Machine, tol: f64) -> usize {
    let gap = (tol - m.rounding_error()).min(MAX_JOIN_GAP);
    let map = m.page_to_machine(Point::ZERO);
    let mut paths = 0;
    let mut last: Option<Point> = None;
    for s in ink.strokes.iter().filter(|s| !s.points.is_empty()) {
        let first = map.apply(s.points[0]);
        if !last.is_some_and(|l| l.dist(first) <= gap) {
            paths += 1;
        }
        last = Some(map.apply(*s.points.last().expect("not empty")));
    }
    paths
}

/// Check every invariant on an emitted program.
fn check(prog: &Program, m: &Machine, ink: &Ink, tol: f64) -> Result<(), TestCaseError> {
    // replay asserts that no travel (G0) happens with the pen down
    let r = replay(&prog.lines, m);
    let area = m.work_area();
    let eps = 1e-9;
    prop_assert!(
        r.bounds.is_empty()
            || (r.bounds.min.x >= area.min.x - eps
                && r.bounds.min.y >= area.min.y - eps
                && r.bounds.max.x <= area.max.x + eps
                && r.bounds.max.y <= area.max.y + eps),
        "moves reach {:?}, the work area is {:?}",
        r.bounds,
        area
    );
    prop_assert_eq!(
        r.pen.first(),
        Some(&false),
        "the job must start with the pen up"
    );
    prop_assert_eq!(
        r.pen.last(),
        Some(&false),
        "the job must end with the pen up"
    );
    // the first pen command comes before any move
    let first_pen = prog.lines.iter().position(|l| *l == m.pen.up[0]);
    let first_move = prog
        .lines
        .iter()
        .position(|l| l.contains('X') && l.starts_with('G'));
    if let (Some(p), Some(mv)) = (first_pen, first_move) {
        prop_assert!(p < mv, "a move before the first pen-up");
    }
    // no redundant pen command: strictly alternating
    for w in r.pen.windows(2) {
        prop_assert_ne!(w[0], w[1], "redundant pen command");
    }
    prop_assert_eq!(
        prog.stats.pen_lifts,
        expected_paths(ink, m, tol),
        "separate strokes joined with the pen down (or split needlessly)"
    );
    // no redundant move: none to where the pen already is, no repeated line of motion
    let mut pos: Option<(String, String)> = None;
    for l in &prog.lines {
        let word = |c: char| l.split_whitespace().find(|w| w.starts_with(c));
        if let (Some(x), Some(y)) = (word('X'), word('Y')) {
            let here = Some((x.to_string(), y.to_string()));
            prop_assert_ne!(&pos, &here, "zero-length move {}", l);
            pos = here;
        }
    }
    Ok(())
}

fn options(tol: f64, arcs: bool, fair: bool) -> EmitOptions {
    EmitOptions {
        tolerance: Some(tol),
        arcs,
        fair,
        ..Default::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    /// Ink on the page (edges included) gives a program that keeps every invariant.
    #[test]
    fn programs_keep_the_machine_safe(
        profile in 0..3usize,
        tol_share in 0.0..1.0f64,
        arcs: bool,
        fair: bool,
        raw in (0..3usize).prop_flat_map(|i| {
            let m = machine(i);
            strokes(m.area.width, m.area.height, false)
        }),
    ) {
        let m = machine(profile);
        let lo = m.rounding_error() * 1.5;
        let tol = lo + tol_share * (MAX_TOLERANCE - lo);
        let mut ink = Ink::new();
        for s in raw {
            // strokes drawn for another profile's page are clamped onto this one's
            let pts = s
                .into_iter()
                .map(|p| Point::new(p.x.min(m.area.width), p.y.min(m.area.height)))
                .collect();
            ink.strokes.push(Stroke::new(pts));
        }
        let prog = emit(&ink, &m, &options(tol, arcs, fair))
            .map_err(|e| TestCaseError::fail(format!("{e}")))?;
        check(&prog, &m, &ink, tol)?;
    }

    /// Ink beyond the work area is refused, naming a stroke; ink inside is accepted.
    #[test]
    fn ink_beyond_the_edge_is_an_error_naming_the_stroke(
        profile in 0..3usize,
        arcs: bool,
        raw in strokes(220.0, 220.0, true),
    ) {
        let m = machine(profile);
        let mut ink = Ink::new();
        for s in raw {
            ink.strokes.push(Stroke::new(s));
        }
        let outside = ink.strokes.iter().flat_map(|s| &s.points).any(|p| {
            p.x < 0.0 || p.y < 0.0 || p.x > m.area.width || p.y > m.area.height
        });
        match emit(&ink, &m, &options(m.tolerance, arcs, true)) {
            Ok(prog) => {
                prop_assert!(!outside, "ink beyond the edge was accepted");
                check(&prog, &m, &ink, m.tolerance)?;
            }
            Err(e) => {
                prop_assert!(outside, "ink inside refused: {}", e);
                prop_assert!(e.to_string().contains("stroke "), "{}", e);
            }
        }
    }
}
