//! Moving obstacles: bodies of any robot model following timed trajectories, their pose at any
//! time, and space-time validation of a robot moving along a path at uniform speed.
//!
//! Validation follows the paper's model: every robot configuration at the space's resolution,
//! at its arrival time, is checked against every moving body at that same time. Two things keep
//! it cheap without changing the answer: a broad phase over time windows (a body whose swept box
//! over an edge's time window misses the robot's swept box over that edge costs nothing), and
//! interval proofs as in the static case, where the margin now adds how far the body can move in
//! the interval's time (bounded by its links' top speeds).

use crate::collision::{links_clearance, links_intersect, Checker, Clearance, Scratch};
use crate::error::{CoreError, Result};
use crate::geometry::Iso;
use crate::robot::RobotModel;
use crate::space::ConfigSpace;
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use std::sync::Arc;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Repeat {
    /// Stay at the last waypoint after the last time (and at the first before the first).
    Hold,
    /// Back and forth along the waypoints (the paper's obstacles).
    PingPong,
    /// Start over at the first waypoint after the last.
    Loop,
}

impl Repeat {
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "hold" => Ok(Repeat::Hold),
            "pingpong" | "ping-pong" | "back-and-forth" => Ok(Repeat::PingPong),
            "loop" => Ok(Repeat::Loop),
            _ => Err(CoreError::obstacle("repeat", s, "unknown repeat mode (valid: hold, pingpong, loop)")),
        }
    }
}

/// Timed waypoints of a body, linear in configuration space between them.
#[derive(Clone, Debug)]
pub struct Trajectory {
    pub dof: usize,
    pub configs: Vec<f64>,
    pub times: Vec<f64>,
    pub repeat: Repeat,
}

impl Trajectory {
    pub fn new(dof: usize, configs: Vec<f64>, times: Vec<f64>, repeat: Repeat, field: &str) -> Result<Self> {
        if times.is_empty() || configs.len() != times.len() * dof {
            return Err(CoreError::obstacle(format!("{field}.waypoints"), format!("{} values for {} times", configs.len(), times.len()), format!("need one configuration of {dof} values per time")));
        }
        if let Some(i) = configs.iter().position(|x| !x.is_finite()) {
            return Err(CoreError::obstacle(format!("{field}.waypoints[{}]", i / dof), configs[i], "must be finite"));
        }
        for (i, w) in times.windows(2).enumerate() {
            if !(w[1] > w[0]) {
                return Err(CoreError::obstacle(format!("{field}.times[{}]", i + 1), w[1], format!("times must increase strictly (previous {})", w[0])));
            }
        }
        if !times.iter().all(|t| t.is_finite()) {
            return Err(CoreError::obstacle(format!("{field}.times"), "non-finite", "times must be finite"));
        }
        Ok(Trajectory { dof, configs, times, repeat })
    }

    pub fn waypoint(&self, k: usize) -> &[f64] {
        &self.configs[k * self.dof..(k + 1) * self.dof]
    }
    pub fn num_waypoints(&self) -> usize {
        self.times.len()
    }
    /// Does the body jump during (t0, t1]? Only a loop that restarts at a different waypoint
    /// does; no speed bound holds across the jump.
    pub fn jumps_within(&self, t0: f64, t1: f64) -> bool {
        if self.repeat != Repeat::Loop || self.num_waypoints() < 2 {
            return false;
        }
        let span = self.last() - self.first();
        let cycle = |t: f64| ((t - self.first()).max(0.0) / span).floor() as i64;
        cycle(t0) != cycle(t1)
    }

    fn first(&self) -> f64 {
        self.times[0]
    }
    fn last(&self) -> f64 {
        *self.times.last().unwrap()
    }

    /// Trajectory time corresponding to world time t (after repetition).
    pub fn local_time(&self, t: f64) -> f64 {
        let (t0, t1) = (self.first(), self.last());
        let span = t1 - t0;
        if t <= t0 || span <= 0.0 {
            return t0;
        }
        match self.repeat {
            Repeat::Hold => t.min(t1),
            Repeat::Loop => t0 + (t - t0).rem_euclid(span),
            Repeat::PingPong => {
                let u = (t - t0).rem_euclid(2.0 * span);
                t0 + if u <= span { u } else { 2.0 * span - u }
            }
        }
    }

    /// Configuration at world time t.
    pub fn config_at(&self, space: &ConfigSpace, t: f64, out: &mut [f64]) {
        let lt = self.local_time(t);
        let n = self.num_waypoints();
        if n == 1 {
            out.copy_from_slice(self.waypoint(0));
            return;
        }
        let k = self.times.partition_point(|&x| x <= lt).clamp(1, n - 1) - 1;
        let (ta, tb) = (self.times[k], self.times[k + 1]);
        let s = ((lt - ta) / (tb - ta)).clamp(0.0, 1.0);
        space.interpolate(self.waypoint(k), self.waypoint(k + 1), s, out);
    }

