//! The sample sheet filled on a tablet: a page of `autopen sheet` opened in a notes app,
//! written on with a pen and exported as SVG (the sheet's artwork plus the strokes, often
//! in a layer of their own, the page possibly scaled to the app's page size) or as InkML
//! (strokes only, in page coordinates; the page is named with `--sheet`).
//!
//! No image processing: the page is found from the artwork's registration marks (the four
//! filled squares, fitted by a similarity so that A4 and Letter are told apart) and its id
//! code, every drawn element that is the sheet's own artwork (filled marks and id cells,
//! box outlines and guides, which match the known layout) is set aside, and each remaining
//! stroke is placed by the layout: a stroke inside a character box is that character's
//! sample, a stroke on a writing line goes to that line with the line's printed text as its
//! transcript (for the alignment to split into letters). Stroke order, direction and
//! timing are the file's.

use super::layout::{
    CellKind, ID_BITS, LABEL_ROOM, MARK_SIZE, PageLayout, Paper, SheetId, SheetLayout,
    id_cell_centre, mark_centres,
};
use super::sheet::{Shape as Art, page_shapes};
use crate::error::{Error, Result, Setting};
use crate::geom::polyline::point_segment_distance;
use crate::geom::{Affine, Point, Rect};
use crate::ink::svg_in::{self, Drawing, Shape, ShapeKind};
use crate::ink::{Ink, Page, Range, Segment, SegmentKind, Span, Stroke};
use std::path::Path;

/// Curve flattening tolerance for a notes app's strokes, mm.
pub const TOLERANCE_MM: f64 = crate::ink::read::SVG_TOLERANCE_MM;

/// How far (mm, on the sheet) a drawn element may stray from a printed line or outline
/// and still be that artwork rather than ink.
const ART_SLACK_MM: f64 = 0.4;

/// The most a fitted mark may miss its place on the sheet, mm.
const MARK_FIT_MM: f64 = 1.5;

/// Strokes placed on the sample sheet: an SVG export of a filled sheet is recognised by
/// its marks and read by the sheet's layout (any other SVG is read as written), and InkML
/// strokes are placed on `page` when one is given (`--sheet`).
#[derive(Clone, Copy, Debug, Default)]
pub struct OnSheet {
    /// The sheet page InkML files were written on, if any.
    pub page: Option<SheetPage>,
}

impl crate::ink::read::Placement for OnSheet {
    fn svg(&self, path: &Path) -> Result<(Ink, Vec<String>)> {
        read_svg(path)
    }

    fn inkml(&self, ink: Ink, path: &Path) -> Result<(Ink, Vec<String>)> {
        match self.page {
            Some(spec) => place_ink(ink, spec, path),
            None => Ok((ink, Vec::new())),
        }
    }
}

/// Read ink files and folders as `autopen train` and `import` do: like
/// [`crate::ink::read::read_paths`], with tablet-filled sample sheets placed by the sheet
/// ([`OnSheet`]).
pub fn read_paths(
    paths: &[std::path::PathBuf],
    opts: &crate::ink::read::ReadOptions,
    page: Option<SheetPage>,
) -> Result<crate::ink::read::Loaded> {
    crate::ink::read::read_paths_placed(paths, opts, &OnSheet { page })
}

/// Which page of which sheet a file of strokes only was written on (`--sheet a4:1`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SheetPage {
    /// The paper the sheet was made for.
    pub paper: Paper,
    /// The page, 1-based.
    pub page: u8,
}

impl std::str::FromStr for SheetPage {
    type Err = String;

    /// `PAGE` (A4) or `PAPER:PAGE` with PAPER `a4` or `letter`.
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let (paper, page) = s.split_once(':').unwrap_or(("a4", s));
        let paper = match paper.to_ascii_lowercase().as_str() {
            "a4" => Paper::A4,
            "letter" => Paper::Letter,
            p => return Err(format!("unknown paper \"{p}\" (expected a4 or letter)")),
        };
        let page: u8 = page
            .trim()
            .parse()
            .ok()
            .filter(|&n| n > 0)
            .ok_or_else(|| format!("\"{s}\": expected PAGE or PAPER:PAGE, e.g. a4:1"))?;
        Ok(SheetPage { paper, page })
    }
}

/// The default form's page `spec`, or an error naming the pages there are.
pub fn layout_page(spec: SheetPage) -> Result<PageLayout> {
    let sheet = SheetLayout::new(spec.paper);
    sheet
        .page(spec.page)
        .cloned()
        .ok_or_else(|| Error::Setting {
            what: Setting::Sheet,
            message: format!(
                "sheet page {}: the {:?} sheet has pages 1 to {}",
                spec.page,
                spec.paper,
                sheet.pages.len()
            ),
        })
}

