//! The G-code emitter: an [`Ink`] on a page plus a [`Machine`] profile gives a [`Program`].
//!
//! The program is: a header (`G21` millimetres, `G90` absolute, the pen lifted, the drawing
//! feed), then for each pen-down path a `G0` travel with the pen up, the pen-down command and
//! its dwell, the drawing moves (`G1`, or `G2`/`G3` arcs when asked, `F` only when the feed
//! changes), the pen-up command and its dwell; and a footer that parks the pen. Strokes keep
//! their writing order (it shows in the ink), but a stroke that starts within tolerance of
//! where the previous one ended is drawn without lifting the pen. Each path is faired for
//! speed by default ([`super::fair`]: the smoothest curve within the tolerance, cusps kept,
//! as short moves with small turns), or optionally smoothed within a share of the tolerance
//! ([`super::smooth`]), then simplified within the rest of the tolerance, less the
//! rounding of the written coordinates, so that every input point lies within the
//! tolerance of the plotted path. Points outside the work area are an
//! error before any line is produced. The output is deterministic: the same ink, profile and
//! options give the same bytes.
//!
//! Machine safety is an invariant of the emitter, not a hope: faired and smoothed points
//! are clamped into the work area (which keeps them within their budget of the ink, since
//! the ink lies inside), an arc that would bulge out is written as lines, every written
//! coordinate is checked on the grid, the profile's `start`/`end` lines are checked before
//! they are written (no moves out of the area, no unit or mode changes, no pen-down), the
//! pen is lifted before anything else and after the last stroke, travel lifts the pen
//! first, the tolerance is bounded by the profile ([`Machine::check_tolerance`]) and
//! strokes are joined with the pen down only across a gap of at most
//! [`crate::machine::MAX_JOIN_GAP`].

use super::arc::{self, Piece};
use crate::error::{Error, Result};
use crate::geom::polyline::dedup;
use crate::geom::{Point, Rect};
use crate::ink::Ink;
use crate::machine::{Dialect, MAX_JOIN_GAP, MAX_LINE, Machine};
use std::fmt::Write;
use std::path::Path;

/// How to emit.
#[derive(Clone, Debug, PartialEq)]
pub struct EmitOptions {
    /// Where the page's top-left corner lies on the bed, mm, in bed coordinates (page
    /// orientation, origin at the work area's top-left).
    pub offset: Point,
    /// Allowed deviation from the ink, mm; the profile's `tolerance` when `None`.
    pub tolerance: Option<f64>,
    /// Simplify paths (drop points the tolerance allows). Off writes every input point.
    pub simplify: bool,
    /// Fit circular arcs (`G2`/`G3`) where runs of points allow.
    pub arcs: bool,
    /// Draw a stroke that starts within tolerance of the previous one's end without a lift.
    pub merge: bool,
    /// Share of the tolerance (0 to 1) spent on smoothing each path before simplification
    /// or arc fitting: smoother paths have gentler junctions, which GRBL's planner takes
    /// faster. 0 turns smoothing off. Used only without [`EmitOptions::fair`].
    pub smooth: f64,
    /// Fair each path for speed ([`super::fair`]): the smoothest curve within the
    /// tolerance (less a small simplification tolerance, [`FAIR_SIMPLIFY`]), its real
    /// cusps kept, written as short moves with small turns that GRBL plans at nearly the
    /// full feed. On by default: on a page of tablet handwriting it plots about a quarter
    /// faster than simplification alone (examples/bench_vpype.rs).
    pub fair: bool,
}

/// Simplification tolerance (mm) after fairing: small, so that curves become many short
/// moves with small turns (a few times GRBL's arc tolerance of 0.002 mm); the rest of the
/// tolerance goes to fairing.
pub const FAIR_SIMPLIFY: f64 = 0.003;

impl Default for EmitOptions {
    fn default() -> Self {
        EmitOptions {
            offset: Point::ZERO,
            tolerance: None,
            simplify: true,
            arcs: false,
            merge: true,
            smooth: 0.0,
            fair: true,
        }
    }
}

