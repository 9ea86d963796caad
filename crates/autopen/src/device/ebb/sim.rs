//! A simulated EiBotBoard, following the command reference (`ebb.html`) in its default
//! ("legacy") reply mode, so the backend is tested end to end as on a real board: every
//! command is parsed and range-checked as the firmware does (`!4` missing parameter, `!5`
//! comma expected, `!6` invalid value, `!7` extra parameter, `!8` unknown command, each
//! followed by `OK`), motion commands go through a FIFO of one (so at most three are in
//! play, and a third blocks the parser, queries included), `LM`/`SM`/`XM` are stepped on
//! the 40 µs engine the reference describes (accumulators, rates, accelerations), the
//! positions are kept in steps (`QS`, `CS`, `EM` zeroing them), the pen servo moves at its
//! configured rate, and the PRG button latches until `QG`/`QB` read it.
//!
//! Things the firmware would do silently but wrongly — a motor stalling before its last
//! step, the two motors of one `LM` finishing far apart, a move shorter than the board
//! streams without gaps, motion while the pen servo is still travelling — are recorded as
//! [`EbbSim::violations`], which the tests require to be empty.

use super::moves::{Axes, STEP, TICK};
use super::protocol::Version;
use crate::ink::{Ink, Stroke};
use std::collections::VecDeque;

/// What the simulated board is.
#[derive(Clone, Debug)]
pub struct EbbSimConfig {
    /// The firmware version it reports.
    pub firmware: Version,
    /// The motors' geometry, to draw what the steps mean (mm).
    pub axes: Axes,
    /// Press the PRG button once this many motion commands have been queued.
    pub button_after: Option<u64>,
    /// Once this many motion commands have been queued, stop taking commands from the
    /// FIFO (a stuck motion engine): the one executing finishes, the next waits there,
    /// and `QG` keeps saying the FIFO is full, until [`EbbSim::thaw`].
    pub freeze_after: Option<u64>,
}

impl EbbSimConfig {
    /// A board for a profile's `[ebb]` table, with this firmware.
    pub fn for_machine(ebb: &crate::machine::ebb::Ebb, firmware: Version) -> EbbSimConfig {
        EbbSimConfig {
            firmware,
            axes: Axes::of(ebb),
            button_after: None,
            freeze_after: None,
        }
    }
}

/// A motion command waiting or executing.
#[derive(Clone, Debug)]
enum Motion {
    /// Steps per motor per tick (computed when the command starts).
    Move(Engine),
    /// Servo to the up (`true`) or down position, then wait.
    Pen { up: bool, ms: u32 },
    /// Enable motors and set the step mode (zeroes the counters).
    Enable,
    /// Wait.
    Delay(u32),
}

/// A step-generating move as the 40 µs engine runs it.
#[derive(Clone, Debug)]
struct Engine {
    rate: [i64; 2],
    steps: [u64; 2],
    accel: [i64; 2],
    dir: [i64; 2],
    clear: u8,
}

/// The pen servo.
#[derive(Clone, Copy, Debug)]
struct Servo {
    min: u32,
    max: u32,
    rate_up: u32,
    rate_down: u32,
    /// Virtual time the servo reaches its target.
    settled_at: f64,
    up: bool,
}

/// An executing motion command: step events still to apply and its end.
#[derive(Clone, Debug, Default)]
struct Running {
    end: f64,
    events: VecDeque<(f64, [i64; 2])>,
    moving: [bool; 2],
}

/// What the step engine did in one move: ticks taken, the tick each motor took its last
/// step, and the step events `(tick, delta)`.
type EngineRun = (u64, [u64; 2], Vec<(u64, [i64; 2])>);

/// A simulated EBB.
pub struct EbbSim {
    cfg: EbbSimConfig,
    now: f64,
    input: Vec<u8>,
    lines: VecDeque<String>,
    out: Vec<u8>,
    fifo: VecDeque<Motion>,
    running: Option<Running>,
    position: [i64; 2],
    accum: [i64; 2],
    servo: Servo,
    button: bool,
    queued: u64,
    strokes: Vec<Vec<[i64; 2]>>,
    log: Vec<String>,
    violations: Vec<String>,
    motion_time: f64,
    last_motion_end: f64,
    /// The motion engine is stuck ([`EbbSimConfig::freeze_after`]).
    frozen: bool,
}

