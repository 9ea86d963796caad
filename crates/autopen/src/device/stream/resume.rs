//! Where and how an interrupted job continues: the resume point from the journal and
//! the machine's position, the preamble that restores the state, and the resumed run.

use super::handshake::connect;
use super::{JobLine, PenCommands, Progress, StreamOptions, StreamReport, stream};
use crate::device::DeviceError;
use crate::device::journal::Journal;
use crate::device::link::LineReader;
use crate::device::link::Link;
use crate::device::sim::Dialect;
use std::path::PathBuf;

/// How to continue an interrupted job.
#[derive(Clone, Debug, PartialEq)]
pub struct ResumePlan {
    /// Index of the first program line still to send.
    pub start: usize,
    /// Lines that restore the state first: pen up, units, distance mode, travel to the
    /// resume point, pen as it was, motion mode and feed.
    pub preamble: Vec<String>,
    /// How the resume point was found.
    pub how: String,
    /// Where the preamble takes the head (work coordinates, mm), when it travels.
    pub at: Option<[f64; 3]>,
}

fn fmt_num(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// Where to resume `program` (its lines' texts) given the journal and the machine's work
/// position now (from a status report), or `None` when the position is unknown (power
/// loss), in which case the last acknowledged line is taken.
///
/// After a disconnect the controller executes every line it received, which is some
/// line between the last acknowledged and the last sent; the latest of those whose end
/// point is where the machine stands is the last one executed. Lines in between that
/// do not move only change modal state, which the preamble restores anyway.
pub fn resume_plan(
    program: &[String],
    journal: &Journal,
    work_position: Option<[f64; 3]>,
    pen: &PenCommands,
    dialect: Dialect,
) -> ResumePlan {
    let tracked = crate::device::sim::interp::track(program, pen.model, dialect);
    let hi = journal.sent.or(journal.acked);
    // without a position: the last line known executed (nothing skipped; at worst a few
    // moves drawn again)
    let mut done: Option<usize> = journal.done;
    let mut how = match journal.done {
        Some(i) => format!(
            "after program line {}, the last one known executed (machine position unknown)",
            i + 1
        ),
        None => "from the beginning (machine position unknown)".into(),
    };
    let found = match (work_position, hi) {
        (Some(p), Some(hi)) => last_line_ending_at(&tracked, journal, p, hi),
        _ => None,
    };
    match found {
        Some(Some(i)) => {
            done = Some(i);
            how = format!(
                "after program line {} (the machine stands at its end point)",
                i + 1
            );
        }
        Some(None) => done = None,
        None if work_position.is_some() && hi.is_some() => {
            how.push_str("; the machine stands at no line's end point (power loss?)");
        }
        None => {}
    }
    // Position unknown (power loss): go on from where the last status report saw the
    // head, on the first line after the last one known executed whose move passes there.
    if found.is_none()
        && let (Some(seen), Some(hi)) = (journal.seen, hi)
        && let Some(plan) = resume_mid_move(&tracked, done, seen, hi, pen)
    {
        return plan;
    }
    let start = done.map_or(0, |d| d + 1);
    let Some(d) = done else {
        return ResumePlan {
            start,
            preamble: Vec::new(),
            how,
            at: None,
        };
    };
    let mut plan = preamble_at(&tracked[d], tracked[d].work, pen);
    plan.start = start;
    plan.how = how;
    plan
}

/// With the controller's state kept, it executed every line it received: the last one
/// lies between the last acknowledged and the last (possibly) sent (`hi`), and the
/// streamer reserved no window where two such lines end at the same place with motion
/// between. `Some(Some(i))`: line `i` ends where the machine stands (`p`); `Some(None)`:
/// nothing was executed (the machine stands at the start); `None`: no line ends there.
fn last_line_ending_at(
    tracked: &[crate::device::sim::interp::Tracked],
    journal: &Journal,
    p: [f64; 3],
    hi: usize,
) -> Option<Option<usize>> {
    let from = journal.acked.or(journal.done).unwrap_or(0);
    let near = |w: [f64; 3]| (0..2).all(|k| (w[k] - p[k]).abs() < 0.01);
    let last = hi.min(tracked.len().saturating_sub(1));
    if let Some(i) = (from..=last).rev().find(|&i| near(tracked[i].work)) {
        return Some(Some(i));
    }
    (journal.acked.is_none() && near([0.0; 3])).then_some(None)
}

/// The resume from where the last status report saw the head (`seen`), on the first line
/// after `done` (up to `hi`) whose straight move passes there or starts there; `None`
/// when no such line is found.
fn resume_mid_move(
    tracked: &[crate::device::sim::interp::Tracked],
    done: Option<usize>,
    seen: [f64; 3],
    hi: usize,
    pen: &PenCommands,
) -> Option<ResumePlan> {
    let first = done.map_or(1, |d| d + 1).max(1);
    let last = hi.min(tracked.len().saturating_sub(1));
    let on_move = |i: usize| {
        let (a, b) = (tracked[i - 1].work, tracked[i].work);
        // mid-move only for absolute straight moves (a relative move from elsewhere
        // would end elsewhere)
        let linear = matches!(tracked[i].modal.motion, 0 | 1) && tracked[i].modal.absolute;
        let d = point_segment_distance_3(seen, a, b);
        (linear && d < 0.01) || dist3(seen, a) < 0.01
    };
    let i = (first..=last).find(|&i| on_move(i))?;
    let mut plan = preamble_at(&tracked[i - 1], seen, pen);
    plan.start = i;
    plan.how = format!(
        "at program line {}, from X{} Y{} where the last status report saw the head \
         (machine position unknown: the motion since that report is drawn again)",
        i + 1,
        fmt_num(seen[0]),
        fmt_num(seen[1])
    );
    Some(plan)
}

/// Distance between two points, mm.
fn dist3(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Distance from `p` to the segment from `a` to `b`, mm.
fn point_segment_distance_3(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let ap = [p[0] - a[0], p[1] - a[1], p[2] - a[2]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2];
    let t = if len2 > 0.0 {
        ((ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist3(p, [a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2]])
}

/// The lines that restore the state `st` (after some program line) with the head at
/// `at` (work coordinates): pen up, units, absolute mode, travel, the pen as it was, the
/// motion mode and feed, relative mode if it was on. `start` and `how` are left empty.
fn preamble_at(
    st: &crate::device::sim::interp::Tracked,
    at: [f64; 3],
    pen: &PenCommands,
) -> ResumePlan {
    let mut pre: Vec<String> = pen.up.clone();
    let u = if st.modal.metric { 1.0 } else { 25.4 };
    pre.push(if st.modal.metric { "G21" } else { "G20" }.into());
    pre.push("G90".into());
    pre.push(format!(
        "G0 X{} Y{}",
        fmt_num(at[0] / u),
        fmt_num(at[1] / u)
    ));
    if st.pen_down {
        pre.extend(pen.down.iter().cloned());
    }
    let motion = match st.modal.motion {
        0 => "G0",
        1 => "G1",
        2 => "G2",
        3 => "G3",
        _ => "G80",
    };
    match st.modal.feed {
        Some(f) => pre.push(format!("{motion} F{}", fmt_num(f / u))),
        None => pre.push(motion.into()),
    }
    if !st.modal.absolute {
        pre.push("G91".into());
    }
    ResumePlan {
        start: 0,
        preamble: pre,
        how: String::new(),
        at: Some(at),
    }
}

/// The job lines for a resume: the preamble, then the program from `plan.start`.
pub fn resume_lines(
    program: &[crate::gcode::parse::ProgramLine],
    plan: &ResumePlan,
) -> Vec<JobLine> {
    plan.preamble
        .iter()
        .map(|t| JobLine {
            text: t.clone(),
            index: None,
            file_line: 0,
        })
        .chain(
            program
                .iter()
                .enumerate()
                .skip(plan.start)
                .map(|(i, l)| JobLine {
                    text: l.text.clone(),
                    index: Some(i),
                    file_line: l.number,
                }),
        )
        .collect()
}

/// Connect and continue an interrupted job from its journal (see [`resume_plan`]).
pub fn resume_job(
    link: &mut dyn Link,
    program: &[crate::gcode::parse::ProgramLine],
    opts: &StreamOptions,
    source: (&std::path::Path, &str),
    progress: &mut dyn Progress,
) -> Result<(ResumePlan, StreamReport), DeviceError> {
    // refuse a completed or foreign journal before touching the controller
    journal_to_resume(opts, source)?;
    let mut reader = LineReader::new();
    let hello = connect(link, &mut reader, opts)?;
    let pos = hello
        .status
        .as_ref()
        .and_then(|s| s.work_position([0.0; 3]));
    let opts = hello.tune(opts);
    resume_program(link, &mut reader, pos, program, &opts, source, progress)
}

/// The journal a resume of `source` continues (at `opts.journal`, or beside the file),
/// refused when it belongs to another file or its job already completed.
pub fn journal_to_resume(
    opts: &StreamOptions,
    source: (&std::path::Path, &str),
) -> Result<(PathBuf, Journal), DeviceError> {
    let jpath = opts
        .journal
        .clone()
        .unwrap_or_else(|| crate::device::journal::path_for(source.0));
    let journal = Journal::read(&jpath, source.1)?;
    if journal.complete {
        return Err(DeviceError::Journal {
            path: jpath,
            message: "the job already completed; nothing to resume".into(),
        });
    }
    Ok((jpath, journal))
}

/// Continue an interrupted job on a connected controller whose head stands at
/// `position` (work coordinates from a status report; `None` when unknown).
pub fn resume_program(
    link: &mut dyn Link,
    reader: &mut LineReader,
    position: Option<[f64; 3]>,
    program: &[crate::gcode::parse::ProgramLine],
    opts: &StreamOptions,
    source: (&std::path::Path, &str),
    progress: &mut dyn Progress,
) -> Result<(ResumePlan, StreamReport), DeviceError> {
    let (jpath, journal) = journal_to_resume(opts, source)?;
    let mut opts = opts.clone();
    opts.journal = Some(jpath.clone());
    let texts: Vec<String> = program.iter().map(|l| l.text.clone()).collect();
    let plan = resume_plan(&texts, &journal, position, &opts.pen, opts.dialect);
    progress.message(&format!("resuming {}", plan.how));
    let journal = restart_journal(journal, &plan, program, &jpath)?;
    let lines = resume_lines(program, &plan);
    let report = stream(link, reader, &lines, &opts, Some(journal), progress)?;
    Ok((plan, report))
}

/// The journal of a resumed job before its first line goes out: every line before the
/// resume point counts as executed, nothing later as sent, and the head as where the
/// preamble takes it. Written at once, so that a resume interrupted in its turn starts
/// from this plan rather than from the older run's window.
fn restart_journal(
    mut journal: Journal,
    plan: &ResumePlan,
    program: &[crate::gcode::parse::ProgramLine],
    path: &std::path::Path,
) -> Result<Journal, DeviceError> {
    let before = plan.start.checked_sub(1);
    journal.acked = before;
    journal.sent = before;
    journal.done = before;
    journal.acked_file_line = before.and_then(|i| program.get(i)).map(|l| l.number);
    if plan.at.is_some() {
        journal.seen = plan.at;
    }
    journal.write(path)?;
    Ok(journal)
}