/// Figures of a program, for the user and for comparing emitter settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Stats {
    /// Length drawn with the pen down, mm.
    pub draw_mm: f64,
    /// Length travelled with the pen up (from the park point, back to it at the end), mm.
    pub travel_mm: f64,
    /// Number of pen lifts (= pen-down paths).
    pub pen_lifts: usize,
    /// Number of drawing moves (`G1`, `G2`, `G3` with the pen down).
    pub segments: usize,
    /// How many of those are arcs.
    pub arcs: usize,
    /// Number of lines of the program.
    pub lines: usize,
    /// Size of the program text, bytes.
    pub bytes: usize,
    /// Bounds of the drawing in machine coordinates.
    pub bounds: Rect,
}

impl std::fmt::Display for Stats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} lines, {} bytes; {} drawing moves ({} arcs), {} pen lifts; drawn {:.1} mm, travel {:.1} mm",
            self.lines,
            self.bytes,
            self.segments,
            self.arcs,
            self.pen_lifts,
            self.draw_mm,
            self.travel_mm
        )?;
        if !self.bounds.is_empty() {
            write!(
                f,
                "; machine X {:.3}..{:.3}, Y {:.3}..{:.3}",
                self.bounds.min.x, self.bounds.max.x, self.bounds.min.y, self.bounds.max.y
            )?;
        }
        Ok(())
    }
}

/// An emitted G-code program: its lines (without newlines) and figures.
#[derive(Clone, Debug, PartialEq)]
pub struct Program {
    /// The lines, in order.
    pub lines: Vec<String>,
    /// Figures about them.
    pub stats: Stats,
}

impl std::fmt::Display for Program {
    /// The program text: every line followed by a newline.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for l in &self.lines {
            f.write_str(l)?;
            f.write_char('\n')?;
        }
        Ok(())
    }
}

impl Program {
    /// Write the program text to a file.
    pub fn write(&self, path: &Path) -> Result<()> {
        crate::error::write_file(path, self.to_string())
    }
}

/// Coordinates on the grid of the profile's precision: exact, so that equality tests and
/// formatting are deterministic.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Grid {
    x: i64,
    y: i64,
}

/// A move's line begun with its command word, with room for its coordinates and feed (so
/// that writing them does not grow it again).
fn move_line(word: &str) -> String {
    let mut l = String::with_capacity(48);
    l.push_str(word);
    l
}

/// Writes numbers with a fixed number of decimals, trailing zeros dropped.
#[derive(Clone, Copy, Debug)]
struct Fmt {
    decimals: u32,
    scale: f64,
}

impl Fmt {
    fn new(decimals: u8) -> Self {
        Fmt {
            decimals: u32::from(decimals),
            scale: 10f64.powi(i32::from(decimals)),
        }
    }

    fn grid(&self, p: Point) -> Grid {
        Grid {
            x: (p.x * self.scale).round() as i64,
            y: (p.y * self.scale).round() as i64,
        }
    }

    fn point(&self, g: Grid) -> Point {
        Point::new(g.x as f64 / self.scale, g.y as f64 / self.scale)
    }

    /// An integer count of grid steps as a decimal number, trailing zeros dropped.
    fn int(&self, v: i64, out: &mut String) {
        crate::decimal::push_fixed(out, v, self.decimals);
    }

    fn num(&self, v: f64, out: &mut String) {
        self.int((v * self.scale).round() as i64, out);
    }
}

/// The emitter's running state: position, feed, output. It is also the guard of the
/// machine's safety: every move it writes is checked against the work area (on the
/// coordinate grid), travel only happens with the pen up, and each path's index names the
/// stroke when something cannot be honoured.
struct Writer<'a> {
    machine: &'a Machine,
    fmt: Fmt,
    lines: Vec<String>,
    /// Position after the last move; `None` before the first (unknown).
    pos: Option<Grid>,
    /// The modal feed the controller holds, if known.
    feed: Option<f64>,
    pen_down: bool,
    /// The work area in machine coordinates and on the grid (the grid points inside it).
    area: Rect,
    area_min: Grid,
    area_max: Grid,
    /// The stroke (index in the ink) the current path starts with, for errors.
    stroke: Option<usize>,
    stats: Stats,
}

