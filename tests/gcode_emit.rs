//! The G-code emitter on a page of real handwriting (kai words of the shared UNIPEN data):
//! fidelity of the plotted path, pen command discipline, line format, the mapping to each
//! profile's machine coordinates, and the work-area check.

mod gcode_support;

use autopen::gcode::emit::{EmitOptions, Program, emit};
use autopen::geom::Point;
use autopen::ink::{Ink, Page, Stroke};
use autopen::machine::{Corner, Machine};
use gcode_support::{SegmentIndex, page_of_handwriting, replay};

const A5: Page = Page {
    width: 148.0,
    height: 210.0,
};

fn page() -> Option<Ink> {
    let data = autopen_eval::data::for_test("gcode_emit")?;
    let ink = page_of_handwriting(&data, A5, 2.0);
    assert!(ink.strokes.len() > 300, "{} strokes", ink.strokes.len());
    Some(ink)
}

fn builtin(name: &str) -> Machine {
    Machine::builtin(name)
        .expect("profile exists")
        .expect("profile is valid")
}

/// Every input point lies within `tol` of the plotted path, every plotted point within
/// `tol` of the ink, the pen alternates, no move stands still, lines are well formed.
fn check_program(ink: &Ink, m: &Machine, opts: &EmitOptions, prog: &Program, tol: f64) {
    let r = replay(&prog.lines, m);
    // Pen discipline: one lift in the header, then strictly down/up pairs, ending up.
    assert_eq!(r.pen.first(), Some(&false));
    for w in r.pen.windows(2) {
        assert_ne!(w[0], w[1], "redundant pen command");
    }
    assert_eq!(r.pen.last(), Some(&false));
    assert_eq!(r.pen.iter().filter(|&&d| d).count(), prog.stats.pen_lifts);
    // Lines: short, no trailing blanks, no more decimals than the profile's precision.
    let mut prev: Option<(String, String)> = None;
    for l in &prog.lines {
        assert!(l.len() <= 80, "{l}");
        assert_eq!(l.trim_end(), l, "trailing blank in {l:?}");
        assert!(l.is_ascii());
        for w in l.split_whitespace().skip(1) {
            if let Some((_, frac)) = w.split_once('.') {
                assert!(frac.len() <= m.precision as usize, "{l}");
            }
        }
        let xy = |l: &str| {
            let x = l.split_whitespace().find(|w| w.starts_with('X'))?;
            let y = l.split_whitespace().find(|w| w.starts_with('Y'))?;
            Some((x.to_string(), y.to_string()))
        };
        if let Some(t) = xy(l) {
            assert_ne!(prev.as_ref(), Some(&t), "zero-length move {l}");
            prev = Some(t);
        }
    }
    // Fidelity, both ways, in machine coordinates.
    let map = m.page_to_machine(opts.offset);
    let strokes: Vec<Vec<Point>> = ink
        .strokes
        .iter()
        .map(|s| s.points.iter().map(|&p| map.apply(p)).collect())
        .collect();
    let drawn = SegmentIndex::new(&r.paths, 1.0);
    for (si, s) in strokes.iter().enumerate() {
        for (pi, &p) in s.iter().enumerate() {
            let d = drawn.distance(p);
            assert!(
                d <= tol + 1e-9,
                "stroke {si} point {pi}: {d} mm from the plotted path"
            );
        }
    }
    let wanted = SegmentIndex::new(&strokes, 1.0);
    for path in &r.paths {
        for &p in path {
            let d = wanted.distance(p);
            assert!(
                d <= tol + 1e-9,
                "plotted point {p:?} is {d} mm from the ink"
            );
        }
    }
    let n_drawn: usize = r.paths.iter().map(|p| p.len().saturating_sub(1)).sum();
    if !opts.arcs {
        assert_eq!(n_drawn, prog.stats.segments);
    }
    // Parked at the end.
    assert_eq!(r.end, Some(m.park_point()));
}

