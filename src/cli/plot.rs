//! `autopen plot`: stream a G-code file to a plotter (or the simulator), estimate it
//! without a device (`--dry-run`), resume an interrupted job (`--resume`).

use crate::device::keys::{self, Key, KeySource};
use crate::device::sim::{Sim, SimLink};
use crate::device::stream::{
    self, Control, Flow, OnError, Outcome, Progress, ProgressInfo, StreamOptions, StreamReport,
};
use crate::device::{DeviceError, grbl, port, profile};
use crate::gcode::parse::parse_program;
use crate::machine::Machine;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Duration;

/// What to do on a rejected line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OnErrorArg {
    /// Stop the job (pen up) and report the line.
    Stop,
    /// Note it and go on.
    Skip,
}

/// The connection options shared by the machine commands.
#[derive(Debug, Clone, clap::Args)]
pub struct PortArgs {
    /// Serial port of the plotter, or `auto` to pick the one plausible port.
    #[arg(long, default_value = "auto")]
    pub port: String,
    /// Serial speed (default: the machine profile's).
    #[arg(long)]
    pub baud: Option<u32>,
    /// Machine profile: a built-in name (grbl-servo, grbl-z, marlin-servo) or a TOML file.
    #[arg(long, default_value = "grbl-servo")]
    pub machine: String,
    /// Send `$X` when the controller starts in alarm.
    #[arg(long)]
    pub unlock: bool,
}

/// Arguments of `autopen plot`.
#[derive(Debug, clap::Args)]
pub struct PlotArgs {
    /// The G-code file.
    pub input: PathBuf,
    /// Port, baud, machine, unlock.
    #[command(flatten)]
    pub port: PortArgs,
    /// Stream one line at a time instead of character counting.
    #[arg(long)]
    pub send_wait: bool,
    /// What to do when the controller rejects a line.
    #[arg(long, value_enum, default_value_t = OnErrorArg::Stop)]
    pub on_error: OnErrorArg,
    /// Continue an interrupted job from its journal (`FILE.gcode.journal`).
    #[arg(long)]
    pub resume: bool,
    /// Plot on the built-in simulator instead of a device (virtual time).
    #[arg(long)]
    pub sim: bool,
    /// With --sim: save the drawing (SVG, PNG or JSON by extension).
    #[arg(long)]
    pub capture: Option<PathBuf>,
    /// With --sim: play the plot at this many times real time, so that it can be watched
    /// and steered with the keys (default: as fast as the computer goes).
    #[arg(long, requires = "sim")]
    pub sim_speed: Option<f64>,
    /// Validate and estimate without any device: bounds, counts, time.
    #[arg(long, conflicts_with_all = ["sim", "resume"])]
    pub dry_run: bool,
    /// Plot (or estimate) a file even though it looks truncated (no line end after its
    /// last command) or leaves the pen down at the end.
    #[arg(long)]
    pub force: bool,
}

/// Load a machine profile.
pub fn machine(name: &str) -> crate::Result<Machine> {
    Machine::load(name)
}

/// Stream options for a machine.
pub fn options(m: &Machine, unlock: bool) -> StreamOptions {
    StreamOptions {
        dialect: profile::dialect(m),
        pen: profile::pen_commands(m),
        unlock,
        ..Default::default()
    }
}

/// Open the port the arguments name (`auto`: choose among the system's ports).
pub fn open_port(a: &PortArgs, m: &Machine) -> crate::Result<port::SerialLink> {
    let path = if a.port == "auto" {
        let ports = port::list()?;
        match port::choose(&ports) {
            Ok(p) => p,
            Err(candidates) if candidates.is_empty() => {
                return Err(DeviceError::NoPort(
                    "no serial port found (is the plotter plugged in? try `autopen ports`)".into(),
                )
                .into());
            }
            Err(candidates) => ask_port(&candidates)?,
        }
    } else {
        a.port.clone()
    };
    Ok(port::SerialLink::open(&path, a.baud.unwrap_or(m.baud))?)
}

fn ask_port(candidates: &[port::PortInfo]) -> crate::Result<String> {
    if !std::io::stdin().is_terminal() {
        let list: Vec<String> = candidates.iter().map(|p| p.path.clone()).collect();
        return Err(DeviceError::NoPort(format!(
            "several serial ports could be the plotter ({}); choose one with --port",
            list.join(", ")
        ))
        .into());
    }
    eprintln!("Several serial ports could be the plotter:");
    for (i, p) in candidates.iter().enumerate() {
        eprintln!("  {}) {}", i + 1, p.describe());
    }
    eprint!("Which one? [1-{}] ", candidates.len());
    let mut s = String::new();
    std::io::stdin()
        .read_line(&mut s)
        .map_err(|e| crate::Error::io("<stdin>", e))?;
    let n: usize = s
        .trim()
        .parse()
        .map_err(|_| crate::Error::Invalid(format!("not a port number: {:?}", s.trim())))?;
    candidates
        .get(n.wrapping_sub(1))
        .map(|p| p.path.clone())
        .ok_or_else(|| crate::Error::Invalid(format!("no port number {n}")))
}