impl<'a> Writer<'a> {
    fn new(machine: &'a Machine) -> Self {
        let fmt = Fmt::new(machine.precision);
        let area = machine.work_area();
        // the grid points inside the area (a border off the grid moves inwards)
        let area_min = Grid {
            x: (area.min.x * fmt.scale - 1e-6).ceil() as i64,
            y: (area.min.y * fmt.scale - 1e-6).ceil() as i64,
        };
        let area_max = Grid {
            x: (area.max.x * fmt.scale + 1e-6).floor() as i64,
            y: (area.max.y * fmt.scale + 1e-6).floor() as i64,
        };
        Writer {
            machine,
            fmt,
            lines: Vec::new(),
            pos: None,
            feed: None,
            pen_down: false,
            area,
            area_min,
            area_max,
            stroke: None,
            stats: Stats {
                draw_mm: 0.0,
                travel_mm: 0.0,
                pen_lifts: 0,
                segments: 0,
                arcs: 0,
                lines: 0,
                bytes: 0,
                bounds: Rect::EMPTY,
            },
        }
    }

    fn push(&mut self, line: String) -> Result<()> {
        if line.len() > MAX_LINE {
            return Err(Error::Invalid(format!(
                "G-code line longer than {MAX_LINE} characters: {}",
                super::parse::excerpt(&line)
            )));
        }
        if let Some(f) = feed_word(&line) {
            self.feed = Some(f);
        }
        self.lines.push(line);
        Ok(())
    }

    /// What is being written, for errors: the stroke, or the profile's own lines.
    fn context(&self) -> String {
        match self.stroke {
            Some(i) => format!("stroke {i}"),
            None => format!("machine {}", self.machine.name),
        }
    }

    /// `p` on the coordinate grid, inside the work area: rounding may put a point on the
    /// border one step out, which is moved back in; anything further out is an error that
    /// names the stroke (the emitter never writes a move outside the area).
    fn grid(&self, p: Point) -> Result<Grid> {
        let g = self.fmt.grid(p);
        let c = Grid {
            x: g.x.clamp(self.area_min.x, self.area_max.x),
            y: g.y.clamp(self.area_min.y, self.area_max.y),
        };
        if (g.x - c.x).abs() > 1 || (g.y - c.y).abs() > 1 || !p.is_finite() {
            return Err(Error::Invalid(format!(
                "{}: a move to machine ({:.4}, {:.4}) would leave the work area of {} \
                 (X {:.3}..{:.3}, Y {:.3}..{:.3})",
                self.context(),
                p.x,
                p.y,
                self.machine.name,
                self.area.min.x,
                self.area.max.x,
                self.area.min.y,
                self.area.max.y
            )));
        }
        Ok(c)
    }

    fn dwell(&mut self, seconds: f64) -> Result<()> {
        if seconds <= 0.0 {
            return Ok(());
        }
        let mut l = String::from("G4 P");
        match self.machine.dialect {
            Dialect::Grbl => Fmt::new(3).num(seconds, &mut l),
            Dialect::Marlin => Fmt::new(0).num(seconds * 1000.0, &mut l),
        }
        self.push(l)
    }

    fn pen(&mut self, down: bool) -> Result<()> {
        let pen = &self.machine.pen;
        let (cmds, dwell) = if down {
            (pen.down.clone(), pen.down_dwell)
        } else {
            (pen.up.clone(), pen.up_dwell)
        };
        for c in cmds {
            self.push(c)?;
        }
        self.dwell(dwell)?;
        self.pen_down = down;
        if !down {
            self.stats.pen_lifts += 1;
        }
        Ok(())
    }

    fn lift(&mut self) -> Result<()> {
        if self.pen_down {
            self.pen(false)?;
        }
        Ok(())
    }

    /// `" F<feed>"` when the controller's modal feed differs.
    fn feed_word(&self, feed: f64, out: &mut String) {
        if self.feed != Some(feed) {
            out.push_str(" F");
            self.fmt.num(feed, out);
        }
    }

    fn xy(&self, g: Grid, out: &mut String) {
        out.push_str(" X");
        self.fmt.int(g.x, out);
        out.push_str(" Y");
        self.fmt.int(g.y, out);
    }

    /// Pen-up travel to `p` (nothing when already there); the pen is lifted first.
    fn travel(&mut self, p: Point) -> Result<()> {
        let g = self.grid(p)?;
        if self.pos == Some(g) {
            return Ok(());
        }
        self.lift()?;
        let mut l = move_line("G0");
        self.xy(g, &mut l);
        if self.machine.dialect == Dialect::Marlin {
            self.feed_word(self.machine.bounded_travel_feed(), &mut l);
        }
        let from = self
            .pos
            .map_or(self.machine.park_point(), |q| self.fmt.point(q));
        self.stats.travel_mm += from.dist(self.fmt.point(g));
        self.pos = Some(g);
        self.push(l)
    }

