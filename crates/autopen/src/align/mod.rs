//! Transcript alignment: from ink (or a scan) labelled only by its text to word and letter
//! segments, one aligner for tablet lines ([`ink`]) and scanned lines
//! ([`crate::align::scan`]), both on the same core ([`core`]: words at the widest gaps,
//! letters by dynamic programming over cut candidates).
//!
//! [`align_inks`] is what `autopen train` calls: every line of the training ink that has a
//! transcript and no letter segments is aligned with the writer's own isolated characters
//! as templates (the built-in hands' for characters they never wrote alone), the templates
//! are re-estimated from the letters found with confidence (a few EM rounds), and the
//! confident words are written into the ink as words and letters, the rest reported.

pub mod core;
pub mod debug;
pub mod ink;
pub mod merge;
pub mod scan;
pub mod text;

use self::ink::{AlignedWord, LineResult, Template, Templates, align_line};
use crate::geom::Point;
use crate::ink::{Ink, Range, Segment, SegmentKind, Span};
use std::collections::BTreeMap;

/// Alignment settings.
#[derive(Clone, Debug, PartialEq)]
pub struct AlignOptions {
    /// Alignments in all: the first with the starting templates, each further one with
    /// templates re-estimated from the letters the previous one found.
    pub rounds: usize,
    /// Words aligned with a lower confidence are left out of training (and reported).
    pub min_confidence: f64,
    /// Most letters found in lines kept as templates per character and round.
    pub found_templates: usize,
}

impl Default for AlignOptions {
    fn default() -> Self {
        AlignOptions {
            rounds: 3,
            min_confidence: DEFAULT_MIN_CONFIDENCE,
            found_templates: 8,
        }
    }
}

/// The confidence below which a word is not trusted (see [`ink::AlignedWord::confidence`]).
pub const DEFAULT_MIN_CONFIDENCE: f64 = 0.25;

/// What [`align_inks`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AlignReport {
    /// Lines aligned.
    pub lines: usize,
    /// Lines that could not be aligned at all, each with its place and the reason.
    pub failed_lines: Vec<String>,
    /// Words found in the lines.
    pub words: usize,
    /// Words kept for training.
    pub accepted: usize,
    /// Words left out: place, text and confidence.
    pub rejected: Vec<String>,
    /// Letters written into the ink from accepted words.
    pub letters: usize,
    /// Of those, how many went into each ink (by its place in the inks given).
    pub letters_by_ink: Vec<usize>,
}

/// One line to align: where it is and what it says.
#[derive(Clone, Debug)]
struct LineJob {
    ink: usize,
    line: usize,
    text: String,
    strokes: Vec<usize>,
}

/// Align every line of `inks` that has a transcript but no letters, and write the words
/// and letters found (confident words only) into the inks.
pub fn align_inks(inks: &mut [Ink], opts: &AlignOptions) -> AlignReport {
    let jobs = line_jobs(inks);
    let mut report = AlignReport::default();
    if jobs.is_empty() {
        return report;
    }
    let results = align_jobs(inks, &jobs, opts);
    report.letters_by_ink = vec![0; inks.len()];
    for (job, result) in jobs.iter().zip(results) {
        let ink = &mut inks[job.ink];
        let place = format!(
            "{} line {} \"{}\"",
            ink.source.as_deref().unwrap_or("ink"),
            job.line + 1,
            job.text
        );
        match result {
            Ok(words) => {
                report.lines += 1;
                report.words += words.len();
                let before = report.letters;
                write_line(ink, job.line, &words, opts, &place, &mut report);
                report.letters_by_ink[job.ink] += report.letters - before;
            }
            Err(why) => report.failed_lines.push(format!("{place}: {why}")),
        }
    }
    report
}

/// The lines of `inks` with a transcript, no words and no letters inside: what needs
/// aligning.
fn line_jobs(inks: &[Ink]) -> Vec<LineJob> {
    let mut jobs = Vec::new();
    for (i, ink) in inks.iter().enumerate() {
        let labelled: Vec<usize> = ink
            .segments
            .iter()
            .flat_map(|s| s.ranges.iter().flat_map(|r| r.from.stroke..=r.to.stroke))
            .collect();
        let labelled: std::collections::BTreeSet<usize> = labelled.into_iter().collect();
        for (l, line) in ink.lines.iter().enumerate() {
            if line.text.trim().is_empty() || ink.words.iter().any(|w| w.line == Some(l)) {
                continue;
            }
            let strokes = line_strokes(ink, &line.ranges);
            if strokes.is_empty() || strokes.iter().any(|s| labelled.contains(s)) {
                continue;
            }
            jobs.push(LineJob {
                ink: i,
                line: l,
                text: line.text.clone(),
                strokes,
            });
        }
    }
    jobs
}

