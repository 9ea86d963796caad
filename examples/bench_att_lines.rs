//! What the AT&T writers' free lines add to their grids (issue 18, "What the lines add").
//!
//! Per writer (`data/2/aga` grid of isolated characters, `data/8/aga` 37–50 lines labelled
//! only by their text), the lines are split alternately: even lines train, odd lines are
//! held back. Two styles are learned as `autopen train` learns them (align, train, borrow
//! what the writer never wrote): **grid** from the grid alone, **lines** from the grid and
//! the even lines. Both write every held-back line's text as one line at their own
//! x-height, and are compared on:
//!
//! 1. characters modelled from at least 3 of the writer's own instances;
//! 2. writer identity (b) of issue 3: every synthesized letter votes for the AT&T writer
//!    whose real letter of the same character is nearest; the real letters are those
//!    aligned in the writer's held-back lines (confident words only, not the grid). Winner
//!    and the true writer's share of the votes;
//! 3. legibility: Tesseract (`--psm 7`) reads every line rendered at 40 px x-height with a
//!    0.08 x-height pen — the writer's own held-back lines (at their aligned words' median
//!    x-height) and both styles' lines — and the character error rate is compared
//!    (case-insensitive, spaces ignored; target: synthesized within 3 points of real);
//! 4. word spacing (mm, median of the gaps between aligned words, along the writer's
//!    slant) and line angle (degrees, Theil–Sen baseline through the lowest points of
//!    baseline letters): learned by each style, measured on the held-back real lines, and
//!    measured on each style's synthesized lines.
//!
//! Run: `AUTOPEN_DATA=/path/to/shared/data cargo run --release --example bench_att_lines`
//! (Tesseract with English data must be installed; `AUTOPEN_VERBOSE=1` prints every
//! reading; `--keep DIR` writes every image read with its text). Takes a few minutes on two cores, mostly Tesseract.

use autopen::ink::Ink;
use autopen::ink::read::{ReadOptions, read_paths};
use autopen::style::Style;
use autopen_eval::legibility::{Tally, line_png, page_strokes};
use autopen_eval::lines::{
    LayoutMeasure, RealLine, WriterCase, chars_with_instances, identity_votes, prepare, real_lines,
    style_x_height_mm, write_texts,
};
use autopen_eval::ocr::{PSM_LINE, read_pngs};
use autopen_eval::{IDENTITY_LETTERS, Votes, real_letters};
use rand::SeedableRng;
use std::path::{Path, PathBuf};
use std::time::Instant;

const AGA: [&str; 9] = [
    "amywldrp", "crlmtchl", "dawnmrsh", "drdvlllb", "elsbthey", "jamesmor", "lzbthwht", "nikkshmn",
    "shrncrtr",
];

/// What is read and measured of one kind of line: the writer's real lines, or a style's.
const KINDS: [&str; 3] = ["real", "grid", "lines"];

/// Everything measured of one writer except the readings.
struct Row {
    case: WriterCase,
    texts: Vec<String>,
    votes: [Votes; 2],
    /// Learned by the grid and lines styles.
    learned: [LayoutMeasure; 2],
    /// Measured on the real, grid-written and lines-written held-back lines.
    measured: [LayoutMeasure; 3],
    /// Tallies of the readings, per kind.
    tally: [Tally; 3],
}

fn read_writer(data: &Path, w: &str) -> autopen::Result<Vec<Ink>> {
    let files = [
        data.join(format!("unipen/data/2/aga/{w}.dat")),
        data.join(format!("unipen/data/8/aga/{w}.dat")),
    ];
    Ok(read_paths(&files, &ReadOptions::default())?.inks)
}

/// The measuring image of a real line and of a written one.
fn real_png(l: &RealLine) -> autopen::Result<Vec<u8>> {
    line_png(&l.strokes, l.x_height_mm)
}

fn written_png(pages: &[Ink], style: &Style) -> autopen::Result<Vec<u8>> {
    line_png(&page_strokes(pages), style_x_height_mm(style))
}

/// One writer's styles, votes and layout; the images to read go to `pngs`, tagged
/// with (row, kind) in `tags`.
fn measure(
    case: WriterCase,
    candidates: &[std::collections::BTreeMap<char, Vec<Vec<autopen::geom::Point>>>],
    fallback: &Style,
    pngs: &mut Vec<(usize, usize, String, Vec<u8>)>,
    row: usize,
) -> autopen::Result<Row> {
    let real = real_lines(&case.held);
    let texts: Vec<String> = real.iter().map(|l| l.text.clone()).collect();
    let slant = case.lines.layout.slant_deg;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let styles = [&case.grid, &case.lines];
    let votes = styles.map(|s| identity_votes(s, &texts, candidates, IDENTITY_LETTERS, &mut rng));
    let mut measured = [LayoutMeasure::of(&case.held, slant); 3];
    for l in &real {
        pngs.push((row, 0, l.text.clone(), real_png(l)?));
    }
    for (k, style) in styles.iter().enumerate() {
        let written = write_texts(style, Some(fallback), &texts, 1)?;
        let pages: Vec<Ink> = written.iter().flatten().cloned().collect();
        measured[k + 1] = LayoutMeasure::of(&pages, slant);
        for (text, p) in texts.iter().zip(&written) {
            pngs.push((row, k + 1, text.clone(), written_png(p, style)?));
        }
    }
    Ok(Row {
        learned: styles.map(LayoutMeasure::learned),
        case,
        texts,
        votes,
        measured,
        tally: Default::default(),
    })
}

