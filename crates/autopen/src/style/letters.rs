//! What the trainer assumes about the Latin alphabet: which letters reach below the baseline,
//! which rise above the x-height line, and which sit between the two (used to find the
//! baseline and x-height of ink that did not record them).

/// Where a character sits relative to the baseline and the x-height line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Vertical {
    /// Between baseline and x-height line, nothing above or below (a c e m n o r s u v w x z).
    XHeight,
    /// Rises above the x-height line (b d f h k l t, i with its dot); rests on the baseline,
    /// except a cursive f, which also descends.
    Ascender,
    /// Reaches below the baseline (g j p q y).
    Descender,
    /// Capitals and digits: rest on the baseline, reach the cap height.
    Capital,
    /// Punctuation and anything else: no use for finding lines.
    Other,
}

/// The vertical class of a character.
pub fn vertical(c: char) -> Vertical {
    match c {
        'a' | 'c' | 'e' | 'm' | 'n' | 'o' | 'r' | 's' | 'u' | 'v' | 'w' | 'x' | 'z' => {
            Vertical::XHeight
        }
        'b' | 'd' | 'f' | 'h' | 'k' | 'l' | 't' | 'i' => Vertical::Ascender,
        'g' | 'j' | 'p' | 'q' | 'y' => Vertical::Descender,
        c if c.is_ascii_uppercase() || c.is_ascii_digit() => Vertical::Capital,
        _ => Vertical::Other,
    }
}

/// True when the bottom of the character is a good sample of the baseline.
pub fn rests_on_baseline(c: char) -> bool {
    c != 'f'
        && matches!(
            vertical(c),
            Vertical::XHeight | Vertical::Ascender | Vertical::Capital
        )
}

/// The typical depth below the baseline, in x-heights, for a character whose own depth
/// could not be measured (isolated samples of a letter never seen in words).
pub fn default_depth(c: char) -> f64 {
    if vertical(c) == Vertical::Descender {
        0.6
    } else {
        0.0
    }
}
