//! What the simulated controller is: dialect, limits, link, work area and how it moves the pen.

use super::planner::Limits;

/// Which firmware the simulator plays.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Dialect {
    /// GRBL 1.1h: character-counting friendly, real-time commands, status reports.
    #[default]
    Grbl,
    /// Marlin: `ok` per line, `M280` servo pen, no real-time commands.
    Marlin,
}

/// How the simulator decides that the pen touches the paper.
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

/// The simulated machine and its serial link.
#[derive(Clone, Debug, PartialEq)]
pub struct SimConfig {
    /// Firmware dialect.
    pub dialect: Dialect,
    /// Planner limits: max rates, accelerations, junction deviation.
    pub limits: Limits,
    /// Serial speed, bits per second (10 bits per byte).
    pub baud: u32,
    /// Round-trip latency of the link (USB serial adapter), seconds; half each way.
    pub latency: f64,
    /// Receive buffer bytes (GRBL: 128, of which 127 usable).
    pub rx_buffer: usize,
    /// Planner blocks (GRBL: 15).
    pub planner_blocks: usize,
    /// Longest line in characters after whitespace and comments are stripped (GRBL: 80,
    /// so 79 characters fit).
    pub line_buffer: usize,
    /// Machine travel, lower corner (mm), for soft limits.
    pub travel_min: [f64; 3],
    /// Machine travel, upper corner (mm), for soft limits.
    pub travel_max: [f64; 3],
    /// Soft limits on (`$20`).
    pub soft_limits: bool,
    /// Homing available (`$22`); the machine then starts locked in alarm until `$H`/`$X`.
    pub homing: bool,
    /// How the pen is lifted and lowered.
    pub pen: PenModel,
    /// Arc tolerance (`$12`), mm.
    pub arc_tolerance: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            dialect: Dialect::Grbl,
            limits: Limits {
                max_rate: [5000.0, 5000.0, 1000.0],
                accel: [800.0, 800.0, 400.0],
                junction_deviation: 0.01,
            },
            baud: 115_200,
            latency: 0.004,
            rx_buffer: 128,
            planner_blocks: 15,
            line_buffer: 80,
            travel_min: [0.0, 0.0, -10.0],
            travel_max: [300.0, 220.0, 10.0],
            soft_limits: true,
            homing: false,
            pen: PenModel::default(),
            arc_tolerance: 0.002,
        }
    }
}

impl SimConfig {
    /// Seconds one byte takes on the wire.
    pub fn byte_time(&self) -> f64 {
        10.0 / f64::from(self.baud.max(1))
    }
}
