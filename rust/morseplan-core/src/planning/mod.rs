//! The recovery planner (paper, Algorithms 1 and 2), the T1 baseline (traffic density ordering,
//! after Wang et al., as adapted in the paper's Table 1) and the default planner: a space-time
//! search over the whole roadmap, also offered alone as "replan from scratch".
//!
//! Time: the robot moves at its speed along the path's segments. In the paper's model it never
//! waits (a configuration's time is its arc length divided by the speed); with `wait` it may
//! also stand still at roadmap vertices, and the searches become safe-interval searches
//! (`sipp`) whose cost is the arrival time.

mod deflect;
mod homotopy;
pub mod query;
mod replan;
pub mod sipp;
pub mod smooth;
mod t1;
mod t2;

use crate::error::{CoreError, Result};
use crate::progress::Cancel;
use crate::spacetime::intervals::StandingMemo;
use std::cell::Cell;
use std::sync::Arc;

use crate::graph::search::{Overlay, QueryGraph, SearchWs};
use crate::roadmap::Roadmap;
use crate::spacetime::{DynScratch, Obstacles};
use crate::timing::{Profile, Timing};

/// Whether the robot may wait when a caller of the API does not say (the Python default):
/// yes. `PlanParams::default()` keeps the paper's model (never waiting) for the core's own
/// callers and tests.
pub const WAIT_BY_DEFAULT: bool = true;

/// Departure steps a plan's horizon may hold (see `Problem::check_time_scales`).
pub const MAX_TIME_STEPS: f64 = 1e8;
/// Cycles of one body a plan's horizon may hold.
pub const MAX_BODY_CYCLES: f64 = 1e6;

/// Configurations per path on which T1 estimates traffic density.
pub const TRAFFIC_SAMPLES: usize = 400;

#[derive(Clone, Debug)]
pub struct PlanParams {
    /// Robot speed (metric units per second).
    pub speed: f64,
    /// Each DOF's acceleration limit (DOF units per second squared; infinite: unlimited), one
    /// per DOF (`timing::check_acceleration`). None: the paper's uniform speed, every motion at
    /// `speed` from its first instant; given: every motion rest to rest (`timing`).
    pub acceleration: Option<Arc<[f64]>>,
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
    /// May the robot wait at roadmap vertices? (false: the paper's model.)
    pub wait: bool,
    /// Waiting planners plan arrivals up to this time (None: automatic, see `Problem::horizon`).
    pub horizon: Option<f64>,
    /// Departures a waiting planner tries along one edge are this far apart (None: automatic,
    /// see `Problem::wait_step`).
    pub wait_step: Option<f64>,
    /// The longest wait at one vertex (None: automatic, see `Problem::wait_window`).
    pub wait_window: Option<f64>,
    /// Polled by every search of the planners: a set flag stops the call (Query::plan then
    /// returns the "interrupted" error, never a partial plan).
    pub cancel: Cancel,
    /// When the robot leaves its start: 0 for a fresh query; the current time when it
    /// re-recovers from where it is in the middle of its motion (`execution`).
    pub start_time: f64,
    /// What earlier problems on the same roadmap found of the bodies' segments around standing
    /// configurations (the closed loop's re-recoveries share one); None: nothing shared.
    pub standing_memo: Option<Arc<StandingMemo>>,
    /// T2 with waiting: the search for an earlier arrival than a repair found without waiting
    /// may make this many times the collision checks that finding it made (its first pass; see
    /// `Problem::recover_waiting`). INFINITY: unbounded, the earliest arrival the deflections
    /// can find; 0: waiting only where a path cannot be repaired without it. The default, 0.5,
    /// keeps T2 with waiting within about 1.5x T2's time where no earlier arrival exists (a
    /// waiting check costs more than a plain one) and finds most earlier arrivals that effort
    /// 1 finds (docs/decisions.md, "Waiting, third round").
    pub improve_effort: f64,
    /// The planners give up (fail) once they have made this many collision checks (u64::MAX:
    /// no limit; the closed loop's re-recoveries set one, since a re-recovery must answer
    /// within about a control period). Counts, not time: plans stay reproducible.
    pub max_checks: u64,
    /// Smooth the plan found (`smooth`): shortcuts that keep it valid among the bodies, in its
    /// homotopy class, at the robot's speed. Off by default here (the paper's planners); the
    /// Python API turns it on (`SMOOTH_BY_DEFAULT`), its paper experiments off.
    pub smooth: bool,
}

