//! Linearization: the first-order state matrix of docs/physics.md §4.
//!
//! With the interleaved state `X_{2j−1} = q_j`, `X_{2j} = q̇_j` (here 0-based:
//! `X[2j] = q_j`, `X[2j+1] = q̇_j`), `Ẋ = A X` where the odd rows (1-based)
//! are the identity links `q̇_j = q̇_j` and the even rows are the rows of
//! `M⁻¹ [A2 + A1 | C2 + B1]`, placed at the columns of `q` and `q̇`.

use nalgebra::{DMatrix, SymmetricEigen};

use crate::dense;
use crate::error::{SimError, check_len, dominant_coordinates};
use crate::model::{Matrices, Model, ModelInfo};

/// Options of the linearization.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearOptions {
    /// `M` counts as singular when `min|eig| / max|eig|` of the (equilibrated,
    /// see `equilibrate_mass`) mass matrix is below this.
    pub mass_rcond: f64,
    /// An eigenvector of `M` is "near-null" (and its dominant coordinates are
    /// named in the error) when `|eig| / max|eig|` is below this.
    pub null_rcond: f64,
    /// Judge `D M D` with `D = diag(1/√|M_jj|)` rather than `M` itself, so
    /// that a coordinate in a small scale is not mistaken for a singular one.
    ///
    /// The paper's azimuths φ have `M_φφ ∝ sin²θ⁰`, so with θ⁰ ≈ 10⁻⁵ the raw
    /// `min|eig|/max|eig|` of the GGG mass matrix is ~10⁻¹² while the modes
    /// (computed with a balanced eigensolver) agree with the regular tilt
    /// coordinates to 10⁻¹³; only `D M D` tells real rank loss (θ⁰ = 0) from
    /// scale. `false` applies the threshold to the raw `M`.
    pub equilibrate_mass: bool,
    /// A diagonal entry `|M_jj| ≤ mass_diag_floor · max|M_kk|` counts as zero
    /// (a vanished coordinate, e.g. φ at θ⁰ = 0) when equilibrating.
    pub mass_diag_floor: f64,
}

impl Default for LinearOptions {
    fn default() -> Self {
        LinearOptions {
            mass_rcond: 1e-10,
            null_rcond: 1e-10,
            equilibrate_mass: true,
            mass_diag_floor: 1e-250,
        }
    }
}

