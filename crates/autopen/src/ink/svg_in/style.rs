//! The CSS that decides what an SVG draws and how: presentation attributes, the `style`
//! attribute and `<style>` sheets (type, class and id selectors), reduced to the few
//! properties a stroke reader needs (`fill`, `stroke`, `display`, `visibility`).

use roxmltree::Node;

/// The most style rules read from a document's sheets (a notes app writes a handful).
const MAX_RULES: usize = 4096;

/// One rule of a `<style>` sheet: a simple selector and its declarations.
#[derive(Clone, Debug)]
struct Rule {
    /// Element name required (`path` in `path.ink`), if any.
    tag: Option<String>,
    /// Class required, if any.
    class: Option<String>,
    /// Id required, if any.
    id: Option<String>,
    /// `(property, value)` pairs.
    decls: Vec<(String, String)>,
}

impl Rule {
    /// CSS specificity as a sortable number (id, class, type).
    fn specificity(&self) -> u32 {
        100 * u32::from(self.id.is_some())
            + 10 * u32::from(self.class.is_some())
            + u32::from(self.tag.is_some())
    }

    fn matches(&self, node: Node) -> bool {
        let name_ok = self
            .tag
            .as_deref()
            .is_none_or(|t| t == node.tag_name().name());
        let class_ok = self.class.as_deref().is_none_or(|c| {
            node.attribute("class")
                .is_some_and(|cl| cl.split_whitespace().any(|w| w == c))
        });
        let id_ok = self
            .id
            .as_deref()
            .is_none_or(|i| node.attribute("id") == Some(i));
        name_ok && class_ok && id_ok
    }
}

/// The rules of every `<style>` element of a document, most specific last (so that
/// applying them in order lets the most specific win; equal ones keep document order).
#[derive(Clone, Debug, Default)]
pub(super) struct Sheet {
    rules: Vec<Rule>,
}

impl Sheet {
    /// Collect the `<style>` sheets of a document. Selectors other than `tag`, `.class`,
    /// `#id` and their combinations (descendants, attributes, pseudo-classes) are ignored.
    pub(super) fn of(doc: &roxmltree::Document) -> Sheet {
        let mut rules = Vec::new();
        for node in doc.descendants().filter(|n| n.has_tag_name("style")) {
            let css: String = node.children().filter_map(|c| c.text()).collect();
            parse_sheet(&css, &mut rules);
        }
        // Bounds the cost of a hostile sheet (every element is matched against every rule).
        rules.truncate(MAX_RULES);
        rules.sort_by_key(Rule::specificity);
        Sheet { rules }
    }

    /// The value of `property` for `node`: its inline `style` first, then the sheet's
    /// most specific matching rule, then the presentation attribute.
    pub(super) fn get<'s>(&'s self, node: Node<'s, 's>, property: &str) -> Option<&'s str> {
        if let Some(v) = node.attribute("style").and_then(|s| declared(s, property)) {
            return Some(v);
        }
        let from_sheet = self
            .rules
            .iter()
            .rev()
            .filter(|r| r.matches(node))
            .find_map(|r| r.decls.iter().find(|(k, _)| k == property))
            .map(|(_, v)| v.as_str());
        from_sheet.or_else(|| node.attribute(property).map(str::trim))
    }
}

/// The value of `property` in a declaration list (`fill:none; stroke:#000`).
fn declared<'a>(style: &'a str, property: &str) -> Option<&'a str> {
    style
        .split(';')
        .filter_map(|d| d.split_once(':'))
        .filter(|(k, _)| k.trim() == property)
        .map(|(_, v)| v.trim().trim_end_matches("!important").trim())
        .next_back()
}

/// Parse `selectors { declarations }` rules, comments removed, into `out`.
fn parse_sheet(css: &str, out: &mut Vec<Rule>) {
    let mut text = String::with_capacity(css.len());
    let mut rest = css;
    while let Some(a) = rest.find("/*") {
        text.push_str(&rest[..a]);
        rest = rest[a..].find("*/").map_or("", |b| &rest[a + b + 2..]);
    }
    text.push_str(rest);
    for block in text.split('}') {
        let Some((selectors, body)) = block.split_once('{') else {
            continue;
        };
        let decls: Vec<(String, String)> = body
            .split(';')
            .filter_map(|d| d.split_once(':'))
            .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
            .collect();
        for sel in selectors.split(',') {
            if let Some(mut rule) = simple_selector(sel.trim()) {
                rule.decls = decls.clone();
                out.push(rule);
            }
        }
    }
}

/// `tag`, `.class`, `#id`, `tag.class`, `tag#id`; `None` for anything more complex.
fn simple_selector(sel: &str) -> Option<Rule> {
    if sel.is_empty() || sel.contains(|c: char| c.is_whitespace() || "[]:>+~*".contains(c)) {
        return None;
    }
    let cut = sel.find(['.', '#']).unwrap_or(sel.len());
    let (tag, rest) = sel.split_at(cut);
    let mut rule = Rule {
        tag: (!tag.is_empty()).then(|| tag.to_string()),
        class: None,
        id: None,
        decls: Vec::new(),
    };
    if let Some(c) = rest.strip_prefix('.') {
        rule.class = Some(c.to_string());
    } else if let Some(i) = rest.strip_prefix('#') {
        rule.id = Some(i.to_string());
    }
    Some(rule)
}

/// True when a paint value paints (anything but `none`/`transparent`).
pub(super) fn paints(value: &str) -> bool {
    !matches!(value.trim(), "none" | "transparent")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inline_beats_sheet_beats_attribute() {
        let doc = roxmltree::Document::parse(
            r#"<svg><style>/* c */ path { stroke: red } .ink { fill: none } #p { stroke: blue }</style>
<path id="p" class="a ink" fill="black" stroke="green" style="display: none"/></svg>"#,
        )
        .unwrap();
        let sheet = Sheet::of(&doc);
        let p = doc.descendants().find(|n| n.has_tag_name("path")).unwrap();
        assert_eq!(sheet.get(p, "stroke"), Some("blue"));
        assert_eq!(sheet.get(p, "fill"), Some("none"));
        assert_eq!(sheet.get(p, "display"), Some("none"));
        assert_eq!(sheet.get(p, "visibility"), None);
    }
}
