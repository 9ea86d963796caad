//! Reading ink from files and folders in any supported format: UNIPEN, UJI Pen Characters
//! v2, InkML, SVG (a notes or drawing app's strokes, or a sample sheet filled on a tablet)
//! and the native `autopen-ink` JSON. The format is detected from each file's content.
//!
//! Folders are walked recursively in sorted order. Files under `include/` folders met
//! during the walk are skipped (UNIPEN data files reach them through `.INCLUDE`), and so
//! are UNIPEN lexicons and headers (`.lex`, `.doc`) and files that are not ink at all
//! (READMEs, licenses). Every UNIPEN file annotating the same ink file is merged onto one
//! [`Ink`].

use crate::error::{Error, Result};
use crate::ink::{Ink, inkml, json, svg_in, ujipen, unipen};
use std::path::{Path, PathBuf};

/// A supported input format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum InputFormat {
    /// UNIPEN (`.SEGMENT` data files including pen data).
    Unipen,
    /// UJI Pen Characters v2.
    Ujipen,
    /// The native `autopen-ink` JSON.
    Json,
    /// W3C InkML, as tablets and note apps export it.
    Inkml,
    /// SVG strokes from a notes or drawing app (each path or polyline one pen stroke), or a
    /// page of `autopen sheet` filled in one (placed by the sheet's layout).
    Svg,
}

/// How to read.
#[derive(Clone, Debug, Default)]
pub struct ReadOptions {
    /// Force a format instead of detecting it from each file's content.
    pub format: Option<InputFormat>,
    /// Keep only this writer's ink: the UNIPEN `.WRITER_ID` (compared exactly), the UJI
    /// writer (`trn_UJI_W01` or `W01`), or the JSON `writer` field.
    pub writer: Option<String>,
    /// UNIPEN: the folder `.INCLUDE` names are relative to (the data root holding
    /// `include/`, or `include/` itself); found from each file's ancestors when `None`.
    pub include_dir: Option<PathBuf>,
    /// Skip bad records with a warning instead of failing.
    pub lenient: bool,
}

/// Where the strokes of a notes app's SVG page and of an InkML file go: as they were
/// written ([`AsWritten`], what [`read_paths`] does), or on the printed sample sheet they
/// were written on (`scan::tablet::OnSheet`, which knows the sheet's layout). The hook lets
/// the caller decide without this reader knowing any sheet.
pub trait Placement {
    /// Read an SVG file into ink, with warnings.
    fn svg(&self, path: &Path) -> Result<(Ink, Vec<String>)>;
    /// Place an InkML file's ink, with warnings.
    fn inkml(&self, ink: Ink, path: &Path) -> Result<(Ink, Vec<String>)>;
}

/// Curve flattening tolerance for a notes app's SVG strokes, mm.
pub const SVG_TOLERANCE_MM: f64 = 0.02;

/// Strokes as they were written: SVG paths and InkML traces keep their coordinates.
#[derive(Clone, Copy, Debug, Default)]
pub struct AsWritten;

impl Placement for AsWritten {
    fn svg(&self, path: &Path) -> Result<(Ink, Vec<String>)> {
        Ok((svg_in::read(path, SVG_TOLERANCE_MM)?, Vec::new()))
    }

    fn inkml(&self, ink: Ink, _path: &Path) -> Result<(Ink, Vec<String>)> {
        Ok((ink, Vec::new()))
    }
}

/// What [`read_paths`] found.
#[derive(Clone, Debug, Default)]
pub struct Loaded {
    /// The inks: UNIPEN ones first (ordered by ink file), then UJI (by file, then writer in
    /// file order), then JSON (by file).
    pub inks: Vec<Ink>,
    /// `file:line: message` for every record skipped in lenient mode, and notes (dropped
    /// noise segments, ...).
    pub warnings: Vec<String>,
    /// How many ink files were read (after walking folders and skipping non-ink files).
    pub files: usize,
}

/// Detect the format of a file from (the start of) its text.
pub fn detect(text: &str) -> Option<InputFormat> {
    if text.trim_start().starts_with('{') && json::looks_like(text) {
        Some(InputFormat::Json)
    } else if unipen::looks_like(text) {
        Some(InputFormat::Unipen)
    } else if ujipen::looks_like(text) {
        Some(InputFormat::Ujipen)
    } else if inkml::looks_like(text) {
        Some(InputFormat::Inkml)
    } else if svg_in::looks_like(text) {
        Some(InputFormat::Svg)
    } else {
        None
    }
}

