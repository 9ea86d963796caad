//! Joining two characters (Chen et al. 2015, §4.5, Eq. 8): adjust the shape parameters of
//! the first character so that it ends where the joining stroke must begin, leaving in the
//! direction the join goes, while staying close to how the writer shapes that letter before
//! that join:
//!
//! `α̂ = argmin_α  Σ_j (α_j − β̄_j)² / λ_j  +  γ · (θ_end(α) − θ_next)²  +  w · (y_end(α) − y*)²`
//!
//! `β̄` is the mean of the shape parameters of the writer's instances that were joined to the
//! next letter (the paper's `Σ_k ‖α − β_k‖²` up to a constant, measured in standard
//! deviations of each mode) taken together with the Eq. 6 sample the letter started from,
//! counted as one more instance (ours: with the one join most pairs have, β alone would make
//! every joined letter a copy of that instance); `θ` is the direction of the last
//! control-polygon leg, `γ = 0.8`.
//!
//! The constraint `end of i = start of i+1` (through the learned joining stroke) is a stiff
//! penalty during the descent; what the descent leaves of it is then met exactly, mostly by
//! bending the joining stroke rather than the letter ([`close_join`]): a letter's body keeps
//! a shape the writer gives it, while the connecting stroke is where a hand adapts to the
//! next letter (a u that ends on the baseline reaches up to the top of a t). Its horizontal
//! part is met exactly by where the next letter is placed. Coordinate descent: one
//! line search per mode (Brent's method, from the current value), a few sweeps, starting
//! from the Eq. 6 sample.

use crate::geom::Point;
use crate::style::model::Variant;

/// The paper's weight of the slope term.
pub const GAMMA: f64 = 0.8;
/// Weight of the closure penalty during the descent (per squared x-height).
const CLOSURE_WEIGHT: f64 = 50.0;
/// Sweeps over all modes.
const SWEEPS: usize = 3;
/// Precision of a line search, in standard deviations of the mode.
const LINE_TOL_SD: f64 = 1e-4;
/// Most evaluations of a line search (Brent's method needs far fewer on a smooth minimum).
const LINE_EVALUATIONS: usize = 40;
/// Search range of a mode, in standard deviations.
const RANGE_SD: f64 = 3.0;

/// How far a joining stroke bends to meet the next letter, as a share of its length; the
/// letter takes the rest. A short stroke bent by more turns too sharply where it meets the
/// letters (the junction turns of `tests/write.rs`), while bending the letter alone distorts
/// its body: a u whose learned join left from its top, sampled ending on the baseline, was
/// pulled up by half an x-height. Mean word chamfer to the writers' held-out words over
/// seeds 1–10, summed over the 10 kai writers, for 0, 0.5 and unbounded: 1.878, 1.866,
/// 1.861; unbounded (and 1) broke the junction-turn bound, 0.5 keeps under it.
pub const LIGATURE_BEND: f64 = 0.5;

/// What the join asks of the first letter.
#[derive(Clone, Copy, Debug)]
pub struct JoinTarget {
    /// Required y of the first letter's finish point (its own frame).
    pub end_y: f64,
    /// Required direction at the finish (radians).
    pub angle: f64,
}

/// The component a join leaves from: the last one not written late.
pub fn main_last_component(v: &Variant) -> usize {
    (0..v.ctrl_counts.len())
        .rev()
        .find(|&c| !v.delayed.get(c).copied().unwrap_or(false))
        .unwrap_or(0)
}

/// Smallest signed difference of two angles.
pub fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}

/// Close the vertical distance `residual` left by [`optimize`] between the first letter's end
/// (its control points `ctrl`, of variant `v`) and the joining stroke `path` that must reach
/// the next letter: the joining stroke bends by up to [`LIGATURE_BEND`] times its length
/// ([`bend_to_meet`]), the letter's last component by the rest, its control points moved more
/// the nearer they are to its end. Returns the joining stroke.
pub fn close_join(v: &Variant, ctrl: &mut [Point], path: &[Point], residual: f64) -> Vec<Point> {
    let reach = LIGATURE_BEND * crate::geom::polyline::length(path);
    let share = residual.clamp(-reach, reach);
    let rest = residual - share;
    let range = v.component_range(main_last_component(v));
    let n = range.len();
    for (m, i) in range.enumerate() {
        let w = if n >= 2 {
            (m as f64 / (n - 1) as f64).powi(2)
        } else {
            1.0
        };
        if let Some(p) = ctrl.get_mut(i) {
            p.y += w * rest;
        }
    }
    bend_to_meet(path, Point::new(0.0, share))
}

