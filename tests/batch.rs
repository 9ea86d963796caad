//! `autopen batch` (issue 17, item 1): a mail merge from CSV or JSON Lines, each row with
//! its own seed, an envelope per row, the manifest and the contact sheet; the dry run
//! lists every row's problems and writes nothing.

use std::path::Path;
use std::process::Command;

const LETTER: &str = "Dear {title|Friend} {name},\n\nthank you for the lovely letter about {topic}.\n\nWith love, Jo\n";

fn autopen(dir: &Path, args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_autopen"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn manifest(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap()
}

#[test]
fn every_row_gets_its_own_letter_and_envelope_and_the_batch_reproduces() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("letter.txt"), LETTER).unwrap();
    // Two rows with the same fields: their letters must still differ (their own seeds).
    std::fs::write(
        d.join("people.csv"),
        "name,title,address,topic,style,seed\n\
         Ada Lovelace,Countess,\"12 St James Square\nLondon\",engines,,\n\
         Ada Lovelace,Countess,\"12 St James Square\nLondon\",engines,,\n\
         Charles Babbage,,\"1 Dorset Street\nLondon\",\"tables, \"\"logs\"\"\",cursive,\n\
         Mary Somerville,Mrs,Chelsea,the stars,,42\n",
    )
    .unwrap();
    let args = |out: &str| {
        vec![
            "batch",
            "letter.txt",
            "people.csv",
            "-o",
            out,
            "--format",
            "svg,png",
            "--envelope",
            "c6",
            "--return-address",
            "Jo Writer, 3 Lane, Bath",
        ]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>()
    };
    let run = |out: &str| {
        let a = args(out);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let (ok, _, err) = autopen(d, &a);
        assert!(ok, "{err}");
    };
    run("out");
    let m = manifest(&d.join("out"));
    let rows = m["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    assert_eq!(rows[0]["folder"], "0001-ada-lovelace");
    assert_eq!(rows[2]["style"], "cursive");
    assert_eq!(rows[3]["seed"], 42);
    // Lines of the list where each row starts (the address holds a line break).
    let lines: Vec<u64> = rows.iter().map(|r| r["line"].as_u64().unwrap()).collect();
    assert_eq!(lines, vec![2, 4, 6, 8]);
    for r in rows {
        let files = r["files"].as_array().unwrap();
        assert_eq!(files.len(), 4, "{r}");
        for f in files {
            assert!(d.join("out").join(f.as_str().unwrap()).exists(), "{f}");
        }
        assert!(r["characters"].as_u64().unwrap() > 60);
        assert!(r["ink_mm"].as_f64().unwrap() > 300.0);
    }
    let svg =
        |row: &str, f: &str| std::fs::read_to_string(d.join("out").join(row).join(f)).unwrap();
    assert_ne!(
        svg("0001-ada-lovelace", "letter.svg"),
        svg("0002-ada-lovelace", "letter.svg"),
        "two rows with the same text were written with the same shapes"
    );
    assert!(d.join("out/contact.png").exists());
    // The same batch again gives the same bytes.
    run("again");
    for row in [
        "0001-ada-lovelace",
        "0003-charles-babbage",
        "0004-mary-somerville",
    ] {
        for f in ["letter.svg", "envelope.svg"] {
            assert_eq!(
                svg(row, f),
                std::fs::read_to_string(d.join("again").join(row).join(f)).unwrap()
            );
        }
    }
    // A batch folder is not overwritten by accident.
    let a = args("out");
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let (ok, _, err) = autopen(d, &a);
    assert!(!ok && err.contains("--overwrite"), "{err}");
}

#[test]
fn the_envelope_puts_the_address_lower_right_and_the_sender_top_left() {
    use autopen::batch::{Envelope, envelope};
    let style = autopen::style::builtin::style().unwrap();
    let page = autopen::synth::page::PageOptions {
        size_mm: 3.5,
        ..Default::default()
    };
    for kind in [
        Envelope::C6,
        Envelope::C5,
        Envelope::Dl,
        Envelope::Us10,
        Envelope::A6,
    ] {
        let e = envelope::write(
            "Ada Lovelace\n12 St James Square\nLondon SW1",
            Some("Jo Writer\n3 Lane\nBath"),
            kind,
            &style,
            None,
            &page,
            7,
        )
        .unwrap();
        let p = kind.page();
        assert!(p.width > p.height, "{kind:?} is landscape");
        assert_eq!(e.lines.len(), 6, "{kind:?}");
        let b = e.bounds();
        assert!(b.min.x >= 0.0 && b.max.x <= p.width && b.min.y >= 0.0 && b.max.y <= p.height);
        let box_of = |l: &autopen::ink::Span| {
            autopen::geom::polyline::bounds(e.pieces(&l.ranges).into_iter().flatten())
        };
        // Recipient: left edge near 40% of the width, below the middle.
        for l in &e.lines[..3] {
            let r = box_of(l);
            assert!(
                r.min.x > 0.35 * p.width && r.min.y > 0.4 * p.height,
                "{kind:?}: {r:?}"
            );
        }
        // Sender: top-left, clear of the stamp corner.
        for l in &e.lines[3..] {
            let r = box_of(l);
            assert!(
                r.max.x < 0.5 * p.width && r.max.y < 0.45 * p.height,
                "{kind:?}: {r:?}"
            );
        }
    }
}

