//! The tolerance of rotor-sim's stability verdict ([`rotor_sim::Growth`]):
//! unstable when `max Re s > growth_rtol · max|s|` (the threshold relative
//! to the spectral radius, so that the round-off real parts of an undamped
//! spectrum do not count).

use rotor_sim::StabilityOptions;

/// The relative growth tolerance of rotor-sim's stability analysis.
pub fn rtol() -> f64 {
    StabilityOptions::default().growth_rtol
}
