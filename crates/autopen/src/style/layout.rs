//! The writer's layout statistics: sizes, spacing, slopes (Chen et al. 2015, §4.6).
//! Everything is measured in x-heights (style units) except the sizes in millimetres. Word
//! spaces and line angles come from the samples' lines of several words ([`super::lines`]);
//! what the samples cannot show (kai words are written one per box, so they have no lines;
//! no sample shows how the writer spaces lines on unruled paper) is a documented default,
//! marked as such by a zero count.

use super::letters::{Vertical, vertical};
use super::model::{VariantKey, variant_key};
use super::samples::{Instance, Samples, median_of};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A mean and a standard deviation, with the number of observations (0 = a default).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stat {
    /// Mean.
    pub mean: f64,
    /// Standard deviation.
    pub sd: f64,
    /// How many observations it came from; 0 means the value is a default.
    pub n: usize,
}

impl Stat {
    /// A default value (no observations).
    pub const fn default_value(mean: f64, sd: f64) -> Stat {
        Stat { mean, sd, n: 0 }
    }

    /// A robust centre and spread of observations: the median and the scaled median
    /// absolute deviation (1.4826 · MAD, the standard deviation of normal data), so that a
    /// few badly cut words do not move them; `fallback` when there are fewer than `min`.
    pub fn robust(values: &[f64], min: usize, fallback: Stat) -> Stat {
        if values.len() < min.max(1) {
            return fallback;
        }
        let mid = median_of(values.to_vec());
        let mad = median_of(values.iter().map(|v| (v - mid).abs()).collect());
        Stat {
            mean: mid,
            sd: 1.4826 * mad,
            n: values.len(),
        }
    }

    /// The statistic held to what real writers do: its centre within `centre`, its spread
    /// at most `max_sd`; and whether either had to be moved.
    pub fn bounded(self, centre: (f64, f64), max_sd: f64) -> (Stat, bool) {
        let mean = self.mean.clamp(centre.0, centre.1);
        let sd = self.sd.min(max_sd);
        let moved = mean != self.mean || sd != self.sd;
        (Stat { mean, sd, ..self }, moved)
    }

    /// Mean and deviation of observations, or `fallback` when there are fewer than `min`.
    pub fn of(values: &[f64], min: usize, fallback: Stat) -> Stat {
        if values.len() < min.max(1) {
            return fallback;
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = if values.len() > 1 {
            values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)
        } else {
            0.0
        };
        Stat {
            mean,
            sd: var.sqrt(),
            n: values.len(),
        }
    }
}

/// How the writer lays out text.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Layout {
    /// x-height inside words, mm (as recorded; tablets' units may be unreliable).
    pub x_height_mm: f64,
    /// x-height of isolated characters, mm.
    pub isolated_x_height_mm: f64,
    /// Height of ascenders (b d h k l) above the baseline, in x-heights.
    pub ascender: f64,
    /// Depth of descenders (g j p q y) below the baseline, in x-heights.
    pub descender: f64,
    /// Height of capitals, in x-heights.
    pub capital: f64,
    /// Gap between the boxes of unjoined neighbours in a word, x-heights.
    pub letter_gap: Stat,
    /// How the gap depends on the letters on either side of it.
    #[serde(default)]
    pub bearings: Bearings,
    /// How the gap gives way to letters wider than usual.
    #[serde(default)]
    pub gap_compensation: GapCompensation,
    /// Gap between the boxes of joined neighbours in a word, x-heights (mostly negative: a
    /// joined letter's box overlaps its neighbour's); no observations when the writer never
    /// joins, or in styles trained before it was measured.
    #[serde(default = "no_join_gap")]
    pub join_gap: Stat,
    /// How the joined gap depends on the letters on either side of it.
    #[serde(default)]
    pub join_bearings: Bearings,
    /// Space between words, x-heights (between the boxes of the words' ink).
    pub word_space: Stat,
    /// Baseline slope of words, degrees (positive rises to the right): against their line
    /// where its angle was measured, else against the page (a word written alone in its box:
    /// against the box).
    pub word_slope_deg: Stat,
    /// Word-to-word variation of x-height, as a fraction of the x-height.
    pub size_variation: f64,
    /// Angle of lines to the horizontal, degrees.
    pub line_angle_deg: Stat,
    /// Distance between baselines of consecutive lines, x-heights.
    pub line_spacing: Stat,
    /// Slant of ascender strokes from the vertical, degrees (positive leans right).
    pub slant_deg: f64,
    /// For each statistic (by its field name), whether it was learned from the samples,
    /// is a default, or was learned and bounded to what real writers do. Empty in styles
    /// trained before it was kept: see [`Layout::provenance`].
    #[serde(default)]
    pub provenance: BTreeMap<String, Provenance>,
}

