//! Host-side motion planning for the EBB, which executes moves but plans nothing: a path
//! becomes constant-acceleration blocks, each one `LM` move.
//!
//! The planner works as GRBL's does, per path from rest to rest: a corner is taken at the
//! speed its deviation allows (`v² = a·δ·s/(1−s)`, `s = sin(θ/2)`), a backward and a
//! forward pass keep every segment within the acceleration, and each segment becomes an
//! accelerate / cruise / decelerate profile. Two things are the EBB's own: no block may be
//! shorter than the board's shortest gap-free move, so points that add nothing at the
//! motors' resolution are merged away and a segment that is still short caps the speeds
//! at its ends so that it lasts long enough; and pieces of a profile that would be too
//! short are folded into their neighbour as one block of gentler acceleration.

use crate::geom::Point;

/// Speed, acceleration and cornering of one kind of motion (pen down or pen up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Fastest speed, mm/s.
    pub speed: f64,
    /// Acceleration, mm/s².
    pub accel: f64,
    /// Cornering deviation, mm.
    pub cornering: f64,
    /// Shortest block, s.
    pub min_block: f64,
    /// Speed at the ends of a path, mm/s: a small one, so that a decelerating motor
    /// never stalls short of its last step on the board's integer rates.
    pub end_speed: f64,
}

/// A straight piece of motion with a constant acceleration from `v0` to `v1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Block {
    /// Start, mm (machine coordinates).
    pub from: Point,
    /// End, mm.
    pub to: Point,
    /// Speed at the start, mm/s.
    pub v0: f64,
    /// Speed at the end, mm/s.
    pub v1: f64,
}

impl Block {
    /// Length, mm.
    pub fn length(&self) -> f64 {
        self.from.dist(self.to)
    }
    /// Duration, s.
    pub fn seconds(&self) -> f64 {
        2.0 * self.length() / (self.v0 + self.v1)
    }
}

/// Drop the points of `path` that the motors cannot tell from the chord around them:
/// a point within half the `resolution` of the last kept one, or within a quarter of it
/// of the chord from the last kept point to the next.
pub fn merge_points(path: &[Point], resolution: f64) -> Vec<Point> {
    let mut out: Vec<Point> = Vec::with_capacity(path.len());
    let mut skipped: Vec<Point> = Vec::new();
    for (i, &p) in path.iter().enumerate() {
        let Some(&anchor) = out.last() else {
            out.push(p);
            continue;
        };
        let last = i + 1 == path.len();
        if !last && p.dist(anchor) < resolution * 0.5 {
            skipped.push(p);
            continue;
        }
        if let Some(&next) = path.get(i + 1)
            && chord_holds(anchor, next, &skipped, p, resolution * 0.25)
        {
            skipped.push(p);
            continue;
        }
        if last && p.dist(anchor) < 1e-9 {
            continue;
        }
        out.push(p);
        skipped.clear();
    }
    out
}

/// Whether every point of `skipped` and `p` lies within `tol` of the chord `a`–`b`.
fn chord_holds(a: Point, b: Point, skipped: &[Point], p: Point, tol: f64) -> bool {
    skipped
        .iter()
        .chain(std::iter::once(&p))
        .all(|&q| distance_to_segment(q, a, b) <= tol)
}

/// Distance from `p` to the segment `a`–`b`.
pub fn distance_to_segment(p: Point, a: Point, b: Point) -> f64 {
    let ab = b - a;
    let l2 = ab.dot(ab);
    if l2 <= 1e-18 {
        return p.dist(a);
    }
    let t = ((p - a).dot(ab) / l2).clamp(0.0, 1.0);
    p.dist(a + ab * t)
}

/// The blocks that move along `path` (already merged) from rest to rest.
pub fn plan(path: &[Point], lim: &Limits) -> Vec<Block> {
    let lengths: Vec<f64> = path.windows(2).map(|w| w[0].dist(w[1])).collect();
    if lengths.is_empty() {
        return Vec::new();
    }
    let mut v = junction_speeds(path, &lengths, lim);
    limit_by_acceleration(&mut v, &lengths, lim.accel);
    let mut blocks = Vec::new();
    for (i, w) in path.windows(2).enumerate() {
        let cap = lim.speed.min(lengths[i] / lim.min_block);
        blocks.extend(profile(w[0], w[1], v[i], v[i + 1], cap, lim));
    }
    blocks
}

/// The highest speed at each vertex: the path's ends at `end_speed`, a corner as its
/// deviation allows, and never more than a short neighbouring segment allows (so that it
/// lasts `min_block` even at that speed).
fn junction_speeds(path: &[Point], lengths: &[f64], lim: &Limits) -> Vec<f64> {
    let n = path.len();
    let mut v = vec![0.0; n];
    let end = lim.end_speed.min(lengths[0] / lim.min_block);
    v[0] = end;
    v[n - 1] = lim.end_speed.min(lengths[n - 2] / lim.min_block);
    for i in 1..n - 1 {
        let a = path[i] - path[i - 1];
        let b = path[i + 1] - path[i];
        let cos = -(a.dot(b)) / (a.norm() * b.norm()).max(1e-18);
        let corner = if cos > 0.999_999 {
            lim.end_speed
        } else if cos < -0.999_999 {
            lim.speed
        } else {
            let s = (0.5 * (1.0 - cos)).sqrt();
            (lim.accel * lim.cornering * s / (1.0 - s)).sqrt()
        };
        let short = lengths[i - 1].min(lengths[i]) / lim.min_block;
        v[i] = corner
            .min(lim.speed)
            .min(short)
            .max(lim.end_speed.min(short));
    }
    v
}

