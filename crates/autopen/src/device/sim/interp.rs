//! The simulator's G-code interpreter: modal state (units, distance mode, feed, spindle,
//! offsets, position) and the translation of one line into operations for the main loop,
//! with GRBL's error numbers for what it rejects.

use super::config::{Dialect, PenModel, SimConfig};
use crate::gcode::parse::{Line, parse_line};

/// What the main loop does for a line, in order; the line's `ok` follows the last one.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Op {
    /// Queue a straight motion (waits while the planner is full).
    Plan {
        target: [f64; 3],
        feed: Option<f64>,
        draw: bool,
        jog: bool,
    },
    /// Wait until all motion has finished.
    Sync,
    /// Wait this many seconds (after a sync).
    Dwell(f64),
    /// The pen goes down (`true`) or up.
    Pen(bool),
    /// Send text to the host.
    Output(String),
    /// The line's target is outside the travel: alarm 2.
    SoftLimit,
    /// Homing starts.
    HomeStart,
    /// Homing done: alarm cleared.
    HomeDone,
    /// `$10` status report mask.
    SetStatusMask(u32),
    /// grblHAL: wait in the `Tool` state until the tool change is acknowledged and a
    /// cycle start continues.
    ToolWait,
}

/// G-code modal state, positions in machine millimetres.
#[derive(Clone, Debug, PartialEq)]
pub struct Modal {
    /// Millimetres (G21) or inches (G20).
    pub metric: bool,
    /// Absolute (G90) or incremental (G91).
    pub absolute: bool,
    /// Motion mode: 0, 1, 2, 3 (G0–G3) or 80 (cancelled).
    pub motion: u8,
    /// Feed, mm/min, once set.
    pub feed: Option<f64>,
    /// Spindle on (M3/M4).
    pub spindle_on: bool,
    /// Spindle speed S.
    pub s: f64,
    /// Marlin servo angle (`M280`).
    pub servo: Option<f64>,
    wcs: [f64; 3],
    g92: [f64; 3],
    position: [f64; 3],
    planned_end: [f64; 3],
}

impl Default for Modal {
    fn default() -> Self {
        Modal {
            metric: true,
            absolute: true,
            motion: 0,
            feed: None,
            spindle_on: false,
            s: 0.0,
            servo: None,
            wcs: [0.0; 3],
            g92: [0.0; 3],
            position: [0.0; 3],
            planned_end: [0.0; 3],
        }
    }
}

impl Modal {
    /// The state after a reset: defaults, keeping the stored work coordinates (G54 is
    /// persistent in GRBL) and the position.
    pub fn reset(&mut self, position: [f64; 3]) {
        let wcs = self.wcs;
        *self = Modal::default();
        self.wcs = wcs;
        self.position = position;
        self.planned_end = position;
    }

    /// The position after the last interpreted line, machine mm.
    pub fn position(&self) -> [f64; 3] {
        self.position
    }

    /// Set the interpreted and planned position (after a stop).
    pub fn set_position(&mut self, p: [f64; 3]) {
        self.position = p;
        self.planned_end = p;
    }

    pub(crate) fn planned_end(&self) -> [f64; 3] {
        self.planned_end
    }

    pub(crate) fn set_planned_end(&mut self, p: [f64; 3]) {
        self.planned_end = p;
    }

    /// Work coordinate offset (G54 + G92), as status reports give it.
    pub fn work_offset(&self) -> [f64; 3] {
        [
            self.wcs[0] + self.g92[0],
            self.wcs[1] + self.g92[1],
            self.wcs[2] + self.g92[2],
        ]
    }

    /// The G54 offset.
    pub fn wcs(&self) -> [f64; 3] {
        self.wcs
    }

    /// The G92 offset.
    pub fn g92(&self) -> [f64; 3] {
        self.g92
    }

    /// The spindle speed if on, else 0.
    pub fn spindle_speed(&self) -> f64 {
        if self.spindle_on { self.s } else { 0.0 }
    }

    /// The `$G` text.
    pub fn gc_text(&self) -> String {
        format!(
            "G{} G54 G17 G{} G{} G94 M{} M9 T0 F{} S{}",
            self.motion,
            if self.metric { 21 } else { 20 },
            if self.absolute { 90 } else { 91 },
            if self.spindle_on { 3 } else { 5 },
            self.feed.unwrap_or(0.0),
            self.s
        )
    }

