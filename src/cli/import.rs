//! `autopen import`: read handwriting samples (UNIPEN, UJI Pen Characters, autopen-ink JSON),
//! report what they hold, and optionally save them as autopen-ink JSON, SVG or PNG.

use crate::cli::values::InputFormat;
use autopen::error::{Error, Result};
use autopen::ink::read::{Loaded, ReadOptions};
use autopen::ink::{Ink, SegmentKind};
use std::path::PathBuf;

/// Arguments of `autopen import`.
#[derive(Debug, clap::Args)]
pub struct ImportArgs {
    /// Files or folders to read (folders are walked; UNIPEN files annotating the same ink
    /// file are merged).
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    /// Force the input format instead of detecting it from each file's content.
    #[arg(long, value_enum)]
    pub format: Option<InputFormat>,
    /// Keep only this writer (UNIPEN `.WRITER_ID`, UJI `trn_UJI_W01` or `W01`).
    #[arg(long)]
    pub writer: Option<String>,
    /// UNIPEN: the folder `.INCLUDE` names are relative to (default: the nearest ancestor
    /// holding `include/`).
    #[arg(long)]
    pub include_dir: Option<PathBuf>,
    /// Skip bad records (reported as warnings) instead of stopping at the first one.
    #[arg(long)]
    pub lenient: bool,
    /// InkML of strokes only, written on a page of the sample sheet (`autopen sheet`): the
    /// page, as PAGE or PAPER:PAGE (a4 or letter, e.g. `a4:1`). Its strokes are placed in
    /// the boxes and on the lines of that page. (SVG exports of the sheet are recognised
    /// from its marks without this.)
    #[arg(long, value_name = "PAPER:PAGE")]
    pub sheet: Option<autopen::scan::tablet::SheetPage>,
    /// Save the ink here (.json, .svg or .png); with several inks, give a folder and each is
    /// saved in it as `<n>.json`.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

/// One line describing an ink.
pub fn describe(ink: &Ink) -> String {
    let chars = ink
        .segments
        .iter()
        .filter(|s| s.kind == SegmentKind::Char)
        .count();
    let ligatures = ink.segments.len() - chars;
    format!(
        "{}: writer {}, hand {}, {} strokes, {} points, {chars} characters, {ligatures} ligatures, {} words, {} lines",
        ink.source.as_deref().unwrap_or("?"),
        ink.writer.as_deref().unwrap_or("?"),
        ink.hand
            .map_or_else(|| "?".to_string(), |h| format!("{h:?}").to_lowercase()),
        ink.strokes.len(),
        ink.point_count(),
        ink.words.len(),
        ink.lines.len()
    )
}

/// Run `autopen import`: print one line per ink (and the warnings, on stderr).
pub fn run(a: &ImportArgs) -> Result<()> {
    let opts = ReadOptions {
        format: a.format.map(Into::into),
        writer: a.writer.clone(),
        include_dir: a.include_dir.clone(),
        lenient: a.lenient,
    };
    let Loaded {
        inks,
        warnings,
        files,
    } = autopen::scan::tablet::read_paths(&a.paths, &opts, a.sheet)?;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    println!("{files} files, {} inks", inks.len());
    for ink in &inks {
        println!("{}", describe(ink));
    }
    let Some(out) = &a.output else {
        return Ok(());
    };
    let render = autopen::render::RenderOptions::default();
    if inks.len() == 1 && !out.is_dir() {
        return autopen::render::save(&inks[0], out, &render);
    }
    if !out.is_dir() {
        return Err(Error::Invalid(format!(
            "{} inks were read: give an existing folder to --output (or pick one with --writer)",
            inks.len()
        )));
    }
    for (i, ink) in inks.iter().enumerate() {
        autopen::render::save(ink, &out.join(format!("{i}.json")), &render)?;
    }
    Ok(())
}
