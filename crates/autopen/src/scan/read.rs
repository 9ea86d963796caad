//! Reading filled-in sample sheets: find the four registration marks, undo rotation, scale
//! and perspective with the homography they give, read the sheet id, binarize each box and
//! line (Sauvola threshold plus a contrast floor against the local paper level, both from
//! integral images, so uneven lighting and tinted paper pass and the faint printed guides
//! drop out), thin the ink, trace pen trajectories and label them with the known text.

use super::homography::Homography;
use super::layout::{
    CUT_MARGIN, Cell, CellKind, ID_BITS, ID_CELL, LAYOUT_VERSION, PageLayout, Paper, SheetId,
    SheetLayout, id_cell_centre, mark_centres,
};
use super::raster::{Gray, Integral, Mask};
use super::trace::{TraceOptions, trace};
use crate::align::scan::{AlignedLine, LetterWidths};
use crate::geom::Point;
use crate::ink::{Ink, Page, PointRef, Range, Segment, SegmentKind, Span, Stroke};
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// Tuning of scan ingestion.
#[derive(Clone, Debug, PartialEq)]
pub struct ScanOptions {
    /// Resolution boxes and lines are resampled to before thinning, pixels per mm.
    pub px_per_mm: f64,
    /// Sauvola's k (how far below the local mean ink must be, scaled by local contrast).
    pub sauvola_k: f64,
    /// Sauvola window side, mm.
    pub window_mm: f64,
    /// Window of the paper-level estimate, mm.
    pub background_mm: f64,
    /// Ink must be darker than this fraction of the local paper level (drops the guides).
    pub contrast: f64,
    /// Ink blobs smaller than this are dirt, mm².
    pub min_blob_mm2: f64,
    /// Boxes with less ink than this are empty, mm².
    pub min_ink_mm2: f64,
    /// Spurs shorter than this are pruned, mm.
    pub spur_mm: f64,
    /// Junctions closer than this are one crossing, mm.
    pub merge_mm: f64,
    /// Point spacing of the output strokes, mm.
    pub step_mm: f64,
    /// Who wrote the sheets (stored in each ink's `writer`).
    pub writer: Option<String>,
    /// Write images of each stage here.
    pub debug: Option<PathBuf>,
    /// The form the scans were printed from, when it is not the default form of the paper
    /// their id names (a form with the writer's own texts, see
    /// [`SheetLayout::custom`]). Its paper must be the one the id says.
    pub form: Option<SheetLayout>,
    /// The writer's letter widths for cutting words into letters; `None`: measured from
    /// the boxes of the page being read (typical widths when it has none).
    /// [`read_scans`] measures them from the boxes of all pages it is given.
    pub letter_widths: Option<LetterWidths>,
}

impl Default for ScanOptions {
    fn default() -> Self {
        ScanOptions {
            px_per_mm: 12.0,
            sauvola_k: 0.2,
            window_mm: 4.0,
            background_mm: 16.0,
            contrast: 0.62,
            min_blob_mm2: 0.08,
            min_ink_mm2: 0.5,
            spur_mm: 0.6,
            merge_mm: 0.6,
            step_mm: 0.25,
            writer: None,
            debug: None,
            form: None,
            letter_widths: None,
        }
    }
}

/// What reading scans gave: one `Ink` per sheet page, and what was skipped and why.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ScanReport {
    /// One ink per page, in page millimetres of the sheet.
    pub inks: Vec<Ink>,
    /// Boxes and lines that were skipped, each with the reason.
    pub warnings: Vec<String>,
}

/// Where a page is in an image.
#[derive(Clone, Debug, PartialEq)]
pub struct Located {
    /// Sheet millimetres to image pixels.
    pub to_image: Homography,
    /// The decoded id.
    pub id: SheetId,
    /// Mark centres found, image pixels, in the order of the sheet's corners: top-left,
    /// top-right, bottom-right, bottom-left of the page (not of the image, when the page is
    /// turned).
    pub marks: [Point; 4],
}

const CORNERS: [&str; 4] = ["top-left", "top-right", "bottom-right", "bottom-left"];

/// True when a file is a PNG or JPEG image (by its first bytes, else by its extension),
/// so that callers can send images here and ink files to the ink readers.
pub fn is_image(path: &Path) -> bool {
    let mut head = [0u8; 4];
    let magic = std::fs::File::open(path)
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head))
        .is_ok();
    if magic {
        return head == [0x89, b'P', b'N', b'G'] || head[..3] == [0xFF, 0xD8, 0xFF];
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    matches!(ext.as_deref(), Some("png" | "jpg" | "jpeg"))
}

