//! Space-time validation of a robot moving along a path among moving bodies, timed by the
//! plan's rule (`timing`: uniform speed, or rest to rest under acceleration limits).
//!
//! In `Resolution` mode (the paper's): every robot configuration at the space's resolution, at
//! its arrival time, against every body at that same time. In `Certified` mode: every instant of
//! the motion, proven. Both run on the one bisection helper (`collision::Bisection`); a broad
//! phase over time windows (a body whose swept box over the edge's time window misses the
//! robot's swept box over the edge costs nothing) and interval proofs, whose margin adds how far
//! each body can move in the interval's time (its links' top speeds), keep it cheap.

use super::body::{robot_vs_body, DynScratch, LinkSet, Obstacles, ALL_LINKS};
use crate::collision::{Bisection, Checker, Clearance, FirstLevels, MotionBound, Step};
use crate::timing::{Profile, Timing};
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};

/// (body, robot links) pairs still to look at.
type Pairs = Vec<(usize, LinkSet)>;

/// Where a motion met a body: the body, and the fraction of the motion (a configuration the
/// validation tests).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub body: usize,
    pub fraction: f64,
}

impl Obstacles {
    /// The first segment of `path` (flat waypoints) on which the robot, leaving the first
    /// waypoint at time `t0` and moving by `timing` without waiting, meets a moving body (None:
    /// the whole path is valid). The segments are assumed statically valid. The first waypoint
    /// at `t0` is tested only with `include_start`.
    pub fn first_invalid_segment(&self, checker: &Checker, path: &[f64], t0: f64, timing: Timing, include_start: bool, s: &mut DynScratch) -> Option<usize> {
        let dof = checker.space.dof();
        let n = path.len() / dof;
        let mut t = t0;
        for k in 0..n.saturating_sub(1) {
            let (a, b) = (&path[k * dof..(k + 1) * dof], &path[(k + 1) * dof..(k + 2) * dof]);
            let motion = timing.profile(&checker.space, a, b);
            if !self.edge_valid(checker, a, b, t, motion, include_start && k == 0, s) {
                return Some(k);
            }
            t += motion.dur();
        }
        None
    }

    /// Is the straight motion a -> b leaving at time t and timed by `motion` free of every
    /// body? The configuration a at time t is tested only with `include_start` (a path's later
    /// segments start where the previous one ended).
    #[allow(clippy::too_many_arguments)]
    pub fn edge_valid(&self, checker: &Checker, a: &[f64], b: &[f64], t: f64, motion: Profile, include_start: bool, s: &mut DynScratch) -> bool {
        self.edge_hit(checker, a, b, t, motion, include_start, None, s).is_none()
    }

    /// `edge_valid`, saying where the motion meets a body (None: it is free). `hint`, where the
    /// same motion met a body at another departure, is tested first: a body that blocks an edge
    /// mostly still blocks it a departure step later, and one check then settles what a
    /// validation would take dozens for. It is a configuration the validation itself tests (a
    /// resolution sample, or a real contact when certified), so the answer is the same.
    #[allow(clippy::too_many_arguments)]
    pub fn edge_hit(
        &self,
        checker: &Checker,
        a: &[f64],
        b: &[f64],
        t: f64,
        motion: Profile,
        include_start: bool,
        hint: Option<Hit>,
        s: &mut DynScratch,
    ) -> Option<Hit> {
        s.edges += 1;
        let space = &checker.space;
        let mut q = std::mem::take(&mut s.robot_q);
        let at = |f: f64| t + motion.time_at(f);
        if let Some(h) = hint.filter(|h| h.body < self.bodies.len() && (include_start || h.fraction > 0.0)) {
            space.interpolate(a, b, h.fraction, &mut q);
            s.place_robot(checker, &q);
            if self.placed_hits_links(checker, at(h.fraction), h.body, ALL_LINKS, s) {
                s.robot_q = q;
                return Some(h);
            }
        }
        let dq: Vec<f64> = (0..a.len()).map(|i| space.diff(i, a[i], b[i])).collect();
        let bound = MotionBound::new(&checker.robot, &dq);
        space.interpolate(a, b, 0.5, &mut q);
        s.place_robot(checker, &q);
        let near = self.near_pairs(s, &bound, 0.5, t, t + motion.dur(), None);
        // The ends first: cheap, and often where a crowd is met.
        let mut hit = None;
        for f in [Some(1.0), include_start.then_some(0.0)].into_iter().flatten() {
            if near.is_empty() || hit.is_some() {
                break;
            }
            space.interpolate(a, b, f, &mut q);
            s.place_robot(checker, &q);
            hit = near.iter().find(|&&(bi, links)| self.placed_hits_links(checker, at(f), bi, links, s)).map(|&(body, _)| Hit { body, fraction: f });
        }
        if hit.is_none() && !near.is_empty() {
            let bisection = Bisection::new(space.steps(a, b), checker.mode);
            // The interval proof centred at `mid`, reaching `half` of the motion either way.
            let step = |q: &mut Vec<f64>, s: &mut DynScratch, mid: f64, half: f64, near: &Pairs| {
                space.interpolate(a, b, mid, q);
                s.place_robot(checker, q);
                self.interval_step(checker, near, (at(mid - half), at(mid), at(mid + half)), motion.span_around(mid, half), Some((&bound, half)), s)
            };
            let seeds = match bisection.first_levels() {
                Some(levels) => self.first_levels(checker, (a, b, t, motion), &bound, &bisection, levels, near, &mut q, s, &step),
                None => Ok(vec![(0, bisection.units(), near)]),
            };
            match seeds {
                Err(found) => hit = found,
                Ok(seeds) => {
                    let mut last_mid = f64::NAN;
                    let free = bisection.run_from(seeds, |mid, half, near| {
                        last_mid = mid;
                        step(&mut q, s, mid, half, near)
                    });
                    if !free {
                        // Refused unproven at the finest certified level, or met: a hint either way
                        // (tested plainly next time, it only short-cuts a real contact).
                        hit = Some(Hit { body: s.collider, fraction: last_mid });
                    }
                }
            }
        }
        s.robot_q = q;
        hit
    }

