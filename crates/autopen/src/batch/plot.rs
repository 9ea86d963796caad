//! Plotting a batch on one plotter (`autopen batch plot`): sheet by sheet (each G-code file
//! of a row is one sheet of paper: letter pages, then the envelope), a paper change before
//! every fresh sheet (a prompt, or the profile's feeder lines), and a batch journal kept
//! durably beside the manifest, so that a batch stopped anywhere (a jam, a killed sender,
//! a power cut) goes on with `--resume` exactly where it stopped, and a spoiled card is
//! replotted with `--redo ROW` on fresh paper.
//!
//! Every sheet is an ordinary [`PlotJob`] on one [`Session`]: the batch adds only the
//! order, the paper and the journal around it.

use super::manifest::{Manifest, ManifestRow, Sheet};
use crate::device::journal::{self, Journal};
use crate::device::stream::{Outcome, Progress};
use crate::error::{BatchNext, Error, Result};
use crate::job::{JobReport, JobSettings, PlotJob, Session, Start};
use crate::machine::Machine;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The batch journal's file name, beside the manifest.
pub const JOURNAL: &str = "batch-journal.json";
/// The value of its `format` field.
const JOURNAL_FORMAT: &str = "autopen-batch-journal-1";

/// Where one sheet of the batch is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SheetState {
    /// Not plotted yet.
    Pending,
    /// Paper loaded and plotting started; its G-code journal says how far it went.
    Plotting,
    /// Every line plotted.
    Done,
    /// Stopped by the controller (a rejected line, an alarm): the card needs `--redo`.
    Failed,
}

/// One sheet in the batch journal.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SheetRecord {
    /// The manifest row.
    pub row: usize,
    /// The G-code file, relative to the batch folder.
    pub file: String,
    /// Where it is.
    pub state: SheetState,
    /// Times plotting it started on fresh paper.
    pub attempts: u32,
    /// Why it failed or stopped.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// The batch journal: one record per sheet, in plotting order, tied to the manifest by a
/// fingerprint of its text (a rewritten batch is not mistaken for the old one).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BatchJournal {
    /// The format of this file.
    pub format: String,
    /// Fingerprint of the manifest's text.
    pub manifest: String,
    /// The sheets.
    pub sheets: Vec<SheetRecord>,
}

/// How many sheets are in each state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    /// Not plotted yet.
    pub pending: usize,
    /// Started and not finished.
    pub plotting: usize,
    /// Finished.
    pub done: usize,
    /// Failed (need `--redo`).
    pub failed: usize,
}

impl BatchJournal {
    /// A journal with every sheet of the manifest pending.
    fn new(manifest: &Manifest, fingerprint: String) -> BatchJournal {
        let sheets = manifest
            .rows
            .iter()
            .flat_map(|r| {
                r.sheets.iter().map(|s| SheetRecord {
                    row: r.row,
                    file: s.file.clone(),
                    state: SheetState::Pending,
                    attempts: 0,
                    note: None,
                })
            })
            .collect();
        BatchJournal {
            format: JOURNAL_FORMAT.into(),
            manifest: fingerprint,
            sheets,
        }
    }

    /// Read the journal at `path` (`None` when there is none), refused when it belongs
    /// to another manifest.
    pub fn read(path: &Path, fingerprint: &str) -> Result<Option<BatchJournal>> {
        if !path.exists() {
            return Ok(None);
        }
        let text = crate::error::read_text(path)?;
        let j: BatchJournal = serde_json::from_str(&text)
            .map_err(|e| Error::parse(path, e.line(), format!("not a batch journal: {e}")))?;
        if j.format != JOURNAL_FORMAT {
            return Err(Error::Invalid(format!(
                "{}: format {:?}, expected {JOURNAL_FORMAT:?}",
                path.display(),
                j.format
            )));
        }
        if j.manifest != fingerprint {
            return Err(Error::Invalid(format!(
                "{}: belongs to another manifest (was the batch written again?); move it away \
                 to plot the new batch from the start",
                path.display()
            )));
        }
        Ok(Some(j))
    }

