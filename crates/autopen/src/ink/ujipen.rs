//! The UJI Pen Characters v2 reader (`ujipenchars2.txt`, format in the shared data README).
//!
//! Each record is one isolated character written by one writer in one session:
//!
//! ```text
//! WORD c trn_UJI_W01-01
//!   NUMSTROKES 1
//!   POINTS 22 # 723 1009 727 995 ...
//! ```
//!
//! Coordinates are integers with the origin at the top left of the character's box and y
//! already pointing down; the scale depends on the acquisition site named in the session
//! id: 100 units/mm at UJI, 152 units/mm at UPV. Lines starting with `//` are comments.
//! A writer's records become one [`Ink`]: each record's strokes in its own box coordinates
//! (records overlap, as the isolated characters of the UNIPEN reader do), one character
//! segment per record, `text` = the characters joined by single spaces.

use crate::error::{Error, Result};
use crate::geom::Point;
use crate::ink::{Ink, PointRef, Range, Segment, SegmentKind, Stroke};
use std::path::Path;

/// The dataset credit carried by inks from this reader.
pub const SOURCE: &str = "UJI Pen Characters v2";
/// The license of UJI Pen Characters v2.
pub const LICENSE: &str = "CC BY 4.0";

/// One record of the file.
#[derive(Clone, Debug, PartialEq)]
pub struct Record {
    /// The character written (one Unicode character).
    pub character: String,
    /// The writer, `<set>_<site>_W<nn>` (e.g. `trn_UJI_W01`).
    pub writer: String,
    /// The repetition, `01` or `02`.
    pub repetition: String,
    /// Ink units per millimetre at the record's site (UJI 100, UPV 152).
    pub units_per_mm: f64,
    /// The strokes in millimetres, box origin at the top left, y down.
    pub strokes: Vec<Vec<Point>>,
    /// 1-based line of the record's `WORD` line.
    pub line: usize,
}

impl Record {
    /// The writer number part of the id, `W<nn>`.
    pub fn writer_number(&self) -> &str {
        self.writer.rsplit('_').next().unwrap_or(&self.writer)
    }

    /// True when `name` selects this record's writer: the full id (`trn_UJI_W01`) or the
    /// writer number (`W01`), compared exactly.
    pub fn is_writer(&self, name: &str) -> bool {
        self.writer == name || self.writer_number() == name
    }
}

/// True when the text looks like a UJI Pen Characters file: its first line that is neither
/// blank nor a `//` comment is `WORD <char> <set>_<site>_W<nn>-<rep>`.
pub fn looks_like(text: &str) -> bool {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    text.lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with("//"))
        .is_some_and(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            f.len() == 3 && f[0] == "WORD" && parse_session(f[2]).is_ok()
        })
}

/// Split a session id `trn_UJI_W01-02` into (writer, repetition, units per mm).
fn parse_session(id: &str) -> std::result::Result<(String, String, f64), String> {
    let bad = || {
        format!("bad session id `{id}` (expected <set>_<site>_W<nn>-<rep>, e.g. trn_UJI_W01-01)")
    };
    let (writer, rep) = id.rsplit_once('-').ok_or_else(bad)?;
    let parts: Vec<&str> = writer.split('_').collect();
    let [_set, site, w] = parts.as_slice() else {
        return Err(bad());
    };
    if !(w.len() > 1 && w.starts_with('W') && w[1..].bytes().all(|b| b.is_ascii_digit()))
        || rep.is_empty()
        || !rep.bytes().all(|b| b.is_ascii_digit())
    {
        return Err(bad());
    }
    let units = match *site {
        "UJI" => 100.0,
        "UPV" => 152.0,
        other => {
            return Err(format!(
                "unknown site `{other}` in session id `{id}` (expected UJI or UPV)"
            ));
        }
    };
    Ok((writer.to_string(), rep.to_string(), units))
}

/// A record being read: its strokes so far and the count its NUMSTROKES line declared.
struct Open {
    rec: Record,
    expected: usize,
    declared: bool,
}

