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

pub use crate::device::firmware::Firmware;
pub use crate::machine::pen::PenModel;

/// The simulated machine and its serial link.
#[derive(Clone, Debug, PartialEq)]
pub struct SimConfig {
    /// Firmware dialect.
    pub dialect: Dialect,
    /// Which GRBL-family firmware a GRBL dialect plays: its banner, `$I`, states and
    /// log lines (see [`SimConfig::for_firmware`] for each one's buffers).
    pub firmware: Firmware,
    /// Whether opening the port resets the board (an Arduino's DTR, an ESP32's), so that
    /// the client reads the banner (FluidNC: a boot log first); `false` plays a native-USB
    /// board that has been running for a while and says nothing until asked.
    pub resets_on_open: bool,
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
            firmware: Firmware::Grbl,
            resets_on_open: true,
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
    /// This configuration played by `firmware`, with its own buffers: grblHAL's 1 KiB
    /// receive buffer and 100 planner blocks (it does not reset when the port opens),
    /// FluidNC's 16 planner blocks behind the ESP32's 128-byte UART FIFO.
    pub fn for_firmware(mut self, firmware: Firmware) -> SimConfig {
        self.firmware = firmware;
        match firmware {
            Firmware::Grbl => {}
            Firmware::GrblHal => {
                self.rx_buffer = 1024;
                self.planner_blocks = 100;
                self.line_buffer = 256;
                self.resets_on_open = false;
            }
            Firmware::FluidNc => {
                self.rx_buffer = 128;
                self.planner_blocks = 16;
                self.line_buffer = 255;
            }
        }
        self
    }

    /// Seconds one byte takes on the wire.
    pub fn byte_time(&self) -> f64 {
        10.0 / f64::from(self.baud.max(1))
    }
}
