//! A plotter fleet on NATS JetStream: many plotters working through one batch.
//!
//! Why JetStream: it is an existing, clustered, persistent message system with work-queue
//! streams (each job delivered to one consumer, explicit ack, redelivery after an ack
//! timeout), key-value buckets and an object store, so autopen writes none of that itself,
//! and scaling out is a server configuration, not our code.
//!
//! What lives where on the server:
//! - the work queue ([`names::STREAM`]): one small message per job (its id and attempt,
//!   and its G-code when small), taken by one worker at a time;
//! - the G-code of every sheet in the object store ([`names::OBJECTS`]), so a job can be
//!   redone after its message was consumed;
//! - one record per job in a KV bucket ([`names::JOBS`]): its manifest entry, sheets and
//!   state (queued, plotting, done, interrupted, failed). The record, changed only by
//!   compare-and-set on its revision, is the truth: a job is claimed for plotting by
//!   exactly one worker (queued → plotting), so a message delivered twice never draws on
//!   two plotters, and a job is done once;
//! - one record per plotter in a KV bucket ([`names::PLOTTERS`]): its state, current job,
//!   percent and ETA, rewritten as a heartbeat; a plotter unheard for longer than its grace
//!   while the server was up (not merely since an outage) is gone, and its job interrupted.
//!
//! The rest of autopen is synchronous: async-nats and tokio stay inside this module, and
//! every entry point ([`submit::submit`], [`worker::run`], [`status::status`],
//! [`status::redo`]) creates its own runtime and blocks on it.

pub mod model;
pub mod nats;
mod plotter;
pub mod status;
pub mod store;
pub mod submit;
pub mod worker;

pub use model::{JobRecord, JobState, PlotterRecord, PlotterState};
pub use nats::NatsOptions;

/// The names of the fleet's resources on the server.
pub mod names {
    /// The work-queue stream of jobs.
    pub const STREAM: &str = "AUTOPEN_JOBS";
    /// Its subjects: `autopen.jobs.<batch>`.
    pub const SUBJECT_PREFIX: &str = "autopen.jobs";
    /// The one durable pull consumer all workers share (each job to one worker).
    pub const CONSUMER: &str = "plotters";
    /// KV bucket of job records.
    pub const JOBS: &str = "autopen-jobs";
    /// KV bucket of plotter records (heartbeats).
    pub const PLOTTERS: &str = "autopen-plotters";
    /// Object store of the sheets' G-code.
    pub const OBJECTS: &str = "autopen-gcode";
}

/// Errors of the fleet: each names the server or the job, and says what to do.
#[derive(Debug, thiserror::Error)]
pub enum FleetError {
    /// Nothing answered at the server's address.
    #[error(
        "NATS server {server} does not answer: {message}\n  help: start it with JetStream \
         (`nats-server -js`), or check the URL given with --nats or NATS_URL"
    )]
    Unreachable {
        /// The server, without credentials.
        server: String,
        /// What the client said.
        message: String,
    },
    /// The server refused the credentials.
    #[error(
        "NATS server {server} refused the credentials: {message}\n  help: give the user and \
         password (nats://USER:PASS@host, --user/--password, NATS_USER/NATS_PASSWORD) or the \
         token (--token, NATS_TOKEN) the server expects"
    )]
    Unauthorized {
        /// The server.
        server: String,
        /// What it said.
        message: String,
    },
    /// The user may connect but not use the fleet's subjects.
    #[error(
        "NATS server {server}: this user has no rights to {what} ({message})\n  help: the \
         server's authorization must let the fleet's user publish to $JS.API.>, $JS.ACK.> and \
         autopen.jobs.>, and subscribe to _INBOX.>"
    )]
    Forbidden {
        /// The server.
        server: String,
        /// What was refused.
        what: String,
        /// What the server said.
        message: String,
    },
    /// The server runs without JetStream.
    #[error("NATS server {server} has no JetStream\n  help: start nats-server with -js")]
    NoJetStream {
        /// The server.
        server: String,
    },
    /// A request to the server failed.
    #[error("NATS server {server}: {what}: {message}")]
    Nats {
        /// The server.
        server: String,
        /// What was asked.
        what: String,
        /// What went wrong.
        message: String,
    },
    /// The TLS or credential options are unusable.
    #[error("NATS options: {0}")]
    Options(String),
    /// A batch manifest cannot be submitted.
    #[error("{}: {message}", path.display())]
    Manifest {
        /// The manifest.
        path: std::path::PathBuf,
        /// What is wrong (naming the row).
        message: String,
    },
    /// No such job on the server.
    #[error("no job {job} in the fleet\n  help: `autopen fleet status` lists the jobs")]
    NoSuchJob {
        /// The job id asked for.
        job: String,
    },
    /// A job cannot be handled as asked.
    #[error("job {job}: {message}")]
    Job {
        /// The job id.
        job: String,
        /// Why.
        message: String,
    },
    /// The worker's plotter or its files.
    #[error("{0}")]
    Plotter(String),
}

impl From<FleetError> for autopen::Error {
    fn from(e: FleetError) -> Self {
        autopen::Error::Invalid(e.to_string())
    }
}

/// Seconds since the Unix epoch (the records' clock).
pub fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// A runtime for one command: two threads are plenty for a few requests and timers.
fn runtime() -> Result<tokio::runtime::Runtime, FleetError> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| FleetError::Plotter(format!("cannot start the async runtime: {e}")))
}
