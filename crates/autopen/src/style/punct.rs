//! Punctuation that reads (issue 27, item 3): the marks of a hand sized and placed by its own
//! lines, whoever wrote them.
//!
//! A writer's marks are few and small, and the lines they were cut from say little about
//! where they stood: the printed hand's writer left a `?` as a short hook high above a
//! floating dot (read "7."), brackets twice the capital height that hang into the next line,
//! a colon whose upper dot is a tick at the x-height line (beside an apostrophe it reads as
//! `"`), and apostrophes half-way down the capitals. A hand that borrows those marks
//! ([`super::borrow`]) scales them by its capitals and carries the faults along; a writer
//! whose marks were written alone (the ostrowski hand) has them placed on a guessed
//! baseline, apostrophes and quotes at the foot of the line.
//!
//! So every mark of a style is refitted at load, component by component, in the hand's
//! upright frame (its slant taken out, then put back), to positions measured from the
//! hand's own letters ([`super::borrow::proportions`]): brackets from just above the cap
//! height to most of the descender depth; the body of `?` and `!` from the cap height down
//! to a gap above a dot on the baseline, the dot under the body's foot; a colon's dots on
//! the baseline and below the x-height line; a comma hanging from just above the baseline;
//! apostrophes and quotes hanging from the cap height. The shapes stay the writer's (each
//! piece is only scaled and moved), and their variation too, less what only moved its
//! pieces about (the noise of the baselines the samples were cut from), and bounded: a
//! mark varies in shape, not in where it stands. One letter is fitted too: a lower-case
//! `k` whose arm rises to the top of its stem reads as a capital ([`fit_k`]).
//!
//! Fitting is idempotent (positions are absolute, not relative to where the mark was), so a
//! style may be fitted again after borrowing without drifting.

use super::model::Variant;
use super::{Style, borrow};
use crate::geom::polyline::bounds;
use crate::geom::{BSpline, Point, Rect};

/// The marks fitted here.
pub const FITTED: &str = "()[]{}?!:;.,'\"";

/// How far a bracket rises above the cap height, x-heights.
const BRACKET_OVER_CAP: f64 = 0.05;
/// How much of the hand's descender depth a bracket reaches below the baseline.
const BRACKET_DEPTH: f64 = 0.8;
/// Height of the foot of the body of `?` and `!` above the baseline, x-heights: the gap
/// above the dot that makes the two read as one mark, not as "7." or "l.".
const STOP_BODY_FOOT: f64 = 0.4;
/// Largest extent of a dot (of `. : ; ? !`), x-heights: beyond it a dot reads as a tick.
const DOT_MAX: f64 = 0.16;
/// Height above the baseline of the foot of a dot.
const DOT_FOOT: f64 = 0.01;
/// Height above the baseline of the centre of a colon's (or semicolon's) upper dot.
const UPPER_DOT: f64 = 0.78;
/// Height above the baseline of the top of a comma (or of a semicolon's tail).
const COMMA_TOP: f64 = 0.2;
/// Longest comma, x-heights.
const COMMA_MAX: f64 = 0.7;
/// Shortest and longest apostrophe (and quote tick), x-heights.
const TICK_LEN: (f64, f64) = (0.22, 0.5);
/// Least room between the two ticks of a double quote, x-heights: closer, they read as one.
const QUOTE_GAP: f64 = 0.12;

/// The lines of a hand marks are placed by (x-heights above the baseline) and its slant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lines {
    /// Height of capitals.
    pub cap: f64,
    /// Depth of descenders.
    pub descender: f64,
    /// Tangent of the slant (the top leans right by `tan` per unit of height).
    pub tan: f64,
}

