//! Normal modes: eigenvalues and right eigenvectors of the state matrix,
//! with frequencies and whirl direction (docs/physics.md §5).
//!
//! For an eigenvalue `s` of `A` of a rotating-frame model:
//! `freq_rot_hz = Im s / 2π` and `freq_hz = Im s / 2π + ν_s` (signed; the
//! paper's non-rotating frequency, which gives the 2n Campbell lines). In a
//! lab-frame model (`frame lab`) `freq_hz = Im s / 2π` and
//! `freq_rot_hz = freq_hz − ν_s` ([`ModelInfo::lab_shift_hz`]).
//!
//! # Lab weight and whirl
//!
//! A real motion is a conjugate pair `(s, s̄)`; its two listed frequencies
//! are two circular components of one motion, and in a rotating-frame model
//! one of them is often an image that the laboratory does not see. Through
//! the model's vector reports (positions, components x, y, z) and their
//! Jacobian `dP/dq`, with `v_q` the coordinate part (entries 0, 2, 4, …) of
//! the eigenvector:
//!
//! * per vector report, `x̂ = (dPx/dq)·v_q`, `ŷ = (dPy/dq)·v_q`,
//!   `p = x̂ + iŷ` and `m = x̂ − iŷ`; the horizontal motion of the pair is
//!   `Z = X + iY = p e^{s t} + m̄ e^{s̄ t}` in the model's frame, so the
//!   frequency listed for `s` (`freq_hz`) carries `Σ|p|²` and the one listed
//!   for `s̄` carries `Σ|m|²`;
//! * the **lab weight** of the listed frequency is
//!   `nr_weight = Σ|p|² / Σ(|p|² + |m|²)` in `[0, 1]`: the share of the
//!   pair's horizontal motion that the laboratory sees at `freq_hz`. The two
//!   lines of a pair add up to 1; an axisymmetric rotor gives 1 and 0; a
//!   linearly polarized motion ½ and ½. A real eigenvalue (`s = s̄`, one
//!   line) has weight 1. The weight does not depend on the coordinates.
//!   A rotating-frame model's rotation to the laboratory multiplies `Z` by
//!   `e^{iΩt}`, which changes the frequencies, not the weights;
//! * the whirl of a line of weight below [`IMAGE_WEIGHT`] is
//!   [`Whirl::Image`]: no motion in the laboratory at that frequency. Any
//!   other line whirls [`Whirl::Forward`] if `freq_hz > 0` (with the spin,
//!   about +Z), [`Whirl::Backward`] if `< 0`, and [`Whirl::Static`] if
//!   `|freq_hz|` is ~0 (relative to `ρ(A)/2π + |ν_s|`).
//!
//! Without vector reports (or when the mode moves none of them
//! horizontally) the weight is NaN and the sign of `freq_hz` decides.
//!
//! `whirl_hz` is the lab frequency of the pair's heavier line: `freq_hz`
//! when `nr_weight ≥ ½`, the twin's listed frequency otherwise.

mod build;
mod entry;
mod shape;
mod whirl;

#[cfg(test)]
pub(crate) use build::{build_modes, build_modes_in};
pub(crate) use build::{is_conj_of, normalize, recycle};
pub use entry::{modes, modes_at, modes_of_state, modes_of_state_with_hint, modes_with_hint};
pub use shape::{energy_whitening, vector_displacements};
pub use whirl::{classify_whirl, frequencies};

use faer::c64;

use crate::linear::LinearOptions;
use crate::model::ModelInfo;

/// Whirl direction of a mode in the non-rotating frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Whirl {
    /// Turns with the spin (positive inertial frequency).
    Forward,
    /// Turns against the spin (negative inertial frequency).
    Backward,
    /// No turning: a lab frequency of ~0.
    Static,
    /// A listed frequency that carries (almost) none of the motion: lab
    /// weight below [`IMAGE_WEIGHT`] (see the module docs).
    Image,
}

/// Lab weight below which a listed frequency is an image ([`Whirl::Image`]).
pub const IMAGE_WEIGHT: f64 = 1e-3;

