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

/// The pixels of a skeleton: positions (pixel centres), 8-neighbours, and walks along
/// one-pixel-wide paths.
struct Pixels<'m> {
    s: &'m Mask,
}

/// No node: the marker in `node_of` for a pixel inside a path.
const NO_NODE: usize = usize::MAX;

impl Pixels<'_> {
    fn pt(&self, i: usize) -> Point {
        Point::new(
            (i % self.s.width) as f64 + 0.5,
            (i / self.s.width) as f64 + 0.5,
        )
    }

    fn neighbours(&self, i: usize) -> Vec<usize> {
        let w = self.s.width as isize;
        let (x, y) = ((i % self.s.width) as isize, (i / self.s.width) as isize);
        let mut out = Vec::with_capacity(8);
        for dy in -1..=1 {
            for dx in -1..=1 {
                if (dx, dy) != (0, 0) && self.s.get(x + dx, y + dy) {
                    out.push(((y + dy) * w + x + dx) as usize);
                }
            }
        }
        out
    }

    /// Walk from node pixel `start` through `first` along path pixels (marking them
    /// used) to the next node; returns the path and the node reached.
    fn walk(
        &self,
        start: usize,
        first: usize,
        used: &mut [bool],
        node_of: &[usize],
    ) -> (Vec<Point>, usize) {
        let mut path = vec![self.pt(start), self.pt(first)];
        let (mut prev, mut cur) = (start, first);
        used[cur] = true;
        loop {
            if node_of[cur] != NO_NODE && cur != first {
                return (path, node_of[cur]);
            }
            let next = self
                .neighbours(cur)
                .into_iter()
                .find(|&k| k != prev && (node_of[k] != NO_NODE || !used[k]));
            match next {
                Some(k) if node_of[k] != NO_NODE => {
                    path.push(self.pt(k));
                    return (path, node_of[k]);
                }
                Some(k) => {
                    used[k] = true;
                    path.push(self.pt(k));
                    prev = cur;
                    cur = k;
                    if k == start {
                        return (path, node_of[start]);
                    }
                }
                None => return (path, node_of[cur]),
            }
        }
    }
}

impl Graph {
    /// The graph of a skeleton: nodes at end points, junctions and isolated pixels (a
    /// clump of touching node pixels is one node, at its centroid), edges along the
    /// one-pixel paths between them, and a node on every closed ring that has none.
    fn from_skeleton(s: &Mask) -> Graph {
        let px = Pixels { s };
        let on: Vec<usize> = (0..s.data.len()).filter(|&i| s.data[i]).collect();
        let (nodes, mut node_of) = Self::nodes(&px, &on);
        let mut g = Graph {
            nodes,
            edges: Vec::new(),
        };
        let mut used = vec![false; s.data.len()];
        g.edges_between_nodes(&px, &on, &node_of, &mut used);
        g.rings(&px, &on, &mut node_of, &mut used);
        g
    }

    /// The nodes (end points, junctions, isolated pixels, touching ones merged) and the
    /// node of each pixel ([`NO_NODE`] for path pixels).
    fn nodes(px: &Pixels, on: &[usize]) -> (Vec<Point>, Vec<usize>) {
        let len = px.s.data.len();
        let mut node_of = vec![NO_NODE; len];
        let mut nodes: Vec<Point> = Vec::new();
        let mut is_node_px = vec![false; len];
        for &i in on {
            is_node_px[i] = px.neighbours(i).len() != 2;
        }
        for &i in on {
            if !is_node_px[i] || node_of[i] != NO_NODE {
                continue;
            }
            let id = nodes.len();
            let mut stack = vec![i];
            node_of[i] = id;
            let mut sum = Point::new(0.0, 0.0);
            let mut n = 0.0;
            while let Some(j) = stack.pop() {
                sum += px.pt(j);
                n += 1.0;
                for k in px.neighbours(j) {
                    if is_node_px[k] && node_of[k] == NO_NODE {
                        node_of[k] = id;
                        stack.push(k);
                    }
                }
            }
            nodes.push(sum / n);
        }
        (nodes, node_of)
    }

