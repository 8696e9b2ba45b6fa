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

use faer::c64;
use nalgebra::DMatrix;

use crate::eigen::{
    EigenWorkspace, check_finite, eigen_faer, eigen_fast_in, eigen_schur, residual_with_norm,
};
use crate::equilibrium::Equilibrium;
use crate::error::{SimError, check_len, rad};
use crate::linear::{LinearOptions, is_interleaved};
use crate::model::{Frame, Matrices, Model, ModelInfo};
use crate::{dense, pool};

thread_local! {
    /// Emptied lists of modes of dropped modes ([`recycle`]).
    static SPARE_MODES: std::cell::RefCell<Vec<Vec<Mode>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Most lists of modes [`recycle`] keeps per thread.
const SPARE_LISTS: usize = 16;

/// An empty list of modes, with the capacity of a recycled one when there
/// is one ([`recycle`]).
fn spare_modes() -> Vec<Mode> {
    SPARE_MODES
        .with(|s| s.borrow_mut().pop())
        .unwrap_or_default()
}

/// Drop `modes`, keeping the buffers of its vectors and displacements for
/// [`pool::spare_buffer`]: a sweep builds the same number of them at every
/// point, so it then allocates almost none (one list for both kinds: where
/// their lengths differ, a buffer may grow once when it changes kind).
pub(crate) fn recycle(modes: Modes) {
    let Modes {
        modes: mut list,
        mass,
        energy_whitening,
        ..
    } = modes;
    for m in list.drain(..) {
        pool::recycle_buffer(m.vector);
        pool::recycle_buffer(m.displacement);
    }
    pool::recycle_real(mass);
    pool::recycle_real(energy_whitening);
    SPARE_MODES.with(|s| {
        let mut s = s.borrow_mut();
        if s.len() < SPARE_LISTS && list.capacity() > 0 {
            s.push(list);
        }
    });
}

thread_local! {
    /// The eigen workspace of [`modes_of_state`], reused across the points of a sweep.
    static WORKSPACE: std::cell::RefCell<EigenWorkspace> = std::cell::RefCell::new(EigenWorkspace::new());
}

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
/// [`modes_of_state_from`] continues.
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

/// Whether `b` is exactly the entrywise conjugate of `a` (same length).
#[inline(always)]
pub(crate) fn is_conj_of(b: &[c64], a: &[c64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| *y == x.conj())
}

/// Scale to unit 2-norm and rotate the phase so the largest entry is real
/// and positive (the first of equal ones), making eigenvectors deterministic.
#[inline(always)]
pub(crate) fn normalize(v: &mut [c64]) {
    // (State vectors have even length 2h: known at compile time for h ≤ 8.)
    let len = v.len();
    if len % 2 == 0 {
        with_size!(len / 2, h => normalize_sized(crate::Times::<2, _>(h), v))
    } else {
        normalize_sized(len, v)
    }
}

/// [`normalize`] for `v` of length `len`.
#[inline(always)]
fn normalize_sized(len: impl crate::Size, v: &mut [c64]) {
    let v = &mut v[..len.get()];
    let norm: f64 = v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
    if norm == 0.0 {
        return;
    }
    // |x| > |best| (1 + 1e-12), compared on squares (no hypot per entry).
    const TIE: f64 = (1.0 + 1e-12) * (1.0 + 1e-12);
    let mut best = 0;
    let mut best_sq = v[0].norm_sqr();
    for (i, x) in v.iter().enumerate() {
        let sq = x.norm_sqr();
        if sq > best_sq * TIE {
            best = i;
            best_sq = sq;
        }
    }
    // One factor `phase / norm` (conjugation-symmetric, so a conjugate
    // vector still normalizes to exactly the conjugate).
    let f = v[best].conj() / best_sq.sqrt() / norm;
    for x in v.iter_mut() {
        *x *= f;
    }
}

/// Complex amplitudes of the reported vectors in a mode: for each vector
/// report (in order), `(dP/dq)·v_q` for its x, y, z components, with `v_q`
/// the coordinate part (entries 0, 2, 4, …) of the state eigenvector `v`.
/// Empty when the model reports no vectors.
pub fn vector_displacements(info: &ModelInfo, report_jac: &[f64], v: &[c64]) -> Vec<c64> {
    if info.n() == 0 {
        // No coordinates: every reported vector stands still.
        return vec![c64::new(0.0, 0.0); vector_len(info)];
    }
    displacements_of_rows(&vector_rows(info, report_jac), v)
}

/// The whitening `W = Lᵀ R⁺` of the kinetic-energy metric on vector-report
/// displacements (see [`Modes::energy_whitening`]): row-major `n × k`, `R`
/// the `k × n` Jacobian `dP/dq` of the vector reports, `R⁺ = (RᵀR)⁻¹Rᵀ`,
/// `M = L Lᵀ`. Empty when `R` does not have full column rank, `M` is not
/// positive definite, or `M` is not known.
///
/// `R` is column-equilibrated before the normal equations are factored (an
/// azimuth's column scales as the tilt), and the rank test asks that the
/// equilibrated `RᵀR` have `λ_min ≥ 1e-20`: it holds when
/// `1 / ‖L_N⁻¹‖_F² ≥ 1e-20`, which is a lower bound of `λ_min`.
pub fn energy_whitening(info: &ModelInfo, report_jac: &[f64], mass: &[f64]) -> Vec<f64> {
    WHITEN_SCRATCH.with(|w| {
        let mut w = w.borrow_mut();
        whitening_in(&mut w, info, report_jac, mass).unwrap_or_default()
    })
}

/// Buffers of [`energy_whitening`] (per thread: a sweep allocates them once).
#[derive(Default)]
struct WhitenScratch {
    /// `R` (row-major `k × n`): the rows of the vector reports.
    rr: Vec<f64>,
    d: Vec<f64>,
    nn: Vec<f64>,
    ninv: Vec<f64>,
    l: Vec<f64>,
    rp: Vec<f64>,
    y: Vec<f64>,
}

thread_local! {
    static WHITEN_SCRATCH: std::cell::RefCell<WhitenScratch> = std::cell::RefCell::default();
}

fn whitening_in(
    ws: &mut WhitenScratch,
    info: &ModelInfo,
    report_jac: &[f64],
    mass: &[f64],
) -> Option<Vec<f64>> {
    let n = info.n();
    if mass.len() != n * n || n == 0 {
        return None;
    }
    let total: usize = info.reports.iter().map(|r| r.dim).sum();
    if report_jac.len() < total * n {
        return None;
    }
    vector_rows_into(info, report_jac, &mut ws.rr);
    let k = ws.rr.len() / n;
    if k < n {
        return None;
    }
    with_size!(n, n => whitening_core(ws, n, k, mass))
}

/// [`energy_whitening`] from `R` in `ws.rr` (`k × n`).
fn whitening_core(
    ws: &mut WhitenScratch,
    n: impl crate::Size,
    k: usize,
    mass: &[f64],
) -> Option<Vec<f64>> {
    let n = n.get();
    let WhitenScratch {
        rr,
        d,
        nn,
        ninv,
        l,
        rp,
        y,
    } = ws;
    let rr = &rr[..k * n];
    let mass = &mass[..n * n];
    // Column norms of R, for the equilibration R̃ = R D⁻¹.
    d.clear();
    d.resize(n, 0.0);
    let d = &mut d[..n];
    for row in rr.chunks_exact(n) {
        for (dj, x) in d.iter_mut().zip(row) {
            *dj += x * x;
        }
    }
    if d.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
        return None;
    }
    d.iter_mut().for_each(|x| *x = x.sqrt());
    // N = R̃ᵀR̃ (unit diagonal), its Cholesky factor, and L_N⁻¹.
    nn.clear();
    nn.resize(n * n, 0.0);
    let nn = &mut nn[..n * n];
    for row in rr.chunks_exact(n) {
        for i in 0..n {
            for j in 0..=i {
                nn[i * n + j] += row[i] * row[j];
            }
        }
    }
    for i in 0..n {
        for j in 0..=i {
            nn[i * n + j] /= d[i] * d[j];
        }
    }
    if !dense::cholesky(n, nn) {
        return None;
    }
    dense::lower_inverse(n, nn, ninv);
    let ninv = &ninv[..n * n];
    let frob: f64 = ninv.iter().map(|x| x * x).sum();
    if !(frob.is_finite() && frob <= 1e20) {
        return None;
    }
    // The mass matrix's Cholesky factor L (symmetrized M).
    if !dense::cholesky_symmetrized(n, mass, l) {
        return None;
    }
    let l = &l[..n * n];
    // R⁺ = D⁻¹ N⁻¹ R̃ᵀ with N⁻¹ = L_N⁻ᵀ L_N⁻¹; then W = Lᵀ R⁺.
    rp.clear();
    rp.resize(n * k, 0.0);
    y.clear();
    y.resize(n, 0.0);
    let y = &mut y[..n];
    // (D⁻¹ as reciprocals, once.)
    d.iter_mut().for_each(|x| *x = 1.0 / *x);
    for (c, row) in rr.chunks_exact(n).enumerate() {
        // y = L_N⁻¹ (R̃ row c)ᵀ, then z = L_N⁻ᵀ y.
        for i in 0..n {
            y[i] = (0..=i).map(|j| ninv[i * n + j] * (row[j] * d[j])).sum();
        }
        for i in 0..n {
            let z: f64 = (i..n).map(|j| ninv[j * n + i] * y[j]).sum();
            rp[i * k + c] = z * d[i];
        }
    }
    let mut w = vec![0.0; n * k];
    for i in 0..n {
        for c in 0..k {
            w[i * k + c] = (i..n).map(|j| l[j * n + i] * rp[j * k + c]).sum();
        }
    }
    w.iter().all(|x| x.is_finite()).then_some(w)
}

