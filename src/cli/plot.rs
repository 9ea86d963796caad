//! `autopen plot`: stream a G-code file to a plotter (or the simulator), estimate it
//! without a device (`--dry-run`), resume an interrupted job (`--resume`).

use autopen::device::keys::{self, Key, KeySource};
use autopen::device::port;
use autopen::device::stream::{Control, Flow, OnError, Progress, ProgressInfo, StreamOptions};
use autopen::job::{JobSettings, PlotJob, Session, Start};
use autopen::machine::Machine;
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
    /// Machine profile: a built-in name (`autopen machine list`) or a TOML file.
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
    /// and steered with the keys (default: as fast as the computer goes). The same name as
    /// `autopen sim --speedup`; `--sim-speed` is kept as an alias.
    #[arg(long = "speedup", visible_alias = "sim-speed", requires = "sim")]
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
pub fn machine(name: &str) -> autopen::Result<Machine> {
    Machine::load(name)
}

/// Stream options for a machine.
pub fn options(m: &Machine, unlock: bool) -> StreamOptions {
    autopen::job::stream_options(m, unlock)
}

/// Open the port the arguments name (`auto`: choose among the system's ports, asking on a
/// terminal when several could be the plotter).
pub fn open_port(a: &PortArgs, m: &Machine) -> autopen::Result<port::SerialLink> {
    autopen::job::open_port(&a.port, a.baud, m, &mut ask_port)
}