/// Check that every entry of the five matrices is finite.
///
/// Returns [`SimError::NonFiniteMatrix`] naming the matrix and the entry
/// (with its coordinates) of the first NaN or ∞ found.
pub fn check_finite(info: &ModelInfo, mats: &Matrices, spin_hz: f64) -> Result<(), SimError> {
    let n = mats.n;
    let named: [(&'static str, &Vec<f64>); 5] = [
        ("M", &mats.m),
        ("A2", &mats.a2),
        ("C2", &mats.c2),
        ("A1", &mats.a1),
        ("B1", &mats.b1),
    ];
    let name = |i: usize| {
        info.coordinates
            .get(i)
            .cloned()
            .unwrap_or_else(|| format!("q[{i}]"))
    };
    for (matrix, v) in named {
        check_len("matrix", &info.name, n * n, v.len())?;
        if let Some(k) = crate::first_non_finite(v) {
            let (row, col) = (k / n, k % n);
            return Err(SimError::NonFiniteMatrix {
                spin_hz,
                matrix,
                row,
                col,
                row_name: name(row),
                col_name: name(col),
                value: v[k],
            });
        }
    }
    Ok(())
}

/// Check that the (symmetrized) mass matrix is regular, via the symmetric
/// eigen-decomposition of `D M D` (`D = diag(1/√|M_jj|)`, or `D = I` without
/// [`LinearOptions::equilibrate_mass`]); returns its `min|eig| / max|eig|`.
///
/// A vanished diagonal entry, or a ratio below `opts.mass_rcond`, is
/// [`SimError::SingularMass`], naming the coordinates of the vanished
/// diagonal entries or those that dominate the eigenvectors of the near-zero
/// eigenvalues.
pub fn check_mass(
    info: &ModelInfo,
    mats: &Matrices,
    spin_hz: f64,
    opts: &LinearOptions,
) -> Result<f64, SimError> {
    let n = mats.n;
    let m = DMatrix::from_row_slice(n, n, &mats.m);
    let mut sym = (&m + m.transpose()) * 0.5;
    let name = |i: usize| {
        info.coordinates
            .get(i)
            .cloned()
            .unwrap_or_else(|| format!("q[{i}]"))
    };
    if opts.equilibrate_mass {
        let diag: Vec<f64> = (0..n).map(|i| sym[(i, i)].abs()).collect();
        let dmax = diag.iter().cloned().fold(0.0, f64::max);
        let zero: Vec<usize> = (0..n)
            .filter(|&i| dmax == 0.0 || diag[i] <= opts.mass_diag_floor * dmax)
            .collect();
        if !zero.is_empty() {
            let ratio = if dmax > 0.0 {
                zero.iter().map(|&i| diag[i]).fold(0.0, f64::max) / dmax
            } else {
                0.0
            };
            return Err(SimError::SingularMass {
                spin_hz,
                coordinates: zero.into_iter().map(name).collect(),
                ratio,
            });
        }
        let d: Vec<f64> = diag.iter().map(|x| 1.0 / x.sqrt()).collect();
        for i in 0..n {
            for j in 0..n {
                sym[(i, j)] *= d[i] * d[j];
            }
        }
    }
    let eig = SymmetricEigen::new(sym);
    let abs: Vec<f64> = eig.eigenvalues.iter().map(|x| x.abs()).collect();
    let max = abs.iter().cloned().fold(0.0, f64::max);
    let min = abs.iter().cloned().fold(f64::INFINITY, f64::min);
    let ratio = if max > 0.0 { min / max } else { 0.0 };
    if ratio < opts.mass_rcond {
        let mut coordinates: Vec<String> = Vec::new();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| abs[a].total_cmp(&abs[b]));
        for (rank, &k) in order.iter().enumerate() {
            let near_null = max == 0.0 || abs[k] <= opts.null_rcond.max(opts.mass_rcond) * max;
            if rank > 0 && !near_null {
                break;
            }
            let v: Vec<f64> = eig.eigenvectors.column(k).iter().cloned().collect();
            for c in dominant_coordinates(&info.coordinates, &v) {
                if !coordinates.contains(&c) {
                    coordinates.push(c);
                }
            }
        }
        return Err(SimError::SingularMass {
            spin_hz,
            coordinates,
            ratio,
        });
    }
    Ok(ratio)
}

/// The fast path of [`state_matrix`]: `x ← M⁻¹ x` (`x` row-major `n × 2n`)
/// by the Cholesky factor of the (symmetrized, and with
/// [`LinearOptions::equilibrate_mass`] equilibrated) mass matrix `D M D = L Lᵀ`,
/// (`D` powers of two near `1/√M_jj`, so the scaling is exact) when that
/// factor proves `M` regular by [`check_mass`]'s criterion: `λ_min ≥
/// 1/‖L⁻¹‖_F²` and `λ_max ≤ tr(D M D)`, so `λ_min/λ_max` is at least
/// `1/(‖L⁻¹‖_F² tr)`; if that clears `mass_rcond` (with the diagonal within
/// a factor 2 of 1, against [`check_mass`]'s exactly 1: so the bound is
/// taken 4× stricter), the full eigenvalue check would pass. `false` (and `x` unspecified) when it does not, or the
/// factorization fails: the caller then runs [`check_mass`].
fn solve_mass_fast(mats: &Matrices, opts: &LinearOptions, x: &mut [f64]) -> bool {
    crate::with_scratch(
        &MASS_SCRATCH,
        |s| with_size!(mats.n, n => solve_mass_n(s, n, mats, opts, x)),
    )
}

/// The buffers of [`solve_mass_fast`] (per thread): `L`, `D`, `L⁻¹`.
#[derive(Default)]
struct MassScratch {
    l: Vec<f64>,
    d: Vec<f64>,
    inv: Vec<f64>,
}