/// Whirl of one eigenpair (see the module docs): `(whirl, whirl_hz,
/// nr_weight)`, from the reported vectors' amplitudes `displacement`
/// ([`vector_displacements`]; empty without vector reports), the eigenvalue
/// `s`, `shift_hz` (what is added to `Im s / 2π` to give the lab frequency:
/// [`ModelInfo::lab_shift_hz`]), and `scale_hz`, the frequency scale for "~0".
#[inline(always)]
pub fn classify_whirl(
    displacement: &[c64],
    s: c64,
    shift_hz: f64,
    scale_hz: f64,
    opts: &ModeOptions,
) -> (Whirl, f64, f64) {
    let omega_hz = s.im / std::f64::consts::TAU;
    let freq_hz = omega_hz + shift_hz;
    let sign = |f: f64| {
        if f.abs() <= opts.static_rtol * scale_hz {
            Whirl::Static
        } else if f > 0.0 {
            Whirl::Forward
        } else {
            Whirl::Backward
        }
    };
    let i = c64::new(0.0, 1.0);
    let (mut sp, mut sm) = (0.0, 0.0);
    for d in displacement.chunks_exact(3) {
        let (xh, yh) = (d[0], d[1]);
        sp += (xh + i * yh).norm_sqr();
        sm += (xh - i * yh).norm_sqr();
    }
    if sp + sm == 0.0 {
        return (sign(freq_hz), freq_hz, f64::NAN);
    }
    // A real eigenvalue is its own twin: its one line carries the motion.
    let weight = if s.im == 0.0 { 1.0 } else { sp / (sp + sm) };
    let whirl_hz = if weight >= 0.5 {
        freq_hz
    } else {
        -omega_hz + shift_hz
    };
    let whirl = if weight < IMAGE_WEIGHT {
        Whirl::Image
    } else {
        sign(freq_hz)
    };
    (whirl, whirl_hz, weight)
}

