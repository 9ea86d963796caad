//! InkML (W3C Ink Markup Language, 2011), what pen tablets and note apps export: `<trace>`
//! elements of points whose channels a `<traceFormat>` declares, in units the channels or
//! an `<inkSource>`'s resolution give, grouped by `<traceGroup>`s that may carry an
//! `<annotation type="truth">` (the text they show).
//!
//! What becomes of it: every pen-down trace is a stroke (a trace of `type="penUp"` is hover
//! and dropped), in millimetres with y pointing down (a channel declared
//! `orientation="-ve"` is turned round); the `T` channel, when there is one, gives the time
//! stamps. A trace group whose truth is one character is a character segment over its
//! traces; one whose truth is a word is a word, and one whose truth holds spaces a line.
//! The document's own truth (an `<annotation type="truth">` directly under `<ink>`) is the
//! ink's text; without one, the text is the lines' (or words') truths in order.
//!
//! Read: point values separated by whitespace, points by commas, with the qualifiers `!`
//! (explicit), `'` (first difference) and `"` (second difference) of the specification;
//! `traceView`s that refer to whole traces (`traceDataRef`) or to a point range of one
//! (`from`/`to` as point numbers). Anything else is an error naming the file, the line and
//! the element.

use crate::error::{Error, Result};
use crate::geom::Point;
use crate::ink::{Ink, PointRef, Range, Segment, SegmentKind, Span, Stroke};
use std::collections::HashMap;
use std::path::Path;

/// The InkML namespace.
pub const NAMESPACE: &str = "http://www.w3.org/2003/InkML";

/// Whether a text looks like an InkML document (its start names the namespace or opens
/// an `<ink>` element).
pub fn looks_like(head: &str) -> bool {
    let t = head.trim_start_matches('\u{feff}').trim_start();
    t.starts_with('<')
        && (head.contains(NAMESPACE) || head.contains("<ink>") || head.contains("<ink "))
}

/// Read an InkML file.
pub fn read(path: &Path) -> Result<Ink> {
    let text = crate::error::read_text(path)?;
    parse(&text, path)
}

/// Parse an InkML document; `file` names it in errors.
pub fn parse(text: &str, file: &Path) -> Result<Ink> {
    let doc = roxmltree::Document::parse(text).map_err(|e| {
        Error::parse(
            file,
            e.pos().row as usize,
            format!("not well-formed XML: {e}"),
        )
    })?;
    let root = doc.root_element();
    if root.tag_name().name() != "ink" {
        return Err(Error::parse(
            file,
            line_of(&doc, root),
            format!(
                "the root element is <{}>, not <ink>",
                root.tag_name().name()
            ),
        ));
    }
    let mut r = Reader {
        doc: &doc,
        file,
        formats: HashMap::new(),
        first_format: None,
        traces: HashMap::new(),
        trace_nodes: HashMap::new(),
        ink: Ink::default(),
    };
    r.read_definitions(root)?;
    r.read_traces(root)?;
    let mut groups = Vec::new();
    r.collect_groups(root, &mut groups)?;
    let truth = child_truth(root);
    r.label(groups, truth)?;
    Ok(r.ink)
}

/// One channel of a trace format: its name, the factor to millimetres (for X and Y) or
/// milliseconds (for T), and whether it runs the other way from ours.
#[derive(Clone, Debug)]
struct Channel {
    name: String,
    scale: f64,
    flipped: bool,
}

/// The channels of a `<traceFormat>` in the order their values come.
#[derive(Clone, Debug)]
struct Format {
    channels: Vec<Channel>,
}

impl Format {
    /// The default format of the specification: X and Y, units unknown (taken as mm).
    fn default_xy() -> Format {
        Format {
            channels: ["X", "Y"]
                .into_iter()
                .map(|n| Channel {
                    name: n.into(),
                    scale: 1.0,
                    flipped: false,
                })
                .collect(),
        }
    }

    fn index(&self, name: &str) -> Option<usize> {
        self.channels.iter().position(|c| c.name == name)
    }
}

/// A group of traces with the truth it carries (`None` for a group without one).
struct Group {
    truth: Option<String>,
    /// (stroke, first point, last point) ranges.
    parts: Vec<(usize, usize, usize)>,
    line: usize,
}

struct Reader<'a, 'input> {
    doc: &'a roxmltree::Document<'input>,
    file: &'a Path,
    /// Trace formats and contexts by id (a context stands for its trace format).
    formats: HashMap<String, Format>,
    /// The first trace format of the document: the one traces without a context use.
    first_format: Option<Format>,
    /// Strokes by trace id, and by trace element.
    traces: HashMap<String, usize>,
    trace_nodes: HashMap<roxmltree::NodeId, usize>,
    ink: Ink,
}

