//! The ink readers on the real data (UNIPEN subset, UJI excerpt) and on small fixtures.
//!
//! The expected counts were taken by hand from the files (grep/awk over `.SEGMENT`,
//! `.PEN_DOWN` and point lines; see the comments) or from the shared data README's table.

use autopen::Error;
use autopen::geom::Point;
use autopen::ink::read::{InputFormat, Loaded, ReadOptions, read_paths};
use autopen::ink::{Hand, Ink, PointRef, Range, SegmentKind, json, ujipen, unipen};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn read(paths: &[PathBuf]) -> Loaded {
    read_paths(paths, &ReadOptions::default()).expect("read")
}

fn r(s0: usize, p0: usize, s1: usize, p1: usize) -> Range {
    Range::new(PointRef::new(s0, p0), PointRef::new(s1, p1))
}

fn close(a: Point, b: Point) -> bool {
    (a.x - b.x).abs() < 1e-9 && (a.y - b.y).abs() < 1e-9
}

fn chars(ink: &Ink) -> impl Iterator<Item = &autopen::ink::Segment> {
    ink.segments.iter().filter(|s| s.kind == SegmentKind::Char)
}

fn ligatures(ink: &Ink) -> usize {
    ink.segments
        .iter()
        .filter(|s| s.kind == SegmentKind::Ligature)
        .count()
}

/// Every segment's text is found in `Ink::text` at its index; every word too.
fn assert_indices_consistent(ink: &Ink) {
    let text: Vec<char> = ink.text.as_deref().unwrap_or("").chars().collect();
    for s in &ink.segments {
        let t: Vec<char> = s.text.chars().collect();
        let at = &text[s.index..];
        match s.kind {
            SegmentKind::Char => assert!(at.starts_with(&t), "{:?} at {}", s.text, s.index),
            // A ligature's text is its two letters; the first one is at its index.
            SegmentKind::Ligature => assert!(at.starts_with(&t[..1]), "{:?}", s.text),
        }
    }
    for w in &ink.words {
        let t: Vec<char> = w.text.chars().collect();
        assert!(text[w.index..].starts_with(&t), "word {:?}", w.text);
    }
    assert!(ink.check().is_ok(), "{:?}", ink.check());
}

// ---------------------------------------------------------------- UNIPEN, real data

#[test]
fn every_unipen_dat_file_reads_alone_and_together() {
    let Some(data) = autopen_eval::data::for_test("every_unipen_dat_file") else {
        return;
    };
    let root = data.join("unipen/data");
    let mut dats = Vec::new();
    let mut stack = vec![root.clone()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|e| e == "dat") {
                dats.push(p);
            }
        }
    }
    assert_eq!(dats.len(), 333);
    for f in &dats {
        let got = unipen::read_file(f, &unipen::UnipenOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(got.inks.len(), 1, "{}", f.display());
        assert_indices_consistent(&got.inks[0]);
    }
    let all = read(&[root]);
    assert_eq!(all.files, 333);
    // 42 kai sessions + art writer01 + bbd + ceb ink files, ART writer08's two sessions,
    // nine AT&T writers, and the imp (ostrowski) and pri (writer 0) files, one ink each.
    assert_eq!(all.inks.len(), 75);
    for ink in &all.inks {
        assert_indices_consistent(ink);
        assert_eq!(ink.license.as_deref(), Some("CC BY 4.0"));
        assert!(ink.source.as_deref().unwrap().starts_with("UNIPEN "));
    }
}

#[test]
fn kai_isolated_session_scoh0() {
    let Some(data) = autopen_eval::data::for_test("kai_isolated_session_scoh0") else {
        return;
    };
    let l = read(&[data.join("unipen/data/2/kai/kai0/scoh0.dat")]);
    let ink = &l.inks[0];
    // grep -c '^.SEGMENT' data/2/kai/kai0/scoh0.dat -> 198
    assert_eq!(chars(ink).count(), 198);
    assert_eq!(ink.segments.len(), 198);
    // awk over include/kai/data/kai0/scoh0.dat: 514 non-empty components (all .PEN_UPs
    // empty), 259 of them single unindented `0 0` placeholders, 255 ink strokes with 6652
    // points.
    assert_eq!(ink.strokes.len(), 255);
    assert_eq!(ink.point_count(), 6652);
    assert_eq!(ink.writer.as_deref(), Some("scoh"));
    assert_eq!(ink.hand, Some(Hand::Printed));
    assert_eq!(
        ink.source.as_deref(),
        Some("UNIPEN kai/data/kai0/scoh0.dat")
    );
    // First point `52 45` at 500 points/inch, flipped about .Y_DIM 129.
    let mm = 25.4 / 500.0;
    assert!(close(
        ink.strokes[0].points[0],
        Point::new(52.0 * mm, (129.0 - 45.0) * mm)
    ));
    // `.SEGMENT CHARACTER 2 OK "a"`: component 2 is the second ink stroke (component 1 is
    // a placeholder).
    assert_eq!(
        ink.segments[1].ranges,
        [r(1, 0, 1, ink.strokes[1].points.len() - 1)]
    );
    // Isolated characters: text is the characters joined by spaces.
    let text = ink.text.as_deref().unwrap();
    assert!(text.starts_with("a a a a a a a a b b"));
    assert_eq!(text.chars().count(), 198 * 2 - 1);
    assert!(ink.words.is_empty() && ink.lines.is_empty());
    assert_eq!(ink.segments[3].index, 6);
}

