//! A simulated GRBL 1.1h (or Marlin) pen plotter on a virtual clock.
//!
//! [`Sim`] is a state machine advanced by [`Sim::advance_to`]: bytes written by the host
//! travel over a modelled serial wire (10 bits per byte at the baud rate plus half the
//! round-trip latency each way) into a 128-byte receive buffer that loses bytes when full,
//! as real GRBL's does; real-time commands (`?`, `!`, `~`, Ctrl-X) are picked off on
//! arrival. The main loop reads lines from the buffer, answers `ok`/`error:N` once a line
//! is planned, stalls while the 15-block planner is full, synchronises on pen (spindle)
//! changes and dwells, and the planner executes motion with GRBL's time model. Pen-down
//! motion is recorded and can be read back as an [`Ink`].
//!
//! [`SimLink`] is the host's end of the wire in virtual time (a [`crate::device::link::Link`]);
//! [`pty`] serves a simulator on a pseudo-terminal in (scaled) real time.

pub mod config;
pub(crate) mod interp;
pub mod pace;
pub mod planner;
pub mod pty;

pub use config::{Dialect, Firmware, PenModel, SimConfig};

/// Faults a misbehaving controller shows, injected into a [`Sim`] with
/// [`Sim::inject`] so that tests can watch the streamer cope. Each is keyed on the count
/// of lines the controller has answered (`ok` or `error:N`), and fires once; without
/// faults the simulator is an exact GRBL 1.1.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Faults {
    /// After answering this many lines, send these bytes (noise on the line).
    pub noise: Option<(u64, Vec<u8>)>,
    /// The answer to this line (1-based) is these bytes instead of `ok` (a garbled `ok`).
    pub garbled_ok: Option<(u64, Vec<u8>)>,
    /// After answering this many lines, send one line of this many bytes.
    pub overlong: Option<(u64, usize)>,
    /// After answering this many lines, send nothing more, ever (a hung controller).
    pub silent_after: Option<u64>,
    /// After answering this many lines, status reports give `NaN` positions.
    pub nan_status_after: Option<u64>,
    /// After answering this many lines, raise this alarm (a hard limit, say): motion
    /// stops at once and the controller waits for a reset.
    pub alarm_after: Option<(u64, u8)>,
    /// Reject the line with this number (1-based count of lines received) with this error.
    pub error_on: Option<(u64, u8)>,
    /// After answering this many lines, reset itself (a brown-out): banner, and ALARM:3
    /// when it was moving.
    pub reset_after: Option<u64>,
    /// After answering this many lines, take no more lines (hold them unanswered) while
    /// answering status reports, Idle once the motion planned ends: a stuck firmware.
    pub stall_after: Option<u64>,
    /// After answering this many lines, stop moving while reporting Run (a stuck step
    /// generator); lines are taken until the planner is full. A reset clears it.
    pub freeze_after: Option<u64>,
}
pub use interp::Modal;

use crate::device::grbl::{self, MachineState};
use crate::device::virtual_time::{Simulated, VirtualLink};
use crate::geom::Point;
use crate::ink::{Ink, Stroke};
use interp::Op;
use planner::{Planner, Step};
use std::collections::VecDeque;

/// What the simulated controller did, for reports and tests.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimStats {
    /// Lines answered `ok`.
    pub ok: u64,
    /// Lines answered `error:N`.
    pub errors: u64,
    /// Alarms raised.
    pub alarms: u64,
    /// Bytes lost because the receive buffer was full.
    pub dropped_bytes: u64,
    /// Most bytes ever waiting in the receive buffer.
    pub max_rx_fill: usize,
    /// Pen-down distance, mm.
    pub draw_mm: f64,
    /// Pen-up distance, mm.
    pub travel_mm: f64,
    /// Times the pen went up after drawing.
    pub pen_lifts: u64,
    /// Seconds during which motion was executing.
    pub motion_time: f64,
    /// Of those, the seconds of pen-down (drawing) motion; the rest is pen-up travel.
    pub draw_time: f64,
    /// Virtual time of the last motion end, seconds.
    pub last_motion_end: f64,
    /// Virtual time of the first motion start, seconds.
    pub first_motion_start: Option<f64>,
    /// Soft resets received.
    pub resets: u64,
}

/// One direction of the serial link: bytes with their arrival times, and the arrival
/// times of the bytes that matter to the controller's main loop (real-time commands and
/// line ends), so that the next event is found without scanning the whole wire (a host
/// may put a whole program on it at once).
#[derive(Clone, Debug, Default)]
struct Wire {
    queue: VecDeque<(f64, u8)>,
    last: f64,
    realtime: VecDeque<f64>,
    line_ends: VecDeque<f64>,
}

impl Wire {
    /// Put `data` on the wire now; with the controller's `dialect` (towards the
    /// controller) its real-time bytes and line ends are marked.
    fn send(
        &mut self,
        now: f64,
        one_way: f64,
        byte_time: f64,
        data: &[u8],
        dialect: Option<Dialect>,
    ) {
        for &b in data {
            let t = (now + one_way).max(self.last) + byte_time;
            self.last = t;
            self.queue.push_back((t, b));
            match dialect {
                Some(d) if is_realtime(b, d) => self.realtime.push_back(t),
                Some(_) if b == b'\n' || b == b'\r' => self.line_ends.push_back(t),
                _ => {}
            }
        }
    }

    /// The next byte that has arrived by `now`, if any.
    fn take(&mut self, now: f64, dialect: Dialect) -> Option<u8> {
        let &(t, b) = self.queue.front()?;
        if t > now {
            return None;
        }
        self.queue.pop_front();
        if is_realtime(b, dialect) {
            self.realtime.pop_front();
        } else if b == b'\n' || b == b'\r' {
            self.line_ends.pop_front();
        }
        Some(b)
    }

    fn cut_after(&mut self, t: f64) {
        self.queue.retain(|&(a, _)| a <= t);
        self.realtime.retain(|&a| a <= t);
        self.line_ends.retain(|&a| a <= t);
        self.last = self.last.min(t);
    }
}