    fn pen_down(&self, cfg: &SimConfig) -> bool {
        match cfg.pen {
            PenModel::Spindle { down_s, up_s } => {
                self.spindle_on
                    && match up_s {
                        Some(up) => (self.s - down_s).abs() < (self.s - up).abs(),
                        None => self.s > 0.0,
                    }
            }
            PenModel::ZBelow(_) => true,
            PenModel::Servo { down, up } => self
                .servo
                .is_some_and(|a| (a - down).abs() < (a - up).abs()),
        }
    }
}

/// Modal groups of the G codes we accept (code × 10).
fn g_group(code10: u32) -> Option<u8> {
    Some(match code10 {
        0 | 10 | 20 | 30 | 800 => 1,
        40 | 100 | 280 | 920 | 921 | 530 => 0,
        170 | 180 | 190 => 2,
        900 | 910 => 3,
        940 => 5,
        200 | 210 => 6,
        400 => 7,
        490 => 8,
        540 => 12,
        _ => return None,
    })
}

fn m_group(code10: u32, dialect: Dialect) -> Option<u8> {
    Some(match code10 {
        0 | 10 | 20 | 300 => 4,
        30 | 40 | 50 => 7,
        70 | 80 | 90 => 8,
        2800 | 4000 | 1140 | 170 | 180 | 840 if dialect == Dialect::Marlin => 9,
        _ => return None,
    })
}

fn check_words(line: &Line, dialect: Dialect) -> Result<(), u8> {
    let mut g_seen = [false; 13];
    let mut m_seen = [false; 10];
    let mut other: Vec<char> = Vec::new();
    for w in &line.words {
        match w.letter {
            'G' => {
                let c = w.code10().ok_or(20u8)?;
                let g = g_group(c).ok_or(20u8)? as usize;
                if g != 0 && g_seen[g] {
                    return Err(21);
                }
                g_seen[g] = true;
            }
            'M' => {
                let c = w.code10().ok_or(20u8)?;
                let g = m_group(c, dialect).ok_or(20u8)? as usize;
                if g_seen.len() > g && m_seen[g] {
                    return Err(21);
                }
                m_seen[g] = true;
            }
            'X' | 'Y' | 'Z' | 'F' | 'S' | 'P' | 'L' | 'I' | 'J' | 'K' | 'R' | 'N' | 'T' => {
                if other.contains(&w.letter) {
                    return Err(25);
                }
                other.push(w.letter);
            }
            _ => return Err(20),
        }
    }
    Ok(())
}

fn outside(cfg: &SimConfig, p: [f64; 3]) -> bool {
    cfg.soft_limits
        && (0..3).any(|i| p[i] < cfg.travel_min[i] - 1e-6 || p[i] > cfg.travel_max[i] + 1e-6)
}

/// Interpret one normalised G-code line into operations (or a GRBL error number).
///
/// Steps, in GRBL's order of execution: the modal G words (units, distance, motion, and
/// the one non-modal command), the feed, the pen (spindle, servo, program end), the
/// target of the axis words, the non-modal command if any (dwell, offsets), then the
/// motion itself within the soft limits.
pub(crate) fn gcode_line(
    m: &mut Modal,
    cfg: &SimConfig,
    text: &str,
    current: [f64; 3],
) -> Result<Vec<Op>, u8> {
    let line = parse_line(text).map_err(|e| e.grbl_code())?;
    check_words(&line, cfg.dialect)?;
    let mut ops = Vec::new();
    let (nonmodal, machine_coords) = set_modes(m, &line);
    set_feed(m, &line)?;
    pen_changes(m, cfg, &line, &mut ops)?;
    let axes: Vec<(usize, f64)> = ['X', 'Y', 'Z']
        .iter()
        .enumerate()
        .filter_map(|(i, &c)| line.get(c).map(|v| (i, v * unit(m))))
        .collect();
    let target = target_of(m, &axes, current, machine_coords);
    if let Some(code) = nonmodal {
        return nonmodal_command(m, cfg, &line, code, &axes, current, ops);
    }
    if axes.is_empty() {
        if matches!(m.motion, 2 | 3) && (line.get('I').is_some() || line.get('J').is_some()) {
            return Err(26);
        }
        return Ok(ops);
    }
    if outside(cfg, target) {
        ops.push(Op::SoftLimit);
        return Ok(ops);
    }
    motion(m, cfg, &line, current, target, &mut ops)?;
    m.position = target;
    Ok(ops)
}