    /// Write the journal durably (synced and renamed over the old one).
    pub fn save(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))?;
        journal::replace_file(path, text.as_bytes(), true).map_err(|e| Error::io(path, e))
    }

    /// Sheets in each state.
    pub fn counts(&self) -> Counts {
        let mut c = Counts::default();
        for s in &self.sheets {
            match s.state {
                SheetState::Pending => c.pending += 1,
                SheetState::Plotting => c.plotting += 1,
                SheetState::Done => c.done += 1,
                SheetState::Failed => c.failed += 1,
            }
        }
        c
    }
}

/// What `batch plot` is asked to do.
#[derive(Clone, Debug, Default)]
pub struct BatchPlotOptions {
    /// Go on where an earlier run stopped (the sheet it stopped in on the same paper).
    pub resume: bool,
    /// Replot these rows on fresh paper (and nothing else).
    pub redo: Vec<usize>,
    /// How each sheet is streamed.
    pub settings: JobSettings,
}

/// One sheet about to be plotted, for prompts and progress.
#[derive(Clone, Debug, PartialEq)]
pub struct SheetInfo {
    /// The manifest row.
    pub row: usize,
    /// What the sheet is, for people: `row 3, letter page 1 of 2`, `row 3, envelope`.
    pub label: String,
    /// The G-code file.
    pub file: PathBuf,
    /// Its place in this run (1-based) and the sheets this run plots.
    pub number: usize,
    /// Sheets this run plots.
    pub of: usize,
    /// Its estimated plot time, seconds.
    pub plot_s: f64,
    /// Estimated plot time of the sheets after it in this run, seconds.
    pub after_s: f64,
    /// Whether it continues on paper already in the plotter.
    pub resume: bool,
}

/// Puts a fresh sheet in the plotter.
pub trait PaperFeed {
    /// Load paper for `sheet` (return when it is in place).
    fn load(&mut self, session: &mut Session<'_>, sheet: &SheetInfo) -> Result<()>;
}

/// A feeder driven by G-code lines (the profile's `feeder`), sent before every fresh sheet.
pub struct FeederLines(pub Vec<String>);

impl PaperFeed for FeederLines {
    fn load(&mut self, session: &mut Session<'_>, _sheet: &SheetInfo) -> Result<()> {
        // a feeder takes its time: a minute per command at most
        session.send(&self.0, 60.0)
    }
}

/// Paper is always ready (a simulated plotter, or an operator who loads it unasked).
pub struct PaperReady;

impl PaperFeed for PaperReady {
    fn load(&mut self, _session: &mut Session<'_>, _sheet: &SheetInfo) -> Result<()> {
        Ok(())
    }
}

/// Told where the batch is; also the progress of the sheet being plotted.
pub trait BatchObserver: Progress {
    /// A sheet starts (after its paper is in).
    fn sheet_started(&mut self, _sheet: &SheetInfo) {}
    /// A sheet finished, completed or not.
    fn sheet_finished(&mut self, _sheet: &SheetInfo, _report: &JobReport) {}
}

/// What a `batch plot` run did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BatchPlotReport {
    /// Sheets plotted to the end in this run.
    pub plotted: usize,
    /// Seconds of plotting (controller clock) in this run.
    pub plot_s: f64,
    /// The journal's counts at the end.
    pub counts: Counts,
    /// Rows with failed sheets (replot with `--redo`).
    pub failed_rows: Vec<usize>,
}

/// The manifest at `path` (a file or the batch folder), its fingerprint and its folder,
/// checked to hold G-code for `machine`.
pub fn load_manifest(path: &Path, machine: &Machine) -> Result<(Manifest, String, PathBuf)> {
    let manifest = Manifest::read(path)?;
    let folder = Manifest::folder(path).to_path_buf();
    let file = folder.join(super::manifest::FILE);
    let text = crate::error::read_text(&file)?;
    let shown = file.display();
    match &manifest.machine {
        None => {
            return Err(Error::Batch {
                message: format!("{shown}: the batch has no G-code"),
                next: BatchNext::WriteGcode {
                    machine: machine.name.clone(),
                },
            });
        }
        Some(m) if *m != machine.name => {
            return Err(Error::Batch {
                message: format!(
                    "{shown}: the G-code was written for {m}, not {}",
                    machine.name
                ),
                next: BatchNext::OtherMachine {
                    written_for: m.clone(),
                },
            });
        }
        Some(_) => {}
    }
    Ok((manifest, journal::fingerprint(&text), folder))
}