    /// A straight drawing move (nothing when it would not move).
    fn line_to(&mut self, p: Point) -> Result<()> {
        let g = self.grid(p)?;
        let Some(from) = self.pos else {
            return Err(Error::Invalid("drawing move before any travel".into()));
        };
        if from == g {
            return Ok(());
        }
        let mut l = move_line("G1");
        self.xy(g, &mut l);
        self.feed_word(self.machine.motion.draw_feed, &mut l);
        let (a, b) = (self.fmt.point(from), self.fmt.point(g));
        self.stats.draw_mm += a.dist(b);
        self.stats.bounds.include(b);
        self.stats.segments += 1;
        self.pos = Some(g);
        self.push(l)
    }

    /// An arc move; falls back to `fallback` (straight moves through the arc's input points)
    /// when rounding the end and centre would make the arc's radii disagree, or when the
    /// arc would bulge out of the work area.
    fn arc_to(&mut self, a: &arc::Arc, fallback: &[Point], tol: f64) -> Result<()> {
        let Some(from) = self.pos else {
            return Err(Error::Invalid("drawing move before any travel".into()));
        };
        let g = self.grid(a.end)?;
        let start = self.fmt.point(from);
        let end = self.fmt.point(g);
        let ij = self.fmt.grid(a.center - start);
        let center = start + self.fmt.point(ij);
        let (r0, r1) = (start.dist(center), end.dist(center));
        let rounded = arc::Arc { center, end, ..*a };
        // GRBL rejects arcs whose end radius differs by more than 0.005 mm (and 0.1 %).
        if from == g
            || (r0 - r1).abs() > 0.002
            || r0 < 10.0 * self.machine.rounding_error()
            || !rect_within(&arc_bounds(&rounded, start), &self.area)
        {
            for &p in &arc::simplify_chunked(fallback, tol)[1..] {
                self.line_to(p)?;
            }
            return Ok(());
        }
        let mut l = move_line(if a.ccw { "G3" } else { "G2" });
        self.xy(g, &mut l);
        l.push_str(" I");
        self.fmt.int(ij.x, &mut l);
        l.push_str(" J");
        self.fmt.int(ij.y, &mut l);
        self.feed_word(self.machine.motion.draw_feed, &mut l);
        self.stats.draw_mm += rounded.length();
        self.stats.bounds = self.stats.bounds.union(&arc_bounds(&rounded, start));
        self.stats.segments += 1;
        self.stats.arcs += 1;
        self.pos = Some(g);
        self.push(l)
    }

    /// One of the profile's own `start`/`end` lines, checked first ([`check_profile_line`]);
    /// a move it makes becomes the known position.
    fn profile_line(&mut self, key: &str, line: &str) -> Result<()> {
        if let Some(p) = check_profile_line(self.machine, key, line)? {
            self.pos = Some(self.grid(p)?);
        }
        self.push(line.to_string())
    }
}

/// True when `inner` lies inside `outer` (borders included).
fn rect_within(inner: &Rect, outer: &Rect) -> bool {
    inner.min.x >= outer.min.x
        && inner.min.y >= outer.min.y
        && inner.max.x <= outer.max.x
        && inner.max.y <= outer.max.y
}

/// The rectangle an arc sweeps from `start` (both ends, and the extremes of the circle at
/// the axis directions it passes, at the larger of its two radii).
fn arc_bounds(a: &arc::Arc, start: Point) -> Rect {
    let mut r = Rect::EMPTY;
    r.include(start);
    r.include(a.end);
    let radius = start.dist(a.center).max(a.radius());
    let a0 = (start - a.center).angle();
    let (lo, hi) = if a.sweep >= 0.0 {
        (a0, a0 + a.sweep)
    } else {
        (a0 + a.sweep, a0)
    };
    let quarter = std::f64::consts::FRAC_PI_2;
    let mut k = (lo / quarter).ceil();
    while k * quarter <= hi {
        let t = k * quarter;
        r.include(a.center + Point::new(t.cos(), t.sin()) * radius);
        k += 1.0;
    }
    r
}