/// Where a layout statistic came from, for `style show` and the training summary.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Provenance {
    /// Measured on the writer's samples (robustly: medians and median deviations).
    Learned,
    /// The samples do not show it: a documented default.
    Default,
    /// Measured, but outside what real writers do (badly cut words): held to the bound.
    Bounded,
}

impl Provenance {
    /// The word `style show` prints.
    pub fn word(self) -> &'static str {
        match self {
            Provenance::Learned => "learned",
            Provenance::Default => "default",
            Provenance::Bounded => "bounded",
        }
    }
}

/// The statistics whose provenance is kept, by field name.
pub const PROVENANCE_FIELDS: [&str; 9] = [
    "ascender",
    "descender",
    "capital",
    "letter_gap",
    "word_space",
    "word_slope_deg",
    "size_variation",
    "line_angle_deg",
    "line_spacing",
];

impl Layout {
    /// Where a statistic came from: as recorded, or for a style that recorded none, learned
    /// when it has observations and a default when not (sizes: learned).
    pub fn provenance(&self, field: &str) -> Provenance {
        if let Some(p) = self.provenance.get(field) {
            return *p;
        }
        let n = match field {
            "letter_gap" => self.letter_gap.n,
            "word_space" => self.word_space.n,
            "word_slope_deg" => self.word_slope_deg.n,
            "line_angle_deg" => self.line_angle_deg.n,
            "line_spacing" => self.line_spacing.n,
            _ => 1,
        };
        if n > 0 {
            Provenance::Learned
        } else {
            Provenance::Default
        }
    }

    /// One line for a summary: every kept statistic with its provenance
    /// (`word_space learned, line_angle_deg default, …`).
    pub fn provenance_line(&self) -> String {
        PROVENANCE_FIELDS
            .iter()
            .map(|f| format!("{f} {}", self.provenance(f).word()))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Per-letter corrections of the gap between unjoined neighbours: the gap after `a` and
/// before `b` is `letter_gap.mean + right[a] + left[b]`. A writer leaves more room after some
/// letters than after others (a t's bar or an r's arm reaches over to its neighbour), and
/// the boxes of letters with overhangs overlap; one mean gap for all pairs spreads that
/// systematic part into noise. On the kai writers' held-out words the two corrections
/// explain 9–30% of the gaps' variance.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Bearings {
    /// Correction of the gap after each letter, x-heights.
    pub right: BTreeMap<String, f64>,
    /// Correction of the gap before each letter, x-heights.
    pub left: BTreeMap<String, f64>,
}

/// How much of a letter's extra width the writer takes back from the gaps beside it: the
/// gap after a letter `w` wider than its character's mean in words is `after · w` smaller,
/// the gap before it `before · w` smaller. Writers keep a rhythm from letter to letter
/// rather than a fixed distance between boxes: on the kai writers' words the gap correlates
/// with the widths of the letters beside it by −0.5 to 0 (jhkim −0.5, ykryu −0.28, ktum 0).
/// Without it a letter sampled a little wide pushes the rest of the word along.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GapCompensation {
    /// Share of the left letter's extra width taken from the gap after it.
    pub after: f64,
    /// Share of the right letter's extra width taken from the gap before it.
    pub before: f64,
}

/// Fewest unjoined pairs to measure a [`GapCompensation`] from.
const MIN_COMPENSATION_PAIRS: usize = 20;
/// Largest share of a letter's extra width either gap may take back.
const MAX_COMPENSATION: f64 = 0.5;

