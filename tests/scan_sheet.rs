//! Reading rendered sample sheets: a blank sheet gives all marks, its id and every box
//! (all empty); bad scans get clear errors.

use autopen::geom::Point;
use autopen::scan::layout::{Paper, SheetLayout, mark_centres};
use autopen::scan::raster::Gray;
use autopen::scan::read::{ScanOptions, locate, read_page};
use autopen_eval::simulate::{ScanSim, distortion, scan_page};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::Path;

fn blank(paper: Paper, page: usize, sim: &ScanSim, seed: u64) -> Gray {
    let sheet = SheetLayout::new(paper);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    scan_page(&sheet.pages[page], None, sim, &mut rng).unwrap()
}

#[test]
fn blank_sheet_marks_id_and_boxes_are_found() {
    let sim = ScanSim::default();
    for (paper, page) in [(Paper::A4, 0), (Paper::Letter, 1)] {
        let img = blank(paper, page, &sim, 7);
        let loc = locate(&img, Path::new("blank.png")).unwrap();
        assert_eq!(loc.id.paper, paper);
        assert_eq!(loc.id.page as usize, page + 1);
        // Marks where the simulated camera put them.
        let k = sim.dpi / 25.4;
        let d = distortion(img.width, img.height, &sim).unwrap();
        for (found, mm) in loc.marks.iter().zip(mark_centres(paper)) {
            let want = d.apply(mm * k);
            assert!(found.dist(want) < 1.5, "{found:?} vs {want:?}");
        }
        // Every cell is found, and every one is empty (the printed guides are not ink).
        let (ink, warnings) =
            read_page(&img, Path::new("blank.png"), &ScanOptions::default()).unwrap();
        let cells = SheetLayout::new(paper).pages[page].cells.len();
        assert_eq!(ink.strokes.len(), 0, "{:?}", &ink.strokes.first());
        assert_eq!(warnings.len(), cells, "{warnings:?}");
        assert!(
            warnings.iter().all(|w| w.contains("is empty")),
            "{warnings:?}"
        );
        let first = &SheetLayout::new(paper).pages[page].cells[0].text;
        assert!(
            warnings[0].contains(&format!("box '{first}' (#1)")),
            "{}",
            warnings[0]
        );
        // A box's cut maps inside the image.
        let c = &SheetLayout::new(paper).pages[page].cells[0];
        let p = loc.to_image.apply(c.rect.center());
        assert!(p.x > 0.0 && p.y > 0.0 && p.x < img.width as f64 && p.y < img.height as f64);
        let _ = Point::new(0.0, 0.0);
    }
}

