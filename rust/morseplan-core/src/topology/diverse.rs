//! Topologically diverse paths (paper, Definition 3) and their ranking (Definitions 4-6).
//!
//! One file (about 800 lines before its tests) on purpose: the two candidate sources, the
//! queue that merges them cheapest first and the two rules that keep or defer a candidate
//! share one candidate type, one search workspace and one budget; split by part, each part
//! would reach into the others' internals.
//!
//! The signature of a path is the sequence of critical points whose FC sets it visits
//! (consecutive repeats collapsed). Candidates come from two sources and are taken cheapest
//! first:
//!
//! * *blocking* (DESIGN.md): for every path kept, one child search per critical point of its
//!   signature with that point's FC vertices added to the blocked set (a vertex mask). Children
//!   are queued lazily with their parent's cost as a lower bound and searched only when they
//!   reach the front.
//! * *routing through* critical points (the paper: "uses the cluster information to direct paths
//!   through them"): with one shortest-path tree from the start and one from the goal, the
//!   cheapest path through each FC set comes at once; loops (out and back) are erased. This is
//!   what makes the set diverse when the shortest path meets no FC set at all, in which case
//!   blocking alone has nothing to block. Recorded in docs/decisions.md.
//!
//! Two rules choose among the candidates (`Diversity`):
//!
//! * `Signature`, the paper's plain rule: keep every candidate whose signature is new.
//! * `Homotopy` (the default): keep a candidate only if it is in a homotopy class no kept path
//!   is in, and no longer than `budget` times the shortest; the others with new signatures are
//!   *variants*, deferred and used only to fill the k slots when no more classes come.
//!   - For a planar robot the class is exact, the winding-number label (`winding`), and the
//!     candidates are steered to classes directly (`classes`): the cheapest path through each
//!     roadmap vertex (start tree, then goal tree) of every class those paths reach within the
//!     budget; if they give fewer than `min_classes` classes, the k cheapest classes of an
//!     exhaustive search over the roadmap lifted by the labels. So the first min(min_classes,
//!     N) kept paths are pairwise non-homotopic, N the classes of roadmap paths within the
//!     budget.
//!   - In any other dimension a candidate is a variant when it is visibility-deformable into
//!     one of the kept paths most like it (`homotopy::deformable`, the check deflection uses),
//!     and the generation is steered: a kept path also queues a child search that blocks its
//!     corridor (the roadmap vertices within omega of it, away from the start and goal), so
//!     that the next candidates go another way.
//!
//!   Once the k slots could be filled with variants, `STEER_SEARCHES` more searches look for
//!   a new class (none when the exhaustive search has run).
//!
//! The paper's ranking orders the kept paths; the fill-up variants follow them, ranked too.

use crate::collision::{Checker, Scratch};
use crate::graph::complex::Complex;
use crate::graph::search::{shortest_path_guided, shortest_tree, BitSet, GraphPath, Mask, QueryGraph, SearchWs, Tree, NONE};
use crate::progress::Cancel;
use crate::topology::classes::{cheapest_classes, via_classes, FastMap};
use crate::topology::homotopy::deformable;
use crate::topology::morse::Topology;
use crate::topology::winding::PlanarLabels;
use rayon::prelude::*;
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashSet};

/// Blocking searches run together (see `diverse_paths`).
const SEARCH_BATCH: usize = 4;
/// Kept paths a candidate is compared with by visibility deformation (the most similar in
/// critical points: a variant resembles its kept path in critical points too).
const DEFORM_AGAINST: usize = 2;
/// Motion checks one deformation test may spend, per sample of the two paths: a walk that
/// follows a variant needs about one per sample; a budget bounds the cost of clearing a path
/// that really goes another way (answered "not deformable", i.e. kept as new).
const DEFORM_CHECKS_PER_SAMPLE: usize = 2;
/// Sampling step of the deformation test, in connection radii (deflection samples every half
/// radius; telling variants apart needs no finer sweep than the roadmap's own edges).
const DEFORM_STEP: f64 = 1.0;
/// Searches the homotopy rule still runs for a new class once the k slots could be filled
/// with variants (the steering's allowance).
const STEER_SEARCHES: usize = 8;
/// States the exhaustive class search keeps per roadmap node: k (enough for the k cheapest
/// classes, see `classes`), at least 8.
const CLASS_STATES_PER_NODE_PER_K: usize = 1;
const CLASS_STATES_PER_NODE: usize = 8;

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
        // Judged whatever the ranking: a bad value is a mistake even where it is not used.
        if !(tolerance.is_finite() && tolerance >= 0.0) {
            return Err(crate::error::CoreError::config("tolerance", crate::error::short_number(tolerance), "must be finite and >= 0"));
        }
        match name {
            "paper" => Ok(Ranking::Paper { tolerance }),
            "vertex_count" => Ok(Ranking::VertexCount),
            _ => Err(crate::error::CoreError::config("ranking", name, format!("unknown ranking (valid: {})", Self::NAMES.join(", ")))),
        }
    }
}

