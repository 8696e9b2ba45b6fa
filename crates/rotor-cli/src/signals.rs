//! Interrupted runs clean up: SIGINT, SIGTERM and SIGHUP remove the
//! temporary output files that are still being written, then end the
//! process with the shell's code for the signal (128 + its number).

use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
use signal_hook::iterator::Signals;

/// The temporary files that exist (or are about to) and are not yet renamed.
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live() -> MutexGuard<'static, Vec<PathBuf>> {
    LIVE.lock().unwrap_or_else(|e| e.into_inner())
}

/// Handle the termination signals on a thread of their own. Without it
/// (when the handlers cannot be installed) the signals keep their default
/// action.
pub fn install() {
    let Ok(mut signals) = Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            // Holding the lock until the exit: no new temporary file starts.
            let files = live();
            for f in files.iter() {
                let _ = std::fs::remove_file(f);
            }
            std::process::exit(128 + sig);
        }
    });
}

/// The registry of live temporary files, locked: while it is held, a
/// signal waits, so creating a file and recording it, or renaming all
/// outputs of a run, is one step for the cleanup.
pub struct Live(MutexGuard<'static, Vec<PathBuf>>);

/// Lock the registry.
pub fn lock() -> Live {
    Live(live())
}

impl Live {
    /// Record a temporary file (before it is created).
    pub fn register(&mut self, p: &Path) {
        self.0.push(p.to_path_buf());
    }

    /// Forget a temporary file once it is renamed or removed.
    pub fn unregister(&mut self, p: &Path) {
        if let Some(k) = self.0.iter().position(|q| q == p) {
            self.0.swap_remove(k);
        }
    }
}
