//! `--text lines.txt`: a transcript given beside ink that has none, one line of text per
//! line of writing. The ink's strokes are split into as many lines as the transcript has,
//! where the pen goes back to the left and down (the strongest such returns), and each
//! line gets its text, ready for [`super::align_inks`].

use crate::error::{Error, Result};
use crate::ink::{Ink, Range, Span};
use std::path::Path;

/// Read a transcript: its non-empty lines, each with its line number in the file.
pub fn read_transcript(path: &Path) -> Result<Vec<(usize, String)>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let lines: Vec<(usize, String)> = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim().to_string()))
        .filter(|(_, l)| !l.is_empty())
        .collect();
    if lines.is_empty() {
        return Err(Error::parse(path, 0, "the transcript has no text"));
    }
    Ok(lines)
}

/// Give `ink` the transcript's lines: its own lines' texts when it has as many lines,
/// otherwise its strokes split into that many lines at the strongest returns of the pen
/// (left and down). Fails, naming the transcript, when the ink has fewer strokes than the
/// transcript has lines.
pub fn apply_transcript(ink: &mut Ink, lines: &[(usize, String)], path: &Path) -> Result<()> {
    let strokes: Vec<usize> = (0..ink.strokes.len())
        .filter(|&s| !ink.strokes[s].points.is_empty())
        .collect();
    if strokes.len() < lines.len() {
        let (at, _) = lines[strokes.len()];
        return Err(Error::parse(
            path,
            at,
            format!(
                "{} lines of text for ink of {} strokes{}",
                lines.len(),
                strokes.len(),
                ink.source
                    .as_deref()
                    .map(|s| format!(" ({s})"))
                    .unwrap_or_default()
            ),
        ));
    }
    let groups: Vec<Vec<usize>> = if ink.lines.len() == lines.len() {
        ink.lines
            .iter()
            .map(|l| super::line_strokes(ink, &l.ranges))
            .collect()
    } else {
        let texts: Vec<&str> = lines.iter().map(|l| l.1.as_str()).collect();
        split_lines(ink, &strokes, &texts)
    };
    let mut text = String::new();
    ink.lines = Vec::with_capacity(lines.len());
    for ((_, t), g) in lines.iter().zip(groups) {
        if !text.is_empty() {
            text.push(' ');
        }
        let index = text.chars().count();
        text.push_str(t);
        ink.lines.push(Span {
            text: t.clone(),
            index,
            ranges: g
                .iter()
                .map(|&s| Range::whole_stroke(s, ink.strokes[s].points.len()))
                .collect(),
            line: None,
        });
    }
    ink.words.clear();
    ink.segments.retain(|s| s.word.is_none());
    ink.text = Some(text);
    Ok(())
}

/// Split strokes (writing order) into lines for the transcript's `texts`: before the
/// strokes where the pen returns furthest (leftwards from the ink so far on its line, plus
/// twice as far down), chosen together ([`super::core::best_partition`]) with every line's
/// ink about as long as its text asks, so that a late dot or bar that goes back left does
/// not end a line.
fn split_lines(ink: &Ink, strokes: &[usize], texts: &[&str]) -> Vec<Vec<usize>> {
    let n = texts.len();
    let extent = |s: usize| {
        let b = crate::geom::polyline::bounds(&ink.strokes[s].points);
        (b.min.x, b.max.x, b.center().y)
    };
    let mut returns = vec![0.0; strokes.len()];
    let mut right = f64::NEG_INFINITY;
    for k in 1..strokes.len() {
        let (_, prev_hi, prev_y) = extent(strokes[k - 1]);
        right = right.max(prev_hi);
        let (lo, _, y) = extent(strokes[k]);
        returns[k] = (right - lo).max(0.0) + 2.0 * (y - prev_y);
    }
    let mut sorted = returns.clone();
    sorted.sort_by(|a, b| b.total_cmp(a));
    let typical = sorted
        .get(n.saturating_sub(2))
        .copied()
        .unwrap_or(1.0)
        .max(1e-9);
    let mut along = vec![0.0];
    for &s in strokes {
        let l = crate::geom::polyline::length(&ink.strokes[s].points);
        along.push(along[along.len() - 1] + l);
    }
    let chars: Vec<f64> = texts
        .iter()
        .map(|t| t.chars().count().max(1) as f64)
        .collect();
    let unit = along[strokes.len()] / chars.iter().sum::<f64>();
    let cuts = super::core::best_partition(
        n,
        strokes.len(),
        |l, a, b| {
            let want = chars[l] * unit;
            let d = (along[b] - along[a] - want) / want.max(1e-9);
            d * d
        },
        |p| -(returns[p] / typical).min(1.5),
        |_, b| 0..b,
    )
    .map(|c| c.0)
    .unwrap_or_else(|| (1..n).map(|k| k * strokes.len() / n).collect());
    let mut out = Vec::with_capacity(n);
    let mut start = 0;
    for c in cuts.into_iter().chain(std::iter::once(strokes.len())) {
        out.push(strokes[start..c].to_vec());
        start = c;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Point;
    use crate::ink::Stroke;

    #[test]
    fn strokes_split_where_the_pen_returns_to_a_new_line() {
        let mut ink = Ink::new();
        for (x, y) in [
            (0.0, 0.0),
            (5.0, 0.0),
            (10.0, 0.0),
            (0.0, 10.0),
            (5.0, 10.0),
        ] {
            ink.strokes.push(Stroke::new(vec![
                Point::new(x, y),
                Point::new(x + 3.0, y + 1.0),
            ]));
        }
        let lines = vec![(1, "abc".to_string()), (2, "de".to_string())];
        apply_transcript(&mut ink, &lines, Path::new("t.txt")).unwrap();
        assert_eq!(ink.lines.len(), 2);
        assert_eq!(
            super::super::line_strokes(&ink, &ink.lines[1].ranges),
            vec![3, 4]
        );
        assert_eq!(ink.lines[1].index, 4);
        assert_eq!(ink.text.as_deref(), Some("abc de"));
        let too_many: Vec<(usize, String)> = (1..=6).map(|i| (i, "x".to_string())).collect();
        let err = apply_transcript(&mut ink, &too_many, Path::new("t.txt")).unwrap_err();
        assert!(err.to_string().starts_with("t.txt:6:"), "{err}");
    }
}
