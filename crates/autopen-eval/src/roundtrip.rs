//! The scan-versus-tablet comparison of issue 5: does a style learned from paper write as
//! faithfully as one learned from a pen tablet?
//!
//! For one writer, the ink is split as in issue 3's evaluation ([`eval::split_writer`]: every
//! odd word held out, never trained on by either style). The training ink is written onto a
//! sample sheet the way the writer would have filled it in: every isolated character in a
//! box of its own, every training word on the word lines, as written (the sheet's lines carry
//! these words' texts: a [`SheetLayout::custom`] form). The pages are rendered as degraded
//! scans ([`crate::simulate::scan_page`]) and read back by the ordinary sheet reader
//! ([`autopen::scan::read::read_page`] with [`ScanOptions::form`]: marks, id, homography, binarization,
//! thinning, tracing, text alignment — nothing is taken from the true ink). One style is
//! trained from the tablet ink and one from the scans, with the same options, and both
//! write the held-out words' texts, scored by [`eval::word_figures`] against the real words.

use crate as eval;
use crate::WordFigures;
use crate::simulate::{ScanSim, place_in_box, scan_page};
use autopen::align::scan::LetterWidths;
use autopen::geom::Point;
use autopen::geom::polyline::{bounds, point_segment_distance, resample_step};
use autopen::ink::{Ink, Range, Segment, SegmentKind, Stroke};
use autopen::scan::layout::{CUT_MARGIN, Cell, CellKind, Paper, SheetLayout};
use autopen::scan::raster::Gray;
use autopen::scan::read::{ScanOptions, read_page};
use autopen::style::Style;
use autopen::style::letters::rests_on_baseline;
use autopen::style::train::{TrainOptions, train};
use autopen::{Error, Result};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;
use std::time::Instant;

/// Largest number of pages a form can have (the sheet id codes the page in 4 bits).
pub const MAX_PAGES: usize = 15;

/// Space between two words on a word line, mm (about two x-heights at the default scale,
/// clearly wider than the gaps between a printing writer's letters).
pub const WORD_GAP: f64 = 8.0;

/// Room left free at each end of a line and inside the cut margin, mm.
const LINE_PAD: f64 = 2.0;
const EDGE_PAD: f64 = 0.6;

/// How the round trip is run.
#[derive(Clone, Debug, PartialEq)]
pub struct RoundTripOptions {
    /// Paper of the form.
    pub paper: Paper,
    /// Tablet units (mm as read) to sheet mm. The kai tablet ink has an x-height of about
    /// 1.5 mm, so 2.6 writes at about 4 mm, the height of the printed guides.
    pub scale: f64,
    /// How the pages are scanned.
    pub sim: ScanSim,
    /// How the scans are read (`form` and `writer` are set by the round trip).
    pub scan: ScanOptions,
    /// Training options, the same for both styles.
    pub train: TrainOptions,
    /// Pages rendered and read at the same time.
    pub threads: usize,
    /// How many times both styles write the held-out words, each time from a new seed
    /// (shared by both styles); the figures pool all rounds. 1 is issue 3's measure; more
    /// rounds take the luck of one synthesis seed out of the ratio.
    pub score_rounds: usize,
    /// Shrink words that would reach out of their line's band so that they fit (as a
    /// careful writer keeps to the lines); `false` writes every word at `scale`, long
    /// ascenders and descenders included, as writers do.
    pub fit_words: bool,
}

impl Default for RoundTripOptions {
    /// A4, scale 2.6, the default (phone-photo-like, 300 dpi, 0.5 mm pen) scan, default
    /// reading and training, two threads, one scoring round.
    fn default() -> Self {
        RoundTripOptions {
            paper: Paper::A4,
            scale: 2.6,
            sim: ScanSim::default(),
            scan: ScanOptions::default(),
            train: TrainOptions::default(),
            threads: 2,
            score_rounds: 1,
            fit_words: true,
        }
    }
}

/// An isolated character sample of the training ink.
struct BoxSample<'a> {
    ch: char,
    pieces: Vec<&'a [Point]>,
}

