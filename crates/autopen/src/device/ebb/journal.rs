//! The journal of an EBB job: a small JSON file beside the job's file
//! (`FILE.gcode.journal`) that says how far the command stream got, so `--resume` goes on
//! on the same paper after a pause, a disconnect or a crash of the sender.
//!
//! `sent` is written (atomically, by rename) before each command goes out, so it is never
//! behind the board; `done` is the last command the board is known to have executed (it
//! said it was idle after it). The board keeps its step position through a disconnect and
//! executes what it received, so the resume finds the command it stopped after as the
//! last one between `done` and `sent` that ends where the board stands (`QS`).

use crate::device::DeviceError;
use crate::device::journal::replace_file;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The journal's format name.
pub const FORMAT: &str = "autopen-ebb-journal";
/// Its version.
pub const VERSION: u32 = 1;

/// How far an EBB job got.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EbbJournal {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// Fingerprint of the command stream.
    pub fingerprint: String,
    /// Commands in the stream.
    pub commands: usize,
    /// Index of the last command that may have been sent.
    pub sent: Option<usize>,
    /// Index of the last command known executed.
    pub done: Option<usize>,
    /// True when the job was paused (button, hold or stop), with the pen up.
    pub paused: bool,
    /// True once every command was executed.
    pub complete: bool,
}

impl EbbJournal {
    /// A fresh journal.
    pub fn new(fingerprint: String, commands: usize) -> EbbJournal {
        EbbJournal {
            format: FORMAT.into(),
            version: VERSION,
            fingerprint,
            commands,
            sent: None,
            done: None,
            paused: false,
            complete: false,
        }
    }

    /// Read a journal and check it belongs to the stream of `fingerprint`.
    pub fn read(path: &Path, fingerprint: &str) -> Result<EbbJournal, DeviceError> {
        let err = |message: String| DeviceError::Journal {
            path: path.to_path_buf(),
            message,
        };
        let raw = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        let j: EbbJournal =
            serde_json::from_str(&raw).map_err(|e| err(format!("not an EBB job journal: {e}")))?;
        if j.format != FORMAT || j.version != VERSION {
            return Err(err(format!("not an {FORMAT} version {VERSION} file")));
        }
        if j.fingerprint != fingerprint {
            return Err(err(
                "the job changed since this journal was written (other file, profile or firmware)"
                    .into(),
            ));
        }
        Ok(j)
    }

    /// Write it atomically; synced to the disk when `sync`.
    pub fn save(&self, path: &Path, sync: bool) -> Result<(), DeviceError> {
        let err = |message: String| DeviceError::Journal {
            path: path.to_path_buf(),
            message,
        };
        let text = serde_json::to_string_pretty(self).map_err(|e| err(e.to_string()))?;
        replace_file(path, text.as_bytes(), sync).map_err(|e| err(e.to_string()))
    }
}

/// The journal path of a job file.
pub fn path_for(file: &Path) -> PathBuf {
    crate::device::journal::path_for(file)
}
