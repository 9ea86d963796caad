//! The simulated board on a pseudo-terminal, in (scaled) real time, so autopen (through
//! the `serialport` crate, as on a real port) or any EBB program can drive it. The
//! serving is [`crate::device::virtual_time`]'s, shared with the GRBL simulator.

use super::sim::EbbSim;

/// A board served on a pseudo-terminal by a background thread; the board stays
/// reachable ([`EbbPty::sim`]) so a test can press its button or read its state.
pub type EbbPty = crate::device::virtual_time::PtyServer<EbbSim>;