/// A training word, ready to be written on a line.
struct LineWord<'a> {
    text: String,
    pieces: Vec<&'a [Point]>,
    /// Its baseline (tablet y).
    baseline: f64,
    /// Its scale on the sheet (the common scale, or smaller when it would not fit the line).
    scale: f64,
    /// Width on the sheet, mm.
    width: f64,
    /// Its letters as labelled in the tablet ink (character, pieces), in text order.
    letters: Vec<Letter<'a>>,
    /// For each adjacent pair of `letters`, whether the tablet ink joins them (the first
    /// letter's body ends on the stroke where the second starts, the trainer's own rule).
    joined: Vec<bool>,
}

/// A word as written on the form, with its true letters: what a perfect reader of the word
/// lines would recover. For measuring the reader (cuts, joins), never for reading.
#[derive(Clone, Debug)]
pub struct TrueWord {
    /// Index of the page it is on.
    pub page: usize,
    /// The word.
    pub text: String,
    /// Its letters in text order (character, pen-down pieces in sheet mm).
    pub letters: Vec<(char, Vec<Vec<Point>>)>,
    /// For each adjacent pair of letters, whether the writer joined them.
    pub joined: Vec<bool>,
}

/// A sample sheet filled in with a writer's training ink.
#[derive(Clone, Debug)]
pub struct FilledForm {
    /// The form: a box per isolated character sample, word lines with the training words.
    pub sheet: SheetLayout,
    /// The true ink of every page (sheet mm), with a `Char` segment per filled box.
    pub pages: Vec<Ink>,
    /// Words written smaller than the common scale so that they fit their line.
    pub shrunk_words: usize,
    /// Words left out because no letter of theirs is labelled (the trainer could not use
    /// them from the tablet either).
    pub unlabelled_words: usize,
    /// Every word written on the form with its true letters and joins, in form order.
    pub truth: Vec<TrueWord>,
}

/// The baseline of a tablet word (y down): the median bottom of its letters that rest on
/// the baseline, else the median bottom of all its letters.
fn word_baseline(ink: &Ink, word: usize) -> Option<f64> {
    let bottoms = |pred: &dyn Fn(char) -> bool| -> Vec<f64> {
        let mut v: Vec<f64> = ink
            .segments
            .iter()
            .filter(|s| s.kind == SegmentKind::Char && s.word == Some(word))
            .filter(|s| s.text.chars().next().is_some_and(pred))
            .map(|s| bounds(ink.pieces(&s.ranges).into_iter().flatten()))
            .filter(|b| !b.is_empty())
            .map(|b| b.max.y)
            .collect();
        v.sort_by(f64::total_cmp);
        v
    };
    let mut v = bottoms(&rests_on_baseline);
    if v.is_empty() {
        v = bottoms(&|_| true);
    }
    v.get(v.len() / 2).copied()
}

