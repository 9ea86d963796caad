//! Driving a board: find its port by USB id, identify it (`V`) and check the firmware,
//! set it up (`EM` motors and microstepping, `SC` servo positions and rates, `SR`), then
//! stream the job's commands paced by the board's own queue state (`QG`: a command is
//! sent only when the one-deep FIFO has room, so the parser never blocks and the PRG
//! button is read at least every 50 ms). The button (or a hold or stop from the keys)
//! pauses with the pen up; `--resume` continues on the same paper from the journal after
//! a pause, a disconnect or a crash of the sender.

use super::journal::{self, EbbJournal};
use super::moves::{self, Program};
use super::protocol::{self, Command, General, Version};
use super::{EbbError, USB_ID};
use crate::device::DeviceError;
use crate::device::link::{LineReader, Link};
use crate::device::port::{self, PortInfo};
use crate::device::stream::{Control, Progress, ProgressInfo};
use crate::geom::Point;
use crate::machine::Machine;
use crate::machine::ebb::Ebb;
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Seconds to wait for the reply to a command or query.
const REPLY_TIMEOUT: f64 = 1.0;
/// Longest gap between two reads of the button while the board is busy, s.
const BUTTON_POLL: f64 = 0.05;
/// Seconds the board's queue may stay full after every move it was given should have
/// ended (the prediction runs within a fraction of a percent of the board's time)
/// before it is reported stalled: the report comes within 5 s of its last progress.
const STALL_TIMEOUT: f64 = 4.0;

/// The ports that look like an EBB: its USB id, or a description naming it.
pub fn ebb_ports(ports: &[PortInfo]) -> Vec<PortInfo> {
    ports
        .iter()
        .filter(|p| {
            (p.vid, p.pid) == (Some(USB_ID.0), Some(USB_ID.1))
                || p.product
                    .as_deref()
                    .is_some_and(|s| s.starts_with("EiBotBoard"))
                || p.manufacturer
                    .as_deref()
                    .is_some_and(|s| s.starts_with("SchmalzHaus"))
        })
        .cloned()
        .collect()
}

/// The port of the board: `name`, or with `auto` the one EBB among the system's ports.
pub fn find_port(name: &str) -> Result<String, DeviceError> {
    if name != "auto" {
        return Ok(name.to_string());
    }
    let found = ebb_ports(&port::list()?);
    match found.as_slice() {
        [one] => Ok(one.path.clone()),
        [] => Err(DeviceError::NoPort(
            "no EiBotBoard (USB 04d8:fd92) found: is the AxiDraw plugged in and switched on? (try `autopen ports`)".into(),
        )),
        many => Err(DeviceError::NoPort(format!(
            "several EiBotBoards: {}; choose one with --port",
            many.iter().map(|p| p.path.as_str()).collect::<Vec<_>>().join(", ")
        ))),
    }
}

/// A connected, identified board.
pub struct Board<'l> {
    link: &'l mut dyn Link,
    reader: LineReader,
    /// Its firmware version.
    pub firmware: Version,
    /// Predicted ends (link clock) of the commands in the board's queue.
    ends: VecDeque<f64>,
}

impl<'l> Board<'l> {
    /// Flush what the port holds, ask `V` (twice if the first answer is not an EBB's),
    /// and check the firmware against the profile's minimum.
    pub fn connect(link: &'l mut dyn Link, ebb: &Ebb) -> Result<Board<'l>, DeviceError> {
        let mut board = Board {
            link,
            reader: LineReader::new(),
            firmware: Version(0, 0, 0),
            ends: VecDeque::new(),
        };
        let mut reply = String::new();
        for _ in 0..2 {
            board.flush()?;
            board.link.write(Command::Version.wire().as_bytes())?;
            reply = board.line("V")?;
            if let Some(v) = Version::from_reply(&reply) {
                board.firmware = v;
                return board.check_firmware(ebb);
            }
        }
        Err(EbbError::NotEbb {
            port: board.link.name(),
            reply,
        }
        .into())
    }

    fn check_firmware(self, ebb: &Ebb) -> Result<Board<'l>, DeviceError> {
        let need = crate::machine::ebb::parse_version(&ebb.min_firmware).unwrap_or((2, 7, 0));
        if self.firmware < Version(need.0, need.1, need.2) {
            return Err(EbbError::Firmware {
                port: self.link.name(),
                found: self.firmware,
                need: ebb.min_firmware.clone(),
            }
            .into());
        }
        Ok(self)
    }

