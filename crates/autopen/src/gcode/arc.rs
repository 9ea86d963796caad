//! Arc fitting for G-code: replace runs of a polyline's points that lie within a tolerance
//! of one circular arc by that arc (`G2`/`G3`), and the rest by the fewest straight segments
//! (Ramer–Douglas–Peucker). The arcs start and end exactly on input points and their centre
//! is equidistant from both ends, so a controller that checks the end radius (GRBL's error
//! 33) accepts them.

use crate::geom::Point;
use crate::geom::polyline::simplify;
use std::f64::consts::PI;

/// One move of a fitted path; the path's first point is where it starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Piece {
    /// A straight move to this point.
    Line(Point),
    /// A circular move.
    Arc(Arc),
}

/// A circular arc from the previous position to `end`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arc {
    /// Where the arc ends.
    pub end: Point,
    /// Its centre.
    pub center: Point,
    /// Counter-clockwise in a y-up frame (`G3`) when true, clockwise (`G2`) when false.
    pub ccw: bool,
    /// Signed sweep angle, radians (positive counter-clockwise).
    pub sweep: f64,
    /// Index of the input point it starts at.
    pub from: usize,
    /// Index of the input point it ends at.
    pub to: usize,
}

impl Arc {
    /// Radius (distance from the centre to the end).
    pub fn radius(&self) -> f64 {
        self.end.dist(self.center)
    }

    /// Length along the arc.
    pub fn length(&self) -> f64 {
        self.radius() * self.sweep.abs()
    }

    /// `n + 1` points along the arc from `start` (the previous position) to `end`.
    pub fn sample(&self, start: Point, n: usize) -> Vec<Point> {
        let r0 = start - self.center;
        let a0 = r0.angle();
        let (rs, re) = (r0.norm(), self.radius());
        (0..=n.max(1))
            .map(|k| {
                let t = k as f64 / n.max(1) as f64;
                let a = a0 + self.sweep * t;
                let r = rs + (re - rs) * t;
                self.center + Point::new(a.cos(), a.sin()) * r
            })
            .collect()
    }
}

/// Fewest points of an input run to bother replacing by an arc.
const MIN_POINTS: usize = 5;
/// Largest radius an arc may have, mm; flatter runs are straight lines anyway.
const MAX_RADIUS: f64 = 500.0;
/// Largest sweep of one arc; full circles are ambiguous to some controllers.
const MAX_SWEEP: f64 = 1.75 * PI;

/// Fit a path: every input point ends up within `tol` of the returned moves (which start at
/// `points[0]`). Runs become an arc only when that saves at least two straight segments.
pub fn fit(points: &[Point], tol: f64) -> Vec<Piece> {
    let n = points.len();
    let mut out = Vec::new();
    if n < 2 {
        return out;
    }
    let mut run_start = 0;
    let mut i = 0;
    while i + 1 < n {
        match longest_arc(points, i, tol) {
            Some(arc) if simplify(&points[arc.from..=arc.to], tol).len() >= 4 => {
                push_lines(&mut out, &points[run_start..=i], tol);
                i = arc.to;
                run_start = i;
                out.push(Piece::Arc(arc));
            }
            _ => i += 1,
        }
    }
    push_lines(&mut out, &points[run_start..], tol);
    out
}

/// The straight moves of a run, simplified, without its first point (already reached).
fn push_lines(out: &mut Vec<Piece>, run: &[Point], tol: f64) {
    if run.len() >= 2 {
        out.extend(
            simplify_chunked(run, tol)[1..]
                .iter()
                .map(|&p| Piece::Line(p)),
        );
    }
}

/// Most points simplified at once by [`simplify_chunked`].
const SIMPLIFY_CHUNK: usize = 2048;

/// [`simplify`] (Ramer–Douglas–Peucker) over chunks of [`SIMPLIFY_CHUNK`] points that share
/// their ends: every dropped point is still within `tol` of the kept polyline, at the cost
/// of one kept point per chunk, and the time stays linear where RDP on a whole zig-zag is
/// quadratic.
pub fn simplify_chunked(points: &[Point], tol: f64) -> Vec<Point> {
    if points.len() <= SIMPLIFY_CHUNK {
        return simplify(points, tol);
    }
    let mut out = vec![points[0]];
    let mut start = 0;
    while start + 1 < points.len() {
        let end = (start + SIMPLIFY_CHUNK).min(points.len() - 1);
        out.extend_from_slice(&simplify(&points[start..=end], tol)[1..]);
        start = end;
    }
    out
}

/// The longest arc starting at input point `i` that holds every point up to its end within
/// `tol`, if one of at least [`MIN_POINTS`] points exists. The end is found by doubling the
/// span while an arc fits and then bisecting between the last fit and the first miss, so
/// that a long run costs `O(L log L)` checks of its points rather than `O(L²)`.
fn longest_arc(points: &[Point], i: usize, tol: f64) -> Option<Arc> {
    let last = points.len() - 1;
    let mut j = i + MIN_POINTS - 1;
    if j > last {
        return None;
    }
    let mut best = arc_through(points, i, j, tol)?;
    // gallop: double the span while an arc still fits
    let mut miss = None;
    while j < last {
        let next = (i + 2 * (j - i)).min(last);
        match arc_through(points, i, next, tol) {
            Some(a) => {
                best = a;
                j = next;
            }
            None => {
                miss = Some(next);
                break;
            }
        }
    }
    // bisect between the last fit (j) and the first miss
    if let Some(mut hi) = miss {
        let mut lo = j;
        while hi > lo + 1 {
            let mid = lo + (hi - lo) / 2;
            match arc_through(points, i, mid, tol) {
                Some(a) => {
                    best = a;
                    lo = mid;
                }
                None => hi = mid,
            }
        }
    }
    Some(best)
}