/// `(freq_rot_hz, freq_hz)` of an eigenvalue `s` of a model written in
/// `frame` at spin `spin_hz` (see the module docs): the frame's own
/// frequency is `Im s / 2π`, the other differs from it by the spin.
#[inline(always)]
pub fn frequencies(frame: Frame, s: c64, spin_hz: f64) -> (f64, f64) {
    let own = s.im / std::f64::consts::TAU;
    match frame {
        Frame::Rotating => (own, own + spin_hz),
        Frame::Lab => (own - spin_hz, own),
    }
}

/// Modes of a state matrix `a` (from [`crate::linear::state_matrix`]), with
/// the report Jacobian at the same point for the whirl and the mass matrix
/// (`n × n`, or empty) for tracking.
///
/// Errors with [`SimError::EigenResidual`] when any eigenpair's residual
/// exceeds `opts.residual_tol`.
pub fn modes_of_state(
    info: &ModelInfo,
    a: &DMatrix<f64>,
    report_jac: &[f64],
    mass: &[f64],
    spin_hz: f64,
    opts: &ModeOptions,
) -> Result<Modes, SimError> {
    modes_of_state_from(info, a, report_jac, mass, spin_hz, opts, None)
}

/// [`modes_of_state`], first trying to refine the eigenpairs of `hint`
/// (the modes at a nearby spin of the same sweep) by Newton's method
/// ([`crate::refine`]); when that is declined or not accurate enough, the
/// eigenpairs are computed from scratch as in [`modes_of_state`].
pub fn modes_of_state_from(
    info: &ModelInfo,
    a: &DMatrix<f64>,
    report_jac: &[f64],
    mass: &[f64],
    spin_hz: f64,
    opts: &ModeOptions,
    hint: Option<Hint<'_>>,
) -> Result<Modes, SimError> {
    let a = StateMatrix { a, built: false };
    modes_of_state_owned(info, a, report_jac, mass.to_vec(), spin_hz, opts, hint)
}

