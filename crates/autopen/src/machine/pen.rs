//! The pen of a machine profile, as G-code moves it: which commands put it on the paper.
//! Read from the profile's own pen commands by `gcode::check::pen_model`; used by the
//! G-code checker (a program must not end with the pen down) and by the simulator.

/// How a machine's pen commands move the pen, so that a checker or a simulator can tell
/// whether the pen touches the paper after a line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PenModel {
    /// Servo on the spindle PWM: down while the spindle is on (`M3`/`M4`) with an `S`
    /// nearer `down_s` than `up_s` (any `S` > 0 when there is no `up_s`, i.e. the pen is
    /// lifted by `M5`); `M5` is always up.
    Spindle {
        /// The S of the pen-down command.
        down_s: f64,
        /// The S of a pen-up `M3 S…` command, when the pen is lifted that way.
        up_s: Option<f64>,
    },
    /// Pen on the Z axis: down while Z ≤ this height (mm).
    ZBelow(f64),
    /// Marlin `M280 P0 S<angle>`: down when the angle is nearer `down` than `up`.
    Servo {
        /// Pen-down angle, degrees.
        down: f64,
        /// Pen-up angle, degrees.
        up: f64,
    },
}

impl Default for PenModel {
    fn default() -> Self {
        PenModel::Spindle {
            down_s: 1000.0,
            up_s: None,
        }
    }
}
