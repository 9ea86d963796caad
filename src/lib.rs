//! autopen learns one person's handwriting from samples and writes new text in that hand
//! with a pen plotter (after Chen, Lin, Jian, Shen, Chen, "Data-driven handwriting synthesis
//! in a conjoined manner", Computer Graphics Forum 2015).
//!
//! Data flows one way: samples are read into [`ink::Ink`], a [`style`] is trained from ink,
//! [`synth`] writes text in a style onto a page (again an `Ink`), and [`render`] / `gcode` /
//! `device` turn that page into files or plotter motion.

pub mod align;
pub mod batch;
pub mod cli;
pub mod data;
pub mod decimal;
pub mod device;
pub mod error;
pub mod eval;
pub mod fleet;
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
