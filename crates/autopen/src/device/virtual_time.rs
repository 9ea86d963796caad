//! Simulated controllers on the host's side, once for all of them: a simulated device
//! ([`Simulated`]: the GRBL family's [`crate::device::sim::Sim`], the EBB board's
//! [`crate::device::ebb::sim::EbbSim`]) is driven through a [`Link`] in virtual time
//! ([`VirtualLink`]: a read that finds nothing runs the device until it answers or the
//! timeout passes, so a whole job plays in milliseconds, deterministically) or served on
//! a pseudo-terminal in (scaled) real time ([`PtyServer`]), so that autopen through the
//! `serialport` crate, or any other sender, talks to it as to a real port.

use super::DeviceError;
use super::link::Link;
use serialport::{SerialPort, TTYPort};
use std::collections::VecDeque;
use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A simulated controller with its own virtual clock and the two ends of its wire.
pub trait Simulated {
    /// Virtual time, seconds.
    fn now(&self) -> f64;
    /// Bytes from the host enter the wire now.
    fn host_write(&mut self, data: &[u8]);
    /// The bytes that have reached the host by now.
    fn host_read(&mut self) -> Vec<u8>;
    /// Whether bytes for the host have already arrived (a read takes them at once).
    fn output_ready(&self) -> bool;
    /// Run the device until virtual time `t` (with `stop_on_output`, until it has
    /// something for the host).
    fn advance_to(&mut self, t: f64, stop_on_output: bool);
    /// The cable was pulled now: what is on the wire is lost (the device goes on with
    /// what it received). Nothing by default.
    fn cable_pulled(&mut self) {}
    /// A name for messages.
    fn link_name(&self) -> &'static str;
}

/// The host's end of a simulated device's wire, in virtual time: a [`Link`] whose reads
/// advance the device's clock. Dropping it leaves the device as it is (so a test can
/// "reconnect" with a new link).
pub struct VirtualLink<'a, D: Simulated> {
    sim: &'a mut D,
    disconnect_at: Option<f64>,
    cut: bool,
    pending: VecDeque<u8>,
    /// Real-time pacing: speed-up over the wall clock, wall and virtual start.
    pace: Option<(f64, Instant, f64)>,
}

impl<'a, D: Simulated> VirtualLink<'a, D> {
    /// Connect to `sim`.
    pub fn new(sim: &'a mut D) -> Self {
        VirtualLink {
            sim,
            disconnect_at: None,
            cut: false,
            pending: VecDeque::new(),
            pace: None,
        }
    }

    /// Keep virtual time from running ahead of `speedup` times the wall clock (reads
    /// sleep), so that a person (or a test typing keys) can follow and steer the plot.
    pub fn paced(mut self, speedup: f64) -> Self {
        if speedup.is_finite() && speedup > 0.0 {
            self.pace = Some((speedup, Instant::now(), self.sim.now()));
        }
        self
    }

    /// Pull the cable at virtual time `t`: reads and writes fail from then on, and the
    /// device goes on executing what it received.
    pub fn disconnect_at(mut self, t: f64) -> Self {
        self.disconnect_at = Some(t);
        self
    }

    /// The device behind the link.
    pub fn sim(&mut self) -> &mut D {
        self.sim
    }

    fn check_cable(&mut self) -> Result<(), DeviceError> {
        match self.disconnect_at {
            Some(t) if self.sim.now() >= t => {
                if !std::mem::replace(&mut self.cut, true) {
                    self.sim.cable_pulled();
                }
                Err(DeviceError::Disconnected(self.sim.link_name().into()))
            }
            _ => Ok(()),
        }
    }

    /// With pacing: sleep while virtual time is ahead of the scaled wall clock.
    fn keep_pace(&self) {
        if let Some((speedup, wall, v0)) = self.pace {
            let ahead = self.sim.now() - v0 - wall.elapsed().as_secs_f64() * speedup;
            if ahead > 0.0 {
                std::thread::sleep(Duration::from_secs_f64(ahead / speedup));
            }
        }
    }
}

impl<D: Simulated> Link for VirtualLink<'_, D> {
    fn write(&mut self, data: &[u8]) -> Result<(), DeviceError> {
        self.check_cable()?;
        self.sim.host_write(data);
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, DeviceError> {
        self.check_cable()?;
        if self.pending.is_empty() {
            let mut end = self.sim.now() + timeout.as_secs_f64().max(1e-6);
            if let Some(t) = self.disconnect_at {
                end = end.min(t);
            }
            // what has already arrived is read at once; otherwise run until more arrives
            if !self.sim.output_ready() {
                self.sim.advance_to(end, true);
            }
            self.keep_pace();
            self.pending.extend(self.sim.host_read());
            if self.pending.is_empty() {
                self.check_cable()?;
                return Ok(0);
            }
        }
        let n = buf.len().min(self.pending.len());
        for (slot, b) in buf.iter_mut().zip(self.pending.drain(..n)) {
            *slot = b;
        }
        Ok(n)
    }

    fn now(&self) -> f64 {
        self.sim.now()
    }

    fn name(&self) -> String {
        self.sim.link_name().into()
    }
}

