//! A small G-code line parser in the manner of GRBL: whitespace is dropped, letters are
//! upper-cased, `( … )` and `; …` comments are removed, and the rest must be a sequence of
//! words, a letter followed by a number. `$` lines (GRBL system commands) are kept whole.
//!
//! The parser knows no semantics (modal groups, repeated words): the simulator and checks
//! apply those on top of the words, each with their own error codes.

use std::fmt;

/// One word: a letter and its number, e.g. `G1`, `X12.5`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Word {
    /// The upper-case letter.
    pub letter: char,
    /// The number after it.
    pub value: f64,
}

impl Word {
    /// The value as a G/M code number times ten (`G38.2` → 382, `G1` → 10), so that
    /// codes with a decimal part can be matched exactly; `None` when it has more than one
    /// decimal or is negative.
    pub fn code10(&self) -> Option<u32> {
        let v = self.value * 10.0;
        let r = v.round();
        ((v - r).abs() < 1e-6 && r >= 0.0).then_some(r as u32)
    }
}

impl fmt::Display for Word {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}{}", self.letter, self.value)
    }
}

/// A parsed line.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Line {
    /// The words in order.
    pub words: Vec<Word>,
    /// A `$` system command (`$X`, `$H`, `$J=G91X1F100`, `$$`), upper-cased without
    /// whitespace, when the line is one.
    pub system: Option<String>,
}

impl Line {
    /// True when the line has no words and no system command (blank or only comments).
    pub fn is_empty(&self) -> bool {
        self.words.is_empty() && self.system.is_none()
    }

    /// The first word with this letter.
    pub fn get(&self, letter: char) -> Option<f64> {
        self.words
            .iter()
            .find(|w| w.letter == letter)
            .map(|w| w.value)
    }

    /// True when some word is the code `letter` `code10 / 10` (e.g. `has('G', 10)` for G1).
    pub fn has(&self, letter: char, code10: u32) -> bool {
        self.words
            .iter()
            .any(|w| w.letter == letter && w.code10() == Some(code10))
    }
}

/// Why a line could not be parsed; each maps to GRBL's error number.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum LineError {
    /// A character that is not a word letter where a letter was expected (GRBL error 1).
    #[error("expected a command letter, found {0:?}")]
    ExpectedLetter(char),
    /// A letter without a valid number after it (GRBL error 2).
    #[error("bad or missing number after {0}")]
    BadNumber(char),
    /// An unclosed `(` comment (GRBL accepts it silently; checks may flag it).
    #[error("unclosed ( comment")]
    UnclosedComment,
}

impl LineError {
    /// The GRBL 1.1 error number for this error.
    pub fn grbl_code(&self) -> u8 {
        match self {
            LineError::ExpectedLetter(_) => 1,
            LineError::BadNumber(_) => 2,
            LineError::UnclosedComment => 1,
        }
    }
}

/// Strip comments and whitespace and upper-case the rest, as GRBL's line reader does.
pub fn normalize(text: &str) -> Result<String, LineError> {
    normalized(text).map(std::borrow::Cow::into_owned)
}

/// [`normalize`] without a copy when the line is already normal (the usual line:
/// autopen's own, a CAM program's, or one normalized before), for readers that go through
/// tens of thousands of lines.
pub fn normalized(text: &str) -> Result<std::borrow::Cow<'_, str>, LineError> {
    // printable ASCII without spaces, lower case or comments is taken as it is
    let plain =
        |b: u8| (0x21..=0x7e).contains(&b) && !b.is_ascii_lowercase() && b != b'(' && b != b';';
    if text.bytes().all(plain) {
        return Ok(std::borrow::Cow::Borrowed(text));
    }
    let mut out = String::with_capacity(text.len());
    let mut in_paren = false;
    for c in text.chars() {
        if in_paren {
            if c == ')' {
                in_paren = false;
            }
            continue;
        }
        match c {
            '(' => in_paren = true,
            ';' => break,
            c if c.is_whitespace() => {}
            c => out.push(c.to_ascii_uppercase()),
        }
    }
    if in_paren {
        return Err(LineError::UnclosedComment);
    }
    Ok(std::borrow::Cow::Owned(out))
}

/// Parse one line of G-code (without its line ending).
pub fn parse_line(text: &str) -> Result<Line, LineError> {
    let norm = normalized(text)?;
    if norm.starts_with('$') {
        return Ok(Line {
            words: Vec::new(),
            system: Some(norm.into_owned()),
        });
    }
    let bytes = norm.as_bytes();
    let mut words = Vec::with_capacity(8);
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i] as char;
        if !c.is_ascii_uppercase() {
            return Err(LineError::ExpectedLetter(c));
        }
        i += 1;
        let start = i;
        if i < bytes.len() && (bytes[i] == b'-' || bytes[i] == b'+') {
            i += 1;
        }
        let mut digits = 0;
        let mut dots = 0;
        while i < bytes.len() && (bytes[i].is_ascii_digit() || bytes[i] == b'.') {
            if bytes[i] == b'.' {
                dots += 1;
            } else {
                digits += 1;
            }
            i += 1;
        }
        if digits == 0 || dots > 1 {
            return Err(LineError::BadNumber(c));
        }
        let value: f64 = norm[start..i]
            .parse()
            .map_err(|_| LineError::BadNumber(c))?;
        words.push(Word { letter: c, value });
    }
    Ok(Line {
        words,
        system: None,
    })
}

/// A line of a G-code program with its 1-based line number in the file.
#[derive(Clone, Debug, PartialEq)]
pub struct ProgramLine {
    /// 1-based line number in the source file.
    pub number: usize,
    /// The text as it is sent to the controller (comments and whitespace removed).
    pub text: String,
    /// The parsed words.
    pub parsed: Line,
}

