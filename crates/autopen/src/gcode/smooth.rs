//! Constrained smoothing of pen paths before they become G-code.
//!
//! A tablet's samples (and a quantized grid) make a stroke zig-zag by a fraction of a
//! millimetre; each of those small turns makes GRBL's planner slow down at the junction.
//! Smoothing moves each point towards the average of its neighbours, but never more than
//! `budget` from where it was, so that every input point stays within `budget` of the
//! smoothed path and every point of the smoothed path within `budget` of the input path
//! (segment by segment: both ends of each segment moved by at most `budget`). The ends of a
//! path stay where they are.

use crate::geom::Point;

/// Smooth a path within `budget` mm of its points, with `iterations` relaxation passes.
pub fn smooth(points: &[Point], budget: f64, iterations: usize) -> Vec<Point> {
    let n = points.len();
    if n < 3 || budget <= 0.0 {
        return points.to_vec();
    }
    let mut cur = points.to_vec();
    let mut next = cur.clone();
    for _ in 0..iterations {
        for i in 1..n - 1 {
            let target = cur[i] * 0.5 + (cur[i - 1] + cur[i + 1]) * 0.25;
            next[i] = clamp_to(points[i], target, budget);
        }
        std::mem::swap(&mut cur, &mut next);
    }
    cur
}

/// `p` moved back onto the disc of radius `r` around `centre` when it lies outside.
pub(super) fn clamp_to(centre: Point, p: Point, r: f64) -> Point {
    let d = p - centre;
    let len = d.norm();
    if len <= r { p } else { centre + d * (r / len) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zigzag_flattens_within_budget() {
        let pts: Vec<Point> = (0..40)
            .map(|k| Point::new(k as f64 * 0.3, if k % 2 == 0 { 0.0 } else { 0.1 }))
            .collect();
        let s = smooth(&pts, 0.06, 30);
        assert_eq!(s.len(), pts.len());
        assert_eq!(s[0], pts[0]);
        assert_eq!(s[39], pts[39]);
        for (a, b) in pts.iter().zip(&s) {
            assert!(a.dist(*b) <= 0.06 + 1e-12);
        }
        // The inner points end near the middle line: the zig-zag is gone.
        let turn = |p: &[Point]| -> f64 {
            p.windows(3)
                .map(|w| (w[1] - w[0]).cross(w[2] - w[1]).abs())
                .fold(0.0, f64::max)
        };
        assert!(turn(&s[5..35]) < 0.2 * turn(&pts[5..35]), "{:?}", &s[5..10]);
    }

    #[test]
    fn short_paths_are_kept() {
        let p = vec![Point::new(0.0, 0.0), Point::new(1.0, 1.0)];
        assert_eq!(smooth(&p, 0.1, 10), p);
    }
}
