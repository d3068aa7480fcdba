//! Collision checking of a robot against the static world and itself.
//!
//! Links come in two kinds. A link whose geometry is all balls is a *sphere link* and is tested
//! sphere by sphere in closed form (`spheres`); any other link is tested piece by piece with
//! parry (and the OBB test for box pairs). A robot may mix both.
//!
//! Configuration validity is the usual test; `clearance` also says whether every link is
//! farther from everything than a margin, which is what the interval proofs of motion
//! validation (`motion`) need: if at the middle of an interval every link (every sphere) is
//! farther from every obstacle than it can move within the interval, no configuration of the
//! interval collides.

mod motion;
mod spheres;

pub use motion::{merge_spans, Bisection, FirstLevels, MotionBound, Step, ValidationMode, CERTIFY_DEPTH};
pub use spheres::{link_vs_link, Placed, SphereMargins};

use crate::geometry::bvh::Bvh;
use crate::geometry::spheres::{Frame, Points, Target};
use crate::geometry::{pieces_intersect, pieces_separated_by, Iso, Piece, V3};
use crate::robot::{Link, RobotModel};
use crate::space::ConfigSpace;
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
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
    /// Each piece in the form sphere tests need.
    pub targets: Vec<Target>,
    /// The pieces' boxes as arrays (min x, y, z, max x, y, z): for a few dozen pieces a scan of
    /// these is faster than the BVH.
    pub box_soa: [Vec<f64>; 6],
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
        let targets = pieces.iter().zip(&poses).map(|(p, pose)| Target::new(p, pose)).collect();
        let box_soa = [0, 1, 2, 3, 4, 5].map(|k| aabbs.iter().map(|b: &Aabb| if k < 3 { b.mins[k] } else { b.maxs[k - 3] }).collect());
        World { pieces, poses, aabbs, owner, names, bvh, targets, box_soa, bounds }
    }

    /// Pieces whose boxes a ball (centre, radius) may touch: `visit(i)` for each, stopping when
    /// it returns true (returns whether it stopped).
    #[inline]
    pub fn pieces_near_ball(&self, c: &V3, r: f64, mut visit: impl FnMut(usize) -> bool) -> bool {
        const SCAN_BELOW: usize = 64;
        if self.pieces.len() >= SCAN_BELOW {
            let query = Aabb::from_half_extents((*c).into(), V3::repeat(r));
            return self.bvh.any(&query, visit);
        }
        let mut mask = near_boxes_mask(&self.box_soa, c, r);
        while mask != 0 {
            let i = mask.trailing_zeros() as usize;
            if visit(i) {
                return true;
            }
            mask &= mask - 1;
        }
        false
    }

    /// Smallest extent of any obstacle piece (used for default resolutions).
    pub fn smallest_piece_extent(&self) -> Option<f64> {
        self.aabbs.iter().map(|b| b.extents().min()).filter(|e| *e > 0.0).reduce(f64::min)
    }
}

/// Bit i set when the ball (c, r) may touch box i of `soa` (fewer than 64 boxes): a
/// branch-free loop, in its AVX2 form where the processor has it (same arithmetic).
#[inline]
fn near_boxes_mask(soa: &[Vec<f64>; 6], c: &V3, r: f64) -> u64 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2 (checked just above).
            return unsafe { near_boxes_mask_avx2(soa, c, r) };
        }
    }
    near_boxes_mask_body(soa, c, r)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn near_boxes_mask_avx2(soa: &[Vec<f64>; 6], c: &V3, r: f64) -> u64 {
    near_boxes_mask_body(soa, c, r)
}

#[inline(always)]
fn near_boxes_mask_body(soa: &[Vec<f64>; 6], c: &V3, r: f64) -> u64 {
    let [lx, ly, lz, hx, hy, hz] = soa;
    let n = lx.len().min(64);
    let (lx, ly, lz, hx, hy, hz) = (&lx[..n], &ly[..n], &lz[..n], &hx[..n], &hy[..n], &hz[..n]);
    let r2 = r * r;
    let mut mask = 0u64;
    for i in 0..n {
        let dx = fmax(fmax(lx[i] - c.x, c.x - hx[i]), 0.0);
        let dy = fmax(fmax(ly[i] - c.y, c.y - hy[i]), 0.0);
        let dz = fmax(fmax(lz[i] - c.z, c.z - hz[i]), 0.0);
        mask |= ((dx * dx + dy * dy + dz * dz <= r2) as u64) << i;
    }
    mask
}