/// The batch journal this run starts from: a new one, the one on disk for `--resume`, or
/// the one on disk with the `--redo` rows made pending (their sheets' G-code journals
/// removed: they start again on fresh paper). A plain run over a batch already begun is
/// refused, so that nothing is plotted twice by accident.
fn open_journal(
    manifest: &Manifest,
    fingerprint: &str,
    path: &Path,
    folder: &Path,
    opts: &BatchPlotOptions,
) -> Result<BatchJournal> {
    let on_disk = BatchJournal::read(path, fingerprint)?;
    for &row in &opts.redo {
        if manifest.row(row).is_none_or(|r| r.sheets.is_empty()) {
            return Err(Error::Batch {
                message: format!("row {row} to replot: the batch has no row {row} with G-code"),
                next: BatchNext::NoSuchRow,
            });
        }
    }
    let mut j = match on_disk {
        Some(j) => j,
        None if opts.resume => {
            return Err(Error::Batch {
                message: format!("{}: no batch journal, so nothing to resume", path.display()),
                next: BatchNext::NothingToResume,
            });
        }
        None => BatchJournal::new(manifest, fingerprint.to_string()),
    };
    if !opts.redo.is_empty() {
        for s in j.sheets.iter_mut().filter(|s| opts.redo.contains(&s.row)) {
            s.state = SheetState::Pending;
            s.note = None;
            remove_job_journal(&folder.join(&s.file))?;
        }
    } else if !opts.resume {
        let c = j.counts();
        if c.done + c.plotting + c.failed > 0 {
            return Err(Error::Batch {
                message: format!(
                    "{}: this batch was begun ({} of {} sheets done, {} in progress, {} failed)",
                    path.display(),
                    c.done,
                    j.sheets.len(),
                    c.plotting,
                    c.failed
                ),
                next: BatchNext::Begun,
            });
        }
    }
    Ok(j)
}

/// Remove a sheet's G-code journal (it starts again from its first line).
fn remove_job_journal(gcode: &Path) -> Result<()> {
    let p = journal::path_for(gcode);
    match std::fs::remove_file(&p) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(Error::io(&p, e)),
    }
}

/// The indices (into the journal) of the sheets this run plots, in order: with `--redo`
/// the redone rows' sheets; otherwise the one in progress first, then the pending ones.
fn sheets_to_plot(j: &BatchJournal, opts: &BatchPlotOptions) -> Vec<usize> {
    let wanted = |s: &SheetRecord| {
        if opts.redo.is_empty() {
            matches!(s.state, SheetState::Pending | SheetState::Plotting)
        } else {
            opts.redo.contains(&s.row) && s.state == SheetState::Pending
        }
    };
    let mut todo: Vec<usize> = (0..j.sheets.len())
        .filter(|&i| wanted(&j.sheets[i]))
        .collect();
    todo.sort_by_key(|&i| j.sheets[i].state != SheetState::Plotting);
    todo
}

/// What a sheet is, for people.
fn label(row: &ManifestRow, sheet: &Sheet) -> String {
    let k = row.sheets.iter().position(|s| s == sheet).unwrap_or(0);
    if k < row.pages {
        format!("row {}, letter page {} of {}", row.row, k + 1, row.pages)
    } else {
        format!("row {}, envelope", row.row)
    }
}

