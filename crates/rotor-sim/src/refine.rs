//! Eigenpairs by continuation along a sweep: the eigenpairs at the previous
//! spin, refined by Newton's method on the quadratic eigenproblem.
//!
//! The state matrix (interleaved, [`crate::linear::state_matrix`]) has rows
//! `q̇_j = q̇_j` and `q̈ = K q + C q̇` with `K`, `C` (`n × n`) the rows of
//! `M⁻¹[A2 + A1 | C2 + B1]`. Its eigenpairs are `s`, `v = (u_j, s u_j)_j`
//! with `P(s) u = (s² I − s C − K) u = 0`. From a previous eigenpair
//! `(s, u)`, scaled so that its largest entry `u_r = 1`, Newton's method on
//! `F(s, u) = P(s) u` with the unknowns `s` and `u_j` (`j ≠ r`) solves
//! `J δ = −F`, `J = P(s)` with column `r` replaced by `P'(s) u = (2s I − C) u`:
//! an `n × n` complex solve (n = 6 for GGG) instead of a `2n × 2n` QR
//! iteration. The start is the previous eigenpair, extrapolated linearly
//! from the one before when that one is unambiguous. It stops when a step
//! was below `1e-12` (relative), or, from the second step on, once the steps
//! contract quadratically (`δ_k / δ_{k−1} ≤ 0.1`), when `θ = δ_k / δ_{k−1}²`
//! predicts a next step `θ δ_k² ≤ 1e-15`: the result is then at rounding
//! level.
//!
//! The refinement is accepted only as a whole ([`refine`] returns `None`
//! otherwise, and the caller runs the QR path):
//! * every eigenpair converged within [`MAX_ITER`] steps;
//! * complex eigenvalues stayed complex (`|Im s| > CLUSTER_RTOL ρ`), so a pair
//!   that has just become two real eigenvalues is not followed on one of them;
//! * the 2n eigenvalues (with conjugates) are pairwise separated by more than
//!   [`crate::hessenberg::CLUSTER_RTOL`]` · ρ`: two starts that converged to
//!   the same eigenvalue would leave another one missing;
//! * their sum equals `trace A` to `1e-10 · 2n · ρ`.
//!
//! Distinct roots of `det P(s)`, 2n of them, are all the eigenvalues. The
//! caller also checks every eigenpair's residual `‖A v − s v‖`.

use faer::c64;
use nalgebra::DMatrix;

use crate::hessenberg::CLUSTER_RTOL;

/// Most Newton steps per eigenpair.
pub const MAX_ITER: usize = 12;

/// Stop after a step `|δs| ≤ STEP_FLOOR (|s| + 10⁻³ ρ)` and
/// `max |δu| ≤ STEP_FLOOR` (rounding level of these relative steps).
const STEP_FLOOR: f64 = 1e-12;

/// Eigenpairs at one point of a sweep: eigenvalues and interleaved state
/// vectors (as [`crate::modes::Mode::vector`]).
#[derive(Debug, Clone, Copy)]
pub struct Pairs<'a> {
    /// Eigenvalues.
    pub values: &'a [c64],
    /// Right eigenvectors, one per eigenvalue.
    pub vectors: &'a [&'a [c64]],
}

