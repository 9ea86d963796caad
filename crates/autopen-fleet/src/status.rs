//! `fleet status` (every plotter, every job, totals) and `fleet redo` (a spoiled or
//! interrupted job back on the queue, from scratch, for fresh paper).

use super::model::{JobRecord, JobState, PlotterRecord, PlotterState, Presence, server_up_since};
use super::nats::{self, NatsOptions};
use super::store::{Fleet, QueueSettings};
use super::submit::message;
use super::{FleetError, unix_now};
use std::collections::BTreeMap;

/// A plotter as `fleet status` shows it.
#[derive(Clone, Debug)]
pub struct PlotterView {
    /// Its record.
    pub record: PlotterRecord,
    /// What it does now: the record's state, or offline when it is gone.
    pub state: PlotterState,
    /// Whether it is there (live, silent for a while, gone).
    pub presence: Presence,
    /// Seconds since its last heartbeat.
    pub age_s: f64,
}

/// A job as `fleet status` shows it.
#[derive(Clone, Debug)]
pub struct JobView {
    /// Its record.
    pub record: JobRecord,
    /// Its state; a job plotting on a plotter that is gone (or on another job) shows as
    /// interrupted. One on a plotter that is only silent stays plotting.
    pub state: JobState,
    /// Percent plotted and seconds left, while plotting (as of the last heartbeat).
    pub progress: Option<(f64, Option<f64>)>,
    /// Seconds since its plotter was last heard, when it is plotting on one that is
    /// silent (it may well still be drawing).
    pub silent_s: Option<f64>,
}

/// The whole fleet at one moment.
#[derive(Clone, Debug)]
pub struct FleetStatus {
    /// Unix seconds of this view.
    pub at: f64,
    /// Since when the server is known to have been up (see
    /// [`super::model::server_up_since`]); `None` when no plotter vouches for it.
    pub up_since: Option<f64>,
    /// Every plotter.
    pub plotters: Vec<PlotterView>,
    /// Every job, by batch and row.
    pub jobs: Vec<JobView>,
    /// Jobs by state.
    pub totals: BTreeMap<JobState, usize>,
    /// Jobs finished in the last hour.
    pub done_last_hour: usize,
    /// Jobs done per hour, from the first start to the last finish.
    pub done_per_hour: Option<f64>,
}

/// Read the fleet's state.
pub async fn gather(fleet: &Fleet) -> Result<FleetStatus, FleetError> {
    let records = fleet.all_plotters().await?;
    let now = unix_now();
    let up_since = server_up_since(&records, now, None);
    let plotters: Vec<PlotterView> = records
        .into_iter()
        .map(|record| plotter_view(record, now, up_since))
        .collect();
    let jobs: Vec<JobView> = fleet
        .all_jobs()
        .await?
        .into_iter()
        .map(|record| job_view(record, &plotters))
        .collect();
    let mut totals = BTreeMap::new();
    for j in &jobs {
        *totals.entry(j.state).or_insert(0) += 1;
    }
    let done: Vec<&JobRecord> = jobs
        .iter()
        .filter(|j| j.state == JobState::Done)
        .map(|j| &j.record)
        .collect();
    let done_last_hour = done
        .iter()
        .filter(|r| r.finished.is_some_and(|t| now - t <= 3600.0))
        .count();
    let done_per_hour = rate(&done);
    Ok(FleetStatus {
        at: now,
        up_since,
        plotters,
        jobs,
        totals,
        done_last_hour,
        done_per_hour,
    })
}

/// A plotter's view: offline only when it is gone; a silent one keeps its state.
fn plotter_view(record: PlotterRecord, now: f64, up_since: Option<f64>) -> PlotterView {
    let presence = record.presence(now, up_since);
    PlotterView {
        state: match presence {
            Presence::Gone { .. } => PlotterState::Offline,
            _ => record.state,
        },
        presence,
        age_s: record.heard_s_ago(now),
        record,
    }
}

