//! `autopen write` through the library: the built-in style, reproducibility, joins, layout,
//! missing characters, and the JSON output.

use autopen::geom::Point;
use autopen::ink::{Ink, SegmentKind};
use autopen::style::{Style, builtin};
use autopen::synth::page::{MissingPolicy, PageOptions};
use autopen::synth::word::CursiveMode;
use autopen::synth::{WriteOptions, write};

fn options(seed: u64) -> WriteOptions {
    WriteOptions {
        seed,
        page: PageOptions::default(),
    }
}

/// Every non-space character of the text has exactly as many char segments over all pages.
fn assert_every_character_labelled(pages: &[Ink], text: &str) {
    let labelled: usize = pages
        .iter()
        .map(|p| {
            p.segments
                .iter()
                .filter(|s| s.kind == SegmentKind::Char)
                .count()
        })
        .sum();
    assert_eq!(
        labelled,
        text.chars().filter(|c| !c.is_whitespace()).count()
    );
}

fn builtin_style() -> Style {
    builtin::style().expect("the committed built-in style loads")
}

/// A hand that joins nearly every pair: the kai writer scoh, trained from the shared data
/// (`None` when it is absent outside CI).
fn joined_hand() -> Option<Style> {
    autopen_eval::data::trained_for_test("a joined hand", "scoh")
}

#[test]
fn every_builtin_hand_writes_the_whole_alphabet() {
    let text = "abcdefghijklmnopqrstuvwxyz\nABCDEFGHIJKLMNOPQRSTUVWXYZ\n0123456789 . , ; : ! ? ' \" - ( ) / & @";
    for (name, style) in builtin::all().expect("the committed hands load") {
        let pages = write(text, &style, None, &options(3)).unwrap();
        assert_every_character_labelled(&pages, text);
        // Provenance: every character's source is recorded, and what the writer did not
        // write says where it was borrowed from.
        for (c, m) in &style.chars {
            assert!(!m.source.is_empty(), "{name}: {c} has no source");
        }
        assert!(
            style
                .sources
                .iter()
                .any(|s| s.license.contains("CC BY 4.0")),
            "{name}"
        );
    }
}

#[test]
fn same_seed_same_bytes_other_seed_other_shapes() {
    let style = builtin_style();
    let text = "the quick brown fox jumps over the lazy dog";
    let a = write(text, &style, None, &options(11)).unwrap();
    let b = write(text, &style, None, &options(11)).unwrap();
    let c = write(text, &style, None, &options(12)).unwrap();
    let ja = autopen::ink::json::to_string(&a[0]);
    assert_eq!(ja, autopen::ink::json::to_string(&b[0]));
    assert_ne!(ja, autopen::ink::json::to_string(&c[0]));
    // Two instances of a letter in one output differ (never a copy).
    let es: Vec<Vec<Point>> = a[0]
        .segments
        .iter()
        .filter(|s| s.kind == SegmentKind::Char && s.text == "o")
        .map(|s| normalized(&a[0], s))
        .collect();
    assert!(es.len() >= 2);
    assert!(shape_distance(&es[0], &es[1]) > 1e-3);
}

#[test]
fn a_character_learned_from_one_sample_is_not_written_the_same_twice() {
    // The printed hand's writer wrote one semicolon; in one word the page's per-word
    // changes of size and slope are the same for every letter, so only the model can make
    // the three semicolons differ.
    let style = builtin_style();
    let semicolon = &style.char_model(';').expect("a ;").variants[0];
    assert_eq!(
        semicolon.count, 1,
        "the test needs a single-sample character"
    );
    let ink = &write("a;;;", &style, None, &options(5)).unwrap()[0];
    let marks: Vec<Vec<Point>> = ink
        .segments
        .iter()
        .filter(|s| s.kind == SegmentKind::Char && s.text == ";")
        .map(|s| normalized(ink, s))
        .collect();
    assert_eq!(marks.len(), 3);
    for (i, a) in marks.iter().enumerate() {
        for b in &marks[i + 1..] {
            assert!(shape_distance(a, b) > 1e-3, "two semicolons are copies");
        }
    }
}

/// A segment's points, resampled to 32 and moved to their centroid.
fn normalized(ink: &Ink, s: &autopen::ink::Segment) -> Vec<Point> {
    let pts: Vec<Point> = ink
        .pieces(&s.ranges)
        .into_iter()
        .flatten()
        .copied()
        .collect();
    let r = autopen::geom::polyline::resample_count(&pts, 32);
    let c = r.iter().fold(Point::ZERO, |a, &p| a + p) / r.len() as f64;
    r.into_iter().map(|p| p - c).collect()
}