#[test]
fn handwriting_is_plotted_within_tolerance_on_every_profile() {
    let Some(ink) = page() else { return };
    for name in Machine::builtin_names() {
        let m = builtin(name);
        // Faired (the default) and as the ink is.
        for fair in [true, false] {
            let opts = EmitOptions {
                offset: Point::new(20.0, 5.0),
                fair,
                ..Default::default()
            };
            let prog = emit(&ink, &m, &opts).unwrap();
            check_program(&ink, &m, &opts, &prog, m.tolerance);
            let (segments, points) = (prog.stats.segments, ink.point_count());
            if fair {
                // Curves become short moves, but not without bound: a few per sample.
                assert!(
                    segments < 3 * points,
                    "{name}: {segments} for {points} points"
                );
            } else {
                // Simplification removes a good part of the tablet's samples.
                assert!(
                    segments * 10 < points * 7,
                    "{name}: {segments} segments for {points} points"
                );
            }
            // Deterministic.
            assert_eq!(emit(&ink, &m, &opts).unwrap().to_string(), prog.to_string());
        }
    }
}

#[test]
fn fairing_makes_handwriting_plot_faster() {
    use autopen::device::{profile, sim::Sim};
    let Some(ink) = page() else { return };
    let m = builtin("grbl-servo");
    let time = |fair: bool| {
        let opts = EmitOptions {
            fair,
            ..Default::default()
        };
        let prog = emit(&ink, &m, &opts).unwrap();
        let e = Sim::estimate(profile::sim_config(&m), &prog.lines);
        assert!(e.errors.is_empty() && e.alarm.is_none());
        (e.time, prog.stats.pen_lifts)
    };
    let (faired, lifts) = time(true);
    let (plain, plain_lifts) = time(false);
    // The same strokes in the same order, in simulated (not wall-clock) time: on the
    // bench page (examples/bench_vpype.rs) fairing saves about a quarter.
    assert_eq!(lifts, plain_lifts);
    assert!(
        faired < 0.85 * plain,
        "faired {faired:.1} s, simplified {plain:.1} s"
    );
}

#[test]
fn arcs_and_tight_tolerances_keep_fidelity() {
    let Some(ink) = page() else { return };
    let m = builtin("grbl-servo");
    for (tol, arcs, smooth, fair) in [
        (0.1, true, 0.0, false),
        (0.02, true, 0.0, false),
        (0.01, false, 0.0, false),
        (0.1, false, 0.5, false),
        (0.05, true, 0.5, false),
        (0.1, false, 0.9, false),
        (0.1, true, 0.0, true),
        (0.01, false, 0.0, true),
    ] {
        let opts = EmitOptions {
            tolerance: Some(tol),
            arcs,
            smooth,
            simplify: smooth < 0.9,
            fair,
            ..Default::default()
        };
        let prog = emit(&ink, &m, &opts).unwrap();
        if arcs && smooth == 0.0 {
            assert!(prog.stats.arcs > 0);
            assert!(prog.lines.iter().any(|l| l.starts_with("G2 ")));
            assert!(prog.lines.iter().any(|l| l.starts_with("G3 ")));
        }
        check_program(&ink, &m, &opts, &prog, tol);
    }
    // Without simplification every sample is written.
    let raw = EmitOptions {
        simplify: false,
        fair: false,
        ..Default::default()
    };
    let prog = emit(&ink, &m, &raw).unwrap();
    check_program(&ink, &m, &raw, &prog, m.tolerance);
    let plain = EmitOptions {
        fair: false,
        ..Default::default()
    };
    let simplified = emit(&ink, &m, &plain).unwrap();
    assert!(simplified.stats.segments * 10 < prog.stats.segments * 7);
}

fn one_stroke() -> Ink {
    let mut ink = Ink::new();
    ink.strokes.push(Stroke::new(vec![
        Point::new(10.0, 20.0),
        Point::new(30.0, 20.0),
    ]));
    ink
}

/// The first travel target of a program.
fn first_travel(p: &Program) -> String {
    p.lines
        .iter()
        .find(|l| l.starts_with("G0 X"))
        .cloned()
        .unwrap_or_default()
}

