//! `autopen train` and `autopen style show`.

use crate::cli::values::{HandChoice, InputFormat};
use autopen::error::{Error, Result};
use autopen::ink::read::ReadOptions;
use autopen::style::model::ModelOptions;
use autopen::style::train::{TrainOptions, train};
use std::path::PathBuf;

/// Arguments of `autopen train`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Example (the shared UNIPEN data):\n  autopen train ../shared/data/unipen/data --writer scoh -o scoh.json\n\nPaths may be files or folders (searched recursively). UNIPEN category files that\nannotate the same ink (isolated characters, letters in words, words) are merged."
)]
pub struct TrainArgs {
    /// Sample files or folders: UNIPEN .dat, UJI Pen Characters text, autopen-ink JSON,
    /// InkML, SVG (a notes app's strokes, or a sample sheet filled on a tablet), or scanned
    /// sample-sheet pages (PNG/JPEG, from `autopen sheet`).
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    /// Where to write the style (autopen-style JSON).
    #[arg(short, long, value_name = "STYLE.json")]
    pub output: PathBuf,
    /// Train on this writer only (UNIPEN .WRITER_ID, UJI writer such as W01).
    #[arg(long, value_name = "ID")]
    pub writer: Option<String>,
    /// Input format (default: detected from each file's content).
    #[arg(long, value_enum)]
    pub format: Option<InputFormat>,
    /// The UNIPEN folder that holds `include/` (default: found from the file's ancestors).
    #[arg(long, value_name = "DIR")]
    pub include_dir: Option<PathBuf>,
    /// Skip malformed records (reporting them) instead of stopping at the first.
    #[arg(long)]
    pub lenient: bool,
    /// Which isolated sessions' letter forms to learn.
    #[arg(long, value_enum, default_value_t = HandChoice::Both)]
    pub hand: HandChoice,
    /// Fit tolerance of the B-splines, in x-heights.
    #[arg(long, default_value_t = ModelOptions::default().fit_tolerance)]
    pub tolerance: f64,
    /// Share of shape variance the PCA modes keep.
    #[arg(long, default_value_t = ModelOptions::default().variance_share)]
    pub variance: f64,
    /// A name for the style (default: the writer's id).
    #[arg(long)]
    pub name: Option<String>,
    /// Scans: write images of each reading stage (binarized page, boxes, skeletons, traced
    /// strokes) into this folder.
    #[arg(long, value_name = "DIR")]
    pub debug: Option<PathBuf>,
    /// A transcript of ink that has none: one line of text per line of writing (for a
    /// single ink file; its strokes are split into lines where the pen returns). The lines
    /// are aligned to their text, as are UNIPEN text lines without letter segments.
    #[arg(long, value_name = "LINES.txt")]
    pub text: Option<PathBuf>,
    /// Words aligned to their transcript with a lower confidence (0..1) are left out of
    /// training and listed.
    #[arg(long, default_value_t = autopen::align::DEFAULT_MIN_CONFIDENCE)]
    pub min_confidence: f64,
    /// InkML of strokes only, written on a page of the sample sheet (`autopen sheet`): the
    /// page, as PAGE or PAPER:PAGE (a4 or letter, e.g. `a4:1`). Its strokes are placed in
    /// the boxes and on the lines of that page. (SVG exports of the sheet are recognised
    /// from its marks without this.)
    #[arg(long, value_name = "PAPER:PAGE")]
    pub sheet: Option<autopen::scan::tablet::SheetPage>,
    /// Leave the characters the writer never wrote out of the style, instead of borrowing
    /// them from the built-in hands (fitted to this writer's slant and proportions).
    #[arg(long)]
    pub no_borrow: bool,
    /// Draw a pangram in the new style above some of the writer's own words (PNG), to see
    /// at once whether the style looks like the hand.
    #[arg(long, value_name = "FILE.png")]
    pub preview: Option<PathBuf>,
}

/// Arguments of `autopen style show`.
#[derive(Debug, clap::Args)]
pub struct StyleShowArgs {
    /// A style file, or a built-in hand (`autopen style list`).
    #[arg(default_value = autopen::style::builtin::DEFAULT)]
    pub style: String,
    /// Also list every sample left out of training, with its place and the reason.
    #[arg(long)]
    pub left_out: bool,
}