/// Diverse paths per query when none is said.
pub const DEFAULT_K: usize = 10;
/// Shortest-path searches allowed per diverse path asked for.
pub const SEARCHES_PER_PATH: usize = 25;

/// Which candidates count as diverse (see the module notes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Diversity {
    /// A new homotopy class within the length budget; variants only fill up.
    Homotopy,
    /// The paper's plain rule: a new signature.
    Signature,
}

impl Diversity {
    pub const ALL: [Diversity; 2] = [Diversity::Homotopy, Diversity::Signature];

    pub fn name(self) -> &'static str {
        match self {
            Diversity::Homotopy => "homotopy",
            Diversity::Signature => "signature",
        }
    }

    pub fn parse(s: &str) -> crate::error::Result<Self> {
        Self::ALL
            .into_iter()
            .find(|d| d.name() == s)
            .ok_or_else(|| crate::error::CoreError::config("diversity", s, "unknown diversity (valid: homotopy, signature)"))
    }
}

/// Default `DiverseParams::budget`: candidate paths up to 1.5 times the shortest.
pub const DEFAULT_BUDGET: f64 = 1.5;
/// Default `DiverseParams::min_classes`.
pub const DEFAULT_MIN_CLASSES: usize = 3;

#[derive(Clone, Debug)]
pub struct DiverseParams {
    pub k: usize,
    pub max_searches: usize,
    pub ranking: Ranking,
    pub diversity: Diversity,
    /// Homotopy diversity: new classes count only up to this multiple of the shortest length.
    pub budget: f64,
    /// Homotopy diversity of planar robots: when the paths through single vertices give fewer
    /// classes than this, the exact (lifted) search runs, so that the first min(min_classes,
    /// N) paths are pairwise non-homotopic, N the roadmap's classes within the budget (k: the
    /// first min(k, N) are the cheapest classes, found exhaustively).
    pub min_classes: usize,
    /// Polled once per candidate: a set flag stops generation early (the caller then returns
    /// the "interrupted" error and discards the incomplete set).
    pub cancel: Cancel,
}

impl DiverseParams {
    pub fn new(k: usize) -> Self {
        DiverseParams {
            k,
            max_searches: k.saturating_mul(SEARCHES_PER_PATH),
            ranking: Ranking::Paper { tolerance: Ranking::DEFAULT_TOLERANCE },
            diversity: Diversity::Homotopy,
            budget: DEFAULT_BUDGET,
            min_classes: DEFAULT_MIN_CLASSES,
            cancel: Cancel::default(),
        }
    }