#[test]
fn kai_word_session_merges_categories_once() {
    let Some(data) = autopen_eval::data::for_test("kai_word_session_merges") else {
        return;
    };
    let d = data.join("unipen/data");
    let f = |c: &str| d.join(c).join("kai/kai1/hykim4.dat");
    let l = read(&[f("3"), f("7")]);
    assert_eq!(l.inks.len(), 1);
    let ink = &l.inks[0];
    // data/3/.../hykim4.dat: 260 CHARACTER segments, 59 of them "\@"; data/7: 51 WORDs.
    assert_eq!(chars(ink).count(), 201);
    assert_eq!(ink.words.len(), 51);
    // Ligatures: "\@" inside one component right between two letters' points (counted by
    // an independent script over the segment lines).
    assert_eq!(ligatures(ink), 51);
    // awk: 205 ink strokes, 5621 points.
    assert_eq!(ink.strokes.len(), 205);
    assert_eq!(ink.point_count(), 5621);
    assert_eq!(ink.hand, Some(Hand::Mixed));
    assert_indices_consistent(ink);
    let text = ink.text.as_deref().unwrap();
    assert!(
        text.starts_with("is a reed thing in but a the entire universe itself him a a man still"),
        "{text}"
    );
    // The first ligature: `r 12:0-12:25`, `\@ 12:26-12:27`, `e 12:28-12:48` in word "reed".
    let lig = ink
        .segments
        .iter()
        .find(|s| s.kind == SegmentKind::Ligature)
        .unwrap();
    assert_eq!(lig.text, "re");
    assert_eq!(lig.index, 5); // "is a r|eed"
    assert_eq!(lig.word, Some(2));
    assert_eq!(lig.ranges[0].from.point, 26);
    assert_eq!(lig.ranges[0].to.point, 27);
    let reed = &ink.words[2];
    assert_eq!((reed.text.as_str(), reed.index), ("reed", 5));
    // Every letter's word spells it at the right place.
    for s in chars(ink) {
        let w = &ink.words[s.word.expect("letter in a word")];
        let off = s.index - w.index;
        assert_eq!(w.text.chars().nth(off).unwrap().to_string(), s.text);
    }
    // The delayed t-bar of "the" (`\@ 60` after `t 59:0-59:37`) went to the t.
    let the = ink.words.iter().position(|w| w.text == "the").unwrap();
    let t = chars(ink)
        .find(|s| s.word == Some(the) && s.text == "t")
        .unwrap();
    assert!(t.ranges.len() >= 2, "{:?}", t.ranges);

    // The redundant copies (2 = 3, 1c its lower case, 1d its \@ segments, 6 the words
    // without \@) change nothing.
    let more = read(&[f("1c"), f("1d"), f("2"), f("3"), f("6"), f("7")]);
    assert_eq!(more.inks.len(), 1);
    assert_eq!(&more.inks[0], ink);
}

