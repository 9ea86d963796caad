//! The arguments of a `.SEGMENT` line: `type delineation quality "label"`.
//!
//! The delineation is a comma list of parts `A`, `A-B`, `A:M-B:N`, `A-B:N`, `A:M-B` (and
//! `A:M`, a single point): component numbers `A`, `B` and point numbers `M`, `N`, 0-based
//! and inclusive; a missing point number means the first (for the start) or the last (for
//! the end) point of the component. The label is a double-quoted string with backslash
//! escapes; `\@` is the kai annotators' ligature / delayed-stroke mark.

/// One part of a delineation: from component `from.0` point `from.1` (first when `None`)
/// to component `to.0` point `to.1` (last when `None`), inclusive.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Part {
    /// Start component and point.
    pub from: (usize, Option<usize>),
    /// End component and point.
    pub to: (usize, Option<usize>),
}

/// The quality field of a segment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Quality {
    /// `GOOD`.
    Good,
    /// `OK`: regular.
    Ok,
    /// `BAD`: illegible.
    Bad,
    /// `?`: unknown.
    Unknown,
}

/// A parsed label.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Default)]
pub struct Label {
    /// The label with escapes resolved and every `\@` mark removed.
    pub text: String,
    /// How many `\@` marks it contained.
    pub marks: usize,
}

impl Label {
    /// True for the label `"\@"` alone: a ligature or delayed-stroke segment.
    pub fn is_mark(&self) -> bool {
        self.marks == 1 && self.text.is_empty()
    }
}

/// A parsed `.SEGMENT` line.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentLine {
    /// The segment type (`CHARACTER`, `WORD`, `TEXT`, ...), upper case as written.
    pub kind: String,
    /// The delineation parts.
    pub parts: Vec<Part>,
    /// The quality, when given.
    pub quality: Option<Quality>,
    /// The label, when given.
    pub label: Option<Label>,
}

fn number(s: &str, what: &str, whole: &str) -> Result<usize, String> {
    s.parse::<usize>()
        .map_err(|_| format!("bad {what} `{s}` in delineation `{whole}`"))
}

fn end(s: &str, whole: &str) -> Result<(usize, Option<usize>), String> {
    match s.split_once(':') {
        Some((c, p)) => Ok((
            number(c, "component number", whole)?,
            Some(number(p, "point number", whole)?),
        )),
        None => Ok((number(s, "component number", whole)?, None)),
    }
}

/// Parse a delineation such as `22:58-22:74,26`.
pub fn parse_delineation(s: &str) -> Result<Vec<Part>, String> {
    if s.is_empty() {
        return Err("empty delineation".into());
    }
    s.split(',')
        .map(|part| {
            let part = part.trim();
            let (a, b) = match part.split_once('-') {
                Some((a, b)) => (end(a, s)?, end(b, s)?),
                None => {
                    let a = end(part, s)?;
                    (a, a)
                }
            };
            if b.0 < a.0 || (a.0 == b.0 && matches!((a.1, b.1), (Some(m), Some(n)) if n < m)) {
                return Err(format!("delineation `{s}` runs backwards"));
            }
            Ok(Part { from: a, to: b })
        })
        .collect()
}

/// Parse a quoted label starting at the opening quote; returns the label and the rest of
/// the text after the closing quote.
pub fn parse_label(s: &str) -> Result<(Label, &str), String> {
    let Some(body) = s.strip_prefix('"') else {
        return Err(format!("label `{s}` does not start with `\"`"));
    };
    let mut label = Label::default();
    let mut chars = body.char_indices();
    while let Some((i, c)) = chars.next() {
        match c {
            '"' => return Ok((label, &body[i + 1..])),
            '\\' => match chars.next() {
                Some((_, '@')) => label.marks += 1,
                Some((_, 'n')) => label.text.push('\n'),
                Some((_, 't')) => label.text.push('\t'),
                Some((_, other)) => label.text.push(other),
                None => break,
            },
            c => label.text.push(c),
        }
    }
    Err(format!("label `{s}` has no closing `\"`"))
}

