//! Smoothing a plan: shortcuts that keep every guarantee the plan had.
//!
//! A roadmap path zigzags between vertices. Each of its edges is first cut into
//! `SUBDIVISIONS` equal pieces (the robot's timing along it unchanged), so that shortcuts can
//! start and end inside edges and cut corners. Then, greedily from the start, each point is
//! joined by a straight motion (a chord) to the farthest later point for which
//!
//! * the chord is statically valid, certified whatever the roadmap's validation mode (a chord
//!   that cuts a corner passes as close to the obstacle as the check allows), within the
//!   roadmap's work limit;
//! * the chord stays in the path's homotopy class: it can be swept onto the part it skips
//!   through free space (visibility deformation, the test deflection applies to its
//!   replacements: `topology::homotopy`);
//! * the new timing is valid among the moving bodies: the chord at the robot's speed
//!   (certified), then either the rest of the plan that much earlier (shorter and sooner), or,
//!   when that meets a body and the robot may wait, a wait at the chord's end until the plan's
//!   own departure from there (shorter, as soon). A robot that never waits gets no wait.
//!
//! After the greedy passes come partial shortcuts, which straighten some joints only between
//! two points (the others keep their motion: a chord through all joints meets the obstacle a
//! corner sits against, one joint at a time often does not): each joint over the whole plan,
//! its halves and its quarters; then rounds of chords and partial shortcuts between points
//! drawn at random along the plan (a fixed stream), each kind opening corners for the other.
//! A partial shortcut is a polyline held to every rule a chord is held to, motion by motion.
//! Points of the cut edges that no chord uses are dropped again. Every motion is at the robot's
//! speed, so a speed chosen within the joint velocity limits stays within them. Under
//! acceleration limits every motion is rest to rest (`timing`): the edges are not cut (a point
//! inside an edge would be a stop), chords join waypoints (no random ones), and each motion keeps or shortens
//! to its fastest profile. The smoothed
//! plan keeps its nodes where its waypoints are roadmap nodes (`NO_NODE` elsewhere) and gives
//! its configurations in `Plan::configs`; its cost is its length.

use super::{Plan, Problem, Strategy};
use crate::collision::{Checker, Scratch, ValidationMode};
use crate::spacetime::DynScratch;
use std::time::Instant;

/// What smoothing did to a plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Smoothing {
    pub length_before: f64,
    pub arrival_before: f64,
    /// Chords adopted.
    pub shortcuts: usize,
    /// Static and space-time collision checks smoothing made.
    pub checks: u64,
    pub time_s: f64,
}

/// Smoothing stops trying chords once it has made this many collision checks (beyond: the
/// plan as smoothed so far).
pub const SMOOTHING_CHECKS: u64 = 200_000;
/// Pieces each edge is cut into before shortcutting.
pub const SUBDIVISIONS: usize = 4;
/// Shortcutting passes at most (each on the previous pass's result, cut again).
pub const PASSES: usize = 3;
/// The node id of a smoothed plan's waypoint that is no roadmap node.
pub const NO_NODE: u32 = u32::MAX;

/// Chords between random points tried after the greedy passes in each round, at most.
pub const RANDOM_CHORDS: usize = 20;
/// Partial shortcuts (one joint, or a random half of them, straightened between random
/// points) tried after those in each round.
pub const PARTIAL_SHORTCUTS: usize = 20;
/// Rounds of random chords and partial shortcuts.
pub const SHORTCUT_ROUNDS: usize = 3;

/// The timed points being smoothed.
#[derive(Clone)]
struct Draft {
    dof: usize,
    configs: Vec<f64>,
    /// Node id of each point (`NO_NODE` for a point inside an edge).
    nodes: Vec<u32>,
    arrive: Vec<f64>,
    depart: Vec<f64>,
    /// Points to keep at the end: nodes and chord ends.
    keep: Vec<bool>,
    /// The deformation test's memo, reused between chords.
    seen: Vec<u8>,
}

