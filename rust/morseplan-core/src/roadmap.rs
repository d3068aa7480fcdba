//! The roadmap a user builds once per static scene and queries many times: free samples, the
//! Vietoris-Rips complex, and (by default) the Morse topology. Also connects query endpoints.

use crate::collision::{Checker, ValidationMode, World};
use crate::error::{fmt_config, require_positive, CoreError, Result};
use crate::graph::complex::{auto_radius, prm_star_k, Complex};
use crate::graph::kdtree::KdTree;
use crate::graph::search::{shortest_path, shortest_path_lazy, GraphPath, LazyOutcome, Mask, Overlay, QueryGraph, SearchWs, Verdict};
use crate::limits::{candidate_bytes, obstacle_point_bytes, vertex_bytes, Limits, MAX_EDGES, MAX_VERTICES};
use crate::progress::{check_cancelled, report, Progress};
use crate::robot::{default_position_resolution, RobotModel, DEFAULT_ANGULAR_RESOLUTION};
use crate::sampling::sample_free;
use crate::space::ConfigSpace;
use crate::topology::diverse::{diverse_paths, DiverseParams, DiverseSet};
use crate::topology::morse::{MorseParams, Topology};
use crate::topology::winding::PlanarLabels;
use rayon::prelude::*;
use std::sync::Arc;
use std::time::Instant;

#[derive(Clone, Debug)]
pub struct BuildParams {
    pub samples: usize,
    pub seed: u64,
    /// Connection radius; None = automatic (median distance to the k-th neighbour).
    pub radius: Option<f64>,
    /// Neighbour count the automatic radius aims at; None = PRM* (e (1 + 1/d) ln n).
    pub neighbours: Option<usize>,
    pub topology: bool,
    /// Morse density radius; None = the connection radius.
    pub omega: Option<f64>,
    pub critical_radius: Option<f64>,
    /// UOBPRM target count; None = samples / 2.
    pub obstacle_points: Option<usize>,
    /// UOBPRM segment length; None = the connection radius.
    pub segment_length: Option<f64>,
    /// Position and angle step of the space's resolution; None = the robot's defaults.
    pub resolution: Option<(f64, f64)>,
    /// Metric weights; None = the robot's defaults.
    pub weights: Option<Vec<f64>>,
    /// The motion validation rule the roadmap was built with (recorded from its checker).
    pub validation: ValidationMode,
    /// Where to report progress (read by another thread); its cancel flag stops the build.
    pub progress: Option<Arc<Progress>>,
    pub limits: Limits,
}

impl BuildParams {
    pub fn new(samples: usize, seed: u64) -> Self {
        BuildParams {
            samples,
            seed,
            radius: None,
            neighbours: None,
            topology: true,
            omega: None,
            critical_radius: None,
            obstacle_points: None,
            segment_length: None,
            resolution: None,
            weights: None,
            validation: ValidationMode::Resolution,
            progress: None,
            limits: Limits::default(),
        }
    }

    fn validate(&self) -> Result<()> {
        if self.samples == 0 {
            return Err(CoreError::config("samples", 0, "must be > 0"));
        }
        for (name, v) in [("radius", self.radius), ("omega", self.omega), ("critical_radius", self.critical_radius), ("segment_length", self.segment_length)] {
            if let Some(v) = v {
                require_positive(name, v)?;
            }
        }
        match self.neighbours {
            Some(0) => return Err(CoreError::config("neighbours", 0, "must be > 0")),
            // The radius is the median distance to the k-th nearest neighbour: among n samples
            // there are n - 1 (a larger k gave radius 0 and a roadmap without edges).
            Some(k) if k > self.samples - 1 => {
                let why =
                    format!("must be at most samples - 1 = {}: the radius is the median distance to the k-th nearest of the other samples", self.samples - 1);
                return Err(CoreError::config("neighbours", k, why));
            }
            _ => {}
        }
        if self.obstacle_points == Some(0) {
            return Err(CoreError::config("obstacle_points", 0, "must be > 0"));
        }
        self.limits.validate()
    }

    fn obstacle_target(&self) -> usize {
        self.obstacle_points.unwrap_or((self.samples / 2).max(1))
    }