/// Read every scanned page (PNG or JPEG files), one `Ink` per image. With `opts.debug`,
/// each image's stage images go to a folder named after the image.
///
/// Word lines are cut into letters by the writer's letter widths measured in the boxes of
/// all the pages (unless `opts.letter_widths` gives them): pages with word lines are read
/// a second time once every box has been read.
pub fn read_scans(paths: &[PathBuf], opts: &ScanOptions) -> Result<ScanReport> {
    let mut pages = Vec::with_capacity(paths.len());
    for p in paths {
        let img = Gray::read(p)?;
        let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("page");
        let opts = ScanOptions {
            debug: opts.debug.as_ref().map(|d| d.join(stem)),
            ..opts.clone()
        };
        let (ink, warnings) = read_page(&img, p, &opts)?;
        pages.push((img, opts, ink, warnings));
    }
    if opts.letter_widths.is_none() {
        let inks: Vec<Ink> = pages.iter().map(|p| p.2.clone()).collect();
        let widths = LetterWidths::measure(&inks);
        for ((img, o, ink, warnings), p) in pages.iter_mut().zip(paths) {
            if ink.words.is_empty() {
                continue;
            }
            let o = ScanOptions {
                letter_widths: Some(widths.clone()),
                ..o.clone()
            };
            (*ink, *warnings) = read_page(img, p, &o)?;
        }
    }
    let mut report = ScanReport::default();
    for (_, _, ink, warnings) in pages {
        report.inks.push(ink);
        report.warnings.extend(warnings);
    }
    Ok(report)
}

/// Check that an image has paper and ink levels a page can be read at.
pub fn check_exposure(img: &Gray, file: &Path) -> Result<()> {
    let small = img.downsample((img.width.max(img.height) / 1000).max(1));
    let paper = small.quantile(0.9);
    let dark = small.quantile(0.002);
    if paper < 70 {
        return Err(Error::parse(
            file,
            0,
            format!(
                "the page is too dark to read (paper level {paper}/255); scan it with more light"
            ),
        ));
    }
    if (paper as i32 - dark as i32) < 60 {
        return Err(Error::parse(
            file,
            0,
            format!(
                "the page is too light (no dark ink or marks: darkest {dark}/255, paper {paper}/255); scan it darker"
            ),
        ));
    }
    Ok(())
}

/// A dark, filled, squarish blob that may be a registration mark: its area and centre on
/// the downsampled image.
#[derive(Clone, Copy, Debug)]
struct MarkCandidate {
    area: usize,
    centre: Point,
}

/// Find the four registration marks, in the order top-left, top-right, bottom-right,
/// bottom-left of the image as the page lies (the id code then tells whether the page is
/// turned). The marks are the four dark squares, alike in size, that make the best
/// rectangle of the sheet's proportions, wherever they are in the picture: a photo may
/// show the page turned by 25° and small in the frame. Dense writing can make a square
/// blob too, so the plausible rectangles come best first and the caller keeps the first
/// whose id code reads. When no four make one, the error names the corners (of the
/// picture) where no mark was seen.
pub fn find_marks(img: &Gray, file: &Path) -> Result<Vec<[Point; 4]>> {
    let f = (img.width.max(img.height) / 1000).max(1);
    let small = img.downsample(f);
    let candidates = mark_candidates(&small);
    let quads = plausible_rectangles(&candidates);
    if quads.is_empty() {
        return Err(missing_marks(&candidates, small.width, small.height, file));
    }
    let refine = |quad: [MarkCandidate; 4]| {
        quad.map(|c| refine_mark(img, c.centre * f as f64, (c.area as f64).sqrt() * f as f64))
    };
    Ok(quads.into_iter().map(refine).collect())
}

