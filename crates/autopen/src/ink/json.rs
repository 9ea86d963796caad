//! The native ink format, `autopen-ink` version 1 (documented in `docs/ink-format.md`).
//!
//! This is what `autopen write -o out.json` emits and what other programs read, so its field
//! names are a public interface: `format`, `version`, `units`, `strokes[].points`,
//! `segments[].{kind,text,index,ranges}` keep their names and meaning.

use super::Ink;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `format` field of an ink file.
pub const FORMAT: &str = "autopen-ink";
/// The version this build reads and writes.
pub const VERSION: u32 = 1;

#[derive(Serialize)]
struct InkFileOut<'a> {
    format: &'static str,
    version: u32,
    units: &'static str,
    #[serde(flatten)]
    ink: &'a Ink,
}

#[derive(Deserialize)]
struct Header {
    format: Option<String>,
    version: Option<u32>,
    units: Option<String>,
}

/// Serialize an ink as pretty-printed JSON.
pub fn to_string(ink: &Ink) -> String {
    let out = InkFileOut {
        format: FORMAT,
        version: VERSION,
        units: "mm",
        ink,
    };
    // Serializing plain data structures into a String cannot fail.
    serde_json::to_string_pretty(&out).unwrap_or_default()
}

/// Parse an ink file's text; `file` names it in errors.
pub fn from_str(text: &str, file: &Path) -> Result<Ink> {
    let json_err = |e: serde_json::Error| Error::parse(file, e.line(), e.to_string());
    let header: Header = serde_json::from_str(text).map_err(json_err)?;
    match header.format.as_deref() {
        Some(FORMAT) => {}
        Some(other) => {
            return Err(Error::parse(
                file,
                0,
                format!("format is \"{other}\", expected \"{FORMAT}\""),
            ));
        }
        None => {
            return Err(Error::parse(
                file,
                0,
                format!("no \"format\": \"{FORMAT}\" field"),
            ));
        }
    }
    match header.version {
        Some(VERSION) => {}
        Some(v) => {
            return Err(Error::parse(
                file,
                0,
                format!("version {v} is not supported (this autopen reads version {VERSION})"),
            ));
        }
        None => return Err(Error::parse(file, 0, "no \"version\" field")),
    }
    if let Some(u) = header.units.as_deref()
        && u != "mm"
    {
        return Err(Error::parse(
            file,
            0,
            format!("units are \"{u}\", expected \"mm\""),
        ));
    }
    // `Ink` ignores the header fields; parsing it directly (not through a flattened wrapper)
    // keeps serde_json's line numbers exact.
    let ink: Ink = serde_json::from_str(text).map_err(json_err)?;
    ink.check().map_err(|m| Error::parse(file, 0, m))?;
    Ok(ink)
}

/// Read an ink file.
pub fn read(path: &Path) -> Result<Ink> {
    let text = crate::error::read_text(path)?;
    from_str(&text, path)
}

/// Write an ink file.
pub fn write(ink: &Ink, path: &Path) -> Result<()> {
    crate::error::write_file(path, to_string(ink))
}

/// True when the text looks like an ink file (used for format detection).
pub fn looks_like(text: &str) -> bool {
    let head: String = text.chars().take(4096).collect();
    head.trim_start().starts_with('{') && head.contains(FORMAT)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Point;
    use crate::ink::{Hand, Page, PointRef, Range, Segment, SegmentKind, Span, Stroke};

    fn sample() -> Ink {
        let mut ink = Ink::new();
        ink.writer = Some("w1".into());
        ink.hand = Some(Hand::Cursive);
        ink.page = Some(Page {
            width: 148.0,
            height: 210.0,
        });
        ink.text = Some("hi".into());
        ink.strokes.push(Stroke {
            points: vec![
                Point::new(0.5, 1.25),
                Point::new(1.0, 2.0),
                Point::new(1.5, 1.0),
            ],
            times: Some(vec![0.0, 10.0, 20.0]),
        });
        ink.strokes.push(Stroke::new(vec![Point::new(1.5, 0.2)]));
        ink.segments.push(Segment {
            kind: SegmentKind::Char,
            text: "h".into(),
            index: 0,
            ranges: vec![Range::new(PointRef::new(0, 0), PointRef::new(0, 1))],
            word: Some(0),
        });
        ink.segments.push(Segment {
            kind: SegmentKind::Char,
            text: "i".into(),
            index: 1,
            ranges: vec![
                Range::new(PointRef::new(0, 2), PointRef::new(0, 2)),
                Range::new(PointRef::new(1, 0), PointRef::new(1, 0)),
            ],
            word: Some(0),
        });
        ink.words.push(Span {
            text: "hi".into(),
            index: 0,
            ranges: vec![Range::new(PointRef::new(0, 0), PointRef::new(1, 0))],
            line: None,
        });
        ink
    }

    #[test]
    fn round_trips_exactly() {
        let ink = sample();
        let text = to_string(&ink);
        let back = from_str(&text, Path::new("t.json")).unwrap();
        assert_eq!(back, ink);
        assert_eq!(to_string(&back), text);
    }

    #[test]
    fn keeps_the_public_field_names() {
        let v: serde_json::Value = serde_json::from_str(&to_string(&sample())).unwrap();
        assert_eq!(v["format"], "autopen-ink");
        assert_eq!(v["version"], 1);
        assert_eq!(v["units"], "mm");
        assert_eq!(v["strokes"][0]["points"][0], serde_json::json!([0.5, 1.25]));
        assert_eq!(v["segments"][1]["kind"], "char");
        assert_eq!(v["segments"][1]["index"], 1);
        assert_eq!(
            v["segments"][1]["ranges"][1],
            serde_json::json!([[1, 0], [1, 0]])
        );
    }

    #[test]
    fn errors_name_file_and_line() {
        let bad = "{\n \"format\": \"autopen-ink\",\n \"version\": 1,\n \"strokes\": [ {\"points\": [[1, 2], [3]]} ]\n}";
        let e = from_str(bad, Path::new("bad.json"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("bad.json:4:"), "{e}");
        let e = from_str("", Path::new("empty.json"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("empty.json:1:"), "{e}");
        let e = from_str(
            "{\"format\": \"autopen-ink\", \"version\": 2, \"strokes\": []}",
            Path::new("v.json"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("version 2"), "{e}");
        let dangling = "{\"format\": \"autopen-ink\", \"version\": 1, \"strokes\": [], \"segments\": [{\"kind\": \"char\", \"text\": \"a\", \"index\": 0, \"ranges\": [[[0,0],[0,1]]]}]}";
        let e = from_str(dangling, Path::new("d.json"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("segments[0]"), "{e}");
    }
}
