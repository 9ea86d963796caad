//! Test and bench support for the G-code emitter: a page of real handwriting laid out from
//! the kai word sessions of the shared UNIPEN data (read with `ink::unipen`), a small G-code
//! replayer that turns a program back into pen-down paths, and a segment index for fast
//! distance checks.

#![allow(dead_code)]

use autopen::geom::{Point, Rect};
use autopen::ink::{Ink, Page, Stroke};
use autopen::machine::Machine;
use std::path::Path;

/// The words of one kai word session (`writer` like `hykim4`, `subset` `kai1` or `kai2`),
/// read with the UNIPEN reader: per word, its strokes in millimetres (y down).
pub fn kai_words(data: &Path, subset: &str, writer: &str) -> Vec<Vec<Vec<Point>>> {
    let file = data.join(format!("unipen/data/7/kai/{subset}/{writer}.dat"));
    let read = autopen::ink::unipen::read_file(&file, &Default::default()).expect("kai words");
    let mut words = Vec::new();
    for ink in &read.inks {
        for w in &ink.words {
            let strokes: Vec<Vec<Point>> = ink
                .pieces(&w.ranges)
                .into_iter()
                .map(<[Point]>::to_vec)
                .collect();
            if !strokes.is_empty() {
                words.push(strokes);
            }
        }
    }
    words
}

/// A page of real handwriting: kai words enlarged by `scale` (2 gives an x-height of
/// about 3 mm; the tablet's own scale is about 1.5 mm), set in lines from the top-left
/// margin until the page is full.
pub fn page_of_handwriting(data: &Path, page: Page, scale: f64) -> Ink {
    let sessions = [
        ("kai1", "hykim4"),
        ("kai1", "jhjung4"),
        ("kai1", "jhkim4"),
        ("kai2", "scoh4"),
        ("kai1", "kclee4"),
        ("kai2", "yslee4"),
    ];
    page_of_sessions(data, page, scale, &sessions)
}

/// A page of one writer's own words: scoh's two kai word sessions (`scoh4`, `scoh5`),
/// enlarged by `scale` and set like [`page_of_handwriting`] (the page of the vpype bench).
pub fn page_of_writer(data: &Path, page: Page, scale: f64) -> Ink {
    page_of_sessions(data, page, scale, &[("kai2", "scoh4"), ("kai2", "scoh5")])
}

/// Words of the given kai sessions (subset, session file), in order, enlarged by `scale`
/// and set in lines from the top-left margin until the page is full.
pub fn page_of_sessions(data: &Path, page: Page, scale: f64, sessions: &[(&str, &str)]) -> Ink {
    let margin = 10.0;
    let line_gap = 9.0;
    let word_gap = 2.5;
    let mut ink = Ink::new();
    ink.page = Some(page);
    ink.source = Some("UNIPEN train_r01_v07, KAIST words (CC BY 4.0)".into());
    let (mut x, mut y) = (margin, margin + line_gap);
    'outer: for &(subset, writer) in sessions {
        for word in kai_words(data, subset, writer) {
            let b = autopen::geom::polyline::bounds(word.iter().flatten());
            let (w, h) = (b.width() * scale, b.height() * scale);
            if w > page.width - 2.0 * margin || h > 3.0 * line_gap {
                continue;
            }
            if x + w > page.width - margin {
                x = margin;
                y += line_gap;
            }
            if y + line_gap > page.height - margin {
                break 'outer;
            }
            // Words sit with their lowest point a little below the line.
            let dx = x - b.min.x * scale;
            let dy = y + 1.5 - b.max.y * scale;
            for s in &word {
                ink.strokes.push(Stroke::new(
                    s.iter()
                        .map(|p| Point::new(p.x * scale + dx, p.y * scale + dy))
                        .collect(),
                ));
            }
            x += w + word_gap;
        }
    }
    ink
}

/// What a program did, replayed: pen-down paths (machine coordinates, arcs flattened to
/// within 1 µm), and the pen commands in order (`true` = down).
#[derive(Debug)]
pub struct Replay {
    /// The paths drawn with the pen down.
    pub paths: Vec<Vec<Point>>,
    /// Pen commands in order.
    pub pen: Vec<bool>,
    /// Positions reached by any move.
    pub bounds: Rect,
    /// The last position.
    pub end: Option<Point>,
}

fn word(line: &str, letter: char) -> Option<f64> {
    line.split_whitespace()
        .find(|w| w.starts_with(letter))
        .and_then(|w| w[1..].parse().ok())
}

