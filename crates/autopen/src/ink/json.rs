//! The native ink format, `autopen-ink` version 1 (documented in `docs/ink-format.md`).
//!
//! This is what `autopen write -o out.json` emits and what other programs read, so its field
//! names are a public interface: `format`, `version`, `units`, `strokes[].points`,
//! `segments[].{kind,text,index,ranges}` keep their names and meaning.

use super::{Ink, Stroke};
use crate::decimal::{FIXED_MAX, format_fixed};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `format` field of an ink file.
pub const FORMAT: &str = "autopen-ink";
/// The version this build reads and writes.
pub const VERSION: u32 = 1;

#[derive(Deserialize)]
struct Header {
    format: Option<String>,
    version: Option<u32>,
    units: Option<String>,
}

/// Decimal places of written coordinates and time stamps: 0.001 mm (one micrometre) is
/// far below anything a pen, a plotter (steps of 5 to 12 µm, repeatability of tens) or a
/// tablet (0.01 to 0.1 mm) can show, and below the 0.01 mm resolution of autopen's SVG and
/// G-code; one ms / 1000 is likewise far below any tablet's sampling interval. Full double
/// precision took 17 digits a number and tripled the file for nothing a reader can use.
pub const DECIMALS: u32 = 3;

/// Serialize an ink compactly: the header and metadata on the first line, then one line
/// per stroke (`{"points":[[x,y],...],"t":[...]}`, numbers to [`DECIMALS`] places, written
/// by [`crate::decimal`]), then one line per segment, word and line span. No indentation:
/// an A5 page is a few hundred kilobytes instead of 3 MB, yet a diff still shows which
/// stroke changed. Writing the same ink twice, or reading and rewriting it, gives the
/// same text.
pub fn to_string(ink: &Ink) -> String {
    let mut out = String::with_capacity(256 + 16 * ink.point_count() + 64 * ink.segments.len());
    out.push_str("{\"format\":\"");
    out.push_str(FORMAT);
    out.push_str("\",\"version\":");
    out.push_str(itoa::Buffer::new().format(VERSION));
    out.push_str(",\"units\":\"mm\"");
    push_field(&mut out, "writer", ink.writer.as_ref());
    push_field(&mut out, "hand", ink.hand.as_ref());
    push_field(&mut out, "source", ink.source.as_ref());
    push_field(&mut out, "license", ink.license.as_ref());
    push_field(&mut out, "page", ink.page.as_ref());
    push_field(&mut out, "text", ink.text.as_ref());
    out.push_str(",\n\"strokes\":[");
    for (i, stroke) in ink.strokes.iter().enumerate() {
        out.push_str(if i == 0 { "\n" } else { ",\n" });
        push_stroke(&mut out, stroke);
    }
    out.push_str("\n]");
    // `segments` is always written (as before); the spans only when there are any.
    push_list(&mut out, "segments", &ink.segments);
    if !ink.words.is_empty() {
        push_list(&mut out, "words", &ink.words);
    }
    if !ink.lines.is_empty() {
        push_list(&mut out, "lines", &ink.lines);
    }
    out.push_str("}\n");
    out
}

/// Append `,"key":value` when the value is present (serde's compact JSON of it).
fn push_field<T: Serialize>(out: &mut String, key: &str, value: Option<&T>) {
    if let Some(v) = value {
        out.push_str(",\"");
        out.push_str(key);
        out.push_str("\":");
        push_json(out, &mut Vec::new(), v);
    }
}

/// Append the compact JSON of a plain value (strings, numbers, small structs; serializing
/// them cannot fail), serialized through `scratch`: a page has thousands of segments, and a
/// `String` allocated for each one cost a tenth of the encoding time.
fn push_json<T: Serialize>(out: &mut String, scratch: &mut Vec<u8>, value: &T) {
    scratch.clear();
    match serde_json::to_writer(&mut *scratch, value)
        .ok()
        .and_then(|()| std::str::from_utf8(scratch).ok())
    {
        Some(text) => out.push_str(text),
        None => out.push_str("null"),
    }
}

/// Append `,\n"key":[` and one element a line.
fn push_list<T: Serialize>(out: &mut String, key: &str, items: &[T]) {
    out.push_str(",\n\"");
    out.push_str(key);
    out.push_str("\":[");
    let mut scratch = Vec::with_capacity(256);
    for (i, item) in items.iter().enumerate() {
        out.push_str(if i == 0 { "\n" } else { ",\n" });
        push_json(out, &mut scratch, item);
    }
    out.push_str(if items.is_empty() { "]" } else { "\n]" });
}

/// Append one stroke: its points as `[x,y]` pairs and its time stamps, if any. Each point
/// is assembled on the stack and appended in one piece (the strokes are nine tenths of a
/// page's bytes).
fn push_stroke(out: &mut String, stroke: &Stroke) {
    out.push_str("{\"points\":[");
    let (mut x, mut y) = ([0u8; FIXED_MAX], [0u8; FIXED_MAX]);
    let mut point = String::with_capacity(2 * FIXED_MAX + 4);
    for (i, p) in stroke.points.iter().enumerate() {
        point.clear();
        point.push_str(if i > 0 { ",[" } else { "[" });
        point.push_str(number(p.x, &mut x));
        point.push(',');
        point.push_str(number(p.y, &mut y));
        point.push(']');
        out.push_str(&point);
    }
    out.push(']');
    if let Some(times) = &stroke.times {
        out.push_str(",\"t\":[");
        for (i, &t) in times.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            out.push_str(number(t, &mut x));
        }
        out.push(']');
    }
    out.push('}');
}

/// The text of `v` rounded to [`DECIMALS`] places, built in `buf` (a checked ink's numbers
/// are finite; anything else is written as JSON's `null` so that the file still parses and
/// the reader names it).
fn number(v: f64, buf: &mut [u8; FIXED_MAX]) -> &str {
    let scaled = (v * 10f64.powi(DECIMALS as i32)).round();
    if scaled.is_finite() && scaled.abs() < 9e15 {
        format_fixed(scaled as i64, DECIMALS, buf)
    } else {
        "null"
    }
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
    fn writes_one_point_per_element_to_a_micrometre_and_rewrites_identically() {
        let mut ink = sample();
        ink.strokes[0].points[0] = Point::new(0.123_456_789, -2.000_4);
        ink.strokes[0].times = Some(vec![0.000_4, 10.5, 1e6 / 3.0]);
        let text = to_string(&ink);
        assert!(
            text.contains("{\"points\":[[0.123,-2],[1,2],[1.5,1]],\"t\":[0,10.5,333333.333]}"),
            "{text}"
        );
        assert!(!text.contains("  "), "no indentation: {text}");
        let back = from_str(&text, Path::new("t.json")).unwrap();
        assert!((back.strokes[0].points[0].x - 0.123).abs() < 1e-12);
        assert_eq!(to_string(&back), text);
    }

    #[test]
    fn reads_old_pretty_files_at_full_precision() {
        let old = "{\n  \"format\": \"autopen-ink\",\n  \"version\": 1,\n  \"units\": \"mm\",\n  \"strokes\": [\n    {\n      \"points\": [\n        [\n          0.123456789012345,\n          2.0\n        ]\n      ]\n    }\n  ],\n  \"segments\": []\n}";
        let ink = from_str(old, Path::new("old.json")).unwrap();
        assert_eq!(ink.strokes[0].points[0], Point::new(0.123456789012345, 2.0));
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
