//! The simulated board on a pseudo-terminal, in (scaled) real time, so autopen (through
//! the `serialport` crate, as on a real port) or any EBB program can drive it.

use super::sim::EbbSim;
use crate::device::DeviceError;
use serialport::{SerialPort, TTYPort};
use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A board served on a pseudo-terminal by a background thread; the board stays
/// reachable (shared) so a test can press its button or read its state.
pub struct EbbPty {
    path: String,
    stop: Arc<AtomicBool>,
    sim: Arc<Mutex<EbbSim>>,
    handle: Option<std::thread::JoinHandle<Result<(), DeviceError>>>,
}

fn open_error(message: String) -> DeviceError {
    DeviceError::Open {
        port: "pty".into(),
        message,
    }
}

impl EbbPty {
    /// Serve `sim` at `speedup` × real time on a new pseudo-terminal.
    pub fn spawn(sim: EbbSim, speedup: f64) -> Result<EbbPty, DeviceError> {
        let (mut master, slave) = TTYPort::pair().map_err(|e| open_error(e.to_string()))?;
        let path = slave
            .name()
            .ok_or_else(|| open_error("the pseudo-terminal has no name".into()))?;
        let _ = master.set_timeout(Duration::from_millis(1));
        let stop = Arc::new(AtomicBool::new(false));
        let sim = Arc::new(Mutex::new(sim));
        let (flag, shared, name) = (stop.clone(), sim.clone(), path.clone());
        let handle = std::thread::spawn(move || {
            let _slave = slave; // kept open: no hang-up between clients
            serve(&mut master, &shared, speedup.max(1e-3), &flag, &name)
        });
        Ok(EbbPty {
            path,
            stop,
            sim,
            handle: Some(handle),
        })
    }

    /// The device path to open.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// The board (lock it briefly: the server thread runs it).
    pub fn sim(&self) -> Arc<Mutex<EbbSim>> {
        self.sim.clone()
    }

    /// Serve until `stop` is set (for `autopen sim --pty`, on this thread).
    pub fn wait(mut self) -> Result<(), DeviceError> {
        match self.handle.take().map(|h| h.join()) {
            Some(Ok(r)) => r,
            _ => Err(open_error("the simulator thread failed".into())),
        }
    }
}

impl Drop for EbbPty {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// Bytes from the client enter the board at the current virtual time, which runs
/// `speedup` times faster than the wall clock; the board's replies are written back.
fn serve(
    master: &mut TTYPort,
    sim: &Mutex<EbbSim>,
    speedup: f64,
    stop: &AtomicBool,
    name: &str,
) -> Result<(), DeviceError> {
    let start = Instant::now();
    let v0 = sim.lock().map(|s| s.now()).unwrap_or(0.0);
    let mut buf = [0u8; 512];
    while !stop.load(Ordering::Relaxed) {
        let n = match master.read(&mut buf) {
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => 0,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => 0,
            Err(_) => {
                std::thread::sleep(Duration::from_millis(2));
                0
            }
        };
        let out = {
            let Ok(mut s) = sim.lock() else {
                return Err(open_error("the simulator's state was poisoned".into()));
            };
            let target = v0 + start.elapsed().as_secs_f64() * speedup;
            s.advance_to(target, false);
            if n > 0 {
                s.host_write(&buf[..n]);
            }
            s.host_read()
        };
        if !out.is_empty() {
            master.write_all(&out).map_err(|e| DeviceError::Io {
                port: name.to_string(),
                message: e.to_string(),
            })?;
        }
    }
    Ok(())
}
