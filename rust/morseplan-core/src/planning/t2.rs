//! Algorithm 1 of the paper: the recovery planner (T2).

use super::sipp::Intervals;
use super::{Plan, Problem, Strategy, Timed, Tried};
use crate::graph::search::SearchWs;
use crate::topology::diverse::DiversePath;

impl Problem<'_> {
    /// Algorithm 1: walk the ranked diverse paths; keep a valid path as it is, deflect an
    /// invalid one; keep the best-cost candidate; stop as soon as no remaining path can beat it
    /// (each path's `lower_bound` bounds every repair of it, so the early stop returns the same
    /// cost as scanning every path); call the default planner when nothing worked.
    pub fn recover(&self, diverse: &[DiversePath], ws: &mut SearchWs) -> Plan {
        let mut s = self.obstacles.scratch(&self.rm.checker);
        if let Some(p) = self.start_blocked(&mut s) {
            return p;
        }
        let suffix_lb = suffix_lower_bounds(diverse, |lb| lb);
        let mut best: Option<(f64, Vec<u32>, usize, Strategy)> = None;
        let mut tried = Vec::new();
        for (i, dp) in diverse.iter().enumerate() {
            if self.cancelled() {
                break;
            }
            let candidate = if self.valid(&dp.path.nodes, self.t0(), &mut s) {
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
            Some((cost, nodes, i, strategy)) => {
                let edges = self.edges_of(&nodes);
                let path = Timed::uniform(&self.graph(), nodes, edges, self.t0(), self.params.speed).with_length(cost);
                Plan::found(strategy, path, Some(i), tried, s.checks, self.expanded.get())
            }
            None => self.fallback(tried, "no diverse path is valid or can be deflected", &mut s, ws),
        }
    }

    /// Algorithm 1 with waiting: the same walk over the ranked diverse paths, each invalid one
    /// deflected by safe-interval searches (the robot may wait), the cost being the arrival
    /// time; the early stop compares it with the paths' lower bounds at full speed.
    pub fn recover_waiting(&self, diverse: &[DiversePath], ws: &mut SearchWs) -> Plan {
        let mut s = self.obstacles.scratch(&self.rm.checker);
        if let Some(p) = self.start_blocked(&mut s) {
            return p;
        }
        let speed = self.params.speed;
        let suffix_lb = suffix_lower_bounds(diverse, |lb| self.t0() + lb / speed);
        let mut intervals = Intervals::default();
        let mut best: Option<(Timed, usize, Strategy)> = None;
        let mut tried = Vec::new();
        for (i, dp) in diverse.iter().enumerate() {
            if self.cancelled() {
                break;
            }
            let candidate = if self.valid(&dp.path.nodes, self.t0(), &mut s) {
                tried.push(Tried { index: i, valid: true, deflected_cost: None, density: None });
                Some((Timed::uniform(&self.graph(), dp.path.nodes.clone(), dp.path.edges.clone(), self.t0(), speed), Strategy::Direct))
            } else {
                let bound = best.as_ref().map_or(f64::INFINITY, |b| b.0.arrival());
                // The repair of a robot that never waits first (T2's own, cheap): the waiting
                // search then only looks for an earlier arrival, which prunes it to the
                // near-optimal routes, and where waiting does not help it finds nothing and
                // costs little. It also makes sure waiting never loses a repair: segment by
                // segment, the earliest arrival at one segment's end can leave the next one
                // blocked where a robot that never waits gets through.
                let plain = self.deflect(dp, (bound - self.t0()) * speed, &mut s, ws).map(|p| Timed::uniform(&self.graph(), p.nodes, p.edges, self.t0(), speed).with_length(p.cost));
                let to_beat = plain.as_ref().map_or(bound, |p| p.arrival());
                // The bound prunes the segment searches, but a later segment may still arrive
                // after it: keep whichever repair arrives first.
                let repaired = match (self.deflect_waiting(dp, to_beat, &mut s, &mut intervals), plain) {
                    (Some(w), Some(p)) => Some(if w.arrival() < p.arrival() { w } else { p }),
                    (w, p) => w.or(p),
                };
                tried.push(Tried { index: i, valid: false, deflected_cost: repaired.as_ref().map(|r| r.length), density: None });
                repaired.map(|r| (r, Strategy::Deflected))
            };
            if let Some((path, strategy)) = candidate {
                if best.as_ref().is_none_or(|b| path.arrival() <= b.0.arrival()) {
                    best = Some((path, i, strategy));
                }
            }
            if self.params.early_stop && best.as_ref().is_some_and(|b| b.0.arrival() <= suffix_lb[i + 1]) {
                break;
            }
        }
        match best {
            Some((path, i, strategy)) => Plan::found(strategy, path, Some(i), tried, s.checks, self.expanded.get()),
            None => self.fallback(tried, "no diverse path is valid or can be deflected, even waiting", &mut s, ws),
        }
    }
}

/// Entry i: the least cost, by `cost_of` a path's lower bound, that paths i.. can still reach
/// (Algorithm 1's early stop compares the best so far with entry i + 1).
fn suffix_lower_bounds(diverse: &[DiversePath], cost_of: impl Fn(f64) -> f64) -> Vec<f64> {
    let mut out = vec![f64::INFINITY; diverse.len() + 1];
    for i in (0..diverse.len()).rev() {
        out[i] = out[i + 1].min(cost_of(diverse[i].lower_bound));
    }
    out
}
