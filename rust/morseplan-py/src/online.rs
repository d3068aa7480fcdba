//! The online planner from Python: `OnlineCore` wraps the core's `execution::online::Online`;
//! each update's outcome is an `OnlineUpdate` with typed fields (no dict).

use crate::convert::array2;
use crate::dynamic::ObstaclesCore;
use crate::errors::{guard, same_scene, IntoPyResult};
use crate::results::failure_fields;
use morseplan_core::execution::online::{prepare_predictions, Answer, Online, Predicted, Update};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

/// A query's online planner: the plan in hand, kept or re-recovered at every update.
#[pyclass(module = "morseplan._core")]
pub struct OnlineCore {
    pub(crate) online: Online,
    pub(crate) scene_id: u64,
    pub(crate) dof: usize,
    /// How each update takes its predictions: known up to this many seconds ahead (None: as
    /// given), and each also `margin` seconds late and early.
    pub(crate) horizon: Option<f64>,
    pub(crate) margin: f64,
}

/// What one update did, and the plan from the robot's state.
#[pyclass(module = "morseplan._core", frozen, get_all)]
pub struct OnlineUpdate {
    /// "kept", "recovered", "failed" or "arrived".
    answer: &'static str,
    t: f64,
    /// When the plan in hand met a predicted body (None: it did not).
    conflict_t: Option<f64>,
    /// The robot's distance from its plan, when beyond the tolerance.
    off_plan: Option<f64>,
    reason: String,
    /// Why the update failed, a name of `morseplan.failure.CAUSES` (None when it did not).
    failure: Option<&'static str>,
    /// The moving body at fault and when, where there is one (a start blocked).
    failure_body: Option<String>,
    failure_time: Option<f64>,
    /// The re-recovery's strategy ("direct", "deflected", "fallback", "failed"), None if none ran.
    strategy: Option<&'static str>,
    /// Where the re-recovery's path came from ("remainder", "diverse 2", "search", "none").
    source: Option<String>,
    recovery_time_s: f64,
    collision_checks: u64,
    paths_tried: usize,
    check_time_s: f64,
    time_s: f64,
    /// The plan in hand from the robot's state (empty when there is none).
    configs: Py<PyArray2<f64>>,
    times: Py<PyArray1<f64>>,
    departures: Py<PyArray1<f64>>,
    vertices: Py<PyArray1<i64>>,
}

impl OnlineCore {
    /// What update `u` tells Python.
    fn answer(&self, py: Python<'_>, u: Update) -> PyResult<OnlineUpdate> {
        let (failure, failure_body, failure_time) = failure_fields(u.failure.as_ref());
        // A failed update hands out no plan: the one in hand is blocked.
        let rest = if u.answer == Answer::Failed { None } else { self.online.remainder() };
        let (configs, times, departures, vertices) = match rest {
            Some((p, ids)) => (p.configs, p.arrive, p.depart, ids),
            None => (vec![], vec![], vec![], vec![]),
        };
        let r = u.recovery.as_ref();
        Ok(OnlineUpdate {
            answer: u.answer.name(),
            t: u.t,
            conflict_t: u.conflict,
            off_plan: u.off_plan,
            reason: u.reason.clone(),
            failure,
            failure_body,
            failure_time,
            strategy: r.map(|r| r.strategy.name()),
            source: r.map(|r| r.source.name()),
            recovery_time_s: r.map_or(0.0, |r| r.time_s),
            collision_checks: r.map_or(0, |r| r.checks),
            paths_tried: r.map_or(0, |r| r.tried),
            check_time_s: u.check_s,
            time_s: u.time_s,
            configs: array2(py, configs, self.dof)?.unbind(),
            times: PyArray1::from_vec(py, times).unbind(),
            departures: PyArray1::from_vec(py, departures).unbind(),
            vertices: PyArray1::from_vec(py, vertices).unbind(),
        })
    }
}

#[pymethods]
impl OnlineCore {
    /// One update (`execution::online::Online::update`): the robot at time `t` at `q` (None:
    /// where its plan has it), the bodies predicted as `predictions` (known up to t + the
    /// planner's horizon when it has one), each also the planner's margin late and early for a
    /// new plan to keep clear of when it can. The GIL is released while it runs.
    #[pyo3(signature = (t, q, predictions))]
    fn update(&mut self, py: Python<'_>, t: f64, q: Option<Vec<f64>>, predictions: &ObstaclesCore) -> PyResult<OnlineUpdate> {
        let (horizon, margin) = (self.horizon, self.margin);
        same_scene(py, "predictions", self.scene_id, predictions.scene_id)?;
        let given = predictions.obstacles.clone();
        let online = &mut self.online;
        let u = guard(py, || {
            py.detach(|| {
                online.check_time(t)?; // before the predictions are built at t
                let (bodies, cautious) = prepare_predictions(&given, t, horizon, margin)?;
                let pred = Predicted { bodies: &bodies, cautious: cautious.as_ref(), watched: None, until: f64::INFINITY };
                online.update(t, q.as_deref(), &pred)
            })
            .py(py)
        })?;
        self.answer(py, u)
    }

    /// Configuration-space distance from its plan beyond which the robot is re-joined.
    #[getter]
    fn tolerance(&self) -> f64 {
        self.online.tolerance()
    }
}