/// The simulated controller with its link.
#[derive(Clone, Debug)]
pub struct Sim {
    cfg: SimConfig,
    now: f64,
    to_dev: Wire,
    to_host: Wire,
    rx: VecDeque<u8>,
    line: Vec<u8>,
    ops: VecDeque<Op>,
    line_ok_pending: bool,
    dwell_until: Option<f64>,
    planner: Planner,
    idle_pos: [f64; 3],
    modal: Modal,
    alarm: Option<u8>,
    critical: bool,
    homing: bool,
    resume_pending: bool,
    jog_cancel: bool,
    pen_down: bool,
    strokes: Vec<Vec<Point>>,
    stroke_open: bool,
    report_count: u32,
    status_mask: u32,
    stats: SimStats,
    events: Vec<String>,
    last_error: Option<u8>,
    log_lines: bool,
    executed: Vec<String>,
    faults: Faults,
    /// Lines answered and received, for the faults.
    answered: u64,
    received: u64,
    silent: bool,
    nan_status: bool,
    /// Virtual time of the first fault that fired.
    fault_time: Option<f64>,
    /// The stall fault fired: no more lines are taken until a reset.
    stalled: bool,
    /// The freeze fault fired: no motion until a reset.
    frozen: bool,
    /// grblHAL: an `M6` waits for the tool change acknowledgement (and whether it came).
    tool_wait: bool,
    tool_acked: bool,
    /// FluidNC: reports `Starting` and takes no lines until this virtual time.
    starting_until: Option<f64>,
}

impl Sim {
    /// A powered-up controller at virtual time 0 that has just printed its banner.
    pub fn new(cfg: SimConfig) -> Self {
        let planner = Planner::new(cfg.limits, cfg.planner_blocks);
        let mut s = Sim {
            modal: Modal::default(),
            cfg,
            now: 0.0,
            to_dev: Wire::default(),
            to_host: Wire::default(),
            rx: VecDeque::new(),
            line: Vec::new(),
            ops: VecDeque::new(),
            line_ok_pending: false,
            dwell_until: None,
            planner,
            idle_pos: [0.0; 3],
            alarm: None,
            critical: false,
            homing: false,
            resume_pending: false,
            jog_cancel: false,
            pen_down: false,
            strokes: Vec::new(),
            stroke_open: false,
            report_count: 0,
            status_mask: 1,
            stats: SimStats::default(),
            events: Vec::new(),
            last_error: None,
            log_lines: false,
            executed: Vec::new(),
            faults: Faults::default(),
            answered: 0,
            received: 0,
            silent: false,
            nan_status: false,
            fault_time: None,
            stalled: false,
            frozen: false,
            tool_wait: false,
            tool_acked: false,
            starting_until: None,
        };
        // GRBL with homing enabled starts locked; Marlin has no such lock
        if s.cfg.homing && s.cfg.dialect == Dialect::Grbl {
            s.alarm = Some(0);
        }
        if s.cfg.resets_on_open {
            s.boot();
        }
        s
    }

    /// Misbehave as `faults` say (see [`Faults`]).
    pub fn inject(&mut self, faults: Faults) {
        self.faults = faults;
    }