impl PlanParams {
    /// The parameters a plan can run with, or a typed error naming the first that cannot:
    /// `speed` finite > 0; `labels_per_node` and `deflect_labels` in 1..=255 (a node's label
    /// count is a byte); `max_expansions` and `deflect_budget` > 0; `horizon`, `wait_step` and
    /// `wait_window` finite > 0 when given; `improve_effort` >= 0 (infinite: unbounded); every
    /// acceleration limit > 0 (`timing::check_acceleration`, which the caller gives the DOF).
    pub fn validate(&self) -> Result<()> {
        crate::error::require_positive("speed", self.speed)?;
        for (name, v) in [("labels_per_node", self.labels_per_node), ("deflect_labels", self.deflect_labels)] {
            if v == 0 {
                return Err(CoreError::config(name, 0, "must be > 0"));
            }
            if v > 255 {
                return Err(CoreError::config(name, v, "must be <= 255"));
            }
        }
        for (name, v) in [("max_expansions", self.max_expansions), ("deflect_budget", self.deflect_budget)] {
            if v == 0 {
                return Err(CoreError::config(name, 0, "must be > 0"));
            }
        }
        for (name, v) in [("horizon", self.horizon), ("wait_step", self.wait_step), ("wait_window", self.wait_window)] {
            if let Some(v) = v {
                crate::error::require_positive(name, v)?;
            }
        }
        if self.improve_effort.is_nan() || self.improve_effort < 0.0 {
            return Err(CoreError::config("improve_effort", self.improve_effort, "must be a number >= 0 (inf: unbounded)"));
        }
        if let Some(acc) = &self.acceleration {
            crate::timing::check_acceleration(acc.len(), acc)?;
        }
        Ok(())
    }

    /// The timing rule of the plans (speed, acceleration limits).
    pub fn timing(&self) -> Timing<'_> {
        Timing { speed: self.speed, acceleration: self.acceleration.as_deref() }
    }
}

/// Whether the Python API smooths the plans it returns when not told.
pub const SMOOTH_BY_DEFAULT: bool = true;