#[test]
fn page_maps_to_each_profiles_machine_coordinates() {
    let ink = one_stroke();
    let opts = EmitOptions {
        offset: Point::new(5.0, 7.0),
        ..Default::default()
    };
    // Page (10, 20) is bed (15, 27); (30, 20) is bed (35, 27).
    let cases = [
        ("grbl-servo", "G0 X15 Y193", "G1 X35 Y193"),
        ("grbl-z", "G0 X-405 Y-27", "G1 X-385 Y-27 F2500"),
        ("marlin-servo", "G0 X15 Y193 F6000", "G1 X35 Y193 F3000"),
    ];
    for (name, travel, draw) in cases {
        let p = emit(&ink, &builtin(name), &opts).unwrap();
        assert_eq!(first_travel(&p), travel, "{name}");
        assert!(p.lines.iter().any(|l| l == draw), "{name}: {p}");
    }
    let mut m = builtin("grbl-servo");
    let (w, h) = (m.area.width, m.area.height);
    for (origin, ix, iy, x, y) in [
        (Corner::TopLeft, false, false, 15.0, 27.0),
        (Corner::TopLeft, false, true, 15.0, -27.0),
        (Corner::BottomRight, false, false, w - 15.0, h - 27.0),
        (Corner::BottomRight, true, false, 15.0 - w, h - 27.0),
        (Corner::TopRight, false, false, w - 15.0, 27.0),
    ] {
        m.area.origin = origin;
        m.area.invert_x = ix;
        m.area.invert_y = iy;
        let p = emit(&ink, &m, &opts).unwrap();
        assert_eq!(
            first_travel(&p),
            format!("G0 X{x} Y{y}"),
            "{origin:?} {ix} {iy}"
        );
    }
}

#[test]
fn dwell_and_feed_follow_the_dialect() {
    let ink = one_stroke();
    let grbl = emit(&ink, &builtin("grbl-servo"), &EmitOptions::default()).unwrap();
    assert!(grbl.lines.iter().any(|l| l == "G4 P0.15"));
    let marlin = emit(&ink, &builtin("marlin-servo"), &EmitOptions::default()).unwrap();
    assert!(marlin.lines.iter().any(|l| l == "G4 P200"), "{marlin}");
    assert!(marlin.lines.iter().any(|l| l == "M280 P0 S40"));
    // A Z-lift machine: no dwell lines, and the pen's F word is accounted for.
    let z = emit(&ink, &builtin("grbl-z"), &EmitOptions::default()).unwrap();
    assert!(!z.lines.iter().any(|l| l.starts_with("G4")));
    let down = z.lines.iter().position(|l| l == "G1 Z0 F1000").unwrap();
    assert!(z.lines[down + 1].ends_with(" F2500"), "{z}");
}

#[test]
fn points_outside_the_work_area_are_an_error_naming_the_first() {
    let mut ink = one_stroke();
    ink.strokes.push(Stroke::new(vec![
        Point::new(10.0, 10.0),
        Point::new(290.0, 10.0),
        Point::new(400.0, 10.0),
    ]));
    let m = builtin("grbl-servo");
    let e = emit(&ink, &m, &EmitOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("stroke 1, point 2 at (400.000, 10.000)"), "{e}");
    // The offset counts: the second point is out once the page moves right.
    let opts = EmitOptions {
        offset: Point::new(20.0, 0.0),
        ..Default::default()
    };
    ink.strokes[1].points.pop();
    let e = emit(&ink, &m, &opts).unwrap_err().to_string();
    assert!(e.contains("stroke 1, point 1"), "{e}");
    let opts = EmitOptions {
        offset: Point::new(0.0, -25.0),
        ..Default::default()
    };
    let e = emit(&one_stroke(), &m, &opts).unwrap_err().to_string();
    assert!(e.contains("stroke 0, point 0"), "{e}");
    // Non-finite input and bad tolerances are errors, not panics.
    let mut bad = one_stroke();
    bad.strokes[0].points[1].x = f64::NAN;
    assert!(emit(&bad, &m, &EmitOptions::default()).is_err());
    for smooth in [-0.1, 1.0, f64::NAN] {
        let opts = EmitOptions {
            smooth,
            ..Default::default()
        };
        assert!(emit(&one_stroke(), &m, &opts).is_err(), "{smooth}");
    }
    for tol in [0.0, -1.0, f64::NAN, 0.0005] {
        let opts = EmitOptions {
            tolerance: Some(tol),
            ..Default::default()
        };
        assert!(emit(&one_stroke(), &m, &opts).is_err(), "{tol}");
    }
}

