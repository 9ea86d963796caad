//! Interpreting one top-level UNIPEN file as a stream: resolving `.INCLUDE`s (nested, with a
//! cycle guard), tracking the header state (`.COORD`, resolution, writer, style), numbering
//! the components, and resolving every `.SEGMENT` to point ranges over the pen-down strokes.

use super::FxMap;
use super::lex::{self, Entry, Lexed};
use super::segment::{self, Label, Quality};
use crate::error::{Error, Result};
use crate::geom::Point;
use crate::ink::{PointRef, Range, Stroke};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Include files nest at most this deep (a guard against runaway recursion beyond cycles).
const MAX_DEPTH: usize = 32;

/// Files read so far, shared between the streams of one read: the ink file included by
/// seven category files is read and lexed once, and include names are resolved once.
#[derive(Default)]
pub(crate) struct Cache {
    files: FxMap<PathBuf, Arc<Lexed>>,
    texts: FxMap<PathBuf, Arc<str>>,
    resolved: FxMap<(PathBuf, String), PathBuf>,
    roots: FxMap<PathBuf, Option<PathBuf>>,
    writers: FxMap<PathBuf, Option<Vec<String>>>,
    /// Lenient-mode warnings of every file lexed so far.
    pub warnings: Vec<String>,
}

impl Cache {
    /// The text of `path` (canonical), reading it on first use.
    pub fn text(&mut self, path: &Path) -> Result<Arc<str>> {
        if let Some(t) = self.texts.get(path) {
            return Ok(t.clone());
        }
        let t: Arc<str> = crate::error::read_text(path)?.into();
        self.texts.insert(path.to_path_buf(), t.clone());
        Ok(t)
    }

    /// Use `text` as the content of `path` instead of reading it.
    pub fn insert_text(&mut self, path: &Path, text: &str) {
        self.texts.insert(path.to_path_buf(), text.into());
    }

    /// The lexed content of `path` (canonical), reading it on first use.
    pub fn get(&mut self, path: &Path, lenient: bool) -> Result<Arc<Lexed>> {
        if let Some(l) = self.files.get(path) {
            return Ok(l.clone());
        }
        let text = self.text(path)?;
        let lexed = Arc::new(lex::lex(&text, path, lenient)?);
        self.warnings.extend(lexed.warnings.iter().cloned());
        self.files.insert(path.to_path_buf(), lexed.clone());
        Ok(lexed)
    }

    /// The include folder of a file (canonical): the `include` child of its nearest
    /// ancestor that has one.
    pub fn include_root(&mut self, file: &Path) -> Option<PathBuf> {
        let dir = file.parent()?;
        if let Some(r) = self.roots.get(dir) {
            return r.clone();
        }
        let r = dir
            .ancestors()
            .map(|a| a.join("include"))
            .find(|c| c.is_dir());
        self.roots.insert(dir.to_path_buf(), r.clone());
        r
    }

    /// Resolve `.INCLUDE name` written in `here`: relative to the include folder, else to
    /// `here`'s folder. `Ok(None)` when no such file exists; the candidates looked at are
    /// returned in the error message by the caller. A name that leads out of the data
    /// ([`confined`]) is an error, and the file it names is never opened.
    fn resolve(&mut self, root: Option<&Path>, here: &Path, name: &str) -> Result<Option<PathBuf>> {
        let key = root.map(|r| (r.to_path_buf(), name.to_string()));
        if let Some(r) = key.as_ref().and_then(|k| self.resolved.get(k)) {
            return Ok(Some(r.clone()));
        }
        let mut escaped = None;
        for found in include_candidates(root, here, name) {
            let Ok(canon) = found.canonicalize() else {
                continue; // no such file
            };
            if !canon.is_file() {
                continue;
            }
            if !confined(&canon, root, here) {
                escaped.get_or_insert(canon);
                continue;
            }
            // Names found under the include folder mean the same file for every includer.
            if let Some(k) = key
                && found.starts_with(&k.0)
            {
                self.resolved.insert(k, canon.clone());
            }
            return Ok(Some(canon));
        }
        match escaped {
            Some(outside) => Err(Error::parse(
                here,
                0,
                format!(
                    "`.INCLUDE {name}` leads out of the data ({}, outside {}): refused",
                    outside.display(),
                    allowed_roots(root, here)
                        .iter()
                        .map(|p| p.display().to_string())
                        .collect::<Vec<_>>()
                        .join(" and ")
                ),
            )),
            None => Ok(None),
        }
    }

