//! rotor-sim's stability verdict ([`rotor_sim::Growth`]) for the modes the
//! CLI has: unstable when some `Re s` exceeds both `growth_rtol · max|s|`
//! (relative to the spectral radius, so that the round-off real parts of an
//! undamped spectrum do not count) and the rounding of its eigenvalue (so
//! that a nearly defective pair split by rounding does not count).

use rotor_sim::{Growth, Modes, SimError, StabilityOptions};

use crate::load::Loaded;

/// The relative growth tolerance of rotor-sim's stability analysis.
pub fn rtol() -> f64 {
    StabilityOptions::default().growth_rtol
}

/// The verdict on `modes`, the modes of the loaded model at the
/// equilibrium `q`.
pub fn verdict(l: &Loaded, q: &[f64], modes: &Modes) -> Result<Growth, SimError> {
    Growth::at(
        l.model.as_ref(),
        q,
        &l.params,
        modes,
        &StabilityOptions::default(),
    )
}
