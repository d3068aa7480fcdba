//! The checker: the robot placed at a configuration and tested against the world and itself,
//! with the per-thread buffers it works in.

use super::pieces::{link_vs_link_exact, link_world_clearance, pieces_pair, refine_link_world};
use super::{link_hits_world, link_vs_link, spheres, MotionBound, Placed, ValidationMode, World};
use crate::geometry::spheres::{Frame, Points};
use crate::geometry::{Iso, V3};
use crate::robot::RobotModel;
use crate::space::ConfigSpace;
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use std::sync::Arc;

/// Per-thread buffers and counters for checks.
#[derive(Clone, Default)]
pub struct Scratch {
    /// Link poses (for parry), frames and sphere centres of the robot at the last placement.
    pub poses: Vec<Iso>,
    pub frames: Vec<Frame>,
    pub centres: Points,
    /// World centre of each sphere link's bounding sphere.
    pub bounds: Vec<V3>,
    /// Sphere centres are placed link by link, when a test needs them: `placed[l] == epoch`
    /// when link l's are current (most links of a valid configuration are never near anything).
    placed: Vec<u32>,
    epoch: u32,
    pub q: Vec<f64>,
    pub dq: Vec<f64>,
    /// The configuration of the last placement (the self-clearance tables read it).
    placed_q: Vec<f64>,
    /// Configuration validity tests performed.
    pub checks: u64,
    /// Interval (clearance) tests performed.
    pub interval_tests: u64,
}

impl Scratch {
    pub fn for_robot(robot: &RobotModel) -> Self {
        Scratch {
            poses: vec![Iso::identity(); robot.links.len()],
            frames: vec![Frame::identity(); robot.links.len()],
            centres: Points::zeros(robot.spheres.len()),
            bounds: vec![V3::zeros(); robot.links.len()],
            placed: vec![0; robot.links.len()],
            epoch: 1,
            q: vec![0.0; robot.dof()],
            dq: vec![0.0; robot.dof()],
            ..Default::default()
        }
    }
    pub fn collision_checks(&self) -> u64 {
        self.checks + self.interval_tests
    }

    /// World centres of sphere link l's spheres (placed on first use after each placement).
    #[inline]
    pub fn ensure_centres(&mut self, robot: &RobotModel, l: usize) {
        if self.placed[l] == self.epoch {
            return;
        }
        self.placed[l] = self.epoch;
        let m = &robot.spheres;
        let f = self.frames[m.anchor[l] as usize];
        for k in m.range[l].clone() {
            self.centres.set(k, f.apply(&m.anchored[k]));
        }
    }

    /// Forget the sphere centres of the previous placement.
    #[inline]
    fn new_placement(&mut self) {
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == 0 {
            self.placed.fill(0);
            self.epoch = 1;
        }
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
    /// What makes a motion valid (see `ValidationMode`).
    pub mode: ValidationMode,
}

impl Checker {
    /// A checker with the paper's rule for motions (`ValidationMode::Resolution`).
    pub fn new(world: Arc<World>, robot: Arc<RobotModel>, space: ConfigSpace) -> Self {
        Checker { world, robot, space, mode: ValidationMode::Resolution }
    }

    pub fn with_mode(mut self, mode: ValidationMode) -> Self {
        self.mode = mode;
        self
    }

    pub fn scratch(&self) -> Scratch {
        Scratch::for_robot(&self.robot)
    }

    /// Place the robot at q: link poses for its piece links, frames and sphere centres for its
    /// sphere links (a robot without sphere links computes only poses, as it always did).
    #[inline]
    pub fn place(&self, q: &[f64], s: &mut Scratch) {
        s.new_placement();
        s.placed_q.clear();
        s.placed_q.extend_from_slice(q);
        place_robot(&self.robot, q, &mut s.poses, &mut s.frames, &mut s.bounds);
    }

    /// Is the robot at q free of the world and of itself?
    pub fn is_valid(&self, q: &[f64], s: &mut Scratch) -> bool {
        s.checks += 1;
        self.place(q, s);
        self.placed_clearance(s, None) != Clearance::Colliding
    }

    /// Classify q with margins (see `Clearance`): each link may move by `bound` scaled by
    /// `frac` (the interval's half width, as a fraction of the motion `bound` was made for).
    pub fn clearance(&self, q: &[f64], bound: &MotionBound, frac: f64, s: &mut Scratch) -> Clearance {
        s.interval_tests += 1;
        self.place(q, s);
        self.placed_clearance(s, Some((bound, frac)))
    }