/// Every dark blob of the (downsampled) image that could be a mark: darker than its
/// surroundings, not touching the picture's border, about square, mostly filled.
fn mark_candidates(small: &Gray) -> Vec<MarkCandidate> {
    let (w, h) = (small.width, small.height);
    let it = Integral::new(small);
    let r = (w.min(h) / 12).max(3) as isize;
    let mut mask = Mask::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let m = it.mean(x as isize, y as isize, r);
            mask.data[y * w + x] = (small.data[y * w + x] as f64) < 0.55 * m;
        }
    }
    let mut out = Vec::new();
    for c in &mask.components() {
        let (x0, y0, x1, y1) = c.bbox;
        if x0 == 0 || y0 == 0 || x1 + 1 >= w || y1 + 1 >= h {
            continue;
        }
        let (bw, bh) = ((x1 - x0 + 1) as f64, (y1 - y0 + 1) as f64);
        // A square turned by up to 45° fills half its box.
        let fill = c.area() as f64 / (bw * bh);
        if bw < 4.0 || bh < 4.0 || !(0.6..=1.6).contains(&(bw / bh)) || fill < 0.45 {
            continue;
        }
        out.push(MarkCandidate {
            area: c.area(),
            centre: Point::new((x0 + x1) as f64 / 2.0, (y0 + y1) as f64 / 2.0),
        });
    }
    out.sort_by_key(|c| std::cmp::Reverse(c.area));
    out
}

/// How many of the largest candidates the rectangle search looks at.
const MARK_SEARCH: usize = 10;

/// How many rectangles of candidates `locate` tries before it gives up on a picture.
const MARK_QUADS: usize = 6;

/// The quadruples of candidates that could be the sheet's rectangle of marks (its side
/// ratio, for A4 or Letter, seen in perspective: opposite sides alike, marks of similar
/// size), best first, each ordered clockwise from the one nearest the picture's top-left.
fn plausible_rectangles(candidates: &[MarkCandidate]) -> Vec<[MarkCandidate; 4]> {
    let c: Vec<MarkCandidate> = candidates.iter().take(MARK_SEARCH).copied().collect();
    let ratios: Vec<f64> = [Paper::A4, Paper::Letter]
        .iter()
        .map(|&p| {
            let m = mark_centres(p);
            m[0].dist(m[1]) / m[1].dist(m[2])
        })
        .collect();
    let mut found: Vec<(f64, [MarkCandidate; 4])> = Vec::new();
    let n = c.len();
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                for l in k + 1..n {
                    let quad = [c[i], c[j], c[k], c[l]];
                    if let Some((score, ordered)) = rectangle_score(quad, &ratios)
                        && score < 0.35
                    {
                        found.push((score, ordered));
                    }
                }
            }
        }
    }
    found.sort_by(|a, b| a.0.total_cmp(&b.0));
    found.into_iter().take(MARK_QUADS).map(|(_, q)| q).collect()
}

/// How far four mark candidates are from the sheet's rectangle of marks (0: exactly one),
/// with the candidates ordered clockwise (in the picture, y down) from the one nearest its
/// top-left; `None` when they are not a convex quadrilateral of marks alike in size.
fn rectangle_score(quad: [MarkCandidate; 4], ratios: &[f64]) -> Option<(f64, [MarkCandidate; 4])> {
    let (amin, amax) = quad.iter().fold((usize::MAX, 0), |(lo, hi), c| {
        (lo.min(c.area), hi.max(c.area))
    });
    if amax > 3 * amin.max(1) {
        return None;
    }
    let centre = quad.iter().fold(Point::ZERO, |s, c| s + c.centre) / 4.0;
    let mut q = quad;
    // Clockwise on the picture (y down) is increasing angle.
    q.sort_by(|a, b| {
        (a.centre - centre)
            .angle()
            .total_cmp(&(b.centre - centre).angle())
    });
    let start = (0..4)
        .min_by(|&a, &b| {
            let s = |i: usize| q[i].centre.x + q[i].centre.y;
            s(a).total_cmp(&s(b))
        })
        .unwrap_or(0);
    q.rotate_left(start);
    let side = |a: usize, b: usize| q[a].centre.dist(q[b].centre);
    let (top, right, bottom, left) = (side(0, 1), side(1, 2), side(2, 3), side(3, 0));
    // Convex: every turn the same way round.
    let turns: Vec<f64> = (0..4)
        .map(|i| {
            let (a, b, c) = (q[i].centre, q[(i + 1) % 4].centre, q[(i + 2) % 4].centre);
            (b - a).cross(c - b)
        })
        .collect();
    if !(turns.iter().all(|t| *t > 0.0) || turns.iter().all(|t| *t < 0.0)) {
        return None;
    }
    let unlike = |a: f64, b: f64| (a - b).abs() / (a + b).max(1e-9);
    // Perspective makes opposite sides differ a little; a photo may show the page on its
    // side, so the ratio is matched either way round.
    let ratio = (top + bottom) / (left + right).max(1e-9);
    let off = ratios
        .iter()
        .map(|&r| unlike(ratio, r).min(unlike(ratio, 1.0 / r)))
        .fold(f64::INFINITY, f64::min);
    let score = unlike(top, bottom) + unlike(left, right) + 2.0 * off;
    Some((score, q))
}

