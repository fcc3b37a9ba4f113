//! Background work for the workbench: a computation runs on its own thread, reports progress
//! through [`Progress`] and can be cancelled; the app polls it each frame and never blocks.

use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use crate::task::Progress;

/// A computation running on a background thread.
pub struct BackgroundTask<T: Send + 'static> {
    /// What the UI shows next to the progress bar.
    pub label: String,
    pub progress: Progress,
    slot: Arc<Mutex<Option<T>>>,
    handle: Option<JoinHandle<()>>,
}

impl<T: Send + 'static> std::fmt::Debug for BackgroundTask<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BackgroundTask")
            .field("label", &self.label)
            .finish()
    }
}

impl<T: Send + 'static> BackgroundTask<T> {
    /// Starts `work` on a new thread; it receives the task's progress handle.
    pub fn spawn(label: impl Into<String>, work: impl FnOnce(&Progress) -> T + Send + 'static) -> Self {
        let progress = Progress::new();
        let slot = Arc::new(Mutex::new(None));
        let (p, s) = (progress.clone(), slot.clone());
        let handle = std::thread::spawn(move || {
            let out = work(&p);
            if let Ok(mut g) = s.lock() {
                *g = Some(out);
            }
        });
        Self {
            label: label.into(),
            progress,
            slot,
            handle: Some(handle),
        }
    }

    /// The result, once the work has finished (taken: later calls return `None`).
    pub fn poll(&mut self) -> Option<T> {
        let out = self.slot.lock().ok()?.take();
        if out.is_some()
            && let Some(h) = self.handle.take()
        {
            let _ = h.join();
        }
        out
    }

    /// Asks the work to stop at its next check.
    pub fn cancel(&self) {
        self.progress.cancel();
    }
}
