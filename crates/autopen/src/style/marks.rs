//! What composed characters are made of (issue 27): for every letter of Latin-1 Supplement
//! and Latin Extended-A, and for the typographic marks (`’ “ – … € ¿ «` …), the pieces it
//! is drawn from, each a glyph of the hand itself, and where each piece goes relative to
//! the measured ink of the letters it is written on. [`super::compose`] turns a [`Recipe`]
//! into a model of the style.
//!
//! Marks are drawn with the hand's own marks: a tick (acute, grave, the apostrophe of `ď`)
//! is its `'`, a dot its `.`, a bar (macron, stroke, the dashes, and bent: circumflex,
//! caron, breve, tilde, guillemets) its `-`, a hook (cedilla, ogonek, curly quotes) its `,`,
//! a ring (and the degree sign) its `o`, a slash (`ø`) its `/`.

use unicode_normalization::char::decompose_canonical;

/// The glyph a piece is drawn from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// A whole glyph of the style (a base letter, or `?` turned for `¿`).
    Glyph(char),
    /// The hand's apostrophe, laid along a segment.
    Tick,
    /// The hand's full stop, at a point.
    Dot,
    /// The hand's hyphen, laid along a segment (and bent, see [`Bend`]).
    Bar,
    /// The hand's comma, in a box.
    Hook,
    /// The hand's `o`, in a box.
    Ring,
    /// The hand's `/`, laid along a segment.
    Slash,
}

impl Shape {
    /// The character of the style the piece is drawn from.
    pub fn source(self) -> char {
        match self {
            Shape::Glyph(c) => c,
            Shape::Tick => '\'',
            Shape::Dot => '.',
            Shape::Bar => '-',
            Shape::Hook => ',',
            Shape::Ring => 'o',
            Shape::Slash => '/',
        }
    }
}

/// How a bar is bent across its length (amplitude in x-heights, positive to the left of
/// its direction: up for a bar drawn left to right).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bend {
    /// Straight.
    None,
    /// A wedge, apex in the middle (circumflex, caron, guillemet).
    Wedge(f64),
    /// A bowl (breve).
    Bowl(f64),
    /// One wave (tilde).
    Wave(f64),
}

/// Where a piece goes, in the upright frame of the letters it is written on (x-heights,
/// baseline y = 0, y down), worked out from their measured ink ([`Ink`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Place {
    /// The glyph as the hand writes it, moved right by `dx`.
    AsIs { dx: f64 },
    /// The shape's first point at `from`, its last at `to` (turned and scaled to fit).
    Segment { from: (f64, f64), to: (f64, f64) },
    /// The shape's ink box centred on `at`, scaled to `height` (a dot: to at most that
    /// size), mirrored left to right, or turned half round.
    Boxed {
        at: (f64, f64),
        height: f64,
        mirror: bool,
        turn: bool,
    },
}

/// One piece of a composed character.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Piece {
    /// What it is drawn from.
    pub shape: Shape,
    /// Where it goes.
    pub place: Place,
    /// How a bar is bent.
    pub bend: Bend,
    /// A mark on a letter: written after the word (like an i's dot), and moving with the
    /// letter's own variation at the point nearest it.
    pub mark: bool,
}

/// The measured ink of the letters a composed character is written on (upright frame,
/// x-heights), and the hand's cap and ascender heights.
#[derive(Clone, Debug, PartialEq)]
pub struct Ink {
    /// Leftmost ink.
    pub left: f64,
    /// Rightmost ink.
    pub right: f64,
    /// Highest ink (most negative y).
    pub top: f64,
    /// Lowest ink.
    pub bottom: f64,
    /// Sampled ink points, to find the top or bottom under a mark.
    pub points: Vec<(f64, f64)>,
    /// Height of the hand's capitals.
    pub cap: f64,
    /// Height of the hand's ascenders.
    pub ascender: f64,
}

impl Ink {
    /// Middle of the ink.
    pub fn centre(&self) -> f64 {
        0.5 * (self.left + self.right)
    }