#[test]
fn cedar_hover_points_and_ranges() {
    let Some(data) = autopen_eval::data::for_test("cedar_hover_points") else {
        return;
    };
    let d = data.join("unipen/data");
    let l = read(&[
        d.join("3/ceb/Butsch.dat"),
        d.join("7/ceb/Butsch.dat"),
        d.join("8/ceb/Butsch.dat"),
    ]);
    let ink = &l.inks[0];
    // awk over include/ceb/data/Butsch.dat: 728 non-empty components = 74 ink strokes
    // (2118 points) + 296 single `0 0` pen-downs + 358 hover .PEN_UPs (1604 points).
    assert_eq!(ink.strokes.len(), 74);
    assert_eq!(ink.point_count(), 2118);
    // Component 0 is pen-down, 1 hover, 2 down, 3 hover, 4 down, ...: component 2k is
    // stroke k for the start of the file.
    let seg = |t: &str, n: usize| chars(ink).filter(|s| s.text == t).nth(n).unwrap().clone();
    assert_eq!(seg("I", 0).ranges, [r(0, 0, 1, 25)]); // 0-2:25
    assert_eq!(seg("t", 0).ranges, [r(1, 26, 2, 8)]); // 2:26-4 (component 4 has 9 points)
    assert_eq!(seg("i", 0).ranges, [r(3, 0, 3, 11), r(5, 0, 5, 8)]); // 6,10
    assert_eq!(seg("s", 0).ranges, [r(4, 0, 4, 19)]); // 8
    // 22:58-22:74,26 (component 22 = stroke 11, 26 = stroke 13 with 8 points)
    assert_eq!(seg("i", 2).ranges, [r(11, 58, 11, 74), r(13, 0, 13, 7)]);
    assert_eq!(ink.words[0].text, "It");
    assert_eq!(ink.words[0].ranges, [r(0, 0, 2, 8)]); // 0-4
    assert_eq!(ink.words.len(), 21);
    assert_eq!(chars(ink).count(), 86);
    assert_eq!(ink.lines.len(), 3);
    assert_eq!(ink.lines[1].text, "A lawsuit would take forever .");
    assert_eq!(ink.words.iter().filter(|w| w.line == Some(1)).count(), 6);
    // .X_POINTS_PER_MM 50, .Y_DIM 1895, first point `67 258`.
    assert!(close(
        ink.strokes[0].points[0],
        Point::new(67.0 / 50.0, (1895.0 - 258.0) / 50.0)
    ));
    assert_eq!(ink.writer.as_deref(), Some("sb1210"));
    assert!(
        ink.text
            .as_deref()
            .unwrap()
            .starts_with("It is a violation of the copywrite .")
    );
    assert_indices_consistent(ink);
}

#[test]
fn art_text_lines_and_resolution() {
    let Some(data) = autopen_eval::data::for_test("art_text_lines") else {
        return;
    };
    let d = data.join("unipen/data");
    let l = read(&[
        d.join("3/art/art01trn.dat"),
        d.join("7/art/art01trn.dat"),
        d.join("8/art/art01trn.dat"),
    ]);
    let ink = &l.inks[0];
    assert_eq!(ink.lines.len(), 13);
    assert_eq!(ink.words.len(), 71);
    assert_eq!(chars(ink).count(), 270);
    // awk: 799 non-empty pen-downs, 468 of them `0 0` placeholders.
    assert_eq!(ink.strokes.len(), 331);
    assert_eq!(ink.point_count(), 7896);
    assert_eq!(ink.lines[0].text, "you are about to go home");
    assert_eq!(ink.lines[0].index, 0);
    assert_eq!(ink.hand, Some(Hand::Printed));
    // .X_POINTS_PER_MM 10, .Y_DIM 2000, first point `194 689`.
    assert!(close(ink.strokes[0].points[0], Point::new(19.4, 131.1)));
    assert_indices_consistent(ink);
    let text = ink.text.as_deref().unwrap();
    for line in &ink.lines {
        let at: String = text.chars().skip(line.index).collect();
        let first_word = line.text.split(' ').next().unwrap();
        assert!(
            at.starts_with(first_word),
            "{:?} at {}",
            line.text,
            line.index
        );
    }
}

#[test]
fn bbd_cursive_sentence_at_400_ppi() {
    let Some(data) = autopen_eval::data::for_test("bbd_cursive_sentence") else {
        return;
    };
    let l = read(&[data.join("unipen/data/8/bbd/dsfr/dsfr539.dat")]);
    let ink = &l.inks[0];
    assert_eq!(ink.strokes.len(), 26);
    assert_eq!(ink.point_count(), 2319);
    assert_eq!(ink.lines.len(), 1);
    assert_eq!(
        ink.lines[0].ranges,
        [r(0, 0, 25, ink.strokes[25].points.len() - 1)]
    );
    assert_eq!(ink.text.as_deref(), Some(ink.lines[0].text.as_str()));
    assert!(ink.lines[0].text.starts_with("Reserves traded among"));
    assert_eq!(ink.writer.as_deref(), Some("dsf"));
    assert_eq!(ink.hand, Some(Hand::Cursive));
    let mm = 25.4 / 400.0;
    assert!(close(
        ink.strokes[0].points[0],
        Point::new(34.0 * mm, (1000.0 - 503.0) * mm)
    ));
}

struct Row {
    writer: &'static str,
    lower: (usize, usize),
    upper: (usize, usize),
    words: usize,
    letters: (usize, usize),
    joining: usize,
    /// Adjacent letter pairs of a word written in one stroke / all adjacent pairs.
    pairs: (usize, usize),
}

