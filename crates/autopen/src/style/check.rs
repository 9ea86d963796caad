//! The invariants synthesis relies on, checked when a style is loaded.
//!
//! Synthesis indexes a variant's `reference`, `mean`, `modes` and `variances` by the
//! control-point counts, divides by layout statistics and draws from distributions whose
//! parameters come from the file. A style file edited by hand, truncated or produced by
//! another program must fail to load with the field that is wrong, never panic or write
//! NaN ink later. [`check`] returns the first violation as `where: what`.

use super::joins::{Cursive, JoinSample, ZONES};
use super::layout::{Bearings, Layout, Stat};
use super::model::Variant;
use super::{CharModel, Style};
use crate::error::show_number as num;
use crate::geom::Point;

/// Most control points of one component (training uses at most 48).
const MAX_CTRL: usize = 1024;
/// Most control points of one variant, over all its components.
const MAX_CTRL_TOTAL: usize = 4096;
/// Most principal modes of one variant (training keeps at most 16, plus lent ones).
const MAX_MODES: usize = 256;
/// Largest magnitude of a shape number, in x-heights: shapes span a few x-heights.
const MAX_SHAPE: f64 = 1e4;

/// A violation: where it is and what is wrong.
type Check = Result<(), String>;

/// Check every invariant of a parsed style; `Err("character 'a', variant 2: ...")`.
pub fn check(style: &Style) -> Check {
    for (key, model) in &style.chars {
        check_char(key, model).map_err(|m| format!("character {key:?}{m}"))?;
    }
    check_joins(style)?;
    check_cursive(&style.cursive).map_err(|m| format!("cursive: {m}"))?;
    check_layout(&style.layout).map_err(|m| format!("layout: {m}"))
}

/// One character's model: a single-character key, at least one variant, each sound.
fn check_char(key: &str, model: &CharModel) -> Check {
    if key.chars().count() != 1 {
        return Err(": the key is not one character".into());
    }
    if model.variants.is_empty() {
        return Err(": no variants (a modelled character has at least one)".into());
    }
    for (i, v) in model.variants.iter().enumerate() {
        check_variant(v).map_err(|m| format!(", variant {i}: {m}"))?;
    }
    if let Some(b) = &model.borrowed {
        for (name, x) in [("width", b.width), ("height", b.height), ("depth", b.depth)] {
            positive(x).map_err(|m| format!(": borrowed.{name} {m}"))?;
        }
        finite(b.slant_deg).map_err(|m| format!(": borrowed.slant_deg {m}"))?;
    }
    Ok(())
}

/// A variant's dimensions against its control-point counts, and its numbers.
fn check_variant(v: &Variant) -> Check {
    let n = check_ctrl_counts(&v.ctrl_counts)?;
    if v.delayed.len() != v.ctrl_counts.len() {
        return Err(format!(
            "delayed has {} entries, ctrl_counts {} components",
            v.delayed.len(),
            v.ctrl_counts.len()
        ));
    }
    if v.reference.len() != n {
        return Err(format!(
            "reference has {} points, ctrl_counts say {n}",
            v.reference.len()
        ));
    }
    if v.mean.len() != 2 * n {
        return Err(format!(
            "mean has {} points, ctrl_counts say {n}",
            v.mean.len() as f64 / 2.0
        ));
    }
    check_modes(v, n)?;
    shape_points(&v.reference).map_err(|m| format!("reference {m}"))?;
    shape_numbers(&v.mean).map_err(|m| format!("mean {m}"))?;
    for (name, x) in [
        ("explained", v.explained),
        ("fit_rms", v.fit_rms),
        ("padding", v.padding),
    ] {
        bounded(x).map_err(|m| format!("{name} {m}"))?;
    }
    Ok(())
}

/// Control-point counts: at least one component, each of 1 to [`MAX_CTRL`] points.
/// Returns the total.
fn check_ctrl_counts(counts: &[usize]) -> Result<usize, String> {
    if counts.is_empty() {
        return Err("ctrl_counts is empty (a variant has at least one component)".into());
    }
    if let Some((c, &k)) = counts
        .iter()
        .enumerate()
        .find(|(_, k)| **k == 0 || **k > MAX_CTRL)
    {
        return Err(format!(
            "ctrl_counts[{c}] is {k} (a component has 1 to {MAX_CTRL} control points)"
        ));
    }
    let total: usize = counts.iter().sum();
    if total > MAX_CTRL_TOTAL {
        return Err(format!(
            "ctrl_counts add up to {total} control points (at most {MAX_CTRL_TOTAL})"
        ));
    }
    Ok(total)
}