/// Run `autopen train`.
pub fn run(a: TrainArgs) -> Result<()> {
    check_shares(&a)?;
    let (images, others): (Vec<PathBuf>, Vec<PathBuf>) = a
        .paths
        .iter()
        .cloned()
        .partition(|p| p.is_file() && autopen::scan::read::is_image(p));
    let mut loaded = if others.is_empty() {
        autopen::ink::read::Loaded::default()
    } else {
        autopen::scan::tablet::read_paths(&others, &read_options(&a), a.sheet)?
    };
    if let Some(t) = &a.text {
        give_transcript(&mut loaded.inks, t)?;
    }
    let from_files = loaded.inks.len();
    if !images.is_empty() {
        read_pages(&images, &a, &mut loaded)?;
    }
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    one_writer(&loaded, &a)?;
    align_lines(&mut loaded.inks, from_files, &a)?;
    let opts = TrainOptions {
        hand: a.hand.into(),
        model: ModelOptions {
            fit_tolerance: a.tolerance,
            variance_share: a.variance,
            ..ModelOptions::default()
        },
        name: a.name.clone(),
    };
    let mut style = train(&loaded.inks, &opts)?;
    if !a.no_borrow {
        complete_from_builtin(&mut style)?;
    }
    style.save(&a.output)?;
    print!("{}", autopen::style::summary::summary(&style));
    if let Some(p) = &a.preview {
        let shown = write_preview(&style, &loaded.inks, p)?;
        if shown == 0 {
            println!(
                "drew a pangram in the style in {} (the training ink has no words of the writer's own to show beside it)",
                p.display()
            );
        } else {
            println!(
                "drew a pangram in the style and {shown} of the writer's own words below it in {}",
                p.display()
            );
        }
    }
    println!("read {} files; wrote {}", loaded.files, a.output.display());
    Ok(())
}

/// `--tolerance` and `--variance` are shares: refused outside their ranges.
fn check_shares(a: &TrainArgs) -> Result<()> {
    if !(a.tolerance > 0.0 && a.tolerance < 1.0) {
        return Err(Error::Invalid(format!(
            "--tolerance {}: expected a share of the x-height in (0, 1)",
            a.tolerance
        )));
    }
    if !(a.variance > 0.0 && a.variance <= 1.0) {
        return Err(Error::Invalid(format!(
            "--variance {}: expected a share in (0, 1]",
            a.variance
        )));
    }
    Ok(())
}

/// How the ink files are read.
fn read_options(a: &TrainArgs) -> ReadOptions {
    ReadOptions {
        format: a.format.map(Into::into),
        writer: a.writer.clone(),
        include_dir: a.include_dir.clone(),
        lenient: a.lenient,
    }
}

/// Read scanned or photographed sheet pages into `loaded`, saying how many boxes or
/// lines were skipped (and where the debug pictures are).
fn read_pages(
    images: &[PathBuf],
    a: &TrainArgs,
    loaded: &mut autopen::ink::read::Loaded,
) -> Result<()> {
    let sopts = autopen::scan::read::ScanOptions {
        debug: a.debug.clone(),
        writer: a.writer.clone(),
        ..Default::default()
    };
    let report = autopen::scan::read::read_scans(images, &sopts)?;
    eprintln!(
        "read {} scanned page(s): {} skipped boxes or lines{}",
        report.inks.len(),
        report.warnings.len(),
        match &a.debug {
            Some(d) => format!(" (pictures of every stage and skip in {})", d.display()),
            None => String::new(),
        }
    );
    loaded.warnings.extend(report.warnings);
    loaded.files += report.inks.len();
    loaded.inks.extend(report.inks);
    Ok(())
}

/// Some ink, of one writer (or `--writer` chose one).
fn one_writer(loaded: &autopen::ink::read::Loaded, a: &TrainArgs) -> Result<()> {
    if loaded.inks.is_empty() {
        return Err(Error::Invalid(match &a.writer {
            Some(w) => format!("no ink of writer \"{w}\" in the given paths"),
            None => "no ink found in the given paths".into(),
        }));
    }
    let writers: std::collections::BTreeSet<&str> = loaded
        .inks
        .iter()
        .filter_map(|i| i.writer.as_deref())
        .collect();
    if writers.len() > 1 && a.writer.is_none() {
        let list: Vec<&str> = writers.into_iter().collect();
        return Err(Error::Invalid(format!(
            "the paths hold {} writers ({}): choose one with --writer",
            list.len(),
            list.join(", ")
        )));
    }
    Ok(())
}

