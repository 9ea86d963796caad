//! Characters composed from the hand's own glyphs (issue 27): every letter of Latin-1
//! Supplement and Latin Extended-A as its base letter in the hand with the diacritic drawn
//! from the hand's own marks ([`super::marks`]), and the typographic marks (`’ “ – … € ¿
//! «` …) from its comma, hyphen, stop and letters.
//!
//! A composed character is a model added to the style, not a paste at synthesis time: each
//! variant of the base letter becomes a variant of the composed one, its components
//! followed by the marks' (written late, like an i's dot), and its modes of variation
//! those of the letter and of each mark side by side. A new `é` is then sampled like any
//! letter, in one draw: the `e` varies as the writer's `e` varies, the accent as the
//! writer's apostrophe does, and the accent rides on the letter — every mode of the letter
//! also moves the mark by the displacement of the letter's control point nearest it, so
//! that an `e` drawn taller carries its accent up with it instead of into it. Kept as a
//! model, the character is also what the rest of autopen already understands: `has`, the
//! missing-character check, `autopen style show`, borrowing by other styles.
//!
//! Marks are placed by the letter's real ink (its top under the mark, its bottom under a
//! cedilla) measured on each variant's mean shape, in the hand's upright frame (its slant
//! taken out, then put back), so that a slanted hand's accent sits over the letter's top,
//! not over its foot. Capitals get flatter marks, closer to the letter
//! ([`super::marks::CAPITAL_MARKS`]).

use super::marks::{self, Bend, Ink, Mark, Piece, Place, Recipe, Shape};
use super::model::Variant;
use super::{CharModel, Style};
use crate::geom::Point;
use crate::geom::bspline::basis_row;
use crate::geom::polyline::bounds;
use serde::{Deserialize, Serialize};

/// How a character was composed, kept with its model for `autopen style show`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Composition {
    /// What it is made of, in words ("e + acute, from the hand's '").
    pub of: String,
}

/// Characters that no writer wrote and composition cannot make, drawn by hand
/// (`config/styles/drawn.json`) and borrowed, fitted, by every style that lacks them.
pub const DRAWN: &str = "ßþÞðŋŊſ£§";

/// Complete `style` with what it can compose (or borrow from the drawn glyphs) of the
/// Latin letters and typographic marks ([`marks::composable`], [`DRAWN`]) that it lacks;
/// the characters added. Characters the style has (its writer wrote them, or they were
/// borrowed) are kept.
pub fn complete(style: &mut Style) -> Vec<char> {
    // Marks first: the composed ones (curly quotes, `¿`, the dots of `÷` and `…`) are
    // drawn from them.
    super::punct::fit(style);
    let mut added = Vec::new();
    if let Some(drawn) = drawn_style() {
        let want: Vec<char> = DRAWN.chars().collect();
        added.extend(super::borrow::complete(style, &[drawn], &want));
    }
    for c in marks::composable() {
        if style.has(c) {
            continue;
        }
        if let Some(m) = compose(style, c) {
            style.chars.insert(c.to_string(), m);
            added.push(c);
        }
    }
    added
}

/// The drawn glyphs as a style, built once.
fn drawn_style() -> Option<&'static Style> {
    static DRAWN_STYLE: std::sync::OnceLock<Option<Style>> = std::sync::OnceLock::new();
    DRAWN_STYLE
        .get_or_init(|| {
            super::drawn::DrawnGlyphs::builtin()
                .ok()
                .map(|d| d.to_style(&super::model::ModelOptions::default()))
        })
        .as_ref()
}

/// The model of `c` composed from the style's glyphs (None when `c` has no recipe or the
/// style lacks a glyph it needs).
pub fn compose(style: &Style, c: char) -> Option<CharModel> {
    let recipe = marks::recipe(c)?;
    let frame = Frame::of(style);
    let (variants, of) = match &recipe {
        Recipe::Letter {
            letters,
            dotless,
            small,
            marks,
        } => (
            letter_variants(style, &frame, letters, *dotless, *small, marks)?,
            describe_letter(letters, *dotless, *small, marks),
        ),
        Recipe::Sign(specs) => (
            sign_variants(style, &frame, specs)?,
            describe_sign(style, specs),
        ),
    };
    let first = letter_source(&recipe)
        .and_then(|l| style.char_model(l))
        .map_or_else(|| style.writer.clone(), |m| m.source.clone());
    Some(CharModel {
        variants,
        source: first,
        borrowed: None,
        composed: Some(Composition { of }),
    })
}

