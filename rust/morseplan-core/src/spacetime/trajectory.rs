//! Timed trajectories of moving bodies: waypoints in the body's own configuration space, linear
//! between them, repeated back and forth, in a loop or held at the end.

use crate::error::{CoreError, Result};
use crate::space::ConfigSpace;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Repeat {
    /// Stay at the last waypoint after the last time (and at the first before the first).
    Hold,
    /// Back and forth along the waypoints (the paper's obstacles).
    PingPong,
    /// Start over at the first waypoint after the last.
    Loop,
}

impl Repeat {
    pub const ALL: [Repeat; 3] = [Repeat::Hold, Repeat::PingPong, Repeat::Loop];
    /// Other spellings `parse` accepts.
    pub const ALIASES: [(&'static str, Repeat); 2] = [("ping-pong", Repeat::PingPong), ("back-and-forth", Repeat::PingPong)];

    pub fn name(self) -> &'static str {
        match self {
            Repeat::Hold => "hold",
            Repeat::PingPong => "pingpong",
            Repeat::Loop => "loop",
        }
    }

    pub fn parse(s: &str) -> Result<Self> {
        let named = Self::ALL.into_iter().find(|r| r.name() == s);
        named.or_else(|| Self::ALIASES.iter().find(|a| a.0 == s).map(|a| a.1)).ok_or_else(|| {
            let valid: Vec<&str> = Self::ALL.iter().map(|r| r.name()).chain(Self::ALIASES.iter().map(|a| a.0)).collect();
            CoreError::obstacle("repeat", s, format!("unknown repeat mode (valid: {})", valid.join(", ")))
        })
    }
}

/// Timed waypoints of a body, linear in configuration space between them.
#[derive(Clone, Debug)]
pub struct Trajectory {
    pub dof: usize,
    pub configs: Vec<f64>,
    pub times: Vec<f64>,
    pub repeat: Repeat,
}

impl Trajectory {
    pub fn new(dof: usize, configs: Vec<f64>, times: Vec<f64>, repeat: Repeat, field: &str) -> Result<Self> {
        if times.is_empty() || configs.len() != times.len() * dof {
            return Err(CoreError::obstacle(
                format!("{field}.waypoints"),
                format!("{} values for {} times", configs.len(), times.len()),
                format!("need one configuration of {dof} values per time"),
            ));
        }
        if let Some(i) = configs.iter().position(|x| !x.is_finite()) {
            return Err(CoreError::obstacle(format!("{field}.waypoints[{}]", i / dof), configs[i], "must be finite"));
        }
        for (i, w) in times.windows(2).enumerate() {
            // Not greater: equal, smaller or NaN.
            if w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater) {
                return Err(CoreError::obstacle(format!("{field}.times[{}]", i + 1), w[1], format!("times must increase strictly (previous {})", w[0])));
            }
        }
        if !times.iter().all(|t| t.is_finite()) {
            return Err(CoreError::obstacle(format!("{field}.times"), "non-finite", "times must be finite"));
        }
        Ok(Trajectory { dof, configs, times, repeat })
    }

    pub fn waypoint(&self, k: usize) -> &[f64] {
        &self.configs[k * self.dof..(k + 1) * self.dof]
    }
    pub fn num_waypoints(&self) -> usize {
        self.times.len()
    }
    /// Does the body jump during (t0, t1]? Only a loop that restarts at a different waypoint
    /// does; no speed bound holds across the jump.
    pub fn jumps_within(&self, t0: f64, t1: f64) -> bool {
        if self.repeat != Repeat::Loop || self.num_waypoints() < 2 {
            return false;
        }
        let span = self.last() - self.first();
        let cycle = |t: f64| ((t - self.first()).max(0.0) / span).floor() as i64;
        cycle(t0) != cycle(t1)
    }

    fn first(&self) -> f64 {
        self.times[0]
    }
    fn last(&self) -> f64 {
        *self.times.last().unwrap()
    }

    /// Trajectory time corresponding to world time t (after repetition).
    pub fn local_time(&self, t: f64) -> f64 {
        let (t0, t1) = (self.first(), self.last());
        let span = t1 - t0;
        if t <= t0 || span <= 0.0 {
            return t0;
        }
        match self.repeat {
            Repeat::Hold => t.min(t1),
            Repeat::Loop => t0 + (t - t0).rem_euclid(span),
            Repeat::PingPong => {
                let u = (t - t0).rem_euclid(2.0 * span);
                t0 + if u <= span { u } else { 2.0 * span - u }
            }
        }
    }

