//! From a one-pixel skeleton to pen trajectories: a stroke graph (end points and junctions
//! joined by pixel chains), cleaned of spurs and of the split junctions thinning leaves at
//! crossings, then walked in a plausible writing order: each connected component is one
//! pen-down that starts at its top-left end point (or, for isolated letters, at the top of
//! its topmost loop), goes straight through crossings, and retraces already-drawn ink to
//! reach branches it has not drawn yet (in word lines it lifts the pen instead).

use super::raster::Mask;
use crate::geom::Point;

/// Tuning of the graph clean-up, in pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraceOptions {
    /// End branches shorter than this (from an end point to a junction) are thinning
    /// artefacts and are removed.
    pub spur: f64,
    /// Junctions closer than this are one crossing (thinning splits an X in two).
    pub merge: f64,
    /// How far along a branch its direction is measured.
    pub direction_reach: f64,
    /// Start a blob that has a closed loop at the top of its topmost loop (counter-clockwise)
    /// instead of at its top-left end point: for isolated letters, where it makes every
    /// sample of an a, d, g, q, 9 start at the same place however its stem or tail ends.
    /// Loops whose edges are shorter than this many pixels in all are ignored; 0 turns the
    /// rule off (word lines, where a word's first loop may be anywhere).
    pub loop_start: f64,
    /// When a stroke ends with branches of its blob still undrawn, go back along drawn ink
    /// to the nearest one when that is at most this many pixels away, else lift the pen and
    /// start a new stroke there. Infinite: one pen-down per blob, as for an isolated letter;
    /// short for word lines, where a long retrace would hand its ink to the letters it
    /// passes again and put their ends in the wrong places.
    pub retrace: f64,
}

#[derive(Clone, Debug)]
struct Edge {
    a: usize,
    b: usize,
    pts: Vec<Point>,
    alive: bool,
}

#[derive(Clone, Debug)]
struct Graph {
    nodes: Vec<Point>,
    edges: Vec<Edge>,
}

fn path_length(p: &[Point]) -> f64 {
    crate::geom::polyline::length(p)
}

impl Graph {
    fn from_skeleton(s: &Mask) -> Graph {
        let (w, h) = (s.width as isize, s.height as isize);
        let idx = |x: isize, y: isize| (y * w + x) as usize;
        let pt = |i: usize| Point::new((i % s.width) as f64 + 0.5, (i / s.width) as f64 + 0.5);
        let neighbours = |i: usize| {
            let (x, y) = ((i % s.width) as isize, (i / s.width) as isize);
            let mut out = Vec::with_capacity(8);
            for dy in -1..=1 {
                for dx in -1..=1 {
                    if (dx, dy) != (0, 0) && s.get(x + dx, y + dy) {
                        out.push(idx(x + dx, y + dy));
                    }
                }
            }
            out
        };
        let on: Vec<usize> = (0..(w * h) as usize).filter(|&i| s.data[i]).collect();
        // Node pixels: end points, junctions, isolated pixels.
        let mut node_of = vec![usize::MAX; s.data.len()];
        let mut nodes: Vec<Point> = Vec::new();
        let is_node_px: Vec<bool> = {
            let mut v = vec![false; s.data.len()];
            for &i in &on {
                v[i] = neighbours(i).len() != 2;
            }
            v
        };
        for &i in &on {
            if !is_node_px[i] || node_of[i] != usize::MAX {
                continue;
            }
            let id = nodes.len();
            let mut stack = vec![i];
            node_of[i] = id;
            let mut sum = Point::new(0.0, 0.0);
            let mut n = 0.0;
            while let Some(j) = stack.pop() {
                sum += pt(j);
                n += 1.0;
                for k in neighbours(j) {
                    if is_node_px[k] && node_of[k] == usize::MAX {
                        node_of[k] = id;
                        stack.push(k);
                    }
                }
            }
            nodes.push(sum / n);
        }
        let mut edges = Vec::new();
        let mut used = vec![false; s.data.len()];
        let walk = |start: usize,
                    first: usize,
                    used: &mut Vec<bool>,
                    node_of: &Vec<usize>|
         -> (Vec<Point>, usize) {
            let mut path = vec![pt(start), pt(first)];
            let (mut prev, mut cur) = (start, first);
            used[cur] = true;
            loop {
                if node_of[cur] != usize::MAX && cur != first {
                    return (path, node_of[cur]);
                }
                let next = neighbours(cur)
                    .into_iter()
                    .find(|&k| k != prev && (node_of[k] != usize::MAX || !used[k]));
                match next {
                    Some(k) if node_of[k] != usize::MAX => {
                        path.push(pt(k));
                        return (path, node_of[k]);
                    }
                    Some(k) => {
                        used[k] = true;
                        path.push(pt(k));
                        prev = cur;
                        cur = k;
                        if k == start {
                            return (path, node_of[start]);
                        }
                    }
                    None => return (path, node_of[cur]),
                }
            }
        };
        for &i in &on {
            if node_of[i] == usize::MAX {
                continue;
            }
            for q in neighbours(i) {
                if node_of[q] != usize::MAX {
                    if node_of[q] != node_of[i] && i < q {
                        edges.push(Edge {
                            a: node_of[i],
                            b: node_of[q],
                            pts: vec![pt(i), pt(q)],
                            alive: true,
                        });
                    }
                    continue;
                }
                if used[q] {
                    continue;
                }
                let (path, end) = walk(i, q, &mut used, &node_of);
                let end = if end == usize::MAX { node_of[i] } else { end };
                if end == node_of[i] && path.len() < 5 {
                    continue;
                }
                edges.push(Edge {
                    a: node_of[i],
                    b: end,
                    pts: path,
                    alive: true,
                });
            }
        }
        // Closed loops without any node (an o written as a clean ring).
        for &i in &on {
            if used[i] || node_of[i] != usize::MAX {
                continue;
            }
            let id = nodes.len();
            nodes.push(pt(i));
            node_of[i] = id;
            used[i] = true;
            let Some(first) = neighbours(i).into_iter().next() else {
                continue;
            };
            let (mut path, _) = walk(i, first, &mut used, &node_of);
            if path.last() != Some(&pt(i)) {
                path.push(pt(i));
            }
            edges.push(Edge {
                a: id,
                b: id,
                pts: path,
                alive: true,
            });
        }
        Graph { nodes, edges }
    }

