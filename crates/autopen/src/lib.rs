//! autopen learns one person's handwriting from samples and writes new text in that hand
//! with a pen plotter (after Chen, Lin, Jian, Shen, Chen, "Data-driven handwriting synthesis
//! in a conjoined manner", Computer Graphics Forum 2015).
//!
//! Data flows one way: samples are read into [`ink::Ink`], a [`style`] is trained from ink,
//! [`synth`] writes text in a style onto a page (again an `Ink`), and [`render`] / `gcode` /
//! `device` turn that page into files or plotter motion.
//!
//! This crate is the core: synchronous, with no command-line parser, async runtime or
//! server client in its dependencies, so it can be embedded. The `autopen` command line,
//! the plotter fleet (`autopen-fleet`) and the measurements (`autopen-eval`) are crates of
//! their own beside it.

pub mod align;
pub mod batch;
pub mod decimal;
pub mod device;
pub mod error;
pub mod gcode;
pub mod geom;
pub mod ink;
pub mod job;
pub mod machine;
pub mod pairs;
pub mod render;
pub mod scan;
pub mod style;
pub mod synth;

pub use error::{Error, Result};

// The unit tests that need a real writer use the test helpers of `autopen-eval`, compiled
// into this crate's tests only (they name the core as `autopen`, as every other crate does).
#[cfg(test)]
extern crate self as autopen;
#[cfg(test)]
#[path = "../../autopen-eval/src/data.rs"]
pub(crate) mod data;
