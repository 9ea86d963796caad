//! Mail merge: one letter per recipient from a template and a list, each written with its
//! own seed (derived from the batch's seed and the row, so no two letters of a batch have
//! the same shapes and the same batch reproduces exactly), with an optional envelope, into
//! one folder per row, with a manifest and a contact sheet for checking the batch by eye.
//!
//! A batch is planned first ([`plan`]): every row's text is filled in and its overrides
//! read (the columns `style`, `seed`, `paper` and `size`), and every problem of every row
//! is listed before anything is written ([`check`] also lays every row out, so text that
//! does not fit the paper is found too). [`write`] then writes the rows one at a time.

pub mod envelope;
pub mod manifest;
pub mod plot;
pub mod recipients;
pub mod template;

use crate::error::{BatchNext, Error, Result, Setting};
use crate::ink::{Ink, Page};
use crate::render::{Format, RenderOptions};
use crate::style::Style;
use crate::synth::page::{MissingPolicy, PageOptions};
use crate::synth::{WriteOptions, write as write_text};
pub use envelope::Envelope;
pub use manifest::{Manifest, ManifestRow, Sheet};
pub use recipients::{Recipients, Row};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
pub use template::Template;

/// What a batch writes and how.
#[derive(Clone, Debug)]
pub struct BatchOptions {
    /// The batch's seed; each row's is derived from it ([`row_seed`]).
    pub seed: u64,
    /// The style for rows without a `style` column: a built-in hand or a style file.
    pub style: String,
    /// Page layout of the letters (paper, margins, size, ...).
    pub page: PageOptions,
    /// Write an envelope per row with this recipient block template.
    pub envelope: Option<(Envelope, Template)>,
    /// The return address on every envelope.
    pub return_address: Option<String>,
    /// The output formats of every letter and envelope.
    pub formats: Vec<Format>,
    /// Write G-code for this machine profile too.
    pub machine: Option<crate::machine::Machine>,
    /// At most this many pages per letter (a card: 1).
    pub max_pages: Option<usize>,
    /// Rendering of SVG and PNG.
    pub render: RenderOptions,
}

/// One row, ready to write.
#[derive(Clone, Debug)]
pub struct RowPlan {
    /// The recipient.
    pub row: Row,
    /// The letter's text.
    pub text: String,
    /// The recipient block of the envelope.
    pub address: Option<String>,
    /// The row's seed.
    pub seed: u64,
    /// Its style (a built-in hand's name or a style file).
    pub style: String,
    /// Its page layout (with the row's paper and size).
    pub page: PageOptions,
    /// Its folder's name.
    pub folder: String,
}

/// A problem of one row.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// The row's number (1-based) and file line.
    pub row: usize,
    /// The line of the recipient list where the row starts.
    pub line: usize,
    /// What is wrong.
    pub message: String,
    /// The setting that would let the row through, when one would (for advice).
    pub setting: Option<Setting>,
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "row {} (line {}): {}", self.row, self.line, self.message)
    }
}

