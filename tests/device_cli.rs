//! The `autopen plot` command on the simulator and as a dry run, on G-code emitted from
//! real handwriting.

use autopen::geom::{Affine, Point};
use std::process::Command;

fn exe() -> Command {
    Command::new(env!("CARGO_BIN_EXE_autopen"))
}

fn seconds(out: &str, after: &str) -> f64 {
    let rest = &out[out
        .find(after)
        .unwrap_or_else(|| panic!("{after:?} in {out}"))
        + after.len()..];
    let word: String = rest
        .trim_start()
        .chars()
        .take_while(|c| !c.is_whitespace() && *c != '(' && *c != ',')
        .collect();
    // 4m25.2s / 12.5s / 1h02m03s
    let mut total = 0.0;
    let mut num = String::new();
    for c in word.chars() {
        match c {
            'h' => total += num.parse::<f64>().unwrap() * 3600.0,
            'm' => total += num.parse::<f64>().unwrap() * 60.0,
            's' => total += num.parse::<f64>().unwrap(),
            _ => {
                num.push(c);
                continue;
            }
        }
        num.clear();
    }
    total
}

#[test]
fn dry_run_estimate_matches_the_simulated_plot() {
    let Some(data) = autopen_eval::data::for_test("dry_run_estimate_matches_the_simulated_plot")
    else {
        return;
    };
    let read = autopen::ink::unipen::read_file(
        &data.join("unipen/data/8/ceb/Butsch.dat"),
        &Default::default(),
    )
    .unwrap();
    let mut ink = read.inks[0].clone();
    let b = ink.bounds();
    ink.transform(&Affine::translate(Point::new(-b.min.x, -b.min.y)));
    let machine = autopen::machine::Machine::load("grbl-servo").unwrap();
    let opts = autopen::gcode::EmitOptions {
        offset: Point::new(20.0, 20.0),
        ..Default::default()
    };
    let program = autopen::gcode::emit(&ink, &machine, &opts).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("butsch.gcode");
    program.write(&g).unwrap();
    let cap = dir.path().join("cap.json");

    let dry = exe().arg("plot").arg(&g).arg("--dry-run").output().unwrap();
    assert!(
        dry.status.success(),
        "{}",
        String::from_utf8_lossy(&dry.stderr)
    );
    let dry = String::from_utf8_lossy(&dry.stdout).to_string();
    assert!(
        dry.contains("pen lifts") && dry.contains("bounds (machine)"),
        "{dry}"
    );
    let est = seconds(&dry, "estimated plot time:");

    let sim = exe()
        .arg("plot")
        .arg(&g)
        .arg("--sim")
        .arg("--capture")
        .arg(&cap)
        .output()
        .unwrap();
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );
    let sim = String::from_utf8_lossy(&sim.stdout).to_string();
    let t = seconds(&sim, "plot time");
    assert!(t > 10.0, "{sim}");
    assert!(
        (est - t).abs() / t < 0.05,
        "estimate {est} s vs simulated {t} s"
    );
    assert!(
        sim.contains(&format!("{} pen lifts", program.stats.pen_lifts)),
        "{sim}"
    );
    // the capture is the ink on the bed (page orientation): same size as the ink
    let drawn = autopen::ink::json::read(&cap).unwrap();
    let db = drawn.bounds();
    assert!(
        (db.width() - b.width()).abs() < 0.2,
        "{} vs {}",
        db.width(),
        b.width()
    );
    assert!((db.min.x - 20.0).abs() < 0.2 && (db.min.y - 20.0).abs() < 0.2);
}

#[test]
fn bad_gcode_names_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("bad.gcode");
    std::fs::write(&g, "G21\nG1 X10 F1000\nG1 X20 Q3\n").unwrap();
    let out = exe().arg("plot").arg(&g).arg("--dry-run").output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.gcode:3:") && err.contains("error:20"),
        "{err}"
    );
    std::fs::write(&g, "G21\nG1 X1000 F1000\n").unwrap();
    let out = exe().arg("plot").arg(&g).arg("--sim").output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("ALARM:2"), "{err}");
    let out = exe()
        .arg("plot")
        .arg(&g)
        .arg("--port")
        .arg("/dev/autopen-missing")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    // One line says what is wrong; the advice, naming a flag, is a separate help line.
    let lines: Vec<&str> = err.trim().lines().collect();
    assert_eq!(lines.len(), 2, "{err}");
    assert!(
        lines[0].contains("/dev/autopen-missing: cannot open serial port"),
        "{err}"
    );
    assert!(
        lines[1].starts_with("  help: ") && lines[1].contains("--port"),
        "{err}"
    );
}

