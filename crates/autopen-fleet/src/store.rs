//! The fleet's resources on the server (work queue, job and plotter buckets, G-code
//! store), created on first use, and the compare-and-set updates of job records.

use super::model::{JobMessage, JobRecord, PlotterRecord};
use super::nats::Connection;
use super::{FleetError, names};
use async_nats::jetstream::{self, consumer, kv, object_store, stream};
use futures_util::StreamExt;
use std::time::Duration;
use tokio::io::AsyncReadExt;

/// How the queue is set up when it is first created.
#[derive(Clone, Copy, Debug)]
pub struct QueueSettings {
    /// Seconds a worker has to ack (or say it is still working) before the queue
    /// redelivers its job: workers say so every quarter of this while they have a job.
    pub ack_wait: f64,
}

impl Default for QueueSettings {
    fn default() -> Self {
        QueueSettings { ack_wait: 30.0 }
    }
}

/// The fleet on one server.
#[derive(Clone)]
pub struct Fleet {
    /// The connection.
    pub conn: Connection,
    /// The JetStream context.
    pub js: jetstream::Context,
    /// Job records.
    pub jobs: kv::Store,
    /// Plotter records.
    pub plotters: kv::Store,
    /// The sheets' G-code.
    pub objects: object_store::ObjectStore,
    /// The work queue's one consumer.
    pub consumer: consumer::PullConsumer,
    /// Its ack wait, seconds (as the server has it).
    pub ack_wait: f64,
}

/// A job record with the revision it was read at.
#[derive(Clone, Debug)]
pub struct Versioned {
    /// The record.
    pub record: JobRecord,
    /// Its KV revision.
    pub revision: u64,
}

impl Fleet {
    /// Open the fleet's resources, creating those that do not exist yet.
    pub async fn open(conn: Connection, q: QueueSettings) -> Result<Fleet, FleetError> {
        let js = jetstream::new(conn.client.clone());
        let queue = js
            .get_or_create_stream(stream::Config {
                name: names::STREAM.into(),
                subjects: vec![format!("{}.>", names::SUBJECT_PREFIX)],
                retention: stream::RetentionPolicy::WorkQueue,
                storage: stream::StorageType::File,
                ..Default::default()
            })
            .await
            .map_err(|e| queue_error(&conn, e))?;
        let consumer: consumer::PullConsumer = queue
            .get_or_create_consumer(
                names::CONSUMER,
                consumer::pull::Config {
                    durable_name: Some(names::CONSUMER.into()),
                    ack_policy: consumer::AckPolicy::Explicit,
                    ack_wait: Duration::from_secs_f64(q.ack_wait.max(0.5)),
                    max_deliver: -1,
                    max_ack_pending: 10_000,
                    ..Default::default()
                },
            )
            .await
            .map_err(|e| conn.error("the job queue's consumer", e))?;
        let ack_wait = consumer.cached_info().config.ack_wait.as_secs_f64();
        let jobs = bucket(&conn, &js, names::JOBS, "autopen job records").await?;
        let plotters = bucket(&conn, &js, names::PLOTTERS, "autopen plotter heartbeats").await?;
        let objects = match js.get_object_store(names::OBJECTS).await {
            Ok(o) => o,
            Err(_) => js
                .create_object_store(object_store::Config {
                    bucket: names::OBJECTS.into(),
                    description: Some("autopen G-code of fleet jobs".into()),
                    storage: stream::StorageType::File,
                    ..Default::default()
                })
                .await
                .map_err(|e| conn.error("the G-code store", e))?,
        };
        Ok(Fleet {
            conn,
            js,
            jobs,
            plotters,
            objects,
            consumer,
            ack_wait,
        })
    }

    /// The error for a failed request about `what`.
    pub fn error(&self, what: &str, e: impl std::fmt::Display) -> FleetError {
        self.conn.error(what, e)
    }

