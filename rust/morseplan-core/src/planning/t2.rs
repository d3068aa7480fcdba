//! Algorithm 1 of the paper: the recovery planner (T2).

use super::sipp::Intervals;
use super::{Plan, Problem, Strategy, Timed, Tried};
use crate::graph::search::SearchWs;
use crate::spacetime::DynScratch;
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
            let candidate = if self.valid_from_reached(&dp.path.nodes, self.t0(), &mut s) {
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
                let path = Timed::without_waits(&self.graph(), nodes, edges, self.t0(), self.params.timing()).with_length(cost);
                Plan::found(strategy, path, Some(i), tried, s.checks, self.expanded.get())
            }
            None => self.fallback(tried, "no diverse path is valid or can be deflected", &mut s, ws),
        }
    }

    /// Algorithm 1 with waiting, the cost being the arrival time, in two passes. First T2's
    /// own walk (each path kept when valid, else deflected without waiting) and, when it
    /// repairs nothing, T2's fallback (the space-time search of a robot that never waits):
    /// cheap, and the best arrival of a robot that never waits. Then each path found invalid whose
    /// lower bound beats the best arrival is repaired by safe-interval searches (the robot may
    /// wait): every such path as it is with waits, then every one deflected with waiting, each
    /// bounded by the best arrival of *every* path: a later path valid as it is prunes
    /// the waiting searches of the earlier ones to the routes that could beat it. Waiting
    /// costs (edge validations at many departures, safe intervals), so when the first pass
    /// found a path the second improves it with at most `improve_effort` times the first
    /// pass's collision checks; when it found none, the second pass is unbounded, then the
    /// deflections get larger congestion budgets (`rescue`), and the waiting fallback follows
    /// if they fail too (they solve what T2 cannot). The result is the best of both passes:
    /// T2 with waiting never arrives after T2, and the early stop (the paths' lower bounds at
    /// full speed) holds for both.
    pub fn recover_waiting(&self, diverse: &[DiversePath], ws: &mut SearchWs) -> Plan {
        let mut s = self.obstacles.scratch(&self.rm.checker);
        if let Some(p) = self.start_blocked(&mut s) {
            return p;
        }
        let speed = self.params.speed;
        let arrival_bound = |i: usize| self.t0() + diverse[i].lower_bound / speed;
        let suffix_lb = suffix_lower_bounds(diverse, |lb| self.t0() + lb / speed);
        let best_arrival = |best: &Option<(Timed, Option<usize>, Strategy)>| best.as_ref().map_or(f64::INFINITY, |b| b.0.arrival());
        let mut best: Option<(Timed, Option<usize>, Strategy)> = None;
        let mut tried = Vec::new();
        // Paths found invalid, with their entry in `tried`.
        let mut invalid = Vec::new();
        for (i, dp) in diverse.iter().enumerate() {
            if self.cancelled() {
                break;
            }
            let candidate = if self.valid_from_reached(&dp.path.nodes, self.t0(), &mut s) {
                tried.push(Tried { index: i, valid: true, deflected_cost: None, density: None });
                Some((Timed::without_waits(&self.graph(), dp.path.nodes.clone(), dp.path.edges.clone(), self.t0(), self.params.timing()), Strategy::Direct))
            } else {
                let bound = best_arrival(&best);
                let plain = self
                    .deflect(dp, (bound - self.t0()) * speed, &mut s, ws)
                    .map(|p| Timed::without_waits(&self.graph(), p.nodes, p.edges, self.t0(), self.params.timing()).with_length(p.cost));
                invalid.push((i, tried.len()));
                tried.push(Tried { index: i, valid: false, deflected_cost: plain.as_ref().map(|r| r.length), density: None });
                plain.map(|r| (r, Strategy::Deflected))
            };
            if let Some((path, strategy)) = candidate {
                if path.arrival() <= best_arrival(&best) {
                    best = Some((path, Some(i), strategy));
                }
            }
            if self.params.early_stop && best_arrival(&best) <= suffix_lb[i + 1] {
                break;
            }
        }
        if best.is_none() && self.params.fallback && !self.cancelled() {
            // Nothing repaired: T2's own fallback (the space-time search of a robot that never
            // waits), cheap next to the waiting one, gives the second pass a repair to beat.
            if let Ok(path) = self.uniform_search(&mut s) {
                best = Some((path, None, Strategy::Fallback));
            }
        }
        let effort = self.deflection_effort(if best.is_some() { self.improvement_limit(s.checks) } else { u64::MAX });
        let mut intervals = Intervals::default();
        // Most promising first: the effort may run out before the last.
        invalid.sort_by(|x, y| arrival_bound(x.0).total_cmp(&arrival_bound(y.0)));
        // Every path as it is with waits first (a few dozen nodes' safe intervals each), then
        // deflection with waiting (a search of the path's regions): the cheap stage finds
        // most of the earlier arrivals and its best bounds the costly one.
        for stage in [Self::wait_along, Self::deflect_waiting] {
            for &(i, entry) in &invalid {
                let bound = best_arrival(&best);
                if self.cancelled() || s.checks >= effort.checks || arrival_bound(i) >= bound {
                    continue; // no repair of path i can arrive before the best in hand (or no effort left)
                }
                // The bound prunes the searches, but a later segment may still arrive after
                // it: a repair is kept only when it arrives first.
                if let Some(w) = stage(self, &diverse[i], bound, effort, &mut s, &mut intervals).filter(|w| w.arrival() < bound) {
                    tried[entry].deflected_cost = Some(w.length);
                    best = Some((w, Some(i), Strategy::Deflected));
                }
            }
        }
        if best.is_none() {
            best = self.rescue(diverse, &invalid, &mut tried, &mut s, ws, &mut intervals).map(|(w, i)| (w, Some(i), Strategy::Deflected));
        }
        match best {
            Some((path, i, strategy)) => Plan::found(strategy, path, i, tried, s.checks, self.expanded.get()),
            None => self.fallback(tried, "no diverse path is valid or can be deflected, even waiting", &mut s, ws),
        }
    }
}