thread_local! {
    static MASS_SCRATCH: std::cell::RefCell<MassScratch> = std::cell::RefCell::default();
}

/// [`solve_mass_fast`] for the `n` coordinates of `mats`.
fn solve_mass_n(
    scratch: &mut MassScratch,
    n: impl crate::Size,
    mats: &Matrices,
    opts: &LinearOptions,
    x: &mut [f64],
) -> bool {
    let n = n.get();
    let mass = &mats.m[..n * n];
    let x = &mut x[..2 * n * n];
    let MassScratch { l, d, inv } = scratch;
    l.clear();
    l.resize(n * n, 0.0);
    d.clear();
    d.resize(n, 1.0);
    let (l, d) = (&mut l[..n * n], &mut d[..n]);
    if opts.equilibrate_mass {
        let dmax = (0..n).fold(0.0f64, |m, i| m.max(mass[i * n + i].abs()));
        for (i, di) in d.iter_mut().enumerate() {
            let mii = mass[i * n + i].abs();
            if dmax == 0.0 || mii <= opts.mass_diag_floor * dmax {
                return false;
            }
            // A power of two near 1/√M_ii: the scaling is then exact, and
            // the solve below is the unequilibrated one to the last bit.
            *di = (2.0f64).powi(-(mii.log2() / 2.0).round() as i32);
        }
    }
    for i in 0..n {
        for j in 0..=i {
            l[i * n + j] = 0.5 * (mass[i * n + j] + mass[j * n + i]) * d[i] * d[j];
        }
    }
    let trace: f64 = (0..n).map(|i| l[i * n + i]).sum();
    if !dense::cholesky(n, l) {
        return false;
    }
    dense::lower_inverse(n, l, inv);
    let frob: f64 = inv.iter().map(|v| v * v).sum();
    // D here is within √2 of check_mass's 1/√M_jj per entry, so its
    // eigenvalue ratio differs from this one's by at most a factor 4.
    let bound = 0.25 / (frob * trace);
    if !(bound.is_finite() && bound >= opts.mass_rcond) {
        return false;
    }
    // M⁻¹ = D (L Lᵀ)⁻¹ D: scale rows by D, forward substitution with L,
    // back substitution with Lᵀ, scale by D.
    let w = 2 * n;
    for i in 0..n {
        for c in 0..w {
            x[i * w + c] *= d[i];
        }
    }
    dense::lower_solve(n, l, x, w);
    dense::lower_transpose_solve(n, l, x, w);
    for i in 0..n {
        for c in 0..w {
            x[i * w + c] *= d[i];
        }
    }
    true
}

