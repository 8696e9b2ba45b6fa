//! The stability verdict of the modes at one spin, by rotor-sim's rule:
//! unstable when `max Re s > growth_rtol · max|s|` (the threshold relative
//! to the spectral radius, so that the round-off real parts of an undamped
//! spectrum do not count), divergence when that eigenvalue is real to the
//! same tolerance, flutter otherwise.

use rotor_sim::stability::Growth;
use rotor_sim::{InstabilityKind, Mode, Modes, StabilityOptions};

/// The relative growth tolerance of rotor-sim's stability analysis.
pub fn rtol() -> f64 {
    StabilityOptions::default().growth_rtol
}

/// The verdict at one spin.
pub struct Verdict<'a> {
    /// The mode with the largest `Re s`.
    pub worst: &'a Mode,
    /// `worst.re > rtol · max|s|`.
    pub unstable: bool,
    /// Divergence (real eigenvalue) or flutter (complex pair).
    pub kind: InstabilityKind,
}

/// The verdict of `modes`; `None` for a model without coordinates.
pub fn verdict(modes: &Modes) -> Option<Verdict<'_>> {
    let worst = modes.max_growth()?;
    let g = Growth::of(modes, rtol()).ok()?;
    Some(Verdict {
        worst,
        unstable: g.unstable,
        kind: g.kind,
    })
}
