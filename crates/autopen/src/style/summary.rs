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

/// The summary text: where the data came from, what was modelled, the layout learned, the
/// joins, how good the style is, and one line per character.
pub fn summary(style: &Style) -> String {
    let mut s = String::new();
    sources(&mut s, style);
    samples(&mut s, style);
    layout(&mut s, style);
    joins(&mut s, style);
    quality(&mut s, style);
    characters(&mut s, style);
    s
}

/// The style's name and writer and the data each writer's characters came from.
fn sources(s: &mut String, style: &Style) {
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
}

/// The characters modelled and the samples they were trained from.
fn samples(s: &mut String, style: &Style) {
    let t = &style.training;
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
}

/// Sizes, slant, spacing and line statistics, each marked when it is a default.
fn layout(s: &mut String, style: &Style) {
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
}

/// How many letter pairs were joined, and how many of the common English pairs were seen.
fn joins(s: &mut String, style: &Style) {
    let t = &style.training;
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
}

/// Fewest samples of a letter or digit of the writer's own below which the summary names
/// it as thin: such a character varies by the hand's general variation, not its own.
const FEW_SAMPLES: usize = 3;

/// The layout statistics the quality line reports: field name (as
/// [`super::layout::Layout::provenance`] knows it), what the summary calls it, and how
/// many observations it was learned from (none kept for the sizes).
fn layout_stats(l: &super::layout::Layout) -> [(&'static str, &'static str, Option<usize>); 9] {
    [
        ("letter_gap", "letter gap", Some(l.letter_gap.n)),
        ("word_space", "word space", Some(l.word_space.n)),
        ("word_slope_deg", "word slope", Some(l.word_slope_deg.n)),
        ("line_angle_deg", "line angle", Some(l.line_angle_deg.n)),
        ("line_spacing", "line spacing", Some(l.line_spacing.n)),
        ("size_variation", "size variation", None),
        ("ascender", "ascender", None),
        ("descender", "descender", None),
        ("capital", "capital height", None),
    ]
}

/// How good the style is, in one place: the letters and digits with few samples of the
/// writer's own, and every layout statistic by its provenance: learned (with its count of
/// observations), bounded (measured outside what real writers do, from badly cut words,
/// and held to the bound) or defaulted (the ink had none to measure: no words, no letter
/// gaps; no lines of several words, no word spaces or line angles). Then [`verdict`].
fn quality(s: &mut String, style: &Style) {
    use super::layout::Provenance;
    let few: String = style
        .chars
        .iter()
        .filter(|(c, m)| {
            c.chars().all(|c| c.is_ascii_alphanumeric())
                && m.borrowed.is_none()
                && m.count() < FEW_SAMPLES
        })
        .map(|(c, _)| c.as_str())
        .collect();
    let l = &style.layout;
    let stats = layout_stats(l);
    let with = |p: Provenance| -> Vec<String> {
        stats
            .iter()
            .filter(|(f, _, _)| l.provenance(f) == p)
            .map(|(_, name, n)| match n {
                Some(n) if p != Provenance::Default => format!("{name} ({n})"),
                _ => (*name).to_string(),
            })
            .collect()
    };
    let (learned, bounded, defaulted) = (
        with(Provenance::Learned),
        with(Provenance::Bounded),
        with(Provenance::Default),
    );
    let names = |v: &[String]| list_or_none(&v.iter().map(String::as_str).collect::<Vec<_>>());
    let _ = writeln!(
        s,
        "quality: {} letters and digits with fewer than {FEW_SAMPLES} samples of the writer's own{}; layout learned: {}; bounded to what writers do: {}; defaulted: {}",
        few.chars().count(),
        if few.is_empty() {
            String::new()
        } else {
            format!(" ({few})")
        },
        names(&learned),
        names(&bounded),
        names(&defaulted)
    );
    let v = verdict(style);
    if v.is_empty() {
        let _ = writeln!(s, "input: enough for a style of this writer's own");
    } else {
        let _ = writeln!(s, "input: NOT ENOUGH — {}", v.join("; "));
    }
    if !bounded.is_empty() {
        let _ = writeln!(
            s,
            "note: {} measured outside what real writers do and held to the bound (an unusual hand, or words badly cut)",
            stats
                .iter()
                .filter(|(f, _, _)| l.provenance(f) == Provenance::Bounded)
                .map(|(_, name, _)| *name)
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
}

/// Fewest of the 26 lower-case letters a style must have of its writer's own (not
/// borrowed) before it counts as the writer's hand.
const MIN_OWN_LOWER: usize = 20;

/// What the input lacked, plainly, one item per shortfall (empty when it was enough): too
/// few of the writer's own lower-case letters, no words (so no joins or letter spacing
/// of their own), no lines of several words (word spaces and line angles are defaults).
/// Statistics held to bounds are a note of their own: an unusual hand is not too little
/// input.
pub fn verdict(style: &Style) -> Vec<String> {
    use super::layout::Provenance;
    let mut out = Vec::new();
    let own_lower = ('a'..='z')
        .filter(|c| {
            style
                .chars
                .get(&c.to_string())
                .is_some_and(|m| m.borrowed.is_none())
        })
        .count();
    if own_lower < MIN_OWN_LOWER {
        out.push(format!(
            "only {own_lower} of the 26 lower-case letters are the writer's own (the rest borrowed from the built-in hands): give samples of the others"
        ));
    }
    let l = &style.layout;
    if style.training.words == 0 {
        out.push(
            "no words: how the writer joins and spaces letters is a default; give words or lines with their text"
                .into(),
        );
    } else if l.provenance("word_space") == Provenance::Default {
        out.push(
            "no lines of several words: word spaces and line angles are defaults; give lines of text with their transcript"
                .into(),
        );
    }
    out
}

/// `a, b, c`, or `none`.
fn list_or_none(items: &[&str]) -> String {
    if items.is_empty() {
        "none".into()
    } else {
        items.join(", ")
    }
}

/// The borrowed characters, then one line per character: its variants and where it came
/// from.
fn characters(s: &mut String, style: &Style) {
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
        let _ = writeln!(s, "{}", character_line(c, m));
    }
}

/// One character's line: `  a: isolated×3 N=8 r=2 (100%)` and, if so, whence it was
/// borrowed or that it was written too rarely to vary by itself.
fn character_line(c: &str, m: &super::CharModel) -> String {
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
    line
}