    /// The bisection's first two levels, settled more cheaply than by its interval proofs: the
    /// whole motion's proof (which rules out the far bodies), then, for the bodies still near,
    /// exact tests where the second level would split the motion and a broad phase per
    /// quarter, since proofs over half a motion rarely rule out a body the whole motion's could
    /// not. Every configuration the bisection would test is tested or proven either way, so
    /// the verdict is the same. Gives the quarters still to bisect, with their (body, links)
    /// pairs, or (Err) the motion's verdict: met at a tested configuration, or free.
    #[allow(clippy::too_many_arguments)]
    fn first_levels(
        &self,
        checker: &Checker,
        (a, b, t, motion): (&[f64], &[f64], f64, Profile),
        bound: &MotionBound,
        bisection: &Bisection,
        FirstLevels { points, quarters }: FirstLevels,
        near: Pairs,
        q: &mut Vec<f64>,
        s: &mut DynScratch,
        step: &impl Fn(&mut Vec<f64>, &mut DynScratch, f64, f64, &Pairs) -> Step<Pairs>,
    ) -> Result<Vec<(u64, u64, Pairs)>, Option<Hit>> {
        let space = &checker.space;
        let at = |f: f64| t + motion.time_at(f);
        let still = match step(q, s, points[0], bisection.half_of(0, bisection.units()), &near) {
            Step::Proven => return Err(None),
            Step::Collides => return Err(Some(Hit { body: s.collider, fraction: points[0] })),
            Step::Split(still) => still,
        };
        for &f in &points[1..] {
            space.interpolate(a, b, f, q);
            s.place_robot(checker, q);
            if let Some(&(body, _)) = still.iter().find(|&&(bi, links)| self.placed_hits_links(checker, at(f), bi, links, s)) {
                return Err(Some(Hit { body, fraction: f }));
            }
        }
        let mut seeds = Vec::new();
        for &(lo, hi) in &quarters {
            let (f0, f1) = (bisection.fraction(lo), bisection.fraction(hi));
            space.interpolate(a, b, 0.5 * (f0 + f1), q);
            s.place_robot(checker, q);
            let pairs = self.near_pairs(s, bound, 0.5 * (f1 - f0), at(f0), at(f1), Some(&still));
            if !pairs.is_empty() {
                seeds.push((lo, hi, pairs));
            }
        }
        if seeds.is_empty() {
            Err(None)
        } else {
            Ok(seeds)
        }
    }