impl GapCompensation {
    /// The least-squares shares (each clamped to `[0, MAX_COMPENSATION]`) that explain the
    /// `residual`s of gaps (after the mean gap and the bearings) by the extra widths of the
    /// letters on either side: `residual ≈ −(after · left + before · right)`, for
    /// `(left, right, residual)` triples. No compensation from fewer than
    /// [`MIN_COMPENSATION_PAIRS`], or from widths that do not vary independently.
    pub fn fit(obs: &[(f64, f64, f64)]) -> GapCompensation {
        if obs.len() < MIN_COMPENSATION_PAIRS {
            return GapCompensation::default();
        }
        let (mut sll, mut slr, mut srr, mut sl, mut sr) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for &(l, r, g) in obs {
            sll += l * l;
            slr += l * r;
            srr += r * r;
            sl -= l * g;
            sr -= r * g;
        }
        let det = sll * srr - slr * slr;
        if det <= 1e-12 * (sll * srr).max(1e-12) {
            return GapCompensation::default();
        }
        let clamp = |x: f64| x.clamp(0.0, MAX_COMPENSATION);
        let (after, before) = ((sl * srr - sr * slr) / det, (sr * sll - sl * slr) / det);
        // A share outside its range is held at the bound and the other fitted again given
        // it: with correlated widths the joint solution's other share is biased otherwise.
        if after != clamp(after) {
            let a = clamp(after);
            return GapCompensation {
                after: a,
                before: clamp((sr - a * slr) / srr),
            };
        }
        if before != clamp(before) {
            let b = clamp(before);
            return GapCompensation {
                after: clamp((sl - b * slr) / sll),
                before: b,
            };
        }
        GapCompensation { after, before }
    }

    /// How much smaller the gap is between a left letter `left` and a right letter `right`
    /// wider than usual (negative extra widths widen it).
    pub fn taken(&self, left: f64, right: f64) -> f64 {
        self.after * left + self.before * right
    }
}

/// Shrinkage of a bearing towards zero, in observations: a letter seen `n` times keeps
/// `n / (n + BEARING_SHRINK)` of its mean residual (3 was best on held-out gaps).
const BEARING_SHRINK: f64 = 3.0;
/// Rounds of alternating least squares of the bearings.
const BEARING_ROUNDS: usize = 20;

impl Bearings {
    /// The gap correction between `a` and `b` (zero for letters never seen in words).
    pub fn between(&self, a: char, b: char) -> f64 {
        let mut buf = [0u8; 4];
        let get = |m: &BTreeMap<String, f64>, c: char, buf: &mut [u8; 4]| {
            m.get(&*c.encode_utf8(buf)).copied().unwrap_or(0.0)
        };
        get(&self.right, a, &mut buf) + get(&self.left, b, &mut buf)
    }

    /// Fit the corrections to observed `(a, b, gap)` triples around the mean gap `mean`, by
    /// alternating shrunken least squares: each letter's right correction is the shrunken
    /// mean residual of the gaps after it, given the left corrections, and vice versa.
    pub fn fit(gaps: &[(char, char, f64)], mean: f64) -> Bearings {
        // One side's corrections given the other's: the shrunken mean residual per letter.
        // `side` picks (this side's letter, the other side's letter) from a pair.
        let solve = |side: fn(char, char) -> (char, char), other: &BTreeMap<char, f64>| {
            let mut acc: BTreeMap<char, (f64, f64)> = BTreeMap::new();
            for &(a, b, g) in gaps {
                let (this, that) = side(a, b);
                let e = acc.entry(this).or_default();
                e.0 += g - mean - other.get(&that).copied().unwrap_or(0.0);
                e.1 += 1.0;
            }
            acc.into_iter()
                .map(|(c, (sum, n))| (c, sum / (n + BEARING_SHRINK)))
                .collect::<BTreeMap<char, f64>>()
        };
        let mut right = BTreeMap::new();
        let mut left = BTreeMap::new();
        for _ in 0..BEARING_ROUNDS {
            right = solve(|a, b| (a, b), &left);
            left = solve(|a, b| (b, a), &right);
        }
        let named =
            |m: BTreeMap<char, f64>| m.into_iter().map(|(c, v)| (c.to_string(), v)).collect();
        Bearings {
            right: named(right),
            left: named(left),
        }
    }
}