/// Check one of the profile's `start` or `end` lines (named by `key` in errors) before it is
/// written: it must parse, keep millimetres and absolute coordinates (no `G20`, `G91`,
/// `G92`, `G53`, `G28`, `G30`, no jog), not put the pen down (the emitter lifts it before
/// the start lines and after the drawing), and any X/Y it moves to must lie in the work
/// area. Returns the machine point it moves to, if it moves.
fn check_profile_line(machine: &Machine, key: &str, line: &str) -> Result<Option<Point>> {
    let bad = |why: &str| {
        Error::Invalid(format!(
            "machine {}: {key} line \"{}\" {why}",
            machine.name,
            super::parse::excerpt(line)
        ))
    };
    let parsed = super::parse::parse_line(line).map_err(|e| bad(&e.to_string()))?;
    if let Some(sys) = &parsed.system {
        if sys.starts_with("$J") {
            return Err(bad("jogs the machine, which the emitter cannot check"));
        }
        return Ok(None);
    }
    let norm = |l: &str| super::parse::normalize(l).unwrap_or_default();
    if machine.pen.down.iter().any(|d| norm(d) == norm(line)) {
        return Err(bad("puts the pen down outside a stroke"));
    }
    for (code, why) in [
        (200, "switches to inches"),
        (910, "switches to relative coordinates"),
        (920, "redefines the coordinates"),
        (530, "moves in raw machine coordinates"),
        (280, "moves to a stored position"),
        (300, "moves to a stored position"),
    ] {
        if parsed.has('G', code) {
            return Err(bad(&format!(
                "{why}, which the emitter cannot check against the work area"
            )));
        }
    }
    let (x, y) = (parsed.get('X'), parsed.get('Y'));
    if x.is_none() && y.is_none() {
        return Ok(None);
    }
    let (Some(x), Some(y)) = (x, y) else {
        return Err(bad(
            "moves only one of X and Y; give both so the move can be checked",
        ));
    };
    let p = Point::new(x, y);
    if !machine.work_area().contains(p, 0.0) {
        return Err(bad("moves outside the work area"));
    }
    Ok(Some(p))
}

/// The value of an `F` word in a line, if it has one (pen commands may set the feed).
fn feed_word(line: &str) -> Option<f64> {
    let code = line.split([';', '(']).next().unwrap_or("");
    let i = code.find(['F', 'f'])?;
    let rest = &code[i + 1..];
    let end = rest
        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == '+'))
        .unwrap_or(rest.len());
    rest[..end].parse().ok()
}

/// A stroke in machine coordinates with its index in the ink (for errors).
struct MachineStroke {
    index: usize,
    points: Vec<Point>,
}

/// Check the ink against the work area and map it to machine coordinates: one point list
/// per stroke (empty strokes dropped, exact repeats removed). A point outside the work area
/// is an error naming the stroke and the point.
fn to_machine(ink: &Ink, machine: &Machine, offset: Point) -> Result<Vec<MachineStroke>> {
    let map = machine.page_to_machine(offset);
    let area = machine.work_area();
    let mut out = Vec::with_capacity(ink.strokes.len());
    for (si, s) in ink.strokes.iter().enumerate() {
        for (pi, p) in s.points.iter().enumerate() {
            if !p.is_finite() {
                return Err(Error::Invalid(format!(
                    "stroke {si}, point {pi}: coordinates ({}, {}) are not finite numbers",
                    p.x, p.y
                )));
            }
            let bed = *p + offset;
            // A micrometre of slack for points computed right onto the border.
            let eps = 1e-6;
            let inside = bed.x >= -eps
                && bed.y >= -eps
                && bed.x <= machine.area.width + eps
                && bed.y <= machine.area.height + eps;
            if !inside {
                return Err(Error::Invalid(format!(
                    "stroke {si}, point {pi} at ({:.3}, {:.3}) mm on the page is outside the work area \
                     of {} ({} x {} mm) with the page's top-left at ({}, {}) on the bed",
                    p.x,
                    p.y,
                    machine.name,
                    machine.area.width,
                    machine.area.height,
                    offset.x,
                    offset.y
                )));
            }
        }
        if s.points.is_empty() {
            continue;
        }
        let pts: Vec<Point> = s
            .points
            .iter()
            .map(|&p| clamp_into(&area, map.apply(p)))
            .collect();
        out.push(MachineStroke {
            index: si,
            points: dedup(&pts, 0.0),
        });
    }
    Ok(out)
}

