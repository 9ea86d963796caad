//! The simulator on a pseudo-terminal, in (scaled) real time, so any G-code sender (and
//! autopen itself through the `serialport` crate) can talk to it as to a real port.

use super::Sim;
use crate::device::DeviceError;
use serialport::{SerialPort, TTYPort};
use std::io::{Read, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// A pseudo-terminal pair: the simulator keeps the master; clients open [`Pty::path`].
pub struct Pty {
    master: TTYPort,
    // kept open so the master does not see a hang-up between clients
    _slave: TTYPort,
    path: String,
}

impl Pty {
    /// Open a new pseudo-terminal pair.
    pub fn open() -> Result<Pty, DeviceError> {
        let (mut master, slave) = TTYPort::pair().map_err(|e| DeviceError::Open {
            port: "pty".into(),
            message: e.to_string(),
        })?;
        let path = slave.name().ok_or_else(|| DeviceError::Open {
            port: "pty".into(),
            message: "the pseudo-terminal has no name".into(),
        })?;
        let _ = master.set_timeout(Duration::from_millis(2));
        Ok(Pty {
            master,
            _slave: slave,
            path,
        })
    }

    /// The device path clients open.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Run `sim` on this terminal until `stop` is set: bytes from the client enter the
    /// simulator's wire at the current virtual time, which runs `speedup` times faster
    /// than the wall clock; bytes the simulator sends are written back.
    pub fn serve(
        &mut self,
        sim: &mut Sim,
        speedup: f64,
        stop: &AtomicBool,
    ) -> Result<(), DeviceError> {
        let speedup = speedup.max(1e-3);
        let start = Instant::now();
        let v0 = sim.now();
        let mut buf = [0u8; 512];
        while !stop.load(Ordering::Relaxed) {
            match self.master.read(&mut buf) {
                Ok(n) if n > 0 => sim.host_write(&buf[..n]),
                Ok(_) => {}
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(_) => std::thread::sleep(Duration::from_millis(2)),
            }
            let target = v0 + start.elapsed().as_secs_f64() * speedup;
            sim.advance_to(target, false);
            let out = sim.host_read();
            if !out.is_empty() {
                self.master.write_all(&out).map_err(|e| DeviceError::Io {
                    port: self.path.clone(),
                    message: e.to_string(),
                })?;
            }
        }
        Ok(())
    }
}

/// A simulator served on a pseudo-terminal by a background thread.
pub struct PtySim {
    path: String,
    stop: Arc<AtomicBool>,
    handle: Option<std::thread::JoinHandle<Result<Sim, DeviceError>>>,
}

impl PtySim {
    /// Start serving `sim` at `speedup` × real time.
    pub fn spawn(mut sim: Sim, speedup: f64) -> Result<PtySim, DeviceError> {
        let mut pty = Pty::open()?;
        let path = pty.path().to_string();
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let handle = std::thread::spawn(move || {
            pty.serve(&mut sim, speedup, &flag)?;
            Ok(sim)
        });
        Ok(PtySim {
            path,
            stop,
            handle: Some(handle),
        })
    }

    /// The device path to open.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Stop serving and get the simulator back (with its captured drawing).
    pub fn stop(mut self) -> Result<Sim, DeviceError> {
        self.stop.store(true, Ordering::Relaxed);
        match self.handle.take().map(|h| h.join()) {
            Some(Ok(r)) => r,
            _ => Err(DeviceError::Io {
                port: self.path.clone(),
                message: "the simulator thread failed".into(),
            }),
        }
    }
}

impl Drop for PtySim {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}
