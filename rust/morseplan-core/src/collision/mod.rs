//! Collision checking of a robot against the static world and itself.
//!
//! Configuration validity is the usual test. Motion validity follows the paper's model: a
//! straight C-space segment is valid when every configuration on it, taken at the space's
//! resolution, is valid; the samples are visited in bisection order. To avoid checking hundreds
//! of samples in open space, each bisection interval is first tried as a whole: if at its middle
//! configuration every link is farther from every obstacle than the link can move within the
//! interval (a bound from `RobotModel::disp`), no sample in it can collide and the interval is
//! accepted. This changes the cost, never the answer: an edge is rejected exactly when one of its
//! resolution samples collides (tested against brute force in the tests).

use crate::geometry::bvh::Bvh;
use crate::geometry::{pieces_intersect, pieces_separated_by, Iso, Piece};
use crate::robot::{Link, RobotModel};
use crate::space::ConfigSpace;
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use std::collections::VecDeque;
use std::sync::Arc;

/// Static obstacles placed in the world.
pub struct World {
    pub pieces: Vec<Piece>,
    /// World pose of each piece (body pose * piece pose).
    pub poses: Vec<Iso>,
    pub aabbs: Vec<Aabb>,
    /// Index of the obstacle each piece belongs to.
    pub owner: Vec<usize>,
    pub names: Vec<String>,
    pub bvh: Bvh,
    /// The scene boundary: where the robot's base may go.
    pub bounds: Aabb,
}

impl World {
    pub fn new(bounds: Aabb, obstacles: Vec<(String, Iso, Vec<Piece>)>) -> Self {
        let mut pieces = Vec::new();
        let mut poses = Vec::new();
        let mut aabbs = Vec::new();
        let mut owner = Vec::new();
        let mut names = Vec::new();
        for (k, (name, pose, ps)) in obstacles.into_iter().enumerate() {
            names.push(name);
            for p in ps {
                let wp = pose * p.pose;
                aabbs.push(p.solid.shape().compute_aabb(&wp));
                poses.push(wp);
                owner.push(k);
                pieces.push(p);
            }
        }
        let bvh = Bvh::build(&aabbs);
        World { pieces, poses, aabbs, owner, names, bvh, bounds }
    }

    /// Smallest extent of any obstacle piece (used for default resolutions).
    pub fn smallest_piece_extent(&self) -> Option<f64> {
        self.aabbs.iter().map(|b| b.extents().min()).filter(|e| *e > 0.0).reduce(f64::min)
    }
}

/// Per-thread buffers and counters for checks.
#[derive(Clone, Default)]
pub struct Scratch {
    pub poses: Vec<Iso>,
    pub q: Vec<f64>,
    pub dq: Vec<f64>,
    pub margins: Vec<f64>,
    queue: VecDeque<(u32, u32)>,
    /// Configuration validity tests performed.
    pub checks: u64,
    /// Interval (clearance) tests performed.
    pub interval_tests: u64,
}

