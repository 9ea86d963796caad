//! Fairing pen paths for speed: a smooth curve within a budget of the ink.
//!
//! GRBL slows down at every junction between two moves, the more the sharper the turn
//! (junction deviation: about 15 mm/s at a 30° turn, over 50 mm/s below 9° with the usual
//! 0.01 mm and 800 mm/s²). Tablet ink sits on the tablet's grid, so a stroke is a staircase
//! of small turns, and simplifying it within tolerance (RDP) keeps, or enlarges, those
//! turns. Fairing replaces the path by the smoothest curve that stays within `budget` of
//! it: the path is sampled every [`FairOptions::step`] along its length (its own points
//! kept), and the samples are moved to minimise the squared second differences (bending)
//! plus a weighted squared distance to where they were, a pentadiagonal linear system
//! solved exactly. Samples that end up too far get a larger weight and the system is solved
//! again, until every sample lies within the budget (a last clamp makes sure). The ends of
//! the path and its real cusps (turns sharper than [`FairOptions::cusp_angle`] over
//! [`FairOptions::cusp_window`] of length on each side) stay where they are, so letters
//! keep their corners. The result, sampled densely, then needs only a small simplification
//! tolerance: short moves with small, evenly spread turns, which GRBL plans at nearly the
//! full feed.
//!
//! Big paths: the work is linear in the number of segments, whatever their length. A
//! segment longer than twice [`FairOptions::margin`] keeps its middle as one straight move
//! between two pinned points, and the path is faired in pieces between such runs (the
//! fairing's influence dies out within a millimetre, so the pieces join smoothly); a long
//! piece is solved in overlapping windows of [`FairOptions::window`] samples, so memory
//! stays bounded. The emitter simplifies each piece as it comes
//! ([`fair_pieces`]).
//!
//! Fidelity: every sample stays within `budget` of its place on the ink, and the moves
//! between samples stay within `budget` of the ink segment between those places (a
//! segment between two points within `budget` of the ends of another segment lies within
//! `budget` of it), so the faired path and the ink are within `budget` of each other.

use super::smooth::clamp_to;
use crate::geom::Point;

/// How to fair a path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FairOptions {
    /// Spacing of the samples along the path, mm.
    pub step: f64,
    /// Turn (degrees) above which a point is a cusp that stays sharp: the pen reverses
    /// there (the tops of `n`, `m`, `i`, retraced strokes). Gentler corners are rounded
    /// within the budget, which GRBL takes much faster than a corner.
    pub cusp_angle: f64,
    /// Length (mm) on each side of a point over which its turn is measured.
    pub cusp_window: f64,
    /// Weight of bending against closeness to the ink, in samples⁴: larger gives smoother,
    /// looser curves before the budget pulls them in.
    pub stiffness: f64,
    /// Most re-weighting rounds.
    pub rounds: usize,
    /// Length (mm) of a straight segment kept on each side of its ends when the segment is
    /// longer than twice this: its middle stays a single straight move between two pinned
    /// points, and the path is faired in independent pieces. The fairing's influence
    /// decays within a few `stiffness^(1/4)` samples (0.5 mm by default), so the pieces
    /// join without a visible kink, and the work is proportional to the number of
    /// segments, not to the path's length.
    pub margin: f64,
    /// Most samples solved at once: a longer piece is faired in windows of this many
    /// samples overlapping by [`FairOptions::overlap`] on each side, so that memory stays
    /// bounded and time linear on paths of any length.
    pub window: usize,
    /// Samples solved on each side of a window beyond the part kept from it.
    pub overlap: usize,
}

impl Default for FairOptions {
    fn default() -> Self {
        FairOptions {
            step: 0.05,
            cusp_angle: 120.0,
            cusp_window: 0.5,
            stiffness: 1e4,
            rounds: 30,
            margin: 1.5,
            window: 4096,
            overlap: 160,
        }
    }
}

/// Weight of a pinned sample (the ends and the cusps): it does not move.
const PIN: f64 = 1e12;

/// The path faired within `budget` mm (see the module documentation). Paths of fewer than
/// three points, and a budget of zero, give the path back as it is.
///
/// Steps: cut the path into pieces at the middles of long straight segments, fair each
/// piece on its own (in windows when it is long), and join the pieces.
pub fn fair(points: &[Point], budget: f64, opts: &FairOptions) -> Vec<Point> {
    let mut out: Vec<Point> = Vec::with_capacity(points.len());
    for faired in fair_pieces(points, budget, opts) {
        // consecutive pieces share their cut point (pinned, so equal in both)
        let skip = usize::from(out.last() == faired.first());
        out.extend_from_slice(&faired[skip..]);
    }
    out
}

