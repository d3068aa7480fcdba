//! Traffic over a path, independent of when the robot passes: the T1 baseline's density.

use super::body::{link_world_boxes, robot_vs_body, robot_vs_body_clearance, DynScratch, Obstacles};
use crate::collision::{Checker, Clearance};
use crate::geometry::Iso;
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};

impl Obstacles {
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

}

#[cfg(test)]
mod tests {
    use super::super::body::tests::zigzag;
    use super::super::trajectory::Repeat;
    use super::*;
    use crate::collision::tests::room_checker;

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