/// The glyph a recipe is written on, if any.
fn letter_source(r: &Recipe) -> Option<char> {
    match r {
        Recipe::Letter { letters, .. } => letters.first().copied(),
        Recipe::Sign(_) => None,
    }
}

/// "e + acute", "i without its dot + diaeresis", "a, e side by side".
fn describe_letter(letters: &[char], dotless: bool, small: bool, marks: &[Mark]) -> String {
    let mut s: String = letters
        .iter()
        .map(char::to_string)
        .collect::<Vec<_>>()
        .join(", ");
    if letters.len() > 1 {
        s.push_str(" side by side");
    }
    if dotless {
        s.push_str(" without its dot");
    }
    if small {
        s.push_str(" at x-height");
    }
    for m in marks {
        s.push_str(" + ");
        s.push_str(m.name());
    }
    let sources: String = marks
        .iter()
        .flat_map(|m| marks::mark_pieces(*m, letters[0], false, &Ink::flat()))
        .map(|p| p.shape.source())
        .fold(String::new(), |mut acc, c| {
            if !acc.contains(c) {
                acc.push(c);
            }
            acc
        });
    if !sources.is_empty() {
        s.push_str(&format!(", drawn with the hand's {}", quoted(&sources)));
    }
    s
}

/// "the hand's ',' and '-'".
fn describe_sign(style: &Style, specs: &[marks::PieceSpec]) -> String {
    let cap = Frame::of(style).cap;
    let mut sources = String::new();
    for spec in specs {
        let c = spec(cap, &Ink::flat()).shape.source();
        if !sources.contains(c) {
            sources.push(c);
        }
    }
    format!("the hand's {}", quoted(&sources))
}

/// Characters listed in quotes.
fn quoted(chars: &str) -> String {
    chars
        .chars()
        .map(|c| format!("\"{c}\""))
        .collect::<Vec<_>>()
        .join(" ")
}

impl Ink {
    /// No ink: a sign's pieces measured from nothing (at the origin).
    fn flat() -> Ink {
        Ink {
            left: 0.0,
            right: 0.0,
            top: -1.0,
            bottom: 0.0,
            points: Vec::new(),
            cap: 1.6,
            ascender: 1.7,
        }
    }
}

/// The hand's frame: its slant, and its capital and ascender heights (x-heights).
struct Frame {
    tan: f64,
    cap: f64,
    ascender: f64,
}

impl Frame {
    fn of(style: &Style) -> Frame {
        let p = super::borrow::proportions(style);
        Frame {
            tan: style.layout.slant_deg.to_radians().tan(),
            cap: p.capital.unwrap_or(1.6).clamp(1.1, 2.5),
            ascender: p.ascender.unwrap_or(1.7).clamp(1.1, 2.5),
        }
    }

    /// A point of the style in the upright frame (the slant taken out).
    fn up(&self, p: Point) -> Point {
        Point::new(p.x + p.y * self.tan, p.y)
    }

    /// A point of the upright frame in the style's (the slant put back).
    fn down(&self, p: Point) -> Point {
        Point::new(p.x - p.y * self.tan, p.y)
    }

    /// The ink of a variant's mean shape, upright.
    fn ink(&self, v: &Variant) -> Ink {
        let pts: Vec<Point> = sampled(v).iter().map(|&p| self.up(p)).collect();
        let b = bounds(&pts);
        Ink {
            left: b.min.x,
            right: b.max.x,
            top: b.min.y,
            bottom: b.max.y,
            points: pts.iter().map(|p| (p.x, p.y)).collect(),
            cap: self.cap,
            ascender: self.ascender,
        }
    }
}

