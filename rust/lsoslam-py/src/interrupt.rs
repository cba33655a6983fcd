//! Ctrl-C during the long native calls. Python runs signal handlers only on the main
//! thread, when that thread calls `PyErr_CheckSignals`; the core's loops may run on a pool
//! worker. So the work runs without the GIL on a scoped thread while the calling thread
//! waits, waking every [`WATCH_INTERVAL`] to take the GIL briefly and check for signals. A
//! handler that raises (KeyboardInterrupt by default) sets a flag that the core polls
//! between steps (one relaxed atomic load per poll); the call then returns that exception.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, RecvTimeoutError};
use std::time::Duration;

use lsoslam_core::Cancel;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

use crate::errors::to_py;

/// How often the waiting thread checks for signals: with the core's polls between steps,
/// a Ctrl-C stops a call within this plus one step.
const WATCH_INTERVAL: Duration = Duration::from_millis(10);

/// Stack of the worker thread, as large as a main thread's, since the work ran there before.
const WORKER_STACK: usize = 8 << 20;

/// Runs `work` without the GIL, interruptible by a signal whose handler raises. The core
/// error `Interrupted` is replaced by the handler's exception; if a handler raised but the
/// work finished anyway, the exception still wins (a Ctrl-C is never swallowed).
pub fn detach_interruptible<T, W>(py: Python<'_>, work: W) -> PyResult<T>
where
    T: Send,
    W: FnOnce(&dyn Cancel) -> lsoslam_core::Result<T> + Send,
{
    let stop = AtomicBool::new(false);
    let watched = py.detach(|| {
        std::thread::scope(|scope| {
            let (done, finished) = channel::<()>();
            let stop = &stop;
            let worker = std::thread::Builder::new()
                .name("lsoslam-run".into())
                .stack_size(WORKER_STACK)
                .spawn_scoped(scope, move || {
                    let cancel = || stop.load(Ordering::Relaxed);
                    let out = work(&cancel);
                    drop(done);
                    out
                });
            let worker = match worker {
                Ok(w) => w,
                Err(e) => return Err(e.to_string()),
            };
            let mut raised: Option<PyErr> = None;
            // The sender is dropped when the work ends, normally or by a panic.
            while let Err(RecvTimeoutError::Timeout) = finished.recv_timeout(WATCH_INTERVAL) {
                if raised.is_none() {
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        stop.store(true, Ordering::Relaxed);
                        raised = Some(e);
                    }
                }
            }
            Ok((worker.join(), raised))
        })
    });
    let (joined, raised) = watched.map_err(|e| {
        PyRuntimeError::new_err(format!("could not start the worker thread of a run: {e}"))
    })?;
    let out = match joined {
        Ok(out) => out,
        Err(panic) => std::panic::resume_unwind(panic),
    };
    match (raised, out) {
        (Some(e), _) => Err(e),
        (None, out) => out.map_err(to_py),
    }
}
