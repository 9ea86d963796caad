//! Which member of the GRBL family a controller is, told by what it says: the banner
//! (`Grbl 1.1h …`, `GrblHAL 1.1f …`, `Grbl 3.9 [FluidNC v3.9.5 …]`), the `$I` build info
//! (`[VER:…]`, `[OPT:…]`, `[FIRMWARE:grblHAL]`, `[BOARD:…]`, `[NEWOPT:…]`), the
//! controller's own enumerations of its error and alarm numbers (grblHAL `$EE`/`$EA`) and
//! the free receive buffer of an idle status report (`Bf:`). The numbers past classic
//! GRBL's (errors above 38, alarms above 9) mean different things on grblHAL and FluidNC,
//! so their meaning is looked up per firmware.

use super::grbl::{self, Status};
use std::collections::BTreeMap;

/// A member of the GRBL family.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Firmware {
    /// Classic GRBL 1.1 (AVR): 128-byte receive buffer, 15 planner blocks.
    #[default]
    Grbl,
    /// grblHAL: GRBL 1.1 on 32-bit boards, 1 KiB receive buffer, `Tool` state, more
    /// error and alarm numbers, often no reset when the port opens.
    GrblHal,
    /// FluidNC (ESP32): YAML configuration, `Starting` state, plain log lines, resets
    /// and prints a boot log when the port opens.
    FluidNc,
}

impl Firmware {
    /// The firmware's own name.
    pub fn name(&self) -> &'static str {
        match self {
            Firmware::Grbl => "GRBL",
            Firmware::GrblHal => "grblHAL",
            Firmware::FluidNc => "FluidNC",
        }
    }
}

/// What a controller told about itself.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Identity {
    /// The firmware.
    pub firmware: Firmware,
    /// Its version as the banner gives it (`1.1h`, `1.1f`, `3.9.5`), or the build info
    /// when no banner came.
    pub version: String,
    /// The build info's version (`[VER:1.1h.20190830:…]` → `1.1h.20190830`).
    pub build: Option<String>,
    /// Receive buffer bytes a character-counting sender may fill (`[OPT:]`, else the
    /// free bytes of an idle status report), when the controller said.
    pub rx_buffer: Option<usize>,
    /// Planner blocks, when the controller said.
    pub planner_blocks: Option<usize>,
    /// The board or machine name (`[BOARD:…]`, FluidNC's `[MSG:Machine: …]`).
    pub board: Option<String>,
    /// Error meanings the controller enumerated (grblHAL `$EE`).
    pub errors: BTreeMap<u16, String>,
    /// Alarm meanings the controller enumerated (grblHAL `$EA`).
    pub alarms: BTreeMap<u16, String>,
    /// grblHAL: the controller enumerates its errors and alarms (`[NEWOPT:ENUMS…]`).
    pub enumerates: bool,
}

/// The firmware and version a banner line names, if it is a GRBL-family banner.
pub fn banner(line: &str) -> Option<(Firmware, String)> {
    let l = line.trim();
    if let Some(rest) = l.strip_prefix("GrblHAL ") {
        return Some((Firmware::GrblHal, first_word(rest)));
    }
    let rest = l.strip_prefix("Grbl ")?;
    if let Some(v) = fluidnc_version(rest) {
        return Some((Firmware::FluidNc, v));
    }
    Some((Firmware::Grbl, first_word(rest)))
}

fn first_word(s: &str) -> String {
    s.split_whitespace().next().unwrap_or("").to_string()
}

/// The version after `FluidNC v` (`3.9.5`), when the text names FluidNC.
fn fluidnc_version(s: &str) -> Option<String> {
    let at = s.find("FluidNC")?;
    let rest = s[at + "FluidNC".len()..].trim_start();
    let v = first_word(rest);
    let v = v.trim_start_matches('v').trim_end_matches([']', ':']);
    Some(v.to_string())
}

impl Identity {
    /// The identity a banner gives (the `$I` answer may refine it).
    pub fn from_banner(line: &str) -> Option<Identity> {
        let (firmware, version) = banner(line)?;
        Some(Identity {
            firmware,
            version,
            ..Identity::default()
        })
    }