impl Draft {
    fn point(&self, k: usize) -> &[f64] {
        &self.configs[k * self.dof..(k + 1) * self.dof]
    }
    fn len(&self) -> usize {
        self.nodes.len()
    }
    fn points(&self, from: usize, to: usize) -> Vec<&[f64]> {
        (from..=to).map(|k| self.point(k)).collect()
    }

    fn empty(dof: usize) -> Draft {
        Draft { dof, configs: Vec::new(), nodes: Vec::new(), arrive: Vec::new(), depart: Vec::new(), keep: Vec::new(), seen: Vec::new() }
    }

    /// The plan's waypoints with every edge cut into `pieces` pieces, timed as the plan moves.
    fn subdivided(p: &Problem, plan: &Plan, pieces: usize) -> Draft {
        let g = p.graph();
        let mut w = Draft::empty(p.rm.checker.space.dof());
        for k in 0..plan.nodes.len() {
            w.push(g.config(plan.nodes[k]), plan.nodes[k], plan.arrive[k], plan.depart[k], true);
        }
        w.subdivided_again(&p.rm.checker.space, pieces)
    }

    fn push(&mut self, q: &[f64], node: u32, arrive: f64, depart: f64, keep: bool) {
        self.configs.extend_from_slice(q);
        self.nodes.push(node);
        self.arrive.push(arrive);
        self.depart.push(depart);
        self.keep.push(keep);
    }

    /// Points i+1 .. j-1 replaced by `inner` (flat configurations, passed at `inner_times`,
    /// none for a chord); the points from j on timed as given.
    fn splice(&mut self, i: usize, j: usize, inner: &[f64], inner_times: &[f64], arrive: Vec<f64>, depart: Vec<f64>) {
        let dof = self.dof;
        let m = inner_times.len();
        self.configs.splice((i + 1) * dof..j * dof, inner.iter().copied());
        self.nodes.splice(i + 1..j, std::iter::repeat_n(NO_NODE, m));
        self.keep.splice(i + 1..j, std::iter::repeat_n(true, m));
        self.arrive.truncate(i + 1);
        self.depart.truncate(i + 1);
        self.arrive.extend_from_slice(inner_times);
        self.depart.extend_from_slice(inner_times);
        self.arrive.extend(arrive);
        self.depart.extend(depart);
        self.keep[i] = true;
        self.keep[i + m + 1] = true;
    }

    /// Points i ..= j with the joints in `joints` (bit d for joint d) moved onto the straight
    /// line between their values at i and j, in proportion to the length along the points,
    /// the other joints as they are (a partial shortcut: it straightens some joints' motion
    /// where a chord through all of them would meet an obstacle). Flat configurations, i and
    /// j included.
    fn joints_straightened(&self, space: &crate::space::ConfigSpace, i: usize, j: usize, joints: u64) -> Vec<f64> {
        let steps: Vec<f64> = (i..j).map(|k| space.distance(self.point(k), self.point(k + 1))).collect();
        let total: f64 = steps.iter().sum();
        let mut out = Vec::with_capacity((j - i + 1) * self.dof);
        let mut line = vec![0.0; self.dof];
        let mut along = 0.0;
        for k in i..=j {
            let f = if total > 0.0 { (along / total).clamp(0.0, 1.0) } else { 0.0 };
            space.interpolate(self.point(i), self.point(j), f, &mut line);
            let start = out.len();
            out.extend_from_slice(self.point(k));
            for d in (0..self.dof.min(64)).filter(|d| joints >> d & 1 == 1) {
                out[start + d] = line[d];
            }
            if k < j {
                along += steps[k - i];
            }
        }
        out
    }

    /// The same points with every segment cut into `pieces` pieces again (the new points not
    /// kept unless a chord uses them).
    fn subdivided_again(mut self, space: &crate::space::ConfigSpace, pieces: usize) -> Draft {
        let mut w = Draft { seen: std::mem::take(&mut self.seen), ..Draft::empty(self.dof) };
        let mut q = vec![0.0; w.dof];
        for k in 0..self.len() {
            w.push(self.point(k), self.nodes[k], self.arrive[k], self.depart[k], true);
            if k + 1 < self.len() {
                let (t0, t1) = (self.depart[k], self.arrive[k + 1]);
                for j in 1..pieces {
                    let f = j as f64 / pieces as f64;
                    space.interpolate(self.point(k), self.point(k + 1), f, &mut q);
                    w.push(&q, NO_NODE, t0 + f * (t1 - t0), t0 + f * (t1 - t0), false);
                }
            }
        }
        w
    }