/// Parse the text of a UJI Pen Characters file; `file` names it in errors. With `lenient`,
/// a bad record is skipped and reported in the returned warnings (`file:line: message`).
pub fn parse(text: &str, file: &Path, lenient: bool) -> Result<(Vec<Record>, Vec<String>)> {
    let mut p = Parser {
        file,
        lenient,
        records: Vec::new(),
        warnings: Vec::new(),
        open: None,
        skipping: false,
    };
    let mut last_line = 0;
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    for (i, raw) in text.split('\n').enumerate() {
        let lineno = i + 1;
        let line = raw.strip_suffix('\r').unwrap_or(raw).trim();
        if line.is_empty() || line.starts_with("//") {
            continue;
        }
        last_line = lineno;
        p.line(lineno, line)?;
    }
    p.close(last_line.max(1), " (file truncated?)")?;
    Ok((p.records, p.warnings))
}

/// The state of a parse: the records read, the warnings, the record open, and whether the
/// lines of a rejected record are being skipped.
struct Parser<'f> {
    file: &'f Path,
    lenient: bool,
    records: Vec<Record>,
    warnings: Vec<String>,
    open: Option<Open>,
    skipping: bool,
}

impl Parser<'_> {
    /// Report a bad record: a warning when lenient, else the error.
    fn fail(&mut self, line: usize, msg: String) -> Result<()> {
        if self.lenient {
            self.warnings.push(format!(
                "{}:{line}: {msg} (record skipped)",
                self.file.display()
            ));
            Ok(())
        } else {
            Err(Error::parse(self.file, line, msg))
        }
    }

    /// Report a bad record and skip the rest of it.
    fn reject(&mut self, line: usize, msg: String) -> Result<()> {
        self.fail(line, msg)?;
        self.open = None;
        self.skipping = true;
        Ok(())
    }

    /// Close the open record (if any) at `line`, keeping it if its stroke count checks.
    fn close(&mut self, line: usize, note: &str) -> Result<()> {
        match close_record(self.open.take(), line) {
            Ok(Some(r)) => self.records.push(r),
            Ok(None) => {}
            Err((l, m)) => self.fail(l, format!("{m}{note}"))?,
        }
        Ok(())
    }

    /// Read one non-blank, non-comment line.
    fn line(&mut self, lineno: usize, line: &str) -> Result<()> {
        let mut fields = line.split_whitespace();
        match fields.next().unwrap_or("") {
            "WORD" => self.word(lineno, line, fields.collect()),
            _ if self.skipping => Ok(()),
            "NUMSTROKES" => self.numstrokes(lineno, line, fields),
            "POINTS" => {
                let result = match self.open.as_mut() {
                    None => Err("POINTS outside a record (no WORD line before it)".to_string()),
                    Some(o) if !o.declared => Err("POINTS before NUMSTROKES".to_string()),
                    Some(o) if o.rec.strokes.len() == o.expected => Err(format!(
                        "more POINTS lines than the {} strokes declared",
                        o.expected
                    )),
                    Some(o) => points(line, o.rec.units_per_mm).map(|s| o.rec.strokes.push(s)),
                };
                match result {
                    Ok(()) => Ok(()),
                    Err(m) => self.reject(lineno, m),
                }
            }
            _ => self.reject(lineno, format!("unexpected line `{}`", short(line))),
        }
    }

    /// `WORD <char> <session id>`: close the open record and open a new one.
    fn word(&mut self, lineno: usize, line: &str, f: Vec<&str>) -> Result<()> {
        self.close(lineno, "")?;
        self.skipping = false;
        let parsed = match f.as_slice() {
            [c, id] if c.chars().count() == 1 => parse_session(id),
            [c, _] => Err(format!("`{c}` is not a single character")),
            _ => Err(format!(
                "expected `WORD <char> <session id>`, found `{line}`"
            )),
        };
        match parsed {
            Ok((writer, repetition, units_per_mm)) => {
                self.open = Some(Open {
                    rec: Record {
                        character: f[0].to_string(),
                        writer,
                        repetition,
                        units_per_mm,
                        strokes: Vec::new(),
                        line: lineno,
                    },
                    expected: 0,
                    declared: false,
                });
                Ok(())
            }
            Err(m) => self.reject(lineno, m),
        }
    }

    /// `NUMSTROKES <n>`: the open record's stroke count, declared once.
    fn numstrokes<'l>(
        &mut self,
        lineno: usize,
        line: &str,
        mut fields: impl Iterator<Item = &'l str>,
    ) -> Result<()> {
        let n = fields.next().and_then(|t| t.parse::<usize>().ok());
        match (self.open.as_mut(), n, fields.next()) {
            (Some(o), Some(n), None) if !o.declared && n > 0 => {
                o.expected = n;
                o.declared = true;
                Ok(())
            }
            (None, ..) => self.reject(
                lineno,
                "NUMSTROKES outside a record (no WORD line before it)".into(),
            ),
            (Some(o), ..) if o.declared => {
                self.reject(lineno, "second NUMSTROKES line in one record".into())
            }
            _ => self.reject(lineno, format!("bad stroke count in `{line}`")),
        }
    }
}