/// The terminal as a key source: keys read with crossterm in raw mode.
pub struct TermKeys {
    raw: bool,
}

impl TermKeys {
    /// Put the terminal in raw mode when stdin is one (otherwise no key ever comes).
    pub fn new() -> Self {
        let raw = std::io::stdin().is_terminal() && crossterm::terminal::enable_raw_mode().is_ok();
        TermKeys { raw }
    }

    /// Whether keys can come (stdin is a terminal in raw mode).
    pub fn active(&self) -> bool {
        self.raw
    }

    /// Restore the terminal.
    pub fn finish(&mut self) {
        if self.raw {
            let _ = crossterm::terminal::disable_raw_mode();
            self.raw = false;
        }
    }
}

impl Default for TermKeys {
    fn default() -> Self {
        TermKeys::new()
    }
}

impl Drop for TermKeys {
    fn drop(&mut self) {
        self.finish();
    }
}

impl KeySource for TermKeys {
    fn poll(&mut self, _info: &ProgressInfo) -> Option<Key> {
        use crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};
        if !self.raw {
            return None;
        }
        while event::poll(Duration::ZERO).unwrap_or(false) {
            let Ok(Event::Key(k)) = event::read() else {
                continue;
            };
            if k.kind != KeyEventKind::Press {
                continue;
            }
            return Some(match k.code {
                KeyCode::Char('c') if k.modifiers.contains(KeyModifiers::CONTROL) => Key::CtrlC,
                KeyCode::Char(c) => Key::Char(c),
                _ => continue,
            });
        }
        None
    }
}

/// A progress bar with keys (from the terminal, [`TermKeys`]): space holds/resumes, `q`
/// or Ctrl-C stops the job ([`crate::device::keys::request`]).
pub struct TermProgress {
    bar: indicatif::ProgressBar,
    keys: TermKeys,
}

impl TermProgress {
    /// A bar for `total` lines; keys only when stdin is a terminal.
    pub fn new(total: usize) -> Self {
        let bar = indicatif::ProgressBar::new(total as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} lines {percent}% ETA {eta} {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        let keys = TermKeys::new();
        if keys.active() {
            bar.println("keys: space = hold/resume, q or Ctrl-C = stop");
        }
        TermProgress { bar, keys }
    }

    /// Remove the bar and restore the terminal.
    pub fn finish(&mut self) {
        self.bar.finish_and_clear();
        self.keys.finish();
    }
}

impl Drop for TermProgress {
    fn drop(&mut self) {
        self.finish();
    }
}

impl Progress for TermProgress {
    fn update(&mut self, info: &ProgressInfo) -> Option<Control> {
        self.bar.set_length(info.total as u64);
        self.bar.set_position(info.acked as u64);
        if let Some(s) = &info.status {
            let state = s.state.map(|st| st.as_grbl()).unwrap_or_default();
            let pos = s
                .work_position([0.0; 3])
                .map(|p| format!(" X{:.2} Y{:.2}", p[0], p[1]))
                .unwrap_or_default();
            self.bar.set_message(format!("{state}{pos}"));
        }
        keys::next_request(&mut self.keys, info)
    }