/// A job's view: a plotting job whose plotter is gone (or on another job) is
/// interrupted; on a live plotter it shows the plotter's percent and ETA; on a silent one
/// it stays plotting, with the silence.
fn job_view(record: JobRecord, plotters: &[PlotterView]) -> JobView {
    let owner = record
        .plotter
        .as_ref()
        .and_then(|n| plotters.iter().find(|p| &p.record.name == n))
        .filter(|p| p.record.on_job(&record));
    let mut state = record.state;
    let (mut progress, mut silent_s) = (None, None);
    if state == JobState::Plotting {
        match owner.map(|p| (p, p.presence)) {
            Some((p, Presence::Live)) => progress = Some((p.record.percent, p.record.eta_s)),
            Some((p, Presence::Silent { heard_s_ago })) => {
                progress = Some((p.record.percent, p.record.eta_s));
                silent_s = Some(heard_s_ago);
            }
            _ => state = JobState::Interrupted,
        }
    }
    JobView {
        record,
        state,
        progress,
        silent_s,
    }
}

/// `fleet status --json`: the status as one JSON object, for scripts and dashboards.
/// Its fields (a field without a value is `null`; times are Unix seconds):
/// - `at`: when the status was read; `server_up_since`: since when a plotter's
///   connection shows the server has been up (`null`: none does);
/// - `plotters`: `name`, `state` (`idle`, `waiting-paper`, `plotting`, `offline`: gone),
///   `presence` (`live`, `silent`: not heard lately but maybe still drawing, `gone`),
///   `heard_s_ago`, `job`, `sheet` and `sheets` (1-based sheet of the job), `percent`,
///   `eta_s`, `port`, `done` (jobs since its worker started), `grace_s`;
/// - `jobs`: `id`, `batch`, `row`, `folder`, `state` (as shown: `queued`, `plotting`,
///   `done`, `interrupted`, `failed`), `recorded_state` (as the record has it: a plotting
///   job whose plotter is gone shows `interrupted` but is recorded `plotting`),
///   `attempt`, `plotter`, `sheets`, `sheets_done`, `percent` and `eta_s` (while
///   plotting), `plotter_silent_s` (plotting on a silent plotter), `error`, `submitted`,
///   `started`, `finished`, `history`;
/// - `totals`: jobs by shown state (every state, 0 included), `done_last_hour`,
///   `done_per_hour`.
pub fn to_json(s: &FleetStatus) -> serde_json::Value {
    use serde_json::json;
    let plotters: Vec<serde_json::Value> = s
        .plotters
        .iter()
        .map(|p| {
            let r = &p.record;
            let presence = match p.presence {
                Presence::Live => "live",
                Presence::Silent { .. } => "silent",
                Presence::Gone { .. } => "gone",
            };
            json!({
                "name": r.name,
                "state": serde_json::to_value(p.state).unwrap_or_default(),
                "presence": presence,
                "heard_s_ago": round(p.age_s),
                "job": r.job,
                "sheet": r.sheet.map(|(k, _)| k + 1),
                "sheets": r.sheet.map(|(_, n)| n),
                "percent": r.job.as_ref().map(|_| r.percent),
                "eta_s": r.eta_s,
                "port": r.port,
                "done": r.done,
                "grace_s": r.grace(),
            })
        })
        .collect();
    let jobs: Vec<serde_json::Value> = s
        .jobs
        .iter()
        .map(|j| {
            let r = &j.record;
            json!({
                "id": r.id,
                "batch": r.batch,
                "row": r.row,
                "folder": r.folder,
                "state": j.state.name(),
                "recorded_state": r.state.name(),
                "attempt": r.attempt,
                "plotter": r.plotter,
                "sheets": r.sheets.len(),
                "sheets_done": r.sheets_done,
                "percent": j.progress.map(|p| p.0),
                "eta_s": j.progress.and_then(|p| p.1),
                "plotter_silent_s": j.silent_s.map(round),
                "error": r.error,
                "submitted": r.submitted,
                "started": r.started,
                "finished": r.finished,
                "history": r.history,
            })
        })
        .collect();
    let mut totals = serde_json::Map::new();
    for st in [
        JobState::Queued,
        JobState::Plotting,
        JobState::Done,
        JobState::Interrupted,
        JobState::Failed,
    ] {
        let n = s.totals.get(&st).copied().unwrap_or(0);
        totals.insert(st.name().into(), n.into());
    }
    json!({
        "at": s.at,
        "server_up_since": s.up_since,
        "plotters": plotters,
        "jobs": jobs,
        "totals": totals,
        "done_last_hour": s.done_last_hour,
        "done_per_hour": s.done_per_hour,
    })
}

