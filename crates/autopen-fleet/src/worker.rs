//! `fleet worker`: one plotter's loop. Take one job from the queue, wait for its paper,
//! claim it, plot it with the ordinary streamer and journal, and ack it only when its
//! last line is done; meanwhile keep the queue's ack alive (so the job is never
//! redelivered onto another plotter's paper) and the plotter's heartbeat going.
//!
//! The plotter is driven on a blocking thread (the device code is synchronous); the
//! queue, the records and the timers live on the async side.

use super::model::{
    JobMessage, JobRecord, JobState, PlotterRecord, PlotterState, Presence, server_up_since,
};
use super::nats::{self, NatsOptions};
use super::plotter::{Device, Live, LocalSheet, SheetEnd, SheetProgress};
use super::store::{Fleet, QueueSettings, Versioned};
use super::{FleetError, unix_now};
use async_nats::jetstream::{AckKind, message::Acker};
use autopen::device::journal;
use autopen::job::Start;
use autopen::machine::Machine;
use futures_util::StreamExt;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// How the worker knows the paper is in.
#[derive(Clone, Debug, PartialEq)]
pub enum Paper {
    /// It always is (an automatic feeder that needs no command, tests).
    Ready,
    /// Run this shell command before each sheet (a feeder); success means ready. It gets
    /// `AUTOPEN_JOB`, `AUTOPEN_SHEET` and `AUTOPEN_FILE` in its environment.
    Command(String),
    /// Send the machine profile's `feeder` lines before each sheet (a feeder driven by
    /// the controller).
    FeederLines(Vec<String>),
    /// Ask the person at the plotter ([`WorkerHooks::paper`]).
    Prompt,
}

/// What a worker runs with.
#[derive(Clone, Debug)]
pub struct WorkerConfig {
    /// The plotter's name in the fleet.
    pub name: String,
    /// Its serial port.
    pub port: String,
    /// Serial speed (default: the machine's).
    pub baud: Option<u32>,
    /// Its machine profile.
    pub machine: Machine,
    /// Send `$X` when the controller starts in alarm.
    pub unlock: bool,
    /// Where the worker keeps its jobs' G-code and journals.
    pub dir: PathBuf,
    /// How paper comes.
    pub paper: Paper,
    /// Resume this plotter's interrupted job (same paper) before taking new ones.
    pub resume: bool,
    /// Seconds between heartbeats.
    pub heartbeat: f64,
    /// Seconds of silence (while the server is up) after which others take this plotter
    /// as gone: longer than a restart of the server takes.
    pub grace: f64,
    /// Queue settings, when this worker creates the queue.
    pub queue: QueueSettings,
    /// Stop after this many jobs (tests, benchmarks).
    pub max_jobs: Option<usize>,
}

/// One sheet waits for paper.
#[derive(Clone, Debug)]
pub struct PaperRequest {
    /// The job.
    pub job: String,
    /// Sheet (0-based) and sheets in the job.
    pub sheet: usize,
    /// Sheets in the job.
    pub sheets: usize,
    /// The sheet's file in the batch.
    pub file: String,
}

/// What the worker tells its user.
pub trait WorkerHooks: Send {
    /// A line worth showing.
    fn note(&mut self, text: &str);
    /// Wait until the person put the paper in; an error stops the worker (the job goes
    /// back to the queue).
    fn paper(&mut self, req: &PaperRequest) -> Result<(), FleetError>;
    /// Progress of the job being plotted (percent of all its sheets).
    fn progress(&mut self, _job: &str, _percent: f64) {}
}

/// How a worker ended.
#[derive(Clone, Debug, PartialEq)]
pub struct WorkerSummary {
    /// Jobs done.
    pub done: usize,
    /// A job left interrupted on this plotter (resume with `--resume`).
    pub interrupted: Option<String>,
}

/// The running worker.
struct Worker {
    fleet: Fleet,
    cfg: WorkerConfig,
    device: Device,
    hooks: Arc<Mutex<Box<dyn WorkerHooks>>>,
    me: Arc<Mutex<PlotterRecord>>,
    live: Arc<Mutex<Live>>,
    stop: Arc<AtomicBool>,
    done: usize,
}