fn short(w: &str) -> String {
    w.chars().take(8).collect()
}

fn identity(v: &Votes, me: usize) -> String {
    let winner = v.winner().map_or("-".to_string(), |w| short(AGA[w]));
    let mark = if v.winner() == Some(me) { "" } else { "!" };
    format!("{winner}{mark} {:.0}%", 100.0 * v.share(me))
}

fn print_main(rows: &[Row]) {
    println!(
        "\n| writer | lines train/held | ≥3 inst. grid → lines | identity grid | identity lines | CER real | CER grid | CER lines | lines − real |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for (i, r) in rows.iter().enumerate() {
        let cer = r.tally.clone().map(|t| 100.0 * t.error_rate());
        println!(
            "| {} | {}/{} | {} → {} | {} | {} | {:.1}% | {:.1}% | {:.1}% | {:+.1} |",
            r.case.writer,
            r.case.train_lines,
            r.case.held_lines,
            chars_with_instances(&r.case.grid, 3),
            chars_with_instances(&r.case.lines, 3),
            identity(&r.votes[0], i),
            identity(&r.votes[1], i),
            cer[0],
            cer[1],
            cer[2],
            cer[2] - cer[0]
        );
    }
}

fn print_layout(rows: &[Row]) {
    println!(
        "\nword space mm and line angle °: learned by the style / measured on its written lines, against measured on the held-back real lines"
    );
    println!(
        "| writer | space real | space grid | space lines | angle real | angle grid | angle lines |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    for r in rows {
        let [real, mg, ml] = r.measured;
        let [lg, ll] = r.learned;
        println!(
            "| {} | {:.2} ({} gaps) | {:.2} / {:.2} | {:.2} / {:.2} | {:+.2} ({} lines) | {:+.2} / {:+.2} | {:+.2} / {:+.2} |",
            r.case.writer,
            real.word_space_mm,
            real.spaces,
            lg.word_space_mm,
            mg.word_space_mm,
            ll.word_space_mm,
            ml.word_space_mm,
            real.line_angle_deg,
            real.lines,
            lg.line_angle_deg,
            mg.line_angle_deg,
            ll.line_angle_deg,
            ml.line_angle_deg
        );
    }
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = v.collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// Legibility over all writers: pooled error rates, how many writers meet the target, and
/// which characters make the difference between the styles' lines and the real ones.
fn print_legibility(rows: &[Row]) {
    let n = rows.len();
    let mut pooled: [Tally; 3] = Default::default();
    for r in rows {
        for (p, t) in pooled.iter_mut().zip(&r.tally) {
            p.merge(t);
        }
    }
    let diff = |r: &Row, k: usize| r.tally[k].error_rate() - r.tally[0].error_rate();
    let not_worse = |k: usize| rows.iter().filter(|r| diff(r, k) <= 0.03).count();
    let within = |k: usize| rows.iter().filter(|r| diff(r, k).abs() <= 0.03).count();
    println!(
        "  CER pooled: real {:.1}%, grid {:.1}%, lines {:.1}%; at most 3 points worse than real: grid {}/{n}, lines {}/{n}; within ±3 points: grid {}/{n}, lines {}/{n}",
        100.0 * pooled[0].error_rate(),
        100.0 * pooled[1].error_rate(),
        100.0 * pooled[2].error_rate(),
        not_worse(1),
        not_worse(2),
        within(1),
        within(2)
    );
    for (k, name) in [(1, "grid"), (2, "lines")] {
        let gains: Vec<String> = pooled[k]
            .better_than(&pooled[0], 10)
            .into_iter()
            .map(|(c, a, b, n)| format!("{c} {:.0}%>{:.0}% ({n})", 100.0 * a, 100.0 * b))
            .collect();
        println!(
            "  read right more often in the {name} style's lines than in the real ones: {}",
            gains.join(", ")
        );
    }
    for (k, name) in KINDS.iter().enumerate() {
        let worst: Vec<String> = pooled[k]
            .worst(0.5)
            .into_iter()
            .map(|(c, s)| format!("{c} {:.0}%", 100.0 * s))
            .collect();
        println!(
            "  read right < 50% in context ({name}): {}",
            worst.join(", ")
        );
    }
}

fn print_summary(rows: &[Row]) {
    let n = rows.len();
    let inst = |k: usize| {
        mean(rows.iter().map(|r| {
            chars_with_instances(if k == 0 { &r.case.grid } else { &r.case.lines }, 3) as f64
        }))
    };
    let right = |k: usize| {
        rows.iter()
            .enumerate()
            .filter(|(i, r)| r.votes[k].winner() == Some(*i))
            .count()
    };
    let share = |k: usize| mean(rows.iter().enumerate().map(|(i, r)| r.votes[k].share(i)));
    let off = |f: &dyn Fn(&Row) -> f64| mean(rows.iter().map(f));
    println!("\nsummary over {n} writers:");
    println!(
        "  ≥3 instances: grid {:.1} → lines {:.1} characters (mean)",
        inst(0),
        inst(1)
    );
    println!(
        "  identity: right writer {}/{n} grid, {}/{n} lines; mean own share {:.0}% → {:.0}%",
        right(0),
        right(1),
        100.0 * share(0),
        100.0 * share(1)
    );
    print_legibility(rows);
    println!(
        "  mean |learned − real|: word space grid {:.2} mm, lines {:.2} mm; line angle grid {:.2}°, lines {:.2}°",
        off(&|r| (r.learned[0].word_space_mm - r.measured[0].word_space_mm).abs()),
        off(&|r| (r.learned[1].word_space_mm - r.measured[0].word_space_mm).abs()),
        off(&|r| (r.learned[0].line_angle_deg - r.measured[0].line_angle_deg).abs()),
        off(&|r| (r.learned[1].line_angle_deg - r.measured[0].line_angle_deg).abs()),
    );
    let secs = mean(rows.iter().map(|r| r.case.train_secs));
    let lines = rows.iter().map(|r| r.case.train_lines);
    println!(
        "  aligning and training grid + {}–{} lines: {secs:.2} s per writer (mean)",
        lines.clone().min().unwrap_or(0),
        lines.max().unwrap_or(0)
    );
}

/// `--keep DIR`: where to write every image read and its text, if anywhere.
fn keep_dir() -> autopen::Result<Option<PathBuf>> {
    let mut args = std::env::args().skip(1);
    match (args.next().as_deref(), args.next(), args.next()) {
        (None, _, _) => Ok(None),
        (Some("--keep"), Some(dir), None) => Ok(Some(PathBuf::from(dir))),
        _ => Err(autopen::Error::Invalid(
            "usage: bench_att_lines [--keep DIR]".into(),
        )),
    }
}

/// Write the images and their texts into `dir`, named by writer, kind and number.
fn keep(dir: &Path, pngs: &[(usize, usize, String, Vec<u8>)]) -> autopen::Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| autopen::Error::io(dir, e))?;
    for (i, (row, kind, text, png)) in pngs.iter().enumerate() {
        let name = format!("{}-{}-{i:03}", AGA[*row], KINDS[*kind]);
        autopen::error::write_file(&dir.join(format!("{name}.png")), png)?;
        autopen::error::write_file(&dir.join(format!("{name}.txt")), format!("{text}\n"))?;
    }
    Ok(())
}