/// Seconds to a tenth.
fn round(t: f64) -> f64 {
    (t * 10.0).round() / 10.0
}

/// Jobs per hour from the first start to the last finish of the done jobs.
fn rate(done: &[&JobRecord]) -> Option<f64> {
    let first = done.iter().filter_map(|r| r.started).reduce(f64::min)?;
    let last = done.iter().filter_map(|r| r.finished).reduce(f64::max)?;
    let span = last - first;
    (span > 0.0).then(|| done.len() as f64 * 3600.0 / span)
}

/// `fleet status`.
pub fn status(nats: &NatsOptions) -> Result<FleetStatus, FleetError> {
    super::runtime()?.block_on(async {
        let fleet = Fleet::open(nats::connect(nats).await?, QueueSettings::default()).await?;
        gather(&fleet).await
    })
}

/// Why a job's plotter may still be drawing it, if it may: its plotter is on this job
/// and not gone (live, or silent for less than its grace while the server was known to
/// be up, or silent with nothing to show the server has been up since).
pub fn may_still_be_drawing(
    record: &JobRecord,
    owner: Option<&PlotterRecord>,
    now: f64,
    up_since: Option<f64>,
) -> Option<String> {
    let p = owner.filter(|p| p.on_job(record))?;
    if !matches!(record.state, JobState::Plotting | JobState::Interrupted) {
        return None;
    }
    let at = format!("{:.1}% done at its last heartbeat", p.percent);
    match p.presence(now, up_since) {
        Presence::Gone { .. } => None,
        Presence::Live => Some(format!(
            "{} is drawing it now ({at}, heard {:.1} s ago); stop that worker first",
            p.name,
            p.heard_s_ago(now)
        )),
        Presence::Silent { heard_s_ago } => Some(match up_since {
            Some(up) => format!(
                "{} was last heard {heard_s_ago:.0} s ago ({at}) and may still be drawing it: \
                 a plotter is taken as gone after {:.0} s without a word while the server is \
                 up ({:.0} s so far); wait, or make sure it stopped",
                p.name,
                p.grace(),
                p.silent_while_up(now, up)
            ),
            None => format!(
                "{} was last heard {heard_s_ago:.0} s ago ({at}) and may still be drawing it: \
                 no plotter has written since, as after a restart of the server, before the \
                 workers reconnect; wait, or make sure it stopped",
                p.name
            ),
        }),
    }
}

/// Put a job back on the queue from scratch (next attempt, no plotter, nothing done):
/// for an interrupted, failed or done job (a spoiled card), or a plotting one whose
/// plotter is gone. A queued job is refused, and so, unless `force`, is one whose plotter
/// may still be drawing it ([`may_still_be_drawing`]): a redo then would draw the card
/// twice.
pub async fn redo_job(
    fleet: &Fleet,
    id: &str,
    inline_max: usize,
    force: bool,
) -> Result<JobRecord, FleetError> {
    if !super::model::valid_job_id(id) {
        return Err(FleetError::NoSuchJob { job: id.into() });
    }
    let Some(current) = fleet.job(id).await? else {
        return Err(FleetError::NoSuchJob { job: id.into() });
    };
    let plotters = fleet.all_plotters().await?;
    let now = unix_now();
    let up = server_up_since(&plotters, now, None);
    let owner = current
        .record
        .plotter
        .as_ref()
        .and_then(|n| plotters.iter().find(|p| &p.name == n));
    let drawing = may_still_be_drawing(&current.record, owner, now, up);
    if let (Some(why), false) = (&drawing, force) {
        return Err(FleetError::Job {
            job: id.into(),
            message: format!(
                "not redone: {why}\n  help: `autopen fleet redo {id} --force` redoes it anyway \
                 (the card may then be drawn twice)"
            ),
        });
    }
    let mut refusal = None;
    let updated = fleet
        .update_job(id, |r| {
            refusal = match r.state {
                JobState::Queued => Some("is queued already".to_string()),
                _ => None,
            };
            if refusal.is_some() {
                return None;
            }
            if r.attempt != current.record.attempt && !force {
                refusal = Some(format!(
                    "changed on the server while it was looked at (attempt {}, {}); look again",
                    r.attempt,
                    r.state.name()
                ));
                return None;
            }
            let mut n = r.clone();
            match (&drawing, force) {
                (Some(why), true) => n.note(format!("{} → redo, forced ({why})", r.state.name())),
                _ => n.note(format!("{} → redo", r.state.name())),
            }
            n.attempt += 1;
            n.state = JobState::Queued;
            n.plotter = None;
            n.sheets_done = 0;
            n.journal = None;
            n.error = None;
            n.submitted = now;
            n.ready = None;
            n.started = None;
            n.finished = None;
            n.acked = None;
            Some(n)
        })
        .await?;
    let record = match updated {
        Ok(v) => v.record,
        Err(_) => {
            return Err(FleetError::Job {
                job: id.into(),
                message: refusal.unwrap_or_else(|| "cannot be redone now".into()),
            });
        }
    };
    let mut gcode = Vec::new();
    for s in &record.sheets {
        gcode.push(fleet.get_gcode(&s.object).await?);
    }
    fleet
        .enqueue(&message(&record, &gcode, inline_max), &record.batch)
        .await?;
    Ok(record)
}

