//! Speed of scan ingestion: render one filled A4 page at 300 dpi (real kai characters when
//! the shared data is present, else an empty sheet), then time locating the page and reading
//! all its boxes. Prints the median of several runs. Run with
//! `cargo run --release --example bench_scan [scan.png]` (the optional file keeps the scan).

use autopen::ink::{Ink, SegmentKind, Stroke};
use autopen::scan::layout::{Paper, SheetLayout};
use autopen::scan::read::{ScanOptions, locate, read_page};
use autopen_eval::simulate::{ScanSim, scan_page};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::time::Instant;

fn main() -> autopen::Result<()> {
    let sheet = SheetLayout::new(Paper::A4);
    let page = &sheet.pages[0];
    // Fill the boxes with kai letters (first sample of each), scaled about 2.6x.
    let mut ink = Ink::new();
    if let Some(data) = autopen_eval::data::shared_data_dir() {
        let f = data.join("unipen/data/2/kai/kai0/jhkim0.dat");
        let read = autopen::ink::unipen::read_file(&f, &Default::default())?;
        for cell in &page.cells {
            let seg = read
                .inks
                .iter()
                .flat_map(|i| i.segments.iter().map(move |s| (i, s)))
                .find(|(_, s)| s.kind == SegmentKind::Char && s.text == cell.text);
            let Some((src, seg)) = seg else { continue };
            let pts: Vec<_> = src.pieces(&seg.ranges);
            let b = autopen::geom::polyline::bounds(pts.iter().flat_map(|p| p.iter()));
            let s = (2.6f64)
                .min(12.0 / b.width().max(0.1))
                .min(10.0 / b.height().max(0.1));
            for p in pts {
                let c = cell.rect.center();
                ink.strokes.push(Stroke::new(
                    p.iter()
                        .map(|q| {
                            autopen::geom::Point::new(
                                c.x + (q.x - b.center().x) * s,
                                cell.baseline - (b.max.y - q.y) * s,
                            )
                        })
                        .collect(),
                ));
            }
        }
    }
    let t = Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let img = scan_page(page, Some(&ink), &ScanSim::default(), &mut rng)?;
    println!(
        "synthetic scan {}x{} px rendered in {:.2} s ({} strokes)",
        img.width,
        img.height,
        t.elapsed().as_secs_f64(),
        ink.strokes.len()
    );
    if let Some(out) = std::env::args().nth(1) {
        // Keep the synthetic scan for trying `autopen scan` on it.
        autopen::error::write_file(Path::new(&out), img.to_png()?)?;
        println!("wrote {out}");
    }
    let opts = ScanOptions::default();
    let mut locate_s = Vec::new();
    let mut read_s = Vec::new();
    let mut chars = 0;
    for _ in 0..5 {
        let t = Instant::now();
        locate(&img, Path::new("bench.png"))?;
        locate_s.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let (got, _) = read_page(&img, Path::new("bench.png"), &opts)?;
        read_s.push(t.elapsed().as_secs_f64());
        chars = got.segments.len();
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "locate (exposure, marks, homography, id): median {:.3} s",
        median(&mut locate_s)
    );
    println!(
        "read_page (locate + {} boxes: binarize, skeleton, trace): median {:.3} s, {chars} characters",
        page.cells.len(),
        median(&mut read_s)
    );
    Ok(())
}
