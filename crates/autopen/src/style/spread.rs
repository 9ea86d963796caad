//! The writer's general variation, lent to letters written too few times to have their own.
//!
//! A variant built from one instance has no principal modes: Eq. 6 would write that one
//! sample again every time (a `0` that repeats exactly in "10:00"), and a variant of two has
//! a single mode. But how much one instance of a letter strays from its mean by growing
//! wider or taller, slanting or turning is a trait of the hand, not of the letter. So it is
//! measured over every well-sampled variant of the writer ([`measure`]) and lent to the
//! sparse ones as four extra modes ([`lend`]), which Eq. 6 samples and Eq. 8 optimizes like
//! any other.

use super::model::Variant;
use super::samples::median_of;
use crate::geom::Point;

/// Fewest training instances that make a variant a model of its own: a variant of one or
/// two instances has (almost) no variation to learn from, and would write that sample
/// again; it borrows the writer's ([`lend`]).
pub const MIN_VARIANT_COUNT: usize = 3;

/// Fewest fitted instances for a measured spread; below it [`DEFAULT`] is used.
const MIN_MEASURED: usize = 10;

/// Smallest ratio of a shape's variance across its thinnest direction to that along its
/// widest for its affine fit to count (1:4 in extent).
const MIN_THINNESS: f64 = 1.0 / 16.0;

/// Variances of the linear part `A` of the affine map that takes a variant's mean shape to
/// one of its instances, entry by entry from the identity: `(a − 1, b, c, d − 1)` of
/// `x' = a·x + b·y`, `y' = c·x + d·y`: x scale, slant (shear), the tilt of the
/// horizontal, y scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AffineSpread {
    /// Variance of each entry, in the order above.
    pub var: [f64; 4],
}

/// The spread lent when a style has too few well-sampled variants to measure one: about
/// the median of the ten UNIPEN kai writers (standard deviations of 0.16 in x scale, 0.11
/// in slant, 0.14 in tilt, 0.12 in y scale; the writers range over 0.13–0.18, 0.08–0.14,
/// 0.11–0.22 and 0.09–0.14).
pub const DEFAULT: AffineSpread = AffineSpread {
    var: [0.0256, 0.0121, 0.0196, 0.0144],
};

/// Least-squares linear map (about the centroids) from `from` to `to`, point for point;
/// `None` when `from` is too thin for it (see [`MIN_THINNESS`]).
fn linear_fit(from: &[Point], to: &[Point]) -> Option<[f64; 4]> {
    let n = from.len().min(to.len());
    if n < 3 {
        return None;
    }
    let centroid = |p: &[Point]| p[..n].iter().fold(Point::ZERO, |a, &q| a + q) / n as f64;
    let (cf, ct) = (centroid(from), centroid(to));
    let (mut suu, mut suv, mut svv) = (0.0, 0.0, 0.0);
    let (mut sxu, mut sxv, mut syu, mut syv) = (0.0, 0.0, 0.0, 0.0);
    for (p, q) in from[..n].iter().zip(&to[..n]) {
        let (u, v) = (p.x - cf.x, p.y - cf.y);
        let (x, y) = (q.x - ct.x, q.y - ct.y);
        suu += u * u;
        suv += u * v;
        svv += v * v;
        sxu += x * u;
        sxv += x * v;
        syu += y * u;
        syv += y * v;
    }
    // The spread of `from` along its thinnest direction, relative to its widest: an l or
    // a 1 (all points near one line) says nothing about scaling across it.
    let det = suu * svv - suv * suv;
    let half_trace = 0.5 * (suu + svv);
    let gap = (half_trace * half_trace - det).max(0.0).sqrt();
    let (thin, wide) = (half_trace - gap, half_trace + gap);
    if wide <= 0.0 || thin < MIN_THINNESS * wide {
        return None;
    }
    // Rows of A solve [suu suv; suv svv] · row = [s·u, s·v].
    let solve = |su: f64, sv: f64| ((su * svv - sv * suv) / det, (sv * suu - su * suv) / det);
    let (a, b) = solve(sxu, sxv);
    let (c, d) = solve(syu, syv);
    Some([a, b, c, d])
}

