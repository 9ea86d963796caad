//! Envelopes: the recipient's address and the return address placed as on real mail, on
//! the usual envelope and card sizes, landscape.
//!
//! The recipient block starts a little left of the middle and below the middle of the
//! envelope (where postal sorting machines read it, and where people write it), the
//! return address sits in the top-left corner, smaller; the top-right corner stays free
//! for the stamp.

use crate::error::{Error, Result, Setting};
use crate::ink::{Ink, Page};
use crate::style::Style;
use crate::synth::page::{Margins, PageOptions, lay_out};
use rand::SeedableRng;

/// The envelope and card sizes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Envelope {
    /// C6, 162 × 114 mm (an A6 card, or A4 folded in four).
    C6,
    /// C5, 229 × 162 mm (A5, or A4 folded once).
    C5,
    /// DL, 220 × 110 mm (A4 folded in three).
    Dl,
    /// US #10, 9.5 × 4.125 in (241.3 × 104.8 mm; US letter folded in three).
    Us10,
    /// A6 postcard, 148 × 105 mm (the address on the card itself).
    A6,
}

impl Envelope {
    /// The size, landscape, mm.
    pub fn page(self) -> Page {
        let (width, height) = match self {
            Envelope::C6 => (162.0, 114.0),
            Envelope::C5 => (229.0, 162.0),
            Envelope::Dl => (220.0, 110.0),
            Envelope::Us10 => (241.3, 104.775),
            Envelope::A6 => (148.0, 105.0),
        };
        Page { width, height }
    }
}

/// Where the blocks go, as shares of the envelope and millimetres from its edges.
const RECIPIENT_LEFT: f64 = 0.40;
const RECIPIENT_TOP: f64 = 0.45;
const EDGE_MM: f64 = 10.0;
/// The return address: its size against the recipient's, and how much of the width it
/// may take.
const RETURN_SIZE: f64 = 0.7;
const RETURN_WIDTH: f64 = 0.45;

/// Write an envelope: the recipient block (its lines as given) and, when given, the
/// return address, at x-height `size`, each block one page of the envelope or an error
/// saying it does not fit.
pub fn write(
    recipient: &str,
    return_address: Option<&str>,
    envelope: Envelope,
    style: &Style,
    fallback: Option<&Style>,
    base: &PageOptions,
    seed: u64,
) -> Result<Ink> {
    let page = envelope.page();
    let block = |text: &str, margins: Margins, size: f64, seed: u64| -> Result<Ink> {
        let opts = PageOptions {
            paper: page,
            margins,
            size_mm: size,
            ..base.clone()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut pages = lay_out(text, style, fallback, &opts, &mut rng)?;
        if pages.len() != 1 {
            return Err(Error::DoesNotFit {
                message: format!(
                    "the address block \"{}\" does not fit its place on a {envelope:?} envelope at {size} mm",
                    text.lines().next().unwrap_or("")
                ),
                place: Setting::Envelope,
            });
        }
        Ok(pages.remove(0))
    };
    let mut ink = block(
        recipient,
        Margins {
            top: page.height * RECIPIENT_TOP,
            left: page.width * RECIPIENT_LEFT,
            right: EDGE_MM,
            bottom: EDGE_MM * 0.5,
        },
        base.size_mm,
        seed,
    )?;
    if let Some(from) = return_address.filter(|t| !t.trim().is_empty()) {
        let back = block(
            from,
            Margins {
                top: EDGE_MM * 0.8,
                left: EDGE_MM,
                right: page.width * (1.0 - RETURN_WIDTH),
                bottom: page.height * (1.0 - RECIPIENT_TOP) + EDGE_MM * 0.5,
            },
            base.size_mm * RETURN_SIZE,
            crate::batch::row_seed(seed, 1),
        )?;
        append(&mut ink, back);
    }
    Ok(ink)
}

/// Put `other`'s strokes and labels after `ink`'s (positions counted on into a joined
/// text).
fn append(ink: &mut Ink, other: Ink) {
    let strokes = ink.strokes.len();
    let words = ink.words.len();
    let lines = ink.lines.len();
    let mut text = ink.text.take().unwrap_or_default();
    if !text.is_empty() {
        text.push('\n');
    }
    let chars = text.chars().count();
    text.push_str(other.text.as_deref().unwrap_or(""));
    ink.text = Some(text);
    let shift = |r: &mut crate::ink::Range| {
        r.from.stroke += strokes;
        r.to.stroke += strokes;
    };
    ink.strokes.extend(other.strokes);
    for mut s in other.segments {
        s.ranges.iter_mut().for_each(shift);
        s.index += chars;
        s.word = s.word.map(|w| w + words);
        ink.segments.push(s);
    }
    for mut w in other.words {
        w.ranges.iter_mut().for_each(shift);
        w.index += chars;
        w.line = w.line.map(|l| l + lines);
        ink.words.push(w);
    }
    for mut l in other.lines {
        l.ranges.iter_mut().for_each(shift);
        l.index += chars;
        ink.lines.push(l);
    }
}
