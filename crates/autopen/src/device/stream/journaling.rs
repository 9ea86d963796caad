//! The journal as the streamer keeps it: written ahead of the lines sent, so that a
//! resume never misses a line the controller may have received.

use super::{JobLine, StreamOptions};
use crate::device::DeviceError;
use crate::device::grbl::{MachineState, Status};
use crate::device::journal::Journal;
use crate::device::sim::{Dialect, PenModel};
use std::path::PathBuf;
use std::sync::mpsc::{self, Receiver, Sender};
use std::sync::{Arc, Condvar, Mutex};

/// How many program lines past the next one to send a journal write reserves at first.
/// The next reservation is asked for once [`RESERVE_AGAIN`] of them are sent, so a
/// durable write happens every [`RESERVE_AGAIN`] lines and has the rest of the window
/// (192 lines: some 0.3 s of a fast page played at 8x, 2.5 s in real time) to reach the
/// disk before the streamer would wait for it. When a write still comes late (a disk
/// busy with others' writes can take a second to sync), the window doubles, up to
/// [`MAX_AHEAD`], so the writes keep ahead of the lines again. With a fixed 64-line
/// window asked again at its middle, the waits cost 3.8 % of a page's plot time at 8x.
/// A resume is no less exact for a longer window: a reservation never holds two lines
/// a resume could take for each other ([`clashes`]).
const RESERVE_AHEAD: usize = 256;

/// Lines of a reservation sent before the next one is asked for.
const RESERVE_AGAIN: usize = 64;

/// The longest window a reservation grows to, lines.
const MAX_AHEAD: usize = 8192;

/// Most seconds between syncs of the journal to the disk for status reports alone.
const SYNC_INTERVAL: f64 = 1.0;

/// Two positions closer than this on both X and Y are the same place for a resume (the
/// tolerance of [`resume_plan`]'s search), mm.
const NEAR: f64 = 0.01;

/// The journal as the streamer keeps it: the state in memory, the `sent` bound on disk,
/// and for each job line the earlier lines a resume could mistake it for. Writes go to a
/// [`Writer`] thread, so the streamer never waits for the disk between lines: the next
/// reservation is asked for while the lines of the current one go out, and a line waits
/// only when the journal on disk does not cover it yet.
pub(super) struct Journaling {
    pub(super) journal: Journal,
    writer: Writer,
    /// The `sent` bound of the last reservation asked for, and its write's number.
    requested: Option<(usize, u64)>,
    /// Link time of the last write, and of the last one synced to the disk.
    last_write: f64,
    last_sync: f64,
    /// Seconds between writes for status reports alone.
    interval: f64,
    /// Per job line: the latest earlier line (as program index + 1, 0 for the start of
    /// the program) ending at the same place with motion in between, if any.
    clash: Vec<Option<usize>>,
    /// Waits of a line for the disk, and their wall seconds.
    pub(super) waits: (usize, f64),
    /// Lines a reservation takes now: [`RESERVE_AHEAD`], doubled after each write that
    /// came late.
    ahead: usize,
}

impl Journaling {
    pub(super) fn new(
        path: PathBuf,
        journal: Journal,
        lines: &[JobLine],
        opts: &StreamOptions,
    ) -> Journaling {
        Journaling {
            journal,
            writer: Writer::spawn(path),
            requested: None,
            last_write: f64::NEG_INFINITY,
            last_sync: f64::NEG_INFINITY,
            interval: opts.journal_interval,
            clash: clashes(lines, opts.pen.model, opts.dialect),
            waits: (0, 0.0),
            ahead: RESERVE_AHEAD,
        }
    }

    /// Write the journal now, durably, and wait until it is on the disk.
    pub(super) fn write(&mut self, now: f64) -> Result<(), DeviceError> {
        let seq = self.writer.submit(self.journal.clone(), true);
        self.last_write = now;
        self.last_sync = now;
        self.writer.wait(seq)
    }

