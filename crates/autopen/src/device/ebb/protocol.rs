//! The EBB commands the backend sends and the replies it reads, as the command reference
//! (`../shared/protocols/ebb/ebb.html`) gives them in the default ("legacy") reply mode:
//! commands answer `OK`, `QG` and `V` answer one line, `QS` and `QB` a line then `OK`, and
//! an error is `!N Err: text` followed by `OK`.

/// A firmware version, `major.minor.patch`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Version(pub u32, pub u32, pub u32);

impl Version {
    /// The version in a `V` reply (`EBBv13_and_above EB Firmware Version 2.4.2`): the text
    /// after `Firmware Version `; `None` when the reply is not an EBB's.
    pub fn from_reply(reply: &str) -> Option<Version> {
        if !reply.starts_with("EBB") {
            return None;
        }
        let (_, v) = reply.split_once("Firmware Version ")?;
        let v: String = v
            .trim()
            .chars()
            .take_while(|c| c.is_ascii_digit() || *c == '.')
            .collect();
        let (a, b, c) = crate::machine::ebb::parse_version(&v)?;
        Some(Version(a, b, c))
    }
}

impl std::fmt::Display for Version {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}.{}.{}", self.0, self.1, self.2)
    }
}

/// One command to the board.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Command {
    /// `V`: the firmware version.
    Version,
    /// `EM,m1,m2`: enable the motors and set the step mode (zeroes the step counters).
    EnableMotors(u32, u32),
    /// `SC,param,value`: servo and stepper configuration.
    Configure(u32, u32),
    /// `SR,ms`: servo power timeout.
    ServoTimeout(u32),
    /// `SP,1|0[,ms]`: pen up (`true`) or down, then wait `ms` before the next command.
    Pen(bool, u32),
    /// `LM,r1,s1,a1,r2,s2,a2,3`: a constant-acceleration move, accumulators cleared.
    Move(LowLevel),
    /// `QG`: the general status byte.
    QueryGeneral,
    /// `QS`: the motors' step positions.
    QuerySteps,
}

/// The numbers of an `LM` move: per motor its initial rate, steps and acceleration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct LowLevel {
    /// Initial rates (added to the step accumulator every 40 µs; 2³¹ = one step).
    pub rate: [i64; 2],
    /// Signed step counts.
    pub steps: [i64; 2],
    /// Added to the rate every 40 µs.
    pub accel: [i64; 2],
}

impl Command {
    /// The command as sent, with its `\r`.
    pub fn wire(&self) -> String {
        match self {
            Command::Version => "V\r".into(),
            Command::EnableMotors(a, b) => format!("EM,{a},{b}\r"),
            Command::Configure(p, v) => format!("SC,{p},{v}\r"),
            Command::ServoTimeout(ms) => format!("SR,{ms}\r"),
            Command::Pen(up, 0) => format!("SP,{}\r", u8::from(*up)),
            Command::Pen(up, ms) => format!("SP,{},{ms}\r", u8::from(*up)),
            Command::Move(m) => format!(
                "LM,{},{},{},{},{},{},3\r",
                m.rate[0], m.steps[0], m.accel[0], m.rate[1], m.steps[1], m.accel[1]
            ),
            Command::QueryGeneral => "QG\r".into(),
            Command::QuerySteps => "QS\r".into(),
        }
    }

    /// Whether the command goes through the board's motion queue (so it takes one of the
    /// few places there and must be paced).
    pub fn queued(&self) -> bool {
        matches!(
            self,
            Command::Pen(..) | Command::Move(_) | Command::EnableMotors(..)
        )
    }
}

/// The `QG` status byte.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct General(pub u8);

impl General {
    /// Parse the reply (two hex digits).
    pub fn parse(reply: &str) -> Option<General> {
        let t = reply.trim();
        (t.len() == 2)
            .then(|| u8::from_str_radix(t, 16).ok())
            .flatten()
            .map(General)
    }
    /// The PRG button was pressed since the last query (bit 5).
    pub fn button(self) -> bool {
        self.0 & 0x20 != 0
    }
    /// The pen is up (bit 4).
    pub fn pen_up(self) -> bool {
        self.0 & 0x10 != 0
    }
    /// A command is waiting in the FIFO (bit 0): no room for another without blocking.
    pub fn fifo_full(self) -> bool {
        self.0 & 0x01 != 0
    }
    /// Nothing executing, nothing queued, motors still (bits 0–3 all 0).
    pub fn idle(self) -> bool {
        self.0 & 0x0f == 0
    }
}

/// An error line (`!6 Err: Invalid parameter value`): its number and text.
pub fn error_reply(line: &str) -> Option<(u8, String)> {
    let rest = line.strip_prefix('!')?;
    let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
    let code = digits.parse().ok()?;
    Some((code, rest[digits.len()..].trim().to_string()))
}

/// The two step positions of a `QS` reply (`1421,-429`).
pub fn steps_reply(line: &str) -> Option<[i64; 2]> {
    let (a, b) = line.trim().split_once(',')?;
    Some([a.trim().parse().ok()?, b.trim().parse().ok()?])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replies_parse_as_the_reference_gives_them() {
        let v = Version::from_reply("EBBv13_and_above EB Firmware Version 2.4.2").unwrap();
        assert_eq!(v, Version(2, 4, 2));
        assert!(Version(2, 7, 0) > v);
        assert_eq!(Version::from_reply("Grbl 1.1h ['$' for help]"), None);
        let g = General::parse("3E").unwrap();
        assert!(g.button() && g.pen_up() && !g.fifo_full() && !g.idle());
        assert!(General::parse("10").unwrap().idle());
        assert_eq!(General::parse("OK"), None);
        assert_eq!(
            error_reply("!8 Err: Unknown command 'B:42'"),
            Some((8, "Err: Unknown command 'B:42'".into()))
        );
        assert_eq!(steps_reply("1421,-429"), Some([1421, -429]));
        assert_eq!(Command::Pen(true, 120).wire(), "SP,1,120\r");
        assert_eq!(Command::Pen(false, 0).wire(), "SP,0\r");
    }
}