    /// The link clock, s.
    pub fn now(&self) -> f64 {
        self.link.now()
    }

    /// Drop whatever the port holds (a previous program's replies).
    fn flush(&mut self) -> Result<(), DeviceError> {
        while self
            .reader
            .read_line(self.link, Duration::from_millis(50))?
            .is_some()
        {}
        let _ = self.reader.take_fault();
        Ok(())
    }

    /// The next line, within the reply timeout.
    fn line(&mut self, what: &str) -> Result<String, DeviceError> {
        let got = self
            .reader
            .read_line(self.link, Duration::from_secs_f64(REPLY_TIMEOUT))?;
        if let Some(fault) = self.reader.take_fault() {
            return Err(DeviceError::Garbled {
                port: self.link.name(),
                message: fault,
            });
        }
        got.ok_or_else(|| DeviceError::Timeout {
            port: self.link.name(),
            seconds: REPLY_TIMEOUT,
            what: format!("the reply to {what}"),
        })
    }

    /// Send a command and read its `OK` (an error line is a [`EbbError::Rejected`]).
    pub fn command(&mut self, c: &Command) -> Result<(), DeviceError> {
        let wire = c.wire();
        let name = wire.trim_end().to_string();
        self.link.write(wire.as_bytes())?;
        let line = self.line(&name)?;
        if line == "OK" {
            return Ok(());
        }
        if let Some((code, message)) = protocol::error_reply(&line) {
            let message = match message.strip_suffix("OK") {
                Some(m) => m.trim().to_string(),
                None => {
                    // the error line is followed by the OK that ends every reply
                    let _ = self
                        .reader
                        .read_line(self.link, Duration::from_millis(200))?;
                    message
                }
            };
            return Err(EbbError::Rejected {
                port: self.link.name(),
                command: name,
                code,
                message,
            }
            .into());
        }
        Err(self.unexpected(&name, line))
    }

    fn unexpected(&self, command: &str, reply: String) -> DeviceError {
        EbbError::Unexpected {
            port: self.link.name(),
            command: command.to_string(),
            reply,
        }
        .into()
    }

    /// `QG`: the status byte.
    pub fn general(&mut self) -> Result<General, DeviceError> {
        self.link.write(Command::QueryGeneral.wire().as_bytes())?;
        let line = self.line("QG")?;
        General::parse(&line).ok_or_else(|| self.unexpected("QG", line))
    }

    /// `QS`: the motors' step positions.
    pub fn steps(&mut self) -> Result<[i64; 2], DeviceError> {
        self.link.write(Command::QuerySteps.wire().as_bytes())?;
        let line = self.line("QS")?;
        let steps = protocol::steps_reply(&line).ok_or_else(|| self.unexpected("QS", line))?;
        let ok = self.line("QS")?;
        if ok != "OK" {
            return Err(self.unexpected("QS", ok));
        }
        Ok(steps)
    }

    /// Wait `seconds` on the link (nothing should come meanwhile).
    fn pause_for(&mut self, seconds: f64) -> Result<(), DeviceError> {
        if let Some(line) = self
            .reader
            .read_line(self.link, Duration::from_secs_f64(seconds.max(0.0)))?
        {
            return Err(self.unexpected("(nothing)", line));
        }
        Ok(())
    }

    /// Wait until the FIFO has room for one more motion command (or the button was
    /// pressed), waking when the executing command should end, at least every 50 ms.
    fn wait_for_room(&mut self) -> Result<General, DeviceError> {
        let mut overdue_since = None;
        loop {
            let g = self.general()?;
            let now = self.now();
            while self.ends.front().is_some_and(|&e| e <= now) {
                self.ends.pop_front();
            }
            if g.button() || !g.fifo_full() {
                if g.idle() {
                    self.ends.clear();
                }
                return Ok(g);
            }
            self.check_stall(g, now, &mut overdue_since)?;
            let wake = self.ends.front().map_or(0.002, |&e| e - now);
            self.pause_for(wake.clamp(0.001, BUTTON_POLL))?;
        }
    }

    /// A full queue when every move given should have ended (`overdue_since`: since
    /// when it is so): stalled once that lasts [`STALL_TIMEOUT`], naming what the board
    /// said. The journal covers what was sent, so the job resumes once the board runs.
    fn check_stall(
        &self,
        g: General,
        now: f64,
        overdue_since: &mut Option<f64>,
    ) -> Result<(), DeviceError> {
        if !self.ends.is_empty() {
            *overdue_since = None;
            return Ok(());
        }
        let since = *overdue_since.get_or_insert(now);
        if now - since <= STALL_TIMEOUT {
            return Ok(());
        }
        Err(DeviceError::Stalled {
            port: self.link.name(),
            seconds: now - since,
            seen: format!(
                "the board's motion queue full (QG {:02X}) after its moves should have ended",
                g.0
            ),
            held: 1 + usize::from(g.0 & 0x08 != 0),
        })
    }

