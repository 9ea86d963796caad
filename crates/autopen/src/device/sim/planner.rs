//! GRBL's motion planner and its time model: blocks of straight motion with a nominal speed
//! and acceleration limited per axis, junction speeds from the junction deviation, a
//! backward and forward pass over the (up to 15) queued blocks, and trapezoidal (or
//! triangular) velocity profiles executed against a clock.
//!
//! The block at the front is the one executing; its profile is recomputed from the current
//! speed and remaining distance whenever the plan changes, as GRBL's step-segment
//! preparation does. A feed hold decelerates at each block's acceleration until stopped,
//! across blocks if needed.

use std::collections::VecDeque;

/// Machine limits the planner needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Maximum rate per axis (X, Y, Z), mm/min (`$110`–`$112`).
    pub max_rate: [f64; 3],
    /// Acceleration per axis, mm/s² (`$120`–`$122`).
    pub accel: [f64; 3],
    /// Junction deviation, mm (`$11`).
    pub junction_deviation: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_rate: [8000.0, 8000.0, 1000.0],
            accel: [1000.0, 1000.0, 200.0],
            junction_deviation: 0.01,
        }
    }
}

/// GRBL's minimum junction speed (mm/s).
const MIN_JUNCTION_SPEED: f64 = 0.0;

/// The least acceleration (mm/s²) a block is planned with. No plotter accelerates this
/// slowly (a 300 mm move would take 18 minutes), but a profile may say so by mistake, and
/// below it a block's time grows without bound: an estimate, which runs the clock in steps
/// of an hour, would then take time in proportion to the hours simulated instead of to the
/// program's length. With this floor every block of a work area's size finishes within a
/// few of those steps, so estimates are linear in the program for any profile.
pub const MIN_ACCELERATION: f64 = 1e-3;

/// The largest value along `unit` that respects the per-axis `limits`
/// (GRBL's `limit_value_by_axis_maximum`).
pub fn limit_by_axis(limits: [f64; 3], unit: [f64; 3]) -> f64 {
    let mut v = f64::INFINITY;
    for i in 0..3 {
        if unit[i].abs() > 1e-12 {
            v = v.min((limits[i] / unit[i]).abs());
        }
    }
    v
}

/// A straight motion queued in the planner.
#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    /// Start, machine millimetres.
    pub start: [f64; 3],
    /// End, machine millimetres.
    pub target: [f64; 3],
    /// Length, mm.
    pub millimeters: f64,
    /// Direction.
    pub unit: [f64; 3],
    /// Acceleration along the block, mm/s².
    pub acceleration: f64,
    /// Nominal (cruise) speed, mm/s.
    pub nominal_speed: f64,
    /// Largest entry speed allowed by the junction and nominal speeds, squared.
    pub max_entry_speed_sqr: f64,
    /// Planned entry speed, squared.
    pub entry_speed_sqr: f64,
    /// Whether the pen draws along this block (recorded for the capture).
    pub draw: bool,
    /// A jog motion (`$J=`), cancelled by a jog cancel.
    pub jog: bool,
}

/// What one call of [`Planner::step`] did.
#[derive(Clone, Debug, PartialEq)]
pub enum Step {
    /// Nothing to execute.
    Idle,
    /// Time passed inside the front block.
    Moved(f64),
    /// The front block finished after this much time; here it is.
    Finished(f64, Block),
    /// A feed hold came to a stop after this much time.
    Stopped(f64),
}

/// The velocity profile of the rest of a block.
#[derive(Clone, Copy, Debug)]
struct Profile {
    v0: f64,
    peak: f64,
    ve: f64,
    accel: f64,
    decel: f64,
    t_acc: f64,
    t_cruise: f64,
    t_dec: f64,
    d_acc: f64,
    d_cruise: f64,
}