/// What to do with a message from the queue.
enum Take {
    /// Plot it (the job's record as read).
    Plot(Box<Versioned>),
    /// Ack and forget it.
    Drop,
    /// Give it back for later.
    Later,
}

/// What the loop does after a job.
enum Next {
    Continue,
    Stop(Option<String>),
}

/// Run a worker until stopped (Ctrl-C, SIGTERM), `max_jobs` done, or a job interrupted
/// (its paper is on the plotter: resume it with `--resume` or redo it).
pub fn run(
    nats: &NatsOptions,
    cfg: WorkerConfig,
    hooks: Box<dyn WorkerHooks>,
) -> Result<WorkerSummary, FleetError> {
    super::model::valid_job_id(&cfg.name)
        .then_some(())
        .ok_or_else(|| {
            FleetError::Plotter(format!(
                "--name {:?}: use letters, digits, - and _ only",
                cfg.name
            ))
        })?;
    std::fs::create_dir_all(&cfg.dir)
        .map_err(|e| FleetError::Plotter(format!("{}: {e}", cfg.dir.display())))?;
    let hooks = Arc::new(Mutex::new(hooks));
    let device = Device::open(&cfg, &hooks)?;
    super::runtime()?.block_on(async move {
        let mut opts = nats.clone();
        opts.name
            .get_or_insert_with(|| format!("autopen worker {}", cfg.name));
        let h = hooks.clone();
        let mut waiting = move |e: &FleetError| {
            if let Ok(mut h) = h.lock() {
                h.note(&format!("{e}\nwaiting for the server..."));
            }
        };
        let conn = nats::connect_waiting(&opts, &mut waiting).await?;
        let fleet = Fleet::open(conn, cfg.queue).await?;
        let mut w = Worker::new(fleet, cfg, device, hooks);
        w.note(&format!(
            "{}: connected to {}, plotting on {}",
            w.cfg.name, w.fleet.conn.server, w.cfg.port
        ));
        w.main().await
    })
}

impl Worker {
    fn new(
        fleet: Fleet,
        cfg: WorkerConfig,
        device: Device,
        hooks: Arc<Mutex<Box<dyn WorkerHooks>>>,
    ) -> Worker {
        let me = PlotterRecord {
            name: cfg.name.clone(),
            state: PlotterState::Idle,
            job: None,
            sheet: None,
            percent: 0.0,
            eta_s: None,
            heartbeat: unix_now(),
            interval_s: cfg.heartbeat,
            grace_s: cfg.grace,
            connected_since: fleet.conn.connected_since(),
            port: cfg.port.clone(),
            done: 0,
        };
        Worker {
            fleet,
            cfg,
            device,
            hooks,
            me: Arc::new(Mutex::new(me)),
            live: Arc::new(Mutex::new(Live::default())),
            stop: Arc::new(AtomicBool::new(false)),
            done: 0,
        }
    }

    fn note(&self, text: &str) {
        if let Ok(mut h) = self.hooks.lock() {
            h.note(text);
        }
    }

    /// Heartbeats, signals, the unfinished job, then the queue.
    async fn main(&mut self) -> Result<WorkerSummary, FleetError> {
        let beat = self.spawn_heartbeat();
        self.spawn_signals();
        let r = self.work().await;
        beat.abort();
        self.set_state(PlotterState::Offline, None).await;
        let interrupted = r?;
        Ok(WorkerSummary {
            done: self.done,
            interrupted,
        })
    }

    async fn work(&mut self) -> Result<Option<String>, FleetError> {
        self.set_state(PlotterState::Idle, None).await;
        if let Next::Stop(j) = self.unfinished().await? {
            return Ok(j);
        }
        while !self.stop.load(Ordering::Relaxed) && self.cfg.max_jobs.is_none_or(|m| self.done < m)
        {
            let ready = unix_now();
            let Some(msg) = self.next_message().await else {
                continue;
            };
            if let Next::Stop(j) = self.handle(msg, ready).await? {
                return Ok(j);
            }
        }
        Ok(None)
    }