impl Lines {
    /// The lines of a style, measured on its own letters ([`borrow::proportions`]), else
    /// its layout's figures; bounded to what hands do.
    pub fn of(style: &Style) -> Lines {
        let p = borrow::proportions(style);
        let l = &style.layout;
        let or = |v: Option<f64>, dflt: f64| v.filter(|x| x.is_finite()).unwrap_or(dflt);
        Lines {
            cap: or(p.capital, l.capital).clamp(1.1, 2.5),
            descender: or(p.descender, l.descender).clamp(0.4, 1.6),
            tan: l.slant_deg.to_radians().tan(),
        }
    }

    /// A point of the style in the upright frame (y down, as in the style).
    fn up(&self, p: Point) -> Point {
        Point::new(p.x + p.y * self.tan, p.y)
    }

    /// A point of the upright frame in the style's.
    fn down(&self, p: Point) -> Point {
        Point::new(p.x - p.y * self.tan, p.y)
    }
}

/// An axis-aligned map of the upright frame: `to + k ∘ (p − from)`, then the curl.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Move {
    from: Point,
    to: Point,
    kx: f64,
    ky: f64,
    curl: Option<Curl>,
}

/// The lower part of a stroke drawn in towards `x`, from not at all at `mid` to wholly at
/// `foot` (both y, upright frame), easing out: what turns the foot of a question mark's
/// hook into a short stem under its middle, where a reader looks for it (a hook that ends
/// in a straight diagonal at its lower left reads 7).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Curl {
    mid: f64,
    foot: f64,
    x: f64,
}

impl Move {
    const NONE: Move = Move {
        from: Point::ZERO,
        to: Point::ZERO,
        kx: 1.0,
        ky: 1.0,
        curl: None,
    };

    fn apply(&self, p: Point) -> Point {
        let d = p - self.from;
        let q = Point::new(self.to.x + d.x * self.kx, self.to.y + d.y * self.ky);
        match self.curl {
            Some(c) if q.y > c.mid && c.foot > c.mid => {
                let t = ((q.y - c.mid) / (c.foot - c.mid)).min(1.0);
                Point::new(q.x + (c.x - q.x) * t * (2.0 - t), q.y)
            }
            _ => q,
        }
    }

    /// The move that scales box `b` by `k` about its top-left corner and puts that corner
    /// at `(b.min.x + dx, top)` (heights above the baseline are negative y).
    fn hang(b: &Rect, k: f64, top: f64, dx: f64) -> Move {
        let c = b.center().x;
        Move {
            from: Point::new(c, b.min.y),
            to: Point::new(c + dx, -top),
            kx: k,
            ky: k,
            curl: None,
        }
    }

    /// The move that scales box `b` by `k` about its centre and puts its foot at `foot`
    /// above the baseline, its centre at `x` (or where it was).
    fn stand(b: &Rect, k: f64, foot: f64, x: Option<f64>) -> Move {
        let c = b.center();
        let half = 0.5 * b.height() * k;
        Move {
            from: c,
            to: Point::new(x.unwrap_or(c.x), -foot - half),
            kx: k,
            ky: k,
            curl: None,
        }
    }
}

/// The ink box of every component of a variant's mean shape, upright.
fn component_boxes(v: &Variant, lines: &Lines) -> Vec<(Rect, Vec<Point>)> {
    let mean = v.mean_control_points();
    (0..v.ctrl_counts.len())
        .map(|c| {
            let pts: Vec<Point> = BSpline::new(mean[v.component_range(c)].to_vec())
                .sample_step(0.03)
                .iter()
                .map(|&p| lines.up(p))
                .collect();
            (bounds(&pts), pts)
        })
        .collect()
}

/// The box of several components together.
fn union(boxes: &[(Rect, Vec<Point>)], of: &[usize]) -> Rect {
    bounds(of.iter().flat_map(|&c| boxes[c].1.iter()))
}

/// The scale that brings a dot of box `b` to at most [`DOT_MAX`].
fn dot_scale(b: &Rect) -> f64 {
    let size = b.width().max(b.height());
    if size > DOT_MAX { DOT_MAX / size } else { 1.0 }
}