    /// Virtual time at which the first injected fault fired, if one did.
    pub fn fault_time(&self) -> Option<f64> {
        self.fault_time
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// Virtual time, seconds.
    pub fn now(&self) -> f64 {
        self.now
    }

    /// Statistics so far.
    pub fn stats(&self) -> &SimStats {
        &self.stats
    }

    /// Notable events (alarms, resets, holds) with their times, for tests and reports.
    pub fn events(&self) -> &[String] {
        &self.events
    }

    /// Keep every G-code line the controller executes (normalised; not `$` system
    /// commands), to check that none was lost, duplicated or reordered on the way.
    pub fn log_lines(&mut self, on: bool) {
        self.log_lines = on;
    }

    /// The lines executed so far (when [`Sim::log_lines`] is on).
    pub fn executed_lines(&self) -> &[String] {
        &self.executed
    }

    /// The machine state as a status report would give it.
    pub fn state(&self) -> MachineState {
        if self.starting_until.is_some_and(|t| self.now < t) {
            MachineState::Starting
        } else if self.tool_wait {
            MachineState::Tool
        } else if self.frozen {
            MachineState::Run
        } else if self.alarm.is_some() {
            MachineState::Alarm
        } else if self.homing {
            MachineState::Home
        } else if self.planner.holding() {
            MachineState::Hold(self.planner.speed() > 1e-9)
        } else if self.planner.front().is_some_and(|b| b.jog) {
            MachineState::Jog
        } else if !self.planner.is_empty() {
            MachineState::Run
        } else {
            MachineState::Idle
        }
    }

    /// Where the tool is, machine millimetres.
    pub fn position(&self) -> [f64; 3] {
        self.planner.position(self.idle_pos)
    }

    /// Whether the pen is down now.
    pub fn pen_is_down(&self) -> bool {
        self.pen_down
    }

    /// The modal G-code state.
    pub fn modal(&self) -> &Modal {
        &self.modal
    }

    /// Bytes waiting in the receive buffer.
    pub fn rx_fill(&self) -> usize {
        self.rx.len()
    }

    /// True when nothing is queued, planned, moving or in flight towards the controller.
    pub fn is_quiet(&self) -> bool {
        self.planner.is_empty()
            && self.ops.is_empty()
            && self.dwell_until.is_none()
            && self.to_dev.queue.is_empty()
            && self.rx.is_empty()
    }

    /// What was drawn (pen-down paths) in machine millimetres, as an `Ink`.
    pub fn drawing(&self) -> Ink {
        let mut ink = Ink::new();
        ink.source = Some("autopen simulator".into());
        ink.strokes = self
            .strokes
            .iter()
            .filter(|s| s.len() >= 2)
            .map(|s| Stroke::new(s.clone()))
            .collect();
        ink
    }

    // ---- the host's side of the wire ----

    /// The host writes `data` now; it arrives after the latency and wire time.
    pub fn host_write(&mut self, data: &[u8]) {
        let one_way = self.cfg.latency / 2.0;
        let bt = self.cfg.byte_time();
        self.to_dev
            .send(self.now, one_way, bt, data, Some(self.cfg.dialect));
    }

    /// Bytes that have reached the host by now.
    pub fn host_read(&mut self) -> Vec<u8> {
        let mut out = Vec::new();
        while let Some(&(t, b)) = self.to_host.queue.front() {
            if t > self.now {
                break;
            }
            out.push(b);
            self.to_host.queue.pop_front();
        }
        out
    }

    /// When the next byte for the host arrives, if one is on its way.
    pub fn next_host_byte(&self) -> Option<f64> {
        self.to_host.queue.front().map(|&(t, _)| t)
    }

    /// The cable is pulled now: bytes still on the wire are lost both ways. The controller
    /// goes on with what it has received.
    pub fn disconnect(&mut self) {
        self.to_dev.cut_after(self.now);
        self.to_host.queue.clear();
        self.to_host.last = self.now;
        self.events.push(format!("{:.3} disconnect", self.now));
    }

    // ---- the clock ----

    /// Run the controller until virtual time `t_end`, or, when `stop_on_output`, until a
    /// new byte reaches the host (then the time of that byte). Bytes that had reached the
    /// host before the call do not stop it, so a caller that does not read them still
    /// moves the clock on; read them with [`Sim::host_read`]. A `t_end` in the past (or
    /// not a number) runs nothing. Returns the time reached.
    pub fn advance_to(&mut self, t_end: f64, stop_on_output: bool) -> f64 {
        if t_end.is_nan() {
            return self.now;
        }
        let start = self.now;
        loop {
            self.deliver();
            self.main_loop();
            let new_output = if stop_on_output {
                let q = &self.to_host.queue;
                q.get(q.partition_point(|&(t, _)| t <= start))
                    .map(|&(t, _)| t)
            } else {
                None
            };
            if new_output.is_some_and(|t| t <= self.now) {
                return self.now;
            }
            if self.now >= t_end {
                return self.now;
            }
            let mut t_next = t_end;
            if let Some(t) = self.next_input_event() {
                t_next = t_next.min(t);
            }
            if let Some(t) = self.dwell_until {
                t_next = t_next.min(t);
            }
            if let Some(t) = self.starting_until.filter(|&t| t > self.now) {
                t_next = t_next.min(t);
            }
            if let Some(t) = new_output {
                t_next = t_next.min(t);
            }
            let t_next = t_next.max(self.now);
            self.run_motion(t_next);
        }
    }

    /// Run until everything received has been executed and the machine is idle (or
    /// stopped in a hold or alarm), at most `max_seconds` more.
    pub fn run_until_quiet(&mut self, max_seconds: f64) {
        let end = self.now + max_seconds;
        while self.now < end {
            let stuck = self.planner.holding() || self.critical || self.alarm.is_some();
            if self.is_quiet() || (stuck && self.to_dev.queue.is_empty()) {
                break;
            }
            let step = (self.now + 1.0).min(end);
            self.advance_to(step, false);
        }
    }

    /// Advance motion up to `t`, handling block ends and hold stops on the way.
    fn run_motion(&mut self, t: f64) {
        if self.frozen {
            self.now = self.now.max(t);
            return;
        }
        while self.now < t {
            let was_moving = !self.planner.is_empty();
            match self.planner.step(t - self.now) {
                Step::Idle => {
                    self.now = t;
                }
                Step::Moved(dt) => {
                    let draw = self.front_draws();
                    self.mark_motion(dt, draw);
                    self.now += dt;
                }
                Step::Stopped(dt) => {
                    let draw = self.front_draws();
                    self.mark_motion(dt, draw);
                    self.now += dt;
                    self.on_hold_stopped();
                }
                Step::Finished(dt, b) => {
                    let draw = b.draw && self.pen_draws_at(b.start) && self.pen_draws_at(b.target);
                    self.mark_motion(dt, draw);
                    self.now += dt;
                    self.idle_pos = b.target;
                    self.record_segment(b.start, b.target, b.draw);
                    if self.planner.is_empty() {
                        self.stats.last_motion_end = self.now;
                        if self.planner.holding() {
                            self.on_hold_stopped();
                        }
                    }
                    // a planned line may now fit: let the main loop run before more time passes
                    if was_moving {
                        return;
                    }
                }
            }
        }
    }

    fn mark_motion(&mut self, dt: f64, draw: bool) {
        if dt > 0.0 {
            if self.stats.first_motion_start.is_none() {
                self.stats.first_motion_start = Some(self.now);
            }
            self.stats.motion_time += dt;
            if draw {
                self.stats.draw_time += dt;
            }
        }
    }

    /// Whether the executing block draws (pen down at its start and its end).
    fn front_draws(&self) -> bool {
        self.planner
            .front()
            .is_some_and(|b| b.draw && self.pen_draws_at(b.start) && self.pen_draws_at(b.target))
    }

    fn record_segment(&mut self, from: [f64; 3], to: [f64; 3], draw: bool) {
        let d = ((to[0] - from[0]).powi(2) + (to[1] - from[1]).powi(2)).sqrt();
        let draw = draw && self.pen_draws_at(from) && self.pen_draws_at(to);
        if draw {
            self.stats.draw_mm += d;
            let a = Point::new(from[0], from[1]);
            let b = Point::new(to[0], to[1]);
            let cont = self.stroke_open
                && self
                    .strokes
                    .last()
                    .and_then(|s| s.last())
                    .is_some_and(|p| p.dist(a) < 1e-6);
            if !cont {
                self.strokes.push(vec![a]);
                self.stroke_open = true;
            }
            if let Some(s) = self.strokes.last_mut() {
                s.push(b);
            }
        } else {
            self.stats.travel_mm += d;
        }
        if let PenModel::ZBelow(_) = self.cfg.pen {
            let down = self.pen_draws_at(to);
            self.set_pen(down);
        }
    }

    fn pen_draws_at(&self, p: [f64; 3]) -> bool {
        match self.cfg.pen {
            PenModel::ZBelow(z) => p[2] <= z + 1e-9,
            _ => self.pen_down,
        }
    }

    fn set_pen(&mut self, down: bool) {
        if self.pen_down && !down {
            self.stats.pen_lifts += 1;
        }
        if !down {
            self.stroke_open = false;
        }
        self.pen_down = down;
    }

    // ---- input ----

    fn next_input_event(&self) -> Option<f64> {
        // ordinary bytes only matter when they complete a line the main loop can take, or
        // when the buffer is full (they are lost); real-time bytes always matter
        let w = &self.to_dev;
        let mut next = w.realtime.front().copied();
        if !self.main_blocked() {
            let first = if self.rx.len() + 1 >= self.cfg.rx_buffer {
                w.queue.front().map(|&(t, _)| t)
            } else {
                w.line_ends.front().copied()
            };
            next = match (next, first) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            };
        }
        next
    }

