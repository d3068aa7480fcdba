//! What a planner returns: the plan (its path, times and strategy), the timed path it follows
//! and what happened to each diverse path tried.

use super::smooth;
use crate::graph::search::QueryGraph;
use crate::roadmap::NoPath;
use crate::timing::Timing;

/// A path through the roadmap with its timing: the robot arrives at `nodes[k]` at `arrive[k]`
/// and leaves at `depart[k]` (later when it waits there).
#[derive(Clone, Debug, PartialEq)]
pub struct Timed {
    pub nodes: Vec<u32>,
    pub edges: Vec<u32>,
    pub arrive: Vec<f64>,
    pub depart: Vec<f64>,
    /// Geometric length (metric units).
    pub length: f64,
}

impl Timed {
    /// A path moved without waits by `timing`, leaving its first node at t0.
    pub fn without_waits(g: &QueryGraph, nodes: Vec<u32>, edges: Vec<u32>, t0: f64, timing: Timing) -> Timed {
        let mut arrive = Vec::with_capacity(nodes.len());
        let (mut length, mut t) = (0.0, t0);
        for (k, &v) in nodes.iter().enumerate() {
            if k > 0 {
                let (a, b) = (g.config(nodes[k - 1]), g.config(v));
                length += g.cx.space.distance(a, b);
                t += timing.duration(&g.cx.space, a, b);
            }
            // Uniform: the arrival as the paper's planners compute it, from the length so far.
            arrive.push(if timing.is_rest_to_rest() { t } else { t0 + length / timing.speed });
        }
        Timed { depart: arrive.clone(), nodes, edges, arrive, length }
    }

    /// The same path with its length as the search that found it summed it (the paper's
    /// planners report that figure).
    pub fn with_length(mut self, length: f64) -> Timed {
        self.length = length;
        self
    }

    pub fn arrival(&self) -> f64 {
        *self.arrive.last().unwrap_or(&0.0)
    }

    /// Total time spent waiting.
    pub fn waiting(&self) -> f64 {
        self.depart.iter().zip(&self.arrive).map(|(d, a)| d - a).sum()
    }

    /// This path followed by `next`, which starts where it ends.
    pub fn extend(&mut self, next: Timed) {
        if let Some(d) = self.depart.last_mut() {
            *d = next.depart[0];
        }
        self.nodes.extend_from_slice(&next.nodes[1..]);
        self.edges.extend(next.edges);
        self.arrive.extend_from_slice(&next.arrive[1..]);
        self.depart.extend_from_slice(&next.depart[1..]);
        self.length += next.length;
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Strategy {
    /// A diverse path was valid as it is.
    Direct,
    /// A diverse path was repaired by local deflection.
    Deflected,
    /// A diverse path was kept exactly, the robot waiting on it for bodies to pass (decided
    /// before smoothing, which may then shorten it).
    Waited,
    /// The default planner (space-time search) found the path.
    Fallback,
    Failed,
}

impl Strategy {
    pub fn name(self) -> &'static str {
        match self {
            Strategy::Direct => "direct",
            Strategy::Deflected => "deflected",
            Strategy::Waited => "waited",
            Strategy::Fallback => "fallback",
            Strategy::Failed => "failed",
        }
    }
}

/// Why a plan failed, for a program to act on (the plan's `reason` says it for a person, and
/// its wording may change).
#[derive(Clone, Debug, PartialEq)]
pub enum Failure {
    /// A moving body (its name) overlaps the robot where it stands at the start time `t`: no
    /// planner can move it.
    StartBlocked { body: String, t: f64 },
    /// The robot's configuration is in collision with the static scene.
    InCollision,
    /// Start and goal cannot be joined in the static roadmap.
    NotJoined(NoPath),
    /// A search ran out of its expansion or collision-check budget.
    Budget,
    /// No path among the bodies was found (within the horizon; for the waiting search, possibly
    /// within its validation budget).
    NoPath,
    /// Online: a re-recovery failed lately and the next is tried after a back-off.
    BackingOff,
    /// The planner stopped on an error (its reason says which).
    Error,
}

impl Failure {
    /// The cause's name, as `morseplan.failure.CAUSES` lists them.
    pub fn name(&self) -> &'static str {
        match self {
            Failure::StartBlocked { .. } => "start_blocked",
            Failure::InCollision => "in_collision",
            Failure::NotJoined(NoPath::StartNotConnected) => "start_not_connected",
            Failure::NotJoined(NoPath::GoalNotConnected) => "goal_not_connected",
            Failure::NotJoined(NoPath::Disconnected) => "disconnected",
            Failure::Budget => "budget",
            Failure::NoPath => "no_path",
            Failure::BackingOff => "blocked",
            Failure::Error => "unknown",
        }
    }

    /// The body at fault and when, where there is one.
    pub fn body_and_time(&self) -> Option<(&str, f64)> {
        match self {
            Failure::StartBlocked { body, t } => Some((body, *t)),
            _ => None,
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
    /// Why it failed (None when it did not).
    pub failure: Option<Failure>,
    /// Solution as query-graph nodes (see search::Overlay) and its cost (length).
    pub nodes: Vec<u32>,
    pub cost: f64,
    /// Arrival and departure time at each node (they differ where the robot waits).
    pub arrive: Vec<f64>,
    pub depart: Vec<f64>,
    /// Index of the diverse path the solution comes from.
    pub original: Option<usize>,
    pub tried: Vec<Tried>,
    pub checks: u64,
    pub expansions: u64,
    /// What smoothing did (None: not smoothed).
    pub smoothing: Option<smooth::Smoothing>,
    /// The waypoints' configurations when some are not roadmap nodes (a smoothed plan, whose
    /// `nodes` are `smooth::NO_NODE` there); None: those of `nodes`.
    pub configs: Option<Vec<f64>>,
}

impl Plan {
    pub(crate) fn failed(failure: Failure, reason: impl Into<String>) -> Self {
        Plan {
            strategy: Strategy::Failed,
            reason: reason.into(),
            failure: Some(failure),
            nodes: vec![],
            cost: f64::INFINITY,
            arrive: vec![],
            depart: vec![],
            original: None,
            tried: vec![],
            checks: 0,
            expansions: 0,
            smoothing: None,
            configs: None,
        }
    }

    /// A plan that follows `path`.
    pub(crate) fn found(strategy: Strategy, path: Timed, original: Option<usize>, tried: Vec<Tried>, checks: u64, expansions: u64) -> Self {
        Plan {
            strategy,
            reason: String::new(),
            failure: None,
            cost: path.length,
            nodes: path.nodes,
            arrive: path.arrive,
            depart: path.depart,
            original,
            tried,
            checks,
            expansions,
            smoothing: None,
            configs: None,
        }
    }
}
