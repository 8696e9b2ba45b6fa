//! Parameter sensitivities of the modes: how fast each eigenvalue moves
//! with each free parameter, the shift of the equilibrium included
//! (docs/physics.md §10).
//!
//! At a fixed spin, the equilibrium `q⁰(p)` solves `r(q⁰, p) = 0`, so by the
//! implicit function theorem `∂q⁰/∂p_j = −J⁻¹ ∂r/∂p_j` with `J = ∂r/∂q`.
//! Each matrix then changes along `(δq, δp) = (∂q⁰/∂p_j, e_j)` by the
//! model's [`Model::matrices_tangent`]. A mode `s` with right and left
//! vectors `v`, `w` of the quadratic pencil `P(s) = s² M − s G − K`
//! (`G = C2 + B1`, `K = A2 + A1`; `P(s) v = 0`, `wᵀ P(s) = 0`) moves, to
//! first order, by
//!
//! `∂s/∂p_j = −wᵀ (s² δM − s δG − δK) v / wᵀ P′(s) v`,  `P′(s) = 2 s M − G`.
//!
//! The denominator vanishes when the mode is defective (two eigenvalues
//! coalesce: an instability edge of the flutter kind); there `s` is not
//! differentiable and its sensitivities are NaN, flagged per mode.

use faer::c64;

use crate::dense::{lu_factor, lu_solve};
use crate::error::check_len;
use crate::{Matrices, Model, Modes, SimError, omega_of_hz};

/// The sensitivities of all modes at one spin.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensitivities {
    /// The parameters differentiated by, as indices into the model's
    /// parameters, in the order asked.
    pub params: Vec<usize>,
    /// `∂q⁰/∂p_j` for each parameter asked (one vector of `n` per parameter).
    pub equilibrium: Vec<Vec<f64>>,
    /// One entry per mode, in the order of [`Modes::modes`].
    pub modes: Vec<ModeSensitivity>,
}

/// How one mode moves with the parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeSensitivity {
    /// The eigenvalue `s` (1/s, rotating frame), refined on the pencil (it
    /// agrees with the mode's to the accuracy of the state matrix's
    /// eigenvalues).
    pub s: c64,
    /// `∂s/∂p_j` (1/s per unit of `p_j`) for each parameter asked: its real
    /// part moves the growth rate, its imaginary part / 2π the frequency (Hz).
    pub ds: Vec<c64>,
    /// Whether the mode is defective (coalescing with another): then `ds` is
    /// NaN, since `s` has no derivative there.
    pub defective: bool,
}

impl ModeSensitivity {
    /// `∂ν/∂p_j` (Hz per unit of `p_j`): the frequency's sensitivity, the
    /// same in the rotating and the non-rotating frame at a fixed spin.
    pub fn d_freq_hz(&self, j: usize) -> f64 {
        self.ds[j].im / std::f64::consts::TAU
    }

    /// `∂(Re s)/∂p_j` (1/s per unit of `p_j`).
    pub fn d_re(&self, j: usize) -> f64 {
        self.ds[j].re
    }
}

/// A mode counts as defective when `|wᵀ P′(s) v|` is below this fraction of
/// `Σ |w_i| |P′(s)_ij| |v_j|`: its condition number is above `1/√ε`. Two
/// eigenvalues that nearly coalesce split by `√δ` under a perturbation `δ`,
/// so at rounding's `δ ~ ε` their first-order change is rounding-dominated
/// (and grows without bound as they meet): it is not reported.
const DEFECTIVE_RTOL: f64 = 1.4901161193847656e-8;