    fn degree(&self) -> Vec<usize> {
        let mut d = vec![0; self.nodes.len()];
        for e in self.edges.iter().filter(|e| e.alive) {
            d[e.a] += 1;
            d[e.b] += 1;
        }
        d
    }

    fn prune_spurs(&mut self, spur: f64) -> bool {
        let mut changed = false;
        loop {
            let d = self.degree();
            let mut best: Option<(f64, usize)> = None;
            for (k, e) in self.edges.iter().enumerate() {
                if !e.alive || e.a == e.b {
                    continue;
                }
                let (da, db) = (d[e.a], d[e.b]);
                let spur_like = (da == 1 && db >= 3) || (db == 1 && da >= 3);
                let len = path_length(&e.pts);
                if spur_like && len < spur && best.is_none_or(|(l, _)| len < l) {
                    best = Some((len, k));
                }
            }
            match best {
                Some((_, k)) => {
                    self.edges[k].alive = false;
                    changed = true;
                    self.dissolve();
                }
                None => return changed,
            }
        }
    }

    fn merge_junctions(&mut self, merge: f64) {
        loop {
            let d = self.degree();
            let found = self.edges.iter().position(|e| {
                e.alive && e.a != e.b && d[e.a] >= 3 && d[e.b] >= 3 && path_length(&e.pts) < merge
            });
            let Some(k) = found else { return };
            let (a, b) = (self.edges[k].a, self.edges[k].b);
            self.edges[k].alive = false;
            let mid = (self.nodes[a] + self.nodes[b]) / 2.0;
            self.nodes[a] = mid;
            for e in self.edges.iter_mut().filter(|e| e.alive) {
                if e.a == b {
                    e.a = a;
                }
                if e.b == b {
                    e.b = a;
                }
                if e.a == a {
                    e.pts.insert(0, mid);
                }
                if e.b == a {
                    e.pts.push(mid);
                }
            }
            self.dissolve();
        }
    }

