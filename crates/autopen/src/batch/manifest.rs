//! The batch manifest (`manifest.json` in a batch folder): what `autopen batch` wrote for
//! every row, read back by `batch plot` and the fleet.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The manifest's file name in a batch folder.
pub const FILE: &str = "manifest.json";
/// The value of its `format` field.
pub const FORMAT: &str = "autopen-batch-1";

/// One sheet of paper to plot: a G-code file of a row (a letter page or the envelope).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sheet {
    /// The G-code file, relative to the batch folder.
    pub file: String,
    /// Lines in it.
    pub lines: usize,
    /// Its estimated plot time, seconds.
    pub plot_s: f64,
}

/// One row of the manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestRow {
    /// The row's number in the list (1-based).
    pub row: usize,
    /// Line of the recipient list it starts on.
    pub line: usize,
    /// The row's folder, relative to the batch folder.
    pub folder: String,
    /// Seed it was written with.
    pub seed: u64,
    /// The style.
    pub style: String,
    /// Files written, relative to the batch folder (letter pages first, then the envelope).
    pub files: Vec<String>,
    /// Letter pages.
    pub pages: usize,
    /// Characters written (letter and envelope, not counting spaces).
    pub characters: usize,
    /// Length of all ink, mm.
    pub ink_mm: f64,
    /// Estimated plot time of the G-code files, seconds (with G-code output).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plot_s: Option<f64>,
    /// The sheets to plot, in order (with G-code output): letter pages, then the envelope.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sheets: Vec<Sheet>,
}

/// The batch's manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// The format of this file ([`FORMAT`]).
    pub format: String,
    /// The batch seed.
    pub seed: u64,
    /// The machine profile the G-code was written for (with G-code output).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub machine: Option<String>,
    /// The rows, in list order.
    pub rows: Vec<ManifestRow>,
}

impl Manifest {
    /// Write the manifest (pretty JSON).
    pub fn save(&self, path: &Path) -> Result<()> {
        let json = serde_json::to_string_pretty(self)
            .map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))?;
        crate::error::write_file(path, json)
    }

    /// Read a manifest: a file, or a batch folder holding `manifest.json`. Checked: its
    /// format, row numbers unique, sheet files inside the batch folder.
    pub fn read(path: &Path) -> Result<Manifest> {
        let file = if path.is_dir() {
            path.join(FILE)
        } else {
            path.to_path_buf()
        };
        let text = crate::error::read_text(&file)?;
        let m: Manifest = serde_json::from_str(&text)
            .map_err(|e| Error::parse(&file, e.line(), format!("not a batch manifest: {e}")))?;
        m.validate(&file)?;
        Ok(m)
    }

    /// The folder the manifest's paths are relative to.
    pub fn folder(path: &Path) -> &Path {
        if path.is_dir() {
            path
        } else {
            path.parent().unwrap_or(Path::new("."))
        }
    }

    fn validate(&self, file: &Path) -> Result<()> {
        let bad = |why: String| Error::Invalid(format!("{}: {why}", file.display()));
        if self.format != FORMAT {
            return Err(bad(format!(
                "format {:?}, expected {FORMAT:?} (written by another version of autopen?)",
                self.format
            )));
        }
        let mut seen = std::collections::HashSet::new();
        for r in &self.rows {
            if !seen.insert(r.row) {
                return Err(bad(format!("row {} appears twice", r.row)));
            }
            for s in &r.sheets {
                let p = Path::new(&s.file);
                let inside = p
                    .components()
                    .all(|c| matches!(c, std::path::Component::Normal(_)));
                if !inside {
                    return Err(bad(format!(
                        "row {}: sheet {:?} is not a path inside the batch folder",
                        r.row, s.file
                    )));
                }
                if !(s.plot_s.is_finite() && s.plot_s >= 0.0) {
                    return Err(bad(format!(
                        "row {}: sheet {:?} has no valid plot time",
                        r.row, s.file
                    )));
                }
            }
        }
        Ok(())
    }

    /// The row numbered `row`.
    pub fn row(&self, row: usize) -> Option<&ManifestRow> {
        self.rows.iter().find(|r| r.row == row)
    }
}
