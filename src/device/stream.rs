//! Streaming a G-code program to a controller.
//!
//! [`connect`] waits for the banner (soft-resetting when none comes), checks for an alarm
//! (unlocking with `$X` only when asked) and [`stream`] sends the lines with GRBL's
//! character-counting flow control (the bytes sent and not yet acknowledged stay within
//! the 128-byte receive buffer) or one line at a time, polls `?` status reports a few times
//! a second, parses every response, stops on `error:N` (or skips it), honours hold /
//! resume / abort requests from a [`Progress`], and keeps the job journal up to date.
//! [`resume_plan`] computes where and how to continue an interrupted job.

use super::DeviceError;
use super::grbl::{self, MachineState, Response, Status};
use super::journal::Journal;
use super::link::{LineReader, Link};
use super::sim::{Dialect, PenModel};
use std::path::PathBuf;
use std::time::Duration;

/// How lines are paced.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Flow {
    /// Keep up to the receive buffer's size of unacknowledged bytes in flight.
    #[default]
    CharacterCounting,
    /// One line at a time: send, wait for its answer, send the next.
    SendWait,
}

/// What to do when the controller rejects a line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum OnError {
    /// Stop the job (feed hold, reset, pen up) and report the line.
    #[default]
    Stop,
    /// Note the error and go on.
    Skip,
}

/// The pen commands of the machine, for aborts and resumes.
#[derive(Clone, Debug, PartialEq)]
pub struct PenCommands {
    /// Lines that lift the pen (and wait for it).
    pub up: Vec<String>,
    /// Lines that lower the pen (and wait for it).
    pub down: Vec<String>,
    /// How the controller's state tells pen down (for tracking the program host-side).
    pub model: PenModel,
}

impl Default for PenCommands {
    fn default() -> Self {
        PenCommands {
            up: vec!["M5".into(), "G4 P0.15".into()],
            down: vec!["M3 S1000".into(), "G4 P0.15".into()],
            model: PenModel::default(),
        }
    }
}

/// Options of a streaming run.
#[derive(Clone, Debug)]
pub struct StreamOptions {
    /// Firmware dialect (Marlin: send-wait, no real-time commands).
    pub dialect: Dialect,
    /// Flow control.
    pub flow: Flow,
    /// Error policy.
    pub on_error: OnError,
    /// Send `$X` when the controller starts in alarm.
    pub unlock: bool,
    /// Receive buffer budget in bytes.
    pub rx_buffer: usize,
    /// Seconds between `?` status polls.
    pub status_interval: f64,
    /// Seconds to wait for the banner (before and after a soft reset).
    pub banner_timeout: f64,
    /// Seconds to wait for one acknowledgement before giving up.
    pub ack_timeout: f64,
    /// Pen commands.
    pub pen: PenCommands,
    /// Journal file to keep up to date, with the program text it belongs to.
    pub journal: Option<PathBuf>,
    /// Seconds of link time between journal writes.
    pub journal_interval: f64,
}

impl Default for StreamOptions {
    fn default() -> Self {
        StreamOptions {
            dialect: Dialect::Grbl,
            flow: Flow::CharacterCounting,
            on_error: OnError::Stop,
            unlock: false,
            rx_buffer: grbl::RX_BUFFER,
            status_interval: 0.2,
            banner_timeout: 2.5,
            ack_timeout: 300.0,
            pen: PenCommands::default(),
            journal: None,
            journal_interval: 0.5,
        }
    }
}

/// A request from the user (keys) to the streamer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    /// Feed hold (`!`).
    Hold,
    /// Resume (`~`).
    Resume,
    /// Stop the job: hold, soft reset, pen up.
    Abort,
}

/// Where the job is, for progress displays.
#[derive(Clone, Debug, PartialEq)]
pub struct ProgressInfo {
    /// Lines acknowledged.
    pub acked: usize,
    /// Lines in the job.
    pub total: usize,
    /// Link-clock seconds since streaming began.
    pub elapsed: f64,
    /// The last status report.
    pub status: Option<Status>,
    /// Whether the streamer holds the job (it sent a feed hold, or the controller reports
    /// one, and no resume since): a key that toggles hold and resume goes by this.
    pub holding: bool,
}

