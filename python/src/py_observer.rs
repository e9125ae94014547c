//! [`PyObserver`]: the renderer's observer for a Python call — progress to the caller's
//! callback (`progress(fraction, stage)`), warnings kept for the caller, cancellation when the
//! Python thread is interrupted (Ctrl-C, `KeyboardInterrupt`) — and [`run_detached`], which runs
//! a job off the GIL on its own thread while the calling thread watches for the interrupt.
//!
//! **Cancellation unwinds from the observer.** The renderer reports progress after each unit of
//! work (a tile, a block of voxels, a light batch); once cancelled, the next report on every
//! worker unwinds ([`std::panic::resume_unwind`], which prints nothing) with the [`Cancelled`]
//! payload, so each worker stops after the unit it is in, rayon carries the unwind to the job's
//! thread, and [`run_detached`] turns it into the interrupt. Every output is staged through
//! `AtomicFile`, whose drop removes the temporary: a cancelled job leaves no file. The stages
//! without progress (loading, the hierarchy) run to their end first (a fraction of a second on
//! the example).

use std::panic::AssertUnwindSafe;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{mpsc, Mutex};
use std::time::Duration;

use pyo3::prelude::*;
use pyrolight::batch::BatchObserver;
use pyrolight::render::Observer;
use pyrolight::Error;

/// How often the calling thread looks for an interrupt while a job runs.
const INTERRUPT_POLL: Duration = Duration::from_millis(50);

pub struct PyObserver {
    callback: Option<Py<PyAny>>,
    /// Set when the caller was interrupted or the callback raised: the job stops.
    cancel: AtomicBool,
    /// The callback's exception, raised once the job has stopped.
    callback_error: Mutex<Option<PyErr>>,
    /// The last reported stage fraction in thousandths (u32::MAX: none yet), so that the
    /// callback hears each stage's progress in steps of 0.1% at most and workers do not queue
    /// on the GIL for every tile.
    last: AtomicU32,
    last_stage: Mutex<String>,
    warnings: Mutex<Vec<String>>,
}

impl PyObserver {
    pub fn new(callback: Option<Py<PyAny>>) -> Self {
        PyObserver {
            callback,
            cancel: AtomicBool::new(false),
            callback_error: Mutex::new(None),
            last: AtomicU32::new(u32::MAX),
            last_stage: Mutex::new(String::new()),
            warnings: Mutex::new(Vec::new()),
        }
    }

    /// The warnings the job gave, in order.
    pub fn take_warnings(&self) -> Vec<String> {
        std::mem::take(&mut *self.warnings.lock().unwrap_or_else(|e| e.into_inner()))
    }
}

/// The unwind payload of a cancelled job.
struct Cancelled;

impl Observer for PyObserver {
    fn progress(&self, stage: &str, done: usize, total: usize) {
        if self.cancel.load(Ordering::Relaxed) {
            std::panic::resume_unwind(Box::new(Cancelled));
        }
        let Some(callback) = &self.callback else { return };
        let fraction = if total == 0 { 1.0 } else { done as f64 / total as f64 };
        let milli = (fraction * 1000.0) as u32;
        {
            // Another worker reporting now: this step is dropped (the next one reports).
            let Ok(mut last_stage) = self.last_stage.try_lock() else { return };
            let same_stage = *last_stage == stage;
            if same_stage && self.last.load(Ordering::Relaxed) == milli {
                return;
            }
            if !same_stage {
                *last_stage = stage.to_string();
            }
            self.last.store(milli, Ordering::Relaxed);
        }
        Python::attach(|py| {
            if let Err(e) = callback.call1(py, (fraction, stage)) {
                *self.callback_error.lock().unwrap_or_else(|e| e.into_inner()) = Some(e);
                self.cancel.store(true, Ordering::Relaxed);
            }
        });
    }

    fn warning(&self, message: &str) {
        self.warnings.lock().unwrap_or_else(|e| e.into_inner()).push(message.to_string());
    }
}

impl BatchObserver for PyObserver {
    fn begin_frame(&self, _index: usize, _count: usize, _frame: Option<i64>) {}
    fn end_frame(&self, _outcome: &str) {}
}

/// What stopped a job run by [`run_detached`] before its end.
pub enum Stopped {
    /// The job's own error.
    Failed(Error),
    /// A Python exception: the interrupt, or what the progress callback raised.
    Python(PyErr),
}

/// A job's outcome as its thread ends it: its result, or the panic it unwound with.
pub type Outcome<T> = std::thread::Result<Result<T, Error>>;

/// Runs `job` on a thread of its own with the GIL released while the calling thread waits
/// ([`wait_for`]). A panic in the job (a bug) is an internal error.
pub fn run_detached<T: Send>(
    py: Python<'_>,
    observer: &PyObserver,
    job: impl FnOnce() -> Result<T, Error> + Send,
) -> Result<T, Stopped> {
    let (interrupt, outcome) = py.detach(|| {
        std::thread::scope(|s| {
            let (done_tx, done_rx) = mpsc::channel::<Outcome<T>>();
            s.spawn(move || {
                let _ = done_tx.send(std::panic::catch_unwind(AssertUnwindSafe(job)));
            });
            wait_for(observer, &done_rx)
        })
    });
    settle(observer, interrupt, outcome)
}

/// Waits (the GIL released) for the outcome a job sends on `done`, waking every
/// [`INTERRUPT_POLL`] to let Python handle signals; on an exception (Ctrl-C's
/// `KeyboardInterrupt`) tells `observer` to cancel and goes on waiting for the job to stop (the
/// render's stages report between units of work). Returns the exception and the outcome.
pub fn wait_for<T>(observer: &PyObserver, done: &mpsc::Receiver<Outcome<T>>) -> (Option<PyErr>, Outcome<T>) {
    let mut interrupt: Option<PyErr> = None;
    loop {
        match done.recv_timeout(INTERRUPT_POLL) {
            Ok(outcome) => return (interrupt, outcome),
            Err(mpsc::RecvTimeoutError::Timeout) => {
                if interrupt.is_none() {
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        interrupt = Some(e);
                        observer.cancel.store(true, Ordering::Relaxed);
                    }
                }
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                let lost = Error::Internal("the job's thread ended without an outcome".into());
                return (interrupt, Ok(Err(lost)));
            }
        }
    }
}

/// What the caller gets of a job that [`wait_for`] saw end: the interrupt, else the progress
/// callback's exception, else the job's own result (a panic an internal error).
pub fn settle<T>(observer: &PyObserver, interrupt: Option<PyErr>, outcome: Outcome<T>) -> Result<T, Stopped> {
    if let Some(e) = interrupt {
        return Err(Stopped::Python(e));
    }
    if let Some(e) = observer.callback_error.lock().unwrap_or_else(|e| e.into_inner()).take() {
        return Err(Stopped::Python(e));
    }
    match outcome {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(Stopped::Failed(e)),
        Err(panic) if panic.is::<Cancelled>() => {
            Err(Stopped::Failed(Error::Internal("the job was cancelled with no interrupt to report".into())))
        }
        Err(panic) => {
            let what = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "a panic".into());
            Err(Stopped::Failed(Error::Internal(what)))
        }
    }
}