    /// Queue a motion command, predicting when it will end.
    fn queue(&mut self, c: &Command, seconds: f64) -> Result<(), DeviceError> {
        self.command(c)?;
        let start = self.ends.back().copied().unwrap_or(0.0).max(self.now());
        self.ends.push_back(start + seconds);
        Ok(())
    }

    /// Wait until the board has executed everything (within `timeout` s).
    pub fn wait_idle(&mut self, timeout: f64) -> Result<General, DeviceError> {
        let end = self.now() + timeout;
        loop {
            let g = self.general()?;
            if g.idle() {
                self.ends.clear();
                return Ok(g);
            }
            if self.now() > end {
                return Err(DeviceError::Timeout {
                    port: self.link.name(),
                    seconds: timeout,
                    what: "the board to finish its moves".into(),
                });
            }
            self.pause_for(BUTTON_POLL / 2.0)?;
        }
    }
}

/// Where a job starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Start {
    /// From the beginning, the carriage at home.
    Fresh,
    /// From where the journal and the board say it stopped.
    Resume,
}

/// How a job ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Every command executed.
    Completed,
    /// Paused with the pen up: by the PRG button, a hold or a stop.
    Paused(PauseReason),
    /// The link was lost (the board executes what it received).
    Disconnected,
}

/// Why a job paused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PauseReason {
    /// The board's PRG button.
    Button,
    /// A hold from the keys.
    Hold,
    /// A stop from the keys.
    Stop,
}

/// What a job did.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// How it ended.
    pub outcome: Outcome,
    /// Commands in the stream.
    pub total: usize,
    /// Index after the last command sent.
    pub sent: usize,
    /// Where a resumed job went on (index of the first command sent).
    pub resumed_at: Option<usize>,
    /// Link-clock seconds from the first command to the end.
    pub plot_time: f64,
    /// The board's firmware.
    pub firmware: Version,
}

/// What a job would do, without a board.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// Seconds of execution, moves and pen waits.
    pub time: f64,
    /// Commands.
    pub commands: usize,
    /// Pen-down mm.
    pub draw_mm: f64,
    /// Pen-up mm.
    pub travel_mm: f64,
    /// Pen lifts.
    pub pen_lifts: usize,
}

/// An EBB job: pen paths (machine mm, in drawing order) on a profile with an `[ebb]`
/// table, with a journal beside `file` unless told not to keep one.
#[derive(Clone, Debug)]
pub struct EbbJob {
    /// The paths.
    pub paths: Vec<Vec<Point>>,
    /// The profile.
    pub machine: Machine,
    /// Its EBB settings.
    pub ebb: Ebb,
    /// The journal file, `None` for none.
    pub journal: Option<PathBuf>,
}

impl EbbJob {
    /// A job of `paths` on `machine`, journaled beside `file` (if given).
    pub fn new(
        paths: Vec<Vec<Point>>,
        machine: &Machine,
        file: Option<&Path>,
    ) -> Result<EbbJob, DeviceError> {
        let ebb = machine.ebb.clone().ok_or_else(|| {
            DeviceError::NoPort(format!(
                "machine {} has no [ebb] table: it is not driven over EBB",
                machine.name
            ))
        })?;
        Ok(EbbJob {
            paths,
            machine: machine.clone(),
            ebb,
            journal: file.map(journal::path_for),
        })
    }

    /// The command stream for a board with this firmware.
    pub fn program(&self, firmware: Version) -> Program {
        let park = self.machine.park_point();
        moves::compile(&self.paths, &self.ebb, park, firmware)
    }

    /// The dry run: the plan's time and figures (firmware 3 assumed; the plan is the
    /// same on older firmware, only the signs are written differently).
    pub fn estimate(&self) -> Estimate {
        let p = self.program(Version(3, 0, 0));
        Estimate {
            time: p.seconds() + self.ebb.pen_time(true),
            commands: p.steps.len(),
            draw_mm: p.draw_mm,
            travel_mm: p.travel_mm,
            pen_lifts: p.pen_lifts,
        }
    }