#[test]
fn the_dry_run_lists_every_rows_problem_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("letter.txt"), LETTER).unwrap();
    let long = "a long story ".repeat(400);
    std::fs::write(
        d.join("people.jsonl"),
        format!(
            "{{\"name\": \"Ada\", \"topic\": \"engines\"}}\n\
             {{\"name\": \"Bob\"}}\n\
             {{\"name\": \"Zoë ☺\", \"topic\": \"smiles\"}}\n\
             \n\
             {{\"name\": \"Cy\", \"topic\": \"{long}\"}}\n\
             {{\"name\": \"Di\", \"topic\": \"maps\", \"paper\": \"b9\"}}\n"
        ),
    )
    .unwrap();
    let (ok, _, err) = autopen(
        d,
        &[
            "batch",
            "letter.txt",
            "people.jsonl",
            "-o",
            "out",
            "--dry-run",
            "--max-pages",
            "1",
        ],
    );
    assert!(!ok);
    let problems: Vec<&str> = err.lines().filter(|l| l.contains("row ")).collect();
    assert_eq!(problems.len(), 4, "{err}");
    assert!(
        problems[0].contains("row 2 (line 2)") && problems[0].contains("{topic}"),
        "{err}"
    );
    assert!(
        problems[1].contains("row 3 (line 3)") && problems[1].contains('☺'),
        "{err}"
    );
    assert!(
        problems[2].contains("row 4 (line 5)") && problems[2].contains("--max-pages"),
        "{err}"
    );
    assert!(
        problems[3].contains("row 5 (line 6)") && problems[3].contains("b9"),
        "{err}"
    );
    assert!(err.contains("4 of 5 rows"), "{err}");
    assert!(!d.join("out").exists(), "the dry run wrote");
    // Without the dry run, the same problems stop the batch before anything is written.
    let (ok, _, err) = autopen(d, &["batch", "letter.txt", "people.jsonl", "-o", "out"]);
    assert!(!ok && err.contains("nothing written"), "{err}");
    assert!(!d.join("out").exists());
}

/// Every character of a written ink's segments, in order.
fn written_text(path: &Path) -> String {
    let ink: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    ink["segments"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["kind"] == "char")
        .filter_map(|s| s["text"].as_str())
        .collect()
}

#[test]
fn a_row_with_real_names_is_written_whole_in_a_transliterated_folder() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("letter.txt"),
        "Liebe {name},\nviele Grüße aus Łódź!\n",
    )
    .unwrap();
    std::fs::write(
        d.join("people.csv"),
        "name,address\nZoë Müller,\"Hauptstraße 5\nGöttingen\"\n",
    )
    .unwrap();
    let (ok, out, err) = autopen(
        d,
        &[
            "batch",
            "letter.txt",
            "people.csv",
            "-o",
            "out",
            "--format",
            "json",
            "--envelope",
            "dl",
        ],
    );
    assert!(ok, "{out}\n{err}");
    let folder = d.join("out/0001-zoe-muller");
    assert!(
        folder.is_dir(),
        "{:?}",
        std::fs::read_dir(d.join("out"))
            .unwrap()
            .collect::<Vec<_>>()
    );
    let letter: String = written_text(&folder.join("letter.json"));
    assert_eq!(letter, "LiebeZoëMüller,vieleGrüßeausŁódź!");
    let envelope = written_text(&folder.join("envelope.json"));
    assert_eq!(envelope, "ZoëMüllerHauptstraße5Göttingen");
}

#[test]
fn a_rows_letter_and_envelope_problems_are_listed_together_with_the_closest_column() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("letter.txt"), "Dear {nmae}, ☺\n").unwrap();
    std::fs::write(d.join("address.txt"), "{name}\n{adress}\n").unwrap();
    std::fs::write(d.join("people.csv"), "name,address\nZoë Müller,Göttingen\n").unwrap();
    let (ok, _, err) = autopen(
        d,
        &[
            "batch",
            "letter.txt",
            "people.csv",
            "-o",
            "out",
            "--dry-run",
            "--envelope",
            "dl",
            "--address",
            "address.txt",
        ],
    );
    assert!(!ok);
    assert!(
        err.contains("letter: no value for {nmae} (did you mean {name}?)"),
        "{err}"
    );
    assert!(
        err.contains("envelope: no value for {adress} (did you mean {address}?)"),
        "{err}"
    );
    // With the placeholders right, the letter's missing character and the envelope's are
    // both listed.
    std::fs::write(d.join("letter.txt"), "Dear {name}, ☺\n").unwrap();
    std::fs::write(d.join("address.txt"), "{name} ✉\n{address}\n").unwrap();
    let (ok, _, err) = autopen(
        d,
        &[
            "batch",
            "letter.txt",
            "people.csv",
            "-o",
            "out",
            "--dry-run",
            "--envelope",
            "dl",
            "--address",
            "address.txt",
        ],
    );
    assert!(!ok);
    let problems: Vec<&str> = err.lines().filter(|l| l.contains("row 1")).collect();
    assert_eq!(problems.len(), 2, "{err}");
    assert!(
        problems[0].contains("letter:") && problems[0].contains('☺'),
        "{err}"
    );
    assert!(
        problems[1].contains("envelope:") && problems[1].contains('✉'),
        "{err}"
    );
    assert!(err.contains("1 of 1 rows"), "{err}");
}
