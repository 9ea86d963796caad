//! From pen paths to the command stream: the motors' geometry, integer step accounting
//! (every block's end is rounded once, from absolute coordinates, so rounding never
//! accumulates and the board ends exactly where the sum of the moves says), and each
//! planned block as an `LM` move whose rates and acceleration the board's 40 µs step
//! engine turns back into the planned speeds.

use super::plan::{self, Block, Limits};
use super::protocol::{Command, LowLevel, Version};
use crate::geom::Point;
use crate::machine::ebb::{Ebb, Geometry};

/// The board's step engine tick, s.
pub const TICK: f64 = 40e-6;
/// One step in the board's step accumulator.
pub const STEP: f64 = 2_147_483_648.0;

/// How motor steps and machine millimetres relate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axes {
    /// Steps per mm along a machine axis.
    pub steps_per_mm: f64,
    /// Mixed (AxiDraw) or direct (EggBot).
    pub geometry: Geometry,
}

impl Axes {
    /// The axes of a profile.
    pub fn of(e: &Ebb) -> Axes {
        Axes {
            steps_per_mm: e.steps_per_mm,
            geometry: e.geometry,
        }
    }

    /// Motor positions (fractional steps) of a point.
    pub fn motors(&self, p: Point) -> [f64; 2] {
        let k = self.steps_per_mm;
        match self.geometry {
            Geometry::Mixed => [(p.x + p.y) * k, (p.x - p.y) * k],
            Geometry::Direct => [p.x * k, p.y * k],
        }
    }

    /// The nearest motor step positions of a point.
    pub fn steps(&self, p: Point) -> [i64; 2] {
        let m = self.motors(p);
        [m[0].round() as i64, m[1].round() as i64]
    }

    /// The point of motor step positions.
    pub fn point(&self, s: [i64; 2]) -> Point {
        let k = self.steps_per_mm;
        let (a, b) = (s[0] as f64, s[1] as f64);
        match self.geometry {
            Geometry::Mixed => Point::new((a + b) / (2.0 * k), (a - b) / (2.0 * k)),
            Geometry::Direct => Point::new(a / k, b / k),
        }
    }

    /// The distance of one step along a machine axis, mm.
    pub fn resolution(&self) -> f64 {
        1.0 / self.steps_per_mm
    }
}

/// One command of a job with what the host knows of it.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// The command.
    pub command: Command,
    /// How long the board takes to execute it, s.
    pub seconds: f64,
    /// Motor positions once it is done.
    pub end: [i64; 2],
    /// Whether the pen is down once it is done.
    pub pen_down: bool,
}

/// A job's command stream after the setup, and its figures.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Program {
    /// The commands in order.
    pub steps: Vec<Step>,
    /// Pen-down distance, mm.
    pub draw_mm: f64,
    /// Pen-up distance, mm.
    pub travel_mm: f64,
    /// Pen lifts.
    pub pen_lifts: usize,
}

impl Program {
    /// Seconds of execution on the board (moves and pen waits).
    pub fn seconds(&self) -> f64 {
        self.steps.iter().map(|s| s.seconds).sum()
    }

    /// A fingerprint of the stream, so a journal is only applied to the same one.
    pub fn fingerprint(&self) -> String {
        let mut text = String::new();
        for s in &self.steps {
            text.push_str(&s.command.wire());
        }
        crate::device::journal::fingerprint(&text)
    }
}

/// The limits of pen-down and pen-up motion of a profile.
pub fn limits(e: &Ebb) -> (Limits, Limits) {
    let end_speed = 1.0f64.min(e.draw_speed * 0.1);
    let draw = Limits {
        speed: e.draw_speed,
        accel: e.draw_acceleration,
        cornering: e.cornering,
        min_block: e.min_move,
        end_speed,
    };
    let travel = Limits {
        speed: e.travel_speed,
        accel: e.travel_acceleration,
        cornering: e.cornering,
        min_block: e.min_move,
        end_speed,
    };
    (draw, travel)
}

/// Builds a [`Program`], keeping the motor position in whole steps.
struct Builder {
    axes: Axes,
    signed_steps: bool,
    at: [i64; 2],
    pen_down: bool,
    program: Program,
}

impl Builder {
    fn push(&mut self, command: Command, seconds: f64) {
        self.program.steps.push(Step {
            command,
            seconds,
            end: self.at,
            pen_down: self.pen_down,
        });
    }

    fn pen(&mut self, e: &Ebb, down: bool) {
        if self.pen_down == down {
            return;
        }
        self.pen_down = down;
        let t = e.pen_time(!down);
        let ms = (t * 1000.0).ceil().clamp(1.0, 65_535.0);
        if !down {
            self.program.pen_lifts += 1;
        }
        self.push(Command::Pen(!down, ms as u32), ms / 1000.0);
    }

