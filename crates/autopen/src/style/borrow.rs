//! Characters a writer never wrote, borrowed from another real writer's hand and fitted to
//! this one (issue 15, item 2).
//!
//! A style trained from the kai writers has no digits; one trained from a character grid
//! may lack an `@`. Such a character is taken from a donor style (a built-in hand) and
//! adapted to the receiving hand by what can be measured of both: the slant, the width of
//! letters both wrote, and the heights of ascenders, capitals (and digits) and descenders
//! relative to the x-height. The map is applied in the upright frame: the donor's slant is
//! taken out, the shape scaled zone by zone (above the x-height line, between baseline and
//! x-height line, below the baseline), then the receiver's slant put in. Modes of
//! variation go through the same map (to first order), and modes a sparse donor variant
//! had borrowed from its own writer's general variation are replaced by the receiver's, so
//! that a borrowed `7` varies as this hand varies.
//!
//! What cannot be measured for a character the writer never wrote (whether they cross a 7
//! or close a 4) stays the donor's.

use super::letters::{Vertical, vertical};
use super::model::Variant;
use super::samples::median_of;
use super::spread;
use super::{CharModel, Source, Style};
use crate::geom::Point;
use serde::{Deserialize, Serialize};

/// How a borrowed character was fitted to the receiving hand, kept with its model so that
/// `autopen style show` can say where it came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Borrowing {
    /// The style it was taken from.
    pub from: String,
    /// Horizontal scale (the receiver's letter widths against the donor's).
    pub width: f64,
    /// Vertical scale of what rises above the x-height line (a capital or digit: of the
    /// whole shape).
    pub height: f64,
    /// Vertical scale of what reaches below the baseline.
    pub depth: f64,
    /// Change of slant, degrees (positive leans further right).
    pub slant_deg: f64,
}

/// What is measured of a hand to fit borrowed characters to it. Heights are in x-heights
/// (tops above the baseline, depths below it); a class the hand has no own characters of is
/// `None`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Proportions {
    /// Slant of ascenders, degrees.
    pub slant_deg: f64,
    /// Height of b d h k l.
    pub ascender: Option<f64>,
    /// Height of capitals.
    pub capital: Option<f64>,
    /// Height of digits.
    pub digit: Option<f64>,
    /// Depth of g j p q y.
    pub descender: Option<f64>,
}

/// Most a measured ratio may scale a borrowed shape, either way: beyond it a ratio says
/// more about a mis-measured hand than about its proportions.
const MAX_RATIO: f64 = 1.5;

/// The mean shape of a character's most frequent variant, sampled (style units).
fn mean_shape(m: &CharModel) -> Option<Vec<Point>> {
    let v = m.variants.iter().max_by_key(|v| v.count)?;
    let pts: Vec<Point> = v
        .splines(&v.mean_control_points())
        .iter()
        .flat_map(|s| s.sample_step(0.05))
        .collect();
    (!pts.is_empty()).then_some(pts)
}

/// The characters of a style that are its writer's own (not borrowed from another hand).
fn own(style: &Style) -> impl Iterator<Item = (char, &CharModel)> {
    style.chars.iter().filter_map(|(k, m)| {
        let c = k.chars().next()?;
        (m.is_own() && !m.variants.is_empty()).then_some((c, m))
    })
}

/// Median of a measure over the style's own characters that pass `pick`.
fn median_over(
    style: &Style,
    pick: impl Fn(char) -> bool,
    f: impl Fn(&[Point]) -> f64,
) -> Option<f64> {
    let v: Vec<f64> = own(style)
        .filter(|(c, _)| pick(*c))
        .filter_map(|(_, m)| mean_shape(m).map(|s| f(&s)))
        .filter(|x| x.is_finite() && *x > 0.0)
        .collect();
    (!v.is_empty()).then(|| median_of(v))
}

