//! Replaying a timed path: the configuration at any time, for animations and viewers. Times
//! may repeat (an instantaneous change) and waypoints may repeat (the robot waits there); the
//! path holds its first configuration before its first time and its last after its last.

use crate::error::{CoreError, Result};
use crate::space::ConfigSpace;
use crate::timing::motion_over;

/// Configurations (flat, len(at) x dof) of the path `configs` (flat, n x dof) timed by `times`
/// (non-decreasing) at each time of `at`. Between waypoints the motion is the straight
/// C-space segment (angles the short way round); at a repeated time the later waypoint wins.
pub fn sample_timed_path(space: &ConfigSpace, configs: &[f64], times: &[f64], at: &[f64]) -> Result<Vec<f64>> {
    let dof = space.dof();
    check_timed_path(dof, configs, times)?;
    let n = times.len();
    let wp = |k: usize| &configs[k * dof..(k + 1) * dof];
    let mut out = vec![0.0; at.len() * dof];
    for (t, q) in at.iter().zip(out.chunks_exact_mut(dof.max(1))) {
        // First waypoint strictly after t; the segment runs from the one before it.
        let k = times.partition_point(|&x| x <= *t);
        if k == 0 || k == n {
            q.copy_from_slice(wp(if k == 0 { 0 } else { n - 1 }));
            continue;
        }
        let (ta, tb) = (times[k - 1], times[k]);
        let s = ((t - ta) / (tb - ta)).clamp(0.0, 1.0);
        space.interpolate(wp(k - 1), wp(k), s, q);
    }
    Ok(out)
}

/// Every configuration at the space's resolution along a timed path (waypoints `configs`,
/// arriving at `arrive[k]`, leaving at `depart[k]`), with its time: the motions between
/// departures and arrivals timed by the plan's rule (uniform speed, or rest to rest under
/// `acceleration`: `timing`), and the waits as the standing configuration repeated every
/// `wait_dt` seconds (and at the wait's end).
pub fn densify_timed(
    space: &ConfigSpace,
    configs: &[f64],
    arrive: &[f64],
    depart: &[f64],
    acceleration: Option<&[f64]>,
    wait_dt: f64,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let dof = space.dof();
    check_motion(space, configs, arrive, depart, acceleration)?;
    crate::error::require_positive("wait_dt", wait_dt)?;
    let n = arrive.len();
    let wp = |k: usize| &configs[k * dof..(k + 1) * dof];
    let (mut out, mut times) = (wp(0).to_vec(), vec![arrive[0]]);
    let mut q = vec![0.0; dof];
    for k in 0..n {
        // The wait at waypoint k.
        let waits = ((depart[k] - arrive[k]) / wait_dt).ceil() as usize;
        for j in 1..=waits {
            out.extend_from_slice(wp(k));
            times.push(arrive[k] + (depart[k] - arrive[k]) * j as f64 / waits as f64);
        }
        if k + 1 == n {
            break;
        }
        let steps = space.steps(wp(k), wp(k + 1));
        let motion = motion_over(acceleration, space, wp(k), wp(k + 1), arrive[k + 1] - depart[k]);
        for j in 1..=steps {
            let f = j as f64 / steps as f64;
            space.interpolate(wp(k), wp(k + 1), f, &mut q);
            out.extend_from_slice(&q);
            times.push(depart[k] + motion.time_at(f));
        }
    }
    Ok((out, times))
}

/// Configurations and velocities (flat, len(at) x dof each) of the timed path (waypoints
/// `configs`, arriving at `arrive[k]`, leaving at `depart[k]`) at each time of `at`, its
/// motions timed by the plan's rule (`acceleration`: None for uniform speed; see `timing`):
/// the standing configuration and velocity 0 while it waits, before its first time and after
/// its last; on a motion the point of its straight segment at the profile's fraction, with
/// the DOFs' velocities (the shortest way round for wrapping angles).
pub fn sample_motion(
    space: &ConfigSpace,
    configs: &[f64],
    arrive: &[f64],
    depart: &[f64],
    acceleration: Option<&[f64]>,
    at: &[f64],
) -> Result<(Vec<f64>, Vec<f64>)> {
    let dof = space.dof();
    check_motion(space, configs, arrive, depart, acceleration)?;
    let n = arrive.len();
    let wp = |k: usize| &configs[k * dof..(k + 1) * dof];
    let (mut pos, mut vel) = (vec![0.0; at.len() * dof], vec![0.0; at.len() * dof]);
    for (j, &t) in at.iter().enumerate() {
        let (q, v) = (&mut pos[j * dof..(j + 1) * dof], &mut vel[j * dof..(j + 1) * dof]);
        // The last waypoint reached by time t.
        let k = arrive.partition_point(|&a| a <= t).max(1) - 1;
        if t < arrive[0] || k + 1 == n || t <= depart[k] {
            q.copy_from_slice(wp(if t < arrive[0] { 0 } else { k }));
            continue;
        }
        let (a, b) = (wp(k), wp(k + 1));
        let motion = motion_over(acceleration, space, a, b, arrive[k + 1] - depart[k]);
        let tau = t - depart[k];
        space.interpolate(a, b, motion.fraction_at(tau), q);
        let rate = motion.rate_at(tau);
        for i in 0..dof {
            v[i] = space.diff(i, a[i], b[i]) * rate;
        }
    }
    Ok((pos, vel))
}