/// Replay a program for a machine: pen commands are recognised as the profile's first pen
/// line (the rest of a multi-line pen command is skipped).
pub fn replay(lines: &[String], m: &Machine) -> Replay {
    let mut r = Replay {
        paths: Vec::new(),
        pen: Vec::new(),
        bounds: Rect::EMPTY,
        end: None,
    };
    let mut pos: Option<Point> = None;
    let mut down = false;
    let mut i = 0;
    while i < lines.len() {
        let l = lines[i].as_str();
        let matches = |cmds: &[String]| {
            cmds.iter()
                .enumerate()
                .all(|(k, c)| lines.get(i + k).is_some_and(|x| x == c))
        };
        if matches(&m.pen.down) {
            r.pen.push(true);
            down = true;
            r.paths.push(pos.into_iter().collect());
            i += m.pen.down.len();
            continue;
        }
        if matches(&m.pen.up) {
            r.pen.push(false);
            down = false;
            i += m.pen.up.len();
            continue;
        }
        i += 1;
        let g = l.split_whitespace().next().unwrap_or("");
        if !matches!(g, "G0" | "G1" | "G2" | "G3") {
            continue;
        }
        let (Some(x), Some(y)) = (word(l, 'X'), word(l, 'Y')) else {
            continue;
        };
        let to = Point::new(x, y);
        if g == "G0" {
            assert!(!down, "travel with the pen down: {l}");
        }
        let mut pts = vec![to];
        if g == "G2" || g == "G3" {
            let from = pos.expect("arc before any move");
            let c = from + Point::new(word(l, 'I').unwrap(), word(l, 'J').unwrap());
            let (a0, a1) = ((from - c).angle(), (to - c).angle());
            let mut sweep = a1 - a0;
            if g == "G3" && sweep <= 0.0 {
                sweep += std::f64::consts::TAU;
            }
            if g == "G2" && sweep >= 0.0 {
                sweep -= std::f64::consts::TAU;
            }
            let r0 = from.dist(c);
            let n = ((sweep.abs() * r0 / 0.05).ceil() as usize).max(4);
            pts = (1..=n)
                .map(|k| {
                    let a = a0 + sweep * k as f64 / n as f64;
                    c + Point::new(a.cos(), a.sin()) * r0
                })
                .collect();
            *pts.last_mut().unwrap() = to;
        }
        for p in pts {
            r.bounds.include(p);
            if down && let Some(path) = r.paths.last_mut() {
                path.push(p);
            }
        }
        pos = Some(to);
    }
    r.end = pos;
    r
}

/// Distance from `p` to the nearest of the paths (densified arcs included).
pub fn distance_to_paths(p: Point, paths: &[Vec<Point>]) -> f64 {
    paths
        .iter()
        .map(|path| autopen::geom::polyline::point_polyline_distance(p, path))
        .fold(f64::INFINITY, f64::min)
}

/// A grid index over the segments of a set of polylines, for fast distance queries up to a
/// fixed radius.
pub struct SegmentIndex {
    cell: f64,
    cells: std::collections::HashMap<(i64, i64), Vec<(Point, Point)>>,
}

impl SegmentIndex {
    /// Index the segments (and single points) of `lines`; queries are exact up to `cell`.
    pub fn new(lines: &[Vec<Point>], cell: f64) -> Self {
        let mut cells: std::collections::HashMap<(i64, i64), Vec<(Point, Point)>> =
            Default::default();
        let key = |v: f64| (v / cell).floor() as i64;
        for l in lines {
            let segs: Vec<(Point, Point)> = if l.len() == 1 {
                vec![(l[0], l[0])]
            } else {
                l.windows(2).map(|w| (w[0], w[1])).collect()
            };
            for (a, b) in segs {
                for cx in key(a.x.min(b.x))..=key(a.x.max(b.x)) {
                    for cy in key(a.y.min(b.y))..=key(a.y.max(b.y)) {
                        cells.entry((cx, cy)).or_default().push((a, b));
                    }
                }
            }
        }
        SegmentIndex { cell, cells }
    }

    /// Distance from `p` to the nearest indexed segment, or infinity beyond one cell.
    pub fn distance(&self, p: Point) -> f64 {
        let (cx, cy) = (
            (p.x / self.cell).floor() as i64,
            (p.y / self.cell).floor() as i64,
        );
        let mut best = f64::INFINITY;
        for dx in -1..=1 {
            for dy in -1..=1 {
                if let Some(v) = self.cells.get(&(cx + dx, cy + dy)) {
                    for &(a, b) in v {
                        best = best.min(autopen::geom::polyline::point_segment_distance(p, a, b));
                    }
                }
            }
        }
        best
    }
}