/// Measure a hand's proportions from its own characters' mean shapes.
pub fn proportions(style: &Style) -> Proportions {
    let top = |s: &[Point]| -s.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
    let bottom = |s: &[Point]| s.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max);
    Proportions {
        slant_deg: style.layout.slant_deg,
        ascender: median_over(style, |c| matches!(c, 'b' | 'd' | 'h' | 'k' | 'l'), top),
        capital: median_over(
            style,
            |c| c.is_ascii_uppercase() && c != 'J' && c != 'Q',
            top,
        ),
        digit: median_over(style, |c| c.is_ascii_digit(), top),
        descender: median_over(style, |c| matches!(c, 'g' | 'j' | 'p' | 'q' | 'y'), bottom),
    }
}

/// The width of a character as the writer writes it: its most frequent variant's mean
/// shape, with the padding that brings it to the instances' mean width.
fn width_of(m: &CharModel) -> Option<f64> {
    let v = m.variants.iter().max_by_key(|v| v.count)?;
    let w = v.mean_shape_width() + v.padding.max(0.0);
    (w.is_finite() && w > 0.05).then_some(w)
}

/// How much wider the receiver writes than the donor: the median ratio of the widths of
/// the lower-case letters both wrote themselves (1 when they share none).
pub fn width_ratio(receiver: &Style, donor: &Style) -> f64 {
    let ratios: Vec<f64> = own(receiver)
        .filter(|(c, _)| c.is_ascii_lowercase() && !matches!(c, 'i' | 'j' | 'l'))
        .filter_map(|(c, m)| {
            let d = donor.char_model(c).filter(|d| d.borrowed.is_none())?;
            Some(width_of(m)? / width_of(d)?)
        })
        .collect();
    if ratios.len() < 3 {
        return 1.0;
    }
    median_of(ratios).clamp(1.0 / MAX_RATIO, MAX_RATIO)
}

/// A ratio of two measured heights above (or below) a line, 1 when either is missing.
fn ratio(to: Option<f64>, from: Option<f64>, line: f64) -> f64 {
    match (to, from) {
        (Some(t), Some(f)) if f - line > 0.05 && t - line > 0.05 => {
            ((t - line) / (f - line)).clamp(1.0 / MAX_RATIO, MAX_RATIO)
        }
        _ => 1.0,
    }
}

/// How a borrowed shape is scaled vertically.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Zones {
    /// As a whole (capitals, digits, and punctuation that rises to the cap height: quotes,
    /// ! ? ( ) / & @), by the ratio of the two hands' capital (or digit) heights.
    Whole,
    /// Zone by zone: what rises above the x-height line by the ascender ratio, the x-height
    /// zone left alone (a dash, a colon, the body of a b), what reaches below the baseline by
    /// the descender ratio.
    ByZone,
}

/// How far above the x-height line a character of another class must reach to be scaled
/// as a whole (x-heights): a quotation mark or an exclamation mark stands at the cap
/// height, a dash or a colon stays in the x-height zone.
const RISES: f64 = 0.2;

/// The map that fits a character of the donor to the receiver ([`Borrowing`]'s figures):
/// `(width, height, depth, slant change)` and how the height applies, for a character whose
/// donor shape reaches `top` x-heights above the baseline.
pub fn fitting(
    c: char,
    top: f64,
    from: &Proportions,
    to: &Proportions,
    width: f64,
) -> (f64, f64, f64, f64, Zones) {
    let depth = ratio(to.descender, from.descender, 0.0);
    // A digit's height follows the receiver's digits, else its capitals (a digit is about as
    // tall as a capital in most hands); the digit's own proportion to the capital is kept.
    let capital = ratio(to.capital, from.capital, 0.0);
    let (height, zones) = match vertical(c) {
        Vertical::Capital if c.is_ascii_digit() => match (to.digit, from.digit) {
            (Some(_), Some(_)) => (ratio(to.digit, from.digit, 0.0), Zones::Whole),
            _ => (capital, Zones::Whole),
        },
        Vertical::Capital => (capital, Zones::Whole),
        Vertical::Ascender => (ratio(to.ascender, from.ascender, 1.0), Zones::ByZone),
        Vertical::Other if top > 1.0 + RISES => (capital, Zones::Whole),
        _ => (1.0, Zones::ByZone),
    };
    (width, height, depth, to.slant_deg - from.slant_deg, zones)
}