    /// Highest ink within `half` of `x` (the letter's own top where the mark goes).
    pub fn top_near(&self, x: f64, half: f64) -> f64 {
        let t = self
            .points
            .iter()
            .filter(|p| (p.0 - x).abs() <= half)
            .map(|p| p.1)
            .fold(f64::INFINITY, f64::min);
        if t.is_finite() { t } else { self.top }
    }

    /// Lowest ink within `half` of `x`.
    pub fn bottom_near(&self, x: f64, half: f64) -> f64 {
        let b = self
            .points
            .iter()
            .filter(|p| (p.0 - x).abs() <= half)
            .map(|p| p.1)
            .fold(f64::NEG_INFINITY, f64::max);
        if b.is_finite() { b } else { self.bottom }
    }
}

/// The diacritics of Latin script.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mark {
    Acute,
    Grave,
    Circumflex,
    Diaeresis,
    Ring,
    Tilde,
    Cedilla,
    Caron,
    Breve,
    Macron,
    DotAbove,
    DoubleAcute,
    Ogonek,
    Stroke,
    MiddleDot,
}

impl Mark {
    /// The mark of a combining character (U+0300…), if it is one of ours.
    pub fn of_combining(c: char) -> Option<Mark> {
        Some(match c {
            '\u{300}' => Mark::Grave,
            '\u{301}' => Mark::Acute,
            '\u{302}' => Mark::Circumflex,
            '\u{303}' => Mark::Tilde,
            '\u{304}' => Mark::Macron,
            '\u{306}' => Mark::Breve,
            '\u{307}' => Mark::DotAbove,
            '\u{308}' => Mark::Diaeresis,
            '\u{30A}' => Mark::Ring,
            '\u{30B}' => Mark::DoubleAcute,
            '\u{30C}' => Mark::Caron,
            '\u{327}' => Mark::Cedilla,
            '\u{328}' => Mark::Ogonek,
            _ => return None,
        })
    }

    /// Its name, for `autopen style show`.
    pub fn name(self) -> &'static str {
        match self {
            Mark::Acute => "acute",
            Mark::Grave => "grave",
            Mark::Circumflex => "circumflex",
            Mark::Diaeresis => "diaeresis",
            Mark::Ring => "ring",
            Mark::Tilde => "tilde",
            Mark::Cedilla => "cedilla",
            Mark::Caron => "caron",
            Mark::Breve => "breve",
            Mark::Macron => "macron",
            Mark::DotAbove => "dot above",
            Mark::DoubleAcute => "double acute",
            Mark::Ogonek => "ogonek",
            Mark::Stroke => "stroke",
            Mark::MiddleDot => "middle dot",
        }
    }
}

/// What a composed character is: letters written side by side (one, or two for `æ œ ĳ`),
/// an `i` or `j` without its dot, marks on them; or, for a typographic mark or a letter
/// with no base (`¿ € ±`), its own pieces.
#[derive(Clone, Debug, PartialEq)]
pub enum Recipe {
    /// Letters with marks.
    Letter {
        /// The letters written, left to right.
        letters: Vec<char>,
        /// Write the (single) letter without its dot (`ı`, and `i j` under a mark).
        dotless: bool,
        /// Write the letter at x-height (a small capital: `ĸ`).
        small: bool,
        /// The marks, in writing order.
        marks: Vec<Mark>,
    },
    /// A sign made of pieces placed on the hand's x-height and cap height.
    Sign(Vec<PieceSpec>),
}

/// A piece of a [`Recipe::Sign`], placed from the hand's cap height `cap` and the ink of a
/// glyph piece that comes before it ([`Ink`] of the sign's first glyph, or of nothing).
pub type PieceSpec = fn(cap: f64, ink: &Ink) -> Piece;

/// The letters of Latin-1 Supplement and Latin Extended-A, and the typographic marks
/// issue 27 asks for: every character composition can add.
pub fn composable() -> Vec<char> {
    let latin = ('\u{C0}'..='\u{17F}').filter(|c| c.is_alphabetic() && !c.is_ascii());
    let extra = "ªºµ’‘“”‚„‹›–—…•€£¥°±×÷§¿¡«»¢";
    latin
        .chain(extra.chars())
        .filter(|&c| recipe(c).is_some())
        .collect()
}

