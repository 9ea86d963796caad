//! Pages: words placed one at a time along lines (Chen et al. 2015, §4.6). Each word's size
//! and slope vary around the preceding word's (correlated Gaussian steps), each line's angle
//! is drawn from the writer's line-angle statistics, the left margin drifts a little, lines
//! wrap at the right margin, and a full page continues on the next.

use super::room::{Profile, ink_gap, widest_letter_gap};
use super::word::{CursiveMode, Letter, WordShape, compose};
use crate::error::{Error, Result, Setting};
use crate::geom::polyline::sheared_extent;
use crate::geom::{Affine, Point, Rect};
use crate::ink::{Ink, Page, PointRef, Range, Segment, SegmentKind, Span, Stroke};
use crate::style::Style;
use rand::Rng;
use rand_distr::{Distribution, Normal};
use std::borrow::Cow;
use std::collections::VecDeque;

/// Page margins in millimetres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Margins {
    /// Top margin.
    pub top: f64,
    /// Right margin.
    pub right: f64,
    /// Bottom margin.
    pub bottom: f64,
    /// Left margin.
    pub left: f64,
}

impl Margins {
    /// The same margin on all sides.
    pub fn uniform(m: f64) -> Margins {
        Margins {
            top: m,
            right: m,
            bottom: m,
            left: m,
        }
    }

    /// Parse `M`, `V,H` or `T,R,B,L` (millimetres).
    pub fn parse(s: &str) -> Result<Margins> {
        let v: Vec<f64> = s
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| margins(format!("margins {s:?}: expected M, V,H or T,R,B,L in mm")))?;
        if v.iter().any(|x| !x.is_finite() || *x < 0.0) {
            return Err(margins(format!("margins {s:?}: must be 0 mm or more")));
        }
        match v.as_slice() {
            [m] => Ok(Margins::uniform(*m)),
            [a, b] => Ok(Margins {
                top: *a,
                bottom: *a,
                left: *b,
                right: *b,
            }),
            [t, r, b, l] => Ok(Margins {
                top: *t,
                right: *r,
                bottom: *b,
                left: *l,
            }),
            _ => Err(margins(format!(
                "margins {s:?}: expected 1, 2 or 4 numbers"
            ))),
        }
    }
}

/// An error in the margins asked for.
fn margins(message: String) -> Error {
    Error::Setting {
        what: Setting::Margins,
        message,
    }
}

/// What to do with characters the style cannot write.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MissingPolicy {
    /// Refuse, listing the characters.
    #[default]
    Error,
    /// Leave them out.
    Skip,
    /// Take them from the built-in style, at the writer's x-height.
    Fallback,
}

/// Settings of the page layout.
#[derive(Clone, Debug)]
pub struct PageOptions {
    /// Paper size.
    pub paper: Page,
    /// Margins.
    pub margins: Margins,
    /// x-height in millimetres.
    pub size_mm: f64,
    /// Distance between baselines in mm (default: the writer's, in x-heights × size).
    pub line_spacing_mm: Option<f64>,
    /// Mean space between words in mm (default: the writer's, in x-heights × size); the
    /// spaces still vary as much, relative to their mean, as the writer's do.
    pub word_spacing_mm: Option<f64>,
    /// Joining.
    pub cursive: CursiveMode,
    /// Missing characters.
    pub missing: MissingPolicy,
}

impl Default for PageOptions {
    /// The command line's defaults: A5, 15 mm margins, 3 mm x-height, the writer's line
    /// spacing and joins, missing characters an error.
    fn default() -> Self {
        PageOptions {
            paper: Page {
                width: 148.0,
                height: 210.0,
            },
            margins: Margins::uniform(15.0),
            size_mm: 3.0,
            line_spacing_mm: None,
            word_spacing_mm: None,
            cursive: CursiveMode::Auto,
            missing: MissingPolicy::Error,
        }
    }
}

/// Narrowest space between words, x-heights, however the draw falls (unless asked for
/// narrower): words closer than this read as one.
const MIN_WORD_SPACE: f64 = 0.4;
/// Narrowest space between words as a share of the mean space (unless asked for
/// narrower). The printed writer's spaces (ART writer08, 281 measured) run from 0.75 to
/// 1.76 x-heights between their tenth and ninetieth percentiles around a median of 1.18;
/// drawn from a normal distribution, one space in twenty fell under half an x-height and
/// two words read as one.
const MIN_SPACE_SHARE: f64 = 0.65;
/// Deviation of the spaces between words relative to their mean, when `--word-spacing`
/// sets the mean of a style whose own is too small to scale by (the default's 0.2 / 1.1).
const DEFAULT_SPACE_VARIATION: f64 = 0.18;
/// Standard deviation of word-to-word size change, as a fraction of the x-height (the
/// paper's σ_h = 3 px at their scan resolution, ~40 px x-height).
const SIGMA_HEIGHT: f64 = 0.06;
/// Standard deviation of the word slope, degrees (the paper's σ_s).
const SIGMA_SLOPE_DEG: f64 = 2.0;
/// Correlation of a word's size and slope with the preceding word's.
const CARRY: f64 = 0.7;
/// Largest mean word slope, degrees, whatever the style says: real writers' words keep to a
/// few degrees of their line (the issue's ±4.3° came from badly cut words).
const MAX_SLOPE_MEAN_DEG: f64 = 3.0;
/// Largest mean line angle and line-to-line deviation, degrees.
const MAX_LINE_ANGLE_DEG: f64 = 2.0;
const MAX_LINE_ANGLE_SD_DEG: f64 = 1.0;
/// A word gap is at least this many times the widest gap between letters of the words on
/// either side (the measure asks 1.2: a little room for the pen's width).
const STAND_OUT: f64 = 1.35;
/// The widest word gap, as a share of the mean: the writer's own spread, but never a hole
/// twice the usual.
const MAX_SPACE_SHARE: f64 = 1.6;
/// Room left between the ink of a line and the ink of the line above, x-heights.
const LINE_CLEARANCE: f64 = 0.3;
/// Width of the columns in which lines are kept apart, x-heights.
const COLUMN: f64 = 0.05;
/// Step and limit of the left-margin drift, mm.
const MARGIN_DRIFT_MM: f64 = 0.4;
const MARGIN_DRIFT_MAX_MM: f64 = 3.0;

