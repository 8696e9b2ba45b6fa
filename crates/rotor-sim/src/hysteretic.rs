//! The exact structural (hysteretic) loss of a potential written with a
//! loss factor (`potential U_el = … loss 1/Q`, docs/physics.md §3).
//!
//! Such a potential's stiffness K_el (its Hessian at the equilibrium) is
//! complex, K_el (1 + iφ sgn f_m), where f_m is the frequency at which the
//! material is deformed: the model frame's own frequency, Im s / 2π (the
//! rotating frame's for a rotating-frame model). The generated matrices hold
//! its viscous equivalent at f_m = ν_s instead, the damping
//! `B1 ∋ −φ K_el / |ω_s|` (0 at rest), which is what the time domain
//! (`simulate`, `statespace`) uses. Here the viscous equivalent is swapped
//! for the exact loss:
//!
//! * in the dynamic stiffness at a real frequency f (the forced response):
//!   `Z(f) + i φK (sgn f − f / |ν_s|)`;
//! * in the modes: the nonlinear eigenproblem
//!   `T(s) v = [s²M − s(C2 + B1) − (A2 + A1) + (i sgn(Im s) − s/|ω_s|) φK] v = 0`,
//!   solved by Newton's method from each eigenpair of the viscous model;
//! * in the thermal noise: the force spectrum `4 k_B T φ K_el / (2π|f|)`.
//!
//! φK is the sum over the lossy potentials ([`crate::Model::loss_terms`]).

use faer::c64;
use nalgebra::DMatrix;

use crate::error::SimError;
use crate::model::Matrices;

/// Most Newton steps per eigenpair.
const MAX_STEPS: usize = 30;

/// `sgn f − f / |ν_s|` (the second term 0 at rest, where the viscous
/// equivalent is off): the factor of `i φK` that turns the viscous
/// equivalent into the hysteretic loss at the real frequency `f_hz`.
pub fn frequency_factor(f_hz: f64, spin_hz: f64) -> f64 {
    sign(f_hz) - f_hz * recip0(spin_hz.abs())
}

/// The sign of a frequency, 0 for 0: the side of the loss's switch.
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Each lossy potential's φ·K_el at `q` into `parts` (`loss.len()` blocks
/// of `n × n`, [`crate::Model::loss_terms`]) and their sum into `sum`;
/// an error naming the entry where the sum is not finite.
pub fn loss_matrices(
    model: &dyn crate::Model,
    q: &[f64],
    spin_hz: f64,
    params: &[f64],
    parts: &mut Vec<f64>,
    sum: &mut Vec<f64>,
) -> Result<(), SimError> {
    let info = model.info();
    let nn = info.n() * info.n();
    parts.clear();
    parts.resize(info.loss.len() * nn, 0.0);
    model.loss_terms(q, crate::omega_of_hz(spin_hz), params, parts);
    sum.clear();
    sum.resize(nn, 0.0);
    for part in parts.chunks(nn.max(1)) {
        sum.iter_mut().zip(part).for_each(|(s, v)| *s += v);
    }
    match crate::first_non_finite(sum) {
        Some(k) => Err(SimError::NonFinite {
            spin_hz,
            quantity: format!("entry {k} of the loss matrix φ·K_el"),
        }),
        None => Ok(()),
    }
}

/// `1/x`, and 0 where x is 0 or not finite (as model files' `recip0`).
fn recip0(x: f64) -> f64 {
    if x != 0.0 && x.is_finite() {
        1.0 / x
    } else {
        0.0
    }
}

/// `T(s)` of the hysteretic problem (row-major `n × n`), with `phi_k` = Σ φK
/// and `side` the sign of the mode's frequency (0 for a real eigenvalue).
fn t_of(m: &Matrices, phi_k: &[f64], s: c64, side: f64, spin_w: f64) -> Vec<c64> {
    let i = c64::new(0.0, 1.0);
    let loss = i * side - s * recip0(spin_w.abs());
    (0..m.m.len())
        .map(|e| s * s * m.m[e] - s * (m.c2[e] + m.b1[e]) - (m.a2[e] + m.a1[e]) + loss * phi_k[e])
        .collect()
}

