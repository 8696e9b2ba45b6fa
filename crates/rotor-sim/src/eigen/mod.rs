//! Eigenvalues and right eigenvectors of small dense real matrices.
//!
//! [`eigen`] takes the paths in turn, each only when the one before it
//! declines or misses the residual tolerance:
//!
//! 1. [`hessenberg`]: balancing, Hessenberg reduction, the double-shift QR
//!    iteration for the eigenvalues and inverse iteration for the vectors
//!    (`O(n²)` per vector; declines eigenvalue clusters);
//! 2. [`eigen_schur`]: the real Schur form and back-substitution;
//! 3. [`eigen_faer`]: faer's `evd_real`.
//!
//! Complex pairs come as `s`, `s̄` with conjugate vectors. [`balance`] and
//! [`eigen_residual`] are shared by the paths and their callers.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{self, ComputeEigenvectors};
use faer::{Mat, Par, c64, diag::Diag};
use nalgebra::DMatrix;

use crate::error::SimError;

pub mod hessenberg;
mod schur;

pub use hessenberg::{CLUSTER_RTOL, EigenWorkspace};
pub use schur::eigen_schur;

/// Eigenvalues and right eigenvectors of a real square matrix: the fast
/// Hessenberg path ([`eigen_fast`]) when it succeeds with every residual
/// `‖A v − s v‖ / (‖A‖_F ‖v‖) ≤ 1e-10`, else the real Schur form
/// ([`eigen_schur`]), else faer's `evd_real` ([`eigen_faer`]) when the QR
/// iteration does not converge (sequentially: callers parallelize over
/// spins).
pub fn eigen(a: &DMatrix<f64>, spin_hz: f64) -> Result<(Vec<c64>, Vec<Vec<c64>>), SimError> {
    check_finite(a, spin_hz)?;
    if let Some((vals, vecs)) = eigen_fast(a) {
        let an = crate::frobenius(a.as_slice());
        if vals
            .iter()
            .zip(&vecs)
            .all(|(s, v)| residual_with_norm(a, an, *s, v) <= 1e-10)
        {
            return Ok((vals, vecs));
        }
    }
    match eigen_schur(a) {
        Some(r) => Ok(r),
        None => eigen_faer(a, spin_hz),
    }
}

/// Eigenpairs by [`hessenberg`]: balancing, Hessenberg reduction,
/// eigenvalues by the double-shift QR iteration, eigenvectors by inverse
/// iteration. `None` when it declines (no convergence, or an eigenvalue
/// cluster that inverse iteration cannot resolve). Complex pairs come as
/// `s`, `s̄` with conjugate vectors, like [`eigen_schur`]. The residuals are
/// the caller's to check.
pub fn eigen_fast(a: &DMatrix<f64>) -> Option<(Vec<c64>, Vec<Vec<c64>>)> {
    eigen_fast_in(&mut EigenWorkspace::new(), a)
}

/// [`eigen_fast`] with the buffers of `ws`.
pub(crate) fn eigen_fast_in(
    ws: &mut EigenWorkspace,
    a: &DMatrix<f64>,
) -> Option<(Vec<c64>, Vec<Vec<c64>>)> {
    let n = a.nrows();
    if !ws.solve(n, |i, j| a[(i, j)]) {
        return None;
    }
    let vecs = ws
        .vectors
        .chunks_exact(n.max(1))
        .map(|v| v.to_vec())
        .collect();
    Some((ws.values.clone(), vecs))
}

/// [`SimError::NonFinite`] naming the first entry of `a` that is not finite.
pub(crate) fn check_finite(a: &DMatrix<f64>, spin_hz: f64) -> Result<(), SimError> {
    let n = a.nrows();
    if let Some(k) = crate::first_non_finite(a.as_slice()) {
        return Err(SimError::NonFinite {
            spin_hz,
            quantity: format!("state matrix entry A[{}, {}]", k % n, k / n),
        });
    }
    Ok(())
}