fn shape_distance(a: &[Point], b: &[Point]) -> f64 {
    a.iter().zip(b).map(|(p, q)| p.dist(*q)).sum::<f64>() / a.len() as f64
}

#[test]
fn missing_characters_behave_as_documented() {
    // Accented Latin letters are composed in every hand (issue 27); a character of another
    // script is still missing, and only it is listed.
    let style = builtin_style();
    let err = write("naïve café 漢字", &style, None, &options(1))
        .unwrap_err()
        .to_string();
    assert!(err.contains("'漢'") && err.contains("'字'"), "{err}");
    assert!(!err.contains("'ï'") && !err.contains("'é'"), "{err}");
    let mut o = options(1);
    o.page.missing = MissingPolicy::Skip;
    let pages = write("naïve café 漢字", &style, None, &o).unwrap();
    let n = pages[0]
        .segments
        .iter()
        .filter(|s| s.kind == SegmentKind::Char)
        .count();
    assert_eq!(n, 9);
}

#[test]
fn a_thousand_words_stay_inside_the_margins_in_order() {
    let style = builtin_style();
    let words = [
        "letter", "from", "the", "garden", "we", "planted", "roses", "and", "tulips", "in",
        "spring", "Dear", "friend,",
    ];
    let mut text = String::new();
    for i in 0..1000 {
        text.push_str(words[i % words.len()]);
        text.push(if i % 97 == 96 { '\n' } else { ' ' });
        if i % 300 == 299 {
            text.push('\n');
        }
    }
    let o = options(5);
    let pages = write(&text, &style, None, &o).unwrap();
    assert!(pages.len() > 1, "1000 words need several A5 pages");
    let m = o.page.margins;
    let mut words_seen = 0;
    for p in &pages {
        // Positions count into the page's own part of the text.
        let mut next_index = 0;
        let b = p.bounds();
        assert!(b.min.x >= m.left - 1e-9 && b.min.y >= m.top - 1e-9, "{b:?}");
        assert!(b.max.x <= o.page.paper.width - m.right + 1e-9, "{b:?}");
        assert!(b.max.y <= o.page.paper.height - m.bottom + 1e-9, "{b:?}");
        for w in &p.words {
            assert!(w.index >= next_index, "words out of order");
            next_index = w.index;
            words_seen += 1;
        }
    }
    assert_eq!(words_seen, 1000);
    assert_every_character_labelled(&pages, &text);
}

