//! Machine setup from the terminal: `autopen ports`, `status`, `pen up|down`, `jog`,
//! `home`, `origin`.

use super::plot::{PortArgs, machine, open_port, options};
use autopen::device::grbl::{self, MachineState};
use autopen::device::link::{LineReader, Link};
use autopen::device::stream;
use autopen::device::{DeviceError, port};
use std::io::IsTerminal;
use std::time::Duration;

/// Pen position for `autopen pen`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PenArg {
    /// Lift the pen.
    Up,
    /// Lower the pen.
    Down,
}

/// Arguments of `autopen pen`.
#[derive(Debug, clap::Args)]
pub struct PenArgs {
    /// Up or down.
    #[arg(value_enum)]
    pub position: PenArg,
    /// Port, baud, machine.
    #[command(flatten)]
    pub port: PortArgs,
}

/// Arguments of `autopen jog`.
#[derive(Debug, clap::Args)]
pub struct JogArgs {
    /// Port, baud, machine.
    #[command(flatten)]
    pub port: PortArgs,
    /// Move once by this much in X (mm) and exit, instead of the interactive arrow keys.
    #[arg(long, allow_hyphen_values = true)]
    pub x: Option<f64>,
    /// Move once by this much in Y (mm) and exit.
    #[arg(long, allow_hyphen_values = true)]
    pub y: Option<f64>,
    /// Jog feed, mm/min.
    #[arg(long, default_value_t = 2000.0)]
    pub feed: f64,
}

/// Arguments of the commands that only need a connection.
#[derive(Debug, clap::Args)]
pub struct ConnArgs {
    /// Port, baud, machine.
    #[command(flatten)]
    pub port: PortArgs,
}

/// `autopen ports`: list the serial ports.
pub fn ports() -> autopen::Result<()> {
    let list = port::list()?;
    if list.is_empty() {
        println!("no serial ports found");
    }
    for p in &list {
        println!("{}", p.describe());
    }
    if let Ok(p) = port::choose(&list) {
        println!("--port auto would use {p}");
    }
    Ok(())
}

fn connect(a: &PortArgs) -> autopen::Result<(port::SerialLink, LineReader, stream::StreamOptions)> {
    let m = machine(&a.machine)?;
    let mut link = open_port(a, &m)?;
    let mut reader = LineReader::new();
    let opts = options(&m, a.unlock);
    stream::connect(&mut link, &mut reader, &opts)?;
    Ok((link, reader, opts))
}

fn fmt_status(s: &grbl::Status) -> String {
    let mut out = s.state.map(|st| st.as_grbl()).unwrap_or_else(|| "?".into());
    if let Some(p) = s.mpos {
        out.push_str(&format!("  machine X{:.3} Y{:.3} Z{:.3}", p[0], p[1], p[2]));
    }
    if let Some(p) = s.work_position([0.0; 3]) {
        out.push_str(&format!("  work X{:.3} Y{:.3} Z{:.3}", p[0], p[1], p[2]));
    }
    if let Some((f, sp)) = s.feed_speed {
        out.push_str(&format!("  feed {f:.0} spindle {sp:.0}"));
    }
    out
}

/// `autopen status`.
pub fn status(a: ConnArgs) -> autopen::Result<()> {
    let m = machine(&a.port.machine)?;
    let mut link = open_port(&a.port, &m)?;
    let mut reader = LineReader::new();
    let opts = stream::StreamOptions {
        unlock: false,
        ..options(&m, false)
    };
    match stream::connect(&mut link, &mut reader, &opts) {
        Ok(h) => {
            if opts.dialect == autopen::device::sim::Dialect::Marlin {
                println!("{}: Marlin", link.name());
            } else {
                // firmware, version, receive buffer and planner sizes, board
                println!("{}: {}", link.name(), h.identity.describe());
            }
            if let Some(mut s) = h.status.clone() {
                // status reports carry the work offset only now and then: ask for it
                if s.wco.is_none() && s.wpos.is_none() {
                    s.wco = work_offset(&mut link, &mut reader).ok().flatten();
                }
                println!("{}", fmt_status(&s));
            }
            for msg in &h.messages {
                println!("[MSG:{msg}]");
            }
            Ok(())
        }
        // an alarm is a status, not a failure to report it
        Err(DeviceError::Alarm { code, meaning, .. }) => {
            println!("{}: Alarm {code}: {meaning}", link.name());
            Ok(())
        }
        Err(e) => Err(e.into()),
    }
}

/// The work coordinate offset (G54 + G92) from `$#`.
fn work_offset(
    link: &mut dyn Link,
    reader: &mut LineReader,
) -> Result<Option<[f64; 3]>, DeviceError> {
    link.write(b"$#\n")?;
    let mut sum = [0.0; 3];
    let mut seen = false;
    let end = link.now() + 2.0;
    while let Some(l) = reader.read_until(link, end)? {
        match grbl::parse_response(&l) {
            grbl::Response::Feedback(f) => {
                if let Some(v) = f.strip_prefix("G54:").or_else(|| f.strip_prefix("G92:")) {
                    let xyz: Vec<f64> = v.split(',').filter_map(|x| x.parse().ok()).collect();
                    for (i, x) in xyz.iter().take(3).enumerate() {
                        sum[i] += x;
                    }
                    seen = true;
                }
            }
            grbl::Response::Ok | grbl::Response::Error(_) => break,
            _ => {}
        }
    }
    Ok(seen.then_some(sum))
}

