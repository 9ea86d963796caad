//! The `[ebb]` table of a machine profile: what a plotter driven directly over the
//! EiBotBoard protocol (AxiDraw, NextDraw, EggBot) needs beyond the G-code profile — the
//! motors' resolution and geometry, the pen servo's positions and speeds, and the motion
//! limits of the host-side planner (the EBB has no planner of its own).
//!
//! The `[motion]` and `[pen]` tables of such a profile still describe the G-code written
//! for it (which `autopen plot` reads back into moves); `[ebb]` drives the machine.

use serde::{Deserialize, Serialize};

/// How the two motors move the pen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Geometry {
    /// AxiDraw and NextDraw (CoreXY-like): motor 1 turns with x + y, motor 2 with x − y.
    Mixed,
    /// One motor per axis (EggBot): motor 1 = x, motor 2 = y.
    Direct,
}

/// The EBB settings of a profile.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ebb {
    /// The oldest firmware accepted, `major.minor.patch` (`LM` needs 2.7.0).
    pub min_firmware: String,
    /// Microstepping: 16, 8, 4, 2 or 1 (sent with `EM`).
    pub microstepping: u32,
    /// Motor steps per millimetre of machine x (or y) travel at that microstepping
    /// (AxiDraw: 2032 steps/inch = 80 steps/mm at 1/16 step).
    pub steps_per_mm: f64,
    /// How the motors move the pen.
    pub geometry: Geometry,
    /// Servo pulse of 0 % pen height, in the EBB's 83.3 ns units (AxiDraw 9855).
    pub servo_min: u32,
    /// Servo pulse of 100 % pen height (AxiDraw 27831).
    pub servo_max: u32,
    /// Pen-up height, percent of the servo range.
    pub pen_up: f64,
    /// Pen-down height, percent of the servo range.
    pub pen_down: f64,
    /// Speed of lifting the pen, percent of the servo range per second.
    pub pen_rate_up: f64,
    /// Speed of lowering the pen, percent of the servo range per second.
    pub pen_rate_down: f64,
    /// Extra wait after the servo reaches its position, seconds (the arm settles).
    pub pen_settle: f64,
    /// Seconds without servo moves before the board cuts the servo's power (`SR`; 0: never).
    pub servo_timeout: f64,
    /// Fastest pen-down speed, mm/s.
    pub draw_speed: f64,
    /// Pen-down acceleration, mm/s².
    pub draw_acceleration: f64,
    /// Fastest pen-up speed, mm/s.
    pub travel_speed: f64,
    /// Pen-up acceleration, mm/s².
    pub travel_acceleration: f64,
    /// Cornering deviation, mm (as GRBL's junction deviation): how fast corners are taken.
    pub cornering: f64,
    /// Shortest move sent, seconds: the board streams moves without gaps only when each
    /// lasts at least a few milliseconds (4 ms for `LM` on firmware 3).
    pub min_move: f64,
}

/// The highest step rate of an EBB motor, steps/s.
pub const MAX_STEP_RATE: f64 = 25_000.0;

impl Ebb {
    /// The `EM` value of the microstepping (1 = 1/16 … 5 = full steps), `None` when not
    /// one the board has.
    pub fn em_mode(&self) -> Option<u32> {
        match self.microstepping {
            16 => Some(1),
            8 => Some(2),
            4 => Some(3),
            2 => Some(4),
            1 => Some(5),
            _ => None,
        }
    }

    /// A pen height (percent) as a servo pulse.
    pub fn servo_position(&self, percent: f64) -> u32 {
        let span = f64::from(self.servo_max) - f64::from(self.servo_min);
        (f64::from(self.servo_min) + span * percent / 100.0).round() as u32
    }

    /// A pen speed (percent per second) as an `SC,11`/`SC,12` rate (pulse change per
    /// 24 ms servo period), at least 1.
    pub fn servo_rate(&self, percent_per_s: f64) -> u32 {
        let span = (f64::from(self.servo_max) - f64::from(self.servo_min)).abs();
        (span * percent_per_s / 100.0 * 0.024).round().max(1.0) as u32
    }

    /// Seconds the pen takes to go up (`up`) or down, settling included, as the board
    /// moves the servo: the pulse changes by the rate every 24 ms.
    pub fn pen_time(&self, up: bool) -> f64 {
        let d = f64::from(self.servo_position(self.pen_up))
            - f64::from(self.servo_position(self.pen_down));
        let rate = if up {
            self.servo_rate(self.pen_rate_up)
        } else {
            self.servo_rate(self.pen_rate_down)
        };
        (d.abs() / f64::from(rate)).ceil() * 0.024 + self.pen_settle
    }

