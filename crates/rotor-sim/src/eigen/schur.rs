//! Eigenpairs by the real Schur form (see [`eigen_schur`]).

use faer::c64;
use nalgebra::DMatrix;

use super::balance;

/// Eigenvalues and right eigenvectors of a real square matrix by the real
/// Schur form: nalgebra's Hessenberg + Francis double-shift QR gives
/// `B = Q T Qᵀ` (`B` the balanced matrix), the eigenvectors of the
/// quasi-triangular `T` come by back-substitution (1×1 and 2×2 diagonal
/// blocks, complex arithmetic for complex pairs, as LAPACK's `dtrevc`), and
/// `v = D Q y`. `None` when the QR iteration does not converge.
///
/// Complex pairs come as `s`, `s̄` with conjugate vectors, like [`super::eigen`].
pub fn eigen_schur(a: &DMatrix<f64>) -> Option<(Vec<c64>, Vec<Vec<c64>>)> {
    let n = a.nrows();
    if n == 0 {
        return Some((Vec::new(), Vec::new()));
    }
    let (b, d) = balance(a);
    let (q, t) = b.try_schur(f64::EPSILON, 10_000 * n.max(1))?.unpack();
    if t.iter().any(|x| !x.is_finite()) {
        return None;
    }
    // Size of the smallest pivot accepted in the back-substitution.
    let tnorm = t.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let smin = (f64::EPSILON * tnorm).max(f64::MIN_POSITIVE);
    // Diagonal block starts: a 2×2 block where T[k+1, k] ≠ 0.
    let mut blocks = Vec::with_capacity(n);
    let mut k = 0;
    while k < n {
        if k + 1 < n && t[(k + 1, k)] != 0.0 {
            blocks.push((k, 2));
            k += 2;
        } else {
            blocks.push((k, 1));
            k += 1;
        }
    }
    let mut vals = Vec::with_capacity(n);
    let mut vecs = Vec::with_capacity(n);
    let mut y = vec![c64::new(0.0, 0.0); n];
    let zero = c64::new(0.0, 0.0);
    let div = |num: c64, den: c64| {
        let den = if den.norm() < smin {
            c64::new(smin, 0.0)
        } else {
            den
        };
        num / den
    };
    for (bi, &(k, size)) in blocks.iter().enumerate() {
        // Eigenvalue(s) of this block and the block's own eigenvector part.
        let mut pair: [(c64, c64, c64); 2] = [(zero, zero, zero); 2];
        let count;
        if size == 1 {
            pair[0] = (c64::new(t[(k, k)], 0.0), c64::new(1.0, 0.0), zero);
            count = 1;
        } else {
            let (a11, a12, a21, a22) = (t[(k, k)], t[(k, k + 1)], t[(k + 1, k)], t[(k + 1, k + 1)]);
            let p = 0.5 * (a11 - a22);
            let disc = p * p + a12 * a21;
            let half = 0.5 * (a11 + a22);
            let (l1, l2) = if disc < 0.0 {
                let w = (-disc).sqrt();
                (c64::new(half, w), c64::new(half, -w))
            } else {
                let w = disc.sqrt();
                (c64::new(half + w, 0.0), c64::new(half - w, 0.0))
            };
            let vec_of = |l: c64| {
                // (B − λI) z = 0: z = (a12, λ − a11) or (λ − a22, a21).
                let z1 = (c64::new(a12, 0.0), l - a11);
                let z2 = (l - a22, c64::new(a21, 0.0));
                if z1.0.norm_sqr() + z1.1.norm_sqr() >= z2.0.norm_sqr() + z2.1.norm_sqr() {
                    z1
                } else {
                    z2
                }
            };
            let z = vec_of(l1);
            pair[0] = (l1, z.0, z.1);
            if disc < 0.0 {
                count = 1; // the conjugate follows
            } else {
                let z = vec_of(l2);
                pair[1] = (l2, z.0, z.1);
                count = 2;
            }
        }
        for &(lambda, z0, z1) in &pair[..count] {
            y.iter_mut().for_each(|x| *x = zero);
            y[k] = z0;
            if size == 2 {
                y[k + 1] = z1;
            }
            // Back-substitution over the blocks above.
            for &(i, si) in blocks[..bi].iter().rev() {
                let rhs = |r: usize, y: &[c64]| {
                    let mut acc = zero;
                    for j in i + si..k + size {
                        acc -= y[j] * t[(r, j)];
                    }
                    acc
                };
                if si == 1 {
                    let r = rhs(i, &y);
                    y[i] = div(r, c64::new(t[(i, i)], 0.0) - lambda);
                } else {
                    let (r0, r1) = (rhs(i, &y), rhs(i + 1, &y));
                    let m00 = c64::new(t[(i, i)], 0.0) - lambda;
                    let m01 = c64::new(t[(i, i + 1)], 0.0);
                    let m10 = c64::new(t[(i + 1, i)], 0.0);
                    let m11 = c64::new(t[(i + 1, i + 1)], 0.0) - lambda;
                    // Gaussian elimination with partial pivoting.
                    let (p0, p1, q0, q1, s0, s1) = if m00.norm() >= m10.norm() {
                        (m00, m01, m10, m11, r0, r1)
                    } else {
                        (m10, m11, m00, m01, r1, r0)
                    };
                    let f = div(q0, p0);
                    let y1 = div(s1 - f * s0, q1 - f * p1);
                    let y0 = div(s0 - p1 * y1, p0);
                    y[i] = y0;
                    y[i + 1] = y1;
                }
            }
            // v = D Q y (only the first k + size entries of y are nonzero).
            let m = k + size;
            let v: Vec<c64> = (0..n)
                .map(|r| {
                    let mut acc = zero;
                    for (j, yj) in y[..m].iter().enumerate() {
                        acc += *yj * q[(r, j)];
                    }
                    acc * d[r]
                })
                .collect();
            vals.push(lambda);
            if size == 2 && count == 1 {
                let conj = v.iter().map(|x| x.conj()).collect();
                vecs.push(v);
                vals.push(lambda.conj());
                vecs.push(conj);
            } else {
                vecs.push(v);
            }
        }
    }
    if vecs
        .iter()
        .flatten()
        .any(|x| !(x.re.is_finite() && x.im.is_finite()))
    {
        return None;
    }
    Some((vals, vecs))
}