/// max without NaN handling (a plain compare-and-select, which vectorises).
#[inline(always)]
pub(crate) fn fmax(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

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
            let c = match (la.sphere_set(), lb.sphere_set()) {
                (None, None) => {
                    let boxes = boxes.get_or_insert_with(|| self.link_boxes(&s.poses));
                    if !boxes[a].loosened(m).intersects(&boxes[b]) {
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

/// A covered link whose spheres are not clear of the world (`cover` is what they found): its
/// pieces decide. The spheres contain the pieces, so spheres that only come within the margin
/// leave the pieces free. A clearance proof on the pieces (closest points, costly) is tried
/// only where it can succeed where the spheres' failed: when the margin is within a few times
/// how far the spheres reach past the pieces. Elsewhere `Near` splits the interval, and the
/// halves' smaller margins come back here (an interval the pieces prove has halves they
/// prove). With a non-convex mesh piece, contact only.
fn refine_link_world(world: &World, link: &Link, pose: &Iso, margin: Option<f64>, cover: Clearance) -> Clearance {
    if cover == Clearance::Colliding && link_hits_world(world, link, pose) {
        return Clearance::Colliding;
    }
    match margin {
        None => Clearance::Clear,
        Some(m) if worth_proving(m, link.cover.as_ref().map_or(0.0, |c| c.excess)) && !has_mesh(&link.pieces) => link_world_clearance(world, link, pose, m),
        Some(_) => Clearance::Near,
    }
}

/// Can the pieces prove a clearance of `margin` that spheres reaching `excess` past them
/// could not?
#[inline]
fn worth_proving(margin: f64, excess: f64) -> bool {
    margin <= 4.0 * excess
}

fn has_mesh(pieces: &[Piece]) -> bool {
    pieces.iter().any(|p| p.solid.mesh().is_some())
}

/// Two piece sets against each other: contact without margin, clearance with one (for meshes,
/// contact only, as in `refine_link_world`).
fn pieces_pair(la: &Link, pa: &Iso, lb: &Link, pb: &Iso, margin: Option<f64>) -> Clearance {
    let hit = || links_intersect(&la.pieces, pa, &lb.pieces, pb);
    match margin {
        None | Some(0.0) => {
            if hit() {
                Clearance::Colliding
            } else {
                Clearance::Clear
            }
        }
        Some(m) if !has_mesh(&la.pieces) && !has_mesh(&lb.pieces) => links_clearance(&la.pieces, pa, &lb.pieces, pb, m),
        Some(_) => {
            if hit() {
                Clearance::Colliding
            } else {
                Clearance::Near
            }
        }
    }
}

/// A self-collision pair of which at least one link is covered and whose spheres meet (`cover`
/// is what they found): each link as its exact model (its own spheres, or its pieces), under
/// the rule of `refine_link_world`.
fn link_vs_link_exact(robot: &RobotModel, a: usize, b: usize, s: &Scratch, margin: Option<f64>, cover: Clearance) -> Clearance {
    let (la, lb) = (&robot.links[a], &robot.links[b]);
    let exact = |l: usize, m: f64| Placed::robot_link_exact(robot, l, s, m);
    if cover == Clearance::Colliding && link_vs_link(&exact(a, 0.0), &exact(b, 0.0)) == Clearance::Colliding {
        return Clearance::Colliding;
    }
    let excess = [la, lb].iter().map(|l| l.cover.as_ref().map_or(0.0, |c| c.excess)).fold(0.0, f64::max);
    match margin {
        None => Clearance::Clear,
        Some(m) if m > 0.0 && worth_proving(m, excess) && !has_mesh(&la.pieces) && !has_mesh(&lb.pieces) => link_vs_link(&exact(a, m), &exact(b, 0.0)),
        Some(m) if m > 0.0 => Clearance::Near,
        Some(_) => Clearance::Clear,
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
    if near {
        Clearance::Near
    } else {
        Clearance::Clear
    }
}

/// Do two placed sets of pieces intersect?
pub fn links_intersect(a: &[Piece], pa: &Iso, b: &[Piece], pb: &Iso) -> bool {
    let (boxes, all) = world_boxes(b, pb);
    for x in a {
        let bx = x.aabb.transform_by(pa);
        if !bx.intersects(&all) {
            continue;
        }
        let wx = pa * x.pose;
        for (y, by) in b.iter().zip(&boxes) {
            if bx.intersects(by) && pieces_intersect(x, &wx, y, &(pb * y.pose)) {
                return true;
            }
        }
    }
    false
}

/// World boxes of pieces placed at `pose`, and the box around them all: made once per pair of
/// links, not once per pair of pieces (links of convex decompositions have dozens).
fn world_boxes(pieces: &[Piece], pose: &Iso) -> (Vec<Aabb>, Aabb) {
    let boxes: Vec<Aabb> = pieces.iter().map(|p| p.aabb.transform_by(pose)).collect();
    let all = boxes.iter().copied().reduce(|u, b| u.merged(&b)).unwrap_or_else(Aabb::new_invalid);
    (boxes, all)
}

pub fn links_clearance(a: &[Piece], pa: &Iso, b: &[Piece], pb: &Iso, margin: f64) -> Clearance {
    let mut near = false;
    let (boxes, all) = world_boxes(b, pb);
    for x in a {
        let bx = x.aabb.transform_by(pa).loosened(margin);
        if !bx.intersects(&all) {
            continue;
        }
        let wx = pa * x.pose;
        for (y, by) in b.iter().zip(&boxes) {
            if !bx.intersects(by) {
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
    if near {
        Clearance::Near
    } else {
        Clearance::Clear
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::geometry::V3;
    use crate::rng::Rng;
    use crate::robot::{
        tests::{box_link, four_link_chain},
        BaseKind, RobotModel,
    };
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

    /// A table-top of primitives of every kind the sphere path handles, plus a convex hull and a
    /// non-convex mesh, around the test arm of `robot::tests::sphere_arm`.
    pub fn arm_world() -> World {
        let bounds = Aabb::new(Point3::new(-2.0, -2.0, -1.0), Point3::new(2.0, 2.0, 2.0));
        let l_prism = {
            let (v, f) = crate::geometry::tests::l_prism_scaled(0.1);
            Piece::from_mesh("l", &v, &f, Iso::identity()).unwrap()
        };
        let hull = {
            let pts: Vec<[f64; 3]> = vec![[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.0, 0.15, 0.0], [0.0, 0.0, 0.25], [0.15, 0.12, 0.1], [0.05, 0.2, 0.2]];
            let p3: Vec<Point3<f64>> = pts.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect();
            let (v, f) = parry3d_f64::transformation::convex_hull(&p3);
            let v: Vec<[f64; 3]> = v.iter().map(|p| [p.x, p.y, p.z]).collect();
            Piece::from_mesh("hull", &v, &f, Iso::identity()).unwrap()
        };
        let rot = |x: f64, y: f64, z: f64, r: V3| Iso::new(V3::new(x, y, z), r);
        World::new(
            bounds,
            vec![
                ("table".into(), Iso::translation(0.5, 0.0, 0.0), vec![Piece::cuboid(V3::new(0.3, 0.6, 0.02), Iso::identity()).unwrap()]),
                ("post".into(), rot(0.35, 0.3, 0.4, V3::new(0.3, 0.0, 0.2)), vec![Piece::cylinder(0.04, 0.2, Iso::identity()).unwrap()]),
                ("ball".into(), Iso::translation(0.1, -0.35, 0.5), vec![Piece::ball(0.08, Iso::identity()).unwrap()]),
                ("rail".into(), rot(-0.3, 0.2, 0.5, V3::new(1.0, 0.2, 0.0)), vec![Piece::capsule(0.03, 0.25, Iso::identity()).unwrap()]),
                ("rock".into(), rot(-0.2, -0.3, 0.2, V3::new(0.0, 0.5, 0.3)), hull),
                ("bracket".into(), rot(0.1, 0.25, 0.55, V3::new(0.4, 0.1, 0.0)), l_prism),
                ("shelf".into(), rot(-0.45, -0.1, 0.35, V3::new(0.0, 0.0, 0.3)), vec![Piece::cuboid(V3::new(0.1, 0.25, 0.01), Iso::identity()).unwrap()]),
            ],
        )
    }

    pub fn arm_checker() -> Checker {
        let world = Arc::new(arm_world());
        let robot = Arc::new(crate::robot::tests::sphere_arm());
        let space = robot.space(&world.bounds, 0.01, 0.05);
        Checker::new(world, robot, space)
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
