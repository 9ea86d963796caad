//! Reading single-line SVG (plotter art: strokes, not filled shapes) into an [`Ink`], so
//! that drawings made elsewhere (Inkscape, vpype, autopen's own SVG output) can be plotted.
//!
//! Supported: `<path>` (`M L H V C S Q T A Z`, absolute and relative), `<polyline>`,
//! `<polygon>`, `<line>`; `transform` on any element (`matrix translate scale rotate skewX
//! skewY`); the document size in physical units (`mm cm in pt pc px`, px = 1/96 in) with
//! `viewBox` and `preserveAspectRatio`. Curves are flattened within a tolerance in page mm.
//! Each subpath becomes one stroke, in document order. Definitions and invisible content
//! (`defs`, `clipPath`, `mask`, `symbol`, `marker`, `pattern`, `metadata`, `style`, ...) are
//! skipped. Errors name the file and the line of the offending element.

use super::{Ink, Page, Stroke};
use crate::error::{Error, Result};
use crate::geom::polyline::dedup;
use crate::geom::{Affine, Point};
use std::path::Path;

/// Millimetres per CSS pixel (SVG user unit without a viewBox).
const MM_PER_PX: f64 = 25.4 / 96.0;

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

/// Parse SVG text; `file` names it in errors.
pub fn from_str(text: &str, file: &Path, tolerance: f64) -> Result<Ink> {
    if !(tolerance.is_finite() && tolerance > 0.0) {
        return Err(Error::Invalid(format!(
            "SVG flattening tolerance must be positive (got {tolerance})"
        )));
    }
    let mut ink = Ink::new();
    ink.source = Some(file.display().to_string());
    let mut stack: Vec<(String, Affine)> = Vec::new();
    let mut skip_depth: Option<usize> = None;
    let mut seen_svg = false;
    for tag in Tags::new(text) {
        let tag = tag.map_err(|(line, m)| Error::parse(file, line, m))?;
        let err = |m: String| Error::parse(file, tag.line, m);
        if tag.closing {
            if let Some(pos) = stack.iter().rposition(|(n, _)| *n == tag.name) {
                stack.truncate(pos);
            }
            if skip_depth.is_some_and(|d| stack.len() < d) {
                skip_depth = None;
            }
            continue;
        }
        let parent = stack.last().map_or(Affine::IDENTITY, |(_, m)| *m);
        let mut ctm = parent;
        if tag.name == "svg" && !seen_svg {
            seen_svg = true;
            let (view, page) = viewport(&tag).map_err(err)?;
            ink.page = page;
            ctm = view;
        }
        if let Some(t) = tag.attr("transform") {
            // The element's own transform applies first, then its parents'.
            ctm = parse_transform(t)
                .map_err(|m| err(format!("transform: {m}")))?
                .then(&ctm);
        }
        let hidden = tag.attr("display") == Some("none")
            || matches!(
                tag.name.as_str(),
                "defs"
                    | "clipPath"
                    | "mask"
                    | "symbol"
                    | "marker"
                    | "pattern"
                    | "metadata"
                    | "style"
                    | "script"
                    | "title"
                    | "desc"
                    | "linearGradient"
                    | "radialGradient"
                    | "filter"
            );
        if !tag.self_closing {
            stack.push((tag.name.clone(), ctm));
            if hidden && skip_depth.is_none() {
                skip_depth = Some(stack.len());
            }
        }
        if skip_depth.is_some() || hidden {
            continue;
        }
        // Flatten in user units so that the tolerance holds after the largest stretch.
        let tol = tolerance / max_scale(&ctm).max(1e-12);
        let subpaths: Vec<Vec<Point>> = match tag.name.as_str() {
            "path" => match tag.attr("d") {
                Some(d) => parse_path(d, tol).map_err(|m| err(format!("path data: {m}")))?,
                None => Vec::new(),
            },
            "polyline" | "polygon" => {
                let nums = numbers(tag.attr("points").unwrap_or(""))
                    .map_err(|m| err(format!("points: {m}")))?;
                if nums.len() % 2 != 0 {
                    return Err(err("points: an odd number of coordinates".into()));
                }
                let mut pts: Vec<Point> = nums.chunks(2).map(|c| Point::new(c[0], c[1])).collect();
                if tag.name == "polygon" && pts.len() > 1 {
                    pts.push(pts[0]);
                }
                vec![pts]
            }
            "line" => {
                let mut v = [0.0; 4];
                for (slot, key) in v.iter_mut().zip(["x1", "y1", "x2", "y2"]) {
                    if let Some(s) = tag.attr(key) {
                        *slot = length(s).map_err(|m| err(format!("{key}: {m}")))?;
                    }
                }
                vec![vec![Point::new(v[0], v[1]), Point::new(v[2], v[3])]]
            }
            _ => Vec::new(),
        };
        for sp in subpaths {
            let pts: Vec<Point> = sp.iter().map(|&p| ctm.apply(p)).collect();
            let pts = dedup(&pts, 0.0);
            if !pts.is_empty() {
                ink.strokes.push(Stroke::new(pts));
            }
        }
    }
    if !seen_svg {
        return Err(Error::parse(file, 1, "no <svg> element"));
    }
    Ok(ink)
}

