//! Accuracy of scan ingestion across scan conditions: the kai writer `jhkim`'s isolated
//! characters (real pen-tablet data from the shared folder) are written into page 1 of an
//! A4 sheet, scanned synthetically at several resolutions and pen widths, read back, and
//! compared with the true trajectories. Prints, per condition, the share of boxes whose
//! recovered points lie on average within 0.3 mm of the true trajectory, and the median
//! distances both ways. Run with `cargo run --release --example bench_scan_accuracy`.

use autopen::geom::Point;
use autopen::geom::polyline::point_polyline_distance;
use autopen::ink::{Ink, SegmentKind};
use autopen::scan::layout::{Paper, SheetLayout};
use autopen::scan::read::{ScanOptions, read_page};
use autopen_eval::simulate::{ScanSim, fill_page, scan_page};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::Path;

fn dist(p: Point, lines: &[&[Point]]) -> f64 {
    lines
        .iter()
        .map(|l| point_polyline_distance(p, l))
        .fold(f64::INFINITY, f64::min)
}

fn main() -> autopen::Result<()> {
    let Some(data) = autopen_eval::data::shared_data_dir() else {
        println!("the shared handwriting data is missing; set AUTOPEN_DATA");
        return Ok(());
    };
    let mut inks: Vec<Ink> = Vec::new();
    for d in 0..4 {
        let f = data.join(format!("unipen/data/2/kai/kai0/jhkim{d}.dat"));
        if f.exists() {
            inks.extend(autopen::ink::unipen::read_file(&f, &Default::default())?.inks);
        }
    }
    let sheet = SheetLayout::new(Paper::A4);
    let page = &sheet.pages[0];
    let truth = fill_page(page, &inks, 2.6);
    println!("{} boxes filled from jhkim", truth.segments.len());
    for (dpi, pen) in [
        (300.0, 0.5),
        (300.0, 0.3),
        (300.0, 0.8),
        (200.0, 0.5),
        (150.0, 0.5),
    ] {
        let sim = ScanSim {
            dpi,
            pen_width: pen,
            blur: dpi / 300.0,
            ..ScanSim::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let img = scan_page(page, Some(&truth), &sim, &mut rng)?;
        let (ink, _) = read_page(&img, Path::new("bench.png"), &ScanOptions::default())?;
        let mut fwd = Vec::new();
        let mut back = Vec::new();
        let mut index = 0;
        for (i, cell) in page.cells.iter().enumerate() {
            let here = index;
            index += cell.text.chars().count() + 1;
            let Some(t) = truth.segments.iter().find(|s| s.index == i) else {
                continue;
            };
            let tl = truth.pieces(&t.ranges);
            let got = ink
                .segments
                .iter()
                .find(|s| s.kind == SegmentKind::Char && s.index == here);
            let Some(g) = got else {
                fwd.push(f64::INFINITY);
                back.push(f64::INFINITY);
                continue;
            };
            let gl = ink.pieces(&g.ranges);
            let gp: Vec<Point> = gl.iter().flat_map(|p| p.iter().copied()).collect();
            let tp: Vec<Point> = tl.iter().flat_map(|p| p.iter().copied()).collect();
            fwd.push(gp.iter().map(|&p| dist(p, &tl)).sum::<f64>() / gp.len().max(1) as f64);
            back.push(tp.iter().map(|&p| dist(p, &gl)).sum::<f64>() / tp.len().max(1) as f64);
        }
        let n = fwd.len();
        let good = fwd.iter().filter(|&&d| d < 0.3).count();
        fwd.sort_by(f64::total_cmp);
        back.sort_by(f64::total_cmp);
        println!(
            "{dpi:>4} dpi, pen {pen} mm: {good}/{n} boxes under 0.3 mm; recovered→true median {:.3} mm (worst {:.3}); true→recovered median {:.3} mm (90th pct {:.3})",
            fwd[n / 2],
            fwd[n - 1],
            back[n / 2],
            back[n * 9 / 10]
        );
    }
    Ok(())
}
