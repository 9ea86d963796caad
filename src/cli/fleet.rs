//! `autopen fleet …`: many plotters on one batch through a NATS JetStream server
//! (submit, worker, status, redo). The work is in [`autopen_fleet`].

use autopen_fleet::model::Presence;
use autopen_fleet::status::FleetStatus;
use autopen_fleet::store::QueueSettings;
use autopen_fleet::submit::{SubmitOptions, Submitted};
use autopen_fleet::worker::{Paper, PaperRequest, WorkerConfig, WorkerHooks};
use autopen_fleet::{FleetError, JobState, NatsOptions, PlotterState};
use std::io::IsTerminal;
use std::path::PathBuf;

/// `autopen fleet …`
#[derive(Debug, clap::Subcommand)]
pub enum FleetCommand {
    /// Put every row of a batch (written with --gcode) on the fleet's queue.
    Submit(SubmitArgs),
    /// Run one plotter of the fleet: take jobs one at a time and plot them.
    Worker(WorkerArgs),
    /// Show every plotter and job, and the totals.
    Status(StatusArgs),
    /// Put a job back on the queue from scratch, for fresh paper (a spoiled card, an
    /// interrupted job that will not be resumed, a failed one after mending).
    Redo(RedoArgs),
}

/// How to reach the NATS server (flags, or the environment).
#[derive(Debug, Clone, clap::Args)]
pub struct NatsArgs {
    /// The NATS server (`nats://host:4222`, `tls://host:4222`; `nats://user:pass@host` or
    /// `nats://token@host` carry credentials).
    #[arg(
        long = "nats",
        env = "NATS_URL",
        default_value = "nats://127.0.0.1:4222"
    )]
    pub url: String,
    /// User name (with --password).
    #[arg(long, env = "NATS_USER")]
    pub user: Option<String>,
    /// Password.
    #[arg(long, env = "NATS_PASSWORD", hide_env_values = true)]
    pub password: Option<String>,
    /// Token.
    #[arg(long, env = "NATS_TOKEN", hide_env_values = true)]
    pub token: Option<String>,
    /// Credentials file (JWT and NKey seed).
    #[arg(long, env = "NATS_CREDS")]
    pub creds: Option<PathBuf>,
    /// Root certificate to trust (PEM).
    #[arg(long, env = "NATS_CA")]
    pub tls_ca: Option<PathBuf>,
    /// Client certificate (PEM, with --tls-key).
    #[arg(long, env = "NATS_CERT")]
    pub tls_cert: Option<PathBuf>,
    /// Client key (PEM).
    #[arg(long, env = "NATS_KEY")]
    pub tls_key: Option<PathBuf>,
    /// Refuse to talk without TLS.
    #[arg(long)]
    pub tls: bool,
    /// Seconds a worker has to ack its job (it says "still working" every quarter of
    /// this) before the queue redelivers it; used when the queue is first created.
    #[arg(long, default_value_t = 30.0)]
    pub ack_wait: f64,
}

impl NatsArgs {
    fn options(&self) -> NatsOptions {
        NatsOptions {
            url: self.url.clone(),
            user: self.user.clone(),
            password: self.password.clone(),
            token: self.token.clone(),
            creds: self.creds.clone(),
            tls_ca: self.tls_ca.clone(),
            tls_cert: self.tls_cert.clone(),
            tls_key: self.tls_key.clone(),
            tls_required: self.tls,
            name: None,
        }
    }

    fn queue(&self) -> autopen::Result<QueueSettings> {
        if !(self.ack_wait.is_finite() && self.ack_wait >= 1.0) {
            return Err(autopen::Error::Invalid(format!(
                "--ack-wait {}: at least 1 second",
                self.ack_wait
            )));
        }
        Ok(QueueSettings {
            ack_wait: self.ack_wait,
        })
    }
}

/// Arguments of `autopen fleet submit`.
#[derive(Debug, clap::Args)]
pub struct SubmitArgs {
    /// The batch's manifest.json (written by `autopen batch … --gcode`).
    pub manifest: PathBuf,
    /// The batch's name in job ids (default: its folder's name).
    #[arg(long)]
    pub batch: Option<String>,
    /// G-code up to this many bytes per job travels in the queue message too (the rest
    /// only in the object store).
    #[arg(long, default_value_t = 256 * 1024)]
    pub inline_max: usize,
    /// The server.
    #[command(flatten)]
    pub nats: NatsArgs,
}