    /// (body, robot links) pairs that may meet while the robot, placed in `s` at the middle of a
    /// part of a motion bounded by `bound` that reaches `reach` of the motion on either side,
    /// moves during [t0, t1]: each link's swept box against the body's trajectory boxes of that
    /// time window. With `among`, only those pairs are looked at.
    fn near_pairs(&self, s: &DynScratch, bound: &MotionBound, reach: f64, t0: f64, t1: f64, among: Option<&[(usize, LinkSet)]>) -> Vec<(usize, LinkSet)> {
        let swept: Vec<Option<Aabb>> = s.robot_boxes.iter().zip(&bound.link).map(|(b, m)| b.map(|b| b.loosened(reach * m))).collect();
        let Some(all) = swept.iter().flatten().copied().reduce(|x, y| x.merged(&y)) else { return Vec::new() };
        let pair = |bi: usize, links: LinkSet| Some((bi, self.bodies[bi].links_reached(t0, t1, &all, &swept) & links)).filter(|&(_, l)| l != 0);
        match among {
            Some(pairs) => pairs.iter().filter_map(|&(bi, links)| pair(bi, links)).collect(),
            None => (0..self.bodies.len()).filter_map(|bi| pair(bi, ALL_LINKS)).collect(),
        }
    }

    /// `placed_hits` for the robot links in `links` only.
    fn placed_hits_links(&self, checker: &Checker, t: f64, b: usize, links: LinkSet, s: &mut DynScratch) -> bool {
        let body = &self.bodies[b];
        if !body.known_at(t) {
            return false;
        }
        s.checks += 1;
        s.place_body(body, b, t);
        robot_vs_body(checker, body, b, s, None, false, links).0 == Clearance::Colliding
    }

