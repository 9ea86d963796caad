//! Path data (`d`): the commands `M L H V C S Q T A Z`, absolute and relative, read by
//! `svgtypes` and flattened here into polylines within a tolerance (svgtypes' own
//! simplifier turns arcs into cubics at a fixed tolerance in user units, too coarse for a
//! drawing that is scaled up, so arcs are flattened here against the caller's tolerance).

use crate::geom::Point;
use svgtypes::PathSegment;

/// Parse path data into subpaths of points (user units), curves flattened within `tol`.
/// Fails once the flattened points exceed `budget` (huge curves at a fine tolerance would
/// otherwise take gigabytes from a few kilobytes of text).
pub(super) fn parse_path(d: &str, tol: f64, budget: usize) -> Result<Vec<Vec<Point>>, String> {
    let mut pen = Pen::new(tol);
    for segment in svgtypes::PathParser::from(d) {
        pen.draw(segment.map_err(|e| e.to_string())?);
        if pen.points() > budget {
            return Err(format!(
                "flattens to more than {budget} points at this tolerance (raise the tolerance or simplify the drawing)"
            ));
        }
    }
    Ok(pen.finish())
}

/// The state of a walk over path data: the finished subpaths, the one being drawn, and
/// the current and start points in absolute user units.
struct Pen {
    tol: f64,
    out: Vec<Vec<Point>>,
    cur: Vec<Point>,
    /// Points in the finished subpaths.
    done: usize,
    pos: Point,
    start: Point,
    /// The control point S/T reflect: (the last control point, whether the last command
    /// was cubic (true) or quadratic (false)).
    last_ctrl: Option<(Point, bool)>,
}

impl Pen {
    fn new(tol: f64) -> Self {
        Pen {
            tol,
            out: Vec::new(),
            cur: Vec::new(),
            done: 0,
            pos: Point::ZERO,
            start: Point::ZERO,
            last_ctrl: None,
        }
    }

    /// Points flattened so far.
    fn points(&self) -> usize {
        self.done + self.cur.len()
    }

    /// The point (x, y), made absolute against the current point when relative.
    fn at(&self, abs: bool, x: f64, y: f64) -> Point {
        let p = Point::new(x, y);
        if abs { p } else { self.pos + p }
    }

    /// Start the current subpath at the current point if it is empty.
    fn begin(&mut self) {
        if self.cur.is_empty() {
            self.cur.push(self.pos);
        }
    }

    /// Finish the current subpath (if any) and keep it.
    fn flush(&mut self) {
        if !self.cur.is_empty() {
            self.done += self.cur.len();
            self.out.push(std::mem::take(&mut self.cur));
        }
    }

    /// Draw one segment.
    fn draw(&mut self, segment: PathSegment) {
        use PathSegment as S;
        let ctrl = match segment {
            S::MoveTo { abs, x, y } => {
                self.flush();
                self.pos = self.at(abs, x, y);
                self.start = self.pos;
                self.cur.push(self.pos);
                None
            }
            S::LineTo { abs, x, y } => self.line(self.at(abs, x, y)),
            S::HorizontalLineTo { abs, x } => {
                self.line(Point::new(if abs { x } else { self.pos.x + x }, self.pos.y))
            }
            S::VerticalLineTo { abs, y } => {
                self.line(Point::new(self.pos.x, if abs { y } else { self.pos.y + y }))
            }
            S::CurveTo {
                abs,
                x1,
                y1,
                x2,
                y2,
                x,
                y,
            } => {
                let c1 = self.at(abs, x1, y1);
                self.cubic(c1, self.at(abs, x2, y2), self.at(abs, x, y))
            }
            S::SmoothCurveTo { abs, x2, y2, x, y } => {
                let c1 = self.reflected(true);
                self.cubic(c1, self.at(abs, x2, y2), self.at(abs, x, y))
            }
            S::Quadratic { abs, x1, y1, x, y } => {
                self.quadratic(self.at(abs, x1, y1), self.at(abs, x, y))
            }
            S::SmoothQuadratic { abs, x, y } => {
                self.quadratic(self.reflected(false), self.at(abs, x, y))
            }
            S::EllipticalArc {
                abs,
                rx,
                ry,
                x_axis_rotation,
                large_arc,
                sweep,
                x,
                y,
            } => {
                self.begin();
                let end = self.at(abs, x, y);
                let arc = Arc {
                    rx,
                    ry,
                    rot_deg: x_axis_rotation,
                    large: large_arc,
                    sweep,
                };
                elliptic_arc(&mut self.cur, self.pos, &arc, end, self.tol);
                self.pos = end;
                None
            }
            S::ClosePath { .. } => {
                if !self.cur.is_empty() {
                    self.cur.push(self.start);
                }
                self.flush();
                self.pos = self.start;
                None
            }
        };
        self.last_ctrl = ctrl;
    }

    /// A straight line to `end`.
    fn line(&mut self, end: Point) -> Option<(Point, bool)> {
        self.begin();
        self.pos = end;
        self.cur.push(end);
        None
    }

