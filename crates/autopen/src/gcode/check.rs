//! Checks of a G-code file before it is plotted: a file cut short (its last line has no
//! line end, so the last command may be a fragment: `G1 X35.688 Y1` of `Y187.2`) and a
//! program that leaves the pen on the paper at the end are refused before any byte is
//! sent, since ink cannot be taken back. `autopen plot` (and `--dry-run`) runs them;
//! `--force` goes on anyway.

use super::parse::{ProgramLine, excerpt, normalize, split_lines};
use crate::error::{Error, Result};
use crate::machine::{Machine, PenModel};
use std::path::Path;

/// Refuse a file that looks truncated or leaves the pen down (see the module documentation);
/// `pen` says how the machine's pen commands move the pen. The error names the file, the
/// line and at most one line's text (shortened); it is [`Error::Unsafe`], so a caller can
/// offer to plot anyway.
pub fn preflight(text: &str, program: &[ProgramLine], pen: &PenModel, file: &Path) -> Result<()> {
    if let Some((number, line)) = incomplete_last_line(text) {
        return Err(Error::Unsafe {
            file: file.to_path_buf(),
            line: number,
            message: format!(
                "the file ends in the middle of a line (\"{}\" has no line end): it looks \
                 truncated, and a cut command can draw a stray stroke; complete the file",
                excerpt(line)
            ),
        });
    }
    if let Some(number) = pen_down_at_end(program, pen) {
        return Err(Error::Unsafe {
            file: file.to_path_buf(),
            line: number,
            message: "the program puts the pen down here and never lifts it again: the job \
                      would end with the pen on the paper (a truncated or hand-edited file?); \
                      add the pen-up command at the end"
                .to_string(),
        });
    }
    Ok(())
}

/// The last line (1-based number and text) when the text does not end with a line end and
/// that line holds a command (a last line of only blanks or a comment is harmless).
pub fn incomplete_last_line(text: &str) -> Option<(usize, &str)> {
    if text.is_empty() || text.ends_with(['\n', '\r']) {
        return None;
    }
    let (count, last) = split_lines(text)
        .enumerate()
        .last()
        .map(|(i, l)| (i + 1, l))?;
    let command = normalize(last).map_or(true, |n| !n.is_empty());
    command.then_some((count, last))
}

/// How a line moves the pen: `Some(true)` down, `Some(false)` up, `None` not at all.
/// It follows the simulator's pen models: a servo on the spindle output (`M3`/`M4` with an
/// `S` nearer the pen-down value, `M5` up), a Z-axis pen (down at or below the height
/// between the profile's up and down Z), a Marlin servo (`M280` with an `S` angle).
struct PenTracker<'a> {
    model: &'a PenModel,
    /// The modal spindle value (GRBL keeps `S` between lines).
    s: Option<f64>,
}

impl PenTracker<'_> {
    fn moves_pen(&mut self, line: &ProgramLine) -> Option<bool> {
        let p = &line.parsed;
        if let Some(s) = p.get('S') {
            self.s = Some(s);
        }
        match *self.model {
            PenModel::Spindle { down_s, up_s } => {
                if p.has('M', 50) {
                    return Some(false);
                }
                if !(p.has('M', 30) || p.has('M', 40)) {
                    return None;
                }
                let s = self.s.unwrap_or(0.0);
                Some(match up_s {
                    Some(up) => (s - down_s).abs() < (s - up).abs(),
                    None => s > 0.0,
                })
            }
            PenModel::ZBelow(z) => p.get('Z').map(|v| v <= z + 1e-9),
            PenModel::Servo { down, up } => {
                if !p.has('M', 2800) {
                    return None;
                }
                let s = p.get('S')?;
                Some((s - down).abs() < (s - up).abs())
            }
        }
    }
}

/// The line number of the last pen-down command when no pen-up follows it.
pub fn pen_down_at_end(program: &[ProgramLine], pen: &PenModel) -> Option<usize> {
    let mut tracker = PenTracker {
        model: pen,
        s: None,
    };
    let mut down_at = None;
    for l in program {
        match tracker.moves_pen(l) {
            Some(true) => down_at = Some(l.number),
            Some(false) => down_at = None,
            None => {}
        }
    }
    down_at
}

