//! Space-time validation of a robot moving along a path at uniform speed among moving bodies:
//! every configuration at the space's resolution, at its arrival time, against every body at
//! that same time; a broad phase over time windows and interval proofs keep it cheap without
//! changing the answer.

use super::body::{link_world_boxes, robot_vs_body, robot_vs_body_clearance, DynScratch, Obstacles};
use crate::collision::{Checker, Clearance};
use parry3d_f64::bounding_volume::BoundingVolume;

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

impl Obstacles {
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

#[cfg(test)]
mod tests {
    use super::super::body::tests::zigzag;
    use super::super::trajectory::Repeat;
    use super::*;
    use crate::collision::tests::room_checker;
    use crate::rng::Rng;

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

}