#[test]
fn kai_writers_match_the_readme_table() {
    let Some(data) = autopen_eval::data::for_test("kai_writers_table") else {
        return;
    };
    // From ../shared/data/README.md. `joining` is this reader's count of "\@" segments
    // lying right between two letters inside one stroke; the README counts 265 for jhkim,
    // 235 for scoh and 23 for yslee with its own rule (neighbours in file order): they
    // differ where the file lists letters out of writing order (jhkim5 `s 1:20-1:42` before
    // `i 1:0-1:16`) or a letter's tail before a pen lift. `pairs` (adjacent, and joined: "b
    // starts in the stroke where a ends", each piece of a multi-stroke `\@` judged on its own)
    // match the README exactly.
    let table = [
        Row {
            writer: "hykim",
            lower: (130, 127),
            upper: (66, 0),
            words: 111,
            letters: (428, 0),
            joining: 66,
            pairs: (81, 325),
        },
        Row {
            writer: "jhjung",
            lower: (137, 0),
            upper: (133, 0),
            words: 126,
            letters: (539, 39),
            joining: 208,
            pairs: (451, 452),
        },
        Row {
            writer: "jhkim",
            lower: (112, 121),
            upper: (71, 64),
            words: 127,
            letters: (553, 0),
            joining: 264,
            pairs: (322, 428),
        },
        Row {
            writer: "ktum",
            lower: (137, 0),
            upper: (143, 0),
            words: 128,
            letters: (513, 42),
            joining: 0,
            pairs: (13, 432),
        },
        Row {
            writer: "scoh",
            lower: (198, 124),
            upper: (61, 60),
            words: 111,
            letters: (445, 0),
            joining: 237,
            pairs: (336, 338),
        },
        Row {
            writer: "yklyu",
            lower: (122, 0),
            upper: (123, 0),
            words: 125,
            letters: (515, 43),
            joining: 1,
            pairs: (11, 433),
        },
        Row {
            writer: "ykryu",
            lower: (127, 0),
            upper: (129, 0),
            words: 119,
            letters: (422, 144),
            joining: 45,
            pairs: (48, 447),
        },
        Row {
            writer: "yslee",
            lower: (56, 0),
            upper: (69, 0),
            words: 172,
            letters: (772, 38),
            joining: 21,
            pairs: (28, 638),
        },
        Row {
            writer: "jspark",
            lower: (0, 0),
            upper: (0, 0),
            words: 111,
            letters: (459, 33),
            joining: 0,
            pairs: (5, 381),
        },
        Row {
            writer: "kclee",
            lower: (0, 0),
            upper: (0, 0),
            words: 162,
            letters: (515, 207),
            joining: 22,
            pairs: (106, 560),
        },
    ];
    let all = read(&[
        data.join("unipen/data/2/kai"),
        data.join("unipen/data/3/kai"),
        data.join("unipen/data/7/kai"),
    ]);
    let mut by: BTreeMap<&str, Vec<&Ink>> = BTreeMap::new();
    for ink in &all.inks {
        by.entry(ink.writer.as_deref().unwrap())
            .or_default()
            .push(ink);
    }
    assert_eq!(by.len(), 10);
    for row in &table {
        let inks = &by[row.writer];
        let (mut lower, mut upper, mut words, mut letters, mut joining) =
            ((0, 0), (0, 0), 0, (0, 0), 0);
        let mut pairs = (0, 0);
        for ink in inks {
            let isolated = ink.source.as_deref().unwrap().contains("/kai0/");
            let low = chars(ink)
                .filter(|s| s.text.chars().all(char::is_lowercase))
                .count();
            let up = chars(ink)
                .filter(|s| s.text.chars().all(char::is_uppercase))
                .count();
            if isolated {
                assert!(ink.words.is_empty());
                match ink.hand {
                    Some(Hand::Printed) => {
                        lower.0 += low;
                        upper.0 += up;
                    }
                    Some(Hand::Cursive) => {
                        lower.1 += low;
                        upper.1 += up;
                    }
                    h => panic!("{}: isolated session style {h:?}", row.writer),
                }
            } else {
                words += ink.words.len();
                letters.0 += low;
                letters.1 += up;
                joining += ligatures(ink);
                for w in 0..ink.words.len() {
                    let mut cs: Vec<_> = chars(ink).filter(|s| s.word == Some(w)).collect();
                    cs.sort_by_key(|s| s.index);
                    for p in cs.windows(2) {
                        pairs.1 += 1;
                        // The first range is the letter's body; later ones are delayed strokes.
                        if p[0].ranges[0].to.stroke == p[1].ranges[0].from.stroke {
                            pairs.0 += 1;
                        }
                    }
                }
            }
        }
        assert_eq!(lower, row.lower, "{} isolated lower", row.writer);
        assert_eq!(upper, row.upper, "{} isolated upper", row.writer);
        assert_eq!(words, row.words, "{} words", row.writer);
        assert_eq!(letters, row.letters, "{} letters in words", row.writer);
        assert_eq!(joining, row.joining, "{} joining ligatures", row.writer);
        assert_eq!(pairs, row.pairs, "{} joined / adjacent pairs", row.writer);
    }
}

