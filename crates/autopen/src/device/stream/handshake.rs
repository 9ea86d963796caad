//! Connecting to a controller and the one-off exchanges around a job: the banner (with a
//! soft reset when none comes), the alarm check, status queries, commands sent one at a
//! time.

use super::StreamOptions;
use crate::device::DeviceError;
use crate::device::grbl::{self, MachineState, Response, Status};
use crate::device::link::{LineReader, Link};
use crate::device::sim::Dialect;

/// What the controller said when we connected.
#[derive(Clone, Debug, PartialEq)]
pub struct Hello {
    /// Version from the banner (`1.1h`), or `marlin`.
    pub version: String,
    /// Whether a soft reset was needed to get the banner.
    pub reset: bool,
    /// The first status report, when the dialect has them.
    pub status: Option<Status>,
    /// Messages seen while connecting.
    pub messages: Vec<String>,
}

/// Wait for the banner (soft-reset once if it does not come), report an alarm state
/// (unlocking with `$X` when `opts.unlock`), and return what the controller said.
pub fn connect(
    link: &mut dyn Link,
    reader: &mut LineReader,
    opts: &StreamOptions,
) -> Result<Hello, DeviceError> {
    let banner = wait_for_banner(link, reader, opts)?;
    let mut messages = banner.messages;
    if opts.dialect == Dialect::Marlin {
        return Ok(Hello {
            version: banner.version,
            reset: banner.reset,
            status: None,
            messages,
        });
    }
    let version = banner.version;
    if version.split('.').next() != Some("1") || !version.starts_with("1.1") {
        messages.push(format!("untested GRBL version {version}"));
    }
    let status = check_alarm(link, reader, opts, banner.alarm)?;
    // noise before the banner (a board booting, a stale line) is not the job's concern
    let _ = reader.take_fault();
    Ok(Hello {
        version,
        reset: banner.reset,
        status,
        messages,
    })
}

/// What came before and with the banner.
struct Banner {
    /// Version from the banner (`1.1h`), or `marlin`.
    version: String,
    /// Whether a soft reset was needed to get it.
    reset: bool,
    /// An `ALARM:N` seen meanwhile.
    alarm: Option<u8>,
    /// `[MSG:…]` lines seen meanwhile.
    messages: Vec<String>,
}

/// Read lines until the banner (GRBL) or `start`/`ok` (Marlin) comes; when none comes
/// within the banner timeout, reset once (GRBL: after letting a moving machine stop) and
/// wait again. Nothing that answers like a controller is an error saying what came.
fn wait_for_banner(
    link: &mut dyn Link,
    reader: &mut LineReader,
    opts: &StreamOptions,
) -> Result<Banner, DeviceError> {
    let mut seen: Vec<String> = Vec::new();
    let mut alarm: Option<u8> = None;
    let mut messages = Vec::new();
    let mut version = None;
    for attempt in 0..2 {
        if attempt == 1 {
            match opts.dialect {
                Dialect::Grbl => {
                    // a controller that kept the state of an interrupted job may still be
                    // moving: a reset now would stop it dead (ALARM:3, position lost), so
                    // let it finish what it has first
                    wait_until_stopped(link, reader, opts.ack_timeout)?;
                    link.write(&[grbl::SOFT_RESET])?
                }
                Dialect::Marlin => link.write(b"M115\n")?,
            }
        }
        let end = link.now() + opts.banner_timeout;
        while link.now() < end && version.is_none() {
            let Some(l) = reader.read_until(link, end)? else {
                break;
            };
            match grbl::parse_response(&l) {
                Response::Banner(v) if opts.dialect == Dialect::Grbl => version = Some(v),
                Response::MarlinStart if opts.dialect == Dialect::Marlin => {
                    version = Some("marlin".into())
                }
                Response::Ok if opts.dialect == Dialect::Marlin && attempt == 1 => {
                    version = Some("marlin".into())
                }
                Response::Alarm(n) => alarm = Some(n),
                Response::Message(m) => messages.push(m),
                _ => seen.push(l),
            }
        }
        if let Some(version) = version.take() {
            return Ok(Banner {
                version,
                reset: attempt == 1,
                alarm,
                messages,
            });
        }
    }
    let what = match opts.dialect {
        Dialect::Grbl => "no 'Grbl 1.1' banner",
        Dialect::Marlin => "no Marlin 'start' or 'ok'",
    };
    let got = match seen.first() {
        Some(l) => format!(" (it sent {:?})", l.chars().take(40).collect::<String>()),
        None => " (it sent nothing)".into(),
    };
    Err(DeviceError::NotAController {
        port: link.name(),
        message: format!(
            "{what} within {:.1} s, even after a reset{got}",
            opts.banner_timeout
        ),
    })
}

