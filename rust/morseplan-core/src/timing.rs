//! How the robot moves along one straight motion in time: its timing rule.
//!
//! The paper's rule (and the default) is uniform: a motion of metric length L takes L / speed
//! seconds at constant velocity, and the robot reaches its speed at once. With acceleration
//! limits (DOF units per second squared, per DOF) every motion is *rest to rest*: it starts and
//! ends at velocity 0 and follows the fastest trapezoidal profile along its straight segment
//! that keeps every DOF within its acceleration limit and the metric speed within `speed` (so
//! every DOF within its velocity limit, as with uniform timing). Straight segments meeting at a
//! corner cannot be followed exactly without stopping there, so the geometry of a plan is the
//! same under both rules; only where the robot is at each instant differs, and every planner and
//! validator asks this module for that (docs/decisions.md, "Acceleration limits").
//!
//! A profile is a map between the fraction f in [0, 1] of the segment and the time tau since the
//! motion began: under acceleration `alpha` (fractions per second squared) up to the peak rate
//! `peak` (fractions per second), for `ramp` seconds, then at the peak rate, then braking
//! symmetrically.

use crate::error::{CoreError, Result};
use crate::space::ConfigSpace;
use std::sync::Arc;

/// Acceleration limits as a plan takes them: one per DOF (`values` of length `dof`, or one
/// value for every DOF), each > 0 (infinite: that DOF unlimited; at least one finite). Errors
/// name `acceleration` and the bad entry.
pub fn check_acceleration(dof: usize, values: &[f64]) -> Result<Arc<[f64]>> {
    let all: Vec<f64> = match values.len() {
        1 => vec![values[0]; dof],
        n if n == dof => values.to_vec(),
        n => return Err(CoreError::config("acceleration", format!("{n} values"), format!("must be one number or one per DOF ({dof})"))),
    };
    if let Some((i, v)) = all.iter().enumerate().find(|(_, v)| v.is_nan() || **v <= 0.0) {
        return Err(CoreError::config(format!("acceleration[{i}]"), v, "must be > 0 (DOF units per second squared; inf: unlimited)"));
    }
    if all.iter().all(|v| v.is_infinite()) {
        return Err(CoreError::config("acceleration", "inf for every DOF", "at least one DOF must have a finite limit (or give none: uniform timing)"));
    }
    Ok(all.into())
}

/// The timing rule of a plan: the robot's metric speed and, optionally, each DOF's
/// acceleration limit (infinite: that DOF unlimited).
#[derive(Clone, Copy, Debug)]
pub struct Timing<'a> {
    pub speed: f64,
    pub acceleration: Option<&'a [f64]>,
}

/// One straight motion's timing: how long it takes and where it is at each instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Profile {
    /// Constant velocity for `dur` seconds.
    Uniform { dur: f64 },
    /// From rest to rest in `dur` seconds: accelerating at `alpha` (fractions / s^2) for `ramp`
    /// seconds up to `peak` (fractions / s), cruising, then braking for `ramp` seconds.
    RestToRest { dur: f64, alpha: f64, peak: f64, ramp: f64 },
}

