//! Geometry that knows nothing about letters: points, polylines, affine maps, B-splines.

pub mod bspline;
mod point;
pub mod polyline;

pub use bspline::BSpline;
pub use point::Point;
pub use polyline::{Affine, Rect};