    pub fn validate(&self) -> crate::error::Result<()> {
        use crate::error::CoreError;
        if self.k == 0 {
            return Err(CoreError::config("k", 0, "must be > 0"));
        }
        if self.max_searches == 0 {
            return Err(CoreError::config("max_searches", 0, "must be > 0"));
        }
        if !(self.budget.is_finite() && self.budget >= 1.0) {
            return Err(CoreError::config(
                "budget",
                crate::error::short_number(self.budget),
                "must be a finite number >= 1 (a multiple of the shortest length)",
            ));
        }
        Ok(())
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
    /// Planar robots: the path's winding-number label (`winding`), one entry per label point;
    /// None for other robots.
    pub homotopy: Option<Vec<i32>>,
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

/// A candidate: a search still to run (`path` None; `cost` is its parent's, a lower bound) or
/// a path to judge.
struct Entry {
    cost: f64,
    seq: u64,
    /// Critical points whose FC sets the search blocks.
    blocked: Vec<u32>,
    /// Kept paths (indices) whose corridors the search blocks too (steering).
    corridor: Vec<u32>,
    path: Option<GraphPath>,
    /// From the class search: a new class by construction, whatever its signature.
    class_path: bool,
}

/// What the class search of a planar query found (homotopy diversity).
#[derive(Clone, Debug, Default)]
pub struct ClassReport {
    /// Classes found within the budget (at most k).
    pub found: usize,
    /// The budget was searched through: there are no more classes within it.
    pub exhausted: bool,
    /// Lifted states settled.
    pub settled: usize,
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
    /// The class search, when one ran.
    pub classes: Option<ClassReport>,
}

pub fn diverse_paths(g: &QueryGraph, topo: &Topology, checker: &Checker, labels: Option<&PlanarLabels>, p: &DiverseParams, ws: &mut SearchWs) -> DiverseSet {
    let (via, from_start, to_goal, via_cost) = paths_through_critical_points(g, topo, ws);
    let shortest = via_cost.iter().copied().fold(f64::INFINITY, f64::min).min(to_goal.dist[g.ov.start_node() as usize]);
    let mut gen = Generation::new(*g, topo, checker, labels, p, &to_goal.dist, via_cost, shortest);
    let mut classes = None;
    if let (Diversity::Homotopy, Some(l)) = (p.diversity, labels) {
        let (paths, report) = class_candidates(g, l, &from_start, &to_goal, gen.budget, p);
        // Children of kept paths only serve to fill up when the classes are fewer than k.
        gen.grow = report.found < p.k;
        gen.classes_exhausted = report.exhausted;
        classes = Some(report);
        for path in paths {
            gen.push(path.cost, Vec::new(), Vec::new(), Some(path), true);
        }
    }
    gen.push(0.0, Vec::new(), Vec::new(), None, false);
    for path in via {
        gen.push(path.cost, Vec::new(), Vec::new(), Some(path), false);
    }
    gen.run(ws);
    let searches = gen.searches;
    let paths = gen.finish();
    DiverseSet { paths, searches, to_goal: to_goal.dist, classes }
}

/// Paths in up to k distinct classes within the budget: first through single vertices (cheap);
/// then, if those give fewer than `min_classes` classes, the k cheapest classes of the lifted
/// search, which also tells when there are no more.
fn class_candidates(
    g: &QueryGraph,
    labels: &PlanarLabels,
    from_start: &Tree,
    from_goal: &Tree,
    budget: f64,
    p: &DiverseParams,
) -> (Vec<GraphPath>, ClassReport) {
    let k = p.k;
    let mut seen: HashSet<Vec<i32>> = HashSet::new();
    let mut out = Vec::new();
    let mut pos = Vec::new();
    for (_, v) in via_classes(g, labels, from_start, from_goal, budget) {
        if seen.len() >= k {
            break;
        }
        let path = through(g, from_start, from_goal, v, &mut pos);
        if path.as_ref().is_some_and(|x| x.cost <= budget && seen.insert(path_label(labels, g, &x.nodes))) {
            out.extend(path);
        }
    }
    let mut report = ClassReport { found: seen.len(), exhausted: false, settled: 0 };
    if seen.len() < p.min_classes.min(k) {
        let per_node = (CLASS_STATES_PER_NODE_PER_K * k).max(CLASS_STATES_PER_NODE);
        let lifted = cheapest_classes(g, labels, &from_goal.dist, budget, k, per_node, per_node * g.ov.num_nodes());
        report.exhausted = lifted.exhausted;
        report.settled = lifted.settled;
        for (path, label) in lifted.paths {
            seen.insert(label);
            out.push(path);
        }
        report.found = seen.len().min(k);
    }
    (out, report)
}

/// The start tree's path to v, then the goal tree's path from v, loops erased, shortcut.
fn through(g: &QueryGraph, from_start: &Tree, from_goal: &Tree, v: u32, pos: &mut Vec<u32>) -> Option<GraphPath> {
    let (Some((mut nodes, mut edges)), Some((back_nodes, back_edges))) = (from_start.path_to(v), from_goal.path_to(v)) else { return None };
    nodes.extend(back_nodes.iter().rev().skip(1));
    edges.extend(back_edges.iter().rev());
    let (nodes, _) = erase_loops(&nodes, &edges);
    Some(shortcut_with(g, &nodes, pos))
}

/// The state of one generation (see the module notes).
struct Generation<'a> {
    g: QueryGraph<'a>,
    topo: &'a Topology,
    checker: &'a Checker,
    labels: Option<&'a PlanarLabels>,
    p: &'a DiverseParams,
    entries: Vec<Entry>,
    heap: BinaryHeap<Reverse<(u64, u64, usize)>>,
    seq: u64,
    searches: usize,
    seen_blocks: HashSet<(Vec<u32>, Vec<u32>)>,
    seen_sigs: HashSet<Vec<u32>>,
    kept: Vec<DiversePath>,
    kept_labels: HashSet<Vec<i32>>,
    /// Per kept path: its corridor (steering without labels), else empty.
    corridors: Vec<Vec<u32>>,
    deferred: Vec<DiversePath>,
    via_cost: Vec<f64>,
    shortest: f64,
    /// Exact distances to the goal (the searches' heuristic).
    to_goal: &'a [f64],
    /// Longest path that may count as a new class.
    budget: f64,
    /// Queue the children of kept paths.
    grow: bool,
    /// The class search found every class within the budget.
    classes_exhausted: bool,
    /// Class paths queued and not judged yet.
    class_paths_left: usize,
    /// (searches run, paths kept) when the last new class came after the slots could be filled.
    full_at: Option<(usize, usize)>,
    /// The roadmap's largest degree (Definition 5).
    max_degree: f64,
    memo: Vec<u8>,
    scratch: Scratch,
    pool: Vec<SearchWs>,
}

impl<'a> Generation<'a> {
    #[allow(clippy::too_many_arguments)]
    fn new(
        g: QueryGraph<'a>,
        topo: &'a Topology,
        checker: &'a Checker,
        labels: Option<&'a PlanarLabels>,
        p: &'a DiverseParams,
        to_goal: &'a [f64],
        via_cost: Vec<f64>,
        shortest: f64,
    ) -> Self {
        let budget = p.budget * shortest * (1.0 + 1e-12);
        let mut seen_blocks = HashSet::new();
        seen_blocks.insert((Vec::new(), Vec::new()));
        Generation {
            g,
            topo,
            checker,
            labels,
            p,
            entries: Vec::new(),
            heap: BinaryHeap::new(),
            seq: 0,
            searches: 0,
            seen_blocks,
            seen_sigs: HashSet::new(),
            kept: Vec::new(),
            kept_labels: HashSet::new(),
            corridors: Vec::new(),
            deferred: Vec::new(),
            via_cost,
            shortest,
            to_goal,
            budget,
            grow: true,
            classes_exhausted: false,
            class_paths_left: 0,
            full_at: None,
            max_degree: max_degree(g.cx),
            memo: Vec::new(),
            scratch: checker.scratch(),
            pool: (0..SEARCH_BATCH).map(|_| SearchWs::default()).collect(),
        }
    }

