//! Safe intervals (Phillips and Likhachev, SIPP): the times at which the robot may stand at a
//! configuration while the bodies move, for the waiting planners.
//!
//! Same semantics as edge validation. In `Resolution` mode each body is checked at its own
//! resolution samples along its trajectory; a colliding sample makes the time from the sample
//! before it to the sample after it unsafe (nothing is checked between samples, so the robot is
//! not allowed to stand there at any time the nearest sample says it would be hit). In
//! `Certified` mode every instant is proven free or unsafe. A body's unsafe times are found once
//! over one traversal of its trajectory (local time), then repeated over world time by its
//! repeat mode (hold, back and forth, loop), up to a horizon: later times are unsafe.

use super::body::{robot_vs_body, DynScratch, LinkSet, MovingBody, Obstacles, ALL_LINKS};
use super::trajectory::{Repeat, Trajectory};
use crate::collision::{merge_spans, Bisection, Checker, Clearance, Step};
use crate::robot::RobotModel;
use crate::space::ConfigSpace;
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use std::any::Any;
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// What is known of one standing configuration: each body's unsafe local times, trajectory
/// segment by segment, found once and mapped to any time window after. Unsafe times are
/// resolved to `grain` seconds (see `Bisection::sweep`): finer than that a wait is not decided.
#[derive(Default)]
pub struct Standing {
    spans: HashMap<(u32, u32), Vec<(f64, f64)>>,
    pub grain: f64,
    /// What other problems found (None: this problem's own knowledge only).
    memo: Option<Arc<StandingMemo>>,
}

impl Standing {
    pub fn with_grain(grain: f64) -> Self {
        Standing { spans: HashMap::new(), grain, memo: None }
    }

    /// Also reusing, and adding to, what `memo` holds.
    pub fn with_memo(mut self, memo: Option<Arc<StandingMemo>>) -> Self {
        self.memo = memo;
        self
    }
}

/// Unsafe fractions of bodies' trajectory segments for standing configurations, kept across
/// problems on one roadmap. The closed loop re-recovers every few control periods against
/// fresh predictions, but a re-timed prediction is made of the given trajectory's waypoints,
/// so most of its segments are segments seen before, at other times; their unsafe fractions
/// (`Obstacles::segment_unsafe`) depend only on what the key holds: the standing configuration,
/// the body's model and space, the segment's two waypoints (all bitwise) and the sweep's
/// resolution (`Bisection::sweep_key`). A hit is the very value the sweep would compute, so
/// plans do not depend on the memo, only their time does. Bounded: emptied when it holds more
/// than `MEMO_MAX_FLOATS` numbers.
pub struct StandingMemo {
    /// The robot checker's owner (the roadmap): the memo answers for its robot only, and keeps
    /// it alive so that its address identifies it.
    owner: Arc<dyn Any + Send + Sync>,
    inner: Mutex<MemoInner>,
}

#[derive(Default)]
struct MemoInner {
    /// The body models and spaces seen (an index stands for them in keys); the Arcs keep each
    /// model alive so that its address identifies it.
    bodies: Vec<(Arc<RobotModel>, ConfigSpace)>,
    spans: HashMap<Box<[u64]>, Vec<(f64, f64)>>,
    floats: usize,
}

/// A memo holds at most this many numbers (keys and spans; about 200 MB).
const MEMO_MAX_FLOATS: usize = 25_000_000;

impl StandingMemo {
    /// A memo for the robot checker of `owner` (the roadmap whose problems use it).
    pub fn new(owner: Arc<dyn Any + Send + Sync>) -> Self {
        StandingMemo { owner, inner: Mutex::new(MemoInner::default()) }
    }

    /// Does this memo answer for problems on `owner`?
    pub fn is_for<T>(&self, owner: &T) -> bool {
        std::ptr::eq(Arc::as_ptr(&self.owner) as *const (), owner as *const T as *const ())
    }

