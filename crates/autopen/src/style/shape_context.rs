//! Shape-context descriptors of control points and the order-preserving alignment that puts
//! two instances of a character into correspondence (Chen et al. 2015, §4.3; the descriptor
//! after Belongie and Malik 2002).
//!
//! Each control point gets a log-polar histogram of the instance's own ink points around it
//! (12 angle bins × 4 log-radius bins), plus its 2-D position relative to the ink's centroid:
//! 50 numbers. Distances are divided by the ink's mean distance from its centroid, so the
//! descriptor does not change when the instance is moved or scaled. Angles are not made
//! rotation invariant: handwriting has an up and a down.

use crate::geom::Point;

/// Angular bins of the histogram.
pub const ANGLE_BINS: usize = 12;
/// Log-radial bins of the histogram.
pub const RADIUS_BINS: usize = 4;
/// Numbers per descriptor: the histogram plus the 2-D position.
pub const DESCRIPTOR_LEN: usize = ANGLE_BINS * RADIUS_BINS + 2;

/// Radii (in units of the ink's scale) bounding the log-radial bins: 1/8, 1/4, 1/2, 1, 2.
const RADIUS_EDGES: [f64; RADIUS_BINS + 1] = [0.125, 0.25, 0.5, 1.0, 2.0];

/// Weight of the position part against the histogram part in [`descriptor_cost`].
const POSITION_WEIGHT: f64 = 1.0;

/// A 50-number shape-context descriptor.
pub type Descriptor = [f64; DESCRIPTOR_LEN];

/// The centroid and scale (mean distance from the centroid) of a point set.
pub fn centroid_and_scale(points: &[Point]) -> (Point, f64) {
    if points.is_empty() {
        return (Point::ZERO, 1.0);
    }
    let c = points.iter().fold(Point::ZERO, |a, &p| a + p) / points.len() as f64;
    let scale = points.iter().map(|p| p.dist(c)).sum::<f64>() / points.len() as f64;
    (c, if scale > 1e-12 { scale } else { 1.0 })
}

/// Descriptors of `ctrl` points against the `edge` points of the same instance.
pub fn descriptors(ctrl: &[Point], edge: &[Point]) -> Vec<Descriptor> {
    let (c, scale) = centroid_and_scale(edge);
    ctrl.iter()
        .map(|&p| {
            let mut d = [0.0; DESCRIPTOR_LEN];
            let mut count = 0.0;
            for &q in edge {
                let v = q - p;
                let r = v.norm() / scale;
                if r < 1e-9 {
                    continue;
                }
                let rb = RADIUS_EDGES[1..RADIUS_BINS]
                    .iter()
                    .take_while(|&&e| r >= e)
                    .count();
                let ab = angle_bin(v);
                d[rb * ANGLE_BINS + ab] += 1.0;
                count += 1.0;
            }
            if count > 0.0 {
                for x in d.iter_mut().take(ANGLE_BINS * RADIUS_BINS) {
                    *x /= count;
                }
            }
            let pos = (p - c) / scale;
            d[DESCRIPTOR_LEN - 2] = pos.x;
            d[DESCRIPTOR_LEN - 1] = pos.y;
            d
        })
        .collect()
}

/// The 30° sector (0…11, counter-clockwise from +x in a y-up frame) of a vector's direction,
/// found with comparisons against the sector boundaries instead of `atan2`.
fn angle_bin(v: Point) -> usize {
    // tan of 30° and 60°: the boundaries inside each quadrant.
    const T30: f64 = 0.577_350_269_189_625_8;
    const T60: f64 = 1.732_050_807_568_877_2;
    let (ax, ay) = (v.x.abs(), v.y.abs());
    // Sector within the quadrant, measured from the quadrant's first axis.
    let within = |a: f64, b: f64| -> usize {
        // Angle from the a-axis towards the b-axis: atan(b / a).
        if b < a * T30 {
            0
        } else if b < a * T60 {
            1
        } else {
            2
        }
    };
    match (v.x >= 0.0, v.y >= 0.0) {
        (true, true) => within(ax, ay),
        (false, true) => 3 + within(ay, ax),
        (false, false) => 6 + within(ax, ay),
        (true, false) => 9 + within(ay, ax),
    }
}

