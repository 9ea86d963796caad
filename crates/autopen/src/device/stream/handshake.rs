//! Connecting to a controller and the one-off exchanges around a job: the banner (with a
//! soft reset when none comes), the alarm check, status queries, commands sent one at a
//! time.

use super::StreamOptions;
use crate::device::DeviceError;
use crate::device::grbl::{self, Firmware, Identity, MachineState, Response, Status};
use crate::device::link::{LineReader, Link};
use crate::device::sim::Dialect;

/// What the controller said when we connected.
#[derive(Clone, Debug, PartialEq)]
pub struct Hello {
    /// Version from the banner or the build info (`1.1h`, `3.9.5`), or `marlin`.
    pub version: String,
    /// Whether a soft reset was needed to get the banner.
    pub reset: bool,
    /// The first status report, when the dialect has them.
    pub status: Option<Status>,
    /// Messages seen while connecting.
    pub messages: Vec<String>,
    /// Which GRBL-family firmware it is, its version and buffer sizes (classic GRBL
    /// for Marlin, which says nothing of the kind).
    pub identity: Identity,
}

impl Hello {
    /// `opts` for streaming to this controller: its error and alarm meanings, and its
    /// real receive buffer for character counting.
    pub fn tune(&self, opts: &StreamOptions) -> StreamOptions {
        let mut o = opts.clone();
        if o.dialect == Dialect::Grbl {
            if let Some(rx) = self.identity.rx_buffer.filter(|&rx| rx >= 64) {
                o.rx_buffer = rx;
            }
            o.identity = self.identity.clone();
        }
        o
    }
}

/// Seconds to wait for the answer to `$I` (build info); a controller that gives none
/// is taken for what its banner says.
const BUILD_INFO_TIMEOUT: f64 = 1.0;

/// Wait for the banner (a board that does not reset when the port opens is asked
/// instead; soft-reset once if nothing answers), identify the firmware (`$I`), report an
/// alarm state (unlocking with `$X` when `opts.unlock`), and return what the controller
/// said.
pub fn connect(
    link: &mut dyn Link,
    reader: &mut LineReader,
    opts: &StreamOptions,
) -> Result<Hello, DeviceError> {
    let banner = wait_for_banner(link, reader, opts)?;
    let mut messages = banner.messages;
    let mut identity = banner.identity;
    if opts.dialect == Dialect::Marlin {
        return Ok(Hello {
            version: identity.version.clone(),
            reset: banner.reset,
            status: None,
            messages,
            identity,
        });
    }
    if !banner.asked {
        messages.extend(build_info(link, reader, &mut identity)?);
    }
    let version = identity.version.clone();
    if identity.firmware != Firmware::FluidNc && !version.starts_with("1.1") {
        messages.push(format!("untested GRBL version {version}"));
    }
    let mut opts = opts.clone();
    opts.identity = identity.clone();
    let status = check_alarm(link, reader, &opts, banner.alarm)?;
    if let Some(s) = status
        .as_ref()
        .filter(|s| s.state == Some(MachineState::Idle))
    {
        identity.note_idle_status(s);
    }
    // noise before the banner (a board booting, a stale line) is not the job's concern
    let _ = reader.take_fault();
    Ok(Hello {
        version,
        reset: banner.reset,
        status,
        messages,
        identity,
    })
}

/// Ask for the build info (`$I`) and take in what it says (`[VER:]`, `[OPT:]`,
/// `[FIRMWARE:]`, …); its `[MSG:…]` lines are returned. A controller that does not
/// answer, or rejects it, keeps the identity its banner gave.
fn build_info(
    link: &mut dyn Link,
    reader: &mut LineReader,
    identity: &mut Identity,
) -> Result<Vec<String>, DeviceError> {
    link.write(b"$I\n")?;
    let mut messages = Vec::new();
    let end = link.now() + BUILD_INFO_TIMEOUT;
    while let Some(l) = reader.read_until(link, end)? {
        match grbl::parse_response(&l) {
            Response::Ok | Response::Error(_) => break,
            Response::Feedback(f) => identity.note_feedback(&f),
            Response::Message(m) => {
                identity.note_feedback(&format!("MSG:{m}"));
                messages.push(m);
            }
            _ => {}
        }
    }
    Ok(messages)
}

/// What came before and with the banner.
struct Banner {
    /// What the banner (or the build info, for a board that sent none) says.
    identity: Identity,
    /// Whether a soft reset was needed to get it.
    reset: bool,
    /// Whether the identity came from asking (`$I`) a board that sent no banner.
    asked: bool,
    /// An `ALARM:N` seen meanwhile.
    alarm: Option<u8>,
    /// `[MSG:…]` lines seen meanwhile.
    messages: Vec<String>,
}

