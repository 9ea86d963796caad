//! Path data (`d`): the commands `M L H V C S Q T A Z`, absolute and relative, flattened
//! into polylines within a tolerance.

use super::attr::Scanner;
use crate::geom::Point;

/// Parse path data into subpaths of points (user units), curves flattened within `tol`.
/// Fails once the flattened points exceed `budget` (huge curves at a fine tolerance would
/// otherwise take gigabytes from a few kilobytes of text).
pub(super) fn parse_path(d: &str, tol: f64, budget: usize) -> Result<Vec<Vec<Point>>, String> {
    let mut sc = Scanner::new(d);
    let mut out: Vec<Vec<Point>> = Vec::new();
    let mut cur: Vec<Point> = Vec::new();
    let mut pos = Point::ZERO;
    let mut start = Point::ZERO;
    // The reflected control point for S/T: (the last control point, whether the last
    // command was cubic (true) or quadratic (false)).
    let mut last_ctrl: Option<(Point, bool)> = None;
    let mut cmd: Option<char> = None;
    let flush = |cur: &mut Vec<Point>, out: &mut Vec<Vec<Point>>| {
        if !cur.is_empty() {
            out.push(std::mem::take(cur));
        }
    };
    // Points in the finished subpaths.
    let mut done = 0usize;
    loop {
        if done + cur.len() > budget {
            return Err(format!(
                "flattens to more than {budget} points at this tolerance (raise the tolerance or simplify the drawing)"
            ));
        }
        sc.skip_separators();
        if sc.done() {
            break;
        }
        let c = match sc.peek() {
            Some(ch) if ch.is_ascii_alphabetic() && ch != 'e' && ch != 'E' => {
                sc.bump();
                ch
            }
            _ => match cmd {
                // Numbers after M/m continue as L/l.
                Some('M') => 'L',
                Some('m') => 'l',
                Some(c) if !matches!(c, 'Z' | 'z') => c,
                _ => return Err(format!("expected a command at character {}", sc.at())),
            },
        };
        cmd = Some(c);
        let rel = c.is_ascii_lowercase();
        let base = if rel { pos } else { Point::ZERO };
        let pt = |sc: &mut Scanner| -> Result<Point, String> {
            let x = sc.number()?;
            sc.skip_separators();
            let y = sc.number()?;
            Ok(base + Point::new(x, y))
        };
        let begin = |cur: &mut Vec<Point>, pos: Point| {
            if cur.is_empty() {
                cur.push(pos);
            }
        };
        match c.to_ascii_uppercase() {
            'M' => {
                done += cur.len();
                flush(&mut cur, &mut out);
                pos = pt(&mut sc)?;
                start = pos;
                cur.push(pos);
                last_ctrl = None;
            }
            'L' => {
                begin(&mut cur, pos);
                pos = pt(&mut sc)?;
                cur.push(pos);
                last_ctrl = None;
            }
            'H' | 'V' => {
                begin(&mut cur, pos);
                let v = sc.number()?;
                pos = if c.eq_ignore_ascii_case(&'H') {
                    Point::new(if rel { pos.x + v } else { v }, pos.y)
                } else {
                    Point::new(pos.x, if rel { pos.y + v } else { v })
                };
                cur.push(pos);
                last_ctrl = None;
            }
            'C' | 'S' => {
                begin(&mut cur, pos);
                let c1 = if c.eq_ignore_ascii_case(&'C') {
                    let p = pt(&mut sc)?;
                    sc.skip_separators();
                    p
                } else {
                    match last_ctrl {
                        Some((q, true)) => pos * 2.0 - q,
                        _ => pos,
                    }
                };
                let c2 = pt(&mut sc)?;
                sc.skip_separators();
                let end = pt(&mut sc)?;
                cubic(&mut cur, pos, c1, c2, end, tol, 0);
                last_ctrl = Some((c2, true));
                pos = end;
            }
            'Q' | 'T' => {
                begin(&mut cur, pos);
                let q = if c.eq_ignore_ascii_case(&'Q') {
                    let p = pt(&mut sc)?;
                    sc.skip_separators();
                    p
                } else {
                    match last_ctrl {
                        Some((q, false)) => pos * 2.0 - q,
                        _ => pos,
                    }
                };
                let end = pt(&mut sc)?;
                // A quadratic is the cubic with control points 2/3 of the way to q.
                let c1 = pos + (q - pos) * (2.0 / 3.0);
                let c2 = end + (q - end) * (2.0 / 3.0);
                cubic(&mut cur, pos, c1, c2, end, tol, 0);
                last_ctrl = Some((q, false));
                pos = end;
            }
            'A' => {
                begin(&mut cur, pos);
                let rx = sc.number()?;
                sc.skip_separators();
                let ry = sc.number()?;
                sc.skip_separators();
                let rot = sc.number()?;
                sc.skip_separators();
                let large = sc.flag()?;
                sc.skip_separators();
                let sweep = sc.flag()?;
                sc.skip_separators();
                let end = pt(&mut sc)?;
                elliptic_arc(&mut cur, pos, rx, ry, rot, large, sweep, end, tol);
                pos = end;
                last_ctrl = None;
            }
            'Z' => {
                if !cur.is_empty() {
                    cur.push(start);
                }
                done += cur.len();
                flush(&mut cur, &mut out);
                pos = start;
                last_ctrl = None;
            }
            _ => return Err(format!("unknown command '{c}' at character {}", sc.at())),
        }
    }
    flush(&mut cur, &mut out);
    Ok(out)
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
#[allow(clippy::too_many_arguments)]
fn elliptic_arc(
    out: &mut Vec<Point>,
    p0: Point,
    rx: f64,
    ry: f64,
    rot_deg: f64,
    large: bool,
    sweep: bool,
    p1: Point,
    tol: f64,
) {
    let (mut rx, mut ry) = (rx.abs(), ry.abs());
    if p0 == p1 {
        return;
    }
    if rx == 0.0 || ry == 0.0 {
        out.push(p1);
        return;
    }
    let phi = rot_deg.to_radians();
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