/// Matching cost of two descriptors: χ² distance of the histograms plus the squared distance
/// of the positions.
pub fn descriptor_cost(a: &Descriptor, b: &Descriptor) -> f64 {
    let hist = ANGLE_BINS * RADIUS_BINS;
    let mut chi = 0.0;
    for i in 0..hist {
        let s = a[i] + b[i];
        if s > 0.0 {
            chi += (a[i] - b[i]).powi(2) / s;
        }
    }
    let dx = a[hist] - b[hist];
    let dy = a[hist + 1] - b[hist + 1];
    0.5 * chi + POSITION_WEIGHT * (dx * dx + dy * dy)
}

/// Order-preserving alignment (dynamic time warping with both ends pinned) of reference
/// descriptors to instance descriptors. Returns, for every reference index, the instance
/// indices matched to it (at least one, non-decreasing along the reference).
pub fn align(reference: &[Descriptor], instance: &[Descriptor]) -> Vec<Vec<usize>> {
    let (n, m) = (reference.len(), instance.len());
    if n == 0 {
        return Vec::new();
    }
    if m == 0 {
        return vec![Vec::new(); n];
    }
    let mut cost = vec![f64::INFINITY; n * m];
    let mut from = vec![0u8; n * m];
    for i in 0..n {
        for j in 0..m {
            // A NaN cost (non-finite descriptors) would make every comparison below false
            // and walk the path off the matrix: count it as an impossible match instead.
            let c = descriptor_cost(&reference[i], &instance[j]);
            let c = if c.is_nan() { f64::INFINITY } else { c };
            let (best, dir) = if i == 0 && j == 0 {
                (0.0, 0)
            } else if i == 0 {
                // The first row and column have one way in only: whatever the costs, the
                // backtrack must never step off the matrix.
                (cost[j - 1], 3)
            } else if j == 0 {
                (cost[(i - 1) * m], 2)
            } else {
                let diag = cost[(i - 1) * m + j - 1];
                let up = cost[(i - 1) * m + j];
                let left = cost[i * m + j - 1];
                // Prefer the diagonal on ties: one-to-one is the natural correspondence of
                // equally parametrized splines.
                if diag <= up && diag <= left {
                    (diag, 1)
                } else if up <= left {
                    (up, 2)
                } else {
                    (left, 3)
                }
            };
            cost[i * m + j] = best + c;
            from[i * m + j] = dir;
        }
    }
    let mut matches = vec![Vec::new(); n];
    let (mut i, mut j) = (n - 1, m - 1);
    loop {
        matches[i].push(j);
        match from[i * m + j] {
            1 => {
                i -= 1;
                j -= 1;
            }
            2 => i -= 1,
            3 => j -= 1,
            _ => break,
        }
    }
    for v in &mut matches {
        v.reverse();
    }
    matches
}