/// [`fair`] piece by piece, for callers that simplify each piece as it comes and so never
/// hold the whole densely sampled path: the pieces in order, each starting where the
/// previous one ended or at the start of the straight run between them.
pub fn fair_pieces<'a>(
    points: &'a [Point],
    budget: f64,
    opts: &'a FairOptions,
) -> Box<dyn Iterator<Item = Vec<Point>> + 'a> {
    if points.len() < 3 || budget <= 0.0 || opts.step <= 0.0 {
        return Box::new(std::iter::once(points.to_vec()));
    }
    Box::new(
        pieces(points, opts.margin.max(4.0 * opts.step))
            .into_iter()
            .map(move |piece| fair_piece(piece, budget, opts)),
    )
}

/// One piece of a path: its points, with the first and last replaced by cut points when
/// the piece starts or ends inside a long segment.
type Piece = Vec<Point>;

/// The path cut into pieces at every segment longer than `2 margin`: a piece ends
/// `margin` after the segment's start, the next begins `margin` before its end, and the
/// straight run between is left to the join (pieces share no point then, so the run is one
/// straight move).
fn pieces(points: &[Point], margin: f64) -> Vec<Piece> {
    let mut out = Vec::new();
    let mut cur: Piece = vec![points[0]];
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = a.dist(b);
        if len > 2.0 * margin {
            let t = margin / len;
            cur.push(a.lerp(b, t));
            out.push(std::mem::take(&mut cur));
            cur.push(a.lerp(b, 1.0 - t));
        }
        cur.push(b);
    }
    out.push(cur);
    out
}

/// Fair one piece: sample it, find what stays put (its ends, its cusps), solve window by
/// window with re-weighting, and clamp every sample to the budget.
fn fair_piece(points: Piece, budget: f64, opts: &FairOptions) -> Vec<Point> {
    if points.len() < 3 {
        return points;
    }
    let anchors = densify(&points, opts.step);
    let n = anchors.len();
    if n < 5 {
        return anchors;
    }
    let (w, bend) = pins(&anchors, opts);
    let window = opts.window.max(4 * opts.overlap).max(16);
    let mut x = Vec::with_capacity(n);
    let mut start = 0;
    while start < n {
        let end = (start + window).min(n);
        let lo = start.saturating_sub(opts.overlap);
        let hi = (end + opts.overlap).min(n);
        let solved = reweighted(
            &anchors[lo..hi],
            w[lo..hi].to_vec(),
            &bend[lo..hi],
            budget,
            opts,
        );
        x.extend_from_slice(&solved[start - lo..end - lo]);
        start = end;
    }
    for ((p, &a), &wi) in x.iter_mut().zip(&anchors).zip(&w) {
        *p = if wi >= PIN {
            a
        } else {
            clamp_to(a, *p, budget)
        };
    }
    x
}

/// The initial weights (1, or [`PIN`] for the ends and the cusps) and where bending is
/// measured (not across a cusp: each side is faired on its own).
fn pins(anchors: &[Point], opts: &FairOptions) -> (Vec<f64>, Vec<bool>) {
    let n = anchors.len();
    let mut w = vec![1.0; n];
    w[0] = PIN;
    w[n - 1] = PIN;
    let mut bend = vec![true; n];
    for i in cusps(anchors, opts.cusp_angle.to_radians(), opts.cusp_window) {
        w[i] = PIN;
        bend[i] = false;
    }
    (w, bend)
}

/// Solve, then raise the weight of every sample that ended further than 0.9 of the budget
/// from its anchor (aiming a little inside, so that the final clamp rarely acts) and solve
/// again, for at most [`FairOptions::rounds`] rounds.
fn reweighted(
    anchors: &[Point],
    mut w: Vec<f64>,
    bend: &[bool],
    budget: f64,
    opts: &FairOptions,
) -> Vec<Point> {
    let lam = opts.stiffness.max(0.0);
    let mut bands = Bands::default();
    let mut x = Vec::with_capacity(anchors.len());
    bands.solve(anchors, &w, bend, lam, &mut x);
    for _ in 0..opts.rounds {
        let mut over = false;
        for i in 0..anchors.len() {
            let d = x[i].dist(anchors[i]);
            if d > 0.9 * budget {
                w[i] *= 3.0 * (d / budget).powi(2);
                over = true;
            }
        }
        if !over {
            break;
        }
        bands.solve(anchors, &w, bend, lam, &mut x);
    }
    x
}

