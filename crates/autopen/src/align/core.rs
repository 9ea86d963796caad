//! The core both transcript aligners share (tablet ink, [`super::ink`]; scanned lines,
//! [`crate::align::scan`]): a line's ink split into its transcript's words at the widest
//! gaps ([`word_groups`]), and a word cut into its letters by dynamic programming over cut
//! candidates ([`best_partition`]): every letter scored by its own two cuts, so one letter
//! that comes out wide does not push every later cut off its place. What a candidate is
//! (a column of a scan, a point on the pen path) and what a letter costs (its width against
//! the writer's, its shape against the writer's own letters) is the caller's.

use std::ops::Range;

/// The strokes of one word of a line, as [`word_groups`] found them.
#[derive(Clone, Debug, PartialEq)]
pub struct WordGroup {
    /// The strokes (indices into the line's strokes), by their left ends.
    pub strokes: Vec<usize>,
    /// How many separate pieces of ink (clusters of strokes overlapping in x) it holds.
    pub clusters: usize,
}

/// Split a line's strokes, given as their horizontal extents `(left, right)`, into `words`
/// words: strokes that overlap in x are one cluster, and the words are separated at the
/// `words - 1` widest gaps between clusters. Fails with a message when there are fewer
/// clusters than words (the ink cannot hold the text).
pub fn word_groups(spans: &[(f64, f64)], words: usize) -> Result<Vec<WordGroup>, String> {
    if words == 0 {
        return Err("the line has no text".into());
    }
    let clusters = clusters(spans);
    if clusters.len() < words {
        return Err(format!(
            "found {} separate pieces of ink for {} words",
            clusters.len(),
            words
        ));
    }
    let mut gaps: Vec<(f64, usize)> = (1..clusters.len())
        .map(|k| (clusters[k].0 - clusters[k - 1].1, k))
        .collect();
    gaps.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut cuts: Vec<usize> = gaps[..words - 1].iter().map(|g| g.1).collect();
    cuts.sort_unstable();
    Ok(groups_at(&cuts, &clusters, spans))
}

/// Millimetres per unit of expected word width: the line's extent less its `words - 1`
/// widest gaps (the word spaces it must hold), shared out over the expected widths.
/// `gaps` are the non-negative gaps between the line's pieces.
fn width_unit(gaps: &[f64], words: usize, extent: f64, expected: &[f64]) -> f64 {
    let mut sorted = gaps.to_vec();
    sorted.sort_by(|a, b| b.total_cmp(a));
    let spaces: f64 = sorted.iter().take(words.saturating_sub(1)).sum();
    (extent - spaces).max(1e-9) / expected.iter().sum::<f64>().max(1e-9)
}

/// The cost of a word `width` mm wide where its text asks for `want` mm (`unit` mm per
/// unit of expected width keeps a short word's cost from blowing up).
fn width_cost(want: f64, unit: f64, width: f64) -> f64 {
    let d = (width - want) / (want + unit);
    WIDTH_WEIGHT * d * d
}

/// Split a line's strokes (horizontal extents) into words whose widths are expected in
/// proportion to `expected` (one weight per word, such as the sum of its letters' typical
/// widths): the cuts between clusters of overlapping strokes chosen together
/// ([`best_partition`]) so that wide gaps separate words and every word is about as wide
/// as its text asks. Widest gaps alone take a printed hand's loose letter spacing ("p , v")
/// for word spaces and join two words that stand close.
pub fn fitted_word_groups(
    spans: &[(f64, f64)],
    expected: &[f64],
) -> Result<Vec<WordGroup>, String> {
    let words = expected.len();
    if words == 0 {
        return Err("the line has no text".into());
    }
    let cl = clusters(spans);
    if cl.len() < words {
        return Err(format!(
            "found {} separate pieces of ink for {} words",
            cl.len(),
            words
        ));
    }
    let gaps: Vec<f64> = (1..cl.len())
        .map(|k| (cl[k].0 - cl[k - 1].1).max(0.0))
        .collect();
    let unit = width_unit(&gaps, words, cl[cl.len() - 1].1 - cl[0].0, expected);
    let cuts = best_partition(
        words,
        cl.len(),
        |w, a, b| width_cost(expected[w] * unit, unit, cl[b - 1].1 - cl[a].0),
        |p| -gaps[p - 1] / unit,
        |_, b| 0..b,
    )
    .map(|c| c.0)
    .ok_or("no way to place the words")?;
    Ok(groups_at(&cuts, &cl, spans))
}

