//! Plane projective maps (homographies) from four point correspondences: they undo the
//! rotation, scale and perspective of a photographed or scanned sheet.

use crate::geom::Point;
use nalgebra::{Matrix3, SMatrix, SVector};

/// `p ↦ (h·[x, y, 1])` dehomogenized.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Homography(pub Matrix3<f64>);

impl Homography {
    /// The map sending each `from[i]` to `to[i]`; `None` when three points are collinear.
    pub fn from_points(from: &[Point; 4], to: &[Point; 4]) -> Option<Self> {
        let mut a = SMatrix::<f64, 8, 8>::zeros();
        let mut b = SVector::<f64, 8>::zeros();
        for i in 0..4 {
            let (x, y) = (from[i].x, from[i].y);
            let (u, v) = (to[i].x, to[i].y);
            let r = 2 * i;
            a.row_mut(r)
                .copy_from_slice(&[x, y, 1.0, 0.0, 0.0, 0.0, -u * x, -u * y]);
            a.row_mut(r + 1)
                .copy_from_slice(&[0.0, 0.0, 0.0, x, y, 1.0, -v * x, -v * y]);
            b[r] = u;
            b[r + 1] = v;
        }
        let h = a.lu().solve(&b)?;
        if !h.iter().all(|v| v.is_finite()) {
            return None;
        }
        Some(Homography(Matrix3::new(
            h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1.0,
        )))
    }

    /// Apply the map.
    pub fn apply(&self, p: Point) -> Point {
        let m = &self.0;
        let w = m[(2, 0)] * p.x + m[(2, 1)] * p.y + m[(2, 2)];
        Point::new(
            (m[(0, 0)] * p.x + m[(0, 1)] * p.y + m[(0, 2)]) / w,
            (m[(1, 0)] * p.x + m[(1, 1)] * p.y + m[(1, 2)]) / w,
        )
    }

    /// The inverse map, if the matrix is invertible.
    pub fn inverse(&self) -> Option<Self> {
        self.0.try_inverse().map(Homography)
    }

    /// Mean local scale (output units per input unit) near `p`.
    pub fn scale_at(&self, p: Point) -> f64 {
        let o = self.apply(p);
        let dx = self.apply(p + Point::new(1.0, 0.0)).dist(o);
        let dy = self.apply(p + Point::new(0.0, 1.0)).dist(o);
        (dx * dy).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_the_four_points_and_inverts() {
        let from = [
            Point::new(0.0, 0.0),
            Point::new(10.0, 0.0),
            Point::new(10.0, 20.0),
            Point::new(0.0, 20.0),
        ];
        let to = [
            Point::new(5.0, 7.0),
            Point::new(105.0, 3.0),
            Point::new(110.0, 220.0),
            Point::new(-2.0, 200.0),
        ];
        let h = Homography::from_points(&from, &to).unwrap();
        for i in 0..4 {
            assert!(h.apply(from[i]).dist(to[i]) < 1e-9);
        }
        let inv = h.inverse().unwrap();
        let p = Point::new(3.0, 4.0);
        assert!(inv.apply(h.apply(p)).dist(p) < 1e-9);
        let line = [Point::new(0.0, 0.0); 4];
        assert!(Homography::from_points(&line, &to).is_none());
    }
}