/// The point map of a fitting: out of the donor's slant, scaled, into the receiver's.
struct Fit {
    from_tan: f64,
    to_tan: f64,
    width: f64,
    height: f64,
    depth: f64,
    /// Scale the whole height above the baseline by `height` rather than only what is above
    /// the x-height line.
    uniform: bool,
}

impl Fit {
    fn apply(&self, p: Point) -> Point {
        // Upright: the slant leans the top (negative y) to the right.
        let x = p.x + p.y * self.from_tan;
        let y = if p.y > 0.0 {
            p.y * self.depth
        } else if self.uniform {
            p.y * self.height
        } else if p.y < -1.0 {
            -1.0 + (p.y + 1.0) * self.height
        } else {
            p.y
        };
        Point::new(x * self.width - y * self.to_tan, y)
    }

    /// The map's derivative at `p` applied to the vector `d` (finite differences: the map
    /// is piecewise linear).
    fn apply_vector(&self, p: Point, d: Point) -> Point {
        let h = 1e-4;
        let n = d.norm();
        if n < 1e-12 {
            return Point::ZERO;
        }
        let u = d / n;
        (self.apply(p + u * h) - self.apply(p)) / h * n
    }
}

/// Map a variant through a fit: its mean shape exactly (folded into the reference), its
/// modes by the map's local derivative (renormalized, with variances and instance
/// coordinates rescaled to match). Lent modes are dropped first (the caller lends the
/// receiver's).
fn fit_variant(v: &mut Variant, fit: &Fit) {
    if v.lent_modes > 0 {
        let keep = v.modes.len().saturating_sub(v.lent_modes);
        v.modes.truncate(keep);
        v.variances.truncate(keep);
        for c in &mut v.coords {
            c.truncate(keep);
        }
        v.lent_modes = 0;
    }
    let mean = v.mean_control_points();
    let width_before = v.mean_shape_width();
    for (j, mode) in v.modes.iter_mut().enumerate() {
        let mut mapped = Vec::with_capacity(mode.len());
        for (i, p) in mean.iter().enumerate() {
            let d = fit.apply_vector(*p, Point::new(mode[2 * i], mode[2 * i + 1]));
            mapped.push(d.x);
            mapped.push(d.y);
        }
        let norm = mapped.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm > 1e-12 {
            *mode = mapped.iter().map(|x| x / norm).collect();
            v.variances[j] *= norm * norm;
            for c in &mut v.coords {
                if let Some(a) = c.get_mut(j) {
                    *a *= norm;
                }
            }
        }
    }
    v.reference = mean.iter().map(|&p| fit.apply(p)).collect();
    v.mean = vec![0.0; v.mean.len()];
    let width_after = v.mean_shape_width();
    if width_before > 1e-9 {
        v.padding *= width_after / width_before;
    }
}

/// A donor's character model fitted to the receiving hand, with its [`Borrowing`]
/// recorded. `from`/`to` are the two hands' proportions, `width` the receiver's width
/// ratio ([`width_ratio`]), `spread` the receiver's general variation (lent to sparse
/// variants instead of the donor's).
pub fn adapt(
    c: char,
    model: &CharModel,
    donor_name: &str,
    from: &Proportions,
    to: &Proportions,
    width: f64,
    spread: &spread::AffineSpread,
) -> CharModel {
    let top = mean_shape(model).map_or(1.0, |s| {
        -s.iter().map(|p| p.y).fold(f64::INFINITY, f64::min)
    });
    let (width, height, depth, slant, zones) = fitting(c, top, from, to, width);
    let fit = Fit {
        from_tan: from.slant_deg.to_radians().tan(),
        to_tan: to.slant_deg.to_radians().tan(),
        width,
        height,
        depth,
        uniform: zones == Zones::Whole,
    };
    let mut m = model.clone();
    for v in &mut m.variants {
        fit_variant(v, &fit);
        spread::lend(v, spread);
    }
    // A character already borrowed by the donor keeps naming the hand it came from.
    let from_name = model
        .borrowed
        .as_ref()
        .map_or_else(|| donor_name.to_string(), |b| b.from.clone());
    m.borrowed = Some(Borrowing {
        from: from_name,
        width,
        height,
        depth,
        slant_deg: slant,
    });
    m
}