    /// The edges leaving every node: straight to a touching node, or along a path (short
    /// paths back to the same node are dropped).
    fn edges_between_nodes(
        &mut self,
        px: &Pixels,
        on: &[usize],
        node_of: &[usize],
        used: &mut [bool],
    ) {
        for &i in on {
            if node_of[i] == NO_NODE {
                continue;
            }
            for q in px.neighbours(i) {
                if node_of[q] != NO_NODE {
                    if node_of[q] != node_of[i] && i < q {
                        self.edges.push(Edge {
                            a: node_of[i],
                            b: node_of[q],
                            pts: vec![px.pt(i), px.pt(q)],
                            alive: true,
                        });
                    }
                    continue;
                }
                if used[q] {
                    continue;
                }
                let (path, end) = px.walk(i, q, used, node_of);
                let end = if end == NO_NODE { node_of[i] } else { end };
                if end == node_of[i] && path.len() < 5 {
                    continue;
                }
                self.edges.push(Edge {
                    a: node_of[i],
                    b: end,
                    pts: path,
                    alive: true,
                });
            }
        }
    }

    /// Closed loops without any node (an o written as a clean ring): a node at their
    /// first pixel and one edge around.
    fn rings(&mut self, px: &Pixels, on: &[usize], node_of: &mut [usize], used: &mut [bool]) {
        for &i in on {
            if used[i] || node_of[i] != NO_NODE {
                continue;
            }
            let id = self.nodes.len();
            self.nodes.push(px.pt(i));
            node_of[i] = id;
            used[i] = true;
            let Some(first) = px.neighbours(i).into_iter().next() else {
                continue;
            };
            let (mut path, _) = px.walk(i, first, used, node_of);
            if path.last() != Some(&px.pt(i)) {
                path.push(px.pt(i));
            }
            self.edges.push(Edge {
                a: id,
                b: id,
                pts: path,
                alive: true,
            });
        }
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
    let (comp, ncomp) = components(&g);
    let n = g.nodes.len();
    let mut t = Tracer {
        deg: g.degree(),
        visited: vec![false; g.edges.len()],
        g,
        comp,
        opts,
        strokes: Vec::new(),
    };
    for c in 0..ncomp {
        let members: Vec<usize> = (0..n).filter(|&v| t.comp[v] == c).collect();
        let has_edges = t.g.edges.iter().any(|e| e.alive && t.comp[e.a] == c);
        if !has_edges {
            // An isolated dot.
            if let Some(&v) = members.first()
                && isolated[v]
            {
                t.strokes.push(vec![t.g.nodes[v]]);
            }
            continue;
        }
        if t.lone_loop(c) {
            continue;
        }
        if let Some(start) = t.start(c, &members) {
            t.draw_from(start, c);
        }
    }
    crate::geom::polyline::order_strokes(t.strokes)
}

/// The connected component of every node, and how many there are.
fn components(g: &Graph) -> (Vec<usize>, usize) {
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
    (comp, ncomp)
}

/// The state of tracing a graph into strokes: the graph, each node's component and
/// degree, the edges drawn, and the strokes so far.
struct Tracer<'o> {
    g: Graph,
    comp: Vec<usize>,
    deg: Vec<usize>,
    visited: Vec<bool>,
    opts: &'o TraceOptions,
    strokes: Vec<Vec<Point>>,
}

