//! The default planner: a space-time search over the whole roadmap (also "replan from scratch").

use super::sipp::{Intervals, Search};
use super::{Failure, Plan, Problem, Strategy, Timed};
use crate::graph::search::{BitSet, SearchWs};
use crate::spacetime::DynScratch;
use std::collections::BinaryHeap;

impl Problem<'_> {
    /// The default planner: best-first search over (node, arrival time) labels of the whole
    /// roadmap, each edge validated against the moving obstacles at the time it is traversed
    /// (no waiting, uniform speed). Edges are validated lazily, when the label they lead to is
    /// taken from the queue, so an edge costs a validation only if the search wants it. A node
    /// may be settled up to `labels_per_node` times with different arrival times, since
    /// arriving later can avoid an obstacle.
    /// Replanning from scratch: the space-time search alone, unless the start is hit.
    pub fn replan(&self, ws: &mut SearchWs) -> Plan {
        let mut s = self.obstacles.scratch(&self.rm.checker);
        if let Some(p) = self.start_blocked(&mut s) {
            return p;
        }
        self.space_time_search(&mut s, ws)
    }

    pub fn space_time_search(&self, s: &mut DynScratch, ws: &mut SearchWs) -> Plan {
        if self.params.wait {
            return self.safe_interval_search(s, ws);
        }
        match self.uniform_search(s) {
            Ok(path) => Plan::found(Strategy::Fallback, path, None, vec![], s.checks, self.expanded.get()),
            Err((failure, why)) => {
                let mut p = Plan::failed(failure, why);
                p.checks = s.checks;
                p.expansions = self.expanded.get();
                p
            }
        }
    }

    /// The space-time search of a robot that never waits (see `space_time_search`): the path,
    /// or why there is none.
    pub(crate) fn uniform_search(&self, s: &mut DynScratch) -> Result<Timed, (Failure, &'static str)> {
        let g = self.graph();
        let space = &self.rm.checker.space;
        let (timing, speed) = (self.params.timing(), self.params.speed);
        let goal = self.ov.goal_node();
        let goal_cfg = g.config(goal);
        struct Label {
            node: u32,
            cost: f64,
            /// When the robot reaches the node.
            time: f64,
            parent: usize,
        }
        let mut labels: Vec<Label> = vec![Label { node: self.ov.start_node(), cost: 0.0, time: self.t0(), parent: usize::MAX }];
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
            if self.cancelled() {
                break;
            }
            let (v, cost, parent) = (labels[li].node, labels[li].cost, labels[li].parent);
            if settled[v as usize] >= limit {
                continue;
            }
            if parent != usize::MAX {
                let u = labels[parent].node;
                if !self.valid_from_reached(&[u, v], labels[parent].time, s) {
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
                let edges = self.edges_of(&nodes);
                return Ok(Timed::without_waits(&g, nodes, edges, self.t0(), timing).with_length(cost));
            }
            expansions += 1;
            self.count_expansion();
            if expansions as usize > self.params.max_expansions || s.checks > self.params.max_checks {
                break;
            }
            g.for_each_neighbour(v, |u, w, _| {
                if settled[u as usize] < limit {
                    // Uniform timing: the arrival from the length, as the paper's planners have it.
                    let time = if timing.is_rest_to_rest() {
                        labels[li].time + timing.duration(space, g.config(v), g.config(u))
                    } else {
                        self.t0() + (cost + w) / speed
                    };
                    labels.push(Label { node: u, cost: cost + w, time, parent: li });
                    heap.push(std::cmp::Reverse(((cost + w + h(u)).to_bits(), labels.len() - 1)));
                }
            });
        }
        Err(if expansions as usize > self.params.max_expansions {
            (Failure::Budget, "expansion budget exhausted")
        } else if s.checks > self.params.max_checks {
            (Failure::Budget, "collision-check budget exhausted")
        } else {
            (Failure::NoPath, "no space-time path exists in the roadmap")
        })
    }

    /// The default planner with waiting: SIPP over the whole roadmap, earliest arrival at the
    /// goal, at most `max_expansions` edge validations.
    fn safe_interval_search(&self, s: &mut DynScratch, _ws: &mut SearchWs) -> Plan {
        let g = self.graph();
        let goal = self.ov.goal_node();
        let speed = self.params.speed;
        let goal_cfg = g.config(goal).to_vec();
        let h = |v: u32| match self.to_goal {
            Some(d) => d[v as usize] / speed,
            None => g.cx.space.distance(g.config(v), &goal_cfg) / speed,
        };
        let mut targets = BitSet::new(self.ov.num_nodes());
        targets.insert(goal as usize);
        let q = Search {
            from: self.ov.start_node(),
            t0: self.t0(),
            targets: &targets,
            allowed: None,
            blocked: None,
            h: &h,
            to_goal: &h,
            budget: f64::INFINITY,
            max_validations: self.params.max_expansions,
            max_checks: u64::MAX,
            max_edges: u64::MAX,
        };
        let mut intervals = Intervals::default();
        match self.sipp(&q, &mut intervals, s, &mut |_, _| true) {
            Some(path) => Plan::found(Strategy::Fallback, path, None, vec![], s.checks, self.expanded.get()),
            None => {
                let mut p = Plan::failed(
                    Failure::NoPath,
                    "no space-time path exists in the roadmap within the horizon, even waiting (or the validation budget ran out)",
                );
                p.checks = s.checks;
                p
            }
        }
    }
}
