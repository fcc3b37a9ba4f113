//! Background work for the workbench: a computation runs on its own thread, reports progress
//! through [`Progress`] and can be cancelled; the app polls it each frame and never blocks.
//!
//! [`BackgroundTask`] is one computation; [`LatestJob`] is what every long task of a mode uses:
//! a new request cancels the running one and starts when it has stopped (the latest request
//! wins), and a computation that panics is reported as [`TaskPanicked`] instead of leaving the
//! mode "computing" forever.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use crate::task::Progress;

/// A background computation panicked: its message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("the background work panicked: {0}")]
pub struct TaskPanicked(pub String);

impl TaskPanicked {
    fn from_payload(payload: &(dyn std::any::Any + Send)) -> Self {
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "(no message)".to_string());
        Self(message)
    }
}

/// A computation running on a background thread.
pub struct BackgroundTask<T: Send + 'static> {
    /// What the UI shows next to the progress bar.
    pub label: String,
    pub progress: Progress,
    slot: Arc<Mutex<Option<Result<T, TaskPanicked>>>>,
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
    /// Starts `work` on a new thread; it receives the task's progress handle. A panic in
    /// `work` ends the task with [`TaskPanicked`].
    pub fn spawn(label: impl Into<String>, work: impl FnOnce(&Progress) -> T + Send + 'static) -> Self {
        let progress = Progress::new();
        let slot = Arc::new(Mutex::new(None));
        let (p, s) = (progress.clone(), slot.clone());
        let handle = std::thread::spawn(move || {
            let out = catch_unwind(AssertUnwindSafe(|| work(&p)))
                .map_err(|payload| TaskPanicked::from_payload(payload.as_ref()));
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
    pub fn poll(&mut self) -> Option<Result<T, TaskPanicked>> {
        let out = match self.slot.lock() {
            Ok(mut g) => g.take(),
            // Only a panic while holding the lock poisons it, and the work never holds it.
            Err(poisoned) => poisoned.into_inner().take(),
        };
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

    /// The label and the fraction done.
    pub fn status(&self) -> (String, f64) {
        (self.label.clone(), self.progress.fraction())
    }
}

/// Why a job's run ended without its result: the work's own error, or a panic.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JobError<E> {
    /// The work returned an error.
    #[error(transparent)]
    Failed(E),
    /// The work panicked.
    #[error(transparent)]
    Panicked(TaskPanicked),
}

/// A run's outcome with the panic folded into the error.
pub fn flatten<T, E>(r: Result<Result<T, E>, TaskPanicked>) -> Result<T, JobError<E>> {
    match r {
        Ok(Ok(t)) => Ok(t),
        Ok(Err(e)) => Err(JobError::Failed(e)),
        Err(p) => Err(JobError::Panicked(p)),
    }
}

type Label<I> = Box<dyn Fn(&I) -> String + Send + Sync>;
type Work<I, T> = Arc<dyn Fn(I, &Progress) -> T + Send + Sync>;

/// A mode's long task, run for the latest inputs: [`Self::request`] starts the work at once,
/// or — while a run is going — cancels that run (its result would be stale) and starts the new
/// one when it has stopped. Dropping the job cancels its run.
pub struct LatestJob<I: Clone + Send + 'static, T: Send + 'static> {
    label: Label<I>,
    work: Work<I, T>,
    /// Inputs of the last run started (running, finished or cancelled).
    requested: Option<I>,
    /// Inputs to run once the running (cancelled) run has stopped.
    pending: Option<I>,
    task: Option<BackgroundTask<T>>,
}

impl<I: Clone + Send + 'static, T: Send + 'static> std::fmt::Debug for LatestJob<I, T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LatestJob")
            .field("running", &self.task.is_some())
            .field("queued", &self.pending.is_some())
            .finish()
    }
}

impl<I: Clone + Send + 'static, T: Send + 'static> Drop for LatestJob<I, T> {
    fn drop(&mut self) {
        if let Some(t) = &self.task {
            t.cancel();
        }
    }
}