/// A word of the input: its characters with their positions in the text.
struct InputWord {
    chars: Vec<(char, usize)>,
}

/// Split one line of text into words of (char, text index).
fn words_of(line: &[(usize, char)]) -> Vec<InputWord> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    for &(i, c) in line {
        if c.is_whitespace() {
            if !cur.is_empty() {
                out.push(InputWord {
                    chars: std::mem::take(&mut cur),
                });
            }
        } else {
            cur.push((c, i));
        }
    }
    if !cur.is_empty() {
        out.push(InputWord { chars: cur });
    }
    out
}

/// Characters of `text` the style lacks (sorted, unique), excluding whitespace.
pub fn missing_chars(text: &str, style: &Style) -> Vec<char> {
    use unicode_normalization::UnicodeNormalization;
    let mut m: Vec<char> = text
        .nfc()
        .filter(|c| !c.is_whitespace() && !style.has(*c))
        .collect();
    m.sort_unstable();
    m.dedup();
    m
}

fn list(chars: &[char]) -> String {
    chars
        .iter()
        .map(|c| format!("'{c}'"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The style to write a text in: `style` itself, or, when characters are missing and the
/// policy is [`MissingPolicy::Fallback`], a copy completed with them from `fallback`, fitted
/// to the style's hand ([`crate::style::borrow::complete`]). Missing characters are an
/// error unless the policy says otherwise.
fn completed_style<'a>(
    text: &str,
    style: &'a Style,
    fallback: Option<&Style>,
    policy: MissingPolicy,
) -> Result<Cow<'a, Style>> {
    let missing = missing_chars(text, style);
    if missing.is_empty() {
        return Ok(Cow::Borrowed(style));
    }
    match policy {
        MissingPolicy::Error => Err(Error::Missing {
            message: format!(
                "the style \"{}\" has no glyphs for {}",
                style.name,
                list(&missing)
            ),
            lendable: true,
        }),
        MissingPolicy::Skip => Ok(Cow::Borrowed(style)),
        MissingPolicy::Fallback => {
            let still: Vec<char> = missing
                .iter()
                .copied()
                .filter(|c| !fallback.is_some_and(|f| f.has(*c)))
                .collect();
            if !still.is_empty() {
                return Err(Error::Missing {
                    message: format!(
                        "neither the style \"{}\" nor the built-in hands have glyphs for {}",
                        style.name,
                        list(&still)
                    ),
                    lendable: false,
                });
            }
            let mut completed = style.clone();
            if let Some(f) = fallback {
                crate::style::borrow::complete(&mut completed, &[f], &missing);
            }
            Ok(Cow::Owned(completed))
        }
    }
}

/// Where writing may go on the page, and the vertical room a line needs, in mm.
#[derive(Clone, Copy, Debug)]
struct Area {
    left: f64,
    right: f64,
    top: f64,
    bottom: f64,
    /// x-height, mm.
    size: f64,
    /// Room above a baseline: ascenders and capitals, plus what slant and the word's size
    /// and slope variation add.
    ascent: f64,
    /// Room a line needs below its baseline to be begun.
    descent: f64,
    /// Distance between baselines.
    line_step: f64,
}

/// Room between the tallest letters of a line and the deepest of the line above, at the
/// default line spacing, x-heights (a line still moves down where its ink would come
/// nearer than [`LINE_CLEARANCE`] to the line above).
const LINE_GAP: f64 = 0.5;
/// Room a line needs below its baseline to be begun on a page, x-heights: its words' own
/// ink decides the rest (a word that would cross the bottom margin goes to the next page),
/// so a page is filled as far as the writing really reaches.
const MIN_DESCENT: f64 = 0.3;

/// The default distance between baselines, x-heights: the writer's own when it was
/// measured; else what the hand's ascenders or capitals and its descenders take, and
/// [`LINE_GAP`] between them (a small hand is not spread over a page, a hand with long
/// descenders not crammed).
fn line_step(l: &crate::style::layout::Layout) -> f64 {
    if l.line_spacing.n > 0 {
        return l.line_spacing.mean;
    }
    l.ascender.max(l.capital) + l.descender + LINE_GAP
}

/// The largest x-height asked for, mm (letters a few centimetres high already fill A3).
const MAX_SIZE_MM: f64 = 200.0;

impl Area {
    /// The printable area of the page options for a style; an error when it cannot hold a
    /// line of writing at the asked size.
    fn new(style: &Style, opts: &PageOptions) -> Result<Area> {
        let size = opts.size_mm;
        let m = opts.margins;
        if !(size > 0.0 && size <= MAX_SIZE_MM) {
            return Err(Error::OutOfRange {
                what: Setting::Size,
                value: size,
                min: 0.0,
                max: MAX_SIZE_MM,
                min_included: false,
            });
        }
        let l = &style.layout;
        let area = Area {
            left: m.left,
            right: opts.paper.width - m.right,
            top: m.top,
            bottom: opts.paper.height - m.bottom,
            size,
            ascent: (l.ascender.max(l.capital) + 0.6) * size,
            descent: MIN_DESCENT * size,
            line_step: opts.line_spacing_mm.unwrap_or(line_step(l) * size),
        };
        if let Some(mm) = opts.line_spacing_mm
            && !(mm.is_finite() && mm >= size)
        {
            return Err(Error::Setting {
                what: Setting::LineSpacing,
                message: format!(
                    "line spacing {mm} mm: lines closer than the x-height ({size} mm) would be written over each other"
                ),
            });
        }
        if area.right - area.left < 4.0 * size
            || area.bottom - area.top < area.ascent + area.descent
        {
            return Err(Error::Invalid(format!(
                "the printable area ({:.0} × {:.0} mm) is too small for {size} mm writing",
                area.right - area.left,
                area.bottom - area.top
            )));
        }
        Ok(area)
    }

    /// The first baseline of a page.
    fn first_baseline(&self) -> f64 {
        self.top + self.ascent
    }

    /// Whether a box lies inside the printable area.
    fn holds(&self, b: &Rect) -> bool {
        let area = Rect {
            min: Point::new(self.left, self.top),
            max: Point::new(self.right, self.bottom),
        };
        area.contains(b.min, 1e-9) && area.contains(b.max, 1e-9)
    }
}

/// The distributions of the writer's (or the asked) spacing and line angles.
struct Spacing {
    /// Mean space between words, x-heights.
    space_mean: f64,
    /// Narrowest space between words, x-heights.
    space_floor: f64,
    word_space: Option<Normal<f64>>,
    line_angle: Option<Normal<f64>>,
    unit: Option<Normal<f64>>,
    /// Mean word slope, degrees (bounded: a mis-measured slope must not tilt every word).
    slope_mean: f64,
}

impl Spacing {
    fn new(style: &Style, opts: &PageOptions) -> Result<Spacing> {
        let l = &style.layout;
        let size = opts.size_mm;
        let (space_mean, space_sd) = match opts.word_spacing_mm {
            Some(mm) if !(mm >= 0.0 && mm.is_finite()) => {
                return Err(Error::OutOfRange {
                    what: Setting::WordSpacing,
                    value: mm,
                    min: 0.0,
                    max: f64::INFINITY,
                    min_included: true,
                });
            }
            Some(mm) => {
                // The writer's variation relative to their mean space; the default's when
                // that mean is too small to scale by.
                let own = &l.word_space;
                let relative = if own.mean > MIN_WORD_SPACE {
                    own.sd / own.mean
                } else {
                    DEFAULT_SPACE_VARIATION
                };
                (mm / size, relative * mm / size)
            }
            None => (l.word_space.mean, l.word_space.sd),
        };
        // A space must read as one: wider than most of the writer's gaps between letters
        // (their mean and two deviations; a printing writer's letters stand up to half an
        // x-height apart), at least MIN_SPACE_SHARE of the mean space (the writer's
        // narrowest tenth of spaces reads as words run together), and never under
        // MIN_WORD_SPACE. Asked for narrower, the floor gives way.
        let gap = &l.letter_gap;
        let floor = MIN_WORD_SPACE
            .max(gap.mean + 2.0 * gap.sd)
            .max(MIN_SPACE_SHARE * space_mean);
        let space_floor = match opts.word_spacing_mm {
            Some(_) => MIN_WORD_SPACE.min(space_mean),
            None => floor,
        };
        Ok(Spacing {
            space_mean,
            space_floor,
            word_space: Normal::new(space_mean, space_sd.max(1e-6)).ok(),
            line_angle: Normal::new(
                l.line_angle_deg
                    .mean
                    .clamp(-MAX_LINE_ANGLE_DEG, MAX_LINE_ANGLE_DEG),
                l.line_angle_deg.sd.clamp(1e-6, MAX_LINE_ANGLE_SD_DEG),
            )
            .ok(),
            unit: Normal::new(0.0, 1.0).ok(),
            slope_mean: l
                .word_slope_deg
                .mean
                .clamp(-MAX_SLOPE_MEAN_DEG, MAX_SLOPE_MEAN_DEG),
        })
    }

    fn unit<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        self.unit.as_ref().map_or(0.0, |d| d.sample(rng))
    }

    /// A line's angle, radians.
    fn line_angle<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        self.line_angle
            .as_ref()
            .map_or(0.0, |d| d.sample(rng))
            .to_radians()
    }

    /// The space after a word, x-heights: the writer's spread, between the floor and
    /// [`MAX_SPACE_SHARE`] of the mean.
    fn word_space<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        self.word_space
            .as_ref()
            .map_or(self.space_mean, |d| d.sample(rng))
            .min(self.space_cap())
            .max(self.space_floor)
    }

    /// The widest word gap, x-heights.
    fn space_cap(&self) -> f64 {
        (MAX_SPACE_SHARE * self.space_mean).max(self.space_floor)
    }
}

