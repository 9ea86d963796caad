//! The streaming loop: lines out with flow control, answers and status reports in,
//! requests from the user applied, the journal kept up to date.

use super::handshake::{query_status, send_commands, wait_ok};
use super::journaling::Journaling;
use super::{
    Control, Flow, JobLine, OnError, Outcome, Progress, ProgressInfo, StreamOptions, StreamReport,
    secs,
};
use crate::device::DeviceError;
use crate::device::grbl::{self, Firmware, MachineState, Response, Status};
use crate::device::journal::Journal;
use crate::device::link::{LineReader, Link};
use crate::device::sim::{Dialect, PenModel};
use std::collections::VecDeque;

/// The state of one streaming run, so that [`stream`] reads as its steps.
struct Streamer<'a> {
    link: &'a mut dyn Link,
    reader: &'a mut LineReader,
    lines: &'a [JobLine],
    opts: &'a StreamOptions,
    progress: &'a mut dyn Progress,
    jr: Option<Journaling>,
    report: StreamReport,
    flow: Flow,
    /// GRBL: real-time commands and status reports.
    grbl_rt: bool,
    t0: f64,
    /// Job lines sent and not yet answered, with their byte counts.
    inflight: VecDeque<(usize, usize)>,
    used: usize,
    next: usize,
    next_poll: f64,
    /// Link time of the last answer to a line.
    last_answer: f64,
    /// Link time of the last line received at all.
    last_heard: f64,
    control: Option<Control>,
    holding: bool,
    /// Every line answered and a status report says Idle since.
    finished: bool,
    /// The work coordinate offset, which GRBL reports only every few status reports.
    wco: [f64; 3],
    /// Link time of the last progress: a line answered, the head moved, or a state in
    /// which standing still is expected (hold, tool change, homing, alarm).
    last_progress: f64,
    /// The machine position of the last status report that moved.
    last_pos: Option<[f64; 3]>,
    /// The controller waits for a tool change (grblHAL `Tool`).
    tool_change: bool,
}

/// Stream `lines` over `link` (after [`connect`]). `journal` is the job's journal state
/// when one is kept (it is updated and written to `opts.journal`).
///
/// Steps, until every line is answered and the machine is idle: act on a request from
/// the progress (hold, resume, abort), send what fits (after the journal covers it),
/// poll the status when due, read one answer and act on it, or, when none came, check
/// that the controller still answers. A garbled answer, noise or an overlong line stops
/// the run at once with [`DeviceError::Garbled`]; a controller that stops answering
/// status polls for `opts.silence_timeout` seconds with [`DeviceError::Timeout`].
pub fn stream(
    link: &mut dyn Link,
    reader: &mut LineReader,
    lines: &[JobLine],
    opts: &StreamOptions,
    journal: Option<Journal>,
    progress: &mut dyn Progress,
) -> Result<StreamReport, DeviceError> {
    let mut s = Streamer::new(link, reader, lines, opts, journal, progress);
    let outcome = match s.run() {
        Ok(o) => o,
        Err(DeviceError::Disconnected(_)) => Outcome::Disconnected,
        Err(e) => {
            // what was sent stays recorded for a resume; the error is what matters
            if let Some(j) = s.jr.as_mut() {
                let _ = j.write(s.link.now());
            }
            return Err(e);
        }
    };
    if outcome == Outcome::Completed && leaves_pen_down(lines, &opts.pen.model) {
        // A file plotted with --force that ends with the pen down: never leave the pen
        // resting on the paper (it bleeds a dot while the sheet is changed).
        send_commands(s.link, s.reader, &opts.pen.up, opts.ack_timeout)?;
        s.report
            .messages
            .push("the job ended with the pen down: lifted it".into());
    }
    s.finish(outcome)
}

/// Whether a job's lines leave the pen down at their end.
fn leaves_pen_down(lines: &[JobLine], pen: &PenModel) -> bool {
    let program: Vec<crate::gcode::parse::ProgramLine> = lines
        .iter()
        .filter_map(|l| {
            let parsed = crate::gcode::parse::parse_line(&l.text).ok()?;
            Some(crate::gcode::parse::ProgramLine {
                number: l.file_line,
                text: l.text.clone(),
                parsed,
            })
        })
        .collect();
    crate::gcode::check::pen_down_at_end(&program, pen).is_some()
}

