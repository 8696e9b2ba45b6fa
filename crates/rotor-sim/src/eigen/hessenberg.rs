//! Eigenpairs of small dense real matrices, fast: the path every modal
//! analysis takes first ([`crate::eigen::eigen`]).
//!
//! 1. Balancing by a diagonal similarity of powers of two
//!    ([`super::balance`], here on a flat buffer).
//! 2. Householder reduction to upper Hessenberg form `B = Q H Qᵀ`, with `Q`
//!    accumulated.
//! 3. Eigenvalues of `H` by the Francis double-shift QR iteration without
//!    accumulating Schur vectors (EISPACK `hqr`: only the active window is
//!    updated), with exceptional shifts at iterations 10 and 20.
//! 4. Eigenvectors by inverse iteration on `H − λI` (LAPACK `dlaein`): a
//!    complex Hessenberg LU with partial pivoting, zero pivots replaced by
//!    `ε‖H‖`, solves with `U` alone (the start absorbs `L`) from a constant
//!    start, repeated from perturbed starts until the solution has grown by `1/(10 √n)`
//!    (so it is dominated by the eigenvector); then `v = D Q y`.
//!
//! This is O(n²) per eigenvector instead of the O(n³) Schur-vector
//! accumulation and back-substitution of [`super::eigen_schur`]. Inverse
//! iteration cannot separate (nearly) repeated eigenvalues: it would return
//! the same vector for both. So when two eigenvalues that are not a conjugate
//! pair are closer than [`CLUSTER_RTOL`] `· ρ`, or the QR iteration does not
//! converge, [`EigenWorkspace::solve`] returns `false` and the caller uses
//! the Schur path; callers also check every eigenpair's residual
//! `‖A v − s v‖` and fall back when it is not small.
//!
//! All buffers live in an [`EigenWorkspace`] and are reused, so a sweep
//! allocates nothing per point here.

use faer::c64;

/// Two eigenvalues (not conjugates of each other) closer than
/// `CLUSTER_RTOL · max|s|` count as a cluster: the fast path declines and the
/// Schur path, which separates repeated eigenvalues, is used instead. With
/// inverse iteration, an eigenvector's error angle is about `ε ‖H‖ / gap`,
/// so at this gap it is still below 1e-8.
pub const CLUSTER_RTOL: f64 = 1e-7;

/// Buffers and results of [`EigenWorkspace::solve`] for one matrix size.
#[derive(Debug, Clone, Default)]
pub struct EigenWorkspace {
    n: usize,
    /// Balanced matrix, reduced in place to `H` (column-major).
    h: Vec<f64>,
    /// Working copy of `H` for the QR iteration.
    t: Vec<f64>,
    /// Orthogonal `Q` of the Hessenberg reduction (column-major).
    q: Vec<f64>,
    /// Balancing scale factors.
    d: Vec<f64>,
    /// Householder vector and product scratch.
    w: Vec<f64>,
    wr: Vec<f64>,
    wi: Vec<f64>,
    /// Complex LU of `H − λI`: upper part (column-major) and row multipliers.
    lu: Vec<c64>,
    x: Vec<c64>,
    /// Eigenvalues, complex pairs as `s`, `s̄` (`Im s > 0` first).
    pub values: Vec<c64>,
    /// Right eigenvectors of the input matrix, flat: vector `j` is
    /// `vectors[j n .. (j + 1) n]` (not normalized).
    pub vectors: Vec<c64>,
}

impl EigenWorkspace {
    /// An empty workspace (buffers grow on first use).
    pub fn new() -> Self {
        Self::default()
    }

    fn resize(&mut self, n: usize) {
        self.n = n;
        let z = c64::new(0.0, 0.0);
        self.h.resize(n * n, 0.0);
        self.t.resize(n * n, 0.0);
        self.q.resize(n * n, 0.0);
        self.d.resize(n, 1.0);
        self.w.resize(n, 0.0);
        self.wr.resize(n, 0.0);
        self.wi.resize(n, 0.0);
        self.lu.resize(n * n, z);
        self.x.resize(n, z);
        self.values.clear();
        self.vectors.clear();
    }

