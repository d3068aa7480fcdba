//! Motion validation by bisection with interval proofs: the one helper every motion test of
//! the core (static edges, UOBPRM segments, space-time edges, waits, traffic sweeps) runs on.
//!
//! A motion is parameterised over [0, 1]. An interval is tried whole first: a test at its
//! middle either finds a collision, or *proves* the interval free (every link, every sphere,
//! farther from everything than it can move within the interval), or asks for the interval to
//! be split. Intervals are taken coarse to fine, so a colliding motion usually fails early.
//!
//! Two rules decide what "valid" means (`ValidationMode`):
//! * `Resolution`, the paper's: every configuration at the space's resolution is valid. The
//!   intervals are cut at resolution samples; an interval with no sample inside is done, proven
//!   or not. Proofs change the cost, never the answer.
//! * `Certified`: every point of the continuous motion is proven free. Intervals are cut
//!   `CERTIFY_DEPTH` levels below the resolution; an interval that is still not proven there is
//!   declared invalid. Conservative: a motion that grazes an obstacle closer than about
//!   1/2^CERTIFY_DEPTH of a resolution step's displacement is refused, never accepted.

use super::{Checker, Clearance, Scratch};
use crate::robot::RobotModel;
use std::collections::VecDeque;

/// What makes a motion valid (see the module notes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ValidationMode {
    Resolution,
    Certified,
}

impl ValidationMode {
    /// Every rule, the one the Python API builds with by default first (`Checker::new` keeps
    /// the paper's, for the core's own callers).
    pub const ALL: [ValidationMode; 2] = [ValidationMode::Certified, ValidationMode::Resolution];

    pub fn name(self) -> &'static str {
        match self {
            ValidationMode::Resolution => "resolution",
            ValidationMode::Certified => "certified",
        }
    }

    pub fn parse(s: &str) -> crate::error::Result<Self> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| crate::error::CoreError::config("validation", s, "unknown validation mode (valid: certified, resolution)"))
    }
}

/// Bisection levels of a certified motion below the resolution step.
pub const CERTIFY_DEPTH: u32 = 8;

/// How far every link and every sphere centre can move over a whole motion (scale by the
/// fraction of the motion an interval spans).
#[derive(Clone, Debug, Default)]
pub struct MotionBound {
    pub link: Vec<f64>,
    pub sphere: Vec<f64>,
    /// Per self-collision pair: how much the distance between its two links can change.
    pub pair: Vec<f64>,
}

impl MotionBound {
    /// Bounds for the robot moving by `dq`.
    pub fn new(robot: &RobotModel, dq: &[f64]) -> Self {
        MotionBound {
            link: (0..robot.links.len()).map(|l| robot.link_displacement(l, dq)).collect(),
            sphere: (0..robot.spheres.len()).map(|k| robot.sphere_displacement(k, dq)).collect(),
            pair: (0..robot.self_pairs.len()).map(|p| robot.pair_displacement(p, dq)).collect(),
        }
    }

    /// A robot that does not move (waiting, or standing while bodies pass).
    pub fn still(robot: &RobotModel) -> Self {
        MotionBound { link: vec![0.0; robot.links.len()], sphere: vec![0.0; robot.spheres.len()], pair: vec![0.0; robot.self_pairs.len()] }
    }
}

/// What the test at an interval's middle found.
pub enum Step<T> {
    /// The whole interval is free.
    Proven,
    /// A configuration of the interval collides.
    Collides,
    /// Neither: look at both halves, carrying `T` (e.g. the bodies still near).
    Split(T),
}

/// The intervals of one motion.
#[derive(Clone, Copy, Debug)]
pub struct Bisection {
    /// The motion is cut into this many units; tested intervals are at least two units long.
    units: u64,
    certified: bool,
}

/// Where `Bisection::run` splits a motion in its first two levels: the middle, then the
/// middles of the halves (fractions), and the four quarters it goes on with (units).
#[derive(Clone, Copy, Debug)]
pub struct FirstLevels {
    pub points: [f64; 3],
    pub quarters: [(u64, u64); 4],
}