    /// The `.WRITER_ID`s declared in `path` and, recursively, in what it includes; `None`
    /// when that cannot be told cheaply (an include is missing or cycles: the full read
    /// reports it). Used to skip other writers' files without lexing their ink.
    pub fn declared_writers(
        &mut self,
        path: &Path,
        root: Option<&Path>,
        depth: usize,
    ) -> Option<Vec<String>> {
        if depth > MAX_DEPTH {
            return None;
        }
        if let Some(known) = self.writers.get(path) {
            return known.clone();
        }
        let found = self.scan_writers(path, root, depth);
        self.writers.insert(path.to_path_buf(), found.clone());
        found
    }

    fn scan_writers(
        &mut self,
        path: &Path,
        root: Option<&Path>,
        depth: usize,
    ) -> Option<Vec<String>> {
        let text = self.text(path).ok()?;
        let mut out = Vec::new();
        // Keyword lines are the only lines starting with `.`, and point lines (integers)
        // have no `.` at all: looking at every `.` (a fast byte search) finds them all.
        let bytes = text.as_bytes();
        for (at, _) in text.match_indices('.') {
            if at > 0 && bytes[at - 1] != b'\n' {
                continue;
            }
            let line = text[at..].split('\n').next().unwrap_or("");
            let (kw, arg) = match line.find([' ', '\t']) {
                Some(p) => (&line[..p], line[p..].trim()),
                None => (line.trim_end(), ""),
            };
            match kw {
                ".WRITER_ID" => out.push(arg.to_string()),
                ".INCLUDE" => {
                    let name = arg.split_ascii_whitespace().next()?;
                    let inc = self.resolve(root, path, name).ok()??;
                    if inc == path {
                        return None;
                    }
                    out.extend(self.declared_writers(&inc, root, depth + 1)?);
                }
                _ => {}
            }
        }
        Some(out)
    }
}

/// The folders an included file must lie in: the data root (the folder holding the
/// `include` folder, or the include folder itself when it has another name) and the
/// includer's own folder. Confinement is transitive: every file met was itself inside.
fn allowed_roots(root: Option<&Path>, here: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Some(r) = root {
        let data_root = match r.file_name() {
            Some(n) if n == "include" => r.parent().unwrap_or(r),
            _ => r,
        };
        out.push(data_root.to_path_buf());
    }
    if let Some(dir) = here.parent() {
        out.push(dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf()));
    }
    out
}

/// True when the canonical path `canon` lies inside one of the [`allowed_roots`].
fn confined(canon: &Path, root: Option<&Path>, here: &Path) -> bool {
    allowed_roots(root, here)
        .iter()
        .any(|r| canon.starts_with(r))
}

fn include_candidates(root: Option<&Path>, here: &Path, name: &str) -> Vec<PathBuf> {
    let mut c = Vec::new();
    if let Some(r) = root {
        c.push(r.join(name));
    }
    if let Some(dir) = here.parent() {
        c.push(dir.join(name));
    }
    c
}

/// The segment types the reader maps onto `Ink`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum SegType {
    /// `CHARACTER`: a letter, or a `\@` mark.
    Character,
    /// `WORD`.
    Word,
    /// `TEXT` or `LINE`: a line of text.
    Text,
    /// Any other hierarchy level (not mapped).
    Other,
}

/// A segment resolved to stroke ranges.
#[derive(Clone, Debug)]
pub(crate) struct RawSegment {
    /// Segment type.
    pub kind: SegType,
    /// Its label (empty when omitted).
    pub label: Label,
    /// The pen-down points it covers.
    pub ranges: Vec<Range>,
    /// Where it was declared.
    pub file: Arc<Path>,
    /// 1-based line of the `.SEGMENT`.
    pub line: usize,
}