/// The recipe of a character (None for one composition does not make, such as a plain
/// letter, or one drawn by hand instead: `ß þ ð ŋ ſ £ §`).
pub fn recipe(c: char) -> Option<Recipe> {
    if let Some(r) = special_letter(c) {
        return Some(r);
    }
    if let Some(s) = sign(c) {
        return Some(Recipe::Sign(s));
    }
    let mut base = None;
    let mut marks = Vec::new();
    let mut ok = true;
    decompose_canonical(c, |d| {
        if base.is_none() {
            base = Some(d);
        } else if let Some(m) = Mark::of_combining(d) {
            marks.push(m);
        } else {
            ok = false;
        }
    });
    let base = base?;
    if !ok || marks.is_empty() || !base.is_ascii_alphabetic() {
        return None;
    }
    let above = marks.iter().any(|m| mark_zone(*m) == Zone::Above);
    Some(Recipe::Letter {
        letters: vec![base],
        dotless: above && matches!(base, 'i' | 'j'),
        small: false,
        marks,
    })
}

/// Letters without a canonical decomposition that are still a letter and a mark, or two
/// letters.
fn special_letter(c: char) -> Option<Recipe> {
    let letter = |l: &str, dotless: bool, small: bool, marks: &[Mark]| Recipe::Letter {
        letters: l.chars().collect(),
        dotless,
        small,
        marks: marks.to_vec(),
    };
    Some(match c {
        'ı' => letter("i", true, false, &[]),
        'ĸ' => letter("K", false, true, &[]),
        'Æ' => letter("AE", false, false, &[]),
        'æ' => letter("ae", false, false, &[]),
        'Œ' => letter("OE", false, false, &[]),
        'œ' => letter("oe", false, false, &[]),
        'Ĳ' => letter("IJ", false, false, &[]),
        'ĳ' => letter("ij", false, false, &[]),
        'ŉ' => letter("'n", false, false, &[]),
        'Ø' => letter("O", false, false, &[Mark::Stroke]),
        'ø' => letter("o", false, false, &[Mark::Stroke]),
        'Ł' => letter("L", false, false, &[Mark::Stroke]),
        'ł' => letter("l", false, false, &[Mark::Stroke]),
        'Đ' | 'Ð' => letter("D", false, false, &[Mark::Stroke]),
        'đ' => letter("d", false, false, &[Mark::Stroke]),
        'Ħ' => letter("H", false, false, &[Mark::Stroke]),
        'ħ' => letter("h", false, false, &[Mark::Stroke]),
        'Ŧ' => letter("T", false, false, &[Mark::Stroke]),
        'ŧ' => letter("t", false, false, &[Mark::Stroke]),
        'Ŀ' => letter("L", false, false, &[Mark::MiddleDot]),
        'ŀ' => letter("l", false, false, &[Mark::MiddleDot]),
        _ => return None,
    })
}

/// Where a mark sits on its letter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Zone {
    /// Above the letter's top.
    Above,
    /// Hanging from its bottom.
    Below,
    /// Across it.
    Through,
}

/// The zone of a mark.
pub fn mark_zone(m: Mark) -> Zone {
    match m {
        Mark::Cedilla | Mark::Ogonek => Zone::Below,
        Mark::Stroke | Mark::MiddleDot => Zone::Through,
        _ => Zone::Above,
    }
}

/// A straight bar along a segment.
fn bar(from: (f64, f64), to: (f64, f64)) -> Piece {
    bent(from, to, Bend::None)
}

/// A bent bar along a segment.
fn bent(from: (f64, f64), to: (f64, f64), bend: Bend) -> Piece {
    Piece {
        shape: Shape::Bar,
        place: Place::Segment { from, to },
        bend,
        mark: false,
    }
}

/// A shape in a box.
fn boxed(shape: Shape, at: (f64, f64), height: f64, turn: bool) -> Piece {
    Piece {
        shape,
        place: Place::Boxed {
            at,
            height,
            mirror: false,
            turn,
        },
        bend: Bend::None,
        mark: false,
    }
}

/// A glyph as the hand writes it.
fn glyph(c: char) -> Piece {
    Piece {
        shape: Shape::Glyph(c),
        place: Place::AsIs { dx: 0.0 },
        bend: Bend::None,
        mark: false,
    }
}