impl<'a> Timing<'a> {
    /// The paper's rule: constant velocity at `speed`.
    pub fn uniform(speed: f64) -> Timing<'static> {
        Timing { speed, acceleration: None }
    }

    /// Are motions rest to rest (acceleration limits given)?
    pub fn is_rest_to_rest(&self) -> bool {
        self.acceleration.is_some()
    }

    /// The fastest timing of the straight motion a -> b.
    pub fn profile(&self, space: &ConfigSpace, a: &[f64], b: &[f64]) -> Profile {
        let len = space.distance(a, b);
        let uniform = Profile::Uniform { dur: len / self.speed };
        let Some(alpha) = self.alpha(space, a, b) else { return uniform };
        if len <= 0.0 {
            return uniform;
        }
        let cruise = self.speed / len;
        if cruise * cruise >= alpha {
            // Never reaches the speed: accelerate for half the motion, brake for the other.
            let ramp = 1.0 / alpha.sqrt();
            Profile::RestToRest { dur: 2.0 * ramp, alpha, peak: alpha * ramp, ramp }
        } else {
            let ramp = cruise / alpha;
            Profile::RestToRest { dur: 1.0 / cruise + ramp, alpha, peak: cruise, ramp }
        }
    }

    /// How long the straight motion a -> b takes at the fastest.
    pub fn duration(&self, space: &ConfigSpace, a: &[f64], b: &[f64]) -> f64 {
        self.profile(space, a, b).dur()
    }

    /// The motion a -> b stretched to take `dur` seconds (at least its fastest duration: a
    /// shortcut or a search edge given the time window it must fill): uniform at the lower
    /// velocity, or rest to rest at the fastest profile's acceleration with a lower peak.
    pub fn over(&self, space: &ConfigSpace, a: &[f64], b: &[f64], dur: f64) -> Profile {
        motion_over(self.acceleration, space, a, b, dur)
    }

    /// A bound on the time a rest-to-rest motion takes beyond its length at `speed`, for
    /// motions whose every DOF moves at most its share of the length (|dq_i| <= L / w_i): the
    /// braking time speed / min_i (w_i a_i) of a motion that reaches the speed (0 for uniform
    /// timing). A planning horizon's allowance, not a motion's duration.
    pub fn ramp_overhead(&self, space: &ConfigSpace) -> f64 {
        let Some(acc) = self.acceleration else { return 0.0 };
        let m = acc.iter().zip(&space.weights).map(|(a, w)| a * w).fold(f64::INFINITY, f64::min);
        if m.is_finite() {
            self.speed / m
        } else {
            0.0
        }
    }

    fn alpha(&self, space: &ConfigSpace, a: &[f64], b: &[f64]) -> Option<f64> {
        self.acceleration.and_then(|acc| fraction_acceleration(acc, space, a, b))
    }
}

/// The straight motion a -> b taking `dur` seconds under `acceleration` (None: uniform):
/// `Timing::over`, which needs no speed. A timed path and its acceleration limits say
/// everything about where the robot is (replays, samples at a control rate).
pub fn motion_over(acceleration: Option<&[f64]>, space: &ConfigSpace, a: &[f64], b: &[f64], dur: f64) -> Profile {
    match acceleration.and_then(|acc| fraction_acceleration(acc, space, a, b)) {
        Some(alpha) if dur > 0.0 && space.distance(a, b) > 0.0 => Profile::rest_to_rest_over(alpha, dur),
        _ => Profile::Uniform { dur },
    }
}

/// The largest acceleration of the fraction of the motion a -> b that keeps every limited DOF
/// within its limit (None: no limited DOF moves, uniform timing).
fn fraction_acceleration(acc: &[f64], space: &ConfigSpace, a: &[f64], b: &[f64]) -> Option<f64> {
    let alpha = (0..a.len()).map(|i| acc[i] / space.diff(i, a[i], b[i]).abs()).fold(f64::INFINITY, f64::min);
    alpha.is_finite().then_some(alpha)
}

impl Profile {
    /// A motion with no time to take (a standing robot, or a zero-length segment).
    pub const INSTANT: Profile = Profile::Uniform { dur: 0.0 };

    /// Rest to rest in `dur` seconds at acceleration `alpha`: the smaller peak rate p with
    /// 1/p + p/alpha = dur (a triangle, p = sqrt(alpha), when dur is the fastest). A `dur`
    /// shorter than the fastest (rounding in a sum of durations) raises the acceleration just
    /// enough to fit. The root is taken as 2 / (dur (1 + sqrt(1 - 4 / (alpha dur^2)))), the
    /// form without cancellation or overflow: a limited DOF that barely moves makes alpha huge
    /// (the motion then nearly uniform, p -> 1 / dur).
    fn rest_to_rest_over(alpha: f64, dur: f64) -> Profile {
        let alpha = alpha.max(4.0 / (dur * dur));
        let x = (1.0 - 4.0 / (alpha * dur * dur)).max(0.0);
        let peak = 2.0 / (dur * (1.0 + x.sqrt()));
        Profile::RestToRest { dur, alpha, peak, ramp: peak / alpha }
    }

    /// Seconds the motion takes.
    pub fn dur(&self) -> f64 {
        match *self {
            Profile::Uniform { dur } | Profile::RestToRest { dur, .. } => dur,
        }
    }