    /// Join the two edges at every node of degree 2 (not a loop) into one.
    fn dissolve(&mut self) {
        loop {
            let d = self.degree();
            let mut done = true;
            for (n, &dn) in d.iter().enumerate() {
                if dn != 2 {
                    continue;
                }
                let at: Vec<usize> = (0..self.edges.len())
                    .filter(|&k| {
                        self.edges[k].alive && (self.edges[k].a == n || self.edges[k].b == n)
                    })
                    .collect();
                if at.len() != 2 {
                    continue; // a self-loop
                }
                let (e1, e2) = (at[0], at[1]);
                let mut p1 = self.edges[e1].pts.clone();
                let mut other1 = self.edges[e1].a;
                if self.edges[e1].a == n {
                    p1.reverse();
                    other1 = self.edges[e1].b;
                }
                let mut p2 = self.edges[e2].pts.clone();
                let mut other2 = self.edges[e2].b;
                if self.edges[e2].b == n {
                    p2.reverse();
                    other2 = self.edges[e2].a;
                }
                p1.extend(p2.into_iter().skip(1));
                self.edges[e2].alive = false;
                self.edges[e1] = Edge {
                    a: other1,
                    b: other2,
                    pts: p1,
                    alive: true,
                };
                done = false;
                break;
            }
            if done {
                return;
            }
        }
    }

    /// The edge's points oriented to leave node `from`.
    fn oriented(&self, k: usize, from: usize) -> (Vec<Point>, usize) {
        let e = &self.edges[k];
        if e.a == from {
            (e.pts.clone(), e.b)
        } else {
            let mut p = e.pts.clone();
            p.reverse();
            (p, e.a)
        }
    }
}

/// Direction of a path at its start, measured over `reach` pixels.
fn leaving_direction(p: &[Point], reach: f64) -> Point {
    let Some(&first) = p.first() else {
        return Point::new(0.0, 0.0);
    };
    let far = p
        .iter()
        .find(|q| q.dist(first) >= reach)
        .or(p.last())
        .copied()
        .unwrap_or(first);
    let d = far - first;
    let n = d.norm();
    if n > 0.0 { d / n } else { d }
}

