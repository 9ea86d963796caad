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

use super::arc::{self, Piece};
use crate::error::{Error, Result};
use crate::geom::polyline::{dedup, simplify};
use crate::geom::{Point, Rect};
use crate::ink::Ink;
use crate::machine::{Dialect, MAX_LINE, Machine};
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

    /// An integer count of grid steps as a decimal number.
    fn int(&self, v: i64, out: &mut String) {
        if v < 0 {
            out.push('-');
        }
        let a = v.unsigned_abs();
        let unit = 10u64.pow(self.decimals);
        let _ = write!(out, "{}", a / unit);
        let frac = a % unit;
        if frac != 0 {
            let s = format!("{frac:0width$}", width = self.decimals as usize);
            out.push('.');
            out.push_str(s.trim_end_matches('0'));
        }
    }

    fn num(&self, v: f64, out: &mut String) {
        self.int((v * self.scale).round() as i64, out);
    }
}

/// The emitter's running state: position, feed, output.
struct Writer<'a> {
    machine: &'a Machine,
    fmt: Fmt,
    lines: Vec<String>,
    /// Position after the last move; `None` before the first (unknown).
    pos: Option<Grid>,
    /// The modal feed the controller holds, if known.
    feed: Option<f64>,
    pen_down: bool,
    stats: Stats,
}

