//! Synthetic scans: a sheet page, optionally filled in with ink, rendered as a scanner or a
//! phone camera would see it (rotation, perspective, blur, uneven lighting, paper tint,
//! noise). Tests and benchmarks feed these to [`autopen::scan::read`] and compare what comes back
//! with the ink that went in.

use autopen::geom::Point;
use autopen::ink::Ink;
use autopen::scan::homography::Homography;
use autopen::scan::layout::{Cell, PageLayout};
use autopen::scan::raster::Gray;
use autopen::scan::sheet::{Shape, page_shapes};
use autopen::{Error, Result};
use rand::Rng;
use rand_distr::{Distribution, Normal};
use tiny_skia::{LineCap, Paint, PathBuilder, Pixmap, Rect as SkRect, Stroke, Transform};

/// How the simulated scan is degraded.
#[derive(Clone, Debug, PartialEq)]
pub struct ScanSim {
    /// Resolution of the flat page, dots per inch.
    pub dpi: f64,
    /// Pen width of the ink, mm.
    pub pen_width: f64,
    /// Rotation of the page in the image, degrees.
    pub rotation: f64,
    /// Perspective: how far (as a fraction of the page size) the corners move apart.
    pub perspective: f64,
    /// Gaussian blur, standard deviation in pixels.
    pub blur: f64,
    /// Additive Gaussian noise, grey levels.
    pub noise: f64,
    /// Lighting fall-off across the page, 0 (even) – 1 (black at the far corner).
    pub lighting: f64,
    /// Paper brightness, 0–1 (tint or grey paper).
    pub paper: f64,
    /// Brightness of the ink, 0 black – 1 white.
    pub ink: f64,
    /// A shadow across the top-right corner (a hand or the phone over the page): how much
    /// light it takes, 0 (none) – 1 (black).
    pub shadow: f64,
    /// Longest side of the delivered image, pixels (a small photo); `None`: the flat
    /// page's resolution.
    pub max_side: Option<usize>,
    /// JPEG quality the image is saved at (1–100); `None`: lossless.
    pub jpeg: Option<u8>,
}

impl Default for ScanSim {
    /// A phone-photo-like scan: 300 dpi, 0.5 mm pen, 2.5° rotation, mild perspective,
    /// blur, noise, a lighting gradient and tinted paper.
    fn default() -> Self {
        ScanSim {
            dpi: 300.0,
            pen_width: 0.5,
            rotation: 2.5,
            perspective: 0.012,
            blur: 1.0,
            noise: 6.0,
            lighting: 0.35,
            paper: 0.93,
            ink: 0.12,
            shadow: 0.0,
            max_side: None,
            jpeg: None,
        }
    }
}

impl ScanSim {
    /// A flatbed scan: 300 dpi, square to the glass, sharp, even light, white paper.
    pub fn flatbed() -> Self {
        ScanSim {
            rotation: 0.4,
            perspective: 0.0,
            blur: 0.6,
            noise: 3.0,
            lighting: 0.05,
            paper: 0.97,
            ..ScanSim::default()
        }
    }

    /// A phone photo (12 MP): the page tilted about 12°, in perspective, uneven light,
    /// soft focus, saved as JPEG at quality 80.
    pub fn phone() -> Self {
        ScanSim {
            dpi: 360.0,
            rotation: 12.0,
            perspective: 0.03,
            blur: 1.6,
            noise: 7.0,
            lighting: 0.5,
            paper: 0.9,
            jpeg: Some(80),
            ..ScanSim::default()
        }
    }

    /// A poor photo: tilted 25°, a shadow across a corner, 1500 pixels on its long side,
    /// JPEG at quality 60.
    pub fn poor_photo() -> Self {
        ScanSim {
            rotation: 25.0,
            perspective: 0.04,
            blur: 1.2,
            noise: 6.0,
            lighting: 0.45,
            paper: 0.88,
            shadow: 0.45,
            max_side: Some(1500),
            jpeg: Some(60),
            ..ScanSim::default()
        }
    }
}

fn grey_paint(g: f64) -> Paint<'static> {
    let v = (g.clamp(0.0, 1.0) * 255.0).round() as u8;
    let mut p = Paint::default();
    p.set_color_rgba8(v, v, v, 255);
    p.anti_alias = true;
    p
}

