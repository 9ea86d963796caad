//! The journal as the streamer keeps it: written ahead of the lines sent, so that a
//! resume never misses a line the controller may have received.

use super::{JobLine, StreamOptions};
use crate::device::DeviceError;
use crate::device::grbl::{MachineState, Status};
use crate::device::journal::Journal;
use crate::device::sim::{Dialect, PenModel};
use std::path::PathBuf;

/// How many program lines past the next one to send a journal write reserves: enough
/// that the journal is written once every few dozen lines, few enough that the window a
/// resume searches stays short.
const RESERVE_AHEAD: usize = 64;

/// Most seconds between syncs of the journal to the disk for status reports alone.
const SYNC_INTERVAL: f64 = 1.0;

/// Two positions closer than this on both X and Y are the same place for a resume (the
/// tolerance of [`resume_plan`]'s search), mm.
const NEAR: f64 = 0.01;

/// The journal as the streamer keeps it: the state in memory, the `sent` bound on disk,
/// and for each job line the earlier lines a resume could mistake it for.
pub(super) struct Journaling {
    path: PathBuf,
    pub(super) journal: Journal,
    /// The `sent` bound on disk: lines up to it may go out without writing again.
    reserved: Option<usize>,
    /// Link time of the last write, and of the last one synced to the disk.
    last_write: f64,
    last_sync: f64,
    /// Seconds between writes for status reports alone.
    interval: f64,
    /// Per job line: the latest earlier line (as program index + 1, 0 for the start of
    /// the program) ending at the same place with motion in between, if any.
    clash: Vec<Option<usize>>,
}

impl Journaling {
    pub(super) fn new(
        path: PathBuf,
        journal: Journal,
        lines: &[JobLine],
        opts: &StreamOptions,
    ) -> Journaling {
        Journaling {
            path,
            journal,
            reserved: None,
            last_write: f64::NEG_INFINITY,
            last_sync: f64::NEG_INFINITY,
            interval: opts.journal_interval,
            clash: clashes(lines, opts.pen.model, opts.dialect),
        }
    }

    /// Write the journal now (durably).
    pub(super) fn write(&mut self, now: f64) -> Result<(), DeviceError> {
        self.journal.write(&self.path)?;
        self.last_write = now;
        self.last_sync = now;
        Ok(())
    }

    /// Write the journal now for a status report: atomically, and synced to the disk
    /// at most every [`SYNC_INTERVAL`] seconds (a killed sender loses nothing either
    /// way; a crash of the computer at most that much of the positions).
    fn write_status(&mut self, now: f64) -> Result<(), DeviceError> {
        let sync = now - self.last_sync >= SYNC_INTERVAL;
        self.journal.save(&self.path, sync)?;
        self.last_write = now;
        if sync {
            self.last_sync = now;
        }
        Ok(())
    }

    /// Make sure the journal on disk covers job line `k` before it is sent: when it does
    /// not, reserve up to [`RESERVE_AHEAD`] lines further (stopping before any line a
    /// resume could mistake for an earlier one of the window) and write. False when line
    /// `k` itself cannot be reserved until more lines are acknowledged (unless `force`:
    /// nothing is in flight, so waiting would wait forever).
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
        if self.reserved.is_some_and(|r| r >= idx) {
            return Ok(true);
        }
        // a resume searches from the last acknowledged line on
        let from = self.journal.acked.map_or(0, |a| a + 1);
        let safe = |j: usize| self.clash[j].is_none_or(|c| c < from);
        if !safe(k) && !force {
            return Ok(false);
        }
        let mut hi = idx;
        for (j, l) in lines.iter().enumerate().skip(k + 1).take(RESERVE_AHEAD) {
            if !safe(j) {
                break;
            }
            if let Some(i) = l.index {
                hi = i;
            }
        }
        self.journal.sent = Some(hi);
        self.write(now)?;
        self.reserved = Some(hi);
        Ok(true)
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