/// One top-level file, interpreted.
#[derive(Debug)]
pub(crate) struct Doc {
    /// The file that contributed the ink (canonical path), or the top-level file itself.
    pub key: PathBuf,
    /// The ink file's path relative to the include folder (for `Ink::source`).
    pub rel: String,
    /// `.WRITER_ID`.
    pub writer: Option<String>,
    /// `.STYLE`.
    pub style: Option<String>,
    /// The pen-down strokes (placeholders and hover dropped), mm, y down.
    pub ink: InkData,
    /// The segments, in file order.
    pub segments: Vec<RawSegment>,
}

/// Options of one stream.
pub(crate) struct StreamOptions<'a> {
    /// The folder `.INCLUDE` names are relative to (`.../include`), if known.
    pub include_root: Option<&'a Path>,
    /// Skip bad records with a warning instead of failing.
    pub lenient: bool,
}

struct Comp {
    down: bool,
    placeholder: bool,
    /// Index into `State::lexed` and entry index of the component there.
    lexed: usize,
    entry: usize,
    /// The rows kept (lenient mode skipped some) or `None` for all of them.
    keep: Option<Vec<u32>>,
    /// Number of points.
    len: usize,
    /// Field positions of X, Y, T at the time the component was read.
    coord: (usize, usize, Option<usize>),
    file: usize,
    line: u32,
}

impl Comp {
    fn raw<'a>(&'a self, lexed: &'a [Arc<Lexed>]) -> &'a lex::Component {
        match &lexed[self.lexed].entries[self.entry] {
            Entry::Component(c) => c,
            // `Comp`s are only made from component entries.
            Entry::Keyword { .. } => unreachable!("component entry expected"),
        }
    }

    /// The raw rows of the points, in order.
    fn rows<'a>(&'a self, lexed: &'a [Arc<Lexed>]) -> impl Iterator<Item = &'a [f64]> + 'a {
        let c = self.raw(lexed);
        let lx = &lexed[self.lexed];
        let all = if self.keep.is_none() {
            c.first..c.end
        } else {
            0..0
        };
        all.chain(self.keep.iter().flatten().copied())
            .map(move |r| lx.row(r as usize))
    }
}

/// The pen-down ink of a document, converted to strokes on demand (documents merged onto
/// one ink file only need it once).
#[derive(Debug, Default)]
pub(crate) struct InkData {
    comps: Vec<Comp>,
    lexed: Vec<Arc<Lexed>>,
    x_res: f64,
    y_res: f64,
    y_dim: Option<f64>,
}

impl std::fmt::Debug for Comp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Comp({} points)", self.len)
    }
}

impl InkData {
    /// Number of strokes.
    pub fn stroke_count(&self) -> usize {
        self.comps
            .iter()
            .filter(|c| c.down && !c.placeholder)
            .count()
    }

    /// The strokes in millimetres, y down.
    pub fn strokes(&self) -> Vec<Stroke> {
        let ink = || self.comps.iter().filter(|c| c.down && !c.placeholder);
        let top = self.y_dim.unwrap_or_else(|| {
            ink()
                .flat_map(|c| c.rows(&self.lexed).map(|r| r[c.coord.1]))
                .fold(f64::MIN, f64::max)
        });
        ink()
            .map(|c| {
                let (ix, iy, it) = c.coord;
                let points = c
                    .rows(&self.lexed)
                    .map(|r| Point::new(r[ix] / self.x_res, (top - r[iy]) / self.y_res))
                    .collect();
                let times = it.map(|t| c.rows(&self.lexed).map(|r| r[t]).collect());
                Stroke { points, times }
            })
            .collect()
    }
}

struct Pending {
    /// Index into `State::lexed` and entry index of the `.SEGMENT` there.
    lexed: usize,
    entry: usize,
    file: usize,
    line: u32,
    set: usize,
}