impl Bisection {
    /// For a motion of `steps` resolution steps.
    pub fn new(steps: usize, mode: ValidationMode) -> Self {
        match mode {
            ValidationMode::Resolution => Bisection { units: steps as u64, certified: false },
            ValidationMode::Certified => Bisection { units: (steps.max(1) as u64) << CERTIFY_DEPTH, certified: true },
        }
    }

    /// Is the motion valid? `test(mid, half, data)` examines the interval centred at fraction
    /// `mid` of the motion, reaching `half` on either side.
    pub fn run<T: Clone>(&self, root: T, test: impl FnMut(f64, f64, &T) -> Step<T>) -> bool {
        self.run_from(vec![(0, self.units, root)], test)
    }

    /// The two first levels of `run`, for a caller that settles them itself: the three points
    /// where `run` would split the motion (fractions: the middle, then the middles of the
    /// halves) and the four intervals it would go on with (in units). None when the motion is
    /// too short for `run` to reach them all.
    pub fn first_levels(&self) -> Option<FirstLevels> {
        let n = self.units;
        if n < 8 {
            return None;
        }
        let m = n / 2;
        let (m1, m2) = (m / 2, (m + n) / 2);
        Some(FirstLevels { points: [m, m1, m2].map(|u| self.fraction(u)), quarters: [(0, m1), (m1, m), (m, m2), (m2, n)] })
    }

    /// How many units the motion is cut into.
    pub fn units(&self) -> u64 {
        self.units
    }

    /// How far (a fraction of the motion) the interval lo..hi reaches from its middle, as `run`
    /// tests it.
    pub fn half_of(&self, lo: u64, hi: u64) -> f64 {
        let mid = (lo + hi) / 2;
        (mid - lo).max(hi - mid) as f64 / self.units as f64
    }

    /// The fraction of the motion at `units`.
    pub fn fraction(&self, units: u64) -> f64 {
        units as f64 / self.units as f64
    }

    /// `run` from given intervals (lo, hi in units, with their data) instead of the whole
    /// motion: every point of the motion outside them must be settled by the caller. An
    /// interval shorter than two units holds no sample between its ends and is skipped.
    pub fn run_from<T: Clone>(&self, seeds: Vec<(u64, u64, T)>, mut test: impl FnMut(f64, f64, &T) -> Step<T>) -> bool {
        let n = self.units;
        let mut queue: VecDeque<(u64, u64, T)> = seeds.into_iter().filter(|&(lo, hi, _)| hi >= lo + 2).collect();
        while let Some((lo, hi, data)) = queue.pop_front() {
            let mid = (lo + hi) / 2;
            match test(mid as f64 / n as f64, self.half_of(lo, hi), &data) {
                Step::Proven => {}
                Step::Collides => return false,
                Step::Split(d) => {
                    if self.certified && (mid - lo < 2 || hi - mid < 2) {
                        return false; // not provable at the finest level: refused
                    }
                    if mid - lo >= 2 {
                        queue.push_back((lo, mid, d.clone()));
                    }
                    if hi - mid >= 2 {
                        queue.push_back((mid, hi, d));
                    }
                }
            }
        }
        true
    }
}

impl Bisection {
    /// The units below which `sweep` no longer splits a colliding interval at this grain.
    pub fn coarse(&self, grain: f64) -> u64 {
        (grain * self.units as f64).floor() as u64
    }

    /// What the result of `sweep` depends on besides the test: (units, certified, coarse).
    pub fn sweep_key(&self, grain: f64) -> [u64; 3] {
        [self.units, self.certified as u64, self.coarse(grain)]
    }