/// A state matrix, and whether [`crate::linear::state_matrix`] built it
/// (then it is interleaved and finite by construction, and neither is
/// checked again).
#[derive(Clone, Copy)]
struct StateMatrix<'a> {
    a: &'a DMatrix<f64>,
    built: bool,
}

/// [`modes_of_state_from`] with the mass matrix given by value (it becomes
/// [`Modes::mass`]).
fn modes_of_state_owned(
    info: &ModelInfo,
    state: StateMatrix<'_>,
    report_jac: &[f64],
    mass: Vec<f64>,
    spin_hz: f64,
    opts: &ModeOptions,
    hint: Option<Hint<'_>>,
) -> Result<Modes, SimError> {
    let (n, a) = (info.n(), state.a);
    if !mass.is_empty() {
        check_len("mass matrix", &info.name, n * n, mass.len())?;
    }
    check_len("state matrix", &info.name, 2 * n, a.nrows())?;
    check_len(
        "report Jacobian",
        &info.name,
        info.report_len() * n,
        report_jac.len(),
    )?;
    if !state.built {
        check_finite(a, spin_hz)?;
    }
    // (Debug builds, the tests, check what construction promises.)
    debug_assert!(
        !state.built || (is_interleaved(a) && crate::first_non_finite(a.as_slice()).is_none()),
        "a state matrix from state_matrix is interleaved and finite"
    );
    // Continuation from the hint, then the fast path (with a per-thread
    // workspace, so a sweep allocates no eigen buffers per point), then the
    // Schur path, then faer, each only when the one before fails or is not
    // accurate enough.
    let accept =
        |b: (Vec<Mode>, f64, f64), path: EigenPath| (b.2 <= opts.residual_tol).then_some((b, path));
    // (Checked once: the refinement needs it, and the residuals use it.)
    let interleaved = state.built || is_interleaved(a);
    let refined = hint.filter(|_| interleaved).and_then(|h| {
        let history = &h.history[..h.history.len().min(crate::refine::HISTORY)];
        let (vals, vecs) = crate::refine::refine_interleaved(a, spin_hz, history)?;
        let b = build_modes(info, a, interleaved, report_jac, spin_hz, opts, vals, vecs);
        accept(b, EigenPath::Refined)
    });
    let fast = refined.or_else(|| {
        let (vals, vecs) = WORKSPACE.with(|ws| eigen_fast_in(&mut ws.borrow_mut(), a))?;
        let b = build_modes(info, a, interleaved, report_jac, spin_hz, opts, vals, vecs);
        accept(b, EigenPath::Hessenberg)
    });
    let built = fast.or_else(|| {
        let (vals, vecs) = eigen_schur(a)?;
        let b = build_modes(info, a, interleaved, report_jac, spin_hz, opts, vals, vecs);
        accept(b, EigenPath::Schur)
    });
    let ((modes, spectral_radius, worst), eigen_path) = match built {
        Some(b) => b,
        None => {
            let (vals, vecs) = eigen_faer(a, spin_hz)?;
            (
                build_modes(info, a, interleaved, report_jac, spin_hz, opts, vals, vecs),
                EigenPath::Faer,
            )
        }
    };
    if worst > opts.residual_tol {
        return Err(SimError::EigenResidual { spin_hz, worst });
    }
    let energy_whitening = match hint.and_then(|h| h.whitening) {
        Some(w) if !w.is_empty() && w.len() == n * vector_len(info) => pool::spare_copy(w),
        _ => energy_whitening(info, report_jac, &mass),
    };
    Ok(Modes {
        spin_hz,
        modes,
        worst_residual: worst,
        spectral_radius,
        mass,
        energy_whitening,
        eigen_path,
    })
}