    /// Write the plotter's record every heartbeat, with the live percent and ETA, and at
    /// once after a reconnection (the record then says since when this connection holds,
    /// on this worker's clock). A write the server does not take within a heartbeat or
    /// two is given up, so a restart never delays the next one.
    fn spawn_heartbeat(&self) -> tokio::task::JoinHandle<()> {
        let (fleet, me, live, hooks) = (
            self.fleet.clone(),
            self.me.clone(),
            self.live.clone(),
            self.hooks.clone(),
        );
        let every = Duration::from_secs_f64(self.cfg.heartbeat.max(0.05));
        let patience = (every * 2).max(Duration::from_secs(1));
        tokio::spawn(async move {
            loop {
                tokio::select! {
                    _ = tokio::time::sleep(every) => {}
                    _ = fleet.conn.reconnected.notified() => {}
                }
                let rec = {
                    let l = live.lock().map(|l| l.clone()).unwrap_or_default();
                    let Ok(mut m) = me.lock() else { return };
                    m.heartbeat = unix_now();
                    m.connected_since = fleet.conn.connected_since();
                    if m.state == PlotterState::Plotting {
                        m.percent = (l.fraction() * 1000.0).round() / 10.0;
                        m.eta_s = l.eta().map(|t| t.round());
                        if let (Some(j), Ok(mut h)) = (&l.job, hooks.lock()) {
                            h.progress(j, m.percent);
                        }
                    }
                    m.clone()
                };
                let _ = tokio::time::timeout(patience, fleet.put_plotter(&rec)).await;
            }
        })
    }

    /// Ctrl-C or SIGTERM: stop after the current job (a plotting sheet is stopped with
    /// the pen up and its job left interrupted, to resume).
    fn spawn_signals(&self) {
        let stop = self.stop.clone();
        tokio::spawn(async move {
            #[cfg(unix)]
            {
                use tokio::signal::unix::{SignalKind, signal};
                let Ok(mut term) = signal(SignalKind::terminate()) else {
                    return;
                };
                tokio::select! {
                    _ = tokio::signal::ctrl_c() => {}
                    _ = term.recv() => {}
                }
            }
            #[cfg(not(unix))]
            let _ = tokio::signal::ctrl_c().await;
            stop.store(true, Ordering::Relaxed);
        });
    }

    /// Change the plotter's state and write its record at once.
    async fn set_state(&self, state: PlotterState, job: Option<(&str, usize, usize)>) {
        let rec = {
            let Ok(mut m) = self.me.lock() else { return };
            m.state = state;
            m.job = job.map(|j| j.0.to_string());
            m.sheet = job.map(|j| (j.1, j.2));
            if state != PlotterState::Plotting {
                m.percent = 0.0;
                m.eta_s = None;
            }
            m.done = self.done as u32;
            m.heartbeat = unix_now();
            m.connected_since = self.fleet.conn.connected_since();
            m.clone()
        };
        let _ = self.fleet.put_plotter(&rec).await;
    }

    /// One message from the queue (waits up to two seconds), or none.
    async fn next_message(&self) -> Option<async_nats::jetstream::Message> {
        let batch = self
            .fleet
            .consumer
            .fetch()
            .max_messages(1)
            .expires(Duration::from_secs(2))
            .messages()
            .await;
        match batch {
            Ok(mut msgs) => match msgs.next().await {
                Some(Ok(m)) => Some(m),
                Some(Err(_)) | None => None,
            },
            Err(_) => {
                tokio::time::sleep(Duration::from_millis(250)).await;
                None
            }
        }
    }

