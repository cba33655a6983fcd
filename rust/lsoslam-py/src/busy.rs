//! A filter busy in `run()` on another thread. `run` releases the GIL, so another Python
//! thread can call the same object meanwhile; each pyclass keeps its core filter behind a
//! mutex that `run` holds for the whole call and every other method only tries to take, so
//! such a call fails at once with a clear error instead of waiting or being lost.

use std::sync::{Mutex, MutexGuard, TryLockError};

use pyo3::exceptions::PyRuntimeError;
use pyo3::PyResult;

/// A core object that at most one call uses at a time.
#[derive(Debug)]
pub struct Exclusive<T> {
    inner: Mutex<T>,
    /// The object's name in the error, e.g. `"ParticleFilter"`.
    what: &'static str,
}

impl<T> Exclusive<T> {
    pub fn new(what: &'static str, value: T) -> Self {
        Self {
            inner: Mutex::new(value),
            what,
        }
    }

    /// The object, or a `RuntimeError` if a `run()` on another thread holds it. Only `run`
    /// releases the GIL while holding it, so "busy" always means a run. A poisoned lock
    /// (a panic, already raised as `PanicException`) is taken as it is: every core call
    /// validates before it mutates.
    pub fn lock(&self) -> PyResult<MutexGuard<'_, T>> {
        match self.inner.try_lock() {
            Ok(guard) => Ok(guard),
            Err(TryLockError::Poisoned(p)) => Ok(p.into_inner()),
            Err(TryLockError::WouldBlock) => Err(PyRuntimeError::new_err(format!(
                "{}: the filter is busy in run() on another thread; wait for that run to \
                 return (one filter serves one thread at a time)",
                self.what
            ))),
        }
    }
}
