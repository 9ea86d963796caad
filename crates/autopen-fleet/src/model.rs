//! What the fleet keeps on the server: job records, plotter records and job messages
//! (all JSON), and the job ids made from a batch and a row.

use serde::{Deserialize, Serialize};

/// Where a job is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum JobState {
    /// On the queue, waiting for a plotter.
    Queued,
    /// Claimed by a plotter, which is drawing it.
    Plotting,
    /// Every line of every sheet executed, and acknowledged on the queue.
    Done,
    /// Stopped part way on its plotter (worker ended, link lost, stopped by hand): its
    /// paper holds part of the drawing and its journal says how far it got. Resumed by
    /// the same worker with `--resume`, or redone from scratch with `fleet redo`.
    Interrupted,
    /// The plotter refused it (a rejected line, bad G-code): redo after mending it.
    Failed,
}

impl JobState {
    /// The name `fleet status` shows.
    pub fn name(self) -> &'static str {
        match self {
            JobState::Queued => "queued",
            JobState::Plotting => "plotting",
            JobState::Done => "done",
            JobState::Interrupted => "interrupted",
            JobState::Failed => "failed",
        }
    }
}

/// One sheet of paper of a job: one G-code file of the row.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sheet {
    /// The file, relative to the batch folder (`007-ada/letter.gcode`).
    pub file: String,
    /// Its name in the object store.
    pub object: String,
    /// Size, bytes.
    pub bytes: usize,
    /// Program lines.
    pub lines: usize,
    /// The journal's fingerprint of the text, to check what a worker received.
    pub fingerprint: String,
}

/// A job: one row of a batch, its sheets, and where it is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JobRecord {
    /// The job id (`BATCH-rNNN`).
    pub id: String,
    /// The batch it belongs to.
    pub batch: String,
    /// The row's number in the batch.
    pub row: usize,
    /// The row's folder in the batch.
    pub folder: String,
    /// The row's manifest entry, as submitted.
    pub entry: serde_json::Value,
    /// The sheets, in plotting order.
    pub sheets: Vec<Sheet>,
    /// Estimated plot time, seconds (from the manifest).
    pub plot_s: Option<f64>,
    /// Where it is.
    pub state: JobState,
    /// 1 when submitted, one more for every `fleet redo`; a message of an older attempt
    /// is stale.
    pub attempt: u32,
    /// The plotter that claimed it (this attempt).
    pub plotter: Option<String>,
    /// Sheets finished.
    pub sheets_done: usize,
    /// The journal of the sheet being plotted, on the plotter's host.
    pub journal: Option<String>,
    /// Why it failed or was interrupted.
    pub error: Option<String>,
    /// What happened, one line per change (`attempt 1: interrupted on p2: …`).
    pub history: Vec<String>,
    /// Unix seconds: when it was put on the queue (this attempt).
    pub submitted: f64,
    /// When the worker that plots it asked the queue for a job.
    pub ready: Option<f64>,
    /// When its first line went to the plotter.
    pub started: Option<f64>,
    /// When its last line was executed.
    pub finished: Option<f64>,
    /// When the queue confirmed the ack.
    pub acked: Option<f64>,
}

impl JobRecord {
    /// Note a change in the history.
    pub fn note(&mut self, text: impl std::fmt::Display) {
        self.history
            .push(format!("attempt {}: {text}", self.attempt));
    }
}

/// What a plotter is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlotterState {
    /// Waiting for a job.
    Idle,
    /// Has a job and waits for its paper.
    WaitingPaper,
    /// Drawing.
    Plotting,
    /// Its worker stopped (cleanly); old heartbeats count as offline too.
    Offline,
}

impl PlotterState {
    /// The name `fleet status` shows.
    pub fn name(self) -> &'static str {
        match self {
            PlotterState::Idle => "idle",
            PlotterState::WaitingPaper => "waiting for paper",
            PlotterState::Plotting => "plotting",
            PlotterState::Offline => "offline",
        }
    }
}

/// A plotter's heartbeat record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlotterRecord {
    /// The worker's name (`--name`).
    pub name: String,
    /// What it does.
    pub state: PlotterState,
    /// Its job, when it has one.
    pub job: Option<String>,
    /// Sheet of the job (0-based) and sheets in it.
    pub sheet: Option<(usize, usize)>,
    /// Percent of the job plotted.
    pub percent: f64,
    /// Seconds left, estimated from the pace so far.
    pub eta_s: Option<f64>,
    /// Unix seconds of this record.
    pub heartbeat: f64,
    /// Seconds between heartbeats: older than three of these is offline.
    pub interval_s: f64,
    /// The serial port.
    pub port: String,
    /// Jobs done since the worker started.
    pub done: u32,
}

impl PlotterRecord {
    /// Whether the record is fresh at `now` (its worker is alive).
    pub fn alive(&self, now: f64) -> bool {
        self.state != PlotterState::Offline && now - self.heartbeat <= 3.0 * self.interval_s + 1.0
    }
}

/// The message on the work queue: which job, which attempt, and its G-code when small.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JobMessage {
    /// The job id.
    pub job: String,
    /// The attempt this message is for.
    pub attempt: u32,
    /// The sheets' G-code, when small enough to travel in the message (else the worker
    /// reads the object store).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gcode: Option<Vec<String>>,
}

/// A batch name fit for job ids and subjects: letters, digits, `-` and `_`, others `_`.
pub fn batch_name(raw: &str) -> String {
    let s: String = raw
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() { "batch".into() } else { s }
}

/// The job id of row `row` of `batch`.
pub fn job_id(batch: &str, row: usize) -> String {
    format!("{batch}-r{row:03}")
}

/// Whether a user-given job id can be a KV key (so it is asked for, not rejected by the
/// server with a less helpful message).
pub fn valid_job_id(id: &str) -> bool {
    !id.is_empty()
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_safe_for_keys_and_subjects() {
        assert_eq!(batch_name("my letters.2026"), "my_letters_2026");
        assert_eq!(batch_name(""), "batch");
        assert_eq!(job_id("b", 7), "b-r007");
        assert!(valid_job_id("b-r007"));
        assert!(!valid_job_id("b.r007") && !valid_job_id(""));
    }

    #[test]
    fn a_stale_heartbeat_is_offline() {
        let mut p = PlotterRecord {
            name: "p1".into(),
            state: PlotterState::Idle,
            job: None,
            sheet: None,
            percent: 0.0,
            eta_s: None,
            heartbeat: 100.0,
            interval_s: 2.0,
            port: "/dev/x".into(),
            done: 0,
        };
        assert!(p.alive(105.0));
        assert!(!p.alive(108.0));
        p.state = PlotterState::Offline;
        assert!(!p.alive(100.0));
    }
}
