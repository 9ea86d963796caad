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
use std::collections::VecDeque;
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
    /// Seconds without any answer to status polls after which the controller counts as
    /// silent (GRBL answers `?` at once, in dwells, holds and alarms too).
    pub silence_timeout: f64,
    /// Pen commands.
    pub pen: PenCommands,
    /// Journal file to keep up to date, with the program text it belongs to.
    pub journal: Option<PathBuf>,
    /// Least seconds of link time between journal writes made for status reports alone
    /// (a line to send not yet covered by the journal is always written first).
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
            silence_timeout: 4.0,
            pen: PenCommands::default(),
            journal: None,
            journal_interval: 0.0,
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
    let banner = wait_for_banner(link, reader, opts)?;
    let mut messages = banner.messages;
    if opts.dialect == Dialect::Marlin {
        return Ok(Hello {
            version: banner.version,
            reset: banner.reset,
            status: None,
            messages,
        });
    }
    let version = banner.version;
    if version.split('.').next() != Some("1") || !version.starts_with("1.1") {
        messages.push(format!("untested GRBL version {version}"));
    }
    let status = check_alarm(link, reader, opts, banner.alarm)?;
    // noise before the banner (a board booting, a stale line) is not the job's concern
    let _ = reader.take_fault();
    Ok(Hello {
        version,
        reset: banner.reset,
        status,
        messages,
    })
}

/// What came before and with the banner.
struct Banner {
    /// Version from the banner (`1.1h`), or `marlin`.
    version: String,
    /// Whether a soft reset was needed to get it.
    reset: bool,
    /// An `ALARM:N` seen meanwhile.
    alarm: Option<u8>,
    /// `[MSG:…]` lines seen meanwhile.
    messages: Vec<String>,
}