/// The `2n × 2n` state matrix `A` (interleaved state, see the module docs).
///
/// Checks every matrix entry for NaN/∞ and the mass matrix for singularity
/// first ([`check_finite`], [`check_mass`]). `spin_hz` only labels errors.
pub fn state_matrix(
    info: &ModelInfo,
    mats: &Matrices,
    spin_hz: f64,
    opts: &LinearOptions,
) -> Result<DMatrix<f64>, SimError> {
    let n = mats.n;
    check_len("matrices", &info.name, info.n(), n)?;
    check_finite(info, mats, spin_hz)?;
    // S = [A2 + A1 | C2 + B1], n × 2n, row-major (on the stack up to n = 8).
    let mut stack = [0.0; 2 * 8 * 8];
    let mut heap = Vec::new();
    let x: &mut [f64] = if n <= 8 {
        &mut stack[..2 * n * n]
    } else {
        heap.resize(2 * n * n, 0.0);
        &mut heap
    };
    with_size!(n, n => stiffness_damping(n, mats, x));
    if !solve_mass_fast(mats, opts, x) {
        // Not clearly regular: the full check (its error names the
        // coordinates), then an LU solve if it passes.
        check_mass(info, mats, spin_hz, opts)?;
        let m = DMatrix::from_row_slice(n, n, &mats.m);
        let rhs = DMatrix::from_fn(n, 2 * n, |i, k| {
            let e = i * n + k % n;
            if k < n {
                mats.a2[e] + mats.a1[e]
            } else {
                mats.c2[e] + mats.b1[e]
            }
        });
        let sol = m.lu().solve(&rhs).ok_or_else(|| SimError::SingularMass {
            spin_hz,
            coordinates: Vec::new(),
            ratio: 0.0,
        })?;
        for i in 0..n {
            for k in 0..2 * n {
                x[i * 2 * n + k] = sol[(i, k)];
            }
        }
    }
    // Column-major: entry (row, col) at col · 2n + row.
    let n2 = 2 * n;
    let mut data = vec![0.0; n2 * n2];
    for j in 0..n {
        data[(2 * j + 1) * n2 + 2 * j] = 1.0;
        let row = &x[j * n2..(j + 1) * n2];
        for k in 0..n {
            data[(2 * k) * n2 + 2 * j + 1] = row[k];
            data[(2 * k + 1) * n2 + 2 * j + 1] = row[n + k];
        }
    }
    let a = DMatrix::from_vec(n2, n2, data);
    // (Only the entries of M⁻¹S can be other than 0 and 1.)
    if crate::first_non_finite(x).is_none() {
        return Ok(a);
    }
    if let Some(k) = crate::first_non_finite(a.as_slice()) {
        // Column-major index in nalgebra.
        let (row, col) = (k % (2 * n), k / (2 * n));
        return Err(SimError::NonFinite {
            spin_hz,
            quantity: format!("state matrix entry A[{row}, {col}] = {}", a[(row, col)]),
        });
    }
    Ok(a)
}

/// `S = [A2 + A1 | C2 + B1]` into `x` (`n × 2n`, row-major).
#[inline(always)]
fn stiffness_damping(n: impl crate::Size, mats: &Matrices, x: &mut [f64]) {
    let n = n.get();
    let (a2, a1, c2, b1) = (
        &mats.a2[..n * n],
        &mats.a1[..n * n],
        &mats.c2[..n * n],
        &mats.b1[..n * n],
    );
    for (i, row) in x[..2 * n * n].chunks_exact_mut(2 * n).enumerate() {
        let (k_part, c_part) = row.split_at_mut(n);
        for k in 0..n {
            let e = i * n + k;
            k_part[k] = a2[e] + a1[e];
            c_part[k] = c2[e] + b1[e];
        }
    }
}

/// The matrices and state matrix of a model at `(q, q̇ = 0)` and spin
/// `spin_hz` (Hz; the model is called with ω_s = 2π ν_s).
pub fn linearize(
    model: &dyn Model,
    q: &[f64],
    spin_hz: f64,
    params: &[f64],
    opts: &LinearOptions,
) -> Result<(Matrices, DMatrix<f64>), SimError> {
    // (Sized and zeroed by `linearize_into`.)
    let mut mats = Matrices::zeros(0);
    let a = linearize_into(model, q, spin_hz, params, opts, &mut mats)?;
    Ok((mats, a))
}

/// [`linearize`] into `mats` (resized to the model and zeroed first, as
/// [`Matrices::zeros`] would give them), returning the state matrix.
pub(crate) fn linearize_into(
    model: &dyn Model,
    q: &[f64],
    spin_hz: f64,
    params: &[f64],
    opts: &LinearOptions,
    mats: &mut Matrices,
) -> Result<DMatrix<f64>, SimError> {
    let info = model.info();
    let n = info.n();
    check_len("coordinate vector", &info.name, n, q.len())?;
    check_len(
        "parameter vector",
        &info.name,
        info.params.len(),
        params.len(),
    )?;
    mats.n = n;
    for v in [
        &mut mats.m,
        &mut mats.a2,
        &mut mats.c2,
        &mut mats.a1,
        &mut mats.b1,
    ] {
        v.clear();
        v.resize(n * n, 0.0);
    }
    model.matrices(q, crate::omega_of_hz(spin_hz), params, mats);
    state_matrix(info, mats, spin_hz, opts)
}

