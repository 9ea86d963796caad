//! Realism: can a linear classifier tell synthesized letters from the writer's own
//! (issue 15, item 6)?
//!
//! Every in-word letter becomes a feature vector ([`features`]): its pen path (strokes in
//! writing order) centred on its box, in its word's x-heights, resampled to [`PATH_POINTS`]
//! points by arc length (64 numbers), its stroke count, the log of its box's aspect ratio,
//! and a one-hot of the character. A logistic regression (features standardized on the
//! training folds, L2 penalty with C = 1, through `linfa-logistic`) is trained to tell the
//! writer's held-back real letters from synthesized letters of the same words; its 5-fold
//! stratified cross-validated ROC AUC is the figure ([`cross_validated`]). 0.5 means the
//! classifier cannot tell them apart; the same measure between the writer's training
//! letters and the held-back ones is the floor (what a second real sample of the same
//! writer scores).

use autopen::error::{Error, Result};
use autopen::geom::Point;
use autopen::geom::polyline::{bounds, resample_count};
use autopen::ink::Ink;
use autopen::style::samples::{Context, extract};
use linfa::prelude::*;
use linfa_logistic::LogisticRegression;
use ndarray::{Array1, Array2};
use std::collections::BTreeMap;

/// Points of the resampled pen path.
pub const PATH_POINTS: usize = 32;
/// Folds of the cross-validation.
pub const FOLDS: usize = 5;
/// The L2 penalty: linfa's `alpha` is 1 / C of the usual formulation (C = 1).
const ALPHA: f64 = 1.0;
/// Fewest letters of each kind a character needs for its own AUC to be reported.
const MIN_PER_CHAR: usize = 8;

/// One letter as the classifier sees it: its character and its pen-down strokes in writing
/// order, in its word's frame (style units: x-height 1, y down).
#[derive(Clone, Debug)]
pub struct Letter {
    /// The character.
    pub ch: char,
    /// Its strokes.
    pub strokes: Vec<Vec<Point>>,
}

/// Which features a model sees ([`features`] lays them out in this order).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FeatureSet {
    /// Everything.
    All,
    /// The resampled pen path alone.
    Shape,
    /// The stroke count alone.
    Strokes,
    /// The aspect ratio alone.
    Aspect,
}

impl FeatureSet {
    /// The columns of the set among `n` features (the shape first, then the stroke count,
    /// the aspect ratio and the one-hot).
    fn columns(self, n: usize) -> Vec<usize> {
        let shape = 2 * PATH_POINTS;
        match self {
            FeatureSet::All => (0..n).collect(),
            FeatureSet::Shape => (0..shape).collect(),
            FeatureSet::Strokes => vec![shape],
            FeatureSet::Aspect => vec![shape + 1],
        }
    }

    /// Its name in reports.
    pub fn name(self) -> &'static str {
        match self {
            FeatureSet::All => "all",
            FeatureSet::Shape => "shape",
            FeatureSet::Strokes => "strokes",
            FeatureSet::Aspect => "aspect",
        }
    }
}

/// The feature vector of a letter: the pen path, centred on the box, resampled to
/// [`PATH_POINTS`] points (x, y interleaved), the stroke count, the log aspect ratio (width
/// over height, each at least 0.05 x-height), then a one-hot of the character among
/// `alphabet` (all zeros when it is not in it). `None` for a letter without ink.
pub fn features(l: &Letter, alphabet: &[char]) -> Option<Vec<f64>> {
    let path: Vec<Point> = l.strokes.iter().flatten().copied().collect();
    if path.len() < 2 {
        return None;
    }
    let b = bounds(&path);
    let c = b.center();
    let centred: Vec<Point> = path.iter().map(|&p| p - c).collect();
    let mut f: Vec<f64> = resample_count(&centred, PATH_POINTS)
        .iter()
        .flat_map(|p| [p.x, p.y])
        .collect();
    f.resize(2 * PATH_POINTS, 0.0);
    f.push(l.strokes.iter().filter(|s| !s.is_empty()).count() as f64);
    f.push((b.width().max(0.05) / b.height().max(0.05)).ln());
    f.extend(alphabet.iter().map(|&a| f64::from(u8::from(a == l.ch))));
    Some(f)
}

/// The ROC AUC of scores: the probability that a positive outscores a negative, ties
/// counting half (Mann–Whitney). 0.5 when either side is empty.
pub fn auc(positive: &[f64], negative: &[f64]) -> f64 {
    if positive.is_empty() || negative.is_empty() {
        return 0.5;
    }
    let mut all: Vec<(f64, bool)> = positive
        .iter()
        .map(|&s| (s, true))
        .chain(negative.iter().map(|&s| (s, false)))
        .collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Average ranks over ties, then the rank-sum statistic.
    let mut rank_sum = 0.0;
    let mut i = 0;
    while i < all.len() {
        let mut j = i;
        while j + 1 < all.len() && all[j + 1].0 == all[i].0 {
            j += 1;
        }
        let rank = 0.5 * ((i + 1) + (j + 1)) as f64;
        rank_sum += rank * all[i..=j].iter().filter(|x| x.1).count() as f64;
        i = j + 1;
    }
    let (np, nn) = (positive.len() as f64, negative.len() as f64);
    (rank_sum - np * (np + 1.0) / 2.0) / (np * nn)
}