impl Scratch {
    pub fn for_robot(robot: &RobotModel) -> Self {
        Scratch {
            poses: vec![Iso::identity(); robot.links.len()],
            q: vec![0.0; robot.dof()],
            dq: vec![0.0; robot.dof()],
            margins: vec![0.0; robot.links.len()],
            ..Default::default()
        }
    }
    pub fn collision_checks(&self) -> u64 {
        self.checks + self.interval_tests
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Clearance {
    Colliding,
    /// Valid, but some link is within its margin of an obstacle.
    Near,
    /// Every link is farther than its margin from everything.
    Clear,
}

pub struct Checker {
    pub world: Arc<World>,
    pub robot: Arc<RobotModel>,
    pub space: ConfigSpace,
}

impl Checker {
    pub fn new(world: Arc<World>, robot: Arc<RobotModel>, space: ConfigSpace) -> Self {
        Checker { world, robot, space }
    }

    pub fn scratch(&self) -> Scratch {
        Scratch::for_robot(&self.robot)
    }

    /// Is the robot at q free of the world and of itself?
    pub fn is_valid(&self, q: &[f64], s: &mut Scratch) -> bool {
        s.checks += 1;
        self.robot.link_poses(q, &mut s.poses);
        self.posed_valid(&s.poses)
    }

    /// Validity of the robot with its links already placed at `poses`.
    pub fn posed_valid(&self, poses: &[Iso]) -> bool {
        for (l, link) in self.robot.links.iter().enumerate() {
            if link_hits_world(&self.world, link, &poses[l]) {
                return false;
            }
        }
        if !self.robot.self_pairs.is_empty() {
            let boxes = self.link_boxes(poses, None);
            for &(a, b) in &self.robot.self_pairs {
                if !boxes[a].intersects(&boxes[b]) {
                    continue;
                }
                if links_intersect(&self.robot.links[a].pieces, &poses[a], &self.robot.links[b].pieces, &poses[b]) {
                    return false;
                }
            }
        }
        true
    }

    /// World box of every link (grown by its margin when given); an empty box for links
    /// without geometry. Computed once per configuration for the self-collision pairs.
    fn link_boxes(&self, poses: &[Iso], margins: Option<&[f64]>) -> Vec<Aabb> {
        self.robot
            .links
            .iter()
            .enumerate()
            .map(|(l, link)| match link.aabb {
                Some(b) => b.transform_by(&poses[l]).loosened(margins.map_or(0.0, |m| m[l])),
                None => Aabb::new_invalid(),
            })
            .collect()
    }

    /// Classify q with a per-link margin (see `Clearance`). Uses s.poses.
    pub fn clearance(&self, q: &[f64], margins: &[f64], s: &mut Scratch) -> Clearance {
        s.interval_tests += 1;
        self.robot.link_poses(q, &mut s.poses);
        let mut result = Clearance::Clear;
        for (l, link) in self.robot.links.iter().enumerate() {
            match link_world_clearance(&self.world, link, &s.poses[l], margins[l]) {
                Clearance::Colliding => return Clearance::Colliding,
                Clearance::Near => result = Clearance::Near,
                Clearance::Clear => {}
            }
        }
        let boxes = if self.robot.self_pairs.is_empty() { Vec::new() } else { self.link_boxes(&s.poses, Some(margins)) };
        for &(a, b) in &self.robot.self_pairs {
            if !boxes[a].intersects(&boxes[b]) {
                continue;
            }
            let la = &self.robot.links[a].pieces;
            let lb = &self.robot.links[b].pieces;
            match links_clearance(la, &s.poses[a], lb, &s.poses[b], margins[a] + margins[b]) {
                Clearance::Colliding => return Clearance::Colliding,
                Clearance::Near => result = Clearance::Near,
                Clearance::Clear => {}
            }
        }
        result
    }

    /// Is the straight motion from a to b valid at the space's resolution?
    /// The end points are assumed valid unless `check_ends` is set.
    pub fn motion_valid(&self, a: &[f64], b: &[f64], check_ends: bool, s: &mut Scratch) -> bool {
        if check_ends && (!self.is_valid(a, s) || !self.is_valid(b, s)) {
            return false;
        }
        let n = self.space.steps(a, b);
        if n < 2 {
            return true;
        }
        let dof = self.space.dof();
        for i in 0..dof {
            s.dq[i] = self.space.diff(i, a[i], b[i]);
        }
        let full: Vec<f64> = (0..self.robot.links.len()).map(|l| self.robot.link_displacement(l, &s.dq)).collect();
        let mut queue = std::mem::take(&mut s.queue);
        queue.clear();
        queue.push_back((0, n as u32));
        let mut valid = true;
        let mut q = std::mem::take(&mut s.q);
        let mut margins = std::mem::take(&mut s.margins);
        while let Some((lo, hi)) = queue.pop_front() {
            if hi - lo < 2 {
                continue;
            }
            let mid = (lo + hi) / 2;
            self.space.interpolate(a, b, mid as f64 / n as f64, &mut q);
            let half = (mid - lo).max(hi - mid) as f64 / n as f64;
            for (m, f) in margins.iter_mut().zip(&full) {
                *m = f * half;
            }
            match self.clearance(&q, &margins, s) {
                Clearance::Clear => continue,
                Clearance::Colliding => {
                    valid = false;
                    break;
                }
                Clearance::Near => {
                    queue.push_back((lo, mid));
                    queue.push_back((mid, hi));
                }
            }
        }
        s.q = q;
        s.margins = margins;
        s.queue = queue;
        valid
    }

    /// Reference implementation: every resolution sample checked one by one (for tests).
    pub fn motion_valid_brute_force(&self, a: &[f64], b: &[f64], s: &mut Scratch) -> bool {
        let n = self.space.steps(a, b);
        let mut q = vec![0.0; a.len()];
        (1..n).all(|k| {
            self.space.interpolate(a, b, k as f64 / n as f64, &mut q);
            self.is_valid(&q, s)
        })
    }
}

/// World pieces whose boxes overlap the link's box (grown by `margin`) and that are not already
/// ruled out by the link's hull.
fn candidates(world: &World, link: &Link, pose: &Iso, margin: f64) -> Option<Vec<usize>> {
    let bb = link.aabb?.transform_by(pose).loosened(margin);
    let mut out = Vec::new();
    world.bvh.any(&bb, |i| {
        let keep = match &link.hull {
            Some(h) => !pieces_separated_by(h, pose, &world.pieces[i], &world.poses[i], margin),
            None => true,
        };
        if keep {
            out.push(i);
        }
        false
    });
    Some(out)
}

/// Does a link placed at `pose` hit any static obstacle?
pub fn link_hits_world(world: &World, link: &Link, pose: &Iso) -> bool {
    if link.hull.is_none() {
        // A single convex piece: straight to the broad phase.
        return link.pieces.iter().any(|p| {
            let wp = pose * p.pose;
            let bb = p.aabb.transform_by(pose);
            world.bvh.any(&bb, |i| pieces_intersect(p, &wp, &world.pieces[i], &world.poses[i]))
        });
    }
    let Some(cands) = candidates(world, link, pose, 0.0) else { return false };
    link.pieces.iter().any(|p| {
        let wp = pose * p.pose;
        let bb = p.aabb.transform_by(pose);
        cands.iter().any(|&i| world.aabbs[i].intersects(&bb) && pieces_intersect(p, &wp, &world.pieces[i], &world.poses[i]))
    })
}

fn link_world_clearance(world: &World, link: &Link, pose: &Iso, margin: f64) -> Clearance {
    let Some(cands) = candidates(world, link, pose, margin) else { return Clearance::Clear };
    let mut near = false;
    for p in &link.pieces {
        let wp = pose * p.pose;
        let bb = p.aabb.transform_by(pose).loosened(margin);
        for &i in &cands {
            if !world.aabbs[i].intersects(&bb) {
                continue;
            }
            let (o, op) = (&world.pieces[i], &world.poses[i]);
            if !near && pieces_separated_by(p, &wp, o, op, margin) {
                continue;
            }
            near = true;
            if pieces_intersect(p, &wp, o, op) {
                return Clearance::Colliding;
            }
        }
    }
    if near { Clearance::Near } else { Clearance::Clear }
}

/// Do two placed sets of pieces intersect?
pub fn links_intersect(a: &[Piece], pa: &Iso, b: &[Piece], pb: &Iso) -> bool {
    for x in a {
        let wx = pa * x.pose;
        let bx = x.aabb.transform_by(pa);
        for y in b {
            if !bx.intersects(&y.aabb.transform_by(pb)) {
                continue;
            }
            if pieces_intersect(x, &wx, y, &(pb * y.pose)) {
                return true;
            }
        }
    }
    false
}

pub fn links_clearance(a: &[Piece], pa: &Iso, b: &[Piece], pb: &Iso, margin: f64) -> Clearance {
    let mut near = false;
    for x in a {
        let wx = pa * x.pose;
        let bx = x.aabb.transform_by(pa).loosened(margin);
        for y in b {
            if !bx.intersects(&y.aabb.transform_by(pb)) {
                continue;
            }
            let wy = pb * y.pose;
            if pieces_separated_by(x, &wx, y, &wy, margin) {
                continue;
            }
            near = true;
            if pieces_intersect(x, &wx, y, &wy) {
                return Clearance::Colliding;
            }
        }
    }
    if near { Clearance::Near } else { Clearance::Clear }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::geometry::V3;
    use crate::rng::Rng;
    use crate::robot::{tests::{box_link, four_link_chain}, BaseKind, RobotModel};
    use nalgebra::Point3;

    /// A 20 x 20 room with a wall across the middle that has a door gap at y in [-2, 2].
    pub fn walled_room() -> World {
        let bounds = Aabb::new(Point3::new(-10.0, -10.0, -1.0), Point3::new(10.0, 10.0, 1.0));
        let wall = |cy: f64, hy: f64| Piece::cuboid(V3::new(0.5, hy, 1.0), Iso::translation(0.0, cy, 0.0)).unwrap();
        World::new(bounds, vec![("wall".into(), Iso::identity(), vec![wall(6.0, 4.0), wall(-6.0, 4.0)])])
    }

    pub fn planar_box_robot() -> RobotModel {
        RobotModel::new("box", BaseKind::Planar3, Iso::identity(), vec![box_link("body", 1.0, 0.5, 0.5, V3::zeros())], vec![], &[]).unwrap()
    }

    pub fn room_checker() -> Checker {
        let world = Arc::new(walled_room());
        let robot = Arc::new(planar_box_robot());
        let space = robot.space(&world.bounds, 0.02, 0.05);
        Checker::new(world, robot, space)
    }

    #[test]
    fn configurations_against_the_wall() {
        let c = room_checker();
        let mut s = c.scratch();
        assert!(c.is_valid(&[-5.0, 0.0, 0.0], &mut s));
        assert!(!c.is_valid(&[0.0, 5.0, 0.0], &mut s));
        assert!(c.is_valid(&[0.0, 0.0, 0.0], &mut s), "the robot stands in the door");
        assert!(c.is_valid(&[0.0, 1.4, 0.0], &mut s));
        assert!(!c.is_valid(&[0.0, 1.8, 0.0], &mut s), "half a unit wide: it touches the wall at y = 2");
        assert!(!c.is_valid(&[0.0, 1.4, std::f64::consts::FRAC_PI_2], &mut s), "turned, it reaches y = 2.4");
    }

    #[test]
    fn interval_proofs_match_brute_force() {
        let c = room_checker();
        let mut s = c.scratch();
        let mut rng = Rng::new(11, 0);
        let mut agree = 0;
        let mut invalid = 0;
        while agree < 400 {
            let mut a = vec![0.0; 3];
            let mut b = vec![0.0; 3];
            c.space.sample_uniform(&mut rng, &mut a);
            a[0] = rng.range(-3.0, 3.0);
            c.space.sample_uniform(&mut rng, &mut b);
            b[0] = a[0] + rng.range(-3.0, 3.0);
            b[1] = a[1] + rng.range(-3.0, 3.0);
            if !c.is_valid(&a, &mut s) || !c.is_valid(&b, &mut s) {
                continue;
            }
            let fast = c.motion_valid(&a, &b, false, &mut s);
            let slow = c.motion_valid_brute_force(&a, &b, &mut s);
            assert_eq!(fast, slow, "edge {a:?} -> {b:?}");
            invalid += (!slow) as usize;
            agree += 1;
        }
        assert!(invalid > 20, "the sample must contain invalid edges, got {invalid}");
    }

    #[test]
    fn self_collision_of_a_folded_chain() {
        let world = Arc::new(World::new(Aabb::new(Point3::new(-20.0, -20.0, -20.0), Point3::new(20.0, 20.0, 20.0)), vec![]));
        let robot = Arc::new(four_link_chain());
        let space = robot.space(&world.bounds, 0.02, 0.05);
        let c = Checker::new(world, robot, space);
        let mut s = c.scratch();
        let mut q = vec![0.0; 9];
        assert!(c.is_valid(&q, &mut s));
        // Fold joints 1 and 2 by ~180 degrees: link 3 comes back onto link 1 and 0.
        q[7] = 1.99;
        q[8] = 1.99;
        q[6] = 1.99;
        assert!(!c.is_valid(&q, &mut s));
    }
}
