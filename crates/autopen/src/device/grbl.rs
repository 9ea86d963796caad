//! The GRBL 1.1 protocol as the host sees it: the lines a controller sends back (`ok`,
//! `error:N`, `ALARM:N`, `[MSG:…]`, `<…>` status reports, the banner) parsed into
//! [`Response`], and the meaning of every error and alarm number — for classic GRBL and
//! for the two descendants that speak its protocol with differences a sender must know,
//! grblHAL and FluidNC ([`Firmware`], [`Identity`]).

pub use super::firmware::{Firmware, Identity};

/// GRBL's serial receive buffer, the budget for character-counting streaming.
pub const RX_BUFFER: usize = 128;
/// Real-time command: status report query.
pub const STATUS_QUERY: u8 = b'?';
/// Real-time command: feed hold.
pub const FEED_HOLD: u8 = b'!';
/// Real-time command: cycle start / resume.
pub const CYCLE_START: u8 = b'~';
/// Real-time command: soft reset.
pub const SOFT_RESET: u8 = 0x18;
/// Real-time command: jog cancel.
pub const JOG_CANCEL: u8 = 0x85;
/// Real-time command (grblHAL only): the tool change is done; a cycle start continues.
pub const TOOL_CHANGE_ACK: u8 = 0xA3;

/// The machine state of a status report.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MachineState {
    /// Idle.
    Idle,
    /// Executing motion.
    Run,
    /// Feed hold: `true` while still decelerating (`Hold:1`), `false` once stopped (`Hold:0`).
    Hold(bool),
    /// Jogging.
    Jog,
    /// Alarm lock.
    Alarm,
    /// Safety door.
    Door(u8),
    /// Check mode (`$C`).
    Check,
    /// Homing cycle.
    Home,
    /// Sleep.
    Sleep,
    /// grblHAL: a tool change (`M6`) waits for the operator (acknowledge with
    /// [`TOOL_CHANGE_ACK`], then cycle start).
    Tool,
    /// FluidNC: still starting up (not yet accepting motion).
    Starting,
}

impl MachineState {
    fn parse(s: &str) -> Option<MachineState> {
        let (name, sub) = match s.split_once(':') {
            Some((n, d)) => (n, d.parse::<u8>().ok()),
            None => (s, None),
        };
        Some(match name {
            "Idle" => MachineState::Idle,
            "Run" => MachineState::Run,
            "Hold" => MachineState::Hold(sub == Some(1)),
            "Jog" => MachineState::Jog,
            "Alarm" => MachineState::Alarm,
            "Door" => MachineState::Door(sub.unwrap_or(0)),
            "Check" => MachineState::Check,
            "Home" => MachineState::Home,
            "Sleep" => MachineState::Sleep,
            "Tool" => MachineState::Tool,
            "Starting" => MachineState::Starting,
            _ => return None,
        })
    }

    /// The state as GRBL writes it.
    pub fn as_grbl(&self) -> String {
        match self {
            MachineState::Idle => "Idle".into(),
            MachineState::Run => "Run".into(),
            MachineState::Hold(moving) => format!("Hold:{}", u8::from(*moving)),
            MachineState::Jog => "Jog".into(),
            MachineState::Alarm => "Alarm".into(),
            MachineState::Door(d) => format!("Door:{d}"),
            MachineState::Check => "Check".into(),
            MachineState::Home => "Home".into(),
            MachineState::Sleep => "Sleep".into(),
            MachineState::Tool => "Tool".into(),
            MachineState::Starting => "Starting".into(),
        }
    }
}

/// A `<…>` status report.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Status {
    /// The machine state (`None` only when the report was unreadable there).
    pub state: Option<MachineState>,
    /// Machine position, when reported.
    pub mpos: Option<[f64; 3]>,
    /// Work position, when reported.
    pub wpos: Option<[f64; 3]>,
    /// Work coordinate offset, when reported (GRBL sends it every few reports).
    pub wco: Option<[f64; 3]>,
    /// Current feed (mm/min) and spindle speed.
    pub feed_speed: Option<(f64, f64)>,
    /// Free planner blocks and free receive-buffer bytes.
    pub buffer: Option<(u32, u32)>,
    /// Line number being executed.
    pub line: Option<u32>,
    /// Input pins that are active (`XYZPDHRS`).
    pub pins: Option<String>,
    /// Feed, rapid and spindle overrides in percent.
    pub overrides: Option<[u32; 3]>,
}