fn is_inkml(n: &roxmltree::Node, name: &str) -> bool {
    n.is_element()
        && n.tag_name().name() == name
        && n.tag_name().namespace().is_none_or(|ns| ns == NAMESPACE)
}

fn line_of(doc: &roxmltree::Document, n: roxmltree::Node) -> usize {
    doc.text_pos_at(n.range().start).row as usize
}

/// The text of a node's `<annotation type="truth">` child, trimmed.
fn child_truth(n: roxmltree::Node) -> Option<String> {
    n.children()
        .find(|c| is_inkml(c, "annotation") && c.attribute("type") == Some("truth"))
        .map(|c| c.text().unwrap_or("").trim().to_string())
}

/// Millimetres per unit of a length unit of the specification (and the usual extras).
fn length_unit(units: &str) -> Option<f64> {
    Some(match units {
        "mm" => 1.0,
        "cm" => 10.0,
        "m" => 1000.0,
        "in" => 25.4,
        "pt" => 25.4 / 72.0,
        "pc" => 25.4 / 6.0,
        "px" => 25.4 / 96.0,
        "himetric" => 0.01,
        "um" | "µm" => 0.001,
        _ => return None,
    })
}

/// Milliseconds per unit of a time unit.
fn time_unit(units: &str) -> Option<f64> {
    Some(match units {
        "ms" => 1.0,
        "s" => 1000.0,
        "us" | "µs" => 0.001,
        _ => return None,
    })
}

impl Reader<'_, '_> {
    fn err(&self, n: roxmltree::Node, msg: impl Into<String>) -> Error {
        Error::parse(self.file, line_of(self.doc, n), msg.into())
    }

    /// Trace formats and contexts, wherever they are (in `<definitions>` or directly under
    /// `<ink>`), with the resolutions an `<inkSource>` gives its channels.
    fn read_definitions(&mut self, root: roxmltree::Node) -> Result<()> {
        if let Some(tf) = root.descendants().find(|n| is_inkml(n, "traceFormat")) {
            let resolutions = match tf.parent().filter(|p| is_inkml(p, "inkSource")) {
                Some(source) => self.resolutions(source)?,
                None => HashMap::new(),
            };
            self.first_format = Some(self.trace_format(tf, &resolutions)?);
        }
        for n in root.descendants().filter(|n| is_inkml(n, "inkSource")) {
            let resolutions = self.resolutions(n)?;
            if let Some(tf) = n.children().find(|c| is_inkml(c, "traceFormat")) {
                let f = self.trace_format(tf, &resolutions)?;
                if let Some(id) = xml_id(n) {
                    self.formats.insert(id.to_string(), f.clone());
                }
                if let Some(id) = xml_id(tf) {
                    self.formats.insert(id.to_string(), f);
                }
            }
        }
        for tf in root.descendants().filter(|n| is_inkml(n, "traceFormat")) {
            if tf.parent().is_some_and(|p| is_inkml(&p, "inkSource")) {
                continue;
            }
            let f = self.trace_format(tf, &HashMap::new())?;
            if let Some(id) = xml_id(tf) {
                self.formats.insert(id.to_string(), f);
            }
        }
        for c in root.descendants().filter(|n| is_inkml(n, "context")) {
            let Some(id) = xml_id(c) else { continue };
            let f = match (c.attribute("traceFormatRef"), c.attribute("inkSourceRef")) {
                (Some(r), _) | (None, Some(r)) => self.format_ref(c, r)?,
                (None, None) => match c.children().find(|k| is_inkml(k, "traceFormat")) {
                    Some(tf) => self.trace_format(tf, &HashMap::new())?,
                    None => continue,
                },
            };
            self.formats.insert(id.to_string(), f);
        }
        Ok(())
    }