    fn push(&mut self, cost: f64, blocked: Vec<u32>, corridor: Vec<u32>, path: Option<GraphPath>, class_path: bool) {
        self.class_paths_left += class_path as usize;
        self.entries.push(Entry { cost, seq: self.seq, blocked, corridor, path, class_path });
        self.heap.push(Reverse((cost.to_bits(), self.seq, self.entries.len() - 1)));
        self.seq += 1;
    }

    fn run(&mut self, ws: &mut SearchWs) {
        while let Some(Reverse((_, _, idx))) = self.heap.pop() {
            if self.kept.len() >= self.p.k || self.p.cancel.is_set() || self.filled() {
                break;
            }
            if self.entries[idx].path.is_none() {
                self.search_batch(idx, ws);
            } else {
                self.consider(idx);
            }
        }
        ws.expanded += self.pool.iter().map(|w| w.expanded).sum::<u64>();
    }

    /// Enough candidates to fill the k slots, and no more classes to expect: every class
    /// within the budget known and judged, or `STEER_SEARCHES` searches run since the slots
    /// could be filled without a new class turning up.
    fn filled(&mut self) -> bool {
        if self.kept.len() + self.deferred.len() < self.p.k {
            return false;
        }
        if self.classes_exhausted && self.class_paths_left == 0 {
            return true;
        }
        let since = *self.full_at.get_or_insert((self.searches, self.kept.len()));
        if self.kept.len() > since.1 {
            self.full_at = Some((self.searches, self.kept.len()));
            return false;
        }
        self.searches >= since.0 + STEER_SEARCHES
    }

