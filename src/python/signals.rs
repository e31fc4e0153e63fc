//! Ctrl-C while Rust runs without the interpreter lock.
//!
//! Python runs its signal handlers only when the interpreter gets control
//! back, so a long call would finish before Ctrl-C took effect. Bindings of
//! long calls run them under [`interruptible`]: the pipeline's
//! [`check_interrupt`](crate::check_interrupt) then briefly takes the
//! lock and runs the handlers (`PyErr_CheckSignals`); the exception a
//! handler raises (`KeyboardInterrupt` by default) is kept here and
//! re-raised in place of [`Error::Interrupted`](crate::Error::Interrupted)
//! when the call unwinds to the boundary.

use std::cell::RefCell;

use pyo3::prelude::*;

thread_local! {
    static RAISED: RefCell<Option<PyErr>> = const { RefCell::new(None) };
}

/// The hook: runs Python's signal handlers, true when one raised.
fn signal_raised() -> bool {
    Python::attach(|py| match py.check_signals() {
        Ok(()) => false,
        Err(e) => {
            RAISED.with(|r| *r.borrow_mut() = Some(e));
            true
        }
    })
}

/// Runs `f` (typically inside `py.detach`) with Python's signal handlers
/// polled between its stages.
pub fn interruptible<R>(f: impl FnOnce() -> R) -> R {
    crate::with_interrupt_hook(signal_raised, f)
}

/// The exception a signal handler raised during an [`interruptible`] call,
/// once.
pub fn take_raised() -> Option<PyErr> {
    RAISED.with(|r| r.borrow_mut().take())
}
