//! Safe intervals (Phillips and Likhachev, SIPP): the times at which the robot may stand at a
//! configuration while the bodies move, for the waiting planners.
//!
//! Same semantics as edge validation. In `Resolution` mode each body is checked at its own
//! resolution samples along its trajectory; a colliding sample makes the time from the sample
//! before it to the sample after it unsafe (nothing is checked between samples, so the robot is
//! not allowed to stand there at any time the nearest sample says it would be hit). In
//! `Certified` mode every instant is proven free or unsafe. A body's unsafe times are found once
//! over one traversal of its trajectory (local time), then repeated over world time by its
//! repeat mode (hold, back and forth, loop), up to a horizon: later times are unsafe.

use super::body::{robot_vs_body, DynScratch, Obstacles, ALL_LINKS};
use super::trajectory::{Repeat, Trajectory};
use crate::collision::{merge_spans, Bisection, Checker, Clearance, Step};
use std::collections::HashMap;
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};

/// What is known of one standing configuration: each body's unsafe local times, trajectory
/// segment by segment, found once and mapped to any time window after. Unsafe times are
/// resolved to `grain` seconds (see `Bisection::sweep`): finer than that a wait is not decided.
#[derive(Default)]
pub struct Standing {
    spans: HashMap<(u32, u32), Vec<(f64, f64)>>,
    pub grain: f64,
}

impl Standing {
    pub fn with_grain(grain: f64) -> Self {
        Standing { spans: HashMap::new(), grain }
    }
}

impl Obstacles {
    /// Times in [from, to] at which the robot standing at q meets some body (sorted, merged).
    pub fn unsafe_times(&self, checker: &Checker, q: &[f64], from: f64, to: f64, s: &mut DynScratch) -> Vec<(f64, f64)> {
        self.unsafe_times_known(checker, q, from, to, &mut Standing::default(), s)
    }

    /// `unsafe_times`, reusing (and adding to) what `known` holds for this configuration.
    pub fn unsafe_times_known(&self, checker: &Checker, q: &[f64], from: f64, to: f64, known: &mut Standing, s: &mut DynScratch) -> Vec<(f64, f64)> {
        s.place_robot(checker, q);
        let Some(rbox) = s.robot_boxes.iter().flatten().copied().reduce(|a, b| a.merged(&b)) else { return Vec::new() };
        let mut spans = Vec::new();
        for b in 0..self.bodies.len() {
            if !self.bodies[b].may_reach(from, to, &rbox) {
                continue;
            }
            let local = self.body_unsafe_local(checker, b, &rbox, from, to, known, s);
            // Past the time it is known to, a body is ignored (a span that starts before then
            // keeps it up to then).
            let until = self.bodies[b].until;
            spans.extend(to_world(&self.bodies[b].traj, &local, to.min(until)).into_iter().filter(|&(a, _)| a <= until).map(|(a, e)| (a, e.min(until))));
        }
        merge_spans(spans.into_iter().map(|(a, b)| (a.max(from), b.min(to))).filter(|(a, b)| a <= b).collect())
    }

    /// The maximal closed intervals of [from, to] at which the robot may stand at q (times
    /// outside the window count as unsafe).
    pub fn safe_intervals(&self, checker: &Checker, q: &[f64], from: f64, to: f64, s: &mut DynScratch) -> Vec<(f64, f64)> {
        self.safe_intervals_known(checker, q, from, to, &mut Standing::default(), s)
    }

    /// `safe_intervals`, reusing (and adding to) what `known` holds for this configuration.
    pub fn safe_intervals_known(&self, checker: &Checker, q: &[f64], from: f64, to: f64, known: &mut Standing, s: &mut DynScratch) -> Vec<(f64, f64)> {
        complement(&self.unsafe_times_known(checker, q, from, to, known, s), from, to)
    }

