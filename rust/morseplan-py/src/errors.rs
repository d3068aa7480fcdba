//! Mapping of core errors and panics to the Python exception classes of `morseplan.errors`.

use morseplan_core::{CoreError, ErrorKind};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};

fn class_name(kind: ErrorKind) -> &'static str {
    match kind {
        ErrorKind::Scene => "SceneError",
        ErrorKind::Robot => "RobotError",
        ErrorKind::Query => "QueryError",
        ErrorKind::Config => "ConfigError",
        ErrorKind::Obstacle => "ObstacleError",
        ErrorKind::RoadmapFile => "RoadmapFileError",
    }
}

fn python_error(py: Python<'_>, class: &str, message: String, field: Option<String>, value: Option<String>) -> PyErr {
    let made = py
        .import("morseplan.errors")
        .and_then(|m| m.getattr(class))
        .and_then(|cls| cls.call1((message.clone(), field, value)));
    match made {
        Ok(obj) => PyErr::from_value(obj),
        Err(_) => PyRuntimeError::new_err(message),
    }
}

pub fn to_py(py: Python<'_>, e: CoreError) -> PyErr {
    python_error(py, class_name(e.kind), e.to_string(), Some(e.field), Some(e.value))
}

/// An error about one field, raised from the bindings' own input checks.
pub fn field_error(py: Python<'_>, kind: ErrorKind, field: &str, value: impl ToString, reason: &str) -> PyErr {
    to_py(py, CoreError::new(kind, field, value, reason))
}

/// Run `f`, turning a Rust panic into `morseplan.errors.InternalError` instead of letting it
/// reach Python as a PanicException.
pub fn guard<T>(py: Python<'_>, f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(python_error(py, "InternalError", format!("internal error in morseplan's core: {msg} (please report it)"), None, None))
        }
    }
}

pub trait IntoPyResult<T> {
    fn py(self, py: Python<'_>) -> PyResult<T>;
}

impl<T> IntoPyResult<T> for Result<T, CoreError> {
    fn py(self, py: Python<'_>) -> PyResult<T> {
        self.map_err(|e| to_py(py, e))
    }
}
