//! Python bindings of morseplan (`morseplan._core`): conversions, errors and GIL handling only;
//! all planning work lives in `morseplan-core`.

mod convert;
mod dynamic;
mod errors;
mod online;
mod results;
mod roadmap;
mod scene;
mod settings;

use morseplan_core::collision::ValidationMode;
use morseplan_core::execution::run::{ExecParams, Predictor, Replanning};
use morseplan_core::limits::Limits;
use morseplan_core::planning::Planner;
use morseplan_core::robot::{BaseKind, JointKind};
use morseplan_core::spacetime::walks::RandomObstacles;
use morseplan_core::spacetime::Repeat;
use morseplan_core::topology::diverse::{Diversity, Ranking, DEFAULT_K, SEARCHES_PER_PATH};
use morseplan_core::ErrorKind;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

/// The folder of the on-disk model cache (convex pieces of meshes, sphere covers), or None
/// when it is off (`MORSEPLAN_CACHE_DIR` empty or "off"; read once, at import).
#[pyfunction]
fn model_cache_dir() -> Option<String> {
    morseplan_core::cache::global().dir.as_ref().map(|d| d.to_string_lossy().into_owned())
}

/// Acceleration limits as a plan takes them (`timing::check_acceleration`): one per DOF of a
/// robot of `dof` DOFs; ConfigError naming the bad entry.
#[pyfunction]
fn check_acceleration(py: Python<'_>, dof: usize, values: Vec<f64>) -> PyResult<Vec<f64>> {
    use errors::IntoPyResult;
    morseplan_core::timing::check_acceleration(dof, &values).map(|a| a.to_vec()).py(py)
}

