//! A mode's shape in physical space: the reported vectors' displacements,
//! and the energy whitening of their kinetic-energy metric.

use faer::c64;

use crate::model::ModelInfo;
use crate::{dense, pool};

/// Complex amplitudes of the reported vectors in a mode: for each vector
/// report (in order), `(dP/dq)·v_q` for its x, y, z components, with `v_q`
/// the coordinate part (entries 0, 2, 4, …) of the state eigenvector `v`.
/// Empty when the model reports no vectors.
pub fn vector_displacements(info: &ModelInfo, report_jac: &[f64], v: &[c64]) -> Vec<c64> {
    if info.n() == 0 {
        // No coordinates: every reported vector stands still.
        return vec![c64::new(0.0, 0.0); vector_len(info)];
    }
    displacements_of_rows(&vector_rows(info, report_jac), v)
}

/// The whitening `W = Lᵀ R⁺` of the kinetic-energy metric on vector-report
/// displacements (see [`Modes::energy_whitening`](super::Modes::energy_whitening)): row-major `n × k`, `R`
/// the `k × n` Jacobian `dP/dq` of the vector reports, `R⁺ = (RᵀR)⁻¹Rᵀ`,
/// `M = L Lᵀ`. Empty when `R` does not have full column rank, `M` is not
/// positive definite, or `M` is not known.
///
/// `R` is column-equilibrated before the normal equations are factored (an
/// azimuth's column scales as the tilt), and the rank test asks that the
/// equilibrated `RᵀR` have `λ_min ≥ 1e-20`: it holds when
/// `1 / ‖L_N⁻¹‖_F² ≥ 1e-20`, which is a lower bound of `λ_min`.
pub fn energy_whitening(info: &ModelInfo, report_jac: &[f64], mass: &[f64]) -> Vec<f64> {
    crate::with_scratch(&WHITEN_SCRATCH, |w| {
        whitening_in(w, info, report_jac, mass).unwrap_or_default()
    })
}

/// Buffers of [`energy_whitening`] (per thread: a sweep allocates them once).
#[derive(Default)]
struct WhitenScratch {
    /// `R` (row-major `k × n`): the rows of the vector reports.
    rr: Vec<f64>,
    d: Vec<f64>,
    nn: Vec<f64>,
    ninv: Vec<f64>,
    l: Vec<f64>,
    rp: Vec<f64>,
    y: Vec<f64>,
}

thread_local! {
    static WHITEN_SCRATCH: std::cell::RefCell<WhitenScratch> = std::cell::RefCell::default();
}

fn whitening_in(
    ws: &mut WhitenScratch,
    info: &ModelInfo,
    report_jac: &[f64],
    mass: &[f64],
) -> Option<Vec<f64>> {
    let n = info.n();
    if mass.len() != n * n || n == 0 {
        return None;
    }
    let total: usize = info.reports.iter().map(|r| r.dim).sum();
    if report_jac.len() < total * n {
        return None;
    }
    vector_rows_into(info, report_jac, &mut ws.rr);
    let k = ws.rr.len() / n;
    if k < n {
        return None;
    }
    with_size!(n, n => whitening_core(ws, n, k, mass))
}

