//! The writer's layout statistics: sizes, spacing, slopes (Chen et al. 2015, §4.6).
//! Everything is measured in x-heights (style units) except the sizes in millimetres; what
//! the samples cannot show (kai words are written one per box, so there are no lines) is a
//! documented default and marked as such.

use super::letters::{Vertical, vertical};
use super::samples::{Instance, Samples, median_of};
use serde::{Deserialize, Serialize};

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
    /// Space between words, x-heights (between the boxes of the last and first letters).
    pub word_space: Stat,
    /// Baseline slope of words, degrees (positive rises to the right).
    pub word_slope_deg: Stat,
    /// Word-to-word variation of x-height, as a fraction of the x-height.
    pub size_variation: f64,
    /// Angle of lines to the horizontal, degrees.
    pub line_angle_deg: Stat,
    /// Distance between baselines of consecutive lines, x-heights.
    pub line_spacing: Stat,
    /// Slant of ascender strokes from the vertical, degrees (positive leans right).
    pub slant_deg: f64,
}

/// Defaults for what samples of isolated words cannot show.
const WORD_SPACE_DEFAULT: Stat = Stat::default_value(1.1, 0.2);
const LETTER_GAP_DEFAULT: Stat = Stat::default_value(0.25, 0.12);
const SLOPE_DEFAULT: Stat = Stat::default_value(0.0, 1.5);
const LINE_ANGLE_DEFAULT: Stat = Stat::default_value(0.0, 0.6);
const LINE_SPACING_DEFAULT: Stat = Stat::default_value(3.4, 0.1);

/// Measure the layout statistics from the samples.
pub fn measure(samples: &Samples) -> Layout {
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
    let ascender = heights(&|c| matches!(c, 'b' | 'd' | 'h' | 'k' | 'l'), true);
    let descender = heights(&|c| vertical(c) == Vertical::Descender, false);
    let capital = heights(&|c| c.is_ascii_uppercase(), true);
    let gaps: Vec<f64> = samples
        .words
        .iter()
        .flat_map(|w| w.gaps.iter().flatten().copied())
        .collect();
    let slopes: Vec<f64> = samples.words.iter().map(|w| w.slope.to_degrees()).collect();
    let xh: Vec<f64> = samples.words.iter().map(|w| w.x_height_mm).collect();
    let xh_mean = xh.iter().sum::<f64>() / xh.len().max(1) as f64;
    let size_variation = if xh.len() > 1 && xh_mean > 0.0 {
        (xh.iter().map(|v| (v - xh_mean).powi(2)).sum::<f64>() / (xh.len() - 1) as f64).sqrt()
            / xh_mean
    } else {
        0.08
    };
    Layout {
        x_height_mm: samples.word_x_height_mm,
        isolated_x_height_mm: samples.isolated_x_height_mm,
        ascender: if ascender > 0.0 { ascender } else { 2.0 },
        descender: if descender > 0.0 { descender } else { 0.7 },
        capital: if capital > 0.0 { capital } else { 1.8 },
        letter_gap: Stat::of(&gaps, 5, LETTER_GAP_DEFAULT),
        word_space: WORD_SPACE_DEFAULT,
        word_slope_deg: Stat::of(&slopes, 5, SLOPE_DEFAULT),
        size_variation,
        line_angle_deg: LINE_ANGLE_DEFAULT,
        line_spacing: LINE_SPACING_DEFAULT,
        slant_deg: slant(insts),
    }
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
