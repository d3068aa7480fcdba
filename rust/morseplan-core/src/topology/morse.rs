//! The discrete Morse function on the obstacle-surface samples and what the planner draws from
//! it (DESIGN.md, "Definitions the implementation follows"):
//!
//! * D(y): distance from obstacle sample y to the nearest free roadmap vertex;
//! * Gamma(y, omega): number of roadmap vertices within omega of y;
//! * f(y) = D(y) * Gamma(y, omega) (paper, eq. 3);
//! * critical points: y with f(y) > 0, at least one obstacle neighbour within the critical
//!   radius, and f(y) the minimum or maximum of f over y and those neighbours; candidates
//!   closer than 2 * omega are merged, keeping the most prominent (largest |ln f(y) - mean
//!   ln f(neighbours)|, ties by lowest index), so accepted points are more than 2 * omega apart;
//! * FC(cp): roadmap vertices within omega of cp (disjoint because of the separation);
//! * regions: a level-synchronous breadth-first flood fill over roadmap edges from all FC sets
//!   at once; a vertex takes the critical point whose front reaches it first, ties to the lowest
//!   critical-point id; vertices no front reaches get none.

use crate::collision::Checker;
use crate::graph::complex::Complex;
use crate::graph::kdtree::KdTree;
use crate::graph::search::NONE;
use crate::progress::{cancelled, report, Progress};
use crate::sampling::sample_obstacle_surface;
use rayon::prelude::*;
use std::time::Instant;

#[derive(Clone, Debug)]
pub struct MorseParams {
    pub omega: f64,
    pub critical_radius: f64,
    pub obstacle_target: usize,
    pub segment_length: f64,
    pub seed: u64,
    pub max_segments: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Extremum {
    Minimum,
    Maximum,
}

#[derive(Clone, Debug, Default)]
pub struct TopologyTimings {
    pub obstacle_points_s: f64,
    pub morse_s: f64,
    pub regions_s: f64,
}

/// What a topology is made of, less what is derived from it (FC owners, region members).
pub struct TopologyParts {
    pub dof: usize,
    pub omega: f64,
    pub critical_radius: f64,
    pub obstacle_points: Vec<f64>,
    pub segments: usize,
    pub d: Vec<f64>,
    pub gamma: Vec<u32>,
    pub f: Vec<f64>,
    pub critical: Vec<u32>,
    pub kind: Vec<Extremum>,
    pub feasible: Vec<Vec<u32>>,
    pub region: Vec<u32>,
    pub timings: TopologyTimings,
}

pub struct Topology {
    pub dof: usize,
    pub omega: f64,
    pub critical_radius: f64,
    /// UOBPRM obstacle configurations (flat, m x dof).
    pub obstacle_points: Vec<f64>,
    pub segments: usize,
    pub d: Vec<f64>,
    pub gamma: Vec<u32>,
    pub f: Vec<f64>,
    /// Critical points as indices into the obstacle points, and whether each is a min or max.
    pub critical: Vec<u32>,
    pub kind: Vec<Extremum>,
    /// FC(cp): sorted roadmap vertex ids.
    pub feasible: Vec<Vec<u32>>,
    /// Per roadmap vertex: the critical point whose FC set holds it (NONE if none).
    pub fc_of: Vec<u32>,
    /// Per roadmap vertex: its region (critical point id), NONE when no front reaches it.
    pub region: Vec<u32>,
    /// Per region (critical point id): its vertices, ascending (deflection's sub-complexes).
    pub members: Vec<Vec<u32>>,
    pub timings: TopologyTimings,
}

impl Topology {
    pub fn build(checker: &Checker, cx: &Complex, p: &MorseParams, progress: Option<&Progress>) -> Topology {
        let t0 = Instant::now();
        report(progress, |x| x.start(3, p.obstacle_target as u64));
        let (obstacle_points, segments) = sample_obstacle_surface(checker, p.obstacle_target, p.segment_length, p.seed, p.max_segments, progress);
        let t1 = Instant::now();
        report(progress, |x| x.start(4, 1));
        let mut topo = Self::from_obstacle_points_reporting(cx, obstacle_points, p.omega, p.critical_radius, progress);
        topo.segments = segments;
        topo.timings.obstacle_points_s = (t1 - t0).as_secs_f64();
        topo
    }

    /// Everything after UOBPRM, from given obstacle points (also used by tests).
    pub fn from_obstacle_points(cx: &Complex, obstacle_points: Vec<f64>, omega: f64, critical_radius: f64) -> Topology {
        Self::from_obstacle_points_reporting(cx, obstacle_points, omega, critical_radius, None)
    }