/// A pseudo-terminal pair: the server keeps the master; clients open [`Pty::path`].
pub struct Pty {
    master: TTYPort,
    // kept open so the master does not see a hang-up between clients
    _slave: TTYPort,
    path: String,
}

fn open_error(message: String) -> DeviceError {
    DeviceError::Open {
        port: "pty".into(),
        message,
    }
}

impl Pty {
    /// Open a new pseudo-terminal pair.
    pub fn open() -> Result<Pty, DeviceError> {
        let (mut master, slave) = TTYPort::pair().map_err(|e| open_error(e.to_string()))?;
        let path = slave
            .name()
            .ok_or_else(|| open_error("the pseudo-terminal has no name".into()))?;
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
    /// device's wire at the current virtual time, which runs `speedup` times faster than
    /// the wall clock; bytes the device sends are written back.
    pub fn serve<D: Simulated>(
        &mut self,
        sim: &mut D,
        speedup: f64,
        stop: &AtomicBool,
    ) -> Result<(), DeviceError> {
        let v0 = sim.now();
        self.serve_with(v0, speedup, stop, |input, t| {
            Ok(exchange(&mut *sim, input, t))
        })
    }

    /// The serving loop: each slice, what the client sent and the virtual time it is now
    /// go to `step`, which returns what the device has sent by then.
    fn serve_with(
        &mut self,
        v0: f64,
        speedup: f64,
        stop: &AtomicBool,
        mut step: impl FnMut(&[u8], f64) -> Result<Vec<u8>, DeviceError>,
    ) -> Result<(), DeviceError> {
        let speedup = speedup.max(1e-3);
        let start = Instant::now();
        let mut buf = [0u8; 512];
        while !stop.load(Ordering::Relaxed) {
            let n = match self.master.read(&mut buf) {
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => 0,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => 0,
                Err(_) => {
                    std::thread::sleep(Duration::from_millis(2));
                    0
                }
            };
            let out = step(&buf[..n], v0 + start.elapsed().as_secs_f64() * speedup)?;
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

/// One slice of serving: the client's bytes enter the wire, the device runs to virtual
/// time `t`, and what it sent by then is returned.
fn exchange<D: Simulated + ?Sized>(sim: &mut D, input: &[u8], t: f64) -> Vec<u8> {
    if !input.is_empty() {
        sim.host_write(input);
    }
    sim.advance_to(t, false);
    sim.host_read()
}

fn poisoned() -> DeviceError {
    open_error("the simulator's state was poisoned".into())
}

/// A simulated device served on a pseudo-terminal by a background thread; the device
/// stays reachable (shared) so a test can act on it or read its state while it runs.
pub struct PtyServer<D: Simulated + Send + 'static> {
    path: String,
    stop: Arc<AtomicBool>,
    sim: Arc<Mutex<D>>,
    handle: Option<std::thread::JoinHandle<Result<(), DeviceError>>>,
}

impl<D: Simulated + Send + 'static> PtyServer<D> {
    /// Serve `sim` at `speedup` × real time on a new pseudo-terminal.
    pub fn spawn(sim: D, speedup: f64) -> Result<Self, DeviceError> {
        let mut pty = Pty::open()?;
        let path = pty.path().to_string();
        let stop = Arc::new(AtomicBool::new(false));
        let v0 = sim.now();
        let sim = Arc::new(Mutex::new(sim));
        let (flag, shared) = (stop.clone(), sim.clone());
        let handle = std::thread::spawn(move || {
            pty.serve_with(v0, speedup, &flag, |input, t| {
                let mut s = shared.lock().map_err(|_| poisoned())?;
                Ok(exchange(&mut *s, input, t))
            })
        });
        Ok(PtyServer {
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

    /// The device (lock it briefly: the server thread runs it).
    pub fn sim(&self) -> Arc<Mutex<D>> {
        self.sim.clone()
    }

    /// Stop serving and get the device back (with what it drew); fails while a handle
    /// from [`PtyServer::sim`] is still held.
    pub fn stop(mut self) -> Result<D, DeviceError> {
        self.stop.store(true, Ordering::Relaxed);
        self.join()?;
        let (sim, path) = (self.sim.clone(), self.path.clone());
        drop(self);
        let held = DeviceError::Io {
            port: path,
            message: "the simulator is still held by another handle".into(),
        };
        Arc::try_unwrap(sim)
            .map_err(|_| held)?
            .into_inner()
            .map_err(|_| poisoned())
    }

    /// Serve until the thread ends (for `autopen sim --pty`, until killed).
    pub fn wait(mut self) -> Result<(), DeviceError> {
        self.join()
    }

    fn join(&mut self) -> Result<(), DeviceError> {
        match self.handle.take().map(|h| h.join()) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(DeviceError::Io {
                port: self.path.clone(),
                message: "the simulator thread failed".into(),
            }),
            None => Ok(()),
        }
    }
}

impl<D: Simulated + Send + 'static> Drop for PtyServer<D> {
    /// Stop the server thread.
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        let _ = self.join();
    }
}