impl Profile {
    fn new(v0: f64, vn: f64, ve: f64, a: f64, d: f64) -> Profile {
        let d = d.max(0.0);
        let vn = vn.max(v0.min(vn.max(1e-9)));
        let mut ve = ve.max(0.0);
        let mut decel = a;
        let mut peak;
        let reach_sqr = v0 * v0 + 2.0 * a * d;
        if ve * ve > reach_sqr {
            // cannot reach the exit speed: accelerate all the way
            ve = reach_sqr.sqrt();
            peak = ve.min(vn.max(v0));
            ve = peak;
        } else if v0 * v0 > ve * ve + 2.0 * a * d {
            // cannot stop in time at this acceleration: brake harder
            peak = v0;
            decel = if d > 0.0 {
                (v0 * v0 - ve * ve) / (2.0 * d)
            } else {
                f64::INFINITY
            };
        } else {
            let peak_sqr = (2.0 * a * d + v0 * v0 + ve * ve) / 2.0;
            peak = peak_sqr.sqrt();
            if peak > vn {
                peak = vn.max(v0).max(ve);
            }
        }
        let d_acc = ((peak * peak - v0 * v0) / (2.0 * a)).max(0.0);
        let d_dec = if decel.is_finite() {
            ((peak * peak - ve * ve) / (2.0 * decel)).max(0.0)
        } else {
            0.0
        };
        let d_cruise = (d - d_acc - d_dec).max(0.0);
        let t_acc = ((peak - v0) / a).max(0.0);
        let t_dec = if decel.is_finite() {
            ((peak - ve) / decel).max(0.0)
        } else {
            0.0
        };
        let t_cruise = if peak > 1e-12 { d_cruise / peak } else { 0.0 };
        Profile {
            v0,
            peak,
            ve,
            accel: a,
            decel,
            t_acc,
            t_cruise,
            t_dec,
            d_acc,
            d_cruise,
        }
    }

    fn total(&self) -> f64 {
        self.t_acc + self.t_cruise + self.t_dec
    }

    /// Distance travelled and speed at time `t` into the profile.
    fn at(&self, t: f64) -> (f64, f64) {
        if t <= self.t_acc {
            let v = self.v0 + self.accel * t;
            (self.v0 * t + 0.5 * self.accel * t * t, v)
        } else if t <= self.t_acc + self.t_cruise {
            let tc = t - self.t_acc;
            (self.d_acc + self.peak * tc, self.peak)
        } else {
            let td = (t - self.t_acc - self.t_cruise).min(self.t_dec);
            let v = (self.peak - self.decel * td).max(self.ve);
            (
                self.d_acc + self.d_cruise + self.peak * td - 0.5 * self.decel * td * td,
                v,
            )
        }
    }
}

/// The planner: the queued blocks, the progress of the front one, and a feed hold flag.
#[derive(Clone, Debug)]
pub struct Planner {
    /// Machine limits.
    pub limits: Limits,
    /// Block capacity (GRBL: 15 usable of 16).
    pub capacity: usize,
    blocks: VecDeque<Block>,
    /// Distance done in the front block.
    done: f64,
    /// Current speed, mm/s.
    speed: f64,
    hold: bool,
    prev_unit: Option<[f64; 3]>,
    prev_nominal: f64,
}

impl Planner {
    /// An empty planner with `capacity` blocks.
    pub fn new(limits: Limits, capacity: usize) -> Self {
        Planner {
            limits,
            capacity: capacity.max(1),
            blocks: VecDeque::new(),
            done: 0.0,
            speed: 0.0,
            hold: false,
            prev_unit: None,
            prev_nominal: 0.0,
        }
    }

    /// Number of queued blocks (including the executing one).
    pub fn len(&self) -> usize {
        self.blocks.len()
    }

    /// True when nothing is queued.
    pub fn is_empty(&self) -> bool {
        self.blocks.is_empty()
    }

    /// True when no further block fits.
    pub fn is_full(&self) -> bool {
        self.blocks.len() >= self.capacity
    }

    /// Current speed, mm/s.
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// True while a feed hold is active.
    pub fn holding(&self) -> bool {
        self.hold
    }

    /// The executing block, if any.
    pub fn front(&self) -> Option<&Block> {
        self.blocks.front()
    }

    /// The queued blocks, front first.
    pub fn blocks(&self) -> impl Iterator<Item = &Block> {
        self.blocks.iter()
    }

