//! Dense kernels on small row-major buffers: LU (real or complex, whole or
//! step by step), Cholesky, triangular solves.
//!
//! Matrices are flat row-major slices, entry `(i, j)` of an `n × n` matrix
//! at `i n + j`; right-hand sides are `n × w` blocks, row-major. The kernels
//! are `#[inline(always)]`: a caller that knows `n` at compile time (a
//! [`crate::Fixed`] size) gets their loops unrolled.

use std::ops::{Mul, SubAssign};

use faer::c64;

/// The entries the LU kernels work on: `f64` and `c64`.
pub(crate) trait Scalar: Copy + PartialEq + Mul<Output = Self> + SubAssign {
    /// Zero.
    const ZERO: Self;
    /// The size used to choose a pivot.
    fn magnitude(self) -> f64;
    /// `1 / x`.
    fn recip(self) -> Self;
}

impl Scalar for f64 {
    const ZERO: Self = 0.0;
    #[inline(always)]
    fn magnitude(self) -> f64 {
        self.abs()
    }
    #[inline(always)]
    fn recip(self) -> Self {
        1.0 / self
    }
}

impl Scalar for c64 {
    const ZERO: Self = c64::new(0.0, 0.0);
    /// `|re| + |im|`, as LAPACK's zgetrf chooses complex pivots: no square
    /// root, and within a factor √2 of `|z|`.
    #[inline(always)]
    fn magnitude(self) -> f64 {
        self.re.abs() + self.im.abs()
    }
    #[inline(always)]
    fn recip(self) -> Self {
        self.inv()
    }
}

/// LU factorization with partial pivoting of the `n × n` matrix `a`, in
/// place: `U` on and above the diagonal, the multipliers of `L` (unit
/// diagonal) below it, each left in the row it eliminated (rows are swapped
/// only from the pivot column on); `piv[k]` is the row swapped with row `k`
/// at step `k`. The pivot is the largest `|a_ik|`, the last of equal ones.
/// `false` when a pivot is zero.
#[inline(always)]
pub(crate) fn lu_factor<T: Scalar>(n: usize, a: &mut [T], piv: &mut [usize]) -> bool {
    (0..n).all(|k| lu_factor_step(n, n, a, piv, k))
}

/// Step `k` of [`lu_factor`] on the leading `n × n` block of `a`, whose rows
/// are `ld ≥ n` entries apart: steps `0, 1, …, n − 1` in turn factor it. A
/// caller with several matrices can take the steps of all of them in
/// lockstep, so that their dependency chains overlap.
#[inline(always)]
pub(crate) fn lu_factor_step<T: Scalar>(
    n: usize,
    ld: usize,
    a: &mut [T],
    piv: &mut [usize],
    k: usize,
) -> bool {
    let (a, piv) = (&mut a[..(n - 1) * ld + n], &mut piv[..n]);
    let (mut p, mut best) = (k, a[k * ld + k].magnitude());
    for i in k + 1..n {
        let v = a[i * ld + k].magnitude();
        if v.total_cmp(&best).is_ge() {
            (p, best) = (i, v);
        }
    }
    if a[p * ld + k] == T::ZERO {
        return false;
    }
    piv[k] = p;
    if p != k {
        for j in k..n {
            a.swap(k * ld + j, p * ld + j);
        }
    }
    let inv = a[k * ld + k].recip();
    for i in k + 1..n {
        let f = a[i * ld + k] * inv;
        a[i * ld + k] = f;
        for j in k + 1..n {
            let u = a[k * ld + j];
            a[i * ld + j] -= f * u;
        }
    }
    true
}

/// Solve `A X = B` in place for the `n × w` block `b`, with the factors of
/// [`lu_factor`]: the row swaps and eliminations in the order they were
/// made, then back substitution.
#[inline(always)]
pub(crate) fn lu_solve<T: Scalar + std::ops::DivAssign>(
    n: usize,
    a: &[T],
    piv: &[usize],
    b: &mut [T],
    w: usize,
) {
    for k in 0..n {
        lu_forward_step(n, n, a, piv, b, w, k);
    }
    for i in (0..n).rev() {
        lu_back_step(n, n, a, b, w, i);
    }
}