#[derive(Default)]
struct State {
    coord: Option<(usize, usize, Option<usize>)>,
    x_res: Option<f64>,
    y_res: Option<f64>,
    y_dim: Option<f64>,
    writer: Option<String>,
    style: Option<String>,
    comps: Vec<Comp>,
    sets: Vec<usize>,
    pending: Vec<Pending>,
    files: Vec<Arc<Path>>,
    lexed: Vec<Arc<Lexed>>,
    warnings: Vec<String>,
}

impl State {
    fn fail(&mut self, lenient: bool, file: usize, line: usize, msg: String) -> Result<()> {
        if lenient {
            self.warnings.push(format!(
                "{}:{line}: {msg} (skipped)",
                self.files[file].display()
            ));
            Ok(())
        } else {
            Err(Error::parse(&*self.files[file], line, msg))
        }
    }
}

/// The first argument as a number, when it is finite and of a size a header can mean
/// (resolutions and dimensions beyond [`lex::MAX_RAW`] are corruption).
fn number_arg(args: &str) -> Option<f64> {
    args.split_ascii_whitespace()
        .next()
        .and_then(|t| t.parse::<f64>().ok())
        .filter(|v| v.is_finite() && v.abs() <= lex::MAX_RAW)
}

/// The fewest points per millimetre a resolution may declare (about 2.5 per inch): a
/// smaller one would blow coordinates up beyond any page.
const MIN_POINTS_PER_MM: f64 = 0.1;

/// Interpret the top-level file `path` (canonical). Returns the document and the warnings
/// of lenient mode.
pub(crate) fn read_stream(
    path: &Path,
    cache: &mut Cache,
    opts: &StreamOptions,
) -> Result<(Doc, Vec<String>)> {
    let lexed = cache.get(path, opts.lenient)?;
    if lexed.entries.is_empty() {
        return Err(Error::parse(path, 1, "empty file: no UNIPEN keyword"));
    }
    let mut st = State {
        sets: vec![0],
        files: vec![Arc::from(path)],
        ..State::default()
    };
    let mut stack = vec![path.to_path_buf()];
    st.lexed.push(lexed.clone());
    walk(&lexed, 0, 0, &mut st, &mut stack, cache, opts)?;
    finish(st, path, opts)
}

/// Interpret the entries of one lexed file (`lexed_id` in `st.lexed`, `file` in
/// `st.files`) in order, following includes.
fn walk(
    lexed: &Lexed,
    lexed_id: usize,
    file: usize,
    st: &mut State,
    stack: &mut Vec<PathBuf>,
    cache: &mut Cache,
    opts: &StreamOptions,
) -> Result<()> {
    for (i, e) in lexed.entries.iter().enumerate() {
        let at = At {
            lexed_id,
            file,
            entry: i,
        };
        match e {
            Entry::Component(c) => component(lexed, c, at, st, opts.lenient)?,
            Entry::Keyword { name, args, line } => {
                let line = *line as usize;
                match *name {
                    "INCLUDE" => include(args, line, file, st, stack, cache, opts)?,
                    _ => keyword(name, args, line, at, st, opts.lenient)?,
                }
            }
        }
    }
    Ok(())
}

/// Where an entry is: its lexed file, its file and its index there.
#[derive(Clone, Copy)]
struct At {
    lexed_id: usize,
    file: usize,
    entry: usize,
}

/// Keep a pen component that has points, without the point lines that hold fewer
/// numbers than `.COORD` declares (each reported).
fn component(
    lexed: &Lexed,
    c: &lex::Component,
    at: At,
    st: &mut State,
    lenient: bool,
) -> Result<()> {
    if c.len() == 0 {
        return Ok(()); // empty components are not counted
    }
    let coord = st.coord.unwrap_or((0, 1, None));
    let need = coord.0.max(coord.1).max(coord.2.unwrap_or(0)) + 1;
    let mut keep = None;
    if (c.min_fields as usize) < need {
        let mut kept = Vec::new();
        for r in c.first..c.end {
            let row = lexed.rows[r as usize];
            if (row.len as usize) < need {
                let msg = format!(
                    "point line has {} of the {need} numbers `.COORD` declares",
                    row.len
                );
                st.fail(lenient, at.file, row.line as usize, msg)?;
            } else {
                kept.push(r);
            }
        }
        keep = Some(kept);
    }
    let len = keep.as_ref().map_or(c.len(), Vec::len);
    if len == 0 {
        return Ok(());
    }
    st.comps.push(Comp {
        down: c.down,
        placeholder: c.placeholder,
        lexed: at.lexed_id,
        entry: at.entry,
        keep,
        len,
        coord,
        file: at.file,
        line: c.line,
    });
    Ok(())
}

