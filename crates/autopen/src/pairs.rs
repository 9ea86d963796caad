//! Letter-pair frequencies and the coverage of a text (Chen et al. 2015, appendix): which
//! adjacent lower-case letter pairs a text contains, and what share of English pair frequency
//! those pairs make up. The sample sheet's words and paragraph are chosen with this, so that
//! the writer's joins are seen for the pairs that matter, and a style's summary reports how
//! many of the most frequent pairs its training words showed.

use crate::{Error, Result};
use std::path::Path;

/// The committed pair table (derived from the King James Bible; see `config/pairs/README.md`).
pub const DEFAULT_TABLE: &str = include_str!("../../../config/pairs/english-kjv.tsv");

/// The name the default table reports as its source.
pub const DEFAULT_TABLE_NAME: &str = "config/pairs/english-kjv.tsv";

/// Index of a letter pair `(a, b)` (both `a`–`z`) in a 26×26 table.
fn pair_index(a: u8, b: u8) -> usize {
    (a - b'a') as usize * 26 + (b - b'a') as usize
}

/// Call `f` for every adjacent pair of letters inside a word of `text` (letters are case
/// folded; any non-letter, an apostrophe included, separates words).
fn for_each_pair(text: &str, mut f: impl FnMut(u8, u8)) {
    let mut prev: Option<u8> = None;
    for c in text.chars() {
        if c.is_ascii_alphabetic() {
            let l = c.to_ascii_lowercase() as u8;
            if let Some(p) = prev {
                f(p, l);
            }
            prev = Some(l);
        } else {
            prev = None;
        }
    }
}

/// How often each ordered pair of adjacent letters occurs in a reference corpus.
#[derive(Clone, Debug, PartialEq)]
pub struct PairTable {
    counts: Vec<u64>,
    /// Where the counts came from (written as a comment line of the table file).
    pub provenance: String,
}

/// What share of the pair frequency a text covers.
#[derive(Clone, Debug, PartialEq)]
pub struct Coverage {
    /// Distinct pairs of the text that occur in the table, most frequent first.
    pub covered: Vec<(String, u64)>,
    /// Pairs of the table the text lacks, most frequent first.
    pub missing: Vec<(String, u64)>,
    /// Share of the table's total pair count that the covered pairs make up, 0–1.
    pub share: f64,
}

impl PairTable {
    /// Count the pairs of a corpus text.
    pub fn from_text(text: &str, provenance: impl Into<String>) -> Self {
        let mut counts = vec![0u64; 26 * 26];
        for_each_pair(text, |a, b| counts[pair_index(a, b)] += 1);
        PairTable {
            counts,
            provenance: provenance.into(),
        }
    }

    /// The committed default table.
    pub fn default_table() -> Result<Self> {
        Self::parse(DEFAULT_TABLE, Path::new(DEFAULT_TABLE_NAME))
    }