/// The join gap of a style that has none measured.
fn no_join_gap() -> Stat {
    JOIN_GAP_DEFAULT
}

/// Fewest spaces between words to measure the writer's word space from.
const MIN_WORD_SPACES: usize = 5;
/// Fewest lines to measure the writer's line angle (its mean and deviation) from.
const MIN_LINES: usize = 3;
/// What real writers do, x-heights or degrees: words lean on their line by a few degrees,
/// lines keep within two degrees of the ruling, a word space is half an x-height to two
/// and a half, a letter gap under one. A measure outside these came from badly cut words.
const SLOPE_BOUNDS: ((f64, f64), f64) = ((-3.0, 3.0), 3.0);
const LINE_ANGLE_BOUNDS: ((f64, f64), f64) = ((-2.0, 2.0), 1.0);
const WORD_SPACE_BOUNDS: ((f64, f64), f64) = ((0.5, 2.5), 0.6);
const LETTER_GAP_BOUNDS: ((f64, f64), f64) = ((-0.3, 0.8), 0.4);
const ASCENDER_BOUNDS: (f64, f64) = (1.3, 3.2);
const DESCENDER_BOUNDS: (f64, f64) = (0.4, 1.8);
const CAPITAL_BOUNDS: (f64, f64) = (1.2, 3.2);
const MAX_SIZE_VARIATION: f64 = 0.2;
/// Defaults for what the samples do not show.
const WORD_SPACE_DEFAULT: Stat = Stat::default_value(1.1, 0.2);
const LETTER_GAP_DEFAULT: Stat = Stat::default_value(0.25, 0.12);
/// No joined gap measured: joined letters are placed by their joining stroke alone.
const JOIN_GAP_DEFAULT: Stat = Stat::default_value(0.0, 0.0);
const SLOPE_DEFAULT: Stat = Stat::default_value(0.0, 1.5);
const LINE_ANGLE_DEFAULT: Stat = Stat::default_value(0.0, 0.6);
const LINE_SPACING_DEFAULT: Stat = Stat::default_value(3.4, 0.1);

/// Measure the layout statistics from the samples.
pub fn measure(samples: &Samples) -> Layout {
    let insts = &samples.instances;
    let (ascender, descender, capital) = extents(samples);
    let mut provenance = BTreeMap::new();
    let (letter_gap, bearings) = gap_stats(samples, false, LETTER_GAP_DEFAULT);
    let letter_gap = keep(&mut provenance, "letter_gap", letter_gap, LETTER_GAP_BOUNDS);
    let gap_compensation = compensation(samples, letter_gap.mean, &bearings);
    let (join_gap, join_bearings) = gap_stats(samples, true, JOIN_GAP_DEFAULT);
    let slant_deg = slant(insts);
    let lines = super::lines::measure(samples, slant_deg);
    // A word in a measured line leans against its line, as the page draws it; a word
    // written alone in its box against the box.
    let slopes: Vec<f64> = samples
        .words
        .iter()
        .zip(&lines.line_angle_of_word)
        .map(|(w, line)| w.slope.to_degrees() - line.unwrap_or(0.0))
        .collect();
    let size_variation = size_variation(samples, &mut provenance);
    let p = &mut provenance;
    let ascender = bounded_size(p, "ascender", ascender, 2.0, ASCENDER_BOUNDS);
    let descender = bounded_size(p, "descender", descender, 0.7, DESCENDER_BOUNDS);
    let capital = bounded_size(p, "capital", capital, 1.8, CAPITAL_BOUNDS);
    let word_space = Stat::robust(&lines.word_spaces, MIN_WORD_SPACES, WORD_SPACE_DEFAULT);
    let word_space = keep(p, "word_space", word_space, WORD_SPACE_BOUNDS);
    let word_slope_deg = Stat::robust(&slopes, 5, SLOPE_DEFAULT);
    let word_slope_deg = keep(p, "word_slope_deg", word_slope_deg, SLOPE_BOUNDS);
    let line_angle_deg = Stat::robust(&lines.line_angles, MIN_LINES, LINE_ANGLE_DEFAULT);
    let line_angle_deg = keep(p, "line_angle_deg", line_angle_deg, LINE_ANGLE_BOUNDS);
    note(p, "line_spacing", false, false);
    Layout {
        x_height_mm: samples.word_x_height_mm,
        isolated_x_height_mm: samples.isolated_x_height_mm,
        ascender,
        descender,
        capital,
        letter_gap,
        bearings,
        gap_compensation,
        join_gap,
        join_bearings,
        word_space,
        word_slope_deg,
        size_variation,
        line_angle_deg,
        line_spacing: LINE_SPACING_DEFAULT,
        slant_deg,
        provenance,
    }
}

