//! Characters no writer in the data wrote (the built-in hands' `&`), drawn by hand as
//! point lists (`config/styles/drawn.json`) and modelled like isolated samples, as a style
//! of their own: [`DrawnGlyphs::to_style`]. Other styles borrow from it like from any
//! hand ([`super::borrow::complete`]), fitted to their own slant and proportions.

use super::model::{ModelOptions, build_variant};
use super::samples::{Context, Instance};
use super::{Source, Style};
use crate::error::{Error, Result};
use crate::geom::Point;
use crate::geom::polyline::bounds;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Characters drawn by hand as point lists, for those no writer in the data wrote (the
/// built-in style's `&`): `config/styles/drawn.json`. Shapes are upright, in style units
/// (baseline y = 0, x-height 1, y down); every character has a few instances, so that its
/// model has variation like a learned one.
#[derive(Clone, Debug, Deserialize)]
pub struct DrawnGlyphs {
    /// Who drew them (credited in the style's sources).
    pub writer: String,
    /// Their license.
    pub license: String,
    /// Per character, its instances, each a list of pen-down strokes.
    pub glyphs: BTreeMap<String, Vec<Vec<Vec<Point>>>>,
}

/// Largest coordinate of a drawn point, x-heights.
const MAX_DRAWN: f64 = 100.0;

impl DrawnGlyphs {
    /// Read a drawn-glyphs file; errors name the file and line.
    pub fn load(path: &Path) -> Result<DrawnGlyphs> {
        DrawnGlyphs::from_json(&crate::error::read_text(path)?, path)
    }

    /// The committed drawn glyphs (`config/styles/drawn.json`), embedded in the binary:
    /// every style borrows from them the characters no writer wrote
    /// ([`super::compose::DRAWN`]).
    pub fn builtin() -> Result<DrawnGlyphs> {
        DrawnGlyphs::from_json(
            include_str!("../../../../config/styles/drawn.json"),
            Path::new("config/styles/drawn.json"),
        )
    }

    /// Parse and check drawn glyphs; `path` names them in errors.
    pub fn from_json(text: &str, path: &Path) -> Result<DrawnGlyphs> {
        let drawn: DrawnGlyphs =
            serde_json::from_str(text).map_err(|e| Error::parse(path, e.line(), e.to_string()))?;
        for (c, insts) in &drawn.glyphs {
            let bad = c.chars().count() != 1
                || insts.is_empty()
                || insts
                    .iter()
                    .any(|i| i.is_empty() || i.iter().any(|s| s.len() < 2));
            if bad {
                return Err(Error::parse(
                    path,
                    0,
                    format!(
                        "glyph {c:?}: one character, with instances of strokes of at least 2 points"
                    ),
                ));
            }
            // Shapes are in x-heights: a point beyond this is a corrupt number, and would
            // overflow the model's fit into infinities.
            let far = insts
                .iter()
                .flatten()
                .flatten()
                .find(|p| !(p.x.abs() <= MAX_DRAWN && p.y.abs() <= MAX_DRAWN));
            if let Some(p) = far {
                return Err(Error::parse(
                    path,
                    0,
                    format!(
                        "glyph {c:?}: point ({}, {}) is not finite or beyond ±{MAX_DRAWN} x-heights",
                        crate::error::show_number(p.x),
                        crate::error::show_number(p.y)
                    ),
                ));
            }
        }
        Ok(drawn)
    }
}

impl DrawnGlyphs {
    /// The drawn characters as a style of their own (named "drawn"): each modelled as
    /// training models isolated characters (B-spline fit, correspondence, PCA over the
    /// instances), upright (slant 0), crediting the drawer.
    pub fn to_style(&self, opts: &ModelOptions) -> Style {
        let mut style = Style::empty("drawn", &self.writer);
        style.layout.slant_deg = 0.0;
        for (key, insts) in &self.glyphs {
            let Some(c) = key.chars().next() else {
                continue;
            };
            let instances: Vec<Instance> = insts
                .iter()
                .map(|strokes| self.instance(c, strokes))
                .collect();
            let refs: Vec<&Instance> = instances.iter().collect();
            let v = build_variant(&refs, opts);
            style.chars.insert(
                key.clone(),
                super::CharModel {
                    variants: vec![v],
                    source: self.writer.clone(),
                    borrowed: None,
                    composed: None,
                },
            );
        }
        style.sources.push(Source {
            writer: self.writer.clone(),
            dataset: "drawn by hand (config/styles/drawn.json)".into(),
            license: self.license.clone(),
            characters: self.glyphs.keys().map(String::as_str).collect(),
        });
        style
    }

    /// One drawn instance as a training instance, centred on its box as training centres
    /// isolated characters.
    fn instance(&self, c: char, strokes: &[Vec<Point>]) -> Instance {
        let cx = bounds(strokes.iter().flatten()).center().x;
        let components: Vec<Vec<Point>> = strokes
            .iter()
            .map(|s| s.iter().map(|p| Point::new(p.x - cx, p.y)).collect())
            .collect();
        Instance {
            ch: c,
            context: Context::Isolated(None),
            delayed: vec![false; components.len()],
            start: components[0][0],
            finish: *components[components.len() - 1]
                .last()
                .unwrap_or(&components[0][0]),
            components,
            origin: self.writer.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn committed() -> DrawnGlyphs {
        DrawnGlyphs::load(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/styles/drawn.json"),
        )
        .expect("the committed drawn glyphs load")
    }

    #[test]
    fn drawn_ampersand_becomes_a_model_with_variation_that_styles_borrow() {
        let drawn = committed().to_style(&ModelOptions::default());
        let m = drawn.char_model('&').expect("modelled");
        let v = &m.variants[0];
        assert_eq!(v.count, 4);
        assert!(!v.modes.is_empty() && v.variances.iter().any(|&l| l > 0.0));
        assert!(drawn.sources.iter().any(|s| s.characters.contains('&')));
        let mut style = crate::style::builtin::style().expect("built-in style");
        style.chars.remove("&");
        style.layout.slant_deg = 10.0;
        let added = crate::style::borrow::complete(&mut style, &[&drawn], &['&']);
        assert_eq!(added, vec!['&']);
        // Sheared to the style's slant: the top leans right of the bottom.
        let v = &style.char_model('&').expect("borrowed").variants[0];
        let shape: Vec<Point> = v
            .splines(&v.mean_control_points())
            .iter()
            .flat_map(|s| s.sample_step(0.02))
            .collect();
        let b = bounds(&shape);
        assert!(b.height() > 1.3 && b.height() < 2.0, "{b:?}");
        let top = shape.iter().min_by(|a, b| a.y.total_cmp(&b.y)).unwrap();
        let drawn_top_x = 0.45 - 0.5; // the upright top loop sits just left of the centre
        assert!(top.x > drawn_top_x, "{top:?}");
        assert!(style.sources.iter().any(|s| s.characters.contains('&')));
        // A style that has the character keeps its own.
        assert!(crate::style::borrow::complete(&mut style, &[&drawn], &['&']).is_empty());
    }

    #[test]
    fn bad_drawn_files_name_the_file() {
        let dir = std::env::temp_dir().join(format!("autopen-drawn-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("bad.json");
        std::fs::write(&f, "{\n \"writer\": \"x\",\n \"license\": 3\n}\n").unwrap();
        let e = DrawnGlyphs::load(&f).unwrap_err().to_string();
        assert!(e.contains("bad.json") && e.contains(":3"), "{e}");
        std::fs::write(
            &f,
            r#"{"writer":"x","license":"y","glyphs":{"ab":[[[[0,0],[1,1]]]]}}"#,
        )
        .unwrap();
        let e = DrawnGlyphs::load(&f).unwrap_err().to_string();
        assert!(e.contains("\"ab\""), "{e}");
        std::fs::write(
            &f,
            r#"{"writer":"x","license":"y","glyphs":{"a":[[[[0,0],[1e308,1]]]]}}"#,
        )
        .unwrap();
        let e = DrawnGlyphs::load(&f).unwrap_err().to_string();
        assert!(e.contains("bad.json: glyph \"a\": point (1e308, 1)"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