    /// Write the journal for a status report, without waiting: atomically, and synced to
    /// the disk at most every [`SYNC_INTERVAL`] seconds (a killed sender loses nothing
    /// either way; a crash of the computer at most that much of the positions).
    fn write_status(&mut self, now: f64) -> Result<(), DeviceError> {
        self.writer.failed()?;
        let sync = now - self.last_sync >= SYNC_INTERVAL;
        self.writer.submit(self.journal.clone(), sync);
        self.last_write = now;
        if sync {
            self.last_sync = now;
        }
        Ok(())
    }

    /// Make sure the journal on disk covers job line `k` before it is sent: when it does
    /// not, reserve up to the window's lines further (stopping before any line a
    /// resume could mistake for an earlier one of the window) and wait for the write.
    /// Once [`RESERVE_AGAIN`] lines into a reservation the next one is asked for ahead,
    /// off the path of the lines. False when line `k` itself cannot be reserved until more lines
    /// are acknowledged (unless `force`: nothing is in flight, so waiting would wait
    /// forever).
    pub(super) fn cover(
        &mut self,
        lines: &[JobLine],
        k: usize,
        force: bool,
        now: f64,
    ) -> Result<bool, DeviceError> {
        let Some(idx) = lines[k].index else {
            return Ok(true);
        };
        if self.writer.durable().is_some_and(|r| r >= idx) {
            self.reserve_ahead(lines, k, idx, now)?;
            return Ok(true);
        }
        if let Some((hi, seq)) = self.requested.filter(|&(hi, _)| hi >= idx) {
            // asked for ahead, not on the disk yet: the one wait on the path, and the
            // sign that the window is too short for this disk
            if !self.writer.done(seq) {
                self.ahead = (self.ahead * 2).min(MAX_AHEAD);
            }
            self.wait(seq)?;
            debug_assert!(self.writer.durable().is_some_and(|r| r >= hi));
            return Ok(true);
        }
        let Some(hi) = self.reservation(lines, k, idx, force) else {
            return Ok(false);
        };
        let seq = self.request(hi, now);
        self.wait(seq)?;
        Ok(true)
    }

    /// Wait for write `seq`, counting the wait (when there is one) in [`Self::waits`].
    fn wait(&mut self, seq: u64) -> Result<(), DeviceError> {
        if self.writer.done(seq) {
            return self.writer.failed();
        }
        let t = std::time::Instant::now();
        let r = self.writer.wait(seq);
        self.waits.0 += 1;
        self.waits.1 += t.elapsed().as_secs_f64();
        r
    }

    /// [`RESERVE_AGAIN`] lines into the reservation on disk, and none pending: ask for the
    /// next one now (from line `k` on), so it is on the disk before the lines reach its
    /// end.
    fn reserve_ahead(
        &mut self,
        lines: &[JobLine],
        k: usize,
        idx: usize,
        now: f64,
    ) -> Result<(), DeviceError> {
        self.writer.failed()?;
        let Some((hi, seq)) = self.requested else {
            return Ok(());
        };
        let pending = !self.writer.done(seq);
        if pending || hi >= idx + (self.ahead - RESERVE_AGAIN) {
            return Ok(());
        }
        if let Some(next) = self.reservation(lines, k, idx, false).filter(|&n| n > hi) {
            self.request(next, now);
        }
        Ok(())
    }

    /// The `sent` bound a reservation from job line `k` (program line `idx`) may take, or
    /// `None` when line `k` cannot be reserved yet (and `force` is not given).
    fn reservation(&self, lines: &[JobLine], k: usize, idx: usize, force: bool) -> Option<usize> {
        // a resume searches from the last acknowledged line on
        let from = self.journal.acked.map_or(0, |a| a + 1);
        let safe = |j: usize| self.clash[j].is_none_or(|c| c < from);
        if !safe(k) && !force {
            return None;
        }
        let mut hi = idx;
        for (j, l) in lines.iter().enumerate().skip(k + 1).take(self.ahead) {
            if !safe(j) {
                break;
            }
            if let Some(i) = l.index {
                hi = i;
            }
        }
        Some(hi)
    }