#[test]
fn dots_and_empty_ink() {
    let mut ink = Ink::new();
    ink.strokes.push(Stroke::new(vec![Point::new(5.0, 5.0)]));
    ink.strokes.push(Stroke::new(vec![]));
    ink.strokes.push(Stroke::new(vec![
        Point::new(8.0, 5.0),
        Point::new(8.0, 5.0),
    ]));
    let m = builtin("grbl-servo");
    let p = emit(&ink, &m, &EmitOptions::default()).unwrap();
    assert_eq!(p.stats.pen_lifts, 2, "{p}");
    assert_eq!(p.stats.segments, 0);
    let r = replay(&p.lines, &m);
    assert_eq!(r.pen, vec![false, true, false, true, false]);
    let empty = emit(&Ink::new(), &m, &EmitOptions::default()).unwrap();
    assert_eq!(empty.stats.pen_lifts, 0);
    assert_eq!(replay(&empty.lines, &m).pen, vec![false]);
}

/// A square drawn exactly along the page's four edges (the work area's border).
fn edge_square(m: &Machine) -> Ink {
    let (w, h) = (m.area.width, m.area.height);
    let mut ink = Ink::new();
    // a staircase along the border, so that fairing wants to round it outwards too
    let mut pts = Vec::new();
    for k in 0..=40 {
        pts.push(Point::new(
            w * k as f64 / 40.0,
            if k % 2 == 0 { 0.0 } else { 0.02 },
        ));
    }
    pts.extend([Point::new(w, h), Point::new(0.0, h), Point::new(0.0, 0.3)]);
    ink.strokes.push(Stroke::new(pts));
    // a gentle curve touching the right edge
    ink.strokes.push(Stroke::new(
        (0..=60)
            .map(|k| {
                let a = std::f64::consts::PI * k as f64 / 60.0;
                Point::new(w - 10.0 + 10.0 * a.sin(), h / 2.0 + 10.0 * a.cos())
            })
            .collect(),
    ));
    ink
}

#[test]
fn strokes_on_the_page_edge_stay_inside_on_every_profile() {
    use autopen::device::{profile, sim::Sim};
    for name in ["grbl-servo", "grbl-z", "marlin-servo"] {
        let m = builtin(name);
        let ink = edge_square(&m);
        for arcs in [false, true] {
            let opts = EmitOptions {
                arcs,
                ..Default::default()
            };
            let p = emit(&ink, &m, &opts).unwrap();
            let area = m.work_area();
            let r = replay(&p.lines, &m);
            assert!(
                r.bounds.min.x >= area.min.x
                    && r.bounds.min.y >= area.min.y
                    && r.bounds.max.x <= area.max.x
                    && r.bounds.max.y <= area.max.y,
                "{name} arcs {arcs}: {:?} outside {:?}",
                r.bounds,
                area
            );
            // the program the simulator runs raises no soft-limit alarm
            if name != "marlin-servo" {
                let mut cfg = profile::sim_config(&m);
                cfg.homing = false;
                let e = Sim::estimate(cfg, &p.lines);
                assert_eq!(e.alarm, None, "{name} arcs {arcs}");
                assert!(e.errors.is_empty(), "{name}: {:?}", e.errors);
            }
        }
    }
}