/// The mean shape of a variant, sampled (style units).
fn sampled(v: &Variant) -> Vec<Point> {
    v.splines(&v.mean_control_points())
        .iter()
        .flat_map(|s| s.sample_step(0.03))
        .collect()
}

/// The most frequent variant of a character of the style.
fn main_variant(style: &Style, c: char) -> Option<&Variant> {
    style.char_model(c)?.variants.iter().max_by_key(|v| v.count)
}

/// One part of a composed variant: its shape, whether its components are written late,
/// and the control point of the first part whose displacement it follows.
struct Part {
    v: Variant,
    late: bool,
    anchor: Option<usize>,
}

/// The variants of a composed letter: one per variant of its (first) base letter.
fn letter_variants(
    style: &Style,
    frame: &Frame,
    letters: &[char],
    dotless: bool,
    small: bool,
    marks: &[Mark],
) -> Option<Vec<Variant>> {
    let first = style.char_model(*letters.first()?)?;
    let capital = letters[0].is_uppercase();
    let mut out = Vec::new();
    for (k, v) in first.variants.iter().enumerate() {
        let mut base = folded(v);
        if dotless {
            base = without_dots(&base, frame);
        }
        if small {
            let s = 1.0 / frame.cap;
            base = mapped(&base, &|p| Point::new(p.x * s, p.y * s));
        }
        for &next in &letters[1..] {
            let m = style.char_model(next)?;
            let w = folded(&m.variants[k % m.variants.len()]);
            base = side_by_side(&base, &w, frame);
        }
        let ink = frame.ink(&base);
        let mut parts = vec![Part {
            v: base,
            late: false,
            anchor: None,
        }];
        for &m in marks {
            for piece in marks::mark_pieces(m, letters[0], capital, &ink) {
                parts.push(piece_part(style, frame, &piece, &parts[0].v)?);
            }
        }
        out.push(combine(&parts));
    }
    (!out.is_empty()).then_some(out)
}

/// The variants of a sign: one per variant of the glyph it is written on, or one of its
/// pieces alone.
fn sign_variants(style: &Style, frame: &Frame, specs: &[marks::PieceSpec]) -> Option<Vec<Variant>> {
    let first = specs.first()?(frame.cap, &Ink::flat());
    let bases: Vec<Variant> = match first.shape {
        Shape::Glyph(c) if matches!(first.place, Place::AsIs { .. }) => {
            style.char_model(c)?.variants.iter().map(folded).collect()
        }
        _ => vec![piece_variant(style, frame, &first)?],
    };
    let mut out = Vec::new();
    for base in bases {
        let ink = frame.ink(&base);
        let mut parts = vec![Part {
            v: base,
            late: false,
            anchor: None,
        }];
        for spec in &specs[1..] {
            let piece = spec(frame.cap, &ink);
            parts.push(piece_part(style, frame, &piece, &parts[0].v)?);
        }
        out.push(combine(&parts));
    }
    (!out.is_empty()).then_some(out)
}

/// A piece as a part of a composed variant on `base`: late when it is a mark, following
/// the base's control point nearest it.
fn piece_part(style: &Style, frame: &Frame, piece: &Piece, base: &Variant) -> Option<Part> {
    let v = piece_variant(style, frame, piece)?;
    let centre = bounds(&v.reference).center();
    let anchor = (0..base.reference.len()).min_by(|&a, &b| {
        base.reference[a]
            .dist2(centre)
            .total_cmp(&base.reference[b].dist2(centre))
    });
    Some(Part {
        v,
        late: piece.mark,
        anchor,
    })
}