/// Replies of the legacy mode.
const OK: &str = "OK\r\n";

impl EbbSim {
    /// A board at rest: counters zero, pen up, default servo positions.
    pub fn new(cfg: EbbSimConfig) -> EbbSim {
        EbbSim {
            cfg,
            now: 0.0,
            input: Vec::new(),
            lines: VecDeque::new(),
            out: Vec::new(),
            fifo: VecDeque::new(),
            running: None,
            position: [0, 0],
            accum: [0, 0],
            servo: Servo {
                min: 12_000,
                max: 16_000,
                rate_up: 0,
                rate_down: 0,
                settled_at: 0.0,
                up: true,
            },
            button: false,
            queued: 0,
            strokes: Vec::new(),
            log: Vec::new(),
            violations: Vec::new(),
            motion_time: 0.0,
            last_motion_end: 0.0,
            frozen: false,
        }
    }

    /// Let a stuck motion engine go on: it executes what its FIFO holds.
    pub fn thaw(&mut self) {
        self.frozen = false;
        self.start_next();
        self.process();
    }

    /// Virtual seconds since the board started.
    pub fn now(&self) -> f64 {
        self.now
    }

    /// The motors' step positions.
    pub fn position(&self) -> [i64; 2] {
        self.position
    }

    /// Whether the pen servo is (commanded) up.
    pub fn pen_up(&self) -> bool {
        self.servo.up
    }

    /// Every command received, as parsed (without the `\r`).
    pub fn log(&self) -> &[String] {
        &self.log
    }

    /// What the firmware would have done silently but wrongly.
    pub fn violations(&self) -> &[String] {
        &self.violations
    }

    /// Seconds the board spent executing motion commands.
    pub fn motion_time(&self) -> f64 {
        self.motion_time
    }

    /// When the last motion command finished, s.
    pub fn last_motion_end(&self) -> f64 {
        self.last_motion_end
    }

    /// Press the PRG button (latched until read by `QG` or `QB`).
    pub fn press_button(&mut self) {
        self.button = true;
    }

    /// Nothing executing, nothing queued.
    pub fn idle(&self) -> bool {
        self.running.is_none() && self.fifo.is_empty()
    }

    /// What was drawn with the pen down, in machine mm.
    pub fn drawing(&self) -> Ink {
        let mut ink = Ink::new();
        ink.source = Some("autopen EBB simulator".into());
        ink.strokes = self
            .strokes
            .iter()
            .filter(|s| s.len() >= 2)
            .map(|s| Stroke::new(s.iter().map(|&p| self.cfg.axes.point(p)).collect()))
            .collect();
        ink
    }

    /// Pen-down strokes as motor step positions.
    pub fn strokes_in_steps(&self) -> &[Vec<[i64; 2]>] {
        &self.strokes
    }

    /// The host sends bytes (at the current virtual time).
    pub fn host_write(&mut self, data: &[u8]) {
        for &b in data {
            match b {
                b'\r' | b'\n' => {
                    let line = String::from_utf8_lossy(&self.input).to_string();
                    self.input.clear();
                    if !line.is_empty() {
                        self.lines.push_back(line);
                    }
                }
                _ if self.input.len() >= 255 => {
                    self.input.clear();
                    self.out
                        .extend_from_slice(b"!3 Err: RX Buffer overrun\r\nOK\r\n");
                }
                _ => self.input.push(b),
            }
        }
        self.process();
    }

    /// What the board has sent since the last call.
    pub fn host_read(&mut self) -> Vec<u8> {
        std::mem::take(&mut self.out)
    }

    /// Whether replies are waiting.
    pub fn has_output(&self) -> bool {
        !self.out.is_empty()
    }

    /// Run the board until virtual time `t` (or, with `stop_on_output`, until it has
    /// something to say).
    pub fn advance_to(&mut self, t: f64, stop_on_output: bool) {
        loop {
            if stop_on_output && self.has_output() {
                return;
            }
            let Some(end) = self.running.as_ref().map(|r| r.end) else {
                self.now = self.now.max(t);
                return;
            };
            if end > t {
                self.apply_events(t);
                self.now = self.now.max(t);
                return;
            }
            self.apply_events(end);
            self.now = self.now.max(end);
            self.finish_running();
        }
    }