/// A dot of the hand.
fn dot(x: f64, y: f64) -> Piece {
    boxed(Shape::Dot, (x, y), DOT, false)
}

/// Largest size of a dot drawn from the hand's full stop, x-heights.
pub const DOT: f64 = 0.14;

/// Height of a curly quotation mark (the hand's comma at the cap height), x-heights.
const QUOTE: f64 = 0.42;

/// The pieces of the typographic marks, and of the letters composed from a glyph turned
/// or crossed (`¿ ¡ € ¥ ¢`, the ordinals `ª º`, `µ`).
fn sign(c: char) -> Option<Vec<PieceSpec>> {
    let v: Vec<PieceSpec> = match c {
        '’' => vec![|cap, _| boxed(Shape::Hook, (0.0, -cap + 0.5 * QUOTE), QUOTE, false)],
        '‘' => vec![|cap, _| boxed(Shape::Hook, (0.0, -cap + 0.5 * QUOTE), QUOTE, true)],
        '”' => vec![
            |cap, _| boxed(Shape::Hook, (-0.13, -cap + 0.5 * QUOTE), QUOTE, false),
            |cap, _| boxed(Shape::Hook, (0.13, -cap + 0.5 * QUOTE), QUOTE, false),
        ],
        '“' => vec![
            |cap, _| boxed(Shape::Hook, (-0.13, -cap + 0.5 * QUOTE), QUOTE, true),
            |cap, _| boxed(Shape::Hook, (0.13, -cap + 0.5 * QUOTE), QUOTE, true),
        ],
        '‚' => vec![|_, _| boxed(Shape::Hook, (0.0, 0.12), QUOTE, false)],
        '„' => vec![
            |_, _| boxed(Shape::Hook, (-0.13, 0.12), QUOTE, false),
            |_, _| boxed(Shape::Hook, (0.13, 0.12), QUOTE, false),
        ],
        '‹' => vec![|_, _| bent((0.2, -0.85), (0.2, -0.15), Bend::Wedge(-0.3))],
        '›' => vec![|_, _| bent((0.0, -0.85), (0.0, -0.15), Bend::Wedge(0.3))],
        '«' => vec![
            |_, _| bent((0.12, -0.85), (0.12, -0.15), Bend::Wedge(-0.3)),
            |_, _| bent((0.45, -0.85), (0.45, -0.15), Bend::Wedge(-0.3)),
        ],
        '»' => vec![
            |_, _| bent((0.0, -0.85), (0.0, -0.15), Bend::Wedge(0.3)),
            |_, _| bent((0.33, -0.85), (0.33, -0.15), Bend::Wedge(0.3)),
        ],
        '–' => vec![|_, _| bar((-0.45, -0.5), (0.45, -0.5))],
        '—' => vec![|_, _| bar((-0.9, -0.5), (0.9, -0.5))],
        '…' => vec![|_, _| dot(-0.35, -0.07), |_, _| dot(0.0, -0.07), |_, _| {
            dot(0.35, -0.07)
        }],
        '•' => vec![|_, _| boxed(Shape::Ring, (0.0, -0.5), 0.32, false)],
        '°' => vec![|cap, _| boxed(Shape::Ring, (0.0, -cap + 0.2), 0.4, false)],
        '±' => vec![
            |_, _| bar((-0.4, -0.8), (0.4, -0.8)),
            |_, _| bar((0.0, -1.2), (0.0, -0.4)),
            |_, _| bar((-0.4, -0.05), (0.4, -0.05)),
        ],
        '×' => vec![|_, _| bar((-0.3, -0.85), (0.3, -0.25)), |_, _| {
            bar((0.3, -0.85), (-0.3, -0.25))
        }],
        '÷' => vec![
            |_, _| bar((-0.42, -0.5), (0.42, -0.5)),
            |_, _| dot(0.0, -0.92),
            |_, _| dot(0.0, -0.08),
        ],
        '¿' => vec![|_, _| boxed(Shape::Glyph('?'), (0.0, -0.2), 0.0, true)],
        '¡' => vec![|_, _| boxed(Shape::Glyph('!'), (0.0, -0.2), 0.0, true)],
        '€' => vec![
            |_, _| glyph('C'),
            |cap, i| {
                bar(
                    (i.left - 0.2, -0.58 * cap),
                    (i.left + 0.55 * (i.right - i.left), -0.58 * cap),
                )
            },
            |cap, i| {
                bar(
                    (i.left - 0.2, -0.4 * cap),
                    (i.left + 0.5 * (i.right - i.left), -0.4 * cap),
                )
            },
        ],
        '¥' => vec![
            |_, _| glyph('Y'),
            |cap, i| {
                bar(
                    (i.centre() - 0.3, -0.42 * cap),
                    (i.centre() + 0.3, -0.42 * cap),
                )
            },
            |cap, i| {
                bar(
                    (i.centre() - 0.3, -0.22 * cap),
                    (i.centre() + 0.3, -0.22 * cap),
                )
            },
        ],
        '¢' => vec![|_, _| glyph('c'), |_, i| {
            bar((i.centre() + 0.03, -1.25), (i.centre() - 0.03, 0.25))
        }],
        'µ' => vec![|_, _| glyph('u'), |_, i| {
            bar((i.left + 0.03, -0.9), (i.left - 0.03, 0.6))
        }],
        'ª' => vec![
            |cap, _| boxed(Shape::Glyph('a'), (0.0, -cap + 0.35), 0.6, false),
            |cap, _| bar((-0.3, -cap + 0.85), (0.3, -cap + 0.85)),
        ],
        'º' => vec![
            |cap, _| boxed(Shape::Glyph('o'), (0.0, -cap + 0.35), 0.6, false),
            |cap, _| bar((-0.3, -cap + 0.85), (0.3, -cap + 0.85)),
        ],
        _ => return None,
    };
    Some(v)
}

