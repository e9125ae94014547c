//! [`PyObserver`]: the renderer's observer for a Python call — progress for the caller's
//! callback (`progress(fraction, stage)`, called on the calling thread while it waits, at most
//! every [`INTERRUPT_POLL`], with the latest progress the workers recorded), warnings kept for
//! the caller, and cancellation when the Python thread is interrupted (Ctrl-C,
//! `KeyboardInterrupt`) or the callback raises — and [`run_detached`] / [`wait_for`] /
//! [`settle`], which run a job off the GIL on a thread of its own while the calling thread
//! waits, hands the callback its progress and watches for the interrupt.
//!
//! **Cancellation unwinds from the observer.** The renderer reports progress after each unit of
//! work (a tile, a block of voxels, a light batch); once cancelled, the next report on every
//! worker unwinds ([`std::panic::resume_unwind`], which prints nothing) with the [`Cancelled`]
//! payload, so each worker stops after the unit it is in, rayon carries the unwind to the job's
//! thread, and [`settle`] turns it into the interrupt. Every output is staged through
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
    /// The latest progress the workers reported and the callback has not heard: the stage's
    /// fraction in millionths and its label (the stage, after the batch's frame).
    pending_fraction: AtomicU32,
    pending_stage: Mutex<String>,
    heard: AtomicBool,
    /// "frame 16 (2/10)" while a batch runs a frame.
    frame: Mutex<String>,
    warnings: Mutex<Vec<String>>,
}

impl PyObserver {
    pub fn new(callback: Option<Py<PyAny>>) -> Self {
        PyObserver {
            callback,
            cancel: AtomicBool::new(false),
            callback_error: Mutex::new(None),
            pending_fraction: AtomicU32::new(0),
            pending_stage: Mutex::new(String::new()),
            heard: AtomicBool::new(true),
            frame: Mutex::new(String::new()),
            warnings: Mutex::new(Vec::new()),
        }
    }

    /// The warnings the job gave, in order.
    pub fn take_warnings(&self) -> Vec<String> {
        std::mem::take(&mut *self.warnings.lock().unwrap_or_else(|e| e.into_inner()))
    }

    /// Hands the callback the latest progress, if it has not heard it: on the calling thread
    /// (GUI hosts allow their calls there only), by [`wait_for`]. An exception it raises
    /// cancels the job.
    fn deliver(&self, py: Python<'_>) {
        let Some(callback) = &self.callback else { return };
        if self.heard.swap(true, Ordering::Relaxed) {
            return;
        }
        let fraction = self.pending_fraction.load(Ordering::Relaxed) as f64 / 1e6;
        let stage = self.pending_stage.lock().unwrap_or_else(|e| e.into_inner()).clone();
        if let Err(e) = callback.call1(py, (fraction, stage)) {
            *self.callback_error.lock().unwrap_or_else(|e| e.into_inner()) = Some(e);
            self.cancel.store(true, Ordering::Relaxed);
        }
    }
}

/// The unwind payload of a cancelled job.
struct Cancelled;

impl Observer for PyObserver {
    /// Records the progress for [`PyObserver::deliver`] (no GIL, no allocation but when the
    /// stage changes); unwinds once the job is cancelled.
    fn progress(&self, stage: &str, done: usize, total: usize) {
        if self.cancel.load(Ordering::Relaxed) {
            std::panic::resume_unwind(Box::new(Cancelled));
        }
        if self.callback.is_none() {
            return;
        }
        let fraction = if total == 0 { 1.0 } else { done as f64 / total as f64 };
        // Another worker recording now: this step is dropped (the next one records).
        let Ok(mut pending) = self.pending_stage.try_lock() else { return };
        if !pending.ends_with(stage) {
            let frame = self.frame.lock().unwrap_or_else(|e| e.into_inner());
            *pending = if frame.is_empty() { stage.to_string() } else { format!("{frame}: {stage}") };
        }
        self.pending_fraction.store((fraction.clamp(0.0, 1.0) * 1e6) as u32, Ordering::Relaxed);
        self.heard.store(false, Ordering::Relaxed);
    }

    fn warning(&self, message: &str) {
        self.warnings.lock().unwrap_or_else(|e| e.into_inner()).push(message.to_string());
    }
}

impl BatchObserver for PyObserver {
    fn begin_frame(&self, index: usize, count: usize, frame: Option<i64>) {
        let name = frame.map_or_else(String::new, |f| format!("frame {f} "));
        *self.frame.lock().unwrap_or_else(|e| e.into_inner()) = format!("{name}({}/{count})", index + 1);
        // The next stage is labelled with this frame.
        self.pending_stage.lock().unwrap_or_else(|e| e.into_inner()).clear();
    }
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
            Ok(outcome) => {
                if interrupt.is_none() && matches!(outcome, Ok(Ok(_))) {
                    // The last progress (the end of the last stage).
                    Python::attach(|py| observer.deliver(py));
                }
                return (interrupt, outcome);
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {
                if interrupt.is_none() {
                    if let Err(e) = Python::attach(|py| {
                        observer.deliver(py);
                        py.check_signals()
                    }) {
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