    /// Where does `test` fail? The spans (fractions of the motion, sorted and merged) that are
    /// not proven free: around every colliding sample from the sample before it to the sample
    /// after it, and, certified, every interval still unproven at the finest level. Unlike
    /// `run`, a collision does not end the search: every colliding part is found, to spans of
    /// `grain` (a fraction of the motion): an interval no longer than that whose middle
    /// collides counts as unsafe whole, which is conservative and bounds the work where bodies
    /// meet. A near miss is resolved to the finest level, as motion validation resolves it: a
    /// body passing close by but never touching leaves no unsafe time. The ends (fractions 0
    /// and 1) are the caller's to test.
    pub fn sweep(&self, grain: f64, mut test: impl FnMut(f64, f64) -> Step<()>) -> Vec<(f64, f64)> {
        let n = self.units;
        let mut out = Vec::new();
        if n < 2 {
            return out;
        }
        let unit = 1.0 / n as f64;
        let coarse = self.coarse(grain);
        let mut queue = VecDeque::new();
        queue.push_back((0u64, n));
        while let Some((lo, hi)) = queue.pop_front() {
            let mid = (lo + hi) / 2;
            let half = (mid - lo).max(hi - mid) as f64 / n as f64;
            let m = mid as f64 * unit;
            match test(m, half) {
                Step::Proven => continue,
                Step::Collides if hi - lo <= coarse => {
                    out.push((lo.saturating_sub(1) as f64 * unit, (hi + 1) as f64 * unit));
                    continue;
                }
                Step::Collides => out.push((m - unit, m + unit)),
                Step::Split(()) => {}
            }
            for (a, b) in [(lo, mid), (mid, hi)] {
                if b - a >= 2 {
                    queue.push_back((a, b));
                } else if self.certified {
                    out.push((a as f64 * unit, b as f64 * unit)); // unproven at the finest level
                }
            }
        }
        merge_spans(out)
    }
}

/// Sort and merge overlapping or touching spans.
pub fn merge_spans(mut spans: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    spans.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(spans.len());
    for (a, b) in spans {
        match out.last_mut() {
            Some(last) if a <= last.1 => last.1 = last.1.max(b),
            _ => out.push((a, b)),
        }
    }
    out
}