/// Lay a writer's training ink onto a form: a box for every isolated character sample (in
/// ink order) and the training words packed onto word lines, `WORD_GAP` apart, each at
/// `opts.scale` standing on the printed baseline (shrunk when it would leave its line's cut).
pub fn fill_form(train_inks: &[Ink], opts: &RoundTripOptions) -> Result<FilledForm> {
    let mut boxes: Vec<BoxSample> = Vec::new();
    let mut words: Vec<LineWord> = Vec::new();
    let mut unlabelled_words = 0;
    // The vertical room of a word line: any line cell of the default form has it.
    let probe = SheetLayout::custom(opts.paper, &[], &["x".to_string()], &[]);
    let line = probe
        .pages
        .first()
        .and_then(|p| p.cells.first())
        .cloned()
        .ok_or_else(|| Error::Invalid("the form has no word line".into()))?;
    let room_above = line.baseline - (line.rect.min.y - CUT_MARGIN) - EDGE_PAD;
    let room_below = line.rect.max.y + CUT_MARGIN - EDGE_PAD - line.baseline;
    let max_width = SheetLayout::line_length(opts.paper) - 2.0 * LINE_PAD;
    for ink in train_inks {
        for s in &ink.segments {
            let mut chars = s.text.chars();
            let (Some(ch), None) = (chars.next(), chars.next()) else {
                continue;
            };
            if s.kind != SegmentKind::Char || s.word.is_some() {
                continue;
            }
            let pieces: Vec<&[Point]> = ink
                .pieces(&s.ranges)
                .into_iter()
                .filter(|p| !p.is_empty())
                .collect();
            if !pieces.is_empty() {
                boxes.push(BoxSample { ch, pieces });
            }
        }
        for (w, span) in ink.words.iter().enumerate() {
            if span.text.trim().is_empty() || span.text.chars().any(char::is_whitespace) {
                continue;
            }
            let Some(baseline) = word_baseline(ink, w) else {
                unlabelled_words += 1;
                continue;
            };
            let pieces: Vec<&[Point]> = ink
                .pieces(&span.ranges)
                .into_iter()
                .filter(|p| !p.is_empty())
                .collect();
            let b = bounds(pieces.iter().flat_map(|p| p.iter()));
            if b.is_empty() {
                continue;
            }
            let (letters, joined) = word_letters(ink, w);
            let above = (baseline - b.min.y).max(1e-9);
            let below = (b.max.y - baseline).max(1e-9);
            let scale = if opts.fit_words {
                opts.scale.min(room_above / above).min(room_below / below)
            } else {
                opts.scale
            }
            .min(max_width / b.width().max(1e-9));
            words.push(LineWord {
                text: span.text.clone(),
                pieces,
                baseline,
                scale,
                width: b.width() * scale,
                letters,
                joined,
            });
        }
    }
    let shrunk_words = words
        .iter()
        .filter(|w| w.scale < opts.scale * (1.0 - 1e-9))
        .count();
    // Pack the words onto lines.
    let mut lines: Vec<Vec<usize>> = Vec::new();
    let mut used = f64::INFINITY;
    for (i, w) in words.iter().enumerate() {
        if used + WORD_GAP + w.width > max_width {
            lines.push(Vec::new());
            used = -WORD_GAP;
        }
        used += WORD_GAP + w.width;
        if let Some(l) = lines.last_mut() {
            l.push(i);
        }
    }
    let line_texts: Vec<String> = lines
        .iter()
        .map(|l| {
            l.iter()
                .map(|&i| words[i].text.as_str())
                .collect::<Vec<_>>()
                .join("  ")
        })
        .collect();
    let box_chars: Vec<char> = boxes.iter().map(|b| b.ch).collect();
    let sheet = SheetLayout::custom(opts.paper, &box_chars, &line_texts, &[]);
    if sheet.pages.len() > MAX_PAGES {
        return Err(Error::Invalid(format!(
            "the training ink needs a form of {} pages ({} boxes, {} word lines); a form has at most {MAX_PAGES}",
            sheet.pages.len(),
            boxes.len(),
            lines.len()
        )));
    }
    // Write the ink: boxes and lines come in the same order as they were laid out.
    let mut next_box = boxes.iter();
    let mut next_line = lines.iter();
    let mut pages = Vec::with_capacity(sheet.pages.len());
    let mut truth = Vec::new();
    for (page_index, page) in sheet.pages.iter().enumerate() {
        let mut ink = Ink::new();
        let (w, h) = page.size();
        ink.page = Some(autopen::ink::Page {
            width: w,
            height: h,
        });
        for (index, cell) in page.cells.iter().enumerate() {
            match cell.kind {
                CellKind::Char => {
                    let Some(b) = next_box.next() else { continue };
                    let first = ink.strokes.len();
                    ink.strokes.extend(
                        place_in_box(&b.pieces, b.ch, cell, opts.scale)
                            .into_iter()
                            .map(Stroke::new),
                    );
                    ink.segments.push(Segment {
                        kind: SegmentKind::Char,
                        text: cell.text.clone(),
                        index,
                        ranges: (first..ink.strokes.len())
                            .map(|k| Range::whole_stroke(k, ink.strokes[k].points.len()))
                            .collect(),
                        word: None,
                    });
                }
                CellKind::Words | CellKind::Paragraph => {
                    let Some(l) = next_line.next() else { continue };
                    for (text, letters, joined) in
                        write_line(&mut ink, cell, l.iter().map(|&i| &words[i]))
                    {
                        truth.push(TrueWord {
                            page: page_index,
                            text,
                            letters,
                            joined,
                        });
                    }
                }
            }
        }
        pages.push(ink);
    }
    Ok(FilledForm {
        sheet,
        pages,
        shrunk_words,
        unlabelled_words,
        truth,
    })
}

/// A labelled letter: its character and pen-down pieces.
type Letter<'a> = (char, Vec<&'a [Point]>);

