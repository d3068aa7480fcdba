//! Moving obstacles and recovery planning from Python.

use crate::convert::{array2, iso_to_xyzq};
use crate::errors::{field_error, guard, interruptible, same_scene, IntoPyResult};
use crate::online::OnlineCore;
use crate::results::{DiverseRoute, ExecutionOutcome, PlanOutcome};
use crate::roadmap::RoadmapCore;
use crate::scene::{RobotCore, SceneCore};
use crate::settings::{api_defaults, ExecutionSettings, PlanSettings};
use morseplan_core::execution::online::Online;
use morseplan_core::execution::run::{deviated, execute, ExecParams};
use morseplan_core::geometry::Iso;
use morseplan_core::limits::Limits;
use morseplan_core::planning::query::Query;
use morseplan_core::planning::{PlanParams, Planner};
use morseplan_core::progress::Cancel;
use morseplan_core::roadmap::Roadmap;
use morseplan_core::robot::{default_position_resolution, RobotModel, DEFAULT_ANGULAR_RESOLUTION};
use morseplan_core::spacetime::intervals::StandingMemo;
use morseplan_core::spacetime::walks::{random_bodies, Avoid, RandomObstacles};
use morseplan_core::spacetime::{MovingBody, Obstacles, Repeat, Trajectory};
use morseplan_core::topology::diverse::DiverseParams;
use morseplan_core::ErrorKind;
use numpy::{PyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use std::sync::Arc;

/// A body given by timed waypoints: (name, robot, waypoints (n, dof), times (n,), repeat).
type WaypointBody<'py> = (String, PyRef<'py, RobotCore>, PyReadonlyArray2<'py, f64>, Vec<f64>, String);
/// When a body occupies a configuration: (from, to, the name of a body there).
type Occupied = (f64, f64, Option<String>);
/// A body's trajectory for Python: (waypoints (n, dof), times (n,), repeat).
type TrajectoryArrays<'py> = (Bound<'py, numpy::PyArray2<f64>>, Bound<'py, PyArray1<f64>>, &'static str);

/// A set of moving bodies with their trajectories (immutable once built).
#[pyclass(module = "morseplan._core", frozen)]
pub struct ObstaclesCore {
    pub obstacles: Arc<Obstacles>,
    /// Fingerprint of the static scene the bodies move in (see SceneCore).
    pub scene_id: u64,
}

fn body_space(scene: &SceneCore, model: &RobotModel) -> morseplan_core::space::ConfigSpace {
    model.space(&scene.world.bounds, default_position_resolution(model), DEFAULT_ANGULAR_RESOLUTION)
}

impl ObstaclesCore {
    /// `f(body, t)` for every time (outer) and body (inner); times must be finite.
    fn each_body_at<T>(&self, py: Python<'_>, times: &[f64], f: impl Fn(&MovingBody, f64) -> T) -> PyResult<Vec<Vec<T>>> {
        if let Some(i) = times.iter().position(|t| !t.is_finite()) {
            return Err(field_error(py, ErrorKind::Query, &format!("times[{i}]"), times[i], "a time must be a finite number"));
        }
        Ok(times.iter().map(|&t| self.obstacles.bodies.iter().map(|b| f(b, t)).collect()).collect())
    }
}

