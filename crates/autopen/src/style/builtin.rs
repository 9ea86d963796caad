//! The built-in hands, embedded in the binary: each trained with `autopen train` from one
//! real writer of the UNIPEN data (CC BY 4.0, UNIPEN train_r01_v07; see the README for the
//! full credit), every character from that writer where the writer wrote it, the rest
//! borrowed from the other hands and fitted to this one ([`super::borrow`]). How they are
//! rebuilt: `examples/build_builtin_style.rs`.

use super::Style;
use crate::error::{Error, Result};
use std::path::Path;

/// One built-in hand.
#[derive(Clone, Copy, Debug)]
pub struct Hand {
    /// The name `--style` uses for it.
    pub name: &'static str,
    /// What it looks like, for `autopen style list`.
    pub description: &'static str,
    /// The writer whose hand it is.
    pub writer: &'static str,
    /// Where the writer's samples come from.
    pub source: &'static str,
    /// The committed style file, relative to the repository.
    pub file: &'static str,
    json: &'static str,
}

/// The credit every hand carries (the data's license asks for it).
pub const CREDIT: &str = "UNIPEN Consortium / International Unipen Foundation, Unipen data set of on-line handwriting, train_r01_v07 (1999), doi:10.5281/zenodo.1195803, CC BY 4.0";

/// The built-in hands, the default first.
pub const HANDS: [Hand; 4] = [
    Hand {
        name: "print",
        description: "printed, right-slanted and even; capitals, digits and punctuation of its own",
        writer: "writer08",
        source: "UNIPEN art (ART Ltd., Israel), art08trn/art08tst: 349 words in 68 lines",
        file: "config/styles/print.json",
        json: include_str!("../../../../config/styles/print.json"),
    },
    Hand {
        name: "cursive",
        description: "joined cursive (three in four letter pairs joined); digits and punctuation borrowed from print",
        writer: "jhkim",
        source: "UNIPEN kai (KAIST AI Lab, Korea), jhkim: isolated letters (printed and cursive sessions) and 127 words",
        file: "config/styles/cursive.json",
        json: include_str!("../../../../config/styles/cursive.json"),
    },
    Hand {
        name: "mixed",
        description: "printed with some letters joined (one pair in four); digits and punctuation borrowed from print",
        writer: "hykim",
        source: "UNIPEN kai (KAIST AI Lab, Korea), hykim: isolated letters (printed and cursive sessions) and 111 words",
        file: "config/styles/mixed.json",
        json: include_str!("../../../../config/styles/mixed.json"),
    },
    Hand {
        name: "cursive-ostrowski",
        description: "fluent, right-slanted joined cursive of a native English writer (nineteen in twenty letter pairs joined); digits and marks of his own; reads worse by OCR than `cursive` (51% against 37% character error), so not the default cursive",
        writer: "ostrowski",
        source: "UNIPEN imp (Imperial College London), ostrowski: 194 isolated characters and 200 words labelled at word level, cut into letters by the transcript aligner",
        file: "config/styles/cursive-ostrowski.json",
        json: include_str!("../../../../config/styles/cursive-ostrowski.json"),
    },
];

/// The hand `--style` defaults to.
pub const DEFAULT: &str = "print";

/// The old name of the default hand, still accepted by `--style`.
pub const NAME: &str = "builtin";

/// A built-in hand by name (`builtin` names the default).
pub fn hand(name: &str) -> Option<&'static Hand> {
    let name = if name == NAME { DEFAULT } else { name };
    HANDS.iter().find(|h| h.name == name)
}

impl Hand {
    /// Load its style, completed with the Latin letters and typographic marks composed
    /// from its own glyphs ([`super::compose::complete`]).
    pub fn style(&self) -> Result<Style> {
        let mut style = Style::from_json(self.json, Path::new(self.file))?;
        super::compose::complete(&mut style);
        Ok(style)
    }
}

/// Load a built-in hand by name; an unknown name is an error that lists the hands.
pub fn load(name: &str) -> Result<Style> {
    match hand(name) {
        Some(h) => h.style(),
        None => Err(Error::Invalid(format!(
            "there is no built-in hand \"{name}\" (the built-in hands are {})",
            names().join(", ")
        ))),
    }
}

/// A style by the name a user gives it: a built-in hand (`autopen style list`), or the
/// path of a style file made by `autopen train`.
pub fn load_spec(spec: &str) -> Result<Style> {
    if hand(spec).is_some() {
        return load(spec);
    }
    let path = std::path::Path::new(spec);
    if path.exists() {
        // A trained style writes every Latin letter its glyphs can compose, as the
        // built-in hands do.
        let mut style = Style::load(path)?;
        super::compose::complete(&mut style);
        return Ok(style);
    }
    Err(Error::Invalid(format!(
        "style \"{spec}\": no such file, and not a built-in hand (the built-in hands are {}; `autopen style list` describes them)",
        names().join(", ")
    )))
}

/// The names of the built-in hands.
pub fn names() -> Vec<&'static str> {
    HANDS.iter().map(|h| h.name).collect()
}

/// The default hand.
pub fn style() -> Result<Style> {
    load(DEFAULT)
}

/// Every built-in hand with its name.
pub fn all() -> Result<Vec<(&'static str, Style)>> {
    HANDS.iter().map(|h| Ok((h.name, h.style()?))).collect()
}

/// The hands characters are borrowed from when a style lacks them, in order of
/// preference: every built-in hand, the default first.
pub fn donors() -> Result<Vec<Style>> {
    HANDS.iter().map(Hand::style).collect()
}

/// The marks every built-in hand writes besides letters and digits.
pub const REQUIRED_PUNCTUATION: &str = ".,;:!?'\"-()/&@";

/// Every character a built-in hand must write (and a trained style is completed with):
/// a-z, A-Z, 0-9 and [`REQUIRED_PUNCTUATION`].
pub fn required_chars() -> Vec<char> {
    ('a'..='z')
        .chain('A'..='Z')
        .chain('0'..='9')
        .chain(REQUIRED_PUNCTUATION.chars())
        .collect()
}

/// Complete a trained style with the characters every built-in hand writes
/// ([`required_chars`]) that its
/// writer never wrote, borrowed from the built-in hands most like it ([`donors_for`]) and
/// fitted to it; the characters borrowed. What `autopen train` does unless told not to,
/// here so that benchmarks measure the same style the command writes.
pub fn complete(style: &mut Style) -> Result<Vec<char>> {
    let donors = donors_for(style)?;
    let refs: Vec<&Style> = donors.iter().collect();
    Ok(super::borrow::complete(style, &refs, &required_chars()))
}

/// The share of a style's adjacent letter pairs that its writer joined (0 when it saw no
/// words).
fn join_share(s: &Style) -> f64 {
    let t = &s.training;
    if t.adjacent_pairs == 0 {
        0.0
    } else {
        t.joined_pairs as f64 / t.adjacent_pairs as f64
    }
}

/// The built-in hands as donors for `style`, the most like it first: a joining writer
/// borrows a letter from the joined hand before the printed one, a printing writer the
/// other way round; then by slant. Digits and punctuation come from whichever hand wrote
/// them itself ([`super::borrow::complete`] prefers a donor's own characters).
pub fn donors_for(style: &Style) -> Result<Vec<Style>> {
    let mut donors = donors()?;
    let (share, slant) = (join_share(style), style.layout.slant_deg);
    let unlike =
        |d: &Style| (join_share(d) - share).abs() + (d.layout.slant_deg - slant).abs() / 90.0;
    donors.sort_by(|a, b| unlike(a).total_cmp(&unlike(b)));
    Ok(donors)
}