/// Interpret one header or segment keyword (all but `.INCLUDE`).
fn keyword(
    name: &str,
    args: &str,
    line: usize,
    at: At,
    st: &mut State,
    lenient: bool,
) -> Result<()> {
    match name {
        "COORD" => {
            let fields: Vec<String> = args
                .split_ascii_whitespace()
                .map(|f| f.to_ascii_uppercase())
                .collect();
            let pos = |n: &str| fields.iter().position(|f| f == n);
            match (pos("X"), pos("Y")) {
                (Some(x), Some(y)) => st.coord = Some((x, y, pos("T"))),
                _ => {
                    return Err(Error::parse(
                        &*st.files[at.file],
                        line,
                        format!("`.COORD {args}` does not declare both X and Y"),
                    ));
                }
            }
        }
        "X_POINTS_PER_INCH" | "Y_POINTS_PER_INCH" | "X_POINTS_PER_MM" | "Y_POINTS_PER_MM"
        | "X_DIM" | "Y_DIM" | "DT" => dimension(name, args, line, at.file, st, lenient)?,
        "WRITER_ID" => st.writer = Some(args.trim().to_string()),
        "STYLE" => {
            st.style = args.split_ascii_whitespace().next().map(str::to_string);
        }
        "START_SET" => st.sets.push(st.comps.len()),
        "SEGMENT" => st.pending.push(Pending {
            lexed: at.lexed_id,
            entry: at.entry,
            file: at.file,
            line: line as u32,
            set: st.sets.len() - 1,
        }),
        _ => {}
    }
    Ok(())
}

/// A resolution, dimension or `.DT` keyword: a positive number (`.DT` may be 0), and a
/// resolution no coarser than [`MIN_POINTS_PER_MM`].
fn dimension(
    name: &str,
    args: &str,
    line: usize,
    file: usize,
    st: &mut State,
    lenient: bool,
) -> Result<()> {
    let v = number_arg(args).filter(|v| *v > 0.0 || name == "DT");
    let Some(v) = v.filter(|v| *v >= 0.0) else {
        let msg = format!("`.{name}` needs a positive number, found `{args}`");
        return st.fail(lenient, file, line, msg);
    };
    let per_mm = if name.ends_with("_INCH") { v / 25.4 } else { v };
    if name.contains("_POINTS_PER_") && per_mm < MIN_POINTS_PER_MM {
        let msg = format!(
            "`.{name} {args}` is below {MIN_POINTS_PER_MM} points per mm: not a tablet's resolution"
        );
        return st.fail(lenient, file, line, msg);
    }
    match name {
        "X_POINTS_PER_INCH" => st.x_res = Some(v / 25.4),
        "Y_POINTS_PER_INCH" => st.y_res = Some(v / 25.4),
        "X_POINTS_PER_MM" => st.x_res = Some(v),
        "Y_POINTS_PER_MM" => st.y_res = Some(v),
        "Y_DIM" => st.y_dim = Some(v),
        // `.X_DIM` is not needed; `.DT` (time where points were dropped) only matters for
        // synthesised time stamps, which this reader does not make: T fields are kept as
        // recorded.
        _ => {}
    }
    Ok(())
}

