//! Reading single-line SVG (plotter art, or the strokes of a notes or drawing app: lines,
//! not filled shapes) into an [`Ink`], so that drawings made elsewhere (Inkscape, vpype,
//! autopen's own SVG output, a tablet's notes) can be plotted or trained on.
//!
//! The XML is parsed by `roxmltree`. Supported: `<path>` (`M L H V C S Q T A Z`, absolute
//! and relative), `<polyline>`, `<polygon>`, `<line>`; `transform` on any element (`matrix
//! translate scale rotate skewX skewY`, nested groups compose); the document size in
//! physical units (`mm cm in pt pc px`, px = 1/96 in) with `viewBox` and
//! `preserveAspectRatio`; CSS from presentation attributes, `style` attributes and
//! `<style>` sheets (simple selectors) for `display`, `visibility`, `fill` and `stroke`.
//! Curves are flattened within a tolerance in page mm. Each subpath becomes one stroke, in
//! document order. Definitions and invisible content (`defs`, `clipPath`, `mask`,
//! `symbol`, `marker`, `pattern`, `metadata`, `style`, ...) are skipped. Errors name the
//! file and the line of the offending element.
//!
//! [`drawing`] keeps each element's paint and also reads `<rect>`, for readers that must
//! tell a printed form's artwork from the ink written on it (the sample-sheet reader in `scan::tablet` does).

use super::{Ink, Page, Stroke};
use crate::error::{Error, Result};
use crate::geom::polyline::dedup;
use crate::geom::{Affine, Point};
use roxmltree::Node;
use std::path::Path;

mod attr;
mod path;
mod style;

use attr::{MM_PER_PX, numbers, parse_transform, physical, user_units};
use path::parse_path;
use style::{Sheet, paints};

/// The most points a drawing may flatten to (80 MB of points): plotter art has far fewer,
/// and beyond this memory and time downstream grow without a useful result.
const MAX_POINTS: usize = 5_000_000;

/// The most XML nodes a document may have (bounds the parser's memory on hostile files).
const MAX_NODES: u32 = 4_000_000;

/// The deepest element nesting read (the walk recurses once per level).
const MAX_DEPTH: usize = 256;

/// Elements whose content is never drawn where it stands.
const HIDDEN: &[&str] = &[
    "defs",
    "clipPath",
    "mask",
    "symbol",
    "marker",
    "pattern",
    "metadata",
    "style",
    "script",
    "title",
    "desc",
    "linearGradient",
    "radialGradient",
    "filter",
];

/// What kind of element a [`Shape`] came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShapeKind {
    /// `<path>`.
    Path,
    /// `<polyline>`.
    Polyline,
    /// `<polygon>`.
    Polygon,
    /// `<line>`.
    Line,
    /// `<rect>` (read by [`drawing`] only).
    Rect,
}

/// One drawn element, in page millimetres, with its paint.
#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    /// The element.
    pub kind: ShapeKind,
    /// Its subpaths, flattened, in page mm.
    pub subpaths: Vec<Vec<Point>>,
    /// Whether it is filled (its `fill` is not `none`; SVG's default fill is black).
    pub filled: bool,
    /// The fill colour as written (`#000`, `black`, ...), when filled.
    pub fill: Option<String>,
    /// Whether it is stroked (its `stroke` is set and not `none`).
    pub stroked: bool,
    /// 1-based line of the element in the file.
    pub line: usize,
}

/// Every drawn element of an SVG document and its page size.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Drawing {
    /// The elements in document order.
    pub shapes: Vec<Shape>,
    /// The page, from the root's `width`/`height`/`viewBox`, in mm.
    pub page: Option<Page>,
}

/// Read an SVG file, flattening curves within `tolerance` mm.
pub fn read(path: &Path, tolerance: f64) -> Result<Ink> {
    let text = crate::error::read_text(path)?;
    from_str(&text, path, tolerance)
}