/// The seed of row `number` of a batch seeded `batch`: a SplitMix64 mix of the two, so
/// that neighbouring rows (and batches) get unrelated seeds.
pub fn row_seed(batch: u64, number: usize) -> u64 {
    let mix = |mut z: u64| {
        z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    mix(batch ^ mix(number as u64))
}

/// Fill in every row and read its overrides; the rows that could not be planned are
/// problems (all of them, not the first).
pub fn plan(
    letter: &Template,
    list: &Recipients,
    opts: &BatchOptions,
) -> (Vec<RowPlan>, Vec<Problem>) {
    let mut plans = Vec::new();
    let mut problems = Vec::new();
    for row in &list.rows {
        let mut report = |message: String| {
            problems.push(Problem {
                row: row.number,
                line: row.line,
                message,
                setting: None,
            })
        };
        let missing_text = |m: Vec<template::MissingField>| missing_fields(&m, &list.columns);
        // The letter's and the envelope's problems are listed together.
        let text = letter.fill(&row.fields).map_err(missing_text);
        let address = match &opts.envelope {
            Some((_, t)) => t.fill(&row.fields).map(Some).map_err(missing_text),
            None => Ok(None),
        };
        let (text, address) = match (text, address) {
            (Ok(t), Ok(a)) => (t, a),
            (t, a) => {
                if let Err(m) = t {
                    report(format!("letter: {m}"));
                }
                if let Err(m) = a {
                    report(format!("envelope: {m}"));
                }
                continue;
            }
        };
        match overrides(row, opts) {
            Ok((seed, style, page)) => plans.push(RowPlan {
                folder: folder_name(row),
                row: row.clone(),
                text,
                address,
                seed,
                style,
                page,
            }),
            Err(e) => problems.push(Problem {
                row: row.number,
                line: row.line,
                message: e.to_string(),
                setting: e.setting(),
            }),
        }
    }
    (plans, problems)
}

/// "no value for {nmae} (did you mean {name}?)": the placeholders a row has no value for,
/// each with the column whose name is closest to it when one is close enough to be a typo.
fn missing_fields(missing: &[template::MissingField], columns: &[String]) -> String {
    let names: Vec<String> = missing
        .iter()
        .map(|f| match closest_column(&f.0, columns) {
            Some(c) => format!("{{{}}} (did you mean {{{c}}}?)", f.0),
            None => format!("{{{}}}", f.0),
        })
        .collect();
    format!(
        "no value for {} (give the column, or a default: {{field|default}})",
        names.join(", ")
    )
}

/// The column whose name is nearest to a placeholder's (case and separators aside), when
/// it is at most two edits away (one for names of up to four letters): a typo, not
/// another field.
fn closest_column<'a>(name: &str, columns: &'a [String]) -> Option<&'a str> {
    let key = |s: &str| -> String {
        s.chars()
            .filter(|c| c.is_alphanumeric())
            .flat_map(char::to_lowercase)
            .collect()
    };
    let k = key(name);
    let most = if k.chars().count() <= 4 { 1 } else { 2 };
    columns
        .iter()
        .filter(|c| c.as_str() != name)
        .map(|c| (strsim::damerau_levenshtein(&k, &key(c)), c))
        .filter(|(d, _)| *d <= most)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c.as_str())
}

/// A row's seed, style and page from its `seed`, `style`, `paper` and `size` columns.
fn overrides(row: &Row, opts: &BatchOptions) -> Result<(u64, String, PageOptions)> {
    let get = |k: &str| {
        row.fields
            .get(k)
            .map(|v| v.trim())
            .filter(|v| !v.is_empty())
    };
    let seed = match get("seed") {
        Some(s) => s
            .parse()
            .map_err(|_| Error::Invalid(format!("seed {s:?} is not a whole number")))?,
        None => row_seed(opts.seed, row.number),
    };
    let style = get("style").unwrap_or(&opts.style).to_string();
    let mut page = opts.page.clone();
    if let Some(p) = get("paper") {
        page.paper = crate::machine::paper::parse(p)?;
    }
    if let Some(s) = get("size") {
        page.size_mm = s
            .parse()
            .ok()
            .filter(|x: &f64| x.is_finite() && *x > 0.0)
            .ok_or_else(|| Error::Invalid(format!("size {s:?} is not a positive number of mm")))?;
    }
    Ok((seed, style, page))
}