    /// Search `idx` and the entries queued with the same key after it.
    fn search_batch(&mut self, idx: usize, ws: &mut SearchWs) {
        // The children of one kept path share its cost as their key and leave the queue one
        // after the other: search them together. A searched child's exact cost is never below
        // the key, so the queue's order, and the result, are those of searching them one by one
        // (a fixed batch size keeps it independent of the core count).
        let mut batch = vec![idx];
        while batch.len() < SEARCH_BATCH {
            match self.heap.peek() {
                Some(&Reverse((key, _, j))) if key == self.entries[idx].cost.to_bits() && self.entries[j].path.is_none() => {
                    self.heap.pop();
                    batch.push(j);
                }
                _ => break,
            }
        }
        batch.truncate(self.p.max_searches.saturating_sub(self.searches));
        self.searches += batch.len();
        let masks: Vec<BitSet> = batch.iter().map(|&j| self.mask(&self.entries[j])).collect();
        let (g, t) = (self.g, self.g.ov.goal_node());
        let s = g.ov.start_node();
        let h = self.to_goal;
        let search = |bits: &BitSet, w: &mut SearchWs| shortest_path_guided(&g, &Mask { blocked: Some(bits), ..Default::default() }, s, t, h, w);
        let found: Vec<Option<GraphPath>> =
            if batch.len() == 1 { vec![search(&masks[0], ws)] } else { masks.par_iter().zip(self.pool.par_iter_mut()).map(|(m, w)| search(m, w)).collect() };
        for (j, path) in batch.into_iter().zip(found) {
            if let Some(path) = path {
                let e = &mut self.entries[j];
                e.cost = path.cost;
                e.path = Some(path);
                self.heap.push(Reverse((e.cost.to_bits(), e.seq, j)));
            }
        }
    }

    /// The vertex mask of an entry's search: its blocked FC sets and corridors.
    fn mask(&self, e: &Entry) -> BitSet {
        let mut bits = fc_mask(self.topo, &e.blocked, self.g.ov.num_nodes());
        for &k in &e.corridor {
            for &v in &self.corridors[k as usize] {
                bits.insert(v as usize);
            }
        }
        bits
    }

    /// Judge a candidate path: keep it, defer it as a variant, or drop it.
    fn consider(&mut self, idx: usize) {
        let e = &self.entries[idx];
        let (path, blocked, corridor, class_path) = (e.path.clone().unwrap(), e.blocked.clone(), e.corridor.clone(), e.class_path);
        self.class_paths_left -= class_path as usize;
        let sig = signature(&path.nodes, &self.topo.fc_of);
        let new_sig = self.seen_sigs.insert(sig.clone());
        if !new_sig && (self.p.diversity == Diversity::Signature || !class_path) {
            return;
        }
        let label = self.labels.map(|l| path_label(l, &self.g, &path.nodes));
        let novel = match self.p.diversity {
            Diversity::Signature => true,
            Diversity::Homotopy => {
                path.cost <= self.budget
                    && match &label {
                        Some(l) => !self.kept_labels.contains(l),
                        None => !self.deformable_into_kept(&path, &sig),
                    }
            }
        };
        if novel {
            let dp = self.make(path, sig, blocked, &corridor, label);
            self.keep(dp, corridor);
        } else if new_sig {
            let dp = self.make(path, sig, blocked, &corridor, label);
            self.deferred.push(dp);
        }
    }

    fn make(&self, path: GraphPath, sig: Vec<u32>, blocked: Vec<u32>, corridor: &[u32], homotopy: Option<Vec<i32>>) -> DiversePath {
        // The path's cost bounds a repair only when it is the shortest path under the FC sets
        // deflection keeps blocked: not under a corridor, nor for a path routed or lifted.
        let mut lower_bound = sig.iter().map(|&c| self.via_cost[c as usize]).fold(self.shortest, f64::max);
        if !blocked.is_empty() && corridor.is_empty() {
            lower_bound = lower_bound.max(path.cost);
        }
        let scores = rank_scores_with(self.g.cx, &path, self.max_degree);
        DiversePath { path, signature: sig, blocked, scores, lower_bound, homotopy }
    }