/// Complete `style` with every character of `chars` it lacks, from the first donor that has
/// it (donors in order of preference; a donor's own character, sampled at least
/// [`spread::MIN_VARIANT_COUNT`] times, wins over one it borrowed or wrote once or twice),
/// fitted to the style's hand; the donors' writers are credited. Returns the characters
/// borrowed.
pub fn complete(style: &mut Style, donors: &[&Style], chars: &[char]) -> Vec<char> {
    let to = proportions(style);
    let spread =
        spread::measure(own(style).flat_map(|(_, m)| &m.variants)).unwrap_or(spread::DEFAULT);
    let fitted: Vec<(Proportions, f64)> = donors
        .iter()
        .map(|d| (proportions(d), width_ratio(style, d)))
        .collect();
    let mut borrowed = Vec::new();
    let mut credit: Vec<(usize, String, String)> = Vec::new();
    for &c in chars {
        if style.has(c) {
            continue;
        }
        let quality = |d: &Style| {
            d.char_model(c).map_or(0, |m| {
                let sampled = m.count() >= spread::MIN_VARIANT_COUNT;
                1 + usize::from(m.borrowed.is_none()) * 2 + usize::from(sampled)
            })
        };
        let Some(k) = (0..donors.len())
            .filter(|&k| quality(donors[k]) > 0)
            .max_by_key(|&k| (quality(donors[k]), std::cmp::Reverse(k)))
        else {
            continue;
        };
        let donor = donors[k];
        let Some(model) = donor.char_model(c) else {
            continue;
        };
        let (from, width) = &fitted[k];
        let m = adapt(c, model, &donor.name, from, &to, *width, &spread);
        let key = c.to_string();
        if let Some(g) = donor.cursive.start_group.get(&key) {
            style.cursive.start_group.insert(key.clone(), *g);
        }
        if let Some(g) = donor.cursive.finish_group.get(&key) {
            style.cursive.finish_group.insert(key.clone(), *g);
        }
        credit.push((k, m.source.clone(), key.clone()));
        style.chars.insert(key, m);
        borrowed.push(c);
    }
    credit_writers(style, donors, &credit);
    // A borrowed mark was scaled by the hands' capitals; it is placed by this hand's lines.
    if borrowed.iter().any(|c| super::punct::FITTED.contains(*c)) {
        super::punct::fit(style);
    }
    borrowed
}

