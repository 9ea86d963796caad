//! Clamped uniform B-splines: least-squares fitting to ink and evaluation.
//!
//! A character instance is represented by the control points of a B-spline fitted to its
//! pen trajectory (Chen et al. 2015, §4.2). The knot vector is uniform and clamped, so the
//! curve starts at the first control point and ends at the last, and the tangent at each end
//! is the direction of the first (last) control-polygon leg. Curve parameters of the data are
//! chord-length fractions, so control point `k` of two instances of a letter sits at about the
//! same fraction of the way along the pen path: a natural first correspondence.

use super::Point;
use super::polyline::arc_lengths;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// The largest degree used; fewer control points lower it (`n` points give degree `n − 1`).
pub const MAX_DEGREE: usize = 3;

/// A clamped uniform B-spline of degree `min(3, ctrl.len() − 1)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BSpline {
    /// Control points, first = start of the curve, last = its end.
    pub ctrl: Vec<Point>,
}

/// How well a spline fits the ink it was fitted to, in the ink's units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitError {
    /// Root-mean-square distance of the data points to the curve at their parameters.
    pub rms: f64,
    /// Largest such distance.
    pub max: f64,
}

impl BSpline {
    /// A spline with the given control points (at least one).
    pub fn new(ctrl: Vec<Point>) -> Self {
        BSpline { ctrl }
    }

    /// The degree: 3, or less when there are fewer than four control points.
    pub fn degree(&self) -> usize {
        degree_for(self.ctrl.len())
    }

    /// The point at parameter `t ∈ [0, 1]`.
    pub fn eval(&self, t: f64) -> Point {
        let n = self.ctrl.len();
        match n {
            0 => Point::ZERO,
            1 => self.ctrl[0],
            _ => {
                let p = self.degree();
                let mut basis = [0.0; MAX_DEGREE + 1];
                let span = basis_functions(n, p, t, &mut basis);
                let mut out = Point::ZERO;
                for (j, b) in basis.iter().enumerate().take(p + 1) {
                    out += self.ctrl[span - p + j] * *b;
                }
                out
            }
        }
    }

    /// `count` points at evenly spaced parameters (first and last included), the same as
    /// [`Self::eval`] at each (up to rounding): the curve on each knot span is worked out
    /// once as a polynomial for all the points in it ([`SpanCurve`]), so each point costs a
    /// few multiply-adds (synthesis samples every letter it writes).
    pub fn sample(&self, count: usize) -> Vec<Point> {
        let n = self.ctrl.len();
        if count <= 1 || n < 2 {
            return (0..count).map(|_| self.eval(0.0)).collect();
        }
        let p = self.degree();
        // Built again only where the span changes.
        let mut curve = SpanCurve::new(&self.ctrl, p, span_of(n, p, 0.0));
        let mut out = Vec::with_capacity(count);
        for i in 0..count {
            let t = i as f64 / (count - 1) as f64;
            let span = span_of(n, p, t);
            if curve.span != span {
                curve = SpanCurve::new(&self.ctrl, p, span);
            }
            out.push(curve.at(t));
        }
        out
    }

    /// Points along the curve about `step` apart (judged from the control polygon, which is
    /// never shorter than the curve), at least two.
    pub fn sample_step(&self, step: f64) -> Vec<Point> {
        let polygon: f64 = self.ctrl.windows(2).map(|w| w[0].dist(w[1])).sum();
        let count = if step > 0.0 {
            (polygon / step).ceil() as usize + 1
        } else {
            2
        };
        self.sample(count.clamp(2, 4096))
    }

    /// Direction of the curve at its start (first control-polygon leg), as an angle.
    pub fn start_angle(&self) -> f64 {
        end_leg(&self.ctrl, false).angle()
    }

    /// Direction of the curve at its end (last control-polygon leg), as an angle.
    pub fn end_angle(&self) -> f64 {
        end_leg(&self.ctrl, true).angle()
    }
}