/// True when the text looks like an SVG document (used for format detection).
pub fn looks_like(text: &str) -> bool {
    let head: String = text.chars().take(4096).collect();
    head.contains("<svg")
}

/// Parse SVG text into strokes (paths, polylines, polygons, lines); `file` names it in
/// errors.
pub fn from_str(text: &str, file: &Path, tolerance: f64) -> Result<Ink> {
    let d = drawing(text, file, tolerance)?;
    let mut ink = Ink::new();
    ink.source = Some(file.display().to_string());
    ink.page = d.page;
    for shape in d.shapes.into_iter().filter(|s| s.kind != ShapeKind::Rect) {
        ink.strokes
            .extend(shape.subpaths.into_iter().map(Stroke::new));
    }
    // Finite numbers can still be mapped out of every page by a transform or viewBox.
    ink.check().map_err(|m| Error::parse(file, 0, m))?;
    Ok(ink)
}

/// Parse SVG text into its drawn elements with their paint (see [`Drawing`]).
pub fn drawing(text: &str, file: &Path, tolerance: f64) -> Result<Drawing> {
    if !(tolerance.is_finite() && tolerance > 0.0) {
        return Err(Error::Invalid(format!(
            "SVG flattening tolerance must be positive (got {tolerance})"
        )));
    }
    let opts = roxmltree::ParsingOptions {
        allow_dtd: true,
        nodes_limit: MAX_NODES,
        ..roxmltree::ParsingOptions::default()
    };
    let doc = roxmltree::Document::parse_with_options(text, opts)
        .map_err(|e| Error::parse(file, e.pos().row as usize, format!("XML: {e}")))?;
    let root = doc.root_element();
    if root.tag_name().name() != "svg" {
        return Err(Error::parse(
            file,
            line_of(&doc, root),
            format!(
                "no <svg> element (the root is <{}>)",
                root.tag_name().name()
            ),
        ));
    }
    let mut walk = Walk {
        doc: &doc,
        file,
        tolerance,
        sheet: Sheet::of(&doc),
        out: Drawing::default(),
        total: 0,
    };
    let (view, page) =
        viewport(&|k| root.attribute(k)).map_err(|m| Error::parse(file, line_of(&doc, root), m))?;
    walk.out.page = page;
    walk.element(root, view, &Paint::default(), 0)?;
    Ok(walk.out)
}

/// The paint an element inherits from its ancestors.
#[derive(Clone, Debug)]
struct Paint {
    /// The `fill` in force (SVG's initial value is black).
    fill: String,
    /// The `stroke` in force (initially `none`).
    stroke: String,
}

impl Default for Paint {
    fn default() -> Self {
        Paint {
            fill: "black".into(),
            stroke: "none".into(),
        }
    }
}

/// The state of one walk over a document.
struct Walk<'d, 'a> {
    doc: &'d roxmltree::Document<'a>,
    file: &'d Path,
    tolerance: f64,
    sheet: Sheet,
    out: Drawing,
    /// Points flattened so far (against [`MAX_POINTS`]).
    total: usize,
}

/// The 1-based line an element starts on.
fn line_of(doc: &roxmltree::Document, node: Node) -> usize {
    doc.text_pos_at(node.range().start).row as usize
}

