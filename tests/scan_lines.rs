//! Paper as people give it (issue 18, item 0): sample sheets filled with real handwriting
//! at its natural size (long ascenders and descenders, not shrunk to the printed band),
//! photographed three ways (a flatbed scan, a phone photo tilted 12° in uneven light saved
//! as JPEG 80, a poor photo tilted 25° with a shadow across a corner, 1500 pixels, JPEG 60),
//! and read back: every filled box, and the writing lines, whose printed prompts are never
//! read as ink.

use autopen::ink::SegmentKind;
use autopen::ink::read::{ReadOptions, read_paths};
use autopen::scan::layout::CellKind;
use autopen_eval::roundtrip::{RoundTripOptions, fill_form, scan_form, word_reading};
use autopen_eval::simulate::ScanSim;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn lines_with_long_descenders_are_read_from_scans_and_photos() {
    let Some(data) = autopen_eval::data::for_test("lines_with_long_descenders_are_read") else {
        return;
    };
    // A printing writer and one who joins nearly everything.
    for writer in ["ktum", "scoh"] {
        let loaded = read_paths(
            &[data.join("unipen/data")],
            &ReadOptions {
                writer: Some(writer.into()),
                ..ReadOptions::default()
            },
        )
        .unwrap();
        let base = RoundTripOptions {
            // An x-height of about 4.5 mm: descenders of 5–7 mm below the baseline.
            scale: 3.0,
            fit_words: false,
            ..RoundTripOptions::default()
        };
        let form = fill_form(&loaded.inks, &base).unwrap();
        let lines = form
            .sheet
            .pages
            .iter()
            .flat_map(|p| &p.cells)
            .filter(|c| c.kind != CellKind::Char)
            .count();
        let boxes: usize = form
            .pages
            .iter()
            .map(|p| {
                p.segments
                    .iter()
                    .filter(|s| s.kind == SegmentKind::Char && s.word.is_none())
                    .count()
            })
            .sum();
        for (name, sim) in [
            ("flatbed", ScanSim::flatbed()),
            ("phone", ScanSim::phone()),
            ("poor photo", ScanSim::poor_photo()),
        ] {
            let opts = RoundTripOptions {
                sim,
                ..base.clone()
            };
            let mut rng = ChaCha8Rng::seed_from_u64(18);
            let scanned = scan_form(&form, Some(writer), &opts, &mut rng).unwrap();
            let read_lines: usize = scanned.inks.iter().map(|i| i.lines.len()).sum();
            let read_boxes: usize = scanned
                .inks
                .iter()
                .map(|i| {
                    i.segments
                        .iter()
                        .filter(|s| s.kind == SegmentKind::Char && s.word.is_none())
                        .count()
                })
                .sum();
            let r = word_reading(&form.truth, &scanned.inks);
            println!(
                "{writer}, {name}: boxes {read_boxes}/{boxes}, lines {read_lines}/{lines}; letters: ink precision {:.2}, recall {:.2}; {} skipped",
                r.ink_precision,
                r.ink_recall,
                scanned.warnings.len()
            );
            for w in &scanned.warnings {
                println!("  {w}");
            }
            assert_eq!(
                read_boxes, boxes,
                "{writer}, {name}: {:?}",
                scanned.warnings
            );
            // At least 14 lines in 15 (the measure on the 15-line default form).
            assert!(
                read_lines * 15 >= lines * 14,
                "{writer}, {name}: {read_lines} of {lines} lines: {:?}",
                scanned.warnings
            );
            assert!(
                r.ink_precision >= 0.75 && r.ink_recall >= 0.75,
                "{writer}, {name}: {r:?}"
            );
        }
    }
}