/// The first status report, after unlocking (`$X`, when `opts.unlock`) a controller in
/// alarm (`alarm`: an `ALARM:N` already seen) — or the alarm as an error saying what to do.
pub fn check_alarm(
    link: &mut dyn Link,
    reader: &mut LineReader,
    opts: &StreamOptions,
    alarm: Option<u8>,
) -> Result<Option<Status>, DeviceError> {
    let status = query_status(link, reader, 1.0)?;
    let in_alarm = status
        .as_ref()
        .is_some_and(|s| s.state == Some(MachineState::Alarm));
    if !in_alarm && alarm.is_none() {
        return Ok(status);
    }
    let code = alarm.unwrap_or(0);
    if !opts.unlock {
        return Err(DeviceError::Alarm {
            port: link.name(),
            code,
            meaning: if code == 0 {
                "locked; homing or unlock required".into()
            } else {
                grbl::alarm_message(code).into()
            },
            hint: "; home it (autopen home) or pass --unlock to send $X".into(),
        });
    }
    link.write(b"$X\n")?;
    wait_ok(link, reader, 2.0, "$X")?;
    query_status(link, reader, 1.0)
}

/// Poll status reports until the machine is not moving (or nothing answers, or
/// `timeout` seconds pass).
fn wait_until_stopped(
    link: &mut dyn Link,
    reader: &mut LineReader,
    timeout: f64,
) -> Result<(), DeviceError> {
    let end = link.now() + timeout;
    while link.now() < end {
        let Some(s) = query_status(link, reader, 0.5)? else {
            return Ok(());
        };
        let moving = matches!(
            s.state,
            Some(
                MachineState::Run
                    | MachineState::Jog
                    | MachineState::Home
                    | MachineState::Hold(true)
            )
        );
        if !moving {
            return Ok(());
        }
        let pause = link.now() + 0.2;
        while link.now() < pause {
            if reader.read_until(link, pause)?.is_none() {
                break;
            }
        }
    }
    Ok(())
}

/// Ask for a status report and wait up to `timeout` seconds for it.
pub fn query_status(
    link: &mut dyn Link,
    reader: &mut LineReader,
    timeout: f64,
) -> Result<Option<Status>, DeviceError> {
    link.write(&[grbl::STATUS_QUERY])?;
    let end = link.now() + timeout;
    while link.now() < end {
        match reader.read_until(link, end)? {
            Some(l) => {
                if let Response::Status(s) = grbl::parse_response(&l) {
                    return Ok(Some(s));
                }
            }
            None => break,
        }
    }
    Ok(None)
}

/// Wait for `ok` (error on `error:N` or timeout).
pub fn wait_ok(
    link: &mut dyn Link,
    reader: &mut LineReader,
    timeout: f64,
    what: &str,
) -> Result<(), DeviceError> {
    let end = link.now() + timeout;
    while link.now() < end {
        let Some(l) = reader.read_until(link, end)? else {
            break;
        };
        match grbl::parse_response(&l) {
            Response::Ok => return Ok(()),
            Response::Error(code) => {
                return Err(DeviceError::Rejected {
                    line: 0,
                    text: what.into(),
                    code,
                    meaning: grbl::error_message(code).into(),
                });
            }
            Response::Alarm(code) => {
                return Err(DeviceError::Alarm {
                    port: link.name(),
                    code,
                    meaning: grbl::alarm_message(code).into(),
                    hint: String::new(),
                });
            }
            _ => {}
        }
    }
    Err(DeviceError::Timeout {
        port: link.name(),
        seconds: timeout,
        what: format!("answer to {what}"),
    })
}

/// Send lines one at a time, each waiting for its `ok` (machine commands: pen, jog, origin).
pub fn send_commands(
    link: &mut dyn Link,
    reader: &mut LineReader,
    lines: &[String],
    timeout: f64,
) -> Result<(), DeviceError> {
    for l in lines {
        link.write(format!("{l}\n").as_bytes())?;
        wait_ok(link, reader, timeout, l)?;
    }
    Ok(())
}