/// Render the page flat (no degradation) at `dpi` with the ink drawn in black.
pub fn render_flat(page: &PageLayout, ink: Option<&Ink>, dpi: f64, pen_width: f64) -> Result<Gray> {
    let (w_mm, h_mm) = page.size();
    let k = dpi / 25.4;
    let (w, h) = ((w_mm * k).round() as u32, (h_mm * k).round() as u32);
    let mut pm =
        Pixmap::new(w, h).ok_or_else(|| Error::Invalid(format!("cannot make a {w}×{h} image")))?;
    pm.fill(tiny_skia::Color::WHITE);
    let t = Transform::from_scale(k as f32, k as f32);
    for sh in page_shapes(page) {
        match sh {
            Shape::Fill(r) => {
                if let Some(rect) = SkRect::from_ltrb(
                    r.min.x as f32,
                    r.min.y as f32,
                    r.max.x as f32,
                    r.max.y as f32,
                ) {
                    pm.fill_rect(rect, &grey_paint(0.0), t, None);
                }
            }
            Shape::Outline { rect, grey, width } => {
                if let Some(r) = SkRect::from_ltrb(
                    rect.min.x as f32,
                    rect.min.y as f32,
                    rect.max.x as f32,
                    rect.max.y as f32,
                ) {
                    let path = PathBuilder::from_rect(r);
                    let st = Stroke {
                        width: width as f32,
                        ..Stroke::default()
                    };
                    pm.stroke_path(&path, &grey_paint(grey), &st, t, None);
                }
            }
            Shape::Line {
                from,
                to,
                grey,
                width,
                dash,
            } => {
                let mut pb = PathBuilder::new();
                pb.move_to(from.x as f32, from.y as f32);
                pb.line_to(to.x as f32, to.y as f32);
                if let Some(path) = pb.finish() {
                    let st = Stroke {
                        width: width as f32,
                        dash: dash.and_then(|d| {
                            tiny_skia::StrokeDash::new(vec![d as f32, d as f32], 0.0)
                        }),
                        ..Stroke::default()
                    };
                    pm.stroke_path(&path, &grey_paint(grey), &st, t, None);
                }
            }
            Shape::Text {
                at,
                size,
                text,
                grey,
            } => {
                // No font renderer here: a bar where the text would be, as dark as text.
                let len = text.chars().count() as f64 * 0.5 * size;
                if let Some(r) = SkRect::from_ltrb(
                    at.x as f32,
                    (at.y - 0.7 * size) as f32,
                    (at.x + len) as f32,
                    at.y as f32,
                ) {
                    pm.fill_rect(r, &grey_paint(grey), t, None);
                }
            }
        }
    }
    if let Some(ink) = ink {
        let st = Stroke {
            width: pen_width as f32,
            line_cap: LineCap::Round,
            line_join: tiny_skia::LineJoin::Round,
            ..Stroke::default()
        };
        let paint = grey_paint(0.0);
        for s in &ink.strokes {
            let Some(first) = s.points.first() else {
                continue;
            };
            let mut pb = PathBuilder::new();
            pb.move_to(first.x as f32, first.y as f32);
            if s.points.len() == 1 {
                pb.line_to(first.x as f32 + 0.01, first.y as f32);
            }
            for p in &s.points[1..] {
                pb.line_to(p.x as f32, p.y as f32);
            }
            if let Some(path) = pb.finish() {
                pm.stroke_path(&path, &paint, &st, t, None);
            }
        }
    }
    let data = pm.pixels().iter().map(|p| p.red()).collect();
    Ok(Gray {
        width: w as usize,
        height: h as usize,
        data,
    })
}