impl<'d, 'a> Walk<'d, 'a> {
    /// Read `node` (drawn with `ctm`, inheriting `paint`) and its visible children.
    fn element(&mut self, node: Node, ctm: Affine, paint: &Paint, depth: usize) -> Result<()> {
        let line = line_of(self.doc, node);
        let file = self.file;
        let err = |m: String| Error::parse(file, line, m);
        if depth > MAX_DEPTH {
            return Err(err(format!("elements nested more than {MAX_DEPTH} deep")));
        }
        let mut ctm = ctm;
        if let Some(t) = node.attribute("transform") {
            // The element's own transform applies first, then its parents'.
            ctm = parse_transform(t)
                .map_err(|m| err(format!("transform: {m}")))?
                .then(&ctm);
        }
        let name = node.tag_name().name();
        let hidden = HIDDEN.contains(&name)
            || self.style(node, "display") == Some("none")
            || matches!(self.style(node, "visibility"), Some("hidden" | "collapse"));
        if hidden {
            return Ok(());
        }
        let own = |p: &str, inherited: &str| self.style(node, p).unwrap_or(inherited).to_string();
        let paint = Paint {
            fill: own("fill", &paint.fill),
            stroke: own("stroke", &paint.stroke),
        };
        self.shape(node, name, &ctm, &paint).map_err(err)?;
        for child in node.children().filter(Node::is_element) {
            self.element(child, ctm, &paint, depth + 1)?;
        }
        Ok(())
    }

    /// A CSS property of `node` (inline style, sheet, presentation attribute).
    fn style<'s>(&'s self, node: Node<'s, 's>, property: &str) -> Option<&'s str> {
        self.sheet.get(node, property)
    }

    /// Flatten `node` if it draws lines, and keep it.
    fn shape(&mut self, node: Node, name: &str, ctm: &Affine, paint: &Paint) -> Result<(), String> {
        let kind = match name {
            "path" => ShapeKind::Path,
            "polyline" => ShapeKind::Polyline,
            "polygon" => ShapeKind::Polygon,
            "line" => ShapeKind::Line,
            "rect" => ShapeKind::Rect,
            _ => return Ok(()),
        };
        // Flatten in user units so that the tolerance holds after the largest stretch.
        let tol = self.tolerance / max_scale(ctm).max(1e-12);
        let budget = MAX_POINTS.saturating_sub(self.total);
        let subpaths = flatten(node, kind, tol, budget)?;
        self.total += subpaths.iter().map(Vec::len).sum::<usize>();
        if self.total > MAX_POINTS {
            return Err(format!(
                "the drawing has more than {MAX_POINTS} points at a tolerance of {} mm (raise the tolerance or simplify it)",
                self.tolerance
            ));
        }
        let subpaths: Vec<Vec<Point>> = subpaths
            .iter()
            .map(|sp| dedup(&sp.iter().map(|&p| ctm.apply(p)).collect::<Vec<_>>(), 0.0))
            .filter(|sp| !sp.is_empty())
            .collect();
        if subpaths.is_empty() {
            return Ok(());
        }
        let filled = paints(&paint.fill);
        self.out.shapes.push(Shape {
            kind,
            subpaths,
            filled,
            fill: filled.then(|| paint.fill.to_string()),
            stroked: paints(&paint.stroke),
            line: line_of(self.doc, node),
        });
        Ok(())
    }
}

/// The subpaths of one element in its user units.
fn flatten(
    node: Node,
    kind: ShapeKind,
    tol: f64,
    budget: usize,
) -> Result<Vec<Vec<Point>>, String> {
    Ok(match kind {
        ShapeKind::Path => match node.attribute("d") {
            Some(d) => parse_path(d, tol, budget).map_err(|m| format!("path data: {m}"))?,
            None => Vec::new(),
        },
        ShapeKind::Polyline | ShapeKind::Polygon => {
            let nums = numbers(node.attribute("points").unwrap_or(""))
                .map_err(|m| format!("points: {m}"))?;
            if nums.len() % 2 != 0 {
                return Err("points: an odd number of coordinates".into());
            }
            let mut pts: Vec<Point> = nums.chunks(2).map(|c| Point::new(c[0], c[1])).collect();
            if kind == ShapeKind::Polygon && pts.len() > 1 {
                pts.push(pts[0]);
            }
            vec![pts]
        }
        ShapeKind::Line => {
            let v = coords(node, ["x1", "y1", "x2", "y2"])?;
            vec![vec![Point::new(v[0], v[1]), Point::new(v[2], v[3])]]
        }
        ShapeKind::Rect => {
            let [x, y, w, h] = coords(node, ["x", "y", "width", "height"])?;
            if !(w > 0.0 && h > 0.0) {
                return Ok(Vec::new());
            }
            let p = Point::new;
            vec![vec![
                p(x, y),
                p(x + w, y),
                p(x + w, y + h),
                p(x, y + h),
                p(x, y),
            ]]
        }
    })
}

