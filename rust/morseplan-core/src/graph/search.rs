//! Shortest paths over the complex: Dijkstra and A* on CSR adjacency, over a query's graph
//! (`overlay`: the roadmap with the start, the goal and a local tree's nodes joined to it) and
//! with vertex and edge masks, so that a sub-complex is a mask, never a copy of the graph.

use crate::space::ConfigSpace;
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};

pub use super::overlay::{roadmap_ids, Local, Overlay, QueryGraph};

pub const NONE: u32 = u32::MAX;

#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BitSet {
    words: Vec<u64>,
    len: usize,
}

impl BitSet {
    pub fn new(len: usize) -> Self {
        BitSet { words: vec![0; len.div_ceil(64)], len }
    }
    pub fn full(len: usize) -> Self {
        let mut b = Self::new(len);
        for i in 0..len {
            b.insert(i);
        }
        b
    }
    pub fn len(&self) -> usize {
        self.len
    }
    pub fn is_empty(&self) -> bool {
        self.words.iter().all(|&w| w == 0)
    }
    #[inline]
    pub fn contains(&self, i: usize) -> bool {
        i < self.len && (self.words[i >> 6] >> (i & 63)) & 1 == 1
    }
    #[inline]
    pub fn insert(&mut self, i: usize) {
        if i < self.len {
            self.words[i >> 6] |= 1 << (i & 63);
        }
    }
    #[inline]
    pub fn remove(&mut self, i: usize) {
        if i < self.len {
            self.words[i >> 6] &= !(1 << (i & 63));
        }
    }
    pub fn count(&self) -> usize {
        self.words.iter().map(|w| w.count_ones() as usize).sum()
    }
}

/// Which nodes and edges a search may use.
#[derive(Clone, Copy, Default)]
pub struct Mask<'a> {
    /// If set, only these nodes may be used.
    pub allowed: Option<&'a BitSet>,
    /// Nodes that may not be used.
    pub blocked: Option<&'a BitSet>,
    /// Edge ids that may not be used.
    pub blocked_edges: Option<&'a BitSet>,
}