    /// The point at length `s` along the points (the first at 0): its index, and whether it was
    /// inserted (timed as the robot passes there; not kept unless a chord uses it) rather than
    /// found.
    fn point_at(&mut self, space: &crate::space::ConfigSpace, s: f64) -> (usize, bool) {
        let mut from = 0.0;
        for k in 0..self.len().saturating_sub(1) {
            let d = space.distance(self.point(k), self.point(k + 1));
            if s < from + d {
                let f = (s - from) / d;
                if f <= 1e-9 {
                    return (k, false);
                }
                let mut q = vec![0.0; self.dof];
                space.interpolate(self.point(k), self.point(k + 1), f, &mut q);
                let t = self.depart[k] + f * (self.arrive[k + 1] - self.depart[k]);
                self.configs.splice((k + 1) * self.dof..(k + 1) * self.dof, q);
                self.nodes.insert(k + 1, NO_NODE);
                self.arrive.insert(k + 1, t);
                self.depart.insert(k + 1, t);
                self.keep.insert(k + 1, false);
                return (k + 1, true);
            }
            from += d;
        }
        (self.len() - 1, false)
    }

    /// A copy with points at lengths `lo` <= `hi` along it (inserted where there are none), and
    /// their indices; None when fewer than one point lies between them (nothing to replace).
    fn with_points_at(&self, space: &crate::space::ConfigSpace, lo: f64, hi: f64) -> Option<(Draft, usize, usize)> {
        let mut c = self.clone();
        let (mut j, _) = c.point_at(space, hi);
        let (i, inserted) = c.point_at(space, lo);
        if inserted && i <= j {
            j += 1;
        }
        (j >= i + 2).then_some((c, i, j))
    }

    fn length(&self, space: &crate::space::ConfigSpace) -> f64 {
        (0..self.len().saturating_sub(1)).map(|k| space.distance(self.point(k), self.point(k + 1))).sum()
    }
}