/// Add (or extend) a source entry per donor writer for the characters borrowed from them.
fn credit_writers(style: &mut Style, donors: &[&Style], credit: &[(usize, String, String)]) {
    for (k, writer, ch) in credit {
        if let Some(s) = style
            .sources
            .iter_mut()
            .find(|s| &s.writer == writer && s.dataset.starts_with("borrowed"))
        {
            s.characters.push_str(ch);
            continue;
        }
        let donor = donors[*k];
        let origin = donor.sources.iter().find(|s| &s.writer == writer);
        let dataset = match origin {
            // Borrowed by the donor too: the first hand it was borrowed from says it.
            Some(o) if o.dataset.starts_with("borrowed") => o.dataset.clone(),
            Some(o) => format!("borrowed from the \"{}\" hand: {}", donor.name, o.dataset),
            None => format!("borrowed from the \"{}\" hand", donor.name),
        };
        style.sources.push(Source {
            writer: writer.clone(),
            dataset,
            license: origin.map_or_else(|| "unknown".to_string(), |s| s.license.clone()),
            characters: ch.clone(),
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fit(width: f64, height: f64, depth: f64, from: f64, to: f64, uniform: bool) -> Fit {
        Fit {
            from_tan: from.to_radians().tan(),
            to_tan: to.to_radians().tan(),
            width,
            height,
            depth,
            uniform,
        }
    }

    #[test]
    fn the_fit_scales_zone_by_zone_in_the_upright_frame() {
        // Upright to upright: the x-height zone is left alone, the ascender part and the
        // descender part scale from their lines.
        let f = fit(1.0, 2.0, 0.5, 0.0, 0.0, false);
        assert_eq!(f.apply(Point::new(0.3, -0.5)), Point::new(0.3, -0.5));
        assert!((f.apply(Point::new(0.0, -1.5)).y + 2.0).abs() < 1e-12);
        assert!((f.apply(Point::new(0.0, 0.6)).y - 0.3).abs() < 1e-12);
        // A capital scales as a whole.
        let f = fit(1.0, 1.2, 1.0, 0.0, 0.0, true);
        assert!((f.apply(Point::new(0.0, -0.5)).y + 0.6).abs() < 1e-12);
        // Slant: a point on the donor's slanted stem (20°) lands on the receiver's (0°).
        let t = 20f64.to_radians().tan();
        let f = fit(1.0, 1.0, 1.0, 20.0, 0.0, false);
        let q = f.apply(Point::new(0.1 + 0.8 * t, -0.8));
        assert!((q.x - 0.1).abs() < 1e-12, "{q:?}");
        // Width scales in the upright frame.
        let f = fit(2.0, 1.0, 1.0, 0.0, 10.0, false);
        let q = f.apply(Point::new(0.25, 0.0));
        assert!((q.x - 0.5).abs() < 1e-12);
    }

    #[test]
    fn a_borrowed_character_takes_the_receivers_slant_height_and_width() {
        let print = crate::style::builtin::style().expect("built-in style");
        let donor_digit = print.char_model('7').expect("a 7").clone();
        // A receiver: the same hand, but leaning 15° further, writing 20% wider, with
        // capitals 10% taller.
        let mut to = proportions(&print);
        let from = to;
        to.slant_deg += 15.0;
        to.capital = to.capital.map(|c| c * 1.1);
        to.digit = None;
        let m = adapt(
            '7',
            &donor_digit,
            "donor",
            &from,
            &to,
            1.2,
            &spread::DEFAULT,
        );
        let b = m.borrowed.as_ref().expect("recorded");
        assert_eq!(b.from, "donor");
        assert!((b.width - 1.2).abs() < 1e-12);
        assert!((b.height - 1.1).abs() < 1e-9, "{b:?}");
        assert!((b.slant_deg - 15.0).abs() < 1e-9);
        let before = mean_shape(&donor_digit).expect("shape");
        let after = mean_shape(&m).expect("shape");
        let bb = crate::geom::polyline::bounds(&before);
        let ba = crate::geom::polyline::bounds(&after);
        assert!((ba.min.y / bb.min.y - 1.1).abs() < 0.03, "{bb:?} {ba:?}");
        // Leaning further right: the top moves right relative to the bottom.
        let top_shift = |s: &[Point]| {
            let top = s
                .iter()
                .min_by(|a, b| a.y.total_cmp(&b.y))
                .copied()
                .unwrap_or_default();
            let low = s
                .iter()
                .max_by(|a, b| a.y.total_cmp(&b.y))
                .copied()
                .unwrap_or_default();
            top.x - low.x
        };
        assert!(top_shift(&after) > top_shift(&before) + 0.2);
        // It still varies: modes, variances and coordinates stay consistent.
        for v in &m.variants {
            assert_eq!(v.modes.len(), v.variances.len());
            assert!(v.coords.iter().all(|c| c.len() == v.modes.len()));
            assert!(v.variances.iter().all(|x| x.is_finite() && *x >= 0.0));
        }
    }

    #[test]
    fn completing_a_style_borrows_only_what_it_lacks_and_credits_the_writer() {
        let donor = crate::style::builtin::style().expect("built-in style");
        let mut style = donor.clone();
        style.name = "receiver".into();
        style.chars.remove("7");
        style.chars.remove("@");
        let before = style.chars.len();
        let got = complete(&mut style, &[&donor], &['7', '@', 'a', '\u{263A}']);
        assert_eq!(got, vec!['7', '@']);
        assert_eq!(style.chars.len(), before + 2);
        assert!(style.char_model('a').is_some_and(|m| m.borrowed.is_none()));
        let m = style.char_model('7').expect("borrowed");
        assert_eq!(
            m.borrowed.as_ref().map(|b| b.from.as_str()),
            Some(donor.name.as_str())
        );
        assert!(
            style
                .sources
                .iter()
                .any(|s| s.dataset.starts_with("borrowed") && s.characters.contains('7'))
        );
    }
}