#[test]
fn tolerances_beyond_the_profile_are_errors_and_far_strokes_are_never_joined() {
    let m = builtin("grbl-servo");
    let mut ink = Ink::new();
    ink.strokes.push(Stroke::new(vec![
        Point::new(10.0, 10.0),
        Point::new(20.0, 10.0),
    ]));
    ink.strokes.push(Stroke::new(vec![
        Point::new(20.3, 10.0),
        Point::new(30.0, 10.0),
    ]));
    for tol in [5.0, 0.51, f64::INFINITY] {
        let opts = EmitOptions {
            tolerance: Some(tol),
            ..Default::default()
        };
        let e = emit(&ink, &m, &opts).unwrap_err().to_string();
        assert!(e.contains("tolerance") && e.contains("0.5 mm"), "{e}");
    }
    // the largest tolerance allowed still lifts the pen over a 0.3 mm gap
    let opts = EmitOptions {
        tolerance: Some(0.5),
        ..Default::default()
    };
    let p = emit(&ink, &m, &opts).unwrap();
    assert_eq!(p.stats.pen_lifts, 2, "{p}");
}

#[test]
fn start_and_end_lines_are_checked_and_the_pen_is_up_first() {
    let mut m = builtin("grbl-servo");
    m.start = vec!["G0 X5 Y5".into()];
    m.end = vec!["G0 X0 Y0".into()];
    let p = emit(&one_stroke(), &m, &EmitOptions::default()).unwrap();
    let up = p.lines.iter().position(|l| l == "M5").unwrap();
    let start = p.lines.iter().position(|l| l == "G0 X5 Y5").unwrap();
    assert!(up < start, "{p}");
    assert_eq!(p.lines.last().map(String::as_str), Some("G0 X0 Y0"));
    let cases = [
        (vec!["G0 X500 Y5"], vec![], "outside the work area"),
        (vec!["G20"], vec![], "inches"),
        (vec!["G91"], vec![], "relative"),
        (vec!["G28"], vec![], "stored position"),
        (vec!["G0 X5"], vec![], "both"),
        (vec![], vec!["M3 S30"], "pen down"),
        (vec![], vec!["$J=G91 X10 F100"], "jogs"),
    ];
    for (start, end, why) in cases {
        m.start = start.iter().map(|s| s.to_string()).collect();
        m.end = end.iter().map(|s| s.to_string()).collect();
        let e = emit(&one_stroke(), &m, &EmitOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains(why) && e.contains("grbl-servo"), "{why}: {e}");
    }
}

#[test]
fn a_long_path_is_faired_in_linear_time() {
    // 20,000 segments between pseudo-random points of the page: each segment is long, so
    // the samples of a dense fairing would be millions (before: over 40 s and 690 MB)
    let m = builtin("grbl-servo");
    let mut seed: u64 = 7;
    let mut next = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let pts: Vec<Point> = (0..=20_000)
        .map(|_| Point::new(10.0 + 280.0 * next(), 10.0 + 200.0 * next()))
        .collect();
    let mut ink = Ink::new();
    ink.strokes.push(Stroke::new(pts.clone()));
    let t = std::time::Instant::now();
    let p = emit(&ink, &m, &EmitOptions::default()).unwrap();
    let secs = t.elapsed().as_secs_f64();
    assert!(secs < 5.0, "{secs} s");
    // every corner of the ink is still within the tolerance of the plotted path
    let r = replay(&p.lines, &m);
    let map = m.page_to_machine(Point::ZERO);
    for q in pts.iter().step_by(97) {
        let d = gcode_support::distance_to_paths(map.apply(*q), &r.paths);
        assert!(d <= m.tolerance + 1e-9, "{q:?} is {d} mm off");
    }
}

fn autopen(args: &[&str]) -> (bool, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_autopen"))
        .args(args)
        .output()
        .expect("autopen runs");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.success(), text)
}

/// A small program from the emitter, as a file in `dir`.
fn program_file(dir: &std::path::Path) -> (std::path::PathBuf, String) {
    let m = builtin("grbl-servo");
    let mut ink = one_stroke();
    ink.strokes.push(Stroke::new(vec![
        Point::new(40.0, 40.0),
        Point::new(140.0, 30.0),
        Point::new(180.0, 180.0),
    ]));
    let exact = EmitOptions {
        fair: false,
        ..Default::default()
    };
    let text = emit(&ink, &m, &exact).unwrap().to_string();
    let path = dir.join("job.gcode");
    std::fs::write(&path, &text).unwrap();
    (path, text)
}

