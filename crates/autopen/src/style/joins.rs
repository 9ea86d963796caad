//! Start and finish groups, cursive probabilities and learned joins (Chen et al. 2015, §4.4).
//!
//! The writing cell is cut into six zones: three bands (above the x-height line, between
//! baseline and x-height line, below the baseline) times two halves (left and right of the
//! character's centre), numbered G1…G6 row by row. Each character gets the zone of the
//! median of its instances' first points (start group) and of the points where its main body
//! ends (finish group). The probability that the writer joins `i` to `j` is the joined share
//! of that pair in the writer's words, or, for a pair never seen, the joined share of all
//! pairs from `i`'s finish group to `j`'s start group.

use crate::geom::Point;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Number of start/finish zones.
pub const ZONES: usize = 6;

/// Band boundaries in style units (y down, baseline 0, x-height line −1), with some slack so
/// that a stroke ending *on* the x-height line (v, r) counts as the middle band.
const TOP_BAND: f64 = -1.25;
const BOTTOM_BAND: f64 = 0.25;

/// The zone (1…6) of a point in a character's frame (x relative to its centre).
pub fn zone(p: Point) -> u8 {
    let band = if p.y < TOP_BAND {
        0
    } else if p.y > BOTTOM_BAND {
        2
    } else {
        1
    };
    let half = if p.x < 0.0 { 0 } else { 1 };
    (band * 2 + half + 1) as u8
}

/// Joined and total counts of a pair (or a group of pairs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PairCount {
    /// Occurrences written without a pen lift.
    pub joined: u32,
    /// All occurrences as adjacent letters of a word.
    pub seen: u32,
}

impl PairCount {
    /// Joined share, if the pair was seen.
    pub fn rate(&self) -> Option<f64> {
        (self.seen > 0).then(|| self.joined as f64 / self.seen as f64)
    }

    /// Count one occurrence.
    pub fn add(&mut self, joined: bool) {
        self.seen += 1;
        if joined {
            self.joined += 1;
        }
    }
}

/// Where a cursive probability came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProbabilitySource {
    /// The pair itself was seen in the writer's words (`P_data`).
    Data,
    /// Pairs of the same finish → start groups were seen (`P_group`).
    Group,
    /// Nothing comparable was seen: the writer's overall join rate.
    Overall,
}

/// The writer's joining habits.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Cursive {
    /// Start group (1…6) of each character.
    pub start_group: BTreeMap<String, u8>,
    /// Finish group (1…6) of each character.
    pub finish_group: BTreeMap<String, u8>,
    /// Counts per observed pair, keyed by the two characters ("th").
    pub pairs: BTreeMap<String, PairCount>,
    /// Counts per (finish group of the first, start group of the second), row-major 6 × 6.
    pub groups: Vec<PairCount>,
    /// Counts over all pairs.
    pub overall: PairCount,
}

impl Cursive {
    /// The probability that the writer joins `a` to `b`, and where it came from.
    pub fn probability(&self, a: char, b: char) -> (f64, ProbabilitySource) {
        if let Some(r) = self.pairs.get(&pair_key(a, b)).and_then(PairCount::rate) {
            return (r, ProbabilitySource::Data);
        }
        if let (Some(f), Some(s)) = (self.finish(a), self.start(b))
            && let Some(r) = self.groups.get(group_index(f, s)).and_then(PairCount::rate)
        {
            return (r, ProbabilitySource::Group);
        }
        (
            self.overall.rate().unwrap_or(0.0),
            ProbabilitySource::Overall,
        )
    }

    /// Start group of a character, if known.
    pub fn start(&self, c: char) -> Option<u8> {
        let mut buf = [0u8; 4];
        self.start_group.get(&*c.encode_utf8(&mut buf)).copied()
    }

    /// Finish group of a character, if known.
    pub fn finish(&self, c: char) -> Option<u8> {
        let mut buf = [0u8; 4];
        self.finish_group.get(&*c.encode_utf8(&mut buf)).copied()
    }

    /// Number of distinct pairs the writer joined at least once.
    pub fn joined_pairs(&self) -> usize {
        self.pairs.values().filter(|p| p.joined > 0).count()
    }
}

/// Map key of a pair.
pub fn pair_key(a: char, b: char) -> String {
    let mut s = String::with_capacity(8);
    s.push(a);
    s.push(b);
    s
}

/// Index of (finish group, start group) in [`Cursive::groups`].
pub fn group_index(finish: u8, start: u8) -> usize {
    (finish.clamp(1, 6) as usize - 1) * ZONES + (start.clamp(1, 6) as usize - 1)
}

/// One learned join of a pair: the joining trajectory and the shape parameters of the first
/// letter as it was written before the join (the β of Eq. 8).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JoinSample {
    /// The trajectory from where the first letter finishes to where the second starts,
    /// relative to the first letter's finish (style units); last point = the second's start.
    pub path: Vec<Point>,
    /// Which variant of the first letter was written.
    pub variant: usize,
    /// Its shape parameters in that variant's modes.
    pub beta: Vec<f64>,
    /// Which variant of the second letter was written (`None` when its instance went into no
    /// model, and in styles trained before it was recorded): the writer joins into
    /// particular forms of a letter, e.g. a t started at its foot after a join from below.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub next_variant: Option<usize>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zones_follow_figure_five() {
        // h and l start top-left (G1); r and v finish middle-right (G4).
        assert_eq!(zone(Point::new(-0.3, -2.0)), 1);
        assert_eq!(zone(Point::new(0.4, -1.0)), 4);
        assert_eq!(zone(Point::new(0.4, -1.6)), 2);
        assert_eq!(zone(Point::new(-0.2, -0.1)), 3);
        assert_eq!(zone(Point::new(-0.2, 0.8)), 5);
        assert_eq!(zone(Point::new(0.2, 0.8)), 6);
    }

    #[test]
    fn probability_falls_back_to_groups_then_overall() {
        let mut c = Cursive {
            groups: vec![PairCount::default(); 36],
            ..Default::default()
        };
        c.start_group.insert("n".into(), 3);
        c.finish_group.insert("a".into(), 4);
        c.finish_group.insert("o".into(), 4);
        c.start_group.insert("m".into(), 3);
        let mut p = PairCount::default();
        p.add(true);
        p.add(false);
        c.pairs.insert("an".into(), p);
        c.groups[group_index(4, 3)] = p;
        c.overall = PairCount {
            joined: 1,
            seen: 10,
        };
        assert_eq!(c.probability('a', 'n'), (0.5, ProbabilitySource::Data));
        assert_eq!(c.probability('o', 'm'), (0.5, ProbabilitySource::Group));
        assert_eq!(c.probability('x', 'y'), (0.1, ProbabilitySource::Overall));
    }
}
