//! Progress and cancellation shared between a long computation and whoever watches it (the
//! CLI's progress bar, the workbench's background tasks). Plain atomics: the core stays free
//! of any UI or async runtime.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// A progress counter with a cancel flag; clones share the same state.
#[derive(Debug, Clone, Default)]
pub struct Progress {
    /// Units of work finished so far.
    pub done: Arc<AtomicUsize>,
    /// Units of work in total (0 until the computation starts).
    pub total: Arc<AtomicUsize>,
    cancel: Arc<AtomicBool>,
    /// What the computation is doing now (a short phrase, for a UI that shows steps).
    stage: Arc<std::sync::Mutex<&'static str>>,
}

impl Progress {
    /// A fresh counter.
    pub fn new() -> Self {
        Self::default()
    }

    /// Called by the computation when it knows its size.
    pub fn start(&self, total: usize) {
        self.done.store(0, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
    }

    /// Fraction done in [0, 1].
    pub fn fraction(&self) -> f64 {
        let t = self.total.load(Ordering::Relaxed);
        if t == 0 {
            0.0
        } else {
            self.done.load(Ordering::Relaxed) as f64 / t as f64
        }
    }

    /// Names the step the computation is in (e.g. "meshing the surface").
    pub fn set_stage(&self, stage: &'static str) {
        if let Ok(mut g) = self.stage.lock() {
            *g = stage;
        }
    }

    /// The step named last by [`set_stage`](Self::set_stage) ("" before any).
    pub fn stage(&self) -> &'static str {
        self.stage.lock().map(|g| *g).unwrap_or("")
    }

    /// Asks the computation to stop at its next check.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Whether cancellation was requested.
    pub fn is_cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}