/// Millimetres per program unit.
fn unit(m: &Modal) -> f64 {
    if m.metric { 1.0 } else { 25.4 }
}

/// The line's G words: units, distance mode and motion mode change `m`; the non-modal
/// command (G4, G10, G28, G92, G92.1, as code × 10) and G53 are returned.
fn set_modes(m: &mut Modal, line: &Line) -> (Option<u32>, bool) {
    let mut nonmodal = None;
    let mut machine_coords = false;
    for w in &line.words {
        if w.letter != 'G' {
            continue;
        }
        match w.code10().unwrap_or(0) {
            200 => m.metric = false,
            210 => m.metric = true,
            900 => m.absolute = true,
            910 => m.absolute = false,
            c @ (0 | 10 | 20 | 30 | 800) => m.motion = (c / 10) as u8,
            c @ (40 | 100 | 280 | 920 | 921) => nonmodal = Some(c),
            530 => machine_coords = true,
            _ => {}
        }
    }
    (nonmodal, machine_coords)
}

/// The line's `F` word, in mm/min (error 4 when not positive).
fn set_feed(m: &mut Modal, line: &Line) -> Result<(), u8> {
    if let Some(f) = line.get('F') {
        if f <= 0.0 {
            return Err(4);
        }
        m.feed = Some(f * unit(m));
    }
    Ok(())
}

/// The line's M words and `S`: spindle on/off (the servo pen), `M280` servo angle,
/// `M400`, program end, `M114`; a pen change synchronises with motion first.
fn pen_changes(m: &mut Modal, cfg: &SimConfig, line: &Line, ops: &mut Vec<Op>) -> Result<(), u8> {
    let was_down = m.pen_down(cfg);
    let mut spindle_changed = false;
    for w in &line.words {
        if w.letter == 'M' {
            spindle_changed |= m_word(m, line, w.code10().unwrap_or(0), ops)?;
        }
    }
    if let Some(s) = line.get('S')
        && !line.has('M', 2800)
    {
        if s < 0.0 {
            return Err(4);
        }
        spindle_changed |= (s - m.s).abs() > 1e-9 && m.spindle_on;
        m.s = s;
    }
    let now_down = m.pen_down(cfg);
    if spindle_changed || now_down != was_down {
        // GRBL synchronises spindle changes with motion (not in laser mode)
        if !matches!(ops.last(), Some(Op::Sync)) {
            ops.push(Op::Sync);
        }
        if !matches!(cfg.pen, PenModel::ZBelow(_)) {
            ops.push(Op::Pen(now_down));
        }
    }
    Ok(())
}

/// One M word (code × 10); true when it changes the spindle or servo.
fn m_word(m: &mut Modal, line: &Line, code10: u32, ops: &mut Vec<Op>) -> Result<bool, u8> {
    Ok(match code10 {
        30 | 40 => {
            let changed = !m.spindle_on;
            m.spindle_on = true;
            changed
        }
        50 => {
            let changed = m.spindle_on;
            m.spindle_on = false;
            changed
        }
        4000 => {
            ops.push(Op::Sync);
            false
        }
        2800 => {
            let a = line.get('S').ok_or(28u8)?;
            ops.push(Op::Sync);
            m.servo = Some(a);
            true
        }
        20 | 300 => {
            // program end: GRBL resets some modal state after the motion finishes
            ops.push(Op::Sync);
            m.spindle_on = false;
            m.absolute = true;
            m.motion = 1;
            true
        }
        1140 => {
            let p = m.position;
            let o = m.work_offset();
            ops.push(Op::Sync);
            ops.push(Op::Output(format!(
                "X:{:.2} Y:{:.2} Z:{:.2} E:0.00\r\n",
                p[0] - o[0],
                p[1] - o[1],
                p[2] - o[2]
            )));
            false
        }
        _ => false,
    })
}

