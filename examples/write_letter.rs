//! Write a short letter with the library API: load a style, lay the text out on an A5 page,
//! save it as SVG. `cargo run --release --example write_letter [OUT.svg] [STYLE.json]`.
//! (The tests run this file too, so it keeps working.)

use autopen::render::{RenderOptions, save};
use autopen::style::{Style, builtin};
use autopen::synth::page::{MissingPolicy, PageOptions};
use autopen::synth::{WriteOptions, write};
use std::path::{Path, PathBuf};

/// The letter.
pub const LETTER: &str = "Dear Ada,\n\nthank you for the lovely letter and the photographs of the garden.\nThe roses are out here too.\n\nWith love,\nGrace";

/// Write [`LETTER`] in `style` (the built-in one when `None`) to `out` (SVG), returning the
/// number of pages written.
pub fn write_letter(out: &Path, style: Option<&Path>) -> autopen::Result<usize> {
    let style = match style {
        Some(p) => Style::load(p)?,
        None => builtin::style()?,
    };
    let options = WriteOptions {
        seed: 2015,
        page: PageOptions {
            missing: MissingPolicy::Skip,
            ..PageOptions::default()
        },
    };
    let pages = write(LETTER, &style, None, &options)?;
    save(&pages[0], out, &RenderOptions::default())?;
    Ok(pages.len())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("letter.svg"), PathBuf::from);
    let style = std::env::args().nth(2).map(PathBuf::from);
    let pages = write_letter(&out, style.as_deref())?;
    println!("wrote {} ({pages} page)", out.display());
    Ok(())
}
