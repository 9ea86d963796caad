//! `autopen sheet`: write the printable sample sheet.

use crate::scan::layout::{Paper, SheetLayout};
use std::path::PathBuf;

/// Arguments of `autopen sheet`.
#[derive(Debug, clap::Args)]
pub struct SheetArgs {
    /// Output file: `.pdf` (all pages) or `.svg` (one file per page: name.svg, name-2.svg, …).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Paper size.
    #[arg(long, value_enum, default_value_t = Paper::A4)]
    pub paper: Paper,
}

/// Run `autopen sheet`.
pub fn run(a: &SheetArgs) -> crate::Result<()> {
    let sheet = SheetLayout::new(a.paper);
    for f in crate::scan::sheet::save(&sheet, &a.output)? {
        println!("wrote {}", f.display());
    }
    Ok(())
}
