//! The legibility benchmark (issue 15): an OCR engine (Tesseract) reads what autopen writes.
//!
//! 1. **Hands**: every built-in hand (and every style file given with `--style PATH`) writes
//!    the benchmark's sentences ([`autopen_eval::legibility::SENTENCES`]: every capital,
//!    digit and the common punctuation) as one line each, over several seeds; the reading's
//!    character error rate (case-insensitive, spaces ignored) is printed per hand with its
//!    median over the sentences, and the required characters read right less than half the
//!    time in context.
//! 2. **Writers**: per shared writer with segmented words, a style trained on the isolated
//!    characters and every other word writes the held-out words' texts; the writer's own
//!    held-out words are rendered the same way; both are read word by word. The two rates
//!    are printed side by side.
//!
//! 3. **Names** (`--names`, alone): every hand (and style file) writes names and addresses
//!    from eleven languages with their diacritics
//!    ([`autopen_eval::legibility::NAMES`]), without `--missing`, and the 22 plain
//!    sentences, both read with Tesseract's eng+deu+fra+spa data; printed per hand: both
//!    error rates and their difference (issue 27 asks the names to read no worse than the
//!    plain sentences + 5 points), the letters with diacritics read right less than half
//!    the time, and how often each of `? ! ( ) : ' "` is read right in the plain sentences
//!    (issue 27: at least 80%).
//!
//! Images are autopen's own renderer at 40 px x-height with a 0.08 x-height black pen.
//!
//! Run: `cargo run --release --example bench_legibility -- [--seeds N] [--psm N]
//! [--style PATH]... [--hand NAME]... [--hands-only] [--writers-only] [--names] [--keep DIR]`. Tesseract must be
//! installed (`apt-get install tesseract-ocr tesseract-ocr-eng`); it is not part of
//! `cargo test`. With `AUTOPEN_VERBOSE` set, every reading is printed beside its text.

use autopen::ink::read::{ReadOptions, read_paths};
use autopen::style::Style;
use autopen::style::samples::extract;
use autopen::style::train::{TrainOptions, train};
use autopen_eval::legibility::{
    NAME_LANGUAGES, NAMES, SENTENCES, Tally, WRITTEN_LINE_X_HEIGHT, line_png, required_chars,
    written_line,
};
use autopen_eval::split_writer;
use std::path::{Path, PathBuf};

/// Writers of the shared data with segmented words.
const WRITERS: [&str; 12] = [
    "hykim", "jhjung", "jhkim", "ktum", "scoh", "yklyu", "ykryu", "yslee", "jspark", "kclee",
    "writer08", "writer01",
];

struct Args {
    seeds: u64,
    psm: u32,
    styles: Vec<PathBuf>,
    hands: bool,
    writers: bool,
    keep: Option<PathBuf>,
    names: bool,
    /// Built-in hands to measure (`--hand NAME`, repeatable); empty: all of them.
    only: Vec<String>,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        seeds: 3,
        psm: 7,
        styles: Vec::new(),
        hands: true,
        writers: true,
        keep: None,
        names: false,
        only: Vec::new(),
    };
    let mut it = std::env::args().skip(1);
    while let Some(arg) = it.next() {
        let mut value = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match arg.as_str() {
            "--seeds" => a.seeds = value("--seeds")?.parse().map_err(|e| format!("{e}"))?,
            "--psm" => a.psm = value("--psm")?.parse().map_err(|e| format!("{e}"))?,
            "--style" => a.styles.push(PathBuf::from(value("--style")?)),
            "--keep" => a.keep = Some(PathBuf::from(value("--keep")?)),
            "--hand" => a.only.push(value("--hand")?),
            "--hands-only" => a.writers = false,
            "--writers-only" => a.hands = false,
            "--names" => {
                a.names = true;
                a.hands = false;
                a.writers = false;
            }
            other => return Err(format!("unknown argument {other:?}")),
        }
    }
    Ok(a)
}

/// One image to read and the text it shows.
struct Job {
    group: String,
    truth: String,
    png: Vec<u8>,
}

/// Read every job's image with Tesseract ([`autopen_eval::ocr::read_pngs`], two at a
/// time); returns the readings in order. With `keep`, every image is saved there beside
/// its text; with `AUTOPEN_VERBOSE` set, every reading is printed beside its text.
fn read_all(jobs: &[Job], psm: u32, keep: Option<&Path>) -> Result<Vec<String>, String> {
    read_all_in(jobs, psm, keep, "eng")
}

