//! The Vietoris-Rips complex over free samples (paper, Definition 1): vertices are the samples,
//! an edge joins two samples within the connection radius whose straight motion is valid, and
//! triangles are the 3-cliques of that graph (the flag complex of the 1-skeleton). The graph is
//! stored as CSR adjacency; neighbour lists are sorted by id so triangles come from list merges.

use crate::collision::Checker;
use crate::graph::kdtree::KdTree;
use crate::progress::{cancelled, report, Progress};
use crate::space::ConfigSpace;
use rayon::prelude::*;

pub struct Complex {
    pub dof: usize,
    /// The configuration space (metric) the complex lives in.
    pub space: crate::space::ConfigSpace,
    /// Vertex configurations (flat, n x dof).
    pub vertices: Vec<f64>,
    pub radius: f64,
    /// CSR: neighbours of v are `targets[offsets[v]..offsets[v+1]]`, sorted by id.
    pub offsets: Vec<u32>,
    pub targets: Vec<u32>,
    /// Edge id and length of each adjacency entry (both directions share the id).
    pub adj_edge: Vec<u32>,
    pub adj_len: Vec<f64>,
    /// Undirected edges (u < v) and their lengths in the metric.
    pub edges: Vec<(u32, u32)>,
    pub edge_len: Vec<f64>,
    /// Connected component of each vertex.
    pub component: Vec<u32>,
    pub num_components: usize,
    /// Per vertex: length of the shortest candidate edge that failed validation (infinity if
    /// none): the D of the paper's edge expansiveness (Definition 6).
    pub shortest_rejected: Vec<f64>,
    pub kdtree: KdTree,
    /// Candidate pairs examined and collision checks spent on them.
    pub candidates: usize,
    pub collision_checks: u64,
}

impl Complex {
    pub fn build(checker: &Checker, vertices: Vec<f64>, radius: f64) -> Complex {
        Self::build_reporting(checker, vertices, radius, None)
    }

    pub fn build_reporting(checker: &Checker, vertices: Vec<f64>, radius: f64, progress: Option<&Progress>) -> Complex {
        let kdtree = KdTree::new(&checker.space, &vertices);
        Self::build_with_tree(checker, vertices, kdtree, radius, progress)
    }

    /// The complex over `vertices` with their kd-tree already built. When the progress' cancel
    /// flag is set the loops stop early and the result is incomplete: the caller checks the flag.
    pub fn build_with_tree(checker: &Checker, vertices: Vec<f64>, kdtree: KdTree, radius: f64, progress: Option<&Progress>) -> Complex {
        let dof = checker.space.dof();
        let n = vertices.len() / dof.max(1);
        let vert = |i: usize| &vertices[i * dof..(i + 1) * dof];
        // Candidate pairs (i < j) within the radius, in a deterministic order.
        let cands: Vec<(u32, u32, f64)> = (0..n)
            .into_par_iter()
            .flat_map_iter(|i| {
                let near = if cancelled(progress) { Vec::new() } else { kdtree.within(vert(i), radius) };
                near.into_iter().filter(move |&(j, _)| (j as usize) > i).map(move |(j, d)| (i as u32, j, d))
            })
            .collect();
        report(progress, |x| x.start(2, cands.len() as u64));
        let (valid, checks): (Vec<bool>, Vec<u64>) = cands
            .par_iter()
            .map_init(
                || checker.scratch(),
                |s, &(i, j, _)| {
                    if cancelled(progress) {
                        return (false, 0);
                    }
                    let before = s.collision_checks();
                    let ok = checker.motion_valid(vert(i as usize), vert(j as usize), false, s);
                    report(progress, |x| x.add(1));
                    (ok, s.collision_checks() - before)
                },
            )
            .unzip();
        let mut shortest_rejected = vec![f64::INFINITY; n];
        let mut edges = Vec::new();
        let mut edge_len = Vec::new();
        for (&(i, j, d), &ok) in cands.iter().zip(&valid) {
            if ok {
                edges.push((i, j));
                edge_len.push(d);
            } else {
                shortest_rejected[i as usize] = shortest_rejected[i as usize].min(d);
                shortest_rejected[j as usize] = shortest_rejected[j as usize].min(d);
            }
        }
        let mut cx = Self::assemble(&checker.space, vertices, radius, edges, edge_len, shortest_rejected, kdtree);
        cx.candidates = cands.len();
        cx.collision_checks = checks.iter().sum();
        cx
    }