/// How the profile's pen commands move the pen, read from the commands themselves:
/// `M280 … S<angle>` is a servo, a `Z` word is a Z-axis pen, `M3 S<value>` a spindle servo.
pub fn pen_model(m: &Machine) -> PenModel {
    let word = |lines: &[String], letter: char, need: Option<(char, u32)>| {
        lines.iter().find_map(|l| {
            let p = super::parse::parse_line(l).ok()?;
            if let Some((c, code)) = need
                && !p.has(c, code)
            {
                return None;
            }
            p.get(letter)
        })
    };
    let (down, up) = (&m.pen.down, &m.pen.up);
    if let (Some(d), Some(u)) = (
        word(down, 'S', Some(('M', 2800))),
        word(up, 'S', Some(('M', 2800))),
    ) {
        return PenModel::Servo { down: d, up: u };
    }
    if let (Some(d), Some(u)) = (word(down, 'Z', None), word(up, 'Z', None)) {
        return PenModel::ZBelow((d + u) / 2.0);
    }
    let down_s = word(down, 'S', Some(('M', 30))).unwrap_or(1000.0);
    let up_s = word(up, 'S', Some(('M', 30)));
    PenModel::Spindle { down_s, up_s }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gcode::parse::parse_program;

    fn servo() -> PenModel {
        PenModel::Spindle {
            down_s: 30.0,
            up_s: None,
        }
    }

    #[test]
    fn a_cut_last_line_is_found() {
        assert_eq!(
            incomplete_last_line("G21\nG1 X35.688 Y1"),
            Some((2, "G1 X35.688 Y1"))
        );
        assert_eq!(incomplete_last_line("G21\nG1 X1\n"), None);
        assert_eq!(incomplete_last_line("G21\r\nG1 X1\r\n"), None);
        assert_eq!(incomplete_last_line("G21\rG1 X1\r"), None);
        assert_eq!(incomplete_last_line("G21\nM5\n; end"), None);
        assert_eq!(incomplete_last_line("G21\rG1 X1"), Some((2, "G1 X1")));
    }

    #[test]
    fn the_pen_left_down_is_found() {
        let path = Path::new("p.gcode");
        let p = parse_program("M5\nG0 X1 Y1\nM3 S30\nG1 X2 Y2\n", path).unwrap();
        assert_eq!(pen_down_at_end(&p, &servo()), Some(3));
        let p = parse_program("M5\nM3 S30\nG1 X2 Y2\nM5\nG0 X0 Y0\n", path).unwrap();
        assert_eq!(pen_down_at_end(&p, &servo()), None);
        let z = PenModel::ZBelow(1.5);
        let p = parse_program("G0 Z3\nG1 Z0 F1000\nG1 X2 Y2\n", path).unwrap();
        assert_eq!(pen_down_at_end(&p, &z), Some(2));
        let p = parse_program("G1 Z0\nG1 X2\nG0 Z3\n", path).unwrap();
        assert_eq!(pen_down_at_end(&p, &z), None);
        let m = PenModel::Servo {
            down: 40.0,
            up: 90.0,
        };
        let p = parse_program("M280 P0 S90\nM280 P0 S40\nG1 X1 Y1\n", path).unwrap();
        assert_eq!(pen_down_at_end(&p, &m), Some(2));
    }

    #[test]
    fn preflight_errors_name_the_line_and_are_unsafe() {
        let path = Path::new("cut.gcode");
        let text = format!("M5\nG1 X{}", "1".repeat(500));
        let p = parse_program(&text, path).unwrap();
        let e = preflight(&text, &p, &servo(), path).unwrap_err();
        assert!(matches!(e, Error::Unsafe { line: 2, .. }), "{e:?}");
        let e = e.to_string();
        assert!(
            e.starts_with("cut.gcode:2:") && e.contains("truncated"),
            "{e}"
        );
        assert!(e.len() < 400, "{e}");
        let text = "M5\nM3 S30\nG1 X1 Y1\n";
        let p = parse_program(text, path).unwrap();
        let e = preflight(text, &p, &servo(), path).unwrap_err().to_string();
        assert!(
            e.starts_with("cut.gcode:2:") && e.contains("pen down"),
            "{e}"
        );
    }
}
