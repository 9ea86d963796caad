//! An `atan2` for inner loops.
//!
//! The join optimization of synthesis evaluates an angle hundreds of times per joined pair
//! (the C library's `atan2`, which `f64::atan2` calls, was a fifth of the cursive hand's
//! synthesis time before the evaluations were cut down). [`atan2`] reduces the argument
//! to `[0, 1]` by symmetry and evaluates the Cephes library's rational approximation of
//! `atan` there (S. L. Moshier, *Methods and Programs for Mathematical Functions*, 1989;
//! also the one Go's `math.Atan` uses), accurate to about one unit in the last place:
//! within a few times 1e-16 radians of `f64::atan2`, so results computed with it do not
//! move measurably. It is no faster in isolation (both are bound by the latency of their
//! divisions), but inlined into the join energy it makes Eq. 8 joins about 5% cheaper.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// `π/2` is `FRAC_PI_2` plus this (the part a double cannot hold), added back where the
/// reduction subtracts from `π/2` or `π/4`.
const PIO2_LO: f64 = 6.123_233_995_736_766e-17;

/// `atan(z)` for `z ∈ [0, 0.66]` (Cephes' `xatan`: `z + z³ P(z²)/Q(z²)`).
fn atan_small(z: f64) -> f64 {
    const P: [f64; 5] = [
        -8.750_608_600_031_904e-1,
        -1.615_753_718_733_365e1,
        -7.500_855_792_314_705e1,
        -1.228_866_684_490_136e2,
        -6.485_021_904_942_025e1,
    ];
    const Q: [f64; 5] = [
        2.485_846_490_142_306e1,
        1.650_270_098_316_988e2,
        4.328_810_604_912_903e2,
        4.853_903_996_359_137e2,
        1.945_506_571_482_614e2,
    ];
    let z2 = z * z;
    let p = (((P[0] * z2 + P[1]) * z2 + P[2]) * z2 + P[3]) * z2 + P[4];
    let q = ((((z2 + Q[0]) * z2 + Q[1]) * z2 + Q[2]) * z2 + Q[3]) * z2 + Q[4];
    z + z * (z2 * p / q)
}

/// The angle of the vector `(x, y)` in `(−π, π]`, as `y.atan2(x)` gives it (the same
/// results for signed zeros, infinities excepted), to within about 1e-16 relative.
pub fn atan2(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    // The angle of (ax, ay) in [0, π/2], from the smaller of the two over the larger:
    // atan(s/l) directly up to 0.66, and from π/4 + atan((s − l)/(s + l)) above it.
    let first_quadrant = if ax == 0.0 && ay == 0.0 {
        0.0
    } else {
        let (small, large) = if ay <= ax { (ay, ax) } else { (ax, ay) };
        let a = if small <= 0.66 * large {
            atan_small(small / large)
        } else {
            FRAC_PI_4 + atan_small((small - large) / (small + large)) + 0.5 * PIO2_LO
        };
        if ay <= ax { a } else { FRAC_PI_2 - a + PIO2_LO }
    };
    let half_plane = if x.is_sign_negative() {
        PI - first_quadrant
    } else {
        first_quadrant
    };
    half_plane.copysign(y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn matches_the_library_atan2_to_rounding() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(16);
        let mut worst: f64 = 0.0;
        for _ in 0..200_000 {
            let scale = 10f64.powi(rng.random_range(-8..8));
            let (y, x) = (
                scale * rng.random_range(-1.0..1.0),
                scale * rng.random_range(-1.0..1.0),
            );
            worst = worst.max((atan2(y, x) - y.atan2(x)).abs());
        }
        assert!(worst < 1e-15, "{worst}");
        // Axes, diagonals and signed zeros, exactly where the library is exact.
        for (y, x) in [
            (0.0, 1.0),
            (1.0, 0.0),
            (0.0, -1.0),
            (-1.0, 0.0),
            (0.0, 0.0),
            (-0.0, 0.0),
            (0.0, -0.0),
            (-0.0, -0.0),
            (-0.0, -1.0),
        ] {
            assert_eq!(atan2(y, x), y.atan2(x), "({y}, {x})");
        }
        for (y, x) in [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)] {
            assert!((atan2(y, x) - y.atan2(x)).abs() < 1e-15, "({y}, {x})");
        }
        assert!(atan2(f64::NAN, 1.0).is_nan() && atan2(1.0, f64::NAN).is_nan());
    }
}