    /// Check every value; the error is `(dotted key, message)`.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if parse_version(&self.min_firmware).is_none() {
            return Err((
                "ebb.min_firmware",
                format!("{:?} is not a version like 2.7.0", self.min_firmware),
            ));
        }
        if self.em_mode().is_none() {
            return Err((
                "ebb.microstepping",
                format!("must be 16, 8, 4, 2 or 1 (got {})", self.microstepping),
            ));
        }
        let positive = |key: &'static str, v: f64, hi: f64| {
            if v.is_finite() && v > 0.0 && v <= hi {
                Ok(())
            } else {
                Err((
                    key,
                    format!("must be a positive number at most {hi} (got {v})"),
                ))
            }
        };
        positive("ebb.steps_per_mm", self.steps_per_mm, 10_000.0)?;
        positive("ebb.draw_speed", self.draw_speed, 2_000.0)?;
        positive("ebb.travel_speed", self.travel_speed, 2_000.0)?;
        positive("ebb.draw_acceleration", self.draw_acceleration, 100_000.0)?;
        positive(
            "ebb.travel_acceleration",
            self.travel_acceleration,
            100_000.0,
        )?;
        positive("ebb.cornering", self.cornering, 10.0)?;
        positive("ebb.pen_rate_up", self.pen_rate_up, 10_000.0)?;
        positive("ebb.pen_rate_down", self.pen_rate_down, 10_000.0)?;
        if !(0.002..=1.0).contains(&self.min_move) {
            return Err((
                "ebb.min_move",
                format!("must be 0.002 to 1 s (got {})", self.min_move),
            ));
        }
        for (key, v) in [("ebb.pen_up", self.pen_up), ("ebb.pen_down", self.pen_down)] {
            if !(v.is_finite() && (0.0..=100.0).contains(&v)) {
                return Err((key, format!("must be 0 to 100 percent (got {v})")));
            }
        }
        for (key, v) in [
            ("ebb.pen_settle", self.pen_settle),
            ("ebb.servo_timeout", self.servo_timeout),
        ] {
            if !(v.is_finite() && (0.0..=3600.0).contains(&v)) {
                return Err((key, format!("must be 0 to 3600 s (got {v})")));
            }
        }
        for (key, v) in [
            ("ebb.servo_min", self.servo_min),
            ("ebb.servo_max", self.servo_max),
        ] {
            if !(1..=65_535).contains(&v) {
                return Err((key, format!("must be 1 to 65535 (got {v})")));
            }
        }
        if self.servo_min == self.servo_max {
            return Err(("ebb.servo_max", "must differ from servo_min".into()));
        }
        self.validate_step_rate()
    }

    /// The fastest speed must not ask a motor for more than the board's step rate.
    fn validate_step_rate(&self) -> Result<(), (&'static str, String)> {
        // along a machine axis a mixed-geometry motor turns at steps_per_mm × v; on a
        // diagonal one motor turns at √2 × that
        let factor = match self.geometry {
            Geometry::Mixed => std::f64::consts::SQRT_2,
            Geometry::Direct => 1.0,
        };
        let fastest = self.draw_speed.max(self.travel_speed) * self.steps_per_mm * factor;
        if fastest > MAX_STEP_RATE {
            return Err((
                "ebb.travel_speed",
                format!(
                    "asks a motor for {fastest:.0} steps/s; the EBB makes at most {MAX_STEP_RATE}"
                ),
            ));
        }
        Ok(())
    }
}

/// `major.minor.patch` as numbers (`2.7.0` → `(2, 7, 0)`; a missing patch is 0).
pub fn parse_version(s: &str) -> Option<(u32, u32, u32)> {
    let mut it = s.trim().split('.');
    let major = it.next()?.parse().ok()?;
    let minor = it.next()?.parse().ok()?;
    let patch = match it.next() {
        Some(p) => p.parse().ok()?,
        None => 0,
    };
    if it.next().is_some() {
        return None;
    }
    Some((major, minor, patch))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn versions_and_servo_units() {
        assert_eq!(parse_version("2.7.0"), Some((2, 7, 0)));
        assert_eq!(parse_version("3.0"), Some((3, 0, 0)));
        assert_eq!(parse_version("3.0.x"), None);
        let m = crate::machine::Machine::load("axidraw-v3").unwrap();
        let e = m.ebb.as_ref().unwrap();
        assert_eq!(e.servo_position(0.0), e.servo_min);
        assert_eq!(e.servo_position(100.0), e.servo_max);
        assert_eq!(e.em_mode(), Some(1));
        assert!(e.pen_time(true) > 0.05 && e.pen_time(true) < 1.0);
    }
}