    fn main_blocked(&self) -> bool {
        !self.ops.is_empty()
            || self.critical
            || self.stalled
            || self.starting_until.is_some_and(|t| self.now < t)
    }

    fn deliver(&mut self) {
        while let Some(b) = self.to_dev.take(self.now, self.cfg.dialect) {
            self.isr(b);
            if !self.main_blocked() {
                self.main_loop();
            }
        }
    }

    /// The serial receive interrupt: real-time commands act at once, other bytes go into
    /// the buffer or are lost when it is full.
    fn isr(&mut self, b: u8) {
        if is_realtime(b, self.cfg.dialect) {
            match b {
                grbl::STATUS_QUERY => self.status_report(),
                grbl::FEED_HOLD => self.feed_hold(),
                grbl::CYCLE_START => self.cycle_start(),
                grbl::SOFT_RESET => self.soft_reset(),
                grbl::TOOL_CHANGE_ACK if self.tool_wait => self.tool_acked = true,
                grbl::JOG_CANCEL if self.state() == MachineState::Jog => {
                    self.jog_cancel = true;
                    self.planner.start_hold();
                }
                _ => {}
            }
            return;
        }
        if self.rx.len() + 1 >= self.cfg.rx_buffer {
            self.stats.dropped_bytes += 1;
            return;
        }
        if self.starting_until.is_some_and(|t| self.now < t) {
            // an ESP32 still booting has no UART yet: what it is sent is lost
            return;
        }
        self.rx.push_back(b);
        self.stats.max_rx_fill = self.stats.max_rx_fill.max(self.rx.len());
    }

    fn emit(&mut self, text: &str) {
        if self.cfg.firmware == Firmware::FluidNc {
            // FluidNC's UART ends its lines in \n alone
            let t = text.replace("\r\n", "\n");
            return self.emit_bytes(t.as_bytes());
        }
        self.emit_bytes(text.as_bytes());
    }

    /// Power-up (or a brown-out): FluidNC's ESP32 prints its ROM boot log and startup
    /// messages and says `Starting` for a moment; then the banner.
    fn boot(&mut self) {
        if self.cfg.dialect == Dialect::Grbl && self.cfg.firmware == Firmware::FluidNc {
            self.emit(FLUIDNC_BOOT_LOG);
            self.starting_until = Some(self.now + 0.3);
        }
        self.banner();
    }

    fn emit_bytes(&mut self, bytes: &[u8]) {
        if self.silent {
            return;
        }
        let one_way = self.cfg.latency / 2.0;
        let bt = self.cfg.byte_time();
        self.to_host.send(self.now, one_way, bt, bytes, None);
    }

    fn banner(&mut self) {
        match self.cfg.dialect {
            Dialect::Grbl => {
                self.emit(match self.cfg.firmware {
                    Firmware::Grbl => "\r\nGrbl 1.1h ['$' for help]\r\n",
                    Firmware::GrblHal => "\r\nGrblHAL 1.1f ['$' or '$HELP' for help]\r\n",
                    Firmware::FluidNc => {
                        "\r\nGrbl 3.9 [FluidNC v3.9.5 (wifi-esp32) '$' for help]\r\n"
                    }
                });
                if self.alarm.is_some() {
                    self.emit("[MSG:'$H'|'$X' to unlock]\r\n");
                }
            }
            Dialect::Marlin => self.emit("start\r\n"),
        }
    }

    fn raise_alarm(&mut self, code: u8) {
        self.alarm = Some(code);
        self.stats.alarms += 1;
        self.events.push(format!("{:.3} ALARM:{code}", self.now));
        self.emit(&format!("ALARM:{code}\r\n"));
    }

    fn feed_hold(&mut self) {
        match self.state() {
            MachineState::Run => {
                self.planner.start_hold();
                self.events.push(format!("{:.3} hold", self.now));
            }
            MachineState::Jog => {
                self.jog_cancel = true;
                self.planner.start_hold();
            }
            _ => {}
        }
    }

    fn cycle_start(&mut self) {
        if self.tool_wait && self.tool_acked {
            self.tool_wait = false;
            self.tool_acked = false;
            if matches!(self.ops.front(), Some(Op::ToolWait)) {
                self.ops.pop_front();
            }
            self.events
                .push(format!("{:.3} tool change done", self.now));
            return;
        }
        if self.planner.holding() {
            if self.planner.speed() > 1e-9 {
                self.resume_pending = true;
            } else {
                self.planner.resume();
                self.events.push(format!("{:.3} resume", self.now));
            }
        }
    }

    fn on_hold_stopped(&mut self) {
        if self.jog_cancel {
            self.jog_cancel = false;
            self.idle_pos = self.planner.clear(self.idle_pos);
            self.modal.set_position(self.idle_pos);
            return;
        }
        if self.resume_pending {
            self.resume_pending = false;
            self.planner.resume();
        }
    }

    fn soft_reset(&mut self) {
        self.soft_reset_quiet();
        self.banner();
    }