fn main() -> autopen::Result<()> {
    let t0 = Instant::now();
    let keep_in = keep_dir()?;
    let Some(data) = autopen_eval::data::shared_data_dir() else {
        println!("the shared handwriting data is missing; set AUTOPEN_DATA");
        return Ok(());
    };
    let fallback = autopen::style::builtin::style()?;
    let mut cases = Vec::new();
    for w in AGA {
        cases.push(prepare(w, &read_writer(&data, w)?)?);
    }
    let candidates: Vec<_> = cases.iter().map(|c| real_letters(&c.held)).collect();
    let mut pngs = Vec::new();
    let mut rows = Vec::new();
    for (i, case) in cases.into_iter().enumerate() {
        rows.push(measure(case, &candidates, &fallback, &mut pngs, i)?);
    }
    let prepared = t0.elapsed().as_secs_f64();
    if let Some(dir) = &keep_in {
        keep(dir, &pngs)?;
    }
    let images: Vec<Vec<u8>> = pngs.iter().map(|p| p.3.clone()).collect();
    let readings = read_pngs(&images, PSM_LINE, 2)?;
    let verbose = std::env::var_os("AUTOPEN_VERBOSE").is_some();
    for ((row, kind, truth, _), reading) in pngs.iter().zip(&readings) {
        if verbose {
            eprintln!("{} {} | {truth} | {reading}", AGA[*row], KINDS[*kind]);
        }
        rows[*row].tally[*kind].add(truth, reading);
    }
    print_main(&rows);
    print_layout(&rows);
    print_summary(&rows);
    let texts: usize = rows.iter().map(|r| r.texts.len()).sum();
    println!(
        "\n{texts} held-back lines, {} images read; wall time {:.0} s ({prepared:.0} s training, writing and measuring, the rest Tesseract)",
        images.len(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