/// Give the one ink read from files the transcript of `--text`.
fn give_transcript(inks: &mut [autopen::ink::Ink], path: &std::path::Path) -> Result<()> {
    let lines = autopen::align::text::read_transcript(path)?;
    match inks {
        [ink] => autopen::align::text::apply_transcript(ink, &lines, path),
        _ => Err(Error::Invalid(format!(
            "--text {}: a transcript goes with one ink file, and {} inks were read",
            path.display(),
            inks.len()
        ))),
    }
}

/// Align every line that has a transcript but no letters, and say how many letters each
/// kind of input gave (ink files are the first `from_files` inks, scanned sheets the rest)
/// and which words were left out.
fn align_lines(inks: &mut [autopen::ink::Ink], from_files: usize, a: &TrainArgs) -> Result<()> {
    if !(0.0..=1.0).contains(&a.min_confidence) {
        return Err(Error::Invalid(format!(
            "--min-confidence {}: expected a value in [0, 1]",
            a.min_confidence
        )));
    }
    let opts = autopen::align::AlignOptions {
        min_confidence: a.min_confidence,
        ..Default::default()
    };
    let report = autopen::align::align_inks(inks, &opts);
    for f in &report.failed_lines {
        eprintln!("warning: not aligned: {f}");
    }
    for r in &report.rejected {
        eprintln!("left out: {r}");
    }
    // Letters per kind of input: isolated, in labelled words, found in lines.
    let count = |range: std::ops::Range<usize>| {
        let mut c = [0usize; 3];
        for i in range {
            let letters = inks[i]
                .segments
                .iter()
                .filter(|s| s.kind == autopen::ink::SegmentKind::Char);
            for s in letters {
                c[usize::from(s.word.is_some())] += 1;
            }
            let found = report.letters_by_ink.get(i).copied().unwrap_or(0);
            c[1] -= found.min(c[1]);
            c[2] += found;
        }
        c
    };
    let files = count(0..from_files);
    let sheets = count(from_files..inks.len());
    if report.labelled_words > 0 {
        println!(
            "cut {} words labelled only by their text into letters: {} kept ({} letters), {} left out",
            report.labelled_words,
            report.labelled_accepted,
            report.word_letters,
            report.labelled_words - report.labelled_accepted
        );
    }
    // Words of lines (`… line 3 "…": word …`), not the words labelled on their own.
    let line_rejections: Vec<String> = report
        .rejected
        .iter()
        .filter(|r| {
            r.split(": word ")
                .next()
                .is_some_and(|p| p.contains(" line "))
        })
        .cloned()
        .collect();
    if report.lines > 0 || !report.failed_lines.is_empty() {
        println!(
            "aligned {} lines to their text: {} words, {} kept ({} letters), {} left out{}{}",
            report.lines,
            report.words,
            report.accepted,
            report.letters - report.word_letters,
            report.words - report.accepted,
            left_out_why(&line_rejections, a.min_confidence),
            match report.failed_lines.len() {
                0 => String::new(),
                n => format!(
                    "; {n} lines not aligned at all (their ink cannot hold their text: listed above)"
                ),
            }
        );
    }
    for (name, c) in [("ink files", files), ("scanned sheets", sheets)] {
        if c.iter().sum::<usize>() > 0 {
            println!(
                "letters from {name}: {} isolated, {} in labelled words, {} found in lines",
                c[0], c[1], c[2]
            );
        }
    }
    if let Some(dir) = &a.debug
        && report.lines > 0
    {
        let mut n = 0;
        for (i, ink) in inks.iter().enumerate() {
            n += autopen::align::debug::write_line_pictures(ink, &format!("ink{}", i + 1), dir)?
                .len();
        }
        eprintln!(
            "drew {n} aligned lines (letters coloured, left-out words grey) in {}",
            dir.display()
        );
    }
    Ok(())
}