/// Parse the arguments of a `.SEGMENT` keyword.
pub fn parse_segment(args: &str) -> Result<SegmentLine, String> {
    let (fields, label) = match args.find('"') {
        Some(q) => {
            let (label, rest) = parse_label(&args[q..])?;
            if !rest.trim().is_empty() {
                return Err(format!("unexpected `{}` after the label", rest.trim()));
            }
            (&args[..q], Some(label))
        }
        None => (args, None),
    };
    let mut toks = fields.split_ascii_whitespace();
    let Some(kind) = toks.next() else {
        return Err(format!(
            "`.SEGMENT {args}`: expected `type delineation quality \"label\"`"
        ));
    };
    // `kind` is a sub-slice of `fields`: the rest starts right after it.
    let after = kind.as_ptr() as usize - fields.as_ptr() as usize + kind.len();
    let rest = fields[after..].trim();
    // The quality is the last field before the label; the delineation is everything in
    // between (some files put spaces after its commas).
    let (delineation, last) = match rest.rfind([' ', '\t']) {
        Some(p) => (rest[..p].trim_end(), &rest[p + 1..]),
        None => ("", rest),
    };
    let quality = match last {
        "OK" => Some(Quality::Ok),
        "GOOD" => Some(Quality::Good),
        "BAD" => Some(Quality::Bad),
        "?" => Some(Quality::Unknown),
        _ => None,
    };
    let delineation = match quality {
        Some(_) => delineation,
        None if delineation.is_empty() => last,
        None => {
            return Err(format!(
                "`.SEGMENT {args}`: unknown quality `{last}` (expected OK, GOOD, BAD or ?)"
            ));
        }
    };
    if delineation.is_empty() {
        return Err(format!("`.SEGMENT {args}`: no delineation"));
    }
    let parts = if delineation.contains([' ', '\t']) {
        let joined: String = delineation.split_ascii_whitespace().collect();
        if !delineation
            .split_ascii_whitespace()
            .rev()
            .skip(1)
            .all(|t| t.ends_with(','))
        {
            return Err(format!(
                "`.SEGMENT {args}`: unexpected space in delineation `{delineation}`"
            ));
        }
        parse_delineation(&joined)?
    } else {
        parse_delineation(delineation)?
    };
    Ok(SegmentLine {
        kind: kind.to_string(),
        parts,
        quality,
        label,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(a: usize, m: Option<usize>, b: usize, n: Option<usize>) -> Part {
        Part {
            from: (a, m),
            to: (b, n),
        }
    }

    #[test]
    fn all_delineation_forms() {
        assert_eq!(parse_delineation("12").unwrap(), [p(12, None, 12, None)]);
        assert_eq!(parse_delineation("3-5").unwrap(), [p(3, None, 5, None)]);
        assert_eq!(
            parse_delineation("12:26-12:27").unwrap(),
            [p(12, Some(26), 12, Some(27))]
        );
        assert_eq!(
            parse_delineation("0-2:25").unwrap(),
            [p(0, None, 2, Some(25))]
        );
        assert_eq!(
            parse_delineation("2:26-4").unwrap(),
            [p(2, Some(26), 4, None)]
        );
        assert_eq!(
            parse_delineation("22:58-22:74,26").unwrap(),
            [p(22, Some(58), 22, Some(74)), p(26, None, 26, None)]
        );
        assert_eq!(
            parse_delineation("6,10").unwrap(),
            [p(6, None, 6, None), p(10, None, 10, None)]
        );
        assert!(parse_delineation("5-3").is_err());
        assert!(parse_delineation("4:9-4:2").is_err());
        assert!(parse_delineation("4:x").is_err());
        assert!(parse_delineation("").is_err());
    }

    #[test]
    fn labels_with_escapes_and_marks() {
        let (l, rest) = parse_label(r#""r\@e\@e\@d" tail"#).unwrap();
        assert_eq!(l.text, "reed");
        assert_eq!(l.marks, 3);
        assert_eq!(rest, " tail");
        let (l, _) = parse_label(r#""\@""#).unwrap();
        assert!(l.is_mark());
        let (l, _) = parse_label(r#""say \"hi\" \\ \n""#).unwrap();
        assert_eq!(l.text, "say \"hi\" \\ \n");
        assert!(parse_label(r#""open"#).is_err());
    }

    #[test]
    fn segment_lines() {
        let s = parse_segment(r#"CHARACTER 12:0-12:25 OK  "r""#).unwrap();
        assert_eq!(s.kind, "CHARACTER");
        assert_eq!(s.quality, Some(Quality::Ok));
        assert_eq!(s.label.unwrap().text, "r");
        let s = parse_segment(r#"TEXT 0-50 ? "It is a violation .""#).unwrap();
        assert_eq!(s.quality, Some(Quality::Unknown));
        assert_eq!(s.label.unwrap().text, "It is a violation .");
        let s = parse_segment("WORD 6, 10 BAD").unwrap();
        assert_eq!(s.parts.len(), 2);
        assert_eq!(s.quality, Some(Quality::Bad));
        assert!(s.label.is_none());
        assert!(parse_segment(r#"WORD 3-5 FINE "x""#).is_err());
        assert!(parse_segment("WORD").is_err());
        assert!(parse_segment(r#"WORD 3 OK "x" y"#).is_err());
    }
}