    /// Limits that the counts alone decide, before anything is sampled.
    fn check_sizes(&self, dof: usize) -> Result<()> {
        let n = self.samples as u64;
        self.limits.check_memory("samples", n, vertex_bytes(n, dof), &format!("{n} samples of {dof} DOF"))?;
        if n > MAX_VERTICES {
            return Err(CoreError::config("samples", n, format!("a roadmap holds at most {MAX_VERTICES} vertices (32-bit ids)")));
        }
        if self.topology {
            let m = self.obstacle_target() as u64;
            let field = if self.obstacle_points.is_some() { "obstacle_points" } else { "samples" };
            let bytes = vertex_bytes(n, dof) + obstacle_point_bytes(m, dof);
            self.limits.check_memory(field, m, bytes, &format!("{n} samples and {m} obstacle-surface samples of {dof} DOF"))?;
        }
        Ok(())
    }

    /// Limits on the work per straight motion, once the connection radius is known.
    fn check_motions(&self, checker: &Checker, radius: f64) -> Result<()> {
        let auto = if self.radius.is_none() { " (automatic)" } else { "" };
        self.limits.check_motion(&checker.space, "radius", radius, true, &format!("a roadmap edge at the connection radius {radius:.6e}{auto}"))?;
        if self.topology {
            let (field, length) = match self.segment_length {
                Some(l) => ("segment_length", l),
                None => ("radius", radius),
            };
            self.limits.check_motion(&checker.space, field, length, false, &format!("a UOBPRM segment of length {length:.6e}"))?;
        }
        Ok(())
    }
}

/// Probe vertices of the edge-count estimate.
const EDGE_PROBES: usize = 64;

/// Expected candidate edges (pairs within the radius): the mean neighbour count of a few
/// vertices spread over the samples, times n / 2.
fn expected_candidates(tree: &KdTree, vertices: &[f64], dof: usize, radius: f64) -> f64 {
    let n = vertices.len() / dof.max(1);
    if n < 2 {
        return 0.0;
    }
    let step = (n / EDGE_PROBES).max(1);
    let probes: Vec<usize> = (0..n).step_by(step).take(EDGE_PROBES).collect();
    let mean =
        probes.par_iter().map(|&i| tree.within(&vertices[i * dof..(i + 1) * dof], radius).len().saturating_sub(1) as f64).sum::<f64>() / probes.len() as f64;
    mean * n as f64 / 2.0
}

fn check_edges(limits: &Limits, p: &BuildParams, n: usize, dof: usize, candidates: f64, radius: f64) -> Result<()> {
    let field = if p.radius.is_some() { "radius" } else { "samples" };
    let value = if p.radius.is_some() { radius.to_string() } else { n.to_string() };
    if candidates > MAX_EDGES as f64 {
        return Err(CoreError::config(
            field,
            value,
            format!("about {candidates:.3e} candidate edges expected, more than the {MAX_EDGES} a roadmap can index (32-bit offsets): lower {field}"),
        ));
    }
    let bytes = vertex_bytes(n as u64, dof) + candidate_bytes(candidates);
    limits.check_memory(field, value, bytes, &format!("{n} vertices and about {candidates:.3e} candidate edges (radius {radius:.6e})"))
}

/// The configuration space of `robot` in `world` for a build: the robot's DOFs bounded by the
/// world's boundary, at the given resolution (position, angle) and metric weights, or the
/// robot's defaults. Saved roadmaps rebuild it from their parameters to check it.
pub fn config_space(world: &World, robot: &RobotModel, resolution: Option<(f64, f64)>, weights: Option<&[f64]>) -> Result<ConfigSpace> {
    let (pos, ang) = resolution.unwrap_or((default_position_resolution(robot), DEFAULT_ANGULAR_RESOLUTION));
    require_positive("resolution[0]", pos)?;
    require_positive("resolution[1]", ang)?;
    let mut space = robot.space(&world.bounds, pos, ang);
    if let Some(w) = weights {
        space.weights = w.to_vec();
    }
    space.validate()?;
    Ok(space)
}

#[derive(Clone, Debug, Default)]
pub struct BuildStats {
    pub sampling_s: f64,
    pub complex_s: f64,
    pub obstacle_points_s: f64,
    pub morse_s: f64,
    pub regions_s: f64,
    pub total_s: f64,
    pub attempts: usize,
    pub candidates: usize,
    pub collision_checks: u64,
    pub radius: f64,
    pub radius_auto: bool,
}