    /// Local trajectory times at which body b hits the robot placed in `s` (inside `rbox`),
    /// over the trajectory segments the body visits during [from, to].
    #[allow(clippy::too_many_arguments)]
    fn body_unsafe_local(&self, checker: &Checker, b: usize, rbox: &Aabb, from: f64, to: f64, known: &mut Standing, s: &mut DynScratch) -> Vec<(f64, f64)> {
        let body = &self.bodies[b];
        let tr = &body.traj;
        let hits = |s: &mut DynScratch| {
            s.checks += 1;
            robot_vs_body(checker, body, b, s, None, false, ALL_LINKS).0 == Clearance::Colliding
        };
        if tr.num_waypoints() == 1 {
            body.model.link_poses(tr.waypoint(0), &mut s.body_poses[b]);
            return if hits(s) { vec![(f64::NEG_INFINITY, f64::INFINITY)] } else { Vec::new() };
        }
        let mut out = Vec::new();
        let visited = tr.segment_ranges(from, to);
        for k in 0..tr.num_waypoints() - 1 {
            if !visited.iter().flatten().any(|&(lo, hi)| lo <= k && k <= hi) || !body.seg_boxes[k].intersects(rbox) {
                continue;
            }
            let spans = match known.spans.get(&(b as u32, k as u32)) {
                Some(spans) => spans.clone(),
                None => {
                    let spans = self.segment_unsafe(checker, b, k, known.grain, s);
                    known.spans.insert((b as u32, k as u32), spans.clone());
                    spans
                }
            };
            let (ta, tb) = (tr.times[k], tr.times[k + 1]);
            out.extend(spans.into_iter().map(|(x, y)| (ta + x.max(0.0) * (tb - ta), ta + y.min(1.0) * (tb - ta))));
        }
        merge_spans(out)
    }

    /// Fractions of trajectory segment k of body b during which it hits the robot placed in
    /// `s`.
    fn segment_unsafe(&self, checker: &Checker, b: usize, k: usize, grain: f64, s: &mut DynScratch) -> Vec<(f64, f64)> {
        let body = &self.bodies[b];
        let tr = &body.traj;
        let hits = |s: &mut DynScratch| {
            s.checks += 1;
            robot_vs_body(checker, body, b, s, None, false, ALL_LINKS).0 == Clearance::Colliding
        };
        let (wa, wb) = (tr.waypoint(k), tr.waypoint(k + 1));
        let dq: Vec<f64> = (0..wa.len()).map(|i| body.space.diff(i, wa[i], wb[i])).collect();
        let full: Vec<f64> = (0..body.model.links.len()).map(|l| body.model.link_displacement(l, &dq)).collect();
        let bis = Bisection::new(body.space.steps(wa, wb), checker.mode);
        let n = body.space.steps(wa, wb).max(1) as f64;
        let place = |f: f64, s: &mut DynScratch| {
            body.space.interpolate(wa, wb, f, &mut s.body_q[b]);
            body.model.link_poses(&s.body_q[b], &mut s.body_poses[b]);
        };
        let mut spans = Vec::new();
        for (f, span) in [(0.0, (0.0, 1.0 / n)), (1.0, (1.0 - 1.0 / n, 1.0))] {
            place(f, s);
            if hits(s) {
                spans.push(span);
            }
        }
        let duration = (tr.times[k + 1] - tr.times[k]).max(1e-300);
        spans.extend(bis.sweep(grain / duration, |mid, half| {
            place(mid, s);
            s.checks += 1;
            s.body_margins.clear();
            s.body_margins.extend(full.iter().map(|m| m * half));
            match robot_vs_body(checker, body, b, s, None, true, ALL_LINKS).0 {
                Clearance::Clear => Step::Proven,
                Clearance::Colliding => Step::Collides,
                Clearance::Near => Step::Split(()),
            }
        }));
        merge_spans(spans)
    }
}

/// World times in [0, horizon] at which a trajectory is at one of the local times `local`.
fn to_world(tr: &Trajectory, local: &[(f64, f64)], horizon: f64) -> Vec<(f64, f64)> {
    let (t0, t1) = (tr.times[0], *tr.times.last().unwrap());
    let span = t1 - t0;
    let mut out = Vec::new();
    for &(x, y) in local {
        if x <= t0 {
            out.push((f64::NEG_INFINITY, t0)); // before it starts, the body waits at t0
        }
        if span <= 0.0 {
            out.push((x, y));
            continue;
        }
        match tr.repeat {
            Repeat::Hold => out.push((x, if y >= t1 { f64::INFINITY } else { y })),
            Repeat::Loop => {
                let mut c = t0;
                while c <= horizon {
                    out.push((c + (x - t0), c + (y - t0)));
                    c += span;
                }
            }
            Repeat::PingPong => {
                let mut c = t0;
                while c <= horizon {
                    out.push((c + (x - t0), c + (y - t0)));
                    out.push((c + 2.0 * span - (y - t0), c + 2.0 * span - (x - t0)));
                    c += 2.0 * span;
                }
            }
        }
    }
    out
}