/// `p` moved onto the nearest point of `area` when it lies outside. Projecting onto a
/// rectangle brings a point closer to every point of it, so a faired or smoothed point
/// clamped this way stays within its budget of the ink (which lies inside).
fn clamp_into(area: &Rect, p: Point) -> Point {
    Point::new(
        p.x.clamp(area.min.x, area.max.x),
        p.y.clamp(area.min.y, area.max.y),
    )
}

/// A pen-down path: the strokes drawn in one go, named by the first one's index.
struct PenPath {
    stroke: usize,
    points: Vec<Point>,
}

/// Join strokes into pen-down paths: a stroke starting within `gap` of the current path's
/// end continues it.
fn paths(strokes: Vec<MachineStroke>, gap: f64, merge: bool) -> Vec<PenPath> {
    let mut out: Vec<PenPath> = Vec::new();
    for s in strokes {
        match out.last_mut() {
            Some(path)
                if merge
                    && path
                        .points
                        .last()
                        .zip(s.points.first())
                        .is_some_and(|(a, b)| a.dist(*b) <= gap) =>
            {
                let skip = usize::from(path.points.last() == s.points.first());
                path.points.extend_from_slice(&s.points[skip..]);
            }
            _ => out.push(PenPath {
                stroke: s.index,
                points: s.points,
            }),
        }
    }
    out
}

/// The checked tolerance to emit with: the option, else the profile's, within what the
/// profile allows ([`Machine::check_tolerance`]); the smoothing share and the offset
/// checked too.
fn checked_tolerance(machine: &Machine, opts: &EmitOptions) -> Result<f64> {
    machine
        .validate()
        .map_err(|(k, m)| Error::Invalid(format!("machine {}: {k}: {m}", machine.name)))?;
    let tol = opts.tolerance.unwrap_or(machine.tolerance);
    machine
        .check_tolerance(tol)
        .map_err(|m| Error::Invalid(format!("tolerance: {m}")))?;
    if !(0.0..1.0).contains(&opts.smooth) {
        return Err(Error::Invalid(format!(
            "smoothing share {} must be at least 0 and below 1",
            opts.smooth
        )));
    }
    if !opts.offset.is_finite() {
        return Err(Error::Invalid("offset must be finite".into()));
    }
    Ok(tol)
}

/// The header: millimetres, absolute coordinates (feed per minute on GRBL, the XY plane
/// for arcs), the pen lifted (its state is unknown at the start; the lift is not counted),
/// the profile's checked start lines, and the drawing feed.
fn write_header(w: &mut Writer, opts: &EmitOptions) -> Result<()> {
    w.push("G21".into())?;
    w.push("G90".into())?;
    if w.machine.dialect == Dialect::Grbl {
        w.push("G94".into())?;
    }
    if opts.arcs {
        w.push("G17".into())?;
    }
    w.pen(false)?;
    w.stats.pen_lifts = 0;
    for l in &w.machine.start {
        w.profile_line("start", l)?;
    }
    let mut header_feed = String::from("G1");
    w.feed_word(w.machine.motion.draw_feed, &mut header_feed);
    if header_feed.len() > 2 {
        w.push(header_feed)?;
    }
    Ok(())
}

/// How the tolerance left after rounding is shared: `(budget, inner)`, the budget going to
/// fairing (or smoothing) and the rest to simplification or arc fitting.
fn shares(inner: f64, opts: &EmitOptions) -> (f64, f64) {
    if opts.fair {
        let simplify_tol = FAIR_SIMPLIFY.min(inner / 4.0);
        (inner - simplify_tol, simplify_tol)
    } else {
        (inner * opts.smooth, inner * (1.0 - opts.smooth))
    }
}