/// The model of one piece: its source glyph of the style, mapped to where it goes.
fn piece_variant(style: &Style, frame: &Frame, piece: &Piece) -> Option<Variant> {
    let src = folded(main_variant(style, piece.shape.source())?);
    if let Place::AsIs { dx } = piece.place {
        return Some(mapped(&src, &|p| Point::new(p.x + dx, p.y)));
    }
    let line = matches!(piece.shape, Shape::Tick | Shape::Bar | Shape::Slash);
    let src = match (line, piece.bend) {
        (true, Bend::None) => first_component(&src),
        (true, _) => densified(&first_component(&src), DENSE),
        (false, _) => src,
    };
    let pts: Vec<Point> = sampled(&src).iter().map(|&p| frame.up(p)).collect();
    let place = placement(piece, &pts)?;
    Some(mapped(&src, &|p| frame.down(place(frame.up(p)))))
}

/// Control points of a bar that is bent: enough for a wedge's apex.
const DENSE: usize = 13;

/// The map (upright frame) that puts a piece's source points `pts` where it goes.
fn placement(piece: &Piece, pts: &[Point]) -> Option<Box<dyn Fn(Point) -> Point>> {
    match piece.place {
        Place::AsIs { dx } => Some(Box::new(move |p| Point::new(p.x + dx, p.y))),
        Place::Segment { from, to } => {
            let (s0, s1) = (*pts.first()?, *pts.last()?);
            let (a, b) = (Point::new(from.0, from.1), Point::new(to.0, to.1));
            let (ds, dt) = (s1 - s0, b - a);
            let (len_s, len_t) = (ds.norm().max(0.03), dt.norm());
            let scale = (len_t / len_s).clamp(0.2, 6.0);
            let turn = dt.angle() - if ds.norm() < 0.03 { 0.0 } else { ds.angle() };
            let mid_s = (s0 + s1) * 0.5;
            let mid_t = (a + b) * 0.5;
            let normal = Point::new(dt.y, -dt.x) / len_t.max(1e-9);
            let bend = piece.bend;
            Some(Box::new(move |p| {
                let q = mid_t + (p - mid_s).rotate(turn) * scale;
                let t = ((q - a).dot(dt) / (len_t * len_t).max(1e-9)).clamp(0.0, 1.0);
                q + normal * bent_offset(bend, t)
            }))
        }
        Place::Boxed {
            at,
            height,
            mirror,
            turn,
        } => {
            let bx = bounds(pts);
            let c = bx.center();
            let size = bx.height().max(bx.width()).max(0.02);
            let scale = match piece.shape {
                _ if height <= 0.0 => 1.0,
                Shape::Dot => (height / size).min(1.0),
                _ => height / bx.height().max(0.02),
            };
            let sx = if mirror != turn { -scale } else { scale };
            let sy = if turn { -scale } else { scale };
            let at = Point::new(at.0, at.1);
            Some(Box::new(move |p| {
                Point::new(at.x + (p.x - c.x) * sx, at.y + (p.y - c.y) * sy)
            }))
        }
    }
}

/// How far a bent bar is moved off its line at `t` (0 at its start, 1 at its end).
fn bent_offset(bend: Bend, t: f64) -> f64 {
    match bend {
        Bend::None => 0.0,
        Bend::Wedge(h) => h * (1.0 - (2.0 * t - 1.0).abs()),
        Bend::Bowl(h) => h * (1.0 - (2.0 * t - 1.0).powi(2)),
        Bend::Wave(h) => h * (std::f64::consts::TAU * t).sin(),
    }
}

/// A variant with its mean folded into its reference (the same shapes, μ = 0).
fn folded(v: &Variant) -> Variant {
    let mut out = v.clone();
    out.reference = v.mean_control_points();
    out.mean = vec![0.0; v.mean.len()];
    out.lent_modes = 0;
    out
}

/// A folded variant mapped point by point through `f`: its control points exactly, its
/// modes by `f`'s local derivative (renormalized).
fn mapped(v: &Variant, f: &dyn Fn(Point) -> Point) -> Variant {
    let mut out = v.clone();
    let h = 1e-4;
    for mode in &mut out.modes {
        for (i, p) in v.reference.iter().enumerate() {
            let d = Point::new(mode[2 * i], mode[2 * i + 1]);
            let n = d.norm();
            let m = if n < 1e-12 {
                Point::ZERO
            } else {
                (f(*p + d / n * h) - f(*p)) / h * n
            };
            mode[2 * i] = m.x;
            mode[2 * i + 1] = m.y;
        }
    }
    out.reference = v.reference.iter().map(|&p| f(p)).collect();
    let width_before = v.mean_shape_width();
    if width_before > 1e-9 {
        out.padding = v.padding * out.mean_shape_width() / width_before;
    }
    renormalized(out)
}