#[test]
fn writer_filter_is_exact() {
    let Some(data) = autopen_eval::data::for_test("writer_filter_is_exact") else {
        return;
    };
    let opts = ReadOptions {
        writer: Some("yklyu".into()),
        ..ReadOptions::default()
    };
    let l = read_paths(&[data.join("unipen")], &opts).unwrap();
    // 2 isolated + 2 word sessions, none of ykryu's.
    assert_eq!(l.inks.len(), 4);
    assert!(l.inks.iter().all(|i| i.writer.as_deref() == Some("yklyu")));
    // Skipping other writers' files early (by their declared .WRITER_ID) changes nothing:
    // the same inks as reading everything and keeping yklyu's.
    let all = read(&[data.join("unipen")]);
    let kept: Vec<&Ink> = all
        .inks
        .iter()
        .filter(|i| i.writer.as_deref() == Some("yklyu"))
        .collect();
    assert_eq!(kept, l.inks.iter().collect::<Vec<_>>());
    let none = ReadOptions {
        writer: Some("yklyuu".into()),
        ..ReadOptions::default()
    };
    let e = read_paths(&[data.join("unipen")], &none).unwrap_err();
    assert!(e.to_string().contains("no ink of writer `yklyuu`"), "{e}");
}

// ---------------------------------------------------------------- UNIPEN, fixtures

#[test]
fn unipen_format_features() {
    // COORD T Y X, only X resolution given, START_SET, .DT, hover pen-up counted, an empty
    // pen-up not counted, escaped labels, a label on a continuation line.
    let l = read(&[fixture("unipen/data/features.dat")]);
    let ink = &l.inks[0];
    assert_eq!(ink.strokes.len(), 4);
    let p = |x: f64, y: f64| Point::new(x, y);
    assert_eq!(
        ink.strokes[0].points,
        [p(1.0, 1.0), p(2.0, 2.0), p(3.0, 3.0)]
    );
    assert_eq!(ink.strokes[0].times, Some(vec![0.0, 10.0, 20.0]));
    assert_eq!(ink.strokes[1].points, [p(5.0, 5.0), p(6.0, 6.0)]);
    assert_eq!(ink.strokes[2].points, [p(7.0, 7.0)]);
    assert_eq!(ink.strokes[3].times, Some(vec![100.0, 110.0]));
    let segs: Vec<(&str, usize, &[Range])> = ink
        .segments
        .iter()
        .map(|s| (s.text.as_str(), s.index, s.ranges.as_slice()))
        .collect();
    assert_eq!(
        segs,
        [
            ("a", 0, &[r(0, 0, 0, 1)][..]),
            ("\"", 1, &[r(0, 2, 1, 0)][..]), // 0:2-2:0 across the hover component 1
            ("b", 3, &[r(3, 0, 3, 1)][..]),  // set two restarts the numbering
        ]
    );
    assert_eq!(ink.words.len(), 2);
    assert_eq!(ink.words[0].text, "a\"");
    assert_eq!(ink.words[0].ranges, [r(0, 0, 2, 0)]);
    assert_eq!(ink.text.as_deref(), Some("a\" b"));
    assert_eq!(ink.hand, Some(Hand::Cursive));
    assert_eq!(ink.writer.as_deref(), Some("tester"));
}

#[test]
fn nested_includes_merge_onto_one_ink() {
    let l = read(&[
        fixture("unipen/data/nested_chars.dat"),
        fixture("unipen/data/nested_words.dat"),
    ]);
    assert_eq!(l.inks.len(), 1);
    let ink = &l.inks[0];
    assert_eq!(ink.source.as_deref(), Some("UNIPEN ink.dat"));
    // 254 points/inch = 10/mm from the nested head.doc; no .Y_DIM: flipped about the top.
    assert_eq!(
        ink.strokes[1].points,
        [Point::new(3.0, 1.0), Point::new(4.0, 0.0)]
    );
    assert_eq!(chars(ink).count(), 2); // "y" is in both files: once
    assert_eq!(ink.text.as_deref(), Some("xy"));
    assert_eq!(ink.segments[1].index, 1);
    assert_eq!(ink.segments[1].word, Some(0));
    assert_eq!(ink.hand, Some(Hand::Printed));
}

#[test]
fn include_cycles_and_missing_includes_are_errors() {
    let e = read_paths(&[fixture("unipen/data/cycle.dat")], &ReadOptions::default()).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("cycle_b.dat:2: include cycle"), "{msg}");
    let e = read_paths(
        &[fixture("unipen/data/missing_include.dat")],
        &ReadOptions::default(),
    )
    .unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("missing_include.dat:2: cannot find included file `no/such/file.dat`"),
        "{msg}"
    );
    assert!(!msg.contains('\n'));
}