/// `0007-ada-lovelace`, `0003-zoe-muller`: the row's number and the first words of its
/// first field that looks like a name, transliterated to ASCII (deunicode: `ë` → `e`,
/// `ß` → `ss`, `Ł` → `L`) and kept to file-name-safe letters.
fn folder_name(row: &Row) -> String {
    let name = ["name", "Name", "recipient", "first_name", "email"]
        .iter()
        .find_map(|k| row.fields.get(*k))
        .map(String::as_str)
        .unwrap_or("");
    let mut slug = String::new();
    for c in deunicode::deunicode(name)
        .chars()
        .flat_map(char::to_lowercase)
    {
        if c.is_ascii_alphanumeric() {
            slug.push(c);
        } else if !slug.ends_with('-') && !slug.is_empty() {
            slug.push('-');
        }
        if slug.len() >= 32 {
            break;
        }
    }
    let slug = slug.trim_end_matches('-');
    if slug.is_empty() {
        format!("{:04}", row.number)
    } else {
        format!("{:04}-{slug}", row.number)
    }
}

/// The styles a batch uses, loaded once each.
pub struct Styles {
    loaded: HashMap<String, Style>,
    fallback: Option<Style>,
}

impl Styles {
    /// Load every style the plans name (and the built-in hands' for `--missing fallback`).
    pub fn load(plans: &[RowPlan], policy: MissingPolicy) -> Result<Styles> {
        let mut loaded = HashMap::new();
        for p in plans {
            if !loaded.contains_key(&p.style) {
                let s = crate::style::builtin::load_spec(&p.style)?;
                loaded.insert(p.style.clone(), s);
            }
        }
        let fallback = match policy {
            MissingPolicy::Fallback => Some(crate::style::builtin::style()?),
            _ => None,
        };
        Ok(Styles { loaded, fallback })
    }

    fn get(&self, spec: &str) -> Result<&Style> {
        self.loaded
            .get(spec)
            .ok_or_else(|| Error::Invalid(format!("style {spec:?} was not loaded")))
    }
}

/// A row written out: its letter pages and its envelope.
pub struct Written {
    /// The letter's pages.
    pub pages: Vec<Ink>,
    /// The envelope.
    pub envelope: Option<Ink>,
}

/// Lay out one row (nothing is saved).
pub fn compose(p: &RowPlan, styles: &Styles, opts: &BatchOptions) -> Result<Written> {
    Ok(Written {
        pages: compose_letter(p, styles, opts)?,
        envelope: compose_envelope(p, styles, opts)?,
    })
}

/// Lay out one row's letter.
fn compose_letter(p: &RowPlan, styles: &Styles, opts: &BatchOptions) -> Result<Vec<Ink>> {
    let style = styles.get(&p.style)?;
    let fallback = styles.fallback.as_ref();
    let pages = write_text(
        &p.text,
        style,
        fallback,
        &WriteOptions {
            seed: p.seed,
            page: p.page.clone(),
        },
    )?;
    if let Some(max) = opts.max_pages
        && pages.len() > max
    {
        return Err(Error::Setting {
            what: Setting::MaxPages,
            message: format!(
                "the letter takes {} pages of {}, more than the {max} allowed",
                pages.len(),
                paper_name(p.page.paper)
            ),
        });
    }
    Ok(pages)
}

/// Lay out one row's envelope (None without `--envelope`).
fn compose_envelope(p: &RowPlan, styles: &Styles, opts: &BatchOptions) -> Result<Option<Ink>> {
    let style = styles.get(&p.style)?;
    let fallback = styles.fallback.as_ref();
    Ok(match (&opts.envelope, &p.address) {
        (Some((kind, _)), Some(address)) => Some(envelope::write(
            address,
            opts.return_address.as_deref(),
            *kind,
            style,
            fallback,
            &p.page,
            row_seed(p.seed, usize::MAX),
        )?),
        _ => None,
    })
}

fn paper_name(p: Page) -> String {
    format!("{:.0} × {:.0} mm", p.width, p.height)
}