/// The labelled letters of word `w` of a tablet ink, in text order, and for each adjacent
/// pair whether it is joined (the trainer's rule: the first letter's last range before the
/// second letter ends on the stroke where the second letter starts).
fn word_letters(ink: &Ink, w: usize) -> (Vec<Letter<'_>>, Vec<bool>) {
    let mut segs: Vec<&Segment> = ink
        .segments
        .iter()
        .filter(|s| s.kind == SegmentKind::Char && s.word == Some(w) && !s.ranges.is_empty())
        .filter(|s| s.text.chars().count() == 1)
        .collect();
    segs.sort_by_key(|s| s.index);
    let joined = segs
        .windows(2)
        .map(|p| {
            let first = p[1].ranges[0].from.stroke;
            p[1].index == p[0].index + 1
                && p[0]
                    .ranges
                    .iter()
                    .map(|r| r.to.stroke)
                    .filter(|&s| s <= first)
                    .max()
                    == Some(first)
        })
        .collect();
    let letters = segs
        .iter()
        .filter_map(|s| {
            let c = s.text.chars().next()?;
            Some((c, ink.pieces(&s.ranges)))
        })
        .collect();
    (letters, joined)
}

/// A written word's text, true letters (sheet mm) and joins.
type WrittenWord = (String, Vec<(char, Vec<Vec<Point>>)>, Vec<bool>);

/// Write words side by side on a line, each standing on the printed baseline; returns each
/// word's text with its letters as placed.
fn write_line<'a>(
    ink: &mut Ink,
    cell: &Cell,
    words: impl Iterator<Item = &'a LineWord<'a>>,
) -> Vec<WrittenWord> {
    let mut x = cell.rect.min.x + LINE_PAD;
    let mut out = Vec::new();
    for w in words {
        let b = bounds(w.pieces.iter().flat_map(|p| p.iter()));
        let place = |p: &Point| {
            Point::new(
                x + (p.x - b.min.x) * w.scale,
                cell.baseline + (p.y - w.baseline) * w.scale,
            )
        };
        for piece in &w.pieces {
            ink.strokes
                .push(Stroke::new(piece.iter().map(place).collect()));
        }
        let letters = w
            .letters
            .iter()
            .map(|(c, pieces)| {
                (
                    *c,
                    pieces
                        .iter()
                        .map(|p| p.iter().map(place).collect())
                        .collect(),
                )
            })
            .collect();
        out.push((w.text.clone(), letters, w.joined.clone()));
        x += w.width + WORD_GAP;
    }
    out
}

/// What reading the scanned form gave.
#[derive(Clone, Debug)]
pub struct ScannedForm {
    /// One ink per page, as the reader returned it.
    pub inks: Vec<Ink>,
    /// The reader's warnings (skipped boxes and lines).
    pub warnings: Vec<String>,
    /// Seconds spent rendering and degrading the pages (summed over threads).
    pub render_s: f64,
    /// Seconds spent reading them (summed over threads).
    pub read_s: f64,
}