    /// Eigenpairs of the `n × n` matrix whose entry `(i, j)` is `a(i, j)`,
    /// into [`EigenWorkspace::values`] and [`EigenWorkspace::vectors`].
    /// Returns `false` (results unusable) when the QR iteration does not
    /// converge, an eigenvalue cluster is found (see [`CLUSTER_RTOL`]), or a
    /// result is not finite.
    pub fn solve(&mut self, n: usize, a: impl Fn(usize, usize) -> f64) -> bool {
        self.resize(n);
        if n == 0 {
            return true;
        }
        for j in 0..n {
            for i in 0..n {
                self.h[i + j * n] = a(i, j);
            }
        }
        if self.h.iter().any(|x| !x.is_finite()) {
            return false;
        }
        balance_flat(n, &mut self.h, &mut self.d);
        hessenberg(n, &mut self.h, &mut self.q, &mut self.w);
        self.t.copy_from_slice(&self.h);
        if !hqr(n, &mut self.t, &mut self.wr, &mut self.wi) {
            return false;
        }
        // Eigenvalues in pairs: hqr stores a complex pair at adjacent
        // indices, the one with Im < 0 first.
        let mut j = 0;
        while j < n {
            if self.wi[j] != 0.0 && j + 1 < n && self.wi[j + 1] == -self.wi[j] {
                let im = self.wi[j].abs();
                let s = c64::new(self.wr[j], im);
                self.values.push(s);
                self.values.push(s.conj());
                j += 2;
            } else {
                if self.wi[j] != 0.0 {
                    return false;
                }
                self.values.push(c64::new(self.wr[j], 0.0));
                j += 1;
            }
        }
        let rho = self.values.iter().fold(0.0f64, |m, s| m.max(s.norm()));
        if !rho.is_finite() {
            return false;
        }
        let gap = CLUSTER_RTOL * rho;
        for (i, si) in self.values.iter().enumerate() {
            for sj in &self.values[i + 1..] {
                let conj_pair = si.im != 0.0 && *sj == si.conj();
                if !conj_pair && (si - sj).norm() <= gap {
                    return false;
                }
            }
        }
        // ‖H‖₁-like scale for the pivot floor.
        let hnorm = (0..n)
            .map(|j| (0..n).map(|i| self.h[i + j * n].abs()).sum::<f64>())
            .fold(0.0f64, f64::max);
        let eps3 = (f64::EPSILON * hnorm).max(f64::MIN_POSITIVE);
        self.vectors.resize(n * n, c64::new(0.0, 0.0));
        let mut k = 0;
        while k < n {
            let s = self.values[k];
            if !self.inverse_iteration(s, eps3) {
                return false;
            }
            // v = D Q y.
            let (q, x, d) = (&self.q, &self.x, &self.d);
            let out = &mut self.vectors[k * n..(k + 1) * n];
            out.iter_mut().for_each(|v| *v = c64::new(0.0, 0.0));
            for (c, xc) in x.iter().enumerate() {
                let col = &q[c * n..(c + 1) * n];
                for (o, qr) in out.iter_mut().zip(col) {
                    *o += xc * *qr;
                }
            }
            for (o, dr) in out.iter_mut().zip(d) {
                *o *= *dr;
            }
            if s.im != 0.0 {
                let (head, tail) = self.vectors.split_at_mut((k + 1) * n);
                for (c, v) in tail[..n].iter_mut().zip(&head[k * n..]) {
                    *c = v.conj();
                }
                k += 2;
            } else {
                k += 1;
            }
        }
        self.vectors
            .iter()
            .all(|v| v.re.is_finite() && v.im.is_finite())
    }

