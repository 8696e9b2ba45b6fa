//! The Newton step of the equilibrium solve: row and column equilibration,
//! the LU step where the Jacobian is well conditioned (its factors kept in
//! a [`LuWork`] for the chord step), the SVD step otherwise.

use nalgebra::{DMatrix, DVector};

use crate::{Size, dense};

/// A vector of length `n` (coordinates), on the stack for up to 8: the
/// per-step vectors of a solve, so a continued path allocates none.
pub(super) type Small = smallvec::SmallVec<[f64; 8]>;

pub(super) fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// A Newton step and the row weights of the Jacobian it came from.
pub(super) struct NewtonStep {
    pub(super) dq: Small,
    pub(super) row_weights: Small,
    /// The step came from the LU factors now in the solve's [`LuWork`]
    /// (so [`chord_step`] can reuse them).
    pub(super) lu: bool,
}

/// A singular Jacobian: σ_min/σ_max and the near-null direction.
pub(super) struct Singular {
    pub(super) rcond: f64,
    pub(super) null: Vec<f64>,
}

/// The weight that scales `row` to max-abs 1 (1 for a zero row).
fn row_weight(row: &[f64]) -> f64 {
    let m = row.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if m > 0.0 { 1.0 / m } else { 1.0 }
}

/// Scales each row of the row-major `n × n` `a` to max-abs 1 in place (a
/// zero row stays as it is), writing the row weights to `dr` and the max-abs
/// of each scaled column to `col`.
fn equilibrate_rows(n: usize, a: &mut [f64], dr: &mut [f64], col: &mut [f64]) {
    for (row, d) in a.chunks_exact_mut(n).zip(dr.iter_mut()) {
        *d = row_weight(row);
        row.iter_mut().for_each(|x| *x *= *d);
    }
    for (k, c) in col.iter_mut().enumerate() {
        *c = (0..n).fold(0.0f64, |m, i| m.max(a[i * n + k].abs()));
    }
}

/// The Jacobian with each row scaled to max-abs 1 (row-major), the row
/// weights, and the max-abs of each scaled column ([`equilibrate_rows`]).
fn row_equilibrated(n: usize, jac: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut a = jac[..n * n].to_vec();
    let (mut dr, mut col) = (vec![1.0; n], vec![0.0; n]);
    equilibrate_rows(n, &mut a, &mut dr, &mut col);
    (a, dr, col)
}

/// The max-abs of each column of the row-equilibrated Jacobian (the `col`
/// of [`equilibrate_rows`]), without a scaled copy.
pub(super) fn scaled_column_max(n: usize, jac: &[f64]) -> Small {
    let mut col = Small::from_elem(0.0, n);
    for row in jac[..n * n].chunks_exact(n) {
        let d = row_weight(row);
        for (c, x) in col.iter_mut().zip(row) {
            *c = c.max((x * d).abs());
        }
    }
    col
}

/// Coordinates whose scaled Jacobian column is `≤ threshold ·` the largest
/// (all of them when the Jacobian is zero): the residual does not see them.
pub(super) fn degenerate(col_max: &[f64], threshold: f64) -> Option<Singular> {
    let n = col_max.len();
    let cmax = col_max.iter().cloned().fold(0.0, f64::max);
    let idx: Vec<usize> = (0..n)
        .filter(|&k| cmax == 0.0 || col_max[k] <= threshold * cmax)
        .collect();
    if idx.is_empty() {
        return None;
    }
    let rcond = if cmax > 0.0 {
        idx.iter().map(|&k| col_max[k]).fold(0.0, f64::max) / cmax
    } else {
        0.0
    };
    let null = (0..n)
        .map(|k| if idx.contains(&k) { 1.0 } else { 0.0 })
        .collect();
    Some(Singular { rcond, null })
}

/// The LU solve is used when `1/(‖J‖_F ‖J⁻¹‖_F)` of the equilibrated
/// Jacobian is at least this.
const LU_RCOND: f64 = 1e-6;