/// Read an SVG file: a filled sample sheet is placed by its layout; any other drawing is
/// read as plain strokes (see [`crate::ink::svg_in`]). Warnings name strokes left out.
pub fn read_svg(path: &Path) -> Result<(Ink, Vec<String>)> {
    read_svg_on(path, None)
}

/// [`read_svg`] for a sheet printed from a custom form (`SheetLayout::custom`: the same
/// geometry and page ids, other texts); `None` is the default form.
pub fn read_svg_on(path: &Path, form: Option<&SheetLayout>) -> Result<(Ink, Vec<String>)> {
    let text = crate::error::read_text(path)?;
    let drawing = svg_in::drawing(&text, path, TOLERANCE_MM)?;
    let Some((page, to_sheet)) = find_sheet(&drawing, form) else {
        return Ok((svg_in::from_str(&text, path, TOLERANCE_MM)?, Vec::new()));
    };
    let strokes = writer_strokes(&drawing, &page, &to_sheet);
    if strokes.is_empty() {
        return Err(Error::parse(
            path,
            1,
            format!(
                "a sample sheet (page {}) with nothing written on it: every element is the sheet's own artwork",
                page.number
            ),
        ));
    }
    Ok(place(strokes, &page, &path.display().to_string()))
}

/// Place the strokes of an ink read from a file of strokes only (InkML) on sheet page
/// `spec`: its coordinates are taken as the page's millimetres.
pub fn place_ink(ink: Ink, spec: SheetPage, file: &Path) -> Result<(Ink, Vec<String>)> {
    place_ink_on(ink, &layout_page(spec)?, file)
}

/// [`place_ink`] on a given page (of a custom form, say).
pub fn place_ink_on(ink: Ink, page: &PageLayout, file: &Path) -> Result<(Ink, Vec<String>)> {
    let (w, h) = page.size();
    let b = ink.bounds();
    let slack = 10.0;
    if ink.strokes.is_empty()
        || b.min.x < -slack
        || b.min.y < -slack
        || b.max.x > w + slack
        || b.max.y > h + slack
    {
        return Err(Error::Setting {
            what: Setting::Sheet,
            message: format!(
                "{}: the strokes ({:.0}..{:.0} x {:.0}..{:.0} mm) do not lie on page {} of the {:?} sheet ({w:.0} x {h:.0} mm)",
                file.display(),
                b.min.x,
                b.max.x,
                b.min.y,
                b.max.y,
                page.number,
                page.paper
            ),
        });
    }
    let (mut placed, warnings) = place(ink.strokes, page, &file.display().to_string());
    placed.writer = ink.writer;
    Ok((placed, warnings))
}

/// The sheet page a drawing shows and the map from its page mm to the sheet's, found from
/// the registration marks and the id code of its artwork; `None` when it is no sheet.
pub fn find_sheet(d: &Drawing, form: Option<&SheetLayout>) -> Option<(PageLayout, Affine)> {
    let squares = dark_squares(d);
    let largest = squares.iter().map(|s| s.1).fold(0.0, f64::max);
    let marks: Vec<Point> = squares
        .iter()
        .filter(|s| s.1 > 0.8 * largest)
        .map(|s| s.0)
        .collect();
    let corners = corners(&marks)?;
    let (paper, to_sheet) = [Paper::A4, Paper::Letter]
        .into_iter()
        .filter_map(|paper| {
            let (m, err) = fit_similarity(&corners, &mark_centres(paper))?;
            (err < MARK_FIT_MM).then_some((paper, m, err))
        })
        .min_by(|a, b| a.2.total_cmp(&b.2))
        .map(|(p, m, _)| (p, m))?;
    // Marks are MARK_SIZE; a shape much smaller than a mark is an id cell candidate.
    let scale = to_sheet.apply_vector(Point::new(1.0, 0.0)).norm();
    if (largest * scale - MARK_SIZE).abs() > 0.25 * MARK_SIZE {
        return None;
    }
    let cells: Vec<Point> = squares.iter().map(|s| to_sheet.apply(s.0)).collect();
    let mut bits = [false; ID_BITS];
    for (i, b) in bits.iter_mut().enumerate() {
        *b = cells.iter().any(|c| (*c - id_cell_centre(i)).norm() < 1.0);
    }
    let id = SheetId::from_bits(&bits)?;
    let page = match form {
        Some(f) => f.page(id.page)?.clone(),
        None => SheetLayout::of_version(paper, id.version)?
            .page(id.page)?
            .clone(),
    };
    (id.paper == paper).then_some((page, to_sheet))
}