/// The components of a stop mark (`? ! : ;`) from the bottom: the index of the lowest
/// (by its top), then the others.
fn lowest_first(boxes: &[(Rect, Vec<Point>)]) -> (usize, Vec<usize>) {
    let low = (0..boxes.len())
        .max_by(|&a, &b| boxes[a].0.min.y.total_cmp(&boxes[b].0.min.y))
        .unwrap_or(0);
    (low, (0..boxes.len()).filter(|&c| c != low).collect())
}

/// Where each component of a variant of mark `c` goes (None: a form this does not know,
/// left as it is).
fn plan(c: char, boxes: &[(Rect, Vec<Point>)], lines: &Lines) -> Option<Vec<Move>> {
    let all: Vec<usize> = (0..boxes.len()).collect();
    let whole = union(boxes, &all);
    if whole.is_empty() {
        return None;
    }
    match c {
        '(' | ')' | '[' | ']' | '{' | '}' => {
            let (top, bottom) = (
                lines.cap + BRACKET_OVER_CAP,
                -BRACKET_DEPTH * lines.descender,
            );
            let k = (top - bottom) / whole.height().max(0.1);
            Some(vec![Move::hang(&whole, k, top, 0.0); boxes.len()])
        }
        '?' | '!' => Some(stop_plan(c == '?', boxes, lines)),
        ':' | ';' if boxes.len() == 2 => Some(colon_plan(c, boxes)),
        '.' => Some(vec![
            Move::stand(&whole, dot_scale(&whole), DOT_FOOT, None);
            boxes.len()
        ]),
        ',' => {
            let k = (COMMA_MAX / whole.height().max(0.01)).min(1.0);
            Some(vec![Move::hang(&whole, k, COMMA_TOP, 0.0); boxes.len()])
        }
        '\'' | '"' => Some(quote_plan(boxes, lines)),
        _ => None,
    }
}

/// `?` and `!`: the body from the cap height to [`STOP_BODY_FOOT`], the dot (the lowest
/// component, when it is small) on the baseline under the body's foot, which for a `hook`
/// (`?`) is curled under its middle ([`Curl`]); a mark written in one stroke stands from
/// the baseline to the cap height.
fn stop_plan(hook: bool, boxes: &[(Rect, Vec<Point>)], lines: &Lines) -> Vec<Move> {
    let (dot, body) = lowest_first(boxes);
    let small = boxes[dot].0.width().max(boxes[dot].0.height()) < 0.4;
    if boxes.len() < 2 || !small {
        let all: Vec<usize> = (0..boxes.len()).collect();
        let b = union(boxes, &all);
        let k = lines.cap / b.height().max(0.1);
        return vec![Move::hang(&b, k, lines.cap, 0.0); boxes.len()];
    }
    let b = union(boxes, &body);
    let k = (lines.cap - STOP_BODY_FOOT) / b.height().max(0.1);
    let mut body_move = Move::hang(&b, k, lines.cap, 0.0);
    // The body's foot: its lowest point once moved.
    let moved: Vec<Point> = body
        .iter()
        .flat_map(|&c| boxes[c].1.iter())
        .map(|&p| body_move.apply(p))
        .collect();
    let foot = moved
        .iter()
        .copied()
        .max_by(|a, b| a.y.total_cmp(&b.y))
        .unwrap_or(b.center());
    let mut under = foot.x;
    if hook {
        let middle = bounds(&moved).center().x;
        body_move.curl = Some(Curl {
            mid: -0.5 * (lines.cap + STOP_BODY_FOOT),
            foot: foot.y,
            x: middle,
        });
        under = middle;
    }
    let d = &boxes[dot].0;
    let dot_move = Move::stand(d, dot_scale(d), DOT_FOOT, Some(under));
    (0..boxes.len())
        .map(|c| if c == dot { dot_move } else { body_move })
        .collect()
}

