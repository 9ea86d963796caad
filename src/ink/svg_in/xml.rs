//! Just enough XML for SVG documents: start and empty tags with their attributes and the
//! line each begins on, skipping comments, processing instructions, CDATA and text.

/// A start or end tag of the document.
#[derive(Debug)]
pub(super) struct Tag {
    /// Element name without namespace prefix (`svg:path` → `path`).
    pub(super) name: String,
    /// Attributes in document order, values unescaped.
    attrs: Vec<(String, String)>,
    /// An end tag (`</g>`).
    pub(super) closing: bool,
    /// An empty-element tag (`<path …/>`).
    pub(super) self_closing: bool,
    /// 1-based line of the `<`.
    pub(super) line: usize,
}

impl Tag {
    pub(super) fn attr(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

/// The element tags of an XML document, skipping text, comments, CDATA, processing
/// instructions and the doctype.
pub(super) struct Tags<'a> {
    s: &'a str,
    i: usize,
    line: usize,
}

impl<'a> Tags<'a> {
    pub(super) fn new(s: &'a str) -> Self {
        Tags { s, i: 0, line: 1 }
    }

    /// Move to byte `to`, counting lines.
    pub(super) fn advance(&mut self, to: usize) {
        let to = to.min(self.s.len());
        self.line += self.s.as_bytes()[self.i..to]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        self.i = to;
    }

    pub(super) fn skip_past(&mut self, end: &str, what: &str) -> Result<(), (usize, String)> {
        match self.s[self.i..].find(end) {
            Some(k) => {
                self.advance(self.i + k + end.len());
                Ok(())
            }
            None => Err((self.line, format!("unterminated {what}"))),
        }
    }
}

impl Iterator for Tags<'_> {
    type Item = Result<Tag, (usize, String)>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            let k = self.s[self.i..].find('<')?;
            self.advance(self.i + k);
            let rest = &self.s[self.i..];
            let skipped = if rest.starts_with("<!--") {
                Some(self.skip_past("-->", "comment"))
            } else if rest.starts_with("<![CDATA[") {
                Some(self.skip_past("]]>", "CDATA section"))
            } else if rest.starts_with("<?") {
                Some(self.skip_past("?>", "processing instruction"))
            } else if rest.starts_with("<!") {
                Some(self.skip_past(">", "declaration"))
            } else {
                None
            };
            match skipped {
                Some(Ok(())) => continue,
                Some(Err(e)) => {
                    self.i = self.s.len();
                    return Some(Err(e));
                }
                None => {}
            }
            let line = self.line;
            let r = parse_tag(&self.s[self.i..], line);
            match r {
                Ok((tag, len)) => {
                    self.advance(self.i + len);
                    return Some(Ok(tag));
                }
                Err(m) => {
                    self.i = self.s.len();
                    return Some(Err((line, m)));
                }
            }
        }
    }
}

/// Parse one tag at the start of `s` (which begins with `<`); returns it and its length.
fn parse_tag(s: &str, line: usize) -> Result<(Tag, usize), String> {
    let b = s.as_bytes();
    let mut i = 1;
    let closing = b.get(1) == Some(&b'/');
    if closing {
        i += 1;
    }
    let name_start = i;
    while i < b.len() && !b[i].is_ascii_whitespace() && b[i] != b'>' && b[i] != b'/' {
        i += 1;
    }
    let full = &s[name_start..i];
    if full.is_empty() {
        return Err("a '<' that does not start a tag".into());
    }
    let name = full.rsplit(':').next().unwrap_or(full).to_string();
    let mut attrs = Vec::new();
    loop {
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        match b.get(i) {
            None => return Err(format!("unterminated <{full}> tag")),
            Some(b'>') => {
                return Ok((
                    Tag {
                        name,
                        attrs,
                        closing,
                        self_closing: false,
                        line,
                    },
                    i + 1,
                ));
            }
            Some(b'/') if b.get(i + 1) == Some(&b'>') => {
                return Ok((
                    Tag {
                        name,
                        attrs,
                        closing,
                        self_closing: true,
                        line,
                    },
                    i + 2,
                ));
            }
            _ => {}
        }
        let k0 = i;
        while i < b.len() && b[i] != b'=' && !b[i].is_ascii_whitespace() && b[i] != b'>' {
            i += 1;
        }
        let key = s[k0..i].to_string();
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        if b.get(i) != Some(&b'=') {
            return Err(format!("attribute \"{key}\" of <{full}> has no value"));
        }
        i += 1;
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        let q = match b.get(i) {
            Some(&q) if q == b'"' || q == b'\'' => q,
            _ => return Err(format!("attribute \"{key}\" of <{full}> is not quoted")),
        };
        i += 1;
        let v0 = i;
        while i < b.len() && b[i] != q {
            i += 1;
        }
        if i >= b.len() {
            return Err(format!("attribute \"{key}\" of <{full}> is not closed"));
        }
        let value = unescape(&s[v0..i]);
        i += 1;
        // Drop namespace prefixes of attributes too (`xlink:href`), keeping `xmlns:*` apart.
        let key = match key.split_once(':') {
            Some((p, k)) if p != "xmlns" => k.to_string(),
            _ => key,
        };
        attrs.push((key, value));
    }
}

/// Replace the predefined XML entities and numeric character references.
fn unescape(s: &str) -> String {
    if !s.contains('&') {
        return s.to_string();
    }
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(k) = rest.find('&') {
        out.push_str(&rest[..k]);
        rest = &rest[k..];
        let Some(end) = rest.find(';') else { break };
        let ent = &rest[1..end];
        let ch = match ent {
            "amp" => Some('&'),
            "lt" => Some('<'),
            "gt" => Some('>'),
            "quot" => Some('"'),
            "apos" => Some('\''),
            _ => ent
                .strip_prefix("#x")
                .and_then(|h| u32::from_str_radix(h, 16).ok())
                .or_else(|| ent.strip_prefix('#').and_then(|d| d.parse().ok()))
                .and_then(char::from_u32),
        };
        match ch {
            Some(c) => {
                out.push(c);
                rest = &rest[end + 1..];
            }
            None => {
                out.push('&');
                rest = &rest[1..];
            }
        }
    }
    out.push_str(rest);
    out
}