/// Centre and side of every filled, dark, square closed shape (square in area, so that a
/// rotated page's marks count: their bounding boxes are square too, but larger).
fn dark_squares(d: &Drawing) -> Vec<(Point, f64)> {
    d.shapes
        .iter()
        .filter(|s| s.filled && !is_white(s.fill.as_deref().unwrap_or("")) && closed(s))
        .filter_map(|s| {
            let b = bounds(s);
            let (w, h) = (b.width(), b.height());
            let area: f64 = s.subpaths.iter().map(|p| shoelace(p)).sum::<f64>().abs();
            let side = area.sqrt();
            // A square fills its box (1) unrotated and half of it at 45°.
            let fill = area / (w * h).max(1e-12);
            (w > 0.0 && (w / h - 1.0).abs() < 0.2 && fill > 0.45)
                .then(|| ((b.min + b.max) * 0.5, side))
        })
        .collect()
}

/// Signed area of a closed polygon.
fn shoelace(p: &[Point]) -> f64 {
    p.windows(2)
        .map(|w| w[0].x * w[1].y - w[1].x * w[0].y)
        .sum::<f64>()
        / 2.0
}

fn is_white(fill: &str) -> bool {
    matches!(
        fill.trim().to_ascii_lowercase().as_str(),
        "white" | "#fff" | "#ffffff" | "rgb(255,255,255)" | "rgb(255, 255, 255)"
    )
}

/// A rectangle, or a shape whose every subpath returns to its start (`Z`).
fn closed(s: &Shape) -> bool {
    s.kind == ShapeKind::Rect || closed_area(s)
}

fn bounds(s: &Shape) -> Rect {
    crate::geom::polyline::bounds(s.subpaths.iter().flatten())
}

/// The points nearest the top-left, top-right, bottom-right and bottom-left corners.
fn corners(marks: &[Point]) -> Option<[Point; 4]> {
    if marks.len() < 4 {
        return None;
    }
    let pick =
        |f: &dyn Fn(Point) -> f64| marks.iter().copied().min_by(|a, b| f(*a).total_cmp(&f(*b)));
    Some([
        pick(&|p| p.x + p.y)?,
        pick(&|p| p.y - p.x)?,
        pick(&|p| -p.x - p.y)?,
        pick(&|p| p.x - p.y)?,
    ])
}

/// The rotation, uniform scale and shift taking `from` nearest to `to` (least squares),
/// and the largest miss, in `to`'s units.
fn fit_similarity(from: &[Point; 4], to: &[Point; 4]) -> Option<(Affine, f64)> {
    let mean = |ps: &[Point; 4]| ps.iter().fold(Point::ZERO, |s, &p| s + p) * 0.25;
    let (mf, mt) = (mean(from), mean(to));
    let (mut re, mut im, mut den) = (0.0, 0.0, 0.0);
    for (f, t) in from.iter().zip(to) {
        let (u, v) = (*f - mf, *t - mt);
        // (v) * conj(u), as complex numbers.
        re += v.x * u.x + v.y * u.y;
        im += v.y * u.x - v.x * u.y;
        den += u.x * u.x + u.y * u.y;
    }
    if den <= 1e-12 {
        return None;
    }
    let (a, b) = (re / den, im / den);
    let lin = Affine {
        a,
        b: -b,
        c: b,
        d: a,
        tx: 0.0,
        ty: 0.0,
    };
    let shift = mt - lin.apply(mf);
    let m = Affine {
        tx: shift.x,
        ty: shift.y,
        ..lin
    };
    let err = from
        .iter()
        .zip(to)
        .map(|(f, t)| (m.apply(*f) - *t).norm())
        .fold(0.0, f64::max);
    Some((m, err))
}

/// The strokes the writer drew, in sheet mm and document order: stroked lines that are
/// not the sheet's own outlines and guides (filled shapes are marks, id cells, glyphs).
fn writer_strokes(d: &Drawing, page: &PageLayout, to_sheet: &Affine) -> Vec<Stroke> {
    let art = art_segments(page);
    d.shapes
        .iter()
        .filter(|s| s.stroked && !(s.filled && s.kind != ShapeKind::Line && closed_area(s)))
        .flat_map(|s| s.subpaths.iter())
        .map(|sp| sp.iter().map(|&p| to_sheet.apply(p)).collect::<Vec<_>>())
        .filter(|pts| !is_artwork(pts, &art))
        .map(Stroke::new)
        .collect()
}