    /// A reset without its banner: motion stops (ALARM:3 when moving), buffers and
    /// modal state cleared, faults that hold the controller undone.
    fn soft_reset_quiet(&mut self) {
        self.stats.resets += 1;
        let moving = matches!(
            self.state(),
            MachineState::Run | MachineState::Jog | MachineState::Home | MachineState::Hold(true)
        );
        // the partial block up to here was drawn
        if let Some(b) = self.planner.front().cloned() {
            let here = self.planner.position(self.idle_pos);
            self.record_segment(b.start, here, b.draw);
        }
        self.idle_pos = self.planner.clear(self.idle_pos);
        self.events.push(format!("{:.3} reset", self.now));
        if moving {
            self.raise_alarm(3);
        }
        self.rx.clear();
        self.line.clear();
        self.ops.clear();
        self.line_ok_pending = false;
        self.dwell_until = None;
        self.homing = false;
        self.critical = false;
        self.resume_pending = false;
        self.jog_cancel = false;
        self.stalled = false;
        self.frozen = false;
        self.tool_wait = false;
        self.tool_acked = false;
        self.modal.reset(self.idle_pos);
        self.set_pen(false);
    }

    fn status_report(&mut self) {
        if self.cfg.dialect == Dialect::Marlin {
            return;
        }
        let p = if self.nan_status {
            [f64::NAN; 3]
        } else {
            self.position()
        };
        let mut s = format!(
            "<{}|MPos:{:.3},{:.3},{:.3}",
            self.state().as_grbl(),
            p[0],
            p[1],
            p[2]
        );
        // grblHAL and FluidNC report the buffers by default
        if self.status_mask & 2 != 0 || self.cfg.firmware != Firmware::Grbl {
            let free_blocks = self.cfg.planner_blocks.saturating_sub(self.planner.len());
            let free_rx = self.cfg.rx_buffer.saturating_sub(1 + self.rx.len());
            s.push_str(&format!("|Bf:{free_blocks},{free_rx}"));
        }
        s.push_str(&format!(
            "|FS:{:.0},{:.0}",
            self.planner.speed() * 60.0,
            self.modal.spindle_speed()
        ));
        if self.report_count.is_multiple_of(10) {
            let o = self.modal.work_offset();
            s.push_str(&format!("|WCO:{:.3},{:.3},{:.3}", o[0], o[1], o[2]));
            if self.cfg.firmware == Firmware::GrblHal {
                // fields classic GRBL does not have, which a sender must ignore
                s.push_str("|WCS:G54|T:0");
            }
        } else if self.report_count % 10 == 1 {
            s.push_str("|Ov:100,100,100");
        }
        self.report_count = self.report_count.wrapping_add(1);
        s.push_str(">\r\n");
        self.emit(&s);
    }

    // ---- the main loop ----

    fn main_loop(&mut self) {
        loop {
            if self.critical || self.stalled || self.starting_until.is_some_and(|t| self.now < t) {
                return;
            }
            if !self.ops.is_empty() {
                if !self.run_ops() {
                    return;
                }
                continue;
            }
            if self.line_ok_pending {
                self.line_ok_pending = false;
                self.respond_ok();
            }
            let Some(b) = self.rx.pop_front() else {
                return;
            };
            if b == b'\n' || b == b'\r' {
                let raw = std::mem::take(&mut self.line);
                self.execute_line(&raw);
            } else if self.line.len() < 4 * self.cfg.line_buffer.max(1) + 256 {
                self.line.push(b);
            } else {
                // keep the overflow visible without growing without bound
                self.line.truncate(4 * self.cfg.line_buffer.max(1) + 256);
            }
        }
    }

    fn respond_ok(&mut self) {
        self.stats.ok += 1;
        self.answered += 1;
        match self.faults.garbled_ok.take() {
            Some((k, bytes)) if k == self.answered => {
                self.note_fault();
                self.emit_bytes(&bytes);
            }
            other => {
                self.faults.garbled_ok = other;
                self.emit("ok\r\n");
            }
        }
        self.after_answer();
    }

    fn note_fault(&mut self) {
        self.fault_time.get_or_insert(self.now);
    }

    /// The injected faults due once `self.answered` lines are answered.
    fn after_answer(&mut self) {
        let n = self.answered;
        let due = |k: &Option<u64>| k.is_some_and(|k| k <= n);
        if let Some((k, bytes)) = self.faults.noise.take() {
            if k <= n {
                self.note_fault();
                self.emit_bytes(&bytes);
            } else {
                self.faults.noise = Some((k, bytes));
            }
        }
        if let Some((k, len)) = self.faults.overlong
            && k <= n
        {
            self.faults.overlong = None;
            self.note_fault();
            let mut line = vec![b'A'; len];
            line.extend_from_slice(b"\r\n");
            self.emit_bytes(&line);
        }
        if due(&self.faults.nan_status_after) {
            self.faults.nan_status_after = None;
            self.note_fault();
            self.nan_status = true;
        }
        if let Some((k, code)) = self.faults.alarm_after
            && k <= n
        {
            self.faults.alarm_after = None;
            self.note_fault();
            self.idle_pos = self.planner.clear(self.idle_pos);
            self.modal.set_position(self.idle_pos);
            self.ops.clear();
            self.line_ok_pending = false;
            self.raise_alarm(code);
            self.emit("[MSG:Reset to continue]\r\n");
            self.critical = true;
        }
        if due(&self.faults.reset_after) {
            self.faults.reset_after = None;
            self.note_fault();
            self.soft_reset_quiet();
            self.boot();
        }
        if due(&self.faults.stall_after) {
            self.faults.stall_after = None;
            self.note_fault();
            self.stalled = true;
        }
        if due(&self.faults.freeze_after) {
            self.faults.freeze_after = None;
            self.note_fault();
            self.frozen = true;
        }
        if due(&self.faults.silent_after) {
            self.faults.silent_after = None;
            self.note_fault();
            self.silent = true;
        }
    }