/// Bend a joining stroke (points relative to its start) so that its end moves by `d`,
/// shifting each point by a smooth step of its share `u` of the arc length, `u²(3 − 2u)`: the
/// start stays on the first letter, the end moves onto the next one's start, and the
/// directions at both ends are kept (the step is flat there), so the bend does not add a
/// corner where the stroke meets either letter. A stroke of fewer than two points becomes the
/// straight one from its start to the moved end.
pub fn bend_to_meet(path: &[Point], d: Point) -> Vec<Point> {
    if path.len() < 2 {
        let end = path.last().copied().unwrap_or(Point::ZERO);
        return vec![Point::ZERO, end + d];
    }
    let cum = crate::geom::polyline::arc_lengths(path);
    let total = cum[cum.len() - 1];
    path.iter()
        .zip(&cum)
        .enumerate()
        .map(|(k, (&p, &c))| {
            let u = if total > 1e-12 {
                c / total
            } else {
                k as f64 / (path.len() - 1) as f64
            };
            p + d * (u * u * (3.0 - 2.0 * u))
        })
        .collect()
}

/// The linear dependence of one control point on α: `p(α) = base + Σ α_j g_j`.
struct Linear {
    base: Point,
    grads: Vec<Point>,
}

impl Linear {
    fn new(v: &Variant, idx: usize) -> Linear {
        let base = v.reference[idx] + Point::new(v.mean[2 * idx], v.mean[2 * idx + 1]);
        let grads = v
            .modes
            .iter()
            .map(|m| Point::new(m[2 * idx], m[2 * idx + 1]))
            .collect();
        Linear { base, grads }
    }

    fn at(&self, alpha: &[f64]) -> Point {
        let mut p = self.base;
        for (g, a) in self.grads.iter().zip(alpha) {
            p += *g * *a;
        }
        p
    }
}

/// How many control points before the letter's last one may define its end direction.
const END_LEG_POINTS: usize = 3;

/// Eq. 8's energy of the first letter of a joined pair as a function of its shape
/// parameters: the data term (distance from the anchor in standard deviations), the end
/// direction against the joining stroke's, and the end height against the next letter's.
struct JoinEnergy<'a> {
    anchor: &'a [f64],
    sd: Vec<f64>,
    /// `1 / sd²` of each mode: the data term's weights.
    inv_var: Vec<f64>,
    /// The last control point of the letter's main component.
    p_last: Linear,
    /// Up to [`END_LEG_POINTS`] control points before it, nearest first.
    prev: Vec<Linear>,
    target: JoinTarget,
    /// The unit vector of the target's direction.
    toward: Point,
}

impl JoinEnergy<'_> {
    /// The energy at `alpha`.
    fn at(&self, alpha: &[f64]) -> f64 {
        let data: f64 = (0..alpha.len()).map(|j| self.data_term(j, alpha[j])).sum();
        let end = self.p_last.at(alpha);
        let legs = self.prev.iter().map(|pl| end - pl.at(alpha));
        data + self.end_terms(end.y, legs)
    }

    fn data_term(&self, j: usize, x: f64) -> f64 {
        (x - self.anchor[j]).powi(2) * self.inv_var[j]
    }

    /// The direction and closure terms for the letter's end height `end_y` and the legs
    /// from the control points before the end to it (nearest first): the direction is the
    /// first leg that is not degenerate.
    fn end_terms(&self, end_y: f64, mut legs: impl Iterator<Item = Point>) -> f64 {
        let dir = legs
            .find(|d| d.dot(*d) > 1e-12)
            .unwrap_or(Point::new(1.0, 0.0));
        // The angle from the target direction to `dir`, in (−π, π]: one atan2 of the
        // cross and dot products instead of two angles and a wrap.
        let turn = crate::geom::angle::atan2(self.toward.cross(dir), self.toward.dot(dir));
        GAMMA * turn * turn + CLOSURE_WEIGHT * (end_y - self.target.end_y).powi(2)
    }

    /// The energy along mode `j` with the others held where `at` is ([`AlongMode`]).
    fn along(&self, at: &Descent, j: usize) -> AlongMode<'_, '_> {
        let alpha = &at.alpha;
        let rest: f64 = (0..alpha.len())
            .filter(|&k| k != j)
            .map(|k| self.data_term(k, alpha[k]))
            .sum();
        let keep = alpha[j];
        let end_grad = self.p_last.grads[j];
        let end0 = at.end - end_grad * keep;
        let mut legs = [(Point::ZERO, Point::ZERO); END_LEG_POINTS];
        for ((leg, l), p) in legs.iter_mut().zip(&self.prev).zip(&at.prev) {
            let grad = l.grads[j];
            *leg = (end0 - (*p - grad * keep), end_grad - grad);
        }
        AlongMode {
            energy: self,
            j,
            rest,
            end_y: (end0.y, end_grad.y),
            legs,
            leg_count: self.prev.len().min(END_LEG_POINTS),
        }
    }

    /// The best value of parameter `j` with the others held where `at` is: a Brent search
    /// over ±[`RANGE_SD`] deviations (widened to take in the current value) starting from
    /// the current value, which is kept unless the search finds lower energy.
    fn best_along(&self, at: &Descent, j: usize) -> f64 {
        let line = self.along(at, j);
        let (keep, sd) = (at.alpha[j], self.sd[j]);
        let (lo, hi) = ((-RANGE_SD * sd).min(keep), (RANGE_SD * sd).max(keep));
        let keep_e = line.at(keep);
        let (best_x, best_f) = brent(lo, hi, (keep, keep_e), LINE_TOL_SD * sd, &mut |x| {
            line.at(x)
        });
        if best_f < keep_e { best_x } else { keep }
    }
}