/// Arguments of `autopen fleet worker`.
#[derive(Debug, clap::Args)]
pub struct WorkerArgs {
    /// This plotter's name in the fleet (letters, digits, - and _).
    #[arg(long)]
    pub name: String,
    /// Serial port, baud, machine, unlock.
    #[command(flatten)]
    pub port: super::plot::PortArgs,
    /// Folder for the jobs' G-code and journals (default: autopen-fleet-NAME).
    #[arg(long)]
    pub dir: Option<PathBuf>,
    /// The paper is always ready (an automatic feeder, tests): do not ask.
    #[arg(long, conflicts_with = "feeder")]
    pub paper_ready: bool,
    /// Run this command before each sheet to load paper (exit 0: ready). It gets
    /// AUTOPEN_JOB, AUTOPEN_SHEET and AUTOPEN_FILE. (Without it or --paper-ready, a
    /// machine profile's `feeder` lines load the paper; else the terminal asks.)
    #[arg(long, value_name = "CMD")]
    pub feeder: Option<String>,
    /// First go on with this plotter's interrupted job, on the same paper.
    #[arg(long)]
    pub resume: bool,
    /// Seconds between heartbeats.
    #[arg(long, default_value_t = 2.0)]
    pub heartbeat: f64,
    /// Seconds this plotter may go unheard, while the server is up, before the fleet
    /// takes it as gone (its job interrupted): longer than a restart of the server and a
    /// reconnection take.
    #[arg(long, default_value_t = autopen_fleet::model::DEFAULT_GRACE_S)]
    pub restart_grace: f64,
    /// Stop after this many jobs.
    #[arg(long)]
    pub max_jobs: Option<usize>,
    /// The server.
    #[command(flatten)]
    pub nats: NatsArgs,
}

/// Arguments of `autopen fleet status`.
#[derive(Debug, clap::Args)]
pub struct StatusArgs {
    /// Only the plotters and totals, not every job.
    #[arg(long, conflicts_with = "json")]
    pub short: bool,
    /// Print the status as one JSON object (fields in the README, "fleet status --json").
    #[arg(long)]
    pub json: bool,
    /// The server.
    #[command(flatten)]
    pub nats: NatsArgs,
}

/// Arguments of `autopen fleet redo`.
#[derive(Debug, clap::Args)]
pub struct RedoArgs {
    /// The job id (as `fleet status` lists it).
    pub job: String,
    /// Redo it even though its plotter may still be drawing it (the card may then be
    /// drawn twice).
    #[arg(long)]
    pub force: bool,
    /// The server.
    #[command(flatten)]
    pub nats: NatsArgs,
}

/// Run `autopen fleet …`.
pub fn run(c: FleetCommand) -> autopen::Result<()> {
    match c {
        FleetCommand::Submit(a) => submit(a),
        FleetCommand::Worker(a) => worker(a),
        FleetCommand::Status(a) => status(a),
        FleetCommand::Redo(a) => redo(a),
    }
}

fn submit(a: SubmitArgs) -> autopen::Result<()> {
    let o = SubmitOptions {
        manifest: a.manifest.clone(),
        batch: a.batch.clone(),
        inline_max: a.inline_max,
        queue: a.nats.queue()?,
    };
    let mut each = |r: &autopen_fleet::JobRecord, s: &Submitted| match s {
        Submitted::Queued => {}
        Submitted::Requeued => println!(
            "{}: already on the queue, not added again (still waiting for a plotter)",
            r.id
        ),
        Submitted::Exists(st) => println!(
            "{}: already on the server ({}), not added again",
            r.id,
            st.name()
        ),
    };
    let done = autopen_fleet::submit::submit(&a.nats.options(), &o, &mut each)?;
    let new = done
        .iter()
        .filter(|(_, s)| matches!(s, Submitted::Queued))
        .count();
    let server = autopen_fleet::nats::display_server(&a.nats.url);
    match done.len() - new {
        0 => println!("{new} of {} jobs queued on {server}", done.len()),
        old => println!(
            "{new} of {} jobs queued on {server}; {old} were submitted before and left as \
             they are: nothing was duplicated (each job is plotted once; `autopen fleet \
             redo JOB` plots one again)",
            done.len()
        ),
    }
    Ok(())
}

/// The worker's messages and the paper prompt on the terminal.
struct TermHooks;

impl WorkerHooks for TermHooks {
    fn note(&mut self, text: &str) {
        eprintln!("{text}");
    }

    fn paper(&mut self, req: &PaperRequest) -> Result<(), FleetError> {
        eprint!(
            "{}: put in fresh paper for sheet {} of {} ({}), then press Enter (q to stop): ",
            req.job,
            req.sheet + 1,
            req.sheets,
            req.file
        );
        let mut s = String::new();
        std::io::stdin()
            .read_line(&mut s)
            .map_err(|e| FleetError::Plotter(format!("<stdin>: {e}")))?;
        match s.trim() {
            "q" | "Q" => Err(FleetError::Plotter("stopped at the paper prompt".into())),
            _ if s.is_empty() => Err(FleetError::Plotter(
                "no more input at the paper prompt".into(),
            )),
            _ => Ok(()),
        }
    }
}