/// The sheets of this run described for prompts and progress, with the time left after
/// each one.
fn describe_sheets(
    manifest: &Manifest,
    j: &BatchJournal,
    todo: &[usize],
    folder: &Path,
) -> Vec<SheetInfo> {
    let mut infos: Vec<SheetInfo> = todo
        .iter()
        .enumerate()
        .map(|(k, &i)| {
            let rec = &j.sheets[i];
            let row = manifest.row(rec.row);
            let sheet = row.and_then(|r| r.sheets.iter().find(|s| s.file == rec.file));
            SheetInfo {
                row: rec.row,
                label: match (row, sheet) {
                    (Some(r), Some(s)) => label(r, s),
                    _ => format!("row {}", rec.row),
                },
                file: folder.join(&rec.file),
                number: k + 1,
                of: todo.len(),
                plot_s: sheet.map_or(0.0, |s| s.plot_s),
                after_s: 0.0,
                resume: rec.state == SheetState::Plotting,
            }
        })
        .collect();
    let mut after = 0.0;
    for info in infos.iter_mut().rev() {
        info.after_s = after;
        after += info.plot_s;
    }
    infos
}

/// A batch ready to plot: the manifest and the journal checked, the sheets of this run
/// worked out. Made before connecting, so that a bad manifest, journal or `--redo` is
/// refused before any plotter is touched.
pub struct BatchPlan<'a> {
    journal: BatchJournal,
    path: PathBuf,
    todo: Vec<usize>,
    infos: Vec<SheetInfo>,
    machine: &'a Machine,
    opts: &'a BatchPlotOptions,
}

impl<'a> BatchPlan<'a> {
    /// Check the manifest at `path` (a file or the batch folder) and its journal for this
    /// run's options.
    pub fn new(
        path: &Path,
        machine: &'a Machine,
        opts: &'a BatchPlotOptions,
    ) -> Result<BatchPlan<'a>> {
        let (manifest, fingerprint, folder) = load_manifest(path, machine)?;
        let jpath = folder.join(JOURNAL);
        let journal = open_journal(&manifest, &fingerprint, &jpath, &folder, opts)?;
        let todo = sheets_to_plot(&journal, opts);
        let infos = describe_sheets(&manifest, &journal, &todo, &folder);
        Ok(BatchPlan {
            journal,
            path: jpath,
            todo,
            infos,
            machine,
            opts,
        })
    }

    /// The sheets this run plots, in order.
    pub fn sheets(&self) -> &[SheetInfo] {
        &self.infos
    }

    /// Plot the sheets on a connected plotter: see the module. Stops at the first sheet
    /// that does not complete, with an error that says what to do; the journal then says
    /// where the batch is.
    pub fn run(
        mut self,
        session: &mut Session<'_>,
        feed: &mut dyn PaperFeed,
        observer: &mut dyn BatchObserver,
    ) -> Result<BatchPlotReport> {
        self.journal.save(&self.path)?;
        let todo = std::mem::take(&mut self.todo);
        let infos = std::mem::take(&mut self.infos);
        let mut report = BatchPlotReport::default();
        for (&i, info) in todo.iter().zip(&infos) {
            if let Some(r) = self.sheet(i, info, session, feed, observer)? {
                report.plot_s += r.stream.plot_time;
                report.plotted += 1;
            }
        }
        report.counts = self.journal.counts();
        report.failed_rows = failed_rows(&self.journal);
        Ok(report)
    }
}

/// Plot the batch of the manifest at `path` on a connected plotter ([`BatchPlan::new`],
/// then [`BatchPlan::run`]).
pub fn plot(
    path: &Path,
    machine: &Machine,
    session: &mut Session<'_>,
    opts: &BatchPlotOptions,
    feed: &mut dyn PaperFeed,
    observer: &mut dyn BatchObserver,
) -> Result<BatchPlotReport> {
    BatchPlan::new(path, machine, opts)?.run(session, feed, observer)
}

/// Rows with a failed sheet, each once, in order.
fn failed_rows(j: &BatchJournal) -> Vec<usize> {
    let mut rows: Vec<usize> = j
        .sheets
        .iter()
        .filter(|s| s.state == SheetState::Failed)
        .map(|s| s.row)
        .collect();
    rows.dedup();
    rows
}

