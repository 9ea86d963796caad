//! InkML input (issue 18, item 3): fixtures written from the W3C specification, malformed
//! files, and real tablet ink of the shared data converted to InkML and read back.

use autopen::ink::read::{ReadOptions, read_paths};
use autopen::ink::{Ink, SegmentKind, inkml};
use std::fmt::Write;
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/inkml")
        .join(name)
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

#[test]
fn a_labelled_line_gives_strokes_times_letters_words_and_its_line() {
    let ink = inkml::read(&fixture("line.inkml")).unwrap();
    // The pen-up trace (hover) is not ink.
    assert_eq!(ink.strokes.len(), 5);
    assert_eq!(ink.text.as_deref(), Some("hi yo"));
    let h = &ink.strokes[0];
    assert!(close(h.points[1].x, 10.0) && close(h.points[1].y, 24.0));
    assert_eq!(h.times.as_deref(), Some(&[0.0, 10.0, 20.0, 30.0, 40.0][..]));
    let chars: Vec<(&str, usize, usize, Option<usize>)> = ink
        .segments
        .iter()
        .filter(|s| s.kind == SegmentKind::Char)
        .map(|s| (s.text.as_str(), s.index, s.ranges.len(), s.word))
        .collect();
    assert_eq!(
        chars,
        vec![
            ("h", 0, 1, Some(0)),
            ("i", 1, 2, Some(0)),
            ("y", 3, 1, Some(1)),
            ("o", 4, 1, Some(1))
        ]
    );
    let words: Vec<(&str, usize, Option<usize>)> = ink
        .words
        .iter()
        .map(|w| (w.text.as_str(), w.index, w.line))
        .collect();
    assert_eq!(words, vec![("hi", 0, Some(0)), ("yo", 3, Some(0))]);
    assert_eq!(ink.lines.len(), 1);
    assert_eq!(ink.lines[0].text, "hi yo");
    // The i's dot is its second range, the third trace.
    let i = &ink.segments[1];
    assert_eq!((i.ranges[1].from.stroke, i.ranges[1].to.stroke), (2, 2));
}

#[test]
fn device_units_differences_and_an_upward_y_axis_are_undone() {
    let ink = inkml::read(&fixture("tablet.inkml")).unwrap();
    assert_eq!(ink.strokes.len(), 3);
    let pts = |s: usize| -> Vec<(f64, f64)> {
        ink.strokes[s]
            .points
            .iter()
            .map(|p| ((p.x * 1e6).round() / 1e6, (p.y * 1e6).round() / 1e6))
            .collect()
    };
    // 1000 units per cm: 0.01 mm; y counted upwards becomes page y downwards.
    assert_eq!(
        pts(0),
        vec![(10.0, 20.0), (10.0, 19.0), (10.0, 18.0), (10.0, 17.0)]
    );
    assert_eq!(pts(1), vec![(30.0, 20.0), (31.0, 19.0), (32.0, 18.0)]);
    assert_eq!(pts(2), vec![(32.0, 20.0), (30.0, 18.0)]);
    let chars: Vec<(&str, usize)> = ink
        .segments
        .iter()
        .map(|s| (s.text.as_str(), s.ranges.len()))
        .collect();
    assert_eq!(chars, vec![("l", 1), ("x", 2)]);
    assert_eq!(ink.text.as_deref(), Some("l x"));
    assert_eq!(ink.segments[1].index, 2);
}

#[test]
fn malformed_inkml_is_refused_with_its_line() {
    for (name, line, what) in [
        ("bad-number.inkml", 3, "not a number"),
        ("bad-ref.inkml", 5, "names no trace"),
        ("truncated.inkml", 0, "not well-formed XML"),
    ] {
        let err = inkml::read(&fixture(name)).unwrap_err().to_string();
        assert!(err.contains(name) && err.contains(what), "{name}: {err}");
        if line > 0 {
            assert!(err.contains(&format!(":{line}:")), "{name}: {err}");
        }
    }
    // Through the general reader, the format is recognised from the content.
    let err = read_paths(&[fixture("bad-number.inkml")], &ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("not a number"), "{err}");
}