/// Per DOF, the largest |velocity| and |acceleration| over the motions of the timed path (the
/// acceleration of uniform motion is 0 between waypoints: its velocity jumps at them instead).
pub fn motion_peaks(space: &ConfigSpace, configs: &[f64], arrive: &[f64], depart: &[f64], acceleration: Option<&[f64]>) -> Result<(Vec<f64>, Vec<f64>)> {
    let dof = space.dof();
    check_motion(space, configs, arrive, depart, acceleration)?;
    let wp = |k: usize| &configs[k * dof..(k + 1) * dof];
    let (mut speed, mut accel) = (vec![0.0f64; dof], vec![0.0f64; dof]);
    for k in 0..arrive.len().saturating_sub(1) {
        let (a, b) = (wp(k), wp(k + 1));
        let (rate, alpha) = motion_over(acceleration, space, a, b, arrive[k + 1] - depart[k]).peaks();
        for i in 0..dof {
            let d = space.diff(i, a[i], b[i]).abs();
            if d > 0.0 {
                speed[i] = speed[i].max(if rate > 0.0 { d * rate } else { f64::INFINITY });
                accel[i] = accel[i].max(d * alpha);
            }
        }
    }
    Ok((speed, accel))
}

/// A timed path with departures and, when given, acceleration limits (one per DOF, each > 0):
/// errors name the field.
fn check_motion(space: &ConfigSpace, configs: &[f64], arrive: &[f64], depart: &[f64], acceleration: Option<&[f64]>) -> Result<()> {
    check_timed_path(space.dof(), configs, arrive)?;
    // A departure before its arrival, or NaN, is refused.
    if depart.len() != arrive.len() || depart.iter().zip(arrive).any(|(d, a)| d.partial_cmp(a).is_none_or(|o| o == std::cmp::Ordering::Less)) {
        return Err(CoreError::query("path.departures", depart.len(), "need one departure per waypoint, none before its arrival"));
    }
    if let Some(k) = (1..arrive.len()).find(|&k| arrive[k] < depart[k - 1]) {
        return Err(CoreError::query(format!("path.times[{k}]"), arrive[k], "a waypoint is reached before the previous one is left"));
    }
    if let Some(acc) = acceleration {
        crate::timing::check_acceleration(space.dof(), acc)?;
    }
    Ok(())
}

fn check_timed_path(dof: usize, configs: &[f64], times: &[f64]) -> Result<()> {
    if times.is_empty() || configs.len() != times.len() * dof {
        return Err(CoreError::query(
            "path",
            format!("{} values for {} times", configs.len(), times.len()),
            format!("need one configuration of {dof} values per time"),
        ));
    }
    if let Some(i) = times.iter().position(|t| !t.is_finite()) {
        return Err(CoreError::query(format!("path.times[{i}]"), times[i], "must be finite"));
    }
    if let Some(i) = times.windows(2).position(|w| w[1] < w[0]) {
        return Err(CoreError::query(format!("path.times[{}]", i + 1), times[i + 1], format!("times must not decrease (previous {})", times[i])));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::tests::room_checker;

    #[test]
    fn timed_densify_moves_and_waits() {
        let space = room_checker().space;
        let configs = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0];
        let (q, t) = densify_timed(&space, &configs, &[0.0, 2.0], &[0.5, 2.0], None, 0.2).unwrap();
        // A wait of 0.5 s in steps of at most 0.2 s (3 frames), then 1 unit at resolution 0.02.
        assert_eq!(t.len(), 1 + 3 + 50);
        assert_eq!(&q[..3], &q[9..12], "standing still while waiting");
        assert!((t[3] - 0.5).abs() < 1e-12 && (t[4] - (0.5 + 1.5 / 50.0)).abs() < 1e-12);
        assert!((t[t.len() - 1] - 2.0).abs() < 1e-12);
        assert!(densify_timed(&space, &configs, &[0.0, 2.0], &[0.5, 1.0], None, 0.2).is_err(), "leaving before arriving");
    }

    #[test]
    fn waits_jumps_and_ends() {
        let space = room_checker().space;
        // Move, wait at (2, 0), jump at t = 3 to (2, 5), then move on.
        let configs = [0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 2.0, 0.0, 0.0, 2.0, 5.0, 0.0, 4.0, 5.0, 0.0];
        let times = [0.0, 2.0, 3.0, 3.0, 5.0];
        let q = sample_timed_path(&space, &configs, &times, &[-1.0, 1.0, 2.5, 3.0, 4.0, 9.0]).unwrap();
        let xy: Vec<(f64, f64)> = q.chunks(3).map(|c| (c[0], c[1])).collect();
        assert_eq!(xy, vec![(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (2.0, 5.0), (3.0, 5.0), (4.0, 5.0)]);
        assert!(sample_timed_path(&space, &configs, &[0.0, 2.0, 1.0, 3.0, 5.0], &[0.0]).is_err());
        assert!(sample_timed_path(&space, &configs[..3], &times, &[0.0]).is_err());
    }

    #[test]
    fn angles_turn_the_short_way() {
        let space = room_checker().space;
        let q = sample_timed_path(&space, &[0.0, 0.0, 3.0, 0.0, 0.0, -3.0], &[0.0, 1.0], &[0.5]).unwrap();
        assert!((crate::space::wrap_diff(q[2], std::f64::consts::PI)).abs() < 1e-9);
    }
}
