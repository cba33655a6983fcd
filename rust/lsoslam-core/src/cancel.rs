//! Cancellation of long calls: the caller passes a [`Cancel`] that the core polls between
//! units of work (a filter step, a simulator step, an optimiser iteration), always from the
//! thread that drives the loop, never from inside a parallel pass. When it answers true the
//! call returns [`crate::Error::Interrupted`].
//!
//! A poll is one virtual call, so implementations must be cheap: a relaxed atomic load of a
//! flag that another thread sets (the Python binding's signal watcher does this), or a
//! counter. The core never blocks on it.

/// A request to stop, polled by the core's long loops.
pub trait Cancel: Sync {
    /// True once the caller wants the call to stop; it should stay true from then on.
    fn requested(&self) -> bool;
}

/// Never cancels: the plain, uninterruptible calls use it.
#[derive(Debug, Clone, Copy, Default)]
pub struct Never;

impl Cancel for Never {
    fn requested(&self) -> bool {
        false
    }
}

impl<F: Fn() -> bool + Sync> Cancel for F {
    fn requested(&self) -> bool {
        self()
    }
}

/// Polls `cancel` and turns a request into [`crate::Error::Interrupted`] naming `call`.
pub(crate) fn check(cancel: &dyn Cancel, call: &'static str) -> crate::Result<()> {
    if cancel.requested() {
        Err(crate::Error::Interrupted { call })
    } else {
        Ok(())
    }
}
