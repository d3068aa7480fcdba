//! Topologically diverse paths (paper, Definition 3) and their ranking (Definitions 4-6).
//!
//! The signature of a path is the sequence of critical points whose FC sets it visits
//! (consecutive repeats collapsed). Candidates come from two sources and are taken cheapest
//! first; a candidate is kept only if its signature is new:
//!
//! * *blocking* (DESIGN.md): for every path taken from the queue, one child search per critical
//!   point of its signature with that point's FC vertices added to the blocked set (a vertex
//!   mask). Children are queued lazily with their parent's cost as a lower bound and searched
//!   only when they reach the front.
//! * *routing through* critical points (the paper: "uses the cluster information to direct paths
//!   through them"): with one shortest-path tree from the start and one from the goal, the
//!   cheapest path through each FC set comes at once; loops (out and back) are erased. This is
//!   what makes the set diverse when the shortest path meets no FC set at all, in which case
//!   blocking alone has nothing to block. Recorded in docs/decisions.md.
//!
//! Among candidates with new signatures, a *variant* of a path already kept is deferred, and
//! used only if fewer than k paths remain otherwise; this keeps the k slots for different
//! corridors and homotopy classes instead of near-copies of one path. A candidate B is a variant
//! of a kept path A when B is *visibility-deformable* into A (Jaillet and Simeon, "Path
//! deformation roadmaps", 2008): walking along B, every waypoint not on A sees, by a valid
//! straight motion, a waypoint of A no earlier than the previous one it saw. Such paths are
//! homotopic (up to the waypoint spacing), in any dimension; paths that go round an obstacle on
//! different sides are not deformable. `defer_variants = false` gives the plain rule.

use crate::collision::{Checker, Scratch};
use crate::graph::complex::Complex;
use crate::progress::Cancel;
use crate::topology::morse::Topology;
use crate::graph::search::{shortest_path_guided, shortest_tree, BitSet, GraphPath, Mask, QueryGraph, SearchWs, Tree, NONE};
use rayon::prelude::*;
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap, HashSet};

/// Blocking searches run together (see `diverse_paths`).
const SEARCH_BATCH: usize = 4;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Ranking {
    /// Length first; paths within `tolerance` (relative) of the shortest of their group are
    /// ordered by node visibility (higher first), then edge expansiveness (lower first).
    Paper { tolerance: f64 },
    /// The authors' code: fewest vertices first (ties by length).
    VertexCount,
}

impl Ranking {
    pub const NAMES: [&'static str; 2] = ["paper", "vertex_count"];
    /// Relative length tolerance of the paper's ranking when none is given.
    pub const DEFAULT_TOLERANCE: f64 = 0.02;

    pub fn name(self) -> &'static str {
        match self {
            Ranking::Paper { .. } => "paper",
            Ranking::VertexCount => "vertex_count",
        }
    }

    pub fn parse(name: &str, tolerance: f64) -> crate::error::Result<Self> {
        match name {
            "paper" => {
                if !(tolerance.is_finite() && tolerance >= 0.0) {
                    return Err(crate::error::CoreError::config("tolerance", tolerance, "must be finite and >= 0"));
                }
                Ok(Ranking::Paper { tolerance })
            }
            "vertex_count" => Ok(Ranking::VertexCount),
            _ => Err(crate::error::CoreError::config("ranking", name, format!("unknown ranking (valid: {})", Self::NAMES.join(", ")))),
        }
    }
}

/// Diverse paths per query when none is said.
pub const DEFAULT_K: usize = 10;
/// Shortest-path searches allowed per diverse path asked for.
pub const SEARCHES_PER_PATH: usize = 25;

#[derive(Clone, Debug)]
pub struct DiverseParams {
    pub k: usize,
    pub max_searches: usize,
    pub ranking: Ranking,
    /// Defer candidates that are visibility-deformable into a kept path.
    pub defer_variants: bool,
    /// Polled once per candidate: a set flag stops generation early (the caller then returns
    /// the "interrupted" error and discards the incomplete set).
    pub cancel: Cancel,
}

