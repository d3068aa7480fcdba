//! A static kd-tree over configurations in weighted coordinates, with periodic dimensions for
//! wrapping angles (queries are repeated on the shifted images of the query point that the
//! search ball reaches across the seam).

use crate::space::ConfigSpace;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

const LEAF: usize = 12;
/// Above this many dimensions, radius queries scan instead of walking the tree.
const BRUTE_FORCE_DIM: usize = 10;

#[derive(Clone, Debug)]
struct Node {
    start: u32,
    end: u32,
    dim: u32,
    split: f64,
    /// Children indices (0 = leaf).
    left: u32,
    right: u32,
}

#[derive(Clone, Debug)]
pub struct KdTree {
    dim: usize,
    /// Weighted coordinates, in tree order.
    pts: Vec<f64>,
    ids: Vec<u32>,
    nodes: Vec<Node>,
    /// (period, lower bound) of each wrapping dimension, in weighted units.
    periodic: Vec<Option<(f64, f64)>>,
    weights: Vec<f64>,
}

#[derive(PartialEq)]
struct HeapItem(f64, u32);
impl Eq for HeapItem {}
impl PartialOrd for HeapItem {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for HeapItem {
    fn cmp(&self, o: &Self) -> Ordering {
        self.0.total_cmp(&o.0).then(self.1.cmp(&o.1))
    }
}

impl KdTree {
    /// Build over `points` (flat, n x dof, unweighted).
    pub fn new(space: &ConfigSpace, points: &[f64]) -> Self {
        let dim = space.dof();
        let n = points.len().checked_div(dim).unwrap_or(0);
        let periodic: Vec<Option<(f64, f64)>> =
            (0..dim).map(|i| space.kinds[i].wraps().then(|| (std::f64::consts::TAU * space.weights[i], space.lower[i] * space.weights[i]))).collect();
        let mut tree =
            KdTree { dim, pts: Vec::with_capacity(points.len()), ids: (0..n as u32).collect(), nodes: Vec::new(), periodic, weights: space.weights.clone() };
        let weighted: Vec<f64> = (0..n).flat_map(|i| tree.to_tree_coords(&points[i * dim..(i + 1) * dim])).collect();
        if n > 0 {
            let mut ids: Vec<u32> = (0..n as u32).collect();
            tree.nodes.push(Node { start: 0, end: n as u32, dim: 0, split: 0.0, left: 0, right: 0 });
            tree.build(0, &mut ids, 0, n, &weighted);
            tree.ids = ids;
            for &id in &tree.ids {
                tree.pts.extend_from_slice(&weighted[id as usize * dim..(id as usize + 1) * dim]);
            }
        }
        tree
    }

    pub fn len(&self) -> usize {
        self.ids.len()
    }
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// Weighted coordinates, wrapping dimensions brought into [lower, lower + period).
    fn to_tree_coords(&self, q: &[f64]) -> Vec<f64> {
        (0..self.dim)
            .map(|i| {
                let x = q[i] * self.weights[i];
                match self.periodic[i] {
                    Some((p, lo)) => lo + (x - lo).rem_euclid(p),
                    None => x,
                }
            })
            .collect()
    }

    fn build(&mut self, node: usize, ids: &mut [u32], lo: usize, hi: usize, w: &[f64]) {
        if hi - lo <= LEAF {
            return;
        }
        let dim = self.dim;
        // Split on the dimension of largest spread.
        let (mut best, mut spread) = (0, -1.0);
        for d in 0..dim {
            let (mut mn, mut mx) = (f64::INFINITY, f64::NEG_INFINITY);
            for &id in &ids[lo..hi] {
                let x = w[id as usize * dim + d];
                mn = mn.min(x);
                mx = mx.max(x);
            }
            if mx - mn > spread {
                spread = mx - mn;
                best = d;
            }
        }
        let mid = (lo + hi) / 2;
        ids[lo..hi].select_nth_unstable_by(mid - lo, |&a, &b| w[a as usize * dim + best].total_cmp(&w[b as usize * dim + best]));
        let split = w[ids[mid] as usize * dim + best];
        let left = self.nodes.len() as u32;
        self.nodes.push(Node { start: lo as u32, end: mid as u32, dim: 0, split: 0.0, left: 0, right: 0 });
        self.nodes.push(Node { start: mid as u32, end: hi as u32, dim: 0, split: 0.0, left: 0, right: 0 });
        let nd = &mut self.nodes[node];
        nd.dim = best as u32;
        nd.split = split;
        nd.left = left;
        nd.right = left + 1;
        self.build(left as usize, ids, lo, mid, w);
        self.build(left as usize + 1, ids, mid, hi, w);
    }

