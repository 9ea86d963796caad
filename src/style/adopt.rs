//! Completing a style with characters of another writer (digits and punctuation for a writer
//! whose samples have none), fitted to the receiving writer's hand: models are already in
//! x-heights, so sizes agree; the slant is matched by shearing the donor's shapes. What no
//! writer wrote at all can come from glyphs drawn by hand ([`DrawnGlyphs`]).

use super::model::{ModelOptions, Variant, build_variant};
use super::samples::{Context, Instance};
use super::{Source, Style};
use crate::error::{Error, Result};
use crate::geom::Point;
use crate::geom::polyline::bounds;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Shear a point so that its slant increases by `t = tan(Δ)` (y down: the top moves right).
fn shear(p: Point, t: f64) -> Point {
    Point::new(p.x - p.y * t, p.y)
}

/// Shear a variant's reference, mean and modes by `t = tan(Δ)` ([`shear`]).
fn shear_variant(v: &mut Variant, t: f64) {
    for p in &mut v.reference {
        *p = shear(*p, t);
    }
    let shear_flat = |vals: &mut Vec<f64>| {
        for k in 0..vals.len() / 2 {
            let q = shear(Point::new(vals[2 * k], vals[2 * k + 1]), t);
            vals[2 * k] = q.x;
            vals[2 * k + 1] = q.y;
        }
    };
    shear_flat(&mut v.mean);
    for mode in &mut v.modes {
        shear_flat(mode);
    }
}

/// Copy the models of `chars` that `style` lacks from `donor`, sheared from the donor's slant
/// to the style's, with their start/finish groups; record where they came from. Returns the
/// characters adopted.
pub fn adopt(style: &mut Style, donor: &Style, chars: &str) -> Vec<char> {
    let t = (style.layout.slant_deg - donor.layout.slant_deg)
        .to_radians()
        .tan();
    let mut adopted = Vec::new();
    for c in chars.chars() {
        if style.has(c) {
            continue;
        }
        let Some(model) = donor.char_model(c) else {
            continue;
        };
        let mut m = model.clone();
        for v in &mut m.variants {
            shear_variant(v, t);
        }
        m.source = donor.writer.clone();
        let key = c.to_string();
        if let Some(g) = donor.cursive.start_group.get(&key) {
            style.cursive.start_group.insert(key.clone(), *g);
        }
        if let Some(g) = donor.cursive.finish_group.get(&key) {
            style.cursive.finish_group.insert(key.clone(), *g);
        }
        style.chars.insert(key, m);
        adopted.push(c);
    }
    if !adopted.is_empty() {
        let characters: String = adopted.iter().collect();
        let dataset = donor
            .sources
            .first()
            .map_or_else(|| "unknown".to_string(), |s| s.dataset.clone());
        let license = donor
            .sources
            .first()
            .map_or_else(|| "unknown".to_string(), |s| s.license.clone());
        style.sources.push(Source {
            writer: donor.writer.clone(),
            dataset,
            license,
            characters,
        });
    }
    adopted
}

/// One piece of a derived character: a component (or all) of another character's most
/// frequent variant, moved by an affine map.
#[derive(Clone, Debug)]
pub struct Part {
    /// The character it is taken from (already in the style).
    pub from: char,
    /// Which pen-down component (`None`: all of them).
    pub component: Option<usize>,
    /// Where it goes (style units).
    pub map: crate::geom::Affine,
}

/// Build a character the donor never wrote from pieces of characters it did (a comma from
/// the tail of a semicolon, a double quote from two single ones), recording how. Parts from
/// one variant keep its modes of variation; parts from several give one shape, which varies
/// by the writer's general spread ([`super::spread::lend`]).
/// Returns false (and changes nothing) when a part's source is missing or the style already
/// has the character.
pub fn derive(style: &mut Style, c: char, parts: &[Part], source: &str) -> bool {
    use super::model::{Origin, Variant};
    if style.has(c) || parts.is_empty() {
        return false;
    }
    let mut pieces = Vec::new();
    for part in parts {
        let Some(v) = style.char_model(part.from).and_then(|m| m.variants.first()) else {
            return false;
        };
        let comps: Vec<usize> = match part.component {
            Some(k) if k < v.ctrl_counts.len() => vec![k],
            Some(_) => return false,
            None => (0..v.ctrl_counts.len()).collect(),
        };
        pieces.push((part, v.clone(), comps));
    }
    let same_source = pieces.iter().all(|(p, _, _)| p.from == pieces[0].0.from);
    let r = if same_source {
        pieces[0].1.modes.len()
    } else {
        0
    };
    let mut out = Variant {
        origin: Origin::Isolated,
        count: pieces[0].1.count,
        ctrl_counts: Vec::new(),
        delayed: Vec::new(),
        reference: Vec::new(),
        mean: Vec::new(),
        modes: vec![Vec::new(); r],
        variances: if same_source {
            pieces[0].1.variances.clone()
        } else {
            Vec::new()
        },
        explained: if same_source {
            pieces[0].1.explained
        } else {
            1.0
        },
        coords: if same_source {
            pieces[0].1.coords.clone()
        } else {
            Vec::new()
        },
        fit_rms: pieces[0].1.fit_rms,
        padding: pieces[0].1.padding,
        lent_modes: if same_source {
            pieces[0].1.lent_modes
        } else {
            0
        },
    };
    for (part, v, comps) in &pieces {
        for &k in comps {
            let range = v.component_range(k);
            out.ctrl_counts.push(range.len());
            out.delayed.push(false);
            for i in range {
                let mut p = v.reference[i];
                let mut d = Point::new(v.mean[2 * i], v.mean[2 * i + 1]);
                if !same_source {
                    // A fixed shape: fold the mean into the reference.
                    p += d;
                    d = Point::ZERO;
                }
                out.reference.push(part.map.apply(p));
                let md = part.map.apply_vector(d);
                out.mean.push(md.x);
                out.mean.push(md.y);
                for (j, mode) in v.modes.iter().enumerate().take(r) {
                    let g = part
                        .map
                        .apply_vector(Point::new(mode[2 * i], mode[2 * i + 1]));
                    out.modes[j].push(g.x);
                    out.modes[j].push(g.y);
                }
            }
        }
    }
    if r == 0 {
        // A fixed shape would be written the same every time: it varies as the hand does.
        let spread = super::spread::measure(style.chars.values().flat_map(|m| &m.variants))
            .unwrap_or(super::spread::DEFAULT);
        super::spread::lend(&mut out, &spread);
    }
    let key = c.to_string();
    style.chars.insert(
        key,
        super::CharModel {
            variants: vec![out],
            source: source.to_string(),
        },
    );
    true
}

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