/// [`residual_with_norm`] of an interleaved state matrix ([`is_interleaved`]):
/// its rows `2j` give `v_{2j+1} − s v_{2j}` (the other terms of those rows
/// are exact zeros), so only the rows `2j + 1` are multiplied out. The same
/// sums in the same order: the same value.
#[inline(always)]
fn residual_interleaved(a: &DMatrix<f64>, an: f64, s: c64, v: &[c64]) -> f64 {
    with_size!(a.nrows() / 2, n => residual_interleaved_sized(n, a, an, s, v))
}

/// [`residual_interleaved`] for `n` coordinates.
#[inline(always)]
fn residual_interleaved_sized(
    n: impl crate::Size,
    a: &DMatrix<f64>,
    an: f64,
    s: c64,
    v: &[c64],
) -> f64 {
    let n = n.get();
    let n2 = 2 * n;
    let v = &v[..n2];
    if v.iter().any(|x| !(x.re.is_finite() && x.im.is_finite())) {
        return f64::INFINITY;
    }
    // Row by row (one accumulator each, summed over the columns in order).
    let a = &a.as_slice()[..n2 * n2];
    let mut num = 0.0;
    for j in 0..n {
        let mut o = -s * v[2 * j + 1];
        for (c, vc) in v.iter().enumerate() {
            o += vc * a[c * n2 + 2 * j + 1];
        }
        num += (-s * v[2 * j] + v[2 * j + 1]).norm_sqr();
        num += o.norm_sqr();
    }
    let vn: f64 = v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
    if an == 0.0 || vn == 0.0 {
        return if num == 0.0 { 0.0 } else { f64::INFINITY };
    }
    num.sqrt() / (an * vn)
}

/// The rows of the vector reports in the report Jacobian, contiguous
/// (row-major `k × n`), for [`displacements_of_rows`]: borrowed when the
/// vector reports are adjacent (or the only ones), else gathered.
fn vector_rows<'a>(info: &ModelInfo, report_jac: &'a [f64]) -> std::borrow::Cow<'a, [f64]> {
    let n = info.n();
    let (mut off, mut first, mut end) = (0, None, 0);
    let mut adjacent = true;
    for r in &info.reports {
        if r.dim == 3 {
            adjacent &= first.is_none() || off == end;
            first.get_or_insert(off);
            end = off + 3;
        }
        off += r.dim;
    }
    match first {
        Some(a) if adjacent => std::borrow::Cow::Borrowed(&report_jac[a * n..end * n]),
        None => std::borrow::Cow::Borrowed(&[]),
        _ => {
            let mut rows = Vec::new();
            vector_rows_into(info, report_jac, &mut rows);
            std::borrow::Cow::Owned(rows)
        }
    }
}

/// The number `k` of vector-report components (3 per vector report): the
/// length of a [`Mode::displacement`].
fn vector_len(info: &ModelInfo) -> usize {
    3 * info.reports.iter().filter(|r| r.dim == 3).count()
}

/// [`vector_rows`] into `rows` (cleared first).
fn vector_rows_into(info: &ModelInfo, report_jac: &[f64], rows: &mut Vec<f64>) {
    let n = info.n();
    rows.clear();
    let mut off = 0;
    for r in &info.reports {
        if r.dim == 3 {
            rows.extend_from_slice(&report_jac[off * n..(off + 3) * n]);
        }
        off += r.dim;
    }
}

