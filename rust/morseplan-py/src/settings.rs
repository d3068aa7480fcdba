//! Settings passed to the planners as one typed object each, made from Python's keywords: the
//! core's defaults for those not given, checked by the core's own `validate` when the object is
//! made (so a bad value is refused where the user gave it, not when the plan runs).

use crate::errors::IntoPyResult;
use morseplan_core::execution::run::{ExecParams, Predictor, Replanning};
use morseplan_core::planning::{PlanParams, SMOOTH_BY_DEFAULT, WAIT_BY_DEFAULT};
use morseplan_core::progress::Cancel;
use morseplan_core::topology::diverse::{DiverseParams, Diversity, Ranking, DEFAULT_K};
use pyo3::prelude::*;

/// A count from Python (any 64-bit unsigned value; the core judges it).
fn count(v: u64) -> usize {
    usize::try_from(v).unwrap_or(usize::MAX)
}

/// The plan parameters the Python API plans with when not told: the core's, waiting and
/// smoothing as the API's defaults say.
pub fn api_defaults() -> PlanParams {
    PlanParams { wait: WAIT_BY_DEFAULT, smooth: SMOOTH_BY_DEFAULT, ..PlanParams::default() }
}

/// How a plan among moving obstacles is made (`planning::PlanParams`).
#[pyclass(module = "morseplan._core", frozen)]
pub struct PlanSettings {
    params: PlanParams,
    /// As given: one limit for every DOF or one per DOF (checked and expanded to the robot's
    /// DOFs when a query plans with it).
    acceleration: Option<Vec<f64>>,
}

impl PlanSettings {
    /// The parameters for one call on a robot of `dof` DOFs, with a fresh cancel flag.
    pub fn for_call(&self, dof: usize) -> morseplan_core::Result<PlanParams> {
        let mut p = self.params.clone();
        p.acceleration = self.acceleration.as_ref().map(|a| morseplan_core::timing::check_acceleration(dof, a)).transpose()?;
        p.cancel = Cancel::new();
        p.validate()?;
        Ok(p)
    }
}

#[pymethods]
impl PlanSettings {
    #[new]
    #[pyo3(signature = (*, speed=None, fallback=None, labels_per_node=None, max_expansions=None, early_stop=None, deflect_labels=None, deflect_budget=None, wait=None, horizon=None, wait_step=None, improve_effort=None, smooth=None, acceleration=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        speed: Option<f64>,
        fallback: Option<bool>,
        labels_per_node: Option<u64>,
        max_expansions: Option<u64>,
        early_stop: Option<bool>,
        deflect_labels: Option<u64>,
        deflect_budget: Option<u64>,
        wait: Option<bool>,
        horizon: Option<f64>,
        wait_step: Option<f64>,
        improve_effort: Option<f64>,
        smooth: Option<bool>,
        acceleration: Option<Vec<f64>>,
    ) -> PyResult<Self> {
        let d = api_defaults();
        let params = PlanParams {
            speed: speed.unwrap_or(d.speed),
            fallback: fallback.unwrap_or(d.fallback),
            labels_per_node: labels_per_node.map_or(d.labels_per_node, count),
            max_expansions: max_expansions.map_or(d.max_expansions, count),
            early_stop: early_stop.unwrap_or(d.early_stop),
            deflect_labels: deflect_labels.map_or(d.deflect_labels, count),
            deflect_budget: deflect_budget.map_or(d.deflect_budget, count),
            wait: wait.unwrap_or(d.wait),
            horizon,
            wait_step,
            improve_effort: improve_effort.unwrap_or(d.improve_effort),
            smooth: smooth.unwrap_or(d.smooth),
            ..d
        };
        // Acceleration limits are judged with the robot's DOF count, when a query plans.
        params.validate().py(py)?;
        Ok(PlanSettings { params, acceleration })
    }
}

/// How a closed-loop execution runs and re-recovers (`execution::run::ExecParams`); the online
/// planner takes its recovery budgets.
#[pyclass(module = "morseplan._core", frozen)]
pub struct ExecutionSettings {
    pub(crate) params: ExecParams,
}

#[pymethods]
impl ExecutionSettings {
    #[new]
    #[pyo3(signature = (*, strategy=None, predictor=None, control_period=None, horizon=None, max_time=None, margin=None, recovery_expansions=None, recovery_checks=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        strategy: Option<&str>,
        predictor: Option<&str>,
        control_period: Option<f64>,
        horizon: Option<f64>,
        max_time: Option<f64>,
        margin: Option<f64>,
        recovery_expansions: Option<u64>,
        recovery_checks: Option<u64>,
    ) -> PyResult<Self> {
        let d = ExecParams::default();
        let params = ExecParams {
            control_period: control_period.unwrap_or(d.control_period),
            horizon,
            predictor: predictor.map_or(Ok(d.predictor), Predictor::parse).py(py)?,
            replanning: strategy.map_or(Ok(d.replanning), Replanning::parse).py(py)?,
            max_time,
            margin,
            recovery_expansions: recovery_expansions.map_or(d.recovery_expansions, count),
            recovery_checks: recovery_checks.unwrap_or(d.recovery_checks),
        };
        params.check().py(py)?;
        Ok(ExecutionSettings { params })
    }
}

/// How a query's diverse paths are found and ranked (`topology::diverse::DiverseParams`).
#[pyclass(module = "morseplan._core", frozen)]
pub struct DiverseSettings {
    params: DiverseParams,
}

impl DiverseSettings {
    /// The parameters for one call, with a fresh cancel flag.
    pub fn for_call(&self) -> DiverseParams {
        DiverseParams { cancel: Cancel::new(), ..self.params.clone() }
    }
}

#[pymethods]
impl DiverseSettings {
    #[new]
    #[pyo3(signature = (*, k=None, ranking=None, tolerance=None, max_searches=None, diversity=None, budget=None, min_classes=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        k: Option<u64>,
        ranking: Option<&str>,
        tolerance: Option<f64>,
        max_searches: Option<u64>,
        diversity: Option<&str>,
        budget: Option<f64>,
        min_classes: Option<u64>,
    ) -> PyResult<Self> {
        let mut p = DiverseParams::new(k.map_or(DEFAULT_K, count));
        p.max_searches = max_searches.map_or(p.max_searches, count);
        p.ranking = Ranking::parse(ranking.unwrap_or(Ranking::NAMES[0]), tolerance.unwrap_or(Ranking::DEFAULT_TOLERANCE)).py(py)?;
        p.diversity = diversity.map_or(Ok(p.diversity), Diversity::parse).py(py)?;
        p.budget = budget.unwrap_or(p.budget);
        p.min_classes = min_classes.map_or(p.min_classes, count);
        p.validate().py(py)?;
        Ok(DiverseSettings { params: p })
    }
}
