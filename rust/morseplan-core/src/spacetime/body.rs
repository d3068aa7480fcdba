//! Moving bodies (any robot model following a trajectory), their swept boxes for the broad
//! phase, and the narrow phase of the robot against one body.

use super::trajectory::Trajectory;
use crate::collision::{link_vs_link, Checker, Clearance, MotionBound, Placed, Scratch};
use crate::error::{CoreError, Result};
use crate::geometry::spheres::Points;
use crate::geometry::{Iso, V3};
use crate::robot::RobotModel;
use crate::space::ConfigSpace;
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use std::sync::Arc;

/// A moving body: a robot model (rigid or articulated) following a trajectory.
#[derive(Clone)]
pub struct MovingBody {
    pub name: String,
    pub model: Arc<RobotModel>,
    pub space: ConfigSpace,
    pub traj: Trajectory,
    /// Per link: an upper bound on the speed of any of its points (scene units per second).
    pub link_speed: Vec<f64>,
    /// Per trajectory segment: a world box containing the body over the whole segment.
    pub(crate) seg_boxes: Vec<Aabb>,
    /// Their union: the body never leaves it.
    pub(crate) total_box: Aabb,
    /// The body is known up to this time only (a prediction's horizon; infinity for a body
    /// whose trajectory is given): planners ignore it at later times. A motion or a wait that
    /// starts before `until` and ends after it still meets the body, held at its last
    /// configuration (conservative).
    pub until: f64,
}

impl MovingBody {
    pub fn new(name: String, model: Arc<RobotModel>, space: ConfigSpace, traj: Trajectory) -> Result<Self> {
        if traj.dof != model.dof() {
            return Err(CoreError::obstacle(format!("obstacle '{name}'.waypoints"), traj.dof, format!("the body has {} DOF", model.dof())));
        }
        // A segment too long to check at the body's resolution would make every check near it
        // bisect without end (a waypoint at 1e20 hung the planners); the roadmap's edges have
        // the same limit.
        let limits = crate::limits::Limits::default();
        for k in 1..traj.num_waypoints() {
            if !limits.motion_allowed(&space, traj.waypoint(k - 1), traj.waypoint(k)) {
                return Err(CoreError::obstacle(
                    format!("obstacle '{name}'.waypoints[{k}]"),
                    format!("{:?}", traj.waypoint(k).iter().map(|&x| crate::error::short_number(x)).collect::<Vec<_>>()),
                    format!(
                        "is more than {} resolution steps from the waypoint before it: too far to check the motion between them",
                        limits.max_steps_per_edge
                    ),
                ));
            }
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
        Ok(MovingBody { name, model, space, traj, link_speed, seg_boxes, total_box, until: f64::INFINITY })
    }

    pub fn poses_at(&self, t: f64, q: &mut [f64], out: &mut [Iso]) {
        self.traj.config_at(&self.space, t, q);
        self.model.link_poses(q, out);
    }

    /// A world box holding the body at every time in [t0, t1].
    pub fn swept_box(&self, t0: f64, t1: f64) -> Aabb {
        self.boxes_during(t0, t1).copied().reduce(|x, y| x.merged(&y)).unwrap_or(self.seg_boxes[0])
    }

    /// The boxes of the trajectory segments the body follows at some time in [t0, t1] (a
    /// parked body: its one box).
    fn boxes_during(&self, t0: f64, t1: f64) -> impl Iterator<Item = &Aabb> + Clone + '_ {
        let ranges = if self.traj.num_waypoints() == 1 { [Some((0, 0)), None] } else { self.traj.segment_ranges(t0, t1) };
        ranges.into_iter().flatten().flat_map(move |(lo, hi)| self.seg_boxes[lo..=hi].iter())
    }

    /// Can the body touch `bx` at some time in [t0, t1]? The broad phase of every edge
    /// validation: tests the segment boxes one by one, without merging or allocating.
    pub fn may_reach(&self, t0: f64, t1: f64, bx: &Aabb) -> bool {
        t0 <= self.until && self.total_box.intersects(bx) && self.boxes_during(t0, t1).any(|b| b.intersects(bx))
    }