#[pymethods]
impl ObstaclesCore {
    /// Bodies from explicit timed waypoints: a list of (name, robot, waypoints (n, dof),
    /// times (n,), repeat in {"hold", "pingpong", "loop"}).
    #[staticmethod]
    fn from_waypoints<'py>(py: Python<'py>, scene: &SceneCore, bodies: Vec<WaypointBody<'py>>) -> PyResult<ObstaclesCore> {
        let mut out = Vec::new();
        for (name, robot, waypoints, times, repeat) in bodies {
            let model = robot.robot.clone();
            let field = format!("obstacle '{name}'");
            let w = waypoints.as_array();
            if w.ndim() != 2 || w.shape()[1] != model.dof() {
                return Err(field_error(
                    py,
                    ErrorKind::Obstacle,
                    &format!("{field}.waypoints"),
                    format!("shape {:?}", w.shape()),
                    &format!("must be (n, {}) for a {}-DOF body", model.dof(), model.dof()),
                ));
            }
            let configs: Vec<f64> = w.iter().copied().collect();
            let repeat = Repeat::parse(&repeat).py(py)?;
            let traj = Trajectory::new(model.dof(), configs, times, repeat, &field).py(py)?;
            let space = body_space(scene, &model);
            out.push(MovingBody::new(name, model, space, traj).py(py)?);
        }
        Ok(ObstaclesCore { obstacles: Arc::new(Obstacles { bodies: out }), scene_id: scene.obstacle_fingerprint })
    }

    /// The paper's generator: `count` copies of `body` each walking `steps` random edges of a
    /// roadmap built for that body over the static scene (the robot's own roadmap when `prm`
    /// is given), back and forth at `speed`. With `avoid`, walks whose body hits the robot at
    /// `avoid` while it could cross one roadmap edge (a radius at `speed`) are redrawn.
    #[staticmethod]
    #[pyo3(signature = (scene, body, count, seed, speed=None, steps=None, prm=None, prm_samples=None, avoid=None, robot=None))]
    #[allow(clippy::too_many_arguments)]
    fn random(
        py: Python<'_>,
        scene: &SceneCore,
        body: &RobotCore,
        count: u64,
        seed: u64,
        speed: Option<f64>,
        steps: Option<u64>,
        prm: Option<&RoadmapCore>,
        prm_samples: Option<u64>,
        avoid: Option<Vec<f64>>,
        robot: Option<&RoadmapCore>,
    ) -> PyResult<ObstaclesCore> {
        let speed = speed.unwrap_or(RandomObstacles::DEFAULT_SPEED);
        // The roadmaps given set the limits of the body's own roadmap and of the walks.
        let limits = robot.or(prm).map_or_else(Limits::default, |r| r.rm.params.limits);
        let cancel = Cancel::new();
        let p = RandomObstacles {
            count: count as usize,
            seed,
            speed,
            steps: steps.map_or(RandomObstacles::DEFAULT_STEPS, |s| s as usize),
            prm_samples: prm_samples.map_or(RandomObstacles::DEFAULT_PRM_SAMPLES, |s| s as usize),
            limits,
            cancel: cancel.clone(),
        };
        let avoid = match (robot, avoid) {
            (Some(r), Some(q)) => Some((r.rm.clone(), q)),
            (None, Some(_)) => {
                return Err(field_error(
                    py,
                    ErrorKind::Obstacle,
                    "avoid",
                    "given without robot",
                    "avoid needs the robot's roadmap (robot=) to check the start against",
                ))
            }
            _ => None,
        };
        let prm = prm.map(|r| r.rm.clone());
        let (world, model) = (scene.world.clone(), body.robot.clone());
        guard(py, || {
            let bodies = interruptible(py, &cancel, || {
                // Keep the start clear while the robot crosses its first edge (a radius at its speed).
                let avoid = avoid.as_ref().map(|(rm, q)| Avoid { checker: &rm.checker, start: q, horizon: rm.complex.radius / speed });
                random_bodies(&world, &model, &p, prm.as_deref(), avoid.as_ref())
            })?
            .py(py)?;
            Ok(ObstaclesCore { obstacles: Arc::new(Obstacles { bodies }), scene_id: scene.obstacle_fingerprint })
        })
    }

    /// The same bodies as they really move: each deviating from its trajectory by `deviation`
    /// (speed factors, pauses, detours; seeded by `seed`) over world times [0, until], detours
    /// kept clear of the roadmap's static scene. Trajectories of timed waypoints, held at the end.
    fn deviated(&self, py: Python<'_>, roadmap: &RoadmapCore, deviation: f64, seed: u64, until: f64) -> PyResult<ObstaclesCore> {
        same_scene(py, "obstacles", roadmap.scene_id, self.scene_id)?;
        let (rm, given) = (roadmap.rm.clone(), self.obstacles.clone());
        guard(py, || {
            let truth = py.detach(|| deviated(&rm, &given, deviation, seed, until)).py(py)?;
            Ok(ObstaclesCore { obstacles: Arc::new(truth), scene_id: self.scene_id })
        })
    }

    /// Constant-velocity predictions of these bodies (`execution::online::constant_velocity`)
    /// from two observations: configurations `before`, then `now` `dt` seconds later at time
    /// `t` (one per body, in order), each body's velocity held for `horizon` seconds and known
    /// over those seconds only.
    fn constant_velocity(&self, py: Python<'_>, t: f64, now: Vec<Vec<f64>>, before: Vec<Vec<f64>>, dt: f64, horizon: f64) -> PyResult<ObstaclesCore> {
        let n = self.obstacles.bodies.len();
        for (name, v) in [("now", now.len()), ("before", before.len())] {
            if v != n {
                return Err(field_error(py, ErrorKind::Obstacle, name, v, &format!("needs one configuration per body ({n})")));
            }
        }
        morseplan_core::execution::online::check_observation_times(t, dt, horizon).py(py)?;
        let mut bodies = Vec::with_capacity(n);
        for (i, b) in self.obstacles.bodies.iter().enumerate() {
            // Where a tracker sees a body is not bounded by the scene (people walk in).
            for (name, c) in [("now", &now[i]), ("before", &before[i])] {
                if c.len() != b.model.dof() || c.iter().any(|x| !x.is_finite()) {
                    return Err(field_error(
                        py,
                        ErrorKind::Obstacle,
                        &format!("{name}[{i}]"),
                        format!("{c:?}"),
                        &format!("must be {} finite numbers (body '{}')", b.model.dof(), b.name),
                    ));
                }
            }
            bodies.push(morseplan_core::execution::online::constant_velocity(b, &before[i], &now[i], dt, t, horizon).py(py)?);
        }
        Ok(ObstaclesCore { obstacles: Arc::new(Obstacles { bodies }), scene_id: self.scene_id })
    }

    #[getter]
    fn num_bodies(&self) -> usize {
        self.obstacles.bodies.len()
    }
    fn names(&self) -> Vec<String> {
        self.obstacles.bodies.iter().map(|b| b.name.clone()).collect()
    }
    /// (waypoints (n, dof), times (n,), repeat) of each body.
    fn trajectories<'py>(&self, py: Python<'py>) -> PyResult<Vec<TrajectoryArrays<'py>>> {
        self.obstacles
            .bodies
            .iter()
            .map(|b| {
                let rep = b.traj.repeat.name();
                Ok((array2(py, b.traj.configs.clone(), b.traj.dof)?, PyArray1::from_vec(py, b.traj.times.clone()), rep))
            })
            .collect()
    }
    /// Configuration of each body at each time: (len(times), bodies) list of lists.
    fn configs_at(&self, py: Python<'_>, times: Vec<f64>) -> PyResult<Vec<Vec<Vec<f64>>>> {
        self.each_body_at(py, &times, |b, t| {
            let mut q = vec![0.0; b.model.dof()];
            b.traj.config_at(&b.space, t, &mut q);
            q
        })
    }
    /// World pose [x, y, z, qw, qx, qy, qz] of every link of every body at each time.
    fn link_poses_at(&self, py: Python<'_>, times: Vec<f64>) -> PyResult<Vec<Vec<Vec<[f64; 7]>>>> {
        self.each_body_at(py, &times, |b, t| {
            let mut q = vec![0.0; b.model.dof()];
            let mut poses = vec![Iso::identity(); b.model.links.len()];
            b.poses_at(t, &mut q, &mut poses);
            poses.iter().map(iso_to_xyzq).collect()
        })
    }
}