    /// The commands that set the board up: motors (fresh only: `EM` zeroes the step
    /// counters, which a resume needs), servo positions and rates, servo power, pen up.
    fn setup(&self, fresh: bool) -> Vec<(Command, f64)> {
        let e = &self.ebb;
        let mut c = Vec::new();
        if fresh {
            let mode = e.em_mode().unwrap_or(1);
            c.push((Command::EnableMotors(mode, mode), 0.0));
        }
        c.push((Command::Configure(4, e.servo_position(e.pen_up)), 0.0));
        c.push((Command::Configure(5, e.servo_position(e.pen_down)), 0.0));
        c.push((Command::Configure(11, e.servo_rate(e.pen_rate_up)), 0.0));
        c.push((Command::Configure(12, e.servo_rate(e.pen_rate_down)), 0.0));
        c.push((
            Command::ServoTimeout((e.servo_timeout * 1000.0) as u32),
            0.0,
        ));
        c.push(pen(e, true));
        c
    }

    /// Run the job on a board: fresh, or resumed from the journal.
    pub fn run(
        &self,
        link: &mut dyn Link,
        start: Start,
        progress: &mut dyn Progress,
    ) -> Result<Report, DeviceError> {
        let mut board = Board::connect(link, &self.ebb)?;
        let program = self.program(board.firmware);
        let (from, journal) = match start {
            Start::Fresh => (
                0,
                EbbJournal::new(program.fingerprint(), program.steps.len()),
            ),
            Start::Resume => self.resume_point(&mut board, &program)?,
        };
        let mut s = Streamer {
            board,
            job: self,
            program: &program,
            journal,
            t0: 0.0,
        };
        s.t0 = s.board.now();
        let setup = self.setup(start == Start::Fresh);
        match s.begin(&setup, from, start) {
            Ok(()) => {}
            Err(DeviceError::Disconnected(_)) => return s.disconnected(from),
            Err(e) => return Err(e),
        }
        s.stream(from, progress, (start == Start::Resume).then_some(from))
    }

    /// Read the journal, let the board finish what it received, and find where it stands:
    /// at the end of the last command sent, or of the one before it.
    fn resume_point(
        &self,
        board: &mut Board<'_>,
        program: &Program,
    ) -> Result<(usize, EbbJournal), DeviceError> {
        let path = self.journal.as_ref().ok_or_else(|| {
            EbbError::Resume("this job keeps no journal, so it cannot be resumed".into())
        })?;
        let j = EbbJournal::read(path, &program.fingerprint())?;
        if j.complete {
            return Err(EbbError::Resume(format!(
                "{}: the job was plotted to the end already",
                path.display()
            ))
            .into());
        }
        board.wait_idle(120.0)?;
        let at = board.steps()?;
        let Some(sent) = j.sent else {
            return if at == [0, 0] {
                Ok((0, j))
            } else {
                Err(lost(at, path))
            };
        };
        // every command before `sent` was acknowledged, so the board (idle now) executed
        // it: it stands at the end of `sent`, or of the one before when `sent` was
        // journaled but never went out
        let end = |k: Option<usize>| k.map_or([0, 0], |k: usize| program.steps[k].end);
        let sent = sent.min(program.steps.len().saturating_sub(1));
        match [Some(sent), sent.checked_sub(1)]
            .into_iter()
            .find(|&k| end(k) == at)
        {
            Some(k) => Ok((k.map_or(0, |k| k + 1), j)),
            None => Err(lost(at, path)),
        }
    }
}

/// The error of a board that stands where the job never was.
fn lost(at: [i64; 2], path: &Path) -> DeviceError {
    EbbError::Resume(format!(
        "the board stands at steps {},{}, where this job never stopped ({}): it was reset, \
         switched off or its carriage moved; the job cannot go on on the same paper",
        at[0],
        at[1],
        path.display()
    ))
    .into()
}

/// The pen command of a profile, with its wait.
fn pen(e: &Ebb, up: bool) -> (Command, f64) {
    let ms = (e.pen_time(up) * 1000.0).ceil().clamp(1.0, 65_535.0);
    (Command::Pen(up, ms as u32), ms / 1000.0)
}

/// A job being streamed.
struct Streamer<'a, 'l> {
    board: Board<'l>,
    job: &'a EbbJob,
    program: &'a Program,
    journal: EbbJournal,
    t0: f64,
}

