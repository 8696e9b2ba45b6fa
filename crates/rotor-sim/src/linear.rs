//! Linearization: the first-order state matrix of MODEL.md §4.
//!
//! With the interleaved state `X_{2j−1} = q_j`, `X_{2j} = q̇_j` (here 0-based:
//! `X[2j] = q_j`, `X[2j+1] = q̇_j`), `Ẋ = A X` where the odd rows (1-based)
//! are the identity links `q̇_j = q̇_j` and the even rows are the rows of
//! `M⁻¹ [A2 + A1 | C2 + B1]`, placed at the columns of `q` and `q̇`.

use nalgebra::{DMatrix, SymmetricEigen};

use crate::error::{SimError, check_len, dominant_coordinates};
use crate::model::{Matrices, Model, ModelInfo};

/// Options of the linearization.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearOptions {
    /// `M` counts as singular when `min|eig M| / max|eig M|` is below this.
    pub mass_rcond: f64,
    /// An eigenvector of `M` is "near-null" (and its dominant coordinates are
    /// named in the error) when `|eig| / max|eig|` is below this.
    pub null_rcond: f64,
}

impl Default for LinearOptions {
    fn default() -> Self {
        LinearOptions {
            mass_rcond: 1e-10,
            null_rcond: 1e-10,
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
        if let Some(k) = v.iter().position(|x| !x.is_finite()) {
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

/// Check that the (symmetrized) mass matrix is regular, via its symmetric
/// eigen-decomposition; returns `min|eig| / max|eig|`.
///
/// Below `opts.mass_rcond` this is [`SimError::SingularMass`], naming the
/// coordinates that dominate the eigenvectors of the near-zero eigenvalues.
pub fn check_mass(
    info: &ModelInfo,
    mats: &Matrices,
    spin_hz: f64,
    opts: &LinearOptions,
) -> Result<f64, SimError> {
    let n = mats.n;
    let m = DMatrix::from_row_slice(n, n, &mats.m);
    let sym = (&m + m.transpose()) * 0.5;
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
    check_mass(info, mats, spin_hz, opts)?;
    let m = DMatrix::from_row_slice(n, n, &mats.m);
    // S = [A2 + A1 | C2 + B1], n × 2n.
    let mut s = DMatrix::zeros(n, 2 * n);
    for i in 0..n {
        for k in 0..n {
            let e = i * n + k;
            s[(i, k)] = mats.a2[e] + mats.a1[e];
            s[(i, n + k)] = mats.c2[e] + mats.b1[e];
        }
    }
    let msym = (&m + m.transpose()) * 0.5;
    let x = match msym.clone().cholesky() {
        Some(ch) => ch.solve(&s),
        None => m.lu().solve(&s).ok_or_else(|| SimError::SingularMass {
            spin_hz,
            coordinates: Vec::new(),
            ratio: 0.0,
        })?,
    };
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    for j in 0..n {
        a[(2 * j, 2 * j + 1)] = 1.0;
        for k in 0..n {
            a[(2 * j + 1, 2 * k)] = x[(j, k)];
            a[(2 * j + 1, 2 * k + 1)] = x[(j, n + k)];
        }
    }
    if let Some(k) = a.iter().position(|v| !v.is_finite()) {
        // Column-major index in nalgebra.
        let (row, col) = (k % (2 * n), k / (2 * n));
        return Err(SimError::NonFinite {
            spin_hz,
            quantity: format!("state matrix entry A[{row}, {col}] = {}", a[(row, col)]),
        });
    }
    Ok(a)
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
    let info = model.info();
    check_len("coordinate vector", &info.name, info.n(), q.len())?;
    check_len(
        "parameter vector",
        &info.name,
        info.params.len(),
        params.len(),
    )?;
    let mut mats = Matrices::zeros(info.n());
    model.matrices(q, crate::error::rad(spin_hz), params, &mut mats);
    let a = state_matrix(info, &mats, spin_hz, opts)?;
    Ok((mats, a))
}