/// The open record, closed at `line`, if its NUMSTROKES line came and its stroke count
/// matches; else the line and message of the error.
fn close_record(
    open: Option<Open>,
    line: usize,
) -> std::result::Result<Option<Record>, (usize, String)> {
    let Some(o) = open else { return Ok(None) };
    if !o.declared {
        return Err((
            line,
            format!(
                "record `WORD {} ...` of line {} has no NUMSTROKES line",
                o.rec.character, o.rec.line
            ),
        ));
    }
    if o.rec.strokes.len() != o.expected {
        return Err((
            line,
            format!(
                "record `WORD {} ...` of line {} declares {} strokes but has {}",
                o.rec.character,
                o.rec.line,
                o.expected,
                o.rec.strokes.len()
            ),
        ));
    }
    Ok(Some(o.rec))
}

/// At most 40 characters of a text, for messages.
fn short(s: &str) -> String {
    let mut t: String = s.chars().take(40).collect();
    if s.chars().count() > 40 {
        t.push_str("...");
    }
    t
}

/// The largest coordinate magnitude accepted, in units (100 m at UJI's 100 units/mm):
/// the characters are a few thousand units wide.
const MAX_UNITS: u64 = 10_000_000;

/// Parse `POINTS k # x1 y1 x2 y2 ...` into millimetres.
fn points(line: &str, units: f64) -> std::result::Result<Vec<Point>, String> {
    let rest = line.strip_prefix("POINTS").unwrap_or(line);
    let Some((count, coords)) = rest.split_once('#') else {
        return Err("POINTS line without `#`".into());
    };
    let k: usize = count
        .trim()
        .parse()
        .map_err(|_| format!("bad point count `{}`", count.trim()))?;
    // The declared count only sizes the buffer as far as the line can hold numbers (one
    // digit and a space each): `POINTS 4000000000` must not reserve 64 GB.
    let mut nums = Vec::with_capacity(k.saturating_mul(2).min(coords.len() / 2 + 1));
    for t in coords.split_whitespace() {
        let v: i64 = t
            .parse()
            .map_err(|_| format!("`{}` is not an integer coordinate", short(t)))?;
        if v.unsigned_abs() > MAX_UNITS {
            return Err(format!(
                "coordinate `{}` is beyond ±{MAX_UNITS} units: not a pen position",
                short(t)
            ));
        }
        nums.push(v as f64 / units);
    }
    if nums.len() % 2 != 0 {
        return Err(format!("odd number of coordinates ({})", nums.len()));
    }
    if nums.len() != k.saturating_mul(2) {
        return Err(format!(
            "POINTS declares {k} points but has {}",
            nums.len() / 2
        ));
    }
    if k == 0 {
        return Err("a stroke without points".into());
    }
    Ok(nums
        .chunks_exact(2)
        .map(|c| Point::new(c[0], c[1]))
        .collect())
}

