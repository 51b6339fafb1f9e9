//! Background jobs: the one way long work (calibration fits, PPSO, a
//! 150-move repeatability run, PDF export) runs off the UI thread, and the
//! context every workflow reports through (progress, cancel, warnings),
//! whether it runs in a job of the workbench or in the foreground of a
//! subcommand ([`JobContext::foreground`]).
//!
//! A job is a closure run on a named worker thread. It reports progress
//! (fraction + text) through a [`JobContext`], checks the cancel flag in its
//! loops, and returns a `Result`; the owner polls the [`Job`] once per frame.
//! Progress is latest-wins (a mutex-held value, so a fast worker never
//! blocks on a slow UI); the result travels through a channel. A `notify`
//! callback (the app passes `ctx.request_repaint`) wakes the UI whenever
//! something changed, without this module knowing about egui.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, TryRecvError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use thiserror::Error;

/// Why a job ended without a result.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum JobError {
    /// The user cancelled it.
    #[error("cancelled")]
    Cancelled,
    /// It failed.
    #[error("{0}")]
    Failed(String),
    /// The worker thread panicked (a bug) or could not be started.
    #[error("the worker stopped unexpectedly: {0}")]
    Crashed(String),
}

/// A progress report.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Progress {
    /// Done fraction in [0, 1].
    pub fraction: f32,
    /// What the job is doing now.
    pub text: String,
}

type Notify = Arc<dyn Fn() + Send + Sync>;

/// The worker's side of a job.
pub struct JobContext {
    progress: Arc<Mutex<Progress>>,
    cancel: Arc<AtomicBool>,
    notify: Notify,
    warnings: Arc<Mutex<Vec<String>>>,
}

impl JobContext {
    /// A context for a workflow run on the caller's own thread (a
    /// subcommand): progress goes nowhere, nothing cancels it, warnings are
    /// kept for [`Self::take_warnings`].
    pub fn foreground() -> Self {
        Self {
            progress: Arc::default(),
            cancel: Arc::default(),
            notify: Arc::new(|| {}),
            warnings: Arc::default(),
        }
    }

    /// Records a warning for the owner (shown in the panel, printed on
    /// stderr by a subcommand): something the user should know that does
    /// not stop the work.
    pub fn warn(&self, message: impl Into<String>) {
        if let Ok(mut w) = self.warnings.lock() {
            w.push(message.into());
        }
        (self.notify)();
    }

    /// The warnings recorded so far, emptying the list.
    pub fn take_warnings(&self) -> Vec<String> {
        self.warnings
            .lock()
            .map(|mut w| std::mem::take(&mut *w))
            .unwrap_or_default()
    }

    /// Reports progress; `fraction` is clamped to [0, 1].
    pub fn progress(&self, fraction: f32, text: impl Into<String>) {
        if let Ok(mut p) = self.progress.lock() {
            p.fraction = if fraction.is_finite() {
                fraction.clamp(0.0, 1.0)
            } else {
                0.0
            };
            p.text = text.into();
        }
        (self.notify)();
    }

    /// Whether the owner asked to cancel.
    pub fn is_cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// `Err(Cancelled)` once cancel was asked: `ctx.checkpoint()?` in loops.
    pub fn checkpoint(&self) -> Result<(), JobError> {
        if self.is_cancelled() {
            Err(JobError::Cancelled)
        } else {
            Ok(())
        }
    }
}

/// The state of a job as its owner sees it.
#[derive(Debug, Clone, PartialEq)]
pub enum JobState<T> {
    /// Still running, with the latest progress.
    Running(Progress),
    /// Finished (the result is handed out once, by the poll that sees it).
    Finished(Result<T, JobError>),
    /// The result was already taken.
    Done,
}

/// A handle that can cancel a job from elsewhere (the status bar's Cancel
/// button cancels a job a panel owns).
#[derive(Debug, Clone)]
pub struct CancelHandle(Arc<AtomicBool>);

