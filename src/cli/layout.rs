//! The layout options `autopen write` and `autopen batch` share (style, seed, paper,
//! margins, size, joining, missing characters), declared once and flattened into both.

use crate::cli::values::{CursiveMode, MissingPolicy};
use autopen::error::Result;
use autopen::synth::page::{Margins, PageOptions};

/// How a text is laid out in a hand on paper.
#[derive(Debug, Clone, clap::Args)]
pub struct LayoutArgs {
    /// Style: a built-in hand (print, cursive, mixed; `autopen style list`) or a style
    /// file made by `autopen train` (in a batch: for the rows without a style column).
    #[arg(long, default_value = autopen::style::builtin::DEFAULT, value_name = "NAME|PATH")]
    pub style: String,
    /// Seed of the random generator: the same seed, text and style give the same output
    /// (in a batch, every row's seed is drawn from it).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Paper: a3, a4, a5, a6, letter (add -landscape), or WxH in mm.
    #[arg(long, default_value = "a5")]
    pub paper: String,
    /// Margins in mm: M, V,H or T,R,B,L.
    #[arg(long, default_value = "15")]
    pub margins: String,
    /// x-height of the writing in mm.
    #[arg(long, default_value_t = 3.0)]
    pub size: f64,
    /// Joining of letters: with the writer's probabilities, never, or always.
    #[arg(long, value_enum, default_value_t = CursiveMode::Auto)]
    pub cursive: CursiveMode,
    /// Characters the style lacks: refuse (listing them), leave out, or borrow from the
    /// built-in hands, fitted to the style's slant and proportions.
    #[arg(long, value_enum, default_value_t = MissingPolicy::Error)]
    pub missing: MissingPolicy,
}

impl LayoutArgs {
    /// The page options these arguments ask for (the writer's own line and word
    /// spacing), checked.
    pub fn page_options(&self) -> Result<PageOptions> {
        Ok(PageOptions {
            paper: autopen::machine::paper::parse(&self.paper)?,
            margins: Margins::parse(&self.margins)?,
            size_mm: self.size,
            line_spacing_mm: None,
            word_spacing_mm: None,
            cursive: self.cursive.into(),
            missing: self.missing.into(),
        })
    }
}