/// What the lines before the banner said.
#[derive(Default)]
struct Heard {
    /// Other lines (a boot log, noise), for the error when no controller answers.
    seen: Vec<String>,
    alarm: Option<u8>,
    messages: Vec<String>,
}

/// Read lines until the banner (GRBL, grblHAL, FluidNC) or `start`/`ok` (Marlin) comes.
/// When none comes within the banner timeout, a GRBL-family board that does not reset
/// when its port opens is asked (`?`, then `$I`) without resetting it; when nothing
/// answers, reset once (after letting a moving machine stop) and wait again. Nothing that
/// answers like a controller is an error saying what came.
fn wait_for_banner(
    link: &mut dyn Link,
    reader: &mut LineReader,
    opts: &StreamOptions,
) -> Result<Banner, DeviceError> {
    let mut heard = Heard::default();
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
        let mut found = listen_for_banner(link, reader, opts, attempt, &mut heard)?;
        let mut asked = false;
        if found.is_none() && attempt == 0 && opts.dialect == Dialect::Grbl {
            found = ask_without_reset(link, reader, opts)?;
            asked = found.is_some();
        }
        if let Some(identity) = found {
            return Ok(Banner {
                identity,
                reset: attempt == 1,
                asked,
                alarm: heard.alarm,
                messages: heard.messages,
            });
        }
    }
    let what = match opts.dialect {
        Dialect::Grbl => "no 'Grbl 1.1' banner",
        Dialect::Marlin => "no Marlin 'start' or 'ok'",
    };
    let got = match heard.seen.first() {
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

/// Listen for the banner for the banner timeout; every other line is noted in `heard`
/// (an ESP32's boot log, FluidNC's startup messages).
fn listen_for_banner(
    link: &mut dyn Link,
    reader: &mut LineReader,
    opts: &StreamOptions,
    attempt: usize,
    heard: &mut Heard,
) -> Result<Option<Identity>, DeviceError> {
    let end = link.now() + opts.banner_timeout;
    while let Some(l) = reader.read_until(link, end)? {
        match grbl::parse_response(&l) {
            Response::Banner(_) if opts.dialect == Dialect::Grbl => {
                return Ok(Identity::from_banner(&l));
            }
            Response::MarlinStart if opts.dialect == Dialect::Marlin => {
                return Ok(Some(marlin()));
            }
            Response::Ok if opts.dialect == Dialect::Marlin && attempt == 1 => {
                return Ok(Some(marlin()));
            }
            Response::Alarm(n) => heard.alarm = Some(n),
            Response::Message(m) => heard.messages.push(m),
            _ => heard.seen.push(l),
        }
    }
    Ok(None)
}

fn marlin() -> Identity {
    Identity {
        version: "marlin".into(),
        ..Identity::default()
    }
}

/// A board that sent no banner may simply not have been reset by opening its port
/// (native USB, grblHAL): when it answers a status query, wait until it stands still and
/// ask for its build info; a `[VER:…]` there identifies it without a reset.
fn ask_without_reset(
    link: &mut dyn Link,
    reader: &mut LineReader,
    opts: &StreamOptions,
) -> Result<Option<Identity>, DeviceError> {
    if query_status(link, reader, 0.5)?.is_none() {
        return Ok(None);
    }
    wait_until_stopped(link, reader, opts.ack_timeout)?;
    let mut identity = Identity {
        version: String::new(),
        ..Identity::default()
    };
    build_info(link, reader, &mut identity)?;
    Ok((!identity.version.is_empty()).then_some(identity))
}

/// The first status report, after unlocking (`$X`, when `opts.unlock`) a controller in
/// alarm (`alarm`: an `ALARM:N` already seen) — or the alarm as an error saying what to do.
pub fn check_alarm(
    link: &mut dyn Link,
    reader: &mut LineReader,
    opts: &StreamOptions,
    alarm: Option<u8>,
) -> Result<Option<Status>, DeviceError> {
    let mut status = query_status(link, reader, 1.0)?;
    // FluidNC says `Starting` until it is ready: its real state comes after
    let ready_by = link.now() + 5.0;
    while status
        .as_ref()
        .is_some_and(|s| s.state == Some(MachineState::Starting))
        && link.now() < ready_by
    {
        let pause = link.now() + 0.1;
        while reader.read_until(link, pause)?.is_some() {}
        status = query_status(link, reader, 1.0)?;
    }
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
                opts.identity.alarm_message(code)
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