/// `dT/ds` (row-major `n × n`), away from Im s = 0.
fn dt_of(m: &Matrices, phi_k: &[f64], s: c64, spin_w: f64) -> Vec<c64> {
    let r = recip0(spin_w.abs());
    (0..m.m.len())
        .map(|e| s * (2.0 * m.m[e]) - (m.c2[e] + m.b1[e]) - phi_k[e] * r)
        .collect()
}

/// Solve the complex `n × n` system `a x = b` (row-major `a`); `None` when
/// `a` is singular.
fn solve(n: usize, a: &[c64], b: &[c64]) -> Option<Vec<c64>> {
    let a = DMatrix::from_row_slice(n, n, a);
    let b = nalgebra::DVector::from_column_slice(b);
    a.lu().solve(&b).map(|x| x.as_slice().to_vec())
}

/// `y = a x` for row-major complex `a` (`n × n`).
fn apply(n: usize, a: &[c64], x: &[c64]) -> Vec<c64> {
    (0..n)
        .map(|j| (0..n).map(|k| a[j * n + k] * x[k]).sum())
        .collect()
}

/// The eigenpair of the hysteretic problem nearest `(s0, v0)` (an eigenpair
/// of the viscous model; `v0` the coordinate part of its eigenvector), by
/// Newton's method in the form of nonlinear inverse iteration: solve
/// `T(s) w = T'(s) v`, step `s ← s − (v0ᴴ v)/(v0ᴴ w)`, `v ← w/(v0ᴴ w)`
/// (quadratic for a simple eigenvalue, and well defined for a degenerate
/// one, as an isotropic rotor's at rest). The sign of the loss is the sign
/// of Im s0 (none for a real eigenvalue). Returns `(s, v, residual)`, the
/// residual `‖T(s) v‖ / (τ ‖v‖)`, τ = |s|²‖M‖ + |s|‖C2 + B1‖ + ‖A2 + A1‖ +
/// ‖φK‖(1 + |s|/|ω_s|) (Frobenius norms).
///
/// Errors when the mode's frequency in its frame crosses 0 on the way
/// (where the loss changes sign, the eigenvalue sits on the switch), or
/// when the iteration does not converge.
pub fn refine(
    m: &Matrices,
    phi_k: &[f64],
    spin_hz: f64,
    s0: c64,
    v0: &[c64],
    tol: f64,
) -> Result<(c64, Vec<c64>, f64), SimError> {
    let n = m.n;
    let spin_w = crate::omega_of_hz(spin_hz);
    let side = sign(s0.im);
    let dot0 = |x: &[c64]| -> c64 { v0.iter().zip(x).map(|(a, b)| a.conj() * b).sum() };
    // The size of T(s) by its coefficients (T itself vanishes at an
    // eigenvalue of an isotropic rotor).
    let fro = |x: &mut dyn Iterator<Item = f64>| x.map(|v| v * v).sum::<f64>().sqrt();
    let norms = [
        fro(&mut m.m.iter().copied()),
        fro(&mut m.c2.iter().zip(&m.b1).map(|(a, b)| a + b)),
        fro(&mut m.a2.iter().zip(&m.a1).map(|(a, b)| a + b)),
        fro(&mut phi_k.iter().copied()),
    ];
    let residual = |s: c64, v: &[c64]| {
        let t = t_of(m, phi_k, s, side, spin_w);
        let a = s.norm();
        let tn = a * a * norms[0]
            + a * norms[1]
            + norms[2]
            + norms[3] * (1.0 + a * recip0(spin_w.abs()));
        let vn = v.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
        let r = apply(n, &t, v)
            .iter()
            .map(|z| z.norm_sqr())
            .sum::<f64>()
            .sqrt();
        r / (tn * vn).max(f64::MIN_POSITIVE)
    };
    let (mut s, mut v) = (s0, v0.to_vec());
    let mut r = residual(s, &v);
    for _ in 0..MAX_STEPS {
        if r <= tol {
            return Ok((s, v, r));
        }
        let t = t_of(m, phi_k, s, side, spin_w);
        let rhs = apply(n, &dt_of(m, phi_k, s, spin_w), &v);
        // (Singular: s is an eigenvalue to rounding; the residual says.)
        let Some(w) = solve(n, &t, &rhs) else { break };
        let cw = dot0(&w);
        if cw == c64::new(0.0, 0.0) {
            break;
        }
        s -= dot0(&v) / cw;
        v = w.iter().map(|z| z / cw).collect();
        let crossed = if side == 0.0 {
            s.im != 0.0
        } else {
            s.im == 0.0 || s.im.signum() != side
        };
        if !(s.re.is_finite() && s.im.is_finite()) || crossed {
            return Err(SimError::InvalidArgument(format!(
                "the mode at s = {s0} (ν_s = {} Hz) has its frequency in the model's frame at 0, \
                 where a hysteretic loss changes sign: its eigenvalue sits on the switch",
                crate::Num(spin_hz)
            )));
        }
        r = residual(s, &v);
    }
    if r <= tol.sqrt() {
        return Ok((s, v, r));
    }
    Err(SimError::InvalidArgument(format!(
        "the hysteretic eigenvalue near s = {s0} did not converge at ν_s = {} Hz (residual {r:e})",
        crate::Num(spin_hz)
    )))
}

