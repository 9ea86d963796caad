//! The worker's plotter: a thread that owns the serial link and one job-API session on
//! it (connected once, before any job is taken, and carrying every job), plotting the
//! sheets the worker sends it, with the live progress the heartbeat reads.

use super::FleetError;
use super::worker::{WorkerConfig, WorkerHooks};
use autopen::device::port::SerialLink;
use autopen::device::stream::{Control, Outcome, Progress, ProgressInfo, StreamOptions};
use autopen::job::{JobSettings, PlotJob, Session, Start};
use autopen::machine::Machine;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// The plotter: a thread that owns the serial link and one [`Session`] on it (connected
/// once, carrying every job), plotting the sheets it is sent.
pub(super) struct Device {
    tx: std::sync::mpsc::Sender<Request>,
    machine: Machine,
    settings: JobSettings,
}

/// A sheet to plot, and where to send how it ended.
struct Request {
    sheet: LocalSheet,
    start: Start,
    /// Lines that load the paper first (the profile's feeder), or none.
    feed: Vec<String>,
    progress: SheetProgress,
    reply: tokio::sync::oneshot::Sender<SheetEnd>,
}

/// A sheet as the worker keeps it: a planned job on its local file (the journal is
/// beside it).
#[derive(Clone)]
pub(super) struct LocalSheet {
    pub(super) path: PathBuf,
    pub(super) job: PlotJob,
}

/// How far the job on the plotter is: the streamer writes it, the heartbeat reads it.
#[derive(Clone, Debug, Default)]
pub(super) struct Live {
    pub(super) job: Option<String>,
    pub(super) sheet: usize,
    pub(super) sheets: usize,
    pub(super) acked: usize,
    pub(super) total: usize,
    pub(super) since: Option<Instant>,
}

impl Live {
    /// Fraction of the whole job done.
    pub(super) fn fraction(&self) -> f64 {
        if self.sheets == 0 {
            return 0.0;
        }
        let within = if self.total > 0 {
            self.acked as f64 / self.total as f64
        } else {
            0.0
        };
        ((self.sheet as f64 + within) / self.sheets as f64).clamp(0.0, 1.0)
    }

    /// Seconds left at the pace so far.
    pub(super) fn eta(&self) -> Option<f64> {
        let f = self.fraction();
        let t = self.since?.elapsed().as_secs_f64();
        (f > 0.01).then(|| t / f * (1.0 - f))
    }
}

/// The streamer's progress: into [`Live`]; a stop request becomes an abort (pen up).
pub(super) struct SheetProgress {
    pub(super) live: Arc<Mutex<Live>>,
    pub(super) stop: Arc<AtomicBool>,
    pub(super) aborted: bool,
}

impl Progress for SheetProgress {
    fn update(&mut self, info: &ProgressInfo) -> Option<Control> {
        if let Ok(mut l) = self.live.lock() {
            l.acked = info.acked;
            l.total = info.total;
        }
        if self.stop.load(Ordering::Relaxed) && !self.aborted {
            self.aborted = true;
            return Some(Control::Abort);
        }
        None
    }
}

/// How a sheet ended, for the job.
pub(super) enum SheetEnd {
    /// Every line executed.
    Done,
    /// Stopped part way (the journal says where).
    Interrupted(String),
    /// Refused by the controller.
    Failed(String),
}