    /// Apply the running command's step events up to time `t`.
    fn apply_events(&mut self, t: f64) {
        let pen_down = !self.servo.up;
        let Some(r) = self.running.as_mut() else {
            return;
        };
        while let Some(&(at, d)) = r.events.front() {
            if at > t {
                break;
            }
            r.events.pop_front();
            self.position[0] += d[0];
            self.position[1] += d[1];
            if pen_down && let Some(s) = self.strokes.last_mut() {
                s.push(self.position);
            }
        }
    }

    /// The running command is done: start the next one, and let the parser go on.
    fn finish_running(&mut self) {
        if let Some(r) = self.running.take() {
            self.last_motion_end = r.end;
        }
        self.start_next();
        self.process();
    }

    /// Start the command at the head of the FIFO, if any.
    fn start_next(&mut self) {
        while self.running.is_none() && !self.frozen {
            let Some(m) = self.fifo.pop_front() else {
                return;
            };
            self.start(m);
            if self.running.as_ref().is_some_and(|r| r.end <= self.now) {
                self.running = None;
            }
        }
    }

    /// Begin executing a motion command at the current time.
    fn start(&mut self, m: Motion) {
        let t0 = self.now;
        let mut run = Running {
            end: t0,
            ..Default::default()
        };
        match m {
            Motion::Move(e) => self.start_move(e, &mut run),
            Motion::Pen { up, ms } => {
                let travel = self.servo_travel(up);
                self.servo.up = up;
                self.servo.settled_at = t0 + travel;
                if !up {
                    self.strokes.push(vec![self.position]);
                }
                run.end = t0 + f64::from(ms) / 1000.0;
            }
            Motion::Enable => {
                self.position = [0, 0];
                self.accum = [0, 0];
            }
            Motion::Delay(ms) => run.end = t0 + f64::from(ms.min(100_000)) / 1000.0,
        }
        self.motion_time += run.end - t0;
        self.running = Some(run);
    }

    /// Seconds the servo takes from where it is to the up (`up`) or down position: the
    /// pulse changes by the rate every 24 ms (at once when the rate is 0).
    fn servo_travel(&self, up: bool) -> f64 {
        let s = self.servo;
        if s.up == up {
            return 0.0;
        }
        let rate = if up { s.rate_up } else { s.rate_down };
        if rate == 0 {
            return 0.0;
        }
        let d = f64::from(s.max.abs_diff(s.min));
        (d / f64::from(rate)).ceil() * 0.024
    }

    /// Step a move on the 40 µs engine: the step events and its end.
    fn start_move(&mut self, e: Engine, run: &mut Running) {
        if self.now + 1e-9 < self.servo.settled_at {
            self.violations.push(format!(
                "t={:.3}: a move started {:.0} ms before the pen servo reached its position",
                self.now,
                (self.servo.settled_at - self.now) * 1000.0
            ));
        }
        if e.clear & 1 != 0 {
            self.accum[0] = 0;
        }
        if e.clear & 2 != 0 {
            self.accum[1] = 0;
        }
        let (ticks, done_at, events) = self.step_engine(&e);
        let seconds = ticks as f64 * TICK;
        if done_at[0].abs_diff(done_at[1]) > 25 && e.steps[0] > 0 && e.steps[1] > 0 {
            self.violations.push(format!(
                "t={:.3}: the motors of one move finished {:.1} ms apart (a bent line)",
                self.now,
                done_at[0].abs_diff(done_at[1]) as f64 * TICK * 1000.0
            ));
        }
        let min = if self.cfg.firmware >= Version(3, 0, 0) {
            0.004
        } else {
            0.003
        };
        if seconds + 1e-9 < min {
            self.violations.push(format!(
                "t={:.3}: a move of {:.1} ms, shorter than the {:.0} ms the board streams without gaps",
                self.now,
                seconds * 1000.0,
                min * 1000.0
            ));
        }
        run.moving = [e.steps[0] > 0, e.steps[1] > 0];
        run.events = events
            .into_iter()
            .map(|(tick, d)| (self.now + tick as f64 * TICK, d))
            .collect();
        run.end = self.now + seconds;
    }

