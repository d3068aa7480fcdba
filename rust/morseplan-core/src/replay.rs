//! Replaying a timed path: the configuration at any time, for animations and viewers. Times
//! may repeat (an instantaneous change) and waypoints may repeat (the robot waits there); the
//! path holds its first configuration before its first time and its last after its last.

use crate::error::{CoreError, Result};
use crate::space::ConfigSpace;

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

fn check_timed_path(dof: usize, configs: &[f64], times: &[f64]) -> Result<()> {
    if times.is_empty() || configs.len() != times.len() * dof {
        return Err(CoreError::query("path", format!("{} values for {} times", configs.len(), times.len()), format!("need one configuration of {dof} values per time")));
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