/// One pen-down path: faired (or smoothed) and kept inside the work area, a pen-up travel
/// to its start, the pen down, its moves (arcs, simplified or every point), the pen up.
fn write_path(w: &mut Writer, path: &PenPath, opts: &EmitOptions, tols: (f64, f64)) -> Result<()> {
    let (budget, inner) = tols;
    w.stroke = Some(path.stroke);
    if opts.fair && opts.simplify && !opts.arcs {
        return write_faired_simplified(w, path, tols);
    }
    let area = w.area;
    let shaped = if opts.fair {
        super::fair::fair(&path.points, budget, &super::fair::FairOptions::default())
    } else if budget > 0.0 {
        super::smooth::smooth(&path.points, budget, 40)
    } else {
        path.points.clone()
    };
    let pts: Vec<Point> = shaped.into_iter().map(|p| clamp_into(&area, p)).collect();
    w.travel(pts[0])?;
    w.pen(true)?;
    let first = w.grid(pts[0])?;
    w.stats.bounds.include(w.fmt.point(first));
    if opts.arcs {
        for piece in arc::fit(&pts, inner) {
            match piece {
                Piece::Line(p) => w.line_to(p)?,
                Piece::Arc(a) => w.arc_to(&a, &pts[a.from..=a.to], inner)?,
            }
        }
    } else if opts.simplify {
        for &p in &arc::simplify_chunked(&pts, inner)[1..] {
            w.line_to(p)?;
        }
    } else {
        for &p in &pts[1..] {
            w.line_to(p)?;
        }
    }
    w.lift()
}

/// The default way of [`write_path`]: faired piece by piece ([`super::fair::fair_pieces`]),
/// each piece kept in the work area and simplified as it comes, so that a long path never
/// exists densely sampled as a whole.
fn write_faired_simplified(w: &mut Writer, path: &PenPath, tols: (f64, f64)) -> Result<()> {
    let (budget, inner) = tols;
    let area = w.area;
    let fair_opts = super::fair::FairOptions::default();
    let mut started = false;
    for piece in super::fair::fair_pieces(&path.points, budget, &fair_opts) {
        let pts: Vec<Point> = piece.into_iter().map(|p| clamp_into(&area, p)).collect();
        if !started {
            w.travel(pts[0])?;
            w.pen(true)?;
            let first = w.grid(pts[0])?;
            w.stats.bounds.include(w.fmt.point(first));
            started = true;
        } else {
            // the straight run from the previous piece's end (or nothing: a shared point)
            w.line_to(pts[0])?;
        }
        for &p in &arc::simplify_chunked(&pts, inner)[1..] {
            w.line_to(p)?;
        }
    }
    w.lift()
}