/// The page layout as it goes: pages done, the page being written, where the pen is.
struct Writer<'a> {
    /// The text's characters, numbered.
    chars: &'a [(usize, char)],
    style: &'a Style,
    opts: &'a PageOptions,
    area: Area,
    spacing: Spacing,
    /// Pages finished and not yet handed to the sink.
    pages: Vec<Ink>,
    /// How many pages have been finished.
    pages_done: usize,
    /// Characters of the text up to the end of the last finished page.
    chars_done: usize,
    page: PageBuilder,
    baseline: f64,
    /// Left-margin drift, mm.
    drift: f64,
    /// Word size and slope deviations, carried from word to word.
    size_dev: f64,
    slope_dev: f64,
    /// Where the next word starts, mm.
    x: f64,
    /// The current line's angle, radians.
    angle: f64,
    /// Tangent of the writer's slant, along which words are spaced.
    lean: f64,
    line_has_words: bool,
    /// The word before the pen on this line, which the next word's gap is measured from.
    prev_word: Option<PrevWord>,
    /// The gaps between words written so far (the last [`RECENT_GAPS`]), mm: the usual gap
    /// a new one may not be twice of.
    recent_gaps: VecDeque<f64>,
}

/// The widest word gap as a share of the usual (the median of the recent ones): a gap of
/// twice the usual reads as a hole in the line.
const USUAL_GAP_SHARE: f64 = 1.7;
/// How many recent word gaps tell the usual one.
const RECENT_GAPS: usize = 40;

