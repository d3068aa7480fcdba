//! The roadmap a user builds once per static scene and queries many times: free samples, the
//! Vietoris-Rips complex, and (by default) the Morse topology. Also connects query endpoints.

use crate::collision::{Checker, ValidationMode, World};
use crate::robot::{default_position_resolution, RobotModel, DEFAULT_ANGULAR_RESOLUTION};
use crate::space::ConfigSpace;
use crate::graph::complex::{auto_radius, prm_star_k, Complex};
use crate::topology::diverse::{diverse_paths, DiverseParams, DiverseSet};
use crate::error::{fmt_config, require_positive, CoreError, Result};
use crate::topology::morse::{MorseParams, Topology};
use crate::topology::winding::PlanarLabels;
use crate::progress::{report, Progress};
use crate::sampling::sample_free;
use crate::graph::search::{shortest_path, GraphPath, Mask, Overlay, QueryGraph, SearchWs};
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
    /// Where to report progress (read by another thread).
    pub progress: Option<Arc<Progress>>,
}

impl BuildParams {
    pub fn new(samples: usize, seed: u64) -> Self {
        BuildParams { samples, seed, radius: None, neighbours: None, topology: true, omega: None, critical_radius: None, obstacle_points: None, segment_length: None, resolution: None, weights: None, validation: ValidationMode::Resolution, progress: None }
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
        if self.neighbours == Some(0) {
            return Err(CoreError::config("neighbours", 0, "must be > 0"));
        }
        Ok(())
    }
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
}

/// Why a query found no path (a result, not an error).
#[derive(Clone, Debug, PartialEq)]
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

/// How many nearest vertices, besides those within the radius, a query endpoint tries.
const CONNECT_K: usize = 16;

impl Roadmap {
    pub fn build(checker: Arc<Checker>, p: &BuildParams) -> Result<Roadmap> {
        p.validate()?;
        let t0 = Instant::now();
        let dof = checker.space.dof();
        let progress = p.progress.as_deref();
        report(progress, |x| x.start(1, p.samples as u64));
        let (vertices, attempts) = sample_free(&checker, p.samples, p.seed, p.samples.saturating_mul(200).max(100_000), progress)?;
        let t1 = Instant::now();
        let radius = match p.radius {
            Some(r) => r,
            None => {
                let tree = crate::graph::kdtree::KdTree::new(&checker.space, &vertices);
                let k = p.neighbours.unwrap_or_else(|| prm_star_k(vertices.len() / dof.max(1), dof));
                auto_radius(&tree, &vertices, dof, k)
            }
        };
        let complex = Complex::build_reporting(&checker, vertices, radius, progress);
        let t2 = Instant::now();
        let topology = p.topology.then(|| {
            let mp = MorseParams {
                omega: p.omega.unwrap_or(radius),
                critical_radius: p.critical_radius.or(p.omega).unwrap_or(radius),
                obstacle_target: p.obstacle_points.unwrap_or((p.samples / 2).max(1)),
                segment_length: p.segment_length.unwrap_or(radius),
                seed: p.seed,
                max_segments: p.samples.saturating_mul(100).max(100_000),
            };
            Topology::build(&checker, &complex, &mp, progress)
        });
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
        Ok(Roadmap { checker, complex, topology, stats, params })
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
        let cx = &self.complex;
        let mut cands = cx.kdtree.within(q, cx.radius);
        for x in cx.kdtree.nearest(q, CONNECT_K) {
            cands.push(x);
        }
        cands.sort_by(|a, b| a.0.cmp(&b.0));
        cands.dedup_by_key(|x| x.0);
        let checker = &self.checker;
        let ok: Vec<bool> = cands
            .par_iter()
            .map_init(|| checker.scratch(), |s, &(v, _)| checker.motion_valid(q, cx.vertex(v as usize), false, s))
            .collect();
        cands.into_iter().zip(ok).filter(|(_, ok)| *ok).map(|(c, _)| c).collect()
    }

    /// Validate both endpoints and join them to the roadmap.
    pub fn overlay(&self, start: &[f64], goal: &[f64]) -> Result<Overlay> {
        self.check_endpoint("start", start)?;
        self.check_endpoint("goal", goal)?;
        let sl = self.links(start);
        let gl = self.links(goal);
        let mut s = self.checker.scratch();
        let direct = self.checker.motion_valid(start, goal, false, &mut s).then(|| self.checker.space.distance(start, goal));
        Ok(Overlay::new(&self.complex, start.to_vec(), goal.to_vec(), sl, gl, direct))
    }

    /// Shortest static path (A*), or why there is none.
    pub fn shortest(&self, ov: &Overlay, ws: &mut SearchWs) -> std::result::Result<GraphPath, NoPath> {
        if ov.direct.is_none() {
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
        Ok(diverse_paths(&g, topo, &self.checker, labels.as_ref(), p, ws))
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