/// The map from the root element's user units to page millimetres, and the page size.
fn viewport(tag: &Tag) -> Result<(Affine, Option<Page>), String> {
    let size = |key: &str| -> Result<Option<f64>, String> {
        match tag.attr(key) {
            None => Ok(None),
            Some(s) if s.trim().ends_with('%') => Ok(None),
            Some(s) => physical(s).map(Some).map_err(|m| format!("{key}: {m}")),
        }
    };
    let (w, h) = (size("width")?, size("height")?);
    let vb = match tag.attr("viewBox") {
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
    let par = tag.attr("preserveAspectRatio").unwrap_or("xMidYMid meet");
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

/// A length with a physical unit, in mm (a bare number is CSS pixels).
fn physical(s: &str) -> Result<f64, String> {
    let t = s.trim();
    let split = t
        .find(|c: char| c.is_ascii_alphabetic() && c != 'e' && c != 'E')
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let v: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("\"{s}\" is not a length"))?;
    let k = match unit.trim() {
        "mm" => 1.0,
        "cm" => 10.0,
        "in" => 25.4,
        "pt" => 25.4 / 72.0,
        "pc" => 25.4 / 6.0,
        "px" | "" => MM_PER_PX,
        u => return Err(format!("unknown unit \"{u}\" in \"{s}\"")),
    };
    if !(v.is_finite() && v > 0.0) {
        return Err(format!("\"{s}\" must be a positive length"));
    }
    Ok(v * k)
}

/// A coordinate attribute in user units (`px` suffix allowed).
fn length(s: &str) -> Result<f64, String> {
    let t = s.trim().trim_end_matches("px");
    t.parse()
        .ok()
        .filter(|v: &f64| v.is_finite())
        .ok_or_else(|| format!("\"{s}\" is not a number in user units"))
}

/// The largest factor by which the map stretches any direction (its top singular value).
fn max_scale(m: &Affine) -> f64 {
    let (a, b, c, d) = (m.a, m.b, m.c, m.d);
    let s1 = a * a + b * b + c * c + d * d;
    let det = a * d - b * c;
    let disc = (s1 * s1 - 4.0 * det * det).max(0.0).sqrt();
    ((s1 + disc) / 2.0).sqrt()
}

/// A list of numbers separated by commas and/or white space, in SVG's compact syntax
/// (`1-2.5.5e1` is 1, -2.5, 0.5e1).
fn numbers(s: &str) -> Result<Vec<f64>, String> {
    let mut sc = Scanner::new(s);
    let mut out = Vec::new();
    loop {
        sc.skip_separators();
        if sc.done() {
            return Ok(out);
        }
        out.push(sc.number()?);
    }
}

/// Parse a `transform` attribute.
fn parse_transform(s: &str) -> Result<Affine, String> {
    let mut m = Affine::IDENTITY;
    let mut rest = s.trim();
    while !rest.is_empty() {
        let open = rest
            .find('(')
            .ok_or_else(|| format!("\"{rest}\": expected name(...)"))?;
        let close = rest[open..]
            .find(')')
            .ok_or_else(|| format!("\"{rest}\": missing )"))?
            + open;
        let name = rest[..open].trim().trim_start_matches(',').trim();
        let a = numbers(&rest[open + 1..close])?;
        let t = match (name, a.as_slice()) {
            ("matrix", [a, b, c, d, e, f]) => Affine {
                a: *a,
                b: *c,
                c: *b,
                d: *d,
                tx: *e,
                ty: *f,
            },
            ("translate", [x]) => Affine::translate(Point::new(*x, 0.0)),
            ("translate", [x, y]) => Affine::translate(Point::new(*x, *y)),
            ("scale", [k]) => Affine::scale(*k, *k),
            ("scale", [x, y]) => Affine::scale(*x, *y),
            ("rotate", [deg]) => Affine::rotate(deg.to_radians()),
            ("rotate", [deg, cx, cy]) => Affine::translate(Point::new(-cx, -cy))
                .then(&Affine::rotate(deg.to_radians()))
                .then(&Affine::translate(Point::new(*cx, *cy))),
            ("skewX", [deg]) => Affine::shear_x(deg.to_radians().tan()),
            ("skewY", [deg]) => Affine {
                c: deg.to_radians().tan(),
                ..Affine::IDENTITY
            },
            _ => {
                return Err(format!(
                    "\"{}\" is not a supported transform",
                    &rest[..=close]
                ));
            }
        };
        // In "A B", B applies to the points first.
        m = t.then(&m);
        rest = rest[close + 1..]
            .trim_start()
            .trim_start_matches(',')
            .trim_start();
    }
    Ok(m)
}

/// Parse path data into subpaths of points (user units), curves flattened within `tol`.
fn parse_path(d: &str, tol: f64) -> Result<Vec<Vec<Point>>, String> {
    let mut sc = Scanner::new(d);
    let mut out: Vec<Vec<Point>> = Vec::new();
    let mut cur: Vec<Point> = Vec::new();
    let mut pos = Point::ZERO;
    let mut start = Point::ZERO;
    // The reflected control point for S/T: (the last control point, whether the last
    // command was cubic (true) or quadratic (false)).
    let mut last_ctrl: Option<(Point, bool)> = None;
    let mut cmd: Option<char> = None;
    let flush = |cur: &mut Vec<Point>, out: &mut Vec<Vec<Point>>| {
        if !cur.is_empty() {
            out.push(std::mem::take(cur));
        }
    };
    loop {
        sc.skip_separators();
        if sc.done() {
            break;
        }
        let c = match sc.peek() {
            Some(ch) if ch.is_ascii_alphabetic() && ch != 'e' && ch != 'E' => {
                sc.bump();
                ch
            }
            _ => match cmd {
                // Numbers after M/m continue as L/l.
                Some('M') => 'L',
                Some('m') => 'l',
                Some(c) if !matches!(c, 'Z' | 'z') => c,
                _ => return Err(format!("expected a command at character {}", sc.at())),
            },
        };
        cmd = Some(c);
        let rel = c.is_ascii_lowercase();
        let base = if rel { pos } else { Point::ZERO };
        let pt = |sc: &mut Scanner| -> Result<Point, String> {
            let x = sc.number()?;
            sc.skip_separators();
            let y = sc.number()?;
            Ok(base + Point::new(x, y))
        };
        let begin = |cur: &mut Vec<Point>, pos: Point| {
            if cur.is_empty() {
                cur.push(pos);
            }
        };
        match c.to_ascii_uppercase() {
            'M' => {
                flush(&mut cur, &mut out);
                pos = pt(&mut sc)?;
                start = pos;
                cur.push(pos);
                last_ctrl = None;
            }
            'L' => {
                begin(&mut cur, pos);
                pos = pt(&mut sc)?;
                cur.push(pos);
                last_ctrl = None;
            }
            'H' | 'V' => {
                begin(&mut cur, pos);
                let v = sc.number()?;
                pos = if c.eq_ignore_ascii_case(&'H') {
                    Point::new(if rel { pos.x + v } else { v }, pos.y)
                } else {
                    Point::new(pos.x, if rel { pos.y + v } else { v })
                };
                cur.push(pos);
                last_ctrl = None;
            }
            'C' | 'S' => {
                begin(&mut cur, pos);
                let c1 = if c.eq_ignore_ascii_case(&'C') {
                    let p = pt(&mut sc)?;
                    sc.skip_separators();
                    p
                } else {
                    match last_ctrl {
                        Some((q, true)) => pos * 2.0 - q,
                        _ => pos,
                    }
                };
                let c2 = pt(&mut sc)?;
                sc.skip_separators();
                let end = pt(&mut sc)?;
                cubic(&mut cur, pos, c1, c2, end, tol, 0);
                last_ctrl = Some((c2, true));
                pos = end;
            }
            'Q' | 'T' => {
                begin(&mut cur, pos);
                let q = if c.eq_ignore_ascii_case(&'Q') {
                    let p = pt(&mut sc)?;
                    sc.skip_separators();
                    p
                } else {
                    match last_ctrl {
                        Some((q, false)) => pos * 2.0 - q,
                        _ => pos,
                    }
                };
                let end = pt(&mut sc)?;
                // A quadratic is the cubic with control points 2/3 of the way to q.
                let c1 = pos + (q - pos) * (2.0 / 3.0);
                let c2 = end + (q - end) * (2.0 / 3.0);
                cubic(&mut cur, pos, c1, c2, end, tol, 0);
                last_ctrl = Some((q, false));
                pos = end;
            }
            'A' => {
                begin(&mut cur, pos);
                let rx = sc.number()?;
                sc.skip_separators();
                let ry = sc.number()?;
                sc.skip_separators();
                let rot = sc.number()?;
                sc.skip_separators();
                let large = sc.flag()?;
                sc.skip_separators();
                let sweep = sc.flag()?;
                sc.skip_separators();
                let end = pt(&mut sc)?;
                elliptic_arc(&mut cur, pos, rx, ry, rot, large, sweep, end, tol);
                pos = end;
                last_ctrl = None;
            }
            'Z' => {
                if !cur.is_empty() {
                    cur.push(start);
                }
                flush(&mut cur, &mut out);
                pos = start;
                last_ctrl = None;
            }
            _ => return Err(format!("unknown command '{c}' at character {}", sc.at())),
        }
    }
    flush(&mut cur, &mut out);
    Ok(out)
}

/// Append a cubic Bézier from `p0` (already in `out`) to `p3`, subdivided until the control
/// points lie within `tol` of the chord (which bounds the curve's distance from it).
fn cubic(out: &mut Vec<Point>, p0: Point, p1: Point, p2: Point, p3: Point, tol: f64, depth: u32) {
    let flat = crate::geom::polyline::point_segment_distance(p1, p0, p3) <= tol
        && crate::geom::polyline::point_segment_distance(p2, p0, p3) <= tol;
    if flat || depth >= 18 {
        out.push(p3);
        return;
    }
    let (a, b, c) = (p0.lerp(p1, 0.5), p1.lerp(p2, 0.5), p2.lerp(p3, 0.5));
    let (d, e) = (a.lerp(b, 0.5), b.lerp(c, 0.5));
    let m = d.lerp(e, 0.5);
    cubic(out, p0, a, d, m, tol, depth + 1);
    cubic(out, m, e, c, p3, tol, depth + 1);
}

/// Append an SVG elliptical arc (endpoint parametrization, SVG 1.1 appendix F.6).
#[allow(clippy::too_many_arguments)]
fn elliptic_arc(
    out: &mut Vec<Point>,
    p0: Point,
    rx: f64,
    ry: f64,
    rot_deg: f64,
    large: bool,
    sweep: bool,
    p1: Point,
    tol: f64,
) {
    let (mut rx, mut ry) = (rx.abs(), ry.abs());
    if p0 == p1 {
        return;
    }
    if rx == 0.0 || ry == 0.0 {
        out.push(p1);
        return;
    }
    let phi = rot_deg.to_radians();
    let (s, c) = phi.sin_cos();
    let h = (p0 - p1) * 0.5;
    let x1 = c * h.x + s * h.y;
    let y1 = -s * h.x + c * h.y;
    let lambda = (x1 * x1) / (rx * rx) + (y1 * y1) / (ry * ry);
    if lambda > 1.0 {
        rx *= lambda.sqrt();
        ry *= lambda.sqrt();
    }
    let num = (rx * rx * ry * ry - rx * rx * y1 * y1 - ry * ry * x1 * x1).max(0.0);
    let den = rx * rx * y1 * y1 + ry * ry * x1 * x1;
    let mut k = if den > 0.0 { (num / den).sqrt() } else { 0.0 };
    if large == sweep {
        k = -k;
    }
    let cxp = k * rx * y1 / ry;
    let cyp = -k * ry * x1 / rx;
    let mid = (p0 + p1) * 0.5;
    let center = Point::new(c * cxp - s * cyp + mid.x, s * cxp + c * cyp + mid.y);
    let angle = |ux: f64, uy: f64, vx: f64, vy: f64| (ux * vy - uy * vx).atan2(ux * vx + uy * vy);
    let t1 = angle(1.0, 0.0, (x1 - cxp) / rx, (y1 - cyp) / ry);
    let mut dt = angle(
        (x1 - cxp) / rx,
        (y1 - cyp) / ry,
        (-x1 - cxp) / rx,
        (-y1 - cyp) / ry,
    );
    if !sweep && dt > 0.0 {
        dt -= std::f64::consts::TAU;
    } else if sweep && dt < 0.0 {
        dt += std::f64::consts::TAU;
    }
    let r = rx.max(ry);
    let step = if tol < r {
        2.0 * (1.0 - tol / r).acos()
    } else {
        std::f64::consts::FRAC_PI_2
    };
    let n = ((dt.abs() / step).ceil() as usize).clamp(1, 10_000);
    for i in 1..n {
        let t = t1 + dt * i as f64 / n as f64;
        let (st, ct) = t.sin_cos();
        let (ex, ey) = (rx * ct, ry * st);
        out.push(Point::new(
            c * ex - s * ey + center.x,
            s * ex + c * ey + center.y,
        ));
    }
    out.push(p1);
}

/// A cursor over path data or number lists.
struct Scanner<'a> {
    s: &'a [u8],
    i: usize,
}

