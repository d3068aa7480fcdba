//! Homotopy classes of a planar query, labelled by winding numbers (`winding`): candidates
//! through single vertices, and the exact cheapest classes from a search over the roadmap
//! lifted by the labels (after Bhattacharya, Kumar and Likhachev, 2010).
//!
//! *Through a vertex* (`via_classes`): the start tree's path to v followed by the goal tree's
//! path from v, for every vertex v within the budget; their classes are told apart by hashes of
//! the ray crossings along both trees (one pass over each tree), and the cheapest path of each
//! hash is a candidate. This is cheap and finds the classes that leave the shortest route once.
//!
//! *Lifted search* (`cheapest_classes`): a state is a node with the signed ray crossings of the
//! path that reached it (the prefix's H-signature, sparse). Paths that reach the goal with
//! different crossings have different labels, so each goal state settled is a new class, and
//! A* (heuristic: the exact distance to the goal, admissible and consistent in the lifted graph
//! too) settles the goal states cheapest first: the first k are the k cheapest classes, each with
//! its cheapest path; when the queue runs dry, there is no other class within the budget.
//! Two restrictions keep the classes those of sensible paths. A prefix whose crossing count of
//! one ray reaches +-2 has gone all the way round that point (a loop or a spiral): such states
//! are not generated. A goal path that visits a node twice is dropped (its class is one of
//! loops). Each node keeps at most `per_node` settled states: with k classes wanted, k is
//! enough (k cheaper prefixes at a node would give k cheaper classes through the same suffix),
//! up to the two restrictions.

use super::winding::{PlanarLabels, Sides, MASKED_POINTS};
use crate::graph::search::{GraphPath, QueryGraph, Tree, NONE};
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};
use std::hash::{BuildHasherDefault, Hasher};

/// A multiply-rotate hasher for the small integer keys of the search (the default SipHash cost
/// a third of the search's time).
#[derive(Default)]
pub(crate) struct FastHasher(u64);

impl Hasher for FastHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    #[inline]
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
    #[inline]
    fn write_u32(&mut self, x: u32) {
        self.write_u64(x as u64);
    }
    #[inline]
    fn write_u8(&mut self, x: u8) {
        self.write_u64(x as u64);
    }
    #[inline]
    fn write_usize(&mut self, x: usize) {
        self.write_u64(x as u64);
    }
    fn finish(&self) -> u64 {
        self.0
    }
}

pub(crate) type FastMap<K, V> = HashMap<K, V, BuildHasherDefault<FastHasher>>;

/// Sparse crossing counts: (label point, count), ascending points, no zero counts.
type Sig = Vec<(u32, i8)>;

#[derive(Clone, Debug, Default)]
pub struct Classes {
    /// Cheapest path of each class found and its label, cheapest first.
    pub paths: Vec<(GraphPath, Vec<i32>)>,
    /// Every state within the budget was settled: there are no other classes within it (up to
    /// the restrictions in the module notes).
    pub exhausted: bool,
    /// Lifted states settled.
    pub settled: usize,
}

/// Interned signatures, known by their class hash (the sum of count x `point_word` over their
/// points: a crossing adds to it without building the signature; two signatures share a hash
/// with probability about 2^-64 per pair).
struct Sigs {
    all: Vec<Sig>,
    hash: Vec<u64>,
    index: FastMap<u64, u32>,
}

impl Sigs {
    fn new() -> Self {
        let mut index = FastMap::default();
        index.insert(0, 0);
        Sigs { all: vec![Vec::new()], hash: vec![0], index }
    }