/// Scan every page of a filled form ([`scan_page`] with `opts.sim`, one seed per page drawn
/// from `rng`) and read it back with the sheet reader, the form given as
/// [`ScanOptions::form`] and `writer` as the ink's writer; as [`autopen::scan::read_scans`] does,
/// the pages with word lines are read again with the letter widths of all the boxes
/// (unless `opts.scan.letter_widths` gives them). Pages run on `opts.threads` threads; the
/// result does not depend on their number.
pub fn scan_form<R: Rng + ?Sized>(
    form: &FilledForm,
    writer: Option<&str>,
    opts: &RoundTripOptions,
    rng: &mut R,
) -> Result<ScannedForm> {
    let seeds: Vec<u64> = form.pages.iter().map(|_| rng.random()).collect();
    let scan = ScanOptions {
        form: Some(form.sheet.clone()),
        writer: writer.map(str::to_string),
        ..opts.scan.clone()
    };
    let threads = opts.threads.max(1);
    // Pass 1: render and read every page; pass 2: read the pages with word lines again,
    // cut by the letter widths of all the boxes (as `read_scans` does).
    type PageOut = Result<(usize, Gray, Ink, Vec<String>, f64, f64)>;
    let name = |i: usize| PathBuf::from(format!("form-page{}.png", form.sheet.pages[i].number));
    let first: Vec<PageOut> = in_threads(form.pages.len(), threads, &|i| {
        let page = &form.sheet.pages[i];
        let mut prng = ChaCha8Rng::seed_from_u64(seeds[i]);
        let t = Instant::now();
        let img = scan_page(page, Some(&form.pages[i]), &opts.sim, &mut prng)?;
        let render = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let (ink, warnings) = read_page(&img, &name(i), &scan)?;
        Ok((i, img, ink, warnings, render, t.elapsed().as_secs_f64()))
    });
    let mut pages = Vec::with_capacity(first.len());
    for r in first {
        pages.push(r?);
    }
    pages.sort_by_key(|p| p.0);
    if scan.letter_widths.is_none() {
        let inks: Vec<Ink> = pages.iter().map(|p| p.2.clone()).collect();
        let again = ScanOptions {
            letter_widths: Some(LetterWidths::measure(&inks)),
            ..scan.clone()
        };
        let with_words: Vec<usize> = (0..pages.len())
            .filter(|&i| !pages[i].2.words.is_empty())
            .collect();
        let pages_ref = &pages;
        type Reread = Result<(usize, Ink, Vec<String>, f64)>;
        let second: Vec<Reread> = in_threads(with_words.len(), threads, &|j| {
            let i = with_words[j];
            let t = Instant::now();
            let (ink, warnings) = read_page(&pages_ref[i].1, &name(i), &again)?;
            Ok((i, ink, warnings, t.elapsed().as_secs_f64()))
        });
        for r in second {
            let (i, ink, warnings, read) = r?;
            pages[i].2 = ink;
            pages[i].3 = warnings;
            pages[i].5 += read;
        }
    }
    let mut out = ScannedForm {
        inks: Vec::new(),
        warnings: Vec::new(),
        render_s: 0.0,
        read_s: 0.0,
    };
    for (_, _, ink, warnings, render, read) in pages {
        out.inks.push(ink);
        out.warnings.extend(warnings);
        out.render_s += render;
        out.read_s += read;
    }
    Ok(out)
}

/// Run `job(0..n)` on up to `threads` threads (contiguous chunks), results in order of
/// their index; a panicking thread gives an error for its chunk.
fn in_threads<T: Send>(
    n: usize,
    threads: usize,
    job: &(dyn Fn(usize) -> Result<T> + Sync),
) -> Vec<Result<T>> {
    let chunk = n.div_ceil(threads.max(1)).max(1);
    let jobs: Vec<usize> = (0..n).collect();
    std::thread::scope(|s| {
        let handles: Vec<_> = jobs
            .chunks(chunk)
            .map(|part| s.spawn(move || part.iter().map(|&i| job(i)).collect::<Vec<_>>()))
            .collect();
        handles
            .into_iter()
            .flat_map(|h| {
                h.join().unwrap_or_else(|_| {
                    vec![Err(Error::Invalid("a scanning thread panicked".into()))]
                })
            })
            .collect()
    })
}

/// The figures of one writer: both styles scored on the same held-out words.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// The writer.
    pub writer: String,
    /// Words trained on (by both styles) and held out.
    pub train_words: usize,
    /// Words held out.
    pub held_words: usize,
    /// Pages of the filled form.
    pub pages: usize,
    /// Isolated-character boxes filled, and read back as characters.
    pub boxes: (usize, usize),
    /// Words written on the form, and read back as words.
    pub words: (usize, usize),
    /// Words written smaller to fit their line.
    pub shrunk_words: usize,
    /// The reader's warnings.
    pub warnings: Vec<String>,
    /// The style trained from the tablet ink, scored.
    pub tablet: WordFigures,
    /// The style trained from the scans, scored.
    pub scan: WordFigures,
    /// Seconds: training both styles, rendering the scans, reading them, scoring.
    pub timing: [f64; 4],
    /// The style trained from the tablet ink.
    pub tablet_style: Style,
    /// The style trained from the scans.
    pub scan_style: Style,
    /// The inks read from the scans, one per page.
    pub scanned: Vec<Ink>,
    /// How the word lines were read against the words as written.
    pub reading: WordReading,
}

impl Comparison {
    /// Mean chamfer distance of the scan style over that of the tablet style (the target
    /// of issue 5 is at most 1.25).
    pub fn ratio(&self) -> f64 {
        self.scan.ours_mean() / self.tablet.ours_mean()
    }
}