/// The median ascender, descender and capital heights of the instances, in x-heights (0
/// where the writer wrote no such letter).
fn extents(samples: &Samples) -> (f64, f64, f64) {
    let insts = &samples.instances;
    let heights = |pred: &dyn Fn(char) -> bool, top: bool| -> f64 {
        median_of(
            insts
                .iter()
                .filter(|i| pred(i.ch))
                .map(|i| {
                    let b = i.bounds();
                    if top { -b.min.y } else { b.max.y }
                })
                .collect(),
        )
    };
    (
        heights(&|c| matches!(c, 'b' | 'd' | 'h' | 'k' | 'l'), true),
        heights(&|c| vertical(c) == Vertical::Descender, false),
        heights(&|c| c.is_ascii_uppercase(), true),
    )
}

/// The gaps between the boxes of neighbours in words, of unjoined or of joined pairs.
fn pair_gaps(samples: &Samples, joined: bool) -> Vec<(char, char, f64)> {
    let insts = &samples.instances;
    samples
        .words
        .iter()
        .flat_map(|w| {
            w.gaps.iter().enumerate().filter_map(move |(k, g)| {
                if *w.joined.get(k)? != joined {
                    return None;
                }
                let ch = |i: usize| Some(insts.get((*w.letters.get(i)?)?)?.ch);
                Some((ch(k)?, ch(k + 1)?, (*g)?))
            })
        })
        .collect()
}

/// The robust gap statistic of unjoined or joined pairs, and the per-letter bearings
/// fitted around it.
fn gap_stats(samples: &Samples, joined: bool, fallback: Stat) -> (Stat, Bearings) {
    let pairs = pair_gaps(samples, joined);
    let gaps: Vec<f64> = pairs.iter().map(|g| g.2).collect();
    let stat = Stat::robust(&gaps, 5, fallback);
    let bearings = if stat.n > 0 {
        Bearings::fit(&pairs, stat.mean)
    } else {
        Bearings::default()
    };
    (stat, bearings)
}

/// How much the writer's words vary in size (relative sd of their x-heights), bounded.
fn size_variation(samples: &Samples, provenance: &mut BTreeMap<String, Provenance>) -> f64 {
    let xh: Vec<f64> = samples.words.iter().map(|w| w.x_height_mm).collect();
    let xh_stat = Stat::robust(&xh, 2, Stat::default_value(0.0, 0.0));
    if xh_stat.n > 0 && xh_stat.mean > 0.0 {
        let v = xh_stat.sd / xh_stat.mean;
        let bounded = v.min(MAX_SIZE_VARIATION);
        note(provenance, "size_variation", true, bounded != v);
        bounded
    } else {
        note(provenance, "size_variation", false, false);
        0.08
    }
}

/// A measured height within what real writers do, or `default` when unmeasured (0).
fn bounded_size(
    provenance: &mut BTreeMap<String, Provenance>,
    field: &str,
    v: f64,
    default: f64,
    range: (f64, f64),
) -> f64 {
    if v > 0.0 {
        let b = v.clamp(range.0, range.1);
        note(provenance, field, true, b != v);
        b
    } else {
        note(provenance, field, false, false);
        default
    }
}

/// Record where a statistic came from: learned (bounded or not) or a default.
fn note(p: &mut BTreeMap<String, Provenance>, field: &str, learned: bool, bounded: bool) {
    let v = match (learned, bounded) {
        (false, _) => Provenance::Default,
        (true, false) => Provenance::Learned,
        (true, true) => Provenance::Bounded,
    };
    p.insert(field.to_string(), v);
}

