//! Golden files: the `autopen` binary writes fixed texts with fixed seeds in the committed
//! built-in hands, and its SVG, JSON and G-code must equal the files in `tests/golden/` byte
//! for byte. These run without `../shared`, so a change that moves a single coordinate of a
//! written page shows here, and a refactor that claims to change no output is held to it.
//!
//! After a change that alters output on purpose, look at the new files, then rewrite them
//! with `AUTOPEN_BLESS=1 cargo test --release --test golden` and commit them with the change.

use std::path::{Path, PathBuf};
use std::process::Command;

/// One golden case: a hand, a text, a seed, a paper and the machine its G-code is for.
struct Case {
    name: &'static str,
    style: &'static str,
    text: &'static str,
    seed: u64,
    paper: &'static str,
    machine: &'static str,
}

const CASES: &[Case] = &[
    Case {
        name: "print-card",
        style: "print",
        text: "Dear Ada,\nthank you for the lovely letter!\nWith love, Grace (3:30?)",
        seed: 7,
        paper: "a6-landscape",
        machine: "grbl-servo",
    },
    Case {
        name: "cursive-note",
        style: "cursive",
        text: "the quick brown fox\njumps over the lazy dog",
        seed: 11,
        paper: "a6-landscape",
        machine: "grbl-z",
    },
    Case {
        name: "mixed-address",
        style: "mixed",
        text: "Grace Hopper\n12 Harbour Road, Arlington\nVA 22201",
        seed: 2015,
        paper: "162x114",
        machine: "marlin-servo",
    },
];

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// Run `autopen write` for the case into `out`; panics with the program's message on failure.
fn write(case: &Case, out: &Path) {
    let output = Command::new(env!("CARGO_BIN_EXE_autopen"))
        .arg("write")
        .arg(case.text)
        .args(["--style", case.style])
        .args(["--seed", &case.seed.to_string()])
        .args(["--paper", case.paper])
        .args(["--machine", case.machine])
        .arg("-o")
        .arg(out)
        .output()
        .expect("the autopen binary runs");
    assert!(
        output.status.success(),
        "{}: autopen write failed: {}",
        case.name,
        String::from_utf8_lossy(&output.stderr)
    );
}

/// The first line (1-based) where two texts differ, with both lines, for a readable failure.
fn first_difference(want: &str, got: &str) -> String {
    for (i, (w, g)) in want.lines().zip(got.lines()).enumerate() {
        if w != g {
            return format!("line {}:\n  golden: {w}\n  now:    {g}", i + 1);
        }
    }
    format!(
        "one is a prefix of the other ({} lines golden, {} now)",
        want.lines().count(),
        got.lines().count()
    )
}

#[test]
fn written_pages_match_the_golden_files() {
    let bless = std::env::var_os("AUTOPEN_BLESS").is_some();
    let tmp = tempfile::tempdir().expect("a temporary folder");
    let mut failures = Vec::new();
    for case in CASES {
        for ext in ["svg", "json", "gcode"] {
            let file = format!("{}.{ext}", case.name);
            let out = tmp.path().join(&file);
            write(case, &out);
            let got = std::fs::read_to_string(&out).expect("the written file reads");
            let golden = golden_dir().join(&file);
            if bless {
                std::fs::create_dir_all(golden_dir()).expect("tests/golden can be made");
                std::fs::write(&golden, &got).expect("the golden file can be written");
                continue;
            }
            let want = std::fs::read_to_string(&golden).unwrap_or_else(|e| {
                panic!(
                    "{}: {e}; write it with AUTOPEN_BLESS=1 cargo test --release --test golden",
                    golden.display()
                )
            });
            if want != got {
                failures.push(format!("{file}: {}", first_difference(&want, &got)));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "output differs from tests/golden (if on purpose, rewrite with AUTOPEN_BLESS=1):\n{}",
        failures.join("\n")
    );
}

#[test]
fn the_same_case_twice_gives_the_same_bytes() {
    // Guards the golden files themselves: were the output not reproducible, a golden
    // mismatch would say nothing about a change.
    let tmp = tempfile::tempdir().expect("a temporary folder");
    let case = &CASES[0];
    let a = tmp.path().join("a.svg");
    let b = tmp.path().join("b.svg");
    write(case, &a);
    write(case, &b);
    assert_eq!(
        std::fs::read(&a).expect("a reads"),
        std::fs::read(&b).expect("b reads")
    );
}
