//! Per-character morphable models (Chen et al. 2015, §4.2–4.3): B-spline parametrization with
//! a data-chosen number of control points, shape-context correspondence to a reference
//! instance, and a PCA of the displacements.
//!
//! Instances of a character that differ in topology (number of pen-down components, or which
//! components are written late) or in where they were written (inside words, or in a printed
//! or cursive isolated session) are never averaged: each such group is its own [`Variant`]
//! (an allograph), chosen at synthesis time with the writer's own frequency.

use super::pca::{pca, reconstruct};
use super::samples::{Context, Instance};
use super::shape_context::corresponding_points;
use crate::geom::bspline::{fit, fit_error};
use crate::geom::polyline::resample_count;
use crate::geom::{BSpline, Point};
use crate::ink::Hand;
use serde::{Deserialize, Serialize};

/// Where a variant's instances were written.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Origin {
    /// Letters cut from the writer's words.
    Word,
    /// Isolated characters of a printed session.
    Printed,
    /// Isolated characters of a cursive session.
    Cursive,
    /// Isolated characters of a session of unknown or mixed hand.
    Isolated,
}

impl Origin {
    /// The origin of a sample context.
    pub fn of(context: Context) -> Origin {
        match context {
            Context::Word => Origin::Word,
            Context::Isolated(Some(Hand::Printed)) => Origin::Printed,
            Context::Isolated(Some(Hand::Cursive)) => Origin::Cursive,
            Context::Isolated(_) => Origin::Isolated,
        }
    }
}

/// What keeps instances of a character in separate variants: where they were written, their
/// number of pen-down components, and which of those are written late.
pub type VariantKey = (Origin, usize, Vec<bool>);

/// The variant an instance of its character belongs to ([`VariantKey`]).
pub fn variant_key(inst: &Instance) -> VariantKey {
    (
        Origin::of(inst.context),
        inst.topology(),
        inst.delayed.clone(),
    )
}

/// One allograph of a character: a reference shape and its principal modes of variation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Variant {
    /// Where its instances were written.
    pub origin: Origin,
    /// How many training instances it was built from.
    pub count: usize,
    /// Control points per pen-down component.
    pub ctrl_counts: Vec<usize>,
    /// Per component: written after later letters of the word (i-dot, t-bar).
    pub delayed: Vec<bool>,
    /// The reference instance's control points, all components concatenated (style units).
    pub reference: Vec<Point>,
    /// Mean displacement μ from the reference, flattened `[x0, y0, x1, y1, …]`.
    pub mean: Vec<f64>,
    /// The kept principal modes Φ_r (unit vectors of the same length as `mean`).
    pub modes: Vec<Vec<f64>>,
    /// Their variances λ (η of Eq. 6).
    pub variances: Vec<f64>,
    /// Share of the displacement variance the kept modes explain.
    pub explained: f64,
    /// Shape parameters α^k of every training instance (its coordinates in the modes).
    pub coords: Vec<Vec<f64>>,
    /// Median RMS distance of the instances' ink to their fitted splines (style units).
    pub fit_rms: f64,
    /// How much wider the instances' boxes are on average than the box of the mean shape
    /// (style units). A mean shape is narrower than the mean of its instances (their
    /// extremes do not line up), while the writer's gaps were measured between real boxes:
    /// words spaced by those gaps come out too narrow unless letters are placed as if they
    /// had their instances' width.
    #[serde(default)]
    pub padding: f64,
    /// How many of the last modes are lent rather than learned: the writer's general
    /// affine variation, given to a variant of too few instances to have modes of its own
    /// ([`super::spread::lend`]).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub lent_modes: usize,
    /// The mean shape's width at the synthesis sampling step, measured once: synthesis asks
    /// for it at every letter it places. Not saved; a clone starts empty, so a variant
    /// changed after cloning (a borrowed letter fitted to its receiver) measures anew.
    #[serde(skip)]
    pub width_cache: WidthCache,
}