    /// Seconds from the motion's start until it reaches fraction f (in [0, 1]).
    pub fn time_at(&self, f: f64) -> f64 {
        match *self {
            Profile::Uniform { dur } => dur * f,
            Profile::RestToRest { dur, alpha, peak, ramp } => {
                let ramp_f = 0.5 * peak * ramp;
                if f <= ramp_f {
                    (2.0 * f.max(0.0) / alpha).sqrt()
                } else if f < 1.0 - ramp_f {
                    ramp + (f - ramp_f) / peak
                } else {
                    dur - (2.0 * (1.0 - f).max(0.0) / alpha).sqrt()
                }
            }
        }
    }

    /// The fraction of the motion reached `tau` seconds after its start (clamped to [0, 1]).
    pub fn fraction_at(&self, tau: f64) -> f64 {
        match *self {
            Profile::Uniform { dur } => {
                if dur > 0.0 {
                    (tau / dur).clamp(0.0, 1.0)
                } else {
                    1.0
                }
            }
            Profile::RestToRest { dur, alpha, peak, ramp } => {
                let tau = tau.clamp(0.0, dur);
                if tau <= ramp {
                    0.5 * alpha * tau * tau
                } else if tau < dur - ramp {
                    0.5 * peak * ramp + peak * (tau - ramp)
                } else {
                    1.0 - 0.5 * alpha * (dur - tau) * (dur - tau)
                }
                .clamp(0.0, 1.0)
            }
        }
    }

    /// The rate of the fraction (per second) `tau` seconds after the start: a DOF moving by dq
    /// over the motion has velocity dq times this. At a motion's end it is 0 (rest to rest) or
    /// the constant rate (uniform).
    pub fn rate_at(&self, tau: f64) -> f64 {
        match *self {
            Profile::Uniform { dur } => {
                if dur > 0.0 {
                    1.0 / dur
                } else {
                    0.0
                }
            }
            Profile::RestToRest { dur, alpha, peak, ramp } => {
                let tau = tau.clamp(0.0, dur);
                if tau <= ramp {
                    alpha * tau
                } else if tau < dur - ramp {
                    peak
                } else {
                    alpha * (dur - tau)
                }
            }
        }
    }

    /// The largest rate of the fraction and the largest |acceleration| of it (0 for uniform
    /// motion, whose velocity jumps at its ends instead).
    pub fn peaks(&self) -> (f64, f64) {
        match *self {
            Profile::Uniform { dur } => (if dur > 0.0 { 1.0 / dur } else { 0.0 }, 0.0),
            Profile::RestToRest { alpha, peak, .. } => (peak, alpha),
        }
    }