    fn respond_error(&mut self, code: u8) {
        self.stats.errors += 1;
        self.answered += 1;
        self.last_error = Some(code);
        match self.cfg.dialect {
            Dialect::Grbl => self.emit(&format!("error:{code}\r\n")),
            Dialect::Marlin => {
                self.emit(&format!("echo:{}\r\nok\r\n", grbl::error_message(code)));
            }
        }
        self.after_answer();
    }

    fn execute_line(&mut self, raw: &[u8]) {
        let text = String::from_utf8_lossy(raw);
        let norm = match crate::gcode::parse::normalized(&text) {
            Ok(n) => n,
            Err(_) => std::borrow::Cow::Borrowed(text.trim()),
        };
        if norm.len() >= self.cfg.line_buffer {
            return self.respond_error(11);
        }
        if norm.is_empty() {
            return self.respond_ok();
        }
        self.received += 1;
        if let Some((k, code)) = self.faults.error_on
            && k == self.received
        {
            self.faults.error_on = None;
            self.note_fault();
            return self.respond_error(code);
        }
        // program lines only: a sender's own `$` commands ($I, $X, …) are not the job's
        if self.log_lines && !norm.starts_with('$') {
            self.executed.push(norm.to_string());
        }
        if self.cfg.firmware == Firmware::GrblHal && is_tool_change(&norm) {
            self.ops = vec![Op::Sync, Op::ToolWait].into();
            self.line_ok_pending = true;
            return;
        }
        let result = if self.cfg.dialect == Dialect::Grbl && norm.starts_with('$') {
            self.system_command(&norm)
        } else if self.alarm.is_some() || self.state() == MachineState::Jog {
            Err(9)
        } else {
            // GRBL applies a line's modal changes only when the whole line is valid
            let pos = self.modal.position();
            let mut m = self.modal.clone();
            let r = interp::gcode_line(&mut m, &self.cfg, &norm, pos);
            if r.is_ok() {
                self.modal = m;
            }
            r
        };
        match result {
            Ok(ops) => {
                self.ops = ops.into();
                self.line_ok_pending = true;
            }
            Err(code) => self.respond_error(code),
        }
    }

    /// Execute queued operations of the current line; false when blocked.
    fn run_ops(&mut self) -> bool {
        while let Some(op) = self.ops.front().cloned() {
            match op {
                Op::Plan {
                    target,
                    feed,
                    draw,
                    jog,
                } => {
                    if self.planner.is_full() {
                        return false;
                    }
                    let from = self.modal.planned_end();
                    if !self.planner.push(from, target, feed, draw, jog) && self.planner.is_empty()
                    {
                        self.idle_pos = target;
                    }
                    self.modal.set_planned_end(target);
                }
                Op::Sync => {
                    if !self.planner.is_empty() || self.planner.holding() {
                        return false;
                    }
                }
                Op::Dwell(secs) => match self.dwell_until {
                    None => {
                        self.dwell_until = Some(self.now + secs);
                        return false;
                    }
                    Some(t) if t > self.now + 1e-12 => return false,
                    Some(_) => self.dwell_until = None,
                },
                Op::Pen(down) => self.set_pen(down),
                Op::Output(s) => self.emit(&s),
                Op::SoftLimit => {
                    // GRBL: controlled stop, alarm, and wait for a reset
                    self.idle_pos = self.planner.clear(self.idle_pos);
                    self.modal.set_position(self.idle_pos);
                    self.ops.clear();
                    self.line_ok_pending = false;
                    self.raise_alarm(2);
                    self.emit("[MSG:Reset to continue]\r\n");
                    self.critical = true;
                    return false;
                }
                Op::HomeStart => self.homing = true,
                Op::HomeDone => {
                    self.homing = false;
                    self.alarm = None;
                }
                Op::SetStatusMask(m) => self.status_mask = m,
                Op::ToolWait => {
                    // ended by the acknowledgement and a cycle start (which pop it)
                    if !self.tool_wait {
                        self.tool_wait = true;
                        self.events.push(format!("{:.3} tool change", self.now));
                    }
                    return false;
                }
            }
            self.ops.pop_front();
        }
        true
    }

    fn system_command(&mut self, cmd: &str) -> Result<Vec<Op>, u8> {
        let state = self.state();
        let idle_or_alarm = matches!(state, MachineState::Idle | MachineState::Alarm);
        match cmd {
            "$" => Ok(vec![Op::Output(
                "[HLP:$$ $# $G $I $N $x=val $Nx=line $J=line $SLP $C $X $H ~ ! ? ctrl-x]\r\n"
                    .into(),
            )]),
            "$$" => {
                if !idle_or_alarm {
                    return Err(8);
                }
                Ok(vec![Op::Output(self.settings_text())])
            }
            "$G" => Ok(vec![Op::Output(format!(
                "[GC:{}]\r\n",
                self.modal.gc_text()
            ))]),
            "$I" => Ok(vec![Op::Output(self.build_info())]),
            "$#" => {
                let o = self.modal.wcs();
                let g = self.modal.g92();
                Ok(vec![Op::Output(format!(
                    "[G54:{:.3},{:.3},{:.3}]\r\n[G92:{:.3},{:.3},{:.3}]\r\n[TLO:0.000]\r\n[PRB:0.000,0.000,0.000:0]\r\n",
                    o[0], o[1], o[2], g[0], g[1], g[2]
                ))])
            }
            "$X" => {
                if self.alarm.is_some() {
                    self.alarm = None;
                    Ok(vec![Op::Output("[MSG:Caution: Unlocked]\r\n".into())])
                } else {
                    Ok(vec![])
                }
            }
            "$H" => self.home(idle_or_alarm),
            _ => self.jog_or_setting(cmd, state, idle_or_alarm),
        }
    }

