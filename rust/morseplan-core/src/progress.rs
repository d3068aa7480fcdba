//! Progress of a long build, readable from another thread while the build runs (the Python
//! layer polls it to draw a progress bar). Relaxed atomics: the numbers are for display only.

use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

#[derive(Debug, Default)]
pub struct Progress {
    stage: AtomicU32,
    done: AtomicU64,
    total: AtomicU64,
}

pub const STAGES: [&str; 6] = ["starting", "sampling free space", "building the complex", "sampling obstacle surfaces", "Morse function and critical points", "regions"];

impl Progress {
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

/// Report to an optional progress.
pub fn report(p: Option<&Progress>, f: impl FnOnce(&Progress)) {
    if let Some(p) = p {
        f(p)
    }
}