    /// Blocks as moves; a block too short to hold a step on either motor is carried into
    /// the next one (the rounding of absolute ends keeps the total exact).
    fn blocks(&mut self, blocks: &[Block]) {
        for b in blocks {
            let target = self.axes.steps(b.to);
            let d = [target[0] - self.at[0], target[1] - self.at[1]];
            if d == [0, 0] {
                continue;
            }
            let ll = low_level(d, b, self.signed_steps);
            self.at = target;
            let secs = ticks(b) as f64 * TICK;
            self.push(Command::Move(ll), secs);
        }
    }

    fn travel(&mut self, e: &Ebb, lim: &Limits, to: Point) {
        let from = self.axes.point(self.at);
        if self.axes.steps(to) == self.at {
            return;
        }
        self.pen(e, false);
        self.program.travel_mm += from.dist(to);
        self.blocks(&plan::plan(&[from, to], lim));
    }
}

/// The whole number of 40 µs ticks a block takes (at least one).
fn ticks(b: &Block) -> i64 {
    (b.seconds() / TICK).round().max(1.0) as i64
}

/// The `LM` numbers of a block moving the motors by `d` steps: per motor the rate goes
/// from `|d|·v0/L` to `|d|·v1/L` steps/s over the block's ticks. The initial rate is
/// rounded up so the last step is taken by the last tick, never after it.
pub fn low_level(d: [i64; 2], b: &Block, signed_steps: bool) -> LowLevel {
    let n = ticks(b) as f64;
    let len = b.length().max(1e-12);
    let mut ll = LowLevel::default();
    for (k, &dk) in d.iter().enumerate() {
        let s = dk.unsigned_abs() as f64;
        if s == 0.0 {
            continue;
        }
        let r0 = s * b.v0 / len * TICK * STEP;
        let r1 = s * b.v1 / len * TICK * STEP;
        let accel = ((r1 - r0) / n).round();
        let rate = ((s * STEP - accel * n * n / 2.0) / n).ceil().max(1.0);
        let sign = dk.signum();
        if signed_steps {
            ll.rate[k] = rate as i64;
            ll.steps[k] = dk;
            ll.accel[k] = accel as i64;
        } else {
            ll.rate[k] = sign * rate as i64;
            ll.steps[k] = dk.abs();
            ll.accel[k] = sign * accel as i64;
        }
    }
    ll
}

/// The commands that draw `paths` (machine mm, in order) from the home position with the
/// pen up, and return to `park`. Firmware 3 takes directions from the signs of the step
/// counts; older firmware from the signs of the rates.
pub fn compile(paths: &[Vec<Point>], e: &Ebb, park: Point, firmware: Version) -> Program {
    let axes = Axes::of(e);
    let (draw, travel) = limits(e);
    let mut b = Builder {
        axes,
        signed_steps: firmware >= Version(3, 0, 0),
        at: [0, 0],
        pen_down: false,
        program: Program::default(),
    };
    for path in paths {
        let path = plan::merge_points(path, axes.resolution());
        let Some(&first) = path.first() else {
            continue;
        };
        b.travel(e, &travel, first);
        b.pen(e, true);
        b.program.draw_mm += crate::geom::polyline::length(&path);
        b.blocks(&plan::plan(&path, &draw));
        b.pen(e, false);
    }
    b.travel(e, &travel, park);
    b.program
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mixed_axes_round_trip_and_steps_never_drift() {
        let axes = Axes {
            steps_per_mm: 80.0,
            geometry: Geometry::Mixed,
        };
        let p = Point::new(10.0, 5.0);
        assert_eq!(axes.steps(p), [1200, 400]);
        assert!(axes.point([1200, 400]).dist(p) < 1e-12);
        let m = crate::machine::Machine::load("axidraw-v3").unwrap();
        let e = m.ebb.clone().unwrap();
        // a path of many tiny, irregular steps: the sum of the moves is the rounded end
        let path: Vec<Point> = (0..500)
            .map(|i| {
                let t = f64::from(i) * 0.037;
                Point::new(20.0 + t * 3.0, 30.0 + (t * 2.3).sin() * 4.0)
            })
            .collect();
        let prog = compile(
            std::slice::from_ref(&path),
            &e,
            Point::ZERO,
            Version(3, 0, 2),
        );
        let mut at = [0i64, 0];
        for s in &prog.steps {
            if let Command::Move(ll) = &s.command {
                at[0] += ll.steps[0];
                at[1] += ll.steps[1];
                assert!(s.seconds >= e.min_move - TICK, "{s:?}");
            }
            assert_eq!(at, s.end);
        }
        assert_eq!(at, [0, 0]);
        assert!(prog.pen_lifts == 1 && prog.draw_mm > 50.0);
    }
}
