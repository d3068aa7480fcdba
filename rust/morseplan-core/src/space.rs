//! Configuration space: per-DOF kind, bounds, metric weights and resolution.
//!
//! Conventions (also in docs/conventions.md): positions in scene units, angles in radians.
//! Wrapping DOFs (base rotations, continuous joints) live on a circle of period 2*pi; distances
//! and interpolation use the shortest angular difference, and values are never renormalised,
//! so a user's start and goal appear in a path exactly as given.

use crate::error::{fmt_config, short_number, CoreError, Result};
use crate::rng::Rng;
use std::f64::consts::{PI, TAU};

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DofKind {
    /// Translation (base x/y/z, prismatic joint), in scene units.
    Linear,
    /// Rotation in radians; `wrap` = periodic (no joint limit).
    Angular { wrap: bool },
}

impl DofKind {
    pub fn wraps(self) -> bool {
        matches!(self, DofKind::Angular { wrap: true })
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct ConfigSpace {
    pub kinds: Vec<DofKind>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    /// Metric weights: distance = sqrt(sum (w_i * d_i)^2).
    pub weights: Vec<f64>,
    /// Largest change of each DOF between two checked configurations of a motion.
    pub resolution: Vec<f64>,
}

/// Shortest signed difference b - a on a circle of period 2*pi, in [-pi, pi).
#[inline]
pub fn wrap_diff(a: f64, b: f64) -> f64 {
    let d = b - a;
    d - TAU * ((d + PI) / TAU).floor()
}

impl ConfigSpace {
    pub fn dof(&self) -> usize {
        self.kinds.len()
    }

    /// Validate the internal consistency of a space built from user input.
    pub fn validate(&self) -> Result<()> {
        let n = self.dof();
        for (name, v) in [("lower", &self.lower), ("upper", &self.upper), ("weights", &self.weights), ("resolution", &self.resolution)] {
            if v.len() != n {
                return Err(CoreError::config(format!("space.{name}"), v.len(), format!("must have one entry per DOF ({n})")));
            }
        }
        for i in 0..n {
            if !(self.lower[i].is_finite() && self.upper[i].is_finite() && self.lower[i] <= self.upper[i]) {
                return Err(CoreError::config(
                    format!("space.bounds[{i}]"),
                    format!("[{}, {}]", self.lower[i], self.upper[i]),
                    "bounds must be finite with lower <= upper",
                ));
            }
            if !(self.weights[i].is_finite() && self.weights[i] > 0.0) {
                return Err(CoreError::config(format!("weights[{i}]"), self.weights[i], "metric weights must be finite and > 0"));
            }
            if !(self.resolution[i].is_finite() && self.resolution[i] > 0.0) {
                return Err(CoreError::config(format!("resolution[{i}]"), self.resolution[i], "resolution must be finite and > 0"));
            }
        }
        Ok(())
    }

    /// Signed difference b_i - a_i (shortest way round for wrapping DOFs).
    #[inline]
    pub fn diff(&self, i: usize, a: f64, b: f64) -> f64 {
        if self.kinds[i].wraps() {
            wrap_diff(a, b)
        } else {
            b - a
        }
    }

    #[inline]
    pub fn distance(&self, a: &[f64], b: &[f64]) -> f64 {
        let mut s = 0.0;
        for i in 0..a.len() {
            let d = self.weights[i] * self.diff(i, a[i], b[i]);
            s += d * d;
        }
        s.sqrt()
    }

    /// Point at fraction `s` of the straight line from a to b.
    #[inline]
    pub fn interpolate(&self, a: &[f64], b: &[f64], s: f64, out: &mut [f64]) {
        for i in 0..a.len() {
            out[i] = a[i] + s * self.diff(i, a[i], b[i]);
        }
    }

    /// Number of intervals needed so that no DOF changes by more than its resolution per step.
    pub fn steps(&self, a: &[f64], b: &[f64]) -> usize {
        let mut n = 0.0f64;
        for i in 0..a.len() {
            n = n.max(self.diff(i, a[i], b[i]).abs() / self.resolution[i]);
        }
        (n.ceil() as usize).max(1)
    }

    /// Check a user configuration: right length, finite, inside the bounds of bounded DOFs.
    pub fn check_config(&self, field: &str, q: &[f64]) -> Result<()> {
        if q.len() != self.dof() {
            return Err(CoreError::query(field, fmt_config(q), format!("has {} values but the robot has {} DOF", q.len(), self.dof())));
        }
        for (i, &x) in q.iter().enumerate() {
            if !x.is_finite() {
                return Err(CoreError::query(format!("{field}[{i}]"), x, "must be finite"));
            }
            if !self.kinds[i].wraps() {
                let tol = 1e-9 * (1.0 + self.upper[i].abs().max(self.lower[i].abs()));
                if x < self.lower[i] - tol || x > self.upper[i] + tol {
                    return Err(CoreError::query(
                        format!("{field}[{i}]"),
                        short_number(x),
                        format!("outside the bounds [{}, {}]", short_number(self.lower[i]), short_number(self.upper[i])),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Every configuration at resolution along a path of waypoints (flat), waypoints included,
    /// with the arc length at each.
    pub fn densify(&self, waypoints: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let d = self.dof();
        let n = waypoints.len() / d.max(1);
        let mut out = Vec::new();
        let mut arc = Vec::new();
        if n == 0 {
            return (out, arc);
        }
        out.extend_from_slice(&waypoints[..d]);
        arc.push(0.0);
        let mut q = vec![0.0; d];
        let mut s0 = 0.0;
        for k in 0..n - 1 {
            let (a, b) = (&waypoints[k * d..(k + 1) * d], &waypoints[(k + 1) * d..(k + 2) * d]);
            let steps = self.steps(a, b);
            let len = self.distance(a, b);
            for j in 1..=steps {
                let f = j as f64 / steps as f64;
                self.interpolate(a, b, f, &mut q);
                out.extend_from_slice(&q);
                arc.push(s0 + f * len);
            }
            s0 += len;
        }
        (out, arc)
    }

    pub fn sample_uniform(&self, rng: &mut Rng, out: &mut [f64]) {
        for ((x, lo), hi) in out.iter_mut().zip(&self.lower).zip(&self.upper) {
            *x = rng.range(*lo, *hi);
        }
    }

    /// Map a point to weighted coordinates (used by the kd-tree); wrapping DOFs keep their value.
    pub fn to_weighted(&self, q: &[f64], out: &mut [f64]) {
        for i in 0..q.len() {
            out[i] = q[i] * self.weights[i];
        }
    }

    /// Period of each DOF in weighted coordinates (None when it does not wrap).
    pub fn weighted_periods(&self) -> Vec<Option<f64>> {
        self.kinds.iter().zip(&self.weights).map(|(k, w)| if k.wraps() { Some(TAU * w) } else { None }).collect()
    }

    /// Volume of the space in weighted coordinates.
    pub fn weighted_volume(&self) -> f64 {
        (0..self.dof()).map(|i| ((self.upper[i] - self.lower[i]) * self.weights[i]).max(1e-12)).product()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn planar() -> ConfigSpace {
        ConfigSpace {
            kinds: vec![DofKind::Linear, DofKind::Linear, DofKind::Angular { wrap: true }],
            lower: vec![0.0, 0.0, -PI],
            upper: vec![10.0, 10.0, PI],
            weights: vec![1.0, 1.0, 2.0],
            resolution: vec![0.1, 0.1, 0.05],
        }
    }

    #[test]
    fn wrap_diff_takes_the_short_way() {
        assert!((wrap_diff(3.0, -3.0) - (TAU - 6.0)).abs() < 1e-12);
        assert!((wrap_diff(-3.0, 3.0) + (TAU - 6.0)).abs() < 1e-12);
        assert!((wrap_diff(0.5, 1.0) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn distance_uses_weights_and_wrap() {
        let s = planar();
        let d = s.distance(&[0.0, 0.0, 3.1], &[3.0, 4.0, -3.1]);
        let dth = TAU - 6.2;
        assert!((d - (25.0 + 4.0 * dth * dth).sqrt()).abs() < 1e-9);
    }

    #[test]
    fn interpolation_crosses_the_seam() {
        let s = planar();
        let mut out = [0.0; 3];
        s.interpolate(&[0.0, 0.0, 3.0], &[0.0, 0.0, -3.0], 0.5, &mut out);
        assert!((wrap_diff(out[2], PI)).abs() < 1e-9);
    }

    #[test]
    fn steps_respect_resolution() {
        let s = planar();
        assert_eq!(s.steps(&[0.0, 0.0, 0.0], &[1.0, 0.0, 0.0]), 10);
        assert_eq!(s.steps(&[0.0, 0.0, 0.0], &[0.0, 0.0, 1.0]), 20);
    }

    #[test]
    fn check_config_rejects_bad_values() {
        let s = planar();
        assert!(s.check_config("start", &[1.0, 1.0]).is_err());
        assert!(s.check_config("start", &[f64::NAN, 1.0, 0.0]).is_err());
        assert!(s.check_config("start", &[11.0, 1.0, 0.0]).is_err());
        assert!(s.check_config("start", &[1.0, 1.0, 10.0]).is_ok(), "wrapping DOFs accept any finite angle");
    }
}