    /// Ranges of segment indices covering every local time visited during [t0, t1] (at most
    /// two; a fixed array so that the broad phase allocates nothing).
    fn segment_ranges(&self, t0: f64, t1: f64) -> [Option<(usize, usize)>; 2] {
        let n = self.num_waypoints();
        if n < 2 {
            return [None, None];
        }
        let last_seg = n - 2;
        let span = self.last() - self.first();
        let seg_of = |lt: f64| self.times.partition_point(|&x| x <= lt).clamp(1, n - 1) - 1;
        let (a, b) = (self.local_time(t0), self.local_time(t1));
        let (lo, hi) = (seg_of(a.min(b)), seg_of(a.max(b)));
        if self.repeat == Repeat::Hold || span <= 0.0 {
            return [Some((lo, hi)), None];
        }
        if t1 - t0 >= span {
            return [Some((0, last_seg)), None];
        }
        // Shorter than one traversal: at most one turn (ping-pong) or one restart (loop).
        let cycle = |t: f64| ((t - self.first()).max(0.0) / span).floor() as i64;
        let (c0, c1) = (cycle(t0), cycle(t1));
        if c0 == c1 {
            return [Some((lo, hi)), None];
        }
        match self.repeat {
            // a -> end, then start -> b.
            Repeat::Loop => [Some((seg_of(a), last_seg)), Some((0, seg_of(b)))],
            // Forward leg turning at the end (a, b both before it), or backward leg turning at
            // the start (a, b both after it).
            _ if c0 % 2 == 0 => [Some((lo, last_seg)), None],
            _ => [Some((0, hi)), None],
        }
    }
}

/// A moving body: a robot model (rigid or articulated) following a trajectory.
pub struct MovingBody {
    pub name: String,
    pub model: Arc<RobotModel>,
    pub space: ConfigSpace,
    pub traj: Trajectory,
    /// Per link: an upper bound on the speed of any of its points (scene units per second).
    pub link_speed: Vec<f64>,
    /// Per trajectory segment: a world box containing the body over the whole segment.
    seg_boxes: Vec<Aabb>,
    /// Their union: the body never leaves it.
    total_box: Aabb,
}

impl MovingBody {
    pub fn new(name: String, model: Arc<RobotModel>, space: ConfigSpace, traj: Trajectory) -> Result<Self> {
        if traj.dof != model.dof() {
            return Err(CoreError::obstacle(format!("obstacle '{name}'.waypoints"), traj.dof, format!("the body has {} DOF", model.dof())));
        }
        let nl = model.links.len();
        let mut link_speed = vec![0.0; nl];
        let mut seg_boxes = Vec::new();
        let mut poses = vec![Iso::identity(); nl];
        let mut mid = vec![0.0; traj.dof];
        for k in 0..traj.num_waypoints().saturating_sub(1) {
            let (a, b) = (traj.waypoint(k), traj.waypoint(k + 1));
            let dq: Vec<f64> = (0..traj.dof).map(|i| space.diff(i, a[i], b[i])).collect();
            let dt = traj.times[k + 1] - traj.times[k];
            space.interpolate(a, b, 0.5, &mut mid);
            model.link_poses(&mid, &mut poses);
            let mut bx: Option<Aabb> = None;
            for l in 0..nl {
                let reach = model.link_displacement(l, &dq);
                link_speed[l] = f64::max(link_speed[l], reach / dt);
                if let Some(lb) = model.links[l].aabb {
                    let wb = lb.transform_by(&poses[l]).loosened(0.5 * reach);
                    bx = Some(bx.map_or(wb, |x| x.merged(&wb)));
                }
            }
            seg_boxes.push(bx.unwrap_or_else(Aabb::new_invalid));
        }
        if traj.num_waypoints() == 1 {
            model.link_poses(traj.waypoint(0), &mut poses);
            let bx = (0..nl).filter_map(|l| model.links[l].aabb.map(|b| b.transform_by(&poses[l]))).reduce(|a, b| a.merged(&b));
            seg_boxes.push(bx.unwrap_or_else(Aabb::new_invalid));
        }
        let total_box = seg_boxes.iter().skip(1).fold(seg_boxes[0], |a, b| a.merged(b));
        Ok(MovingBody { name, model, space, traj, link_speed, seg_boxes, total_box })
    }

    pub fn poses_at(&self, t: f64, q: &mut [f64], out: &mut [Iso]) {
        self.traj.config_at(&self.space, t, q);
        self.model.link_poses(q, out);
    }

    /// A world box holding the body at every time in [t0, t1].
    pub fn swept_box(&self, t0: f64, t1: f64) -> Aabb {
        if self.traj.num_waypoints() == 1 {
            return self.seg_boxes[0];
        }
        let mut out: Option<Aabb> = None;
        for (lo, hi) in self.traj.segment_ranges(t0, t1).into_iter().flatten() {
            for b in &self.seg_boxes[lo..=hi] {
                out = Some(out.map_or(*b, |x| x.merged(b)));
            }
        }
        out.unwrap_or(self.seg_boxes[0])
    }

    /// Can the body touch `bx` at some time in [t0, t1]? The broad phase of every edge
    /// validation: tests the segment boxes one by one, without merging or allocating.
    pub fn may_reach(&self, t0: f64, t1: f64, bx: &Aabb) -> bool {
        if !self.total_box.intersects(bx) {
            return false;
        }
        if self.traj.num_waypoints() == 1 {
            return true; // parked: the total box is the body's box
        }
        let [r0, r1] = self.traj.segment_ranges(t0, t1);
        [r0, r1].into_iter().flatten().any(|(lo, hi)| self.seg_boxes[lo..=hi].iter().any(|b| b.intersects(bx)))
    }

    pub fn max_link_speed(&self) -> f64 {
        self.link_speed.iter().cloned().fold(0.0, f64::max)
    }
}

/// All moving bodies of a problem.
#[derive(Default)]
pub struct Obstacles {
    pub bodies: Vec<MovingBody>,
}