/// Modes brought back to unit length, their variances and the instances' coordinates
/// rescaled to describe the same shapes.
pub(super) fn renormalized(mut v: Variant) -> Variant {
    for (j, mode) in v.modes.iter_mut().enumerate() {
        let norm = mode.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm > 1e-12 {
            mode.iter_mut().for_each(|x| *x /= norm);
            v.variances[j] *= norm * norm;
            for c in &mut v.coords {
                if let Some(a) = c.get_mut(j) {
                    *a *= norm;
                }
            }
        }
    }
    v.width_cache = Default::default();
    v
}

/// The variant's components `keep` alone.
fn components(v: &Variant, keep: &[usize]) -> Variant {
    let ranges: Vec<std::ops::Range<usize>> = keep.iter().map(|&c| v.component_range(c)).collect();
    let idx: Vec<usize> = ranges.iter().flat_map(|r| r.clone()).collect();
    let pick = |xs: &[f64]| -> Vec<f64> {
        idx.iter()
            .flat_map(|&i| [xs[2 * i], xs[2 * i + 1]])
            .collect()
    };
    let mut out = v.clone();
    out.ctrl_counts = keep.iter().map(|&c| v.ctrl_counts[c]).collect();
    out.delayed = keep.iter().map(|&c| v.delayed[c]).collect();
    out.reference = idx.iter().map(|&i| v.reference[i]).collect();
    out.mean = pick(&v.mean);
    out.modes = v.modes.iter().map(|m| pick(m)).collect();
    renormalized(out)
}

/// The first pen-down component of a variant.
fn first_component(v: &Variant) -> Variant {
    components(v, &[0])
}

/// A one-component folded variant resampled to `n` control points: the new points are the
/// old spline's at even parameters, a linear map of the old control points, through which
/// the modes go too.
fn densified(v: &Variant, n: usize) -> Variant {
    let m = v.reference.len();
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|k| {
            let t = k as f64 / (n - 1) as f64;
            basis_row(m, t).iter().copied().collect()
        })
        .collect();
    let apply = |xs: &[f64]| -> Vec<f64> {
        rows.iter()
            .flat_map(|r| {
                let (mut x, mut y) = (0.0, 0.0);
                for (i, w) in r.iter().enumerate() {
                    x += w * xs[2 * i];
                    y += w * xs[2 * i + 1];
                }
                [x, y]
            })
            .collect()
    };
    let flat: Vec<f64> = v.reference.iter().flat_map(|p| [p.x, p.y]).collect();
    let mut out = v.clone();
    out.reference = apply(&flat)
        .chunks(2)
        .map(|c| Point::new(c[0], c[1]))
        .collect();
    out.mean = vec![0.0; 2 * n];
    out.modes = v.modes.iter().map(|mode| apply(mode)).collect();
    out.ctrl_counts = vec![n];
    out.delayed = vec![v.delayed.first().copied().unwrap_or(false)];
    renormalized(out)
}

/// The letter without its dot: the components that are small and wholly above the
/// x-height line are left out (all of them kept when that would leave nothing).
fn without_dots(v: &Variant, frame: &Frame) -> Variant {
    let mean = v.mean_control_points();
    let keep: Vec<usize> = (0..v.ctrl_counts.len())
        .filter(|&c| {
            let pts: Vec<Point> = crate::geom::BSpline::new(mean[v.component_range(c)].to_vec())
                .sample_step(0.03)
                .iter()
                .map(|&p| frame.up(p))
                .collect();
            let b = bounds(&pts);
            let dot = b.width().max(b.height()) < 0.45 && b.max.y < -0.8;
            !dot
        })
        .collect();
    if keep.is_empty() || keep.len() == v.ctrl_counts.len() {
        return v.clone();
    }
    components(v, &keep)
}

