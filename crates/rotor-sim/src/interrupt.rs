//! A request to stop, from another thread: the analyses that run point by
//! point (sweeps, scans, instability searches, CMRR sweeps) check it before
//! each point's modes or response, and a time response every 4096 steps
//! ([`check`]); they fail the rest with
//! [`SimError::Interrupted`], so that a caller that gave up on a long run
//! (Ctrl-C in the Python package) does not leave it computing.

use std::sync::atomic::{AtomicBool, Ordering};

use crate::error::SimError;

static STOP: AtomicBool = AtomicBool::new(false);

/// Ask every analysis under way to stop at its next point.
pub fn request() {
    STOP.store(true, Ordering::SeqCst);
}

/// Withdraw the request (before a new run).
pub fn clear() {
    STOP.store(false, Ordering::SeqCst);
}

/// `Err(SimError::Interrupted)` when a stop was requested.
#[inline]
pub fn check() -> Result<(), SimError> {
    if STOP.load(Ordering::Relaxed) {
        Err(SimError::Interrupted)
    } else {
        Ok(())
    }
}
