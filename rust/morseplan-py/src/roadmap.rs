//! The roadmap and its topology, seen from Python. Long calls release the GIL.

use crate::convert::{array2, array2_u32};
use crate::errors::{field_error, guard, interruptible, IntoPyResult};
use crate::results::{DiverseRoutes, RoadmapMeta, RoadmapParams, RoadmapSpace, RoadmapStats, StaticPath};
use crate::scene::{RobotCore, SceneCore};
use crate::settings::DiverseSettings;
use morseplan_core::collision::{Checker, ValidationMode};
use morseplan_core::graph::search::{SearchWs, NONE};
use morseplan_core::limits::Limits;
use morseplan_core::persist;
use morseplan_core::progress::{Cancel, Progress};
use morseplan_core::roadmap::{config_space, BuildParams, Roadmap};
use morseplan_core::topology::diverse::DiverseParams;
use morseplan_core::ErrorKind;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use std::sync::{Arc, Mutex};

/// Configurations at resolution along a path and the arc length at each, for Python.
type Dense<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);
/// (positions, velocities) at a path's sample times, (n, dof) each.
type Sampled<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// Progress of a build running in another thread.
#[pyclass(module = "morseplan._core", frozen)]
pub struct ProgressCore {
    pub inner: Arc<morseplan_core::progress::Progress>,
}

#[pymethods]
impl ProgressCore {
    #[new]
    fn new() -> Self {
        ProgressCore { inner: Arc::new(Progress::cancellable(Cancel::new())) }
    }
    /// Ask the call reporting here to stop (it then raises KeyboardInterrupt).
    fn cancel(&self) {
        self.inner.cancel.set();
    }
    /// (stage index, stage name, done, total).
    fn read(&self) -> (usize, &'static str, u64, u64) {
        let (stage, done, total) = self.inner.read();
        (stage, morseplan_core::progress::STAGES.get(stage).copied().unwrap_or("done"), done, total)
    }
}

#[pyclass(module = "morseplan._core", frozen)]
pub struct RoadmapCore {
    pub rm: Arc<Roadmap>,
    /// Search workspaces reused across queries (one per concurrent caller).
    pool: Mutex<Vec<SearchWs>>,
    /// Fingerprint of the static scene it was built on (see SceneCore).
    pub scene_id: u64,
}

fn i64_ids(v: &[u32]) -> Vec<i64> {
    v.iter().map(|&x| if x == NONE { -1 } else { x as i64 }).collect()
}

impl RoadmapCore {
    pub fn new(rm: Arc<Roadmap>, scene_id: u64) -> Self {
        RoadmapCore { rm, pool: Mutex::new(Vec::new()), scene_id }
    }

    /// Run `f` with a pooled search workspace (call without the GIL).
    pub fn with_ws<T>(&self, f: impl FnOnce(&mut SearchWs) -> T) -> T {
        let mut ws = self.pool.lock().unwrap_or_else(|e| e.into_inner()).pop().unwrap_or_default();
        let out = f(&mut ws);
        self.pool.lock().unwrap_or_else(|e| e.into_inner()).push(ws);
        out
    }

    /// The flat values of an (n, dof) array of waypoints (QueryError naming `waypoints`
    /// otherwise).
    fn waypoints(&self, py: Python<'_>, waypoints: &numpy::PyReadonlyArray2<f64>) -> PyResult<Vec<f64>> {
        let w = waypoints.as_array();
        let dof = self.rm.complex.dof;
        if w.ndim() != 2 || w.shape()[1] != dof {
            return Err(field_error(py, ErrorKind::Query, "waypoints", format!("shape {:?}", w.shape()), &format!("must be (n, {dof})")));
        }
        Ok(w.iter().copied().collect())
    }

    pub fn topology(&self, py: Python<'_>) -> PyResult<&morseplan_core::topology::morse::Topology> {
        self.rm.topology.as_ref().ok_or_else(|| field_error(py, ErrorKind::Config, "topology", "None", "the roadmap was built with topology=False"))
    }
}