    /// A job from the queue: check it is this attempt's and still queued, fetch its
    /// G-code, plot every sheet, mark it done and ack it.
    async fn handle(
        &mut self,
        msg: async_nats::jetstream::Message,
        ready: f64,
    ) -> Result<Next, FleetError> {
        let (msg, acker) = msg.split();
        let acker = Arc::new(acker);
        let Ok(job) = serde_json::from_slice::<JobMessage>(&msg.payload) else {
            self.note("dropped a message that is not a job");
            ack(&acker).await;
            return Ok(Next::Continue);
        };
        let current = match self.take(&job).await? {
            Take::Plot(v) => *v,
            Take::Drop => {
                ack(&acker).await;
                return Ok(Next::Continue);
            }
            Take::Later => {
                // its plotter still looks alive: ask again after another ack wait
                let delay = Duration::from_secs_f64(self.fleet.ack_wait);
                let _ = acker.ack_with(AckKind::Nak(Some(delay))).await;
                return Ok(Next::Continue);
            }
        };
        let keepalive = spawn_keepalive(acker.clone(), self.fleet.ack_wait);
        let r = self.plot_job(current, job, ready, &acker).await;
        keepalive.abort();
        r
    }

    /// Whether this message should be plotted: only this attempt of a queued job. A
    /// stale attempt or a job done or claimed elsewhere is dropped; a job plotting on a
    /// plotter that died is marked interrupted (and dropped); one plotting on a plotter
    /// that still looks alive is looked at again later.
    async fn take(&self, job: &JobMessage) -> Result<Take, FleetError> {
        let Some(v) = self.fleet.job(&job.job).await? else {
            self.note(&format!("{}: no record; dropped", job.job));
            return Ok(Take::Drop);
        };
        let r = &v.record;
        if r.attempt == job.attempt && r.state == JobState::Queued {
            return Ok(Take::Plot(Box::new(v)));
        }
        if r.state == JobState::Plotting
            && r.attempt == job.attempt
            && r.plotter.as_deref() != Some(self.cfg.name.as_str())
            && !self.mark_if_owner_gone(r).await?
        {
            return Ok(Take::Later);
        }
        Ok(Take::Drop)
    }

    /// A redelivered job plotting on another plotter: if that plotter is gone (silent
    /// for longer than its grace while the server was up, judged with this worker's own
    /// connection as a witness of the server's uptime, so a restart's gap does not count;
    /// or on another job), its worker died mid-job: the job is interrupted, its paper is
    /// there, and it is never plotted here. `false` while the owner may still be drawing.
    async fn mark_if_owner_gone(&self, r: &JobRecord) -> Result<bool, FleetError> {
        let Some(owner) = r.plotter.clone() else {
            return Ok(true);
        };
        let now = unix_now();
        let all = self.fleet.all_plotters().await?;
        let up = server_up_since(&all, now, Some(self.fleet.conn.connected_since()));
        let rec = all.into_iter().find(|p| p.name == owner);
        let present = rec
            .is_some_and(|p| p.on_job(r) && !matches!(p.presence(now, up), Presence::Gone { .. }));
        if present {
            return Ok(false);
        }
        let attempt = r.attempt;
        let changed = self
            .fleet
            .update_job(&r.id, |c| {
                (c.state == JobState::Plotting && c.attempt == attempt).then(|| {
                    let mut n = c.clone();
                    n.state = JobState::Interrupted;
                    n.error = Some(format!("plotter {owner} stopped answering mid-job"));
                    n.note(format!("interrupted on {owner}: its worker stopped"));
                    n
                })
            })
            .await?;
        if changed.is_ok() {
            self.note(&format!(
                "{}: its plotter {owner} stopped mid-job; marked interrupted (not plotted here)",
                r.id
            ));
        }
        Ok(true)
    }

