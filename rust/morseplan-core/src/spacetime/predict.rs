//! Predictions of moving bodies from observations, for a robot executing its plan in closed
//! loop (`execution`): the body's given trajectory re-timed from where it is seen.
//!
//! A body is seen at configuration c at time t. Its *phase* is the time of its given trajectory
//! at which the trajectory comes closest to c, searched in a window the caller keeps (a body
//! moves on along its trajectory: the window starts at the last phase). The prediction is the
//! given trajectory from that phase on, at its given speed, starting from c itself: so a body
//! that is late, early, paused or off its path by a detour is predicted from where it is.

use super::body::MovingBody;
use super::trajectory::{Repeat, Trajectory};
use crate::error::{CoreError, Result};

impl MovingBody {
    /// The body's phase (a time of its trajectory) when seen at configuration `c`: the time in
    /// [lo, hi] at which its trajectory comes closest to c, with that distance.
    pub fn phase(&self, c: &[f64], lo: f64, hi: f64) -> (f64, f64) {
        self.traj.nearest_time(&self.space, c, lo, hi)
    }

    /// The body's trajectory re-timed from an observation: at `c` at time `t`, then every
    /// waypoint its trajectory passes after the phase `phase`, each `t - phase` later than the
    /// trajectory passes it, up to time `until` (the prediction's horizon, after which the
    /// body is unknown; a loop that restarts with a jump is predicted up to the restart).
    pub fn retimed(&self, c: &[f64], t: f64, phase: f64, until: f64) -> Result<MovingBody> {
        if c.len() != self.model.dof() || c.iter().any(|x| !x.is_finite()) {
            return Err(CoreError::obstacle(
                format!("observed '{}'", self.name),
                crate::error::fmt_config(c),
                format!("must be {} finite values", self.model.dof()),
            ));
        }
        if !(t.is_finite() && phase.is_finite() && until.is_finite() && until > t) {
            return Err(CoreError::obstacle(
                format!("prediction of '{}'", self.name),
                format!("t = {t}, phase = {phase}, until = {until}"),
                "need finite times with until > t",
            ));
        }
        let shift = t - phase;
        let (visits, stop) = self.traj.visits(&self.space, phase, until - shift);
        let dof = self.model.dof();
        let mut configs = c.to_vec();
        let mut times = vec![t];
        for &(tv, k) in &visits {
            if tv + shift > times.last().unwrap() + 1e-9 {
                configs.extend_from_slice(self.traj.waypoint(k));
                times.push(tv + shift);
            }
        }
        // Where the trajectory is at the horizon (or the restart it stops at).
        let end = stop + shift;
        if end > times.last().unwrap() + 1e-9 {
            let mut q = vec![0.0; dof];
            if stop < until - shift {
                // Stopped by a loop's restart: the body is at its last waypoint, about to jump.
                q.copy_from_slice(self.traj.waypoint(self.traj.num_waypoints() - 1));
            } else {
                self.traj.config_at(&self.space, stop, &mut q);
            }
            configs.extend_from_slice(&q);
            times.push(end);
        }
        let traj = Trajectory::new(dof, configs, times, Repeat::Hold, &format!("prediction of '{}'", self.name))?;
        Ok(MovingBody::new(self.name.clone(), self.model.clone(), self.space.clone(), traj)?.known_until(end.min(until)))
    }
}

#[cfg(test)]
mod tests {
    use super::super::body::tests::zigzag;
    use super::*;
    use crate::rng::Rng;

    /// Seen exactly where its trajectory puts it, a body is predicted to follow its trajectory:
    /// the phase is the time it was seen at and the prediction agrees with the trajectory
    /// everywhere up to the horizon, for every repeat mode.
    #[test]
    fn a_body_on_time_is_predicted_by_its_trajectory() {
        for repeat in [Repeat::PingPong, Repeat::Hold, Repeat::Loop] {
            let b = zigzag(repeat);
            let mut rng = Rng::new(3, 1);
            let mut c = vec![0.0; 3];
            let mut p = vec![0.0; 3];
            let mut q = vec![0.0; 3];
            for _ in 0..200 {
                let t = rng.range(0.0, 40.0);
                b.traj.config_at(&b.space, t, &mut c);
                let (phase, dist) = b.phase(&c, t - 0.5, t + 0.5);
                assert!(dist < 1e-9, "{repeat:?}: seen on its trajectory");
                b.traj.config_at(&b.space, phase, &mut q);
                assert!(b.space.distance(&q, &c) < 1e-9);
                let pred = b.retimed(&c, t, t, t + 15.0).unwrap();
                let restart = if b.traj.restarts_with_a_jump(&b.space) { 9.0 * ((t / 9.0).floor() + 1.0) } else { f64::INFINITY };
                assert!((pred.until - (t + 15.0).min(restart)).abs() < 1e-9, "{repeat:?}: {} at t = {t}", pred.until);
                for k in 0..=60 {
                    let tt = t + (pred.until - t) * k as f64 / 60.0;
                    pred.traj.config_at(&pred.space, tt, &mut p);
                    b.traj.config_at(&b.space, tt.min(restart - 1e-9), &mut q);
                    assert!(b.space.distance(&p, &q) < 1e-6, "{repeat:?}: t = {t}, at {tt}: {p:?} vs {q:?}");
                }
            }
        }
    }

    /// A body seen late (behind its schedule) and off its path is predicted from where it is,
    /// then along its trajectory with the lag it has.
    #[test]
    fn a_late_body_off_its_path_is_predicted_from_where_it_is() {
        let b = zigzag(Repeat::PingPong);
        let mut c = vec![0.0; 3];
        b.traj.config_at(&b.space, 4.0, &mut c);
        c[0] += 0.3; // a small detour
                     // Seen at t = 6 where the trajectory is at 4: two seconds late.
        let (phase, dist) = b.phase(&c, 3.0, 7.0);
        assert!((phase - 4.0).abs() < 0.3 && dist <= 0.3 + 1e-9, "{phase} {dist}");
        let pred = b.retimed(&c, 6.0, phase, 30.0).unwrap();
        let mut p = vec![0.0; 3];
        pred.traj.config_at(&pred.space, 6.0, &mut p);
        assert_eq!(p, c, "starts where it is seen");
        // It reaches the trajectory's next waypoint (at 7) late by the lag.
        pred.traj.config_at(&pred.space, 7.0 + 6.0 - phase, &mut p);
        assert!(b.space.distance(&p, b.traj.waypoint(2)) < 1e-9);
        assert!(pred.until == 30.0);
    }
}