#[pymethods]
impl RoadmapCore {
    /// Build the roadmap (and its topology). `resolution` = (position, angle) step; `weights`
    /// overrides the metric weights.
    #[staticmethod]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (scene, robot, samples, seed, radius=None, neighbours=None, resolution=None, weights=None, topology=None, omega=None, critical_radius=None, obstacle_points=None, segment_length=None, progress=None, validation=None, max_memory_bytes=None, max_steps_per_edge=None))]
    fn build(
        py: Python<'_>,
        scene: &SceneCore,
        robot: &RobotCore,
        samples: u64,
        seed: u64,
        radius: Option<f64>,
        neighbours: Option<u64>,
        resolution: Option<(f64, f64)>,
        weights: Option<Vec<f64>>,
        topology: Option<bool>,
        omega: Option<f64>,
        critical_radius: Option<f64>,
        obstacle_points: Option<u64>,
        segment_length: Option<f64>,
        progress: Option<&ProgressCore>,
        validation: Option<&str>,
        max_memory_bytes: Option<u64>,
        max_steps_per_edge: Option<u64>,
    ) -> PyResult<RoadmapCore> {
        let mode = ValidationMode::parse(validation.unwrap_or(ValidationMode::ALL[0].name())).py(py)?;
        let world = scene.world.clone();
        let model = robot.robot.clone();
        let space = config_space(&world, &model, resolution, weights.as_deref()).py(py)?;
        let checker = Arc::new(Checker::new(world, model, space).with_mode(mode));
        let mut p = BuildParams::new(samples as usize, seed);
        p.radius = radius;
        p.neighbours = neighbours.map(|k| k as usize);
        p.topology = topology.unwrap_or(p.topology);
        p.omega = omega;
        p.critical_radius = critical_radius;
        p.obstacle_points = obstacle_points.map(|m| m as usize);
        p.segment_length = segment_length;
        p.resolution = resolution;
        p.weights = weights;
        let defaults = Limits::default();
        p.limits = Limits {
            max_memory_bytes: max_memory_bytes.unwrap_or(defaults.max_memory_bytes),
            max_steps_per_edge: max_steps_per_edge.unwrap_or(defaults.max_steps_per_edge),
        };
        let progress = progress.map_or_else(|| Arc::new(Progress::cancellable(Cancel::new())), |x| x.inner.clone());
        let cancel = progress.cancel.clone();
        p.progress = Some(progress);
        let rm = guard(py, || interruptible(py, &cancel, || Roadmap::build(checker, &p))?.py(py))?;
        Ok(RoadmapCore::new(Arc::new(rm), scene.obstacle_fingerprint))
    }

    /// Write the roadmap to `path` (format in docs/formats.md), atomically. `scene_name` is
    /// recorded for messages only.
    fn save(&self, py: Python<'_>, path: std::path::PathBuf, scene_name: &str) -> PyResult<()> {
        let meta = persist::Meta {
            scene: scene_name.to_string(),
            robot: self.rm.checker.robot.name.clone(),
            creator: format!("morseplan {}", env!("CARGO_PKG_VERSION")),
        };
        let rm = self.rm.clone();
        guard(py, || py.detach(|| persist::save(&rm, &meta, &path)).py(py))
    }

    /// Read a roadmap file built for `scene` and `robot`: (roadmap, {scene, robot, creator}).
    #[staticmethod]
    fn load(py: Python<'_>, path: std::path::PathBuf, scene: &SceneCore, robot: &RobotCore) -> PyResult<(RoadmapCore, RoadmapMeta)> {
        let (world, model) = (scene.world.clone(), robot.robot.clone());
        let (rm, meta) = guard(py, || py.detach(|| persist::load(&path, world, model)).py(py))?;
        Ok((RoadmapCore::new(Arc::new(rm), scene.obstacle_fingerprint), meta.into()))
    }

    /// The build parameters (as given: None where the default was used).
    fn params(&self) -> RoadmapParams {
        (&self.rm.params).into()
    }

    /// Fingerprints of the scene, robot and configuration space the roadmap was built for.
    fn fingerprints(&self) -> (u64, u64, u64) {
        let c = &self.rm.checker;
        (c.world.fingerprint(), c.robot.fingerprint(), c.space.fingerprint())
    }

