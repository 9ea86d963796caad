//! Operations on polylines (ordered point lists): length, arc-length resampling,
//! simplification, bounds, and affine maps.

use super::Point;
use serde::{Deserialize, Serialize};

/// An axis-aligned rectangle, `min` at the top-left on a page.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rect {
    /// Smallest x and y.
    pub min: Point,
    /// Largest x and y.
    pub max: Point,
}

impl Default for Rect {
    fn default() -> Self {
        Rect::EMPTY
    }
}

impl Rect {
    /// The empty rectangle: extending it with a point gives that point.
    pub const EMPTY: Rect = Rect {
        min: Point::new(f64::INFINITY, f64::INFINITY),
        max: Point::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
    };

    /// True when nothing was added to the rectangle.
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x || self.min.y > self.max.y
    }

    /// Grow the rectangle to contain `p`.
    pub fn include(&mut self, p: Point) {
        self.min.x = self.min.x.min(p.x);
        self.min.y = self.min.y.min(p.y);
        self.max.x = self.max.x.max(p.x);
        self.max.y = self.max.y.max(p.y);
    }

    /// The smallest rectangle holding both.
    pub fn union(&self, o: &Rect) -> Rect {
        let mut r = *self;
        if !o.is_empty() {
            r.include(o.min);
            r.include(o.max);
        }
        r
    }

    /// Width (0 for an empty rectangle).
    pub fn width(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            self.max.x - self.min.x
        }
    }

    /// Height (0 for an empty rectangle).
    pub fn height(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            self.max.y - self.min.y
        }
    }

    /// Centre point.
    pub fn center(&self) -> Point {
        self.min.lerp(self.max, 0.5)
    }

    /// True when `p` lies inside or on the border, with `tol` of slack.
    pub fn contains(&self, p: Point, tol: f64) -> bool {
        p.x >= self.min.x - tol
            && p.x <= self.max.x + tol
            && p.y >= self.min.y - tol
            && p.y <= self.max.y + tol
    }
}

/// Bounding box of a set of points.
pub fn bounds<'a>(points: impl IntoIterator<Item = &'a Point>) -> Rect {
    let mut r = Rect::EMPTY;
    for p in points {
        r.include(*p);
    }
    r
}

/// Mean distance from each point of `a` to its nearest point of `b`.
fn directed(a: &[Point], b: &[Point]) -> f64 {
    if a.is_empty() || b.is_empty() {
        return f64::INFINITY;
    }
    a.iter()
        .map(|p| {
            b.iter()
                .map(|q| p.dist2(*q))
                .fold(f64::INFINITY, f64::min)
                .sqrt()
        })
        .sum::<f64>()
        / a.len() as f64
}

/// Symmetric mean nearest-point (chamfer) distance of two point sets (infinite when either
/// is empty).
pub fn chamfer(a: &[Point], b: &[Point]) -> f64 {
    0.5 * (directed(a, b) + directed(b, a))
}

/// The horizontal extent `(min, max)` of points seen along a slant: of `x + y·t` for
/// `t = tan(slant)` in a frame with y down, where a point higher up counts as further left
/// by its height times `t`. Two neighbouring words of a slanted hand are as far apart as
/// their extents along the hand's slant say, not their upright boxes (the top of one
/// word's last letter leans over the space, the next word's first letter leans away).
pub fn sheared_extent<'a>(points: impl IntoIterator<Item = &'a Point>, t: f64) -> (f64, f64) {
    points
        .into_iter()
        .map(|p| p.x + p.y * t)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        })
}