/// The ink of a word on the line being written, and the widest gap between its letters, mm.
struct PrevWord {
    ink: Vec<Vec<Point>>,
    letter_gap: f64,
}

impl<'a> Writer<'a> {
    fn new(
        chars: &'a [(usize, char)],
        style: &'a Style,
        opts: &'a PageOptions,
    ) -> Result<Writer<'a>> {
        let area = Area::new(style, opts)?;
        Ok(Writer {
            chars,
            style,
            opts,
            area,
            spacing: Spacing::new(style, opts)?,
            pages: Vec::new(),
            pages_done: 0,
            chars_done: 0,
            page: PageBuilder::new(opts.paper, style),
            baseline: area.first_baseline(),
            drift: 0.0,
            size_dev: 0.0,
            slope_dev: 0.0,
            x: area.left,
            angle: 0.0,
            lean: style.layout.slant_deg.to_radians().tan(),
            line_has_words: false,
            prev_word: None,
            recent_gaps: VecDeque::new(),
        })
    }

    /// Finish the page and start a new one at its first baseline.
    fn turn_page(&mut self) {
        let done = std::mem::replace(
            &mut self.page,
            PageBuilder::new(self.opts.paper, self.style),
        );
        self.chars_done = self.chars_done.max(done.end());
        self.pages.push(done.finish(self.chars));
        self.pages_done += 1;
        self.baseline = self.area.first_baseline();
    }

    /// Hand the finished pages to `sink`, with how far through the text they reach.
    fn flush(&mut self, sink: &mut dyn PageSink) -> Result<()> {
        for page in self.pages.drain(..) {
            let progress = PageProgress {
                chars_done: self.chars_done,
                chars_total: self.chars.len(),
                pages: self.pages_done,
            };
            sink.page(page, progress)?;
        }
        Ok(())
    }

    /// Finish the line being written: move it down as far as it must go to keep clear of
    /// the line above ([`LINE_CLEARANCE`], column by column, so a long descender of the
    /// line above may hang where this line has no ink under it), and onto the next page
    /// when that takes it past the bottom margin. True when it moved to a new page.
    fn end_line(&mut self) -> bool {
        self.prev_word = None;
        if self.page.pending.is_empty() {
            return false;
        }
        let size = self.area.size;
        let ink = self.page.pending_ink();
        let refs: Vec<&[Point]> = ink.iter().map(Vec::as_slice).collect();
        let width = self.opts.paper.width;
        let mut dy = self.page.above.as_ref().map_or(0.0, |above| {
            let top = Profile::of(&refs, 0.0, width, COLUMN * size, false);
            above.push_below(&top, LINE_CLEARANCE * size)
        });
        let b = crate::geom::polyline::bounds(ink.iter().flatten());
        let mut moved = false;
        if dy > 0.0 && b.max.y + dy > self.area.bottom && self.page.has_ink() {
            let line = std::mem::take(&mut self.page.pending);
            let old = self.baseline;
            self.turn_page();
            self.page.pending = line;
            dy = (self.area.first_baseline() - old).max(self.area.top - b.min.y);
            self.baseline = old;
            moved = true;
        }
        self.page.commit_line(dy, COLUMN * size);
        self.baseline += dy;
        moved
    }

    /// Move down a line (and to a new page when the line would not fit).
    fn next_baseline(&mut self) {
        self.baseline += self.area.line_step;
        if self.baseline + self.area.descent > self.area.bottom {
            self.turn_page();
        }
    }

    /// The left margin drifts a little from line to line.
    fn drift_margin<R: Rng + ?Sized>(&mut self, rng: &mut R) {
        self.drift =
            (self.drift + MARGIN_DRIFT_MM * self.spacing.unit(rng)).clamp(0.0, MARGIN_DRIFT_MAX_MM);
    }

    /// Write one line of the text (it may wrap into several).
    fn write_line<R: Rng + ?Sized>(
        &mut self,
        line: &[(usize, char)],
        sink: &mut dyn PageSink,
        rng: &mut R,
    ) -> Result<()> {
        let words = words_of(line);
        if words.is_empty() {
            // A blank line: vertical space, as in a letter.
            self.next_baseline();
            return self.flush(sink);
        }
        let mut queue: VecDeque<Vec<(char, usize)>> = words.into_iter().map(|w| w.chars).collect();
        self.x = self.area.left + self.drift;
        self.angle = self.spacing.line_angle(rng);
        self.line_has_words = false;
        while let Some(word) = queue.pop_front() {
            self.write_word(&word, &mut queue, rng)?;
            self.flush(sink)?;
        }
        self.end_line();
        self.drift_margin(rng);
        self.next_baseline();
        self.flush(sink)
    }

    /// The letters of a word the style can write, with their text positions (characters
    /// left out under [`MissingPolicy::Skip`] are dropped). A letter the style borrowed
    /// from another hand is not its writer's own, so it is never joined.
    fn letters(&self, word: &[(char, usize)]) -> Vec<(Letter<'a>, usize)> {
        let style = self.style;
        word.iter()
            .filter(|(c, _)| style.has(*c))
            .map(|&(ch, i)| {
                let own = style.char_model(ch).is_some_and(|m| m.is_own());
                (Letter { ch, style, own }, i)
            })
            .collect()
    }

    /// The next word's size and slope deviations (correlated with the previous word's).
    fn vary_size_and_slope<R: Rng + ?Sized>(&mut self, rng: &mut R) {
        let keep = (1.0 - CARRY * CARRY).sqrt();
        self.size_dev = CARRY * self.size_dev + keep * SIGMA_HEIGHT * self.spacing.unit(rng);
        self.slope_dev = CARRY * self.slope_dev + keep * SIGMA_SLOPE_DEG * self.spacing.unit(rng);
    }

    /// Compose a word and put it on the line, wrapping, splitting or turning the page as
    /// it needs; a word that has to wait (the line wrapped, the page turned, or it was
    /// split in two) goes back to the front of the queue.
    fn write_word<R: Rng + ?Sized>(
        &mut self,
        word: &[(char, usize)],
        queue: &mut VecDeque<Vec<(char, usize)>>,
        rng: &mut R,
    ) -> Result<()> {
        let letters = self.letters(word);
        if letters.is_empty() {
            return Ok(());
        }
        let only: Vec<Letter> = letters.iter().map(|(l, _)| *l).collect();
        let shape = compose(&only, self.opts.cursive, rng);
        self.vary_size_and_slope(rng);
        let scale = self.area.size * (1.0 + self.size_dev).clamp(0.8, 1.2);
        let width = shape.bounds.width() * scale;
        // Words are spaced along the writer's slant, as the spaces were measured: the
        // word's extent along it starts at the pen.
        let (lean_left, lean_right) = sheared_extent(shape.strokes.iter().flatten(), self.lean);
        let area = self.area;
        if width > area.right - area.left {
            // A word longer than the line: split it where it must break.
            let half = word.len() / 2;
            if half == 0 {
                return Err(Error::Invalid(
                    "a single character is wider than the printable area".into(),
                ));
            }
            queue.push_front(word[half..].to_vec());
            queue.push_front(word[..half].to_vec());
            return Ok(());
        }
        let right_end = self.x + (shape.bounds.max.x - lean_left) * scale;
        if self.line_has_words && right_end > area.right {
            // Wrap: this word starts the next line.
            queue.push_front(word.to_vec());
            self.wrap(rng);
            return Ok(());
        }
        if !self.line_has_words && self.baseline + area.descent > area.bottom {
            self.turn_page();
        }
        let Some((placement, b)) = self.fit(&shape, lean_left, scale, word, queue)? else {
            return Ok(());
        };
        let chars: Vec<char> = letters.iter().map(|(l, _)| l.ch).collect();
        let letter_gap = widest_letter_gap(&shape, &chars) * scale;
        let ink: Vec<Vec<Point>> = shape
            .strokes
            .iter()
            .map(|s| s.iter().map(|p| placement.apply(*p)).collect())
            .collect();
        let dx = self.spaced(&ink, letter_gap, scale);
        if dx > 0.0 && b.max.x + dx > area.right && self.line_has_words {
            // Spaced so that the gap reads, it no longer fits: it starts the next line.
            queue.push_front(word.to_vec());
            self.wrap(rng);
            return Ok(());
        }
        let shift = Affine::translate(Point::new(dx, 0.0));
        let ink = ink
            .into_iter()
            .map(|s| s.into_iter().map(|p| shift.apply(p)).collect())
            .collect();
        self.prev_word = Some(PrevWord { ink, letter_gap });
        self.page.place(Placed {
            shape,
            placement: placement.then(&shift),
            indices: letters.iter().map(|(_, i)| *i).collect(),
            text: chars.iter().collect(),
        });
        self.line_has_words = true;
        let space = self.spacing.word_space(rng) * scale;
        self.x += dx + (lean_right - lean_left) * scale + space;
        Ok(())
    }

    /// How far to move a word placed after the previous word of its line (page `ink`, the
    /// widest gap between its letters `letter_gap`, mm) so that the gap between them reads
    /// as a word gap: at least the space floor and [`STAND_OUT`] times the widest letter
    /// gap of either word (unless `--word-spacing` asked for narrower), and never twice the
    /// usual gap of the words written so far. Gaps are the shortest distance between the
    /// two words' ink ([`ink_gap`]).
    fn spaced(&mut self, ink: &[Vec<Point>], letter_gap: f64, scale: f64) -> f64 {
        let Some(prev) = &self.prev_word else {
            return 0.0;
        };
        let own = self.opts.word_spacing_mm.is_none();
        let letters = if own {
            STAND_OUT * prev.letter_gap.max(letter_gap)
        } else {
            0.0
        };
        let floor = (self.spacing.space_floor * scale).max(letters);
        let usual = median_of(&self.recent_gaps)
            .unwrap_or(self.spacing.space_mean * scale)
            .max(floor);
        let cap = (self.spacing.space_cap() * scale)
            .min(USUAL_GAP_SHARE * usual)
            .max(1.25 * floor);
        let before: Vec<&[Point]> = prev.ink.iter().map(Vec::as_slice).collect();
        let mut dx = 0.0;
        let mut gap = 0.0;
        for _ in 0..4 {
            let moved: Vec<Vec<Point>> = ink
                .iter()
                .map(|s| s.iter().map(|p| Point::new(p.x + dx, p.y)).collect())
                .collect();
            let after: Vec<&[Point]> = moved.iter().map(Vec::as_slice).collect();
            gap = ink_gap(&before, &after, 2.0 * cap);
            if gap < floor {
                dx += floor - gap + 0.02 * self.area.size;
            } else if gap > cap {
                dx -= gap - cap;
            } else {
                break;
            }
        }
        self.recent_gaps.push_back(gap);
        if self.recent_gaps.len() > RECENT_GAPS {
            self.recent_gaps.pop_front();
        }
        dx
    }

    /// End the line in the middle of the text's line: the next word starts a new one.
    fn wrap<R: Rng + ?Sized>(&mut self, rng: &mut R) {
        self.end_line();
        self.baseline += self.area.line_step;
        self.drift_margin(rng);
        self.x = self.area.left + self.drift;
        self.angle = self.spacing.line_angle(rng);
        self.line_has_words = false;
        if self.baseline + self.area.descent > self.area.bottom {
            self.turn_page();
        }
    }

    /// The word frame → page map of a word at the pen (scale, rotate by the line's angle
    /// and the word's slope, move the left end of its baseline onto the line), and its box.
    /// Near an edge, where a slanted word may poke out, it is written level and pulled in;
    /// `None` when it has to wait for another line or page (it is back in the queue).
    fn fit(
        &mut self,
        shape: &WordShape,
        lean_left: f64,
        scale: f64,
        word: &[(char, usize)],
        queue: &mut VecDeque<Vec<(char, usize)>>,
    ) -> Result<Option<(Affine, Rect)>> {
        let area = self.area;
        let size = area.size;
        let word_angle = self.angle + (self.spacing.slope_mean + self.slope_dev).to_radians();
        // Rising to the right = counter-clockwise on the page.
        let line_y = self.baseline - (self.x - area.left) * self.angle.tan();
        let to_origin = Affine::scale(scale, scale)
            .then(&Affine::translate(Point::new(-lean_left * scale, 0.0)));
        let placement = to_origin
            .then(&Affine::rotate(-word_angle))
            .then(&Affine::translate(Point::new(self.x, line_y)));
        let b = transformed_bounds(shape, &placement);
        if area.holds(&b) {
            return Ok(Some((placement, b)));
        }
        // Level, pulled in from the right edge, or (a descender swinging left under the
        // slant) from the left one.
        let level_at = |x: f64| to_origin.then(&Affine::translate(Point::new(x, self.baseline)));
        let b = transformed_bounds(shape, &level_at(self.x));
        let dx = if b.max.x > area.right {
            area.right - b.max.x
        } else {
            (area.left - b.min.x).max(0.0)
        };
        let level = level_at(self.x + dx);
        let b = transformed_bounds(shape, &level);
        if b.min.y < area.top {
            // Taller than the room above the first baseline: lower the line.
            self.baseline += area.top - b.min.y + 0.1 * size;
            queue.push_front(word.to_vec());
            return Ok(None);
        }
        if b.max.y > area.bottom {
            if self.page.is_empty() {
                return Err(Error::DoesNotFit {
                    message: format!(
                        "a word does not fit between the top and bottom margins at {size} mm"
                    ),
                    place: Setting::Margins,
                });
            }
            if self.end_line() {
                self.next_baseline();
            } else {
                self.turn_page();
            }
            self.x = area.left + self.drift;
            self.line_has_words = false;
            queue.push_front(word.to_vec());
            return Ok(None);
        }
        if !area.holds(&b) {
            if self.line_has_words {
                queue.push_front(word.to_vec());
                self.x = area.right + 1.0;
                return Ok(None);
            }
            let text: String = word.iter().map(|(c, _)| c).collect();
            return Err(Error::DoesNotFit {
                message: format!(
                    "cannot fit the word \"{text}\" inside the margins at {size} mm (its box {:.1}..{:.1} × {:.1}..{:.1} mm, the area {:.1}..{:.1} × {:.1}..{:.1})",
                    b.min.x,
                    b.max.x,
                    b.min.y,
                    b.max.y,
                    area.left,
                    area.right,
                    area.top,
                    area.bottom
                ),
                place: Setting::Margins,
            });
        }
        Ok(Some((level, b)))
    }

    /// Finish the last page (an empty text still makes one, blank, page) and hand it over.
    fn finish(mut self, sink: &mut dyn PageSink) -> Result<()> {
        self.end_line();
        if !self.page.is_empty() || self.pages_done == 0 {
            let last = std::mem::replace(
                &mut self.page,
                PageBuilder::new(self.opts.paper, self.style),
            );
            self.pages.push(last.finish(self.chars));
            self.pages_done += 1;
        }
        self.chars_done = self.chars.len();
        self.flush(sink)
    }
}