/// Outcome of a space-time validation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Validation {
    pub valid: bool,
    /// Index of the first path segment (waypoint k to k+1) found in collision.
    pub segment: Option<usize>,
    /// Time of the first colliding configuration found, and the body hit.
    pub time: Option<f64>,
    pub body: Option<usize>,
    /// Robot configurations (at resolution) that collide, when counting all of them.
    pub colliding_samples: usize,
    pub samples: usize,
}

/// Per-validation buffers for the moving bodies.
pub struct DynScratch {
    pub robot: Scratch,
    body_q: Vec<Vec<f64>>,
    body_poses: Vec<Vec<Iso>>,
    robot_q: Vec<f64>,
    /// World boxes of the robot's links at `robot.poses`.
    robot_boxes: Vec<Option<Aabb>>,
    pub checks: u64,
}

impl Obstacles {
    pub fn scratch(&self, checker: &Checker) -> DynScratch {
        DynScratch {
            robot: checker.scratch(),
            body_q: self.bodies.iter().map(|b| vec![0.0; b.model.dof()]).collect(),
            body_poses: self.bodies.iter().map(|b| vec![Iso::identity(); b.model.links.len()]).collect(),
            robot_q: vec![0.0; checker.space.dof()],
            robot_boxes: Vec::new(),
            checks: 0,
        }
    }

    /// Does the robot at configuration q collide with body `b` at time t?
    pub fn hits(&self, checker: &Checker, q: &[f64], t: f64, b: usize, s: &mut DynScratch) -> bool {
        s.checks += 1;
        let body = &self.bodies[b];
        checker.robot.link_poses(q, &mut s.robot.poses);
        link_world_boxes(&checker.robot, &s.robot.poses, &mut s.robot_boxes);
        body.poses_at(t, &mut s.body_q[b], &mut s.body_poses[b]);
        robot_vs_body(checker, body, &s.robot.poses, &s.robot_boxes, &s.body_poses[b])
    }

    /// Bodies hitting the robot at q at time t (for reports).
    pub fn hits_any(&self, checker: &Checker, q: &[f64], t: f64, s: &mut DynScratch) -> Option<usize> {
        (0..self.bodies.len()).find(|&b| self.hits(checker, q, t, b, s))
    }

    /// Validate the robot moving along `path` (flat waypoints) at `speed`, leaving the first
    /// waypoint at time `t0`. Segments are assumed statically valid. With `count_all`, every
    /// colliding sample is counted (no early exit); otherwise stops at the first collision.
    pub fn validate_path(&self, checker: &Checker, path: &[f64], t0: f64, speed: f64, count_all: bool, bodies: Option<&[usize]>, s: &mut DynScratch) -> Validation {
        let dof = checker.space.dof();
        let n = path.len() / dof;
        let all: Vec<usize> = (0..self.bodies.len()).collect();
        let bodies = bodies.unwrap_or(&all);
        let mut v = Validation { valid: true, ..Default::default() };
        let mut t = t0;
        for k in 0..n.saturating_sub(1) {
            let (a, b) = (&path[k * dof..(k + 1) * dof], &path[(k + 1) * dof..(k + 2) * dof]);
            let dur = checker.space.distance(a, b) / speed;
            let include_start = k == 0;
            let found = self.validate_edge(checker, a, b, t, dur, include_start, count_all, bodies, s, &mut v);
            if let Some((time, body)) = found {
                if v.valid {
                    v.valid = false;
                    v.segment = Some(k);
                    v.time = Some(time);
                    v.body = Some(body);
                }
                if !count_all {
                    return v;
                }
            }
            t += dur;
        }
        v
    }

    /// Is the path valid among the moving bodies? Like `validate_path` without counting, but it
    /// stops at the first collision it meets (not necessarily the earliest one) and examines all
    /// bodies of an edge together, in bisection order: the fast form the planners use. Returns
    /// the index of the first invalid segment, if any.
    pub fn first_invalid_segment(&self, checker: &Checker, path: &[f64], t0: f64, speed: f64, s: &mut DynScratch) -> Option<usize> {
        let dof = checker.space.dof();
        let n = path.len() / dof;
        let mut t = t0;
        for k in 0..n.saturating_sub(1) {
            let (a, b) = (&path[k * dof..(k + 1) * dof], &path[(k + 1) * dof..(k + 2) * dof]);
            let dur = checker.space.distance(a, b) / speed;
            if self.edge_hits_any(checker, a, b, t, dur, k == 0, s) {
                return Some(k);
            }
            t += dur;
        }
        None
    }