impl BatchPlan<'_> {
    /// One sheet: paper (unless it continues on the paper in the plotter), its record set
    /// to `Plotting` and saved before the first line goes out, the job, and the record as
    /// the job ended, saved. A sheet that did not complete is an error that stops the
    /// batch; `None` when there was nothing to plot (its own journal says it completed:
    /// only the batch journal missed it).
    fn sheet(
        &mut self,
        i: usize,
        info: &SheetInfo,
        session: &mut Session<'_>,
        feed: &mut dyn PaperFeed,
        observer: &mut dyn BatchObserver,
    ) -> Result<Option<JobReport>> {
        let job = PlotJob::load(&info.file, self.machine, &self.opts.settings)?;
        let Some(start) = resume_point(&job, info)? else {
            self.set(i, SheetState::Done, None)?;
            return Ok(None);
        };
        if !info.resume {
            // fresh paper: a sheet in progress continues on the paper in the plotter,
            // even when none of its lines went out yet
            feed.load(session, info)?;
            self.journal.sheets[i].attempts += 1;
        }
        self.set(i, SheetState::Plotting, None)?;
        observer.sheet_started(info);
        let result = job.run(session, start, observer);
        let stopped_in = |e: Error, failed_row: Option<usize>| Error::BatchStopped {
            source: Box::new(e),
            sheet: info.label.clone(),
            failed_row,
        };
        let report = match result {
            Ok(r) => r,
            Err(e) => {
                self.set(i, SheetState::Plotting, Some(e.to_string()))?;
                return Err(stopped_in(e, None));
            }
        };
        let (state, note) = record_outcome(&report.stream.outcome);
        self.set(i, state, note)?;
        observer.sheet_finished(info, &report);
        let row = info.row;
        report.check().map(Some).map_err(|e| match state {
            SheetState::Failed => stopped_in(e, Some(row)),
            _ => stopped_in(e, None),
        })
    }

    /// Record sheet `i`'s state (and note) and save the journal durably.
    fn set(&mut self, i: usize, state: SheetState, note: Option<String>) -> Result<()> {
        let rec = &mut self.journal.sheets[i];
        rec.state = state;
        rec.note = note;
        self.journal.save(&self.path)
    }
}

/// How a sheet starts: fresh (no G-code journal: nothing of it was sent), from its
/// journal (it was begun), or not at all (`None`: its journal says it completed).
fn resume_point(job: &PlotJob, info: &SheetInfo) -> Result<Option<Start>> {
    let jp = job.journal_path();
    if !info.resume {
        remove_job_journal(&job.file)?;
        return Ok(Some(Start::Fresh));
    }
    if !jp.exists() {
        return Ok(Some(Start::Fresh));
    }
    let jr = Journal::read(&jp, &job.text)?;
    Ok(if jr.complete {
        None
    } else {
        Some(Start::Resume)
    })
}

/// A sheet's state and note after its job ended this way.
fn record_outcome(outcome: &Outcome) -> (SheetState, Option<String>) {
    match outcome {
        Outcome::Completed => (SheetState::Done, None),
        Outcome::Rejected { line, code, .. } => (
            SheetState::Failed,
            Some(format!("line {line} rejected (error:{code})")),
        ),
        Outcome::Alarm(code) => (SheetState::Failed, Some(format!("ALARM:{code}"))),
        Outcome::Aborted => (SheetState::Plotting, Some("stopped on request".into())),
        Outcome::Disconnected => (SheetState::Plotting, Some("connection lost".into())),
        Outcome::Reset => (SheetState::Plotting, Some("controller reset".into())),
    }
}

/// The batch's estimate without a device: every sheet played on the simulator (rejected
/// lines and alarms are errors naming the sheet), with the time of each.
pub fn estimate(path: &Path, machine: &Machine) -> Result<Vec<(SheetInfo, f64)>> {
    let (manifest, fingerprint, folder) = load_manifest(path, machine)?;
    let j = BatchJournal::new(&manifest, fingerprint);
    let todo: Vec<usize> = (0..j.sheets.len()).collect();
    let settings = JobSettings::default();
    describe_sheets(&manifest, &j, &todo, &folder)
        .into_iter()
        .map(|info| {
            let job = PlotJob::load(&info.file, machine, &settings)?;
            let e = job.estimate()?;
            Ok((info, e.time))
        })
        .collect()
}