pub struct Roadmap {
    pub checker: Arc<Checker>,
    pub complex: Complex,
    pub topology: Option<Topology>,
    pub stats: BuildStats,
    pub params: BuildParams,
    /// Edges whose motions this process has validated: every edge of a roadmap it built, and of
    /// a roadmap read from a file those checked since (`verify_motions`); a file vouches for
    /// its edges only until one of them is returned in a path.
    pub verified: EdgeProof,
}

/// Which edges' motions are known valid.
#[derive(Debug, Default)]
pub struct EdgeProof {
    /// All of them (a roadmap built here).
    all: bool,
    checked: std::sync::Mutex<std::collections::HashSet<(u32, u32)>>,
}

impl EdgeProof {
    /// Has the motion between vertices u and v been validated since (tests)?
    #[cfg(test)]
    pub(crate) fn has_checked(&self, u: u32, v: u32) -> bool {
        self.checked.lock().unwrap_or_else(|e| e.into_inner()).contains(&(u.min(v), u.max(v)))
    }

    /// Every edge validated (the build validated them).
    pub fn all() -> Self {
        EdgeProof { all: true, ..Default::default() }
    }

    /// None validated yet (a roadmap read from a file).
    pub fn none() -> Self {
        EdgeProof::default()
    }
}

/// Why a query found no path (a result, not an error).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoPath {
    StartNotConnected,
    GoalNotConnected,
    Disconnected,
}

impl NoPath {
    pub fn message(&self) -> &'static str {
        match self {
            NoPath::StartNotConnected => "the start could not be joined to the roadmap by a valid edge",
            NoPath::GoalNotConnected => "the goal could not be joined to the roadmap by a valid edge",
            NoPath::Disconnected => "start and goal are in different connected components of the roadmap",
        }
    }
}

/// Roadmap samples when none are said.
pub const DEFAULT_SAMPLES: usize = 10_000;

/// How many nearest vertices, besides those within the radius, a query endpoint tries.
const CONNECT_K: usize = 16;
/// Links a lazy static query checks together after one of its answer's links proved invalid.
const LAZY_BATCH: usize = 8;

impl Roadmap {
    /// The first of the roadmap edges (u, v) given whose motion is invalid, validating those not
    /// validated yet (in the checker's mode) and remembering the valid ones. A roadmap read from
    /// a file calls this on the edges of every path it returns, so a modified file cannot
    /// hand out a motion through an obstacle.
    pub fn verify_motions(&self, edges: &[(u32, u32)]) -> Option<(u32, u32)> {
        if self.verified.all {
            return None;
        }
        let todo: Vec<(u32, u32)> = {
            let done = self.verified.checked.lock().unwrap_or_else(|e| e.into_inner());
            edges.iter().map(|&(u, v)| (u.min(v), u.max(v))).filter(|e| !done.contains(e)).collect()
        };
        let mut s = self.checker.scratch();
        let n = self.complex.num_vertices() as u32;
        for &(u, v) in &todo {
            if v >= n || !self.checker.motion_valid(self.complex.vertex(u as usize), self.complex.vertex(v as usize), true, &mut s) {
                return Some((u, v));
            }
            self.verified.checked.lock().unwrap_or_else(|e| e.into_inner()).insert((u, v));
        }
        None
    }

    pub fn build(checker: Arc<Checker>, p: &BuildParams) -> Result<Roadmap> {
        p.validate()?;
        let t0 = Instant::now();
        let dof = checker.space.dof();
        p.check_sizes(dof)?;
        let progress = p.progress.as_deref();
        report(progress, |x| x.start(1, p.samples as u64));
        let (vertices, attempts) = sample_free(&checker, p.samples, p.seed, p.samples.saturating_mul(200).max(100_000), progress)?;
        check_cancelled(progress)?;
        let t1 = Instant::now();
        let n = vertices.len() / dof.max(1);
        let tree = KdTree::new(&checker.space, &vertices);
        let radius = match p.radius {
            Some(r) => r,
            None => {
                let k = p.neighbours.unwrap_or_else(|| prm_star_k(n, dof));
                auto_radius(&tree, &vertices, dof, k)
            }
        };
        p.check_motions(&checker, radius)?;
        check_edges(&p.limits, p, n, dof, expected_candidates(&tree, &vertices, dof, radius), radius)?;
        check_cancelled(progress)?;
        let complex = Complex::build_with_tree(&checker, vertices, tree, radius, progress);
        check_cancelled(progress)?;
        let t2 = Instant::now();
        let topology = match p.topology {
            true => {
                let mp = MorseParams {
                    omega: p.omega.unwrap_or(radius),
                    critical_radius: p.critical_radius.or(p.omega).unwrap_or(radius),
                    obstacle_target: p.obstacle_target(),
                    segment_length: p.segment_length.unwrap_or(radius),
                    seed: p.seed,
                    max_segments: p.samples.saturating_mul(100).max(100_000),
                };
                let topo = Topology::build(&checker, &complex, &mp, progress);
                check_cancelled(progress)?;
                Some(topo)
            }
            false => None,
        };
        let total = t0.elapsed().as_secs_f64();
        let tt = topology.as_ref().map(|t| t.timings.clone()).unwrap_or_default();
        let stats = BuildStats {
            sampling_s: (t1 - t0).as_secs_f64(),
            complex_s: (t2 - t1).as_secs_f64(),
            obstacle_points_s: tt.obstacle_points_s,
            morse_s: tt.morse_s,
            regions_s: tt.regions_s,
            total_s: total,
            attempts,
            candidates: complex.candidates,
            collision_checks: complex.collision_checks,
            radius,
            radius_auto: p.radius.is_none(),
        };
        let mut params = p.clone();
        params.validation = checker.mode;
        Ok(Roadmap { checker, complex, topology, stats, params, verified: EdgeProof::all() })
    }

