//! Legibility as an outside reader sees it: a fixed set of sentences with every capital,
//! digit and the common punctuation, rendered the same way for every hand, and the
//! character error rate of an OCR engine's reading against the text (issue 15).
//!
//! The OCR engine itself (Tesseract) is not called here: this module renders the images,
//! normalizes and aligns the readings, and counts, so that the figures can be tested
//! without the engine; `examples/bench_legibility.rs` runs it.

use autopen::error::Result;
use autopen::geom::Point;
use autopen::ink::{Ink, Stroke};
use autopen::render::RenderOptions;
use std::collections::BTreeMap;

/// Characters every shipped hand must write (issue 15, item 1).
pub use autopen::style::builtin::{REQUIRED_PUNCTUATION, required_chars};

/// The benchmark's sentences: every capital, digit and [`REQUIRED_PUNCTUATION`] occurs,
/// in the kind of text people write on cards and letters (double letters, t-crossings,
/// dates, times, an address, an e-mail).
pub const SENTENCES: [&str; 22] = [
    "Dear Ada, thank you for the lovely letter.",
    "Quite a jolly box of figs arrived on Monday.",
    "Call me at 555-0192 or write to 18 Elm Road.",
    "Kind regards, Walter & Yvonne.",
    "Is it true? Zoe said yes!",
    "We met at 7:45 (just before the show).",
    "Our new address: 36 Vine Street, Oxford.",
    "Xavier's birthday is on 29/06; bring a gift.",
    "\"Happy holidays,\" wrote Uncle Bill.",
    "Please email jane@post.net by Friday.",
    "Grace and Ian flew to Rome in June.",
    "The quick brown fox jumps over the lazy dog.",
    "Henry Q. Lee won 3 prizes at the fair.",
    "Not bad - Paul ran 10 km in 48 minutes!",
    "Thanks again; see you soon, Olivia.",
    "Keep warm this winter and write often.",
    "Victor bought 2 cakes, 6 pies & 1 tart.",
    "Merry Christmas to Nina, Sam and Tom!",
    "Did you get the photos from Dublin?",
    "With love from all of us at No. 47.",
    "Meet me at 9:30 on 12/03 (Saturday).",
    "Best wishes, Frank and Emma Young.",
];

/// Names and addresses from eleven languages, with their diacritics (German, French,
/// Spanish, Portuguese, Italian, Danish/Norwegian, Polish, Czech, Turkish, Hungarian,
/// Romanian): the names section of the legibility benchmark. Romanian's comma-below
/// letters (Latin Extended-B) are written with the cedilla forms of Latin Extended-A, as
/// they long were.
pub const NAMES: [&str; 11] = [
    "Zoë Müller, Hauptstraße 5, Göttingen",
    "François Lefèvre, 12 rue de la Paix, Besançon",
    "José Núñez Peña, Calle Mayor 3, Logroño",
    "João Gonçalves, Rua São Bento 9, Lisboa",
    "Niccolò Caffè, Via Ghiberti 4, Forlì",
    "Søren Ødegård, Åsgade 7, Ærøskøbing",
    "Łucja Wiśniewska, ul. Żółkiewskiego 8, Łódź",
    "Jiří Dvořák, Náměstí Míru 2, České Budějovice",
    "Şükrü Öztürk, Atatürk Caddesi 11, Iğdır",
    "Erdős Pál, Kőszegi utca 6, Győr",
    "Ştefan Ţăranu, Strada Mării 4, Braşov",
];

/// Tesseract's language data the names are read with.
pub const NAME_LANGUAGES: &str = "eng+deu+fra+spa";

/// x-height of the rendered images, pixels (the measuring condition).
pub const X_HEIGHT_PX: f64 = 40.0;
/// Pen width of the rendered images, in x-heights.
pub const PEN_WIDTH: f64 = 0.08;

/// A character as the comparison sees it: lower case, typographic quotes and dashes as
/// their plain forms (a reader who reads “ has read ").
fn fold(c: char) -> char {
    match c {
        '\u{201C}' | '\u{201D}' | '\u{201E}' | '\u{00AB}' | '\u{00BB}' => '"',
        '\u{2018}' | '\u{2019}' | '\u{201A}' | '`' | '\u{00B4}' => '\'',
        '\u{2010}'..='\u{2015}' | '\u{2212}' => '-',
        _ => c.to_lowercase().next().unwrap_or(c),
    }
}

/// A text as compared: folded ([`fold`]), whitespace removed (word spacing is judged
/// elsewhere; the error rate is about letters).
pub fn normalize(text: &str) -> Vec<char> {
    text.chars()
        .filter(|c| !c.is_whitespace())
        .map(fold)
        .collect()
}

