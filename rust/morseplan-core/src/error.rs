//! Typed errors of the core. Every error names the offending field and its value, so that the
//! Python layer can surface a message a user can act on without reading a backtrace.

use thiserror::Error;

/// Which part of the input an error is about; the bindings map each kind to a Python class.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    Scene,
    Robot,
    Query,
    Config,
    Obstacle,
    /// The call was cancelled (Ctrl-C) before it finished: no partial result is returned.
    Interrupted,
    /// A saved roadmap file that cannot be read: missing, truncated, corrupted, not a roadmap,
    /// or of an unsupported format version.
    RoadmapFile,
}

#[derive(Clone, Debug, Error)]
#[error("{field} = {value}: {reason}")]
pub struct CoreError {
    pub kind: ErrorKind,
    pub field: String,
    pub value: String,
    pub reason: String,
}

impl CoreError {
    pub fn new(kind: ErrorKind, field: impl Into<String>, value: impl ToString, reason: impl Into<String>) -> Self {
        CoreError { kind, field: field.into(), value: value.to_string(), reason: reason.into() }
    }
    pub fn scene(field: impl Into<String>, value: impl ToString, reason: impl Into<String>) -> Self {
        Self::new(ErrorKind::Scene, field, value, reason)
    }
    pub fn robot(field: impl Into<String>, value: impl ToString, reason: impl Into<String>) -> Self {
        Self::new(ErrorKind::Robot, field, value, reason)
    }
    pub fn query(field: impl Into<String>, value: impl ToString, reason: impl Into<String>) -> Self {
        Self::new(ErrorKind::Query, field, value, reason)
    }
    pub fn config(field: impl Into<String>, value: impl ToString, reason: impl Into<String>) -> Self {
        Self::new(ErrorKind::Config, field, value, reason)
    }
    pub fn obstacle(field: impl Into<String>, value: impl ToString, reason: impl Into<String>) -> Self {
        Self::new(ErrorKind::Obstacle, field, value, reason)
    }
    pub fn interrupted() -> Self {
        Self::new(ErrorKind::Interrupted, "interrupt", "cancelled", "the call was interrupted before it finished")
    }
    pub fn is_interrupted(&self) -> bool {
        self.kind == ErrorKind::Interrupted
    }
    pub fn roadmap_file(path: impl ToString, reason: impl Into<String>) -> Self {
        Self::new(ErrorKind::RoadmapFile, "roadmap file", path, reason)
    }
}

pub type Result<T, E = CoreError> = std::result::Result<T, E>;

/// Format a configuration for an error message without flooding it.
pub fn fmt_config(q: &[f64]) -> String {
    let parts: Vec<String> = q.iter().take(16).map(|x| format!("{x:.6}")).collect();
    let more = if q.len() > 16 { ", ..." } else { "" };
    format!("[{}{}]", parts.join(", "), more)
}

/// Check that a positive parameter is finite and > 0.
pub fn require_positive(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(CoreError::config(field, short_number(value), "must be a finite number > 0"))
    }
}

/// A number as a user reads it: plain when moderate, in exponent form when huge or tiny.
pub(crate) fn short_number(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e6).contains(&x.abs()) {
        format!("{x:.3e}")
    } else {
        format!("{x}")
    }
}