    /// Configurations (len(at), dof) of a timed path (configs (n, dof), times (n,),
    /// non-decreasing; repeated times and repeated waypoints allowed) at the times `at`.
    fn sample_path<'py>(&self, py: Python<'py>, configs: numpy::PyReadonlyArray2<f64>, times: Vec<f64>, at: Vec<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let c = configs.as_array();
        let dof = self.rm.complex.dof;
        if c.ndim() != 2 || c.shape()[1] != dof {
            return Err(field_error(py, ErrorKind::Query, "configs", format!("shape {:?}", c.shape()), &format!("must be (n, {dof})")));
        }
        let flat: Vec<f64> = c.iter().copied().collect();
        let out = morseplan_core::replay::sample_timed_path(&self.rm.checker.space, &flat, &times, &at).py(py)?;
        array2(py, out, dof)
    }

    #[getter]
    fn dof(&self) -> usize {
        self.rm.complex.dof
    }
    #[getter]
    fn num_vertices(&self) -> usize {
        self.rm.complex.num_vertices()
    }
    #[getter]
    fn num_edges(&self) -> usize {
        self.rm.complex.num_edges()
    }
    /// The motion validation rule: "certified" or "resolution".
    #[getter]
    fn validation(&self) -> &'static str {
        self.rm.checker.mode.name()
    }
    #[getter]
    fn radius(&self) -> f64 {
        self.rm.complex.radius
    }
    #[getter]
    fn num_components(&self) -> usize {
        self.rm.complex.num_components
    }
    fn num_triangles(&self, py: Python<'_>) -> usize {
        py.detach(|| self.rm.complex.count_triangles())
    }
    fn vertices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        array2(py, self.rm.complex.vertices.clone(), self.rm.complex.dof)
    }
    fn edges<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u32>>> {
        array2_u32(py, self.rm.complex.edges.iter().flat_map(|&(a, b)| [a, b]).collect(), 2)
    }
    fn edge_lengths<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.rm.complex.edge_len.clone())
    }
    fn components<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        PyArray1::from_vec(py, self.rm.complex.component.clone())
    }
    /// Configuration space: kinds ("linear", "angle", "angle-wrap"), bounds, weights, resolution.
    fn space(&self) -> RoadmapSpace {
        (&self.rm.checker.space).into()
    }
    /// Timings and counts of the build.
    fn stats(&self) -> RoadmapStats {
        (&self.rm.stats).into()
    }

    /// The first motion between consecutive roadmap vertices of `vertices` (ids; -1 for a
    /// query's own start or goal, skipped) that is invalid, validating those not validated
    /// yet: None when all are valid (always, for a roadmap built in this process).
    fn verify_path(&self, py: Python<'_>, vertices: Vec<i64>) -> Option<(u32, u32)> {
        let pairs: Vec<(u32, u32)> = vertices.windows(2).filter(|w| w[0] >= 0 && w[1] >= 0 && w[0] != w[1]).map(|w| (w[0] as u32, w[1] as u32)).collect();
        py.detach(|| self.rm.verify_motions(&pairs))
    }

    fn is_valid(&self, py: Python<'_>, q: Vec<f64>) -> PyResult<bool> {
        self.rm.checker.space.check_config("q", &q).py(py)?;
        let mut s = self.rm.checker.scratch();
        Ok(self.rm.checker.is_valid(&q, &mut s))
    }

    /// Validity of many configurations (n, dof) at once: one call, one thread, the GIL released.
    fn valid_configs<'py>(&self, py: Python<'py>, configs: numpy::PyReadonlyArray2<'py, f64>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let a = configs.as_array();
        let dof = self.rm.complex.dof;
        if a.shape()[1] != dof {
            return Err(field_error(py, ErrorKind::Query, "configs", format!("shape {:?}", a.shape()), &format!("must be (n, {dof})")));
        }
        let flat: Vec<f64> = a.iter().copied().collect();
        for (k, q) in flat.chunks(dof.max(1)).enumerate() {
            self.rm.checker.space.check_config(&format!("configs[{k}]"), q).py(py)?;
        }
        let out = py.detach(|| {
            let mut s = self.rm.checker.scratch();
            flat.chunks(dof.max(1)).map(|q| self.rm.checker.is_valid(q, &mut s)).collect::<Vec<bool>>()
        });
        Ok(PyArray1::from_vec(py, out))
    }

    fn motion_valid(&self, py: Python<'_>, a: Vec<f64>, b: Vec<f64>) -> PyResult<bool> {
        self.rm.checker.space.check_config("a", &a).py(py)?;
        self.rm.checker.space.check_config("b", &b).py(py)?;
        let limits = &self.rm.params.limits;
        if !limits.motion_allowed(&self.rm.checker.space, &a, &b) {
            let steps = self.rm.checker.space.steps(&a, &b);
            return Err(field_error(
                py,
                ErrorKind::Config,
                "b",
                format!("{steps} steps from a"),
                &format!(
                    "the motion takes more resolution steps than the roadmap's limit of {} (max_steps_per_edge of Roadmap.build)",
                    limits.max_steps_per_edge
                ),
            ));
        }
        let mut s = self.rm.checker.scratch();
        Ok(py.detach(|| self.rm.checker.motion_valid(&a, &b, true, &mut s)))
    }

    fn distance(&self, py: Python<'_>, a: Vec<f64>, b: Vec<f64>) -> PyResult<f64> {
        self.rm.checker.space.check_config("a", &a).py(py)?;
        self.rm.checker.space.check_config("b", &b).py(py)?;
        Ok(self.rm.checker.space.distance(&a, &b))
    }

    /// Every configuration at the space's resolution along a path of waypoints (n, dof), with
    /// the arc length at each: ((m, dof), (m,)).
    fn densify<'py>(&self, py: Python<'py>, waypoints: numpy::PyReadonlyArray2<f64>) -> PyResult<Dense<'py>> {
        let w = waypoints.as_array();
        let dof = self.rm.complex.dof;
        if w.ndim() != 2 || w.shape()[1] != dof {
            return Err(field_error(py, ErrorKind::Query, "waypoints", format!("shape {:?}", w.shape()), &format!("must be (n, {dof})")));
        }
        let flat: Vec<f64> = w.iter().copied().collect();
        let space = &self.rm.checker.space;
        if let Some(i) = flat.iter().position(|x| !x.is_finite()) {
            return Err(field_error(py, ErrorKind::Query, &format!("waypoints[{}]", i / dof.max(1)), flat[i], "must be finite"));
        }
        let steps: f64 = flat.chunks(dof.max(1)).collect::<Vec<_>>().windows(2).map(|w| space.steps(w[0], w[1]) as f64).sum();
        let bytes = (steps + 1.0) * (dof as f64 + 1.0) * 8.0;
        self.rm.params.limits.check_memory("waypoints", format!("{} waypoints", w.shape()[0]), bytes, &format!("{steps:.0} resolution samples")).py(py)?;
        let (dense, arc) = py.detach(|| space.densify(&flat));
        Ok((array2(py, dense, dof)?, PyArray1::from_vec(py, arc)))
    }

    /// Every configuration at resolution along a timed path, with its time (waits repeated
    /// every `wait_dt`; motions timed by `acceleration`, None: uniform): ((m, dof), (m,)).
    #[pyo3(signature = (waypoints, arrive, depart, wait_dt, acceleration=None))]
    fn densify_timed<'py>(
        &self,
        py: Python<'py>,
        waypoints: numpy::PyReadonlyArray2<f64>,
        arrive: Vec<f64>,
        depart: Vec<f64>,
        wait_dt: f64,
        acceleration: Option<Vec<f64>>,
    ) -> PyResult<Dense<'py>> {
        let flat = self.waypoints(py, &waypoints)?;
        let (dense, times) = morseplan_core::replay::densify_timed(&self.rm.checker.space, &flat, &arrive, &depart, acceleration.as_deref(), wait_dt).py(py)?;
        Ok((array2(py, dense, self.rm.complex.dof)?, PyArray1::from_vec(py, times)))
    }

    /// (positions, velocities), len(at) x dof each, of the timed path at the times `at`, its
    /// motions timed by `acceleration` (None: uniform speed; see the core's `timing`).
    #[pyo3(signature = (waypoints, arrive, depart, acceleration, at))]
    fn sample_motion<'py>(
        &self,
        py: Python<'py>,
        waypoints: numpy::PyReadonlyArray2<f64>,
        arrive: Vec<f64>,
        depart: Vec<f64>,
        acceleration: Option<Vec<f64>>,
        at: Vec<f64>,
    ) -> PyResult<Sampled<'py>> {
        let flat = self.waypoints(py, &waypoints)?;
        let (pos, vel) = morseplan_core::replay::sample_motion(&self.rm.checker.space, &flat, &arrive, &depart, acceleration.as_deref(), &at).py(py)?;
        let dof = self.rm.complex.dof;
        Ok((array2(py, pos, dof)?, array2(py, vel, dof)?))
    }

    /// Per DOF, the largest |velocity| and |acceleration| over the timed path's motions (see
    /// `sample_motion`).
    #[pyo3(signature = (waypoints, arrive, depart, acceleration))]
    fn motion_peaks(
        &self,
        py: Python<'_>,
        waypoints: numpy::PyReadonlyArray2<f64>,
        arrive: Vec<f64>,
        depart: Vec<f64>,
        acceleration: Option<Vec<f64>>,
    ) -> PyResult<(Vec<f64>, Vec<f64>)> {
        let flat = self.waypoints(py, &waypoints)?;
        morseplan_core::replay::motion_peaks(&self.rm.checker.space, &flat, &arrive, &depart, acceleration.as_deref()).py(py)
    }

    /// Shortest static path (success False and a reason when there is none).
    fn query(&self, py: Python<'_>, start: Vec<f64>, goal: Vec<f64>) -> PyResult<StaticPath> {
        guard(py, || {
            let rm = self.rm.clone();
            let cancel = morseplan_core::progress::Cancel::new();
            let found = interruptible(py, &cancel, || self.with_ws(|ws| rm.query(&start, &goal, Some(&cancel), ws)))?.py(py)?;
            match found {
                Ok((path, configs)) => StaticPath::found(py, rm.complex.num_vertices(), &path, configs, rm.complex.dof),
                Err(why) => StaticPath::failed(py, why.message().to_string(), rm.complex.dof),
            }
        })
    }

    /// Ranked diverse paths as `settings` say, the number of searches, what the class search
    /// found, and the reason when there are none.
    #[pyo3(signature = (start, goal, settings=None))]
    fn diverse_paths(&self, py: Python<'_>, start: Vec<f64>, goal: Vec<f64>, settings: Option<&DiverseSettings>) -> PyResult<DiverseRoutes> {
        let p = diverse_params(settings);
        let cancel = p.cancel.clone();
        guard(py, || {
            let rm = self.rm.clone();
            let found = interruptible(py, &cancel, || -> Result<_, morseplan_core::CoreError> {
                let ov = rm.overlay_or_cancel(&start, &goal, Some(&p.cancel))?;
                p.cancel.check()?;
                let set = self.with_ws(|ws| rm.diverse_or_why(&ov, &p, ws))?;
                Ok((ov, set))
            })?;
            let (ov, set) = found.py(py)?;
            match set {
                Ok(set) => DiverseRoutes::new(py, &rm, &ov, &set),
                Err(why) => Ok(DiverseRoutes::none(why.message().to_string())),
            }
        })
    }

    /// Connect a query and compute its ranked diverse paths as `settings` say (the static
    /// part of planning).
    #[pyo3(signature = (start, goal, settings=None))]
    fn prepare_query(&self, py: Python<'_>, start: Vec<f64>, goal: Vec<f64>, settings: Option<&DiverseSettings>) -> PyResult<crate::dynamic::QueryCore> {
        self.prepare(py, start, goal, diverse_params(settings))
    }

    /// The winding-number label points (m, 2) of a planar robot, in the plane of its (x, y)
    /// DOFs: entry i of a path's `homotopy` is its winding number around point i. None for
    /// other robots or when no obstacle holds a label point.
    fn homotopy_points<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        let rm = self.rm.clone();
        match py.detach(|| rm.homotopy_labels()) {
            Some(l) => Ok(Some(array2(py, l.points.iter().flat_map(|p| *p).collect(), 2)?)),
            None => Ok(None),
        }
    }

    // ----- topology -----
    fn has_topology(&self) -> bool {
        self.rm.topology.is_some()
    }
    fn obstacle_points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let t = self.topology(py)?;
        array2(py, t.obstacle_points.clone(), t.dof)
    }
    fn morse_values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_vec(py, self.topology(py)?.f.clone()))
    }
    fn morse_distance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_vec(py, self.topology(py)?.d.clone()))
    }
    fn morse_density<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<u32>>> {
        Ok(PyArray1::from_vec(py, self.topology(py)?.gamma.clone()))
    }
    fn critical_indices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<u32>>> {
        Ok(PyArray1::from_vec(py, self.topology(py)?.critical.clone()))
    }
    fn critical_kinds(&self, py: Python<'_>) -> PyResult<Vec<&'static str>> {
        use morseplan_core::topology::morse::Extremum;
        Ok(self.topology(py)?.kind.iter().map(|k| if *k == Extremum::Maximum { "max" } else { "min" }).collect())
    }
    fn feasible<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyArray1<u32>>>> {
        Ok(self.topology(py)?.feasible.iter().map(|f| PyArray1::from_vec(py, f.clone())).collect())
    }
    fn regions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i64>>> {
        Ok(PyArray1::from_vec(py, i64_ids(&self.topology(py)?.region)))
    }
    #[getter]
    fn omega(&self, py: Python<'_>) -> PyResult<f64> {
        Ok(self.topology(py)?.omega)
    }
    #[getter]
    fn critical_radius(&self, py: Python<'_>) -> PyResult<f64> {
        Ok(self.topology(py)?.critical_radius)
    }
    #[getter]
    fn num_regions(&self, py: Python<'_>) -> PyResult<usize> {
        Ok(self.topology(py)?.num_regions())
    }
    #[getter]
    fn uobprm_segments(&self, py: Python<'_>) -> PyResult<usize> {
        Ok(self.topology(py)?.segments)
    }
}

/// The diverse-path parameters of `settings` (the core's defaults when None) for one call.
fn diverse_params(settings: Option<&DiverseSettings>) -> DiverseParams {
    settings.map_or_else(|| DiverseParams::new(morseplan_core::topology::diverse::DEFAULT_K), DiverseSettings::for_call)
}