impl Status {
    /// The work position: `WPos`, or `MPos − WCO` when a WCO is known.
    pub fn work_position(&self, last_wco: [f64; 3]) -> Option<[f64; 3]> {
        if let Some(w) = self.wpos {
            return Some(w);
        }
        let m = self.mpos?;
        let o = self.wco.unwrap_or(last_wco);
        Some([m[0] - o[0], m[1] - o[1], m[2] - o[2]])
    }
}

/// One line sent by the controller.
#[derive(Clone, Debug, PartialEq)]
pub enum Response {
    /// The line was accepted.
    Ok,
    /// The line was rejected with GRBL error `N`.
    Error(u8),
    /// An alarm.
    Alarm(u8),
    /// The welcome banner after a reset, with the version text (`1.1h`).
    Banner(String),
    /// A `<…>` status report.
    Status(Status),
    /// A `[MSG:…]` feedback message.
    Message(String),
    /// Any other `[…]` feedback (`[GC:…]`, `[VER:…]`, `[OPT:…]`, `[PRB:…]`, …).
    Feedback(String),
    /// A `$N=V` setting line (answer to `$$`).
    Setting(u32, String),
    /// Marlin's `start` line after a reset.
    MarlinStart,
    /// Anything else, kept verbatim.
    Other(String),
    /// A line that has the form of an answer (`ok`, `error:`, `ALARM:`, `<…>`) but does
    /// not parse, or a status report whose position is not a finite number of a plausible
    /// size: a garbled line the streamer must not act on (kept verbatim, for the error).
    Garbled(String),
}

/// Largest position magnitude (mm) a status report can plausibly give: a report beyond
/// it is garbage on the wire, never a place for a resume to travel to.
pub const MAX_POSITION: f64 = 1.0e5;

/// Three coordinates, each finite and within [`MAX_POSITION`]: NaN, infinities and
/// absurd values are refused, so they never reach a journal or a resume.
fn parse_xyz(s: &str) -> Option<[f64; 3]> {
    let mut it = s.split(',').map(|v| v.trim().parse::<f64>());
    let x = it.next()?.ok()?;
    let y = it.next()?.ok()?;
    let z = match it.next() {
        Some(v) => v.ok()?,
        None => 0.0,
    };
    let p = [x, y, z];
    p.iter()
        .all(|v| v.is_finite() && v.abs() <= MAX_POSITION)
        .then_some(p)
}

/// Whether every position field of a status report body that is present parses (see
/// [`parse_xyz`]).
fn positions_valid(body: &str) -> bool {
    body.split('|').skip(1).all(|f| match f.split_once(':') {
        Some(("MPos" | "WPos" | "WCO", v)) => parse_xyz(v).is_some(),
        _ => true,
    })
}

/// Parse a status report body (between `<` and `>`).
pub fn parse_status(body: &str) -> Status {
    let mut st = Status::default();
    let mut fields = body.split('|');
    st.state = fields.next().and_then(MachineState::parse);
    for f in fields {
        let Some((k, v)) = f.split_once(':') else {
            continue;
        };
        match k {
            "MPos" => st.mpos = parse_xyz(v),
            "WPos" => st.wpos = parse_xyz(v),
            "WCO" => st.wco = parse_xyz(v),
            "FS" | "F" => {
                let mut it = v.split(',').map(|x| x.parse::<f64>().ok());
                let feed = it.next().flatten();
                let speed = it.next().flatten().unwrap_or(0.0);
                st.feed_speed = feed.map(|f| (f, speed));
            }
            "Bf" => {
                let mut it = v.split(',').map(|x| x.parse::<u32>().ok());
                if let (Some(Some(a)), Some(Some(b))) = (it.next(), it.next()) {
                    st.buffer = Some((a, b));
                }
            }
            "Ln" => st.line = v.parse().ok(),
            "Pn" => st.pins = Some(v.to_string()),
            "Ov" => {
                let v: Vec<u32> = v.split(',').filter_map(|x| x.parse().ok()).collect();
                if v.len() == 3 {
                    st.overrides = Some([v[0], v[1], v[2]]);
                }
            }
            _ => {}
        }
    }
    st
}

