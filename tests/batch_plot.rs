//! `autopen batch plot` (issue 17, item 2): a written batch plotted sheet by sheet on the
//! simulated plotter over a pseudo-terminal, with the batch journal: a whole batch draws
//! exactly what its sheets draw one by one; a sender killed at seeded random moments and
//! resumed draws nothing twice and misses nothing; `--redo ROW` replots only that row; a
//! sheet the controller rejects is failed, skipped by `--resume` and named for `--redo`.

use autopen::batch::plot::{BatchJournal, JOURNAL, SheetState};
use autopen::device::profile;
use autopen::device::sim::pty::PtySim;
use autopen::device::sim::{Faults, Sim, SimLink};
use autopen::ink::Ink;
use autopen::job::{JobSettings, PlotJob, Session, Start};
use autopen::machine::Machine;
use rand::{RngExt, SeedableRng};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The simulator's speed-up over the wall clock.
const SPEEDUP: f64 = 100.0;

/// Write a three-row batch with envelopes and G-code (six sheets) into `dir/out`.
fn batch(dir: &Path) -> PathBuf {
    std::fs::write(dir.join("card.txt"), "Dear {name},\nthank you.\n").unwrap();
    std::fs::write(
        dir.join("people.csv"),
        "name,address\nAda Lovelace,\"12 St James Sq\nLondon\"\n\
         Alan Turing,\"Bletchley Park\nBucks\"\nGrace Hopper,\"Arlington\nVirginia\"\n",
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_autopen"))
        .current_dir(dir)
        .args([
            "batch",
            "card.txt",
            "people.csv",
            "-o",
            "out",
            "--paper",
            "a6-landscape",
            "--gcode",
            "--envelope",
            "c6",
            "--return-address",
            "A. Writer, 1 Lane, Town",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    dir.join("out")
}

/// `autopen batch plot OUT --port PORT --paper-ready` with more arguments, as a child.
fn batch_plot(out: &Path, port: &str, more: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_autopen"));
    c.arg("batch")
        .arg("plot")
        .arg(out)
        .args(["--port", port, "--paper-ready"])
        .args(more)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

fn run(mut c: Command) -> Output {
    c.output().unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn length(ink: &Ink) -> f64 {
    ink.strokes
        .iter()
        .map(|s| autopen::geom::polyline::length(&s.points))
        .sum()
}

/// The sheets' G-code files in plotting order.
fn sheets(out: &Path) -> Vec<PathBuf> {
    let m = autopen::batch::Manifest::read(out).unwrap();
    m.rows
        .iter()
        .flat_map(|r| r.sheets.iter().map(|s| out.join(&s.file)))
        .collect()
}

/// Ink length each sheet draws when plotted alone (simulator, virtual time).
fn alone(m: &Machine, file: &Path) -> f64 {
    let settings = JobSettings {
        no_journal: true,
        ..Default::default()
    };
    let job = PlotJob::load(file, m, &settings).unwrap();
    let (report, sim) = job
        .simulate(None, &mut autopen::device::stream::Quiet)
        .unwrap();
    assert!(report.completed());
    length(&sim.drawing())
}

fn journal(out: &Path) -> BatchJournal {
    let text = std::fs::read_to_string(out.join("manifest.json")).unwrap();
    let fp = autopen::device::journal::fingerprint(&text);
    BatchJournal::read(&out.join(JOURNAL), &fp)
        .unwrap()
        .unwrap()
}

#[test]
fn a_whole_batch_draws_what_its_sheets_draw_one_by_one_and_is_not_plotted_twice() {
    let dir = tempfile::tempdir().unwrap();
    let out = batch(dir.path());
    let m = Machine::load("grbl-servo").unwrap();
    let expected: f64 = sheets(&out).iter().map(|f| alone(&m, f)).sum();
    let pty = PtySim::spawn(Sim::new(profile::sim_config(&m)), SPEEDUP).unwrap();
    let o = run(batch_plot(&out, pty.path(), &[]));
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("6 sheets plotted"), "{}", text(&o));
    // Not a terminal, so the bar is hidden: each sheet's start and end still reach the log.
    let log = String::from_utf8_lossy(&o.stderr);
    for n in 1..=6 {
        assert!(log.contains(&format!("[{n}/6] plotting")), "{log}");
        assert!(
            log.contains(&format!("[{n}/6]")) && log.contains("done"),
            "{log}"
        );
    }
    // a plain run over a finished batch is refused; --resume has nothing left to do
    let again = run(batch_plot(&out, pty.path(), &[]));
    assert!(!again.status.success());
    assert!(text(&again).contains("--resume"), "{}", text(&again));
    let resumed = run(batch_plot(&out, pty.path(), &["--resume"]));
    assert!(resumed.status.success(), "{}", text(&resumed));
    assert!(
        text(&resumed).contains("nothing to plot"),
        "{}",
        text(&resumed)
    );
    let drawn = length(&pty.stop().unwrap().drawing());
    eprintln!("drawn {drawn:.2} mm, sheets alone {expected:.2} mm");
    assert!((drawn - expected).abs() < 0.05, "{drawn} vs {expected}");
    let j = journal(&out);
    assert!(
        j.sheets
            .iter()
            .all(|s| s.state == SheetState::Done && s.attempts == 1)
    );
}

#[test]
fn a_sender_killed_at_random_moments_resumes_the_batch_drawing_nothing_twice() {
    let dir = tempfile::tempdir().unwrap();
    let out = batch(dir.path());
    let m = Machine::load("grbl-servo").unwrap();
    let expected: f64 = sheets(&out).iter().map(|f| alone(&m, f)).sum();
    // slower, so that the kills land inside sheets: the batch takes about 15 s
    let pty = PtySim::spawn(Sim::new(profile::sim_config(&m)), 15.0).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
    let started = Instant::now();
    let mut kills = 0;
    loop {
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "took too long"
        );
        let resume = out.join(JOURNAL).exists();
        let more: &[&str] = if resume { &["--resume"] } else { &[] };
        let mut child = batch_plot(&out, pty.path(), more).spawn().unwrap();
        // connecting takes 2.5 s (no banner from a running controller, then a reset)
        let at = Duration::from_secs_f64(rng.random_range(2.5..5.0f64));
        let t = Instant::now();
        let mut status = None;
        while t.elapsed() < at || kills >= 4 {
            if let Some(s) = child.try_wait().unwrap() {
                status = Some(s);
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let Some(status) = status else {
            child.kill().unwrap();
            child.wait().unwrap();
            kills += 1;
            let c = journal(&out).counts();
            eprintln!("kill {kills} after {at:.2?}: {c:?}");
            continue;
        };
        let o = child.wait_with_output().unwrap();
        assert!(status.success(), "after {kills} kills: {}", text(&o));
        break;
    }
    let drawn = length(&pty.stop().unwrap().drawing());
    eprintln!("{kills} kills: drawn {drawn:.2} mm, sheets alone {expected:.2} mm");
    assert_eq!(kills, 4);
    assert!((drawn - expected).abs() < 0.05, "{drawn} vs {expected}");
    let j = journal(&out);
    assert!(
        j.sheets
            .iter()
            .all(|s| s.state == SheetState::Done && s.attempts == 1),
        "{j:?}"
    );
}

#[test]
fn redo_replots_only_its_row_and_a_rejected_sheet_fails_and_is_skipped_by_resume() {
    let dir = tempfile::tempdir().unwrap();
    let out = batch(dir.path());
    let m = Machine::load("grbl-servo").unwrap();
    let files = sheets(&out);
    // the controller rejects the 40th line it answers: the first sheet fails
    let mut sim = Sim::new(profile::sim_config(&m));
    sim.inject(Faults {
        error_on: Some((40, 20)),
        ..Default::default()
    });
    let pty = PtySim::spawn(sim, SPEEDUP).unwrap();
    let o = run(batch_plot(&out, pty.path(), &[]));
    assert!(!o.status.success());
    assert!(text(&o).contains("--redo 1"), "{}", text(&o));
    assert_eq!(journal(&out).sheets[0].state, SheetState::Failed);
    // --resume goes on with the others and names the failed row
    let o = run(batch_plot(&out, pty.path(), &["--resume"]));
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("--redo: rows 1"), "{}", text(&o));
    let j = journal(&out);
    assert_eq!(j.counts().done, 5);
    // --redo 1 replots row 1 (both its sheets) on fresh paper, nothing else
    let sim = pty.stop().unwrap();
    let before = length(&sim.drawing());
    let pty = PtySim::spawn(Sim::new(profile::sim_config(&m)), SPEEDUP).unwrap();
    let o = run(batch_plot(&out, pty.path(), &["--redo", "1"]));
    assert!(o.status.success(), "{}", text(&o));
    let drawn = length(&pty.stop().unwrap().drawing());
    let row1 = alone(&m, &files[0]) + alone(&m, &files[1]);
    eprintln!("redo drew {drawn:.2} mm, row 1 alone {row1:.2} mm (first run {before:.2} mm)");
    assert!((drawn - row1).abs() < 0.05);
    let j = journal(&out);
    assert_eq!(j.counts().done, 6);
    assert_eq!(j.sheets[0].attempts, 2);
    assert_eq!(j.sheets[2].attempts, 1);
    // a redo of a row the batch does not have is refused
    let o = run(batch_plot(&out, "/dev/null", &["--redo", "9"]));
    assert!(text(&o).contains("no row 9"), "{}", text(&o));
}

#[test]
fn sheets_of_a_batch_run_on_one_connection_through_the_job_api() {
    // the library path without a pty: two jobs on one session of the simulator
    let dir = tempfile::tempdir().unwrap();
    let out = batch(dir.path());
    let m = Machine::load("grbl-servo").unwrap();
    let files = sheets(&out);
    let settings = JobSettings::default();
    let mut sim = Sim::new(profile::sim_config(&m));
    {
        let mut link = SimLink::new(&mut sim);
        let opts = autopen::job::stream_options(&m, false);
        let mut q = autopen::device::stream::Quiet;
        let mut session = Session::connect(&mut link, &opts, &mut q).unwrap();
        for f in &files[..2] {
            let job = PlotJob::load(f, &m, &settings).unwrap();
            let r = job.run(&mut session, Start::Fresh, &mut q).unwrap();
            assert!(r.completed(), "{}", r.describe());
        }
    }
    let expected = alone(&m, &files[0]) + alone(&m, &files[1]);
    let drawn = length(&sim.drawing());
    assert!((drawn - expected).abs() < 0.05, "{drawn} vs {expected}");
    // a completed job's journal refuses a resume
    let job = PlotJob::load(&files[0], &m, &settings).unwrap();
    let mut sim = Sim::new(profile::sim_config(&m));
    let mut link = SimLink::new(&mut sim);
    let opts = autopen::job::stream_options(&m, false);
    let mut q = autopen::device::stream::Quiet;
    let mut session = Session::connect(&mut link, &opts, &mut q).unwrap();
    let e = job.run(&mut session, Start::Resume, &mut q).unwrap_err();
    assert!(e.to_string().contains("already completed"), "{e}");
}