impl Tracer<'_> {
    /// A closed loop alone in component `c` (an o or O): written from its top,
    /// counter-clockwise on the page (leaving to the left), as most hands do, so that
    /// every instance of a letter starts at the same place and runs the same way. True
    /// when the component was such a loop and is drawn.
    fn lone_loop(&mut self, c: usize) -> bool {
        let g = &self.g;
        let loops: Vec<usize> = (0..g.edges.len())
            .filter(|&k| g.edges[k].alive && self.comp[g.edges[k].a] == c)
            .collect();
        if let [k] = loops[..]
            && g.edges[k].a == g.edges[k].b
            && !self.visited[k]
        {
            self.visited[k] = true;
            self.strokes.push(canonical_loop(&g.edges[k].pts));
            return true;
        }
        false
    }

    /// Where to start drawing component `c`: the top of its loops when it has one long
    /// enough (split there into a node of its own), else its top-left end point (or
    /// node, when it has no end).
    fn start(&mut self, c: usize, members: &[usize]) -> Option<usize> {
        let key = |v: usize| self.g.nodes[v].x + self.g.nodes[v].y;
        let ends: Vec<usize> = members
            .iter()
            .copied()
            .filter(|&v| self.deg[v] == 1)
            .collect();
        let pool = if ends.is_empty() { members } else { &ends };
        let start = *pool
            .iter()
            .filter(|&&v| self.deg[v] > 0)
            .min_by(|&&a, &&b| key(a).total_cmp(&key(b)))?;
        Some(
            match top_of_loops(&self.g, c, &self.comp, self.opts.loop_start) {
                Some((k, i)) => {
                    let v = split_edge(&mut self.g, k, i);
                    if self.comp.len() < self.g.nodes.len() {
                        self.comp.push(c);
                    }
                    self.visited.resize(self.g.edges.len(), false);
                    self.deg = self.g.degree();
                    v
                }
                None => start,
            },
        )
    }

    /// Draw component `c` from node `start`: at each node the undrawn edge that goes on
    /// most straight, and when none is left, retrace drawn ink to the nearest node with
    /// undrawn edges, or lift the pen when that is farther than the retrace allowed.
    fn draw_from(&mut self, start: usize, c: usize) {
        let mut stroke = vec![self.g.nodes[start]];
        let mut cur = start;
        let mut dir: Option<Point> = None;
        loop {
            if let Some(k) = self.straightest(cur, dir) {
                self.visited[k] = true;
                dir = Some(self.follow(k, &mut cur, &mut stroke));
                continue;
            }
            match shortest_to_open(&self.g, &self.visited, cur, c, &self.comp) {
                Some(path)
                    if path
                        .iter()
                        .map(|&(k, _)| path_length(&self.g.edges[k].pts))
                        .sum::<f64>()
                        > self.opts.retrace =>
                {
                    // Lift the pen instead: a new stroke from the nearest undrawn branch.
                    let to = path
                        .last()
                        .map_or(cur, |&(k, from)| self.g.oriented(k, from).1);
                    let lifted = std::mem::replace(&mut stroke, vec![self.g.nodes[to]]);
                    self.strokes.push(lifted);
                    cur = to;
                    dir = None;
                }
                Some(path) => {
                    for (k, from) in path {
                        cur = from;
                        dir = Some(self.follow(k, &mut cur, &mut stroke));
                    }
                }
                None => break,
            }
        }
        self.strokes.push(stroke);
    }

    /// The undrawn edge at node `cur` that leaves closest to the direction `dir` of
    /// arrival (at the start: down and to the left, as a pen starts a letter).
    fn straightest(&self, cur: usize, dir: Option<Point>) -> Option<usize> {
        let g = &self.g;
        let open: Vec<usize> = (0..g.edges.len())
            .filter(|&k| {
                g.edges[k].alive && !self.visited[k] && (g.edges[k].a == cur || g.edges[k].b == cur)
            })
            .collect();
        let score = |k: usize| {
            let (p, _) = g.oriented(k, cur);
            let d = leaving_direction(&p, self.opts.direction_reach);
            match dir {
                Some(din) => d.dot(din),
                None => d.dot(Point::new(-0.6, 0.8)),
            }
        };
        open.into_iter()
            .max_by(|&k1, &k2| score(k1).total_cmp(&score(k2)))
    }

    /// Draw edge `k` from node `*cur` onto `stroke`, moving `*cur` to its other end;
    /// returns the direction of arrival there.
    fn follow(&self, k: usize, cur: &mut usize, stroke: &mut Vec<Point>) -> Point {
        let (p, to) = self.g.oriented(k, *cur);
        let mut back = p.clone();
        back.reverse();
        let dir = -leaving_direction(&back, self.opts.direction_reach);
        stroke.extend(p.into_iter().skip(1));
        *cur = to;
        dir
    }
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