/// How far a text has been laid out, given with every finished page.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PageProgress {
    /// Characters of the text on the pages finished so far (counting spaces and line ends).
    pub chars_done: usize,
    /// Characters of the whole text.
    pub chars_total: usize,
    /// Pages finished so far, this one included.
    pub pages: usize,
}

/// Where pages go as they are laid out, one at a time: the CLI writes each to its file and
/// lets it go (a long text never has to fit in memory), [`lay_out`] collects them.
pub trait PageSink {
    /// Take a finished page.
    fn page(&mut self, page: Ink, progress: PageProgress) -> Result<()>;
}

impl PageSink for Vec<Ink> {
    fn page(&mut self, page: Ink, _: PageProgress) -> Result<()> {
        self.push(page);
        Ok(())
    }
}

impl<F: FnMut(Ink, PageProgress) -> Result<()>> PageSink for F {
    fn page(&mut self, page: Ink, progress: PageProgress) -> Result<()> {
        self(page, progress)
    }
}

/// The pages of ink for a text: line by line, word by word, each word composed
/// ([`compose`]) and placed on its line with the writer's size, slope and spacing
/// variation; lines wrap at the right margin, pages turn at the bottom.
pub fn lay_out<R: Rng + ?Sized>(
    text: &str,
    style: &Style,
    fallback: Option<&Style>,
    opts: &PageOptions,
    rng: &mut R,
) -> Result<Vec<Ink>> {
    let mut pages = Vec::new();
    lay_out_into(text, style, fallback, opts, rng, &mut pages)?;
    Ok(pages)
}