    /// Fetch, check and write a job's sheets into the worker's folder.
    async fn sheets(
        &self,
        r: &JobRecord,
        inline: Option<Vec<String>>,
    ) -> Result<Result<Vec<LocalSheet>, String>, FleetError> {
        let texts = match inline {
            Some(t) if t.len() == r.sheets.len() => t,
            _ => {
                let mut t = Vec::new();
                for s in &r.sheets {
                    t.push(self.fleet.get_gcode(&s.object).await?);
                }
                t
            }
        };
        let dir = self.job_dir(r);
        if let Err(e) = std::fs::create_dir_all(&dir) {
            return Err(FleetError::Plotter(format!("{}: {e}", dir.display())));
        }
        let mut out = Vec::new();
        for (k, (s, text)) in r.sheets.iter().zip(texts).enumerate() {
            if journal::fingerprint(&text) != s.fingerprint {
                return Ok(Err(format!("sheet {} ({}) arrived altered", k + 1, s.file)));
            }
            let path = dir.join(format!("{k}.gcode"));
            if !path.exists() {
                std::fs::write(&path, &text)
                    .map_err(|e| FleetError::Plotter(format!("{}: {e}", path.display())))?;
            }
            match self.device.load(path, text) {
                Ok(l) => out.push(l),
                Err(e) => return Ok(Err(format!("sheet {} ({}): {e}", k + 1, s.file))),
            }
        }
        Ok(Ok(out))
    }

    /// The job's local folder (per attempt: a redo never meets an old journal).
    fn job_dir(&self, r: &JobRecord) -> PathBuf {
        self.cfg.dir.join(format!("{}.a{}", r.id, r.attempt))
    }

    async fn plot_job(
        &mut self,
        v: Versioned,
        job: JobMessage,
        ready: f64,
        acker: &Arc<Acker>,
    ) -> Result<Next, FleetError> {
        let r = v.record;
        let sheets = match self.sheets(&r, job.gcode).await? {
            Ok(s) => s,
            Err(why) => {
                self.finish(&r, JobState::Failed, Some(why.clone()), None)
                    .await?;
                self.note(&format!("{}: failed: {why}", r.id));
                ack(acker).await;
                return Ok(Next::Continue);
            }
        };
        self.note(&format!("{}: row {} ({})", r.id, r.row, r.folder));
        for (k, sheet) in sheets.iter().enumerate() {
            if !self.wait_paper(&r, k).await? {
                acker.ack_with(AckKind::Nak(None)).await.ok();
                return Ok(Next::Stop(None));
            }
            if k == 0 && !self.claim(&r, ready, sheet).await? {
                self.note(&format!(
                    "{}: taken elsewhere meanwhile; keeping the paper",
                    r.id
                ));
                ack(acker).await;
                return Ok(Next::Continue);
            }
            if let Some(next) = self.plot_sheet(&r, k, sheet, false, Some(acker)).await? {
                return Ok(next);
            }
        }
        self.complete(&r, Some(acker)).await?;
        Ok(Next::Continue)
    }

    /// Wait for a sheet's paper; `false` when the worker is to stop instead.
    async fn wait_paper(&self, r: &JobRecord, k: usize) -> Result<bool, FleetError> {
        if self.stop.load(Ordering::Relaxed) {
            return Ok(false);
        }
        let n = r.sheets.len();
        let req = PaperRequest {
            job: r.id.clone(),
            sheet: k,
            sheets: n,
            file: r.sheets[k].file.clone(),
        };
        match &self.cfg.paper {
            // a feeder's lines go out with the sheet, on the plotter's session
            Paper::Ready | Paper::FeederLines(_) => return Ok(true),
            Paper::Command(_) | Paper::Prompt => {}
        }
        self.set_state(PlotterState::WaitingPaper, Some((&r.id, k, n)))
            .await;
        let paper = self.cfg.paper.clone();
        let hooks = self.hooks.clone();
        let got = tokio::task::spawn_blocking(move || match paper {
            Paper::Command(cmd) => feeder(&cmd, &req),
            _ => hooks.lock().map_err(|_| poisoned())?.paper(&req),
        })
        .await
        .map_err(|e| FleetError::Plotter(format!("paper: {e}")))?;
        match got {
            Ok(()) => Ok(!self.stop.load(Ordering::Relaxed)),
            Err(e) => {
                self.note(&format!("{}: {e}; the job goes back to the queue", r.id));
                Ok(false)
            }
        }
    }

