//! AxiDraw, NextDraw and EggBot boards, driven directly over the EiBotBoard ("EBB")
//! protocol (`../shared/protocols/ebb/ebb.html`). The EBB executes moves but plans none,
//! so the motion is planned here:
//!
//! - [`protocol`]: the commands sent and the replies read;
//! - [`plan`]: pen paths to constant-acceleration blocks with cornering speeds, no block
//!   shorter than the board's shortest gap-free move;
//! - [`moves`]: the motors' (mixed) geometry, integer step accounting, blocks as `LM`
//!   moves, the job's command stream and its time;
//! - [`driver`]: finding and identifying the board, setting it up, streaming with the
//!   board's queue state (`QG`), the PRG button as a pause with the pen up, and resuming
//!   on the same paper from the [`journal`];
//! - [`sim`], [`link`], [`pty`]: a simulated board that follows the reference, in virtual
//!   time or on a pseudo-terminal.

pub mod driver;
pub mod journal;
pub mod link;
pub mod moves;
pub mod plan;
pub mod protocol;
pub mod pty;
pub mod sim;

use protocol::Version;

/// The EiBotBoard's USB vendor and product id.
pub const USB_ID: (u16, u16) = (0x04d8, 0xfd92);

/// Errors of the EBB backend.
#[derive(Debug, thiserror::Error)]
pub enum EbbError {
    /// The port answered `V` with something that is not an EBB's version.
    #[error(
        "{port}: not an EiBotBoard: it answered {reply:?} to V (AxiDraw and NextDraw profiles need one)"
    )]
    NotEbb {
        /// The port.
        port: String,
        /// What it said.
        reply: String,
    },
    /// The firmware is older than the profile needs.
    #[error(
        "{port}: EBB firmware {found} is older than {need}, which this profile needs (LM moves); update the firmware"
    )]
    Firmware {
        /// The port.
        port: String,
        /// The version found.
        found: Version,
        /// The version needed.
        need: String,
    },
    /// The board rejected a command.
    #[error("{port}: the board rejected {command:?}: !{code} {message}")]
    Rejected {
        /// The port.
        port: String,
        /// The command as sent (without `\r`).
        command: String,
        /// The error number.
        code: u8,
        /// The firmware's text.
        message: String,
    },
    /// The board answered something else than the command's reply.
    #[error("{port}: unexpected answer {reply:?} to {command:?}")]
    Unexpected {
        /// The port.
        port: String,
        /// The command.
        command: String,
        /// What came.
        reply: String,
    },
    /// A job cannot be resumed as asked.
    #[error("{0}")]
    Resume(String),
}