/// Trace a skeleton into strokes of pixel coordinates (pixel centres at +0.5), one per
/// connected component, components in writing order (left to right, small marks such as
/// dots after the strokes they belong to).
pub fn trace(skeleton: &Mask, opts: &TraceOptions) -> Vec<Vec<Point>> {
    let mut g = Graph::from_skeleton(skeleton);
    let isolated = g.degree().iter().map(|&d| d == 0).collect::<Vec<_>>();
    g.dissolve();
    g.prune_spurs(opts.spur);
    g.merge_junctions(opts.merge);
    g.prune_spurs(opts.spur);
    // Connected components of the graph.
    let n = g.nodes.len();
    let mut comp = vec![usize::MAX; n];
    let mut ncomp = 0;
    for s in 0..n {
        if comp[s] != usize::MAX {
            continue;
        }
        comp[s] = ncomp;
        let mut stack = vec![s];
        while let Some(v) = stack.pop() {
            for e in g.edges.iter().filter(|e| e.alive) {
                for (x, y) in [(e.a, e.b), (e.b, e.a)] {
                    if x == v && comp[y] == usize::MAX {
                        comp[y] = ncomp;
                        stack.push(y);
                    }
                }
            }
        }
        ncomp += 1;
    }
    let mut deg = g.degree();
    let mut visited = vec![false; g.edges.len()];
    let mut strokes = Vec::new();
    for c in 0..ncomp {
        let members: Vec<usize> = (0..n).filter(|&v| comp[v] == c).collect();
        let has_edges = g.edges.iter().any(|e| e.alive && comp[e.a] == c);
        if !has_edges {
            // An isolated dot.
            if let Some(&v) = members.first()
                && isolated[v]
            {
                strokes.push(vec![g.nodes[v]]);
            }
            continue;
        }
        // A closed loop alone (an o or O): written from its top, counter-clockwise on the
        // page (leaving to the left), as most hands do, so that every instance of a letter
        // starts at the same place and runs the same way.
        let loops: Vec<usize> = (0..g.edges.len())
            .filter(|&k| g.edges[k].alive && comp[g.edges[k].a] == c)
            .collect();
        if let [k] = loops[..]
            && g.edges[k].a == g.edges[k].b
            && !visited[k]
        {
            visited[k] = true;
            strokes.push(canonical_loop(&g.edges[k].pts));
            continue;
        }
        let key = |v: usize| g.nodes[v].x + g.nodes[v].y;
        let ends: Vec<usize> = members.iter().copied().filter(|&v| deg[v] == 1).collect();
        let pool = if ends.is_empty() { &members } else { &ends };
        let Some(&start) = pool
            .iter()
            .filter(|&&v| deg[v] > 0)
            .min_by(|&&a, &&b| key(a).total_cmp(&key(b)))
        else {
            continue;
        };
        let start = match top_of_loops(&g, c, &comp, opts.loop_start) {
            Some((k, i)) => {
                let v = split_edge(&mut g, k, i);
                if comp.len() < g.nodes.len() {
                    comp.push(c);
                }
                visited.resize(g.edges.len(), false);
                deg = g.degree();
                v
            }
            None => start,
        };
        let mut stroke = vec![g.nodes[start]];
        let mut cur = start;
        let mut dir: Option<Point> = None;
        loop {
            let open: Vec<usize> = (0..g.edges.len())
                .filter(|&k| {
                    g.edges[k].alive && !visited[k] && (g.edges[k].a == cur || g.edges[k].b == cur)
                })
                .collect();
            if let Some(&k) = open.iter().max_by(|&&k1, &&k2| {
                let score = |k: usize| {
                    let (p, _) = g.oriented(k, cur);
                    let d = leaving_direction(&p, opts.direction_reach);
                    match dir {
                        Some(din) => d.dot(din),
                        None => d.dot(Point::new(-0.6, 0.8)),
                    }
                };
                score(k1).total_cmp(&score(k2))
            }) {
                let (p, to) = g.oriented(k, cur);
                visited[k] = true;
                let mut back = p.clone();
                back.reverse();
                dir = Some(-leaving_direction(&back, opts.direction_reach));
                stroke.extend(p.into_iter().skip(1));
                cur = to;
                continue;
            }
            // Nothing left here: retrace drawn ink to the nearest node with undrawn edges.
            match shortest_to_open(&g, &visited, cur, c, &comp) {
                Some(path)
                    if path
                        .iter()
                        .map(|&(k, _)| path_length(&g.edges[k].pts))
                        .sum::<f64>()
                        > opts.retrace =>
                {
                    // Lift the pen instead: a new stroke from the nearest undrawn branch.
                    let to = path.last().map_or(cur, |&(k, from)| g.oriented(k, from).1);
                    strokes.push(std::mem::replace(&mut stroke, vec![g.nodes[to]]));
                    cur = to;
                    dir = None;
                }
                Some(path) => {
                    for (k, from) in path {
                        let (p, to) = g.oriented(k, from);
                        let mut back = p.clone();
                        back.reverse();
                        dir = Some(-leaving_direction(&back, opts.direction_reach));
                        stroke.extend(p.into_iter().skip(1));
                        cur = to;
                    }
                }
                None => break,
            }
        }
        strokes.push(stroke);
    }
    crate::geom::polyline::order_strokes(strokes)
}

/// True when edge `k` lies on a cycle of the graph (a self-loop, or its ends stay connected
/// without it).
fn on_cycle(g: &Graph, k: usize) -> bool {
    let e = &g.edges[k];
    if e.a == e.b {
        return true;
    }
    let mut seen = vec![false; g.nodes.len()];
    let mut stack = vec![e.a];
    seen[e.a] = true;
    while let Some(v) = stack.pop() {
        if v == e.b {
            return true;
        }
        for (j, f) in g.edges.iter().enumerate() {
            if j == k || !f.alive {
                continue;
            }
            for (x, y) in [(f.a, f.b), (f.b, f.a)] {
                if x == v && !seen[y] {
                    seen[y] = true;
                    stack.push(y);
                }
            }
        }
    }
    false
}

/// The topmost point of the loops of component `c` (edge, point index), when its loop
/// edges are at least `min_len` pixels long in all; `None` without loops or with
/// `min_len` 0.
fn top_of_loops(g: &Graph, c: usize, comp: &[usize], min_len: f64) -> Option<(usize, usize)> {
    if min_len <= 0.0 {
        return None;
    }
    let cyc: Vec<usize> = (0..g.edges.len())
        .filter(|&k| g.edges[k].alive && comp[g.edges[k].a] == c && on_cycle(g, k))
        .collect();
    let total: f64 = cyc.iter().map(|&k| path_length(&g.edges[k].pts)).sum();
    if total < min_len {
        return None;
    }
    cyc.iter()
        .flat_map(|&k| (0..g.edges[k].pts.len()).map(move |i| (k, i)))
        .min_by(|&(k1, i1), &(k2, i2)| g.edges[k1].pts[i1].y.total_cmp(&g.edges[k2].pts[i2].y))
}