/// The sensitivities of `modes` (computed at the equilibrium `q0`, spin
/// `spin_hz`, parameters `p`) to the parameters `params` (indices).
///
/// Errors when the equilibrium Jacobian is singular (the equilibrium does not
/// move smoothly with the parameters there) or the model returns a
/// non-finite number.
pub fn sensitivities(
    model: &dyn Model,
    q0: &[f64],
    spin_hz: f64,
    p: &[f64],
    modes: &Modes,
    params: &[usize],
) -> Result<Sensitivities, SimError> {
    let info = model.info();
    if !info.loss.is_empty() {
        return Err(SimError::InvalidArgument(format!(
            "model {} has a structural loss ({}): its modes solve a nonlinear eigenproblem, \
             and these first-order sensitivities are those of a linear one; write the loss as \
             a viscous `dissipation` to take them",
            info.name,
            info.loss.join(", ")
        )));
    }
    let (n, np) = (info.n(), info.params.len());
    check_len("equilibrium", &info.name, n, q0.len())?;
    check_len("parameter vector", &info.name, np, p.len())?;
    if let Some(&bad) = params.iter().find(|&&j| j >= np) {
        return Err(SimError::InvalidArgument(format!(
            "parameter index {bad} is out of range: model `{}` has {np} parameters",
            info.name
        )));
    }
    let omega = omega_of_hz(spin_hz);
    let equilibrium = equilibrium_shift(model, q0, spin_hz, p, params)?;
    let mut mats = Matrices::zeros(n);
    model.matrices(q0, omega, p, &mut mats);
    let mut pencils: Vec<Pencil> = modes
        .modes
        .iter()
        .map(|m| Pencil::new(&mats, m.s))
        .collect();
    mark_partners_defective(&mut pencils);
    let mut ds = vec![Vec::with_capacity(params.len()); pencils.len()];
    let (mut dmats, mut dp) = (Matrices::zeros(n), vec![0.0; np]);
    for (&j, dq) in params.iter().zip(&equilibrium) {
        dp[j] = 1.0;
        model.matrices_tangent(q0, omega, p, dq, &dp, &mut dmats);
        dp[j] = 0.0;
        for (pencil, out) in pencils.iter().zip(&mut ds) {
            out.push(pencil.derivative(&dmats));
        }
    }
    let modes: Vec<ModeSensitivity> = pencils
        .iter()
        .zip(ds)
        .map(|(pencil, ds)| ModeSensitivity {
            s: pencil.s,
            defective: pencil.defective,
            ds,
        })
        .collect();
    let finite = |z: &c64| z.re.is_finite() && z.im.is_finite();
    if let Some((k, _)) = modes
        .iter()
        .enumerate()
        .find(|(_, m)| !m.defective && !m.ds.iter().all(finite))
    {
        return Err(SimError::NonFinite {
            spin_hz,
            quantity: format!("sensitivity of mode {}", k + 1),
        });
    }
    Ok(Sensitivities {
        params: params.to_vec(),
        equilibrium,
        modes,
    })
}

/// `∂q⁰/∂p_j = −J⁻¹ ∂r/∂p_j` for each parameter `j` of `params`.
fn equilibrium_shift(
    model: &dyn Model,
    q0: &[f64],
    spin_hz: f64,
    p: &[f64],
    params: &[usize],
) -> Result<Vec<Vec<f64>>, SimError> {
    let (n, np) = (q0.len(), p.len());
    let omega = omega_of_hz(spin_hz);
    let (mut r, mut jac, mut rp) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; n * np]);
    model.residual(q0, omega, p, &mut r, &mut jac);
    model.residual_params(q0, omega, p, &mut rp);
    let mut piv = vec![0; n];
    let scale = jac.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if !lu_factor(n, &mut jac, &mut piv) || diagonal_min(n, &jac) <= 1e-14 * scale {
        return Err(SimError::NotDifferentiable {
            spin_hz,
            reason: "the equilibrium Jacobian ∂r/∂q is singular (a critical speed), so the \
                     equilibrium does not move smoothly with the parameters; choose a spin \
                     away from it"
                .into(),
        });
    }
    let mut shifts = Vec::with_capacity(params.len());
    for &j in params {
        let mut b: Vec<f64> = (0..n).map(|i| -rp[i * np + j]).collect();
        lu_solve(n, &jac, &piv, &mut b, 1);
        shifts.push(b);
    }
    Ok(shifts)
}