/// Lay out every row and list what would go wrong (the dry run): nothing is written. A
/// row's letter and envelope are checked apart, so that both their problems are listed.
pub fn check(plans: &[RowPlan], styles: &Styles, opts: &BatchOptions) -> Vec<Problem> {
    let mut problems = Vec::new();
    for p in plans {
        let letter = compose_letter(p, styles, opts).err();
        let envelope = compose_envelope(p, styles, opts).err();
        let both = letter.is_some() && envelope.is_some();
        for (what, e) in [("letter", letter), ("envelope", envelope)] {
            if let Some(e) = e {
                problems.push(Problem {
                    row: p.row.number,
                    line: p.row.line,
                    message: if both || opts.envelope.is_some() {
                        format!("{what}: {e}")
                    } else {
                        e.to_string()
                    },
                    setting: e.setting(),
                });
            }
        }
    }
    problems
}

/// Told about every row as it is written.
pub trait BatchProgress {
    /// Row `done` of `total` is written.
    fn row_done(&mut self, done: usize, total: usize, row: &ManifestRow);
}

impl<F: FnMut(usize, usize, &ManifestRow)> BatchProgress for F {
    fn row_done(&mut self, done: usize, total: usize, row: &ManifestRow) {
        self(done, total, row)
    }
}

/// Write every row into its folder under `out`, then the manifest and the contact sheet.
pub fn write(
    plans: &[RowPlan],
    styles: &Styles,
    opts: &BatchOptions,
    out: &Path,
    progress: &mut dyn BatchProgress,
) -> Result<Manifest> {
    let mut rows = Vec::new();
    let mut firsts: Vec<Ink> = Vec::new();
    for (k, p) in plans.iter().enumerate() {
        let written = compose(p, styles, opts).map_err(|e| {
            Error::Invalid(format!("row {} (line {}): {e}", p.row.number, p.row.line))
        })?;
        let row = save_row(p, &written, opts, out)?;
        if let Some(first) = written.pages.into_iter().next() {
            firsts.push(first);
        }
        progress.row_done(k + 1, plans.len(), &row);
        rows.push(row);
    }
    let manifest = Manifest {
        format: manifest::FORMAT.into(),
        seed: opts.seed,
        machine: opts.machine.as_ref().map(|m| m.name.clone()),
        rows,
    };
    manifest.save(&out.join(manifest::FILE))?;
    contact_sheets(&firsts, out)?;
    Ok(manifest)
}

/// Save one row's pages and envelope in every asked format.
fn save_row(p: &RowPlan, w: &Written, opts: &BatchOptions, out: &Path) -> Result<ManifestRow> {
    let dir = out.join(&p.folder);
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let mut files = Vec::new();
    let mut sheets = Vec::new();
    let mut save = |ink: &Ink, stem: &str| -> Result<()> {
        for f in &opts.formats {
            let name = format!("{stem}.{}", extension(*f));
            crate::render::save(ink, &dir.join(&name), &opts.render)?;
            files.push(format!("{}/{name}", p.folder));
        }
        if let Some(m) = &opts.machine {
            let program =
                crate::gcode::emit::emit(ink, m, &crate::gcode::emit::EmitOptions::default())?;
            let text = program.to_string();
            let name = format!("{stem}.gcode");
            crate::error::write_file(&dir.join(&name), &text)?;
            files.push(format!("{}/{name}", p.folder));
            let e = crate::device::sim::Sim::estimate(
                crate::device::profile::sim_config(m),
                &program.lines,
            );
            sheets.push(Sheet {
                file: format!("{}/{name}", p.folder),
                lines: program.lines.len(),
                plot_s: (e.time * 10.0).round() / 10.0,
            });
        }
        Ok(())
    };
    let n = w.pages.len();
    for (k, page) in w.pages.iter().enumerate() {
        let stem = crate::render::page_path(Path::new("letter"), k);
        save(page, &stem.to_string_lossy())?;
    }
    if let Some(e) = &w.envelope {
        save(e, "envelope")?;
    }
    let all = w.pages.iter().chain(&w.envelope);
    let (characters, ink_mm) = all.fold((0, 0.0), |(c, l), ink| {
        let chars = ink
            .segments
            .iter()
            .filter(|s| s.kind == crate::ink::SegmentKind::Char)
            .count();
        let len: f64 = ink
            .strokes
            .iter()
            .map(|s| crate::geom::polyline::length(&s.points))
            .sum();
        (c + chars, l + len)
    });
    Ok(ManifestRow {
        row: p.row.number,
        line: p.row.line,
        folder: p.folder.clone(),
        seed: p.seed,
        style: p.style.clone(),
        files,
        pages: n,
        characters,
        ink_mm: (ink_mm * 10.0).round() / 10.0,
        plot_s: opts
            .machine
            .as_ref()
            .map(|_| sheets.iter().map(|s| s.plot_s).sum::<f64>().round()),
        sheets,
    })
}