impl Streamer<'_, '_> {
    /// The setup commands, and on a resume the pen as the job had it there.
    fn begin(
        &mut self,
        setup: &[(Command, f64)],
        from: usize,
        start: Start,
    ) -> Result<(), DeviceError> {
        for (c, secs) in setup {
            if c.queued() {
                self.board.wait_for_room()?;
                self.board.queue(c, *secs)?;
            } else {
                self.board.command(c)?;
            }
        }
        if start == Start::Resume && from > 0 && self.program.steps[from - 1].pen_down {
            let (c, secs) = pen(&self.job.ebb, false);
            self.board.wait_for_room()?;
            self.board.queue(&c, secs)?;
        }
        self.save(false)
    }

    fn save(&self, sync: bool) -> Result<(), DeviceError> {
        match &self.job.journal {
            Some(p) => self.journal.save(p, sync),
            None => Ok(()),
        }
    }

    fn report(&self, outcome: Outcome, sent: usize, resumed_at: Option<usize>) -> Report {
        Report {
            outcome,
            total: self.program.steps.len(),
            sent,
            resumed_at,
            plot_time: self.board.now() - self.t0,
            firmware: self.board.firmware,
        }
    }

    /// The link broke: keep the journal (synced) for the resume.
    fn disconnected(&self, sent: usize) -> Result<Report, DeviceError> {
        self.save(true)?;
        Ok(self.report(Outcome::Disconnected, sent, None))
    }

    /// Send the commands from `from` on, each when the board has room for it.
    fn stream(
        mut self,
        from: usize,
        progress: &mut dyn Progress,
        resumed_at: Option<usize>,
    ) -> Result<Report, DeviceError> {
        let steps = &self.program.steps;
        for i in from..steps.len() {
            match self.send(i, progress) {
                Ok(None) => {}
                Ok(Some(reason)) => return self.pause(i, reason, resumed_at),
                Err(DeviceError::Disconnected(_)) => return self.disconnected(i),
                Err(e) => return Err(e),
            }
        }
        match self.finish() {
            Ok(()) => Ok(self.report(Outcome::Completed, steps.len(), resumed_at)),
            Err(DeviceError::Disconnected(_)) => self.disconnected(steps.len()),
            Err(e) => Err(e),
        }
    }

    /// Send command `i` once there is room; `Some` when the job must pause first.
    fn send(
        &mut self,
        i: usize,
        progress: &mut dyn Progress,
    ) -> Result<Option<PauseReason>, DeviceError> {
        let step = &self.program.steps[i];
        let g = self.board.wait_for_room()?;
        if g.button() {
            return Ok(Some(PauseReason::Button));
        }
        if g.idle() && i > 0 {
            self.journal.done = Some(i - 1);
        }
        let info = ProgressInfo {
            acked: i,
            total: self.program.steps.len(),
            elapsed: self.board.now() - self.t0,
            status: None,
            holding: false,
        };
        match progress.update(&info) {
            Some(Control::Hold) => return Ok(Some(PauseReason::Hold)),
            Some(Control::Abort) => return Ok(Some(PauseReason::Stop)),
            _ => {}
        }
        self.journal.sent = Some(i);
        self.save(false)?;
        self.board.queue(&step.command, step.seconds)?;
        Ok(None)
    }

    /// Everything sent: wait for the board to finish, and mark the journal complete.
    fn finish(&mut self) -> Result<(), DeviceError> {
        let rest: f64 = self.board.ends.back().map_or(0.0, |e| e - self.board.now());
        self.board.wait_idle(rest.max(0.0) + 10.0)?;
        self.journal.done = self.journal.sent;
        self.journal.complete = true;
        self.save(true)
    }

    /// Stop before command `next`: let the board finish what it has, lift the pen, and
    /// keep the journal for the resume.
    fn pause(
        mut self,
        next: usize,
        why: PauseReason,
        resumed_at: Option<usize>,
    ) -> Result<Report, DeviceError> {
        let r = (|| {
            let rest: f64 = self.board.ends.back().map_or(0.0, |e| e - self.board.now());
            self.board.wait_idle(rest.max(0.0) + 10.0)?;
            let (c, secs) = pen(&self.job.ebb, true);
            self.board.queue(&c, secs)?;
            self.board.wait_idle(secs + 10.0)?;
            Ok(())
        })();
        match r {
            Ok(()) => {}
            Err(DeviceError::Disconnected(_)) => return self.disconnected(next),
            Err(e) => return Err(e),
        }
        self.journal.sent = next.checked_sub(1);
        self.journal.done = self.journal.sent;
        self.journal.paused = true;
        self.save(true)?;
        Ok(self.report(Outcome::Paused(why), next, resumed_at))
    }
}