/// Refine the eigenpairs `prev` of a nearby state matrix to eigenpairs of
/// `a`. With `before = Some((pairs, ratio))`, the eigenpairs one point
/// further back and `ratio = (ν − ν_prev)/(ν_prev − ν_before)`, each start is
/// extrapolated linearly (where the eigenvalue's predecessor is
/// unambiguous). Complex pairs come as `s`, `s̄` with conjugate vectors.
/// `None` when `a` is not an interleaved state matrix or any acceptance test
/// of the module docs fails.
pub fn refine(
    a: &DMatrix<f64>,
    prev: Pairs<'_>,
    before: Option<(Pairs<'_>, f64)>,
) -> Option<(Vec<c64>, Vec<Vec<c64>>)> {
    let (prev_values, prev_vectors) = (prev.values, prev.vectors);
    let n2 = a.nrows();
    if n2 % 2 != 0 || a.ncols() != n2 || prev_values.len() != n2 || prev_vectors.len() != n2 {
        return None;
    }
    let n = n2 / 2;
    // The structure: row 2j is e_{2j+1}.
    for j in 0..n {
        for c in 0..n2 {
            let want = if c == 2 * j + 1 { 1.0 } else { 0.0 };
            if a[(2 * j, c)] != want {
                return None;
            }
        }
    }
    let kk: Vec<f64> = (0..n * n)
        .map(|e| a[(2 * (e / n) + 1, 2 * (e % n))])
        .collect();
    let cc: Vec<f64> = (0..n * n)
        .map(|e| a[(2 * (e / n) + 1, 2 * (e % n) + 1)])
        .collect();
    let rho_prev = prev_values.iter().fold(0.0f64, |m, s| m.max(s.norm()));
    let mut solver = Newton::new(n);
    let mut vals = Vec::with_capacity(n2);
    let mut vecs = Vec::with_capacity(n2);
    for (s0, v0) in prev_values.iter().zip(prev_vectors) {
        if s0.im < 0.0 {
            continue; // the conjugate of another one
        }
        if v0.len() != n2 {
            return None;
        }
        let u0: Vec<c64> = v0.iter().step_by(2).cloned().collect();
        let (s_start, u_start) = match before {
            Some((b, ratio)) => predict(*s0, &u0, b, ratio).unwrap_or((*s0, u0)),
            None => (*s0, u0),
        };
        let (s, u) = solver.solve(&kk, &cc, s_start, &u_start, rho_prev)?;
        let v: Vec<c64> = u.iter().flat_map(|x| [*x, s * x]).collect();
        if s0.im > 0.0 {
            let conj: Vec<c64> = v.iter().map(|x| x.conj()).collect();
            vals.push(s);
            vals.push(s.conj());
            vecs.push(v);
            vecs.push(conj);
        } else {
            vals.push(s);
            vecs.push(v);
        }
    }
    if vals.len() != n2 {
        return None;
    }
    let rho = vals.iter().fold(0.0f64, |m, s| m.max(s.norm()));
    let gap = CLUSTER_RTOL * rho;
    for (i, si) in vals.iter().enumerate() {
        if si.im != 0.0 && si.im.abs() <= gap {
            return None;
        }
        for sj in &vals[i + 1..] {
            let conj_pair = si.im != 0.0 && *sj == si.conj();
            if !conj_pair && (si - sj).norm() <= gap {
                return None;
            }
        }
    }
    let trace: f64 = (0..n).map(|j| cc[j * n + j]).sum();
    let sum: f64 = vals.iter().map(|s| s.re).sum();
    let trace_ok = (sum - trace).abs() <= 1e-10 * n2 as f64 * rho.max(f64::MIN_POSITIVE);
    if !trace_ok {
        return None;
    }
    Some((vals, vecs))
}

/// Linear extrapolation of the eigenpair `(s1, u1)` from its predecessor in
/// `before` (the eigenvalue nearest `s1`, if it is at most a quarter of the
/// distance to the next nearest, with the same sign of `Im s`):
/// `s1 + ratio (s1 − s0)`, and the same for `u` with both scaled so that
/// `u1`'s largest entry is 1. `None` when ambiguous.
fn predict(s1: c64, u1: &[c64], before: Pairs<'_>, ratio: f64) -> Option<(c64, Vec<c64>)> {
    if !(ratio.is_finite() && ratio > 0.0 && ratio <= 4.0) {
        return None;
    }
    let (mut best, mut d1, mut d2) = (usize::MAX, f64::INFINITY, f64::INFINITY);
    for (j, s0) in before.values.iter().enumerate() {
        let d = (s0 - s1).norm_sqr();
        if d < d1 {
            d2 = d1;
            d1 = d;
            best = j;
        } else if d < d2 {
            d2 = d;
        }
    }
    if best == usize::MAX || d1 > d2 / 16.0 {
        return None;
    }
    let s0 = before.values[best];
    if (s0.im > 0.0) != (s1.im > 0.0) || (s0.im == 0.0) != (s1.im == 0.0) {
        return None;
    }
    let v0 = before.vectors[best];
    if v0.len() != 2 * u1.len() {
        return None;
    }
    let r = (0..u1.len()).max_by(|&i, &j| u1[i].norm_sqr().total_cmp(&u1[j].norm_sqr()))?;
    let (a1, a0) = (u1[r], v0[2 * r]);
    if a1.norm_sqr() == 0.0 || a0.norm_sqr() == 0.0 {
        return None;
    }
    let (k1, k0) = (a1.inv(), a0.inv());
    let u: Vec<c64> = u1
        .iter()
        .zip(v0.iter().step_by(2))
        .map(|(x1, x0)| {
            let (x1, x0) = (x1 * k1, x0 * k0);
            x1 + (x1 - x0) * ratio
        })
        .collect();
    let s = s1 + (s1 - s0) * ratio;
    (s.re.is_finite() && s.im.is_finite() && u.iter().all(|x| x.re.is_finite() && x.im.is_finite()))
        .then_some((s, u))
}

/// Newton iteration buffers for one `n`.
struct Newton {
    n: usize,
    jac: Vec<c64>,
    rhs: Vec<c64>,
}

impl Newton {
    fn new(n: usize) -> Self {
        let z = c64::new(0.0, 0.0);
        Newton {
            n,
            jac: vec![z; n * n],
            rhs: vec![z; n],
        }
    }

    /// Newton on `P(s) u = 0` from `(s, u)` (see the module docs).
    fn solve(
        &mut self,
        kk: &[f64],
        cc: &[f64],
        s0: c64,
        u0: &[c64],
        rho: f64,
    ) -> Option<(c64, Vec<c64>)> {
        let n = self.n;
        // Normalize: the largest entry becomes 1.
        let r = (0..n).max_by(|&i, &j| u0[i].norm_sqr().total_cmp(&u0[j].norm_sqr()))?;
        if u0[r].norm_sqr() == 0.0 {
            return None;
        }
        let scale = u0[r].inv();
        let mut u: Vec<c64> = u0.iter().map(|x| x * scale).collect();
        u[r] = c64::new(1.0, 0.0);
        let mut s = s0;
        let mut last_step = f64::INFINITY;
        for _ in 0..MAX_ITER {
            let s2 = s * s;
            // J = P(s) (row-major), F = P(s) u, column r of J = (2s I − C) u.
            for i in 0..n {
                let mut f = c64::new(0.0, 0.0);
                let mut dp = c64::new(0.0, 0.0);
                for j in 0..n {
                    let (k, c) = (kk[i * n + j], cc[i * n + j]);
                    let mut p = -(s * c) - k;
                    let mut d = c64::new(-c, 0.0);
                    if i == j {
                        p += s2;
                        d += 2.0 * s;
                    }
                    self.jac[i * n + j] = p;
                    f += p * u[j];
                    dp += d * u[j];
                }
                self.jac[i * n + r] = dp;
                self.rhs[i] = -f;
            }
            if !solve_in_place(n, &mut self.jac, &mut self.rhs) {
                return None;
            }
            let ds = self.rhs[r];
            let mut du = 0.0f64;
            for (j, (uj, dj)) in u.iter_mut().zip(&self.rhs).enumerate() {
                if j != r {
                    *uj += dj;
                    du = du.max(dj.norm_sqr());
                }
            }
            s += ds;
            if !(s.re.is_finite() && s.im.is_finite()) {
                return None;
            }
            if s0.im == 0.0 {
                s.im = 0.0; // a real eigenvalue stays real (its vector too)
            }
            // The step, relative. Converged when it is at rounding level, or
            // in the quadratic regime (the steps contract by q ≤ 0.1) when
            // the contraction θ = step / last_step² predicts a next step
            // θ step² ≤ 1e-15. Near a double root Newton converges only
            // linearly (q ≈ ½), and a small step alone would stop it early.
            let step = (ds.norm() / (s.norm() + 1e-3 * rho)).max(du.sqrt());
            let q = step / last_step;
            let theta = step / (last_step * last_step);
            let quadratic = last_step.is_finite() && q <= 0.1 && step <= 1e-5;
            if step <= STEP_FLOOR || (quadratic && theta * step * step <= 1e-15) {
                return Some((s, u));
            }
            last_step = step;
        }
        None
    }
}

/// Solve `A x = b` in place (`A` row-major `n × n`, destroyed; `b` becomes
/// `x`) by Gaussian elimination with partial pivoting. `false` if a pivot
/// vanishes or the result is not finite.
fn solve_in_place(n: usize, a: &mut [c64], b: &mut [c64]) -> bool {
    for k in 0..n {
        let p = (k..n).max_by(|&i, &j| a[i * n + k].norm_sqr().total_cmp(&a[j * n + k].norm_sqr()));
        let Some(p) = p else { return false };
        if a[p * n + k].norm_sqr() == 0.0 {
            return false;
        }
        if p != k {
            for j in k..n {
                a.swap(k * n + j, p * n + j);
            }
            b.swap(k, p);
        }
        let inv = a[k * n + k].inv();
        for i in k + 1..n {
            let f = a[i * n + k] * inv;
            if f.norm_sqr() != 0.0 {
                for j in k + 1..n {
                    let akj = a[k * n + j];
                    a[i * n + j] -= f * akj;
                }
                let bk = b[k];
                b[i] -= f * bk;
            }
        }
    }
    for i in (0..n).rev() {
        let mut acc = b[i];
        for j in i + 1..n {
            acc -= a[i * n + j] * b[j];
        }
        b[i] = acc / a[i * n + i];
    }
    b.iter().all(|x| x.re.is_finite() && x.im.is_finite())
}