/// Write an ink as InkML the way a tablet app would: one trace per stroke (x, y in
/// 1/100 mm device units with the resolution declared, time in ms), each character a
/// trace group of trace views over its point ranges, words and lines around them.
fn to_inkml(ink: &Ink) -> String {
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\"?>\n<ink xmlns=\"http://www.w3.org/2003/InkML\">\n");
    if let Some(t) = &ink.text {
        let _ = writeln!(s, "<annotation type=\"truth\">{}</annotation>", escape(t));
    }
    s.push_str(
        "<inkSource xml:id=\"src\"><traceFormat><channel name=\"X\" type=\"integer\"/><channel name=\"Y\" type=\"integer\"/><channel name=\"T\" type=\"decimal\" units=\"ms\"/></traceFormat>\
         <channelProperties><channelProperty channel=\"X\" name=\"resolution\" value=\"100\" units=\"1/mm\"/><channelProperty channel=\"Y\" name=\"resolution\" value=\"100\" units=\"1/mm\"/></channelProperties></inkSource>\n",
    );
    for (k, st) in ink.strokes.iter().enumerate() {
        let _ = write!(s, "<trace xml:id=\"t{k}\">");
        let mut prev = (0i64, 0i64);
        for (i, p) in st.points.iter().enumerate() {
            let q = ((p.x * 100.0).round() as i64, (p.y * 100.0).round() as i64);
            let t = st.times.as_ref().map_or(i as f64, |t| t[i]);
            if i == 0 {
                let _ = write!(s, "{} {} {t}", q.0, q.1);
            } else {
                // First differences, as compact exports write them.
                let _ = write!(s, ", '{} '{} !{t}", q.0 - prev.0, q.1 - prev.1);
            }
            prev = q;
        }
        s.push_str("</trace>\n");
    }
    for seg in ink.segments.iter().filter(|g| g.kind == SegmentKind::Char) {
        let _ = write!(
            s,
            "<traceGroup><annotation type=\"truth\">{}</annotation>",
            escape(&seg.text)
        );
        for r in &seg.ranges {
            for st in r.from.stroke..=r.to.stroke {
                let from = if st == r.from.stroke { r.from.point } else { 0 };
                let to = if st == r.to.stroke {
                    r.to.point
                } else {
                    ink.strokes[st].points.len() - 1
                };
                let _ = write!(
                    s,
                    "<traceView traceDataRef=\"#t{st}\" from=\"{from}\" to=\"{to}\"/>"
                );
            }
        }
        s.push_str("</traceGroup>\n");
    }
    s.push_str("</ink>\n");
    s
}

/// A stroke and a point range of it.
type Piece = (usize, usize, usize);

fn escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[test]
fn shared_tablet_ink_converted_to_inkml_reads_back_and_trains() {
    let Some(data) = autopen_eval::data::for_test("shared_tablet_ink_converted_to_inkml") else {
        return;
    };
    let loaded = read_paths(
        &[data.join("unipen/data")],
        &ReadOptions {
            writer: Some("ktum".into()),
            ..ReadOptions::default()
        },
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut files = Vec::new();
    for (k, ink) in loaded.inks.iter().enumerate() {
        let f = dir.path().join(format!("ktum-{k}.inkml"));
        std::fs::write(&f, to_inkml(ink)).unwrap();
        files.push(f);
    }
    let back = read_paths(&files, &ReadOptions::default()).unwrap();
    assert_eq!(back.inks.len(), loaded.inks.len());
    let (mut points, mut chars) = (0, 0);
    for (a, b) in loaded.inks.iter().zip(&back.inks) {
        assert_eq!(a.strokes.len(), b.strokes.len());
        for (sa, sb) in a.strokes.iter().zip(&b.strokes) {
            assert_eq!(sa.points.len(), sb.points.len());
            for (p, q) in sa.points.iter().zip(&sb.points) {
                // 1/100 mm device units.
                assert!(p.dist(*q) <= 0.0071, "{p:?} {q:?}");
                points += 1;
            }
        }
        // Each character over the same points (a UNIPEN range may run over several
        // strokes, where the InkML has one view per trace).
        let labels = |i: &Ink| -> Vec<(String, Vec<Piece>)> {
            i.segments
                .iter()
                .filter(|s| s.kind == SegmentKind::Char)
                .map(|s| {
                    let mut pieces = Vec::new();
                    for r in &s.ranges {
                        for st in r.from.stroke..=r.to.stroke {
                            let from = if st == r.from.stroke { r.from.point } else { 0 };
                            let to = if st == r.to.stroke {
                                r.to.point
                            } else {
                                i.strokes[st].points.len() - 1
                            };
                            pieces.push((st, from, to));
                        }
                    }
                    (s.text.clone(), pieces)
                })
                .collect()
        };
        assert_eq!(labels(a), labels(b));
        chars += labels(b).len();
    }
    assert!(
        points > 10_000 && chars > 300,
        "{points} points, {chars} chars"
    );
    // And a style learns from it as from the UNIPEN files.
    let style = autopen::style::train::train(&back.inks, &Default::default()).unwrap();
    for c in 'a'..='z' {
        assert!(style.has(c), "no '{c}' learned from the InkML");
    }
}