/// Parse one line from the controller (without the line ending).
pub fn parse_response(line: &str) -> Response {
    let l = line.trim();
    if l == "ok" {
        return Response::Ok;
    }
    if let Some(n) = l.strip_prefix("error:") {
        return match n.trim().parse() {
            Ok(n) => Response::Error(n),
            Err(_) => Response::Garbled(l.to_string()),
        };
    }
    if let Some(n) = l.strip_prefix("ALARM:") {
        return match n.trim().parse() {
            Ok(n) => Response::Alarm(n),
            Err(_) => Response::Garbled(l.to_string()),
        };
    }
    if let Some(body) = l.strip_prefix('<').and_then(|s| s.strip_suffix('>')) {
        let st = parse_status(body);
        if st.state.is_none() || !positions_valid(body) {
            return Response::Garbled(l.to_string());
        }
        return Response::Status(st);
    }
    if l.starts_with('<') || l.starts_with("ok") {
        return Response::Garbled(l.to_string());
    }
    if let Some(body) = l.strip_prefix("[MSG:").and_then(|s| s.strip_suffix(']')) {
        return Response::Message(body.to_string());
    }
    if let Some(body) = l.strip_prefix('[').and_then(|s| s.strip_suffix(']')) {
        return Response::Feedback(body.to_string());
    }
    if let Some((_, version)) = super::firmware::banner(l) {
        return Response::Banner(version);
    }
    if let Some(rest) = l.strip_prefix('$')
        && let Some((n, v)) = rest.split_once('=')
        && let Ok(n) = n.parse()
    {
        return Response::Setting(n, v.to_string());
    }
    if l == "start" {
        return Response::MarlinStart;
    }
    Response::Other(l.to_string())
}

/// What GRBL 1.1 error number `n` means.
pub fn error_message(n: u8) -> &'static str {
    match n {
        1 => "G-code words consist of a letter and a value. Letter was not found.",
        2 => "Numeric value format is not valid or missing an expected value.",
        3 => "Grbl '$' system command was not recognized or supported.",
        4 => "Negative value received for an expected positive value.",
        5 => "Homing cycle is not enabled via settings.",
        6 => "Minimum step pulse time must be greater than 3usec.",
        7 => "EEPROM read failed. Reset and restored to default values.",
        8 => {
            "Grbl '$' command cannot be used unless Grbl is IDLE. Ensures smooth operation during a job."
        }
        9 => "G-code locked out during alarm or jog state.",
        10 => "Soft limits cannot be enabled without homing also enabled.",
        11 => "Max characters per line exceeded. Line was not processed and executed.",
        12 => "Grbl '$' setting value exceeds the maximum step rate supported.",
        13 => "Safety door detected as opened and door state initiated.",
        14 => "Build info or startup line exceeded EEPROM line length limit.",
        15 => "Jog target exceeds machine travel. Command ignored.",
        16 => "Jog command with no '=' or contains prohibited g-code.",
        17 => "Laser mode requires PWM output.",
        20 => "Unsupported or invalid g-code command found in block.",
        21 => "More than one g-code command from same modal group found in block.",
        22 => "Feed rate has not yet been set or is undefined.",
        23 => "G-code command in block requires an integer value.",
        24 => {
            "Two G-code commands that both require the use of the XYZ axis words were detected in the block."
        }
        25 => "A G-code word was repeated in the block.",
        26 => {
            "A G-code command implicitly or explicitly requires XYZ axis words in the block, but none were detected."
        }
        27 => "N line number value is not within the valid range of 1 - 9,999,999.",
        28 => {
            "A G-code command was sent, but is missing some required P or L value words in the line."
        }
        29 => {
            "Grbl supports six work coordinate systems G54-G59. G59.1, G59.2, and G59.3 are not supported."
        }
        30 => {
            "The G53 G-code command requires either a G0 seek or G1 feed motion mode to be active. A different motion was active."
        }
        31 => "There are unused axis words in the block and G80 motion mode cancel is active.",
        32 => {
            "A G2 or G3 arc was commanded but there are no XYZ axis words in the selected plane to trace the arc."
        }
        33 => {
            "The motion command has an invalid target. G2, G3, and G38.2 generates this error, if the arc is impossible to generate or if the probe target is the current position."
        }
        34 => {
            "A G2 or G3 arc, traced with the radius definition, had a mathematical error when computing the arc geometry."
        }
        35 => {
            "A G2 or G3 arc, traced with the offset definition, is missing the IJK offset word in the selected plane to trace the arc."
        }
        36 => {
            "There are unused, leftover G-code words that aren't used by any command in the block."
        }
        37 => {
            "The G43.1 dynamic tool length offset command cannot apply an offset to an axis other than its configured axis."
        }
        38 => "Tool number greater than max supported value.",
        _ => "Unknown error code.",
    }
}