/// [`lay_out`], handing each page to `sink` as soon as it is full, so that memory stays
/// that of one page however long the text. Each page's `text` is the part of the text on
/// it, which its segments' positions count into.
pub fn lay_out_into<R: Rng + ?Sized>(
    text: &str,
    style: &Style,
    fallback: Option<&Style>,
    opts: &PageOptions,
    rng: &mut R,
    sink: &mut dyn PageSink,
) -> Result<()> {
    let style = completed_style(text, style, fallback, opts.missing)?;
    let chars: Vec<(usize, char)> = text.chars().enumerate().collect();
    let mut writer = Writer::new(&chars, &style, opts)?;
    for line in chars.split(|(_, c)| *c == '\n') {
        writer.write_line(line, sink, rng)?;
    }
    writer.finish(sink)
}

fn transformed_bounds(shape: &WordShape, m: &Affine) -> Rect {
    crate::geom::polyline::bounds(
        shape
            .strokes
            .iter()
            .flatten()
            .map(|p| m.apply(*p))
            .collect::<Vec<_>>()
            .iter(),
    )
}

/// A word placed on the line being written, not yet on the page: the line may still move
/// down, or to the next page, to keep clear of the line above.
struct Placed {
    shape: WordShape,
    placement: Affine,
    indices: Vec<usize>,
    text: String,
}