    /// Claim the job for this plotter (queued → plotting, by compare-and-set): only one
    /// claim of an attempt ever succeeds.
    async fn claim(
        &self,
        r: &JobRecord,
        ready: f64,
        first: &LocalSheet,
    ) -> Result<bool, FleetError> {
        let me = self.cfg.name.clone();
        let attempt = r.attempt;
        let jpath = journal::path_for(&first.path).display().to_string();
        let claimed = self
            .fleet
            .update_job(&r.id, |c| {
                (c.state == JobState::Queued && c.attempt == attempt).then(|| {
                    let mut n = c.clone();
                    n.state = JobState::Plotting;
                    n.plotter = Some(me.clone());
                    n.ready = Some(ready);
                    n.started = Some(unix_now());
                    n.journal = Some(jpath.clone());
                    n.note(format!("plotting on {me}"));
                    n
                })
            })
            .await?;
        Ok(claimed.is_ok())
    }

    /// Plot sheet `k` (or resume it); `Some(next)` when the job ended there (interrupted
    /// or failed, recorded and acked), `None` to go on.
    async fn plot_sheet(
        &mut self,
        r: &JobRecord,
        k: usize,
        sheet: &LocalSheet,
        resume: bool,
        acker: Option<&Arc<Acker>>,
    ) -> Result<Option<Next>, FleetError> {
        let n = r.sheets.len();
        if let Ok(mut l) = self.live.lock() {
            if k == 0 || l.since.is_none() {
                l.since = Some(Instant::now());
            }
            l.job = Some(r.id.clone());
            l.sheet = k;
            l.sheets = n;
            l.acked = 0;
            l.total = sheet.job.lines();
        }
        self.set_state(PlotterState::Plotting, Some((&r.id, k, n)))
            .await;
        if k > 0 {
            self.record_sheets_done(r, k, sheet).await?;
        }
        let progress = SheetProgress {
            live: self.live.clone(),
            stop: self.stop.clone(),
            aborted: false,
        };
        let start = if resume { Start::Resume } else { Start::Fresh };
        let feed = match &self.cfg.paper {
            Paper::FeederLines(lines) if !resume => lines.clone(),
            _ => Vec::new(),
        };
        let end = self.device.plot(sheet.clone(), start, feed, progress).await;
        let journal = journal::path_for(&sheet.path).display().to_string();
        let next = match end {
            SheetEnd::Done => return Ok(None),
            SheetEnd::Failed(why) => {
                self.finish(r, JobState::Failed, Some(why.clone()), Some(journal))
                    .await?;
                self.note(&format!("{}: failed: {why}", r.id));
                Next::Continue
            }
            SheetEnd::Interrupted(why) => {
                self.finish(
                    r,
                    JobState::Interrupted,
                    Some(why.clone()),
                    Some(journal.clone()),
                )
                .await?;
                self.note(&format!(
                    "{}: interrupted on sheet {} of {n}: {why}\n  journal: {journal}\n  help: \
                     leave the paper in and start this worker again with --resume, or \
                     `autopen fleet redo {}` to plot it again on fresh paper",
                    r.id,
                    k + 1,
                    r.id
                ));
                Next::Stop(Some(r.id.clone()))
            }
        };
        if let Some(a) = acker {
            ack(a).await;
        }
        Ok(Some(next))
    }

    async fn record_sheets_done(
        &self,
        r: &JobRecord,
        k: usize,
        sheet: &LocalSheet,
    ) -> Result<(), FleetError> {
        let (me, attempt) = (self.cfg.name.clone(), r.attempt);
        let jpath = journal::path_for(&sheet.path).display().to_string();
        self.persist(|| {
            self.fleet.update_job(&r.id, |c| {
                (c.attempt == attempt && c.plotter.as_deref() == Some(me.as_str())).then(|| {
                    let mut n = c.clone();
                    n.sheets_done = k;
                    n.journal = Some(jpath.clone());
                    n
                })
            })
        })
        .await
        .map(|_| ())
    }

