//! Long calls that Ctrl-C can stop: the work runs on a thread of its own while the calling
//! thread (the one Python delivers signals to) waits with the GIL released and checks for
//! signals every [`POLL`], as domain maps do (`domain.rs`). A `KeyboardInterrupt` (or any
//! exception a signal handler raises) reaches the caller within that period, as itself, never
//! wrapped in a `PanicException`.
//!
//! Owns the waiting only. The work gets a cancel flag; calls that can stop early check it
//! (`map_many` per row); the others run to their end on their thread and their answer is
//! dropped. It must not compute anything.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use pyo3::prelude::*;

use crate::error::Raised;

/// How often the waiting thread checks for signals.
pub const POLL: Duration = Duration::from_millis(50);

/// Run `work` on its own thread; `Err` with the signal's exception if one arrives first.
pub fn interruptible<T: Send + 'static>(
    py: Python<'_>,
    work: impl FnOnce(&AtomicBool) -> T + Send + 'static,
) -> PyResult<T> {
    let cancel = Arc::new(AtomicBool::new(false));
    let (tx, rx) = std::sync::mpsc::sync_channel::<T>(1);
    let flag = cancel.clone();
    std::thread::Builder::new()
        .name("slipc-call".into())
        .spawn(move || {
            let out = work(&flag);
            // The caller may have gone (interrupted): the answer is dropped.
            let _ = tx.send(out);
        })
        .map_err(|e| Raised::coded("internal", format!("cannot start a thread: {e}"), 1, None))?;
    let mut rx = rx;
    loop {
        // The receiver is `Send` but not `Sync`: it goes into the detached closure and back.
        let (got, back) = py.detach(move || (rx.recv_timeout(POLL), rx));
        rx = back;
        match got {
            Ok(out) => {
                // A signal that came in the last period is delivered now, before any array is
                // made (numpy's first import with a signal pending would fail).
                py.check_signals()?;
                return Ok(out);
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                if let Err(e) = py.check_signals() {
                    cancel.store(true, Ordering::Relaxed);
                    return Err(e);
                }
            }
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                return Err(Raised::coded(
                    "internal",
                    "a worker thread panicked (a bug: please report it)",
                    1,
                    None,
                )
                .into());
            }
        }
    }
}