/// The non-empty strokes some ranges touch, in order.
pub fn line_strokes(ink: &Ink, ranges: &[Range]) -> Vec<usize> {
    let mut out: Vec<usize> = ranges
        .iter()
        .flat_map(|r| r.from.stroke..=r.to.stroke)
        .filter(|&s| ink.strokes.get(s).is_some_and(|s| !s.points.is_empty()))
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// The starting templates: the writer's isolated characters, completed by the built-in
/// hands (not the one trained from this writer) for the characters they lack.
pub fn starting_templates(inks: &[Ink]) -> Templates {
    let mut t = Templates::isolated(inks);
    let writers: Vec<&str> = inks.iter().filter_map(|i| i.writer.as_deref()).collect();
    for h in &crate::style::builtin::HANDS {
        if writers.contains(&h.writer) {
            continue;
        }
        if let Ok(style) = h.style() {
            t.fill_from(&Templates::from_style(&style));
        }
    }
    t
}

/// Run the EM rounds over all jobs; the last round's results.
fn align_jobs(inks: &[Ink], jobs: &[LineJob], opts: &AlignOptions) -> Vec<LineResult> {
    let start = starting_templates(inks);
    let own = Templates::isolated(inks);
    let mut templates = start.clone();
    let mut results = Vec::new();
    for round in 0..opts.rounds.max(1) {
        results = parallel(jobs, |job| {
            let ink = &inks[job.ink];
            let strokes: Vec<&[Point]> = job
                .strokes
                .iter()
                .map(|&s| ink.strokes[s].points.as_slice())
                .collect();
            align_line(&job.text, &strokes, &job.strokes, &templates)
        });
        if round + 1 < opts.rounds {
            templates = reestimate(inks, jobs, &results, &own, &start, opts);
        }
    }
    results
}

/// Templates for the next round: the writer's isolated characters plus the most confident
/// letters found in the lines (up to [`AlignOptions::found_templates`] per character);
/// the starting set for characters with neither.
fn reestimate(
    inks: &[Ink],
    jobs: &[LineJob],
    results: &[LineResult],
    own: &Templates,
    start: &Templates,
    opts: &AlignOptions,
) -> Templates {
    let mut found: BTreeMap<char, Vec<(f64, Template)>> = BTreeMap::new();
    for (job, result) in jobs.iter().zip(results) {
        let Ok(words) = result else { continue };
        let ink = &inks[job.ink];
        let strokes: Vec<&[Point]> = job
            .strokes
            .iter()
            .map(|&s| ink.strokes[s].points.as_slice())
            .collect();
        let xh = ink::line_x_height(&job.text, &strokes, start);
        for w in words.iter().filter(|w| w.confidence >= opts.min_confidence) {
            for (c, ranges) in w.text.chars().zip(&w.letters) {
                if let Some(t) = Template::of(&ink.pieces(ranges), xh) {
                    found.entry(c).or_default().push((w.cost, t));
                }
            }
        }
    }
    let mut out = own.clone();
    for (c, mut v) in found {
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        let entry = out.by_char.entry(c).or_default();
        entry.extend(v.into_iter().take(opts.found_templates).map(|x| x.1));
    }
    out.fill_from(start);
    out
}

/// Write a line's words into its ink: every word as a span of the line (so neighbours
/// keep consecutive numbers), the letters of the confident ones as segments.
fn write_line(
    ink: &mut Ink,
    line: usize,
    words: &[AlignedWord],
    opts: &AlignOptions,
    place: &str,
    report: &mut AlignReport,
) {
    let base = ink.lines[line].index;
    for w in words {
        let index = base + w.offset;
        let widx = ink.words.len();
        ink.words.push(Span {
            text: w.text.clone(),
            index,
            ranges: w
                .strokes
                .iter()
                .map(|&s| Range::whole_stroke(s, ink.strokes[s].points.len()))
                .collect(),
            line: Some(line),
        });
        if w.confidence < opts.min_confidence || w.letters.iter().any(Vec::is_empty) {
            report.rejected.push(format!(
                "{place}: word \"{}\" aligned with confidence {:.2}",
                w.text, w.confidence
            ));
            continue;
        }
        report.accepted += 1;
        for (k, (c, ranges)) in w.text.chars().zip(&w.letters).enumerate() {
            report.letters += 1;
            ink.segments.push(Segment {
                kind: SegmentKind::Char,
                text: c.to_string(),
                index: index + k,
                ranges: ranges.clone(),
                word: Some(widx),
            });
        }
    }
    ink.segments
        .sort_by_key(|s| s.ranges.iter().map(|r| r.from).min());
}

/// `work` applied to every job on up to 8 threads, results in job order (a worker's panic
/// is passed on: results must never shift against their jobs).
fn parallel<J: Sync, R: Send>(jobs: &[J], work: impl Fn(&J) -> R + Sync) -> Vec<R> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .clamp(1, 8);
    let chunk = jobs.len().div_ceil(threads).max(1);
    let work = &work;
    std::thread::scope(|s| {
        let handles: Vec<_> = jobs
            .chunks(chunk)
            .map(|part| s.spawn(move || part.iter().map(work).collect::<Vec<R>>()))
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    })
}