/// The path with every segment cut into equal pieces no longer than `step`; its own
/// points are kept.
fn densify(points: &[Point], step: f64) -> Vec<Point> {
    let mut out = Vec::with_capacity(points.len() * 4);
    for w in points.windows(2) {
        let n = (w[0].dist(w[1]) / step).ceil().max(1.0) as usize;
        for k in 0..n {
            out.push(w[0].lerp(w[1], k as f64 / n as f64));
        }
    }
    out.extend(points.last());
    out
}

/// The turn at each point between the directions to the points `window` mm before and
/// after it (0 within `window` of the ends), radians; 0 where `wanted(i, before, after)`
/// says no, so that an angle is worked out only where it is looked at.
fn turns(
    p: &[Point],
    s: &[f64],
    window: f64,
    wanted: impl Fn(usize, Point, Point) -> bool,
) -> Vec<f64> {
    let n = p.len();
    let total = s[n - 1];
    let mut turn = vec![0.0; n];
    let (mut lo, mut hi) = (0, 0);
    for i in 0..n {
        if s[i] < window || total - s[i] < window {
            continue;
        }
        while s[i] - s[lo + 1] >= window {
            lo += 1;
        }
        while hi < n - 1 && s[hi] - s[i] < window {
            hi += 1;
        }
        let (a, b) = (p[i] - p[lo], p[hi] - p[i]);
        if wanted(i, a, b) {
            turn[i] = a.cross(b).atan2(a.dot(b)).abs();
        }
    }
    turn
}

/// Indices of the cusps: points where the path turns by more than `limit` radians between
/// the directions `window` mm before and after, and where that turn is concentrated (over
/// half the window it is at least three quarters as large: a round loop turns only half
/// as much over half the length), each the largest such turn within the window.
fn cusps(p: &[Point], limit: f64, window: f64) -> Vec<usize> {
    let n = p.len();
    let s = crate::geom::polyline::arc_lengths(p);
    // Only turns over the limit are ever compared (a point under it is no cusp, and
    // cannot beat one that is), so the angle is worked out only where its cosine says it
    // is over: a·b < |a| |b| cos(limit).
    let cos_limit = limit.cos();
    let over = |_: usize, a: Point, b: Point| a.dot(b) < (a.dot(a) * b.dot(b)).sqrt() * cos_limit;
    let turn = turns(p, &s, window, over);
    // the half-window turn matters only where the whole one is over the limit
    let half = turns(p, &s, window / 2.0, |i, _, _| turn[i] > limit);
    let sharp = |i: usize| turn[i] > limit && half[i] >= 0.75 * turn[i];
    let mut out = Vec::new();
    let mut j0 = 0;
    for i in 0..n {
        if !sharp(i) {
            continue;
        }
        while s[i] - s[j0] > window {
            j0 += 1;
        }
        let mut is_max = true;
        let mut j = j0;
        while j < n && s[j] - s[i] <= window {
            if turn[j] > turn[i] || (turn[j] == turn[i] && j < i) {
                is_max = false;
                break;
            }
            j += 1;
        }
        if is_max {
            out.push(i);
        }
    }
    out
}

/// The factorization of the fairing system, kept between the solves of the re-weighting
/// rounds so that a round allocates nothing.
#[derive(Default)]
struct Bands {
    /// LDLᵀ: `d` the diagonal, `L` unit lower with `l1[i] = L[i+1][i]`, `l2[i] = L[i+2][i]`.
    d: Vec<f64>,
    /// `1 / d`.
    inv_d: Vec<f64>,
    l1: Vec<f64>,
    l2: Vec<f64>,
}

