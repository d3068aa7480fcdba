//! Visibility deformation (Jaillet and Simeon, "Path deformation roadmaps", 2008): can one path
//! be swept onto another through free space? The one check of the project, in any dimension:
//! diverse-path generation defers a candidate that is deformable into a kept path (a homotopic
//! variant), and deflection (Algorithm 2) accepts a replacement segment only if it is
//! deformable into the segment it replaces (Theorem 1's homotopy class).
//!
//! Both paths are sampled every `step`; a monotone walk over pairs (a_i, b_j), one step at a
//! time in i, j or both, must join (a_0, b_0) to the ends with every pair seeing the other by a
//! valid straight motion, so that no obstacle larger than the sampling fits between the two
//! paths. Deformable paths are homotopic up to the sampling; paths that go round an obstacle on
//! different sides are not deformable.

use crate::collision::{Checker, Scratch};
use crate::graph::search::QueryGraph;
use crate::space::ConfigSpace;

/// Configurations every `step` along a polyline (flat, dof each), with the index of the
/// segment each one lies on.
fn sample(space: &ConfigSpace, pts: &[&[f64]], step: f64) -> (Vec<f64>, Vec<usize>) {
    let dof = space.dof();
    let mut out = pts[0].to_vec();
    let mut edge = vec![0usize];
    let mut q = vec![0.0; dof];
    for k in 0..pts.len().saturating_sub(1) {
        let (x, y) = (pts[k], pts[k + 1]);
        let n = ((space.distance(x, y) / step).ceil() as usize).max(1);
        for j in 1..=n {
            space.interpolate(x, y, j as f64 / n as f64, &mut q);
            out.extend_from_slice(&q);
            edge.push(k);
        }
    }
    (out, edge)
}

/// Can `b` be swept onto `a` through free space (see the module notes)? None when it can,
/// else the edge of `b` beyond which the walk could not go. `max_checks` bounds the motion
/// checks (None: unbounded); a walk that runs out of them answers as if blocked, which is the
/// safe side for both callers (a candidate is kept as new, a replacement is refused). `seen`
/// is the memo of pair visibility, reused between calls to save allocations.
#[allow(clippy::too_many_arguments)]
pub fn deformation_block(
    checker: &Checker,
    g: &QueryGraph,
    a: &[u32],
    b: &[u32],
    step: f64,
    max_checks: Option<usize>,
    seen: &mut Vec<u8>,
    s: &mut Scratch,
) -> Option<usize> {
    let configs = |nodes: &[u32]| -> Vec<&[f64]> { nodes.iter().map(|&v| g.config(v)).collect() };
    polyline_block(checker, &configs(a), &configs(b), step, max_checks, seen, s)
}

/// `deformation_block` for polylines given by their configurations (a path through
/// configurations that are not all roadmap nodes: smoothing's chords).
#[allow(clippy::too_many_arguments)]
pub fn polyline_block(
    checker: &Checker,
    a: &[&[f64]],
    b: &[&[f64]],
    step: f64,
    max_checks: Option<usize>,
    seen: &mut Vec<u8>,
    s: &mut Scratch,
) -> Option<usize> {
    let space = &checker.space;
    let dof = space.dof();
    let (pa, _) = sample(space, a, step);
    let (pb, eb) = sample(space, b, step);
    let (m, n) = (pa.len() / dof, pb.len() / dof);
    let qa = |i: usize| &pa[i * dof..(i + 1) * dof];
    let qb = |j: usize| &pb[j * dof..(j + 1) * dof];
    // Memo of the pairs' visibility: 0 unknown, 1 visible, 2 not.
    seen.clear();
    seen.resize(m * n, 0);
    let mut checks = 0usize;
    let budget = max_checks.unwrap_or(usize::MAX);
    let mut visible = |i: usize, j: usize, s: &mut Scratch, checks: &mut usize| -> bool {
        if seen[i * n + j] == 0 {
            let ok = if qa(i) == qb(j) {
                true
            } else if *checks >= budget {
                false
            } else {
                *checks += 1;
                checker.motion_valid(qa(i), qb(j), false, s)
            };
            seen[i * n + j] = if ok { 1 } else { 2 };
        }
        seen[i * n + j] == 1
    };
    let mut reached = vec![false; m * n];
    let mut furthest = 0usize;
    if !visible(0, 0, s, &mut checks) {
        return Some(0);
    }
    reached[0] = true;
    let mut stack = vec![(0usize, 0usize)];
    while let Some((i, j)) = stack.pop() {
        if i == m - 1 && j == n - 1 {
            return None;
        }
        furthest = furthest.max(j);
        // Try the closest pair first (pushed last, popped first): the walk follows the
        // natural correspondence and checks few, short segments.
        let mut moves: Vec<(f64, usize, usize)> = [(0usize, 1usize), (1, 0), (1, 1)]
            .iter()
            .map(|&(di, dj)| (i + di, j + dj))
            .filter(|&(ni, nj)| ni < m && nj < n && !reached[ni * n + nj])
            .map(|(ni, nj)| (space.distance(qa(ni), qb(nj)), ni, nj))
            .collect();
        moves.sort_by(|x, y| y.0.total_cmp(&x.0));
        for (_, ni, nj) in moves {
            reached[ni * n + nj] = true;
            if visible(ni, nj, s, &mut checks) {
                stack.push((ni, nj));
            }
        }
    }
    Some(eb[(furthest + 1).min(n - 1)].min(b.len().saturating_sub(2)))
}