/// Receives progress and may ask for hold/resume/abort.
pub trait Progress {
    /// Called after every response and status report; return a request or `None`.
    fn update(&mut self, info: &ProgressInfo) -> Option<Control>;
    /// A message from the controller or the streamer worth showing.
    fn message(&mut self, _text: &str) {}
}

/// A [`Progress`] that shows nothing and asks nothing.
pub struct Quiet;

impl Progress for Quiet {
    fn update(&mut self, _info: &ProgressInfo) -> Option<Control> {
        None
    }
}

/// How a streaming run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Every line acknowledged and motion finished.
    Completed,
    /// Stopped on request; pen lifted.
    Aborted,
    /// Stopped on a rejected line (file line number, text, error number); pen lifted.
    Rejected {
        /// 1-based line number in the file.
        line: usize,
        /// The line.
        text: String,
        /// GRBL error number.
        code: u8,
    },
    /// The controller raised an alarm.
    Alarm(u8),
    /// The connection was lost; resume with the journal.
    Disconnected,
    /// The controller reset itself (banner in the middle of the job).
    Reset,
}

/// What a streaming run did.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamReport {
    /// How it ended.
    pub outcome: Outcome,
    /// Lines sent.
    pub sent: usize,
    /// Lines acknowledged.
    pub acked: usize,
    /// Index (in the job's lines) of the last acknowledged program line.
    pub last_acked: Option<usize>,
    /// Index of the last program line sent.
    pub last_sent: Option<usize>,
    /// Lines rejected and skipped: (file line, text, code).
    pub skipped: Vec<(usize, String, u8)>,
    /// `[MSG:…]` and other feedback received.
    pub messages: Vec<String>,
    /// Largest number of unacknowledged bytes in flight.
    pub max_unacked: usize,
    /// Link-clock seconds from the first line sent to the end of motion.
    pub plot_time: f64,
    /// The last status report.
    pub last_status: Option<Status>,
}

/// One line to send: text, and its index in the program (None for lines the streamer adds).
#[derive(Clone, Debug, PartialEq)]
pub struct JobLine {
    /// The text, without line ending.
    pub text: String,
    /// Index into the program's lines.
    pub index: Option<usize>,
    /// 1-based line number in the file (0 for added lines).
    pub file_line: usize,
}

/// What the controller said when we connected.
#[derive(Clone, Debug, PartialEq)]
pub struct Hello {
    /// Version from the banner (`1.1h`), or `marlin`.
    pub version: String,
    /// Whether a soft reset was needed to get the banner.
    pub reset: bool,
    /// The first status report, when the dialect has them.
    pub status: Option<Status>,
    /// Messages seen while connecting.
    pub messages: Vec<String>,
}

fn secs(s: f64) -> Duration {
    Duration::from_secs_f64(s.max(0.0))
}

