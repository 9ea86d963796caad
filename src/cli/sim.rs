//! `autopen sim --pty`: run the simulated plotter on a pseudo-terminal for any G-code sender.

use crate::device::profile;
use crate::device::sim::Sim;
use crate::device::sim::pty::Pty;
use std::sync::atomic::AtomicBool;

/// Arguments of `autopen sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// Serve on a pseudo-terminal and print its device path.
    #[arg(long)]
    pub pty: bool,
    /// Machine profile the simulator plays.
    #[arg(long, default_value = "grbl-servo")]
    pub machine: String,
    /// Run this many times faster than real time.
    #[arg(long, default_value_t = 1.0)]
    pub speedup: f64,
    /// When the process ends (Ctrl-C), nothing is saved; with this, the drawing is saved
    /// every few seconds to this file (SVG, PNG or JSON by extension).
    #[arg(long)]
    pub capture: Option<std::path::PathBuf>,
}

/// Run `autopen sim`.
pub fn run(a: SimArgs) -> crate::Result<()> {
    if !a.pty {
        return Err(crate::Error::Invalid(
            "autopen sim serves the simulator on a pseudo-terminal: pass --pty (to plot a file on it, use `autopen plot FILE --sim`)".into(),
        ));
    }
    if a.speedup.is_nan() || a.speedup <= 0.0 {
        return Err(crate::Error::Invalid(format!(
            "--speedup must be positive, not {}",
            a.speedup
        )));
    }
    let m = crate::machine::Machine::load(&a.machine)?;
    let mut sim = Sim::new(profile::sim_config(&m));
    let mut pty = Pty::open()?;
    println!("{}", pty.path());
    println!(
        "simulated {} (GRBL 1.1h protocol) on {} at {}x real time; Ctrl-C to stop",
        m.name,
        pty.path(),
        a.speedup
    );
    let stop = AtomicBool::new(false);
    match &a.capture {
        None => pty.serve(&mut sim, a.speedup, &stop)?,
        Some(path) => loop {
            // serve in slices so the drawing can be saved as it grows
            let flag = std::sync::Arc::new(AtomicBool::new(false));
            let f2 = flag.clone();
            let timer = std::thread::spawn(move || {
                std::thread::sleep(std::time::Duration::from_secs(3));
                f2.store(true, std::sync::atomic::Ordering::Relaxed);
            });
            pty.serve(&mut sim, a.speedup, &flag)?;
            let _ = timer.join();
            let mut ink = sim.drawing();
            for s in &mut ink.strokes {
                for p in &mut s.points {
                    *p = m.machine_to_bed(*p);
                }
            }
            crate::render::save(&ink, path, &crate::render::RenderOptions::default())?;
        },
    }
    Ok(())
}