/// Run the comparison for `writer` on `inks` (all ink as read; only the writer's is used):
/// split, train the tablet style, fill and scan a form with the training ink, read it, train
/// the scan style with the same options, and score both with [`eval::word_figures`] on
/// [`eval::real_words`] of the held-out words, from the same seed (drawn from `rng`, which
/// also seeds the scans).
pub fn compare_writer<R: Rng + ?Sized>(
    inks: &[Ink],
    writer: &str,
    opts: &RoundTripOptions,
    rng: &mut R,
) -> Result<Comparison> {
    let split = eval::split_writer(writer, inks);
    if split.train.is_empty() || split.held.is_empty() {
        return Err(Error::Invalid(format!(
            "writer {writer}: no words to hold out ({} training inks, {} held-out words)",
            split.train.len(),
            split.held_words
        )));
    }
    let t = Instant::now();
    let tablet = train(&split.train, &opts.train)?;
    let mut train_s = t.elapsed().as_secs_f64();
    let form = fill_form(&split.train, opts)?;
    let scanned = scan_form(&form, Some(writer), opts, rng)?;
    let t = Instant::now();
    let scan_style = train(&scanned.inks, &opts.train)?;
    train_s += t.elapsed().as_secs_f64();
    let t = Instant::now();
    let held = eval::real_words(&split.held);
    let mut tablet_fig = WordFigures::default();
    let mut scan_fig = WordFigures::default();
    for _ in 0..opts.score_rounds.max(1) {
        let seed: u64 = rng.random();
        for (style, fig) in [(&tablet, &mut tablet_fig), (&scan_style, &mut scan_fig)] {
            let f = eval::word_figures(style, &held, &mut ChaCha8Rng::seed_from_u64(seed));
            fig.ours.extend(f.ours);
            fig.baseline.extend(f.baseline);
            fig.ours_too_wide += f.ours_too_wide;
        }
    }
    let score_s = t.elapsed().as_secs_f64();
    let count = |inks: &[Ink], pred: &dyn Fn(&Segment) -> bool| -> usize {
        inks.iter()
            .flat_map(|i| &i.segments)
            .filter(|s| pred(s))
            .count()
    };
    let isolated = |s: &Segment| s.kind == SegmentKind::Char && s.word.is_none();
    Ok(Comparison {
        writer: writer.to_string(),
        train_words: split.train_words,
        held_words: split.held_words,
        pages: form.pages.len(),
        boxes: (
            count(&form.pages, &isolated),
            count(&scanned.inks, &isolated),
        ),
        words: (
            form.sheet
                .pages
                .iter()
                .flat_map(|p| &p.cells)
                .filter(|c| c.kind != CellKind::Char)
                .map(|c| c.text.split_whitespace().count())
                .sum(),
            scanned.inks.iter().map(|i| i.words.len()).sum(),
        ),
        shrunk_words: form.shrunk_words,
        warnings: scanned.warnings.clone(),
        tablet: tablet_fig,
        scan: scan_fig,
        timing: [train_s, scanned.render_s, scanned.read_s, score_s],
        tablet_style: tablet,
        scan_style,
        reading: word_reading(&form.truth, &scanned.inks),
        scanned: scanned.inks,
    })
}

/// How well the word lines of a scanned form were read, against the words as written
/// ([`FilledForm::truth`]): letter cuts, joins and pen-downs per letter.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WordReading {
    /// Words compared (read with the same letters as written).
    pub words: usize,
    /// Letters compared.
    pub letters: usize,
    /// Mean overlap (intersection over union) of a read letter's horizontal extent with the
    /// true letter's.
    pub cut_overlap: f64,
    /// Median of read width over true width, per letter.
    pub width_ratio: f64,
    /// Adjacent pairs the writer joined.
    pub true_joins: usize,
    /// Adjacent pairs the reader labelled joined.
    pub read_joins: usize,
    /// Pairs both joined.
    pub both_joins: usize,
    /// Mean pen-down pieces per in-word letter, as written and as read.
    pub pieces: (f64, f64),
    /// Share of the read letters' ink (by arc length) that lies within [`INK_MATCH_MM`] of
    /// the written letter's ink: how much of what the cut gave a letter is that letter's.
    pub ink_precision: f64,
    /// Share of the written letters' ink within [`INK_MATCH_MM`] of the read letter's ink:
    /// how much of each letter the cut found.
    pub ink_recall: f64,
    /// Share of the letters read starting at the written letter's start: the read first
    /// point lies nearer the written first point than the written last point (the writing
    /// direction, which paper does not keep, guessed right).
    pub same_start: f64,
}