    /// A job's record, if it exists.
    pub async fn job(&self, id: &str) -> Result<Option<Versioned>, FleetError> {
        let entry = self
            .jobs
            .entry(id)
            .await
            .map_err(|e| self.error(&format!("reading job {id}"), e))?;
        let Some(entry) = entry else { return Ok(None) };
        if entry.operation != kv::Operation::Put {
            return Ok(None);
        }
        let record: JobRecord =
            serde_json::from_slice(&entry.value).map_err(|e| FleetError::Job {
                job: id.into(),
                message: format!("its record on the server is unreadable: {e}"),
            })?;
        Ok(Some(Versioned {
            record,
            revision: entry.revision,
        }))
    }

    /// Change a job's record by compare-and-set: `change` gets the current record and
    /// returns the new one, or `None` to leave it (then the current record is returned as
    /// the error's subject, `Ok(Err(current))`). Retried when another writer came first.
    pub async fn update_job(
        &self,
        id: &str,
        mut change: impl FnMut(&JobRecord) -> Option<JobRecord>,
    ) -> Result<Result<Versioned, JobRecord>, FleetError> {
        loop {
            let Some(current) = self.job(id).await? else {
                return Err(FleetError::NoSuchJob { job: id.into() });
            };
            let Some(next) = change(&current.record) else {
                return Ok(Err(current.record));
            };
            let bytes = serde_json::to_vec(&next)
                .map_err(|e| FleetError::Plotter(format!("job {id}: {e}")))?;
            match self.jobs.update(id, bytes.into(), current.revision).await {
                Ok(revision) => {
                    return Ok(Ok(Versioned {
                        record: next,
                        revision,
                    }));
                }
                Err(e) if e.kind() == kv::UpdateErrorKind::WrongLastRevision => continue,
                Err(e) => return Err(self.error(&format!("updating job {id}"), e)),
            }
        }
    }

    /// Create a job's record; `Ok(false)` when one exists already.
    pub async fn create_job(&self, record: &JobRecord) -> Result<bool, FleetError> {
        let bytes = serde_json::to_vec(record)
            .map_err(|e| FleetError::Plotter(format!("job {}: {e}", record.id)))?;
        match self.jobs.create(&record.id, bytes.into()).await {
            Ok(_) => Ok(true),
            Err(e) if e.kind() == kv::CreateErrorKind::AlreadyExists => Ok(false),
            Err(e) => Err(self.error(&format!("creating job {}", record.id), e)),
        }
    }

    /// Put a job on the queue (the message id makes a repeat within the server's
    /// duplicate window a no-op; later repeats are harmless, since only one worker can
    /// claim the job).
    pub async fn enqueue(&self, msg: &JobMessage, batch: &str) -> Result<(), FleetError> {
        let bytes = serde_json::to_vec(msg)
            .map_err(|e| FleetError::Plotter(format!("job {}: {e}", msg.job)))?;
        let subject = format!("{}.{batch}", names::SUBJECT_PREFIX);
        let what = format!("queueing job {}", msg.job);
        let publish = jetstream::message::PublishMessage::build()
            .payload(bytes.into())
            .message_id(format!("{}#{}", msg.job, msg.attempt));
        self.js
            .send_publish(subject, publish)
            .await
            .map_err(|e| self.error(&what, e))?
            .await
            .map_err(|e| self.error(&what, e))?;
        Ok(())
    }

    /// Every job record.
    pub async fn all_jobs(&self) -> Result<Vec<JobRecord>, FleetError> {
        let keys = self.keys(&self.jobs, "listing jobs").await?;
        let mut out = Vec::with_capacity(keys.len());
        for k in keys {
            if let Some(v) = self.job(&k).await? {
                out.push(v.record);
            }
        }
        out.sort_by(|a, b| (&a.batch, a.row).cmp(&(&b.batch, b.row)));
        Ok(out)
    }

    /// A plotter's record.
    pub async fn plotter(&self, name: &str) -> Result<Option<PlotterRecord>, FleetError> {
        let v = self
            .plotters
            .get(name)
            .await
            .map_err(|e| self.error(&format!("reading plotter {name}"), e))?;
        Ok(v.and_then(|b| serde_json::from_slice(&b).ok()))
    }