impl Problem<'_> {
    /// The plan smoothed (see the module), `plan.smoothing` saying what smoothing did; a failed
    /// plan, or one of fewer than three waypoints, as it is.
    pub(crate) fn smooth_plan(&self, plan: Plan) -> Plan {
        if plan.strategy == Strategy::Failed || plan.nodes.len() < 3 || plan.arrive.len() != plan.nodes.len() {
            return plan;
        }
        let t0 = Instant::now();
        let arrival_before = *plan.arrive.last().unwrap();
        let pieces = if self.params.timing().is_rest_to_rest() { 1 } else { SUBDIVISIONS };
        let mut w = Draft::subdivided(self, &plan, pieces);
        // Chords cut corners: they pass as close to obstacles as the checks allow, where a
        // contact between two resolution samples is likeliest. They are certified (every
        // instant of the motion, statically and among the bodies) whatever the roadmap's mode.
        let rc = &self.rm.checker;
        let certified = Checker { world: rc.world.clone(), robot: rc.robot.clone(), space: rc.space.clone(), mode: ValidationMode::Certified };
        let mut st = self.rm.checker.scratch();
        let mut dy = self.obstacles.scratch(&self.rm.checker);
        let mut shortcuts = 0;
        // A pass may open chords the previous one could not take (its chords cut corners the
        // next pass's chords start from); stop when one adds none.
        for _ in 0..PASSES {
            let before = shortcuts;
            let mut i = 0;
            'pass: while i + 2 < w.len() {
                for j in (i + 2..w.len()).rev() {
                    if st.checks + dy.checks > SMOOTHING_CHECKS {
                        break 'pass;
                    }
                    if self.shortcut(&certified, &mut w, i, j, &mut st, &mut dy) {
                        shortcuts += 1;
                        break;
                    }
                }
                i += 1;
            }
            if shortcuts == before {
                break;
            }
            w = self.pruned(w, &mut st, &mut dy).subdivided_again(&self.rm.checker.space, pieces);
        }
        if pieces > 1 {
            // Each kind opens corners for the other: chords and partial shortcuts in turn.
            shortcuts += self.joints_straightened_in_halves(&certified, &mut w, &mut st, &mut dy);
            for round in 0..SHORTCUT_ROUNDS {
                shortcuts += self.random_chords(&certified, &mut w, round, &mut st, &mut dy);
                shortcuts += self.partial_shortcuts(&certified, &mut w, round, &mut st, &mut dy);
            }
        }
        let smoothing = Smoothing { length_before: plan.cost, arrival_before, shortcuts, checks: st.checks + dy.checks, time_s: t0.elapsed().as_secs_f64() };
        if shortcuts == 0 {
            return Plan { smoothing: Some(smoothing), ..plan };
        }
        let w = self.pruned(w, &mut st, &mut dy);
        let cost = w.length(&self.rm.checker.space);
        Plan { cost, smoothing: Some(smoothing), configs: Some(w.configs), nodes: w.nodes, arrive: w.arrive, depart: w.depart, ..plan }
    }

    /// Chords between two points drawn at random along the smoothed plan (uniformly by length;
    /// the stream is fixed, so a plan always smooths the same way). The greedy passes' chords
    /// start and end at points of the cut edges; chords from anywhere cut the corners they
    /// leave further (1-2 points of length on the arms' plans). Says how many were adopted.
    fn random_chords(&self, certified: &Checker, w: &mut Draft, round: usize, st: &mut Scratch, dy: &mut DynScratch) -> usize {
        let space = &self.rm.checker.space;
        let mut rng = crate::rng::Rng::new(RANDOM_CHORDS as u64 + round as u64, w.len() as u64);
        let mut adopted = 0;
        for _ in 0..RANDOM_CHORDS {
            if st.checks + dy.checks > SMOOTHING_CHECKS {
                break;
            }
            let total = w.length(space);
            let (x, y) = (rng.uniform() * total, rng.uniform() * total);
            let Some((mut c, i, j)) = w.with_points_at(space, x.min(y), x.max(y)) else { continue };
            if self.shortcut(certified, &mut c, i, j, st, dy) {
                *w = c;
                adopted += 1;
            }
        }
        adopted
    }

    /// Replace points i+1 .. j-1 by the chord i -> j when it keeps the guarantees (see the
    /// module); says whether it did.
    fn shortcut(&self, certified: &Checker, w: &mut Draft, i: usize, j: usize, st: &mut Scratch, dy: &mut DynScratch) -> bool {
        let chord = [w.point(i), w.point(j)].concat();
        self.replace(certified, w, i, j, &chord, st, dy)
    }

    /// Replace points i ..= j by the polyline `by` (flat configurations, its first and last
    /// points those of i and j) when it is shorter and keeps the guarantees (see the module):
    /// each of its motions statically valid (certified) and free of the bodies at the robot's
    /// speed, deformable onto the part it replaces, and the rest of the plan valid at its new
    /// times (or after a wait at j). Says whether it did.
    #[allow(clippy::too_many_arguments)]
    fn replace(&self, certified: &Checker, w: &mut Draft, i: usize, j: usize, by: &[f64], st: &mut Scratch, dy: &mut DynScratch) -> bool {
        let space = &self.rm.checker.space;
        let dof = w.dof;
        let pts: Vec<&[f64]> = by.chunks(dof).collect();
        let length: f64 = pts.windows(2).map(|p| space.distance(p[0], p[1])).sum();
        let skipped: f64 = (i..j).map(|k| space.distance(w.point(k), w.point(k + 1))).sum();
        if length >= skipped * (1.0 - 1e-6) {
            return false; // nothing to gain
        }
        let checker = &self.rm.checker;
        let timing = self.params.timing();
        // Cheapest first: the motions alone, statically then among the bodies; then the region
        // they sweep (many motions); then the new timing of the rest.
        if !pts.windows(2).all(|p| self.rm.params.limits.motion_allowed(space, p[0], p[1]) && certified.motion_valid(p[0], p[1], false, st)) {
            return false;
        }
        let mut times = vec![w.depart[i]];
        for p in pts.windows(2) {
            let (t, motion) = (*times.last().unwrap(), timing.profile(space, p[0], p[1]));
            if !self.obstacles.edge_valid(certified, p[0], p[1], t, motion, false, dy) {
                return false;
            }
            times.push(t + motion.dur());
        }
        let mut seen = std::mem::take(&mut w.seen);
        let same_class = self.polyline_block(&w.points(i, j), &pts, &mut seen, st).is_none();
        w.seen = seen;
        if !same_class {
            return false;
        }
        let reached = *times.last().unwrap();
        let gain = w.arrive[j] - reached;
        // The rest that much earlier; else (a robot that may wait) a wait at the end until the
        // plan's own departure from there.
        let earlier: (Vec<f64>, Vec<f64>) = (w.arrive[j..].iter().map(|t| t - gain).collect(), w.depart[j..].iter().map(|t| t - gain).collect());
        let (arrive, depart) = if self.tail_valid(w, j, &earlier.0, &earlier.1, dy) {
            earlier
        } else if self.params.wait && self.obstacles.unsafe_times(checker, pts[pts.len() - 1], reached, w.depart[j], dy).is_empty() {
            // Wait at the end for the plan's own departure from there: the rest keeps its times.
            let mut arrive = w.arrive[j..].to_vec();
            arrive[0] = reached;
            (arrive, w.depart[j..].to_vec())
        } else {
            return false;
        };
        let inner = &by[dof..by.len() - dof];
        w.splice(i, j, inner, &times[1..times.len() - 1], arrive, depart);
        true
    }

    /// Each joint straightened over the whole plan, then over each half, then each quarter
    /// (`joints_straightened`): a joint that goes up and comes back down along the plan
    /// gains most from the longest straightening that stays valid. Says how many were
    /// adopted.
    fn joints_straightened_in_halves(&self, certified: &Checker, w: &mut Draft, st: &mut Scratch, dy: &mut DynScratch) -> usize {
        let space = &self.rm.checker.space;
        let mut adopted = 0;
        for level in 0..3u32 {
            let parts = 1usize << level;
            for part in 0..parts {
                for d in 0..w.dof.min(64) {
                    if st.checks + dy.checks > SMOOTHING_CHECKS {
                        return adopted;
                    }
                    let total = w.length(space);
                    let (x, y) = (total * part as f64 / parts as f64, total * (part + 1) as f64 / parts as f64);
                    let Some((mut c, i, j)) = w.with_points_at(space, x, y) else { continue };
                    let by = c.joints_straightened(space, i, j, 1 << d);
                    if self.replace(certified, &mut c, i, j, &by, st, dy) {
                        *w = c;
                        adopted += 1;
                    }
                }
            }
        }
        adopted
    }

    /// Partial shortcuts: for points drawn at random along the plan (as `random_chords`) and a
    /// joint drawn at random, that joint straightened between them (`joints_straightened`)
    /// when it keeps the guarantees. Chords leave corners where the obstacle blocks the straight
    /// line in all joints at once; one joint at a time can still be taken straight there (an
    /// arm's shoulder turning steadily while the elbow avoids the shelf). Says how many were
    /// adopted.
    fn partial_shortcuts(&self, certified: &Checker, w: &mut Draft, round: usize, st: &mut Scratch, dy: &mut DynScratch) -> usize {
        let space = &self.rm.checker.space;
        let mut rng = crate::rng::Rng::new(1000 + PARTIAL_SHORTCUTS as u64 + round as u64, w.len() as u64);
        let mut adopted = 0;
        for _ in 0..PARTIAL_SHORTCUTS {
            if st.checks + dy.checks > SMOOTHING_CHECKS {
                break;
            }
            let total = w.length(space);
            let (x, y) = (rng.uniform() * total, rng.uniform() * total);
            // A joint, or (every other draw) a random half of them.
            let joints = if rng.below(2) == 0 {
                1u64 << rng.below(w.dof.min(64))
            } else {
                (0..w.dof.min(64)).filter(|_| rng.below(2) == 1).fold(0u64, |m, d| m | 1 << d)
            };
            if joints == 0 {
                continue;
            }
            let Some((mut c, i, j)) = w.with_points_at(space, x.min(y), x.max(y)) else { continue };
            let by = c.joints_straightened(space, i, j, joints);
            if self.replace(certified, &mut c, i, j, &by, st, dy) {
                *w = c;
                adopted += 1;
            }
        }
        adopted
    }

    /// Without the points no chord uses where the motion through them is valid as one: they lie
    /// on one straight segment, moved at one speed, but a check in resolution mode samples the
    /// one motion at other configurations than its pieces (kept then).
    fn pruned(&self, w: Draft, st: &mut Scratch, dy: &mut DynScratch) -> Draft {
        let checker = &self.rm.checker;
        let mut out = Draft { seen: w.seen.clone(), ..Draft::empty(w.dof) };
        out.push(w.point(0), w.nodes[0], w.arrive[0], w.depart[0], true);
        let n = w.len();
        let mut k = 0;
        while k + 1 < n {
            let r = (k + 1..n).find(|&r| w.keep[r] || w.depart[r] > w.arrive[r] || r == n - 1).unwrap_or(n - 1);
            let (a, b) = (w.point(k), w.point(r));
            let one = r == k + 1
                || (checker.motion_valid(a, b, false, st)
                    && self.obstacles.edge_valid(checker, a, b, w.depart[k], self.motion_over(a, b, w.arrive[r] - w.depart[k]), false, dy));
            for m in if one { r..=r } else { k + 1..=r } {
                out.push(w.point(m), w.nodes[m], w.arrive[m], w.depart[m], true);
            }
            k = r;
        }
        out
    }

    /// Is the robot on the points from `from` on with these arrival and departure times (waits
    /// included) free of every body? Its first point at its arrival is not tested (the chord
    /// reaches it).
    fn tail_valid(&self, w: &Draft, from: usize, arrive: &[f64], depart: &[f64], dy: &mut DynScratch) -> bool {
        let checker = &self.rm.checker;
        for k in 0..arrive.len() {
            let q = w.point(from + k);
            if depart[k] > arrive[k] && !self.obstacles.unsafe_times(checker, q, arrive[k], depart[k], dy).is_empty() {
                return false;
            }
            if k + 1 < arrive.len() {
                let b = w.point(from + k + 1);
                if !self.obstacles.edge_valid(checker, q, b, depart[k], self.motion_over(q, b, arrive[k + 1] - depart[k]), false, dy) {
                    return false;
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::search::QueryGraph;
    use crate::planning::query::Query;
    use crate::planning::tests::random_problems;
    use crate::planning::{PlanParams, Planner};
    use crate::rng::Rng;
    use crate::roadmap::Roadmap;
    use crate::spacetime::Obstacles;
    use crate::topology::homotopy::polyline_block;

    /// The plan's waypoints at the space's resolution with their times (waits every `dt`),
    /// each free statically and of every body at its time: by brute force, not by the
    /// validators smoothing uses.
    fn assert_free(rm: &Roadmap, q: &Query, obstacles: &Obstacles, plan: &Plan, dt: f64) {
        let space = &rm.checker.space;
        let configs = waypoints(rm, q, plan);
        let point = |k: usize| &configs[k * space.dof()..(k + 1) * space.dof()];
        let (mut st, mut dy) = (rm.checker.scratch(), obstacles.scratch(&rm.checker));
        let mut x = vec![0.0; space.dof()];
        let mut free = |x: &[f64], t: f64| rm.checker.is_valid(x, &mut st) && obstacles.hits_any(&rm.checker, x, t, &mut dy).is_none();
        for k in 0..plan.nodes.len() {
            let a = point(k);
            let (ta, td) = (plan.arrive[k], plan.depart[k]);
            let waits = ((td - ta) / dt).ceil() as usize;
            for j in 0..=waits {
                assert!(free(a, ta + (td - ta) * j as f64 / waits.max(1) as f64), "waiting at waypoint {k}");
            }
            if k + 1 < plan.nodes.len() {
                let b = point(k + 1);
                let n = space.steps(a, b).max(1);
                for j in 1..=n {
                    let f = j as f64 / n as f64;
                    space.interpolate(a, b, f, &mut x);
                    assert!(free(&x, td + f * (plan.arrive[k + 1] - td)), "on the motion from waypoint {k}");
                }
            }
        }
    }

    /// A plan's configurations (its own when smoothed, else its nodes').
    fn waypoints(rm: &Roadmap, q: &Query, plan: &Plan) -> Vec<f64> {
        let g = QueryGraph::new(&rm.complex, &q.ov);
        plan.configs.clone().unwrap_or_else(|| plan.nodes.iter().flat_map(|&v| g.config(v).to_vec()).collect())
    }

    /// Smoothed plans are never longer nor later than the plan, keep only nodes of it (their
    /// other waypoints are points of chords and partial shortcuts), move at the robot's speed,
    /// are free of the bodies (brute force) and deformable onto the plan (its homotopy class);
    /// most are shorter.
    #[test]
    fn smoothing_shortens_and_keeps_the_guarantees() {
        let mut rng = Rng::new(12, 3);
        let (mut plans, mut shorter) = (0, 0);
        random_problems(&mut rng, 2, 6, (2, 5), |rm, q, obstacles, _| {
            for wait in [false, true] {
                let p = PlanParams { wait, ..Default::default() };
                let (plain, _) = q.plan(rm, obstacles, Planner::T2, &p).unwrap();
                let (s, _) = q.plan(rm, obstacles, Planner::T2, &PlanParams { smooth: true, ..p.clone() }).unwrap();
                assert_eq!(plain.strategy, s.strategy);
                if plain.strategy == Strategy::Failed {
                    continue;
                }
                plans += 1;
                assert!(s.nodes[0] == plain.nodes[0] && s.nodes.last() == plain.nodes.last());
                assert!(s.nodes.iter().all(|v| *v == NO_NODE || plain.nodes.contains(v)));
                let sm = s.smoothing.clone().unwrap_or(Smoothing {
                    length_before: plain.cost,
                    arrival_before: *plain.arrive.last().unwrap(),
                    shortcuts: 0,
                    checks: 0,
                    time_s: 0.0,
                });
                assert_eq!(sm.length_before, plain.cost);
                assert!(s.cost <= plain.cost + 1e-9 && s.arrive.last() <= plain.arrive.last());
                if !wait {
                    assert_eq!(s.arrive, s.depart, "a robot that never waits gets no wait");
                }
                if s.cost < plain.cost - 1e-9 {
                    shorter += 1;
                    assert!(sm.shortcuts > 0);
                }
                let space = &rm.checker.space;
                let (cs, cp) = (waypoints(rm, q, &s), waypoints(rm, q, &plain));
                let dof = space.dof();
                let pts = |c: &[f64]| -> Vec<Vec<f64>> { c.chunks(dof).map(|x| x.to_vec()).collect() };
                let (ps, pp) = (pts(&cs), pts(&cp));
                for k in 0..ps.len() - 1 {
                    let len = space.distance(&ps[k], &ps[k + 1]);
                    assert!((s.arrive[k + 1] - s.depart[k] - len / p.speed).abs() < 1e-9, "moves at the robot's speed");
                }
                let measured: f64 = (0..ps.len() - 1).map(|k| space.distance(&ps[k], &ps[k + 1])).sum();
                assert!((measured - s.cost).abs() < 1e-9);
                assert_free(rm, q, obstacles, &s, rm.complex.radius / p.speed / 16.0);
                let mut seen = Vec::new();
                let (a, b): (Vec<&[f64]>, Vec<&[f64]>) = (pp.iter().map(|x| &x[..]).collect(), ps.iter().map(|x| &x[..]).collect());
                assert!(
                    polyline_block(&rm.checker, &a, &b, 0.5 * rm.complex.radius, None, &mut seen, &mut rm.checker.scratch()).is_none(),
                    "left the homotopy class"
                );
            }
        });
        assert!(plans >= 8 && shorter * 2 >= plans, "{shorter} of {plans} shorter");
    }
}
