//! The fleet against a real `nats-server` (JetStream, a temporary store, a free loopback
//! port), each scenario with three simulated plotters on pseudo-terminals and
//! `autopen fleet worker` processes: a 30-row batch is plotted with every job exactly once
//! and every drawing identical to a single-plotter run of its row; a worker killed mid-job
//! leaves its job interrupted (never plotted elsewhere, never done twice); a server
//! restarted mid-batch loses no job; a worker started before the server waits for it;
//! and all of it at once (20 letters with envelopes, a worker killed, a plotter killed,
//! the server restarted, every job status calls interrupted redone) draws no card twice.
//!
//! Without `nats-server` the scenarios are skipped with a message, except under CI
//! (`CI` set), where its absence fails.

use autopen::device::profile;
use autopen::device::sim::Sim;
use autopen::device::sim::pty::PtySim;
use autopen::device::stream::Quiet;
use autopen::geom::Point;
use autopen::job::{JobSettings, PlotJob};
use autopen::machine::Machine;
use autopen_fleet::status::FleetStatus;
use autopen_fleet::{JobState, NatsOptions, PlotterState};
use std::io::{BufRead, BufReader};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_autopen");
/// The simulated plotters run this many times faster than real time.
const SPEEDUP: f64 = 100.0;
/// The queue's ack wait in these tests (a dead worker's job is redelivered after it).
const ACK_WAIT: &str = "2";
/// Heartbeats of the test workers, seconds.
const HEARTBEAT: &str = "0.3";
/// Seconds a test worker may be unheard, while the server is up, before it is gone.
const GRACE: &str = "3";
/// How long the server stays down in the restart test: longer than the grace, so a
/// judgement made from the gap the outage left would call every plotter gone.
const OUTAGE: Duration = Duration::from_secs(4);

/// A nats-server with JetStream on a free loopback port and a temporary store.
struct Server {
    child: Option<Child>,
    port: u16,
    store: PathBuf,
    config: Option<PathBuf>,
}

/// Whether nats-server can be run; under CI its absence is a failure.
fn have_server() -> bool {
    let found = Command::new("nats-server")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !found {
        assert!(
            std::env::var_os("CI").is_none(),
            "nats-server is not installed, and CI needs it (apt-get install -y nats-server)"
        );
        eprintln!("skipped: nats-server is not installed (apt-get install nats-server)");
    }
    found
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

impl Server {
    /// A server that is not started yet.
    fn new(dir: &Path) -> Server {
        Server {
            child: None,
            port: free_port(),
            store: dir.join("jetstream"),
            config: None,
        }
    }

    fn url(&self) -> String {
        format!("nats://127.0.0.1:{}", self.port)
    }

    /// Start (or restart, on the same port and store) and wait until it accepts.
    fn start(&mut self) {
        let mut cmd = Command::new("nats-server");
        cmd.args([
            "-js",
            "-a",
            "127.0.0.1",
            "-p",
            &self.port.to_string(),
            "-sd",
        ])
        .arg(&self.store);
        if let Some(c) = &self.config {
            cmd.arg("-c").arg(c);
        }
        let child = cmd
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("nats-server starts");
        self.child = Some(child);
        let end = Instant::now() + Duration::from_secs(10);
        while std::net::TcpStream::connect(("127.0.0.1", self.port)).is_err() {
            assert!(Instant::now() < end, "nats-server did not come up");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    fn stop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }

    fn options(&self) -> NatsOptions {
        NatsOptions {
            url: self.url(),
            ..Default::default()
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.stop();
    }
}

/// A worker process and what it printed.
struct Worker {
    child: Child,
    output: Arc<Mutex<String>>,
}

impl Worker {
    fn spawn(url: &str, name: &str, port: &str, dir: &Path, extra: &[&str]) -> Worker {
        let mut child = Command::new(BIN)
            .args([
                "fleet",
                "worker",
                "--name",
                name,
                "--port",
                port,
                "--paper-ready",
            ])
            .args([
                "--heartbeat",
                HEARTBEAT,
                "--restart-grace",
                GRACE,
                "--ack-wait",
                ACK_WAIT,
                "--nats",
                url,
            ])
            .arg("--dir")
            .arg(dir.join(format!("worker-{name}")))
            .args(extra)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the worker starts");
        let output = Arc::new(Mutex::new(String::new()));
        let (out, err) = (output.clone(), child.stderr.take().expect("stderr"));
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                if let Ok(mut o) = out.lock() {
                    o.push_str(&line);
                    o.push('\n');
                }
            }
        });
        Worker { child, output }
    }

    fn output(&self) -> String {
        self.output.lock().map(|o| o.clone()).unwrap_or_default()
    }

    fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.kill();
    }
}