    /// The robot links (bit l for `boxes[l]`, links past 63 always in) whose boxes the body can
    /// touch at some time in [t0, t1], given that it can touch `all`, their union: `may_reach`
    /// for every link at the cost of one trajectory lookup.
    pub(crate) fn links_reached(&self, t0: f64, t1: f64, all: &Aabb, boxes: &[Option<Aabb>]) -> LinkSet {
        if t0 > self.until || !self.total_box.intersects(all) {
            return 0;
        }
        let segs = self.boxes_during(t0, t1);
        if !segs.clone().any(|b| b.intersects(all)) {
            return 0;
        }
        let mut links: LinkSet = if boxes.len() > 64 { ALL_LINKS } else { 0 };
        for (l, b) in boxes.iter().enumerate().take(64) {
            if b.is_some_and(|b| segs.clone().any(|sb| sb.intersects(&b))) {
                links |= 1 << l;
            }
        }
        links
    }

    pub fn max_link_speed(&self) -> f64 {
        self.link_speed.iter().cloned().fold(0.0, f64::max)
    }

    /// The body known only up to time `until` (see the field).
    pub fn known_until(mut self, until: f64) -> Self {
        self.until = until;
        self
    }

    /// Is the body known at time t?
    #[inline]
    pub fn known_at(&self, t: f64) -> bool {
        t <= self.until
    }
}

/// All moving bodies of a problem.
#[derive(Default)]
pub struct Obstacles {
    pub bodies: Vec<MovingBody>,
}

/// Per-validation buffers for the moving bodies.
pub struct DynScratch {
    /// The robot's placement (poses, frames, sphere centres).
    pub robot: Scratch,
    pub(crate) body_q: Vec<Vec<f64>>,
    pub(crate) body_poses: Vec<Vec<Iso>>,
    pub(crate) robot_q: Vec<f64>,
    /// World boxes of the robot's links at its placement (None for links without geometry).
    pub(crate) robot_boxes: Vec<Option<Aabb>>,
    /// How far each link of the body being tested may move in the current interval.
    pub(crate) body_margins: Vec<f64>,
    /// World sphere centres of a body's sphere link.
    pub(crate) centres: Points,
    pub checks: u64,
    /// Space-time edge validations performed.
    pub edges: u64,
    /// The body the last failed interval test met (`Obstacles::interval_step`).
    pub(crate) collider: usize,
    /// Searches that gave up on their budget (rather than finding no path).
    pub gave_up: u64,
}

impl DynScratch {
    /// Place the robot at q, with its link boxes.
    pub(crate) fn place_robot(&mut self, checker: &Checker, q: &[f64]) {
        checker.place(q, &mut self.robot);
        robot_link_boxes(&checker.robot, &self.robot, &mut self.robot_boxes);
    }

    /// Place body `b` at time t.
    pub(crate) fn place_body(&mut self, body: &MovingBody, b: usize, t: f64) {
        body.poses_at(t, &mut self.body_q[b], &mut self.body_poses[b]);
    }
}

impl Obstacles {
    pub fn scratch(&self, checker: &Checker) -> DynScratch {
        DynScratch {
            robot: checker.scratch(),
            body_q: self.bodies.iter().map(|b| vec![0.0; b.model.dof()]).collect(),
            body_poses: self.bodies.iter().map(|b| vec![Iso::identity(); b.model.links.len()]).collect(),
            robot_q: vec![0.0; checker.space.dof()],
            robot_boxes: Vec::new(),
            body_margins: Vec::new(),
            centres: Points::default(),
            checks: 0,
            edges: 0,
            collider: usize::MAX,
            gave_up: 0,
        }
    }

    /// Does the robot at configuration q collide with body `b` at time t?
    pub fn hits(&self, checker: &Checker, q: &[f64], t: f64, b: usize, s: &mut DynScratch) -> bool {
        s.place_robot(checker, q);
        self.placed_hits(checker, t, b, s)
    }