    /// Run the engine: every tick the rate grows by the acceleration and is added to the
    /// accumulator; each 2³¹ is a step. Returns the ticks taken, the tick each motor took
    /// its last step, and the step events `(tick, delta)`.
    fn step_engine(&mut self, e: &Engine) -> EngineRun {
        const LIMIT: u64 = 25_000 * 3600;
        let mut rate = [e.rate[0] - e.accel[0] / 2, e.rate[1] - e.accel[1] / 2];
        let mut taken = [0u64; 2];
        let mut done_at = [0u64; 2];
        let mut events = Vec::new();
        let mut tick = 0u64;
        while (taken[0] < e.steps[0] || taken[1] < e.steps[1]) && tick < LIMIT {
            tick += 1;
            let mut d = [0i64; 2];
            for k in 0..2 {
                if taken[k] >= e.steps[k] {
                    continue;
                }
                rate[k] += e.accel[k];
                if rate[k] <= 0 && e.accel[k] <= 0 {
                    self.violations.push(format!(
                        "t={:.3}: motor {} stalled {} steps short (its rate fell to zero)",
                        self.now,
                        k + 1,
                        e.steps[k] - taken[k]
                    ));
                    taken[k] = e.steps[k];
                    done_at[k] = tick;
                    continue;
                }
                self.accum[k] += rate[k].max(0);
                if self.accum[k] >= STEP as i64 {
                    self.accum[k] -= STEP as i64;
                    taken[k] += 1;
                    d[k] = e.dir[k];
                    if taken[k] == e.steps[k] {
                        done_at[k] = tick;
                    }
                }
            }
            if d != [0, 0] {
                events.push((tick, d));
            }
        }
        (tick, done_at, events)
    }

    /// Parse and answer the waiting lines, until one is a motion command with no place
    /// in the queue (the parser blocks there, as the board's does).
    fn process(&mut self) {
        while let Some(line) = self.lines.front().cloned() {
            let name = command_name(&line);
            if is_queued(&name) && self.queue_full() {
                return;
            }
            self.lines.pop_front();
            self.log.push(line.clone());
            let reply = match self.execute(&name, &line) {
                Ok(r) => r,
                Err(e) => format!("{e}\r\n{OK}"),
            };
            self.out.extend_from_slice(reply.as_bytes());
        }
    }

    /// One executing and the FIFO (one deep) taken.
    fn queue_full(&self) -> bool {
        (self.running.is_some() || self.frozen) && !self.fifo.is_empty()
    }

    /// Queue a motion command (starting it when the board is idle).
    fn enqueue(&mut self, m: Motion) {
        self.queued += 1;
        self.fifo.push_back(m);
        if self.cfg.freeze_after == Some(self.queued) {
            self.frozen = true;
        }
        if self.running.is_none() {
            self.start_next();
        }
        if self.cfg.button_after == Some(self.queued) {
            self.button = true;
        }
    }

    /// Execute one command; the reply, or the error line.
    fn execute(&mut self, name: &str, line: &str) -> Result<String, String> {
        let args = Args::parse(line)?;
        match name {
            "V" => {
                args.count(0, 0)?;
                Ok(format!(
                    "EBBv13_and_above EB Firmware Version {}\r\n",
                    self.cfg.firmware
                ))
            }
            "EM" => self.cmd_em(&args),
            "SC" => self.cmd_sc(&args),
            "SR" => {
                args.count(1, 2)?;
                args.range(0, 0, i64::from(u32::MAX))?;
                args.opt_range(1, 0, 1)?;
                Ok(OK.into())
            }
            "SP" => self.cmd_sp(&args),
            "LM" => self.cmd_lm(&args),
            "SM" | "XM" => self.cmd_sm(name, &args),
            _ => self.query(name, &args),
        }
    }

