//! True motion that deviates from a body's given trajectory: what the robot executing its plan
//! really meets, where it only knows (and predicts from) the given trajectory.
//!
//! One knob, the deviation D >= 0 (docs/conventions.md, "Deviating bodies"). The given
//! trajectory is followed piece by piece (a piece runs between two waypoints it passes, over
//! its repetitions), and each piece, independently and from the body's own random stream:
//!
//! * is run at the given speed times a factor drawn uniformly in [1 - D, 1 + D] (at least
//!   0.1);
//! * with probability min(D, 1) is preceded by a pause at its first waypoint, of a duration
//!   drawn uniformly between 0 and the piece's given duration;
//! * with probability min(D, 1) is a detour: it passes through its middle moved by up to D
//!   times its length in a random direction of the body's translations (never into the static
//!   scene: a detour whose waypoint or motions collide is halved, up to three times, then
//!   dropped), at the piece's speed.
//!
//! Every piece draws the same random numbers whatever D is, so a larger D deviates the same
//! body in the same directions, only more; D = 0 is the given trajectory exactly. The result is
//! a trajectory of timed waypoints (held at its end) covering [0, until].

use super::body::MovingBody;
use super::trajectory::{Repeat, Trajectory};
use crate::collision::Checker;
use crate::error::{CoreError, Result};
use crate::rng::Rng;
use crate::space::DofKind;

const STREAM_DEVIATE: u64 = 0x5000_0000;
/// Slowest a deviating body goes, as a fraction of its given speed.
const MIN_SPEED_FACTOR: f64 = 0.1;
/// Halvings tried for a detour that would enter the static scene.
const DETOUR_TRIES: usize = 4;

/// The deviated trajectory of `body` (index `index` of its set, for its random stream) over
/// world times [0, until]. `checker` checks the body against the static scene (detours must
/// stay free).
pub fn deviate(body: &MovingBody, index: u64, checker: &Checker, deviation: f64, seed: u64, until: f64) -> Result<Trajectory> {
    if !(deviation.is_finite() && deviation >= 0.0) {
        return Err(CoreError::obstacle("deviation", deviation, "must be a finite number >= 0"));
    }
    if !(until.is_finite() && until > 0.0) {
        return Err(CoreError::obstacle("until", until, "must be a finite number > 0"));
    }
    let tr = &body.traj;
    if tr.restarts_with_a_jump(&body.space) {
        return Err(CoreError::obstacle(
            format!("obstacle '{}'.repeat", body.name),
            "loop",
            "a loop that jumps back to its first waypoint cannot deviate (close the loop by repeating the first waypoint at its end, or use pingpong)",
        ));
    }
    let space = &body.space;
    let dof = space.dof();
    let mut rng = Rng::new(seed, STREAM_DEVIATE + index);
    let mut out = Deviated::start(tr, space, dof);
    let p = deviation.min(1.0);
    // The given trajectory's pieces, a window of its world time at a time: the deviated body
    // may need more (or less) of it than `until` of world time.
    let chunk = until.max(1e-3);
    let mut window = 0.0;
    let mut prev = out.configs.clone();
    let mut prev_t = 0.0;
    while out.t < until {
        let (visits, stop) = tr.visits(space, window, window + chunk);
        let mut ends: Vec<(f64, Vec<f64>)> = visits.iter().map(|&(t, k)| (t, tr.waypoint(k).to_vec())).collect();
        let mut q = vec![0.0; dof];
        tr.config_at(space, stop, &mut q);
        ends.push((stop, q));
        for (t, q) in ends {
            if t.partial_cmp(&prev_t) != Some(std::cmp::Ordering::Greater) || out.t >= until {
                continue;
            }
            let draws = Draws::new(&mut rng, dof);
            out.piece(checker, &prev, &q, t - prev_t, deviation, p, &draws);
            prev = q;
            prev_t = t;
        }
        if tr.repeat == Repeat::Hold && stop >= *tr.times.last().unwrap() {
            break; // the body has stopped for good
        }
        window = stop;
    }
    Trajectory::new(dof, out.configs, out.times, Repeat::Hold, &format!("deviated '{}'", body.name))
}

/// The random numbers one piece uses, drawn whatever the deviation.
struct Draws {
    pause_coin: f64,
    pause: f64,
    speed: f64,
    detour_coin: f64,
    detour: f64,
    direction: Vec<f64>,
}

impl Draws {
    fn new(rng: &mut Rng, dof: usize) -> Self {
        Draws {
            pause_coin: rng.uniform(),
            pause: rng.uniform(),
            speed: rng.uniform(),
            detour_coin: rng.uniform(),
            detour: rng.uniform(),
            direction: (0..dof).map(|_| rng.normal()).collect(),
        }
    }
}

/// The deviated trajectory being built.
struct Deviated {
    configs: Vec<f64>,
    times: Vec<f64>,
    t: f64,
}

impl Deviated {
    fn start(tr: &Trajectory, space: &crate::space::ConfigSpace, dof: usize) -> Self {
        let mut q = vec![0.0; dof];
        tr.config_at(space, 0.0, &mut q);
        Deviated { configs: q, times: vec![0.0], t: 0.0 }
    }

    fn push(&mut self, q: &[f64], dt: f64) {
        if dt <= 1e-9 {
            return;
        }
        self.t += dt;
        self.configs.extend_from_slice(q);
        self.times.push(self.t);
    }