impl Default for PlanParams {
    fn default() -> Self {
        PlanParams {
            speed: 1.0,
            acceleration: None,
            fallback: true,
            labels_per_node: 3,
            deflect_labels: 1,
            deflect_budget: 2_000,
            max_expansions: 200_000,
            early_stop: true,
            wait: false,
            horizon: None,
            wait_step: None,
            wait_window: None,
            cancel: Cancel::default(),
            start_time: 0.0,
            standing_memo: None,
            improve_effort: 0.5,
            max_checks: u64::MAX,
            smooth: false,
        }
    }
}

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
    pub(crate) fn failed(reason: impl Into<String>) -> Self {
        Plan {
            strategy: Strategy::Failed,
            reason: reason.into(),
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

/// The planner's view of one query among moving obstacles.
pub struct Problem<'a> {
    pub rm: &'a Roadmap,
    pub ov: &'a Overlay,
    pub obstacles: &'a Obstacles,
    pub params: &'a PlanParams,
    /// Exact static distance of every node to the goal (from diverse-path generation), used as
    /// the heuristic of searches towards the goal; the metric distance otherwise.
    pub to_goal: Option<&'a [f64]>,
    /// Nodes settled so far by the searches of this call (deflection and space-time search).
    pub expanded: Cell<u64>,
    /// `horizon()`, once computed (the safe-interval lookups ask for it at every step).
    pub horizon_memo: Cell<Option<f64>>,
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
        self.obstacles.first_invalid_segment(&self.rm.checker, &self.configs(nodes), t0, self.params.timing(), true, s)
    }

    /// `valid` for a node sequence whose first node the robot has been found safe at, at `t0`:
    /// the search's own root (the start, or the end of a segment already validated) or the end
    /// of the edge that reached it, validated at that arrival time (these searches never
    /// wait). Testing it again would repeat a check whose answer is known.
    pub(crate) fn valid_from_reached(&self, nodes: &[u32], t0: f64, s: &mut DynScratch) -> bool {
        self.obstacles.first_invalid_segment(&self.rm.checker, &self.configs(nodes), t0, self.params.timing(), false, s).is_none()
    }

    /// Seconds the robot takes along `nodes` without waiting; `cost` is their length (uniform
    /// timing: cost / speed, as the paper's planners compute it).
    pub(crate) fn travel_time(&self, nodes: &[u32], cost: f64) -> f64 {
        let timing = self.params.timing();
        if !timing.is_rest_to_rest() {
            return cost / timing.speed;
        }
        let g = self.graph();
        nodes.windows(2).map(|w| timing.duration(&g.cx.space, g.config(w[0]), g.config(w[1]))).sum()
    }

    /// The straight motion a -> b taking `dur` seconds under the plan's timing rule.
    pub(crate) fn motion_over(&self, a: &[f64], b: &[f64], dur: f64) -> Profile {
        self.params.timing().over(&self.rm.checker.space, a, b, dur)
    }

    /// Count one settled node (the `expansions` metric).
    pub(crate) fn count_expansion(&self) {
        self.expanded.set(self.expanded.get() + 1);
    }

    pub(crate) fn cancelled(&self) -> bool {
        self.params.cancel.is_set()
    }

    /// Edge ids of a node sequence.
    pub(crate) fn edges_of(&self, nodes: &[u32]) -> Vec<u32> {
        let g = self.graph();
        nodes.windows(2).map(|w| g.edge_between(w[0], w[1]).expect("consecutive path nodes share an edge").0).collect()
    }

    pub(crate) fn valid(&self, nodes: &[u32], t0: f64, s: &mut DynScratch) -> bool {
        self.invalid_segment(nodes, t0, s).is_none()
    }

    /// When the robot leaves its start (see `PlanParams::start_time`).
    pub(crate) fn t0(&self) -> f64 {
        self.params.start_time
    }

    /// Refuse time scales no plan can span: the horizon must be finite and hold at most
    /// `MAX_TIME_STEPS` departure steps and `MAX_BODY_CYCLES` cycles of any body. A robot or a
    /// body at 1e-300 or 1e308 units per second would otherwise make the safe-interval lists
    /// and the unrolled trajectories grow without bound (an abort on a 4 GiB allocation, or
    /// a search that never ends).
    pub(crate) fn check_time_scales(&self) -> Result<()> {
        let (horizon, step) = (self.horizon(), self.wait_step());
        // Under acceleration limits the motions' ramps may be what stretches the horizon: they
        // are to blame when the horizon without them would be fine.
        let (base, ramps) = self.horizon_parts();
        let fine = |h: f64| h.is_finite() && step.is_finite() && step > 0.0 && h / step <= MAX_TIME_STEPS;
        let robot_field = if self.params.horizon.is_some() {
            "horizon"
        } else if self.params.wait_step.is_some() {
            "wait_step"
        } else if ramps > 0.0 && fine(base) {
            "acceleration"
        } else {
            "speed"
        };
        let slowest = self.params.acceleration.as_deref().map_or(f64::NAN, |a| a.iter().copied().fold(f64::INFINITY, f64::min));
        let robot_value = short_number(match robot_field {
            "horizon" => horizon,
            "wait_step" => step,
            "acceleration" => slowest,
            _ => self.params.speed,
        });
        if !(horizon.is_finite() && step.is_finite() && step > 0.0) {
            return Err(CoreError::config(
                robot_field,
                robot_value,
                format!("gives a planning horizon of {horizon:.3e} s with departures {step:.3e} s apart: both must be finite"),
            ));
        }
        if horizon / step > MAX_TIME_STEPS {
            return Err(CoreError::config(
                robot_field,
                robot_value,
                format!("gives a planning horizon of {horizon:.3e} s in departure steps of {step:.3e} s: {:.3e} steps, above the limit of {MAX_TIME_STEPS:.0e} (the robot's and the bodies' time scales are too far apart: bring the speeds closer, or give horizon / wait_step)", horizon / step),
            ));
        }
        for b in &self.obstacles.bodies {
            let span = b.traj.times.last().unwrap() - b.traj.times[0];
            let repeats = b.traj.repeat != crate::spacetime::trajectory::Repeat::Hold;
            if repeats && span > 0.0 && horizon / span > MAX_BODY_CYCLES {
                return Err(CoreError::obstacle(
                    format!("obstacles['{}'].times", b.name),
                    format!("{span:.3e} s"),
                    format!("one trajectory takes {span:.3e} s: the planning horizon of {horizon:.3e} s would hold {:.3e} of its cycles, above the limit of {MAX_BODY_CYCLES:.0e} (the body is far faster than the robot: bring the speeds closer)", horizon / span),
                ));
            }
        }
        Ok(())
    }

    /// How far ahead waiting planners plan: three times the static shortest path's duration
    /// plus two of the longest body cycles (a robot that must let a crowd pass waits at most
    /// about one cycle of each body) after the start time, unless given.
    pub(crate) fn horizon(&self) -> f64 {
        if let Some(h) = self.horizon_memo.get() {
            return h;
        }
        let h = self.compute_horizon();
        self.horizon_memo.set(Some(h));
        h
    }

    fn compute_horizon(&self) -> f64 {
        if let Some(h) = self.params.horizon {
            return h;
        }
        let (base, ramps) = self.horizon_parts();
        base + ramps
    }

    /// The automatic horizon as (its part without the motions' acceleration ramps, the ramps'
    /// part: 0 under uniform timing).
    fn horizon_parts(&self) -> (f64, f64) {
        let g = self.graph();
        let shortest = match self.to_goal {
            Some(d) if d[self.ov.start_node() as usize].is_finite() => d[self.ov.start_node() as usize],
            _ => 3.0 * g.cx.space.distance(&self.ov.start, &self.ov.goal),
        };
        let cycle = self.obstacles.bodies.iter().map(|b| 2.0 * (b.traj.times.last().unwrap() - b.traj.times[0])).fold(0.0, f64::max);
        // Rest to rest, every motion also speeds up and slows down: about two per roadmap
        // radius of the path.
        let motions = (2.0 * shortest / self.rm.complex.radius).ceil() + 2.0;
        let ramps = motions * self.params.timing().ramp_overhead(&g.cx.space);
        (self.t0() + 3.0 * shortest / self.params.speed + 2.0 * cycle, 3.0 * ramps)
    }

    /// The collision-check count up to which a search for an earlier arrival may go, once a
    /// path found with `spent` checks is in hand (`PlanParams::improve_effort`; u64::MAX when the
    /// effort is unbounded).
    pub(crate) fn improvement_limit(&self, spent: u64) -> u64 {
        let effort = self.params.improve_effort;
        if effort.is_finite() {
            spent.saturating_add((effort * spent as f64).min(u64::MAX as f64 / 2.0) as u64)
        } else {
            u64::MAX
        }
    }

    /// The longest a waiting planner lets the robot stand at one vertex: the time to cross eight
    /// roadmap radii, unless given.
    pub(crate) fn wait_window(&self) -> f64 {
        self.params.wait_window.unwrap_or(4.0 * self.rm.complex.radius / self.params.speed)
    }

    /// Departures tried along an edge are this far apart: an eighth of the time to cross one
    /// roadmap radius, unless given.
    pub(crate) fn wait_step(&self) -> f64 {
        self.params.wait_step.unwrap_or(self.rm.complex.radius / self.params.speed / 8.0)
    }

    /// A failed plan when a moving body hits the robot's start at the start time: no planner
    /// can move.
    pub(crate) fn start_blocked(&self, s: &mut DynScratch) -> Option<Plan> {
        let b = self.obstacles.hits_any(&self.rm.checker, &self.ov.start, self.t0(), s)?;
        let mut p = Plan::failed(format!("the start is hit by moving obstacle '{}' at t = {}", self.obstacles.bodies[b].name, self.t0()));
        p.checks = s.checks;
        Some(p)
    }

    pub(crate) fn fallback(&self, tried: Vec<Tried>, why: &str, s: &mut DynScratch, ws: &mut SearchWs) -> Plan {
        if !self.params.fallback {
            let mut p = Plan::failed(format!("{why} (fallback disabled)"));
            p.tried = tried;
            p.checks = s.checks;
            p.expansions = self.expanded.get();
            return p;
        }
        let mut p = self.space_time_search(s, ws);
        p.tried = tried;
        p.expansions = self.expanded.get();
        if p.strategy == Strategy::Failed {
            p.reason = format!("{why}, and the space-time search failed: {}", p.reason);
        }
        p
    }
}