/// Step `k` of the forward substitution of [`lu_solve`] (rows of `a` `ld`
/// apart, as in [`lu_factor_step`]): steps `0, …, n − 1`, then those of
/// [`lu_back_step`].
#[inline(always)]
pub(crate) fn lu_forward_step<T: Scalar>(
    n: usize,
    ld: usize,
    a: &[T],
    piv: &[usize],
    b: &mut [T],
    w: usize,
    k: usize,
) {
    let (a, b) = (&a[..(n - 1) * ld + n], &mut b[..n * w]);
    if piv[k] != k {
        for c in 0..w {
            b.swap(k * w + c, piv[k] * w + c);
        }
    }
    for i in k + 1..n {
        let f = a[i * ld + k];
        for c in 0..w {
            let v = b[k * w + c];
            b[i * w + c] -= f * v;
        }
    }
}

/// Step `i` of the back substitution of [`lu_solve`]: steps `n − 1, …, 0`.
#[inline(always)]
pub(crate) fn lu_back_step<T: Scalar + std::ops::DivAssign>(
    n: usize,
    ld: usize,
    a: &[T],
    b: &mut [T],
    w: usize,
    i: usize,
) {
    let (a, b) = (&a[..(n - 1) * ld + n], &mut b[..n * w]);
    for j in i + 1..n {
        let f = a[i * ld + j];
        for c in 0..w {
            let v = b[j * w + c];
            b[i * w + c] -= f * v;
        }
    }
    let d = a[i * ld + i];
    for c in 0..w {
        b[i * w + c] /= d;
    }
}