/// Whether `a` has the rows `e_{2j+1}` at rows `2j` of an interleaved state
/// matrix ([`state_matrix`]).
#[inline(always)]
pub(crate) fn is_interleaved(a: &DMatrix<f64>) -> bool {
    let n2 = a.nrows();
    if n2 % 2 != 0 || a.ncols() != n2 {
        return false;
    }
    // (One pass without early exits: the common case is interleaved.)
    let mut same = true;
    for (c, column) in a.as_slice().chunks_exact(n2).enumerate() {
        for (j, x) in column.iter().step_by(2).enumerate() {
            same &= *x == if c == 2 * j + 1 { 1.0 } else { 0.0 };
        }
    }
    same
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An interleaved state matrix is recognized; any change to its rows
    /// `2j` (a zero that is not, a one that is not, a NaN) or its shape is not.
    #[test]
    fn interleaved_state_matrices_are_recognized() {
        let n = 3;
        let mut a = DMatrix::from_fn(2 * n, 2 * n, |i, j| (i * 7 + j) as f64 * 0.1 - 1.0);
        for i in (0..2 * n).step_by(2) {
            for j in 0..2 * n {
                a[(i, j)] = if j == i + 1 { 1.0 } else { 0.0 };
            }
        }
        assert!(is_interleaved(&a));
        for (i, j, x) in [
            (0, 0, 1e-300),
            (2, 3, 1.0 + f64::EPSILON),
            (4, 0, f64::NAN),
            (4, 5, 0.0),
        ] {
            let mut b = a.clone();
            b[(i, j)] = x;
            assert!(!is_interleaved(&b), "entry ({i}, {j}) = {x}");
        }
        // The odd rows are free.
        let mut b = a.clone();
        b[(1, 1)] = f64::NAN;
        assert!(is_interleaved(&b));
        assert!(!is_interleaved(&DMatrix::zeros(3, 3)));
        assert!(!is_interleaved(&DMatrix::zeros(4, 2)));
    }

    /// A state matrix built by `state_matrix` is interleaved and finite (the
    /// modal analysis skips both checks for it), on the fast Cholesky path
    /// and on the checked LU path alike, for sizes with and without a
    /// compile-time specialization.
    #[test]
    fn built_state_matrices_are_interleaved_and_finite() {
        for n in [1, 3, 6, 9, 12] {
            let info = ModelInfo {
                name: "chain".into(),
                coordinates: (0..n).map(|i| format!("q{i}")).collect(),
                rates: (0..n).map(|i| format!("q{i}_dot")).collect(),
                spin: "w".into(),
                initial_guess: vec![0.0; n],
                ..Default::default()
            };
            let mut mats = Matrices::zeros(n);
            for i in 0..n {
                for j in 0..n {
                    let e = i * n + j;
                    let near = (i as f64 - j as f64).abs();
                    mats.m[e] = if i == j {
                        2.0 + i as f64
                    } else {
                        0.3 / (1.0 + near)
                    };
                    mats.a2[e] = -(((i * 7 + j * 3) % 5) as f64) - if i == j { 4.0 } else { 0.0 };
                    mats.c2[e] = (i as f64 - j as f64) * 0.25;
                    mats.a1[e] = 0.01 * (i + j) as f64;
                    mats.b1[e] = if i == j { -0.1 } else { 0.0 };
                }
            }
            for equilibrate in [true, false] {
                // Without equilibration and with a strict threshold the fast
                // path declines and the LU path runs.
                let opts = LinearOptions {
                    equilibrate_mass: equilibrate,
                    mass_rcond: if equilibrate { 1e-10 } else { 0.1 },
                    ..LinearOptions::default()
                };
                let a = state_matrix(&info, &mats, 0.0, &opts)
                    .unwrap_or_else(|e| panic!("n = {n}: {e}"));
                assert!(is_interleaved(&a), "n = {n}");
                assert!(crate::first_non_finite(a.as_slice()).is_none(), "n = {n}");
            }
        }
    }
}
