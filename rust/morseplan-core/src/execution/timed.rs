//! Timed motions as configurations: where the robot is at any time, the part of a motion
//! between two times, and checks of a motion against moving bodies (its first conflict, and
//! every contact with the bodies that really move).

use crate::collision::Checker;
use crate::error::{CoreError, Result};
use crate::space::ConfigSpace;
use crate::spacetime::{DynScratch, Obstacles};
use crate::timing::Profile;

/// The robot reaches waypoint k at `arrive[k]`, stands there until `depart[k]`, then moves
/// along the straight segment to waypoint k + 1 at constant speed (uniform timing: the closed
/// loop and the online planner take no acceleration limits).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TimedPath {
    pub dof: usize,
    pub configs: Vec<f64>,
    pub arrive: Vec<f64>,
    pub depart: Vec<f64>,
}

/// Where the robot is on a timed path at some time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Where {
    /// At waypoint k (arrived, not yet left).
    At(usize),
    /// Between waypoints k and k + 1, at this fraction of the segment.
    Moving(usize, f64),
}

impl TimedPath {
    pub fn new(dof: usize, configs: Vec<f64>, arrive: Vec<f64>, depart: Vec<f64>) -> Result<Self> {
        let n = arrive.len();
        if n == 0 || configs.len() != n * dof || depart.len() != n {
            return Err(CoreError::query(
                "path",
                format!("{} values, {} arrivals, {} departures", configs.len(), n, depart.len()),
                format!("need one configuration of {dof} values, one arrival and one departure per waypoint"),
            ));
        }
        for k in 0..n {
            let next_ok = k + 1 == n || arrive[k + 1] >= depart[k];
            if !(arrive[k].is_finite() && depart[k].is_finite() && depart[k] >= arrive[k] && next_ok) {
                return Err(CoreError::query(
                    format!("path.times[{k}]"),
                    format!("arrive {}, depart {}", arrive[k], depart[k]),
                    "times must be finite and never decrease (arrive <= depart <= next arrival)",
                ));
            }
        }
        Ok(TimedPath { dof, configs, arrive, depart })
    }

    pub fn len(&self) -> usize {
        self.arrive.len()
    }
    pub fn is_empty(&self) -> bool {
        self.arrive.is_empty()
    }
    pub fn waypoint(&self, k: usize) -> &[f64] {
        &self.configs[k * self.dof..(k + 1) * self.dof]
    }
    pub fn start_time(&self) -> f64 {
        self.arrive[0]
    }
    pub fn end_time(&self) -> f64 {
        *self.depart.last().unwrap()
    }
    /// When the robot reaches the last waypoint.
    pub fn arrival(&self) -> f64 {
        *self.arrive.last().unwrap()
    }

    /// Where the robot is at time t (clamped to the path's times).
    pub fn locate(&self, t: f64) -> Where {
        let n = self.len();
        // The last waypoint reached by time t.
        let k = self.arrive.partition_point(|&a| a <= t).max(1) - 1;
        if k + 1 == n || t <= self.depart[k] {
            Where::At(k)
        } else {
            let span = self.arrive[k + 1] - self.depart[k];
            Where::Moving(k, if span > 0.0 { ((t - self.depart[k]) / span).clamp(0.0, 1.0) } else { 1.0 })
        }
    }

    /// The configuration at time t.
    pub fn config_at(&self, space: &ConfigSpace, t: f64, out: &mut [f64]) {
        match self.locate(t) {
            Where::At(k) => out.copy_from_slice(self.waypoint(k)),
            Where::Moving(k, f) => space.interpolate(self.waypoint(k), self.waypoint(k + 1), f, out),
        }
    }

    /// The motion between times t0 <= t1 (clamped to the path's times): the configuration at
    /// t0, the waypoints reached in between, the configuration at t1.
    pub fn slice(&self, space: &ConfigSpace, t0: f64, t1: f64) -> TimedPath {
        let (t0, t1) = (t0.max(self.start_time()), t1.min(self.end_time()).max(t0.max(self.start_time())));
        let mut q = vec![0.0; self.dof];
        self.config_at(space, t0, &mut q);
        let mut out = TimedPath { dof: self.dof, configs: q.clone(), arrive: vec![t0], depart: vec![t0] };
        let k0 = match self.locate(t0) {
            Where::At(k) => {
                out.depart[0] = self.depart[k].min(t1);
                k + 1
            }
            Where::Moving(k, _) => k + 1,
        };
        for k in k0..self.len() {
            if self.arrive[k] > t1 {
                break;
            }
            out.configs.extend_from_slice(self.waypoint(k));
            out.arrive.push(self.arrive[k]);
            out.depart.push(self.depart[k].min(t1));
        }
        if *out.depart.last().unwrap() < t1 {
            self.config_at(space, t1, &mut q);
            out.configs.extend_from_slice(&q);
            out.arrive.push(t1);
            out.depart.push(t1);
        }
        out
    }

    /// This motion followed by `next`, which starts where and when it ends (a wait there is
    /// merged into one waypoint).
    pub fn append(&mut self, next: &TimedPath) {
        if self.is_empty() {
            *self = next.clone();
            return;
        }
        let last = self.len() - 1;
        self.depart[last] = self.depart[last].max(next.depart[0]);
        self.configs.extend_from_slice(&next.configs[self.dof..]);
        self.arrive.extend_from_slice(&next.arrive[1..]);
        self.depart.extend_from_slice(&next.depart[1..]);
    }
}