    /// `$H`: homing, when the machine has it and is idle or in alarm: Z up clear of the
    /// paper first, then X and Y to their minimum.
    /// The `$I` answer as each firmware writes it.
    fn build_info(&self) -> String {
        let (rx, blocks) = (self.cfg.rx_buffer, self.cfg.planner_blocks);
        match self.cfg.firmware {
            Firmware::Grbl => {
                format!("[VER:1.1h.20190830:autopen simulator]\r\n[OPT:V,{blocks},{rx}]\r\n")
            }
            Firmware::GrblHal => format!(
                "[VER:1.1f.20240101:]\r\n[OPT:VNMHTSL,{blocks},{},3,0]\r\n[AXS:3:XYZ]\r\n\
                 [NEWOPT:ENUMS,RT+,TC]\r\n[FIRMWARE:grblHAL]\r\n[BOARD:autopen simulator]\r\n",
                rx - 1
            ),
            Firmware::FluidNc => "[VER:3.9 FluidNC v3.9.5 (wifi-esp32) :]\r\n[OPT:PHS]\r\n\
                 [MSG:Machine: autopen simulator]\r\n"
                .into(),
        }
    }

    fn home(&mut self, idle_or_alarm: bool) -> Result<Vec<Op>, u8> {
        if !self.cfg.homing {
            return Err(5);
        }
        if !idle_or_alarm {
            return Err(8);
        }
        let here = self.position();
        self.modal.set_position(here);
        let top = [here[0], here[1], self.cfg.travel_max[2]];
        let home = [self.cfg.travel_min[0], self.cfg.travel_min[1], top[2]];
        Ok(vec![
            Op::HomeStart,
            Op::Plan {
                target: top,
                feed: None,
                draw: false,
                jog: false,
            },
            Op::Plan {
                target: home,
                feed: Some(self.cfg.limits.max_rate[0].min(2000.0)),
                draw: false,
                jog: false,
            },
            Op::Sync,
            Op::HomeDone,
        ])
    }

    /// The `$` commands with an argument: `$J=line` (a jog, when idle or jogging) and
    /// `$N=value` (a setting, when idle or in alarm); anything else is error 3.
    fn jog_or_setting(
        &mut self,
        cmd: &str,
        state: MachineState,
        idle_or_alarm: bool,
    ) -> Result<Vec<Op>, u8> {
        if let Some(jog) = cmd.strip_prefix("$J=") {
            if !matches!(state, MachineState::Idle | MachineState::Jog) {
                return Err(8);
            }
            return interp::jog_line(&mut self.modal, &self.cfg, jog);
        }
        if let Some((n, v)) = cmd[1..].split_once('=') {
            if !idle_or_alarm {
                return Err(8);
            }
            let n: u32 = n.parse().map_err(|_| 3u8)?;
            let v: f64 = v.parse().map_err(|_| 2u8)?;
            return self.set_setting(n, v);
        }
        Err(3)
    }

    fn set_setting(&mut self, n: u32, v: f64) -> Result<Vec<Op>, u8> {
        if v < 0.0 {
            return Err(4);
        }
        let l = &mut self.cfg.limits;
        match n {
            10 => return Ok(vec![Op::SetStatusMask(v as u32)]),
            11 => l.junction_deviation = v,
            12 => self.cfg.arc_tolerance = v,
            20 => self.cfg.soft_limits = v != 0.0,
            22 => self.cfg.homing = v != 0.0,
            110..=112 => l.max_rate[(n - 110) as usize] = v,
            120..=122 => l.accel[(n - 120) as usize] = v,
            130..=132 => {
                let i = (n - 130) as usize;
                self.cfg.travel_max[i] = self.cfg.travel_min[i] + v;
            }
            0..=6 | 13 | 21 | 23..=27 | 30..=32 | 100..=102 => {}
            _ => return Err(3),
        }
        self.planner.limits = self.cfg.limits;
        Ok(vec![])
    }

    fn settings_text(&self) -> String {
        let l = &self.cfg.limits;
        let t = |i: usize| self.cfg.travel_max[i] - self.cfg.travel_min[i];
        let rows: Vec<(u32, String)> = vec![
            (0, "10".into()),
            (1, "25".into()),
            (2, "0".into()),
            (3, "0".into()),
            (4, "0".into()),
            (5, "0".into()),
            (6, "0".into()),
            (10, self.status_mask.to_string()),
            (11, format!("{:.3}", l.junction_deviation)),
            (12, format!("{:.3}", self.cfg.arc_tolerance)),
            (13, "0".into()),
            (20, u8::from(self.cfg.soft_limits).to_string()),
            (21, "0".into()),
            (22, u8::from(self.cfg.homing).to_string()),
            (23, "0".into()),
            (24, "25.000".into()),
            (25, "500.000".into()),
            (26, "250".into()),
            (27, "1.000".into()),
            (30, "1000".into()),
            (31, "0".into()),
            (32, "0".into()),
            (100, "80.000".into()),
            (101, "80.000".into()),
            (102, "80.000".into()),
            (110, format!("{:.3}", l.max_rate[0])),
            (111, format!("{:.3}", l.max_rate[1])),
            (112, format!("{:.3}", l.max_rate[2])),
            (120, format!("{:.3}", l.accel[0])),
            (121, format!("{:.3}", l.accel[1])),
            (122, format!("{:.3}", l.accel[2])),
            (130, format!("{:.3}", t(0))),
            (131, format!("{:.3}", t(1))),
            (132, format!("{:.3}", t(2))),
        ];
        rows.iter().map(|(n, v)| format!("${n}={v}\r\n")).collect()
    }
}

/// What FluidNC prints when its ESP32 starts: the ROM boot log, then its startup
/// messages (plain and `[MSG:…]` lines).
const FLUIDNC_BOOT_LOG: &str = "ets Jul 29 2019 12:21:46\r\n\r\n\
rst:0x1 (POWERON_RESET),boot:0x13 (SPI_FAST_FLASH_BOOT)\r\n\
configsip: 0, SPIWP:0xee\r\n\
mode:DIO, clock div:1\r\n\
load:0x3fff0030,len:1184\r\n\
entry 0x400805e4\r\n\
[MSG:INFO: FluidNC v3.9.5 https://github.com/bdring/FluidNC]\r\n\
[MSG:INFO: Compiled with ESP32 SDK:v4.4.7]\r\n\
[MSG:INFO: Local filesystem type is littlefs]\r\n\
[MSG:INFO: Configuration file:config.yaml]\r\n\
[MSG:INFO: Machine autopen simulator]\r\n\
[MSG:INFO: Board None]\r\n";

