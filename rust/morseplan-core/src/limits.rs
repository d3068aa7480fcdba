//! Stated limits on the memory and the work of a build, checked before the core allocates or
//! loops, so that an extreme parameter ends in a typed error that says which limit it meets and
//! how to raise it, instead of aborting the process or running for hours.
//!
//! * `max_memory_bytes`: the estimated peak memory of a roadmap (samples, kd-tree, candidate
//!   and kept edges, obstacle-surface samples), from the counts alone (see the `*_bytes`
//!   functions); default 4 GiB.
//! * `max_steps_per_edge`: resolution steps of the longest straight motion the build checks (a
//!   roadmap edge at the connection radius, a UOBPRM segment), from the radius, the segment
//!   length, the metric weights and the resolution; default 100,000 (the built-in scenes need
//!   at most a few thousand). Query-time motions longer than that (a start joined to a far
//!   nearest vertex, the direct start-goal motion) are not used.

use crate::error::{CoreError, Result};
use crate::space::ConfigSpace;
use std::f64::consts::PI;

pub const DEFAULT_MAX_MEMORY_BYTES: u64 = 4 << 30;
pub const DEFAULT_MAX_STEPS_PER_EDGE: u64 = 100_000;
/// Node ids are 32-bit (two ids are reserved for a query's start and goal).
pub const MAX_VERTICES: u64 = u32::MAX as u64 - 3;
/// The adjacency is indexed by 32-bit offsets: each edge appears twice.
pub const MAX_EDGES: u64 = (u32::MAX as u64 - 1) / 2;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    pub max_memory_bytes: u64,
    pub max_steps_per_edge: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits { max_memory_bytes: DEFAULT_MAX_MEMORY_BYTES, max_steps_per_edge: DEFAULT_MAX_STEPS_PER_EDGE }
    }
}

/// Bytes per roadmap vertex of `dof` values: the configuration, its kd-tree copy, and the
/// per-vertex arrays of the complex and the topology.
pub fn vertex_bytes(n: u64, dof: usize) -> f64 {
    n as f64 * (16.0 * dof as f64 + 48.0)
}

/// Bytes of `c` candidate edges at the peak of the complex build: the candidate list with its
/// validity and counters, and every candidate kept (edge list, lengths, both adjacency entries).
pub fn candidate_bytes(c: f64) -> f64 {
    c * 73.0
}

/// Bytes of `m` obstacle-surface samples and their Morse values.
pub fn obstacle_point_bytes(m: u64, dof: usize) -> f64 {
    m as f64 * (8.0 * dof as f64 + 24.0)
}

/// Resolution steps of a straight motion of weighted length `length` in the worst direction:
/// max over the DOFs of (length / weight) / resolution, the change of a DOF clamped to the
/// largest it can be between two configurations of the space when `within_space` (the span of
/// a bounded DOF, pi for a wrapping one). Returns (steps, the DOF that sets them).
pub fn motion_steps(space: &ConfigSpace, length: f64, within_space: bool) -> (f64, usize) {
    let mut worst = (0.0, 0);
    for i in 0..space.dof() {
        let mut change = length / space.weights[i];
        if space.kinds[i].wraps() {
            change = change.min(PI);
        } else if within_space {
            change = change.min(space.upper[i] - space.lower[i]);
        }
        let steps = change / space.resolution[i];
        if steps > worst.0 {
            worst = (steps, i);
        }
    }
    worst
}

fn human_bytes(b: f64) -> String {
    const UNITS: [&str; 5] = ["bytes", "KiB", "MiB", "GiB", "TiB"];
    let mut x = b;
    let mut u = 0;
    while x >= 1024.0 && u < UNITS.len() - 1 {
        x /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{x:.0} bytes")
    } else {
        format!("{x:.1} {}", UNITS[u])
    }
}

impl Limits {
    pub fn validate(&self) -> Result<()> {
        if self.max_memory_bytes == 0 {
            return Err(CoreError::config("max_memory_bytes", 0, "must be > 0"));
        }
        if self.max_steps_per_edge == 0 {
            return Err(CoreError::config("max_steps_per_edge", 0, "must be > 0"));
        }
        Ok(())
    }