    fn message(&mut self, text: &str) {
        self.bar.println(text);
    }
}

fn describe(report: &StreamReport) -> String {
    let mut s = format!(
        "{} lines sent, {} acknowledged, {:.1} s",
        report.sent, report.acked, report.plot_time
    );
    if let Some(st) = &report.last_status
        && let Some(p) = st.work_position([0.0; 3])
    {
        s.push_str(&format!("; head at X{:.3} Y{:.3}", p[0], p[1]));
    }
    s
}

/// The outcome as a result: `Ok` for a completed job, an error saying where it stopped.
fn outcome(report: &StreamReport, file: &std::path::Path) -> crate::Result<()> {
    let f = file.display();
    match &report.outcome {
        Outcome::Completed => Ok(()),
        Outcome::Aborted => Err(crate::Error::Invalid(format!(
            "{f}: stopped on request, pen up ({}); continue with --resume",
            describe(report)
        ))),
        Outcome::Rejected { line, text, code } => Err(crate::Error::Parse {
            file: file.to_path_buf(),
            line: *line,
            message: format!(
                "{:?} rejected: error:{code} ({}); job stopped, pen up",
                crate::gcode::parse::excerpt(text),
                grbl::error_message(*code)
            ),
        }),
        Outcome::Alarm(code) => Err(crate::Error::Invalid(format!(
            "{f}: ALARM:{code} ({}) ({})",
            grbl::alarm_message(*code),
            describe(report)
        ))),
        Outcome::Disconnected => Err(crate::Error::Invalid(format!(
            "{f}: the connection was lost ({}); reconnect and run again with --resume",
            describe(report)
        ))),
        Outcome::Reset => Err(crate::Error::Invalid(format!(
            "{f}: the controller reset during the job ({}); check it, then --resume",
            describe(report)
        ))),
    }
}

/// Run `autopen plot`.
pub fn run(a: PlotArgs) -> crate::Result<()> {
    let m = machine(&a.port.machine)?;
    let text = crate::error::read_text(&a.input)?;
    let program = parse_program(&text, &a.input)?;
    if !a.force {
        crate::gcode::check::preflight(&text, &program, &profile::pen_model(&m), &a.input)?;
    }
    let mut opts = options(&m, a.port.unlock);
    opts.flow = if a.send_wait {
        Flow::SendWait
    } else {
        Flow::CharacterCounting
    };
    opts.on_error = match a.on_error {
        OnErrorArg::Stop => OnError::Stop,
        OnErrorArg::Skip => OnError::Skip,
    };
    if a.dry_run {
        return dry_run(&a, &m, &program);
    }
    if a.sim {
        return sim_plot(&a, &m, &program, &opts);
    }
    if a.capture.is_some() {
        return Err(crate::Error::Invalid("--capture needs --sim".into()));
    }
    let mut link = open_port(&a.port, &m)?;
    let mut progress = TermProgress::new(program.len());
    let report = if a.resume {
        let (plan, r) =
            stream::resume_job(&mut link, &program, &opts, (&a.input, &text), &mut progress)?;
        progress.message(&format!("resumed at program line {}", plan.start + 1));
        r
    } else {
        stream::run_job(
            &mut link,
            &program,
            &opts,
            Some((&a.input, &text)),
            &mut progress,
        )?
        .1
    };
    progress.finish();
    outcome(&report, &a.input)?;
    println!("{}: plotted: {}", a.input.display(), describe(&report));
    Ok(())
}

fn dry_run(
    a: &PlotArgs,
    m: &Machine,
    program: &[crate::gcode::parse::ProgramLine],
) -> crate::Result<()> {
    let lines: Vec<String> = program.iter().map(|l| l.text.clone()).collect();
    let e = Sim::estimate(profile::sim_config(m), &lines);
    if let Some(&(i, code)) = e.errors.first() {
        return Err(crate::Error::parse(
            &a.input,
            program[i].number,
            format!(
                "\"{}\" would be rejected: error:{code} ({})",
                crate::gcode::parse::excerpt(&program[i].text),
                grbl::error_message(code)
            ),
        ));
    }
    if let Some(code) = e.alarm {
        return Err(crate::Error::Invalid(format!(
            "{}: would raise ALARM:{code} ({})",
            a.input.display(),
            grbl::alarm_message(code)
        )));
    }
    println!(
        "{}: {} lines for {}; drawing {:.1} mm, travel {:.1} mm, {} pen lifts",
        a.input.display(),
        program.len(),
        m.name,
        e.draw_mm,
        e.travel_mm,
        e.pen_lifts
    );
    if !e.bounds.is_empty() {
        println!(
            "bounds (machine): X {:.2}..{:.2}, Y {:.2}..{:.2} mm",
            e.bounds.min.x, e.bounds.max.x, e.bounds.min.y, e.bounds.max.y
        );
    }
    println!("estimated plot time: {}", hms(e.time));
    Ok(())
}

/// Seconds as `1h02m03s` / `2m03.4s`.
pub fn hms(t: f64) -> String {
    let h = (t / 3600.0).floor();
    let m = ((t - h * 3600.0) / 60.0).floor();
    let s = t - h * 3600.0 - m * 60.0;
    if h > 0.0 {
        format!("{h:.0}h{m:02.0}m{s:02.0}s")
    } else if m > 0.0 {
        format!("{m:.0}m{s:04.1}s")
    } else {
        format!("{s:.1}s")
    }
}

fn sim_plot(
    a: &PlotArgs,
    m: &Machine,
    program: &[crate::gcode::parse::ProgramLine],
    opts: &StreamOptions,
) -> crate::Result<()> {
    if let Some(s) = a.sim_speed
        && !(s.is_finite() && s > 0.0)
    {
        return Err(crate::Error::Invalid(format!(
            "--sim-speed {s}: must be a positive number"
        )));
    }
    let mut sim = Sim::new(profile::sim_config(m));
    let report = {
        let mut link = SimLink::new(&mut sim);
        if let Some(s) = a.sim_speed {
            link = link.paced(s);
        }
        let mut progress = TermProgress::new(program.len());
        // no journal: the simulator cannot be resumed after the process ends
        let r = stream::run_job(&mut link, program, opts, None, &mut progress)?;
        progress.finish();
        r.1
    };
    outcome(&report, &a.input)?;
    let st = sim.stats();
    println!(
        "{}: simulated {}: drawing {:.1} mm, travel {:.1} mm, {} pen lifts, plot time {} ({} lines, up to {} bytes in flight)",
        a.input.display(),
        m.name,
        st.draw_mm,
        st.travel_mm,
        st.pen_lifts,
        hms(report.plot_time),
        report.acked,
        report.max_unacked
    );
    if let Some(path) = &a.capture {
        let mut ink = sim.drawing();
        // machine coordinates back to the bed, page orientation (y down)
        for s in &mut ink.strokes {
            for p in &mut s.points {
                *p = m.machine_to_bed(*p);
            }
        }
        crate::render::save(&ink, path, &crate::render::RenderOptions::default())?;
        println!("drawing saved to {}", path.display());
    }
    Ok(())
}