/// The first (or last) non-degenerate leg of a control polygon, as a vector along the
/// direction of travel.
pub fn end_leg(ctrl: &[Point], at_end: bool) -> Point {
    let n = ctrl.len();
    if n < 2 {
        return Point::new(1.0, 0.0);
    }
    if at_end {
        for i in (1..n).rev() {
            let v = ctrl[n - 1] - ctrl[i - 1];
            if v.norm() > 1e-9 {
                return v;
            }
        }
    } else {
        for i in 1..n {
            let v = ctrl[i] - ctrl[0];
            if v.norm() > 1e-9 {
                return v;
            }
        }
    }
    Point::new(1.0, 0.0)
}

/// The degree a spline of `n` control points gets.
pub fn degree_for(n: usize) -> usize {
    n.saturating_sub(1).min(MAX_DEGREE)
}

/// Knot `i` of the clamped uniform knot vector for `n` control points of degree `p`.
fn knot(n: usize, p: usize, i: usize) -> f64 {
    if i <= p {
        0.0
    } else if i >= n {
        1.0
    } else {
        (i - p) as f64 / (n - p) as f64
    }
}

/// The knot span of `t` for `n` control points of degree `p`.
fn span_of(n: usize, p: usize, t: f64) -> usize {
    let t = t.clamp(0.0, 1.0);
    if t >= 1.0 {
        n - 1
    } else {
        // Interior knots are uniform: the span follows from t directly.
        let segments = n - p;
        p + ((t * segments as f64).floor() as usize).min(segments - 1)
    }
}

/// The curve on one knot span as a polynomial in the parameter's offset from the span's
/// first knot, `C(t) = Σ_m coef[m] · (t − start)^m`: the recurrence of [`basis_functions`]
/// carried out once per span on polynomials instead of numbers, so that each point in the
/// span costs a Horner evaluation (a handful of multiply-adds) rather than the recurrence
/// and the weighted sum of control points.
#[derive(Clone, Copy, Debug)]
struct SpanCurve {
    span: usize,
    p: usize,
    /// The span's first knot.
    start: f64,
    coef: [Point; MAX_DEGREE + 1],
}

/// A polynomial of degree at most [`MAX_DEGREE`], lowest power first.
type Poly = [f64; MAX_DEGREE + 1];

/// `(a + b·u) · q`, dropping the term beyond [`MAX_DEGREE`] (never non-zero here: the
/// recurrence's degree-`j` step multiplies polynomials of degree below `j`).
fn times_linear(a: f64, b: f64, q: &Poly) -> Poly {
    let mut out = [0.0; MAX_DEGREE + 1];
    for m in 0..=MAX_DEGREE {
        out[m] = a * q[m] + if m > 0 { b * q[m - 1] } else { 0.0 };
    }
    out
}

impl SpanCurve {
    /// The curve of control points `ctrl` (degree `p`) on knot span `span`.
    fn new(ctrl: &[Point], p: usize, span: usize) -> SpanCurve {
        let n = ctrl.len();
        let start = knot(n, p, span);
        if p == 3 && span >= 2 * p - 1 && span + p <= n {
            return SpanCurve::uniform_cubic(ctrl, span, start);
        }
        // N_{span−p+j, p} as polynomials in u = t − start; as in `basis_functions`,
        // left[j] = t − knot(span + 1 − j) = u + lc[j], right[j] = knot(span + j) − t =
        // rc[j] − u.
        let mut basis = [[0.0; MAX_DEGREE + 1]; MAX_DEGREE + 1];
        basis[0][0] = 1.0;
        let mut lc = [0.0; MAX_DEGREE + 1];
        let mut rc = [0.0; MAX_DEGREE + 1];
        for j in 1..=p {
            lc[j] = start - knot(n, p, span + 1 - j);
            rc[j] = knot(n, p, span + j) - start;
            let mut saved = [0.0; MAX_DEGREE + 1];
            for r in 0..j {
                let d = knot(n, p, span + r + 1) - knot(n, p, span + 1 + r - j);
                let inv = if d != 0.0 { 1.0 / d } else { 0.0 };
                let temp = basis[r].map(|c| c * inv);
                let right = times_linear(rc[r + 1], -1.0, &temp);
                for m in 0..=MAX_DEGREE {
                    basis[r][m] = saved[m] + right[m];
                }
                saved = times_linear(lc[j - r], 1.0, &temp);
            }
            basis[j] = saved;
        }
        let mut coef = [Point::ZERO; MAX_DEGREE + 1];
        for (j, b) in basis.iter().enumerate().take(p + 1) {
            let c = ctrl[span - p + j];
            for (k, bm) in coef.iter_mut().zip(b) {
                *k += c * *bm;
            }
        }
        SpanCurve {
            span,
            p,
            start,
            coef,
        }
    }

