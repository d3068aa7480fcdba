//! One query on a roadmap, prepared once (the start and goal joined to the roadmap, the ranked
//! diverse paths) and then planned against any number of obstacle situations.

use super::{Failure, Plan, PlanParams, Planner, Problem, Strategy};
use crate::error::Result;
use crate::graph::search::{Overlay, SearchWs};
use crate::roadmap::{NoPath, Roadmap};
use crate::spacetime::Obstacles;
use crate::topology::diverse::{DiverseParams, DiversePath, DiverseSet};
use std::time::Instant;

pub struct Query {
    pub ov: Overlay,
    pub diverse: Vec<DiversePath>,
    /// Exact static distance of every node to the goal (empty when there is no path).
    pub to_goal: Vec<f64>,
    /// Shortest-path searches the diverse paths took.
    pub searches: usize,
    /// Seconds spent preparing (connecting and diverse paths).
    pub prepare_s: f64,
    /// Why start and goal cannot be joined in the static roadmap, if they cannot.
    pub no_path: Option<NoPath>,
}

impl Query {
    pub fn prepare(rm: &Roadmap, start: &[f64], goal: &[f64], p: &DiverseParams) -> Result<Query> {
        let t0 = Instant::now();
        let ov = rm.overlay_or_cancel(start, goal, Some(&p.cancel))?;
        p.cancel.check()?;
        let mut ws = SearchWs::default();
        let (set, no_path) = match rm.diverse_or_why(&ov, p, &mut ws)? {
            Ok(set) => (set, None),
            Err(why) => (DiverseSet::default(), Some(why)),
        };
        let DiverseSet { paths, searches, to_goal, .. } = set;
        Ok(Query { ov, diverse: paths, to_goal, searches, prepare_s: t0.elapsed().as_secs_f64(), no_path })
    }

    /// Plan among `obstacles` with `planner`; returns the plan and the seconds it took, or the
    /// "interrupted" error when `params.cancel` was set during the call.
    pub fn plan(&self, rm: &Roadmap, obstacles: &Obstacles, planner: Planner, params: &PlanParams) -> Result<(Plan, f64)> {
        // "Replan from scratch" computes its own heuristic: it does not get the goal tree that
        // diverse-path generation left behind.
        let to_goal = (!self.to_goal.is_empty() && planner != Planner::Replan).then_some(&self.to_goal[..]);
        let problem = self.checked_problem(rm, obstacles, params, to_goal)?;
        let mut ws = SearchWs::default();
        let t0 = Instant::now();
        let plan = match (&self.no_path, planner) {
            (Some(why), Planner::T2 | Planner::T1) => Plan::failed(Failure::NotJoined(*why), why.message()),
            (_, Planner::T2) if params.wait => problem.recover_waiting(&self.diverse, &mut ws),
            (_, Planner::T2) => problem.recover(&self.diverse, &mut ws),
            (_, Planner::T1) => problem.t1(&self.diverse, &mut ws),
            (_, Planner::Replan) => problem.replan(&mut ws),
        };
        let plan = self.blame_the_roadmap(self.label_waits(plan));
        let plan = if params.smooth { problem.smooth_plan(plan) } else { plan };
        params.cancel.check()?;
        Ok((plan, t0.elapsed().as_secs_f64()))
    }

    /// Would `params` plan among `obstacles` (their values, and the time scales they make with
    /// the bodies' times)? The error `plan` would give, without planning.
    pub fn check(&self, rm: &Roadmap, obstacles: &Obstacles, params: &PlanParams) -> Result<()> {
        self.checked_problem(rm, obstacles, params, None).map(|_| ())
    }

    fn checked_problem<'a>(&'a self, rm: &'a Roadmap, obstacles: &'a Obstacles, params: &'a PlanParams, to_goal: Option<&'a [f64]>) -> Result<Problem<'a>> {
        params.validate()?;
        if let Some(acc) = &params.acceleration {
            crate::timing::check_acceleration(rm.complex.dof, acc)?;
        }
        let problem = Problem::new(rm, &self.ov, obstacles, params, to_goal);
        problem.check_time_scales()?;
        Ok(problem)
    }

    /// The earliest the robot could reach the goal leaving its start at t0 at `speed` (the
    /// static shortest path; None when there is none).
    pub fn earliest_arrival(&self, t0: f64, speed: f64) -> Option<f64> {
        let d = *self.to_goal.get(self.ov.start_node() as usize)?;
        d.is_finite().then(|| t0 + d / speed)
    }

    /// When moving bodies occupy the goal between `from` and `to`: the intervals in which the
    /// robot standing there would meet one (sorted, merged), each with a body there at its
    /// middle (None if the middle is a graze no sample meets).
    pub fn goal_occupied(&self, rm: &Roadmap, obstacles: &Obstacles, from: f64, to: f64) -> Vec<(f64, f64, Option<usize>)> {
        let mut s = obstacles.scratch(&rm.checker);
        let goal = &self.ov.goal;
        let spans = obstacles.unsafe_times(&rm.checker, goal, from, to, &mut s);
        spans.into_iter().map(|(a, b)| (a, b, obstacles.hits_any(&rm.checker, goal, 0.5 * (a + b), &mut s))).collect()
    }

    /// A plan that found no path where start and goal cannot be joined in the static roadmap
    /// failed for that reason (the space-time search of "replan" meets it as "no path").
    fn blame_the_roadmap(&self, mut plan: Plan) -> Plan {
        if let (Some(why), Some(Failure::NoPath | Failure::Budget)) = (self.no_path, &plan.failure) {
            plan.failure = Some(Failure::NotJoined(why));
        }
        plan
    }

    /// A repair that keeps its diverse path's nodes exactly and only waits on them is
    /// `Waited`, not `Deflected` (the planners call every repair deflected).
    fn label_waits(&self, mut plan: Plan) -> Plan {
        let waits = plan.depart.iter().zip(&plan.arrive).any(|(d, a)| d > a);
        if plan.strategy == Strategy::Deflected && waits && plan.original.is_some_and(|i| self.diverse[i].path.nodes == plan.nodes) {
            plan.strategy = Strategy::Waited;
        }
        plan
    }
}