/// Size of the marks of capitals against those of small letters: a capital's marks are
/// flatter and closer, so that they stay within the line's room above the cap height.
pub const CAPITAL_MARKS: f64 = 0.8;

/// The pieces of mark `m` on ink `ink` (of a capital when `capital`); `base` names the
/// letter, for the marks whose form depends on it (the caron of `ď ť ľ Ľ` is an
/// apostrophe beside the ascender, the stroke of each letter crosses it where it is read).
pub fn mark_pieces(m: Mark, base: char, capital: bool, ink: &Ink) -> Vec<Piece> {
    let k = if capital { CAPITAL_MARKS } else { 1.0 };
    let gap = if capital { 0.13 } else { 0.22 };
    let cx = ink.centre();
    let b = ink.top_near(cx, 0.25 * k + 0.1) - gap;
    let seg = |from: (f64, f64), to: (f64, f64)| Piece {
        shape: Shape::Tick,
        place: Place::Segment { from, to },
        bend: Bend::None,
        mark: true,
    };
    let on = |mut p: Piece| {
        p.mark = true;
        p
    };
    let acute = |x: f64| seg((x + 0.13 * k, b - 0.36 * k), (x - 0.09 * k, b));
    let grave = |x: f64| seg((x - 0.13 * k, b - 0.36 * k), (x + 0.09 * k, b));
    match m {
        Mark::Acute => vec![acute(cx)],
        Mark::Grave => vec![grave(cx)],
        Mark::DoubleAcute => vec![acute(cx - 0.13 * k), acute(cx + 0.15 * k)],
        Mark::Caron if matches!(base, 'd' | 't' | 'l' | 'L') => {
            let x = ink.right + 0.12;
            let t = if base == 'L' { -ink.cap } else { ink.top };
            vec![seg((x + 0.05, t - 0.02), (x - 0.03, t + 0.32))]
        }
        Mark::Circumflex => vec![on(bent(
            (cx - 0.24 * k, b),
            (cx + 0.24 * k, b),
            Bend::Wedge(0.3 * k),
        ))],
        Mark::Caron => vec![on(bent(
            (cx - 0.24 * k, b - 0.3 * k),
            (cx + 0.24 * k, b - 0.3 * k),
            Bend::Wedge(-0.3 * k),
        ))],
        Mark::Breve => vec![on(bent(
            (cx - 0.22 * k, b - 0.26 * k),
            (cx + 0.22 * k, b - 0.26 * k),
            Bend::Bowl(-0.24 * k),
        ))],
        Mark::Tilde => vec![on(bent(
            (cx - 0.26 * k, b - 0.1 * k),
            (cx + 0.26 * k, b - 0.1 * k),
            Bend::Wave(0.09 * k),
        ))],
        Mark::Macron => vec![on(bar(
            (cx - 0.26 * k, b - 0.05),
            (cx + 0.26 * k, b - 0.05),
        ))],
        Mark::Diaeresis => vec![
            on(dot(cx - 0.19 * k, b - 0.06)),
            on(dot(cx + 0.19 * k, b - 0.06)),
        ],
        Mark::DotAbove => vec![on(dot(cx, b - 0.06))],
        Mark::Ring => vec![on(boxed(Shape::Ring, (cx, b - 0.16 * k), 0.32 * k, false))],
        Mark::Cedilla => {
            let y = ink.bottom_near(cx, 0.2);
            vec![on(boxed(Shape::Hook, (cx, y + 0.2), 0.4, false))]
        }
        Mark::Ogonek => {
            let x = ink.right - 0.12;
            let y = ink.bottom_near(x, 0.15);
            let mut p = on(boxed(Shape::Hook, (x, y + 0.18), 0.36, false));
            if let Place::Boxed { mirror, .. } = &mut p.place {
                *mirror = true;
            }
            vec![p]
        }
        Mark::Stroke => vec![on(stroke(base, ink))],
        Mark::MiddleDot => {
            let y = if capital {
                -0.5 * ink.cap
            } else {
                -0.6 * ink.ascender
            };
            vec![on(dot(ink.right + 0.15, y))]
        }
    }
}