#[test]
fn explicit_include_dir() {
    let opts = ReadOptions {
        include_dir: Some(fixture("unipen")), // the root holding include/
        ..ReadOptions::default()
    };
    assert_eq!(
        read_paths(&[fixture("unipen/data/nested_chars.dat")], &opts)
            .unwrap()
            .inks
            .len(),
        1
    );
    let opts = ReadOptions {
        include_dir: Some(fixture("unipen/include")), // include/ itself
        ..ReadOptions::default()
    };
    assert_eq!(
        read_paths(&[fixture("unipen/data/nested_chars.dat")], &opts)
            .unwrap()
            .inks
            .len(),
        1
    );
}

fn one_line_error(path: &str, expect_line: usize, contains: &str) {
    let e = read_paths(&[fixture(path)], &ReadOptions::default()).unwrap_err();
    let msg = e.to_string();
    assert!(!msg.contains('\n'), "{msg}");
    match &e {
        Error::Parse { file, line, .. } => {
            assert!(file.ends_with(path), "{msg}");
            assert_eq!(*line, expect_line, "{msg}");
        }
        other => panic!("not a parse error: {other}"),
    }
    assert!(msg.contains(contains), "{msg}");
}

#[test]
fn bad_files_give_one_line_errors_with_file_and_line() {
    one_line_error("bad/truncated.dat", 6, "bad point number");
    one_line_error("bad/garbled.dat", 5, "bad point line");
    one_line_error("bad/empty.dat", 1, "empty file");
    one_line_error("bad/garbage.txt", 1, "not a recognised ink file");
    one_line_error("bad/uji_truncated.txt", 6, "declares 2 strokes but has 1");
    one_line_error("bad/lenient.dat", 7, "`six` is not a number");
    one_line_error("bad/uji_lenient.txt", 6, "odd number of coordinates");
    // Forcing a format on a file of another one fails at its first line.
    let opts = ReadOptions {
        format: Some(InputFormat::Unipen),
        ..ReadOptions::default()
    };
    let e = read_paths(&[fixture("bad/garbage.txt")], &opts).unwrap_err();
    assert!(
        e.to_string()
            .contains("garbage.txt:1: expected a keyword line"),
        "{e}"
    );
}

#[test]
fn lenient_skips_bad_records_and_reports_them() {
    let opts = ReadOptions {
        lenient: true,
        ..ReadOptions::default()
    };
    let l = read_paths(&[fixture("bad/lenient.dat")], &opts).unwrap();
    let ink = &l.inks[0];
    assert_eq!(ink.strokes.len(), 2);
    assert_eq!(ink.strokes[0].points.len(), 3); // the `5 six` line skipped
    let texts: Vec<&str> = ink.segments.iter().map(|s| s.text.as_str()).collect();
    assert_eq!(texts, ["a", "c"]); // "b" refers to component 7
    assert_eq!(l.warnings.len(), 2, "{:?}", l.warnings);
    assert!(
        l.warnings[0]
            .ends_with("lenient.dat:7: bad point line `5 six`: `six` is not a number (skipped)"),
        "{:?}",
        l.warnings
    );
    assert!(
        l.warnings[1].contains("lenient.dat:13: segment refers to component 7"),
        "{:?}",
        l.warnings
    );

    let l = read_paths(&[fixture("bad/uji_lenient.txt")], &opts).unwrap();
    assert_eq!(l.inks[0].segments.len(), 1);
    assert_eq!(l.inks[0].text.as_deref(), Some("b"));
    assert_eq!(l.warnings.len(), 1);
    assert!(
        l.warnings[0].contains("uji_lenient.txt:6:"),
        "{:?}",
        l.warnings
    );
}

// ---------------------------------------------------------------- UJI and detection

