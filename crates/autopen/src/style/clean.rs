//! Raw isolated characters cleaned on the way in (issue 15, item 4). A character written in
//! a box of a grid sometimes carries a stroke of its neighbour (the AT&T grids have them:
//! an `e` with the dash of the next box), and now and then an instance is not the character
//! its label says at all. Modelled, either would become a variant of its own or pull the
//! character's mean shape off; they are left out of training and reported instead.

use super::samples::{Context, Instance};
use crate::geom::Point;
use crate::geom::polyline::{bounds, chamfer, length, point_polyline_distance, resample_step};
use std::collections::BTreeMap;

/// Least distance (x-heights) between a piece and the rest of its character for the piece
/// to count as detached.
const STRAY_GAP: f64 = 0.3;
/// Largest share of a character's ink a stray piece may have: a neighbour's stroke caught at
/// the edge of the box is a small part of it.
const STRAY_SHARE: f64 = 0.35;
/// How many times its peers' typical distance from one another an instance must stand off
/// from them to be an outlier.
const OUTLIER_FACTOR: f64 = 2.5;
/// ... and at least this far (x-heights): a tightly written character's instances are all
/// close, and a small difference is no outlier.
const OUTLIER_FLOOR: f64 = 0.3;
/// Fewest instances of a character (with the one judged) for the outlier test.
const OUTLIER_PEERS: usize = 4;
/// Sampling step of the compared shapes, x-heights.
const STEP: f64 = 0.05;