    /// A complex from its stored parts (a saved roadmap): adjacency, components and kd-tree are
    /// derived again, exactly as a build derives them. The caller has checked the parts (edge
    /// endpoints in range, one entry per vertex).
    #[allow(clippy::too_many_arguments)]
    pub fn from_parts(
        space: &ConfigSpace,
        vertices: Vec<f64>,
        radius: f64,
        edges: Vec<(u32, u32)>,
        edge_len: Vec<f64>,
        shortest_rejected: Vec<f64>,
        candidates: usize,
        collision_checks: u64,
    ) -> Complex {
        let kdtree = KdTree::new(space, &vertices);
        let mut cx = Self::assemble(space, vertices, radius, edges, edge_len, shortest_rejected, kdtree);
        cx.candidates = candidates;
        cx.collision_checks = collision_checks;
        cx
    }

    fn assemble(
        space: &ConfigSpace,
        vertices: Vec<f64>,
        radius: f64,
        edges: Vec<(u32, u32)>,
        edge_len: Vec<f64>,
        shortest_rejected: Vec<f64>,
        kdtree: KdTree,
    ) -> Complex {
        let dof = space.dof();
        let n = vertices.len() / dof.max(1);
        let (offsets, targets, adj_edge) = csr(n, &edges);
        let adj_len = adj_edge.iter().map(|&e| edge_len[e as usize]).collect();
        let (component, num_components) = components(n, &edges);
        Complex {
            dof,
            space: space.clone(),
            vertices,
            radius,
            offsets,
            targets,
            adj_edge,
            adj_len,
            edges,
            edge_len,
            component,
            num_components,
            shortest_rejected,
            kdtree,
            candidates: 0,
            collision_checks: 0,
        }
    }

    pub fn num_vertices(&self) -> usize {
        self.offsets.len() - 1
    }
    pub fn num_edges(&self) -> usize {
        self.edges.len()
    }
    pub fn vertex(&self, v: usize) -> &[f64] {
        &self.vertices[v * self.dof..(v + 1) * self.dof]
    }
    #[inline]
    pub fn neighbours(&self, v: usize) -> &[u32] {
        &self.targets[self.offsets[v] as usize..self.offsets[v + 1] as usize]
    }
    #[inline]
    pub fn neighbour_edges(&self, v: usize) -> &[u32] {
        &self.adj_edge[self.offsets[v] as usize..self.offsets[v + 1] as usize]
    }
    pub fn degree(&self, v: usize) -> usize {
        (self.offsets[v + 1] - self.offsets[v]) as usize
    }

    /// Visit every triangle (u < v < w) of the complex.
    pub fn for_each_triangle(&self, mut f: impl FnMut(u32, u32, u32)) {
        for &(u, v) in &self.edges {
            let (a, b) = (self.neighbours(u as usize), self.neighbours(v as usize));
            let (mut i, mut j) = (a.partition_point(|&x| x <= v), b.partition_point(|&x| x <= v));
            while i < a.len() && j < b.len() {
                match a[i].cmp(&b[j]) {
                    std::cmp::Ordering::Less => i += 1,
                    std::cmp::Ordering::Greater => j += 1,
                    std::cmp::Ordering::Equal => {
                        f(u, v, a[i]);
                        i += 1;
                        j += 1;
                    }
                }
            }
        }
    }

    pub fn count_triangles(&self) -> usize {
        let mut n = 0;
        self.for_each_triangle(|_, _, _| n += 1);
        n
    }
}

fn csr(n: usize, edges: &[(u32, u32)]) -> (Vec<u32>, Vec<u32>, Vec<u32>) {
    let mut deg = vec![0u32; n + 1];
    for &(u, v) in edges {
        deg[u as usize] += 1;
        deg[v as usize] += 1;
    }
    let mut offsets = vec![0u32; n + 1];
    for v in 0..n {
        offsets[v + 1] = offsets[v] + deg[v];
    }
    let mut fill = offsets.clone();
    let mut targets = vec![0u32; offsets[n] as usize];
    let mut adj_edge = vec![0u32; offsets[n] as usize];
    for (e, &(u, v)) in edges.iter().enumerate() {
        for (a, b) in [(u, v), (v, u)] {
            let k = fill[a as usize] as usize;
            targets[k] = b;
            adj_edge[k] = e as u32;
            fill[a as usize] += 1;
        }
    }
    for v in 0..n {
        let (lo, hi) = (offsets[v] as usize, offsets[v + 1] as usize);
        let mut pairs: Vec<(u32, u32)> = targets[lo..hi].iter().copied().zip(adj_edge[lo..hi].iter().copied()).collect();
        pairs.sort_unstable();
        for (k, (t, e)) in pairs.into_iter().enumerate() {
            targets[lo + k] = t;
            adj_edge[lo + k] = e;
        }
    }
    (offsets, targets, adj_edge)
}

