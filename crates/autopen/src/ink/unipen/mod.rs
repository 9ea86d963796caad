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
//!   ligature (`text` = the two letters, `index` = the first one's); one that continues a
//!   letter's stroke up to a pen lift (or leads into a letter after one) becomes part of
//!   that letter (its range merged with the letter's); any other `"\@"` (a delayed t-bar,
//!   i-dot, x-cross, whole components written after the word) is appended to the letter
//!   of its word that it overlaps most horizontally, preferring i, j, t, x, f, or dropped
//!   as noise when it overlaps none (counted in a warning);
//! - segments of quality `BAD` (illegible) are dropped with a warning;
//! - `WORD` segments become [`Ink::words`] (`\@` marks stripped from the label), `TEXT`
//!   segments [`Ink::lines`]; `Ink::text` is the words (or characters outside words) joined
//!   by single spaces, and every `index` counts characters into it;
//! - `.COORD` fields are honoured (a `T` field becomes [`Stroke::times`](crate::ink::Stroke));
//!   `.DT` is validated but makes no time stamps: this reader keeps recorded times only,
//!   and the declared sampling rates of these datasets are not to be trusted.

mod build;
mod dots;
mod lex;
pub mod segment;
mod stream;

use crate::error::{Error, Result};
use crate::ink::Ink;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A small fast hasher (the Firefox/rustc "Fx" hash) for the reader's internal maps, whose
/// keys are paths, point references and ranges from trusted in-memory data: SipHash's
/// protection against crafted keys is not needed there and costs a third of the merge.
#[derive(Default, Clone, Copy)]
pub(crate) struct FxHasher(u64);

impl FxHasher {
    #[inline]
    fn add(&mut self, w: u64) {
        self.0 = (self.0.rotate_left(5) ^ w).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

impl std::hash::Hasher for FxHasher {
    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            let mut b = [0u8; 8];
            b.copy_from_slice(c);
            self.add(u64::from_le_bytes(b));
        }
        let rest = chunks.remainder();
        if !rest.is_empty() {
            let mut b = [0u8; 8];
            b[..rest.len()].copy_from_slice(rest);
            self.add(u64::from_le_bytes(b));
        }
    }

    fn write_u8(&mut self, i: u8) {
        self.add(u64::from(i));
    }

    fn write_u32(&mut self, i: u32) {
        self.add(u64::from(i));
    }

    fn write_u64(&mut self, i: u64) {
        self.add(i);
    }

    fn write_usize(&mut self, i: usize) {
        self.add(i as u64);
    }

    fn finish(&self) -> u64 {
        self.0
    }
}

/// A `HashMap` with [`FxHasher`].
pub(crate) type FxMap<K, V> =
    std::collections::HashMap<K, V, std::hash::BuildHasherDefault<FxHasher>>;
/// A `HashSet` with [`FxHasher`].
pub(crate) type FxSet<K> = std::collections::HashSet<K, std::hash::BuildHasherDefault<FxHasher>>;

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
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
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
    let paths = files
        .iter()
        .map(|f| canonical(f))
        .collect::<Result<Vec<_>>>()?;
    read_with(&paths, stream::Cache::default(), opts)
}

/// Read UNIPEN text held in memory as if it were the content of `file` (which need not
/// exist): `.INCLUDE`s are resolved from `file`'s location, and errors name it.
pub fn read_str(text: &str, file: &Path, opts: &UnipenOptions) -> Result<UnipenRead> {
    let path = file.canonicalize().unwrap_or_else(|_| file.to_path_buf());
    let mut cache = stream::Cache::default();
    cache.insert_text(&path, text);
    read_with(&[path], cache, opts)
}

/// Read the files (canonical paths) with a cache that may already hold some texts.
fn read_with(
    files: &[PathBuf],
    mut cache: stream::Cache,
    opts: &UnipenOptions,
) -> Result<UnipenRead> {
    let fixed_root = match &opts.include_dir {
        Some(d) => {
            let inner = d.join("include");
            Some(canonical(if inner.is_dir() { &inner } else { d })?)
        }
        None => None,
    };
    let mut warnings = Vec::new();
    let mut groups: BTreeMap<(String, PathBuf), Vec<stream::Doc>> = BTreeMap::new();
    for path in files {
        let path = path.clone();
        let root = match &fixed_root {
            Some(r) => Some(r.clone()),
            None => cache.include_root(&path),
        };
        if let Some(want) = &opts.writer
            && let Some(declared) = cache.declared_writers(&path, root.as_deref(), 0)
            && !declared.iter().any(|w| w == want)
        {
            continue; // another writer's file: no need to read its ink
        }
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
        // Every number was bounded by the lexer; what a header does to them (a tiny
        // resolution, a huge `.Y_DIM`) is checked on the result.
        ink.check().map_err(|m| Error::parse(&docs[0].key, 0, m))?;
        warnings.extend(w);
        inks.push(ink);
    }
    let mut all = std::mem::take(&mut cache.warnings);
    all.extend(warnings);
    let mut seen = FxSet::default();
    all.retain(|w| seen.insert(w.clone()));
    Ok(UnipenRead {
        inks,
        warnings: all,
    })
}
