//! The crate's error type. Every error a user can cause says what was wrong and where
//! (file and line when it came from a file); none of them is a panic.

use std::path::PathBuf;

/// Any error of the autopen library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// Input was malformed at a known place (`file:line: message`, or `file: message`
    /// when the whole file or a named field of it is at fault).
    #[error("{}{}: {message}", file.display(), line_suffix(*line))]
    Parse {
        /// The file (or a pseudo-name such as `<stdin>`).
        file: PathBuf,
        /// 1-based line number (0 when the whole file is at fault).
        line: usize,
        /// What was wrong.
        message: String,
    },
    /// A request that cannot be carried out (bad option value, missing data, ...).
    #[error("{0}")]
    Invalid(String),
    /// The plotter or its link failed (cannot open, alarm, timeout, garbled answer, refused
    /// line...): kept whole, so a caller can tell an alarm from a timeout.
    #[error(transparent)]
    Device(#[from] crate::device::DeviceError),
    /// A plot job stopped before its end; what was done is in `progress`, and the journal
    /// lets it be resumed on the same paper.
    #[error("{}: {reason} ({progress})", file.display())]
    Stopped {
        /// The G-code file of the job.
        file: PathBuf,
        /// Why it stopped.
        reason: Stop,
        /// Lines sent and acknowledged, time, where the head stood.
        progress: String,
    },
    /// The text has characters the style cannot write.
    #[error("{message}")]
    Missing {
        /// What is missing, and from which style.
        message: String,
        /// Whether the built-in hands could lend them.
        lendable: bool,
    },
    /// A G-code file that is unsafe to plot (cut short, or leaving the pen down).
    #[error("{}{}: {message}", file.display(), line_suffix(*line))]
    Unsafe {
        /// The file.
        file: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

/// Why a plot job stopped before its end.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Stop {
    /// The operator stopped it (the pen was lifted first).
    OnRequest,
    /// The controller raised an alarm.
    Alarm {
        /// The alarm number.
        code: u8,
        /// Its meaning.
        meaning: String,
    },
    /// The serial link was lost.
    Disconnected,
    /// The controller reset during the job.
    Reset,
}

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Stop::OnRequest => write!(f, "stopped on request, pen up"),
            Stop::Alarm { code, meaning } => write!(f, "ALARM:{code} ({meaning})"),
            Stop::Disconnected => write!(f, "the connection was lost"),
            Stop::Reset => write!(f, "the controller reset during the job"),
        }
    }
}

impl Error {
    /// A parse error at `file:line`.
    pub fn parse(file: impl Into<PathBuf>, line: usize, message: impl Into<String>) -> Self {
        Error::Parse {
            file: file.into(),
            line,
            message: message.into(),
        }
    }

    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}

/// `:line` for a parse error's place, nothing for line 0 (the whole file).
fn line_suffix(line: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(":{line}")
    }
}

/// The library's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Read a whole file as UTF-8 text, naming the file on failure.
pub fn read_text(path: &std::path::Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    String::from_utf8(bytes).map_err(|e| {
        let upto = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = upto.iter().filter(|&&b| b == b'\n').count() + 1;
        Error::parse(path, line, "not valid UTF-8 text")
    })
}

/// Write a file, naming it on failure.
pub fn write_file(path: &std::path::Path, contents: impl AsRef<[u8]>) -> Result<()> {
    std::fs::write(path, contents).map_err(|e| Error::io(path, e))
}

/// A number for an error message: plain when of ordinary size, in exponent form when huge
/// or tiny (`1e308` rather than 309 digits).
pub fn show_number(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-6..1e9).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}