#[test]
fn plot_refuses_truncated_files_and_a_pen_left_down() {
    let dir = tempfile::tempdir().unwrap();
    let (path, text) = program_file(dir.path());
    let p = path.to_str().unwrap();
    let (ok, out) = autopen(&["plot", p, "--dry-run"]);
    assert!(ok, "{out}");
    // cut in the middle of a drawing move: refused by dry-run and plot, unless --force
    let cut_at = text.find("G1 X140").unwrap() + "G1 X140 Y1".len();
    std::fs::write(&path, &text[..cut_at]).unwrap();
    for extra in [&["--dry-run"][..], &["--sim"][..]] {
        let mut args = vec!["plot", p];
        args.extend_from_slice(extra);
        let (ok, out) = autopen(&args);
        assert!(!ok, "{out}");
        assert!(
            out.contains("truncated") && out.contains("--force"),
            "{out}"
        );
        assert!(out.contains("\"G1 X140 Y1\""), "{out}");
    }
    // cut after a whole line while drawing: the pen stays down at the end
    let cut_at = text.find("G1 X140").unwrap();
    std::fs::write(&path, &text[..cut_at]).unwrap();
    let (ok, out) = autopen(&["plot", p, "--dry-run"]);
    assert!(
        !ok && out.contains("pen down") && out.contains("--force"),
        "{out}"
    );
    let (ok, out) = autopen(&["plot", p, "--dry-run", "--force"]);
    assert!(ok, "{out}");
    // CR-only and CRLF line ends read as lines; an error shows one shortened line
    for eol in ["\r", "\r\n"] {
        std::fs::write(&path, text.replace('\n', eol)).unwrap();
        let (ok, out) = autopen(&["plot", p, "--dry-run"]);
        assert!(ok, "{eol:?}: {out}");
    }
    let bad = text.replace('\n', "\r") + &"G1 X1 Y1 Q".repeat(10_000) + "\r";
    std::fs::write(&path, bad).unwrap();
    let (ok, out) = autopen(&["plot", p, "--dry-run"]);
    assert!(
        !ok && out.len() < 600,
        "{} bytes: {}",
        out.len(),
        &out[..out.len().min(600)]
    );
}

#[test]
fn gcode_fails_when_it_cannot_honour_the_work_area() {
    let dir = tempfile::tempdir().unwrap();
    let mut ink = one_stroke();
    ink.strokes.push(Stroke::new(vec![
        Point::new(10.0, 10.0),
        Point::new(310.0, 10.0),
    ]));
    let input = dir.path().join("wide.json");
    std::fs::write(&input, autopen::ink::json::to_string(&ink)).unwrap();
    let out = dir.path().join("wide.gcode");
    let (ok, text) = autopen(&[
        "gcode",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(!ok && text.contains("stroke 1"), "{text}");
    let (ok, text) = autopen(&[
        "gcode",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--tolerance",
        "5",
    ]);
    assert!(!ok && text.contains("--tolerance"), "{text}");
}

#[test]
fn a_tiny_acceleration_estimates_quickly() {
    let dir = tempfile::tempdir().unwrap();
    let (path, _) = program_file(dir.path());
    let profile = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/machines/grbl-servo.toml"),
    )
    .unwrap()
    .replace(
        "acceleration = [800.0, 800.0]",
        "acceleration = [1e-30, 1e-30]",
    );
    let slow = dir.path().join("slow.toml");
    std::fs::write(&slow, profile).unwrap();
    let t = std::time::Instant::now();
    let (ok, out) = autopen(&[
        "plot",
        path.to_str().unwrap(),
        "--dry-run",
        "--machine",
        slow.to_str().unwrap(),
    ]);
    // refused as a profile error, or estimated: either way at once
    assert!(ok || out.contains("acceleration"), "{out}");
    assert!(t.elapsed().as_secs_f64() < 5.0, "{:?}", t.elapsed());
}