    /// Take in one `[…]` feedback body (without the brackets) of the `$I` answer or of
    /// an enumeration; other lines change nothing.
    pub fn note_feedback(&mut self, body: &str) {
        let Some((key, value)) = body.split_once(':') else {
            return;
        };
        match key {
            "VER" => self.note_version(value),
            "OPT" => {
                let f: Vec<&str> = value.split(',').collect();
                self.planner_blocks = f.get(1).and_then(|v| v.trim().parse().ok());
                if let Some(rx) = f.get(2).and_then(|v| v.trim().parse().ok()) {
                    self.rx_buffer = Some(rx);
                }
            }
            "FIRMWARE" if value.trim().eq_ignore_ascii_case("grblHAL") => {
                self.firmware = Firmware::GrblHal
            }
            "BOARD" => self.board = Some(value.trim().to_string()),
            "NEWOPT" => self.enumerates = value.split(',').any(|o| o == "ENUMS"),
            "ERRORCODE" => note_code(&mut self.errors, value),
            "ALARMCODE" => note_code(&mut self.alarms, value),
            "MSG" => {
                if let Some(name) = value.trim().strip_prefix("Machine:") {
                    self.board = Some(name.trim().to_string());
                }
            }
            _ => {}
        }
    }

    /// `[VER:1.1h.20190830:…]`, `[VER:1.1f.20240101:…]` or
    /// `[VER:3.9 FluidNC v3.9.5 (wifi-esp32) :…]`.
    fn note_version(&mut self, value: &str) {
        let build = match fluidnc_version(value) {
            Some(v) => {
                self.firmware = Firmware::FluidNc;
                Some(v)
            }
            None => value
                .split(':')
                .next()
                .map(|v| v.trim().to_string())
                .filter(|v| !v.is_empty()),
        };
        if self.version.is_empty()
            && let Some(b) = &build
        {
            self.version = b.clone();
        }
        self.build = build;
    }

    /// Take in an idle status report: its free receive bytes are the buffer when the
    /// build info did not give one (FluidNC reports it only there).
    pub fn note_idle_status(&mut self, s: &Status) {
        if self.rx_buffer.is_none()
            && let Some((_, rx)) = s.buffer
            && rx > 0
        {
            self.rx_buffer = Some(rx as usize);
        }
    }

    /// What error number `n` means on this controller.
    pub fn error_message(&self, n: u8) -> String {
        if let Some(m) = self.errors.get(&u16::from(n)) {
            return m.clone();
        }
        let own = match self.firmware {
            Firmware::Grbl => None,
            Firmware::GrblHal => grblhal_error(n),
            Firmware::FluidNc => fluidnc_error(n),
        };
        match own {
            Some(m) => m.to_string(),
            None if n <= 38 => grbl::error_message(n).to_string(),
            None => format!(
                "{} error {n} (not in autopen's table)",
                self.firmware.name()
            ),
        }
    }

    /// What alarm number `n` means on this controller.
    pub fn alarm_message(&self, n: u8) -> String {
        if let Some(m) = self.alarms.get(&u16::from(n)) {
            return m.clone();
        }
        let own = match self.firmware {
            Firmware::Grbl => None,
            Firmware::GrblHal => grblhal_alarm(n),
            Firmware::FluidNc => fluidnc_alarm(n),
        };
        match own {
            Some(m) => m.to_string(),
            None if n <= 9 => grbl::alarm_message(n).to_string(),
            None => format!(
                "{} alarm {n} (not in autopen's table)",
                self.firmware.name()
            ),
        }
    }

    /// One line naming the controller: firmware, version, buffers, board.
    pub fn describe(&self) -> String {
        let mut s = format!("{} {}", self.firmware.name(), self.version);
        if let Some(b) = self.build.as_ref().filter(|b| **b != self.version) {
            s.push_str(&format!(" (build {b})"));
        }
        if let Some(rx) = self.rx_buffer {
            s.push_str(&format!(", receive buffer {rx} bytes"));
        }
        if let Some(b) = self.planner_blocks {
            s.push_str(&format!(", {b} planner blocks"));
        }
        if let Some(b) = &self.board {
            s.push_str(&format!(", {b}"));
        }
        s
    }
}

/// `n||short|long` or `n|text`: the last non-empty field is the meaning.
fn note_code(table: &mut BTreeMap<u16, String>, value: &str) {
    let mut f = value.split('|');
    let Some(Ok(n)) = f.next().map(|n| n.trim().parse::<u16>()) else {
        return;
    };
    if let Some(m) = f.map(str::trim).rfind(|m| !m.is_empty()) {
        table.insert(n, m.to_string());
    }
}