/// The lines of a text, each without its line end: LF, CRLF and CR alone all end a line
/// (a file saved with old Mac line ends is not one long line). A text ending with a line
/// end has no empty last line.
pub fn split_lines(text: &str) -> impl Iterator<Item = &str> {
    let bytes = text.as_bytes();
    let mut start = 0;
    let mut i = 0;
    std::iter::from_fn(move || {
        while i < bytes.len() {
            let b = bytes[i];
            if b == b'\n' || b == b'\r' {
                let line = &text[start..i];
                i += 1;
                if b == b'\r' && bytes.get(i) == Some(&b'\n') {
                    i += 1;
                }
                start = i;
                return Some(line);
            }
            i += 1;
        }
        if start < bytes.len() {
            let line = &text[start..];
            start = bytes.len();
            return Some(line);
        }
        None
    })
}

/// Most characters of a line shown in an error message.
pub const EXCERPT: usize = 80;

/// A line shortened for an error message: at most [`EXCERPT`] characters, control
/// characters shown as `?`, an ellipsis and the full length when it was cut.
pub fn excerpt(line: &str) -> String {
    let n = line.chars().count();
    let shown: String = line
        .chars()
        .take(EXCERPT)
        .map(|c| if c.is_control() { '?' } else { c })
        .collect();
    if n > EXCERPT {
        format!("{shown}... ({n} characters)")
    } else {
        shown
    }
}

/// Parse a whole program, dropping blank and comment-only lines; the first bad line gives
/// an error naming `file` and its line. Lines end with LF, CRLF or CR ([`split_lines`]).
pub fn parse_program(text: &str, file: &std::path::Path) -> crate::Result<Vec<ProgramLine>> {
    let mut out = Vec::new();
    for (i, raw) in split_lines(text).enumerate() {
        let parsed =
            parse_line(raw).map_err(|e| crate::Error::parse(file, i + 1, e.to_string()))?;
        if parsed.is_empty() {
            continue;
        }
        let text = normalize(raw).map_err(|e| crate::Error::parse(file, i + 1, e.to_string()))?;
        out.push(ProgramLine {
            number: i + 1,
            text,
            parsed,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_comments_and_case() {
        let l = parse_line("g1 x1.5 (move) Y-2 ; rest").unwrap();
        assert_eq!(l.words.len(), 3);
        assert_eq!(l.words[0].letter, 'G');
        assert_eq!(l.words[0].code10(), Some(10));
        assert_eq!(l.get('Y'), Some(-2.0));
        assert!(l.has('G', 10));
        assert_eq!(parse_line("G38.2").unwrap().words[0].code10(), Some(382));
    }

    #[test]
    fn normal_lines_are_borrowed_and_others_normalized_alike() {
        assert!(matches!(
            normalized("G1X1.5Y-2").unwrap(),
            std::borrow::Cow::Borrowed(_)
        ));
        // whitespace (vertical tab and form feed too), comments and case, ASCII or not
        let line = "g1 x1.5\t(move)\x0bY-2\x0c ; rest";
        assert_eq!(normalize(line).unwrap(), "G1X1.5Y-2");
        assert_eq!(normalize("g1 x1 (é) y2").unwrap(), "G1X1Y2");
        assert_eq!(
            normalize("G1 (open").unwrap_err(),
            LineError::UnclosedComment
        );
        assert_eq!(normalize("µ1 x2").unwrap(), "µ1X2");
    }

    #[test]
    fn errors_map_to_grbl_codes() {
        assert_eq!(parse_line("G1 X").unwrap_err().grbl_code(), 2);
        assert_eq!(parse_line("G1 X1..2").unwrap_err().grbl_code(), 2);
        assert_eq!(parse_line("*G1").unwrap_err().grbl_code(), 1);
        assert_eq!(parse_line("G1 #1").unwrap_err().grbl_code(), 1);
    }

    #[test]
    fn system_lines_and_blank() {
        let l = parse_line("$j = g91 x1 f100").unwrap();
        assert_eq!(l.system.as_deref(), Some("$J=G91X1F100"));
        assert!(parse_line("  (only a comment) ").unwrap().is_empty());
    }

    #[test]
    fn lines_end_with_lf_crlf_or_cr() {
        let lines: Vec<&str> = split_lines("a\nb\r\nc\rd").collect();
        assert_eq!(lines, ["a", "b", "c", "d"]);
        let lines: Vec<&str> = split_lines("a\r\r\nb\n").collect();
        assert_eq!(lines, ["a", "", "b"]);
        assert_eq!(split_lines("").count(), 0);
        let p = parse_program("G21\rG1 X1\rG1 Y2\r", std::path::Path::new("m.gcode")).unwrap();
        assert_eq!(p.len(), 3);
        assert_eq!(p[2].number, 3);
    }

    #[test]
    fn excerpts_are_short() {
        assert_eq!(excerpt("G1 X1"), "G1 X1");
        let long = "G1 X1 ".repeat(10_000);
        let e = excerpt(&long);
        assert!(e.len() < 120 && e.contains("60000 characters"), "{e}");
        assert_eq!(excerpt("a\u{0}b"), "a?b");
    }

    #[test]
    fn program_errors_name_the_line() {
        let e = parse_program("G21\n\nG1 X1 Yq\n", std::path::Path::new("a.gcode")).unwrap_err();
        assert_eq!(e.to_string(), "a.gcode:3: bad or missing number after Y");
    }
}