/// [`vector_displacements`] from the rows of [`vector_rows`].
#[inline(always)]
fn displacements_of_rows(rows: &[f64], v: &[c64]) -> Vec<c64> {
    let n = v.len() / 2;
    if n == 0 || rows.is_empty() {
        return Vec::new();
    }
    with_size!(n, n => displacements_sized(n, rows, v))
}

/// [`displacements_of_rows`] for `n` coordinates.
#[inline(always)]
fn displacements_sized(n: impl crate::Size, rows: &[f64], v: &[c64]) -> Vec<c64> {
    let n = n.get();
    // The coordinate part, contiguous (on the stack when small).
    let mut stack = [c64::new(0.0, 0.0); 16];
    let heap: Vec<c64>;
    let q: &[c64] = if n <= stack.len() {
        for (qj, x) in stack.iter_mut().zip(v.iter().step_by(2)) {
            *qj = *x;
        }
        &stack[..n]
    } else {
        heap = v.iter().step_by(2).copied().collect();
        &heap
    };
    let mut out = pool::spare_buffer();
    out.extend(rows.chunks_exact(n).map(|row| {
        let (mut re, mut im) = (0.0, 0.0);
        for (d, x) in row.iter().zip(q) {
            re += d * x.re;
            im += d * x.im;
        }
        c64::new(re, im)
    }));
    out
}

wide_fn! {
    /// [`build_modes_in`], for AVX2 where the CPU has it.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn build_modes(
        info: &ModelInfo,
        a: &DMatrix<f64>,
        interleaved: bool,
        report_jac: &[f64],
        spin_hz: f64,
        opts: &ModeOptions,
        vals: Vec<c64>,
        vecs: Vec<Vec<c64>>,
    ) -> (Vec<Mode>, f64, f64) => build_modes_in
}

/// Sorted modes, spectral radius and worst residual of eigenpairs of `a`
/// (`interleaved`: whether [`is_interleaved`] holds for `a`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn build_modes_in(
    info: &ModelInfo,
    a: &DMatrix<f64>,
    interleaved: bool,
    report_jac: &[f64],
    spin_hz: f64,
    opts: &ModeOptions,
    vals: Vec<c64>,
    vecs: Vec<Vec<c64>>,
) -> (Vec<Mode>, f64, f64) {
    let spectral_radius = vals.iter().map(|s| s.norm_sqr()).fold(0.0, f64::max).sqrt();
    let scale_hz = spectral_radius / std::f64::consts::TAU + spin_hz.abs();
    let mut worst = 0.0f64;
    let mut modes: Vec<Mode> = spare_modes();
    modes.reserve(vals.len());
    let a_norm = crate::frobenius(a.as_slice());
    let rows = vector_rows(info, report_jac);
    let mut vecs = vecs;
    // (Pairs beyond the shorter of the two are ignored, as a zip would.)
    let count = vals.len().min(vecs.len());
    // In passes over all eigenpairs, each of independent work (so the
    // eigenpairs' dependency chains overlap), the same operations as one
    // eigenpair at a time. First, which eigenpair is the conjugate twin of
    // the one before (checked on the vectors as given, before `normalize`):
    // a conjugate vector normalizes to the conjugate, so its vector is
    // that, and its residual and displacements (`R v̄`) are the same and
    // the conjugates.
    let mut twin: smallvec::SmallVec<[bool; 32]> = smallvec::smallvec![false; count];
    for i in 1..count {
        let s = vals[i - 1];
        twin[i] = s.im != 0.0 && vals[i] == s.conj() && is_conj_of(&vecs[i], &vecs[i - 1]);
    }
    for (v, _) in vecs[..count].iter_mut().zip(&twin).filter(|(_, t)| !**t) {
        normalize(v);
    }
    for i in 1..count {
        if twin[i] {
            let (head, tail) = vecs.split_at_mut(i);
            tail[0]
                .iter_mut()
                .zip(&head[i - 1])
                .for_each(|(y, x)| *y = x.conj());
        }
    }
    let mut residuals: smallvec::SmallVec<[f64; 32]> = smallvec::smallvec![0.0; count];
    for i in (0..count).filter(|&i| !twin[i]) {
        let (s, v) = (vals[i], &vecs[i]);
        residuals[i] = if interleaved {
            residual_interleaved(a, a_norm, s, v)
        } else {
            residual_with_norm(a, a_norm, s, v)
        };
    }
    let mut displacements: smallvec::SmallVec<[Vec<c64>; 32]> = smallvec::SmallVec::new();
    for i in 0..count {
        let d = if twin[i] {
            let mut d = pool::spare_buffer();
            d.extend(displacements[i - 1].iter().map(|x| x.conj()));
            residuals[i] = residuals[i - 1];
            d
        } else {
            displacements_of_rows(&rows, &vecs[i])
        };
        displacements.push(d);
    }
    for (i, (&s, displacement)) in vals[..count].iter().zip(displacements).enumerate() {
        let residual = residuals[i];
        worst = worst.max(if residual.is_nan() {
            f64::INFINITY
        } else {
            residual
        });
        let vector = std::mem::take(&mut vecs[i]);
        modes.push(Mode::of_pair(
            info,
            spin_hz,
            scale_hz,
            opts,
            s,
            vector,
            displacement,
            residual,
        ));
    }
    sort_modes(&mut modes);
    pool::recycle_buffer(vals);
    (modes, spectral_radius, worst)
}