    /// Images of the tree-coordinate query within `r` of the periodic seams.
    fn images(&self, q: &[f64], r: f64) -> Vec<Vec<f64>> {
        let mut out = vec![q.to_vec()];
        for d in 0..self.dim {
            if let Some((p, lo)) = self.periodic[d] {
                let mut extra = Vec::new();
                for img in &out {
                    if img[d] - r < lo {
                        let mut s = img.clone();
                        s[d] += p;
                        extra.push(s);
                    }
                    if img[d] + r > lo + p {
                        let mut s = img.clone();
                        s[d] -= p;
                        extra.push(s);
                    }
                }
                out.extend(extra);
            }
        }
        out
    }

    #[inline]
    fn dist2(&self, slot: usize, q: &[f64]) -> f64 {
        let p = &self.pts[slot * self.dim..(slot + 1) * self.dim];
        p.iter().zip(q).map(|(a, b)| (a - b) * (a - b)).sum()
    }

    /// All points within distance r of q (unweighted input), as (id, distance), sorted by id.
    pub fn within(&self, q: &[f64], r: f64) -> Vec<(u32, f64)> {
        let mut out = Vec::new();
        if self.is_empty() {
            return out;
        }
        let tq = self.to_tree_coords(q);
        if self.dim > BRUTE_FORCE_DIM {
            return self.within_scan(&tq, r);
        }
        let imgs = self.images(&tq, r);
        for img in &imgs {
            self.within_rec(0, img, r * r, &mut out);
        }
        out.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
        if imgs.len() > 1 {
            out.dedup_by_key(|x| x.0);
        }
        out
    }

    /// Linear scan with periodic distances: in many dimensions a kd-tree prunes almost nothing
    /// and the seam images multiply its work.
    fn within_scan(&self, tq: &[f64], r: f64) -> Vec<(u32, f64)> {
        let r2 = r * r;
        let mut out = Vec::new();
        for slot in 0..self.ids.len() {
            let p = &self.pts[slot * self.dim..(slot + 1) * self.dim];
            let mut d2 = 0.0;
            for k in 0..self.dim {
                let mut d = (p[k] - tq[k]).abs();
                if let Some((period, _)) = self.periodic[k] {
                    d = d.min(period - d);
                }
                d2 += d * d;
                if d2 > r2 {
                    break;
                }
            }
            if d2 <= r2 {
                out.push((self.ids[slot], d2.sqrt()));
            }
        }
        out.sort_by_key(|a| a.0);
        out
    }

    fn within_rec(&self, node: usize, q: &[f64], r2: f64, out: &mut Vec<(u32, f64)>) {
        let nd = &self.nodes[node];
        if nd.left == 0 {
            for slot in nd.start as usize..nd.end as usize {
                let d2 = self.dist2(slot, q);
                if d2 <= r2 {
                    out.push((self.ids[slot], d2.sqrt()));
                }
            }
            return;
        }
        let diff = q[nd.dim as usize] - nd.split;
        let (near, far) = if diff < 0.0 { (nd.left, nd.right) } else { (nd.right, nd.left) };
        self.within_rec(near as usize, q, r2, out);
        if diff * diff <= r2 {
            self.within_rec(far as usize, q, r2, out);
        }
    }

    /// The k nearest points to q, as (id, distance), nearest first.
    pub fn nearest(&self, q: &[f64], k: usize) -> Vec<(u32, f64)> {
        if self.is_empty() || k == 0 {
            return Vec::new();
        }
        let tq = self.to_tree_coords(q);
        let mut heap: BinaryHeap<HeapItem> = BinaryHeap::new();
        self.nearest_rec(0, &tq, k, &mut heap);
        // Other images only matter within the current k-th distance. A point can come back
        // through another image, so those searches keep room for the repeats.
        let bound = if heap.len() < k { f64::INFINITY } else { heap.peek().unwrap().0.sqrt() };
        let imgs = self.images(&tq, bound);
        let cap = k * imgs.len();
        for img in imgs.iter().skip(1) {
            self.nearest_rec(0, img, cap, &mut heap);
        }
        let mut v: Vec<(u32, f64)> = heap.into_iter().map(|HeapItem(d2, id)| (id, d2.sqrt())).collect();
        v.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
        v.dedup_by_key(|x| x.0);
        v.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        v.truncate(k);
        v
    }

