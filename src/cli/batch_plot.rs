//! `autopen batch plot`: a written batch on one plotter, sheet by sheet (the library's
//! [`autopen::batch::plot`]); this file parses the arguments, asks for paper and shows the
//! progress of the sheet and of the batch.

use super::plot::{TermKeys, hms, say};
use autopen::batch::plot::{
    self as bplot, BatchObserver, BatchPlotOptions, FeederLines, PaperFeed, PaperReady, SheetInfo,
};
use autopen::device::keys;
use autopen::device::stream::{Control, Flow, Progress, ProgressInfo};
use autopen::error::{Error, Result};
use autopen::job::{JobReport, JobSettings, Session};
use autopen::machine::Machine;
use std::io::{BufRead, IsTerminal};
use std::path::PathBuf;

/// Arguments of `autopen batch plot`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Sheets are plotted in the manifest's order: each row's letter pages, \
then its envelope. Before every fresh sheet autopen asks for paper (Enter when it is in), or \
sends the machine profile's `feeder` lines. The batch journal (batch-journal.json beside the \
manifest) records every sheet as pending, plotting, done or failed, durably, so a batch \
stopped anywhere goes on with --resume: the sheet it stopped in continues on the same paper \
from its own G-code journal, nothing is drawn twice. --redo ROW replots a spoiled card on \
fresh paper.\n\nExamples:\n  autopen batch plot out/ --port /dev/ttyUSB0\n  autopen batch \
plot out/manifest.json --port auto --resume\n  autopen batch plot out/ --port /dev/ttyUSB0 \
--redo 7 --redo 12\n  autopen batch plot out/ --dry-run"
)]
pub struct BatchPlotArgs {
    /// The batch: its folder or its manifest.json (written with --gcode).
    pub manifest: PathBuf,
    /// Serial port of the plotter, or `auto` to pick the one plausible port.
    #[arg(long, default_value = "auto")]
    pub port: String,
    /// Serial speed (default: the machine profile's).
    #[arg(long)]
    pub baud: Option<u32>,
    /// Machine profile (default: the one the batch's G-code was written for).
    #[arg(long)]
    pub machine: Option<String>,
    /// Send `$X` when the controller starts in alarm.
    #[arg(long)]
    pub unlock: bool,
    /// Go on where the batch stopped.
    #[arg(long, conflicts_with = "redo")]
    pub resume: bool,
    /// Replot this row on fresh paper (repeatable); nothing else is plotted.
    #[arg(long, value_name = "ROW")]
    pub redo: Vec<usize>,
    /// Do not ask for paper: it is always in place (an operator who loads it unasked).
    #[arg(long)]
    pub paper_ready: bool,
    /// Stream one line at a time instead of character counting.
    #[arg(long)]
    pub send_wait: bool,
    /// Check and estimate every sheet without a device.
    #[arg(long, conflicts_with_all = ["resume", "redo"])]
    pub dry_run: bool,
}

/// Run `autopen batch plot`.
pub fn run(a: BatchPlotArgs) -> Result<()> {
    let machine = machine_for(&a)?;
    if a.dry_run {
        return dry_run(&a, &machine);
    }
    let opts = BatchPlotOptions {
        resume: a.resume,
        redo: a.redo.clone(),
        settings: JobSettings {
            flow: if a.send_wait {
                Flow::SendWait
            } else {
                Flow::CharacterCounting
            },
            unlock: a.unlock,
            ..Default::default()
        },
    };
    let port = super::plot::PortArgs {
        port: a.port.clone(),
        baud: a.baud,
        machine: machine.name.clone(),
        unlock: a.unlock,
    };
    let plan = bplot::BatchPlan::new(&a.manifest, &machine, &opts)?;
    if plan.sheets().is_empty() {
        println!("{}: nothing to plot", a.manifest.display());
        return Ok(());
    }
    let mut link = super::plot::open_port(&port, &machine)?;
    let mut bar = BatchBar::new();
    let sopts = autopen::job::stream_options(&machine, a.unlock);
    let mut session = Session::connect(&mut link, &sopts, &mut bar)?;
    let mut feed: Box<dyn PaperFeed> = if !machine.feeder.is_empty() {
        Box::new(FeederLines(machine.feeder.clone()))
    } else if a.paper_ready {
        Box::new(PaperReady)
    } else {
        Box::new(AskForPaper)
    };
    let report = plan.run(&mut session, feed.as_mut(), &mut bar);
    bar.finish();
    let report = report?;
    let c = report.counts;
    println!(
        "{}: {} sheets plotted in {}; batch: {} of {} sheets done, {} failed",
        a.manifest.display(),
        report.plotted,
        hms(report.plot_s),
        c.done,
        c.done + c.pending + c.plotting + c.failed,
        c.failed
    );
    if !report.failed_rows.is_empty() {
        let rows: Vec<String> = report.failed_rows.iter().map(|r| r.to_string()).collect();
        println!(
            "replot on fresh paper with --redo: rows {}",
            rows.join(", ")
        );
    }
    Ok(())
}