    /// `hits` for the robot already placed in `s`.
    pub(crate) fn placed_hits(&self, checker: &Checker, t: f64, b: usize, s: &mut DynScratch) -> bool {
        let body = &self.bodies[b];
        if !body.known_at(t) {
            return false;
        }
        s.checks += 1;
        s.place_body(body, b, t);
        robot_vs_body(checker, body, b, s, None, false, ALL_LINKS).0 == Clearance::Colliding
    }

    /// Bodies hitting the robot at q at time t (for reports).
    pub fn hits_any(&self, checker: &Checker, q: &[f64], t: f64, s: &mut DynScratch) -> Option<usize> {
        s.place_robot(checker, q);
        (0..self.bodies.len()).find(|&b| self.placed_hits(checker, t, b, s))
    }
}

/// World boxes of the robot's links at its placement: a piece link's box, a sphere link's
/// bounding sphere's box.
fn robot_link_boxes(robot: &RobotModel, rs: &Scratch, out: &mut Vec<Option<Aabb>>) {
    out.clear();
    out.extend(robot.links.iter().enumerate().map(|(l, link)| match &link.spheres {
        Some(set) => Some(Aabb::from_half_extents(rs.bounds[l].into(), V3::repeat(set.bound_radius))),
        None => link.aabb.map(|b| b.transform_by(&rs.poses[l])),
    }));
}

/// Robot links as a bit set (bit l for link l; links past 63 are always in).
pub(crate) type LinkSet = u64;
pub(crate) const ALL_LINKS: LinkSet = u64::MAX;

#[inline]
pub(crate) fn has_link(set: LinkSet, l: usize) -> bool {
    l >= 64 || set >> l & 1 == 1
}