/// Two letters written side by side (`æ`): the second moved to start just after the
/// first's ink (upright frame); their modes side by side.
fn side_by_side(a: &Variant, b: &Variant, frame: &Frame) -> Variant {
    let (ia, ib) = (frame.ink(a), frame.ink(b));
    let dx = ia.right - ib.left - 0.06;
    let b = mapped(b, &|p| Point::new(p.x + dx, p.y));
    let mut v = combine(&[
        Part {
            v: a.clone(),
            late: false,
            anchor: None,
        },
        Part {
            v: b.clone(),
            late: false,
            anchor: None,
        },
    ]);
    v.padding = a.padding + b.padding;
    v
}

/// The parts of a composed variant as one variant: components in order (a mark's written
/// late), modes side by side, each mode of the first part also moving every part that
/// follows it by the displacement of its anchor; an instance's coordinates are the first
/// part's instance's with the others' (cycled).
fn combine(parts: &[Part]) -> Variant {
    let base = &parts[0].v;
    let total: usize = parts.iter().map(|p| p.v.reference.len()).sum();
    let mut out = base.clone();
    out.ctrl_counts = parts.iter().flat_map(|p| p.v.ctrl_counts.clone()).collect();
    out.delayed = parts
        .iter()
        .flat_map(|p| p.v.delayed.iter().map(move |&d| d || p.late))
        .collect();
    out.reference = parts.iter().flat_map(|p| p.v.reference.clone()).collect();
    out.mean = vec![0.0; 2 * total];
    out.modes = Vec::new();
    out.variances = Vec::new();
    for (j, mode) in base.modes.iter().enumerate() {
        let mut m = mode.clone();
        for p in &parts[1..] {
            let (dx, dy) = p
                .anchor
                .map_or((0.0, 0.0), |a| (mode[2 * a], mode[2 * a + 1]));
            for _ in 0..p.v.reference.len() {
                m.push(dx);
                m.push(dy);
            }
        }
        out.modes.push(m);
        out.variances.push(base.variances[j]);
    }
    let mut at = 2 * base.reference.len();
    for p in &parts[1..] {
        for (j, mode) in p.v.modes.iter().enumerate() {
            let mut m = vec![0.0; 2 * total];
            m[at..at + mode.len()].copy_from_slice(mode);
            out.modes.push(m);
            out.variances.push(p.v.variances[j]);
        }
        at += 2 * p.v.reference.len();
    }
    out.coords = combined_coords(parts);
    out.lent_modes = 0;
    renormalized(out)
}