/// One query (start, goal) on a roadmap with its ranked diverse paths, prepared once and
/// planned against any number of obstacle situations.
#[pyclass(module = "morseplan._core", frozen)]
pub struct QueryCore {
    rm: Arc<Roadmap>,
    q: Arc<Query>,
    scene_id: u64,
}

impl RoadmapCore {
    pub fn prepare(&self, py: Python<'_>, start: Vec<f64>, goal: Vec<f64>, p: DiverseParams) -> PyResult<QueryCore> {
        let rm = self.rm.clone();
        guard(py, || {
            let q = interruptible(py, &p.cancel, || Query::prepare(&rm, &start, &goal, &p))?.py(py)?;
            Ok(QueryCore { rm, q: Arc::new(q), scene_id: self.scene_id })
        })
    }
}

#[pymethods]
impl QueryCore {
    #[getter]
    fn prepare_time_s(&self) -> f64 {
        self.q.prepare_s
    }
    #[getter]
    fn searches(&self) -> usize {
        self.q.searches
    }
    #[getter]
    fn num_paths(&self) -> usize {
        self.q.diverse.len()
    }
    /// The query's ranked diverse paths.
    fn diverse(&self, py: Python<'_>) -> PyResult<Vec<DiverseRoute>> {
        self.q.diverse.iter().map(|d| DiverseRoute::new(py, &self.rm, &self.q.ov, d)).collect()
    }