/// The instance's control points brought into correspondence with the reference's: for
/// each reference control point, the mean of the instance control points aligned to it.
pub fn corresponding_points(
    reference_ctrl: &[Point],
    reference_edge: &[Point],
    instance_ctrl: &[Point],
    instance_edge: &[Point],
) -> Vec<Point> {
    let dr = descriptors(reference_ctrl, reference_edge);
    let di = descriptors(instance_ctrl, instance_edge);
    align(&dr, &di)
        .into_iter()
        .map(|js| {
            if js.is_empty() {
                Point::ZERO
            } else {
                js.iter().fold(Point::ZERO, |a, &j| a + instance_ctrl[j]) / js.len() as f64
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape() -> Vec<Point> {
        (0..40)
            .map(|i| {
                let t = i as f64 / 39.0 * 5.0;
                Point::new(t.cos() * (1.0 + 0.3 * t), t.sin() * 2.0 - t * 0.2)
            })
            .collect()
    }

    #[test]
    fn invariant_to_translation_and_scale() {
        let edge = shape();
        let ctrl: Vec<Point> = edge.iter().step_by(5).copied().collect();
        let a = descriptors(&ctrl, &edge);
        let m = |p: &Point| *p * 3.7 + Point::new(-12.0, 40.0);
        let edge2: Vec<Point> = edge.iter().map(m).collect();
        let ctrl2: Vec<Point> = ctrl.iter().map(m).collect();
        let b = descriptors(&ctrl2, &edge2);
        for (x, y) in a.iter().zip(&b) {
            for (u, v) in x.iter().zip(y) {
                assert!((u - v).abs() < 1e-9);
            }
            assert!(descriptor_cost(x, y) < 1e-12);
        }
        // But not to rotation: a rotated shape has a different descriptor.
        let edge3: Vec<Point> = edge.iter().map(|p| p.rotate(1.0)).collect();
        let ctrl3: Vec<Point> = ctrl.iter().map(|p| p.rotate(1.0)).collect();
        let c = descriptors(&ctrl3, &edge3);
        assert!(descriptor_cost(&a[3], &c[3]) > 0.05);
    }

    #[test]
    fn angle_bins_match_atan2() {
        for k in 0..3600 {
            let a = (k as f64 + 0.37) / 3600.0 * std::f64::consts::TAU;
            let v = Point::new(a.cos(), a.sin()) * 2.5;
            let expect = ((a / std::f64::consts::TAU) * 12.0) as usize;
            assert_eq!(angle_bin(v), expect.min(11), "angle {a}");
        }
    }

    #[test]
    fn descriptor_has_fifty_numbers_and_a_normalized_histogram() {
        let edge = shape();
        let d = descriptors(&edge[..3], &edge);
        assert_eq!(d[0].len(), 50);
        let s: f64 = d[0][..48].iter().sum();
        assert!((s - 1.0).abs() < 1e-12);
    }

    #[test]
    fn alignment_is_identity_for_equal_shapes_and_follows_a_shift() {
        let edge = shape();
        let ctrl: Vec<Point> = edge.iter().step_by(4).copied().collect();
        let d = descriptors(&ctrl, &edge);
        let m = align(&d, &d);
        for (i, js) in m.iter().enumerate() {
            assert_eq!(js, &vec![i]);
        }
        // An instance with an extra lead-in point: reference point i maps to instance i+1.
        let mut ctrl2 = vec![ctrl[0] + Point::new(-0.5, 0.5)];
        ctrl2.extend_from_slice(&ctrl);
        let mut edge2 = vec![ctrl2[0]];
        edge2.extend_from_slice(&edge);
        let d2 = descriptors(&ctrl2, &edge2);
        let m = align(&d, &d2);
        for (i, js) in m.iter().enumerate().skip(1) {
            assert!(js.contains(&(i + 1)), "{i}: {js:?}");
        }
    }

    #[test]
    fn alignment_stays_inside_the_matrix_on_non_finite_descriptors() {
        // A 1e308 coordinate makes scales infinite and descriptors NaN: the alignment must
        // still pair every reference point with existing instance points.
        let edge = shape();
        let ctrl: Vec<Point> = edge.iter().step_by(4).copied().collect();
        let mut bad = ctrl.clone();
        bad[2] = Point::new(1e308, 3.0);
        let mut bad_edge = edge.clone();
        bad_edge[7] = Point::new(-1e308, f64::NAN);
        for (a, b) in [(&ctrl, &bad), (&bad, &ctrl), (&bad, &bad)] {
            let da = descriptors(a, &bad_edge);
            let db = descriptors(b, &edge);
            let m = align(&da, &db);
            assert_eq!(m.len(), a.len());
            assert!(m.iter().flatten().all(|&j| j < b.len()), "{m:?}");
            assert!(m.iter().all(|js| !js.is_empty()));
        }
        let p = corresponding_points(&bad, &bad_edge, &ctrl, &edge);
        assert_eq!(p.len(), bad.len());
    }
}