#[test]
fn uji_excerpt_exactly() {
    let Some(data) = autopen_eval::data::for_test("uji_excerpt") else {
        return;
    };
    let path = data.join("ujipen/ujipenchars2-excerpt.txt");
    let l = read(std::slice::from_ref(&path));
    assert_eq!(l.inks.len(), 1);
    let ink = &l.inks[0];
    assert_eq!(ink.writer.as_deref(), Some("trn_UJI_W01"));
    assert_eq!(ink.hand, None);
    assert_eq!(ink.text.as_deref(), Some("c c j j ñ ñ"));
    assert_eq!(ink.segments.len(), 6);
    // Strokes per record and points per stroke, from the NUMSTROKES / POINTS lines.
    let per_record: Vec<Vec<usize>> = ink
        .segments
        .iter()
        .map(|s| {
            let r = s.ranges[0];
            (r.from.stroke..=r.to.stroke)
                .map(|i| ink.strokes[i].points.len())
                .collect()
        })
        .collect();
    assert_eq!(
        per_record,
        [
            vec![22],
            vec![23],
            vec![20, 10],
            vec![22, 8],
            vec![40, 11],
            vec![38, 8]
        ]
    );
    let idx: Vec<usize> = ink.segments.iter().map(|s| s.index).collect();
    assert_eq!(idx, [0, 2, 4, 6, 8, 10]);
    // First point `723 1009`, last point `615 480`, at 100 units/mm (y already down).
    assert!(close(ink.strokes[0].points[0], Point::new(7.23, 10.09)));
    assert!(close(
        *ink.strokes.last().unwrap().points.last().unwrap(),
        Point::new(6.15, 4.80)
    ));
    assert!(ink.check().is_ok());
    // The writer filter takes the full id or the number.
    for w in ["trn_UJI_W01", "W01"] {
        let (inks, _) = ujipen::read(&path, Some(w), false).unwrap();
        assert_eq!(inks.len(), 1);
    }
    let (inks, _) = ujipen::read(&path, Some("W1"), false).unwrap();
    assert!(inks.is_empty());
}