    fn nearest_rec(&self, node: usize, q: &[f64], k: usize, heap: &mut BinaryHeap<HeapItem>) {
        let nd = &self.nodes[node];
        if nd.left == 0 {
            for slot in nd.start as usize..nd.end as usize {
                let d2 = self.dist2(slot, q);
                if heap.len() < k {
                    heap.push(HeapItem(d2, self.ids[slot]));
                } else if d2 < heap.peek().unwrap().0 {
                    heap.pop();
                    heap.push(HeapItem(d2, self.ids[slot]));
                }
            }
            return;
        }
        let diff = q[nd.dim as usize] - nd.split;
        let (near, far) = if diff < 0.0 { (nd.left, nd.right) } else { (nd.right, nd.left) };
        self.nearest_rec(near as usize, q, k, heap);
        if heap.len() < k || diff * diff < heap.peek().unwrap().0 {
            self.nearest_rec(far as usize, q, k, heap);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use crate::space::DofKind;
    use std::f64::consts::PI;

    fn space() -> ConfigSpace {
        ConfigSpace {
            kinds: vec![DofKind::Linear, DofKind::Linear, DofKind::Angular { wrap: true }],
            lower: vec![0.0, 0.0, -PI],
            upper: vec![10.0, 10.0, PI],
            weights: vec![1.0, 1.0, 1.5],
            resolution: vec![0.1, 0.1, 0.1],
        }
    }

    #[test]
    fn high_dimensional_radius_queries_scan_with_wrap() {
        let dim = 12;
        let s = ConfigSpace {
            kinds: (0..dim).map(|i| if i % 3 == 0 { DofKind::Angular { wrap: true } } else { DofKind::Linear }).collect(),
            lower: (0..dim).map(|i| if i % 3 == 0 { -PI } else { 0.0 }).collect(),
            upper: (0..dim).map(|i| if i % 3 == 0 { PI } else { 1.0 }).collect(),
            weights: vec![0.3; dim],
            resolution: vec![0.1; dim],
        };
        let mut rng = Rng::new(6, 0);
        let n = 3000;
        let mut pts = vec![0.0; n * dim];
        for i in 0..n {
            s.sample_uniform(&mut rng, &mut pts[i * dim..(i + 1) * dim]);
        }
        let tree = KdTree::new(&s, &pts);
        for _ in 0..20 {
            let mut q = vec![0.0; dim];
            s.sample_uniform(&mut rng, &mut q);
            let r = 0.9;
            let brute: Vec<u32> = (0..n).filter(|&i| s.distance(&q, &pts[i * dim..(i + 1) * dim]) <= r).map(|i| i as u32).collect();
            assert_eq!(tree.within(&q, r).iter().map(|x| x.0).collect::<Vec<_>>(), brute);
        }
    }

    #[test]
    fn radius_and_knn_match_brute_force_with_wrap() {
        let s = space();
        let mut rng = Rng::new(5, 0);
        let n = 2000;
        let mut pts = vec![0.0; n * 3];
        for i in 0..n {
            s.sample_uniform(&mut rng, &mut pts[i * 3..i * 3 + 3]);
        }
        let tree = KdTree::new(&s, &pts);
        for _ in 0..50 {
            let mut q = vec![0.0; 3];
            s.sample_uniform(&mut rng, &mut q);
            q[2] = if rng.uniform() < 0.5 { 3.1 } else { -3.1 }; // near the seam
            let r = 1.5;
            let mut brute: Vec<(u32, f64)> = (0..n).map(|i| (i as u32, s.distance(&q, &pts[i * 3..i * 3 + 3]))).filter(|x| x.1 <= r).collect();
            brute.sort_by_key(|x| x.0);
            let got = tree.within(&q, r);
            assert_eq!(got.iter().map(|x| x.0).collect::<Vec<_>>(), brute.iter().map(|x| x.0).collect::<Vec<_>>());
            let mut all: Vec<(u32, f64)> = (0..n).map(|i| (i as u32, s.distance(&q, &pts[i * 3..i * 3 + 3]))).collect();
            all.sort_by(|a, b| a.1.total_cmp(&b.1));
            let knn = tree.nearest(&q, 7);
            for (a, b) in knn.iter().zip(&all[..7]) {
                assert!((a.1 - b.1).abs() < 1e-9, "{knn:?} vs {:?}", &all[..7]);
            }
        }
    }
}