    /// Where the tool is now, machine millimetres, given where it was when idle.
    pub fn position(&self, idle_position: [f64; 3]) -> [f64; 3] {
        match self.blocks.front() {
            Some(b) => {
                let mut p = b.start;
                for (i, v) in p.iter_mut().enumerate() {
                    *v += b.unit[i] * self.done;
                }
                p
            }
            None => idle_position,
        }
    }

    /// Queue a straight motion from `start` to `target` at `feed` mm/min (`None`: rapid).
    /// Zero-length motions are dropped (as GRBL drops blocks without steps); returns
    /// whether a block was queued. The caller checks [`Planner::is_full`] first.
    pub fn push(
        &mut self,
        start: [f64; 3],
        target: [f64; 3],
        feed: Option<f64>,
        draw: bool,
        jog: bool,
    ) -> bool {
        let delta = [
            target[0] - start[0],
            target[1] - start[1],
            target[2] - start[2],
        ];
        let mm = (delta[0] * delta[0] + delta[1] * delta[1] + delta[2] * delta[2]).sqrt();
        if mm < 1e-6 {
            return false;
        }
        let unit = [delta[0] / mm, delta[1] / mm, delta[2] / mm];
        let acceleration = limit_by_axis(self.limits.accel, unit).max(MIN_ACCELERATION);
        let rapid_rate = limit_by_axis(self.limits.max_rate, unit) / 60.0;
        let nominal_speed = match feed {
            Some(f) => (f / 60.0).min(rapid_rate),
            None => rapid_rate,
        }
        .max(1e-3);
        let max_junction_speed_sqr = match (self.blocks.is_empty() || jog, self.prev_unit) {
            (false, Some(prev)) => {
                let cos = -(prev[0] * unit[0] + prev[1] * unit[1] + prev[2] * unit[2]);
                if cos > 0.999_999 {
                    MIN_JUNCTION_SPEED * MIN_JUNCTION_SPEED
                } else if cos < -0.999_999 {
                    f64::INFINITY
                } else {
                    let mut ju = [unit[0] - prev[0], unit[1] - prev[1], unit[2] - prev[2]];
                    let n = (ju[0] * ju[0] + ju[1] * ju[1] + ju[2] * ju[2]).sqrt();
                    for v in ju.iter_mut() {
                        *v /= n;
                    }
                    let ja = limit_by_axis(self.limits.accel, ju).max(MIN_ACCELERATION);
                    let sin_half = (0.5 * (1.0 - cos)).sqrt();
                    (MIN_JUNCTION_SPEED * MIN_JUNCTION_SPEED)
                        .max(ja * self.limits.junction_deviation * sin_half / (1.0 - sin_half))
                }
            }
            _ => 0.0,
        };
        let prev_nominal = if self.blocks.is_empty() {
            0.0
        } else {
            self.prev_nominal
        };
        let max_entry_speed_sqr = max_junction_speed_sqr
            .min(nominal_speed * nominal_speed)
            .min(prev_nominal * prev_nominal);
        let was_empty = self.blocks.is_empty();
        self.blocks.push_back(Block {
            start,
            target,
            millimeters: mm,
            unit,
            acceleration,
            nominal_speed,
            max_entry_speed_sqr,
            entry_speed_sqr: 0.0,
            draw,
            jog,
        });
        if was_empty {
            self.done = 0.0;
            self.speed = 0.0;
        }
        self.prev_unit = Some(unit);
        self.prev_nominal = nominal_speed;
        self.replan();
        true
    }

    /// Recompute entry speeds: backward pass from the last block (which must stop), then a
    /// forward pass from the executing block's current speed.
    fn replan(&mut self) {
        let n = self.blocks.len();
        if n < 2 {
            return;
        }
        let mut next_entry = 0.0;
        for i in (1..n).rev() {
            let b = &mut self.blocks[i];
            b.entry_speed_sqr = b
                .max_entry_speed_sqr
                .min(next_entry + 2.0 * b.acceleration * b.millimeters);
            next_entry = b.entry_speed_sqr;
        }
        let f = &self.blocks[0];
        let mut reach =
            self.speed * self.speed + 2.0 * f.acceleration * (f.millimeters - self.done);
        for i in 1..n {
            let b = &mut self.blocks[i];
            b.entry_speed_sqr = b.entry_speed_sqr.min(reach);
            reach = b.entry_speed_sqr + 2.0 * b.acceleration * b.millimeters;
        }
    }