impl Checker {
    /// Is the straight motion from a to b valid (in the checker's mode)? The end points are
    /// assumed valid unless `check_ends` is set.
    pub fn motion_valid(&self, a: &[f64], b: &[f64], check_ends: bool, s: &mut Scratch) -> bool {
        if check_ends && (!self.is_valid(a, s) || !self.is_valid(b, s)) {
            return false;
        }
        let space = &self.space;
        for i in 0..space.dof() {
            s.dq[i] = space.diff(i, a[i], b[i]);
        }
        let bound = MotionBound::new(&self.robot, &s.dq);
        let mut q = std::mem::take(&mut s.q);
        let ok = Bisection::new(space.steps(a, b), self.mode).run((), |mid, half, _| {
            space.interpolate(a, b, mid, &mut q);
            match self.clearance(&q, &bound, half, s) {
                Clearance::Clear => Step::Proven,
                Clearance::Colliding => Step::Collides,
                Clearance::Near => Step::Split(()),
            }
        });
        s.q = q;
        ok
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::World;
    use crate::geometry::{Iso, Piece, V3};
    use crate::rng::Rng;
    use crate::robot::tests::box_link;
    use crate::robot::{BaseKind, Link, RobotModel};
    use nalgebra::Point3;
    use parry3d_f64::bounding_volume::Aabb;
    use std::sync::Arc;

    /// Axis-aligned boxes (min, max corners in the plane, full height) and balls (centre, r).
    struct Scene {
        boxes: Vec<([f64; 2], [f64; 2])>,
        balls: Vec<([f64; 2], f64)>,
    }

    fn scene(rng: &mut Rng) -> Scene {
        let boxes = (0..6)
            .map(|_| {
                let (x, y) = (rng.range(-8.0, 7.0), rng.range(-8.0, 7.0));
                ([x, y], [x + rng.range(0.3, 2.0), y + rng.range(0.3, 2.0)])
            })
            .collect();
        let balls = (0..4).map(|_| ([rng.range(-8.0, 8.0), rng.range(-8.0, 8.0)], rng.range(0.2, 1.0))).collect();
        Scene { boxes, balls }
    }

    fn world(sc: &Scene) -> Arc<World> {
        let bounds = Aabb::new(Point3::new(-10.0, -10.0, -1.0), Point3::new(10.0, 10.0, 1.0));
        let mut obstacles = Vec::new();
        for (k, (lo, hi)) in sc.boxes.iter().enumerate() {
            let half = V3::new((hi[0] - lo[0]) / 2.0, (hi[1] - lo[1]) / 2.0, 1.0);
            let pose = Iso::translation((hi[0] + lo[0]) / 2.0, (hi[1] + lo[1]) / 2.0, 0.0);
            obstacles.push((format!("box{k}"), pose, vec![Piece::cuboid(half, Iso::identity()).unwrap()]));
        }
        for (k, (c, r)) in sc.balls.iter().enumerate() {
            obstacles.push((format!("ball{k}"), Iso::translation(c[0], c[1], 0.0), vec![Piece::ball(*r, Iso::identity()).unwrap()]));
        }
        Arc::new(World::new(bounds, obstacles))
    }

    /// A translating robot (x, y): a ball of radius `r` (the sphere path) or a square of half
    /// side `r` (the piece path).
    fn robot(ball: bool, r: f64) -> Arc<RobotModel> {
        let link = if ball { Link::new("ball", vec![Piece::ball(r, Iso::identity()).unwrap()]) } else { box_link("square", r, r, 0.5, V3::zeros()) };
        Arc::new(RobotModel::new("r", BaseKind::Planar2, Iso::identity(), vec![link], vec![], &[]).unwrap())
    }

    /// Exactly: does the robot's centre, moving from a to b, come within reach of an obstacle?
    /// For a square: its centre's segment against every box grown by the half side (a slab
    /// test) and every ball against the segment's distance to a square (convex: a ternary
    /// search); for a ball: the segment's distance to every box and ball (convex in t).
    fn sweep_collides(sc: &Scene, ball: bool, r: f64, a: [f64; 2], b: [f64; 2]) -> bool {
        let at = |t: f64| [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
        let min_over = |f: &dyn Fn(f64) -> f64| {
            // A convex function of t on [0, 1]: ternary search to 1e-13, and the ends.
            let (mut lo, mut hi) = (0.0f64, 1.0f64);
            for _ in 0..200 {
                let (m1, m2) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
                if f(m1) < f(m2) {
                    hi = m2;
                } else {
                    lo = m1;
                }
            }
            f(lo).min(f(0.0)).min(f(1.0))
        };
        let box_dist = |p: [f64; 2], lo: [f64; 2], hi: [f64; 2]| {
            let dx = (lo[0] - p[0]).max(p[0] - hi[0]).max(0.0);
            let dy = (lo[1] - p[1]).max(p[1] - hi[1]).max(0.0);
            (dx * dx + dy * dy).sqrt()
        };
        for &(lo, hi) in &sc.boxes {
            let hit = if ball {
                min_over(&|t| box_dist(at(t), lo, hi)) <= r
            } else {
                min_over(&|t| box_dist(at(t), [lo[0] - r, lo[1] - r], [hi[0] + r, hi[1] + r])) <= 0.0
            };
            if hit {
                return true;
            }
        }
        for &(c, rb) in &sc.balls {
            // Distance from the ball's centre to the robot (a disc of radius r, or a square of
            // half side r) at t, the robot translating: convex in t as well.
            let d = |t: f64| {
                let p = at(t);
                if ball {
                    ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2)).sqrt() - r
                } else {
                    box_dist(c, [p[0] - r, p[1] - r], [p[0] + r, p[1] + r])
                }
            };
            if min_over(&d) <= rb {
                return true;
            }
        }
        false
    }

