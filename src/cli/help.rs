//! What to do about an error, for the terminal: the core's errors say what is wrong and
//! where; the advice that names a flag of this command line is added here, as a separate
//! `help:` line, so the library never speaks of flags it does not have.

use autopen::Error;
use autopen::device::DeviceError;
use autopen::error::Stop;

/// The advice for an error, if there is any to give.
pub fn help(e: &Error) -> Option<String> {
    match e {
        Error::Missing { lendable: true, .. } => Some(
            "leave them out with --missing skip, or borrow them from the built-in hands with \
             --missing fallback"
                .into(),
        ),
        Error::Missing {
            lendable: false, ..
        } => Some("leave them out with --missing skip".into()),
        Error::Unsafe { .. } => Some("plot it anyway with --force".into()),
        Error::Stopped { reason, .. } => Some(stop_help(reason).into()),
        Error::Device(d) => device_help(d).map(Into::into),
        _ => None,
    }
}

/// How to go on after a job stopped.
fn stop_help(reason: &Stop) -> &'static str {
    match reason {
        Stop::OnRequest => "continue where it stopped with --resume",
        Stop::Alarm { .. } => {
            "clear the alarm (autopen home, or --unlock), then continue with --resume"
        }
        Stop::Disconnected => "reconnect the plotter and run again with --resume",
        Stop::Reset => "check the plotter, then continue on the same paper with --resume",
    }
}

/// How to go on after a device error.
fn device_help(e: &DeviceError) -> Option<&'static str> {
    match e {
        DeviceError::Garbled { .. } => {
            Some("check the cable and the baud rate (--baud), then run again with --resume")
        }
        DeviceError::Stalled { .. } => Some(
            "reset the controller (or power it off and on), then continue on the same paper \
             with --resume",
        ),
        DeviceError::Disconnected(_) => Some("reconnect the plotter and run again with --resume"),
        DeviceError::Open { .. } | DeviceError::NoPort(_) => {
            Some("list the serial ports with `autopen ports`, then pass one with --port")
        }
        DeviceError::NotAController { .. } => {
            Some("check --port names the plotter and --baud its speed")
        }
        _ => None,
    }
}
