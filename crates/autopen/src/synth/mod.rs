//! Synthesis: text + style + seed → pages of ink (Chen et al. 2015, §4.3–4.6).
//!
//! Every random choice (letter shapes, joins, spacing, word size and slope, line angles,
//! margin drift) is drawn from one ChaCha8 generator seeded by [`WriteOptions::seed`], so the
//! same text, style and seed give the same pages, byte for byte.

pub mod glyph;
pub mod join;
pub mod page;
pub mod room;
pub mod word;

use crate::error::Result;
use crate::ink::Ink;
use crate::style::Style;
use page::PageOptions;
use rand::SeedableRng;

/// Everything `write` needs besides the text and the style.
#[derive(Clone, Debug)]
pub struct WriteOptions {
    /// Seed of the one random generator.
    pub seed: u64,
    /// Page layout.
    pub page: PageOptions,
}

/// Write `text` in `style`; `fallback` provides characters the style lacks when the page
/// options ask for it. Returns one `Ink` per page.
pub fn write(
    text: &str,
    style: &Style,
    fallback: Option<&Style>,
    opts: &WriteOptions,
) -> Result<Vec<Ink>> {
    let mut pages = Vec::new();
    write_into(text, style, fallback, opts, &mut pages)?;
    Ok(pages)
}

/// [`write`], handing each page to `sink` as soon as it is laid out (with how far through
/// the text it is), so that a long text is written in the memory of one page.
pub fn write_into(
    text: &str,
    style: &Style,
    fallback: Option<&Style>,
    opts: &WriteOptions,
    sink: &mut dyn page::PageSink,
) -> Result<()> {
    use unicode_normalization::{IsNormalized, UnicodeNormalization, is_nfc_quick};
    // Text in NFD (a letter followed by its combining mark) is written as the precomposed
    // letters the style composes.
    let nfc: String;
    let text = if is_nfc_quick(text.chars()) == IsNormalized::Yes {
        text
    } else {
        nfc = text.nfc().collect();
        &nfc
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
    page::lay_out_into(text, style, fallback, &opts.page, &mut rng, sink)
}
