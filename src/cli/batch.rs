//! `autopen batch`: a mail merge, one letter (and envelope) per recipient.

use crate::cli::layout::LayoutArgs;
use crate::cli::values::Envelope;
use autopen::batch::{self, BatchOptions, Template};
use autopen::error::{Error, Result};
use autopen::render::{Format, RenderOptions};
use std::path::PathBuf;

/// Arguments of `autopen batch`.
#[derive(Debug, clap::Args)]
#[command(
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true,
    after_help = "The template is text with {field} placeholders, {field|default} for a default; the \
recipients a CSV file with a header row (RFC 4180 quoting) or JSON Lines. Columns named style, \
seed, paper and size override the options for their row. Each row is written with its own seed, \
derived from --seed and the row, into its own folder, with manifest.json and contact.png.\n\n\
Examples:\n  autopen batch letter.txt people.csv -o out/ --dry-run\n  autopen batch letter.txt people.csv -o out/ --format svg,png\n  autopen batch card.txt people.csv -o out/ --paper a6-landscape --max-pages 1 \\\n      --envelope c6 --address address.txt --return-address \"A. Writer, 1 Lane, Town\"\n  autopen batch letter.txt people.jsonl -o out/ --gcode --machine grbl-servo\n  autopen batch plot out/ --port /dev/ttyUSB0      (then --resume, --redo 7)"
)]
pub struct BatchArgs {
    /// `batch plot`: plot a written batch.
    #[command(subcommand)]
    pub action: Option<BatchAction>,
    /// The letter template (UTF-8 text with {field} placeholders).
    #[arg(required = true)]
    pub template: Option<PathBuf>,
    /// The recipients: CSV with a header row, or JSON Lines (.jsonl).
    #[arg(required = true)]
    pub recipients: Option<PathBuf>,
    /// The batch folder (one folder per row inside, manifest.json, contact.png).
    #[arg(short, long, value_name = "DIR", required = true)]
    pub output: Option<PathBuf>,
    /// Check every row (fields, characters, fit) and list the problems; write nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Output formats of each letter and envelope, comma-separated: svg, png, json.
    #[arg(long, default_value = "svg", value_delimiter = ',')]
    pub format: Vec<String>,
    /// Also write G-code for --machine (and estimate each row's plot time).
    #[arg(long)]
    pub gcode: bool,
    /// Machine profile for --gcode.
    #[arg(long, default_value = "grbl-servo")]
    pub machine: String,
    /// Write an envelope per row, of this size (landscape).
    #[arg(long, value_enum)]
    pub envelope: Option<Envelope>,
    /// Template of the envelope's recipient block (default: the columns name and address,
    /// one per line).
    #[arg(long, value_name = "FILE", requires = "envelope")]
    pub address: Option<PathBuf>,
    /// The return address on every envelope (its lines separated by commas or line breaks).
    #[arg(long, requires = "envelope")]
    pub return_address: Option<String>,
    /// Style, seed, paper, margins, size, joining, missing characters.
    #[command(flatten)]
    pub layout: LayoutArgs,
    /// A letter longer than this many pages is a problem of its row (a card: 1).
    #[arg(long)]
    pub max_pages: Option<usize>,
    /// Write into a folder that already holds a batch.
    #[arg(long)]
    pub overwrite: bool,
}

/// What `autopen batch` does besides writing.
#[derive(Debug, clap::Subcommand)]
pub enum BatchAction {
    /// Plot a written batch (G-code) on one plotter, sheet by sheet, with a paper change
    /// between sheets, a batch journal, --resume and --redo.
    Plot(super::batch_plot::BatchPlotArgs),
}

/// Run `autopen batch`.
pub fn run(a: BatchArgs) -> Result<()> {
    if let Some(BatchAction::Plot(p)) = a.action {
        return super::batch_plot::run(p);
    }
    let missing = |what: &str| Error::Invalid(format!("autopen batch: {what} is required"));
    let template = a.template.clone().ok_or_else(|| missing("TEMPLATE"))?;
    let recipients = a.recipients.clone().ok_or_else(|| missing("RECIPIENTS"))?;
    let output = a.output.clone().ok_or_else(|| missing("--output"))?;
    let letter = Template::parse(&autopen::error::read_text(&template)?, &template)?;
    let list = batch::recipients::read(&recipients)?;
    let opts = options(&a)?;
    let (plans, mut problems) = batch::plan(&letter, &list, &opts);
    let styles = batch::Styles::load(&plans, a.layout.missing.into())?;
    // Every row is laid out once before anything is written: a batch never stops half
    // written on a row that could have been checked.
    problems.extend(batch::check(&plans, &styles, &opts));
    problems.sort_by_key(|p| p.row);
    for p in &problems {
        // The advice goes on the row's own line, so that each problem reads whole.
        match p.setting {
            Some(s) => eprintln!(
                "{}: {p} (help: {})",
                recipients.display(),
                super::help::setting_help(s)
            ),
            None => eprintln!("{}: {p}", recipients.display()),
        }
    }
    if !problems.is_empty() {
        let rows: std::collections::BTreeSet<usize> = problems.iter().map(|p| p.row).collect();
        return Err(Error::Invalid(format!(
            "{} of {} rows have problems; nothing written",
            rows.len(),
            list.rows.len()
        )));
    }
    if a.dry_run {
        println!("{} rows checked: every one can be written", list.rows.len());
        return Ok(());
    }
    let out = batch::prepare_output(&output, a.overwrite)?;
    let bar = indicatif::ProgressBar::new(plans.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} rows, ETA {eta} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let manifest = batch::write(
        &plans,
        &styles,
        &opts,
        &out,
        &mut |_done: usize, _total: usize, row: &batch::ManifestRow| {
            bar.inc(1);
            bar.set_message(row.folder.clone());
        },
    )?;
    bar.finish_and_clear();
    let files: usize = manifest.rows.iter().map(|r| r.files.len()).sum();
    println!(
        "{} rows, {files} files in {} (manifest.json, contact.png)",
        manifest.rows.len(),
        out.display()
    );
    Ok(())
}

/// The batch options from the arguments.
fn options(a: &BatchArgs) -> Result<BatchOptions> {
    let formats = a
        .format
        .iter()
        .map(|f| match f.trim().to_ascii_lowercase().as_str() {
            "svg" => Ok(Format::Svg),
            "png" => Ok(Format::Png),
            "json" => Ok(Format::Json),
            other => Err(Error::Invalid(format!(
                "--format {other:?}: expected svg, png or json (and --gcode for G-code)"
            ))),
        })
        .collect::<Result<Vec<_>>>()?;
    let envelope = match a.envelope {
        Some(kind) => {
            let text = match &a.address {
                Some(f) => autopen::error::read_text(f)?,
                None => "{name}\n{address}".to_string(),
            };
            let file = a
                .address
                .clone()
                .unwrap_or_else(|| PathBuf::from("<address>"));
            Some((kind.into(), Template::parse(&text, &file)?))
        }
        None => None,
    };
    let return_address = a
        .return_address
        .as_ref()
        .map(|r| r.split(',').map(str::trim).collect::<Vec<_>>().join("\n"));
    let render = RenderOptions::default();
    render.validate()?;
    Ok(BatchOptions {
        seed: a.layout.seed,
        style: a.layout.style.clone(),
        page: a.layout.page_options()?,
        envelope,
        return_address,
        formats,
        machine: if a.gcode {
            Some(autopen::machine::Machine::load(&a.machine)?)
        } else {
            None
        },
        max_pages: a.max_pages,
        render,
    })
}