    /// A ConfigError on `field` when `bytes` exceeds the memory limit.
    pub fn check_memory(&self, field: &str, value: impl ToString, bytes: f64, what: &str) -> Result<()> {
        if bytes <= self.max_memory_bytes as f64 {
            return Ok(());
        }
        Err(CoreError::config(
            field,
            value,
            format!(
                "{what} need about {}, above the memory limit of {} (max_memory_bytes): lower {field}, or raise max_memory_bytes",
                human_bytes(bytes),
                human_bytes(self.max_memory_bytes as f64)
            ),
        ))
    }

    /// A ConfigError on `field` when a straight motion of weighted length `length` needs more
    /// resolution steps than the limit.
    pub fn check_motion(&self, space: &ConfigSpace, field: &str, length: f64, within_space: bool, what: &str) -> Result<()> {
        let (steps, dof) = motion_steps(space, length, within_space);
        if steps <= self.max_steps_per_edge as f64 {
            return Ok(());
        }
        Err(CoreError::config(
            field,
            length,
            format!(
                "{what} would take up to {steps:.3e} resolution steps (DOF {dof}: length / weight {:.3e} / resolution {:.3e}), above the limit of {} steps (max_steps_per_edge): lower {field}, coarsen the resolution, or raise max_steps_per_edge",
                length / space.weights[dof],
                space.resolution[dof],
                self.max_steps_per_edge
            ),
        ))
    }

    /// Is a query-time straight motion from a to b short enough to be checked?
    pub fn motion_allowed(&self, space: &ConfigSpace, a: &[f64], b: &[f64]) -> bool {
        (0..a.len()).all(|i| space.diff(i, a[i], b[i]).abs() / space.resolution[i] <= self.max_steps_per_edge as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::space::DofKind;

    fn planar(res: f64) -> ConfigSpace {
        ConfigSpace {
            kinds: vec![DofKind::Linear, DofKind::Linear, DofKind::Angular { wrap: true }],
            lower: vec![-10.0, -10.0, -PI],
            upper: vec![10.0, 10.0, PI],
            weights: vec![1.0, 1.0, 0.5],
            resolution: vec![res, res, 0.05],
        }
    }

    #[test]
    fn motion_steps_take_the_worst_dof_and_clamp_to_the_space() {
        let s = planar(0.02);
        let (steps, dof) = motion_steps(&s, 1.0, true);
        assert!((steps - 50.0).abs() < 1e-9 && dof == 0);
        // A huge length is clamped to the 20-unit span inside the space, not outside it.
        assert!((motion_steps(&s, 1e9, true).0 - 1000.0).abs() < 1e-6);
        assert!(motion_steps(&s, 1e9, false).0 > 1e10);
        let l = Limits::default();
        assert!(l.check_motion(&s, "radius", 1e9, true, "an edge").is_ok());
        let e = l.check_motion(&s, "segment_length", 1e9, false, "a segment").unwrap_err();
        assert_eq!(e.field, "segment_length");
        assert!(e.reason.contains("max_steps_per_edge"), "{}", e.reason);
        assert!(l.check_motion(&planar(1e-9), "radius", 1.0, true, "an edge").is_err());
    }

    #[test]
    fn memory_errors_name_the_field_and_the_limit() {
        let l = Limits { max_memory_bytes: 1 << 20, ..Default::default() };
        assert!(l.check_memory("samples", 10, vertex_bytes(10, 3), "10 samples").is_ok());
        let e = l.check_memory("samples", 1_000_000, vertex_bytes(1_000_000, 3), "1000000 samples").unwrap_err();
        assert!(e.reason.contains("1.0 MiB") && e.reason.contains("max_memory_bytes"), "{}", e.reason);
        assert!(Limits { max_memory_bytes: 0, ..Default::default() }.validate().is_err());
    }
}