    /// `name → mm per unit` from `<channelProperty name="resolution">` elements.
    fn resolutions(&self, source: roxmltree::Node) -> Result<HashMap<String, f64>> {
        let mut out = HashMap::new();
        for p in source
            .descendants()
            .filter(|n| is_inkml(n, "channelProperty"))
        {
            if p.attribute("name") != Some("resolution") {
                continue;
            }
            let (Some(ch), Some(v)) = (p.attribute("channel"), p.attribute("value")) else {
                return Err(self.err(p, "a resolution channelProperty needs channel and value"));
            };
            let value: f64 = v
                .trim()
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite() && *x > 0.0)
                .ok_or_else(|| {
                    self.err(
                        p,
                        format!("resolution value {v:?} is not a positive number"),
                    )
                })?;
            let units = p.attribute("units").unwrap_or("1/mm");
            let per = units
                .strip_prefix("1/")
                .and_then(length_unit)
                .ok_or_else(|| {
                    self.err(
                        p,
                        format!("resolution units {units:?}: expected 1/mm, 1/cm, 1/in, ..."),
                    )
                })?;
            // `value` units per `per` millimetres.
            out.insert(ch.to_string(), per / value);
        }
        Ok(out)
    }

    /// A `<traceFormat>`: its channels (regular and intermittent), with their scales.
    fn trace_format(
        &self,
        tf: roxmltree::Node,
        resolutions: &HashMap<String, f64>,
    ) -> Result<Format> {
        let mut channels = Vec::new();
        for c in tf.descendants().filter(|n| is_inkml(n, "channel")) {
            let Some(name) = c.attribute("name") else {
                return Err(self.err(c, "a <channel> without a name"));
            };
            let scale = match (name, c.attribute("units")) {
                ("T", Some(u)) => time_unit(u)
                    .ok_or_else(|| self.err(c, format!("channel T: unknown time units {u:?}")))?,
                ("T", None) => 1.0,
                (_, Some(u)) => match length_unit(u) {
                    Some(s) => s,
                    None if name != "X" && name != "Y" => 1.0,
                    None => {
                        return Err(self.err(
                            c,
                            format!("channel {name}: unknown length units {u:?} (mm, cm, in, pt, px, himetric, ...)"),
                        ));
                    }
                },
                (_, None) => resolutions.get(name).copied().unwrap_or(1.0),
            };
            channels.push(Channel {
                name: name.to_string(),
                scale,
                flipped: c.attribute("orientation") == Some("-ve"),
            });
        }
        if channels.is_empty() {
            return Err(self.err(tf, "a <traceFormat> without channels"));
        }
        Ok(Format { channels })
    }

    fn format_ref(&self, n: roxmltree::Node, r: &str) -> Result<Format> {
        self.formats
            .get(r.trim_start_matches('#'))
            .cloned()
            .ok_or_else(|| {
                self.err(
                    n,
                    format!(
                        "reference {r:?} to a trace format or context that is not defined before"
                    ),
                )
            })
    }

    /// The format a trace is written in: its context's, or the document's only (or
    /// default) one.
    fn format_of(&self, t: roxmltree::Node) -> Result<Format> {
        if let Some(r) = t.attribute("contextRef") {
            return self.format_ref(t, r);
        }
        let mut at = t.parent();
        while let Some(p) = at {
            if let Some(r) = p.attribute("contextRef") {
                return self.format_ref(p, r);
            }
            at = p.parent();
        }
        Ok(self.first_format.clone().unwrap_or_else(Format::default_xy))
    }

    /// Every pen-down `<trace>` in document order becomes a stroke.
    fn read_traces(&mut self, root: roxmltree::Node) -> Result<()> {
        for t in root.descendants().filter(|n| is_inkml(n, "trace")) {
            if t.attribute("type") == Some("penUp") {
                continue;
            }
            let format = self.format_of(t)?;
            let stroke = self.trace_points(t, &format)?;
            if stroke.points.is_empty() {
                continue;
            }
            let idx = self.ink.strokes.len();
            self.ink.strokes.push(stroke);
            self.trace_nodes.insert(t.id(), idx);
            if let Some(id) = xml_id(t) {
                self.traces.insert(id.to_string(), idx);
            }
        }
        if self.ink.strokes.is_empty() {
            return Err(Error::parse(
                self.file,
                0,
                "no pen-down <trace> with points",
            ));
        }
        Ok(())
    }

    /// The points of one trace: values by channel, with the difference qualifiers undone.
    fn trace_points(&self, t: roxmltree::Node, format: &Format) -> Result<Stroke> {
        let (Some(xi), Some(yi)) = (format.index("X"), format.index("Y")) else {
            return Err(self.err(t, "the trace format has no X and Y channels"));
        };
        let ti = format.index("T");
        let n = format.channels.len();
        let text = t.text().unwrap_or("");
        // Per channel: the last value, the last first difference, and the mode.
        let mut last = vec![0.0f64; n];
        let mut diff = vec![0.0f64; n];
        let mut mode = vec![Mode::Explicit; n];
        let mut points = Vec::new();
        let mut times = Vec::new();
        for (k, point) in text.split(',').enumerate() {
            if point.trim().is_empty() {
                continue;
            }
            let values = split_values(point);
            if values.len() > n {
                return Err(self.err(
                    t,
                    format!(
                        "point {} has {} values, the trace format {n} channels",
                        k + 1,
                        values.len()
                    ),
                ));
            }
            for (c, raw) in values.iter().enumerate() {
                let (m, number) = qualifier(raw);
                if let Some(m) = m {
                    mode[c] = m;
                }
                let v: f64 = match number {
                    "?" | "*" | "" => continue,
                    s => s.parse().map_err(|_| {
                        self.err(t, format!("point {}: {raw:?} is not a number", k + 1))
                    })?,
                };
                if !v.is_finite() {
                    return Err(self.err(t, format!("point {}: {raw:?} is not finite", k + 1)));
                }
                match mode[c] {
                    Mode::Explicit => {
                        diff[c] = v - last[c];
                        last[c] = v;
                    }
                    Mode::First => {
                        diff[c] = v;
                        last[c] += v;
                    }
                    Mode::Second => {
                        diff[c] += v;
                        last[c] += diff[c];
                    }
                }
            }
            let value = |c: usize| {
                let ch = &format.channels[c];
                let v = last[c] * ch.scale;
                if ch.flipped { -v } else { v }
            };
            let p = Point::new(value(xi), value(yi));
            if !(p.x.is_finite() && p.y.is_finite()) || p.x.abs() > 1e7 || p.y.abs() > 1e7 {
                return Err(self.err(
                    t,
                    format!("point {} lies off any page ({}, {} mm)", k + 1, p.x, p.y),
                ));
            }
            points.push(p);
            if let Some(ti) = ti {
                times.push(value(ti));
            }
        }
        let mut s = Stroke::new(points);
        if ti.is_some() && times.len() == s.points.len() {
            s.times = Some(times);
        }
        Ok(s)
    }

    /// The trace groups (and traces with a truth of their own), outermost first.
    fn collect_groups(&self, n: roxmltree::Node, out: &mut Vec<Group>) -> Result<()> {
        for c in n.children().filter(|c| c.is_element()) {
            if is_inkml(&c, "traceGroup") || is_inkml(&c, "traceView") && c.has_children() {
                let mut parts = Vec::new();
                self.parts_of(c, &mut parts)?;
                out.push(Group {
                    truth: child_truth(c),
                    parts,
                    line: line_of(self.doc, c),
                });
                self.collect_groups(c, out)?;
            } else if is_inkml(&c, "definitions") {
                continue;
            }
        }
        Ok(())
    }

    /// The stroke ranges under a group: its traces and the traces its views refer to.
    fn parts_of(&self, g: roxmltree::Node, out: &mut Vec<(usize, usize, usize)>) -> Result<()> {
        for c in g.descendants().filter(|c| c.is_element() && *c != g) {
            if is_inkml(&c, "trace") {
                if let Some(&s) = self.trace_nodes.get(&c.id()) {
                    out.push(self.whole(s));
                }
            } else if is_inkml(&c, "traceView")
                && let Some(r) = c.attribute("traceDataRef")
            {
                let Some(&s) = self.traces.get(r.trim_start_matches('#')) else {
                    return Err(
                        self.err(c, format!("traceDataRef {r:?} names no trace of this file"))
                    );
                };
                let (_, _, end) = self.whole(s);
                let point = |a: &str| -> Result<usize> {
                    a.trim()
                        .parse::<usize>()
                        .ok()
                        .filter(|&p| p <= end)
                        .ok_or_else(|| self.err(c, format!("traceView point {a:?}: expected a point number of the trace, 0 to {end}")))
                };
                let from = c.attribute("from").map(point).transpose()?.unwrap_or(0);
                let to = c.attribute("to").map(point).transpose()?.unwrap_or(end);
                if from > to {
                    return Err(self.err(c, format!("traceView from {from} after to {to}")));
                }
                out.push((s, from, to));
            }
        }
        Ok(())
    }

    fn whole(&self, s: usize) -> (usize, usize, usize) {
        (s, 0, self.ink.strokes[s].points.len().saturating_sub(1))
    }

    /// Segments, words and lines from the groups' truths, positioned in the text.
    fn label(&mut self, groups: Vec<Group>, truth: Option<String>) -> Result<()> {
        let text = truth.unwrap_or_else(|| {
            let lines: Vec<&str> = groups
                .iter()
                .filter_map(|g| g.truth.as_deref())
                .filter(|t| t.contains(' '))
                .collect();
            let words: Vec<&str> = groups
                .iter()
                .filter_map(|g| g.truth.as_deref())
                .filter(|t| t.chars().count() > 1)
                .collect();
            if !lines.is_empty() {
                lines.join("\n")
            } else if !words.is_empty() {
                words.join(" ")
            } else {
                // Isolated characters, one after another.
                groups
                    .iter()
                    .filter_map(|g| g.truth.as_deref())
                    .collect::<Vec<_>>()
                    .join(" ")
            }
        });
        let chars: Vec<char> = text.chars().collect();
        // Each kind of label is placed in the text from its own cursor, in document order.
        let (mut at_line, mut at_word, mut at_char) = (0, 0, 0);
        for g in &groups {
            let Some(t) = g.truth.as_deref().filter(|t| !t.is_empty()) else {
                continue;
            };
            if g.parts.is_empty() {
                return Err(Error::parse(
                    self.file,
                    g.line,
                    format!("trace group {t:?} holds no traces"),
                ));
            }
            let ranges: Vec<Range> = g
                .parts
                .iter()
                .map(|&(s, a, b)| Range::new(PointRef::new(s, a), PointRef::new(s, b)))
                .collect();
            let n = t.chars().count();
            if n == 1 {
                let index = find(&chars, t, &mut at_char).unwrap_or(at_char);
                self.ink.segments.push(Segment {
                    kind: SegmentKind::Char,
                    text: t.to_string(),
                    index,
                    ranges,
                    word: None,
                });
            } else {
                let spans = if t.contains(char::is_whitespace) {
                    &mut self.ink.lines
                } else {
                    &mut self.ink.words
                };
                let cursor = if t.contains(char::is_whitespace) {
                    &mut at_line
                } else {
                    &mut at_word
                };
                let index = find(&chars, t, cursor).unwrap_or(*cursor);
                spans.push(Span {
                    text: t.to_string(),
                    index,
                    ranges,
                    line: None,
                });
            }
        }
        self.link_chars_to_words();
        if !text.is_empty() {
            self.ink.text = Some(text);
        }
        Ok(())
    }

    /// A character segment whose position falls inside a word is that word's.
    fn link_chars_to_words(&mut self) {
        for seg in &mut self.ink.segments {
            seg.word =
                self.ink.words.iter().position(|w| {
                    seg.index >= w.index && seg.index < w.index + w.text.chars().count()
                });
        }
        for w in &mut self.ink.words {
            w.line = self
                .ink
                .lines
                .iter()
                .position(|l| w.index >= l.index && w.index < l.index + l.text.chars().count());
        }
    }
}