/// The writer's affine spread, over the instances of every variant of at least
/// [`MIN_VARIANT_COUNT`] instances with modes of its own (each instance as its model
/// reconstructs it); `None` when fewer than a handful of instances could be fitted.
pub fn measure<'a>(variants: impl IntoIterator<Item = &'a Variant>) -> Option<AffineSpread> {
    let mut devs: [Vec<f64>; 4] = Default::default();
    for v in variants {
        if v.count < MIN_VARIANT_COUNT || v.modes.is_empty() || v.lent_modes > 0 {
            continue;
        }
        let mean = v.mean_control_points();
        for alpha in &v.coords {
            let Some(m) = linear_fit(&mean, &v.control_points(alpha)) else {
                continue;
            };
            let dev = [m[0] - 1.0, m[1], m[2], m[3] - 1.0];
            for (list, d) in devs.iter_mut().zip(dev) {
                list.push(d);
            }
        }
    }
    // A robust scale (1.4826 × the median absolute deviation from 0): a few letters whose
    // correspondence slipped would otherwise dominate.
    (devs[0].len() >= MIN_MEASURED).then(|| AffineSpread {
        var: devs.map(|d| {
            let sd = 1.4826 * median_of(d.iter().map(|x| x.abs()).collect());
            sd * sd
        }),
    })
}