/// Where the coordinate descent is: the shape parameters, and the points the energy reads
/// at them, moved along with each parameter that changes (rather than rebuilt from every
/// mode for every line search).
struct Descent {
    alpha: Vec<f64>,
    /// The letter's last control point.
    end: Point,
    /// The points before it ([`JoinEnergy::prev`]).
    prev: [Point; END_LEG_POINTS],
}

impl Descent {
    /// The descent at `alpha`.
    fn new(energy: &JoinEnergy, alpha: Vec<f64>) -> Descent {
        let mut prev = [Point::ZERO; END_LEG_POINTS];
        for (p, l) in prev.iter_mut().zip(&energy.prev) {
            *p = l.at(&alpha);
        }
        Descent {
            end: energy.p_last.at(&alpha),
            prev,
            alpha,
        }
    }

    /// Move parameter `j` to `x`.
    fn set(&mut self, energy: &JoinEnergy, j: usize, x: f64) {
        let step = x - self.alpha[j];
        self.alpha[j] = x;
        self.end += energy.p_last.grads[j] * step;
        for (p, l) in self.prev.iter_mut().zip(&energy.prev) {
            *p += l.grads[j] * step;
        }
    }
}

/// Eq. 8's energy as a function of one shape parameter, the others held: the points it
/// depends on are linear in each parameter, so they are taken apart once per line search
/// and every evaluation is a handful of operations, without allocating.
struct AlongMode<'e, 'a> {
    energy: &'e JoinEnergy<'a>,
    /// The mode searched.
    j: usize,
    /// The data terms of the other modes.
    rest: f64,
    /// The end point's y at a zero parameter, and its change per unit.
    end_y: (f64, f64),
    /// The legs from the points before the end to it (nearest first) likewise: their
    /// value at zero and their change per unit.
    legs: [(Point, Point); END_LEG_POINTS],
    leg_count: usize,
}

impl AlongMode<'_, '_> {
    /// The energy with the mode's parameter at `x`.
    fn at(&self, x: f64) -> f64 {
        let e = self.energy;
        let legs = self.legs[..self.leg_count]
            .iter()
            .map(|&(base, grad)| base + grad * x);
        self.rest + e.data_term(self.j, x) + e.end_terms(self.end_y.0 + self.end_y.1 * x, legs)
    }
}

