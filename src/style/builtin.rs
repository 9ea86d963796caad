//! The built-in style, embedded in the binary: trained with `autopen train` from the UNIPEN
//! kai writer `scoh` (isolated characters and joined words), with digits and punctuation
//! from the UNIPEN art writer `writer01` fitted to scoh's size and slant. The data are
//! CC BY 4.0 (UNIPEN train_r01_v07; see the README for the full credit). How it is rebuilt:
//! `examples/build_builtin_style.rs`.

use super::Style;
use crate::error::Result;
use std::path::Path;

/// The name `--style` uses for it.
pub const NAME: &str = "builtin";

/// The style file, as committed under `config/styles/`.
pub const JSON: &str = include_str!("../../config/styles/builtin.json");

/// The built-in style.
pub fn style() -> Result<Style> {
    Style::from_json(JSON, Path::new("config/styles/builtin.json"))
}