fn components(n: usize, edges: &[(u32, u32)]) -> (Vec<u32>, usize) {
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    for &(u, v) in edges {
        let (a, b) = (find(&mut parent, u), find(&mut parent, v));
        if a != b {
            parent[a.max(b) as usize] = a.min(b);
        }
    }
    // Label components 0.. in order of their smallest vertex.
    let mut label = vec![u32::MAX; n];
    let mut comp = vec![0u32; n];
    let mut next = 0u32;
    for (v, c) in comp.iter_mut().enumerate() {
        let r = find(&mut parent, v as u32) as usize;
        if label[r] == u32::MAX {
            label[r] = next;
            next += 1;
        }
        *c = label[r];
    }
    (comp, next as usize)
}

/// A connection radius from the data: the median distance to the k-th nearest neighbour over an
/// evenly spread subset of the vertices, so that a vertex has about k candidate neighbours.
pub fn auto_radius(tree: &KdTree, vertices: &[f64], dof: usize, k: usize) -> f64 {
    let n = vertices.len() / dof;
    let step = (n / 512).max(1);
    let mut d: Vec<f64> = (0..n).step_by(step).filter_map(|i| tree.nearest(&vertices[i * dof..(i + 1) * dof], k + 1).last().map(|x| x.1)).collect();
    if d.is_empty() {
        return 1.0;
    }
    d.sort_by(|a, b| a.total_cmp(b));
    d[d.len() / 2]
}

/// PRM* neighbour count for n samples in d dimensions: ceil(e (1 + 1/d) ln n).
pub fn prm_star_k(n: usize, d: usize) -> usize {
    let n = n.max(2) as f64;
    (std::f64::consts::E * (1.0 + 1.0 / d.max(1) as f64) * n.ln()).ceil() as usize
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::tests::room_checker;
    use crate::sampling::sample_free;

    #[test]
    fn complex_edges_are_valid_and_symmetric() {
        let c = room_checker();
        let (v, _) = sample_free(&c, 400, 1, 1_000_000, None).unwrap();
        let cx = Complex::build(&c, v, 3.0);
        assert!(cx.num_edges() > 400);
        let mut s = c.scratch();
        for (e, &(u, w)) in cx.edges.iter().enumerate() {
            assert!(u < w);
            assert!(cx.neighbours(u as usize).contains(&w));
            assert!(cx.neighbours(w as usize).contains(&u));
            assert!((cx.edge_len[e] - c.space.distance(cx.vertex(u as usize), cx.vertex(w as usize))).abs() < 1e-9);
            if e % 7 == 0 {
                assert!(c.motion_valid_brute_force(cx.vertex(u as usize), cx.vertex(w as usize), &mut s));
            }
        }
        // The wall splits nothing: the door joins the halves.
        let big = cx.component.iter().filter(|&&k| k == 0).count();
        assert!(big > 380, "largest component has {big} of 400");
    }

    #[test]
    fn triangles_are_cliques() {
        let c = room_checker();
        let (v, _) = sample_free(&c, 200, 2, 1_000_000, None).unwrap();
        let cx = Complex::build(&c, v, 3.0);
        let mut count = 0;
        cx.for_each_triangle(|a, b, w| {
            assert!(a < b && b < w);
            assert!(cx.neighbours(a as usize).contains(&b));
            assert!(cx.neighbours(a as usize).contains(&w));
            assert!(cx.neighbours(b as usize).contains(&w));
            count += 1;
        });
        // Brute-force count.
        let n = cx.num_vertices();
        let mut brute = 0;
        for a in 0..n {
            for &b in cx.neighbours(a) {
                for &w in cx.neighbours(b as usize) {
                    if (a as u32) < b && b < w && cx.neighbours(a).contains(&w) {
                        brute += 1;
                    }
                }
            }
        }
        assert_eq!(count, brute);
        assert!(count > 0);
    }
}