#[test]
fn detection_picks_the_right_reader_in_a_mixed_folder() {
    let Some(data) = autopen_eval::data::for_test("detection_mixed_folder") else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("autopen-readers-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A JSON ink written from the UJI excerpt, beside a copy of the UJI file under a name
    // that says nothing, and a README that is not ink.
    let uji = data.join("ujipen/ujipenchars2-excerpt.txt");
    let (inks, _) = ujipen::read(&uji, None, false).unwrap();
    json::write(&inks[0], &dir.join("a.json")).unwrap();
    std::fs::copy(&uji, dir.join("b.data")).unwrap();
    std::fs::write(dir.join("README"), "not ink\n").unwrap();
    let l = read(&[dir.clone(), data.join("unipen/data/2/kai/kai0/scoh0.dat")]);
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(l.files, 3);
    assert_eq!(l.inks.len(), 3);
    assert_eq!(l.inks[0].writer.as_deref(), Some("scoh")); // UNIPEN first
    assert_eq!(
        l.inks[1].source.as_deref(),
        Some("UJI Pen Characters v2 b.data")
    );
    let mut from_uji = l.inks[1].clone();
    from_uji.source = inks[0].source.clone();
    assert_eq!(from_uji, inks[0]); // UJI detected from content
    let mut from_json = l.inks[2].clone();
    from_json.source = inks[0].source.clone();
    assert_eq!(from_json, inks[0]); // JSON round trip
}

#[test]
fn letter_tail_before_a_pen_lift_stays_with_its_letter() {
    let Some(data) = autopen_eval::data::for_test("letter_tail_before_a_pen_lift") else {
        return;
    };
    let d = data.join("unipen/data");
    let f = |c: &str| d.join(c).join("kai/kai1/jhkim4.dat");
    let l = read(&[f("3"), f("7")]);
    let ink = &l.inks[0];
    // `WORD 255-256 "b\@y"`: `b 255:0-255:28`, `\@ 255:29-255:31`, `y 256:0-256:35`: the
    // pen lifts after the tail, so it is no ligature but the end of the b.
    let w = ink.words.iter().position(|w| w.text == "by").unwrap();
    let b = chars(ink)
        .find(|s| s.word == Some(w) && s.text == "b")
        .unwrap();
    assert_eq!(b.ranges.len(), 1, "{:?}", b.ranges);
    assert_eq!((b.ranges[0].from.point, b.ranges[0].to.point), (0, 31));
    assert_eq!(
        b.ranges[0].to.point + 1,
        ink.strokes[b.ranges[0].to.stroke].points.len()
    );
    assert!(
        !ink.segments
            .iter()
            .any(|s| s.kind == SegmentKind::Ligature && s.word == Some(w))
    );
}

#[test]
fn import_command_saves_what_it_read() {
    use clap::Parser;
    let out = std::env::temp_dir().join(format!("autopen-import-{}.json", std::process::id()));
    let src = fixture("unipen/data/features.dat");
    let cli = autopen_cli::cli::Cli::try_parse_from([
        "autopen".as_ref(),
        "import".as_ref(),
        src.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ])
    .unwrap();
    autopen_cli::cli::run(cli).unwrap();
    let back = json::read(&out).unwrap();
    std::fs::remove_file(&out).unwrap();
    assert_eq!(back, read(&[src]).inks[0]);
    // Bad input is an error, not a panic; --lenient turns it into warnings.
    let bad = fixture("bad/lenient.dat");
    let cli = autopen_cli::cli::Cli::try_parse_from([
        "autopen".as_ref(),
        "import".as_ref(),
        bad.as_os_str(),
    ])
    .unwrap();
    assert!(autopen_cli::cli::run(cli).is_err());
    let cli = autopen_cli::cli::Cli::try_parse_from([
        "autopen".as_ref(),
        "import".as_ref(),
        "--lenient".as_ref(),
        bad.as_os_str(),
    ])
    .unwrap();
    assert!(autopen_cli::cli::run(cli).is_ok());
}

#[test]
fn no_prefix_or_corruption_of_a_file_panics() {
    // Every truncation of a UNIPEN file, and every single-byte corruption of it, reads to a
    // value or an error; strict errors name the file and a line.
    let text = std::fs::read_to_string(fixture("unipen/data/features.dat")).unwrap();
    let path = Path::new("t.dat");
    let mut variants: Vec<String> = (0..text.len()).map(|n| text[..n].to_string()).collect();
    for (i, c) in text.char_indices() {
        for repl in ["x", "-", ":", "\"", "\n", "."] {
            if c.to_string() != repl {
                variants.push(format!("{}{repl}{}", &text[..i], &text[i + c.len_utf8()..]));
            }
        }
    }
    for v in &variants {
        for lenient in [false, true] {
            let opts = unipen::UnipenOptions {
                lenient,
                ..unipen::UnipenOptions::default()
            };
            match unipen::read_str(v, path, &opts) {
                Ok(r) => {
                    for ink in &r.inks {
                        assert!(ink.check().is_ok(), "{v:?}: {:?}", ink.check());
                    }
                }
                Err(Error::Parse { file, .. }) => assert!(file.ends_with("t.dat")),
                Err(e) => panic!("{v:?}: {e}"),
            }
        }
    }
    // The same for the UJI format, in memory.
    let uji = "// UJI\nWORD a trn_UJI_W01-01\n  NUMSTROKES 2\n  POINTS 2 # 1 2 3 4\n  POINTS 1 # 5 6\nWORD ñ tst_UPV_W17-02\n  NUMSTROKES 1\n  POINTS 1 # -7 8\n";
    for (n, _) in uji.char_indices() {
        for lenient in [false, true] {
            if let Ok((records, _)) = ujipen::parse(&uji[..n], Path::new("u.txt"), lenient) {
                for ink in ujipen::to_inks(&records, "u.txt") {
                    assert!(ink.check().is_ok());
                }
            }
        }
    }
}

#[test]
fn an_i_dot_labelled_with_its_neighbour_goes_back_to_the_i() {
    let Some(data) = autopen_eval::data::for_test("i_dot_labelled_with_its_neighbour") else {
        return;
    };
    let d = data.join("unipen/data");
    let f = |c: &str| d.join(c).join("kai/kai1/hykim4.dat");
    let l = read(&[f("3"), f("7")]);
    let ink = &l.inks[0];
    // `WORD 3-5 "is"`: `i 3:0-3:20`, `s 4:0-5:21`, where stroke 4 is the i's dot (one
    // point), written between the two letters. The ink keeps the word's strokes from 0.
    let w = ink.words.iter().position(|w| w.text == "is").unwrap();
    let letter = |t: &str| {
        chars(ink)
            .find(|s| s.word == Some(w) && s.text == t)
            .unwrap()
    };
    let dot = &ink.strokes[1].points;
    assert_eq!(
        letter("i").ranges,
        vec![r(0, 0, 0, 20), r(1, 0, 1, dot.len() - 1)]
    );
    assert_eq!(letter("s").ranges, vec![r(2, 0, 2, 21)]);
    // The dot is small and above the i's body.
    let body = autopen::geom::polyline::bounds(&ink.strokes[0].points);
    let b = autopen::geom::polyline::bounds(dot);
    assert!(b.max.y < body.min.y + 0.35 * body.height());
    assert!(b.min.dist(b.max) < 0.45 * body.height());

    // Over every kai writer's words: in-word i and j without a dot become rare, and every
    // letter keeps its ink (no segment is left empty).
    let all = read(std::slice::from_ref(&d));
    let (mut single, mut total) = (0, 0);
    for ink in all.inks.iter().filter(|i| !i.words.is_empty()) {
        for s in chars(ink).filter(|s| s.word.is_some()) {
            assert!(!s.ranges.is_empty());
            if s.text == "i" || s.text == "j" {
                total += 1;
                let strokes: std::collections::BTreeSet<usize> = s
                    .ranges
                    .iter()
                    .flat_map(|r| r.from.stroke..=r.to.stroke)
                    .collect();
                single += usize::from(strokes.len() == 1);
            }
        }
    }
    eprintln!("in-word i/j with one stroke: {single} of {total}");
    assert!(total > 300, "{total}");
    assert!((single as f64) < 0.08 * total as f64, "{single} of {total}");
}