/// The map from flat-page pixels to the degraded image's pixels.
pub fn distortion(width: usize, height: usize, sim: &ScanSim) -> Option<Homography> {
    let (w, h) = (width as f64, height as f64);
    let c = Point::new(w / 2.0, h / 2.0);
    let corners = [
        Point::new(0.0, 0.0),
        Point::new(w, 0.0),
        Point::new(w, h),
        Point::new(0.0, h),
    ];
    let a = sim.rotation.to_radians();
    let d = sim.perspective;
    // Top edge narrower than the bottom one (camera tilted towards the top), and shrink a
    // little so the rotated page stays in the frame.
    let push = [
        Point::new(d * w, d * h),
        Point::new(-d * w, d * h),
        Point::new(0.0, 0.0),
        Point::new(0.0, 0.0),
    ];
    // Small enough that the turned page stays in the frame.
    let (sa, ca) = (a.sin().abs(), a.cos().abs());
    let (turned_w, turned_h) = (w * ca + h * sa, w * sa + h * ca);
    let s = if 0.94 * turned_w <= w && 0.94 * turned_h <= h {
        0.94
    } else {
        0.98 * (w / turned_w).min(h / turned_h)
    };
    let to: Vec<Point> = corners
        .iter()
        .zip(push)
        .map(|(&p, q)| c + ((p - c) * s + q).rotate(a))
        .collect();
    Homography::from_points(&corners, &[to[0], to[1], to[2], to[3]])
}

/// Blur in place with a separable Gaussian.
fn gaussian_blur(img: &mut [f32], w: usize, h: usize, sigma: f64) {
    if sigma <= 0.0 {
        return;
    }
    let r = (3.0 * sigma).ceil() as isize;
    let kernel: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
        .collect();
    let sum: f32 = kernel.iter().sum();
    let kernel: Vec<f32> = kernel.iter().map(|v| v / sum).collect();
    let mut tmp = vec![0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut acc = 0.0;
            for (k, kv) in kernel.iter().enumerate() {
                let xx = (x as isize + k as isize - r).clamp(0, w as isize - 1) as usize;
                acc += kv * img[y * w + xx];
            }
            tmp[y * w + x] = acc;
        }
    }
    for y in 0..h {
        for x in 0..w {
            let mut acc = 0.0;
            for (k, kv) in kernel.iter().enumerate() {
                let yy = (y as isize + k as isize - r).clamp(0, h as isize - 1) as usize;
                acc += kv * tmp[yy * w + x];
            }
            img[y * w + x] = acc;
        }
    }
}

/// Degrade a flat page as `sim` says; the image has the flat page's size.
pub fn degrade(flat: &Gray, sim: &ScanSim, rng: &mut impl Rng) -> Result<Gray> {
    let (w, h) = (flat.width, flat.height);
    let inv = distortion(w, h, sim)
        .and_then(|m| m.inverse())
        .ok_or_else(|| Error::Invalid("degenerate scan distortion".into()))?;
    let mut img = vec![0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            let q = inv.apply(Point::new(x as f64 + 0.5, y as f64 + 0.5));
            let inside = q.x >= 0.0 && q.y >= 0.0 && q.x < w as f64 && q.y < h as f64;
            let v = if inside {
                flat.sample(q.x, q.y) / 255.0
            } else {
                0.35
            };
            // Paper tint and ink level: map white to `paper`, black to `ink`.
            img[y * w + x] = (sim.ink + (sim.paper - sim.ink) * v) as f32;
        }
    }
    gaussian_blur(&mut img, w, h, sim.blur);
    let noise = Normal::new(0.0, sim.noise.max(0.0)).map_err(|e| Error::Invalid(e.to_string()))?;
    let diag = ((w * w + h * h) as f64).sqrt();
    let data = img
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let (x, y) = ((i % w) as f64, (i / w) as f64);
            // Light falls off from the top-left corner, with a soft vignette.
            let d = ((x * x + y * y).sqrt() / diag).min(1.0);
            let mut light = 1.0 - sim.lighting * (0.7 * d + 0.3 * d * d);
            // The shadow: beyond a line cutting off the top-right corner, with a soft edge.
            if sim.shadow > 0.0 {
                let across = (x / w as f64) - (y / h as f64) - 0.35;
                let edge = (across / 0.04).clamp(-1.0, 1.0) * 0.5 + 0.5;
                light *= 1.0 - sim.shadow * edge;
            }
            (v as f64 * light * 255.0 + noise.sample(rng))
                .round()
                .clamp(0.0, 255.0) as u8
        })
        .collect();
    Ok(Gray {
        width: w,
        height: h,
        data,
    })
}

