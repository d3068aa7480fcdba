//! The planner's view of one query among moving obstacles: validation, timing, the planning
//! horizon and its limits, and the fallback.

use super::{Failure, Plan, PlanParams, Strategy, Tried};
use crate::error::{short_number, CoreError, Result};
use crate::graph::search::{Overlay, QueryGraph, SearchWs};
use crate::roadmap::Roadmap;
use crate::spacetime::{DynScratch, Obstacles};
use crate::timing::Profile;
use std::cell::{Cell, RefCell};
use std::collections::HashMap;

/// Departure steps a plan's horizon may hold (see `Problem::check_time_scales`).
pub const MAX_TIME_STEPS: f64 = 1e8;
/// Cycles of one body a plan's horizon may hold.
pub const MAX_BODY_CYCLES: f64 = 1e6;

/// (from node, to node, departure time's bits, start tested) -> (free, checks it cost).
type Verdicts = HashMap<(u32, u32, u64, bool), (bool, u64)>;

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
    /// Space-time verdicts of the motions validated so far, with the checks each cost, keyed
    /// by (from node, to node, bits of the departure time, start tested): see
    /// `edge_free_from`. At most one entry per validation the plan's budgets allow.
    verdicts: RefCell<Verdicts>,
}

impl<'a> Problem<'a> {
    pub fn new(rm: &'a Roadmap, ov: &'a Overlay, obstacles: &'a Obstacles, params: &'a PlanParams, to_goal: Option<&'a [f64]>) -> Self {
        Problem { rm, ov, obstacles, params, to_goal, expanded: Cell::new(0), horizon_memo: Cell::new(None), verdicts: RefCell::new(HashMap::new()) }
    }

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
        self.first_invalid_edge(nodes, t0, true, s)
    }

    /// `valid` for a node sequence whose first node the robot has been found safe at, at `t0`:
    /// the search's own root (the start, or the end of a segment already validated) or the end
    /// of the edge that reached it, validated at that arrival time (these searches never
    /// wait). Testing it again would repeat a check whose answer is known.
    pub(crate) fn valid_from_reached(&self, nodes: &[u32], t0: f64, s: &mut DynScratch) -> bool {
        self.first_invalid_edge(nodes, t0, false, s).is_none()
    }

    /// The first edge of `nodes` on which the robot, leaving at t0 and moving without waiting
    /// by the plan's timing, meets a body; the first node at t0 tested only with
    /// `include_start`.
    fn first_invalid_edge(&self, nodes: &[u32], t0: f64, include_start: bool, s: &mut DynScratch) -> Option<usize> {
        let g = self.graph();
        let timing = self.params.timing();
        let mut t = t0;
        for (k, w) in nodes.windows(2).enumerate() {
            let motion = timing.profile(&self.rm.checker.space, g.config(w[0]), g.config(w[1]));
            if !self.edge_free_from(w[0], w[1], t, motion, include_start && k == 0, s) {
                return Some(k);
            }
            t += motion.dur();
        }
        None
    }

    /// Is the motion u -> v, leaving at time t and timed by `motion`, free of every body (u at
    /// t tested only with `include_start`)? Each (motion, departure) is validated once per
    /// plan: the failing deflections of one plan search the same regions from the same start,
    /// reaching the same nodes at the same times, and a segment's search re-validates the
    /// edges the whole path's validation passed. The answer is a function of the key alone;
    /// and a verdict found in the memo is charged the checks it cost (`s.checks`, `s.edges`),
    /// because the planners' budgets are counted in checks (T2's improvement budget is a
    /// share of the checks its first pass made): the memo saves time, never changes a plan.
    fn edge_free_from(&self, u: u32, v: u32, t: f64, motion: Profile, include_start: bool, s: &mut DynScratch) -> bool {
        let key = (u, v, t.to_bits(), include_start);
        if let Some(&(free, checks)) = self.verdicts.borrow().get(&key) {
            s.checks += checks;
            s.edges += 1;
            return free;
        }
        let g = self.graph();
        let before = s.checks;
        let free = self.obstacles.edge_valid(&self.rm.checker, g.config(u), g.config(v), t, motion, include_start, s);
        self.verdicts.borrow_mut().insert(key, (free, s.checks - before));
        free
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
        // Safe intervals run from the start time to the horizon: their steps count from t0.
        let t0 = self.t0();
        let span = horizon - t0;
        let fine = |h: f64| h.is_finite() && step.is_finite() && step > 0.0 && h / step <= MAX_TIME_STEPS;
        // A start time so large that a departure step is lost in its rounding (1e300 s).
        let rounding = step.is_finite() && step > 0.0 && t0.is_finite() && t0.abs() * f64::EPSILON > 1e-3 * step;
        let robot_field = if rounding {
            "start_time"
        } else if self.params.horizon.is_some() {
            "horizon"
        } else if self.params.wait_step.is_some() {
            "wait_step"
        } else if ramps > 0.0 && fine(base - t0) {
            "acceleration"
        } else {
            "speed"
        };
        let slowest = self.params.acceleration.as_deref().map_or(f64::NAN, |a| a.iter().copied().fold(f64::INFINITY, f64::min));
        let robot_value = short_number(match robot_field {
            "start_time" => t0,
            "horizon" => horizon,
            "wait_step" => step,
            "acceleration" => slowest,
            _ => self.params.speed,
        });
        if rounding {
            return Err(CoreError::config(
                robot_field,
                robot_value,
                format!("a start time of {t0:.3e} s cannot tell departures {step:.3e} s apart (64-bit times keep about 16 digits): count times from a nearer origin"),
            ));
        }
        if !(span.is_finite() && step.is_finite() && step > 0.0) {
            return Err(CoreError::config(
                robot_field,
                robot_value,
                format!("gives a planning horizon of {span:.3e} s with departures {step:.3e} s apart: both must be finite"),
            ));
        }
        if span / step > MAX_TIME_STEPS {
            return Err(CoreError::config(
                robot_field,
                robot_value,
                format!("gives a planning horizon of {span:.3e} s in departure steps of {step:.3e} s: {:.3e} steps, above the limit of {MAX_TIME_STEPS:.0e} (the robot's and the bodies' time scales are too far apart: bring the speeds closer, or give horizon / wait_step)", span / step),
            ));
        }
        // The cycles of a repeating body that the plan's window [t0, horizon] holds.
        let window = span;
        for b in &self.obstacles.bodies {
            let span = b.traj.times.last().unwrap() - b.traj.times[0];
            let repeats = b.traj.repeat != crate::spacetime::trajectory::Repeat::Hold;
            if repeats && span > 0.0 && window / span > MAX_BODY_CYCLES {
                return Err(CoreError::obstacle(
                    format!("obstacles['{}'].times", b.name),
                    format!("{span:.3e} s"),
                    format!("one trajectory takes {span:.3e} s: the planning horizon of {window:.3e} s would hold {:.3e} of its cycles, above the limit of {MAX_BODY_CYCLES:.0e} (the body is far faster than the robot: bring the speeds closer)", window / span),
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
        let mut p = Plan::failed(
            Failure::StartBlocked { body: self.obstacles.bodies[b].name.clone(), t: self.t0() },
            format!("the start is hit by moving obstacle '{}' at t = {}", self.obstacles.bodies[b].name, self.t0()),
        );
        p.checks = s.checks;
        Some(p)
    }

    pub(crate) fn fallback(&self, tried: Vec<Tried>, why: &str, s: &mut DynScratch, ws: &mut SearchWs) -> Plan {
        if !self.params.fallback {
            let mut p = Plan::failed(Failure::NoPath, format!("{why} (fallback disabled)"));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::tests::random_problems;
    use crate::rng::Rng;

    /// A memoised verdict is the fresh validation's, and costs the budgets what the fresh one
    /// did (the planners' budgets are counted in checks: a free hit would change plans).
    #[test]
    fn memoised_verdicts_answer_and_charge_as_fresh_ones() {
        let mut rng = Rng::new(31, 2);
        let mut blocked = 0;
        random_problems(&mut rng, 1, 4, (3, 4), |rm, q, obstacles, rng| {
            let params = PlanParams::default();
            let p = Problem::new(rm, &q.ov, obstacles, &params, None);
            let fresh = Problem::new(rm, &q.ov, obstacles, &params, None);
            let mut s = obstacles.scratch(&rm.checker);
            for dp in &q.diverse {
                let t = rng.range(0.0, 10.0);
                for start_tested in [false, true] {
                    let check = |p: &Problem, s: &mut DynScratch| {
                        let (c0, e0) = (s.checks, s.edges);
                        let r = if start_tested { p.invalid_segment(&dp.path.nodes, t, s) } else { p.first_invalid_edge(&dp.path.nodes, t, false, s) };
                        (r, s.checks - c0, s.edges - e0)
                    };
                    let first = check(&p, &mut s);
                    let again = check(&p, &mut s);
                    let other = check(&fresh, &mut s);
                    assert_eq!(first, again, "a memoised verdict answers and costs as its validation did");
                    assert_eq!(first, other, "as a fresh problem's validation");
                    blocked += first.0.is_some() as usize;
                }
            }
        });
        assert!(blocked > 3, "the test needs blocked paths, got {blocked}");
    }
}
