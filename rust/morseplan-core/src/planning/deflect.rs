//! Algorithm 2 of the paper: local deflection of the blocked segments of a path inside the
//! regions they cross, keeping the homotopy class.

use super::sipp::{Effort, Intervals, Search};
use super::{Problem, Timed};
use crate::graph::search::{BitSet, GraphPath, QueryGraph, SearchWs, NONE};
use crate::spacetime::DynScratch;
use crate::topology::diverse::{fc_mask, DiversePath};
use std::collections::BinaryHeap;

impl Problem<'_> {
    /// Algorithm 2: cut the path into segments between successive FC sets; for each, from the
    /// current start s' (at its arrival time), keep the original segment when it is valid, else
    /// search the sub-complex made of the regions the segment crosses for shortest paths from s'
    /// to the FC set that ends it (the goal for the last), validate them cheapest first, and
    /// when none is valid mask the edges found invalid and search again, until no path remains
    /// (congestion: the deflection fails). FC sets blocked to produce the path stay blocked, so a
    /// repair never costs less than the path's lower bound.
    pub fn deflect(&self, dp: &DiversePath, bound: f64, s: &mut DynScratch, ws: &mut SearchWs) -> Option<GraphPath> {
        self.deflect_within(dp, bound, self.params.deflect_budget, s, ws)
    }

    /// `deflect`, a segment congested after `validations` edge validations.
    pub(crate) fn deflect_within(&self, dp: &DiversePath, bound: f64, validations: usize, s: &mut DynScratch, ws: &mut SearchWs) -> Option<GraphPath> {
        let rm = self.rm;
        let topo = rm.topology.as_ref()?;
        let g = self.graph();
        let nodes = &dp.path.nodes;
        let keys = self.segment_keys(nodes);
        let blocked = fc_mask(topo, &dp.blocked, self.ov.num_nodes());
        let (mut cur, mut t, mut cost) = (nodes[0], self.t0(), 0.0);
        let mut out_nodes = vec![cur];
        let mut out_edges = Vec::new();
        for w in keys.windows(2) {
            if self.cancelled() {
                return None;
            }
            let (a, b) = (w[0], w[1]);
            let (targets, target_cp) = self.segment_targets(nodes, b);
            // The original segment, when we are still on it and it is valid.
            let remaining = |v: u32| self.to_goal.map_or(0.0, |h| h[v as usize]);
            if cost + remaining(cur) >= bound {
                return None;
            }
            if cur == nodes[a] {
                let seg = &nodes[a..=b];
                if self.valid_from_reached(seg, t, s) {
                    let c: f64 = dp.path.edges[a..b].iter().map(|&e| edge_len(&g, e)).sum();
                    out_nodes.extend_from_slice(&seg[1..]);
                    out_edges.extend_from_slice(&dp.path.edges[a..b]);
                    cost += c;
                    t += self.travel_time(seg, c);
                    cur = nodes[b];
                    continue;
                }
            }
            let allowed = self.sub_complex(&nodes[a..=b], &targets, cur, &blocked);
            let budget = bound - cost;
            let repl = self.replace_segment(&g, cur, &targets, target_cp, &allowed, &nodes[a..=b], t, (budget, validations), s, ws)?;
            out_nodes.extend_from_slice(&repl.nodes[1..]);
            out_edges.extend_from_slice(&repl.edges);
            cost += repl.cost;
            t += self.travel_time(&repl.nodes, repl.cost);
            cur = *repl.nodes.last().unwrap();
        }
        Some(GraphPath { nodes: out_nodes, edges: out_edges, cost })
    }

    /// Algorithm 2 with waiting: the same segments, each kept when valid as it is at the time
    /// the robot reaches it, else replaced by the earliest-arriving timed path (safe-interval
    /// search, waiting allowed) inside the regions it crosses that is deformable into it. The
    /// cost is the arrival time; `bound` an arrival time the repair must beat. Gives up (None)
    /// when a segment's search or the whole repair spends more than `effort` allows.
    pub fn deflect_waiting(&self, dp: &DiversePath, bound: f64, effort: Effort, s: &mut DynScratch, intervals: &mut Intervals) -> Option<Timed> {
        let topo = self.rm.topology.as_ref()?;
        let g = self.graph();
        let nodes = &dp.path.nodes;
        let keys = self.segment_keys(nodes);
        let blocked = fc_mask(topo, &dp.blocked, self.ov.num_nodes());
        let speed = self.params.speed;
        let to_goal = |v: u32| self.to_goal.map_or(0.0, |h| h[v as usize]) / speed;
        let mut out = Timed::without_waits(&g, vec![nodes[0]], vec![], self.t0(), self.params.timing());
        let mut seen = Vec::new();
        for w in keys.windows(2) {
            let (a, b) = (w[0], w[1]);
            let (cur, t) = (*out.nodes.last().unwrap(), out.arrival());
            if t + to_goal(cur) >= bound {
                return None;
            }
            let (targets, target_cp) = self.segment_targets(nodes, b);
            if cur == nodes[a] && self.valid_from_reached(&nodes[a..=b], t, s) {
                out.extend(Timed::without_waits(&g, nodes[a..=b].to_vec(), dp.path.edges[a..b].to_vec(), t, self.params.timing()));
                continue;
            }
            let allowed = self.sub_complex(&nodes[a..=b], &targets, cur, &blocked);
            let mut is_target = BitSet::new(self.ov.num_nodes());
            for &v in &targets {
                is_target.insert(v as usize);
            }
            let h = |v: u32| self.segment_heuristic(&g, v, &targets, target_cp) / speed;
            let q = Search {
                from: cur,
                t0: t,
                targets: &is_target,
                allowed: Some(&allowed),
                blocked: None,
                h: &h,
                to_goal: &to_goal,
                budget: bound,
                max_validations: effort.validations,
                max_checks: effort.checks,
                max_edges: effort.edges,
            };
            let original = &nodes[a..=b];
            let mut deformable = |p: &Timed, s: &mut DynScratch| self.deformation_block(&g, original, &p.nodes, &mut seen, &mut s.robot).is_none();
            out.extend(self.sipp(&q, intervals, s, &mut deformable)?);
        }
        Some(out)
    }

    /// The path as it is, waiting where it must: a safe-interval search over the path's own
    /// nodes (the robot stops before a body that crosses it, then goes on), the earliest
    /// arrival before `bound` that is deformable into the path. Cheap next to deflection with
    /// waiting (a few dozen nodes' safe intervals), and often what a robot among people should
    /// do. Gives up when its search spends more than `effort` allows.
    pub fn wait_along(&self, dp: &DiversePath, bound: f64, effort: Effort, s: &mut DynScratch, intervals: &mut Intervals) -> Option<Timed> {
        let g = self.graph();
        let nodes = &dp.path.nodes;
        let (&from, &goal) = (nodes.first()?, nodes.last()?);
        let mut allowed = BitSet::new(self.ov.num_nodes());
        for &v in nodes {
            allowed.insert(v as usize);
        }
        let mut targets = BitSet::new(self.ov.num_nodes());
        targets.insert(goal as usize);
        let speed = self.params.speed;
        let goal_cfg = g.config(goal).to_vec();
        let to_goal = |v: u32| self.to_goal.map_or_else(|| self.rm.checker.space.distance(g.config(v), &goal_cfg), |h| h[v as usize]) / speed;
        let q = Search {
            from,
            t0: self.t0(),
            targets: &targets,
            allowed: Some(&allowed),
            blocked: None,
            h: &to_goal,
            to_goal: &to_goal,
            budget: bound,
            max_validations: effort.validations,
            max_checks: effort.checks,
            max_edges: effort.edges,
        };
        let mut seen = Vec::new();
        let mut deformable = |p: &Timed, s: &mut DynScratch| self.deformation_block(&g, nodes, &p.nodes, &mut seen, &mut s.robot).is_none();
        self.sipp(&q, intervals, s, &mut deformable)
    }

    /// FC set (critical point) of a node, NONE for the query's start and goal.
    fn fc_of(&self, v: u32) -> u32 {
        let topo = self.rm.topology.as_ref().expect("deflection needs the topology");
        if (v as usize) < self.rm.complex.num_vertices() {
            topo.fc_of[v as usize]
        } else {
            NONE
        }
    }

    /// Segment ends of a path (indices): the first vertex of every run of vertices in one FC
    /// set, then the goal.
    fn segment_keys(&self, nodes: &[u32]) -> Vec<usize> {
        let mut keys = vec![0usize];
        for k in 1..nodes.len() {
            let c = self.fc_of(nodes[k]);
            if c != NONE && c != self.fc_of(nodes[k - 1]) {
                keys.push(k);
            }
        }
        if *keys.last().unwrap() != nodes.len() - 1 {
            keys.push(nodes.len() - 1);
        }
        keys
    }

    /// Where the segment ending at index `b` of `nodes` may end: the FC set there (with its
    /// critical point), or the goal for the last segment.
    fn segment_targets<'t>(&'t self, nodes: &[u32], b: usize) -> (Vec<u32>, Option<&'t [f64]>) {
        let topo = self.rm.topology.as_ref().expect("deflection needs the topology");
        if b == nodes.len() - 1 {
            (vec![nodes[b]], None)
        } else {
            let c = self.fc_of(nodes[b]) as usize;
            (topo.feasible[c].clone(), Some(topo.critical_config(c)))
        }
    }

    /// A consistent lower bound on the distance from v to the segment's targets.
    fn segment_heuristic(&self, g: &QueryGraph, v: u32, targets: &[u32], target_cp: Option<&[f64]>) -> f64 {
        let omega = self.rm.topology.as_ref().map_or(0.0, |tp| tp.omega);
        match (targets, target_cp) {
            ([t], _) if *t == self.ov.goal_node() => self.to_goal.map_or(0.0, |h| h[v as usize]),
            (_, Some(cp)) => (self.rm.checker.space.distance(g.config(v), cp) - omega).max(0.0),
            _ => 0.0,
        }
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
    /// not explored, and a segment whose search validates more than `validations` edges is
    /// declared congested.
    #[allow(clippy::too_many_arguments)]
    fn replace_segment(
        &self,
        g: &QueryGraph,
        from: u32,
        targets: &[u32],
        target_cp: Option<&[f64]>,
        allowed: &BitSet,
        original: &[u32],
        t: f64,
        (budget, validations): (f64, usize),
        s: &mut DynScratch,
        _ws: &mut SearchWs,
    ) -> Option<GraphPath> {
        let remaining = |v: u32| self.to_goal.map_or(0.0, |h| h[v as usize]);
        let mut is_target = BitSet::new(self.ov.num_nodes());
        for &v in targets {
            is_target.insert(v as usize);
        }
        let h = |v: u32| self.segment_heuristic(g, v, targets, target_cp);
        struct Label {
            node: u32,
            cost: f64,
            /// When the robot reaches the node.
            time: f64,
            parent: usize,
            edge: u32,
        }
        let mut labels = vec![Label { node: from, cost: 0.0, time: t, parent: usize::MAX, edge: NONE }];
        let mut settled = vec![0u8; self.ov.num_nodes()];
        let mut heap: BinaryHeap<std::cmp::Reverse<(u64, usize)>> = BinaryHeap::new();
        heap.push(std::cmp::Reverse((h(from).to_bits(), 0)));
        let mut seen = Vec::new();
        let mut next = Vec::new();
        let (timing, speed) = (self.params.timing(), self.params.speed);
        let limit = self.params.deflect_labels.clamp(1, 255) as u8;
        let mut validated = 0usize;
        while let Some(std::cmp::Reverse((_, li))) = heap.pop() {
            if self.cancelled() {
                return None;
            }
            let (v, cost, parent) = (labels[li].node, labels[li].cost, labels[li].parent);
            if settled[v as usize] >= limit {
                continue;
            }
            if parent != usize::MAX {
                validated += 1;
                if validated > validations || s.checks > self.params.max_checks {
                    s.gave_up += 1;
                    return None; // congested (or out of checks): give this segment up
                }
                let u = labels[parent].node;
                if !self.valid_from_reached(&[u, v], labels[parent].time, s) {
                    continue;
                }
            }
            settled[v as usize] += 1;
            self.count_expansion();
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
                // Uniform timing: the arrival from the length, as the paper's planners have it.
                let time = if timing.is_rest_to_rest() { labels[li].time + timing.duration(&g.cx.space, g.config(v), g.config(u)) } else { t + c / speed };
                labels.push(Label { node: u, cost: c, time, parent: li, edge: e });
                heap.push(std::cmp::Reverse((f.to_bits(), labels.len() - 1)));
            }
        }
        None
    }
}

fn edge_len(g: &QueryGraph, e: u32) -> f64 {
    let (a, b) = g.edge_ends(e);
    g.cx.space.distance(g.config(a), g.config(b))
}
