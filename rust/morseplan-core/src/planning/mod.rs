//! The recovery planner (paper, Algorithms 1 and 2), the T1 baseline (traffic density ordering,
//! after Wang et al., as adapted in the paper's Table 1) and the default planner: a space-time
//! search over the whole roadmap, also offered alone as "replan from scratch".
//!
//! Time: the robot moves at uniform speed and never waits; a configuration's time is its arc
//! length divided by the speed.

mod deflect;
mod homotopy;
pub mod query;
mod replan;
mod t1;
mod t2;

use crate::error::{CoreError, Result};

use crate::spacetime::{DynScratch, Obstacles};
use crate::roadmap::Roadmap;
use crate::graph::search::{Overlay, QueryGraph, SearchWs};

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

/// Which planner answers a query among moving obstacles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Planner {
    /// The paper's recovery planner (Algorithms 1 and 2).
    T2,
    /// The traffic-density baseline of the paper's Table 1.
    T1,
    /// A space-time search over the whole roadmap, from scratch.
    Replan,
}

impl Planner {
    pub const ALL: [Planner; 3] = [Planner::T2, Planner::T1, Planner::Replan];

    pub fn name(self) -> &'static str {
        match self {
            Planner::T2 => "t2",
            Planner::T1 => "t1",
            Planner::Replan => "replan",
        }
    }

    pub fn parse(s: &str) -> Result<Self> {
        Self::ALL.into_iter().find(|p| p.name() == s).ok_or_else(|| {
            let valid: Vec<&str> = Self::ALL.iter().map(|p| p.name()).collect();
            CoreError::config("planner", s, format!("unknown planner (valid: {})", valid.join(", ")))
        })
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
    pub(crate) fn failed(reason: impl Into<String>) -> Self {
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
    pub(crate) fn graph(&self) -> QueryGraph<'a> {
        QueryGraph::new(&self.rm.complex, self.ov)
    }

    pub(crate) fn configs(&self, nodes: &[u32]) -> Vec<f64> {
        let g = self.graph();
        nodes.iter().flat_map(|&v| g.config(v).iter().copied()).collect()
    }

    /// Space-time validation of a node sequence leaving its first node at time t0: the first
    /// invalid segment, if any.
    pub(crate) fn invalid_segment(&self, nodes: &[u32], t0: f64, s: &mut DynScratch) -> Option<usize> {
        self.obstacles.first_invalid_segment(&self.rm.checker, &self.configs(nodes), t0, self.params.speed, s)
    }

    pub(crate) fn valid(&self, nodes: &[u32], t0: f64, s: &mut DynScratch) -> bool {
        self.invalid_segment(nodes, t0, s).is_none()
    }

    /// A failed plan when a moving body hits the robot's start at t = 0: no planner can move.
    pub(crate) fn start_blocked(&self, s: &mut DynScratch) -> Option<Plan> {
        let b = self.obstacles.hits_any(&self.rm.checker, &self.ov.start, 0.0, s)?;
        let mut p = Plan::failed(format!("the start is hit by moving obstacle '{}' at t = 0", self.obstacles.bodies[b].name));
        p.checks = s.checks;
        Some(p)
    }

    pub(crate) fn fallback(&self, tried: Vec<Tried>, why: &str, s: &mut DynScratch, ws: &mut SearchWs) -> Plan {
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
}

/// Maximum deflected distance (paper, eq. 4): over the deflected path's configurations b (at
/// resolution), the largest distance to the nearest configuration a of the original path.
pub fn max_deflection(space: &crate::space::ConfigSpace, original: &[f64], deflected: &[f64]) -> f64 {
    let (a, _) = space.densify(original);
    let (b, _) = space.densify(deflected);
    if a.is_empty() || b.is_empty() {
        return 0.0;
    }
    let tree = crate::graph::kdtree::KdTree::new(space, &a);
    let d = space.dof();
    b.chunks(d).map(|q| tree.nearest(q, 1).first().map_or(0.0, |x| x.1)).fold(0.0, f64::max)
}