/// Modes of `2 n` numbers, one finite non-negative variance per mode, instance coordinates
/// of one number per mode, lent modes among the modes.
fn check_modes(v: &Variant, n: usize) -> Check {
    if v.modes.len() > MAX_MODES {
        return Err(format!("{} modes (at most {MAX_MODES})", v.modes.len()));
    }
    for (k, m) in v.modes.iter().enumerate() {
        if m.len() != 2 * n {
            return Err(format!(
                "modes[{k}] has {} numbers, ctrl_counts say {}",
                m.len(),
                2 * n
            ));
        }
        shape_numbers(m).map_err(|e| format!("modes[{k}] {e}"))?;
    }
    if v.variances.len() != v.modes.len() {
        return Err(format!(
            "variances has {} entries for {} modes",
            v.variances.len(),
            v.modes.len()
        ));
    }
    if let Some((k, x)) = v
        .variances
        .iter()
        .enumerate()
        .find(|(_, x)| !(x.is_finite() && **x >= 0.0 && **x <= MAX_SHAPE))
    {
        return Err(format!(
            "variances[{k}] is {} (a variance is a finite number from 0 to {MAX_SHAPE})",
            num(*x)
        ));
    }
    for (k, c) in v.coords.iter().enumerate() {
        if c.len() != v.modes.len() {
            return Err(format!(
                "coords[{k}] has {} numbers for {} modes",
                c.len(),
                v.modes.len()
            ));
        }
        shape_numbers(c).map_err(|e| format!("coords[{k}] {e}"))?;
    }
    if v.lent_modes > v.modes.len() {
        return Err(format!(
            "lent_modes is {} but there are {} modes",
            v.lent_modes,
            v.modes.len()
        ));
    }
    Ok(())
}

/// Joins: a two-character key, a non-empty finite path, variants the characters have.
fn check_joins(style: &Style) -> Check {
    for (key, samples) in &style.joins {
        let chars: Vec<char> = key.chars().collect();
        let [a, b] = chars[..] else {
            return Err(format!("join {key:?}: the key is not two characters"));
        };
        for (i, s) in samples.iter().enumerate() {
            check_join(style, a, b, s).map_err(|m| format!("join {key:?}, sample {i}: {m}"))?;
        }
    }
    Ok(())
}

/// One join sample of the pair `a b`.
fn check_join(style: &Style, a: char, b: char, s: &JoinSample) -> Check {
    if s.path.is_empty() {
        return Err("path is empty".into());
    }
    shape_points(&s.path).map_err(|m| format!("path {m}"))?;
    shape_numbers(&s.beta).map_err(|m| format!("beta {m}"))?;
    if let Some(m) = style.char_model(a)
        && s.variant >= m.variants.len()
    {
        return Err(format!(
            "variant {} of {a:?}, which has {}",
            s.variant,
            m.variants.len()
        ));
    }
    if let (Some(m), Some(k)) = (style.char_model(b), s.next_variant)
        && k >= m.variants.len()
    {
        return Err(format!(
            "next_variant {k} of {b:?}, which has {}",
            m.variants.len()
        ));
    }
    Ok(())
}

/// Groups 1…6, the group table empty or 6 × 6, joined counts within what was seen.
fn check_cursive(c: &Cursive) -> Check {
    for (name, groups) in [
        ("start_group", &c.start_group),
        ("finish_group", &c.finish_group),
    ] {
        if let Some((k, g)) = groups.iter().find(|(_, g)| !(1..=ZONES as u8).contains(g)) {
            return Err(format!("{name} of {k:?} is {g} (groups are 1 to {ZONES})"));
        }
    }
    if !(c.groups.is_empty() || c.groups.len() == ZONES * ZONES) {
        return Err(format!(
            "groups has {} entries (expected {})",
            c.groups.len(),
            ZONES * ZONES
        ));
    }
    let counts = c
        .pairs
        .iter()
        .map(|(k, p)| (format!("pairs {k:?}"), p))
        .chain(
            c.groups
                .iter()
                .enumerate()
                .map(|(i, p)| (format!("groups[{i}]"), p)),
        )
        .chain(std::iter::once(("overall".to_string(), &c.overall)));
    for (name, p) in counts {
        if p.joined > p.seen {
            return Err(format!(
                "{name}: joined {} times of {} seen (a probability above 1)",
                p.joined, p.seen
            ));
        }
    }
    Ok(())
}