/// The alignment of a reading with its truth: the edit distance, and for every character of
/// the truth whether it was read as itself.
#[derive(Clone, Debug, PartialEq)]
pub struct Alignment {
    /// Levenshtein distance (insertions, deletions and substitutions count one each).
    pub distance: usize,
    /// Per character of the (normalized) truth, whether the alignment matched it to the same
    /// character of the reading.
    pub read_right: Vec<bool>,
}

/// Align a reading with its truth (both normalized by the caller or not: they are
/// normalized here), by the Levenshtein distance; ties prefer a match.
pub fn align(truth: &str, reading: &str) -> Alignment {
    align_chars(&normalize(truth), &normalize(reading))
}

/// [`align`] on already normalized characters.
pub fn align_chars(t: &[char], r: &[char]) -> Alignment {
    let (n, m) = (t.len(), r.len());
    // d[i][j]: distance of t[..i] to r[..j].
    let mut d = vec![vec![0usize; m + 1]; n + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for (j, cell) in d[0].iter_mut().enumerate() {
        *cell = j;
    }
    for i in 1..=n {
        for j in 1..=m {
            let sub = d[i - 1][j - 1] + usize::from(t[i - 1] != r[j - 1]);
            d[i][j] = sub.min(d[i - 1][j] + 1).min(d[i][j - 1] + 1);
        }
    }
    // Trace back, preferring the diagonal step.
    let mut read_right = vec![false; n];
    let (mut i, mut j) = (n, m);
    while i > 0 && j > 0 {
        let same = t[i - 1] == r[j - 1];
        if d[i][j] == d[i - 1][j - 1] + usize::from(!same) {
            read_right[i - 1] = same;
            i -= 1;
            j -= 1;
        } else if d[i][j] == d[i - 1][j] + 1 {
            i -= 1;
        } else {
            j -= 1;
        }
    }
    Alignment {
        distance: d[n][m],
        read_right,
    }
}

/// Counts over many readings: edits against characters (the character error rate), and
/// per character of the truth how often it was read right in context.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tally {
    /// Edit distance summed over the readings.
    pub edits: usize,
    /// Characters of the truth summed over the readings.
    pub chars: usize,
    /// Per (folded) character: (read right, occurrences).
    pub per_char: BTreeMap<char, (usize, usize)>,
    /// Per reading, its own error rate (for medians).
    pub rates: Vec<f64>,
}

impl Tally {
    /// Count one reading of `truth`.
    pub fn add(&mut self, truth: &str, reading: &str) {
        // Per character in the truth's own case, so that capitals are counted apart from
        // their lower-case letters; matching itself is case-insensitive.
        let shown: Vec<char> = truth.chars().filter(|c| !c.is_whitespace()).collect();
        let a = align(truth, reading);
        for (c, ok) in shown.iter().zip(&a.read_right) {
            let e = self.per_char.entry(*c).or_default();
            e.0 += usize::from(*ok);
            e.1 += 1;
        }
        self.edits += a.distance;
        self.chars += shown.len();
        self.rates
            .push(a.distance as f64 / shown.len().max(1) as f64);
    }

    /// The character error rate over all readings (edits / characters).
    pub fn error_rate(&self) -> f64 {
        self.edits as f64 / self.chars.max(1) as f64
    }

    /// The median of the readings' own error rates.
    pub fn median_rate(&self) -> f64 {
        if self.rates.is_empty() {
            return 0.0;
        }
        autopen::style::samples::median_of(self.rates.clone())
    }

    /// Characters read right less often than `share` of the time, worst first, with their
    /// share.
    pub fn worst(&self, share: f64) -> Vec<(char, f64)> {
        let mut v: Vec<(char, f64)> = self
            .per_char
            .iter()
            .map(|(c, &(ok, n))| (*c, ok as f64 / n.max(1) as f64))
            .filter(|&(_, s)| s < share)
            .collect();
        v.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        v
    }

    /// The characters this tally reads right more often than `other` does, by how many
    /// more of this tally's occurrences that makes (the share read right here less the
    /// share there, times the occurrences here), most first, at most `n`: where the gap
    /// between two error rates comes from. Each entry: the character, its share read right
    /// here and in `other`, its occurrences here. Characters `other` never saw are left out.
    pub fn better_than(&self, other: &Tally, n: usize) -> Vec<(char, f64, f64, usize)> {
        let share = |(ok, k): (usize, usize)| ok as f64 / k.max(1) as f64;
        let mut v: Vec<(char, f64, f64, usize)> = self
            .per_char
            .iter()
            .filter_map(|(c, &here)| {
                let there = *other.per_char.get(c)?;
                Some((*c, share(here), share(there), here.1))
            })
            .filter(|e| e.1 > e.2)
            .collect();
        let gain = |e: &(char, f64, f64, usize)| (e.1 - e.2) * e.3 as f64;
        v.sort_by(|a, b| gain(b).total_cmp(&gain(a)).then(a.0.cmp(&b.0)));
        v.truncate(n);
        v
    }