/// Wait for the banner (soft-reset once if it does not come), report an alarm state
/// (unlocking with `$X` when `opts.unlock`), and return what the controller said.
pub fn connect(
    link: &mut dyn Link,
    reader: &mut LineReader,
    opts: &StreamOptions,
) -> Result<Hello, DeviceError> {
    let port = link.name();
    let mut seen: Vec<String> = Vec::new();
    let mut alarm: Option<u8> = None;
    let mut messages = Vec::new();
    let mut version = None;
    let mut reset = false;
    for attempt in 0..2 {
        if attempt == 1 {
            reset = true;
            match opts.dialect {
                Dialect::Grbl => {
                    // a controller that kept the state of an interrupted job may still be
                    // moving: a reset now would stop it dead (ALARM:3, position lost), so
                    // let it finish what it has first
                    wait_until_stopped(link, reader, opts.ack_timeout)?;
                    link.write(&[grbl::SOFT_RESET])?
                }
                Dialect::Marlin => link.write(b"M115\n")?,
            }
        }
        let end = link.now() + opts.banner_timeout;
        while link.now() < end && version.is_none() {
            let Some(l) = reader.read_until(link, end)? else {
                break;
            };
            match grbl::parse_response(&l) {
                Response::Banner(v) if opts.dialect == Dialect::Grbl => version = Some(v),
                Response::MarlinStart if opts.dialect == Dialect::Marlin => {
                    version = Some("marlin".into())
                }
                Response::Ok if opts.dialect == Dialect::Marlin && attempt == 1 => {
                    version = Some("marlin".into())
                }
                Response::Alarm(n) => alarm = Some(n),
                Response::Message(m) => messages.push(m),
                _ => seen.push(l),
            }
        }
        if version.is_some() {
            break;
        }
    }
    let Some(version) = version else {
        let what = match opts.dialect {
            Dialect::Grbl => "no 'Grbl 1.1' banner",
            Dialect::Marlin => "no Marlin 'start' or 'ok'",
        };
        let got = match seen.first() {
            Some(l) => format!(" (it sent {:?})", l.chars().take(40).collect::<String>()),
            None => " (it sent nothing)".into(),
        };
        return Err(DeviceError::NotAController {
            port,
            message: format!(
                "{what} within {:.1} s, even after a reset{got}",
                opts.banner_timeout
            ),
        });
    };
    if opts.dialect == Dialect::Marlin {
        return Ok(Hello {
            version,
            reset,
            status: None,
            messages,
        });
    }
    if version.split('.').next() != Some("1") || !version.starts_with("1.1") {
        messages.push(format!("untested GRBL version {version}"));
    }
    let mut status = query_status(link, reader, 1.0)?;
    let in_alarm = status
        .as_ref()
        .is_some_and(|s| s.state == Some(MachineState::Alarm));
    if in_alarm || alarm.is_some() {
        let code = alarm.unwrap_or(0);
        if !opts.unlock {
            return Err(DeviceError::Alarm {
                port,
                code,
                meaning: if code == 0 {
                    "locked; homing or unlock required".into()
                } else {
                    grbl::alarm_message(code).into()
                },
                hint: "; home it (autopen home) or pass --unlock to send $X".into(),
            });
        }
        link.write(b"$X\n")?;
        wait_ok(link, reader, 2.0, "$X")?;
        status = query_status(link, reader, 1.0)?;
    }
    Ok(Hello {
        version,
        reset,
        status,
        messages,
    })
}

/// Poll status reports until the machine is not moving (or nothing answers, or
/// `timeout` seconds pass).
fn wait_until_stopped(
    link: &mut dyn Link,
    reader: &mut LineReader,
    timeout: f64,
) -> Result<(), DeviceError> {
    let end = link.now() + timeout;
    while link.now() < end {
        let Some(s) = query_status(link, reader, 0.5)? else {
            return Ok(());
        };
        let moving = matches!(
            s.state,
            Some(
                MachineState::Run
                    | MachineState::Jog
                    | MachineState::Home
                    | MachineState::Hold(true)
            )
        );
        if !moving {
            return Ok(());
        }
        let pause = link.now() + 0.2;
        while link.now() < pause {
            if reader.read_until(link, pause)?.is_none() {
                break;
            }
        }
    }
    Ok(())
}

/// Ask for a status report and wait up to `timeout` seconds for it.
pub fn query_status(
    link: &mut dyn Link,
    reader: &mut LineReader,
    timeout: f64,
) -> Result<Option<Status>, DeviceError> {
    link.write(&[grbl::STATUS_QUERY])?;
    let end = link.now() + timeout;
    while link.now() < end {
        match reader.read_until(link, end)? {
            Some(l) => {
                if let Response::Status(s) = grbl::parse_response(&l) {
                    return Ok(Some(s));
                }
            }
            None => break,
        }
    }
    Ok(None)
}

/// Wait for `ok` (error on `error:N` or timeout).
pub fn wait_ok(
    link: &mut dyn Link,
    reader: &mut LineReader,
    timeout: f64,
    what: &str,
) -> Result<(), DeviceError> {
    let end = link.now() + timeout;
    while link.now() < end {
        let Some(l) = reader.read_until(link, end)? else {
            break;
        };
        match grbl::parse_response(&l) {
            Response::Ok => return Ok(()),
            Response::Error(code) => {
                return Err(DeviceError::Rejected {
                    line: 0,
                    text: what.into(),
                    code,
                    meaning: grbl::error_message(code).into(),
                });
            }
            Response::Alarm(code) => {
                return Err(DeviceError::Alarm {
                    port: link.name(),
                    code,
                    meaning: grbl::alarm_message(code).into(),
                    hint: String::new(),
                });
            }
            _ => {}
        }
    }
    Err(DeviceError::Timeout {
        port: link.name(),
        seconds: timeout,
        what: format!("answer to {what}"),
    })
}

