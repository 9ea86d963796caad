//! Completing a style with characters of another writer (digits and punctuation for a writer
//! whose samples have none), fitted to the receiving writer's hand: models are already in
//! x-heights, so sizes agree; the slant is matched by shearing the donor's shapes.

use super::{Source, Style};
use crate::geom::Point;

/// Shear a point so that its slant increases by `t = tan(Δ)` (y down: the top moves right).
fn shear(p: Point, t: f64) -> Point {
    Point::new(p.x - p.y * t, p.y)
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
/// one variant keep its modes of variation; parts from several give a fixed shape.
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