    /// The immediate queries and commands.
    fn query(&mut self, name: &str, args: &Args) -> Result<String, String> {
        match name {
            "QG" => {
                args.count(0, 0)?;
                Ok(format!("{:02X}\r\n", self.general()))
            }
            "QB" => {
                args.count(0, 0)?;
                let b = std::mem::take(&mut self.button);
                Ok(format!("{}\r\n{OK}", u8::from(b)))
            }
            "QM" => {
                args.count(0, 0)?;
                let g = self.general();
                let bit = |n: u8| (g >> n) & 1;
                Ok(format!(
                    "QM,{},{},{},{}\n\r",
                    bit(3),
                    bit(2),
                    bit(1),
                    bit(0)
                ))
            }
            "QP" => {
                args.count(0, 0)?;
                Ok(format!("{}\r\n{OK}", u8::from(self.servo.up)))
            }
            "QS" => {
                args.count(0, 0)?;
                let [a, b] = self.position;
                Ok(format!("{a},{b}\n\r{OK}"))
            }
            "CS" => {
                args.count(0, 0)?;
                self.position = [0, 0];
                self.accum = [0, 0];
                Ok(OK.into())
            }
            "ES" => {
                args.count(0, 1)?;
                args.opt_range(0, 0, 1)?;
                let interrupted = !self.idle();
                self.fifo.clear();
                self.running = None;
                Ok(format!("{}\n\r{OK}", u8::from(interrupted)))
            }
            _ => Err(unknown(name)),
        }
    }

    /// The `QG` byte (reading it clears the button latch).
    fn general(&mut self) -> u8 {
        let mut g = 0u8;
        if std::mem::take(&mut self.button) {
            g |= 0x20;
        }
        if self.servo.up {
            g |= 0x10;
        }
        if let Some(r) = &self.running {
            g |= 0x08;
            if r.moving[0] && !r.events.is_empty() {
                g |= 0x04;
            }
            if r.moving[1] && !r.events.is_empty() {
                g |= 0x02;
            }
        }
        if !self.fifo.is_empty() {
            g |= 0x01;
        }
        g
    }

    fn cmd_em(&mut self, a: &Args) -> Result<String, String> {
        a.count(1, 2)?;
        a.range(0, 0, 5)?;
        a.opt_range(1, 0, 5)?;
        self.enqueue(Motion::Enable);
        Ok(OK.into())
    }

    fn cmd_sc(&mut self, a: &Args) -> Result<String, String> {
        a.count(2, 2)?;
        a.range(0, 0, 255)?;
        a.range(1, 0, 65_535)?;
        let (p, v) = (a.get(0), a.get(1) as u32);
        let ok = match p {
            1 | 2 => v <= 2,
            4 | 5 => v >= 1,
            8 => (1..=8).contains(&v),
            9 => (1..=6).contains(&v),
            13 => v <= 1,
            _ => true,
        };
        if !ok {
            return Err(INVALID.into());
        }
        match p {
            4 => self.servo.min = v,
            5 => self.servo.max = v,
            10 => (self.servo.rate_up, self.servo.rate_down) = (v, v),
            11 => self.servo.rate_up = v,
            12 => self.servo.rate_down = v,
            _ => {}
        }
        Ok(OK.into())
    }

    fn cmd_sp(&mut self, a: &Args) -> Result<String, String> {
        a.count(1, 3)?;
        a.range(0, 0, 3)?;
        a.opt_range(1, 1, 65_535)?;
        a.opt_range(2, 0, 7)?;
        let v = a.get(0);
        let ms = a.values.get(1).copied().unwrap_or(0) as u32;
        match v {
            0 | 1 => self.enqueue(Motion::Pen { up: v == 1, ms }),
            _ => {
                // 2 and 3 lift at once, bypassing the queue (3 also keeps it up)
                self.servo.settled_at = self.now + self.servo_travel(true);
                self.servo.up = true;
            }
        }
        Ok(OK.into())
    }