    /// Keep a path and queue its children: one blocking search per critical point of its
    /// signature and, steering without labels, one that also blocks its corridor.
    fn keep(&mut self, dp: DiversePath, corridor: Vec<u32>) {
        let steer = self.p.diversity == Diversity::Homotopy && dp.homotopy.is_none();
        let me = self.kept.len() as u32;
        self.corridors.push(if steer { self.corridor_of(&dp.path) } else { Vec::new() });
        if let Some(l) = &dp.homotopy {
            self.kept_labels.insert(l.clone());
        }
        if self.grow {
            let cost = dp.path.cost;
            for &c in &dp.signature {
                if dp.blocked.contains(&c) {
                    continue;
                }
                let mut child = dp.blocked.clone();
                child.push(c);
                child.sort_unstable();
                self.push_child(cost, child, corridor.clone());
            }
            if steer && !self.corridors[me as usize].is_empty() {
                let mut wider = corridor.clone();
                wider.push(me);
                self.push_child(cost, dp.blocked.clone(), wider);
            }
        }
        self.kept.push(dp);
    }

    fn push_child(&mut self, cost: f64, blocked: Vec<u32>, corridor: Vec<u32>) {
        if self.seen_blocks.insert((blocked.clone(), corridor.clone())) {
            self.push(cost, blocked, corridor, None, false);
        }
    }

