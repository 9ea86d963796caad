//! One new character shape from its morphable model (Chen et al. 2015, Eq. 6):
//! `ĉ = c_ref + μ + Φ_r α̂`, `α̂ = α + δ`, `δ_j ~ N(0, √λ_j / 3)`, where `α` is the shape
//! parameter vector of one of the writer's own instances (chosen at random, drawn most of the
//! way to the mean) — so the new
//! shape stays inside the writer's variation without ever copying a sample.

use crate::geom::{BSpline, Point};
use crate::style::model::{Origin, Variant};
use crate::style::{CharModel, Style};
use rand::{Rng, RngExt};
use rand_distr::{Distribution, Normal};

/// A sampled character: which variant, its shape parameters, and its control points
/// (style units: baseline y = 0, x-height 1, y down, x relative to the instance's centre).
#[derive(Clone, Debug)]
pub struct Glyph {
    /// The character.
    pub ch: char,
    /// Index of the variant in the character model.
    pub variant: usize,
    /// Shape parameters α̂.
    pub alpha: Vec<f64>,
    /// Control points, all components concatenated.
    pub ctrl: Vec<Point>,
}

/// Where a glyph will be used: variants written inside words are preferred for words.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Use {
    /// A letter inside a word of two or more characters.
    InWord,
    /// A character standing alone.
    Alone,
}

pub use crate::style::spread::MIN_VARIANT_COUNT;

/// Whether variant `k` of `ch` in `style` is built from at least [`MIN_VARIANT_COUNT`]
/// instances, so that it varies by its own modes rather than only by the hand's general
/// variation it borrows (false when there is no such variant).
pub fn is_modelled(style: &Style, ch: char, k: usize) -> bool {
    style
        .char_model(ch)
        .and_then(|m| m.variants.get(k))
        .is_some_and(|v| v.count >= MIN_VARIANT_COUNT)
}

/// Pick a variant with the writer's own frequency, among those that suit the use and are
/// built from at least [`MIN_VARIANT_COUNT`] instances; dropping first the count (a letter
/// as the writer writes it inside words, even from few samples, is closer to their words
/// than an isolated one) and then the use when no variant meets both. A character the
/// writer never wrote inside a word (a kai writer's capitals) takes, inside words, the
/// form of the writer's printed session when there is one: of the forms they wrote alone,
/// the one that reads (a cursive-session capital D is a loop that reads as a 2).
pub fn choose_variant<R: Rng + ?Sized>(model: &CharModel, usage: Use, rng: &mut R) -> usize {
    let in_words = model.variants.iter().any(|v| v.origin == Origin::Word);
    let suits = |v: &Variant| match usage {
        Use::InWord if in_words => v.origin == Origin::Word,
        Use::InWord => v.origin == Origin::Printed,
        Use::Alone => true,
    };
    let modelled = |v: &Variant| v.count >= MIN_VARIANT_COUNT;
    let tests: [&dyn Fn(&Variant) -> bool; 4] =
        [&|v| suits(v) && modelled(v), &suits, &modelled, &|_| true];
    let pool: Vec<usize> = tests
        .iter()
        .map(|t| {
            (0..model.variants.len())
                .filter(|&i| t(&model.variants[i]))
                .collect::<Vec<_>>()
        })
        .find(|p| !p.is_empty())
        .unwrap_or_default();
    let total: usize = pool.iter().map(|&i| model.variants[i].count.max(1)).sum();
    let mut pick = rng.random_range(0..total.max(1));
    for &i in &pool {
        let w = model.variants[i].count.max(1);
        if pick < w {
            return i;
        }
        pick -= w;
    }
    pool.first().copied().unwrap_or(0)
}

/// How much of a chosen instance's deviation from the mean a new shape keeps, in a style
/// that does not say ([`Style::instance_weight`]): the built-in hands, which read well.
pub const INSTANCE_WEIGHT: f64 = 0.2;

/// Sample shape parameters for a variant: a random instance's α plus δ ~ N(0, √λ/3).
/// `weight` is the share of the instance's deviation kept ([`Style::instance_weight`]).
pub fn sample_alpha<R: Rng + ?Sized>(v: &Variant, weight: f64, rng: &mut R) -> Vec<f64> {
    let base: Vec<f64> = if v.coords.is_empty() {
        vec![0.0; v.modes.len()]
    } else {
        // The α of Eq. 6 (ours): a random instance's parameters, drawn most of the way towards
        // the model mean. The mean alone would write one shape again and again; a full
        // instance carries that sample's accidents (and the baseline errors of its word) into
        // every copy. 0.2 measured closest to the writers' held-out words (examples/
        // faithfulness.rs; 0.5 and 1.0 were further).
        v.coords[rng.random_range(0..v.coords.len())]
            .iter()
            .map(|a| weight * a)
            .collect()
    };
    base.iter()
        .zip(&v.variances)
        .map(|(a, lambda)| {
            let sd = lambda.max(0.0).sqrt() / 3.0;
            let d = Normal::new(0.0, sd).map_or(0.0, |n| n.sample(rng));
            a + d
        })
        .collect()
}

/// Sample a new glyph of `ch` from the style (None when the style lacks it).
pub fn sample<R: Rng + ?Sized>(style: &Style, ch: char, usage: Use, rng: &mut R) -> Option<Glyph> {
    let model = style.char_model(ch)?;
    if model.variants.is_empty() {
        return None;
    }
    let variant = choose_variant(model, usage, rng);
    sample_variant(style, ch, variant, rng)
}

/// Sample a new glyph of `ch` from its variant `variant` (None when there is no such
/// variant): for a letter whose form is dictated by its context, such as a join.
pub fn sample_variant<R: Rng + ?Sized>(
    style: &Style,
    ch: char,
    variant: usize,
    rng: &mut R,
) -> Option<Glyph> {
    let v = style.char_model(ch)?.variants.get(variant)?;
    let weight = style.instance_weight.unwrap_or(INSTANCE_WEIGHT);
    let alpha = sample_alpha(v, weight, rng);
    let ctrl = v.control_points(&alpha);
    Some(Glyph {
        ch,
        variant,
        alpha,
        ctrl,
    })
}

impl Glyph {
    /// The glyph's splines, one per pen-down component.
    pub fn splines(&self, v: &Variant) -> Vec<BSpline> {
        v.splines(&self.ctrl)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn a_capital_never_written_in_words_takes_the_printed_form_inside_words() {
        let hand = crate::style::builtin::load("cursive").expect("the cursive hand");
        let mut m = hand.char_model('D').expect("a D").clone();
        let first = m.variants[0].clone();
        let with = |origin: Origin| Variant {
            origin,
            count: 6,
            ..first.clone()
        };
        m.variants = vec![with(Origin::Cursive), with(Origin::Printed)];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..50 {
            assert_eq!(choose_variant(&m, Use::InWord, &mut rng), 1);
        }
        // Alone, both of the writer's forms are written, with their frequencies.
        let alone: std::collections::BTreeSet<usize> = (0..50)
            .map(|_| choose_variant(&m, Use::Alone, &mut rng))
            .collect();
        assert_eq!(alone.len(), 2);
        // A letter the writer wrote inside words keeps its in-word form.
        m.variants.push(with(Origin::Word));
        assert_eq!(choose_variant(&m, Use::InWord, &mut rng), 2);
    }
}