impl Writer<'_> {
    fn push(&mut self, line: String) -> Result<()> {
        if line.len() > MAX_LINE {
            return Err(Error::Invalid(format!(
                "G-code line longer than {MAX_LINE} characters: {line}"
            )));
        }
        if let Some(f) = feed_word(&line) {
            self.feed = Some(f);
        }
        self.lines.push(line);
        Ok(())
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

    /// Pen-up travel to `p` (nothing when already there).
    fn travel(&mut self, p: Point) -> Result<()> {
        let g = self.fmt.grid(p);
        if self.pos == Some(g) {
            return Ok(());
        }
        self.lift()?;
        let mut l = String::from("G0");
        self.xy(g, &mut l);
        if self.machine.dialect == Dialect::Marlin {
            self.feed_word(self.machine.motion.travel_feed, &mut l);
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
        let g = self.fmt.grid(p);
        let Some(from) = self.pos else {
            return Err(Error::Invalid("drawing move before any travel".into()));
        };
        if from == g {
            return Ok(());
        }
        let mut l = String::from("G1");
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
    /// when rounding the end and centre would make the arc's radii disagree.
    fn arc_to(&mut self, a: &arc::Arc, fallback: &[Point], tol: f64) -> Result<()> {
        let Some(from) = self.pos else {
            return Err(Error::Invalid("drawing move before any travel".into()));
        };
        let g = self.fmt.grid(a.end);
        let start = self.fmt.point(from);
        let end = self.fmt.point(g);
        let ij = self.fmt.grid(a.center - start);
        let center = start + self.fmt.point(ij);
        let (r0, r1) = (start.dist(center), end.dist(center));
        // GRBL rejects arcs whose end radius differs by more than 0.005 mm (and 0.1 %).
        if from == g || (r0 - r1).abs() > 0.002 || r0 < 10.0 * self.machine.rounding_error() {
            for &p in &simplify(fallback, tol)[1..] {
                self.line_to(p)?;
            }
            return Ok(());
        }
        let mut l = String::from(if a.ccw { "G3" } else { "G2" });
        self.xy(g, &mut l);
        l.push_str(" I");
        self.fmt.int(ij.x, &mut l);
        l.push_str(" J");
        self.fmt.int(ij.y, &mut l);
        self.feed_word(self.machine.motion.draw_feed, &mut l);
        let rounded = arc::Arc { center, end, ..*a };
        self.stats.draw_mm += rounded.length();
        for q in rounded.sample(start, 16) {
            self.stats.bounds.include(q);
        }
        self.stats.segments += 1;
        self.stats.arcs += 1;
        self.pos = Some(g);
        self.push(l)
    }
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

/// Check the ink against the work area and map it to machine coordinates: one point list
/// per stroke (empty strokes dropped, exact repeats removed).
fn to_machine(ink: &Ink, machine: &Machine, offset: Point) -> Result<Vec<Vec<Point>>> {
    let map = machine.page_to_machine(offset);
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
        let pts: Vec<Point> = s.points.iter().map(|&p| map.apply(p)).collect();
        out.push(dedup(&pts, 0.0));
    }
    Ok(out)
}

/// Join strokes into pen-down paths: a stroke starting within `tol` of the current path's
/// end continues it.
fn paths(strokes: Vec<Vec<Point>>, tol: f64, merge: bool) -> Vec<Vec<Point>> {
    let mut out: Vec<Vec<Point>> = Vec::new();
    for s in strokes {
        match out.last_mut() {
            Some(path)
                if merge
                    && path
                        .last()
                        .zip(s.first())
                        .is_some_and(|(a, b)| a.dist(*b) <= tol) =>
            {
                let skip = usize::from(path.last() == s.first());
                path.extend_from_slice(&s[skip..]);
            }
            _ => out.push(s),
        }
    }
    out
}

/// Emit the G-code program that draws `ink` (page coordinates) on `machine`.
pub fn emit(ink: &Ink, machine: &Machine, opts: &EmitOptions) -> Result<Program> {
    machine
        .validate()
        .map_err(|(k, m)| Error::Invalid(format!("machine {}: {k}: {m}", machine.name)))?;
    let tol = opts.tolerance.unwrap_or(machine.tolerance);
    let slack = machine.rounding_error();
    if !(tol.is_finite() && tol > slack) {
        return Err(Error::Invalid(format!(
            "tolerance {tol} mm: must be a number larger than the coordinate rounding ({slack:.4} mm)"
        )));
    }
    if !(0.0..1.0).contains(&opts.smooth) {
        return Err(Error::Invalid(format!(
            "smoothing share {} must be at least 0 and below 1",
            opts.smooth
        )));
    }
    if !opts.offset.is_finite() {
        return Err(Error::Invalid("offset must be finite".into()));
    }
    let strokes = to_machine(ink, machine, opts.offset)?;
    // Simplification may use what the rounding of coordinates leaves of the tolerance.
    let inner = tol - slack;
    let paths = paths(strokes, inner, opts.merge);

    let mut w = Writer {
        machine,
        fmt: Fmt::new(machine.precision),
        lines: Vec::new(),
        pos: None,
        feed: None,
        pen_down: false,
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
    };
    w.push("G21".into())?;
    w.push("G90".into())?;
    if machine.dialect == Dialect::Grbl {
        w.push("G94".into())?;
    }
    if opts.arcs {
        w.push("G17".into())?;
    }
    for l in &machine.start {
        w.push(l.clone())?;
    }
    // The pen's state is unknown at the start: lift it once, uncounted.
    w.pen(false)?;
    w.stats.pen_lifts = 0;
    let mut header_feed = String::from("G1");
    w.feed_word(machine.motion.draw_feed, &mut header_feed);
    w.push(header_feed)?;

    // the tolerance left after rounding goes to smoothing (or fairing), and the rest to
    // simplification or arc fitting
    let (budget, inner) = if opts.fair {
        let simplify_tol = FAIR_SIMPLIFY.min(inner / 4.0);
        (inner - simplify_tol, simplify_tol)
    } else {
        (inner * opts.smooth, inner * (1.0 - opts.smooth))
    };
    let fair_opts = super::fair::FairOptions::default();
    for path in &paths {
        let smoothed;
        let path = if opts.fair {
            smoothed = super::fair::fair(path, budget, &fair_opts);
            &smoothed
        } else if budget > 0.0 {
            smoothed = super::smooth::smooth(path, budget, 40);
            &smoothed
        } else {
            path
        };
        w.travel(path[0])?;
        w.pen(true)?;
        w.stats.bounds.include(w.fmt.point(w.fmt.grid(path[0])));
        if opts.arcs {
            for piece in arc::fit(path, inner) {
                match piece {
                    Piece::Line(p) => w.line_to(p)?,
                    Piece::Arc(a) => w.arc_to(&a, &path[a.from..=a.to], inner)?,
                }
            }
        } else if opts.simplify {
            for &p in &simplify(path, inner)[1..] {
                w.line_to(p)?;
            }
        } else {
            for &p in &path[1..] {
                w.line_to(p)?;
            }
        }
        w.lift()?;
    }
    w.travel(machine.park_point())?;
    for l in &machine.end {
        w.push(l.clone())?;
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