/// The stroke across a letter, where each letter is read with it.
fn stroke(base: char, ink: &Ink) -> Piece {
    let mid_ascender = -(1.0 + 0.5 * (ink.ascender - 1.0));
    let (l, r, cx) = (ink.left, ink.right, ink.centre());
    match base {
        'o' | 'O' => Piece {
            shape: Shape::Slash,
            place: Place::Segment {
                from: (r + 0.1, ink.top - 0.08),
                to: (l - 0.1, ink.bottom + 0.08),
            },
            bend: Bend::None,
            mark: true,
        },
        'l' => bar((cx - 0.22, -0.72), (cx + 0.22, -1.12)),
        'L' => bar((l - 0.12, -0.32 * ink.cap), (l + 0.36, -0.58 * ink.cap)),
        'd' => bar((r - 0.4, mid_ascender), (r + 0.12, mid_ascender)),
        'D' => bar((l - 0.18, -0.5 * ink.cap), (l + 0.32, -0.5 * ink.cap)),
        'h' => bar((l - 0.15, mid_ascender), (l + 0.32, mid_ascender)),
        'H' => bar((l - 0.1, -0.72 * ink.cap), (r + 0.1, -0.72 * ink.cap)),
        't' => bar((cx - 0.24, -0.42), (cx + 0.24, -0.42)),
        _ => bar((cx - 0.3, -0.5 * ink.cap), (cx + 0.3, -0.5 * ink.cap)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_latin_letter_has_a_recipe_or_is_drawn() {
        let drawn = "ßþÞðŋŊſ";
        let letters: Vec<char> = ('\u{C0}'..='\u{17F}')
            .filter(|c| c.is_alphabetic())
            .collect();
        let missing: String = letters
            .iter()
            .filter(|&&c| recipe(c).is_none() && !drawn.contains(c))
            .collect();
        assert_eq!(missing, "");
        match recipe('ő') {
            Some(Recipe::Letter { letters, marks, .. }) => {
                assert_eq!(letters, vec!['o']);
                assert_eq!(marks, vec![Mark::DoubleAcute]);
            }
            r => panic!("{r:?}"),
        }
        assert!(matches!(
            recipe('í'),
            Some(Recipe::Letter { dotless: true, .. })
        ));
        assert!(matches!(
            recipe('į'),
            Some(Recipe::Letter { dotless: false, .. })
        ));
        assert!(recipe('e').is_none() && recipe('ß').is_none());
    }
}
