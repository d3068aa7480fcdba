//! Traffic over a path, independent of when the robot passes: the T1 baseline's density.

use super::body::{robot_vs_body, DynScratch, Obstacles, ALL_LINKS};
use crate::collision::{Bisection, Checker, Clearance, MotionBound, Step};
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
        let dof = space.dof();
        let n_way = path.len() / dof;
        if n_way == 0 {
            return (0, 0);
        }
        let mut q = vec![0.0; dof];
        // The first configuration, then each edge's samples after its start.
        s.place_robot(checker, &path[..dof]);
        let mut hit = self.swept_over(checker, None, s) as usize;
        let mut total = 1;
        let all_steps: usize = (0..n_way - 1).map(|k| space.steps(&path[k * dof..(k + 1) * dof], &path[(k + 1) * dof..(k + 2) * dof])).sum();
        let stride = all_steps.div_ceil(max_samples.max(1)).max(1);
        let mut counter = 0usize;
        for k in 0..n_way - 1 {
            let (a, b) = (&path[k * dof..(k + 1) * dof], &path[(k + 1) * dof..(k + 2) * dof]);
            let n = space.steps(a, b);
            let picked: Vec<usize> = (1..=n)
                .filter(|_| {
                    counter += 1;
                    counter % stride == 0
                })
                .collect();
            total += picked.len();
            // Broad phase per edge: the trajectory segments that can reach the edge at all.
            let dq: Vec<f64> = (0..dof).map(|i| space.diff(i, a[i], b[i])).collect();
            let bound = MotionBound::new(&checker.robot, &dq);
            space.interpolate(a, b, 0.5, &mut q);
            s.place_robot(checker, &q);
            let Some(edge_box) = s.robot_boxes.iter().zip(&bound.link).filter_map(|(b, m)| b.map(|b| b.loosened(0.5 * m))).reduce(|x, y| x.merged(&y)) else {
                continue;
            };
            let near: Vec<(usize, Vec<usize>)> = (0..self.bodies.len())
                .map(|bi| (bi, (0..self.bodies[bi].seg_boxes.len()).filter(|&k| self.bodies[bi].seg_boxes[k].intersects(&edge_box)).collect::<Vec<_>>()))
                .filter(|(_, segs)| !segs.is_empty())
                .collect();
            if near.is_empty() {
                continue;
            }
            for j in picked {
                space.interpolate(a, b, j as f64 / n as f64, &mut q);
                s.place_robot(checker, &q);
                hit += self.swept_over(checker, Some(&near), s) as usize;
            }
        }
        (hit, total)
    }

    /// Does some body, at some time, hit the robot placed in `s`? `near` restricts the search to
    /// (body, trajectory segments) pairs.
    fn swept_over(&self, checker: &Checker, near: Option<&[(usize, Vec<usize>)]>, s: &mut DynScratch) -> bool {
        let Some(rbox) = s.robot_boxes.iter().flatten().copied().reduce(|a, b| a.merged(&b)) else { return false };
        match near {
            Some(list) => list.iter().any(|(bi, segs)| self.sweeps_over(checker, *bi, Some(segs), &rbox, s)),
            None => (0..self.bodies.len()).any(|bi| self.sweeps_over(checker, bi, None, &rbox, s)),
        }
    }

    /// Does body `b` hit the robot (placed in `s`, inside `rbox`) at some time of its
    /// trajectory? Each trajectory segment is bisected over the body's own resolution, the
    /// robot standing still and the body moving.
    fn sweeps_over(&self, checker: &Checker, b: usize, segs: Option<&[usize]>, rbox: &Aabb, s: &mut DynScratch) -> bool {
        let body = &self.bodies[b];
        let tr = &body.traj;
        if tr.num_waypoints() == 1 {
            if !body.seg_boxes[0].intersects(rbox) {
                return false;
            }
            s.checks += 1;
            body.model.link_poses(tr.waypoint(0), &mut s.body_poses[b]);
            return robot_vs_body(checker, body, b, s, None, false, ALL_LINKS).0 == Clearance::Colliding;
        }
        let all: Vec<usize> = (0..tr.num_waypoints() - 1).collect();
        for &k in segs.unwrap_or(&all) {
            if !body.seg_boxes[k].intersects(rbox) {
                continue;
            }
            let (wa, wb) = (tr.waypoint(k), tr.waypoint(k + 1));
            let dq: Vec<f64> = (0..wa.len()).map(|i| body.space.diff(i, wa[i], wb[i])).collect();
            let full: Vec<f64> = (0..body.model.links.len()).map(|l| body.model.link_displacement(l, &dq)).collect();
            let place = |f: f64, s: &mut DynScratch| {
                s.checks += 1;
                body.space.interpolate(wa, wb, f, &mut s.body_q[b]);
                body.model.link_poses(&s.body_q[b], &mut s.body_poses[b]);
            };
            let mut hit = false;
            for f in [0.0, 1.0] {
                place(f, s);
                hit = hit || robot_vs_body(checker, body, b, s, None, false, ALL_LINKS).0 == Clearance::Colliding;
            }
            // Bisection proves the robot clear of the whole segment, or finds a hit.
            hit = hit
                || !Bisection::new(body.space.steps(wa, wb), checker.mode).run((), |mid, half, _| {
                    place(mid, s);
                    s.body_margins.clear();
                    s.body_margins.extend(full.iter().map(|m| m * half));
                    match robot_vs_body(checker, body, b, s, None, true, ALL_LINKS).0 {
                        Clearance::Clear => Step::Proven,
                        Clearance::Colliding => Step::Collides,
                        Clearance::Near => Step::Split(()),
                    }
                });
            if hit {
                return true;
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
    use crate::collision::links_intersect;
    use crate::collision::tests::room_checker;
    use crate::geometry::Iso;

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
                links_intersect(&c.robot.links[0].pieces, &rp[0], &body.model.links[0].pieces, &bp[0])
            }) {
                brute += 1;
            }
        }
        assert_eq!(n, dense.len() / 3);
        assert_eq!(hit, brute);
        assert!(hit > 0);
    }
}