/// Where the axis words take the tool, machine mm: machine coordinates (G53), absolute
/// in the work coordinates, or relative to `current`.
fn target_of(
    m: &Modal,
    axes: &[(usize, f64)],
    current: [f64; 3],
    machine_coords: bool,
) -> [f64; 3] {
    let offset = m.work_offset();
    let mut target = current;
    for &(i, v) in axes {
        target[i] = if machine_coords {
            v
        } else if m.absolute {
            v + offset[i]
        } else {
            current[i] + v
        };
    }
    target
}

/// A non-modal command (code × 10): G4 dwell, G10 L2/L20 and G92/G92.1 offsets; G28 is
/// not supported. Returns the line's operations.
fn nonmodal_command(
    m: &mut Modal,
    cfg: &SimConfig,
    line: &Line,
    code: u32,
    axes: &[(usize, f64)],
    current: [f64; 3],
    mut ops: Vec<Op>,
) -> Result<Vec<Op>, u8> {
    match code {
        40 => {
            let p = match cfg.dialect {
                Dialect::Grbl => line.get('P').ok_or(28u8)?,
                Dialect::Marlin => match (line.get('P'), line.get('S')) {
                    (Some(ms), _) => ms / 1000.0,
                    (None, Some(s)) => s,
                    (None, None) => 0.0,
                },
            };
            if p < 0.0 {
                return Err(4);
            }
            ops.push(Op::Sync);
            if p > 0.0 {
                ops.push(Op::Dwell(p));
            }
        }
        100 => {
            let l = line.get('L').ok_or(28u8)?;
            let p = line.get('P').unwrap_or(0.0);
            if (l - 20.0).abs() > 1e-9 && (l - 2.0).abs() > 1e-9 {
                return Err(20);
            }
            if p > 1.0 {
                return Err(29);
            }
            for &(i, v) in axes {
                m.wcs[i] = if (l - 20.0).abs() < 1e-9 {
                    current[i] - m.g92[i] - v
                } else {
                    v
                };
            }
        }
        920 => {
            if axes.is_empty() {
                return Err(26);
            }
            for &(i, v) in axes {
                m.g92[i] = current[i] - m.wcs[i] - v;
            }
        }
        921 => m.g92 = [0.0; 3],
        _ => return Err(20),
    }
    Ok(ops)
}

/// The motion of the line to `target` in the current motion mode: a rapid, a feed move,
/// or an arc split into straight moves (each within the soft limits).
fn motion(
    m: &Modal,
    cfg: &SimConfig,
    line: &Line,
    current: [f64; 3],
    target: [f64; 3],
    ops: &mut Vec<Op>,
) -> Result<(), u8> {
    let draw = m.pen_down(cfg);
    match m.motion {
        0 => ops.push(Op::Plan {
            target,
            feed: if cfg.dialect == Dialect::Marlin {
                m.feed
            } else {
                None
            },
            draw,
            jog: false,
        }),
        1 => {
            let feed = m.feed.ok_or(22u8)?;
            ops.push(Op::Plan {
                target,
                feed: Some(feed),
                draw,
                jog: false,
            });
        }
        2 | 3 => {
            let feed = m.feed.ok_or(22u8)?;
            let u = unit(m);
            let i = line.get('I').unwrap_or(0.0) * u;
            let j = line.get('J').unwrap_or(0.0) * u;
            if line.get('R').is_some() {
                return Err(20);
            }
            if line.get('I').is_none() && line.get('J').is_none() {
                return Err(35);
            }
            let pts = arc_points(current, target, [i, j], m.motion == 2, cfg.arc_tolerance)?;
            for p in pts {
                if outside(cfg, p) {
                    ops.push(Op::SoftLimit);
                    break;
                }
                ops.push(Op::Plan {
                    target: p,
                    feed: Some(feed),
                    draw,
                    jog: false,
                });
            }
        }
        _ => return Err(31),
    }
    Ok(())
}