/// Split a line's strokes, given in writing order as their horizontal extents, into words
/// whose widths are expected in proportion to `expected`, cutting between strokes in
/// writing order rather than between clusters of overlapping strokes: a joined writer's
/// words run so close that a slanted ascender or a long final stroke overlaps the next
/// word, and one cluster then holds two words. Every stroke boundary is a candidate, its
/// gap the next stroke's left end less the furthest right end written before it (negative
/// before an i dot or a t bar going back over its word, so those stay with their word);
/// the cuts are chosen together ([`best_partition`]) so that the words' widths follow
/// their text and the gaps cut are wide.
pub fn ordered_word_groups(
    spans: &[(f64, f64)],
    expected: &[f64],
) -> Result<Vec<WordGroup>, String> {
    let words = expected.len();
    if words == 0 {
        return Err("the line has no text".into());
    }
    if spans.len() < words {
        return Err(format!("found {} strokes for {} words", spans.len(), words));
    }
    let mut right = f64::NEG_INFINITY;
    let gaps: Vec<f64> = spans
        .iter()
        .map(|&(a, b)| {
            let g = a - right;
            right = right.max(b);
            g
        })
        .collect();
    let left = spans.iter().map(|s| s.0).fold(f64::INFINITY, f64::min);
    let between: Vec<f64> = gaps[1..].iter().map(|g| g.max(0.0)).collect();
    let unit = width_unit(&between, words, right - left, expected);
    let extent = |a: usize, b: usize| {
        spans[a..b]
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |e, s| {
                (e.0.min(s.0), e.1.max(s.1))
            })
    };
    let cuts = best_partition(
        words,
        spans.len(),
        |w, a, b| {
            let (l, r) = extent(a, b);
            width_cost(expected[w] * unit, unit, r - l)
        },
        |p| -gaps[p] / unit,
        |_, b| 0..b,
    )
    .map(|c| c.0)
    .ok_or("no way to place the words")?;
    let mut out = Vec::with_capacity(words);
    let mut start = 0;
    for &c in cuts.iter().chain(std::iter::once(&spans.len())) {
        let mut strokes: Vec<usize> = (start..c).collect();
        strokes.sort_by(|&a, &b| spans[a].0.total_cmp(&spans[b].0));
        out.push(WordGroup {
            clusters: clusters(&spans[start..c]).len(),
            strokes,
        });
        start = c;
    }
    Ok(out)
}

/// The word groups that cutting the clusters before each of `cuts` (sorted cluster
/// indices) makes, each word's strokes in left-to-right order.
fn groups_at(
    cuts: &[usize],
    clusters: &[(f64, f64, Vec<usize>)],
    spans: &[(f64, f64)],
) -> Vec<WordGroup> {
    let mut out = Vec::with_capacity(cuts.len() + 1);
    let mut start = 0;
    for &c in cuts.iter().chain(std::iter::once(&clusters.len())) {
        let mut strokes: Vec<usize> = clusters[start..c]
            .iter()
            .flat_map(|c| c.2.iter().copied())
            .collect();
        strokes.sort_by(|&a, &b| spans[a].0.total_cmp(&spans[b].0));
        out.push(WordGroup {
            strokes,
            clusters: c - start,
        });
        start = c;
    }
    out
}

