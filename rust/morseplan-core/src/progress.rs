//! Progress of a long call, readable from another thread while it runs (the Python layer polls
//! it to draw a progress bar), and cancellation: a flag every long loop of the core polls, so
//! that Ctrl-C stops a build or a search within a fraction of a second. Relaxed atomics: the
//! progress numbers are for display only, and a cancelled call only needs to see the flag soon.

use crate::error::{CoreError, Result};
use std::sync::atomic::{AtomicBool, AtomicI64, AtomicU32, AtomicU64, Ordering};
use std::sync::Arc;

#[derive(Debug, Default)]
pub struct Progress {
    stage: AtomicU32,
    done: AtomicU64,
    total: AtomicU64,
    /// Polled by every long loop of the call that reports here.
    pub cancel: Cancel,
}

pub const STAGES: [&str; 6] =
    ["starting", "sampling free space", "building the complex", "sampling obstacle surfaces", "Morse function and critical points", "regions"];

impl Progress {
    /// A progress whose call stops when `cancel` is set.
    pub fn cancellable(cancel: Cancel) -> Self {
        Progress { cancel, ..Default::default() }
    }
    pub fn start(&self, stage: usize, total: u64) {
        self.stage.store(stage as u32, Ordering::Relaxed);
        self.done.store(0, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
    }
    pub fn add(&self, n: u64) {
        self.done.fetch_add(n, Ordering::Relaxed);
    }
    pub fn set(&self, n: u64) {
        self.done.store(n, Ordering::Relaxed);
    }
    /// (stage index, done, total).
    pub fn read(&self) -> (usize, u64, u64) {
        (self.stage.load(Ordering::Relaxed) as usize, self.done.load(Ordering::Relaxed), self.total.load(Ordering::Relaxed))
    }
}

/// Has the call reporting to `p` been asked to stop? (One poll.)
#[inline]
pub fn cancelled(p: Option<&Progress>) -> bool {
    p.is_some_and(|p| p.cancel.is_set())
}

/// The typed "interrupted" error when the call reporting to `p` has been asked to stop.
pub fn check_cancelled(p: Option<&Progress>) -> Result<()> {
    p.map_or(Ok(()), |p| p.cancel.check())
}

/// Report to an optional progress.
pub fn report(p: Option<&Progress>, f: impl FnOnce(&Progress)) {
    if let Some(p) = p {
        f(p)
    }
}

#[derive(Debug)]
struct CancelState {
    flag: AtomicBool,
    /// Polls left before the flag sets itself (negative: never). Tests use it to cancel a call
    /// deterministically in the middle of a given loop.
    countdown: AtomicI64,
}

/// A cancellation flag shared between the caller and a running core call. The default flag
/// can never be set (calls that nobody can interrupt pay one branch per poll).
#[derive(Clone, Debug, Default)]
pub struct Cancel(Option<Arc<CancelState>>);

impl Cancel {
    pub fn new() -> Self {
        Cancel(Some(Arc::new(CancelState { flag: AtomicBool::new(false), countdown: AtomicI64::new(-1) })))
    }

    /// A flag that sets itself at its `n`-th poll (for tests of the polls themselves).
    pub fn trip_after(n: i64) -> Self {
        let c = Self::new();
        if let Some(s) = &c.0 {
            s.countdown.store(n.max(0), Ordering::Relaxed);
        }
        c
    }

    /// Ask the call to stop.
    pub fn set(&self) {
        if let Some(s) = &self.0 {
            s.flag.store(true, Ordering::Relaxed);
        }
    }

    /// Has the call been asked to stop? (Each call is one poll.)
    #[inline]
    pub fn is_set(&self) -> bool {
        let Some(s) = &self.0 else { return false };
        if s.countdown.load(Ordering::Relaxed) >= 0 && s.countdown.fetch_sub(1, Ordering::Relaxed) <= 0 {
            s.flag.store(true, Ordering::Relaxed);
        }
        s.flag.load(Ordering::Relaxed)
    }

    /// The typed "interrupted" error when the call has been asked to stop.
    #[inline]
    pub fn check(&self) -> Result<()> {
        if self.is_set() {
            Err(CoreError::interrupted())
        } else {
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_flag_never_sets_and_trip_after_counts_polls() {
        let never = Cancel::default();
        never.set();
        assert!(!never.is_set());
        let c = Cancel::trip_after(3);
        assert!(!c.is_set() && !c.is_set() && !c.is_set());
        assert!(c.is_set());
        assert!(c.check().unwrap_err().is_interrupted());
        let d = Cancel::new();
        let e = d.clone();
        assert!(d.check().is_ok());
        e.set();
        assert!(d.is_set(), "clones share the flag");
    }
}