impl Whirl {
    /// The word tables, CSV and JSON write: `forward`, `backward`, `static`, `image`.
    pub fn as_str(self) -> &'static str {
        match self {
            Whirl::Forward => "forward",
            Whirl::Backward => "backward",
            Whirl::Static => "static",
            Whirl::Image => "image",
        }
    }
}

impl std::fmt::Display for Whirl {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Options of the modal analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeOptions {
    /// Linearization options (mass-matrix singularity threshold).
    pub linear: LinearOptions,
    /// Largest accepted `‖A v − s v‖ / (‖A‖_F ‖v‖)` over all eigenpairs.
    pub residual_tol: f64,
    /// `|freq_hz| ≤ static_rtol · (ρ(A)/2π + |ν_s|)` counts as Static.
    pub static_rtol: f64,
}

impl Default for ModeOptions {
    fn default() -> Self {
        ModeOptions {
            linear: LinearOptions::default(),
            residual_tol: 1e-8,
            static_rtol: 1e-9,
        }
    }
}

/// One normal mode at one spin.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    /// The eigenvalue `s` of `A` (1/s, rotating frame).
    pub s: c64,
    /// Growth rate `Re s` (1/s); positive is unstable.
    pub re: f64,
    /// `Im s` (rad/s, rotating frame).
    pub im: f64,
    /// Rotating-frame frequency (Hz): `Im s / 2π` in a rotating-frame
    /// model, `freq_hz − ν_s` in a lab-frame one.
    pub freq_rot_hz: f64,
    /// Non-rotating (laboratory) frequency (Hz, signed): `Im s / 2π + ν_s`
    /// in a rotating-frame model, `Im s / 2π` in a lab-frame one.
    pub freq_hz: f64,
    /// Whirl direction of this line (see the module docs).
    pub whirl: Whirl,
    /// Signed lab frequency of the pair's heavier line (Hz): `freq_hz` when
    /// `nr_weight ≥ ½` (or NaN), the conjugate twin's listed frequency otherwise.
    pub whirl_hz: f64,
    /// Lab weight of `freq_hz` (see the module docs): the share of the
    /// pair's horizontal motion at this frequency, in `[0, 1]`; NaN when no
    /// vector report moves.
    pub nr_weight: f64,
    /// Right eigenvector in the interleaved state (length 2n), unit 2-norm,
    /// its largest entry real and positive.
    pub vector: Vec<c64>,
    /// Complex amplitudes of the reported vectors (x, y, z of each vector
    /// report, rotating frame) in this mode: the mode shape in physical
    /// space, independent of the coordinates ([`vector_displacements`]).
    pub displacement: Vec<c64>,
    /// `‖A v − s v‖ / (‖A‖_F ‖v‖)`.
    pub residual: f64,
}

impl Mode {
    /// The mode of the eigenpair `(s, vector)` at spin `spin_hz`, with its
    /// reported vectors' amplitudes `displacement` and eigenpair `residual`:
    /// frequencies in the model's frame ([`frequencies`]), whirl and lab
    /// weight ([`classify_whirl`], `scale_hz` the frequency scale for "~0").
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn of_pair(
        info: &ModelInfo,
        spin_hz: f64,
        scale_hz: f64,
        opts: &ModeOptions,
        s: c64,
        vector: Vec<c64>,
        displacement: Vec<c64>,
        residual: f64,
    ) -> Mode {
        let shift_hz = info.lab_shift_hz(spin_hz);
        let (whirl, whirl_hz, nr_weight) =
            classify_whirl(&displacement, s, shift_hz, scale_hz, opts);
        let (freq_rot_hz, freq_hz) = frequencies(info.frame, s, spin_hz);
        Mode {
            s,
            re: s.re,
            im: s.im,
            freq_rot_hz,
            freq_hz,
            whirl,
            whirl_hz,
            nr_weight,
            vector,
            displacement,
            residual,
        }
    }
}

/// Sort modes as [`Modes::modes`] lists them: by `freq_hz`, then `re`, then `im`.
pub fn sort_modes(modes: &mut [Mode]) {
    modes.sort_by(|x, y| {
        x.freq_hz
            .total_cmp(&y.freq_hz)
            .then(x.re.total_cmp(&y.re))
            .then(x.im.total_cmp(&y.im))
    });
}

