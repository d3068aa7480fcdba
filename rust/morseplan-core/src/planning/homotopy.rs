//! Homotopy checks of deflection: a thin caller of the project's one visibility-deformation
//! check (`topology::homotopy`), with deflection's sampling step and no check budget.

use super::Problem;
use crate::graph::search::QueryGraph;
use crate::topology::homotopy::{deformation_block, polyline_block};

impl Problem<'_> {
    /// Can `b` be swept onto `a` through free space? Both paths sampled every half radius; None
    /// when it can, else the edge of `b` beyond which the sweep could not go.
    pub(crate) fn deformation_block(&self, g: &QueryGraph, a: &[u32], b: &[u32], seen: &mut Vec<u8>, s: &mut crate::collision::Scratch) -> Option<usize> {
        deformation_block(&self.rm.checker, g, a, b, 0.5 * self.rm.complex.radius, None, seen, s)
    }

    /// `deformation_block` for polylines of configurations (smoothing's chords), with the same
    /// sampling step.
    pub(crate) fn polyline_block(&self, a: &[&[f64]], b: &[&[f64]], seen: &mut Vec<u8>, s: &mut crate::collision::Scratch) -> Option<usize> {
        polyline_block(&self.rm.checker, a, b, 0.5 * self.rm.complex.radius, None, seen, s)
    }
}