    /// Configuration at world time t.
    pub fn config_at(&self, space: &ConfigSpace, t: f64, out: &mut [f64]) {
        let lt = self.local_time(t);
        let n = self.num_waypoints();
        if n == 1 {
            out.copy_from_slice(self.waypoint(0));
            return;
        }
        let k = self.times.partition_point(|&x| x <= lt).clamp(1, n - 1) - 1;
        let (ta, tb) = (self.times[k], self.times[k + 1]);
        let s = ((lt - ta) / (tb - ta)).clamp(0.0, 1.0);
        space.interpolate(self.waypoint(k), self.waypoint(k + 1), s, out);
    }

    /// Does the trajectory jump when it starts over (a loop whose last waypoint is not its
    /// first)?
    pub fn restarts_with_a_jump(&self, space: &ConfigSpace) -> bool {
        let n = self.num_waypoints();
        self.repeat == Repeat::Loop && n >= 2 && space.distance(self.waypoint(0), self.waypoint(n - 1)) > 1e-12
    }

    /// Every waypoint the body passes during the world times (from, to), in order, as
    /// (world time, waypoint index); a waypoint it turns at (ping-pong) is passed once. A loop
    /// that restarts with a jump is followed up to its first restart after `from` only: the
    /// second value is the time the list stops at (`to`, or that restart).
    pub fn visits(&self, space: &ConfigSpace, from: f64, to: f64) -> (Vec<(f64, usize)>, f64) {
        let n = self.num_waypoints();
        let (t0, t1) = (self.first(), self.last());
        let span = t1 - t0;
        let mut out: Vec<(f64, usize)> = Vec::new();
        if n < 2 || span <= 0.0 || to.partial_cmp(&from) != Some(std::cmp::Ordering::Greater) {
            return (out, to);
        }
        let mut stop = to;
        let push = |out: &mut Vec<(f64, usize)>, t: f64, k: usize, stop: f64| {
            if t > from && t < stop && out.last().is_none_or(|&(last, _)| t > last) {
                out.push((t, k));
            }
        };
        match self.repeat {
            Repeat::Hold => (0..n).for_each(|k| push(&mut out, self.times[k], k, stop)),
            Repeat::PingPong | Repeat::Loop => {
                let period = if self.repeat == Repeat::PingPong { 2.0 * span } else { span };
                if self.restarts_with_a_jump(space) {
                    let c = ((from.max(t0) - t0) / period).floor() + 1.0;
                    stop = stop.min(t0 + c * period);
                }
                let first_cycle = ((from.max(t0) - t0) / period).floor() as i64;
                // Bounded: a window of many cycles of a very short trajectory is cut short.
                const MAX_VISITS: usize = 100_000;
                let mut c = first_cycle;
                'cycles: loop {
                    let base = t0 + c as f64 * period;
                    if base >= stop {
                        break;
                    }
                    for k in 0..n {
                        push(&mut out, base + (self.times[k] - t0), k, stop);
                    }
                    if self.repeat == Repeat::PingPong {
                        for k in (0..n - 1).rev() {
                            push(&mut out, base + 2.0 * span - (self.times[k] - t0), k, stop);
                        }
                    }
                    if out.len() > MAX_VISITS {
                        stop = out.last().unwrap().0;
                        break 'cycles;
                    }
                    c += 1;
                }
                if from < t0 {
                    // Before it starts the body waits at its first waypoint.
                    out.retain(|&(t, _)| t >= t0);
                }
            }
        }
        (out, stop)
    }

    /// The world time in [lo, hi] at which the body following this trajectory comes closest to
    /// configuration c (the earliest, on ties), and that distance: the body's progress along
    /// its trajectory as seen from an observation. Each piece between passed waypoints is
    /// projected on in the space's metric (angles the short way round).
    pub fn nearest_time(&self, space: &ConfigSpace, c: &[f64], lo: f64, hi: f64) -> (f64, f64) {
        let dof = self.dof;
        let mut a = vec![0.0; dof];
        self.config_at(space, lo, &mut a);
        let mut best = (lo, space.distance(&a, c));
        let (mut b, mut q) = (vec![0.0; dof], vec![0.0; dof]);
        let mut from = lo;
        // A loop that restarts with a jump is followed one traversal at a time.
        while from < hi {
            let (visits, stop) = self.visits(space, from, hi);
            self.config_at(space, from, &mut a);
            let mut ta = from;
            let ends = visits.iter().map(|&(t, k)| (t, Some(k))).chain(std::iter::once((stop, None)));
            for (tb, k) in ends {
                if tb.partial_cmp(&ta) != Some(std::cmp::Ordering::Greater) {
                    continue;
                }
                match k {
                    Some(k) => b.copy_from_slice(self.waypoint(k)),
                    None if stop < hi => b.copy_from_slice(self.waypoint(self.num_waypoints() - 1)),
                    None => self.config_at(space, tb, &mut b),
                }
                // Closest point of the straight piece a -> b to c: minimise |w (s d - e)|^2.
                let (mut num, mut den) = (0.0, 0.0);
                for i in 0..dof {
                    let w2 = space.weights[i] * space.weights[i];
                    let d = space.diff(i, a[i], b[i]);
                    let e = space.diff(i, a[i], c[i]);
                    num += w2 * d * e;
                    den += w2 * d * d;
                }
                let f = if den > 0.0 { (num / den).clamp(0.0, 1.0) } else { 0.0 };
                space.interpolate(&a, &b, f, &mut q);
                let dist = space.distance(&q, c);
                if dist < best.1 - 1e-12 {
                    best = (ta + f * (tb - ta), dist);
                }
                std::mem::swap(&mut a, &mut b);
                ta = tb;
            }
            from = stop;
        }
        best
    }

    /// Ranges of segment indices covering every local time visited during [t0, t1] (at most
    /// two; a fixed array so that the broad phase allocates nothing).
    pub(crate) fn segment_ranges(&self, t0: f64, t1: f64) -> [Option<(usize, usize)>; 2] {
        let n = self.num_waypoints();
        if n < 2 {
            return [None, None];
        }
        let last_seg = n - 2;
        let span = self.last() - self.first();
        let seg_of = |lt: f64| self.times.partition_point(|&x| x <= lt).clamp(1, n - 1) - 1;
        let (a, b) = (self.local_time(t0), self.local_time(t1));
        let (lo, hi) = (seg_of(a.min(b)), seg_of(a.max(b)));
        if self.repeat == Repeat::Hold || span <= 0.0 {
            return [Some((lo, hi)), None];
        }
        if t1 - t0 >= span {
            return [Some((0, last_seg)), None];
        }
        // Shorter than one traversal: at most one turn (ping-pong) or one restart (loop).
        let cycle = |t: f64| ((t - self.first()).max(0.0) / span).floor() as i64;
        let (c0, c1) = (cycle(t0), cycle(t1));
        if c0 == c1 {
            return [Some((lo, hi)), None];
        }
        match self.repeat {
            // a -> end, then start -> b.
            Repeat::Loop => [Some((seg_of(a), last_seg)), Some((0, seg_of(b)))],
            // Forward leg turning at the end (a, b both before it), or backward leg turning at
            // the start (a, b both after it).
            _ if c0 % 2 == 0 => [Some((lo, last_seg)), None],
            _ => [Some((0, hi)), None],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn traj(repeat: Repeat) -> Trajectory {
        let configs = vec![-6.0, -6.0, 0.0, -2.0, 4.0, 1.0, 5.0, -3.0, 2.5, 6.0, 6.0, -2.0];
        Trajectory::new(3, configs, vec![0.0, 3.0, 7.0, 9.0], repeat, "body").unwrap()
    }

    #[test]
    fn local_time_repeats() {
        let t = traj(Repeat::PingPong);
        assert_eq!(t.local_time(4.0), 4.0);
        assert!((t.local_time(10.0) - 8.0).abs() < 1e-12);
        assert!((t.local_time(19.0) - 1.0).abs() < 1e-12);
        let l = traj(Repeat::Loop);
        assert!((l.local_time(10.0) - 1.0).abs() < 1e-12);
        let h = traj(Repeat::Hold);
        assert_eq!(h.local_time(100.0), 9.0);
        assert_eq!(h.local_time(-1.0), 0.0);
    }

    #[test]
    fn bad_trajectories_are_obstacle_errors() {
        assert!(Trajectory::new(3, vec![0.0; 6], vec![1.0, 1.0], Repeat::Hold, "b").is_err());
        assert!(Trajectory::new(3, vec![0.0; 6], vec![2.0, 1.0], Repeat::Hold, "b").is_err());
        assert!(Trajectory::new(3, vec![0.0; 5], vec![0.0, 1.0], Repeat::Hold, "b").is_err());
        assert!(Trajectory::new(3, vec![f64::NAN, 0.0, 0.0], vec![0.0], Repeat::Hold, "b").is_err());
    }
}