    /// `from_obstacle_points` whose loops stop early (an incomplete result the caller discards)
    /// when the progress' cancel flag is set.
    pub fn from_obstacle_points_reporting(cx: &Complex, obstacle_points: Vec<f64>, omega: f64, critical_radius: f64, progress: Option<&Progress>) -> Topology {
        let dof = cx.dof;
        let t1 = Instant::now();
        let m = obstacle_points.len() / dof.max(1);
        let y = |i: usize| &obstacle_points[i * dof..(i + 1) * dof];
        let (d, gamma): (Vec<f64>, Vec<u32>) = (0..m)
            .into_par_iter()
            .map(|i| {
                if cancelled(progress) {
                    return (f64::INFINITY, 0);
                }
                let d = cx.kdtree.nearest(y(i), 1).first().map_or(f64::INFINITY, |x| x.1);
                (d, cx.kdtree.within(y(i), omega).len() as u32)
            })
            .unzip();
        let f: Vec<f64> = d.iter().zip(&gamma).map(|(d, g)| if d.is_finite() { d * *g as f64 } else { 0.0 }).collect();
        let space_tree = obstacle_tree(cx, &obstacle_points);
        let candidates = local_extrema(&space_tree, &obstacle_points, dof, &f, critical_radius, progress);
        let (critical, kind) = merge_candidates(&obstacle_points, dof, cx, &candidates, omega);
        let t2 = Instant::now();
        let feasible: Vec<Vec<u32>> = critical.par_iter().map(|&c| cx.kdtree.within(y(c as usize), omega).into_iter().map(|x| x.0).collect()).collect();
        let region = flood_regions(cx, &fc_of_sets(cx.num_vertices(), &feasible));
        let t3 = Instant::now();
        let timings = TopologyTimings { obstacle_points_s: 0.0, morse_s: (t2 - t1).as_secs_f64(), regions_s: (t3 - t2).as_secs_f64() };
        let parts = TopologyParts { dof, omega, critical_radius, obstacle_points, segments: 0, d, gamma, f, critical, kind, feasible, region, timings };
        Self::from_parts(cx.num_vertices(), parts)
    }

    /// A topology from its stored parts (a saved roadmap); the per-vertex FC owner and the
    /// region member lists are derived again. The caller has checked the parts.
    pub fn from_parts(num_vertices: usize, p: TopologyParts) -> Topology {
        let fc_of = fc_of_sets(num_vertices, &p.feasible);
        let members = region_members(&p.region, p.critical.len());
        Topology {
            dof: p.dof,
            omega: p.omega,
            critical_radius: p.critical_radius,
            obstacle_points: p.obstacle_points,
            segments: p.segments,
            d: p.d,
            gamma: p.gamma,
            f: p.f,
            critical: p.critical,
            kind: p.kind,
            feasible: p.feasible,
            fc_of,
            region: p.region,
            members,
            timings: p.timings,
        }
    }

    pub fn num_critical(&self) -> usize {
        self.critical.len()
    }

    pub fn critical_config(&self, c: usize) -> &[f64] {
        let i = self.critical[c] as usize;
        &self.obstacle_points[i * self.dof..(i + 1) * self.dof]
    }