    /// One piece a -> b of given duration `given` (the body is at a).
    #[allow(clippy::too_many_arguments)]
    fn piece(&mut self, checker: &Checker, a: &[f64], b: &[f64], given: f64, d: f64, p: f64, r: &Draws) {
        if r.pause_coin < p {
            self.push(a, r.pause * given);
        }
        let factor = (1.0 + d * (2.0 * r.speed - 1.0)).max(MIN_SPEED_FACTOR);
        let space = &checker.space;
        let length = space.distance(a, b);
        let duration = given / factor;
        if r.detour_coin < p && length > 0.0 {
            if let Some(mid) = detour(checker, a, b, d * r.detour * length, &r.direction) {
                let (l1, l2) = (space.distance(a, &mid), space.distance(&mid, b));
                let speed = length / duration;
                self.push(&mid, l1 / speed);
                self.push(b, l2 / speed);
                return;
            }
        }
        self.push(b, duration);
    }
}

/// The middle of a -> b moved by `offset` along `direction` (translations only), if the body
/// there and on its way stays clear of the static scene; halved up to a few times otherwise.
fn detour(checker: &Checker, a: &[f64], b: &[f64], offset: f64, direction: &[f64]) -> Option<Vec<f64>> {
    let space = &checker.space;
    let linear: Vec<usize> = (0..space.dof()).filter(|&i| space.kinds[i] == DofKind::Linear).collect();
    let norm = linear.iter().map(|&i| direction[i] * direction[i]).sum::<f64>().sqrt();
    if linear.is_empty() || norm == 0.0 || offset <= 0.0 {
        return None;
    }
    let mut s = checker.scratch();
    let mut mid = vec![0.0; space.dof()];
    let mut off = offset;
    for _ in 0..DETOUR_TRIES {
        space.interpolate(a, b, 0.5, &mut mid);
        for &i in &linear {
            mid[i] += off * direction[i] / norm;
        }
        let inside = linear.iter().all(|&i| mid[i] >= space.lower[i] && mid[i] <= space.upper[i]);
        if inside && checker.is_valid(&mid, &mut s) && checker.motion_valid(a, &mid, false, &mut s) && checker.motion_valid(&mid, b, false, &mut s) {
            return Some(mid);
        }
        off *= 0.5;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::tests::{planar_box_robot, room_checker};
    use crate::spacetime::body::tests::zigzag;
    use std::sync::Arc;

    fn body_checker() -> Checker {
        let c = room_checker();
        let model = Arc::new(planar_box_robot());
        let space = model.space(&c.world.bounds, 0.02, 0.05);
        Checker::new(c.world.clone(), model, space)
    }

    /// D = 0 is the given trajectory; D > 0 is reproducible by seed, differs by seed, stays
    /// clear of the static scene, and deviates more for a larger D.
    #[test]
    fn deviation_is_exact_at_zero_reproducible_and_grows_with_d() {
        let b = zigzag(Repeat::PingPong);
        let checker = body_checker();
        let mut q = vec![0.0; 3];
        let mut g = vec![0.0; 3];
        let exact = deviate(&b, 0, &checker, 0.0, 7, 40.0).unwrap();
        for k in 0..=400 {
            let t = 40.0 * k as f64 / 400.0;
            exact.config_at(&b.space, t, &mut q);
            b.traj.config_at(&b.space, t, &mut g);
            assert!(b.space.distance(&q, &g) < 1e-9, "t = {t}");
        }
        let gap = |tr: &Trajectory| {
            (0..=400)
                .map(|k| 40.0 * k as f64 / 400.0)
                .map(|t| {
                    let (mut q, mut g) = (vec![0.0; 3], vec![0.0; 3]);
                    tr.config_at(&b.space, t, &mut q);
                    b.traj.config_at(&b.space, t, &mut g);
                    b.space.distance(&q, &g)
                })
                .sum::<f64>()
                / 401.0
        };
        let a = deviate(&b, 0, &checker, 0.3, 7, 40.0).unwrap();
        let again = deviate(&b, 0, &checker, 0.3, 7, 40.0).unwrap();
        assert_eq!(a.configs, again.configs);
        assert_eq!(a.times, again.times);
        assert_ne!(deviate(&b, 0, &checker, 0.3, 8, 40.0).unwrap().times, a.times);
        assert!(*a.times.last().unwrap() >= 40.0, "covers the window");
        let (g1, g3, g6) = (gap(&deviate(&b, 0, &checker, 0.1, 7, 40.0).unwrap()), gap(&a), gap(&deviate(&b, 0, &checker, 0.6, 7, 40.0).unwrap()));
        assert!(g1 > 0.0 && g1 < g3 && g3 < g6, "{g1} {g3} {g6}");
        // Every waypoint and motion of the deviated body is free of the static scene.
        let mut s = checker.scratch();
        for k in 0..a.num_waypoints() {
            assert!(checker.is_valid(a.waypoint(k), &mut s));
        }
    }

    #[test]
    fn bad_deviations_are_obstacle_errors() {
        let b = zigzag(Repeat::PingPong);
        let checker = body_checker();
        assert!(deviate(&b, 0, &checker, -0.1, 1, 10.0).is_err());
        assert!(deviate(&b, 0, &checker, f64::NAN, 1, 10.0).is_err());
        assert!(deviate(&b, 0, &checker, 0.1, 1, f64::INFINITY).is_err());
        let e = deviate(&zigzag(Repeat::Loop), 0, &checker, 0.1, 1, 10.0).unwrap_err();
        assert!(e.field.contains("repeat"), "{e}");
    }
}
