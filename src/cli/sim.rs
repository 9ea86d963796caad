//! `autopen sim --pty`: run the simulated plotter on a pseudo-terminal for any G-code sender.

use autopen::device::profile;
use autopen::device::sim::pty::Pty;
use autopen::device::sim::{Faults, Firmware, Sim};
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
    /// Run this many times faster than real time (`--sim-speed` is an alias, the name
    /// `plot --sim` also accepts).
    #[arg(long, visible_alias = "sim-speed", default_value_t = 1.0)]
    pub speedup: f64,
    /// The GRBL-family firmware to play: `grbl` (1.1h), `grblhal` (1 KiB receive buffer,
    /// no reset when the port opens), `fluidnc` (ESP32 boot log, then the banner).
    #[arg(long, value_enum, default_value = "grbl")]
    pub firmware: FirmwareArg,
    /// Play a board that does not reset when its port opens (no banner until asked), or
    /// with `--reset-on-open true`, one that does (grblHAL's default is not to).
    #[arg(long)]
    pub reset_on_open: Option<bool>,
    /// When the process ends (Ctrl-C), nothing is saved; with this, the drawing is saved
    /// every few seconds to this file (SVG, PNG or JSON by extension).
    #[arg(long)]
    pub capture: Option<std::path::PathBuf>,
    /// Misbehave, to try a sender (for an EBB machine: `button:K`, the PRG button pressed
    /// after K motion commands, or `firmware:X.Y.Z`): `noise:K`, `garbled-ok:K`, `overlong:K[:BYTES]`,
    /// `silent:K`, `nan-status:K`, `alarm:K:N`, `error:K:N`, `reset:K`, `stall:K` (hold
    /// every later line unanswered, reporting Idle), `freeze:K` (stop moving, reporting
    /// Run) (K: after that many answered lines; for `error`, on that line). Repeatable.
    #[arg(long = "fault", value_name = "FAULT")]
    pub faults: Vec<String>,
}

/// `--firmware`: which GRBL-family firmware the simulator plays.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FirmwareArg {
    /// Classic GRBL 1.1h.
    Grbl,
    /// grblHAL.
    Grblhal,
    /// FluidNC.
    Fluidnc,
}

impl FirmwareArg {
    /// The simulator's firmware.
    pub fn firmware(self) -> Firmware {
        match self {
            FirmwareArg::Grbl => Firmware::Grbl,
            FirmwareArg::Grblhal => Firmware::GrblHal,
            FirmwareArg::Fluidnc => Firmware::FluidNc,
        }
    }
}

/// Parse `--fault` specifications into the simulator's [`Faults`].
pub fn parse_faults(specs: &[String]) -> autopen::Result<Faults> {
    let mut f = Faults::default();
    for spec in specs {
        let bad = |why: &str| autopen::Error::Invalid(format!("--fault {spec:?}: {why}"));
        let mut parts = spec.split(':');
        let kind = parts.next().unwrap_or_default();
        let nums: Vec<u64> = parts
            .map(|p| {
                p.trim()
                    .parse::<u64>()
                    .map_err(|_| bad("not a whole number"))
            })
            .collect::<autopen::Result<_>>()?;
        let k = *nums.first().ok_or_else(|| bad("needs a line count K"))?;
        let code = || -> autopen::Result<u8> {
            let n = *nums.get(1).ok_or_else(|| bad("needs a code N"))?;
            u8::try_from(n).map_err(|_| bad("the code is at most 255"))
        };
        match kind {
            "noise" => {
                let noise = (0..4096u32).map(|i| (i.wrapping_mul(7919) % 251) as u8);
                f.noise = Some((k, noise.collect()));
            }
            "garbled-ok" => f.garbled_ok = Some((k, b"o\xffk\r\n".to_vec())),
            "overlong" => {
                let len = nums.get(1).copied().unwrap_or(65_536).min(64 << 20);
                f.overlong = Some((k, len as usize));
            }
            "silent" => f.silent_after = Some(k),
            "nan-status" => f.nan_status_after = Some(k),
            "alarm" => f.alarm_after = Some((k, code()?)),
            "error" => f.error_on = Some((k, code()?)),
            "reset" => f.reset_after = Some(k),
            "stall" => f.stall_after = Some(k),
            "freeze" => f.freeze_after = Some(k),
            _ => return Err(bad("unknown fault")),
        }
    }
    Ok(f)
}

/// Run `autopen sim`.
pub fn run(a: SimArgs) -> autopen::Result<()> {
    if !a.pty {
        return Err(autopen::Error::Invalid(
            "autopen sim serves the simulator on a pseudo-terminal: pass --pty (to plot a file on it, use `autopen plot FILE --sim`)".into(),
        ));
    }
    if a.speedup.is_nan() || a.speedup <= 0.0 {
        return Err(autopen::Error::Invalid(format!(
            "--speedup must be positive, not {}",
            a.speedup
        )));
    }
    let m = autopen::machine::Machine::load(&a.machine)?;
    if m.ebb.is_some() {
        return crate::cli::ebb_plot::serve(&m, a.speedup, &a.faults);
    }
    let firmware = a.firmware.firmware();
    let mut cfg = profile::sim_config(&m).for_firmware(firmware);
    if let Some(r) = a.reset_on_open {
        cfg.resets_on_open = r;
    }
    let mut sim = Sim::new(cfg);
    sim.inject(parse_faults(&a.faults)?);
    let mut pty = Pty::open()?;
    println!("{}", pty.path());
    println!(
        "simulated {} ({} protocol) on {} at {}x real time; Ctrl-C to stop",
        m.name,
        firmware.name(),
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
            autopen::render::save(&ink, path, &autopen::render::RenderOptions::default())?;
        },
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fault_specifications() {
        let f = parse_faults(&["error:12:20".into(), "silent:40".into()]).unwrap();
        assert_eq!(f.error_on, Some((12, 20)));
        assert_eq!(f.silent_after, Some(40));
        for bad in ["error:12", "alarm:x:1", "bogus:1", "noise", "error:1:999"] {
            let e = parse_faults(&[bad.to_string()]).unwrap_err().to_string();
            assert!(e.contains(bad), "{e}");
        }
    }
}