/// Whether a normalised line asks for a tool change (an `M6` word).
fn is_tool_change(norm: &str) -> bool {
    let mut chars = norm.chars().peekable();
    while let Some(c) = chars.next() {
        if c.eq_ignore_ascii_case(&'M') {
            let mut num = String::new();
            while let Some(&d) = chars.peek().filter(|d| d.is_ascii_digit() || **d == '.') {
                num.push(d);
                chars.next();
            }
            if num.parse::<f64>() == Ok(6.0) {
                return true;
            }
        }
    }
    false
}

fn is_realtime(b: u8, dialect: Dialect) -> bool {
    dialect == Dialect::Grbl
        && matches!(
            b,
            grbl::STATUS_QUERY
                | grbl::FEED_HOLD
                | grbl::CYCLE_START
                | grbl::SOFT_RESET
                | grbl::JOG_CANCEL
                | grbl::TOOL_CHANGE_ACK
        )
}

/// The host's end of a simulator's wire, in virtual time: a [`crate::device::link::Link`]
/// whose reads advance the simulator's clock (see [`VirtualLink`]).
pub type SimLink<'a> = VirtualLink<'a, Sim>;

impl Simulated for Sim {
    fn now(&self) -> f64 {
        self.now
    }
    fn host_write(&mut self, data: &[u8]) {
        Sim::host_write(self, data);
    }
    fn host_read(&mut self) -> Vec<u8> {
        Sim::host_read(self)
    }
    fn output_ready(&self) -> bool {
        self.next_host_byte().is_some_and(|t| t <= self.now)
    }
    fn advance_to(&mut self, t: f64, stop_on_output: bool) {
        Sim::advance_to(self, t, stop_on_output);
    }
    fn cable_pulled(&mut self) {
        self.disconnect();
    }
    fn link_name(&self) -> &'static str {
        "simulator"
    }
}

/// What a program does, found without a device by running it on a simulator with an
/// ideal link (every line there the moment the controller can take it): the same planner
/// and time model, so the time is the machine's pure motion time.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// Seconds from the first line to the end of motion.
    pub time: f64,
    /// Lines accepted.
    pub ok: u64,
    /// Lines the controller would reject: (index in the program, error number).
    pub errors: Vec<(usize, u8)>,
    /// Alarm raised, if any (e.g. 2: outside the work area).
    pub alarm: Option<u8>,
    /// Pen-down distance, mm.
    pub draw_mm: f64,
    /// Pen-up distance, mm.
    pub travel_mm: f64,
    /// Pen lifts.
    pub pen_lifts: u64,
    /// Bounds of the drawing, machine mm.
    pub bounds: crate::geom::Rect,
}

impl Sim {
    /// Feed a line straight into the main loop (no wire), running the clock while the
    /// controller cannot take it. Returns the controller's errors for it, if any.
    fn feed_direct(&mut self, text: &str) -> Option<u8> {
        while self.main_blocked() && !self.critical {
            let t = self.dwell_until.unwrap_or(self.now + 3600.0);
            self.run_motion(t);
            self.main_loop();
        }
        if self.critical {
            return None;
        }
        let errors = self.stats.errors;
        self.execute_line(text.as_bytes());
        self.main_loop();
        // drop what the controller would have sent
        self.to_host.queue.clear();
        (self.stats.errors > errors).then(|| self.last_error.unwrap_or(0))
    }

    /// Run the clock until the main loop can take a line (motion and dwells go on).
    fn wait_main(&mut self) {
        while self.main_blocked() && !self.critical {
            let t = self.dwell_until.unwrap_or(self.now + 3600.0);
            self.run_motion(t);
            self.main_loop();
        }
    }

    /// Run the clock to `t` while the main loop is free (a line still on the wire).
    fn run_until(&mut self, t: f64) {
        while self.now < t && !self.critical && !self.main_blocked() {
            self.run_motion(t);
            self.main_loop();
        }
    }

    /// Run a whole program and report time, counts and bounds: the lines streamed by
    /// character counting over the configured serial line ([`pace::SerialPace`]: baud,
    /// latency, receive buffer), each taken by the main loop once it has arrived and the
    /// line before is answered, so that the time includes a planner the wire lets run dry.
    pub fn estimate(cfg: SimConfig, lines: &[String]) -> Estimate {
        let mut pace = pace::SerialPace::new(cfg.baud, cfg.latency, cfg.rx_buffer);
        let mut sim = Sim::new(cfg);
        sim.to_host.queue.clear();
        // a machine with homing starts locked in alarm (every line error:9): a plot
        // begins after homing or an unlock, so the estimate does too
        sim.alarm = None;
        let mut errors = Vec::new();
        for (i, l) in lines.iter().enumerate() {
            sim.wait_main();
            if pace.unanswered() {
                pace.answered(sim.now);
            }
            // sent as the streamer sends it: without whitespace, with a newline
            let sent = l.bytes().filter(|b| !b.is_ascii_whitespace()).count() + 1;
            let arrived = pace.send(sent).unwrap_or(sim.now);
            sim.run_until(arrived);
            if let Some(code) = sim.feed_direct(l) {
                errors.push((i, code));
            }
            if sim.critical {
                break;
            }
        }
        while !(sim.critical
            || sim.planner.is_empty() && sim.ops.is_empty() && sim.dwell_until.is_none())
        {
            let t = sim.dwell_until.unwrap_or(sim.now + 3600.0);
            sim.run_motion(t);
            sim.main_loop();
        }
        let ink = sim.drawing();
        Estimate {
            time: sim.now,
            ok: sim.stats.ok,
            errors,
            alarm: sim.alarm.filter(|&a| a != 0),
            draw_mm: sim.stats.draw_mm,
            travel_mm: sim.stats.travel_mm,
            pen_lifts: sim.stats.pen_lifts,
            bounds: ink.bounds(),
        }
    }
}