/// [`energy_whitening`] from `R` in `ws.rr` (`k × n`).
fn whitening_core(
    ws: &mut WhitenScratch,
    n: impl crate::Size,
    k: usize,
    mass: &[f64],
) -> Option<Vec<f64>> {
    let n = n.get();
    let WhitenScratch {
        rr,
        d,
        nn,
        ninv,
        l,
        rp,
        y,
    } = ws;
    let rr = &rr[..k * n];
    let mass = &mass[..n * n];
    // Column norms of R, for the equilibration R̃ = R D⁻¹.
    d.clear();
    d.resize(n, 0.0);
    let d = &mut d[..n];
    for row in rr.chunks_exact(n) {
        for (dj, x) in d.iter_mut().zip(row) {
            *dj += x * x;
        }
    }
    if d.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
        return None;
    }
    d.iter_mut().for_each(|x| *x = x.sqrt());
    // N = R̃ᵀR̃ (unit diagonal), its Cholesky factor, and L_N⁻¹.
    nn.clear();
    nn.resize(n * n, 0.0);
    let nn = &mut nn[..n * n];
    for row in rr.chunks_exact(n) {
        for i in 0..n {
            for j in 0..=i {
                nn[i * n + j] += row[i] * row[j];
            }
        }
    }
    for i in 0..n {
        for j in 0..=i {
            nn[i * n + j] /= d[i] * d[j];
        }
    }
    if !dense::cholesky(n, nn) {
        return None;
    }
    dense::lower_inverse(n, nn, ninv);
    let ninv = &ninv[..n * n];
    let frob: f64 = ninv.iter().map(|x| x * x).sum();
    if !(frob.is_finite() && frob <= 1e20) {
        return None;
    }
    // The mass matrix's Cholesky factor L (symmetrized M).
    if !dense::cholesky_symmetrized(n, mass, l) {
        return None;
    }
    let l = &l[..n * n];
    // R⁺ = D⁻¹ N⁻¹ R̃ᵀ with N⁻¹ = L_N⁻ᵀ L_N⁻¹; then W = Lᵀ R⁺.
    rp.clear();
    rp.resize(n * k, 0.0);
    y.clear();
    y.resize(n, 0.0);
    let y = &mut y[..n];
    // (D⁻¹ as reciprocals, once.)
    d.iter_mut().for_each(|x| *x = 1.0 / *x);
    for (c, row) in rr.chunks_exact(n).enumerate() {
        // y = L_N⁻¹ (R̃ row c)ᵀ, then z = L_N⁻ᵀ y.
        for i in 0..n {
            y[i] = (0..=i).map(|j| ninv[i * n + j] * (row[j] * d[j])).sum();
        }
        for i in 0..n {
            let z: f64 = (i..n).map(|j| ninv[j * n + i] * y[j]).sum();
            rp[i * k + c] = z * d[i];
        }
    }
    let mut w = vec![0.0; n * k];
    for i in 0..n {
        for c in 0..k {
            w[i * k + c] = (i..n).map(|j| l[j * n + i] * rp[j * k + c]).sum();
        }
    }
    w.iter().all(|x| x.is_finite()).then_some(w)
}

/// The rows of the vector reports in the report Jacobian, contiguous
/// (row-major `k × n`), for [`displacements_of_rows`]: borrowed when the
/// vector reports are adjacent (or the only ones), else gathered.
pub(super) fn vector_rows<'a>(
    info: &ModelInfo,
    report_jac: &'a [f64],
) -> std::borrow::Cow<'a, [f64]> {
    let n = info.n();
    let (mut off, mut first, mut end) = (0, None, 0);
    let mut adjacent = true;
    for r in &info.reports {
        if r.dim == 3 {
            adjacent &= first.is_none() || off == end;
            first.get_or_insert(off);
            end = off + 3;
        }
        off += r.dim;
    }
    match first {
        Some(a) if adjacent => std::borrow::Cow::Borrowed(&report_jac[a * n..end * n]),
        None => std::borrow::Cow::Borrowed(&[]),
        _ => {
            let mut rows = Vec::new();
            vector_rows_into(info, report_jac, &mut rows);
            std::borrow::Cow::Owned(rows)
        }
    }
}

/// The number `k` of vector-report components (3 per vector report): the
/// length of a [`Mode::displacement`].
pub(super) fn vector_len(info: &ModelInfo) -> usize {
    3 * info.reports.iter().filter(|r| r.dim == 3).count()
}

/// [`vector_rows`] into `rows` (cleared first).
fn vector_rows_into(info: &ModelInfo, report_jac: &[f64], rows: &mut Vec<f64>) {
    let n = info.n();
    rows.clear();
    let mut off = 0;
    for r in &info.reports {
        if r.dim == 3 {
            rows.extend_from_slice(&report_jac[off * n..(off + 3) * n]);
        }
        off += r.dim;
    }
}

/// [`vector_displacements`] from the rows of [`vector_rows`].
#[inline(always)]
pub(super) fn displacements_of_rows(rows: &[f64], v: &[c64]) -> Vec<c64> {
    let n = v.len() / 2;
    if n == 0 || rows.is_empty() {
        return Vec::new();
    }
    with_size!(n, n => displacements_sized(n, rows, v))
}

/// [`displacements_of_rows`] for `n` coordinates.
#[inline(always)]
fn displacements_sized(n: impl crate::Size, rows: &[f64], v: &[c64]) -> Vec<c64> {
    let n = n.get();
    // The coordinate part, contiguous (on the stack when small).
    let mut stack = [c64::new(0.0, 0.0); 16];
    let heap: Vec<c64>;
    let q: &[c64] = if n <= stack.len() {
        for (qj, x) in stack.iter_mut().zip(v.iter().step_by(2)) {
            *qj = *x;
        }
        &stack[..n]
    } else {
        heap = v.iter().step_by(2).copied().collect();
        &heap
    };
    let mut out = pool::spare_buffer();
    out.extend(rows.chunks_exact(n).map(|row| {
        let (mut re, mut im) = (0.0, 0.0);
        for (d, x) in row.iter().zip(q) {
            re += d * x.re;
            im += d * x.im;
        }
        c64::new(re, im)
    }));
    out
}
