//! Machine profiles: the embedded ones load and validate; user files load by path; unknown
//! keys and bad values are errors naming the key, the file and the line.

use autopen::machine::{Corner, Dialect, Machine, paper};
use std::path::PathBuf;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("tests/fixtures/machines/{name}"))
}

#[test]
fn embedded_profiles_load_and_validate() {
    let names = Machine::builtin_names();
    for n in ["grbl-servo", "grbl-z", "marlin-servo"] {
        assert!(names.contains(&n), "{n}");
        let m = Machine::load(n).unwrap();
        assert_eq!(m.name, n);
        assert!(m.validate().is_ok());
        assert!(m.area.width > 100.0 && m.area.height > 100.0);
        assert!(m.motion.draw_feed <= m.motion.max_feed[0]);
        // The shipped files are the embedded ones.
        let file =
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("config/machines/{n}.toml"));
        assert_eq!(Machine::read(&file).unwrap(), m);
    }
    let servo = Machine::load("grbl-servo").unwrap();
    assert_eq!(servo.dialect, Dialect::Grbl);
    assert!(servo.pen.down[0].starts_with("M3 S"));
    let z = Machine::load("grbl-z").unwrap();
    assert!(z.pen.down[0].contains('Z') && z.homing);
    assert_eq!(
        (z.area.origin, z.area.invert_x, z.area.invert_y),
        (Corner::TopRight, true, true)
    );
    let marlin = Machine::load("marlin-servo").unwrap();
    assert_eq!(marlin.dialect, Dialect::Marlin);
    assert!(marlin.pen.down.iter().any(|l| l.starts_with("M280 P0 S")));
}

#[test]
fn user_profiles_load_by_path() {
    let path = fixture("custom.toml");
    let m = Machine::load(path.to_str().unwrap()).unwrap();
    assert_eq!(m.name, "desk-plotter");
    assert_eq!(m.precision, 2);
    assert_eq!(m.park, Some([5.0, 5.0]));
    assert_eq!(m.pen.up_dwell, 0.0);
    assert!(!m.area.invert_x);
    let e = Machine::load("no-such-machine").unwrap_err().to_string();
    assert!(
        e.contains("grbl-servo") && e.contains("no-such-machine"),
        "{e}"
    );
    let e = Machine::load("missing/plotter.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing/plotter.toml"), "{e}");
}

#[test]
fn unknown_keys_and_bad_values_name_key_file_and_line() {
    let cases = [
        ("unknown_key.toml", "cornering", 23),
        ("negative_feed.toml", "motion.draw_feed", 18),
        ("bad_origin.toml", "middle", 15),
        ("no_pen_down.toml", "pen.down", 25),
    ];
    for (file, key, line) in cases {
        let e = Machine::read(&fixture(file)).unwrap_err().to_string();
        assert!(e.contains(file), "{e}");
        assert!(e.contains(key), "{e}");
        assert!(e.contains(&format!(":{line}:")), "{file}: {e}");
    }
    // Out-of-range values in otherwise valid text.
    let base = std::fs::read_to_string(fixture("custom.toml")).unwrap();
    for (from, to, key) in [
        ("precision = 2", "precision = 9", "precision"),
        ("tolerance = 0.1", "tolerance = 0.001", "tolerance"),
        ("park = [5.0, 5.0]", "park = [500.0, 5.0]", "park"),
        ("width = 150.0", "width = 0.0", "area.width"),
        (
            "junction_deviation = 0.02",
            "junction_deviation = -1",
            "motion.junction_deviation",
        ),
        ("down_dwell = 0.05", "down_dwell = -0.05", "pen.down_dwell"),
        (
            "draw_feed = 2000.0",
            "draw_feed = 9000.0",
            "motion.draw_feed",
        ),
        ("up = [\"M3 S0\"]", "up = [\"M3 S0 \"]", "pen.up"),
        ("baud = 250000", "baud = \"fast\"", "baud"),
    ] {
        let text = base.replace(from, to);
        assert_ne!(text, base);
        let e = Machine::from_toml(&text, std::path::Path::new("user.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("user.toml:"), "{e}");
        assert!(e.contains(key), "{to}: {e}");
    }
}

#[test]
fn paper_sizes() {
    let a5 = paper::parse("a5").unwrap();
    assert_eq!((a5.width, a5.height), (148.0, 210.0));
    assert_eq!(paper::parse("A4").unwrap().height, 297.0);
    assert_eq!(paper::parse("a6").unwrap().width, 105.0);
    assert_eq!(paper::parse("letter").unwrap().height, 279.4);
    let c = paper::parse("120x80").unwrap();
    assert_eq!((c.width, c.height), (120.0, 80.0));
    assert!(paper::parse("a9").unwrap_err().to_string().contains("a9"));
}

#[test]
fn tolerance_and_travel_feed_are_bounded_by_the_profile() {
    let mut m = Machine::load("marlin-servo").unwrap();
    assert!(m.check_tolerance(0.05).is_ok());
    assert!(m.check_tolerance(autopen::machine::MAX_TOLERANCE).is_ok());
    for bad in [0.0, 0.0005, 0.6, 5.0, f64::NAN] {
        let e = m.check_tolerance(bad).unwrap_err();
        assert!(e.contains("marlin-servo") && e.contains("0.5 mm"), "{e}");
    }
    m.motion.travel_feed = 20_000.0;
    assert_eq!(m.bounded_travel_feed(), 9000.0);
    let area = m.work_area();
    assert_eq!((area.min.x, area.max.x), (0.0, 220.0));
    let z = Machine::load("grbl-z").unwrap().work_area();
    assert_eq!(
        (z.min.x, z.max.x, z.min.y, z.max.y),
        (-420.0, 0.0, -297.0, 0.0)
    );
}