fn ask_port(candidates: &[port::PortInfo]) -> autopen::Result<String> {
    if let [only] = candidates {
        // one port, and not a USB adapter: a built-in serial port, rarely the plotter
        return Err(autopen::device::DeviceError::NoPort(format!(
            "no USB serial port found; the only serial port is {} (not a USB adapter, \
             rarely a plotter): if the plotter is on it, pass --port {}",
            only.describe(),
            only.path
        ))
        .into());
    }
    if !std::io::stdin().is_terminal() {
        let list: Vec<String> = candidates.iter().map(|p| p.path.clone()).collect();
        return Err(autopen::device::DeviceError::NoPort(format!(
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
        .map_err(|e| autopen::Error::io("<stdin>", e))?;
    let n: usize = s
        .trim()
        .parse()
        .map_err(|_| autopen::Error::Invalid(format!("not a port number: {:?}", s.trim())))?;
    candidates
        .get(n.wrapping_sub(1))
        .map(|p| p.path.clone())
        .ok_or_else(|| autopen::Error::Invalid(format!("no port number {n}")))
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
/// or Ctrl-C stops the job ([`autopen::device::keys::request`]).
///
/// The bar follows the acknowledged lines whatever the pace: it is drawn whenever the
/// whole percentage changes, not only when the terminal's refresh rate allows (a
/// simulated plot can run in a fraction of a second, between two refreshes), and in its
/// final state before it is cleared.
pub struct TermProgress {
    bar: indicatif::ProgressBar,
    keys: TermKeys,
    /// The whole percentage last drawn.
    drawn: Option<u64>,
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
        TermProgress {
            bar,
            keys,
            drawn: None,
        }
    }

    /// Draw the bar now when its whole percentage moved since it was last drawn.
    fn draw_when_moved(&mut self) {
        let len = self.bar.length().unwrap_or(0).max(1);
        let percent = self.bar.position().min(len) * 100 / len;
        if self.drawn != Some(percent) {
            self.drawn = Some(percent);
            self.bar.force_draw();
        }
    }

    /// Show the bar's final state, then remove it and restore the terminal.
    pub fn finish(&mut self) {
        if !self.bar.is_finished() {
            self.bar.force_draw();
        }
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
        self.draw_when_moved();
        keys::next_request(&mut self.keys, info)
    }

    /// Above the bar on a terminal; on standard error otherwise (a hidden bar prints
    /// nothing, and the controller's messages must not be lost in a log).
    fn message(&mut self, text: &str) {
        say(&self.bar, text);
    }
}

/// Print a line above a progress bar on a terminal, on standard error otherwise: a hidden
/// bar prints nothing, and the controller's messages and the sheets' progress must not be
/// lost when the output goes to a log.
pub fn say(bar: &indicatif::ProgressBar, text: &str) {
    if bar.is_hidden() {
        eprintln!("{text}");
    } else {
        bar.println(text);
    }
}

/// The job settings the arguments ask for.
fn settings(a: &PlotArgs) -> JobSettings {
    JobSettings {
        flow: if a.send_wait {
            Flow::SendWait
        } else {
            Flow::CharacterCounting
        },
        on_error: match a.on_error {
            OnErrorArg::Stop => OnError::Stop,
            OnErrorArg::Skip => OnError::Skip,
        },
        unlock: a.port.unlock,
        force: a.force,
        no_journal: a.sim,
    }
}

/// Run `autopen plot`: plan the job, then estimate it, simulate it, or connect to the
/// plotter and stream (or resume) it.
pub fn run(a: PlotArgs) -> autopen::Result<()> {
    let m = machine(&a.port.machine)?;
    if m.ebb.is_some() {
        return crate::cli::ebb_plot::run(&a, &m);
    }
    let job = PlotJob::load(&a.input, &m, &settings(&a))?;
    if a.dry_run {
        return dry_run(&job);
    }
    if a.sim {
        return sim_plot(&a, &job);
    }
    if a.capture.is_some() {
        return Err(autopen::Error::Invalid("--capture needs --sim".into()));
    }
    let mut link = open_port(&a.port, &m)?;
    let mut progress = TermProgress::new(job.lines());
    let mut session = Session::connect(&mut link, &job.options, &mut progress)?;
    let start = if a.resume {
        Start::Resume
    } else {
        Start::Fresh
    };
    let report = job.run(&mut session, start, &mut progress)?;
    if let Some(plan) = &report.resumed {
        progress.message(&format!("resumed at program line {}", plan.start + 1));
    }
    progress.finish();
    let report = report.check()?;
    println!("{}: plotted: {}", a.input.display(), report.describe());
    Ok(())
}

/// `--dry-run`: the estimate, printed.
fn dry_run(job: &PlotJob) -> autopen::Result<()> {
    let e = job.estimate()?;
    println!(
        "{}: {} lines for {}; drawing {:.1} mm, travel {:.1} mm, {} pen lifts",
        job.file.display(),
        job.lines(),
        job.machine.name,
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

/// `--sim`: the job on the simulator, its figures printed and its drawing saved.
fn sim_plot(a: &PlotArgs, job: &PlotJob) -> autopen::Result<()> {
    let mut progress = TermProgress::new(job.lines());
    let (report, sim) = job.simulate(a.sim_speed, &mut progress)?;
    progress.finish();
    let report = report.check()?;
    let st = sim.stats();
    println!(
        "{}: simulated {}: drawing {:.1} mm, travel {:.1} mm, {} pen lifts, plot time {} ({} lines, up to {} bytes in flight)",
        a.input.display(),
        job.machine.name,
        st.draw_mm,
        st.travel_mm,
        st.pen_lifts,
        hms(report.stream.plot_time),
        report.stream.acked,
        report.stream.max_unacked
    );
    if let Some(path) = &a.capture {
        save_drawing(&sim, &job.machine, path)?;
        println!("drawing saved to {}", path.display());
    }
    Ok(())
}

/// The simulator's drawing saved (SVG, PNG or JSON by extension), in bed coordinates with
/// the page upright (y down).
pub fn save_drawing(
    sim: &autopen::device::sim::Sim,
    m: &Machine,
    path: &std::path::Path,
) -> autopen::Result<()> {
    save_drawing_ink(sim.drawing(), m, path)
}

/// A drawing in machine coordinates saved (SVG, PNG or JSON by extension), in bed
/// coordinates with the page upright.
pub fn save_drawing_ink(
    mut ink: autopen::ink::Ink,
    m: &Machine,
    path: &std::path::Path,
) -> autopen::Result<()> {
    for s in &mut ink.strokes {
        for p in &mut s.points {
            *p = m.machine_to_bed(*p);
        }
    }
    autopen::render::save(&ink, path, &autopen::render::RenderOptions::default())
}