    /// Plan among moving obstacles: planner "t2" (Algorithms 1 and 2), "t1" (traffic density
    /// baseline) or "replan" (space-time search over the whole roadmap), as `settings` say.
    #[pyo3(signature = (obstacles, planner=None, settings=None))]
    fn plan(&self, py: Python<'_>, obstacles: &ObstaclesCore, planner: Option<&str>, settings: Option<&PlanSettings>) -> PyResult<PlanOutcome> {
        let kind = Planner::parse(planner.unwrap_or(Planner::ALL[0].name())).py(py)?;
        self.same_scene(py, obstacles)?;
        let params = self.params(py, settings)?;
        let obs = obstacles.obstacles.clone();
        guard(py, || {
            let (plan, elapsed) = interruptible(py, &params.cancel, || self.q.plan(&self.rm, &obs, kind, &params))?.py(py)?;
            PlanOutcome::new(py, &self.rm, &self.q, &plan, elapsed, kind)
        })
    }

    /// The error `plan` would give with `settings` among `obstacles`, without planning (None:
    /// it would plan).
    #[pyo3(signature = (obstacles, settings=None))]
    fn check(&self, py: Python<'_>, obstacles: &ObstaclesCore, settings: Option<&PlanSettings>) -> PyResult<()> {
        self.same_scene(py, obstacles)?;
        let params = self.params(py, settings)?;
        self.q.check(&self.rm, &obstacles.obstacles, &params).py(py)
    }

    /// The earliest the robot could reach the goal leaving at `t0` at `speed` (None: no
    /// static path), and when bodies of `obstacles` occupy the goal in the `window` seconds
    /// from then: (from, to, name of a body there) per interval (failure cause "goal_blocked").
    fn goal_occupied(&self, py: Python<'_>, obstacles: &ObstaclesCore, t0: f64, speed: f64, window: f64) -> PyResult<(Option<f64>, Vec<Occupied>)> {
        self.same_scene(py, obstacles)?;
        for (name, v) in [("t0", t0), ("speed", speed), ("window", window)] {
            if !v.is_finite() || (name != "t0" && v <= 0.0) {
                return Err(field_error(py, ErrorKind::Config, name, v, "must be a finite number (> 0 but for t0)"));
            }
        }
        let Some(first) = self.q.earliest_arrival(t0, speed) else { return Ok((None, vec![])) };
        let obs = obstacles.obstacles.clone();
        let spans = guard(py, || Ok(py.detach(|| self.q.goal_occupied(&self.rm, &obs, first, first + window))))?;
        Ok((Some(first), spans.into_iter().map(|(a, b, k)| (a, b, k.map(|k| obs.bodies[k].name.clone()))).collect()))
    }