    pub fn num_regions(&self) -> usize {
        let mut seen = vec![false; self.critical.len()];
        for &r in &self.region {
            if r != NONE {
                seen[r as usize] = true;
            }
        }
        seen.iter().filter(|&&s| s).count()
    }
}

/// Per vertex: the critical point whose FC set holds it (NONE if none).
fn fc_of_sets(num_vertices: usize, feasible: &[Vec<u32>]) -> Vec<u32> {
    let mut fc_of = vec![NONE; num_vertices];
    for (c, set) in feasible.iter().enumerate() {
        for &v in set {
            // Sets are disjoint by construction; keep the lower id if rounding ever disagrees.
            if fc_of[v as usize] == NONE {
                fc_of[v as usize] = c as u32;
            }
        }
    }
    fc_of
}

fn region_members(region: &[u32], regions: usize) -> Vec<Vec<u32>> {
    let mut members = vec![Vec::new(); regions];
    for (v, &r) in region.iter().enumerate() {
        if r != NONE {
            members[r as usize].push(v as u32);
        }
    }
    members
}

/// A kd-tree over the obstacle points, in the roadmap's metric.
fn obstacle_tree(cx: &Complex, pts: &[f64]) -> KdTree {
    KdTree::new(&cx.space, pts)
}

/// Indices of obstacle points that are local extrema of f among their neighbours within r.
fn local_extrema(tree: &KdTree, pts: &[f64], dof: usize, f: &[f64], r: f64, progress: Option<&Progress>) -> Vec<(u32, Extremum, f64)> {
    let m = f.len();
    (0..m)
        .into_par_iter()
        .filter_map(|i| {
            if f[i] <= 0.0 || cancelled(progress) {
                return None;
            }
            let nb = tree.within(&pts[i * dof..(i + 1) * dof], r);
            let others: Vec<f64> = nb.iter().filter(|x| x.0 as usize != i).map(|x| f[x.0 as usize]).collect();
            if others.is_empty() {
                return None;
            }
            let mx = others.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let mn = others.iter().cloned().fold(f64::INFINITY, f64::min);
            let kind = if f[i] >= mx {
                Extremum::Maximum
            } else if f[i] <= mn {
                Extremum::Minimum
            } else {
                return None;
            };
            let mean_ln = others.iter().map(|v| v.max(1e-300).ln()).sum::<f64>() / others.len() as f64;
            Some((i as u32, kind, (f[i].ln() - mean_ln).abs()))
        })
        .collect()
}

/// Non-maximum suppression at 2 * omega, most prominent first.
fn merge_candidates(pts: &[f64], dof: usize, cx: &Complex, cands: &[(u32, Extremum, f64)], omega: f64) -> (Vec<u32>, Vec<Extremum>) {
    let mut order: Vec<usize> = (0..cands.len()).collect();
    order.sort_by(|&a, &b| cands[b].2.total_cmp(&cands[a].2).then(cands[a].0.cmp(&cands[b].0)));
    let cand_pts: Vec<f64> = cands.iter().flat_map(|c| pts[c.0 as usize * dof..(c.0 as usize + 1) * dof].iter().copied()).collect();
    let tree = KdTree::new(&cx.space, &cand_pts);
    let mut suppressed = vec![false; cands.len()];
    let mut critical = Vec::new();
    let mut kind = Vec::new();
    for &k in &order {
        if suppressed[k] {
            continue;
        }
        critical.push(cands[k].0);
        kind.push(cands[k].1);
        for (j, _) in tree.within(&cand_pts[k * dof..(k + 1) * dof], 2.0 * omega) {
            suppressed[j as usize] = true;
        }
    }
    (critical, kind)
}

/// Multi-source, level-synchronous BFS from every FC vertex (ties: lowest critical-point id).
pub fn flood_regions(cx: &Complex, fc_of: &[u32]) -> Vec<u32> {
    let n = cx.num_vertices();
    let mut region = fc_of.to_vec();
    let mut frontier: Vec<u32> = (0..n as u32).filter(|&v| region[v as usize] != NONE).collect();
    let mut proposal = vec![NONE; n];
    while !frontier.is_empty() {
        let mut touched = Vec::new();
        for &u in &frontier {
            let lu = region[u as usize];
            for &w in cx.neighbours(u as usize) {
                if region[w as usize] == NONE {
                    if proposal[w as usize] == NONE {
                        touched.push(w);
                    }
                    proposal[w as usize] = proposal[w as usize].min(lu);
                }
            }
        }
        touched.sort_unstable();
        for &w in &touched {
            region[w as usize] = proposal[w as usize];
            proposal[w as usize] = NONE;
        }
        frontier = touched;
    }
    region
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::tests::room_checker;
    use crate::sampling::sample_free;

    fn topo() -> (Complex, Topology) {
        let c = room_checker();
        let (v, _) = sample_free(&c, 1500, 3, 1_000_000, None).unwrap();
        let cx = Complex::build(&c, v, 2.0);
        let p = MorseParams { omega: 2.0, critical_radius: 2.0, obstacle_target: 800, segment_length: 2.0, seed: 3, max_segments: 1_000_000 };
        let t = Topology::build(&c, &cx, &p, None);
        (cx, t)
    }

    #[test]
    fn morse_values_follow_their_definition() {
        let (cx, t) = topo();
        let dof = 3;
        for i in (0..t.f.len()).step_by(37) {
            let y = &t.obstacle_points[i * dof..(i + 1) * dof];
            let brute_d = (0..cx.num_vertices()).map(|v| cx.space.distance(y, cx.vertex(v))).fold(f64::INFINITY, f64::min);
            let brute_g = (0..cx.num_vertices()).filter(|&v| cx.space.distance(y, cx.vertex(v)) <= t.omega).count();
            assert!((t.d[i] - brute_d).abs() < 1e-9);
            assert_eq!(t.gamma[i] as usize, brute_g);
            assert!((t.f[i] - brute_d * brute_g as f64).abs() < 1e-9);
        }
    }

    #[test]
    fn critical_points_are_separated_and_fc_sets_disjoint() {
        let (cx, t) = topo();
        assert!(t.num_critical() > 0);
        for a in 0..t.num_critical() {
            for b in a + 1..t.num_critical() {
                let d = cx.space.distance(t.critical_config(a), t.critical_config(b));
                assert!(d > 2.0 * t.omega, "critical points {a} and {b} are {d} apart");
            }
        }
        let mut owner = vec![usize::MAX; cx.num_vertices()];
        for (c, set) in t.feasible.iter().enumerate() {
            for &v in set {
                assert_eq!(owner[v as usize], usize::MAX, "vertex {v} in two FC sets");
                owner[v as usize] = c;
            }
        }
        // Every vertex connected to an FC set has exactly one region.
        for v in 0..cx.num_vertices() {
            let reachable = t.feasible.iter().flatten().any(|&u| cx.component[u as usize] == cx.component[v]);
            assert_eq!(t.region[v] != NONE, reachable);
        }
        // The member lists are the regions, vertex by vertex.
        for (r, members) in t.members.iter().enumerate() {
            assert!(members.windows(2).all(|w| w[0] < w[1]));
            assert!(members.iter().all(|&v| t.region[v as usize] == r as u32));
        }
        assert_eq!(t.members.iter().map(Vec::len).sum::<usize>(), t.region.iter().filter(|&&r| r != NONE).count());
    }
}