/// Why words were left out, counted: ` (12 aligned with confidence < 0.25, 3 with a letter
/// unlike the writer's others)`, or nothing when none were.
fn left_out_why(rejected: &[String], min_confidence: f64) -> String {
    let unlike = rejected
        .iter()
        .filter(|r| r.contains(" is unlike "))
        .count();
    let low = rejected.len() - unlike;
    let mut why = Vec::new();
    if low > 0 {
        why.push(format!("{low} aligned with confidence < {min_confidence}"));
    }
    if unlike > 0 {
        why.push(format!("{unlike} with a letter unlike the writer's others"));
    }
    if why.is_empty() {
        String::new()
    } else {
        format!(" ({})", why.join(", "))
    }
}

/// Complete a trained style with the characters every built-in hand writes (a-z, A-Z,
/// 0-9 and common punctuation) that its writer never wrote, borrowed from the built-in
/// hands most like it and fitted to it; says which.
pub fn complete_from_builtin(style: &mut autopen::style::Style) -> Result<()> {
    let borrowed = autopen::style::builtin::complete(style)?;
    if !borrowed.is_empty() {
        let list: String = borrowed.iter().collect();
        eprintln!(
            "borrowed {} characters the writer never wrote, fitted to this hand: {list} (--no-borrow leaves them out)",
            borrowed.len()
        );
    }
    Ok(())
}

/// Run `autopen style show`.
pub fn show(a: StyleShowArgs) -> Result<()> {
    let style = crate::cli::write::load_style(&a.style)?;
    print!("{}", autopen::style::summary::summary(&style));
    if a.left_out {
        for l in &style.training.left_out {
            println!("  left out: {l}");
        }
    }
    Ok(())
}

/// Run `autopen style list`.
pub fn list() -> Result<()> {
    use autopen::style::builtin::{CREDIT, DEFAULT, HANDS};
    for h in &HANDS {
        let style = h.style()?;
        let own = style
            .chars
            .values()
            .filter(|m| m.borrowed.is_none())
            .count();
        println!(
            "{}{}: {}",
            h.name,
            if h.name == DEFAULT { " (default)" } else { "" },
            h.description
        );
        println!("    writer {}, {}", h.writer, h.source);
        println!(
            "    {} characters, {own} of them the writer's own",
            style.chars.len()
        );
    }
    println!("credit: {CREDIT}");
    Ok(())
}

/// The pangram `--preview` writes in the new style.
const PANGRAM: &str = "The quick brown fox jumps over the lazy dog.";

/// Most of the writer's own words `--preview` shows under the pangram.
const PREVIEW_WORDS: usize = 12;

/// Gap between the pangram and the writer's words, and between those words, mm.
const PREVIEW_GAP: f64 = 6.0;

/// Letters that reach below the baseline: left out when finding a word's baseline.
const DESCENDING: &str = "gjpqy,;()";

/// Write `--preview`: the pangram in `style` (the command line's default page and size),
/// and below it up to [`PREVIEW_WORDS`] words the writer wrote that went into training
/// (words with letters, spread over the training ink, the longer first), scaled to the
/// same x-height, on their baselines, in rows as wide as the pangram, in one PNG. Says
/// how many of the writer's words it shows (none when the ink had no words).
fn write_preview(
    style: &autopen::style::Style,
    inks: &[autopen::ink::Ink],
    path: &std::path::Path,
) -> Result<usize> {
    use autopen::geom::Point;
    use autopen::geom::polyline::bounds;
    let page = autopen::synth::page::PageOptions {
        missing: autopen::synth::page::MissingPolicy::Fallback,
        ..Default::default()
    };
    let x_height = page.size_mm;
    let opts = autopen::synth::WriteOptions { seed: 1, page };
    let fallback = autopen::style::builtin::load(autopen::style::builtin::DEFAULT)?;
    let pages = autopen::synth::write(PANGRAM, style, Some(&fallback), &opts)?;
    let mut out = autopen::ink::Ink::new();
    // The pangram fits one page; should it not, its first page (pages would overlap).
    out.strokes = pages.into_iter().take(1).flat_map(|p| p.strokes).collect();
    let written = bounds(out.strokes.iter().flat_map(|s| &s.points));
    let scale = if style.layout.x_height_mm > 0.0 {
        x_height / style.layout.x_height_mm
    } else {
        1.0
    };
    let words = own_words(inks);
    let shown = words.len();
    let width = (written.max.x - written.min.x).max(PREVIEW_ROW_X * x_height);
    let rows = preview_rows(&words, scale, width);
    let mut baseline = written.max.y + PREVIEW_GAP;
    for row in rows {
        // Room for the tallest ascender of this row under the deepest descender above.
        let ascent = row.iter().map(|w| w.ascent * scale).fold(0.0, f64::max);
        baseline += ascent;
        let mut x = written.min.x;
        for word in &row {
            for piece in &word.pieces {
                let points = piece
                    .iter()
                    .map(|p| {
                        let px = x + (p.x - word.left) * scale;
                        Point::new(px, baseline + (p.y - word.baseline) * scale)
                    })
                    .collect();
                out.strokes.push(autopen::ink::Stroke {
                    points,
                    times: None,
                });
            }
            x += word.width * scale + PREVIEW_GAP;
        }
        let descent = row.iter().map(|w| w.descent * scale).fold(0.0, f64::max);
        baseline += descent + PREVIEW_GAP;
    }
    autopen::render::save(&out, path, &autopen::render::RenderOptions::default())?;
    Ok(shown)
}