/// The detached pieces of an instance: far from every other piece and a small part of
/// its ink (index, distance, share of the ink).
fn detached(inst: &Instance) -> Vec<(usize, f64, f64)> {
    let total: f64 = inst
        .components
        .iter()
        .map(|c| length(c))
        .sum::<f64>()
        .max(1e-9);
    let mut out = Vec::new();
    for (k, c) in inst.components.iter().enumerate() {
        let gap = inst
            .components
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != k)
            .map(|(_, o)| {
                c.iter()
                    .map(|p| point_polyline_distance(*p, o))
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(f64::INFINITY, f64::min);
        let share = length(c) / total;
        if gap.is_finite() && gap > STRAY_GAP && share < STRAY_SHARE {
            out.push((k, gap, share));
        }
    }
    out
}

/// An instance's ink for comparing shapes: every piece resampled, centred on its box.
fn shape(inst: &Instance) -> Vec<Point> {
    let pts: Vec<Point> = inst
        .components
        .iter()
        .flat_map(|c| resample_step(c, STEP))
        .collect();
    let c = bounds(&pts).center();
    pts.into_iter().map(|p| p - c).collect()
}

/// Why an isolated instance is left out, among its `peers` (the other isolated instances
/// of its character written in the same kind of session), if it is.
fn fault(inst: &Instance, peers: &[&Instance], distances: Option<(f64, f64)>) -> Option<String> {
    let k = inst.topology();
    let fewer = peers.iter().filter(|p| p.topology() + 1 == k).count();
    let same = peers.iter().filter(|p| p.topology() == k).count();
    if fewer > same
        && let Some((_, gap, share)) = detached(inst).into_iter().next()
    {
        return Some(format!(
            "carries a stray stroke (a piece {gap:.2} x-heights from the rest, {:.0}% of its ink) that {fewer} of its {} other instances lack",
            100.0 * share,
            peers.len()
        ));
    }
    let (own, typical) = distances?;
    (own > OUTLIER_FACTOR * typical && own > OUTLIER_FLOOR).then(|| {
        format!(
            "is far from its other instances (median distance {own:.2} x-heights, against {typical:.2} among them)"
        )
    })
}

/// Leave out (and report in `skipped`) the isolated instances of `instances[from..]` that
/// carry a stray stroke or stand far off their character's other instances. Instances
/// before `from` (letters of words, which words index) are not touched.
pub fn clean_isolated(instances: &mut Vec<Instance>, from: usize, skipped: &mut Vec<String>) {
    let start = from.min(instances.len());
    let mut groups: BTreeMap<(char, Context), Vec<usize>> = BTreeMap::new();
    for (i, inst) in instances.iter().enumerate().skip(start) {
        groups.entry((inst.ch, inst.context)).or_default().push(i);
    }
    let mut drop = vec![false; instances.len()];
    for ((ch, _), idx) in &groups {
        let shapes: Vec<Vec<Point>> = idx.iter().map(|&i| shape(&instances[i])).collect();
        // Each instance's median distance to the others, and the typical one.
        let medians: Option<Vec<f64>> = (idx.len() >= OUTLIER_PEERS).then(|| {
            (0..idx.len())
                .map(|a| {
                    super::samples::median_of(
                        (0..idx.len())
                            .filter(|&b| b != a)
                            .map(|b| chamfer(&shapes[a], &shapes[b]))
                            .collect(),
                    )
                })
                .collect()
        });
        for (a, &i) in idx.iter().enumerate() {
            let peers: Vec<&Instance> = idx
                .iter()
                .filter(|&&j| j != i)
                .map(|&j| &instances[j])
                .collect();
            let distances = medians.as_ref().map(|m| {
                let others: Vec<f64> = (0..m.len()).filter(|&b| b != a).map(|b| m[b]).collect();
                (m[a], super::samples::median_of(others))
            });
            if let Some(why) = fault(&instances[i], &peers, distances) {
                skipped.push(format!(
                    "{}: isolated '{ch}' {why}; not used",
                    instances[i].origin
                ));
                drop[i] = true;
            }
        }
    }
    let mut k = 0;
    instances.retain(|_| {
        let keep = !drop[k];
        k += 1;
        keep
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inst(ch: char, comps: Vec<Vec<Point>>) -> Instance {
        Instance {
            ch,
            context: Context::Isolated(None),
            delayed: vec![false; comps.len()],
            start: comps[0][0],
            finish: *comps[comps.len() - 1].last().unwrap_or(&comps[0][0]),
            components: comps,
            origin: "test".into(),
        }
    }

    fn ring(cx: f64, r: f64) -> Vec<Point> {
        (0..=40)
            .map(|i| {
                let t = i as f64 / 40.0 * std::f64::consts::TAU;
                Point::new(cx + r * t.cos(), -0.5 + 0.5 * t.sin())
            })
            .collect()
    }

    #[test]
    fn a_stray_stroke_and_an_outlier_are_left_out_and_reported() {
        let dash = vec![Point::new(0.9, -0.5), Point::new(1.1, -0.5)];
        let mut v = vec![
            // A word letter before `from` is never touched, whatever it looks like.
            inst('o', vec![ring(0.0, 0.5), dash.clone()]),
            inst('o', vec![ring(0.0, 0.5)]),
            inst('o', vec![ring(0.0, 0.52)]),
            inst('o', vec![ring(0.0, 0.48)]),
            inst('o', vec![ring(0.0, 0.5), dash.clone()]),
            // Far off the others: a bar, not an o.
            inst(
                'o',
                vec![vec![Point::new(-1.5, 0.0), Point::new(1.5, -1.0)]],
            ),
            // An i's dot is detached too, but every i has one.
            inst(
                'i',
                vec![
                    vec![Point::new(0.0, 0.0), Point::new(0.0, -1.0)],
                    vec![Point::new(0.0, -1.5), Point::new(0.02, -1.5)],
                ],
            ),
            inst(
                'i',
                vec![
                    vec![Point::new(0.0, 0.0), Point::new(0.0, -1.0)],
                    vec![Point::new(0.0, -1.6), Point::new(0.02, -1.6)],
                ],
            ),
        ];
        let mut skipped = Vec::new();
        clean_isolated(&mut v, 1, &mut skipped);
        assert_eq!(v.len(), 6, "{skipped:?}");
        assert_eq!(v[0].components.len(), 2, "the word letter stays");
        assert!(
            v[1..]
                .iter()
                .all(|i| i.ch == 'i' || i.components.len() == 1)
        );
        assert_eq!(skipped.len(), 2, "{skipped:?}");
        assert!(skipped[0].contains("stray stroke"), "{skipped:?}");
        assert!(
            skipped[1].contains("far from its other instances"),
            "{skipped:?}"
        );
        assert_eq!(v.iter().filter(|i| i.ch == 'i').count(), 2);
    }
}