/// [`read_all`] with Tesseract's data for `languages`.
fn read_all_in(
    jobs: &[Job],
    psm: u32,
    keep: Option<&Path>,
    languages: &str,
) -> Result<Vec<String>, String> {
    let pngs: Vec<Vec<u8>> = jobs.iter().map(|j| j.png.clone()).collect();
    let readings =
        autopen_eval::ocr::read_pngs_in(&pngs, psm, 2, languages).map_err(|e| e.to_string())?;
    if let Some(k) = keep {
        std::fs::create_dir_all(k).map_err(|e| e.to_string())?;
        for (i, job) in jobs.iter().enumerate() {
            let name: String = job
                .group
                .chars()
                .map(|c| if c.is_alphanumeric() { c } else { '_' })
                .collect();
            let _ = std::fs::write(k.join(format!("{name}-{i}.png")), &job.png);
            let _ = std::fs::write(
                k.join(format!("{name}-{i}.txt")),
                format!("{}\n", job.truth),
            );
        }
    }
    if std::env::var_os("AUTOPEN_VERBOSE").is_some() {
        for (job, text) in jobs.iter().zip(&readings) {
            eprintln!("{} | {} | {}", job.group, job.truth, text);
        }
    }
    Ok(readings)
}

/// The hands to measure: the built-in ones (those named in `only`, all when it is empty;
/// `--hand none` names none), then the given style files.
fn hands(
    only: &[String],
    extra: &[PathBuf],
) -> Result<Vec<(String, Style)>, Box<dyn std::error::Error>> {
    let mut out = Vec::new();
    for (name, style) in autopen::style::builtin::all()? {
        if only.is_empty() || only.iter().any(|o| o == name) {
            out.push((name.to_string(), style));
        }
    }
    for p in extra {
        // As `autopen write --style PATH` loads it: with the letters it composes.
        let style = autopen::style::builtin::load_spec(&p.to_string_lossy())?;
        out.push((p.display().to_string(), style));
    }
    Ok(out)
}

fn hand_jobs(
    hands: &[(String, Style)],
    fallback: &Style,
    seeds: u64,
) -> Result<Vec<Job>, Box<dyn std::error::Error>> {
    let mut jobs = Vec::new();
    for (name, style) in hands {
        for seed in 1..=seeds {
            for text in SENTENCES {
                let strokes = written_line(text, style, Some(fallback), seed)?;
                jobs.push(Job {
                    group: name.clone(),
                    truth: text.to_string(),
                    png: line_png(&strokes, WRITTEN_LINE_X_HEIGHT)?,
                });
            }
        }
    }
    Ok(jobs)
}

fn print_hands(jobs: &[Job], readings: &[String], names: &[String]) {
    println!(
        "## Hands: {} sentences, every capital, digit and .,;:!?'\"-()/&@",
        SENTENCES.len()
    );
    println!();
    println!(
        "| hand | CER (all) | median per sentence | required characters read right < 50% in context |"
    );
    println!("| --- | --- | --- | --- |");
    for name in names {
        let mut t = Tally::default();
        for (j, r) in jobs.iter().zip(readings) {
            if &j.group == name {
                t.add(&j.truth, r);
            }
        }
        let req = required_chars();
        let worst: Vec<String> = t
            .worst(0.5)
            .into_iter()
            .filter(|(c, _)| req.contains(c))
            .map(|(c, s)| format!("{c} {:.0}%", 100.0 * s))
            .collect();
        println!(
            "| {name} | {:.1}% | {:.1}% | {} |",
            100.0 * t.error_rate(),
            100.0 * t.median_rate(),
            if worst.is_empty() {
                "none".to_string()
            } else {
                worst.join(", ")
            }
        );
    }
    println!();
}

fn writer_jobs(
    fallback: &Style,
    seeds: u64,
) -> Result<(Vec<Job>, Vec<String>), Box<dyn std::error::Error>> {
    let data = autopen_eval::data::shared_data_dir()
        .ok_or("the shared data folder was not found (set AUTOPEN_DATA)")?;
    let loaded = read_paths(&[data.join("unipen/data")], &ReadOptions::default())?;
    let mut jobs = Vec::new();
    let mut names = Vec::new();
    for w in WRITERS {
        let split = split_writer(w, &loaded.inks);
        if split.held.is_empty() {
            continue;
        }
        let style = train(&split.train, &TrainOptions::default())?;
        let held = extract(&split.held);
        names.push(w.to_string());
        for word in &held.words {
            let text: String = word.text.chars().filter(|c| !c.is_whitespace()).collect();
            // Words of one character are a poor test (the OCR misreads even clean print
            // alone); words with characters neither style writes cannot be compared.
            if text.chars().count() < 2 || text.chars().any(|c| !style.has(c) && !fallback.has(c)) {
                continue;
            }
            jobs.push(Job {
                group: format!("{w}/real"),
                truth: text.clone(),
                png: line_png(&word.points, 1.0)?,
            });
            for seed in 1..=seeds {
                let strokes = written_line(&text, &style, Some(fallback), seed)?;
                jobs.push(Job {
                    group: format!("{w}/ours"),
                    truth: text.clone(),
                    png: line_png(&strokes, WRITTEN_LINE_X_HEIGHT)?,
                });
            }
        }
    }
    Ok((jobs, names))
}