    /// The longest time either side of the fraction `mid` that the motion takes to cover
    /// `half` of it: how long the bodies may move while the robot sweeps [mid - half, mid +
    /// half] (the two sides differ where the motion speeds up or slows down).
    pub fn span_around(&self, mid: f64, half: f64) -> f64 {
        match *self {
            Profile::Uniform { dur } => dur * half,
            _ => {
                let t = self.time_at(mid);
                (t - self.time_at((mid - half).max(0.0))).max(self.time_at((mid + half).min(1.0)) - t)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::space::{ConfigSpace, DofKind};

    fn plane() -> ConfigSpace {
        ConfigSpace { kinds: vec![DofKind::Linear; 2], lower: vec![-10.0; 2], upper: vec![10.0; 2], weights: vec![1.0; 2], resolution: vec![0.01; 2] }
    }

    /// Time and fraction are inverse maps, the fraction never decreases, and the ends are
    /// reached at 0 and at the duration.
    fn assert_consistent(p: &Profile) {
        let dur = p.dur();
        if dur == 0.0 {
            return; // a motion of no length: nothing to map
        }
        assert!(p.fraction_at(0.0).abs() < 1e-12 && (p.fraction_at(dur) - 1.0).abs() < 1e-12, "{p:?}");
        let mut last = 0.0;
        for k in 0..=200 {
            let f = k as f64 / 200.0;
            let t = p.time_at(f);
            assert!(t >= last - 1e-12 && t <= dur + 1e-12, "{p:?}: time {t} at {f}");
            assert!((p.fraction_at(t) - f).abs() < 1e-9, "{p:?}: fraction {} at time {t}, expected {f}", p.fraction_at(t));
            last = t;
        }
    }

    #[test]
    fn rest_to_rest_keeps_every_dof_within_its_limits() {
        let space = plane();
        let acc = [2.0, 0.5];
        let timing = Timing { speed: 1.5, acceleration: Some(&acc) };
        for (a, b) in [([0.0, 0.0], [0.1, 0.0]), ([0.0, 0.0], [6.0, 1.0]), ([1.0, 1.0], [-2.0, 3.0]), ([0.0, 0.0], [0.0, 0.0])] {
            let p = timing.profile(&space, &a, &b);
            assert_consistent(&p);
            let (peak, alpha) = p.peaks();
            let len = space.distance(&a, &b);
            assert!(peak * len <= timing.speed * (1.0 + 1e-12), "{p:?}: metric speed {} above {}", peak * len, timing.speed);
            for i in 0..2 {
                assert!(alpha * (b[i] - a[i]).abs() <= acc[i] * (1.0 + 1e-12), "{p:?}: DOF {i} accelerates above its limit");
            }
            // Slower than the same motion at uniform speed, never faster.
            assert!(p.dur() >= len / timing.speed - 1e-12);
            if len == 0.0 {
                continue;
            }
            // Stretched to a longer time: still consistent, the same acceleration at most.
            let longer = timing.over(&space, &a, &b, 1.7 * p.dur() + 0.1);
            assert_consistent(&longer);
            assert!(longer.peaks().1 <= alpha * (1.0 + 1e-12) && longer.peaks().0 <= peak * (1.0 + 1e-12));
        }
    }

    #[test]
    fn the_fastest_profile_is_what_stretching_to_its_own_duration_gives() {
        let space = plane();
        let acc = [1.0, 1.0];
        let timing = Timing { speed: 2.0, acceleration: Some(&acc) };
        for b in [[0.3, 0.0], [5.0, 5.0]] {
            let p = timing.profile(&space, &[0.0, 0.0], &b);
            let q = timing.over(&space, &[0.0, 0.0], &b, p.dur());
            for k in 0..=20 {
                let t = p.dur() * k as f64 / 20.0;
                assert!((p.fraction_at(t) - q.fraction_at(t)).abs() < 1e-9, "{p:?} vs {q:?} at {t}");
            }
        }
    }

    /// Huge accelerations (a limited DOF that barely moves, or large limits) give the nearly
    /// uniform motion they should: the fraction stays continuous and within [0, 1], the peak
    /// rate at most what uniform motion over the same time would need plus the ramps, no NaN.
    #[test]
    fn huge_accelerations_stay_exact() {
        for alpha in [1e3, 1e8, 1e12, 1e15, 1e100, 1e300] {
            for dur in [1e-3, 0.37, 12.0, 1e4] {
                let p = Profile::rest_to_rest_over(alpha, dur);
                assert_consistent(&p);
                let (peak, a) = p.peaks();
                assert!(peak.is_finite() && a.is_finite() && peak * dur >= 1.0 - 1e-12 && peak * dur <= 2.0 + 1e-12, "{p:?}");
                // Continuity: no jump between neighbouring instants.
                let mut last = 0.0;
                for k in 1..=10_000 {
                    let f = p.fraction_at(dur * k as f64 / 10_000.0);
                    assert!(f >= last - 1e-12 && f - last <= 2.0 / 10_000.0 + 1e-9, "{p:?}: jump {} at {k}", f - last);
                    last = f;
                }
            }
        }
    }

    #[test]
    fn uniform_timing_is_the_papers() {
        let space = plane();
        let p = Timing::uniform(2.0).profile(&space, &[0.0, 0.0], &[3.0, 4.0]);
        assert_eq!(p, Profile::Uniform { dur: 2.5 });
        assert_eq!(p.time_at(0.4), 2.5 * 0.4);
        assert_eq!(p.span_around(0.5, 0.25), 2.5 * 0.25);
        // An unlimited DOF that alone moves: no limit binds, uniform.
        let acc = [f64::INFINITY, 1.0];
        assert_eq!(Timing { speed: 2.0, acceleration: Some(&acc) }.profile(&space, &[0.0, 0.0], &[3.0, 0.0]), Profile::Uniform { dur: 1.5 });
    }
}