/// A lazily measured width (with the sampling step it was measured at); see
/// [`Variant::width_cache`]. Never part of a variant's identity: all caches compare equal.
#[derive(Debug, Default)]
pub struct WidthCache(std::sync::OnceLock<(f64, f64)>);

impl Clone for WidthCache {
    fn clone(&self) -> Self {
        WidthCache::default()
    }
}

impl PartialEq for WidthCache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// Serde helper: leave a zero count out of the file.
fn is_zero(n: &usize) -> bool {
    *n == 0
}

impl Variant {
    /// Control points for shape parameters `alpha`: `c_ref + μ + Φ_r α` (Eq. 6).
    pub fn control_points(&self, alpha: &[f64]) -> Vec<Point> {
        let d = reconstruct(&self.mean, &self.modes, alpha);
        self.reference
            .iter()
            .enumerate()
            .map(|(i, p)| Point::new(p.x + d[2 * i], p.y + d[2 * i + 1]))
            .collect()
    }

    /// Split concatenated control points into one spline per component.
    pub fn splines(&self, ctrl: &[Point]) -> Vec<BSpline> {
        let mut out = Vec::with_capacity(self.ctrl_counts.len());
        let mut at = 0;
        for &n in &self.ctrl_counts {
            let end = (at + n).min(ctrl.len());
            out.push(BSpline::new(ctrl[at..end].to_vec()));
            at = end;
        }
        out
    }

    /// Index range of component `c`'s control points in the concatenated list.
    pub fn component_range(&self, c: usize) -> std::ops::Range<usize> {
        let start: usize = self.ctrl_counts[..c].iter().sum();
        start..start + self.ctrl_counts[c]
    }

    /// Number of kept modes.
    pub fn modes_kept(&self) -> usize {
        self.modes.len()
    }

    /// Control points of the mean shape (α = 0): `c_ref + μ`.
    pub fn mean_control_points(&self) -> Vec<Point> {
        self.control_points(&vec![0.0; self.modes.len()])
    }

    /// Width of the box of the mean shape (α = 0), its splines sampled every
    /// [`WIDTH_STEP`].
    pub fn mean_shape_width(&self) -> f64 {
        self.mean_shape_width_at(WIDTH_STEP)
    }

    /// Width of the box of the mean shape, its splines sampled every `step` (style units),
    /// as the caller samples its own shapes.
    pub fn mean_shape_width_at(&self, step: f64) -> f64 {
        let curves: Vec<Vec<Point>> = self
            .splines(&self.mean_control_points())
            .iter()
            .map(|s| s.sample_step(step))
            .collect();
        crate::geom::polyline::bounds(curves.iter().flatten()).width()
    }

    /// [`Self::mean_shape_width_at`], measured once per variant for the first step asked
    /// (synthesis always asks at the same one) and remembered.
    pub fn cached_mean_shape_width_at(&self, step: f64) -> f64 {
        let &(at, width) = self
            .width_cache
            .0
            .get_or_init(|| (step, self.mean_shape_width_at(step)));
        if at == step {
            width
        } else {
            self.mean_shape_width_at(step)
        }
    }

    /// Total number of control points.
    pub fn ctrl_total(&self) -> usize {
        self.ctrl_counts.iter().sum()
    }
}

/// Sampling step of the mean shape when its width is measured, x-heights.
const WIDTH_STEP: f64 = 0.02;

/// Settings of the model building.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelOptions {
    /// Largest distance of the ink from its spline, in x-heights, that a fit may leave on
    /// 90% of the instances; the control-point count is the smallest that achieves it.
    pub fit_tolerance: f64,
    /// Share of displacement variance the kept PCA modes must explain.
    pub variance_share: f64,
    /// Most control points per component.
    pub max_ctrl: usize,
    /// Most PCA modes per variant.
    pub max_modes: usize,
}

impl Default for ModelOptions {
    fn default() -> Self {
        ModelOptions {
            fit_tolerance: 0.06,
            variance_share: 0.95,
            max_ctrl: 48,
            max_modes: 16,
        }
    }
}