/// The machine profile: `--machine`, or the one the batch was written for.
fn machine_for(a: &BatchPlotArgs) -> Result<Machine> {
    let name = match &a.machine {
        Some(m) => m.clone(),
        None => autopen::batch::Manifest::read(&a.manifest)?
            .machine
            .ok_or_else(|| {
                Error::Invalid(format!(
                    "{}: the batch has no G-code; write it with `autopen batch … --gcode`",
                    a.manifest.display()
                ))
            })?,
    };
    Machine::load(&name)
}

/// `--dry-run`: every sheet played on the simulator, with its time and the batch's.
fn dry_run(a: &BatchPlotArgs, machine: &Machine) -> Result<()> {
    let sheets = bplot::estimate(&a.manifest, machine)?;
    let total: f64 = sheets.iter().map(|(_, t)| t).sum();
    for (info, t) in &sheets {
        println!("{:>4}  {:<32} {}", info.number, info.label, hms(*t));
    }
    println!(
        "{}: {} sheets for {}, every one plays; estimated plot time {} (paper changes not counted)",
        a.manifest.display(),
        sheets.len(),
        machine.name,
        hms(total)
    );
    Ok(())
}

/// Asks on the terminal for a fresh sheet and waits for Enter.
struct AskForPaper;

impl PaperFeed for AskForPaper {
    fn load(&mut self, _session: &mut Session<'_>, sheet: &SheetInfo) -> Result<()> {
        if !std::io::stdin().is_terminal() {
            return Err(Error::Invalid(format!(
                "{}: no terminal to ask for paper on; pass --paper-ready, or give the machine \
                 profile `feeder` lines",
                sheet.label
            )));
        }
        eprint!(
            "[{}/{}] put in fresh paper for {} ({}), then press Enter (q and Enter stops) ",
            sheet.number,
            sheet.of,
            sheet.label,
            sheet.file.display()
        );
        let mut line = String::new();
        std::io::stdin()
            .lock()
            .read_line(&mut line)
            .map_err(|e| Error::io("<stdin>", e))?;
        if line.trim().eq_ignore_ascii_case("q") {
            return Err(Error::Invalid(format!(
                "stopped before {}; go on with --resume",
                sheet.label
            )));
        }
        Ok(())
    }
}

/// The sheet's progress bar with the batch's ETA, and the keys while a sheet plots
/// (space holds/resumes, q or Ctrl-C stops); the terminal is cooked between sheets so
/// that the paper prompt reads a line.
struct BatchBar {
    bar: indicatif::ProgressBar,
    keys: Option<TermKeys>,
    sheet: Option<SheetInfo>,
}

impl BatchBar {
    fn new() -> Self {
        let bar = indicatif::ProgressBar::new(1);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:32} {pos}/{len} lines {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        BatchBar {
            bar,
            keys: None,
            sheet: None,
        }
    }

    fn finish(&mut self) {
        self.bar.finish_and_clear();
        if let Some(k) = self.keys.as_mut() {
            k.finish();
        }
    }
}

impl Progress for BatchBar {
    fn update(&mut self, info: &ProgressInfo) -> Option<Control> {
        self.bar.set_length(info.total as u64);
        self.bar.set_position(info.acked as u64);
        if let Some(s) = &self.sheet {
            let left = s.plot_s * (1.0 - info.acked as f64 / info.total.max(1) as f64);
            self.bar.set_message(format!(
                "[{}/{}] {}; batch ETA {}",
                s.number,
                s.of,
                s.label,
                hms(left + s.after_s)
            ));
        }
        let keys = self.keys.as_mut()?;
        keys::next_request(keys, info)
    }

    fn message(&mut self, text: &str) {
        say(&self.bar, text);
    }
}

impl BatchObserver for BatchBar {
    fn sheet_started(&mut self, sheet: &SheetInfo) {
        let how = if sheet.resume { "resuming" } else { "plotting" };
        say(
            &self.bar,
            &format!(
                "[{}/{}] {how} {} ({}, about {})",
                sheet.number,
                sheet.of,
                sheet.label,
                sheet.file.display(),
                hms(sheet.plot_s)
            ),
        );
        self.bar.reset();
        self.sheet = Some(sheet.clone());
        self.keys = Some(TermKeys::new());
    }

    fn sheet_finished(&mut self, sheet: &SheetInfo, report: &JobReport) {
        if let Some(mut k) = self.keys.take() {
            k.finish();
        }
        if report.completed() {
            say(
                &self.bar,
                &format!("[{}/{}] {} done", sheet.number, sheet.of, sheet.label),
            );
        }
    }
}
