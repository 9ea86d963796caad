//! Words: sample each character, decide joins and give joined letters the forms the writer
//! joins with, optimize the joins (Eq. 8), place the letters, and trace the pen path (style
//! units: baseline y = 0, x-height 1, y down, the word starting at x = 0).

use super::glyph::{Glyph, Use, is_modelled, sample, sample_variant};
use super::join::{JoinTarget, bend_to_meet, close_join, main_last_component, optimize};
use crate::geom::bspline::end_leg;
use crate::geom::{Point, Rect};
use crate::style::Style;
use crate::style::joins::{JoinSample, pair_key};
use crate::style::model::Variant;
use rand::{Rng, RngExt};
use rand_distr::{Distribution, Normal};

/// Whether adjacent letters are joined.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CursiveMode {
    /// Join with the writer's cursive probability for each pair.
    #[default]
    Auto,
    /// Never join (print every letter separately).
    Never,
    /// Join every pair of letters.
    Always,
}

/// Spacing of the sampled curves, in x-heights.
const CURVE_STEP: f64 = 0.04;

/// The smallest gap between the boxes of unjoined neighbours, x-heights: boxes may overlap
/// (a t's bar over its neighbour), letters may not run into each other.
const MIN_GAP: f64 = -0.15;

/// The least gap between the boxes of a mark and its neighbour, x-heights: a mark that
/// overlaps its neighbour merges with it (`:` and `'` read as `"`, `."` as `:`).
const MARK_GAP_MIN: f64 = 0.06;

/// How much more than the writer's mean letter gap a mark may stand from its neighbour,
/// x-heights: a comma or a bracket belongs to its word (a gap beside it of a word space
/// reads as a mark standing alone).
const MARK_GAP_OVER: f64 = 0.1;

/// Whether a character is a mark (punctuation or a symbol), spaced by [`mark_gap`].
fn is_mark(c: char) -> bool {
    !c.is_alphanumeric() && !c.is_whitespace()
}

/// The gap beside a mark: the writer's gap `g` (with its bearings and noise), kept between
/// [`MARK_GAP_MIN`] and the writer's mean letter gap `mean` plus [`MARK_GAP_OVER`].
fn mark_gap(g: f64, mean: f64) -> f64 {
    g.clamp(MARK_GAP_MIN, mean.max(MARK_GAP_MIN) + MARK_GAP_OVER)
}

/// How far a joining stroke stretches or shrinks horizontally to put the next letter at the
/// writer's joined gap, as a share of its length. Mean word chamfer to the writers' held-out
/// words over seeds 1–10, summed over the 10 kai writers (with half the gap noise), for 0
/// (placed by the stroke alone), 0.5, 1 and 3: 1.855, 1.830, 1.827, 1.825; 0.5 bends no
/// more than the vertical closure does ([`super::join::LIGATURE_BEND`]) and keeps the
/// junction turns' bound.
const JOIN_STRETCH: f64 = 0.5;

/// Deviation of the gap between unjoined letters, as a share of the writer's measured one
/// (which includes the segmentation's noise and the word-to-word differences the rest of
/// the synthesis already varies). Summed chamfer as for [`JOIN_STRETCH`], for 0.5, 0.25 and
/// 0: 1.830, 1.812, 1.806; without any, the spacing of a pair would repeat exactly.
const GAP_NOISE: f64 = 0.25;

/// A run of points of one stroke: `(stroke, first, last)`, inclusive.
pub type Piece = (usize, usize, usize);

/// A word traced in style units.
#[derive(Clone, Debug, Default)]
pub struct WordShape {
    /// Pen-down strokes in writing order.
    pub strokes: Vec<Vec<Point>>,
    /// For each character of the word, its pieces.
    pub chars: Vec<Vec<Piece>>,
    /// For each joined pair (by the position of its first character), the ligature's piece.
    pub ligatures: Vec<(usize, Piece)>,
    /// For each adjacent pair, whether it was joined.
    pub joined: Vec<bool>,
    /// For each character of the word, the variant of its model it was written with (`None`
    /// when the style lacks it).
    pub variants: Vec<Option<usize>>,
    /// The bounding box.
    pub bounds: Rect,
}

/// A character to write and the style that provides it.
#[derive(Clone, Copy, Debug)]
pub struct Letter<'a> {
    /// The character.
    pub ch: char,
    /// The style it comes from (the writer's, or the fallback).
    pub style: &'a Style,
    /// True when it comes from the writer's own style.
    pub own: bool,
}

/// One placed glyph with its curves.
struct Placed {
    curves: Vec<Vec<Point>>,
    delayed: Vec<bool>,
    main_last: usize,
    /// The variant's padding ([`crate::style::model::Variant::padding`]): half of it on
    /// each side brings the shape's box to the width of the writer's real letters, between
    /// whose boxes the gaps were measured.
    padding: f64,
    /// The width of the variant's mean shape, against which the writer's gaps give way to
    /// a letter sampled wider ([`crate::style::layout::GapCompensation`]); not measured for
    /// a writer whose gaps do not give way.
    mean_width: Option<f64>,
}

