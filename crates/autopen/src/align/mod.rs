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
pub mod rows;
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
    /// Words labelled only by their text (no letters) aligned.
    pub labelled_words: usize,
    /// Of those, kept for training.
    pub labelled_accepted: usize,
    /// Lines that could not be aligned at all, each with its place and the reason.
    pub failed_lines: Vec<String>,
    /// Words found in the lines.
    pub words: usize,
    /// Of those, kept for training.
    pub accepted: usize,
    /// Words left out: place, text and confidence.
    pub rejected: Vec<String>,
    /// Letters written into the ink from accepted words.
    pub letters: usize,
    /// Of those, how many were found in lines, per ink (by its place in the inks given).
    pub letters_by_ink: Vec<usize>,
    /// Of those, how many were found in words labelled only by their text.
    pub word_letters: usize,
}

/// One line (or one word labelled only by its text) to align: where it is and what it
/// says.
#[derive(Clone, Debug)]
struct LineJob {
    ink: usize,
    /// What the text labels: a line, or a word already in `Ink::words`.
    unit: Unit,
    text: String,
    strokes: Vec<usize>,
}

impl LineJob {
    /// The x-height of the job's ink as its text and the templates put it.
    fn x_height(&self, ink: &Ink, templates: &Templates) -> f64 {
        let strokes: Vec<&[Point]> = self
            .strokes
            .iter()
            .map(|&s| ink.strokes[s].points.as_slice())
            .collect();
        ink::line_x_height(&self.text, &strokes, templates)
    }
}

/// What an alignment job's text labels.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Unit {
    /// A line (index into `Ink::lines`): its words are found and added to `Ink::words`.
    Line(usize),
    /// A word (index into `Ink::words`) with no letters: only its letters are found.
    Word(usize),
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
        let place = job_place(ink, job);
        match result {
            Ok(words) => {
                let before = report.letters;
                match job.unit {
                    Unit::Line(line) => {
                        report.lines += 1;
                        report.words += words.len();
                        write_line(ink, line, &words, opts, &place, &mut report);
                    }
                    Unit::Word(word) => {
                        report.labelled_words += 1;
                        write_word(ink, word, &words, opts, &place, &mut report);
                        report.word_letters += report.letters - before;
                        continue;
                    }
                }
                report.letters_by_ink[job.ink] += report.letters - before;
            }
            Err(why) => report.failed_lines.push(format!("{place}: {why}")),
        }
    }
    report
}

/// Where a job is, for messages: `source line 3 "text"` or `source word 12 "text"`.
fn job_place(ink: &Ink, job: &LineJob) -> String {
    let (what, k) = match job.unit {
        Unit::Line(l) => ("line", l),
        Unit::Word(w) => ("word", w),
    };
    format!(
        "{} {what} {} \"{}\"",
        ink.source.as_deref().unwrap_or("ink"),
        k + 1,
        job.text
    )
}