impl DrawnGlyphs {
    /// Read a drawn-glyphs file; errors name the file and line.
    pub fn load(path: &Path) -> Result<DrawnGlyphs> {
        let text = crate::error::read_text(path)?;
        let drawn: DrawnGlyphs =
            serde_json::from_str(&text).map_err(|e| Error::parse(path, e.line(), e.to_string()))?;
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
        }
        Ok(drawn)
    }
}

/// Model the drawn characters the style lacks, as training models isolated characters
/// (B-spline fit, correspondence, PCA over the instances), sheared to the style's slant,
/// and credit the drawer. Returns the characters added.
pub fn add_drawn(style: &mut Style, drawn: &DrawnGlyphs, opts: &ModelOptions) -> Vec<char> {
    let t = style.layout.slant_deg.to_radians().tan();
    let mut added = Vec::new();
    for (key, insts) in &drawn.glyphs {
        let Some(c) = key.chars().next() else {
            continue;
        };
        if style.has(c) {
            continue;
        }
        let instances: Vec<Instance> = insts
            .iter()
            .map(|strokes| {
                // Instances are centred on their box, as training centres them.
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
                    origin: drawn.writer.clone(),
                }
            })
            .collect();
        let refs: Vec<&Instance> = instances.iter().collect();
        let mut v = build_variant(&refs, opts);
        shear_variant(&mut v, t);
        style.chars.insert(
            key.clone(),
            super::CharModel {
                variants: vec![v],
                source: drawn.writer.clone(),
            },
        );
        added.push(c);
    }
    if !added.is_empty() {
        style.sources.push(Source {
            writer: drawn.writer.clone(),
            dataset: "drawn by hand (config/styles/drawn.json)".into(),
            license: drawn.license.clone(),
            characters: added.iter().collect(),
        });
    }
    added
}

#[cfg(test)]
mod tests {
    use super::*;

    fn committed() -> DrawnGlyphs {
        DrawnGlyphs::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("config/styles/drawn.json"))
            .expect("the committed drawn glyphs load")
    }

    #[test]
    fn drawn_ampersand_becomes_a_model_with_variation_and_credit() {
        let drawn = committed();
        let mut style = crate::style::builtin::style().expect("built-in style");
        style.chars.remove("&");
        style.sources.retain(|s| s.characters != "&");
        style.layout.slant_deg = 10.0;
        let added = add_drawn(&mut style, &drawn, &ModelOptions::default());
        assert_eq!(added, vec!['&']);
        let m = style.char_model('&').expect("modelled");
        let v = &m.variants[0];
        assert_eq!(v.count, 4);
        assert!(!v.modes.is_empty() && v.variances.iter().any(|&l| l > 0.0));
        // Sheared to the style's slant: the top leans right of the bottom.
        let ctrl = v.mean_control_points();
        let shape: Vec<Point> = v
            .splines(&ctrl)
            .iter()
            .flat_map(|s| s.sample_step(0.02))
            .collect();
        let b = bounds(&shape);
        assert!(b.height() > 1.4 && b.height() < 1.8, "{b:?}");
        let top = shape.iter().min_by(|a, b| a.y.total_cmp(&b.y)).unwrap();
        let drawn_top_x = 0.45 - 0.5; // the upright top loop sits just left of the centre
        assert!(top.x > drawn_top_x, "{top:?}");
        assert!(style.sources.iter().any(|s| s.characters == "&"));
        // A style that has the character keeps its own.
        assert!(add_drawn(&mut style, &drawn, &ModelOptions::default()).is_empty());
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
        std::fs::remove_dir_all(&dir).ok();
    }
}