/// In-place Cholesky `A = L Lᵀ` of the lower triangle of the `n × n` `a`
/// (the strict upper triangle is ignored and left as it is). `false` when
/// `A` is not (numerically) positive definite.
#[inline(always)]
pub(crate) fn cholesky(n: usize, a: &mut [f64]) -> bool {
    let a = &mut a[..n * n];
    for j in 0..n {
        let mut djj = a[j * n + j];
        for k in 0..j {
            djj -= a[j * n + k] * a[j * n + k];
        }
        if !(djj > 0.0 && djj.is_finite()) {
            return false;
        }
        let ljj = djj.sqrt();
        a[j * n + j] = ljj;
        for i in j + 1..n {
            let mut v = a[i * n + j];
            for k in 0..j {
                v -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = v / ljj;
        }
    }
    true
}

/// The Cholesky factor `L` of the symmetrized `(M + Mᵀ)/2` of the `n × n`
/// `m` into `l` (resized; lower triangle, zeros above). `false` when `m` is
/// not `n × n` (`n > 0`) or not positive definite.
pub(crate) fn cholesky_symmetrized(n: usize, m: &[f64], l: &mut Vec<f64>) -> bool {
    if n == 0 || m.len() != n * n {
        return false;
    }
    l.clear();
    l.resize(n * n, 0.0);
    for i in 0..n {
        for j in 0..=i {
            l[i * n + j] = 0.5 * (m[i * n + j] + m[j * n + i]);
        }
    }
    cholesky(n, l)
}

/// The inverse of the lower-triangular `L` (lower part of `l`) into `inv`
/// (resized to `n × n`), column by column by forward substitution.
#[inline(always)]
pub(crate) fn lower_inverse(n: usize, l: &[f64], inv: &mut Vec<f64>) {
    inv.clear();
    inv.resize(n * n, 0.0);
    for c in 0..n {
        // L x = e_c, with x_i = 0 for i < c.
        for i in c..n {
            let mut v = if i == c { 1.0 } else { 0.0 };
            for k in c..i {
                v -= l[i * n + k] * inv[k * n + c];
            }
            inv[i * n + c] = v / l[i * n + i];
        }
    }
}

/// Solve `L X = B` in place for the `n × w` block `b` (forward
/// substitution with the lower triangle of `l`).
#[inline(always)]
pub(crate) fn lower_solve(n: usize, l: &[f64], b: &mut [f64], w: usize) {
    let (l, b) = (&l[..n * n], &mut b[..n * w]);
    for i in 0..n {
        for k in 0..i {
            let lik = l[i * n + k];
            for c in 0..w {
                b[i * w + c] -= lik * b[k * w + c];
            }
        }
        let inv = 1.0 / l[i * n + i];
        for c in 0..w {
            b[i * w + c] *= inv;
        }
    }
}

/// Solve `Lᵀ X = B` in place for the `n × w` block `b` (back substitution
/// with the transpose of the lower triangle of `l`).
#[inline(always)]
pub(crate) fn lower_transpose_solve(n: usize, l: &[f64], b: &mut [f64], w: usize) {
    let (l, b) = (&l[..n * n], &mut b[..n * w]);
    for i in (0..n).rev() {
        for k in i + 1..n {
            let lki = l[k * n + i];
            for c in 0..w {
                b[i * w + c] -= lki * b[k * w + c];
            }
        }
        let inv = 1.0 / l[i * n + i];
        for c in 0..w {
            b[i * w + c] *= inv;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A matrix with entries of mixed sign and size, and a block `B`.
    fn sample(n: usize) -> Vec<f64> {
        (0..n * n)
            .map(|k| ((k * 7 + 3) % 11) as f64 - 5.0 + if k % (n + 1) == 0 { 9.0 } else { 0.0 })
            .collect()
    }

    fn matmul(n: usize, a: &[f64], x: &[f64], w: usize) -> Vec<f64> {
        (0..n * w)
            .map(|e| (0..n).map(|k| a[(e / w) * n + k] * x[k * w + e % w]).sum())
            .collect()
    }

    #[test]
    fn lu_solves_a_linear_system() {
        let (n, w) = (5, 3);
        let a = sample(n);
        let x: Vec<f64> = (0..n * w).map(|k| k as f64 * 0.25 - 1.0).collect();
        let mut b = matmul(n, &a, &x, w);
        let (mut f, mut piv) = (a.clone(), vec![0; n]);
        assert!(lu_factor(n, &mut f, &mut piv));
        lu_solve(n, &f, &piv, &mut b, w);
        for (p, q) in b.iter().zip(&x) {
            assert!((p - q).abs() <= 1e-12, "{p} against {q}");
        }
        // A singular matrix (a zero column) is refused.
        let mut s = a.clone();
        (0..n).for_each(|i| s[i * n + 2] = 0.0);
        assert!(!lu_factor(n, &mut s, &mut piv));
    }

    #[test]
    fn cholesky_and_triangular_solves() {
        let (n, w) = (4, 2);
        let a = sample(n);
        // M = A Aᵀ + I, symmetric positive definite.
        let m: Vec<f64> = (0..n * n)
            .map(|e| {
                let (i, j) = (e / n, e % n);
                (0..n).map(|k| a[i * n + k] * a[j * n + k]).sum::<f64>()
                    + if i == j { 1.0 } else { 0.0 }
            })
            .collect();
        let mut l = Vec::new();
        assert!(cholesky_symmetrized(n, &m, &mut l));
        // L Lᵀ = M.
        for i in 0..n {
            for j in 0..n {
                let llt: f64 = (0..n).map(|k| l[i * n + k] * l[j * n + k]).sum();
                assert!((llt - m[i * n + j]).abs() <= 1e-12 * m[i * n + i].abs());
            }
        }
        let x: Vec<f64> = (0..n * w).map(|k| 1.0 - k as f64 * 0.5).collect();
        let mut b = matmul(n, &m, &x, w);
        lower_solve(n, &l, &mut b, w);
        lower_transpose_solve(n, &l, &mut b, w);
        for (p, q) in b.iter().zip(&x) {
            assert!((p - q).abs() <= 1e-10, "{p} against {q}");
        }
        let mut inv = Vec::new();
        lower_inverse(n, &l, &mut inv);
        for i in 0..n {
            for j in 0..n {
                let e: f64 = (0..n).map(|k| inv[i * n + k] * l[k * n + j]).sum();
                assert!((e - if i == j { 1.0 } else { 0.0 }).abs() <= 1e-12);
            }
        }
        // Not positive definite.
        let mut neg = m.clone();
        neg[n + 1] = -1.0;
        assert!(!cholesky_symmetrized(n, &neg, &mut l));
    }
}
