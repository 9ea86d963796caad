//! `autopen plot` and `autopen sim --pty` for machines driven over EBB (AxiDraw,
//! NextDraw): the G-code file's moves are read back into pen paths, which the EBB backend
//! plans and streams itself (`--dry-run` estimates, `--sim` plays it on the simulated
//! board, `--resume` continues after a pause, a disconnect or a crash).

use crate::cli::plot::{PlotArgs, TermProgress, hms};
use autopen::device::ebb::driver::{self, EbbJob, Outcome, PauseReason, Report, Start};
use autopen::device::ebb::link::EbbSimLink;
use autopen::device::ebb::protocol::Version;
use autopen::device::ebb::pty::EbbPty;
use autopen::device::ebb::sim::{EbbSim, EbbSimConfig};
use autopen::device::port::SerialLink;
use autopen::job::{JobSettings, PlotJob};
use autopen::machine::Machine;
use autopen::{Error, Result};

/// The firmware the simulated board reports unless told otherwise.
pub const SIM_FIRMWARE: Version = Version(3, 0, 2);

/// The EBB job of a G-code file: its pen paths, journaled beside it (not on `--sim`).
pub fn job(a: &PlotArgs, m: &Machine) -> Result<EbbJob> {
    let settings = JobSettings {
        force: a.force,
        no_journal: true,
        ..Default::default()
    };
    let plot = PlotJob::load(&a.input, m, &settings)?;
    let paths = plot.pen_paths()?;
    Ok(EbbJob::new(
        paths,
        m,
        (!a.sim).then_some(a.input.as_path()),
    )?)
}

/// Run `autopen plot` on an EBB machine.
pub fn run(a: &PlotArgs, m: &Machine) -> Result<()> {
    let job = job(a, m)?;
    if a.dry_run {
        let e = job.estimate();
        println!(
            "{}: {} EBB commands for {}; drawing {:.1} mm, travel {:.1} mm, {} pen lifts",
            a.input.display(),
            e.commands,
            m.name,
            e.draw_mm,
            e.travel_mm,
            e.pen_lifts
        );
        println!("estimated plot time: {}", hms(e.time));
        return Ok(());
    }
    if a.sim {
        return simulate(a, &job);
    }
    if a.capture.is_some() {
        return Err(Error::Invalid("--capture needs --sim".into()));
    }
    let port = driver::find_port(&a.port.port)?;
    let mut link = SerialLink::open(&port, a.port.baud.unwrap_or(m.baud))?;
    let mut progress = TermProgress::new(job.estimate().commands);
    let start = if a.resume {
        Start::Resume
    } else {
        Start::Fresh
    };
    let report = job.run(&mut link, start, &mut progress);
    progress.finish();
    describe(a, &report?)
}

/// `--sim`: the job on the simulated board in virtual time.
fn simulate(a: &PlotArgs, job: &EbbJob) -> Result<()> {
    let mut sim = EbbSim::new(EbbSimConfig::for_machine(&job.ebb, SIM_FIRMWARE));
    let mut progress = TermProgress::new(job.estimate().commands);
    let report = {
        let mut link = EbbSimLink::new(&mut sim);
        job.run(&mut link, Start::Fresh, &mut progress)
    };
    progress.finish();
    let report = report?;
    describe(a, &report)?;
    for v in sim.violations() {
        eprintln!("simulator: {v}");
    }
    if let Some(path) = &a.capture {
        crate::cli::plot::save_drawing_ink(sim.drawing(), &job.machine, path)?;
        println!("drawing saved to {}", path.display());
    }
    Ok(())
}

/// Print a finished job; a paused or cut one is an error that says how to go on.
fn describe(a: &PlotArgs, r: &Report) -> Result<()> {
    let done = format!(
        "{} of {} EBB commands sent, {} (firmware {})",
        r.sent,
        r.total,
        hms(r.plot_time),
        r.firmware
    );
    let resume = format!(
        "go on with `autopen plot {} --machine {} --resume` (same paper, carriage untouched)",
        a.input.display(),
        a.port.machine
    );
    match r.outcome {
        Outcome::Completed => {
            if let Some(k) = r.resumed_at {
                println!("resumed at command {}", k + 1);
            }
            println!("{}: plotted: {done}", a.input.display());
            Ok(())
        }
        Outcome::Paused(why) => {
            let what = match why {
                PauseReason::Button => "paused by the board's button",
                PauseReason::Hold => "paused",
                PauseReason::Stop => "stopped on request",
            };
            Err(Error::Invalid(format!(
                "{}: {what}, pen up, after {done}; {resume}",
                a.input.display()
            )))
        }
        Outcome::Disconnected => Err(Error::Invalid(format!(
            "{}: the connection to the board was lost after {done}; the board finishes what it \
             received; {resume}",
            a.input.display()
        ))),
    }
}

/// `autopen sim --pty` for an EBB machine: serve the simulated board until killed.
pub fn serve(m: &Machine, speedup: f64, faults: &[String]) -> Result<()> {
    let Some(ebb) = &m.ebb else {
        return Err(Error::Invalid(format!("{} is not an EBB machine", m.name)));
    };
    let mut cfg = EbbSimConfig::for_machine(ebb, SIM_FIRMWARE);
    for spec in faults {
        let bad = |why: &str| Error::Invalid(format!("--fault {spec:?}: {why}"));
        match spec.split_once(':') {
            Some(("button", k)) => {
                cfg.button_after = Some(k.trim().parse().map_err(|_| bad("not a whole number"))?)
            }
            Some(("firmware", v)) => {
                let (a, b, c) = autopen::machine::ebb::parse_version(v)
                    .ok_or_else(|| bad("not a version like 2.7.0"))?;
                cfg.firmware = Version(a, b, c);
            }
            _ => return Err(bad("an EBB board takes button:K or firmware:X.Y.Z")),
        }
    }
    let firmware = cfg.firmware;
    let pty = EbbPty::spawn(EbbSim::new(cfg), speedup)?;
    println!("{}", pty.path());
    println!(
        "simulated {} (EiBotBoard, firmware {firmware}) on {} at {speedup}x real time; Ctrl-C to stop",
        m.name,
        pty.path()
    );
    Ok(pty.wait()?)
}