/// Send lines one at a time, each waiting for its `ok` (machine commands: pen, jog, origin).
pub fn send_commands(
    link: &mut dyn Link,
    reader: &mut LineReader,
    lines: &[String],
    timeout: f64,
) -> Result<(), DeviceError> {
    for l in lines {
        link.write(format!("{l}\n").as_bytes())?;
        wait_ok(link, reader, timeout, l)?;
    }
    Ok(())
}

struct Journaling {
    path: PathBuf,
    journal: Journal,
    last_write: f64,
}

impl Journaling {
    fn save(&mut self, now: f64, force: bool, interval: f64) -> Result<(), DeviceError> {
        if force || now - self.last_write >= interval {
            self.journal.write(&self.path)?;
            self.last_write = now;
        }
        Ok(())
    }
}

/// Stream `lines` over `link` (after [`connect`]). `journal` is the job's journal state
/// when one is kept (it is updated and written to `opts.journal`).
pub fn stream(
    link: &mut dyn Link,
    reader: &mut LineReader,
    lines: &[JobLine],
    opts: &StreamOptions,
    journal: Option<Journal>,
    progress: &mut dyn Progress,
) -> Result<StreamReport, DeviceError> {
    let mut jr = match (journal, &opts.journal) {
        (Some(j), Some(p)) => Some(Journaling {
            path: p.clone(),
            journal: j,
            last_write: f64::NEG_INFINITY,
        }),
        _ => None,
    };
    let grbl_rt = opts.dialect == Dialect::Grbl;
    let flow = if opts.dialect == Dialect::Marlin {
        Flow::SendWait
    } else {
        opts.flow
    };
    let mut report = StreamReport {
        outcome: Outcome::Completed,
        sent: 0,
        acked: 0,
        last_acked: None,
        last_sent: None,
        skipped: Vec::new(),
        messages: Vec::new(),
        max_unacked: 0,
        plot_time: 0.0,
        last_status: None,
    };
    let t0 = link.now();
    let mut inflight: std::collections::VecDeque<(usize, usize)> = Default::default();
    let mut used = 0usize;
    let mut next = 0usize;
    let mut next_poll = t0;
    let mut last_progress = t0;
    let mut control: Option<Control> = None;
    let mut holding = false;
    // the work coordinate offset, which GRBL reports only every few status reports
    let mut wco = [0.0; 3];

    // End the job before its last line: journal where it stands and report.
    macro_rules! end_early {
        ($outcome:expr) => {{
            report.outcome = $outcome;
            if let Some(j) = jr.as_mut() {
                j.save(link.now(), true, 0.0)?;
            }
            report.plot_time = link.now() - t0;
            return Ok(report);
        }};
    }
    macro_rules! disconnected {
        ($e:expr) => {
            match $e {
                Ok(v) => v,
                Err(DeviceError::Disconnected(_)) => end_early!(Outcome::Disconnected),
                Err(e) => return Err(e),
            }
        };
    }

    loop {
        // user requests
        if let Some(c) = control.take() {
            match c {
                Control::Hold if grbl_rt && !holding => {
                    disconnected!(link.write(&[grbl::FEED_HOLD]));
                    holding = true;
                    progress.message("feed hold");
                }
                Control::Resume if grbl_rt && holding => {
                    disconnected!(link.write(&[grbl::CYCLE_START]));
                    holding = false;
                    progress.message("resumed");
                }
                Control::Abort => {
                    disconnected!(stop_job(link, reader, opts, &mut report));
                    end_early!(Outcome::Aborted);
                }
                _ => {}
            }
        }
        // send what fits
        while next < lines.len() && !holding {
            let len = lines[next].text.len() + 1;
            let fits = match flow {
                Flow::SendWait => inflight.is_empty(),
                Flow::CharacterCounting => inflight.is_empty() || used + len <= opts.rx_buffer,
            };
            if !fits {
                break;
            }
            let mut bytes = lines[next].text.clone().into_bytes();
            bytes.push(b'\n');
            disconnected!(link.write(&bytes));
            inflight.push_back((next, len));
            used += len;
            report.max_unacked = report.max_unacked.max(used);
            report.sent += 1;
            if let Some(i) = lines[next].index {
                report.last_sent = Some(i);
                if let Some(j) = jr.as_mut() {
                    j.journal.sent = Some(i);
                }
            }
            next += 1;
        }
        if next >= lines.len() && inflight.is_empty() {
            break;
        }
        let now = link.now();
        if grbl_rt && now >= next_poll {
            disconnected!(link.write(&[grbl::STATUS_QUERY]));
            next_poll = now + opts.status_interval;
        }
        let wait = if grbl_rt {
            (next_poll - link.now()).max(0.001)
        } else {
            opts.status_interval
        };
        let line = disconnected!(reader.read_line(link, secs(wait)));
        let Some(line) = line else {
            if link.now() - last_progress > opts.ack_timeout && !holding {
                return Err(DeviceError::Timeout {
                    port: link.name(),
                    seconds: opts.ack_timeout,
                    what: "acknowledgement".into(),
                });
            }
            control = progress.update(&ProgressInfo {
                acked: report.acked,
                total: lines.len(),
                elapsed: link.now() - t0,
                status: report.last_status.clone(),
                holding,
            });
            continue;
        };
        match grbl::parse_response(&line) {
            Response::Ok => {
                last_progress = link.now();
                if let Some((i, len)) = inflight.pop_front() {
                    used -= len;
                    report.acked += 1;
                    if let Some(idx) = lines[i].index {
                        report.last_acked = Some(idx);
                        if let Some(j) = jr.as_mut() {
                            j.journal.acked = Some(idx);
                            j.journal.acked_file_line = Some(lines[i].file_line);
                            j.save(link.now(), false, opts.journal_interval)?;
                        }
                    }
                }
            }
            Response::Error(code) => {
                last_progress = link.now();
                let Some((i, len)) = inflight.pop_front() else {
                    report.messages.push(format!("unexpected error:{code}"));
                    continue;
                };
                used -= len;
                report.acked += 1;
                let l = &lines[i];
                if let Some(idx) = l.index {
                    report.last_acked = Some(idx);
                    if let Some(j) = jr.as_mut() {
                        j.journal.acked = Some(idx);
                        j.journal.acked_file_line = Some(l.file_line);
                    }
                }
                match opts.on_error {
                    OnError::Skip => {
                        progress.message(&format!(
                            "line {}: {:?}: error:{code} ({}); skipped",
                            l.file_line,
                            l.text,
                            grbl::error_message(code)
                        ));
                        report.skipped.push((l.file_line, l.text.clone(), code));
                    }
                    OnError::Stop => {
                        let (file_line, text) = (l.file_line, l.text.clone());
                        disconnected!(stop_job(link, reader, opts, &mut report));
                        report.outcome = Outcome::Rejected {
                            line: file_line,
                            text,
                            code,
                        };
                        if let Some(j) = jr.as_mut() {
                            j.save(link.now(), true, 0.0)?;
                        }
                        report.plot_time = link.now() - t0;
                        return Ok(report);
                    }
                }
            }
            Response::Alarm(code) => {
                report.outcome = Outcome::Alarm(code);
                progress.message(&format!("ALARM:{code} ({})", grbl::alarm_message(code)));
                if let Some(j) = jr.as_mut() {
                    j.save(link.now(), true, 0.0)?;
                }
                report.plot_time = link.now() - t0;
                return Ok(report);
            }
            Response::Status(s) => {
                if let Some(o) = s.wco {
                    wco = o;
                }
                if let Some(j) = jr.as_mut() {
                    // Idle: the planner is empty, so every acknowledged line has been executed
                    if s.state == Some(MachineState::Idle) {
                        j.journal.done = j.journal.acked;
                    }
                    if let Some(p) = s.work_position(wco) {
                        j.journal.seen = Some(p);
                    }
                }
                if let Some(st) = s.state {
                    // the controller's word counts: a hold in Idle is ignored by GRBL
                    holding = matches!(st, MachineState::Hold(_));
                }
                report.last_status = Some(s);
            }
            Response::Banner(_) | Response::MarlinStart => {
                report.outcome = Outcome::Reset;
                if let Some(j) = jr.as_mut() {
                    j.save(link.now(), true, 0.0)?;
                }
                report.plot_time = link.now() - t0;
                return Ok(report);
            }
            Response::Message(m) | Response::Feedback(m) => {
                progress.message(&m);
                report.messages.push(m);
            }
            Response::Setting(..) | Response::Other(_) => {}
        }
        control = progress.update(&ProgressInfo {
            acked: report.acked,
            total: lines.len(),
            elapsed: link.now() - t0,
            status: report.last_status.clone(),
            holding,
        });
    }
    // everything acknowledged: wait for the motion to finish
    if grbl_rt {
        loop {
            let s = disconnected!(query_status(link, reader, 1.0));
            if let Some(s) = s {
                let idle = s.state == Some(MachineState::Idle);
                if let Some(st) = s.state {
                    holding = matches!(st, MachineState::Hold(_));
                }
                report.last_status = Some(s);
                if idle {
                    break;
                }
            }
            let c = progress.update(&ProgressInfo {
                acked: report.acked,
                total: lines.len(),
                elapsed: link.now() - t0,
                status: report.last_status.clone(),
                holding,
            });
            match c {
                Some(Control::Abort) => {
                    disconnected!(stop_job(link, reader, opts, &mut report));
                    end_early!(Outcome::Aborted);
                }
                Some(Control::Hold) => {
                    disconnected!(link.write(&[grbl::FEED_HOLD]));
                    holding = true;
                    progress.message("feed hold");
                }
                Some(Control::Resume) => {
                    disconnected!(link.write(&[grbl::CYCLE_START]));
                    holding = false;
                    progress.message("resumed");
                }
                None => {}
            }
            let wait_until = link.now() + opts.status_interval;
            while link.now() < wait_until {
                if disconnected!(reader.read_until(link, wait_until)).is_none() {
                    break;
                }
            }
        }
    }
    report.plot_time = link.now() - t0;
    if let Some(j) = jr.as_mut() {
        j.journal.complete = report.outcome == Outcome::Completed;
        if j.journal.complete {
            j.journal.done = j.journal.acked;
        }
        j.save(link.now(), true, 0.0)?;
    }
    Ok(report)
}