/// The closed intervals of [from, to] outside `unsafe_` (sorted, merged).
fn complement(unsafe_: &[(f64, f64)], from: f64, to: f64) -> Vec<(f64, f64)> {
    let horizon = to;
    let mut out = Vec::new();
    let mut t = from;
    for &(a, b) in unsafe_ {
        if a > t {
            out.push((t, a));
        }
        t = t.max(b);
    }
    if t < horizon {
        out.push((t, horizon));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::body::tests::zigzag;
    use super::*;
    use crate::collision::tests::room_checker;
    use crate::collision::ValidationMode;
    use crate::rng::Rng;

    /// Safe intervals agree with checking the robot against every body at every body sample
    /// time: no sample time inside a safe interval collides, and every colliding sample time
    /// lies in an unsafe span (resolution); certified intervals are never hit even between
    /// samples (a much finer walk).
    #[test]
    fn safe_intervals_match_brute_force() {
        for mode in [ValidationMode::Resolution, ValidationMode::Certified] {
            let c = room_checker().with_mode(mode);
            let obstacles = Obstacles { bodies: vec![zigzag(Repeat::PingPong), zigzag(Repeat::Loop), zigzag(Repeat::Hold)] };
            let mut s = obstacles.scratch(&c);
            let mut rng = Rng::new(51, 0);
            let horizon = 40.0;
            let mut seen = [0usize; 2];
            for _ in 0..30 {
                let q = [rng.range(-9.0, -1.0), rng.range(-7.0, 7.0), rng.range(-3.0, 3.0)];
                if !c.is_valid(&q, &mut s.robot) {
                    continue;
                }
                let safe = obstacles.safe_intervals(&c, &q, 0.0, horizon, &mut s);
                let unsafe_ = obstacles.unsafe_times(&c, &q, 0.0, horizon, &mut s);
                let steps = if mode == ValidationMode::Certified { 40_000 } else { 4000 };
                for k in 0..=steps {
                    let t = horizon * k as f64 / steps as f64;
                    let hit = (0..3).any(|b| obstacles.hits(&c, &q, t, b, &mut s));
                    let in_safe = safe.iter().any(|&(a, b)| a <= t && t <= b);
                    let in_unsafe = unsafe_.iter().any(|&(a, b)| a <= t && t <= b);
                    assert!(in_safe || in_unsafe, "t = {t} in neither");
                    if hit {
                        assert!(!in_safe || unsafe_.iter().any(|&(a, b)| (a - t).abs() < 1e-9 || (b - t).abs() < 1e-9), "{mode:?}: hit at t = {t} inside a safe interval {safe:?}");
                    }
                    seen[hit as usize] += 1;
                }
            }
            assert!(seen[0] > 1000 && seen[1] > 1000, "{seen:?}");
        }
    }

    #[test]
    fn world_times_follow_the_repeat_mode() {
        let t = |repeat| Trajectory::new(1, vec![0.0, 1.0], vec![1.0, 3.0], repeat, "b").unwrap();
        // Unsafe near local time 2.5 (on the way out) over a horizon of 12.
        let spans = to_world(&t(Repeat::PingPong), &[(2.4, 2.6)], 12.0);
        let expect = [(2.4, 2.6), (3.4, 3.6), (6.4, 6.6), (7.4, 7.6), (10.4, 10.6), (11.4, 11.6)];
        let got = merge_spans(spans);
        assert_eq!(got.len(), expect.len());
        for (g, e) in got.iter().zip(expect) {
            assert!((g.0 - e.0).abs() < 1e-12 && (g.1 - e.1).abs() < 1e-12, "{got:?}");
        }
        let lp: Vec<_> = merge_spans(to_world(&t(Repeat::Loop), &[(2.4, 2.6)], 7.0)).into_iter().filter(|s| s.0 <= 7.0).collect();
        assert_eq!(lp.len(), 3, "{lp:?}");
        assert!((lp[1].0 - 4.4).abs() < 1e-12);
        assert_eq!(merge_spans(to_world(&t(Repeat::Hold), &[(2.9, 3.0)], 7.0)), vec![(2.9, f64::INFINITY)]);
        assert_eq!(merge_spans(to_world(&t(Repeat::Hold), &[(1.0, 1.2)], 7.0)), vec![(f64::NEG_INFINITY, 1.2)]);
        assert_eq!(complement(&[(1.0, 2.0), (3.0, 9.0)], 0.0, 5.0), vec![(0.0, 1.0), (2.0, 3.0)]);
        assert_eq!(complement(&[(1.0, 2.0)], 1.5, 5.0), vec![(2.0, 5.0)]);
    }
}
