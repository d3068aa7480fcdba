//! The T1 baseline (Wang et al.'s traffic-density ordering, as adapted in the paper's Table 1).

use super::sipp::Intervals;
use super::{Plan, Problem, Strategy, Timed, Tried, TRAFFIC_SAMPLES};
use crate::graph::search::SearchWs;
use crate::topology::diverse::DiversePath;

impl Problem<'_> {
    /// T1: pre-validate every diverse path against every obstacle trajectory to estimate its
    /// traffic density (the fraction of its configurations that some obstacle sweeps over at any
    /// time: congestion, whatever the robot's timing; estimated on `TRAFFIC_SAMPLES`
    /// configurations spread along the path), order by length x (1 + density), and return the
    /// first path that is valid (validated in full, in space and time) or validly deflected.
    pub fn t1(&self, diverse: &[DiversePath], ws: &mut SearchWs) -> Plan {
        let mut s = self.obstacles.scratch(&self.rm.checker);
        if let Some(p) = self.start_blocked(&mut s) {
            return p;
        }
        let mut order: Vec<(usize, f64)> = Vec::with_capacity(diverse.len());
        for (i, dp) in diverse.iter().enumerate() {
            if self.cancelled() {
                break;
            }
            let (hit, samples) = self.obstacles.traffic_sampled(&self.rm.checker, &self.configs(&dp.path.nodes), TRAFFIC_SAMPLES, &mut s);
            order.push((i, hit as f64 / samples.max(1) as f64));
        }
        order.sort_by(|a, b| (diverse[a.0].path.cost * (1.0 + a.1)).total_cmp(&(diverse[b.0].path.cost * (1.0 + b.1))).then(a.0.cmp(&b.0)));
        let mut tried = Vec::new();
        let mut intervals = Intervals::default();
        for (i, density) in order {
            if self.cancelled() {
                break;
            }
            let dp = &diverse[i];
            // The density is an estimate on a few configurations: a density of 0 says nothing
            // about the configurations between them, so every path is validated in full.
            if self.valid(&dp.path.nodes, 0.0, &mut s) {
                tried.push(Tried { index: i, valid: true, deflected_cost: None, density: Some(density) });
                let path =
                    Timed::without_waits(&self.graph(), dp.path.nodes.clone(), dp.path.edges.clone(), 0.0, self.params.timing()).with_length(dp.path.cost);
                return Plan::found(Strategy::Direct, path, Some(i), tried, s.checks, self.expanded.get());
            }
            let repaired = if self.params.wait {
                self.deflect_waiting(dp, f64::INFINITY, self.deflection_effort(u64::MAX), &mut s, &mut intervals)
            } else {
                self.deflect(dp, f64::INFINITY, &mut s, ws)
                    .map(|r| Timed::without_waits(&self.graph(), r.nodes, r.edges, 0.0, self.params.timing()).with_length(r.cost))
            };
            tried.push(Tried { index: i, valid: false, deflected_cost: repaired.as_ref().map(|r| r.length), density: Some(density) });
            if let Some(r) = repaired {
                return Plan::found(Strategy::Deflected, r, Some(i), tried, s.checks, self.expanded.get());
            }
        }
        self.fallback(tried, "no diverse path is valid or can be deflected", &mut s, ws)
    }
}
