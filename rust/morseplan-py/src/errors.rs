//! Mapping of core errors and panics to the Python exception classes of `morseplan.errors`.

use morseplan_core::progress::Cancel;
use morseplan_core::{CoreError, ErrorKind};
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError};
use pyo3::prelude::*;
use std::any::Any;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Condvar, Mutex};
use std::time::Duration;

fn class_name(kind: ErrorKind) -> &'static str {
    match kind {
        ErrorKind::Scene => "SceneError",
        ErrorKind::Robot => "RobotError",
        ErrorKind::Query => "QueryError",
        ErrorKind::Config => "ConfigError",
        ErrorKind::Obstacle => "ObstacleError",
        ErrorKind::Interrupted => "KeyboardInterrupt",
        ErrorKind::RoadmapFile => "RoadmapFileError",
    }
}

fn python_error(py: Python<'_>, class: &str, message: String, field: Option<String>, value: Option<String>) -> PyErr {
    let made = py.import("morseplan.errors").and_then(|m| m.getattr(class)).and_then(|cls| cls.call1((message.clone(), field, value)));
    match made {
        Ok(obj) => PyErr::from_value(obj),
        Err(_) => PyRuntimeError::new_err(message),
    }
}

pub fn to_py(py: Python<'_>, e: CoreError) -> PyErr {
    if e.kind == ErrorKind::Interrupted {
        return PyKeyboardInterrupt::new_err(e.reason);
    }
    python_error(py, class_name(e.kind), e.to_string(), Some(e.field), Some(e.value))
}

/// An error about one field, raised from the bindings' own input checks.
/// ObstacleError on `field` unless what it holds was made in the static scene of fingerprint
/// `ours` (`SceneCore::obstacle_fingerprint`).
pub fn same_scene(py: Python<'_>, field: &str, ours: u64, theirs: u64) -> PyResult<()> {
    if ours == theirs {
        return Ok(());
    }
    let why = "made for a different static scene than this roadmap's: draw the moving obstacles on this roadmap (MovingObstacles.random(roadmap, ...)) or on its scene";
    Err(field_error(py, ErrorKind::Obstacle, field, "drawn for another scene", why))
}

pub fn field_error(py: Python<'_>, kind: ErrorKind, field: &str, value: impl ToString, reason: &str) -> PyErr {
    to_py(py, CoreError::new(kind, field, value, reason))
}

/// Run `f`, turning a Rust panic into `morseplan.errors.InternalError` instead of letting it
/// reach Python as a PanicException.
pub fn guard<T>(py: Python<'_>, f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => Err(panic_error(py, payload)),
    }
}

fn panic_error(py: Python<'_>, payload: Box<dyn Any + Send>) -> PyErr {
    let msg =
        payload.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| payload.downcast_ref::<String>().cloned()).unwrap_or_else(|| "unknown panic".into());
    python_error(py, "InternalError", format!("internal error in morseplan's core: {msg} (please report it)"), None, None)
}

/// How often the calling thread looks for Ctrl-C while a long call runs.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// Set when the worker ends, normally or by a panic (dropped while unwinding).
#[derive(Default)]
struct Done {
    flag: Mutex<bool>,
    cv: Condvar,
}

impl Done {
    fn set(&self) {
        *self.flag.lock().unwrap_or_else(|e| e.into_inner()) = true;
        self.cv.notify_all();
    }
    /// Wait up to `d`; true when the worker has ended.
    fn wait(&self, d: Duration) -> bool {
        let g = self.flag.lock().unwrap_or_else(|e| e.into_inner());
        let (g, _) = self.cv.wait_timeout_while(g, d, |done| !*done).unwrap_or_else(|e| e.into_inner());
        *g
    }
}

struct SetOnDrop<'a>(&'a Done);

impl Drop for SetOnDrop<'_> {
    fn drop(&mut self) {
        self.0.set();
    }
}

/// Run a long core call on a worker thread, without the GIL, while the calling thread checks
/// for signals every 50 ms: on Ctrl-C it sets `cancel` (every long loop of the core polls it),
/// waits for the worker to stop and raises the KeyboardInterrupt. A panic of the worker becomes
/// InternalError. Outside the main thread `check_signals` never fires and this is a plain call.
pub fn interruptible<T: Send>(py: Python<'_>, cancel: &Cancel, f: impl FnOnce() -> T + Send) -> PyResult<T> {
    let done = Done::default();
    std::thread::scope(|scope| {
        let worker = scope.spawn(|| {
            let _signal = SetOnDrop(&done);
            f()
        });
        while !py.detach(|| done.wait(SIGNAL_POLL)) {
            if let Err(e) = py.check_signals() {
                cancel.set();
                let _ = py.detach(|| worker.join());
                return Err(e);
            }
        }
        match py.detach(|| worker.join()) {
            Ok(v) => Ok(v),
            Err(payload) => Err(panic_error(py, payload)),
        }
    })
}

pub trait IntoPyResult<T> {
    fn py(self, py: Python<'_>) -> PyResult<T>;
}

impl<T> IntoPyResult<T> for Result<T, CoreError> {
    fn py(self, py: Python<'_>) -> PyResult<T> {
        self.map_err(|e| to_py(py, e))
    }
}