/// `:` and `;`: the upper dot below the x-height line; the lower a dot on the baseline
/// (`:`) or a comma hanging from just above it (`;`), the upper dot over the lower part
/// along the slant (the writers' offsets of the two are their samples' accidents: an
/// upper dot a stroke to the left lands in the letter before).
fn colon_plan(c: char, boxes: &[(Rect, Vec<Point>)]) -> Vec<Move> {
    let (low, rest) = lowest_first(boxes);
    let up = rest[0];
    let u = &boxes[up].0;
    let ku = dot_scale(u);
    let l = &boxes[low].0;
    let upper = Move::stand(u, ku, UPPER_DOT - 0.5 * u.height() * ku, Some(l.center().x));
    let lower = if c == ':' {
        Move::stand(l, dot_scale(l), DOT_FOOT, None)
    } else {
        let k = (COMMA_MAX / l.height().max(0.01)).min(1.0);
        Move::hang(l, k, COMMA_TOP, 0.0)
    };
    (0..boxes.len())
        .map(|i| if i == low { lower } else { upper })
        .collect()
}

/// `'` and `"`: every tick hanging from the cap height, its length within [`TICK_LEN`];
/// the ticks of a double quote at least [`QUOTE_GAP`] apart.
fn quote_plan(boxes: &[(Rect, Vec<Point>)], lines: &Lines) -> Vec<Move> {
    let mut order: Vec<usize> = (0..boxes.len()).collect();
    order.sort_by(|&a, &b| boxes[a].0.min.x.total_cmp(&boxes[b].0.min.x));
    let mut moves = vec![Move::NONE; boxes.len()];
    let mut right_edge = f64::NEG_INFINITY;
    for c in order {
        let b = &boxes[c].0;
        let h = b.height();
        let k = if h < 0.05 {
            1.0
        } else {
            h.clamp(TICK_LEN.0, TICK_LEN.1) / h
        };
        let left = b.center().x - 0.5 * b.width() * k;
        let dx = (right_edge + QUOTE_GAP - left).max(0.0);
        moves[c] = Move::hang(b, k, lines.cap, dx);
        right_edge = left + dx + b.width() * k;
    }
    moves
}

/// A variant with its components moved by `moves` (upright frame): the mean exactly
/// (folded into the reference), the modes by each move's scale, less what moves a whole
/// component, and bounded ([`bound_spread`]); padding rescaled with the width.
fn moved(v: &Variant, moves: &[Move], lines: &Lines) -> Variant {
    let mut out = mapped(v, &|c, p| moves[c].apply(p), lines, true);
    bound_spread(&mut out);
    out
}

/// A variant mapped component by component through `f(component, point)` (upright
/// frame): its mean shape exactly (folded into the reference), its modes by `f`'s local
/// derivative (less what moves a whole component, with `pin`); padding rescaled with the
/// width.
fn mapped(v: &Variant, f: &dyn Fn(usize, Point) -> Point, lines: &Lines, pin: bool) -> Variant {
    let mean = v.mean_control_points();
    let mut out = v.clone();
    let comp_of: Vec<usize> = (0..v.ctrl_counts.len())
        .flat_map(|c| std::iter::repeat_n(c, v.ctrl_counts[c]))
        .collect();
    let map = |c: usize, p: Point| lines.down(f(c, lines.up(p)));
    out.reference = mean
        .iter()
        .zip(&comp_of)
        .map(|(&p, &c)| map(c, p))
        .collect();
    out.mean = vec![0.0; v.mean.len()];
    let h = 1e-4;
    for mode in &mut out.modes {
        for (i, &c) in comp_of.iter().enumerate() {
            let d = Point::new(mode[2 * i], mode[2 * i + 1]);
            let n = d.norm();
            let m = if n < 1e-12 {
                Point::ZERO
            } else {
                (map(c, mean[i] + d / n * h) - map(c, mean[i])) / h * n
            };
            mode[2 * i] = m.x;
            mode[2 * i + 1] = m.y;
        }
        if pin {
            pin_places(mode, v);
        }
    }
    let width_before = v.mean_shape_width();
    if width_before > 1e-9 {
        out.padding = v.padding * out.mean_shape_width() / width_before;
    }
    super::compose::renormalized(out)
}