/// The smallest `|U_ii|` of an LU factorization.
fn diagonal_min(n: usize, lu: &[f64]) -> f64 {
    (0..n).fold(f64::INFINITY, |m, i| m.min(lu[i * n + i].abs()))
}

/// One mode's pencil at its eigenvalue: the right and left vectors and the
/// denominator `wᵀ P′(s) v` of the first-order perturbation.
struct Pencil {
    s: c64,
    v: Vec<c64>,
    w: Vec<c64>,
    denominator: c64,
    defective: bool,
}

/// Eigenvalues closer than this fraction of the spectral radius count as
/// one coalescing pair ([`mark_partners_defective`]).
const PAIR_RTOL: f64 = 1e-6;

/// Two eigenvalues coalesce together: the nearest partner of a defective
/// eigenvalue, when it is within [`PAIR_RTOL`] of the spectral radius, is
/// defective too, though rounding may leave its own condition just under
/// the bound.
fn mark_partners_defective(pencils: &mut [Pencil]) {
    let radius = pencils.iter().fold(0.0f64, |m, p| m.max(p.s.norm()));
    let flagged: Vec<usize> = (0..pencils.len())
        .filter(|&k| pencils[k].defective)
        .collect();
    for k in flagged {
        let nearest = (0..pencils.len()).filter(|&j| j != k).min_by(|&a, &b| {
            (pencils[a].s - pencils[k].s)
                .norm()
                .total_cmp(&(pencils[b].s - pencils[k].s).norm())
        });
        if let Some(j) = nearest {
            if (pencils[j].s - pencils[k].s).norm() <= PAIR_RTOL * radius {
                pencils[j].defective = true;
            }
        }
    }
}

/// Rayleigh-quotient steps that refine an eigenvalue on the pencil itself.
const REFINE_STEPS: usize = 3;

impl Pencil {
    /// From the matrices and an eigenvalue of the state matrix. The state
    /// matrix's eigenvalue is accurate to rounding of its norm, which for
    /// coordinates of very different scales is far more than rounding of
    /// `s`: it is refined first by Rayleigh-quotient steps on the
    /// equilibrated pencil (`s ← s − wᵀ P(s) v / wᵀ P′(s) v`, each `v`, `w`
    /// by inverse iteration at the current `s`).
    fn new(m: &Matrices, s0: c64) -> Self {
        let n = m.n;
        let mut s = s0;
        for _ in 0..REFINE_STEPS {
            let (v, w) = null_vectors(m, s);
            let step =
                -bilinear(n, &w, &pencil(m, s), &v) / bilinear(n, &w, &pencil_derivative(m, s), &v);
            if !(step.re.is_finite() && step.im.is_finite()) {
                break;
            }
            s += step;
            if step.norm() <= 4.0 * f64::EPSILON * s.norm() {
                break;
            }
        }
        let (v, w) = null_vectors(m, s);
        let dp = pencil_derivative(m, s);
        let denominator = bilinear(n, &w, &dp, &v);
        // Componentwise, so that the test does not depend on the scales of
        // the coordinates.
        let mut bound = 0.0;
        for i in 0..n {
            for j in 0..n {
                bound += w[i].norm() * dp[i * n + j].norm() * v[j].norm();
            }
        }
        let size = denominator.norm();
        let defective = size.is_nan() || size <= DEFECTIVE_RTOL * bound;
        Pencil {
            s,
            v,
            w,
            denominator,
            defective,
        }
    }

    /// `∂s` for the matrix changes `d`.
    fn derivative(&self, d: &Matrices) -> c64 {
        if self.defective {
            return c64::new(f64::NAN, f64::NAN);
        }
        // The pencil is linear in the matrices: its change is the pencil of
        // the matrices' changes, at the same s.
        -bilinear(d.n, &self.w, &pencil(d, self.s), &self.v) / self.denominator
    }
}

