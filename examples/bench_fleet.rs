//! Fleet benchmark: the queue's overhead per job with ten simulated plotters (pseudo-
//! terminals at `--sim-speed`, default 100 × real time) and a real `nats-server` on a free
//! loopback port with a temporary store. A batch of cards with envelopes is written with the built
//! `autopen batch`, submitted, and plotted by ten workers (in this process, one thread
//! each); every job's record says when it was submitted, when its worker asked for a job,
//! when its first line went out, when its last line was done and when the ack was
//! confirmed. Printed: medians (and 90th percentiles) of
//! - submit → plotting: first line out − the later of submit and the worker asking,
//!   i.e. the time a job spent on the queue beyond waiting for a free plotter;
//! - last line → ack: ack confirmed − last line done (the done record and the ack).
//!
//! Target: under 20 ms of queue overhead per job.
//!
//! `cargo build --release && cargo run --release --example bench_fleet [-- --rows N]
//! [--plotters N] [--sim-speed X]`

use autopen::device::profile;
use autopen::device::sim::Sim;
use autopen::device::sim::pty::PtySim;
use autopen::machine::Machine;
use autopen_fleet::store::QueueSettings;
use autopen_fleet::worker::{Paper, PaperRequest, WorkerConfig, WorkerHooks};
use autopen_fleet::{FleetError, JobState, NatsOptions};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Workers that say nothing.
struct Silent;

impl WorkerHooks for Silent {
    fn note(&mut self, _text: &str) {}
    fn paper(&mut self, _req: &PaperRequest) -> Result<(), FleetError> {
        Ok(())
    }
}

fn arg(name: &str, default: f64) -> f64 {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The built `autopen` beside this example (target/release/examples/ → target/release/).
fn autopen_bin() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let bin = exe.parent()?.parent()?.join("autopen");
    bin.exists().then_some(bin)
}

/// A batch of `rows` cards, each with its envelope (two sheets per job), with G-code.
fn write_batch(bin: &Path, dir: &Path, rows: usize) -> PathBuf {
    let template = dir.join("card.txt");
    std::fs::write(&template, "Dear {name}, thank you!\n").expect("template");
    let list: String = std::iter::once("name,address\n".to_string())
        .chain((0..rows).map(|k| format!("Friend{k},{k} Lane\n")))
        .collect();
    let people = dir.join("people.csv");
    std::fs::write(&people, list).expect("list");
    let out = dir.join("cards");
    let st = Command::new(bin)
        .arg("batch")
        .args([&template, &people])
        .arg("-o")
        .arg(&out)
        .args([
            "--gcode",
            "--paper",
            "a6",
            "--size",
            "2.5",
            "--envelope",
            "dl",
        ])
        .stdout(Stdio::null())
        .status()
        .expect("autopen batch");
    assert!(st.success(), "autopen batch failed");
    out.join("manifest.json")
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn main() {
    let rows = arg("--rows", 300.0) as usize;
    let plotters = arg("--plotters", 10.0) as usize;
    let speed = arg("--sim-speed", 100.0);
    let Some(bin) = autopen_bin() else {
        eprintln!("build autopen first: cargo build --release");
        return;
    };
    let dir = tempfile::tempdir().expect("a temporary folder");
    let port = free_port();
    let server = Command::new("nats-server")
        .args(["-js", "-a", "127.0.0.1", "-p", &port.to_string(), "-sd"])
        .arg(dir.path().join("js"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn();
    let Ok(mut server) = server else {
        eprintln!("nats-server is not installed (apt-get install nats-server)");
        return;
    };
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        std::thread::sleep(Duration::from_millis(20));
    }
    let nats = NatsOptions {
        url: format!("nats://127.0.0.1:{port}"),
        ..Default::default()
    };
    let t = Instant::now();
    let manifest = write_batch(&bin, dir.path(), rows);
    println!(
        "{rows} cards and envelopes written in {:.1} s",
        t.elapsed().as_secs_f64()
    );

    let m = Machine::load("grbl-servo").expect("profile");
    let sims: Vec<PtySim> = (0..plotters)
        .map(|_| PtySim::spawn(Sim::new(profile::sim_config(&m)), speed).expect("a pty"))
        .collect();
    for (k, sim) in sims.iter().enumerate() {
        let cfg = WorkerConfig {
            name: format!("p{}", k + 1),
            port: sim.path().to_string(),
            baud: None,
            machine: m.clone(),
            unlock: false,
            dir: dir.path().join(format!("worker-{}", k + 1)),
            paper: Paper::Ready,
            resume: false,
            heartbeat: 1.0,
            grace: autopen_fleet::model::DEFAULT_GRACE_S,
            queue: QueueSettings::default(),
            max_jobs: None,
        };
        let nats = nats.clone();
        std::thread::spawn(move || {
            if let Err(e) = autopen_fleet::worker::run(&nats, cfg, Box::new(Silent)) {
                eprintln!("worker: {e}");
            }
        });
    }
    // let every worker connect and greet its plotter before the clock starts
    std::thread::sleep(Duration::from_secs(2));
    let t = Instant::now();
    let o = autopen_fleet::submit::SubmitOptions {
        manifest: manifest.clone(),
        batch: Some("bench".into()),
        inline_max: 256 * 1024,
        queue: QueueSettings::default(),
    };
    autopen_fleet::submit::submit(&nats, &o, &mut |_, _| {}).expect("submit");
    let submitted = t.elapsed().as_secs_f64();
    let status = loop {
        let s = autopen_fleet::status::status(&nats).expect("status");
        let done = s
            .jobs
            .iter()
            .filter(|j| j.record.state == JobState::Done && j.record.acked.is_some())
            .count();
        if done == rows {
            break s;
        }
        std::thread::sleep(Duration::from_millis(250));
    };
    let wall = t.elapsed().as_secs_f64();
    let mut start_ms = Vec::new();
    let mut ack_ms = Vec::new();
    let mut plot_s = Vec::new();
    for j in &status.jobs {
        let r = &j.record;
        if let (Some(ready), Some(started), Some(finished), Some(acked)) =
            (r.ready, r.started, r.finished, r.acked)
        {
            start_ms.push((started - r.submitted.max(ready)) * 1000.0);
            ack_ms.push((acked - finished) * 1000.0);
            plot_s.push(finished - started);
        }
    }
    println!(
        "{rows} jobs on {plotters} plotters at {speed}x: submitted in {submitted:.2} s, all done in {wall:.1} s ({:.0} jobs/hour)",
        rows as f64 * 3600.0 / wall
    );
    println!(
        "plotting per job: median {:.2} s",
        quantile(&mut plot_s, 0.5)
    );
    let (s50, s90) = (quantile(&mut start_ms, 0.5), quantile(&mut start_ms, 0.9));
    let (a50, a90) = (quantile(&mut ack_ms, 0.5), quantile(&mut ack_ms, 0.9));
    println!("submit -> plotting: median {s50:.1} ms (p90 {s90:.1} ms)");
    println!("last line -> ack:   median {a50:.1} ms (p90 {a90:.1} ms)");
    println!(
        "queue overhead per job: median {:.1} ms (target < 20 ms)",
        s50 + a50
    );
    let _ = server.kill();
    let _ = server.wait();
}