/// The canonical name of `name` among the core's names of `kind` ("planner", "repeat", "base",
/// "joint", "ranking", "validation", "diversity"), aliases included; the typed error of the core's own parser otherwise.
#[pyfunction]
fn canonical_name(py: Python<'_>, kind: &str, name: &str) -> PyResult<&'static str> {
    use errors::IntoPyResult;
    match kind {
        "planner" => Ok(Planner::parse(name).py(py)?.name()),
        "repeat" => Ok(Repeat::parse(name).py(py)?.name()),
        "base" => Ok(BaseKind::parse(name).py(py)?.name()),
        "joint" => Ok(JointKind::parse(name).py(py)?.name()),
        "ranking" => Ok(Ranking::parse(name, 0.0).py(py)?.name()),
        "validation" => Ok(ValidationMode::parse(name).py(py)?.name()),
        "diversity" => Ok(Diversity::parse(name).py(py)?.name()),
        _ => Err(errors::field_error(py, ErrorKind::Config, "kind", kind, "valid: planner, repeat, base, joint, ranking, validation, diversity")),
    }
}

/// The core's names and defaults, exported so that Python never copies them.
fn add_names_and_defaults(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("PLANNERS", PyTuple::new(py, Planner::ALL.map(|p| p.name()))?)?;
    m.add("REPEATS", PyTuple::new(py, Repeat::ALL.map(|r| r.name()))?)?;
    let repeat_aliases = PyDict::new(py);
    for (a, r) in Repeat::ALIASES {
        repeat_aliases.set_item(a, r.name())?;
    }
    m.add("REPEAT_ALIASES", repeat_aliases)?;
    let bases = PyDict::new(py);
    for b in BaseKind::ALL {
        bases.set_item(b.name(), b.dof())?;
    }
    m.add("BASES", bases)?;
    let base_aliases = PyDict::new(py);
    for (a, b) in BaseKind::ALIASES {
        base_aliases.set_item(a, b.name())?;
    }
    m.add("BASE_ALIASES", base_aliases)?;
    m.add("JOINT_TYPES", PyTuple::new(py, JointKind::ALL.map(|j| j.name()))?)?;
    m.add("RANKINGS", PyTuple::new(py, Ranking::NAMES)?)?;
    m.add("VALIDATIONS", PyTuple::new(py, ValidationMode::ALL.map(|v| v.name()))?)?;
    m.add("DIVERSITIES", PyTuple::new(py, Diversity::ALL.map(|d| d.name()))?)?;
    let d = settings::api_defaults();
    let plan = PyDict::new(py);
    plan.set_item("planner", Planner::ALL[0].name())?;
    plan.set_item("speed", d.speed)?;
    plan.set_item("fallback", d.fallback)?;
    plan.set_item("labels_per_node", d.labels_per_node)?;
    plan.set_item("max_expansions", d.max_expansions)?;
    plan.set_item("early_stop", d.early_stop)?;
    plan.set_item("deflect_labels", d.deflect_labels)?;
    plan.set_item("deflect_budget", d.deflect_budget)?;
    plan.set_item("wait", d.wait)?;
    plan.set_item("improve_effort", d.improve_effort)?;
    plan.set_item("smooth", d.smooth)?;
    m.add("PLAN_DEFAULTS", plan)?;
    let diverse = PyDict::new(py);
    diverse.set_item("k", DEFAULT_K)?;
    diverse.set_item("ranking", Ranking::NAMES[0])?;
    diverse.set_item("tolerance", Ranking::DEFAULT_TOLERANCE)?;
    diverse.set_item("searches_per_path", SEARCHES_PER_PATH)?;
    diverse.set_item("budget", morseplan_core::topology::diverse::DEFAULT_BUDGET)?;
    diverse.set_item("min_classes", morseplan_core::topology::diverse::DEFAULT_MIN_CLASSES)?;
    m.add("DIVERSE_DEFAULTS", diverse)?;
    let obstacles = PyDict::new(py);
    obstacles.set_item("speed", RandomObstacles::DEFAULT_SPEED)?;
    obstacles.set_item("steps", RandomObstacles::DEFAULT_STEPS)?;
    obstacles.set_item("prm_samples", RandomObstacles::DEFAULT_PRM_SAMPLES)?;
    m.add("OBSTACLE_DEFAULTS", obstacles)?;
    let l = Limits::default();
    let limits = PyDict::new(py);
    limits.set_item("max_memory_bytes", l.max_memory_bytes)?;
    limits.set_item("max_steps_per_edge", l.max_steps_per_edge)?;
    m.add("LIMIT_DEFAULTS", limits)?;
    let ed = ExecParams::default();
    let exec = PyDict::new(py);
    exec.set_item("strategy", ed.replanning.name())?;
    exec.set_item("predictor", ed.predictor.name())?;
    exec.set_item("control_period", ed.control_period)?;
    exec.set_item("recovery_expansions", ed.recovery_expansions)?;
    exec.set_item("recovery_checks", ed.recovery_checks)?;
    m.add("EXECUTION_DEFAULTS", exec)?;
    let online = PyDict::new(py);
    online.set_item("margin", morseplan_core::execution::online::DEFAULT_MARGIN)?;
    online.set_item("recovery_expansions", ed.recovery_expansions)?;
    online.set_item("recovery_checks", ed.recovery_checks)?;
    online.set_item("constant_velocity_horizon", Predictor::ConstantVelocity.default_horizon())?;
    online.set_item("strategies", PyTuple::new(py, morseplan_core::execution::online::Online::PLANNERS.map(|p| p.name()))?)?;
    m.add("ONLINE_DEFAULTS", online)?;
    m.add("EXECUTION_STRATEGIES", PyTuple::new(py, Replanning::ALL.map(|r| r.name()))?)?;
    m.add("PREDICTORS", PyTuple::new(py, Predictor::ALL.map(|p| p.name()))?)?;
    let b = morseplan_core::roadmap::BuildParams::new(morseplan_core::roadmap::DEFAULT_SAMPLES, 0);
    let build = PyDict::new(py);
    build.set_item("samples", b.samples)?;
    build.set_item("topology", b.topology)?;
    build.set_item("validation", ValidationMode::ALL[0].name())?;
    m.add("BUILD_DEFAULTS", build)?;
    Ok(())
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // Loads of a robot in later sessions read its mesh models back (see the core's `cache`).
    morseplan_core::cache::set_global(morseplan_core::cache::Cache::from_env());
    m.add_class::<scene::SceneBuilder>()?;
    m.add_class::<scene::SceneCore>()?;
    m.add_class::<scene::RobotBuilder>()?;
    m.add_class::<scene::RobotCore>()?;
    m.add_class::<roadmap::RoadmapCore>()?;
    m.add_class::<roadmap::ProgressCore>()?;
    m.add_class::<dynamic::ObstaclesCore>()?;
    m.add_class::<dynamic::QueryCore>()?;
    m.add_class::<online::OnlineCore>()?;
    m.add_class::<online::OnlineUpdate>()?;
    m.add_function(wrap_pyfunction!(scene::convex_hull, m)?)?;
    m.add_function(wrap_pyfunction!(canonical_name, m)?)?;
    m.add_function(wrap_pyfunction!(model_cache_dir, m)?)?;
    m.add_function(wrap_pyfunction!(check_acceleration, m)?)?;
    results::add_classes(m)?;
    m.add_class::<settings::PlanSettings>()?;
    m.add_class::<settings::ExecutionSettings>()?;
    m.add_class::<settings::DiverseSettings>()?;
    add_names_and_defaults(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