impl<'a> Streamer<'a> {
    fn new(
        link: &'a mut dyn Link,
        reader: &'a mut LineReader,
        lines: &'a [JobLine],
        opts: &'a StreamOptions,
        journal: Option<Journal>,
        progress: &'a mut dyn Progress,
    ) -> Self {
        let jr = match (journal, &opts.journal) {
            (Some(j), Some(p)) => Some(Journaling::new(p.clone(), j, lines, opts)),
            _ => None,
        };
        let t0 = link.now();
        Streamer {
            jr,
            report: StreamReport {
                outcome: Outcome::Completed,
                sent: 0,
                acked: 0,
                last_acked: None,
                last_sent: None,
                skipped: Vec::new(),
                messages: Vec::new(),
                max_unacked: 0,
                plot_time: 0.0,
                last_status: None,
                identity: opts.identity.clone(),
                journal_waits: (0, 0.0),
            },
            flow: if opts.dialect == Dialect::Marlin {
                Flow::SendWait
            } else {
                opts.flow
            },
            grbl_rt: opts.dialect == Dialect::Grbl,
            t0,
            inflight: VecDeque::new(),
            used: 0,
            next: 0,
            next_poll: t0,
            last_answer: t0,
            last_heard: t0,
            control: None,
            holding: false,
            finished: false,
            wco: [0.0; 3],
            last_progress: t0,
            last_pos: None,
            tool_change: false,
            link,
            reader,
            lines,
            opts,
            progress,
        }
    }

    /// The run's steps, until an outcome.
    fn run(&mut self) -> Result<Outcome, DeviceError> {
        loop {
            if let Some(o) = self.apply_control()? {
                return Ok(o);
            }
            self.send_what_fits()?;
            if self.all_answered() && (self.finished || !self.grbl_rt) {
                return Ok(Outcome::Completed);
            }
            self.poll_when_due()?;
            match self.read_answer()? {
                Some(line) => {
                    if let Some(o) = self.on_answer(&line)? {
                        return Ok(o);
                    }
                }
                None => self.check_alive()?,
            }
            self.ask_progress();
        }
    }

    fn all_answered(&self) -> bool {
        self.next >= self.lines.len() && self.inflight.is_empty()
    }

    /// Act on the last request of the progress: hold, resume, or abort the job.
    fn apply_control(&mut self) -> Result<Option<Outcome>, DeviceError> {
        match self.control.take() {
            Some(Control::Hold) if self.grbl_rt && !self.holding => {
                self.link.write(&[grbl::FEED_HOLD])?;
                self.holding = true;
                self.progress.message("feed hold");
            }
            Some(Control::Resume) if self.grbl_rt && self.holding => {
                if self.tool_change {
                    // grblHAL: acknowledge the tool change, then cycle start
                    self.link.write(&[grbl::TOOL_CHANGE_ACK])?;
                    self.tool_change = false;
                }
                self.link.write(&[grbl::CYCLE_START])?;
                self.holding = false;
                self.progress.message("resumed");
            }
            Some(Control::Abort) => {
                stop_job(self.link, self.reader, self.opts, &mut self.report)?;
                return Ok(Some(Outcome::Aborted));
            }
            _ => {}
        }
        Ok(None)
    }

    /// Send the lines that fit the flow control, in one write, once the journal covers
    /// them.
    fn send_what_fits(&mut self) -> Result<(), DeviceError> {
        let mut bytes = Vec::new();
        while self.next < self.lines.len() && !self.holding {
            let l = &self.lines[self.next];
            let len = l.text.len() + 1;
            let fits = match self.flow {
                Flow::SendWait => self.inflight.is_empty(),
                Flow::CharacterCounting => {
                    self.inflight.is_empty() || self.used + len <= self.opts.rx_buffer
                }
            };
            if !fits {
                break;
            }
            if let Some(j) = self.jr.as_mut()
                && !j.cover(
                    self.lines,
                    self.next,
                    self.inflight.is_empty(),
                    self.link.now(),
                )?
            {
                break;
            }
            bytes.extend_from_slice(l.text.as_bytes());
            bytes.push(b'\n');
            self.inflight.push_back((self.next, len));
            self.used += len;
            self.report.max_unacked = self.report.max_unacked.max(self.used);
            self.report.sent += 1;
            if let Some(i) = l.index {
                self.report.last_sent = Some(i);
            }
            self.next += 1;
        }
        if !bytes.is_empty() {
            self.link.write(&bytes)?;
        }
        Ok(())
    }