/// `fleet redo JOB`.
pub fn redo(
    nats: &NatsOptions,
    id: &str,
    inline_max: usize,
    force: bool,
) -> Result<JobRecord, FleetError> {
    super::runtime()?.block_on(async {
        let fleet = Fleet::open(nats::connect(nats).await?, QueueSettings::default()).await?;
        redo_job(&fleet, id, inline_max, force).await
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job(state: JobState) -> JobRecord {
        JobRecord {
            id: "b-r001".into(),
            batch: "b".into(),
            row: 1,
            folder: "001".into(),
            entry: serde_json::Value::Null,
            sheets: Vec::new(),
            plot_s: None,
            state,
            attempt: 1,
            plotter: Some("p1".into()),
            sheets_done: 0,
            journal: None,
            error: None,
            history: Vec::new(),
            submitted: 0.0,
            ready: None,
            started: Some(1.0),
            finished: None,
            acked: None,
        }
    }

    fn plotter(heartbeat: f64, connected_since: f64) -> PlotterRecord {
        crate::model::tests::plotter("p1", heartbeat, connected_since)
    }

    #[test]
    fn a_redo_is_refused_while_the_plotter_may_still_be_drawing() {
        let j = job(JobState::Plotting);
        // drawing now
        let why = may_still_be_drawing(&j, Some(&plotter(99.5, 10.0)), 100.0, Some(10.0));
        assert!(why.is_some_and(|w| w.contains("drawing it now")));
        // unheard since a restart that no worker has reconnected from yet
        let why = may_still_be_drawing(&j, Some(&plotter(60.0, 10.0)), 100.0, None);
        assert!(why.is_some_and(|w| w.contains("may still be drawing")));
        // unheard for 6 s while the server is up: no longer fresh, but within the grace
        let why = may_still_be_drawing(&j, Some(&plotter(94.0, 10.0)), 100.0, Some(10.0));
        assert!(why.is_some_and(|w| w.contains("after 10 s")));
        // unheard for longer than the grace while the server was up: gone, redo allowed
        assert_eq!(
            may_still_be_drawing(&j, Some(&plotter(80.0, 10.0)), 100.0, Some(10.0)),
            None
        );
        // a finished job, or a plotter on another job, is not being drawn
        let p = plotter(99.5, 10.0);
        assert_eq!(
            may_still_be_drawing(&job(JobState::Done), Some(&p), 100.0, None),
            None
        );
        let mut other = p.clone();
        other.job = Some("b-r002".into());
        assert_eq!(may_still_be_drawing(&j, Some(&other), 100.0, None), None);
    }

    #[test]
    fn status_shows_a_silent_plotters_job_plotting_and_a_gone_ones_interrupted() {
        let silent = plotter_view(plotter(60.0, 10.0), 100.0, None);
        let v = job_view(job(JobState::Plotting), std::slice::from_ref(&silent));
        assert_eq!(v.state, JobState::Plotting);
        assert_eq!(v.silent_s, Some(40.0));
        assert_eq!(silent.state, PlotterState::Plotting);
        let gone = plotter_view(plotter(60.0, 10.0), 100.0, Some(10.0));
        assert_eq!(gone.state, PlotterState::Offline);
        let v = job_view(job(JobState::Plotting), std::slice::from_ref(&gone));
        assert_eq!(v.state, JobState::Interrupted);
    }
}