    /// Inverse iteration on `H − sI` into `self.x` (see the module docs).
    fn inverse_iteration(&mut self, s: c64, eps3: f64) -> bool {
        let n = self.n;
        let zero = c64::new(0.0, 0.0);
        // Copy the upper Hessenberg part of H − sI.
        for j in 0..n {
            let top = (j + 2).min(n);
            for i in 0..top {
                let mut v = c64::new(self.h[i + j * n], 0.0);
                if i == j {
                    v -= s;
                }
                self.lu[i + j * n] = v;
            }
        }
        // LU with partial pivoting between rows k and k + 1.
        for k in 0..n {
            if k + 1 < n {
                let sub = self.lu[k + 1 + k * n];
                let piv = self.lu[k + k * n];
                if sub.norm_sqr() > piv.norm_sqr() {
                    for j in k..n {
                        self.lu.swap(k + j * n, k + 1 + j * n);
                    }
                }
                let mut piv = self.lu[k + k * n];
                if piv == zero {
                    piv = c64::new(eps3, 0.0);
                    self.lu[k + k * n] = piv;
                }
                let l = self.lu[k + 1 + k * n] / piv;
                self.lu[k + 1 + k * n] = zero;
                if l != zero {
                    for j in k + 1..n {
                        let u = self.lu[k + j * n];
                        self.lu[k + 1 + j * n] -= l * u;
                    }
                }
            } else if self.lu[k + k * n] == zero {
                self.lu[k + k * n] = c64::new(eps3, 0.0);
            }
        }
        let rootn = (n as f64).sqrt();
        let growto = 0.1 / rootn;
        // Start: eps3 in every entry; solve with U only (x = U⁻¹ v), as dlaein.
        self.x.iter_mut().for_each(|v| *v = c64::new(eps3, 0.0));
        for its in 0..n {
            if its > 0 {
                // A new start, perturbed differently at each attempt.
                let rtemp = eps3 / (rootn + 1.0);
                self.x.iter_mut().for_each(|v| *v = c64::new(rtemp, 0.0));
                self.x[0] = c64::new(eps3, 0.0);
                self.x[n - its] -= c64::new(eps3 * rootn, 0.0);
            }
            // Back substitution with U.
            for i in (0..n).rev() {
                let mut acc = self.x[i];
                for j in i + 1..n {
                    acc -= self.lu[i + j * n] * self.x[j];
                }
                self.x[i] = acc / self.lu[i + i * n];
            }
            let norm1: f64 = self.x.iter().map(|v| v.re.abs() + v.im.abs()).sum();
            if !norm1.is_finite() {
                return false;
            }
            if norm1 >= growto {
                let inv = 1.0 / norm1;
                self.x.iter_mut().for_each(|v| *v *= inv);
                return true;
            }
        }
        false
    }
}

/// [`super::balance`] on a column-major buffer; `d` receives `D`.
pub(crate) fn balance_flat(n: usize, b: &mut [f64], d: &mut [f64]) {
    d.iter_mut().for_each(|x| *x = 1.0);
    for _sweep in 0..100 {
        let mut done = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += b[j + i * n].abs();
                    r += b[i + j * n].abs();
                }
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / 2.0;
            while c < g && f < 1e150 {
                f *= 2.0;
                c *= 4.0;
                g /= 4.0;
            }
            g = r * 2.0;
            while c >= g && f > 1e-150 {
                f /= 2.0;
                c /= 4.0;
                g *= 4.0;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                d[i] *= f;
                let inv = 1.0 / f;
                for j in 0..n {
                    b[i + j * n] *= inv;
                }
                for x in &mut b[i * n..(i + 1) * n] {
                    *x *= f;
                }
            }
        }
        if done {
            break;
        }
    }
}

/// Householder reduction of `a` (column-major, in place) to upper Hessenberg
/// form `H = Qᵀ A Q`; `q` receives `Q`, `w` is scratch of length `n`.
fn hessenberg(n: usize, a: &mut [f64], q: &mut [f64], w: &mut [f64]) {
    q.iter_mut().for_each(|x| *x = 0.0);
    for i in 0..n {
        q[i + i * n] = 1.0;
    }
    for k in 0..n.saturating_sub(2) {
        // x = A[k+1.., k]; v = x + sign(x0) ‖x‖ e1, stored in w[k+1..].
        let col = &a[k * n..(k + 1) * n];
        let scale: f64 = col[k + 1..].iter().map(|x| x.abs()).sum();
        if scale == 0.0 {
            continue;
        }
        let mut sigma = 0.0;
        for i in k + 1..n {
            w[i] = col[i] / scale;
            sigma += w[i] * w[i];
        }
        let alpha = sigma.sqrt().copysign(w[k + 1]);
        w[k + 1] += alpha;
        // H = I − v vᵀ / h with h = vᵀv / 2 = alpha (alpha + x0).
        let h = alpha * w[k + 1];
        if h == 0.0 {
            continue;
        }
        let beta = 1.0 / h;
        let v = &w[k + 1..n];
        // Left: A[k+1.., j] −= β (vᵀ A[k+1.., j]) v, for columns j ≥ k.
        for j in k..n {
            let c = &mut a[j * n + k + 1..(j + 1) * n];
            let dot: f64 = c.iter().zip(v).map(|(x, y)| x * y).sum();
            let f = beta * dot;
            for (x, y) in c.iter_mut().zip(v) {
                *x -= f * y;
            }
        }
        // Right: A[.., k+1..] −= β (A[.., k+1..] v) vᵀ, and Q likewise.
        for m in [&mut *a, &mut *q] {
            let mut p = [0.0f64; 64];
            let mut heap;
            let p: &mut [f64] = if n <= 64 {
                &mut p[..n]
            } else {
                heap = vec![0.0; n];
                &mut heap
            };
            for (jj, vj) in v.iter().enumerate() {
                let c = &m[(k + 1 + jj) * n..(k + 2 + jj) * n];
                for (pi, x) in p.iter_mut().zip(c) {
                    *pi += x * vj;
                }
            }
            for (jj, vj) in v.iter().enumerate() {
                let f = beta * vj;
                let c = &mut m[(k + 1 + jj) * n..(k + 2 + jj) * n];
                for (x, pi) in c.iter_mut().zip(p.iter()) {
                    *x -= f * pi;
                }
            }
        }
        // The reduced column: exactly −alpha·scale below the diagonal, then zeros.
        let col = &mut a[k * n..(k + 1) * n];
        col[k + 1] = -alpha * scale;
        for x in &mut col[k + 2..] {
            *x = 0.0;
        }
    }
}