/// Read lines until the banner (GRBL) or `start`/`ok` (Marlin) comes; when none comes
/// within the banner timeout, reset once (GRBL: after letting a moving machine stop) and
/// wait again. Nothing that answers like a controller is an error saying what came.
fn wait_for_banner(
    link: &mut dyn Link,
    reader: &mut LineReader,
    opts: &StreamOptions,
) -> Result<Banner, DeviceError> {
    let mut seen: Vec<String> = Vec::new();
    let mut alarm: Option<u8> = None;
    let mut messages = Vec::new();
    let mut version = None;
    for attempt in 0..2 {
        if attempt == 1 {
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
        if let Some(version) = version.take() {
            return Ok(Banner {
                version,
                reset: attempt == 1,
                alarm,
                messages,
            });
        }
    }
    let what = match opts.dialect {
        Dialect::Grbl => "no 'Grbl 1.1' banner",
        Dialect::Marlin => "no Marlin 'start' or 'ok'",
    };
    let got = match seen.first() {
        Some(l) => format!(" (it sent {:?})", l.chars().take(40).collect::<String>()),
        None => " (it sent nothing)".into(),
    };
    Err(DeviceError::NotAController {
        port: link.name(),
        message: format!(
            "{what} within {:.1} s, even after a reset{got}",
            opts.banner_timeout
        ),
    })
}

/// The first status report, after unlocking (`$X`, when `opts.unlock`) a controller in
/// alarm (`alarm`: an `ALARM:N` already seen) — or the alarm as an error saying what to do.
pub fn check_alarm(
    link: &mut dyn Link,
    reader: &mut LineReader,
    opts: &StreamOptions,
    alarm: Option<u8>,
) -> Result<Option<Status>, DeviceError> {
    let status = query_status(link, reader, 1.0)?;
    let in_alarm = status
        .as_ref()
        .is_some_and(|s| s.state == Some(MachineState::Alarm));
    if !in_alarm && alarm.is_none() {
        return Ok(status);
    }
    let code = alarm.unwrap_or(0);
    if !opts.unlock {
        return Err(DeviceError::Alarm {
            port: link.name(),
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
    query_status(link, reader, 1.0)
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

/// How many program lines past the next one to send a journal write reserves: enough
/// that the journal is written once every few dozen lines, few enough that the window a
/// resume searches stays short.
const RESERVE_AHEAD: usize = 64;

/// Most seconds between syncs of the journal to the disk for status reports alone.
const SYNC_INTERVAL: f64 = 1.0;

/// Two positions closer than this on both X and Y are the same place for a resume (the
/// tolerance of [`resume_plan`]'s search), mm.
const NEAR: f64 = 0.01;

/// The journal as the streamer keeps it: the state in memory, the `sent` bound on disk,
/// and for each job line the earlier lines a resume could mistake it for.
struct Journaling {
    path: PathBuf,
    journal: Journal,
    /// The `sent` bound on disk: lines up to it may go out without writing again.
    reserved: Option<usize>,
    /// Link time of the last write, and of the last one synced to the disk.
    last_write: f64,
    last_sync: f64,
    /// Seconds between writes for status reports alone.
    interval: f64,
    /// Per job line: the latest earlier line (as program index + 1, 0 for the start of
    /// the program) ending at the same place with motion in between, if any.
    clash: Vec<Option<usize>>,
}

impl Journaling {
    fn new(path: PathBuf, journal: Journal, lines: &[JobLine], opts: &StreamOptions) -> Journaling {
        Journaling {
            path,
            journal,
            reserved: None,
            last_write: f64::NEG_INFINITY,
            last_sync: f64::NEG_INFINITY,
            interval: opts.journal_interval,
            clash: clashes(lines, opts.pen.model, opts.dialect),
        }
    }

    /// Write the journal now (durably).
    fn write(&mut self, now: f64) -> Result<(), DeviceError> {
        self.journal.write(&self.path)?;
        self.last_write = now;
        self.last_sync = now;
        Ok(())
    }

    /// Write the journal now for a status report: atomically, and synced to the disk
    /// at most every [`SYNC_INTERVAL`] seconds (a killed sender loses nothing either
    /// way; a crash of the computer at most that much of the positions).
    fn write_status(&mut self, now: f64) -> Result<(), DeviceError> {
        let sync = now - self.last_sync >= SYNC_INTERVAL;
        self.journal.save(&self.path, sync)?;
        self.last_write = now;
        if sync {
            self.last_sync = now;
        }
        Ok(())
    }

    /// Make sure the journal on disk covers job line `k` before it is sent: when it does
    /// not, reserve up to [`RESERVE_AHEAD`] lines further (stopping before any line a
    /// resume could mistake for an earlier one of the window) and write. False when line
    /// `k` itself cannot be reserved until more lines are acknowledged (unless `force`:
    /// nothing is in flight, so waiting would wait forever).
    fn cover(
        &mut self,
        lines: &[JobLine],
        k: usize,
        force: bool,
        now: f64,
    ) -> Result<bool, DeviceError> {
        let Some(idx) = lines[k].index else {
            return Ok(true);
        };
        if self.reserved.is_some_and(|r| r >= idx) {
            return Ok(true);
        }
        // a resume searches from the last acknowledged line on
        let from = self.journal.acked.map_or(0, |a| a + 1);
        let safe = |j: usize| self.clash[j].is_none_or(|c| c < from);
        if !safe(k) && !force {
            return Ok(false);
        }
        let mut hi = idx;
        for (j, l) in lines.iter().enumerate().skip(k + 1).take(RESERVE_AHEAD) {
            if !safe(j) {
                break;
            }
            if let Some(i) = l.index {
                hi = i;
            }
        }
        self.journal.sent = Some(hi);
        self.write(now)?;
        self.reserved = Some(hi);
        Ok(true)
    }

    /// Note an acknowledged program line (written with the next write).
    fn acked(&mut self, l: &JobLine) {
        if let Some(idx) = l.index {
            self.journal.acked = Some(idx);
            self.journal.acked_file_line = Some(l.file_line);
        }
    }

    /// Note a status report: Idle means every acknowledged line was executed, and its
    /// position is where a resume after a power loss goes on from. Written at once
    /// (at most every `interval` seconds), so that only the motion after the last report
    /// can be drawn twice.
    fn status(&mut self, s: &Status, wco: [f64; 3], now: f64) -> Result<(), DeviceError> {
        if s.state == Some(MachineState::Idle) {
            self.journal.done = self.journal.acked;
        }
        if let Some(p) = s
            .work_position(wco)
            .filter(|p| p.iter().all(|v| v.is_finite()))
        {
            self.journal.seen = Some(p);
        }
        if now - self.last_write >= self.interval {
            self.write_status(now)?;
        }
        Ok(())
    }
}

/// For each job line, the latest earlier line (program index + 1; 0 for the program's
/// start) that ends at the same place on the page (within [`NEAR`]) with motion in
/// between: a window of lines holding both would let a resume take one for the other.
/// Lines the streamer adds (a resume's preamble) count as the program line before the
/// first program line of the job.
fn clashes(lines: &[JobLine], pen: PenModel, dialect: Dialect) -> Vec<Option<usize>> {
    use std::collections::HashMap;
    let texts: Vec<String> = lines.iter().map(|l| l.text.clone()).collect();
    let tracked = super::sim::interp::track(&texts, pen, dialect);
    let cell = |p: [f64; 3]| ((p[0] / NEAR).floor() as i64, (p[1] / NEAR).floor() as i64);
    // per cell: (group, key) of the latest line ending there, and the latest key of
    // another group
    type Cells = HashMap<(i64, i64), ((usize, usize), Option<usize>)>;
    let mut cells: Cells = HashMap::new();
    let insert = |cells: &mut Cells, c: (i64, i64), group: usize, key: usize| {
        let e = cells.entry(c).or_insert(((group, key), None));
        if e.0.0 != group {
            e.1 = Some(e.0.1);
        }
        e.0 = (group, key);
    };
    let first = lines.iter().find_map(|l| l.index);
    let mut key = first.unwrap_or(0);
    let mut group = 0usize;
    let mut prev = [0.0; 3];
    if first == Some(0) {
        insert(&mut cells, cell(prev), group, 0);
    }
    let mut out = Vec::with_capacity(lines.len());
    for (l, t) in lines.iter().zip(&tracked) {
        let p = t.work;
        if (p[0] - prev[0]).abs() >= NEAR || (p[1] - prev[1]).abs() >= NEAR {
            group += 1;
        }
        prev = p;
        if let Some(i) = l.index {
            key = i + 1;
        }
        let (cx, cy) = cell(p);
        let mut worst: Option<usize> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                if let Some(&((g, k), other)) = cells.get(&(cx + dx, cy + dy)) {
                    let c = if g != group { Some(k) } else { other };
                    worst = worst.max(c);
                }
            }
        }
        out.push(worst);
        insert(&mut cells, (cx, cy), group, key);
    }
    out
}

/// The state of one streaming run, so that [`stream`] reads as its steps.
struct Streamer<'a> {
    link: &'a mut dyn Link,
    reader: &'a mut LineReader,
    lines: &'a [JobLine],
    opts: &'a StreamOptions,
    progress: &'a mut dyn Progress,
    jr: Option<Journaling>,
    report: StreamReport,
    flow: Flow,
    /// GRBL: real-time commands and status reports.
    grbl_rt: bool,
    t0: f64,
    /// Job lines sent and not yet answered, with their byte counts.
    inflight: VecDeque<(usize, usize)>,
    used: usize,
    next: usize,
    next_poll: f64,
    /// Link time of the last answer to a line.
    last_answer: f64,
    /// Link time of the last line received at all.
    last_heard: f64,
    control: Option<Control>,
    holding: bool,
    /// Every line answered and a status report says Idle since.
    finished: bool,
    /// The work coordinate offset, which GRBL reports only every few status reports.
    wco: [f64; 3],
}

/// Stream `lines` over `link` (after [`connect`]). `journal` is the job's journal state
/// when one is kept (it is updated and written to `opts.journal`).
///
/// Steps, until every line is answered and the machine is idle: act on a request from
/// the progress (hold, resume, abort), send what fits (after the journal covers it),
/// poll the status when due, read one answer and act on it, or, when none came, check
/// that the controller still answers. A garbled answer, noise or an overlong line stops
/// the run at once with [`DeviceError::Garbled`]; a controller that stops answering
/// status polls for `opts.silence_timeout` seconds with [`DeviceError::Timeout`].
pub fn stream(
    link: &mut dyn Link,
    reader: &mut LineReader,
    lines: &[JobLine],
    opts: &StreamOptions,
    journal: Option<Journal>,
    progress: &mut dyn Progress,
) -> Result<StreamReport, DeviceError> {
    let mut s = Streamer::new(link, reader, lines, opts, journal, progress);
    let outcome = match s.run() {
        Ok(o) => o,
        Err(DeviceError::Disconnected(_)) => Outcome::Disconnected,
        Err(e) => {
            // what was sent stays recorded for a resume; the error is what matters
            if let Some(j) = s.jr.as_mut() {
                let _ = j.write(s.link.now());
            }
            return Err(e);
        }
    };
    if outcome == Outcome::Completed && leaves_pen_down(lines, &opts.pen.model) {
        // A file plotted with --force that ends with the pen down: never leave the pen
        // resting on the paper (it bleeds a dot while the sheet is changed).
        send_commands(s.link, s.reader, &opts.pen.up, opts.ack_timeout)?;
        s.report
            .messages
            .push("the job ended with the pen down: lifted it".into());
    }
    s.finish(outcome)
}

/// Whether a job's lines leave the pen down at their end.
fn leaves_pen_down(lines: &[JobLine], pen: &PenModel) -> bool {
    let program: Vec<crate::gcode::parse::ProgramLine> = lines
        .iter()
        .filter_map(|l| {
            let parsed = crate::gcode::parse::parse_line(&l.text).ok()?;
            Some(crate::gcode::parse::ProgramLine {
                number: l.file_line,
                text: l.text.clone(),
                parsed,
            })
        })
        .collect();
    crate::gcode::check::pen_down_at_end(&program, pen).is_some()
}

impl<'a> Streamer<'a> {
    fn new(
        link: &'a mut dyn Link,
        reader: &'a mut LineReader,
        lines: &'a [JobLine],
        opts: &'a StreamOptions,
        journal: Option<Journal>,
        progress: &'a mut dyn Progress,
    ) -> Self {
        let jr = match (journal, &opts.journal) {
            (Some(j), Some(p)) => Some(Journaling::new(p.clone(), j, lines, opts)),
            _ => None,
        };
        let t0 = link.now();
        Streamer {
            jr,
            report: StreamReport {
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
            },
            flow: if opts.dialect == Dialect::Marlin {
                Flow::SendWait
            } else {
                opts.flow
            },
            grbl_rt: opts.dialect == Dialect::Grbl,
            t0,
            inflight: VecDeque::new(),
            used: 0,
            next: 0,
            next_poll: t0,
            last_answer: t0,
            last_heard: t0,
            control: None,
            holding: false,
            finished: false,
            wco: [0.0; 3],
            link,
            reader,
            lines,
            opts,
            progress,
        }
    }

    /// The run's steps, until an outcome.
    fn run(&mut self) -> Result<Outcome, DeviceError> {
        loop {
            if let Some(o) = self.apply_control()? {
                return Ok(o);
            }
            self.send_what_fits()?;
            if self.all_answered() && (self.finished || !self.grbl_rt) {
                return Ok(Outcome::Completed);
            }
            self.poll_when_due()?;
            match self.read_answer()? {
                Some(line) => {
                    if let Some(o) = self.on_answer(&line)? {
                        return Ok(o);
                    }
                }
                None => self.check_alive()?,
            }
            self.ask_progress();
        }
    }

    fn all_answered(&self) -> bool {
        self.next >= self.lines.len() && self.inflight.is_empty()
    }

    /// Act on the last request of the progress: hold, resume, or abort the job.
    fn apply_control(&mut self) -> Result<Option<Outcome>, DeviceError> {
        match self.control.take() {
            Some(Control::Hold) if self.grbl_rt && !self.holding => {
                self.link.write(&[grbl::FEED_HOLD])?;
                self.holding = true;
                self.progress.message("feed hold");
            }
            Some(Control::Resume) if self.grbl_rt && self.holding => {
                self.link.write(&[grbl::CYCLE_START])?;
                self.holding = false;
                self.progress.message("resumed");
            }
            Some(Control::Abort) => {
                stop_job(self.link, self.reader, self.opts, &mut self.report)?;
                return Ok(Some(Outcome::Aborted));
            }
            _ => {}
        }
        Ok(None)
    }

    /// Send the lines that fit the flow control, in one write, once the journal covers
    /// them.
    fn send_what_fits(&mut self) -> Result<(), DeviceError> {
        let mut bytes = Vec::new();
        while self.next < self.lines.len() && !self.holding {
            let l = &self.lines[self.next];
            let len = l.text.len() + 1;
            let fits = match self.flow {
                Flow::SendWait => self.inflight.is_empty(),
                Flow::CharacterCounting => {
                    self.inflight.is_empty() || self.used + len <= self.opts.rx_buffer
                }
            };
            if !fits {
                break;
            }
            if let Some(j) = self.jr.as_mut()
                && !j.cover(
                    self.lines,
                    self.next,
                    self.inflight.is_empty(),
                    self.link.now(),
                )?
            {
                break;
            }
            bytes.extend_from_slice(l.text.as_bytes());
            bytes.push(b'\n');
            self.inflight.push_back((self.next, len));
            self.used += len;
            self.report.max_unacked = self.report.max_unacked.max(self.used);
            self.report.sent += 1;
            if let Some(i) = l.index {
                self.report.last_sent = Some(i);
            }
            self.next += 1;
        }
        if !bytes.is_empty() {
            self.link.write(&bytes)?;
        }
        Ok(())
    }

    /// Ask for a status report when one is due (GRBL).
    fn poll_when_due(&mut self) -> Result<(), DeviceError> {
        let now = self.link.now();
        if self.grbl_rt && now >= self.next_poll {
            self.link.write(&[grbl::STATUS_QUERY])?;
            self.next_poll = now + self.opts.status_interval;
        }
        Ok(())
    }

    /// Read one line until the next poll is due; a garbled input is an error.
    fn read_answer(&mut self) -> Result<Option<String>, DeviceError> {
        let wait = if self.grbl_rt {
            (self.next_poll - self.link.now()).max(0.001)
        } else {
            self.opts.status_interval
        };
        let line = self.reader.read_line(self.link, secs(wait))?;
        if let Some(what) = self.reader.take_fault() {
            return Err(self.garbled(&what));
        }
        if line.is_some() {
            self.last_heard = self.link.now();
        }
        Ok(line)
    }

    /// The error for a garbled input: sending stops (the controller still executes what
    /// it received, so the journal resumes exactly).
    fn garbled(&self, what: &str) -> DeviceError {
        DeviceError::Garbled {
            port: self.link.name(),
            message: what.to_string(),
        }
    }

    /// Nothing came: fail when the controller stopped answering status polls (GRBL
    /// always answers `?`, in a dwell, a hold or an alarm too) or, without status
    /// reports, no line was answered for `opts.ack_timeout`.
    fn check_alive(&mut self) -> Result<(), DeviceError> {
        let now = self.link.now();
        if self.grbl_rt && now - self.last_heard > self.opts.silence_timeout {
            return Err(DeviceError::Timeout {
                port: self.link.name(),
                seconds: now - self.last_heard,
                what: "status polls: the controller stopped answering".into(),
            });
        }
        if !self.inflight.is_empty()
            && now - self.last_answer > self.opts.ack_timeout
            && !self.holding
        {
            return Err(DeviceError::Timeout {
                port: self.link.name(),
                seconds: self.opts.ack_timeout,
                what: "acknowledgement".into(),
            });
        }
        Ok(())
    }

    /// Tell the progress where the job is and take its request.
    fn ask_progress(&mut self) {
        self.control = self.progress.update(&ProgressInfo {
            acked: self.report.acked,
            total: self.lines.len(),
            elapsed: self.link.now() - self.t0,
            status: self.report.last_status.clone(),
            holding: self.holding,
        });
    }

    /// Act on one line from the controller; `Some` ends the run.
    fn on_answer(&mut self, line: &str) -> Result<Option<Outcome>, DeviceError> {
        let r = match grbl::parse_response(line) {
            // Marlin's advanced `ok N… P… B…`
            Response::Garbled(t) if !self.grbl_rt && t.starts_with("ok ") => Response::Ok,
            r => r,
        };
        match r {
            Response::Ok => self.on_ok(),
            Response::Error(code) => return self.on_error(code),
            Response::Alarm(code) => {
                self.progress
                    .message(&format!("ALARM:{code} ({})", grbl::alarm_message(code)));
                return Ok(Some(Outcome::Alarm(code)));
            }
            Response::Status(s) => self.on_status(s)?,
            Response::Banner(_) | Response::MarlinStart => return Ok(Some(Outcome::Reset)),
            Response::Message(m) | Response::Feedback(m) => {
                self.progress.message(&m);
                self.report.messages.push(m);
            }
            Response::Garbled(t) => {
                return Err(self.garbled(&format!("a garbled answer {t:?}")));
            }
            // GRBL sends nothing else but the echo of its startup lines
            Response::Other(t) if self.grbl_rt && !t.starts_with('>') => {
                let t: String = t.chars().take(40).collect();
                return Err(self.garbled(&format!("{t:?}, which GRBL never sends")));
            }
            Response::Setting(..) | Response::Other(_) => {}
        }
        Ok(None)
    }

    /// `ok`: the oldest line in flight is accepted.
    fn on_ok(&mut self) {
        self.last_answer = self.link.now();
        self.answer_oldest();
    }

    /// The oldest line in flight was answered (`ok` or `error:N`): free its bytes of the
    /// receive buffer and count it acknowledged, in the report and the journal. Its index
    /// into the job's lines, `None` when nothing was in flight.
    fn answer_oldest(&mut self) -> Option<usize> {
        let (i, len) = self.inflight.pop_front()?;
        self.used -= len;
        self.report.acked += 1;
        let l = &self.lines[i];
        if let Some(idx) = l.index {
            self.report.last_acked = Some(idx);
        }
        if let Some(j) = self.jr.as_mut() {
            j.acked(l);
        }
        Some(i)
    }

    /// `error:N`: the oldest line in flight is rejected; skip it or stop the job.
    fn on_error(&mut self, code: u8) -> Result<Option<Outcome>, DeviceError> {
        self.last_answer = self.link.now();
        let Some(i) = self.answer_oldest() else {
            self.report
                .messages
                .push(format!("unexpected error:{code}"));
            return Ok(None);
        };
        let l = &self.lines[i];
        match self.opts.on_error {
            OnError::Skip => {
                self.progress.message(&format!(
                    "line {}: {:?}: error:{code} ({}); skipped",
                    l.file_line,
                    l.text,
                    grbl::error_message(code)
                ));
                self.report
                    .skipped
                    .push((l.file_line, l.text.clone(), code));
                Ok(None)
            }
            OnError::Stop => {
                let (line, text) = (l.file_line, l.text.clone());
                stop_job(self.link, self.reader, self.opts, &mut self.report)?;
                Ok(Some(Outcome::Rejected { line, text, code }))
            }
        }
    }

    /// A status report: the journal notes it; the controller's word on holding counts.
    fn on_status(&mut self, s: Status) -> Result<(), DeviceError> {
        if let Some(o) = s.wco {
            self.wco = o;
        }
        if let Some(j) = self.jr.as_mut() {
            j.status(&s, self.wco, self.link.now())?;
        }
        if let Some(st) = s.state {
            // a hold in Idle is ignored by GRBL
            self.holding = matches!(st, MachineState::Hold(_));
        }
        // every line answered and then Idle: the motion is over
        if self.all_answered() && s.state == Some(MachineState::Idle) {
            self.finished = true;
        }
        self.report.last_status = Some(s);
        Ok(())
    }

    /// End the run: record the outcome and the time, and write the journal (complete
    /// when every line was executed).
    fn finish(mut self, outcome: Outcome) -> Result<StreamReport, DeviceError> {
        let now = self.link.now();
        self.report.plot_time = now - self.t0;
        if let Some(j) = self.jr.as_mut() {
            j.journal.complete = outcome == Outcome::Completed;
            if j.journal.complete {
                j.journal.done = j.journal.acked;
            }
            j.write(now)?;
        }
        self.report.outcome = outcome;
        Ok(self.report)
    }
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
    /// Where the preamble takes the head (work coordinates, mm), when it travels.
    pub at: Option<[f64; 3]>,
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
    let hi = journal.sent.or(journal.acked);
    // without a position: the last line known executed (nothing skipped; at worst a few
    // moves drawn again)
    let mut done: Option<usize> = journal.done;
    let mut how = match journal.done {
        Some(i) => format!(
            "after program line {}, the last one known executed (machine position unknown)",
            i + 1
        ),
        None => "from the beginning (machine position unknown)".into(),
    };
    let found = match (work_position, hi) {
        (Some(p), Some(hi)) => last_line_ending_at(&tracked, journal, p, hi),
        _ => None,
    };
    match found {
        Some(Some(i)) => {
            done = Some(i);
            how = format!(
                "after program line {} (the machine stands at its end point)",
                i + 1
            );
        }
        Some(None) => done = None,
        None if work_position.is_some() && hi.is_some() => {
            how.push_str("; the machine stands at no line's end point (power loss?)");
        }
        None => {}
    }
    // Position unknown (power loss): go on from where the last status report saw the
    // head, on the first line after the last one known executed whose move passes there.
    if found.is_none()
        && let (Some(seen), Some(hi)) = (journal.seen, hi)
        && let Some(plan) = resume_mid_move(&tracked, done, seen, hi, pen)
    {
        return plan;
    }
    let start = done.map_or(0, |d| d + 1);
    let Some(d) = done else {
        return ResumePlan {
            start,
            preamble: Vec::new(),
            how,
            at: None,
        };
    };
    let mut plan = preamble_at(&tracked[d], tracked[d].work, pen);
    plan.start = start;
    plan.how = how;
    plan
}

/// With the controller's state kept, it executed every line it received: the last one
/// lies between the last acknowledged and the last (possibly) sent (`hi`), and the
/// streamer reserved no window where two such lines end at the same place with motion
/// between. `Some(Some(i))`: line `i` ends where the machine stands (`p`); `Some(None)`:
/// nothing was executed (the machine stands at the start); `None`: no line ends there.
fn last_line_ending_at(
    tracked: &[super::sim::interp::Tracked],
    journal: &Journal,
    p: [f64; 3],
    hi: usize,
) -> Option<Option<usize>> {
    let from = journal.acked.or(journal.done).unwrap_or(0);
    let near = |w: [f64; 3]| (0..2).all(|k| (w[k] - p[k]).abs() < 0.01);
    let last = hi.min(tracked.len().saturating_sub(1));
    if let Some(i) = (from..=last).rev().find(|&i| near(tracked[i].work)) {
        return Some(Some(i));
    }
    (journal.acked.is_none() && near([0.0; 3])).then_some(None)
}

/// The resume from where the last status report saw the head (`seen`), on the first line
/// after `done` (up to `hi`) whose straight move passes there or starts there; `None`
/// when no such line is found.
fn resume_mid_move(
    tracked: &[super::sim::interp::Tracked],
    done: Option<usize>,
    seen: [f64; 3],
    hi: usize,
    pen: &PenCommands,
) -> Option<ResumePlan> {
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
    let i = (first..=last).find(|&i| on_move(i))?;
    let mut plan = preamble_at(&tracked[i - 1], seen, pen);
    plan.start = i;
    plan.how = format!(
        "at program line {}, from X{} Y{} where the last status report saw the head \
         (machine position unknown: the motion since that report is drawn again)",
        i + 1,
        fmt_num(seen[0]),
        fmt_num(seen[1])
    );
    Some(plan)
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
        at: Some(at),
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

/// Connect and stream a whole program. With `source` (the G-code file and its text) a
/// journal is kept at `opts.journal` (or beside the file) from the first line on.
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
    let report = stream_program(link, &mut reader, program, opts, source, progress)?;
    Ok((hello, report))
}

/// Stream a whole program on a connected controller (after [`connect`]), keeping a
/// journal when `source` (the G-code file and its text) is given.
pub fn stream_program(
    link: &mut dyn Link,
    reader: &mut LineReader,
    program: &[crate::gcode::parse::ProgramLine],
    opts: &StreamOptions,
    source: Option<(&std::path::Path, &str)>,
    progress: &mut dyn Progress,
) -> Result<StreamReport, DeviceError> {
    let mut opts = opts.clone();
    let journal = source.map(|(path, text)| {
        if opts.journal.is_none() {
            opts.journal = Some(super::journal::path_for(path));
        }
        Journal::new(path, text, program.len())
    });
    stream(link, reader, &job_lines(program), &opts, journal, progress)
}

/// Connect and continue an interrupted job from its journal (see [`resume_plan`]).
pub fn resume_job(
    link: &mut dyn Link,
    program: &[crate::gcode::parse::ProgramLine],
    opts: &StreamOptions,
    source: (&std::path::Path, &str),
    progress: &mut dyn Progress,
) -> Result<(ResumePlan, StreamReport), DeviceError> {
    // refuse a completed or foreign journal before touching the controller
    journal_to_resume(opts, source)?;
    let mut reader = LineReader::new();
    let hello = connect(link, &mut reader, opts)?;
    let pos = hello
        .status
        .as_ref()
        .and_then(|s| s.work_position([0.0; 3]));
    resume_program(link, &mut reader, pos, program, opts, source, progress)
}

/// The journal a resume of `source` continues (at `opts.journal`, or beside the file),
/// refused when it belongs to another file or its job already completed.
pub fn journal_to_resume(
    opts: &StreamOptions,
    source: (&std::path::Path, &str),
) -> Result<(PathBuf, Journal), DeviceError> {
    let jpath = opts
        .journal
        .clone()
        .unwrap_or_else(|| super::journal::path_for(source.0));
    let journal = Journal::read(&jpath, source.1)?;
    if journal.complete {
        return Err(DeviceError::Journal {
            path: jpath,
            message: "the job already completed; nothing to resume".into(),
        });
    }
    Ok((jpath, journal))
}

/// Continue an interrupted job on a connected controller whose head stands at
/// `position` (work coordinates from a status report; `None` when unknown).
pub fn resume_program(
    link: &mut dyn Link,
    reader: &mut LineReader,
    position: Option<[f64; 3]>,
    program: &[crate::gcode::parse::ProgramLine],
    opts: &StreamOptions,
    source: (&std::path::Path, &str),
    progress: &mut dyn Progress,
) -> Result<(ResumePlan, StreamReport), DeviceError> {
    let (jpath, journal) = journal_to_resume(opts, source)?;
    let mut opts = opts.clone();
    opts.journal = Some(jpath.clone());
    let texts: Vec<String> = program.iter().map(|l| l.text.clone()).collect();
    let plan = resume_plan(&texts, &journal, position, &opts.pen, opts.dialect);
    progress.message(&format!("resuming {}", plan.how));
    let journal = restart_journal(journal, &plan, program, &jpath)?;
    let lines = resume_lines(program, &plan);
    let report = stream(link, reader, &lines, &opts, Some(journal), progress)?;
    Ok((plan, report))
}

/// The journal of a resumed job before its first line goes out: every line before the
/// resume point counts as executed, nothing later as sent, and the head as where the
/// preamble takes it. Written at once, so that a resume interrupted in its turn starts
/// from this plan rather than from the older run's window.
fn restart_journal(
    mut journal: Journal,
    plan: &ResumePlan,
    program: &[crate::gcode::parse::ProgramLine],
    path: &std::path::Path,
) -> Result<Journal, DeviceError> {
    let before = plan.start.checked_sub(1);
    journal.acked = before;
    journal.sent = before;
    journal.done = before;
    journal.acked_file_line = before.and_then(|i| program.get(i)).map(|l| l.number);
    if plan.at.is_some() {
        journal.seen = plan.at;
    }
    journal.write(path)?;
    Ok(journal)
}