/// Split edge `k` at its point `i` and return the node there (an existing end node when `i`
/// is an end of the edge).
fn split_edge(g: &mut Graph, k: usize, i: usize) -> usize {
    let e = g.edges[k].clone();
    if i == 0 {
        return e.a;
    }
    if i + 1 >= e.pts.len() {
        return e.b;
    }
    let v = g.nodes.len();
    g.nodes.push(e.pts[i]);
    g.edges[k] = Edge {
        a: e.a,
        b: v,
        pts: e.pts[..=i].to_vec(),
        alive: true,
    };
    g.edges.push(Edge {
        a: v,
        b: e.b,
        pts: e.pts[i..].to_vec(),
        alive: true,
    });
    v
}

/// A closed pixel loop rotated to start at its topmost point and running counter-clockwise
/// on the page (y down: from the top, towards smaller x), closed again at its start.
fn canonical_loop(pts: &[Point]) -> Vec<Point> {
    let mut ring: Vec<Point> = pts.to_vec();
    if ring.len() > 1 && ring.first() == ring.last() {
        ring.pop();
    }
    let Some(top) = (0..ring.len()).min_by(|&a, &b| ring[a].y.total_cmp(&ring[b].y)) else {
        return ring;
    };
    ring.rotate_left(top);
    // Signed area (shoelace, y down): positive means clockwise on the page.
    let n = ring.len();
    let area: f64 = (0..n)
        .map(|i| {
            let (p, q) = (ring[i], ring[(i + 1) % n]);
            p.x * q.y - q.x * p.y
        })
        .sum();
    if area > 0.0 {
        ring[1..].reverse();
    }
    if let Some(&first) = ring.first() {
        ring.push(first);
    }
    ring
}