fn extension(f: Format) -> &'static str {
    match f {
        Format::Svg => "svg",
        Format::Png => "png",
        Format::Json => "json",
    }
}

/// How many first pages one contact sheet shows (a sheet of hundreds would be an image
/// of gigapixels).
const SHEET_PAGES: usize = 48;
/// Columns of a contact sheet, and the width of one page on it, mm.
const SHEET_COLUMNS: usize = 8;
const THUMB_MM: f64 = 60.0;

/// `contact.png` (and `contact-2.png`, … for long batches): every row's first page,
/// small, in list order, each in a thin frame.
fn contact_sheets(firsts: &[Ink], out: &Path) -> Result<()> {
    for (k, chunk) in firsts.chunks(SHEET_PAGES).enumerate() {
        let sheet = contact_sheet(chunk);
        let name = if k == 0 {
            "contact.png".to_string()
        } else {
            format!("contact-{}.png", k + 1)
        };
        let render = RenderOptions {
            pen_width: 0.25,
            dpi: 100.0,
            margin: 2.0,
        };
        crate::render::save(&sheet, &out.join(name), &render)?;
    }
    Ok(())
}

/// One contact sheet as ink: the pages scaled to [`THUMB_MM`] wide on a grid.
fn contact_sheet(pages: &[Ink]) -> Ink {
    use crate::geom::{Affine, Point};
    let gap = 4.0;
    let mut sheet = Ink::default();
    let mut row_top = 0.0;
    let mut row_height: f64 = 0.0;
    for (i, page) in pages.iter().enumerate() {
        let col = i % SHEET_COLUMNS;
        if col == 0 && i > 0 {
            row_top += row_height + gap;
            row_height = 0.0;
        }
        let paper = page.page.unwrap_or(Page {
            width: 148.0,
            height: 210.0,
        });
        let k = THUMB_MM / paper.width;
        let origin = Point::new(col as f64 * (THUMB_MM + gap), row_top);
        let m = Affine::scale(k, k).then(&Affine::translate(origin));
        let h = paper.height * k;
        row_height = row_height.max(h);
        let frame = [
            Point::new(0.0, 0.0),
            Point::new(THUMB_MM, 0.0),
            Point::new(THUMB_MM, h),
            Point::new(0.0, h),
            Point::new(0.0, 0.0),
        ];
        sheet.strokes.push(crate::ink::Stroke::new(
            frame.iter().map(|p| *p + origin).collect(),
        ));
        for s in &page.strokes {
            sheet.strokes.push(crate::ink::Stroke::new(
                s.points.iter().map(|p| m.apply(*p)).collect(),
            ));
        }
    }
    let cols = pages.len().min(SHEET_COLUMNS) as f64;
    sheet.page = Some(Page {
        width: cols * (THUMB_MM + gap),
        height: row_top + row_height + gap,
    });
    sheet
}

/// The folder a batch's outputs go to, created when missing; refused when it already
/// holds a manifest (a batch is not overwritten by accident).
pub fn prepare_output(out: &Path, overwrite: bool) -> Result<PathBuf> {
    if out.join("manifest.json").exists() && !overwrite {
        return Err(Error::Batch {
            message: format!("{} already holds a batch (manifest.json)", out.display()),
            next: BatchNext::Overwrite,
        });
    }
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    Ok(out.to_path_buf())
}