fn include(
    args: &str,
    line: usize,
    file: usize,
    st: &mut State,
    stack: &mut Vec<PathBuf>,
    cache: &mut Cache,
    opts: &StreamOptions,
) -> Result<()> {
    let here: Arc<Path> = st.files[file].clone();
    let here: &Path = &here;
    let Some(name) = args.split_ascii_whitespace().next() else {
        return Err(Error::parse(here, line, "`.INCLUDE` without a file name"));
    };
    let resolved = cache
        .resolve(opts.include_root, here, name)
        .map_err(|e| match e {
            Error::Parse { file, message, .. } => Error::Parse {
                file,
                line,
                message,
            },
            other => other,
        })?;
    let Some(canon) = resolved else {
        let looked: Vec<String> = include_candidates(opts.include_root, here, name)
            .iter()
            .map(|c| c.display().to_string())
            .collect();
        return Err(Error::parse(
            here,
            line,
            format!(
                "cannot find included file `{name}` (looked for {})",
                looked.join(", ")
            ),
        ));
    };
    if stack.contains(&canon) {
        let chain: Vec<String> = stack
            .iter()
            .chain(std::iter::once(&canon))
            .map(|p| p.display().to_string())
            .collect();
        return Err(Error::parse(
            here,
            line,
            format!("include cycle: {}", chain.join(" -> ")),
        ));
    }
    if stack.len() > MAX_DEPTH {
        return Err(Error::parse(
            here,
            line,
            format!("includes nest deeper than {MAX_DEPTH} files"),
        ));
    }
    // A file that is not UNIPEN is not read on: its content is never quoted in an error.
    if !super::looks_like(&cache.text(&canon)?) {
        return Err(Error::parse(
            here,
            line,
            format!(
                "included file `{name}` ({}) is not a UNIPEN file: it does not start with a `.KEYWORD` line",
                canon.display()
            ),
        ));
    }
    let lexed = cache.get(&canon, opts.lenient)?;
    st.files.push(Arc::from(canon.as_path()));
    st.lexed.push(lexed.clone());
    let id = st.files.len() - 1;
    stack.push(canon);
    walk(&lexed, st.lexed.len() - 1, id, st, stack, cache, opts)?;
    stack.pop();
    Ok(())
}

/// Make the document of a walked stream: its strokes, resolution, name and segments.
fn finish(mut st: State, path: &Path, opts: &StreamOptions) -> Result<(Doc, Vec<String>)> {
    let (stroke_of, n) = strokes_of(&st.comps);
    let (mut x_res, mut y_res) = (1.0, 1.0);
    if n > 0 {
        let Some(xr) = st.x_res else {
            let c = &st.comps[0];
            return Err(Error::parse(
                &*st.files[c.file],
                c.line as usize,
                "no resolution declared (`.X_POINTS_PER_INCH` or `.X_POINTS_PER_MM`) for this ink",
            ));
        };
        x_res = xr;
        y_res = st.y_res.unwrap_or(xr);
    }
    let key = st
        .comps
        .first()
        .map_or_else(|| path.to_path_buf(), |c| st.files[c.file].to_path_buf());
    let rel = match opts.include_root.and_then(|r| key.strip_prefix(r).ok()) {
        Some(r) => r.to_string_lossy().replace('\\', "/"),
        None => key
            .file_name()
            .map_or_else(String::new, |f| f.to_string_lossy().into_owned()),
    };
    let mut segments = Vec::with_capacity(st.pending.len());
    for p in std::mem::take(&mut st.pending) {
        if let Some(s) = raw_segment(&mut st, &p, &stroke_of, opts.lenient)? {
            segments.push(s);
        }
    }
    let doc = Doc {
        key,
        rel,
        writer: st.writer,
        style: st.style,
        ink: InkData {
            comps: std::mem::take(&mut st.comps),
            lexed: std::mem::take(&mut st.lexed),
            x_res,
            y_res,
            y_dim: st.y_dim,
        },
        segments,
    };
    Ok((doc, st.warnings))
}