    /// A cubic span away from the clamped ends, where the six knots around it are evenly
    /// spaced: the uniform cubic B-spline's basis, `[(1 − v)³, 3v³ − 6v² + 4,
    /// −3v³ + 3v² + 3v + 1, v³] / 6` in the span's own parameter `v = u·(n − 3)`, without
    /// the recurrence (most spans of a letter, each holding a point or two).
    fn uniform_cubic(ctrl: &[Point], span: usize, start: f64) -> SpanCurve {
        let (p0, p1, p2, p3) = (ctrl[span - 3], ctrl[span - 2], ctrl[span - 1], ctrl[span]);
        let scale = (ctrl.len() - 3) as f64;
        let (s2, s3) = (scale * scale, scale * scale * scale);
        SpanCurve {
            span,
            p: 3,
            start,
            coef: [
                (p0 + p1 * 4.0 + p2) / 6.0,
                (p2 - p0) * (0.5 * scale),
                (p0 - p1 * 2.0 + p2) * (0.5 * s2),
                (p3 - p0 + (p1 - p2) * 3.0) * (s3 / 6.0),
            ],
        }
    }

    /// The point at parameter `t` (in the span, or at its end).
    fn at(&self, t: f64) -> Point {
        let u = t - self.start;
        let mut out = self.coef[self.p];
        for m in (0..self.p).rev() {
            out = out * u + self.coef[m];
        }
        out
    }
}

