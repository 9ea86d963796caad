//! Talking to a plotter controller: serial ports ([`port`]), the GRBL protocol and its
//! responses ([`grbl`]), the streamer with flow control ([`stream`]), the job journal for
//! resuming ([`journal`]), keyboard control of a job ([`keys`]), a simulated GRBL
//! plotter ([`sim`]), and AxiDraw/NextDraw boards over the EBB protocol ([`ebb`]).

pub mod ebb;
pub mod firmware;
pub mod grbl;
pub mod journal;
pub mod keys;
pub mod link;
pub mod port;
pub mod profile;
pub mod sim;
pub mod stream;
pub mod virtual_time;

/// Errors talking to a controller.
#[derive(Debug, thiserror::Error)]
pub enum DeviceError {
    /// The port does not exist or cannot be opened.
    #[error("{port}: cannot open serial port: {message}")]
    Open {
        /// The port path.
        port: String,
        /// What the system said.
        message: String,
    },
    /// The link broke (cable pulled, device gone).
    #[error("{0}: the connection was lost")]
    Disconnected(String),
    /// Reading or writing failed.
    #[error("{port}: {message}")]
    Io {
        /// The port path.
        port: String,
        /// What went wrong.
        message: String,
    },
    /// Something answered, but not a GRBL/Marlin controller (or nothing answered).
    #[error("{port}: not a plotter controller: {message}")]
    NotAController {
        /// The port path.
        port: String,
        /// What was seen.
        message: String,
    },
    /// The controller is in an alarm state.
    #[error("{port}: controller in ALARM:{code} ({meaning}){hint}")]
    Alarm {
        /// The port path.
        port: String,
        /// Alarm number (0 when only the state is known).
        code: u8,
        /// GRBL's meaning.
        meaning: String,
        /// What the user can do.
        hint: String,
    },
    /// The controller rejected a line.
    #[error("line {line}: {text:?}: error:{code} ({meaning})")]
    Rejected {
        /// Line number in the G-code file.
        line: usize,
        /// The line as sent.
        text: String,
        /// GRBL error number.
        code: u8,
        /// Its meaning.
        meaning: String,
    },
    /// The controller did not answer in time.
    #[error("{port}: no answer within {seconds:.1} s ({what})")]
    Timeout {
        /// The port path.
        port: String,
        /// Seconds waited.
        seconds: f64,
        /// What was awaited.
        what: String,
    },
    /// The controller still answers but makes no progress: lines held unacknowledged
    /// while it reports Idle, or no movement while it says Run with nothing to wait for.
    /// What it received is recorded in the journal, so the job can be resumed.
    #[error(
        "{port}: the controller makes no progress: {seen} for {seconds:.1} s \
         ({held} lines sent and not acknowledged); stopped sending"
    )]
    Stalled {
        /// The port path.
        port: String,
        /// Seconds since the last progress (an acknowledgement or a movement).
        seconds: f64,
        /// What the controller reported meanwhile (`Idle at X10 Y20`).
        seen: String,
        /// Lines sent and not yet acknowledged.
        held: usize,
    },
    /// No serial port could be chosen.
    #[error("{0}")]
    NoPort(String),
    /// The controller sent something no controller sends (noise, bytes that are not
    /// text, an overlong line, a garbled answer): sending stopped at once, since an
    /// answer may have been lost; the controller still executes what it received.
    #[error(
        "{port}: the controller sent {message}; stopped sending (what it received is still \
         executed)"
    )]
    Garbled {
        /// The port path.
        port: String,
        /// What came.
        message: String,
    },
    /// An EBB board (AxiDraw, NextDraw) refused or misunderstood something.
    #[error(transparent)]
    Ebb(#[from] ebb::EbbError),
    /// A journal could not be used.
    #[error("{}: {message}", path.display())]
    Journal {
        /// The journal file.
        path: std::path::PathBuf,
        /// What is wrong.
        message: String,
    },
}