/// What GRBL 1.1 alarm number `n` means.
pub fn alarm_message(n: u8) -> &'static str {
    match n {
        1 => {
            "Hard limit triggered. Machine position is likely lost due to sudden and immediate halt. Re-homing is highly recommended."
        }
        2 => {
            "G-code motion target exceeds machine travel. Machine position safely retained. Alarm may be unlocked."
        }
        3 => {
            "Reset while in motion. Grbl cannot guarantee position. Lost steps are likely. Re-homing is highly recommended."
        }
        4 => {
            "Probe fail. The probe is not in the expected initial state before starting probe cycle."
        }
        5 => {
            "Probe fail. Probe did not contact the workpiece within the programmed travel for G38.2 and G38.4."
        }
        6 => "Homing fail. Reset during active homing cycle.",
        7 => "Homing fail. Safety door was opened during active homing cycle.",
        8 => {
            "Homing fail. Cycle failed to clear limit switch when pulling off. Try increasing pull-off setting or check wiring."
        }
        9 => "Homing fail. Could not find limit switch within search distance.",
        _ => "Unknown alarm code.",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_kind() {
        assert_eq!(parse_response("ok"), Response::Ok);
        assert_eq!(parse_response("error:20\r"), Response::Error(20));
        assert_eq!(parse_response("ALARM:2"), Response::Alarm(2));
        assert_eq!(
            parse_response("Grbl 1.1h ['$' for help]"),
            Response::Banner("1.1h".into())
        );
        assert_eq!(
            parse_response("[MSG:'$H'|'$X' to unlock]"),
            Response::Message("'$H'|'$X' to unlock".into())
        );
        assert_eq!(
            parse_response("[GC:G0 G54 G17 G21 G90 G94 M5 M9 T0 F0 S0]"),
            Response::Feedback("GC:G0 G54 G17 G21 G90 G94 M5 M9 T0 F0 S0".into())
        );
        assert_eq!(
            parse_response("$110=500.000"),
            Response::Setting(110, "500.000".into())
        );
    }

    #[test]
    fn garbled_answers_and_impossible_positions_are_not_acted_on() {
        for l in [
            "error:x",
            "ALARM:",
            "ok\u{fffd}",
            "<Idle|MPos:NaN,0.000,0.000|FS:0,0>",
            "<Run|MPos:1.000,inf,0.000>",
            "<Idle|WPos:1e300,0,0>",
            "<Idle|MPos:1.0,2.0,3.0|WCO:nan,0,0>",
            "<Sleepy|MPos:1.0,2.0,3.0>",
            "<Idle|MPos:1.0",
        ] {
            assert!(
                matches!(parse_response(l), Response::Garbled(_)),
                "{l}: {:?}",
                parse_response(l)
            );
        }
        assert!(matches!(
            parse_response("<Idle|MPos:1.000,-2.500,0.000|FS:0,0>"),
            Response::Status(_)
        ));
    }

    #[test]
    fn status_fields() {
        let Response::Status(s) = parse_response(
            "<Hold:1|MPos:1.808,-2.5,0.000|Bf:12,101|FS:552,30|Ln:7|WCO:1.000,0.000,0.000|Pn:XZ|Ov:100,50,100>",
        ) else {
            panic!("not a status")
        };
        assert_eq!(s.state, Some(MachineState::Hold(true)));
        assert_eq!(s.mpos, Some([1.808, -2.5, 0.0]));
        assert_eq!(s.buffer, Some((12, 101)));
        assert_eq!(s.feed_speed, Some((552.0, 30.0)));
        assert_eq!(s.line, Some(7));
        assert_eq!(s.pins.as_deref(), Some("XZ"));
        assert_eq!(s.overrides, Some([100, 50, 100]));
        assert_eq!(s.work_position([0.0; 3]), Some([0.808, -2.5, 0.0]));
        assert_eq!(MachineState::Hold(false).as_grbl(), "Hold:0");
    }

    #[test]
    fn tables_are_complete() {
        for n in (1..=17).chain(20..=38) {
            assert_ne!(error_message(n), "Unknown error code.", "error {n}");
        }
        for n in 1..=9 {
            assert_ne!(alarm_message(n), "Unknown alarm code.", "alarm {n}");
        }
    }
}