/// Three simulated plotters on pseudo-terminals.
fn plotters(m: &Machine) -> Vec<PtySim> {
    (0..3)
        .map(|_| PtySim::spawn(Sim::new(profile::sim_config(m)), SPEEDUP).expect("a pty"))
        .collect()
}

/// A batch of `rows` short cards with G-code, written by `autopen batch`; with
/// `envelope`, every row has two sheets (the card, then a DL envelope).
fn batch(dir: &Path, rows: usize, envelope: bool) -> PathBuf {
    let template = dir.join("card.txt");
    std::fs::write(&template, "Dear {name}, thank you!\n").unwrap();
    let mut list = String::from("name,address\n");
    for k in 0..rows {
        list.push_str(&format!("Friend{k},{k} Lane\n"));
    }
    let people = dir.join("people.csv");
    std::fs::write(&people, list).unwrap();
    let out = dir.join("cards");
    let mut cmd = Command::new(BIN);
    cmd.arg("batch")
        .args([&template, &people])
        .arg("-o")
        .arg(&out)
        .args(["--gcode", "--paper", "a6", "--size", "2.5"]);
    if envelope {
        cmd.args(["--envelope", "dl"]);
    }
    let st = cmd.status().unwrap();
    assert!(st.success(), "autopen batch failed");
    out.join("manifest.json")
}

