//! The simulated board as a [`crate::device::link::Link`] in virtual time (the link is
//! [`crate::device::virtual_time`]'s, shared with the GRBL simulator): a read that finds
//! nothing runs the board until it answers or the timeout passes, so a whole job plays
//! in milliseconds, deterministically; the cable can be pulled at a chosen time, and the
//! board goes on executing what it received.

use super::sim::EbbSim;
use crate::device::virtual_time::{Simulated, VirtualLink};

/// A link to an [`EbbSim`] in virtual time.
pub type EbbSimLink<'a> = VirtualLink<'a, EbbSim>;

impl Simulated for EbbSim {
    fn now(&self) -> f64 {
        EbbSim::now(self)
    }
    fn host_write(&mut self, data: &[u8]) {
        EbbSim::host_write(self, data);
    }
    fn host_read(&mut self) -> Vec<u8> {
        EbbSim::host_read(self)
    }
    fn output_ready(&self) -> bool {
        self.has_output()
    }
    fn advance_to(&mut self, t: f64, stop_on_output: bool) {
        EbbSim::advance_to(self, t, stop_on_output);
    }
    fn link_name(&self) -> &'static str {
        "EBB simulator"
    }
}