/// Eigenvalues of the upper Hessenberg `h` (column-major, destroyed) by the
/// Francis double-shift QR iteration (EISPACK `hqr`). Complex pairs are at
/// adjacent indices (`wi < 0` first). `false` if it does not converge within
/// 30 iterations per eigenvalue.
fn hqr(n: usize, h: &mut [f64], wr: &mut [f64], wi: &mut [f64]) -> bool {
    assert!(h.len() >= n * n && wr.len() >= n && wi.len() >= n);
    // Entry (i, j) of the n × n column-major `h` (every index below is a
    // row or column of the active block).
    macro_rules! h {
        ($i:expr, $j:expr) => {
            h[$i + $j * n]
        };
    }
    let eps = f64::EPSILON;
    let mut anorm = 0.0;
    for j in 0..n {
        for i in 0..(j + 2).min(n) {
            anorm += h!(i, j).abs();
        }
    }
    let mut t = 0.0;
    // `nn` is one past the last row of the active block.
    let mut nn = n;
    while nn >= 1 {
        let mut its = 0;
        loop {
            let last = nn - 1;
            // Look for a small subdiagonal element.
            let mut l = last;
            while l >= 1 {
                let mut s = h!(l - 1, l - 1).abs() + h!(l, l).abs();
                if s == 0.0 {
                    s = anorm;
                }
                if h!(l, l - 1).abs() <= eps * s {
                    h!(l, l - 1) = 0.0;
                    break;
                }
                l -= 1;
            }
            let mut x = h!(last, last);
            if l == last {
                // One root found.
                wr[last] = x + t;
                wi[last] = 0.0;
                nn -= 1;
                break;
            }
            let mut y = h!(last - 1, last - 1);
            let mut w = h!(last, last - 1) * h!(last - 1, last);
            if l + 1 == last {
                // Two roots found.
                let p = 0.5 * (y - x);
                let q = p * p + w;
                let z = q.abs().sqrt();
                x += t;
                if q >= 0.0 {
                    let z = p + z.copysign(p);
                    wr[last - 1] = x + z;
                    wr[last] = if z != 0.0 { x - w / z } else { x + z };
                    wi[last - 1] = 0.0;
                    wi[last] = 0.0;
                } else {
                    wr[last - 1] = x + p;
                    wr[last] = x + p;
                    wi[last - 1] = -z;
                    wi[last] = z;
                }
                nn -= 2;
                break;
            }
            if its == 30 {
                return false;
            }
            if its == 10 || its == 20 {
                // Exceptional shift.
                t += x;
                for i in 0..nn {
                    h!(i, i) -= x;
                }
                let s = h!(last, last - 1).abs() + h!(last - 1, last - 2).abs();
                x = 0.75 * s;
                y = x;
                w = -0.4375 * s * s;
            }
            its += 1;
            // Form the shift and look for two consecutive small subdiagonals.
            let (mut p, mut q, mut r);
            let mut m = last - 2;
            loop {
                let z = h!(m, m);
                let rr = x - z;
                let ss = y - z;
                p = (rr * ss - w) / h!(m + 1, m) + h!(m, m + 1);
                q = h!(m + 1, m + 1) - z - rr - ss;
                r = h!(m + 2, m + 1);
                let s = p.abs() + q.abs() + r.abs();
                p /= s;
                q /= s;
                r /= s;
                if m == l {
                    break;
                }
                let u = h!(m, m - 1).abs() * (q.abs() + r.abs());
                let v = p.abs() * (h!(m - 1, m - 1).abs() + z.abs() + h!(m + 1, m + 1).abs());
                if u <= eps * v {
                    break;
                }
                m -= 1;
            }
            for i in m + 2..nn {
                h!(i, i - 2) = 0.0;
                if i != m + 2 {
                    h!(i, i - 3) = 0.0;
                }
            }
            // Double QR step on rows l..nn and columns m..nn.
            let mut k = m;
            while k < last {
                let mut xk = 0.0;
                if k != m {
                    p = h!(k, k - 1);
                    q = h!(k + 1, k - 1);
                    r = if k != last - 1 { h!(k + 2, k - 1) } else { 0.0 };
                    xk = p.abs() + q.abs() + r.abs();
                    if xk != 0.0 {
                        // Reciprocals: the bulge chase is a chain of
                        // dependent steps, and divisions dominate its latency.
                        let inv = 1.0 / xk;
                        p *= inv;
                        q *= inv;
                        r *= inv;
                    }
                }
                let s = (p * p + q * q + r * r).sqrt().copysign(p);
                if s != 0.0 {
                    if k == m {
                        if l != m {
                            h!(k, k - 1) = -h!(k, k - 1);
                        }
                    } else {
                        h!(k, k - 1) = -s * xk;
                    }
                    p += s;
                    let inv_s = 1.0 / s;
                    let inv_p = 1.0 / p;
                    let x = p * inv_s;
                    let y = q * inv_s;
                    let z = r * inv_s;
                    q *= inv_p;
                    r *= inv_p;
                    let mmin = if last < k + 3 { last } else { k + 3 };
                    if k != last - 1 {
                        // A 3-element reflector: rows k..k+2, then columns k..k+2.
                        for j in k..nn {
                            let pp = h!(k, j) + q * h!(k + 1, j) + r * h!(k + 2, j);
                            h!(k + 2, j) -= pp * z;
                            h!(k + 1, j) -= pp * y;
                            h!(k, j) -= pp * x;
                        }
                        for i in l..=mmin {
                            let pp = x * h!(i, k) + y * h!(i, k + 1) + z * h!(i, k + 2);
                            h!(i, k + 2) -= pp * r;
                            h!(i, k + 1) -= pp * q;
                            h!(i, k) -= pp;
                        }
                    } else {
                        // The last step of the chase: a 2-element reflector.
                        for j in k..nn {
                            let pp = h!(k, j) + q * h!(k + 1, j);
                            h!(k + 1, j) -= pp * y;
                            h!(k, j) -= pp * x;
                        }
                        for i in l..=mmin {
                            let pp = x * h!(i, k) + y * h!(i, k + 1);
                            h!(i, k + 1) -= pp * q;
                            h!(i, k) -= pp;
                        }
                    }
                }
                k += 1;
            }
        }
    }
    wr.iter().chain(wi.iter()).all(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_by_two_rotation_and_diagonal() {
        let mut ws = EigenWorkspace::new();
        // [[0, 1], [−4, 0]]: ±2i.
        let a = [[0.0, 1.0], [-4.0, 0.0]];
        assert!(ws.solve(2, |i, j| a[i][j]));
        assert!((ws.values[0] - c64::new(0.0, 2.0)).norm() < 1e-14);
        assert_eq!(ws.values[1], ws.values[0].conj());
        let v = &ws.vectors[0..2];
        let r0 = v[1] - ws.values[0] * v[0];
        let r1 = -4.0 * v[0] - ws.values[0] * v[1];
        assert!(r0.norm() + r1.norm() < 1e-14 * (v[0].norm() + v[1].norm()));
        // A repeated eigenvalue is a cluster: declined.
        assert!(!ws.solve(2, |i, j| if i == j { 3.0 } else { 0.0 }));
    }
}