/// The error for a picture where no four marks make the sheet's rectangle, naming the
/// corners of the picture where no mark candidate was seen.
fn missing_marks(candidates: &[MarkCandidate], w: usize, h: usize, file: &Path) -> Error {
    let mut seen = [false; 4];
    // Only blobs about the size of the largest: an id cell is no mark.
    let largest = candidates.first().map_or(0, |c| c.area);
    for c in candidates.iter().filter(|c| 4 * c.area >= largest) {
        let (cx, cy) = (c.centre.x, c.centre.y);
        let left = cx < 0.35 * w as f64;
        let right = cx > 0.65 * w as f64;
        let top = cy < 0.35 * h as f64;
        let bottom = cy > 0.65 * h as f64;
        let corner = match (left, right, top, bottom) {
            (true, _, true, _) => 0,
            (_, true, true, _) => 1,
            (_, true, _, true) => 2,
            (true, _, _, true) => 3,
            _ => continue,
        };
        seen[corner] = true;
    }
    let missing: Vec<&str> = (0..4).filter(|&i| !seen[i]).map(|i| CORNERS[i]).collect();
    let message = if missing.is_empty() {
        "registration marks not found: no four dark squares make the sheet's rectangle (is this an autopen sample sheet, with all four corners in the picture?)".to_string()
    } else {
        format!(
            "registration mark not found in the {} corner{}: is this an autopen sample sheet, with all four corners in the picture?",
            missing.join(", "),
            if missing.len() > 1 { "s" } else { "" }
        )
    };
    Error::parse(file, 0, message)
}

