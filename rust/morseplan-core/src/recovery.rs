//! The recovery planner (paper, Algorithms 1 and 2), the T1 baseline (traffic density ordering,
//! after Wang et al., as adapted in the paper's Table 1) and the default planner: a space-time
//! search over the whole roadmap, also offered alone as "replan from scratch".
//!
//! Time: the robot moves at uniform speed and never waits; a configuration's time is its arc
//! length divided by the speed.

use crate::diverse::{fc_mask, DiversePath};
use crate::dynamic::{DynScratch, Obstacles};
use crate::roadmap::Roadmap;
use crate::search::{BitSet, GraphPath, Overlay, QueryGraph, SearchWs, NONE};
use std::collections::BinaryHeap;

/// Configurations per path on which T1 estimates traffic density.
pub const TRAFFIC_SAMPLES: usize = 400;

#[derive(Clone, Debug)]
pub struct PlanParams {
    /// Robot speed (metric units per second).
    pub speed: f64,
    /// Call the default planner when no diverse path can be used.
    pub fallback: bool,
    /// Arrival times kept per node by the default planner's space-time search, and a cap on
    /// its expansions.
    pub labels_per_node: usize,
    /// Arrival times kept per node by deflection's search (1: earliest arrival only, which
    /// measured as fast and as good as more on the House and Office benchmarks).
    pub deflect_labels: usize,
    /// Edges a segment's deflection may validate before it declares the segment congested.
    pub deflect_budget: usize,
    pub max_expansions: usize,
    /// Algorithm 1's cost-based early stop (off: scan every diverse path; same cost, slower).
    pub early_stop: bool,
}

impl Default for PlanParams {
    fn default() -> Self {
        PlanParams { speed: 1.0, fallback: true, labels_per_node: 3, deflect_labels: 1, deflect_budget: 2_000, max_expansions: 200_000, early_stop: true }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Strategy {
    /// A diverse path was valid as it is.
    Direct,
    /// A diverse path was repaired by local deflection.
    Deflected,
    /// The default planner (space-time search) found the path.
    Fallback,
    Failed,
}

impl Strategy {
    pub fn name(self) -> &'static str {
        match self {
            Strategy::Direct => "direct",
            Strategy::Deflected => "deflected",
            Strategy::Fallback => "fallback",
            Strategy::Failed => "failed",
        }
    }
}

/// What happened to one diverse path.
#[derive(Clone, Debug, PartialEq)]
pub struct Tried {
    /// Index into the ranked diverse paths.
    pub index: usize,
    pub valid: bool,
    /// Cost of the repaired path when deflection succeeded.
    pub deflected_cost: Option<f64>,
    /// T1 only: the path's traffic density (colliding samples / samples).
    pub density: Option<f64>,
}

#[derive(Clone, Debug)]
pub struct Plan {
    pub strategy: Strategy,
    pub reason: String,
    /// Solution as query-graph nodes (see search::Overlay) and its cost (length).
    pub nodes: Vec<u32>,
    pub cost: f64,
    /// Index of the diverse path the solution comes from.
    pub original: Option<usize>,
    pub tried: Vec<Tried>,
    pub checks: u64,
    pub expansions: u64,
}

impl Plan {
    fn failed(reason: impl Into<String>) -> Self {
        Plan { strategy: Strategy::Failed, reason: reason.into(), nodes: vec![], cost: f64::INFINITY, original: None, tried: vec![], checks: 0, expansions: 0 }
    }
}

/// The planner's view of one query among moving obstacles.
pub struct Problem<'a> {
    pub rm: &'a Roadmap,
    pub ov: &'a Overlay,
    pub obstacles: &'a Obstacles,
    pub params: &'a PlanParams,
    /// Exact static distance of every node to the goal (from diverse-path generation), used as
    /// the heuristic of searches towards the goal; the metric distance otherwise.
    pub to_goal: Option<&'a [f64]>,
}