/// A filled shape whose subpaths all close: a painted area, not a pen line.
fn closed_area(s: &Shape) -> bool {
    s.subpaths
        .iter()
        .all(|p| p.len() > 2 && (p[0] - p[p.len() - 1]).norm() < 1e-6)
}

/// The straight pieces the sheet prints (box outlines, guides), in sheet mm.
fn art_segments(page: &PageLayout) -> Vec<(Point, Point)> {
    let mut out = Vec::new();
    for sh in page_shapes(page) {
        match sh {
            Art::Line { from, to, .. } => out.push((from, to)),
            Art::Outline { rect: r, .. } | Art::Fill(r) => {
                let c = [
                    r.min,
                    Point::new(r.max.x, r.min.y),
                    r.max,
                    Point::new(r.min.x, r.max.y),
                ];
                out.extend((0..4).map(|i| (c[i], c[(i + 1) % 4])));
            }
            Art::Text { .. } => {}
        }
    }
    out
}

/// True when a subpath is a printed line or outline: every point on the artwork and, so
/// that a pen stroke along a guide (a crossbar on the x-height line) stays ink, either as
/// long as the printed piece it starts on or a bare straight segment lying exactly on it
/// (a dash of a dashed guide).
fn is_artwork(pts: &[Point], art: &[(Point, Point)]) -> bool {
    let near = |p: Point, slack: f64| {
        art.iter()
            .any(|&(a, b)| point_segment_distance(p, a, b) < slack)
    };
    let (Some(&first), true) = (pts.first(), pts.iter().all(|&p| near(p, ART_SLACK_MM))) else {
        return false;
    };
    let exact_dash = pts.len() == 2 && pts.iter().all(|&p| near(p, 0.05));
    let start = art
        .iter()
        .min_by(|x, y| {
            point_segment_distance(first, x.0, x.1)
                .total_cmp(&point_segment_distance(first, y.0, y.1))
        })
        .map_or(0.0, |(a, b)| (*b - *a).norm());
    exact_dash || crate::geom::polyline::length(pts) >= 0.9 * start
}

/// Build the ink of a filled page: each stroke goes to the box holding most of it, or to
/// the writing line it lies on; strokes on neither are left out with a warning.
pub fn place(strokes: Vec<Stroke>, page: &PageLayout, name: &str) -> (Ink, Vec<String>) {
    let mut by_cell: Vec<Vec<Stroke>> = vec![Vec::new(); page.cells.len()];
    let mut warnings = Vec::new();
    for s in strokes {
        match cell_of(&s.points, page) {
            Some(c) => by_cell[c].push(s),
            None => {
                let b = crate::geom::polyline::bounds(&s.points);
                warnings.push(format!(
                    "{name}: page {}: a stroke at ({:.0}, {:.0}) mm is in no box or line; left out",
                    page.number, b.min.x, b.min.y
                ));
            }
        }
    }
    let (w, h) = page.size();
    let mut ink = Ink::new();
    ink.source = Some(format!(
        "{name}, sheet page {} filled on a tablet",
        page.number
    ));
    ink.page = Some(Page {
        width: w,
        height: h,
    });
    let mut text = String::new();
    for (cell, strokes) in page.cells.iter().zip(by_cell) {
        let index = text.chars().count();
        text.push_str(&cell.text);
        text.push('\n');
        if strokes.is_empty() {
            continue;
        }
        let first = ink.strokes.len();
        let ranges: Vec<Range> = strokes
            .iter()
            .enumerate()
            .map(|(k, s)| Range::whole_stroke(first + k, s.points.len()))
            .collect();
        ink.strokes.extend(strokes);
        if cell.kind == CellKind::Char {
            ink.segments.push(Segment {
                kind: SegmentKind::Char,
                text: cell.text.clone(),
                index,
                ranges,
                word: None,
            });
        } else {
            ink.lines.push(Span {
                text: cell.text.clone(),
                index,
                ranges,
                line: None,
            });
        }
    }
    ink.text = Some(text);
    (ink, warnings)
}

