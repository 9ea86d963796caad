//! Learning from paper: the printable sample sheet ([`layout`], [`sheet`]), the letter-pair
//! coverage that chooses its texts ([`crate::pairs`]), and reading filled-in scans back into
//! [`crate::ink::Ink`] ([`read`]: marks and [`homography`], binarization on [`raster`]
//! integral images, [`skeleton`] thinning, stroke-graph [`trace`]-ing, text [`align`]-ment, and the [`merge`] of a cut letter's
//! touching pieces into one pen-down).
//! [`simulate`] makes synthetic scans for tests and benchmarks; [`roundtrip`] runs the
//! scan-versus-tablet comparison (a style learned from scanned sheets against one learned
//! from the same writer's tablet ink). See `docs/scanning.md`.

pub mod align;
pub mod homography;
pub mod layout;
pub mod merge;
pub mod raster;
pub mod read;
pub mod roundtrip;
pub mod sheet;
pub mod simulate;
pub mod skeleton;
pub mod tablet;
pub mod trace;

pub use read::{ScanOptions, ScanReport, is_image, read_scans};