/// The well-conditioned case of [`newton_step`] on flat buffers: the
/// row- and column-equilibrated Jacobian `J̃ = D_r J D_c`, its LU
/// factorization with partial pivoting, and `J̃⁻¹` from it. When
/// `1/(‖J̃‖_F ‖J̃⁻¹‖_F)` (a lower bound of σ_min/σ_max) clears
/// `LU_RCOND.max(1e4 · singular_rcond)`, the SVD would not report a singular
/// Jacobian and both give the same step to rounding; then the step is
/// `D_c J̃⁻¹ (−D_r r)`. `None` otherwise (degenerate columns included), and
/// the caller takes the SVD path.
fn lu_step(
    w: &mut LuWork,
    n: usize,
    jac: &[f64],
    r: &[f64],
    singular_rcond: f64,
    degenerate_column: f64,
) -> Option<NewtonStep> {
    with_size!(n, n => lu_step_in(w, n, jac, r, singular_rcond, degenerate_column))
}

/// Buffers of [`lu_step`], and the factors of its last factorization (part
/// of the solve's scratch, so a path allocates them once).
#[derive(Default)]
pub(super) struct LuWork {
    a: Vec<f64>,
    dc: Vec<f64>,
    piv: Vec<usize>,
    e: Vec<f64>,
    /// `‖J̃⁻¹‖_F` of the last factorization.
    inv_norm: f64,
}

/// [`lu_step`] with the buffers `w`.
fn lu_step_in(
    w: &mut LuWork,
    n: impl crate::Size,
    jac: &[f64],
    r: &[f64],
    singular_rcond: f64,
    degenerate_column: f64,
) -> Option<NewtonStep> {
    let n = n.get();
    let (jac, r) = (&jac[..n * n], &r[..n]);
    let LuWork {
        a,
        dc,
        piv,
        e,
        inv_norm: inv_norm_out,
    } = w;
    a.clear();
    a.extend_from_slice(jac);
    dc.clear();
    dc.resize(n, 0.0);
    piv.clear();
    piv.resize(n, 0);
    e.clear();
    e.resize(n * n, 0.0);
    let (a, dc, piv, e) = (
        &mut a[..n * n],
        &mut dc[..n],
        &mut piv[..n],
        &mut e[..n * n],
    );
    let mut dr = Small::from_elem(1.0, n);
    equilibrate_rows(n, a, &mut dr, dc);
    if degenerate(dc, degenerate_column).is_some() {
        return None;
    }
    for row in a.chunks_exact_mut(n) {
        for (x, d) in row.iter_mut().zip(dc.iter()) {
            *x /= d;
        }
    }
    dc.iter_mut().for_each(|d| *d = 1.0 / *d);
    let norm: f64 = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    if !dense::lu_factor(n, a, piv) {
        return None;
    }
    // ‖J̃⁻¹‖_F: the solves of all n unit vectors at once, by rows.
    e.iter_mut().for_each(|x| *x = 0.0);
    for c in 0..n {
        e[c * n + c] = 1.0;
    }
    dense::lu_solve(n, a, piv, e, n);
    let inv_norm: f64 = e.iter().map(|x| x * x).sum();
    *inv_norm_out = inv_norm.sqrt();
    let rcond = 1.0 / (norm * inv_norm.sqrt());
    if !(rcond.is_finite() && rcond >= LU_RCOND.max(1e4 * singular_rcond)) {
        return None;
    }
    Some(NewtonStep {
        dq: equilibrated_solve(n, a, piv, dc, r, &dr)?,
        row_weights: dr,
        lu: true,
    })
}