/// Edges (with the node they are left from) along the shortest drawn path from `from` to
/// the nearest node of component `c` that still has an undrawn edge.
fn shortest_to_open(
    g: &Graph,
    visited: &[bool],
    from: usize,
    c: usize,
    comp: &[usize],
) -> Option<Vec<(usize, usize)>> {
    let n = g.nodes.len();
    let open_at = |v: usize| {
        g.edges
            .iter()
            .enumerate()
            .any(|(k, e)| e.alive && !visited[k] && (e.a == v || e.b == v))
    };
    let mut dist = vec![f64::INFINITY; n];
    let mut prev: Vec<Option<(usize, usize)>> = vec![None; n];
    let mut done = vec![false; n];
    dist[from] = 0.0;
    loop {
        let v = (0..n)
            .filter(|&v| !done[v] && comp[v] == c && dist[v].is_finite())
            .min_by(|&a, &b| dist[a].total_cmp(&dist[b]))?;
        done[v] = true;
        if v != from && open_at(v) {
            let mut path = Vec::new();
            let mut u = v;
            while let Some((k, p)) = prev[u] {
                path.push((k, p));
                u = p;
            }
            path.reverse();
            return Some(path);
        }
        for (k, e) in g.edges.iter().enumerate() {
            if !e.alive {
                continue;
            }
            for (x, y) in [(e.a, e.b), (e.b, e.a)] {
                if x == v {
                    let nd = dist[v] + path_length(&e.pts);
                    if nd < dist[y] {
                        dist[y] = nd;
                        prev[y] = Some((k, v));
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn draw(m: &mut Mask, pts: &[(isize, isize)]) {
        for w in pts.windows(2) {
            let (a, b) = (w[0], w[1]);
            let n = (b.0 - a.0).abs().max((b.1 - a.1).abs());
            for t in 0..=n {
                let x = a.0 + (b.0 - a.0) * t / n.max(1);
                let y = a.1 + (b.1 - a.1) * t / n.max(1);
                m.data[y as usize * m.width + x as usize] = true;
            }
        }
    }

    const OPTS: TraceOptions = TraceOptions {
        spur: 4.0,
        merge: 3.0,
        direction_reach: 6.0,
        loop_start: 0.0,
        retrace: f64::INFINITY,
    };

    #[test]
    fn cross_is_one_stroke_straight_through() {
        let mut m = Mask::new(40, 40);
        draw(&mut m, &[(5, 5), (35, 35)]);
        draw(&mut m, &[(35, 5), (5, 35)]);
        let s = trace(&m, &OPTS);
        assert_eq!(s.len(), 1);
        let st = &s[0];
        // Starts top-left, and the first leg goes through the centre to the bottom right.
        assert!(st[0].dist(Point::new(5.5, 5.5)) < 1.5, "{:?}", st[0]);
        let bottom_right = st
            .iter()
            .position(|p| p.dist(Point::new(35.5, 35.5)) < 1.5)
            .unwrap();
        let other = st
            .iter()
            .position(|p| {
                p.dist(Point::new(35.5, 5.5)) < 1.5 || p.dist(Point::new(5.5, 35.5)) < 1.5
            })
            .unwrap();
        assert!(bottom_right < other);
    }

    #[test]
    fn without_retracing_the_pen_lifts_and_no_ink_is_drawn_twice() {
        let mut m = Mask::new(40, 40);
        draw(&mut m, &[(5, 5), (35, 35)]);
        draw(&mut m, &[(35, 5), (5, 35)]);
        let len = |s: &[Vec<Point>]| s.iter().map(|p| path_length(p)).sum::<f64>();
        let diagonals = 2.0 * 30.0 * 2f64.sqrt();
        let once = trace(&m, &OPTS);
        assert_eq!(once.len(), 1);
        assert!(
            len(&once) > 1.3 * diagonals,
            "the retrace doubles half a diagonal"
        );
        let lifted = trace(
            &m,
            &TraceOptions {
                retrace: 0.0,
                ..OPTS
            },
        );
        assert!(lifted.len() >= 2, "{}", lifted.len());
        assert!(
            (len(&lifted) - diagonals).abs() < 0.1 * diagonals,
            "{} vs {diagonals}",
            len(&lifted)
        );
    }

    /// A ring of radius 10 px around (20, 25), as pixel positions.
    fn ring() -> Vec<(isize, isize)> {
        (0..=48)
            .map(|k| {
                let a = k as f64 / 48.0 * std::f64::consts::TAU;
                (
                    (20.0 + 10.0 * a.cos()).round() as isize,
                    (25.0 + 10.0 * a.sin()).round() as isize,
                )
            })
            .collect()
    }

    #[test]
    fn ring_and_separate_dot() {
        let mut m = Mask::new(40, 40);
        draw(&mut m, &ring());
        m.data[4 * 40 + 20] = true;
        let s = trace(&m, &OPTS);
        assert_eq!(s.len(), 2);
        assert!(s[0].len() > 40, "the ring comes first");
        assert_eq!(s[1].len(), 1, "then the dot");
    }

    #[test]
    fn a_letter_with_a_loop_starts_at_the_top_of_its_loop() {
        // An 'a': a ring, and a stem down its right side ending in a tail at the bottom
        // right (the stem's top does not poke out, so the only end point is the tail).
        let mut m = Mask::new(50, 50);
        draw(&mut m, &ring());
        draw(&mut m, &[(30, 25), (30, 38), (36, 42)]);
        let by_end = trace(&m, &OPTS);
        assert_eq!(by_end.len(), 1);
        assert!(by_end[0][0].y > 38.0, "without the rule: from the tail");
        let opts = TraceOptions {
            loop_start: 20.0,
            ..OPTS
        };
        let s = trace(&m, &opts);
        assert_eq!(s.len(), 1);
        let st = &s[0];
        assert!(
            st[0].y < 16.0 && (st[0].x - 20.5).abs() < 4.0,
            "{:?}",
            st[0]
        );
        // Counter-clockwise on the page: from the top towards the left.
        let later = st.iter().find(|p| p.dist(st[0]) > 4.0).unwrap();
        assert!(later.x < st[0].x, "{later:?}");
        // Every pixel of the letter is drawn.
        assert!(st.iter().any(|p| p.y > 40.0) && st.iter().any(|p| p.x < 12.0));
    }

    #[test]
    fn spur_is_pruned() {
        let mut m = Mask::new(40, 20);
        draw(&mut m, &[(2, 10), (37, 10)]);
        draw(&mut m, &[(20, 10), (20, 8)]);
        let s = trace(&m, &OPTS);
        assert_eq!(s.len(), 1);
        assert!(s[0].iter().all(|p| (p.y - 10.5).abs() < 1.0), "{:?}", s[0]);
    }
}
