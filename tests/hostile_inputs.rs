//! Hostile input for every reader: a seeded mutation corpus (truncations, flipped, inserted
//! and deleted bytes, duplicated lines, numbers replaced by `1e308`, `NaN`, `-0`, huge counts,
//! emptied fields) over small valid inputs (fixtures, built-in styles and profiles, and a few
//! real files of the shared data when present), and targeted tests for the defects of
//! issue 16: a `1e308` coordinate that trained half a style, corrupt style fields, an
//! `.INCLUDE` out of the data, a UJI header declaring four billion points, a profile with a
//! tiny acceleration, a PNG declaring 100,000 × 100,000 pixels.
//!
//! Every mutated case must return `Ok` or a typed error: never panic (each runs under
//! `catch_unwind`; a panic fails the test naming the reader, the seed and the mutation),
//! never ask for an absurd allocation (a counting allocator records the largest single
//! request of the case's thread), never take more than a second.

use autopen::Error;
use autopen::ink::{Ink, json, svg_in, ujipen, unipen};
use autopen::machine::Machine;
use autopen::scan::raster::Gray;
use autopen::style::Style;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

// ---------------------------------------------------------------------------------------
// A counting allocator: the largest single request made by the current thread.

struct Counting;

thread_local! {
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

fn note(size: usize) {
    // `try_with`: the slot may be gone while a thread shuts down.
    let _ = LARGEST.try_with(|l| {
        if size > l.get() {
            l.set(size);
        }
    });
}

// SAFETY: every call is forwarded to the system allocator unchanged; only the size is noted.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(new_size);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Largest single allocation one case may ask for.
const MAX_REQUEST: usize = 256 << 20;
/// Longest one case may take.
const MAX_CASE_TIME: Duration = Duration::from_secs(1);

// ---------------------------------------------------------------------------------------
// Inputs.

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn text_of(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A UNIPEN text with its pen data inline (no `.INCLUDE`s left), cut to `max` bytes of pen
/// data so that a case stays fast.
fn unipen_inline(top: &Path, include_root: &Path, max: usize) -> String {
    let mut out = String::new();
    for line in text_of(top).lines() {
        match line.strip_prefix(".INCLUDE") {
            Some(name) => {
                let inc = text_of(&include_root.join(name.trim()));
                let cut = inc.len().min(max);
                let cut = (0..=cut)
                    .rev()
                    .find(|&i| inc.is_char_boundary(i))
                    .unwrap_or(0);
                out.push_str(&inc[..cut]);
                out.push('\n');
            }
            None => {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    out
}

/// UNIPEN seeds: self-contained fixtures, and a real kai file with its ink inline.
fn unipen_seeds() -> Vec<String> {
    let mut seeds = vec![
        text_of(&fixture("bad/lenient.dat")),
        unipen_inline(
            &fixture("unipen/data/features.dat"),
            &fixture("unipen/include"),
            1 << 20,
        ),
    ];
    if let Some(data) = autopen_eval::data::for_test("unipen mutation seeds") {
        let u = data.join("unipen");
        seeds.push(unipen_inline(
            &u.join("data/1c/kai/kai0/hykim0.dat"),
            &u.join("include"),
            12_000,
        ));
    }
    seeds
}

const UJI_SAMPLE: &str = "//\n// UJI Pen Characters v2 sample\n//\nWORD a trn_UJI_W01-01\n  NUMSTROKES 2\n  POINTS 4 # 100 200 150 260 190 300 220 310\n  POINTS 2 # 300 100 300 400\nWORD b trn_UPV_W02-02\n  NUMSTROKES 1\n  POINTS 3 # 0 0 10 10 20 5\n";

fn uji_seeds() -> Vec<String> {
    let mut seeds = vec![UJI_SAMPLE.to_string()];
    if let Some(data) = autopen_eval::data::for_test("uji mutation seeds") {
        seeds.push(text_of(&data.join("ujipen/ujipenchars2-excerpt.txt")));
    }
    seeds
}

const SVG_SAMPLE: &str = r#"<?xml version="1.0"?>
<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="50mm" viewBox="0 0 200 100">
  <g transform="translate(5 5) scale(1.5)">
    <path d="M 10 10 C 20 0 40 0 50 10 S 80 20 90 10 Q 95 5 100 10 T 110 10 A 5 8 30 1 0 120 20 Z"/>
    <polyline points="0,0 10,10 20,0 30,10"/>
    <line x1="1" y1="2" x2="30px" y2="40"/>
  </g>
  <defs><path d="M 0 0 L 1000 1000"/></defs>
  <polygon points="60 60 70 70 60 80" transform="rotate(10) skewX(5) matrix(1 0 0 1 2 3)"/>
</svg>
"#;

/// A small ink file: the UNIPEN fixture as autopen-ink JSON.
fn json_seed() -> String {
    let read = unipen::read_file(
        &fixture("unipen/data/features.dat"),
        &unipen::UnipenOptions::default(),
    )
    .expect("the fixture reads");
    json::to_string(&read.inks[0])
}

/// A small style: the built-in print hand cut to a few characters and their joins.
fn style_seed() -> String {
    let mut s = autopen::style::builtin::style().expect("the built-in style loads");
    let keep = ["a", "n", "t", "i", "e"];
    s.chars.retain(|k, _| keep.contains(&k.as_str()));
    s.joins
        .retain(|k, _| k.chars().all(|c| keep.contains(&c.to_string().as_str())));
    s.training.left_out.clear();
    s.to_json()
}

fn toml_seeds() -> Vec<String> {
    let mut seeds: Vec<String> = ["grbl-servo", "grbl-z", "marlin-servo"]
        .iter()
        .map(|n| {
            text_of(
                &Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("config/machines/{n}.toml")),
            )
        })
        .collect();
    seeds.push(text_of(&fixture("machines/custom.toml")));
    seeds
}

/// A small PNG: a grey gradient with a dark stroke.
fn png_seed() -> Vec<u8> {
    let mut g = Gray::new(40, 24, 255);
    for x in 0..40 {
        g.data[12 * 40 + x] = 20;
    }
    g.to_png().expect("a PNG")
}

// ---------------------------------------------------------------------------------------
// Mutations.

/// Numbers a corrupt or hostile file puts where a number belongs.
const NASTY_NUMBERS: &[&str] = &[
    "1e308",
    "-1e308",
    "NaN",
    "nan",
    "inf",
    "-0",
    "4000000000",
    "18446744073709551616",
    "99999999999999999999999",
    "-1",
    "0",
    "1e-300",
    "",
];

/// Numbers that keep a JSON document well-formed but are hostile to its reader.
const NASTY_JSON_NUMBERS: &[&str] = &[
    "1e308",
    "-1e308",
    "-0",
    "0",
    "-1",
    "4000000000",
    "18446744073709551615",
    "1e-300",
    "0.5",
    "2",
    "[]",
    "null",
];

/// A mutation of a JSON document: mostly one number replaced by a well-formed hostile
/// value (so the reader's checks, not the JSON parser, are tested), else a byte-level one.
fn mutate_json(input: &[u8], rng: &mut ChaCha8Rng) -> (Vec<u8>, String) {
    if !rng.random_bool(0.7) {
        return mutate(input, rng);
    }
    let mut b = input.to_vec();
    let spans = number_spans(&b);
    if spans.is_empty() {
        return (b, "no number to replace".into());
    }
    let (s, e) = spans[rng.random_range(0..spans.len())];
    let with = NASTY_JSON_NUMBERS[rng.random_range(0..NASTY_JSON_NUMBERS.len())];
    let was = String::from_utf8_lossy(&b[s..e]).into_owned();
    b.splice(s..e, with.bytes());
    (
        b,
        format!("number `{was}` at byte {s} replaced by `{with}`"),
    )
}

/// A mutation: one function of the input and the generator, and its description.
type Mutator = fn(&[u8], &mut ChaCha8Rng) -> (Vec<u8>, String);

/// One mutation of `input`, described for the failure message.
fn mutate(input: &[u8], rng: &mut ChaCha8Rng) -> (Vec<u8>, String) {
    let mut b = input.to_vec();
    let n = b.len().max(1);
    match rng.random_range(0..8) {
        0 => {
            let at = rng.random_range(0..n);
            b.truncate(at);
            (b, format!("truncated at byte {at}"))
        }
        1 => {
            let at = rng.random_range(0..n).min(b.len().saturating_sub(1));
            let bit = 1u8 << rng.random_range(0..8);
            if let Some(x) = b.get_mut(at) {
                *x ^= bit;
            }
            (b, format!("bit {bit:#x} flipped at byte {at}"))
        }
        2 => {
            let at = rng.random_range(0..=b.len());
            let byte: u8 = rng.random();
            b.insert(at, byte);
            (b, format!("byte {byte:#x} inserted at {at}"))
        }
        3 => {
            let at = rng.random_range(0..n).min(b.len());
            let len = rng.random_range(1..64).min(b.len() - at);
            b.drain(at..at + len);
            (b, format!("{len} bytes deleted at {at}"))
        }
        4 => duplicate_line(b, rng),
        5 | 6 => replace_number(b, rng),
        _ => empty_field(b, rng),
    }
}

/// Byte offsets of every line start.
fn line_starts(b: &[u8]) -> Vec<usize> {
    std::iter::once(0)
        .chain(
            b.iter()
                .enumerate()
                .filter(|(_, c)| **c == b'\n')
                .map(|(i, _)| i + 1),
        )
        .filter(|&i| i < b.len())
        .collect()
}

fn duplicate_line(mut b: Vec<u8>, rng: &mut ChaCha8Rng) -> (Vec<u8>, String) {
    let starts = line_starts(&b);
    if starts.is_empty() {
        return (b, "nothing to duplicate".into());
    }
    let k = rng.random_range(0..starts.len());
    let end = starts.get(k + 1).copied().unwrap_or(b.len());
    let line = b[starts[k]..end].to_vec();
    let times = if rng.random_bool(0.2) { 200 } else { 1 };
    for _ in 0..times {
        b.splice(end..end, line.iter().copied());
    }
    (b, format!("line {} duplicated {times} time(s)", k + 1))
}

/// Spans of the numbers in `b` (digits with sign, point and exponent).
fn number_spans(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() {
            let mut s = i;
            if s > 0 && b[s - 1] == b'-' {
                s -= 1;
            }
            while i < b.len() && (b[i].is_ascii_digit() || matches!(b[i], b'.' | b'e' | b'E')) {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

fn replace_number(mut b: Vec<u8>, rng: &mut ChaCha8Rng) -> (Vec<u8>, String) {
    let spans = number_spans(&b);
    if spans.is_empty() {
        return (b, "no number to replace".into());
    }
    let (s, e) = spans[rng.random_range(0..spans.len())];
    let with = NASTY_NUMBERS[rng.random_range(0..NASTY_NUMBERS.len())];
    let was = String::from_utf8_lossy(&b[s..e]).into_owned();
    b.splice(s..e, with.bytes());
    (
        b,
        format!("number `{was}` at byte {s} replaced by `{with}`"),
    )
}

/// Delete one whitespace- or comma-separated token.
fn empty_field(mut b: Vec<u8>, rng: &mut ChaCha8Rng) -> (Vec<u8>, String) {
    let sep = |c: u8| c.is_ascii_whitespace() || matches!(c, b',' | b'"' | b':' | b'[' | b']');
    let tokens: Vec<(usize, usize)> = {
        let mut out = Vec::new();
        let mut i = 0;
        while i < b.len() {
            if sep(b[i]) {
                i += 1;
                continue;
            }
            let s = i;
            while i < b.len() && !sep(b[i]) {
                i += 1;
            }
            out.push((s, i));
        }
        out
    };
    if tokens.is_empty() {
        return (b, "no field to empty".into());
    }
    let (s, e) = tokens[rng.random_range(0..tokens.len())];
    b.drain(s..e);
    (b, format!("field at byte {s} emptied"))
}

// ---------------------------------------------------------------------------------------
// Running a corpus.

/// What one reader does with one input: `Ok` or a typed error, never a panic.
type Reader<'a> = &'a dyn Fn(&[u8]) -> Result<(), Error>;

/// Run `cases` seeded mutations of the seeds through `reader`; returns the failures.
fn run_corpus(
    name: &str,
    seeds: &[Vec<u8>],
    cases: usize,
    base_seed: u64,
    reader: Reader,
) -> Vec<String> {
    run_corpus_with(name, seeds, cases, base_seed, mutate, reader)
}

/// [`run_corpus`] with a chosen mutator.
fn run_corpus_with(
    name: &str,
    seeds: &[Vec<u8>],
    cases: usize,
    base_seed: u64,
    mutator: Mutator,
    reader: Reader,
) -> Vec<String> {
    let mut failures = Vec::new();
    let (mut oks, mut errs) = (0, 0);
    for case in 0..cases {
        let seed = base_seed + case as u64;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let original = &seeds[case % seeds.len()];
        // One to three mutations stacked.
        let mut input = original.clone();
        let mut what = Vec::new();
        for _ in 0..rng.random_range(1..=3) {
            let (m, w) = mutator(&input, &mut rng);
            input = m;
            what.push(w);
        }
        let what = what.join(", then ");
        LARGEST.with(|l| l.set(0));
        let start = Instant::now();
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| reader(&input)));
        let took = start.elapsed();
        let largest = LARGEST.with(Cell::get);
        let place = format!(
            "{name}: seed {seed} (seed input {}), {what}",
            case % seeds.len()
        );
        match result {
            Ok(Ok(())) => oks += 1,
            Ok(Err(_)) => errs += 1,
            Err(_) => failures.push(format!("{place}: PANICKED")),
        }
        if took > MAX_CASE_TIME {
            failures.push(format!("{place}: took {took:?}"));
        }
        if largest > MAX_REQUEST {
            failures.push(format!("{place}: asked for {largest} bytes at once"));
        }
    }
    eprintln!(
        "{name}: {cases} cases, {oks} read, {errs} refused, {} failures",
        failures.len()
    );
    failures
}

fn assert_no_failures(failures: Vec<String>) {
    assert!(
        failures.is_empty(),
        "{} hostile inputs misbehaved:\n{}",
        failures.len(),
        failures
            .iter()
            .take(20)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
}

fn texts(seeds: Vec<String>) -> Vec<Vec<u8>> {
    seeds.into_iter().map(String::into_bytes).collect()
}

fn lossy(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

// ---------------------------------------------------------------------------------------
// The corpora, one per reader.

#[test]
fn mutated_unipen_never_panics() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("mutant.dat");
    let read = |b: &[u8]| -> Result<(), Error> {
        let text = lossy(b);
        let mut result = Ok(());
        for lenient in [true, false] {
            let opts = unipen::UnipenOptions {
                lenient,
                ..Default::default()
            };
            // What is read is sound; the strict reading decides whether the case was read.
            result = unipen::read_str(&text, &file, &opts).and_then(|r| {
                r.inks
                    .iter()
                    .try_for_each(|ink| ink.check().map_err(Error::Invalid))
            });
        }
        result
    };
    assert_no_failures(run_corpus(
        "unipen",
        &texts(unipen_seeds()),
        1500,
        1_000,
        &read,
    ));
}

#[test]
fn mutated_uji_never_panics() {
    let read = |b: &[u8]| -> Result<(), Error> {
        for lenient in [false, true] {
            let (records, _) = ujipen::parse(&lossy(b), Path::new("mutant.txt"), lenient)?;
            for ink in ujipen::to_inks(&records, "mutant.txt") {
                ink.check().map_err(Error::Invalid)?;
            }
        }
        Ok(())
    };
    assert_no_failures(run_corpus("uji", &texts(uji_seeds()), 800, 2_000, &read));
}

#[test]
fn mutated_ink_json_never_panics() {
    let read = |b: &[u8]| -> Result<(), Error> {
        let ink: Ink = json::from_str(&lossy(b), Path::new("mutant.json"))?;
        // What the reader accepts, its users can walk: every range's pieces exist.
        for s in &ink.segments {
            let _ = ink.pieces(&s.ranges);
        }
        Ok(())
    };
    assert_no_failures(run_corpus_with(
        "ink json",
        &texts(vec![json_seed()]),
        800,
        3_000,
        mutate_json,
        &read,
    ));
}

#[test]
fn mutated_svg_never_panics() {
    let read = |b: &[u8]| -> Result<(), Error> {
        svg_in::from_str(&lossy(b), Path::new("mutant.svg"), 0.05).map(|_| ())
    };
    assert_no_failures(run_corpus(
        "svg",
        &texts(vec![SVG_SAMPLE.to_string()]),
        800,
        4_000,
        &read,
    ));
}

#[test]
fn mutated_inkml_never_panics() {
    let read = |b: &[u8]| -> Result<(), Error> {
        autopen::ink::inkml::parse(&lossy(b), Path::new("mutant.inkml")).map(|_| ())
    };
    let seeds: Vec<String> = ["line.inkml", "tablet.inkml"]
        .iter()
        .map(|f| {
            text_of(
                &Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("tests/fixtures/inkml")
                    .join(f),
            )
        })
        .collect();
    assert_no_failures(run_corpus("inkml", &texts(seeds), 800, 4_000, &read));
}

#[test]
fn mutated_styles_load_or_fail_and_what_loads_writes() {
    let options = autopen::synth::WriteOptions {
        seed: 7,
        page: Default::default(),
    };
    let read = |b: &[u8]| -> Result<(), Error> {
        let style = Style::from_json(&lossy(b), Path::new("mutant.json"))?;
        // A style that loads is one synthesis can use: writing with it must not panic.
        autopen::synth::write("tan tie ant", &style, None, &options).map(|_| ())
    };
    assert_no_failures(run_corpus_with(
        "style",
        &texts(vec![style_seed()]),
        1000,
        5_000,
        mutate_json,
        &read,
    ));
}

#[test]
fn mutated_machine_profiles_never_panic() {
    let read = |b: &[u8]| -> Result<(), Error> {
        Machine::from_toml(&lossy(b), Path::new("mutant.toml")).map(|_| ())
    };
    assert_no_failures(run_corpus(
        "machine",
        &texts(toml_seeds()),
        800,
        6_000,
        &read,
    ));
}

#[test]
fn mutated_images_never_panic() {
    let read =
        |b: &[u8]| -> Result<(), Error> { Gray::decode(b).map(|_| ()).map_err(Error::Invalid) };
    assert_no_failures(run_corpus("image", &[png_seed()], 600, 7_000, &read));
}

// ---------------------------------------------------------------------------------------
// The defects of issue 16, one by one.

/// A copy of the UNIPEN fixture tree in a temporary folder, with `ink.dat`'s first point
/// replaced by `1e308`.
fn unipen_tree_with_huge_point() -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("tempdir");
    for sub in ["data", "include"] {
        std::fs::create_dir_all(dir.path().join(sub)).expect("mkdir");
    }
    for name in [
        "include/ink.dat",
        "include/head.doc",
        "data/nested_chars.dat",
    ] {
        std::fs::copy(fixture(&format!("unipen/{name}")), dir.path().join(name)).expect("copy");
    }
    let ink = dir.path().join("include/ink.dat");
    let text = text_of(&ink).replacen("\t10 0", "\t1e308 0", 1);
    assert!(
        text.contains("1e308"),
        "the fixture changed: no `\\t10 0` point"
    );
    std::fs::write(&ink, text).expect("write");
    dir
}

#[test]
fn a_1e308_coordinate_is_refused_naming_file_and_line() {
    let tree = unipen_tree_with_huge_point();
    let top = tree.path().join("data/nested_chars.dat");
    let err = unipen::read_file(&top, &Default::default()).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("ink.dat:") && msg.contains("1e308"), "{msg}");
    assert!(
        matches!(err, Error::Parse { line, .. } if line > 0),
        "{msg}"
    );
    // Lenient reading drops the point line and says where.
    let lenient = unipen::UnipenOptions {
        lenient: true,
        ..Default::default()
    };
    let read = unipen::read_file(&top, &lenient).expect("lenient read");
    assert!(
        read.warnings
            .iter()
            .any(|w| w.contains("ink.dat:") && w.contains("1e308")),
        "{:?}",
        read.warnings
    );
}

#[test]
fn training_on_a_1e308_file_fails_instead_of_writing_half_a_style() {
    let tree = unipen_tree_with_huge_point();
    let out = tree.path().join("style.json");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_autopen"))
        .arg("train")
        .arg(tree.path().join("data/nested_chars.dat"))
        .arg("-o")
        .arg(&out)
        .output()
        .expect("run autopen");
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success(), "train exited 0: {stderr}");
    assert!(stderr.contains("1e308"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!out.exists(), "a style was written");
    // Ink made in memory with absurd coordinates is refused by training itself.
    let mut ink = json::from_str(&json_seed(), Path::new("seed.json")).expect("seed");
    ink.strokes[0].points[0].x = 1e300;
    let err = autopen::style::train::train(&[ink], &Default::default()).unwrap_err();
    assert!(err.to_string().contains("absurdly far"), "{err}");
}

/// Load `style` (a JSON value) and return the error message.
fn style_error(style: &serde_json::Value) -> String {
    match Style::from_json(&style.to_string(), Path::new("style.json")) {
        Ok(_) => "loaded".into(),
        Err(e) => e.to_string(),
    }
}

#[test]
fn every_corrupt_style_field_is_named() {
    let base: serde_json::Value = serde_json::from_str(&style_seed()).expect("seed style");
    assert_eq!(style_error(&base), "loaded");
    let n = base["chars"]["n"]["variants"][0]["ctrl_counts"]
        .as_array()
        .expect("ctrl_counts")
        .iter()
        .map(|c| c.as_u64().unwrap_or(0))
        .sum::<u64>();
    type Edit = fn(&mut serde_json::Value);
    let cases: Vec<(&str, Edit, String)> = vec![
        (
            "zero ctrl_counts",
            |s| s["chars"]["n"]["variants"][0]["ctrl_counts"] = serde_json::json!([0]),
            "character \"n\", variant 0: ctrl_counts[0] is 0".into(),
        ),
        (
            "huge ctrl_counts",
            |s| s["chars"]["n"]["variants"][0]["ctrl_counts"] = serde_json::json!([4000000000u64]),
            "ctrl_counts[0] is 4000000000".into(),
        ),
        (
            "empty ctrl_counts",
            |s| s["chars"]["n"]["variants"][0]["ctrl_counts"] = serde_json::json!([]),
            "ctrl_counts is empty".into(),
        ),
        (
            "empty mean",
            |s| s["chars"]["n"]["variants"][0]["mean"] = serde_json::json!([]),
            format!("character \"n\", variant 0: mean has 0 points, ctrl_counts say {n}"),
        ),
        (
            "empty reference",
            |s| s["chars"]["n"]["variants"][0]["reference"] = serde_json::json!([]),
            format!("reference has 0 points, ctrl_counts say {n}"),
        ),
        (
            "empty variances",
            |s| s["chars"]["n"]["variants"][0]["variances"] = serde_json::json!([]),
            "variances has 0 entries".into(),
        ),
        (
            "negative variance",
            |s| s["chars"]["n"]["variants"][0]["variances"][0] = serde_json::json!(-1.0),
            "variances[0] is -1".into(),
        ),
        (
            "short mode",
            |s| s["chars"]["n"]["variants"][0]["modes"][0] = serde_json::json!([0.5]),
            "modes[0] has 1 numbers".into(),
        ),
        (
            "huge number",
            |s| s["chars"]["n"]["variants"][0]["mean"][1] = serde_json::json!(1e308),
            "mean [1] is 1e308".into(),
        ),
        (
            "no variants",
            |s| s["chars"]["n"]["variants"] = serde_json::json!([]),
            "character \"n\": no variants".into(),
        ),
        (
            "two-letter key",
            |s| {
                let m = s["chars"]["n"].clone();
                s["chars"]["nn"] = m;
            },
            "character \"nn\": the key is not one character".into(),
        ),
        (
            "zero line spacing",
            |s| s["layout"]["line_spacing"]["mean"] = serde_json::json!(0.0),
            "layout: line_spacing.mean is 0".into(),
        ),
        (
            "negative sd",
            |s| s["layout"]["letter_gap"]["sd"] = serde_json::json!(-2.0),
            "layout: letter_gap.sd is -2".into(),
        ),
        (
            "group 9",
            |s| s["cursive"]["start_group"]["n"] = serde_json::json!(9),
            "cursive: start_group of \"n\" is 9".into(),
        ),
        (
            "joined above seen",
            |s| s["cursive"]["overall"] = serde_json::json!({"joined": 5, "seen": 2}),
            "cursive: overall: joined 5 times of 2 seen".into(),
        ),
        (
            "short group table",
            |s| s["cursive"]["groups"] = serde_json::json!([{"joined": 0, "seen": 0}]),
            "cursive: groups has 1 entries".into(),
        ),
        (
            "join to a missing variant",
            |s| {
                s["joins"]["tn"] = serde_json::json!([{"path": [[0.0, 0.0], [0.5, 0.1]], "variant": 99, "beta": []}])
            },
            "join \"tn\", sample 0: variant 99 of 't'".into(),
        ),
        (
            "empty join path",
            |s| s["joins"]["tn"] = serde_json::json!([{"path": [], "variant": 0, "beta": []}]),
            "join \"tn\", sample 0: path is empty".into(),
        ),
        (
            "wrong version",
            |s| s["version"] = serde_json::json!(7),
            "style version 7 is not supported".into(),
        ),
    ];
    for (what, edit, expect) in cases {
        let mut s = base.clone();
        edit(&mut s);
        let msg = style_error(&s);
        assert!(
            msg.starts_with("style.json: ") && msg.contains(&expect),
            "{what}: {msg}"
        );
    }
    // A file without a version is read as the current one and saved with it.
    let mut s = base.clone();
    s.as_object_mut().expect("object").remove("version");
    let style = Style::from_json(&s.to_string(), Path::new("style.json")).expect("no version");
    assert!(
        style
            .to_json()
            .contains(&format!("\"version\":{}", autopen::style::VERSION))
    );
}

#[test]
fn the_shipped_styles_pass_the_checks() {
    for (name, style) in autopen::style::builtin::all().expect("the built-in hands load") {
        let again = Style::from_json(&style.to_json(), Path::new(name)).expect("round trip");
        assert_eq!(again, style, "{name}");
    }
}

/// A data tree with a top file `data/top.dat` holding `text`, a secret file beside the tree
/// and a non-UNIPEN file inside it.
fn include_tree(text: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("tempdir");
    let root = dir.path().join("tree");
    std::fs::create_dir_all(root.join("data")).expect("mkdir");
    std::fs::create_dir_all(root.join("include")).expect("mkdir");
    std::fs::write(dir.path().join("secret.txt"), "TOPSECRET password line\n").expect("write");
    std::fs::write(root.join("include/notes.txt"), "PRIVATE note, not ink\n").expect("write");
    let top = root.join("data/top.dat");
    std::fs::write(&top, text).expect("write");
    (dir, top)
}

#[test]
fn includes_out_of_the_data_are_refused_without_echo() {
    let escapes = [
        ".VERSION 1.0\n.INCLUDE ../../secret.txt\n".to_string(),
        ".VERSION 1.0\n.INCLUDE ../../../../../../../../../../etc/passwd\n".to_string(),
        ".VERSION 1.0\n.INCLUDE /etc/passwd\n".to_string(),
    ];
    for text in &escapes {
        let (_dir, top) = include_tree(text);
        if text.contains("secret") {
            let secret = top
                .parent()
                .and_then(Path::parent)
                .and_then(Path::parent)
                .map(|d| d.join("secret.txt"));
            assert!(secret.is_some_and(|s| s.is_file()));
        }
        let err = unipen::read_file(&top, &Default::default())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("top.dat:2:") && err.contains("leads out of the data"),
            "{err}"
        );
        assert!(
            !err.contains("TOPSECRET") && !err.contains("root:"),
            "{err}"
        );
    }
    // Inside the data but not UNIPEN: refused, its content not quoted.
    let (_dir, top) = include_tree(".VERSION 1.0\n.INCLUDE notes.txt\n");
    let err = unipen::read_file(&top, &Default::default())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("is not a UNIPEN file") && !err.contains("PRIVATE"),
        "{err}"
    );
}

#[test]
fn a_uji_header_of_four_billion_points_fails_quickly() {
    let start = Instant::now();
    for text in [
        "WORD a trn_UJI_W01-01\n  NUMSTROKES 1\n  POINTS 4000000000 # 1 2 3 4\n",
        "WORD a trn_UJI_W01-01\n  NUMSTROKES 1\n  POINTS 18446744073709551615 # 1 2\n",
        "WORD a trn_UJI_W01-01\n  NUMSTROKES 4000000000\n  POINTS 1 # 1 2\n",
        "WORD a trn_UJI_W01-01\n  NUMSTROKES 1\n  POINTS 1 # 1 99999999999\n",
    ] {
        LARGEST.with(|l| l.set(0));
        let err = ujipen::parse(text, Path::new("big.txt"), false).unwrap_err();
        assert!(err.to_string().starts_with("big.txt:"), "{err}");
        assert!(
            LARGEST.with(Cell::get) < 1 << 20,
            "{text}: a large reservation"
        );
    }
    assert!(start.elapsed() < Duration::from_secs(1));
}

/// The built-in `grbl-servo` profile with one `key = value` line replaced.
fn profile_with(key: &str, value: &str) -> String {
    let text =
        text_of(&Path::new(env!("CARGO_MANIFEST_DIR")).join("config/machines/grbl-servo.toml"));
    let mut found = false;
    let out: Vec<String> = text
        .lines()
        .map(|l| {
            if l.split('=').next().is_some_and(|k| k.trim() == key) {
                found = true;
                format!("{key} = {value}")
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(found, "no `{key}` in the profile");
    out.join("\n")
}

#[test]
fn bad_machine_profiles_name_the_key() {
    for (key, value, expect) in [
        (
            "acceleration",
            "[1e-9, 800.0]",
            "motion.acceleration: must be 1 to",
        ),
        ("draw_feed", "nan", "motion.draw_feed"),
        ("travel_feed", "-5.0", "motion.travel_feed"),
        ("width", "1e308", "area.width"),
        ("height", "0.0", "area.height"),
        ("junction_deviation", "inf", "motion.junction_deviation"),
        ("down_dwell", "1e9", "pen.down_dwell"),
        ("down", "[]", "pen.down: needs at least one line"),
        ("up", "[\"M5\\nG0 X0\"]", "pen.up"),
    ] {
        let err = Machine::from_toml(&profile_with(key, value), Path::new("p.toml"))
            .map(|_| ())
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("p.toml:") && err.contains(expect),
            "{key} = {value}: {err}"
        );
    }
}

/// A PNG whose header declares `w × h` pixels of 8-bit grey, with a tiny IDAT.
fn png_declaring(w: u32, h: u32) -> Vec<u8> {
    fn crc32(bytes: &[u8]) -> u32 {
        let mut c = 0xffff_ffffu32;
        for &b in bytes {
            c ^= u32::from(b);
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xedb8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }
    let chunk = |out: &mut Vec<u8>, kind: &[u8], data: &[u8]| {
        out.extend((data.len() as u32).to_be_bytes());
        let mut body = kind.to_vec();
        body.extend(data);
        out.extend(&body);
        out.extend(crc32(&body).to_be_bytes());
    };
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = Vec::new();
    ihdr.extend(w.to_be_bytes());
    ihdr.extend(h.to_be_bytes());
    ihdr.extend([8, 0, 0, 0, 0]);
    chunk(&mut out, b"IHDR", &ihdr);
    // The zlib stream of one row of one pixel: enough for 1 × 1, far too little for more.
    chunk(&mut out, b"IDAT", &[120, 156, 99, 96, 0, 0, 0, 2, 0, 1]);
    chunk(&mut out, b"IEND", &[]);
    out
}

#[test]
fn a_png_declaring_100k_by_100k_pixels_is_refused_before_decoding() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("huge.png");
    std::fs::write(&path, png_declaring(100_000, 100_000)).expect("write");
    LARGEST.with(|l| l.set(0));
    let start = Instant::now();
    let err = Gray::read(&path).unwrap_err().to_string();
    assert!(
        err.contains("huge.png") && err.contains("too large"),
        "{err}"
    );
    assert!(start.elapsed() < Duration::from_secs(1));
    assert!(LARGEST.with(Cell::get) < 64 << 20);
    // A small one with the same structure is read (the builder makes valid PNGs).
    assert!(Gray::decode(&png_declaring(1, 1)).is_ok());
}

#[test]
fn text_that_is_not_utf8_names_its_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("letter.txt");
    std::fs::write(&path, b"Dear Ann,\nthank you\n\xff\xfe for the card\n").expect("write");
    let err = autopen::error::read_text(&path).unwrap_err().to_string();
    assert!(
        err.contains("letter.txt:3:") && err.contains("UTF-8"),
        "{err}"
    );
}

#[test]
fn a_big_unipen_file_reads_in_near_linear_time() {
    // 100,000 one-letter components, each an `i` in 50,000 two-letter words in 100 lines:
    // 7 MB that took 49 s when every letter searched every word and every i every letter.
    let mut text = String::from(".VERSION 1.0\n.X_POINTS_PER_MM 10\n");
    let n = 100_000;
    for _ in 0..n {
        text.push_str(".PEN_DOWN\n 1 2\n 3 4\n");
    }
    for i in 0..n {
        text.push_str(&format!(".SEGMENT CHARACTER {i} OK \"i\"\n"));
    }
    for i in (0..n).step_by(2) {
        text.push_str(&format!(".SEGMENT WORD {i}-{} OK \"ii\"\n", i + 1));
    }
    for i in (0..n).step_by(1000) {
        text.push_str(&format!(".SEGMENT TEXT {i}-{} OK \"line\"\n", i + 999));
    }
    let start = Instant::now();
    let read = unipen::read_str(&text, Path::new("big.dat"), &Default::default()).expect("reads");
    let took = start.elapsed();
    let ink = &read.inks[0];
    assert_eq!(
        (ink.segments.len(), ink.words.len(), ink.lines.len()),
        (n, n / 2, 100)
    );
    assert!(ink.words.iter().all(|w| w.line.is_some()));
    assert!(took < Duration::from_secs(5), "{took:?}");
}