#[test]
fn words_are_spaced_as_the_writer_spaces_them_or_as_asked() {
    let style = builtin_style();
    let text = "we planted roses and tulips in the garden in spring and then we sat \
                in the sun and read the letters from our friends far away";
    let mean_space = |word_spacing_mm: Option<f64>, size_mm: f64| -> f64 {
        let mut o = options(9);
        o.page.word_spacing_mm = word_spacing_mm;
        o.page.size_mm = size_mm;
        let spaces: Vec<f64> = write(text, &style, None, &o)
            .unwrap()
            .iter()
            .flat_map(|p| autopen_eval::word_spaces_mm(p, style.layout.slant_deg))
            .collect();
        assert!(spaces.len() >= 15, "{}", spaces.len());
        spaces.iter().sum::<f64>() / spaces.len() as f64
    };
    for size in [3.0, 5.0] {
        // The writer's, in x-heights (here the default's 1.1: the built-in's writer wrote
        // no lines).
        let own = mean_space(None, size);
        let want = style.layout.word_space.mean * size;
        assert!(
            (own / want - 1.0).abs() < 0.15,
            "{own:.2} mm, want {want:.2}"
        );
        // As asked, in mm, whatever the size.
        let asked = mean_space(Some(9.0), size);
        assert!((asked / 9.0 - 1.0).abs() < 0.15, "{asked:.2} mm, asked 9");
    }
    let mut o = options(9);
    o.page.word_spacing_mm = Some(-1.0);
    // The core says what is wrong in its own words; the command line's help names the flag.
    let e = write(text, &style, None, &o).unwrap_err();
    assert!(
        matches!(
            e,
            autopen::Error::OutOfRange {
                what: autopen::error::Setting::WordSpacing,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .starts_with("word spacing -1: must be at least 0 mm"),
        "{e}"
    );
    let help = autopen_cli::cli::help::help(&e).unwrap_or_default();
    assert!(help.contains("--word-spacing"), "{help}");
}

#[test]
fn json_output_parses_back_and_labels_every_character_once() {
    let style = builtin_style();
    let text = "Dear Ada,\n\nthank you for the lovely letter!";
    let pages = write(text, &style, None, &options(2)).unwrap();
    assert_eq!(pages.len(), 1);
    let json = autopen::ink::json::to_string(&pages[0]);
    let back = autopen::ink::json::from_str(&json, std::path::Path::new("out.json")).unwrap();
    // Coordinates are written to 0.001 mm: everything but the rounding survives, and
    // writing what was read gives the same file.
    let page = &pages[0];
    assert_eq!(back.segments, page.segments);
    assert_eq!((&back.words, &back.lines), (&page.words, &page.lines));
    assert_eq!(back.strokes.len(), page.strokes.len());
    for (a, b) in back.strokes.iter().zip(&page.strokes) {
        assert_eq!(a.points.len(), b.points.len());
        assert!(
            a.points
                .iter()
                .zip(&b.points)
                .all(|(p, q)| p.dist(*q) <= 0.000_71)
        );
    }
    assert_eq!(
        autopen::ink::json::to_string(&back),
        json,
        "rewriting changes the file"
    );
    let mut seen = vec![0; text.chars().count()];
    for s in back.segments.iter().filter(|s| s.kind == SegmentKind::Char) {
        let c = text.chars().nth(s.index).unwrap();
        assert_eq!(s.text, c.to_string());
        seen[s.index] += 1;
    }
    for (i, c) in text.chars().enumerate() {
        assert_eq!(
            seen[i],
            usize::from(!c.is_whitespace()),
            "character {i} {c:?}"
        );
    }
    assert!(back.lines.len() >= 2);
}

#[test]
fn joins_are_continuous_and_smoother_than_naive_concatenation() {
    use autopen::synth::word::{Letter, compose_with};
    use rand::SeedableRng;
    let Some(style) = joined_hand() else {
        return;
    };
    let words = [
        "minimum", "letter", "garden", "thank", "lovely", "dear", "morning", "stone", "answer",
        "hello",
    ];
    // Per method, the turns where the first letter hands over to the joining stroke and
    // where the joining stroke hands over to the second letter.
    let mut leaving = [Vec::new(), Vec::new()];
    let mut entering = [Vec::new(), Vec::new()];
    for (k, optimize) in [true, false].into_iter().enumerate() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for _ in 0..10 {
            for w in words {
                let letters: Vec<Letter> = w
                    .chars()
                    .map(|ch| Letter {
                        ch,
                        style: &style,
                        own: true,
                    })
                    .collect();
                let shape = compose_with(&letters, CursiveMode::Always, optimize, &mut rng);
                // Continuity: a joined pair is one stroke, the second letter starting on the
                // stroke where the first ends.
                for (p, joined) in shape.joined.iter().enumerate() {
                    if *joined {
                        let end = shape.chars[p]
                            .iter()
                            .map(|piece| piece.0)
                            .collect::<Vec<_>>();
                        let start = shape.chars[p + 1][0].0;
                        assert!(end.contains(&start), "{w}: pair {p} is not on one stroke");
                    }
                }
                for (a, b) in autopen_eval::junction_turns_split(&shape) {
                    leaving[k].push(a);
                    entering[k].push(b);
                }
            }
        }
    }
    let q = |v: &[f64], f: f64| {
        let mut v = v.to_vec();
        v.sort_by(f64::total_cmp);
        v[((v.len() - 1) as f64 * f) as usize]
    };
    let (ours_p90, naive_p90) = (q(&leaving[0], 0.9), q(&leaving[1], 0.9));
    let (ours_in, naive_in) = (q(&entering[0], 0.5), q(&entering[1], 0.5));
    eprintln!(
        "junction turn leaving the first letter: ours p90 {ours_p90:.1}°, naive {naive_p90:.1}°; \
         entering the second, median: ours {ours_in:.1}°, naive {naive_in:.1}°"
    );
    // The bound: where the first letter hands over (the slope term of Eq. 8), nine in ten
    // junctions turn by less than 30°; naive pasting breaks it.
    assert!(ours_p90 < 30.0, "ours: {ours_p90}");
    assert!(naive_p90 > 45.0, "naive: {naive_p90}");
    // Entering the second letter, a writer's join may end in a cusp of their own (up into
    // the top of an o or a u, then back down): the typical junction is bounded tightly, the
    // upper quartile (where the cusps begin) loosely; naive pasting breaks both.
    assert!(
        ours_in < 25.0 && ours_in < 0.5 * naive_in,
        "{ours_in} vs {naive_in}"
    );
    let (ours_in75, naive_in75) = (q(&entering[0], 0.75), q(&entering[1], 0.75));
    assert!(
        ours_in75 < 70.0 && naive_in75 > 70.0,
        "{ours_in75} vs {naive_in75}"
    );
}

#[test]
fn write_plot_streams_the_page_to_the_simulated_plotter() {
    let exe = env!("CARGO_BIN_EXE_autopen");
    let out = std::env::temp_dir().join(format!("autopen-card-{}.gcode", std::process::id()));
    let run = std::process::Command::new(exe)
        .args([
            "write",
            "Dear Ada, thank you.",
            "-o",
            out.to_str().unwrap(),
            "--plot",
            "--sim",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{err}");
    let report = format!("{}{err}", String::from_utf8_lossy(&run.stdout));
    assert!(
        report.contains("pen lifts") && report.contains("plot time"),
        "{report}"
    );
    let gcode = std::fs::read_to_string(&out).unwrap();
    assert!(gcode.lines().any(|l| l.starts_with("G1 ")));
    std::fs::remove_file(&out).ok();
}

#[test]
fn pages_are_handed_out_as_they_are_laid_out_each_with_its_own_text() {
    let style = builtin_style();
    let mut text = String::new();
    for k in 0..120 {
        text.push_str(&format!(
            "Letter {k}: the garden was full of light, and she wrote about it.\n"
        ));
    }
    let opts = options(4);
    let whole = write(&text, &style, None, &opts).unwrap();
    assert!(whole.len() >= 3, "{} pages", whole.len());
    let mut streamed: Vec<Ink> = Vec::new();
    let mut seen: Vec<autopen::synth::page::PageProgress> = Vec::new();
    autopen::synth::write_into(&text, &style, None, &opts, &mut |p: Ink, at| {
        streamed.push(p);
        seen.push(at);
        Ok(())
    })
    .unwrap();
    // The same pages as written all at once, handed out one by one as each is finished.
    assert_eq!(streamed, whole);
    let total = text.chars().count();
    for (k, at) in seen.iter().enumerate() {
        assert_eq!(at.pages, k + 1);
        assert_eq!(at.chars_total, total);
        assert!(k == 0 || at.chars_done >= seen[k - 1].chars_done);
        assert!(at.chars_done < total || k + 1 == seen.len());
    }
    assert_eq!(seen.last().unwrap().chars_done, total);
    // Each page carries only its part of the text, and its labels count into that part.
    let mut carried = 0;
    for page in &whole {
        let own: Vec<char> = page.text.as_deref().unwrap().chars().collect();
        assert!(
            own.len() < total / 2,
            "a page carries {} characters",
            own.len()
        );
        carried += own.len();
        for s in page.segments.iter().filter(|s| s.kind == SegmentKind::Char) {
            assert_eq!(own[s.index].to_string(), s.text);
        }
        for w in &page.words {
            let at: String = own[w.index..w.index + w.text.chars().count()]
                .iter()
                .collect();
            assert_eq!(at, w.text);
        }
    }
    assert!(carried >= total - 2 * whole.len() && carried <= total);
}

/// Run `autopen write` with extra arguments, returning (success, stderr).
fn write_cli(extra: &[&str], out: &str) -> (bool, String) {
    let exe = env!("CARGO_BIN_EXE_autopen");
    let run = std::process::Command::new(exe)
        .args(["write", "Dear Ada, thank you.", "-o", out])
        .args(extra)
        .output()
        .unwrap();
    (
        run.status.success(),
        String::from_utf8_lossy(&run.stderr).into_owned(),
    )
}

#[test]
fn options_that_would_spoil_the_page_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("card.png");
    let png = png.to_str().unwrap();
    for (args, named) in [
        (&["--line-spacing", "0"][..], "--line-spacing"),
        (&["--line-spacing", "NaN"][..], "--line-spacing"),
        (&["--dpi", "0"][..], "--dpi"),
        (&["--dpi", "100000"][..], "--dpi"),
        (&["--pen-width=-1"][..], "--pen-width"),
        (&["--size", "0"][..], "--size"),
        (&["--size", "inf"][..], "--size"),
        (&["--word-spacing=-2"][..], "--word-spacing"),
        (&["--margins", "80"][..], "printable area"),
        (&["--margins=-5"][..], "--margins"),
    ] {
        let (ok, err) = write_cli(args, png);
        assert!(!ok, "{args:?} was accepted");
        assert!(err.contains(named), "{args:?}: {err}");
        assert!(!std::path::Path::new(png).exists(), "{args:?} wrote a file");
    }
    let (ok, err) = write_cli(&["--dpi", "150", "--line-spacing", "9"], png);
    assert!(ok, "{err}");
    assert!(std::path::Path::new(png).exists());
}