/// `autopen pen up|down`.
pub fn pen(a: PenArgs) -> autopen::Result<()> {
    let (mut link, mut reader, opts) = connect(&a.port)?;
    let lines = match a.position {
        PenArg::Up => &opts.pen.up,
        PenArg::Down => &opts.pen.down,
    };
    stream::send_commands(&mut link, &mut reader, lines, 10.0)?;
    Ok(())
}

/// `autopen home`.
pub fn home(a: ConnArgs) -> autopen::Result<()> {
    let m = machine(&a.port.machine)?;
    if !m.homing {
        return Err(autopen::Error::Invalid(format!(
            "machine {} has no homing switches (homing = false in its profile)",
            m.name
        )));
    }
    let mut link = open_port(&a.port, &m)?;
    let mut reader = LineReader::new();
    // homing is what clears the power-up alarm: connect with unlock semantics off but
    // accept the alarm
    let opts = options(&m, false);
    match stream::connect(&mut link, &mut reader, &opts) {
        Ok(_) | Err(DeviceError::Alarm { .. }) => {}
        Err(e) => return Err(e.into()),
    }
    stream::send_commands(&mut link, &mut reader, &["$H".to_string()], 120.0)?;
    println!("homed");
    Ok(())
}

/// `autopen origin`: make the current position the work origin (G10 L20 P1 X0 Y0).
pub fn origin(a: ConnArgs) -> autopen::Result<()> {
    let (mut link, mut reader, _) = connect(&a.port)?;
    stream::send_commands(
        &mut link,
        &mut reader,
        &["G10 L20 P1 X0 Y0".to_string()],
        5.0,
    )?;
    println!("work origin set here");
    Ok(())
}

fn jog_once(
    link: &mut dyn Link,
    reader: &mut LineReader,
    dx: f64,
    dy: f64,
    feed: f64,
) -> Result<(), DeviceError> {
    let cmd = format!("$J=G91 G21 X{dx:.3} Y{dy:.3} F{feed:.0}");
    stream::send_commands(link, reader, &[cmd], 5.0)
}

/// `autopen jog`: arrow keys move the head by the selected step; 1–4 choose the step,
/// space cancels a jog, q quits.
pub fn jog(a: JogArgs) -> autopen::Result<()> {
    let (mut link, mut reader, _) = connect(&a.port)?;
    if a.x.is_some() || a.y.is_some() {
        jog_once(
            &mut link,
            &mut reader,
            a.x.unwrap_or(0.0),
            a.y.unwrap_or(0.0),
            a.feed,
        )?;
        wait_idle(&mut link, &mut reader)?;
        return Ok(());
    }
    if !std::io::stdin().is_terminal() {
        return Err(autopen::Error::Invalid(
            "interactive jogging needs a terminal; use --x/--y for a single move".into(),
        ));
    }
    use crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};
    let steps = [0.1, 1.0, 10.0, 50.0];
    let mut step = 1usize;
    println!("arrows: move; 1-4: step 0.1/1/10/50 mm; space: cancel; q: quit");
    crossterm::terminal::enable_raw_mode().map_err(|e| autopen::Error::io("<terminal>", e))?;
    let result = (|| -> autopen::Result<()> {
        loop {
            if !event::poll(Duration::from_millis(250)).unwrap_or(false) {
                continue;
            }
            let Ok(Event::Key(k)) = event::read() else {
                continue;
            };
            if k.kind != KeyEventKind::Press {
                continue;
            }
            let s = steps[step];
            match k.code {
                KeyCode::Left => jog_once(&mut link, &mut reader, -s, 0.0, a.feed)?,
                KeyCode::Right => jog_once(&mut link, &mut reader, s, 0.0, a.feed)?,
                KeyCode::Up => jog_once(&mut link, &mut reader, 0.0, s, a.feed)?,
                KeyCode::Down => jog_once(&mut link, &mut reader, 0.0, -s, a.feed)?,
                KeyCode::Char(c @ '1'..='4') => {
                    step = (c as u8 - b'1') as usize;
                    print!("step {} mm\r\n", steps[step]);
                }
                KeyCode::Char(' ') => link.write(&[grbl::JOG_CANCEL])?,
                KeyCode::Char('q') | KeyCode::Esc => return Ok(()),
                KeyCode::Char('c') if k.modifiers.contains(KeyModifiers::CONTROL) => {
                    link.write(&[grbl::JOG_CANCEL])?;
                    return Ok(());
                }
                _ => {}
            }
        }
    })();
    let _ = crossterm::terminal::disable_raw_mode();
    result
}

fn wait_idle(link: &mut dyn Link, reader: &mut LineReader) -> Result<(), DeviceError> {
    let end = link.now() + 120.0;
    while link.now() < end {
        if let Some(s) = stream::query_status(link, reader, 1.0)?
            && s.state == Some(MachineState::Idle)
        {
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    Err(DeviceError::Timeout {
        port: link.name(),
        seconds: 120.0,
        what: "the move to finish".into(),
    })
}