/// How much of a file is looked at to detect its format.
const HEAD: usize = 8192;

/// The first bytes of a file as text (cut at a character boundary); `None` when they are
/// not UTF-8 text.
fn head(path: &Path) -> Result<Option<String>> {
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut buf = vec![0u8; HEAD];
    let mut n = 0;
    while n < HEAD {
        let k = f.read(&mut buf[n..]).map_err(|e| Error::io(path, e))?;
        if k == 0 {
            break;
        }
        n += k;
    }
    buf.truncate(n);
    Ok(match String::from_utf8(buf) {
        Ok(s) => Some(s),
        Err(e) if n == HEAD && e.utf8_error().error_len().is_none() => {
            let valid = e.utf8_error().valid_up_to();
            let mut b = e.into_bytes();
            b.truncate(valid);
            String::from_utf8(b).ok()
        }
        Err(_) => None,
    })
}

fn is_unipen_aux(p: &Path) -> bool {
    p.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("lex") || e.eq_ignore_ascii_case("doc"))
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> Result<()> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .map(|e| e.map(|e| e.path()).map_err(|e| Error::io(dir, e)))
        .collect::<Result<_>>()?;
    entries.sort();
    for p in entries {
        let name = p.file_name().map(|n| n.to_string_lossy().into_owned());
        let hidden = name.as_deref().is_some_and(|n| n.starts_with('.'));
        if hidden {
            continue;
        }
        if p.is_dir() {
            if name.as_deref() != Some("include") {
                walk(&p, out)?;
            }
        } else if !is_unipen_aux(&p) {
            out.push(p);
        }
    }
    Ok(())
}

/// Read ink from files and folders (see the module documentation), strokes as written
/// ([`AsWritten`]). Fails on the first bad file (naming it and the line) unless
/// `opts.lenient`; fails when nothing is found.
pub fn read_paths(paths: &[PathBuf], opts: &ReadOptions) -> Result<Loaded> {
    read_paths_placed(paths, opts, &AsWritten)
}

/// [`read_paths`] with SVG and InkML strokes placed by `place`.
pub fn read_paths_placed(
    paths: &[PathBuf],
    opts: &ReadOptions,
    place: &dyn Placement,
) -> Result<Loaded> {
    let files = by_format(collect_files(paths)?, opts)?;
    let mut loaded = Loaded {
        files: files.count(),
        ..Loaded::default()
    };
    files.read_into(opts, place, &mut loaded)?;
    if loaded.inks.is_empty() {
        let list: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
        let who = opts
            .writer
            .as_ref()
            .map_or_else(String::new, |w| format!(" of writer `{w}`"));
        return Err(Error::Invalid(format!(
            "no ink{who} found in {} ({} ink files read)",
            list.join(", "),
            loaded.files
        )));
    }
    Ok(loaded)
}

/// The files named and those in the folders named (walked), sorted, each once, with
/// whether it was named explicitly (an explicit file that is not ink is an error; a file
/// met in a folder that is not ink is passed over).
fn collect_files(paths: &[PathBuf]) -> Result<Vec<(PathBuf, bool)>> {
    let mut files: Vec<(PathBuf, bool)> = Vec::new();
    for p in paths {
        let meta = std::fs::metadata(p).map_err(|e| Error::io(p, e))?;
        if meta.is_dir() {
            let mut found = Vec::new();
            walk(p, &mut found)?;
            files.extend(found.into_iter().map(|f| (f, false)));
        } else {
            if is_unipen_aux(p) {
                return Err(Error::Invalid(format!(
                    "{}: a UNIPEN lexicon or header file, not ink (data files reach it through .INCLUDE)",
                    p.display()
                )));
            }
            files.push((p.clone(), true));
        }
    }
    files.sort();
    files.dedup_by(|a, b| a.0 == b.0);
    Ok(files)
}

/// The ink files of a read, by format.
#[derive(Default)]
struct ByFormat {
    unipen: Vec<PathBuf>,
    uji: Vec<PathBuf>,
    json: Vec<PathBuf>,
    inkml: Vec<PathBuf>,
    /// SVG files, with whether each was named (a blank sample sheet met in a folder is
    /// passed over with a warning; one named is an error).
    svg: Vec<(PathBuf, bool)>,
}

