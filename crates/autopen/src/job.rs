//! Plot jobs: one G-code file on one plotter, from plan to report.
//!
//! A job goes through four steps, each a call here, so that `autopen plot`, `autopen batch
//! plot` and a fleet worker are the same plot with different things around it:
//!
//! 1. **plan** — [`PlotJob::load`] (or [`PlotJob::from_text`]) reads and parses the file,
//!    refuses a truncated one or one that leaves the pen down (unless forced), and works out
//!    the stream options from the machine profile;
//! 2. **connect** — [`Session::connect`] waits for the controller's banner on a link (a
//!    serial port from [`open_port`], a pty, or the simulator) and checks for an alarm; one
//!    session can carry several jobs (the sheets of a batch) without reconnecting;
//! 3. **stream or resume** — [`PlotJob::run`] streams the program with its durable journal
//!    ([`Start::Fresh`]) or continues it from the journal ([`Start::Resume`]), calling a
//!    [`Progress`] after every answer (which may hold, resume or stop the job);
//! 4. **report** — a [`JobReport`] says what was sent and acknowledged and how the job
//!    ended; [`JobReport::check`] turns an unfinished job into an error that says where it
//!    stopped and what to do.
//!
//! [`PlotJob::estimate`] is the dry run (no device), [`PlotJob::simulate`] the whole job on
//! the built-in simulator.

use crate::device::link::{LineReader, Link};
use crate::device::sim::{Estimate, Sim, SimLink};
use crate::device::stream::{
    self, Flow, Hello, OnError, Outcome, Progress, ResumePlan, StreamOptions, StreamReport,
};
use crate::device::{DeviceError, grbl, port, profile};
use crate::error::{Error, Result, Stop};
use crate::gcode::parse::{ProgramLine, excerpt, parse_program};
use crate::machine::Machine;
use std::path::{Path, PathBuf};

/// How a job is streamed, beyond what the machine profile says.
#[derive(Clone, Debug, Default)]
pub struct JobSettings {
    /// Character counting (default) or one line at a time.
    pub flow: Flow,
    /// Stop on a rejected line (default) or note it and go on.
    pub on_error: OnError,
    /// Send `$X` when the controller starts in alarm.
    pub unlock: bool,
    /// Plot a file that looks truncated or leaves the pen down.
    pub force: bool,
    /// Keep no journal (the simulator: nothing survives the process to resume).
    pub no_journal: bool,
}

/// Where a job starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Start {
    /// From the first line, on fresh paper.
    Fresh,
    /// From where the journal says an interrupted run stopped, on the same paper.
    Resume,
}

/// A planned job: a parsed, checked G-code program and how to stream it on one machine.
#[derive(Clone, Debug)]
pub struct PlotJob {
    /// The G-code file (its journal lives beside it).
    pub file: PathBuf,
    /// The file's text (the journal is tied to it by a fingerprint).
    pub text: String,
    /// Its lines to send.
    pub program: Vec<ProgramLine>,
    /// The machine profile.
    pub machine: Machine,
    /// Stream options worked out from the profile and the settings.
    pub options: StreamOptions,
    /// Whether a journal is kept.
    journal: bool,
}

/// Stream options for a machine profile: its dialect and pen commands.
pub fn stream_options(m: &Machine, unlock: bool) -> StreamOptions {
    StreamOptions {
        dialect: profile::dialect(m),
        pen: profile::pen_commands(m),
        unlock,
        ..Default::default()
    }
}

impl PlotJob {
    /// Plan a job from a G-code file.
    pub fn load(file: &Path, machine: &Machine, settings: &JobSettings) -> Result<PlotJob> {
        let text = crate::error::read_text(file)?;
        PlotJob::from_text(file, text, machine, settings)
    }

    /// Plan a job from G-code text that is (or will be) at `file`: parsed, and checked for
    /// truncation and a pen left down unless `settings.force`.
    pub fn from_text(
        file: &Path,
        text: String,
        machine: &Machine,
        settings: &JobSettings,
    ) -> Result<PlotJob> {
        let program = parse_program(&text, file)?;
        if !settings.force {
            crate::gcode::check::preflight(&text, &program, &profile::pen_model(machine), file)?;
        }
        let mut options = stream_options(machine, settings.unlock);
        options.flow = settings.flow;
        options.on_error = settings.on_error;
        Ok(PlotJob {
            file: file.to_path_buf(),
            text,
            program,
            machine: machine.clone(),
            options,
            journal: !settings.no_journal,
        })
    }

    /// Lines in the program.
    pub fn lines(&self) -> usize {
        self.program.len()
    }

    /// The journal file of this job.
    pub fn journal_path(&self) -> PathBuf {
        self.options
            .journal
            .clone()
            .unwrap_or_else(|| crate::device::journal::path_for(&self.file))
    }

