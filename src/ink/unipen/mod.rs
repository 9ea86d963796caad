//! The UNIPEN reader (format of the UNIPEN train_r01_v07 distribution; the quirks it
//! handles are listed in the shared data README).
//!
//! A UNIPEN `.dat` file under `data/<category>/...` holds `.SEGMENT` lines and `.INCLUDE`s
//! the ink, which lives under `include/`. Several category files annotate the same ink
//! file (by character, by word, by line); [`read_files`] merges all the files it is given
//! that annotate one ink file into ONE [`Ink`], each distinct segment once:
//!
//! - strokes are the pen-down components in millimetres with y pointing down (hover
//!   `.PEN_UP` points and kai placeholder components are not ink, but count in the
//!   component numbering the segments use);
//! - `CHARACTER` segments become [`SegmentKind::Char`](crate::ink::SegmentKind) segments;
//!   a `"\@"` segment lying inside one stroke right between two letters becomes a
//!   ligature (`text` = the two letters, `index` = the first one's); any other `"\@"`
//!   (a delayed t-bar, i-dot, x-cross) is appended to the letter of its word that it
//!   overlaps most horizontally, or dropped as noise (counted in a warning);
//! - `WORD` segments become [`Ink::words`] (`\@` marks stripped from the label), `TEXT`
//!   segments [`Ink::lines`]; `Ink::text` is the words (or characters outside words) joined
//!   by single spaces, and every `index` counts characters into it.

mod build;
mod lex;
pub mod segment;
mod stream;

use crate::error::{Error, Result};
use crate::ink::Ink;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// How to read UNIPEN files.
#[derive(Clone, Debug, Default)]
pub struct UnipenOptions {
    /// The folder `.INCLUDE` names are relative to: the data root holding `include/`, or
    /// that `include/` folder itself. Found from each file's ancestors when `None`.
    pub include_dir: Option<PathBuf>,
    /// Keep only the ink whose `.WRITER_ID` equals this (exactly).
    pub writer: Option<String>,
    /// Skip bad records (a bad point line, a segment referring to missing components, ...)
    /// with a warning instead of failing.
    pub lenient: bool,
}

/// What [`read_files`] found.
#[derive(Clone, Debug, Default)]
pub struct UnipenRead {
    /// One ink per ink file, ordered by the ink file's path relative to the include folder.
    pub inks: Vec<Ink>,
    /// `file:line: message` for each skipped record (lenient mode) and notes such as
    /// dropped noise segments.
    pub warnings: Vec<String>,
}

/// True when the text looks like UNIPEN: its first non-blank line is a `.KEYWORD` line.
pub fn looks_like(text: &str) -> bool {
    text.lines()
        .map(str::trim_end)
        .find(|l| !l.is_empty())
        .and_then(|l| l.strip_prefix('.'))
        .is_some_and(|rest| {
            let name: &str = rest.split([' ', '\t']).next().unwrap_or("");
            !name.is_empty()
                && name
                    .bytes()
                    .all(|b| b.is_ascii_uppercase() || b.is_ascii_digit() || b == b'_')
        })
}

fn canonical(p: &Path) -> Result<PathBuf> {
    p.canonicalize().map_err(|e| Error::io(p, e))
}

/// Read one UNIPEN file (and what it includes).
pub fn read_file(path: &Path, opts: &UnipenOptions) -> Result<UnipenRead> {
    read_files(&[path.to_path_buf()], opts)
}

/// Read UNIPEN files, merging those that annotate the same ink file into one [`Ink`].
pub fn read_files(files: &[PathBuf], opts: &UnipenOptions) -> Result<UnipenRead> {
    let fixed_root = match &opts.include_dir {
        Some(d) => {
            let inner = d.join("include");
            Some(canonical(if inner.is_dir() { &inner } else { d })?)
        }
        None => None,
    };
    let mut cache = stream::Cache::default();
    let mut warnings = Vec::new();
    let mut groups: BTreeMap<(String, PathBuf), Vec<stream::Doc>> = BTreeMap::new();
    for f in files {
        let path = canonical(f)?;
        let root = fixed_root
            .clone()
            .or_else(|| stream::find_include_root(&path));
        let sopts = stream::StreamOptions {
            include_root: root.as_deref(),
            lenient: opts.lenient,
        };
        let (doc, w) = stream::read_stream(&path, &mut cache, &sopts)?;
        warnings.extend(w);
        if let Some(want) = &opts.writer
            && doc.writer.as_deref() != Some(want.as_str())
        {
            continue;
        }
        groups
            .entry((doc.rel.clone(), doc.key.clone()))
            .or_default()
            .push(doc);
    }
    let mut inks = Vec::with_capacity(groups.len());
    for docs in groups.values() {
        let (ink, w) = build::build(docs);
        warnings.extend(w);
        inks.push(ink);
    }
    let mut all = std::mem::take(&mut cache.warnings);
    all.extend(warnings);
    let mut seen = std::collections::HashSet::new();
    all.retain(|w| seen.insert(w.clone()));
    Ok(UnipenRead {
        inks,
        warnings: all,
    })
}