/// All 2n modes at one spin.
#[derive(Debug, Clone, PartialEq)]
pub struct Modes {
    /// Spin ν_s (Hz).
    pub spin_hz: f64,
    /// Modes sorted by `freq_hz`, then `re`, then `im`.
    pub modes: Vec<Mode>,
    /// Largest eigenpair residual.
    pub worst_residual: f64,
    /// Spectral radius `max |s|` (1/s).
    pub spectral_radius: f64,
    /// The mass matrix at this point (row-major `n × n`; empty when not known).
    pub mass: Vec<f64>,
    /// `W = Lᵀ R⁺` (row-major `n × k`, `k` = 3 × number of vector reports),
    /// the whitening of the kinetic-energy metric `G = (R⁺)ᵀ M R⁺ = WᵀW` on
    /// the reported vectors' displacements, with `R` their Jacobian `dP/dq`,
    /// `R⁺ = (RᵀR)⁻¹Rᵀ` and `M = L Lᵀ`: `|W p|²` is the
    /// (doubled) kinetic energy of the motion whose displacement is `p`. `G`
    /// does not depend on the coordinates (`W` does, up to an orthogonal
    /// factor), so neither do the inner products `(W p)ᴴ(W p')` that
    /// tracking compares. Empty when `R` does not have full column rank (the
    /// reports do not see every coordinate) or M is unknown. In a sweep it
    /// is the whitening of the first point of the continuation chunk
    /// ([`Hint::whitening`]), the metric the chunk is tracked in.
    pub energy_whitening: Vec<f64>,
    /// How the eigenpairs were obtained.
    pub eigen_path: EigenPath,
}

/// The modes at previous points of a sweep, from which
/// [`modes_of_state_with_hint`] continues.
#[derive(Debug, Clone, Copy)]
pub struct Hint<'a> {
    /// The previous points, newest first (the first
    /// [`HISTORY`](crate::refine::HISTORY) are used: the newest is the
    /// start, the others give the predictor).
    pub history: &'a [&'a Modes],
    /// An energy whitening to use as this point's
    /// [`Modes::energy_whitening`] instead of computing it here (a sweep
    /// passes its chunk's, so that consecutive points are tracked in one
    /// metric; see [`crate::campbell`](mod@crate::campbell)). Ignored unless it is `n × k`.
    pub whitening: Option<&'a [f64]>,
}

/// Which algorithm produced the eigenpairs of a [`Modes`] (each is used only
/// when the ones before it declined or missed the residual tolerance).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EigenPath {
    /// Newton refinement of a nearby point's eigenpairs ([`crate::refine`]).
    Refined,
    /// Hessenberg QR eigenvalues + inverse iteration ([`crate::eigen::hessenberg`]).
    Hessenberg,
    /// Real Schur form + back-substitution ([`crate::eigen::eigen_schur`]).
    Schur,
    /// faer's `evd_real` ([`crate::eigen::eigen_faer`]).
    Faer,
}

impl crate::refine::Eigenpairs for Modes {
    fn spin_hz(&self) -> f64 {
        self.spin_hz
    }
    fn count(&self) -> usize {
        self.modes.len()
    }
    fn value(&self, i: usize) -> c64 {
        self.modes[i].s
    }
    fn vector(&self, i: usize) -> &[c64] {
        &self.modes[i].vector
    }
}

impl Modes {
    /// Largest growth rate `max Re s` and the mode it belongs to.
    pub fn max_growth(&self) -> Option<&Mode> {
        self.modes.iter().max_by(|a, b| a.re.total_cmp(&b.re))
    }

    /// The line of `mode`'s conjugate pair that carries the motion in the
    /// laboratory (lab weight ≥ ½): `mode` itself, or its twin `s̄` when
    /// `mode` is the lighter line and the twin is listed. A mode without a
    /// weight (no vector report moves) is its own line.
    pub fn lab_line<'a>(&'a self, mode: &'a Mode) -> &'a Mode {
        if mode.nr_weight >= 0.5 || mode.nr_weight.is_nan() {
            return mode;
        }
        let twin = mode.s.conj();
        self.modes
            .iter()
            .filter(|m| m.re == twin.re && m.im == twin.im)
            .max_by(|a, b| a.nr_weight.total_cmp(&b.nr_weight))
            .unwrap_or(mode)
    }
}