impl<'a> Problem<'a> {
    fn graph(&self) -> QueryGraph<'a> {
        QueryGraph::new(&self.rm.complex, self.ov)
    }

    fn configs(&self, nodes: &[u32]) -> Vec<f64> {
        let g = self.graph();
        nodes.iter().flat_map(|&v| g.config(v).iter().copied()).collect()
    }

    /// Space-time validation of a node sequence leaving its first node at time t0: the first
    /// invalid segment, if any.
    fn invalid_segment(&self, nodes: &[u32], t0: f64, s: &mut DynScratch) -> Option<usize> {
        self.obstacles.first_invalid_segment(&self.rm.checker, &self.configs(nodes), t0, self.params.speed, s)
    }

    fn valid(&self, nodes: &[u32], t0: f64, s: &mut DynScratch) -> bool {
        self.invalid_segment(nodes, t0, s).is_none()
    }

    /// Is the robot's start hit by a moving body at t = 0?
    pub fn start_hit(&self, s: &mut DynScratch) -> Option<usize> {
        self.obstacles.hits_any(&self.rm.checker, &self.ov.start, 0.0, s)
    }

    /// Algorithm 1: walk the ranked diverse paths; keep a valid path as it is, deflect an
    /// invalid one; keep the best-cost candidate; stop as soon as no remaining path can beat it
    /// (each path's `lower_bound` bounds every repair of it, so the early stop returns the same
    /// cost as scanning every path); call the default planner when nothing worked.
    pub fn recover(&self, diverse: &[DiversePath], ws: &mut SearchWs) -> Plan {
        let mut s = self.obstacles.scratch(&self.rm.checker);
        if let Some(b) = self.start_hit(&mut s) {
            let mut p = Plan::failed(format!("the start is hit by moving obstacle '{}' at t = 0", self.obstacles.bodies[b].name));
            p.checks = s.checks;
            return p;
        }
        let n = diverse.len();
        let mut suffix_lb = vec![f64::INFINITY; n + 1];
        for i in (0..n).rev() {
            suffix_lb[i] = suffix_lb[i + 1].min(diverse[i].lower_bound);
        }
        let mut best: Option<(f64, Vec<u32>, usize, Strategy)> = None;
        let mut tried = Vec::new();
        for (i, dp) in diverse.iter().enumerate() {
            let candidate = if self.valid(&dp.path.nodes, 0.0, &mut s) {
                tried.push(Tried { index: i, valid: true, deflected_cost: None, density: None });
                Some((dp.path.cost, dp.path.nodes.clone(), Strategy::Direct))
            } else {
                // Only a repair cheaper than the best so far matters: deflection gives up as soon
                // as it cannot produce one (branch and bound; the result is unchanged).
                let bound = best.as_ref().map_or(f64::INFINITY, |b| b.0);
                let repaired = self.deflect(dp, bound, &mut s, ws);
                tried.push(Tried { index: i, valid: false, deflected_cost: repaired.as_ref().map(|r| r.cost), density: None });
                repaired.map(|r| (r.cost, r.nodes, Strategy::Deflected))
            };
            if let Some((cost, nodes, strategy)) = candidate {
                if best.as_ref().is_none_or(|b| cost <= b.0) {
                    best = Some((cost, nodes, i, strategy));
                }
            }
            if self.params.early_stop && best.as_ref().is_some_and(|b| b.0 <= suffix_lb[i + 1]) {
                break;
            }
        }
        match best {
            Some((cost, nodes, i, strategy)) => Plan { strategy, reason: String::new(), nodes, cost, original: Some(i), tried, checks: s.checks, expansions: ws.expanded },
            None => self.fallback(tried, "no diverse path is valid or can be deflected", &mut s, ws),
        }
    }

    fn fallback(&self, tried: Vec<Tried>, why: &str, s: &mut DynScratch, ws: &mut SearchWs) -> Plan {
        if !self.params.fallback {
            let mut p = Plan::failed(format!("{why} (fallback disabled)"));
            p.tried = tried;
            p.checks = s.checks;
            return p;
        }
        let mut p = self.space_time_search(s, ws);
        p.tried = tried;
        if p.strategy == Strategy::Failed {
            p.reason = format!("{why}, and the space-time search failed: {}", p.reason);
        }
        p
    }

    /// Algorithm 2: cut the path into segments between successive FC sets; for each, from the
    /// current start s' (at its arrival time), keep the original segment when it is valid, else
    /// search the sub-complex made of the regions the segment crosses for shortest paths from s'
    /// to the FC set that ends it (the goal for the last), validate them cheapest first, and
    /// when none is valid mask the edges found invalid and search again, until no path remains
    /// (congestion: the deflection fails). FC sets blocked to produce the path stay blocked, so a
    /// repair never costs less than the path's lower bound.
    pub fn deflect(&self, dp: &DiversePath, bound: f64, s: &mut DynScratch, ws: &mut SearchWs) -> Option<GraphPath> {
        let rm = self.rm;
        let topo = rm.topology.as_ref()?;
        let g = self.graph();
        let nodes = &dp.path.nodes;
        let n = rm.complex.num_vertices();
        let fc = |v: u32| if (v as usize) < n { topo.fc_of[v as usize] } else { NONE };
        // Segment ends: the first vertex of every run of vertices in one FC set, then the goal.
        let mut keys = vec![0usize];
        for k in 1..nodes.len() {
            let c = fc(nodes[k]);
            if c != NONE && c != fc(nodes[k - 1]) {
                keys.push(k);
            }
        }
        if *keys.last().unwrap() != nodes.len() - 1 {
            keys.push(nodes.len() - 1);
        }
        let blocked = fc_mask(topo, &dp.blocked, self.ov.num_nodes());
        let (mut cur, mut t, mut cost) = (nodes[0], 0.0, 0.0);
        let mut out_nodes = vec![cur];
        let mut out_edges = Vec::new();
        for w in keys.windows(2) {
            let (a, b) = (w[0], w[1]);
            let last = b == nodes.len() - 1;
            let targets: Vec<u32> = if last { vec![nodes[b]] } else { topo.feasible[fc(nodes[b]) as usize].clone() };
            let target_cp = (!last).then(|| topo.critical_config(fc(nodes[b]) as usize));
            // The original segment, when we are still on it and it is valid.
            let remaining = |v: u32| self.to_goal.map_or(0.0, |h| h[v as usize]);
            if cost + remaining(cur) >= bound {
                return None;
            }
            if cur == nodes[a] {
                let seg = &nodes[a..=b];
                if self.valid(seg, t, s) {
                    let c: f64 = dp.path.edges[a..b].iter().map(|&e| edge_len(&g, e)).sum();
                    out_nodes.extend_from_slice(&seg[1..]);
                    out_edges.extend_from_slice(&dp.path.edges[a..b]);
                    cost += c;
                    t += c / self.params.speed;
                    cur = nodes[b];
                    continue;
                }
            }
            let allowed = self.sub_complex(&nodes[a..=b], &targets, cur, &blocked);
            let budget = bound - cost;
            let repl = self.replace_segment(&g, cur, &targets, target_cp, &allowed, &nodes[a..=b], t, budget, s, ws)?;
            out_nodes.extend_from_slice(&repl.nodes[1..]);
            out_edges.extend_from_slice(&repl.edges);
            cost += repl.cost;
            t += repl.cost / self.params.speed;
            cur = *repl.nodes.last().unwrap();
        }
        Some(GraphPath { nodes: out_nodes, edges: out_edges, cost })
    }

    /// Nodes of the regions an original segment crosses, with the segment's current start and
    /// targets, minus the blocked FC sets.
    fn sub_complex(&self, segment: &[u32], targets: &[u32], cur: u32, blocked: &BitSet) -> BitSet {
        let topo = self.rm.topology.as_ref().unwrap();
        let n = self.rm.complex.num_vertices();
        let mut regions: Vec<u32> = segment.iter().filter(|&&v| (v as usize) < n).map(|&v| topo.region[v as usize]).filter(|&r| r != NONE).collect();
        regions.sort_unstable();
        regions.dedup();
        let mut allowed = BitSet::new(self.ov.num_nodes());
        for &r in &regions {
            for &v in &topo.members[r as usize] {
                if !blocked.contains(v as usize) {
                    allowed.insert(v as usize);
                }
            }
        }
        for &v in segment.iter().chain(targets).chain([&cur, &self.ov.start_node(), &self.ov.goal_node()]) {
            if !blocked.contains(v as usize) {
                allowed.insert(v as usize);
            }
        }
        allowed
    }

    /// Lines 3-8 of Algorithm 2 for one segment: shortest paths from `from` to the targets in
    /// the sub-complex, validated against the obstacles, invalid edges removed, until a valid
    /// one is found or none remains. Done as one best-first search that validates each edge
    /// lazily, when the search first wants to leave a node by it, at the time the robot would
    /// leave: an edge found invalid is dropped for that arrival time (another arrival time may
    /// still use it; each node keeps up to `deflect_labels` arrival times). The first target
    /// settled is the cheapest path whose every edge is valid when it is traversed, which is
    /// what the paper's plan / validate / remove loop converges to, without re-planning from
    /// scratch after every invalid edge.
    ///
    /// A replacement must also be deformable into the original segment (`deformation_block`):
    /// staying inside the segment's regions does not by itself keep the homotopy class when a
    /// region wraps round a small obstacle, and the paper's Theorem 1 promises the class is
    /// kept. Paths that cannot end below `budget` (cost so far plus the exact distance left) are
    /// not explored, and a segment whose search validates more than `deflect_budget` edges is
    /// declared congested.
    #[allow(clippy::too_many_arguments)]
    fn replace_segment(&self, g: &QueryGraph, from: u32, targets: &[u32], target_cp: Option<&[f64]>, allowed: &BitSet, original: &[u32], t: f64, budget: f64, s: &mut DynScratch, _ws: &mut SearchWs) -> Option<GraphPath> {
        let space = &self.rm.checker.space;
        let omega = self.rm.topology.as_ref().map_or(0.0, |tp| tp.omega);
        let goal = self.ov.goal_node();
        let remaining = |v: u32| self.to_goal.map_or(0.0, |h| h[v as usize]);
        let mut is_target = BitSet::new(self.ov.num_nodes());
        for &v in targets {
            is_target.insert(v as usize);
        }
        // Lower bound on the distance to the targets (consistent).
        let h = |v: u32| -> f64 {
            match (targets, target_cp) {
                ([t], _) if *t == goal => remaining(v),
                (_, Some(cp)) => (space.distance(g.config(v), cp) - omega).max(0.0),
                _ => 0.0,
            }
        };
        struct Label {
            node: u32,
            cost: f64,
            parent: usize,
            edge: u32,
        }
        let mut labels = vec![Label { node: from, cost: 0.0, parent: usize::MAX, edge: NONE }];
        let mut settled = vec![0u8; self.ov.num_nodes()];
        let mut heap: BinaryHeap<std::cmp::Reverse<(u64, usize)>> = BinaryHeap::new();
        heap.push(std::cmp::Reverse((h(from).to_bits(), 0)));
        let mut seen = Vec::new();
        let mut next = Vec::new();
        let speed = self.params.speed;
        let limit = self.params.deflect_labels.clamp(1, 255) as u8;
        let mut validated = 0usize;
        while let Some(std::cmp::Reverse((_, li))) = heap.pop() {
            let (v, cost, parent) = (labels[li].node, labels[li].cost, labels[li].parent);
            if settled[v as usize] >= limit {
                continue;
            }
            if parent != usize::MAX {
                validated += 1;
                if validated > self.params.deflect_budget {
                    return None; // congested: give this segment up
                }
                let u = labels[parent].node;
                let tu = t + labels[parent].cost / speed;
                if !self.valid(&[u, v], tu, s) {
                    continue;
                }
            }
            settled[v as usize] += 1;
            if is_target.contains(v as usize) {
                let mut nodes = vec![];
                let mut edges = vec![];
                let mut k = li;
                while k != usize::MAX {
                    nodes.push(labels[k].node);
                    if labels[k].edge != NONE {
                        edges.push(labels[k].edge);
                    }
                    k = labels[k].parent;
                }
                nodes.reverse();
                edges.reverse();
                if self.deformation_block(g, original, &nodes, &mut seen, &mut s.robot).is_none() {
                    return Some(GraphPath { nodes, edges, cost });
                }
                continue;
            }
            next.clear();
            g.for_each_neighbour(v, |u, w, e| {
                if allowed.contains(u as usize) && settled[u as usize] < limit {
                    next.push((u, w, e));
                }
            });
            for &(u, w, e) in &next {
                let c = cost + w;
                let f = c + h(u);
                if c + remaining(u) >= budget {
                    continue;
                }
                labels.push(Label { node: u, cost: c, parent: li, edge: e });
                heap.push(std::cmp::Reverse((f.to_bits(), labels.len() - 1)));
            }
        }
        None
    }

    /// Can `b` be swept onto `a` through free space? Both paths are sampled every half radius;
    /// a monotone walk over pairs (a_i, b_j), one step at a time in i, j or both, must join
    /// (a_0, b_0) to the ends with every pair seeing the other by a valid straight motion
    /// (a discrete visibility deformation, Jaillet and Simeon 2008), so that no obstacle larger
    /// than the sampling fits between the two paths. Returns None when it can, else the edge of
    /// `b` beyond which the walk could not go.
    fn deformation_block(&self, g: &QueryGraph, a: &[u32], b: &[u32], seen: &mut Vec<u8>, s: &mut crate::collision::Scratch) -> Option<usize> {
        let space = &self.rm.checker.space;
        let step = 0.5 * self.rm.complex.radius;
        let sample = |nodes: &[u32]| -> (Vec<Vec<f64>>, Vec<usize>) {
            let mut pts = vec![g.config(nodes[0]).to_vec()];
            let mut edge = vec![0usize];
            let mut q = vec![0.0; space.dof()];
            for k in 0..nodes.len().saturating_sub(1) {
                let (x, y) = (g.config(nodes[k]), g.config(nodes[k + 1]));
                let n = ((space.distance(x, y) / step).ceil() as usize).max(1);
                for j in 1..=n {
                    space.interpolate(x, y, j as f64 / n as f64, &mut q);
                    pts.push(q.clone());
                    edge.push(k);
                }
            }
            (pts, edge)
        };
        let (pa, _) = sample(a);
        let (pb, eb) = sample(b);
        let (m, n) = (pa.len(), pb.len());
        // Memo of the pairs' visibility: 0 unknown, 1 visible, 2 not.
        seen.clear();
        seen.resize(m * n, 0);
        let mut visible = |i: usize, j: usize, s: &mut crate::collision::Scratch| {
            if seen[i * n + j] == 0 {
                let ok = pa[i] == pb[j] || self.rm.checker.motion_valid(&pa[i], &pb[j], false, s);
                seen[i * n + j] = if ok { 1 } else { 2 };
            }
            seen[i * n + j] == 1
        };
        let mut reached = vec![false; m * n];
        let mut furthest = 0usize;
        if !visible(0, 0, s) {
            return Some(0);
        }
        reached[0] = true;
        let mut stack = vec![(0usize, 0usize)];
        while let Some((i, j)) = stack.pop() {
            if i == m - 1 && j == n - 1 {
                return None;
            }
            furthest = furthest.max(j);
            // Try the closest pair first (pushed last, popped first): the walk follows the
            // natural correspondence and checks few, short segments.
            let mut moves: Vec<(f64, usize, usize)> = [(0usize, 1usize), (1, 0), (1, 1)]
                .iter()
                .map(|&(di, dj)| (i + di, j + dj))
                .filter(|&(ni, nj)| ni < m && nj < n && !reached[ni * n + nj])
                .map(|(ni, nj)| (space.distance(&pa[ni], &pb[nj]), ni, nj))
                .collect();
            moves.sort_by(|x, y| y.0.total_cmp(&x.0));
            for (_, ni, nj) in moves {
                reached[ni * n + nj] = true;
                if visible(ni, nj, s) {
                    stack.push((ni, nj));
                }
            }
        }
        Some(eb[(furthest + 1).min(n - 1)].min(b.len().saturating_sub(2)))
    }

    /// T1: pre-validate every diverse path against every obstacle trajectory to estimate its
    /// traffic density (the fraction of its configurations that some obstacle sweeps over at any
    /// time: congestion, whatever the robot's timing; estimated on `TRAFFIC_SAMPLES`
    /// configurations spread along the path), order by length x (1 + density), and return the
    /// first path that is valid (in space and time) or validly deflected.
    pub fn t1(&self, diverse: &[DiversePath], ws: &mut SearchWs) -> Plan {
        let mut s = self.obstacles.scratch(&self.rm.checker);
        if let Some(b) = self.start_hit(&mut s) {
            let mut p = Plan::failed(format!("the start is hit by moving obstacle '{}' at t = 0", self.obstacles.bodies[b].name));
            p.checks = s.checks;
            return p;
        }
        let scored: Vec<(usize, f64, bool)> = diverse
            .iter()
            .enumerate()
            .map(|(i, dp)| {
                let (hit, samples) = self.obstacles.traffic_sampled(&self.rm.checker, &self.configs(&dp.path.nodes), TRAFFIC_SAMPLES, &mut s);
                let density = hit as f64 / samples.max(1) as f64;
                let valid = hit == 0 || self.valid(&dp.path.nodes, 0.0, &mut s);
                (i, density, valid)
            })
            .collect();
        let mut order = scored.clone();
        order.sort_by(|a, b| (diverse[a.0].path.cost * (1.0 + a.1)).total_cmp(&(diverse[b.0].path.cost * (1.0 + b.1))).then(a.0.cmp(&b.0)));
        let mut tried = Vec::new();
        for (i, density, valid) in order {
            let dp = &diverse[i];
            if valid {
                tried.push(Tried { index: i, valid: true, deflected_cost: None, density: Some(density) });
                return Plan { strategy: crate::recovery::Strategy::Direct, reason: String::new(), nodes: dp.path.nodes.clone(), cost: dp.path.cost, original: Some(i), tried, checks: s.checks, expansions: 0 };
            }
            let repaired = self.deflect(dp, f64::INFINITY, &mut s, ws);
            tried.push(Tried { index: i, valid: false, deflected_cost: repaired.as_ref().map(|r| r.cost), density: Some(density) });
            if let Some(r) = repaired {
                return Plan { strategy: Strategy::Deflected, reason: String::new(), nodes: r.nodes, cost: r.cost, original: Some(i), tried, checks: s.checks, expansions: 0 };
            }
        }
        self.fallback(tried, "no diverse path is valid or can be deflected", &mut s, ws)
    }

    /// The default planner: best-first search over (node, arrival time) labels of the whole
    /// roadmap, each edge validated against the moving obstacles at the time it is traversed
    /// (no waiting, uniform speed). Edges are validated lazily, when the label they lead to is
    /// taken from the queue, so an edge costs a validation only if the search wants it. A node
    /// may be settled up to `labels_per_node` times with different arrival times, since
    /// arriving later can avoid an obstacle.
    pub fn space_time_search(&self, s: &mut DynScratch, _ws: &mut SearchWs) -> Plan {
        let g = self.graph();
        let space = &self.rm.checker.space;
        let speed = self.params.speed;
        let goal = self.ov.goal_node();
        let goal_cfg = g.config(goal);
        struct Label {
            node: u32,
            cost: f64,
            parent: usize,
        }
        let mut labels: Vec<Label> = vec![Label { node: self.ov.start_node(), cost: 0.0, parent: usize::MAX }];
        let mut settled = vec![0u8; self.ov.num_nodes()];
        let mut heap: BinaryHeap<std::cmp::Reverse<(u64, usize)>> = BinaryHeap::new();
        let h = |v: u32| match self.to_goal {
            Some(d) => d[v as usize],
            None => space.distance(g.config(v), goal_cfg),
        };
        heap.push(std::cmp::Reverse((h(self.ov.start_node()).to_bits(), 0)));
        let limit = self.params.labels_per_node.clamp(1, 255) as u8;
        let mut expansions = 0u64;
        while let Some(std::cmp::Reverse((_, li))) = heap.pop() {
            let (v, cost, parent) = (labels[li].node, labels[li].cost, labels[li].parent);
            if settled[v as usize] >= limit {
                continue;
            }
            if parent != usize::MAX {
                let u = labels[parent].node;
                if !self.valid(&[u, v], labels[parent].cost / speed, s) {
                    continue;
                }
            }
            settled[v as usize] += 1;
            if v == goal {
                let mut nodes = vec![];
                let mut k = li;
                while k != usize::MAX {
                    nodes.push(labels[k].node);
                    k = labels[k].parent;
                }
                nodes.reverse();
                return Plan { strategy: Strategy::Fallback, reason: String::new(), nodes, cost, original: None, tried: vec![], checks: s.checks, expansions };
            }
            expansions += 1;
            if expansions as usize > self.params.max_expansions {
                break;
            }
            g.for_each_neighbour(v, |u, w, _| {
                if settled[u as usize] < limit {
                    labels.push(Label { node: u, cost: cost + w, parent: li });
                    heap.push(std::cmp::Reverse(((cost + w + h(u)).to_bits(), labels.len() - 1)));
                }
            });
        }
        let mut p = Plan::failed(if expansions as usize > self.params.max_expansions { "expansion budget exhausted" } else { "no space-time path exists in the roadmap" });
        p.checks = s.checks;
        p.expansions = expansions;
        p
    }
}

/// Maximum deflected distance (paper, eq. 4): over the deflected path's configurations b (at
/// resolution), the largest distance to the nearest configuration a of the original path.
pub fn max_deflection(space: &crate::space::ConfigSpace, original: &[f64], deflected: &[f64]) -> f64 {
    let (a, _) = space.densify(original);
    let (b, _) = space.densify(deflected);
    if a.is_empty() || b.is_empty() {
        return 0.0;
    }
    let tree = crate::kdtree::KdTree::new(space, &a);
    let d = space.dof();
    b.chunks(d).map(|q| tree.nearest(q, 1).first().map_or(0.0, |x| x.1)).fold(0.0, f64::max)
}

fn edge_len(g: &QueryGraph, e: u32) -> f64 {
    let (a, b) = g.edge_ends(e);
    g.cx.space.distance(g.config(a), g.config(b))
}