    /// Merge another tally into this one.
    pub fn merge(&mut self, other: &Tally) {
        self.edits += other.edits;
        self.chars += other.chars;
        for (c, &(ok, n)) in &other.per_char {
            let e = self.per_char.entry(*c).or_default();
            e.0 += ok;
            e.1 += n;
        }
        self.rates.extend_from_slice(&other.rates);
    }
}

/// The measuring image of some strokes: strokes in any unit whose x-height is
/// `x_height` units (y down), drawn black with a round pen of [`PEN_WIDTH`] x-heights at
/// [`X_HEIGHT_PX`] pixels per x-height on white, with a margin of two x-heights. PNG bytes.
pub fn line_png(strokes: &[Vec<Point>], x_height: f64) -> Result<Vec<u8>> {
    let x_height = if x_height > 0.0 { x_height } else { 1.0 };
    // Draw in millimetres with an x-height of 3 mm, whatever the input's units.
    let k = 3.0 / x_height;
    let ink = Ink {
        strokes: strokes
            .iter()
            .filter(|s| !s.is_empty())
            .map(|s| Stroke::new(s.iter().map(|p| Point::new(p.x * k, p.y * k)).collect()))
            .collect(),
        ..Ink::default()
    };
    let opts = RenderOptions {
        pen_width: PEN_WIDTH * 3.0,
        dpi: X_HEIGHT_PX / 3.0 * 25.4,
        margin: 6.0,
    };
    autopen::render::png::to_png(&ink, &opts)
}

/// The strokes of pages of ink as one list, for [`line_png`] (page numbers and
/// segmentation do not matter to a reader).
pub fn page_strokes(pages: &[Ink]) -> Vec<Vec<Point>> {
    pages
        .iter()
        .flat_map(|p| p.strokes.iter().map(|s| s.points.clone()))
        .collect()
}

/// x-height of a written measuring line, mm.
const LINE_SIZE_MM: f64 = 3.0;

/// A sentence written in a style as one line (a page wide enough that it never wraps), as
/// strokes in millimetres with an x-height of 3 mm: what [`line_png`] draws for the reader.
/// Characters the style lacks come from `fallback` when one is given.
pub fn written_line(
    text: &str,
    style: &autopen::style::Style,
    fallback: Option<&autopen::style::Style>,
    seed: u64,
) -> Result<Vec<Vec<Point>>> {
    Ok(page_strokes(&written_pages(
        text,
        style,
        fallback,
        seed,
        LINE_SIZE_MM,
    )?))
}

/// A text written in a style as one line at an x-height of `size_mm`, on a page wide enough
/// that it never wraps: the pages with their words, letters and line (what
/// [`written_line`] draws; a measure of spacing or line angle needs the words).
pub fn written_pages(
    text: &str,
    style: &autopen::style::Style,
    fallback: Option<&autopen::style::Style>,
    seed: u64,
    size_mm: f64,
) -> Result<Vec<Ink>> {
    use autopen::synth::page::{Margins, MissingPolicy, PageOptions};
    let chars = text.chars().count() as f64;
    let page = PageOptions {
        paper: autopen::ink::Page {
            width: 40.0 + chars * 4.0 * size_mm,
            height: 20.0 * size_mm,
        },
        margins: Margins::uniform(10.0),
        size_mm,
        missing: if fallback.is_some() {
            MissingPolicy::Fallback
        } else {
            MissingPolicy::Error
        },
        ..PageOptions::default()
    };
    autopen::synth::write(
        text,
        style,
        fallback,
        &autopen::synth::WriteOptions { seed, page },
    )
}