impl Problem<'_> {
    /// Nothing repaired, even waiting, within deflection's congestion budget: a crowd that
    /// congests a segment may still be got through, by a longer detour or by letting it pass
    /// (one edge validation per departure tried), at more validations than the paper's
    /// budget allows, and cheaper than the space-time search over the whole roadmap. So the
    /// invalid paths are deflected again, without and then with waiting, at congestion
    /// budgets growing fourfold, up to the space-time search's budget (`max_expansions`
    /// validations) in all, before that search runs, for as long as a search gives up on its
    /// budget. The earliest arrival among the repairs of the first budget that repairs any.
    fn rescue(
        &self,
        diverse: &[DiversePath],
        invalid: &[(usize, usize)],
        tried: &mut [Tried],
        s: &mut DynScratch,
        ws: &mut SearchWs,
        intervals: &mut Intervals,
    ) -> Option<(Timed, usize)> {
        let speed = self.params.speed;
        let total = s.edges.saturating_add(self.params.max_expansions as u64);
        let mut effort = self.deflection_effort(u64::MAX);
        effort.edges = total;
        let mut best: Option<(Timed, usize)> = None;
        let arrival = |best: &Option<(Timed, usize)>| best.as_ref().map_or(f64::INFINITY, |b| b.0.arrival());
        // A round helps only if a search before it gave up on its budget rather than finding
        // no path.
        let mut gave_up = s.gave_up > 0;
        while best.is_none() && gave_up && effort.validations < self.params.max_expansions && s.edges < total && !self.cancelled() {
            effort.validations = effort.validations.max(1).saturating_mul(4).min(self.params.max_expansions);
            let before = s.gave_up;
            for &(i, entry) in invalid {
                let out_of_reach = |best: &Option<(Timed, usize)>, s: &DynScratch| {
                    self.cancelled() || s.edges >= total || self.t0() + diverse[i].lower_bound / speed >= arrival(best)
                };
                if out_of_reach(&best, s) {
                    continue;
                }
                let plain = self.deflect_within(&diverse[i], (arrival(&best) - self.t0()) * speed, effort.validations, s, ws);
                if let Some(p) = plain {
                    tried[entry].deflected_cost = Some(p.cost);
                    best = Some((Timed::without_waits(&self.graph(), p.nodes, p.edges, self.t0(), self.params.timing()).with_length(p.cost), i));
                }
                if out_of_reach(&best, s) {
                    continue;
                }
                let bound = arrival(&best);
                if let Some(w) = self.deflect_waiting(&diverse[i], bound, effort, s, intervals).filter(|w| w.arrival() < bound) {
                    tried[entry].deflected_cost = Some(w.length);
                    best = Some((w, i));
                }
            }
            gave_up = s.gave_up > before;
        }
        best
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