impl<'a> Scanner<'a> {
    fn new(s: &'a str) -> Self {
        Scanner {
            s: s.as_bytes(),
            i: 0,
        }
    }

    fn done(&self) -> bool {
        self.i >= self.s.len()
    }

    fn at(&self) -> usize {
        self.i + 1
    }

    fn peek(&self) -> Option<char> {
        self.s.get(self.i).map(|&b| b as char)
    }

    fn bump(&mut self) {
        self.i += 1;
    }

    fn skip_separators(&mut self) {
        while let Some(c) = self.peek() {
            if c.is_ascii_whitespace() || c == ',' {
                self.i += 1;
            } else {
                break;
            }
        }
    }

    /// An arc flag: a single `0` or `1`.
    fn flag(&mut self) -> Result<bool, String> {
        self.skip_separators();
        match self.peek() {
            Some('0') => {
                self.i += 1;
                Ok(false)
            }
            Some('1') => {
                self.i += 1;
                Ok(true)
            }
            _ => Err(format!(
                "expected an arc flag 0 or 1 at character {}",
                self.at()
            )),
        }
    }

    /// A number: sign, digits, one decimal point, exponent.
    fn number(&mut self) -> Result<f64, String> {
        self.skip_separators();
        let start = self.i;
        let mut j = self.i;
        let b = self.s;
        if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
            j += 1;
        }
        let mut digits = 0;
        while j < b.len() && b[j].is_ascii_digit() {
            j += 1;
            digits += 1;
        }
        if j < b.len() && b[j] == b'.' {
            j += 1;
            while j < b.len() && b[j].is_ascii_digit() {
                j += 1;
                digits += 1;
            }
        }
        if digits == 0 {
            return Err(format!("expected a number at character {}", start + 1));
        }
        if j < b.len() && (b[j] == b'e' || b[j] == b'E') {
            let mut k = j + 1;
            if k < b.len() && (b[k] == b'+' || b[k] == b'-') {
                k += 1;
            }
            if k < b.len() && b[k].is_ascii_digit() {
                while k < b.len() && b[k].is_ascii_digit() {
                    k += 1;
                }
                j = k;
            }
        }
        self.i = j;
        let text = std::str::from_utf8(&b[start..j]).unwrap_or("");
        text.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("bad number \"{text}\" at character {}", start + 1))
    }
}

