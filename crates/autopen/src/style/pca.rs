//! Principal component analysis of displacement vectors (Chen et al. 2015, Eq. 3–5).
//!
//! Given the displacements `d^k` of S instances from the reference (each a flat vector of
//! 2N numbers), compute their mean `μ`, the eigen-decomposition of their covariance
//! `Var(D) = 1/(S−1) Σ (d^k − μ)(d^k − μ)ᵀ` and keep the leading modes that explain a set
//! share of the variance. The decomposition is done through the SVD of the centred data
//! matrix (S × 2N), which gives the same eigenvectors without forming the 2N × 2N matrix.

use nalgebra::DMatrix;

/// The result of a PCA.
#[derive(Clone, Debug, PartialEq)]
pub struct Pca {
    /// Mean vector μ.
    pub mean: Vec<f64>,
    /// Kept modes Φ_r, each a unit vector of the data's dimension, by decreasing variance.
    pub modes: Vec<Vec<f64>>,
    /// Their eigenvalues λ (variances along each mode).
    pub variances: Vec<f64>,
    /// Share of the total variance the kept modes explain (1 when there is no variance).
    pub explained: f64,
    /// Coordinates α^k of every input sample in the kept modes.
    pub coords: Vec<Vec<f64>>,
}

/// PCA of `samples` (all of the same length), keeping the fewest modes whose eigenvalues add
/// up to at least `share` of the total variance, and at most `max_modes`.
pub fn pca(samples: &[Vec<f64>], share: f64, max_modes: usize) -> Pca {
    let s = samples.len();
    let dim = samples.first().map_or(0, Vec::len);
    let mut mean = vec![0.0; dim];
    for v in samples {
        for (m, x) in mean.iter_mut().zip(v) {
            *m += x;
        }
    }
    if s > 0 {
        for m in &mut mean {
            *m /= s as f64;
        }
    }
    let empty = |mean: Vec<f64>| Pca {
        mean,
        modes: Vec::new(),
        variances: Vec::new(),
        explained: 1.0,
        coords: vec![Vec::new(); s],
    };
    if s < 2 || dim == 0 {
        return empty(mean);
    }
    let centred = DMatrix::from_fn(s, dim, |r, c| samples[r][c] - mean[c]);
    let svd = centred.svd(false, true);
    let Some(v_t) = svd.v_t else {
        return empty(mean);
    };
    let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
    order.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
    let eig: Vec<f64> = order
        .iter()
        .map(|&i| svd.singular_values[i].powi(2) / (s - 1) as f64)
        .collect();
    let total: f64 = eig.iter().sum();
    if total <= 1e-18 {
        return empty(mean);
    }
    let mut kept = 0;
    let mut acc = 0.0;
    while kept < eig.len() && kept < max_modes && acc < share * total {
        if eig[kept] <= 1e-15 * total {
            break;
        }
        acc += eig[kept];
        kept += 1;
    }
    let modes: Vec<Vec<f64>> = order[..kept]
        .iter()
        .map(|&i| (0..dim).map(|c| v_t[(i, c)]).collect())
        .collect();
    let coords = samples.iter().map(|v| project(v, &mean, &modes)).collect();
    Pca {
        mean,
        modes,
        variances: eig[..kept].to_vec(),
        explained: acc / total,
        coords,
    }
}

/// Coordinates of `v` in the modes: `Φ_rᵀ (v − μ)`.
pub fn project(v: &[f64], mean: &[f64], modes: &[Vec<f64>]) -> Vec<f64> {
    modes
        .iter()
        .map(|m| {
            m.iter()
                .zip(v)
                .zip(mean)
                .map(|((a, x), mu)| a * (x - mu))
                .sum()
        })
        .collect()
}

/// The vector `μ + Φ_r α`.
pub fn reconstruct(mean: &[f64], modes: &[Vec<f64>], alpha: &[f64]) -> Vec<f64> {
    let mut out = mean.to_vec();
    for (m, a) in modes.iter().zip(alpha) {
        for (o, x) in out.iter_mut().zip(m) {
            *o += a * x;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn recovers_known_modes() {
        // Data generated from two known orthogonal modes with standard deviations 3 and 1,
        // plus tiny noise, in 6 dimensions.
        let m1 = [1.0, 1.0, 0.0, 0.0, 1.0, -1.0].map(|x: f64| x / 2.0);
        let m2 = [0.0, 0.0, 1.0, -1.0, 0.0, 0.0].map(|x: f64| x / 2f64.sqrt());
        let mean = [5.0, -2.0, 0.5, 0.0, 1.0, 3.0];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = Normal::new(0.0, 1.0).unwrap();
        let data: Vec<Vec<f64>> = (0..4000)
            .map(|_| {
                let (a, b) = (3.0 * n.sample(&mut rng), n.sample(&mut rng));
                (0..6)
                    .map(|i| mean[i] + a * m1[i] + b * m2[i] + 0.01 * n.sample(&mut rng))
                    .collect()
            })
            .collect();
        let p = pca(&data, 0.99, 10);
        assert_eq!(p.modes.len(), 2, "variances {:?}", p.variances);
        let dot = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(a, b)| a * b).sum::<f64>();
        assert!(dot(&p.modes[0], &m1).abs() > 0.999);
        assert!(dot(&p.modes[1], &m2).abs() > 0.999);
        assert!((p.variances[0] - 9.0).abs() < 0.6, "{:?}", p.variances);
        assert!((p.variances[1] - 1.0).abs() < 0.1, "{:?}", p.variances);
        for (a, b) in p.mean.iter().zip(mean) {
            assert!((a - b).abs() < 0.15);
        }
        assert!(p.explained > 0.99);
        // A sample is reconstructed from its coordinates up to the dropped noise.
        let r = reconstruct(&p.mean, &p.modes, &p.coords[0]);
        for (a, b) in r.iter().zip(&data[0]) {
            assert!((a - b).abs() < 0.05);
        }
    }

    #[test]
    fn one_sample_is_a_model_without_variance() {
        let p = pca(&[vec![1.0, 2.0]], 0.95, 5);
        assert!(p.modes.is_empty());
        assert_eq!(p.mean, vec![1.0, 2.0]);
        assert_eq!(p.coords, vec![Vec::<f64>::new()]);
    }
}
