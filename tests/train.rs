//! Training on the real UNIPEN data: every developers' writer, the style file round trip,
//! the joins learned, and the CLI's bad-input messages.

use autopen::ink::read::{ReadOptions, read_paths};
use autopen::style::Style;
use autopen::style::train::{HandChoice, TrainOptions, train};
use std::path::Path;

/// Writers with isolated characters and segmented words (shared data README).
const WRITERS: [&str; 8] = [
    "hykim", "jhjung", "jhkim", "ktum", "scoh", "yklyu", "ykryu", "yslee",
];
/// Of those, the ones who join most of their letters.
const JOINERS: [&str; 4] = ["jhjung", "jhkim", "scoh", "hykim"];

fn style_of(data: &Path, writer: &str, hand: HandChoice) -> Style {
    let loaded = read_paths(
        &[data.join("unipen/data")],
        &ReadOptions {
            writer: Some(writer.into()),
            ..Default::default()
        },
    )
    .unwrap();
    train(
        &loaded.inks,
        &TrainOptions {
            hand,
            ..Default::default()
        },
    )
    .unwrap()
}

#[test]
fn every_writer_gets_a_model_of_every_lower_case_letter() {
    let Some(data) =
        autopen_eval::data::for_test("every_writer_gets_a_model_of_every_lower_case_letter")
    else {
        return;
    };
    for w in WRITERS {
        let style = style_of(&data, w, HandChoice::Both);
        let missing: String = ('a'..='z').filter(|c| !style.has(*c)).collect();
        // yslee's single isolated session is incomplete, but the words fill it in.
        assert!(missing.is_empty(), "{w} lacks {missing}");
        assert!(
            style.sources.iter().all(|s| s.license == "CC BY 4.0"),
            "{w}: license not recorded"
        );
        for (c, m) in &style.chars {
            for v in &m.variants {
                assert_eq!(v.reference.len(), v.ctrl_total(), "{w} {c}");
                assert_eq!(v.coords.len(), v.count, "{w} {c}");
                assert!(v.explained > 0.0 && v.explained <= 1.0 + 1e-9, "{w} {c}");
                assert!(
                    v.modes.len() - v.lent_modes < v.count.max(1),
                    "{w} {c}: more modes learned than samples - 1"
                );
                // Only a variant of too few samples to vary by itself borrows the hand's
                // variation, and it always does (it would repeat its sample otherwise).
                let sparse = v.count < autopen::style::spread::MIN_VARIANT_COUNT;
                let no_own = v.modes.len() == v.lent_modes;
                assert_eq!(
                    v.lent_modes > 0,
                    sparse || no_own,
                    "{w} {c}: {} lent",
                    v.lent_modes
                );
                assert!(v.lent_modes <= 4 && v.coords.iter().all(|a| a.len() == v.modes.len()));
            }
        }
        if JOINERS.contains(&w) {
            assert!(
                style.cursive.joined_pairs() >= 30,
                "{w}: only {} joined pairs",
                style.cursive.joined_pairs()
            );
            // P_data comes from the pairs seen; pairs never seen fall back to their groups.
            use autopen::style::joins::ProbabilitySource;
            let (key, count) = style
                .cursive
                .pairs
                .iter()
                .max_by_key(|(_, c)| (c.joined, c.seen))
                .unwrap();
            let mut k = key.chars();
            let (a, b) = (k.next().unwrap(), k.next().unwrap());
            let (p, src) = style.cursive.probability(a, b);
            assert_eq!(src, ProbabilitySource::Data);
            assert!((p - count.joined as f64 / count.seen as f64).abs() < 1e-12);
            assert!(p > 0.5, "{w}: its most joined pair {key} has P = {p}");
            let (_, src) = style.cursive.probability('q', 'z');
            assert_ne!(src, ProbabilitySource::Data, "{w}: qz was never written");
            assert!(!style.joins.is_empty(), "{w}: no joining trajectories kept");
        }
    }
}

#[test]
fn printed_and_cursive_sessions_are_kept_apart() {
    let Some(data) = autopen_eval::data::for_test("printed_and_cursive_sessions_are_kept_apart")
    else {
        return;
    };
    use autopen::style::model::Origin;
    let both = style_of(&data, "scoh", HandChoice::Both);
    let printed = style_of(&data, "scoh", HandChoice::Printed);
    let a = both.char_model('a').unwrap();
    assert!(a.variants.iter().any(|v| v.origin == Origin::Printed));
    assert!(a.variants.iter().any(|v| v.origin == Origin::Cursive));
    let a = printed.char_model('a').unwrap();
    assert!(a.variants.iter().all(|v| v.origin != Origin::Cursive));
}