/// Per instance of the first part, its coordinates followed by an instance's of each other
/// part (cycled; zeros for a part without instances).
fn combined_coords(parts: &[Part]) -> Vec<Vec<f64>> {
    let n = parts.iter().map(|p| p.v.coords.len()).max().unwrap_or(0);
    (0..n)
        .map(|i| {
            parts
                .iter()
                .flat_map(|p| match p.v.coords.len() {
                    0 => vec![0.0; p.v.modes.len()],
                    k => p.v.coords[i % k].clone(),
                })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Rect;
    use rand::SeedableRng;

    fn mean_components(v: &Variant) -> Vec<Rect> {
        v.splines(&v.mean_control_points())
            .iter()
            .map(|s| bounds(&s.sample_step(0.03)))
            .collect()
    }

    #[test]
    fn every_hand_writes_every_latin_letter_and_typographic_mark() {
        for (name, style) in crate::style::builtin::all().expect("the built-in hands") {
            let lacking: String = marks::composable()
                .into_iter()
                .chain(DRAWN.chars())
                .filter(|&c| !style.has(c))
                .collect();
            assert_eq!(lacking, "", "{name}");
            let m = style.char_model('ő').expect("ő");
            assert!(
                m.composed
                    .as_ref()
                    .is_some_and(|c| c.of.contains("double acute"))
            );
            assert!(!m.is_own());
            assert!(crate::style::check::check(&style).is_ok(), "{name}");
        }
    }

    #[test]
    fn an_accent_sits_above_the_letters_real_top_and_a_cedilla_below_its_foot() {
        let style = crate::style::builtin::style().expect("print");
        for (c, base) in [('é', 'e'), ('É', 'E'), ('ĺ', 'l'), ('ç', 'c')] {
            let m = style.char_model(c).expect("composed");
            let b = style.char_model(base).expect("base");
            for (v, bv) in m.variants.iter().zip(&b.variants) {
                let parts = mean_components(v);
                let base_box = mean_components(bv)
                    .into_iter()
                    .fold(Rect::EMPTY, |a, r| a.union(&r));
                let mark = parts[parts.len() - 1];
                assert!(
                    *v.delayed.last().expect("a mark"),
                    "{c}: the mark is written late"
                );
                if c == 'ç' {
                    assert!(
                        mark.min.y > base_box.max.y - 0.2,
                        "{c}: {mark:?} {base_box:?}"
                    );
                    assert!(
                        mark.max.y > base_box.max.y + 0.15,
                        "{c}: {mark:?} {base_box:?}"
                    );
                } else {
                    let gap = base_box.min.y - mark.max.y;
                    assert!(
                        gap > 0.05 && gap < 0.4,
                        "{c}: gap {gap} {mark:?} {base_box:?}"
                    );
                }
                // Over the letter, not beside it.
                let cx = mark.center().x;
                assert!(
                    cx > base_box.min.x - 0.3 && cx < base_box.max.x + 0.3,
                    "{c}"
                );
            }
        }
        // A capital's accent is smaller than the small letter's.
        let h = |c: char| {
            let v = &style.char_model(c).expect("composed").variants[0];
            mean_components(v).last().expect("mark").height()
        };
        assert!(h('É') < h('é'), "{} {}", h('É'), h('é'));
    }

    #[test]
    fn composed_letters_vary_and_their_marks_ride_on_the_letter() {
        let style = crate::style::builtin::style().expect("print");
        let m = style.char_model('ü').expect("ü");
        let u = style.char_model('u').expect("u");
        let v = &m.variants[0];
        assert!(
            v.modes.len() > u.variants[0].modes.len(),
            "the dots vary too"
        );
        // A mode of the letter moves the mark by its anchor's displacement.
        let n_base = u.variants[0].reference.len();
        let first = &v.modes[0];
        let mark_moves = first[2 * n_base..].iter().any(|x| x.abs() > 1e-9);
        assert!(mark_moves);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let a = crate::synth::glyph::sample(&style, 'ü', crate::synth::glyph::Use::Alone, &mut rng)
            .expect("sampled");
        let b = crate::synth::glyph::sample(&style, 'ü', crate::synth::glyph::Use::Alone, &mut rng)
            .expect("sampled");
        assert_ne!(a.ctrl, b.ctrl);
    }

    #[test]
    fn a_letter_without_its_dot_and_two_letters_side_by_side() {
        let style = crate::style::builtin::style().expect("print");
        let i = &style.char_model('i').expect("i").variants[0];
        let dotless = &style.char_model('ı').expect("ı").variants[0];
        assert_eq!(dotless.ctrl_counts.len() + 1, i.ctrl_counts.len());
        let ae = &style.char_model('æ').expect("æ").variants[0];
        let a = &style.char_model('a').expect("a").variants[0];
        assert!(ae.mean_shape_width() > 1.5 * a.mean_shape_width());
    }

    #[test]
    fn nfd_text_is_written_as_its_precomposed_letters() {
        let style = crate::style::builtin::style().expect("print");
        let opts = crate::synth::WriteOptions {
            seed: 4,
            page: Default::default(),
        };
        let nfc = crate::synth::write("Zoë Müller", &style, None, &opts).expect("nfc");
        let nfd =
            crate::synth::write("Zoe\u{308} Mu\u{308}ller", &style, None, &opts).expect("nfd");
        assert_eq!(nfc, nfd);
        assert!(crate::synth::page::missing_chars("Mu\u{308}ller", &style).is_empty());
    }
}