    /// Ask for a status report when one is due (GRBL).
    fn poll_when_due(&mut self) -> Result<(), DeviceError> {
        let now = self.link.now();
        if self.grbl_rt && now >= self.next_poll {
            self.link.write(&[grbl::STATUS_QUERY])?;
            self.next_poll = now + self.opts.status_interval;
        }
        Ok(())
    }

    /// Read one line until the next poll is due; a garbled input is an error.
    fn read_answer(&mut self) -> Result<Option<String>, DeviceError> {
        let wait = if self.grbl_rt {
            (self.next_poll - self.link.now()).max(0.001)
        } else {
            self.opts.status_interval
        };
        let line = self.reader.read_line(self.link, secs(wait))?;
        if let Some(what) = self.reader.take_fault() {
            return Err(self.garbled(&what));
        }
        if line.is_some() {
            self.last_heard = self.link.now();
        }
        Ok(line)
    }

    /// The error for a garbled input: sending stops (the controller still executes what
    /// it received, so the journal resumes exactly).
    fn garbled(&self, what: &str) -> DeviceError {
        DeviceError::Garbled {
            port: self.link.name(),
            message: what.to_string(),
        }
    }

    /// Nothing came: fail when the controller stopped answering status polls (GRBL
    /// always answers `?`, in a dwell, a hold or an alarm too) or, without status
    /// reports, no line was answered for `opts.ack_timeout`.
    fn check_alive(&mut self) -> Result<(), DeviceError> {
        let now = self.link.now();
        if self.grbl_rt && now - self.last_heard > self.opts.silence_timeout {
            return Err(DeviceError::Timeout {
                port: self.link.name(),
                seconds: now - self.last_heard,
                what: "status polls: the controller stopped answering".into(),
            });
        }
        if !self.inflight.is_empty()
            && now - self.last_answer > self.opts.ack_timeout
            && !self.holding
        {
            return Err(DeviceError::Timeout {
                port: self.link.name(),
                seconds: self.opts.ack_timeout,
                what: "acknowledgement".into(),
            });
        }
        Ok(())
    }

    /// Tell the progress where the job is and take its request.
    fn ask_progress(&mut self) {
        self.control = self.progress.update(&ProgressInfo {
            acked: self.report.acked,
            total: self.lines.len(),
            elapsed: self.link.now() - self.t0,
            status: self.report.last_status.clone(),
            holding: self.holding,
        });
    }

    /// Act on one line from the controller; `Some` ends the run.
    fn on_answer(&mut self, line: &str) -> Result<Option<Outcome>, DeviceError> {
        let r = match grbl::parse_response(line) {
            // Marlin's advanced `ok N… P… B…`
            Response::Garbled(t) if !self.grbl_rt && t.starts_with("ok ") => Response::Ok,
            r => r,
        };
        match r {
            Response::Ok => self.on_ok(),
            Response::Error(code) => return self.on_error(code),
            // the outcome says it, with its meaning for this firmware
            Response::Alarm(code) => return Ok(Some(Outcome::Alarm(code))),
            Response::Status(s) => self.on_status(s)?,
            Response::Banner(_) | Response::MarlinStart => return Ok(Some(Outcome::Reset)),
            Response::Message(m) | Response::Feedback(m) => {
                self.progress.message(&m);
                self.report.messages.push(m);
            }
            Response::Garbled(t) => {
                return Err(self.garbled(&format!("a garbled answer {t:?}")));
            }
            // FluidNC logs in plain lines too: shown, like its [MSG:…] lines
            Response::Other(t) if self.opts.identity.firmware == Firmware::FluidNc => {
                self.progress.message(&t);
                self.report.messages.push(t);
            }
            // GRBL sends nothing else but the echo of its startup lines
            Response::Other(t) if self.grbl_rt && !t.starts_with('>') => {
                let t: String = t.chars().take(40).collect();
                return Err(self.garbled(&format!("{t:?}, which GRBL never sends")));
            }
            Response::Setting(..) | Response::Other(_) => {}
        }
        Ok(None)
    }