impl<I: Clone + Send + 'static, T: Send + 'static> LatestJob<I, T> {
    /// A job that runs `work` for its inputs, shown as `label` of the inputs; nothing runs yet.
    pub fn new(
        label: impl Fn(&I) -> String + Send + Sync + 'static,
        work: impl Fn(I, &Progress) -> T + Send + Sync + 'static,
    ) -> Self {
        Self {
            label: Box::new(label),
            work: Arc::new(work),
            requested: None,
            pending: None,
            task: None,
        }
    }

    /// Runs the work for `inputs`: now, or after the running run (cancelled) has stopped.
    pub fn request(&mut self, inputs: I) {
        if let Some(t) = &self.task {
            t.cancel();
            self.pending = Some(inputs);
            return;
        }
        self.pending = None;
        self.requested = Some(inputs.clone());
        let work = self.work.clone();
        self.task = Some(BackgroundTask::spawn((self.label)(&inputs), move |p| {
            work(inputs, p)
        }));
    }

    /// The outcome of the latest request once it has finished (`None` while running, and when
    /// the run that finished was superseded: the newer request then starts).
    pub fn poll(&mut self) -> Option<Result<T, TaskPanicked>> {
        let r = self.task.as_mut().and_then(|t| t.poll())?;
        self.task = None;
        if let Some(next) = self.pending.take() {
            self.request(next);
            return None;
        }
        Some(r)
    }

    /// Stops the running run and forgets a queued one.
    pub fn cancel(&mut self) {
        if let Some(t) = &self.task {
            t.cancel();
        }
        self.pending = None;
    }

    /// Stops the running run and forgets it and a queued one: its result, should it still
    /// come, is dropped.
    pub fn abandon(&mut self) {
        self.cancel();
        self.task = None;
    }

    /// True while a run is going or queued.
    pub fn is_running(&self) -> bool {
        self.task.is_some() || self.pending.is_some()
    }

    /// The inputs of the last run started.
    pub fn requested(&self) -> Option<&I> {
        self.requested.as_ref()
    }

    /// The inputs the job runs or will run next (the latest request).
    pub fn latest(&self) -> Option<&I> {
        self.pending.as_ref().or(self.requested.as_ref())
    }

    /// The running run's label and the fraction done.
    pub fn status(&self) -> Option<(String, f64)> {
        self.task.as_ref().map(|t| t.status())
    }

    /// The running run's progress handle.
    pub fn progress(&self) -> Option<&Progress> {
        self.task.as_ref().map(|t| &t.progress)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    fn wait<I: Clone + Send + 'static, T: Send + 'static>(
        job: &mut LatestJob<I, T>,
    ) -> Result<T, TaskPanicked> {
        let start = Instant::now();
        loop {
            if let Some(r) = job.poll() {
                return r;
            }
            assert!(
                start.elapsed() < Duration::from_secs(20),
                "the job never finished"
            );
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    #[test]
    fn a_panicking_job_is_reported_and_the_job_stays_usable() {
        let mut job = LatestJob::new(
            |n: &i64| format!("job {n}"),
            |n: i64, _p: &Progress| {
                if n < 0 {
                    panic!("negative input {n}");
                }
                2 * n
            },
        );
        job.request(-3);
        assert!(job.is_running());
        let e = wait(&mut job).unwrap_err();
        assert!(e.to_string().contains("negative input -3"), "{e}");
        assert!(!job.is_running());
        job.request(21);
        assert_eq!(wait(&mut job), Ok(42));
    }

    #[test]
    fn the_latest_request_wins() {
        let mut job = LatestJob::new(
            |n: &u64| format!("job {n}"),
            |n: u64, p: &Progress| {
                // The first run waits until it is cancelled.
                while n == 1 && !p.is_cancelled() {
                    std::thread::sleep(Duration::from_millis(1));
                }
                n
            },
        );
        job.request(1);
        job.request(2);
        job.request(3);
        assert_eq!(job.latest(), Some(&3));
        assert_eq!(wait(&mut job), Ok(3));
        assert_eq!(job.requested(), Some(&3));
    }
}