/// Where the learned joins of a pair come from ([`joins_for`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JoinSource {
    /// The pair's own joins: their variants are both letters' forms.
    Pair,
    /// Joins from the first letter to letters of the second's start group: their first
    /// variants and β are the first letter's.
    SameFirst,
    /// Joins between other letters of the same finish and start groups.
    Groups,
}

impl JoinSource {
    /// Whether the joins start from the first letter itself (so that their variants and β
    /// are its own).
    pub fn own_first(self) -> bool {
        self != JoinSource::Groups
    }
}

/// The learned joins to use for `a → b`: the pair's own, else joins from `a` to letters that
/// start in `b`'s start group, else joins between the same finish and start groups; with
/// where they came from.
pub fn joins_for(style: &Style, a: char, b: char) -> (Vec<&JoinSample>, JoinSource) {
    if let Some(j) = style.joins.get(&pair_key(a, b))
        && !j.is_empty()
    {
        return (j.iter().collect(), JoinSource::Pair);
    }
    let c = &style.cursive;
    let fa = c.finish(a);
    let mut same_first = Vec::new();
    let mut same_groups = Vec::new();
    let candidates = c.start(b).and_then(|sb| style.joins_by_start().get(&sb));
    for (x, fx, key) in candidates.into_iter().flatten() {
        let Some(samples) = style.joins.get(key) else {
            continue;
        };
        if *x == a {
            same_first.extend(samples.iter());
        } else if fa.is_some() && *fx == fa {
            same_groups.extend(samples.iter());
        }
    }
    if same_first.is_empty() {
        (same_groups, JoinSource::Groups)
    } else {
        (same_first, JoinSource::SameFirst)
    }
}

/// Decide whether to join `a` to `b`.
fn decide_join<R: Rng + ?Sized>(
    style: &Style,
    a: char,
    b: char,
    mode: CursiveMode,
    rng: &mut R,
) -> bool {
    if !(a.is_alphabetic() && b.is_alphabetic()) {
        return false;
    }
    match mode {
        CursiveMode::Never => false,
        CursiveMode::Always => true,
        CursiveMode::Auto => {
            let (p, _) = style.cursive.probability(a, b);
            rng.random_bool(p.clamp(0.0, 1.0))
        }
    }
}

/// Trace a word.
pub fn compose<R: Rng + ?Sized>(
    letters: &[Letter<'_>],
    mode: CursiveMode,
    rng: &mut R,
) -> WordShape {
    compose_with(letters, mode, true, rng)
}

/// Trace a word; with `optimize_joins` off, joined letters are pasted as sampled (in the forms
/// the writer joins with, but without Eq. 8) and the learned ligature is drawn unbent between
/// them, whether or not it meets the next letter: the naive concatenation the paper's Fig. 6e
/// shows, kept for comparisons.
pub fn compose_with<R: Rng + ?Sized>(
    letters: &[Letter<'_>],
    mode: CursiveMode,
    optimize_joins: bool,
    rng: &mut R,
) -> WordShape {
    let usage = if letters.len() > 1 {
        Use::InWord
    } else {
        Use::Alone
    };
    // 1. A new shape for every character (Eq. 6).
    let mut glyphs: Vec<Option<Glyph>> = letters
        .iter()
        .map(|l| sample(l.style, l.ch, usage, rng))
        .collect();
    // 2. Joins, decided per pair, and the forms of joined letters.
    let mut joined = decide_joins(letters, &glyphs, mode, rng);
    let learned: Vec<(Vec<&JoinSample>, JoinSource)> = (0..joined.len())
        .map(|p| {
            if joined[p] {
                joins_for(letters[p].style, letters[p].ch, letters[p + 1].ch)
            } else {
                (Vec::new(), JoinSource::Groups)
            }
        })
        .collect();
    let join_of_pair = join_forms(letters, &joined, &learned, &mut glyphs, rng);
    // 3. Each joined letter fitted to its successor (Eq. 8), with its joining stroke.
    let mut joins = Joins {
        letters,
        learned: &learned,
        join_of_pair: &join_of_pair,
        optimize: optimize_joins,
    };
    let meant = joined.clone();
    let mut ligature = joins.fit(&mut glyphs, &mut joined, rng);
    // 4. Curves of every glyph; 5. where each goes; 6. the pen path.
    let placed: Vec<Option<Placed>> = letters
        .iter()
        .zip(&glyphs)
        .map(|(l, g)| placed_glyph(l, g.as_ref()?))
        .collect();
    let offsets = place_letters(letters, &placed, &joined, &meant, &mut ligature, rng);
    let variants = glyphs
        .iter()
        .map(|g| g.as_ref().map(|g| g.variant))
        .collect();
    trace(
        &placed,
        &offsets,
        &joined,
        &ligature,
        optimize_joins,
        variants,
    )
}

/// Which neighbours are joined: both letters the writer's own (not borrowed or from another
/// style), both sampled, and the pair drawn with the writer's probability (or as `mode`
/// says).
fn decide_joins<R: Rng + ?Sized>(
    letters: &[Letter<'_>],
    glyphs: &[Option<Glyph>],
    mode: CursiveMode,
    rng: &mut R,
) -> Vec<bool> {
    (0..letters.len().saturating_sub(1))
        .map(|p| {
            let (a, b) = (&letters[p], &letters[p + 1]);
            a.own
                && b.own
                && glyphs[p].is_some()
                && glyphs[p + 1].is_some()
                && decide_join(a.style, a.ch, b.ch, mode, rng)
        })
        .collect()
}

/// Most a join may leave any control point of its first letter away from both the shape
/// it was sampled with and the form Eq. 8's data term pulls it to (the writer's joined
/// instances), x-heights: what Eq. 8's change of shape parameters and the part of the
/// closure the joining stroke cannot take forced on it. A writer lifts the pen rather than
/// squash a letter into the next one's start (a t whose bar is pulled down to the foot of
/// the next t reads as an x); beyond it the pair is written apart. Mean word chamfer to the
/// writers' held-out words over seeds 1–10, summed over the 10 kai writers, for no limit,
/// 0.4 and 0.5: 1.805, 1.780, 1.782; the cursive hand's error rate on the legibility
/// benchmark (3 seeds): 65%, 42%, 49%. The distance from the sample alone (which refuses
/// joins that move a letter to the writer's joined form) read no better and scored
/// 1.780–1.792; from the data term's form alone, 1.777–1.795.
pub const MAX_JOIN_DEFORMATION: f64 = 0.4;

/// What fitting the joins of a word needs besides the glyphs.
struct Joins<'a, 's> {
    letters: &'a [Letter<'s>],
    learned: &'a [(Vec<&'s JoinSample>, JoinSource)],
    join_of_pair: &'a [Option<&'s JoinSample>],
    optimize: bool,
}

