//! `autopen scan`: read filled-in, scanned sample sheets into ink files (native JSON), with
//! optional images of every stage for checking what the reader saw.

use autopen::scan::raster::Gray;
use autopen::scan::read::{ScanOptions, read_page};
use std::path::PathBuf;

/// Arguments of `autopen scan`.
#[derive(Debug, clap::Args)]
pub struct ScanArgs {
    /// Scanned or photographed sheet pages (PNG or JPEG), one page per image.
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
    /// Folder for the ink files: `<image name>.json` per page.
    #[arg(short, long)]
    pub out_dir: PathBuf,
    /// Write images of each stage here (binarized page, and per box or line: binarized,
    /// skeleton, traced strokes).
    #[arg(long)]
    pub debug: Option<PathBuf>,
}

/// Run `autopen scan`.
pub fn run(a: &ScanArgs) -> autopen::Result<()> {
    std::fs::create_dir_all(&a.out_dir).map_err(|e| autopen::Error::io(&a.out_dir, e))?;
    for img_path in &a.images {
        let stem = img_path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("page")
            .to_string();
        let opts = ScanOptions {
            debug: a.debug.as_ref().map(|d| d.join(&stem)),
            ..ScanOptions::default()
        };
        let img = Gray::read(img_path)?;
        let (ink, warnings) = read_page(&img, img_path, &opts)?;
        for w in &warnings {
            eprintln!("warning: {w}");
        }
        let out = a.out_dir.join(format!("{stem}.json"));
        autopen::ink::json::write(&ink, &out)?;
        let chars = ink
            .segments
            .iter()
            .filter(|s| s.kind == autopen::ink::SegmentKind::Char)
            .count();
        println!(
            "{}: {} strokes, {chars} characters, {} lines, {} skipped → {}",
            img_path.display(),
            ink.strokes.len(),
            ink.lines.len(),
            warnings.len(),
            out.display()
        );
    }
    Ok(())
}