/// Take out of a mode what moves each component of `v` as a whole (the mean displacement
/// of its control points): a dot drifting off its stem, a tick up the line.
fn pin_places(mode: &mut [f64], v: &Variant) {
    for c in 0..v.ctrl_counts.len() {
        let r = v.component_range(c);
        let n = r.len().max(1) as f64;
        for axis in 0..2 {
            let t: f64 = r.clone().map(|i| mode[2 * i + axis]).sum::<f64>() / n;
            for i in r.clone() {
                mode[2 * i + axis] -= t;
            }
        }
    }
}

/// Most one standard deviation of a mark's mode may move any of its control points,
/// x-heights. A mark written two or three times has modes that are mostly the accidents
/// of those samples (a bracket of one sample half as long as the other's); beyond this
/// a new mark no longer stands where it was fitted.
const MARK_SD_MAX: f64 = 0.1;

/// Shrink every mode of `v` whose standard deviation moves a control point by more than
/// [`MARK_SD_MAX`] to that (its variance and the instances' coordinates alike).
fn bound_spread(v: &mut Variant) {
    for j in 0..v.modes.len() {
        let reach = v.modes[j].iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let sd = v.variances[j].max(0.0).sqrt() * reach;
        if sd > MARK_SD_MAX {
            let f = MARK_SD_MAX / sd;
            v.variances[j] *= f * f;
            for c in &mut v.coords {
                if let Some(a) = c.get_mut(j) {
                    *a *= f;
                }
            }
        }
    }
}

/// Highest a lower-case k's arm may reach, x-heights: an arm that rises to the top of the
/// stem makes the k a capital K (the printed hand's writer wrote it so).
const K_ARM_TOP: f64 = 1.15;
/// Height below which a k's arm is left alone (its junction with the stem and its leg).
const K_ARM_FROM: f64 = 0.55;

/// A k whose arm (a component beside its stem, the tallest) rises above [`K_ARM_TOP`], with
/// the arm's part above [`K_ARM_FROM`] lowered to it (None when the k reads as one already,
/// or is written in one stroke).
fn fit_k(v: &Variant, lines: &Lines) -> Option<Variant> {
    let boxes = component_boxes(v, lines);
    let stem =
        (0..boxes.len()).max_by(|&a, &b| boxes[a].0.height().total_cmp(&boxes[b].0.height()))?;
    let squash: Vec<Option<f64>> = (0..boxes.len())
        .map(|c| {
            let top = -boxes[c].0.min.y;
            (c != stem && top > K_ARM_TOP).then(|| (K_ARM_TOP - K_ARM_FROM) / (top - K_ARM_FROM))
        })
        .collect();
    if squash.iter().all(Option::is_none) {
        return None;
    }
    let f = |c: usize, p: Point| match squash[c] {
        Some(s) if -p.y > K_ARM_FROM => Point::new(p.x, -K_ARM_FROM + (p.y + K_ARM_FROM) * s),
        _ => p,
    };
    Some(mapped(v, &f, lines, false))
}