/// Four coordinate attributes in user units (0 where absent).
fn coords(node: Node, keys: [&str; 4]) -> Result<[f64; 4], String> {
    let mut v = [0.0; 4];
    for (slot, key) in v.iter_mut().zip(keys) {
        if let Some(s) = node.attribute(key) {
            *slot = user_units(s).map_err(|m| format!("{key}: {m}"))?;
        }
    }
    Ok(v)
}

/// The map from the root element's user units to page millimetres, and the page size.
fn viewport<'a>(attr: &dyn Fn(&str) -> Option<&'a str>) -> Result<(Affine, Option<Page>), String> {
    let size = |key: &str| -> Result<Option<f64>, String> {
        match attr(key) {
            None => Ok(None),
            Some(s) if s.trim().ends_with('%') => Ok(None),
            Some(s) => physical(s).map(Some).map_err(|m| format!("{key}: {m}")),
        }
    };
    let (w, h) = (size("width")?, size("height")?);
    let vb = match attr("viewBox") {
        Some(s) => {
            let n = numbers(s).map_err(|m| format!("viewBox: {m}"))?;
            if n.len() != 4 || n[2] <= 0.0 || n[3] <= 0.0 {
                return Err(format!("viewBox \"{s}\": expected x y width height"));
            }
            Some([n[0], n[1], n[2], n[3]])
        }
        None => None,
    };
    let Some([vx, vy, vw, vh]) = vb else {
        let page = w.zip(h).map(|(width, height)| Page { width, height });
        return Ok((Affine::scale(MM_PER_PX, MM_PER_PX), page));
    };
    let width = w.unwrap_or_else(|| h.map_or(vw * MM_PER_PX, |h| h * vw / vh));
    let height = h.unwrap_or(width * vh / vw);
    let (mut sx, mut sy) = (width / vw, height / vh);
    let (mut tx, mut ty) = (0.0, 0.0);
    let par = attr("preserveAspectRatio").unwrap_or("xMidYMid meet");
    let mut words = par.split_whitespace();
    let align = words.next().unwrap_or("xMidYMid");
    let slice = words.next() == Some("slice");
    if align != "none" {
        let s = if slice { sx.max(sy) } else { sx.min(sy) };
        let (fx, fy) = match align.get(..4).zip(align.get(4..)) {
            Some((x, y)) => (
                match x {
                    "xMin" => 0.0,
                    "xMax" => 1.0,
                    _ => 0.5,
                },
                match y {
                    "YMin" => 0.0,
                    "YMax" => 1.0,
                    _ => 0.5,
                },
            ),
            None => (0.5, 0.5),
        };
        tx = (width - vw * s) * fx;
        ty = (height - vh * s) * fy;
        sx = s;
        sy = s;
    }
    let m = Affine::translate(Point::new(-vx, -vy))
        .then(&Affine::scale(sx, sy))
        .then(&Affine::translate(Point::new(tx, ty)));
    Ok((m, Some(Page { width, height })))
}