    /// Entries held (for tests and reports).
    pub fn len(&self) -> usize {
        self.inner.lock().map_or(0, |m| m.spans.len())
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn key(&self, inner: &mut MemoInner, body: &MovingBody, head: [u64; 3], parts: [&[f64]; 3]) -> Box<[u64]> {
        let index = match inner.bodies.iter().position(|(m, sp)| Arc::ptr_eq(m, &body.model) && *sp == body.space) {
            Some(i) => i,
            None => {
                inner.bodies.push((body.model.clone(), body.space.clone()));
                inner.bodies.len() - 1
            }
        };
        std::iter::once(index as u64).chain(head).chain(parts.iter().flat_map(|p| p.iter().map(|x| x.to_bits()))).collect()
    }

    fn get_or(&self, body: &MovingBody, head: [u64; 3], parts: [&[f64]; 3], compute: impl FnOnce() -> Vec<(f64, f64)>) -> Vec<(f64, f64)> {
        let key = {
            let Ok(mut inner) = self.inner.lock() else { return compute() };
            let key = self.key(&mut inner, body, head, parts);
            if let Some(spans) = inner.spans.get(&key) {
                return spans.clone();
            }
            key
        };
        // Computed without the lock: another problem may use the memo meanwhile.
        let spans = compute();
        if let Ok(mut inner) = self.inner.lock() {
            let size = key.len() + 2 * spans.len() + 8;
            if inner.floats + size > MEMO_MAX_FLOATS {
                inner.spans.clear();
                inner.floats = 0;
            }
            inner.floats += size;
            inner.spans.insert(key, spans.clone());
        }
        spans
    }
}

impl std::fmt::Debug for StandingMemo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "StandingMemo({} entries)", self.len())
    }
}

impl Obstacles {
    /// Times in [from, to] at which the robot standing at q meets some body (sorted, merged).
    pub fn unsafe_times(&self, checker: &Checker, q: &[f64], from: f64, to: f64, s: &mut DynScratch) -> Vec<(f64, f64)> {
        self.unsafe_times_known(checker, q, from, to, &mut Standing::default(), s)
    }

    /// `unsafe_times`, reusing (and adding to) what `known` holds for this configuration.
    pub fn unsafe_times_known(&self, checker: &Checker, q: &[f64], from: f64, to: f64, known: &mut Standing, s: &mut DynScratch) -> Vec<(f64, f64)> {
        s.place_robot(checker, q);
        let Some(rbox) = s.robot_boxes.iter().flatten().copied().reduce(|a, b| a.merged(&b)) else { return Vec::new() };
        let mut spans = Vec::new();
        for b in 0..self.bodies.len() {
            if !self.bodies[b].may_reach(from, to, &rbox) {
                continue;
            }
            let local = self.body_unsafe_local(checker, b, q, &rbox, from, to, known, s);
            // Past the time it is known to, a body is ignored (a span that starts before then
            // keeps it up to then).
            let until = self.bodies[b].until;
            spans.extend(to_world(&self.bodies[b].traj, &local, to.min(until)).into_iter().filter(|&(a, _)| a <= until).map(|(a, e)| (a, e.min(until))));
        }
        merge_spans(spans.into_iter().map(|(a, b)| (a.max(from), b.min(to))).filter(|(a, b)| a <= b).collect())
    }

    /// The maximal closed intervals of [from, to] at which the robot may stand at q (times
    /// outside the window count as unsafe).
    pub fn safe_intervals(&self, checker: &Checker, q: &[f64], from: f64, to: f64, s: &mut DynScratch) -> Vec<(f64, f64)> {
        self.safe_intervals_known(checker, q, from, to, &mut Standing::default(), s)
    }

    /// `safe_intervals`, reusing (and adding to) what `known` holds for this configuration.
    pub fn safe_intervals_known(&self, checker: &Checker, q: &[f64], from: f64, to: f64, known: &mut Standing, s: &mut DynScratch) -> Vec<(f64, f64)> {
        complement(&self.unsafe_times_known(checker, q, from, to, known, s), from, to)
    }