/// Modes of a model at coordinates `q` (normally an equilibrium) and spin
/// `spin_hz` (Hz): matrices, state matrix, eigenpairs, whirl.
pub fn modes(
    model: &dyn Model,
    q: &[f64],
    spin_hz: f64,
    params: &[f64],
    opts: &ModeOptions,
) -> Result<Modes, SimError> {
    modes_from(model, q, spin_hz, params, opts, None)
}

/// [`modes`], refining the eigenpairs of `hint` (the modes at a nearby spin)
/// when it can ([`modes_of_state_from`]).
pub fn modes_from(
    model: &dyn Model,
    q: &[f64],
    spin_hz: f64,
    params: &[f64],
    opts: &ModeOptions,
    hint: Option<Hint<'_>>,
) -> Result<Modes, SimError> {
    crate::interrupt::check()?;
    let info = model.info();
    let n = info.n();
    // The matrices and the report, in this thread's buffers (zeroed first).
    crate::with_scratch(&POINT_SCRATCH, |s| {
        let a =
            crate::linear::linearize_into(model, q, spin_hz, params, &opts.linear, &mut s.mats)?;
        let len = info.report_len();
        for (v, len) in [(&mut s.val, len), (&mut s.jac, len * n)] {
            v.clear();
            v.resize(len, 0.0);
        }
        model.report(q, rad(spin_hz), params, &mut s.val, &mut s.jac);
        if let Some(k) = crate::first_non_finite(&s.jac) {
            return Err(SimError::NonFinite {
                spin_hz,
                quantity: format!(
                    "report Jacobian entry ({}, ∂/∂{})",
                    k / n,
                    info.coordinates[k % n]
                ),
            });
        }
        let mass = pool::spare_copy(&s.mats.m);
        // (Built by `state_matrix` just now: interleaved, and checked finite.)
        let a = StateMatrix { a: &a, built: true };
        let mut modes = modes_of_state_owned(info, a, &s.jac, mass, spin_hz, opts, hint)?;
        crate::hysteretic::apply_loss(
            model, q, spin_hz, params, &s.mats, &s.jac, opts, &mut modes,
        )?;
        Ok(modes)
    })
}

/// The buffers of [`modes_from`]: matrices and report.
struct PointScratch {
    mats: Matrices,
    val: Vec<f64>,
    jac: Vec<f64>,
}

impl Default for PointScratch {
    fn default() -> Self {
        PointScratch {
            mats: Matrices::zeros(0),
            val: Vec::new(),
            jac: Vec::new(),
        }
    }
}

thread_local! {
    static POINT_SCRATCH: std::cell::RefCell<PointScratch> = std::cell::RefCell::default();
}

/// Modes at an equilibrium found by [`crate::equilibrium::solve_equilibrium`].
pub fn modes_at(
    model: &dyn Model,
    eq: &Equilibrium,
    params: &[f64],
    opts: &ModeOptions,
) -> Result<Modes, SimError> {
    modes(model, &eq.q, eq.spin_hz, params, opts)
}