impl Joins<'_, '_> {
    /// Fit joined letters right to left, so that each is fitted to a final successor
    /// (Eq. 8), and return each pair's joining stroke (relative to where its first letter
    /// finishes). A join that would deform its first letter by more than
    /// [`MAX_JOIN_DEFORMATION`] is dropped: the pair is written apart.
    fn fit<R: Rng + ?Sized>(
        &mut self,
        glyphs: &mut [Option<Glyph>],
        joined: &mut [bool],
        rng: &mut R,
    ) -> Vec<Vec<Point>> {
        let mut ligature: Vec<Vec<Point>> = vec![Vec::new(); joined.len()];
        for p in (0..joined.len()).rev() {
            if !joined[p] {
                continue;
            }
            match self.fit_pair(p, glyphs, rng) {
                Some(lig) => ligature[p] = lig,
                None => joined[p] = false,
            }
        }
        ligature
    }

    /// Fit the first letter of joined pair `p` to the second; its joining stroke, or `None`
    /// when the pair cannot be joined (a letter missing, or the join would deform the first
    /// letter too much).
    fn fit_pair<R: Rng + ?Sized>(
        &self,
        p: usize,
        glyphs: &mut [Option<Glyph>],
        rng: &mut R,
    ) -> Option<Vec<Point>> {
        let style = self.letters[p].style;
        let (gi, gn) = (glyphs[p].as_ref()?, glyphs[p + 1].as_ref()?);
        let (Some(vi), Some(vn)) = (variant_of(style, gi), variant_of(style, gn)) else {
            // A variant the style does not have: joined as sampled.
            return Some(Vec::new());
        };
        let (samples, own_first) = (&self.learned[p].0, self.learned[p].1.own_first());
        let betas: Vec<&[f64]> = samples
            .iter()
            .filter(|s| own_first && s.variant == gi.variant && s.beta.len() == gi.alpha.len())
            .map(|s| s.beta.as_slice())
            .collect();
        let picked = self.join_of_pair[p].or_else(|| pick_ligature(samples, gi, own_first, rng));
        let path: Vec<Point> = match picked {
            Some(s) => s.path.clone(),
            None => vec![Point::ZERO, Point::new(0.05, 0.0)],
        };
        if !self.optimize {
            return Some(path);
        }
        let result = optimize(vi, &gi.alpha, &betas, join_target(vn, gn, &path));
        let mut ctrl = result.ctrl;
        let stroke = close_join(vi, &mut ctrl, &path, result.residual);
        // What the join forced on the letter: how far it now is from both the shape it was
        // sampled with and the form the data term pulls it to (the writer's joined
        // instances with the sample). Moving a letter to how the writer joins it is Eq. 8's
        // job, not a deformation.
        let from = |shape: &[Point]| {
            shape
                .iter()
                .zip(&ctrl)
                .map(|(a, b)| a.dist(*b))
                .fold(0.0, f64::max)
        };
        let moved = from(&gi.ctrl).min(from(&vi.control_points(&result.anchor)));
        if moved > MAX_JOIN_DEFORMATION {
            return None;
        }
        let g = glyphs[p].as_mut()?;
        g.alpha = result.alpha;
        g.ctrl = ctrl;
        Some(stroke)
    }
}