/// Group records into one ink per writer, in order of first appearance. `source` names
/// the file in `Ink::source`.
pub fn to_inks(records: &[Record], source: &str) -> Vec<Ink> {
    let mut order: Vec<&str> = Vec::new();
    for r in records {
        if !order.contains(&r.writer.as_str()) {
            order.push(&r.writer);
        }
    }
    order
        .iter()
        .map(|w| {
            let mut ink = Ink::new();
            ink.writer = Some(w.to_string());
            ink.source = Some(format!("{SOURCE} {source}"));
            ink.license = Some(LICENSE.to_string());
            let mut text = String::new();
            let mut pos = 0;
            for r in records.iter().filter(|r| r.writer == *w) {
                if !text.is_empty() {
                    text.push(' ');
                    pos += 1;
                }
                let first = ink.strokes.len();
                for s in &r.strokes {
                    ink.strokes.push(Stroke::new(s.clone()));
                }
                let last = ink.strokes.len() - 1;
                let last_len = ink.strokes[last].points.len();
                ink.segments.push(Segment {
                    kind: SegmentKind::Char,
                    text: r.character.clone(),
                    index: pos,
                    ranges: vec![Range::new(
                        PointRef::new(first, 0),
                        PointRef::new(last, last_len - 1),
                    )],
                    word: None,
                });
                text.push_str(&r.character);
                pos += r.character.chars().count();
            }
            ink.text = Some(text);
            ink
        })
        .collect()
}

/// Read a UJI Pen Characters file: one ink per writer, or only `writer`'s (full id or
/// `W<nn>`). Returns the inks and the lenient-mode warnings.
pub fn read(path: &Path, writer: Option<&str>, lenient: bool) -> Result<(Vec<Ink>, Vec<String>)> {
    let text = crate::error::read_text(path)?;
    let (mut records, warnings) = parse(&text, path, lenient)?;
    if let Some(w) = writer {
        records.retain(|r| r.is_writer(w));
    }
    let name = path
        .file_name()
        .map_or_else(String::new, |f| f.to_string_lossy().into_owned());
    Ok((to_inks(&records, &name), warnings))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLE: &str = "//\r\n// UJI: 100 units per millimetre\r\n//\r\nWORD a trn_UJI_W01-01\r\n  NUMSTROKES 2\r\n  POINTS 2 # 100 200 300 400\r\n  POINTS 1 # -5 0\r\nWORD b tst_UPV_W20-02\n  NUMSTROKES 1\n  POINTS 1 # 152 304\n";

    #[test]
    fn records_units_and_crlf() {
        let (r, w) = parse(SAMPLE, Path::new("s.txt"), false).unwrap();
        assert!(w.is_empty());
        assert_eq!(r.len(), 2);
        assert_eq!(
            r[0].strokes,
            [
                vec![Point::new(1.0, 2.0), Point::new(3.0, 4.0)],
                vec![Point::new(-0.05, 0.0)]
            ]
        );
        assert_eq!(r[1].writer, "tst_UPV_W20");
        assert_eq!(r[1].strokes[0][0], Point::new(1.0, 2.0));
        assert!(r[1].is_writer("W20") && !r[1].is_writer("W2"));
        let inks = to_inks(&r, "s.txt");
        assert_eq!(inks.len(), 2);
        assert_eq!(
            inks[0].segments[0].ranges[0],
            Range::new(PointRef::new(0, 0), PointRef::new(1, 0))
        );
        assert!(inks[0].check().is_ok());
    }

    #[test]
    fn count_mismatches_are_errors() {
        let bad = SAMPLE.replace("POINTS 2 #", "POINTS 3 #");
        let e = parse(&bad, Path::new("s.txt"), false).unwrap_err();
        assert_eq!(e.to_string(), "s.txt:6: POINTS declares 3 points but has 2");
        let (r, w) = parse(&bad, Path::new("s.txt"), true).unwrap();
        assert_eq!(r.len(), 1);
        assert_eq!(w.len(), 1);
        let bad = SAMPLE.replace("NUMSTROKES 2", "NUMSTROKES 3");
        let e = parse(&bad, Path::new("s.txt"), false).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("s.txt:8: record `WORD a ...` of line 4 declares 3 strokes but has 2"),
            "{e}"
        );
    }

    #[test]
    fn detection() {
        assert!(looks_like(SAMPLE));
        assert!(!looks_like(".VERSION 1.0\n"));
        assert!(!looks_like("WORD a b\n"));
    }
}
