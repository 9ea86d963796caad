//! The simulated board as a [`Link`] in virtual time: a read that finds nothing runs the
//! board until it answers or the timeout passes, so a whole job plays in milliseconds,
//! deterministically; the cable can be pulled at a chosen time.

use super::sim::EbbSim;
use crate::device::DeviceError;
use crate::device::link::Link;
use std::collections::VecDeque;
use std::time::Duration;

/// A link to an [`EbbSim`] in virtual time.
pub struct EbbSimLink<'a> {
    sim: &'a mut EbbSim,
    disconnect_at: Option<f64>,
    pending: VecDeque<u8>,
}

impl<'a> EbbSimLink<'a> {
    /// Connect to `sim`.
    pub fn new(sim: &'a mut EbbSim) -> Self {
        EbbSimLink {
            sim,
            disconnect_at: None,
            pending: VecDeque::new(),
        }
    }

    /// Pull the cable at virtual time `t`: reads and writes fail from then on, and the
    /// board goes on executing what it received.
    pub fn disconnect_at(mut self, t: f64) -> Self {
        self.disconnect_at = Some(t);
        self
    }

    /// The board behind the link.
    pub fn sim(&mut self) -> &mut EbbSim {
        self.sim
    }

    fn check_cable(&self) -> Result<(), DeviceError> {
        match self.disconnect_at {
            Some(t) if self.sim.now() >= t => {
                Err(DeviceError::Disconnected("EBB simulator".into()))
            }
            _ => Ok(()),
        }
    }
}

impl Link for EbbSimLink<'_> {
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
            self.sim.advance_to(end, true);
            self.pending.extend(self.sim.host_read());
            if self.pending.is_empty() {
                self.check_cable()?;
                return Ok(0);
            }
        }
        let n = buf.len().min(self.pending.len());
        for (i, b) in self.pending.drain(..n).enumerate() {
            buf[i] = b;
        }
        Ok(n)
    }

    fn now(&self) -> f64 {
        self.sim.now()
    }

    fn name(&self) -> String {
        "EBB simulator".into()
    }
}