    /// Record how a job ended on this plotter (failed or interrupted).
    async fn finish(
        &self,
        r: &JobRecord,
        state: JobState,
        error: Option<String>,
        journal: Option<String>,
    ) -> Result<(), FleetError> {
        let me = self.cfg.name.clone();
        let attempt = r.attempt;
        // a refused change (redone or done meanwhile) leaves the newer record alone
        let _unchanged = self
            .persist(|| {
                self.fleet.update_job(&r.id, |c| {
                    let mine = c.plotter.is_none() || c.plotter.as_deref() == Some(me.as_str());
                    (c.attempt == attempt && mine && c.state != JobState::Done).then(|| {
                        let mut n = c.clone();
                        n.state = state;
                        n.plotter = Some(me.clone());
                        n.error = error.clone();
                        if journal.is_some() {
                            n.journal = journal.clone();
                        }
                        n.note(format!("{} on {me}", state.name()));
                        n
                    })
                })
            })
            .await?;
        self.set_state(PlotterState::Idle, None).await;
        Ok(())
    }

    /// The last line is done: the job is done (by compare-and-set, once), then acked.
    async fn complete(
        &mut self,
        r: &JobRecord,
        acker: Option<&Arc<Acker>>,
    ) -> Result<(), FleetError> {
        let finished = unix_now();
        let (me, attempt) = (self.cfg.name.clone(), r.attempt);
        let done = self
            .persist(|| {
                self.fleet.update_job(&r.id, |c| {
                    let ours = c.attempt == attempt
                        && c.plotter.as_deref() == Some(me.as_str())
                        && matches!(c.state, JobState::Plotting | JobState::Interrupted);
                    ours.then(|| {
                        let mut n = c.clone();
                        n.state = JobState::Done;
                        n.sheets_done = n.sheets.len();
                        n.finished = Some(finished);
                        n.error = None;
                        n.note(format!("done on {me}"));
                        n
                    })
                })
            })
            .await?;
        if let Some(a) = acker {
            ack(a).await;
        }
        let acked = unix_now();
        if done.is_ok() {
            self.done += 1;
            let _ = self
                .fleet
                .update_job(&r.id, |c| {
                    let mut n = c.clone();
                    n.acked = Some(acked);
                    Some(n)
                })
                .await;
            let took = self
                .live
                .lock()
                .ok()
                .and_then(|l| l.since)
                .map(|t| t.elapsed().as_secs_f64())
                .unwrap_or(0.0);
            self.note(&format!("{}: done in {took:.1} s", r.id));
        } else {
            self.note(&format!(
                "{}: plotted, but the job was redone meanwhile",
                r.id
            ));
        }
        if let Ok(mut l) = self.live.lock() {
            *l = Live::default();
        }
        self.set_state(PlotterState::Idle, None).await;
        Ok(())
    }