    /// The dry run: the program played on the simulator without a device. Lines the
    /// controller would reject, or an alarm it would raise, are errors naming the line.
    pub fn estimate(&self) -> Result<Estimate> {
        let lines: Vec<String> = self.program.iter().map(|l| l.text.clone()).collect();
        let e = Sim::estimate(profile::sim_config(&self.machine), &lines);
        if let Some(&(i, code)) = e.errors.first() {
            return Err(Error::parse(
                &self.file,
                self.program[i].number,
                format!(
                    "\"{}\" would be rejected: error:{code} ({})",
                    excerpt(&self.program[i].text),
                    grbl::error_message(code)
                ),
            ));
        }
        if let Some(code) = e.alarm {
            return Err(Error::Invalid(format!(
                "{}: would raise ALARM:{code} ({})",
                self.file.display(),
                grbl::alarm_message(code)
            )));
        }
        Ok(e)
    }

    /// Stream the job on a connected controller, from the start or from its journal.
    pub fn run(
        &self,
        session: &mut Session<'_>,
        start: Start,
        progress: &mut dyn Progress,
    ) -> Result<JobReport> {
        session.ready_for_job()?;
        let source = (self.file.as_path(), self.text.as_str());
        // the controller's own receive buffer and error tables
        let options = session.hello.tune(&self.options);
        let (resumed, stream) = match start {
            Start::Fresh => {
                let source = self.journal.then_some(source);
                let r = stream::stream_program(
                    session.link,
                    &mut session.reader,
                    &self.program,
                    &options,
                    source,
                    progress,
                )?;
                (None, r)
            }
            Start::Resume => {
                if !self.journal {
                    return Err(Error::Invalid(format!(
                        "{}: this job keeps no journal, so it cannot be resumed",
                        self.file.display()
                    )));
                }
                let position = session.position()?;
                let (plan, r) = stream::resume_program(
                    session.link,
                    &mut session.reader,
                    position,
                    &self.program,
                    &options,
                    source,
                    progress,
                )?;
                (Some(plan), r)
            }
        };
        session.jobs += 1;
        Ok(JobReport {
            file: self.file.clone(),
            stream,
            resumed,
        })
    }

    /// The pen-down paths the program draws (machine mm, in drawing order), read from its
    /// moves by playing it on the simulator (arcs and all): how a G-code file is fed to a
    /// plotter that takes paths rather than G-code (an EBB: AxiDraw, NextDraw).
    pub fn pen_paths(&self) -> Result<Vec<Vec<crate::geom::Point>>> {
        let (report, sim) = self.simulate(None, &mut crate::device::stream::Quiet)?;
        report.check()?;
        Ok(sim
            .drawing()
            .strokes
            .into_iter()
            .map(|s| s.points)
            .collect())
    }

    /// The whole job on the built-in simulator (no journal: nothing survives the process),
    /// at `speed` times real time (`None`: as fast as the computer goes). Returns the
    /// report and the simulator, which holds the drawing.
    pub fn simulate(
        &self,
        speed: Option<f64>,
        progress: &mut dyn Progress,
    ) -> Result<(JobReport, Sim)> {
        if let Some(s) = speed
            && !(s.is_finite() && s > 0.0)
        {
            return Err(Error::Invalid(format!(
                "simulation speed {s}: must be a positive number"
            )));
        }
        let mut sim = Sim::new(profile::sim_config(&self.machine));
        let report = {
            let mut link = SimLink::new(&mut sim);
            if let Some(s) = speed {
                link = link.paced(s);
            }
            let mut session = Session::connect(&mut link, &self.options, progress)?;
            let mut job = self.clone();
            job.journal = false;
            job.run(&mut session, Start::Fresh, progress)?
        };
        Ok((report, sim))
    }
}

/// A connected controller: the link, what it said when we connected, and the reader of
/// its answers. Several jobs can run one after another on one session.
pub struct Session<'l> {
    link: &'l mut dyn Link,
    reader: LineReader,
    hello: Hello,
    options: StreamOptions,
    jobs: usize,
}

