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
    /// A setting's value outside the range it may take (`x-height 0 mm: must be more than
    /// 0 and at most 200 mm`).
    #[error("{what} {}: {}", show_number(*value), range_text(*what, *min, *max, *min_included))]
    OutOfRange {
        /// The setting.
        what: Setting,
        /// The value asked for.
        value: f64,
        /// The smallest value allowed.
        min: f64,
        /// The largest value allowed (infinite when there is no upper bound).
        max: f64,
        /// Whether `min` itself is allowed.
        min_included: bool,
    },
    /// A setting's value that is malformed or does not suit the request.
    #[error("{message}")]
    Setting {
        /// The setting.
        what: Setting,
        /// What is wrong with it, and where.
        message: String,
    },
    /// Writing that does not fit its place at the size asked (a word between the margins,
    /// an address block on its envelope).
    #[error("{message}")]
    DoesNotFit {
        /// What does not fit where.
        message: String,
        /// The place it must fit: the page's margins, or the envelope.
        place: Setting,
    },
    /// A batch that cannot be begun or continued as asked; `next` says what can be done.
    #[error("{message}")]
    Batch {
        /// What is wrong with the batch, and where.
        message: String,
        /// How the batch can go on.
        next: BatchNext,
    },
    /// A batch stopped at one of its sheets (the sheet's own error is kept whole).
    #[error("{source}\nthe batch stopped in {sheet}{}", failed_row.map_or_else(String::new, |r| format!(": row {r} failed")))]
    BatchStopped {
        /// Why the sheet stopped.
        source: Box<Error>,
        /// The sheet (`row 3, sheet 2`).
        sheet: String,
        /// The row whose sheet failed for good (it needs fresh paper), when it did; `None`
        /// when the sheet can be continued on the same paper.
        failed_row: Option<usize>,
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

/// A setting of a request that an error is about, so that a front end can say how to
/// change it (the command line names its flag); shown in the core's own words.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Setting {
    /// The resolution of a PNG image, dots per inch.
    Dpi,
    /// The width of the pen drawn in images, mm.
    PenWidth,
    /// The page margins, mm.
    Margins,
    /// The x-height of the writing, mm.
    Size,
    /// The distance between baselines, mm.
    LineSpacing,
    /// The space between words, mm.
    WordSpacing,
    /// The sample sheet and page that strokes were written on.
    Sheet,
    /// The most pages a letter of a batch may take.
    MaxPages,
    /// The envelope a batch addresses.
    Envelope,
}

impl Setting {
    /// The unit the setting is given in ("" for none).
    pub fn unit(self) -> &'static str {
        match self {
            Setting::Dpi => "dpi",
            Setting::PenWidth
            | Setting::Margins
            | Setting::Size
            | Setting::LineSpacing
            | Setting::WordSpacing => "mm",
            Setting::Sheet | Setting::MaxPages | Setting::Envelope => "",
        }
    }
}

impl std::fmt::Display for Setting {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Setting::Dpi => "PNG resolution",
            Setting::PenWidth => "pen width",
            Setting::Margins => "margins",
            Setting::Size => "x-height",
            Setting::LineSpacing => "line spacing",
            Setting::WordSpacing => "word spacing",
            Setting::Sheet => "sheet",
            Setting::MaxPages => "page limit",
            Setting::Envelope => "envelope",
        })
    }
}

/// How a batch that cannot go on as asked can go on.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum BatchNext {
    /// The output folder holds a batch: choose another, or replace it.
    Overwrite,
    /// The batch has no G-code: write it for this machine.
    WriteGcode {
        /// The machine profile's name.
        machine: String,
    },
    /// The G-code was written for another machine: name that one, or write it again.
    OtherMachine {
        /// The machine the G-code was written for.
        written_for: String,
    },
    /// A row to replot does not exist.
    NoSuchRow,
    /// There is nothing to resume: plot the batch from its start.
    NothingToResume,
    /// The batch was begun: continue it, replot a row, or start over.
    Begun,
}

/// `must be ... unit` for an [`Error::OutOfRange`].
fn range_text(what: Setting, min: f64, max: f64, min_included: bool) -> String {
    let unit = match what.unit() {
        "" => String::new(),
        u => format!(" {u}"),
    };
    let low = if min_included {
        format!("at least {}", show_number(min))
    } else {
        format!("more than {}", show_number(min))
    };
    if max.is_finite() {
        format!("must be {low} and at most {}{unit}", show_number(max))
    } else {
        format!("must be {low}{unit}")
    }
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

    /// The setting this error is about, if any (for advice on changing it): for writing
    /// that does not fit, its size.
    pub fn setting(&self) -> Option<Setting> {
        match self {
            Error::OutOfRange { what, .. } | Error::Setting { what, .. } => Some(*what),
            // Smaller writing fits more often than anything else changed.
            Error::DoesNotFit { .. } => Some(Setting::Size),
            _ => None,
        }
    }

    /// `value` out of `range` for `what` (both ends allowed).
    pub fn out_of_range(what: Setting, value: f64, range: &std::ops::RangeInclusive<f64>) -> Self {
        Error::OutOfRange {
            what,
            value,
            min: *range.start(),
            max: *range.end(),
            min_included: true,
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