/// Points along an arc in the XY plane from `start` to `end` around `start + offset`,
/// split as GRBL's `mc_arc` does (chord error within `tol`); the last point is `end`.
fn arc_points(
    start: [f64; 3],
    end: [f64; 3],
    offset: [f64; 2],
    clockwise: bool,
    tol: f64,
) -> Result<Vec<[f64; 3]>, u8> {
    let c = [start[0] + offset[0], start[1] + offset[1]];
    let r = (offset[0] * offset[0] + offset[1] * offset[1]).sqrt();
    let r_end = ((end[0] - c[0]).powi(2) + (end[1] - c[1]).powi(2)).sqrt();
    if r < 1e-9 || (r - r_end).abs() > 0.005 + 0.001 * r {
        return Err(33);
    }
    let a0 = (start[1] - c[1]).atan2(start[0] - c[0]);
    let a1 = (end[1] - c[1]).atan2(end[0] - c[0]);
    let mut sweep = a1 - a0;
    if clockwise {
        if sweep >= -1e-9 {
            sweep -= std::f64::consts::TAU;
        }
    } else if sweep <= 1e-9 {
        sweep += std::f64::consts::TAU;
    }
    let tol = tol.max(1e-6);
    let seg_len = (tol * (2.0 * r - tol)).max(1e-12).sqrt() * 2.0;
    let n = ((sweep.abs() * r) / seg_len).floor().max(1.0) as usize;
    let mut out = Vec::with_capacity(n);
    for k in 1..n {
        let a = a0 + sweep * (k as f64) / (n as f64);
        let f = k as f64 / n as f64;
        out.push([
            c[0] + r * a.cos(),
            c[1] + r * a.sin(),
            start[2] + (end[2] - start[2]) * f,
        ]);
    }
    out.push(end);
    Ok(out)
}

/// Interpret the body of a `$J=` jog command.
pub(crate) fn jog_line(m: &mut Modal, cfg: &SimConfig, body: &str) -> Result<Vec<Op>, u8> {
    let line = parse_line(body).map_err(|e| e.grbl_code())?;
    let mut metric = m.metric;
    let mut absolute = m.absolute;
    let mut machine = false;
    for w in &line.words {
        match (w.letter, w.code10()) {
            ('G', Some(200)) => metric = false,
            ('G', Some(210)) => metric = true,
            ('G', Some(900)) => absolute = true,
            ('G', Some(910)) => absolute = false,
            ('G', Some(530)) => machine = true,
            ('X' | 'Y' | 'Z' | 'F', _) => {}
            _ => return Err(16),
        }
    }
    let u = if metric { 1.0 } else { 25.4 };
    let feed = line.get('F').ok_or(22u8)? * u;
    let current = m.planned_end();
    let offset = m.work_offset();
    let mut target = current;
    let mut any = false;
    for (i, c) in ['X', 'Y', 'Z'].iter().enumerate() {
        if let Some(v) = line.get(*c) {
            any = true;
            let v = v * u;
            target[i] = if machine {
                v
            } else if absolute {
                v + offset[i]
            } else {
                current[i] + v
            };
        }
    }
    if !any {
        return Err(26);
    }
    if outside(cfg, target) {
        return Err(15);
    }
    m.position = target;
    Ok(vec![Op::Plan {
        target,
        feed: Some(feed),
        draw: m.pen_down(cfg),
        jog: true,
    }])
}

/// The state after one program line, as the host tracks it for resuming.
#[derive(Clone, Debug, PartialEq)]
pub struct Tracked {
    /// Modal state after the line.
    pub modal: Modal,
    /// Pen down after the line.
    pub pen_down: bool,
    /// Work position after the line, mm.
    pub work: [f64; 3],
}

/// Interpret a program host-side (no limits, machine starting at 0) and return the state
/// after each line; lines the controller would reject leave the state unchanged.
pub fn track(lines: &[String], pen: PenModel, dialect: Dialect) -> Vec<Tracked> {
    let cfg = SimConfig {
        dialect,
        pen,
        soft_limits: false,
        ..SimConfig::default()
    };
    let mut m = Modal::default();
    let mut pen_down = false;
    let mut out = Vec::with_capacity(lines.len());
    for text in lines {
        let pos = m.position();
        let mut next = m.clone();
        if let Ok(ops) = gcode_line(&mut next, &cfg, text, pos) {
            m = next;
            for op in &ops {
                if let Op::Pen(d) = op {
                    pen_down = *d;
                }
            }
        }
        let p = m.position();
        let o = m.work_offset();
        if let PenModel::ZBelow(z) = pen {
            pen_down = p[2] <= z + 1e-9;
        }
        out.push(Tracked {
            modal: m.clone(),
            pen_down,
            work: [p[0] - o[0], p[1] - o[1], p[2] - o[2]],
        });
    }
    out
}
