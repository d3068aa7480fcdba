//! What the core hands back to Python, as typed read-only objects (`get_all`: one getter per
//! field, so the stubs name every field and its type). Each is made from the core's own result
//! types; none computes anything the core did not (the derived figures come from
//! `planning::PlanReport`).

use crate::convert::array2;
use morseplan_core::execution::run::{ExecParams, Outcome};
use morseplan_core::graph::search::{roadmap_ids, GraphPath, Overlay};
use morseplan_core::planning::query::Query;
use morseplan_core::planning::{Failure, Plan, Planner};
use morseplan_core::roadmap::{BuildParams, BuildStats, Roadmap};
use morseplan_core::space::{ConfigSpace, DofKind};
use morseplan_core::spacetime::Obstacles;
use morseplan_core::topology::diverse::{DiversePath, DiverseSet};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

type F64s = Py<PyArray1<f64>>;
type Ids = Py<PyArray1<i64>>;
type Configs = Py<PyArray2<f64>>;

fn f64s(py: Python<'_>, v: Vec<f64>) -> F64s {
    PyArray1::from_vec(py, v).unbind()
}

fn ids(py: Python<'_>, v: Vec<i64>) -> Ids {
    PyArray1::from_vec(py, v).unbind()
}

fn configs(py: Python<'_>, v: Vec<f64>, dof: usize) -> PyResult<Configs> {
    Ok(array2(py, v, dof)?.unbind())
}

/// A failure's cause name, and the name of the body at fault and when, where there is one.
pub fn failure_fields(f: Option<&Failure>) -> (Option<&'static str>, Option<String>, Option<f64>) {
    let at_fault = f.and_then(Failure::body_and_time);
    (f.map(Failure::name), at_fault.map(|(b, _)| b.to_string()), at_fault.map(|(_, t)| t))
}

/// The shortest static path of a query (`RoadmapCore.query`).
#[pyclass(module = "morseplan._core", frozen, get_all)]
pub struct StaticPath {
    success: bool,
    /// Why there is no path (empty on success).
    reason: String,
    /// (waypoints, dof); empty when there is no path.
    configs: Configs,
    /// Roadmap vertex id of each waypoint, -1 where it is not one.
    vertices: Ids,
    /// NaN when there is no path.
    length: f64,
}

impl StaticPath {
    /// `path` found in a query graph over `n` roadmap vertices, its waypoints `points`.
    pub fn found(py: Python<'_>, n: usize, path: &GraphPath, points: Vec<f64>, dof: usize) -> PyResult<Self> {
        Ok(StaticPath {
            success: true,
            reason: String::new(),
            configs: configs(py, points, dof)?,
            vertices: ids(py, roadmap_ids(n, &path.nodes)),
            length: path.cost,
        })
    }

    pub fn failed(py: Python<'_>, reason: String, dof: usize) -> PyResult<Self> {
        Ok(StaticPath { success: false, reason, configs: configs(py, vec![], dof)?, vertices: ids(py, vec![]), length: f64::NAN })
    }
}

/// The scores a diverse path was ranked by (paper, Definitions 5 and 6).
#[pyclass(module = "morseplan._core", frozen, get_all)]
pub struct RankScores {
    length: f64,
    visibility: f64,
    expansiveness: f64,
    vertices: usize,
}

/// One ranked diverse path.
#[pyclass(module = "morseplan._core", frozen, get_all)]
pub struct DiverseRoute {
    configs: Configs,
    vertices: Ids,
    length: f64,
    /// Critical points of the FC sets it visits, in order.
    signature: Vec<u32>,
    /// Critical points whose FC sets were blocked to find it.
    blocked: Vec<u32>,
    /// Planar robots: winding numbers around `homotopy_points`; None otherwise.
    homotopy: Option<Vec<i32>>,
    /// A lower bound on the cost of any repair of it by local deflection.
    lower_bound: f64,
    rank_scores: Py<RankScores>,
}

impl DiverseRoute {
    pub fn new(py: Python<'_>, rm: &Roadmap, ov: &Overlay, d: &DiversePath) -> PyResult<Self> {
        let s = &d.scores;
        Ok(DiverseRoute {
            configs: configs(py, rm.path_configs(ov, &d.path), rm.complex.dof)?,
            vertices: ids(py, ov.roadmap_ids(&d.path.nodes)),
            length: d.path.cost,
            signature: d.signature.clone(),
            blocked: d.blocked.clone(),
            homotopy: d.homotopy.clone(),
            lower_bound: d.lower_bound,
            rank_scores: Py::new(py, RankScores { length: s.length, visibility: s.visibility, expansiveness: s.expansiveness, vertices: s.vertices })?,
        })
    }
}