/// The words of a text (runs without whitespace) with their character offsets.
pub fn words_of(text: &str) -> Vec<(usize, String)> {
    let chars: Vec<char> = text.chars().collect();
    let mut words = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        if chars[i].is_whitespace() {
            i += 1;
            continue;
        }
        let s = i;
        while i < chars.len() && !chars[i].is_whitespace() {
            i += 1;
        }
        words.push((s, chars[s..i].iter().collect()));
    }
    words
}

/// Weight of a word's width deviating from its text's against the gaps that bound it.
const WIDTH_WEIGHT: f64 = 2.0;

/// Clusters of strokes overlapping in x, left to right: (left, right, strokes).
fn clusters(spans: &[(f64, f64)]) -> Vec<(f64, f64, Vec<usize>)> {
    let mut order: Vec<usize> = (0..spans.len()).collect();
    order.sort_by(|&a, &b| spans[a].0.total_cmp(&spans[b].0));
    let mut out: Vec<(f64, f64, Vec<usize>)> = Vec::new();
    for k in order {
        let (a, b) = spans[k];
        match out.last_mut() {
            Some(c) if a <= c.1 => {
                c.1 = c.1.max(b);
                c.2.push(k);
            }
            _ => out.push((a, b, vec![k])),
        }
    }
    out
}

/// The cheapest way to cut positions `0..=last` into `letters` consecutive letters: cut
/// positions `p_0 = 0 < p_1 < … < p_letters = last`, minimising
/// `Σ_k letter(k, p_k, p_{k+1}) + Σ_{0<k<letters} cut(p_k)`. `starts(k, b)` bounds the
/// first positions worth trying for letter `k` ending at `b` (a caller that knows how long
/// a letter can be prunes the rest; it is clipped to `0..b`); a letter of infinite cost is
/// impossible. Ties go to the earliest position. Returns the inner cuts `p_1 … p_{letters-1}`
/// and the total cost, or `None` when no placement is finite.
pub fn best_partition(
    letters: usize,
    last: usize,
    mut letter: impl FnMut(usize, usize, usize) -> f64,
    cut: impl Fn(usize) -> f64,
    starts: impl Fn(usize, usize) -> Range<usize>,
) -> Option<(Vec<usize>, f64)> {
    best_partition_bounded(letters, last, |k, a, b, _| letter(k, a, b), cut, starts)
}

/// What a letter's cost must come under for the dynamic program to take it: a letter
/// tried after cuts costing `base` can only beat the best found so far, `limit`, if
/// `base + cost < limit` (or `<=` when it would win a tie, starting earlier).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bound {
    /// The cost of the cuts before the letter.
    pub base: f64,
    /// The best total found so far (infinity: every cost matters).
    pub limit: f64,
    /// Whether a total equal to `limit` would still be taken.
    pub ties_win: bool,
}

impl Bound {
    /// No bound: the letter's exact cost is wanted.
    pub const NONE: Bound = Bound {
        base: 0.0,
        limit: f64::INFINITY,
        ties_win: false,
    };

    /// Whether a letter costing `cost` (or more) cannot be taken.
    pub fn rules_out(&self, cost: f64) -> bool {
        let total = self.base + cost;
        if self.ties_win {
            total > self.limit
        } else {
            total >= self.limit
        }
    }
}

