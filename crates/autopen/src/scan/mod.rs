//! Learning from paper: the printable sample sheet ([`layout`], [`sheet`]), the letter-pair
//! coverage that chooses its texts ([`crate::pairs`]), and reading filled-in scans back into
//! [`crate::ink::Ink`] ([`read`]: marks and [`homography`], binarization on [`raster`]
//! integral images, [`skeleton`] thinning, stroke-graph [`trace`]-ing, then text alignment
//! by [`crate::align::scan`], with the merge of a cut letter's touching pieces into one
//! pen-down by [`crate::align::merge`]).
//! Synthetic scans and the scan-versus-tablet comparison live in the `autopen-eval` crate.
//! See `docs/scanning.md`.

pub mod homography;
pub mod layout;
pub mod raster;
pub mod read;
pub mod sheet;
pub mod skeleton;
pub mod tablet;
pub mod trace;

pub use read::{ScanOptions, ScanReport, is_image, read_scans};