/// Accumulates one page of ink.
struct PageBuilder {
    ink: Ink,
    line_words: Vec<usize>,
    /// Text positions of the first and last character written on the page.
    first: Option<usize>,
    last: usize,
    /// The words of the line being written.
    pending: Vec<Placed>,
    /// The lowest ink of the last line on the page, column by column.
    above: Option<Profile>,
}

impl PageBuilder {
    fn new(paper: Page, style: &Style) -> PageBuilder {
        let ink = Ink {
            writer: Some(style.writer.clone()),
            source: Some(format!("autopen synthesis, style \"{}\"", style.name)),
            license: style.sources.first().map(|s| s.license.clone()),
            page: Some(paper),
            ..Ink::default()
        };
        PageBuilder {
            ink,
            line_words: Vec::new(),
            first: None,
            last: 0,
            pending: Vec::new(),
            above: None,
        }
    }

    /// Whether nothing is written on the page, nor on the line being written.
    fn is_empty(&self) -> bool {
        self.ink.strokes.is_empty() && self.pending.is_empty()
    }

    /// Whether lines are written on the page.
    fn has_ink(&self) -> bool {
        !self.ink.strokes.is_empty()
    }

    /// Put a word on the line being written.
    fn place(&mut self, word: Placed) {
        self.pending.push(word);
    }