    fn cmd_lm(&mut self, a: &Args) -> Result<String, String> {
        a.count(6, 7)?;
        for i in 0..6 {
            a.range(i, i64::from(i32::MIN), i64::from(i32::MAX))?;
        }
        a.opt_range(6, 0, 3)?;
        let mut e = Engine {
            rate: [a.get(0), a.get(3)],
            steps: [0, 0],
            accel: [a.get(2), a.get(5)],
            dir: [1, 1],
            clear: a.values.get(6).copied().unwrap_or(0) as u8,
        };
        for (k, s) in [a.get(1), a.get(4)].into_iter().enumerate() {
            // negative steps with a positive rate: the firmware flips rate, steps and
            // acceleration, so the sign of the rate gives the direction
            let (mut rate, mut accel) = (e.rate[k], e.accel[k]);
            if s < 0 && rate >= 0 {
                rate = -rate;
                accel = -accel;
            }
            e.dir[k] = if rate < 0 { -1 } else { 1 };
            e.rate[k] = rate.abs();
            e.accel[k] = if rate < 0 { -accel } else { accel };
            e.steps[k] = s.unsigned_abs();
        }
        if e.steps == [0, 0] {
            self.violations.push(format!(
                "t={:.3}: an LM that moves no motor: {a:?}",
                self.now
            ));
        }
        self.enqueue(Motion::Move(e));
        Ok(OK.into())
    }

    fn cmd_sm(&mut self, name: &str, a: &Args) -> Result<String, String> {
        let (lo, hi) = if name == "SM" { (2, 4) } else { (3, 4) };
        a.count(lo, hi)?;
        a.range(0, 1, i64::from(u32::MAX))?;
        a.range(1, i64::from(i32::MIN), i64::from(i32::MAX))?;
        a.opt_range(2, i64::from(i32::MIN), i64::from(i32::MAX))?;
        a.opt_range(3, 0, 3)?;
        let ms = a.get(0);
        let (s1, s2) = (a.get(1), a.values.get(2).copied().unwrap_or(0));
        let (m1, m2) = if name == "XM" {
            (s1 + s2, s1 - s2)
        } else {
            (s1, s2)
        };
        if m1 == 0 && m2 == 0 {
            self.enqueue(Motion::Delay(ms as u32));
            return Ok(OK.into());
        }
        let ticks = (ms as f64 / 1000.0 / TICK).max(1.0);
        let rate = |s: i64| (s.unsigned_abs() as f64 * STEP / ticks).ceil() as i64;
        let e = Engine {
            rate: [rate(m1), rate(m2)],
            steps: [m1.unsigned_abs(), m2.unsigned_abs()],
            accel: [0, 0],
            dir: [if m1 < 0 { -1 } else { 1 }, if m2 < 0 { -1 } else { 1 }],
            clear: a.values.get(3).copied().unwrap_or(0) as u8,
        };
        if e.rate.iter().any(|&r| r > STEP as i64) {
            return Err(format!(
                "!0 Err: <axis{}> step rate too high",
                if e.rate[0] > STEP as i64 { 1 } else { 2 }
            ));
        }
        self.enqueue(Motion::Move(e));
        Ok(OK.into())
    }
}

/// `!6`, as the firmware words it.
const INVALID: &str = "!6 Err: Invalid parameter value";

/// `!8` for an unknown command, with the hex of its letters.
fn unknown(name: &str) -> String {
    let hex: String = name.bytes().map(|b| format!("{b:02X}")).collect();
    format!("!8 Err: Unknown command '{name}:{hex}'")
}

/// The command's name: its letters before the first comma, upper-cased (commands are
/// case-insensitive).
fn command_name(line: &str) -> String {
    line.split(',')
        .next()
        .unwrap_or_default()
        .to_ascii_uppercase()
}

/// Commands that go through the motion queue.
fn is_queued(name: &str) -> bool {
    matches!(name, "SM" | "XM" | "LM" | "EM" | "SP" | "HM")
}

/// A command's parameters, parsed as the firmware does.
#[derive(Debug)]
struct Args {
    values: Vec<i64>,
}

impl Args {
    /// Integers separated by commas after the name; a character that is neither a digit
    /// nor a comma is `!5`, an empty or overlong number `!6`.
    fn parse(line: &str) -> Result<Args, String> {
        let mut values = Vec::new();
        let Some((_, rest)) = line.split_once(',') else {
            return Ok(Args { values });
        };
        for field in rest.split(',') {
            let digits = field.strip_prefix('-').unwrap_or(field);
            if let Some(bad) = digits.chars().find(|c| !c.is_ascii_digit()) {
                if digits.starts_with(bad) {
                    return Err(INVALID.into());
                }
                return Err(format!("!5 Err: Need comma next, found: '{bad}'"));
            }
            let v: i64 = field.parse().map_err(|_| INVALID.to_string())?;
            values.push(v);
        }
        Ok(Args { values })
    }