    /// A motion grazing a box corner: the robot's centre passes at `depth` inside its reach of
    /// the corner, the closest approach falling half-way between two resolution samples.
    fn grazing(sc: &Scene, rng: &mut Rng, ball: bool, r: f64, res: f64, depth: f64) -> ([f64; 2], [f64; 2]) {
        let (lo, hi) = sc.boxes[rng.below(sc.boxes.len())];
        let corner = [hi[0], hi[1]];
        let diag = std::f64::consts::FRAC_1_SQRT_2;
        // The closest point of the robot's centre path to the corner, at distance reach - depth.
        let reach = if ball { r } else { r * std::f64::consts::SQRT_2 };
        let p = [corner[0] + (reach - depth) * diag, corner[1] + (reach - depth) * diag];
        let len = res * (2.0 * rng.below(20) as f64 + 9.0); // an odd number of half-steps each way
        let dir = [diag, -diag];
        let half = len / 2.0 + res * 0.5;
        let _ = lo;
        ([p[0] - half * dir[0], p[1] - half * dir[1]], [p[0] + (half - res) * dir[0], p[1] + (half - res) * dir[1]])
    }

    /// Certified validation never accepts a motion that collides (decided exactly), on random
    /// motions and on motions built to graze a corner between two resolution samples, which the
    /// resolution rule does let through; and it still accepts clearly free motions.
    #[test]
    fn certified_never_accepts_a_colliding_sweep() {
        let mut rng = Rng::new(61, 0);
        let mut stats = [0usize; 4]; // certified valid, exact colliding, resolution missed a graze, free accepted
        for round in 0..40 {
            let sc = scene(&mut rng);
            let w = world(&sc);
            for ball in [true, false] {
                let r = rng.range(0.2, 0.6);
                let model = robot(ball, r);
                let res = 0.05;
                let space = model.space(&w.bounds, res, res);
                let resolution = Checker::new(w.clone(), model.clone(), space.clone());
                let certified = Checker::new(w.clone(), model.clone(), space).with_mode(ValidationMode::Certified);
                let mut s = resolution.scratch();
                for k in 0..60 {
                    let (a, b) = if k % 3 == 0 {
                        grazing(&sc, &mut rng, ball, r, res, 1e-5 * (1 + round % 5) as f64)
                    } else {
                        let a = [rng.range(-9.0, 9.0), rng.range(-9.0, 9.0)];
                        (a, [a[0] + rng.range(-3.0, 3.0), a[1] + rng.range(-3.0, 3.0)])
                    };
                    if !resolution.is_valid(&a, &mut s) || !resolution.is_valid(&b, &mut s) {
                        continue;
                    }
                    let exact = sweep_collides(&sc, ball, r, a, b);
                    let cert = certified.motion_valid(&a, &b, false, &mut s);
                    assert!(!(cert && exact), "certified accepted a colliding motion {a:?} -> {b:?} (ball {ball})");
                    stats[0] += cert as usize;
                    stats[1] += exact as usize;
                    stats[2] += (exact && resolution.motion_valid(&a, &b, false, &mut s)) as usize;
                }
                // A motion clear of everything by a few resolution steps is certified.
                let far = [[-9.5, -9.5], [-9.5, 9.5]];
                if !sweep_collides(
                    &Scene {
                        boxes: sc.boxes.iter().map(|&(l, h)| ([l[0] - 0.2, l[1] - 0.2], [h[0] + 0.2, h[1] + 0.2])).collect(),
                        balls: sc.balls.iter().map(|&(c, rr)| (c, rr + 0.2)).collect(),
                    },
                    ball,
                    r,
                    far[0],
                    far[1],
                ) && resolution.is_valid(&far[0], &mut s)
                    && resolution.is_valid(&far[1], &mut s)
                {
                    assert!(certified.motion_valid(&far[0], &far[1], false, &mut s), "a clearly free motion was refused");
                    stats[3] += 1;
                }
            }
        }
        assert!(stats[0] > 500 && stats[1] > 300, "{stats:?}");
        assert!(stats[2] > 20, "the grazing cases must fool the resolution rule: {stats:?}");
        assert!(stats[3] > 10, "{stats:?}");
    }
}