#[test]
fn missing_mark_is_named() {
    let sim = ScanSim {
        rotation: 0.0,
        perspective: 0.0,
        ..ScanSim::default()
    };
    let mut img = blank(Paper::A4, 0, &sim, 1);
    // Paint over the bottom-right corner.
    let (w, h) = (img.width, img.height);
    for y in h * 4 / 5..h {
        for x in w * 4 / 5..w {
            img.data[y * w + x] = 230;
        }
    }
    let e = locate(&img, Path::new("scan1.png"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("scan1.png") && e.contains("bottom-right corner"),
        "{e}"
    );
    assert!(!e.contains("top-left"), "{e}");
}

#[test]
fn wrong_sheet_id_is_rejected() {
    let sim = ScanSim {
        rotation: 0.0,
        perspective: 0.0,
        ..ScanSim::default()
    };
    let mut img = blank(Paper::A4, 0, &sim, 2);
    // Blank out the id code (between the top marks).
    let k = sim.dpi / 25.4;
    let d = distortion(img.width, img.height, &sim).unwrap();
    let a = d.apply(Point::new(36.0, 9.0) * k);
    let b = d.apply(Point::new(104.0, 15.0) * k);
    for y in a.y as usize..b.y as usize {
        for x in a.x as usize..b.x as usize {
            img.data[y * img.width + x] = 235;
        }
    }
    let e = locate(&img, Path::new("scan2.png"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("scan2.png") && e.contains("sheet id"), "{e}");
}

#[test]
fn too_dark_and_too_light_pages_are_rejected() {
    let sim = ScanSim {
        rotation: 0.0,
        perspective: 0.0,
        ..ScanSim::default()
    };
    let img = blank(Paper::A4, 0, &sim, 3);
    let dark = Gray {
        data: img.data.iter().map(|&v| v / 5).collect(),
        ..img.clone()
    };
    let e = locate(&dark, Path::new("dark.png"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("dark.png") && e.contains("too dark"), "{e}");
    let light = Gray {
        data: img.data.iter().map(|&v| 220 + v / 8).collect(),
        ..img
    };
    let e = locate(&light, Path::new("light.png"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("light.png") && e.contains("too light"), "{e}");
}

#[test]
fn unreadable_file_names_the_file() {
    let dir = std::env::temp_dir().join(format!("autopen-scan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("not-an-image.png");
    std::fs::write(&p, b"hello").unwrap();
    assert!(!autopen::scan::is_image(&p), "the bytes say it is no image");
    let png = dir.join("small.png");
    std::fs::write(&png, Gray::new(4, 4, 200).to_png().unwrap()).unwrap();
    assert!(autopen::scan::is_image(&png));
    let e = autopen::scan::read_scans(&[p], &ScanOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("not-an-image.png") && e.contains("PNG or JPEG"),
        "{e}"
    );
}

#[test]
fn box_with_ink_beyond_it_is_skipped_and_reported() {
    use autopen::ink::{Ink, Stroke};
    let sim = ScanSim::default();
    let sheet = SheetLayout::new(Paper::A4);
    let page = &sheet.pages[0];
    let mut ink = Ink::new();
    // Box 0 ('a'): a small mark inside. Box 1 ('b'): a stroke running 4 mm below the box.
    let a = &page.cells[0];
    let c = a.rect.center();
    ink.strokes
        .push(Stroke::new(vec![c, c + Point::new(3.0, 2.0)]));
    let b = &page.cells[1];
    let top = Point::new(b.rect.center().x, b.rect.min.y + 3.0);
    ink.strokes.push(Stroke::new(vec![
        top,
        Point::new(top.x, b.rect.max.y + 4.0),
    ]));
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let img = scan_page(page, Some(&ink), &sim, &mut rng).unwrap();
    let dir = std::env::temp_dir().join(format!("autopen-scan-debug-{}", std::process::id()));
    let opts = ScanOptions {
        debug: Some(dir.clone()),
        ..ScanOptions::default()
    };
    let (got, warnings) = read_page(&img, Path::new("stray.png"), &opts).unwrap();
    // --debug: the stages of the page and of the box that was read.
    for f in [
        "page1-binarized",
        "page1-boxes",
        "page1-cell000-binarized",
        "page1-cell000-skeleton",
        "page1-cell000-traced",
        // The skipped box: a picture of what was read, named in the warning.
        "page1-cell001-skipped-outside",
    ] {
        let bytes = std::fs::read(dir.join(format!("{f}.png"))).unwrap();
        assert!(Gray::decode(&bytes).is_ok(), "{f}");
    }
    let _ = std::fs::remove_dir_all(&dir);
    let stray: Vec<&String> = warnings
        .iter()
        .filter(|w| w.contains("outside the expected size"))
        .collect();
    assert_eq!(stray.len(), 1, "{warnings:?}");
    assert!(
        stray[0].contains("stray.png")
            && stray[0].contains("box 'b' (#1)")
            && stray[0].contains("cell001-skipped-outside.png"),
        "{}",
        stray[0]
    );
    // Box 'a' was read, box 'b' was not used at all.
    assert!(got.segments.iter().any(|s| s.text == "a"));
    assert!(!got.segments.iter().any(|s| s.text == "b"));
    assert_eq!(got.segments.len(), 1);
    // The ink is valid and survives the native JSON format.
    let json = autopen::ink::json::to_string(&got);
    let back = autopen::ink::json::from_str(&json, Path::new("x.json")).unwrap();
    assert_eq!(back.segments, got.segments);
    assert_eq!(back.text, got.text);
    assert_eq!(back.strokes.len(), got.strokes.len());
    for (a, b) in back.strokes.iter().zip(&got.strokes) {
        assert_eq!(a.points.len(), b.points.len());
        assert!(
            a.points
                .iter()
                .zip(&b.points)
                .all(|(p, q)| p.dist(*q) < 1e-3)
        );
    }
}

#[test]
fn page_turned_upside_down_is_read() {
    let sim = ScanSim {
        dpi: 150.0,
        rotation: 178.0,
        ..ScanSim::default()
    };
    let img = blank(Paper::A4, 2, &sim, 4);
    let loc = locate(&img, Path::new("turned.png")).unwrap();
    assert_eq!(loc.id.page, 3);
    // The sheet's top-left mark is at the image's bottom right.
    assert!(loc.marks[0].x > img.width as f64 / 2.0 && loc.marks[0].y > img.height as f64 / 2.0);
}