impl CancelHandle {
    /// Asks the worker to stop at its next checkpoint.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether cancel was asked.
    pub fn is_cancelling(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// What the status bar shows of a running job.
#[derive(Debug, Clone)]
pub struct JobStatus {
    /// The job's name.
    pub name: String,
    /// Its latest progress.
    pub progress: Progress,
    /// Cancels it.
    pub cancel: CancelHandle,
}

/// The owner's side of a running job.
pub struct Job<T> {
    name: String,
    progress: Arc<Mutex<Progress>>,
    cancel: Arc<AtomicBool>,
    warnings: Arc<Mutex<Vec<String>>>,
    result: Receiver<Result<T, JobError>>,
    thread: Option<JoinHandle<()>>,
    done: bool,
}

impl<T: Send + 'static> Job<T> {
    /// Starts `work` on a new named thread. `notify` is called from the
    /// worker after each progress report and when the job ends.
    pub fn spawn<F>(name: &str, notify: impl Fn() + Send + Sync + 'static, work: F) -> Self
    where
        F: FnOnce(&JobContext) -> Result<T, JobError> + Send + 'static,
    {
        let progress = Arc::new(Mutex::new(Progress::default()));
        let cancel = Arc::new(AtomicBool::new(false));
        let (tx, rx) = mpsc::channel();
        let notify: Notify = Arc::new(notify);
        let warnings = Arc::new(Mutex::new(Vec::new()));
        let ctx = JobContext {
            progress: progress.clone(),
            cancel: cancel.clone(),
            notify: notify.clone(),
            warnings: warnings.clone(),
        };
        let spawned = std::thread::Builder::new()
            .name(format!("job: {name}"))
            .spawn(move || {
                let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| work(&ctx)));
                let result = outcome.unwrap_or_else(|panic| {
                    let text = panic
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| panic.downcast_ref::<String>().cloned())
                        .unwrap_or_else(|| "panic".into());
                    Err(JobError::Crashed(text))
                });
                // The owner may have been dropped; then nobody wants the result.
                let _ = tx.send(result);
                (ctx.notify)();
            });
        let (thread, result) = match spawned {
            Ok(handle) => (Some(handle), rx),
            Err(e) => {
                let (tx, rx) = mpsc::channel();
                let _ = tx.send(Err(JobError::Crashed(e.to_string())));
                (None, rx)
            }
        };
        Self {
            name: name.to_string(),
            progress,
            cancel,
            warnings,
            result,
            thread,
            done: false,
        }
    }

    /// The job's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Asks the worker to stop at its next checkpoint.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Whether cancel was asked.
    pub fn is_cancelling(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// The warnings the worker recorded so far, emptying the list.
    pub fn take_warnings(&self) -> Vec<String> {
        self.warnings
            .lock()
            .map(|mut w| std::mem::take(&mut *w))
            .unwrap_or_default()
    }

    /// The job's name, latest progress and a cancel handle, while it runs;
    /// `None` once its result was taken. Does not consume the result.
    pub fn status(&self) -> Option<JobStatus> {
        if self.done {
            return None;
        }
        Some(JobStatus {
            name: self.name.clone(),
            progress: self.progress.lock().map(|p| p.clone()).unwrap_or_default(),
            cancel: CancelHandle(self.cancel.clone()),
        })
    }

    /// Non-blocking: the job's current state.
    pub fn poll(&mut self) -> JobState<T> {
        if self.done {
            return JobState::Done;
        }
        match self.result.try_recv() {
            Ok(result) => {
                self.done = true;
                if let Some(t) = self.thread.take() {
                    let _ = t.join();
                }
                JobState::Finished(result)
            }
            Err(TryRecvError::Empty) => {
                JobState::Running(self.progress.lock().map(|p| p.clone()).unwrap_or_default())
            }
            Err(TryRecvError::Disconnected) => {
                self.done = true;
                JobState::Finished(Err(JobError::Crashed("no result".into())))
            }
        }
    }

    /// Blocks until the job ends (tests and the CLI; never the UI thread).
    pub fn wait(mut self) -> Result<T, JobError> {
        if self.done {
            return Err(JobError::Crashed("result already taken".into()));
        }
        let result = self
            .result
            .recv()
            .unwrap_or_else(|_| Err(JobError::Crashed("no result".into())));
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        result
    }
}

/// Polls the job in `slot` (if any): its result once it has finished,
/// clearing the slot; `None` while it runs or when there is none.
pub fn take_finished<T: Send + 'static>(slot: &mut Option<Job<T>>) -> Option<Result<T, JobError>> {
    take_finished_tracking(slot, &mut Progress::default())
}