    /// Parse the table format: `#` comment lines (the first is the provenance), then one
    /// `pair<TAB>count` line per pair.
    pub fn parse(text: &str, file: &Path) -> Result<Self> {
        let mut counts = vec![0u64; 26 * 26];
        let mut provenance = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.trim_end_matches('\r');
            if let Some(c) = line.strip_prefix('#') {
                provenance.push(c.trim().to_string());
                continue;
            }
            if line.trim().is_empty() {
                continue;
            }
            let mut it = line.split('\t');
            let (Some(pair), Some(count), None) = (it.next(), it.next(), it.next()) else {
                return Err(Error::parse(file, i + 1, "expected `pair<TAB>count`"));
            };
            let p = pair.as_bytes();
            if p.len() != 2 || !p.iter().all(|c| c.is_ascii_lowercase()) {
                return Err(Error::parse(
                    file,
                    i + 1,
                    format!("`{pair}` is not a pair of letters a-z"),
                ));
            }
            let n: u64 = count
                .trim()
                .parse()
                .map_err(|_| Error::parse(file, i + 1, format!("`{count}` is not a count")))?;
            counts[pair_index(p[0], p[1])] = n;
        }
        if counts.iter().all(|&c| c == 0) {
            return Err(Error::parse(file, 0, "the pair table has no counts"));
        }
        Ok(PairTable {
            counts,
            provenance: provenance.join(" "),
        })
    }

    /// Read a table file.
    pub fn read(path: &Path) -> Result<Self> {
        Self::parse(&crate::error::read_text(path)?, path)
    }

    /// The table in its file format, pairs by decreasing count (zero counts left out).
    pub fn to_tsv(&self) -> String {
        let mut out = String::new();
        for l in self.provenance.lines() {
            out.push_str(&format!("# {l}\n"));
        }
        for (p, n) in self.ranked() {
            out.push_str(&format!("{p}\t{n}\n"));
        }
        out
    }

    /// The count of pair `ab` (0 for anything but two letters a–z).
    pub fn count(&self, pair: &str) -> u64 {
        let p = pair.as_bytes();
        if p.len() == 2 && p.iter().all(|c| c.is_ascii_lowercase()) {
            self.counts[pair_index(p[0], p[1])]
        } else {
            0
        }
    }

    /// Sum of all counts.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// All pairs with a non-zero count, most frequent first (ties alphabetical).
    pub fn ranked(&self) -> Vec<(String, u64)> {
        let mut v: Vec<(String, u64)> = (0..26 * 26)
            .filter(|&i| self.counts[i] > 0)
            .map(|i| {
                let s = [b'a' + (i / 26) as u8, b'a' + (i % 26) as u8];
                (String::from_utf8_lossy(&s).into_owned(), self.counts[i])
            })
            .collect();
        v.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        v
    }

    /// The distinct pairs of `text` (as 26×26 flags).
    fn pairs_of(text: &str) -> Vec<bool> {
        let mut seen = vec![false; 26 * 26];
        for_each_pair(text, |a, b| seen[pair_index(a, b)] = true);
        seen
    }

    /// Which pairs `text` covers and their share of this table's frequency.
    pub fn coverage(&self, text: &str) -> Coverage {
        let seen = Self::pairs_of(text);
        let total = self.total().max(1) as f64;
        let (covered, missing): (Vec<_>, Vec<_>) = self
            .ranked()
            .into_iter()
            .partition(|(p, _)| seen[pair_index(p.as_bytes()[0], p.as_bytes()[1])]);
        let share = covered.iter().map(|(_, n)| *n as f64).sum::<f64>() / total;
        Coverage {
            covered,
            missing,
            share,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_pairs_inside_words_only() {
        let t = PairTable::from_text("The then, t-h; THE", "test");
        assert_eq!(t.count("th"), 3);
        assert_eq!(t.count("he"), 3);
        assert_eq!(t.count("en"), 1);
        assert_eq!(t.count("et"), 0);
        assert_eq!(t.total(), 7);
    }

    #[test]
    fn table_round_trips_and_rejects_bad_lines() {
        let t = PairTable::from_text("hello world", "a test corpus");
        let back = PairTable::parse(&t.to_tsv(), Path::new("x.tsv")).unwrap();
        assert_eq!(back, t);
        let e = PairTable::parse("# x\nab\t3\nabc\t1\n", Path::new("x.tsv")).unwrap_err();
        assert!(e.to_string().contains("x.tsv:3"), "{e}");
    }

    #[test]
    fn coverage_share() {
        let t = PairTable::from_text("ab ab ab cd", "t");
        let c = t.coverage("AB!");
        assert!((c.share - 0.75).abs() < 1e-12);
        assert_eq!(c.missing, vec![("cd".to_string(), 1)]);
    }

    #[test]
    fn default_table_is_english() {
        let t = PairTable::default_table().unwrap();
        let r = t.ranked();
        assert!(r.len() > 300, "{} pairs", r.len());
        assert!(["th", "he"].contains(&r[0].0.as_str()), "{:?}", &r[..3]);
    }
}
