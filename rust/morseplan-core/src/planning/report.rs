//! A plan as it is reported to a user: its waypoints as configurations and roadmap vertex ids,
//! and the figures derived from it (maximum deflection, the paper's query time). The bindings
//! and the executor show these; they compute none of them.

use super::query::Query;
use super::{max_deflection, Plan, Planner, Strategy};
use crate::graph::search::GraphPath;
use crate::roadmap::Roadmap;

/// What a user is told of one plan besides the plan itself.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanReport {
    /// The plan found a path (its strategy is not `Failed`).
    pub success: bool,
    /// Flat (waypoints x dof) configurations of the path (empty when it failed).
    pub configs: Vec<f64>,
    /// Roadmap vertex id of each waypoint, -1 where it is not one (the query's start or goal,
    /// a local tree's node, a point a shortcut made).
    pub vertices: Vec<i64>,
    /// The path's length (NaN when it failed).
    pub length: f64,
    /// The length of the diverse path it comes from, if any.
    pub original_length: Option<f64>,
    /// How far the path strays from that diverse path (paper, eq. 4); 0 when it is that path
    /// unchanged or when there is none.
    pub max_deflection: f64,
    /// Seconds the planner took (repair, search and smoothing).
    pub repair_time_s: f64,
    /// Seconds the query's preparation took (joining start and goal, diverse paths).
    pub prepare_time_s: f64,
    /// The paper's query time: preparation (which the replanner does not need) plus planning.
    pub query_time_s: f64,
}

impl Query {
    /// The report of `plan`, which `planner` made on this query in `elapsed` seconds.
    pub fn report(&self, rm: &Roadmap, plan: &Plan, elapsed: f64, planner: Planner) -> PlanReport {
        let success = plan.strategy != Strategy::Failed;
        let configs = match (&plan.configs, success) {
            (_, false) => vec![],
            (Some(c), true) => c.clone(),
            (None, true) => rm.path_configs(&self.ov, &GraphPath { nodes: plan.nodes.clone(), edges: vec![], cost: plan.cost }),
        };
        let original = plan.original.map(|i| &self.diverse[i].path);
        // A smoothed direct plan leaves its diverse path too.
        let moved = matches!(plan.strategy, Strategy::Deflected | Strategy::Waited) || (plan.strategy == Strategy::Direct && plan.smoothing.is_some());
        let deflection = match original {
            Some(o) if moved => max_deflection(&rm.checker.space, &rm.path_configs(&self.ov, o), &configs),
            _ => 0.0,
        };
        PlanReport {
            success,
            vertices: self.ov.roadmap_ids(&plan.nodes),
            configs,
            length: if success { plan.cost } else { f64::NAN },
            original_length: original.map(|o| o.cost),
            max_deflection: deflection,
            repair_time_s: elapsed,
            prepare_time_s: self.prepare_s,
            query_time_s: elapsed + if planner == Planner::Replan { 0.0 } else { self.prepare_s },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::tests::random_problems;
    use crate::planning::PlanParams;
    use crate::rng::Rng;

    /// Every report agrees with its plan: waypoints and ids one per node (-1 exactly off the
    /// roadmap), a length only on success, no deflection for a plan that is its diverse path
    /// unchanged, some for a repair that left it, and the paper's query time.
    #[test]
    fn reports_agree_with_their_plans() {
        let mut rng = Rng::new(91, 1);
        let mut repairs_that_moved = 0;
        random_problems(&mut rng, 2, 5, (1, 6), |rm, q, obstacles, _| {
            let params = PlanParams { smooth: false, ..Default::default() };
            for planner in Planner::ALL {
                let (plan, elapsed) = q.plan(rm, obstacles, planner, &params).unwrap();
                let r = q.report(rm, &plan, elapsed, planner);
                assert_eq!(r.success, plan.strategy != Strategy::Failed);
                assert_eq!(plan.failure.is_none(), r.success, "a failed plan says why, a found one does not: {:?}", plan.failure);
                assert_eq!(r.vertices.len(), plan.nodes.len());
                for (&id, &v) in r.vertices.iter().zip(&plan.nodes) {
                    assert_eq!(id < 0, v as usize >= rm.complex.num_vertices(), "node {v} reported as {id}");
                }
                let prepare = if planner == Planner::Replan { 0.0 } else { q.prepare_s };
                assert_eq!(r.query_time_s, elapsed + prepare);
                if !r.success {
                    assert!(r.configs.is_empty() && r.length.is_nan());
                    continue;
                }
                assert_eq!(r.configs.len(), plan.nodes.len() * rm.complex.dof);
                assert_eq!(r.length, plan.cost);
                let original = plan.original.map(|i| &q.diverse[i].path);
                assert_eq!(r.original_length, original.map(|o| o.cost));
                match (plan.strategy, original) {
                    (Strategy::Direct | Strategy::Fallback, _) | (_, None) => assert_eq!(r.max_deflection, 0.0),
                    (_, Some(o)) if o.nodes != plan.nodes => {
                        assert!(r.max_deflection > 0.0, "a repair off its path reports no deflection");
                        repairs_that_moved += 1;
                    }
                    _ => assert!(r.max_deflection >= 0.0),
                }
            }
        });
        assert!(repairs_that_moved > 0, "the test needs repairs that leave their diverse path");
    }
}