    /// The page ink of the line being written.
    fn pending_ink(&self) -> Vec<Vec<Point>> {
        self.pending
            .iter()
            .flat_map(|w| {
                w.shape
                    .strokes
                    .iter()
                    .map(|s| s.iter().map(|p| w.placement.apply(*p)).collect())
            })
            .collect()
    }

    /// Write the line being written onto the page, `dy` mm lower than it was placed, and
    /// keep its lowest ink (columns `column` mm wide) for the next line to keep clear of.
    fn commit_line(&mut self, dy: f64, column: f64) {
        let start = self.ink.strokes.len();
        let down = Affine::translate(Point::new(0.0, dy));
        for w in std::mem::take(&mut self.pending) {
            self.add_word(&w.shape, &w.placement.then(&down), &w.indices, &w.text);
        }
        let width = self.ink.page.map_or(0.0, |p| p.width);
        let line: Vec<&[Point]> = self.ink.strokes[start..]
            .iter()
            .map(|s| s.points.as_slice())
            .collect();
        if !line.is_empty() {
            self.above = Some(Profile::of(&line, 0.0, width, column, true));
        }
        self.end_line();
    }

    fn add_word(&mut self, shape: &WordShape, m: &Affine, indices: &[usize], text: &str) {
        let base = self.ink.strokes.len();
        for s in &shape.strokes {
            self.ink
                .strokes
                .push(Stroke::new(s.iter().map(|p| m.apply(*p)).collect()));
        }
        if shape.strokes.is_empty() {
            return;
        }
        if let (Some(&a), Some(&b)) = (indices.first(), indices.last()) {
            self.first = Some(self.first.map_or(a, |f| f.min(a)));
            self.last = self.last.max(b);
        }
        let word_idx = self.ink.words.len();
        let range = |(s, a, b): (usize, usize, usize)| {
            Range::new(PointRef::new(base + s, a), PointRef::new(base + s, b))
        };
        let chars: Vec<char> = text.chars().collect();
        for (k, pieces) in shape.chars.iter().enumerate() {
            if pieces.is_empty() {
                continue;
            }
            self.ink.segments.push(Segment {
                kind: SegmentKind::Char,
                text: chars.get(k).map_or_else(String::new, |c| c.to_string()),
                index: indices.get(k).copied().unwrap_or(0),
                ranges: pieces.iter().map(|&p| range(p)).collect(),
                word: Some(word_idx),
            });
        }
        for &(k, piece) in &shape.ligatures {
            let t: String = chars.iter().skip(k).take(2).collect();
            self.ink.segments.push(Segment {
                kind: SegmentKind::Ligature,
                text: t,
                index: indices.get(k).copied().unwrap_or(0),
                ranges: vec![range(piece)],
                word: Some(word_idx),
            });
        }
        let last = self.ink.strokes.len() - 1;
        self.ink.words.push(Span {
            text: text.to_string(),
            index: indices.first().copied().unwrap_or(0),
            ranges: vec![Range::new(
                PointRef::new(base, 0),
                PointRef::new(last, self.ink.strokes[last].points.len() - 1),
            )],
            line: None,
        });
        self.line_words.push(word_idx);
    }

    fn end_line(&mut self) {
        if self.line_words.is_empty() {
            return;
        }
        let line_idx = self.ink.lines.len();
        let first = &self.ink.words[self.line_words[0]];
        let last = &self.ink.words[*self.line_words.last().unwrap_or(&0)];
        let mut text = String::new();
        for (k, &w) in self.line_words.iter().enumerate() {
            if k > 0 {
                text.push(' ');
            }
            text.push_str(&self.ink.words[w].text);
        }
        let span = Span {
            text,
            index: first.index,
            ranges: vec![Range::new(first.ranges[0].from, last.ranges[0].to)],
            line: None,
        };
        for &w in &self.line_words {
            self.ink.words[w].line = Some(line_idx);
        }
        self.ink.lines.push(span);
        self.line_words.clear();
    }

    /// The text position just after the page's last character (0 for an empty page).
    fn end(&self) -> usize {
        if self.first.is_some() {
            self.last + 1
        } else {
            0
        }
    }

    /// The page, its `text` the part of the whole text on it (from its first character
    /// to its last, spaces and line ends included) and every position counted into that.
    fn finish(mut self, chars: &[(usize, char)]) -> Ink {
        if !self.pending.is_empty() {
            self.commit_line(0.0, 1.0);
        }
        self.end_line();
        let first = self.first.unwrap_or(0);
        let end = self.end();
        self.ink.text = Some(
            chars[first.min(chars.len())..end.min(chars.len())]
                .iter()
                .map(|(_, c)| c)
                .collect(),
        );
        for seg in &mut self.ink.segments {
            seg.index -= first.min(seg.index);
        }
        for span in self.ink.words.iter_mut().chain(self.ink.lines.iter_mut()) {
            span.index -= first.min(span.index);
        }
        self.ink
    }
}

/// The median of some values (`None` for none).
fn median_of(values: &VecDeque<f64>) -> Option<f64> {
    let mut v: Vec<f64> = values.iter().copied().collect();
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied()
}
