//! Splitting one UNIPEN file into keyword entries and point components.
//!
//! A file is a sequence of keyword entries: a line starting with `.` names the keyword, its
//! arguments are the rest of the line plus every following line up to the next keyword.
//! `.PEN_DOWN` / `.PEN_UP` entries hold point lines instead, kept here as raw numbers
//! because their meaning (which field is X, Y, T) depends on the `.COORD` declaration of
//! the stream the file is included into. Lexing is independent of that stream, so a file
//! included by many category files is lexed once and shared.

use crate::error::{Error, Result};
use std::path::Path;

/// One entry of a UNIPEN file.
#[derive(Debug, Clone)]
pub(crate) enum Entry {
    /// A keyword the reader interprets, with its arguments (free-text keywords such as
    /// `.COMMENT`, lexicons and alphabets are not kept).
    Keyword {
        /// The keyword without its dot, e.g. `SEGMENT` (one of the interpreted names).
        name: &'static str,
        /// The arguments, continuation lines joined with a space.
        args: String,
        /// 1-based line of the keyword.
        line: u32,
    },
    /// A `.PEN_DOWN` or `.PEN_UP` component.
    Component(Component),
}

/// One component: a run of point lines in [`Lexed::rows`].
#[derive(Debug, Clone, Default)]
pub(crate) struct Component {
    /// `.PEN_DOWN` (true) or `.PEN_UP` (false, hover points).
    pub down: bool,
    /// 1-based line of the `.PEN_DOWN` / `.PEN_UP` keyword.
    pub line: u32,
    /// Its rows: `Lexed::rows[first..end]`.
    pub first: u32,
    /// End of its rows (exclusive).
    pub end: u32,
    /// The fewest numbers on any of its point lines.
    pub min_fields: u32,
    /// True when the component is a kai placeholder: a single unindented `0 0` point.
    pub placeholder: bool,
}

impl Component {
    /// Number of point lines.
    pub fn len(&self) -> usize {
        (self.end - self.first) as usize
    }
}

/// One point line.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Row {
    /// 1-based line number.
    pub line: u32,
    /// Offset of its first number in [`Lexed::values`].
    pub start: u32,
    /// How many numbers it has.
    pub len: u32,
}

/// A lexed file: its entries and the warnings produced in lenient mode.
#[derive(Debug, Clone, Default)]
pub(crate) struct Lexed {
    /// The entries in file order.
    pub entries: Vec<Entry>,
    /// Every point line of the file.
    pub rows: Vec<Row>,
    /// The numbers of all point lines, row after row.
    pub values: Vec<f64>,
    /// `file:line: message` for every bad line skipped (lenient mode only).
    pub warnings: Vec<String>,
}

impl Lexed {
    /// The numbers of row `r` (an index into `rows`).
    pub fn row(&self, r: usize) -> &[f64] {
        let row = self.rows[r];
        &self.values[row.start as usize..(row.start + row.len) as usize]
    }
}

/// Keywords whose arguments the reader interprets; every other keyword only ends the entry
/// before it.
const INTERPRETED: &[&str] = &[
    "INCLUDE",
    "SEGMENT",
    "COORD",
    "X_POINTS_PER_INCH",
    "Y_POINTS_PER_INCH",
    "X_POINTS_PER_MM",
    "Y_POINTS_PER_MM",
    "X_DIM",
    "Y_DIM",
    "WRITER_ID",
    "STYLE",
    "START_SET",
    "DT",
];

/// The largest magnitude a point number may have, in device units. Tablets record a few
/// thousand units per page; anything beyond this (`1e308`) is corruption, and would turn
/// into infinities in the geometry downstream.
pub(crate) const MAX_RAW: f64 = 1e7;

/// Parse a decimal number quickly (the common case is a small integer), falling back to the
/// standard float parser for anything else.
#[inline]
fn number(tok: &[u8]) -> Option<f64> {
    let (neg, digits) = match tok.first() {
        Some(b'-') => (true, &tok[1..]),
        Some(b'+') => (false, &tok[1..]),
        _ => (false, tok),
    };
    if !digits.is_empty() && digits.len() <= 15 && digits.iter().all(u8::is_ascii_digit) {
        let v = digits
            .iter()
            .fold(0i64, |acc, d| acc * 10 + i64::from(d - b'0'));
        let v = v as f64;
        return Some(if neg { -v } else { v }).filter(|v| v.abs() <= MAX_RAW);
    }
    std::str::from_utf8(tok)
        .ok()?
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite() && v.abs() <= MAX_RAW)
}

