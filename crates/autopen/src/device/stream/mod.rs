//! Streaming a G-code program to a controller.
//!
//! [`connect`] waits for the banner (soft-resetting when none comes), checks for an alarm
//! (unlocking with `$X` only when asked) and [`stream`] sends the lines with GRBL's
//! character-counting flow control (the bytes sent and not yet acknowledged stay within
//! the 128-byte receive buffer) or one line at a time, polls `?` status reports a few times
//! a second, parses every response, stops on `error:N` (or skips it), honours hold /
//! resume / abort requests from a [`Progress`], and keeps the job journal up to date.
//! [`resume_plan`] computes where and how to continue an interrupted job.

//!
//! The work is split by job: [`handshake`] (connecting and the one-off exchanges),
//! `journaling` (keeping the journal on disk ahead of the lines sent), `streamer` (the
//! streaming loop) and [`resume`] (where and how an interrupted job continues).

pub mod handshake;
mod journaling;
pub mod resume;
mod streamer;

pub use handshake::{Hello, check_alarm, connect, query_status, send_commands, wait_ok};
pub use resume::{
    ResumePlan, journal_to_resume, resume_job, resume_lines, resume_plan, resume_program,
};
pub use streamer::stream;

use super::DeviceError;
use super::grbl::{self, Status};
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
    /// Receive buffer budget in bytes (set to the controller's own by [`Hello::tune`]).
    pub rx_buffer: usize,
    /// The controller, for the meaning of its error and alarm numbers and what it may
    /// send (set by [`Hello::tune`]; classic GRBL until then).
    pub identity: grbl::Identity,
    /// Seconds without progress (no line acknowledged, no movement) while the controller
    /// reports Idle with lines held, or Run, before the job stops as stalled.
    pub stall_timeout: f64,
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
            identity: grbl::Identity::default(),
            stall_timeout: 3.0,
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
    /// The controller streamed to (for the meaning of its error and alarm numbers).
    pub identity: grbl::Identity,
    /// Times a line waited for the journal to reach the disk before it could be sent,
    /// and the wall seconds those waits took (what journaling costs the plot; 0 when the
    /// writes keep ahead of the lines, as they should).
    pub journal_waits: (usize, f64),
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

/// Seconds as a duration (negative as zero).
pub(crate) fn secs(s: f64) -> Duration {
    Duration::from_secs_f64(s.max(0.0))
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
    let opts = hello.tune(opts);
    let report = stream_program(link, &mut reader, program, &opts, source, progress)?;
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
            opts.journal = Some(crate::device::journal::path_for(path));
        }
        Journal::new(path, text, program.len())
    });
    stream(link, reader, &job_lines(program), &opts, journal, progress)
}