impl<'l> Session<'l> {
    /// Wait for the banner (soft-resetting once when none comes), check the alarm state
    /// (unlocking when the options say so), and pass the controller's messages on.
    pub fn connect(
        link: &'l mut dyn Link,
        options: &StreamOptions,
        progress: &mut dyn Progress,
    ) -> Result<Session<'l>> {
        let mut reader = LineReader::new();
        let hello = stream::connect(link, &mut reader, options)?;
        for m in &hello.messages {
            progress.message(m);
        }
        Ok(Session {
            link,
            reader,
            options: hello.tune(options),
            hello,
            jobs: 0,
        })
    }

    /// What the controller said when we connected.
    pub fn hello(&self) -> &Hello {
        &self.hello
    }

    /// The link's name (the port).
    pub fn name(&self) -> String {
        self.link.name()
    }

    /// Send lines one at a time, each waiting for its `ok` (a feeder's commands, a pen
    /// lift), `timeout` seconds each.
    pub fn send(&mut self, lines: &[String], timeout: f64) -> Result<()> {
        stream::send_commands(self.link, &mut self.reader, lines, timeout)?;
        Ok(())
    }

    /// The head's work position now, from a fresh status report (`None` when the dialect
    /// has none or nothing answers). The first job uses the report read on connecting.
    pub fn position(&mut self) -> Result<Option<[f64; 3]>> {
        if self.jobs == 0 {
            return Ok(self
                .hello
                .status
                .as_ref()
                .and_then(|s| s.work_position([0.0; 3])));
        }
        let status = stream::query_status(self.link, &mut self.reader, 1.0)?;
        Ok(status.and_then(|s| s.work_position([0.0; 3])))
    }

    /// Before a second or later job: the controller must still be there and not in
    /// alarm (a job that ended in one leaves the machine locked).
    fn ready_for_job(&mut self) -> Result<()> {
        if self.jobs == 0 || self.options.dialect != crate::device::sim::Dialect::Grbl {
            return Ok(());
        }
        let status = stream::check_alarm(self.link, &mut self.reader, &self.options, None)?;
        if status.is_none() {
            return Err(DeviceError::Timeout {
                port: self.link.name(),
                seconds: 1.0,
                what: "status report before the next job".into(),
            }
            .into());
        }
        Ok(())
    }
}

/// What a job did.
#[derive(Clone, Debug, PartialEq)]
pub struct JobReport {
    /// The G-code file.
    pub file: PathBuf,
    /// The streamer's report.
    pub stream: StreamReport,
    /// Where a resumed job went on from.
    pub resumed: Option<ResumePlan>,
}

impl JobReport {
    /// Whether every line was acknowledged and motion finished.
    pub fn completed(&self) -> bool {
        self.stream.outcome == Outcome::Completed
    }

    /// Lines sent and acknowledged, time, and where the head stood at the end.
    pub fn describe(&self) -> String {
        let r = &self.stream;
        let mut s = format!(
            "{} lines sent, {} acknowledged, {:.1} s",
            r.sent, r.acked, r.plot_time
        );
        if let Some(st) = &r.last_status
            && let Some(p) = st.work_position([0.0; 3])
        {
            s.push_str(&format!("; head at X{:.3} Y{:.3}", p[0], p[1]));
        }
        s
    }

    /// The report of a completed job, or an error that says where and why it stopped and
    /// what to do next.
    pub fn check(self) -> Result<JobReport> {
        let d = self.describe();
        let stopped = |reason: Stop| Error::Stopped {
            file: self.file.clone(),
            reason,
            progress: d.clone(),
        };
        let err = match &self.stream.outcome {
            Outcome::Completed => return Ok(self),
            Outcome::Aborted => stopped(Stop::OnRequest),
            Outcome::Rejected { line, text, code } => Error::Parse {
                file: self.file.clone(),
                line: *line,
                message: format!(
                    "{:?} rejected: error:{code} ({}); job stopped, pen up",
                    excerpt(text),
                    self.stream.identity.error_message(*code)
                ),
            },
            Outcome::Alarm(code) => stopped(Stop::Alarm {
                code: *code,
                meaning: self.stream.identity.alarm_message(*code),
            }),
            Outcome::Disconnected => stopped(Stop::Disconnected),
            Outcome::Reset => stopped(Stop::Reset),
        };
        Err(err)
    }
}

/// Open a serial port by name at `baud` (default: the profile's). `auto` picks the one
/// plausible port; when several could be the plotter, `choose` picks among them (the
/// CLI asks on a terminal).
pub fn open_port(
    name: &str,
    baud: Option<u32>,
    machine: &Machine,
    choose: &mut dyn FnMut(&[port::PortInfo]) -> Result<String>,
) -> Result<port::SerialLink> {
    let path = if name == "auto" {
        let ports = port::list()?;
        match port::choose(&ports) {
            Ok(p) => p,
            Err(candidates) if candidates.is_empty() => {
                return Err(DeviceError::NoPort(
                    "no serial port found (is the plotter plugged in? try `autopen ports`)".into(),
                )
                .into());
            }
            Err(candidates) => choose(&candidates)?,
        }
    } else {
        name.to_string()
    };
    Ok(port::SerialLink::open(&path, baud.unwrap_or(machine.baud))?)
}