/// What the search for homotopy classes found (planar robots).
#[pyclass(module = "morseplan._core", frozen, get_all)]
pub struct ClassSearch {
    /// Classes found within the budget.
    found: usize,
    /// Every state within the budget was settled: there are no other classes.
    exhausted: bool,
    settled: usize,
}

/// The ranked diverse paths of a query (`RoadmapCore.diverse_paths`).
#[pyclass(module = "morseplan._core", frozen, get_all)]
pub struct DiverseRoutes {
    paths: Vec<Py<DiverseRoute>>,
    /// Shortest-path searches made.
    searches: usize,
    /// None for robots without exact classes, and when start and goal cannot be joined.
    classes: Option<Py<ClassSearch>>,
    /// Why there are no paths (empty when there are).
    reason: String,
}

impl DiverseRoutes {
    pub fn new(py: Python<'_>, rm: &Roadmap, ov: &Overlay, set: &DiverseSet) -> PyResult<Self> {
        let paths = set.paths.iter().map(|d| Py::new(py, DiverseRoute::new(py, rm, ov, d)?)).collect::<PyResult<_>>()?;
        let classes = set.classes.as_ref().map(|c| Py::new(py, ClassSearch { found: c.found, exhausted: c.exhausted, settled: c.settled })).transpose()?;
        Ok(DiverseRoutes { paths, searches: set.searches, classes, reason: String::new() })
    }

    pub fn none(reason: String) -> Self {
        DiverseRoutes { paths: vec![], searches: 0, classes: None, reason }
    }
}

/// What a planner did with one ranked diverse path.
#[pyclass(module = "morseplan._core", frozen, get_all)]
pub struct TriedPath {
    /// Index into the ranked diverse paths.
    index: usize,
    valid: bool,
    /// Length of the repaired path when deflection succeeded.
    deflected_length: Option<f64>,
    /// T1 only: the path's traffic density.
    density: Option<f64>,
}

/// What smoothing did to a plan.
#[pyclass(module = "morseplan._core", frozen, get_all)]
pub struct SmoothingReport {
    length_before: f64,
    arrival_before: f64,
    shortcuts: usize,
    collision_checks: u64,
    time_s: f64,
}

/// A plan among moving obstacles (`QueryCore.plan`, the first plan of `QueryCore.online` and
/// of an execution), with the core's report of it.
#[pyclass(module = "morseplan._core", frozen, get_all)]
pub struct PlanOutcome {
    success: bool,
    /// "direct", "deflected", "waited", "fallback" or "failed".
    strategy: &'static str,
    planner: &'static str,
    reason: String,
    /// Why it failed, a name of `morseplan.failure.CAUSES` (None on success).
    failure: Option<&'static str>,
    /// The moving body at fault and when, where there is one (a start blocked).
    failure_body: Option<String>,
    failure_time: Option<f64>,
    configs: Configs,
    /// Arrival and departure time at each waypoint (they differ where the robot waits).
    times: F64s,
    departures: F64s,
    vertices: Ids,
    length: f64,
    /// Index of the diverse path it comes from.
    original: Option<usize>,
    original_length: Option<f64>,
    max_deflection: f64,
    tried: Vec<Py<TriedPath>>,
    paths_tried: usize,
    collision_checks: u64,
    expansions: u64,
    repair_time_s: f64,
    smoothing: Option<Py<SmoothingReport>>,
    smoothing_time_s: f64,
    prepare_time_s: f64,
    query_time_s: f64,
}