    /// The roadmap vertices within omega of a path, away from the start and goal (which the
    /// child search must still be able to leave and reach).
    fn corridor_of(&self, path: &GraphPath) -> Vec<u32> {
        let (g, space) = (&self.g, &self.g.cx.space);
        let rho = self.topo.omega;
        let (qs, qg) = (g.config(g.ov.start_node()), g.config(g.ov.goal_node()));
        let far = |q: &[f64], r: f64| space.distance(q, qs) > r && space.distance(q, qg) > r;
        let mut out = Vec::new();
        for &v in &path.nodes {
            let q = g.config(v);
            if !far(q, 2.0 * rho) {
                continue;
            }
            out.extend(g.cx.kdtree.within(q, rho).into_iter().map(|x| x.0).filter(|&u| far(g.cx.vertex(u as usize), rho)));
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Is the candidate visibility-deformable into one of the kept paths most like it?
    fn deformable_into_kept(&mut self, path: &GraphPath, sig: &[u32]) -> bool {
        let mut order: Vec<usize> = (0..self.kept.len()).collect();
        order.sort_by(|&x, &y| overlap(&self.kept[y].signature, sig).total_cmp(&overlap(&self.kept[x].signature, sig)));
        let step = DEFORM_STEP * self.g.cx.radius;
        for k in order.into_iter().take(DEFORM_AGAINST) {
            let a = &self.kept[k].path;
            let checks = DEFORM_CHECKS_PER_SAMPLE * (((a.cost + path.cost) / step) as usize + 2);
            if deformable(self.checker, &self.g, &a.nodes, &path.nodes, step, Some(checks), &mut self.memo, &mut self.scratch) {
                return true;
            }
        }
        false
    }

    /// The kept paths ranked, then as many ranked variants as the k slots still hold.
    fn finish(mut self) -> Vec<DiversePath> {
        let mut out = std::mem::take(&mut self.kept);
        rank(&mut out, self.p.ranking);
        let mut fill: Vec<DiversePath> = self.deferred.into_iter().take(self.p.k.saturating_sub(out.len())).collect();
        rank(&mut fill, self.p.ranking);
        out.extend(fill);
        out
    }
}

/// The winding-number label of a node path.
pub fn path_label(labels: &PlanarLabels, g: &QueryGraph, nodes: &[u32]) -> Vec<i32> {
    let configs: Vec<&[f64]> = nodes.iter().map(|&v| g.config(v)).collect();
    labels.label(&configs)
}

/// For every critical point, the cheapest start-goal path through one of its FC vertices,
/// with out-and-back loops erased; the trees of distances from the start and to the goal (the
/// latter is the heuristic of the blocking searches); and, per critical point, the cost of the
/// cheapest path through its FC set.
fn paths_through_critical_points(g: &QueryGraph, topo: &Topology, ws: &mut SearchWs) -> (Vec<GraphPath>, Tree, Tree, Vec<f64>) {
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
        out.extend(through(g, &from_start, &from_goal, via, &mut pos));
    }
    (out, from_start, from_goal, via_cost)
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
    let mut pos: FastMap<u32, usize> = FastMap::default();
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
    rank_scores_with(cx, path, max_degree(cx))
}

/// The largest vertex degree m of Definition 5.
pub fn max_degree(cx: &Complex) -> f64 {
    (0..cx.num_vertices()).map(|v| cx.degree(v)).max().unwrap_or(0) as f64
}

/// `rank_scores` with the largest degree given (it is the same for every path of a roadmap).
pub fn rank_scores_with(cx: &Complex, path: &GraphPath, max_degree: f64) -> RankScores {
    let n = cx.num_vertices();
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
                    b.scores
                        .visibility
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
        use crate::graph::search::{shortest_path, Mask, Overlay};
        use crate::sampling::sample_free;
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
            homotopy: None,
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

    fn generate(diversity: Diversity, min_classes: usize) -> (Vec<DiversePath>, Option<ClassReport>) {
        use crate::topology::classes::tests::pillars;
        use crate::topology::morse::MorseParams;
        let (c, cx, ov) = pillars(&[(-3.0, 1.0), (3.0, -1.0), (0.0, 5.5)], 1500, 3);
        let mp = MorseParams { omega: 2.0, critical_radius: 2.0, obstacle_target: 700, segment_length: 2.0, seed: 3, max_segments: 100_000 };
        let topo = Topology::build(&c, &cx, &mp, None);
        let labels = PlanarLabels::new(&c);
        let g = QueryGraph::new(&cx, &ov);
        let mut p = DiverseParams::new(10);
        p.diversity = diversity;
        p.min_classes = min_classes;
        let set = diverse_paths(&g, &topo, &c, labels.as_ref(), &p, &mut SearchWs::default());
        (set.paths, set.classes)
    }

    fn distinct_prefix(paths: &[DiversePath]) -> usize {
        let mut seen = HashSet::new();
        paths.iter().take_while(|p| seen.insert(p.homotopy.clone().unwrap())).count()
    }

    #[test]
    fn homotopy_diversity_puts_every_class_within_the_budget_first() {
        let (paths, report) = generate(Diversity::Homotopy, 10);
        let report = report.expect("a planar robot gets a class search");
        assert!(report.exhausted && report.found >= 4, "{report:?}");
        // The first `found` paths are pairwise non-homotopic and within the budget.
        assert_eq!(distinct_prefix(&paths), report.found);
        let shortest = paths.iter().map(|p| p.path.cost).fold(f64::INFINITY, f64::min);
        assert!(paths[..report.found].iter().all(|p| p.path.cost <= 1.5 * shortest + 1e-9));
        // Variants fill the rest, with signatures new among them.
        assert_eq!(paths.len(), 10);
        // The paper's ranking holds among the kept paths.
        let mut kept = paths[..report.found].to_vec();
        rank(&mut kept, Ranking::Paper { tolerance: 0.02 });
        assert_eq!(
            kept.iter().map(|p| p.path.cost.to_bits()).collect::<Vec<_>>(),
            paths[..report.found].iter().map(|p| p.path.cost.to_bits()).collect::<Vec<_>>()
        );
    }

    #[test]
    fn the_signature_rule_keeps_new_signatures_whatever_their_class() {
        let (paths, report) = generate(Diversity::Signature, 3);
        assert!(report.is_none(), "the plain rule runs no class search");
        let sigs: HashSet<&Vec<u32>> = paths.iter().map(|p| &p.signature).collect();
        assert_eq!(sigs.len(), paths.len());
        // Labels are still reported; the plain rule does not spread them as the homotopy rule does.
        let (homotopic, _) = generate(Diversity::Homotopy, 3);
        assert!(distinct_prefix(&homotopic) >= distinct_prefix(&paths));
        assert!(distinct_prefix(&homotopic) >= 3);
    }
}