/// Candidate control-point counts, smallest first.
const CANDIDATES: [usize; 17] = [2, 3, 4, 5, 6, 7, 8, 10, 12, 14, 16, 19, 22, 26, 31, 38, 48];

/// Points sampled per instance to describe its shape for the shape context.
const EDGE_POINTS: usize = 64;

/// How many instances the control-point search looks at (spread over the sorted lengths).
const SEARCH_SAMPLE: usize = 8;

/// The smallest control-point count for component `c` of the instances within tolerance.
fn choose_ctrl_count(instances: &[&Instance], c: usize, opts: &ModelOptions) -> usize {
    let mut pick: Vec<&Vec<Point>> = instances.iter().map(|i| &i.components[c]).collect();
    if pick.len() > SEARCH_SAMPLE {
        pick.sort_by(|a, b| {
            crate::geom::polyline::length(a).total_cmp(&crate::geom::polyline::length(b))
        });
        let step = pick.len() as f64 / SEARCH_SAMPLE as f64;
        pick = (0..SEARCH_SAMPLE)
            .map(|k| pick[(k as f64 * step) as usize])
            .collect();
    }
    let need = ((pick.len() as f64) * 0.9).ceil() as usize;
    let passes = |n: usize| {
        pick.iter()
            .filter(|pts| pts.len() <= 1 || fit_error(pts, &fit(pts, n)).max <= opts.fit_tolerance)
            .count()
            >= need
    };
    // The fit error falls as control points are added: binary search for the first
    // candidate that passes.
    let cands: Vec<usize> = CANDIDATES
        .iter()
        .copied()
        .filter(|&n| n <= opts.max_ctrl)
        .collect();
    let (mut lo, mut hi) = (0usize, cands.len());
    while lo < hi {
        let mid = (lo + hi) / 2;
        if passes(cands[mid]) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    cands.get(lo).copied().unwrap_or(opts.max_ctrl)
}

/// Build one variant from instances of the same character and topology.
pub fn build_variant(instances: &[&Instance], opts: &ModelOptions) -> Variant {
    let first = instances[0];
    let ncomp = first.topology();
    let ctrl_counts: Vec<usize> = (0..ncomp)
        .map(|c| choose_ctrl_count(instances, c, opts))
        .collect();
    // Fit every instance; keep its dense edge points for the shape context.
    let mut fitted: Vec<Vec<Vec<Point>>> = Vec::with_capacity(instances.len());
    let mut rms = Vec::with_capacity(instances.len());
    for inst in instances {
        let mut comps = Vec::with_capacity(ncomp);
        let mut sq = 0.0;
        let mut np = 0usize;
        for (c, pts) in inst.components.iter().enumerate() {
            let s = fit(pts, ctrl_counts[c]);
            let e = fit_error(pts, &s);
            sq += e.rms * e.rms * pts.len() as f64;
            np += pts.len();
            comps.push(s.ctrl);
        }
        rms.push((sq / np.max(1) as f64).sqrt());
        fitted.push(comps);
    }
    let edges: Vec<Vec<Point>> = instances
        .iter()
        .map(|i| edge_points(&i.components))
        .collect();
    // Reference: the medoid (smallest total squared distance to the others).
    let flat: Vec<Vec<Point>> = fitted.iter().map(|c| c.concat()).collect();
    let reference_idx = (0..flat.len())
        .min_by(|&a, &b| {
            let cost = |i: usize| -> f64 {
                flat.iter()
                    .map(|o| {
                        o.iter()
                            .zip(&flat[i])
                            .map(|(p, q)| p.dist2(*q))
                            .sum::<f64>()
                    })
                    .sum()
            };
            cost(a).total_cmp(&cost(b))
        })
        .unwrap_or(0);
    let reference = flat[reference_idx].clone();
    // Displacements through the shape-context correspondence, component by component.
    let displacements: Vec<Vec<f64>> = (0..instances.len())
        .map(|k| {
            let mut d = Vec::with_capacity(2 * reference.len());
            for (ref_ctrl, inst_ctrl) in fitted[reference_idx].iter().zip(&fitted[k]) {
                let matched = if k == reference_idx {
                    inst_ctrl.clone()
                } else {
                    corresponding_points(ref_ctrl, &edges[reference_idx], inst_ctrl, &edges[k])
                };
                for (m, r) in matched.iter().zip(ref_ctrl) {
                    d.push(m.x - r.x);
                    d.push(m.y - r.y);
                }
            }
            d
        })
        .collect();
    let p = pca(&displacements, opts.variance_share, opts.max_modes);
    let mut rms_sorted = rms;
    let mean_width =
        instances.iter().map(|i| i.bounds().width()).sum::<f64>() / instances.len() as f64;
    let mut variant = Variant {
        origin: Origin::of(first.context),
        count: instances.len(),
        ctrl_counts,
        delayed: first.delayed.clone(),
        reference,
        mean: p.mean,
        modes: p.modes,
        variances: p.variances,
        explained: p.explained,
        coords: p.coords,
        fit_rms: super::samples::median_of(std::mem::take(&mut rms_sorted)),
        padding: 0.0,
        lent_modes: 0,
        width_cache: WidthCache::default(),
    };
    variant.padding = mean_width - variant.mean_shape_width();
    variant
}

/// The instance's components resampled to about [`EDGE_POINTS`] points in all, in
/// proportion to their lengths (at least two per component).
fn edge_points(components: &[Vec<Point>]) -> Vec<Point> {
    let lengths: Vec<f64> = components
        .iter()
        .map(|c| crate::geom::polyline::length(c))
        .collect();
    let total: f64 = lengths.iter().sum::<f64>().max(1e-9);
    let mut out = Vec::with_capacity(EDGE_POINTS + 2 * components.len());
    for (c, l) in components.iter().zip(&lengths) {
        let n = ((EDGE_POINTS as f64 * l / total).round() as usize).max(2);
        out.extend(resample_count(c, n));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn instance(wobble: f64) -> Instance {
        let pts: Vec<Point> = (0..60)
            .map(|i| {
                let t = i as f64 / 59.0 * std::f64::consts::TAU;
                Point::new(0.5 * t.cos() * (1.0 + wobble), -0.5 + 0.5 * t.sin())
            })
            .collect();
        Instance {
            ch: 'o',
            context: Context::Word,
            start: pts[0],
            finish: pts[59],
            components: vec![pts],
            delayed: vec![false],
            origin: "test".into(),
        }
    }

    #[test]
    fn variant_reconstructs_its_instances_and_varies_along_width() {
        let insts: Vec<Instance> = (0..8).map(|k| instance(0.05 * k as f64)).collect();
        let refs: Vec<&Instance> = insts.iter().collect();
        let v = build_variant(&refs, &ModelOptions::default());
        assert_eq!(v.count, 8);
        assert!(
            v.ctrl_counts[0] >= 5 && v.ctrl_counts[0] <= 16,
            "{:?}",
            v.ctrl_counts
        );
        // One mode (the width) explains almost everything.
        assert!(!v.modes.is_empty() && v.explained >= 0.95);
        assert!(v.variances[0] > 10.0 * v.variances.get(1).copied().unwrap_or(0.0));
        // The padding brings the mean shape's width to the instances' mean width.
        let mean_width = insts.iter().map(|i| i.bounds().width()).sum::<f64>() / 8.0;
        assert!((v.mean_shape_width() + v.padding - mean_width).abs() < 1e-9);
        assert!(v.padding.abs() < 0.05, "{}", v.padding);
        // The model shape at an instance's own coordinates is close to that instance.
        for (k, inst) in insts.iter().enumerate() {
            let ctrl = v.control_points(&v.coords[k]);
            let curve = BSpline::new(ctrl).sample(200);
            let err = inst.components[0]
                .iter()
                .map(|p| crate::geom::polyline::point_polyline_distance(*p, &curve))
                .fold(0.0, f64::max);
            assert!(err < 0.1, "instance {k}: {err}");
        }
    }
}