/// Out-of-fold scores of a cross-validated classifier, with the figures drawn from them.
#[derive(Clone, Debug, Default)]
pub struct CrossValidated {
    /// The score (probability of being positive) of every positive, out of its fold.
    pub positive: Vec<f64>,
    /// The same for every negative.
    pub negative: Vec<f64>,
}

impl CrossValidated {
    /// The ROC AUC of the pooled out-of-fold scores.
    pub fn auc(&self) -> f64 {
        auc(&self.positive, &self.negative)
    }
}

/// The fold of each of `n` items: a fixed shuffle (so that the order the letters came in,
/// word by word, does not line up with the folds), then round robin; each class is
/// assigned on its own, which stratifies the folds.
fn folds_of(n: usize, salt: u64) -> Vec<usize> {
    use rand::SeedableRng;
    use rand::seq::SliceRandom;
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(0x5eed ^ salt));
    let mut fold = vec![0; n];
    for (k, &i) in order.iter().enumerate() {
        fold[i] = k % FOLDS;
    }
    fold
}

/// Standardize columns by the training rows' mean and deviation (a constant column
/// becomes zero).
fn standardize(train: &mut Array2<f64>, test: &mut Array2<f64>) {
    for j in 0..train.ncols() {
        let col = train.column(j);
        let n = col.len().max(1) as f64;
        let mean = col.sum() / n;
        let var = col.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        let sd = if var > 1e-18 { var.sqrt() } else { 1.0 };
        train.column_mut(j).mapv_inplace(|x| (x - mean) / sd);
        test.column_mut(j).mapv_inplace(|x| (x - mean) / sd);
    }
}

/// Rows `idx` of feature vectors, restricted to `cols`.
fn matrix(rows: &[&Vec<f64>], cols: &[usize]) -> Array2<f64> {
    Array2::from_shape_fn((rows.len(), cols.len()), |(i, j)| rows[i][cols[j]])
}

/// A [`FOLDS`]-fold stratified cross-validation of an L2 logistic regression (C = 1) that
/// tells `positive` feature vectors from `negative` ones, on the columns of `set`.
pub fn cross_validated(
    positive: &[Vec<f64>],
    negative: &[Vec<f64>],
    set: FeatureSet,
) -> Result<CrossValidated> {
    let n = positive.first().or(negative.first()).map_or(0, Vec::len);
    let cols = set.columns(n);
    let fold_p = folds_of(positive.len(), 1);
    let fold_n = folds_of(negative.len(), 2);
    let mut out = CrossValidated {
        positive: vec![0.5; positive.len()],
        negative: vec![0.5; negative.len()],
    };
    for k in 0..FOLDS {
        let pick = |v: &'_ [Vec<f64>], folds: &[usize], test: bool| -> Vec<usize> {
            (0..v.len()).filter(|&i| (folds[i] == k) == test).collect()
        };
        let (train_p, test_p) = (
            pick(positive, &fold_p, false),
            pick(positive, &fold_p, true),
        );
        let (train_n, test_n) = (
            pick(negative, &fold_n, false),
            pick(negative, &fold_n, true),
        );
        if train_p.is_empty() || train_n.is_empty() || (test_p.is_empty() && test_n.is_empty()) {
            continue;
        }
        let train_rows: Vec<&Vec<f64>> = train_p
            .iter()
            .map(|&i| &positive[i])
            .chain(train_n.iter().map(|&i| &negative[i]))
            .collect();
        let test_rows: Vec<&Vec<f64>> = test_p
            .iter()
            .map(|&i| &positive[i])
            .chain(test_n.iter().map(|&i| &negative[i]))
            .collect();
        let mut x = matrix(&train_rows, &cols);
        let mut xt = matrix(&test_rows, &cols);
        standardize(&mut x, &mut xt);
        let y: Array1<bool> = train_p
            .iter()
            .map(|_| true)
            .chain(train_n.iter().map(|_| false))
            .collect();
        let model = LogisticRegression::default()
            .alpha(ALPHA)
            .max_iterations(200)
            .fit(&Dataset::new(x, y))
            .map_err(|e| Error::Invalid(format!("the realism classifier did not fit: {e}")))?;
        let p = model.predict_probabilities(&xt);
        // The probabilities are of the larger class of the training fold.
        let of_positive = model.labels().pos.class;
        for (r, &i) in test_p.iter().chain(&test_n).enumerate() {
            let s = if of_positive { p[r] } else { 1.0 - p[r] };
            if r < test_p.len() {
                out.positive[i] = s;
            } else {
                out.negative[i] = s;
            }
        }
    }
    Ok(out)
}