    /// Local trajectory times at which body b hits the robot placed in `s` (inside `rbox`),
    /// over the trajectory segments the body visits during [from, to].
    #[allow(clippy::too_many_arguments)]
    fn body_unsafe_local(
        &self,
        checker: &Checker,
        b: usize,
        q: &[f64],
        rbox: &Aabb,
        from: f64,
        to: f64,
        known: &mut Standing,
        s: &mut DynScratch,
    ) -> Vec<(f64, f64)> {
        let body = &self.bodies[b];
        let tr = &body.traj;
        let hits = |s: &mut DynScratch| {
            s.checks += 1;
            robot_vs_body(checker, body, b, s, None, false, ALL_LINKS).0 == Clearance::Colliding
        };
        if tr.num_waypoints() == 1 {
            body.model.link_poses(tr.waypoint(0), &mut s.body_poses[b]);
            return if hits(s) { vec![(f64::NEG_INFINITY, f64::INFINITY)] } else { Vec::new() };
        }
        let mut out = Vec::new();
        let visited = tr.segment_ranges(from, to);
        for k in 0..tr.num_waypoints() - 1 {
            if !visited.iter().flatten().any(|&(lo, hi)| lo <= k && k <= hi) || !body.seg_boxes[k].intersects(rbox) {
                continue;
            }
            // The union of the links' boxes is loose for an articulated robot (two arms span
            // the table): only the links whose boxes the segment's box meets can be hit.
            let links = links_meeting(&s.robot_boxes, &body.seg_boxes[k]);
            if links == 0 {
                continue;
            }
            let spans = match known.spans.get(&(b as u32, k as u32)) {
                Some(spans) => spans.clone(),
                None => {
                    let spans = match known.memo.clone() {
                        Some(memo) => {
                            let (wa, wb) = (tr.waypoint(k), tr.waypoint(k + 1));
                            let head = Bisection::new(body.space.steps(wa, wb), checker.mode).sweep_key(known.grain / segment_duration(tr, k));
                            memo.get_or(body, head, [q, wa, wb], || self.segment_unsafe(checker, b, k, links, known.grain, s))
                        }
                        None => self.segment_unsafe(checker, b, k, links, known.grain, s),
                    };
                    known.spans.insert((b as u32, k as u32), spans.clone());
                    spans
                }
            };
            let (ta, tb) = (tr.times[k], tr.times[k + 1]);
            out.extend(spans.into_iter().map(|(x, y)| (ta + x.max(0.0) * (tb - ta), ta + y.min(1.0) * (tb - ta))));
        }
        merge_spans(out)
    }

    /// Fractions of trajectory segment k of body b during which it hits the robot placed in
    /// `s` (whose links outside `links` it cannot reach).
    #[allow(clippy::too_many_arguments)]
    fn segment_unsafe(&self, checker: &Checker, b: usize, k: usize, links: LinkSet, grain: f64, s: &mut DynScratch) -> Vec<(f64, f64)> {
        let body = &self.bodies[b];
        let tr = &body.traj;
        let hits = |s: &mut DynScratch| {
            s.checks += 1;
            robot_vs_body(checker, body, b, s, None, false, links).0 == Clearance::Colliding
        };
        let (wa, wb) = (tr.waypoint(k), tr.waypoint(k + 1));
        let dq: Vec<f64> = (0..wa.len()).map(|i| body.space.diff(i, wa[i], wb[i])).collect();
        let full: Vec<f64> = (0..body.model.links.len()).map(|l| body.model.link_displacement(l, &dq)).collect();
        let bis = Bisection::new(body.space.steps(wa, wb), checker.mode);
        let n = body.space.steps(wa, wb).max(1) as f64;
        let place = |f: f64, s: &mut DynScratch| {
            body.space.interpolate(wa, wb, f, &mut s.body_q[b]);
            body.model.link_poses(&s.body_q[b], &mut s.body_poses[b]);
        };
        let mut spans = Vec::new();
        for (f, span) in [(0.0, (0.0, 1.0 / n)), (1.0, (1.0 - 1.0 / n, 1.0))] {
            place(f, s);
            if hits(s) {
                spans.push(span);
            }
        }
        spans.extend(bis.sweep(grain / segment_duration(tr, k), |mid, half| {
            place(mid, s);
            s.checks += 1;
            s.body_margins.clear();
            s.body_margins.extend(full.iter().map(|m| m * half));
            match robot_vs_body(checker, body, b, s, None, true, links).0 {
                Clearance::Clear => Step::Proven,
                Clearance::Colliding => Step::Collides,
                Clearance::Near => Step::Split(()),
            }
        }));
        merge_spans(spans)
    }
}

/// The robot links (of boxes `robot`) whose boxes meet `other`; every link when there are more
/// than a set holds.
fn links_meeting(robot: &[Option<Aabb>], other: &Aabb) -> LinkSet {
    if robot.len() > 64 {
        return if robot.iter().flatten().any(|l| l.intersects(other)) { ALL_LINKS } else { 0 };
    }
    robot.iter().enumerate().filter(|(_, l)| l.is_some_and(|l| l.intersects(other))).fold(0, |m, (i, _)| m | 1 << i)
}