#[inline]
fn is_space(b: &u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r' | b'\x0c' | b'\x0b')
}

/// Lex the text of one UNIPEN file; `file` names it in errors and warnings.
pub(crate) fn lex(text: &str, file: &Path, lenient: bool) -> Result<Lexed> {
    let mut lx = Lexer {
        out: Lexed::default(),
        cur: Cur::None,
        file,
        lenient,
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    for (i, raw) in text.split('\n').enumerate() {
        let lineno = i + 1;
        let line = raw.strip_suffix('\r').unwrap_or(raw);
        match line.strip_prefix('.') {
            Some(rest) => lx.keyword(lineno, line, rest)?,
            None => lx.content(lineno, line)?,
        }
    }
    let mut out = lx.out;
    for e in &mut out.entries {
        if let Entry::Component(c) = e
            && c.min_fields == u32::MAX
        {
            c.min_fields = 0;
        }
    }
    Ok(out)
}

/// What the current non-keyword line belongs to.
enum Cur {
    /// Nothing yet (before the first keyword).
    None,
    /// The arguments of the interpreted keyword entry `k`, continued.
    Keep(usize),
    /// A keyword autopen does not interpret, or a bad line: ignored.
    Skip,
    /// The points of the pen component entry `k`.
    Points(usize),
}

/// The state of lexing one file.
struct Lexer<'f> {
    out: Lexed,
    cur: Cur,
    file: &'f Path,
    lenient: bool,
}

impl Lexer<'_> {
    /// Report a bad line: a warning when lenient, else the error.
    fn bad(&mut self, line: usize, msg: String) -> Result<()> {
        if self.lenient {
            self.out
                .warnings
                .push(format!("{}:{line}: {msg} (skipped)", self.file.display()));
            Ok(())
        } else {
            Err(Error::parse(self.file, line, msg))
        }
    }

    /// A keyword line `.NAME args` (`rest` is the line after the dot).
    fn keyword(&mut self, lineno: usize, line: &str, rest: &str) -> Result<()> {
        let (name, args) = match rest.find([' ', '\t']) {
            Some(p) => (&rest[..p], rest[p..].trim()),
            None => (rest, ""),
        };
        if name.is_empty() || !name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_') {
            self.cur = Cur::Skip;
            return self.bad(
                lineno,
                format!("`{}` is not a UNIPEN keyword", truncate(line)),
            );
        }
        match name {
            "PEN_DOWN" | "PEN_UP" => {
                let n = self.out.rows.len() as u32;
                self.out.entries.push(Entry::Component(Component {
                    down: name == "PEN_DOWN",
                    line: lineno as u32,
                    first: n,
                    end: n,
                    min_fields: u32::MAX,
                    placeholder: false,
                }));
                let k = self.out.entries.len() - 1;
                self.cur = Cur::Points(k);
                if !args.is_empty()
                    && let Err(m) = add_points(&mut self.out, k, args.as_bytes(), lineno, true)
                {
                    self.bad(lineno, m)?;
                }
            }
            _ if let Some(&known) = INTERPRETED.iter().find(|k| **k == name) => {
                self.out.entries.push(Entry::Keyword {
                    name: known,
                    args: args.to_string(),
                    line: lineno as u32,
                });
                self.cur = Cur::Keep(self.out.entries.len() - 1);
            }
            _ => self.cur = Cur::Skip,
        }
        Ok(())
    }

    /// A line that is not a keyword: points, a continued argument, or an error.
    fn content(&mut self, lineno: usize, line: &str) -> Result<()> {
        let bytes = line.as_bytes();
        match self.cur {
            Cur::Skip => {}
            Cur::Points(k) => {
                if bytes.iter().all(is_space) {
                    return Ok(());
                }
                let indented = bytes.first().is_some_and(is_space);
                if let Err(m) = add_points(&mut self.out, k, bytes, lineno, indented) {
                    self.bad(lineno, m)?;
                }
            }
            Cur::Keep(k) => {
                let content = line.trim();
                if let (false, Some(Entry::Keyword { args, .. })) =
                    (content.is_empty(), self.out.entries.get_mut(k))
                {
                    if !args.is_empty() {
                        args.push(' ');
                    }
                    args.push_str(content);
                }
            }
            Cur::None => {
                let content = line.trim();
                if !content.is_empty() {
                    self.bad(
                        lineno,
                        format!(
                            "expected a keyword line starting with `.`, found `{}`",
                            truncate(content)
                        ),
                    )?;
                }
            }
        }
        Ok(())
    }
}