/// The cell a stroke belongs to: the box holding most of its points, else the writing
/// line whose band (from its label room above to the next cell below) holds its middle.
fn cell_of(pts: &[Point], page: &PageLayout) -> Option<usize> {
    let inside = |r: Rect| pts.iter().filter(|p| r.contains(**p, 0.0)).count();
    let best_box = page
        .cells
        .iter()
        .enumerate()
        .filter(|(_, c)| c.kind == CellKind::Char)
        .map(|(i, c)| (i, inside(c.cut())))
        .max_by_key(|&(_, n)| n)
        .filter(|&(_, n)| 2 * n >= pts.len() && n > 0);
    if let Some((i, _)) = best_box {
        return Some(i);
    }
    let b = crate::geom::polyline::bounds(pts);
    let mid = (b.min + b.max) * 0.5;
    page.cells
        .iter()
        .enumerate()
        .filter(|(_, c)| c.kind != CellKind::Char)
        .filter(|(_, c)| {
            let r = c.rect;
            mid.x >= r.min.x - 5.0
                && mid.x <= r.max.x + 5.0
                && mid.y >= r.min.y - LABEL_ROOM / 2.0
                && mid.y <= r.max.y + LABEL_ROOM / 2.0
        })
        .min_by(|a, b| {
            (a.1.baseline - mid.y)
                .abs()
                .total_cmp(&(b.1.baseline - mid.y).abs())
        })
        .map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Page `n` of the default form on `paper` as an app exports it: the artwork under
    /// `transform`, plus `ink` (sheet mm) drawn under the same transform.
    fn export(paper: Paper, n: u8, transform: &str, ink: &[Vec<Point>]) -> (PageLayout, String) {
        let page = SheetLayout::new(paper).page(n).unwrap().clone();
        let art = crate::scan::sheet::page_svg(&page);
        let body: Vec<&str> = art
            .lines()
            .skip(1)
            .filter(|l| !l.starts_with("</svg"))
            .collect();
        let paths: String = ink
            .iter()
            .map(|s| {
                let pts: Vec<String> = s.iter().map(|p| format!("{},{}", p.x, p.y)).collect();
                format!(
                    "<polyline fill=\"none\" stroke=\"#000\" points=\"{}\"/>\n",
                    pts.join(" ")
                )
            })
            .collect();
        let svg = format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"800\" height=\"1200\">\n<g transform=\"{transform}\">{}\n<g id=\"ink\">{paths}</g></g></svg>",
            body.join("\n")
        );
        (page, svg)
    }

    fn read(svg: &str) -> Result<(Ink, Vec<String>)> {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.svg");
        std::fs::write(&p, svg).unwrap();
        read_svg(&p)
    }

    #[test]
    fn letter_pages_rotated_and_scaled_are_found() {
        let page = SheetLayout::new(Paper::Letter).page(1).unwrap().clone();
        let cell = page
            .cells
            .iter()
            .find(|c| c.kind == CellKind::Char)
            .unwrap();
        // A crossbar written exactly along the box's x-height guide stays ink.
        let bar = vec![
            Point::new(cell.rect.min.x + 3.0, cell.x_line),
            Point::new(cell.rect.min.x + 6.0, cell.x_line),
            Point::new(cell.rect.min.x + 9.0, cell.x_line),
        ];
        let (_, svg) = export(
            Paper::Letter,
            1,
            "translate(400 10) rotate(30) scale(2.5)",
            &[bar],
        );
        let (ink, warnings) = read(&svg).unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        assert_eq!(ink.strokes.len(), 1);
        assert_eq!(ink.segments.len(), 1);
        assert_eq!(ink.segments[0].text, cell.text);
        assert!(
            (ink.strokes[0].points[0] - Point::new(cell.rect.min.x + 3.0, cell.x_line)).norm()
                < 1e-6
        );
    }

    #[test]
    fn a_blank_sheet_is_an_error_and_a_plain_drawing_is_strokes() {
        let (_, svg) = export(Paper::A4, 2, "scale(3)", &[]);
        let e = read(&svg).unwrap_err().to_string();
        assert!(
            e.contains("t.svg:1:") && e.contains("nothing written"),
            "{e}"
        );
        let (ink, _) = read("<svg xmlns=\"http://www.w3.org/2000/svg\"><rect width=\"5\" height=\"5\"/><line x2=\"9\" y2=\"9\" stroke=\"red\"/></svg>").unwrap();
        assert_eq!(ink.strokes.len(), 1);
        assert!(ink.segments.is_empty());
        assert!("a4:x".parse::<SheetPage>().is_err());
        assert!(
            layout_page(SheetPage {
                paper: Paper::A4,
                page: 15
            })
            .is_err()
        );
    }
}