/// Sizes positive where synthesis scales or divides by them, every statistic finite.
fn check_layout(l: &Layout) -> Check {
    positive(l.line_spacing.mean).map_err(|m| format!("line_spacing.mean {m}"))?;
    for (name, x) in [
        ("x_height_mm", l.x_height_mm),
        ("isolated_x_height_mm", l.isolated_x_height_mm),
        ("ascender", l.ascender),
        ("descender", l.descender),
        ("capital", l.capital),
        ("size_variation", l.size_variation),
    ] {
        non_negative(x).map_err(|m| format!("{name} {m}"))?;
    }
    for (name, x) in [
        ("slant_deg", l.slant_deg),
        ("gap_compensation.after", l.gap_compensation.after),
        ("gap_compensation.before", l.gap_compensation.before),
    ] {
        bounded(x).map_err(|m| format!("{name} {m}"))?;
    }
    if l.slant_deg.abs() >= 80.0 {
        return Err(format!(
            "slant_deg {} is not a slant (|slant| < 80°)",
            num(l.slant_deg)
        ));
    }
    for (name, s) in [
        ("letter_gap", &l.letter_gap),
        ("join_gap", &l.join_gap),
        ("word_space", &l.word_space),
        ("word_slope_deg", &l.word_slope_deg),
        ("line_angle_deg", &l.line_angle_deg),
        ("line_spacing", &l.line_spacing),
    ] {
        check_stat(s).map_err(|m| format!("{name}.{m}"))?;
    }
    for (name, b) in [
        ("bearings", &l.bearings),
        ("join_bearings", &l.join_bearings),
    ] {
        check_bearings(b).map_err(|m| format!("{name}.{m}"))?;
    }
    Ok(())
}

/// A mean and a non-negative deviation, both finite.
fn check_stat(s: &Stat) -> Check {
    bounded(s.mean).map_err(|m| format!("mean {m}"))?;
    non_negative(s.sd).map_err(|m| format!("sd {m}"))
}

/// Finite per-letter corrections.
fn check_bearings(b: &Bearings) -> Check {
    for (side, map) in [("right", &b.right), ("left", &b.left)] {
        for (k, x) in map {
            bounded(*x).map_err(|m| format!("{side} {k:?} {m}"))?;
        }
    }
    Ok(())
}

/// Every number of a shape finite and within [`MAX_SHAPE`].
fn shape_numbers(xs: &[f64]) -> Check {
    match xs.iter().enumerate().find(|(_, x)| bounded(**x).is_err()) {
        Some((i, x)) => Err(format!(
            "[{i}] is {} (not a finite number within ±{MAX_SHAPE})",
            num(*x)
        )),
        None => Ok(()),
    }
}

/// Every point of a shape finite and within [`MAX_SHAPE`].
fn shape_points(ps: &[Point]) -> Check {
    match ps
        .iter()
        .enumerate()
        .find(|(_, p)| bounded(p.x).is_err() || bounded(p.y).is_err())
    {
        Some((i, p)) => Err(format!(
            "[{i}] is ({}, {}) (not finite numbers within ±{MAX_SHAPE})",
            num(p.x),
            num(p.y)
        )),
        None => Ok(()),
    }
}

/// A finite number of sensible size.
fn bounded(x: f64) -> Check {
    if x.is_finite() && x.abs() <= MAX_SHAPE {
        Ok(())
    } else {
        Err(format!(
            "is {} (not a finite number within ±{MAX_SHAPE})",
            num(x)
        ))
    }
}

/// A finite number (any size: angles are checked for range where they are used).
fn finite(x: f64) -> Check {
    bounded(x)
}

/// A finite number above zero.
fn positive(x: f64) -> Check {
    bounded(x)?;
    if x > 0.0 {
        Ok(())
    } else {
        Err(format!("is {} (must be above 0)", num(x)))
    }
}

/// A finite number of at least zero.
fn non_negative(x: f64) -> Check {
    bounded(x)?;
    if x >= 0.0 {
        Ok(())
    } else {
        Err(format!("is {} (must not be negative)", num(x)))
    }
}