/// The non-zero basis functions at `t` (The NURBS Book, algorithm A2.2, restated): fills
/// `out[0..=p]` with `N_{span−p+j, p}(t)` and returns `span`.
fn basis_functions(n: usize, p: usize, t: f64, out: &mut [f64; MAX_DEGREE + 1]) -> usize {
    let t = t.clamp(0.0, 1.0);
    let span = span_of(n, p, t);
    let mut left = [0.0; MAX_DEGREE + 1];
    let mut right = [0.0; MAX_DEGREE + 1];
    out[0] = 1.0;
    for j in 1..=p {
        left[j] = t - knot(n, p, span + 1 - j);
        right[j] = knot(n, p, span + j) - t;
        let mut saved = 0.0;
        for r in 0..j {
            let denom = right[r + 1] + left[j - r];
            let temp = if denom != 0.0 { out[r] / denom } else { 0.0 };
            out[r] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        out[j] = saved;
    }
    span
}

/// Chord-length parameters in `[0, 1]` for the points (all zero for a zero-length path).
pub fn chord_parameters(points: &[Point]) -> Vec<f64> {
    let cum = arc_lengths(points);
    let total = cum.last().copied().unwrap_or(0.0);
    if total <= 0.0 {
        return if points.len() <= 1 {
            vec![0.0; points.len()]
        } else {
            (0..points.len())
                .map(|i| i as f64 / (points.len() - 1) as f64)
                .collect()
        };
    }
    cum.into_iter().map(|c| c / total).collect()
}

/// Least-squares fit of a spline with `n_ctrl` control points to `points`, with the ends
/// pinned to the first and last data points (so that joins and stroke ends are exact).
///
/// A small second-difference penalty keeps the system well posed when there are fewer data
/// points than control points (a dot, a tiny tick); it does not bias well-sampled curves.
pub fn fit(points: &[Point], n_ctrl: usize) -> BSpline {
    let n = n_ctrl.max(1);
    if points.is_empty() {
        return BSpline::new(vec![Point::ZERO; n]);
    }
    let first = points[0];
    let last = points[points.len() - 1];
    if n == 1 {
        let mean = points.iter().fold(Point::ZERO, |a, &p| a + p) / points.len() as f64;
        return BSpline::new(vec![mean]);
    }
    if n == 2 {
        return BSpline::new(vec![first, last]);
    }
    let mut params = chord_parameters(points);
    let mut spline = fit_with_parameters(points, &params, n);
    for _ in 0..PARAMETER_CORRECTIONS {
        correct_parameters(points, &spline, &mut params);
        spline = fit_with_parameters(points, &params, n);
    }
    spline
}

/// Rounds of parameter correction in [`fit`]: each moves every data point's parameter to
/// its nearest point on the current curve and refits, so that the fit measures shape rather
/// than the speed of the pen along it.
pub const PARAMETER_CORRECTIONS: usize = 1;

/// One Gauss–Newton step per data point towards the parameter of its nearest curve point,
/// keeping the ends at 0 and 1 and the parameters non-decreasing.
fn correct_parameters(points: &[Point], spline: &BSpline, params: &mut [f64]) {
    let m = params.len();
    if m < 3 {
        return;
    }
    let h = 1e-4;
    for i in 1..m - 1 {
        let t = params[i];
        let c = spline.eval(t);
        let d = (spline.eval((t + h).min(1.0)) - spline.eval((t - h).max(0.0))) / (2.0 * h);
        let dd = d.dot(d);
        if dd > 1e-12 {
            let step = (c - points[i]).dot(d) / dd;
            params[i] = (t - step.clamp(-0.05, 0.05)).clamp(0.0, 1.0);
        }
    }
    for i in 1..m {
        if params[i] < params[i - 1] {
            params[i] = params[i - 1];
        }
    }
    params[m - 1] = 1.0;
}

/// The fit of [`fit`] for given data parameters.
pub fn fit_with_parameters(points: &[Point], params: &[f64], n: usize) -> BSpline {
    let p = degree_for(n);
    let first = points[0];
    let last = points[points.len() - 1];
    // Unknowns: the interior control points 1..n-1 (ends are pinned).
    let k = n - 2;
    let mut ata = DMatrix::<f64>::zeros(k, k);
    let mut atb = DMatrix::<f64>::zeros(k, 2);
    let mut basis = [0.0; MAX_DEGREE + 1];
    for (pt, &t) in points.iter().zip(params) {
        let span = basis_functions(n, p, t, &mut basis);
        // Residual target after removing the pinned ends' contribution.
        let mut target = *pt;
        for (j, b) in basis.iter().enumerate().take(p + 1) {
            let idx = span - p + j;
            if idx == 0 {
                target -= first * *b;
            } else if idx == n - 1 {
                target -= last * *b;
            }
        }
        for (j1, b1) in basis.iter().enumerate().take(p + 1) {
            let i1 = span - p + j1;
            if i1 == 0 || i1 == n - 1 {
                continue;
            }
            atb[(i1 - 1, 0)] += b1 * target.x;
            atb[(i1 - 1, 1)] += b1 * target.y;
            for (j2, b2) in basis.iter().enumerate().take(p + 1) {
                let i2 = span - p + j2;
                if i2 == 0 || i2 == n - 1 {
                    continue;
                }
                ata[(i1 - 1, i2 - 1)] += b1 * b2;
            }
        }
    }
    // Second-difference smoothing over the full control polygon (ends as constants).
    let lambda = 1e-4 * (points.len() as f64 / n as f64).max(1.0);
    for i in 1..n - 1 {
        // Triple (i-1, i, i+1) with weights (1, -2, 1).
        let idx = [i as isize - 1, i as isize, i as isize + 1];
        let w = [1.0, -2.0, 1.0];
        let mut constant = Point::ZERO;
        for (&c, &wc) in idx.iter().zip(&w) {
            if c == 0 {
                constant += first * wc;
            } else if c as usize == n - 1 {
                constant += last * wc;
            }
        }
        for (&a, &wa) in idx.iter().zip(&w) {
            if a <= 0 || a as usize >= n - 1 {
                continue;
            }
            let ra = a as usize - 1;
            atb[(ra, 0)] -= lambda * wa * constant.x;
            atb[(ra, 1)] -= lambda * wa * constant.y;
            for (&b, &wb) in idx.iter().zip(&w) {
                if b <= 0 || b as usize >= n - 1 {
                    continue;
                }
                ata[(ra, b as usize - 1)] += lambda * wa * wb;
            }
        }
    }
    let solution = match ata.clone().cholesky() {
        Some(ch) => ch.solve(&atb),
        None => {
            // Degenerate data: fall back to the straight line between the pinned ends.
            return BSpline::new(
                (0..n)
                    .map(|i| first.lerp(last, i as f64 / (n - 1) as f64))
                    .collect(),
            );
        }
    };
    let mut ctrl = Vec::with_capacity(n);
    ctrl.push(first);
    for i in 0..k {
        ctrl.push(Point::new(solution[(i, 0)], solution[(i, 1)]));
    }
    ctrl.push(last);
    BSpline::new(ctrl)
}

/// How far the data points lie from the fitted curve: the distance of each point to the
/// curve near its chord-length parameter (a window of ±8% of the curve), which measures the
/// shape error without penalizing a different speed along the curve.
pub fn fit_error(points: &[Point], spline: &BSpline) -> FitError {
    if points.is_empty() {
        return FitError { rms: 0.0, max: 0.0 };
    }
    let params = chord_parameters(points);
    let dense_n = (3 * points.len()).clamp(16, 768);
    let dense = spline.sample(dense_n);
    let window = ((dense_n as f64) * 0.08).ceil() as usize + 1;
    let mut sum = 0.0;
    let mut max: f64 = 0.0;
    for (pt, &t) in points.iter().zip(&params) {
        let centre = (t * (dense_n - 1) as f64).round() as usize;
        let lo = centre.saturating_sub(window);
        let hi = (centre + window).min(dense_n - 1);
        let d = if hi > lo {
            super::polyline::point_polyline_distance(*pt, &dense[lo..=hi])
        } else {
            pt.dist(dense[lo])
        };
        sum += d * d;
        max = max.max(d);
    }
    FitError {
        rms: (sum / points.len() as f64).sqrt(),
        max,
    }
}

/// Evaluate all basis functions of an `n`-point spline at `t` into a dense row (used by
/// solvers that need the linear map from control points to curve points).
pub fn basis_row(n: usize, t: f64) -> DVector<f64> {
    let mut row = DVector::zeros(n);
    if n == 1 {
        row[0] = 1.0;
        return row;
    }
    let p = degree_for(n);
    let mut basis = [0.0; MAX_DEGREE + 1];
    let span = basis_functions(n, p, t, &mut basis);
    for j in 0..=p {
        row[span - p + j] = basis[j];
    }
    row
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sampling_by_span_matches_evaluation_point_by_point() {
        for n in 2..12 {
            let ctrl: Vec<Point> = (0..n)
                .map(|i| Point::new(i as f64 * 0.7, ((i * 7919) % 13) as f64 * 0.3))
                .collect();
            let s = BSpline::new(ctrl);
            for count in [2, 3, 17, 101] {
                let fast = s.sample(count);
                for (i, q) in fast.iter().enumerate() {
                    let p = s.eval(i as f64 / (count - 1) as f64);
                    assert!(p.dist(*q) < 1e-12, "n {n} count {count} i {i}: {p:?} {q:?}");
                }
            }
        }
    }
    use std::f64::consts::PI;

    fn circle_arc(n: usize, r: f64) -> Vec<Point> {
        (0..n)
            .map(|i| {
                let a = PI * 1.5 * i as f64 / (n - 1) as f64;
                Point::new(r * a.cos(), r * a.sin())
            })
            .collect()
    }

    #[test]
    fn basis_is_partition_of_unity() {
        for n in 2..12 {
            for i in 0..=50 {
                let t = i as f64 / 50.0;
                let s: f64 = basis_row(n, t).iter().sum();
                assert!((s - 1.0).abs() < 1e-12, "n={n} t={t} sum={s}");
            }
        }
    }

    #[test]
    fn clamped_ends() {
        let s = BSpline::new(vec![
            Point::new(0.0, 0.0),
            Point::new(1.0, 2.0),
            Point::new(3.0, 2.0),
            Point::new(4.0, 0.0),
            Point::new(5.0, 1.0),
        ]);
        assert_eq!(s.eval(0.0), Point::new(0.0, 0.0));
        assert!((s.eval(1.0) - Point::new(5.0, 1.0)).norm() < 1e-12);
    }

    #[test]
    fn reproduces_its_own_curve() {
        // Data sampled from a spline (at uneven speed) is fitted back by a finer spline to
        // within 0.5% of the curve's size.
        let truth = BSpline::new(vec![
            Point::new(0.0, 0.0),
            Point::new(1.0, 3.0),
            Point::new(4.0, 3.5),
            Point::new(6.0, -1.0),
            Point::new(8.0, 0.5),
            Point::new(9.0, 2.0),
        ]);
        let data = truth.sample(200);
        let fitted = fit(&data, 12);
        let err = fit_error(&data, &fitted);
        let size = crate::geom::polyline::bounds(&data);
        assert!(
            err.max < 0.005 * size.width().hypot(size.height()),
            "{err:?}"
        );
    }

    #[test]
    fn error_bound_on_circle_shrinks_with_more_points() {
        // A 270° arc of radius 10: the error falls as control points are added, and
        // 10 control points stay within 1% of the radius.
        let data = circle_arc(300, 10.0);
        let mut last = f64::INFINITY;
        for n in [4, 6, 8, 10, 14] {
            let err = fit_error(&data, &fit(&data, n));
            assert!(err.max < last + 1e-9, "n={n}: {} !< {last}", err.max);
            last = err.max;
        }
        let err = fit_error(&data, &fit(&data, 10));
        assert!(err.max < 0.1, "{err:?}");
    }

    #[test]
    fn few_points_do_not_break_the_fit() {
        let dot = vec![Point::new(1.0, 1.0), Point::new(1.2, 1.1)];
        let s = fit(&dot, 6);
        assert_eq!(s.ctrl.len(), 6);
        assert!(s.ctrl.iter().all(|p| p.is_finite()));
        assert!(fit_error(&dot, &s).max < 1e-9);
        let single = vec![Point::new(2.0, 3.0)];
        let s = fit(&single, 4);
        assert!(s.ctrl.iter().all(|p| p.dist(Point::new(2.0, 3.0)) < 1e-9));
    }

    #[test]
    fn end_angles_follow_the_curve() {
        let s = fit(&circle_arc(100, 5.0), 8);
        // The arc starts at (5, 0) heading +y and ends at (0, -5) heading +x.
        assert!(
            (s.start_angle() - PI / 2.0).abs() < 0.15,
            "{}",
            s.start_angle()
        );
        assert!(s.end_angle().abs() < 0.15, "{}", s.end_angle());
    }
}