fn worker(a: WorkerArgs) -> autopen::Result<()> {
    let machine = autopen::machine::Machine::load(&a.port.machine)?;
    let paper = match (&a.feeder, a.paper_ready) {
        (Some(cmd), _) => Paper::Command(cmd.clone()),
        (None, true) => Paper::Ready,
        (None, false) if !machine.feeder.is_empty() => Paper::FeederLines(machine.feeder.clone()),
        (None, false) if std::io::stdin().is_terminal() => Paper::Prompt,
        (None, false) => {
            return Err(autopen::Error::Invalid(
                "no terminal to ask for paper on: pass --paper-ready (paper always in), \
                 --feeder CMD, or use a machine profile with feeder lines"
                    .into(),
            ));
        }
    };
    if !(a.restart_grace.is_finite() && a.restart_grace > 0.0) {
        return Err(autopen::Error::Invalid(format!(
            "--restart-grace {}: must be positive",
            a.restart_grace
        )));
    }
    if !(a.heartbeat.is_finite() && a.heartbeat > 0.0) {
        return Err(autopen::Error::Invalid(format!(
            "--heartbeat {}: must be positive",
            a.heartbeat
        )));
    }
    let cfg = WorkerConfig {
        name: a.name.clone(),
        port: a.port.port.clone(),
        baud: a.port.baud,
        machine,
        unlock: a.port.unlock,
        dir: a
            .dir
            .clone()
            .unwrap_or_else(|| PathBuf::from(format!("autopen-fleet-{}", a.name))),
        paper,
        resume: a.resume,
        heartbeat: a.heartbeat,
        grace: a.restart_grace,
        queue: a.nats.queue()?,
        max_jobs: a.max_jobs,
    };
    let summary = autopen_fleet::worker::run(&a.nats.options(), cfg, Box::new(TermHooks))?;
    eprintln!("{}: {} jobs done", a.name, summary.done);
    match summary.interrupted {
        Some(job) => Err(autopen::Error::Invalid(format!(
            "{}: job {job} is interrupted on this plotter",
            a.name
        ))),
        None => Ok(()),
    }
}

fn status(a: StatusArgs) -> autopen::Result<()> {
    let s = autopen_fleet::status::status(&a.nats.options())?;
    if a.json {
        println!("{:#}", autopen_fleet::status::to_json(&s));
    } else {
        print!("{}", render_status(&s, !a.short));
    }
    Ok(())
}

/// The status as text: plotters, jobs (when `jobs`), totals.
pub fn render_status(s: &FleetStatus, jobs: bool) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(out, "plotters:");
    if s.plotters.is_empty() {
        let _ = writeln!(out, "  (none has reported)");
    }
    for p in &s.plotters {
        let r = &p.record;
        let job = r.job.as_deref().unwrap_or("");
        let silent = match p.presence {
            Presence::Silent { heard_s_ago } => {
                format!(" (not heard for {heard_s_ago:.0} s; may still be working)")
            }
            _ => String::new(),
        };
        let what = match p.state {
            PlotterState::Plotting => format!(
                "plotting {job} {:.1}%{}",
                r.percent,
                r.eta_s
                    .map(|t| format!(" ETA {}", crate::cli::plot::hms(t)))
                    .unwrap_or_default()
            ),
            PlotterState::WaitingPaper => format!("waiting for paper for {job}"),
            PlotterState::Idle => "idle".to_string(),
            PlotterState::Offline => format!("offline (last heard {:.0} s ago)", p.age_s),
        };
        let _ = writeln!(
            out,
            "  {:<16} {what}{silent}  [{} done, {}]",
            r.name, r.done, r.port
        );
    }
    if jobs {
        let _ = writeln!(out, "jobs:");
        for j in &s.jobs {
            let r = &j.record;
            let extra = match (j.state, j.progress) {
                (JobState::Plotting, Some((p, _))) => match j.silent_s {
                    Some(t) => format!(" {p:.1}% (plotter not heard for {t:.0} s)"),
                    None => format!(" {p:.1}%"),
                },
                (JobState::Interrupted | JobState::Failed, _) => r
                    .error
                    .as_ref()
                    .map(|e| format!(" ({e})"))
                    .unwrap_or_default(),
                _ => String::new(),
            };
            let _ = writeln!(
                out,
                "  {:<20} {:<12} {:<16} {}{extra}",
                r.id,
                j.state.name(),
                r.plotter.as_deref().unwrap_or("-"),
                r.folder
            );
        }
    }
    let total: usize = s.totals.values().sum();
    let parts: Vec<String> = s
        .totals
        .iter()
        .map(|(st, n)| format!("{n} {}", st.name()))
        .collect();
    let rate = s
        .done_per_hour
        .map(|r| format!(", {r:.1} per hour"))
        .unwrap_or_default();
    let _ = writeln!(
        out,
        "totals: {total} jobs: {}; {} done in the last hour{rate}",
        if parts.is_empty() {
            "none".to_string()
        } else {
            parts.join(", ")
        },
        s.done_last_hour
    );
    out
}

fn redo(a: RedoArgs) -> autopen::Result<()> {
    let r = autopen_fleet::status::redo(&a.nats.options(), &a.job, 256 * 1024, a.force)?;
    println!(
        "{}: queued again (attempt {}) for fresh paper",
        r.id, r.attempt
    );
    Ok(())
}