    fn front_profile(&self) -> Option<Profile> {
        let b = self.blocks.front()?;
        let rest = b.millimeters - self.done;
        if self.hold {
            let a = b.acceleration;
            // brake at once: to a stop inside this block, or to the speed left at its end
            let v0 = self.speed;
            let ve = (v0 * v0 - 2.0 * a * rest).max(0.0).sqrt();
            let t_dec = ((v0 - ve) / a).max(0.0);
            return Some(Profile {
                v0,
                peak: v0,
                ve,
                accel: a,
                decel: a,
                t_acc: 0.0,
                t_cruise: 0.0,
                t_dec,
                d_acc: 0.0,
                d_cruise: 0.0,
            });
        }
        let exit_sqr = self.blocks.get(1).map_or(0.0, |n| n.entry_speed_sqr);
        Some(Profile::new(
            self.speed,
            b.nominal_speed,
            exit_sqr.sqrt(),
            b.acceleration,
            rest,
        ))
    }

    /// Advance the motion by at most `dt` seconds; stops early at the end of the front
    /// block or when a feed hold comes to rest, so callers can react.
    pub fn step(&mut self, dt: f64) -> Step {
        let Some(p) = self.front_profile() else {
            return Step::Idle;
        };
        if self.hold && self.speed <= 1e-9 {
            return Step::Idle;
        }
        let total = p.total();
        if self.hold && p.ve <= 1e-9 {
            let t_stop = self.speed / p.accel;
            if t_stop <= dt {
                let (s, _) = p.at(t_stop);
                self.done += s;
                self.speed = 0.0;
                return Step::Stopped(t_stop);
            }
        }
        if total <= dt {
            self.speed = p.ve;
            let b = self.blocks.pop_front().expect("front exists");
            self.done = 0.0;
            if self.blocks.is_empty() {
                self.speed = 0.0;
            } else if !self.hold {
                self.speed = self.blocks[0].entry_speed_sqr.sqrt().min(self.speed);
            }
            return Step::Finished(total, b);
        }
        let (s, v) = p.at(dt);
        self.done += s;
        self.speed = v;
        if self.hold && v <= 1e-9 {
            // rounding brought the hold to rest exactly at the end of this step
            self.speed = 0.0;
            return Step::Stopped(dt);
        }
        Step::Moved(dt)
    }

    /// Start a feed hold: decelerate to a stop along the queued path.
    pub fn start_hold(&mut self) {
        if !self.blocks.is_empty() {
            self.hold = true;
        }
    }

    /// End a feed hold: re-plan from the current (zero) speed and go on.
    pub fn resume(&mut self) {
        self.hold = false;
        self.replan();
    }

    /// Drop every queued block (reset, jog cancel after stopping, alarm); returns the
    /// position where motion stopped.
    pub fn clear(&mut self, idle_position: [f64; 3]) -> [f64; 3] {
        let p = self.position(idle_position);
        self.blocks.clear();
        self.done = 0.0;
        self.speed = 0.0;
        self.hold = false;
        self.prev_unit = None;
        p
    }