/// What needs aligning: the lines of `inks` with a transcript, no words and no letters
/// inside, and the words labelled only by their text (no letter inside, none of their
/// strokes in another segment), such as UNIPEN's `.SEGMENT WORD 21 OK "came"`.
fn line_jobs(inks: &[Ink]) -> Vec<LineJob> {
    let mut jobs = Vec::new();
    for (i, ink) in inks.iter().enumerate() {
        let labelled: std::collections::BTreeSet<usize> = ink
            .segments
            .iter()
            .flat_map(|s| s.ranges.iter().flat_map(|r| r.from.stroke..=r.to.stroke))
            .collect();
        let free = |strokes: &[usize]| {
            !strokes.is_empty() && !strokes.iter().any(|s| labelled.contains(s))
        };
        for (l, line) in ink.lines.iter().enumerate() {
            if line.text.trim().is_empty() || ink.words.iter().any(|w| w.line == Some(l)) {
                continue;
            }
            let strokes = line_strokes(ink, &line.ranges);
            if free(&strokes) {
                jobs.push(LineJob {
                    ink: i,
                    unit: Unit::Line(l),
                    text: line.text.clone(),
                    strokes,
                });
            }
        }
        for (w, word) in ink.words.iter().enumerate() {
            let strokes = line_strokes(ink, &word.ranges);
            let one_word = core::words_of(&word.text).len() == 1;
            if one_word && !ink.segments.iter().any(|s| s.word == Some(w)) && free(&strokes) {
                jobs.push(LineJob {
                    ink: i,
                    unit: Unit::Word(w),
                    text: word.text.trim().to_string(),
                    strokes,
                });
            }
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

/// The built-in hands whose letters complete the starting templates, first first: the
/// order the shared writers' alignments were measured with (print, jhkim, hykim), the
/// joined `ostrowski` hand last (its shapes first cost the printed ART writer 2.7 % of its
/// strokes).
const TEMPLATE_HANDS: [&str; 4] = ["print", "cursive", "mixed", "cursive-ostrowski"];

/// The starting templates: the writer's isolated characters, completed by the built-in
/// hands (not the one trained from this writer) for the characters they lack.
pub fn starting_templates(inks: &[Ink]) -> Templates {
    let mut t = Templates::isolated(inks);
    let writers: Vec<&str> = inks.iter().filter_map(|i| i.writer.as_deref()).collect();
    for name in TEMPLATE_HANDS {
        let Some(h) = crate::style::builtin::hand(name) else {
            continue;
        };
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
    reject_disagreeing(inks, jobs, &mut results, &own, &start, opts);
    results
}

/// Mean point distance (x-heights, with the length term) beyond which a cut letter is
/// unlike another shape of its character ([`ink::Template::distance`]). Of the confident
/// letters cut from `ostrowski`'s words and writer `0`'s lines, 99 % lie within 0.37-0.49
/// of their nearest other instance (median 0.08-0.10).
const DISAGREE: f64 = 0.75;

/// Fewest other shapes of a character (isolated, or cut from other words) a cut letter is
/// judged against: a rare capital or digit written twice may differ from its one peer and
/// still be right (the printed ART writer's 349 words lose 11 to a judge of one peer).
const MIN_OTHERS: usize = 3;

/// A letter cut from a confident word, as [`reject_disagreeing`] compares them.
struct CutLetter {
    job: usize,
    word: usize,
    letter: usize,
    ch: char,
    shape: Template,
}

/// Doubt every confident word with a letter that disagrees both with the writer's
/// isolated letters of its character and with every other letter of that character cut
/// from confident words (a mis-cut letter is unlike all of them; a writer's cursive form
/// that differs from their boxed print still has its peers): such a word is left out,
/// not averaged into the letter's model. Characters with fewer than [`MIN_OTHERS`] other
/// shapes have too little to disagree with and are kept.
fn reject_disagreeing(
    inks: &[Ink],
    jobs: &[LineJob],
    results: &mut [LineResult],
    own: &Templates,
    start: &Templates,
    opts: &AlignOptions,
) {
    let cut = cut_letters(inks, jobs, results, start, opts);
    for (i, l) in cut.iter().enumerate() {
        let isolated = own.by_char.get(&l.ch).map_or(&[][..], Vec::as_slice);
        let peers = cut
            .iter()
            .enumerate()
            .filter(|(j, p)| *j != i && p.ch == l.ch && (p.job, p.word) != (l.job, l.word));
        let others: Vec<&Template> = isolated
            .iter()
            .chain(peers.map(|(_, p)| &p.shape))
            .collect();
        if others.len() < MIN_OTHERS {
            continue;
        }
        let nearest = others
            .iter()
            .map(|t| l.shape.distance(t))
            .fold(f64::INFINITY, f64::min);
        if nearest > DISAGREE
            && let Ok(words) = &mut results[l.job]
        {
            words[l.word].doubt.get_or_insert_with(|| {
                format!(
                    "letter {} '{}' is unlike the writer's other '{}'s (distance {:.2} > {DISAGREE})",
                    l.letter + 1,
                    l.ch,
                    l.ch,
                    nearest
                )
            });
        }
    }
}

/// The letters of every confident word of the jobs' results, shaped as templates at
/// their line's x-height.
fn cut_letters(
    inks: &[Ink],
    jobs: &[LineJob],
    results: &[LineResult],
    start: &Templates,
    opts: &AlignOptions,
) -> Vec<CutLetter> {
    let mut out = Vec::new();
    for (j, (job, result)) in jobs.iter().zip(results).enumerate() {
        let Ok(words) = result else { continue };
        let ink = &inks[job.ink];
        let xh = job.x_height(ink, start);
        for (wi, w) in words.iter().enumerate() {
            if w.confidence < opts.min_confidence {
                continue;
            }
            for (li, (ch, ranges)) in w.text.chars().zip(&w.letters).enumerate() {
                if let Some(shape) = Template::of(&ink.pieces(ranges), xh) {
                    out.push(CutLetter {
                        job: j,
                        word: wi,
                        letter: li,
                        ch,
                        shape,
                    });
                }
            }
        }
    }
    out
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
        let xh = job.x_height(ink, start);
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
    let row_lines = split_rows(ink, line, words);
    for w in words {
        let index = base + w.offset;
        let widx = ink.words.len();
        ink.words.push(Span {
            text: w.text.clone(),
            index,
            ranges: whole_strokes(ink, &w.strokes),
            line: row_lines.get(w.row).copied().or(Some(line)),
        });
        if write_letters(ink, widx, w, opts, place, report) {
            report.accepted += 1;
        }
    }
    ink.segments
        .sort_by_key(|s| s.ranges.iter().map(|r| r.from).min());
}

/// The ink line of every row of line `line` as its `words` were found on them
/// ([`rows`]): the line itself for a line written on one row; else the line cut down to
/// its first row's words and a new line (the row's text and strokes) for each further
/// row, so that word spaces and line angles are measured on the rows as written.
fn split_rows(ink: &mut Ink, line: usize, words: &[AlignedWord]) -> Vec<usize> {
    let count = words.iter().map(|w| w.row + 1).max().unwrap_or(1);
    if count == 1 {
        return vec![line];
    }
    let original = ink.lines[line].clone();
    let chars: Vec<char> = original.text.chars().collect();
    let mut out = Vec::with_capacity(count);
    for r in 0..count {
        let members: Vec<&AlignedWord> = words.iter().filter(|w| w.row == r).collect();
        let (Some(first), Some(last)) = (members.first(), members.last()) else {
            out.push(line);
            continue;
        };
        let (from, to) = (first.offset, last.offset + last.text.chars().count());
        let text = chars.get(from..to).map_or_else(
            || {
                members
                    .iter()
                    .map(|w| w.text.as_str())
                    .collect::<Vec<_>>()
                    .join(" ")
            },
            |t| t.iter().collect(),
        );
        let mut strokes: Vec<usize> = members.iter().flat_map(|w| w.strokes.clone()).collect();
        strokes.sort_unstable();
        strokes.dedup();
        let span = Span {
            text,
            index: original.index + from,
            ranges: whole_strokes(ink, &strokes),
            line: original.line,
        };
        if r == 0 {
            ink.lines[line] = span;
            out.push(line);
        } else {
            out.push(ink.lines.len());
            ink.lines.push(span);
        }
    }
    out
}

/// Ranges over the whole of each of `strokes`.
fn whole_strokes(ink: &Ink, strokes: &[usize]) -> Vec<Range> {
    strokes
        .iter()
        .map(|&s| Range::whole_stroke(s, ink.strokes[s].points.len()))
        .collect()
}

/// Write the letters found in a word labelled only by its text (word `widx` of the ink)
/// into the ink, if the word is confident.
fn write_word(
    ink: &mut Ink,
    widx: usize,
    words: &[AlignedWord],
    opts: &AlignOptions,
    place: &str,
    report: &mut AlignReport,
) {
    for w in words {
        if write_letters(ink, widx, w, opts, place, report) {
            report.labelled_accepted += 1;
        }
    }
    ink.segments
        .sort_by_key(|s| s.ranges.iter().map(|r| r.from).min());
}

/// Write an aligned word's letters as segments of word `widx` when it is confident (its
/// confidence at least the threshold, every letter with ink, no doubt on it); report it
/// left out if not. Whether it was written.
fn write_letters(
    ink: &mut Ink,
    widx: usize,
    w: &AlignedWord,
    opts: &AlignOptions,
    place: &str,
    report: &mut AlignReport,
) -> bool {
    if w.confidence < opts.min_confidence || w.letters.iter().any(Vec::is_empty) {
        report.rejected.push(format!(
            "{place}: word \"{}\" aligned with confidence {:.2}",
            w.text, w.confidence
        ));
        return false;
    }
    if let Some(why) = &w.doubt {
        report
            .rejected
            .push(format!("{place}: word \"{}\": {why}", w.text));
        return false;
    }
    let index = ink.words[widx].index;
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
    true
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