fn print_writers(jobs: &[Job], readings: &[String], names: &[String]) {
    println!("## Writers: held-out words, the writer's own against a style trained on the rest");
    println!();
    println!(
        "| writer | words | real: CER | ours: CER | ours − real | real median | ours median |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    for name in names {
        let tally = |kind: &str| {
            let mut t = Tally::default();
            for (j, r) in jobs.iter().zip(readings) {
                if j.group == format!("{name}/{kind}") {
                    t.add(&j.truth, r);
                }
            }
            t
        };
        let (real, ours) = (tally("real"), tally("ours"));
        println!(
            "| {name} | {} | {:.1}% | {:.1}% | {:+.1} | {:.1}% | {:.1}% |",
            real.rates.len(),
            100.0 * real.error_rate(),
            100.0 * ours.error_rate(),
            100.0 * (ours.error_rate() - real.error_rate()),
            100.0 * real.median_rate(),
            100.0 * ours.median_rate()
        );
    }
    println!();
}

/// The names section's images: per hand and seed, every name (without a fallback: every
/// hand must write them itself) and every plain sentence, grouped `hand|names` and
/// `hand|plain`.
fn name_jobs(
    hands: &[(String, Style)],
    seeds: u64,
) -> Result<Vec<Job>, Box<dyn std::error::Error>> {
    let mut jobs = Vec::new();
    for (name, style) in hands {
        for seed in 1..=seeds {
            let sets = [("names", &NAMES[..]), ("plain", &SENTENCES[..])];
            for (set, texts) in sets {
                for text in texts {
                    let strokes = written_line(text, style, None, seed)?;
                    jobs.push(Job {
                        group: format!("{name}|{set}"),
                        truth: text.to_string(),
                        png: line_png(&strokes, WRITTEN_LINE_X_HEIGHT)?,
                    });
                }
            }
        }
    }
    Ok(jobs)
}

/// The marks issue 27 asks to be read right in context at least 80% of the time.
const MARKS: [char; 7] = ['?', '!', '(', ')', ':', '\'', '"'];

fn print_names(jobs: &[Job], readings: &[String], names: &[String]) {
    println!(
        "## Names: {} names and addresses from eleven languages against the {} plain sentences, both read with {NAME_LANGUAGES}",
        NAMES.len(),
        SENTENCES.len()
    );
    println!();
    let marks: Vec<String> = MARKS.iter().map(|c| format!("{c}")).collect();
    println!(
        "| hand | CER names | CER plain | names − plain | letters with diacritics read right < 50% | {} |",
        marks.join(" | ")
    );
    println!(
        "| --- | --- | --- | --- | --- |{}",
        " --- |".repeat(MARKS.len())
    );
    for name in names {
        let tally = |set: &str| {
            let mut t = Tally::default();
            for (j, r) in jobs.iter().zip(readings) {
                if j.group == format!("{name}|{set}") {
                    t.add(&j.truth, r);
                }
            }
            t
        };
        let (n, p) = (tally("names"), tally("plain"));
        let worst: Vec<String> = n
            .worst(0.5)
            .into_iter()
            .filter(|(c, _)| !c.is_ascii())
            .map(|(c, s)| format!("{c} {:.0}%", 100.0 * s))
            .collect();
        let marks: Vec<String> = MARKS
            .iter()
            .map(|c| match p.per_char.get(c) {
                Some(&(ok, k)) => format!("{:.0}%", 100.0 * ok as f64 / k.max(1) as f64),
                None => "–".into(),
            })
            .collect();
        println!(
            "| {name} | {:.1}% | {:.1}% | {:+.1} | {} | {} |",
            100.0 * n.error_rate(),
            100.0 * p.error_rate(),
            100.0 * (n.error_rate() - p.error_rate()),
            if worst.is_empty() {
                "none".to_string()
            } else {
                worst.join(", ")
            },
            marks.join(" | ")
        );
    }
    println!();
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = parse_args()?;
    let t0 = std::time::Instant::now();
    let fallback = autopen::style::builtin::style()?;
    if args.hands {
        let hands = hands(&args.only, &args.styles)?;
        let names: Vec<String> = hands.iter().map(|(n, _)| n.clone()).collect();
        let jobs = hand_jobs(&hands, &fallback, args.seeds)?;
        let readings = read_all(&jobs, args.psm, args.keep.as_deref())?;
        print_hands(&jobs, &readings, &names);
    }
    if args.names {
        let hands = hands(&args.only, &args.styles)?;
        let names: Vec<String> = hands.iter().map(|(n, _)| n.clone()).collect();
        let jobs = name_jobs(&hands, args.seeds)?;
        let readings = read_all_in(&jobs, args.psm, args.keep.as_deref(), NAME_LANGUAGES)?;
        print_names(&jobs, &readings, &names);
    }
    if args.writers {
        let (jobs, names) = writer_jobs(&fallback, args.seeds)?;
        let readings = read_all(&jobs, args.psm, args.keep.as_deref())?;
        print_writers(&jobs, &readings, &names);
    }
    println!(
        "tesseract --psm {}, {} seeds, {:.0} s",
        args.psm,
        args.seeds,
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