/// What a join asks of its first letter: to end at the height from which the joining
/// stroke `path` reaches the next letter's start, leaving in the stroke's direction (the
/// next letter's when the stroke is too short to have one).
fn join_target(vn: &Variant, gn: &Glyph, path: &[Point]) -> JoinTarget {
    let next_start_comp = vn.splines(&gn.ctrl);
    let next_start = next_start_comp
        .first()
        .and_then(|s| s.ctrl.first().copied())
        .unwrap_or_default();
    let next_dir = next_start_comp
        .first()
        .map_or(Point::new(1.0, 0.0), |s| end_leg(&s.ctrl, false));
    let lig_end = *path.last().unwrap_or(&Point::ZERO);
    let angle = if crate::geom::polyline::length(path) > 0.15 {
        end_leg(path, false).angle()
    } else {
        next_dir.angle()
    };
    JoinTarget {
        end_y: next_start.y - lig_end.y,
        angle,
    }
}

/// A glyph's curves, sampled, with what placing it needs.
fn placed_glyph(l: &Letter<'_>, g: &Glyph) -> Option<Placed> {
    let v = variant_of(l.style, g)?;
    let curves: Vec<Vec<Point>> = v
        .splines(&g.ctrl)
        .iter()
        .map(|s| s.sample_step(CURVE_STEP))
        .collect();
    Some(Placed {
        curves,
        delayed: v.delayed.clone(),
        main_last: main_last_component(v),
        padding: v.padding.max(0.0),
        mean_width: (l.style.layout.gap_compensation != Default::default())
            .then(|| v.cached_mean_shape_width_at(CURVE_STEP)),
    })
}