    /// The signature after crossing `deltas` (one per point at most: a straight edge crosses a
    /// ray once) from `sig`, or NONE when a count would reach +-2.
    fn step(&mut self, sig: u32, deltas: &[(u32, i8)]) -> u32 {
        let base = &self.all[sig as usize];
        let mut h = self.hash[sig as usize];
        for &(p, d) in deltas {
            let cur = base.binary_search_by_key(&p, |x| x.0).map_or(0, |k| base[k].1);
            if (cur + d).abs() >= 2 {
                return NONE;
            }
            h = h.wrapping_add((d as i64 as u64).wrapping_mul(point_word(p as usize)));
        }
        if let Some(&c) = self.index.get(&h) {
            return c;
        }
        let mut out = base.clone();
        for &(p, d) in deltas {
            match out.binary_search_by_key(&p, |x| x.0) {
                Ok(k) if out[k].1 + d == 0 => {
                    out.remove(k);
                }
                Ok(k) => out[k].1 += d,
                Err(k) => out.insert(k, (p, d)),
            }
        }
        let c = self.all.len() as u32;
        self.all.push(out);
        self.hash.push(h);
        self.index.insert(h, c);
        c
    }
}

/// Per node: what a relaxation reads, in one cache line, and the node's first lifted state
/// (most nodes are reached in one class only: those stay as cheap as a plain search's).
#[derive(Clone, Copy)]
struct Slot {
    /// Exact distance to the goal (the heuristic).
    h: f64,
    cost: f64,
    sig: u32,
    /// Where the node lies with respect to the rays: its side masks (`PlanarLabels::sides`)
    /// when the labels have few enough points, else its ranks packed in the first word. An edge
    /// between nodes of equal keys crosses no ray.
    key: Sides,
    closed: bool,
}

/// Lifted states. Ids below the node count are the nodes' first states (in `slots`); later
/// states of a node are appended here and chained from `more`.
struct States {
    slots: Vec<Slot>,
    /// Lifted states settled per node.
    settled: Vec<u16>,
    parent: Vec<u32>,
    edge: Vec<u32>,
    more: Vec<u32>,
    /// Later states: node, signature, cost, closed, next state of the node.
    x_node: Vec<u32>,
    x_sig: Vec<u32>,
    x_cost: Vec<f64>,
    x_closed: Vec<bool>,
    x_next: Vec<u32>,
}

impl States {
    fn new(g: &QueryGraph, labels: &PlanarLabels, to_goal: &[f64]) -> Self {
        let nn = g.ov.num_nodes();
        let keys = node_keys(g, labels);
        let slots = (0..nn).map(|v| Slot { h: to_goal[v], cost: f64::INFINITY, sig: NONE, key: keys[v], closed: false }).collect();
        States {
            slots,
            settled: vec![0; nn],
            parent: vec![NONE; nn],
            edge: vec![NONE; nn],
            more: vec![NONE; nn],
            x_node: Vec::new(),
            x_sig: Vec::new(),
            x_cost: Vec::new(),
            x_closed: Vec::new(),
            x_next: Vec::new(),
        }
    }

    fn nn(&self) -> usize {
        self.slots.len()
    }

    #[inline]
    fn node(&self, x: u32) -> u32 {
        if (x as usize) < self.nn() {
            x
        } else {
            self.x_node[x as usize - self.nn()]
        }
    }

    #[inline]
    fn sig(&self, x: u32) -> u32 {
        if (x as usize) < self.nn() {
            self.slots[x as usize].sig
        } else {
            self.x_sig[x as usize - self.nn()]
        }
    }

    #[inline]
    fn cost(&self, x: u32) -> f64 {
        if (x as usize) < self.nn() {
            self.slots[x as usize].cost
        } else {
            self.x_cost[x as usize - self.nn()]
        }
    }

    #[inline]
    fn closed(&self, x: u32) -> bool {
        if (x as usize) < self.nn() {
            self.slots[x as usize].closed
        } else {
            self.x_closed[x as usize - self.nn()]
        }
    }

    fn close(&mut self, x: u32) {
        let n = self.nn();
        if (x as usize) < n {
            self.slots[x as usize].closed = true
        } else {
            self.x_closed[x as usize - n] = true
        }
    }

