//! The recipient list of a mail merge: a CSV file (a header row, UTF-8, quoted fields and
//! embedded line breaks as RFC 4180) or JSON Lines (one object per line, string or number
//! values), chosen by the file's extension (`.jsonl`, `.ndjson`) or content.

use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::path::Path;

/// One recipient: their fields, where they came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// 1-based number of the recipient in the list (the header does not count).
    pub number: usize,
    /// 1-based line of the file where the recipient's record starts.
    pub line: usize,
    /// Field name → value.
    pub fields: BTreeMap<String, String>,
}

/// The recipients of a batch.
#[derive(Clone, Debug, PartialEq)]
pub struct Recipients {
    /// The field names, in the order of the header (CSV) or of first appearance (JSON).
    pub columns: Vec<String>,
    /// The rows, in file order.
    pub rows: Vec<Row>,
}

/// Read a recipient list.
pub fn read(path: &Path) -> Result<Recipients> {
    let text = crate::error::read_text(path)?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    let json = matches!(ext.as_deref(), Some("jsonl" | "ndjson"))
        || (ext.as_deref() != Some("csv") && text.trim_start().starts_with('{'));
    let r = if json {
        parse_json_lines(&text, path)?
    } else {
        parse_csv(&text, path)?
    };
    if r.rows.is_empty() {
        return Err(Error::parse(path, 0, "no recipients: the list has no rows"));
    }
    Ok(r)
}

/// Parse CSV text with a header row.
pub fn parse_csv(text: &str, file: &Path) -> Result<Recipients> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(false)
        .from_reader(text.as_bytes());
    let at = |e: &csv::Error| e.position().map_or(0, |p| p.line() as usize);
    let headers = reader
        .headers()
        .map_err(|e| Error::parse(file, at(&e), format!("the header row: {e}")))?
        .clone();
    let columns: Vec<String> = headers.iter().map(|h| h.trim().to_string()).collect();
    if let Some(k) = columns.iter().position(|c| c.is_empty()) {
        return Err(Error::parse(
            file,
            1,
            format!("column {} has no name in the header row", k + 1),
        ));
    }
    for (k, c) in columns.iter().enumerate() {
        if columns[..k].contains(c) {
            return Err(Error::parse(
                file,
                1,
                format!("column {c:?} appears twice in the header row"),
            ));
        }
    }
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| csv_error(&e, file, &columns, rows.len() + 1))?;
        let line = record.position().map_or(0, |p| p.line() as usize);
        if record.iter().all(|f| f.trim().is_empty()) {
            continue;
        }
        let fields = columns
            .iter()
            .cloned()
            .zip(record.iter().map(str::to_string))
            .collect();
        rows.push(Row {
            number: rows.len() + 1,
            line,
            fields,
        });
    }
    Ok(Recipients { columns, rows })
}

/// A CSV reading error in our own words: which row (and line), which column, what to do.
fn csv_error(e: &csv::Error, file: &Path, columns: &[String], row: usize) -> Error {
    let line = e.position().map_or(0, |p| p.line() as usize);
    let message = match e.kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => {
            let (expected, len) = (*expected_len as usize, *len as usize);
            if len > expected {
                format!(
                    "row {row} has {len} fields but the header names {expected} columns: field {} comes after the last column ({:?}); a comma inside a field needs the field in double quotes",
                    expected + 1,
                    columns.last().map_or("", String::as_str)
                )
            } else {
                format!(
                    "row {row} has {len} field{} but the header names {expected} columns: column {} ({:?}) and after have no value (leave them empty with commas: a,,)",
                    if len == 1 { "" } else { "s" },
                    len + 1,
                    columns.get(len).map_or("", String::as_str)
                )
            }
        }
        _ => format!("row {row} cannot be read as CSV: {e}"),
    };
    Error::parse(file, line, message)
}

/// Parse JSON Lines: one object per non-blank line, values strings, numbers or booleans.
pub fn parse_json_lines(text: &str, file: &Path) -> Result<Recipients> {
    let mut columns: Vec<String> = Vec::new();
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        let value: serde_json::Value = serde_json::from_str(line)
            .map_err(|e| Error::parse(file, line_no, format!("not a JSON object: {e}")))?;
        let serde_json::Value::Object(map) = value else {
            return Err(Error::parse(
                file,
                line_no,
                "each line must be a JSON object of fields",
            ));
        };
        let mut fields = BTreeMap::new();
        for (k, v) in map {
            let s = match v {
                serde_json::Value::String(s) => s,
                serde_json::Value::Number(n) => n.to_string(),
                serde_json::Value::Bool(b) => b.to_string(),
                serde_json::Value::Null => String::new(),
                _ => {
                    return Err(Error::parse(
                        file,
                        line_no,
                        format!("field {k:?}: expected a string or a number, not a list or object"),
                    ));
                }
            };
            if !columns.contains(&k) {
                columns.push(k.clone());
            }
            fields.insert(k, s);
        }
        rows.push(Row {
            number: rows.len() + 1,
            line: line_no,
            fields,
        });
    }
    Ok(Recipients { columns, rows })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_with_quotes_and_embedded_line_breaks() {
        let text =
            "name,address\n\"Ada, Countess\",\"1 Main St\nLondon\"\nBob,\"Say \"\"hi\"\"\"\n";
        let r = parse_csv(text, Path::new("r.csv")).unwrap();
        assert_eq!(r.columns, vec!["name", "address"]);
        assert_eq!(r.rows.len(), 2);
        assert_eq!(r.rows[0].fields["name"], "Ada, Countess");
        assert_eq!(r.rows[0].fields["address"], "1 Main St\nLondon");
        assert_eq!((r.rows[1].number, r.rows[1].line), (2, 4));
        assert_eq!(r.rows[1].fields["address"], "Say \"hi\"");
    }

    #[test]
    fn bad_lists_name_their_line() {
        let e = parse_csv("a,b\n1,2\n3\n", Path::new("r.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("r.csv:3"), "{e}");
        assert!(
            e.contains("row 2 has 1 field but the header names 2 columns: column 2 (\"b\")"),
            "{e}"
        );
        let e = parse_csv("name,city\nZoë Müller,Göttingen,5\n", Path::new("r.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("r.csv:2"), "{e}");
        assert!(
            e.contains("row 1 has 3 fields") && e.contains("after the last column (\"city\")"),
            "{e}"
        );
        assert!(e.contains("double quotes"), "{e}");
        let e = parse_csv("a,a\n1,2\n", Path::new("r.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("twice"), "{e}");
        let e = parse_json_lines("{\"a\": 1}\n[1]\n", Path::new("r.jsonl"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("r.jsonl:2"), "{e}");
    }
}