    /// Write a plotter's record.
    pub async fn put_plotter(&self, p: &PlotterRecord) -> Result<(), FleetError> {
        let bytes = serde_json::to_vec(p)
            .map_err(|e| FleetError::Plotter(format!("plotter {}: {e}", p.name)))?;
        self.plotters
            .put(&p.name, bytes.into())
            .await
            .map_err(|e| self.error(&format!("writing plotter {}", p.name), e))?;
        Ok(())
    }

    /// Every plotter record.
    pub async fn all_plotters(&self) -> Result<Vec<PlotterRecord>, FleetError> {
        let keys = self.keys(&self.plotters, "listing plotters").await?;
        let mut out = Vec::new();
        for k in keys {
            if let Some(p) = self.plotter(&k).await? {
                out.push(p);
            }
        }
        out.sort_by(|a, b| a.name.cmp(&b.name));
        Ok(out)
    }

    async fn keys(&self, store: &kv::Store, what: &str) -> Result<Vec<String>, FleetError> {
        let mut keys = store.keys().await.map_err(|e| self.error(what, e))?;
        let mut out = Vec::new();
        while let Some(k) = keys.next().await {
            out.push(k.map_err(|e| self.error(what, e))?);
        }
        Ok(out)
    }

    /// Store a sheet's G-code.
    pub async fn put_gcode(&self, object: &str, text: &str) -> Result<(), FleetError> {
        let mut data = text.as_bytes();
        self.objects
            .put(object, &mut data)
            .await
            .map_err(|e| self.error(&format!("storing {object}"), e))?;
        Ok(())
    }

    /// Read a sheet's G-code.
    pub async fn get_gcode(&self, object: &str) -> Result<String, FleetError> {
        let what = format!("reading {object}");
        let mut obj = self
            .objects
            .get(object)
            .await
            .map_err(|e| self.error(&what, e))?;
        let mut bytes = Vec::new();
        obj.read_to_end(&mut bytes)
            .await
            .map_err(|e| self.error(&what, e))?;
        String::from_utf8(bytes).map_err(|_| self.error(&what, "not UTF-8 text"))
    }
}

/// The first request to JetStream failed: without JetStream the server does not
/// answer its API at all ("no responders"), unless the user lacks rights to it.
fn queue_error(conn: &Connection, e: impl std::fmt::Display) -> FleetError {
    let text = e.to_string().to_ascii_lowercase();
    let forbidden = conn.violation.lock().map(|v| v.is_some()).unwrap_or(false);
    if !forbidden && (text.contains("not enabled") || text.contains("no responders")) {
        FleetError::NoJetStream {
            server: conn.server.clone(),
        }
    } else {
        conn.error("the job queue", e)
    }
}

/// A KV bucket, created when missing. Its stream is made here with the settings the
/// client would use (`KV_<bucket>`, rollups, direct get, discard new): the client's own
/// `create_key_value` first reads the account info in a form only servers from 2.10 on
/// send, and Debian's server is 2.9.
async fn bucket(
    conn: &Connection,
    js: &jetstream::Context,
    name: &str,
    description: &str,
) -> Result<kv::Store, FleetError> {
    if let Ok(s) = js.get_key_value(name).await {
        return Ok(s);
    }
    js.get_or_create_stream(stream::Config {
        name: format!("KV_{name}"),
        description: Some(description.into()),
        subjects: vec![format!("$KV.{name}.>")],
        max_messages_per_subject: 1,
        storage: stream::StorageType::File,
        allow_rollup: true,
        deny_delete: true,
        allow_direct: true,
        num_replicas: 1,
        discard: stream::DiscardPolicy::New,
        ..Default::default()
    })
    .await
    .map_err(|e| conn.error(&format!("the bucket {name}"), e))?;
    js.get_key_value(name)
        .await
        .map_err(|e| conn.error(&format!("the bucket {name}"), e))
}