    /// Lower the cost of state x to c (reached from `parent` by `edge`) if that improves it.
    #[inline]
    fn improve(&mut self, x: u32, c: f64, parent: u32, edge: u32) -> bool {
        let n = self.nn();
        let (closed, cost) = if (x as usize) < n {
            let s = &mut self.slots[x as usize];
            (s.closed, &mut s.cost)
        } else {
            (self.x_closed[x as usize - n], &mut self.x_cost[x as usize - n])
        };
        if closed || c >= *cost {
            return false;
        }
        *cost = c;
        let xi = x as usize;
        if xi >= self.parent.len() {
            self.parent.resize(xi + 1, NONE);
            self.edge.resize(xi + 1, NONE);
        }
        self.parent[xi] = parent;
        self.edge[xi] = edge;
        true
    }

    /// The state of node u in class `sig`, created if needed.
    #[inline]
    fn find_or_add(&mut self, u: u32, sig: u32) -> u32 {
        let ui = u as usize;
        let s = &mut self.slots[ui];
        if s.sig == sig {
            return u;
        }
        if s.sig == NONE {
            s.sig = sig;
            return u;
        }
        let n = self.nn();
        let mut x = self.more[ui];
        while x != NONE {
            if self.x_sig[x as usize - n] == sig {
                return x;
            }
            x = self.x_next[x as usize - n];
        }
        let id = (n + self.x_node.len()) as u32;
        self.x_node.push(u);
        self.x_sig.push(sig);
        self.x_cost.push(f64::INFINITY);
        self.x_closed.push(false);
        self.x_next.push(self.more[ui]);
        self.more[ui] = id;
        id
    }

    /// The node path of a state, unless it visits a node twice.
    fn simple_path(&self, x: u32, visit: &mut [u32], stamp: u32) -> Option<GraphPath> {
        let mut nodes = Vec::new();
        let mut edges = Vec::new();
        let mut y = x;
        while y != NONE {
            let v = self.node(y);
            if visit[v as usize] == stamp {
                return None;
            }
            visit[v as usize] = stamp;
            nodes.push(v);
            if self.edge[y as usize] != NONE {
                edges.push(self.edge[y as usize]);
            }
            y = self.parent[y as usize];
        }
        nodes.reverse();
        edges.reverse();
        Some(GraphPath { nodes, edges, cost: self.cost(x) })
    }
}