    /// Pure motion time of the queued blocks if no more arrive (for estimates).
    pub fn drain_time(&mut self) -> f64 {
        let mut t = 0.0;
        loop {
            match self.step(f64::INFINITY) {
                Step::Finished(dt, _) | Step::Moved(dt) | Step::Stopped(dt) => t += dt,
                Step::Idle => return t,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lim() -> Limits {
        Limits {
            max_rate: [6000.0, 6000.0, 600.0],
            accel: [500.0, 500.0, 100.0],
            junction_deviation: 0.01,
        }
    }

    #[test]
    fn single_move_trapezoid_time() {
        let mut p = Planner::new(lim(), 15);
        // 100 mm at 3000 mm/min = 50 mm/s, a = 500: accel 0.1 s over 2.5 mm each end
        p.push([0.0; 3], [100.0, 0.0, 0.0], Some(3000.0), true, false);
        let t = p.drain_time();
        let expected = 0.1 + 0.1 + (100.0 - 5.0) / 50.0;
        assert!((t - expected).abs() < 1e-9, "{t} vs {expected}");
    }

    #[test]
    fn triangle_when_short() {
        let mut p = Planner::new(lim(), 15);
        p.push([0.0; 3], [1.0, 0.0, 0.0], Some(3000.0), true, false);
        // peak^2 = a d = 500 → peak 22.36; t = 2 peak / a
        let t = p.drain_time();
        assert!((t - 2.0 * 500f64.sqrt() / 500.0).abs() < 1e-9);
    }

    #[test]
    fn collinear_blocks_do_not_stop_and_corners_slow_down() {
        let mut straight = Planner::new(lim(), 15);
        straight.push([0.0; 3], [50.0, 0.0, 0.0], Some(3000.0), true, false);
        straight.push(
            [50.0, 0.0, 0.0],
            [100.0, 0.0, 0.0],
            Some(3000.0),
            true,
            false,
        );
        let t_straight = straight.drain_time();
        assert!((t_straight - (0.2 + 95.0 / 50.0)).abs() < 1e-9);
        let mut corner = Planner::new(lim(), 15);
        corner.push([0.0; 3], [50.0, 0.0, 0.0], Some(3000.0), true, false);
        corner.push(
            [50.0, 0.0, 0.0],
            [50.0, 50.0, 0.0],
            Some(3000.0),
            true,
            false,
        );
        let t_corner = corner.drain_time();
        assert!(t_corner > t_straight + 0.05, "{t_corner} {t_straight}");
    }

    #[test]
    fn per_axis_limits_apply() {
        let mut p = Planner::new(lim(), 15);
        p.push([0.0; 3], [0.0, 0.0, 10.0], None, false, false);
        // Z: 10 mm/s, a = 100: accel 0.1 s, 0.5 mm each end
        let t = p.drain_time();
        assert!((t - (0.2 + 9.0 / 10.0)).abs() < 1e-9, "{t}");
    }

    #[test]
    fn a_tiny_acceleration_still_plans_in_bounded_time() {
        // 1e-30 mm/s² would make a 100 mm move take 2e16 s: planned at the floor instead,
        // it takes 2 sqrt(d / a) = 632 s
        let mut p = Planner::new(
            Limits {
                accel: [1e-30, 1e-30, 1e-30],
                ..lim()
            },
            15,
        );
        p.push([0.0; 3], [100.0, 0.0, 0.0], Some(3000.0), true, false);
        let t = p.drain_time();
        let expected = 2.0 * (100.0 / MIN_ACCELERATION).sqrt();
        assert!((t - expected).abs() < 1e-6 * expected, "{t} vs {expected}");
    }

    #[test]
    fn hold_stops_within_braking_distance() {
        let mut p = Planner::new(lim(), 15);
        p.push([0.0; 3], [100.0, 0.0, 0.0], Some(3000.0), true, false);
        let _ = p.step(0.5);
        assert!((p.speed() - 50.0).abs() < 1e-9);
        let before = p.position([0.0; 3])[0];
        p.start_hold();
        let mut t = 0.0;
        loop {
            match p.step(0.01) {
                Step::Stopped(dt) => {
                    t += dt;
                    break;
                }
                Step::Moved(dt) => t += dt,
                s => panic!("{s:?}"),
            }
        }
        assert!((t - 0.1).abs() < 1e-6, "{t}");
        let after = p.position([0.0; 3])[0];
        assert!((after - before - 2.5).abs() < 1e-6, "{}", after - before);
        assert!(matches!(p.step(1.0), Step::Idle));
        p.resume();
        assert!(p.drain_time() > 1.0);
    }
}
