//! `fleet status` (every plotter, every job, totals) and `fleet redo` (a spoiled or
//! interrupted job back on the queue, from scratch, for fresh paper).

use super::model::{JobRecord, JobState, PlotterRecord, PlotterState};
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
    /// What it does now: the record's state, or offline when its heartbeat is old.
    pub state: PlotterState,
    /// Seconds since its last heartbeat.
    pub age_s: f64,
}

/// A job as `fleet status` shows it.
#[derive(Clone, Debug)]
pub struct JobView {
    /// Its record.
    pub record: JobRecord,
    /// Its state; a job plotting on a plotter that went offline shows as interrupted.
    pub state: JobState,
    /// Percent plotted and seconds left, while plotting.
    pub progress: Option<(f64, Option<f64>)>,
}

/// The whole fleet at one moment.
#[derive(Clone, Debug)]
pub struct FleetStatus {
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
    let now = unix_now();
    let plotters: Vec<PlotterView> = fleet
        .all_plotters()
        .await?
        .into_iter()
        .map(|record| PlotterView {
            state: if record.alive(now) {
                record.state
            } else {
                PlotterState::Offline
            },
            age_s: (now - record.heartbeat).max(0.0),
            record,
        })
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
        plotters,
        jobs,
        totals,
        done_last_hour,
        done_per_hour,
    })
}

/// A job's view: a plotting job whose plotter is offline (or on another job) is
/// interrupted; a plotting one shows its plotter's percent and ETA.
fn job_view(record: JobRecord, plotters: &[PlotterView]) -> JobView {
    let owner = record
        .plotter
        .as_ref()
        .and_then(|n| plotters.iter().find(|p| &p.record.name == n));
    let mut state = record.state;
    let mut progress = None;
    if state == JobState::Plotting {
        match owner {
            Some(p)
                if p.state != PlotterState::Offline
                    && p.record.job.as_deref() == Some(record.id.as_str()) =>
            {
                progress = Some((p.record.percent, p.record.eta_s));
            }
            _ => state = JobState::Interrupted,
        }
    }
    JobView {
        record,
        state,
        progress,
    }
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

/// Put a job back on the queue from scratch (next attempt, no plotter, nothing done):
/// for an interrupted, failed or done job (a spoiled card), or a plotting one whose
/// plotter is offline. A queued job, or one plotting on a live plotter, is refused.
pub async fn redo_job(fleet: &Fleet, id: &str, inline_max: usize) -> Result<JobRecord, FleetError> {
    if !super::model::valid_job_id(id) {
        return Err(FleetError::NoSuchJob { job: id.into() });
    }
    let now = unix_now();
    let live = match fleet.job(id).await? {
        None => return Err(FleetError::NoSuchJob { job: id.into() }),
        Some(v) => match &v.record.plotter {
            Some(p) => fleet.plotter(p).await?.is_some_and(|r| {
                r.alive(now) && r.job.as_deref() == Some(id) && v.record.state == JobState::Plotting
            }),
            None => false,
        },
    };
    let mut refusal = None;
    let updated = fleet
        .update_job(id, |r| {
            refusal = match r.state {
                JobState::Queued => Some("is queued already".to_string()),
                JobState::Plotting if live => Some(format!(
                    "is plotting on {} (stop that worker first)",
                    r.plotter.as_deref().unwrap_or("a plotter")
                )),
                _ => None,
            };
            if refusal.is_some() {
                return None;
            }
            let mut n = r.clone();
            n.note(format!("{} → redo", r.state.name()));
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
pub fn redo(nats: &NatsOptions, id: &str, inline_max: usize) -> Result<JobRecord, FleetError> {
    super::runtime()?.block_on(async {
        let fleet = Fleet::open(nats::connect(nats).await?, QueueSettings::default()).await?;
        redo_job(&fleet, id, inline_max).await
    })
}