/// An arc from point `i` to point `j` holding all points between within `tol`, trying the
/// circles through both ends and one of a few inner points.
fn arc_through(points: &[Point], i: usize, j: usize, tol: f64) -> Option<Arc> {
    let (a, b) = (points[i], points[j]);
    let span = j - i;
    let mut best: Option<(f64, Arc)> = None;
    for k in [i + span / 2, i + span / 3, i + 2 * span / 3] {
        if k == i || k == j {
            continue;
        }
        let Some(center) = circumcenter(a, points[k], b) else {
            continue;
        };
        let r = center.dist(a);
        if !(r.is_finite() && r <= MAX_RADIUS) {
            continue;
        }
        let Some((err, sweep)) = check(&points[i..=j], center, r, tol) else {
            continue;
        };
        if best.as_ref().is_none_or(|(e, _)| err < *e) {
            best = Some((
                err,
                Arc {
                    end: b,
                    center,
                    ccw: sweep > 0.0,
                    sweep,
                    from: i,
                    to: j,
                },
            ));
        }
    }
    best.map(|(_, a)| a)
}

/// Largest radial error and the signed sweep when every point lies within `tol` of the
/// circle and the points advance around it in one direction; `None` otherwise.
fn check(run: &[Point], center: Point, r: f64, tol: f64) -> Option<(f64, f64)> {
    let mut err: f64 = 0.0;
    let mut sweep = 0.0;
    let mut dir = 0.0;
    let mut prev = run[0] - center;
    for &p in &run[1..] {
        let v = p - center;
        err = err.max((v.norm() - r).abs());
        if err > tol {
            return None;
        }
        let step = prev.cross(v).atan2(prev.dot(v));
        if step == 0.0 || step.abs() > PI / 2.0 || (dir != 0.0 && step.signum() != dir) {
            return None;
        }
        dir = step.signum();
        sweep += step;
        prev = v;
    }
    if sweep.abs() > MAX_SWEEP {
        return None;
    }
    // The chord between samples bulges away from the arc by its sagitta: keep that in
    // tolerance too, so the arc never strays far from the ink between points.
    let max_step = run
        .windows(2)
        .map(|w| w[0].dist(w[1]))
        .fold(0.0f64, f64::max);
    let sagitta = r - (r * r - (max_step / 2.0).powi(2)).max(0.0).sqrt();
    (err + sagitta <= tol).then_some((err, sweep))
}

/// Centre of the circle through three points (`None` when they are collinear).
fn circumcenter(a: Point, b: Point, c: Point) -> Option<Point> {
    let (ab, ac) = (b - a, c - a);
    let d = 2.0 * ab.cross(ac);
    if d.abs() < 1e-12 {
        return None;
    }
    let (ab2, ac2) = (ab.dot(ab), ac.dot(ac));
    let ux = (ac.y * ab2 - ab.y * ac2) / d;
    let uy = (ab.x * ac2 - ac.x * ab2) / d;
    Some(a + Point::new(ux, uy))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::polyline::point_polyline_distance;

    fn circle_points(c: Point, r: f64, a0: f64, a1: f64, n: usize) -> Vec<Point> {
        (0..=n)
            .map(|k| {
                let a = a0 + (a1 - a0) * k as f64 / n as f64;
                c + Point::new(a.cos(), a.sin()) * r
            })
            .collect()
    }

    #[test]
    fn a_sampled_arc_becomes_one_arc() {
        let pts = circle_points(Point::new(10.0, 5.0), 4.0, 0.0, PI, 60);
        let pieces = fit(&pts, 0.01);
        assert_eq!(pieces.len(), 1, "{pieces:?}");
        let Piece::Arc(a) = pieces[0] else {
            panic!("not an arc")
        };
        assert!(a.ccw);
        assert!((a.sweep - PI).abs() < 1e-9);
        assert!(a.center.dist(Point::new(10.0, 5.0)) < 1e-9);
        // Clockwise when walked the other way.
        let rev: Vec<Point> = pts.iter().rev().copied().collect();
        let Piece::Arc(b) = fit(&rev, 0.01)[0] else {
            panic!("not an arc")
        };
        assert!(!b.ccw);
    }

    #[test]
    fn lines_and_arcs_mixed_stay_within_tolerance() {
        let mut pts: Vec<Point> = (0..20).map(|k| Point::new(k as f64 * 0.5, 0.0)).collect();
        pts.extend(circle_points(
            Point::new(9.5, 3.0),
            3.0,
            -PI / 2.0,
            PI / 2.0,
            40,
        ));
        pts.extend((1..10).map(|k| Point::new(9.5 - k as f64, 6.0 + 0.3 * (k % 2) as f64)));
        let tol = 0.02;
        let pieces = fit(&pts, tol);
        assert!(pieces.iter().any(|p| matches!(p, Piece::Arc(_))));
        let mut path = vec![pts[0]];
        for p in &pieces {
            match p {
                Piece::Line(q) => path.push(*q),
                Piece::Arc(a) => {
                    let start = *path.last().unwrap();
                    path.extend(a.sample(start, 200).into_iter().skip(1));
                }
            }
        }
        assert_eq!(*path.last().unwrap(), *pts.last().unwrap());
        for p in &pts {
            assert!(point_polyline_distance(*p, &path) <= tol + 1e-6, "{p:?}");
        }
    }

    #[test]
    fn zigzag_has_no_arcs() {
        let pts: Vec<Point> = (0..30)
            .map(|k| Point::new(k as f64, if k % 2 == 0 { 0.0 } else { 1.0 }))
            .collect();
        let pieces = fit(&pts, 0.05);
        assert_eq!(pieces.len(), 29);
        assert!(pieces.iter().all(|p| matches!(p, Piece::Line(_))));
    }
}
