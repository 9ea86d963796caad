//! Thinning a binary ink mask to a one-pixel skeleton (Zhang & Suen 1984), the centre lines
//! of the pen strokes that tracing follows.

use super::raster::Mask;

/// The neighbours of `(x, y)` in the order P2..P9 of Zhang–Suen (N, NE, E, SE, S, SW, W, NW).
fn ring(m: &Mask, x: isize, y: isize) -> [bool; 8] {
    [
        m.get(x, y - 1),
        m.get(x + 1, y - 1),
        m.get(x + 1, y),
        m.get(x + 1, y + 1),
        m.get(x, y + 1),
        m.get(x - 1, y + 1),
        m.get(x - 1, y),
        m.get(x - 1, y - 1),
    ]
}

/// Zhang–Suen thinning: peel boundary pixels in two alternating sub-iterations until
/// nothing changes; what remains is 8-connected and (mostly) one pixel wide.
pub fn zhang_suen(mask: &Mask) -> Mask {
    let mut m = mask.clone();
    let (w, h) = (m.width, m.height);
    let mut candidates: Vec<usize> = (0..w * h).filter(|&i| m.data[i]).collect();
    loop {
        let mut changed = false;
        for step in 0..2 {
            let mut remove = Vec::new();
            for &i in &candidates {
                if !m.data[i] {
                    continue;
                }
                let (x, y) = ((i % w) as isize, (i / w) as isize);
                let p = ring(&m, x, y);
                let b = p.iter().filter(|&&v| v).count();
                if !(2..=6).contains(&b) {
                    continue;
                }
                let a = (0..8).filter(|&k| !p[k] && p[(k + 1) % 8]).count();
                if a != 1 {
                    continue;
                }
                let (p2, p4, p6, p8) = (p[0], p[2], p[4], p[6]);
                let ok = if step == 0 {
                    !(p4 && p6 && (p2 || p8))
                } else {
                    !(p2 && p8 && (p4 || p6))
                };
                if ok {
                    remove.push(i);
                }
            }
            for &i in &remove {
                m.data[i] = false;
            }
            changed |= !remove.is_empty();
        }
        if !changed {
            break;
        }
        candidates.retain(|&i| m.data[i]);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thick_bar_thins_to_a_line() {
        let mut m = Mask::new(30, 11);
        for y in 3..8 {
            for x in 2..28 {
                m.data[y * 30 + x] = true;
            }
        }
        let s = zhang_suen(&m);
        // One pixel per column over the bar's middle, on the middle rows.
        for x in 6..24 {
            let col: Vec<usize> = (0..11).filter(|&y| s.data[y * 30 + x]).collect();
            assert_eq!(col.len(), 1, "column {x}: {col:?}");
            assert!((4..=6).contains(&col[0]));
        }
        assert_eq!(s.components().len(), 1);
    }
}
