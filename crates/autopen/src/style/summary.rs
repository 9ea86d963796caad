//! The human-readable summary of a style, printed by `autopen train` and `autopen style show`.

use super::Style;
use super::model::Origin;
use std::fmt::Write;

/// How many of the most frequent English letter pairs the summary reports on.
const COMMON_PAIRS: usize = 100;

fn origin_name(o: Origin) -> &'static str {
    match o {
        Origin::Word => "word",
        Origin::Printed => "printed",
        Origin::Cursive => "cursive",
        Origin::Isolated => "isolated",
    }
}

/// Count how many of `set` the style models.
fn coverage(style: &Style, set: impl Iterator<Item = char>) -> (usize, usize) {
    let mut have = 0;
    let mut all = 0;
    for c in set {
        all += 1;
        if style.has(c) {
            have += 1;
        }
    }
    (have, all)
}

/// The summary text.
pub fn summary(style: &Style) -> String {
    let mut s = String::new();
    let t = &style.training;
    let _ = writeln!(s, "style \"{}\" (writer {})", style.name, style.writer);
    for src in &style.sources {
        let _ = writeln!(
            s,
            "  data: {} — {} [{}], characters: {}",
            src.writer, src.dataset, src.license, src.characters
        );
    }
    for (c, m) in &style.chars {
        if !style.sources.iter().any(|src| src.writer == m.source) {
            let _ = writeln!(s, "  data: {c} ← {}", m.source);
        }
    }
    let (lo, lo_all) = coverage(style, 'a'..='z');
    let (up, up_all) = coverage(style, 'A'..='Z');
    let (dg, dg_all) = coverage(style, '0'..='9');
    let _ = writeln!(
        s,
        "characters modelled: {} (a-z {lo}/{lo_all}, A-Z {up}/{up_all}, 0-9 {dg}/{dg_all}, other {})",
        style.chars.len(),
        style
            .chars
            .keys()
            .filter(|c| !c.chars().all(|c| c.is_ascii_alphanumeric()))
            .count()
    );
    let _ = writeln!(
        s,
        "samples: {} ({} isolated, {} in {} words); hand: {:?}",
        t.isolated + t.in_words,
        t.isolated,
        t.in_words,
        t.words,
        t.hand
    );
    if !t.left_out.is_empty() {
        let _ = writeln!(
            s,
            "left out of training: {} samples (`autopen style show --left-out` lists them)",
            t.left_out.len()
        );
    }
    let l = &style.layout;
    let _ = writeln!(
        s,
        "x-height: {:.2} mm in words, {:.2} mm isolated; ascender {:.2}, descender {:.2}, capital {:.2} x-heights; slant {:.1}°",
        l.x_height_mm, l.isolated_x_height_mm, l.ascender, l.descender, l.capital, l.slant_deg
    );
    let default = |n: usize| if n == 0 { " (default)" } else { "" };
    let _ = writeln!(
        s,
        "spacing: letter gap {:.2} ± {:.2}, word space {:.2} ± {:.2}{} x-heights; word slope {:.1}° ± {:.1}°",
        l.letter_gap.mean,
        l.letter_gap.sd,
        l.word_space.mean,
        l.word_space.sd,
        default(l.word_space.n),
        l.word_slope_deg.mean,
        l.word_slope_deg.sd
    );
    let _ = writeln!(
        s,
        "lines: angle {:.1}° ± {:.1}°{}, spacing {:.2} x-heights{}",
        l.line_angle_deg.mean,
        l.line_angle_deg.sd,
        if l.line_angle_deg.n == 0 {
            " (default)".to_string()
        } else {
            format!(" ({} lines)", l.line_angle_deg.n)
        },
        l.line_spacing.mean,
        default(l.line_spacing.n)
    );
    let share = if t.adjacent_pairs > 0 {
        100.0 * t.joined_pairs as f64 / t.adjacent_pairs as f64
    } else {
        0.0
    };
    let _ = writeln!(
        s,
        "joins: {} of {} adjacent letter pairs written joined ({share:.0}%), {} distinct pairs joined, {} with learned trajectories",
        t.joined_pairs,
        t.adjacent_pairs,
        style.cursive.joined_pairs(),
        style.joins.len()
    );
    // The most frequent pairs of the committed corpus table ([`crate::pairs`]).
    let common: Vec<String> = crate::pairs::PairTable::default_table()
        .map(|t| {
            t.ranked()
                .into_iter()
                .take(COMMON_PAIRS)
                .map(|(p, _)| p)
                .collect()
        })
        .unwrap_or_default();
    let seen = common
        .iter()
        .filter(|p| style.cursive.pairs.contains_key(p.as_str()))
        .count();
    let joined = common
        .iter()
        .filter(|p| {
            style
                .cursive
                .pairs
                .get(p.as_str())
                .is_some_and(|c| c.joined > 0)
        })
        .count();
    let _ = writeln!(
        s,
        "pair coverage: {seen} of the {} most common English letter pairs seen in words, {joined} of them joined",
        common.len()
    );
    let _ = writeln!(
        s,
        "per character: variants as origin×samples N=<control points per component> r=<modes>[+<modes lent by the hand's general variation>] (<variance explained>)"
    );
    let borrowed: Vec<&str> = style
        .chars
        .iter()
        .filter(|(_, m)| m.borrowed.is_some())
        .map(|(c, _)| c.as_str())
        .collect();
    if !borrowed.is_empty() {
        let own = style.chars.len() - borrowed.len();
        let _ = writeln!(
            s,
            "borrowed: {} of {} characters were never written by {} and come from other hands, fitted to this one{}: {}",
            borrowed.len(),
            style.chars.len(),
            style.writer,
            if own == 0 {
                " (ALL of them: this style has no characters of its own writer)"
            } else {
                ""
            },
            borrowed.concat()
        );
    }
    let composed: Vec<&str> = style
        .chars
        .iter()
        .filter(|(_, m)| m.composed.is_some())
        .map(|(c, _)| c.as_str())
        .collect();
    if !composed.is_empty() {
        let _ = writeln!(
            s,
            "composed: {} characters are made of this hand's own letters and marks (each listed with what it is made of): {}",
            composed.len(),
            composed.concat()
        );
    }
    for (c, m) in &style.chars {
        let mut line = format!("  {c}:");
        for v in &m.variants {
            let n: Vec<String> = v.ctrl_counts.iter().map(usize::to_string).collect();
            let lent = match v.lent_modes {
                0 => String::new(),
                k => format!("+{k}"),
            };
            let _ = write!(
                line,
                " {}×{} N={} r={}{lent} ({:.0}%);",
                origin_name(v.origin),
                v.count,
                n.join("+"),
                v.modes_kept() - v.lent_modes.min(v.modes_kept()),
                100.0 * v.explained
            );
        }
        line.pop();
        if let Some(k) = &m.composed {
            let _ = write!(line, " — composed: {}", k.of);
        } else if let Some(b) = &m.borrowed {
            let _ = write!(
                line,
                " — borrowed from {} ({}): width ×{:.2}, height ×{:.2}, depth ×{:.2}, slant {:+.1}°",
                b.from, m.source, b.width, b.height, b.depth, b.slant_deg
            );
        } else if m
            .variants
            .iter()
            .all(|v| v.count < crate::style::spread::MIN_VARIANT_COUNT)
        {
            let _ = write!(
                line,
                " — written only {} time(s): varies by the hand's general variation",
                m.count()
            );
        }
        let _ = writeln!(s, "{line}");
    }
    s
}