/// Stop a job safely: feed hold, wait until stopped, soft reset, wait for the banner, pen
/// up. Fills `report.last_status` with where it stopped.
fn stop_job(
    link: &mut dyn Link,
    reader: &mut LineReader,
    opts: &StreamOptions,
    report: &mut StreamReport,
) -> Result<(), DeviceError> {
    if opts.dialect == Dialect::Marlin {
        // Marlin has no real-time hold: wait for the line in flight, then lift the pen
        let _ = wait_ok(link, reader, opts.ack_timeout, "last line");
        return send_commands(link, reader, &opts.pen.up, opts.ack_timeout);
    }
    link.write(&[grbl::FEED_HOLD])?;
    let end = link.now() + 30.0;
    while link.now() < end {
        if let Some(s) = query_status(link, reader, 0.5)? {
            let stopped = matches!(
                s.state,
                Some(MachineState::Hold(false) | MachineState::Idle | MachineState::Alarm)
            );
            report.last_status = Some(s);
            if stopped {
                break;
            }
        }
    }
    link.write(&[grbl::SOFT_RESET])?;
    let end = link.now() + opts.banner_timeout.max(1.0);
    while link.now() < end {
        match reader.read_until(link, end)? {
            Some(l) => {
                if let Response::Banner(_) = grbl::parse_response(&l) {
                    break;
                }
            }
            None => break,
        }
    }
    // the reset leaves the pen up on spindle machines; lift explicitly for every kind
    send_commands(link, reader, &opts.pen.up, 10.0)?;
    if let Some(s) = query_status(link, reader, 1.0)? {
        report.last_status = Some(s);
    }
    Ok(())
}