impl Bands {
    /// Factor `M = diag(w) + lam DᵀD` as LDLᵀ, `D` the second differences centred on the
    /// points where `bend` is true: each `x[r] - 2 x[r+1] + x[r+2]` adds `lam c cᵀ`,
    /// `c = (1, -2, 1)`, so `M` is symmetric positive definite and pentadiagonal. Row `i`
    /// of `M` is made as the factorization reaches it (never stored), its terms added in
    /// the order of the differences that give them.
    fn factor(&mut self, w: &[f64], bend: &[bool], lam: f64) {
        let n = w.len();
        for v in [&mut self.d, &mut self.inv_d, &mut self.l1, &mut self.l2] {
            v.clear();
            v.resize(n, 0.0);
        }
        // the difference centred on k exists (and bends) for 1 <= k <= n - 2
        let c = |k: usize| k >= 1 && k + 2 <= n && bend[k];
        let (d, inv_d, l1, l2) = (&mut self.d, &mut self.inv_d, &mut self.l1, &mut self.l2);
        for i in 0..n {
            let (before, here, after) = (i >= 1 && c(i - 1), c(i), c(i + 1));
            let mut m0 = w[i];
            if before {
                m0 += lam;
            }
            if here {
                m0 += 4.0 * lam;
            }
            if after {
                m0 += lam;
            }
            let mut m1 = 0.0;
            if here {
                m1 -= 2.0 * lam;
            }
            if after {
                m1 -= 2.0 * lam;
            }
            let m2 = if after { lam } else { 0.0 };
            let mut v = m0;
            if i >= 1 {
                v -= l1[i - 1] * l1[i - 1] * d[i - 1];
            }
            if i >= 2 {
                v -= l2[i - 2] * l2[i - 2] * d[i - 2];
            }
            // one division a row: the pivot's reciprocal, multiplied in here and in
            // the substitution (a division is a long wait in this serial chain)
            let inv = 1.0 / v;
            d[i] = v;
            inv_d[i] = inv;
            if i + 1 < n {
                let mut u = m1;
                if i >= 1 {
                    u -= l2[i - 1] * l1[i - 1] * d[i - 1];
                }
                l1[i] = u * inv;
            }
            if i + 2 < n {
                l2[i] = m2 * inv;
            }
        }
    }

    /// Solve `L D Lᵀ z = rhs` in place, both coordinates at once.
    fn substitute(&self, z: &mut [Point]) {
        let n = z.len();
        let (l1, l2) = (&self.l1, &self.l2);
        for i in 1..n {
            let mut v = z[i] - z[i - 1] * l1[i - 1];
            if i >= 2 {
                v -= z[i - 2] * l2[i - 2];
            }
            z[i] = v;
        }
        for (zi, inv) in z.iter_mut().zip(&self.inv_d) {
            *zi = Point::new(zi.x * inv, zi.y * inv);
        }
        for i in (0..n).rev() {
            let mut v = z[i];
            if i + 1 < n {
                v -= z[i + 1] * l1[i];
            }
            if i + 2 < n {
                v -= z[i + 2] * l2[i];
            }
            z[i] = v;
        }
    }

    /// Solve `(diag(w) + lam DᵀD) x = diag(w) a` into `x` (see [`Bands::factor`]).
    fn solve(&mut self, a: &[Point], w: &[f64], bend: &[bool], lam: f64, x: &mut Vec<Point>) {
        self.factor(w, bend, lam);
        x.clear();
        x.extend(a.iter().zip(w).map(|(p, w)| Point::new(w * p.x, w * p.y)));
        self.substitute(x);
    }
}