/// [`eigen`] by faer's `evd_real` of the balanced matrix.
pub fn eigen_faer(a: &DMatrix<f64>, spin_hz: f64) -> Result<(Vec<c64>, Vec<Vec<c64>>), SimError> {
    let n = a.nrows();
    check_finite(a, spin_hz)?;
    let (b, d) = balance(a);
    let fa = Mat::<f64>::from_fn(n, n, |i, j| b[(i, j)]);
    let mut u = Mat::<f64>::zeros(n, n);
    let mut s_re = Diag::<f64>::zeros(n);
    let mut s_im = Diag::<f64>::zeros(n);
    let par = Par::Seq;
    let mut mem = MemBuffer::new(evd::evd_scratch::<f64>(
        n,
        ComputeEigenvectors::No,
        ComputeEigenvectors::Yes,
        par,
        Default::default(),
    ));
    evd::evd_real(
        fa.as_ref(),
        s_re.as_mut(),
        s_im.as_mut(),
        None,
        Some(u.as_mut()),
        par,
        MemStack::new(&mut mem),
        Default::default(),
    )
    .map_err(|_| SimError::EigenFailed { spin_hz })?;
    let re = s_re.column_vector();
    let im = s_im.column_vector();
    let mut vals = Vec::with_capacity(n);
    let mut vecs = Vec::with_capacity(n);
    // Undo the balancing: eigenvectors of A are D times those of D⁻¹AD.
    let u = Mat::<f64>::from_fn(n, n, |i, j| u[(i, j)] * d[i]);
    let mut j = 0;
    while j < n {
        if im[j] == 0.0 || j + 1 == n {
            vals.push(c64::new(re[j], im[j]));
            vecs.push((0..n).map(|i| c64::new(u[(i, j)], 0.0)).collect());
            j += 1;
        } else {
            // A complex pair: columns j, j+1 hold Re v and Im v of s = re + i im.
            vals.push(c64::new(re[j], im[j]));
            vals.push(c64::new(re[j], -im[j]));
            vecs.push((0..n).map(|i| c64::new(u[(i, j)], u[(i, j + 1)])).collect());
            vecs.push(
                (0..n)
                    .map(|i| c64::new(u[(i, j)], -u[(i, j + 1)]))
                    .collect(),
            );
            j += 2;
        }
    }
    Ok((vals, vecs))
}

/// Balance `A` by a diagonal similarity `B = D⁻¹ A D` (`D` powers of 2, so
/// exact) that makes each row and column of similar 1-norm (Parlett–Reinsch,
/// as LAPACK's `gebal` without permutations). Returns `(B, diag D)`.
///
/// Coordinates in very different scales (an azimuth φ at tilt θ ≈ 10⁻⁵, whose
/// rows and columns of `A` scale as 1/θ and θ) otherwise inflate `‖A‖` and the
/// round-off of every eigenvalue; balancing brings `A` back to the scale of
/// regular coordinates.
pub fn balance(a: &DMatrix<f64>) -> (DMatrix<f64>, Vec<f64>) {
    let n = a.nrows();
    let mut b = a.clone();
    let mut d = vec![1.0f64; n];
    // DMatrix is column-major, as the flat version expects.
    hessenberg::balance_flat(n, b.as_mut_slice(), &mut d);
    (b, d)
}

/// `‖A v − s v‖₂ / (‖A‖_F ‖v‖₂)`.
pub fn eigen_residual(a: &DMatrix<f64>, s: c64, v: &[c64]) -> f64 {
    residual_with_norm(a, crate::frobenius(a.as_slice()), s, v)
}

/// [`eigen_residual`] with `‖A‖_F` given.
#[inline(always)]
pub(crate) fn residual_with_norm(a: &DMatrix<f64>, an: f64, s: c64, v: &[c64]) -> f64 {
    // State matrices have even order 2h: known at compile time for h ≤ 8.
    let n = a.nrows();
    if n % 2 == 0 {
        with_size!(n / 2, h => residual_sized(crate::Times::<2, _>(h), a, an, s, v))
    } else {
        residual_sized(n, a, an, s, v)
    }
}

/// [`residual_with_norm`] for `a` of order `n`.
#[inline(always)]
fn residual_sized(n: impl crate::Size, a: &DMatrix<f64>, an: f64, s: c64, v: &[c64]) -> f64 {
    let n = n.get();
    let v = &v[..n];
    // A v by columns of the column-major storage.
    let mut stack = [c64::new(0.0, 0.0); 32];
    let mut heap;
    let acc: &mut [c64] = if n <= stack.len() {
        &mut stack[..n]
    } else {
        heap = vec![c64::new(0.0, 0.0); n];
        &mut heap
    };
    for (i, x) in acc.iter_mut().enumerate() {
        *x = -s * v[i];
    }
    for (col, vk) in a.as_slice().chunks_exact(n.max(1)).zip(v) {
        for (x, aik) in acc.iter_mut().zip(&col[..n]) {
            *x += vk * *aik;
        }
    }
    let num: f64 = acc.iter().map(|x| x.norm_sqr()).sum();
    let vn: f64 = v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
    if an == 0.0 || vn == 0.0 {
        return if num == 0.0 { 0.0 } else { f64::INFINITY };
    }
    num.sqrt() / (an * vn)
}