/// Render and degrade in one call, then deliver the image as `sim` says (shrunk to its
/// size, saved as JPEG and read back).
pub fn scan_page(
    page: &PageLayout,
    ink: Option<&Ink>,
    sim: &ScanSim,
    rng: &mut impl Rng,
) -> Result<Gray> {
    let flat = render_flat(page, ink, sim.dpi, sim.pen_width)?;
    let mut img = degrade(&flat, sim, rng)?;
    if let Some(side) = sim.max_side {
        img = img.shrink_to(side);
    }
    if let Some(q) = sim.jpeg {
        img = Gray::decode(&img.to_jpeg(q)?).map_err(Error::Invalid)?;
    }
    Ok(img)
}

/// Place an isolated character's pen-down pieces (tablet units, y down) in a box the way a
/// writer fills it: scaled by `scale` (shrunk further when it would not fit), centred,
/// standing on the printed baseline, descenders (g j p q y) below it.
pub fn place_in_box(pieces: &[&[Point]], ch: char, cell: &Cell, scale: f64) -> Vec<Vec<Point>> {
    let b = autopen::geom::polyline::bounds(pieces.iter().flat_map(|p| p.iter()));
    let r = cell.rect;
    let below = if "gjpqy".contains(ch) { 0.35 } else { 0.0 };
    // Above the baseline the letter has the room up to the top of the box, less 0.5 mm.
    let above_room = cell.baseline - r.min.y - 0.5;
    let fit = ((r.width() - 2.0) / (b.width() * scale).max(1e-9))
        .min((r.height() - 2.5) / (b.height() * scale).max(1e-9))
        .min(above_room / ((1.0 - below) * b.height() * scale).max(1e-9))
        .min(1.0);
    let s = scale * fit;
    let drop = below * b.height() * s;
    let bottom = (cell.baseline + drop).min(r.max.y - 1.0);
    let cx = r.center().x;
    pieces
        .iter()
        .map(|piece| {
            piece
                .iter()
                .map(|p| Point::new(cx + (p.x - b.center().x) * s, bottom - (b.max.y - p.y) * s))
                .collect()
        })
        .collect()
}

/// Fill the character boxes of a page with tablet handwriting, as the writer would have:
/// the n-th box of a character gets the n-th isolated sample of it from `inks` (their
/// `Char` segments of one character outside words), placed by [`place_in_box`].
/// Returns the filled page as an `Ink` in sheet mm with one `Char` segment per filled box
/// (index = the box's position in the page). Boxes without a sample stay empty.
///
/// This is the hook for the scan-versus-tablet comparison ([`crate::roundtrip`]): fill
/// pages from a writer's tablet samples, [`scan_page`] them, read them back with
/// [`autopen::scan::read::read_page`], and train once from each.
pub fn fill_page(page: &PageLayout, inks: &[Ink], scale: f64) -> Ink {
    use autopen::ink::{Range, Segment, SegmentKind, Stroke};
    let mut pool: std::collections::HashMap<&str, Vec<Vec<&[Point]>>> = Default::default();
    for ink in inks {
        for s in ink
            .segments
            .iter()
            .filter(|s| s.kind == SegmentKind::Char && s.word.is_none())
        {
            let pieces: Vec<&[Point]> = ink
                .pieces(&s.ranges)
                .into_iter()
                .filter(|p| !p.is_empty())
                .collect();
            if s.text.chars().count() == 1 && !pieces.is_empty() {
                pool.entry(s.text.as_str()).or_default().push(pieces);
            }
        }
    }
    let mut used: std::collections::HashMap<&str, usize> = Default::default();
    let mut out = Ink::new();
    let (w, h) = page.size();
    out.page = Some(autopen::ink::Page {
        width: w,
        height: h,
    });
    for (index, cell) in page.cells.iter().enumerate() {
        if cell.kind != autopen::scan::layout::CellKind::Char {
            continue;
        }
        let n = used.entry(cell.text.as_str()).or_insert(0);
        let sample = pool.get(cell.text.as_str()).and_then(|v| v.get(*n));
        *n += 1;
        let (Some(sample), Some(ch)) = (sample, cell.text.chars().next()) else {
            continue;
        };
        let first = out.strokes.len();
        for piece in place_in_box(sample, ch, cell, scale) {
            out.strokes.push(Stroke::new(piece));
        }
        out.segments.push(Segment {
            kind: SegmentKind::Char,
            text: cell.text.clone(),
            index,
            ranges: (first..out.strokes.len())
                .map(|k| Range::whole_stroke(k, out.strokes[k].points.len()))
                .collect(),
            word: None,
        });
    }
    out
}