    /// One interval of a space-time motion: the robot is placed in `s` at its middle (moving by
    /// at most `robot` within the interval); the bodies in `near` are placed at time `times.1`
    /// and may move for `span` seconds either way. Proven when every (body, robot link) pair is
    /// clear by more than both can move; split with the pairs still near.
    pub(crate) fn interval_step(
        &self,
        checker: &Checker,
        near: &[(usize, LinkSet)],
        times: (f64, f64, f64),
        span: f64,
        robot: Option<(&MotionBound, f64)>,
        s: &mut DynScratch,
    ) -> Step<Vec<(usize, LinkSet)>> {
        let (t_lo, t_mid, t_hi) = times;
        let mut still = Vec::new();
        for &(bi, links) in near {
            let body = &self.bodies[bi];
            if !body.known_at(t_lo) {
                continue; // unknown over the whole interval: ignored
            }
            s.checks += 1;
            s.place_body(body, bi, t_mid);
            // A loop that restarts inside the interval jumps: no speed bound holds across it.
            let provable = !body.traj.jumps_within(t_lo, t_hi);
            let (c, near_links) = if provable {
                s.body_margins.clear();
                s.body_margins.extend(body.link_speed.iter().map(|v| v * span));
                robot_vs_body(checker, body, bi, s, robot, true, links)
            } else {
                match robot_vs_body(checker, body, bi, s, None, false, links) {
                    (Clearance::Colliding, n) => (Clearance::Colliding, n),
                    _ => (Clearance::Near, links),
                }
            };
            match c {
                Clearance::Colliding => {
                    s.collider = bi;
                    return Step::Collides;
                }
                Clearance::Near => still.push((bi, near_links)),
                Clearance::Clear => {}
            }
        }
        if still.is_empty() {
            Step::Proven
        } else {
            Step::Split(still)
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

    /// Space-time validation finds the same first invalid segment as checking every sample
    /// against every body at its time, with the first waypoint tested or (a robot already
    /// found safe there) not, at uniform speed and rest to rest under acceleration limits.
    #[test]
    fn validation_matches_brute_force() {
        let c = room_checker();
        let obstacles = Obstacles { bodies: vec![zigzag(Repeat::PingPong), zigzag(Repeat::Loop)] };
        let mut s = obstacles.scratch(&c);
        let mut rng = Rng::new(4, 4);
        let mut hits = 0;
        for round in 0..120 {
            // A three-waypoint path on one side of the wall.
            let mut path = vec![0.0; 9];
            for k in 0..3 {
                path[k * 3] = rng.range(-9.0, -1.5);
                path[k * 3 + 1] = rng.range(-9.0, 9.0);
                path[k * 3 + 2] = rng.range(-3.0, 3.0);
            }
            let speed = rng.range(0.5, 3.0);
            let t0 = rng.range(0.0, 5.0);
            if round % 2 == 1 {
                // Start where a body is at t0, leaving fast.
                obstacles.bodies[0].traj.config_at(&obstacles.bodies[0].space, t0, &mut path[..3]);
            }
            let speed = if round % 2 == 1 { 3.0 } else { speed };
            let acc = [rng.range(0.3, 4.0), rng.range(0.3, 4.0), rng.range(0.3, 4.0)];
            let timing = Timing { speed, acceleration: (round % 4 >= 2).then_some(&acc[..]) };
            // Brute force, with and without the first waypoint.
            let mut t = t0;
            let mut first: [Option<usize>; 2] = [None, None];
            let mut q = vec![0.0; 3];
            for k in 0..2 {
                let (a, b) = (&path[k * 3..k * 3 + 3], &path[k * 3 + 3..k * 3 + 6]);
                let motion = timing.profile(&c.space, a, b);
                let n = c.space.steps(a, b);
                for j in (if k == 0 { 0 } else { 1 })..=n {
                    c.space.interpolate(a, b, j as f64 / n as f64, &mut q);
                    let tj = t + motion.time_at(j as f64 / n as f64);
                    let hit = (0..2).any(|bi| obstacles.hits(&c, &q, tj, bi, &mut s));
                    for (with_start, f) in first.iter_mut().enumerate() {
                        if f.is_none() && hit && (with_start == 1 || k > 0 || j > 0) {
                            *f = Some(k);
                        }
                    }
                }
                t += motion.dur();
            }
            for (with_start, expected) in first.into_iter().enumerate() {
                let quick = obstacles.first_invalid_segment(&c, &path, t0, timing, with_start == 1, &mut s);
                assert_eq!(quick, expected, "the bisection finds the same first invalid segment (start tested: {})", with_start == 1);
            }
            hits += first[1].is_some() as usize;
        }
        assert!(hits > 5, "the test needs collisions, got {hits}");
    }

    /// A hint (where the motion met a body at another departure, or any sample of it) never
    /// changes the answer, in either mode, and saves checks on retries a step later.
    #[test]
    fn hints_change_no_answer_and_save_checks() {
        use crate::collision::ValidationMode;
        for mode in [ValidationMode::Resolution, ValidationMode::Certified] {
            let c = room_checker().with_mode(mode);
            let obstacles = Obstacles { bodies: vec![zigzag(Repeat::PingPong), zigzag(Repeat::Loop)] };
            let mut s = obstacles.scratch(&c);
            let mut rng = Rng::new(9, 2);
            let (mut met, mut plain, mut hinted) = (0, 0u64, 0u64);
            for _ in 0..400 {
                let a = [rng.range(-9.0, -1.5), rng.range(-9.0, 9.0), rng.range(-3.0, 3.0)];
                let b = [rng.range(-9.0, -1.5), rng.range(-9.0, 9.0), rng.range(-3.0, 3.0)];
                let (t, dur, step) = (rng.range(0.0, 5.0), rng.range(0.5, 3.0), rng.range(0.01, 0.2));
                let dur = Profile::Uniform { dur };
                let Some(before) = obstacles.edge_hit(&c, &a, &b, t - step, dur, false, None, &mut s) else { continue };
                met += 1;
                let c0 = s.checks;
                let valid = obstacles.edge_valid(&c, &a, &b, t, dur, false, &mut s);
                plain += s.checks - c0;
                let c1 = s.checks;
                assert_eq!(obstacles.edge_hit(&c, &a, &b, t, dur, false, Some(before), &mut s).is_none(), valid, "{mode:?}: the hint changed the answer");
                hinted += s.checks - c1;
                // Any sample of the motion as a hint, and a body that does not exist.
                let n = c.space.steps(&a, &b).max(1);
                let junk = Hit { body: rng.below(3), fraction: rng.below(n + 1) as f64 / n as f64 };
                assert_eq!(obstacles.edge_hit(&c, &a, &b, t, dur, false, Some(junk), &mut s).is_none(), valid, "{mode:?}: a junk hint changed the answer");
            }
            assert!(met > 40, "{mode:?}: the test needs blocked motions, got {met}");
            assert!(hinted < plain, "{mode:?}: hints should save checks ({hinted} vs {plain})");
        }
    }

    /// Certified space-time validation never accepts a motion on which a moving ball comes
    /// within reach of the robot's ball: both move linearly, so their closest approach is known
    /// in closed form; the cases include near misses built to fall between resolution samples.
    /// A third of the motions are rest to rest (the body's pass then found by dense sampling
    /// in time).
    #[test]
    fn certified_space_time_never_accepts_a_contact() {
        use crate::collision::{ValidationMode, World};
        use crate::geometry::{Iso, Piece};
        use crate::robot::{BaseKind, Link, RobotModel};
        use crate::spacetime::{MovingBody, Repeat, Trajectory};
        use nalgebra::Point3;
        use parry3d_f64::bounding_volume::Aabb;
        use std::sync::Arc;
        let ball = |r: f64| {
            Arc::new(
                RobotModel::new("ball", BaseKind::Planar2, Iso::identity(), vec![Link::new("b", vec![Piece::ball(r, Iso::identity()).unwrap()])], vec![], &[])
                    .unwrap(),
            )
        };
        let world = Arc::new(World::new(Aabb::new(Point3::new(-20.0, -20.0, -1.0), Point3::new(20.0, 20.0, 1.0)), vec![]));
        let mut rng = Rng::new(71, 0);
        let mut seen = [0usize; 3];
        for k in 0..3000 {
            let (rr, rb) = (rng.range(0.2, 0.8), rng.range(0.2, 0.8));
            let robot = ball(rr);
            let space = robot.space(&world.bounds, 0.05, 0.05);
            let resolution = Checker::new(world.clone(), robot.clone(), space.clone());
            let certified = Checker::new(world.clone(), robot, space.clone()).with_mode(ValidationMode::Certified);
            let (t, dur) = (rng.range(0.0, 5.0), rng.range(0.5, 4.0));
            let a = [rng.range(-5.0, 5.0), rng.range(-5.0, 5.0)];
            let b = [a[0] + rng.range(-4.0, 4.0), a[1] + rng.range(-4.0, 4.0)];
            // The body's path: relative to the robot it passes at a chosen distance at a chosen
            // time, half the time just inside the sum of the radii.
            let tc = rng.range(0.0, 1.0);
            let miss = if k % 2 == 0 { rr + rb - rng.range(1e-6, 1e-3) } else { rr + rb + rng.range(-0.2, 0.5) };
            let angle = rng.range(0.0, std::f64::consts::TAU);
            let vrel = [rng.range(-4.0, 4.0), rng.range(-4.0, 4.0)];
            let norm = (vrel[0] * vrel[0] + vrel[1] * vrel[1]).sqrt().max(1e-9);
            // Offset perpendicular to the relative velocity, so the closest approach is `miss`.
            let perp = [-vrel[1] / norm, vrel[0] / norm];
            let _ = angle;
            let robot_at = |f: f64| [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
            let rc = robot_at(tc);
            let body_c = [rc[0] + miss * perp[0], rc[1] + miss * perp[1]];
            // Body position at fraction f: robot position + miss * perp + (f - tc) * vrel.
            let body_at = |f: f64| {
                let r = robot_at(f);
                [r[0] + miss * perp[0] + (f - tc) * vrel[0], r[1] + miss * perp[1] + (f - tc) * vrel[1]]
            };
            let _ = body_c;
            let (p0, p1) = (body_at(0.0), body_at(1.0));
            let model = ball(rb);
            let bspace = model.space(&world.bounds, 0.05, 0.05);
            let traj = Trajectory::new(2, vec![p0[0], p0[1], p1[0], p1[1]], vec![t, t + dur], Repeat::Hold, "b").unwrap();
            let obstacles = Obstacles { bodies: vec![MovingBody::new("b".into(), model, bspace, traj).unwrap()] };
            let mut s = obstacles.scratch(&resolution);
            // Closest approach over the motion: the relative position is linear in f.
            let rel = |f: f64| {
                let (r, q) = (robot_at(f), body_at(f));
                ((r[0] - q[0]).powi(2) + (r[1] - q[1]).powi(2)).sqrt()
            };
            let acc = [rng.range(0.5, 6.0), rng.range(0.5, 6.0)];
            let motion = if k % 3 == 2 { Timing { speed: 1.0, acceleration: Some(&acc) }.over(&space, &a, &b, dur) } else { Profile::Uniform { dur } };
            // The robot at fraction_at(tau) of its motion, the body linear in time.
            let rel_at = |tau: f64| {
                let (r, q) = (robot_at(motion.fraction_at(tau)), body_at(tau / dur));
                ((r[0] - q[0]).powi(2) + (r[1] - q[1]).powi(2)).sqrt()
            };
            let contact = match motion {
                Profile::Uniform { .. } => (0..=20_000).map(|j| rel(j as f64 / 20_000.0)).fold(f64::INFINITY, f64::min).min(rel(tc)) <= rr + rb,
                _ => (0..=40_000).map(|j| rel_at(dur * j as f64 / 40_000.0)).fold(f64::INFINITY, f64::min) <= rr + rb,
            };
            if rel(0.0) <= rr + rb || rel(1.0) <= rr + rb {
                continue;
            }
            let cert = obstacles.edge_valid(&certified, &a, &b, t, motion, true, &mut s);
            assert!(!(cert && contact), "certified accepted a contact (miss {miss}, radii {rr} + {rb})");
            seen[0] += cert as usize;
            seen[1] += contact as usize;
            seen[2] += (contact && obstacles.edge_valid(&resolution, &a, &b, t, motion, true, &mut s)) as usize;
        }
        assert!(seen[0] > 500 && seen[1] > 500 && seen[2] > 50, "{seen:?}");
    }
}
