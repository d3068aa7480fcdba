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
    pub const ALL: [ValidationMode; 2] = [ValidationMode::Certified, ValidationMode::Resolution];

    pub fn name(self) -> &'static str {
        match self {
            ValidationMode::Resolution => "resolution",
            ValidationMode::Certified => "certified",
        }
    }

    pub fn parse(s: &str) -> crate::error::Result<Self> {
        Self::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| crate::error::CoreError::config("validation", s, "unknown validation mode (valid: certified, resolution)"))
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
    pub fn run<T: Clone>(&self, root: T, mut test: impl FnMut(f64, f64, &T) -> Step<T>) -> bool {
        let n = self.units;
        if n < 2 {
            return true; // resolution: no sample between the ends
        }
        let mut queue = VecDeque::new();
        queue.push_back((0u64, n, root));
        while let Some((lo, hi, data)) = queue.pop_front() {
            let mid = (lo + hi) / 2;
            let half = (mid - lo).max(hi - mid) as f64 / n as f64;
            match test(mid as f64 / n as f64, half, &data) {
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
    /// Where does `test` fail? The spans (fractions of the motion, sorted and merged) that are
    /// not proven free: around every colliding sample from the sample before it to the sample
    /// after it, and, certified, every interval still unproven at the finest level. Unlike
    /// `run`, a collision does not end the search: every colliding part is found. The ends
    /// (fractions 0 and 1) are the caller's to test.
    pub fn sweep(&self, mut test: impl FnMut(f64, f64) -> Step<()>) -> Vec<(f64, f64)> {
        let n = self.units;
        let mut out = Vec::new();
        if n < 2 {
            return out;
        }
        let unit = 1.0 / n as f64;
        let mut queue = VecDeque::new();
        queue.push_back((0u64, n));
        while let Some((lo, hi)) = queue.pop_front() {
            let mid = (lo + hi) / 2;
            let half = (mid - lo).max(hi - mid) as f64 / n as f64;
            let m = mid as f64 * unit;
            match test(m, half) {
                Step::Proven => continue,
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