    #[allow(clippy::too_many_arguments)]
    fn edge_hits_any(&self, checker: &Checker, a: &[f64], b: &[f64], t: f64, dur: f64, include_start: bool, s: &mut DynScratch) -> bool {
        let space = &checker.space;
        let robot = &checker.robot;
        let n = space.steps(a, b);
        let dq: Vec<f64> = (0..a.len()).map(|i| space.diff(i, a[i], b[i])).collect();
        let full: Vec<f64> = (0..robot.links.len()).map(|l| robot.link_displacement(l, &dq)).collect();
        let mut q = std::mem::take(&mut s.robot_q);
        space.interpolate(a, b, 0.5, &mut q);
        robot.link_poses(&q, &mut s.robot.poses);
        let robot_box = (0..robot.links.len())
            .filter_map(|l| robot.links[l].aabb.map(|bx| bx.transform_by(&s.robot.poses[l]).loosened(0.5 * full[l])))
            .reduce(|x, y| x.merged(&y));
        let Some(robot_box) = robot_box else {
            s.robot_q = q;
            return false;
        };
        let cands: Vec<usize> = (0..self.bodies.len()).filter(|&bi| self.bodies[bi].may_reach(t, t + dur, &robot_box)).collect();
        if cands.is_empty() {
            s.robot_q = q;
            return false;
        }
        let at = |k: usize| t + dur * k as f64 / n as f64;
        // The ends first: cheap, and often where a crowd is met.
        let mut ends = vec![n];
        if include_start {
            ends.push(0);
        }
        for k in ends {
            space.interpolate(a, b, k as f64 / n as f64, &mut q);
            if cands.iter().any(|&bi| self.hits(checker, &q, at(k), bi, s)) {
                s.robot_q = q;
                return true;
            }
        }
        let mut queue: std::collections::VecDeque<(usize, usize, Vec<usize>)> = std::collections::VecDeque::new();
        queue.push_back((0, n, cands));
        let mut margins_r = vec![0.0; full.len()];
        let mut mb = Vec::new();
        let mut hit = false;
        'outer: while let Some((lo, hi, near)) = queue.pop_front() {
            if hi - lo < 2 {
                continue;
            }
            let mid = (lo + hi) / 2;
            let half = (mid - lo).max(hi - mid) as f64 / n as f64;
            for (m, f) in margins_r.iter_mut().zip(&full) {
                *m = f * half;
            }
            let (tm, t_lo, t_hi) = (at(mid), at(lo), at(hi));
            space.interpolate(a, b, mid as f64 / n as f64, &mut q);
            robot.link_poses(&q, &mut s.robot.poses);
            link_world_boxes(robot, &s.robot.poses, &mut s.robot_boxes);
            let mut still = Vec::new();
            for &bi in &near {
                let body = &self.bodies[bi];
                s.checks += 1;
                body.poses_at(tm, &mut s.body_q[bi], &mut s.body_poses[bi]);
                let c = if body.traj.jumps_within(t_lo, t_hi) {
                    if robot_vs_body(checker, body, &s.robot.poses, &s.robot_boxes, &s.body_poses[bi]) { Clearance::Colliding } else { Clearance::Near }
                } else {
                    mb.clear();
                    mb.extend(body.link_speed.iter().map(|sp| sp * dur * half));
                    robot_vs_body_clearance(checker, body, &s.robot.poses, &s.robot_boxes, &s.body_poses[bi], &margins_r, &mb)
                };
                match c {
                    Clearance::Colliding => {
                        hit = true;
                        break 'outer;
                    }
                    Clearance::Near => still.push(bi),
                    Clearance::Clear => {}
                }
            }
            if !still.is_empty() {
                queue.push_back((lo, mid, still.clone()));
                queue.push_back((mid, hi, still));
            }
        }
        s.robot_q = q;
        hit
    }

    /// Traffic over a path, independent of when the robot passes (T1's density): the number of
    /// the path's configurations (at resolution) that some body hits at *any* time of its
    /// trajectory, and the number of configurations. Each configuration is tested against the
    /// trajectory segments whose swept boxes reach it, by bisection over the body's own
    /// resolution with interval proofs (the robot stands still; the body moves).
    pub fn traffic(&self, checker: &Checker, path: &[f64], s: &mut DynScratch) -> (usize, usize) {
        self.traffic_sampled(checker, path, usize::MAX, s)
    }

    /// `traffic` estimated on at most `max_samples` configurations spread evenly along the path
    /// (every k-th resolution sample): the density estimate of the T1 baseline, whose exact form
    /// is prohibitive for fine resolutions.
    pub fn traffic_sampled(&self, checker: &Checker, path: &[f64], max_samples: usize, s: &mut DynScratch) -> (usize, usize) {
        let space = &checker.space;
        let robot = &checker.robot;
        let dof = space.dof();
        let n_way = path.len() / dof;
        let mut hit = 0;
        let mut total = 1;
        let mut q = vec![0.0; dof];
        if n_way == 0 {
            return (0, 0);
        }
        // The first configuration, then each edge's samples after its start.
        let first_hit = {
            robot.link_poses(&path[..dof], &mut s.robot.poses);
            self.swept_over(checker, None, s)
        };
        hit += first_hit as usize;
        let all_steps: usize = (0..n_way - 1).map(|k| space.steps(&path[k * dof..(k + 1) * dof], &path[(k + 1) * dof..(k + 2) * dof])).sum();
        let stride = all_steps.div_ceil(max_samples.max(1)).max(1);
        let mut counter = 0usize;
        for k in 0..n_way - 1 {
            let (a, b) = (&path[k * dof..(k + 1) * dof], &path[(k + 1) * dof..(k + 2) * dof]);
            let n = space.steps(a, b);
            // Broad phase per edge: the trajectory segments that can reach the edge at all.
            let dq: Vec<f64> = (0..dof).map(|i| space.diff(i, a[i], b[i])).collect();
            space.interpolate(a, b, 0.5, &mut q);
            robot.link_poses(&q, &mut s.robot.poses);
            let Some(edge_box) = (0..robot.links.len())
                .filter_map(|l| robot.links[l].aabb.map(|bx| bx.transform_by(&s.robot.poses[l]).loosened(0.5 * robot.link_displacement(l, &dq))))
                .reduce(|x, y| x.merged(&y))
            else {
                continue;
            };
            let near: Vec<(usize, Vec<usize>)> = (0..self.bodies.len())
                .map(|bi| (bi, (0..self.bodies[bi].seg_boxes.len()).filter(|&k| self.bodies[bi].seg_boxes[k].intersects(&edge_box)).collect::<Vec<_>>()))
                .filter(|(_, segs)| !segs.is_empty())
                .collect();
            let picked: Vec<usize> = (1..=n).filter(|_| {
                counter += 1;
                counter % stride == 0
            }).collect();
            total += picked.len();
            if near.is_empty() {
                continue;
            }
            for j in picked {
                space.interpolate(a, b, j as f64 / n as f64, &mut q);
                robot.link_poses(&q, &mut s.robot.poses);
                hit += self.swept_over(checker, Some(&near), s) as usize;
            }
        }
        (hit, total)
    }

    /// Does some body, at some time, hit the robot placed at s.robot.poses? `near` restricts the
    /// search to (body, trajectory segments) pairs.
    fn swept_over(&self, checker: &Checker, near: Option<&[(usize, Vec<usize>)]>, s: &mut DynScratch) -> bool {
        let robot = &checker.robot;
        let mut boxes = std::mem::take(&mut s.robot_boxes);
        link_world_boxes(robot, &s.robot.poses, &mut boxes);
        let Some(rbox) = boxes.iter().flatten().copied().reduce(|a, b| a.merged(&b)) else {
            s.robot_boxes = boxes;
            return false;
        };
        let poses = s.robot.poses.clone();
        let hit = match near {
            Some(list) => list.iter().any(|(bi, segs)| self.sweeps_over(checker, &poses, &boxes, &rbox, *bi, Some(segs), s)),
            None => (0..self.bodies.len()).any(|bi| self.sweeps_over(checker, &poses, &boxes, &rbox, bi, None, s)),
        };
        s.robot_boxes = boxes;
        hit
    }

    /// Does body `b` hit the robot (placed at `rposes`) at some time of its trajectory?
    #[allow(clippy::too_many_arguments)]
    fn sweeps_over(&self, checker: &Checker, rposes: &[Iso], rboxes: &[Option<Aabb>], rbox: &Aabb, b: usize, segs: Option<&[usize]>, s: &mut DynScratch) -> bool {
        let body = &self.bodies[b];
        let tr = &body.traj;
        let zero = vec![0.0; checker.robot.links.len()];
        // A parked body (one waypoint) has one "segment": its box.
        let all: Vec<usize> = (0..tr.num_waypoints().saturating_sub(1).max(1)).collect();
        for &k in segs.unwrap_or(&all) {
            if !body.seg_boxes[k].intersects(rbox) {
                continue;
            }
            if tr.num_waypoints() == 1 {
                s.checks += 1;
                body.model.link_poses(tr.waypoint(0), &mut s.body_poses[b]);
                return robot_vs_body(checker, body, rposes, rboxes, &s.body_poses[b]);
            }
            let (wa, wb) = (tr.waypoint(k), tr.waypoint(k + 1));
            let n = body.space.steps(wa, wb);
            let dq: Vec<f64> = (0..wa.len()).map(|i| body.space.diff(i, wa[i], wb[i])).collect();
            let full: Vec<f64> = (0..body.model.links.len()).map(|l| body.model.link_displacement(l, &dq)).collect();
            let mut stack = vec![(0usize, n)];
            let mut margins = vec![0.0; full.len()];
            let at = |j: usize, s: &mut DynScratch| {
                body.space.interpolate(wa, wb, j as f64 / n as f64, &mut s.body_q[b]);
                body.model.link_poses(&s.body_q[b], &mut s.body_poses[b]);
            };
            for j in [0, n] {
                at(j, s);
                s.checks += 1;
                if robot_vs_body(checker, body, rposes, rboxes, &s.body_poses[b]) {
                    return true;
                }
            }
            while let Some((lo, hi)) = stack.pop() {
                if hi - lo < 2 {
                    continue;
                }
                let mid = (lo + hi) / 2;
                let half = (mid - lo).max(hi - mid) as f64 / n as f64;
                for (m, f) in margins.iter_mut().zip(&full) {
                    *m = f * half;
                }
                at(mid, s);
                s.checks += 1;
                match robot_vs_body_clearance(checker, body, rposes, rboxes, &s.body_poses[b], &zero, &margins) {
                    Clearance::Clear => {}
                    Clearance::Colliding => return true,
                    Clearance::Near => {
                        stack.push((lo, mid));
                        stack.push((mid, hi));
                    }
                }
            }
        }
        false
    }

    /// One straight motion a -> b over [t, t + dur]: returns the earliest collision found (time,
    /// body). Sample k of n is at time t + dur k / n; sample 0 is checked only when asked.
    #[allow(clippy::too_many_arguments)]
    fn validate_edge(&self, checker: &Checker, a: &[f64], b: &[f64], t: f64, dur: f64, include_start: bool, count_all: bool, bodies: &[usize], s: &mut DynScratch, v: &mut Validation) -> Option<(f64, usize)> {
        let space = &checker.space;
        let robot = &checker.robot;
        let n = space.steps(a, b);
        v.samples += n + include_start as usize;
        let dq: Vec<f64> = (0..a.len()).map(|i| space.diff(i, a[i], b[i])).collect();
        let full: Vec<f64> = (0..robot.links.len()).map(|l| robot.link_displacement(l, &dq)).collect();
        // Broad phase over the edge's time window.
        let mut mid = vec![0.0; a.len()];
        space.interpolate(a, b, 0.5, &mut mid);
        robot.link_poses(&mid, &mut s.robot.poses);
        let robot_box = (0..robot.links.len())
            .filter_map(|l| robot.links[l].aabb.map(|bx| bx.transform_by(&s.robot.poses[l]).loosened(0.5 * full[l])))
            .reduce(|x, y| x.merged(&y));
        let Some(robot_box) = robot_box else { return None };
        let mut earliest: Option<(f64, usize)> = None;
        for &bi in bodies {
            let body = &self.bodies[bi];
            if !body.may_reach(t, t + dur, &robot_box) {
                continue;
            }
            let mut colliding = Vec::new();
            self.edge_vs_body(checker, a, b, t, dur, n, &full, bi, include_start, count_all, s, &mut colliding);
            if let Some(&k) = colliding.iter().min() {
                let time = t + dur * k as f64 / n as f64;
                if earliest.is_none_or(|(et, _)| time < et) {
                    earliest = Some((time, bi));
                }
                v.colliding_samples += colliding.len();
            }
        }
        earliest
    }

    /// Colliding sample indices of one edge against one body: all of them with `count_all`,
    /// else the earliest (a left-first bisection with interval proofs).
    #[allow(clippy::too_many_arguments)]
    fn edge_vs_body(&self, checker: &Checker, a: &[f64], b: &[f64], t: f64, dur: f64, n: usize, full: &[f64], bi: usize, include_start: bool, count_all: bool, s: &mut DynScratch, out: &mut Vec<usize>) {
        let space = &checker.space;
        let body = &self.bodies[bi];
        let sample_hits = |k: usize, s: &mut DynScratch| {
            let mut q = std::mem::take(&mut s.robot_q);
            space.interpolate(a, b, k as f64 / n as f64, &mut q);
            let hit = self.hits(checker, &q, t + dur * k as f64 / n as f64, bi, s);
            s.robot_q = q;
            hit
        };
        if include_start && sample_hits(0, s) {
            out.push(0);
            if !count_all {
                return;
            }
        }
        if sample_hits(n, s) {
            out.push(n);
        }
        // Depth-first, left half first: the first collision found is the earliest.
        let mut stack = vec![(0usize, n)];
        let mut margins_r = vec![0.0; full.len()];
        let mut margins_b = vec![0.0; body.model.links.len()];
        while let Some((lo, hi)) = stack.pop() {
            if hi - lo < 2 {
                continue;
            }
            let mid = (lo + hi) / 2;
            let half = (mid - lo).max(hi - mid) as f64 / n as f64;
            for (m, f) in margins_r.iter_mut().zip(full) {
                *m = f * half;
            }
            for (m, sp) in margins_b.iter_mut().zip(&body.link_speed) {
                *m = sp * dur * half;
            }
            let tm = t + dur * mid as f64 / n as f64;
            let (t_lo, t_hi) = (t + dur * lo as f64 / n as f64, t + dur * hi as f64 / n as f64);
            let provable = !body.traj.jumps_within(t_lo, t_hi);
            let mut q = std::mem::take(&mut s.robot_q);
            space.interpolate(a, b, mid as f64 / n as f64, &mut q);
            s.checks += 1;
            checker.robot.link_poses(&q, &mut s.robot.poses);
            link_world_boxes(&checker.robot, &s.robot.poses, &mut s.robot_boxes);
            body.poses_at(tm, &mut s.body_q[bi], &mut s.body_poses[bi]);
            s.robot_q = q;
            let clearance = if provable {
                robot_vs_body_clearance(checker, body, &s.robot.poses, &s.robot_boxes, &s.body_poses[bi], &margins_r, &margins_b)
            } else if robot_vs_body(checker, body, &s.robot.poses, &s.robot_boxes, &s.body_poses[bi]) {
                Clearance::Colliding
            } else {
                Clearance::Near
            };
            match clearance {
                Clearance::Clear => continue,
                Clearance::Colliding => {
                    if !count_all {
                        // Something collides at mid: the earliest collision is at or before it.
                        // Everything still stacked lies to the right of this interval.
                        out.clear();
                        out.push(mid);
                        stack.clear();
                        stack.push((lo, mid));
                        continue;
                    }
                    out.push(mid);
                }
                Clearance::Near => {}
            }
            // Push the right half first so that the left half is explored first.
            stack.push((mid, hi));
            stack.push((lo, mid));
        }
        out.sort_unstable();
        out.dedup();
        if !count_all {
            out.truncate(1);
        }
    }
}