    /// Retry a record change while the server is away (a restart): the paper's state
    /// must reach the record. Other errors end the worker.
    async fn persist<'a, T, F, Fut>(&'a self, mut f: F) -> Result<T, FleetError>
    where
        F: FnMut() -> Fut,
        Fut: std::future::Future<Output = Result<T, FleetError>> + 'a,
    {
        let mut told = false;
        let give_up = Instant::now() + Duration::from_secs(600);
        loop {
            match f().await {
                Ok(v) => return Ok(v),
                Err(e @ FleetError::Nats { .. }) if Instant::now() < give_up => {
                    if !told {
                        self.note(&format!("{e}; retrying"));
                        told = true;
                    }
                    tokio::time::sleep(Duration::from_millis(250)).await;
                }
                Err(e) => return Err(e),
            }
        }
    }

    /// This plotter's unfinished job at start: resumed with `--resume`, else marked
    /// interrupted (its paper may hold a partial drawing; the user is told).
    async fn unfinished(&mut self) -> Result<Next, FleetError> {
        let me = self.cfg.name.clone();
        let mine: Vec<JobRecord> = self
            .fleet
            .all_jobs()
            .await?
            .into_iter()
            .filter(|j| {
                j.plotter.as_deref() == Some(me.as_str())
                    && matches!(j.state, JobState::Plotting | JobState::Interrupted)
            })
            .collect();
        if !self.cfg.resume {
            for j in mine.iter().filter(|j| j.state == JobState::Plotting) {
                self.finish(
                    j,
                    JobState::Interrupted,
                    Some("its worker ended mid-job".into()),
                    j.journal.clone(),
                )
                .await?;
                self.note(&format!(
                    "{}: was plotting on this plotter when its worker ended: interrupted \
                     (resume it with --resume on the same paper, or `autopen fleet redo {}`)",
                    j.id, j.id
                ));
            }
            return Ok(Next::Continue);
        }
        match mine.into_iter().next() {
            None => {
                self.note("nothing to resume on this plotter");
                Ok(Next::Continue)
            }
            Some(j) => self.resume(j).await,
        }
    }

    /// Go on with an interrupted job on the same paper, from its journal.
    async fn resume(&mut self, r: JobRecord) -> Result<Next, FleetError> {
        let sheets = match self.sheets(&r, None).await? {
            Ok(s) => s,
            Err(why) => {
                return Err(FleetError::Job {
                    job: r.id,
                    message: format!("cannot resume: {why}"),
                });
            }
        };
        let (me, attempt) = (self.cfg.name.clone(), r.attempt);
        self.fleet
            .update_job(&r.id, |c| {
                (c.attempt == attempt && c.plotter.as_deref() == Some(me.as_str())).then(|| {
                    let mut n = c.clone();
                    n.state = JobState::Plotting;
                    n.error = None;
                    n.note(format!("resumed on {me}"));
                    n
                })
            })
            .await?
            .map_err(|_| FleetError::Job {
                job: r.id.clone(),
                message: "changed on the server meanwhile (redone?); not resumed".into(),
            })?;
        let first = r.sheets_done.min(sheets.len().saturating_sub(1));
        self.note(&format!(
            "{}: resuming sheet {} of {}",
            r.id,
            first + 1,
            sheets.len()
        ));
        for (k, sheet) in sheets.iter().enumerate().skip(first) {
            let resume = k == first && journal::path_for(&sheet.path).exists();
            if k > first && !self.wait_paper(&r, k).await? {
                return Ok(Next::Stop(Some(r.id.clone())));
            }
            if let Some(next) = self.plot_sheet(&r, k, sheet, resume, None).await? {
                return Ok(next);
            }
        }
        self.complete(&r, None).await?;
        Ok(Next::Continue)
    }
}

/// Say "still working" every quarter of the ack wait, so the queue never redelivers a
/// job that is on this plotter's paper.
fn spawn_keepalive(acker: Arc<Acker>, ack_wait: f64) -> tokio::task::JoinHandle<()> {
    let every = Duration::from_secs_f64((ack_wait / 4.0).max(0.1));
    tokio::spawn(async move {
        loop {
            tokio::time::sleep(every).await;
            let _ = acker.ack_with(AckKind::Progress).await;
        }
    })
}

/// Ack a message for good (the server confirms it); retried a few times while the
/// server is away. A failure is harmless: the record says what happened, and a
/// redelivered message of a job no longer queued is dropped.
async fn ack(acker: &Acker) {
    for _ in 0..20 {
        if acker.double_ack().await.is_ok() {
            return;
        }
        tokio::time::sleep(Duration::from_millis(250)).await;
    }
}

/// Run a feeder command for a sheet.
fn feeder(cmd: &str, req: &PaperRequest) -> Result<(), FleetError> {
    let status = std::process::Command::new("sh")
        .arg("-c")
        .arg(cmd)
        .env("AUTOPEN_JOB", &req.job)
        .env("AUTOPEN_SHEET", (req.sheet + 1).to_string())
        .env("AUTOPEN_FILE", &req.file)
        .status()
        .map_err(|e| FleetError::Plotter(format!("--feeder {cmd:?}: {e}")))?;
    if status.success() {
        Ok(())
    } else {
        Err(FleetError::Plotter(format!(
            "--feeder {cmd:?} failed ({status})"
        )))
    }
}

fn poisoned() -> FleetError {
    FleetError::Plotter("a worker thread failed".into())
}