/// The robot placed in `s.robot` against body `b` placed in `s.body_poses[b]`, its links in
/// `links` only. With `robot` margins (its motion bound and the interval's fraction) and
/// `body_moves` (the body's link margins in `s.body_margins`), says whether everything is
/// farther apart than they can move; also returns the robot links found near.
pub(crate) fn robot_vs_body(
    checker: &Checker,
    body: &MovingBody,
    b: usize,
    s: &mut DynScratch,
    robot: Option<(&MotionBound, f64)>,
    body_moves: bool,
    links: LinkSet,
) -> (Clearance, LinkSet) {
    let mut result = Clearance::Clear;
    let mut near: LinkSet = 0;
    let rm = &checker.robot;
    for (m, bl) in body.model.links.iter().enumerate() {
        let Some(bb) = bl.aabb else { continue };
        let pose = s.body_poses[b][m];
        let bbox = bb.transform_by(&pose);
        let body_margin = if body_moves { s.body_margins[m] } else { 0.0 };
        for l in 0..rm.links.len() {
            if !has_link(links, l) {
                continue;
            }
            let Some(rbox) = s.robot_boxes[l] else { continue };
            let robot_margin = robot.map_or(0.0, |(mb, f)| mb.link[l] * f);
            if !rbox.loosened(robot_margin + body_margin).intersects(&bbox) {
                continue;
            }
            if rm.links[l].spheres.is_some() {
                s.robot.ensure_centres(rm, l);
            }
            let mut centres = std::mem::take(&mut s.centres);
            let c = {
                let other = Placed::body_link(&bl.pieces, bl.spheres.as_ref(), pose, body_margin, &mut centres);
                link_vs_link(&Placed::robot_link(rm, l, &s.robot, robot), &other)
            };
            s.centres = centres;
            match c {
                Clearance::Colliding => return (Clearance::Colliding, near),
                Clearance::Near => {
                    result = Clearance::Near;
                    if l < 64 {
                        near |= 1 << l;
                    }
                }
                Clearance::Clear => {}
            }
        }
    }
    (result, near)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::super::trajectory::Repeat;
    use super::*;
    use crate::collision::tests::{planar_box_robot, room_checker};
    use crate::rng::Rng;

    pub fn body_space(model: &RobotModel) -> ConfigSpace {
        let c = room_checker();
        model.space(&c.world.bounds, 0.02, 0.05)
    }

    pub fn zigzag(repeat: Repeat) -> MovingBody {
        let model = Arc::new(planar_box_robot());
        let space = body_space(&model);
        let configs = vec![-6.0, -6.0, 0.0, -2.0, 4.0, 1.0, 5.0, -3.0, 2.5, 6.0, 6.0, -2.0];
        let traj = Trajectory::new(3, configs, vec![0.0, 3.0, 7.0, 9.0], repeat, "body").unwrap();
        MovingBody::new("z".into(), model, space, traj).unwrap()
    }

    /// The robot against a moving body decides what parry decides for the same pieces, for a
    /// sphere-link robot against sphere-link bodies and box bodies alike.
    #[test]
    fn robot_vs_body_agrees_with_parry() {
        use crate::collision::links_intersect;
        use crate::collision::tests::arm_checker;
        use crate::robot::tests::box_link;
        let c = arm_checker();
        let arm = Arc::new(crate::robot::tests::sphere_arm());
        let cube = Arc::new(
            RobotModel::new("cube", crate::robot::BaseKind::Free6, Iso::identity(), vec![box_link("c", 0.06, 0.04, 0.05, V3::zeros())], vec![], &[]).unwrap(),
        );
        let mut rng = Rng::new(41, 0);
        let mut counts = [0usize; 2];
        for model in [arm, cube] {
            let space = model.space(&c.world.bounds, 0.01, 0.05);
            let mut q = vec![0.0; model.dof()];
            space.sample_uniform(&mut rng, &mut q);
            let traj = Trajectory::new(model.dof(), q.clone(), vec![0.0], super::super::trajectory::Repeat::Hold, "b").unwrap();
            let obstacles = Obstacles { bodies: vec![MovingBody::new("b".into(), model.clone(), space.clone(), traj).unwrap()] };
            let mut s = obstacles.scratch(&c);
            let mut rq = vec![0.0; c.robot.dof()];
            let (mut rp, mut bp) = (vec![Iso::identity(); c.robot.links.len()], vec![Iso::identity(); model.links.len()]);
            for _ in 0..3000 {
                c.space.sample_uniform(&mut rng, &mut rq);
                space.sample_uniform(&mut rng, &mut q);
                if model.base == crate::robot::BaseKind::Free6 {
                    // Keep the cube where the arm reaches.
                    for (k, x) in q.iter_mut().take(3).enumerate() {
                        *x = rng.range(-0.5, 0.5) + [0.2, 0.0, 0.5][k];
                    }
                }
                s.place_robot(&c, &rq);
                model.link_poses(&q, &mut s.body_poses[0]);
                let fast = robot_vs_body(&c, &obstacles.bodies[0], 0, &mut s, None, false, ALL_LINKS).0 == Clearance::Colliding;
                c.robot.link_poses(&rq, &mut rp);
                model.link_poses(&q, &mut bp);
                let slow = (0..c.robot.links.len())
                    .any(|l| (0..model.links.len()).any(|m| links_intersect(&c.robot.links[l].pieces, &rp[l], &model.links[m].pieces, &bp[m])));
                assert_eq!(fast, slow);
                counts[fast as usize] += 1;
            }
        }
        assert!(counts[0] > 500 && counts[1] > 500, "{counts:?}");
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
                // All links at once: the same answer as one link at a time.
                let boxes: Vec<Option<Aabb>> = (0..4)
                    .map(|k| {
                        (k != 2).then(|| {
                            let c = nalgebra::Point3::new(rng.range(-8.0, 8.0), rng.range(-8.0, 8.0), 0.0);
                            Aabb::from_half_extents(c, V3::repeat(rng.range(0.1, 2.0)))
                        })
                    })
                    .collect();
                let all = boxes.iter().flatten().copied().reduce(|x, y| x.merged(&y)).unwrap();
                let one_by_one = boxes
                    .iter()
                    .enumerate()
                    .filter(|(_, bx)| bx.is_some_and(|bx| b.may_reach(t0, t1, &all) && b.may_reach(t0, t1, &bx)))
                    .fold(0, |set, (l, _)| set | 1 << l);
                assert_eq!(b.links_reached(t0, t1, &all, &boxes), one_by_one, "{repeat:?} t in [{t0}, {t1}]");
            }
        }
    }
}
