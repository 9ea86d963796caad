//! Letter templates: text with `{field}` placeholders, filled per recipient. `{field|text}`
//! gives a default for a recipient without the field (or with it empty); `{{` and `}}`
//! write braces.

use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::path::Path;

/// A piece of a template.
#[derive(Clone, Debug, PartialEq)]
enum Part {
    Text(String),
    Field {
        name: String,
        default: Option<String>,
    },
}

/// A parsed template.
#[derive(Clone, Debug, PartialEq)]
pub struct Template {
    parts: Vec<Part>,
}

/// A placeholder a recipient has no value for.
#[derive(Clone, Debug, PartialEq)]
pub struct MissingField(pub String);

impl Template {
    /// Parse a template; `file` names it in errors (with the line of a broken placeholder).
    pub fn parse(text: &str, file: &Path) -> Result<Template> {
        let mut parts = Vec::new();
        let mut lit = String::new();
        let mut chars = text.char_indices().peekable();
        let line_at = |i: usize| text[..i].matches('\n').count() + 1;
        while let Some((i, c)) = chars.next() {
            match c {
                '{' if chars.peek().is_some_and(|&(_, n)| n == '{') => {
                    chars.next();
                    lit.push('{');
                }
                '}' if chars.peek().is_some_and(|&(_, n)| n == '}') => {
                    chars.next();
                    lit.push('}');
                }
                '{' => {
                    let mut inner = String::new();
                    let mut closed = false;
                    for (_, n) in chars.by_ref() {
                        if n == '}' {
                            closed = true;
                            break;
                        }
                        inner.push(n);
                    }
                    if !closed || inner.contains('{') || inner.contains('\n') {
                        return Err(Error::parse(
                            file,
                            line_at(i),
                            "a `{` opens a placeholder that is not closed on its line (write `{{` for a brace)",
                        ));
                    }
                    let (name, default) = match inner.split_once('|') {
                        Some((n, d)) => (n.trim().to_string(), Some(d.to_string())),
                        None => (inner.trim().to_string(), None),
                    };
                    if name.is_empty() {
                        return Err(Error::parse(file, line_at(i), "an empty placeholder `{}`"));
                    }
                    if !lit.is_empty() {
                        parts.push(Part::Text(std::mem::take(&mut lit)));
                    }
                    parts.push(Part::Field { name, default });
                }
                '}' => {
                    return Err(Error::parse(
                        file,
                        line_at(i),
                        "a `}` without its `{` (write `}}` for a brace)",
                    ));
                }
                c => lit.push(c),
            }
        }
        if !lit.is_empty() {
            parts.push(Part::Text(lit));
        }
        Ok(Template { parts })
    }

    /// The field names the template uses, in order of first use.
    pub fn fields(&self) -> Vec<&str> {
        let mut out: Vec<&str> = Vec::new();
        for p in &self.parts {
            if let Part::Field { name, .. } = p
                && !out.contains(&name.as_str())
            {
                out.push(name);
            }
        }
        out
    }

    /// The text for one recipient; the fields it lacks (without a default), all of them.
    pub fn fill(&self, fields: &BTreeMap<String, String>) -> Result<String, Vec<MissingField>> {
        let mut out = String::new();
        let mut missing = Vec::new();
        for p in &self.parts {
            match p {
                Part::Text(t) => out.push_str(t),
                Part::Field { name, default } => {
                    match (fields.get(name).filter(|v| !v.trim().is_empty()), default) {
                        (Some(v), _) => out.push_str(v),
                        (None, Some(d)) => out.push_str(d),
                        (None, None) => missing.push(MissingField(name.clone())),
                    }
                }
            }
        }
        if missing.is_empty() {
            Ok(out)
        } else {
            Err(missing)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(pairs: &[(&str, &str)]) -> BTreeMap<String, String> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    #[test]
    fn placeholders_defaults_and_braces() {
        let t = Template::parse("Dear {title|Friend} {name},\n{{ok}}", Path::new("t")).unwrap();
        assert_eq!(t.fields(), vec!["title", "name"]);
        assert_eq!(
            t.fill(&row(&[("name", "Ada")])).unwrap(),
            "Dear Friend Ada,\n{ok}"
        );
        assert_eq!(
            t.fill(&row(&[("name", "Ada"), ("title", "Dr")])).unwrap(),
            "Dear Dr Ada,\n{ok}"
        );
        assert_eq!(
            t.fill(&row(&[])).unwrap_err(),
            vec![MissingField("name".into())]
        );
    }

    #[test]
    fn broken_placeholders_name_their_line() {
        let e = Template::parse("a\nb {name\n", Path::new("t.txt"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.txt:2"), "{e}");
        assert!(Template::parse("x }", Path::new("t")).is_err());
        assert!(Template::parse("x {}", Path::new("t")).is_err());
    }
}