/// Up to `k` cheapest classes of start-goal paths no longer than `budget`, searched with
/// `to_goal` (exact distances to the goal) as heuristic; at most `max_settled` lifted states.
pub fn cheapest_classes(g: &QueryGraph, labels: &PlanarLabels, to_goal: &[f64], budget: f64, k: usize, per_node: usize, max_settled: usize) -> Classes {
    let (s, t) = (g.ov.start_node(), g.ov.goal_node());
    let nn = g.ov.num_nodes();
    let mut out = Classes::default();
    if k == 0 || !to_goal[s as usize].is_finite() {
        out.exhausted = true;
        return out;
    }
    let mut sigs = Sigs::new();
    let mut st = States::new(g, labels, to_goal);
    st.slots[s as usize].sig = 0;
    st.slots[s as usize].cost = 0.0;
    let per_node = per_node.clamp(1, u16::MAX as usize) as u16;
    let mut heap: BinaryHeap<Reverse<(u64, u32)>> = BinaryHeap::new();
    heap.push(Reverse((to_goal[s as usize].to_bits(), s)));
    let mut deltas: Vec<(u32, i8)> = Vec::new();
    let mut visit = vec![u32::MAX; nn];
    let mut goals = 0u32;
    while let Some(Reverse((_, x))) = heap.pop() {
        let v = st.node(x);
        if st.closed(x) || st.settled[v as usize] >= per_node {
            continue;
        }
        if out.settled >= max_settled {
            return out;
        }
        st.close(x);
        st.settled[v as usize] += 1;
        out.settled += 1;
        let (sig, cost) = (st.sig(x), st.cost(x));
        if v == t {
            goals += 1;
            if let Some(path) = st.simple_path(x, &mut visit, goals) {
                out.paths.push((path, goal_label(g, labels, &sigs.all[sig as usize])));
                if out.paths.len() >= k {
                    return out;
                }
            }
            continue;
        }
        let qv = g.config(v);
        let kv = st.slots[v as usize].key;
        let masked = labels.len() <= MASKED_POINTS;
        g.for_each_neighbour(v, |u, w, e| {
            let ui = u as usize;
            let c = cost + w;
            let su = &mut st.slots[ui];
            let f = c + su.h;
            if f > budget {
                return;
            }
            let child = if su.key == kv {
                sig
            } else {
                deltas.clear();
                let push = |p: usize, d: i32| deltas.push((p as u32, d as i8));
                if masked {
                    labels.crossings_masked(qv, kv, g.config(u), su.key, push);
                } else {
                    labels.crossings(qv, g.config(u), push);
                }
                if deltas.is_empty() {
                    sig
                } else {
                    sigs.step(sig, &deltas)
                }
            };
            if child == NONE {
                return;
            }
            // The node's first state, as in a plain search; others through the chain.
            if su.sig == child || su.sig == NONE {
                if su.closed || c >= su.cost {
                    return;
                }
                su.sig = child;
                su.cost = c;
                st.parent[ui] = x;
                st.edge[ui] = e;
                heap.push(Reverse((f.to_bits(), u)));
            } else if st.settled[ui] < per_node {
                let y = st.find_or_add(u, child);
                if st.improve(y, c, x, e) {
                    heap.push(Reverse((f.to_bits(), y)));
                }
            }
        });
    }
    out.exhausted = true;
    out
}

/// The label of a goal path from its crossings: add the straight return to the start.
fn goal_label(g: &QueryGraph, labels: &PlanarLabels, sig: &Sig) -> Vec<i32> {
    let mut w = vec![0i32; labels.len()];
    for &(p, c) in sig {
        w[p as usize] += c as i32;
    }
    labels.crossings(g.config(g.ov.goal_node()), g.config(g.ov.start_node()), |p, d| w[p] += d);
    w
}