/// [`best_partition`] telling the letter what it must come under: `letter(k, a, b, bound)`
/// returns its cost, or, when `bound.rules_out(cost)`, may instead return any value the
/// bound rules out too (infinity, say), so a costly letter can be given up on midway.
/// The cuts and cost found are the same either way.
pub fn best_partition_bounded(
    letters: usize,
    last: usize,
    mut letter: impl FnMut(usize, usize, usize, Bound) -> f64,
    cut: impl Fn(usize) -> f64,
    starts: impl Fn(usize, usize) -> Range<usize>,
) -> Option<(Vec<usize>, f64)> {
    if letters == 0 {
        return None;
    }
    if letters == 1 {
        let c = letter(0, 0, last, Bound::NONE);
        return c.is_finite().then(|| (Vec::new(), c));
    }
    // best[k][p]: cheapest cuts for letters 0..=k with letter k ending at inner cut p.
    let mut best = vec![vec![f64::INFINITY; last]; letters - 1];
    let mut from = vec![vec![usize::MAX; last]; letters - 1];
    for (p, slot) in best[0].iter_mut().enumerate().skip(1) {
        let c = letter(0, 0, p, Bound::NONE);
        if c.is_finite() {
            *slot = c + cut(p);
        }
    }
    for k in 1..letters - 1 {
        let (done, rest) = best.split_at_mut(k);
        for p in 1..last {
            let r = clip(starts(k, p), p);
            // Where the letter ending one position earlier starts best is a good first guess.
            let guess = from[k][p - 1];
            let (m, arg) =
                cheapest_start(&done[k - 1], r, guess, |a, bound| letter(k, a, p, bound));
            if m < f64::INFINITY {
                rest[0][p] = m + cut(p);
                from[k][p] = arg;
            }
        }
    }
    let k = letters - 1;
    let r = clip(starts(k, last), last);
    let guess = usize::MAX;
    let (m, arg) = cheapest_start(&best[k - 1], r, guess, |a, bound| letter(k, a, last, bound));
    if m == f64::INFINITY {
        return None;
    }
    Some((backtrack(&from, arg), m))
}

/// The cheapest of `prev[a] + letter(a)` over the starts `a` in `r` (the earliest on a
/// tie), and that start; infinity when none is finite. `guess` (if in `r`) is tried first:
/// a cheap one found early lets the bound rule the others out sooner. The order changes
/// nothing found, as the cheapest and earliest start wins in any order.
fn cheapest_start(
    prev: &[f64],
    r: Range<usize>,
    guess: usize,
    mut letter: impl FnMut(usize, Bound) -> f64,
) -> (f64, usize) {
    let (mut m, mut arg) = (f64::INFINITY, usize::MAX);
    let guess = r.contains(&guess).then_some(guess);
    for a in guess.into_iter().chain(r.filter(|&a| Some(a) != guess)) {
        if prev[a] == f64::INFINITY {
            continue;
        }
        let ties_win = a < arg;
        let bound = Bound {
            base: prev[a],
            limit: m,
            ties_win,
        };
        let c = prev[a] + letter(a, bound);
        if c < m || (ties_win && c == m && c < f64::INFINITY) {
            m = c;
            arg = a;
        }
    }
    (m, arg)
}

/// The inner cuts that end with the last letter starting at `arg`, following `from`.
fn backtrack(from: &[Vec<usize>], arg: usize) -> Vec<usize> {
    let mut cuts = vec![0; from.len()];
    let mut p = arg;
    for k in (0..from.len()).rev() {
        cuts[k] = p;
        if k > 0 {
            p = from[k][p];
        }
    }
    cuts
}

/// `r` limited to the inner positions before `b`.
fn clip(r: Range<usize>, b: usize) -> Range<usize> {
    r.start.max(1)..r.end.min(b)
}