/// Emit the G-code program that draws `ink` (page coordinates) on `machine`.
///
/// Whatever the ink and options, the program starts by lifting the pen, travels only with
/// the pen up, keeps every move (arcs and the profile's own lines included) inside the
/// work area, and ends with the pen up; what cannot be honoured is an error naming the
/// stroke or the option.
pub fn emit(ink: &Ink, machine: &Machine, opts: &EmitOptions) -> Result<Program> {
    let tol = checked_tolerance(machine, opts)?;
    let strokes = to_machine(ink, machine, opts.offset)?;
    // Simplification may use what the rounding of coordinates leaves of the tolerance.
    let inner = tol - machine.rounding_error();
    let paths = paths(strokes, inner.min(MAX_JOIN_GAP), opts.merge);

    let mut w = Writer::new(machine);
    write_header(&mut w, opts)?;
    let tols = shares(inner, opts);
    for path in &paths {
        write_path(&mut w, path, opts, tols)?;
    }
    w.stroke = None;
    w.travel(machine.park_point())?;
    for l in &machine.end {
        w.profile_line("end", l)?;
    }
    let mut stats = w.stats;
    stats.lines = w.lines.len();
    stats.bytes = w.lines.iter().map(|l| l.len() + 1).sum();
    Ok(Program {
        lines: w.lines,
        stats,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ink::Stroke;

    fn grbl() -> Machine {
        Machine::builtin("grbl-servo").unwrap().unwrap()
    }

    #[test]
    fn numbers_are_exact_and_compact() {
        let f = Fmt::new(3);
        let mut s = String::new();
        for v in [1.0, -0.0004, 2.1235, -12.5, 0.001, 100.0] {
            f.num(v, &mut s);
            s.push(' ');
        }
        assert_eq!(s, "1 0 2.124 -12.5 0.001 100 ");
        let mut s = String::new();
        for v in [0.05, -0.02, 10.2, 1234567.089, -3.0] {
            f.num(v, &mut s);
            s.push(' ');
        }
        assert_eq!(s, "0.05 -0.02 10.2 1234567.089 -3 ");
        let mut t = String::new();
        Fmt::new(0).num(149.6, &mut t);
        assert_eq!(t, "150");
    }

    #[test]
    fn feed_words_are_found() {
        assert_eq!(feed_word("G1 Z0 F1000"), Some(1000.0));
        assert_eq!(feed_word("M3 S30"), None);
        assert_eq!(feed_word("G1 X1 ; F5"), None);
    }

    #[test]
    fn a_square_program() {
        let mut ink = Ink::new();
        ink.strokes.push(Stroke::new(vec![
            Point::new(10.0, 10.0),
            Point::new(20.0, 10.0),
            Point::new(20.0, 20.0),
            Point::new(10.0, 20.0),
            Point::new(10.0, 10.0),
        ]));
        // without fairing the corners are written as they are
        let exact = EmitOptions {
            fair: false,
            ..Default::default()
        };
        let p = emit(&ink, &grbl(), &exact).unwrap();
        let text = p.to_string();
        let h = 220.0;
        let expected = format!(
            "G21\nG90\nG94\nM5\nG4 P0.1\nG1 F3000\nG0 X10 Y{a}\nM3 S30\nG4 P0.15\n\
             G1 X20 Y{a}\nG1 X20 Y{b}\nG1 X10 Y{b}\nG1 X10 Y{a}\nM5\nG4 P0.1\nG0 X0 Y0\n",
            a = h - 10.0,
            b = h - 20.0
        );
        assert_eq!(text, expected);
        assert_eq!(p.stats.segments, 4);
        assert_eq!(p.stats.pen_lifts, 1);
        assert!((p.stats.draw_mm - 40.0).abs() < 1e-9);
        let back = (10f64.powi(2) + 210f64.powi(2)).sqrt();
        assert!((p.stats.travel_mm - 2.0 * back).abs() < 1e-9);
        assert_eq!(p.stats.bounds.min, Point::new(10.0, 200.0));
    }

    #[test]
    fn fairing_rounds_corners_within_tolerance() {
        let corners = [
            Point::new(10.0, 10.0),
            Point::new(20.0, 10.0),
            Point::new(20.0, 20.0),
            Point::new(10.0, 20.0),
            Point::new(10.0, 10.0),
        ];
        let mut ink = Ink::new();
        ink.strokes.push(Stroke::new(corners.to_vec()));
        let m = grbl();
        let p = emit(&ink, &m, &EmitOptions::default()).unwrap();
        assert_eq!(p.stats.pen_lifts, 1);
        // the 90° corners become short curves: more moves, none further than the
        // tolerance from the square, and the path still passes within it of each corner
        assert!(p.stats.segments > 4, "{p}");
        let to_page = |l: &str| -> Option<Point> {
            let w = |c: char| -> Option<f64> {
                l.split_whitespace()
                    .find_map(|t| t.strip_prefix(c))?
                    .parse()
                    .ok()
            };
            if l.starts_with("G1 X") || l.starts_with("G0 X") {
                Some(Point::new(w('X')?, 220.0 - w('Y')?))
            } else {
                None
            }
        };
        let mut drawn: Vec<Point> = p.lines.iter().filter_map(|l| to_page(l)).collect();
        drawn.pop(); // the park move
        for q in &drawn {
            let d = crate::geom::polyline::point_polyline_distance(*q, &corners);
            assert!(d <= m.tolerance, "{q:?} is {d} mm off");
        }
        for c in &corners[1..] {
            let d = crate::geom::polyline::point_polyline_distance(*c, &drawn);
            assert!(d <= m.tolerance, "corner {c:?} missed by {d} mm");
        }
    }

    #[test]
    fn touching_strokes_are_drawn_in_one_go() {
        let mut ink = Ink::new();
        ink.strokes.push(Stroke::new(vec![
            Point::new(1.0, 1.0),
            Point::new(5.0, 1.0),
        ]));
        ink.strokes.push(Stroke::new(vec![
            Point::new(5.01, 1.0),
            Point::new(5.0, 5.0),
        ]));
        ink.strokes.push(Stroke::new(vec![Point::new(9.0, 9.0)]));
        let p = emit(&ink, &grbl(), &EmitOptions::default()).unwrap();
        assert_eq!(p.stats.pen_lifts, 2, "{p}");
        let split = EmitOptions {
            merge: false,
            ..Default::default()
        };
        assert_eq!(emit(&ink, &grbl(), &split).unwrap().stats.pen_lifts, 3);
    }
}