#[test]
fn the_grbl_z_profile_dry_runs_what_autopen_gcode_writes() {
    // grbl-z homes, so its controller starts locked in alarm; a dry run (a plot begins
    // after homing) must not reject every line with error:9
    let dir = tempfile::tempdir().unwrap();
    let ink_path = dir.path().join("ink.json");
    let mut ink = autopen::ink::Ink::new();
    ink.strokes = vec![
        autopen::ink::Stroke::new(vec![
            Point::new(0.0, 0.0),
            Point::new(10.0, 5.0),
            Point::new(20.0, 0.0),
        ]),
        autopen::ink::Stroke::new(vec![Point::new(5.0, 10.0), Point::new(15.0, 12.0)]),
    ];
    autopen::ink::json::write(&ink, &ink_path).unwrap();
    let g = dir.path().join("z.gcode");
    let made = exe()
        .arg("gcode")
        .arg(&ink_path)
        .args(["--machine", "grbl-z", "-o"])
        .arg(&g)
        .output()
        .unwrap();
    assert!(
        made.status.success(),
        "{}",
        String::from_utf8_lossy(&made.stderr)
    );
    let dry = exe()
        .arg("plot")
        .arg(&g)
        .args(["--machine", "grbl-z", "--dry-run"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&dry.stderr);
    assert!(dry.status.success(), "{err}");
    let out = String::from_utf8_lossy(&dry.stdout);
    assert!(
        out.contains("pen lifts") && !out.contains("drawing 0.0 mm"),
        "{out}"
    );
    assert!(out.contains("estimated plot time"), "{out}");
}

/// `autopen plot FILE --sim` with its terminal on a pseudo-terminal: everything it
/// writes there (the progress bar's frames included), and whether it succeeded.
#[cfg(unix)]
fn plot_sim_on_a_terminal(file: &std::path::Path) -> (bool, String) {
    use serialport::{SerialPort, TTYPort};
    use std::io::Read;
    use std::process::Stdio;
    use std::time::{Duration, Instant};
    let (mut master, slave) = TTYPort::pair().expect("a pseudo-terminal");
    master.set_timeout(Duration::from_millis(50)).unwrap();
    let tty = || {
        std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(slave.name().expect("its name"))
            .unwrap()
    };
    let mut child = exe()
        .arg("plot")
        .arg(file)
        .arg("--sim")
        .stdin(Stdio::from(tty()))
        .stdout(Stdio::from(tty()))
        .stderr(Stdio::from(tty()))
        .spawn()
        .unwrap();
    let (mut out, mut buf) = (Vec::new(), [0u8; 4096]);
    let started = Instant::now();
    let mut status = None;
    loop {
        match master.read(&mut buf) {
            Ok(n) if n > 0 => out.extend_from_slice(&buf[..n]),
            _ if status.is_some() => break,
            _ => {}
        }
        if status.is_none() {
            status = child.try_wait().unwrap();
        }
        if status.is_none() && started.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            break;
        }
    }
    let status = status.or_else(|| child.wait().ok());
    drop(slave);
    (
        status.is_some_and(|s| s.success()),
        String::from_utf8_lossy(&out).to_string(),
    )
}

/// The bar of `plot --sim` follows the acknowledged lines: it is drawn as they are
/// acknowledged, in order, up to all of them, even when the simulated plot takes less
/// wall time than two refreshes of the terminal.
#[cfg(unix)]
#[test]
fn the_sim_progress_bar_follows_the_acknowledged_lines() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("rows.gcode");
    // 2000 short drawing moves in rows of 50: a few seconds of plot, simulated at once
    let mut g = String::from("G21\nG90\nM5\nG0 X10 Y10\nM3 S1000\n");
    for k in 0..2000 {
        let (row, col) = (k / 50, k % 50);
        let x = 10.0 + col as f64 * 0.5 + if row % 2 == 0 { 0.0 } else { 0.25 };
        g.push_str(&format!(
            "G1 X{x:.2} Y{:.2} F3000\n",
            10.0 + row as f64 * 0.5
        ));
    }
    g.push_str("M5\nG0 X0 Y0\n");
    std::fs::write(&file, &g).unwrap();
    let (ok, out) = plot_sim_on_a_terminal(&file);
    assert!(ok, "{out}");
    let frames: Vec<(u64, u64)> = out
        .split(['\r', '\n'])
        .filter_map(|f| {
            let (pos, rest) = f
                .split_once(" lines")?
                .0
                .rsplit_once(' ')?
                .1
                .split_once('/')?;
            Some((pos.parse().ok()?, rest.parse().ok()?))
        })
        .collect();
    let total = frames.last().map(|f| f.1).unwrap_or(0);
    assert!(total > 2000, "{frames:?}\n{out}");
    // drawn in order, each whole percent at least once, ending with every line
    assert!(frames.windows(2).all(|w| w[0].0 <= w[1].0), "{frames:?}");
    let percents: std::collections::BTreeSet<u64> =
        frames.iter().map(|f| f.0 * 100 / f.1).collect();
    assert!(
        percents.len() >= 90,
        "{} of 101 percentages drawn: {percents:?}",
        percents.len()
    );
    assert_eq!(frames.last().map(|f| f.0), Some(total), "{frames:?}");
    assert!(out.contains("plot time"), "{out}");
}