impl Obstacles {
    /// The first time at which the robot following `path` meets a body (None: never): the start
    /// of the first wait or motion found to collide. Waits use the safe-interval test, motions
    /// the space-time validation of edges, in the checker's mode.
    pub fn first_conflict(&self, checker: &Checker, path: &TimedPath, s: &mut DynScratch) -> Option<f64> {
        for k in 0..path.len() {
            let q = path.waypoint(k);
            let (a, d) = (path.arrive[k], path.depart[k]);
            if d > a {
                if let Some(&(t, _)) = self.unsafe_times(checker, q, a, d, s).first() {
                    return Some(t.max(a));
                }
            } else if k == 0 && self.hits_any(checker, q, a, s).is_some() {
                return Some(a);
            }
            if k + 1 < path.len() {
                let b = path.waypoint(k + 1);
                if !self.edge_valid(checker, q, b, d, Profile::Uniform { dur: path.arrive[k + 1] - d }, k == 0, s) {
                    return Some(d);
                }
            }
        }
        None
    }

    /// Every contact of the robot following `path` with a body: which body, from when to when,
    /// found by testing the configurations at a quarter of the space's resolution (and waits
    /// every `dt` seconds) on the parts of the motion that the validation finds colliding. A
    /// collision the validation proves but no sample meets (a graze between samples) is
    /// reported over its whole part of the motion, with no body.
    pub fn contacts(&self, checker: &Checker, path: &TimedPath, dt: f64, s: &mut DynScratch) -> Vec<Contact> {
        let mut out: Vec<Contact> = Vec::new();
        let mut q = vec![0.0; path.dof];
        let note = |body: Option<usize>, t0: f64, t1: f64, out: &mut Vec<Contact>| match out.iter_mut().rev().find(|c| c.body == body && t0 <= c.t1 + 1e-9) {
            Some(c) => c.t1 = c.t1.max(t1),
            None => out.push(Contact { body, t0, t1 }),
        };
        for k in 0..path.len() {
            let piece = self.piece(path, k);
            let Some(_) = self.first_conflict(checker, &piece, s) else { continue };
            // Samples of this part of the motion: (configuration, time).
            let (a, d) = (path.arrive[k], path.depart[k]);
            let mut samples: Vec<(Vec<f64>, f64)> = Vec::new();
            let waits = ((d - a) / dt).ceil() as usize;
            for j in 0..=waits {
                samples.push((path.waypoint(k).to_vec(), a + (d - a) * j as f64 / waits.max(1) as f64));
            }
            if k + 1 < path.len() {
                let (qa, qb, tb) = (path.waypoint(k), path.waypoint(k + 1), path.arrive[k + 1]);
                let steps = 4 * checker.space.steps(qa, qb);
                for j in 1..=steps {
                    let f = j as f64 / steps as f64;
                    checker.space.interpolate(qa, qb, f, &mut q);
                    samples.push((q.clone(), d + f * (tb - d)));
                }
            }
            let found = out.len();
            let mut prev_t = samples[0].1;
            for (q, t) in &samples {
                if let Some(b) = self.hits_any(checker, q, *t, s) {
                    note(Some(b), prev_t.min(*t), *t, &mut out);
                }
                prev_t = *t;
            }
            if out.len() == found && !out.iter().any(|c| c.t1 >= a) {
                let end = if k + 1 < path.len() { path.arrive[k + 1] } else { d };
                note(None, a, end, &mut out);
            }
        }
        out
    }

    /// Waypoint k of `path` with its wait and the motion to the next one, as a path of its own.
    fn piece(&self, path: &TimedPath, k: usize) -> TimedPath {
        let mut p = TimedPath { dof: path.dof, configs: path.waypoint(k).to_vec(), arrive: vec![path.arrive[k]], depart: vec![path.depart[k]] };
        if k + 1 < path.len() {
            p.configs.extend_from_slice(path.waypoint(k + 1));
            p.arrive.push(path.arrive[k + 1]);
            p.depart.push(path.arrive[k + 1]);
        }
        p
    }
}

/// The robot touching a moving body: `body` (None: a graze the samples did not place) from
/// `t0` to `t1`.
#[derive(Clone, Debug, PartialEq)]
pub struct Contact {
    pub body: Option<usize>,
    pub t0: f64,
    pub t1: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::tests::room_checker;

    fn path() -> TimedPath {
        // (0,0) at 0, waits until 1, moves to (2,0) by 3, moves on to (2,2) by 5.
        TimedPath::new(3, vec![0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 2.0, 2.0, 0.0], vec![0.0, 3.0, 5.0], vec![1.0, 3.0, 5.0]).unwrap()
    }

    #[test]
    fn locate_and_slice_follow_the_timing() {
        let p = path();
        let space = room_checker().space;
        assert_eq!(p.locate(0.5), Where::At(0));
        assert_eq!(p.locate(2.0), Where::Moving(0, 0.5));
        assert_eq!(p.locate(3.0), Where::At(1));
        assert_eq!(p.locate(9.0), Where::At(2));
        let mut q = [0.0; 3];
        p.config_at(&space, 4.0, &mut q);
        assert_eq!(q, [2.0, 1.0, 0.0]);
        let s = p.slice(&space, 0.5, 4.0);
        assert_eq!(s.arrive, vec![0.5, 3.0, 4.0]);
        assert_eq!(s.depart, vec![1.0, 3.0, 4.0]);
        assert_eq!(&s.configs[6..], &[2.0, 1.0, 0.0]);
        let (a, b) = (p.slice(&space, 0.0, 2.0), p.slice(&space, 2.0, 5.0));
        let mut joined = a.clone();
        joined.append(&b);
        assert_eq!(joined.arrive, vec![0.0, 2.0, 3.0, 5.0]);
        assert_eq!(joined.depart, vec![1.0, 2.0, 3.0, 5.0]);
        assert!(TimedPath::new(3, vec![0.0; 6], vec![0.0, 1.0], vec![2.0, 2.0]).is_err(), "leaves after the next arrival");
    }
}