/// World boxes of a model's links at `poses` (None for a link without geometry).
fn link_world_boxes(model: &RobotModel, poses: &[Iso], out: &mut Vec<Option<Aabb>>) {
    out.clear();
    out.extend(model.links.iter().zip(poses).map(|(l, p)| l.aabb.map(|b| b.transform_by(p))));
}

/// Does the robot (links at `rp`, their world boxes `rb`) touch the body (links at `bp`)?
fn robot_vs_body(checker: &Checker, body: &MovingBody, rp: &[Iso], rb: &[Option<Aabb>], bp: &[Iso]) -> bool {
    for (m, bl) in body.model.links.iter().enumerate() {
        let Some(bb) = bl.aabb else { continue };
        let bb = bb.transform_by(&bp[m]);
        for (l, link) in checker.robot.links.iter().enumerate() {
            let Some(rbox) = rb[l] else { continue };
            if rbox.intersects(&bb) && links_intersect(&link.pieces, &rp[l], &bl.pieces, &bp[m]) {
                return true;
            }
        }
    }
    false
}

/// Like `robot_vs_body`, with margins: robot link l grown by mr[l], body link m by mb[m].
#[allow(clippy::too_many_arguments)]
fn robot_vs_body_clearance(checker: &Checker, body: &MovingBody, rp: &[Iso], rb: &[Option<Aabb>], bp: &[Iso], mr: &[f64], mb: &[f64]) -> Clearance {
    let mut result = Clearance::Clear;
    for (m, bl) in body.model.links.iter().enumerate() {
        let Some(bb) = bl.aabb else { continue };
        let bb = bb.transform_by(&bp[m]);
        for (l, link) in checker.robot.links.iter().enumerate() {
            let Some(rbox) = rb[l] else { continue };
            let margin = mr[l] + mb[m];
            if !rbox.loosened(margin).intersects(&bb) {
                continue;
            }
            match links_clearance(&link.pieces, &rp[l], &bl.pieces, &bp[m], margin) {
                Clearance::Colliding => return Clearance::Colliding,
                Clearance::Near => result = Clearance::Near,
                Clearance::Clear => {}
            }
        }
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::tests::{planar_box_robot, room_checker};
    use crate::rng::Rng;

    fn body_space(model: &RobotModel) -> ConfigSpace {
        let c = room_checker();
        model.space(&c.world.bounds, 0.02, 0.05)
    }

    fn zigzag(repeat: Repeat) -> MovingBody {
        let model = Arc::new(planar_box_robot());
        let space = body_space(&model);
        let configs = vec![-6.0, -6.0, 0.0, -2.0, 4.0, 1.0, 5.0, -3.0, 2.5, 6.0, 6.0, -2.0];
        let traj = Trajectory::new(3, configs, vec![0.0, 3.0, 7.0, 9.0], repeat, "body").unwrap();
        MovingBody::new("z".into(), model, space, traj).unwrap()
    }

    #[test]
    fn local_time_repeats() {
        let t = zigzag(Repeat::PingPong).traj;
        assert_eq!(t.local_time(4.0), 4.0);
        assert!((t.local_time(10.0) - 8.0).abs() < 1e-12);
        assert!((t.local_time(19.0) - 1.0).abs() < 1e-12);
        let l = zigzag(Repeat::Loop).traj;
        assert!((l.local_time(10.0) - 1.0).abs() < 1e-12);
        let h = zigzag(Repeat::Hold).traj;
        assert_eq!(h.local_time(100.0), 9.0);
        assert_eq!(h.local_time(-1.0), 0.0);
    }

    #[test]
    fn bad_trajectories_are_obstacle_errors() {
        assert!(Trajectory::new(3, vec![0.0; 6], vec![1.0, 1.0], Repeat::Hold, "b").is_err());
        assert!(Trajectory::new(3, vec![0.0; 6], vec![2.0, 1.0], Repeat::Hold, "b").is_err());
        assert!(Trajectory::new(3, vec![0.0; 5], vec![0.0, 1.0], Repeat::Hold, "b").is_err());
        assert!(Trajectory::new(3, vec![f64::NAN, 0.0, 0.0], vec![0.0], Repeat::Hold, "b").is_err());
    }

    /// The swept box of any time window holds the body at every time in it.
    #[test]
    fn swept_boxes_contain_the_body() {
        for repeat in [Repeat::Hold, Repeat::PingPong, Repeat::Loop] {
            let b = zigzag(repeat);
            let mut rng = Rng::new(2, 9);
            let mut q = vec![0.0; 3];
            let mut poses = vec![Iso::identity(); 1];
            for _ in 0..500 {
                let t0 = rng.range(-2.0, 40.0);
                let t1 = t0 + rng.range(0.0, 12.0);
                let bx = b.swept_box(t0, t1);
                for k in 0..=20 {
                    let t = t0 + (t1 - t0) * k as f64 / 20.0;
                    b.poses_at(t, &mut q, &mut poses);
                    let lb = b.model.links[0].aabb.unwrap().transform_by(&poses[0]);
                    assert!(bx.loosened(1e-9).contains(&lb), "{repeat:?} t in [{t0}, {t1}] at {t}");
                    // The broad phase never misses a box the body touches in the window.
                    assert!(b.may_reach(t0, t1, &lb.loosened(1e-9)), "{repeat:?} t in [{t0}, {t1}] at {t}");
                }
            }
        }
    }

    /// Space-time validation finds the same earliest collision (and, counting, the same
    /// colliding samples) as checking every sample against every body at its time.
    #[test]
    fn validation_matches_brute_force() {
        let c = room_checker();
        let obstacles = Obstacles { bodies: vec![zigzag(Repeat::PingPong), zigzag(Repeat::Loop)] };
        let mut s = obstacles.scratch(&c);
        let mut rng = Rng::new(4, 4);
        let mut hits = 0;
        for _ in 0..60 {
            // A three-waypoint path on one side of the wall.
            let mut path = vec![0.0; 9];
            for k in 0..3 {
                path[k * 3] = rng.range(-9.0, -1.5);
                path[k * 3 + 1] = rng.range(-9.0, 9.0);
                path[k * 3 + 2] = rng.range(-3.0, 3.0);
            }
            let speed = rng.range(0.5, 3.0);
            let t0 = rng.range(0.0, 5.0);
            let fast = obstacles.validate_path(&c, &path, t0, speed, false, None, &mut s);
            let counted = obstacles.validate_path(&c, &path, t0, speed, true, None, &mut s);
            // Brute force.
            let mut t = t0;
            let mut first: Option<(usize, f64)> = None;
            let mut colliding = 0;
            let mut q = vec![0.0; 3];
            for k in 0..2 {
                let (a, b) = (&path[k * 3..k * 3 + 3], &path[k * 3 + 3..k * 3 + 6]);
                let dur = c.space.distance(a, b) / speed;
                let n = c.space.steps(a, b);
                for j in (if k == 0 { 0 } else { 1 })..=n {
                    c.space.interpolate(a, b, j as f64 / n as f64, &mut q);
                    let tj = t + dur * j as f64 / n as f64;
                    for bi in 0..2 {
                        if obstacles.hits(&c, &q, tj, bi, &mut s) {
                            colliding += 1;
                            if first.is_none() {
                                first = Some((k, tj));
                            }
                        }
                    }
                }
                t += dur;
            }
            assert_eq!(fast.valid, first.is_none());
            assert_eq!(counted.colliding_samples, colliding);
            let quick = obstacles.first_invalid_segment(&c, &path, t0, speed, &mut s);
            assert_eq!(quick, first.map(|f| f.0), "the fast check finds the same first invalid segment");
            if let Some((k, tj)) = first {
                assert_eq!(fast.segment, Some(k));
                assert!((fast.time.unwrap() - tj).abs() < 1e-9, "earliest {} vs {tj}", fast.time.unwrap());
                hits += 1;
            }
        }
        assert!(hits > 5, "the test needs collisions, got {hits}");
    }

    /// Traffic counts the configurations some body reaches at any time: compared with sampling
    /// each body's trajectory densely.
    #[test]
    fn traffic_matches_dense_sampling_of_the_trajectories() {
        let c = room_checker();
        let obstacles = Obstacles { bodies: vec![zigzag(Repeat::PingPong)] };
        let mut s = obstacles.scratch(&c);
        let path = vec![-8.0, -8.0, 0.0, -3.0, 0.0, 1.0, -2.0, 8.0, 2.0];
        let (hit, n) = obstacles.traffic(&c, &path, &mut s);
        let (dense, _) = c.space.densify(&path);
        let body = &obstacles.bodies[0];
        let (traj_dense, _) = body.space.densify(&body.traj.configs);
        let mut brute = 0;
        let mut rp = vec![Iso::identity(); 1];
        let mut bp = vec![Iso::identity(); 1];
        for q in dense.chunks(3) {
            c.robot.link_poses(q, &mut rp);
            if traj_dense.chunks(3).any(|bq| {
                body.model.link_poses(bq, &mut bp);
                let mut rb = Vec::new();
                link_world_boxes(&c.robot, &rp, &mut rb);
                robot_vs_body(&c, body, &rp, &rb, &bp)
            }) {
                brute += 1;
            }
        }
        assert_eq!(n, dense.len() / 3);
        assert_eq!(hit, brute);
        assert!(hit > 0);
    }
}

/// Random walks on a body's roadmap, traversed back and forth at uniform speed (the paper's
/// moving obstacles). Obstacle i draws from its own random stream of `seed`.
pub mod traffic {
    use super::*;
    use crate::complex::Complex;
    use crate::rng::Rng;

    const STREAM_WALK: u64 = 0x3000_0000;

    /// Vertices of a walk of `steps` edges from a random vertex of the largest component,
    /// never turning straight back when another way exists.
    pub fn random_walk(prm: &Complex, rng: &mut Rng, steps: usize) -> Option<Vec<u32>> {
        let n = prm.num_vertices();
        let mut sizes = vec![0usize; prm.num_components.max(1)];
        for &c in &prm.component {
            sizes[c as usize] += 1;
        }
        let big = (0..sizes.len()).max_by_key(|&c| (sizes[c], std::cmp::Reverse(c)))? as u32;
        if sizes[big as usize] < 2 {
            return None;
        }
        let members: Vec<u32> = (0..n as u32).filter(|&v| prm.component[v as usize] == big).collect();
        let mut walk = vec![members[rng.below(members.len())]];
        for _ in 0..steps {
            let v = *walk.last().unwrap();
            let prev = if walk.len() > 1 { walk[walk.len() - 2] } else { NO_VERTEX };
            let nb: Vec<u32> = prm.neighbours(v as usize).iter().copied().filter(|&u| u != prev).collect();
            let next = if nb.is_empty() { prev } else { nb[rng.below(nb.len())] };
            walk.push(next);
        }
        Some(walk)
    }

    const NO_VERTEX: u32 = u32::MAX;

    /// A ping-pong trajectory along a random walk at `speed` (metric units per second).
    pub fn walk_trajectory(prm: &Complex, seed: u64, index: u64, steps: usize, speed: f64) -> Option<Trajectory> {
        let mut rng = Rng::new(seed, STREAM_WALK + index);
        let walk = random_walk(prm, &mut rng, steps)?;
        let dof = prm.dof;
        let mut configs = Vec::with_capacity(walk.len() * dof);
        let mut times = Vec::with_capacity(walk.len());
        let mut t = 0.0;
        for (k, &v) in walk.iter().enumerate() {
            if k > 0 {
                let d = prm.space.distance(prm.vertex(walk[k - 1] as usize), prm.vertex(v as usize));
                if d <= 0.0 {
                    continue;
                }
                t += d / speed;
            }
            configs.extend_from_slice(prm.vertex(v as usize));
            times.push(t);
        }
        Trajectory::new(dof, configs, times, Repeat::PingPong, "walk").ok()
    }
}