/// The horizontal offset of every letter, left to right: an unjoined letter at the writer's
/// gap after its neighbour (with per-letter bearings, noise, and what wide letters take
/// back), a joined one where its joining stroke puts it, stretched towards the writer's
/// joined gap (the stroke in `ligature` is bent to match). A pair `meant` to be joined
/// whose join was dropped is spaced as the writer spaces joined letters: the writer would
/// have joined them there, and the gap between unjoined letters of a writer who joins
/// nearly everything is measured on the few pairs set apart on purpose.
fn place_letters<R: Rng + ?Sized>(
    letters: &[Letter<'_>],
    placed: &[Option<Placed>],
    joined: &[bool],
    meant: &[bool],
    ligature: &mut [Vec<Point>],
    rng: &mut R,
) -> Vec<f64> {
    let n = letters.len();
    let gap = letters
        .first()
        .map(|l| l.style.layout.letter_gap)
        .unwrap_or(crate::style::layout::Stat::default_value(0.25, 0.1));
    let gap_dist = Normal::new(0.0, (GAP_NOISE * gap.sd).max(1e-6)).ok();
    let mut offsets = vec![0.0; n];
    let mut prev: Option<usize> = None;
    for i in 0..n {
        let Some(pl) = &placed[i] else { continue };
        let b = crate::geom::polyline::bounds(pl.curves.iter().flatten());
        offsets[i] = match prev {
            None => -b.min.x,
            Some(pi) => {
                let pp = placed[pi].as_ref().map_or(Rect::EMPTY, |q| {
                    crate::geom::polyline::bounds(q.curves.iter().flatten())
                });
                let padding = 0.5 * (placed[pi].as_ref().map_or(0.0, |q| q.padding) + pl.padding);
                // Where the box gap puts the letter: `g` between the boxes.
                let by_gap = |g: f64| offsets[pi] + pp.max.x + padding + g - b.min.x;
                let layout = &letters[pi].style.layout;
                if pi + 1 == i && joined[pi] {
                    let finish = placed[pi]
                        .as_ref()
                        .and_then(|q| q.curves[q.main_last].last().copied())
                        .unwrap_or_default();
                    let start = pl.curves[0].first().copied().unwrap_or_default();
                    let lig_end = ligature[pi].last().copied().unwrap_or_default();
                    let by_stroke = offsets[pi] + finish.x + lig_end.x - start.x;
                    // The joining stroke was learned between other shapes (often of other
                    // letters): towards where the writer's joined gap would put the letter,
                    // the stroke stretches or shrinks by up to JOIN_STRETCH of its length.
                    if layout.join_gap.n > 0 && std::ptr::eq(letters[pi].style, letters[i].style) {
                        let g = layout.join_gap.mean
                            + layout.join_bearings.between(letters[pi].ch, letters[i].ch);
                        let reach = JOIN_STRETCH * crate::geom::polyline::length(&ligature[pi]);
                        let dx = (by_gap(g) - by_stroke).clamp(-reach, reach);
                        ligature[pi] = bend_to_meet(&ligature[pi], Point::new(dx, 0.0));
                        by_stroke + dx
                    } else {
                        by_stroke
                    }
                } else if pi + 1 == i && meant[pi] && layout.join_gap.n > 0 {
                    let g = layout.join_gap.mean
                        + layout.join_bearings.between(letters[pi].ch, letters[i].ch);
                    by_gap(g.max(MIN_GAP))
                } else {
                    let bearing = layout.bearings.between(letters[pi].ch, letters[i].ch);
                    let noise = gap_dist.as_ref().map_or(0.0, |d| d.sample(rng));
                    // A letter of a style whose gaps do not give way adds nothing.
                    let extra = |mean: Option<f64>, width: f64| mean.map_or(0.0, |m| width - m);
                    let left_mean = placed[pi].as_ref().and_then(|q| q.mean_width);
                    let taken = layout.gap_compensation.taken(
                        extra(left_mean, pp.width()),
                        extra(pl.mean_width, b.width()),
                    );
                    let g = gap.mean + bearing + noise - taken;
                    if is_mark(letters[pi].ch) || is_mark(letters[i].ch) {
                        by_gap(mark_gap(g, gap.mean))
                    } else {
                        by_gap(g.max(MIN_GAP))
                    }
                }
            }
        };
        prev = Some(i);
    }
    offsets
}

/// The pen path of the placed letters: each joined pair on one stroke through its
/// (smoothed) joining stroke, every other letter's components as strokes of their own, and
/// the delayed strokes (i-dots, t-bars) after the word's main path, in letter order.
fn trace(
    placed: &[Option<Placed>],
    offsets: &[f64],
    joined: &[bool],
    ligature: &[Vec<Point>],
    optimize_joins: bool,
    variants: Vec<Option<usize>>,
) -> WordShape {
    let n = placed.len();
    let mut shape = WordShape {
        chars: vec![Vec::new(); n],
        joined: joined.to_vec(),
        variants,
        ..Default::default()
    };
    let mut late: Vec<(usize, Vec<Point>)> = Vec::new();
    let mut open = false;
    for i in 0..n {
        let Some(pl) = &placed[i] else { continue };
        let shift = Point::new(offsets[i], 0.0);
        for (c, curve) in pl.curves.iter().enumerate() {
            let pts: Vec<Point> = curve.iter().map(|&p| p + shift).collect();
            if pl.delayed.get(c).copied().unwrap_or(false) {
                late.push((i, pts));
                continue;
            }
            let continues = c == 0 && i > 0 && joined[i - 1] && open;
            if continues {
                continue_stroke(&mut shape, i, pts, &ligature[i - 1], optimize_joins);
            } else {
                let s = shape.strokes.len();
                let len = pts.len();
                shape.strokes.push(pts);
                shape.chars[i].push((s, 0, len.saturating_sub(1)));
            }
            open = c == pl.main_last && joined.get(i).copied().unwrap_or(false);
        }
    }
    for (i, pts) in late {
        let s = shape.strokes.len();
        let len = pts.len();
        shape.strokes.push(pts);
        shape.chars[i].push((s, 0, len.saturating_sub(1)));
    }
    shape.bounds = crate::geom::polyline::bounds(shape.strokes.iter().flatten());
    shape
}

/// Letter `i`'s first component `pts` joined onto the word's last stroke: the previous
/// pair's joining stroke `lig` (smoothed into both letters' directions when the joins were
/// optimized), then the letter.
fn continue_stroke(
    shape: &mut WordShape,
    i: usize,
    pts: Vec<Point>,
    lig: &[Point],
    optimize_joins: bool,
) {
    let s = shape.strokes.len() - 1;
    let stroke = &mut shape.strokes[s];
    let finish = *stroke.last().unwrap_or(&Point::ZERO);
    let arriving = travel_direction(stroke, true);
    let leaving = travel_direction(&pts, false);
    let lig = if optimize_joins {
        smooth_ligature(lig, arriving, leaving)
    } else {
        lig.to_vec()
    };
    if lig.len() > 2 {
        let from = stroke.len();
        stroke.extend(lig[1..lig.len() - 1].iter().map(|&q| finish + q));
        shape.ligatures.push((i - 1, (s, from, stroke.len() - 1)));
    }
    let from = stroke.len();
    let skip = usize::from(
        pts.first()
            .is_some_and(|p| stroke.last().is_some_and(|q| q.dist(*p) < 1e-9)),
    );
    stroke.extend_from_slice(&pts[skip..]);
    shape.chars[i].push((s, from.min(stroke.len() - 1), stroke.len() - 1));
}

/// Arc length over which a stroke's direction at its end is judged, x-heights.
const TANGENT_WINDOW: f64 = 0.12;
/// Largest change of a ligature's end tangents made to meet the letters smoothly; beyond it
/// the turn is the writer's own cusp (joining into the top of an a or an o).
const MAX_TANGENT_CHANGE: f64 = 100.0 * std::f64::consts::PI / 180.0;

/// Unit direction of travel at the end (`at_end`) or the start of a polyline, over
/// [`TANGENT_WINDOW`] of arc length.
fn travel_direction(points: &[Point], at_end: bool) -> Option<Point> {
    let n = points.len();
    if n < 2 {
        return None;
    }
    let anchor = if at_end { points[n - 1] } else { points[0] };
    let mut other = anchor;
    for k in 1..n {
        other = if at_end { points[n - 1 - k] } else { points[k] };
        if other.dist(anchor) >= TANGENT_WINDOW {
            break;
        }
    }
    let d = if at_end {
        anchor - other
    } else {
        other - anchor
    };
    let len = d.norm();
    (len > 1e-9).then(|| d / len)
}

/// Bend a learned ligature (relative to its start) so that it leaves in the direction the
/// first letter arrives and arrives in the direction the second letter leaves: the difference
/// of the wanted and the learned end tangents is added through cubic Hermite blending
/// functions, which keeps both end points and the ligature's own shape in between.
fn smooth_ligature(lig: &[Point], arriving: Option<Point>, leaving: Option<Point>) -> Vec<Point> {
    let n = lig.len();
    if n < 3 {
        return lig.to_vec();
    }
    let chord = lig[n - 1].dist(lig[0]);
    let (Some(t0), Some(t1)) = (travel_direction(lig, false), travel_direction(lig, true)) else {
        return lig.to_vec();
    };
    let change = |want: Option<Point>, have: Point| match want {
        Some(w) if super::join::angle_diff(w.angle(), have.angle()).abs() <= MAX_TANGENT_CHANGE => {
            (w - have) * chord
        }
        _ => Point::ZERO,
    };
    let (c0, c1) = (change(arriving, t0), change(leaving, t1));
    let cum = crate::geom::polyline::arc_lengths(lig);
    let total = cum[n - 1].max(1e-12);
    lig.iter()
        .zip(&cum)
        .map(|(&p, &c)| {
            let u = c / total;
            let h10 = u * u * u - 2.0 * u * u + u;
            let h11 = u * u * u - u * u;
            p + c0 * h10 + c1 * h11
        })
        .collect()
}

/// The model variant a glyph was sampled from.
fn variant_of<'s>(style: &'s Style, g: &Glyph) -> Option<&'s Variant> {
    style.char_model(g.ch)?.variants.get(g.variant)
}

