//! Algorithm 1 of the paper: the recovery planner (T2).

use super::{Plan, Problem, Strategy, Tried};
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
        let n = diverse.len();
        let mut suffix_lb = vec![f64::INFINITY; n + 1];
        for i in (0..n).rev() {
            suffix_lb[i] = suffix_lb[i + 1].min(diverse[i].lower_bound);
        }
        let mut best: Option<(f64, Vec<u32>, usize, Strategy)> = None;
        let mut tried = Vec::new();
        for (i, dp) in diverse.iter().enumerate() {
            if self.cancelled() {
                break;
            }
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
            Some((cost, nodes, i, strategy)) => Plan { strategy, reason: String::new(), nodes, cost, original: Some(i), tried, checks: s.checks, expansions: self.expanded.get() },
            None => self.fallback(tried, "no diverse path is valid or can be deflected", &mut s, ws),
        }
    }
}