/// The duration of trajectory segment k (never 0: the sweep's grain is divided by it).
fn segment_duration(tr: &Trajectory, k: usize) -> f64 {
    (tr.times[k + 1] - tr.times[k]).max(1e-300)
}

/// World times in [0, horizon] at which a trajectory is at one of the local times `local`.
fn to_world(tr: &Trajectory, local: &[(f64, f64)], horizon: f64) -> Vec<(f64, f64)> {
    let (t0, t1) = (tr.times[0], *tr.times.last().unwrap());
    let span = t1 - t0;
    let mut out = Vec::new();
    for &(x, y) in local {
        if x <= t0 {
            out.push((f64::NEG_INFINITY, t0)); // before it starts, the body waits at t0
        }
        if span <= 0.0 {
            out.push((x, y));
            continue;
        }
        match tr.repeat {
            Repeat::Hold => out.push((x, if y >= t1 { f64::INFINITY } else { y })),
            Repeat::Loop => {
                let mut c = t0;
                while c <= horizon {
                    out.push((c + (x - t0), c + (y - t0)));
                    c += span;
                }
            }
            Repeat::PingPong => {
                let mut c = t0;
                while c <= horizon {
                    out.push((c + (x - t0), c + (y - t0)));
                    out.push((c + 2.0 * span - (y - t0), c + 2.0 * span - (x - t0)));
                    c += 2.0 * span;
                }
            }
        }
    }
    out
}

