//! The job journal: a small JSON file beside the G-code (`FILE.gcode.journal`) that records
//! how far a plot got, so `autopen plot --resume` can go on after a disconnect, a crash of
//! the sender or a power loss without skipping anything.
//!
//! It is written durably (temporary file, fsync, rename, fsync of the folder) before any
//! line is handed to the link that it does not already cover: `sent` is an upper bound
//! reserved a few lines ahead, `acked` a lower bound, and the streamer never reserves
//! past a line that ends where an earlier line of the window ends with motion in between,
//! so the controller's position names the last executed line unambiguously. A sender
//! killed at any moment therefore resumes exactly where the controller stopped.
//!
//! After a disconnect the controller keeps its state and executes what it received; the
//! resume waits until it stands still and goes on after the line whose end point it
//! stands at, so nothing is drawn twice. After a power loss the controller's position and
//! buffers are gone (home the machine, or set the same page origin again, first): the
//! resume goes on from where the last status report saw the head, on the move passing
//! there, so only the motion after that report (status reports come five times a second:
//! at most some 10 mm of drawing, 8 mm measured on real handwriting) is drawn again;
//! without such a report, from the last line known executed.

use super::DeviceError;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The journal's format name.
pub const FORMAT: &str = "autopen-journal";
/// The journal's format version.
pub const VERSION: u32 = 1;

/// How far a job got. Line indices count the program's non-blank lines from 0 (as
/// [`crate::gcode::parse::parse_program`] returns them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Journal {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// The G-code file name (without directories).
    pub gcode: String,
    /// Fingerprint of the G-code text, so a journal is never applied to another file.
    pub fingerprint: String,
    /// Number of program lines.
    pub lines: usize,
    /// Index of the last line the controller acknowledged.
    pub acked: Option<usize>,
    /// Index of the last line that may have been sent (the controller may have executed
    /// up to here): written before the line goes out, so never behind the truth.
    pub sent: Option<usize>,
    /// Index of the last line known to be executed: every line acknowledged when a status
    /// report said Idle (planner empty). The safe resume point after a power loss.
    #[serde(default)]
    pub done: Option<usize>,
    /// Where the last status report put the head (work coordinates, mm): after a power
    /// loss the resume goes on from there, on the line whose move passes through it, so
    /// that only the motion after that report (a fraction of a second) is drawn again.
    #[serde(default)]
    pub seen: Option<[f64; 3]>,
    /// 1-based line number in the file of the last acknowledged line, for people.
    pub acked_file_line: Option<usize>,
    /// True once every line was acknowledged and motion finished.
    pub complete: bool,
}

/// FNV-1a 64 of the text, as hex.
pub fn fingerprint(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The journal path for a G-code file: `FILE.gcode.journal`.
pub fn path_for(gcode: &Path) -> PathBuf {
    let mut s = gcode.as_os_str().to_owned();
    s.push(".journal");
    PathBuf::from(s)
}

impl Journal {
    /// A fresh journal for a program.
    pub fn new(gcode: &Path, text: &str, lines: usize) -> Journal {
        Journal {
            format: FORMAT.into(),
            version: VERSION,
            gcode: gcode
                .file_name()
                .map(|n| n.to_string_lossy().to_string())
                .unwrap_or_default(),
            fingerprint: fingerprint(text),
            lines,
            acked: None,
            sent: None,
            done: None,
            seen: None,
            acked_file_line: None,
            complete: false,
        }
    }

    /// Read a journal and check it belongs to `text`.
    pub fn read(path: &Path, text: &str) -> Result<Journal, DeviceError> {
        let err = |m: String| DeviceError::Journal {
            path: path.to_path_buf(),
            message: m,
        };
        let raw = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        let j: Journal =
            serde_json::from_str(&raw).map_err(|e| err(format!("line {}: {e}", e.line())))?;
        if j.format != FORMAT {
            return Err(err(format!("not an {FORMAT} file (format {:?})", j.format)));
        }
        if j.version != VERSION {
            return Err(err(format!("unsupported version {}", j.version)));
        }
        if j.fingerprint != fingerprint(text) {
            return Err(err(
                "the G-code file changed since this journal was written".into(),
            ));
        }
        Ok(j)
    }

    /// Write the journal durably: to a temporary file that is synced to the disk, then
    /// renamed over the journal, then the folder synced, so that neither a killed sender
    /// nor a crash of the computer ever leaves half a journal or an older one than was
    /// written.
    pub fn write(&self, path: &Path) -> Result<(), DeviceError> {
        self.save(path, true)
    }

    /// Write the journal atomically (temporary file renamed over it); synced to the disk
    /// only when `sync`. Unsynced, it still survives the sender being killed (the system
    /// holds it), just not a crash of the computer itself.
    pub fn save(&self, path: &Path, sync: bool) -> Result<(), DeviceError> {
        let err = |message: String| DeviceError::Journal {
            path: path.to_path_buf(),
            message,
        };
        let text = serde_json::to_string_pretty(self).map_err(|e| err(e.to_string()))?;
        replace_file(path, text.as_bytes(), sync).map_err(|e| err(e.to_string()))
    }
}

/// Replace the file at `path` with `bytes` atomically: written to a temporary file beside
/// it, synced to the disk when `sync`, renamed over it, and the folder synced, so that a
/// killed process never leaves half a file, and (synced) neither does a crash of the
/// computer. The job journal and the batch journal are kept this way.
pub fn replace_file(path: &Path, bytes: &[u8], sync: bool) -> std::io::Result<()> {
    use std::io::Write;
    let tmp = {
        let mut s = path.as_os_str().to_owned();
        s.push(".tmp");
        PathBuf::from(s)
    };
    let mut f = std::fs::File::create(&tmp)?;
    f.write_all(bytes)?;
    if sync {
        f.sync_data()?;
    }
    drop(f);
    std::fs::rename(&tmp, path)?;
    if sync {
        sync_folder(path);
    }
    Ok(())
}

/// Sync the folder holding `path`, so the rename that put the journal there survives a
/// crash of the computer. Where folders cannot be opened or synced (not every system
/// allows it) the rename is still atomic, which is what a killed sender needs.
fn sync_folder(path: &Path) {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_checks() {
        let dir = tempfile::tempdir().unwrap();
        let g = dir.path().join("job.gcode");
        let p = path_for(&g);
        assert!(p.to_string_lossy().ends_with("job.gcode.journal"));
        let mut j = Journal::new(&g, "G1 X1\n", 1);
        j.acked = Some(0);
        j.write(&p).unwrap();
        assert_eq!(Journal::read(&p, "G1 X1\n").unwrap(), j);
        let e = Journal::read(&p, "G1 X2\n").unwrap_err().to_string();
        assert!(e.contains("changed"), "{e}");
        std::fs::write(&p, "{\"format\": 3}").unwrap();
        assert!(Journal::read(&p, "G1 X1\n").is_err());
    }
}