/// How a value of a trace is written (InkML §3.2.1).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Mode {
    Explicit,
    First,
    Second,
}

/// A value's qualifier, if it has one, and the number after it.
fn qualifier(raw: &str) -> (Option<Mode>, &str) {
    match raw.as_bytes().first() {
        Some(b'!') => (Some(Mode::Explicit), &raw[1..]),
        Some(b'\'') => (Some(Mode::First), &raw[1..]),
        Some(b'"') => (Some(Mode::Second), &raw[1..]),
        _ => (None, raw),
    }
}

/// The values of one point: separated by whitespace, or run together where a qualifier or
/// a sign starts the next (`'1'-2`).
fn split_values(point: &str) -> Vec<&str> {
    let mut out = Vec::new();
    for word in point.split_whitespace() {
        let mut start = 0;
        let b = word.as_bytes();
        for i in 1..b.len() {
            let starts_value = matches!(b[i], b'!' | b'\'' | b'"')
                || (b[i] == b'-' && !matches!(b[i - 1], b'e' | b'E' | b'!' | b'\'' | b'"'));
            if starts_value {
                out.push(&word[start..i]);
                start = i;
            }
        }
        out.push(&word[start..]);
    }
    out
}

fn xml_id<'a>(n: roxmltree::Node<'a, '_>) -> Option<&'a str> {
    n.attribute(("http://www.w3.org/XML/1998/namespace", "id"))
        .or_else(|| n.attribute("id"))
}

/// The position of `t` in `chars` at or after `cursor`, moving the cursor past it.
fn find(chars: &[char], t: &str, cursor: &mut usize) -> Option<usize> {
    let needle: Vec<char> = t.chars().collect();
    let hit = (*cursor..=chars.len().saturating_sub(needle.len()))
        .find(|&i| chars.get(i..i + needle.len()) == Some(&needle[..]))?;
    *cursor = hit + needle.len();
    Some(hit)
}
