//! Homotopy checks: can one path be swept onto another through free space?

use super::Problem;
use crate::graph::search::QueryGraph;

impl Problem<'_> {
    /// Can `b` be swept onto `a` through free space? Both paths are sampled every half radius;
    /// a monotone walk over pairs (a_i, b_j), one step at a time in i, j or both, must join
    /// (a_0, b_0) to the ends with every pair seeing the other by a valid straight motion
    /// (a discrete visibility deformation, Jaillet and Simeon 2008), so that no obstacle larger
    /// than the sampling fits between the two paths. Returns None when it can, else the edge of
    /// `b` beyond which the walk could not go.
    pub(crate) fn deformation_block(&self, g: &QueryGraph, a: &[u32], b: &[u32], seen: &mut Vec<u8>, s: &mut crate::collision::Scratch) -> Option<usize> {
        let space = &self.rm.checker.space;
        let step = 0.5 * self.rm.complex.radius;
        let sample = |nodes: &[u32]| -> (Vec<Vec<f64>>, Vec<usize>) {
            let mut pts = vec![g.config(nodes[0]).to_vec()];
            let mut edge = vec![0usize];
            let mut q = vec![0.0; space.dof()];
            for k in 0..nodes.len().saturating_sub(1) {
                let (x, y) = (g.config(nodes[k]), g.config(nodes[k + 1]));
                let n = ((space.distance(x, y) / step).ceil() as usize).max(1);
                for j in 1..=n {
                    space.interpolate(x, y, j as f64 / n as f64, &mut q);
                    pts.push(q.clone());
                    edge.push(k);
                }
            }
            (pts, edge)
        };
        let (pa, _) = sample(a);
        let (pb, eb) = sample(b);
        let (m, n) = (pa.len(), pb.len());
        // Memo of the pairs' visibility: 0 unknown, 1 visible, 2 not.
        seen.clear();
        seen.resize(m * n, 0);
        let mut visible = |i: usize, j: usize, s: &mut crate::collision::Scratch| {
            if seen[i * n + j] == 0 {
                let ok = pa[i] == pb[j] || self.rm.checker.motion_valid(&pa[i], &pb[j], false, s);
                seen[i * n + j] = if ok { 1 } else { 2 };
            }
            seen[i * n + j] == 1
        };
        let mut reached = vec![false; m * n];
        let mut furthest = 0usize;
        if !visible(0, 0, s) {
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
                .map(|(ni, nj)| (space.distance(&pa[ni], &pb[nj]), ni, nj))
                .collect();
            moves.sort_by(|x, y| y.0.total_cmp(&x.0));
            for (_, ni, nj) in moves {
                reached[ni * n + nj] = true;
                if visible(ni, nj, s) {
                    stack.push((ni, nj));
                }
            }
        }
        Some(eb[(furthest + 1).min(n - 1)].min(b.len().saturating_sub(2)))
    }
}