impl PlanOutcome {
    /// `plan`, which `planner` made on `q` in `elapsed` seconds.
    pub fn new(py: Python<'_>, rm: &Roadmap, q: &Query, plan: &Plan, elapsed: f64, planner: Planner) -> PyResult<Self> {
        let r = q.report(rm, plan, elapsed, planner);
        let (failure, failure_body, failure_time) = failure_fields(plan.failure.as_ref());
        let tried = plan
            .tried
            .iter()
            .map(|t| Py::new(py, TriedPath { index: t.index, valid: t.valid, deflected_length: t.deflected_cost, density: t.density }))
            .collect::<PyResult<_>>()?;
        let smoothing = plan
            .smoothing
            .as_ref()
            .map(|s| {
                Py::new(
                    py,
                    SmoothingReport {
                        length_before: s.length_before,
                        arrival_before: s.arrival_before,
                        shortcuts: s.shortcuts,
                        collision_checks: s.checks,
                        time_s: s.time_s,
                    },
                )
            })
            .transpose()?;
        Ok(PlanOutcome {
            success: r.success,
            strategy: plan.strategy.name(),
            planner: planner.name(),
            reason: plan.reason.clone(),
            failure,
            failure_body,
            failure_time,
            configs: configs(py, r.configs, rm.complex.dof)?,
            times: f64s(py, plan.arrive.clone()),
            departures: f64s(py, plan.depart.clone()),
            vertices: ids(py, r.vertices),
            length: r.length,
            original: plan.original,
            original_length: r.original_length,
            max_deflection: r.max_deflection,
            tried,
            paths_tried: plan.tried.len(),
            collision_checks: plan.checks,
            expansions: plan.expansions,
            repair_time_s: r.repair_time_s,
            smoothing,
            smoothing_time_s: plan.smoothing.as_ref().map_or(0.0, |s| s.time_s),
            prepare_time_s: r.prepare_time_s,
            query_time_s: r.query_time_s,
        })
    }
}

/// One re-recovery of a closed-loop execution.
#[pyclass(module = "morseplan._core", frozen, get_all)]
pub struct RecoveryRecord {
    /// The robot's time when it ran.
    t: f64,
    strategy: &'static str,
    /// Where its path came from ("remainder", "diverse 2", "search", "none").
    source: String,
    time_s: f64,
    collision_checks: u64,
    /// Arrival time of the new plan (NaN when it failed).
    arrival_time_s: f64,
    reason: String,
}

/// When the executed motion touched a true body.
#[pyclass(module = "morseplan._core", frozen, get_all)]
pub struct ContactSpan {
    /// The body's name (None when no sample names one).
    body: Option<String>,
    t0: f64,
    t1: f64,
}

/// A closed-loop execution (`QueryCore.execute`).
#[pyclass(module = "morseplan._core", frozen, get_all)]
pub struct ExecutionOutcome {
    /// Arrived at the goal without touching a true body.
    success: bool,
    arrived: bool,
    reason: String,
    strategy: &'static str,
    predictor: &'static str,
    control_period: f64,
    horizon: f64,
    margin: f64,
    /// The first plan, against the given trajectories.
    initial: Py<PlanOutcome>,
    /// What the robot did: waypoints and their arrival and departure times.
    configs: Configs,
    times: F64s,
    departures: F64s,
    recoveries: Vec<Py<RecoveryRecord>>,
    contacts: Vec<Py<ContactSpan>>,
    /// NaN when it did not arrive.
    arrival_time_s: f64,
    /// Control periods run.
    steps: usize,
    check_time_s: f64,
}

impl ExecutionOutcome {
    /// The outcome of executing `q` among `truth`.
    pub fn new(py: Python<'_>, rm: &Roadmap, q: &Query, ep: &ExecParams, truth: &Obstacles, out: Outcome) -> PyResult<Self> {
        let initial = Py::new(py, PlanOutcome::new(py, rm, q, &out.initial, out.initial_time_s, ep.replanning.planner())?)?;
        let recoveries = out
            .recoveries
            .iter()
            .map(|r| {
                Py::new(
                    py,
                    RecoveryRecord {
                        t: r.t,
                        strategy: r.strategy.name(),
                        source: r.source.name(),
                        time_s: r.time_s,
                        collision_checks: r.checks,
                        arrival_time_s: r.arrival,
                        reason: r.reason.clone(),
                    },
                )
            })
            .collect::<PyResult<_>>()?;
        let contacts = out
            .contacts
            .iter()
            .map(|c| Py::new(py, ContactSpan { body: c.body.map(|b| truth.bodies[b].name.clone()), t0: c.t0, t1: c.t1 }))
            .collect::<PyResult<_>>()?;
        let e = out.executed;
        Ok(ExecutionOutcome {
            success: out.success,
            arrived: out.arrived,
            reason: out.reason,
            strategy: ep.replanning.name(),
            predictor: ep.predictor.name(),
            control_period: ep.control_period,
            horizon: ep.horizon(),
            margin: ep.margin(),
            initial,
            configs: configs(py, e.configs, rm.complex.dof)?,
            times: f64s(py, e.arrive),
            departures: f64s(py, e.depart),
            recoveries,
            contacts,
            arrival_time_s: out.arrival,
            steps: out.steps,
            check_time_s: out.check_time_s,
        })
    }
}