/// Solve `(diag(w) + lam DᵀD) x = diag(w) a` for both coordinates, `D` the second
/// differences centred on the points where `bend` is true: a symmetric positive definite
/// pentadiagonal system, factored once (LDLᵀ) and solved for both coordinates.
#[cfg(test)]
fn solve(a: &[Point], w: &[f64], bend: &[bool], lam: f64) -> Vec<Point> {
    let mut x = Vec::new();
    Bands::default().solve(a, w, bend, lam, &mut x);
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::polyline::point_polyline_distance;

    /// Largest turn between consecutive segments, radians.
    fn max_turn(p: &[Point]) -> f64 {
        p.windows(3)
            .map(|w| {
                let (a, b) = (w[1] - w[0], w[2] - w[1]);
                a.cross(b).atan2(a.dot(b)).abs()
            })
            .fold(0.0, f64::max)
    }

    /// A quarter circle of radius 3 mm on a 0.2 mm grid: a staircase.
    fn staircase() -> Vec<Point> {
        let q = |v: f64| (v / 0.2).round() * 0.2;
        let mut pts: Vec<Point> = (0..=60)
            .map(|k| {
                let a = std::f64::consts::FRAC_PI_2 * k as f64 / 60.0;
                Point::new(q(3.0 * a.cos()), q(3.0 * a.sin()))
            })
            .collect();
        pts.dedup();
        pts
    }

    #[test]
    fn a_staircase_becomes_a_smooth_curve_within_budget() {
        let ink = staircase();
        assert!(max_turn(&ink) > 1.0);
        // the grid puts samples up to 0.14 mm off the circle: a budget above that lets the
        // curve be round
        let budget = 0.15;
        let f = fair(&ink, budget, &FairOptions::default());
        assert_eq!(f[0], ink[0]);
        assert_eq!(*f.last().unwrap(), *ink.last().unwrap());
        for p in &f {
            assert!(point_polyline_distance(*p, &ink) <= budget + 1e-9);
        }
        for p in &ink {
            assert!(point_polyline_distance(*p, &f) <= budget + 1e-9);
        }
        // the staircase turns by 90° at its steps; the faired curve, sampled every
        // 0.05 mm, by a few degrees per sample at most (a 3 mm circle: 1°)
        let mean = |p: &[Point]| {
            p.windows(3)
                .map(|w| {
                    let (a, b) = (w[1] - w[0], w[2] - w[1]);
                    a.cross(b).atan2(a.dot(b)).abs()
                })
                .sum::<f64>()
                / crate::geom::polyline::length(p)
        };
        assert!(
            max_turn(&f) < 3f64.to_radians(),
            "{}",
            max_turn(&f).to_degrees()
        );
        // total turning per mm: the staircase's 3.7 rad, a 3 mm circle's 0.33
        assert!(mean(&ink) > 3.0);
        assert!(mean(&f) < 0.5, "{}", mean(&f));
    }

    #[test]
    fn a_cusp_stays_sharp() {
        // a "v": down 3 mm and up again, sampled every 0.2 mm
        let mut ink: Vec<Point> = (0..=15)
            .map(|k| Point::new(k as f64 * 0.1, k as f64 * 0.2))
            .collect();
        ink.extend((1..=15).map(|k| Point::new(1.5 + k as f64 * 0.1, 3.0 - k as f64 * 0.2)));
        let f = fair(&ink, 0.08, &FairOptions::default());
        let tip = Point::new(1.5, 3.0);
        assert!(f.contains(&tip), "the tip moved");
        assert!(max_turn(&f) > 2.0, "{}", max_turn(&f));
    }

    #[test]
    fn windows_and_pieces_give_the_curve_of_one_solve() {
        // a wavy staircase 60 mm long: about 1,200 samples, solved in windows of 256
        let q = |v: f64| (v / 0.2).round() * 0.2;
        let ink: Vec<Point> = (0..=600)
            .map(|k| {
                let x = k as f64 * 0.1;
                Point::new(x, q(2.0 * (x / 3.0).sin()))
            })
            .collect();
        let whole = FairOptions {
            window: usize::MAX / 8,
            ..Default::default()
        };
        let windowed = FairOptions {
            window: 256,
            overlap: 160,
            ..Default::default()
        };
        let (a, b) = (fair(&ink, 0.15, &whole), fair(&ink, 0.15, &windowed));
        assert_eq!(a.len(), b.len());
        let worst = a
            .iter()
            .zip(&b)
            .map(|(p, q)| p.dist(*q))
            .fold(0.0, f64::max);
        assert!(worst < 1e-3, "windows differ by {worst} mm");
        // long straight segments are kept as single moves between pinned cut points
        let zig = vec![
            Point::new(0.0, 0.0),
            Point::new(50.0, 1.0),
            Point::new(0.0, 2.0),
            Point::new(50.0, 3.0),
        ];
        let f = fair(&zig, 0.05, &FairOptions::default());
        assert!(f.len() < 400, "{} samples for 150 mm", f.len());
        for p in &f {
            assert!(point_polyline_distance(*p, &zig) <= 0.05 + 1e-9);
        }
        assert_eq!(f[0], zig[0]);
        assert_eq!(*f.last().unwrap(), zig[3]);
    }

    #[test]
    fn short_paths_and_zero_budget_are_kept() {
        let p = vec![Point::new(0.0, 0.0), Point::new(1.0, 1.0)];
        assert_eq!(fair(&p, 0.1, &FairOptions::default()), p);
        let s = staircase();
        assert_eq!(fair(&s, 0.0, &FairOptions::default()), s);
    }

    #[test]
    fn the_solver_solves() {
        // with no bending weight the solution is the data; with bending, a straight line
        // stays straight
        let a: Vec<Point> = (0..20)
            .map(|k| Point::new(k as f64, (k * k) as f64))
            .collect();
        let w = vec![1.0; 20];
        let bend = vec![true; 20];
        for (p, q) in solve(&a, &w, &bend, 0.0).iter().zip(&a) {
            assert!(p.dist(*q) < 1e-9);
        }
        let line: Vec<Point> = (0..20).map(|k| Point::new(k as f64, 2.0)).collect();
        for (p, q) in solve(&line, &w, &bend, 1e3).iter().zip(&line) {
            assert!(p.dist(*q) < 1e-6);
        }
    }
}