    /// The first control point of a smooth curve: the last one of the same kind
    /// (`cubic` or quadratic) reflected about the current point, else the current point.
    fn reflected(&self, cubic: bool) -> Point {
        match self.last_ctrl {
            Some((q, was_cubic)) if was_cubic == cubic => self.pos * 2.0 - q,
            _ => self.pos,
        }
    }

    /// A cubic Bézier to `end`.
    fn cubic(&mut self, c1: Point, c2: Point, end: Point) -> Option<(Point, bool)> {
        self.begin();
        cubic(&mut self.cur, self.pos, c1, c2, end, self.tol, 0);
        self.pos = end;
        Some((c2, true))
    }

    /// A quadratic Bézier to `end`: the cubic with control points 2/3 of the way to `q`.
    fn quadratic(&mut self, q: Point, end: Point) -> Option<(Point, bool)> {
        self.begin();
        let pos = self.pos;
        let c1 = pos + (q - pos) * (2.0 / 3.0);
        let c2 = end + (q - end) * (2.0 / 3.0);
        cubic(&mut self.cur, pos, c1, c2, end, self.tol, 0);
        self.pos = end;
        Some((q, false))
    }

    /// The subpaths drawn.
    fn finish(mut self) -> Vec<Vec<Point>> {
        self.flush();
        self.out
    }
}

/// The shape of an elliptical arc segment: radii, x-axis rotation (degrees) and flags.
struct Arc {
    rx: f64,
    ry: f64,
    rot_deg: f64,
    large: bool,
    sweep: bool,
}
/// Append a cubic Bézier from `p0` (already in `out`) to `p3`, subdivided until the control
/// points lie within `tol` of the chord (which bounds the curve's distance from it).
fn cubic(out: &mut Vec<Point>, p0: Point, p1: Point, p2: Point, p3: Point, tol: f64, depth: u32) {
    let flat = crate::geom::polyline::point_segment_distance(p1, p0, p3) <= tol
        && crate::geom::polyline::point_segment_distance(p2, p0, p3) <= tol;
    if flat || depth >= 18 {
        out.push(p3);
        return;
    }
    let (a, b, c) = (p0.lerp(p1, 0.5), p1.lerp(p2, 0.5), p2.lerp(p3, 0.5));
    let (d, e) = (a.lerp(b, 0.5), b.lerp(c, 0.5));
    let m = d.lerp(e, 0.5);
    cubic(out, p0, a, d, m, tol, depth + 1);
    cubic(out, m, e, c, p3, tol, depth + 1);
}

/// Append an SVG elliptical arc (endpoint parametrization, SVG 1.1 appendix F.6).
fn elliptic_arc(out: &mut Vec<Point>, p0: Point, arc: &Arc, p1: Point, tol: f64) {
    let (mut rx, mut ry) = (arc.rx.abs(), arc.ry.abs());
    let (large, sweep) = (arc.large, arc.sweep);
    if p0 == p1 {
        return;
    }
    if rx == 0.0 || ry == 0.0 {
        out.push(p1);
        return;
    }
    let phi = arc.rot_deg.to_radians();
    let (s, c) = phi.sin_cos();
    let h = (p0 - p1) * 0.5;
    let x1 = c * h.x + s * h.y;
    let y1 = -s * h.x + c * h.y;
    let lambda = (x1 * x1) / (rx * rx) + (y1 * y1) / (ry * ry);
    if lambda > 1.0 {
        rx *= lambda.sqrt();
        ry *= lambda.sqrt();
    }
    let num = (rx * rx * ry * ry - rx * rx * y1 * y1 - ry * ry * x1 * x1).max(0.0);
    let den = rx * rx * y1 * y1 + ry * ry * x1 * x1;
    let mut k = if den > 0.0 { (num / den).sqrt() } else { 0.0 };
    if large == sweep {
        k = -k;
    }
    let cxp = k * rx * y1 / ry;
    let cyp = -k * ry * x1 / rx;
    let mid = (p0 + p1) * 0.5;
    let center = Point::new(c * cxp - s * cyp + mid.x, s * cxp + c * cyp + mid.y);
    let angle = |ux: f64, uy: f64, vx: f64, vy: f64| (ux * vy - uy * vx).atan2(ux * vx + uy * vy);
    let t1 = angle(1.0, 0.0, (x1 - cxp) / rx, (y1 - cyp) / ry);
    let mut dt = angle(
        (x1 - cxp) / rx,
        (y1 - cyp) / ry,
        (-x1 - cxp) / rx,
        (-y1 - cyp) / ry,
    );
    if !sweep && dt > 0.0 {
        dt -= std::f64::consts::TAU;
    } else if sweep && dt < 0.0 {
        dt += std::f64::consts::TAU;
    }
    let r = rx.max(ry);
    let step = if tol < r {
        2.0 * (1.0 - tol / r).acos()
    } else {
        std::f64::consts::FRAC_PI_2
    };
    let n = ((dt.abs() / step).ceil() as usize).clamp(1, 10_000);
    for i in 1..n {
        let t = t1 + dt * i as f64 / n as f64;
        let (st, ct) = t.sin_cos();
        let (ex, ey) = (rx * ct, ry * st);
        out.push(Point::new(
            c * ex - s * ey + center.x,
            s * ex + c * ey + center.y,
        ));
    }
    out.push(p1);
}