/// Replace the modes of a model with a loss factor (computed from its
/// viscous equivalent) by the eigenpairs of the hysteretic problem, each by
/// [`refine`] from its viscous eigenpair: eigenvalue, frequencies, whirl and
/// lab weight, eigenvector and displacements, re-sorted as
/// [`crate::modes::Modes::modes`] is. A conjugate pair stays one:
/// the eigenvalue with Im s < 0 is the conjugate of its twin's result.
/// Nothing to do for a model without a loss factor, or with φ = 0.
#[allow(clippy::too_many_arguments)]
pub(crate) fn apply_loss(
    model: &dyn crate::Model,
    q: &[f64],
    spin_hz: f64,
    params: &[f64],
    mats: &Matrices,
    report_jac: &[f64],
    opts: &crate::ModeOptions,
    modes: &mut crate::Modes,
) -> Result<(), SimError> {
    let info = model.info();
    if info.loss.is_empty() {
        return Ok(());
    }
    let (mut parts, mut phi_k) = (Vec::new(), Vec::new());
    loss_matrices(model, q, spin_hz, params, &mut parts, &mut phi_k)?;
    if phi_k.iter().all(|v| *v == 0.0) {
        return Ok(());
    }
    let tol = 64.0 * f64::EPSILON;
    let scale_hz = modes.spectral_radius / std::f64::consts::TAU + spin_hz.abs();
    let start: Vec<c64> = modes.modes.iter().map(|m| m.s).collect();
    let mut done: Vec<Option<(c64, Vec<c64>, f64)>> = vec![None; start.len()];
    for (i, md) in modes.modes.iter().enumerate() {
        if md.s.im < 0.0 && start.iter().any(|s| *s == md.s.conj()) {
            continue; // its twin's conjugate, below
        }
        let v0: Vec<c64> = md.vector.iter().step_by(2).copied().collect();
        done[i] = Some(refine(mats, &phi_k, spin_hz, md.s, &v0, tol)?);
    }
    for i in 0..start.len() {
        if done[i].is_none() {
            let twin = start
                .iter()
                .position(|s| *s == start[i].conj())
                .expect("twin");
            let (s, v, r) = done[twin].clone().expect("twin refined");
            done[i] = Some((s.conj(), v.iter().map(|z| z.conj()).collect(), r));
        }
    }
    let mut worst = 0.0f64;
    for (md, res) in modes.modes.iter_mut().zip(done) {
        let (s, v, residual) = res.expect("every mode refined");
        let mut x: Vec<c64> = v.iter().flat_map(|&z| [z, s * z]).collect();
        crate::modes::normalize(&mut x);
        let displacement = crate::modes::vector_displacements(info, report_jac, &x);
        *md = crate::Mode::of_pair(info, spin_hz, scale_hz, opts, s, x, displacement, residual);
        worst = worst.max(residual);
    }
    modes.worst_residual = modes.worst_residual.max(worst);
    crate::modes::sort_modes(&mut modes.modes);
    Ok(())
}