/// Give a variant of fewer than [`MIN_VARIANT_COUNT`] instances (or one without modes, such
/// as a shape put together from several letters) four more modes: the affine
/// changes of `spread` applied to its mean shape about the middle of its box on the
/// baseline (so that a taller letter still stands on the line), with the variances that
/// make a unit of each entry of `A` vary as the writer's do. Every instance's coordinates
/// get zeros for them (the instances are where the variant's own modes put them). Returns
/// whether modes were lent; well-sampled variants, and variants already lent to, are left
/// alone.
pub fn lend(v: &mut Variant, spread: &AffineSpread) -> bool {
    let own = v.count >= MIN_VARIANT_COUNT && !v.modes.is_empty();
    if own || v.lent_modes > 0 {
        return false;
    }
    let mean = v.mean_control_points();
    let b = crate::geom::polyline::bounds(&mean);
    if b.is_empty() {
        return false;
    }
    let cx = b.center().x;
    // The displacement of every point per unit of each entry of A.
    let generators: [fn(Point) -> Point; 4] = [
        |p| Point::new(p.x, 0.0),
        |p| Point::new(p.y, 0.0),
        |p| Point::new(0.0, p.x),
        |p| Point::new(0.0, p.y),
    ];
    let mut lent = 0;
    for (g, var) in generators.iter().zip(spread.var) {
        let raw: Vec<f64> = mean
            .iter()
            .flat_map(|p| {
                let d = g(Point::new(p.x - cx, p.y));
                [d.x, d.y]
            })
            .collect();
        let norm = raw.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm < 1e-9 || var <= 0.0 {
            continue;
        }
        v.modes.push(raw.iter().map(|x| x / norm).collect());
        // A unit mode moves the points by `norm` per unit of the entry.
        v.variances.push(var * norm * norm);
        lent += 1;
    }
    for c in &mut v.coords {
        c.resize(v.modes.len(), 0.0);
    }
    v.lent_modes = lent;
    lent > 0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::style::model::Origin;

    /// A variant whose instances are its mean shape under the given linear maps.
    fn variant(shape: &[Point], maps: &[[f64; 4]]) -> Variant {
        // One mode per coordinate of every point, so that any instance is reconstructed.
        let dim = 2 * shape.len();
        let modes: Vec<Vec<f64>> = (0..dim)
            .map(|i| (0..dim).map(|j| f64::from(u8::from(i == j))).collect())
            .collect();
        let coords = maps
            .iter()
            .map(|m| {
                shape
                    .iter()
                    .flat_map(|p| {
                        let q = Point::new(m[0] * p.x + m[1] * p.y, m[2] * p.x + m[3] * p.y);
                        [q.x - p.x, q.y - p.y]
                    })
                    .collect()
            })
            .collect();
        Variant {
            origin: Origin::Printed,
            count: maps.len(),
            ctrl_counts: vec![shape.len()],
            delayed: vec![false],
            reference: shape.to_vec(),
            mean: vec![0.0; dim],
            modes,
            variances: vec![1.0; dim],
            explained: 1.0,
            coords,
            fit_rms: 0.0,
            padding: 0.0,
            lent_modes: 0,
            width_cache: Default::default(),
        }
    }

    fn o_shape() -> Vec<Point> {
        (0..8)
            .map(|k| {
                let t = k as f64 / 8.0 * std::f64::consts::TAU;
                Point::new(0.4 * t.cos(), -0.5 + 0.5 * t.sin())
            })
            .collect()
    }

    #[test]
    fn the_spread_is_the_variance_of_the_maps_that_made_the_instances() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        // Widths vary with sd 0.1, slants with 0.05, nothing else.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (w, s) = (
            Normal::new(0.0, 0.1).unwrap(),
            Normal::new(0.0, 0.05).unwrap(),
        );
        let maps: Vec<[f64; 4]> = (0..400)
            .map(|_| [1.0 + w.sample(&mut rng), s.sample(&mut rng), 0.0, 1.0])
            .collect();
        let v = variant(&o_shape(), &maps);
        let spread = measure([&v]).expect("400 instances");
        let sd = spread.var.map(f64::sqrt);
        assert!(
            (sd[0] - 0.1).abs() < 0.01 && (sd[1] - 0.05).abs() < 0.005,
            "{sd:?}"
        );
        assert!(sd[2] < 1e-9 && sd[3] < 1e-9, "{sd:?}");
        // Too few instances measure nothing; sparse variants are not measured; nor is a
        // letter too thin to tell a scaling across it.
        assert!(measure([&variant(&o_shape(), &maps[..5])]).is_none());
        assert!(measure([&variant(&o_shape(), &maps[..2])]).is_none());
        let stick: Vec<Point> = o_shape()
            .iter()
            .map(|p| Point::new(0.1 * p.x, p.y))
            .collect();
        assert!(measure([&variant(&stick, &maps)]).is_none());
    }

    #[test]
    fn a_single_sample_borrows_modes_that_scale_and_slant_it_on_the_baseline() {
        let mut v = variant(&o_shape(), &[[1.0; 4]]);
        v.modes.clear();
        v.variances.clear();
        v.coords = vec![Vec::new()];
        assert!(lend(&mut v, &DEFAULT));
        assert_eq!((v.modes.len(), v.lent_modes), (4, 4));
        assert_eq!(v.coords, vec![vec![0.0; 4]]);
        assert!(!lend(&mut v, &DEFAULT), "lent once");
        // One unit of the y-scale mode in entry units makes the letter 10% taller, standing
        // on the baseline: the bottom (y = 0) stays, the top rises by 10%.
        let norm = (v.variances[3] / DEFAULT.var[3]).sqrt();
        let mut alpha = vec![0.0; 4];
        alpha[3] = 0.1 * norm;
        let taller = v.control_points(&alpha);
        let plain = v.control_points(&[0.0; 4]);
        for (t, p) in taller.iter().zip(&plain) {
            assert!((t.y - 1.1 * p.y).abs() < 1e-9 && (t.x - p.x).abs() < 1e-9);
        }
        // A well-sampled variant keeps its own modes only.
        let mut many = variant(&o_shape(), &[[1.0, 0.0, 0.0, 1.0]; 3]);
        let before = many.modes.len();
        assert!(!lend(&mut many, &DEFAULT));
        assert_eq!(many.modes.len(), before);
    }
}