/// Backward then forward pass: no segment asks for more than the acceleration.
fn limit_by_acceleration(v: &mut [f64], lengths: &[f64], accel: f64) {
    for i in (0..lengths.len()).rev() {
        let reach = (v[i + 1] * v[i + 1] + 2.0 * accel * lengths[i]).sqrt();
        v[i] = v[i].min(reach);
    }
    for i in 0..lengths.len() {
        let reach = (v[i] * v[i] + 2.0 * accel * lengths[i]).sqrt();
        v[i + 1] = v[i + 1].min(reach);
    }
}

/// One segment from `v0` to `v1`, cruising at most at `cap`: up to three pieces, the
/// pieces shorter than `min_block` folded into a neighbour.
fn profile(a: Point, b: Point, v0: f64, v1: f64, cap: f64, lim: &Limits) -> Vec<Block> {
    let len = a.dist(b);
    let peak = ((2.0 * lim.accel * len + v0 * v0 + v1 * v1) / 2.0)
        .sqrt()
        .min(cap)
        .max(v0.max(v1));
    let d_acc = ((peak * peak - v0 * v0) / (2.0 * lim.accel)).clamp(0.0, len);
    let d_dec = ((peak * peak - v1 * v1) / (2.0 * lim.accel)).clamp(0.0, len - d_acc);
    let d_cruise = (len - d_acc - d_dec).max(0.0);
    // pieces as (distance, start speed, end speed)
    let mut pieces: Vec<(f64, f64, f64)> =
        [(d_acc, v0, peak), (d_cruise, peak, peak), (d_dec, peak, v1)]
            .into_iter()
            .filter(|p| p.0 > 1e-9)
            .collect();
    if pieces.is_empty() {
        pieces.push((len, v0, v1));
    }
    fold_short(&mut pieces, lim.min_block);
    let dir = (b - a) * (1.0 / len.max(1e-18));
    let mut at = 0.0;
    let mut out = Vec::with_capacity(pieces.len());
    for (k, &(d, s0, s1)) in pieces.iter().enumerate() {
        let from = a + dir * at;
        at += d;
        let to = if k + 1 == pieces.len() {
            b
        } else {
            a + dir * at
        };
        out.push(Block {
            from,
            to,
            v0: s0,
            v1: s1,
        });
    }
    out
}

/// Merge every piece that lasts less than `min_block` with its shorter neighbour, into one
/// piece from the first's start speed to the second's end speed (a gentler acceleration
/// than either, since the distance grows and the speeds do not).
fn fold_short(pieces: &mut Vec<(f64, f64, f64)>, min_block: f64) {
    let seconds = |p: &(f64, f64, f64)| 2.0 * p.0 / (p.1 + p.2).max(1e-12);
    while pieces.len() > 1 {
        let Some(i) = pieces.iter().position(|p| seconds(p) < min_block) else {
            return;
        };
        let j = if i == 0 {
            1
        } else if i + 1 == pieces.len() || pieces[i - 1].0 <= pieces[i + 1].0 {
            i - 1
        } else {
            i + 1
        };
        let (lo, hi) = (i.min(j), i.max(j));
        let merged = (pieces[lo].0 + pieces[hi].0, pieces[lo].1, pieces[hi].2);
        pieces[lo] = merged;
        pieces.remove(hi);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lim() -> Limits {
        Limits {
            speed: 50.0,
            accel: 200.0,
            cornering: 0.127,
            min_block: 0.008,
            end_speed: 1.0,
        }
    }

    #[test]
    fn blocks_keep_the_limits_and_the_shortest_duration() {
        // a zigzag of short and long segments, as handwriting has
        let mut path = vec![Point::new(0.0, 0.0)];
        for i in 1..60 {
            let f = f64::from(i);
            path.push(Point::new(f * 0.3, (f * 0.7).sin() * 2.0));
        }
        path.push(Point::new(40.0, 0.0));
        let path = merge_points(&path, 1.0 / 80.0);
        let blocks = plan(&path, &lim());
        assert!(blocks.len() >= path.len() - 1);
        for w in blocks.windows(2) {
            assert!((w[0].v1 - w[1].v0).abs() < 1e-9, "speed jumps at a joint");
            assert!(w[0].to.dist(w[1].from) < 1e-9);
        }
        for b in &blocks {
            assert!(b.seconds() >= 0.008 - 1e-9, "{b:?} is too short");
            let a = (b.v1 * b.v1 - b.v0 * b.v0).abs() / (2.0 * b.length());
            assert!(a <= 200.0 + 1e-6, "{b:?} accelerates at {a}");
            assert!(b.v0 <= 50.0 + 1e-9 && b.v1 <= 50.0 + 1e-9);
        }
        assert!(blocks[0].v0 <= 1.0 && blocks.last().unwrap().v1 <= 1.0);
    }

    #[test]
    fn merging_keeps_shape_within_the_resolution() {
        let path: Vec<Point> = (0..=100)
            .map(|i| Point::new(f64::from(i) * 0.001, 0.0))
            .chain([Point::new(0.1, 5.0)])
            .collect();
        let m = merge_points(&path, 0.0125);
        assert_eq!(m.len(), 3, "{m:?}");
        for p in &path {
            let d = m
                .windows(2)
                .map(|w| distance_to_segment(*p, w[0], w[1]))
                .fold(f64::MAX, f64::min);
            assert!(d <= 0.0125 * 0.5, "{p:?} strays {d}");
        }
    }
}