    /// Check a query endpoint: length, finiteness, bounds, collision.
    pub fn check_endpoint(&self, field: &str, q: &[f64]) -> Result<()> {
        self.checker.space.check_config(field, q)?;
        let mut s = self.checker.scratch();
        if !self.checker.is_valid(q, &mut s) {
            return Err(CoreError::query(field, fmt_config(q), "configuration is in collision with the static scene"));
        }
        Ok(())
    }

    /// Join a configuration to the roadmap: vertices within the radius and its nearest
    /// neighbours, each by a validated straight edge.
    pub fn links(&self, q: &[f64]) -> Vec<(u32, f64)> {
        self.valid_links(q, &self.link_candidates(q))
    }

    /// The candidates whose straight motion from q is valid (checked in parallel).
    fn valid_links(&self, q: &[f64], cands: &[(u32, f64)]) -> Vec<(u32, f64)> {
        let (cx, checker) = (&self.complex, &self.checker);
        let ok: Vec<bool> = cands.par_iter().map_init(|| checker.scratch(), |s, &(v, _)| checker.motion_valid(q, cx.vertex(v as usize), false, s)).collect();
        cands.iter().zip(ok).filter(|(_, ok)| *ok).map(|(c, _)| *c).collect()
    }

    /// The vertices a configuration may be linked to, not validated yet: those within the
    /// radius and its nearest neighbours, by vertex id, with their distances. A far nearest
    /// vertex whose motion would exceed the work limit is left out.
    fn link_candidates(&self, q: &[f64]) -> Vec<(u32, f64)> {
        let cx = &self.complex;
        let mut cands = cx.kdtree.within(q, cx.radius);
        cands.extend(cx.kdtree.nearest(q, CONNECT_K));
        cands.sort_by_key(|a| a.0);
        cands.dedup_by_key(|x| x.0);
        cands.retain(|&(v, _)| self.params.limits.motion_allowed(&self.checker.space, q, cx.vertex(v as usize)));
        cands
    }