/// Fit every mark of [`FITTED`] the style has to its lines ([`Lines::of`]), and bring a
/// k's arm down to the x-height ([`fit_k`]); the characters changed. Variants of a form
/// the fitting does not know are kept as they are.
pub fn fit(style: &mut Style) -> Vec<char> {
    let lines = Lines::of(style);
    let mut done = Vec::new();
    for c in FITTED.chars().chain(['k']) {
        let Some(model) = style.chars.get_mut(&*c.to_string()) else {
            continue;
        };
        let mut any = false;
        for v in &mut model.variants {
            let fitted = if c == 'k' {
                fit_k(v, &lines)
            } else {
                let boxes = component_boxes(v, &lines);
                plan(c, &boxes, &lines).map(|moves| moved(v, &moves, &lines))
            };
            if let Some(f) = fitted {
                *v = f;
                any = true;
            }
        }
        if any {
            done.push(c);
        }
    }
    done
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::glyph::{Use, sample};
    use rand::SeedableRng;

    /// Per component of `n` new glyphs of `c`, its upright box (heights above the
    /// baseline: `min.y` is minus the top).
    fn sampled_boxes(style: &Style, c: char, n: u64) -> Vec<Vec<Rect>> {
        let lines = Lines::of(style);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        (0..n)
            .filter_map(|_| {
                let g = sample(style, c, Use::InWord, &mut rng)?;
                let v = &style.char_model(c)?.variants[g.variant];
                Some(
                    g.splines(v)
                        .iter()
                        .map(|s| {
                            let pts: Vec<Point> =
                                s.sample_step(0.03).iter().map(|&p| lines.up(p)).collect();
                            bounds(&pts)
                        })
                        .collect(),
                )
            })
            .collect()
    }

    fn hands() -> Vec<(&'static str, Style)> {
        crate::style::builtin::all().expect("the built-in hands")
    }

    #[test]
    fn brackets_reach_from_the_cap_height_to_the_descenders_in_every_hand() {
        for (name, style) in hands() {
            let lines = Lines::of(&style);
            for c in ['(', ')'] {
                for comps in sampled_boxes(&style, c, 60) {
                    let b = comps.iter().fold(Rect::EMPTY, |a, r| a.union(r));
                    let (top, bottom) = (-b.min.y, b.max.y);
                    assert!(
                        (top - lines.cap).abs() < 0.3,
                        "{name} {c}: top {top:.2}, cap {:.2}",
                        lines.cap
                    );
                    assert!(
                        bottom > 0.45 * lines.descender && bottom < lines.descender + 0.15,
                        "{name} {c}: bottom {bottom:.2}, descender {:.2}",
                        lines.descender
                    );
                }
            }
        }
    }

    #[test]
    fn a_question_mark_is_a_tall_hook_over_a_dot_on_the_baseline_in_every_hand() {
        for (name, style) in hands() {
            let lines = Lines::of(&style);
            for c in ['?', '!'] {
                for comps in sampled_boxes(&style, c, 60) {
                    assert_eq!(comps.len(), 2, "{name} {c}: body and dot");
                    let (dot, body) = if comps[0].min.y > comps[1].min.y {
                        (comps[0], comps[1])
                    } else {
                        (comps[1], comps[0])
                    };
                    let (top, foot) = (-body.min.y, -body.max.y);
                    assert!((top - lines.cap).abs() < 0.25, "{name} {c}: top {top:.2}");
                    assert!(top - foot > 0.6, "{name} {c}: body {foot:.2}..{top:.2}");
                    // The dot sits on the baseline, apart from the body, under it.
                    assert!(dot.max.y.abs() < 0.12, "{name} {c}: dot {dot:?}");
                    assert!(dot.width().max(dot.height()) < 0.25, "{name} {c}: {dot:?}");
                    let gap = foot + dot.min.y;
                    assert!(gap > 0.12 && gap < 0.55, "{name} {c}: gap {gap:.2}");
                    let under =
                        dot.center().x >= body.min.x - 0.1 && dot.center().x <= body.max.x + 0.1;
                    assert!(under, "{name} {c}: dot {dot:?} body {body:?}");
                }
            }
        }
    }

    #[test]
    fn colons_have_dots_and_quotes_hang_from_the_cap_height_in_every_hand() {
        for (name, style) in hands() {
            let lines = Lines::of(&style);
            for comps in sampled_boxes(&style, ':', 40) {
                let mut tops: Vec<f64> = comps.iter().map(|b| -b.min.y).collect();
                tops.sort_by(f64::total_cmp);
                assert_eq!(tops.len(), 2, "{name}");
                assert!(tops[0] < 0.25, "{name}: lower dot reaches {:.2}", tops[0]);
                // The upper dot stays below the x-height line: not an apostrophe.
                assert!(tops[1] > 0.6 && tops[1] < 0.98, "{name}: {:.2}", tops[1]);
                assert!(comps.iter().all(|b| b.height() < 0.25), "{name}: {comps:?}");
            }
            for c in ['\'', '"'] {
                for comps in sampled_boxes(&style, c, 40) {
                    for b in &comps {
                        let top = -b.min.y;
                        assert!((top - lines.cap).abs() < 0.2, "{name} {c}: top {top:.2}");
                        assert!(-b.max.y > 0.55 * lines.cap, "{name} {c}: {b:?}");
                    }
                    if let [a, b] = comps[..] {
                        let gap = b.min.x.max(a.min.x) - a.max.x.min(b.max.x);
                        assert!(gap > 0.03, "{name}: the ticks of \" {a:?} {b:?}");
                    }
                }
            }
            for comps in sampled_boxes(&style, ',', 40) {
                let b = comps[0];
                assert!(-b.min.y < 0.35 && b.max.y > 0.1, "{name}: comma {b:?}");
            }
        }
    }

    #[test]
    fn fitting_again_changes_nothing() {
        let style = crate::style::builtin::load("cursive").expect("cursive");
        let mut again = style.clone();
        fit(&mut again);
        for c in FITTED.chars() {
            let (Some(a), Some(b)) = (style.char_model(c), again.char_model(c)) else {
                continue;
            };
            for (va, vb) in a.variants.iter().zip(&b.variants) {
                for (p, q) in va.reference.iter().zip(&vb.reference) {
                    // Exactly, but for the curl of a question mark's foot (which moves the
                    // middle it curls to a little).
                    assert!(p.dist2(*q) < 1e-4, "{c}: {p:?} {q:?}");
                }
            }
        }
    }

    #[test]
    fn a_style_whose_marks_were_cut_off_their_lines_gets_them_back() {
        // A trained style's marks where its samples' baselines put them: an apostrophe at
        // the foot of the line, brackets a line too low, a question mark's dot floating.
        let mut style = crate::style::builtin::load("print").expect("print");
        let shift = |style: &mut Style, c: char, dy: f64| {
            if let Some(m) = style.chars.get_mut(&*c.to_string()) {
                for v in &mut m.variants {
                    v.reference.iter_mut().for_each(|p| p.y += dy);
                }
            }
        };
        shift(&mut style, '\'', 1.2);
        shift(&mut style, '(', 0.8);
        shift(&mut style, '?', -0.5);
        let fitted = fit(&mut style);
        assert!(fitted.contains(&'\'') && fitted.contains(&'(') && fitted.contains(&'?'));
        let lines = Lines::of(&style);
        let b = sampled_boxes(&style, '\'', 20);
        assert!(
            b.iter().all(|c| (-c[0].min.y - lines.cap).abs() < 0.2),
            "{b:?}"
        );
        let b = sampled_boxes(&style, '(', 20);
        assert!(
            b.iter().all(|c| (-c[0].min.y - lines.cap).abs() < 0.3),
            "{b:?}"
        );
        let b = sampled_boxes(&style, '?', 20);
        assert!(
            b.iter().all(|c| c.iter().any(|r| r.max.y.abs() < 0.12)),
            "{b:?}"
        );
    }

    #[test]
    fn a_small_k_keeps_its_arm_below_the_ascenders_in_every_hand() {
        for (name, style) in hands() {
            for comps in sampled_boxes(&style, 'k', 40) {
                let stem = comps
                    .iter()
                    .max_by(|a, b| a.height().total_cmp(&b.height()))
                    .copied()
                    .unwrap_or(Rect::EMPTY);
                for b in comps.iter().filter(|b| **b != stem) {
                    assert!(
                        -b.min.y < K_ARM_TOP + 0.25,
                        "{name}: arm {b:?}, stem {stem:?}"
                    );
                }
            }
        }
    }
}