/// [`take_finished`] that also copies the running job's latest progress
/// into `progress` (for a panel's own progress bar).
pub fn take_finished_tracking<T: Send + 'static>(
    slot: &mut Option<Job<T>>,
    progress: &mut Progress,
) -> Option<Result<T, JobError>> {
    match slot.as_mut()?.poll() {
        JobState::Running(p) => {
            *progress = p;
            None
        }
        JobState::Finished(result) => {
            *slot = None;
            Some(result)
        }
        JobState::Done => {
            *slot = None;
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;
    use std::time::Duration;

    #[test]
    fn warnings_reach_the_owner_once() {
        let job = Job::spawn(
            "warn",
            || {},
            |ctx| {
                ctx.warn("station 3 skipped");
                ctx.warn("station 9 skipped");
                Ok(())
            },
        );
        let mut job = job;
        while matches!(job.poll(), JobState::Running(_)) {
            std::thread::sleep(Duration::from_millis(1));
        }
        assert_eq!(
            job.take_warnings(),
            vec![
                "station 3 skipped".to_string(),
                "station 9 skipped".to_string()
            ]
        );
        assert!(job.take_warnings().is_empty());
        let ctx = JobContext::foreground();
        assert!(!ctx.is_cancelled());
        ctx.progress(0.5, "half");
        ctx.warn("w");
        assert_eq!(ctx.take_warnings(), vec!["w".to_string()]);
    }

    #[test]
    fn result_and_progress_come_back() {
        let wakes = Arc::new(AtomicUsize::new(0));
        let w = wakes.clone();
        let job = Job::spawn(
            "sum",
            move || {
                w.fetch_add(1, Ordering::Relaxed);
            },
            |ctx| {
                let mut s = 0u64;
                for i in 0..=100u64 {
                    s += i;
                    ctx.progress(i as f32 / 100.0, format!("step {i}"));
                }
                Ok(s)
            },
        );
        assert_eq!(job.wait(), Ok(5050));
        // 101 progress reports and the end.
        assert_eq!(wakes.load(Ordering::Relaxed), 102);
    }

    #[test]
    fn poll_reports_running_then_finished_once() {
        let (go_tx, go_rx) = mpsc::channel::<()>();
        let mut job = Job::spawn(
            "gate",
            || {},
            move |ctx| {
                ctx.progress(0.5, "half");
                go_rx.recv().map_err(|e| JobError::Failed(e.to_string()))?;
                Ok(7)
            },
        );
        let deadline = std::time::Instant::now() + Duration::from_secs(10);
        loop {
            match job.poll() {
                JobState::Running(p) if p.fraction == 0.5 => break,
                JobState::Running(_) if std::time::Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(1))
                }
                other => panic!("expected running at 0.5, got {other:?}"),
            }
        }
        go_tx.send(()).unwrap();
        loop {
            match job.poll() {
                JobState::Running(_) => std::thread::sleep(Duration::from_millis(1)),
                JobState::Finished(r) => {
                    assert_eq!(r, Ok(7));
                    break;
                }
                JobState::Done => panic!("result lost"),
            }
        }
        assert_eq!(job.poll(), JobState::Done);
    }

    #[test]
    fn cancel_stops_the_loop() {
        let job = Job::spawn(
            "forever",
            || {},
            |ctx| {
                loop {
                    ctx.checkpoint()?;
                    std::thread::sleep(Duration::from_millis(1));
                }
                #[allow(unreachable_code)]
                Ok(())
            },
        );
        job.cancel();
        assert!(job.is_cancelling());
        assert_eq!(job.wait(), Err(JobError::Cancelled));
    }

    #[test]
    fn status_reports_progress_and_its_handle_cancels() {
        let (tx, rx) = mpsc::channel::<()>();
        let mut job = Job::spawn(
            "status",
            || {},
            move |ctx| {
                ctx.progress(0.25, "a quarter");
                let _ = tx.send(());
                loop {
                    ctx.checkpoint()?;
                    std::thread::sleep(Duration::from_millis(1));
                }
                #[allow(unreachable_code)]
                Ok(())
            },
        );
        rx.recv_timeout(Duration::from_secs(10)).unwrap();
        let status = job.status().expect("running");
        assert_eq!(status.name, "status");
        assert_eq!(status.progress.fraction, 0.25);
        assert_eq!(status.progress.text, "a quarter");
        status.cancel.cancel();
        assert!(job.is_cancelling() && status.cancel.is_cancelling());
        let deadline = std::time::Instant::now() + Duration::from_secs(10);
        let result = loop {
            match job.poll() {
                JobState::Running(_) if std::time::Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(1))
                }
                JobState::Finished(r) => break r,
                other => panic!("expected the cancelled result, got {other:?}"),
            }
        };
        assert_eq!(result, Err(JobError::Cancelled));
        assert!(job.status().is_none(), "no status once the result is taken");
    }

    #[test]
    fn a_panicking_worker_is_reported_not_propagated() {
        let job: Job<()> = Job::spawn("bug", || {}, |_| panic!("boom"));
        assert_eq!(job.wait(), Err(JobError::Crashed("boom".into())));
    }

    #[test]
    fn take_finished_hands_out_the_result_once_and_clears_the_slot() {
        let mut slot = Some(Job::spawn("seven", || {}, |_| Ok(7)));
        let deadline = std::time::Instant::now() + Duration::from_secs(10);
        let result = loop {
            if let Some(r) = take_finished(&mut slot) {
                break r;
            }
            assert!(std::time::Instant::now() < deadline, "job never finished");
            std::thread::sleep(Duration::from_millis(1));
        };
        assert_eq!(result, Ok(7));
        assert!(slot.is_none());
        assert!(take_finished::<i32>(&mut None).is_none());
    }

    #[test]
    fn bad_fractions_are_clamped() {
        let job = Job::spawn(
            "clamp",
            || {},
            |ctx| {
                ctx.progress(f32::NAN, "nan");
                let a = ctx.progress.lock().unwrap().fraction;
                ctx.progress(3.0, "big");
                let b = ctx.progress.lock().unwrap().fraction;
                Ok((a, b))
            },
        );
        assert_eq!(job.wait(), Ok((0.0, 1.0)));
    }
}