/// Give the letters of every joined pair forms the writer joined with, left to right, and
/// return for each pair the learned join it follows (`None`: no learned join fits, and the
/// letters keep their sampled forms).
///
/// A writer joins with particular forms of both letters: a t that ends on its stem and one
/// that ends on its bar leave differently, and a t joined from below is started at its foot.
/// Each pair takes, at random, one of the writer's joins from its first letter (`learned`,
/// from [`joins_for`]) whose forms the letters can take: the first letter's form is fixed
/// when the previous pair already chose it; otherwise a form can be sampled again when its
/// variant was learned from at least [`super::glyph::MIN_VARIANT_COUNT`] samples (fewer vary
/// only by the hand's general variation, not as the writer joins them).
/// The second letter's form is matched only to the pair's own joins: a join into another
/// letter of the same start group says nothing about this one's forms.
fn join_forms<'s, R: Rng + ?Sized>(
    letters: &[Letter<'s>],
    joined: &[bool],
    learned: &[(Vec<&'s JoinSample>, JoinSource)],
    glyphs: &mut [Option<Glyph>],
    rng: &mut R,
) -> Vec<Option<&'s JoinSample>> {
    let mut join_of_pair = vec![None; joined.len()];
    // Whether the current pair's first letter had its form set by the previous pair.
    let mut next_form_fixed = false;
    for p in 0..joined.len() {
        let form_fixed = std::mem::take(&mut next_form_fixed);
        if !joined[p] {
            continue;
        }
        let style = letters[p].style;
        let (a, b) = (letters[p].ch, letters[p + 1].ch);
        let (Some(va), Some(vb)) = (
            glyphs[p].as_ref().map(|g| g.variant),
            glyphs[p + 1].as_ref().map(|g| g.variant),
        ) else {
            continue;
        };
        let (samples, source) = (&learned[p].0, learned[p].1);
        if !source.own_first() {
            continue;
        }
        let pair_own = source == JoinSource::Pair;
        let modelled = |ch: char, k: usize| is_modelled(style, ch, k);
        let first_fits =
            |s: &JoinSample| s.variant == va || (!form_fixed && modelled(a, s.variant));
        let second_fits =
            |s: &JoinSample| pair_own && s.next_variant.is_some_and(|k| k == vb || modelled(b, k));
        let mut fits: Vec<&'s JoinSample> = samples
            .iter()
            .copied()
            .filter(|s| first_fits(s) && second_fits(s))
            .collect();
        if fits.is_empty() {
            // No join fits both letters: at least the first letter's form.
            fits = samples.iter().copied().filter(|s| first_fits(s)).collect();
        }
        if fits.is_empty() {
            continue;
        }
        let s = fits[rng.random_range(0..fits.len())];
        if s.variant != va
            && let Some(g) = sample_variant(style, a, s.variant, rng)
        {
            glyphs[p] = Some(g);
        }
        if pair_own {
            if let Some(k) = s.next_variant.filter(|&k| k != vb && modelled(b, k))
                && let Some(g) = sample_variant(style, b, k, rng)
            {
                glyphs[p + 1] = Some(g);
                next_form_fixed = true;
            }
            next_form_fixed |= s.next_variant == Some(vb);
        }
        join_of_pair[p] = Some(s);
    }
    join_of_pair
}

/// The learned ligature to draw: one of this variant's (when the joins start from the glyph's
/// own letter), chosen at random; any when none.
fn pick_ligature<'s, R: Rng + ?Sized>(
    samples: &[&'s JoinSample],
    g: &Glyph,
    own_first: bool,
    rng: &mut R,
) -> Option<&'s JoinSample> {
    if samples.is_empty() {
        return None;
    }
    let own: Vec<&&JoinSample> = samples
        .iter()
        .filter(|s| own_first && s.variant == g.variant)
        .collect();
    if own.is_empty() {
        Some(samples[rng.random_range(0..samples.len())])
    } else {
        Some(*own[rng.random_range(0..own.len())])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// `word` composed from the style's own letters, with its seed.
    pub(super) fn compose_own(
        style: &Style,
        word: &str,
        mode: CursiveMode,
        seed: u64,
    ) -> WordShape {
        let letters: Vec<Letter> = word
            .chars()
            .map(|ch| Letter {
                ch,
                style,
                own: true,
            })
            .collect();
        compose(&letters, mode, &mut ChaCha8Rng::seed_from_u64(seed))
    }

    /// The bounding box of the ink of character `i` of a composed word.
    pub(super) fn char_bounds(w: &WordShape, i: usize) -> crate::geom::Rect {
        crate::geom::polyline::bounds(
            w.chars[i]
                .iter()
                .flat_map(|&(s, a, b)| w.strokes[s][a..=b].iter()),
        )
    }

    #[test]
    fn a_joined_letter_takes_a_form_the_writer_joined_with() {
        let Some(style) = crate::data::trained_for_test("a joined hand", "scoh") else {
            return;
        };
        // Pairs whose learned joins were all written with fewer forms of the first letter
        // than it has: sampling alone would often pick a form the writer never joined from.
        let mut checked = 0;
        for (key, samples) in &style.joins {
            let mut it = key.chars();
            let (Some(a), Some(b)) = (it.next(), it.next()) else {
                continue;
            };
            let forms: std::collections::BTreeSet<usize> =
                samples.iter().map(|s| s.variant).collect();
            let Some(model) = style.char_model(a) else {
                continue;
            };
            // Forms learned from too few samples are not switched to (they would write their
            // one sample again): pairs joined only from such forms are left to chance.
            let modelled = forms.iter().any(|&k| is_modelled(&style, a, k));
            if !modelled
                || forms.len() >= model.variants.len()
                || !a.is_alphabetic()
                || !b.is_alphabetic()
            {
                continue;
            }
            let letters = [a, b].map(|ch| Letter {
                ch,
                style: &style,
                own: true,
            });
            let mut rng = ChaCha8Rng::seed_from_u64(checked as u64);
            let mut kept = 0;
            for _ in 0..20 {
                let shape = compose(&letters, CursiveMode::Always, &mut rng);
                // The form is chosen before the join is fitted; a join that would squash
                // the letter is then dropped (MAX_JOIN_DEFORMATION), the form stays.
                kept += usize::from(shape.joined[0]);
                let v = shape.variants[0].expect("sampled");
                assert!(
                    forms.contains(&v),
                    "{key}: variant {v}, joined from {forms:?}"
                );
            }
            assert!(kept >= 5, "{key}: only {kept} of 20 joined");
            checked += 1;
        }
        assert!(checked >= 10, "{checked}");
    }

    #[test]
    fn a_joined_pair_takes_forms_the_writer_joined_together() {
        let Some(style) = crate::data::trained_for_test("a joined hand", "scoh") else {
            return;
        };
        let modelled = |ch: char, k: usize| is_modelled(&style, ch, k);
        // Pairs whose every learned join was written in forms the synthesis can sample, and
        // where sampling alone could pick another form of the second letter.
        let mut checked = 0;
        for (key, samples) in &style.joins {
            let mut it = key.chars();
            let (Some(a), Some(b)) = (it.next(), it.next()) else {
                continue;
            };
            let together: std::collections::BTreeSet<(usize, usize)> = samples
                .iter()
                .filter_map(|s| Some((s.variant, s.next_variant?)))
                .collect();
            let all_modelled = samples
                .iter()
                .all(|s| modelled(a, s.variant) && s.next_variant.is_some_and(|k| modelled(b, k)));
            let second_forms = style.char_model(b).map_or(0, |m| {
                (0..m.variants.len()).filter(|&k| modelled(b, k)).count()
            });
            let joined_into: std::collections::BTreeSet<usize> =
                together.iter().map(|t| t.1).collect();
            if !all_modelled
                || together.is_empty()
                || joined_into.len() >= second_forms
                || !a.is_alphabetic()
                || !b.is_alphabetic()
            {
                continue;
            }
            // And inside a longer word: a third letter the writer joins the second to, whose
            // joins could ask for another form of the second letter, must not undo the pair's
            // forms.
            let third = style.joins.keys().find_map(|k| {
                let mut it = k.chars();
                (it.next() == Some(b)).then(|| it.next()).flatten()
            });
            let mut rng = ChaCha8Rng::seed_from_u64(checked as u64);
            for round in 0..40 {
                let word: Vec<char> = match third {
                    Some(c) if round % 2 == 1 => vec![a, b, c],
                    _ => vec![a, b],
                };
                let letters: Vec<Letter> = word
                    .iter()
                    .map(|&ch| Letter {
                        ch,
                        style: &style,
                        own: true,
                    })
                    .collect();
                let shape = compose(&letters, CursiveMode::Always, &mut rng);
                let forms = (
                    shape.variants[0].expect("sampled"),
                    shape.variants[1].expect("sampled"),
                );
                assert!(
                    together.contains(&forms),
                    "{word:?}: forms {forms:?}, {key} joined as {together:?}"
                );
            }
            checked += 1;
        }
        assert!(checked >= 5, "{checked}");
    }

    #[test]
    fn a_double_t_keeps_both_stems_tall() {
        // The first t of "tt" joins from its bar; fitted to the second t's start it used to
        // be squashed into a short cross that read as an x ("lexter"). A join that would
        // deform a letter that much is written apart instead.
        let Some(style) = crate::data::trained_for_test("a joined hand", "scoh") else {
            return;
        };
        let letters: Vec<Letter> = "letter"
            .chars()
            .map(|ch| Letter {
                ch,
                style: &style,
                own: true,
            })
            .collect();
        let mut short = 0;
        for seed in 0..30 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let shape = compose(&letters, CursiveMode::Always, &mut rng);
            for k in [2, 3] {
                let pts: Vec<Point> = shape.chars[k]
                    .iter()
                    .flat_map(|&(s, a, b)| shape.strokes[s][a..=b].to_vec())
                    .collect();
                let b = crate::geom::polyline::bounds(&pts);
                if b.height() < 1.1 {
                    short += 1;
                }
            }
        }
        assert!(short <= 2, "{short} of 60 t's squashed below 1.1 x-heights");
    }

    #[test]
    fn joined_letters_are_spaced_by_the_joined_gap_within_the_stroke_s_stretch() {
        let Some(base) = crate::data::trained_for_test("a joined hand", "scoh") else {
            return;
        };
        let with_gap = |mean: Option<f64>| {
            let mut s = base.clone();
            s.layout.join_bearings = Default::default();
            s.layout.join_gap = match mean {
                Some(m) => crate::style::layout::Stat {
                    mean: m,
                    sd: 0.1,
                    n: 10,
                },
                None => crate::style::layout::Stat::default_value(0.0, 0.0),
            };
            s
        };
        let (wide, none, tight) = (with_gap(Some(3.0)), with_gap(None), with_gap(Some(-3.0)));
        // The gap between the boxes of the two letters of "un", and the word's pen-downs.
        let gap = |style: &Style, seed: u64| {
            let w = compose_own(style, "un", CursiveMode::Always, seed);
            let bx = |i: usize| char_bounds(&w, i);
            let lig = w.ligatures.first().map_or(0.0, |&(_, (s, a, b))| {
                crate::geom::polyline::length(&w.strokes[s][a..=b])
            });
            (bx(1).min.x - bx(0).max.x, w.strokes.len(), lig)
        };
        for seed in 0..8 {
            let (g_wide, n_wide, _) = gap(&wide, seed);
            let (g_none, n_none, lig) = gap(&none, seed);
            let (g_tight, n_tight, _) = gap(&tight, seed);
            assert!(
                g_wide > g_none + 1e-3 && g_none > g_tight + 1e-3,
                "{g_wide} {g_none} {g_tight}"
            );
            // However far the stroke stretches or shrinks, the word stays one pen-down.
            assert_eq!((n_wide, n_none, n_tight), (1, 1, 1));
            // A gap three x-heights off is not reached: the stroke stretches or shrinks by at
            // most half its length.
            assert!(g_wide < 2.0 && g_tight > -2.0, "{g_wide} {g_tight}");
            assert!(g_wide - g_none < lig && g_none - g_tight < lig, "{lig}");
        }
    }
}