/// A start or end tag of the document.
#[derive(Debug)]
struct Tag {
    /// Element name without namespace prefix (`svg:path` → `path`).
    name: String,
    attrs: Vec<(String, String)>,
    closing: bool,
    self_closing: bool,
    /// 1-based line of the `<`.
    line: usize,
}

impl Tag {
    fn attr(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

/// The element tags of an XML document, skipping text, comments, CDATA, processing
/// instructions and the doctype.
struct Tags<'a> {
    s: &'a str,
    i: usize,
    line: usize,
}

impl<'a> Tags<'a> {
    fn new(s: &'a str) -> Self {
        Tags { s, i: 0, line: 1 }
    }

    /// Move to byte `to`, counting lines.
    fn advance(&mut self, to: usize) {
        let to = to.min(self.s.len());
        self.line += self.s.as_bytes()[self.i..to]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        self.i = to;
    }

    fn skip_past(&mut self, end: &str, what: &str) -> Result<(), (usize, String)> {
        match self.s[self.i..].find(end) {
            Some(k) => {
                self.advance(self.i + k + end.len());
                Ok(())
            }
            None => Err((self.line, format!("unterminated {what}"))),
        }
    }
}

impl Iterator for Tags<'_> {
    type Item = Result<Tag, (usize, String)>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            let k = self.s[self.i..].find('<')?;
            self.advance(self.i + k);
            let rest = &self.s[self.i..];
            let skipped = if rest.starts_with("<!--") {
                Some(self.skip_past("-->", "comment"))
            } else if rest.starts_with("<![CDATA[") {
                Some(self.skip_past("]]>", "CDATA section"))
            } else if rest.starts_with("<?") {
                Some(self.skip_past("?>", "processing instruction"))
            } else if rest.starts_with("<!") {
                Some(self.skip_past(">", "declaration"))
            } else {
                None
            };
            match skipped {
                Some(Ok(())) => continue,
                Some(Err(e)) => {
                    self.i = self.s.len();
                    return Some(Err(e));
                }
                None => {}
            }
            let line = self.line;
            let r = parse_tag(&self.s[self.i..], line);
            match r {
                Ok((tag, len)) => {
                    self.advance(self.i + len);
                    return Some(Ok(tag));
                }
                Err(m) => {
                    self.i = self.s.len();
                    return Some(Err((line, m)));
                }
            }
        }
    }
}

