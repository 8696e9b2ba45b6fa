//! The entry points of the modal analysis: the modes of a model at a point
//! (matrices, state matrix, eigenpairs), and of a given state matrix, each
//! with or without a continuation hint; which eigen path answers.

use nalgebra::DMatrix;

use super::build::build_modes;
use super::shape::{energy_whitening, vector_len};
use super::{EigenPath, Hint, Mode, ModeOptions, Modes};
use crate::eigen::{EigenWorkspace, check_finite, eigen_faer, eigen_fast_in, eigen_schur};
use crate::equilibrium::Equilibrium;
use crate::error::{SimError, check_len};
use crate::linear::is_interleaved;
use crate::model::{Matrices, Model, ModelInfo};
use crate::omega_of_hz;
use crate::pool;

thread_local! {
    /// The eigen workspace of [`modes_of_state`], reused across the points of a sweep.
    static WORKSPACE: std::cell::RefCell<EigenWorkspace> = std::cell::RefCell::default();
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
    modes_of_state_with_hint(info, a, report_jac, mass, spin_hz, opts, None)
}

/// [`modes_of_state`], first trying to refine the eigenpairs of `hint`
/// (the modes at a nearby spin of the same sweep) by Newton's method
/// ([`crate::refine`]); when that is declined or not accurate enough, the
/// eigenpairs are computed from scratch as in [`modes_of_state`].
pub fn modes_of_state_with_hint(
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

/// [`modes_of_state_with_hint`] with the mass matrix given by value (it becomes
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
        let (vals, vecs) = crate::with_scratch(&WORKSPACE, |ws| eigen_fast_in(ws, a))?;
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

/// Modes of a model at coordinates `q` (normally an equilibrium) and spin
/// `spin_hz` (Hz): matrices, state matrix, eigenpairs, whirl.
pub fn modes(
    model: &dyn Model,
    q: &[f64],
    spin_hz: f64,
    params: &[f64],
    opts: &ModeOptions,
) -> Result<Modes, SimError> {
    modes_with_hint(model, q, spin_hz, params, opts, None)
}

/// [`modes`], refining the eigenpairs of `hint` (the modes at a nearby spin)
/// when it can ([`modes_of_state_with_hint`]).
pub fn modes_with_hint(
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
        model.report(q, omega_of_hz(spin_hz), params, &mut s.val, &mut s.jac);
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

/// The buffers of [`modes_with_hint`]: matrices and report.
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