/// Append one point line to component `k` (the last entry). `indented` tells whether the
/// line started with white space (kai placeholders do not). Returns the message for a bad
/// line.
fn add_points(
    out: &mut Lexed,
    k: usize,
    content: &[u8],
    lineno: usize,
    indented: bool,
) -> std::result::Result<(), String> {
    let start = out.values.len();
    let n = content.len();
    let mut i = 0;
    while i < n {
        if is_space(&content[i]) {
            i += 1;
            continue;
        }
        let begin = i;
        while i < n && !is_space(&content[i]) {
            i += 1;
        }
        let tok = &content[begin..i];
        match number(tok) {
            Some(v) => out.values.push(v),
            None => {
                out.values.truncate(start);
                let text = String::from_utf8_lossy(content);
                let tok = String::from_utf8_lossy(tok);
                let why = if tok.parse::<f64>().is_ok() {
                    format!("is not a finite number within ±{MAX_RAW}")
                } else {
                    "is not a number".to_string()
                };
                return Err(format!(
                    "bad point line `{}`: `{}` {why}",
                    truncate(text.trim()),
                    truncate(&tok)
                ));
            }
        }
    }
    let len = (out.values.len() - start) as u32;
    let is_zero = out.values[start..].iter().all(|&v| v == 0.0);
    out.rows.push(Row {
        line: lineno as u32,
        start: start as u32,
        len,
    });
    let Some(Entry::Component(c)) = out.entries.get_mut(k) else {
        return Err("point line outside a component".into());
    };
    c.placeholder = c.end == c.first && !indented && is_zero;
    c.end += 1;
    c.min_fields = c.min_fields.min(len);
    Ok(())
}

/// At most 40 characters of a line, for messages.
pub(crate) fn truncate(s: &str) -> String {
    if s.chars().count() <= 40 {
        s.to_string()
    } else {
        let mut t: String = s.chars().take(40).collect();
        t.push_str("...");
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keywords_points_and_placeholders() {
        let text = "\u{feff}.VERSION 1.0\n.COORD X\n  Y\n.COMMENT free\n text\n.PEN_DOWN\n\t1 2\r\n\t3 -4\n.PEN_UP\n.PEN_DOWN\n0 0\n.PEN_DOWN\n\t0 0\n";
        let lx = lex(text, Path::new("t.dat"), false).unwrap();
        let names: Vec<String> = lx
            .entries
            .iter()
            .map(|e| match e {
                Entry::Keyword { name, args, .. } => format!("{name}:{args}"),
                Entry::Component(c) => format!("{}{}{}", c.down, c.len(), c.placeholder),
            })
            .collect();
        assert_eq!(
            names,
            [
                "COORD:X Y",
                "true2false",
                "false0false",
                "true1true",
                "true1false"
            ]
        );
        let Entry::Component(c) = &lx.entries[1] else {
            panic!()
        };
        assert_eq!(lx.row(c.first as usize + 1), &[3.0, -4.0]);
        assert_eq!(lx.rows[1].line, 8);
    }

    #[test]
    fn bad_point_line_names_the_line() {
        let text = ".PEN_DOWN\n\t1 2\n\t3 x\n";
        let e = lex(text, Path::new("t.dat"), false).unwrap_err();
        assert!(e.to_string().starts_with("t.dat:3: bad point line"), "{e}");
        let lx = lex(text, Path::new("t.dat"), true).unwrap();
        assert_eq!(lx.warnings.len(), 1);
        assert!(lx.warnings[0].starts_with("t.dat:3:"));
    }

    #[test]
    fn text_before_any_keyword_is_an_error() {
        let e = lex("hello\n.PEN_DOWN\n", Path::new("g.dat"), false).unwrap_err();
        assert!(e.to_string().starts_with("g.dat:1:"), "{e}");
    }

    #[test]
    fn numbers() {
        assert_eq!(number(b"-12"), Some(-12.0));
        assert_eq!(number(b"1.5e1"), Some(15.0));
        assert_eq!(number(b"x"), None);
        assert_eq!(number(b"nan"), None);
        assert_eq!(number(b"1e308"), None);
        assert_eq!(number(b"-999999999999999"), None);
        assert_eq!(number(b"-0"), Some(-0.0));
    }
}