    /// `ok`: the oldest line in flight is accepted.
    fn on_ok(&mut self) {
        self.last_answer = self.link.now();
        self.answer_oldest();
    }

    /// The oldest line in flight was answered (`ok` or `error:N`): free its bytes of the
    /// receive buffer and count it acknowledged, in the report and the journal. Its index
    /// into the job's lines, `None` when nothing was in flight.
    fn answer_oldest(&mut self) -> Option<usize> {
        let (i, len) = self.inflight.pop_front()?;
        self.used -= len;
        self.report.acked += 1;
        let l = &self.lines[i];
        if let Some(idx) = l.index {
            self.report.last_acked = Some(idx);
        }
        if let Some(j) = self.jr.as_mut() {
            j.acked(l);
        }
        Some(i)
    }

    /// `error:N`: the oldest line in flight is rejected; skip it or stop the job.
    fn on_error(&mut self, code: u8) -> Result<Option<Outcome>, DeviceError> {
        self.last_answer = self.link.now();
        let Some(i) = self.answer_oldest() else {
            self.report
                .messages
                .push(format!("unexpected error:{code}"));
            return Ok(None);
        };
        let l = &self.lines[i];
        match self.opts.on_error {
            OnError::Skip => {
                self.progress.message(&format!(
                    "line {}: {:?}: error:{code} ({}); skipped",
                    l.file_line,
                    l.text,
                    self.opts.identity.error_message(code)
                ));
                self.report
                    .skipped
                    .push((l.file_line, l.text.clone(), code));
                Ok(None)
            }
            OnError::Stop => {
                let (line, text) = (l.file_line, l.text.clone());
                stop_job(self.link, self.reader, self.opts, &mut self.report)?;
                Ok(Some(Outcome::Rejected { line, text, code }))
            }
        }
    }

    /// A status report: the journal notes it; the controller's word on holding counts.
    fn on_status(&mut self, s: Status) -> Result<(), DeviceError> {
        if let Some(o) = s.wco {
            self.wco = o;
        }
        if let Some(j) = self.jr.as_mut() {
            j.status(&s, self.wco, self.link.now())?;
        }
        if let Some(st) = s.state {
            // a hold in Idle is ignored by GRBL; a tool change holds until resumed
            self.holding = matches!(st, MachineState::Hold(_) | MachineState::Tool);
            self.note_tool_change(st);
        }
        self.check_progress(&s)?;
        // every line answered and then Idle: the motion is over
        if self.all_answered() && s.state == Some(MachineState::Idle) {
            self.finished = true;
        }
        self.report.last_status = Some(s);
        Ok(())
    }

    /// grblHAL's `Tool` state: the job pauses (nothing more is sent) until resumed, which
    /// acknowledges the tool change; said once.
    fn note_tool_change(&mut self, st: MachineState) {
        if st == MachineState::Tool && !self.tool_change {
            self.tool_change = true;
            let m = "the controller asks for a tool change (M6): the job is paused; change \
                     the pen, then resume";
            self.progress.message(m);
            self.report.messages.push(m.into());
        }
    }

    /// Stall detection on a status report: a movement counts as progress, and so does any
    /// state in which standing still is expected; Idle with lines held, or Run without
    /// movement, for longer than the stall timeout (plus the dwells in flight) is a
    /// stalled controller.
    fn check_progress(&mut self, s: &Status) -> Result<(), DeviceError> {
        let now = self.link.now();
        if let Some(p) = s.mpos.or(s.wpos) {
            let moved = self
                .last_pos
                .is_none_or(|q| (0..3).any(|k| (p[k] - q[k]).abs() > 1e-4));
            if moved {
                self.last_pos = Some(p);
                self.last_progress = now;
            }
        }
        let waiting = match s.state {
            Some(MachineState::Idle) => !self.inflight.is_empty(),
            Some(MachineState::Run) => true,
            _ => false,
        };
        if !waiting || self.holding {
            self.last_progress = now;
            return Ok(());
        }
        let dwells: f64 = self
            .inflight
            .iter()
            .map(|&(i, _)| dwell_seconds(&self.lines[i].text))
            .sum();
        let quiet = now - self.last_progress.max(self.last_answer);
        if quiet <= self.opts.stall_timeout + dwells {
            return Ok(());
        }
        let state = s.state.map_or_else(|| "?".into(), |st| st.as_grbl());
        let seen = match self.last_pos {
            Some(p) => format!("{state} at X{:.3} Y{:.3}", p[0], p[1]),
            None => state,
        };
        Err(DeviceError::Stalled {
            port: self.link.name(),
            seconds: quiet,
            seen,
            held: self.inflight.len(),
        })
    }