    /// Ask the writer for a synced write reserving up to `hi`; the write's number.
    fn request(&mut self, hi: usize, now: f64) -> u64 {
        self.journal.sent = Some(hi);
        let seq = self.writer.submit(self.journal.clone(), true);
        self.requested = Some((hi, seq));
        self.last_write = now;
        self.last_sync = now;
        seq
    }

    /// Note an acknowledged program line (written with the next write).
    pub(super) fn acked(&mut self, l: &JobLine) {
        if let Some(idx) = l.index {
            self.journal.acked = Some(idx);
            self.journal.acked_file_line = Some(l.file_line);
        }
    }

    /// Note a status report: Idle means every acknowledged line was executed, and its
    /// position is where a resume after a power loss goes on from. Written at once
    /// (at most every `interval` seconds), so that only the motion after the last report
    /// can be drawn twice.
    pub(super) fn status(
        &mut self,
        s: &Status,
        wco: [f64; 3],
        now: f64,
    ) -> Result<(), DeviceError> {
        if s.state == Some(MachineState::Idle) {
            self.journal.done = self.journal.acked;
        }
        if let Some(p) = s
            .work_position(wco)
            .filter(|p| p.iter().all(|v| v.is_finite()))
        {
            self.journal.seen = Some(p);
        }
        if now - self.last_write >= self.interval {
            self.write_status(now)?;
        }
        Ok(())
    }
}

/// For each job line, the latest earlier line (program index + 1; 0 for the program's
/// start) that ends at the same place on the page (within [`NEAR`]) with motion in
/// between: a window of lines holding both would let a resume take one for the other.
/// Lines the streamer adds (a resume's preamble) count as the program line before the
/// first program line of the job.
fn clashes(lines: &[JobLine], pen: PenModel, dialect: Dialect) -> Vec<Option<usize>> {
    use std::collections::HashMap;
    let texts: Vec<String> = lines.iter().map(|l| l.text.clone()).collect();
    let tracked = crate::device::sim::interp::track(&texts, pen, dialect);
    let cell = |p: [f64; 3]| ((p[0] / NEAR).floor() as i64, (p[1] / NEAR).floor() as i64);
    // per cell: (group, key) of the latest line ending there, and the latest key of
    // another group
    type Cells = HashMap<(i64, i64), ((usize, usize), Option<usize>)>;
    let mut cells: Cells = HashMap::new();
    let insert = |cells: &mut Cells, c: (i64, i64), group: usize, key: usize| {
        let e = cells.entry(c).or_insert(((group, key), None));
        if e.0.0 != group {
            e.1 = Some(e.0.1);
        }
        e.0 = (group, key);
    };
    let first = lines.iter().find_map(|l| l.index);
    let mut key = first.unwrap_or(0);
    let mut group = 0usize;
    let mut prev = [0.0; 3];
    if first == Some(0) {
        insert(&mut cells, cell(prev), group, 0);
    }
    let mut out = Vec::with_capacity(lines.len());
    for (l, t) in lines.iter().zip(&tracked) {
        let p = t.work;
        if (p[0] - prev[0]).abs() >= NEAR || (p[1] - prev[1]).abs() >= NEAR {
            group += 1;
        }
        prev = p;
        if let Some(i) = l.index {
            key = i + 1;
        }
        let (cx, cy) = cell(p);
        let mut worst: Option<usize> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                if let Some(&((g, k), other)) = cells.get(&(cx + dx, cy + dy)) {
                    let c = if g != group { Some(k) } else { other };
                    worst = worst.max(c);
                }
            }
        }
        out.push(worst);
        insert(&mut cells, (cx, cy), group, key);
    }
    out
}

/// What the writer thread has done, shared with the streamer.
#[derive(Default)]
struct Done {
    /// Number of the last write finished.
    seq: u64,
    /// The `sent` bound of the last write synced to the disk.
    durable: Option<usize>,
    /// The first write that failed, and why.
    error: Option<String>,
}