/// How to continue an interrupted job.
#[derive(Clone, Debug, PartialEq)]
pub struct ResumePlan {
    /// Index of the first program line still to send.
    pub start: usize,
    /// Lines that restore the state first: pen up, units, distance mode, travel to the
    /// resume point, pen as it was, motion mode and feed.
    pub preamble: Vec<String>,
    /// How the resume point was found.
    pub how: String,
}

fn fmt_num(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// Where to resume `program` (its lines' texts) given the journal and the machine's work
/// position now (from a status report), or `None` when the position is unknown (power
/// loss), in which case the last acknowledged line is taken.
///
/// After a disconnect the controller executes every line it received, which is some
/// line between the last acknowledged and the last sent; the latest of those whose end
/// point is where the machine stands is the last one executed. Lines in between that
/// do not move only change modal state, which the preamble restores anyway.
pub fn resume_plan(
    program: &[String],
    journal: &Journal,
    work_position: Option<[f64; 3]>,
    pen: &PenCommands,
    dialect: Dialect,
) -> ResumePlan {
    let tracked = super::sim::interp::track(program, pen.model, dialect);
    let lo = journal.acked;
    let hi = journal.sent.or(lo);
    // without a position: the last line known executed (nothing skipped; at worst a few
    // moves drawn again)
    let mut done: Option<usize> = journal.done;
    let mut position_known = false;
    let mut how = match journal.done {
        Some(i) => format!(
            "after program line {}, the last one known executed (machine position unknown)",
            i + 1
        ),
        None => "from the beginning (machine position unknown)".into(),
    };
    if let (Some(p), Some(hi)) = (work_position, hi) {
        // executed lines lie between the last known executed and the last sent
        let from = journal.done.or(lo).unwrap_or(0);
        let near = |w: [f64; 3]| (0..2).all(|k| (w[k] - p[k]).abs() < 0.01);
        let start_matches = lo.is_none() && near([0.0; 3]);
        let mut found = None;
        for i in (from..=hi.min(tracked.len().saturating_sub(1))).rev() {
            if near(tracked[i].work) {
                found = Some(i);
                break;
            }
        }
        if let Some(i) = found {
            done = Some(i);
            how = format!(
                "after program line {} (the machine stands at its end point)",
                i + 1
            );
            position_known = true;
        } else if start_matches {
            done = None;
            position_known = true;
        } else {
            how.push_str("; the machine stands at no line's end point (power loss?)");
        }
    }
    // Position unknown (power loss): go on from where the last status report saw the
    // head, on the first line after the last one known executed whose move passes there.
    if !position_known && let (Some(seen), Some(hi)) = (journal.seen, hi) {
        let first = done.map_or(1, |d| d + 1).max(1);
        let last = hi.min(tracked.len().saturating_sub(1));
        let on_move = |i: usize| {
            let (a, b) = (tracked[i - 1].work, tracked[i].work);
            // mid-move only for absolute straight moves (a relative move from elsewhere
            // would end elsewhere)
            let linear = matches!(tracked[i].modal.motion, 0 | 1) && tracked[i].modal.absolute;
            let d = point_segment_distance_3(seen, a, b);
            (linear && d < 0.01) || dist3(seen, a) < 0.01
        };
        if let Some(i) = (first..=last).find(|&i| on_move(i)) {
            let mut plan = preamble_at(&tracked[i - 1], seen, pen);
            plan.start = i;
            plan.how = format!(
                "at program line {}, from X{} Y{} where the last status report saw the head \
                 (machine position unknown: the motion since that report is drawn again)",
                i + 1,
                fmt_num(seen[0]),
                fmt_num(seen[1])
            );
            return plan;
        }
    }
    let start = done.map_or(0, |d| d + 1);
    let Some(d) = done else {
        return ResumePlan {
            start,
            preamble: Vec::new(),
            how,
        };
    };
    let mut plan = preamble_at(&tracked[d], tracked[d].work, pen);
    plan.start = start;
    plan.how = how;
    plan
}

/// Distance between two points, mm.
fn dist3(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Distance from `p` to the segment from `a` to `b`, mm.
fn point_segment_distance_3(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let ap = [p[0] - a[0], p[1] - a[1], p[2] - a[2]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2];
    let t = if len2 > 0.0 {
        ((ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist3(p, [a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2]])
}

/// The lines that restore the state `st` (after some program line) with the head at
/// `at` (work coordinates): pen up, units, absolute mode, travel, the pen as it was, the
/// motion mode and feed, relative mode if it was on. `start` and `how` are left empty.
fn preamble_at(st: &super::sim::interp::Tracked, at: [f64; 3], pen: &PenCommands) -> ResumePlan {
    let mut pre: Vec<String> = pen.up.clone();
    let u = if st.modal.metric { 1.0 } else { 25.4 };
    pre.push(if st.modal.metric { "G21" } else { "G20" }.into());
    pre.push("G90".into());
    pre.push(format!(
        "G0 X{} Y{}",
        fmt_num(at[0] / u),
        fmt_num(at[1] / u)
    ));
    if st.pen_down {
        pre.extend(pen.down.iter().cloned());
    }
    let motion = match st.modal.motion {
        0 => "G0",
        1 => "G1",
        2 => "G2",
        3 => "G3",
        _ => "G80",
    };
    match st.modal.feed {
        Some(f) => pre.push(format!("{motion} F{}", fmt_num(f / u))),
        None => pre.push(motion.into()),
    }
    if !st.modal.absolute {
        pre.push("G91".into());
    }
    ResumePlan {
        start: 0,
        preamble: pre,
        how: String::new(),
    }
}

/// The job lines for a resume: the preamble, then the program from `plan.start`.
pub fn resume_lines(
    program: &[crate::gcode::parse::ProgramLine],
    plan: &ResumePlan,
) -> Vec<JobLine> {
    plan.preamble
        .iter()
        .map(|t| JobLine {
            text: t.clone(),
            index: None,
            file_line: 0,
        })
        .chain(
            program
                .iter()
                .enumerate()
                .skip(plan.start)
                .map(|(i, l)| JobLine {
                    text: l.text.clone(),
                    index: Some(i),
                    file_line: l.number,
                }),
        )
        .collect()
}

/// The job lines of a whole program.
pub fn job_lines(program: &[crate::gcode::parse::ProgramLine]) -> Vec<JobLine> {
    program
        .iter()
        .enumerate()
        .map(|(i, l)| JobLine {
            text: l.text.clone(),
            index: Some(i),
            file_line: l.number,
        })
        .collect()
}

/// Connect and stream a whole program: the one call `autopen plot` and `autopen write
/// --plot` make. With `source` (the G-code file and its text) a journal is kept at
/// `opts.journal` (or beside the file) from the first line on.
pub fn run_job(
    link: &mut dyn Link,
    program: &[crate::gcode::parse::ProgramLine],
    opts: &StreamOptions,
    source: Option<(&std::path::Path, &str)>,
    progress: &mut dyn Progress,
) -> Result<(Hello, StreamReport), DeviceError> {
    let mut reader = LineReader::new();
    let hello = connect(link, &mut reader, opts)?;
    for m in &hello.messages {
        progress.message(m);
    }
    let mut opts = opts.clone();
    let journal = source.map(|(path, text)| {
        if opts.journal.is_none() {
            opts.journal = Some(super::journal::path_for(path));
        }
        Journal::new(path, text, program.len())
    });
    let report = stream(
        link,
        &mut reader,
        &job_lines(program),
        &opts,
        journal,
        progress,
    )?;
    Ok((hello, report))
}

/// Connect and continue an interrupted job from its journal (see [`resume_plan`]).
pub fn resume_job(
    link: &mut dyn Link,
    program: &[crate::gcode::parse::ProgramLine],
    opts: &StreamOptions,
    source: (&std::path::Path, &str),
    progress: &mut dyn Progress,
) -> Result<(ResumePlan, StreamReport), DeviceError> {
    let mut opts = opts.clone();
    let jpath = opts
        .journal
        .clone()
        .unwrap_or_else(|| super::journal::path_for(source.0));
    opts.journal = Some(jpath.clone());
    let journal = Journal::read(&jpath, source.1)?;
    if journal.complete {
        return Err(DeviceError::Journal {
            path: jpath,
            message: "the job already completed; nothing to resume".into(),
        });
    }
    let mut reader = LineReader::new();
    let hello = connect(link, &mut reader, &opts)?;
    let pos = hello
        .status
        .as_ref()
        .and_then(|s| s.work_position([0.0; 3]));
    let texts: Vec<String> = program.iter().map(|l| l.text.clone()).collect();
    let plan = resume_plan(&texts, &journal, pos, &opts.pen, opts.dialect);
    progress.message(&format!("resuming {}", plan.how));
    let lines = resume_lines(program, &plan);
    let report = stream(link, &mut reader, &lines, &opts, Some(journal), progress)?;
    Ok((plan, report))
}