    /// End the run: record the outcome and the time, and write the journal (complete
    /// when every line was executed).
    fn finish(mut self, outcome: Outcome) -> Result<StreamReport, DeviceError> {
        let now = self.link.now();
        self.report.plot_time = now - self.t0;
        if let Some(j) = self.jr.as_mut() {
            self.report.journal_waits = j.waits;
            j.journal.complete = outcome == Outcome::Completed;
            if j.journal.complete {
                j.journal.done = j.journal.acked;
            }
            j.write(now)?;
        }
        self.report.outcome = outcome;
        Ok(self.report)
    }
}

/// Stop a job safely: feed hold, wait until stopped, soft reset, wait for the banner, pen
/// up. Fills `report.last_status` with where it stopped.
fn stop_job(
    link: &mut dyn Link,
    reader: &mut LineReader,
    opts: &StreamOptions,
    report: &mut StreamReport,
) -> Result<(), DeviceError> {
    if opts.dialect == Dialect::Marlin {
        // Marlin has no real-time hold: wait for the line in flight, then lift the pen
        let _ = wait_ok(link, reader, opts.ack_timeout, "last line");
        return send_commands(link, reader, &opts.pen.up, opts.ack_timeout);
    }
    link.write(&[grbl::FEED_HOLD])?;
    let end = link.now() + 30.0;
    while link.now() < end {
        if let Some(s) = query_status(link, reader, 0.5)? {
            let stopped = matches!(
                s.state,
                Some(MachineState::Hold(false) | MachineState::Idle | MachineState::Alarm)
            );
            report.last_status = Some(s);
            if stopped {
                break;
            }
        }
    }
    link.write(&[grbl::SOFT_RESET])?;
    let end = link.now() + opts.banner_timeout.max(1.0);
    while link.now() < end {
        match reader.read_until(link, end)? {
            Some(l) => {
                if let Response::Banner(_) = grbl::parse_response(&l) {
                    break;
                }
            }
            None => break,
        }
    }
    // the reset leaves the pen up on spindle machines; lift explicitly for every kind
    send_commands(link, reader, &opts.pen.up, 10.0)?;
    if let Some(s) = query_status(link, reader, 1.0)? {
        report.last_status = Some(s);
    }
    Ok(())
}

/// Seconds a line dwells (`G4 P…`, GRBL's seconds), 0 for any other line.
fn dwell_seconds(text: &str) -> f64 {
    let t: String = text
        .chars()
        .take_while(|&c| c != ';' && c != '(')
        .filter(|c| !c.is_whitespace())
        .collect::<String>()
        .to_ascii_uppercase();
    let at = t.find("G4").or_else(|| t.find("G04").map(|i| i + 1));
    let Some(at) = at else {
        return 0.0;
    };
    if t[at + 2..].starts_with(|c: char| c.is_ascii_digit() || c == '.') {
        return 0.0; // G40…G49
    }
    let Some(p) = t.find('P') else {
        return 0.0;
    };
    let num: String = t[p + 1..]
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.')
        .collect();
    num.parse::<f64>().unwrap_or(0.0).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::dwell_seconds;

    #[test]
    fn dwells_are_read_from_their_lines() {
        assert_eq!(dwell_seconds("G4 P0.15"), 0.15);
        assert_eq!(dwell_seconds("g04p2"), 2.0);
        assert_eq!(dwell_seconds("G40"), 0.0);
        assert_eq!(dwell_seconds("G1 X4 P3"), 0.0);
        assert_eq!(dwell_seconds("G1 X1 ; G4 P9"), 0.0);
    }
}