impl Mask<'_> {
    #[inline]
    fn node_ok(&self, v: u32) -> bool {
        self.allowed.is_none_or(|a| a.contains(v as usize)) && !self.blocked.is_some_and(|b| b.contains(v as usize))
    }
    #[inline]
    fn edge_ok(&self, e: u32) -> bool {
        !self.blocked_edges.is_some_and(|b| b.contains(e as usize))
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct GraphPath {
    pub nodes: Vec<u32>,
    pub edges: Vec<u32>,
    pub cost: f64,
}

/// Priority queue of nodes by non-negative f64 key (a key's bits order like the key), ties to
/// the lower node id. A binary heap: on the House roadmap a full Dijkstra tree took 1.8 ms with
/// it against 3.2 ms with a radix heap, whose items kept moving between buckets (the bits of
/// nearby f64 keys differ low in the word).
#[derive(Clone, Default)]
struct KeyHeap {
    heap: BinaryHeap<Reverse<(u64, u32)>>,
}

impl KeyHeap {
    fn clear(&mut self) {
        self.heap.clear();
    }
    #[inline]
    fn push(&mut self, key: f64, item: u32) {
        self.heap.push(Reverse((key.max(0.0).to_bits(), item)));
    }
    #[inline]
    fn pop(&mut self) -> Option<u32> {
        self.heap.pop().map(|Reverse((_, item))| item)
    }
    /// The next item with its key.
    #[inline]
    fn pop_keyed(&mut self) -> Option<(f64, u32)> {
        self.heap.pop().map(|Reverse((key, item))| (f64::from_bits(key), item))
    }
}

/// Per-node search state, kept together so a relaxation touches one cache line.
#[derive(Clone, Copy, Default)]
struct NodeState {
    dist: f64,
    parent: u32,
    parent_edge: u32,
    /// Generation in which the node was reached / settled.
    seen: u32,
    closed: u32,
}

/// Reusable search buffers: generation stamps avoid clearing O(n) arrays per search.
#[derive(Clone, Default)]
pub struct SearchWs {
    nodes: Vec<NodeState>,
    gen: u32,
    heap: KeyHeap,
    /// Nodes settled over the lifetime of the workspace (a cost measure).
    pub expanded: u64,
}

impl SearchWs {
    fn reset(&mut self, n: usize) {
        if self.nodes.len() < n {
            self.nodes.resize(n, NodeState::default());
        }
        self.gen = self.gen.wrapping_add(1);
        if self.gen == 0 {
            self.nodes.iter_mut().for_each(|x| *x = NodeState::default());
            self.gen = 1;
        }
        self.heap.clear();
    }

    fn path_to(&self, target: u32) -> GraphPath {
        let mut nodes = vec![target];
        let mut edges = Vec::new();
        let mut v = target;
        while self.nodes[v as usize].parent != NONE {
            edges.push(self.nodes[v as usize].parent_edge);
            v = self.nodes[v as usize].parent;
            nodes.push(v);
        }
        nodes.reverse();
        edges.reverse();
        GraphPath { nodes, edges, cost: self.nodes[target as usize].dist }
    }
}

/// A* from `source` to `target` (Dijkstra when `space` is None). The heuristic is the metric
/// distance to the target, admissible and consistent because edge lengths are metric distances.
pub fn shortest_path(g: &QueryGraph, mask: &Mask, source: u32, target: u32, space: Option<&ConfigSpace>, ws: &mut SearchWs) -> Option<GraphPath> {
    if !mask.node_ok(source) || !mask.node_ok(target) {
        return None;
    }
    let goal_cfg = g.config(target);
    let h = |v: u32| space.map_or(0.0, |s| s.distance(g.config(v), goal_cfg));
    run(g, mask, source, ws, h, |v| v == target)?;
    Some(ws.path_to(target))
}

/// A* from `source` to `target` with a precomputed heuristic, e.g. the exact distances to the
/// target in the unmasked graph (a shortest-path tree from the target): admissible and
/// consistent for any mask, since masks only remove nodes and edges. With it, a search under a
/// mask settles little more than the nodes of its answer.
pub fn shortest_path_guided(g: &QueryGraph, mask: &Mask, source: u32, target: u32, h: &[f64], ws: &mut SearchWs) -> Option<GraphPath> {
    if !mask.node_ok(source) || !mask.node_ok(target) || !h[source as usize].is_finite() {
        return None;
    }
    run(g, mask, source, ws, |v| h[v as usize], |v| v == target)?;
    Some(ws.path_to(target))
}

/// Like `shortest_paths_to`, guided by a heuristic that must be a lower bound on the distance
/// to the nearest target (consistent): targets are still settled cheapest first, with far
/// fewer nodes settled.
pub fn shortest_paths_to_guided(
    g: &QueryGraph,
    mask: &Mask,
    source: u32,
    targets: &[u32],
    limit: usize,
    h: impl Fn(u32) -> f64,
    ws: &mut SearchWs,
) -> Vec<GraphPath> {
    if !mask.node_ok(source) {
        return Vec::new();
    }
    let mut remaining: HashMap<u32, ()> = targets.iter().filter(|&&t| mask.node_ok(t)).map(|&t| (t, ())).collect();
    let want = limit.min(remaining.len());
    let mut reached = Vec::new();
    let _ = run(g, mask, source, ws, h, |v| {
        if remaining.remove(&v).is_some() {
            reached.push(v);
        }
        reached.len() >= want
    });
    reached.into_iter().map(|t| ws.path_to(t)).collect()
}

/// Dijkstra from `source` until every reachable target is settled, or `limit` of them: one
/// search, many paths. Returns the reached targets' paths, cheapest first. A single target is
/// searched by A* when `space` is given.
pub fn shortest_paths_to(
    g: &QueryGraph,
    mask: &Mask,
    source: u32,
    targets: &[u32],
    limit: usize,
    space: Option<&ConfigSpace>,
    ws: &mut SearchWs,
) -> Vec<GraphPath> {
    if !mask.node_ok(source) {
        return Vec::new();
    }
    if targets.len() == 1 {
        return shortest_path(g, mask, source, targets[0], space, ws).into_iter().collect();
    }
    let mut remaining: HashMap<u32, ()> = targets.iter().filter(|&&t| mask.node_ok(t)).map(|&t| (t, ())).collect();
    let want = limit.min(remaining.len());
    let mut reached = Vec::new();
    let _ = run(
        g,
        mask,
        source,
        ws,
        |_| 0.0,
        |v| {
            if remaining.remove(&v).is_some() {
                reached.push(v);
            }
            reached.len() >= want
        },
    );
    reached.into_iter().map(|t| ws.path_to(t)).collect()
}

/// A full shortest-path tree from `source`: (distance, parent, parent edge) of every node
/// (infinity / NONE where unreachable).
pub struct Tree {
    pub dist: Vec<f64>,
    pub parent: Vec<u32>,
    pub parent_edge: Vec<u32>,
}

impl Tree {
    /// Nodes and edges from the tree's root to `v` (None if unreachable).
    pub fn path_to(&self, v: u32) -> Option<(Vec<u32>, Vec<u32>)> {
        if !self.dist[v as usize].is_finite() {
            return None;
        }
        let mut nodes = vec![v];
        let mut edges = Vec::new();
        let mut cur = v;
        while self.parent[cur as usize] != NONE {
            edges.push(self.parent_edge[cur as usize]);
            cur = self.parent[cur as usize];
            nodes.push(cur);
        }
        nodes.reverse();
        edges.reverse();
        Some((nodes, edges))
    }
}

pub fn shortest_tree(g: &QueryGraph, mask: &Mask, source: u32, ws: &mut SearchWs) -> Tree {
    let n = g.ov.num_nodes();
    let mut tree = Tree { dist: vec![f64::INFINITY; n], parent: vec![NONE; n], parent_edge: vec![NONE; n] };
    if !mask.node_ok(source) {
        return tree;
    }
    // Dijkstra written out over the tree's own arrays (a full tree settles every node: the
    // generation stamps of `run` buy nothing here, and the dense distances stay in cache).
    let mut settled = BitSet::new(n);
    let heap = &mut ws.heap;
    heap.clear();
    tree.dist[source as usize] = 0.0;
    heap.push(0.0, source);
    while let Some(v) = heap.pop() {
        if settled.contains(v as usize) {
            continue;
        }
        settled.insert(v as usize);
        ws.expanded += 1;
        let dv = tree.dist[v as usize];
        g.for_each_neighbour(v, |u, w, e| {
            let nd = dv + w;
            if nd < tree.dist[u as usize] && !settled.contains(u as usize) && mask.edge_ok(e) && mask.node_ok(u) {
                tree.dist[u as usize] = nd;
                tree.parent[u as usize] = v;
                tree.parent_edge[u as usize] = e;
                heap.push(nd, u);
            }
        });
    }
    tree
}

/// Best-first search core; `stop(v)` is asked as each node is settled.
fn run(g: &QueryGraph, mask: &Mask, source: u32, ws: &mut SearchWs, h: impl Fn(u32) -> f64, mut stop: impl FnMut(u32) -> bool) -> Option<()> {
    ws.reset(g.ov.num_nodes());
    let gen = ws.gen;
    ws.nodes[source as usize] = NodeState { dist: 0.0, parent: NONE, parent_edge: NONE, seen: gen, closed: 0 };
    ws.heap.push(h(source), source);
    while let Some(v) = ws.heap.pop() {
        let st = &mut ws.nodes[v as usize];
        if st.closed == gen {
            continue;
        }
        st.closed = gen;
        let dv = st.dist;
        ws.expanded += 1;
        if stop(v) {
            return Some(());
        }
        relax_from(g, v, dv, ws, &h, |u, e| mask.edge_ok(e) && mask.node_ok(u));
    }
    None
}

/// Relax the edges out of the settled node v (at distance dv) that `usable(u, edge)` allows:
/// A*'s step, shared by every search here. Nodes whose heuristic is infinite are not reached.
#[inline]
fn relax_from(g: &QueryGraph, v: u32, dv: f64, ws: &mut SearchWs, h: &impl Fn(u32) -> f64, usable: impl Fn(u32, u32) -> bool) {
    let gen = ws.gen;
    let (nodes, heap) = (&mut ws.nodes, &mut ws.heap);
    g.for_each_neighbour(v, |u, w, e| {
        let su = &mut nodes[u as usize];
        if su.closed == gen || !usable(u, e) {
            return;
        }
        let nd = dv + w;
        if su.seen != gen || nd < su.dist {
            let hu = h(u);
            if hu.is_infinite() {
                return;
            }
            *su = NodeState { dist: nd, parent: v, parent_edge: e, seen: gen, closed: su.closed };
            heap.push(nd + hu, u);
        }
    });
}

/// What a lazily validated search's caller says of an answer (`shortest_path_lazy`).
pub enum Verdict {
    /// The answer's edges are valid: done.
    Accept,
    /// The answer's last edge (into the target) is invalid: the search goes on without it.
    DropLast,
    /// Another edge is invalid: the caller searches again (with that edge gone).
    Restart,
}

/// How `shortest_path_lazy` ended.
pub enum LazyOutcome {
    Found(GraphPath),
    Restart,
    NoPath,
}

/// A* from `source` to `target` whose answers `judge` validates. An invalid last edge costs no
/// new search: the edges into the target are the only ones the answer's validation can rule
/// out without changing any other node's distance (the target is never expanded), so the
/// search resumes with the target's next best entry from the settled nodes. Used by static
/// queries whose target is the endpoint with the most unvalidated links.
pub fn shortest_path_lazy(
    g: &QueryGraph,
    source: u32,
    target: u32,
    space: &ConfigSpace,
    ws: &mut SearchWs,
    mut judge: impl FnMut(&GraphPath) -> Verdict,
) -> LazyOutcome {
    ws.reset(g.ov.num_nodes());
    let gen = ws.gen;
    let goal_cfg = g.config(target);
    let h = |v: u32| space.distance(g.config(v), goal_cfg);
    let mut dropped: Vec<u32> = Vec::new();
    ws.nodes[source as usize] = NodeState { dist: 0.0, parent: NONE, parent_edge: NONE, seen: gen, closed: 0 };
    ws.heap.push(h(source), source);
    while let Some((key, v)) = ws.heap.pop_keyed() {
        let st = &mut ws.nodes[v as usize];
        // An entry of the target older than a dropped answer (its key is below the target's
        // distance since then) is stale; the target's own heuristic is 0, so its key is its
        // distance.
        if st.closed == gen || (v == target && key < st.dist) {
            continue;
        }
        st.closed = gen;
        let dv = st.dist;
        ws.expanded += 1;
        if v == target {
            let path = ws.path_to(target);
            match judge(&path) {
                Verdict::Accept => return LazyOutcome::Found(path),
                Verdict::Restart => return LazyOutcome::Restart,
                Verdict::DropLast => {
                    dropped.push(*path.edges.last().expect("a path to the target has an edge"));
                    reopen_target(g, target, &dropped, ws);
                    continue;
                }
            }
        }
        relax_from(g, v, dv, ws, &h, |u, e| u != target || !dropped.contains(&e));
    }
    LazyOutcome::NoPath
}

/// The target open again after its best entry was dropped: its tentative distance the best
/// over its settled neighbours' remaining edges (open neighbours relax it when settled).
fn reopen_target(g: &QueryGraph, target: u32, dropped: &[u32], ws: &mut SearchWs) {
    let gen = ws.gen;
    let mut best: Option<(f64, u32, u32)> = None;
    g.for_each_neighbour(target, |u, w, e| {
        let su = &ws.nodes[u as usize];
        if su.closed == gen && !dropped.contains(&e) && best.is_none_or(|b| su.dist + w < b.0) {
            best = Some((su.dist + w, u, e));
        }
    });
    let st = &mut ws.nodes[target as usize];
    st.closed = 0;
    match best {
        Some((d, u, e)) => {
            *st = NodeState { dist: d, parent: u, parent_edge: e, seen: gen, closed: 0 };
            ws.heap.push(d, target);
        }
        None => st.seen = 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::tests::room_checker;
    use crate::graph::complex::Complex;
    use crate::sampling::sample_free;

    fn setup() -> (crate::collision::Checker, Complex) {
        let c = room_checker();
        let (v, _) = sample_free(&c, 600, 4, 1_000_000, None).unwrap();
        let cx = Complex::build(&c, v, 2.5);
        (c, cx)
    }

    fn overlay(cx: &Complex, a: usize, b: usize) -> Overlay {
        let s = cx.vertex(a).to_vec();
        let t = cx.vertex(b).to_vec();
        Overlay::new(cx, s, t, vec![(a as u32, 0.0)], vec![(b as u32, 0.0)], None)
    }

    /// The lazy search, its answers' last edges ruled out by a fixed rule, finds the shortest
    /// path of the graph without those edges (found again by plain A* there): resuming after a
    /// dropped entry of the target gives what a new search would.
    #[test]
    fn lazy_search_after_dropped_target_edges_matches_a_search_without_them() {
        let (c, cx) = setup();
        let mut ws = SearchWs::default();
        let mut rng = crate::rng::Rng::new(3, 1);
        let mut drops = 0;
        for _ in 0..60 {
            let (a, b) = (rng.below(cx.num_vertices()), rng.below(cx.num_vertices()));
            let goal = cx.vertex(b).to_vec();
            let links: Vec<(u32, f64)> = cx.kdtree.within(&goal, 2.5);
            let bad = |v: u32| v % 3 != 0; // links the "validation" refuses
            let ov = Overlay::new(&cx, cx.vertex(a).to_vec(), goal.clone(), vec![(a as u32, 0.0)], links.clone(), None);
            let g = QueryGraph::new(&cx, &ov);
            let lazy = shortest_path_lazy(&g, ov.start_node(), ov.goal_node(), &c.space, &mut ws, |p| {
                let last = p.nodes[p.nodes.len() - 2];
                if bad(last) {
                    drops += 1;
                    Verdict::DropLast
                } else {
                    Verdict::Accept
                }
            });
            let kept: Vec<(u32, f64)> = links.iter().copied().filter(|&(v, _)| !bad(v)).collect();
            let ov2 = Overlay::new(&cx, cx.vertex(a).to_vec(), goal, vec![(a as u32, 0.0)], kept, None);
            let g2 = QueryGraph::new(&cx, &ov2);
            let plain = shortest_path(&g2, &Mask::default(), ov2.start_node(), ov2.goal_node(), Some(&c.space), &mut ws);
            match (lazy, plain) {
                (LazyOutcome::Found(l), Some(p)) => {
                    assert!((l.cost - p.cost).abs() < 1e-9, "{} vs {}", l.cost, p.cost);
                    assert!(!bad(l.nodes[l.nodes.len() - 2]));
                }
                (LazyOutcome::NoPath, None) => {}
                (LazyOutcome::Found(l), None) => panic!("lazy found {} where none exists", l.cost),
                (_, Some(p)) => panic!("lazy found nothing where {} exists", p.cost),
                (LazyOutcome::Restart, None) => unreachable!("the judge never restarts"),
            }
        }
        assert!(drops > 60, "the test needs dropped entries ({drops})");
    }

    #[test]
    fn astar_equals_dijkstra_and_masks_are_respected() {
        let (c, cx) = setup();
        let mut ws = SearchWs::default();
        let n = cx.num_vertices();
        let mut checked = 0;
        for k in 0..30 {
            let (a, b) = ((k * 37) % n, (k * 91 + 5) % n);
            if cx.component[a] != cx.component[b] {
                continue;
            }
            let ov = overlay(&cx, a, b);
            let g = QueryGraph::new(&cx, &ov);
            let m = Mask::default();
            let d = shortest_path(&g, &m, ov.start_node(), ov.goal_node(), None, &mut ws).unwrap();
            let s = shortest_path(&g, &m, ov.start_node(), ov.goal_node(), Some(&c.space), &mut ws).unwrap();
            assert!((d.cost - s.cost).abs() < 1e-9);
            // Block the interior of the path: the new one avoids it and is not shorter.
            let mut blocked = BitSet::new(ov.num_nodes());
            for &v in &d.nodes[1..d.nodes.len() - 1] {
                if v != a as u32 && v != b as u32 {
                    blocked.insert(v as usize);
                }
            }
            let m2 = Mask { blocked: Some(&blocked), ..Default::default() };
            if let Some(p) = shortest_path(&g, &m2, ov.start_node(), ov.goal_node(), Some(&c.space), &mut ws) {
                assert!(p.nodes.iter().all(|&v| !blocked.contains(v as usize)));
                assert!(p.cost >= d.cost - 1e-9);
            }
            checked += 1;
        }
        assert!(checked > 10);
    }

    #[test]
    fn key_heap_pops_in_order() {
        let mut h = KeyHeap::default();
        h.clear();
        let mut rng = crate::rng::Rng::new(1, 1);
        let mut keys: Vec<f64> = (0..500).map(|_| rng.range(0.0, 100.0)).collect();
        for (i, &k) in keys.iter().enumerate() {
            h.push(k, i as u32);
        }
        // Monotone use: interleave pops with pushes above the last popped key.
        let mut last = 0.0;
        let mut popped = Vec::new();
        while let Some(i) = h.pop() {
            let k = keys[i as usize];
            assert!(k >= last);
            last = k;
            popped.push(k);
            if popped.len() % 50 == 0 && keys.len() < 600 {
                keys.push(last + 1.0);
                h.push(last + 1.0, (keys.len() - 1) as u32);
            }
        }
        assert_eq!(popped.len(), keys.len());
    }

    #[test]
    fn multi_target_returns_each_target_in_cost_order() {
        let (_c, cx) = setup();
        let mut ws = SearchWs::default();
        let ov = overlay(&cx, 0, 1);
        let g = QueryGraph::new(&cx, &ov);
        let targets: Vec<u32> = (2..40).filter(|&t| cx.component[t as usize] == cx.component[0]).collect();
        let paths = shortest_paths_to(&g, &Mask::default(), 0, &targets, usize::MAX, None, &mut ws);
        assert_eq!(paths.len(), targets.len());
        for w in paths.windows(2) {
            assert!(w[0].cost <= w[1].cost);
        }
        for p in &paths {
            let single = shortest_path(&g, &Mask::default(), 0, *p.nodes.last().unwrap(), None, &mut ws).unwrap();
            assert!((single.cost - p.cost).abs() < 1e-9);
        }
    }
}