/// `−J⁻¹ r = D_c J̃⁻¹ (−D_r r)` from the LU factors `a`, `piv` of
/// `J̃ = D_r J D_c` (as [`lu_step_in`] leaves them, `dc` holding `D_c`).
/// `None` when it is not finite.
#[inline(always)]
fn equilibrated_solve(
    n: usize,
    a: &[f64],
    piv: &[usize],
    dc: &[f64],
    r: &[f64],
    dr: &[f64],
) -> Option<Small> {
    let mut x: Small = (0..n).map(|i| -r[i] * dr[i]).collect();
    dense::lu_solve(n, a, piv, &mut x, 1);
    x.iter_mut().zip(dc).for_each(|(x, d)| *x *= d);
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Largest full Newton step (relative) after which the new point's last
/// step may be the chord step of [`final_chord_step`].
pub(super) const CHORD_MAX_STEP: f64 = 1e-3;

/// Largest `‖J̃⁻¹‖_F ‖D_r (J₁ − J) D_c‖_F` (the change of the Jacobian from
/// the factored point to the new one, relative to the factored one's
/// conditioning) for which [`final_chord_step`] stands in for a Newton step
/// at the new point: the chord step is then the Newton step to this
/// relative accuracy, and the new Jacobian is as regular as the factored
/// one to this factor, so the conditioning checks of a new factorization
/// would pass too.
const CHORD_MAX_CHANGE: f64 = 1e-3;

/// The last step from a point just reached by a full Newton step, when the
/// chord step there ([`chord_step`] with the factors of that Newton step,
/// which `factored` says are in `lu`) is at machine
/// precision (`≤ step_rtol` relative to `scale`) and the Jacobian `jac`
/// there differs from the factored one, `jac0`, by at most
/// [`CHORD_MAX_CHANGE`]: then it is as good as a Newton step, and the
/// iteration ends after it without another factorization (the usual end
/// of a continued solve). `None` otherwise.
pub(super) fn final_chord_step(
    lu: &LuWork,
    factored: bool,
    r: &[f64],
    dr: &[f64],
    (jac0, jac): (&[f64], &[f64]),
    scale: f64,
    step_rtol: f64,
) -> Option<NewtonStep> {
    if !factored {
        return None;
    }
    let n = r.len();
    let change = {
        let mut sum = 0.0;
        for i in 0..n {
            for j in 0..n {
                let d = (jac[i * n + j] - jac0[i * n + j]) * dr[i] * lu.dc[j];
                sum += d * d;
            }
        }
        sum.sqrt() * lu.inv_norm
    };
    if change.is_nan() || change > CHORD_MAX_CHANGE {
        return None;
    }
    let dq = chord_step(lu, n, r, dr)?;
    (max_abs(&dq) / scale <= step_rtol).then(|| NewtonStep {
        dq,
        row_weights: Small::from_slice(dr),
        lu: false,
    })
}

/// The step `−J⁻¹ r` for a new residual `r` with the Jacobian `J` of the
/// last [`lu_step`] into `w` (its factors and equilibration, row
/// weights `dr`): a simplified-Newton (chord) step. Near a root it equals
/// the Newton step at the new point to the relative size of the last step,
/// so it measures the new point's remaining error. `None` when it is not
/// finite.
fn chord_step(w: &LuWork, n: usize, r: &[f64], dr: &[f64]) -> Option<Small> {
    with_size!(n, n => equilibrated_solve(n.get(), &w.a, &w.piv, &w.dc, &r[..n.get()], dr))
}

/// Newton step `Δq = −J⁻¹ r` through the SVD of the equilibrated Jacobian
/// `D_r J D_c`, so that badly scaled rows (forces vs torques) do not fake a
/// singularity. Returns the step and the row weights `D_r`, or the
/// reciprocal condition and the near-null direction when singular. With
/// `lu`, the LU step is tried first ([`lu_step`], its factors left in `lu`).
pub(super) fn newton_step(
    n: usize,
    jac: &[f64],
    r: &[f64],
    singular_rcond: f64,
    degenerate_column: f64,
    lu: Option<&mut LuWork>,
) -> Result<NewtonStep, Singular> {
    if let Some(w) = lu {
        if let Some(step) = lu_step(w, n, jac, r, singular_rcond, degenerate_column) {
            return Ok(step);
        }
    }
    let (rows, dr, col_max) = row_equilibrated(n, jac);
    if let Some(singular) = degenerate(&col_max, degenerate_column) {
        return Err(singular);
    }
    let mut j = DMatrix::from_row_slice(n, n, &rows);
    let mut dc = vec![1.0; n];
    for (k, d) in dc.iter_mut().enumerate() {
        *d = 1.0 / col_max[k];
        j.column_mut(k).scale_mut(*d);
    }
    let rhs = DVector::from_iterator(n, (0..n).map(|i| -r[i] * dr[i]));
    let svd = j.svd(true, true);
    let s = &svd.singular_values;
    let smax = s[0];
    let smin = s[n - 1];
    let rcond = if smax > 0.0 { smin / smax } else { 0.0 };
    let v_t = svd.v_t.as_ref().expect("computed V");
    if rcond.is_nan() || rcond < singular_rcond {
        let null: Vec<f64> = (0..n).map(|k| v_t[(n - 1, k)] * dc[k]).collect();
        return Err(Singular { rcond, null });
    }
    let u = svd.u.as_ref().expect("computed U");
    let utb = u.transpose() * rhs;
    let mut y = DVector::zeros(n);
    for i in 0..n {
        y[i] = utb[i] / s[i];
    }
    let x = v_t.transpose() * y;
    Ok(NewtonStep {
        dq: (0..n).map(|k| x[k] * dc[k]).collect(),
        row_weights: Small::from_vec(dr),
        lu: false,
    })
}
