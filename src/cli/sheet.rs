//! `autopen sheet`: write the printable sample sheet.

use crate::cli::values::Paper;
use autopen::scan::layout::SheetLayout;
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
pub fn run(a: &SheetArgs) -> autopen::Result<()> {
    let sheet = SheetLayout::new(a.paper.into());
    for f in autopen::scan::sheet::save(&sheet, &a.output)? {
        println!("wrote {}", f.display());
    }
    Ok(())
}