impl DiverseParams {
    pub fn new(k: usize) -> Self {
        DiverseParams { k, max_searches: k.saturating_mul(SEARCHES_PER_PATH), ranking: Ranking::Paper { tolerance: Ranking::DEFAULT_TOLERANCE }, defer_variants: true, cancel: Cancel::default() }
    }
}

/// Jaccard index of two signatures taken as sets (0 when both are empty).
pub fn overlap(a: &[u32], b: &[u32]) -> f64 {
    let sa: HashSet<u32> = a.iter().copied().collect();
    let sb: HashSet<u32> = b.iter().copied().collect();
    let union = sa.union(&sb).count();
    if union == 0 {
        return 0.0;
    }
    sa.intersection(&sb).count() as f64 / union as f64
}

/// Is path `b` visibility-deformable into path `a` (see the module notes)? Motion checks are
/// cached in `seen` across calls of one generation.
pub fn deformable(g: &QueryGraph, checker: &Checker, a: &[u32], b: &[u32], seen: &mut HashMap<(u32, u32), bool>, s: &mut Scratch) -> bool {
    first_undeformable(g, checker, a, b, seen, s).is_none()
}

/// The index of the first waypoint of `b` that sees no admissible waypoint of `a` (None when
/// `b` is visibility-deformable into `a`).
pub fn first_undeformable(g: &QueryGraph, checker: &Checker, a: &[u32], b: &[u32], seen: &mut HashMap<(u32, u32), bool>, s: &mut Scratch) -> Option<usize> {
    let space = &g.cx.space;
    let pos: HashMap<u32, usize> = a.iter().enumerate().map(|(i, &v)| (v, i)).collect();
    let mut j = 0usize;
    for (ib, &vb) in b.iter().enumerate() {
        if let Some(&i) = pos.get(&vb) {
            if i >= j {
                j = i;
                continue;
            }
        }
        let qb = g.config(vb);
        let (best, _) = a[j..]
            .iter()
            .enumerate()
            .map(|(k, &va)| (j + k, space.distance(g.config(va), qb)))
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .unwrap_or((j, 0.0));
        j = best;
        let va = a[best];
        let key = (va.min(vb), va.max(vb));
        let visible = *seen.entry(key).or_insert_with(|| checker.motion_valid(g.config(va), qb, false, s));
        if !visible {
            return Some(ib);
        }
    }
    None
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RankScores {
    pub length: f64,
    /// Mean of (m - degree) over the path's roadmap vertices (Definition 5; higher is better).
    pub visibility: f64,
    /// Mean of (D - h) over the path's roadmap edges (Definition 6; lower is better).
    pub expansiveness: f64,
    pub vertices: usize,
}

#[derive(Clone, Debug)]
pub struct DiversePath {
    pub path: GraphPath,
    pub signature: Vec<u32>,
    /// Critical points whose FC sets were blocked to produce this path.
    pub blocked: Vec<u32>,
    pub scores: RankScores,
    /// A lower bound on the cost of any repair of this path by local deflection (which avoids
    /// the blocked FC sets and passes through the FC set of every critical point of the
    /// signature): the larger of the path's cost when it is the shortest path under its mask,
    /// and the cheapest start-goal cost through each FC set of the signature. It makes the early
    /// stop of Algorithm 1 exact.
    pub lower_bound: f64,
}

/// Signature of a path: critical points of the FC sets it visits, in order.
pub fn signature(nodes: &[u32], fc_of: &[u32]) -> Vec<u32> {
    let mut sig: Vec<u32> = Vec::new();
    for &v in nodes {
        if let Some(&c) = fc_of.get(v as usize) {
            if c != NONE && sig.last() != Some(&c) {
                sig.push(c);
            }
        }
    }
    sig
}

/// Vertex mask of the FC sets of `cps` over the query graph's nodes.
pub fn fc_mask(topo: &Topology, cps: &[u32], num_nodes: usize) -> BitSet {
    let mut b = BitSet::new(num_nodes);
    for &c in cps {
        for &v in &topo.feasible[c as usize] {
            b.insert(v as usize);
        }
    }
    b
}

struct Entry {
    /// Exact cost once searched, else the parent's cost (a lower bound).
    cost: f64,
    seq: u64,
    blocked: Vec<u32>,
    path: Option<GraphPath>,
}

/// The ranked diverse paths of a query, with what generating them learnt on the way.
#[derive(Clone, Debug, Default)]
pub struct DiverseSet {
    pub paths: Vec<DiversePath>,
    /// Shortest-path searches run.
    pub searches: usize,
    /// Exact distance from every node to the goal in the unmasked graph: an admissible,
    /// consistent heuristic for any later search towards the goal.
    pub to_goal: Vec<f64>,
}

pub fn diverse_paths(g: &QueryGraph, topo: &Topology, checker: &Checker, p: &DiverseParams, ws: &mut SearchWs) -> DiverseSet {
    let (s, t) = (g.ov.start_node(), g.ov.goal_node());
    let nn = g.ov.num_nodes();
    let mut visibility: HashMap<(u32, u32), bool> = HashMap::new();
    let mut scratch = checker.scratch();
    let mut searches = 0usize;
    let mut entries: Vec<Entry> = Vec::new();
    let mut heap: BinaryHeap<Reverse<(u64, u64, usize)>> = BinaryHeap::new();
    let mut seen_blocks: HashSet<Vec<u32>> = HashSet::new();
    let mut seen_sigs: HashSet<Vec<u32>> = HashSet::new();
    let mut out: Vec<DiversePath> = Vec::new();
    let mut deferred: Vec<(GraphPath, Vec<u32>, Vec<u32>)> = Vec::new();
    seen_blocks.insert(Vec::new());
    entries.push(Entry { cost: 0.0, seq: 0, blocked: Vec::new(), path: None });
    heap.push(Reverse((0f64.to_bits(), 0, 0)));
    let mut seq = 1u64;
    let (via, to_goal, via_cost) = paths_through_critical_points(g, topo, ws);
    let mut pool: Vec<SearchWs> = (0..SEARCH_BATCH).map(|_| SearchWs::default()).collect();
    let shortest_cost = via_cost.iter().copied().fold(f64::INFINITY, f64::min).min(to_goal.dist[s as usize]);
    let bound = |sig: &[u32], blocked: &[u32], cost: f64| -> f64 {
        let through = sig.iter().map(|&c| via_cost[c as usize]).fold(shortest_cost, f64::max);
        if blocked.is_empty() { through } else { through.max(cost) }
    };
    for path in via {
        entries.push(Entry { cost: path.cost, seq, blocked: Vec::new(), path: Some(path) });
        heap.push(Reverse((entries[entries.len() - 1].cost.to_bits(), seq, entries.len() - 1)));
        seq += 1;
    }
    while let Some(Reverse((_, _, idx))) = heap.pop() {
        if out.len() >= p.k || p.cancel.is_set() {
            break;
        }
        if entries[idx].path.is_none() {
            // The children of one kept path share its cost as their key and leave the queue one
            // after the other: search them together. A searched child's exact cost is never
            // below the key, so the queue's order, and the result, are those of searching them
            // one by one (a fixed batch size keeps it independent of the core count).
            let mut batch = vec![idx];
            while batch.len() < SEARCH_BATCH {
                match heap.peek() {
                    Some(&Reverse((key, _, j))) if key == entries[idx].cost.to_bits() && entries[j].path.is_none() => {
                        heap.pop();
                        batch.push(j);
                    }
                    _ => break,
                }
            }
            batch.truncate(p.max_searches.saturating_sub(searches));
            searches += batch.len();
            let search = |j: usize, w: &mut SearchWs| {
                let mask_bits = fc_mask(topo, &entries[j].blocked, nn);
                let mask = Mask { blocked: Some(&mask_bits), ..Default::default() };
                shortest_path_guided(g, &mask, s, t, &to_goal.dist, w)
            };
            let found: Vec<Option<GraphPath>> = if batch.len() == 1 {
                vec![search(batch[0], &mut *ws)]
            } else {
                batch.par_iter().zip(pool.par_iter_mut()).map(|(&j, w)| search(j, w)).collect()
            };
            for (j, path) in batch.into_iter().zip(found) {
                if let Some(path) = path {
                    let e = &mut entries[j];
                    e.cost = path.cost;
                    e.path = Some(path);
                    heap.push(Reverse((e.cost.to_bits(), e.seq, j)));
                }
            }
            continue;
        }
        let (cost, blocked) = (entries[idx].cost, entries[idx].blocked.clone());
        let path = entries[idx].path.clone().unwrap();
        let sig = signature(&path.nodes, &topo.fc_of);
        if !seen_sigs.insert(sig.clone()) {
            continue;
        }
        // Test against the most similar kept paths first: a variant is usually found at once.
        let is_variant = p.defer_variants && {
            let mut order: Vec<usize> = (0..out.len()).collect();
            order.sort_by(|&x, &y| overlap(&out[y].signature, &sig).total_cmp(&overlap(&out[x].signature, &sig)));
            // A variant resembles its kept path in critical points too: the three most similar
            // kept paths are enough to find it, and bound the cost of clearing a real newcomer.
            order.into_iter().take(3).any(|k| deformable(g, checker, &out[k].path.nodes, &path.nodes, &mut visibility, &mut scratch))
        };
        if is_variant {
            deferred.push((path, sig, blocked));
            continue;
        }
        for &c in &sig {
            let mut child = blocked.clone();
            if child.contains(&c) {
                continue;
            }
            child.push(c);
            child.sort_unstable();
            if seen_blocks.insert(child.clone()) {
                entries.push(Entry { cost, seq, blocked: child, path: None });
                heap.push(Reverse((cost.to_bits(), seq, entries.len() - 1)));
                seq += 1;
            }
        }
        let scores = rank_scores(g.cx, &path);
        let lower_bound = bound(&sig, &blocked, path.cost);
        out.push(DiversePath { path, signature: sig, blocked, scores, lower_bound });
    }
    // Not enough distinct corridors: fill up with the cheapest variants.
    for (path, sig, blocked) in deferred.into_iter().take(p.k.saturating_sub(out.len())) {
        let scores = rank_scores(g.cx, &path);
        let lower_bound = bound(&sig, &blocked, path.cost);
        out.push(DiversePath { path, signature: sig, blocked, scores, lower_bound });
    }
    rank(&mut out, p.ranking);
    ws.expanded += pool.iter().map(|w| w.expanded).sum::<u64>();
    DiverseSet { paths: out, searches, to_goal: to_goal.dist }
}

/// For every critical point, the cheapest start-goal path through one of its FC vertices,
/// with out-and-back loops erased; the tree of distances to the goal (the heuristic of the
/// blocking searches); and, per critical point, the cost of the cheapest path through its FC set.
fn paths_through_critical_points(g: &QueryGraph, topo: &Topology, ws: &mut SearchWs) -> (Vec<GraphPath>, Tree, Vec<f64>) {
    let mask = Mask::default();
    // The two trees are independent: grow them on both cores.
    let mut other = SearchWs::default();
    let (from_start, from_goal) = rayon::join(|| shortest_tree(g, &mask, g.ov.start_node(), ws), || shortest_tree(g, &mask, g.ov.goal_node(), &mut other));
    let mut out = Vec::new();
    let mut pos = Vec::new();
    let mut via_cost = vec![f64::INFINITY; topo.feasible.len()];
    for (c, set) in topo.feasible.iter().enumerate() {
        let best = set
            .iter()
            .map(|&v| (from_start.dist[v as usize] + from_goal.dist[v as usize], v))
            .filter(|x| x.0.is_finite())
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let Some((cost, via)) = best else { continue };
        via_cost[c] = cost;
        let (Some((mut nodes, mut edges)), Some((back_nodes, back_edges))) = (from_start.path_to(via), from_goal.path_to(via)) else { continue };
        nodes.extend(back_nodes.iter().rev().skip(1));
        edges.extend(back_edges.iter().rev());
        let (nodes, _) = erase_loops(&nodes, &edges);
        out.push(shortcut_with(g, &nodes, &mut pos));
    }
    (out, from_goal, via_cost)
}

/// Replace every detour that returns within one edge of an earlier vertex by that edge
/// (greedy, from the start). A shortest path has no such detour; a path forced through an FC
/// set keeps its detour only when no edge cuts it off, i.e. when it really goes round something.
pub fn shortcut(g: &QueryGraph, nodes: &[u32]) -> GraphPath {
    shortcut_with(g, nodes, &mut Vec::new())
}

/// `shortcut` with a reusable position index (one slot per query-graph node, NONE when off the
/// path; left all NONE on return), so that shortcutting many paths costs their length only.
fn shortcut_with(g: &QueryGraph, nodes: &[u32], pos: &mut Vec<u32>) -> GraphPath {
    pos.resize(g.ov.num_nodes(), NONE);
    // The last visit of a node (a loop-erased path visits each once).
    for (i, &v) in nodes.iter().enumerate() {
        pos[v as usize] = i as u32;
    }
    let mut out_n = vec![nodes[0]];
    let mut out_e = Vec::new();
    let mut cost = 0.0;
    let mut i = 0;
    while i + 1 < nodes.len() {
        // The furthest later node joined to this one by an edge.
        let mut j = i + 1;
        g.for_each_neighbour(nodes[i], |u, _, _| {
            let k = pos[u as usize];
            if k != NONE {
                j = j.max(k as usize);
            }
        });
        let (e, w) = g.edge_between(nodes[i], nodes[j]).expect("path neighbours are joined by an edge");
        out_n.push(nodes[j]);
        out_e.push(e);
        cost += w;
        i = j;
    }
    for &v in nodes {
        pos[v as usize] = NONE;
    }
    GraphPath { nodes: out_n, edges: out_e, cost }
}

/// Remove cycles from a walk (chronological loop erasure), keeping edges aligned with nodes.
pub fn erase_loops(nodes: &[u32], edges: &[u32]) -> (Vec<u32>, Vec<u32>) {
    let mut out_n: Vec<u32> = Vec::with_capacity(nodes.len());
    let mut out_e: Vec<u32> = Vec::with_capacity(edges.len());
    let mut pos: HashMap<u32, usize> = HashMap::new();
    for (i, &v) in nodes.iter().enumerate() {
        if let Some(&p) = pos.get(&v) {
            for w in out_n.drain(p + 1..) {
                pos.remove(&w);
            }
            out_e.truncate(p);
        } else {
            if i > 0 {
                out_e.push(edges[i - 1]);
            }
            pos.insert(v, out_n.len());
            out_n.push(v);
        }
    }
    (out_n, out_e)
}

pub fn rank_scores(cx: &Complex, path: &GraphPath) -> RankScores {
    let n = cx.num_vertices();
    let max_degree = (0..n).map(|v| cx.degree(v)).max().unwrap_or(0) as f64;
    let inner: Vec<usize> = path.nodes.iter().map(|&v| v as usize).filter(|&v| v < n).collect();
    let visibility = if inner.is_empty() { 0.0 } else { inner.iter().map(|&v| max_degree - cx.degree(v) as f64).sum::<f64>() / inner.len() as f64 };
    let road_edges: Vec<usize> = path.edges.iter().map(|&e| e as usize).filter(|&e| e < cx.num_edges()).collect();
    let expansiveness = if road_edges.is_empty() {
        0.0
    } else {
        road_edges
            .iter()
            .map(|&e| {
                let (a, b) = cx.edges[e];
                let d = cx.shortest_rejected[a as usize].min(cx.shortest_rejected[b as usize]);
                let d = if d.is_finite() { d } else { cx.radius };
                d - cx.edge_len[e]
            })
            .sum::<f64>()
            / road_edges.len() as f64
    };
    RankScores { length: path.cost, visibility, expansiveness, vertices: path.nodes.len() }
}

/// Order paths by the chosen ranking (stable and deterministic).
pub fn rank(paths: &mut Vec<DiversePath>, ranking: Ranking) {
    match ranking {
        Ranking::VertexCount => paths.sort_by(|a, b| a.scores.vertices.cmp(&b.scores.vertices).then(a.scores.length.total_cmp(&b.scores.length))),
        Ranking::Paper { tolerance } => {
            paths.sort_by(|a, b| a.scores.length.total_cmp(&b.scores.length));
            let mut ranked = Vec::with_capacity(paths.len());
            let mut rest: Vec<DiversePath> = std::mem::take(paths);
            rest.reverse();
            while let Some(first) = rest.pop() {
                let limit = first.scores.length * (1.0 + tolerance);
                let mut group = vec![first];
                while rest.last().is_some_and(|p| p.scores.length <= limit) {
                    group.push(rest.pop().unwrap());
                }
                group.sort_by(|a, b| {
                    b.scores.visibility
                        .total_cmp(&a.scores.visibility)
                        .then(a.scores.expansiveness.total_cmp(&b.scores.expansiveness))
                        .then(a.scores.length.total_cmp(&b.scores.length))
                });
                ranked.extend(group);
            }
            *paths = ranked;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shortcuts_cut_detours_that_an_edge_can_skip() {
        use crate::collision::tests::room_checker;
        use crate::graph::complex::Complex;
        use crate::sampling::sample_free;
        use crate::graph::search::{shortest_path, Mask, Overlay};
        let c = room_checker();
        let (v, _) = sample_free(&c, 500, 7, 1_000_000, None).unwrap();
        let cx = Complex::build(&c, v, 2.5);
        let (a, b) = (0usize, 1usize);
        let ov = Overlay::new(&cx, cx.vertex(a).to_vec(), cx.vertex(b).to_vec(), vec![(a as u32, 0.0)], vec![(b as u32, 0.0)], None);
        let g = QueryGraph::new(&cx, &ov);
        let mut ws = SearchWs::default();
        let p = shortest_path(&g, &Mask::default(), ov.start_node(), ov.goal_node(), None, &mut ws).unwrap();
        let again = shortcut(&g, &p.nodes);
        assert!((again.cost - p.cost).abs() < 1e-9, "a shortest path has nothing to cut");
        // A detour out along one neighbour and back: the shortcut removes it.
        let u = p.nodes[1];
        let w = cx.neighbours(u as usize)[0];
        let mut detour = vec![p.nodes[0], u, w, u];
        detour.extend_from_slice(&p.nodes[2..]);
        let cut = shortcut(&g, &detour);
        assert!(cut.cost <= p.cost + 1e-9);
        assert!(!cut.nodes.contains(&w) || p.nodes.contains(&w));
    }

    #[test]
    fn loop_erasure_removes_out_and_back_spikes() {
        // 0 -a-> 1 -b-> 2 -c-> 3 -d-> 2 -e-> 4
        let (n, e) = erase_loops(&[0, 1, 2, 3, 2, 4], &[10, 11, 12, 13, 14]);
        assert_eq!(n, vec![0, 1, 2, 4]);
        assert_eq!(e, vec![10, 11, 14]);
    }

    #[test]
    fn overlap_is_the_jaccard_index_of_signature_sets() {
        assert_eq!(overlap(&[], &[]), 0.0);
        assert_eq!(overlap(&[1, 2, 3], &[3, 4]), 0.25);
        assert_eq!(overlap(&[1, 2], &[2, 1, 2]), 1.0);
    }

    #[test]
    fn signature_collapses_repeats_and_skips_free_vertices() {
        let fc = vec![NONE, 3, 3, NONE, 1, NONE, 1, 2];
        assert_eq!(signature(&[0, 1, 2, 3, 4, 5, 6, 7, 100], &fc), vec![3, 1, 2]);
    }

    fn dp(len: f64, vis: f64, exp: f64, verts: usize) -> DiversePath {
        DiversePath {
            path: GraphPath { nodes: vec![], edges: vec![], cost: len },
            signature: vec![],
            blocked: vec![],
            scores: RankScores { length: len, visibility: vis, expansiveness: exp, vertices: verts },
            lower_bound: len,
        }
    }

    #[test]
    fn paper_ranking_breaks_near_ties_by_visibility_then_expansiveness() {
        let mut p = vec![dp(10.0, 1.0, 0.0, 5), dp(10.1, 3.0, 0.0, 9), dp(10.05, 3.0, -1.0, 7), dp(20.0, 9.0, 0.0, 2)];
        rank(&mut p, Ranking::Paper { tolerance: 0.02 });
        let lens: Vec<f64> = p.iter().map(|x| x.scores.length).collect();
        assert_eq!(lens, vec![10.05, 10.1, 10.0, 20.0]);
        rank(&mut p, Ranking::VertexCount);
        let verts: Vec<usize> = p.iter().map(|x| x.scores.vertices).collect();
        assert_eq!(verts, vec![2, 5, 7, 9]);
    }
}