/// The x-height of [`written_line`]'s strokes, mm.
pub const WRITTEN_LINE_X_HEIGHT: f64 = LINE_SIZE_MM;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_names_hold_diacritics_every_hand_writes() {
        let marks: std::collections::BTreeSet<char> = NAMES
            .iter()
            .flat_map(|n| n.chars())
            .filter(|c| !c.is_ascii())
            .collect();
        assert!(marks.len() >= 30, "{marks:?}");
        for (name, style) in autopen::style::builtin::all().expect("the built-in hands") {
            for n in NAMES {
                assert!(
                    autopen::synth::page::missing_chars(n, &style).is_empty(),
                    "{name}: {n}"
                );
            }
        }
    }

    #[test]
    fn the_sentences_hold_every_required_character() {
        let all: String = SENTENCES.concat();
        let missing: Vec<char> = required_chars()
            .into_iter()
            .filter(|c| !all.contains(*c))
            .collect();
        assert!(missing.is_empty(), "{missing:?}");
        assert!(SENTENCES.len() >= 20);
    }

    #[test]
    fn normalizing_folds_case_quotes_dashes_and_drops_spaces() {
        assert_eq!(
            normalize("It\u{2019}s  \u{201C}A\u{2013}b\u{201D}"),
            "it's\"a-b\"".chars().collect::<Vec<_>>()
        );
    }

    #[test]
    fn alignment_counts_edits_and_marks_characters_read_right() {
        let a = align("letter", "lexter");
        assert_eq!(a.distance, 1);
        assert_eq!(a.read_right, vec![true, true, false, true, true, true]);
        let a = align("Ada,", "Ude");
        assert_eq!(a.distance, 3);
        assert_eq!(a.read_right, vec![false, true, false, false]);
        let a = align("abc", "");
        assert_eq!((a.distance, a.read_right), (3, vec![false; 3]));
        // An inserted character costs one and leaves its neighbours right.
        let a = align("ab", "axb");
        assert_eq!((a.distance, a.read_right), (1, vec![true, true]));
    }

    #[test]
    fn tally_rates_and_worst_characters() {
        let mut t = Tally::default();
        t.add("Dear Ada", "ƨear Ude");
        t.add("Dear", "Dear");
        assert_eq!(t.chars, 11);
        assert_eq!(t.edits, 3);
        assert!((t.error_rate() - 3.0 / 11.0).abs() < 1e-12);
        assert_eq!(t.per_char[&'D'], (1, 2));
        assert_eq!(t.per_char[&'A'], (0, 1));
        assert_eq!(t.worst(0.6), vec![('A', 0.0), ('D', 0.5)]);
        assert!((t.median_rate() - (0.0 + 3.0 / 7.0) / 2.0).abs() < 1e-12);
    }

    #[test]
    fn better_than_ranks_characters_by_the_readings_they_win() {
        let mut a = Tally::default();
        let mut b = Tally::default();
        // "a" read right 4 of 4 here, 1 of 4 there; "b" 2 of 2 against 0 of 2; "c" equal.
        for _ in 0..4 {
            a.add("ac", "ac");
        }
        a.add("bb", "bb");
        for k in 0..4 {
            b.add("ac", if k == 0 { "ac" } else { "xc" });
        }
        b.add("bb", "xx");
        let d = a.better_than(&b, 5);
        assert_eq!(d.len(), 2, "{d:?}");
        assert_eq!((d[0].0, d[0].3), ('a', 4));
        assert!((d[0].2 - 0.25).abs() < 1e-12);
        assert_eq!(d[1].0, 'b');
        assert!(b.better_than(&a, 5).is_empty());
        assert_eq!(a.better_than(&b, 1).len(), 1);
    }

    #[test]
    fn a_written_line_never_wraps() {
        let style = autopen::style::builtin::style().expect("built-in style");
        let text = SENTENCES[0];
        let strokes = written_line(text, &style, None, 1).expect("written");
        let ys: Vec<f64> = strokes.iter().flatten().map(|p| p.y).collect();
        let spread = ys.iter().cloned().fold(f64::MIN, f64::max)
            - ys.iter().cloned().fold(f64::MAX, f64::min);
        // One line: ascenders to descenders, well under two lines' height.
        assert!(spread < 4.0 * WRITTEN_LINE_X_HEIGHT, "{spread}");
        assert!(line_png(&strokes, WRITTEN_LINE_X_HEIGHT).is_ok());
    }

    #[test]
    fn line_images_are_drawn_at_the_measuring_scale() {
        // A box one x-height high and four wide, in units of 10 per x-height.
        let s = vec![vec![
            Point::new(0.0, 0.0),
            Point::new(40.0, 0.0),
            Point::new(40.0, -10.0),
            Point::new(0.0, -10.0),
        ]];
        let png = line_png(&s, 10.0).expect("rendered");
        let img = image::load_from_memory(&png).expect("a PNG").to_luma8();
        // 4 x-heights of ink plus a margin of 6 mm (two x-heights) on each side.
        let expect_w = (4.0 + 4.0) * X_HEIGHT_PX;
        assert!(
            (img.width() as f64 - expect_w).abs() <= 2.0,
            "{}",
            img.width()
        );
        // Ink coverage in pixels (anti-aliased edges count by their darkness).
        let dark: f64 = img.pixels().map(|p| f64::from(255 - p.0[0]) / 230.0).sum();
        // About 9 x-heights of line at 0.08 x-height wide.
        let expect = 9.0 * X_HEIGHT_PX * PEN_WIDTH * X_HEIGHT_PX;
        assert!(
            dark > 0.8 * expect && dark < 1.2 * expect,
            "{dark} dark pixels, expected about {expect}"
        );
    }
}