/// A number as a user reads it: plain when moderate, in exponent form when huge or tiny.
fn short_number(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e6).contains(&x.abs()) {
        format!("{x:.3e}")
    } else {
        format!("{x}")
    }
}

/// Maximum deflected distance (paper, eq. 4): over the deflected path's configurations b (at
/// resolution), the largest distance to the nearest configuration a of the original path.
pub fn max_deflection(space: &crate::space::ConfigSpace, original: &[f64], deflected: &[f64]) -> f64 {
    let (a, _) = space.densify(original);
    let (b, _) = space.densify(deflected);
    directed_hausdorff(space, &a, &b)
}

/// Points of `a` looked at around a point's neighbour's nearest, for its first upper bound.
const HAUSDORFF_WINDOW: usize = 32;
/// Consecutive points of `a` bounded together by one ball.
const HAUSDORFF_BLOCK: usize = 64;
/// Consecutive blocks bounded together by one ball (a second level: a point far from the whole
/// group skips its blocks without a distance to each).
const HAUSDORFF_GROUP: usize = 16;

/// Consecutive points `lo..hi` of a path bounded by the ball of radius `r` round point `c`.
#[derive(Clone, Copy)]
struct Ball {
    lo: usize,
    hi: usize,
    c: usize,
    r: f64,
}

/// Balls over consecutive runs of `size` of `n` items, with the centre and radius the closures
/// give for a run lo..hi.
fn balls(n: usize, size: usize, centre_of: impl Fn(usize, usize) -> usize, radius: impl Fn(usize, usize, usize) -> f64) -> Vec<Ball> {
    (0..n)
        .step_by(size)
        .map(|lo| {
            let hi = (lo + size).min(n);
            let c = centre_of(lo, hi);
            Ball { lo, hi, c, r: radius(lo, hi, c) }
        })
        .collect()
}

/// max over b of min over a of the distance, exactly, for point sequences along paths (0 when
/// either is empty). A kd-tree is the wrong tool here: the samples of a path lie on a curve, and
/// in a space with wrapping angles the seam images multiply its searches (seconds for the
/// 16,000 samples of a Pipes path). Instead: an upper bound for every b from a window around
/// its predecessor's nearest a (consecutive samples are close); then exact minima in decreasing
/// order of those bounds, all stopping once the bounds fall below the running maximum, each
/// stopping as soon as it finds an a closer than that maximum (such a b cannot raise it) and
/// skipping groups of blocks, then blocks, of consecutive a whose bounding ball is farther than
/// its best so far (the metric, weighted and wrapped, obeys the triangle inequality). Only the
/// balls that could hold a closer point are sorted: a point far from most of `a` (a long
/// deflection) costs a distance per group, not one per block and a sort of them all.
pub fn directed_hausdorff(space: &crate::space::ConfigSpace, a: &[f64], b: &[f64]) -> f64 {
    let d = space.dof();
    if d == 0 || a.is_empty() || b.is_empty() {
        return 0.0;
    }
    let (na, nb) = (a.len() / d, b.len() / d);
    let pa = |i: usize| &a[i * d..(i + 1) * d];
    let pb = |j: usize| &b[j * d..(j + 1) * d];
    let upper = window_bounds(space, a, b);
    let blocks = balls(na, HAUSDORFF_BLOCK, |lo, hi| (lo + hi) / 2, |lo, hi, c| (lo..hi).map(|i| space.distance(pa(c), pa(i))).fold(0.0, f64::max));
    // A group's ball holds its blocks' balls (centre: its middle block's centre).
    let groups = balls(
        blocks.len(),
        HAUSDORFF_GROUP,
        |lo, hi| blocks[(lo + hi) / 2].c,
        |lo, hi, c| (lo..hi).map(|k| space.distance(pa(c), pa(blocks[k].c)) + blocks[k].r).fold(0.0, f64::max),
    );
    let mut order: Vec<usize> = (0..nb).collect();
    order.sort_by(|&x, &y| upper[y].total_cmp(&upper[x]).then(x.cmp(&y)));
    let mut cmax = 0.0f64;
    // (lower bound, ball index) of the balls that could hold a sample closer than the best.
    let mut near_groups: Vec<(f64, usize)> = Vec::new();
    let mut near_blocks: Vec<(f64, usize)> = Vec::new();
    let candidates = |balls: &[Ball], range: std::ops::Range<usize>, q: &[f64], below: f64, out: &mut Vec<(f64, usize)>| {
        out.clear();
        out.extend(range.filter_map(|k| {
            let lower = space.distance(q, pa(balls[k].c)) - balls[k].r;
            (lower < below).then_some((lower, k))
        }));
        out.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    };
    for j in order {
        let q = pb(j);
        let mut cmin = upper[j];
        if cmin <= cmax {
            break;
        }
        candidates(&groups, 0..groups.len(), q, cmin, &mut near_groups);
        'groups: for &(lower, g) in &near_groups {
            if lower >= cmin {
                break;
            }
            candidates(&blocks, groups[g].lo..groups[g].hi, q, cmin, &mut near_blocks);
            for &(lower, k) in &near_blocks {
                if lower >= cmin {
                    break;
                }
                for i in blocks[k].lo..blocks[k].hi {
                    cmin = cmin.min(space.distance(q, pa(i)));
                }
                if cmin <= cmax {
                    break 'groups; // this b cannot raise the maximum
                }
            }
        }
        cmax = cmax.max(cmin);
    }
    cmax
}

