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
    /// Seconds between heartbeats: a record older than three of these (and a second)
    /// is no longer fresh.
    pub interval_s: f64,
    /// Seconds of silence, counted while the server is known to be up, after which the
    /// plotter is taken as gone: longer than a server restart and a reconnect take, so
    /// an outage of the server never makes a drawing plotter look dead. 0 in records of
    /// older workers: then [`DEFAULT_GRACE_S`].
    #[serde(default)]
    pub grace_s: f64,
    /// Unix seconds, on the worker's own clock, when its current connection to the
    /// server began (its first connection, or its reconnection after an outage): the
    /// server has been up at least since then, which lets others tell a plotter's
    /// silence from the gap an outage made. 0 in records of older workers.
    #[serde(default)]
    pub connected_since: f64,
    /// The serial port.
    pub port: String,
    /// Jobs done since the worker started.
    pub done: u32,
}

/// The silence after which a plotter is gone when its record does not say (seconds).
pub const DEFAULT_GRACE_S: f64 = 20.0;

/// Whether a plotter is there, as judged at one moment.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "presence", rename_all = "kebab-case")]
pub enum Presence {
    /// Its record is fresh: it is working.
    Live,
    /// Not heard from lately, but not for longer than its grace while the server was
    /// known to be up (or nothing shows the server has been up at all since): it may
    /// well still be drawing, cut off by a server restart or the network.
    Silent {
        /// Seconds since its last heartbeat (on the clocks, outage included).
        heard_s_ago: f64,
    },
    /// Stopped cleanly, or silent for longer than its grace while the server was up.
    Gone {
        /// Seconds since its last heartbeat.
        heard_s_ago: f64,
    },
}

impl PlotterRecord {
    /// Whether this record has `job` as its job: it names it, or it was written before the
    /// job was claimed (a record read just before the claim's own heartbeat, on the same
    /// worker's clock), so it cannot yet.
    pub fn on_job(&self, job: &JobRecord) -> bool {
        self.job.as_deref() == Some(job.id.as_str())
            || job.started.is_some_and(|t| self.heartbeat <= t)
    }

    /// Whether the record is fresh at `now` (its worker wrote it lately).
    pub fn alive(&self, now: f64) -> bool {
        self.state != PlotterState::Offline && now - self.heartbeat <= self.fresh_s()
    }

    /// Seconds a record stays fresh: three heartbeats and a second.
    pub fn fresh_s(&self) -> f64 {
        3.0 * self.interval_s + 1.0
    }

    /// Its grace (see [`PlotterRecord::grace_s`]), never shorter than its freshness.
    pub fn grace(&self) -> f64 {
        let g = if self.grace_s > 0.0 {
            self.grace_s
        } else {
            DEFAULT_GRACE_S
        };
        g.max(2.0 * self.fresh_s())
    }

    /// Seconds since its last heartbeat at `now` (on the clocks, an outage included).
    pub fn heard_s_ago(&self, now: f64) -> f64 {
        (now - self.heartbeat).max(0.0)
    }

    /// Seconds it has been silent at `now` while the server was known to be up (since
    /// `up`): counted from the later of its last heartbeat and `up`, so the gap an
    /// outage made is left out. The one measure a plotter's silence is judged by.
    pub fn silent_while_up(&self, now: f64, up: f64) -> f64 {
        now - self.heartbeat.max(up)
    }

    /// Whether it is there at `now`, given `up_since`: the earliest moment from which
    /// the server is known to have been up without a break (see [`server_up_since`]);
    /// `None` when nothing shows it has been up at all (every record old: a restart the
    /// workers have not noticed yet, or every worker gone). Its silence counts only from
    /// the later of its last heartbeat and `up_since`, so the gap an outage made is never
    /// taken for a dead plotter.
    pub fn presence(&self, now: f64, up_since: Option<f64>) -> Presence {
        let heard_s_ago = self.heard_s_ago(now);
        if self.state == PlotterState::Offline {
            return Presence::Gone { heard_s_ago };
        }
        if self.alive(now) {
            return Presence::Live;
        }
        let Some(up) = up_since else {
            return Presence::Silent { heard_s_ago };
        };
        if self.silent_while_up(now, up) > self.grace() {
            Presence::Gone { heard_s_ago }
        } else {
            Presence::Silent { heard_s_ago }
        }
    }
}

/// Since when the server is known to have been up without a break, at `now`: the
/// earliest connection start among the fresh records (a worker that wrote lately on a
/// connection it has held since then saw no outage in between), and `own`, the
/// caller's own connection start when it has held one for a while. `None` when no one
/// vouches for it.
pub fn server_up_since(records: &[PlotterRecord], now: f64, own: Option<f64>) -> Option<f64> {
    records
        .iter()
        .filter(|r| r.alive(now) && r.connected_since > 0.0)
        .map(|r| r.connected_since.min(r.heartbeat))
        .chain(own)
        .reduce(f64::min)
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
pub(crate) mod tests {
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
            grace_s: 10.0,
            connected_since: 90.0,
            port: "/dev/x".into(),
            done: 0,
        };
        assert!(p.alive(105.0));
        assert!(!p.alive(108.0));
        p.state = PlotterState::Offline;
        assert!(!p.alive(100.0));
    }

    /// A plotter record drawing job `b-r001` (shared with the status tests).
    pub(crate) fn plotter(name: &str, heartbeat: f64, connected_since: f64) -> PlotterRecord {
        PlotterRecord {
            name: name.into(),
            state: PlotterState::Plotting,
            job: Some("b-r001".into()),
            sheet: Some((0, 1)),
            percent: 40.0,
            eta_s: Some(30.0),
            heartbeat,
            interval_s: 1.0,
            grace_s: 10.0,
            connected_since,
            port: "/dev/x".into(),
            done: 0,
        }
    }

    #[test]
    fn an_outage_of_the_server_is_not_taken_for_a_dead_plotter() {
        // the server was down from 100 to 160; p2 reconnected at 161 and wrote at 164;
        // p1 has not reconnected yet at 165: silent, not gone, though unheard for 65 s
        let p1 = plotter("p1", 100.0, 50.0);
        let p2 = plotter("p2", 164.0, 161.0);
        let all = [p1.clone(), p2.clone()];
        let up = server_up_since(&all, 165.0, None);
        assert_eq!(up, Some(161.0));
        assert_eq!(
            p1.presence(165.0, up),
            Presence::Silent { heard_s_ago: 65.0 }
        );
        assert_eq!(p2.presence(165.0, up), Presence::Live);
        // nobody has reconnected: nothing vouches for the server, so nobody is gone
        assert_eq!(
            server_up_since(std::slice::from_ref(&p1), 165.0, None),
            None
        );
        assert!(matches!(p1.presence(500.0, None), Presence::Silent { .. }));
        // p1 stays unheard for longer than its grace after p2 reconnected: gone
        let p2 = plotter("p2", 175.0, 161.0);
        let up = server_up_since(&[p1.clone(), p2], 175.5, None);
        assert!(matches!(p1.presence(175.5, up), Presence::Gone { .. }));
        // with the server up all along, a plain silence longer than the grace is gone
        let p3 = plotter("p3", 120.0, 10.0);
        assert!(matches!(
            p3.presence(131.0, Some(10.0)),
            Presence::Gone { .. }
        ));
        assert!(matches!(
            p3.presence(129.0, Some(10.0)),
            Presence::Silent { .. }
        ));
    }
}