#[cfg(test)]
mod mark_tests {
    use super::*;

    /// The gap between the ink of the characters at `a` and `a + 1` of `word`, x-heights.
    fn ink_gap(style: &Style, word: &str, a: usize, seed: u64) -> f64 {
        let w = super::tests::compose_own(style, word, CursiveMode::Auto, seed);
        super::tests::char_bounds(&w, a + 1).min.x - super::tests::char_bounds(&w, a).max.x
    }

    #[test]
    fn marks_stand_close_to_their_word_and_apart_from_each_other_in_every_hand() {
        for (name, style) in crate::style::builtin::all().expect("the built-in hands") {
            let most = style.layout.letter_gap.mean.max(MARK_GAP_MIN) + MARK_GAP_OVER;
            for seed in 0..10 {
                // Nothing between a word and its comma or stop but a letter gap.
                for (word, at) in [("Ada,", 2), ("yes!", 2), ("true?", 3), ("show).", 3)] {
                    let g = ink_gap(&style, word, at, seed);
                    assert!(g < most + 0.3, "{name} {word:?}: {g:.2} after the word");
                }
                // Two marks side by side never touch.
                for (word, at) in [("k:'", 1), ("it.\"", 2), ("no?\"", 2), ("(x),", 2)] {
                    let g = ink_gap(&style, word, at, seed);
                    assert!(g > 0.0, "{name} {word:?}: marks {g:.2} apart");
                }
            }
        }
    }
}