    fn count(&self, lo: usize, hi: usize) -> Result<(), String> {
        if self.values.len() < lo {
            Err("!4 Err: Missing parameter(s)".into())
        } else if self.values.len() > hi {
            Err("!7 Err: Extra parameter".into())
        } else {
            Ok(())
        }
    }

    fn get(&self, i: usize) -> i64 {
        self.values.get(i).copied().unwrap_or(0)
    }

    fn range(&self, i: usize, lo: i64, hi: i64) -> Result<(), String> {
        if (lo..=hi).contains(&self.get(i)) {
            Ok(())
        } else {
            Err(INVALID.into())
        }
    }

    fn opt_range(&self, i: usize, lo: i64, hi: i64) -> Result<(), String> {
        if i < self.values.len() {
            self.range(i, lo, hi)
        } else {
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::machine::ebb::Geometry;

    fn sim() -> EbbSim {
        EbbSim::new(EbbSimConfig {
            firmware: Version(3, 0, 2),
            axes: Axes {
                steps_per_mm: 80.0,
                geometry: Geometry::Mixed,
            },
            button_after: None,
            freeze_after: None,
        })
    }

    fn ask(s: &mut EbbSim, cmd: &str) -> String {
        s.host_write(format!("{cmd}\r").as_bytes());
        String::from_utf8(s.host_read()).unwrap()
    }

    #[test]
    fn replies_and_errors_follow_the_reference() {
        let mut s = sim();
        assert_eq!(
            ask(&mut s, "v"),
            "EBBv13_and_above EB Firmware Version 3.0.2\r\n"
        );
        assert_eq!(
            ask(&mut s, "SM,100"),
            "!4 Err: Missing parameter(s)\r\nOK\r\n"
        );
        assert_eq!(
            ask(&mut s, "SM,100A"),
            "!5 Err: Need comma next, found: 'A'\r\nOK\r\n"
        );
        assert_eq!(
            ask(&mut s, "SP,-1"),
            "!6 Err: Invalid parameter value\r\nOK\r\n"
        );
        assert_eq!(
            ask(&mut s, "SM,1,1,1,0,0"),
            "!7 Err: Extra parameter\r\nOK\r\n"
        );
        assert_eq!(
            ask(&mut s, "BB"),
            "!8 Err: Unknown command 'BB:4242'\r\nOK\r\n"
        );
        assert_eq!(
            ask(&mut s, "SM,0,10,10"),
            "!6 Err: Invalid parameter value\r\nOK\r\n"
        );
        assert_eq!(ask(&mut s, "QG"), "10\r\n");
        assert_eq!(ask(&mut s, "QS"), "0,0\n\rOK\r\n");
    }

    #[test]
    fn lm_steps_as_the_reference_example_and_the_queue_blocks_the_third() {
        let mut s = sim();
        // Example 6: 500 → 800 steps/s over 50 steps takes 77 ms
        assert_eq!(ask(&mut s, "LM,42950000,50,13400,0,0,0"), "OK\r\n");
        assert_eq!(ask(&mut s, "LM,42950000,-50,13400,0,0,0"), "OK\r\n");
        assert_eq!(ask(&mut s, "QG"), "1D\r\n"); // pen up, cmd, motor 1, FIFO
        // a third motion command blocks the parser: no reply, not even to a query
        s.host_write(b"SM,10,5,5\rQG\r");
        assert!(s.host_read().is_empty());
        s.advance_to(0.0765, false);
        assert!((45..50).contains(&s.position()[0]), "{:?}", s.position());
        assert!(s.host_read().is_empty());
        s.advance_to(0.078, false);
        assert_eq!(String::from_utf8(s.host_read()).unwrap(), "OK\r\n1D\r\n");
        s.advance_to(1.0, false);
        assert_eq!(s.position(), [5, 5]);
        assert!(s.idle());
    }
}