/// Is `b` visibility-deformable into `a`? (`deformation_block` answers None.)
#[allow(clippy::too_many_arguments)]
pub fn deformable(checker: &Checker, g: &QueryGraph, a: &[u32], b: &[u32], step: f64, max_checks: Option<usize>, seen: &mut Vec<u8>, s: &mut Scratch) -> bool {
    deformation_block(checker, g, a, b, step, max_checks, seen, s).is_none()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::search::{shortest_path, BitSet, Mask, SearchWs};
    use crate::topology::classes::tests::pillars;

    /// The shortest path from (-8, 0) to (8, 0) allowed only on one side of the line y = 0 near
    /// the pillar at the origin (above when `above`), optionally `lifted` further from it.
    fn side(above: bool, lifted: f64) -> (crate::collision::Checker, Vec<u32>, Vec<u32>, f64, crate::graph::complex::Complex, crate::graph::search::Overlay) {
        let (c, cx, ov) = pillars(&[(0.0, 0.0)], 1500, 5);
        let g = QueryGraph::new(&cx, &ov);
        let mut allowed = BitSet::new(ov.num_nodes());
        for v in 0..ov.num_nodes() as u32 {
            let q = g.config(v);
            let y = if above { q[1] } else { -q[1] };
            if q[0].abs() > 4.0 || y > lifted {
                allowed.insert(v as usize);
            }
        }
        let mut ws = SearchWs::default();
        let mask = Mask { allowed: Some(&allowed), ..Default::default() };
        let p = shortest_path(&g, &mask, ov.start_node(), ov.goal_node(), None, &mut ws).expect("a path on that side");
        let q = shortest_path(&g, &Mask::default(), ov.start_node(), ov.goal_node(), None, &mut ws).unwrap();
        let r = cx.radius;
        (c, p.nodes, q.nodes, r, cx, ov)
    }

    #[test]
    fn paths_on_one_side_deform_into_each_other_and_not_across_the_pillar() {
        let (c, high, _, r, cx, ov) = side(true, 3.0);
        let (_, low_above, _, _, _, _) = side(true, 1.5);
        let (_, below, _, _, _, _) = side(false, 1.5);
        let g = QueryGraph::new(&cx, &ov);
        let (mut seen, mut s) = (Vec::new(), c.scratch());
        assert!(deformable(&c, &g, &low_above, &high, 0.5 * r, None, &mut seen, &mut s), "two paths above the pillar are homotopic");
        assert!(deformable(&c, &g, &high, &high, 0.5 * r, None, &mut seen, &mut s));
        let block = deformation_block(&c, &g, &high, &below, 0.5 * r, None, &mut seen, &mut s);
        assert!(block.is_some(), "above and below the pillar are not homotopic");
        assert!(block.unwrap() < below.len() - 1);
        // A budget too small for the sweep answers "blocked" (the safe side).
        assert!(!deformable(&c, &g, &low_above, &high, 0.5 * r, Some(1), &mut seen, &mut s));
    }
}
