//! The attribute micro-syntaxes of SVG: number lists, `transform` lists, and the scanner
//! that both (and path data) read numbers and flags with.

use crate::geom::{Affine, Point};

/// A list of numbers separated by commas and/or white space, in SVG's compact syntax
/// (`1-2.5.5e1` is 1, -2.5, 0.5e1).
pub(super) fn numbers(s: &str) -> Result<Vec<f64>, String> {
    let mut sc = Scanner::new(s);
    let mut out = Vec::new();
    loop {
        sc.skip_separators();
        if sc.done() {
            return Ok(out);
        }
        out.push(sc.number()?);
    }
}

/// Parse a `transform` attribute.
pub(super) fn parse_transform(s: &str) -> Result<Affine, String> {
    let mut m = Affine::IDENTITY;
    let mut rest = s.trim();
    while !rest.is_empty() {
        let open = rest
            .find('(')
            .ok_or_else(|| format!("\"{rest}\": expected name(...)"))?;
        let close = rest[open..]
            .find(')')
            .ok_or_else(|| format!("\"{rest}\": missing )"))?
            + open;
        let name = rest[..open].trim().trim_start_matches(',').trim();
        let a = numbers(&rest[open + 1..close])?;
        let t = match (name, a.as_slice()) {
            ("matrix", [a, b, c, d, e, f]) => Affine {
                a: *a,
                b: *c,
                c: *b,
                d: *d,
                tx: *e,
                ty: *f,
            },
            ("translate", [x]) => Affine::translate(Point::new(*x, 0.0)),
            ("translate", [x, y]) => Affine::translate(Point::new(*x, *y)),
            ("scale", [k]) => Affine::scale(*k, *k),
            ("scale", [x, y]) => Affine::scale(*x, *y),
            ("rotate", [deg]) => Affine::rotate(deg.to_radians()),
            ("rotate", [deg, cx, cy]) => Affine::translate(Point::new(-cx, -cy))
                .then(&Affine::rotate(deg.to_radians()))
                .then(&Affine::translate(Point::new(*cx, *cy))),
            ("skewX", [deg]) => Affine::shear_x(deg.to_radians().tan()),
            ("skewY", [deg]) => Affine {
                c: deg.to_radians().tan(),
                ..Affine::IDENTITY
            },
            _ => {
                return Err(format!(
                    "\"{}\" is not a supported transform",
                    &rest[..=close]
                ));
            }
        };
        // In "A B", B applies to the points first.
        m = t.then(&m);
        rest = rest[close + 1..]
            .trim_start()
            .trim_start_matches(',')
            .trim_start();
    }
    Ok(m)
}

/// A cursor over path data or number lists.
pub(super) struct Scanner<'a> {
    s: &'a [u8],
    i: usize,
}

impl<'a> Scanner<'a> {
    pub(super) fn new(s: &'a str) -> Self {
        Scanner {
            s: s.as_bytes(),
            i: 0,
        }
    }

    pub(super) fn done(&self) -> bool {
        self.i >= self.s.len()
    }

    pub(super) fn at(&self) -> usize {
        self.i + 1
    }

    pub(super) fn peek(&self) -> Option<char> {
        self.s.get(self.i).map(|&b| b as char)
    }

    pub(super) fn bump(&mut self) {
        self.i += 1;
    }

    pub(super) fn skip_separators(&mut self) {
        while let Some(c) = self.peek() {
            if c.is_ascii_whitespace() || c == ',' {
                self.i += 1;
            } else {
                break;
            }
        }
    }

    /// An arc flag: a single `0` or `1`.
    pub(super) fn flag(&mut self) -> Result<bool, String> {
        self.skip_separators();
        match self.peek() {
            Some('0') => {
                self.i += 1;
                Ok(false)
            }
            Some('1') => {
                self.i += 1;
                Ok(true)
            }
            _ => Err(format!(
                "expected an arc flag 0 or 1 at character {}",
                self.at()
            )),
        }
    }

    /// A number: sign, digits, one decimal point, exponent.
    pub(super) fn number(&mut self) -> Result<f64, String> {
        self.skip_separators();
        let start = self.i;
        let mut j = self.i;
        let b = self.s;
        if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
            j += 1;
        }
        let mut digits = 0;
        while j < b.len() && b[j].is_ascii_digit() {
            j += 1;
            digits += 1;
        }
        if j < b.len() && b[j] == b'.' {
            j += 1;
            while j < b.len() && b[j].is_ascii_digit() {
                j += 1;
                digits += 1;
            }
        }
        if digits == 0 {
            return Err(format!("expected a number at character {}", start + 1));
        }
        if j < b.len() && (b[j] == b'e' || b[j] == b'E') {
            let mut k = j + 1;
            if k < b.len() && (b[k] == b'+' || b[k] == b'-') {
                k += 1;
            }
            if k < b.len() && b[k].is_ascii_digit() {
                while k < b.len() && b[k].is_ascii_digit() {
                    k += 1;
                }
                j = k;
            }
        }
        self.i = j;
        let text = std::str::from_utf8(&b[start..j]).unwrap_or("");
        text.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("bad number \"{text}\" at character {}", start + 1))
    }
}