/// Typical advance of a character relative to an `n` (for placing the first cuts).
pub fn char_weight(c: char) -> f64 {
    match c {
        'i' | 'l' | 'j' | '.' | ',' | '\'' | '!' | ':' | ';' => 0.45,
        'f' | 't' | 'r' | 'I' => 0.65,
        'm' | 'w' => 1.5,
        'M' | 'W' => 1.6,
        c if c.is_ascii_uppercase() => 1.2,
        _ => 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partition_finds_the_cheapest_cuts() {
        // Seven positions, three letters each ideally two positions long, cut 3 is costly.
        let cost = |_k: usize, a: usize, b: usize| ((b - a) as f64 - 2.0).powi(2);
        let cut = |p: usize| match p {
            4 => 10.0,
            1 | 3 => 0.5,
            _ => 0.0,
        };
        let (cuts, c) = best_partition(3, 6, cost, cut, |_, b| 0..b).unwrap();
        assert_eq!(cuts, vec![2, 5]);
        assert_eq!(c, 2.0);
        // Impossible: more letters than positions.
        assert!(best_partition(8, 6, cost, |_| 0.0, |_, b| 0..b).is_none());
        // One letter takes everything.
        assert_eq!(
            best_partition(1, 6, cost, |_| 0.0, |_, b| 0..b).unwrap().0,
            Vec::<usize>::new()
        );
    }

    #[test]
    fn a_bounded_letter_that_gives_up_finds_the_same_cuts() {
        // Whole-number costs, so that ties are common; a letter that gives up whenever the
        // bound allows must change neither the cuts nor the cost.
        let cost = |k: usize, a: usize, b: usize| ((a * 7 + b * 3 + k * 5) % 4) as f64;
        let cut = |p: usize| (p % 2) as f64;
        for (letters, last) in [(2, 5), (3, 9), (4, 12), (5, 16)] {
            let plain = best_partition(letters, last, cost, cut, |_, b| 0..b);
            let bounded = best_partition_bounded(
                letters,
                last,
                |k, a, b, bound: Bound| {
                    let c = cost(k, a, b);
                    if bound.rules_out(c) { f64::INFINITY } else { c }
                },
                cut,
                |_, b| b.saturating_sub(4)..b,
            );
            let narrow = best_partition(letters, last, cost, cut, |_, b| b.saturating_sub(4)..b);
            assert_eq!(
                plain,
                plain_ascending(letters, last, cost, cut, |_, b| 0..b)
            );
            let four = |_: usize, b: usize| b.saturating_sub(4)..b;
            assert_eq!(narrow, plain_ascending(letters, last, cost, cut, four));
            assert_eq!(bounded, narrow, "{letters} letters over {last}");
        }
    }

    /// The dynamic program trying every start in ascending order, to hold the guessing and
    /// bounding one to.
    fn plain_ascending(
        letters: usize,
        last: usize,
        letter: impl Fn(usize, usize, usize) -> f64,
        cut: impl Fn(usize) -> f64,
        starts: impl Fn(usize, usize) -> Range<usize>,
    ) -> Option<(Vec<usize>, f64)> {
        let mut best = vec![vec![f64::INFINITY; last + 1]; letters];
        let mut from = vec![vec![usize::MAX; last + 1]; letters];
        for (p, slot) in best[0].iter_mut().enumerate().take(last).skip(1) {
            *slot = letter(0, 0, p) + cut(p);
        }
        for k in 1..letters {
            let ends: Vec<usize> = if k + 1 == letters {
                vec![last]
            } else {
                (1..last).collect()
            };
            for p in ends {
                for a in clip(starts(k, p), p) {
                    let c = best[k - 1][a] + letter(k, a, p);
                    if c < best[k][p] {
                        (best[k][p], from[k][p]) = (c, a);
                    }
                }
                if k + 1 < letters && best[k][p] < f64::INFINITY {
                    best[k][p] += cut(p);
                }
            }
        }
        let m = best[letters - 1][last];
        let mut cuts = vec![0; letters - 1];
        let mut p = last;
        for k in (1..letters).rev() {
            p = from[k][p];
            cuts[k - 1] = p;
        }
        m.is_finite().then_some((cuts, m))
    }

    #[test]
    fn words_split_at_the_widest_gaps() {
        let spans = [
            (0.0, 2.0),
            (1.5, 3.0),
            (3.5, 5.0),
            (9.0, 10.0),
            (14.0, 15.0),
        ];
        let g = word_groups(&spans, 3).unwrap();
        assert_eq!(g[0].strokes, vec![0, 1, 2]);
        assert_eq!(g[0].clusters, 2);
        assert_eq!(g[1].strokes, vec![3]);
        assert_eq!(g[2].strokes, vec![4]);
        assert!(word_groups(&spans, 5).is_err());
        assert!(word_groups(&spans, 0).is_err());
    }
}