/// The in-word letters of some ink (as training extracts them, in word frames).
pub fn word_letters(inks: &[Ink]) -> Vec<Letter> {
    extract(inks)
        .instances
        .into_iter()
        .filter(|i| i.context == Context::Word)
        .map(|i| Letter {
            ch: i.ch,
            strokes: i.components,
        })
        .collect()
}

/// How well one kind of letters can be told from another.
#[derive(Clone, Debug)]
pub struct Separation {
    /// Letters of each kind (positive, negative).
    pub counts: (usize, usize),
    /// The cross-validated AUC on all features.
    pub auc: f64,
    /// The AUC of each feature group alone ([`FeatureSet`]).
    pub by_features: Vec<(FeatureSet, f64)>,
    /// Per character with at least [`MIN_PER_CHAR`] letters of each kind: its AUC under the
    /// full model (how much it carries the difference) and its count, most separable first.
    pub by_char: Vec<(char, f64, usize)>,
}

/// How well a classifier tells `positive` letters from `negative` ones ([`Separation`]).
pub fn separate(positive: &[Letter], negative: &[Letter]) -> Result<Separation> {
    let mut alphabet: Vec<char> = positive.iter().chain(negative).map(|l| l.ch).collect();
    alphabet.sort_unstable();
    alphabet.dedup();
    let vectors = |ls: &[Letter]| -> Vec<(char, Vec<f64>)> {
        ls.iter()
            .filter_map(|l| Some((l.ch, features(l, &alphabet)?)))
            .collect()
    };
    let (p, n) = (vectors(positive), vectors(negative));
    let pf: Vec<Vec<f64>> = p.iter().map(|x| x.1.clone()).collect();
    let nf: Vec<Vec<f64>> = n.iter().map(|x| x.1.clone()).collect();
    let all = cross_validated(&pf, &nf, FeatureSet::All)?;
    let mut by_features = Vec::new();
    for set in [FeatureSet::Shape, FeatureSet::Strokes, FeatureSet::Aspect] {
        by_features.push((set, cross_validated(&pf, &nf, set)?.auc()));
    }
    let mut per: BTreeMap<char, (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    for (k, (c, _)) in p.iter().enumerate() {
        per.entry(*c).or_default().0.push(all.positive[k]);
    }
    for (k, (c, _)) in n.iter().enumerate() {
        per.entry(*c).or_default().1.push(all.negative[k]);
    }
    let mut by_char: Vec<(char, f64, usize)> = per
        .into_iter()
        .filter(|(_, (a, b))| a.len() >= MIN_PER_CHAR && b.len() >= MIN_PER_CHAR)
        .map(|(c, (a, b))| (c, auc(&a, &b), a.len() + b.len()))
        .collect();
    by_char.sort_by(|a, b| b.1.total_cmp(&a.1));
    Ok(Separation {
        counts: (pf.len(), nf.len()),
        auc: all.auc(),
        by_features,
        by_char,
    })
}

/// The letters of synthesized words, each cut along the pieces of the pen path the word
/// gives it (so joined letters keep their share of the stroke, as real letters cut from
/// words do).
pub fn synthesized_letters<'t, R: rand::Rng + ?Sized>(
    style: &autopen::style::Style,
    texts: impl IntoIterator<Item = &'t str>,
    rng: &mut R,
) -> Vec<Letter> {
    let mut out = Vec::new();
    for text in texts {
        let (shape, chars) = super::synthesized_word(style, text, rng);
        for (&ch, pieces) in chars.iter().zip(&shape.chars) {
            let strokes: Vec<Vec<Point>> = pieces
                .iter()
                .filter_map(|&(s, a, b)| shape.strokes.get(s)?.get(a..=b).map(<[Point]>::to_vec))
                .collect();
            if !strokes.is_empty() {
                out.push(Letter { ch, strokes });
            }
        }
    }
    out
}

/// The realism figures of one writer: synthesized letters of the held-out words against the
/// writer's real held-out letters, and the floor (the writer's training letters against the
/// held-out ones).
#[derive(Clone, Debug)]
pub struct WriterRealism {
    /// The writer.
    pub writer: String,
    /// Synthesized (positive) against held-out real (negative) letters.
    pub ours: Separation,
    /// Training letters (positive) against held-out real (negative) letters.
    pub floor: Separation,
}