/// The stroke number of each component (pen-down components that are not placeholders
/// are strokes) and the number of strokes.
fn strokes_of(comps: &[Comp]) -> (Vec<Option<usize>>, usize) {
    let mut stroke_of: Vec<Option<usize>> = Vec::with_capacity(comps.len());
    let mut n = 0;
    for c in comps {
        if c.down && !c.placeholder {
            stroke_of.push(Some(n));
            n += 1;
        } else {
            stroke_of.push(None);
        }
    }
    (stroke_of, n)
}

/// The segment of one pending `.SEGMENT` line, its delineation resolved to strokes; `None`
/// when it is bad (lenient), covers no pen-down ink, or is marked BAD (both warned).
fn raw_segment(
    st: &mut State,
    p: &Pending,
    stroke_of: &[Option<usize>],
    lenient: bool,
) -> Result<Option<RawSegment>> {
    let line = p.line as usize;
    let args = match &st.lexed[p.lexed].entries[p.entry] {
        Entry::Keyword { args, .. } => args.as_str(),
        Entry::Component(_) => "",
    };
    let parsed = match segment::parse_segment(args) {
        Ok(s) => s,
        Err(m) => {
            st.fail(lenient, p.file, line, m)?;
            return Ok(None);
        }
    };
    let base = st.sets[p.set];
    let end = st.sets.get(p.set + 1).copied().unwrap_or(st.comps.len());
    let mut ranges = Vec::with_capacity(parsed.parts.len());
    for part in &parsed.parts {
        match resolve(part, base, end, &st.comps, stroke_of) {
            Ok(Some(r)) => ranges.push(r),
            Ok(None) => {}
            Err(m) => {
                st.fail(lenient, p.file, line, m)?;
                return Ok(None);
            }
        }
    }
    let dropped = if ranges.is_empty() {
        Some("segment covers no pen-down ink (dropped)")
    } else if parsed.quality == Some(Quality::Bad) {
        Some("segment marked BAD (illegible): dropped")
    } else {
        None
    };
    if let Some(why) = dropped {
        let file = st.files[p.file].display().to_string();
        st.warnings.push(format!("{file}:{line}: {why}"));
        return Ok(None);
    }
    Ok(Some(RawSegment {
        kind: match parsed.kind.as_str() {
            "CHARACTER" => SegType::Character,
            "WORD" => SegType::Word,
            "TEXT" | "LINE" => SegType::Text,
            _ => SegType::Other,
        },
        label: parsed.label.unwrap_or_default(),
        ranges,
        file: st.files[p.file].clone(),
        line,
    }))
}

/// Resolve one delineation part of the set starting at component `base` (exclusive end
/// `end`) to a range over strokes; `None` when it covers no pen-down ink.
fn resolve(
    part: &segment::Part,
    base: usize,
    end: usize,
    comps: &[Comp],
    stroke_of: &[Option<usize>],
) -> std::result::Result<Option<Range>, String> {
    let count = end - base;
    let (a, m) = part.from;
    let (b, nn) = part.to;
    for c in [a, b] {
        if c >= count {
            return Err(format!(
                "segment refers to component {c}, but there are only {count} components"
            ));
        }
    }
    let (ga, gb) = (base + a, base + b);
    for (g, pt) in [(ga, m), (gb, nn)] {
        if let Some(pt) = pt
            && pt >= comps[g].len
        {
            return Err(format!(
                "segment refers to point {pt} of component {}, which has {} points",
                g - base,
                comps[g].len
            ));
        }
    }
    let Some(first) = (ga..=gb).find(|&g| stroke_of[g].is_some()) else {
        return Ok(None);
    };
    let last = (ga..=gb)
        .rev()
        .find(|&g| stroke_of[g].is_some())
        .unwrap_or(first);
    let from_point = if first == ga { m.unwrap_or(0) } else { 0 };
    let to_point = if last == gb {
        nn.unwrap_or(comps[last].len - 1)
    } else {
        comps[last].len - 1
    };
    let (Some(sf), Some(sl)) = (stroke_of[first], stroke_of[last]) else {
        return Ok(None);
    };
    Ok(Some(Range::new(
        PointRef::new(sf, from_point),
        PointRef::new(sl, to_point),
    )))
}