    /// An online planner for this query (`execution::online`): plans from the start at time
    /// `t0` against `obstacles` with `planner` ("t2" or "replan") as `settings` say (full
    /// budgets for this first plan), then re-recovers within `recovery_expansions` and
    /// `recovery_checks` at each update, taking each update's predictions as known up to
    /// `horizon` seconds ahead and also `margin` seconds late and early. Returns the planner and
    /// the first plan (as `plan` gives it).
    #[pyo3(signature = (obstacles, planner=None, settings=None, t0=0.0, tolerance=None, recovery_expansions=None, recovery_checks=None, horizon=None, margin=None))]
    #[allow(clippy::too_many_arguments)]
    fn online(
        &self,
        py: Python<'_>,
        obstacles: &ObstaclesCore,
        planner: Option<&str>,
        settings: Option<&PlanSettings>,
        t0: f64,
        tolerance: Option<f64>,
        recovery_expansions: Option<u64>,
        recovery_checks: Option<u64>,
        horizon: Option<f64>,
        margin: Option<f64>,
    ) -> PyResult<(OnlineCore, PlanOutcome)> {
        self.same_scene(py, obstacles)?;
        let margin = margin.unwrap_or(morseplan_core::execution::online::DEFAULT_MARGIN);
        morseplan_core::execution::online::check_prediction_params(horizon, margin).py(py)?;
        let kind = Planner::parse(planner.unwrap_or(Planner::ALL[0].name())).py(py)?;
        let params = self.params(py, settings)?;
        let d = ExecParams::default();
        let rec = ExecParams {
            recovery_expansions: recovery_expansions.map_or(d.recovery_expansions, |n| usize::try_from(n).unwrap_or(usize::MAX)),
            recovery_checks: recovery_checks.unwrap_or(d.recovery_checks),
            ..d
        };
        rec.check().py(py)?;
        let recovery = PlanParams {
            max_expansions: rec.recovery_expansions,
            max_checks: rec.recovery_checks,
            standing_memo: Some(Arc::new(StandingMemo::new(self.rm.clone()))),
            ..params.clone()
        };
        let mut online = Online::new(self.rm.clone(), self.q.clone(), kind, recovery, tolerance).py(py)?;
        let obs = obstacles.obstacles.clone();
        let cancel = params.cancel.clone();
        guard(py, || {
            let ((plan, elapsed), online) = interruptible(py, &cancel, move || online.start(t0, &obs, &params).map(|r| (r, online)))?.py(py)?;
            let first = PlanOutcome::new(py, &self.rm, &self.q, &plan, elapsed, kind)?;
            Ok((OnlineCore { online, scene_id: self.scene_id, dof: self.rm.complex.dof, horizon, margin }, first))
        })
    }

    /// Execute the query in closed loop (`execution::run`) as `execution` says: plan once
    /// against `obstacles` (the given trajectories) with the strategy's planner as `settings`
    /// say, then follow the plan among `truth` (the same bodies as they really move),
    /// observing them every control period, predicting them over the horizon, and
    /// re-recovering from the current state with the strategy ("t2", "replan" or "none") when
    /// the rest of the plan is no longer valid. The whole loop runs in the core, without the GIL.
    #[pyo3(signature = (obstacles, truth, execution=None, settings=None))]
    fn execute(
        &self,
        py: Python<'_>,
        obstacles: &ObstaclesCore,
        truth: &ObstaclesCore,
        execution: Option<&ExecutionSettings>,
        settings: Option<&PlanSettings>,
    ) -> PyResult<ExecutionOutcome> {
        for o in [obstacles, truth] {
            self.same_scene(py, o)?;
        }
        let ep = execution.map_or_else(ExecParams::default, |e| e.params.clone());
        let params = self.params(py, settings)?;
        let (given, real) = (obstacles.obstacles.clone(), truth.obstacles.clone());
        let (rm, q) = (self.rm.clone(), self.q.clone());
        guard(py, || {
            let out = interruptible(py, &params.cancel, || execute(&rm, &q, &given, &real, &params, &ep))?.py(py)?;
            ExecutionOutcome::new(py, &rm, &q, &ep, &real, out)
        })
    }
}

impl QueryCore {
    /// The plan parameters of `settings` (the core's defaults when None) for one call.
    fn params(&self, py: Python<'_>, settings: Option<&PlanSettings>) -> PyResult<PlanParams> {
        match settings {
            Some(s) => s.for_call(self.rm.complex.dof).py(py),
            None => Ok(PlanParams { cancel: Cancel::new(), ..api_defaults() }),
        }
    }

    /// ObstacleError unless the bodies move in this roadmap's static scene.
    fn same_scene(&self, py: Python<'_>, obstacles: &ObstaclesCore) -> PyResult<()> {
        same_scene(py, "obstacles", self.scene_id, obstacles.scene_id)
    }
}