/// How near (mm on the sheet) read ink must lie to written ink to count as the same ink in
/// [`WordReading::ink_precision`] and [`WordReading::ink_recall`]: a pen width.
pub const INK_MATCH_MM: f64 = 0.5;

/// Share of `a`'s ink, resampled every 0.1 mm, that lies within `tol` of `b`'s polylines.
fn near_share(a: &[Vec<Point>], b: &[Vec<Point>], tol: f64) -> f64 {
    let pts: Vec<Point> = a.iter().flat_map(|s| resample_step(s, 0.1)).collect();
    if pts.is_empty() {
        return 0.0;
    }
    let near = |p: Point| {
        b.iter().any(|s| match s.len() {
            0 => false,
            1 => p.dist(s[0]) <= tol,
            _ => s
                .windows(2)
                .any(|w| point_segment_distance(p, w[0], w[1]) <= tol),
        })
    };
    pts.iter().filter(|&&p| near(p)).count() as f64 / pts.len() as f64
}

/// Compare the words read from a scanned form (`scanned`, one ink per page) with the words
/// written on it. Words whose letters do not match the written ones are left out.
pub fn word_reading(truth: &[TrueWord], scanned: &[Ink]) -> WordReading {
    let mut out = WordReading::default();
    let (mut overlap, mut ratios) = (0.0, Vec::new());
    let (mut true_pieces, mut read_pieces, mut same_start) = (0usize, 0usize, 0usize);
    let (mut precision, mut recall) = (0.0, 0.0);
    let x_extent = |pieces: &[Vec<Point>]| {
        let b = bounds(pieces.iter().flatten());
        (b.min.x, b.max.x)
    };
    for (page, ink) in scanned.iter().enumerate() {
        let written: Vec<&TrueWord> = truth.iter().filter(|t| t.page == page).collect();
        if written.len() != ink.words.len() {
            continue;
        }
        for (w, t) in written.iter().enumerate() {
            let (letters, joined) = word_letters(ink, w);
            let same = letters.len() == t.letters.len()
                && letters.iter().zip(&t.letters).all(|(a, b)| a.0 == b.0);
            if !same {
                continue;
            }
            out.words += 1;
            for ((_, read), (_, real)) in letters.iter().zip(&t.letters) {
                let read: Vec<Vec<Point>> = read.iter().map(|p| p.to_vec()).collect();
                let (a0, a1) = x_extent(&read);
                let (b0, b1) = x_extent(real);
                let inter = (a1.min(b1) - a0.max(b0)).max(0.0);
                let union = (a1.max(b1) - a0.min(b0)).max(1e-9);
                overlap += inter / union;
                if b1 - b0 > 1e-6 {
                    ratios.push((a1 - a0) / (b1 - b0));
                }
                out.letters += 1;
                if let (Some(r0), Some(t0), Some(t1)) = (
                    read.first().and_then(|p| p.first()),
                    real.first().and_then(|p| p.first()),
                    real.last().and_then(|p| p.last()),
                ) {
                    same_start += usize::from(r0.dist(*t0) < r0.dist(*t1));
                }
                precision += near_share(&read, real, INK_MATCH_MM);
                recall += near_share(real, &read, INK_MATCH_MM);
                true_pieces += real.len();
                read_pieces += read.len();
            }
            for (a, b) in t.joined.iter().zip(&joined) {
                out.true_joins += usize::from(*a);
                out.read_joins += usize::from(*b);
                out.both_joins += usize::from(*a && *b);
            }
        }
    }
    let n = out.letters.max(1) as f64;
    out.cut_overlap = overlap / n;
    out.width_ratio = autopen::style::samples::median_of(ratios);
    out.pieces = (true_pieces as f64 / n, read_pieces as f64 / n);
    out.same_start = same_start as f64 / n;
    out.ink_precision = precision / n;
    out.ink_recall = recall / n;
    out
}