/// Parse one tag at the start of `s` (which begins with `<`); returns it and its length.
fn parse_tag(s: &str, line: usize) -> Result<(Tag, usize), String> {
    let b = s.as_bytes();
    let mut i = 1;
    let closing = b.get(1) == Some(&b'/');
    if closing {
        i += 1;
    }
    let name_start = i;
    while i < b.len() && !b[i].is_ascii_whitespace() && b[i] != b'>' && b[i] != b'/' {
        i += 1;
    }
    let full = &s[name_start..i];
    if full.is_empty() {
        return Err("a '<' that does not start a tag".into());
    }
    let name = full.rsplit(':').next().unwrap_or(full).to_string();
    let mut attrs = Vec::new();
    loop {
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        match b.get(i) {
            None => return Err(format!("unterminated <{full}> tag")),
            Some(b'>') => {
                return Ok((
                    Tag {
                        name,
                        attrs,
                        closing,
                        self_closing: false,
                        line,
                    },
                    i + 1,
                ));
            }
            Some(b'/') if b.get(i + 1) == Some(&b'>') => {
                return Ok((
                    Tag {
                        name,
                        attrs,
                        closing,
                        self_closing: true,
                        line,
                    },
                    i + 2,
                ));
            }
            _ => {}
        }
        let k0 = i;
        while i < b.len() && b[i] != b'=' && !b[i].is_ascii_whitespace() && b[i] != b'>' {
            i += 1;
        }
        let key = s[k0..i].to_string();
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        if b.get(i) != Some(&b'=') {
            return Err(format!("attribute \"{key}\" of <{full}> has no value"));
        }
        i += 1;
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        let q = match b.get(i) {
            Some(&q) if q == b'"' || q == b'\'' => q,
            _ => return Err(format!("attribute \"{key}\" of <{full}> is not quoted")),
        };
        i += 1;
        let v0 = i;
        while i < b.len() && b[i] != q {
            i += 1;
        }
        if i >= b.len() {
            return Err(format!("attribute \"{key}\" of <{full}> is not closed"));
        }
        let value = unescape(&s[v0..i]);
        i += 1;
        // Drop namespace prefixes of attributes too (`xlink:href`), keeping `xmlns:*` apart.
        let key = match key.split_once(':') {
            Some((p, k)) if p != "xmlns" => k.to_string(),
            _ => key,
        };
        attrs.push((key, value));
    }
}

/// Replace the predefined XML entities and numeric character references.
fn unescape(s: &str) -> String {
    if !s.contains('&') {
        return s.to_string();
    }
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(k) = rest.find('&') {
        out.push_str(&rest[..k]);
        rest = &rest[k..];
        let Some(end) = rest.find(';') else { break };
        let ent = &rest[1..end];
        let ch = match ent {
            "amp" => Some('&'),
            "lt" => Some('<'),
            "gt" => Some('>'),
            "quot" => Some('"'),
            "apos" => Some('\''),
            _ => ent
                .strip_prefix("#x")
                .and_then(|h| u32::from_str_radix(h, 16).ok())
                .or_else(|| ent.strip_prefix('#').and_then(|d| d.parse().ok()))
                .and_then(char::from_u32),
        };
        match ch {
            Some(c) => {
                out.push(c);
                rest = &rest[end + 1..];
            }
            None => {
                out.push('&');
                rest = &rest[1..];
            }
        }
    }
    out.push_str(rest);
    out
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
        let e = parse("<svg width=\"10furlong\">").unwrap_err().to_string();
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