/// Centroid of the dark pixels of a mark, at full resolution.
fn refine_mark(img: &Gray, c: Point, side: f64) -> Point {
    let r = side.max(2.0);
    let (x0, x1) = (
        (c.x - r).max(0.0) as usize,
        ((c.x + r) as usize).min(img.width - 1),
    );
    let (y0, y1) = (
        (c.y - r).max(0.0) as usize,
        ((c.y + r) as usize).min(img.height - 1),
    );
    let mut lo = 255u8;
    let mut hi = 0u8;
    for y in y0..=y1 {
        for x in x0..=x1 {
            let v = img.data[y * img.width + x];
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    let mid = (lo as f64 + hi as f64) / 2.0;
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
    for y in y0..=y1 {
        for x in x0..=x1 {
            if (img.data[y * img.width + x] as f64) < mid {
                sx += x as f64 + 0.5;
                sy += y as f64 + 0.5;
                n += 1.0;
            }
        }
    }
    if n > 0.0 {
        Point::new(sx / n, sy / n)
    } else {
        c
    }
}

/// Read the id code under a homography (sheet mm → image px).
fn read_id(img: &Gray, h: &Homography) -> Option<SheetId> {
    let mean_at = |c: Point, half: f64| {
        let mut s = 0.0;
        for i in 0..5 {
            for j in 0..5 {
                let p =
                    c + Point::new((i as f64 - 2.0) / 2.0 * half, (j as f64 - 2.0) / 2.0 * half);
                let q = h.apply(p);
                s += img.sample(q.x, q.y);
            }
        }
        s / 25.0
    };
    let levels: Vec<f64> = (0..ID_BITS)
        .map(|i| mean_at(id_cell_centre(i), 1.0))
        .collect();
    // Each cell against the paper just above and below it: a shadow across the code makes
    // the empty cells in it darker than the filled cells in the light.
    let paper: Vec<f64> = (0..ID_BITS)
        .map(|i| {
            let c = id_cell_centre(i);
            let off = Point::new(0.0, ID_CELL);
            mean_at(c - off, 0.5).max(mean_at(c + off, 0.5))
        })
        .collect();
    let lo = levels.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = levels.iter().cloned().fold(0.0, f64::max);
    if hi - lo < 40.0 {
        return None;
    }
    let mut bits = [false; ID_BITS];
    for ((b, v), p) in bits.iter_mut().zip(&levels).zip(&paper) {
        *b = *v < 0.6 * p;
    }
    SheetId::from_bits(&bits)
}

/// Find the page in an image: exposure, marks, homography and id.
pub fn locate(img: &Gray, file: &Path) -> Result<Located> {
    check_exposure(img, file)?;
    // The page may be upright or turned by quarter turns (a phone photo): sheet corner i
    // is then image corner i + turn. The id code tells which, and the paper.
    let tries = find_marks(img, file)?.into_iter().flat_map(|marks| {
        (0..4).flat_map(move |turn| [(marks, turn, Paper::A4), (marks, turn, Paper::Letter)])
    });
    for (marks, turn, paper) in tries {
        let image_marks: [Point; 4] = std::array::from_fn(|i| marks[(i + turn) % 4]);
        let Some(h) = Homography::from_points(&mark_centres(paper), &image_marks) else {
            continue;
        };
        if let Some(id) = read_id(img, &h)
            && id.paper == paper
        {
            if super::layout::Geometry::of(id.version).is_none() {
                return Err(Error::parse(
                    file,
                    0,
                    format!(
                        "the sheet has layout version {}, this autopen reads versions 1 to {LAYOUT_VERSION}: print a new sheet with `autopen sheet`",
                        id.version
                    ),
                ));
            }
            return Ok(Located {
                to_image: h,
                id,
                marks: image_marks,
            });
        }
    }
    Err(Error::parse(
        file,
        0,
        "wrong or unreadable sheet id (the code between the top marks): not an autopen sample sheet of this layout, or the code is damaged",
    ))
}

/// The ink mask of a sheet region, resampled at `opts.px_per_mm`.
pub struct CellRaster {
    /// Top-left of the raster, sheet mm.
    pub origin: Point,
    /// The ink.
    pub mask: Mask,
}

/// Binarize a sheet rectangle (mm) of the image.
pub fn binarize_region(
    img: &Gray,
    it: &Integral,
    h: &Homography,
    rect: crate::geom::Rect,
    opts: &ScanOptions,
) -> CellRaster {
    let res = opts.px_per_mm;
    let w = (rect.width() * res).round().max(1.0) as usize;
    let ht = (rect.height() * res).round().max(1.0) as usize;
    let scale = h.scale_at(rect.center());
    let r1 = (opts.window_mm / 2.0 * scale).round().max(2.0) as isize;
    let r2 = (opts.background_mm / 2.0 * scale).round().max(4.0) as isize;
    // The paper level changes slowly: evaluate it on a coarse grid of blocks.
    const BLOCK: usize = 8;
    let (bw, bh) = (w.div_ceil(BLOCK), ht.div_ceil(BLOCK));
    let mut paper = vec![0.0; bw * bh];
    for by in 0..bh {
        for bx in 0..bw {
            let p = rect.min
                + Point::new(
                    ((bx * BLOCK) as f64 + BLOCK as f64 / 2.0) / res,
                    ((by * BLOCK) as f64 + BLOCK as f64 / 2.0) / res,
                );
            let q = h.apply(p);
            paper[by * bw + bx] = it.mean(q.x as isize, q.y as isize, r2);
        }
    }
    let mut mask = Mask::new(w, ht);
    for y in 0..ht {
        for x in 0..w {
            let p = rect.min + Point::new((x as f64 + 0.5) / res, (y as f64 + 0.5) / res);
            let q = h.apply(p);
            let g = img.sample(q.x, q.y);
            // Paper-bright pixels are not ink whatever Sauvola says: skip its window.
            if g >= opts.contrast * paper[(y / BLOCK) * bw + x / BLOCK] {
                continue;
            }
            let (m, sd) = it.mean_std(q.x as isize, q.y as isize, r1);
            let t = m * (1.0 + opts.sauvola_k * (sd / 128.0 - 1.0));
            mask.data[y * w + x] = g < t;
        }
    }
    CellRaster {
        origin: rect.min,
        mask,
    }
}

/// Smooth a traced pixel path lightly and resample it, in sheet mm.
fn to_mm(path: &[Point], origin: Point, res: f64, step: f64) -> Vec<Point> {
    let mm: Vec<Point> = path.iter().map(|p| origin + *p / res).collect();
    if mm.len() < 3 {
        return mm;
    }
    let n = mm.len();
    let k = 2usize;
    let smooth: Vec<Point> = (0..n)
        .map(|i| {
            if i == 0 || i == n - 1 {
                return mm[i];
            }
            let r = k.min(i).min(n - 1 - i);
            let s = mm[i - r..=i + r]
                .iter()
                .fold(Point::new(0.0, 0.0), |a, &b| a + b);
            s / (2 * r + 1) as f64
        })
        .collect();
    crate::geom::polyline::resample_step(&smooth, step)
}

/// Loops of an isolated letter at least this long in all (mm) decide where it is traced
/// from ([`TraceOptions::loop_start`]).
const LOOP_START_MM: f64 = 2.0;

/// Longest retrace inside a word line (mm): farther, the pen is lifted instead
/// ([`TraceOptions::retrace`]). Never retracing measured best on the scan-versus-tablet
/// comparison (`examples/bench_scan_style.rs`; 1.5 mm and always retracing were worse).
const LINE_RETRACE_MM: f64 = 0.0;

/// The outcome of reading one cell.
enum CellInk {
    Strokes(Vec<Vec<Point>>),
    Skipped(String),
}

fn read_cell(
    img: &Gray,
    it: &Integral,
    h: &Homography,
    cell: &Cell,
    opts: &ScanOptions,
    debug: Option<(&Path, String)>,
) -> Result<CellInk> {
    let res = opts.px_per_mm;
    let raster = binarize_region(img, it, h, cell.cut(), opts);
    let mut mask = raster.mask;
    let min_blob = (opts.min_blob_mm2 * res * res) as usize;
    let comps = mask.components();
    let mut ink_px = 0;
    let mut stray = false;
    for c in &comps {
        if c.area() < min_blob {
            for &i in &c.pixels {
                mask.data[i] = false;
            }
            continue;
        }
        ink_px += c.area();
        let (x0, y0, x1, y1) = c.bbox;
        if x0 == 0 || y0 == 0 || x1 + 1 >= mask.width || y1 + 1 >= mask.height {
            stray = true;
        }
    }
    if (ink_px as f64) < opts.min_ink_mm2 * res * res {
        return Ok(CellInk::Skipped("is empty".into()));
    }
    // A box with ink reaching out of it holds a neighbour's stroke; a line's ink reaching
    // out of its band is the writer's own long ascenders and descenders, read as far as the
    // band goes (the band holds the room the sheet gives the writer; its neighbours' ink
    // starts beyond it).
    if stray && cell.kind == CellKind::Char {
        let mut why = format!(
            "has ink outside the expected size (more than {CUT_MARGIN} mm beyond the printed area)"
        );
        if let Some((dir, stem)) = &debug {
            let p = dir.join(format!("{stem}-skipped-outside.png"));
            crate::error::write_file(&p, mask.to_gray().to_png()?)?;
            why.push_str(&format!("; see {}", p.display()));
        }
        return Ok(CellInk::Skipped(why));
    }
    let skel = super::skeleton::zhang_suen(&mask);
    let topts = TraceOptions {
        spur: opts.spur_mm * res,
        merge: opts.merge_mm * res,
        direction_reach: 0.6 * res,
        retrace: if cell.kind == CellKind::Char {
            f64::INFINITY
        } else {
            LINE_RETRACE_MM * res
        },
        loop_start: if cell.kind == CellKind::Char {
            LOOP_START_MM * res
        } else {
            0.0
        },
    };
    let strokes: Vec<Vec<Point>> = trace(&skel, &topts)
        .iter()
        .map(|s| to_mm(s, raster.origin, res, opts.step_mm))
        .collect();
    if let Some((dir, stem)) = debug {
        let save = |name: &str, g: &Gray| -> Result<()> {
            let p = dir.join(format!("{stem}-{name}.png"));
            crate::error::write_file(&p, g.to_png()?)
        };
        save("binarized", &mask.to_gray())?;
        save("skeleton", &skel.to_gray())?;
        let mut ink = Ink::new();
        ink.strokes = strokes.iter().map(|s| Stroke::new(s.clone())).collect();
        let cut = cell.cut();
        ink.transform(&crate::geom::Affine::translate(
            Point::new(0.0, 0.0) - cut.min,
        ));
        ink.page = Some(Page {
            width: cut.width(),
            height: cut.height(),
        });
        let ropts = crate::render::RenderOptions {
            pen_width: 0.15,
            dpi: 300.0,
            margin: 0.0,
        };
        crate::render::save(&ink, &dir.join(format!("{stem}-traced.png")), &ropts)?;
    }
    Ok(CellInk::Strokes(strokes))
}

/// Read one page image into an `Ink` (sheet millimetres) and warnings for what was skipped.
pub fn read_page(img: &Gray, file: &Path, opts: &ScanOptions) -> Result<(Ink, Vec<String>)> {
    let loc = locate(img, file)?;
    let default_form;
    let sheet: &SheetLayout = match &opts.form {
        Some(form) if form.paper != loc.id.paper => {
            return Err(Error::parse(
                file,
                0,
                format!(
                    "wrong sheet id: the page is on {:?} paper, the form given is for {:?}",
                    loc.id.paper, form.paper
                ),
            ));
        }
        Some(form)
            if form
                .pages
                .first()
                .is_some_and(|p| p.version != loc.id.version) =>
        {
            return Err(Error::parse(
                file,
                0,
                format!(
                    "wrong sheet id: the page has layout version {}, the form given is of version {}",
                    loc.id.version,
                    form.pages.first().map_or(0, |p| p.version)
                ),
            ));
        }
        Some(form) => form,
        None => {
            default_form = SheetLayout::of_version(loc.id.paper, loc.id.version)
                .unwrap_or_else(|| SheetLayout::new(loc.id.paper));
            &default_form
        }
    };
    let page: &PageLayout = sheet.page(loc.id.page).ok_or_else(|| {
        Error::parse(
            file,
            0,
            format!(
                "wrong sheet id: page {} does not exist in layout {} ({} pages)",
                loc.id.page,
                loc.id.version,
                sheet.pages.len()
            ),
        )
    })?;
    read_located(img, file, &loc, page, opts)
}

/// Read the cells of a located page.
pub fn read_located(
    img: &Gray,
    file: &Path,
    loc: &Located,
    page: &PageLayout,
    opts: &ScanOptions,
) -> Result<(Ink, Vec<String>)> {
    let it = Integral::new(img);
    let (w, h) = page.size();
    let name = file.display().to_string();
    if let Some(dir) = &opts.debug {
        save_page_debug(img, &it, loc, page, opts, dir)?;
    }
    let mut ink = Ink::new();
    ink.source = Some(format!("scan {name}, sheet page {}", page.number));
    ink.writer = opts.writer.clone();
    ink.page = Some(Page {
        width: w,
        height: h,
    });
    let mut text = String::new();
    let mut warnings = Vec::new();
    let mut count: std::collections::HashMap<String, usize> = Default::default();
    // The boxes come before the lines on a page: measured once, at the first line.
    let mut page_widths: Option<LetterWidths> = None;
    for (ci, cell) in page.cells.iter().enumerate() {
        let index = text.chars().count();
        text.push_str(&cell.text);
        text.push('\n');
        let n = count.entry(cell.text.clone()).or_insert(0);
        *n += 1;
        let debug = opts
            .debug
            .as_deref()
            .map(|d| (d, format!("page{}-cell{ci:03}", page.number)));
        let strokes = match read_cell(img, &it, &loc.to_image, cell, opts, debug)? {
            CellInk::Skipped(why) => {
                let what = match cell.kind {
                    CellKind::Char => format!("box '{}' (#{n})", cell.text),
                    _ => format!("line \"{}\"", cell.text),
                };
                warnings.push(format!(
                    "{name}: page {}: {what} {why}; skipped",
                    page.number
                ));
                continue;
            }
            CellInk::Strokes(s) => s,
        };
        match cell.kind {
            CellKind::Char => add_box(&mut ink, &cell.text, index, strokes),
            CellKind::Words | CellKind::Paragraph => {
                let widths = match &opts.letter_widths {
                    Some(w) => w,
                    None => page_widths
                        .get_or_insert_with(|| LetterWidths::measure(std::slice::from_ref(&ink))),
                };
                let at = format!("{name}: page {}: line \"{}\"", page.number, cell.text);
                match crate::align::scan::align_line(&cell.text, strokes, widths) {
                    Ok(a) => {
                        warnings
                            .extend(unread_letters(&cell.text, &a).map(|w| format!("{at}: {w}")));
                        add_line(&mut ink, &cell.text, index, a);
                    }
                    Err(why) => {
                        let picture = opts.debug.as_deref().map_or_else(String::new, |d| {
                            format!(
                                " (what was traced: {})",
                                d.join(format!("page{}-cell{ci:03}-traced.png", page.number))
                                    .display()
                            )
                        });
                        warnings.push(format!("{at}: {why}; skipped{picture}"));
                    }
                }
            }
        }
    }
    ink.text = Some(text);
    ink.check()
        .map_err(|m| Error::Invalid(format!("{name}: internal error building ink: {m}")))?;
    Ok((ink, warnings))
}

/// Save the binarized page, and the cut of every box and line outlined in grey on it, to
/// the debug directory.
fn save_page_debug(
    img: &Gray,
    it: &Integral,
    loc: &Located,
    page: &PageLayout,
    opts: &ScanOptions,
    dir: &Path,
) -> Result<()> {
    let (w, h) = page.size();
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let whole = crate::geom::Rect {
        min: Point::new(0.0, 0.0),
        max: Point::new(w, h),
    };
    let o = ScanOptions {
        px_per_mm: 4.0,
        ..opts.clone()
    };
    let r = binarize_region(img, it, &loc.to_image, whole, &o);
    let mut g = r.mask.to_gray();
    let p = dir.join(format!("page{}-binarized.png", page.number));
    crate::error::write_file(&p, g.to_png()?)?;
    for cell in &page.cells {
        let c = cell.cut();
        let (x0, y0) = ((c.min.x * 4.0) as usize, (c.min.y * 4.0) as usize);
        let (x1, y1) = ((c.max.x * 4.0) as usize, (c.max.y * 4.0) as usize);
        let (x1, y1) = (x1.min(g.width - 1), y1.min(g.height - 1));
        for x in x0..=x1 {
            g.data[y0 * g.width + x] = 128;
            g.data[y1 * g.width + x] = 128;
        }
        for y in y0..=y1 {
            g.data[y * g.width + x0] = 128;
            g.data[y * g.width + x1] = 128;
        }
    }
    let p = dir.join(format!("page{}-boxes.png", page.number));
    crate::error::write_file(&p, g.to_png()?)
}

/// Add the strokes of a letter box to `ink` as one character segment at `index`.
fn add_box(ink: &mut Ink, text: &str, index: usize, strokes: Vec<Vec<Point>>) {
    let first = ink.strokes.len();
    let ranges = strokes
        .iter()
        .enumerate()
        .map(|(k, s)| Range::whole_stroke(first + k, s.len()))
        .collect();
    ink.strokes.extend(strokes.into_iter().map(Stroke::new));
    ink.segments.push(Segment {
        kind: SegmentKind::Char,
        text: text.to_string(),
        index,
        ranges,
        word: None,
    });
}

/// The warning for letters of a line's `text` the alignment gave no ink, if any.
fn unread_letters(text: &str, a: &AlignedLine) -> Option<String> {
    let inked: std::collections::HashSet<usize> = a
        .segments
        .iter()
        .filter(|s| s.kind == SegmentKind::Char)
        .map(|s| s.index)
        .collect();
    let missing: Vec<String> = text
        .chars()
        .enumerate()
        .filter(|(i, c)| !c.is_whitespace() && !inked.contains(i))
        .map(|(_, c)| format!("'{c}'"))
        .collect();
    (!missing.is_empty()).then(|| {
        format!(
            "no ink found for {} (the neighbouring letters took it)",
            missing.join(", ")
        )
    })
}

/// Add an aligned line to `ink` (its text starting at `index`): the line span, its words,
/// its segments, and its strokes after those already there.
fn add_line(ink: &mut Ink, text: &str, index: usize, a: AlignedLine) {
    let first = ink.strokes.len();
    let line_no = ink.lines.len();
    let word0 = ink.words.len();
    let shift = |r: &Range| {
        Range::new(
            PointRef::new(r.from.stroke + first, r.from.point),
            PointRef::new(r.to.stroke + first, r.to.point),
        )
    };
    let whole = |ks: &[usize], strokes: &[Vec<Point>]| -> Vec<Range> {
        ks.iter()
            .map(|&k| Range::whole_stroke(first + k, strokes[k].len()))
            .collect()
    };
    ink.lines.push(Span {
        text: text.to_string(),
        index,
        ranges: whole(&(0..a.strokes.len()).collect::<Vec<_>>(), &a.strokes),
        line: None,
    });
    for wd in &a.words {
        ink.words.push(Span {
            text: wd.text.clone(),
            index: index + wd.index,
            ranges: whole(&wd.strokes, &a.strokes),
            line: Some(line_no),
        });
    }
    for s in &a.segments {
        ink.segments.push(Segment {
            kind: s.kind,
            text: s.text.clone(),
            index: index + s.index,
            ranges: s.ranges.iter().map(shift).collect(),
            word: Some(word0 + s.word),
        });
    }
    ink.strokes.extend(a.strokes.into_iter().map(Stroke::new));
}
