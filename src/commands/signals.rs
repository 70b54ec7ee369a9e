//! Temporary files of atomic writes in flight, removed when SIGTERM, SIGINT or SIGHUP ends the
//! process (Slurm preempts a job with SIGTERM; a checkpoint being written must not stay
//! behind as a `.slipc-write.…` file of megabytes).
//!
//! Owns the registry and the handler thread only. [`install`] is called by the binary (the
//! library and the Python package install nothing): a signal-hook iterator thread removes
//! every registered file, then lets the signal end the process as it would have.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The temporary files being written now.
static IN_FLIGHT: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn registry() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    // A writer that panicked holding the lock leaves a usable list.
    IN_FLIGHT.lock().unwrap_or_else(|e| e.into_inner())
}

/// A temporary file registered while it lives: dropped (renamed or failed), it is forgotten.
pub struct InFlight(PathBuf);

impl InFlight {
    pub fn new(path: &Path) -> InFlight {
        registry().push(path.to_path_buf());
        InFlight(path.to_path_buf())
    }
}

impl Drop for InFlight {
    fn drop(&mut self) {
        let mut r = registry();
        if let Some(k) = r.iter().position(|p| *p == self.0) {
            r.swap_remove(k);
        }
    }
}

/// Remove every temporary file in flight (after a signal).
fn remove_all() {
    for p in registry().drain(..) {
        let _ = std::fs::remove_file(p);
    }
}

/// Handle SIGTERM, SIGINT and SIGHUP on a thread of their own: remove the temporary files in
/// flight, then end the process as the signal's default action would. Without a thread (the
/// system refused one) the signals keep their default action.
pub fn install() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGTERM, SIGINT, SIGHUP]) else {
        return;
    };
    let _ = std::thread::Builder::new()
        .name("slipc-signals".into())
        .spawn(move || {
            if let Some(sig) = signals.forever().next() {
                remove_all();
                // Ends the process (default action of the signal); should that fail, exit
                // with the shell's status for a signal.
                let _ = signal_hook::low_level::emulate_default_handler(sig);
                std::process::exit(128 + sig);
            }
        });
}