/// A measured statistic held to its bounds (a default is kept as it is), its provenance
/// recorded.
fn keep(
    p: &mut BTreeMap<String, Provenance>,
    field: &str,
    stat: Stat,
    (centre, max_sd): ((f64, f64), f64),
) -> Stat {
    if stat.n == 0 {
        note(p, field, false, false);
        return stat;
    }
    let (b, moved) = stat.bounded(centre, max_sd);
    note(p, field, true, moved);
    b
}

/// The writer's [`GapCompensation`]: every unjoined pair of letters in words, its gap's
/// residual from `mean` and the `bearings`, and the letters' widths less the mean width of
/// the letters of their variant (as synthesis measures a sampled letter against its
/// variant's mean shape).
fn compensation(samples: &Samples, mean: f64, bearings: &Bearings) -> GapCompensation {
    let insts = &samples.instances;
    let mut widths: BTreeMap<(char, VariantKey), (f64, usize)> = BTreeMap::new();
    for w in &samples.words {
        for i in w.letters.iter().flatten() {
            if let Some(inst) = insts.get(*i) {
                let e = widths.entry((inst.ch, variant_key(inst))).or_default();
                e.0 += inst.bounds().width();
                e.1 += 1;
            }
        }
    }
    let extra = |i: &Instance| {
        let (sum, n) = widths
            .get(&(i.ch, variant_key(i)))
            .copied()
            .unwrap_or((0.0, 0));
        i.bounds().width() - sum / n.max(1) as f64
    };
    let mut obs = Vec::new();
    for w in &samples.words {
        for (k, g) in w.gaps.iter().enumerate() {
            let letter = |i: usize| insts.get((*w.letters.get(i)?)?);
            let (Some(g), Some(false), Some(a), Some(b)) =
                (g, w.joined.get(k).copied(), letter(k), letter(k + 1))
            else {
                continue;
            };
            obs.push((extra(a), extra(b), g - mean - bearings.between(a.ch, b.ch)));
        }
    }
    GapCompensation::fit(&obs)
}