/// grblHAL's error numbers that differ from or extend GRBL's (its `errors.h`).
fn grblhal_error(n: u8) -> Option<&'static str> {
    Some(match n {
        40 => "A tool change is pending (M6): acknowledge it, then cycle start.",
        45 => "A limit switch is engaged.",
        46 => "Homing is required before motion.",
        50 => "Emergency stop is active.",
        _ => return None,
    })
}

/// grblHAL's alarm numbers past GRBL's (its `alarms.h`).
fn grblhal_alarm(n: u8) -> Option<&'static str> {
    Some(match n {
        10 => "Emergency stop. Release it, then reset.",
        11 => "Homing required: home the machine (or unlock) before motion.",
        12 => "A limit switch was engaged when the machine started.",
        _ => return None,
    })
}

/// FluidNC's error numbers past GRBL's (its `Error.h`).
fn fluidnc_error(n: u8) -> Option<&'static str> {
    Some(match n {
        40 => "A startup pin is active (CheckStartupPins).",
        60..=83 => "A file system error (SD card or flash).",
        110 => "Authentication failed.",
        130 => "The jog was cancelled.",
        152 => "The configuration is invalid: check config.yaml ($Config/Filename).",
        _ => return None,
    })
}

/// FluidNC's alarm numbers past GRBL's (its `Alarm.h`).
fn fluidnc_alarm(n: u8) -> Option<&'static str> {
    Some(match n {
        10 => "Spindle control failed.",
        11 => "A startup pin is active.",
        12 => "Homing failed: a switch is ambiguous.",
        13 => "Hard stop: reset to continue.",
        14 => "The machine is not homed.",
        15 => "Initialisation failed.",
        16 => "An I/O expander was reset.",
        17 => "A G-code error stopped the program.",
        18 => "A hard limit was hit while probing.",
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn banners_name_their_firmware() {
        assert_eq!(
            banner("Grbl 1.1h ['$' for help]"),
            Some((Firmware::Grbl, "1.1h".into()))
        );
        assert_eq!(
            banner("GrblHAL 1.1f ['$' or '$HELP' for help]"),
            Some((Firmware::GrblHal, "1.1f".into()))
        );
        assert_eq!(
            banner("Grbl 3.9 [FluidNC v3.9.5 (wifi-esp32) '$' for help]"),
            Some((Firmware::FluidNc, "3.9.5".into()))
        );
        assert_eq!(banner("start"), None);
    }

    #[test]
    fn build_info_refines_the_banner() {
        // grblHAL in compatibility mode introduces itself as Grbl
        let mut id = Identity::from_banner("Grbl 1.1f ['$' for help]").unwrap();
        for l in [
            "VER:1.1f.20240101:",
            "OPT:VNMHTSL,100,1023,3,0",
            "NEWOPT:ENUMS,RT+,HOME,TC",
            "FIRMWARE:grblHAL",
            "BOARD:T41U5XBB",
            "ERRORCODE:79||Something new|Something new the table does not have.",
        ] {
            id.note_feedback(l);
        }
        assert_eq!(id.firmware, Firmware::GrblHal);
        assert_eq!(id.version, "1.1f");
        assert_eq!(id.build.as_deref(), Some("1.1f.20240101"));
        assert_eq!(id.rx_buffer, Some(1023));
        assert_eq!(id.planner_blocks, Some(100));
        assert!(id.enumerates);
        assert_eq!(
            id.error_message(79),
            "Something new the table does not have."
        );
        assert!(id.error_message(40).contains("tool change"));
        assert!(id.alarm_message(10).contains("Emergency stop"));
        let mut f = Identity::default();
        f.note_feedback("VER:3.9 FluidNC v3.9.5 (wifi-esp32) :");
        f.note_feedback("MSG:Machine: Pen plotter");
        assert_eq!(f.firmware, Firmware::FluidNc);
        assert_eq!(f.version, "3.9.5");
        assert_eq!(f.board.as_deref(), Some("Pen plotter"));
        // the same number, three meanings
        assert!(f.alarm_message(10).contains("Spindle"));
        assert!(Identity::default().alarm_message(10).contains("not in"));
        assert_eq!(f.alarm_message(1), grbl::alarm_message(1));
    }
}
