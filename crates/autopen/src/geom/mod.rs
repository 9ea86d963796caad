//! Geometry that knows nothing about letters: points, polylines, affine maps, B-splines,
//! and an `atan2` for inner loops.

pub mod angle;
pub mod bspline;
mod point;
pub mod polyline;

pub use bspline::BSpline;
pub use point::Point;
pub use polyline::{Affine, Rect};