/// Measure a writer's realism: `style` trained on `split.train`, synthesizing the texts
/// of the held-out words once each.
pub fn writer_realism<R: rand::Rng + ?Sized>(
    split: &super::WriterSplit,
    style: &autopen::style::Style,
    rng: &mut R,
) -> Result<WriterRealism> {
    let held = word_letters(&split.held);
    let trained = word_letters(&split.train);
    let texts: Vec<String> = extract(&split.held)
        .words
        .into_iter()
        .map(|w| w.text)
        .filter(|t| t.chars().count() > 1)
        .collect();
    let synthesized = synthesized_letters(style, texts.iter().map(String::as_str), rng);
    Ok(WriterRealism {
        writer: split.writer.clone(),
        ours: separate(&synthesized, &held)?,
        floor: separate(&trained, &held)?,
    })
}

impl std::fmt::Display for WriterRealism {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let groups = |s: &Separation| {
            s.by_features
                .iter()
                .map(|(set, a)| format!("{} {a:.2}", set.name()))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let chars = |s: &Separation| {
            s.by_char
                .iter()
                .take(4)
                .map(|(c, a, _)| format!("{c} {a:.2}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        write!(
            f,
            "{:<8} {:>5} {:>5} {:>5} | {:>6.3} {:>6.3} | {} | {}",
            self.writer,
            self.ours.counts.1,
            self.ours.counts.0,
            self.floor.counts.0,
            self.ours.auc,
            self.floor.auc,
            groups(&self.ours),
            chars(&self.ours)
        )
    }
}

/// The header of a table of [`WriterRealism`] rows.
pub const TABLE_HEADER: &str = "writer    held synth train |    AUC  floor | AUC by feature group alone | characters that carry it most (their AUC)";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auc_counts_pairs_and_ties() {
        assert_eq!(auc(&[3.0, 4.0], &[1.0, 2.0]), 1.0);
        assert_eq!(auc(&[1.0, 2.0], &[3.0, 4.0]), 0.0);
        assert_eq!(auc(&[1.0], &[1.0]), 0.5);
        assert!((auc(&[2.0, 0.0], &[1.0, 1.0]) - 0.5).abs() < 1e-12);
        assert_eq!(auc(&[], &[1.0]), 0.5);
    }

    fn letter(ch: char, wobble: f64, width: f64) -> Letter {
        let pts: Vec<Point> = (0..40)
            .map(|i| {
                let t = i as f64 / 39.0 * std::f64::consts::TAU;
                Point::new(
                    0.5 * width * t.cos() + wobble * (3.0 * t).sin(),
                    -0.5 + 0.5 * t.sin(),
                )
            })
            .collect();
        Letter {
            ch,
            strokes: vec![pts],
        }
    }

    #[test]
    fn the_features_are_centred_and_laid_out_as_documented() {
        let l = letter('o', 0.0, 1.0);
        let f = features(&l, &['a', 'o']).expect("features");
        assert_eq!(f.len(), 2 * PATH_POINTS + 2 + 2);
        let (sx, sy) =
            (0..PATH_POINTS).fold((0.0, 0.0), |(x, y), k| (x + f[2 * k], y + f[2 * k + 1]));
        assert!(sx.abs() < 0.5 && sy.abs() < 0.5, "{sx} {sy}");
        assert_eq!(f[2 * PATH_POINTS], 1.0);
        assert!(f[2 * PATH_POINTS + 1].abs() < 0.05);
        assert_eq!(&f[2 * PATH_POINTS + 2..], &[0.0, 1.0]);
        assert!(
            features(
                &Letter {
                    ch: 'o',
                    strokes: vec![]
                },
                &[]
            )
            .is_none()
        );
    }

    #[test]
    fn the_classifier_tells_different_letters_apart_and_not_the_same_ones() {
        // Two kinds from one distribution: nothing to tell. A kind written 30% wider: told
        // apart, by its shape and its aspect, not by its stroke count.
        let kind = |width: f64, salt: u64| -> Vec<Letter> {
            use rand::{RngExt, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(salt);
            (0..80)
                .map(|_| {
                    let (a, b): (f64, f64) = (rng.random(), rng.random());
                    letter('o', 0.05 * (a - 0.5), width * (0.9 + 0.2 * b))
                })
                .collect()
        };
        let same = separate(&kind(1.0, 1), &kind(1.0, 2)).expect("fitted");
        assert!((same.auc - 0.5).abs() < 0.15, "{}", same.auc);
        let wider = separate(&kind(1.3, 1), &kind(1.0, 2)).expect("fitted");
        assert!(wider.auc > 0.9, "{}", wider.auc);
        let of = |s: FeatureSet| wider.by_features.iter().find(|x| x.0 == s).map(|x| x.1);
        assert!(of(FeatureSet::Aspect).is_some_and(|a| a > 0.85));
        assert!(of(FeatureSet::Strokes).is_some_and(|a| (a - 0.5).abs() < 0.1));
        assert_eq!(wider.by_char.first().map(|c| c.0), Some('o'));
    }
}
