//! The simulator on a pseudo-terminal, in (scaled) real time, so any G-code sender (and
//! autopen itself through the `serialport` crate) can talk to it as to a real port. The
//! serving is [`crate::device::virtual_time`]'s, shared with the EBB board.

use super::Sim;
pub use crate::device::virtual_time::Pty;

/// A simulator served on a pseudo-terminal by a background thread; [`PtySim::stop`]
/// gives it back with its captured drawing.
pub type PtySim = crate::device::virtual_time::PtyServer<Sim>;
