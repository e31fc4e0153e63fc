//! Cooperative interruption of long calls.
//!
//! A caller that can be interrupted (the Python bindings, where Ctrl-C must
//! take effect while Rust runs without the interpreter lock) installs a
//! hook on its thread for the length of a call; the pipeline polls it
//! between stages and between scoring batches, and stops with
//! [`Error::Interrupted`] when it fires. Without a hook, polling costs a
//! thread-local read.

use std::cell::Cell;

use crate::error::{Error, Result};

thread_local! {
    static HOOK: Cell<Option<fn() -> bool>> = const { Cell::new(None) };
}

/// `Err(Error::Interrupted)` when the hook installed on this thread reports
/// an interruption; `Ok(())` otherwise, or without a hook.
pub fn check() -> Result<()> {
    match HOOK.with(Cell::get) {
        Some(hook) if hook() => Err(Error::Interrupted),
        _ => Ok(()),
    }
}

/// Runs `f` with `hook` installed on this thread: [`check`] calls it and
/// fails when it returns true. The previous hook is restored afterwards,
/// even when `f` panics.
pub fn with_hook<R>(hook: fn() -> bool, f: impl FnOnce() -> R) -> R {
    struct Restore(Option<fn() -> bool>);
    impl Drop for Restore {
        fn drop(&mut self) {
            HOOK.with(|h| h.set(self.0));
        }
    }
    let _restore = Restore(HOOK.with(|h| h.replace(Some(hook))));
    f()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hooks_are_polled_and_restored() {
        assert!(check().is_ok());
        assert!(matches!(with_hook(|| true, check), Err(Error::Interrupted)));
        assert!(with_hook(|| false, check).is_ok());
        // Nested: the inner hook wins, the outer one comes back.
        with_hook(
            || true,
            || {
                assert!(with_hook(|| false, check).is_ok());
                assert!(check().is_err());
            },
        );
        assert!(check().is_ok());
    }
}