#[test]
fn the_style_file_round_trips_exactly() {
    let Some(data) = autopen_eval::data::for_test("the_style_file_round_trips_exactly") else {
        return;
    };
    let style = style_of(&data, "jhkim", HandChoice::Both);
    let json = style.to_json();
    let back = Style::from_json(&json, Path::new("jhkim.json")).unwrap();
    assert!(back == style, "the style changed in the round trip");
    assert_eq!(back.to_json(), json);
}

#[test]
fn bad_style_files_name_the_file_and_line() {
    let e = Style::from_json(
        "{\"format\": \"autopen-style\",\n \"version\": 1,\n \"name\": 3}",
        Path::new("s.json"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("s.json:"), "{e}");
    let e = Style::from_json(
        "{\"format\": \"autopen-ink\", \"version\": 1}",
        Path::new("i.json"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("not an autopen-style"), "{e}");
}

#[test]
fn the_cli_reports_bad_training_input_in_one_line() {
    let exe = env!("CARGO_BIN_EXE_autopen");
    let dir = std::env::temp_dir().join(format!("autopen-train-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("garbled.dat");
    std::fs::write(
        &bad,
        ".VERSION 1.0\n.COORD X Y\n.PEN_DOWN\n12 x7\n.PEN_UP\n",
    )
    .unwrap();
    let out = std::process::Command::new(exe)
        .args([
            "train",
            bad.to_str().unwrap(),
            "-o",
            dir.join("s.json").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("garbled.dat:4"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn word_spaces_and_line_angles_are_learned_from_lines_of_text_and_written() {
    let Some(data) = autopen_eval::data::for_test(
        "word_spaces_and_line_angles_are_learned_from_lines_of_text_and_written",
    ) else {
        return;
    };
    use autopen::synth::page::PageOptions;
    use autopen::synth::{WriteOptions, write};
    // A UNIPEN contributor's texts: letters (category 3), words (7) and lines (8).
    let unipen = data.join("unipen/data");
    let texts_of = |contributor: &str, writer: &str| {
        let paths = ["3", "7", "8"].map(|c| unipen.join(c).join(contributor));
        let opts = ReadOptions {
            writer: Some(writer.into()),
            ..ReadOptions::default()
        };
        let loaded = read_paths(&paths, &opts).unwrap();
        train(&loaded.inks, &TrainOptions::default()).unwrap()
    };
    // What a contributor's lines must show: at least `spaces` word spaces with their mean in
    // `range` (x-heights), and the angle of `lines` lines.
    let check =
        |name: &str, writer: &str, spaces: usize, range: std::ops::Range<f64>, lines: usize| {
            let style = texts_of(name, writer);
            let l = &style.layout;
            println!(
                "{name}: word space {:?}, line angle {:?}, word slope {:?}",
                l.word_space, l.line_angle_deg, l.word_slope_deg
            );
            assert!(l.word_space.n >= spaces, "{name}: {:?}", l.word_space);
            assert!(
                range.contains(&l.word_space.mean),
                "{name}: {:?}",
                l.word_space
            );
            assert_eq!(l.line_angle_deg.n, lines, "{name}");
            assert!(l.line_angle_deg.mean.abs() < 3.0 && l.line_angle_deg.sd < 3.0);
            style
        };
    // The ART writer wrote 13 lines of printed text (71 words). Every space between two
    // words of a line is measured (58 of them), wide as this writer's printing is (about two
    // and a half x-heights against the default's 1.1).
    let style = check("art", "writer01", 50, 1.8..3.2, 13);
    let l = &style.layout;
    // The CEDAR writer joins many letters: 3 lines, 21 words, the space measured between
    // the words' whole ink (joins included), as the page places words.
    check("ceb", "sb1210", 15, 1.0..3.0, 3);
    // A kai writer wrote one word per box: nothing to measure, and the defaults say so.
    let scoh = style_of(&data, "scoh", HandChoice::Both);
    assert_eq!(
        (scoh.layout.word_space.n, scoh.layout.line_angle_deg.n),
        (0, 0)
    );
    // The page spaces words as the writer does.
    let text = "the quick brown fox jumps over the lazy dog and then goes home to sleep \
                while the sun sets over the hills and a cold wind blows down the valley \
                where the old mill stands by the river that runs to the sea far away";
    let size = 3.0;
    let pages = write(
        text,
        &style,
        None,
        &WriteOptions {
            seed: 3,
            page: PageOptions {
                size_mm: size,
                ..PageOptions::default()
            },
        },
    )
    .unwrap();
    let spaces: Vec<f64> = pages
        .iter()
        .flat_map(|p| autopen_eval::word_spaces_mm(p, style.layout.slant_deg))
        .map(|mm| mm / size)
        .collect();
    let mean = spaces.iter().sum::<f64>() / spaces.len() as f64;
    println!("{} spaces written, mean {mean:.2} x-heights", spaces.len());
    assert!(spaces.len() >= 30, "{}", spaces.len());
    assert!(
        (mean / l.word_space.mean - 1.0).abs() < 0.15,
        "written {mean:.2}, learned {:.2}",
        l.word_space.mean
    );
}

#[test]
fn train_reads_scanned_sheet_pages_directly() {
    // The README's `autopen train page1.png page2.jpg … -o me.json`: pages of the default
    // sample sheet, their boxes filled with a writer's isolated characters, scanned (the
    // simulator: a flatbed scan's tilt, blur, noise and JPEG-like grain), and trained on
    // in one command, mixed with nothing else.
    let Some(data) = autopen_eval::data::for_test("train_reads_scanned_sheet_pages_directly")
    else {
        return;
    };
    use autopen::scan::layout::{Paper, SheetLayout};
    use autopen_eval::simulate::{ScanSim, fill_page, scan_page};
    use rand::SeedableRng;
    let loaded = read_paths(
        &[data.join("unipen/data")],
        &ReadOptions {
            writer: Some("ElsbthEy".into()),
            ..ReadOptions::default()
        },
    )
    .unwrap();
    let dir = std::env::temp_dir().join(format!("autopen-train-scan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sheet = SheetLayout::new(Paper::A4);
    let mut pages = Vec::new();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for page in &sheet.pages {
        let ink = fill_page(page, &loaded.inks, 1.2);
        if ink.segments.is_empty() {
            continue;
        }
        let img = scan_page(page, Some(&ink), &ScanSim::default(), &mut rng).unwrap();
        let p = dir.join(format!("page-{}.png", page.number));
        std::fs::write(&p, img.to_png().unwrap()).unwrap();
        pages.push(p);
    }
    assert!(pages.len() >= 2, "the boxes fill at least two pages");
    let style_path = dir.join("me.json");
    let debug = dir.join("debug");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_autopen"))
        .arg("train")
        .args(&pages)
        .args(["-o", style_path.to_str().unwrap(), "--debug"])
        .arg(&debug)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("scanned page(s)"), "{err}");
    let style = Style::load(&style_path).unwrap();
    let own = style
        .chars
        .values()
        .filter(|m| m.borrowed.is_none())
        .count();
    // a-z, A-Z and 0-9 were asked for: nearly all are the writer's own.
    assert!(own >= 55, "{own} characters of the writer's own");
    // --debug: the stages of every page.
    assert!(debug.join("page-1").join("page1-binarized.png").is_file());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn train_preview_draws_the_pangram_above_the_writers_own_words_and_says_what_was_enough() {
    let Some(data) = autopen_eval::data::for_test("train_preview") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("preview.png");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_autopen"))
        .arg("train")
        .arg(data.join("unipen/data"))
        .args(["--writer", "0", "-o"])
        .arg(dir.path().join("0.json"))
        .arg("--preview")
        .arg(&png)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("and 12 of the writer's own words below it"),
        "{stdout}"
    );
    // Writer 0 has letters, words and lines: enough; the summary says where every layout
    // statistic came from.
    assert!(stdout.contains("input: enough"), "{stdout}");
    assert!(stdout.contains("layout learned: letter gap"), "{stdout}");
    assert!(stdout.contains("defaulted: line spacing"), "{stdout}");
    // Ink in the pangram's part of the picture and in the words' part below, the words
    // set in rows (no more than a few rows of overlap-free ink: ink rows are separated).
    let img = image::open(&png).unwrap().to_luma8();
    let (w, h) = img.dimensions();
    let dark_rows: Vec<bool> = (0..h)
        .map(|y| (0..w).any(|x| img.get_pixel(x, y)[0] < 128))
        .collect();
    let inked = |a: u32, b: u32| (a..b).filter(|&y| dark_rows[y as usize]).count();
    assert!(inked(0, h / 4) > 0, "no pangram at the top");
    assert!(inked(3 * h / 4, h) > 0, "no words at the bottom");
    // Blank bands between the rows: the words do not run into each other.
    let bands = dark_rows.windows(2).filter(|p| p[0] && !p[1]).count();
    assert!(bands >= 4, "{bands} separate bands of ink");
}

#[test]
fn train_says_plainly_when_the_input_was_not_enough() {
    let Some(data) = autopen_eval::data::for_test("train_not_enough") else {
        return;
    };
    // A kai writer's boxed words have no lines: word spaces and line angles are defaults.
    let style = style_of(&data, "jhkim", HandChoice::default());
    let text = autopen::style::summary::summary(&style);
    assert!(text.contains("input: NOT ENOUGH"), "{text}");
    assert!(text.contains("no lines of several words"), "{text}");
    assert!(
        autopen::style::summary::verdict(&style).len() == 1,
        "{text}"
    );
}