fn submit(url: &str, manifest: &Path) {
    let out = Command::new(BIN)
        .args(["fleet", "submit"])
        .arg(manifest)
        .args(["--nats", url, "--ack-wait", ACK_WAIT, "--batch", "cards"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "submit: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Poll the fleet's status until `done` says so (or fail after `secs`, showing it).
fn wait_for(
    opts: &NatsOptions,
    secs: f64,
    what: &str,
    mut done: impl FnMut(&FleetStatus) -> bool,
) -> FleetStatus {
    let end = Instant::now() + Duration::from_secs_f64(secs);
    let mut last = None;
    while Instant::now() < end {
        if let Ok(s) = autopen_fleet::status::status(opts) {
            if done(&s) {
                return s;
            }
            last = Some(s);
        }
        std::thread::sleep(Duration::from_millis(150));
    }
    panic!(
        "timed out waiting for {what}: {}",
        last.map(|s| autopen_cli::cli::fleet::render_status(&s, true))
            .unwrap_or_else(|| "no status".into())
    );
}

fn count(s: &FleetStatus, state: JobState) -> usize {
    s.jobs.iter().filter(|j| j.record.state == state).count()
}

/// The strokes of a drawing.
fn strokes(sim: &Sim) -> Vec<Vec<Point>> {
    sim.drawing()
        .strokes
        .into_iter()
        .map(|s| s.points)
        .collect()
}

/// What a single plotter draws for one row's sheets.
fn single_run(manifest: &Path, sheets: &[String], m: &Machine) -> Vec<Vec<Point>> {
    let dir = manifest.parent().unwrap();
    let mut all = Vec::new();
    for f in sheets {
        let job = PlotJob::load(&dir.join(f), m, &JobSettings::default()).unwrap();
        let (_, sim) = job.simulate(None, &mut Quiet).unwrap();
        all.extend(strokes(&sim));
    }
    all
}

/// Each plotter's drawing is the single-plotter drawings of the jobs done on it, in the
/// order it plotted them (so every job was drawn there once, and nothing else was).
fn check_drawings(
    status: &FleetStatus,
    names: &[&str],
    sims: Vec<Sim>,
    manifest: &Path,
    m: &Machine,
    skip: &[&str],
) {
    for (name, sim) in names.iter().zip(sims) {
        let mut mine: Vec<_> = status
            .jobs
            .iter()
            .filter(|j| j.record.plotter.as_deref() == Some(*name))
            .filter(|j| !skip.contains(&j.record.id.as_str()))
            .map(|j| &j.record)
            .collect();
        mine.sort_by(|a, b| a.started.partial_cmp(&b.started).unwrap());
        let drawn = strokes(&sim);
        let mut at = 0;
        for r in mine {
            let files: Vec<String> = r.sheets.iter().map(|s| s.file.clone()).collect();
            let want = single_run(manifest, &files, m);
            let got = drawn.get(at..at + want.len()).unwrap_or(&[]);
            assert!(
                got == &want[..],
                "{name}: the drawing of {} differs from a single-plotter run",
                r.id
            );
            at += want.len();
        }
        assert_eq!(at, drawn.len(), "{name} drew more than its jobs");
    }
}

/// As an operator would: `fleet redo` (without `--force`) every job `s` calls
/// interrupted; for each, its id, whether the redo was taken, and what it said.
fn redo_interrupted(s: &FleetStatus, url: &str) -> Vec<(String, bool, String)> {
    s.jobs
        .iter()
        .filter(|j| j.state == JobState::Interrupted)
        .map(|j| {
            let out = Command::new(BIN)
                .args(["fleet", "redo", &j.record.id, "--nats", url])
                .output()
                .unwrap();
            (
                j.record.id.clone(),
                out.status.success(),
                String::from_utf8_lossy(&out.stderr).to_string(),
            )
        })
        .collect()
}

/// Every job was done exactly once.
fn done_once(s: &FleetStatus) {
    for j in &s.jobs {
        let dones = j
            .record
            .history
            .iter()
            .filter(|h| h.contains("done on"))
            .count();
        assert_eq!(dones, 1, "{}: {:?}", j.record.id, j.record.history);
        assert!(j.record.acked.is_some(), "{} never acked", j.record.id);
    }
}

#[test]
fn a_batch_of_thirty_letters_and_envelopes_is_plotted_once_each_on_three_plotters() {
    if !have_server() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let m = Machine::load("grbl-servo").unwrap();
    let manifest = batch(dir.path(), 30, true);
    let mut server = Server::new(dir.path());
    server.start();
    let sims = plotters(&m);
    let names = ["p1", "p2", "p3"];
    submit(&server.url(), &manifest);
    let workers: Vec<Worker> = names
        .iter()
        .zip(&sims)
        .map(|(n, s)| Worker::spawn(&server.url(), n, s.path(), dir.path(), &[]))
        .collect();
    let opts = server.options();
    let s = wait_for(&opts, 240.0, "30 jobs done", |s| {
        count(s, JobState::Done) == 30
    });
    done_once(&s);
    assert!(s.jobs.iter().all(|j| j.record.sheets.len() == 2));
    let per: Vec<usize> = names
        .iter()
        .map(|n| {
            s.jobs
                .iter()
                .filter(|j| j.record.plotter.as_deref() == Some(*n))
                .count()
        })
        .collect();
    assert!(per.iter().all(|&k| k > 0), "every plotter worked: {per:?}");
    drop(workers);
    let sims: Vec<Sim> = sims.into_iter().map(|p| p.stop().unwrap()).collect();
    check_drawings(&s, &names, sims, &manifest, &m, &[]);
    // the status command shows the plotters and the totals
    let out = Command::new(BIN)
        .args(["fleet", "status", "--nats", &server.url()])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("30 done"), "{text}");
    assert!(text.contains("p1") && text.contains("cards-r030"), "{text}");
    // ... and as JSON, with the documented fields
    let out = Command::new(BIN)
        .args(["fleet", "status", "--json", "--nats", &server.url()])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("status --json");
    assert_eq!(v["totals"]["done"], 30, "{v:#}");
    assert_eq!(v["totals"]["interrupted"], 0, "{v:#}");
    assert_eq!(v["jobs"].as_array().map(Vec::len), Some(30));
    let j = &v["jobs"][0];
    assert_eq!(j["state"], "done");
    assert_eq!(j["sheets"], 2);
    assert!(
        j["plotter"].is_string() && j["finished"].is_number(),
        "{j:#}"
    );
    let p = &v["plotters"][0];
    assert!(
        p["presence"].is_string() && p["heard_s_ago"].is_number(),
        "{p:#}"
    );
    // a repeated submit adds nothing, and says so
    let out = Command::new(BIN)
        .args(["fleet", "submit"])
        .arg(&manifest)
        .args(["--nats", &server.url(), "--batch", "cards"])
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{said}");
    assert!(
        said.contains("0 of 30 jobs queued") && said.contains("nothing was duplicated"),
        "{said}"
    );
    assert!(
        said.contains("cards-r001: already on the server (done)"),
        "{said}"
    );
    let s = autopen_fleet::status::status(&opts).unwrap();
    assert_eq!(count(&s, JobState::Done), 30);
    assert_eq!(count(&s, JobState::Queued), 0);
}

#[test]
fn a_worker_killed_mid_job_leaves_it_interrupted_and_resumes_it() {
    if !have_server() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let m = Machine::load("grbl-servo").unwrap();
    let manifest = batch(dir.path(), 8, false);
    let mut server = Server::new(dir.path());
    server.start();
    let opts = server.options();
    let sims = plotters(&m);
    let names = ["p1", "p2", "p3"];
    submit(&server.url(), &manifest);
    let mut workers: Vec<Worker> = names
        .iter()
        .zip(&sims)
        .map(|(n, s)| Worker::spawn(&server.url(), n, s.path(), dir.path(), &[]))
        .collect();
    // kill p1 while it is part way through a job
    let s = wait_for(&opts, 60.0, "p1 plotting", |s| {
        s.plotters.iter().any(|p| {
            p.record.name == "p1" && p.state == PlotterState::Plotting && p.record.percent > 5.0
        })
    });
    workers[0].kill();
    let victim = s
        .plotters
        .iter()
        .find(|p| p.record.name == "p1")
        .and_then(|p| p.record.job.clone())
        .unwrap();
    // just after, p1 has not been unheard for its grace: it may still be drawing, so a
    // redo is refused, saying why and how to insist
    let out = Command::new(BIN)
        .args(["fleet", "redo", &victim, "--nats", &server.url()])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "redone while p1 may draw it: {e}");
    assert!(
        e.contains("not redone: p1") && e.contains("drawing it") && e.contains("--force"),
        "{e}"
    );
    let s = wait_for(&opts, 120.0, "the others done", |s| {
        count(s, JobState::Done) == 7
    });
    let v = s.jobs.iter().find(|j| j.record.id == victim).unwrap();
    assert_ne!(v.record.state, JobState::Done);
    // shown interrupted once its plotter's heartbeat is old ...
    wait_for(&opts, 10.0, "the victim shown interrupted", |s| {
        s.jobs
            .iter()
            .any(|j| j.record.id == victim && j.state == JobState::Interrupted)
    });
    // ... and recorded so when the queue redelivers it, by the worker that gets it, which
    // does not plot it
    let s = wait_for(&opts, 30.0, "the victim recorded interrupted", |s| {
        s.jobs
            .iter()
            .any(|j| j.record.id == victim && j.record.state == JobState::Interrupted)
    });
    let v = s.jobs.iter().find(|j| j.record.id == victim).unwrap();
    assert!(
        v.record
            .history
            .iter()
            .any(|h| h.contains("its worker stopped")),
        "{:?}",
        v.record.history
    );
    assert_eq!(v.record.plotter.as_deref(), Some("p1"));
    assert!(v.record.journal.is_some());
    // p1 comes back on the same paper and finishes it
    workers[0] = Worker::spawn(
        &server.url(),
        "p1",
        sims[0].path(),
        dir.path(),
        &["--resume"],
    );
    let s = wait_for(&opts, 60.0, "the interrupted job resumed", |s| {
        count(s, JobState::Done) == 8
    });
    done_once(&s);
    assert!(
        workers[0].output().contains("resuming"),
        "{}",
        workers[0].output()
    );
    drop(workers);
    let sims: Vec<Sim> = sims.into_iter().map(|p| p.stop().unwrap()).collect();
    // p2 and p3 drew exactly their own jobs (the victim never reached them), and p1's
    // drawing begins with exactly the jobs it finished before the victim
    let mut sims = sims.into_iter();
    let p1 = strokes(&sims.next().unwrap());
    let rest: Vec<Sim> = sims.collect();
    check_drawings(&s, &names[1..], rest, &manifest, &m, &[]);
    let mut earlier: Vec<_> = s
        .jobs
        .iter()
        .filter(|j| j.record.plotter.as_deref() == Some("p1"))
        .filter(|j| j.record.started < v.record.started)
        .map(|j| &j.record)
        .collect();
    earlier.sort_by(|a, b| a.started.partial_cmp(&b.started).unwrap());
    let mut want = Vec::new();
    for r in earlier {
        let files: Vec<String> = r.sheets.iter().map(|s| s.file.clone()).collect();
        want.extend(single_run(&manifest, &files, &m));
    }
    assert!(p1.len() > want.len() && p1[..want.len()] == want[..]);
}

#[test]
fn a_server_restarted_mid_batch_loses_no_job() {
    if !have_server() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let m = Machine::load("grbl-servo").unwrap();
    let manifest = batch(dir.path(), 12, false);
    let mut server = Server::new(dir.path());
    server.start();
    let opts = server.options();
    let sims = plotters(&m);
    let names = ["p1", "p2", "p3"];
    // the G-code goes through the object store only
    let out = Command::new(BIN)
        .args(["fleet", "submit"])
        .arg(&manifest)
        .args([
            "--nats",
            &server.url(),
            "--ack-wait",
            ACK_WAIT,
            "--batch",
            "cards",
        ])
        .args(["--inline-max", "0"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let workers: Vec<Worker> = names
        .iter()
        .zip(&sims)
        .map(|(n, s)| Worker::spawn(&server.url(), n, s.path(), dir.path(), &[]))
        .collect();
    wait_for(&opts, 60.0, "3 jobs done", |s| {
        count(s, JobState::Done) >= 3
    });
    server.stop();
    std::thread::sleep(OUTAGE);
    server.start();
    // as an operator would: watch the status and redo every job it calls interrupted;
    // none is (the plotters kept drawing through the outage), and nothing is drawn twice
    let end = Instant::now() + Duration::from_secs(120);
    let mut redone = Vec::new();
    let s = loop {
        assert!(
            Instant::now() < end,
            "the batch did not finish after the restart"
        );
        let Ok(s) = autopen_fleet::status::status(&opts) else {
            continue;
        };
        redone.extend(redo_interrupted(&s, &server.url()));
        let offline: Vec<&str> = s
            .plotters
            .iter()
            .filter(|p| p.state == PlotterState::Offline)
            .map(|p| p.record.name.as_str())
            .collect();
        assert!(
            offline.is_empty(),
            "shown offline after the restart: {offline:?}"
        );
        if count(&s, JobState::Done) == 12 {
            break s;
        }
        std::thread::sleep(Duration::from_millis(150));
    };
    assert!(
        redone.is_empty(),
        "jobs shown interrupted after the restart: {redone:?}"
    );
    done_once(&s);
    drop(workers);
    let sims: Vec<Sim> = sims.into_iter().map(|p| p.stop().unwrap()).collect();
    check_drawings(&s, &names, sims, &manifest, &m, &[]);
}

#[test]
fn a_worker_started_before_the_server_waits_and_connects() {
    if !have_server() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let m = Machine::load("grbl-servo").unwrap();
    let manifest = batch(dir.path(), 3, false);
    let mut server = Server::new(dir.path());
    let sims = plotters(&m);
    let names = ["p1", "p2", "p3"];
    let workers: Vec<Worker> = names
        .iter()
        .zip(&sims)
        .map(|(n, s)| Worker::spawn(&server.url(), n, s.path(), dir.path(), &[]))
        .collect();
    std::thread::sleep(Duration::from_millis(1500));
    let said = workers[0].output();
    assert!(
        said.contains("does not answer") && said.contains(&server.url()),
        "{said}"
    );
    assert!(said.contains("waiting for the server"), "{said}");
    server.start();
    submit(&server.url(), &manifest);
    let s = wait_for(&server.options(), 60.0, "3 jobs done", |s| {
        count(s, JobState::Done) == 3
    });
    done_once(&s);
    assert!(workers[0].output().contains("connected to"));
    // a spoiled card goes back on the queue and is plotted again, as attempt 2
    let redo = |job: &str| {
        Command::new(BIN)
            .args(["fleet", "redo", job, "--nats", &server.url()])
            .output()
            .unwrap()
    };
    let out = redo("cards-r002");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = wait_for(&server.options(), 30.0, "the redone job done", |s| {
        s.jobs.iter().any(|j| {
            j.record.id == "cards-r002" && j.record.attempt == 2 && j.state == JobState::Done
        })
    });
    let r = &s
        .jobs
        .iter()
        .find(|j| j.record.id == "cards-r002")
        .unwrap()
        .record;
    assert!(
        r.history
            .iter()
            .any(|h| h.starts_with("attempt 2: done on")),
        "{:?}",
        r.history
    );
    let e = String::from_utf8_lossy(&redo("cards-r999").stderr).to_string();
    assert!(e.contains("no job cards-r999"), "{e}");
}

/// Wait (at most 20 s) for a worker to give up, and for its last words.
fn wait_exit(w: &mut Worker) {
    let end = Instant::now() + Duration::from_secs(20);
    while w.child.try_wait().unwrap().is_none() {
        assert!(Instant::now() < end, "the worker did not give up");
        std::thread::sleep(Duration::from_millis(100));
    }
    std::thread::sleep(Duration::from_millis(100));
}

#[test]
fn errors_name_the_server_and_what_to_do() {
    if !have_server() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let manifest = batch(dir.path(), 1, false);
    // nothing answers
    let port = free_port();
    let url = format!("nats://127.0.0.1:{port}");
    let out = Command::new(BIN)
        .args(["fleet", "submit"])
        .arg(&manifest)
        .args(["--nats", &url])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(e.contains(&url) && e.contains("does not answer"), "{e}");
    // a server with users: wrong credentials, and a user without rights
    let config = dir.path().join("auth.conf");
    std::fs::write(
        &config,
        "authorization {\n  users = [\n    {user: fleet, password: s3cret}\n    \
         {user: guest, password: guestpw, permissions: {publish: {deny: \">\"}, subscribe: {allow: \"_INBOX.>\"}}}\n  ]\n}\n",
    )
    .unwrap();
    let mut server = Server::new(dir.path());
    server.config = Some(config);
    server.start();
    let run = |args: &[&str]| {
        Command::new(BIN)
            .args(["fleet", "status"])
            .args(args)
            .output()
            .unwrap()
    };
    let bad = format!("nats://fleet:wrong@127.0.0.1:{}", server.port);
    let out = run(&["--nats", &bad]);
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("refused the credentials"), "{e}");
    assert!(!e.contains("wrong"), "the password is not shown: {e}");
    let out = run(&[
        "--nats",
        &server.url(),
        "--user",
        "guest",
        "--password",
        "guestpw",
    ]);
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("no rights"), "{e}");
    // a worker without rights says so and stops
    let m = Machine::load("grbl-servo").unwrap();
    let sim = PtySim::spawn(Sim::new(profile::sim_config(&m)), SPEEDUP).unwrap();
    let guest = format!("nats://guest:guestpw@127.0.0.1:{}", server.port);
    let mut w = Worker::spawn(&guest, "p8", sim.path(), dir.path(), &[]);
    wait_exit(&mut w);
    let said = w.output();
    assert!(
        said.contains("no rights") && said.contains(&server.url()),
        "{said}"
    );
    assert!(
        !said.contains("guestpw"),
        "the password is not shown: {said}"
    );
    // a worker on a port where no plotter answers stops before taking a job
    let silent = autopen::device::sim::pty::Pty::open().unwrap();
    let mut w = Worker::spawn(&server.url(), "p9", silent.path(), dir.path(), &[]);
    wait_exit(&mut w);
    assert!(
        w.output().contains("not a plotter controller"),
        "{}",
        w.output()
    );
    let out = Command::new(BIN)
        .args(["fleet", "status", "--nats", &server.url()])
        .env("NATS_USER", "fleet")
        .env("NATS_PASSWORD", "s3cret")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// How many times `want` (a job's whole drawing) stands, stroke for stroke, in `drawn`.
fn occurrences(drawn: &[Vec<Point>], want: &[Vec<Point>]) -> usize {
    if want.is_empty() || want.len() > drawn.len() {
        return 0;
    }
    drawn.windows(want.len()).filter(|w| *w == want).count()
}

/// Pen-down length of a drawing, mm.
fn drawn_mm(strokes: &[Vec<Point>]) -> f64 {
    strokes
        .iter()
        .map(|s| autopen::geom::polyline::length(s))
        .sum()
}

/// The whole scenario at once: 20 letters with envelopes on three plotters, one
/// worker killed mid-job, one plotter killed mid-job, and the server restarted; an
/// operator redoes (without `--force`) every job `fleet status` calls interrupted, as
/// often as it does, and restarts the killed worker with `--resume`. Every job is done
/// exactly once, and no card is drawn twice: each job's whole drawing stands exactly once
/// across the three plotters (the one resumed on its own paper stands in two pieces
/// there), and nothing else was drawn but the part of the card on the killed plotter.
#[test]
fn killed_worker_killed_plotter_and_server_restart_draw_no_card_twice() {
    if !have_server() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let m = Machine::load("grbl-servo").unwrap();
    let manifest = batch(dir.path(), 20, true);
    let mut server = Server::new(dir.path());
    server.start();
    let opts = server.options();
    // p2 plays ten times slower, so that it is killed in the middle of a card (at the
    // others' speed a whole card takes less than a status poll)
    let mut sims: Vec<Option<PtySim>> = [SPEEDUP, SPEEDUP / 10.0, SPEEDUP]
        .into_iter()
        .map(|x| Some(PtySim::spawn(Sim::new(profile::sim_config(&m)), x).expect("a pty")))
        .collect();
    let names = ["p1", "p2", "p3"];
    let path = |k: usize, sims: &[Option<PtySim>]| sims[k].as_ref().unwrap().path().to_string();
    submit(&server.url(), &manifest);
    let mut workers: Vec<Worker> = (0..3)
        .map(|k| Worker::spawn(&server.url(), names[k], &path(k, &sims), dir.path(), &[]))
        .collect();
    let plotting = |name: &'static str| {
        move |s: &FleetStatus| {
            s.plotters.iter().any(|p| {
                p.record.name == name && p.state == PlotterState::Plotting && p.record.percent > 5.0
            })
        }
    };
    let job_of = |s: &FleetStatus, name: &str| {
        s.plotters
            .iter()
            .find(|p| p.record.name == name)
            .and_then(|p| p.record.job.clone())
            .unwrap()
    };
    // a worker killed mid-job, then a plotter killed mid-job (its worker sees the port go)
    let s = wait_for(&opts, 60.0, "p1 plotting", plotting("p1"));
    workers[0].kill();
    let worker_victim = job_of(&s, "p1");
    let s = wait_for(&opts, 60.0, "p2 plotting", plotting("p2"));
    let p2 = sims[1].take().unwrap().stop().unwrap();
    let plotter_victim = job_of(&s, "p2");
    // the server restarted, then the killed worker back on the same paper
    server.stop();
    std::thread::sleep(OUTAGE);
    server.start();
    workers[0] = Worker::spawn(
        &server.url(),
        "p1",
        &path(0, &sims),
        dir.path(),
        &["--resume"],
    );
    let end = Instant::now() + Duration::from_secs(300);
    let mut redone: Vec<(String, bool, String)> = Vec::new();
    let s = loop {
        assert!(Instant::now() < end, "the batch did not finish: {redone:?}");
        let Ok(s) = autopen_fleet::status::status(&opts) else {
            continue;
        };
        redone.extend(redo_interrupted(&s, &server.url()));
        if count(&s, JobState::Done) == 20 {
            break s;
        }
        std::thread::sleep(Duration::from_millis(150));
    };
    eprintln!("worker victim {worker_victim}, plotter victim {plotter_victim}; redone: {redone:?}");
    // the plotter's job had to be redone (its paper is gone with it); no other job was
    // redone while it could be drawn
    assert!(
        redone
            .iter()
            .any(|(id, ok, _)| *ok && *id == plotter_victim),
        "{redone:?}"
    );
    done_once(&s);
    drop(workers);
    let mut drawn: Vec<Vec<Vec<Point>>> = Vec::new();
    for (k, p) in sims.into_iter().enumerate() {
        drawn.push(match p {
            Some(p) => strokes(&p.stop().unwrap()),
            None if k == 1 => strokes(&p2),
            None => unreachable!(),
        });
    }
    let mut jobs_mm = 0.0;
    let resumed = s
        .jobs
        .iter()
        .find(|j| j.record.id == worker_victim)
        .is_some_and(|j| j.record.history.iter().any(|h| h.contains("resum")));
    for j in &s.jobs {
        let files: Vec<String> = j.record.sheets.iter().map(|s| s.file.clone()).collect();
        let want = single_run(&manifest, &files, &m);
        jobs_mm += drawn_mm(&want);
        let on = |k: usize| occurrences(&drawn[k], &want);
        let own = names
            .iter()
            .position(|n| j.record.plotter.as_deref() == Some(*n))
            .expect("the plotter that did it");
        let elsewhere: usize = (0..3).filter(|&k| k != own).map(on).sum();
        assert_eq!(
            elsewhere, 0,
            "{}: drawn whole on another plotter too",
            j.record.id
        );
        if j.record.id == worker_victim && resumed {
            // resumed on its own paper: whole there when it stopped between two
            // strokes, in two pieces when it stopped within one
            assert!(on(own) <= 1, "{}: drawn {} times", j.record.id, on(own));
        } else {
            assert_eq!(on(own), 1, "{}: drawn {} times", j.record.id, on(own));
        }
    }
    // nothing drawn twice: beyond the jobs, only the part of a card on the killed plotter
    // (and, when the killed worker's job was redone instead of resumed, its first part)
    let total: f64 = drawn.iter().map(|d| drawn_mm(d)).sum();
    let p2_jobs: f64 = s
        .jobs
        .iter()
        .filter(|j| j.record.plotter.as_deref() == Some("p2") && j.record.id != plotter_victim)
        .map(|j| {
            let files: Vec<String> = j.record.sheets.iter().map(|s| s.file.clone()).collect();
            drawn_mm(&single_run(&manifest, &files, &m))
        })
        .sum();
    let partial = drawn_mm(&drawn[1]) - p2_jobs;
    let slack = if resumed { 1.0 } else { jobs_mm / 20.0 * 2.0 };
    eprintln!(
        "drawn {total:.1} mm for jobs of {jobs_mm:.1} mm; the killed plotter's part card {partial:.1} mm"
    );
    assert!(
        total <= jobs_mm + partial + slack,
        "drawn {total:.1} mm, jobs {jobs_mm:.1} mm + {partial:.1} mm cut off"
    );
}