impl Device {
    /// Open the port, start the plotter's thread and greet the controller (banner, alarm
    /// check) before any job is taken: a port with no plotter on it is an error now, not
    /// an interrupted job later.
    pub(super) fn open(
        cfg: &WorkerConfig,
        hooks: &Arc<Mutex<Box<dyn WorkerHooks>>>,
    ) -> Result<Device, FleetError> {
        let m = &cfg.machine;
        let link = SerialLink::open(&cfg.port, cfg.baud.unwrap_or(m.baud))
            .map_err(|e| FleetError::Plotter(e.to_string()))?;
        let settings = JobSettings {
            unlock: cfg.unlock,
            ..Default::default()
        };
        let (tx, rx) = std::sync::mpsc::channel();
        let (hello_tx, hello_rx) = std::sync::mpsc::channel();
        let options = autopen::job::stream_options(m, cfg.unlock);
        std::thread::Builder::new()
            .name(format!("plotter {}", cfg.name))
            .spawn(move || plotter_thread(link, options, rx, hello_tx))
            .map_err(|e| FleetError::Plotter(format!("cannot start the plotter thread: {e}")))?;
        let messages = hello_rx
            .recv()
            .map_err(|_| FleetError::Plotter("the plotter thread ended".into()))?
            .map_err(FleetError::Plotter)?;
        if let Ok(mut h) = hooks.lock() {
            for m in messages {
                h.note(&format!("{}: {m}", cfg.port));
            }
        }
        Ok(Device {
            tx,
            machine: m.clone(),
            settings,
        })
    }

    /// Plan a local sheet (parse, preflight).
    pub(super) fn load(&self, path: PathBuf, text: String) -> Result<LocalSheet, String> {
        let job = PlotJob::from_text(&path, text, &self.machine, &self.settings)
            .map_err(|e| e.to_string())?;
        Ok(LocalSheet { path, job })
    }

    /// Plot one sheet from its start, or resume it from its journal.
    pub(super) async fn plot(
        &self,
        sheet: LocalSheet,
        start: Start,
        feed: Vec<String>,
        progress: SheetProgress,
    ) -> SheetEnd {
        let (reply, answer) = tokio::sync::oneshot::channel();
        let req = Request {
            sheet,
            start,
            feed,
            progress,
            reply,
        };
        if self.tx.send(req).is_err() {
            return SheetEnd::Interrupted("the plotter thread ended".into());
        }
        answer
            .await
            .unwrap_or_else(|_| SheetEnd::Interrupted("the plotter thread ended".into()))
    }
}

/// The plotter's thread: connect (telling `hello` the controller's messages, or why it
/// failed), then plot each sheet sent, all on the same session.
fn plotter_thread(
    mut link: SerialLink,
    options: StreamOptions,
    rx: std::sync::mpsc::Receiver<Request>,
    hello: std::sync::mpsc::Sender<Result<Vec<String>, String>>,
) {
    let mut session =
        match Session::connect(&mut link, &options, &mut autopen::device::stream::Quiet) {
            Ok(s) => {
                let _ = hello.send(Ok(s.hello().messages.clone()));
                s
            }
            Err(e) => {
                let _ = hello.send(Err(e.to_string()));
                return;
            }
        };
    while let Ok(mut req) = rx.recv() {
        // a feeder takes its time: a minute per line at most
        if let Err(e) = session.send(&req.feed, 60.0) {
            let end = SheetEnd::Interrupted(format!("loading paper: {e}"));
            let _ = req.reply.send(end);
            continue;
        }
        let end = match req
            .sheet
            .job
            .run(&mut session, req.start, &mut req.progress)
        {
            Ok(report) => sheet_end(&report.stream.outcome),
            Err(e) => SheetEnd::Interrupted(e.to_string()),
        };
        let _ = req.reply.send(end);
    }
}

/// How a sheet's streaming run ended, for its job.
fn sheet_end(outcome: &Outcome) -> SheetEnd {
    use autopen::device::grbl::{alarm_message, error_message};
    match outcome {
        Outcome::Completed => SheetEnd::Done,
        Outcome::Rejected { line, text, code } => SheetEnd::Failed(format!(
            "line {line} {text:?} rejected: error:{code} ({})",
            error_message(*code)
        )),
        Outcome::Aborted => SheetEnd::Interrupted("stopped on request, pen up".into()),
        Outcome::Alarm(c) => SheetEnd::Interrupted(format!("ALARM:{c} ({})", alarm_message(*c))),
        Outcome::Disconnected => SheetEnd::Interrupted("the connection was lost".into()),
        Outcome::Reset => SheetEnd::Interrupted("the controller reset".into()),
    }
}