/// The lowest point of `f` on `[lo, hi]` that Brent's method finds from `start` (a point
/// of the interval and its value) to within about `tol`, and its value (R. P. Brent,
/// *Algorithms for Minimization without Derivatives*, 1973, ch. 5): a parabola through the
/// three best points so far where it is trusted, a golden-section step where it is not. On a
/// smooth minimum it needs a fraction of a golden-section search's evaluations for the same
/// precision, and it starts from the current value rather than the interval's thirds: after
/// the first sweep most modes are already near their best.
fn brent(
    mut lo: f64,
    mut hi: f64,
    start: (f64, f64),
    tol: f64,
    f: &mut impl FnMut(f64) -> f64,
) -> (f64, f64) {
    /// The golden-section step's share of the larger side, `(3 − √5)/2`.
    const GOLDEN: f64 = 0.381_966_011_250_105_1;
    // x: the best point so far; w: the second best; v: the previous w. d: the last step;
    // e: the one before it (a parabolic step must be shorter than half of it, or the
    // search is not converging and goes golden).
    let (mut x, mut fx) = start;
    let (mut w, mut fw, mut v, mut fv) = (x, fx, x, fx);
    let (mut d, mut e) = (0.0f64, 0.0f64);
    for _ in 0..LINE_EVALUATIONS {
        let mid = 0.5 * (lo + hi);
        if (x - mid).abs() <= 2.0 * tol - 0.5 * (hi - lo) {
            break;
        }
        let parabolic = (e.abs() > tol)
            .then(|| {
                let r = (x - w) * (fx - fv);
                let q = (x - v) * (fx - fw);
                let p = (x - v) * q - (x - w) * r;
                let q = 2.0 * (q - r);
                let (p, q) = if q > 0.0 { (-p, q) } else { (p, -q) };
                (p.abs() < (0.5 * q * e).abs() && p > q * (lo - x) && p < q * (hi - x))
                    .then_some(p / q)
            })
            .flatten();
        match parabolic {
            Some(step) => {
                e = d;
                d = step;
                // Not to within `tol` of an end: f is known to be higher there.
                if x + d - lo < 2.0 * tol || hi - (x + d) < 2.0 * tol {
                    d = tol.copysign(mid - x);
                }
            }
            None => {
                e = if x >= mid { lo - x } else { hi - x };
                d = GOLDEN * e;
            }
        }
        let u = if d.abs() >= tol {
            x + d
        } else {
            x + tol.copysign(d)
        };
        let fu = f(u);
        if fu <= fx {
            if u >= x {
                lo = x;
            } else {
                hi = x;
            }
            (v, fv, w, fw, x, fx) = (w, fw, x, fx, u, fu);
        } else {
            if u < x {
                lo = u;
            } else {
                hi = u;
            }
            if fu <= fw || w == x {
                (v, fv, w, fw) = (w, fw, u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    (x, fx)
}

/// The result of a join optimization.
#[derive(Clone, Debug)]
pub struct Joined {
    /// New shape parameters.
    pub alpha: Vec<f64>,
    /// New control points.
    pub ctrl: Vec<Point>,
    /// What is left of the vertical distance to [`JoinTarget::end_y`] (required minus
    /// reached), for [`close_join`] to close between the joining stroke and the letter.
    pub residual: f64,
    /// Energy before and after (for diagnostics and tests).
    pub energy: (f64, f64),
    /// The shape parameters the data term pulls towards: the mean of the writer's joined
    /// instances' and the start sample's. How far the result's shape is from this one is
    /// what the join forced on the letter.
    pub anchor: Vec<f64>,
}

/// Optimize the first letter of a joined pair (Eq. 8). `betas` are shape parameters of the
/// writer's instances of this variant joined to the next letter (may be empty); the data term
/// pulls towards their mean taken together with the start sample `alpha0` (Eq. 6).
pub fn optimize(v: &Variant, alpha0: &[f64], betas: &[&[f64]], target: JoinTarget) -> Joined {
    let r = v.modes.len();
    let comp = main_last_component(v);
    let range = v.component_range(comp);
    let last = range.end - 1;
    // The data term's anchor: the mean of the β and of the Eq. 6 sample itself, counted as
    // one more instance. With the one or two joins a writer has of most pairs, the β alone
    // would make every joined letter a copy of that instance; the sample keeps it new.
    let anchor: Vec<f64> = (0..r)
        .map(|j| {
            let own = alpha0.get(j).copied().unwrap_or(0.0);
            let sum: f64 = betas.iter().map(|b| b.get(j).copied().unwrap_or(0.0)).sum();
            (sum + own) / (betas.len() + 1) as f64
        })
        .collect();
    let sd: Vec<f64> = v.variances.iter().map(|l| l.max(1e-12).sqrt()).collect();
    let energy = JoinEnergy {
        anchor: &anchor,
        inv_var: sd.iter().map(|s| 1.0 / (s * s)).collect(),
        sd,
        p_last: Linear::new(v, last),
        // The leg that defines the end direction: the last one, or the one before when the
        // last control points coincide.
        prev: (range.start..last)
            .rev()
            .take(END_LEG_POINTS)
            .map(|i| Linear::new(v, i))
            .collect(),
        target,
        toward: Point::new(target.angle.cos(), target.angle.sin()),
    };
    let mut alpha = alpha0.to_vec();
    alpha.resize(r, 0.0);
    let e_start = energy.at(&alpha);
    let mut descent = Descent::new(&energy, alpha);
    for _ in 0..SWEEPS {
        for j in 0..r {
            let x = energy.best_along(&descent, j);
            descent.set(&energy, j, x);
        }
    }
    let alpha = descent.alpha;
    let e_end = energy.at(&alpha);
    let ctrl = v.control_points(&alpha);
    let residual = target.end_y - ctrl[last].y;
    Joined {
        alpha,
        ctrl,
        residual,
        energy: (e_start, e_end),
        anchor,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brent_finds_a_smooth_minimum_in_few_evaluations_and_a_kinked_one_too() {
        let smooth = |x: f64| (x - 0.7).powi(2) + 0.1 * (x - 0.7).powi(4) + 1.0;
        let kinked = |x: f64| (x - 0.3).abs() + 0.05 * x * x;
        for start in [-3.0, -2.0, 0.0, 0.7, 2.9, 3.0] {
            let mut calls = 0;
            let (x, fx) = brent(-3.0, 3.0, (start, smooth(start)), 1e-6, &mut |x| {
                calls += 1;
                smooth(x)
            });
            assert!(
                (x - 0.7).abs() < 1e-5 && fx == smooth(x),
                "from {start}: {x}"
            );
            assert!(calls <= 20, "from {start}: {calls} evaluations");
            let (x, _) = brent(-3.0, 3.0, (start, kinked(start)), 1e-6, &mut kinked.clone());
            assert!((x - 0.3).abs() < 1e-5, "from {start}: {x}");
        }
    }

    #[test]
    fn a_bent_joining_stroke_keeps_its_start_and_meets_the_new_end() {
        let path = vec![
            Point::ZERO,
            Point::new(0.2, -0.1),
            Point::new(0.4, -0.1),
            Point::new(0.6, -0.3),
        ];
        let bent = bend_to_meet(&path, Point::new(0.0, -0.5));
        assert_eq!(bent[0], Point::ZERO);
        assert!((bent[3].y - -0.8).abs() < 1e-12);
        assert!(bent.iter().zip(&path).all(|(a, b)| a.x == b.x));
        // A smooth step, flat at both ends: near the start a point moves by less than its
        // share of the arc length, near the end by more, so neither end's direction turns.
        let cum = crate::geom::polyline::arc_lengths(&path);
        let share = |k: usize| cum[k] / cum[3];
        let moved = |k: usize| (bent[k].y - path[k].y).abs();
        assert!(
            moved(1) < share(1) * 0.5,
            "{} vs {}",
            moved(1),
            share(1) * 0.5
        );
        assert!(
            moved(2) > share(2) * 0.5,
            "{} vs {}",
            moved(2),
            share(2) * 0.5
        );
        assert_eq!(
            bend_to_meet(&[], Point::new(0.0, 0.3)),
            vec![Point::ZERO, Point::new(0.0, 0.3)]
        );
    }

    #[test]
    fn a_join_is_closed_by_the_stroke_first_and_the_letter_for_the_rest() {
        let Some(style) = crate::data::trained_for_test("a joined hand", "scoh") else {
            return;
        };
        let v = &style.char_model('n').expect("n").variants[0];
        let ctrl = v.mean_control_points();
        let last = v.component_range(main_last_component(v)).end - 1;
        let path = vec![Point::ZERO, Point::new(0.2, -0.1), Point::new(0.4, -0.3)];
        let reach = LIGATURE_BEND * crate::geom::polyline::length(&path);
        for residual in [0.5 * reach, -0.5 * reach, 3.0 * reach, -3.0 * reach] {
            let mut bent_ctrl = ctrl.clone();
            let stroke = close_join(v, &mut bent_ctrl, &path, residual);
            let stroke_moved = stroke[2].y - path[2].y;
            let letter_moved = bent_ctrl[last].y - ctrl[last].y;
            // Together they close the gap exactly, in the right direction.
            assert!(
                (stroke_moved + letter_moved - residual).abs() < 1e-12,
                "{residual}"
            );
            assert!(stroke_moved * residual >= 0.0 && letter_moved * residual >= 0.0);
            if residual.abs() <= reach {
                assert_eq!(bent_ctrl, ctrl, "within reach the letter keeps its shape");
            } else {
                assert!((stroke_moved.abs() - reach).abs() < 1e-12);
            }
        }
    }
}