/// A fixed pseudo-random word per label point (SplitMix64 of its index): the class hash of a
/// path is the sum of its signed crossings times these words.
fn point_word(p: usize) -> u64 {
    let mut z = (p as u64).wrapping_add(1).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Per node: the class hash of the tree path between the tree's root and the node, taken in
/// the direction root -> node (`towards_root` false: the start tree) or node -> root (the goal
/// tree). Unreachable nodes get 0. `keys` are the nodes' side keys (`node_keys`).
fn tree_hashes(g: &QueryGraph, labels: &PlanarLabels, keys: &[Sides], tree: &Tree, towards_root: bool) -> Vec<u64> {
    let nn = tree.dist.len();
    let mut h = vec![0u64; nn];
    let mut done = vec![false; nn];
    let mut chain = Vec::new();
    for v0 in 0..nn {
        // Climb to a node already hashed (or the root), then hash back down.
        let mut v = v0 as u32;
        while !done[v as usize] && tree.parent[v as usize] != NONE {
            chain.push(v);
            v = tree.parent[v as usize];
        }
        done[v as usize] = true;
        while let Some(c) = chain.pop() {
            let p = tree.parent[c as usize];
            let mut x = h[p as usize];
            if keys[c as usize] != keys[p as usize] {
                let (a, b) = if towards_root { (c, p) } else { (p, c) };
                let add = |i: usize, d: i32| x = x.wrapping_add((d as i64 as u64).wrapping_mul(point_word(i)));
                edge_crossings(g, labels, keys, a, b, add);
            }
            h[c as usize] = x;
            done[c as usize] = true;
        }
    }
    h
}

/// Per node: where it lies with respect to the rays, as a key two nodes share when no ray runs
/// between them: its side masks (`PlanarLabels::sides`) when the labels have at most
/// `MASKED_POINTS` points, else its ranks packed in the first word.
fn node_keys(g: &QueryGraph, labels: &PlanarLabels) -> Vec<Sides> {
    let nn = g.ov.num_nodes() as u32;
    if labels.len() <= MASKED_POINTS {
        let (xs, ys): (Vec<f64>, Vec<f64>) = (0..nn).map(|v| (g.config(v)[0], g.config(v)[1])).unzip();
        labels.sides_of_all(&xs, &ys)
    } else {
        (0..nn).map(|v| (labels.ranks(g.config(v)).iter().fold(0u64, |acc, &x| acc << 16 | x as u64), 0)).collect()
    }
}

/// The ray crossings of the edge a -> b (nodes with `node_keys`).
#[inline]
fn edge_crossings(g: &QueryGraph, labels: &PlanarLabels, keys: &[Sides], a: u32, b: u32, f: impl FnMut(usize, i32)) {
    if labels.len() <= MASKED_POINTS {
        labels.crossings_masked(g.config(a), keys[a as usize], g.config(b), keys[b as usize], f);
    } else {
        labels.crossings(g.config(a), g.config(b), f);
    }
}

/// Vertices through which the two trees' paths form distinct classes within `budget`: for each
/// class hash, the vertex of cheapest start-tree + goal-tree cost, cheapest first.
pub fn via_classes(g: &QueryGraph, labels: &PlanarLabels, from_start: &Tree, from_goal: &Tree, budget: f64) -> Vec<(f64, u32)> {
    let keys = node_keys(g, labels);
    let (hs, hg) = rayon::join(|| tree_hashes(g, labels, &keys, from_start, false), || tree_hashes(g, labels, &keys, from_goal, true));
    let mut best: FastMap<u64, (f64, u32)> = FastMap::default();
    for v in 0..g.ov.num_nodes() {
        let c = from_start.dist[v] + from_goal.dist[v];
        if c.is_nan() || c > budget {
            continue;
        }
        let key = hs[v].wrapping_add(hg[v]);
        let e = best.entry(key).or_insert((c, v as u32));
        if (c, v as u32) < *e {
            *e = (c, v as u32);
        }
    }
    let mut out: Vec<(f64, u32)> = best.into_values().collect();
    out.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    out
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::collision::tests::planar_box_robot;
    use crate::collision::{Checker, World};
    use crate::geometry::{Iso, Piece, V3};
    use crate::graph::complex::Complex;
    use crate::graph::search::{shortest_tree, Mask, Overlay, SearchWs};
    use crate::sampling::sample_free;
    use nalgebra::Point3;
    use parry3d_f64::bounding_volume::Aabb;
    use std::sync::Arc;

    /// A 20 x 20 room with square pillars (half side 1.2) at the given centres, a roadmap of
    /// `n` samples, and a query from (-8, 0) to (8, 0).
    pub(crate) fn pillars(centres: &[(f64, f64)], n: usize, seed: u64) -> (Checker, Complex, Overlay) {
        let bounds = Aabb::new(Point3::new(-10.0, -10.0, -1.0), Point3::new(10.0, 10.0, 1.0));
        let pieces = centres.iter().map(|&(x, y)| Piece::cuboid(V3::new(1.2, 1.2, 1.0), Iso::translation(x, y, 0.0)).unwrap()).collect();
        let world = Arc::new(World::new(bounds, vec![("pillars".into(), Iso::identity(), pieces)]));
        let robot = Arc::new(planar_box_robot());
        let space = robot.space(&world.bounds, 0.05, 0.1);
        let c = Checker::new(world, robot, space);
        let (v, _) = sample_free(&c, n, seed, 1_000_000, None).unwrap();
        let cx = Complex::build(&c, v, 2.0);
        let (a, b) = (vec![-8.0, 0.0, 0.0], vec![8.0, 0.0, 0.0]);
        let link = |q: &[f64]| -> Vec<(u32, f64)> {
            let mut s = c.scratch();
            cx.kdtree.within(q, 2.0).into_iter().filter(|&(u, _)| c.motion_valid(q, cx.vertex(u as usize), false, &mut s)).collect()
        };
        let (sl, gl) = (link(&a), link(&b));
        let ov = Overlay::new(&cx, a, b, sl, gl, None);
        (c, cx, ov)
    }

    fn classes_of(centres: &[(f64, f64)], k: usize, budget: f64) -> (Classes, Vec<(f64, u32)>, PlanarLabels) {
        let (c, cx, ov) = pillars(centres, 1500, 3);
        let g = QueryGraph::new(&cx, &ov);
        let labels = PlanarLabels::new(&c).unwrap();
        let mut ws = SearchWs::default();
        let from_start = shortest_tree(&g, &Mask::default(), ov.start_node(), &mut ws);
        let from_goal = shortest_tree(&g, &Mask::default(), ov.goal_node(), &mut ws);
        let b = budget * from_goal.dist[ov.start_node() as usize];
        let found = cheapest_classes(&g, &labels, &from_goal.dist, b, k, k.max(8), usize::MAX);
        let via = via_classes(&g, &labels, &from_start, &from_goal, b);
        (found, via, labels)
    }

    #[test]
    fn one_pillar_has_two_classes_one_each_side() {
        let (found, _, labels) = classes_of(&[(0.0, 0.0)], 10, 1.5);
        assert!(found.exhausted, "fewer than k classes: the search must run dry");
        assert_eq!(found.paths.len(), 2);
        assert_eq!(labels.len(), 1);
        // The two ways round differ by one turn round the pillar; costs in order.
        assert_eq!((found.paths[0].1[0] - found.paths[1].1[0]).abs(), 1);
        assert!(found.paths[0].0.cost <= found.paths[1].0.cost);
    }

    #[test]
    fn two_pillars_have_four_classes_and_the_search_finds_them_cheapest_first() {
        let (found, via, _) = classes_of(&[(-3.0, 0.0), (3.0, 0.0)], 10, 1.5);
        assert!(found.exhausted);
        let labels: std::collections::HashSet<Vec<i32>> = found.paths.iter().map(|p| p.1.clone()).collect();
        assert_eq!(labels.len(), 4, "above/below each pillar, weaving included");
        assert_eq!(found.paths.len(), 4);
        assert!(found.paths.windows(2).all(|w| w[0].0.cost <= w[1].0.cost + 1e-9));
        // Paths through single vertices reach classes too (hashes per class, cheapest first).
        assert!(via.len() >= 2 && via.windows(2).all(|w| w[0].0 <= w[1].0));
    }

    #[test]
    fn k_caps_the_classes_and_a_tight_budget_leaves_only_the_shortest() {
        let (found, _, _) = classes_of(&[(-3.0, 0.0), (3.0, 0.0)], 2, 1.5);
        assert_eq!(found.paths.len(), 2);
        assert!(!found.exhausted);
        let (tight, _, _) = classes_of(&[(0.0, 0.0)], 10, 1.0 + 1e-9);
        assert_eq!(tight.paths.len(), 1, "only the shortest class fits a budget of 1x");
    }

    #[test]
    fn the_search_is_deterministic() {
        let (a, _, _) = classes_of(&[(-3.0, 1.0), (3.0, -1.0)], 10, 1.5);
        let (b, _, _) = classes_of(&[(-3.0, 1.0), (3.0, -1.0)], 10, 1.5);
        assert_eq!(a.paths, b.paths);
        assert_eq!(a.settled, b.settled);
    }
}
