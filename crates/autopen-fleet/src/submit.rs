//! `fleet submit`: every row of a batch manifest as a job on the work queue.
//!
//! Everything is read and checked first (the manifest, every row's G-code), so a bad row
//! is reported before anything reaches the server. Then, per row: its G-code goes to the
//! object store, its record is created (queued), and its message is queued. A submit that
//! stopped part way can be run again: rows already on the server are left alone, except
//! queued ones, whose message is queued again (a repeat is harmless: one claim wins).

use super::model::{self, JobMessage, JobRecord, JobState, Sheet};
use super::nats::{self, NatsOptions};
use super::store::{Fleet, QueueSettings};
use super::{FleetError, unix_now};
use autopen::batch::manifest::{Manifest, ManifestRow};
use std::path::{Path, PathBuf};

/// What to submit and how.
#[derive(Clone, Debug)]
pub struct SubmitOptions {
    /// The batch's `manifest.json`.
    pub manifest: PathBuf,
    /// The batch's name in job ids (default: the batch folder's name).
    pub batch: Option<String>,
    /// G-code up to this many bytes per job also travels in the queue message (saves the
    /// worker a read of the object store); 0: always from the store.
    pub inline_max: usize,
    /// Queue settings, when the queue is created by this submit.
    pub queue: QueueSettings,
}

/// A row ready to submit.
#[derive(Clone, Debug)]
pub struct PreparedJob {
    /// Its record (queued, attempt 1).
    pub record: JobRecord,
    /// Its sheets' G-code.
    pub gcode: Vec<String>,
}

/// What happened to one row.
#[derive(Clone, Debug, PartialEq)]
pub enum Submitted {
    /// Queued now.
    Queued,
    /// Was queued already: its message was queued again.
    Requeued,
    /// On the server already in this state: left alone.
    Exists(JobState),
}

/// Read a manifest (a file, or a batch folder) and every row's G-code into jobs
/// (nothing on the server yet).
pub fn prepare(manifest: &Path, batch: Option<&str>) -> Result<Vec<PreparedJob>, FleetError> {
    let bad = |message: String| FleetError::Manifest {
        path: manifest.to_path_buf(),
        message,
    };
    let m = Manifest::read(manifest).map_err(|e| bad(e.to_string()))?;
    let dir = Manifest::folder(manifest);
    let batch = model::batch_name(&match batch {
        Some(b) => b.to_string(),
        None => folder_name(dir),
    });
    let now = unix_now();
    m.rows
        .into_iter()
        .map(|row| prepare_row(row, dir, &batch, now).map_err(bad))
        .collect()
}

/// The batch folder's name (of `.` too).
fn folder_name(dir: &Path) -> String {
    let abs = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
    abs.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "batch".into())
}

/// One row: its G-code files read and parsed, its record made.
fn prepare_row(row: ManifestRow, dir: &Path, batch: &str, now: f64) -> Result<PreparedJob, String> {
    let id = model::job_id(batch, row.row);
    if row.sheets.is_empty() {
        return Err(format!(
            "row {} has no G-code file: write the batch with --gcode",
            row.row
        ));
    }
    let mut sheets = Vec::new();
    let mut gcode = Vec::new();
    for (s, sheet) in row.sheets.iter().enumerate() {
        let path = dir.join(&sheet.file);
        let text = autopen::error::read_text(&path).map_err(|e| format!("row {}: {e}", row.row))?;
        let program = autopen::gcode::parse::parse_program(&text, &path)
            .map_err(|e| format!("row {}: {e}", row.row))?;
        sheets.push(Sheet {
            file: sheet.file.clone(),
            object: format!("{id}/{s}.gcode"),
            bytes: text.len(),
            lines: program.len(),
            fingerprint: autopen::device::journal::fingerprint(&text),
        });
        gcode.push(text);
    }
    let entry = serde_json::to_value(&row).map_err(|e| format!("row {}: {e}", row.row))?;
    let record = JobRecord {
        id,
        batch: batch.to_string(),
        row: row.row,
        folder: row.folder,
        entry,
        sheets,
        plot_s: row.plot_s,
        state: JobState::Queued,
        attempt: 1,
        plotter: None,
        sheets_done: 0,
        journal: None,
        error: None,
        history: Vec::new(),
        submitted: now,
        ready: None,
        started: None,
        finished: None,
        acked: None,
    };
    Ok(PreparedJob { record, gcode })
}

/// The queue message of a job: its G-code inline when small enough.
pub fn message(record: &JobRecord, gcode: &[String], inline_max: usize) -> JobMessage {
    let bytes: usize = gcode.iter().map(String::len).sum();
    JobMessage {
        job: record.id.clone(),
        attempt: record.attempt,
        gcode: (bytes <= inline_max).then(|| gcode.to_vec()),
    }
}

/// Submit prepared jobs to an open fleet; `each` is told about every row.
pub async fn submit_jobs(
    fleet: &Fleet,
    jobs: Vec<PreparedJob>,
    inline_max: usize,
    each: &mut (dyn FnMut(&JobRecord, &Submitted) + Send),
) -> Result<Vec<(String, Submitted)>, FleetError> {
    let mut out = Vec::new();
    for mut job in jobs {
        for (sheet, text) in job.record.sheets.iter().zip(&job.gcode) {
            fleet.put_gcode(&sheet.object, text).await?;
        }
        job.record.submitted = unix_now();
        let result = if fleet.create_job(&job.record).await? {
            Submitted::Queued
        } else {
            match fleet.job(&job.record.id).await? {
                Some(v) if v.record.state == JobState::Queued => {
                    job.record = v.record;
                    Submitted::Requeued
                }
                Some(v) => Submitted::Exists(v.record.state),
                None => Submitted::Exists(JobState::Queued),
            }
        };
        if matches!(result, Submitted::Queued | Submitted::Requeued) {
            let msg = message(&job.record, &job.gcode, inline_max);
            fleet.enqueue(&msg, &job.record.batch).await?;
        }
        each(&job.record, &result);
        out.push((job.record.id.clone(), result));
    }
    Ok(out)
}

/// `fleet submit`: prepare, connect (a server that does not answer is an error naming
/// it), submit.
pub fn submit(
    nats: &NatsOptions,
    o: &SubmitOptions,
    each: &mut (dyn FnMut(&JobRecord, &Submitted) + Send),
) -> Result<Vec<(String, Submitted)>, FleetError> {
    let jobs = prepare(&o.manifest, o.batch.as_deref())?;
    super::runtime()?.block_on(async {
        let conn = nats::connect(nats).await?;
        let fleet = Fleet::open(conn, o.queue).await?;
        submit_jobs(&fleet, jobs, o.inline_max, each).await
    })
}