    /// `clearance` (or validity, without margins) of the robot placed in `s`.
    pub fn placed_clearance(&self, s: &mut Scratch, margins: Option<(&MotionBound, f64)>) -> Clearance {
        let robot = &*self.robot;
        let mut result = Clearance::Clear;
        for (l, link) in robot.links.iter().enumerate() {
            let c = match (link.sphere_set(), margins) {
                (Some(_), _) => {
                    let c = spheres::link_world(&self.world, robot, l, s, margins);
                    if link.is_covered() && c != Clearance::Clear {
                        refine_link_world(&self.world, link, &s.poses[l], margins.map(|(b, f)| b.link[l] * f), c)
                    } else {
                        c
                    }
                }
                (None, None) => {
                    if link_hits_world(&self.world, link, &s.poses[l]) {
                        Clearance::Colliding
                    } else {
                        Clearance::Clear
                    }
                }
                (None, Some((b, f))) => link_world_clearance(&self.world, link, &s.poses[l], b.link[l] * f),
            };
            match c {
                Clearance::Colliding => return Clearance::Colliding,
                Clearance::Near => result = Clearance::Near,
                Clearance::Clear => {}
            }
        }
        if robot.self_pairs.is_empty() {
            return result;
        }
        // Self-collision margins count only the joints between the two links (`pair_disp`).
        // Piece links' world boxes, made when the first pair of piece links needs them (a robot
        // of sphere links never does).
        let mut boxes: Option<Vec<Aabb>> = None;
        for (p, &(a, b)) in robot.self_pairs.iter().enumerate() {
            let m = margins.map_or(0.0, |(mb, f)| mb.pair[p] * f);
            let (la, lb) = (&robot.links[a], &robot.links[b]);
            // Proved apart by more than the margin over a box of the joints between them.
            let tabulated = |s: &Scratch| robot.pair_tables[p].as_ref().is_some_and(|t| t.clearance(&s.placed_q) > m);
            let c = match (la.sphere_set(), lb.sphere_set()) {
                (None, None) => {
                    let boxes = boxes.get_or_insert_with(|| self.link_boxes(&s.poses));
                    if !boxes[a].loosened(m).intersects(&boxes[b]) || tabulated(s) {
                        continue;
                    }
                    pieces_pair(la, &s.poses[a], lb, &s.poses[b], margins.map(|_| m))
                }
                (sa, sb) => {
                    if let (Some(sa), Some(sb)) = (sa, sb) {
                        // Bounding spheres apart: most pairs of a valid configuration end here.
                        let reach = sa.bound_radius + sb.bound_radius + m;
                        if (s.bounds[a] - s.bounds[b]).norm_squared() > reach * reach {
                            continue;
                        }
                    }
                    if tabulated(s) {
                        continue;
                    }
                    for l in [a, b] {
                        if robot.links[l].sphere_set().is_some() {
                            s.ensure_centres(robot, l);
                        }
                    }
                    let c = link_vs_link(&Placed::robot_link_moving(robot, a, s, m), &Placed::robot_link_moving(robot, b, s, 0.0));
                    if c != Clearance::Clear && (la.is_covered() || lb.is_covered()) {
                        // The covers meet: the links' own geometry decides.
                        link_vs_link_exact(robot, a, b, s, margins.map(|_| m), c)
                    } else {
                        c
                    }
                }
            };
            match c {
                Clearance::Colliding => return Clearance::Colliding,
                Clearance::Near => result = Clearance::Near,
                Clearance::Clear => {}
            }
        }
        result
    }