/// The convex hull of points (Andrew's monotone chain), counter-clockwise in a y-up frame,
/// without repeated or collinear points; what extremes of the points in any direction
/// need, in a few points.
pub fn convex_hull<'a>(points: impl IntoIterator<Item = &'a Point>) -> Vec<Point> {
    let mut p: Vec<Point> = points
        .into_iter()
        .copied()
        .filter(|q| q.is_finite())
        .collect();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let turn = |o: Point, a: Point, b: Point| (a - o).cross(b - o);
    let mut hull: Vec<Point> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let run: Box<dyn Iterator<Item = &Point>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in run {
            while hull.len() >= start + 2
                && turn(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

/// Total length of the polyline.
pub fn length(points: &[Point]) -> f64 {
    points.windows(2).map(|w| w[0].dist(w[1])).sum()
}

/// Cumulative arc length at each point (first entry 0).
pub fn arc_lengths(points: &[Point]) -> Vec<f64> {
    let mut out = Vec::with_capacity(points.len());
    let mut acc = 0.0;
    for (i, p) in points.iter().enumerate() {
        if i > 0 {
            acc += p.dist(points[i - 1]);
        }
        out.push(acc);
    }
    out
}

/// The point at arc length `s` along the polyline (clamped to its ends).
pub fn point_at(points: &[Point], cumulative: &[f64], s: f64) -> Point {
    match points.len() {
        0 => Point::ZERO,
        1 => points[0],
        n => {
            if s <= 0.0 {
                return points[0];
            }
            let i = cumulative.partition_point(|&c| c < s);
            if i >= n {
                return points[n - 1];
            }
            if i == 0 {
                return points[0];
            }
            let (a, b) = (cumulative[i - 1], cumulative[i]);
            let t = if b > a { (s - a) / (b - a) } else { 0.0 };
            points[i - 1].lerp(points[i], t)
        }
    }
}

/// `n` points evenly spaced by arc length, first and last kept. A polyline of zero length
/// gives `n` copies of its first point.
pub fn resample_count(points: &[Point], n: usize) -> Vec<Point> {
    if points.is_empty() || n == 0 {
        return Vec::new();
    }
    if n == 1 {
        return vec![points[0]];
    }
    let cum = arc_lengths(points);
    let total = *cum.last().unwrap_or(&0.0);
    (0..n)
        .map(|i| point_at(points, &cum, total * i as f64 / (n - 1) as f64))
        .collect()
}

/// [`resample_count`] written into `out` (as many points as it holds) without allocating:
/// the very same points, `cum` a buffer for the arc lengths ([`resample_along`]).
pub fn resample_into(points: &[Point], cum: &mut Vec<f64>, out: &mut [Point]) {
    cum.clear();
    let mut acc = 0.0;
    for (i, p) in points.iter().enumerate() {
        if i > 0 {
            acc += p.dist(points[i - 1]);
        }
        cum.push(acc);
    }
    resample_along(points, cum, out);
}

/// [`resample_count`] into `out` (as many points as it holds) given the polyline's
/// [`arc_lengths`] `cum` (one per point): the very same points, for a caller that shapes
/// many spans sharing their arc lengths. Each point's segment is searched for after the
/// last one's only (the resampled arc lengths rise).
pub fn resample_along(points: &[Point], cum: &[f64], out: &mut [Point]) {
    let n = out.len();
    let m = points.len().min(cum.len());
    match (m, n) {
        (_, 0) => return,
        (0, _) => return out.fill(Point::ZERO),
        (1, _) | (_, 1) => return out.fill(points[0]),
        _ => {}
    }
    let total = cum[m - 1];
    // First index whose arc length reaches the point's (what `point_at`'s search finds).
    let mut k = 0;
    for (i, o) in out.iter_mut().enumerate() {
        let s = total * i as f64 / (n - 1) as f64;
        if s <= 0.0 {
            *o = points[0];
            continue;
        }
        k = first_reaching(&cum[..m], k, s);
        *o = if k >= m {
            points[m - 1]
        } else if k == 0 {
            points[0]
        } else {
            let (a, b) = (cum[k - 1], cum[k]);
            let t = if b > a { (s - a) / (b - a) } else { 0.0 };
            points[k - 1].lerp(points[k], t)
        };
    }
}

/// The first index of the rising `cum` at or after `from` whose value reaches `s`
/// (`cum.len()` if none), every one before `from` known to be below it: a gallop from
/// `from` and a binary search within the last stride, so a near one costs a few looks.
fn first_reaching(cum: &[f64], from: usize, s: f64) -> usize {
    let (mut lo, mut stride) = (from, 1);
    while lo + stride <= cum.len() && cum[lo + stride - 1] < s {
        lo += stride;
        stride *= 2;
    }
    let hi = (lo + stride - 1).min(cum.len());
    lo + cum[lo..hi].partition_point(|&c| c < s)
}

/// Points spaced `step` apart by arc length (the last point kept; at least two points for
/// a polyline with two or more points).
pub fn resample_step(points: &[Point], step: f64) -> Vec<Point> {
    if points.len() < 2 || step <= 0.0 {
        return points.to_vec();
    }
    let total = length(points);
    let n = ((total / step).ceil() as usize).max(1) + 1;
    resample_count(points, n)
}

/// Drop consecutive duplicate points (closer than `eps`).
pub fn dedup(points: &[Point], eps: f64) -> Vec<Point> {
    let mut out: Vec<Point> = Vec::with_capacity(points.len());
    for &p in points {
        if out.last().is_none_or(|q| q.dist(p) > eps) {
            out.push(p);
        }
    }
    out
}

/// Squared distance from `p` to the segment `a`–`b`.
pub fn point_segment_distance2(p: Point, a: Point, b: Point) -> f64 {
    let ab = b - a;
    let len2 = ab.dot(ab);
    if len2 == 0.0 {
        return p.dist2(a);
    }
    let t = ((p - a).dot(ab) / len2).clamp(0.0, 1.0);
    p.dist2(a + ab * t)
}

/// Distance from `p` to the segment `a`–`b`.
pub fn point_segment_distance(p: Point, a: Point, b: Point) -> f64 {
    point_segment_distance2(p, a, b).sqrt()
}

/// Distance from `p` to the nearest point of a polyline.
pub fn point_polyline_distance(p: Point, line: &[Point]) -> f64 {
    match line.len() {
        0 => f64::INFINITY,
        1 => p.dist(line[0]),
        _ => line
            .windows(2)
            .map(|w| point_segment_distance2(p, w[0], w[1]))
            .fold(f64::INFINITY, f64::min)
            .sqrt(),
    }
}

/// Ramer–Douglas–Peucker simplification: the fewest points such that every dropped point
/// lies within `tol` of the kept polyline. Ends are always kept.
pub fn simplify(points: &[Point], tol: f64) -> Vec<Point> {
    if points.len() <= 2 || tol <= 0.0 {
        return points.to_vec();
    }
    let mut keep = vec![false; points.len()];
    keep[0] = true;
    keep[points.len() - 1] = true;
    let mut stack = vec![(0usize, points.len() - 1)];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (mut worst, mut worst_d) = (a, -1.0);
        for (i, &p) in points.iter().enumerate().take(b).skip(a + 1) {
            let d = point_segment_distance(p, points[a], points[b]);
            if d > worst_d {
                worst_d = d;
                worst = i;
            }
        }
        if worst_d > tol {
            keep[worst] = true;
            stack.push((a, worst));
            stack.push((worst, b));
        }
    }
    points
        .iter()
        .zip(keep)
        .filter_map(|(p, k)| k.then_some(*p))
        .collect()
}

/// An affine map `p ↦ (a·x + b·y + tx, c·x + d·y + ty)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Affine {
    /// Row 1: x coefficient.
    pub a: f64,
    /// Row 1: y coefficient.
    pub b: f64,
    /// Row 2: x coefficient.
    pub c: f64,
    /// Row 2: y coefficient.
    pub d: f64,
    /// Translation in x.
    pub tx: f64,
    /// Translation in y.
    pub ty: f64,
}

impl Affine {
    /// The identity map.
    pub const IDENTITY: Affine = Affine {
        a: 1.0,
        b: 0.0,
        c: 0.0,
        d: 1.0,
        tx: 0.0,
        ty: 0.0,
    };

    /// A translation.
    pub fn translate(t: Point) -> Affine {
        Affine {
            tx: t.x,
            ty: t.y,
            ..Affine::IDENTITY
        }
    }

    /// A scaling about the origin.
    pub fn scale(sx: f64, sy: f64) -> Affine {
        Affine {
            a: sx,
            d: sy,
            ..Affine::IDENTITY
        }
    }

    /// A rotation about the origin by `angle` radians (counter-clockwise in a y-up frame).
    pub fn rotate(angle: f64) -> Affine {
        let (s, c) = angle.sin_cos();
        Affine {
            a: c,
            b: -s,
            c: s,
            d: c,
            tx: 0.0,
            ty: 0.0,
        }
    }

    /// A horizontal shear: `x += k·y` (slant).
    pub fn shear_x(k: f64) -> Affine {
        Affine {
            b: k,
            ..Affine::IDENTITY
        }
    }

    /// `self` after `first`: `(self ∘ first)(p) = self(first(p))`.
    pub fn then(&self, next: &Affine) -> Affine {
        let f = self;
        Affine {
            a: next.a * f.a + next.b * f.c,
            b: next.a * f.b + next.b * f.d,
            c: next.c * f.a + next.d * f.c,
            d: next.c * f.b + next.d * f.d,
            tx: next.a * f.tx + next.b * f.ty + next.tx,
            ty: next.c * f.tx + next.d * f.ty + next.ty,
        }
    }

    /// Apply the map to a point.
    pub fn apply(&self, p: Point) -> Point {
        Point::new(
            self.a * p.x + self.b * p.y + self.tx,
            self.c * p.x + self.d * p.y + self.ty,
        )
    }

    /// Apply the map to a vector (no translation).
    pub fn apply_vector(&self, p: Point) -> Point {
        Point::new(self.a * p.x + self.b * p.y, self.c * p.x + self.d * p.y)
    }
}

/// Writing order of the strokes of one cell: left to right by their left end, but marks
/// much smaller than the largest stroke (dots, short bars) after the others.
pub fn order_strokes(mut strokes: Vec<Vec<Point>>) -> Vec<Vec<Point>> {
    let len: Vec<f64> = strokes.iter().map(|s| length(s)).collect();
    let longest = len.iter().cloned().fold(0.0, f64::max);
    let mut keyed: Vec<(bool, f64, Vec<Point>)> = strokes
        .drain(..)
        .zip(len)
        .map(|(s, l)| {
            let left = s.iter().map(|p| p.x).fold(f64::INFINITY, f64::min);
            (l < 0.25 * longest, left, s)
        })
        .collect();
    keyed.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    keyed.into_iter().map(|k| k.2).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_convex_hull_keeps_the_corners_only() {
        let mut pts = vec![
            Point::new(0.0, 0.0),
            Point::new(2.0, 0.0),
            Point::new(2.0, 2.0),
            Point::new(0.0, 2.0),
            Point::new(1.0, 1.0),
            Point::new(1.0, 0.0),
            Point::new(2.0, 2.0),
        ];
        pts.push(Point::new(f64::NAN, 0.0));
        let h = convex_hull(&pts);
        assert_eq!(h.len(), 4, "{h:?}");
        for c in [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)] {
            assert!(h.contains(&Point::new(c.0, c.1)));
        }
        assert_eq!(convex_hull(&pts[..2]).len(), 2);
    }

    fn square() -> Vec<Point> {
        vec![
            Point::new(0.0, 0.0),
            Point::new(1.0, 0.0),
            Point::new(1.0, 1.0),
            Point::new(0.0, 1.0),
        ]
    }

    #[test]
    fn length_and_resample() {
        let s = square();
        assert_eq!(length(&s), 3.0);
        let r = resample_count(&s, 7);
        assert_eq!(r.len(), 7);
        assert_eq!(r[0], s[0]);
        assert_eq!(r[6], s[3]);
        assert!((r[1] - Point::new(0.5, 0.0)).norm() < 1e-12);
        for w in r.windows(2) {
            assert!((w[0].dist(w[1]) - 0.5).abs() < 1e-12);
        }
        let st = resample_step(&s, 0.1);
        assert_eq!(st.len(), 31);
    }

    #[test]
    fn resampling_into_a_buffer_gives_the_same_points() {
        // Uneven steps, a repeated point (a zero-length segment) and a path of no length.
        let wobbly: Vec<Point> = (0..37)
            .map(|i| {
                let t = i as f64 * 0.37;
                Point::new(t.sin() * 3.0 + t, (t * 1.7).cos() * (1.0 + t))
            })
            .chain(std::iter::once(Point::new(20.0, 5.0)))
            .chain(std::iter::once(Point::new(20.0, 5.0)))
            .collect();
        let still = vec![Point::new(1.0, 2.0); 4];
        let mut cum = Vec::new();
        for path in [square(), wobbly, still, vec![Point::new(3.0, 4.0)]] {
            for n in [1, 2, 7, 24, 60] {
                let mut out = vec![Point::new(9.0, 9.0); n];
                resample_into(&path, &mut cum, &mut out);
                assert_eq!(out, resample_count(&path, n), "{n} points of {path:?}");
            }
        }
    }

    #[test]
    fn simplify_keeps_corners_drops_collinear() {
        let mut line = Vec::new();
        for i in 0..=10 {
            line.push(Point::new(i as f64, 0.0));
        }
        for i in 1..=10 {
            line.push(Point::new(10.0, i as f64));
        }
        let s = simplify(&line, 0.01);
        assert_eq!(
            s,
            vec![
                Point::new(0.0, 0.0),
                Point::new(10.0, 0.0),
                Point::new(10.0, 10.0)
            ]
        );
        for p in &line {
            assert!(point_polyline_distance(*p, &s) <= 0.01);
        }
    }

    #[test]
    fn affine_composition() {
        let m = Affine::scale(2.0, 3.0).then(&Affine::translate(Point::new(1.0, 1.0)));
        assert_eq!(m.apply(Point::new(1.0, 1.0)), Point::new(3.0, 4.0));
        let r = Affine::rotate(0.3).then(&Affine::rotate(-0.3));
        let p = r.apply(Point::new(2.0, -1.0));
        assert!((p - Point::new(2.0, -1.0)).norm() < 1e-12);
    }

    #[test]
    fn bounds_of_points() {
        let b = bounds(&square());
        assert_eq!(b.width(), 1.0);
        assert_eq!(b.center(), Point::new(0.5, 0.5));
        assert!(Rect::EMPTY.is_empty());
    }
}