/// The closed intervals of [from, to] outside `unsafe_` (sorted, merged).
fn complement(unsafe_: &[(f64, f64)], from: f64, to: f64) -> Vec<(f64, f64)> {
    let horizon = to;
    let mut out = Vec::new();
    let mut t = from;
    for &(a, b) in unsafe_ {
        if a > t {
            out.push((t, a));
        }
        t = t.max(b);
    }
    if t < horizon {
        out.push((t, horizon));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::body::tests::zigzag;
    use super::*;
    use crate::collision::tests::room_checker;
    use crate::collision::ValidationMode;
    use crate::rng::Rng;

    /// Safe intervals agree with checking the robot against every body at every body sample
    /// time: no sample time inside a safe interval collides, and every colliding sample time
    /// lies in an unsafe span (resolution); certified intervals are never hit even between
    /// samples (a much finer walk).
    #[test]
    fn safe_intervals_match_brute_force() {
        for mode in [ValidationMode::Resolution, ValidationMode::Certified] {
            let c = room_checker().with_mode(mode);
            let obstacles = Obstacles { bodies: vec![zigzag(Repeat::PingPong), zigzag(Repeat::Loop), zigzag(Repeat::Hold)] };
            let mut s = obstacles.scratch(&c);
            let mut rng = Rng::new(51, 0);
            let horizon = 40.0;
            let mut seen = [0usize; 2];
            for _ in 0..30 {
                let q = [rng.range(-9.0, -1.0), rng.range(-7.0, 7.0), rng.range(-3.0, 3.0)];
                if !c.is_valid(&q, &mut s.robot) {
                    continue;
                }
                let safe = obstacles.safe_intervals(&c, &q, 0.0, horizon, &mut s);
                let unsafe_ = obstacles.unsafe_times(&c, &q, 0.0, horizon, &mut s);
                let steps = if mode == ValidationMode::Certified { 40_000 } else { 4000 };
                for k in 0..=steps {
                    let t = horizon * k as f64 / steps as f64;
                    let hit = (0..3).any(|b| obstacles.hits(&c, &q, t, b, &mut s));
                    let in_safe = safe.iter().any(|&(a, b)| a <= t && t <= b);
                    let in_unsafe = unsafe_.iter().any(|&(a, b)| a <= t && t <= b);
                    assert!(in_safe || in_unsafe, "t = {t} in neither");
                    if hit {
                        assert!(
                            !in_safe || unsafe_.iter().any(|&(a, b)| (a - t).abs() < 1e-9 || (b - t).abs() < 1e-9),
                            "{mode:?}: hit at t = {t} inside a safe interval {safe:?}"
                        );
                    }
                    seen[hit as usize] += 1;
                }
            }
            assert!(seen[0] > 1000 && seen[1] > 1000, "{seen:?}");
        }
    }

    /// A memo shared across problems gives exactly what the sweep computes: the safe intervals
    /// of re-timed bodies (the same waypoints at other times, as the closed loop's predictions
    /// are) are the same with it and without, in both modes, and the re-timed problem finds most
    /// of its segments in the memo (far fewer collision checks). A memo answers for its owner
    /// only.
    #[test]
    fn memo_gives_what_the_sweep_computes_and_saves_its_checks() {
        for mode in [ValidationMode::Resolution, ValidationMode::Certified] {
            let owner = Arc::new(room_checker().with_mode(mode));
            let c = &*owner;
            let memo = Arc::new(StandingMemo::new(owner.clone()));
            assert!(memo.is_for(c) && !memo.is_for(&room_checker()));
            let base: Vec<MovingBody> = vec![zigzag(Repeat::PingPong), zigzag(Repeat::Loop)];
            let retimed = |shift: f64, stretch: f64| Obstacles {
                bodies: base
                    .iter()
                    .map(|b| {
                        let times = b.traj.times.iter().map(|t| shift + stretch * t).collect();
                        let tr = Trajectory::new(b.traj.dof, b.traj.configs.clone(), times, b.traj.repeat, "b").unwrap();
                        MovingBody::new(b.name.clone(), b.model.clone(), b.space.clone(), tr).unwrap()
                    })
                    .collect(),
            };
            let problems = [retimed(0.0, 1.0), retimed(1.7, 1.0), retimed(-0.3, 1.0)];
            let mut s = problems[0].scratch(c);
            let mut rng = Rng::new(52, 0);
            let (mut with, mut without) = (0u64, 0u64);
            for _ in 0..20 {
                let q = [rng.range(-9.0, -1.0), rng.range(-7.0, 7.0), rng.range(-3.0, 3.0)];
                if !c.is_valid(&q, &mut s.robot) {
                    continue;
                }
                for (i, obs) in problems.iter().enumerate() {
                    let c0 = s.checks;
                    let plain = obs.safe_intervals_known(c, &q, 0.0, 40.0, &mut Standing::with_grain(0.05), &mut s);
                    let c1 = s.checks;
                    let memoed = obs.safe_intervals_known(c, &q, 0.0, 40.0, &mut Standing::with_grain(0.05).with_memo(Some(memo.clone())), &mut s);
                    assert_eq!(plain, memoed, "{mode:?}");
                    if i > 0 {
                        without += c1 - c0;
                        with += s.checks - c1;
                    }
                }
            }
            assert!(!memo.is_empty() && without > 100 && with * 5 < without, "{mode:?}: {with} checks with the memo, {without} without");
        }
    }

    #[test]
    fn world_times_follow_the_repeat_mode() {
        let t = |repeat| Trajectory::new(1, vec![0.0, 1.0], vec![1.0, 3.0], repeat, "b").unwrap();
        // Unsafe near local time 2.5 (on the way out) over a horizon of 12.
        let spans = to_world(&t(Repeat::PingPong), &[(2.4, 2.6)], 12.0);
        let expect = [(2.4, 2.6), (3.4, 3.6), (6.4, 6.6), (7.4, 7.6), (10.4, 10.6), (11.4, 11.6)];
        let got = merge_spans(spans);
        assert_eq!(got.len(), expect.len());
        for (g, e) in got.iter().zip(expect) {
            assert!((g.0 - e.0).abs() < 1e-12 && (g.1 - e.1).abs() < 1e-12, "{got:?}");
        }
        let lp: Vec<_> = merge_spans(to_world(&t(Repeat::Loop), &[(2.4, 2.6)], 7.0)).into_iter().filter(|s| s.0 <= 7.0).collect();
        assert_eq!(lp.len(), 3, "{lp:?}");
        assert!((lp[1].0 - 4.4).abs() < 1e-12);
        assert_eq!(merge_spans(to_world(&t(Repeat::Hold), &[(2.9, 3.0)], 7.0)), vec![(2.9, f64::INFINITY)]);
        assert_eq!(merge_spans(to_world(&t(Repeat::Hold), &[(1.0, 1.2)], 7.0)), vec![(f64::NEG_INFINITY, 1.2)]);
        assert_eq!(complement(&[(1.0, 2.0), (3.0, 9.0)], 0.0, 5.0), vec![(0.0, 1.0), (2.0, 3.0)]);
        assert_eq!(complement(&[(1.0, 2.0)], 1.5, 5.0), vec![(2.0, 5.0)]);
    }
}