    /// Shortest static path from start to goal, as `shortest` over `overlay` finds it (the
    /// same length), with the endpoints' links validated lazily: the search runs over every
    /// candidate link and validates only the links its answer uses; after an invalid link it
    /// validates the endpoint's `LAZY_BATCH` most promising other candidates (in parallel), and
    /// searches again until the answer's links are valid. A query then validates a few links
    /// instead of dozens (certified arm motions cost 0.1-0.3 ms each). When no path exists
    /// over the candidate links, the eager overlay (with local growth, polling `cancel`)
    /// decides. Returns the
    /// path and its configurations (flat), or why there is none.
    pub fn query(
        &self,
        start: &[f64],
        goal: &[f64],
        cancel: Option<&crate::progress::Cancel>,
        ws: &mut SearchWs,
    ) -> Result<std::result::Result<(GraphPath, Vec<f64>), NoPath>> {
        self.check_endpoint("start", start)?;
        self.check_endpoint("goal", goal)?;
        let (cx, space) = (&self.complex, &self.checker.space);
        let mut s = self.checker.scratch();
        let mut links = [self.link_candidates(start), self.link_candidates(goal)];
        let mut direct = self.params.limits.motion_allowed(space, start, goal).then(|| space.distance(start, goal));
        let mut proven: [Vec<u32>; 2] = [Vec::new(), Vec::new()];
        let (mut direct_proven, mut direct_failed) = (false, false);
        // The search runs from the endpoint with fewer candidate links: an invalid link of
        // the other (the target) costs no new search (`shortest_path_lazy`).
        let from_goal = links[0].len() > links[1].len();
        let (src_side, dst_side) = if from_goal { (1, 0) } else { (0, 1) };
        let ends = [start, goal];
        loop {
            let ov = Overlay::new(cx, start.to_vec(), goal.to_vec(), links[0].clone(), links[1].clone(), direct);
            let g = QueryGraph::new(cx, &ov);
            let (src, dst) = if from_goal { (ov.goal_node(), ov.start_node()) } else { (ov.start_node(), ov.goal_node()) };
            let mut invalid: Vec<(usize, u32)> = Vec::new();
            let outcome = shortest_path_lazy(&g, src, dst, space, ws, |path| {
                let k = path.nodes.len();
                if k == 2 {
                    direct_proven = direct_proven || self.checker.motion_valid(start, goal, false, &mut s);
                    direct_failed = !direct_proven;
                    return if direct_proven { Verdict::Accept } else { Verdict::DropLast };
                }
                let (first, last) = (path.nodes[1], path.nodes[k - 2]);
                if !proven[src_side].contains(&first) {
                    if !self.checker.motion_valid(ends[src_side], cx.vertex(first as usize), false, &mut s) {
                        invalid.push((src_side, first));
                        return Verdict::Restart;
                    }
                    proven[src_side].push(first);
                }
                if !proven[dst_side].contains(&last) {
                    if !self.checker.motion_valid(ends[dst_side], cx.vertex(last as usize), false, &mut s) {
                        invalid.push((dst_side, last));
                        return Verdict::DropLast;
                    }
                    proven[dst_side].push(last);
                }
                Verdict::Accept
            });
            // What the search ruled out stays out of the next searches.
            for &(side, v) in &invalid {
                links[side].retain(|l| l.0 != v);
            }
            if direct_failed {
                direct = None;
            }
            match outcome {
                LazyOutcome::Found(mut path) => {
                    if from_goal {
                        path.nodes.reverse();
                        path.edges.reverse();
                    }
                    let configs = self.path_configs(&ov, &path);
                    return Ok(Ok((path, configs)));
                }
                LazyOutcome::NoPath => break,
                LazyOutcome::Restart => {
                    // A search costs more than a link check: after an invalid link of the
                    // source, its next most promising candidates (link plus the straight
                    // distance on to the other end) are checked together, in parallel.
                    let (q, other) = (ends[src_side], ends[dst_side]);
                    let mut next: Vec<(f64, (u32, f64))> = links[src_side]
                        .iter()
                        .filter(|l| !proven[src_side].contains(&l.0))
                        .map(|&l| (l.1 + space.distance(cx.vertex(l.0 as usize), other), l))
                        .collect();
                    next.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1 .0.cmp(&b.1 .0)));
                    let batch: Vec<(u32, f64)> = next.iter().take(LAZY_BATCH).map(|x| x.1).collect();
                    let good = self.valid_links(q, &batch);
                    links[src_side].retain(|l| !batch.iter().any(|b| b.0 == l.0) || good.iter().any(|g| g.0 == l.0));
                    proven[src_side].extend(good.iter().map(|g| g.0));
                }
            }
        }
        let ov = self.overlay_or_cancel(start, goal, cancel)?;
        if let Some(c) = cancel {
            c.check()?;
        }
        Ok(self.shortest(&ov, ws).map(|path| {
            let configs = self.path_configs(&ov, &path);
            (path, configs)
        }))
    }

    /// Validate both endpoints and join them to the roadmap: by straight links, and where those
    /// leave them unconnected, by a local tree (`crate::grow`) of at most
    /// `LOCAL_GROWTH_NODES` nodes.
    pub fn overlay(&self, start: &[f64], goal: &[f64]) -> Result<Overlay> {
        self.overlay_or_cancel(start, goal, None)
    }

    /// `overlay`, with local growth polling `cancel` (a set flag ends it without a connection;
    /// the caller reports the interruption).
    pub fn overlay_or_cancel(&self, start: &[f64], goal: &[f64], cancel: Option<&crate::progress::Cancel>) -> Result<Overlay> {
        self.check_endpoint("start", start)?;
        self.check_endpoint("goal", goal)?;
        let sl = self.links(start);
        let gl = self.links(goal);
        let mut s = self.checker.scratch();
        let allowed = self.params.limits.motion_allowed(&self.checker.space, start, goal);
        let direct = (allowed && self.checker.motion_valid(start, goal, false, &mut s)).then(|| self.checker.space.distance(start, goal));
        let ov = Overlay::new(&self.complex, start.to_vec(), goal.to_vec(), sl, gl, direct);
        let ctx = crate::grow::Context { checker: &self.checker, complex: &self.complex, limits: &self.params.limits, seed: self.params.seed, cancel };
        Ok(crate::grow::join_locally(&ctx, ov, crate::grow::LOCAL_GROWTH_NODES))
    }

    /// Shortest static path (A*), or why there is none.
    pub fn shortest(&self, ov: &Overlay, ws: &mut SearchWs) -> std::result::Result<GraphPath, NoPath> {
        if ov.direct.is_none() && ov.local().is_empty() {
            if ov.start_links.is_empty() {
                return Err(NoPath::StartNotConnected);
            }
            if ov.goal_links.is_empty() {
                return Err(NoPath::GoalNotConnected);
            }
        }
        let g = QueryGraph::new(&self.complex, ov);
        shortest_path(&g, &Mask::default(), ov.start_node(), ov.goal_node(), Some(&self.checker.space), ws).ok_or(NoPath::Disconnected)
    }

    /// Ranked diverse paths for a connected query (needs the topology).
    pub fn diverse(&self, ov: &Overlay, p: &DiverseParams, ws: &mut SearchWs) -> Result<DiverseSet> {
        p.validate()?;
        let topo = self.topology.as_ref().ok_or_else(|| CoreError::config("topology", "None", "the roadmap was built without topology (topology=False)"))?;
        let g = QueryGraph::new(&self.complex, ov);
        let labels = self.homotopy_labels();
        let set = diverse_paths(&g, topo, &self.checker, labels.as_ref(), p, ws);
        p.cancel.check()?;
        Ok(set)
    }

    /// The winding-number label points of a planar robot (`topology::winding`), None for other
    /// robots. Cheap (one containment test per obstacle piece and height, a few per mesh).
    pub fn homotopy_labels(&self) -> Option<PlanarLabels> {
        PlanarLabels::new(&self.checker)
    }

    /// Ranked diverse paths, or why the query has no path at all. Generation finds out by
    /// itself that no path exists (it grows both shortest-path trees): only then is the reason
    /// looked for.
    pub fn diverse_or_why(&self, ov: &Overlay, p: &DiverseParams, ws: &mut SearchWs) -> Result<std::result::Result<DiverseSet, NoPath>> {
        let set = self.diverse(ov, p, ws)?;
        if !set.paths.is_empty() {
            return Ok(Ok(set));
        }
        Ok(self.shortest(ov, ws).map(|_| set))
    }

    /// Configurations of a path's nodes (flat).
    pub fn path_configs(&self, ov: &Overlay, path: &GraphPath) -> Vec<f64> {
        let g = QueryGraph::new(&self.complex, ov);
        path.nodes.iter().flat_map(|&v| g.config(v).iter().copied()).collect()
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::collision::tests::room_checker;
    use crate::error::ErrorKind;
    use crate::progress::Cancel;

    fn build(p: &BuildParams) -> Result<Roadmap> {
        Roadmap::build(Arc::new(room_checker()), p)
    }

    fn config_error(p: &BuildParams, field: &str) -> CoreError {
        let e = build(p).err().expect("the build must be refused");
        assert_eq!(e.kind, ErrorKind::Config, "{e}");
        assert_eq!(e.field, field, "{e}");
        e
    }

    /// Sizes that would abort the process (allocation failure) or swap are refused from the
    /// counts alone, before anything is allocated.
    #[test]
    fn oversized_builds_are_refused_before_allocating() {
        for n in [1_000_000_000_000usize, 10_000_000_000, 1_000_000_000] {
            let e = config_error(&BuildParams::new(n, 1), "samples");
            assert!(e.reason.contains("max_memory_bytes"), "{e}");
        }
        let mut p = BuildParams::new(100, 1);
        p.obstacle_points = Some(1_000_000_000_000);
        config_error(&p, "obstacle_points");
        p.limits.max_memory_bytes = 1000;
        p.obstacle_points = None;
        config_error(&p, "samples");
    }

    /// Motions whose resolution steps would be unbounded are refused once the radius is known.
    #[test]
    fn unbounded_work_per_motion_is_refused() {
        let mut p = BuildParams::new(200, 1);
        p.radius = Some(1e12);
        // Inside the 20-unit room an edge is at most ~1000 steps, but the default UOBPRM
        // segment (the radius) is not clamped to the room.
        config_error(&p, "radius");
        // Without topology the edges fit in the room, but every pair becomes a candidate.
        let mut p = BuildParams::new(1000, 1);
        p.topology = false;
        p.radius = Some(1e12);
        assert!(build(&p).is_ok(), "1000 samples: half a million candidates are fine");
        p.limits.max_memory_bytes = 1 << 20;
        let e = config_error(&p, "radius");
        assert!(e.reason.contains("candidate edges"), "{e}");
        let mut p = BuildParams::new(200, 1);
        p.segment_length = Some(1e9);
        config_error(&p, "segment_length");
        let mut p = BuildParams::new(200, 1);
        p.limits.max_steps_per_edge = 10;
        let e = config_error(&p, "radius");
        assert!(e.reason.contains("max_steps_per_edge"), "{e}");
    }

    #[test]
    fn tiny_resolution_is_refused() {
        let mut c = room_checker();
        c.space.resolution = vec![1e-11, 1e-11, 1e-11];
        let e = Roadmap::build(Arc::new(c), &BuildParams::new(200, 1)).err().unwrap();
        assert_eq!((e.kind, e.field.as_str()), (ErrorKind::Config, "radius"), "{e}");
    }

    /// A build cancelled at any poll returns the "interrupted" error, never a roadmap.
    #[test]
    fn cancelled_builds_return_interrupted() {
        let mut polls_seen = 0;
        for n in [0, 1, 5, 50, 500, 3000, 20_000] {
            let mut p = BuildParams::new(600, 2);
            p.progress = Some(Arc::new(Progress::cancellable(Cancel::trip_after(n))));
            match build(&p) {
                Err(e) => assert!(e.is_interrupted(), "{e}"),
                Ok(_) => polls_seen += 1,
            }
        }
        assert!(polls_seen <= 1, "a build polls far more than 3000 times: only the largest countdown may finish");
        let ok = build(&BuildParams::new(600, 2)).unwrap();
        assert!(ok.topology.is_some());
    }

    /// The lazy query finds paths as long as the eager overlay's shortest path, whose links
    /// are all validated, and every link it uses is a valid motion.
    #[test]
    fn lazy_queries_match_eager_ones() {
        for (samples, seed) in [(300, 4), (120, 5), (600, 6)] {
            lazy_queries_match_eager_ones_on(&build(&BuildParams { topology: false, ..BuildParams::new(samples, seed) }).unwrap());
        }
    }

    fn lazy_queries_match_eager_ones_on(rm: &Roadmap) {
        let mut rng = crate::rng::Rng::new(9, 0);
        let mut ws = SearchWs::default();
        let (mut solved, mut s) = (0, rm.checker.scratch());
        let mut q = vec![0.0; 3];
        let mut free = || loop {
            rm.checker.space.sample_uniform(&mut rng, &mut q);
            if rm.checker.is_valid(&q, &mut s) {
                return q.clone();
            }
        };
        for _ in 0..40 {
            let (a, b) = (free(), free());
            let eager = rm.shortest(&rm.overlay(&a, &b).unwrap(), &mut ws);
            let lazy = rm.query(&a, &b, None, &mut ws).unwrap();
            match (eager, lazy) {
                (Ok(e), Ok((l, configs))) => {
                    assert!((e.cost - l.cost).abs() < 1e-9, "{} vs {}", e.cost, l.cost);
                    let mut s = rm.checker.scratch();
                    for w in configs.chunks(3).collect::<Vec<_>>().windows(2) {
                        assert!(rm.checker.motion_valid(w[0], w[1], true, &mut s));
                    }
                    solved += 1;
                }
                (Err(e), Err(l)) => assert_eq!(e.message(), l.message()),
                (e, l) => panic!("eager {:?} and lazy {:?} disagree", e.map(|p| p.cost), l.map(|p| p.0.cost)),
            }
        }
        assert!(solved >= 20, "{solved}");
    }
}