/// For every b, the distance to its nearest a within a window around its predecessor's.
fn window_bounds(space: &crate::space::ConfigSpace, a: &[f64], b: &[f64]) -> Vec<f64> {
    let d = space.dof();
    let na = a.len() / d;
    let mut hint = 0usize;
    b.chunks(d)
        .map(|q| {
            let (lo, hi) = (hint.saturating_sub(HAUSDORFF_WINDOW), (hint + HAUSDORFF_WINDOW + 1).min(na));
            let (mut best, mut at) = (f64::INFINITY, hint);
            for i in lo..hi {
                let x = space.distance(q, &a[i * d..(i + 1) * d]);
                if x < best {
                    best = x;
                    at = i;
                }
            }
            hint = at;
            best
        })
        .collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::query::Query;

    #[test]
    fn directed_hausdorff_matches_brute_force_with_wrapping_angles() {
        use crate::rng::Rng;
        use crate::space::{ConfigSpace, DofKind};
        use std::f64::consts::PI;
        let space = ConfigSpace {
            kinds: vec![DofKind::Linear, DofKind::Angular { wrap: true }, DofKind::Angular { wrap: true }],
            lower: vec![-5.0, -PI, -PI],
            upper: vec![5.0, PI, PI],
            weights: vec![1.0, 2.0, 0.5],
            resolution: vec![0.05, 0.05, 0.05],
        };
        let mut rng = Rng::new(7, 0);
        for case in 0..44 {
            let path = |n: usize, rng: &mut Rng| -> Vec<f64> {
                (0..n).flat_map(|_| [10.0 * rng.uniform() - 5.0, PI * (2.0 * rng.uniform() - 1.0), PI * (2.0 * rng.uniform() - 1.0)]).collect()
            };
            // The last cases are long (thousands of samples: several groups of blocks).
            let original = path(if case >= 40 { 30 } else { 2 + case % 5 }, &mut rng);
            // Half the cases share the original's ends and part of its route, as deflections do.
            let deflected = if case % 2 == 0 {
                let mut d = original.clone();
                let mid = path(1, &mut rng);
                d.splice(3..3, mid);
                d
            } else {
                path(2 + case % 4, &mut rng)
            };
            let (a, _) = space.densify(&original);
            let (b, _) = space.densify(&deflected);
            let brute = b.chunks(3).map(|q| a.chunks(3).map(|p| space.distance(q, p)).fold(f64::INFINITY, f64::min)).fold(0.0, f64::max);
            assert_eq!(max_deflection(&space, &original, &deflected), brute, "case {case}");
        }
        assert_eq!(directed_hausdorff(&space, &[], &[1.0, 0.0, 0.0]), 0.0);
    }
    use super::*;
    use crate::collision::tests::walled_room;
    use crate::collision::Checker;
    use crate::geometry::{Iso, V3};
    use crate::graph::search::GraphPath;
    use crate::progress::Cancel;
    use crate::rng::Rng;
    use crate::roadmap::BuildParams;
    use crate::robot::{tests::box_link, BaseKind, RobotModel};
    use crate::spacetime::{MovingBody, Repeat, Trajectory};
    use crate::topology::diverse::DiverseParams;
    use std::sync::Arc;

    pub(crate) fn planar_box(hx: f64, hy: f64) -> Arc<RobotModel> {
        Arc::new(RobotModel::new("box", BaseKind::Planar3, Iso::identity(), vec![box_link("body", hx, hy, 0.5, V3::zeros())], vec![], &[]).unwrap())
    }

    pub(crate) fn roadmap(robot: Arc<RobotModel>, samples: usize, seed: u64) -> Roadmap {
        let world = Arc::new(walled_room());
        let space = robot.space(&world.bounds, 0.02, 0.05);
        Roadmap::build(Arc::new(Checker::new(world, robot, space)), &BuildParams::new(samples, seed)).unwrap()
    }

    /// A body on random timed waypoints through free vertices of the roadmap (or parked).
    pub(crate) fn random_body(rm: &Roadmap, rng: &mut Rng, name: String) -> MovingBody {
        let model = planar_box(rng.range(0.15, 0.6), rng.range(0.15, 0.6));
        let space = model.space(&rm.checker.world.bounds, 0.02, 0.05);
        let n = rm.complex.num_vertices();
        let count = 1 + rng.below(5);
        let (mut configs, mut times, mut t) = (Vec::new(), Vec::new(), rng.range(0.0, 3.0));
        for _ in 0..count {
            configs.extend_from_slice(rm.complex.vertex(rng.below(n)));
            times.push(t);
            t += rng.range(0.5, 8.0);
        }
        let repeat = Repeat::ALL[rng.below(3)];
        MovingBody::new(name, model, space, Trajectory::new(3, configs, times, repeat, "body").unwrap()).unwrap()
    }

    /// Random problems on the walled room: `roadmaps` random roadmaps, `per_roadmap` queries
    /// on each between random free samples, among `min + rng.below(span)` random bodies.
    pub(crate) fn random_problems(
        rng: &mut Rng,
        roadmaps: u64,
        per_roadmap: usize,
        (min, span): (usize, usize),
        mut each: impl FnMut(&Roadmap, &Query, &Obstacles, &mut Rng),
    ) {
        for seed in 0..roadmaps {
            let rm = roadmap(planar_box(0.5, 0.25), 700, seed);
            let n = rm.complex.num_vertices();
            for _ in 0..per_roadmap {
                let (start, goal) = (rm.complex.vertex(rng.below(n)).to_vec(), rm.complex.vertex(rng.below(n)).to_vec());
                let q = Query::prepare(&rm, &start, &goal, &DiverseParams::new(6)).unwrap();
                let count = min + rng.below(span);
                let obstacles = Obstacles { bodies: (0..count).map(|i| random_body(&rm, rng, format!("b{i}"))).collect() };
                each(&rm, &q, &obstacles, rng);
            }
        }
    }

    /// The path a plan returns, checked by the space-time validator and by brute force: every
    /// resolution sample of every edge, statically and against every body at the time the
    /// robot is there.
    fn assert_valid(rm: &Roadmap, q: &Query, obstacles: &Obstacles, plan: &Plan, timing: Timing) {
        let configs = rm.path_configs(&q.ov, &GraphPath { nodes: plan.nodes.clone(), edges: vec![], cost: plan.cost });
        assert_eq!(&configs[..3], &q.ov.start[..], "a path starts at the start");
        assert_eq!(&configs[configs.len() - 3..], &q.ov.goal[..], "and ends at the goal");
        let mut s = obstacles.scratch(&rm.checker);
        assert_eq!(obstacles.first_invalid_segment(&rm.checker, &configs, 0.0, timing, true, &mut s), None, "{:?} returned an invalid path", plan.strategy);
        let mut st = rm.checker.scratch();
        let (space, mut t, mut x) = (&rm.checker.space, 0.0, vec![0.0; 3]);
        for w in configs.chunks(3).collect::<Vec<_>>().windows(2) {
            assert!(rm.checker.motion_valid_brute_force(w[0], w[1], &mut st), "statically invalid edge {:?} -> {:?}", w[0], w[1]);
            let (n, motion) = (space.steps(w[0], w[1]), timing.profile(space, w[0], w[1]));
            for j in 0..=n {
                space.interpolate(w[0], w[1], j as f64 / n as f64, &mut x);
                let tj = t + motion.time_at(j as f64 / n as f64);
                assert_eq!(obstacles.hits_any(&rm.checker, &x, tj, &mut s), None, "{:?}: a body hits {x:?} at t = {tj}", plan.strategy);
            }
            t += motion.dur();
        }
    }

    /// No planner ever returns a path that fails validation, on random problems: random
    /// roadmaps of the walled room, random start and goal among free samples, random moving
    /// bodies of random sizes and repeat modes, random speeds.
    #[test]
    fn planners_never_return_invalid_paths() {
        let mut rng = Rng::new(77, 1);
        let (mut solved, mut deflected_or_fallback) = (0, 0);
        random_problems(&mut rng, 3, 6, (1, 6), |rm, q, obstacles, rng| {
            let params = PlanParams { speed: rng.range(0.5, 3.0), ..Default::default() };
            for planner in Planner::ALL {
                let (plan, _) = q.plan(rm, obstacles, planner, &params).unwrap();
                if plan.strategy == Strategy::Failed {
                    continue;
                }
                assert_valid(rm, q, obstacles, &plan, params.timing());
                solved += 1;
                if matches!(plan.strategy, Strategy::Deflected | Strategy::Waited | Strategy::Fallback) {
                    deflected_or_fallback += 1;
                    assert!(plan.expansions > 0, "{:?} by {planner:?} settled nodes: expansions must count them", plan.strategy);
                }
            }
        });
        assert!(solved > 30, "the test needs solved problems, got {solved}");
        assert!(deflected_or_fallback > 3, "the test needs repairs, got {deflected_or_fallback}");
    }

    /// Under acceleration limits every planner, waiting or not, smoothed or not, returns paths
    /// whose every motion is rest to rest within the limits (no DOF above its acceleration
    /// limit, the metric speed never above `speed`, no motion faster than its fastest profile)
    /// and free of every body at every resolution sample at the time the robot is there (brute
    /// force, waits sampled every 0.01 s).
    #[test]
    fn planners_keep_acceleration_limits() {
        let mut rng = Rng::new(79, 2);
        let (mut solved, mut waited, mut smoothed) = (0, 0, 0);
        random_problems(&mut rng, 2, 6, (1, 6), |rm, q, obstacles, rng| {
            let acc: Arc<[f64]> = (0..3).map(|_| rng.range(0.2, 3.0)).collect::<Vec<_>>().into();
            let space = &rm.checker.space;
            for (wait, smooth) in [(false, false), (true, false), (true, true)] {
                let params = PlanParams { speed: rng.range(0.5, 3.0), acceleration: Some(acc.clone()), wait, smooth, ..Default::default() };
                let timing = params.timing();
                for planner in Planner::ALL {
                    let (plan, _) = q.plan(rm, obstacles, planner, &params).unwrap();
                    if plan.strategy == Strategy::Failed {
                        continue;
                    }
                    solved += 1;
                    smoothed += plan.smoothing.as_ref().is_some_and(|m| m.shortcuts > 0) as usize;
                    let configs = plan
                        .configs
                        .clone()
                        .unwrap_or_else(|| rm.path_configs(&q.ov, &GraphPath { nodes: plan.nodes.clone(), edges: vec![], cost: plan.cost }));
                    let point = |k: usize| &configs[k * 3..(k + 1) * 3];
                    let (mut s, mut x) = (obstacles.scratch(&rm.checker), vec![0.0; 3]);
                    for k in 0..plan.arrive.len() {
                        let (a, d) = (plan.arrive[k], plan.depart[k]);
                        waited += (d > a) as usize;
                        let waits = ((d - a) / 0.01).ceil() as usize;
                        for j in 0..=waits {
                            let t = a + (d - a) * j as f64 / waits.max(1) as f64;
                            assert_eq!(obstacles.hits_any(&rm.checker, point(k), t, &mut s), None, "{planner:?}: hit while standing at waypoint {k}, t = {t}");
                        }
                        if k + 1 == plan.arrive.len() {
                            continue;
                        }
                        let (qa, qb) = (point(k), point(k + 1));
                        let dur = plan.arrive[k + 1] - d;
                        let fastest = timing.profile(space, qa, qb);
                        assert!(
                            dur >= fastest.dur() * (1.0 - 1e-9) - 1e-12,
                            "{planner:?}: motion {k} takes {dur} s, faster than its fastest profile ({} s)",
                            fastest.dur()
                        );
                        let motion = timing.over(space, qa, qb, dur);
                        let (peak, alpha) = motion.peaks();
                        assert!(peak * space.distance(qa, qb) <= params.speed * (1.0 + 1e-6), "{planner:?}: motion {k} above the speed");
                        for i in 0..3 {
                            assert!(
                                alpha * space.diff(i, qa[i], qb[i]).abs() <= acc[i] * (1.0 + 1e-6),
                                "{planner:?}: DOF {i} above its acceleration limit on motion {k}"
                            );
                        }
                        let n = space.steps(qa, qb);
                        for j in 0..=n {
                            let f = j as f64 / n as f64;
                            space.interpolate(qa, qb, f, &mut x);
                            let t = d + motion.time_at(f);
                            assert_eq!(obstacles.hits_any(&rm.checker, &x, t, &mut s), None, "{planner:?}: a body hits motion {k} at t = {t}");
                        }
                    }
                }
            }
        });
        assert!(solved > 30 && waited > 0 && smoothed > 0, "the test needs solved, waiting and smoothed plans: {solved} / {waited} / {smoothed}");
    }

    /// T2 with waiting at improvement effort 0 is T2 wherever T2 succeeds (the same path, with
    /// its uniform timing, be it a repair or T2's fallback); more effort never arrives later
    /// (the second pass with a budget is a prefix of the pass without); and at every effort it
    /// solves whatever effort 0 solves.
    #[test]
    fn more_improvement_effort_never_arrives_later() {
        let mut rng = Rng::new(78, 1);
        let (mut compared, mut improved) = (0, 0);
        random_problems(&mut rng, 2, 8, (1, 6), |rm, q, obstacles, _| {
            let plan =
                |wait: bool, improve_effort: f64| q.plan(rm, obstacles, Planner::T2, &PlanParams { wait, improve_effort, ..Default::default() }).unwrap().0;
            let t2 = plan(false, 1.0);
            let [none, one, all] = [0.0, 1.0, f64::INFINITY].map(|e| plan(true, e));
            if t2.strategy != Strategy::Failed {
                assert_eq!(none.nodes, t2.nodes, "effort 0 is T2's own repair (or fallback)");
                assert_eq!(none.arrive, t2.arrive);
            }
            if none.strategy == Strategy::Failed {
                return;
            }
            assert!(one.strategy != Strategy::Failed && all.strategy != Strategy::Failed);
            let arrival = |p: &Plan| *p.arrive.last().unwrap();
            assert!(arrival(&all) <= arrival(&one) + 1e-9 && arrival(&one) <= arrival(&none) + 1e-9, "{} {} {}", arrival(&all), arrival(&one), arrival(&none));
            compared += 1;
            improved += (arrival(&all) < arrival(&none) - 1e-9) as usize;
        });
        assert!(compared > 8 && improved > 0, "{compared} compared, {improved} improved by waiting");
    }

    /// Where T2 with waiting repairs nothing within deflection's congestion budget, it tries
    /// again at growing budgets, up to the space-time search's (`Problem::rescue`): so with
    /// that budget cut to one validation (and no fallback), it still solves what it solves
    /// with the default.
    #[test]
    fn waiting_rescues_do_not_depend_on_the_congestion_budget() {
        let mut rng = Rng::new(79, 3);
        let (mut rescued, mut cases) = (0, 0);
        random_problems(&mut rng, 3, 10, (3, 8), |rm, q, obstacles, _| {
            let plan = |wait: bool, deflect_budget: usize| {
                q.plan(rm, obstacles, Planner::T2, &PlanParams { wait, deflect_budget, fallback: false, ..Default::default() }).unwrap().0
            };
            if plan(false, 2_000).strategy != Strategy::Failed {
                return; // T2 repairs it: not a rescue
            }
            cases += 1;
            let (default, starved) = (plan(true, 2_000), plan(true, 1));
            assert_eq!(default.strategy == Strategy::Failed, starved.strategy == Strategy::Failed, "the congestion budget decided a rescue");
            rescued += matches!(starved.strategy, Strategy::Deflected | Strategy::Waited) as usize;
        });
        assert!(rescued > 0, "{cases} cases T2 fails, none rescued by waiting");
    }

    /// T1's traffic estimate looks at a few hundred configurations of a path: a small parked
    /// body between two of them has density 0 but blocks the path. T1 must still refuse it.
    #[test]
    fn t1_validates_paths_whose_traffic_estimate_is_zero() {
        // A robot thin along its motion (y): one resolution sample of the path touches the body.
        let rm = roadmap(planar_box(0.5, 0.005), 400, 5);
        let (start, goal) = (vec![-9.0, -9.0, 0.0], vec![-9.0, 9.0, 0.0]);
        let q = Query::prepare(&rm, &start, &goal, &DiverseParams::new(4)).unwrap();
        assert_eq!(q.diverse[0].path.nodes.len(), 2, "the shortest path is the direct motion");
        let direct = rm.path_configs(&q.ov, &q.diverse[0].path);
        let speck = planar_box(0.001, 0.001);
        let space = speck.space(&rm.checker.world.bounds, 0.02, 0.05);
        let n = rm.checker.space.steps(&start, &goal);
        let found = (1..n).find_map(|j| {
            let y = -9.0 + 18.0 * j as f64 / n as f64;
            let traj = Trajectory::new(3, vec![-9.0, y, 0.0], vec![0.0], Repeat::Hold, "speck").unwrap();
            let obstacles = Obstacles { bodies: vec![MovingBody::new("speck".into(), speck.clone(), space.clone(), traj).unwrap()] };
            let mut s = obstacles.scratch(&rm.checker);
            let (hit, _) = obstacles.traffic_sampled(&rm.checker, &direct, TRAFFIC_SAMPLES, &mut s);
            let blocked = obstacles.first_invalid_segment(&rm.checker, &direct, 0.0, Timing::uniform(1.0), true, &mut s).is_some();
            (hit == 0 && blocked).then_some(obstacles)
        });
        let obstacles = found.expect("a parked speck that the estimate misses");
        let (plan, _) = q.plan(&rm, &obstacles, Planner::T1, &PlanParams::default()).unwrap();
        assert_ne!(plan.strategy, Strategy::Failed, "{}", plan.reason);
        assert_valid(&rm, &q, &obstacles, &plan, Timing::uniform(1.0));
    }

    /// A plan cancelled at any poll is the "interrupted" error, never a partial plan.
    #[test]
    fn cancelled_plans_return_interrupted() {
        let rm = roadmap(planar_box(0.5, 0.25), 700, 4);
        let q = Query::prepare(&rm, &[-8.0, -8.0, 0.0], &[8.0, 8.0, 0.0], &DiverseParams::new(6)).unwrap();
        let mut rng = Rng::new(3, 3);
        let obstacles = Obstacles { bodies: (0..6).map(|i| random_body(&rm, &mut rng, format!("b{i}"))).collect() };
        for planner in Planner::ALL {
            let params = PlanParams { cancel: Cancel::trip_after(0), ..Default::default() };
            let e = q.plan(&rm, &obstacles, planner, &params).unwrap_err();
            assert!(e.is_interrupted(), "{planner:?}: {e}");
        }
        let mut p = DiverseParams::new(6);
        p.cancel = Cancel::trip_after(0);
        assert!(Query::prepare(&rm, &[-8.0, -8.0, 0.0], &[8.0, 8.0, 0.0], &p).err().unwrap().is_interrupted());
    }
}