type Shared = Arc<(Mutex<Done>, Condvar)>;

/// A thread that writes journal snapshots in order, each atomically (synced when asked):
/// when several are waiting it writes only the latest (every field of a journal only
/// grows during a run), synced if any of them asked to be.
struct Writer {
    path: PathBuf,
    tx: Option<Sender<(u64, Journal, bool)>>,
    shared: Shared,
    handle: Option<std::thread::JoinHandle<()>>,
    seq: u64,
}

impl Writer {
    fn spawn(path: PathBuf) -> Writer {
        let (tx, rx) = mpsc::channel();
        let shared: Shared = Arc::default();
        let (p, sh) = (path.clone(), shared.clone());
        let handle = std::thread::Builder::new()
            .name("journal".into())
            .spawn(move || write_loop(&p, &rx, &sh))
            .ok();
        Writer {
            path,
            tx: Some(tx),
            shared,
            handle,
            seq: 0,
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Done> {
        self.shared.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Queue a snapshot; its write's number. Without a thread (it could not be
    /// started) the write is made at once.
    fn submit(&mut self, journal: Journal, sync: bool) -> u64 {
        self.seq += 1;
        let seq = self.seq;
        let unsent = match (&self.tx, &self.handle) {
            (Some(tx), Some(_)) => tx.send((seq, journal, sync)).err().map(|e| e.0),
            _ => Some((seq, journal, sync)),
        };
        if let Some((seq, journal, sync)) = unsent {
            let r = journal.save(&self.path, sync);
            finish_write(&self.shared, seq, &journal, sync, r);
        }
        seq
    }

    /// Wait until write `seq` is done; its error, or an earlier one.
    fn wait(&self, seq: u64) -> Result<(), DeviceError> {
        let mut d = self.lock();
        while d.seq < seq && d.error.is_none() {
            d = self.shared.1.wait(d).unwrap_or_else(|e| e.into_inner());
        }
        drop(d);
        self.failed()
    }

    /// Whether write `seq` is done.
    fn done(&self, seq: u64) -> bool {
        self.lock().seq >= seq
    }

    /// The `sent` bound synced to the disk.
    fn durable(&self) -> Option<usize> {
        self.lock().durable
    }

    /// The error of a write that failed, if one did.
    fn failed(&self) -> Result<(), DeviceError> {
        match &self.lock().error {
            Some(m) => Err(DeviceError::Journal {
                path: self.path.clone(),
                message: m.clone(),
            }),
            None => Ok(()),
        }
    }
}

impl Drop for Writer {
    /// Let the thread write what is queued, then end it.
    fn drop(&mut self) {
        self.tx = None;
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// The writer thread: take the snapshots in order, write the latest of those waiting.
fn write_loop(path: &std::path::Path, rx: &Receiver<(u64, Journal, bool)>, shared: &Shared) {
    while let Ok(first) = rx.recv() {
        let (mut seq, mut journal, mut sync) = first;
        while let Ok((s, j, y)) = rx.try_recv() {
            (seq, journal) = (s, j);
            sync |= y;
        }
        let r = journal.save(path, sync);
        finish_write(shared, seq, &journal, sync, r);
    }
}

/// Record that write `seq` is done (with its result) and wake whoever waits for it.
fn finish_write(
    shared: &Shared,
    seq: u64,
    journal: &Journal,
    sync: bool,
    result: Result<(), DeviceError>,
) {
    let mut d = shared.0.lock().unwrap_or_else(|e| e.into_inner());
    match result {
        Err(e) => {
            let m = match e {
                DeviceError::Journal { message, .. } => message,
                other => other.to_string(),
            };
            d.error.get_or_insert(m);
        }
        Ok(()) if sync => d.durable = d.durable.max(journal.sent),
        Ok(()) => {}
    }
    d.seq = d.seq.max(seq);
    drop(d);
    shared.1.notify_all();
}
