//! The shape of the code, checked: the core crate's imports follow the data flow (no module
//! imports from one above it), its dependencies include no command-line parser, async
//! runtime or server client, and none of its functions is longer than 100 lines.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The core's modules from the bottom up: a module may import from its own layer and the
/// layers below it. Readers of samples sit at the bottom, outputs at the top; `scan` (paper)
/// sits above the aligner and the styles it uses to find letters on a scanned line, and
/// `render` beside `ink`, since it draws any ink and knows nothing of styles.
const LAYERS: &[&[&str]] = &[
    &["geom", "decimal", "error", "Error", "Result"],
    &["ink", "render", "pairs"],
    &["style"],
    &["align"],
    &["scan"],
    &["synth"],
    &["machine"],
    &["gcode"],
    &["device"],
    &["job"],
    &["batch"],
];

/// Dependencies the core must not have (they belong to the CLI, the fleet or the eval crate).
const FORBIDDEN_DEPENDENCIES: &[&str] = &[
    "clap",
    "tokio",
    "async-nats",
    "futures-util",
    "indicatif",
    "crossterm",
    "linfa",
    "linfa-logistic",
    "ndarray",
];

/// The longest function allowed in the core, in lines.
const MAX_FUNCTION_LINES: usize = 100;

/// Core functions still over the limit (`file:function`), being split into named steps;
/// a function that is no longer long must leave this list, and none may join it.
const KNOWN_LONG: &[&str] = &[];

fn core_src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/autopen/src")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("the core's sources are readable")
        .map(|e| e.expect("a directory entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

/// The top-level module a source file belongs to (`ink` for `ink/svg_in/path.rs`).
fn module_of(file: &Path) -> String {
    let rel = file.strip_prefix(core_src()).expect("under the core's src");
    let first = rel
        .components()
        .next()
        .expect("a component")
        .as_os_str()
        .to_string_lossy()
        .into_owned();
    first.trim_end_matches(".rs").to_string()
}

/// The source without its test module (everything from the first `#[cfg(test)]`).
fn non_test_code(text: &str) -> &str {
    text.find("#[cfg(test)]").map_or(text, |i| &text[..i])
}

#[test]
fn core_imports_follow_the_data_flow() {
    let mut files = Vec::new();
    rust_files(&core_src(), &mut files);
    let mut wrong: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for f in &files {
        let module = module_of(f);
        // The crate's root declares the modules, and `error` is the union of their errors
        // (it names `device::DeviceError` so that callers can match on it).
        if module == "lib" || module == "error" {
            continue;
        }
        let own = layer_of(&module).unwrap_or_else(|| {
            panic!("module {module} is in no layer of tests/architecture.rs: place it")
        });
        let text = std::fs::read_to_string(f).expect("a source file reads");
        for (n, line) in non_test_code(&text).lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for (i, _) in code.match_indices("crate::") {
                let rest = &code[i + "crate::".len()..];
                let name: String = rest
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                if name.is_empty() {
                    continue;
                }
                match layer_of(&name) {
                    Some(l) if l <= own => {}
                    _ => wrong.entry(module.clone()).or_default().push(format!(
                        "{}:{}: crate::{name}",
                        f.display(),
                        n + 1
                    )),
                }
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "imports against the data flow (or from a module in no layer):\n{:#?}",
        wrong
    );
}

#[test]
fn core_has_no_cli_async_or_eval_dependencies() {
    let manifest = std::fs::read_to_string(core_src().join("../Cargo.toml"))
        .expect("the core's Cargo.toml reads");
    let table: toml::Table = manifest.parse().expect("the core's Cargo.toml parses");
    let deps = table
        .get("dependencies")
        .and_then(|d| d.as_table())
        .expect("a [dependencies] table");
    for name in FORBIDDEN_DEPENDENCIES {
        assert!(
            !deps.contains_key(*name),
            "the core depends on {name}; it belongs to the CLI, fleet or eval crate"
        );
    }
}

/// Functions of a file with their first line and length: a line that opens a `fn` (after
/// rustfmt, its signature starts a line) up to the line of the same indentation that
/// closes it.
fn function_lengths(text: &str) -> Vec<(usize, String, usize)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let trimmed = line.trim_start();
        let indent = line.len() - trimmed.len();
        let is_fn = [
            "fn ",
            "pub fn ",
            "pub(crate) fn ",
            "pub(super) fn ",
            "const fn ",
        ]
        .iter()
        .any(|p| trimmed.starts_with(p));
        if !is_fn || trimmed.ends_with(';') {
            continue;
        }
        let close = " ".repeat(indent) + "}";
        let Some(end) = lines[i + 1..]
            .iter()
            .position(|l| *l == close)
            .map(|k| i + 1 + k)
        else {
            continue;
        };
        let name: String = trimmed
            .split("fn ")
            .nth(1)
            .unwrap_or("")
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        out.push((i + 1, name, end - i + 1));
    }
    out
}

#[test]
fn no_core_function_is_longer_than_100_lines() {
    let mut files = Vec::new();
    rust_files(&core_src(), &mut files);
    let mut long = Vec::new();
    let mut still_long = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).expect("a source file reads");
        let rel = f
            .strip_prefix(core_src())
            .expect("under src")
            .to_string_lossy()
            .replace('\\', "/");
        for (line, name, len) in function_lengths(non_test_code(&text)) {
            if len <= MAX_FUNCTION_LINES {
                continue;
            }
            let key = format!("{rel}:{name}");
            if KNOWN_LONG.contains(&key.as_str()) {
                still_long.push(key);
            } else {
                long.push(format!("{}:{line}: {name} ({len} lines)", f.display()));
            }
        }
    }
    assert!(
        long.is_empty(),
        "core functions over {MAX_FUNCTION_LINES} lines (split them into named steps):\n{}",
        long.join("\n")
    );
    let mended: Vec<&&str> = KNOWN_LONG
        .iter()
        .filter(|k| !still_long.iter().any(|s| s == **k))
        .collect();
    assert!(
        mended.is_empty(),
        "no longer over {MAX_FUNCTION_LINES} lines: take {mended:?} out of KNOWN_LONG"
    );
}

#[test]
fn the_function_length_check_measures_what_it_claims() {
    let text = "fn a() {\n    let x = 1;\n}\n\npub fn b(\n    y: u8,\n) -> u8 {\n    y\n}\n";
    assert_eq!(
        function_lengths(text),
        vec![(1, "a".to_string(), 3), (5, "b".to_string(), 5)]
    );
}