/// Timings (seconds) and counts of a roadmap's build.
#[pyclass(module = "morseplan._core", frozen, get_all)]
pub struct RoadmapStats {
    sampling_s: f64,
    complex_s: f64,
    obstacle_points_s: f64,
    morse_s: f64,
    regions_s: f64,
    build_time_s: f64,
    sample_attempts: usize,
    candidate_edges: usize,
    collision_checks: u64,
    radius: f64,
    radius_auto: bool,
}

impl From<&BuildStats> for RoadmapStats {
    fn from(s: &BuildStats) -> Self {
        RoadmapStats {
            sampling_s: s.sampling_s,
            complex_s: s.complex_s,
            obstacle_points_s: s.obstacle_points_s,
            morse_s: s.morse_s,
            regions_s: s.regions_s,
            build_time_s: s.total_s,
            sample_attempts: s.attempts,
            candidate_edges: s.candidates,
            collision_checks: s.collision_checks,
            radius: s.radius,
            radius_auto: s.radius_auto,
        }
    }
}

/// A roadmap's build parameters as given (None where the default was used).
#[pyclass(module = "morseplan._core", frozen, get_all)]
pub struct RoadmapParams {
    samples: usize,
    seed: u64,
    radius: Option<f64>,
    neighbours: Option<usize>,
    omega: Option<f64>,
    critical_radius: Option<f64>,
    obstacle_points: Option<usize>,
    segment_length: Option<f64>,
    topology: bool,
    /// (position, angle) validation steps.
    resolution: Option<(f64, f64)>,
    weights: Option<Vec<f64>>,
}

impl From<&BuildParams> for RoadmapParams {
    fn from(p: &BuildParams) -> Self {
        RoadmapParams {
            samples: p.samples,
            seed: p.seed,
            radius: p.radius,
            neighbours: p.neighbours,
            omega: p.omega,
            critical_radius: p.critical_radius,
            obstacle_points: p.obstacle_points,
            segment_length: p.segment_length,
            topology: p.topology,
            resolution: p.resolution,
            weights: p.weights.clone(),
        }
    }
}

/// A roadmap's configuration space.
#[pyclass(module = "morseplan._core", frozen, get_all)]
pub struct RoadmapSpace {
    /// Per DOF: "linear", "angle" or "angle-wrap".
    kinds: Vec<&'static str>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// Metric weights.
    weights: Vec<f64>,
    /// Validation resolution.
    resolution: Vec<f64>,
}

impl From<&ConfigSpace> for RoadmapSpace {
    fn from(s: &ConfigSpace) -> Self {
        let kind = |k: &DofKind| match k {
            DofKind::Linear => "linear",
            DofKind::Angular { wrap: false } => "angle",
            DofKind::Angular { wrap: true } => "angle-wrap",
        };
        RoadmapSpace {
            kinds: s.kinds.iter().map(kind).collect(),
            lower: s.lower.clone(),
            upper: s.upper.clone(),
            weights: s.weights.clone(),
            resolution: s.resolution.clone(),
        }
    }
}

/// What a roadmap file says of itself.
#[pyclass(module = "morseplan._core", frozen, get_all)]
pub struct RoadmapMeta {
    scene: String,
    robot: String,
    creator: String,
}

impl From<morseplan_core::persist::Meta> for RoadmapMeta {
    fn from(m: morseplan_core::persist::Meta) -> Self {
        RoadmapMeta { scene: m.scene, robot: m.robot, creator: m.creator }
    }
}

/// Add the result classes to the module (stubtest sees them).
pub fn add_classes(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<StaticPath>()?;
    m.add_class::<RankScores>()?;
    m.add_class::<DiverseRoute>()?;
    m.add_class::<ClassSearch>()?;
    m.add_class::<DiverseRoutes>()?;
    m.add_class::<TriedPath>()?;
    m.add_class::<SmoothingReport>()?;
    m.add_class::<PlanOutcome>()?;
    m.add_class::<RecoveryRecord>()?;
    m.add_class::<ContactSpan>()?;
    m.add_class::<ExecutionOutcome>()?;
    m.add_class::<RoadmapStats>()?;
    m.add_class::<RoadmapParams>()?;
    m.add_class::<RoadmapSpace>()?;
    m.add_class::<RoadmapMeta>()?;
    Ok(())
}