impl ByFormat {
    fn count(&self) -> usize {
        self.unipen.len() + self.uji.len() + self.json.len() + self.inkml.len() + self.svg.len()
    }

    /// Read every file, UNIPEN first (its files annotate each other), then UJI, JSON,
    /// InkML and SVG; files of another writer than `opts.writer` are left out.
    fn read_into(
        &self,
        opts: &ReadOptions,
        place: &dyn Placement,
        loaded: &mut Loaded,
    ) -> Result<()> {
        if !self.unipen.is_empty() {
            let uopts = unipen::UnipenOptions {
                include_dir: opts.include_dir.clone(),
                writer: opts.writer.clone(),
                lenient: opts.lenient,
            };
            let r = unipen::read_files(&self.unipen, &uopts)?;
            loaded.inks.extend(r.inks);
            loaded.warnings.extend(r.warnings);
        }
        for f in &self.uji {
            let (inks, w) = ujipen::read(f, opts.writer.as_deref(), opts.lenient)?;
            loaded.inks.extend(inks);
            loaded.warnings.extend(w);
        }
        let mut single: Vec<Ink> = Vec::new();
        for f in &self.json {
            single.push(json::read(f)?);
        }
        for f in &self.inkml {
            let (ink, w) = place.inkml(inkml::read(f)?, f)?;
            loaded.warnings.extend(w);
            single.push(ink);
        }
        for (f, explicit) in &self.svg {
            match place.svg(f) {
                Ok((ink, w)) => {
                    loaded.warnings.extend(w);
                    single.push(ink);
                }
                Err(e) if !explicit => loaded.warnings.push(format!("{e}; passed over")),
                Err(e) => return Err(e),
            }
        }
        for ink in single {
            if opts
                .writer
                .as_ref()
                .is_none_or(|w| ink.writer.as_ref() == Some(w))
            {
                loaded.inks.push(ink);
            }
        }
        Ok(())
    }
}

/// Sort the files by their format (detected from their content unless `opts.format`).
fn by_format(files: Vec<(PathBuf, bool)>, opts: &ReadOptions) -> Result<ByFormat> {
    let mut out = ByFormat::default();
    for (path, explicit) in files {
        let format = match opts.format {
            Some(f) => Some(f),
            None => match head(&path)? {
                Some(text) if text.trim().is_empty() => {
                    if explicit {
                        return Err(Error::parse(&path, 1, "empty file: no ink"));
                    }
                    None
                }
                Some(text) => detect(&text),
                None => None,
            },
        };
        match format {
            Some(InputFormat::Unipen) => out.unipen.push(path),
            Some(InputFormat::Ujipen) => out.uji.push(path),
            Some(InputFormat::Json) => out.json.push(path),
            Some(InputFormat::Inkml) => out.inkml.push(path),
            Some(InputFormat::Svg) => out.svg.push((path, explicit)),
            None if explicit => {
                return Err(Error::parse(
                    &path,
                    1,
                    "not a recognised ink file (expected UNIPEN, UJI Pen Characters, InkML, SVG or autopen-ink JSON)",
                ));
            }
            None => {}
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detects_each_format() {
        assert_eq!(detect(".VERSION 1.0\n"), Some(InputFormat::Unipen));
        assert_eq!(
            detect("\n.INCLUDE kai/kai0.doc\n.SEGMENT CHARACTER 0 OK \"a\"\n"),
            Some(InputFormat::Unipen)
        );
        assert_eq!(
            detect("//\n// UJI: 100 units per millimetre\n//\nWORD c trn_UJI_W01-01\n"),
            Some(InputFormat::Ujipen)
        );
        assert_eq!(
            detect("{\n  \"format\": \"autopen-ink\",\n  \"version\": 1\n}"),
            Some(InputFormat::Json)
        );
        assert_eq!(
            detect("\u{feff}.VERSION 1.0\r\n"),
            Some(InputFormat::Unipen)
        );
        assert_eq!(
            detect("<?xml version=\"1.0\"?>\n<ink xmlns=\"http://www.w3.org/2003/InkML\">"),
            Some(InputFormat::Inkml)
        );
        assert_eq!(
            detect("<svg xmlns=\"http://www.w3.org/2000/svg\"/>"),
            Some(InputFormat::Svg)
        );
        assert_eq!(detect("hello"), None);
        assert_eq!(detect(""), None);
    }
}