/// The writer's words are set in rows at least this many x-heights wide.
const PREVIEW_ROW_X: f64 = 60.0;

/// One of the writer's own words for the preview: its pen-down pieces, its baseline (page
/// y of the bottom of its letters that stay on the line), its left end and width, and how
/// far its ink reaches above and below the baseline (mm, as written).
struct OwnWord {
    pieces: Vec<Vec<autopen::geom::Point>>,
    baseline: f64,
    left: f64,
    width: f64,
    ascent: f64,
    descent: f64,
}

/// The words in rows no wider than `width` mm once scaled by `scale` (a word wider than
/// a row has a row of its own).
fn preview_rows(words: &[OwnWord], scale: f64, width: f64) -> Vec<Vec<&OwnWord>> {
    let mut rows: Vec<Vec<&OwnWord>> = Vec::new();
    let mut x = 0.0;
    for w in words {
        let wide = w.width * scale;
        match rows.last_mut() {
            Some(row) if x + wide <= width => row.push(w),
            _ => {
                rows.push(vec![w]);
                x = 0.0;
            }
        }
        x += wide + PREVIEW_GAP;
    }
    rows
}

/// Up to [`PREVIEW_WORDS`] words of the training ink that went into training (those with
/// letters): picked evenly over all of them (so from different files and lines), the
/// longest of each stretch.
fn own_words(inks: &[autopen::ink::Ink]) -> Vec<OwnWord> {
    let mut all: Vec<(usize, OwnWord)> = Vec::new();
    for ink in inks {
        for (w, word) in ink.words.iter().enumerate() {
            let letters: Vec<&autopen::ink::Segment> = ink
                .segments
                .iter()
                .filter(|s| s.word == Some(w) && s.kind == autopen::ink::SegmentKind::Char)
                .collect();
            if letters.is_empty() {
                continue;
            }
            let bottom = |s: &&autopen::ink::Segment| {
                autopen::geom::polyline::bounds(ink.pieces(&s.ranges).into_iter().flatten())
                    .max
                    .y
            };
            let on_line: Vec<f64> = letters
                .iter()
                .filter(|s| !s.text.chars().any(|c| DESCENDING.contains(c)))
                .map(bottom)
                .collect();
            let bottoms = if on_line.is_empty() {
                letters.iter().map(bottom).collect()
            } else {
                on_line
            };
            let pieces: Vec<Vec<autopen::geom::Point>> = ink
                .pieces(&word.ranges)
                .into_iter()
                .map(<[_]>::to_vec)
                .collect();
            let b = autopen::geom::polyline::bounds(pieces.iter().flatten());
            let baseline = autopen::style::samples::median_of(bottoms);
            all.push((
                word.text.chars().count(),
                OwnWord {
                    pieces,
                    baseline,
                    left: b.min.x,
                    width: b.max.x - b.min.x,
                    ascent: (baseline - b.min.y).max(0.0),
                    descent: (b.max.y - baseline).max(0.0),
                },
            ));
        }
    }
    let stretch = all.len().div_ceil(PREVIEW_WORDS).max(1);
    let mut out = Vec::new();
    let mut rest = all.into_iter().peekable();
    while rest.peek().is_some() {
        let part: Vec<(usize, OwnWord)> = rest.by_ref().take(stretch).collect();
        if let Some((_, w)) = part.into_iter().max_by_key(|(n, _)| *n) {
            out.push(w);
        }
    }
    out
}