/// `P(s) = s² M − s G − K`, row-major.
fn pencil(m: &Matrices, s: c64) -> Vec<c64> {
    let s2 = s * s;
    (0..m.n * m.n)
        .map(|i| s2 * m.m[i] - s * (m.c2[i] + m.b1[i]) - c64::new(m.a2[i] + m.a1[i], 0.0))
        .collect()
}

/// `P′(s) = 2 s M − G`, row-major.
fn pencil_derivative(m: &Matrices, s: c64) -> Vec<c64> {
    (0..m.n * m.n)
        .map(|i| 2.0 * s * m.m[i] - c64::new(m.c2[i] + m.b1[i], 0.0))
        .collect()
}

/// `wᵀ A v`.
fn bilinear(n: usize, w: &[c64], a: &[c64], v: &[c64]) -> c64 {
    let mut sum = c64::new(0.0, 0.0);
    for i in 0..n {
        let mut row = c64::new(0.0, 0.0);
        for j in 0..n {
            row += a[i * n + j] * v[j];
        }
        sum += w[i] * row;
    }
    sum
}

/// The right and left null vectors `v`, `w` of `P(s)` (`P(s) v = 0`,
/// `wᵀ P(s) = 0`) by inverse iteration: `P(s)` is singular up to rounding at
/// an eigenvalue, so two solves from a generic start leave the null
/// direction. The pencil is equilibrated first (`D P D`, `D` from its row and
/// column sizes), so that coordinates of very different scales do not limit
/// the vectors' accuracy.
fn null_vectors(m: &Matrices, s: c64) -> (Vec<c64>, Vec<c64>) {
    let n = m.n;
    let p = pencil(m, s);
    let d: Vec<f64> = (0..n)
        .map(|i| {
            let row = (0..n).fold(0.0f64, |a, j| a.max(p[i * n + j].norm()));
            let col = (0..n).fold(0.0f64, |a, j| a.max(p[j * n + i].norm()));
            let size = (row * col).sqrt().sqrt();
            if size > 0.0 && size.is_finite() {
                1.0 / size
            } else {
                1.0
            }
        })
        .collect();
    let scaled: Vec<c64> = (0..n * n).map(|k| p[k] * (d[k / n] * d[k % n])).collect();
    let transposed: Vec<c64> = (0..n * n).map(|k| scaled[(k % n) * n + k / n]).collect();
    let unscale = |y: Vec<c64>| -> Vec<c64> {
        let v: Vec<c64> = y.iter().zip(&d).map(|(z, di)| z * di).collect();
        let norm = v.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
        v.into_iter().map(|z| z / norm).collect()
    };
    (
        unscale(inverse_iteration(n, scaled)),
        unscale(inverse_iteration(n, transposed)),
    )
}

/// The null vector of the (nearly singular) `n × n` matrix `a` by two steps
/// of inverse iteration from a generic start.
fn inverse_iteration(n: usize, original: Vec<c64>) -> Vec<c64> {
    let scale = original.iter().fold(0.0f64, |m, z| m.max(z.norm()));
    let tiny = f64::EPSILON * scale.max(f64::MIN_POSITIVE);
    let mut piv = vec![0; n];
    let mut a = original.clone();
    if !lu_factor(n, &mut a, &mut piv) {
        // An exactly zero pivot stopped the factorization: perturb the
        // diagonal by rounding (the null vector is unchanged to that order)
        // and factor again.
        a = original;
        for i in 0..n {
            a[i * n + i] += tiny;
        }
        if !lu_factor(n, &mut a, &mut piv) {
            return vec![c64::new(f64::NAN, f64::NAN); n];
        }
    }
    for i in 0..n {
        if a[i * n + i].norm() < tiny {
            a[i * n + i] = c64::new(tiny, 0.0);
        }
    }
    let mut x: Vec<c64> = (0..n)
        .map(|i| c64::new(1.0 + 0.1 * i as f64, 0.3 - 0.05 * i as f64))
        .collect();
    for _ in 0..2 {
        lu_solve(n, &a, &piv, &mut x, 1);
        let norm = x.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
        for z in &mut x {
            *z /= norm;
        }
    }
    x
}