/// The largest factor by which the map stretches any direction (its top singular value).
fn max_scale(m: &Affine) -> f64 {
    let (a, b, c, d) = (m.a, m.b, m.c, m.d);
    let s1 = a * a + b * b + c * c + d * d;
    let det = a * d - b * c;
    let disc = (s1 * s1 - 4.0 * det * det).max(0.0).sqrt();
    ((s1 + disc) / 2.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Ink> {
        from_str(text, Path::new("t.svg"), 0.01)
    }

    #[test]
    fn units_viewbox_and_commands() {
        let ink = parse(
            r#"<?xml version="1.0"?>
<!-- a comment with <path d="M0 0"/> inside -->
<svg xmlns="http://www.w3.org/2000/svg" width="20mm" height="10mm" viewBox="0 0 200 100">
  <defs><path d="M 1 1 L 2 2"/></defs>
  <g transform="translate(10,0)">
    <path d="M0 0 H10 V10 h-10 z m 20 0 l5 5 5-5"/>
  </g>
  <polyline points="0,0 10,10"/>
  <line x1="0" y1="100" x2="200" y2="100"/>
</svg>"#,
        )
        .unwrap();
        assert_eq!(
            ink.page,
            Some(Page {
                width: 20.0,
                height: 10.0
            })
        );
        assert_eq!(ink.strokes.len(), 4);
        let p = |x: f64, y: f64| Point::new(x, y);
        assert_eq!(
            ink.strokes[0].points,
            vec![
                p(1.0, 0.0),
                p(2.0, 0.0),
                p(2.0, 1.0),
                p(1.0, 1.0),
                p(1.0, 0.0)
            ]
        );
        assert_eq!(
            ink.strokes[1].points,
            vec![p(3.0, 0.0), p(3.5, 0.5), p(4.0, 0.0)]
        );
        assert_eq!(ink.strokes[2].points, vec![p(0.0, 0.0), p(1.0, 1.0)]);
        assert_eq!(ink.strokes[3].points, vec![p(0.0, 10.0), p(20.0, 10.0)]);
    }

    #[test]
    fn curves_are_flattened_within_tolerance() {
        // A quarter circle of radius 10 as an SVG arc and as its usual cubic approximation.
        let ink = parse(
            r#"<svg width="50mm" height="50mm" viewBox="0 0 50 50">
<path d="M 10 0 A 10 10 0 0 1 0 10"/>
<path d="M10,0C10,5.5228 5.5228,10 0,10"/>
<path d="M0 0Q5 10 10 0T20 0"/></svg>"#,
        )
        .unwrap();
        for s in &ink.strokes[..2] {
            assert!(s.points.len() > 5);
            for q in &s.points {
                assert!((q.norm() - 10.0).abs() < 0.011, "{q:?}");
            }
            assert_eq!(*s.points.last().unwrap(), Point::new(0.0, 10.0));
        }
        let t = &ink.strokes[2].points;
        assert_eq!(*t.last().unwrap(), Point::new(20.0, 0.0));
        // The smooth continuation mirrors the control point: the second hump goes down.
        assert!(t.iter().any(|p| p.x > 10.0 && p.y < -4.0));
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse("<svg width=\"10mm\" height=\"10mm\">\n\n<path d=\"M 0 0 L x\"/>\n</svg>")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("t.svg:3:"), "{e}");
        let e = parse("<svg width=\"10furlong\"/>").unwrap_err().to_string();
        assert!(e.contains("t.svg:1:") && e.contains("furlong"), "{e}");
        let e = parse("<svg>\n<g transform=\"spin(3)\"></g></svg>")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("t.svg:2:"), "{e}");
        assert!(parse("<html></html>").is_err());
    }

    #[test]
    fn transforms_compose_like_svg() {
        let t = parse_transform("translate(10 20) scale(2) rotate(90)").unwrap();
        let p = t.apply(Point::new(1.0, 0.0));
        assert!((p - Point::new(10.0, 22.0)).norm() < 1e-12, "{p:?}");
        let m = parse_transform("matrix(1 0 0 1 5 6)").unwrap();
        assert_eq!(m.apply(Point::ZERO), Point::new(5.0, 6.0));
        assert_eq!(numbers("1-2.5.5e1,3").unwrap(), vec![1.0, -2.5, 5.0, 3.0]);
    }
}