/// Median slant of the ascender parts of b d h k l t: for the points above the x-height line,
/// the least-squares line `x = a + s·y`; slant = atan(−s) (y points down).
pub fn slant(insts: &[Instance]) -> f64 {
    let mut angles = Vec::new();
    for i in insts
        .iter()
        .filter(|i| matches!(i.ch, 'b' | 'd' | 'h' | 'k' | 'l' | 't'))
    {
        let pts: Vec<_> = i
            .components
            .iter()
            .flatten()
            .filter(|p| p.y < -1.1)
            .collect();
        if pts.len() < 4 {
            continue;
        }
        let n = pts.len() as f64;
        let my = pts.iter().map(|p| p.y).sum::<f64>() / n;
        let mx = pts.iter().map(|p| p.x).sum::<f64>() / n;
        let syy: f64 = pts.iter().map(|p| (p.y - my).powi(2)).sum();
        let sxy: f64 = pts.iter().map(|p| (p.y - my) * (p.x - mx)).sum();
        if syy > 1e-9 {
            angles.push((-sxy / syy).atan().to_degrees());
        }
    }
    median_of(angles)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robust_statistics_ignore_badly_cut_words_and_bounds_say_so() {
        // Nine words leaning 1° ± a little, three badly cut ones at 25°.
        let mut slopes: Vec<f64> = (0..9).map(|k| 1.0 + 0.1 * (k as f64 - 4.0)).collect();
        slopes.extend([25.0, 25.0, 25.0]);
        let robust = Stat::robust(&slopes, 5, SLOPE_DEFAULT);
        let plain = Stat::of(&slopes, 5, SLOPE_DEFAULT);
        assert!((robust.mean - 1.1).abs() < 0.15, "{robust:?}");
        assert!(robust.sd < 1.0 && plain.sd > 5.0, "{robust:?} {plain:?}");
        assert_eq!(robust.n, 12);
        // Held to what writers do: a mean slope of 6° is brought to 3° and marked.
        let mut p = BTreeMap::new();
        let steep = Stat {
            mean: 6.0,
            ..robust
        };
        let kept = keep(&mut p, "word_slope_deg", steep, SLOPE_BOUNDS);
        assert_eq!(kept.mean, 3.0);
        assert_eq!(p["word_slope_deg"], Provenance::Bounded);
        keep(&mut p, "word_space", WORD_SPACE_DEFAULT, WORD_SPACE_BOUNDS);
        assert_eq!(p["word_space"], Provenance::Default);
        keep(&mut p, "line_angle_deg", robust, LINE_ANGLE_BOUNDS);
        assert_eq!(p["line_angle_deg"], Provenance::Learned);
        // Too few observations: the default.
        assert_eq!(Stat::robust(&slopes[..3], 5, SLOPE_DEFAULT), SLOPE_DEFAULT);
    }

    #[test]
    fn bearings_recover_letters_that_leave_more_or_less_room() {
        // 'r' leaves 0.2 less room after it, 'o' wants 0.1 more before it; the rest is
        // deterministic scatter of ±0.05 around 0.25.
        let letters = ['a', 'e', 'n', 'o', 'r', 's'];
        let mut gaps = Vec::new();
        for (k, &a) in letters.iter().cycle().take(240).enumerate() {
            let b = letters[(k + k / letters.len()) % letters.len()];
            let truth = 0.25 + if a == 'r' { -0.2 } else { 0.0 } + if b == 'o' { 0.1 } else { 0.0 };
            let noise = ((k * 7919) % 13) as f64 / 120.0 - 0.05;
            gaps.push((a, b, truth + noise));
        }
        let mean = gaps.iter().map(|g| g.2).sum::<f64>() / gaps.len() as f64;
        let fit = Bearings::fit(&gaps, mean);
        let predicted = |a: char, b: char| mean + fit.between(a, b);
        assert!(
            (predicted('r', 'a') - 0.05).abs() < 0.04,
            "{}",
            predicted('r', 'a')
        );
        assert!(
            (predicted('a', 'o') - 0.35).abs() < 0.04,
            "{}",
            predicted('a', 'o')
        );
        assert!(
            (predicted('e', 'n') - 0.25).abs() < 0.04,
            "{}",
            predicted('e', 'n')
        );
        // The fitted corrections predict the gaps better than the mean alone.
        let sse = |f: &dyn Fn(char, char) -> f64| -> f64 {
            gaps.iter().map(|&(a, b, g)| (g - f(a, b)).powi(2)).sum()
        };
        assert!(sse(&|a, b| predicted(a, b)) < 0.2 * sse(&|_, _| mean));
        // Letters never seen get no correction.
        assert_eq!(fit.between('x', 'y'), 0.0);
    }

    #[test]
    fn compensation_recovers_how_much_of_a_wide_letter_the_gaps_take_back() {
        // The gap after a wide letter is 0.3 of its extra width smaller, the gap before it
        // 0.1; deterministic scatter of ±0.02.
        let obs: Vec<(f64, f64, f64)> = (0..60)
            .map(|k| {
                let l = ((k * 37) % 11) as f64 / 25.0 - 0.2;
                let r = ((k * 53) % 7) as f64 / 15.0 - 0.2;
                let noise = ((k * 7919) % 5) as f64 / 100.0 - 0.02;
                (l, r, -(0.3 * l + 0.1 * r) + noise)
            })
            .collect();
        let c = GapCompensation::fit(&obs);
        assert!(
            (c.after - 0.3).abs() < 0.03 && (c.before - 0.1).abs() < 0.03,
            "{c:?}"
        );
        assert!((c.taken(0.2, -0.1) - (0.3 * 0.2 - 0.1 * 0.1)).abs() < 0.01);
        // Gaps that grow with the widths are not compensation: the shares stay at zero;
        // and a handful of pairs measures nothing.
        let growing: Vec<_> = obs.iter().map(|&(l, r, g)| (l, r, -g)).collect();
        assert_eq!(GapCompensation::fit(&growing), GapCompensation::default());
        assert_eq!(GapCompensation::fit(&obs[..10]), GapCompensation::default());
    }
}