    /// World box of every piece link; an empty box for links without geometry and for sphere
    /// links (they have their own broad phase). Computed once per configuration for the
    /// self-collision pairs.
    fn link_boxes(&self, poses: &[Iso]) -> Vec<Aabb> {
        self.robot
            .links
            .iter()
            .enumerate()
            .map(|(l, link)| match (link.aabb, link.sphere_set()) {
                (Some(b), None) => b.transform_by(&poses[l]),
                _ => Aabb::new_invalid(),
            })
            .collect()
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

/// Link poses of piece links, and frames and bounding-sphere centres of sphere links, at q
/// (their spheres are placed on demand: `Scratch::ensure_centres`). Robots without sphere links
/// use the isometry kinematics only (the path every planar and mesh robot takes).
fn place_robot(robot: &RobotModel, q: &[f64], poses: &mut [Iso], frames: &mut [Frame], bounds: &mut [V3]) {
    if robot.spheres.is_empty() {
        robot.link_poses(q, poses);
        return;
    }
    robot.frames(q, frames);
    for (l, link) in robot.links.iter().enumerate() {
        if link.sphere_set().is_some() {
            bounds[l] = frames[robot.spheres.anchor[l] as usize].apply(&robot.spheres.bound_anchored[l]);
        }
        // Piece links, and covered links (their pieces decide where their spheres are not clear).
        if link.spheres.is_none() && !link.pieces.is_empty() {
            poses[l] = frames[l].to_iso();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::links_intersect;
    use crate::collision::tests::{arm_checker, arm_world, room_checker};
    use crate::geometry::Piece;
    use crate::rng::Rng;
    use crate::robot::tests::four_link_chain;
    use crate::robot::{BaseKind, Link};
    use nalgebra::Point3;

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

    /// The sphere path decides exactly what parry decides for the same balls: world and
    /// self-collision, on random configurations, with enough of both answers.
    #[test]
    fn sphere_path_agrees_with_parry() {
        let c = arm_checker();
        let r = &c.robot;
        let mut s = c.scratch();
        let mut rng = Rng::new(31, 0);
        let mut q = vec![0.0; r.dof()];
        let mut poses = vec![Iso::identity(); r.links.len()];
        let mut counts = [0usize; 2];
        for _ in 0..20_000 {
            c.space.sample_uniform(&mut rng, &mut q);
            let fast = c.is_valid(&q, &mut s);
            r.link_poses(&q, &mut poses);
            let world_hit = r.links.iter().enumerate().any(|(l, link)| link_hits_world(&c.world, link, &poses[l]));
            let self_hit = r.self_pairs.iter().any(|&(a, b)| links_intersect(&r.links[a].pieces, &poses[a], &r.links[b].pieces, &poses[b]));
            assert_eq!(fast, !(world_hit || self_hit), "q = {q:?}");
            counts[fast as usize] += 1;
        }
        assert!(counts[0] > 1000 && counts[1] > 1000, "{counts:?}");
    }

    /// Interval proofs on sphere links keep the resolution answer (against checking every
    /// sample), and certified motions never pass through a collision found by a walk at a
    /// fiftieth of the resolution.
    #[test]
    fn sphere_motions_resolution_and_certified() {
        let c = arm_checker();
        let cert = Checker::new(c.world.clone(), c.robot.clone(), c.space.clone()).with_mode(ValidationMode::Certified);
        let mut s = c.scratch();
        let mut rng = Rng::new(32, 0);
        let dof = c.robot.dof();
        let (mut a, mut b, mut q) = (vec![0.0; dof], vec![0.0; dof], vec![0.0; dof]);
        let mut seen = [0usize; 3];
        while seen[0] + seen[1] < 300 {
            c.space.sample_uniform(&mut rng, &mut a);
            c.space.sample_uniform(&mut rng, &mut b);
            if !c.is_valid(&a, &mut s) || !c.is_valid(&b, &mut s) {
                continue;
            }
            let res = c.motion_valid(&a, &b, false, &mut s);
            assert_eq!(res, c.motion_valid_brute_force(&a, &b, &mut s));
            let certified = cert.motion_valid(&a, &b, false, &mut s);
            let n = 50 * c.space.steps(&a, &b);
            let fine = (1..n).all(|k| {
                c.space.interpolate(&a, &b, k as f64 / n as f64, &mut q);
                c.is_valid(&q, &mut s)
            });
            assert!(!certified || fine, "certified a colliding motion {a:?} -> {b:?}");
            assert!(!certified || res, "certified implies valid at resolution");
            seen[res as usize] += 1;
            seen[2] += (res && !fine) as usize;
        }
        assert!(seen[0] > 30 && seen[1] > 30, "{seen:?}");
        eprintln!("sphere motions: {seen:?} (invalid, valid, valid at resolution but colliding between samples)");
    }

    /// A chain whose links are a convex hull, a non-convex mesh and the convex pieces of that
    /// mesh (`MeshModel::Convex`): every link is covered, and the checker's answers (world and
    /// self-collision) are exactly those of the pieces, tested one by one with parry, on random
    /// configurations with enough of both answers.
    #[test]
    fn covered_links_answer_as_their_pieces() {
        use crate::geometry::MeshModel;
        use crate::robot::{Joint, JointKind};
        let (v, f) = crate::geometry::tests::l_prism_scaled(0.05);
        let mesh = Piece::from_mesh("l", &v, &f, Iso::translation(0.0, 0.0, -0.025)).unwrap();
        let (convex, excess) = Piece::from_mesh_with("l", &v, &f, Iso::translation(0.0, 0.0, -0.025), MeshModel::Convex { tolerance: 0.01 }).unwrap();
        assert!(convex.iter().all(|p| matches!(p.solid, crate::geometry::Solid::Convex(_))) && excess <= 0.05, "{excess}");
        let hull = {
            let pts: Vec<Point3<f64>> =
                [[0.0, -0.03, -0.03], [0.25, -0.02, -0.02], [0.25, 0.02, 0.02], [0.0, 0.03, 0.03], [0.1, 0.04, -0.03], [0.12, -0.04, 0.03]]
                    .iter()
                    .map(|p| Point3::new(p[0], p[1], p[2]))
                    .collect();
            let (hv, hf) = parry3d_f64::transformation::convex_hull(&pts);
            let hv: Vec<[f64; 3]> = hv.iter().map(|p| [p.x, p.y, p.z]).collect();
            Piece::from_mesh("hull", &hv, &hf, Iso::identity()).unwrap()
        };
        let links = vec![
            Link::new("base", hull),
            Link::new("mesh", mesh),
            Link::new("convex", convex),
            Link::new("tip", Piece::from_mesh_with("l", &v, &f, Iso::identity(), MeshModel::Convex { tolerance: 0.01 }).unwrap().0),
        ];
        assert!(links.iter().all(|l| l.is_covered()), "every link of meshes or convex pieces gets a cover");
        let joint = |i: usize, axis: V3| Joint {
            name: format!("j{i}"),
            parent: i,
            child: i + 1,
            kind: JointKind::Revolute,
            origin: Iso::translation(0.22, 0.0, 0.0),
            axis: nalgebra::Unit::new_normalize(axis),
            post: Iso::identity(),
            lower: -2.8,
            upper: 2.8,
            mimic: None,
            locked: false,
        };
        let joints = vec![joint(0, V3::z()), joint(1, V3::y()), joint(2, V3::new(1.0, 1.0, 0.0))];
        let robot = Arc::new(RobotModel::new("covered", BaseKind::Fixed, Iso::translation(0.0, 0.0, 0.3), links, joints, &[]).unwrap());
        let world = Arc::new(arm_world());
        let space = robot.space(&world.bounds, 0.01, 0.05);
        let c = Checker::new(world.clone(), robot.clone(), space.clone());
        let mut s = c.scratch();
        let mut rng = Rng::new(33, 0);
        let (mut q, mut poses) = (vec![0.0; robot.dof()], vec![Iso::identity(); robot.links.len()]);
        let mut counts = [0usize; 2];
        for _ in 0..20_000 {
            space.sample_uniform(&mut rng, &mut q);
            let fast = c.is_valid(&q, &mut s);
            robot.link_poses(&q, &mut poses);
            let world_hit = robot.links.iter().enumerate().any(|(l, link)| link_hits_world(&world, link, &poses[l]));
            let self_hit = robot.self_pairs.iter().any(|&(a, b)| links_intersect(&robot.links[a].pieces, &poses[a], &robot.links[b].pieces, &poses[b]));
            assert_eq!(fast, !(world_hit || self_hit), "q = {q:?}");
            counts[fast as usize] += 1;
        }
        assert!(counts[0] > 1000 && counts[1] > 1000, "{counts:?}");
        // Certified motions of covered links never pass through a collision found 50 times finer.
        let cert = Checker::new(world, robot.clone(), space.clone()).with_mode(ValidationMode::Certified);
        let (mut a, mut b) = (vec![0.0; robot.dof()], vec![0.0; robot.dof()]);
        let mut checked = 0;
        while checked < 150 {
            space.sample_uniform(&mut rng, &mut a);
            for i in 0..a.len() {
                b[i] = (a[i] + rng.range(-0.6, 0.6)).clamp(-2.8, 2.8);
            }
            if !c.is_valid(&a, &mut s) || !c.is_valid(&b, &mut s) || !cert.motion_valid(&a, &b, false, &mut s) {
                continue;
            }
            let n = 50 * space.steps(&a, &b);
            assert!(
                (1..n).all(|k| {
                    space.interpolate(&a, &b, k as f64 / n as f64, &mut q);
                    c.is_valid(&q, &mut s)
                }),
                "certified a colliding motion {a:?} -> {b:?}"
            );
            checked += 1;
        }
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
