//! Pages: words placed one at a time along lines (Chen et al. 2015, §4.6). Each word's size
//! and slope vary around the preceding word's (correlated Gaussian steps), each line's angle
//! is drawn from the writer's line-angle statistics, the left margin drifts a little, lines
//! wrap at the right margin, and a full page continues on the next.

use super::word::{CursiveMode, Letter, WordShape, compose};
use crate::error::{Error, Result};
use crate::geom::{Affine, Point, Rect};
use crate::ink::{Ink, Page, PointRef, Range, Segment, SegmentKind, Span, Stroke};
use crate::style::Style;
use rand::Rng;
use rand_distr::{Distribution, Normal};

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
            .map_err(|_| {
                Error::Invalid(format!("--margins {s:?}: expected M, V,H or T,R,B,L in mm"))
            })?;
        if v.iter().any(|x| !x.is_finite() || *x < 0.0) {
            return Err(Error::Invalid(format!(
                "--margins {s:?}: margins must be non-negative"
            )));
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
            _ => Err(Error::Invalid(format!(
                "--margins {s:?}: expected 1, 2 or 4 numbers"
            ))),
        }
    }
}

/// What to do with characters the style cannot write.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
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
    let mut m: Vec<char> = text
        .chars()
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

/// The pages of ink for a text.
pub fn lay_out<R: Rng + ?Sized>(
    text: &str,
    style: &Style,
    fallback: Option<&Style>,
    opts: &PageOptions,
    rng: &mut R,
) -> Result<Vec<Ink>> {
    let missing = missing_chars(text, style);
    if !missing.is_empty() {
        match opts.missing {
            MissingPolicy::Error => {
                return Err(Error::Invalid(format!(
                    "the style \"{}\" has no glyphs for {} (use --missing skip or --missing fallback)",
                    style.name,
                    list(&missing)
                )));
            }
            MissingPolicy::Fallback => {
                let still: Vec<char> = missing
                    .iter()
                    .copied()
                    .filter(|c| !fallback.is_some_and(|f| f.has(*c)))
                    .collect();
                if !still.is_empty() {
                    return Err(Error::Invalid(format!(
                        "neither the style \"{}\" nor the built-in style has glyphs for {} (use --missing skip)",
                        style.name,
                        list(&still)
                    )));
                }
            }
            MissingPolicy::Skip => {}
        }
    }
    let size = opts.size_mm;
    let m = opts.margins;
    let (left, right) = (m.left, opts.paper.width - m.right);
    let (top, bottom) = (m.top, opts.paper.height - m.bottom);
    if !(size > 0.0 && size.is_finite()) {
        return Err(Error::Invalid(format!(
            "--size {size}: the x-height must be a positive number of mm"
        )));
    }
    let l = &style.layout;
    // Room above the first baseline: ascenders and capitals, plus what slant and the word's
    // size and slope variation add.
    let ascent = (l.ascender.max(l.capital) + 0.6) * size;
    let descent = (l.descender + 0.2) * size;
    let line_step = opts.line_spacing_mm.unwrap_or(l.line_spacing.mean * size);
    if right - left < 4.0 * size || bottom - top < ascent + descent {
        return Err(Error::Invalid(format!(
            "the printable area ({:.0} × {:.0} mm) is too small for {size} mm writing",
            right - left,
            bottom - top
        )));
    }
    let (space_mean, space_sd) = match opts.word_spacing_mm {
        Some(mm) if !(mm >= 0.0 && mm.is_finite()) => {
            return Err(Error::Invalid(format!(
                "--word-spacing {mm}: the space between words must be a number of mm, 0 or more"
            )));
        }
        Some(mm) => {
            // The writer's variation relative to their mean space; the default's when that
            // mean is too small to scale by.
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
    // Asked for narrower, the floor gives way.
    let space_floor = match opts.word_spacing_mm {
        Some(_) => MIN_WORD_SPACE.min(space_mean),
        None => MIN_WORD_SPACE,
    };
    let word_space = Normal::new(space_mean, space_sd.max(1e-6)).ok();
    let line_angle = Normal::new(l.line_angle_deg.mean, l.line_angle_deg.sd.max(1e-6)).ok();
    let unit = Normal::new(0.0, 1.0).ok();

    let chars: Vec<(usize, char)> = text.chars().enumerate().collect();
    let mut pages = Vec::new();
    let mut page = PageBuilder::new(opts.paper, text, style);
    let mut baseline = top + ascent;
    let mut drift = 0.0f64;
    let mut size_dev = 0.0f64;
    let mut slope_dev = 0.0f64;
    let slope_mean = l.word_slope_deg.mean.clamp(-5.0, 5.0);
    for line in chars.split(|(_, c)| *c == '\n') {
        let words = words_of(line);
        if words.is_empty() {
            // A blank line: vertical space, as in a letter.
            baseline += line_step;
            if baseline + descent > bottom {
                pages.push(page.finish());
                page = PageBuilder::new(opts.paper, text, style);
                baseline = top + ascent;
            }
            continue;
        }
        let mut queue: std::collections::VecDeque<Vec<(char, usize)>> =
            words.into_iter().map(|w| w.chars).collect();
        let mut x = left + drift;
        let mut angle = line_angle
            .as_ref()
            .map_or(0.0, |d| d.sample(rng))
            .to_radians();
        let mut line_has_words = false;
        while let Some(word) = queue.pop_front() {
            let letters: Vec<(Letter, usize)> = word
                .iter()
                .filter_map(|&(c, i)| {
                    if style.has(c) {
                        Some((
                            Letter {
                                ch: c,
                                style,
                                own: true,
                            },
                            i,
                        ))
                    } else {
                        match (opts.missing, fallback) {
                            (MissingPolicy::Fallback, Some(f)) if f.has(c) => Some((
                                Letter {
                                    ch: c,
                                    style: f,
                                    own: false,
                                },
                                i,
                            )),
                            _ => None,
                        }
                    }
                })
                .collect();
            if letters.is_empty() {
                continue;
            }
            let only: Vec<Letter> = letters.iter().map(|(l, _)| *l).collect();
            let shape = compose(&only, opts.cursive, rng);
            size_dev = CARRY * size_dev
                + (1.0 - CARRY * CARRY).sqrt()
                    * SIGMA_HEIGHT
                    * unit.as_ref().map_or(0.0, |d| d.sample(rng));
            slope_dev = CARRY * slope_dev
                + (1.0 - CARRY * CARRY).sqrt()
                    * SIGMA_SLOPE_DEG
                    * unit.as_ref().map_or(0.0, |d| d.sample(rng));
            let scale = size * (1.0 + size_dev).clamp(0.8, 1.2);
            let width = shape.bounds.width() * scale;
            if width > right - left {
                // A word longer than the line: split it where it must break.
                let half = word.len() / 2;
                if half == 0 {
                    return Err(Error::Invalid(
                        "a single character is wider than the printable area".into(),
                    ));
                }
                queue.push_front(word[half..].to_vec());
                queue.push_front(word[..half].to_vec());
                continue;
            }
            if line_has_words && x + width > right {
                // Wrap: this word starts the next line.
                queue.push_front(word);
                page.end_line();
                baseline += line_step;
                drift = (drift + MARGIN_DRIFT_MM * unit.as_ref().map_or(0.0, |d| d.sample(rng)))
                    .clamp(0.0, MARGIN_DRIFT_MAX_MM);
                x = left + drift;
                angle = line_angle
                    .as_ref()
                    .map_or(0.0, |d| d.sample(rng))
                    .to_radians();
                line_has_words = false;
                if baseline + descent > bottom {
                    pages.push(page.finish());
                    page = PageBuilder::new(opts.paper, text, style);
                    baseline = top + ascent;
                }
                continue;
            }
            if !line_has_words && baseline + descent > bottom {
                pages.push(page.finish());
                page = PageBuilder::new(opts.paper, text, style);
                baseline = top + ascent;
            }
            let word_angle = angle + (slope_mean + slope_dev).to_radians();
            // Word frame → page: scale, rotate (rising to the right = counter-clockwise on the
            // page), then move the word's left end of baseline to (x, y on the line).
            let line_y = baseline - (x - left) * angle.tan();
            let mut placement = Affine::scale(scale, scale)
                .then(&Affine::translate(Point::new(
                    -shape.bounds.min.x * scale,
                    0.0,
                )))
                .then(&Affine::rotate(-word_angle))
                .then(&Affine::translate(Point::new(x, line_y)));
            let mut b = transformed_bounds(&shape, &placement);
            let area = Rect {
                min: Point::new(left, top),
                max: Point::new(right, bottom),
            };
            if !area.contains(b.min, 1e-9) || !area.contains(b.max, 1e-9) {
                // Near an edge, a slanted word may poke out: write it level and pull it in.
                let dx = (right - b.max.x).min(0.0);
                placement = Affine::scale(scale, scale)
                    .then(&Affine::translate(Point::new(
                        -shape.bounds.min.x * scale,
                        0.0,
                    )))
                    .then(&Affine::translate(Point::new(x + dx, baseline)));
                b = transformed_bounds(&shape, &placement);
                if b.min.y < top {
                    // Taller than the room above the first baseline: lower the line.
                    baseline += top - b.min.y + 0.1 * size;
                    queue.push_front(word);
                    continue;
                }
                if b.max.y > bottom {
                    if page.is_empty() {
                        return Err(Error::Invalid(format!(
                            "a word does not fit between the top and bottom margins at {size} mm (try a smaller --size or margins)"
                        )));
                    }
                    page.end_line();
                    pages.push(
                        std::mem::replace(&mut page, PageBuilder::new(opts.paper, text, style))
                            .finish(),
                    );
                    baseline = top + ascent;
                    x = left + drift;
                    line_has_words = false;
                    queue.push_front(word);
                    continue;
                }
                if !area.contains(b.min, 1e-9) || !area.contains(b.max, 1e-9) {
                    if line_has_words {
                        queue.push_front(word);
                        x = right + 1.0;
                        continue;
                    }
                    return Err(Error::Invalid(format!(
                        "cannot fit a word inside the margins at {size} mm (try a smaller --size or margins)"
                    )));
                }
            }
            let indices: Vec<usize> = letters.iter().map(|(_, i)| *i).collect();
            let word_text: String = letters.iter().map(|(l, _)| l.ch).collect();
            page.add_word(&shape, &placement, &indices, &word_text);
            line_has_words = true;
            let space = word_space
                .as_ref()
                .map_or(space_mean, |d| d.sample(rng))
                .max(space_floor)
                * scale;
            x = b.max.x.max(x + width) + space;
        }
        page.end_line();
        baseline += line_step;
        drift = (drift + MARGIN_DRIFT_MM * unit.as_ref().map_or(0.0, |d| d.sample(rng)))
            .clamp(0.0, MARGIN_DRIFT_MAX_MM);
        if baseline + descent > bottom {
            pages.push(page.finish());
            page = PageBuilder::new(opts.paper, text, style);
            baseline = top + ascent;
        }
    }
    if !page.is_empty() || pages.is_empty() {
        pages.push(page.finish());
    }
    Ok(pages)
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

/// Accumulates one page of ink.
struct PageBuilder {
    ink: Ink,
    line_words: Vec<usize>,
}

impl PageBuilder {
    fn new(paper: Page, text: &str, style: &Style) -> PageBuilder {
        let ink = Ink {
            writer: Some(style.writer.clone()),
            source: Some(format!("autopen synthesis, style \"{}\"", style.name)),
            license: style.sources.first().map(|s| s.license.clone()),
            page: Some(paper),
            text: Some(text.to_string()),
            ..Ink::default()
        };
        PageBuilder {
            ink,
            line_words: Vec::new(),
        }
    }

    fn is_empty(&self) -> bool {
        self.ink.strokes.is_empty()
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

    fn finish(mut self) -> Ink {
        self.end_line();
        self.ink
    }
}
